"""Figures of closed-loop runs in the style of the thesis's Fig. 22-36: the states response (x, y,
theta, phi, reference dashed) and the control actions (T, M, and the two motors with their limits).

Each function takes one :class:`~uavrig.results.run.RunResult` or several (overlaid, one colour per run,
as the thesis overlays its three presets) and writes a PNG. Matplotlib's Agg canvas is used
directly (no pyplot state, no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.render.frames import run_label
from uavrig.timegrid import TS_DEFAULT

_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
DPI = 120


def _as_list(results: Any) -> list[Any]:
    if isinstance(results, Sequence) and not hasattr(results, "metrics"):
        out = list(results)
    else:
        out = [results]
    if not out:
        raise ValueError("no runs to plot")
    return out


def _label(r: Any, many_scenarios: bool) -> str:
    meta = r.meta
    text = run_label(meta) or "?"
    if many_scenarios:
        text = f"{meta.get('scenario', '?')}: {text}"
    if not meta.get("complete", True):
        text += f" ({meta.get('end_reason', 'ended')} at {r.t_fine[-1]:.2f} s)" if len(r.t_fine) else " (ended)"
    return text


def _figure(nrows: int, ncols: int, size: tuple[float, float]) -> tuple[Any, np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, squeeze=False)).ravel()
    return fig, axes


def _finish(fig: Any, axes: Sequence[Any], path: str | Path | None, title: str | None, default_title: str) -> Any:
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title or default_title)
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write a Matplotlib figure atomically (:func:`uavrig.files.atomic_file`; the format from the
    extension, checked first); returns the path.
    """
    from uavrig.files import atomic_file, check_writable

    path = check_writable(path, kinds="figure")
    with atomic_file(path) as tmp:
        fig.savefig(tmp, format=path.suffix[1:].lower())
    return path


def _title(runs: list[Any], what: str) -> str:
    scen = sorted({str(r.meta.get("scenario", "?")) for r in runs})
    return f"{what}, {', '.join(scen)}"


def plot_states(results: Any, path: str | Path | None = None, *, title: str | None = None) -> Any:
    """States response: x, y (reference dashed), theta, phi over time.

    Args:
        results: One RunResult or a sequence of them (overlaid).
        path: Output image (PNG, PDF, SVG, ...); None to only return the figure.
        title: Figure title (default: "States response, <scenario>").

    Returns:
        The ``matplotlib.figure.Figure`` (a notebook shows it).

    """
    runs = _as_list(results)
    many = len({r.meta.get("scenario") for r in runs}) > 1
    fig, axes = _figure(2, 2, (11.0, 7.0))
    panels = (("x [m]", 0), ("y [m]", 1), (r"$\theta$ [rad]", 2), (r"$\varphi$ [rad]", 3))
    for i, r in enumerate(runs):
        c = _COLOURS[i % len(_COLOURS)]
        tf, xf = np.asarray(r.t_fine), np.asarray(r.x_fine)
        for ax, (_, j) in zip(axes, panels, strict=True):
            ax.plot(tf, xf[:, j], color=c, lw=1.4, label=_label(r, many))
    # the reference as the controller saw it, held over each period: once in black when all runs share
    # it (the usual overlay of presets), else dashed in each run's colour
    refs = [(np.asarray(r.t), np.asarray(r.reference), np.asarray(r.t_fine)) for r in runs]
    longest = max(refs, key=lambda tr: tr[0].size)
    shared = all(np.array_equal(tr[1], longest[1][: tr[1].shape[0]]) for tr in refs)
    for i, (t, ref, tf) in enumerate([longest] if shared else refs):
        if not t.size:
            continue
        tt = np.append(t, tf[-1] if tf.size else t[-1])
        c = "k" if shared else _COLOURS[i % len(_COLOURS)]
        for j in (0, 1):
            axes[j].step(tt, np.append(ref[:, j], ref[-1, j]), where="post", color=c, ls="--", lw=1.0, alpha=0.8,
                         label="reference" if i == 0 and j == 0 else None)
    for ax, (name, _) in zip(axes, panels, strict=True):
        ax.set_ylabel(name)
    for ax in axes[2:]:
        ax.set_xlabel("t [s]")
    axes[0].legend(loc="best", fontsize=8)
    return _finish(fig, axes, path, title, _title(runs, "States response"))


def transient_window(runs: Sequence[Any], *, share: float = 0.9) -> float | None:
    """End [s] of the runs' transient: 1.5 times the time by which ``share`` of the applied thrust's
    and torque's total variation has happened (the latest run decides), at least 0.5 s; None when
    that is more than half the time axis (then a zoomed panel would show nothing new).
    """
    ends, span = [], 0.0
    for r in runs:
        t, u = np.asarray(r.t), np.asarray(r.u_applied, dtype=float)
        if t.size < 3 or not np.all(np.isfinite(u)):
            continue
        span = max(span, float(t[-1]))
        du = np.abs(np.diff(u, axis=0))
        var = du / np.maximum(du.sum(axis=0), 1e-12)  # each input's variation, normalised
        cum = np.cumsum(var.sum(axis=1)) / max(float(var.sum()), 1e-12)
        ends.append(float(t[1:][int(np.searchsorted(cum, share))]) if cum[-1] > 0 else 0.0)
    if not ends or span <= 0:
        return None
    end = max(0.5, 1.5 * max(ends))
    return end if end <= 0.5 * span else None


#: The hover-thrust line's colour (dash-dotted; dotted lines are the commands before clipping).
HOVER_COLOUR = "#8c564b"

#: The motors' colours for a single run: those of the propellers in the rendered rig (left red, right green).
MOTOR_COLOURS = ("#d62728", "#2ca02c")


def plot_inputs(results: Any, path: str | Path | None = None, *, title: str | None = None) -> Any:
    """Control actions: thrust T, torque M (applied solid, commanded dotted) and the two motor thrusts,
    with the thrust limit, the hover thrust and the motors' limits in the legends. When the action
    happens early (a step response), a second column zooms on the transient.

    The two motors are drawn in distinct colours for one run (red left, green right, as the
    propellers in the video); for several runs each run keeps its colour, left motor solid, right
    dash-dotted.

    Args:
        results: One RunResult or a sequence of them (overlaid).
        path: Output image (PNG, PDF, SVG, ...); None to only return the figure.
        title: Figure title (default: "Control actions, <scenario>").

    Returns:
        The ``matplotlib.figure.Figure``.

    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    runs = _as_list(results)
    many = len({r.meta.get("scenario") for r in runs}) > 1
    zoom = transient_window(runs)
    fig = Figure(figsize=(13.0 if zoom else 10.0, 8.5), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    cols = 2 if zoom else 1
    grid = fig.subplots(3, cols, sharex="col", squeeze=False,
                        gridspec_kw={"width_ratios": [1.7, 1.0]} if zoom else None)
    limits: set[float] = set()
    hovers: set[float] = set()
    single = len(runs) == 1
    for col in range(cols):
        axes = grid[:, col]
        for i, r in enumerate(runs):
            c = _COLOURS[i % len(_COLOURS)]
            t = np.asarray(r.t)
            if not t.size:
                continue
            tt = np.append(t, t[-1] + float(r.meta.get("Ts", TS_DEFAULT)))

            def held(a: np.ndarray) -> np.ndarray:
                return np.append(a, a[-1])

            ua, uc, mot = np.asarray(r.u_applied), np.asarray(r.u_cmd), np.asarray(r.motors)
            label = _label(r, many) if col == 0 else None
            axes[0].step(tt, held(ua[:, 0]), where="post", color=c, lw=1.4, label=label)
            axes[0].step(tt, held(uc[:, 0]), where="post", color=c, lw=0.9, ls=":")
            axes[1].step(tt, held(ua[:, 1]), where="post", color=c, lw=1.4)
            axes[1].step(tt, held(uc[:, 1]), where="post", color=c, lw=0.9, ls=":")
            cl, cr = MOTOR_COLOURS if single else (c, c)
            first = i == 0 and col == 0
            axes[2].step(tt, held(mot[:, 0]), where="post", color=cl, lw=1.3, label="left motor" if first else None)
            axes[2].step(tt, held(mot[:, 1]), where="post", color=cr, lw=1.3, ls="-" if single else "-.",
                         label="right motor" if first else None)
            p = r.params
            limits.add(p.thrust_max)
            hovers.add(p.hover_thrust)
        for k, lim in enumerate(sorted(limits)):
            lbl = col == 0 and k == 0
            axes[0].axhline(2 * lim, color="0.35", ls="--", lw=0.9,
                            label="T limit (both motors at max)" if lbl else None)
            axes[2].axhline(lim, color="0.35", ls="--", lw=0.9, label="motor limits (0, thrust_max)" if lbl else None)
        axes[2].axhline(0.0, color="0.35", ls="--", lw=0.9)
        for k, h in enumerate(sorted(hovers)):
            axes[0].axhline(h, color=HOVER_COLOUR, ls="-.", lw=1.2,  # not dotted: that is "commanded"
                            label="hover thrust" if col == 0 and k == 0 else None)
        if zoom and col == 1:
            axes[0].set_xlim(0.0, zoom)
            axes[0].set_title(f"the transient: first {zoom:.2g} s", fontsize=10)
        axes[2].set_xlabel("t [s]")
    left = grid[:, 0]
    left[0].plot([], [], color="0.3", lw=0.9, ls=":", label="commanded (before clipping)")
    left[0].set_ylabel("T [N]")
    left[1].set_ylabel("M [N m]")
    left[2].set_ylabel("motor thrust [N]")
    left[0].legend(loc="best", fontsize=8)
    left[2].legend(loc="best", fontsize=8)
    return _finish(fig, grid.ravel(), path, title, _title(runs, "Control actions"))
