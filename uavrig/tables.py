"""Metric tables of runs: the one place that says which metrics a table shows, their units and format.

:func:`metrics_table` is the text block ``uavrig sim`` and ``uavrig demo`` print for one run.
"""

from __future__ import annotations

from typing import Any


def bounds_text() -> str:
    """The rig's state bounds in words: "|x|, |y| <= 1 m, |theta|, |phi| <= 0.785 rad, ..."."""
    from uavrig.coords import STATE_BOUNDS, STATE_NAMES, STATE_UNITS

    groups: list[tuple[list[str], float, str]] = []
    for name, bound, unit in zip(STATE_NAMES, STATE_BOUNDS, STATE_UNITS, strict=True):
        if groups and groups[-1][1] == bound and groups[-1][2] == unit:
            groups[-1][0].append(name)
        else:
            groups.append(([name], bound, unit))
    return ", ".join(f"{', '.join(f'|{n}|' for n in names)} <= {bound:.3g} {unit}" for names, bound, unit in groups)


def _f(v: Any, fmt: str = ".3f", unit: str = "", scale: float = 1.0) -> str:
    return "-" if v is None else f"{v * scale:{fmt}}{unit}"


def metrics_table(result: Any) -> str:
    """A compact human-readable table of a run's metrics."""
    from uavrig.render import run_label

    m, meta = result.metrics, result.meta
    lines = []
    head = (f"{meta.get('scenario')}  |  {run_label(meta)}  |  "
            f"{m.get('simulated_time', 0):.2f} of {meta.get('duration', 0):g} s, Ts {meta.get('Ts'):g} s  |  "
            f"estimator: {meta.get('estimator')}")
    lines.append(head)
    if m.get("diverged"):
        lines.append(f"DIVERGED: {meta.get('message', '')}")
    lines.append(f"  {'':<22}{'x':>12}{'y':>12}")
    rows = (
        ("final error", "final_error", ".2f", " mm", 1e3),
        ("settling time (2 %)", "settling_time", ".2f", " s", 1.0),
        ("rise time (10-90 %)", "rise_time", ".2f", " s", 1.0),
        ("overshoot", "overshoot_pct", ".1f", " %", 1.0),
    )
    for label, key, fmt, unit, scale in rows:
        v = m.get(key) or {}
        cells = []
        for ax in ("x", "y"):
            val = v.get(ax)
            if key == "settling_time" and val is None and m.get("step", {}).get(ax) is not None:
                cells.append("not settled")
            else:
                cells.append(_f(val, fmt, unit, scale))
        lines.append(f"  {label:<22}{cells[0]:>12}{cells[1]:>12}")
    lines.append(f"  max |theta| {_f(m.get('max_abs_theta'), '.3f', ' rad')}, max |phi| "
                 f"{_f(m.get('max_abs_phi'), '.3f', ' rad')}, "
                 f"residual swing {_f(m.get('residual_swing'), '.4f', ' rad')}")
    lines.append(f"  peak T {_f(m.get('peak_T'), '.1f', ' N')} (commanded {_f(m.get('peak_T_cmd'), '.1f', ' N')}), "
                 f"peak |M| {_f(m.get('peak_abs_M'), '.2f', ' N m')} (commanded "
                 f"{_f(m.get('peak_abs_M_cmd'), '.2f', ' N m')})")
    eff = m.get("control_effort") or {}
    lines.append(f"  control effort T {_f(eff.get('T'), '.2f', ' N^2 s')}, M {_f(eff.get('M'), '.4f', ' N^2 m^2 s')}")
    lines.append(f"  motor saturated {_f(m.get('saturated_fraction'), '.1f', ' %', 100)} of samples, "
                 f"travel-limit steps {m.get('travel_limit_steps', 0)}")
    lines.append(f"  outside the state bounds {_f(m.get('outside_bounds_fraction'), '.1f', ' %', 100)} of samples "
                 f"({bounds_text()}; thesis eq. 64)")
    ct = m.get("compute_time_ms") or {}
    lines.append(f"  controller step time median {_f(ct.get('median'), '.3f', ' ms')}, p95 "
                 f"{_f(ct.get('p95'), '.3f', ' ms')}, max {_f(ct.get('max'), '.3f', ' ms')}")
    if "solve_time_ms" in m:
        st = m["solve_time_ms"]
        lines.append(f"  solver time median {_f(st.get('median'), '.3f', ' ms')}, p95 {_f(st.get('p95'), '.3f', ' ms')}"
                     f", max {_f(st.get('max'), '.3f', ' ms')}")
    extra = [f"{k.replace('_', ' ')} {m[k]}" for k in ("solver_failures", "budget_overruns") if k in m]
    if "iterations" in m:
        extra.append(f"iterations median {_f(m['iterations'].get('median'), '.0f')}, "
                     f"max {_f(m['iterations'].get('max'), '.0f')}")
    if extra:
        lines.append("  " + ", ".join(extra))
    return "\n".join(lines)


__all__ = ["metrics_table", "bounds_text"]
