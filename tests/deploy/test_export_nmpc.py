"""The NMPC's C library (`uavrig export-c --ctrl nmpc`): it builds clean at -Wall -Wextra, its
example replays the Python NMPC's inputs, and its HIL client runs lockstep against `uavrig hil
serve` with the Python NMPC's inputs on scenario 3 and `lab`."""

from __future__ import annotations

import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from uavrig import sim
from uavrig.cli import main
from uavrig.hil.client import HeldReference, run_client
from uavrig.hil.server import ServeOptions, serve
from uavrig.registry import build_controller
from uavrig.scenario.schema import Scenario, load_scenario

CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler: the exported NMPC library cannot be built here")

#: The bound on |u_C - u_Python|: the library runs the functions the Python NMPC compiles, generated
#: by the same CasADi and compiled with the same flags as its cache (-O3 -march=native -fPIC), and
#: HPIPM's C API on the same data as the direct path; the measured difference is 0 on this machine.
#: 1e-9 N (the issue's bound) stays for a compiler that contracts another multiply-add.
TOL_N = 1e-9


def shortened(name: str, duration: float) -> Scenario:
    sc = load_scenario(name)
    return Scenario.from_dict({**sc.raw, "duration": duration, "name": sc.name}, source=f"{name}, {duration} s")


def build(out: Path, *args: str) -> Path:
    """Export the NMPC into ``out`` and build it; the build must not warn."""
    assert main(["export-c", "--ctrl", "nmpc", *args, "--out", str(out)]) == 0
    r = subprocess.run(["make", "-C", str(out), f"CC={CC}"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr.lower(), r.stderr  # -Wall -Wextra -pedantic clean
    return out


def python_inputs(sc: Scenario, y: np.ndarray, ref: np.ndarray, overrides: dict | None = None,
                  preset: str | None = None) -> np.ndarray:
    """The Python NMPC's inputs on the measurements y with the reference held (as the HIL client does)."""
    _, cls, _, preset, settings = sim.resolve(sc, "nmpc", preset=preset, overrides=overrides)
    ctrl = build_controller(cls, sim.make_design(sc), preset=preset, settings=settings)
    held = HeldReference()
    ctrl.reset(held)
    out = []
    for k in range(len(y)):
        held.value = ref[k].copy()
        out.append(np.asarray(ctrl.step(k * sc.Ts, y[k]), float))
    ctrl.close()
    return np.array(out)


def replay(lib: Path, sc: Scenario, overrides: dict | None = None,
           preset: str | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """The example on a closed-loop run's samples: (its output (K, 5), the Python NMPC's inputs, its stderr)."""
    run = sim.run(sc, "nmpc", preset=preset, overrides=overrides)
    lines = "\n".join(" ".join(repr(float(v)) for v in (*r, *y)) for r, y in zip(run.reference, run.y, strict=True))
    r = subprocess.run([str(lib / "example")], input=lines + "\n", capture_output=True, text=True, check=True)
    return (np.loadtxt(r.stdout.splitlines(), ndmin=2), python_inputs(sc, run.y, run.reference, overrides, preset),
            r.stderr)


@needs_cc
def test_exported_nmpc_builds_clean_and_replays_the_python_nmpc(tmp_path):
    lib = build(tmp_path / "nmpc")
    assert {"uavrig_nmpc.h", "uavrig_nmpc_data.h", "uavrig_nmpc_fns.c", "nmpc.json"} <= {p.name for p in lib.iterdir()}
    c, py, err = replay(lib, shortened("scenario3", 5.0))
    assert c.shape == (100, 5) and np.all(c[:, 2] == 0)  # every step OK (no fallback)
    np.testing.assert_allclose(c[:, :2], py, rtol=0, atol=TOL_N)
    assert "static_bytes" in err and "workspace_bytes" in err
    assert_malformed_lines_are_named(lib / "example")


def assert_malformed_lines_are_named(example: Path) -> None:
    """A replay never stops early in silence: a malformed line is one message naming it, exit 2."""
    good = "0.1 0.05 0 0 0 0"
    for bad, what in (("0.1 0.05 0 0 0", "got \"0.1 0.05 0 0 0\""), ("0.1 0.05 0 0 0 0 7", "7"),
                      ("0.1 0.05 0 nan 0 0", "nan"), ("0.1 0.05 0 x 0 0", "x"), ("9" * 2000, "longer than"),
                      ("0.1-0.05 0 0 0 0", "0.1-0.05"), ("0.1 0.05 0 0\x00 0 0", "NUL"),
                      ("0.1 0.05 \x1b[31m 0 0 0", "?[31m")):
        r = subprocess.run([str(example)], input=f"# replay{'-' * 3000}\n{good}\n\n{bad}\n{good}\n",
                           capture_output=True, text=True, check=False)  # a comment of any length is skipped
        assert r.returncode == 2, (bad, r.returncode, r.stderr)
        assert r.stderr.startswith("example: line 4: ") and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert what in r.stderr and len(r.stdout.splitlines()) == 1, (r.stderr, r.stdout)  # the one sample before
        assert "\x1b" not in r.stderr  # control characters are not echoed


@pytest.mark.slow  # a build per set-up: 10-20 s each
@needs_cc
@pytest.mark.parametrize("overrides", [
    {"input_set": "motors"},  # the motor polytope, its mixer in the generated code and the first sample's
    {"parametric": False},  # the rig parameters folded into the code (no parameter vector)
    {"N": 8, "sqp_iterations": 3, "qp_options": {"mode": "speed", "warm_start": 1}},
])
def test_exported_nmpc_set_ups_replay_the_python_nmpc(tmp_path, overrides):
    import json

    args = [a for k, v in overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    lib = build(tmp_path / "nmpc", *args)
    c, py, _ = replay(lib, shortened("scenario3", 10.0), overrides)
    np.testing.assert_allclose(c[:, :2], py, rtol=0, atol=TOL_N)


@pytest.mark.slow  # a build per set-up: 10-20 s each
@needs_cc
@pytest.mark.parametrize(("name", "overrides"), [
    ("lab", {}),  # the robust preset as it is: lag, delays, offset-free, the rate penalty (HPIPM's S)
    ("scenario3", {"parametric": False, "sqp_iterations": 3}),  # rti_in without p, x_0 for the SQP iterations
    ("lab", {"offset_free": False, "rate_weight": [0, 0]}),  # the latency alone: no d, no S
], ids=["robust-lab", "robust-sqp-folded", "latency-only"])
def test_exported_robust_nmpc_replays_the_python_nmpc(tmp_path, name, overrides):
    import json

    args = [a for k, v in overrides.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    lib = build(tmp_path / "nmpc", "--preset", "robust", "--scenario", name, *args)
    info = json.loads((lib / "nmpc.json").read_text())
    assert info["additions"]["ocp_states"] > 8 and info["additions"]["ekf_states"] > 8
    c, py, _ = replay(lib, shortened(name, 10.0), overrides or None, preset="robust")
    assert c.shape == (200, 5) and np.all(c[:, 2] == 0)  # every step OK (no fallback)
    # the same functions and QPs as the Python NMPC's direct path, the bound as above
    np.testing.assert_allclose(c[:, :2], py, rtol=0, atol=TOL_N)


def test_export_nmpc_refuses_what_a_board_cannot_run(tmp_path, capsys):
    out = tmp_path / "n"
    assert main(["export-c", "--ctrl", "nmpc", "--set", "estimator=truth", "--out", str(out)]) == 2
    assert "estimator 'truth'" in capsys.readouterr().err
    assert main(["export-c", "--ctrl", "nmpc", "--set", "N=0", "--out", str(out)]) == 2
    assert "'N'" in capsys.readouterr().err
    assert main(["export-c", "--ctrl", "nmpc", "--scenario", "lab", "--param", "m1=1", "--out", str(out)]) == 2
    assert "--scenario" in capsys.readouterr().err
    assert not out.exists()


def serve_against(sc: Scenario, client) -> tuple:
    """``serve`` in a thread on a free port, ``client(port)`` in this one: (the run, what the client returned)."""
    box: dict = {}
    ready = threading.Event()

    def listening(port: int) -> None:
        box["port"] = port
        ready.set()

    def target() -> None:
        try:
            box["result"] = serve(sc, ServeOptions(port=0), on_listening=listening, log=lambda line: None)[0]
        except BaseException as exc:  # noqa: BLE001 - re-raised below
            box["error"] = exc
            ready.set()

    th = threading.Thread(target=target, daemon=True)
    th.start()
    assert ready.wait(30)
    got = client(box["port"])
    th.join(300)
    if "error" in box:
        raise box["error"]
    return box["result"], got


@pytest.mark.slow  # two 400-sample lockstep runs and a build per scenario: 40-90 s
@needs_cc
@pytest.mark.parametrize(("name", "preset"), [("scenario3", None), ("lab", None), ("lab", "robust")])
def test_c_nmpc_hil_client_equals_the_python_nmpc_lockstep(tmp_path, name, preset):
    sc = shortened(name, 400 * load_scenario(name).Ts)  # 400 samples: the whole 20 s run
    lib = build(tmp_path / name, "--scenario", name, *(("--preset", preset) if preset else ()))
    py, _ = serve_against(sc, lambda port: run_client("nmpc", port=port, scenario=sc, preset=preset))
    c, proc = serve_against(sc, lambda port: subprocess.run([str(lib / "hil_client"), "127.0.0.1", str(port)],
                                                            capture_output=True, text=True, timeout=300, check=False))
    assert proc.returncode == 0, proc.stderr
    assert len(py.t) == len(c.t) == 400 and py.meta["end_reason"] == c.meta["end_reason"] == "completed"
    assert py.metrics["packets_lost"] == c.metrics["packets_lost"] == 0
    np.testing.assert_allclose(c.u_cmd, py.u_cmd, rtol=0, atol=TOL_N)
    np.testing.assert_allclose(c.x, py.x, rtol=0, atol=TOL_N)
    for key in ("settling_time", "final_error", "max_abs_phi", "overshoot", "state_bound_violations"):
        if key in py.metrics:
            assert c.metrics[key] == py.metrics[key], key
