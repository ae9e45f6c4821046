"""Finding controllers by name and by file, presets, overrides and duplicate names."""

from __future__ import annotations

from importlib.metadata import EntryPoint
from pathlib import Path

import pytest
from toy_controller import TruthLQR

from uavrig import registry
from uavrig.controller import DesignModel
from uavrig.linearize import linearize
from uavrig.params import Params
from uavrig.registry import RegistryError, build_controller, load_controller_class, resolve_settings

TOY = str(Path(__file__).with_name("toy_controller.py"))


@pytest.fixture(scope="module")
def design() -> DesignModel:
    return DesignModel(params=Params(), linear=linearize(Params(), Ts=0.05), Ts=0.05)


def test_builtin_names_are_registered() -> None:
    assert {"pole-placement", "lqr", "nmpc"} <= set(registry.available())


def test_unknown_name_lists_registered_ones() -> None:
    with pytest.raises(RegistryError, match=r"unknown controller 'pid'; registered controllers: .*lqr.*nmpc"):
        load_controller_class("pid")


def test_duplicate_names_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    eps = [
        EntryPoint("lqr", "controllers.lqr:LQRController", registry.GROUP),
        EntryPoint("lqr", "mypkg.lqr:OtherLQR", registry.GROUP),
    ]
    monkeypatch.setattr(registry, "_entry_points", lambda: eps)
    with pytest.raises(RegistryError, match="'lqr' is registered twice"):
        registry.available()
    # the same target seen twice is not a conflict
    monkeypatch.setattr(registry, "_entry_points", lambda: [eps[0], eps[0]])
    assert registry.available() == ["lqr"]


def test_file_spec_loads_the_class(design: DesignModel) -> None:
    cls = load_controller_class(f"{TOY}:TruthLQR")
    assert cls.name == "truth-lqr"
    ctrl = build_controller(f"{TOY}:TruthLQR", design, preset="firm", overrides={"r": 0.5})
    assert ctrl.settings == {"q_pos": 50.0, "r": 0.5} and ctrl.preset == "firm"


def test_file_spec_errors(tmp_path: Path) -> None:
    with pytest.raises(RegistryError, match="has no class 'Nope'; controller classes there: .*TruthLQR"):
        load_controller_class(f"{TOY}:Nope")
    with pytest.raises(RegistryError, match="not found"):
        load_controller_class(f"{tmp_path / 'missing.py'}:X")
    (tmp_path / "plain.py").write_text("class NotAController:\n    pass\n")
    with pytest.raises(RegistryError, match="'NotAController' in '.*plain.py' is not a subclass of uavrig.controller"):
        load_controller_class(f"{tmp_path / 'plain.py'}:NotAController")
    with pytest.raises(RegistryError, match="a controller file needs its class, as .*plain.py:ClassName"):
        load_controller_class(str(tmp_path / "plain.py"))
    # errors in the user's file: one message naming the file and the line, not a traceback
    (tmp_path / "syntax.py").write_text("x = 1\ny = (\n")
    with pytest.raises(RegistryError, match=r"syntax.py', line 2: syntax error \('\(' was never closed\)"):
        load_controller_class(f"{tmp_path / 'syntax.py'}:X")
    (tmp_path / "fails.py").write_text("def f():\n    return 1 / 0\n\n\nf()\n")
    with pytest.raises(RegistryError, match="fails.py' failed to import, line 2: ZeroDivisionError: division by zero"):
        load_controller_class(f"{tmp_path / 'fails.py'}:X")


def test_presets_and_overrides(design: DesignModel) -> None:
    assert resolve_settings(TruthLQR) == ("soft", {"q_pos": 10.0, "r": 0.1})
    preset, settings = resolve_settings(TruthLQR, "soft", {"extra": {"a": 1}})
    assert preset == "soft" and settings["extra"] == {"a": 1}
    with pytest.raises(RegistryError, match="no preset 'hard'; presets: soft, firm"):
        build_controller(TruthLQR, design, preset="hard")


def test_merge_is_nested() -> None:
    merged = registry.merge_settings({"a": {"b": 1, "c": 2}, "d": 3}, {"a": {"c": 5}})
    assert merged == {"a": {"b": 1, "c": 5}, "d": 3}
