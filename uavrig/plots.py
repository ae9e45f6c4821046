"""Figures of closed-loop runs in the style of the thesis's Fig. 22-36: the states response (x, y,
theta, phi, reference dashed) and the control actions (T, M, and the two motors with their limits).

Each function takes one :class:`~uavrig.results.RunResult` or several (overlaid, one colour per run,
as the thesis overlays its three presets) and writes a PNG. Matplotlib's Agg canvas is used
directly (no pyplot state, no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.render import run_label
from uavrig.sampling import TS_DEFAULT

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
    """Write a Matplotlib figure atomically (:func:`uavrig.outputs.atomic_file`; the format from the
    extension, checked first); returns the path.
    """
    from uavrig.outputs import atomic_file, check_writable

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


def plot_inputs(results: Any, path: str | Path | None = None, *, title: str | None = None) -> Any:
    """Control actions: thrust T, torque M (applied solid, commanded dotted) and the two motor thrusts
    with their limits 0..thrust_max.

    Args:
        results: One RunResult or a sequence of them (overlaid).
        path: Output image (PNG, PDF, SVG, ...); None to only return the figure.
        title: Figure title (default: "Control actions, <scenario>").

    Returns:
        The ``matplotlib.figure.Figure``.

    """
    runs = _as_list(results)
    many = len({r.meta.get("scenario") for r in runs}) > 1
    fig, axes = _figure(3, 1, (10.0, 8.5))
    limits: set[float] = set()
    hovers: set[float] = set()
    for i, r in enumerate(runs):
        c = _COLOURS[i % len(_COLOURS)]
        t = np.asarray(r.t)
        if not t.size:
            continue
        tt = np.append(t, t[-1] + float(r.meta.get("Ts", TS_DEFAULT)))

        def held(a: np.ndarray) -> np.ndarray:
            return np.append(a, a[-1])

        ua, uc, mot = np.asarray(r.u_applied), np.asarray(r.u_cmd), np.asarray(r.motors)
        label = _label(r, many)
        axes[0].step(tt, held(ua[:, 0]), where="post", color=c, lw=1.4, label=label)
        axes[0].step(tt, held(uc[:, 0]), where="post", color=c, lw=0.9, ls=":")
        axes[1].step(tt, held(ua[:, 1]), where="post", color=c, lw=1.4)
        axes[1].step(tt, held(uc[:, 1]), where="post", color=c, lw=0.9, ls=":")
        axes[2].step(tt, held(mot[:, 0]), where="post", color=c, lw=1.3, label="left motor" if i == 0 else None)
        axes[2].step(tt, held(mot[:, 1]), where="post", color=c, lw=1.3, ls="-.",
                     label="right motor" if i == 0 else None)
        p = r.params
        limits.add(p.thrust_max)
        hovers.add(p.hover_thrust)
    for lim in sorted(limits):
        axes[0].axhline(2 * lim, color="0.4", ls="--", lw=0.8)
        axes[2].axhline(lim, color="0.4", ls="--", lw=0.8, label="motor limits" if lim == min(limits) else None)
    axes[2].axhline(0.0, color="0.4", ls="--", lw=0.8)
    for h in sorted(hovers):
        axes[0].axhline(h, color="0.6", ls=(0, (1, 3)), lw=0.8)
    axes[0].plot([], [], color="0.3", lw=0.9, ls=":", label="commanded (before clipping)")
    axes[0].set_ylabel("T [N]")
    axes[1].set_ylabel("M [N m]")
    axes[2].set_ylabel("motor thrust [N]")
    axes[2].set_xlabel("t [s]")
    axes[0].legend(loc="best", fontsize=8)
    axes[2].legend(loc="best", fontsize=8)
    return _finish(fig, axes, path, title, _title(runs, "Control actions"))
