"""One error base: every exception uavrig defines is a UavrigError of one kind, and the command's exit
code follows the kind (uavrig.errors)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import uavrig
from uavrig import errors
from uavrig.errors import EXIT_CONTROLLER_ERROR, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_USAGE, UavrigError

KINDS = (errors.InputError, errors.OutputError, errors.ControllerError, errors.RunError, errors.LinkError,
         errors.InterruptError)
#: Not errors: Ctrl-C during `hil serve`, a KeyboardInterrupt that carries the partial run.
NOT_ERRORS = {"uavrig.hil.server.ServeInterrupted"}
#: Modules that need an optional library or a display to import.
OPTIONAL = ("uavrig.envs", "uavrig.render.worker")


def _exception_classes() -> dict[str, type]:
    found = {}
    for info in pkgutil.walk_packages(uavrig.__path__, "uavrig."):
        if info.name.startswith(OPTIONAL) or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if issubclass(obj, BaseException) and obj.__module__ == info.name:
                found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return found


def test_every_exception_of_the_package_is_a_uavrig_error_of_one_kind():
    classes = _exception_classes()
    assert len(classes) > 20  # the walk found the package's errors (ScenarioError, ParamsError, ...)
    stray = sorted(name for name, cls in classes.items() if name not in NOT_ERRORS and not issubclass(cls, UavrigError))
    assert not stray, stray
    kindless = sorted(name for name, cls in classes.items() if issubclass(cls, UavrigError) and cls not in KINDS
                      and cls is not UavrigError and not issubclass(cls, KINDS))
    assert not kindless, kindless


def test_the_exit_code_follows_the_kind():
    from uavrig.files import OutputLockError
    from uavrig.model.plant import DivergenceError
    from uavrig.scenario import ScenarioError
    from uavrig.sweep.run import SweepInterruptedError

    assert errors.exit_code(ScenarioError("x")) == EXIT_USAGE
    assert errors.exit_code(OutputLockError("x")) == EXIT_USAGE
    assert errors.exit_code(DivergenceError("x")) == EXIT_DIVERGED
    assert errors.exit_code(SweepInterruptedError(1, 2)) == EXIT_INTERRUPTED
    assert errors.exit_code(KeyboardInterrupt()) == EXIT_INTERRUPTED
    from uavrig.cli.common import ControllerRaised

    assert errors.exit_code(ControllerRaised("boom")) == EXIT_CONTROLLER_ERROR
    assert isinstance(ScenarioError("x"), ValueError)  # each keeps its built-in base


def test_a_lock_error_is_told_by_its_type(tmp_path, monkeypatch):
    import contextlib

    from uavrig import files
    from uavrig.cli.common import CLIError, hold_folder_lock

    def held_elsewhere(folder):
        raise files.OutputLockError(f"the folder {folder} is held by process 1 (its message, whatever the words)")

    monkeypatch.setattr(files, "folder_lock", held_elsewhere)
    with contextlib.ExitStack() as held, pytest.raises(CLIError) as info:
        hold_folder_lock(held, tmp_path)
    assert str(info.value).startswith("the folder") and "--out" not in str(info.value)

    def not_a_folder(folder):
        raise files.OutputPathError("exists and is not a folder")

    monkeypatch.setattr(files, "folder_lock", not_a_folder)
    with contextlib.ExitStack() as held, pytest.raises(CLIError, match=r"^--out .*: exists and is not a folder"):
        hold_folder_lock(held, tmp_path)
