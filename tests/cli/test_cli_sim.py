"""``uavrig sim`` and ``uavrig list`` as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from toy_controller import plugin_example

from uavrig.cli import CLIError, main
from uavrig.cli.sim import parse_settings

TOY = (Path(__file__).parents[1] / "toy_controller.py")
SHORT = "duration: 2.0\nreference:\n  steps:\n    - {t: 0.0, x: 0.2, y: 0.1}\n"


@pytest.fixture
def short(tmp_path: Path) -> Path:
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return p


def test_plugin_from_the_docs_runs_through_ctrl_file_class(tmp_path: Path) -> None:
    """The example of docs/plugins.md, extracted verbatim, run as a user would, from another folder."""
    example = plugin_example(tmp_path)
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "uavrig.cli", "sim", "scenario1", "--ctrl", f"{example.name}:PDHover",
         "--preset", "brisk", "--json", "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    m = json.loads(proc.stdout)
    for key in ("scenario", "controller", "preset", "final_error", "settling_time", "max_abs_phi", "peak_T",
                "peak_abs_M", "saturated_fraction", "diverged"):
        assert key in m
    assert m["controller"] == "pd-hover" and m["preset"] == "brisk" and m["diverged"] is False
    assert m["final_error"]["x"] < 5e-3  # the docs promise it settles scenarios 1-3
    assert {"series.npz", "metrics.json", "meta.json"} <= {p.name for p in out.iterdir()}


def test_sim_json_set_and_plot(tmp_path: Path, short: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    rc = main(["sim", str(short), "--ctrl", f"{TOY}:TruthLQR", "--set", "r=0.5", "--json", "--plot",
               "--out", str(out)])
    assert rc == 0
    m = json.loads(capsys.readouterr().out)
    assert m["out"] == str(out) and m["iterations"]["max"] == 2.0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["settings"]["r"] == 0.5 and meta["preset"] == "soft"
    assert (out / "states.png").stat().st_size > 10_000 and (out / "inputs.png").stat().st_size > 10_000


def test_sim_human_table_and_default_out(tmp_path: Path, short: Path, capsys: pytest.CaptureFixture[str],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["sim", str(short), "--ctrl", f"{TOY}:TruthLQR", "--preset", "firm"]) == 0
    text = capsys.readouterr().out
    assert "settling time (2 %)" in text and "truth-lqr / firm" in text
    assert (tmp_path / "out" / "short-truth-lqr-firm" / "metrics.json").is_file()


def test_divergence_exits_non_zero(tmp_path: Path, short: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["sim", str(short), "--ctrl", f"{TOY}:Broken", "--json", "--out", str(tmp_path / "b")])
    captured = capsys.readouterr()
    assert rc == 1 and json.loads(captured.out)["diverged"] is True
    assert "diverged" in captured.err


def test_user_errors_exit_2(short: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", str(short), "--ctrl", "pid"]) == 2
    assert "unknown controller 'pid'; registered controllers:" in capsys.readouterr().err
    assert main(["sim", "nope", "--ctrl", "lqr"]) == 2
    assert "unknown scenario 'nope'" in capsys.readouterr().err
    assert main(["sim", str(short), "--ctrl", f"{TOY}:TruthLQR", "--preset", "hard"]) == 2
    assert "no preset 'hard'; presets: soft, firm" in capsys.readouterr().err
    assert main(["sim", str(short), "--ctrl", f"{TOY}:TruthLQR", "--set", "gain=3"]) == 2
    assert "controller 'truth-lqr' (preset 'soft', --set): unknown setting(s) ['gain']" \
        in capsys.readouterr().err
    assert main(["sim", str(short), "--ctrl", "lqr", "--set", "Q=[1, 2"]) == 2
    err = capsys.readouterr().err
    assert "--set Q: the value '[1, 2' is not valid YAML (line 1" in err and err.count("\n") == 1  # one line
    # a design that fails inside the library (slycot's multi-line error) is one line too, naming the controller
    assert main(["sim", str(short), "--ctrl", "lqr", "--set", "Q=0"]) == 2
    err = capsys.readouterr().err
    assert "controller 'lqr' (preset 'design2', --set): lqr: Riccati equation has no stabilising" in err
    assert err.count("\n") == 1


WRONG_SHAPE = """\
import numpy as np
from uavrig.controller import Controller


class ThreeInputs(Controller):
    name = "three"

    def reset(self, reference):
        pass

    def step(self, t, y):
        return np.zeros(3)
"""


def test_a_controller_breaking_the_interface_is_a_one_line_error(tmp_path: Path, short: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "three.py").write_text(WRONG_SHAPE)
    out = tmp_path / "run"
    ctrl = f"{tmp_path / 'three.py'}:ThreeInputs"
    assert main(["sim", str(short), "--ctrl", ctrl, "--quiet", "--out", str(out)]) == 3
    err = capsys.readouterr().err.splitlines()
    # one error line, then the traceback; the partial run (no sample) is saved
    assert err[0] == ("uavrig: error: controller 'three' raised ControllerContractError in step() at t = 0.000 s: "
                       "controller 'three': step() returned an input of shape (3,), expected (2,) [T, M] "
                       f"(saved the partial run in {out})")
    assert err[1] == "Traceback (most recent call last):" and (out / "meta.json").is_file()


def test_bad_settings_from_the_scenario_name_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "set.yaml"
    p.write_text(SHORT + "controllers: {lqr: {settings: {Qx: 1}}}\n")
    assert main(["sim", str(p), "--ctrl", "lqr"]) == 2
    err = capsys.readouterr().err
    assert "controller 'lqr' (preset 'design2', " in err
    assert "set.yaml: controllers.lqr.settings): lqr: unknown setting(s) ['Qx']" in err


def test_out_that_is_a_file_is_refused_before_the_run(tmp_path: Path, short: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "taken").write_text("")
    assert main(["sim", str(short), "--ctrl", "lqr", "--out", str(tmp_path / "taken"), "--quiet"]) == 2
    assert "taken: exists and is not a folder" in capsys.readouterr().err


def test_unknown_preset_from_the_scenario_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "pre.yaml"
    p.write_text(SHORT + "controllers: {lqr: {preset: design9}}\n")
    assert main(["sim", str(p), "--ctrl", "lqr"]) == 2
    assert "pre.yaml: controllers.lqr.preset: controller 'lqr' has no preset 'design9'" in capsys.readouterr().err


def test_video_without_the_module_is_a_clear_error(tmp_path: Path, short: Path, monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "uavrig.render.video", None)  # import now fails as for a missing module
    rc = main(["sim", str(short), "--ctrl", f"{TOY}:TruthLQR", "--video", str(tmp_path / "v.mp4"),
               "--out", str(tmp_path / "v"), "--quiet"])
    assert rc == 2 and "video rendering is not available" in capsys.readouterr().err


def test_parse_settings() -> None:
    assert parse_settings(["r=0.5", "Q=[1, 2]", "solver.max_iter=3", "solver.name=hpipm"]) == {
        "r": 0.5, "Q": [1, 2], "solver": {"max_iter": 3, "name": "hpipm"}}
    with pytest.raises(CLIError, match="expects KEY=VALUE"):
        parse_settings(["r"])


def test_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    names = {c["name"]: c for c in data["controllers"]}
    assert {"lqr", "pole-placement", "nmpc"} <= set(names)
    assert {s["name"] for s in data["scenarios"]} >= {"scenario1", "scenario2", "scenario3", "swing", "heavy"}
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    assert "scenario3" in text and "presets:" in text


def test_a_safety_trip_is_exit_code_5_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the lab rig's supervisor takes over once when the LQR has no anti-windup (docs/lab.md): the run
    # completes (every sample ran), but a script must not read it as a success
    code = main(["sim", "lab", "--ctrl", "lqr", "--preset", "design2", "--set", "anti_windup=none", "--json",
                 "--out", str(tmp_path / "run")])
    cap = capsys.readouterr()
    m = json.loads(cap.out)
    assert m["safety_trips"] == 1 and m["end_reason"] == "completed"
    assert code == 5
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("uavrig: the travel-safety supervisor took over 1 time(s), first at t = ")
    assert str(tmp_path / "run") in lines[0]


@pytest.mark.parametrize("command", [["sim", "scenario1", "--ctrl", "lqr"], ["compare", "scenario1", "--ctrl", "lqr"],
                                     ["sweep", "robust-load", "--samples", "1"], ["demo"],
                                     ["hil", "serve", "scenario1"], ["export-c", "--ctrl", "lqr"],
                                     ["experiment", "pendulum-decay"]])
def test_an_empty_out_is_refused_before_any_work(command: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    # `--out ""` would write into the current folder (or the default one) without a word
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main([*command, "--out", ""])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--out" in err and "empty" in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("setting", ["N=100000", "substeps=100000"])
def test_an_nmpc_size_that_would_build_for_minutes_is_refused(setting: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "scenario3", "--ctrl", "nmpc", "--set", setting]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and setting.split("=")[0] in err and "<=" in err, err
