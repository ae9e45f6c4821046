"""The exported C library, compiled with the system compiler, gives the Python controller's commands
on whole closed-loop runs with sensor noise (scenarios 1-3), to round-off in double."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from uavrig import sim
from uavrig.cli import main
from uavrig.coords import clip_motors
from uavrig.resources import scenarios_dir
from uavrig.scenario.schema import Scenario

CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")

NOISY = {"noise_std": {"x": 0.0005, "y": 0.0005, "theta": 0.002, "phi": 0.002}, "quantization": "encoders"}


def noisy(name: str) -> Scenario:
    data = yaml.safe_load((scenarios_dir() / f"{name}.yaml").read_text())
    return Scenario.from_dict({**data, "sensors": NOISY, "name": f"{name}-noisy"}, source=f"{name} + noise")


def build(tmp: Path, ctrl: str, preset: str, *, float_: bool = False, extra: tuple[str, ...] = ()) -> Path:
    out = tmp / f"{ctrl}-{preset}{'-f' if float_ else ''}"
    assert main(["export-c", "--ctrl", ctrl, "--preset", preset, "--out", str(out), *extra]) == 0
    cmd = ["make", "-s", "-C", str(out), f"CC={CC}"] + (["FLOAT=1"] if float_ else [])
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr, r.stderr  # -Wall -Wextra -pedantic clean
    return out


def replay(lib: Path, result) -> np.ndarray:
    """Run the compiled example on the run's references and measurements: (n, 5) T, M, T_l, T_r, saturated."""
    lines = "\n".join(" ".join(repr(float(v)) for v in (*r, *y)) for r, y in zip(result.reference, result.y,
                                                                                    strict=True))
    r = subprocess.run([str(lib / "example")], input=lines + "\n", capture_output=True, text=True, check=True)
    return np.loadtxt(r.stdout.splitlines(), ndmin=2)


@pytest.fixture(scope="module")
def libs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("c")
    return {"lqr": build(tmp, "lqr", "design2"), "pole-placement": build(tmp, "pole-placement", "poles1"),
            "lqr-float": build(tmp, "lqr", "design2", float_=True)}


@pytest.mark.parametrize("ctrl", ["lqr", "pole-placement"])
def test_c_library_reproduces_a_latency_design(tmp_path, ctrl):
    """The robust presets: the estimator with the motors' state and the commands in flight, in C, on a
    noisy rig with their latency: the Python controller's commands to round-off (1e-9 N, as above), and
    the float build of the same design builds clean."""
    lib = build(tmp_path, ctrl, "robust")
    assert "#define UAVRIG_CTRL_NP 2" in (lib / "uavrig_ctrl_dims.h").read_text()
    late = noisy("scenario3").replace(actuators={"motor_tau": 0.04},
                                      timing={"command_delay": 0.01, "measurement_delay": 0.01})
    result = sim.run(late, ctrl, preset="robust")
    c = replay(lib, result)
    np.testing.assert_allclose(c[:, :2], result.u_cmd, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(c[:, 4].astype(bool), result.saturated)
    build(tmp_path / "f", ctrl, "robust", float_=True)


@pytest.mark.parametrize(("scenario", "ctrl", "preset"), [
    ("scenario1", "lqr", "design2"), ("scenario2", "lqr", "design2"), ("scenario3", "lqr", "design2"),
    ("scenario3", "pole-placement", "poles1"),
])
def test_c_library_reproduces_the_python_controller(libs, scenario, ctrl, preset):
    result = sim.run(noisy(scenario), ctrl, preset=preset)
    assert result.complete and np.ptp(result.y[-50:, 0]) > 0  # the noise is on: the measurements move
    c = replay(libs[ctrl], result)
    assert c.shape == (len(result.t), 5)
    # the same operations in the same order in double: only summation order / FMA differ (round-off,
    # ~1e-13 N on commands of ~10 N); 1e-9 leaves four orders of margin
    np.testing.assert_allclose(c[:, :2], result.u_cmd, rtol=0, atol=1e-9)
    motors = np.array([clip_motors(u, result.params.a1, result.params.thrust_max)[0] for u in result.u_cmd])
    np.testing.assert_allclose(c[:, 2:4], motors, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(c[:, 4].astype(bool), result.saturated)
    if scenario == "scenario3":
        assert result.saturated.any()  # the clipping and anti-windup branches were exercised


def test_float_build_stays_close_to_double(libs):
    result = sim.run(noisy("scenario3"), "lqr", preset="design2")
    d, f = replay(libs["lqr"], result), replay(libs["lqr-float"], result)
    err = np.abs(f[:, 2:4] - d[:, 2:4]).max()
    # float carries ~7 digits and the observer and integrator accumulate its round-off over 400
    # samples: measured 1e-5..1.4e-4 N on scenarios 1-3 (docs/deploy.md); 1e-3 N leaves a 7x margin.
    # Not zero: the float build really computes in float.
    assert 0 < err < 1e-3, err


def test_export_c_refuses_bad_settings(tmp_path, capsys):
    assert main(["export-c", "--ctrl", "lqr", "--set", "anti_windup=sometimes", "--out", str(tmp_path / "x")]) == 2
    assert "anti_windup" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_anti_windup_none_is_exported(libs, tmp_path):
    lib = build(tmp_path, "lqr", "design2", extra=("--set", "anti_windup=none"))
    result = sim.run("scenario3", "lqr", preset="design2", overrides={"anti_windup": "none"})
    c = replay(lib, result)
    np.testing.assert_allclose(c[:, :2], result.u_cmd, rtol=0, atol=1e-9)


def test_export_c_output_path_checked_before_work(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["export-c", "--ctrl", "lqr", "--out", str(tmp_path / "file")]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert main(["export-c", "--ctrl", "lqr", "--out", "/proc/uavrig-c"]) == 2
    assert capsys.readouterr().err.startswith("uavrig: error: cannot write")


def test_the_example_names_a_malformed_line(libs):
    from test_export_nmpc import assert_malformed_lines_are_named  # the same folder: one check of both examples

    assert_malformed_lines_are_named(libs["lqr"] / "example")


def test_c_library_reproduces_a_lag_only_design(tmp_path):
    """A motor lag and no delay: the latency law with no command in flight (UAVRIG_CTRL_NP 0)."""
    lib = build(tmp_path, "lqr", "design1", extra=("--set", "latency={motor_tau: 0.04}"))
    assert "#define UAVRIG_CTRL_NP 0" in (lib / "uavrig_ctrl_dims.h").read_text()
    lagging = noisy("scenario3").replace(actuators={"motor_tau": 0.04})
    result = sim.run(lagging, "lqr", preset="design1", overrides={"latency": {"motor_tau": 0.04}})
    np.testing.assert_allclose(replay(lib, result)[:, :2], result.u_cmd, rtol=0, atol=1e-9)  # round-off, as above
