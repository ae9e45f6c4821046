"""The closed loop: tracking, the true-state contract, determinism with noise, divergence, travel
limits, disturbances, parameter overrides seen by plant and design, save/load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from toy_controller import Broken, FullThrust, TruthLQR, plugin_example

from uavrig import sim
from uavrig.params import Params
from uavrig.results.run import RunResult
from uavrig.rig import make_plant
from uavrig.scenario.schema import Scenario, load_scenario

SHORT = """\
duration: {duration}
reference:
  steps:
    - {{t: 0.0, x: 0.3, y: 0.2}}
{extra}
"""


def short(tmp_path: Path, duration: float = 4.0, extra: str = "") -> Scenario:
    p = tmp_path / "short.yaml"
    p.write_text(SHORT.format(duration=duration, extra=extra))
    return load_scenario(p)


@pytest.fixture(scope="module")
def example(tmp_path_factory: pytest.TempPathFactory) -> str:
    return f"{plugin_example(tmp_path_factory.mktemp('plugin'))}:PDHover"


def test_truth_lqr_tracks_scenario3_and_follows_the_truth_contract() -> None:
    r = sim.run("scenario3", TruthLQR)
    m = r.metrics
    assert r.complete and not m["diverged"]
    assert r.t.shape == (400,) and r.x.shape == (400, 8) and r.u_cmd.shape == (400, 2)
    # 5 mm: the settling requirement for scenarios 1-3
    assert m["final_error"]["x"] < 5e-3 and m["final_error"]["y"] < 5e-3
    assert m["settling_time"]["x"] is not None and m["settling_time"]["x"] < 20
    assert r.meta["estimator"] == sim.TRUTH_LABEL
    # the controller logged the state it was given: exactly the loop's true state at each sample
    np.testing.assert_array_equal(r.x_hat, r.x)
    # the fine log is every 10 ms and ends at the duration
    assert r.t_fine[-1] == pytest.approx(20.0, abs=1e-9) and r.x_fine.shape == (2001, 8)
    assert m["iterations"]["max"] == 2.0  # generic StepInfo.values aggregation (steps % 3)


def test_same_seed_same_result_with_noise(example: str) -> None:
    a = sim.run("disturbance", example)
    b = sim.run("disturbance", example)
    # bit-identical (wall-clock compute times aside): one seeded generator, no other source of randomness
    assert a.equals(b, timing=False)
    assert not a.equals(b)  # the timing really is left out only on request
    assert not np.array_equal(a.y[:, :2], a.x[:, :2])  # the noise is really on
    other = load_scenario("disturbance")
    c = sim.run(other.replace(seed=other.seed + 1), example)
    assert not np.array_equal(a.y, c.y)


def test_quantized_measurement_lies_on_the_encoder_grid(tmp_path: Path, example: str) -> None:
    sc = short(tmp_path, 1.0, "sensors: {quantization: encoders}")
    r = sim.run(sc, example)
    res = np.array(sc.sensors.resolution)
    counts = r.y / res
    # values are k * resolution: distance from an integer count is float round-off only
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6


def test_save_load_round_trip(tmp_path: Path, example: str) -> None:
    r = sim.run(short(tmp_path), example)
    assert "speed" in r.values
    folder = r.save(tmp_path / "run")
    assert {p.name for p in folder.iterdir()} == {"series.npz", "metrics.json", "meta.json"}
    back = RunResult.load(folder)
    assert back.equals(r)
    assert back.metrics["final_error"] == r.metrics["final_error"]
    assert back.status.dtype.kind == "U" and back.saturated.dtype == bool


def test_divergence_ends_the_run_with_a_message(tmp_path: Path) -> None:
    r = sim.run(short(tmp_path), Broken)
    assert not r.complete and r.metrics["diverged"] and r.diverged
    assert "non-finite input" in r.meta["message"] and r.meta["end_reason"] == "diverged"
    assert r.t.size == 3  # the samples up to the bad one, nothing invented after it
    assert r.metrics["samples"] == 3


def test_motor_clipping_and_travel_limits_are_counted(tmp_path: Path) -> None:
    r = sim.run(short(tmp_path, 3.0), FullThrust)
    m = r.metrics
    assert m["saturated_fraction"] == 1.0 and m["motor_clips"] == r.t.size
    # both motors at their 17.65 N maximum: exactly the clip value through the mixer
    assert m["peak_T"] == pytest.approx(2 * r.meta["params"]["thrust_max"], rel=1e-12)
    assert m["peak_T_cmd"] == 100.0
    assert m["travel_limit_steps"] > 0 and m["travel_limit_joints"] == ["y"]


def test_load_impulse_pushes_the_load(tmp_path: Path) -> None:
    base = short(tmp_path, 3.0)
    pushed = short(tmp_path, 3.0, "disturbances: [{t: 1.0, duration: 0.2, force: [3.0, 0.0]}]")
    a, b = sim.run(base, TruthLQR), sim.run(pushed, TruthLQR)
    before = a.t_fine <= 1.0
    np.testing.assert_array_equal(a.x_fine[before], b.x_fine[before])  # identical until the push
    after = a.t_fine > 1.2
    # a +x force on the load swings it towards +x: phi grows (by far more than 1 mrad)
    assert np.max(b.x_fine[after, 3] - a.x_fine[after, 3]) > 1e-3


def test_heavier_load_is_seen_by_plant_and_design() -> None:
    light, heavy = load_scenario("scenario3"), load_scenario("heavy")
    p_light, p_heavy = make_plant(light), make_plant(heavy)
    assert p_heavy.model.body("pendulum").mass[0] == 0.6 and p_light.model.body("pendulum").mass[0] == 0.3
    d_light, d_heavy = sim.make_design(light), sim.make_design(heavy)
    assert d_heavy.params.m1 == 0.6
    assert d_heavy.u_e[0] == pytest.approx(Params().replace(m1=0.6).hover_thrust, rel=1e-12)
    # the linearization changes: B_d's ydd/T entry scales like 1 / (m1 + m2 + m3) (1 % is far below the 13 % change)
    ratio = d_light.linear.B_c[5, 0] / d_heavy.linear.B_c[5, 0]
    assert ratio == pytest.approx(heavy.params.m123 / light.params.m123, rel=1e-2)
    r = sim.run("heavy", TruthLQR)
    assert r.meta["params"]["m1"] == 0.6 and r.metrics["final_error"]["y"] < 5e-3
    # held at the reference, the rig needs the heavier hover thrust: the design's u_e made that exact
    assert r.u_applied[-1, 0] == pytest.approx(d_heavy.u_e[0], rel=1e-3)


def test_scenario_preset_and_overrides_reach_the_controller(tmp_path: Path) -> None:
    sc = short(tmp_path, 0.2, "controllers: {truth-lqr: {preset: firm, settings: {r: 0.02}}}")
    r = sim.run(sc, TruthLQR)
    assert r.meta["preset"] == "firm" and r.meta["settings"] == {"q_pos": 50.0, "r": 0.02}
    r2 = sim.run(sc, TruthLQR, preset="soft", overrides={"r": 0.3})
    assert r2.meta["preset"] == "soft" and r2.meta["settings"] == {"q_pos": 10.0, "r": 0.3}


def test_overlay_figures(tmp_path: Path, example: str) -> None:
    from uavrig.results import plots

    sc = short(tmp_path, 2.0)
    runs = [sim.run(sc, example, preset=p) for p in ("gentle", "brisk")] + [sim.run(sc, Broken)]
    for fn, name in ((plots.plot_states, "s.png"), (plots.plot_inputs, "i.png")):
        fn(runs, tmp_path / name)
        path = tmp_path / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
    plots.plot_states(runs[0], tmp_path / "one.png")
    assert (tmp_path / "one.png").is_file()  # a single result works too
