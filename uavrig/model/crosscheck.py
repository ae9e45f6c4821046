"""The model cross-check: the MuJoCo plant and the analytic model describe the same rig.

Three rows, each with a threshold:

(a) Jacobians at hover: relative Frobenius error of A_c and of B_c, MuJoCo (``mjd_transitionFD``)
    vs analytic (CasADi AD), each <= 1e-5.
(b) Free response from x0 = [0, 0, 0, 0.2, 0, 0, 0, 0] at hover thrust for 10 s (thesis Fig. 10):
    MuJoCo vs the analytic model integrated by scipy (DOP853, rtol 1e-10); largest error of each
    position over the run <= 1e-3 (m or rad). The rig's travel limits are lifted for this row: in
    this response x drifts past the +-1 m rail end after about 8.5 s, and the analytic model has no
    end stops, so with the limits in place the two would differ for a known, reported reason.
(c) Linear vs nonlinear from phi0 = 0.02 rad for 5 s: the discrete linear model's response vs the
    MuJoCo response sampled at Ts; the largest error of x, theta and phi over the run, relative to
    the largest |phi|, <= 1 %. y, which sinks by a second-order effect that no linear model shows,
    is reported, not judged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from uavrig.model import equations as model
from uavrig.model.linearize import TS_DEFAULT, analytic_jacobians, discretize, mujoco_jacobians
from uavrig.model.plant import DEFAULT_INTEGRATOR, DEFAULT_TIMESTEP, Plant
from uavrig.params import Params

JACOBIAN_TOL = 1e-5
FREE_RESPONSE_TOL = 1e-3
LINEAR_REL_TOL = 0.01
FREE_X0 = np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
FREE_DURATION = 10.0
LINEAR_PHI0 = 0.02
LINEAR_DURATION = 5.0
_POS = ("x", "y", "theta", "phi")
_FREE_SAMPLE = 0.01  # compare the free responses every 10 ms


@dataclass
class CheckRow:
    """One row of the cross-check table."""

    name: str
    value: float
    threshold: float | None
    passed: bool | None  # None: reported, not judged
    detail: str = ""


@dataclass
class CheckReport:
    """The whole cross-check, as printed by ``uavrig check``."""

    rows: list[CheckRow]
    jacobian_rel_err_A: float
    jacobian_rel_err_B: float
    free_response_max_err: dict[str, float]
    linear_vs_nonlinear_rel_err: float
    linear_vs_nonlinear_per_axis: dict[str, float]
    timestep: float
    integrator: str

    @property
    def passed(self) -> bool:
        """True when every judged row passed."""
        return all(r.passed for r in self.rows if r.passed is not None)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``uavrig check --json``."""
        return {
            "jacobian_rel_err_A": self.jacobian_rel_err_A,
            "jacobian_rel_err_B": self.jacobian_rel_err_B,
            "free_response_max_err": self.free_response_max_err,
            "linear_vs_nonlinear_rel_err": self.linear_vs_nonlinear_rel_err,
            "linear_vs_nonlinear_per_axis": self.linear_vs_nonlinear_per_axis,
            "passed": self.passed,
            "physics": {"timestep": self.timestep, "integrator": self.integrator},
            "rows": [
                {"name": r.name, "value": r.value, "threshold": r.threshold, "passed": r.passed, "detail": r.detail}
                for r in self.rows
            ],
        }

    def table(self) -> str:
        """The report as an aligned text table."""
        lines = [
            f"uavrig model cross-check (MuJoCo {self.integrator}, physics step {self.timestep * 1e3:g} ms)",
            f"{'check':<50} {'value':>11} {'limit':>9}  result",
            "-" * 82,
        ]
        for r in self.rows:
            limit = f"{r.threshold:.0e}" if r.threshold is not None else "-"
            result = {True: "pass", False: "FAIL", None: "reported"}[r.passed]
            lines.append(f"{r.name:<50} {r.value:>11.3e} {limit:>9}  {result}")
            if r.detail:
                lines.append(f"    {r.detail}")
        lines.append("-" * 82)
        lines.append("PASSED" if self.passed else "FAILED")
        return "\n".join(lines)


def rel_frobenius(a: np.ndarray, b: np.ndarray) -> float:
    """||a - b||_F / ||b||_F."""
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def analytic_free_response(p: Params, x0: np.ndarray, times: np.ndarray, *, rtol: float = 1e-10) -> np.ndarray:
    """Analytic model at hover thrust from x0 (8,), sampled at ``times`` (K,) -> (K, 8) (scipy DOP853)."""
    u = np.array(p.u_hover)
    sol = solve_ivp(
        lambda _t, x: model.f(x, u, p), (0.0, float(times[-1])), x0, method="DOP853",
        rtol=rtol, atol=1e-12, t_eval=times,
    )
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.y.T


def mujoco_free_response(
    p: Params, x0: np.ndarray, duration: float, sample: float, *,
    timestep: float = DEFAULT_TIMESTEP, integrator: str = DEFAULT_INTEGRATOR,
) -> tuple[np.ndarray, np.ndarray, Plant]:
    """MuJoCo plant at hover thrust from x0, sampled every ``sample`` s -> (times (K,), states (K, 8), plant)."""
    plant = Plant(p, timestep=timestep, integrator=integrator, scene=False)
    plant.reset(x0)
    per = int(round(sample / timestep))
    if per < 1 or abs(per * timestep - sample) > 1e-9 * sample:
        raise ValueError(f"sample period {sample} s is not a multiple of the physics step {timestep} s")
    n = int(round(duration / sample))
    times = np.arange(n + 1) * sample
    xs = np.empty((n + 1, 8))
    xs[0] = plant.state()
    for k in range(1, n + 1):
        plant.step(per)
        xs[k] = plant.state()
    return times, xs, plant


def free_sample_period(timestep: float) -> float:
    """Comparison period of the free response: 10 ms when it is a multiple of the physics step, else the step."""
    return _FREE_SAMPLE if abs(round(_FREE_SAMPLE / timestep) * timestep - _FREE_SAMPLE) < 1e-12 else timestep


def free_response_error(
    p: Params | None = None, *, timestep: float = DEFAULT_TIMESTEP, integrator: str = DEFAULT_INTEGRATOR,
    duration: float = FREE_DURATION,
) -> dict[str, float]:
    """Row (b): largest |MuJoCo - analytic| of each position over the free response (travel limits lifted)."""
    p = (p or Params()).replace(travel=1e3)
    sample = free_sample_period(timestep)
    times, xs, _ = mujoco_free_response(p, FREE_X0, duration, sample, timestep=timestep, integrator=integrator)
    ref = analytic_free_response(p, FREE_X0, times)
    err = np.max(np.abs(xs[:, :4] - ref[:, :4]), axis=0)
    return {name: float(e) for name, e in zip(_POS, err, strict=True)}


def linear_vs_nonlinear(
    p: Params | None = None, *, Ts: float = TS_DEFAULT, timestep: float = DEFAULT_TIMESTEP,
    integrator: str = DEFAULT_INTEGRATOR,
) -> tuple[float, dict[str, float]]:
    """Row (c): discrete linear model vs MuJoCo from phi0 = 0.02 rad over 5 s.

    Returns:
        (largest error of x, theta, phi relative to max |phi|, per-axis relative errors incl. y).
    """
    p = p or Params()
    A_c, B_c = mujoco_jacobians(p)
    A_d, _ = discretize(A_c, B_c, Ts)
    x0 = np.zeros(8)
    x0[3] = LINEAR_PHI0
    times, xs, _ = mujoco_free_response(p, x0, LINEAR_DURATION, Ts, timestep=timestep, integrator=integrator)
    lin = np.empty_like(xs)
    lin[0] = x0
    for k in range(1, len(times)):
        lin[k] = A_d @ lin[k - 1]
    scale = float(np.max(np.abs(xs[:, 3])))
    per_axis = {name: float(np.max(np.abs(xs[:, i] - lin[:, i])) / scale) for i, name in enumerate(_POS)}
    judged = max(per_axis[a] for a in ("x", "theta", "phi"))
    return judged, per_axis


def run_check(
    p: Params | None = None, *, timestep: float = DEFAULT_TIMESTEP, integrator: str = DEFAULT_INTEGRATOR,
) -> CheckReport:
    """Run all rows of the cross-check for parameters ``p`` at the given physics step and integrator."""
    p = p or Params()
    A_mj, B_mj = mujoco_jacobians(p)
    A_an, B_an = analytic_jacobians(p)
    eA, eB = rel_frobenius(A_mj, A_an), rel_frobenius(B_mj, B_an)
    free = free_response_error(p, timestep=timestep, integrator=integrator)
    lin, lin_axes = linear_vs_nonlinear(p, timestep=timestep, integrator=integrator)
    rows = [
        CheckRow("(a) Jacobian A_c, MuJoCo vs analytic (rel. F)", eA, JACOBIAN_TOL, eA <= JACOBIAN_TOL),
        CheckRow("(a) Jacobian B_c, MuJoCo vs analytic (rel. F)", eB, JACOBIAN_TOL, eB <= JACOBIAN_TOL),
    ]
    for name in _POS:
        unit = "m" if name in ("x", "y") else "rad"
        rows.append(
            CheckRow(f"(b) free response 10 s, max |err| {name} [{unit}]", free[name], FREE_RESPONSE_TOL,
                     free[name] <= FREE_RESPONSE_TOL)
        )
    rows[-1].detail = "MuJoCo vs scipy DOP853 rtol 1e-10, phi0 = 0.2 rad, hover thrust, travel limits lifted"
    rows.append(
        CheckRow("(c) linear vs MuJoCo, x/theta/phi (rel. max|phi|)", lin, LINEAR_REL_TOL, lin <= LINEAR_REL_TOL,
                 "per axis: " + ", ".join(f"{a} {lin_axes[a]:.2e}" for a in ("x", "theta", "phi")))
    )
    rows.append(
        CheckRow("(c) linear vs MuJoCo, y (rel. max|phi|)", lin_axes["y"], None, None,
                 "y sinks by a second-order effect no linear model shows")
    )
    return CheckReport(
        rows=rows, jacobian_rel_err_A=eA, jacobian_rel_err_B=eB, free_response_max_err=free,
        linear_vs_nonlinear_rel_err=lin, linear_vs_nonlinear_per_axis=lin_axes,
        timestep=timestep, integrator=integrator,
    )
