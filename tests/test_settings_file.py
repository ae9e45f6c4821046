"""Settings files (--settings FILE, a sweep entry's settings: FILE): reading, checks, where they apply."""

from __future__ import annotations

import pytest
import yaml

from uavrig.cli import main
from uavrig.registry import SettingsFileError, load_settings_file, settings_file_text
from uavrig.sweep.spec import Sweep, SweepError

SWEEP = {
    "scenario": "scenario3",
    "set": {"duration": 1.0},
    "controllers": [{"controller": "lqr", "preset": "design2"}, {"controller": "pole-placement"}],
    "uncertain": {"params.m1": {"dist": "uniform", "low": 0.2, "high": 0.5}},
    "sampling": {"samples": 2},
}


@pytest.fixture
def best(tmp_path):
    path = tmp_path / "best.yaml"
    path.write_text(settings_file_text("lqr", "design1", {"R": [0.02, 0.03]}, {"trial": 3}, comment="a test"))
    return path


def test_a_settings_file_reads_back_what_was_written(best):
    sf = load_settings_file(best, controller="lqr")
    assert (sf.controller, sf.preset, dict(sf.settings), dict(sf.info)) == ("lqr", "design1", {"R": [0.02, 0.03]},
                                                                            {"trial": 3})


@pytest.mark.parametrize(("text", "message"), [
    ("controller: lqr\npreset: design9\n", "preset: controller 'lqr' has no preset 'design9'"),
    ("controller: lqr\nsettings: [1, 2]\n", "settings: expected a mapping"),
    ("controller: lqr\ngains: {}\n", "gains: unknown key"),
    ("preset: design1\n", "controller: missing required value"),
])
def test_bad_settings_files_are_one_line_naming_the_key(tmp_path, text, message):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(SettingsFileError, match=None) as info:
        load_settings_file(path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_sweep_entry_takes_a_settings_file_and_sweep_settings_relabels_the_controllers_entries(tmp_path, best):
    data = {**SWEEP, "controllers": [{"controller": "lqr", "settings": "best.yaml"}, {"controller": "pole-placement"}]}
    sw = Sweep.from_dict(data, folder=tmp_path)
    v = sw.controllers[0]
    assert (v.label, v.preset, dict(v.settings)) == ("lqr/best", "design1", {"R": [0.02, 0.03]})
    plain = Sweep.from_dict(SWEEP, folder=tmp_path)
    swapped = plain.with_settings_file(load_settings_file(best), "best")
    assert [c.label for c in swapped.controllers] == ["lqr/best", "pole-placement"]
    assert swapped.controllers[0].preset == "design1" and swapped.controllers[1] == plain.controllers[1]
    with pytest.raises(SweepError, match="which no controller entry"):
        Sweep.from_dict({**SWEEP, "controllers": [{"controller": "nmpc"}]}, folder=tmp_path).with_settings_file(
            load_settings_file(best), "best")
    with pytest.raises(SweepError, match=r"controllers\[0\]\.settings: .*not for 'pole-placement'"):
        Sweep.from_dict({**SWEEP, "controllers": [{"controller": "pole-placement", "settings": "best.yaml"}]},
                        folder=tmp_path)


def test_commands_refuse_a_file_for_another_controller_before_any_work(tmp_path, best, capsys):
    for argv in (["sim", "scenario3", "--ctrl", "pole-placement"], ["analyze", "--ctrl", "pole-placement"],
                 ["export-c", "--ctrl", "pole-placement", "--out", str(tmp_path / "c")],
                 ["compare", "scenario3", "--ctrl", "pole-placement,nmpc"]):
        assert main([*argv, "--settings", str(best)]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "'lqr'" in err, (argv, err)
    assert not (tmp_path / "c").exists()


def test_analyze_designs_the_settings_file(best, capsys):
    assert main(["analyze", "--ctrl", "lqr", "--settings", str(best), "--json"]) == 0
    with_file = yaml.safe_load(capsys.readouterr().out)
    assert main(["analyze", "--ctrl", "lqr", "--preset", "design1", "--json"]) == 0
    plain = yaml.safe_load(capsys.readouterr().out)
    assert with_file["controller"] == "lqr / design1" and with_file["poles"] != plain["poles"]


def test_sim_says_which_settings_it_took_over_the_preset(tmp_path, best, capsys):
    short = tmp_path / "short.yaml"
    short.write_text(yaml.safe_dump({"duration": 0.5, "reference": {"steps": [{"t": 0.0, "x": 0.1, "y": 0.05}]}}))
    argv = ["sim", str(short), "--ctrl", "lqr", "--out", str(tmp_path / "run")]
    assert main([*argv, "--settings", str(best), "--set", "Q=[1,2,3,4,5,6,7,8,9,10]"]) == 0
    line = [s for s in capsys.readouterr().out.splitlines() if "settings over the preset" in s]
    assert line == [f"  settings over the preset (--settings {best} and --set; exact in meta.json): "
                    "R=[0.02,0.03], Q=[1,2,3,4,5,6,7,8,9,10]"]
    assert main(["sim", str(short), "--ctrl", "lqr", "--out", str(tmp_path / "plain")]) == 0
    assert "settings over the preset" not in capsys.readouterr().out


def test_a_bad_value_in_a_settings_file_names_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: lqr\npreset: robust\nsettings: {R: [1, -2]}\n")
    assert main(["sim", "scenario3", "--ctrl", "lqr", "--settings", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert f"(preset 'robust', --settings {bad}): lqr: setting 'R'" in err and err.count("\n") == 1
