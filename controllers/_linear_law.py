"""The law every linear design runs in the loop: observer, integrator, state feedback (thesis Fig. 17).

:class:`LinearLaw` is built from the arrays of a :class:`LinearDesign` (the gains that the pure
functions of :mod:`uavrig.controllers._linear_design` computed); it needs numpy only. The recursion, the
observer forms, the initialisation and the anti-windup rule are described in
``docs/controllers.md``; :data:`EXPORTED_LAW` writes the same law out for a real-time
implementation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uavrig import coords

N_INT = 2  # integrator states (x and y position errors)
N_AUG = coords.NX + N_INT  # 10

ANTI_WINDUP_MODES: tuple[str, ...] = ("conditional", "none")
OBSERVER_INITS: tuple[str, ...] = ("measurement", "zero")
OBSERVER_FORMS: tuple[str, ...] = ("current", "predictor")


def augment(A_d: np.ndarray, B_d: np.ndarray, C_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Augmented model of thesis eq. 35.

    Args:
        A_d: Discrete state matrix (8, 8).
        B_d: Discrete input matrix (8, 2).
        C_d: Output matrix (4, 8); its first two rows (x and y) are integrated.

    Returns:
        A_aug (10, 10) = [[A_d, 0], [-C_I, I]], B_aug (10, 2) = [B_d; 0], E_r (10, 2) = [0; I]
        (how the reference r enters).

    """
    A_d, B_d, C_d = (np.asarray(a, dtype=float) for a in (A_d, B_d, C_d))
    n, m = B_d.shape
    C_I = C_d[:N_INT]
    A_aug = np.block([[A_d, np.zeros((n, N_INT))], [-C_I, np.eye(N_INT)]])
    B_aug = np.vstack([B_d, np.zeros((N_INT, m))])
    E_r = np.vstack([np.zeros((n, N_INT)), np.eye(N_INT)])
    return A_aug, B_aug, E_r


def applied_input(u: np.ndarray, a1: float, thrust_max: float) -> tuple[np.ndarray, bool]:
    """What the motors give for the command u = [T, M] (2,), and whether a motor saturates.

    The plant's own rule (:func:`uavrig.coords.clip_motors`): mix, clip each motor to 0..thrust_max, mix back.
    """
    _, applied, saturated = coords.clip_motors(u, a1, thrust_max)
    return applied, saturated


def loop_poles(A_aug: np.ndarray, B_aug: np.ndarray, K: np.ndarray, A_obs: np.ndarray, L: np.ndarray,
               C_obs: np.ndarray) -> dict[str, np.ndarray]:
    """Discrete eigenvalues of a design: "closed loop" eig(A_aug - B_aug K), "observer" eig(A_obs - L C_obs)."""
    return {"closed loop": np.linalg.eigvals(A_aug - B_aug @ K), "observer": np.linalg.eigvals(A_obs - L @ C_obs)}


def first_prediction(dy: np.ndarray, C: np.ndarray, n: int, observer_init: str) -> np.ndarray:
    """The prediction (n,) a law starts from: zero, or with ``observer_init`` "measurement" fitted to dy.

    The fit is the least-squares state whose first ``dy.size`` entries the first measurement deviation
    dy shows through the output matrix C.
    """
    x_pred = np.zeros(n)
    if observer_init == "measurement":
        x_pred[: dy.size] = np.linalg.lstsq(C[:, : dy.size], dy, rcond=None)[0]
    return x_pred


def observe(x_pred: np.ndarray, dy: np.ndarray, C: np.ndarray, current_gain: np.ndarray,
            observer_form: str) -> tuple[np.ndarray, np.ndarray]:
    """(innovation dy - C x_pred, estimate): the prediction corrected by ``current_gain`` in the "current" form."""
    innovation = dy - C @ x_pred
    x_hat = x_pred + current_gain @ innovation if observer_form == "current" else x_pred
    return innovation, x_hat


def integrator_step(x_int: np.ndarray, r: np.ndarray, dy: np.ndarray, x_e: np.ndarray, saturated: bool,
                    anti_windup: str) -> tuple[np.ndarray, bool]:
    """(next integrator state, whether it advanced): x_I + (r - x_e[:2]) - dy[:2], held while a "conditional"
    anti-windup sees a motor saturated.
    """
    integrating = not (saturated and anti_windup == "conditional")
    if not integrating:
        return x_int, False
    return x_int + (np.asarray(r, dtype=float) - x_e[:N_INT]) - dy[:N_INT], True


def quasi_steady_feedforward(A_c: np.ndarray, B_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference state and the input feed-forward of a smooth position reference, from the model.

    For a reference with velocity v and acceleration a (each (2,): x and y), the quadrotor and load
    angles theta_r, phi_r and the input du_ff (deviation from hover) that hold the rig in quasi-steady
    motion: the acceleration rows of the continuous model, A_c[4:8] x + B_c[4:8] u = [a, 0, 0] (the
    angles at rest: no angular rate or acceleration), solved for (theta, phi, T, M). About hover this
    is the familiar result: the load hangs along the apparent gravity, phi_r = -a_x / g, the quadrotor
    tilts by -(m1 + m2 + m3 + m4) / ((m1 + m2 + m3) g) a_x to push all four masses, and the thrust is
    (m1 + m2 + m3) a_y plus the guide's damping c_y v_y above hover.

    The angles' rates (the time derivative of theta_r, phi_r, which needs the jerk) are left out of
    the reference state: a minimum-jerk move's jerk jumps at both ends of the move, and a rate
    reference that jumps kicks the quadrotor (pole placement poles1 flipped it on a 2 m/s^2 move).

    Args:
        A_c: Continuous state matrix (8, 8), thesis state order.
        B_c: Continuous input matrix (8, 2).

    Returns:
        F_x (8, 4), F_u (2, 4): the reference state's deviation from the operating point (rows 0-1,
        the positions, are zero: they come from the reference itself) and du_ff, as linear maps of
        D = [v_x, v_y, a_x, a_y].

    """
    A_c, B_c = np.asarray(A_c, dtype=float), np.asarray(B_c, dtype=float)
    M4 = np.hstack([A_c[4:8, 2:4], B_c[4:8, :]])  # the unknowns (theta, phi, dT, M) in the acceleration rows
    E_a = np.vstack([np.eye(2), np.zeros((2, 2))])
    Z = np.hstack([np.linalg.solve(M4, -A_c[4:8, 4:6]), np.linalg.solve(M4, E_a)])  # (4, 4) from D
    F_x = np.zeros((coords.NX, 4))
    F_x[2:4] = Z[:2]
    F_x[4:6, 0:2] = np.eye(2)
    return F_x, Z[2:4].copy()


@dataclass(frozen=True)
class LinearDesign:
    """Gains and model of one linear design (arrays computed by :mod:`uavrig.controllers._linear_design`).

    Attributes:
        A_d, B_d, C_d: Discrete model (8, 8), (8, 2), (4, 8) in deviations from hover.
        K: State-feedback gain (2, 10) on [x_hat; x_I].
        L: Predictor-form observer gain (8, 4).
        u_e: Hover input (2,).
        x_e: Operating state (8,).
        a1: Mixer arm [m]. thrust_max: Motor limit [N].

    """

    A_d: np.ndarray
    B_d: np.ndarray
    C_d: np.ndarray
    K: np.ndarray
    L: np.ndarray
    u_e: np.ndarray
    x_e: np.ndarray
    a1: float
    thrust_max: float

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_aug (10, 10), B_aug (10, 2)) of this design."""
        A_aug, B_aug, _ = augment(self.A_d, self.B_d, self.C_d)
        return A_aug, B_aug

    def poles(self) -> dict[str, np.ndarray]:
        """Discrete eigenvalues: "closed loop" eig(A_aug - B_aug K) (10,), "observer" eig(A_d - L C_d) (8,)."""
        return loop_poles(*self.augmented(), self.K, self.A_d, self.L, self.C_d)


class LinearLaw:
    """Observer + integrator + state feedback of thesis Fig. 17, with hover feed-forward and anti-windup.

    Args:
        design: The gains and model.
        anti_windup: "conditional" (hold the integrator while a motor saturates) or "none".
        observer_init: "measurement" (x_pred[0] positions from y[0]) or "zero".
        observer_form: "current" (feedback on the current estimate, uses y[k]) or "predictor"
            (feedback on the one-step prediction, thesis eq. 34).
        hover_feedforward: Add the hover input u_e to every command (True) or not (False: the
            thesis's loop u = -K [x_hat; x_I], whose integrator has to build up the hover thrust; the
            observer then takes the command itself as its input, as eq. 34 is written).
        motor_limit: Judge the applied input through the motors' clip (True) or take it to be the
            command (False: an unlimited actuator; nothing saturates).

    """

    def __init__(
        self,
        design: LinearDesign,
        *,
        anti_windup: str = "conditional",
        observer_init: str = "measurement",
        observer_form: str = "current",
        hover_feedforward: bool = True,
        motor_limit: bool = True,
    ) -> None:
        self.d = design
        self.anti_windup = anti_windup
        self.observer_init = observer_init
        self.observer_form = observer_form
        self.hover_feedforward = hover_feedforward
        self.motor_limit = motor_limit
        # the input the law adds to its feedback (and takes off the applied input for the observer)
        self._u_e = design.u_e if hover_feedforward else np.zeros_like(design.u_e)
        self._y_e = design.C_d @ design.x_e
        # Current-estimate gain M = A_d^-1 L (A_d = expm(A_c Ts) is always invertible).
        self.current_gain = np.linalg.solve(design.A_d, design.L)
        self.reset()

    def reset(self) -> None:
        """Clear the estimate and the integrator; the next :meth:`step` initialises the estimate."""
        self.x_pred = np.zeros(coords.NX)
        self.x_int = np.zeros(N_INT)
        self._started = False

    def step(self, r: np.ndarray, y: np.ndarray, x_ref: np.ndarray | None = None,
             u_ff: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """One sample.

        Args:
            r: Position reference [x_ref, y_ref] (2,) (absolute).
            y: Measurement [x, y, theta, phi] (4,).
            x_ref: A reference state (8,) as a deviation from the operating point, or None (the
                thesis's law: the reference enters through the integrator alone). Given, the state
                feedback acts on the estimate's deviation from it, u = u_e + u_ff - K [xh - x_ref; x_I].
            u_ff: The input feed-forward (2,) (deviation from hover) that goes with ``x_ref``.

        Returns:
            The command u = u_e + du (2,) (not clipped; the plant clips) and a dict with the estimate
            ``x_hat`` (8,, absolute) and integrator ``x_int`` (2,) used for u, the ``saturated`` flag
            (the command drives a motor outside its range) and the ``integrating`` flag (whether the
            integrator advanced this step).

        """
        d = self.d
        dy = np.asarray(y, dtype=float) - self._y_e
        if not self._started:
            self.x_pred = first_prediction(dy, d.C_d, coords.NX, self.observer_init)
            self._started = True
        x_pred, x_int = self.x_pred, self.x_int
        innovation, x_hat = observe(x_pred, dy, d.C_d, self.current_gain, self.observer_form)
        if x_ref is None:
            du = -d.K @ np.concatenate([x_hat, x_int])
        else:
            du = -d.K @ np.concatenate([x_hat - x_ref, x_int]) + (0.0 if u_ff is None else u_ff)
        u = self._u_e + du
        if self.motor_limit:
            u_app, saturated = applied_input(u, d.a1, d.thrust_max)
        else:
            u_app, saturated = u, False
        # Next prediction and integrator state (eq. 33 and 35).
        self.x_pred = d.A_d @ x_pred + d.B_d @ (u_app - self._u_e) + d.L @ innovation
        self.x_int, integrate = integrator_step(x_int, r, dy, d.x_e, saturated, self.anti_windup)
        log = {
            "x_hat": x_hat + d.x_e,
            "x_int": x_int.copy(),
            "saturated": saturated,
            "integrating": integrate,
        }
        return u, log


#: The loop law of every linear design, per sample k with measurement y (4,) and reference r (2,), as
#: exported for a real-time implementation (:meth:`uavrig.controllers._linear.LinearController.export`).
EXPORTED_LAW: tuple[str, ...] = (
    "start: x_pred = 0, x_I = 0; with observer_init 'measurement' the first x_pred[:4] = y - C_d x_e",
    "e = (y - C_d x_e) - C_d x_pred  (innovation)",
    "xh = x_pred + M_current e if observer_form is 'current', else xh = x_pred",
    "u = u_e - K [xh; x_I]  (command [T, M], sent to the motors through the mixer)",
    "m = clip([(T - M/a1)/2, (T + M/a1)/2], 0, thrust_max); ua = [m_l + m_r, a1 (m_r - m_l)]",
    "x_pred <- A_d x_pred + B_d (ua - u_e) + L e",
    "x_I <- x_I + (r - x_e[:2]) - (y[:2] - x_e[:2]), except when anti_windup is 'conditional' and m was clipped",
)

#: The same loop with a latency model (a ``latency`` design): the estimate xi (n_xi: the state and, with a
#: motor lag, the motors' thrust and moment) and the commands in flight p (n_past: 2 per whole sample of
#: delay, newest first, deviations from hover) enter the feedback and the prediction.
EXPORTED_LATENCY_LAW: tuple[str, ...] = (
    "start: xi_pred = 0, p = 0, x_I = 0; with observer_init 'measurement' the first xi_pred[:4] = y - C_d x_e[:4]",
    "e = (y - C_d[:, :8] x_e) - C_d xi_pred  (innovation; C_d is 4 x n_xi)",
    "xh = xi_pred + M_current e if observer_form is 'current', else xh = xi_pred",
    "u = u_e - K [xh; p; x_I]  (command [T, M])",
    "m = clip([(T - M/a1)/2, (T + M/a1)/2], 0, thrust_max); ua = [m_l + m_r, a1 (m_r - m_l)]",
    "xi_pred <- A_d xi_pred + B_d (ua - u_e) + G_past p + L e;  p <- [ua - u_e; p[:-2]]",
    "x_hat = P_now [xh; p] + x_e  (the present state, for logging)",
    "x_I <- x_I + (r - x_e[:2]) - (y[:2] - x_e[:2]), except when anti_windup is 'conditional' and m was clipped",
)
