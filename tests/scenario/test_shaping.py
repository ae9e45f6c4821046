"""Input shapers and minimum-jerk moves against their closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavrig.scenario import shaping
from uavrig.scenario.references import StepReference, Waypoint

# The shapers' defining property is exact cancellation at the design mode: residuals at round-off
# (1e-12 is ~1e4 ulps of the O(1) sums involved).
EXACT = 1e-12


@pytest.mark.parametrize(("omega", "zeta"), [(3.147, 0.0), (3.147, 0.0099), (2.0, 0.2), (10.0, 0.05)])
def test_zv_and_zvd_match_their_closed_forms(omega, zeta):
    wd = omega * math.sqrt(1 - zeta**2)
    Td = 2 * math.pi / wd
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    zv = shaping.zv(omega, zeta)
    np.testing.assert_allclose(zv.amplitudes, [1 / (1 + K), K / (1 + K)], rtol=0, atol=EXACT)
    np.testing.assert_allclose(zv.times, [0, Td / 2], rtol=0, atol=EXACT)
    zvd = shaping.zvd(omega, zeta)
    np.testing.assert_allclose(zvd.amplitudes, np.array([1, 2 * K, K * K]) / (1 + K) ** 2, rtol=0, atol=EXACT)
    np.testing.assert_allclose(zvd.times, [0, Td / 2, Td], rtol=0, atol=EXACT)
    for s in (zv, zvd):
        assert sum(s.amplitudes) == pytest.approx(1.0, abs=EXACT)
        assert s.residual(omega) < EXACT  # no vibration left at the design mode
    # a 1 % frequency error: ZV's residual grows to first order (~1.6 %), ZVD's only to second (its
    # derivative is zero too: ~0.02 %)
    assert zv.residual(1.01 * omega) > 0.01 and zvd.residual(1.01 * omega) < 1e-3


def test_ei_undamped_closed_form_and_tolerance():
    omega, V = 3.147, 0.05
    ei = shaping.ei(omega, 0.0, V)
    T = 2 * math.pi / omega
    np.testing.assert_allclose(ei.amplitudes, [(1 + V) / 4, (1 - V) / 2, (1 + V) / 4], rtol=0, atol=EXACT)
    np.testing.assert_allclose(ei.times, [0, T / 2, T], rtol=0, atol=EXACT)
    assert ei.residual(omega) == pytest.approx(V, abs=EXACT)  # V at the design frequency
    # ... and below V over a wider band than ZVD's (the point of EI): +-19 % here (EI's 5 % band is
    # +-20 %, ZVD's +-14 %)
    band = np.linspace(0.81, 1.19, 77) * omega
    assert ei.residual(band).max() <= V + 1e-9
    assert shaping.zvd(omega).residual(band).max() > V


def test_ei_damped_form():
    omega, zeta, V = 3.147, 0.05, 0.05
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    raw = np.array([(1 + V) / 4, (1 - V) / 2 * K, (1 + V) / 4 * K * K])
    ei = shaping.ei(omega, zeta, V)
    np.testing.assert_allclose(ei.amplitudes, raw / raw.sum(), rtol=0, atol=EXACT)
    assert ei.residual(omega) == pytest.approx(K * K * V / raw.sum(), abs=EXACT)


def test_shaper_inputs_are_checked():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="omega"):
            shaping.zv(bad)
    for bad in (-0.1, 1.0, 2.0):
        with pytest.raises(ValueError, match="zeta"):
            shaping.zvd(3.0, bad)
    with pytest.raises(ValueError, match="shaper"):
        shaping.make_shaper("zvdd", 3.0)


def test_shaped_step_is_the_convolution():
    ref = StepReference((Waypoint(1.0, 0.5, 0.2),), start=(0.1, 0.0))
    zvd = shaping.zvd(3.0, 0.02)
    sr = shaping.ShapedReference(ref, zvd)
    t = np.linspace(0, 6, 601)
    expected = sum(a * ref(np.maximum(t - ti, -1.0)) for a, ti in zip(zvd.amplitudes, zvd.times, strict=True))
    np.testing.assert_allclose(sr(t), expected, rtol=0, atol=EXACT)
    np.testing.assert_allclose(sr(0.5), [0.1, 0.0], atol=EXACT)  # before the step: the start
    np.testing.assert_allclose(sr(1.0 + zvd.duration + 1e-9), [0.5, 0.2], atol=EXACT)  # after: the target
    np.testing.assert_allclose(sr(1.2), [0.1 + 0.4 * zvd.amplitudes[0], 0.2 * zvd.amplitudes[0]], atol=EXACT)


def test_min_jerk_profile_and_limits():
    s = shaping.min_jerk(np.linspace(0, 1, 100001))
    assert s[0] == 0 and s[-1] == pytest.approx(1.0, abs=EXACT)
    v = np.gradient(s, 1e-5)
    a = np.gradient(v, 1e-5)
    # peak slope 15/8 and peak curvature 10/sqrt(3) of 10 t^3 - 15 t^4 + 6 t^5 (finite differences
    # on a 1e-5 grid: 1e-6 relative)
    assert v.max() == pytest.approx(shaping.MIN_JERK_PEAK_VELOCITY, rel=1e-6)
    assert np.abs(a[5:-5]).max() == pytest.approx(shaping.MIN_JERK_PEAK_ACCELERATION, rel=1e-4)
    # the shortest duration meets the tighter of the two limits exactly
    D, vmax, amax = 0.5, 0.5, 1.0
    T = shaping.min_jerk_duration(D, vmax, amax)
    assert T == pytest.approx(max(1.875 * D / vmax, math.sqrt(10 / math.sqrt(3) * D / amax)), rel=EXACT)


def test_min_jerk_reference_moves_in_a_straight_line_within_limits():
    ref = StepReference((Waypoint(0.0, 0.5, 0.5), Waypoint(10.0, -0.3, 0.5)))
    mj = shaping.MinJerkReference(ref, v_max=0.4, a_max=0.8)
    t = np.arange(0, 20, 0.001)
    r = mj(t)
    v = np.gradient(r, 0.001, axis=0)
    a = np.gradient(v, 0.001, axis=0)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= 0.4 * (1 + 1e-4) and np.linalg.norm(a, axis=1)[2:-2].max() <= 0.8 * (1 + 1e-3)
    np.testing.assert_allclose(r[t < 5][:, 0], r[t < 5][:, 1], atol=EXACT)  # the diagonal: both axes in step
    np.testing.assert_allclose(mj(9.99), [0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(mj(19.99), [-0.3, 0.5], atol=1e-12)
    with pytest.raises(ValueError, match="v_max"):
        shaping.MinJerkReference(ref, v_max=0.0, a_max=1.0)


def test_pendulum_mode_of_table_1():
    from uavrig.params import Params

    p = Params()
    omega, zeta = shaping.pendulum_mode(p)
    J = p.I_S1 + p.m1 * p.l**2
    assert omega == pytest.approx(math.sqrt(p.m1 * p.g * p.l / J), rel=EXACT)
    assert zeta == pytest.approx(p.c_phi / (2 * J * omega), rel=EXACT)
    assert 3.1 < omega < 3.2  # Table 1's compound pendulum swings at ~3.15 rad/s


# --- in scenarios and runs ------------------------------------------------------------------------


def _scenario3(shaping):
    from uavrig.scenario.schema import load_scenario, with_shaping

    return with_shaping(load_scenario("scenario3"), shaping)


@pytest.mark.parametrize(("shaping", "message"), [
    ("bogus", "reference.shaping.type: expected one of"),
    (5, "reference.shaping: expected one of none, zv, zvd, ei, min-jerk, swing-free"),
    ({"type": "swing-free", "tolerance": 0.1}, "reference.shaping.tolerance: unknown key"),
    ({"type": "swing-free", "omega": 0}, "reference.shaping.omega: expected"),
    ({"omega": 3.0}, "reference.shaping.type: missing required value"),
    ({"type": "zv", "tolerance": 0.1}, "reference.shaping.tolerance: only the EI shaper"),
    ({"type": "zvd", "zeta": 1.0}, "reference.shaping.zeta: expected"),
    ({"type": "zvd", "omega": -2}, "reference.shaping.omega: expected"),
    ({"type": "ei", "axes": ["z"]}, "reference.shaping.axes[0]: expected one of"),
    ({"type": "ei", "axes": ["x", "x"]}, "reference.shaping.axes: expected each axis once"),
    ({"type": "zv", "mode": "closed"}, "reference.shaping.mode: expected one of"),
    ({"type": "min-jerk", "v_max": 0}, "reference.shaping.v_max: expected"),
    ({"type": "min-jerk", "omega": 3}, "reference.shaping.omega: unknown key"),
])
def test_bad_shaping_is_refused_with_its_key_path(shaping, message):
    from uavrig.scenario.schema import ScenarioError

    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _scenario3(shaping)


def test_shaping_in_a_scenario_uses_the_pendulum_mode_by_default():
    from uavrig.params import Params

    sc = _scenario3("zvd")
    assert sc.name == "scenario3-zvd" and sc.reference.kind == "shaped"
    omega, zeta = shaping.pendulum_mode(Params())
    assert sc.reference.shaper == shaping.zvd(omega, zeta)
    given = _scenario3({"type": "zv", "omega": 3.0, "zeta": 0.05, "axes": ["x"]}).reference
    assert given.shaper == shaping.zv(3.0, 0.05) and given.mode == "given"
    np.testing.assert_allclose(given(0.1), [0.5 * given.shaper.amplitudes[0], 0.5], atol=EXACT)  # y unshaped
    assert _scenario3("none").reference.kind == "steps"


def test_zvd_on_scenario3_with_lqr_cuts_the_swing_to_a_quarter(step_lqr):
    from uavrig import sim

    step = step_lqr
    shaped = sim.run(_scenario3("zvd"), "lqr", preset="design2")
    assert "target" not in step.metrics
    m, t = shaped.metrics, shaped.metrics["target"]
    assert shaped.complete and m["max_abs_phi"] <= step.metrics["max_abs_phi"] / 4
    # against the target the user asked for (0.5 m from t = 0): x, whose load swing kept it moving,
    # settles sooner; y settled in 0.8 s after the step already and is only delayed by the shaper
    assert t["settling_time"]["x"] < step.metrics["settling_time"]["x"]
    assert t["step"]["x"] == {"t": 0.0, "from": 0.0, "to": 0.5}
    assert t["residual_swing"] < step.metrics["max_abs_phi"] / 4
    assert shaped.meta["reference_shaping"]["type"] == "zvd"


# --- derivatives, per-axis generators ---------------------------------------------------------------


def test_min_jerk_reference_derivatives_are_those_of_its_positions():
    ref = StepReference((Waypoint(0.0, 0.5, 0.5), Waypoint(4.0, -0.3, 0.2)))
    mj = shaping.MinJerkReference(ref, v_max=0.4, a_max=0.8)
    h = 1e-4
    t = np.arange(0.0, 10.0, h)
    d = mj.derivatives(t)
    assert d.shape == (t.size, 3, 2) and mj.derivatives(1.0).shape == (3, 2)
    v = np.gradient(mj(t), h, axis=0)
    a = np.gradient(d[:, 0], h, axis=0)
    j = np.gradient(d[:, 1], h, axis=0)
    # central differences on a 1e-4 s grid: O(h^2) error ~1e-7 of the O(1) values. The samples astride
    # a move's corners (the jerk jumps there, so the acceleration has a kink) and the grid's two
    # ends (one-sided differences) are left out of the acceleration and jerk checks
    np.testing.assert_allclose(d[:, 0], v, atol=1e-6)
    corners = np.zeros(t.size, bool)
    corners[[0, -1]] = True
    for t0, T in mj.moves:
        corners |= (np.abs(t - t0) < 3 * h) | (np.abs(t - t0 - T) < 3 * h)
    np.testing.assert_allclose(d[~corners, 1], a[~corners], atol=1e-5)
    np.testing.assert_allclose(d[~corners, 2], j[~corners], atol=1e-4)
    np.testing.assert_allclose(mj.derivatives(9.9), 0.0, atol=0)  # at rest after the last move


def test_waypoint_derivatives_are_the_ramps_velocities():
    from uavrig.scenario.references import WaypointReference

    ref = WaypointReference((Waypoint(2.0, 0.4, 0.0), Waypoint(4.0, 0.4, 0.3)))
    d = ref.derivatives(np.array([1.0, 3.0, 5.0]))
    np.testing.assert_allclose(d[:, 0], [[0.2, 0.0], [0.0, 0.15], [0.0, 0.0]], atol=EXACT)
    np.testing.assert_allclose(d[:, 1:], 0.0, atol=0)
    # shaped waypoints: the convolution of the velocities; shaped steps have none
    zvd = shaping.zvd(3.0, 0.0)
    sd = shaping.ShapedReference(ref, zvd).derivatives(np.array([1.0, 3.0]))
    np.testing.assert_allclose(sd[0, 0], [0.2 * sum(a for a, ti in zip(zvd.amplitudes, zvd.times, strict=True)
                                                      if ti < 1.0), 0.0],
                               atol=EXACT)
    steps = StepReference((Waypoint(0.0, 0.5, 0.5),))
    assert shaping.ShapedReference(steps, zvd).derivatives(1.0) is None


def test_per_axis_scenario_shapes_x_and_moves_y_on_its_own():
    from uavrig.params import Params

    sc = _scenario3({"x": "zvd", "y": {"type": "min-jerk", "thrust_margin": 0.6, "v_max": 2.0}})
    ref = sc.reference
    assert ref.kind == "per-axis" and sc.name == "scenario3-xzvd-ymin-jerk"
    omega, zeta = shaping.pendulum_mode(Params())
    t = np.linspace(0.0, 4.0, 401)
    x_alone = shaping.ShapedReference(StepReference((Waypoint(0.0, 0.5, 0.0),)), shaping.zvd(omega, zeta))
    np.testing.assert_allclose(ref(t)[:, 0], x_alone(t)[:, 0], atol=EXACT)
    # y: a minimum-jerk move timed by y's 0.5 m alone, a_max = 0.6 of the climb acceleration
    a_max = 0.6 * (2 * Params().thrust_max - Params().hover_thrust) / Params().m123
    y_alone = shaping.MinJerkReference(StepReference((Waypoint(0.0, 0.0, 0.5),)), 2.0, a_max)
    np.testing.assert_allclose(ref(t)[:, 1], y_alone(t)[:, 1], atol=EXACT)
    assert ref.y.moves == [(0.0, pytest.approx(math.sqrt(shaping.MIN_JERK_PEAK_ACCELERATION * 0.5 / a_max), rel=EXACT))]
    d = ref.derivatives(t)
    assert np.isnan(d[:, :, 0]).all() and np.isfinite(d[:, :, 1]).all()  # x (steps) has none, y has
    desc = shaping.describe(ref)
    assert desc["type"] == "per-axis" and desc["per_axis"]["x"]["type"] == "zvd"
    assert desc["per_axis"]["y"]["a_max"] == pytest.approx(a_max, rel=EXACT)
    assert shaping.target_reference(desc)(1.0).tolist() == [0.5, 0.5]
    # an axis left out follows the steps; both left as given is the plain reference
    only_y = _scenario3({"y": "min-jerk"}).reference
    np.testing.assert_allclose(only_y(t)[:, 0], 0.5, atol=0)
    assert _scenario3({"x": "none"}).reference.kind == "steps"


@pytest.mark.parametrize(("shaping_value", "message"), [
    ({"x": "bogus"}, "reference.shaping.x.type: expected one of"),
    ({"x": 3}, "reference.shaping.x: expected one of"),
    ({"x": "zvd", "z": "zv"}, "reference.shaping.z: unknown key"),
    ({"type": "zvd", "x": "zv"}, "reference.shaping.x: unknown key"),
    ({"x": {"type": "zvd", "axes": ["x"]}}, "reference.shaping.x.axes: unknown key"),
    ({"y": {"type": "min-jerk", "thrust_margin": 1.5}}, "reference.shaping.y.thrust_margin: expected"),
    ({"y": {"type": "min-jerk", "thrust_margin": 0.5, "a_max": 2}}, "reference.shaping.y.thrust_margin: give a_max"),
    ({"y": {"type": "zv", "omega": 0}}, "reference.shaping.y.omega: expected"),
])
def test_bad_per_axis_shaping_is_refused_with_its_key_path(shaping_value, message):
    from uavrig.scenario.schema import ScenarioError

    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _scenario3(shaping_value)


@pytest.fixture(scope="module")
def step_lqr():
    """Scenario 3, LQR design2, the plain step (shared by the done-means tests)."""
    from uavrig import sim

    return sim.run("scenario3", "lqr", preset="design2")


def test_recommended_per_axis_reference_meets_the_swing_and_settling_goals(step_lqr):
    """x input-shaped (ZVD), y a minimum-jerk move at 60 % of the climb acceleration, the LQR using
    the move's derivatives: the swing at most a quarter of the step's, both axes settled sooner.
    """
    from uavrig import sim

    sc = _scenario3({"x": "zvd", "y": {"type": "min-jerk", "thrust_margin": 0.6, "v_max": 2.0}})
    r = sim.run(sc, "lqr", preset="design2", overrides={"feedforward": True})
    step, m, t = step_lqr.metrics, r.metrics, r.metrics["target"]
    assert r.complete and m["max_abs_phi"] <= step["max_abs_phi"] / 4
    assert t["settling_time"]["x"] < step["settling_time"]["x"] and t["settling_time"]["y"] < step["settling_time"]["y"]
    # the measured numbers (docs/shaping.md): 0.095 rad, x 3.12 s, y 0.70 s, peak T 30.6 N. The run
    # is deterministic; the tolerances (0.005 rad, 0.05 s = 5 samples, 0.5 N) absorb a platform's
    # round-off and a small change of the plant without hiding a change of the method
    assert m["max_abs_phi"] == pytest.approx(0.095, abs=0.005)
    assert t["settling_time"]["x"] == pytest.approx(3.12, abs=0.05)
    assert t["settling_time"]["y"] == pytest.approx(0.70, abs=0.05)
    assert m["peak_T"] == pytest.approx(30.6, abs=0.5) and m["saturated_fraction"] == 0.0


def test_swing_free_move_leaves_the_linear_pendulum_at_rest():
    """The trolley path x_P + x_P''/omega^2 drives the linearized pendulum phi'' = -(omega^2/g)(a + g phi)
    to phi = -x_P''/g throughout and to rest after the move (the flat output's defining property).
    """
    from scipy.integrate import solve_ivp

    omega, g = 3.147, 9.81
    ref = shaping.SwingFreeReference(StepReference((Waypoint(0.0, 0.5, 0.2),)), 0.5, 1.0, omega=omega, zeta=0.0)
    (t0, T), = ref.moves
    assert T == pytest.approx(max(shaping.SMOOTH9_PEAK_VELOCITY * math.hypot(0.5, 0.2) / 0.5,
                                  math.sqrt(shaping.SMOOTH9_PEAK_ACCELERATION * math.hypot(0.5, 0.2) / 1.0)), rel=EXACT)
    assert shaping.SMOOTH9_PEAK_VELOCITY == 630 / 256

    def rhs(t, z):
        a = ref.derivatives(t)[1, 0]
        return [z[1], -(omega**2 / g) * (a + g * z[0])]

    sol = solve_ivp(rhs, (0.0, T + 3.0), [0.0, 0.0], rtol=1e-10, atol=1e-12, dense_output=True, max_step=0.01)
    t = np.linspace(0.0, T + 3.0, 2001)
    phi = sol.sol(t)[0]
    # the load's own path: s(tau) of the 9th-order move; its acceleration over g is the lean
    lean = -np.array([ref._move_derivatives(tk, 2, lambda tau: shaping.smooth9_derivatives(tau, 2))[1, 0]
                      for tk in t]) / g
    # integration tolerance 1e-10 on angles of ~0.01 rad: 1e-7 is far above it, far below any swing
    np.testing.assert_allclose(phi, lean, atol=1e-7)
    assert np.abs(phi[t > T]).max() < 1e-7
    np.testing.assert_allclose(ref(T + 1.0), [0.5, 0.2], atol=EXACT)  # arrives at the target, at rest
    np.testing.assert_allclose(ref.derivatives(T + 1.0), 0.0, atol=0)
    np.testing.assert_allclose(ref(0.0), [0.0, 0.0], atol=EXACT)


def test_swing_free_on_x_with_feedforward_cuts_the_swing_to_a_seventh(step_lqr):
    """x a swing-free move (the load's move within 0.4 m/s), y a minimum-jerk move, the LQR feeding both
    forward: on scenario 3 the largest swing is 0.058 rad against the step's 0.411.
    """
    from uavrig import sim

    sc = _scenario3({"x": {"type": "swing-free", "v_max": 0.4},
                     "y": {"type": "min-jerk", "thrust_margin": 0.6, "v_max": 2.0}})
    assert sc.reference.x.kind == "swing-free" and sc.reference.x.mode == "pendulum"
    r = sim.run(sc, "lqr", preset="design2", overrides={"feedforward": True})
    m, t = r.metrics, r.metrics["target"]
    # measured 0.058 rad, x 2.72 s, y 0.70 s; tolerances as in the test above
    assert m["max_abs_phi"] == pytest.approx(0.058, abs=0.005)
    assert t["settling_time"]["x"] == pytest.approx(2.72, abs=0.05)
    assert t["settling_time"]["y"] == pytest.approx(0.70, abs=0.05)
    assert shaping.describe(sc.reference)["per_axis"]["x"]["type"] == "swing-free"
