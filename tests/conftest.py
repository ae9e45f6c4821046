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
