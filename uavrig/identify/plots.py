"""Figures of a fit: measured against simulated outputs, one panel per output and experiment."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uavrig.identify.data import Dataset


def plot_fit(path: str | Path, datasets: Sequence[Dataset], result: object) -> None:
    """Write a PNG of every fitted output: the data and the model at the estimates, with the fit %."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sims = result.simulated  # type: ignore[attr-defined]
    panels = [(d, o, j, Y) for d, (outs, Y) in zip(datasets, sims, strict=True) for j, o in enumerate(outs)]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels)), squeeze=False, sharex=False)
    for ax, (d, o, j, Y) in zip(axes[:, 0], panels, strict=True):
        y = d.columns[o]
        fit = 100.0 * (1.0 - np.linalg.norm(y - Y[:, j]) / max(np.linalg.norm(y - y.mean()), 1e-300))
        ax.plot(d.t, y, ".", ms=2, color="0.4", label="measured")
        ax.plot(d.t, Y[:, j], "-", lw=1.2, color="C0", label=f"simulated (fit {fit:.1f} %)")
        unit = {"x": "m", "y": "m", "thrust_N": "N"}.get(o, "rad")
        ax.set_ylabel(f"{o.removesuffix('_N')} [{unit}]")
        ax.set_title(f"{d.name or d.source}: {o}", fontsize=9)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    est = ", ".join(f"{k} = {v:.4g}" for k, v in result.estimates.items())  # type: ignore[attr-defined]
    fig.suptitle(f"output-error fit: {est}", fontsize=10)
    fig.tight_layout()
    from uavrig.outputs import atomic_file

    try:
        with atomic_file(Path(path)) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
