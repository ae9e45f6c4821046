"""Shared test fixtures."""

from __future__ import annotations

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


@pytest.fixture(scope="session")
def short_scenario():  # noqa: ANN201 - returns the factory below
    """A built-in scenario cut short, the one builder of the tests' short runs.

    ``short_scenario("swing", 1.0, seed=5)`` is the built-in ``swing`` with a duration of 1 s, named
    ``swing-short``, and any other key changed through :meth:`uavrig.scenario.Scenario.replace`.
    """
    from uavrig.scenario.schema import Scenario, load_scenario

    def make(name: str = "scenario3", duration: float = 2.0, **changes: object) -> Scenario:
        return load_scenario(name).replace(duration=duration, name=f"{name}-short", **changes)

    return make
