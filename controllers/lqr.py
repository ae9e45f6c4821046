"""LQR with integral action and a steady-state Kalman filter (thesis sec. 2.9.4 and 2.10).

K (2, 10) by ``control.dlqr`` on the augmented model (eq. 35) with the weights of eq. 52-59
(presets design1..3); L (8, 4) the steady-state Kalman gain (``control.dlqe``, predictor form) for
process noise Q_e and measurement noise R_e (eq. 50), the noise entering every state (``noise_input:
all``, the thesis's) or only the velocities. The design functions are in
:mod:`uavrig.controllers._linear_design`; the filter runs like the Luenberger observer
(:mod:`uavrig.controllers._linear_law`). What each choice does to the observer poles is in
``docs/controllers.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from uavrig.controllers._linear import (
    N_AUG,
    LinearController,
    LinearDesign,
    LinearSettings,
    Weight,
    augment,
    kalman_gain,
    linear_design,
    lqr_gain,
    parse_weight,
)

from uavrig import coords, validate
from uavrig.controller import DesignModel

Q1 = [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]  # eq. 52
R1 = [0.01, 0.01]  # eq. 53
Q2 = [20, 20, 10, 10, 1, 1, 1, 1, 50, 50]  # eq. 55
R2 = [0.001, 0.001]  # eq. 56
Q3 = [50, 50, 20, 20, 10, 10, 10, 10, 100, 100]  # eq. 58
R3 = [0.005, 0.005]  # eq. 59
# Design 3 as the thesis ran it: these weights give its eq. 60 poles (Q3, R3 as printed do not; docs/thesis.md).
Q3_AS_RUN = [50, 50, 20, 20, 1, 1, 1, 1, 100, 100]
R3_AS_RUN = [0.0005, 0.0005]
Q_E = 10.0  # eq. 50, times I (8 x 8)
#: The lab rig's nominal latency (scenarios/lab.yaml: actuators.motor_tau, timing.*), which the
#: ``robust`` presets are designed for (docs/robust.md).
LAB_LATENCY = {"motor_tau": 0.04, "command_delay": 0.01, "measurement_delay": 0.01}
R_E = 0.001  # eq. 50, times I (4 x 4)
NOISE_INPUTS: tuple[str, ...] = ("all", "velocities")


def noise_input_matrix(kind: str) -> np.ndarray:
    """Process-noise input matrix G: (8, 8) identity for "all", (8, 4) [0; I] for "velocities"."""
    if kind == "all":
        return np.eye(coords.NX)
    return np.vstack([np.zeros((coords.NY, coords.NY)), np.eye(coords.NX - coords.NY)])


def design_gains(
    A_d: np.ndarray,
    B_d: np.ndarray,
    C_d: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    Q_e: np.ndarray,
    R_e: np.ndarray,
    G: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pure design on the augmented model.

    Args:
        A_d: Discrete state matrix (8, 8).
        B_d: Discrete input matrix (8, 2).
        C_d: Output matrix (4, 8).
        Q: State weight (10, 10) on [dx; x_I].
        R: Input weight (2, 2).
        Q_e: Process-noise covariance (q, q).
        R_e: Measurement-noise covariance (4, 4).
        G: Noise input matrix (8, q); identity by default.

    Returns:
        K (2, 10), P (10, 10) (LQR Riccati solution), L (8, 4) (predictor Kalman gain),
        P_e (8, 8) (a-priori error covariance).

    """
    A_aug, B_aug, _ = augment(A_d, B_d, C_d)
    K, P = lqr_gain(A_aug, B_aug, Q, R)
    L, P_e = kalman_gain(A_d, C_d, Q_e, R_e, G)
    return K, P, L, P_e


def latency_weights(model: Any, Q: np.ndarray) -> np.ndarray:
    """The (n_z + 2)-square weight on [z; x_I] that puts Q (10, 10) on [x (8); x_I (2)] and nothing on
    the motor and delay states of the latency model ``model``.
    """
    n_z = model.n_z
    idx = np.r_[0:coords.NX, n_z:n_z + 2]
    Q_z = np.zeros((n_z + 2, n_z + 2))
    Q_z[np.ix_(idx, idx)] = Q
    return Q_z


def latency_gains(model: Any, Q: np.ndarray, R: np.ndarray, Q_e: np.ndarray, R_e: np.ndarray,
                  G: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """LQR and Kalman design on a latency model (:func:`controllers._linear_latency.latency_model`).

    Returns K (2, n_z + 2), P (LQR Riccati solution), L (n_xi, 4) (predictor Kalman gain on xi, the
    noise G entering the plant's states), P_e (n_xi, n_xi).
    """
    A_aug, B_aug, _ = augment(model.A_z, model.B_z, model.C_z)
    try:
        K, P = lqr_gain(A_aug, B_aug, latency_weights(model, Q), R)
        G_xi = np.vstack([G, np.zeros((model.n_motor, G.shape[1]))])
        L, P_e = kalman_gain(model.Phi, model.C, Q_e, R_e, G_xi)
    except (ValueError, ArithmeticError) as exc:
        problem = " ".join(str(exc).split())
        raise ValueError(f"lqr: Riccati equation has no stabilising solution for these settings with latency "
                         f"({problem})") from exc
    return K, P, L, P_e


@dataclass(frozen=True, kw_only=True, eq=False)
class LQRSettings(LinearSettings):
    """Settings of :class:`LQRController` (see its docstring). ``Q_e`` is checked in the design: its
    size depends on ``noise_input``.
    """

    Q: np.ndarray = validate.setting(spec=Weight(N_AUG, definite=False))
    R: np.ndarray = validate.setting(spec=Weight(coords.NU, definite=True))
    Q_e: Any = validate.setting(Q_E)
    R_e: np.ndarray = validate.setting(R_E, Weight(coords.NY, definite=True))
    noise_input: str = validate.setting("all", validate.Choice(NOISE_INPUTS))


class LQRController(LinearController):
    """LQR with integral action and a steady-state Kalman filter, thesis sec. 2.9.4.

    Settings:
        Q: State weight on [dx; x_I] (10 diagonal entries, a 10x10 matrix, or a number times I).
        R: Input weight on du = [dT, dM] (2 entries, 2x2 or a number).
        Q_e: Process-noise covariance (8 entries / 8x8, or 4 / 4x4 with ``noise_input: velocities``, or a
            number; default 10).
        noise_input: "all" (G = I, default, the thesis's) or "velocities" (G = [0; I]).
        R_e: Measurement-noise covariance (4 entries, 4x4 or a number; default 0.001).
        anti_windup: "conditional" (default) or "none".
        observer_init: "measurement" (default) or "zero".
        observer_form: "current" (default; feedback on the filtered estimate) or "predictor".

    """

    name: ClassVar[str] = "lqr"
    description: ClassVar[str] = "LQR with integral action + steady-state Kalman filter"
    presets: ClassVar[Mapping[str, Mapping[str, Any]]] = {
        "design1": {"Q": Q1, "R": R1, "Q_e": Q_E, "R_e": R_E},
        "design2": {"Q": Q2, "R": R2, "Q_e": Q_E, "R_e": R_E},
        "design3": {"Q": Q3, "R": R3, "Q_e": Q_E, "R_e": R_E},
        # design1's weights on the model with the lab rig's latency (docs/robust.md: why these weights)
        "robust": {"Q": Q1, "R": R1, "Q_e": Q_E, "R_e": R_E, "latency": LAB_LATENCY},
        "design3-as-run": {"Q": Q3_AS_RUN, "R": R3_AS_RUN, "Q_e": Q_E, "R_e": R_E},
    }
    default_preset: ClassVar[str] = "design2"
    _estimator = "steady-state Kalman filter"
    settings_class: ClassVar[type] = LQRSettings

    def _design(self, design: DesignModel, config: LQRSettings) -> LinearDesign:
        self.Q = config.Q
        self.R = config.R
        self.G = noise_input_matrix(config.noise_input)
        self.Q_e = parse_weight(config.Q_e, "Q_e", self.G.shape[1], definite=False)
        self.R_e = config.R_e
        lin = design.linear
        try:
            K, P, L, P_e = design_gains(lin.A_d, lin.B_d, lin.C_d, self.Q, self.R, self.Q_e, self.R_e, self.G)
        except (ValueError, ArithmeticError) as exc:  # LinAlgError is a ValueError; slycot's an ArithmeticError
            problem = " ".join(str(exc).split())  # slycot's messages span several lines
            raise ValueError(f"{self.name}: Riccati equation has no stabilising solution for these settings "
                             f"({problem})") from exc
        self.P = P
        self.P_e = P_e
        return linear_design(design, K, L)

    def _design_latency(self, design: DesignModel, config: LQRSettings, model: Any) -> tuple[np.ndarray, np.ndarray]:
        """LQR on [z; x_I] with Q on the plant's states and the integrators (none on the motor and delay
        states); the Kalman filter on xi with the process noise on the plant's states.
        """
        self.Q, self.R = config.Q, config.R
        self.G = noise_input_matrix(config.noise_input)
        self.Q_e = parse_weight(config.Q_e, "Q_e", self.G.shape[1], definite=False)
        self.R_e = config.R_e
        K, P, L, P_e = latency_gains(model, self.Q, self.R, self.Q_e, self.R_e, self.G)
        self.P, self.P_e = P, P_e
        return K, L
