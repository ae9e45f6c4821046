"""Output feedback with integral action by pole placement, and a Luenberger observer (thesis sec. 2.9).

K (2, 10) places the ten closed-loop poles of the augmented model (eq. 35; presets p_CL1..3 of
eq. 38, 40, 42); L (8, 4) places the observer poles, by default ``observer_factor`` times the first
eight closed-loop poles (eq. 39, 41, 43). The design functions are in
:mod:`uavrig.controllers._linear_design`; how repeated poles are handled, why the first eight poles, and
how well the presets are placed is described in ``docs/controllers.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from uavrig.controllers._linear import (
    N_AUG,
    N_INT,
    LinearController,
    LinearDesign,
    LinearSettings,
    Poles,
    augment,
    linear_design,
    observer_gain_place,
    parse_complex_list,
    place_poles,
)

from uavrig import coords, validate
from uavrig.controller import DesignModel
from uavrig.timegrid import TS_DEFAULT

# Thesis eq. 38, 40, 42 (complex poles as strings so that presets stay JSON/YAML friendly).
P_CL1 = [0.6, 0.61, "0.9+0.15j", "0.9-0.15j", 0.9, 0.91, "0.7+0.2j", "0.7-0.2j", 0.0, 0.0]
P_CL2 = [0.9, 0.91, "0.95+0.25j", "0.95-0.25j", 0.9, 0.91, "0.8+0.2j", "0.8-0.2j", 0.0, 0.0]
P_CL3 = ["0.7+0.3j", "0.7-0.3j", "0.9+0.25j", "0.9-0.25j", "0.9+0.1j", "0.9-0.1j", "0.8+0.2j", "0.8-0.2j", 0.0, 0.0]
#: The ``robust`` preset's poles (docs/robust.md): the eight slowest closed-loop poles of LQR ``robust``
#: on the lab rig (rounded to 4 digits), its two next; the four fastest (-0.33, -0.08, 0, 0) moved to
#: 0, 0.05, 0.1, 0.2 (``latency_poles``: real and >= 0, so they map to another Ts).
P_ROBUST = ["0.9637+0.1379j", "0.9637-0.1379j", "0.8995+0.1653j", "0.8995-0.1653j", "0.8721+0.1432j",
            "0.8721-0.1432j", "0.8484+0.069j", "0.8484-0.069j", 0.76, 0.29]
P_ROBUST_LATENCY = [0.0, 0.05, 0.1, 0.2]
LAB_LATENCY = {"motor_tau": 0.04, "command_delay": 0.01, "measurement_delay": 0.01}  # as lqr.LAB_LATENCY
OBSERVER_FACTOR = 0.2  # eq. 39, 41, 43: observer five times faster
POLES_TS = TS_DEFAULT  # [s] the sample period the thesis chose its poles for (0.05 s)


def map_poles(poles: np.ndarray, ratio: float, key: str = "poles") -> np.ndarray:
    """Discrete poles (n,) chosen for a period Ts0, moved to a period Ts = ratio Ts0: z -> z**ratio.

    This keeps each pole's continuous-time equivalent s = ln(z) / Ts0 (a pole at 0, deadbeat, stays at
    0). ``ratio == 1`` returns the poles unchanged. The principal branch maps a conjugate pair to a
    conjugate pair.

    Raises:
        ValueError: for a negative real pole, which has no continuous-time equivalent to keep.

    """
    p = np.asarray(poles, dtype=complex)
    if ratio == 1.0:
        return p
    bad = [str(z) for z in p if z.imag == 0 and z.real < 0]
    if bad:
        raise ValueError(f"setting '{key}': negative real poles {bad} cannot be moved to another sample period "
                         "(no continuous-time equivalent); give poles for this Ts and set poles_Ts to it")
    return np.array([0j if z == 0 else z**ratio for z in p], dtype=complex)


def design_gains(
    A_d: np.ndarray,
    B_d: np.ndarray,
    C_d: np.ndarray,
    poles: np.ndarray,
    observer_poles: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Pure design: K (2, 10) placing eig(A_aug - B_aug K) at ``poles`` (10,), L (8, 4) placing
    eig(A_d - L C_d) at ``observer_poles`` (8,).
    """
    A_aug, B_aug, _ = augment(A_d, B_d, C_d)
    K = place_poles(A_aug, B_aug, poles, what="closed-loop poles")
    L = observer_gain_place(A_d, C_d, observer_poles)
    return K, L


def observer_poles_from(poles: np.ndarray, factor: float) -> np.ndarray:
    """Observer poles (8,): ``factor`` times the first eight of the ten closed-loop poles."""
    return factor * np.asarray(poles, dtype=complex)[: coords.NX]


def latency_extra_poles(model: Any) -> tuple[np.ndarray, np.ndarray]:
    """The open-loop poles of a latency model's added states: the motor lag's e^(-Ts/tau) (one per
    motor state) and 0 for each stored command (2 per sample in flight).
    """
    tau = model.latency.motor_tau
    motor = np.full(model.n_motor, math.exp(-model.Ts / tau) if tau > 0 else 0.0, dtype=complex)
    return motor, np.zeros(2 * model.n_past, dtype=complex)


@dataclass(frozen=True, kw_only=True, eq=False)
class PolePlacementSettings(LinearSettings):
    """Settings of :class:`PolePlacementController` (see its docstring)."""

    poles: np.ndarray = validate.setting(spec=Poles(N_AUG), doc=f"a list of {N_AUG} closed-loop poles")
    observer_factor: float = validate.setting(
        OBSERVER_FACTOR, validate.Number(0.0, lo_open=True, expect="a positive number"))
    observer_poles: np.ndarray | None = validate.setting(None, validate.Nullable(Poles(coords.NX)))
    poles_Ts: float = validate.setting(
        POLES_TS, validate.Number(0.0, lo_open=True, expect="a positive number of seconds"))
    #: With ``latency``: the closed-loop poles of the motor and delay states (null: where they are in
    #: open loop, see :func:`latency_extra_poles`).
    latency_poles: np.ndarray | None = validate.setting(None, validate.Nullable(Poles()))


class PolePlacementController(LinearController):
    """Output feedback with integral action (pole placement) and a Luenberger observer, thesis sec. 2.9.

    Settings:
        poles: Ten discrete closed-loop poles of the augmented model (numbers, "a+bj" strings or
            [re, im] pairs).
        observer_factor: Observer poles = factor x the first eight ``poles`` (default 0.2).
        observer_poles: Eight explicit observer poles (overrides ``observer_factor``), or null.
        poles_Ts: The sample period [s] the poles (and observer poles) are given for (default 0.05,
            the thesis's). When the run's Ts differs, each pole z is placed at z**(Ts / poles_Ts), which
            keeps its continuous-time equivalent: the presets give the same dynamics at any Ts.
        anti_windup: "conditional" (default) or "none".
        observer_init: "measurement" (default) or "zero".
        observer_form: "current" (default; feedback on the filtered estimate) or "predictor".

    """

    name: ClassVar[str] = "pole-placement"
    description: ClassVar[str] = "Output feedback with integral action by pole placement + Luenberger observer"
    presets: ClassVar[Mapping[str, Mapping[str, Any]]] = {
        "poles1": {"poles": P_CL1, "observer_factor": OBSERVER_FACTOR},
        "poles2": {"poles": P_CL2, "observer_factor": OBSERVER_FACTOR},
        "poles3": {"poles": P_CL3, "observer_factor": OBSERVER_FACTOR},
        "robust": {"poles": P_ROBUST, "observer_factor": OBSERVER_FACTOR, "latency": LAB_LATENCY,
                   "latency_poles": P_ROBUST_LATENCY},
    }
    default_preset: ClassVar[str] = "poles1"
    _estimator = "Luenberger observer"
    settings_class: ClassVar[type] = PolePlacementSettings

    def _design(self, design: DesignModel, config: PolePlacementSettings) -> LinearDesign:
        poles = config.poles
        obs = config.observer_poles
        if obs is None:
            p_obs = parse_complex_list(list(observer_poles_from(poles, config.observer_factor)), "observer_factor")
        else:
            p_obs = obs
        ratio = design.Ts / config.poles_Ts
        poles = map_poles(poles, ratio, "poles")
        p_obs = map_poles(p_obs, ratio, "observer_poles" if obs is not None else "poles")
        lin = design.linear
        K, L = design_gains(lin.A_d, lin.B_d, lin.C_d, poles, p_obs)
        self.requested_poles = {"closed loop": poles, "observer": p_obs}
        return linear_design(design, K, L)

    def _design_latency(self, design: DesignModel, config: PolePlacementSettings, model: Any
                        ) -> tuple[np.ndarray, np.ndarray]:
        """K places the ten ``poles`` (or all n_z + 2 when that many are given) on [z; x_I]; L the observer
        poles on xi. Unnamed poles stay where the lag and delay put them: e^(-Ts/tau) for the motor states,
        0 for the commands in flight (``latency_extra_poles``).
        """
        ratio = design.Ts / config.poles_Ts
        poles = map_poles(config.poles, ratio, "poles")
        obs = config.observer_poles
        p_obs = observer_poles_from(config.poles, config.observer_factor) if obs is None else obs
        p_obs = map_poles(p_obs, ratio, "observer_poles" if obs is not None else "poles")
        motor, past = latency_extra_poles(model)
        n_aug = model.n_z + N_INT
        if config.latency_poles is not None:
            extra = map_poles(config.latency_poles, ratio, "latency_poles")
            if extra.size != n_aug - N_AUG:
                raise ValueError(f"setting 'latency_poles': this latency model has {n_aug - N_AUG} more states "
                                 f"than the thesis's, got {extra.size} poles")
        else:
            extra = np.concatenate([motor, past])
        full = np.concatenate([poles, extra])
        p_obs = np.concatenate([p_obs, motor])
        A_aug, B_aug, _ = augment(model.A_z, model.B_z, model.C_z)
        K = place_poles(A_aug, B_aug, full, what="closed-loop poles")
        L = observer_gain_place(model.Phi, model.C, p_obs)
        self.requested_poles = {"closed loop": full, "observer": p_obs}
        return K, L
