"""Analysis of the linearized rig (thesis sec. 2.8): stability, reachability, observability, pole maps."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from uavrig.model.linearize import LinearModel

SCHUR_TOL = 1e-9  # |lambda| below 1 - SCHUR_TOL counts as strictly inside the unit circle


@dataclass(frozen=True)
class Analysis:
    """Results of the analysis of a :class:`~uavrig.model.linearize.LinearModel`.

    Attributes:
        eig_c: Continuous-time eigenvalues (8,) complex, sorted by real part.
        eig_d: Discrete-time eigenvalues (8,) complex, sorted by modulus.
        schur: True when every |eig_d| < 1 (asymptotically stable).
        max_abs_eig_d: Largest |eig_d|.
        reachability_rank: Rank of [B_d, A_d B_d, ..., A_d^7 B_d] (python-control ``ctrb``).
        observability_rank: Rank of [C_d; C_d A_d; ...; C_d A_d^7] (python-control ``obsv``).
        n: State dimension.
    """

    eig_c: np.ndarray
    eig_d: np.ndarray
    schur: bool
    max_abs_eig_d: float
    reachability_rank: int
    observability_rank: int
    n: int


def analyze(lm: LinearModel) -> Analysis:
    """Eigenvalues, Schur test and the reachability/observability ranks of the discrete model."""
    eig_c = np.linalg.eigvals(lm.A_c)
    eig_c = eig_c[np.lexsort((eig_c.imag, eig_c.real))]
    eig_d = np.linalg.eigvals(lm.A_d)
    eig_d = eig_d[np.lexsort((eig_d.imag, np.abs(eig_d)))]
    max_abs = float(np.max(np.abs(eig_d)))
    n = lm.A_d.shape[0]
    return Analysis(
        eig_c=eig_c,
        eig_d=eig_d,
        schur=bool(max_abs < 1.0 - SCHUR_TOL),
        max_abs_eig_d=max_abs,
        reachability_rank=int(np.linalg.matrix_rank(control.ctrb(lm.A_d, lm.B_d))),
        observability_rank=int(np.linalg.matrix_rank(control.obsv(lm.A_d, lm.C_d))),
        n=n,
    )


def complex_pairs(values: np.ndarray) -> list[list[float]]:
    """Complex numbers as JSON-friendly [re, im] pairs."""
    return [[float(np.real(v)), float(np.imag(v))] for v in np.asarray(values)]


#: How far from z = 1 a pole is drawn in the pole map's zoom [unit of z].
ZOOM_RADIUS = 0.35


def zoom_window(poles: np.ndarray, radius: float = ZOOM_RADIUS) -> tuple[tuple[float, float], tuple[float, float]]:
    """The pole map's zoom: a square window (x and y limits) holding every pole within ``radius`` of
    z = 1 (those outside the unit circle too) and z = 1 itself, with a 15 % margin.
    """
    pts = np.asarray(poles, dtype=complex).ravel()
    near = pts[np.abs(pts - 1) < radius]
    re = np.append(near.real, 1.0)
    im = np.append(np.abs(near.imag), 0.0)
    half = max(0.5 * float(re.max() - re.min()), float(im.max()), 0.025) * 1.15  # a square: the axes are equal
    mid = 0.5 * float(re.max() + re.min())
    return (mid - half, mid + half), (-half, half)


def plot_pole_map(
    path: str | Path,
    open_loop: np.ndarray,
    groups: dict[str, np.ndarray] | None = None,
    *,
    title: str = "Pole map (discrete time)",
    zoom: bool = True,
) -> Path:
    """Write a pole map: unit circle, open-loop poles (x) and optional further groups of poles.

    Args:
        path: Output image file (PNG, SVG or PDF by suffix).
        open_loop: Open-loop discrete eigenvalues (n,).
        groups: Further named sets of poles (for example closed loop, observer), each drawn with its own marker.
        title: Figure title.
        zoom: Add a second panel zoomed on the region near z = 1, where the rig's slow poles lie.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    groups = groups or {}
    markers = ["o", "s", "^", "D", "v"]
    ncols = 2 if zoom else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 5), squeeze=False)
    all_poles = [np.asarray(open_loop)] + [np.asarray(v) for v in groups.values()]
    for i, ax in enumerate(axes[0]):
        th = np.linspace(0, 2 * np.pi, 400)
        ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8, label="unit circle")
        ax.axhline(0, color="0.7", lw=0.5)
        ax.axvline(0, color="0.7", lw=0.5)
        ax.plot(open_loop.real, open_loop.imag, "x", color="C3", ms=9, mew=2, label="open loop")
        for j, (name, poles) in enumerate(groups.items()):
            poles = np.asarray(poles)
            ax.plot(poles.real, poles.imag, markers[j % len(markers)], mfc="none", color=f"C{j}", ms=8, label=name)
        ax.set_aspect("equal")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.set_xlim(-1.15, 1.15)
            ax.set_ylim(-1.15, 1.15)
            ax.set_title(title)
            ax.legend(loc="lower left", fontsize=8)
        else:
            (x0, x1), (y0, y1) = zoom_window(np.concatenate(all_poles))
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            ax.set_title("zoom near z = 1")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
