"""The NMPC's optimal control problem (thesis eq. 65) by direct multiple shooting, and its solvers.

Problem, for a measured (estimated) state x0 and the reference r(t + k Ts), k = 0..N::

    min   sum_{k<N} e_k' Q e_k + u_k' R u_k  +  gamma e_N' Q e_N,   e_k = x_k - [r_x, r_y, 0, ..., 0]
    s.t.  x_{k+1} = F(x_k, u_k)          (RK4 on the analytic model, ``substeps`` steps per Ts)
          x_min <= x_k <= x_max, k = 1..N (eq. 64, hard bounds)
          u_k in U                        (``box`` or ``motors``)
          x_0 = x0

Discretization: explicit RK4 with ``substeps`` (default 2) steps per sample. Collocation would add
4-8 times the variables and make every QP bigger for no gain here: the dynamics are smooth and
non-stiff (fastest mode about 6 rad/s): over 50 random states and inputs across the bounds, one
sample of RK4 x2 was off a tight ODE solution by 5e-7 (median) and 3.5e-6 (worst) in any state entry
(RK4 x1: 9e-6 and 1e-4; x4: 3e-8 and 3e-7), while x2 keeps the compiled Jacobians small; and the
multiple-shooting form keeps the stage-wise structure the Riccati QP solver needs.

Input sets: ``box`` is the thesis's |T| <= T_max (35 N), |M| <= M_max (1 N m), kept exactly as eq. 64
states it (so T >= -35 N, which no propeller can give; the plant clips); ``motors`` is the feasible
polytope 0 <= T_l, T_r <= thrust_max with T = T_l + T_r, M = a1 (T_r - T_l). In the ``motors`` set the
decision variables are the motor thrusts v = [T_l, T_r] and u = G v (G the mixer), so the polytope is a
plain box in v and the cost is v' (G' R G) v: the same problem, without general constraints.

Solver: a Gauss-Newton SQP (the cost is a linear least-squares term, so Gauss-Newton is the exact
Hessian of the cost and drops only the constraint curvature), each QP solved by HPIPM's Riccati
interior point method on the stage-wise variable order w = [x0, v0, x1, v1, ..., x_N]. The linear
algebra of the QP data (gap constraints, their Jacobians, the gradient) is one CasADi function
built from ``F.map(N)`` and compiled to C (cached by :mod:`uavrig.nmpc.cache`). The controller
uses it as a real-time iteration (one QP per sample from the shifted previous solution);
:meth:`OCP.solve` iterates to convergence.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from uavrig import coords, model
from uavrig.nmpc import cache
from uavrig.params import Params

NX = coords.NX
NV = coords.NU  # decision inputs per stage: u = [T, M] (box) or the motor thrusts [T_l, T_r] (motors)
INPUT_SETS: tuple[str, ...] = ("box", "motors")
#: Eq. 64 state bounds, x_max = -x_min.
X_MAX: tuple[float, ...] = coords.STATE_BOUNDS
Q_THESIS: tuple[float, ...] = (100.0, 100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 10.0)
R_THESIS: tuple[float, float] = (0.001, 0.001)


@dataclass(frozen=True, kw_only=True)
class OCPSettings:
    """Everything that defines the OCP.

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

    N: int = 30
    Ts: float = 0.05
    Q: tuple[float, ...] = Q_THESIS
    R: tuple[float, ...] = R_THESIS
    gamma: float = 20.0
    input_set: str = "box"
    substeps: int = 2
    x_max: tuple[float, ...] = X_MAX
    T_max: float = 35.0
    M_max: float = 1.0

    def __post_init__(self) -> None:
        def tup(name: str, n: int) -> None:
            val = tuple(float(v) for v in np.asarray(getattr(self, name), dtype=float).ravel())
            if len(val) != n or not all(math.isfinite(v) and v >= 0 for v in val):
                raise ValueError(f"NMPC setting '{name}' must be {n} finite non-negative numbers, got {val}")
            object.__setattr__(self, name, val)

        tup("Q", NX)
        tup("R", 2)
        tup("x_max", NX)
        if not (isinstance(self.N, int | np.integer) and self.N >= 1):
            raise ValueError(f"NMPC setting 'N' must be a positive integer, got {self.N!r}")
        if not (isinstance(self.substeps, int | np.integer) and self.substeps >= 1):
            raise ValueError(f"NMPC setting 'substeps' must be a positive integer, got {self.substeps!r}")
        if self.input_set not in INPUT_SETS:
            raise ValueError(f"NMPC setting 'input_set' must be one of {INPUT_SETS}, got {self.input_set!r}")
        for name in ("Ts", "gamma", "T_max", "M_max"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"NMPC setting '{name}' must be a positive number, got {v!r}")


@dataclass
class QPResult:
    """Outcome of one QP (one SQP iteration).

    Attributes:
        ok: The QP solver reported success and the step is finite.
        dw: Step in w (nw,).
        status: The QP solver's status text.
        qp_iterations: Interior-point iterations of the QP solver.
        lam_a: The solver's multipliers of the gap constraints, as it returned them (casadi DM);
            read them as numpy through :attr:`lam_g`.
        lam_bounds: The solver's multipliers of the variable bounds (casadi DM); see :attr:`lam_x`.

    The multipliers stay casadi matrices until asked for: converting a vector to numpy costs about
    20 us here, and the real-time iteration never reads them (only :meth:`OCP.solve` does).
    """

    ok: bool
    dw: np.ndarray
    status: str
    qp_iterations: int = 0
    lam_a: Any = field(default=None, repr=False)
    lam_bounds: Any = field(default=None, repr=False)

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
    history: list[float] = field(default_factory=list)


#: HPIPM's return codes (hpipm_common.h), as CasADi's hpipm interface reports them.
HPIPM_STATUS: dict[int, str] = {
    0: "success",
    1: "maximum number of iterations reached (infeasible, e.g. a state bound that cannot be met?)",
    2: "minimum step length reached",
    3: "NaN in the computation",
    4: "inconsistent equality constraints",
}


def qp_status_text(status: Any) -> str:
    """Readable text of a QP solver status (HPIPM's integer codes, or the solver's own text)."""
    try:
        code = int(status)
    except (TypeError, ValueError):
        return str(status)
    text = HPIPM_STATUS.get(code)
    return f"HPIPM status {code}: {text}" if text else f"HPIPM status {code}"


def discrete_model(params: Params, Ts: float, substeps: int, G: np.ndarray | None = None) -> ca.Function:
    """``F(x[8], v[2]) -> x_next[8]``: ``substeps`` explicit RK4 steps over Ts of the analytic model, u = G v.

    The input is held over the interval (zero-order hold, as the plant applies it). ``G`` defaults to
    the identity (v = u = [T, M]); the mixer matrix makes v the motor thrusts [T_l, T_r].
    """
    f = model.casadi_f(params)
    x = ca.SX.sym("x", NX)
    v = ca.SX.sym("v", NV)
    u = v if G is None else ca.mtimes(ca.DM(G), v)
    h = Ts / substeps
    xk = x
    for _ in range(substeps):
        k1 = f(xk, u)
        k2 = f(xk + h / 2 * k1, u)
        k3 = f(xk + h / 2 * k2, u)
        k4 = f(xk + h * k3, u)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("F", [x, v], [xk], ["x", "v"], ["x_next"])


class OCP:
    """The multiple-shooting OCP of eq. 65 with its compiled QP data and its HPIPM QP solver.

    Args:
        params: Rig parameters (the analytic model).
        settings: The OCP's settings.
        compile: Compile the QP data function to C (cached); False runs it in CasADi's VM.
        qp_options: Options for HPIPM (CasADi's ``hpipm`` dict, for example ``{"iter_max": 30}``),
            merged over the default ``{"mode": "speed"}``.

    Variables: w (nw,) = [x_0, v_0, ..., x_{N-1}, v_{N-1}, x_N], nw = N (8 + 2) + 8; v = u for ``box``,
    v = [T_l, T_r] for ``motors``. The reference parameter r (2 (N + 1),) = [r_x(t), r_y(t), r_x(t + Ts),
    r_y(t + Ts), ...].
    """

    def __init__(
        self,
        params: Params,
        settings: OCPSettings,
        *,
        compile: bool = True,
        qp_options: dict[str, Any] | None = None,
    ) -> None:
        self.params = params
        self.s = settings
        N = settings.N
        self.N = N
        self.nw = N * (NX + NV) + NX
        self.G = coords.mixer_matrix(params.a1) if settings.input_set == "motors" else np.eye(2)
        self.F = self._discrete_dynamics()
        self._x_idx = np.array([k * (NX + NV) + i for k in range(N + 1) for i in range(NX)])
        self._v_idx = np.array([k * (NX + NV) + NX + i for k in range(N) for i in range(NV)])
        self._build_bounds()
        self._build_cost()
        lin = self._lin_function()
        self.compiled = False
        if compile:
            lin, self.compiled = cache.compiled(lin, label=f"NMPC N={N}, {settings.input_set}, RK4x{settings.substeps}")
        self.lin = lin
        self._a_sp = lin.sparsity_out(0)
        qp_opts: dict[str, Any] = {
            "N": N,
            "nx": [NX] * (N + 1),
            "nu": [NV] * N + [0],
            "ng": [0] * (N + 1),
            "hpipm": {"mode": "speed", **(qp_options or {})},
            "error_on_fail": False,
            "print_problem": False,
            "print_time": False,
        }
        self.qp = ca.conic("qp", "hpipm", {"h": self.H.sparsity(), "a": self._a_sp}, qp_opts)

    # ----- model and problem data -----
    def _discrete_dynamics(self) -> ca.Function:
        return discrete_model(self.params, self.s.Ts, self.s.substeps, self.G)

    def _build_bounds(self) -> None:
        s, p = self.s, self.params
        if s.input_set == "box":
            v_lo, v_hi = np.array([-s.T_max, -s.M_max]), np.array([s.T_max, s.M_max])
        else:
            v_lo, v_hi = np.zeros(2), np.full(2, p.thrust_max)
        self.v_lo, self.v_hi = v_lo, v_hi
        xm = np.array(s.x_max)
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
        hdiag = np.empty(self.nw)
        for k in range(N + 1):
            hdiag[k * (NX + NV) : k * (NX + NV) + NX] = np.array(s.Q) * (s.gamma if k == N else 1.0)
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

    def _lin_function(self) -> ca.Function:
        """``lin(w, r) -> (A, g, b)``: the QP data at the linearization point w.

        A (8 N, nw) sparse Jacobian of the gaps F(x_k, v_k) - x_{k+1}; g (nw,) = H (w - E r), the cost
        gradient; b (8 N,) = -gaps, the right-hand side of A dw = b.
        """
        N = self.N
        w = ca.MX.sym("w", self.nw)
        r = ca.MX.sym("r", 2 * (N + 1))
        Z = ca.reshape(w[: N * (NX + NV)], NX + NV, N)
        X, V = Z[:NX, :], Z[NX:, :]
        X_next = ca.horzcat(X[:, 1:], w[N * (NX + NV) :])
        # Stage Jacobians [dF/dx, dF/dv] from one SX function mapped over the horizon (half the cost of
        # differentiating the mapped MX expression), placed in the block-banded gap Jacobian
        # [... J_k  -I ...] (rows 8k..8k+7, columns of x_k, v_k and x_{k+1}).
        x = ca.SX.sym("x", NX)
        v = ca.SX.sym("v", NV)
        xn = self.F(x, v)
        FJ = ca.Function("FJ", [x, v], [xn, ca.jacobian(xn, ca.vertcat(x, v))])
        Xn, J = FJ.map(N)(X, V)
        gaps = ca.vec(Xn - X_next)
        n = NX + NV
        blocks = ca.diagcat(*[J[:, k * n : (k + 1) * n] for k in range(N)])
        minus_I = ca.DM(ca.Sparsity(N * NX, self.nw))
        for k in range(N):
            for i in range(NX):
                minus_I[k * NX + i, (k + 1) * n + i] = -1.0
        A = ca.horzcat(blocks, ca.MX(N * NX, NX)) + minus_I
        g = ca.mtimes(self.H, w) - ca.mtimes(self._HE, r)
        return ca.Function("uavrig_nmpc_lin", [w, r], [A, g, -gaps], ["w", "r"], ["A", "g", "b"])

    # ----- helpers on w -----
    def states(self, w: np.ndarray) -> np.ndarray:
        """Predicted states (N + 1, 8) in w."""
        return np.asarray(w)[self._x_idx].reshape(self.N + 1, NX)

    def decision_inputs(self, w: np.ndarray) -> np.ndarray:
        """Decision inputs v (N, 2) in w ([T, M] for box, [T_l, T_r] for motors)."""
        return np.asarray(w)[self._v_idx].reshape(self.N, NV)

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
        w[self._x_idx] = np.tile(np.asarray(x0, float), self.N + 1)
        w[self._v_idx] = np.tile(self.v_from_u(u), self.N)
        return w

    def shift(self, w: np.ndarray) -> np.ndarray:
        """Warm start: w (nw,) shifted one stage ahead; the last input is kept, x_N propagated by F."""
        out = np.empty_like(w)
        n = NX + NV
        out[: (self.N - 1) * n] = w[n : self.N * n]
        v_last = w[(self.N - 1) * n + NX : self.N * n]
        x_last = w[self.N * n :]
        out[(self.N - 1) * n : (self.N - 1) * n + NX] = x_last
        out[(self.N - 1) * n + NX : self.N * n] = v_last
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
        e = np.asarray(w, float) - self._E @ np.asarray(r, float)
        return float(0.5 * e @ self._H_np @ e)

    # ----- the QP and the SQP -----
    def prepare(self, w: np.ndarray, r: np.ndarray) -> tuple[ca.DM, ca.DM, ca.DM]:
        """Preparation phase: the QP data (A, g, b) at the linearization point w (nw,)."""
        A, g, b = self.lin(w, r)
        return A, g, b

    def feedback(self, data: tuple[ca.DM, ca.DM, ca.DM], w: np.ndarray, x0: np.ndarray) -> QPResult:
        """Feedback phase: solve the QP at w (nw,) with the initial state fixed to x0 (8,)."""
        A, g, b = data
        lbx = self.lbw - w
        ubx = self.ubw - w
        d0 = np.asarray(x0, float) - w[:NX]
        lbx[:NX] = d0
        ubx[:NX] = d0
        sol = self.qp(h=self.H, g=g, a=A, lba=b, uba=b, lbx=lbx, ubx=ubx)
        st = self.qp.stats()
        dw = np.asarray(sol["x"]).ravel()
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(dw)))
        return QPResult(
            ok=ok,
            dw=dw,
            status=qp_status_text(st.get("return_status", "")),
            qp_iterations=int(st.get("iter_count", 0) or 0),
            lam_a=sol["lam_a"],
            lam_bounds=sol["lam_x"],
        )

    def solve(
        self, x0: np.ndarray, r: np.ndarray, w0: np.ndarray | None = None, *, max_iter: int = 50, tol: float = 1e-9
    ) -> SolveResult:
        """Gauss-Newton SQP with full steps until the step's infinity norm is below ``tol``.

        Args:
            x0: Initial state (8,).
            r: Reference vector (2 (N + 1),), see :meth:`reference_vector`.
            w0: Initial guess (nw,); x0 held with hover input by default.
            max_iter: Iteration limit.
            tol: Convergence tolerance on max |dw|.

        """
        t0 = time.perf_counter()
        w = self.initial_guess(x0) if w0 is None else np.array(w0, float)
        hist: list[float] = []
        res = None
        for it in range(1, max_iter + 1):
            res = self.feedback(self.prepare(w, r), w, x0)
            if not res.ok:
                return SolveResult(False, w, res.lam_g, res.lam_x, it, math.inf, time.perf_counter() - t0, res.status)
            w = w + res.dw
            step = float(np.max(np.abs(res.dw)))
            hist.append(step)
            if step < tol:
                return SolveResult(True, w, res.lam_g, res.lam_x, it, step, time.perf_counter() - t0, res.status, hist)
        assert res is not None
        return SolveResult(
            False, w, res.lam_g, res.lam_x, max_iter, hist[-1], time.perf_counter() - t0, "max_iter", hist
        )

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

    # ----- the baseline -----
    def ipopt_baseline(self, *, ipopt_options: dict[str, Any] | None = None) -> IpoptOCP:
        """The same problem written with ``casadi.Opti`` and IPOPT (the thesis's way)."""
        return IpoptOCP(self, ipopt_options=ipopt_options)


class IpoptOCP:
    """The OCP of an :class:`OCP` as a ``casadi.Opti`` problem solved by IPOPT, cold-started each call.

    Cold start: the initial guess holds x0 over the horizon with the hover input, as a fresh solve
    with no memory of the previous step would.
    """

    def __init__(self, ocp: OCP, *, ipopt_options: dict[str, Any] | None = None) -> None:
        self.ocp = ocp
        N, s = ocp.N, ocp.s
        opti = ca.Opti()
        X = opti.variable(NX, N + 1)
        V = opti.variable(NV, N)
        x0 = opti.parameter(NX)
        r = opti.parameter(2, N + 1)
        Qm = ca.diag(ca.DM(s.Q))
        Rv = ca.DM(ocp.G.T @ np.diag(s.R) @ ocp.G)
        J = 0
        for k in range(N + 1):
            e = X[:, k] - ca.vertcat(r[:, k], ca.DM.zeros(NX - 2))
            J += (s.gamma if k == N else 1.0) * ca.bilin(Qm, e, e)
            if k < N:
                J += ca.bilin(Rv, V[:, k], V[:, k])
                opti.subject_to(X[:, k + 1] == ocp.F(X[:, k], V[:, k]))
        opti.minimize(J)
        opti.subject_to(X[:, 0] == x0)
        xm = np.array(s.x_max)
        opti.subject_to(opti.bounded(-xm, X[:, 1:], xm))
        opti.subject_to(opti.bounded(ocp.v_lo, V, ocp.v_hi))
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
        opts.update(ipopt_options or {})
        opti.solver("ipopt", opts)
        self.opti, self.X, self.V, self.x0, self.r = opti, X, V, x0, r

    def solve(self, x0: np.ndarray, r: np.ndarray) -> tuple[bool, np.ndarray, int, float]:
        """Cold-started solve from x0 (8,) for reference r: (success, w (nw,), IPOPT iterations, seconds)."""
        ocp = self.ocp
        opti = self.opti
        opti.set_value(self.x0, x0)
        opti.set_value(self.r, np.asarray(r, float).reshape(ocp.N + 1, 2).T)
        w0 = ocp.initial_guess(x0)  # x0 held over the horizon with the hover input
        opti.set_initial(self.X, ocp.states(w0).T)
        opti.set_initial(self.V, ocp.decision_inputs(w0).T)
        t0 = time.perf_counter()
        try:
            sol = opti.solve()
            ok = True
            X, V = sol.value(self.X), sol.value(self.V)
        except RuntimeError:
            ok = False
            X, V = opti.debug.value(self.X), opti.debug.value(self.V)
        dt = time.perf_counter() - t0
        iters = int(opti.stats().get("iter_count", 0))
        return ok, ocp.pack(np.array(X).reshape(NX, ocp.N + 1).T, np.array(V).reshape(NV, ocp.N).T), iters, dt
