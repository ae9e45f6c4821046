"""Metric tables of runs: the one place that says which metrics a table shows, with their units and format.

* :data:`COLUMNS` is the one list of tabulated metrics (key path in the metrics, display unit and
  scale, digits); :func:`markdown_table` formats runs with it, one row per run (``uavrig compare``,
  ``tools/controller_table.py``), an x/y metric as two columns or as one "x / y" column.
* :func:`metrics_table` is the text block that ``uavrig sim`` and ``uavrig demo`` print for one run.

Metrics are stored in SI units (lengths in m, ``final_error`` too); a table converts for display and
says the unit in its header ("final error x [mm]").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Column:
    """One tabulated metric.

    Attributes:
        title: Column title without the unit ("final error").
        key: Path in the metrics mapping, dotted for nested keys ("compute_time_ms.median").
        unit: Unit shown in the header ("mm"); "" for none.
        scale: Factor from the stored value to the shown one (1e3 for m -> mm).
        digits: Digits after the decimal point.
        axes: The metric is a mapping {"x": ..., "y": ...} (one value per axis).
        long: The longer label of the one-run text table ("settling time (2 %)"); ``title`` if "".

    """

    title: str
    key: str
    unit: str = ""
    scale: float = 1.0
    digits: int = 2
    axes: bool = False
    long: str = ""

    def header(self, axis: str = "") -> str:
        """The column's header: "final error x [mm]" (``axis`` "x / y" for a paired column)."""
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.title}{' ' + axis if axis else ''}{unit}"


#: The metrics every run table shows, in order (see uavrig/results/metrics.py for their definitions).
COLUMNS: tuple[Column, ...] = (
    Column("rise", "rise_time", "s", axes=True, long="rise time (10-90 %)"),
    Column("settle", "settling_time", "s", axes=True, long="settling time (2 %)"),
    Column("overshoot", "overshoot_pct", "%", digits=1, axes=True),
    Column("final error", "final_error", "mm", 1e3, 2, axes=True),
    Column("max abs theta", "max_abs_theta", "rad", digits=3),
    Column("max abs phi", "max_abs_phi", "rad", digits=3),
    Column("residual swing", "residual_swing", "rad", digits=4),
    Column("peak T", "peak_T", "N", digits=1),
    Column("peak T cmd", "peak_T_cmd", "N", digits=1),
    Column("peak abs M", "peak_abs_M", "N m", digits=2),
    Column("saturated", "saturated_fraction", "%", 100.0, 1),
    Column("step median", "compute_time_ms.median", "ms", digits=2),
    Column("step p95", "compute_time_ms.p95", "ms", digits=2),
)


def lookup(metrics: Mapping[str, Any], path: str) -> Any:
    """The value at a dotted ``path`` of ``metrics`` (None when a key is missing)."""
    cur: Any = metrics
    for key in path.split("."):
        if not isinstance(cur, Mapping):
            return None
        cur = cur.get(key)
    return cur


def value_text(v: Any, scale: float = 1.0, digits: int = 2) -> str:
    """A cell: "-" for None, yes/no for a boolean, a number scaled and rounded, else its text."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v * scale:.{digits}f}"
    return str(v)


def headers(columns: Sequence[Column] = COLUMNS, *, pair_axes: bool = False) -> list[str]:
    """The headers of ``columns``: an x/y metric as two columns, or as one "x / y" column with ``pair_axes``."""
    out: list[str] = []
    for c in columns:
        if not c.axes:
            out.append(c.header())
        elif pair_axes:
            out.append(c.header("x / y"))
        else:
            out += [c.header("x"), c.header("y")]
    return out


def cells(metrics: Mapping[str, Any], columns: Sequence[Column] = COLUMNS, *, pair_axes: bool = False) -> list[str]:
    """The cells of one run's ``metrics`` under :func:`headers`."""
    out: list[str] = []
    for c in columns:
        if not c.axes:
            out.append(value_text(lookup(metrics, c.key), c.scale, c.digits))
            continue
        vals = [value_text(lookup(metrics, f"{c.key}.{ax}"), c.scale, c.digits) for ax in ("x", "y")]
        out += [" / ".join(vals)] if pair_axes else vals
    return out


def markdown_table(rows: Sequence[tuple[Sequence[str], Mapping[str, Any]]], lead: Sequence[str],
                   columns: Sequence[Column] = COLUMNS, *, pair_axes: bool = False) -> str:
    """A markdown table: one row per (leading cells, metrics), the leading columns titled ``lead``."""
    head = list(lead) + headers(columns, pair_axes=pair_axes)
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for first, metrics in rows:
        lines.append("| " + " | ".join(list(first) + cells(metrics, columns, pair_axes=pair_axes)) + " |")
    return "\n".join(lines) + "\n"


def status(metrics: Mapping[str, Any]) -> str:
    """"diverged", "complete" or "incomplete"."""
    if metrics.get("diverged"):
        return "diverged"
    return "complete" if metrics.get("complete", True) else "incomplete"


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
    from uavrig.render.frames import run_label

    m, meta = result.metrics, result.meta
    lines = []
    head = (f"{meta.get('scenario')}  |  {run_label(meta)}  |  "
            f"{m.get('simulated_time', 0):.2f} of {meta.get('duration', 0):g} s, Ts {meta.get('Ts'):g} s  |  "
            f"estimator: {meta.get('estimator')}")
    lines.append(head)
    if m.get("diverged"):
        lines.append(f"DIVERGED: {meta.get('message', '')}")
    lines.append(f"  {'':<22}{'x':>12}{'y':>12}")
    for c in COLUMNS:
        if not c.axes:
            continue
        v = m.get(c.key) or {}
        cells = []
        for ax in ("x", "y"):
            val = v.get(ax)
            if c.key == "settling_time" and val is None and (m.get("step") or {}).get(ax) is not None:
                cells.append("not settled")
            else:
                cells.append(_f(val, f".{c.digits}f", f" {c.unit}", c.scale))
        lines.append(f"  {c.long or c.title:<22}{cells[0]:>12}{cells[1]:>12}")
    tgt = m.get("target")
    if tgt:  # a shaped reference: the rows above are against what the controller followed
        st, fe = tgt.get("settling_time") or {}, tgt.get("final_error") or {}
        shaping = (meta.get("reference_shaping") or {}).get("type", "shaped")
        lines.append(f"  against the unshaped target ({shaping} reference): settling x "
                     f"{_f(st.get('x'), '.2f', ' s')}, y {_f(st.get('y'), '.2f', ' s')}; final error x "
                     f"{_f(fe.get('x'), '.1f', ' mm', 1e3)}, y {_f(fe.get('y'), '.1f', ' mm', 1e3)}; residual swing "
                     f"{_f(tgt.get('residual_swing'), '.4f', ' rad')}")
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
    rz = meta.get("realism") or {}
    if rz.get("supervisor") or m.get("safety_trips"):
        trips = rz.get("trips") or []
        first = f", the first at t = {trips[0]['t']:.2f} s ({trips[0]['reason']})" if trips else ""
        took = " (the supervisor then held the rig: a run that tripped has not flown the scenario)" if trips else ""
        lines.append(f"  SAFETY: {m.get('safety_trips', 0)} supervisor trip(s){first}{took}; smallest travel "
                     f"margin {_f(m.get('min_travel_margin'), '.3f', ' m')}")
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


__all__ = ["Column", "COLUMNS", "lookup", "value_text", "headers", "cells", "markdown_table", "status",
           "metrics_table", "bounds_text"]
