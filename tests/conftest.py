"""Shared test fixtures."""

from __future__ import annotations

import importlib.util
import os
import select
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from uavrig.params import Params


@pytest.fixture(scope="session")
def params() -> Params:
    """The thesis's Table 1 parameters."""
    return Params()


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator (tests are deterministic)."""
    return np.random.default_rng(12345)


#: The reference of a scenario built in a test from nothing but a duration: one step to (0.2, 0.1) m.
STEP = {"steps": [{"t": 0.0, "x": 0.2, "y": 0.1}]}


@pytest.fixture(scope="session")
def short_scenario():  # noqa: ANN201 - returns the factory below
    """The one builder of the tests' short scenarios.

    ``short_scenario("swing", 1.0, seed=5)`` is the built-in ``swing`` with a duration of 1 s, named
    ``swing-short``, and any other key changed through :meth:`uavrig.scenario.Scenario.replace`;
    ``short_scenario(None, 0.5, ...)`` is a bare scenario of that duration (a step to :data:`STEP`,
    every other key at its default), named ``short``.
    """
    from uavrig.scenario.schema import Scenario, load_scenario

    def make(name: str | None = "scenario3", duration: float = 2.0, **changes: object) -> Scenario:
        if name is None:
            return Scenario({"duration": duration, "reference": STEP}, source="test", name="short").replace(**changes)
        return load_scenario(name).replace(duration=duration, name=f"{name}-short", **changes)

    return make


@pytest.fixture(scope="session")
def ipopt_baseline() -> ModuleType:
    """The benchmark's IPOPT baseline module (benchmarks/nmpc_baseline.py), loaded from its file."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "nmpc_baseline.py"
    spec = importlib.util.spec_from_file_location("uavrig_test_nmpc_baseline", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def read_terminal(master: int, done: Callable[[], bool] = lambda: True) -> bytes:
    """Everything the other end of the pseudo-terminal ``master`` writes: read until that end is closed, or
    until nothing comes for 0.5 s and ``done()`` (by default at once: a writer that has already finished)."""
    shown = b""
    while True:
        if select.select([master], [], [], 0.5)[0]:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the other end is closed and all was read
                break
            if not chunk:
                break
            shown += chunk
        elif done():
            break
    return shown


@pytest.fixture(scope="session")
def terminal_output() -> Callable[..., bytes]:
    """:func:`read_terminal`, for the tests that draw on a pseudo-terminal."""
    return read_terminal
