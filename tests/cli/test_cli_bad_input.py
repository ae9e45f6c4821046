"""Bad input to every command: one line on stderr, exit code 2, found before any heavy work; and the
CLI's other promises (the rig check of the model commands, warnings, folder names, units)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from uavrig.cli import main

# Modules that a bad-input error must not have loaded (each takes 0.3-3 s to import here):
# python-control, SciPy's signal package, Matplotlib, CasADi (no command here uses the NMPC), MuJoCo.
HEAVY = ("control", "scipy.signal", "matplotlib", "casadi", "mujoco")

SHORT = "duration: 2.0\nreference:\n  steps:\n    - {t: 0.0, x: 0.2, y: 0.1}\n"


def _bad_inputs(tmp: Path) -> list[tuple[list[str], str]]:
    latin1 = tmp / "latin1.yaml"
    latin1.write_bytes("name: caf\xe9\n".encode("latin-1") + SHORT.encode())
    blocker = tmp / "file"
    blocker.write_text("")
    huge = tmp / "huge.yaml"
    huge.write_text("l: 1e9\n")
    many = tmp / "many.yaml"  # three problems: one line naming the first, then "(and 2 more problems: ...)"
    many.write_text("duration: 2.0\nreference:\n  steps:\n    - {t: 0.0, x: a, y: 0.1}\nseed: -1\nparams: {m1: -1}\n")
    many_msg = "many.yaml: params: key 'm1' expected a positive value <= 50 (kg), got -1.0 (and 2 more problems: "
    sweep = tmp / "sweep.yaml"
    sweep.write_text("scenario: scenario1\ncontrollers: [{controller: lqr}]\ncolour: 1\nsampling: {method: nope}\n")
    experiment = tmp / "exp.yaml"
    experiment.write_text("data: d.csv\ncolour: red\nshape: x\n")
    return [
        (["sim", "nope", "--ctrl", "lqr"], "unknown scenario 'nope'"),
        (["sim", "scenario1", "--ctrl", "nope"], "unknown controller 'nope'"),
        (["sim", "scenario1", "--ctrl", "lqr", "--out", "/proc/run"], "/proc/run"),
        (["sim", "scenario1", "--ctrl", "lqr", "--out", str(blocker)], "exists and is not a folder"),
        (["sim", "scenario1", "--ctrl", "lqr", "--video", "/proc/v.mp4"], "cannot write the video"),
        (["sim", "scenario1", "--ctrl", "lqr", "--param", "m1=3"], "cannot hover"),
        (["sim", "scenario1", "--ctrl", "lqr", "--param", "mass=3"], "unknown key 'mass'"),
        (["sim", "scenario1", "--ctrl", "lqr", "--params", str(latin1)], "UTF-8"),
        (["sim", str(latin1), "--ctrl", "lqr"], "UTF-8"),
        (["check", "--set", "m1=3"], "cannot hover"),
        (["sim", "scenario1", "--ctrl", "lqr", "--param", "l=1e9"],
         "key 'l' expected a positive value <= 5 (m), got 1e+09"),
        (["check", "--params", str(huge)], "huge.yaml: key 'l' expected a positive value <= 5 (m), got 1e+09"),
        (["sim", "scenario1", "--ctrl", "lqr", "--param", "c_y=1e4"], "key 'c_y' expected a value >= 0 and <= 100"),
        (["check", "--params", str(latin1)], "UTF-8"),
        (["analyze", "--param", "m1=40"], "cannot hover"),
        (["analyze", "--plot", str(tmp / "p.xyz")], "not a supported file type"),
        (["analyze", "--plot", "/proc/p.png"], "cannot write the pole map"),
        (["analyze", "--ctrl", "nope"], "unknown controller 'nope'"),
        (["analyze", "--ctrl", "lqr", "--preset", "nope"], "no preset 'nope'"),
        (["sim-free", "--plot", "/proc/f.png"], "cannot write the figure"),
        (["export-model", "/proc/x.xml"], "cannot write the model file"),
        (["export-model", str(tmp / "x.txt")], "not a supported file type"),
        (["export-controller", "/proc/g.json", "--ctrl", "lqr"], "cannot write the controller file"),
        (["export-controller", str(tmp / "g.json"), "--ctrl", "nope"], "unknown controller 'nope'"),
        (["render", str(tmp / "missing"), "--video", str(tmp / "v.mp4")], "no such folder"),
        (["render", str(tmp / "missing"), "--video", "/proc/v.mp4"], "cannot write the video"),
        (["compare", "nope", "--ctrl", "lqr"], "unknown scenario 'nope'"),
        (["compare", "scenario1", "--ctrl", "lqr,nope", "--out", str(tmp / "c")], "unknown controller 'nope'"),
        (["compare", "scenario1", "--ctrl", "lqr", "--out", "/proc/c"], "/proc/c"),
        (["demo", "--out", "/proc/d"], "/proc/d"),
        (["sim", "scenario1", "--ctrl", "lqr", "--preset", "nope"], "no preset 'nope'"),
        (["export-c", "--ctrl", "lqr", "--preset", "nope", "--out", str(tmp / "lib")], "no preset 'nope'"),
        (["hil", "client", "--ctrl", "lqr", "--preset", "nope"], "no preset 'nope'"),
        (["sim", str(many), "--ctrl", "lqr"], many_msg),
        (["compare", str(many), "--ctrl", "lqr"], many_msg),
        (["hil", "serve", str(many)], many_msg),
        (["check", "--param", "m1=-1", "--param", "l=99"],
         "--param: key 'm1' expected a positive value <= 50 (kg), got -1.0 (and 1 more problem: key 'l' expected"),
        (["sweep", str(sweep), "--out", str(tmp / "sw")],
         "colour: unknown key (expected one of: scenario, controllers"),
        (["identify", str(experiment), "--fit", "c_phi"], "colour: unknown key (expected one of: data, name"),
    ]


def test_every_bad_input_is_one_line_exit_2_before_heavy_imports(tmp_path):
    """All cases in one process (fast): each is one 'uavrig: error:' line and exit 2, and none of them
    made the process import python-control, SciPy's signal package, Matplotlib or CasADi."""
    cases = _bad_inputs(tmp_path)
    code = textwrap.dedent(f"""
        import contextlib, io, json, sys
        from uavrig.cli import main
        out = []
        for argv in json.loads(sys.argv[1]):
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                rc = main(argv)
            out.append([argv, rc, err.getvalue()])
        print(json.dumps({{"runs": out, "heavy": [m for m in {HEAVY!r} if m in sys.modules]}}))
    """)
    argv_json = json.dumps([c[0] for c in cases])
    proc = subprocess.run([sys.executable, "-c", code, argv_json], capture_output=True, text=True, timeout=120,
                          check=False, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    for (argv, rc, err), (_, expected) in zip(data["runs"], cases, strict=True):
        assert rc == 2, (argv, rc, err)
        assert err.startswith("uavrig: error: ") and err.count("\n") == 1 and expected in err, (argv, err)
    assert data["heavy"] == [], data["heavy"]
    assert not (tmp_path / "out").exists()  # no command made its default output folder


def test_huge_size_refused_before_anything_runs(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", "nowhere", "--video", "v.mp4", "--size", "100000x100000"])
    assert exc.value.code == 2 and "size at most 7680x4320" in capsys.readouterr().err


def test_render_at_outside_the_run_is_refused(tmp_path, capsys, short_scenario):
    from uavrig import sim

    run_dir = sim.run(short_scenario(duration=2.0), "lqr").save(tmp_path / "run")
    png = tmp_path / "f.png"
    assert main(["render", str(run_dir), "--png", str(png), "--at", "99"]) == 2
    err = capsys.readouterr().err
    assert "--at 99: outside the run" in err and "0 to 2 s" in err and not png.exists()


SLOW = """\
import time

import numpy as np

from uavrig.controller import Controller, StepInfo


class Slow(Controller):
    name = "slow"

    def reset(self, reference):
        pass

    def step(self, t, y):
        time.sleep(0.015)  # 15 ms at Ts = 10 ms
        return np.array(self.design.u_e, dtype=float)

    def info(self):
        return StepInfo()
"""


def test_a_controller_slower_than_ts_is_warned_about(tmp_path, capsys):
    (tmp_path / "slow.py").write_text(SLOW)
    sc = tmp_path / "fast.yaml"
    sc.write_text("duration: 0.1\nTs: 0.01\nreference:\n  steps:\n    - {t: 0.0, x: 0.0, y: 0.0}\n")
    ctrl = f"{tmp_path / 'slow.py'}:Slow"
    assert main(["sim", str(sc), "--ctrl", ctrl, "--quiet", "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert "uavrig: warning: controller 'slow': median step time" in err and "Ts = 10 ms" in err


def test_overrides_name_the_default_output_folder():
    from types import SimpleNamespace

    from uavrig.cli.sim import default_out

    run = SimpleNamespace(meta={"scenario": "scenario1", "controller": "lqr", "preset": "design2"})
    plain = default_out(run, {"--set": {}, "--param": {}})
    a = default_out(run, {"--set": {"r": 0.5}, "--param": {}})
    b = default_out(run, {"--set": {"r": 0.6}, "--param": {}})
    c = default_out(run, {"--set": {"r": 0.5}, "--param": {"m1": 0.6}})
    assert plain == Path("out/scenario1-lqr-design2")
    assert a.name.startswith("scenario1-lqr-design2-r=0.5-")
    assert c.name.startswith("scenario1-lqr-design2-r=0.5_m1=0.6-")
    assert len({plain, a, b, c}) == 4 and a == default_out(run, {"--set": {"r": 0.5}})


def test_help_texts():
    import contextlib
    import io

    def help_of(*argv: str) -> str:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), pytest.raises(SystemExit):
            main([*argv, "--help"])
        return buf.getvalue()

    top = help_of()
    assert "``" not in top and "exit codes" in top
    assert "MJCF" in help_of("export-model").split("positional arguments")[0]
    for cmd in ("compare", "demo"):
        assert "--png" not in help_of(cmd if cmd == "demo" else "compare"), cmd
    assert "--camera" in help_of("sim") and "--antialias" in help_of("sim") and "--param" in help_of("sim")


@pytest.mark.parametrize(("ctrl", "overrides", "match"), [
    ("lqr", {"nosuch": 1}, "unknown setting"),  # a linear controller's declared settings (settings_class)
    ("nmpc", {"N": True}, "'N'"),
])
def test_a_bad_controller_setting_is_refused_before_the_design(monkeypatch, ctrl, overrides, match):
    # the declared settings are checked before the plant is built and the design made
    from uavrig import sim

    def no_design(*_a, **_k):
        raise AssertionError("the design was built before the settings were checked")

    monkeypatch.setattr(sim, "make_design", no_design)
    monkeypatch.setattr(sim, "make_rig", no_design)
    with pytest.raises(sim.ControllerSetupError, match=match):
        sim.run("scenario3", ctrl, overrides=overrides)
