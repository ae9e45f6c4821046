"""Pole maps of discrete-time designs: unit circle, open-loop poles and each closed-loop group."""

from __future__ import annotations

from pathlib import Path

import numpy as np

_MARKERS = ("o", "s", "^", "D", "v", "P", "*", "X")


def plot_pole_map(
    open_loop: np.ndarray, groups: dict[str, np.ndarray], path: str | Path, title: str = ""
) -> Path:
    """Draw a z-plane pole map and save it (format from the file suffix, e.g. .png, .pdf, .svg).

    Args:
        open_loop: Open-loop discrete-time eigenvalues (n,) complex, drawn as black crosses.
        groups: Named groups of eigenvalues (each (m,) complex), e.g. {"closed loop": ..., "observer": ...};
            each gets its own marker and colour.
        path: Output file; its folder is created.
        title: Figure title.

    Returns:
        The path written.

    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    try:
        th = np.linspace(0.0, 2 * np.pi, 400)
        ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8, label="unit circle")
        ax.axhline(0.0, color="0.85", lw=0.6, zorder=0)
        ax.axvline(0.0, color="0.85", lw=0.6, zorder=0)
        ol = np.asarray(open_loop, dtype=complex).reshape(-1)
        ax.scatter(ol.real, ol.imag, marker="x", s=60, color="k", lw=1.5, label="open loop", zorder=3)
        for i, (name, poles) in enumerate(groups.items()):
            z = np.asarray(poles, dtype=complex).reshape(-1)
            ax.scatter(z.real, z.imag, marker=_MARKERS[i % len(_MARKERS)], s=36, facecolors="none",
                       edgecolors=f"C{i}", lw=1.3, label=name, zorder=4)
        pts = np.concatenate([ol] + [np.asarray(p, dtype=complex).reshape(-1) for p in groups.values()])
        lim = max(1.1, float(np.max(np.abs(pts))) * 1.05) if pts.size else 1.1
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        if title:
            ax.set_title(title)
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)
    return path
