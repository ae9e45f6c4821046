"""The linear controllers' reference feed-forward: the quasi-steady map, and that it is opt-in."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from uavrig.controllers._linear_law import quasi_steady_feedforward

from uavrig.model.linearize import linearize
from uavrig.params import Params


@pytest.fixture(scope="module")
def linear():
    return linearize(Params())


def test_the_map_solves_the_models_acceleration_rows(linear, rng):
    F_x, F_u = quasi_steady_feedforward(linear.A_c, linear.B_c)
    for _ in range(5):
        D = rng.normal(size=4)  # [v, a]
        x = F_x @ D
        u = F_u @ D
        acc = linear.A_c[4:8] @ x + linear.B_c[4:8] @ u
        # exactly [a_x, a_y, 0, 0] (linear algebra on O(10) entries: round-off ~1e-13)
        np.testing.assert_allclose(acc, [D[2], D[3], 0.0, 0.0], atol=1e-10)
        np.testing.assert_allclose(x[4:6], D[0:2], atol=0)  # the reference's velocity


def test_the_map_is_the_quasi_steady_physics(linear, params):
    F_x, F_u = quasi_steady_feedforward(linear.A_c, linear.B_c)
    # the thrust carries the slide's mass and its damping: dT = m123 a_y + c_y v_y (1e-6: the
    # linearization is a finite difference of the MuJoCo model, good to ~1e-8 here)
    assert F_u[0, 3] == pytest.approx(params.m123, rel=1e-6) and F_u[0, 1] == pytest.approx(params.c_y, rel=1e-6)
    # under a horizontal acceleration a the load hangs at -a/g (relative 1e-3: its inertia and the
    # hinges' damping move it by ~1e-4), and the quadrotor tilts to push all four masses with the
    # thrust that carries three: -(m1 + m2 + m3 + m4) / (m123 g) a
    assert F_x[3, 2] == pytest.approx(-1.0 / params.g, rel=1e-3)
    assert F_x[2, 2] == pytest.approx(-(params.m123 + params.m4) / (params.m123 * params.g), rel=1e-6)


def test_feedforward_is_off_by_default_and_changes_nothing_on_a_step(short_scenario):
    from uavrig.controllers._linear import LinearSettings

    from uavrig import sim

    assert {f.name: f.default for f in dataclasses.fields(LinearSettings)}["feedforward"] is False
    off = sim.run(short_scenario(duration=1.5), "lqr", preset="design2")
    on = sim.run(short_scenario(duration=1.5), "lqr", preset="design2", overrides={"feedforward": True})
    # a step has no derivatives: the law runs as without feed-forward, bit for bit
    np.testing.assert_array_equal(on.x_fine, off.x_fine)
    np.testing.assert_array_equal(on.u_cmd, off.u_cmd)
    np.testing.assert_array_equal(on.values["T_ff"], 0.0)


def test_feedforward_tracks_a_smooth_move_closely(short_scenario):
    from uavrig import sim
    from uavrig.scenario.schema import with_shaping

    sc = with_shaping(short_scenario(duration=3.0), {"type": "min-jerk", "v_max": 1.0, "a_max": 2.0})
    errs = {}
    for ff in (False, True):
        r = sim.run(sc, "pole-placement", overrides={"feedforward": ff})
        errs[ff] = np.abs(r.x_fine[:, :2] - r.reference_fine).max(axis=0)
    # pole placement poles1 follows the reference through its integrator alone and lags far behind
    # a 2 m/s^2 move (measured: 0.38 m in x, 0.28 m in y); with the move's velocity and acceleration
    # fed forward 0.11 m and 0.035 m. A factor 2 is well inside both
    assert np.all(errs[True] < errs[False] / 2)


def test_feedforward_setting_is_checked_and_not_exported():
    from uavrig.controllers.lqr import LQRController

    from uavrig.controller import DesignModel

    with pytest.raises(ValueError, match="feedforward"):
        LQRController.check_settings({**LQRController.presets["design2"], "feedforward": "yes"}, Ts=0.01)
    lin = linearize(Params(), Ts=0.01)
    ctrl = LQRController(DesignModel(params=Params(), linear=lin, Ts=0.01),
                         {**LQRController.presets["design2"], "feedforward": True})
    with pytest.raises(ValueError, match="no reference feed-forward"):
        ctrl.export()
