"""The identification data format: every kind of bad CSV is refused with its line and column."""

import pytest

from uavrig.cli import main
from uavrig.identify.data import DataError, load_experiment, parse_locked, read_csv

GOOD = "t,phi,T,M\n0,0.4,0,0\n0.01,0.39,0,0\n0.02,0.38,0,0\n"


def write(tmp_path, text, name="d.csv"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_a_good_file_reads_with_its_columns(tmp_path):
    ds = read_csv(write(tmp_path, "# a comment line\n" + GOOD))
    assert ds.outputs == ["phi"] and ds.input_kind == "u" and len(ds) == 3
    assert ds.t.tolist() == [0.0, 0.01, 0.02] and ds.columns["phi"].tolist() == [0.4, 0.39, 0.38]


@pytest.mark.parametrize(("text", "message"), [
    ("t,phi\n0,0.1\n0.1,0.2\n0.1,0.3\n", "d.csv: line 4, column 't': t = 0.1 s repeats t = 0.1 s of line 3"),
    ("t,phi\n0,0.1\n0.2,0.2\n0.1,0.3\n", "d.csv: line 4, column 't': t = 0.1 s is before t = 0.2 s of line 3"),
    ("t,phi\n0,0.1\n0.1,nan\n0.2,0.3\n", "d.csv: line 3, column 'phi': nan (NaN or infinite values are refused)"),
    ("t,phi,speed\n0,0.1,1\n", "d.csv: line 1, column 'speed': unknown column"),
    ("t,phi\n0,0.1\n0.1,22.8\n", "d.csv: line 3, column 'phi': |phi| = 22.8 rad > 6.283 rad: degrees instead of "
                                 "radians?"),
    ("t,theta\n0,-7\n0.1,0\n", "d.csv: line 2, column 'theta': |theta| = 7 rad > 6.283 rad"),
    ("t,x\n0,150\n0.1,0\n", "d.csv: line 2, column 'x': |x| = 150 m > 10 m: millimetres instead of metres?"),
    ("t,phi\n0,0.1\n0.1,abc\n", "d.csv: line 3, column 'phi': not a number: 'abc'"),
    ("t,phi\n0,0.1\n0.1\n", "d.csv: line 3: 1 fields, the header has 2"),
    ("phi\n0.1\n0.2\n", "d.csv: line 1: no column 't'"),
    ("t,phi,phi\n0,1,1\n", "d.csv: line 1, column 'phi': column given twice"),
    ("t,phi,T\n0,0.1,1\n", "d.csv: line 1, column 'T': the input column 'T' needs 'M' too"),
    ("t,phi,T,M,T_l,T_r\n0,0.1,1,0,1,1\n", "d.csv: line 1: two inputs given (T/M and T_l/T_r)"),
    ("t,phi\n0,0.1\n", "d.csv: 1 data line(s); at least 2 samples are needed"),
    ("t,command\n0,40\n0.1,50\n", "d.csv: line 1, column 'command': a thrust-stand record needs 'thrust_N' too"),
    ("", "d.csv: empty file"),
])
def test_bad_csv_is_refused_with_line_and_column(tmp_path, text, message):
    with pytest.raises(DataError) as err:
        read_csv(write(tmp_path, text))
    assert str(err.value).startswith(str(tmp_path / message.split(":")[0]) + ":" + message.split(":", 1)[1]), err.value


def test_too_few_samples_for_the_parameters_is_refused_before_fitting(tmp_path, capsys):
    f = write(tmp_path, "t,phi\n" + "".join(f"{0.01 * k},{0.1 * (1 - 0.01 * k)}\n" for k in range(8)))
    assert main(["identify", str(f), "--locked", "x,y,theta", "--fit", "c_phi,l"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavrig: error: too few samples: 8 measured values for 4 unknowns"), err
    assert err.count("\n") == 1


def test_bad_csv_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    f = write(tmp_path, "t,phi\n0,0.1\n0.1,0.2\n0.1,0.3\n")
    assert main(["identify", str(f), "--locked", "x,y,theta", "--fit", "c_phi"]) == 2
    err = capsys.readouterr().err
    assert err == f"uavrig: error: {f}: line 4, column 't': t = 0.1 s repeats t = 0.1 s of line 3 (t must be " \
                  "strictly increasing)\n"


def test_locked_joints_parse_from_lists_mappings_and_flags():
    assert parse_locked(["x", "y"], "e") == {"x": 0.0, "y": 0.0}
    assert parse_locked({"theta": 0.3}, "e") == {"theta": 0.3}
    assert parse_locked("x,theta=0.25", "--locked") == {"x": 0.0, "theta": 0.25}
    with pytest.raises(DataError, match="--locked: unknown joint 'z'"):
        parse_locked("x,z", "--locked")
    with pytest.raises(DataError, match="every joint is locked"):
        parse_locked("x,y,theta,phi", "--locked")


def test_experiment_file_names_its_data_and_locks(tmp_path):
    write(tmp_path, "t,phi\n0,0.1\n0.1,0.2\n0.2,0.3\n")
    e = write(tmp_path, "name: decay\nlocked: [x, y, theta]\ninput: {T: 0, M: 0}\ndata: d.csv\n", "e.yaml")
    (ds,) = load_experiment(e)
    assert ds.locked == {"x": 0.0, "y": 0.0, "theta": 0.0} and ds.name == "decay"
    assert ds.columns["T"].tolist() == [0.0, 0.0, 0.0]
    bad = write(tmp_path, "data: d.csv\nlockd: [x]\n", "bad.yaml")
    with pytest.raises(DataError, match="bad.yaml: lockd: unknown key"):
        load_experiment(bad)


def test_experiment_list_gives_every_setting_its_unit(capsys):
    import json

    from uavrig.identify import lab

    assert main(["experiment", "--list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    for name, row in rows.items():
        assert set(row["units"]) == set(row["settings"]), name
        for key in row["settings"]:
            assert key in lab.SETTING_UNITS, (name, key)  # a new setting must say its unit
    assert rows["drag-x"]["units"]["tilt"] == "deg" and rows["pendulum-decay"]["units"]["phi0"] == "rad"
    assert main(["experiment", "--list"]) == 0
    text = capsys.readouterr().out
    assert "tilt=18.5 deg" in text and "phi0=0.4 rad" in text and "duration=8 s" in text
