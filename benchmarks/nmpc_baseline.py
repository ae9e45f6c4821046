"""The NMPC benchmark's baseline: the same OCP written with ``casadi.Opti`` and solved by IPOPT, cold-started.

This is the anchor the speed of the real-time iteration is measured against (``benchmarks/nmpc.py``),
kept as the thesis's code solved it: the OCP of an :class:`uavrig.nmpc.ocp.OCP` (same model,
discretization, bounds, weights), a fresh IPOPT solve every sample from the estimate held over the
horizon with the hover input. Load it as ``benchmarks/nmpc_baseline.py:IpoptBaselineController``
(a controller file) or import the file (the tests do).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from uavrig.controllers.nmpc import NMPCController

from uavrig.controller import DesignModel
from uavrig.nmpc.ocp import NV, NX, OCP, stage_function


class IpoptOCP:
    """The OCP of an :class:`OCP` as a ``casadi.Opti`` problem solved by IPOPT, cold-started each call.

    Cold start: the initial guess holds x0 over the horizon with the hover input, as a fresh solve
    with no memory of the previous step would.
    """

    def __init__(self, ocp: OCP, *, ipopt_options: dict[str, Any] | None = None, stage: str = "thesis") -> None:
        self.ocp = ocp
        N, s = ocp.N, ocp.s
        F = ocp.F
        if stage == "explicit" and ocp.aug is None:
            # the same discretization with the model's explicit Cholesky solve (model_jacobian), as the
            # augmented OCP's stage is written: the same solution, a smaller graph for IPOPT to differentiate
            F = stage_function(ocp.params, s.Ts, s.substeps, ocp.G).slice("F", [0, 1], [0])
        elif stage not in ("thesis", "explicit"):
            raise ValueError(f"baseline stage must be 'thesis' or 'explicit', got {stage!r}")
        nx = ocp.nx
        opti = ca.Opti()
        X = opti.variable(nx, N + 1)
        V = opti.variable(NV, N)
        x0 = opti.parameter(nx)
        r = opti.parameter(2, N + 1)
        self.d = opti.parameter(2) if ocp.aug is not None else None
        self.w_ref = opti.parameter(ocp.nw) if ocp.aug is not None else None
        J = 0
        if ocp.aug is None:  # eq. 65 as printed
            Qm = ca.diag(ca.DM(s.Q))
            Rv = ca.DM(ocp.G.T @ np.diag(s.R) @ ocp.G)
            for k in range(N + 1):
                e = X[:, k] - ca.vertcat(r[:, k], ca.DM.zeros(NX - 2))
                J += (s.gamma if k == N else 1.0) * ca.bilin(Qm, e, e)
                if k < N:
                    J += ca.bilin(Rv, V[:, k], V[:, k])
                    opti.subject_to(X[:, k + 1] == F(X[:, k], V[:, k]))
        else:  # the model's additions: the OCP's own stage and its cost 0.5 (w - w_ref)' H (w - w_ref)
            w = ca.vertcat(*[ca.vertcat(X[:, k], V[:, k]) for k in range(N)], X[:, N])
            e = w - self.w_ref
            J = 0.5 * ca.bilin(ca.DM(ocp.H), e, e)
            for k in range(N):
                opti.subject_to(X[:, k + 1] == ocp.F_d(X[:, k], V[:, k], self.d))
        opti.minimize(J)
        opti.subject_to(X[:, 0] == x0)
        xm = np.asarray(ocp.ubw)[: nx]  # the state bounds (eq. 64; the additions' loose ones)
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
        if self.d is not None:  # the disturbance estimate and the reference of w this step's OCP has
            opti.set_value(self.d, np.asarray(ocp.disturbance, float))
            opti.set_value(self.w_ref, ocp.w_reference(r))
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
        return ok, ocp.pack(np.array(X).reshape(ocp.nx, ocp.N + 1).T, np.array(V).reshape(NV, ocp.N).T), iters, dt


class IpoptBaselineController(NMPCController):
    """The baseline of the benchmark: the same OCP solved by IPOPT through ``casadi.Opti``, cold-started.

    Each step solves eq. 65 from scratch (initial guess: the estimate held with the hover input), as
    the thesis's code did; same model, discretization, bounds, estimator and fallback logic as
    :class:`NMPCController`. Not registered as a plugin (``benchmarks/nmpc_baseline.py:IpoptBaselineController``).
    Its default time budget is unlimited (``budget_fraction`` 1e9) so that the pure solve times are
    measured; IPOPT's iteration count is logged as ``iterations``. ``baseline_stage: explicit`` writes the
    thesis's presets' stage with the model's explicit Cholesky solve instead of ``discrete_model``'s
    symbolic one (the same solution; see docs/nmpc.md).
    """

    name: ClassVar[str] = "nmpc-ipopt-baseline"
    description: ClassVar[str] = "NMPC baseline: IPOPT via casadi.Opti, cold start each step"
    _prepares: ClassVar[bool] = False

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        settings = {"budget_fraction": 1e9, "compile": False, **dict(settings)}
        stage = str(settings.pop("baseline_stage", "thesis"))
        super().__init__(design, settings)
        self.baseline = IpoptOCP(self.ocp, stage=stage)

    @classmethod
    def check_settings(cls, settings: Mapping[str, Any], *, Ts: float) -> None:
        """The NMPC's check, with the baseline's own ``baseline_stage`` ("thesis" or "explicit") taken out."""
        settings = dict(settings)
        stage = settings.pop("baseline_stage", "thesis")
        if stage not in ("thesis", "explicit"):
            raise ValueError(f"nmpc-ipopt-baseline: baseline_stage must be 'thesis' or 'explicit', got {stage!r}")
        super().check_settings(settings, Ts=Ts)

    def _solve(
        self, x0: Any, r: np.ndarray, guess: Any, data: tuple[Any, ...]
    ) -> tuple[bool, Any, int, int, str, float]:
        ok, w, iters, dt = self.baseline.solve(np.asarray(x0, dtype=float).ravel(), r)
        return (not ok), ca.DM(w), iters, 0, ("" if ok else "IPOPT failed"), dt
