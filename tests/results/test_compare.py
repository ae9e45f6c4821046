"""`uavrig compare` and the comparison module: real short runs, every file written, saved runs reused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from uavrig.cli import main
from uavrig.render.video import read_video
from uavrig.results.compare import metrics_markdown, saved_run_matches
from uavrig.results.run import RunResult

SHORT = {
    "name": "short3",
    "description": "scenario 3's diagonal step, 1.5 s (for tests)",
    "duration": 1.5,
    "initial_state": [0, 0, 0, 0, 0, 0, 0, 0],
    "reference": {"steps": [{"t": 0.0, "x": 0.5, "y": 0.5}]},
    "seed": 0,
    "controllers": {"pole-placement": {"preset": "poles1"}, "lqr": {"preset": "design2"}},
}


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> tuple[Path, Path, str]:
    tmp = tmp_path_factory.mktemp("compare")
    scenario = tmp / "short3.yaml"
    scenario.write_text(yaml.safe_dump(SHORT))
    out = tmp / "out"
    argv = [
        "compare", str(scenario), "--ctrl", "pole-placement,lqr", "--out", str(out),
        "--video", "--fps", "10", "--size", "192x96", "--no-progress",
    ]
    assert main(argv) == 0
    return scenario, out, " ".join(argv)


def test_compare_writes_all_files(compared):
    _, out, _ = compared
    for name in ("states.png", "inputs.png", "metrics.md", "metrics.json", ".mp4"):
        sep = "" if name.startswith(".") else "_"
        f = out / f"compare_short3{sep}{name}"
        assert f.is_file() and f.stat().st_size > 0, f
    for ctrl in ("pole-placement", "lqr"):
        run = RunResult.load(out / "runs" / f"short3_{ctrl}")
        assert run.meta["controller"] == ctrl and run.meta["scenario"] == "short3"
    table = json.loads((out / "compare_short3_metrics.json").read_text())
    assert set(table) == {"pole-placement / poles1", "lqr / design2"}
    md = (out / "compare_short3_metrics.md").read_text()
    assert "| pole-placement / poles1 |" in md and "| lqr / design2 |" in md


def test_compare_video_has_both_runs_in_sync(compared):
    _, out, _ = compared
    frames, _ = read_video(out / "compare_short3.mp4")
    # 1.5 s at 10 fps: 16 frames; both tiles in one 192x96 frame.
    assert frames.shape == (16, 96, 192, 3)


def test_a_changed_scenario_is_not_reused(compared, tmp_path):
    from uavrig.results.compare import expected_meta

    scenario, out, _ = compared
    folder = out / "runs" / "short3_lqr"
    assert saved_run_matches(folder, expected_meta(str(scenario), "lqr"))
    changed = tmp_path / "short3.yaml"
    changed.write_text(yaml.safe_dump({**SHORT, "duration": 1.0}))
    assert not saved_run_matches(folder, expected_meta(str(changed), "lqr"))
    assert not saved_run_matches(folder, expected_meta(str(scenario), "lqr", preset="design1"))


def test_markdown_table_shape(compared):
    _, out, _ = compared
    runs = [RunResult.load(out / "runs" / f"short3_{c}") for c in ("pole-placement", "lqr")]
    lines = [ln for ln in metrics_markdown(runs).splitlines() if ln.startswith("|")]
    assert len(lines) == 4  # header, rule, two rows
    from uavrig.results.tables import headers

    assert all(ln.count("|") == len(headers()) + 3 for ln in lines)
    assert np.isfinite(runs[1].metrics["peak_T"])


def test_compare_refuses_unknown_controller(tmp_path, capsys):
    assert main(["compare", "scenario3", "--ctrl", "no-such-ctrl", "--out", str(tmp_path)]) == 2
    assert "no-such-ctrl" in capsys.readouterr().err


@pytest.mark.slow
def test_demo_writes_everything(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--size", "320x240", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    for name in ("scenario3_nmpc.mp4", "scenario3_nmpc_states.png", "scenario3_nmpc_inputs.png",
                 "scenario3_nmpc_metrics.json", "compare_scenario3_states.png", "compare_scenario3_inputs.png",
                 "compare_scenario3_metrics.md", "compare_scenario3_metrics.json"):
        assert (out / name).is_file(), name
        assert str(out / name) in printed
    frames, _ = read_video(out / "scenario3_nmpc.mp4")
    assert frames.shape == (601, 240, 320, 3)  # 20 s at 30 fps
    assert "nmpc: reused saved run" in printed  # the comparison reuses the demo's NMPC run


def test_saved_run_of_a_file_controller_is_reused(tmp_path):
    """A ``file.py:Class`` run is saved under the class's name; the reuse check must name it the same."""
    from uavrig.results.compare import run_or_reuse

    spec = f"{(Path(__file__).parents[1] / 'toy_controller.py')}:TruthLQR"
    scenario = tmp_path / "short3.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "duration": 0.3}))
    folder = tmp_path / "runs" / "toy"
    first, reused = run_or_reuse(str(scenario), spec, folder)
    assert not reused and first.meta["controller"] == "truth-lqr"
    _, reused = run_or_reuse(str(scenario), spec, folder)
    assert reused


def test_compare_checks_every_controller_before_running(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["compare", "scenario3", "--ctrl", "lqr,no-such-ctrl", "--out", str(out)]) == 2
    assert "no-such-ctrl" in capsys.readouterr().err
    assert not (out / "runs").exists()  # lqr did not run first


def test_compare_unusable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["compare", "scenario3", "--ctrl", "lqr", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert "cannot write the output folder" in err and "Not a directory" in err and err.count("\n") == 1


def test_a_second_compare_reuses_the_runs_and_the_video(compared, capsys):
    _, out, argv = compared
    video = out / "compare_short3.mp4"
    before = video.stat().st_mtime_ns
    series = out / "runs" / "short3_lqr" / "series.npz"
    series_before = series.stat().st_mtime_ns
    assert main(argv.split()) == 0
    printed = capsys.readouterr().out
    assert "pole-placement: reused saved run" in printed and "(same scenario, settings, parameters and code)" in printed
    assert f"video: reused {video}" in printed and video.stat().st_mtime_ns == before
    assert series.stat().st_mtime_ns == series_before


def test_a_video_is_current_only_for_its_inputs(compared):
    from uavrig.render.frames import RenderSettings
    from uavrig.render.video import video_fingerprint, video_is_current

    _, out, _ = compared
    runs = [RunResult.load(out / "runs" / f"short3_{c}") for c in ("pole-placement", "lqr")]
    video = out / "compare_short3.mp4"
    same = video_fingerprint(runs, fps=10, size=(192, 96))
    assert video_is_current(video, same)
    smooth = RenderSettings(antialias=2)
    assert not video_is_current(video, video_fingerprint(runs, fps=10, size=(192, 96), settings=smooth))
    assert not video_is_current(video, video_fingerprint(runs[::-1], fps=10, size=(192, 96)))
    assert not video_is_current(video, video_fingerprint(runs, fps=12, size=(192, 96)))
    runs[0].meta.pop("fingerprint")
    assert video_fingerprint(runs, fps=10, size=(192, 96)) is None  # a run of unknown inputs: never reused


def test_an_edited_plugin_file_runs_again_with_its_new_code(tmp_path, capsys):
    plugin = tmp_path / "my_ctrl.py"
    plugin.write_text((Path(__file__).parents[1] / "toy_controller.py").read_text())
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "name": "tiny", "duration": 0.3}))
    argv = ["compare", str(scenario), "--ctrl", f"{plugin}:TruthLQR", "--out", str(tmp_path / "out"), "--no-progress"]
    assert main(argv) == 0
    first = json.loads(next((tmp_path / "out" / "runs").glob("tiny_*/metrics.json")).read_text())
    plugin.write_text(plugin.read_text().replace('"soft": {"q_pos": 10.0', '"soft": {"q_pos": 40.0'))
    capsys.readouterr()
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "reused" not in printed and "saved run there differs in:" in printed and "controller's code" in printed
    second = json.loads(next((tmp_path / "out" / "runs").glob("tiny_*/metrics.json")).read_text())
    assert second["peak_T"] != first["peak_T"]  # the edited gain ran, not the module loaded before


def test_a_replaced_seed_and_a_same_named_scenario_are_not_reused(tmp_path):

    from uavrig.results.compare import run_or_reuse
    from uavrig.scenario.schema import Scenario

    folder = tmp_path / "runs" / "mine_lqr"
    a = Scenario({"name": "mine", "duration": 0.2, "reference": {"steps": [{"t": 0.0, "x": 0.3, "y": 0.0}]}})
    _, reused = run_or_reuse(a, "lqr", folder)
    assert not reused
    assert run_or_reuse(a, "lqr", folder)[1]  # the same scenario object: reused
    assert not run_or_reuse(a, "lqr", folder, fresh=True)[1]  # --fresh
    assert not run_or_reuse(a.replace(seed=7), "lqr", folder)[1]
    b = a.replace(reference={"steps": [{"t": 0.0, "x": -0.3, "y": 0.0}]})
    res, reused = run_or_reuse(b, "lqr", folder)
    assert not reused and res.reference[-1, 0] == -0.3


def test_compare_set_goes_to_the_controllers_that_know_the_key(tmp_path, capsys):
    # one 0.3 s lqr run with --set: the setting reaches it (meta), and a saved run without it is not reused
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "name": "tiny", "duration": 0.3}))
    out = tmp_path / "out"
    base = ["compare", str(scenario), "--ctrl", "lqr", "--out", str(out), "--no-progress"]
    assert main([*base, "--set", "lqr.anti_windup=none"]) == 0
    meta = json.loads((out / "runs" / "tiny_lqr" / "meta.json").read_text())
    assert meta["settings"]["anti_windup"] == "none"
    assert 'Settings given (--set): lqr: anti_windup="none"' in (out / "compare_tiny_metrics.md").read_text()
    capsys.readouterr()
    assert main([*base, "--set", "anti_windup=none"]) == 0  # unprefixed, the same setting: reused
    assert "lqr: reused saved run" in capsys.readouterr().out


def test_compare_set_is_checked_for_every_controller_before_anything_runs(tmp_path, capsys, monkeypatch):
    from uavrig import sim

    def no_run(*_a, **_k):
        raise AssertionError("a controller ran before every --set was checked")

    monkeypatch.setattr(sim, "run", no_run)
    out = tmp_path / "out"
    base = ["compare", "scenario3", "--ctrl", "lqr,pole-placement", "--out", str(out)]
    cases = [
        (["--set", "pole-placement.anti_windup=sideways"],
         "controller 'pole-placement' (preset 'poles1', --set): pole-placement: setting 'anti_windup': expected"),
        (["--set", "lqr.nosuch=1"], "lqr: unknown setting(s) ['nosuch']"),
        (["--set", "nosuch=1"], "--set nosuch: no controller of --ctrl knows this setting (theirs: lqr: Q, "),
        (["--set", "m1=0.5"], "(m1 is a rig parameter: use --param m1=0.5)"),
        (["--set", "poles=[1]"], "pole-placement: setting 'poles'"),  # the key only pole placement knows
    ]
    for extra, expected in cases:
        assert main([*base, *extra]) == 2, extra
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and expected in err, (extra, err)
    assert not (out / "runs").exists()


def test_settings_per_controller_splits_by_prefix_and_by_known_key():
    from uavrig.cli.common import settings_per_controller
    from uavrig.registry import load_controller_class

    classes = {n: load_controller_class(n) for n in ("lqr", "pole-placement")}
    split = settings_per_controller({"anti_windup": "none", "lqr": {"Q": [1] * 10}, "poles": [0.5] * 10}, classes)
    assert split == {"lqr": {"anti_windup": "none", "Q": [1] * 10},
                     "pole-placement": {"anti_windup": "none", "poles": [0.5] * 10}}


def test_a_damaged_saved_run_is_run_again_saying_so(tmp_path):
    from uavrig.results.compare import run_or_reuse

    scenario = tmp_path / "short3.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "duration": 0.3}))
    folder = tmp_path / "runs" / "lqr"
    first, _ = run_or_reuse(str(scenario), "lqr", folder)
    series = folder / "series.npz"
    series.write_bytes(series.read_bytes()[: series.stat().st_size // 2])  # a truncated file (disk full, a crash)
    said: list[str] = []
    again, reused = run_or_reuse(str(scenario), "lqr", folder, log=said.append)
    assert not reused and any("damaged" in s and "running" in s for s in said), said
    assert not any("reused" in s for s in said), said
    assert again.equals(first, timing=False)
    assert run_or_reuse(str(scenario), "lqr", folder)[1]  # saved again whole: reused next time


def test_a_full_disk_in_compare_is_one_line(tmp_path, capsys, monkeypatch):
    import errno

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    scenario = tmp_path / "short3.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "duration": 0.3}))
    assert main(["compare", str(scenario), "--ctrl", "lqr", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrig: error: ") and "No space left on device" in err[0], err


def test_a_plugin_sibling_module_decides_reuse_by_its_code_not_its_comments(tmp_path, capsys):
    # docs/plugins.md: a plugin file imports a module beside it by name, with no PYTHONPATH
    (tmp_path / "my_gains.py").write_text("MOMENT_SCALE = 1.0\n")
    plugin = tmp_path / "my_plugin.py"
    plugin.write_text('"""LQR with a scaled moment."""\nfrom my_gains import MOMENT_SCALE\n\n'
                      "from uavrig.controllers.lqr import LQRController\n\n\n"
                      "class Scaled(LQRController):\n    def step(self, t, y):\n"
                      "        return super().step(t, y) * [1.0, MOMENT_SCALE]\n")
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "name": "tiny", "duration": 0.5}))
    argv = ["compare", str(scenario), "--ctrl", f"{plugin}:Scaled", "--out", str(tmp_path / "out"), "--no-progress"]
    assert main(argv) == 0
    first = json.loads(next((tmp_path / "out" / "runs").glob("tiny_*/metrics.json")).read_text())
    (tmp_path / "my_gains.py").write_text("# the gains of the rig\nMOMENT_SCALE = 1.0  # unchanged\n")
    capsys.readouterr()
    assert main(argv) == 0
    assert "reused saved run" in capsys.readouterr().out  # a comment decides nothing
    (tmp_path / "my_gains.py").write_text("MOMENT_SCALE = 0.5\n")
    import sys

    for name in [n for n in sys.modules if n == "my_gains" or n.startswith("uavrig_user_my_plugin_")]:
        del sys.modules[name]  # this process imported the old module (a new `uavrig compare` would not)
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "reused" not in printed and f"controller's code ({tmp_path / 'my_gains.py'})" in printed, printed
    second = json.loads(next((tmp_path / "out" / "runs").glob("tiny_*/metrics.json")).read_text())
    assert second["peak_abs_M"] != first["peak_abs_M"]


def test_hover_thrust_and_commanded_lines_differ_in_the_inputs_legend(tmp_path):
    from uavrig import sim
    from uavrig.results.plots import plot_inputs
    from uavrig.scenario.schema import Scenario

    r = sim.run(Scenario.from_dict({**SHORT, "duration": 0.5}), "lqr")
    fig = plot_inputs(r)
    handles = {t.get_text(): h for ax in fig.axes if ax.get_legend() for t, h in
               zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles, strict=True)}
    hover, cmd = handles["hover thrust"], handles["commanded (before clipping)"]
    # both were thin dotted lines: now the command is dotted and the hover thrust dash-dotted
    assert cmd.get_linestyle() == ":" and hover.get_linestyle() == "-."
