""":class:`PolicyController`: any policy (obs -> action) as a uavrig controller plugin."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from uavrig.controller import Controller, StepInfo


class PolicyController(Controller):
    """A policy (any callable obs -> action, e.g. a trained network's ``predict``) as a controller.

    Make a plugin class with :meth:`wrap` and use it like any controller::

        MyPolicy = PolicyController.wrap(model.predict, name="my-policy")   # in my_policy.py
        uavrig compare scenario3 --ctrl lqr,my_policy.py:MyPolicy

    The policy gets the environment's observation (docs/envs.md) built from the measured outputs,
    the reference and its previous action, and its action is turned into [T, M] as the
    environment does (``action_mode``: ``"motors"`` or ``"thrust_torque"``).
    """

    name = "policy"
    policy: Callable[[np.ndarray], Any] | None = None
    action_mode = "motors"

    def __init__(self, design: Any, settings: Mapping[str, Any]) -> None:
        super().__init__(design, settings)
        from uavrig.envs.rig_env import make_spaces

        if settings:
            raise ValueError(f"{self.name}: takes no settings, got {sorted(settings)}")
        if self.policy is None:
            raise TypeError("PolicyController needs a policy: make a class with PolicyController.wrap(policy)")
        p = design.params
        self._space = make_spaces(p, self.action_mode)[1]
        self._tmax, self._a1 = p.thrust_max, p.a1
        self._ref = None
        self._prev = np.zeros(2)

    @classmethod
    def wrap(cls, policy: Callable[[np.ndarray], Any], *, name: str = "policy",
             action: str = "motors") -> type:
        """A controller class running ``policy`` (``action``: ``motors`` or ``thrust_torque``)."""
        from uavrig.envs.rig_env import ACTIONS

        if action not in ACTIONS:
            raise ValueError(f"action: expected one of {list(ACTIONS)}, got {action!r}")
        if not callable(policy):
            raise TypeError(f"policy must be callable (obs -> action), got {type(policy).__name__}")
        return type(f"{name.title().replace('-', '')}Controller", (cls,),
                    {"policy": staticmethod(policy), "name": name, "action_mode": action,
                     "__doc__": f"The policy {getattr(policy, '__name__', repr(policy))} as a controller."})

    def reset(self, reference: Any) -> None:
        """Store the reference; the previous action starts at hover."""
        from uavrig.envs.rig_env import input_to_action

        self._ref = reference
        self._prev = input_to_action(self.design.u_e, self.action_mode, self._tmax, self._a1)
        self._info = StepInfo()

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        """The policy's action for the observation built from y (4,) and the reference, as [T, M] (2,)."""
        from uavrig.envs.rig_env import action_to_input, observation

        r = np.asarray(self._ref(t), dtype=float)
        obs = observation(y, r, self._prev, self._space)
        out = self.policy(obs)
        a = np.asarray(out[0] if isinstance(out, tuple) else out, dtype=float).reshape(2)  # SB3's (action, state)
        self._prev = a
        return action_to_input(a, self.action_mode, self._tmax, self._a1)
