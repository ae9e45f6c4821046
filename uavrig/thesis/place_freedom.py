"""How much the free eigenvectors of a two-input pole placement move the thesis's numbers.

With two inputs, ``place()`` fixes the closed-loop poles but not the eigenvectors: every choice of the
parameter vectors g_j (K v_j = g_j, v_j = (A - p_j I)^-1 B g_j, K = G V^-1) places the same poles with
another gain. MATLAB's ``place`` (Kautsky-Nichols-Van Dooren) and SciPy's (Tits-Yang) choose differently,
so the thesis's peaks need not be ours. This module draws random parameter vectors (a seeded generator),
for the gain and the observer alike, and runs the thesis's configuration with each: the spread of the
peaks is the freedom's effect (docs/thesis.md).

    python -m uavrig.thesis.place_freedom [SAMPLES]
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from uavrig import validate
from uavrig.controller import DesignModel
from uavrig.controllers import POLE_TOL, LinearDesign, augment, linear_design, match_poles
from uavrig.controllers.pole_placement import PolePlacementController, PolePlacementSettings, observer_poles_from


def parametric_gain(A: np.ndarray, B: np.ndarray, poles: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A real gain K (m, n) with eig(A - B K) = poles, its eigenvectors from random parameter vectors.

    Args:
        A: State matrix (n, n); no requested pole may be one of its eigenvalues.
        B: Input matrix (n, m).
        poles: Requested poles (n,), conjugate pairs adjacent or not.
        rng: The generator of the parameter vectors.

    """
    n, m = B.shape
    p = np.asarray(poles, dtype=complex)
    G = np.zeros((m, n), dtype=complex)
    V = np.zeros((n, n), dtype=complex)
    done = np.zeros(n, dtype=bool)
    for j in range(n):
        if done[j]:
            continue
        g = rng.normal(size=m) + (1j * rng.normal(size=m) if p[j].imag != 0 else 0.0)
        v = np.linalg.solve(A - p[j] * np.eye(n), B @ g)
        G[:, j], V[:, j], done[j] = g, v, True
        if p[j].imag != 0:  # its conjugate gets the conjugate vector: K is real
            k = next(i for i in range(n) if not done[i] and abs(p[i] - np.conj(p[j])) < 1e-12)
            G[:, k], V[:, k], done[k] = np.conj(g), np.conj(v), True
    K = np.real(G @ np.linalg.inv(V))
    err = match_poles(np.linalg.eigvals(A - B @ K), p)
    if not err <= POLE_TOL:
        raise ValueError(f"parametric placement missed the poles by {err:.1e}")
    return K


@dataclass(frozen=True, kw_only=True, eq=False)
class RandomEigenvectorSettings(PolePlacementSettings):
    """:class:`PolePlacementSettings` with the seed of the eigenvector choice."""

    eigenvector_seed: int = validate.setting(0, validate.Integer(lo=0))


class RandomEigenvectorPlacement(PolePlacementController):
    """Pole placement with the same poles as ``pole-placement`` and randomly chosen eigenvectors (gain and observer)."""

    name: ClassVar[str] = "pole-placement-random-eigenvectors"
    settings_class: ClassVar[type] = RandomEigenvectorSettings

    def _design(self, design: DesignModel, config: Any) -> LinearDesign:
        rng = np.random.default_rng(config.eigenvector_seed)
        lin = design.linear
        A_aug, B_aug, _ = augment(lin.A_d, lin.B_d, lin.C_d)
        K = parametric_gain(A_aug, B_aug, config.poles, rng)
        p_obs = observer_poles_from(config.poles, config.observer_factor)
        L = parametric_gain(lin.A_d.T, lin.C_d.T, p_obs, rng).T
        self.requested_poles = {"closed loop": config.poles, "observer": p_obs}
        return linear_design(design, K, L)


def spread(samples: int = 8, *, preset: str = "poles1", model: str = "thesis") -> dict[str, Any]:
    """Peaks of ``preset`` on scenarios 2 and 3 for SciPy's placement and ``samples`` random eigenvector choices.

    Returns:
        ``{"scipy": {scenario: {metric: value}}, "random": {scenario: {metric: [min, max]}}, "samples": n}``.

    """
    from uavrig import sim
    from uavrig.thesis import config

    settings: Mapping[str, Any] = {**PolePlacementController.presets[preset], **config.THESIS_LOOP}
    metrics = ("peak_T", "peak_abs_M", "max_abs_theta")
    out: dict[str, Any] = {"scipy": {}, "random": {}, "samples": samples, "diverged": {}}
    for sc in ("scenario2", "scenario3"):
        scen = config.scenario(sc, model)
        r = sim.run(scen, "pole-placement", preset=preset, overrides=config.THESIS_LOOP)
        out["scipy"][sc] = {m: float(r.metrics[m]) for m in metrics}
        values: dict[str, list[float]] = {m: [] for m in metrics}
        diverged = 0
        for seed in range(samples):
            rr = sim.run(scen, RandomEigenvectorPlacement, overrides={**settings, "eigenvector_seed": seed})
            if rr.meta["end_reason"] != "completed":
                diverged += 1
                continue
            for m in metrics:
                values[m].append(float(rr.metrics[m]))
        out["random"][sc] = {m: [min(v), max(v)] if v else None for m, v in values.items()}
        out["diverged"][sc] = diverged
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(spread(int(sys.argv[1]) if len(sys.argv) > 1 else 8), indent=1))
