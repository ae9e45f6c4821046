"""The two linear designs: placed poles, LQR cost, Kalman Riccati equation, the loop law, settings,
and (once the closed loop exists) every thesis preset on scenarios 1-3 on the MuJoCo plant."""

from __future__ import annotations

import numpy as np
import pytest
from uavrig.controllers import _linear
from uavrig.controllers._linear import (
    augment,
    match_poles,
    place_poles,
    split_repeated,
)
from uavrig.controllers.lqr import LQRController
from uavrig.controllers.pole_placement import PolePlacementController, observer_poles_from

from uavrig.controller import DesignModel, StepInfo
from uavrig.model.linearize import linearize
from uavrig.params import Params

# The thesis's presets (the latency-aware ``robust`` ones are tested in test_latency_designs.py)
PP_PRESETS = sorted(p for p in PolePlacementController.presets if p != "robust")
LQR_PRESETS = sorted(p for p in LQRController.presets if p != "robust")

# Achieved vs requested poles. The thesis presets land within ~1e-9 (a double pole placed with two
# independent eigenvectors is well-conditioned); 1e-7 leaves room for eig() round-off on matrices
# with |K| ~ 400 and is far below any dynamic effect.
POLE_TOL = 1e-7


@pytest.fixture(scope="module")
def design(params: Params) -> DesignModel:
    return DesignModel(params=params, linear=linearize(params), Ts=0.05)


def _step_ref(r):
    r = np.asarray(r, dtype=float)
    return lambda t: r


# --- pole placement ------------------------------------------------------------------------------


@pytest.mark.parametrize("preset", PP_PRESETS)
def test_placed_poles_are_the_requested_ones(design: DesignModel, preset: str) -> None:
    ctrl = PolePlacementController(design, PolePlacementController.presets[preset])
    requested = _linear.parse_complex_list(PolePlacementController.presets[preset]["poles"], "poles", 10)
    A_aug, B_aug, _ = augment(design.linear.A_d, design.linear.B_d, design.linear.C_d)
    achieved = np.linalg.eigvals(A_aug - B_aug @ ctrl.K)
    assert match_poles(achieved, requested) < POLE_TOL  # tolerance: see POLE_TOL above
    lin = design.linear
    obs = np.linalg.eigvals(lin.A_d - ctrl.L @ lin.C_d)
    assert match_poles(obs, 0.2 * requested[:8]) < POLE_TOL  # eq. 39/41/43, first eight poles
    # poles() reports the same eigenvalues (same tolerance).
    poles = ctrl.poles()
    assert match_poles(poles["closed loop"], requested) < POLE_TOL
    assert match_poles(poles["observer"], 0.2 * requested[:8]) < POLE_TOL


def test_observer_settings_override(design: DesignModel) -> None:
    base = dict(PolePlacementController.presets["poles1"])
    explicit = [0.1, 0.11, 0.12, 0.13, 0.14, 0.15, "0.2+0.05j", "0.2-0.05j"]
    ctrl = PolePlacementController(design, {**base, "observer_poles": explicit})
    want = _linear.parse_complex_list(explicit, "observer_poles", 8)
    assert match_poles(ctrl.poles()["observer"], want) < POLE_TOL
    ctrl = PolePlacementController(design, {**base, "observer_factor": 0.5})
    want = observer_poles_from(_linear.parse_complex_list(base["poles"], "poles", 10), 0.5)
    assert match_poles(ctrl.poles()["observer"], want) < POLE_TOL


def test_deadbeat_observer_is_allowed(design: DesignModel) -> None:
    # Eight observer poles at 0 (four outputs: multiplicity up to 4 placed directly, the other four
    # split to 1e-3, 2e-3, 3e-3, 4e-3): a near-deadbeat observer. Tolerance 1e-5: the design's own check.
    base = dict(PolePlacementController.presets["poles1"])
    ctrl = PolePlacementController(design, {**base, "observer_poles": [0.0] * 8})
    want = np.array([0, 0, 0, 0, 1e-3, 2e-3, 3e-3, 4e-3], complex)
    assert match_poles(ctrl.poles()["observer"], want) < 1e-5


def test_split_repeated_poles() -> None:
    p = np.array([0.5, 0.5, 0.5, 0.0, 0.0, 0.0])
    q = split_repeated(p, 2)
    # The first two copies are kept, the third is moved by 1e-3 relative (or 1e-3 at the origin);
    # 1e-15: float64 arithmetic.
    assert np.array_equal(q[:2], [0.5, 0.5]) and abs(q[2] - 0.5 * (1 + 1e-3)) < 1e-15
    assert q[3] == 0 and q[4] == 0 and abs(q[5] - 1e-3) < 1e-15
    assert np.array_equal(split_repeated(np.array([0.1, 0.2]), 1), np.array([0.1, 0.2]))


def test_place_beyond_input_rank(rng: np.random.Generator) -> None:
    # A triple pole with two inputs: Tits-Yang refuses it as such; place_poles splits the third copy.
    A = rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 2))
    p = [0.5, 0.5, 0.5, 0.2, -0.3]
    K = place_poles(A, B, p)
    # Within the split (1e-3 relative of 0.5) + the design's own check (1e-5) of the request.
    assert match_poles(np.linalg.eigvals(A - B @ K), np.array(p, complex)) < 0.5e-3 + 1e-5


# --- LQR and Kalman ------------------------------------------------------------------------------


@pytest.mark.parametrize("preset", LQR_PRESETS)
def test_lqr_cost_equals_riccati_value(design: DesignModel, preset: str, rng: np.random.Generator) -> None:
    """dm_control's lqr_test: the simulated closed-loop cost from x0 equals x0' P x0."""
    ctrl = LQRController(design, LQRController.presets[preset])
    A_aug, B_aug, _ = augment(design.linear.A_d, design.linear.B_d, design.linear.C_d)
    K, P, Q, R = ctrl.K, ctrl.P, ctrl.Q, ctrl.R
    rho = np.abs(np.linalg.eigvals(A_aug - B_aug @ K)).max()
    assert rho < 1
    n_steps = int(np.ceil(np.log(1e-18) / np.log(rho)))  # the state decays by 1e-18: the tail is negligible
    for _ in range(3):
        x = rng.normal(size=10)
        x0 = x.copy()
        cost = 0.0
        for _k in range(n_steps):
            u = -K @ x
            cost += x @ Q @ x + u @ R @ u
            x = A_aug @ x + B_aug @ u
        expected = x0 @ P @ x0
        # Relative 1e-8: the sum is accumulated over a few thousand steps in float64 (round-off
        # ~1e-13 relative); the Riccati solution itself is accurate to ~1e-10.
        assert cost == pytest.approx(expected, rel=1e-8)
    # And the gain is eq. 46 for that P (relative 1e-8, same reason).
    K46 = np.linalg.solve(R + B_aug.T @ P @ B_aug, B_aug.T @ P @ A_aug)
    assert np.allclose(K, K46, rtol=1e-8, atol=1e-8 * np.abs(K).max())


@pytest.mark.parametrize("noise_input", ["all", "velocities"])
def test_kalman_gain_solves_its_riccati_equation(design: DesignModel, noise_input: str) -> None:
    ctrl = LQRController(design, {**LQRController.presets["design2"], "noise_input": noise_input})
    A, C = design.linear.A_d, design.linear.C_d
    P, L = ctrl.P_e, ctrl.L
    G = np.eye(8) if noise_input == "all" else np.vstack([np.zeros((4, 4)), np.eye(4)])
    Q_e, R_e = 10.0 * np.eye(G.shape[1]), 0.001 * np.eye(4)  # eq. 50
    S = C @ P @ C.T + R_e
    residual = A @ P @ A.T - A @ P @ C.T @ np.linalg.solve(S, C @ P @ A.T) + G @ Q_e @ G.T - P
    # Relative 1e-9 of |P|: the DARE solver's accuracy in float64 for this well-conditioned problem.
    assert np.abs(residual).max() < 1e-9 * np.abs(P).max()
    L_pred = A @ P @ C.T @ np.linalg.inv(S)  # predictor-form gain
    assert np.allclose(L, L_pred, rtol=1e-9, atol=1e-9 * np.abs(L).max())
    assert np.abs(ctrl.poles()["observer"]).max() < 1
    assert np.allclose(P, P.T, atol=1e-9 * np.abs(P).max()) and np.linalg.eigvalsh(P).min() > 0


# --- the loop law --------------------------------------------------------------------------------


def _closed_loop_matrix(design: DesignModel, ctrl, form: str) -> np.ndarray:
    """18-state linear closed loop z = [x; x_pred; x_I] of plant + observer + integrator + feedback."""
    lin = design.linear
    A, B, C = lin.A_d, lin.B_d, lin.C_d
    K0, KI, L = ctrl.K[:, :8], ctrl.K[:, 8:], ctrl.L
    M = np.linalg.solve(A, L) if form == "current" else np.zeros_like(L)
    # du = -K0 (x_pred + M C (x - x_pred)) - KI x_I
    Fx, Fp, Fi = -K0 @ M @ C, -K0 @ (np.eye(8) - M @ C), -KI
    Z = np.zeros
    return np.block([
        [A + B @ Fx, B @ Fp, B @ Fi],
        [L @ C + B @ Fx, A - L @ C + B @ Fp, B @ Fi],
        [-C[:2], Z((2, 8)), np.eye(2)],
    ])


@pytest.mark.parametrize("form", ["current", "predictor"])
@pytest.mark.parametrize(("cls", "preset"), [(PolePlacementController, "poles2"), (LQRController, "design1")])
def test_loop_law_on_the_linear_model(design: DesignModel, cls, preset: str, form: str) -> None:
    """The running law equals the 18-state closed-loop matrix, whose poles are controller + observer."""
    ctrl = cls(design, {**cls.presets[preset], "observer_form": form})
    Acl = _closed_loop_matrix(design, ctrl, form)
    union = np.concatenate([ctrl.poles()["closed loop"], ctrl.poles()["observer"]])
    # Separation principle; 1e-5 because the 18x18 matrix has double eigenvalues (Jordan blocks make
    # them sensitive at ~sqrt(eps * |Acl|)), still far below any dynamic effect.
    assert match_poles(np.linalg.eigvals(Acl), union) < 1e-5
    lin = design.linear
    r = np.array([0.01, -0.01])  # small: the motors never saturate, so the loop is linear
    ctrl.reset(_step_ref(r))
    x = np.zeros(8)
    z = np.zeros(18)
    for k in range(1500):
        u = ctrl.step(k * 0.05, lin.C_d @ x)
        info = ctrl.info()
        assert info.values["saturated"] == 0.0
        x = lin.A_d @ x + lin.B_d @ (u - lin.u_e)
        z = Acl @ z + np.concatenate([np.zeros(16), r])
        # Same trajectory (1e-10 m: float64 round-off through two algebraically equal recursions).
        assert np.abs(z[:8] - x).max() < 1e-10
    # Integral action: zero steady-state error on the linear model (1e-9 m after 75 s: the slowest
    # pole, |p| = 0.982 in poles2, has decayed by 0.982^1500 ~ 1e-12 by then).
    assert np.abs(x[:2] - r).max() < 1e-9


def test_step_info_and_initialisation(design: DesignModel) -> None:
    ctrl = PolePlacementController(design, PolePlacementController.presets["poles1"])
    ctrl.reset(_step_ref([0.5, 0.0]))
    y0 = np.array([0.01, -0.02, 0.03, 0.3])
    u = ctrl.step(0.0, y0)
    info = ctrl.info()
    assert isinstance(info, StepInfo) and info.x_hat.shape == (8,) and info.x_int.shape == (2,)
    assert np.array_equal(info.x_hat[:4], y0) and np.array_equal(info.x_hat[4:], np.zeros(4))  # init from y0
    assert np.array_equal(info.x_int, np.zeros(2))
    assert set(info.values) == {"saturated", "integrator_held"}
    assert u.shape == (2,)
    # The integrator integrates r - y: after one step it holds [0.5 - 0.01, 0 + 0.02] (exact arithmetic).
    ctrl.step(0.05, y0)
    assert np.allclose(ctrl.info().x_int, [0.49, 0.02], rtol=0, atol=1e-15)
    ctrl = PolePlacementController(design, {**PolePlacementController.presets["poles1"], "observer_init": "zero",
                                            "observer_form": "predictor"})
    ctrl.reset(_step_ref([0.0, 0.0]))
    ctrl.step(0.0, y0)
    assert np.array_equal(ctrl.info().x_hat, np.zeros(8))


@pytest.mark.parametrize("mode", ["conditional", "none"])
def test_anti_windup_holds_the_integrator_while_saturated(design: DesignModel, mode: str) -> None:
    ctrl = LQRController(design, {**LQRController.presets["design2"], "anti_windup": mode})
    ctrl.reset(_step_ref([0.5, 0.5]))
    ctrl.step(0.0, np.zeros(4))
    ctrl.law.x_int = np.array([0.0, 5.0])  # a wound-up integrator: asks for far more thrust than 35 N
    u = ctrl.step(0.05, np.zeros(4))
    assert u[0] > 2 * design.params.thrust_max and ctrl.info().values["saturated"] == 1.0
    after = ctrl.law.x_int
    if mode == "conditional":
        assert ctrl.info().values["integrator_held"] == 1.0 and np.array_equal(after, [0.0, 5.0])
    else:
        assert ctrl.info().values["integrator_held"] == 0.0 and np.array_equal(after, [0.5, 5.5])


def test_law_requires_reset(design: DesignModel) -> None:
    ctrl = LQRController(design, LQRController.presets["design1"])
    with pytest.raises(RuntimeError, match="reset"):
        ctrl.step(0.0, np.zeros(4))
    ctrl.reset(_step_ref([0, 0]))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        ctrl.step(0.0, np.zeros(3))


# --- settings ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cls", "change", "message"),
    [
        (PolePlacementController, {"poles": [0.5] * 9}, "'poles': expected 10 poles"),
        (PolePlacementController, {"poles": [0.5] * 9 + [1.2]}, "'poles': discrete poles must lie inside"),
        (PolePlacementController, {"poles": [0.5] * 9 + ["0.1+0.2j"]}, "'poles': complex poles must come in"),
        (PolePlacementController, {"poles": [0.5] * 9 + ["abc"]}, r"'poles\[9\]': expected a pole"),
        (PolePlacementController, {"poles": "0.5"}, "'poles': expected a list"),
        (PolePlacementController, {"observer_factor": -1}, "'observer_factor': expected a positive number"),
        (PolePlacementController, {"observer_factor": 6}, "'observer_factor': discrete poles must lie inside"),
        (PolePlacementController, {"observer_poles": [0.1] * 7}, "'observer_poles': expected 8 poles"),
        (PolePlacementController, {"gain": 1}, r"unknown setting\(s\) \['gain'\]"),
        (PolePlacementController, {"anti_windup": "clamp"}, "'anti_windup': expected one of"),
        (PolePlacementController, {"observer_form": "filter"}, "'observer_form': expected one of"),
        (PolePlacementController, {"observer_init": 0}, "'observer_init': expected one of"),
        (LQRController, {"Q": [1] * 9}, "'Q': expected a number, a list of 10"),
        (LQRController, {"Q": [-1] + [1] * 9}, "'Q': must be positive semidefinite"),
        (LQRController, {"R": [0, 1]}, "'R': must be positive definite"),
        (LQRController, {"R": [[1, 2], [0, 1]]}, "'R': matrix must be symmetric"),
        (LQRController, {"R_e": "small"}, "'R_e': expected a number"),
        (LQRController, {"Q_e": True}, "'Q_e': expected a number"),
        (LQRController, {"Qe": 1}, r"unknown setting\(s\) \['Qe'\]"),
        (LQRController, {"noise_input": "position"}, "'noise_input': expected one of"),
        (LQRController, {"noise_input": "velocities", "Q_e": [1] * 8}, "'Q_e': expected a number, a list of 4"),
    ],
)
def test_bad_settings_name_the_key(design: DesignModel, cls, change: dict, message: str) -> None:
    settings = {**cls.presets[cls.default_preset], **change}
    with pytest.raises(ValueError, match=message):
        cls(design, settings)


def test_missing_required_setting(design: DesignModel) -> None:
    with pytest.raises(ValueError, match="missing setting 'poles'"):
        PolePlacementController(design, {})
    with pytest.raises(ValueError, match="missing setting 'Q'"):
        LQRController(design, {"R": [1, 1]})


def test_settings_accept_matrices_and_pairs(design: DesignModel) -> None:
    a = LQRController(design, LQRController.presets["design3"])
    s = LQRController.presets["design3"]
    b = LQRController(design, {**s, "Q": np.diag(s["Q"]).tolist(), "R": np.diag(s["R"]).tolist(),
                               "Q_e": [10] * 8, "R_e": np.diag([0.001] * 4).tolist()})
    assert np.array_equal(a.K, b.K) and np.array_equal(a.L, b.L)  # same numbers in, same gains out
    p = PolePlacementController.presets["poles3"]["poles"]
    pairs = [[complex(v).real, complex(v).imag] for v in p]
    c = PolePlacementController(design, {"poles": pairs})
    assert match_poles(c.poles()["closed loop"], _linear.parse_complex_list(p, "poles")) < POLE_TOL


def test_presets_and_defaults() -> None:
    assert PolePlacementController.name == "pole-placement" and PolePlacementController.default_preset == "poles1"
    assert LQRController.name == "lqr" and LQRController.default_preset == "design2"
    assert PP_PRESETS == ["poles1", "poles2", "poles3"]
    assert LQR_PRESETS == ["design1", "design2", "design3", "design3-as-run"]
    assert LQRController.presets["design2"]["Q"] == [20, 20, 10, 10, 1, 1, 1, 1, 50, 50]  # eq. 55


@pytest.mark.parametrize("cls", [PolePlacementController, LQRController])
def test_heavier_load_changes_the_design(params: Params, design: DesignModel, cls) -> None:
    heavy = params.with_overrides({"m1": 0.6})
    d_heavy = DesignModel(params=heavy, linear=linearize(heavy), Ts=0.05)
    a = cls(design, cls.presets[cls.default_preset])
    b = cls(d_heavy, cls.presets[cls.default_preset])
    # Hover thrust grows by 0.3 kg * g (1e-12 N: arithmetic), and the gains move by more than 1 %.
    assert b.linear_design.u_e[0] - a.linear_design.u_e[0] == pytest.approx(0.3 * params.g, abs=1e-12)
    assert np.abs(b.K - a.K).max() > 0.01 * np.abs(a.K).max()
    assert np.abs(b.L - a.L).max() > 0.01 * np.abs(a.L).max()



# --- closed loop on the MuJoCo plant -------------------------------------------------------------

# design3-as-run is the thesis's own design 3 (docs/thesis.md): on the rig with real motors it flips the
# quadrotor on scenario 3 (tested below), so it is not one of the presets that settle everywhere.
CASES = [("pole-placement", p) for p in PP_PRESETS] + [("lqr", p) for p in LQR_PRESETS if p != "design3-as-run"]
SETTLE_TOL = 0.005  # [m] the criterion: within 5 mm of the reference
SETTLED_WINDOW = 2.0  # [s] the error must stay within SETTLE_TOL over the last 2 s of the 20 s run


@pytest.fixture(scope="module")
def sim():
    from uavrig import sim as sim_module

    return sim_module


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2", "scenario3"])
@pytest.mark.parametrize(("controller", "preset"), CASES)
def test_every_preset_settles_on_the_mujoco_plant(sim, controller: str, preset: str, scenario: str) -> None:
    res = sim.run(scenario, controller, preset=preset)
    m = res.metrics
    assert not m["diverged"] and m["complete"], m.get("message")
    assert m["travel_limit_steps"] == 0  # never touched the 1 m travel limits
    last = res.t >= res.t[-1] - SETTLED_WINDOW
    err = np.abs(res.x[last, :2] - res.reference[last]).max()
    assert err < SETTLE_TOL, f"{controller}/{preset} on {scenario}: {err * 1e3:.2f} mm off in the last 2 s"
    assert np.all(np.isfinite(res.x_hat)) and np.all(np.isfinite(res.x_int))  # estimate and integrator logged
    assert res.meta["preset"] == preset and "form" in res.meta["estimator"]


def test_design3_as_run_flips_the_rig_with_real_motors(sim) -> None:
    """The weights the thesis ran (R = 0.0005 I) ask for up to 224 N on scenario 3; clipped to the motors, the
    quadrotor turns over (theta beyond half a turn) about 2 s in. On scenarios 1 and 2 it settles."""
    res = sim.run("scenario3", "lqr", preset="design3-as-run")
    assert res.metrics["diverged"] and "beyond half a turn" in res.meta["message"]


@pytest.mark.parametrize("controller", ["pole-placement", "lqr"])
def test_heavier_load_through_the_scenario(sim, controller: str) -> None:
    """The heavy scenario's params override (m1 = 0.6 kg) reaches the design and the plant."""
    from uavrig.registry import load_controller_class
    from uavrig.scenario.schema import load_scenario

    cls = load_controller_class(controller)
    light, heavy = sim.make_design(load_scenario("scenario3")), sim.make_design(load_scenario("heavy"))
    a = cls(light, cls.presets[cls.default_preset])
    b = cls(heavy, cls.presets[cls.default_preset])
    assert heavy.params.m1 == 0.6 and np.abs(b.K - a.K).max() > 0.01 * np.abs(a.K).max()  # gains move > 1 %
    res = sim.run("heavy", controller)
    assert not res.metrics["diverged"]
    assert np.abs(res.x[-1, :2] - res.reference[-1]).max() < SETTLE_TOL  # settles with the heavy load too


def test_anti_windup_and_current_form_are_what_keep_the_thesis_presets_stable(sim) -> None:
    """The two loop choices documented in docs/controllers.md, checked on the runs that motivated them."""
    assert not sim.run("scenario3", "lqr", preset="design2").metrics["diverged"]
    assert sim.run("scenario3", "lqr", preset="design2", overrides={"anti_windup": "none"}).metrics["diverged"]
    assert not sim.run("scenario1", "pole-placement", preset="poles3").metrics["diverged"]
    assert sim.run("scenario1", "pole-placement", preset="poles3",
                   overrides={"observer_form": "predictor"}).metrics["diverged"]


def test_poles3_on_swing_is_limited_by_the_motors(sim) -> None:
    """docs/controllers.md: poles3 loses the 0.3 rad swing because the motors cannot give the moment it asks for.

    With the real 17.65 N motors it diverges; the same design on motors that never saturate holds the
    origin. So the loss is the preset's demand against the motor limits, not the observer or the design.
    """
    from uavrig.scenario.schema import Scenario, load_scenario

    limited = sim.run("swing", "pole-placement", preset="poles3")
    assert limited.metrics["diverged"] and limited.metrics["saturated_fraction"] > 0.5
    raw = dict(load_scenario("swing").raw)
    unlimited = sim.run(Scenario.from_dict({**raw, "params": {"thrust_max": 500.0}}, source="swing, big motors"),
                        "pole-placement", preset="poles3")
    m = unlimited.metrics
    # the total thrust stays below the real motors' 2 x 17.65 N: it is the moment they could not give
    assert not m["diverged"] and m["peak_T"] < 2 * 17.65
    # a single sample touches the lower limit (0 N: a propeller does not pull); exact count of 300 samples
    assert m["saturated_fraction"] <= 1 / 300
    # it asks for more moment than the real motors give at hover, a1 (2 thrust_max - (m1+m2+m3) g) = 3.48 N m
    assert m["peak_abs_M_cmd"] > 3.48
    assert max(m["final_error"].values()) < SETTLE_TOL  # and then holds the origin (the 5 mm)


def test_poles_move_with_the_sample_period(params: Params) -> None:
    """poles_Ts: poles given for 0.05 s are placed at z**(Ts / 0.05), the same continuous-time dynamics."""
    from uavrig.controllers.pole_placement import map_poles

    fast = DesignModel(params=params, linear=linearize(params, Ts=0.025), Ts=0.025)
    preset = PolePlacementController.presets["poles3"]
    ctrl = PolePlacementController(fast, preset)
    p = _linear.parse_complex_list(preset["poles"], "poles", 10)
    want = np.sqrt(p)  # ratio 0.5, principal branch: conjugate pairs stay pairs
    assert match_poles(ctrl.poles()["closed loop"], want) < POLE_TOL  # tolerance: see POLE_TOL above
    assert match_poles(ctrl.poles()["observer"], np.sqrt(0.2 * p[:8])) < POLE_TOL
    # the same continuous-time poles: ln(z) / Ts agrees (1e-9 rad/s: float64 round-off of log and sqrt)
    nonzero = p != 0
    s0 = np.sort_complex(np.log(p[nonzero]) / 0.05)
    s1 = np.sort_complex(np.log(want[nonzero]) / 0.025)
    assert np.abs(s0 - s1).max() < 1e-9
    # poles given for the run's own Ts are placed as given
    same = PolePlacementController(fast, {**preset, "poles_Ts": 0.025})
    assert match_poles(same.poles()["closed loop"], p) < POLE_TOL
    assert np.array_equal(map_poles(p, 1.0), p)
    with pytest.raises(ValueError, match="negative real poles"):
        map_poles(np.array([-0.5, 0.5]), 0.5)
    with pytest.raises(ValueError, match="'poles_Ts': expected a positive number"):
        PolePlacementController(fast, {**preset, "poles_Ts": 0})


def test_thesis_poles_at_a_faster_sample_period_on_the_mujoco_plant(sim) -> None:
    """At Ts = 0.02 s the mapped poles1 settles scenario 3 as at 0.05 s; the unmapped z-plane poles diverge."""
    from uavrig.scenario.schema import Scenario, load_scenario

    sc = Scenario.from_dict({**load_scenario("scenario3").raw, "Ts": 0.02}, source="scenario3 at 50 Hz")
    m = sim.run(sc, "pole-placement", preset="poles1").metrics
    assert not m["diverged"] and max(m["final_error"].values()) < SETTLE_TOL
    # the same continuous dynamics: settling in x within 0.2 s of the 2.41 s at Ts = 0.05 (docs table;
    # 0.2 s leaves room for the different sampling of the same response)
    assert abs(m["settling_time"]["x"] - 2.41) < 0.2
    assert sim.run(sc, "pole-placement", preset="poles1", overrides={"poles_Ts": 0.02}).metrics["diverged"]
