"""Scenario files: the built-in ones load, the reference is vectorized, bad files are refused
with the file, the key path and what was expected."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uavrig.realism.sensors import ENCODER_RESOLUTIONS, SensorModel
from uavrig.scenario.schema import (
    Scenario,
    ScenarioError,
    builtin_scenarios,
    load_scenario,
    with_shaping,
)

GOOD = """\
duration: 5.0
reference:
  steps:
    - {t: 0.0, x: 0.5, y: 0.0}
"""


def write(tmp_path: Path, text: str, name: str = "x.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def refused(path: Path) -> str:
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    return str(exc.value)


def test_builtin_scenarios_load() -> None:
    names = set(builtin_scenarios())
    assert {"scenario1", "scenario2", "scenario3", "square", "swing", "heavy", "disturbance"} <= names
    for name in names:
        s = load_scenario(name)
        assert s.name == name and s.description
    expected = {"scenario1": (0.5, 0.0), "scenario2": (0.0, 0.5), "scenario3": (0.5, 0.5)}
    for name, ref in expected.items():
        s = load_scenario(name)
        assert s.duration == 20.0 and s.x0 == (0.0,) * 8
        np.testing.assert_array_equal(s.reference(0.0), ref)  # exact: values copied from the file
        assert s.choice("lqr").preset == "design2" and s.choice("pole-placement").preset == "poles1"


def test_swing_heavy_and_disturbance_scenarios() -> None:
    assert load_scenario("swing").x0[3] == 0.3
    heavy = load_scenario("heavy")
    assert heavy.params.m1 == 0.6 and heavy.param_overrides == {"m1": 0.6}
    d = load_scenario("disturbance")
    assert d.sensors.noisy and d.sensors.quantized and len(d.disturbances) == 1
    assert (d.disturbances[0].t, d.disturbances[0].duration) == (12.0, pytest.approx(0.1))


def test_encoder_resolutions() -> None:
    # 4 mm pole pair / (160 pulses x 4 quadrature edges); 12 bits over a turn. Exact arithmetic up to rounding.
    assert ENCODER_RESOLUTIONS["x"] == pytest.approx(6.25e-6, rel=1e-12)
    assert ENCODER_RESOLUTIONS["theta"] == pytest.approx(2 * math.pi / 4096, rel=1e-12)


def test_reference_vectorized_steps_and_waypoints(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, """\
duration: 10
initial_state: {x: 0.1}
reference:
  steps:
    - {t: 1.0, x: 0.5, y: 0.2}
    - {t: 4.0, x: -0.5, y: 0.0}
"""))
    t = np.array([0.0, 0.99, 1.0, 3.0, 4.0, 9.0])
    r = s.reference(t)
    assert r.shape == (6, 2)
    # before the first step the reference is the initial position; exact (piecewise constant)
    np.testing.assert_array_equal(r[:, 0], [0.1, 0.1, 0.5, 0.5, -0.5, -0.5])
    np.testing.assert_array_equal(s.reference(3.0), [0.5, 0.2])
    w = load_scenario("square")
    rw = w.reference(np.array([0.0, 2.0, 4.0, 6.0, 16.0, 23.0]))
    # linear interpolation between timed waypoints (from the start at t = 0); 1e-12 is round-off
    np.testing.assert_allclose(rw, [[0, 0], [0.2, 0], [0.4, 0], [0.4, 0.2], [0, 0], [0, 0]], atol=1e-12)
    # scalar and vector calls agree exactly
    np.testing.assert_array_equal(w.reference(6.0), rw[3])


def test_sensor_model_quantizes_and_adds_noise() -> None:
    s = SensorModel(resolution=(0.01, 0.0, 0.0, 0.0))
    y = s.measure(np.array([0.0149, 0.3, 0.1, 0.2]), np.random.default_rng(0))
    np.testing.assert_array_equal(y, [0.01, 0.3, 0.1, 0.2])  # exact: rounding to the grid, others untouched
    n = SensorModel(noise_std=(1.0, 0.0, 0.0, 0.0))
    a = n.measure(np.zeros(4), np.random.default_rng(5))
    b = n.measure(np.zeros(4), np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)  # same seed, same draw
    assert a[0] != 0.0 and np.all(a[1:] == 0.0)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (GOOD + "colour: blue\n", "x.yaml: colour: unknown key"),
        (GOOD + "seed: 1.5\n", "x.yaml: seed: expected an integer >= 0, got float 1.5"),
        (GOOD.replace("duration: 5.0", "duration: fast"), "x.yaml: duration: expected a finite number > 0"),
        (GOOD.replace("duration: 5.0\n", ""), "x.yaml: duration: missing required value"),
        (GOOD.replace("duration: 5.0", "duration: -2"), "x.yaml: duration: expected a finite number > 0"),
        (GOOD.replace("x: 0.5", "x: 1.5"), "x.yaml: reference.steps[0].x: expected a finite number > -1 and < 1"),
        (GOOD.replace("{t: 0.0, x: 0.5, y: 0.0}", "{t: 0.0, x: 0.5}"), "x.yaml: reference.steps[0].y: missing"),
        (GOOD + "    - {t: 0.0, x: 0.1, y: 0.1}\n", "x.yaml: reference.steps[1].t: expected a time > the previous"),
        (GOOD + "    - {t: 2.0, x: 0.1, y: 0.1, z: 3}\n", "x.yaml: reference.steps[1].z: unknown key"),
        (GOOD + "    - {t: 9.0, x: 0.1, y: 0.1}\n", "x.yaml: reference.steps[1].t: expected a finite number >= 0"),
        (GOOD + "initial_state: [0, 0, 0]\n", "x.yaml: initial_state: expected 8 numbers"),
        (GOOD + "initial_state: {psi: 0.3}\n", "x.yaml: initial_state.psi: unknown key"),
        (GOOD + "initial_state: {phi: 2.0}\n", "x.yaml: initial_state.phi: expected a finite number > -1.5708"),
        (GOOD + "sensors: {noise_std: {x: -1}}\n", "x.yaml: sensors.noise_std.x: expected a finite number >= 0"),
        (GOOD + "sensors: {quantization: maybe}\n", "x.yaml: sensors.quantization: expected true/'encoders'"),
        (GOOD + "disturbances: [{t: 1, duration: 0.1}]\n", "x.yaml: disturbances[0].force: missing required value"),
        (GOOD + "disturbances: [{t: 7, duration: 0.1, force: [1, 0]}]\n", "x.yaml: disturbances[0].t: expected"),
        (GOOD + "disturbances: [{t: 1, duration: 0.0004, force: [1, 0]}]\n",
         "x.yaml: disturbances[0].duration: expected a push lasting at least one physics step (0.001 s)"),
        (GOOD + "params: {m1: -0.6}\n", "x.yaml: params: key 'm1' expected a positive value"),
        (GOOD + "params: {mass: 1}\n", "x.yaml: params: unknown key 'mass'"),
        (GOOD + "params: {thrust_max: 5}\n", "x.yaml: params.thrust_max: expected more than the hover thrust"),
        (GOOD + "controllers: {lqr: {preset: design2, Q: 1}}\n", "x.yaml: controllers.lqr.Q: unknown key"),
        (GOOD + "Ts: 0.0505\n", "x.yaml: Ts: expected a whole multiple of physics.timestep"),
        (GOOD.replace("steps", "stairs"),
         "x.yaml: reference.stairs: unknown key (expected one of: steps, waypoints, shaping)"),
        ("reference: []\nduration: 1\n", "x.yaml: reference: expected a mapping"),
        (GOOD + "duration: 3\n", "x.yaml: not valid YAML (line 5, column 1: found duplicate key 'duration')"),
    ],
)
def test_bad_files_name_file_key_and_expectation(tmp_path: Path, text: str, expected: str) -> None:
    msg = refused(write(tmp_path, text))
    assert expected in msg, msg


def test_all_problems_reported_at_once(tmp_path: Path) -> None:
    msg = refused(write(tmp_path, GOOD.replace("duration: 5.0", "duration: -1") + "seed: x\ncolour: 1\n"))
    # one line: the first problem with the file's name, then how many more, each with its key path
    f = str(tmp_path / "x.yaml")
    assert "\n" not in msg and msg.startswith(f"{f}: colour: unknown key") and msg.count(f) == 1, msg
    assert "(and 2 more problems: duration: expected a finite number > 0" in msg and "; seed: expected" in msg, msg


def test_unknown_name_lists_builtins_and_missing_file() -> None:
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'; built-in scenarios: .*scenario1"):
        load_scenario("nope")
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario("does/not/exist.yaml")


def test_empty_and_invalid_yaml(tmp_path: Path) -> None:
    assert "file is empty" in refused(write(tmp_path, ""))
    msg = refused(write(tmp_path, "a: [1, 2\n"))
    # one line, with where PyYAML stopped (its own text spans five lines)
    # (PyYAML's C parser words it "did not find expected", the Python one "expected")
    assert "x.yaml: not valid YAML (line 2, column 1: " in msg and "expected ',' or ']'" in msg and "\n" not in msg


def test_non_utf8_file_is_one_line(tmp_path: Path) -> None:
    p = tmp_path / "x.yaml"
    p.write_bytes(GOOD.encode() + b"description: caf\xe9\n")
    assert "x.yaml: not a UTF-8 text file (byte" in refused(p)


def test_the_docs_example_loads(tmp_path: Path) -> None:
    """The complete example of docs/scenarios.md is a valid scenario, as written."""
    import re

    doc = (Path(__file__).resolve().parents[2] / "docs" / "scenarios.md").read_text()
    blocks = [b for b in re.findall(r"```yaml\n(.*?)```", doc, flags=re.S) if "duration:" in b]
    assert len(blocks) == 1
    s = load_scenario(write(tmp_path, blocks[0], "mine.yaml"))
    assert s.name == "mine" and s.params.m1 == 0.4 and s.sensors.quantized and s.choice("lqr").preset == "design1"
    np.testing.assert_array_equal(s.reference(np.array([5.0, 12.0])), [[0.4, 0.0], [0.4, 0.3]])


def test_from_dict_names_its_source() -> None:
    from uavrig.scenario.schema import Scenario

    s = Scenario.from_dict({"duration": 1.0, "reference": {"steps": [{"t": 0, "x": 0.1, "y": 0.0}]}}, name="mine")
    assert s.name == "mine" and s.n_steps == 20 and s.substeps == 50
    with pytest.raises(ScenarioError, match=r"^in code: duration: expected a finite number > 0"):
        Scenario.from_dict({"duration": 0, "reference": {"steps": [{"t": 0, "x": 0, "y": 0}]}}, source="in code")


def test_every_integrator_name_is_a_mujoco_integrator() -> None:
    """uavrig.timegrid names the integrators without importing MuJoCo; the plant maps each to MuJoCo's enum."""
    import mujoco

    from uavrig import timegrid as sampling
    from uavrig.model import plant

    assert list(plant.INTEGRATORS) == list(sampling.INTEGRATORS)
    assert plant.INTEGRATORS["RK4"] == int(mujoco.mjtIntegrator.mjINT_RK4)
    assert sampling.INTEGRATOR_DEFAULT in sampling.INTEGRATORS


def test_replace_changes_the_data_and_checks_it_like_a_file():
    s = load_scenario("scenario3")
    short = s.replace(duration=1.0)
    assert short.duration == 1.0 and short.raw["duration"] == 1.0 and s.duration == 20.0
    assert with_shaping(short, "zvd").duration == 1.0  # the change is the data: shaping keeps it
    assert with_shaping(short, "zvd").name == "scenario3-zvd"
    with pytest.raises(ScenarioError, match=r"scenario3.yaml: duration: expected .*got -5"):
        s.replace(duration=-5)
    given = r" \(a value given to Scenario.replace: x0; x0 is the file's initial_state\)"
    with pytest.raises(ScenarioError, match=r"initial_state\[3\]: expected .*\(phi, rad\), got 2.0" + given):
        s.replace(x0=(0, 0, 0, 2.0, 0, 0, 0, 0))
    with pytest.raises(ScenarioError, match="durationn: not a scenario key"):
        s.replace(durationn=1.0)
    moved = s.replace(x0=(0.1, 0, 0, 0, 0, 0, 0, 0), params=s.params.replace(m1=0.5), physics_timestep=0.0005)
    assert (moved.x0[0], moved.params.m1, moved.physics_timestep) == (0.1, 0.5, 0.0005)
    assert moved.raw["params"] == {"m1": 0.5} and moved.reference.start == (0.1, 0.0)  # the start moved too


def test_a_scenario_is_its_data_read_once():
    import dataclasses

    s = load_scenario("scenario1")
    assert Scenario(s.raw, source=s.source, name=s.name) == s
    with pytest.raises(ValueError, match="init=False"):
        dataclasses.replace(s, duration=1.0)  # a derived value cannot be set apart from the data
    data = {"duration": 1.0, "reference": {"steps": [{"t": 0.0, "x": 0.2, "y": 0.0}]}}
    sc = Scenario(data)
    data["duration"] = 9.0  # the scenario keeps its own copy
    assert sc.raw["duration"] == sc.duration == 1.0
