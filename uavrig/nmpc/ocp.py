"""The NMPC's optimal control problem (thesis eq. 65) by direct multiple shooting, and its QP steps.

Variables w = [x_0, v_0, ..., x_{N-1}, v_{N-1}, x_N] (stage-wise, as HPIPM's Riccati solver wants
them); v = u = [T, M] for the ``box`` input set, the motor thrusts for ``motors``. Dynamics: RK4 with
``substeps`` steps per sample (:func:`uavrig.model.equations.discrete_model`); state and input bounds hard.
The QP data (gap Jacobian, gradient, bounds) comes from compiled CasADi functions, each QP is solved
by HPIPM. The formulation and every choice, with measurements, are in docs/nmpc.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Any

import casadi as ca
import numpy as np

from uavrig import coords, validate
from uavrig.model.equations import (
    ParamsView,
    casadi_damping,
    casadi_xdot,
    damping_matrix,
    discrete_model,
    rk4,
    rk4_variational,
)
from uavrig.model.equations import casadi_terms as model_terms
from uavrig.nmpc import cache
from uavrig.nmpc.augment import AUX_BOUND, Augmentation
from uavrig.params import Params
from uavrig.timegrid import TS_DEFAULT

NX = coords.NX
NV = coords.NU  # decision inputs per stage: u = [T, M] (box) or the motor thrusts [T_l, T_r] (motors)
INPUT_SETS: tuple[str, ...] = ("box", "motors")
#: Eq. 64 state bounds, x_max = -x_min.
X_MAX: tuple[float, ...] = coords.STATE_BOUNDS
#: Largest horizon and RK4 substeps accepted: the build and every step grow with N x substeps (docs/nmpc.md:
#: N = 100 builds in tens of seconds); the thesis uses N = 4-30 and this OCP 2 substeps.
MAX_HORIZON = 200
MAX_SUBSTEPS = 20
Q_THESIS: tuple[float, ...] = (100.0, 100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 10.0)
R_THESIS: tuple[float, float] = (0.001, 0.001)


def _weights(n: int) -> validate.ListOf:
    return validate.ListOf(validate.Number(lo=0), length=n, what="finite numbers >= 0")


@dataclass(frozen=True, kw_only=True)
class OCPSettings:
    """Everything that defines the OCP; each field's limits are declared with it (:mod:`uavrig.validate`).

    Attributes:
        N: Horizon (number of intervals).
        Ts: Sample period [s].
        Q: Diagonal of the state weight (8,).
        R: Diagonal of the input weight on [T, M] (2,).
        gamma: Terminal weight factor, P_T = gamma Q.
        input_set: ``"box"`` (eq. 64) or ``"motors"`` (the motor polytope).
        substeps: RK4 steps per sample period.
        x_max: State bounds (8,), x_min = -x_max; hard, on x_1..x_N.
        T_max: Box set thrust bound [N], |T| <= T_max.
        M_max: Box set torque bound [N m], |M| <= M_max.

    """

    N: int = validate.setting(30, validate.Integer(lo=1, hi=MAX_HORIZON), doc="horizon")
    Ts: float = validate.setting(TS_DEFAULT, validate.Number(lo=0, lo_open=True, what="s"))
    Q: tuple[float, ...] = validate.setting(Q_THESIS, _weights(NX))
    R: tuple[float, ...] = validate.setting(R_THESIS, _weights(2))
    gamma: float = validate.setting(20.0, validate.Number(lo=0, lo_open=True))
    input_set: str = validate.setting("box", validate.Choice(INPUT_SETS))
    substeps: int = validate.setting(2, validate.Integer(lo=1, hi=MAX_SUBSTEPS))
    x_max: tuple[float, ...] = validate.setting(X_MAX, _weights(NX))
    T_max: float = validate.setting(35.0, validate.Number(lo=0, lo_open=True, what="N"))
    M_max: float = validate.setting(1.0, validate.Number(lo=0, lo_open=True, what="N m"))

    def __post_init__(self) -> None:
        validate.check_fields(self, owner="nmpc")


@dataclass
class QPResult:
    """Outcome of one QP (one SQP iteration).

    Attributes:
        ok: The QP solver reported success and the step is finite.
        step: The step in w as the solver returned it (casadi DM (nw, 1)); numpy through :attr:`dw`.
        status: The QP solver's status text.
        qp_iterations: Interior-point iterations of the QP solver.
        lam_a: The solver's multipliers of the gap constraints (casadi DM); numpy through :attr:`lam_g`.
        lam_bounds: The solver's multipliers of the variable bounds (casadi DM); see :attr:`lam_x`.
        qp_time_s: Wall time of the QP solver call alone [s].

    The vectors stay casadi matrices until asked for: converting one to numpy costs time, and the
    real-time iteration passes them on to the next compiled function instead.
    """

    ok: bool
    step: Any
    status: str
    qp_iterations: int = 0
    lam_a: Any = field(default=None, repr=False)
    lam_bounds: Any = field(default=None, repr=False)
    qp_time_s: float = 0.0

    @property
    def dw(self) -> np.ndarray:
        """Step in w (nw,)."""
        return np.asarray(self.step, dtype=float).ravel()

    @property
    def lam_g(self) -> np.ndarray:
        """Multipliers of the gap constraints (N * 8,)."""
        return np.asarray(self.lam_a, dtype=float).ravel()

    @property
    def lam_x(self) -> np.ndarray:
        """Multipliers of the variable bounds (nw,)."""
        return np.asarray(self.lam_bounds, dtype=float).ravel()


@dataclass
class SolveResult:
    """Outcome of :meth:`OCP.solve` (SQP to convergence)."""

    ok: bool
    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    iterations: int
    step_norm: float
    time_s: float
    status: str


#: HPIPM's return codes (hpipm_common.h), as CasADi's hpipm interface reports them.
HPIPM_STATUS: dict[int, str] = {
    0: "success",
    1: "maximum number of iterations reached (infeasible, e.g. a state bound that cannot be met?)",
    2: "minimum step length reached",
    3: "NaN in the computation",
    4: "inconsistent equality constraints",
}


#: HPIPM options of the real-time iteration (see docs/nmpc.md for the measurements behind them).
#: ``speed_abs`` skips the residuals, so its multipliers are not the QP's: :meth:`OCP.solve` (which
#: returns them) uses :data:`HPIPM_ACCURATE` instead.
HPIPM_DEFAULTS: dict[str, Any] = {"mode": "speed_abs", "mu0": 100.0}
HPIPM_ACCURATE: dict[str, Any] = {"mode": "speed"}


def qp_status_text(status: Any) -> str:
    """Readable text of a QP solver status (HPIPM's integer codes, or the solver's own text)."""
    try:
        code = int(status)
    except (TypeError, ValueError):
        return str(status)
    text = HPIPM_STATUS.get(code)
    return f"HPIPM status {code}: {text}" if text else f"HPIPM status {code}"


#: The numeric entries of :class:`~uavrig.params.Params`, in declaration order: the runtime parameter
#: vector p of a parametric build (:class:`OCP` with ``parametric=True``). The other entries (the
#: damping convention) decide the generated code's structure and stay built in.
PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Params) if isinstance(getattr(Params(), f.name), float))
NP = len(PARAM_NAMES)


def param_vector(params: Params) -> np.ndarray:
    """The runtime parameter vector p (NP,) of ``params``, in the order of :data:`PARAM_NAMES`."""
    return np.array([float(getattr(params, name)) for name in PARAM_NAMES])


class SymbolicParams(ParamsView):
    """A stand-in for :class:`~uavrig.params.Params` whose numeric entries are CasADi symbols.

    The model's expressions (:func:`uavrig.model.equations.casadi_terms`) read the parameters as attributes, so
    they build on this object unchanged (:class:`uavrig.model.equations.ParamsView`): their numbers then stay
    inputs of the generated code instead of constants folded into it. The structural entries
    (``phi_damping``) are ``params``'s.

    Args:
        params: The parameters whose structural entries are used.
        sym: Optional symbol vector (NP,); a new SX symbol ``p`` by default.

    """

    def __init__(self, params: Params, sym: ca.SX | None = None) -> None:
        self.sym = ca.SX.sym("p", NP) if sym is None else sym
        super().__init__(params, {name: self.sym[i] for i, name in enumerate(PARAM_NAMES)})


AnyParams = Params | SymbolicParams


def _p_inputs(params: AnyParams) -> list[ca.SX]:
    """The extra function inputs of a parametric build: [p] for symbolic parameters, none for numbers."""
    return [params.sym] if isinstance(params, SymbolicParams) else []


def damping(params: AnyParams) -> ca.DM | ca.SX:
    """:func:`uavrig.model.equations.damping_matrix` as a CasADi matrix, symbolic for :class:`SymbolicParams`."""
    if isinstance(params, Params):
        return ca.DM(damping_matrix(params))
    return casadi_damping(params)


def mixer(params: AnyParams) -> np.ndarray | ca.SX:
    """The mixer G (2, 2), [T, M] = G [T_l, T_r] (:func:`uavrig.coords.mixer_matrix`), symbolic for symbols."""
    if isinstance(params, Params):
        return coords.mixer_matrix(params.a1)
    a1 = params.a1
    return ca.vertcat(ca.horzcat(1.0, 1.0), ca.horzcat(-a1, a1))


def discrete_dynamics(params: AnyParams, Ts: float, substeps: int, G: Any = None) -> ca.Function:
    """:func:`uavrig.model.equations.discrete_model` for numeric or symbolic parameters.

    Numbers give exactly :func:`~uavrig.model.equations.discrete_model` (``F(x, v)``); :class:`SymbolicParams`
    the same RK4 expression with the parameter vector as a third input, ``F(x, v, p)``.
    """
    if isinstance(params, Params):
        return discrete_model(params, Ts, substeps, None if G is None else np.asarray(G))
    x, v = ca.SX.sym("x", NX), ca.SX.sym("v", NV)
    D = damping(params)
    u = v if G is None else ca.mtimes(G, v)
    xk = rk4(lambda xk: casadi_xdot(xk, u, params, D), x, Ts / substeps, substeps)
    return ca.Function("F", [x, v, params.sym], [xk], ["x", "v", "p"], ["x_next"])


def _cholesky_solver(M: ca.SX) -> Any:
    """``solve(b)`` = M^-1 b for a symmetric positive definite M (n, n), by one explicit Cholesky factor."""
    n = M.shape[0]
    Lc: list[list[Any]] = [[None] * n for _ in range(n)]
    for j in range(n):
        Lc[j][j] = ca.sqrt(M[j, j] - sum((Lc[j][k] ** 2 for k in range(j)), ca.SX(0)))
        for i in range(j + 1, n):
            Lc[i][j] = (M[i, j] - sum((Lc[i][k] * Lc[j][k] for k in range(j)), ca.SX(0))) / Lc[j][j]

    def solve(b: ca.SX) -> ca.SX:
        y: list[Any] = [None] * n
        for i in range(n):
            y[i] = (b[i] - sum((Lc[i][k] * y[k] for k in range(i)), ca.SX(0))) / Lc[i][i]
        x: list[Any] = [None] * n
        for i in reversed(range(n)):
            x[i] = (y[i] - sum((Lc[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / Lc[i][i]
        return ca.vertcat(*x)

    return solve


def model_jacobian(params: AnyParams) -> ca.Function:
    """``Jf(x[8], u[2]) -> (xdot[8], d xdot / d[x, u] (8, 10))`` of the analytic model, by implicit differentiation.

    For :class:`SymbolicParams` the parameter vector is a third input, ``Jf(x, u, p)``.

    With M(q) qdd = rhs(q, qd, u): d qdd = M^-1 (d rhs - (dM/dq dq) qdd), one Cholesky factor of the
    mass matrix serving qdd and its ten derivative columns: about 500 operations where CasADi's AD
    through the symbolic solve takes 1100. The same derivative to round-off (1e-13 here).
    """
    x, u = ca.SX.sym("x", NX), ca.SX.sym("u", 2)
    q, qd = x[:4], x[4:]
    M, h, Qg, L = model_terms(q, qd, params)
    rhs = ca.mtimes(L, u) - ca.mtimes(damping(params), qd) - h - Qg
    solve = _cholesky_solver(M)
    qdd = solve(rhs)
    z = ca.vertcat(x, u)
    a = ca.SX.sym("a", 4)
    dM_qdd = ca.substitute(ca.jacobian(ca.mtimes(M, a), z), a, qdd)
    B = ca.jacobian(rhs, z) - dM_qdd
    Jq = ca.horzcat(*[solve(B[:, j]) if B[:, j].nnz() else ca.SX(4, 1) for j in range(NX + 2)])
    J = ca.vertcat(ca.horzcat(ca.SX(4, 4), ca.SX.eye(4), ca.SX(4, 2)), Jq)
    pin = _p_inputs(params)
    return ca.Function("Jf", [x, u, *pin], [ca.vertcat(qd, qdd), J], ["x", "u", *["p"] * len(pin)], ["xdot", "J"])


def stage_function(params: AnyParams, Ts: float, substeps: int, G: Any = None) -> ca.Function:
    """``FJ(x[8], v[2]) -> (x_next[8], J[8, 10])``: :func:`~uavrig.model.equations.discrete_model` and its Jacobian.

    J = d x_next / d[x, v], by the chain rule through the RK4 stages (the scheme's variational
    equations: each stage's sensitivity is the model's Jacobian times the sensitivity of its
    argument), with the model's Jacobian from :func:`model_jacobian`. The same numbers as CasADi's
    AD of the RK4 expression to round-off, in about a third of the operations. For
    :class:`SymbolicParams` (and G then, if given, from :func:`mixer` on them) the parameter vector is
    a third input, ``FJ(x, v, p)``.
    """
    Jf = model_jacobian(params)
    pin = _p_inputs(params)
    x, v = ca.SX.sym("x", NX), ca.SX.sym("v", NV)
    Gm = ca.DM.eye(2) if G is None else (G if isinstance(G, ca.SX) else ca.DM(G))
    u = ca.mtimes(Gm, v)
    E = ca.horzcat(ca.DM(2, NX), Gm)  # du / d[x, v]
    h = Ts / substeps
    xk, S = x, ca.horzcat(ca.DM.eye(NX), ca.DM(NX, NV))  # the state and d state / d[x, v]
    for _ in range(substeps):
        xk, S = rk4_variational(lambda xx, uu: Jf(xx, uu, *pin), xk, S, h, ((u, E),) * 3)
    return ca.Function("FJ", [x, v, *pin], [xk, S], ["x", "v", *["p"] * len(pin)], ["x_next", "J"])


def _horizon_symbols(N: int, nx: int, nw: int, parametric: bool) -> tuple[Any, ...]:
    """(w, r, [p] or [], X (nx, N), V (NV, N), X_next (nx, N)): the MX inputs of the QP-data functions and
    the decision vector's states, inputs and next states by stage.
    """
    n = nx + NV
    w = ca.MX.sym("w", nw)
    r = ca.MX.sym("r", 2 * (N + 1))
    pm = [ca.MX.sym("p", NP)] if parametric else []
    Z = ca.reshape(w[: N * n], n, N)
    X, V = Z[:nx, :], Z[nx:, :]
    return w, r, pm, X, V, ca.horzcat(X[:, 1:], w[N * n :])


def _gap_jacobian(Xn: Any, X_next: Any, J: Any, N: int, nx: int, nw: int) -> tuple[Any, Any]:
    """(gaps, A): the shooting gaps vec(F(x_k, v_k) - x_{k+1}) and their block-banded Jacobian in w.

    ``J`` holds the N stage Jacobians [dF/dx, dF/dv] side by side; A (nx N, nw) places stage k's in the
    rows nx k.. and the columns of x_k, v_k, with -I in those of x_{k+1}.
    """
    n = nx + NV
    gaps = ca.vec(Xn - X_next)
    blocks = ca.diagcat(*[J[:, k * n : (k + 1) * n] for k in range(N)])
    minus_I = ca.DM(ca.Sparsity(N * nx, nw))
    for k in range(N):
        for i in range(nx):
            minus_I[k * nx + i, (k + 1) * n + i] = -1.0
    return gaps, ca.horzcat(blocks, ca.MX(N * nx, nx)) + minus_I


def _shifted(w: Any, N: int, nx: int, step: Any) -> Any:
    """The warm start from w: stage 0 dropped, the last input kept, x_N propagated by ``step(x_N, v_last)``."""
    n = nx + NV
    v_last = w[(N - 1) * n + nx : N * n]
    x_last = w[N * n :]
    return ca.vertcat(w[n : N * n], x_last, v_last, step(x_last, v_last))


def _shift_prep_function(w: Any, r: Any, ws: Any, w_ref: Any, H: Any, prep: ca.Function, extra: list[Any],
                         extra_names: list[str]) -> ca.Function:
    """``shift_prep(w, r_now, r, *extra) -> (cost, w_s, *prep(w_s, r, *extra))``; the cost is that of w
    against ``w_ref(r_now)``.
    """
    r_now = ca.MX.sym("r_now", r.shape[0])
    e = w - w_ref(r_now)
    cost = 0.5 * ca.bilin(H, e, e)
    return ca.Function(
        "uavrig_nmpc_shift_prep",
        [w, r_now, r, *extra],
        [cost, ws, *prep(ws, r, *extra)],
        ["w", "r_now", "r", *extra_names],
        ["cost", "w_s", "A", "g", "b", "lbx", "ubx"],
    )


def _fix_x0_function(w: Any, nx: int) -> ca.Function:
    """``fix_x0(lbx, ubx, w, x0) -> (lbx_0, ubx_0)``: the x_0 block of the step bounds set to x0 - w_0."""
    nw = w.shape[0]
    lbx, ubx = ca.MX.sym("lbx", nw), ca.MX.sym("ubx", nw)
    x0 = ca.MX.sym("x0", nx)
    d0 = x0 - w[:nx]
    return ca.Function(
        "uavrig_nmpc_fix_x0",
        [lbx, ubx, w, x0],
        [ca.vertcat(d0, lbx[nx:]), ca.vertcat(d0, ubx[nx:])],
        ["lbx", "ubx", "w", "x0"],
        ["lbx_0", "ubx_0"],
    )


class OCP:
    """The multiple-shooting OCP of eq. 65 with its compiled QP data and its HPIPM QP solver.

    Args:
        params: Rig parameters (the analytic model).
        settings: The OCP's settings.
        compile: Compile the QP data functions to C (cached); False runs them in CasADi's VM.
        parametric: Build the functions with the rig parameters as a runtime input (the vector
            :func:`param_vector` of ``params``) instead of constants folded into the code, so that one
            compiled library serves every parameter set of the same structure (a sweep over
            ``params.*``); see docs/nmpc.md for what it costs per step.
        qp_options: Options for HPIPM (CasADi's ``hpipm`` dict, for example ``{"iter_max": 30}``),
            merged over the default :data:`HPIPM_DEFAULTS`.

    Variables: w (nw,) = [x_0, v_0, ..., x_{N-1}, v_{N-1}, x_N], nw = N (8 + 2) + 8; v = u for ``box``,
    v = [T_l, T_r] for ``motors``. The reference parameter r (2 (N + 1),) = [r_x(t), r_y(t), r_x(t + Ts),
    r_y(t + Ts), ...].

    The QP data of one linearization is the tuple (A, g, b, lbx, ubx) of casadi matrices (see
    :meth:`prepare`); it stays in CasADi's own type from the compiled functions to the QP solver,
    because every numpy/CasADi conversion of a vector of this size costs 10-30 us.
    """

    def __init__(
        self,
        params: Params,
        settings: OCPSettings,
        *,
        compile: bool = True,
        parametric: bool = False,
        qp_options: dict[str, Any] | None = None,
        aug: Augmentation | None = None,
    ) -> None:
        self.params = params
        #: The model's additions (:mod:`uavrig.nmpc.augment`), or None: eq. 65's OCP as printed.
        self.aug = aug if aug is not None and aug.active else None
        #: The OCP's state dimension (8, or more with the additions).
        self.nx = NX if self.aug is None else self.aug.nx_ocp
        #: The disturbance estimate the functions take (offset-free; the controller sets it), or ().
        self._dargs: tuple[ca.DM, ...] = (ca.DM.zeros(2),) if self.aug is not None else ()
        self.parametric = parametric
        #: The parameters the functions are built on: numbers (folded in) or symbols (an input).
        self._sym = SymbolicParams(params) if parametric else None
        #: The extra arguments of the parametric functions: the parameter vector, or nothing.
        self.param_args: tuple[ca.DM, ...] = (ca.DM(param_vector(params)),) if parametric else ()
        self.s = settings
        N = settings.N
        self.N = N
        nx = self.nx
        self.nw = N * (nx + NV) + nx
        self.G = coords.mixer_matrix(params.a1) if settings.input_set == "motors" else np.eye(2)
        if self.aug is None:
            self.F = discrete_model(params, settings.Ts, settings.substeps, self.G)
        else:
            #: ``F_d(x_o, v, d) -> x_o'``: the augmented stage on this OCP's parameters.
            self.F_d = self.aug.ocp_stage(model_jacobian(params), [], settings.substeps, self.G).slice(
                "F_d", [0, 1, 2], [0])
            self.F = lambda x, v: self.F_d(x, v, self._dargs[0])
        self._x_idx = np.array([k * (nx + NV) + i for k in range(N + 1) for i in range(nx)])
        self._v_idx = np.array([k * (nx + NV) + nx + i for k in range(N) for i in range(NV)])
        self._build_bounds()
        if self.aug is None:
            self._build_cost()
        else:
            self._build_cost_aug()
        fns = self._functions() if self.aug is None else self._functions_aug()
        #: The four functions as CasADi graphs (uncompiled), for composing them with others.
        self.graphs: list[ca.Function] = list(fns)
        self.compiled = False
        if compile:
            label = f"NMPC N={N}, {settings.input_set}, RK4x{settings.substeps}"
            label += ", parametric" if parametric else ""
            fns, self.compiled = cache.compiled_many(fns, label=label)
        # The OCP's interface to the fused and direct paths (uavrig.nmpc.rti, uavrig.nmpc.direct) and the
        # C export: the compiled functions (see :meth:`_functions`), the constraint matrix's sparsity, the
        # rig-parameter arguments of a parametric OCP, and the cost weights (``stage_state_weights``,
        # ``input_weight``, set in the cost's construction).
        #: The four functions as built (compiled where ``compile``): lin, prep, shift_prep, fix_x0.
        self.functions: tuple[ca.Function, ...] = tuple(fns)
        self._lin, self._prep, self.shift_prepare_fn, self.fix_x0_fn = fns
        self.a_sparsity = self._lin.sparsity_out(0)
        #: ``lin(w, r) -> (A, g, b)`` for this OCP's parameters (see :meth:`_functions`).
        self.lin: ca.Function = self._lin if not (parametric or self.aug) else self._bound(self._lin, 2)
        self._user_qp_options = dict(qp_options or {})
        self.qp_options: dict[str, Any] = {**HPIPM_DEFAULTS, **self._user_qp_options}
        self.qp = self._qp_solver(self.qp_options)
        self._qp_accurate: ca.Function | None = None

    def _bound(self, fn: ca.Function, n_in: int) -> ca.Function:
        """``fn`` with its last input (the parameter vector) fixed to this OCP's parameters."""
        args = [ca.MX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(n_in)]
        return ca.Function(fn.name(), args, fn(*args, *self.param_args, *self._dargs), fn.name_in()[:n_in],
                           fn.name_out())

    def _qp_solver(self, hpipm_options: dict[str, Any]) -> ca.Function:
        """CasADi's HPIPM interface for this OCP's stage-wise QP, with the given HPIPM options."""
        N = self.N
        qp_opts: dict[str, Any] = {
            "N": N,
            "nx": [self.nx] * (N + 1),
            "nu": [NV] * N + [0],
            "ng": [0] * (N + 1),
            "hpipm": hpipm_options,
            "error_on_fail": False,
            "print_problem": False,
            "print_time": False,
        }
        return ca.conic("qp", "hpipm", {"h": self.H.sparsity(), "a": self.a_sparsity}, qp_opts)

    def accurate_qp(self) -> ca.Function:
        """The QP solver with the options of :data:`HPIPM_ACCURATE` (multipliers computed), made on first use."""
        if self._qp_accurate is None:
            self._qp_accurate = self._qp_solver({**HPIPM_ACCURATE, **self._user_qp_options})
        return self._qp_accurate

    # ----- model and problem data -----
    def _build_bounds(self) -> None:
        s, p = self.s, self.params
        if s.input_set == "box":
            v_lo, v_hi = np.array([-s.T_max, -s.M_max]), np.array([s.T_max, s.M_max])
        else:
            v_lo, v_hi = np.zeros(2), np.full(2, p.thrust_max)
        self.v_lo, self.v_hi = v_lo, v_hi
        xm = np.array(s.x_max)
        if self.aug is not None:  # the auxiliary states (lagged input, previous command): loose bounds
            xm = np.concatenate([xm, np.full(self.nx - NX, AUX_BOUND)])
        lbw = np.empty(self.nw)
        ubw = np.empty(self.nw)
        lbw[self._x_idx] = np.tile(-xm, self.N + 1)
        ubw[self._x_idx] = np.tile(xm, self.N + 1)
        lbw[self._v_idx] = np.tile(v_lo, self.N)
        ubw[self._v_idx] = np.tile(v_hi, self.N)
        self.lbw, self.ubw = lbw, ubw

    def _build_cost(self) -> None:
        s, N = self.s, self.N
        Rv = self.G.T @ np.diag(s.R) @ self.G  # weight on v (a dense 2x2 block for the motor set)
        self.input_weight = Rv
        hdiag = np.empty(self.nw)
        for k in range(N + 1):
            hdiag[k * (NX + NV) : k * (NX + NV) + NX] = np.array(s.Q) * (s.gamma if k == N else 1.0)
        self.stage_state_weights = hdiag[self._x_idx].reshape(N + 1, NX)  # state weights per stage
        # H = 2 blockdiag(Q, Rv, Q, Rv, ..., gamma Q): stage-wise blocks, as HPIPM wants them.
        H = ca.DM(self.nw, self.nw)
        for k in range(N + 1):
            i0 = k * (NX + NV)
            for i in range(NX):
                H[i0 + i, i0 + i] = 2 * hdiag[i0 + i]
            if k < N:
                for i in range(NV):
                    for j in range(NV):
                        if Rv[i, j] != 0:
                            H[i0 + NX + i, i0 + NX + j] = 2 * Rv[i, j]
        self.H = H
        self._H_np = np.array(ca.densify(H))
        # E maps r (2 (N + 1)) to the reference part of w: w_ref = E r.
        E = np.zeros((self.nw, 2 * (N + 1)))
        for k in range(N + 1):
            E[k * (NX + NV), 2 * k] = 1.0
            E[k * (NX + NV) + 1, 2 * k + 1] = 1.0
        self._E = E
        self._HE = ca.DM(ca.sparsify(ca.DM(self._H_np @ E)))

    def _hessian_aug(self, G: Any) -> Any:
        """H = 2 blockdiag(stage blocks) of the augmented OCP for the mixer G (DM, or SX on the symbols).

        Stage k < N over [x_o, v]: Q on x, nothing on the lagged input m, and the rate penalty
        (G v - c)' W (G v - c) on the previous command c and v, with R on G v; stage N: gamma Q on x.
        """
        s, N, nx, aug = self.s, self.N, self.nx, self.aug
        assert aug is not None
        n = nx + NV
        Gm = G if isinstance(G, ca.SX) else ca.DM(G)
        H = ca.SX(self.nw, self.nw) if isinstance(G, ca.SX) else ca.DM(self.nw, self.nw)
        Rv = ca.mtimes([Gm.T, ca.diag(ca.DM(s.R)), Gm])
        W = ca.diag(ca.DM(aug.rate_weight))
        c0 = NX + aug.na  # the previous command's place in x_o
        for k in range(N + 1):
            i0 = k * n
            for i in range(NX):
                H[i0 + i, i0 + i] = 2 * s.Q[i] * (s.gamma if k == N else 1.0)
            if k == N:
                continue
            Rk = Rv
            if aug.nr:
                Rk = Rv + ca.mtimes([Gm.T, W, Gm])
                cross = -ca.mtimes(W, Gm)  # d^2 / dc dv
                for i in range(NV):
                    H[i0 + c0 + i, i0 + c0 + i] = 2 * aug.rate_weight[i]
                    for j in range(NV):
                        H[i0 + c0 + i, i0 + nx + j] = 2 * cross[i, j]
                        H[i0 + nx + j, i0 + c0 + i] = 2 * cross[i, j]
            for i in range(NV):
                for j in range(NV):
                    H[i0 + nx + i, i0 + nx + j] = 2 * Rk[i, j]
        return H

    def _build_cost_aug(self) -> None:
        """The augmented OCP's Hessian and the blocks the direct path's HPIPM shim takes (Q diagonal, R, S)."""
        N, nx = self.N, self.nx
        n = nx + NV
        H = self._hessian_aug(self.G)
        self.H = ca.sparsify(H)
        self._H_np = np.array(ca.densify(H))
        blk = [self._H_np[k * n : k * n + n, k * n : k * n + n] / 2 for k in range(N)]
        last = self._H_np[N * n :, N * n :] / 2
        Qs = [b[:nx, :nx] for b in blk] + [last]
        for Qk in Qs:  # the shim takes Q as a diagonal
            assert np.count_nonzero(Qk - np.diag(np.diag(Qk))) == 0
        self.stage_state_weights = np.array([np.diag(Qk) for Qk in Qs])
        self.input_weight = blk[0][nx:, nx:]
        #: The stage cross block S (2, nx_o) = d^2 cost / dv dx_o / 2 (HPIPM's S), the same at every stage.
        self.cross_weight = blk[0][nx:, :nx]
        E = np.zeros((self.nw, 2 * (N + 1)))
        for k in range(N + 1):
            E[k * n, 2 * k] = 1.0
            E[k * n + 1, 2 * k + 1] = 1.0
        self._E = E
        self._HE = ca.DM(ca.sparsify(ca.DM(self._H_np @ E)))
        # where the steady-state target goes in w: the inputs v (G^-1 u_s) and the previous commands (u_s)
        Tv, Tc = np.zeros((self.nw, 2)), np.zeros((self.nw, 2))
        c0 = NX + self.aug.na if self.aug is not None else NX
        for k in range(N):
            Tv[k * n + nx : k * n + nx + 2, :] = np.eye(2)
            if self.aug is not None and self.aug.nr:
                Tc[k * n + c0 : k * n + c0 + 2, :] = np.eye(2)
        self._Tv, self._Tc = Tv, Tc

    def _target(self, sym: Any, d: Any) -> tuple[Any, Any]:
        """(v_s, u_s): the steady-state target in the decision inputs and in [T, M] (zeros unless offset-free)."""
        aug = self.aug
        assert aug is not None
        if not aug.offset_free:
            return ca.DM.zeros(2), ca.DM.zeros(2)
        pp = self.params if sym is None else sym
        u_s = aug.target(pp, d)
        if self.s.input_set == "motors":
            a1 = pp.a1
            v_s = ca.vertcat(0.5 * (u_s[0] - u_s[1] / a1), 0.5 * (u_s[0] + u_s[1] / a1))
        else:
            v_s = u_s
        return v_s, u_s

    @property
    def disturbance(self) -> np.ndarray:
        """The disturbance estimate (2,) the functions are called with (zeros unless offset-free)."""
        return np.array(self._dargs[0].nonzeros()) if self._dargs else np.zeros(2)

    def w_reference(self, r: np.ndarray) -> np.ndarray:
        """The reference of w (nw,) for r: positions from r, the target (offset-free) on the inputs."""
        v_s, u_s = self._target(None, self._dargs[0])
        return (self._E @ np.asarray(r, float).ravel() + self._Tv @ np.array(v_s).ravel()
                + self._Tc @ np.array(u_s).ravel())

    def set_disturbance(self, d: Any) -> None:
        """The disturbance estimate (2,) the next preparation uses (offset-free); ignored otherwise."""
        if self.aug is not None:
            self._dargs = (ca.DM(d),)

    def _functions_aug(self) -> list[ca.Function]:
        """:meth:`_functions` for the augmented model (:mod:`uavrig.nmpc.augment`).

        The same four functions, on the augmented stage (x_o, v); ``lin``, ``prep`` and ``shift_prep``
        take the disturbance estimate d (2,) as a last input (after p when parametric): the stage's
        prediction adds it to the input and, offset-free, the input cost is about the target
        u_s(d) (:meth:`_target`).
        """
        aug = self.aug
        assert aug is not None
        N, nx = self.N, self.nx
        w, r, pm, X, V, X_next = _horizon_symbols(N, nx, self.nw, self._sym is not None)
        dm = ca.MX.sym("d", 2)
        sym = self._sym
        pnames = ["p"] * len(pm)
        if sym is None:
            FJ = aug.ocp_stage(model_jacobian(self.params), [], self.s.substeps, self.G)
            Xn, J = FJ.map("FJ_map", "serial", N, [2], [])(X, V, dm)
            H = self.H
            ds = ca.SX.sym("d", 2)
            ts = ca.Function("uavrig_nmpc_target", [ds], list(self._target(None, ds)))
            v_s, u_s = ts(dm)
        else:
            G = mixer(sym) if self.s.input_set == "motors" else ca.DM(self.G)
            FJ = aug.ocp_stage(model_jacobian(sym), [sym.sym], self.s.substeps, G)
            Xn, J = FJ.map("FJ_map", "serial", N, [2, 3], [])(X, V, dm, pm[0])
            ds = ca.SX.sym("d", 2)
            outs = list(self._target(sym, ds))
            if self.s.input_set == "motors":
                outs.append(self._hessian_aug(G))
            ts = ca.Function("uavrig_nmpc_target", [sym.sym, ds], outs)
            res = ts(pm[0], dm)
            v_s, u_s = res[0], res[1]
            H = res[2] if self.s.input_set == "motors" else self.H
        lbw, ubw = ca.DM(self.lbw), ca.DM(self.ubw)
        if sym is not None and self.s.input_set == "motors":
            data = ca.Function("uavrig_nmpc_param_bounds", [sym.sym], list(self._parametric_data())[1:])
            lbw, ubw = data(pm[0])
        gaps, A = _gap_jacobian(Xn, X_next, J, N, nx, self.nw)
        Tv, Tc = ca.DM(ca.sparsify(ca.DM(self._Tv))), ca.DM(ca.sparsify(ca.DM(self._Tc)))
        E = ca.DM(ca.sparsify(ca.DM(self._E)))

        def w_ref(rr: Any) -> Any:
            return ca.mtimes(E, rr) + ca.mtimes(Tv, v_s) + ca.mtimes(Tc, u_s)

        g = ca.densify(ca.mtimes(H, w - w_ref(r)))  # dense: the lagged input has no weight
        ins, names = [w, r, *pm, dm], ["w", "r", *pnames, "d"]
        lin = ca.Function("uavrig_nmpc_lin", ins, [A, g, -gaps], names, ["A", "g", "b"])
        A1, g1, b1 = lin(*ins)
        prep = ca.Function("uavrig_nmpc_prep", ins, [A1, g1, b1, lbw - w, ubw - w], names,
                           ["A", "g", "b", "lbx", "ubx"])
        F = FJ.slice("F", list(range(FJ.n_in())), [0])
        ws = _shifted(w, N, nx, lambda x_last, v_last: F(x_last, v_last, dm, *pm))
        shift_prep = _shift_prep_function(w, r, ws, w_ref, H, prep, [*pm, dm], [*pnames, "d"])
        return [lin, prep, shift_prep, _fix_x0_function(w, nx)]

    def _parametric_data(self) -> tuple[Any, ...]:
        """The Hessian H and the bounds lbw, ubw on the symbolic parameters (what the motor set's depend on).

        The box set's are constants; the motor set's input weight G' R G depends on a1 and its input
        bounds on thrust_max.
        """
        assert self._sym is not None
        H, lbw, ubw = ca.SX(self.H), ca.SX(ca.DM(self.lbw)), ca.SX(ca.DM(self.ubw))
        if self.s.input_set == "motors":
            G = mixer(self._sym)
            Rv = ca.mtimes([G.T, ca.diag(ca.DM(self.s.R)), G])
            for k in range(self.N):
                i0 = k * (NX + NV) + NX
                for i in range(NV):
                    for j in range(NV):
                        H[i0 + i, i0 + j] = 2 * Rv[i, j]
            for i in self._v_idx:
                ubw[int(i)] = self._sym.thrust_max
        return H, lbw, ubw

    def _functions(self) -> list[ca.Function]:
        """The four QP-data functions, generated into one C library.

        ``lin(w, r) -> (A, g, b)``: A (8 N, nw) the sparse Jacobian of the gaps F(x_k, v_k) - x_{k+1},
        g (nw,) = H (w - E r) the cost gradient, b (8 N,) = -gaps, the right-hand side of A dw = b.
        ``prep(w, r) -> (A, g, b, lbx, ubx)``: the same with the bounds on the step dw, lbw - w and
        ubw - w (the x_0 block is set by ``fix_x0`` once the state is known).
        ``shift_prep(w, r_now, r) -> (cost, w_s, A, g, b, lbx, ubx)``: the objective of w for the
        reference r_now, the warm start w_s = :meth:`shift` (w) and ``prep(w_s, r)`` in one call: the
        real-time iteration's preparation phase for the next sample (reference r).
        ``fix_x0(lbx, ubx, w, x0) -> (lbx, ubx)``: the x_0 block of the step bounds set to x0 - w_0.

        With ``parametric`` the first three take the parameter vector p (:data:`PARAM_NAMES`) as a
        last input, and the generated code holds no parameter value.
        """
        N = self.N
        w, r, pm, X, V, X_next = _horizon_symbols(N, NX, self.nw, self._sym is not None)
        sym = self._sym
        pnames = ["p"] * len(pm)
        # Stage Jacobians [dF/dx, dF/dv] from one SX function mapped over the horizon, placed in the
        # block-banded gap Jacobian [... J_k  -I ...] (rows 8k..8k+7, columns of x_k, v_k, x_{k+1}).
        if sym is None:
            FJ = stage_function(self.params, self.s.Ts, self.s.substeps, self.G)
            Xn, J = FJ.map(N)(X, V)
            F = self.F
            H, lbw, ubw = self.H, ca.DM(self.lbw), ca.DM(self.ubw)
        else:
            G = mixer(sym) if self.s.input_set == "motors" else ca.DM(self.G)
            FJ = stage_function(sym, self.s.Ts, self.s.substeps, G)
            Xn, J = FJ.map("FJ_map", "serial", N, [2], [])(X, V, pm[0])  # p is shared, not mapped
            F = discrete_dynamics(sym, self.s.Ts, self.s.substeps, G)
            if self.s.input_set == "motors":
                data = ca.Function("uavrig_nmpc_param_data", [sym.sym], list(self._parametric_data()))
                H, lbw, ubw = data(pm[0])
            else:
                H, lbw, ubw = self.H, ca.DM(self.lbw), ca.DM(self.ubw)
        gaps, A = _gap_jacobian(Xn, X_next, J, N, NX, self.nw)
        g = ca.mtimes(H, w) - ca.mtimes(self._HE, r)
        lin = ca.Function(
            "uavrig_nmpc_lin", [w, r, *pm], [A, g, -gaps], ["w", "r", *pnames], ["A", "g", "b"]
        )
        A1, g1, b1 = lin(w, r, *pm)
        prep = ca.Function(
            "uavrig_nmpc_prep",
            [w, r, *pm],
            [A1, g1, b1, lbw - w, ubw - w],
            ["w", "r", *pnames],
            ["A", "g", "b", "lbx", "ubx"],
        )
        # shift: drop stage 0, keep the last input, propagate x_N by F with it
        ws = _shifted(w, N, NX, lambda x_last, v_last: F(x_last, v_last, *pm))
        # the objective at w for the reference r_now (what the plan w costs; logged per step)
        E = ca.DM(ca.sparsify(ca.DM(self._E)))
        shift_prep = _shift_prep_function(w, r, ws, lambda r_now: ca.mtimes(E, r_now), H, prep, pm, pnames)
        return [lin, prep, shift_prep, _fix_x0_function(w, NX)]

    # ----- helpers on w -----
    def states(self, w: np.ndarray) -> np.ndarray:
        """Predicted states (N + 1, 8) in w."""
        return np.asarray(w).ravel()[self._x_idx].reshape(self.N + 1, self.nx)

    def decision_inputs(self, w: np.ndarray) -> np.ndarray:
        """Decision inputs v (N, 2) in w ([T, M] for box, [T_l, T_r] for motors)."""
        return np.asarray(w).ravel()[self._v_idx].reshape(self.N, NV)

    def inputs(self, w: np.ndarray) -> np.ndarray:
        """Planned inputs u = [T, M] (N, 2) in w."""
        return self.decision_inputs(w) @ self.G.T

    def pack(self, X: np.ndarray, V: np.ndarray) -> np.ndarray:
        """W (nw,) from states X (N + 1, 8) and decision inputs V (N, 2)."""
        w = np.empty(self.nw)
        w[self._x_idx] = np.asarray(X, float).ravel()
        w[self._v_idx] = np.asarray(V, float).ravel()
        return w

    def v_from_u(self, u: np.ndarray) -> np.ndarray:
        """Decision input v (2,) that gives u = [T, M] (2,)."""
        return np.linalg.solve(self.G, np.asarray(u, float))

    def initial_guess(self, x0: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Initial guess w (nw,) holding state x0 (8,) over the horizon with input u (hover by default)."""
        u = np.array(self.params.u_hover) if u is None else np.asarray(u, float)
        w = np.empty(self.nw)
        w[self._x_idx] = np.tile(np.asarray(x0, float).ravel(), self.N + 1)
        w[self._v_idx] = np.tile(self.v_from_u(u), self.N)
        return w

    def shift(self, w: np.ndarray) -> np.ndarray:
        """Warm start: w (nw,) shifted one stage ahead; the last input is kept, x_N propagated by F."""
        w = np.asarray(w, float).ravel()
        out = np.empty_like(w)
        nx = self.nx
        n = nx + NV
        out[: (self.N - 1) * n] = w[n : self.N * n]
        v_last = w[(self.N - 1) * n + nx : self.N * n]
        x_last = w[self.N * n :]
        out[(self.N - 1) * n : (self.N - 1) * n + nx] = x_last
        out[(self.N - 1) * n + nx : self.N * n] = v_last
        out[self.N * n :] = np.asarray(self.F(x_last, v_last)).ravel()
        return out

    def reference_vector(self, reference: Any, t: float) -> np.ndarray:
        """Reference vector r (2 (N + 1),) from ``reference(t + k Ts)``, k = 0..N."""
        times = t + self.s.Ts * np.arange(self.N + 1)
        try:  # the scenario references are vectorized: one call for the whole horizon
            r = np.asarray(reference(times), float)
            if r.shape == (self.N + 1, 2):
                return r.ravel()
        except (TypeError, ValueError):
            pass
        return np.concatenate([np.asarray(reference(float(tk)), float).ravel()[:2] for tk in times])

    def cost(self, w: np.ndarray, r: np.ndarray) -> float:
        """Objective of eq. 65 at w (nw,) for reference r (2 (N + 1),)."""
        w = np.asarray(w, float).ravel()
        if self.aug is not None:
            e = w - self.w_reference(r)
            return float(0.5 * e @ self._H_np @ e)
        N, n = self.N, NX + NV
        X = np.empty((N + 1, NX))
        X[:N] = w[: N * n].reshape(N, n)[:, :NX]
        X[N] = w[N * n :]
        X[:, :2] -= np.asarray(r, float).reshape(N + 1, 2)
        V = w[: N * n].reshape(N, n)[:, NX:]
        return float(np.sum(self.stage_state_weights * X * X) + np.sum((V @ self.input_weight) * V))

    # ----- the QP and the SQP -----
    def prepare(self, w: np.ndarray | ca.DM, r: np.ndarray) -> tuple[ca.DM, ...]:
        """Preparation phase: the QP data (A, g, b, lbx, ubx) at the linearization point w (nw,)."""
        return tuple(self._prep(w, r, *self.param_args, *self._dargs))

    def shift_prepare(
        self, w: np.ndarray | ca.DM, r_now: np.ndarray, r_next: np.ndarray
    ) -> tuple[float, ca.DM, tuple[ca.DM, ...]]:
        """The real-time iteration's preparation for the next sample, in one compiled call.

        Returns (the objective of the plan w for the reference r_now, the warm start = w shifted one
        stage as in :meth:`shift`, the QP data there for the next sample's reference r_next).
        """
        cost, ws, *data = self.shift_prepare_fn(w, r_now, r_next, *self.param_args, *self._dargs)
        return float(cost), ws, tuple(data)

    def feedback(
        self,
        data: tuple[ca.DM, ...],
        w: np.ndarray | ca.DM,
        x0: np.ndarray | ca.DM,
        *,
        qp: ca.Function | None = None,
    ) -> QPResult:
        """Feedback phase: solve the QP of ``data`` (prepared at w (nw,)) with the initial state x0 (8,).

        ``qp`` is the QP solver to use (default :attr:`qp`, the real-time iteration's).
        """
        A, g, b, lbx, ubx = data
        lbx, ubx = self.fix_x0_fn(lbx, ubx, w, x0)
        return self.qp_step((A, g, b, lbx, ubx), qp=qp)

    def fix_x0(self, data: tuple[ca.DM, ...], w: np.ndarray | ca.DM, x0: np.ndarray | ca.DM) -> tuple[ca.DM, ...]:
        """The QP data of :meth:`prepare` (at w) with the x_0 block of its step bounds set to x0 - w_0."""
        A, g, b, lbx, ubx = data
        lbx, ubx = self.fix_x0_fn(lbx, ubx, w, x0)
        return A, g, b, lbx, ubx

    def qp_step(self, data: tuple[ca.DM, ...], *, qp: ca.Function | None = None) -> QPResult:
        """The QP of ``data`` (A, g, b, lbx, ubx) whose step bounds already hold the initial state (:meth:`fix_x0`)."""
        qp = self.qp if qp is None else qp
        A, g, b, lbx, ubx = data
        t0 = time.perf_counter()
        sol = qp(h=self.H, g=g, a=A, lba=b, uba=b, lbx=lbx, ubx=ubx)
        qp_time = time.perf_counter() - t0
        st = qp.stats()
        dx = sol["x"]
        # one reduction tells whether every entry is finite (a NaN or inf makes the sum of squares so)
        ok = bool(st.get("success", False)) and math.isfinite(float(ca.dot(dx, dx)))
        return QPResult(
            ok=ok,
            step=dx,
            status=qp_status_text(st.get("return_status", "")),
            qp_iterations=int(st.get("iter_count", 0) or 0),
            lam_a=sol["lam_a"],
            lam_bounds=sol["lam_x"],
            qp_time_s=qp_time,
        )

    def solve(
        self, x0: np.ndarray, r: np.ndarray, w0: np.ndarray | None = None, *, max_iter: int = 50, tol: float = 1e-9
    ) -> SolveResult:
        """Gauss-Newton SQP with full steps until the step's infinity norm is below ``tol``.

        Each QP is solved by :meth:`accurate_qp`, so the multipliers returned are the QP's.

        Args:
            x0: Initial state (8,).
            r: Reference vector (2 (N + 1),), see :meth:`reference_vector`.
            w0: Initial guess (nw,); x0 held with hover input by default.
            max_iter: Iteration limit.
            tol: Convergence tolerance on max |dw|.

        """
        t0 = time.perf_counter()
        w = self.initial_guess(x0) if w0 is None else np.array(w0, float)
        res = None
        step = math.inf
        qp = self.accurate_qp()
        for it in range(1, max_iter + 1):
            res = self.feedback(self.prepare(w, r), w, x0, qp=qp)
            if not res.ok:
                return SolveResult(False, w, res.lam_g, res.lam_x, it, math.inf, time.perf_counter() - t0, res.status)
            w = w + res.dw
            step = float(np.max(np.abs(res.dw)))
            if step < tol:
                return SolveResult(True, w, res.lam_g, res.lam_x, it, step, time.perf_counter() - t0, res.status)
        assert res is not None
        return SolveResult(False, w, res.lam_g, res.lam_x, max_iter, step, time.perf_counter() - t0, "max_iter")

    def kkt_residual(self, w: np.ndarray, r: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray) -> dict[str, float]:
        """Infinity norms of the KKT conditions at (w, lam) with x0 = w[:8] (CasADi sign convention).

        Returns a dict with ``stationarity`` |grad f + A' lam_g + lam_x| over the free variables
        (the x0 block is fixed by equal bounds), ``feasibility`` (gaps), ``bounds`` (bound
        violation) and ``complementarity`` max |lam_x| * distance to the bound it belongs to.
        """
        A, g, b = (np.array(ca.densify(m)) if isinstance(m, ca.DM) else m for m in self.lin(w, r))
        g, b = g.ravel(), b.ravel()
        grad = g + A.T @ lam_g + lam_x
        stat = float(np.max(np.abs(grad[NX:])))
        feas = float(np.max(np.abs(b)))
        bnd = float(max(np.max(self.lbw[NX:] - w[NX:]), np.max(w[NX:] - self.ubw[NX:]), 0.0))
        dist = np.where(lam_x < 0, w - self.lbw, self.ubw - w)
        comp = float(np.max(np.abs(lam_x[NX:]) * np.abs(dist[NX:])))
        return {"stationarity": stat, "feasibility": feas, "bounds": bnd, "complementarity": comp}
