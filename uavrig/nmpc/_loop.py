"""Closed loop for the NMPC's tests and benchmark: :func:`uavrig.sim.run` when available.

A minimal stand-in loop (MuJoCo plant, the scenario's sensors, ZOH input) is used when
``uavrig.sim`` cannot be imported, so that the NMPC can be checked on its own.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np


def run(
    scenario: Any,
    controller: Any,
    *,
    preset: str | None = None,
    overrides: dict[str, Any] | None = None,
    steps: int | None = None,
) -> Any:
    """Closed-loop run of ``controller`` on ``scenario`` (name, path or Scenario), cut to ``steps`` samples."""
    from uavrig.scenario import load_scenario

    sc = load_scenario(scenario)
    if steps is not None and steps < sc.n_steps:
        sc = replace(sc, duration=steps * sc.Ts)
    try:
        from uavrig import sim
    except ImportError:
        return _private_run(sc, controller, preset=preset, overrides=overrides)
    return sim.run(sc, controller, preset=preset, overrides=overrides)


def _private_run(sc: Any, controller: Any, *, preset: str | None, overrides: dict[str, Any] | None) -> Any:
    from uavrig.controller import DesignModel
    from uavrig.linearize import linearize
    from uavrig.plant import Plant
    from uavrig.registry import build_controller

    p = sc.params
    design = DesignModel(params=p, linear=linearize(p, Ts=sc.Ts), Ts=sc.Ts)
    ctrl = build_controller(controller, design, preset=preset, overrides=overrides)
    plant = Plant(p, timestep=sc.physics_timestep, scene=False)
    plant.reset(np.array(sc.x0))
    rng = np.random.default_rng(sc.seed)
    ctrl.reset(sc.reference)
    K = sc.n_steps
    out = {k: [] for k in ("t", "x", "y", "x_hat", "reference", "u_cmd", "u_applied", "motors", "status")}
    values: dict[str, list[float]] = {}
    for k in range(K):
        t = k * sc.Ts
        x = plant.state()
        y = sc.sensors.measure(plant.measure(), rng)
        if getattr(ctrl, "wants_true_state", False):
            ctrl.observe_true_state(x)
        u = ctrl.step(t, y)
        info = ctrl.info()
        ua = plant.apply(u)
        for key, val in (
            ("t", t),
            ("x", x),
            ("y", y),
            ("x_hat", info.x_hat if info.x_hat is not None else np.full(8, np.nan)),
            ("reference", sc.reference(t)),
            ("u_cmd", u),
            ("u_applied", ua),
            ("motors", plant.motors),
            ("status", info.status.value),
        ):
            out[key].append(val)
        for key, val in info.values.items():
            values.setdefault(key, [np.nan] * k).append(val)
        plant.step(sc.substeps)
    ctrl.close()
    res = SimpleNamespace(**{k: np.array(v) for k, v in out.items()})
    res.values = {k: np.array(v) for k, v in values.items()}
    res.complete = True
    res.metrics = {}
    res.meta = {"scenario": sc.name, "preset": getattr(ctrl, "preset", preset)}
    return res
