"""The analytic plant against the MuJoCo plant on the correct model, and the scenario keys that choose it."""

from __future__ import annotations

import numpy as np
import pytest

from uavrig import sim
from uavrig.model.analytic_plant import AnalyticPlant
from uavrig.model.plant import Plant
from uavrig.params import Params, thesis_params
from uavrig.scenario.schema import Scenario, ScenarioError

X0 = np.array([0.0, 0.0, 0.05, 0.2, 0.0, 0.0, 0.0, 0.0])


def _free(plant: Plant, u: np.ndarray, seconds: float, per_10ms: int = 10) -> np.ndarray:
    """The state every 10 ms (``per_10ms`` physics steps) from X0 under the held input u."""
    plant.reset(X0)
    plant.apply(u)
    out = []
    for _ in range(int(round(seconds / 0.01))):
        plant.step(per_10ms)
        out.append(plant.state())
    return np.array(out)


@pytest.mark.parametrize("damping", ["relative", "absolute"])
def test_free_response_matches_mujoco(damping: str) -> None:
    """RK4 at 1 ms, 3 s from phi0 = 0.2 rad: MuJoCo and the analytic model agree to 1e-9 (both integrate the
    same equations with the same RK4; the check's row (b) finds 1e-11 over 10 s)."""
    p = Params(phi_damping=damping, travel=1000.0)  # no end stops: the analytic model has none
    u = np.array([p.hover_thrust + 0.5, 0.05])
    a = _free(AnalyticPlant(p), u, 3.0)
    m = _free(Plant(p, scene=False), u, 3.0)
    assert np.max(np.abs(a - m)) < 1e-9


def test_rig_with_the_same_commands_matches_mujoco() -> None:
    """The rig driven by one command sequence (motors clipping, a push on the load) on both plants: the
    true states agree to 1e-9 (RK4 at 1 ms on the same equations; the check's row (b) finds 1e-11)."""
    from uavrig.rig import Rig

    base = {"duration": 2.0, "reference": {"steps": [{"t": 0.0, "x": 0.0, "y": 0.0}]},
            "disturbances": [{"t": 0.5, "duration": 0.2, "force": [1.5, 0.0]}]}
    rng = np.random.default_rng(3)
    commands = [np.array([19.8 + rng.normal() * 2.0, rng.normal() * 0.03]) for _ in range(40)]
    commands[10] = np.array([60.0, -0.2])  # beyond both motors' range: clipped on both plants
    xs = []
    for extra in ({"plant": "analytic"}, {}):
        rig = Rig(Scenario.from_dict({**base, **extra}, source="s"))
        rig.reset()
        for u in commands:
            assert not rig.advance(u).done or rig.k == len(commands)
        r = rig.result()
        xs.append(r.x)
        assert r.metrics["motor_clips"] >= 1
    assert np.max(np.abs(xs[0] - xs[1])) < 1e-9


def test_closed_loop_close_to_mujoco() -> None:
    """LQR design1 on scenario 3 for 4 s on both plants: within 2 mm / 2 mrad. Not closer: MuJoCo's sensors
    are computed at the start of each mj_step, so its measurement is the state one physics step (1 ms)
    before the sample; the analytic plant measures the state at the sample."""
    base = {"duration": 4.0, "reference": {"steps": [{"t": 0.0, "x": 0.5, "y": 0.5}]}}
    a = sim.run(Scenario.from_dict({**base, "plant": "analytic"}, source="a"), "lqr", preset="design1")
    m = sim.run(Scenario.from_dict(base, source="m"), "lqr", preset="design1")
    assert a.meta["end_reason"] == m.meta["end_reason"] == "completed"
    assert np.max(np.abs(a.x[:, :4] - m.x[:, :4])) < 2e-3


def test_euler_is_first_order() -> None:
    """Explicit Euler's error against RK4 halves with the step (first order)."""
    p = Params()
    u = np.array([p.hover_thrust, 0.0])
    ref = _free(AnalyticPlant(p), u, 1.0)
    errs = [np.max(np.abs(_free(AnalyticPlant(p, timestep=dt, integrator="Euler"), u, 1.0, int(0.01 / dt)) - ref))
            for dt in (0.001, 0.0005)]
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.1)


def test_unlimited_actuator_applies_the_command() -> None:
    plant = AnalyticPlant(Params(), motor_limit=False)
    assert np.array_equal(plant.apply(np.array([80.0, -3.0])), [80.0, -3.0])
    assert plant.events.motor_clips == 0
    limited = AnalyticPlant(Params())
    assert limited.apply(np.array([80.0, -3.0]))[0] < 80.0 and limited.events.motor_clips == 1


def test_load_force_as_on_mujoco() -> None:
    """A push on the load: the analytic plant's generalized force J' F moves the rig as MuJoCo's xfrc does."""
    p = Params()
    out = []
    for plant in (AnalyticPlant(p), Plant(p, scene=False)):
        plant.reset()
        plant.apply(np.array(p.u_hover))
        plant.set_load_force(np.array([2.0, -1.0]))
        plant.step(300)
        out.append(plant.state())
    assert np.max(np.abs(out[0] - out[1])) < 1e-9


BASE = {"duration": 1.0, "reference": {"steps": [{"t": 0.0, "x": 0.5, "y": 0.0}]}}


@pytest.mark.parametrize("extra, path", [
    ({"params": {"errata": ["appA-Q3"]}}, "params.errata"),
    ({"physics": {"motor_limit": False}}, "physics.motor_limit"),
    ({"plant": "analytic", "physics": {"integrator": "implicit"}}, "physics.integrator"),
    ({"plant": "bullet"}, "plant"),
    ({"plant": "analytic", "actuators": {"motor_tau": 0.02}}, "actuators.motor_tau"),
])
def test_plant_keys_are_checked(extra: dict, path: str) -> None:
    with pytest.raises(ScenarioError, match=path.replace(".", r"\.")):
        Scenario.from_dict({**BASE, **extra}, source="s")


def test_errata_run_on_the_analytic_plant() -> None:
    p = thesis_params()
    sc = Scenario.from_dict({**BASE, "plant": "analytic", "params": {**p.to_dict()}}, source="s")
    assert sc.params == p and sc.plant == "analytic"
    r = sim.run(sc, "lqr")
    assert r.meta["end_reason"] == "completed"
