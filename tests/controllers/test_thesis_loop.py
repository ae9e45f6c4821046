"""The thesis's loop as settings of the linear controllers (hover feed-forward off, predictor observer from
zero, no anti-windup, an unlimited actuator), and the defaults untouched."""

from __future__ import annotations

import numpy as np
import pytest
from uavrig.controllers._linear import LinearSettings
from uavrig.controllers._linear_law import LinearDesign, LinearLaw

from uavrig.model.linearize import linearize
from uavrig.params import thesis_params
from uavrig.thesis.config import THESIS_LOOP


@pytest.fixture(scope="module")
def design() -> LinearDesign:
    lin = linearize(thesis_params(), source="analytic")
    rng = np.random.default_rng(0)
    K = rng.normal(size=(2, 10))
    L = rng.normal(size=(8, 4)) * 0.1
    return LinearDesign(A_d=lin.A_d, B_d=lin.B_d, C_d=lin.C_d, K=K, L=L, u_e=lin.u_e, x_e=lin.x_e, a1=0.225,
                        thrust_max=17.65)


def test_defaults_are_the_projects_loop() -> None:
    s = LinearSettings()
    assert (s.hover_feedforward, s.motor_limit, s.observer_form, s.observer_init, s.anti_windup) == (
        True, True, "current", "measurement", "conditional")


def test_thesis_loop_is_eq_34_and_37(design: LinearDesign) -> None:
    """With THESIS_LOOP the law is x_hat+ = A x_hat + B u + L (y - C x_hat), u = -K [x_hat; x_I] exactly."""
    law = LinearLaw(design, **{k: v for k, v in THESIS_LOOP.items()})
    r = np.array([0.5, 0.5])
    rng = np.random.default_rng(1)
    x_hat, x_int = np.zeros(8), np.zeros(2)
    for _ in range(20):
        y = rng.normal(size=4) * 0.1
        u, log = law.step(r, y)
        u_ref = -design.K @ np.concatenate([x_hat, x_int])
        np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-12)  # no u_e, nothing clipped (80 N is applied)
        assert not log["saturated"]
        x_hat = design.A_d @ x_hat + design.B_d @ u_ref + design.L @ (y - design.C_d @ x_hat)
        x_int = x_int + r - y[:2]


def test_hover_feedforward_adds_u_e_only(design: LinearDesign) -> None:
    """On: u = u_e + du, the observer takes u - u_e; off: u = du, the observer takes u. Same du sequence when
    the measurements follow the same deviations."""
    on = LinearLaw(design, anti_windup="none", motor_limit=False)
    off = LinearLaw(design, anti_windup="none", motor_limit=False, hover_feedforward=False)
    rng = np.random.default_rng(2)
    for _ in range(10):
        y = rng.normal(size=4) * 0.1
        u_on, _ = on.step(np.zeros(2), y)
        u_off, _ = off.step(np.zeros(2), y)
        np.testing.assert_allclose(u_on - design.u_e, u_off, rtol=0, atol=1e-12)


def test_motor_limit_judges_saturation(design: LinearDesign) -> None:
    big = LinearDesign(**{**design.__dict__, "K": design.K * 1e3})
    limited = LinearLaw(big)
    unlimited = LinearLaw(big, motor_limit=False)
    y = np.array([0.0, -0.3, 0.1, 0.0])
    assert limited.step(np.zeros(2), y)[1]["saturated"]
    assert not unlimited.step(np.zeros(2), y)[1]["saturated"]
