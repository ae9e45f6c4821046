"""Shared pieces of the two linear designs (pole placement + Luenberger observer, LQR + Kalman filter).

Written once here, used by :mod:`controllers.pole_placement` and :mod:`controllers.lqr`.

Conventions (thesis eq. 24, 33-37 and Fig. 17)
------------------------------------------------
* Everything runs in deviations from hover: dx = x - x_e (x_e = 0), du = u - u_e with
  u_e = [(m1 + m2 + m3) g, 0]; dy = y - C x_e. The discrete model (A_d, B_d, C_d) is the design
  model's ZOH linearization (``DesignModel.linear``, MuJoCo-derived, Ts = 0.05 s by default).
* Augmented model (thesis eq. 35), 10 states ``xa = [dx; x_I]``::

      dx[k+1]  = A_d dx[k] + B_d du[k]
      x_I[k+1] = x_I[k] - C_I dx[k] + r[k]          C_I = C_d[:2] (rows x and y)

  so ``x_I`` is the forward-Euler *sum* of the position errors r - [x, y] (no Ts factor, as in eq. 35
  and the thesis's "Forward Euler accumulation" integrator block; unit m). Sign: x_I grows while the
  rig is short of the reference.
* Loop law (eq. 36-37 plus the hover feed-forward)::

      u[k] = u_e + du[k],   du[k] = -K [x_hat[k]; x_I[k]]        K = [K_0  K_I]  (2, 10)

  The reference enters ONLY through the integrator (Fig. 17). Feeding it into the state feedback
  (du = -K_0 (x_hat - x_ref) - K_I x_I) asks for hundreds of newtons on a 0.5 m step with these gains.
* Observer (thesis eq. 33/34), on deviations. One recursion, the predictor form::

      x_pred[k+1] = A_d x_pred[k] + B_d du_applied[k] + L (dy[k] - C_d x_pred[k])

  ``x_pred[k]`` is the prediction of dx[k] from y[0..k-1]. Which estimate the feedback uses is the
  setting ``observer_form``:

  - ``current`` (default): the current estimate x_hat[k] = x_pred[k] + M (dy[k] - C_d x_pred[k]) with
    M = A_d^-1 L, so u[k] uses y[k] (the "current estimator" form of the same gain; since
    A_d x_hat[k] = A_d x_pred[k] + L (...), the recursion above is unchanged, and the observer's
    eigenvalues are still eig(A_d - L C_d), the closed loop's still eig(A_aug - B_aug K) and
    eig(A_d - L C_d): the designs and poles are identical).
  - ``predictor``: x_hat[k] = x_pred[k] exactly as thesis eq. 34, so u[k] depends on y only up to
    k-1 (one sample of delay). On the MuJoCo plant (relative pendulum damping) this costs the
    aggressive preset poles3 its stability on scenario 1 (theta swings past 0.8 rad, where the
    linear prediction is poor); the current form settles every thesis preset.

  The observer is fed the input the motors really give (the command mixed to the motors with
  :func:`uavrig.coords.motors_from_input`, clipped to 0..``Params.thrust_max`` and mixed back), so its
  model sees what the plant sees when the motors saturate. The integrator always uses the measured
  positions y[k] (not their estimate): x_I[k+1] = x_I[k] + r[k] - [x, y][k].
* Initialisation (``reset`` then the first ``step``): x_I = 0; x_pred[0] takes its positions from the
  first measurement y[0] (minus the hover output) and zero velocities (``observer_init:
  measurement``, the default), or is all zeros (``observer_init: zero``, the thesis's Simulink start).
* Anti-windup: conditional integration (clamping). When the command u[k] would drive either motor
  outside 0..thrust_max, the integrator holds, x_I[k+1] = x_I[k]. Chosen over back-calculation
  because it needs no extra tuning constant (a back-calculation gain would have to be chosen per
  preset and mapped from the motor excess to the two integrator states through K_I), it is exact
  while nothing saturates (the linear design is untouched), and it is what made every thesis preset
  stable on the real motor limits. ``anti_windup: none`` gives the thesis's plain integrator.

Design functions here are pure (arrays in, gains out), as in python-control; :class:`LinearLaw` is
the small object that runs in the loop, built from those arrays.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from uavrig import coords, validate
from uavrig.controller import Controller, DesignModel, Reference, Status, StepInfo

N_INT = 2  # integrator states (x and y position errors)
N_AUG = coords.NX + N_INT  # 10

ANTI_WINDUP_MODES: tuple[str, ...] = ("conditional", "none")
OBSERVER_INITS: tuple[str, ...] = ("measurement", "zero")
OBSERVER_FORMS: tuple[str, ...] = ("current", "predictor")

# Largest distance between a requested and an achieved pole that a design accepts. Tits-Yang gives a
# pole repeated up to rank(B) times independent eigenvectors (well-conditioned: the thesis presets land
# within ~1e-9); split copies of a pole repeated more often form a near-defective cluster whose
# eigenvalues eig() resolves only to ~1e-6. 1e-5 is above both and far below any dynamic effect.
POLE_TOL = 1e-5
# Relative spacing used to split a pole repeated more often than the input rank allows (see place_poles):
# 0.1 %, e.g. 0.9 -> 0.9009, small for the dynamics yet large enough to keep the cluster well-conditioned.
REPEAT_SPLIT = 1e-3


# --------------------------------------------------------------------------------------------------
# Pure design functions
# --------------------------------------------------------------------------------------------------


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


def match_poles(achieved: np.ndarray, requested: np.ndarray) -> float:
    """Largest distance between requested poles and achieved eigenvalues, matched one to one (greedy).

    Args:
        achieved: Achieved eigenvalues (n,).
        requested: Requested poles (n,).

    """
    left = list(np.asarray(achieved, dtype=complex))
    worst = 0.0
    for p in sorted(np.asarray(requested, dtype=complex), key=lambda z: (z.real, z.imag)):
        i = int(np.argmin([abs(p - z) for z in left]))
        worst = max(worst, abs(p - left.pop(i)))
    return worst


def split_repeated(poles: np.ndarray, max_mult: int, *, spacing: float = REPEAT_SPLIT) -> np.ndarray:
    """Move copies of a pole repeated more than ``max_mult`` times apart by a tiny amount.

    ``control.place`` (Tits-Yang) places a pole at most rank(B) times. Extra copies are moved
    radially by ``spacing * j`` (j = 1, 2, ...) of their modulus (or by ``spacing * j`` at the
    origin), which keeps a conjugate pair a conjugate pair. Poles with an allowed multiplicity are
    returned unchanged.

    Args:
        poles: Requested poles (n,).
        max_mult: Largest multiplicity the placement accepts (rank of B).
        spacing: Relative size of the split.

    Returns:
        Poles (n,) with no value repeated more than ``max_mult`` times.

    """
    out = np.asarray(poles, dtype=complex).copy()
    seen: dict[complex, int] = {}
    for i, p in enumerate(out):
        key = complex(round(p.real, 12), round(p.imag, 12))
        count = seen.get(key, 0)
        seen[key] = count + 1
        extra = count - max_mult + 1
        if extra > 0:
            scale = abs(p) if abs(p) > 0 else 1.0
            out[i] = p * (1 + spacing * extra) if abs(p) > 0 else p + spacing * extra * scale
    return out


def place_poles(A: np.ndarray, B: np.ndarray, poles: Sequence[complex], *, what: str = "poles") -> np.ndarray:
    """State-feedback gain K with eig(A - B K) = poles, by ``control.place`` (Tits-Yang), checked.

    Repeated poles: Tits-Yang accepts a pole up to rank(B) times (the augmented rig model has two
    inputs, so the thesis's double poles 0, 0 and 0.9, 0.9 go through unchanged); copies beyond that
    are split by :func:`split_repeated` (0.1 % per extra copy). Its "convergence was not reached" warning concerns the
    robustness measure it optimizes (eigenvector conditioning), not where the poles land, so it is
    silenced here and the achieved eigenvalues are checked instead.

    Args:
        A: State matrix (n, n).
        B: Input matrix (n, m).
        poles: Requested poles (n,), closed under complex conjugation.
        what: Name used in error messages.

    Returns:
        K (m, n).

    Raises:
        ValueError: when the poles cannot be placed or land farther than :data:`POLE_TOL` away.

    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    p = np.asarray(poles, dtype=complex)
    if p.shape != (A.shape[0],):
        raise ValueError(f"{what}: expected {A.shape[0]} poles, got {p.size}")
    rank = int(np.linalg.matrix_rank(B))
    p_used = split_repeated(p, rank)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Convergence was not reached")
        try:
            import control  # here, not at the top: importing python-control takes seconds

            K = np.asarray(control.place(A, B, p_used), dtype=float)
        except ValueError as exc:
            raise ValueError(f"{what}: pole placement failed ({exc})") from exc
    err = match_poles(np.linalg.eigvals(A - B @ K), p_used)
    if not err <= POLE_TOL:
        raise ValueError(f"{what}: placed eigenvalues are {err:.2e} away from the requested poles")
    return K


def observer_gain_place(A: np.ndarray, C: np.ndarray, poles: Sequence[complex]) -> np.ndarray:
    """Luenberger gain L (n, p) with eig(A - L C) = poles, by duality: L = place(A', C', poles)'."""
    return place_poles(np.asarray(A).T, np.asarray(C).T, poles, what="observer poles").T


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR by ``control.dlqr``: K (m, n) and the Riccati solution P (n, n) (thesis eq. 46-47)."""
    import control

    K, P, _ = control.dlqr(np.asarray(A, float), np.asarray(B, float), np.asarray(Q, float), np.asarray(R, float))
    return np.asarray(K, dtype=float), np.asarray(P, dtype=float)


def kalman_gain(
    A: np.ndarray, C: np.ndarray, Q_e: np.ndarray, R_e: np.ndarray, G: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman gain for x+ = A x + B u + G w, y = C x + v (thesis eq. 48-50), predictor form.

    Uses ``control.dlqe``; its gain is the predictor-form gain L = A P C' (C P C' + R_e)^-1 with P the
    a-priori error covariance solving P = A P A' - A P C' (C P C' + R_e)^-1 C P A' + G Q_e G'.

    Args:
        A: State matrix (n, n).
        C: Output matrix (p, n).
        Q_e: Process-noise covariance (q, q).
        R_e: Measurement-noise covariance (p, p).
        G: Noise input matrix (n, q); identity (process noise on every state) by default.

    Returns:
        L (n, p) and P (n, n).

    """
    A = np.asarray(A, dtype=float)
    G = np.eye(A.shape[0]) if G is None else np.asarray(G, dtype=float)
    import control

    L, P, _ = control.dlqe(A, G, np.asarray(C, float), np.asarray(Q_e, float), np.asarray(R_e, float))
    return np.asarray(L, dtype=float), np.asarray(P, dtype=float)


def applied_input(u: np.ndarray, a1: float, thrust_max: float) -> tuple[np.ndarray, bool]:
    """What the motors give for the command u = [T, M] (2,), and whether a motor saturates.

    The plant's own rule (:func:`uavrig.coords.clip_motors`): mix, clip each motor to 0..thrust_max, mix back.
    """
    _, applied, saturated = coords.clip_motors(u, a1, thrust_max)
    return applied, saturated


# --------------------------------------------------------------------------------------------------
# The law that runs in the loop
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinearDesign:
    """Gains and model of one linear design (all arrays; built by the pure functions above).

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
        A_aug, B_aug = self.augmented()
        return {
            "closed loop": np.linalg.eigvals(A_aug - B_aug @ self.K),
            "observer": np.linalg.eigvals(self.A_d - self.L @ self.C_d),
        }


class LinearLaw:
    """Observer + integrator + state feedback of thesis Fig. 17, with hover feed-forward and anti-windup.

    Args:
        design: The gains and model.
        anti_windup: "conditional" (hold the integrator while a motor saturates) or "none".
        observer_init: "measurement" (x_pred[0] positions from y[0]) or "zero".
        observer_form: "current" (feedback on the current estimate, uses y[k]) or "predictor"
            (feedback on the one-step prediction, thesis eq. 34).

    """

    def __init__(
        self,
        design: LinearDesign,
        *,
        anti_windup: str = "conditional",
        observer_init: str = "measurement",
        observer_form: str = "current",
    ) -> None:
        self.d = design
        self.anti_windup = anti_windup
        self.observer_init = observer_init
        self.observer_form = observer_form
        self._y_e = design.C_d @ design.x_e
        # Current-estimate gain M = A_d^-1 L (A_d = expm(A_c Ts) is always invertible).
        self.current_gain = np.linalg.solve(design.A_d, design.L)
        self.reset()

    def reset(self) -> None:
        """Clear the estimate and the integrator; the next :meth:`step` initialises the estimate."""
        self.x_pred = np.zeros(coords.NX)
        self.x_int = np.zeros(N_INT)
        self._started = False

    def step(self, r: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """One sample.

        Args:
            r: Position reference [x_ref, y_ref] (2,) (absolute).
            y: Measurement [x, y, theta, phi] (4,).

        Returns:
            The command u = u_e + du (2,) (not clipped; the plant clips) and a dict with the estimate
            ``x_hat`` (8,, absolute) and integrator ``x_int`` (2,) used for u, the ``saturated`` flag
            (the command drives a motor outside its range) and the ``integrating`` flag (whether the
            integrator advanced this step).

        """
        d = self.d
        dy = np.asarray(y, dtype=float) - self._y_e
        if not self._started:
            self.x_pred = np.zeros(coords.NX)
            if self.observer_init == "measurement":
                self.x_pred[: dy.size] = np.linalg.lstsq(d.C_d[:, : dy.size], dy, rcond=None)[0]
            self._started = True
        x_pred, x_int = self.x_pred, self.x_int
        innovation = dy - d.C_d @ x_pred
        x_hat = x_pred + self.current_gain @ innovation if self.observer_form == "current" else x_pred
        du = -d.K @ np.concatenate([x_hat, x_int])
        u = d.u_e + du
        u_app, saturated = applied_input(u, d.a1, d.thrust_max)
        dr = np.asarray(r, dtype=float) - d.x_e[:N_INT]
        integrate = not (saturated and self.anti_windup == "conditional")
        # Next prediction and integrator state (eq. 33 and 35).
        self.x_pred = d.A_d @ x_pred + d.B_d @ (u_app - d.u_e) + d.L @ innovation
        if integrate:
            self.x_int = x_int + dr - dy[:N_INT]
        log = {
            "x_hat": x_hat + d.x_e,
            "x_int": x_int.copy(),
            "saturated": saturated,
            "integrating": integrate,
        }
        return u, log


# --------------------------------------------------------------------------------------------------
# Settings helpers and the common controller class
# --------------------------------------------------------------------------------------------------


class Poles(validate.Spec):
    """Discrete poles: a list of numbers, complex numbers, strings such as "0.9+0.15j", or [re, im] pairs.

    Checked: the length (``n``), each entry finite, all inside the unit circle, conjugate pairs
    complete. Returns a complex array (n,).
    """

    expect = "a list of poles (numbers, 'a+bj' strings or [re, im] pairs)"

    def __init__(self, n: int | None = None) -> None:
        self.n = n

    def check(self, value: Any, path: str = "") -> np.ndarray:
        """The poles as a complex array, or :class:`~uavrig.validate.BadValueError` naming ``path``."""
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
            raise validate.BadValueError(path, f"expected {self.expect}, got {type(value).__name__} {value!r}")
        out = []
        for i, v in enumerate(value):
            try:
                if isinstance(v, bool):
                    raise TypeError
                if isinstance(v, str):
                    z = complex(v.replace(" ", "").replace("i", "j"))
                elif isinstance(v, Sequence) and len(v) == 2:
                    z = complex(float(v[0]), float(v[1]))
                else:
                    z = complex(v)
            except (TypeError, ValueError):
                raise validate.BadValueError(
                    f"{path}[{i}]", f"expected a pole (number, 'a+bj' or [re, im]), got {v!r}") from None
            if not np.isfinite(z):
                raise validate.BadValueError(f"{path}[{i}]", f"pole must be finite, got {v!r}")
            out.append(z)
        arr = np.array(out, dtype=complex)
        if self.n is not None and arr.size != self.n:
            raise validate.BadValueError(path, f"expected {self.n} poles, got {arr.size}")
        if np.any(np.abs(arr) >= 1.0):
            bad = [str(z) for z in arr if abs(z) >= 1.0]
            raise validate.BadValueError(
                path, f"discrete poles must lie inside the unit circle (|p| < 1), got {bad}")
        if match_poles(np.conj(arr), arr) > 1e-12:
            raise validate.BadValueError(path, "complex poles must come in conjugate pairs")
        return arr


class Weight(validate.Spec):
    """A weight or covariance matrix (n, n): a scalar (times I), n diagonal entries, or an n x n matrix.

    Checked: finite, symmetric, positive definite (``definite=True``) or semidefinite. Returns (n, n).
    """

    def __init__(self, n: int, *, definite: bool) -> None:
        self.n, self.definite = n, definite
        self.expect = f"a number, a list of {n} diagonal entries or a {n}x{n} matrix"

    def check(self, value: Any, path: str = "") -> np.ndarray:
        """The matrix (n, n), or :class:`~uavrig.validate.BadValueError` naming ``path``."""
        n = self.n
        bad = validate.BadValueError
        if isinstance(value, bool):
            raise bad(path, f"expected {self.expect}, got {value!r}")
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise bad(path, f"expected {self.expect}, got {value!r}") from None
        if a.ndim == 0:
            M = float(a) * np.eye(n)
        elif a.shape == (n,):
            M = np.diag(a)
        elif a.shape == (n, n):
            M = a
        else:
            raise bad(path, f"expected {self.expect}, got shape {a.shape}")
        if not np.all(np.isfinite(M)):
            raise bad(path, "entries must be finite")
        scale = max(1.0, np.abs(M).max())
        if not np.allclose(M, M.T, rtol=0, atol=1e-12 * scale):
            raise bad(path, "matrix must be symmetric")
        lo = float(np.linalg.eigvalsh(M).min())
        if self.definite and not lo > 0:
            raise bad(path, f"must be positive definite (smallest eigenvalue {lo:g})")
        if not self.definite and lo < -1e-12 * scale:
            raise bad(path, f"must be positive semidefinite (smallest eigenvalue {lo:g})")
        return M


def _as_setting_error(exc: validate.BadValueError) -> ValueError:
    return ValueError(f"setting '{exc.path}': {exc.message}")


def parse_complex_list(value: Any, key: str, n: int | None = None) -> np.ndarray:
    """Poles from settings (see :class:`Poles`) as a complex array (n,); ValueError naming ``key``."""
    try:
        return Poles(n).check(value, key)
    except validate.BadValueError as exc:
        raise _as_setting_error(exc) from None


def parse_weight(value: Any, key: str, n: int, *, definite: bool) -> np.ndarray:
    """A weight or covariance matrix (n, n) from settings (see :class:`Weight`); ValueError naming ``key``."""
    try:
        return Weight(n, definite=definite).check(value, key)
    except validate.BadValueError as exc:
        raise _as_setting_error(exc) from None


def check_choice(settings: Mapping[str, Any], key: str, choices: Sequence[str], default: str) -> str:
    """A string setting that must be one of ``choices``; ValueError naming the key otherwise."""
    try:
        return str(validate.Choice(choices).check(settings.get(key, default), key))
    except validate.BadValueError as exc:
        raise _as_setting_error(exc) from None


def check_keys(settings: Mapping[str, Any], known: Sequence[str], controller: str) -> None:
    """Refuse unknown setting keys, naming them and the known ones."""
    unknown = sorted(set(settings) - set(known))
    if unknown:
        raise validate.SettingsError([f"{controller}: unknown setting(s) {unknown}; known: {sorted(known)}"])


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearSettings:
    """The settings every linear design shares (its subclasses add their design's own)."""

    anti_windup: str = validate.setting("conditional", validate.Choice(ANTI_WINDUP_MODES))
    observer_init: str = validate.setting("measurement", validate.Choice(OBSERVER_INITS))
    observer_form: str = validate.setting("current", validate.Choice(OBSERVER_FORMS))

    def __post_init__(self) -> None:
        validate.check_fields(self)


#: The loop law of every linear design, per sample k with measurement y (4,) and reference r (2,), as
#: exported for a real-time implementation (:meth:`LinearController.export`).
EXPORTED_LAW: tuple[str, ...] = (
    "start: x_pred = 0, x_I = 0; with observer_init 'measurement' the first x_pred[:4] = y - C_d x_e",
    "e = (y - C_d x_e) - C_d x_pred  (innovation)",
    "xh = x_pred + M_current e if observer_form is 'current', else xh = x_pred",
    "u = u_e - K [xh; x_I]  (command [T, M], sent to the motors through the mixer)",
    "m = clip([(T - M/a1)/2, (T + M/a1)/2], 0, thrust_max); ua = [m_l + m_r, a1 (m_r - m_l)]",
    "x_pred <- A_d x_pred + B_d (ua - u_e) + L e",
    "x_I <- x_I + (r - x_e[:2]) - (y[:2] - x_e[:2]), except when anti_windup is 'conditional' and m was clipped",
)


class LinearController(Controller):
    """Common part of the linear controllers: the loop law, logging, poles. Subclasses design the gains.

    Subclasses declare their settings as a :class:`LinearSettings` subclass in ``settings_class``
    (the accepted keys are its fields) and implement :meth:`_design` (checked settings ->
    :class:`LinearDesign`).
    """

    settings_class: ClassVar[type[LinearSettings]] = LinearSettings
    _estimator: str = "observer"

    def __init__(self, design: DesignModel, settings: Mapping[str, Any]) -> None:
        super().__init__(design, settings)  # checks the settings into self.config (a settings_class)
        observer_form = self.config.observer_form
        self.linear_design = self._design(design, self.config)
        self.law = LinearLaw(self.linear_design, anti_windup=self.config.anti_windup,
                             observer_init=self.config.observer_init, observer_form=observer_form)
        self._reference: Reference | None = None
        self.estimator_label = f"{self._estimator}, {observer_form} form, from the measured outputs"

    def _design(self, design: DesignModel, config: Any) -> LinearDesign:
        raise NotImplementedError

    @property
    def K(self) -> np.ndarray:
        """State-feedback gain (2, 10) on [x_hat; x_I]."""
        return self.linear_design.K

    @property
    def L(self) -> np.ndarray:
        """Predictor-form observer gain (8, 4)."""
        return self.linear_design.L

    def poles(self) -> dict[str, np.ndarray]:
        """Discrete eigenvalues: "closed loop" eig(A_aug - B_aug K) (10,), "observer" eig(A_d - L C_d) (8,)."""
        return self.linear_design.poles()

    def export(self) -> dict[str, Any]:
        """Everything a real-time loop needs to run this design without uavrig, as JSON-friendly data.

        The law is :data:`EXPORTED_LAW` (the same as :class:`LinearLaw`), listed in the export's
        ``law`` entry with the matrices, operating point, motor data and options it uses.
        """
        d = self.linear_design
        law = self.law
        return {
            "controller": self.name,
            "preset": self.preset,
            "Ts": float(self.design.Ts),
            "state_order": list(coords.STATE_NAMES),
            "input_order": list(coords.INPUT_NAMES),
            "output_order": list(coords.OUTPUT_NAMES),
            "x_e": d.x_e.tolist(),
            "u_e": d.u_e.tolist(),
            "A_d": d.A_d.tolist(),
            "B_d": d.B_d.tolist(),
            "C_d": d.C_d.tolist(),
            "K": d.K.tolist(),
            "L": d.L.tolist(),
            "M_current": law.current_gain.tolist(),
            "a1": d.a1,
            "thrust_max": d.thrust_max,
            "anti_windup": law.anti_windup,
            "observer_init": law.observer_init,
            "observer_form": law.observer_form,
            "law": list(EXPORTED_LAW),
        }

    def reset(self, reference: Reference) -> None:
        """Store the reference; zero the integrator; the estimate is initialised at the first step."""
        self._reference = reference
        self.law.reset()
        self._info = StepInfo()

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """Measured y (4,) at time t -> command u = [T, M] (2,) (unclipped; the plant clips)."""
        if self._reference is None:
            raise RuntimeError(f"{self.name}: step() called before reset(reference)")
        y = np.asarray(y, dtype=float)
        if y.shape != (coords.NY,):
            raise ValueError(f"{self.name}: measurement must have shape (4,), got {y.shape}")
        r = np.asarray(self._reference(t), dtype=float).reshape(N_INT)
        u, log = self.law.step(r, y)
        self._info = StepInfo(
            status=Status.OK,
            x_hat=log["x_hat"],
            x_int=log["x_int"],
            values={"saturated": float(log["saturated"]), "integrator_held": float(not log["integrating"])},
        )
        return u


def linear_design(design: DesignModel, K: np.ndarray, L: np.ndarray) -> LinearDesign:
    """Bundle gains with the design model's discrete linearization, operating point and motor data."""
    lin = design.linear
    return LinearDesign(
        A_d=np.asarray(lin.A_d, float), B_d=np.asarray(lin.B_d, float), C_d=np.asarray(lin.C_d, float),
        K=np.asarray(K, float), L=np.asarray(L, float), u_e=np.asarray(lin.u_e, float),
        x_e=np.asarray(lin.x_e, float), a1=float(design.params.a1), thrust_max=float(design.params.thrust_max),
    )
