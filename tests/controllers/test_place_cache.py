"""Pole placement is computed once per process for the same model and poles, and gives the same gains."""

from __future__ import annotations

import numpy as np
import pytest
from uavrig.controllers import _linear_design as ld

from uavrig import sim
from uavrig.registry import load_controller_class, resolve_settings
from uavrig.scenario.schema import load_scenario


@pytest.fixture
def counted_place(monkeypatch):
    """control.place, counting its calls (the cache starts empty)."""
    import control

    calls = []
    real = control.place

    def place(A, B, p):
        calls.append(1)
        return real(A, B, p)

    monkeypatch.setattr(control, "place", place)
    ld.clear_place_cache()
    yield calls
    ld.clear_place_cache()


def _gains(design):
    cls = load_controller_class("pole-placement")
    _, settings = resolve_settings(cls, "poles1", None)
    ctrl = cls(design, settings)
    try:
        return ctrl.K.copy(), ctrl.L.copy()
    finally:
        ctrl.close()


def test_a_second_design_reuses_the_placements_bit_for_bit(counted_place):
    sc = load_scenario("scenario3")
    K1, L1 = _gains(sim.make_design(sc))
    assert len(counted_place) == 2  # the gain and the observer
    K2, L2 = _gains(sim.make_design(sc))  # a new linearization of the same rig: the same bits
    assert len(counted_place) == 2 and ld.place_cache_info()["hits"] == 2
    # exact equality: a hit must be the very gain a fresh placement gives
    assert np.array_equal(K1, K2) and np.array_equal(L1, L2)
    ld.clear_place_cache()
    K3, L3 = _gains(sim.make_design(sc))
    assert len(counted_place) == 4
    assert np.array_equal(K1, K3) and np.array_equal(L1, L3)


def test_other_arrays_are_placed_again_and_hits_are_copies(counted_place):
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    K = ld.place_poles(A, B, [0.5, 0.6])
    K[0, 0] = 1e9  # the caller's copy, not the cache's
    K_again = ld.place_poles(A, B, [0.5, 0.6])
    assert len(counted_place) == 1 and K_again[0, 0] != 1e9
    A2 = A.copy()
    A2[0, 1] = np.nextafter(0.1, 1.0)  # one bit different
    ld.place_poles(A2, B, [0.5, 0.6])
    ld.place_poles(A, B, [0.5, 0.61])
    assert len(counted_place) == 3
    # eig(A - B K) at the requested poles (to the design's own check, POLE_TOL)
    assert ld.match_poles(np.linalg.eigvals(A - B @ K_again), np.array([0.5, 0.6])) <= ld.POLE_TOL
