"""The thesis's identification methods done right, as quick checks beside the full fit.

- :func:`decay_fit`: a damped cosine fitted to a free decay (thesis eq. 15/17), read as a compound
  pendulum: J phidd + c phid + m g l phi = 0 with J the inertia about the hinge, so the envelope
  e^(-sigma t) gives c = 2 J sigma and the frequency gives J = m g l / (omega_d^2 + sigma^2).
- :func:`pendulum_from_decay`: those two readings for the rig's pendulum (J = I_S1 + m1 l^2).
- :func:`force_balance`: a viscous damping from a force that keeps a joint at constant velocity.
- :func:`constant_velocity`: the steady velocity of a record (a line through its last part).
- :func:`quadratic_fit`: a second-order polynomial through (command, thrust) points with its covariance.

Each returns values with their standard errors, propagated to first order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from uavrig.params import Params


@dataclass(frozen=True)
class Estimate:
    """A value and its standard error (None when the inputs carried none)."""

    value: float
    std: float | None = None

    def interval(self, k: float = 1.96) -> tuple[float, float] | None:
        """The interval value +- k std (95 % for a normal estimate)."""
        return None if self.std is None else (self.value - k * self.std, self.value + k * self.std)


@dataclass(frozen=True)
class DecayFit:
    """phi(t) = A e^(-sigma t) cos(omega t + phase) + offset, with standard errors.

    Attributes:
        amplitude, sigma, omega, phase, offset: The fitted values [rad, 1/s, rad/s, rad, rad].
        fit_percent: NRMSE fit [%] of the damped cosine to the data.

    """

    amplitude: Estimate
    sigma: Estimate
    omega: Estimate
    phase: Estimate
    offset: Estimate
    fit_percent: float
    cov: np.ndarray  # covariance of (A, sigma, omega, phase, offset)


def _model(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    A, s, w, ph, off = c
    return A * np.exp(-s * t) * np.cos(w * t + ph) + off


def decay_fit(t: np.ndarray, y: np.ndarray) -> DecayFit:
    """Fit a damped cosine to a free decay (least squares from a zero-crossing start).

    Raises:
        ValueError: the record has fewer than two full swings.

    """
    t = np.asarray(t, float) - float(t[0])
    y = np.asarray(y, float)
    off0 = float(np.mean(y))
    s = np.sign(y - off0)
    crossings = t[1:][np.diff(s) != 0]
    if len(crossings) < 4:
        raise ValueError("the record has fewer than two full swings: cannot fit a decay")
    w0 = math.pi / float(np.mean(np.diff(crossings)))
    A0 = float(np.max(np.abs(y - off0)))
    # envelope start: log of the peak amplitudes per half period
    ph0 = math.atan2(-(y[1] - y[0]) / (t[1] - t[0]) / w0, y[0] - off0)
    c0 = np.array([A0, 0.0, w0, ph0, off0])
    res = optimize.least_squares(lambda c: _model(c, t) - y, c0, method="lm", xtol=1e-12, ftol=1e-12)
    c = res.x
    if c[0] < 0:  # the same curve with a positive amplitude
        c[0], c[3] = -c[0], c[3] + math.pi
    c[3] = (c[3] + math.pi) % (2 * math.pi) - math.pi
    J = res.jac
    dof = max(len(y) - len(c), 1)
    s2 = float(res.fun @ res.fun) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    den = float(np.linalg.norm(y - y.mean()))
    fit = 100.0 * (1.0 - float(np.linalg.norm(res.fun)) / den) if den > 0 else float("nan")
    e = [Estimate(float(v), float(d)) for v, d in zip(c, sd, strict=True)]
    return DecayFit(*e, fit_percent=fit, cov=cov)


@dataclass(frozen=True)
class PendulumReading:
    """What a decay says about the pendulum.

    Attributes:
        c_phi: 2 J sigma with J = I_S1 + m1 l^2 from the given parameters [N m s].
        J_from_omega: The inertia about the hinge that the frequency implies, m1 g l / (omega^2 + sigma^2).
        I_S1_from_omega: J_from_omega - m1 l^2 [kg m^2].
        c_phi_from_omega: 2 J_from_omega sigma: the damping if the inertia is the one the frequency implies.
        omega_model: The small-swing frequency of the given parameters, sqrt(m1 g l / J - sigma^2) [rad/s].
        omega_point_mass: sqrt(g / l), the mathematical pendulum (thesis eq. 16) [rad/s].

    """

    c_phi: Estimate
    J_from_omega: Estimate
    I_S1_from_omega: Estimate
    c_phi_from_omega: Estimate
    omega_model: float
    omega_point_mass: float


def pendulum_from_decay(sigma: Estimate | float, omega: Estimate | float, p: Params | None = None) -> PendulumReading:
    """Read a fitted envelope rate sigma [1/s] and frequency omega [rad/s] as the rig's compound pendulum
    (x, y, theta locked). Standard errors propagate (sigma and omega taken as uncorrelated).
    """
    p = p or Params()
    s = sigma if isinstance(sigma, Estimate) else Estimate(float(sigma))
    w = omega if isinstance(omega, Estimate) else Estimate(float(omega))
    J = p.I_S1 + p.m1 * p.l**2
    mgl = p.m1 * p.g * p.l
    c = Estimate(2 * J * s.value, None if s.std is None else 2 * J * s.std)
    w2 = w.value**2 + s.value**2
    Jw = mgl / w2
    dJ = None
    if w.std is not None or s.std is not None:
        dJ = math.hypot(2 * w.value * (w.std or 0.0), 2 * s.value * (s.std or 0.0)) * mgl / w2**2
    cw_std = None
    if dJ is not None or s.std is not None:
        cw_std = 2 * math.hypot(Jw * (s.std or 0.0), s.value * (dJ or 0.0))
    return PendulumReading(
        c_phi=c,
        J_from_omega=Estimate(Jw, dJ),
        I_S1_from_omega=Estimate(Jw - p.m1 * p.l**2, dJ),
        c_phi_from_omega=Estimate(2 * Jw * s.value, cw_std),
        omega_model=math.sqrt(max(mgl / J - (c.value / (2 * J)) ** 2, 0.0)),
        omega_point_mass=math.sqrt(p.g / p.l),
    )


def force_balance(force: Estimate | float, velocity: Estimate | float) -> Estimate:
    """Viscous damping c = F / v from a constant force F [N] holding a constant velocity v [m/s]."""
    F = force if isinstance(force, Estimate) else Estimate(float(force))
    v = velocity if isinstance(velocity, Estimate) else Estimate(float(velocity))
    if v.value == 0:
        raise ValueError("the velocity is zero: no damping can be read from it")
    c = F.value / v.value
    if F.std is None and v.std is None:
        return Estimate(c)
    rel = math.hypot((F.std or 0.0) / F.value if F.value else 0.0, (v.std or 0.0) / v.value)
    return Estimate(c, abs(c) * rel)


def constant_velocity(t: np.ndarray, pos: np.ndarray, last: float = 0.5) -> Estimate:
    """The slope of a line through the last fraction ``last`` of a position record [unit/s]."""
    t, pos = np.asarray(t, float), np.asarray(pos, float)
    k = max(3, int(len(t) * (1 - last)))
    k = min(k, len(t) - 3)
    c, cov = np.polyfit(t[k:], pos[k:], 1, cov=True)
    return Estimate(float(c[0]), float(math.sqrt(cov[0, 0])))


def quadratic_fit(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (a2, a1, a0) of y = a2 x^2 + a1 x + a0 by least squares, and their covariance (3, 3)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 4:
        raise ValueError("a quadratic fit with an error estimate needs at least 4 points")
    c, cov = np.polyfit(x, y, 2, cov="unscaled")
    r = y - np.polyval(c, x)
    s2 = float(r @ r) / (len(x) - 3)
    return c, cov * s2
