"""Travel safety: a supervisor between the controller and the motors, as a real rig has one.

Each sample it sees what the controller saw (the measured positions [x, y, theta, phi]) and estimates
the rates by a backward difference over one sample. It trips when

* the trolley, moving on at its present velocity for ``horizon`` seconds, would come closer than
  ``travel_margin`` to an end of its travel (x or y), or
* |theta| or |phi| exceeds ``angle_max``, or a rate exceeds its bound in ``rate_max``.

Once tripped it latches (a real rig stays stopped until someone resets it) and replaces the command
with its safe action:

* ``"level"``: hold the hover thrust and brake the vertical motion, T = T_hover - brake_gain * yd (less
  when the torque below needs the motors' range);
  bring the quadrotor to the tilt that brakes the horizontal motion, theta* = clip(tilt_gain * xd,
  +-tilt_max) (thrust along the tilted body axis pushes against xd), and level once it has stopped:
  M = -level_kp (theta - theta*) - level_kd thetad (rates estimated as above);
* ``"cut"``: motors off, T = M = 0 (the trolley drops onto its lower end stop).

Each trip is logged with its time and reason. The controller is not told; it keeps computing (and
winding up its integrators) as a controller on a real rig would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavrig.validate import Boolean, Choice, ListOf, Number, check_fields, setting

SAFE_ACTIONS: tuple[str, ...] = ("level", "cut")


@dataclass(frozen=True)
class SupervisorSettings:
    """When the supervisor takes over and what it does then (see the module docstring).

    Attributes:
        enabled: Whether there is a supervisor at all.
        horizon: How far ahead the trolley's position is predicted at constant velocity [s].
        travel_margin: Trip when the predicted position comes this close to an end of travel [m].
        angle_max: Largest |theta| and |phi| [rad].
        rate_max: Largest |xd|, |yd| [m/s] and |thetad|, |phid| [rad/s], as (xd, yd, thetad, phid).
        action: ``"level"`` or ``"cut"``.
        brake_gain: Vertical braking of the ``level`` action [N s/m].
        tilt_gain: Tilt per horizontal speed with which the ``level`` action brakes x [rad s/m].
        tilt_max: Largest braking tilt [rad].
        level_kp: Proportional gain of the ``level`` action on theta [N m/rad].
        level_kd: Derivative gain of the ``level`` action on theta [N m s/rad].

    """

    enabled: bool = setting(False, Boolean())
    horizon: float = setting(0.3, Number(lo=0.0, hi=5.0, what="prediction, s"))
    #: below the travel too, which the scenario knows (:func:`uavrig.realism.settings.parse`)
    travel_margin: float = setting(0.05, Number(lo=0.0, what="m before the end of travel"))
    angle_max: float = setting(math.pi / 4, Number(lo=0.0, lo_open=True, hi=math.pi, what="rad"))
    rate_max: tuple[float, float, float, float] = setting(
        (2.0, 2.0, math.pi, math.pi), ListOf(Number(lo=0.0, lo_open=True, what="m/s or rad/s"), length=4))
    action: str = setting("level", Choice(SAFE_ACTIONS))
    brake_gain: float = setting(20.0, Number(lo=0.0, what="N s/m"))
    tilt_gain: float = setting(0.3, Number(lo=0.0, what="rad s/m"))
    tilt_max: float = setting(0.3, Number(lo=0.0, hi=math.pi / 4, what="rad"))
    level_kp: float = setting(1.0, Number(lo=0.0, what="N m/rad"))
    level_kd: float = setting(0.15, Number(lo=0.0, what="N m s/rad"))

    def __post_init__(self) -> None:
        check_fields(self, owner="safety")


@dataclass(frozen=True)
class Trip:
    """One take-over: when [s] and why."""

    t: float
    reason: str


class Supervisor:
    """The supervisor of one run (see the module docstring).

    Args:
        settings: Its thresholds and safe action.
        travel: Half-range of the travel [m] (``Params.travel``).
        hover_thrust: The hover thrust it holds in the ``level`` action [N].
        Ts: The sample period [s] (for the rate estimate).
        a1: The propellers' lever arm [m].
        thrust_max: Each motor's largest thrust [N]; when given, the ``level`` action keeps both motors
            inside 0..thrust_max, giving up thrust before torque (a saturated mixer would lose the torque).

    """

    def __init__(self, settings: SupervisorSettings, *, travel: float, hover_thrust: float, Ts: float,
                 a1: float = 0.225, thrust_max: float | None = None) -> None:
        self.settings = settings
        self.a1 = float(a1)
        self.thrust_max = None if thrust_max is None else float(thrust_max)
        self.travel = float(travel)
        self.hover_thrust = float(hover_thrust)
        self.Ts = float(Ts)
        self._rate_max = np.asarray(settings.rate_max, dtype=float)
        self.reset()

    def reset(self) -> None:
        """A new run: not tripped, no trips logged."""
        self.trips: list[Trip] = []
        self.tripped = False
        self._prev: np.ndarray | None = None

    def check(self, y: np.ndarray) -> tuple[np.ndarray, str]:
        """The rate estimate (4,) and the reason to trip ('' when all is well) for the measurement y (4,)."""
        y = np.asarray(y, dtype=float)
        v = np.zeros(4) if self._prev is None else (y - self._prev) / self.Ts
        self._prev = y.copy()
        s = self.settings
        reasons = []
        for i, name in enumerate(("x", "y")):
            pred = y[i] + v[i] * s.horizon
            limit = self.travel - s.travel_margin
            if abs(pred) > limit:
                reasons.append(f"{name} predicted at {pred:+.3f} m in {s.horizon:g} s "
                               f"(travel +-{self.travel:g} m, margin {s.travel_margin:g} m)")
        for i, name in ((2, "theta"), (3, "phi")):
            if abs(y[i]) > s.angle_max:
                reasons.append(f"|{name}| = {abs(y[i]):.3f} rad > {s.angle_max:.3f}")
        for i, name in enumerate(("xd", "yd", "thetad", "phid")):
            if abs(v[i]) > self._rate_max[i]:
                reasons.append(f"|{name}| = {abs(v[i]):.2f} > {self._rate_max[i]:g}")
        return v, "; ".join(reasons)

    def safe_action(self, y: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The safe input [T, M] (2,) for the measurement y (4,) and rate estimate v (4,)."""
        s = self.settings
        if s.action == "cut":
            return np.zeros(2)
        tilt = float(np.clip(s.tilt_gain * v[0], -s.tilt_max, s.tilt_max))
        T = self.hover_thrust - s.brake_gain * v[1]
        M = -s.level_kp * (y[2] - tilt) - s.level_kd * v[2]
        if self.thrust_max is not None:  # torque first: keep both motors inside 0..thrust_max
            M = float(np.clip(M, -self.a1 * self.thrust_max, self.a1 * self.thrust_max))
            m = abs(M) / self.a1
            T = float(np.clip(T, m, 2 * self.thrust_max - m))
        return np.array([T, M])

    def filter(self, t: float, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """What goes to the motors at sample time t [s]: the command u (2,), or the safe action once tripped."""
        v, reason = self.check(y)
        if not self.tripped and reason:
            self.tripped = True
            self.trips.append(Trip(round(float(t), 12), reason))
        if self.tripped:
            return self.safe_action(y, v)
        return np.asarray(u, dtype=float)


__all__ = ["SAFE_ACTIONS", "Supervisor", "SupervisorSettings", "Trip"]
