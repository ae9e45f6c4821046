"""The analytic model against MuJoCo and against physics (energy balance), and the linearization."""

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from uavrig import coords
from uavrig.model import equations as model
from uavrig.model.linearize import analytic_jacobians, discretize, linearize, mujoco_jacobians
from uavrig.model.plant import Plant
from uavrig.params import Params


def _random_state(rng, scale=1.0):
    return np.concatenate([[0.3, -0.2], rng.uniform(-0.7, 0.7, 2) * scale, rng.normal(size=4) * scale])


@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_accelerations_match_mujoco(rng, convention):
    p = Params(phi_damping=convention)
    plant = Plant(p, scene=False)
    for _ in range(25):
        x = _random_state(rng)
        u = np.array([rng.uniform(5, 30), rng.uniform(-1, 1)])
        plant.set_state(x)
        plant.apply(u)
        mujoco.mj_forward(plant.model, plant.data)
        xdot_mj = coords.MJ_TO_STATE @ np.concatenate([plant.data.qvel, plant.data.qacc])
        # both evaluate the same rigid-body dynamics in double precision: agreement to round-off
        np.testing.assert_allclose(model.f(x, u, p), xdot_mj, rtol=1e-9, atol=1e-9)


def test_casadi_and_numpy_are_the_same_function(rng, params):
    fc = model.casadi_f(params)
    for _ in range(10):
        x, u = _random_state(rng), rng.normal(size=2) * 10
        np.testing.assert_allclose(np.array(fc(x, u)).ravel(), model.f(x, u, params), rtol=1e-13, atol=1e-13)


def test_energy_is_conserved_without_damping_and_input(params):
    p = params.replace(c_x=0.0, c_y=0.0, c_theta=0.0, c_phi=0.0)
    x0 = np.array([0.0, 0.0, 0.4, -0.6, 0.2, 0.1, 1.0, -1.5])
    sol = solve_ivp(lambda _t, x: model.f(x, np.zeros(2), p), (0, 3), x0, method="DOP853", rtol=1e-11, atol=1e-12)
    e = [model.energy(x, p) for x in sol.y.T]
    # a wrong centrifugal or coupling term shows up as an energy drift of order 1e-2 J or more;
    # the integrator's own drift at rtol 1e-11 is below 1e-7 J
    assert max(abs(np.array(e) - e[0])) < 1e-7


@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_power_balance(rng, convention):
    """dE/dt = qd' (L u - D qd): the damping and the input do exactly the work they should."""
    p = Params(phi_damping=convention)
    D = model.damping_matrix(p)
    for _ in range(10):
        x, u = _random_state(rng), np.array([rng.uniform(0, 30), rng.uniform(-1, 1)])
        xdot = model.f(x, u, p)
        h = 1e-6
        dE = (model.energy(x + h * xdot, p) - model.energy(x - h * xdot, p)) / (2 * h)
        _, _, _, L = model.terms(x[:4], x[4:], p)
        qd = x[4:]
        # central difference of a smooth function with h = 1e-6: error ~1e-10 relative
        assert dE == pytest.approx(qd @ (L @ u) - qd @ D @ qd, rel=1e-6, abs=1e-8)


def test_gyroscopic_matrix_gives_the_centrifugal_terms(rng, params):
    for _ in range(5):
        x = _random_state(rng)
        _, h, _, _ = model.terms(x[:4], x[4:], params)
        np.testing.assert_allclose(model.gyroscopic_matrix(x[:4], x[4:], params) @ x[4:], h, atol=1e-12)


@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_jacobians_mujoco_vs_analytic_at_hover(convention):
    p = Params(phi_damping=convention)
    A1, B1 = mujoco_jacobians(p)
    A2, B2 = analytic_jacobians(p)
    # relative Frobenius error of MuJoCo's centred differences, measured 1.3e-12 (A) and 1.6e-10 (B) for
    # both conventions (mujoco 3.x/4.x): bounds about 10x above what is reached (docs/model.md)
    assert np.linalg.norm(A1 - A2) / np.linalg.norm(A2) <= 1e-11
    assert np.linalg.norm(B1 - B2) / np.linalg.norm(B2) <= 2e-9


def test_jacobians_agree_away_from_hover(params):
    x = np.array([0.2, 0.1, 0.3, -0.2, 0.1, -0.1, 0.5, -0.4])
    u = np.array([22.0, 0.2])
    A1, B1 = mujoco_jacobians(params, x, u)
    A2, B2 = analytic_jacobians(params, x, u)
    # measured 6.2e-9 (A) and 2.8e-9 (B) here (larger rates and angles: larger difference-quotient error);
    # bounds about 10x above
    assert np.linalg.norm(A1 - A2) / np.linalg.norm(A2) <= 1e-7
    assert np.linalg.norm(B1 - B2) / np.linalg.norm(B2) <= 5e-8


def test_conventions_differ_where_they_should():
    Ar, _ = analytic_jacobians(Params(phi_damping="relative"))
    Aa, _ = analytic_jacobians(Params(phi_damping="absolute"))
    diff = np.abs(Ar - Aa) > 1e-12
    assert not diff[:, :6].any()  # positions and linear rates: same
    assert diff[4:, 6:].any()  # the angular rate columns carry the difference


def test_input_entries_match_the_thesis(params):
    """Appendix B entries that the thesis's errors do not touch (docs/model.md, "Errata of the thesis")."""
    _, B = analytic_jacobians(params)
    assert B[6, 1] == pytest.approx(44.44, abs=0.05)  # thetadd / M: printed to 2 decimals
    assert B[5, 0] == pytest.approx(1 / params.m123, rel=1e-12)  # ydd / T = 0.495 (printed 0.52)


def test_zoh_discretization_matches_matrix_exponential(params):
    lm = linearize(params)
    n, m = 8, 2
    blk = np.zeros((n + m, n + m))
    blk[:n, :n], blk[:n, n:] = lm.A_c, lm.B_c
    E = expm(blk * lm.Ts)
    np.testing.assert_allclose(lm.A_d, E[:n, :n], atol=1e-12)
    np.testing.assert_allclose(lm.B_d, E[:n, n:], atol=1e-12)
    np.testing.assert_array_equal(lm.C_c, np.hstack([np.eye(4), np.zeros((4, 4))]))
    Ad2, Bd2 = discretize(lm.A_c, lm.B_c, 0.05)
    np.testing.assert_array_equal(Ad2, lm.A_d)


def test_linearize_rejects_bad_input(params):
    with pytest.raises(ValueError, match="source"):
        linearize(params, source="matlab")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="Ts"):
        linearize(params, Ts=0.0)
