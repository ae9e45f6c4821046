from pathlib import Path

import pytest

from uavrig.params import Params, ParamsError


def test_defaults_are_table_1(params):
    assert (params.m1, params.m2, params.m3, params.m4) == (0.3, 0.72, 1.0, 0.4)
    assert (params.a1, params.a2, params.a3, params.l) == (0.225, 0.07, 0.066, 0.7)
    assert (params.I_S1, params.I_S2) == (0.061, 0.02)
    assert (params.c_x, params.c_y, params.c_theta, params.c_phi, params.g) == (0.04, 0.3, 0.013, 0.013, 9.81)
    # 1.8 kgf per motor; the hover thrust (m1 + m2 + m3) g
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
