"""The rig as Gymnasium environments, and the bridge between policies and controllers.

Installed with the ``envs`` extra (``pip install uavrig[envs]``). Importing this module registers
the environments, so ``gymnasium.make("uavrig.envs:uavrig/Rig-v0")`` (Gymnasium imports the module
named before the colon) needs no import in the user's code, and after ``import uavrig.envs`` the
plain ``gymnasium.make("uavrig/Rig-v0")`` works. (Gymnasium 1.x has no plugin entry points: a package
cannot register environments before it is imported.)

* ``uavrig/Rig-v0``: reach and hold a scenario's reference (default ``scenario3``; any built-in name
  or YAML through ``scenario=...``).
* ``uavrig/RigSwing-v0``: damp a swinging load (the ``swing`` scenario, initial phi drawn per
  episode from +-0.4 rad).

:class:`ControllerPolicy` runs any uavrig controller as a policy on the environment;
:class:`PolicyController` wraps any policy (a callable obs -> action) as a controller plugin, so a
learned policy runs in ``uavrig sim``/``compare``/``render`` like the others. docs/envs.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

ENV_IDS: tuple[str, ...] = ("uavrig/Rig-v0", "uavrig/RigSwing-v0")


def register_envs() -> None:
    """Register the environments with Gymnasium (done on import of this module; safe to call again)."""
    from gymnasium.envs.registration import register, registry

    if "uavrig/Rig-v0" not in registry:
        register(id="uavrig/Rig-v0", entry_point="uavrig.envs.rig_env:RigEnv", kwargs={"scenario": "scenario3"})
    if "uavrig/RigSwing-v0" not in registry:
        register(id="uavrig/RigSwing-v0", entry_point="uavrig.envs.rig_env:RigEnv",
                 kwargs={"scenario": "swing", "initial_phi": (-0.4, 0.4)})


class ControllerPolicy:
    """A uavrig controller as a policy on a :class:`~uavrig.envs.rig_env.RigEnv`.

    Call :meth:`reset` after each ``env.reset`` (it designs the controller for the episode's
    scenario and gives it the reference), then ``policy(obs)`` for the action. The controller sees
    the measured outputs from the observation and the episode's time, as in ``uavrig sim``: with
    ``action="thrust_torque"`` the episode is the run ``uavrig sim`` makes, bit for bit (with
    ``"motors"`` to the round-off of the action's scaling, about 1e-15).

    Args:
        controller: Registered name, ``file.py:Class`` or a Controller subclass.
        env: The environment (a wrapper of it is fine).
        preset: Preset name (default: the scenario's choice, else the controller's default).
        overrides: Setting overrides.

    """

    def __init__(self, controller: Any, env: Any, *, preset: str | None = None,
                 overrides: Mapping[str, Any] | None = None) -> None:
        self.spec, self.env = controller, env.unwrapped
        self.preset, self.overrides = preset, overrides
        self.controller = None

    def reset(self) -> None:
        """Design the controller for the episode's scenario and reset it with its reference."""
        from uavrig import sim

        sc = self.env.scenario
        sc, cls, _name, _preset, settings = sim.resolve(sc, self.spec, preset=self.preset, overrides=self.overrides)
        if self.controller is not None:
            self.controller.close()
        self.controller = cls(sim.make_design(sc), settings)
        self.controller.reset(sc.reference)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action for the observation (the measured outputs are its first four entries)."""
        if self.controller is None:
            raise RuntimeError("ControllerPolicy.reset() after env.reset() first")
        u = self.controller.step(self.env.rig.t, np.asarray(obs[:4], dtype=float).copy())
        return self.env.input_to_action(u)

    def close(self) -> None:
        """Release the controller."""
        if self.controller is not None:
            self.controller.close()
            self.controller = None


def __getattr__(name: str) -> Any:
    # PolicyController is built on first use, so that importing uavrig.envs (Gymnasium does it at
    # start-up through the entry point) imports neither the controller module nor numpy's users
    if name == "PolicyController":
        from uavrig.envs.policy import PolicyController

        return PolicyController
    raise AttributeError(name)


register_envs()

__all__ = ["ENV_IDS", "ControllerPolicy", "PolicyController", "register_envs"]
