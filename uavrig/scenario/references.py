"""Position references of a closed-loop run: piecewise-constant steps and timed waypoints.

Both implement the :class:`~uavrig.controller.Reference` protocol and are vectorized: ``ref(t)``
with t a float gives [x_ref, y_ref] (2,), with t an array (K,) gives (K, 2). Waypoints also give
their derivatives (the protocol's optional ``derivatives(t)``: the ramps' velocities); steps have none. The arrays they
interpolate are built once, when the reference is made, so a call costs one ``np.searchsorted``
(steps) or two ``np.interp`` (waypoints) whatever the number of points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Waypoint:
    """A reference point: position (x, y) [m] from time t [s] (a step) or reached at time t (a waypoint)."""

    t: float
    x: float
    y: float


@dataclass(frozen=True)
class StepReference:
    """Piecewise-constant reference: ``steps[i]`` holds from its t until the next step's t.

    Before the first step the reference is ``start`` (the initial position).
    """

    steps: tuple[Waypoint, ...]
    start: tuple[float, float] = (0.0, 0.0)
    _times: np.ndarray = field(init=False, repr=False, compare=False)
    _points: np.ndarray = field(init=False, repr=False, compare=False)

    kind = "steps"

    def __post_init__(self) -> None:
        object.__setattr__(self, "_times", np.array([s.t for s in self.steps], dtype=float))
        object.__setattr__(self, "_points", np.array([self.start] + [(s.x, s.y) for s in self.steps], dtype=float))

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Reference [x_ref, y_ref] at time(s) t [s]: (2,) for a scalar t, (K, 2) for t of shape (K,)."""
        idx = np.searchsorted(self._times, np.asarray(t, dtype=float), side="right")
        return self._points[idx]


@dataclass(frozen=True)
class WaypointReference:
    """Timed waypoints joined by straight lines: the reference is at ``points[i]`` at its time t.

    It starts at ``start`` (the initial position) at t = 0, moves linearly to each waypoint in turn
    and holds the last one.
    """

    points: tuple[Waypoint, ...]
    start: tuple[float, float] = (0.0, 0.0)
    _times: np.ndarray = field(init=False, repr=False, compare=False)
    _xs: np.ndarray = field(init=False, repr=False, compare=False)
    _ys: np.ndarray = field(init=False, repr=False, compare=False)

    kind = "waypoints"

    def __post_init__(self) -> None:
        pts = list(self.points)
        if pts and pts[0].t > 0.0:
            pts.insert(0, Waypoint(0.0, *self.start))
        object.__setattr__(self, "_times", np.array([p.t for p in pts], dtype=float))
        object.__setattr__(self, "_xs", np.array([p.x for p in pts], dtype=float))
        object.__setattr__(self, "_ys", np.array([p.y for p in pts], dtype=float))

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Reference [x_ref, y_ref] at time(s) t [s]: (2,) for a scalar t, (K, 2) for t of shape (K,)."""
        tt = np.asarray(t, dtype=float)
        return np.stack([np.interp(tt, self._times, self._xs), np.interp(tt, self._times, self._ys)], axis=-1)

    def derivatives(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity, acceleration and jerk at time(s) t: (3, 2) for a scalar t, (K, 3, 2) for t of shape (K,).

        The velocity is the constant one of the segment t is on (0 before the start and after the last
        waypoint; at a waypoint, the next segment's); the acceleration and the jerk are 0 (the corners
        of the straight lines are not smoothed).
        """
        tt = np.asarray(t, dtype=float)
        out = np.zeros((*tt.shape, 3, 2))
        if self._times.size < 2:
            return out
        dt = np.diff(self._times)
        vel = np.stack([np.diff(self._xs) / dt, np.diff(self._ys) / dt], axis=-1)  # (n - 1, 2)
        seg = np.searchsorted(self._times, tt, side="right") - 1
        on = (seg >= 0) & (seg < self._times.size - 1)
        out[..., 0, :] = np.where(on[..., None], vel[np.clip(seg, 0, self._times.size - 2)], 0.0)
        return out


#: The references a scenario can hold.
ScenarioReference = StepReference | WaypointReference
