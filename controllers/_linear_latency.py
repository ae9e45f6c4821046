"""Linear designs that know the rig's latency: the ``latency`` setting, its design and its law.

The ``latency`` setting of the linear controllers (a :class:`~uavrig.model.latency.Latency`, or
``scenario``) makes the design model :func:`uavrig.model.latency.latency_model`: the 8 states of the
rig at the measuring instants t_k - d_m, the motor lag's two states, and the commands in flight. The
estimator (Luenberger or Kalman) estimates the rig and motor states from the delayed outputs, the
commands in flight are the controller's own (the applied ones: clipped by the motors' rule), and the
state feedback on [estimate; commands in flight; x_I] is a feedback on the present state predicted
through them (:attr:`~uavrig.model.latency.LatencyModel.P_now` gives that state, logged as the
estimate). The integrator integrates the measured position error, as without latency; the
anti-windup rule is the same (hold it while a motor saturates). docs/robust.md shows what it gains.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from uavrig.controllers._linear_law import (
    N_INT,
    applied_input,
    augment,
    first_prediction,
    integrator_step,
    loop_poles,
    observe,
)

from uavrig import coords, validate
from uavrig.model.latency import LATENCY_KEYS, LATENCY_MAX, Latency, LatencyModel


class LatencySpec(validate.Spec):
    """The ``latency`` setting: null or ``off`` (none, the default), ``scenario`` (the nominal values
    the scenario declares), or a mapping with keys among motor_tau, command_delay, measurement_delay
    (seconds, each 0..1; a missing key is 0). Returns None, ``"scenario"`` or a :class:`Latency`.
    """

    expect = ("null, 'off', 'scenario' or a mapping with keys among motor_tau, command_delay, "
              "measurement_delay (seconds)")

    def check(self, value: Any, path: str = "") -> Latency | str | None:
        """None, "scenario" or a Latency; :class:`~uavrig.validate.BadValueError` naming ``path``."""
        if value is None or value == "off" or value is False:
            return None
        if value == "scenario":
            return "scenario"
        if isinstance(value, Latency):
            return value
        if not isinstance(value, Mapping):
            raise self.fail(path, value)
        num = validate.Number(lo=0.0, hi=LATENCY_MAX, what="s")
        checked = validate.MappingOf({k: num for k in LATENCY_KEYS}).check(value, path)
        return Latency(**checked)


@dataclass(frozen=True)
class LatencyDesign:
    """Gains and model of a linear design with latency.

    Attributes:
        model: The design model.
        K: State feedback (2, n_z + 2) on [xi_hat; past commands; x_I].
        L: Predictor-form estimator gain (n_xi, 4) on the innovation.
        u_e, x_e, a1, thrust_max: Hover input and state, mixer arm, motor limit.

    """

    model: LatencyModel
    K: np.ndarray
    L: np.ndarray
    u_e: np.ndarray
    x_e: np.ndarray
    a1: float
    thrust_max: float

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_aug, B_aug) of the model with the integrators (thesis eq. 35 on z)."""
        A_aug, B_aug, _ = augment(self.model.A_z, self.model.B_z, self.model.C_z)
        return A_aug, B_aug

    def poles(self) -> dict[str, np.ndarray]:
        """Discrete eigenvalues: "closed loop" eig(A_aug - B_aug K), "observer" eig(Phi - L C)."""
        return loop_poles(*self.augmented(), self.K, self.model.Phi, self.L, self.model.C)


class LatencyLaw:
    """Estimator + integrator + state feedback on the latency model (the loop of :class:`LinearLaw`).

    Per sample: innovation e = dy - C xi_pred; xi_hat = xi_pred + M e (current form, M = Phi^-1 L) or
    xi_pred; u = u_e - K [xi_hat; past commands; x_I]; the applied command (clipped by the motors'
    rule) enters the prediction and the store of commands in flight; the integrator as in LinearLaw.
    """

    def __init__(self, design: LatencyDesign, *, anti_windup: str = "conditional",
                 observer_init: str = "measurement", observer_form: str = "current") -> None:
        self.d = design
        self.anti_windup, self.observer_init, self.observer_form = anti_windup, observer_init, observer_form
        mdl = design.model
        self._y_e = mdl.C[:, :coords.NX] @ design.x_e
        self.current_gain = np.linalg.solve(mdl.Phi, design.L)
        self.reset()

    def reset(self) -> None:
        """Clear the estimate, the commands in flight (hover) and the integrator."""
        mdl = self.d.model
        self.xi_pred = np.zeros(mdl.n_xi)
        self.past = np.zeros(mdl.n_z - mdl.n_xi)
        self.x_int = np.zeros(N_INT)
        self._started = False

    def step(self, r: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """One sample: reference r (2,) and measurement y (4,) -> command u (2,) and the log (as LinearLaw's)."""
        d, mdl = self.d, self.d.model
        m = coords.NU
        dy = np.asarray(y, dtype=float) - self._y_e
        if not self._started:
            self.xi_pred = first_prediction(dy, mdl.C, mdl.n_xi, self.observer_init)
            self._started = True
        xi_pred, x_int = self.xi_pred, self.x_int
        innovation, xi_hat = observe(xi_pred, dy, mdl.C, self.current_gain, self.observer_form)
        z_hat = np.concatenate([xi_hat, self.past])
        u = d.u_e - d.K @ np.concatenate([z_hat, x_int])
        u_app, saturated = applied_input(u, d.a1, d.thrust_max)
        du_app = u_app - d.u_e
        self.xi_pred = mdl.Phi @ xi_pred + mdl.G[:, :m] @ du_app + mdl.G[:, m:] @ self.past + d.L @ innovation
        if self.past.size:
            self.past = np.concatenate([du_app, self.past[:-m]])
        self.x_int, integrate = integrator_step(x_int, r, dy, d.x_e, saturated, self.anti_windup)
        x_now = mdl.P_now @ z_hat
        return u, {"x_hat": x_now + d.x_e, "x_int": x_int.copy(), "saturated": saturated,
                   "integrating": integrate}


__all__ = ["LatencyDesign", "LatencyLaw", "LatencySpec"]
