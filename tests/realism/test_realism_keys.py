"""The realism keys of a scenario: read into Realism, bad values refused with the key path."""

from __future__ import annotations

import math

import pytest

from uavrig.realism.settings import ACTUATOR_KEYS, SAFETY_KEYS, SENSOR_KEYS, TIMING_KEYS, Realism
from uavrig.scenario.schema import Scenario, ScenarioError, load_scenario

BASE = {"duration": 2.0, "reference": {"steps": [{"t": 0.0, "x": 0.2, "y": 0.1}]}}


def sc(**extra) -> Scenario:
    return Scenario.from_dict({**BASE, **extra}, source="s.yaml", name="s")


def test_defaults_and_thesis_scenarios_have_no_realism():
    assert sc().realism == Realism() and sc().realism.is_default
    for name in ("scenario1", "scenario2", "scenario3", "disturbance", "heavy"):
        assert load_scenario(name).realism.is_default, name


def test_every_key_is_read():
    s = sc(actuators={"thrust_map": "eq18", "thrust_scale": 0.9, "command_offset": 1.5, "motor_tau": 0.04,
                      "rate_limit": 5.0, "quantization_us": 1, "dead_band_us": 2, "esc_raw_min": 0,
                      "esc_raw_max": 180, "pulse_min_us": 1000, "pulse_max_us": 2000, "interpolation": "linear"},
           timing={"command_delay": 0.012, "measurement_delay": 0.075},
           sensors={"quantization": "encoders", "offset": {"x": 0.002}, "scale_error": {"y": 0.01},
                    "absolute_angles": True, "mount_angle": {"theta": 1.0, "phi": -2.0}, "dropout": 0.02,
                    "dropout_outputs": ["theta", "phi"]},
           safety={"horizon": 0.2, "travel_margin": 0.1, "angle_max": 0.6, "rate_max": {"xd": 1.5},
                   "action": "cut", "brake_gain": 3, "level_kp": 2, "level_kd": 0.2})
    r = s.realism
    assert r.thrust_map == "eq18" and r.interpolation == "linear" and r.motor_tau == 0.04
    assert (r.esc.thrust_scale, r.esc.command_offset, r.esc.rate_limit, r.esc.quantization_us,
            r.esc.dead_band_us) == (0.9, 1.5, 5.0, 1.0, 2.0)
    assert (r.command_delay, r.measurement_delay) == (0.012, 0.075)
    assert r.encoders.offset == (0.002, 0, 0, 0) and r.encoders.scale_error == (0, 0.01, 0, 0)
    assert r.encoders.absolute_angles and r.encoders.mount_angle == (1.0, -2.0)
    assert r.dropout == 0.02 and r.dropout_outputs == (2, 3)
    sf = r.safety
    assert sf.enabled and (sf.horizon, sf.travel_margin, sf.angle_max, sf.action) == (0.2, 0.1, 0.6, "cut")
    assert sf.rate_max == (1.5, 2.0, math.pi, math.pi)
    assert not r.is_default
    assert sc(safety={"enabled": False}).realism.is_default
    assert set(ACTUATOR_KEYS) | set(TIMING_KEYS) | set(SENSOR_KEYS) | set(SAFETY_KEYS)  # the documented lists


@pytest.mark.parametrize("extra, words", [
    ({"actuators": {"motor_tau": -0.1}}, "s.yaml: actuators.motor_tau: expected a finite number >= 0"),
    ({"actuators": {"motor_tau": True}}, "actuators.motor_tau: expected a finite number"),
    ({"actuators": {"thrust_map": "eq19"}}, "actuators.thrust_map: expected 'ideal', 'eq18' or the path"),
    ({"actuators": {"thrust_map": "missing.csv"}}, "actuators.thrust_map: "),
    ({"actuators": {"thrust_scale": 0.5, "thrust_map": "eq18"}}, "actuators.thrust_map: expected a map whose peak"),
    ({"actuators": {"interpolation": "cubic"}}, "actuators.interpolation: expected one of"),
    ({"actuators": {"esc_raw_min": 200}}, "actuators: ESC command: raw_max"),
    ({"actuators": {"colour": 1}}, "actuators.colour: unknown key"),
    ({"timing": {"command_delay": 0.6}}, "timing.command_delay: expected a finite number >= 0 and <= 0.5"),
    ({"timing": {"measurement_delay": "fast"}}, "timing.measurement_delay: expected"),
    ({"sensors": {"dropout": 1.0}}, "sensors.dropout: expected a finite number >= 0 and < 1"),
    ({"sensors": {"dropout_outputs": ["z"]}}, "sensors.dropout_outputs: expected a non-empty list"),
    ({"sensors": {"offset": {"q": 1}}}, "sensors.offset.q: unknown key"),
    ({"sensors": {"scale_error": [0, 0.9, 0, 0]}}, "sensors.scale_error[1]: expected"),
    ({"sensors": {"mount_angle": {"theta": 1.0}}}, "sensors.mount_angle: only meaningful with absolute_angles"),
    ({"sensors": {"absolute_angles": 1}}, "sensors.absolute_angles: expected true or false"),
    ({"safety": {"action": "pray"}}, "safety.action: expected one of ['level', 'cut']"),
    ({"safety": {"travel_margin": 1.0}}, "safety.travel_margin: expected a finite number >= 0 and < 1"),
    ({"safety": {"rate_max": {"thetad": 0}}}, "safety.rate_max.thetad: expected a finite number > 0"),
    ({"safety": {"enabled": "yes"}}, "safety.enabled: expected true or false"),
    ({"safety": []}, "safety: expected a mapping"),
])
def test_bad_values_are_refused_with_the_key_path(extra, words):
    with pytest.raises(ScenarioError) as err:
        sc(**extra)
    assert words in str(err.value)


def test_thrust_table_path_is_relative_to_the_scenario(tmp_path):
    (tmp_path / "stand.csv").write_text("command,thrust_N\n40,1\n100,9\n150,14\n")
    f = tmp_path / "lab-mine.yaml"
    f.write_text("duration: 1\nreference: {steps: [{t: 0, x: 0.1, y: 0.1}]}\nactuators: {thrust_map: stand.csv}\n")
    r = load_scenario(f).realism
    assert r.thrust_map == str((tmp_path / "stand.csv").resolve())
    assert r.make_thrust_map().thrust_range == (1.0, 14.0)
    (tmp_path / "bad.csv").write_text("command,thrust_N\n40,5\n100,4\n")
    f.write_text("duration: 1\nreference: {steps: [{t: 0, x: 0.1, y: 0.1}]}\nactuators: {thrust_map: bad.csv}\n")
    with pytest.raises(ScenarioError, match="actuators.thrust_map: .*strictly increasing"):
        load_scenario(f)
