"""Metrics of a closed-loop run, computed from a :class:`~uavrig.results.run.RunResult` alone.

Definitions (all on the TRUE state; ``null`` in JSON where a quantity is undefined):

* **The step of an axis** (x or y) is the last change of that axis's reference, found on the sample
  grid with the initial position as the value before t = 0. A ramp (timed waypoints) counts as one
  change from where it starts to where it ends. ``step.{x,y}`` gives its time and its from/to values;
  an axis whose reference never changes has no step.
* **Rise time** (10-90 %): time from the first crossing of 10 % to the first crossing of 90 % of the
  step, after the step time, linearly interpolated between fine samples. ``null`` without a step or
  when 90 % is never reached.
* **Settling time** (2 %): time from the step until the position last entered, and then stayed in,
  the band |position - final reference| <= 2 % of |step size| up to the end of the run. An axis
  without a step uses the same absolute band as the largest step of the run (or 10 mm, 2 % of the
  thesis's 0.5 m step, when no axis has a step) and is timed from t = 0. ``0`` when it never left the
  band; ``null`` when it is outside the band at the end of the run (never settled), and always
  ``null`` on a run that diverged (a partial run has not shown that it stays in the band).
* **Overshoot** [%]: largest excursion beyond the final reference, in per cent of the step size (0 if
  none); ``null`` without a step.
* **Final error**: |position - reference| at the last fine sample [m] (the steady-state error of a
  run long enough to settle; on a diverged run, the error where it ended).
* **Residual swing**: max |phi| after the later of the two axes' settling instants; ``null`` if an
  axis never settled (so also on a diverged run).
* **Peaks**: ``peak_T`` = max |T| and ``peak_abs_M`` = max |M| as applied by the clipped motors;
  ``peak_T_cmd``, ``peak_abs_M_cmd`` as commanded by the controller.
* **Control effort**: Ts * sum_k (T_k - T_e)^2 [N^2 s] and Ts * sum_k M_k^2 [N^2 m^2 s] of the applied
  input, T_e the hover thrust: the energy of the deviation from hover, per channel.
* **saturated_fraction**: fraction of samples at which a motor command was clipped.
* **outside_bounds_fraction**: fraction of fine samples with any state outside the NMPC state
  bounds of thesis eq. 64, |x_i| > x_max = [1, 1, pi/4, pi/4, 2, 2, pi/2, pi/2].
* **target** (only for a shaped reference, ``reference.shaping``): rise time, settling time, overshoot,
  final error and residual swing as above, but against the unshaped target the user asked for (its
  steps or waypoints) instead of the shaped reference the controller followed.
* **compute_time_ms**: median, p95 and max of the wall time of ``controller.step`` [ms].
* **min_travel_margin** [m]: the smallest distance of the trolley from an end of its travel over the
  run, travel - max(|x|, |y|) on the fine samples; 0 or less when it reached an end stop (the end
  stops are soft constraints: a hard hit presses slightly past them). ``travel_limit_steps`` counts
  the physics steps with an end stop active.
* **safety_trips**: how often the travel-safety supervisor took over (0 without one);
  **sensor_dropouts**: readings lost and held; **command_delay_s**: the command's transport delay as
  applied [s] (see docs/lab.md).
* From StepInfo.values, when logged: ``solve_time_ms`` {median, p95, max}, ``solver_failures``
  (sum of ``solver_failed``), ``budget_overruns`` (sum of ``budget_overrun``), ``iterations``
  {median, max}, ``step_paths`` (samples per execution path of ``step_path``, named as
  :data:`uavrig.controller.STEP_PATHS`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from uavrig.coords import STATE_BOUNDS, STATE_NAMES
from uavrig.timegrid import TS_DEFAULT

if TYPE_CHECKING:
    from uavrig.results.run import RunResult

X_MAX: np.ndarray = np.array(STATE_BOUNDS)
SETTLE_FRACTION = 0.02
FALLBACK_BAND = 0.01  # [m] 2 % of the thesis's 0.5 m step, for runs without any step
_STEP_TOL = 1e-12
AXES = ("x", "y")


def last_step(t: np.ndarray, r: np.ndarray, start: float) -> tuple[float, float, float] | None:
    """The last change of a reference: (time [s], value before, value after) or None.

    Args:
        t: Sample times (K,).
        r: Reference of one axis at the samples (K,).
        start: The value before t[0] (the initial position).

    """
    if len(t) == 0:
        return None
    r_ext = np.concatenate([[start], r])
    changes = np.nonzero(np.abs(np.diff(r_ext)) > _STEP_TOL)[0]
    if changes.size == 0:
        return None
    c = int(changes[-1])
    changed = set(changes.tolist())
    while c - 1 in changed:
        c -= 1
    return float(t[c]), float(r_ext[c]), float(r_ext[-1])


def _crossing(t: np.ndarray, p: np.ndarray, level: float) -> float | None:
    """First time the progress p (N,) reaches ``level``, interpolated between samples."""
    idx = np.nonzero(p >= level)[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    p0, p1 = p[i - 1], p[i]
    frac = (level - p0) / (p1 - p0) if p1 != p0 else 1.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def step_metrics(
    t: np.ndarray, y: np.ndarray, *, t_step: float, r0: float, r1: float, band: float | None = None
) -> dict[str, float | None]:
    """Rise time, settling time, overshoot and final error of one axis.

    Args:
        t: Times (N,) [s].
        y: The controlled position (N,).
        t_step: When the reference changed from r0 to r1 [s]; only t >= t_step is considered.
        r0: Reference before the change.
        r1: Final reference.
        band: Settling band [same unit as y]; 2 % of |r1 - r0| when None.

    Returns:
        ``rise_time`` [s], ``settling_time`` [s after t_step], ``overshoot_pct`` [%], ``final_error``
        (|y[-1] - r1|); None where undefined (see the module docstring).

    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    mask = t >= t_step - 1e-12
    tt, yy = t[mask], y[mask]
    out: dict[str, float | None] = {"rise_time": None, "settling_time": None, "overshoot_pct": None,
                                    "final_error": None}
    if tt.size == 0:
        return out
    delta = r1 - r0
    if abs(delta) > _STEP_TOL:
        p = (yy - r0) / delta
        t10, t90 = _crossing(tt, p, 0.1), _crossing(tt, p, 0.9)
        out["rise_time"] = t90 - t10 if t10 is not None and t90 is not None else None
        over = max(0.0, float(np.max(p)) - 1.0) * 100.0
        out["overshoot_pct"] = over if over > 1e-9 else 0.0  # below 1e-9 % is round-off, not overshoot
    if band is None:
        band = SETTLE_FRACTION * abs(delta) if abs(delta) > _STEP_TOL else FALLBACK_BAND
    err = np.abs(yy - r1)
    outside = np.nonzero(err > band)[0]
    if outside.size == 0:
        out["settling_time"] = 0.0
    elif outside[-1] < tt.size - 1:
        out["settling_time"] = round(float(tt[outside[-1] + 1] - t_step), 9)  # drop subtraction round-off
    out["final_error"] = float(err[-1])
    return out


def _stats(a: np.ndarray, scale: float = 1.0) -> dict[str, float | None]:
    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(a)) * scale, "p95": float(np.percentile(a, 95)) * scale,
            "max": float(np.max(a)) * scale}


def _max_abs(a: np.ndarray) -> float | None:
    a = np.asarray(a, float)
    return float(np.max(np.abs(a))) if a.size else None


def value_metrics(values: dict[str, np.ndarray]) -> dict[str, Any]:
    """The generic aggregations of StepInfo.values (only for the keys that were logged)."""
    out: dict[str, Any] = {}
    if "solve_time_ms" in values:
        out["solve_time_ms"] = _stats(values["solve_time_ms"])
    if "solver_failed" in values:
        out["solver_failures"] = int(np.nansum(values["solver_failed"]))
    if "budget_overrun" in values:
        out["budget_overruns"] = int(np.nansum(values["budget_overrun"]))
    if "step_path" in values:
        from uavrig.controller import STEP_PATHS

        codes = np.asarray(values["step_path"], float)
        out["step_paths"] = {name: int(np.sum(codes == i)) for i, name in enumerate(STEP_PATHS)
                             if np.any(codes == i)}
    if "iterations" in values:
        it = np.asarray(values["iterations"], float)
        it = it[np.isfinite(it)]
        out["iterations"] = {"median": float(np.median(it)) if it.size else None,
                             "max": float(np.max(it)) if it.size else None}
    return out


def tracking(
    t: np.ndarray, ref: np.ndarray, tf: np.ndarray, xf: np.ndarray, rf: np.ndarray, *, partial: bool
) -> tuple[dict[str, Any], list[float | None]]:
    """The step metrics of both axes against a reference (see the module docstring).

    Args:
        t: Sample times (K,).
        ref: The reference at the samples (K, 2).
        tf: Fine times (N,).
        xf: The true state at the fine times (N, 8).
        rf: The reference at the fine times (N, 2).
        partial: The run diverged or stopped early (no settling time then).

    Returns:
        (``rise_time``, ``settling_time``, ``overshoot_pct``, ``final_error`` as {x, y}, ``settled``,
        ``step``; and the time each axis settled at (None if it did not)).

    """
    m: dict[str, Any] = {}
    start = xf[0, :2] if xf.size else np.zeros(2)
    steps = {ax: last_step(t, ref[:, i], float(start[i])) if t.size else None for i, ax in enumerate(AXES)}
    sizes = [abs(s[2] - s[1]) for s in steps.values() if s is not None]
    default_band = SETTLE_FRACTION * max(sizes) if sizes else FALLBACK_BAND
    per_axis: dict[str, dict[str, float | None]] = {}
    settle_end: list[float | None] = []
    for i, ax in enumerate(AXES):
        s = steps[ax]
        if s is None:
            final = float(rf[-1, i]) if rf.size else 0.0
            sm = step_metrics(tf, xf[:, i], t_step=0.0, r0=final, r1=final, band=default_band) if tf.size else {}
            t0 = 0.0
        else:
            t0, r0, r1 = s
            sm = step_metrics(tf, xf[:, i], t_step=t0, r0=r0, r1=r1) if tf.size else {}
        if rf.size and tf.size:
            sm["final_error"] = float(abs(xf[-1, i] - rf[-1, i]))
        if partial:  # a partial run has not shown that it stays in the band
            sm["settling_time"] = None
        per_axis[ax] = sm
        st = sm.get("settling_time")
        settle_end.append(None if st is None else t0 + st)
    for key in ("rise_time", "settling_time", "overshoot_pct", "final_error"):
        m[key] = {ax: per_axis[ax].get(key) for ax in AXES}
    m["settled"] = {ax: per_axis[ax].get("settling_time") is not None for ax in AXES}
    m["step"] = {ax: (None if s is None else {"t": s[0], "from": s[1], "to": s[2]}) for ax, s in steps.items()}

    return m, settle_end


def _residual_swing(tf: np.ndarray, xf: np.ndarray, settle_end: list[float | None]) -> float | None:
    """Max |phi| after the later of the axes' settling instants (None if an axis never settled)."""
    if not xf.size or any(e is None for e in settle_end):
        return None
    t_done = max(e for e in settle_end if e is not None)
    after = tf >= t_done - 1e-12
    return _max_abs(xf[after, 3]) if np.any(after) else None


def compute(result: RunResult) -> dict[str, Any]:
    """All metrics of a run (see the module docstring); JSON-compatible (None where undefined)."""
    meta = result.meta
    Ts = float(meta.get("Ts", TS_DEFAULT))
    t, ref = np.asarray(result.t), np.asarray(result.reference)
    tf, xf = np.asarray(result.t_fine), np.asarray(result.x_fine)
    rf = np.asarray(result.reference_fine)
    m: dict[str, Any] = {
        "scenario": meta.get("scenario"), "controller": meta.get("controller"), "preset": meta.get("preset"),
        "diverged": bool(meta.get("end_reason") == "diverged"),
        "complete": bool(meta.get("complete", True)),
        "end_reason": meta.get("end_reason", "completed"),
        "message": meta.get("message", ""),
        "samples": int(t.size),
        "simulated_time": float(tf[-1]) if tf.size else 0.0,
    }

    partial = m["diverged"] or not m["complete"]
    track, settle_end = tracking(t, ref, tf, xf, rf, partial=partial)
    m.update(track)
    target = meta.get("reference_shaping")
    if target:  # a shaped reference: the same metrics against the unshaped target the user asked for
        from uavrig.scenario.shaping import target_reference

        tgt = target_reference(target)
        m["target"], target_end = tracking(t, tgt(t), tf, xf, tgt(tf), partial=partial)
        m["target"]["residual_swing"] = _residual_swing(tf, xf, target_end)

    m["max_abs_theta"] = _max_abs(xf[:, 2]) if xf.size else None
    m["max_abs_phi"] = _max_abs(xf[:, 3]) if xf.size else None
    m["residual_swing"] = _residual_swing(tf, xf, settle_end)

    ua, uc = np.asarray(result.u_applied), np.asarray(result.u_cmd)
    m["peak_T"] = _max_abs(ua[:, 0]) if ua.size else None
    m["peak_abs_M"] = _max_abs(ua[:, 1]) if ua.size else None
    m["peak_T_cmd"] = _max_abs(uc[:, 0]) if uc.size else None
    m["peak_abs_M_cmd"] = _max_abs(uc[:, 1]) if uc.size else None
    T_e = result.params.hover_thrust
    m["control_effort"] = {
        "T": float(Ts * np.sum((ua[:, 0] - T_e) ** 2)) if ua.size else None,
        "M": float(Ts * np.sum(ua[:, 1] ** 2)) if ua.size else None,
    }
    sat = np.asarray(result.saturated, bool)
    m["saturated_fraction"] = float(np.mean(sat)) if sat.size else None
    if xf.size:
        outside = np.abs(xf) > X_MAX
        m["outside_bounds_fraction"] = float(np.mean(np.any(outside, axis=1)))
        m["outside_bounds_states"] = [n for n, o in zip(STATE_NAMES, np.any(outside, axis=0), strict=True) if o]
    else:
        m["outside_bounds_fraction"], m["outside_bounds_states"] = None, []
    m["compute_time_ms"] = _stats(result.compute_time, 1e3)

    ev = meta.get("events", {})
    m["motor_clips"] = int(ev.get("motor_clips", 0))
    m["travel_limit_steps"] = int(ev.get("limit_steps", 0))
    travel = float(meta.get("params", {}).get("travel", 1.0))
    m["min_travel_margin"] = float(travel - np.max(np.abs(xf[:, :2]))) if xf.size else None
    rz = meta.get("realism", {})
    m["safety_trips"] = int(rz.get("safety_trips", 0))
    m["sensor_dropouts"] = int(rz.get("sensor_dropouts", 0))
    m["command_delay_s"] = float(rz.get("command_delay_s", 0.0))
    m["travel_limit_joints"] = list(ev.get("limit_joints", []))
    m["first_limit_time"] = ev.get("first_limit_time")
    m.update(value_metrics(result.values))
    return m
