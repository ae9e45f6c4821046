"""The rig (the plant side of the loop) driven by hand, its two seams, and controller errors ending a
run as a partial result."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from uavrig import sim
from uavrig.controller import Controller, Reference
from uavrig.rig import Rig


class Hover(Controller):
    """Hover thrust, a small moment after the first second."""

    name = "hover"

    def reset(self, reference: Reference) -> None:
        pass

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        return self.design.u_e + np.array([0.0, 0.05 if t >= 0.2 else 0.0])


class RaisesAtThird(Hover):
    def reset(self, reference: Reference) -> None:
        self.k = 0

    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        self.k += 1
        if self.k == 3:
            raise ZeroDivisionError("float division by zero")
        return super().step(t, y)


class ReturnsText(Hover):
    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        return "thrust please"  # type: ignore[return-value]


class WrongShape(Hover):
    def step(self, t: float, y: np.ndarray) -> np.ndarray:
        return np.zeros(3)


class ResetFails(Hover):
    def reset(self, reference: Reference) -> None:
        raise RuntimeError("no calibration file")


class InitFails(Hover):
    def __init__(self, design, settings) -> None:  # noqa: ANN001
        raise RuntimeError("solver library missing")


class RefusesSettings(Hover):
    def __init__(self, design, settings) -> None:  # noqa: ANN001
        raise ValueError("gain must be positive")


def test_rig_driven_by_hand_is_the_loop_of_sim_run(short_scenario) -> None:
    sc = short_scenario(None, 0.5, sensors={"noise_std": {"x": 1e-3, "y": 1e-3, "theta": 0, "phi": 0}})
    ref = sim.run(sc, Hover)
    rig = Rig(sc)
    design = sim.make_design(sc)
    y = rig.reset()
    assert rig.k == 0 and rig.t == 0.0 and not rig.done
    while not rig.done:
        u = design.u_e + np.array([0.0, 0.05 if rig.t >= 0.2 else 0.0])
        out = rig.advance(u)
        if not out.done:
            y = rig.measurement
    assert out.done and out.end_reason == "completed" and y.shape == (4,)
    r = rig.result({"controller": "by hand"})
    # the same plant, sensor draws and logs, bit for bit (the timing and the controller's StepInfo aside)
    for name in ("t", "x", "y", "reference", "u_cmd", "u_applied", "motors", "t_fine", "x_fine", "reference_fine"):
        np.testing.assert_array_equal(getattr(r, name), getattr(ref, name), err_msg=name)
    assert r.meta["complete"] and r.meta["controller"] == "by hand" and r.metrics["samples"] == 10
    with pytest.raises(RuntimeError, match="ended"):
        rig.advance(u)
    # reset starts the same run again: the generator is re-seeded
    np.testing.assert_array_equal(rig.reset(), ref.y[0])


def test_none_holds_the_last_command_and_bad_commands_are_refused(short_scenario) -> None:
    rig = Rig(short_scenario(None, 0.2))
    np.testing.assert_array_equal(rig.last_command, rig.hover_input)
    rig.advance(rig.hover_input + [1.0, 0.0])
    rig.advance(None)
    r = rig.result()
    np.testing.assert_array_equal(r.u_cmd[1], r.u_cmd[0])
    assert r.u_cmd[0, 0] == pytest.approx(rig.hover_input[0] + 1.0, rel=1e-15)
    with pytest.raises(ValueError, match="shape"):
        rig.advance([1.0, 2.0, 3.0])
    out = rig.stop("link_lost", "no packet for 0.5 s")
    assert out.done and rig.result().meta["end_reason"] == "link_lost" and not rig.result().complete


class HalfSampleDelay(Rig):
    """The command reaches the motors half a sample late (the transport-delay seam)."""

    def input_plan(self, u_cmd: np.ndarray) -> Sequence[tuple[int, np.ndarray]]:
        prev = getattr(self, "_prev", self.hover_input)
        self._prev = u_cmd
        return [(0, prev), (self.substeps // 2, u_cmd)]


class Offset(Rig):
    """Every measurement reads 1 cm high in y (the measurement seam)."""

    def output_to_measurement(self, y_true: np.ndarray) -> np.ndarray:
        return y_true + np.array([0.0, 0.01, 0.0, 0.0])


def test_the_two_seams(short_scenario) -> None:
    sc = short_scenario(None, 0.2)
    push = np.array(sc.params.u_hover) + [4.0, 0.0]
    now, late = Rig(sc), HalfSampleDelay(sc)
    for rig in (now, late):
        rig.advance(push)
        rig.advance(push)
    a, b = now.result(), late.result()
    half = 0.5 * sc.Ts
    early = a.t_fine <= half + 1e-12
    # at rest with hover thrust until the delayed command arrives (0 to 1e-12 m: float round-off of the hold)
    assert np.max(np.abs(b.x_fine[early, 1])) < 1e-12 < np.max(np.abs(a.x_fine[early, 1]))
    assert b.x_fine[-1, 1] > 0 and b.x_fine[-1, 1] < a.x_fine[-1, 1]  # it climbs, later
    np.testing.assert_array_equal(b.u_applied, a.u_applied)  # the log shows the command's input once applied

    o = Offset(sc)
    o.advance(o.hover_input)
    r = o.result()
    assert r.y[0, 1] - r.x[0, 1] == pytest.approx(0.01, abs=1e-15)


@pytest.mark.parametrize(("cls", "etype", "samples", "phase"), [
    (RaisesAtThird, "ZeroDivisionError", 2, "step()"),
    (ReturnsText, "ValueError", 0, "step()"),
    (WrongShape, "ControllerContractError", 0, "step()"),
    (ResetFails, "RuntimeError", 0, "reset()"),
    (InitFails, "RuntimeError", 0, "__init__()"),
])
def test_a_controller_error_ends_the_run_as_a_partial_result(cls: type, etype: str, samples: int, phase: str,
                                                              short_scenario) -> None:
    r = sim.run(short_scenario(None, 0.5), cls)
    assert r.meta["end_reason"] == "controller_error" and not r.complete and not r.diverged
    assert r.t.size == samples and r.metrics["samples"] == samples  # the samples before it, nothing invented
    exc = r.meta["exception"]
    assert exc["type"] == etype and exc["phase"] == phase
    assert "Traceback (most recent call last)" in exc["traceback"] and etype in exc["traceback"]
    assert r.meta["message"].startswith(f"controller '{cls.name}' raised {etype} in {phase}")
    assert r.metrics["settling_time"] == {"x": None, "y": None}


def test_refused_settings_stay_an_exception(short_scenario) -> None:
    with pytest.raises(sim.ControllerSetupError, match="gain must be positive"):
        sim.run(short_scenario(None, 0.5), RefusesSettings)


def test_cli_sim_reports_a_controller_error_with_exit_code_3(tmp_path, capsys) -> None:  # noqa: ANN001
    from uavrig.cli import main

    plugin = tmp_path / "bad.py"
    plugin.write_text("from uavrig.controller import Controller\n\n\n"
                      "class Bad(Controller):\n    name = 'bad'\n\n"
                      "    def reset(self, reference):\n        pass\n\n"
                      "    def step(self, t, y):\n        raise KeyError('gain table')\n")
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 0.2\nreference:\n  steps:\n    - {t: 0, x: 0.1, y: 0.0}\n")
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--ctrl", f"{plugin}:Bad", "--quiet", "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "KeyError: 'gain table'" in err
    lines = err.splitlines()  # one error line, the plugin's traceback below it
    assert lines[0].startswith("uavrig: error: controller 'bad' raised KeyError in step() at t = 0.000 s")
    assert lines[1] == "Traceback (most recent call last):"
    assert (out / "meta.json").is_file()  # the partial run is saved


def test_samples_far_from_the_travel_limits_take_the_one_call_path(short_scenario) -> None:
    """Each sample is one mj_step(nstep) call per fine-log chunk unless a travel limit is near; near it
    (full thrust climbs into the top stop) the rig steps one physics step at a time and counts the steps
    with the limit active."""
    free = Rig(short_scenario(None, 0.5))
    while not free.done:
        free.advance(free.hover_input + [0.5, 0.0])
    assert free.one_call_samples == free.n_steps and free.stepped_samples == 0
    climb = Rig(short_scenario(None, 3.0))
    while not climb.done:
        climb.advance([100.0, 0.0])
    assert climb.one_call_samples > 0 and climb.stepped_samples > 0
    assert climb.one_call_samples + climb.stepped_samples == climb.n_steps
    ev = climb.plant.events
    assert ev.limit_steps > 0 and ev.limit_joints == {"y"}


def test_fine_states_are_converted_exactly_as_one_state_at_a_time() -> None:
    """The fine log's vectorized conversion gives the bytes of coords.state_from_mujoco, row by row,
    signed zeros, subnormals, overflow and non-finite rows included."""
    from uavrig import coords
    from uavrig.rig import _states

    rng = np.random.default_rng(3)
    special = np.array([0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 1e308, -1e308, np.inf, -np.inf, np.nan, 0.1])
    z = np.vstack([rng.choice(special, (3000, 8)), rng.standard_normal((1000, 8))])
    with np.errstate(over="ignore", invalid="ignore"):  # the overflowing and non-finite rows, on purpose
        got = _states(z, 4)
        want = np.array([coords.state_from_mujoco(r[:4], r[4:]) for r in z])
    assert got.tobytes() == want.tobytes()
