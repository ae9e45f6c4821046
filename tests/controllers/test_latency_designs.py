"""The linear designs' ``latency`` setting and the ``robust`` presets (docs/robust.md)."""

from __future__ import annotations

import numpy as np
import pytest
from uavrig.controllers._linear_latency import LatencyLaw
from uavrig.controllers._linear_law import LinearLaw
from uavrig.controllers.lqr import LQRController
from uavrig.controllers.pole_placement import PolePlacementController

from uavrig import sim, validate
from uavrig.controller import DesignModel
from uavrig.model.latency import Latency
from uavrig.model.linearize import linearize
from uavrig.params import Params
from uavrig.registry import build_controller
from uavrig.scenario.schema import load_scenario

LAB = {"motor_tau": 0.04, "command_delay": 0.01, "measurement_delay": 0.01}


@pytest.fixture(scope="module")
def design() -> DesignModel:
    return DesignModel(params=Params(), linear=linearize(Params(), Ts=0.05), Ts=0.05)


@pytest.mark.parametrize("cls, preset", [(LQRController, "design2"), (PolePlacementController, "poles1")])
def test_latency_is_off_by_default(design, cls, preset) -> None:
    """Without the setting a design is the thesis's: the 8-state law (the run hashes pin its results)."""
    ctrl = cls(design, cls.presets[preset])
    assert ctrl.config.latency is None and ctrl.latency is None
    assert type(ctrl.law) is LinearLaw and ctrl.K.shape == (2, 10)


@pytest.mark.parametrize("cls, preset", [(LQRController, "design1"), (PolePlacementController, "robust")])
def test_latency_design_is_stable_on_its_model(design, cls, preset) -> None:
    """With latency the gain acts on [xi; commands in flight; x_I]: every closed-loop and estimator pole
    of the design model is inside the unit circle (margin 1e-6: a real gap, not round-off)."""
    ctrl = cls(design, {**cls.presets[preset], "latency": LAB})
    assert type(ctrl.law) is LatencyLaw and ctrl.latency == Latency(**LAB)
    n_z = ctrl.linear_design.model.n_z
    assert n_z == 12 and ctrl.K.shape == (2, n_z + 2)
    for group, poles in ctrl.poles().items():
        assert np.max(np.abs(poles)) < 1 - 1e-6, group


def test_latency_scenario_takes_the_scenario_values() -> None:
    ctrl = build_controller("lqr", sim.make_design(load_scenario("lab")), preset="design1",
                            overrides={"latency": "scenario"})
    assert ctrl.latency == Latency(**LAB)
    assert "delayed by 10 ms" in ctrl.estimator_label


def test_latency_scenario_without_a_scenario_is_refused(design) -> None:
    with pytest.raises(ValueError, match="'latency': 'scenario' needs a scenario"):
        LQRController(design, {**LQRController.presets["design1"], "latency": "scenario"})


@pytest.mark.parametrize("value, where", [
    ({"motor_tau": -0.01}, "latency.motor_tau"),
    ({"lag": 0.01}, "latency"),
    ("fast", "latency"),
    ({"command_delay": 2.0}, "latency.command_delay"),
])
def test_bad_latency_names_the_key(design, value, where) -> None:
    with pytest.raises(validate.SettingsError, match=f"setting '{where}"):
        LQRController(design, {**LQRController.presets["design1"], "latency": value})


def test_latency_and_feedforward_are_refused_together(design) -> None:
    with pytest.raises(ValueError, match="'feedforward' and 'latency'"):
        LQRController(design, {**LQRController.presets["design1"], "latency": LAB, "feedforward": True})


def test_latency_design_exports_its_latency_law(design) -> None:
    ctrl = LQRController(design, {**LQRController.presets["design1"], "latency": LAB})
    e = ctrl.export()
    n_xi, n_past = ctrl.linear_design.model.n_xi, ctrl.linear_design.model.n_z - ctrl.linear_design.model.n_xi
    assert (e["n_xi"], e["n_past"]) == (n_xi, n_past) and np.shape(e["K"]) == (2, n_xi + n_past + 2)
    assert np.shape(e["G_past"]) == (n_xi, n_past) and np.shape(e["P_now"]) == (8, n_xi + n_past)
    assert e["latency"] == LAB and "p <- [ua - u_e; p[:-2]]" in " ".join(e["law"])


def test_thesis_presets_are_unchanged() -> None:
    """The robust presets are added; the thesis's keep their settings (no latency)."""
    assert set(LQRController.presets) == {"design1", "design2", "design3", "design3-as-run", "robust"}
    assert set(PolePlacementController.presets) == {"poles1", "poles2", "poles3", "robust"}
    for cls in (LQRController, PolePlacementController):
        for name, preset in cls.presets.items():
            assert ("latency" in preset) == (name == "robust"), (cls.name, name)


@pytest.mark.parametrize("scenario", ["lab", "lab-dropout"])
@pytest.mark.parametrize("ctrl", ["pole-placement", "lqr"])
def test_robust_preset_flies_the_lab_rig(scenario: str, ctrl: str) -> None:
    """The issue's bar: completed, no safety trip, both positions settled, min_travel_margin > 0.3 m."""
    m = sim.run(scenario, ctrl, preset="robust").metrics
    assert m["complete"] and not m["diverged"]
    assert m["safety_trips"] == 0 and m["travel_limit_steps"] == 0
    assert m["settled"]["x"] and m["settled"]["y"]
    assert m["min_travel_margin"] > 0.3
