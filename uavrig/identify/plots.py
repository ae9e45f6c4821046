"""Figures of a fit: measured against simulated outputs, one panel per output and experiment, each
with the residual (measured minus fitted) under it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.identify.data import Dataset

_UNITS = {"x": "m", "y": "m", "thrust_N": "N"}  # the other outputs are angles [rad]


def plot_fit(path: str | Path | None, datasets: Sequence[Dataset], result: object) -> Any:
    """A figure of every fitted output: the data and the model at the estimates (with the fit %), and
    under it the residual, measured minus fitted, with its RMS. Written to ``path`` (PNG) when given;
    returns the Matplotlib Figure.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sims = result.simulated  # type: ignore[attr-defined]
    panels = [(d, o, j, Y) for d, (outs, Y) in zip(datasets, sims, strict=True) for j, o in enumerate(outs)]
    fig = Figure(figsize=(8, 3.4 * len(panels)), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2 * len(panels), 1, height_ratios=[2.2, 1.0] * len(panels))
    for i, (d, o, j, Y) in enumerate(panels):
        ax = fig.add_subplot(grid[2 * i])
        res_ax = fig.add_subplot(grid[2 * i + 1], sharex=ax)
        y = d.columns[o]
        residual = y - Y[:, j]
        fit = 100.0 * (1.0 - np.linalg.norm(residual) / max(np.linalg.norm(y - y.mean()), 1e-300))
        ax.plot(d.t, y, ".", ms=2, color="0.4", label="measured")
        ax.plot(d.t, Y[:, j], "-", lw=1.2, color="C0", label=f"simulated (fit {fit:.1f} %)")
        unit = _UNITS.get(o, "rad")
        name = o.removesuffix("_N")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_title(f"{d.name or d.source}: {o}", fontsize=9)
        ax.legend(fontsize=8, loc="upper right")
        ax.tick_params(labelbottom=False)
        rms = float(np.sqrt(np.mean(residual**2)))
        res_ax.axhline(0.0, color="0.6", lw=0.8)
        res_ax.plot(d.t, residual, ".", ms=2, color="C3", label=f"measured - fitted (RMS {rms:.3g} {unit})")
        res_ax.set_ylabel(f"residual [{unit}]")
        res_ax.legend(fontsize=8, loc="upper right")
        for a in (ax, res_ax):
            a.grid(True, alpha=0.3)
        res_ax.set_xlabel("t [s]")
    est = ", ".join(f"{k} = {v:.4g}" for k, v in result.estimates.items())  # type: ignore[attr-defined]
    fig.suptitle(f"output-error fit: {est}", fontsize=10)
    if path is not None:
        from uavrig.files import atomic_file

        with atomic_file(Path(path)) as tmp:
            fig.savefig(tmp, format="png")
    return fig
