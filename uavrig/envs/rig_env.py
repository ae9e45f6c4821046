"""``uavrig/Rig-v0`` and ``uavrig/RigSwing-v0``: the rig as a Gymnasium environment.

The environment drives the closed loop's own :class:`~uavrig.rig.Rig` (the same plant, sensor
model, disturbances and parameters as ``uavrig sim``; no second simulator): one ``step`` is one
controller sample, the action held for Ts. docs/envs.md documents the spaces, the reward and the
options.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uavrig import validate
from uavrig.params import FAR_TRAVEL

#: Default weights of the reward terms (docs/envs.md).
DEFAULT_WEIGHTS: dict[str, float] = {"tracking": 1.0, "swing": 0.5, "effort": 0.01, "action_rate": 0.01,
                                     "travel": 10.0}
ACTIONS: tuple[str, ...] = ("motors", "thrust_torque")
OBS_NAMES: tuple[str, ...] = ("x", "y", "theta", "phi", "x_ref", "y_ref", "e_x", "e_y", "a_prev_0", "a_prev_1")
RENDER_MODES: tuple[str, ...] = ("rgb_array", "human")


def _weights(value: Any, path: str = "") -> dict[str, float]:
    """The reward weights: the defaults with the given terms changed."""
    given = validate.MappingOf({k: validate.Number(lo=0.0) for k in DEFAULT_WEIGHTS}).check(value or {}, path)
    return {**DEFAULT_WEIGHTS, **given}


class _Weights(validate.Spec):
    expect = f"a mapping of reward terms ({', '.join(DEFAULT_WEIGHTS)}) to numbers >= 0"

    def check(self, value: Any, path: str = "") -> dict[str, float]:
        return _weights(value, path)


class _PhiRange(validate.Spec):
    expect = "(low, high) within (-pi/2, pi/2), low <= high"

    def check(self, value: Any, path: str = "") -> tuple[float, float] | None:
        if value is None:
            return None
        lo, hi = validate.ListOf(validate.Number(lo=-math.pi / 2, hi=math.pi / 2, lo_open=True, hi_open=True),
                                 length=2).check(value, path)
        if lo > hi:
            raise validate.BadValueError(path, f"expected {self.expect}, got ({lo:g}, {hi:g})")
        return lo, hi


@dataclass(frozen=True)
class EnvOptions:
    """The environment's options, each checked by its declared spec (see :class:`RigEnv` for each)."""

    action: str = validate.setting("motors", validate.Choice(ACTIONS))
    weights: Mapping[str, float] = validate.setting(spec=_Weights(), default_factory=lambda: dict(DEFAULT_WEIGHTS))
    terminate_on_limit: bool = validate.setting(True, validate.Boolean())
    state_in_info: bool = validate.setting(False, validate.Boolean())
    initial_phi: tuple[float, float] | None = validate.setting(None, _PhiRange())
    render_mode: str | None = validate.setting(None, validate.Nullable(validate.Choice(RENDER_MODES)))
    render_size: tuple[int, int] = validate.setting(
        (640, 480), validate.ListOf(validate.Integer(lo=16, hi=8192), length=2)
    )

    def __post_init__(self) -> None:
        validate.check_fields(self, owner="RigEnv")


class RigEnv(gym.Env):
    """A scenario of the rig as an episode: reach and hold the reference with the two propellers.

    Args:
        scenario: Built-in scenario name, YAML path, or a Scenario (default ``scenario3``).
        action: ``"motors"`` (default): the two propeller thrusts normalized to [-1, 1] over
            0..thrust_max; ``"thrust_torque"``: [T, M] in N and N m. Actions outside the Box are passed
            on (the motors clip them, as on the rig), so a controller's raw command can be replayed.
        weights: Reward weights, keys among ``tracking``, ``swing``, ``effort``, ``action_rate``,
            ``travel`` (missing keys keep their defaults, docs/envs.md).
        terminate_on_limit: End the episode when a trolley touches its end of travel (default True).
        state_in_info: Put the true state in ``info["state"]`` (never in the observation).
        randomize: Domain randomization: a mapping of ``params`` names to distributions, drawn per
            episode from the environment's seeded generator (docs/envs.md), e.g.
            ``{"m1": {"uniform": [0.3, 0.6]}, "c_y": {"normal": [0.5, 0.05]}}``.
        initial_phi: (low, high) [rad]: draw the load's initial angle per episode (RigSwing-v0).
        render_mode: ``"rgb_array"`` (the project's offscreen renderer) or ``"human"`` (a window,
            where a display exists), or None.
        render_size: (width, height) of rendered frames.

    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 20}

    def __init__(
        self,
        scenario: Any = "scenario3",
        *,
        action: str = "motors",
        weights: Mapping[str, float] | None = None,
        terminate_on_limit: bool = True,
        state_in_info: bool = False,
        randomize: Mapping[str, Any] | None = None,
        initial_phi: tuple[float, float] | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (640, 480),
    ) -> None:
        opts = EnvOptions(action=action, weights=weights, terminate_on_limit=terminate_on_limit,  # type: ignore[arg-type]
                          state_in_info=state_in_info, initial_phi=initial_phi, render_mode=render_mode,
                          render_size=render_size)
        if opts.render_mode is not None and "mujoco" not in sys.modules and "MUJOCO_GL" not in os.environ:
            os.environ["MUJOCO_GL"] = "egl" if opts.render_mode == "rgb_array" else "glfw"  # before MuJoCo loads
        from uavrig.scenario.schema import load_scenario

        self.options = opts
        self.weights = dict(opts.weights)
        self.base = load_scenario(scenario)
        self.action_mode = opts.action
        self.terminate_on_limit = opts.terminate_on_limit
        self.state_in_info = opts.state_in_info
        self.randomize = _check_randomize(randomize or {}, self.base.params)
        self.initial_phi = opts.initial_phi
        self.render_mode = opts.render_mode
        self.render_size = opts.render_size
        p = self.base.params
        self.thrust_max, self.a1 = p.thrust_max, p.a1
        self.action_space, self.observation_space = make_spaces(p, action)
        self._rig = None
        self._plant_params = None
        self._renderer = None
        self._window = None
        self._prev = np.zeros(2)
        self._scenario = self.base
        self._result = None

    # -- actions ------------------------------------------------------------------------------------

    def action_to_input(self, action: np.ndarray) -> np.ndarray:
        """The command [T, M] (2,) an action gives (no clipping: the motors clip)."""
        return action_to_input(action, self.action_mode, self.thrust_max, self.a1)

    def input_to_action(self, u: np.ndarray) -> np.ndarray:
        """The action that gives the command u = [T, M] (the inverse of :meth:`action_to_input`)."""
        return input_to_action(u, self.action_mode, self.thrust_max, self.a1)

    # -- the episode --------------------------------------------------------------------------------

    @property
    def rig(self) -> Any:
        """The episode's :class:`~uavrig.rig.Rig` (after :meth:`reset`)."""
        if self._rig is None:
            raise RuntimeError("call reset() first")
        return self._rig

    @property
    def scenario(self) -> Any:
        """The episode's resolved scenario (randomized parameters, seed)."""
        return self._scenario

    def _episode_scenario(self, seed: int | None) -> Any:
        sc = self.base
        changes: dict[str, Any] = {}
        if self.randomize:
            values = {name: float(draw(self.np_random)) for name, draw in self.randomize.items()}
            changes["params"] = {**dict(sc.raw.get("params") or {}), **values}
        if self.initial_phi is not None:
            x0 = list(sc.x0)
            x0[3] = float(self.np_random.uniform(*self.initial_phi))
            changes["x0"] = tuple(x0)
        # the sensor noise: the scenario's own seed, or the seed given to reset (so that
        # reset(seed=S) is the run `uavrig sim` makes of the scenario with seed S)
        changes["seed"] = sc.seed if seed is None else int(seed)
        return sc.replace(**changes)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode (see the class docstring; ``seed`` seeds the randomization and the noise)."""
        super().reset(seed=seed)
        from uavrig.realism.rig import make_rig
        from uavrig.rig import make_plant

        sc = self._episode_scenario(seed)
        self._scenario = sc
        plant_key = (sc.params, sc.realism.motor_tau)
        if self._rig is None or plant_key != self._plant_params:
            plant = make_plant(sc)  # with the scenario's motor lag, if any
            self._plant_params = plant_key
        else:
            plant = self._rig.plant
        self._rig = make_rig(sc, plant)  # the real rig's models when the scenario has realism keys
        self._prev = self.input_to_action(self._rig.hover_input)
        self._limit_steps = 0
        self._result = None
        obs = self._observation()
        return obs, self._info({})

    def _observation(self) -> np.ndarray:
        rig = self._rig
        return observation(rig.measurement, rig.reference, self._prev, self.observation_space)

    def _info(self, terms: dict[str, float]) -> dict[str, Any]:
        rig = self._rig
        info: dict[str, Any] = {"t": rig.t, "k": rig.k, "reward_terms": terms}
        if self.state_in_info:
            info["state"] = rig.true_state
        return info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One sample: apply the action for Ts; observation, reward, terminated, truncated, info."""
        rig = self.rig
        if rig.done:
            raise RuntimeError("the episode has ended; call reset()")
        a = np.asarray(action, dtype=float).reshape(2)
        u = self.action_to_input(a)
        x, r = rig.true_state, rig.reference
        out = rig.advance(u)
        limit = rig.plant.events.limit_steps
        hit = limit > self._limit_steps
        self._limit_steps = limit
        w = self.weights
        e = r - x[:2]
        T_e = self._scenario.params.hover_thrust
        terms = {
            "tracking": -w["tracking"] * float(e @ e),
            "swing": -w["swing"] * float(x[3] ** 2),
            "effort": -w["effort"] * float(((u[0] - T_e) / T_e) ** 2 + (u[1] / (self.a1 * self.thrust_max)) ** 2),
            "action_rate": -w["action_rate"] * float(np.sum((a - self._prev) ** 2)),
            "travel": -w["travel"] * float(hit),
        }
        self._prev = a
        reward = float(sum(terms.values()))
        terminated = out.end_reason == "diverged" or (hit and self.terminate_on_limit)
        truncated = out.end_reason == "completed"
        if terminated and not out.done:
            rig.stop("travel_limit", f"a trolley reached its end of travel at t = {rig.t:.3f} s")
        info = self._info(terms)
        if out.done or terminated:
            info["end_reason"] = rig.end_reason
            self._result = rig.result({"controller": "gymnasium policy", "preset": "", "settings": {}})
            info["metrics"] = self._result.metrics
        obs = self._observation()
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(terminated), bool(truncated and not terminated), info

    @property
    def result(self) -> Any:
        """The finished episode as a RunResult (None until it ends); ``uavrig render`` works on it once saved."""
        return self._result

    # -- rendering ------------------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        """A frame (H, W, 3) uint8 of the current state for ``rgb_array``; shows it for ``human``."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the environment with render_mode='rgb_array'")
            return None
        frame = self._frame()
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _frame(self) -> np.ndarray:
        from uavrig.render.base import RenderBackendError, RenderSettings
        from uavrig.render.frames import render_states
        from uavrig.render.worker.scene import RigRenderer

        rig = self.rig
        s = RenderSettings(width=self.render_size[0], height=self.render_size[1])
        x, r = rig.true_state, rig.reference
        if self._renderer is None:
            try:
                self._renderer = RigRenderer(self._scenario.params, s)
            except RenderBackendError:
                self._renderer = False  # no GL context in this process: render in the worker process
        if self._renderer:
            return self._renderer.render(x, reference=r)
        frames, _ = render_states(x[None, :], params=self._scenario.params, references=r[None, :], settings=s)
        return frames[0]

    def _show(self, frame: np.ndarray) -> None:
        import matplotlib.pyplot as plt

        if self._window is None:
            plt.ion()
            fig, ax = plt.subplots()
            ax.axis("off")
            self._window = (fig, ax.imshow(frame))
        else:
            self._window[1].set_data(frame)
        self._window[0].canvas.draw_idle()
        plt.pause(0.001)

    def close(self) -> None:
        """Release the renderer and the window."""
        if self._renderer:
            self._renderer.close()
        self._renderer = None
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None


# -- spaces and conversions (shared with uavrig.envs.PolicyController) ---------------------------------


def make_spaces(params: Any, action: str) -> tuple[spaces.Box, spaces.Box]:
    """(action space, observation space) for the rig's parameters and the action mode (docs/envs.md)."""
    if action == "motors":
        act = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)
    else:
        m_max = params.a1 * params.thrust_max
        act = spaces.Box(np.array([0.0, -m_max]), np.array([2 * params.thrust_max, m_max]), dtype=np.float64)
    reach = params.travel + FAR_TRAVEL + 0.1  # the loop ends an episode 0.5 m beyond the travel
    angle = math.pi + 0.1  # ... and beyond half a turn
    high = np.array([reach, reach, angle, angle, params.travel, params.travel, 2 * reach, 2 * reach])
    obs = spaces.Box(np.concatenate([-high, act.low]), np.concatenate([high, act.high]), dtype=np.float64)
    return act, obs


def observation(y: np.ndarray, r: np.ndarray, prev: np.ndarray, space: spaces.Box) -> np.ndarray:
    """[y (4), r (2), r - y[:2] (2), previous action (2)], clipped into ``space``."""
    obs = np.concatenate([np.asarray(y, float), np.asarray(r, float), np.asarray(r, float) - np.asarray(y, float)[:2],
                          np.asarray(prev, float)])
    return np.clip(obs, space.low, space.high)


def action_to_input(action: np.ndarray, mode: str, thrust_max: float, a1: float) -> np.ndarray:
    """The command [T, M] (2,) an action gives: normalized propeller thrusts (``motors``) or [T, M]."""
    a = np.asarray(action, dtype=float).reshape(2)
    if mode == "thrust_torque":
        return a.copy()
    m = (a + 1.0) * (0.5 * thrust_max)
    return np.array([m[0] + m[1], a1 * (m[1] - m[0])])


def input_to_action(u: np.ndarray, mode: str, thrust_max: float, a1: float) -> np.ndarray:
    """The action that gives the command u = [T, M] (the inverse of :func:`action_to_input`)."""
    u = np.asarray(u, dtype=float).reshape(2)
    if mode == "thrust_torque":
        return u.copy()
    T, M = u
    m = np.array([0.5 * (T - M / a1), 0.5 * (T + M / a1)])
    return m / (0.5 * thrust_max) - 1.0


# -- domain randomization ------------------------------------------------------------------------------

_DISTRIBUTIONS = ("uniform", "normal", "lognormal", "choice", "fixed")


def _check_randomize(spec: Mapping[str, Any], params: Any) -> dict[str, Any]:
    """Checked randomization: name -> a function drawing a value from a numpy Generator."""
    fields = set(params.to_dict())
    out: dict[str, Any] = {}
    for name, dist in spec.items():
        where = f"randomize.{name}"
        if name not in fields:
            raise ValueError(f"{where}: not a rig parameter (known: {', '.join(sorted(fields))})")
        if not isinstance(dist, Mapping) or len(dist) != 1:
            raise ValueError(f"{where}: expected one of {{{', '.join(_DISTRIBUTIONS)}: ...}}, got {dist!r}")
        (kind, arg), = dist.items()
        if kind not in _DISTRIBUTIONS:
            raise ValueError(f"{where}: unknown distribution '{kind}' (expected one of {', '.join(_DISTRIBUTIONS)})")
        if kind == "fixed":
            v = _number(arg, f"{where}.fixed")
            out[name] = lambda rng, v=v: v
            continue
        if kind == "choice":
            if not isinstance(arg, (list, tuple)) or not arg:
                raise ValueError(f"{where}.choice: expected a non-empty list of values, got {arg!r}")
            vals = [_number(v, f"{where}.choice[{i}]") for i, v in enumerate(arg)]
            out[name] = lambda rng, vals=vals: vals[int(rng.integers(len(vals)))]
            continue
        if not isinstance(arg, (list, tuple)) or len(arg) != 2:
            raise ValueError(f"{where}.{kind}: expected [a, b], got {arg!r}")
        a, b = (_number(v, f"{where}.{kind}[{i}]") for i, v in enumerate(arg))
        if kind == "uniform":
            if not a <= b:
                raise ValueError(f"{where}.uniform: expected [low, high] with low <= high, got {list(arg)}")
            out[name] = lambda rng, a=a, b=b: rng.uniform(a, b)
        elif kind == "normal":
            if not b >= 0:
                raise ValueError(f"{where}.normal: expected [mean, std] with std >= 0, got {list(arg)}")
            out[name] = lambda rng, a=a, b=b: rng.normal(a, b)
        else:
            if not b >= 0:
                raise ValueError(f"{where}.lognormal: expected [mu, sigma] of the log, sigma >= 0, got {list(arg)}")
            out[name] = lambda rng, a=a, b=b: rng.lognormal(a, b)
    # values a draw can certainly take must be valid rig parameters: refuse them now, not at reset()
    for name, dist in spec.items():
        (kind, arg), = dist.items()
        sure = [arg] if kind == "fixed" else list(arg) if kind in ("uniform", "choice") else []
        for v in sure:
            try:
                params.with_overrides({name: float(v)}, source="randomize")
            except ValueError as exc:
                raise ValueError(f"randomize.{name}: {v!r} is not a valid value ({exc})") from None
    return out


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where}: expected a finite number, got {v!r}")
    return float(v)
