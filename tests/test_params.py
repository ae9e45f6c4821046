from pathlib import Path

import pytest

from uavrig.params import MODEL_ERRATA, Params, ParamsError, limits, param_names


def test_the_derived_values_of_table_1(params):
    # Table 1 itself is docs/model.md's table, which test_the_docs_table_states_table_1_and_the_limits ties
    # to Params; here what follows from it: 1.8 kgf per motor, the hover thrust (m1 + m2 + m3) g
    assert params.thrust_max == pytest.approx(17.65, abs=0.01)
    assert params.u_hover == pytest.approx((2.02 * 9.81, 0.0), rel=1e-12)


def test_frozen(params):
    with pytest.raises(AttributeError):
        params.m1 = 1.0  # type: ignore[misc]


def test_yaml_override(tmp_path: Path):
    f = tmp_path / "p.yaml"
    f.write_text("m1: 0.6\nphi_damping: absolute\n")
    p = Params.from_yaml(f)
    assert p.m1 == 0.6 and p.phi_damping == "absolute" and p.m2 == 0.72


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("m9: 1.0\n", ["unknown key 'm9'"]),
        ("m1: heavy\n", ["'m1'", "expected a number", "string"]),
        ("m1:\n", ["'m1'", "expected a number", "nothing"]),
        ("m1: -0.3\n", ["'m1'", "positive"]),
        ("l: -1\n", ["'l'", "positive"]),
        ("c_y: -0.1\n", ["'c_y'", ">= 0"]),
        ("m1: true\n", ["'m1'", "expected a number", "boolean"]),
        ("phi_damping: sideways\n", ["'phi_damping'", "relative", "absolute"]),
        ("- 1\n- 2\n", ["expected a mapping", "a list"]),
        ("m1: 0.3\nm1: 0.4\n", ["not valid YAML (line 2, column 1: found duplicate key 'm1')"]),
        ("m1: [0.3\n", ["not valid YAML (line 2, column 1: ", "expected ',' or ']'"]),  # libyaml: "did not find ..."
    ],
)
def test_bad_yaml_names_file_key_and_expectation(tmp_path: Path, text: str, fragments: list[str]):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ParamsError) as exc:
        Params.from_yaml(f)
    msg = str(exc.value)
    assert str(f) in msg and "\n" not in msg  # one line, like the scenario's messages
    for frag in fragments:
        assert frag in msg


def test_missing_file_is_named(tmp_path: Path):
    with pytest.raises(ParamsError, match="nofile.yaml"):
        Params.from_yaml(tmp_path / "nofile.yaml")


def test_constructor_validates():
    with pytest.raises(ParamsError, match="m2"):
        Params(m2=0.0)
    with pytest.raises(ParamsError, match="unknown parameter"):
        Params().replace(mass=1.0)


@pytest.mark.parametrize(("key", "value", "expect"), [
    ("l", 1e9, "key 'l' expected a positive value <= 5 (m), got 1e+09"),
    ("m3", 51, "key 'm3' expected a positive value <= 50 (kg), got 51.0"),
    ("I_S2", 101, "key 'I_S2' expected a positive value <= 100 (kg m^2)"),
    ("c_x", 100.5, "key 'c_x' expected a value >= 0 and <= 100 (N s/m), got 100.5"),
    ("c_theta", 11, "key 'c_theta' expected a value >= 0 and <= 10 (N m s)"),
    ("g", 31, "key 'g' expected a positive value <= 30 (m/s^2)"),
    ("thrust_max", 1001, "key 'thrust_max' expected a positive value <= 1000 (N)"),
    ("travel", 1001, "key 'travel' expected a positive value <= 1000 (m)"),
])
def test_values_above_the_upper_limits_are_refused_with_the_range(key, value, expect):
    with pytest.raises(ParamsError) as exc:
        Params().with_overrides({key: value}, source="--param")
    assert str(exc.value) == f"--param: {expect}" or str(exc.value).startswith(f"--param: {expect}")
    lo, hi = limits(key)
    assert Params().with_overrides({key: hi}).to_dict()[key] == hi  # the limit itself is accepted


def test_every_value_the_project_uses_is_inside_the_limits():
    # the scenarios' params, the sweeps' distributions (their bounds or clips) and the travel the
    # free-response checks use must not be refused
    import yaml

    root = Path(__file__).resolve().parents[1]
    for f in sorted((root / "scenarios").glob("*.yaml")):
        Params().with_overrides(yaml.safe_load(f.read_text()).get("params") or {}, source=str(f))
    for f in sorted((root / "uavrig" / "sweep" / "builtin").glob("*.yaml")):
        for key, dist in (yaml.safe_load(f.read_text()).get("uncertain") or {}).items():
            if key.startswith("params."):
                ends = [dist[k] for k in ("low", "high") if k in dist] + list(dist.get("clip", []))
                for v in ends:
                    Params().with_overrides({key.removeprefix("params."): v}, source=f"{f}: {key}")
    Params().replace(travel=1e3)


def test_the_docs_table_states_table_1_and_the_limits():
    # docs/model.md's parameter table is what Params declares (defaults and accepted ranges)
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text()
    rows = {m[1]: (m[2], m[3]) for m in re.finditer(r"^\| `(\w+)` \|[^|]+\| ([^|]+) \|[^|]*\| ([^|]+) \|$",
                                                     text, re.M)}
    p = Params()
    for name in param_names():
        assert name in rows, name
        default, accepted = rows[name]
        if name == "phi_damping":
            assert default.strip() == p.phi_damping
            continue
        if name == "errata":
            assert default.strip() == "none" and p.errata == ()
            assert all(f"`{e}`" in accepted for e in MODEL_ERRATA)
            continue
        if name == "thrust_max":  # 1.8 kgf in N, printed to 3 decimals
            assert float(default) == pytest.approx(p.thrust_max, abs=5e-4)
        else:  # Table 1's values, printed as they are
            assert float(default) == getattr(p, name), name
        lo, hi = limits(name)
        assert re.match(rf"(>|>=) {lo:g} and <= {hi:g}\b", accepted.strip()), (name, accepted)
