"""CLI behaviour on bad input that spans several commands."""

import os
import sys

import pytest

from uavrig.cli import main

TYPO_SCENARIO = """\
name: typo
duration: 1
reference:
  steps:
    - {t: 0, x: 0.1, y: 0.0}
controllers:
  lqrr: {preset: design1}
"""


def test_unknown_controller_key_in_a_scenario_is_warned_about(tmp_path, capsys):
    f = tmp_path / "typo.yaml"
    f.write_text(TYPO_SCENARIO)
    assert main(["sim", str(f), "--ctrl", "lqr", "--quiet", "--out", str(tmp_path / "run")]) == 0
    err = capsys.readouterr().err
    assert f"{f}: controllers.lqrr: no controller of that name is registered" in err


def test_unwritable_video_path_fails_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = tmp_path / "run"
    assert main(["sim", "scenario1", "--ctrl", "lqr", "--out", str(out), "--video", str(blocker / "v.mp4")]) == 2
    assert "cannot write the video" in capsys.readouterr().err
    assert not out.exists()  # nothing was simulated or saved


def test_closed_stdout_pipe_is_not_a_traceback(monkeypatch):
    """`uavrig analyze --json | head -c 10`: the reader leaves, the command stops quietly with 141."""
    r, w = os.pipe()
    os.close(r)  # nobody reads: the first write fails with EPIPE
    broken = os.fdopen(w, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", broken)
    try:
        assert main(["analyze", "--json"]) == 141
    finally:
        monkeypatch.undo()
        try:
            broken.close()
        except BrokenPipeError:
            pass


def test_python_m_uavrig_cli_reports_user_errors_like_the_command():
    """`python -m uavrig.cli` (used by the tests and scripts): a user error is one line and exit 2, no traceback."""
    import subprocess

    proc = subprocess.run([sys.executable, "-m", "uavrig.cli", "sim", "nope", "--ctrl", "lqr"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2 and proc.stderr.startswith("uavrig: error: unknown scenario 'nope'"), proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("argv", [
    ["sim", "scenario3"],                                  # a required flag missing
    ["sim", "scenario3", "--ctrl", "lqr", "--fps", "-5"],  # a bad value for a typed flag
    ["sim", "scenario3", "--ctrl", "lqr", "--shaping", "nope"],
    ["sim", "scenario3", "--ctrl", "lqr", "--bogus"],      # an unknown flag
    ["hil", "serve", "scenario3", "--port", "abc"],
    ["sweep", "robust-load", "--out", "out/x", "--workers", "0"],  # the sweep command's own parser
    ["sweep", "report"],
    ["no-such-command"],
])
def test_usage_errors_are_one_line_with_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrig: error: ") and "--help" in err[0], err


@pytest.mark.parametrize(("argv", "want"), [
    (["sim", "scenario3", "--ctrl", "lqr", "--bogus", "1"],
     "uavrig: error: sim: unrecognized arguments: --bogus 1 (see uavrig sim --help)"),
    (["hil", "client", "--ctrl", "lqr", "--param", "m1=3"],
     "uavrig: error: hil client: unrecognized arguments: --param m1=3 (see uavrig hil client --help)"),
    (["--bogus"], "uavrig: error: unrecognized arguments: --bogus (see uavrig --help)"),
])
def test_an_unrecognized_argument_is_named_by_its_own_command(argv, want, capsys):
    """argparse reports a subcommand's unknown argument from the top-level parser; ours names the subcommand."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert capsys.readouterr().err.strip() == want
