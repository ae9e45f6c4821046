"""Metrics on synthetic signals whose rise time, settling time and overshoot are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavrig.params import Params
from uavrig.results import metrics
from uavrig.results.metrics import last_step, step_metrics, value_metrics
from uavrig.results.run import RunResult

DT = 1e-3  # sampling of the synthetic signals: crossings are interpolated, settling is sample-exact


def test_first_order_step() -> None:
    tau = 0.5
    t = np.arange(0.0, 10.0, DT)
    y = 0.5 * (1 - np.exp(-t / tau))  # step 0 -> 0.5 at t = 0
    m = step_metrics(t, y, t_step=0.0, r0=0.0, r1=0.5)
    # 10-90 % rise of a first-order lag: tau ln 9; interpolation error << DT
    assert m["rise_time"] == pytest.approx(tau * math.log(9), abs=1e-6)
    # enters the 2 % band at tau ln 50; the first sample inside is at most one DT later
    assert tau * math.log(50) <= m["settling_time"] <= tau * math.log(50) + DT + 1e-12
    assert m["overshoot_pct"] == 0.0
    assert m["final_error"] == pytest.approx(0.5 * math.exp(-t[-1] / tau), rel=1e-9)  # round-off only


def test_second_order_overshoot_and_delayed_negative_step() -> None:
    zeta, wn, t0 = 0.3, 4.0, 2.0
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 15.0, DT)
    s = np.clip(t - t0, 0.0, None)
    h = 1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * s))
    y = 0.2 - 0.5 * h  # step from 0.2 down to -0.3 at t0
    m = step_metrics(t, y, t_step=t0, r0=0.2, r1=-0.3)
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    # the peak is sampled every DT near a flat maximum: error O((wd DT)^2) of the step, far below 0.01 %
    assert m["overshoot_pct"] == pytest.approx(expected, abs=0.01)
    # settling must be after the 2 % envelope bound's lower part and before the envelope bound itself
    envelope = -math.log(0.02 * math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert 0.5 * envelope < m["settling_time"] <= envelope + DT


def test_never_settles_and_never_rises() -> None:
    t = np.arange(0.0, 5.0, DT)
    y = 0.5 + 0.1 * np.sin(3 * t)  # oscillates around the target, 20 % of the step: never within 2 %
    m = step_metrics(t, y, t_step=0.0, r0=0.0, r1=0.5)
    assert m["settling_time"] is None
    slow = step_metrics(t, 0.3 * t / 5.0, t_step=0.0, r0=0.0, r1=0.5)  # reaches only 60 %
    assert slow["rise_time"] is None and slow["settling_time"] is None and slow["overshoot_pct"] == 0.0


def test_axis_without_step_uses_given_band() -> None:
    t = np.arange(0.0, 4.0, DT)
    y = 0.02 * np.exp(-t)  # a 20 mm disturbance decaying to 0
    m = step_metrics(t, y, t_step=0.0, r0=0.0, r1=0.0, band=0.01)
    assert m["rise_time"] is None and m["overshoot_pct"] is None
    assert m["settling_time"] == pytest.approx(math.log(2), abs=DT)  # 0.02 e^-t = 0.01


def test_last_step_detection() -> None:
    t = np.arange(10) * 0.5
    assert last_step(t, np.full(10, 0.5), 0.0) == (0.0, 0.0, 0.5)  # step at t = 0 from the start
    assert last_step(t, np.zeros(10), 0.0) is None
    r = np.array([0, 0, 1, 1, 1, 2, 2, 2, 2, 2], float)
    assert last_step(t, r, 0.0) == (2.5, 1.0, 2.0)
    ramp = np.array([0, 0, 0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4])
    assert last_step(t, ramp, 0.0) == pytest.approx((1.5, 0.0, 0.4))  # one change from ramp start to end


def test_value_metrics() -> None:
    v = {"solve_time_ms": np.array([1.0, 2.0, 3.0, np.nan]), "solver_failed": np.array([0, 1, 1, 0.0]),
         "budget_overrun": np.array([0, 0, 1, 0.0]), "iterations": np.array([3, 5, 4, 4.0])}
    m = value_metrics(v)
    assert m["solve_time_ms"] == {"median": 2.0, "p95": pytest.approx(2.9), "max": 3.0}
    assert m["solver_failures"] == 2 and m["budget_overruns"] == 1
    assert m["iterations"] == {"median": 4.0, "max": 5.0}
    assert value_metrics({}) == {}


def synthetic_result(diverge: bool = False) -> RunResult:
    Ts, K = 0.05, 200
    t = np.arange(K) * Ts
    tf = np.arange(K * 5 + 1) * 0.01
    xf = np.zeros((tf.size, 8))
    xf[:, 0] = 0.5 * (1 - np.exp(-tf / 0.5))
    xf[:, 3] = 0.1 * np.exp(-tf) * np.sin(3 * tf)
    T_e = Params().hover_thrust
    u = np.tile([T_e, 0.0], (K, 1))
    u[:10, 0] = 40.0
    sat = np.zeros(K, bool)
    sat[:10] = True
    return RunResult(
        t=t, x=xf[::5][:K], y=xf[::5][:K, :4], x_hat=np.full((K, 8), np.nan), x_int=np.full((K, 2), np.nan),
        reference=np.tile([0.5, 0.0], (K, 1)), u_cmd=u, u_applied=np.minimum(u, 35.3), motors=u / 2,
        compute_time=np.full(K, 1e-4), status=np.array(["ok"] * K), saturated=sat, t_fine=tf, x_fine=xf,
        reference_fine=np.tile([0.5, 0.0], (tf.size, 1)),
        meta={"params": Params().to_dict(), "Ts": Ts,
              "end_reason": "diverged" if diverge else "completed", "complete": not diverge},
    )


def test_compute_on_a_synthetic_run() -> None:
    m = metrics.compute(synthetic_result())
    assert m["rise_time"]["x"] == pytest.approx(0.5 * math.log(9), abs=1e-4)  # 10 ms grid, interpolated
    assert m["settling_time"]["y"] == 0.0 and m["overshoot_pct"]["y"] is None  # y has no step
    assert m["peak_T"] == 35.3 and m["peak_T_cmd"] == 40.0
    assert m["saturated_fraction"] == 10 / 200  # exact count
    # effort: 10 samples at 35.3 N, the rest exactly at hover (add 0); rel 1e-9 is summation round-off
    T_e = Params().hover_thrust
    assert m["control_effort"]["T"] == pytest.approx(0.05 * 10 * (35.3 - T_e) ** 2, rel=1e-9)
    assert m["max_abs_phi"] < 0.1 and m["residual_swing"] is not None and m["residual_swing"] <= m["max_abs_phi"]
    assert m["outside_bounds_fraction"] == 0.0 and m["diverged"] is False
    d = metrics.compute(synthetic_result(diverge=True))
    assert d["diverged"] is True
    # a partial run is never reported as settled, even where it ended inside the band (y above)
    assert d["settling_time"] == {"x": None, "y": None} and d["settled"] == {"x": False, "y": False}
    assert d["residual_swing"] is None


def test_step_paths_count_the_samples_of_each_execution_path() -> None:
    from uavrig.controller import STEP_PATHS

    codes = np.array([STEP_PATHS.index(p) for p in ("casadi", "direct", "direct", "fused", "direct")], float)
    assert value_metrics({"step_path": codes})["step_paths"] == {"casadi": 1, "fused": 1, "direct": 3}
    assert value_metrics({"step_path": np.full(4, 2.0)})["step_paths"] == {"direct": 4}
