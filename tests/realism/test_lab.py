"""The lab scenario: the thesis's failed lab test reproduced, and a configuration that survives it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from uavrig import sim
from uavrig.realism.actuators import eq18
from uavrig.scenario.schema import load_scenario


def test_lab_scenario_has_the_stated_conditions():
    sc = load_scenario("lab")
    rz = sc.realism
    assert sc.params.m3 > 1.0 and sc.params.c_y > 0.3  # heavier trolley, more friction than Table 1
    assert sc.params.thrust_max == pytest.approx(eq18().peak_thrust, abs=1e-3)  # eq. 18's limit
    assert rz.thrust_map == "eq18" and rz.motor_tau > 0 and rz.command_delay > 0 and rz.measurement_delay > 0
    assert rz.safety.enabled and rz.encoders.absolute_angles
    assert not load_scenario("scenario3").realism.safety.enabled  # off in the thesis scenarios


@pytest.mark.slow
def test_the_thesis_design_fails_the_lab_test(tmp_path):
    """The issue's command: the thesis's LQR without anti-windup trips the supervisor or leaves the travel."""
    out = subprocess.run([sys.executable, "-m", "uavrig.cli", "sim", "lab", "--ctrl", "lqr", "--preset", "design2",
                          "--set", "anti_windup=none", "--json", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    text = out.stdout[out.stdout.index("{"):]
    m = json.loads(text)
    assert m["safety_trips"] > 0 or m["travel_limit_steps"] > 0 or m["min_travel_margin"] <= 0


@pytest.mark.slow
def test_lqr_design1_survives_the_lab_test():
    m = sim.run("lab", "lqr", preset="design1").metrics
    assert not m["diverged"] and m["min_travel_margin"] > 0 and m["safety_trips"] == 0
    assert all(m["settled"].values())
