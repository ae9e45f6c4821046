"""Numbers in exponent form are numbers in every YAML the project reads; a non-UTF-8 experiment file
is one line and exit 2."""

from __future__ import annotations

from uavrig.cli import main
from uavrig.params import Params
from uavrig.scenario.schema import Scenario
from uavrig.validate import load_yaml


def test_exponent_form_is_a_number():
    data = load_yaml("duration: 2e1\nreference:\n  steps:\n    - {t: 0, x: 5e-1, y: 0}\nparams: {m1: 3E-1}\n")
    sc = Scenario.from_dict(data, source="exp.yaml")
    assert sc.duration == 20.0 and sc.params.m1 == 0.3 and sc.reference(1.0)[0] == 0.5
    assert load_yaml("a: '2e1'\nb: 1e\n") == {"a": "2e1", "b": "1e"}  # quoted or malformed: still text


def test_params_file_in_exponent_form(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("m1: 3e-1\nc_phi: 1.3E-2\n")
    p = Params.from_yaml(f)
    assert p.m1 == 0.3 and p.c_phi == 0.013


def test_identify_refuses_a_non_utf8_experiment_file(tmp_path, capsys):
    f = tmp_path / "exp.yaml"
    f.write_bytes(b"\xff\xfename: x\n")
    assert main(["identify", str(f), "--fit", "c_phi"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a UTF-8 text file" in err[0]


def test_every_yaml_file_refuses_non_utf8_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"\xff\xfe: x\n")
    for argv in (["sim", str(bad), "--ctrl", "lqr"], ["check", "--params", str(bad)],
                 ["sweep", str(bad), "--out", str(tmp_path / "s")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "not a UTF-8 text file" in err[0], (argv, err)
