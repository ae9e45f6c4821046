"""The thesis's designs on its model: gains, closed-loop and observer poles, matched to the printed sets.

The designs are the registered linear controllers with their presets, built on the analytic
linearization of :func:`uavrig.thesis.config.model_params` (so the printed model by default), exactly
as a run builds them.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from uavrig.controller import Controller, DesignModel
from uavrig.thesis import printed
from uavrig.thesis.config import THESIS_LOOP, model_params
from uavrig.timegrid import TS_DEFAULT


@lru_cache(maxsize=4)
def design_model(model: str = "thesis") -> DesignModel:
    """The design model of ``model``: its analytic linearization about hover at Ts = 0.05 s."""
    from uavrig.model.linearize import linearize

    p = model_params(model)
    return DesignModel(params=p, linear=linearize(p, Ts=TS_DEFAULT, source="analytic"), Ts=TS_DEFAULT)


def build(controller: str, preset: str, model: str = "thesis") -> Controller:
    """The registered ``controller`` with ``preset`` and the thesis's loop settings, on ``model``."""
    from uavrig.registry import build_controller

    return build_controller(controller, design_model(model), preset=preset, overrides=THESIS_LOOP)


def sorted_poles(poles: np.ndarray) -> list[complex]:
    """One pole of each conjugate pair (the one with imag >= 0) and the real poles, largest real part first."""
    p = [complex(z) for z in np.asarray(poles, dtype=complex) if z.imag >= -1e-12]
    return sorted(p, key=lambda z: (-round(z.real, 9), -abs(z.imag)))


def match_printed(achieved: np.ndarray, texts: tuple[str, ...]) -> list[tuple[str, complex]]:
    """Each printed pole with an achieved pole (conjugates folded to imag >= 0), one to one, the assignment
    of least total distance (SciPy's ``linear_sum_assignment``).
    """
    from scipy.optimize import linear_sum_assignment

    left = sorted_poles(achieved)
    wanted = [complex(*printed.parse_pole(t)[:2]) for t in texts]
    cost = np.array([[abs(z - w) for w in left] for z in wanted])
    rows, cols = linear_sum_assignment(cost)
    return [(texts[i], left[j]) for i, j in zip(rows, cols, strict=True)]


def format_pole(z: complex, like: str) -> str:
    """``z`` written with the digits of the printed pole ``like`` ("0.937+0.245j")."""
    _, _, dr, di = printed.parse_pole(like)
    re = printed.round_to(z.real, dr) + 0.0  # + 0.0: no "-0.0"
    if "+" not in like:
        return f"{re:.{dr}f}"
    return f"{re:.{dr}f}+{printed.round_to(abs(z.imag), di):.{di}f}j"
