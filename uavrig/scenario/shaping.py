"""Anti-swing references: input shapers (ZV, ZVD, EI) and smooth point-to-point moves (minimum jerk).

A shaper is a sequence of impulses (amplitudes A_i summing to 1 at times t_i); a step reference
convolved with it reaches the same target in a few smaller steps timed so that the load's swing
excited by one is cancelled by the next. For a mode of natural frequency omega [rad/s] and damping
ratio zeta, with omega_d = omega sqrt(1 - zeta^2), T_d = 2 pi / omega_d and
K = exp(-zeta pi / sqrt(1 - zeta^2)) (Singer and Seering 1990; Singhose et al. 1994):

* ZV:  A = [1, K] / (1 + K),                t = [0, T_d / 2]
* ZVD: A = [1, 2K, K^2] / (1 + K)^2,        t = [0, T_d / 2, T_d]
* EI:  A = [(1 + V)/4, (1 - V)/2 K, (1 + V)/4 K^2] / sum, t = [0, T_d / 2, T_d]: the residual
  vibration is about the tolerance V (5 % by default) at omega and stays below it over a wider band
  of frequencies than ZVD's (exactly V at omega when undamped).

The residual vibration of a shaper designed for (omega, zeta) on a mode of frequency w (the
sensitivity curve) is, as a fraction of an unshaped step's,
V(w) = exp(-zeta w t_n) sqrt(C^2 + S^2), C = sum A_i exp(zeta w t_i) cos(w_d t_i), S = the same with sin.

A minimum-jerk move from a to b over T seconds is a + (b - a) s(tau), s = 10 tau^3 - 15 tau^4 + 6 tau^5,
tau = t / T; its peak velocity is 1.875 |b - a| / T and its peak acceleration 5.7735 |b - a| / T^2, so the
shortest T within a velocity limit v and an acceleration limit a is max(1.875 D / v, sqrt(5.7735 D / a)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavrig.controller import reference_derivatives
from uavrig.timegrid import TS_DEFAULT

SHAPERS: tuple[str, ...] = ("zv", "zvd", "ei")
SHAPINGS: tuple[str, ...] = ("none", *SHAPERS, "min-jerk", "swing-free")
AXES: tuple[str, ...] = ("x", "y")  # the reference's axes, in its column order
MIN_JERK_V_MAX = 0.5  # [m/s] default velocity limit of a minimum-jerk move
MIN_JERK_A_MAX = 1.0  # [m/s^2] default acceleration limit (a 0.5 m move then takes 2.65 s)
EI_TOLERANCE = 0.05  # the EI shaper's residual vibration at its design frequency (Singhose's usual 5 %)
MIN_JERK_PEAK_VELOCITY = 1.875  # max ds/dtau of 10 tau^3 - 15 tau^4 + 6 tau^5 (at tau = 1/2)
MIN_JERK_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)  # max |d2s/dtau2| = 5.7735 (at tau = 1/2 -+ sqrt(3)/6)


@dataclass(frozen=True)
class Shaper:
    """An impulse sequence: amplitudes (n,) summing to 1 at increasing times (n,) [s], the first at 0.

    Attributes:
        name: ``zv``, ``zvd`` or ``ei``.
        amplitudes: A_i.
        times: t_i [s].
        omega: Natural frequency it was designed for [rad/s].
        zeta: Damping ratio it was designed for.

    """

    name: str
    amplitudes: tuple[float, ...]
    times: tuple[float, ...]
    omega: float
    zeta: float

    @property
    def duration(self) -> float:
        """The time from the first impulse to the last [s] (the delay the shaper adds)."""
        return self.times[-1]

    def residual(self, omega: float | np.ndarray, zeta: float | None = None) -> np.ndarray:
        """Residual vibration on a mode of natural frequency ``omega`` (and damping ``zeta``, default the
        design's), as a fraction of an unshaped step's (the sensitivity curve).
        """
        return residual_vibration(self.amplitudes, self.times, omega, self.zeta if zeta is None else zeta)


def _check_mode(omega: float, zeta: float) -> None:
    if not (isinstance(omega, (int, float)) and math.isfinite(omega) and omega > 0):
        raise ValueError(f"omega: expected a positive frequency in rad/s, got {omega!r}")
    if not (isinstance(zeta, (int, float)) and 0 <= zeta < 1):
        raise ValueError(f"zeta: expected a damping ratio in [0, 1), got {zeta!r}")


def _period(omega: float, zeta: float) -> tuple[float, float]:
    """(T_d [s], K) of the mode."""
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    return 2.0 * math.pi / wd, math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))


def residual_vibration(amplitudes, times, omega, zeta: float) -> np.ndarray:
    """V(omega) of the impulse sequence (see the module docstring); array-valued in omega."""
    A = np.asarray(amplitudes, dtype=float)[:, None]
    t = np.asarray(times, dtype=float)[:, None]
    w = np.atleast_1d(np.asarray(omega, dtype=float))[None, :]
    wd = w * math.sqrt(1.0 - zeta * zeta)
    grow = np.exp(zeta * w * t)
    C = np.sum(A * grow * np.cos(wd * t), axis=0)
    S = np.sum(A * grow * np.sin(wd * t), axis=0)
    out = np.exp(-zeta * w[0] * t[-1, 0]) * np.hypot(C, S)
    return out if np.ndim(omega) else out[0]


def zv(omega: float, zeta: float = 0.0) -> Shaper:
    """The zero-vibration shaper for the mode (omega [rad/s], zeta)."""
    _check_mode(omega, zeta)
    Td, K = _period(omega, zeta)
    return Shaper("zv", (1.0 / (1.0 + K), K / (1.0 + K)), (0.0, Td / 2.0), float(omega), float(zeta))


def zvd(omega: float, zeta: float = 0.0) -> Shaper:
    """The zero-vibration-and-derivative shaper for the mode (omega [rad/s], zeta)."""
    _check_mode(omega, zeta)
    Td, K = _period(omega, zeta)
    d = (1.0 + K) ** 2
    return Shaper("zvd", (1.0 / d, 2.0 * K / d, K * K / d), (0.0, Td / 2.0, Td), float(omega), float(zeta))


def ei(omega: float, zeta: float = 0.0, tolerance: float = EI_TOLERANCE) -> Shaper:
    """The extra-insensitive shaper for the mode (omega [rad/s], zeta) with vibration tolerance V.

    Undamped (Singhose et al. 1994): A = [(1 + V)/4, (1 - V)/2, (1 + V)/4] at [0, T/2, T]: the
    residual vibration is V at omega, zero at two frequencies either side, and below V over a wider
    band than ZVD's. Damped, the impulses are weighted by K^i as ZV's and ZVD's are,
    A ~ [(1 + V)/4, (1 - V)/2 K, (1 + V)/4 K^2], normalized to sum 1, at [0, T_d/2, T_d] (a common
    approximation); its residual at omega is then K^2 V / sum, slightly below V.
    """
    _check_mode(omega, zeta)
    if not 0 < tolerance < 1:
        raise ValueError(f"tolerance: expected a fraction in (0, 1), got {tolerance!r}")
    Td, K = _period(omega, zeta)
    V = tolerance
    raw = ((1 + V) / 4, (1 - V) / 2 * K, (1 + V) / 4 * K * K)
    total = sum(raw)
    return Shaper("ei", tuple(a / total for a in raw), (0.0, Td / 2.0, Td), float(omega), float(zeta))


def make_shaper(name: str, omega: float, zeta: float = 0.0, *, tolerance: float = EI_TOLERANCE) -> Shaper:
    """The shaper called ``name`` (``zv``, ``zvd``, ``ei``) for the mode (omega, zeta)."""
    if name == "zv":
        return zv(omega, zeta)
    if name == "zvd":
        return zvd(omega, zeta)
    if name == "ei":
        return ei(omega, zeta, tolerance)
    raise ValueError(f"shaper: expected one of {list(SHAPERS)}, got {name!r}")


def min_jerk_duration(distance: float, v_max: float, a_max: float) -> float:
    """The shortest minimum-jerk move over ``distance`` [m] within v_max [m/s] and a_max [m/s^2]."""
    d = abs(float(distance))
    if d == 0.0:
        return 0.0
    return max(MIN_JERK_PEAK_VELOCITY * d / v_max, math.sqrt(MIN_JERK_PEAK_ACCELERATION * d / a_max))


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau clipped to [0, 1]."""
    s = np.clip(tau, 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def min_jerk_derivatives(tau: np.ndarray) -> np.ndarray:
    """(ds/dtau, d2s/dtau2, d3s/dtau3) of :func:`min_jerk`, stacked on a last axis (..., 3); zero outside [0, 1].

    ds = 30 tau^2 (1 - tau)^2, d2s = 60 tau (1 - tau) (1 - 2 tau), d3s = 60 (1 - 6 tau + 6 tau^2): the
    jerk jumps from 0 to 60 at the start and from 60 to 0 at the end (a minimum-jerk move's only corners).
    """
    tt = np.asarray(tau, dtype=float)
    inside = (tt >= 0.0) & (tt <= 1.0)
    s = np.clip(tt, 0.0, 1.0)
    d1 = 30.0 * s * s * (1.0 - s) ** 2
    d2 = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    d3 = 60.0 * (1.0 - 6.0 * s + 6.0 * s * s)
    return np.where(inside[..., None], np.stack([d1, d2, d3], axis=-1), 0.0)


def climb_acceleration(params) -> float:
    """The largest upward acceleration the motors give the vertical slide from hover [m/s^2]:
    (2 thrust_max - (m1 + m2 + m3) g) / (m1 + m2 + m3), both motors at their limit (7.66 m/s^2 with
    Table 1). A minimum-jerk move's ``thrust_margin`` f sets its a_max to f times this, leaving the
    rest of the thrust for the torque that levels the quadrotor.
    """
    return (2.0 * params.thrust_max - params.hover_thrust) / params.m123


MODES: tuple[str, ...] = ("pendulum", "open-rig")


def pendulum_mode(params) -> tuple[float, float]:
    """(omega [rad/s], zeta) of the load's swing with the quadrotor held level (the default mode).

    The load is a compound pendulum about its hinge: omega = sqrt(m1 g l / J), J = I_S1 + m1 l^2, and
    zeta = c_phi / (2 J omega). A controller that holds the quadrotor level leaves this mode nearly as it is
    (LQR design2's closed loop has its lightly damped pair at 3.12 rad/s, Table 1's pendulum 3.15 rad/s).
    """
    J = params.I_S1 + params.m1 * params.l ** 2
    omega = math.sqrt(params.m1 * params.g * params.l / J)
    return omega, params.c_phi / (2.0 * J * omega)


def open_rig_mode(params, *, Ts: float = TS_DEFAULT) -> tuple[float, float]:
    """(omega [rad/s], zeta) of the open rig's swing mode, from the linearization about hover.

    The lightly damped complex pair of A_c whose eigenvector moves phi the most relative to theta (with
    the quadrotor free on its hinge, the load and the quadrotor swing as a double pendulum).
    """
    from uavrig.model.linearize import linearize

    lm = linearize(params, Ts=Ts)
    vals, vecs = np.linalg.eig(np.asarray(lm.A_c, dtype=float))
    best, score = None, -1.0
    for lam, v in zip(vals, vecs.T, strict=True):
        if lam.imag <= 1e-9:
            continue
        s = abs(v[3]) / (abs(v[2]) + abs(v[3]) + 1e-300)
        if s > score:
            best, score = lam, s
    if best is None:
        raise ValueError("the linearization has no oscillatory mode")
    omega = float(abs(best))
    return omega, float(-best.real / omega)


# --- references ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ShapedReference:
    """A reference convolved with a shaper: r(t) = sum_i A_i target(t - t_i), target(t < 0) = its start.

    The controllers see this; ``target`` is the unshaped reference (what the user asked for), against
    which the metrics also report (``metrics["target"]``). Vectorized like the scenario references.
    """

    target: object  # the unshaped reference (StepReference or WaypointReference)
    shaper: Shaper
    axes: tuple[str, ...] = ("x", "y")  # the axes shaped; the others follow the target
    mode: str = "pendulum"  # where omega and zeta came from: "pendulum", "open-rig" or "given"

    kind = "shaped"

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Shaped reference [x_ref, y_ref] at time(s) t: (2,) for a scalar, (K, 2) for t of shape (K,)."""
        tt = np.asarray(t, dtype=float)
        out = np.zeros((*tt.shape, 2))
        for a, ti in zip(self.shaper.amplitudes, self.shaper.times, strict=True):
            out = out + a * self.target(np.maximum(tt - ti, -1.0))
        if len(self.axes) < 2:
            keep = 1 if self.axes == ("x",) else 0
            out[..., keep] = self.target(tt)[..., keep]
        return out

    def derivatives(self, t: float | np.ndarray) -> np.ndarray | None:
        """The shaped reference's velocity, acceleration and jerk ((3, 2) or (K, 3, 2), see
        :func:`reference_derivatives`) when the target has them (waypoint ramps); None for shaped steps.
        """
        if reference_derivatives(self.target, 0.0) is None:
            return None
        tt = np.asarray(t, dtype=float)
        out = np.zeros((*tt.shape, 3, 2))
        for a, ti in zip(self.shaper.amplitudes, self.shaper.times, strict=True):
            out = out + a * reference_derivatives(self.target, tt - ti)
        if len(self.axes) < 2:
            keep = 1 if self.axes == ("x",) else 0
            out[..., keep] = reference_derivatives(self.target, tt)[..., keep]
        return out


@dataclass(frozen=True)
class MinJerkReference:
    """Each change of the target's steps made as a minimum-jerk move within a velocity and an
    acceleration limit (a straight line in the x-y plane, both axes in step), starting at the step's time.

    A step that comes before the previous move has ended starts from wherever that move was. Timed
    waypoints are joined by minimum-jerk moves from one waypoint to the next (arriving on time, at
    rest). ``target`` is the unshaped reference.
    """

    target: object
    v_max: float
    a_max: float

    kind = "min-jerk"

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive number, got {v!r}")
        starts, froms, tos, durations = [], [], [], []
        tgt = self.target
        start = np.asarray(tgt.start, dtype=float)
        if getattr(tgt, "kind", "") == "waypoints":
            pts = [(p.t, np.array([p.x, p.y])) for p in tgt.points]
            if pts[0][0] > 0.0:
                pts.insert(0, (0.0, start))
            for (t0, p0), (t1, p1) in zip(pts[:-1], pts[1:], strict=True):
                starts.append(t0)
                froms.append(p0)
                tos.append(p1)
                durations.append(t1 - t0)
        else:
            prev = start
            steps = [(s.t, np.array([s.x, s.y])) for s in tgt.steps]
            for i, (t0, p1) in enumerate(steps):
                # where the previous move is when this step comes
                if starts:
                    prev = self._at(t0, starts, froms, tos, durations)
                D = float(np.linalg.norm(p1 - prev))
                T = self._duration(D)
                starts.append(t0)
                froms.append(prev)
                tos.append(p1)
                durations.append(T)
                del i
        object.__setattr__(self, "_starts", np.array(starts, dtype=float))
        object.__setattr__(self, "_from", np.array(froms, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "_to", np.array(tos, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "_dur", np.array(durations, dtype=float))
        object.__setattr__(self, "_start", start)

    def _profile(self, tau: np.ndarray) -> np.ndarray:
        """The move's shape s(tau), 0 -> 1 over tau in [0, 1]."""
        return min_jerk(tau)

    def _duration(self, distance: float) -> float:
        """The shortest move over ``distance`` within the limits."""
        return min_jerk_duration(distance, self.v_max, self.a_max)

    def _at(self, t: float, starts, froms, tos, durations) -> np.ndarray:
        i = len(starts) - 1
        T = durations[i]
        s = float(self._profile(np.array((t - starts[i]) / T))) if T > 0 else 1.0
        return froms[i] + (tos[i] - froms[i]) * s

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Reference [x_ref, y_ref] at time(s) t: (2,) for a scalar, (K, 2) for t of shape (K,)."""
        tt = np.asarray(t, dtype=float)
        idx = np.searchsorted(self._starts, tt, side="right") - 1
        before = idx < 0
        i = np.clip(idx, 0, None)
        T = self._dur[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(T > 0, (tt - self._starts[i]) / np.where(T > 0, T, 1.0), 1.0)
        s = self._profile(tau)[..., None]
        out = self._from[i] + (self._to[i] - self._from[i]) * s
        return np.where(before[..., None], self._start, out)

    def _move_derivatives(self, t: float | np.ndarray, n: int, profile) -> np.ndarray:
        """The first n time derivatives of the moves ((..., n, 2)), from ``profile(tau)`` giving the first
        n derivatives of s over tau (..., n), zero outside [0, 1].
        """
        tt = np.asarray(t, dtype=float)
        idx = np.searchsorted(self._starts, tt, side="right") - 1
        before = idx < 0
        i = np.clip(idx, 0, None)
        T = self._dur[i]
        moving = (T > 0) & ~before
        Ts = np.where(T > 0, T, 1.0)
        tau = np.where(moving, (tt - self._starts[i]) / Ts, 2.0)  # 2: outside the move, all derivatives 0
        d = profile(tau)  # (..., n)
        scale = np.stack([1.0 / Ts**k for k in range(1, n + 1)], axis=-1)
        return (d * scale)[..., :, None] * (self._to[i] - self._from[i])[..., None, :]

    def derivatives(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity, acceleration and jerk of the reference at time(s) t: (3, 2) for a scalar, (K, 3, 2) for
        t of shape (K,) (rows: first, second, third time derivative of [x_ref, y_ref]).
        """
        return self._move_derivatives(t, 3, min_jerk_derivatives)

    @property
    def moves(self) -> list[tuple[float, float]]:
        """(start time [s], duration [s]) of each move."""
        return [(float(a), float(b)) for a, b in zip(self._starts, self._dur, strict=True)]


#: The smooth move of a swing-free reference, s = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9
#: (ascending coefficients): its first four derivatives vanish at both ends, so the trolley's path
#: (which adds the load's acceleration, see SwingFreeReference) starts and ends at rest with a
#: continuous acceleration.
SMOOTH9 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0])
_SMOOTH9_D = [np.polynomial.polynomial.polyder(SMOOTH9, k) for k in range(6)]
SMOOTH9_PEAK_VELOCITY = float(np.polynomial.polynomial.polyval(0.5, _SMOOTH9_D[1]))  # 630 / 256 at tau = 1/2
SMOOTH9_PEAK_ACCELERATION = float(max(  # 9.372, where the third derivative vanishes inside (0, 1)
    abs(np.polynomial.polynomial.polyval(r, _SMOOTH9_D[2]))
    for r in np.polynomial.polynomial.polyroots(_SMOOTH9_D[3]).real if 0.0 < r < 1.0))


def smooth9(tau: np.ndarray) -> np.ndarray:
    """:data:`SMOOTH9` at tau clipped to [0, 1]."""
    return np.polynomial.polynomial.polyval(np.clip(tau, 0.0, 1.0), SMOOTH9)


def smooth9_derivatives(tau: np.ndarray, n: int = 5) -> np.ndarray:
    """The first n derivatives of :data:`SMOOTH9` over tau, stacked on a last axis (..., n); zero outside [0, 1]."""
    tt = np.asarray(tau, dtype=float)
    inside = (tt >= 0.0) & (tt <= 1.0)
    s = np.clip(tt, 0.0, 1.0)
    d = np.stack([np.polynomial.polynomial.polyval(s, _SMOOTH9_D[k]) for k in range(1, n + 1)], axis=-1)
    return np.where(inside[..., None], d, 0.0)


@dataclass(frozen=True)
class SwingFreeReference(MinJerkReference):
    """Moves planned for the load, not the trolley: the load's centre of percussion makes a smooth move
    (:data:`SMOOTH9`, within v_max and a_max) and the trolley's x reference is where the hinge must be
    for that, x = x_P + x_P'' / omega^2 (y = y_P: the vertical motion does not swing the load).

    For the load swinging as a pendulum of frequency omega under a hinge moving with acceleration a
    (linearized, damping neglected), phi'' = -(omega^2 / g) (a + g phi); the point l_eq = g / omega^2
    below the hinge, x_P = x + l_eq phi, then obeys x_P'' = -g phi: x_P is a flat output. A hinge that
    follows x_P + x_P'' / omega^2 keeps the load at phi = -x_P'' / g throughout and at rest after the
    move, whatever the move's duration, if the trolley follows its reference exactly. ``v_max`` and
    ``a_max`` limit the load's move; the trolley's acceleration peaks higher (it adds the fourth
    derivative of x_P over omega^2). Steps and waypoints are joined as :class:`MinJerkReference` joins them.
    """

    omega: float = 0.0
    zeta: float = 0.0
    mode: str = "pendulum"

    kind = "swing-free"

    def __post_init__(self) -> None:
        _check_mode(self.omega, self.zeta)
        super().__post_init__()

    def _profile(self, tau: np.ndarray) -> np.ndarray:
        return smooth9(tau)

    def _duration(self, distance: float) -> float:
        d = abs(float(distance))
        if d == 0.0:
            return 0.0
        return max(SMOOTH9_PEAK_VELOCITY * d / self.v_max, math.sqrt(SMOOTH9_PEAK_ACCELERATION * d / self.a_max))

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """The trolley's reference [x_ref, y_ref] at time(s) t: (2,) for a scalar, (K, 2) for t of shape (K,)."""
        out = np.array(super().__call__(t), dtype=float)
        acc = self._move_derivatives(t, 2, lambda tau: smooth9_derivatives(tau, 2))[..., 1, 0]
        out[..., 0] = out[..., 0] + acc / self.omega**2
        return out

    def derivatives(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity, acceleration and jerk of the trolley's reference: (3, 2) or (K, 3, 2)."""
        d = self._move_derivatives(t, 5, smooth9_derivatives)  # the load's path: 1st to 5th derivative
        out = np.array(d[..., :3, :], dtype=float)
        out[..., :, 0] = out[..., :, 0] + d[..., 2:5, 0] / self.omega**2
        return out


def project(target: object, axis: str) -> object:
    """The target moving along ``axis`` only (the other coordinate held at its start): what a
    :class:`PerAxisReference` shapes for that axis, so a minimum-jerk move is timed by that axis's
    distance alone.
    """
    from uavrig.scenario.references import StepReference, Waypoint, WaypointReference

    i = AXES.index(axis)
    start = tuple(float(v) for v in target.start)
    pts = target.steps if getattr(target, "kind", "steps") == "steps" else target.points

    def keep(p: Waypoint) -> Waypoint:
        return Waypoint(p.t, p.x if i == 0 else start[0], p.y if i == 1 else start[1])

    moved = tuple(keep(p) for p in pts)
    steps = getattr(target, "kind", "steps") == "steps"
    return StepReference(moved, start) if steps else WaypointReference(moved, start)



@dataclass(frozen=True)
class PerAxisReference:
    """Each axis from a generator of its own: column x from ``x``, column y from ``y``.

    ``x`` and ``y`` are references built on :func:`project` of the target onto their axis (a shaped
    reference, a minimum-jerk one, or the projected target itself for an axis left as given). So
    the axis that excites the load's swing (x) can be input-shaped while the one decoupled from it
    (y, about hover) makes a fast smooth move. ``target`` is the unshaped reference.
    """

    target: object
    x: object
    y: object

    kind = "per-axis"

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Reference [x_ref, y_ref] at time(s) t: (2,) for a scalar, (K, 2) for t of shape (K,)."""
        tt = np.asarray(t, dtype=float)
        return np.stack([np.asarray(self.x(tt))[..., 0], np.asarray(self.y(tt))[..., 1]], axis=-1)

    def derivatives(self, t: float | np.ndarray) -> np.ndarray | None:
        """Velocity, acceleration, jerk ((3, 2) or (K, 3, 2)); NaN in the column of an axis without them,
        None when neither axis has any.
        """
        tt = np.asarray(t, dtype=float)
        dx, dy = reference_derivatives(self.x, tt), reference_derivatives(self.y, tt)
        if dx is None and dy is None:
            return None
        out = np.full((*tt.shape, 3, 2), np.nan)
        if dx is not None:
            out[..., 0] = dx[..., 0]
        if dy is not None:
            out[..., 1] = dy[..., 1]
        return out


def describe(reference: object) -> dict | None:
    """JSON-friendly description of a shaped or minimum-jerk reference (None for any other): the
    shaping, its numbers and the unshaped target, as a run's ``meta["reference_shaping"]``.
    """
    target = getattr(reference, "target", None)
    kind = getattr(reference, "kind", "")
    if target is None or kind not in ("shaped", "min-jerk", "swing-free", "per-axis"):
        return None
    tk = getattr(target, "kind", "steps")
    pts = target.steps if tk == "steps" else target.points
    out: dict = {"target": {"kind": tk, "start": [float(v) for v in target.start],
                            "points": [[p.t, p.x, p.y] for p in pts]}}
    if kind == "per-axis":
        parts = {}
        for ax in AXES:
            d = describe(getattr(reference, ax))
            parts[ax] = {"type": "none"} if d is None else {k: v for k, v in d.items() if k != "target"}
        out.update(type="per-axis", per_axis=parts)
    elif kind == "shaped":
        sh = reference.shaper
        out.update(type=sh.name, omega=sh.omega, zeta=sh.zeta, amplitudes=list(sh.amplitudes), times=list(sh.times),
                   axes=list(reference.axes), mode=reference.mode)
    elif kind == "swing-free":
        out.update(type="swing-free", v_max=reference.v_max, a_max=reference.a_max, omega=reference.omega,
                   zeta=reference.zeta, mode=reference.mode, moves=reference.moves)
    else:
        out.update(type="min-jerk", v_max=reference.v_max, a_max=reference.a_max, moves=reference.moves)
    return out


def target_reference(description: dict) -> object:
    """The unshaped target reference from :func:`describe`'s output."""
    from uavrig.scenario.references import StepReference, Waypoint, WaypointReference

    tgt = description["target"]
    pts = tuple(Waypoint(float(t), float(x), float(y)) for t, x, y in tgt["points"])
    start = (float(tgt["start"][0]), float(tgt["start"][1]))
    return StepReference(pts, start) if tgt["kind"] == "steps" else WaypointReference(pts, start)
