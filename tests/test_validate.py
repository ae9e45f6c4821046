"""The validation toolkit: specs, the problem collector, settings dataclasses, YAML loading."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import yaml

from uavrig import validate as v


@pytest.mark.parametrize(
    ("spec", "value", "message"),
    [
        (v.Number(0, lo_open=True, what="s"), True, "expected a finite number > 0 (s), got a boolean (True)"),
        (v.Number(0, lo_open=True), 0, "expected a finite number > 0, got 0"),
        (v.Number(hi=1, hi_open=True), float("inf"), "expected a finite number < 1, got inf"),
        (v.Number(), "3", "expected a finite number, got a string '3'"),
        (v.Integer(lo=1), True, "expected an integer >= 1, got a boolean (True)"),
        (v.Integer(lo=1), 4.0, "expected an integer >= 1, got float 4.0"),
        (v.Integer(lo=1), 0, "expected an integer >= 1, got 0"),
        (v.Boolean(), 1, "expected true or false, got int 1"),
        (v.Choice(["a", "b"]), "c", "expected one of ['a', 'b'], got 'c'"),
        (v.Choice([1, 2]), True, "expected one of [1, 2], got True"),
        (v.ListOf(v.Number(lo=0), 2), [1, 2, 3], "expected a list of 2 items, each a finite number >= 0, got 3"),
        (v.ListOf(v.Number(lo=0)), "ab", "got a string 'ab'"),
        (v.MappingOf({"a": v.Number()}), {"b": 1}, "unknown key (expected one of: a)"),
    ],
)
def test_specs_refuse_with_what_was_expected(spec: v.Spec, value: object, message: str) -> None:
    with pytest.raises(v.BadValueError) as exc:
        spec.check(value, "k")
    assert message in str(exc.value), str(exc.value)


def test_specs_return_canonical_values() -> None:
    assert v.Number(0, 1).check(1) == 1.0 and isinstance(v.Number().check(np.int64(3)), float)
    assert v.Integer(lo=1).check(np.int32(4)) == 4
    assert v.ListOf(v.Number(), 2).check(np.array([1, 2])) == (1.0, 2.0)
    assert v.Nullable(v.Integer()).check(None) is None
    assert v.MappingOf({"a": v.Integer()}, required=("a",)).check({"a": 2}) == {"a": 2}
    with pytest.raises(v.BadValueError, match=r"^x\[1\]: expected a finite number"):
        v.ListOf(v.Number()).check([1, "no"], "x")  # the index is in the key path


def test_checker_collects_every_problem_with_source_and_path() -> None:
    c = v.Checker("f.yaml")
    top = c.mapping({"a": -1, "z": 0}, "", required=("a", "b"))
    c.get(top, "a", "", v.Number(lo=0))
    assert c.errors == ["f.yaml: z: unknown key (expected one of: a, b)", "f.yaml: b: missing required value",
                        "f.yaml: a: expected a finite number >= 0, got -1"]
    with pytest.raises(ValueError) as exc:
        c.raise_if_any(ValueError)
    # one line: the first problem with the file, then how many more and each key path
    assert str(exc.value) == ("f.yaml: z: unknown key (expected one of: a, b) (and 2 more problems: "
                              "b: missing required value; a: expected a finite number >= 0, got -1)")
    with pytest.raises(v.ValidationError) as exc2:
        c.raise_if_any()
    assert exc2.value.problems == c.errors and "\n" not in str(exc2.value)


def test_one_line() -> None:
    assert v.one_line([]) == "" and v.one_line(["f: a: bad"]) == "f: a: bad"
    assert v.one_line(["f: a: bad", "f: b: worse"]) == "f: a: bad (and 1 more problem: b: worse)"
    # no common source: every problem kept whole; a problem spanning lines is put on one
    assert v.one_line(["f: a: bad", "g: b: worse\n  detail"]) == "f: a: bad (and 1 more problem: g: b: worse detail)"


@dataclass(frozen=True, kw_only=True)
class _Demo:
    N: int = v.setting(30, v.Integer(lo=1))
    gamma: float = v.setting(20.0, v.Number(0, lo_open=True))
    Q: tuple = v.setting(spec=v.ListOf(v.Number(lo=0), 2), doc="two weights")

    def __post_init__(self) -> None:
        v.check_fields(self, owner="demo")


def test_settings_dataclass_derives_keys_and_checks_every_field() -> None:
    assert v.setting_names(_Demo) == ("N", "gamma", "Q")
    cfg = v.settings_from(_Demo, {"Q": [1, 2], "N": 4}, owner="demo")
    assert cfg.Q == (1.0, 2.0) and cfg.N == 4 and cfg.gamma == 20.0
    with pytest.raises(v.SettingsError) as exc:
        v.settings_from(_Demo, {"Q": [1, 2], "N": True, "gamma": 0}, owner="demo")
    assert str(exc.value) == ("demo: setting 'N': expected an integer >= 1, got a boolean (True) "
                              "(and 1 more problem: setting 'gamma': expected a finite number > 0, got 0)")
    with pytest.raises(v.SettingsError, match=r"^demo: unknown setting\(s\) \['n'\]; known: \['N', 'Q', 'gamma'\] "
                                              r"\(and 1 more problem: missing setting 'Q' \(two weights\)\)$"):
        v.settings_from(_Demo, {"n": 3}, owner="demo")
    with pytest.raises(v.SettingsError, match=r"^demo: setting 'Q\[1\]': expected a finite number >= 0, got -1$"):
        _Demo(Q=[1, -1])


def test_yaml_refuses_duplicate_keys_and_reads_merges() -> None:
    with pytest.raises(yaml.YAMLError) as exc:
        v.load_yaml("a: 1\nb: {c: 1, c: 2}\n")
    assert v.yaml_problem(exc.value) == "line 2, column 11: found duplicate key 'c'"
    assert v.load_yaml("base: &b {x: 1}\nd: {<<: *b, y: 2}\n")["d"] == {"x": 1, "y": 2}
    assert v.load_yaml("") is None


def test_named_numbers_by_list_or_by_name() -> None:
    names = ("x", "y", "theta")
    c = v.Checker("f.yaml")
    assert v.named_numbers(c, [1, 2, 3], "o", names, v.Number()) == [1.0, 2.0, 3.0]
    assert v.named_numbers(c, {"y": 2}, "o", names, v.Number(), default=(5, 6, 7)) == [5.0, 2.0, 7.0]
    assert v.named_numbers(c, {"y": 2}, "o", names, v.Number()) == [0.0, 2.0, 0.0]
    assert c.errors == []
    assert v.named_numbers(c, {"z": 1}, "o", names, v.Number()) is None
    assert v.named_numbers(c, [1, 2], "o", names, v.Number()) is None
    assert v.named_numbers(c, "x", "o", names, v.Number(), example="{x: 1}", note="in m") is None
    # a spec per entry (the index decides the bounds)
    assert v.named_numbers(c, [1, 2, 3], "o", names, lambda i: v.Number(hi=1 if i == 2 else None)) is None
    assert c.errors == [
        "f.yaml: o.z: unknown key (expected one of: x, y, theta)",
        "f.yaml: o: expected 3 numbers [x, y, theta], got 2",
        "f.yaml: o: expected a list of 3 numbers [x, y, theta] (in m) or a mapping like {x: 1}, got a string 'x'",
        "f.yaml: o[2]: expected a finite number <= 1, got 3",
    ]


def test_every_settings_dataclass_declares_its_checks():
    """The realism settings, the HIL server's options and the environment's options: each field carries its
    spec (validate.setting), so a bad value is refused where it is built, with the setting named."""
    import dataclasses

    from uavrig.hil.server import ServeOptions
    from uavrig.realism.actuators import EscChainSettings
    from uavrig.realism.measurement import EncoderModel
    from uavrig.realism.supervisor import SupervisorSettings

    classes = [SupervisorSettings, EscChainSettings, EncoderModel, ServeOptions]
    try:
        from uavrig.envs.rig_env import EnvOptions
    except ImportError:  # gymnasium is an extra
        pass
    else:
        classes.append(EnvOptions)
    for cls in classes:
        assert all(v.spec_of(f) is not None for f in dataclasses.fields(cls)), cls
        cls()  # the defaults pass their own checks
    with pytest.raises(v.SettingsError, match=r"safety: setting 'horizon': expected a finite number >= 0 and <= 5"):
        SupervisorSettings(horizon=9.0)
    with pytest.raises(v.SettingsError, match=r"setting 'thrust_scale': expected a finite number >= 0.1"):
        EscChainSettings(thrust_scale=0.0)
    with pytest.raises(v.SettingsError, match=r"setting 'resends': expected"):
        ServeOptions(resends=-1)
