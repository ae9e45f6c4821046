"""The pieces the command modules share (uavrig.cli.common, uavrig.progress) and the rig options."""

from __future__ import annotations

import ast
import io
import subprocess
import sys
from pathlib import Path

import pytest

from uavrig.cli import main
from uavrig.cli.common import CLIError, parse_assignments, rig_parameter_hint, scenario_with_rig
from uavrig.progress import Progress

PKG = Path(__file__).resolve().parents[2] / "uavrig"


def _uavrig_imports(module: Path) -> set[str]:
    """Every uavrig module a file imports (at any depth of the file: top level or inside functions)."""
    names = set()
    for node in ast.walk(ast.parse(module.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("uavrig"):
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.startswith("uavrig"))
    return names


def test_command_modules_do_not_import_each_other():
    commands = {"uavrig.cli.sim", "uavrig.cli.render", "uavrig.cli.model"}
    for name in commands:
        imported = _uavrig_imports(PKG / f"{name.split('.', 1)[1].replace('.', '/')}.py")
        assert not imported & (commands - {name}), (name, imported & commands)
        assert "uavrig.cli.app" not in imported  # the shared pieces come from uavrig.cli.common
    assert not _uavrig_imports(PKG / "cli" / "common.py") & (commands | {"uavrig.cli.app"})


def test_one_key_value_parser():
    assert parse_assignments(["r=1e-3", "Q=[1, 2]", "a.b=x", "n=3", "flag=true"]) == {
        "r": 1e-3, "Q": [1, 2], "a": {"b": "x"}, "n": 3, "flag": True}
    with pytest.raises(CLIError, match="--param expects KEY=VALUE"):
        parse_assignments(["m1"], "--param")


def test_rig_parameter_hint():
    assert rig_parameter_hint({"m1": 0.6, "r": 1.0}) == "m1 is a rig parameter: use --param m1=0.6"
    assert rig_parameter_hint({"r": 1.0}) == ""


def test_rig_options_change_the_scenario_and_are_checked_like_a_file(tmp_path):
    import argparse

    from uavrig.scenario.schema import load_scenario

    sc = load_scenario("scenario1")
    f = tmp_path / "p.yaml"
    f.write_text("m1: 0.5\nl: 0.6\n")
    args = argparse.Namespace(params=str(f), rig_items=[("--param", "m1=0.4")])
    new = scenario_with_rig(sc, args)
    assert (new.params.m1, new.params.l) == (0.4, 0.6) and new.source == sc.source
    assert new.raw["params"]["m1"] == 0.4  # what decides a saved run's reuse sees it
    with pytest.raises(CLIError, match="thrust_max: expected more than the hover thrust"):
        scenario_with_rig(sc, argparse.Namespace(params=None, rig_items=[("--param", "m1=3")]))


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "uavrig.cli", *argv], capture_output=True, text=True,
                          timeout=60, check=False)


def test_set_with_a_rig_parameter_says_to_use_param(capsys):
    assert main(["sim", "scenario1", "--ctrl", "lqr", "--set", "m1=0.6", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.rstrip().endswith("(m1 is a rig parameter: use --param m1=0.6)"), err


def test_huge_video_size_is_refused_when_parsing():
    proc = _cli("sim", "scenario1", "--ctrl", "lqr", "--video", "v.mp4", "--size", "100000x100000")
    assert proc.returncode == 2 and "size at most 7680x4320" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_progress_draws_only_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    quiet = io.StringIO()
    with Progress(10, "job", stream=quiet) as bar:
        bar.update(5)
    assert quiet.getvalue() == "" and bar.done == 5
    tty = Tty()
    with Progress(10, "job", unit="step", stream=tty) as bar:
        bar.update(10, t="0.50 s")
    assert "job" in tty.getvalue() and "10/10" in tty.getvalue()
    off = Tty()
    with Progress(10, "job", stream=off, enabled=False) as bar:
        bar.update(3)
    assert off.getvalue() == ""


def test_one_metric_table_formatter():
    from uavrig.results import tables

    m = {"final_error": {"x": 0.00142, "y": None}, "rise_time": {"x": 0.46, "y": 0.5}, "peak_T": 21.74,
         "saturated_fraction": 0.024, "diverged": False}
    md = tables.markdown_table([(["lqr / design2", tables.status(m)], m)], ["run", "status"], pair_axes=True)
    head, rule, row = md.strip().splitlines()
    assert "final error x / y [mm]" in head and "| lqr / design2 | complete | 0.46 / 0.50 |" in row
    assert "| 1.42 / - |" in row and "| 21.7 |" in row and "| 2.4 |" in row  # m -> mm, fraction -> %
    assert head.count("|") == rule.count("|") == row.count("|")
    assert tables.status({"diverged": True}) == "diverged"
