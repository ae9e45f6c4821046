"""Finding controllers by name and by file, presets, overrides and duplicate names."""

from __future__ import annotations

from importlib.metadata import EntryPoint
from pathlib import Path

import pytest
from toy_controller import TruthLQR

from uavrig import registry
from uavrig.controller import Controller, DesignModel
from uavrig.model.linearize import linearize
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
        EntryPoint("lqr", "uavrig.controllers.lqr:LQRController", registry.GROUP),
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


def test_every_optional_hook_is_declared_on_the_base_class(design: DesignModel) -> None:
    from uavrig.controllers.lqr import LQRController
    from uavrig.controllers.nmpc import NMPCController

    from uavrig.controller import OPTIONAL_HOOKS

    for attr in ("name", "presets", "default_preset", "description", "settings_class", "preset",
                 "wants_true_state", "estimator_label", *OPTIONAL_HOOKS, "info", "close"):
        assert hasattr(Controller, attr), attr
    assert LQRController.implements("poles") and LQRController.implements("export")
    assert not NMPCController.implements("poles") and NMPCController.implements("observe_true_state")
    assert TruthLQR.implements("observe_true_state") and not TruthLQR.implements("export")
    with pytest.raises(ValueError, match="unknown optional hook 'step'"):
        Controller.implements("step")
    ctrl = build_controller(TruthLQR, design)
    assert ctrl.preset == "soft" and ctrl.estimator_label == "" and ctrl.config is None
    with pytest.raises(NotImplementedError, match="truth-lqr has no poles"):
        ctrl.poles()


class _RecordsPreset(TruthLQR):
    seen: list[str] = []

    def reset(self, reference) -> None:  # noqa: ANN001
        _RecordsPreset.seen.append(self.preset)
        super().reset(reference)


class _TruthWithoutObserver(TruthLQR):
    observe_true_state = Controller.observe_true_state  # as if the plugin had not defined it


def test_the_loop_builds_through_the_registry_and_checks_the_truth_hook() -> None:
    from uavrig.scenario.schema import Scenario
    from uavrig.sim import run

    sc = Scenario.from_dict({"duration": 0.1, "reference": {"steps": [{"t": 0, "x": 0.1, "y": 0}]}}, name="short")
    res = run(sc, _RecordsPreset, preset="firm")
    assert _RecordsPreset.seen == ["firm"] and res.meta["preset"] == "firm"
    assert res.meta["estimator"] == "truth (study only)"
    bad = run(sc, _TruthWithoutObserver)
    assert bad.meta["end_reason"] == "controller_error"
    assert "sets wants_true_state but has no observe_true_state(x) method" in bad.meta["message"]
