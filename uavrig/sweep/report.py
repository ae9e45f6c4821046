"""Summaries and figures of a sweep's rows.

Per controller:

* ``runs``: rows present; ``success_rate``: the fraction of runs that completed (no divergence, no
  error), settled on both axes (2 % band, see :mod:`uavrig.results.metrics`) and never touched a travel limit
  (``travel_limit_steps == 0``); the three parts are given too, each to be read alone:
  ``completed_rate`` (runs that neither diverged nor raised), ``settled_rate`` (runs that completed
  and settled) and ``no_travel_violation_rate`` (runs that never touched a travel limit, whether they
  completed or not; a run that raised before its metrics counts as a violation).
* for each summary metric (:data:`METRICS`): ``mean``, ``median``, ``p95`` and ``cvar90`` (the mean of
  the worst 10 % of the values: the largest ceil(n / 10), every metric here being better when lower),
  over the runs where it is defined (``n``): a run that never settled has no settling time, a run that
  raised has no metric at all; those runs count against ``success_rate``.

``worst``: the worst runs of each controller (failures first, then the longest settling time), with
their sampled values. Figures: the distributions side by side, each metric against each swept
quantity, and a success map over two quantities.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Summary metrics: name -> (how it is made from a row's columns, label with unit).
METRICS: dict[str, str] = {
    "settling_time": "settling time [s] (slower axis)",
    "final_error": "final error [m] (larger axis)",
    "max_abs_phi": "max |phi| [rad]",
    "peak_T": "peak thrust T [N]",
    "saturated_fraction": "saturated fraction",
}
WORST_PER_CONTROLLER = 5
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


def _col(df: Any, name: str) -> np.ndarray:
    if name not in df.columns:
        return np.full(len(df), np.nan)
    return np.asarray(df[name].astype(float), dtype=float)


def _both(df: Any, base: str) -> np.ndarray:
    """The larger of the x and y columns of ``base``; NaN when either is undefined."""
    a, b = _col(df, f"{base}.x"), _col(df, f"{base}.y")
    return np.where(np.isnan(a) | np.isnan(b), np.nan, np.fmax(a, b))


def _is_set(x: Any) -> bool:
    """A flag's value as :func:`derive` reads it (True, 1 or "True"; missing or anything else: False)."""
    return bool(x is True or x == 1 or x == "True")


def _flag(df: Any, name: str) -> np.ndarray:
    if name not in df.columns:
        return np.zeros(len(df), dtype=bool)
    return np.asarray(df[name].map(_is_set), dtype=bool)


def derive(df: Any) -> Any:
    """The rows with the summary metrics and the success flags as columns (a copy)."""
    out = df.copy()
    out["settling_time"] = _both(df, "settling_time")
    out["final_error"] = _both(df, "final_error")
    for name in ("max_abs_phi", "peak_T", "saturated_fraction"):
        out[name] = _col(df, name)
    status = df["status"] if "status" in df.columns else np.full(len(df), "")
    completed = np.asarray(status == "completed", dtype=bool)
    settled = _flag(df, "settled.x") & _flag(df, "settled.y")
    limit = _col(df, "travel_limit_steps")
    no_violation = np.nan_to_num(limit, nan=1.0) == 0  # read alone: a diverged run that never hit a limit did not
    out["completed"] = completed
    out["settled"] = completed & settled
    out["no_travel_violation"] = no_violation
    out["success"] = completed & settled & no_violation
    return out


def row_flags(row: Mapping[str, Any]) -> dict[str, bool]:
    """The success flags of one row, as :func:`derive` makes them (``completed``, ``settled``,
    ``no_travel_violation``, ``success``), without a DataFrame: for a count kept as the rows arrive.
    """
    completed = row.get("status") == "completed"
    settled = _is_set(row.get("settled.x")) and _is_set(row.get("settled.y"))
    limit = row.get("travel_limit_steps")
    no_violation = limit is not None and float(limit) == 0  # missing or NaN: a violation, as in derive
    return {"completed": completed, "settled": completed and settled, "no_travel_violation": no_violation,
            "success": completed and settled and no_violation}


def cvar(values: np.ndarray, level: float = 0.9) -> float | None:
    """Mean of the worst (largest) ceil((1 - level) n) values; None for no values."""
    a = np.sort(np.asarray(values, float)[np.isfinite(values)])
    if a.size == 0:
        return None
    k = max(1, math.ceil((1.0 - level) * a.size - 1e-9))
    return float(np.mean(a[-k:]))


def stats(values: np.ndarray) -> dict[str, float | int | None]:
    """``mean``, ``median``, ``p95``, ``cvar90`` and ``n`` of the finite values."""
    a = np.asarray(values, float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"mean": None, "median": None, "p95": None, "cvar90": None, "n": 0}
    return {"mean": float(np.mean(a)), "median": float(np.median(a)), "p95": float(np.percentile(a, 95)),
            "cvar90": cvar(a), "n": int(a.size)}


def _clean(x: Any) -> Any:
    if isinstance(x, (np.generic,)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _value_columns(df: Any) -> list[str]:
    return [c for c in df.columns if c.startswith("value.")]


def summarize(df: Any, manifest: dict[str, Any] | None = None) -> dict[str, Any]:
    """The report's data (see the module docstring); JSON-compatible."""
    d = derive(df) if len(df) else df
    labels = list((manifest or {}).get("controllers") or (sorted(set(df["controller"])) if len(df) else []))
    controllers: dict[str, Any] = {}
    worst: list[dict[str, Any]] = []
    for label in labels:
        sub = d[d["controller"] == label] if len(d) else d
        n = int(len(sub))
        entry: dict[str, Any] = {"runs": n}
        if n:
            entry["success_rate"] = float(np.mean(sub["success"]))
            entry["completed_rate"] = float(np.mean(sub["completed"]))
            entry["settled_rate"] = float(np.mean(sub["settled"]))
            entry["no_travel_violation_rate"] = float(np.mean(sub["no_travel_violation"]))
            entry["errors"] = int(np.sum(sub["status"] == "error"))
            entry["diverged"] = int(np.sum(sub["status"] == "diverged"))
            entry["metrics"] = {m: stats(np.asarray(sub[m], float)) for m in METRICS}
            order = sub.assign(_fail=~sub["success"], _st=np.nan_to_num(np.asarray(sub["settling_time"], float),
                                                                        nan=np.inf))
            order = order.sort_values(["_fail", "_st", "final_error"], ascending=[False, False, False], kind="stable")
            for _, r in order.head(WORST_PER_CONTROLLER).iterrows():
                worst.append({
                    "controller": label, "sample": int(r["sample"]), "status": r["status"],
                    "reason": _clean(r.get("reason")) or "", "success": bool(r["success"]),
                    "values": {c[len("value."):]: _clean(r[c]) for c in _value_columns(d)},
                    **{m: _clean(float(r[m])) for m in METRICS},
                })
        else:
            entry.update(success_rate=None, metrics={m: stats(np.array([])) for m in METRICS})
        controllers[label] = entry
    total = int((manifest or {}).get("tasks") or len(df))
    return {
        "sweep": (manifest or {}).get("sweep", {}).get("name"),
        "rows": int(len(df)),
        "tasks": total,
        "complete": int(len(df)) >= total,
        "samples": int(df["sample"].nunique()) if len(df) else 0,
        "quantities": [c[len("value."):] for c in _value_columns(df)],
        "controllers": controllers,
        "worst": worst,
    }


# --- text -----------------------------------------------------------------------------------------------


def _num(x: Any, fmt: str = "{:.3g}") -> str:
    return "-" if x is None else fmt.format(x)


def markdown(summary: dict[str, Any]) -> str:
    """The report as Markdown tables (what ``uavrig sweep report`` prints)."""
    lines = [f"sweep {summary.get('sweep') or ''}: {summary['rows']} of {summary['tasks']} runs"
             + ("" if summary["complete"] else " (incomplete)"), ""]
    lines.append("| controller | runs | success | completed | settled | no travel violation | errors |")
    lines.append("|---|---|---|---|---|---|---|")
    for label, e in summary["controllers"].items():
        if not e["runs"]:
            lines.append(f"| {label} | 0 | - | - | - | - | - |")
            continue
        lines.append(f"| {label} | {e['runs']} | {e['success_rate']:.1%} | {e['completed_rate']:.1%} | "
                     f"{e['settled_rate']:.1%} | {e['no_travel_violation_rate']:.1%} | {e['errors']} |")
    lines.append("")
    lines.append("| controller | metric | mean | median | p95 | CVaR 90 % | n |")
    lines.append("|---|---|---|---|---|---|---|")
    for label, e in summary["controllers"].items():
        for m, s in e.get("metrics", {}).items():
            lines.append(f"| {label} | {m} | {_num(s['mean'])} | {_num(s['median'])} | {_num(s['p95'])} | "
                         f"{_num(s['cvar90'])} | {s['n']} |")
    if summary["worst"]:
        lines += ["", "worst runs:", "", "| controller | sample | status | settling [s] | final error [m] | values |",
                  "|---|---|---|---|---|---|"]
        for w in summary["worst"]:
            vals = ", ".join(f"{k} = {_num(v) if isinstance(v, float) else v}" for k, v in w["values"].items())
            status = w["status"] if w["success"] else f"{w['status']}, not a success"
            lines.append(f"| {w['controller']} | {w['sample']} | {status} | {_num(w['settling_time'])} | "
                         f"{_num(w['final_error'])} | {vals} |")
    return "\n".join(lines) + "\n"


# --- figures ------------------------------------------------------------------------------------------


def _figure(w: float, h: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> Path:
    from uavrig.files import atomic_file

    with atomic_file(path) as tmp:
        fig.savefig(tmp)
    return path


def _numeric(df: Any, col: str) -> np.ndarray | None:
    try:
        a = np.asarray(df[col].astype(float), float)
    except (TypeError, ValueError):
        return None
    return a if np.nanmax(a) > np.nanmin(a) else None


def figures(df: Any, folder: str | Path, *, labels: Sequence[str], success_map: Sequence[str] | None = None,
            ) -> list[Path]:
    """Write ``distributions.png``, ``metrics_vs_values.png`` and ``success_map.png`` into ``folder``."""
    folder = Path(folder)
    d = derive(df)
    out: list[Path] = []
    colours = {lab: _COLOURS[i % len(_COLOURS)] for i, lab in enumerate(labels)}

    # 1. distributions per controller, side by side
    fig = _figure(3.2 * len(METRICS), 3.6)
    for i, (m, title) in enumerate(METRICS.items()):
        ax = fig.add_subplot(1, len(METRICS), i + 1)
        # completed runs only: a diverged run's metrics (a swing of 1e7 rad) would flatten every violin
        data = [np.asarray(d.loc[(d["controller"] == lab) & d["completed"], m], float) for lab in labels]
        data = [a[np.isfinite(a)] for a in data]
        pos = [j for j, a in enumerate(data) if a.size]
        if pos:
            parts = ax.violinplot([data[j] for j in pos], positions=pos, showmedians=True, widths=0.8)
            for body, j in zip(parts["bodies"], pos, strict=True):
                body.set_facecolor(colours[labels[j]])
                body.set_alpha(0.5)
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle("distribution over the completed runs, per controller (where the metric is defined)", fontsize=10)
    fig.tight_layout()
    out.append(_save(fig, folder / "distributions.png"))

    # 2. each metric against each swept quantity
    qcols = [c for c in _value_columns(d) if _numeric(d, c) is not None]
    if qcols:
        fig = _figure(3.0 * len(qcols), 2.4 * len(METRICS))
        for r, (m, title) in enumerate(METRICS.items()):
            for c, q in enumerate(qcols):
                ax = fig.add_subplot(len(METRICS), len(qcols), r * len(qcols) + c + 1)
                for lab in labels:
                    sub = d[d["controller"] == lab]
                    ok = np.asarray(sub["success"], bool)
                    x, y = np.asarray(sub[q].astype(float), float), np.asarray(sub[m], float)
                    ax.scatter(x[ok], y[ok], s=6, color=colours[lab], alpha=0.6, label=lab if r == c == 0 else None)
                    ax.scatter(x[~ok], y[~ok], s=14, color=colours[lab], marker="x", alpha=0.8)
                if r == len(METRICS) - 1:
                    ax.set_xlabel(q[len("value."):], fontsize=8)
                if c == 0:
                    ax.set_ylabel(title, fontsize=8)
                ax.tick_params(labelsize=7)
                ax.grid(alpha=0.3)
        # the legend in a band of its own above the panels (over them it hid points)
        height = fig.get_figheight()
        fig.suptitle("metrics against the sampled values (x: not a success)", fontsize=10, y=1 - 0.12 / height)
        fig.legend(loc="upper center", bbox_to_anchor=(0.5, 1 - 0.4 / height), ncol=min(len(labels), 4), fontsize=8,
                   frameon=False, markerscale=2)
        fig.tight_layout(rect=(0, 0, 1, 1 - 0.75 / height))
        out.append(_save(fig, folder / "metrics_vs_values.png"))

    # 3. success map over two quantities
    pair = [f"value.{p}" for p in success_map] if success_map else qcols[:2]
    if len(pair) == 2 and all(p in d.columns and _numeric(d, p) is not None for p in pair):
        fig = _figure(3.6 * len(labels), 3.4)
        for i, lab in enumerate(labels):
            ax = fig.add_subplot(1, len(labels), i + 1)
            sub = d[d["controller"] == lab]
            ok = np.asarray(sub["success"], bool)
            x, y = np.asarray(sub[pair[0]].astype(float), float), np.asarray(sub[pair[1]].astype(float), float)
            ax.scatter(x[ok], y[ok], s=10, color="#2ca02c", label="success")
            ax.scatter(x[~ok], y[~ok], s=16, color="#d62728", marker="x", label="failure")
            rate = f"{np.mean(ok):.0%}" if ok.size else "-"
            ax.set_title(f"{lab}: {rate} success", fontsize=9)
            ax.set_xlabel(pair[0][len("value."):], fontsize=8)
            ax.set_ylabel(pair[1][len("value."):], fontsize=8)
            ax.grid(alpha=0.3)
            if i == 0:
                ax.legend(fontsize=7)
        fig.tight_layout()
        out.append(_save(fig, folder / "success_map.png"))
    return out


def make_report(folder: str | Path, *, with_figures: bool = True, success_map: Sequence[str] | None = None,
                ) -> dict[str, Any]:
    """Build the table, ``report.json``, ``report.md`` and the figures of the sweep in ``folder``
    (``success_map``: the map's two quantities instead of the file's ``report.map``).
    """
    from uavrig.files import atomic_write_text
    from uavrig.sweep import store

    folder = Path(folder)
    manifest = store.read_manifest(folder)
    rows = store.read_rows(folder)
    df = store.dataframe(rows)
    summary = summarize(df, manifest)
    written = store.write_table(folder, rows) if rows else []
    if with_figures and rows:
        labels = list((manifest or {}).get("controllers") or sorted(set(df["controller"])))
        chosen = success_map or (manifest or {}).get("report", {}).get("map")
        written += figures(df, folder, labels=labels, success_map=chosen)
    summary["files"] = [str(p) for p in written]
    atomic_write_text(folder / "report.json", json.dumps(summary, indent=2) + "\n")
    atomic_write_text(folder / "report.md", markdown(summary))
    return summary


__all__ = ["summarize", "derive", "row_flags", "stats", "cvar", "markdown", "figures", "make_report", "METRICS"]
