"""NMPC: constraints in closed loop, KKT of one OCP against IPOPT, fallback, EKF, cache.

Most tests use the preset n4 (N = 4): its compiled functions build in seconds on a cold cache and
are then shared through the cache by every test here. The long horizons run in the slow tests.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest
from uavrig.controllers.nmpc import PRESETS, NMPCController

from uavrig import coords, sim
from uavrig.controller import DesignModel, Status
from uavrig.model.equations import discrete_model
from uavrig.model.linearize import linearize
from uavrig.model.plant import Plant
from uavrig.nmpc import cache
from uavrig.nmpc.ekf import EKF, EKFSettings
from uavrig.nmpc.ocp import OCP, X_MAX, OCPSettings, QPResult, stage_function
from uavrig.params import Params
from uavrig.scenario.schema import load_scenario

FAST = "n4"
# Slack on bounds: the QP's interior point stops within ~1e-9 of a bound and the controller clips
# that round-off away; 1e-6 is the tolerance, far above round-off and far below any real
# violation (a violated bound would be off by a sizeable fraction of a newton).
BOUND_TOL = 1e-6


@pytest.fixture(scope="module")
def design(params: Params) -> DesignModel:
    return DesignModel(params=params, linear=linearize(params, Ts=0.05, source="analytic"), Ts=0.05)


def _controller(design: DesignModel, preset: str = FAST, **overrides: object) -> NMPCController:
    return NMPCController(design, {**PRESETS[preset], **overrides})


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2", "scenario3"])
def test_box_inputs_and_states_stay_in_bounds(scenario: str) -> None:
    res = sim.run(scenario, "nmpc", preset=FAST)
    for u in (res.u_cmd, res.u_applied):
        assert np.all(np.abs(u[:, 0]) <= 35.0 + BOUND_TOL)
        assert np.all(np.abs(u[:, 1]) <= 1.0 + BOUND_TOL)
    # The eq. 64 state bounds are hard constraints of the OCP; the true state honours them too.
    assert np.all(np.abs(res.x) <= np.array(X_MAX) + BOUND_TOL)
    assert np.all(res.values["state_bound_excess"] <= BOUND_TOL)
    assert np.nansum(res.values["solver_failed"]) == 0
    assert res.metrics["outside_bounds_fraction"] == 0.0  # also between samples (fine grid)
    assert set(res.metrics["solve_time_ms"]) >= {"median", "p95", "max"}
    assert res.metrics["solver_failures"] == 0 and "budget_overruns" in res.metrics
    # Tracking: the 0.5 m steps settle well inside 20 s; 5 mm is 1 % of the step (n4 is the
    # sluggish horizon, its final error is about 1e-4 m).
    assert np.linalg.norm(res.x[-1, :2] - res.reference[-1]) < 5e-3


def test_motor_set_keeps_each_motor_in_range(params: Params) -> None:
    res = sim.run("scenario3", "nmpc", preset=FAST, overrides={"input_set": "motors"})
    motors = np.array([coords.motors_from_input(u, params.a1) for u in res.u_cmd])
    # The commanded motor thrusts themselves lie in 0..thrust_max, so the plant never clips.
    assert motors.min() >= -BOUND_TOL
    assert motors.max() <= params.thrust_max + BOUND_TOL
    assert np.all(res.motors >= 0.0) and np.all(res.motors <= params.thrust_max)
    np.testing.assert_allclose(res.u_applied, res.u_cmd, atol=1e-9)  # no clipping happened: equal to round-off
    assert np.all(np.abs(res.x) <= np.array(X_MAX) + BOUND_TOL)
    assert np.linalg.norm(res.x[-1, :2] - res.reference[-1]) < 5e-3  # as in the box test


def _kkt_case(ocp: OCP) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.array([0.1, -0.05, 0.1, -0.15, 0.2, 0.0, 0.3, -0.2])
    r = ocp.reference_vector(lambda t: np.array([0.5, 0.5]), 0.0)
    return x0, r


@pytest.mark.parametrize("input_set", ["box", "motors"])
def test_ocp_solution_satisfies_kkt_and_matches_ipopt(params: Params, input_set: str,
                                                      ipopt_baseline: ModuleType) -> None:
    ocp = OCP(params, OCPSettings(N=4, input_set=input_set))
    x0, r = _kkt_case(ocp)
    sol = ocp.solve(x0, r, tol=1e-10)
    assert sol.ok, sol.status
    kkt = ocp.kkt_residual(sol.w, r, sol.lam_g, sol.lam_x)
    # Gradient entries are O(1e3) (weights 100, gamma 20): 1e-6 is ~1e-9 relative, well above the
    # converged Newton round-off seen (1e-10) and far below a wrong multiplier.
    assert kkt["stationarity"] < 1e-6
    assert kkt["feasibility"] < 1e-9  # the gaps close to machine precision at a converged SQP
    assert kkt["bounds"] == 0.0
    assert kkt["complementarity"] < 1e-6
    ipopt = ipopt_baseline.IpoptOCP(ocp, ipopt_options={"ipopt.tol": 1e-10})
    ok, w_ip, _, _ = ipopt.solve(x0, r)
    assert ok
    # IPOPT's interior point keeps ~1e-7 away from active bounds (the thrust sits at 35 N), so the
    # two solutions agree to about that: 1e-4 on any variable, 1e-6 relative in the cost.
    np.testing.assert_allclose(sol.w, w_ip, atol=1e-4)
    assert abs(ocp.cost(sol.w, r) - ocp.cost(w_ip, r)) <= 1e-6 * ocp.cost(w_ip, r)
    v = ocp.decision_inputs(sol.w)
    assert np.any(np.isclose(v, ocp.v_lo) | np.isclose(v, ocp.v_hi)), "the case should have an active bound"


def test_compiled_and_uncompiled_functions_agree(params: Params) -> None:
    a = OCP(params, OCPSettings(N=4), compile=True)
    if not a.compiled:  # no C compiler: both would run in CasADi's VM and the comparison could not fail
        pytest.skip("no C compiler here")
    b = OCP(params, OCPSettings(N=4), compile=False)
    assert not b.compiled
    rng = np.random.default_rng(0)
    w = rng.normal(size=a.nw) * 0.1
    r = rng.normal(size=2 * 5)
    for ma, mb in zip(a.lin(w, r), b.lin(w, r), strict=True):
        np.testing.assert_allclose(np.array(ma), np.array(mb), rtol=1e-12, atol=1e-12)  # same C maths


def _functions_of(ocp: OCP) -> list:
    return list(ocp.functions)


@pytest.mark.parametrize("input_set", ["box", "motors"])
def test_parametric_build_serves_every_parameter_set(params: Params, input_set: str) -> None:
    """One parametric library for two parameter sets, giving each set's own numbers.

    The parameters are an input of the generated code, so its source (the cache key) is the same
    for both sets; the compiled parametric functions evaluated with the other set's vector agree
    with that set's constants-folded functions (uncompiled) to round-off: the same arithmetic, only
    reordered or fused by the C compiler (1e-12 on entries of order 1-100, as compiled against
    uncompiled above).
    """
    import casadi as ca

    other = params.replace(m1=0.55, c_y=0.7, c_phi=0.02, I_S1=0.05, a1=0.2, thrust_max=19.0)
    s = OCPSettings(N=4, input_set=input_set)
    sources = {
        cache.generated_source(_functions_of(OCP(p, s, compile=False, parametric=True))) for p in (params, other)
    }
    assert len(sources) == 1
    absolute = params.replace(phi_damping="absolute")  # a structural entry: built into the code
    assert cache.generated_source(_functions_of(OCP(absolute, s, compile=False, parametric=True))) not in sources
    par = OCP(other, s, parametric=True)
    baked = OCP(other, s, compile=False)
    if not par.compiled:
        pytest.skip("no C compiler here")
    rng = np.random.default_rng(1)
    w = baked.initial_guess(np.zeros(8)) + 0.1 * rng.normal(size=baked.nw)
    r, r2 = rng.normal(size=10), rng.normal(size=10)
    c1, w1, d1 = par.shift_prepare(w, r, r2)
    c2, w2, d2 = baked.shift_prepare(w, r, r2)
    assert abs(c1 - c2) <= 1e-12 * abs(c2)
    for ma, mb in zip((w1, *d1, *par.lin(w, r)), (w2, *d2, *baked.lin(w, r)), strict=True):
        np.testing.assert_allclose(np.array(ca.densify(ma)), np.array(ca.densify(mb)), rtol=1e-12, atol=1e-12)
    e_par, e_baked = EKF(other, parametric=True), EKF(other, compile=False)
    for e in (e_par, e_baked):
        e.reset(np.array([0.1, -0.2, 0.05, 0.1, 0.3, 0.0, -0.2, 0.4]))
    np.testing.assert_allclose(e_par.predict(np.array([14.0, 0.1])), e_baked.predict(np.array([14.0, 0.1])),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(e_par.P, e_baked.P, rtol=1e-12, atol=1e-15)


def test_parametric_closed_loop_equals_constants_folded(params: Params) -> None:
    """Scenario 3 with the parametric build (the default) and with the parameters as constants.

    Measured: the commands differ by 2.5e-12 N at most (n4; 6e-8 N for n30 on scenario 1, where
    HPIPM's stopping point amplifies the round-off); 1e-6 (the bound tolerance above) leaves a wide
    margin while any real difference of the model would be far above it.
    """
    sc = load_scenario("scenario3")
    sc = sc.replace(duration=4.0)
    a = sim.run(sc, "nmpc", preset=FAST)
    b = sim.run(sc, "nmpc", preset=FAST, overrides={"parametric": False, "compile": False})
    assert np.max(np.abs(a.u_cmd - b.u_cmd)) <= 1e-6
    assert np.max(np.abs(a.x - b.x)) <= 1e-6


@pytest.mark.parametrize("path", ["fused", "direct"])
@pytest.mark.parametrize("input_set", ["box", "motors"])
def test_fast_paths_equal_the_separate_calls(design: DesignModel, params: Params, input_set: str, path: str) -> None:
    """The step's two fast paths give the separate calls' inputs.

    ``fused``: the work around the QP in two compiled calls (uavrig.nmpc.rti); ``direct``: the same
    compiled code on numpy buffers and HPIPM through its C API (uavrig.nmpc.direct). The same
    arithmetic composed differently (the C compiler may fuse a multiply-add): measured 0 to 7e-10 N
    on n30 (the direct path: 0, bit for bit with the fused one); 1e-6 N as in the closed-loop test
    above. Each path is checked to be the one taken on every step but the first (which prepares on
    the spot), the separate controller to have neither.
    """
    fast = _controller(design, input_set=input_set, qp_interface="casadi" if path == "fused" else "direct")
    fast._warmed = True  # no throw-away steps in the count (the warm-up is tested below)
    separate = _controller(design, input_set=input_set, qp_interface="casadi")
    separate._fused = None
    owner = fast._fused if path == "fused" else fast._direct
    if owner is None:
        pytest.skip("no C compiler here")
    calls = {"n": 0}
    real_advance = owner.advance

    def counted(*args: object) -> object:
        calls["n"] += 1
        return real_advance(*args)

    owner.advance = counted  # type: ignore[method-assign]
    ua, _ = _manual_loop(fast, params, 40)
    ub, _ = _manual_loop(separate, params, 40)
    assert calls["n"] == 39
    assert np.max(np.abs(np.array(ua) - np.array(ub))) <= 1e-6


def test_direct_path_falls_back_and_hands_its_state_back(design: DesignModel, params: Params) -> None:
    """HPIPM's C API path: a raised QP and a failed status take the previous plan's next input,
    and a step at an unprepared time continues on the CasADi path from the direct path's state."""
    ctrl = _controller(design, budget_fraction=1e9)
    if ctrl._direct is None:
        pytest.skip("no C compiler here")
    ctrl._warmed = True  # call n of the solver is step n (no throw-away steps; the warm-up is tested below)
    real = ctrl._direct.solve_qp
    calls = {"n": 0}
    plans: list[np.ndarray] = []

    def flaky() -> tuple[int, int]:
        calls["n"] += 1
        plans.append(ctrl.plan()[1])  # the warm start's inputs: the previous plan shifted
        if calls["n"] == 9:
            raise RuntimeError("injected solver crash")
        status, iters = real()
        return (1, iters) if calls["n"] == 10 else (status, iters)

    ctrl._direct.solve_qp = flaky  # type: ignore[method-assign]
    us, infos = _manual_loop(ctrl, params, 20)
    failed = [i for i, inf in enumerate(infos) if inf.values["solver_failed"]]
    assert failed == [9, 10] and ctrl.failures == 2  # step 0 prepares on the spot: call n is step n
    assert "injected solver crash" in infos[9].message and "HPIPM status 1" in infos[10].message
    np.testing.assert_array_equal(us[9], plans[8][0])  # exact: the same numbers
    np.testing.assert_array_equal(us[10], plans[9][0])
    np.testing.assert_array_equal(plans[9][0], plans[8][1])
    # a step at another time leaves the direct path with its estimate and plan (no error, a finite input)
    w_direct = ctrl._direct.plan
    x_direct = ctrl._direct.x_pred.copy()
    u = ctrl.step(20 * 0.05 + 0.01, infos[-1].x_hat[:4])
    assert not ctrl._direct_live and np.all(np.isfinite(u)) and ctrl.info().status is Status.OK
    # the CasADi path started from the direct path's plan and prediction (exact copies), not afresh
    assert ctrl.ekf.P_dm.shape == (8, 8)
    np.testing.assert_array_equal(np.array(ctrl._leave_state[0]).ravel(), x_direct)
    np.testing.assert_array_equal(np.array(ctrl._leave_state[1]).ravel(), w_direct)


def test_stage_jacobian_equals_ad_of_the_rk4_step(params: Params) -> None:
    """The variational RK4 / implicit model Jacobian is the derivative CasADi's AD gives of F itself."""
    import casadi as ca

    G = coords.mixer_matrix(params.a1)
    for gm in (None, G):
        FJ = stage_function(params, 0.05, 2, gm)
        F = discrete_model(params, 0.05, 2, gm)
        x, v = ca.SX.sym("x", 8), ca.SX.sym("v", 2)
        xn = F(x, v)
        AD = ca.Function("AD", [x, v], [xn, ca.jacobian(xn, ca.vertcat(x, v))])
        rng = np.random.default_rng(3)
        for _ in range(5):
            xv = rng.uniform(-1, 1, 8) * np.array(X_MAX) * 0.8
            vv = (np.array(params.u_hover) if gm is None else np.full(2, 0.5 * params.u_hover[0])) + rng.normal(size=2)
            (x1, J1), (x2, J2) = FJ(xv, vv), AD(xv, vv)
            # Same maths, other operation order: round-off only (entries are O(1); 6e-15 seen).
            np.testing.assert_allclose(np.array(x1), np.array(x2), rtol=0, atol=1e-12)
            np.testing.assert_allclose(np.array(J1), np.array(J2), rtol=0, atol=1e-12)


def test_reference_is_previewed_over_the_horizon(params: Params) -> None:
    ocp = OCP(params, OCPSettings(N=4), compile=False)

    def ref(t: float) -> np.ndarray:
        return np.array([0.0, 0.0]) if t < 1.0 - 1e-9 else np.array([0.5, 0.2])

    r = ocp.reference_vector(ref, 0.9).reshape(5, 2)
    np.testing.assert_array_equal(r[:2], [[0, 0], [0, 0]])  # t = 0.9, 0.95
    np.testing.assert_array_equal(r[2:], [[0.5, 0.2]] * 3)  # t = 1.0 .. 1.1: the step is seen ahead


def _manual_loop(ctrl: NMPCController, params: Params, steps: int) -> tuple[list[np.ndarray], list]:
    plant = Plant(params, scene=False)
    ctrl.reset(lambda t: np.array([0.5, 0.5]))
    us, infos = [], []
    for k in range(steps):
        u = ctrl.step(k * 0.05, plant.measure())
        us.append(u)
        infos.append(ctrl.info())
        plant.apply(u)
        plant.step(50)
    return us, infos


def test_injected_solver_failures_fall_back_to_the_previous_plan(design: DesignModel, params: Params) -> None:
    # No time budget: on a busy machine a slow first step (the QP plugin loads) would otherwise take
    # the overrun fallback and make this test depend on the wall clock. The CasADi path (its _qp
    # seam); the direct path's fallback is tested below.
    ctrl = _controller(design, budget_fraction=1e9, qp_interface="casadi")
    ctrl._warmed = True  # call n of the QP is step n (no throw-away steps; the warm-up is tested below)
    real_qp = ctrl._qp
    calls = {"n": 0}
    plans: list[np.ndarray] = []

    def flaky(data: tuple, w: object, x0: object) -> QPResult:
        calls["n"] += 1
        plans.append(ctrl.ocp.inputs(w))  # the warm start = the previous plan shifted
        if calls["n"] == 10:
            raise RuntimeError("injected solver crash")
        if calls["n"] == 11:
            res = real_qp(data, w, x0)
            res.ok, res.status = False, "injected failure"
            return res
        return real_qp(data, w, x0)

    ctrl._qp = flaky  # type: ignore[method-assign]
    us, infos = _manual_loop(ctrl, params, 30)
    failed = [i for i, inf in enumerate(infos) if inf.values["solver_failed"]]
    assert failed == [9, 10]
    assert [infos[i].status for i in failed] == [Status.FALLBACK, Status.FALLBACK]
    assert ctrl.failures == 2
    # The status says what failed.
    assert "injected solver crash" in infos[9].message and "injected failure" in infos[10].message
    # Step 9 applies the first input of the shifted plan, i.e. the previous plan's next input;
    # step 10 (the plan shifted once more) the one after it. Exact: the same numbers are used.
    np.testing.assert_array_equal(us[9], plans[9][0])
    np.testing.assert_array_equal(us[10], plans[10][0])
    np.testing.assert_array_equal(plans[10][0], plans[9][1])
    assert all(inf.status is Status.OK for i, inf in enumerate(infos) if i not in failed)
    assert np.all(np.isfinite(us))
    X, U = ctrl.plan()  # the shifted plan the next step starts from: N + 1 states, N inputs (n4)
    assert X.shape == (5, 8) and U.shape == (4, 2)


def test_budget_overrun_is_counted_and_falls_back(design: DesignModel, params: Params) -> None:
    ctrl = _controller(design, budget_fraction=1e-9)  # every step is over a 50 ns budget
    us, infos = _manual_loop(ctrl, params, 5)
    assert ctrl.overruns == 5
    assert all(inf.values["budget_overrun"] == 1.0 for inf in infos)
    assert all(inf.status is Status.FALLBACK for inf in infos)
    np.testing.assert_allclose(us[0], params.u_hover, atol=1e-12)  # no plan yet: hover, stated fallback
    assert all(inf.values["solver_failed"] == 0.0 for inf in infos)


def test_ekf_converges_to_the_true_state_noise_free(design: DesignModel, params: Params) -> None:
    # The loop is closed by the NMPC on the true state, so the EKF under test only watches y and u.
    ctrl = _controller(design, estimator="truth")
    ctrl.reset(lambda t: np.array([0.3, 0.2]))
    plant = Plant(params, scene=False)
    x0 = np.array([0.05, -0.02, 0.1, -0.2, 0.2, -0.2, 0.5, -0.6])  # the filter assumes rest: wrong rates
    plant.reset(x0)
    ekf = EKF(params)
    err = []
    for k in range(120):
        ekf.update(plant.measure())
        err.append(np.abs(ekf.x - plant.state()))
        ctrl.observe_true_state(plant.state())
        u = ctrl.step(k * 0.05, plant.measure())
        ekf.predict(plant.apply(u))
        plant.step(50)
    err = np.array(err)
    assert plant.events.limit_steps == 0  # stayed inside the travel (the model has no end stops)
    assert err[0, 4:].max() > 0.2  # it starts wrong by the initial rates
    # The error decays with a time constant of about 1.3 s (the default tuning): after 5.5-6 s it is
    # about 1e-5; 1e-4 is 1/6000 of the initial error and 100x the model/integration mismatch
    # (RK4 x2 against MuJoCo's RK4 at 1 ms, ~1e-6 per sample).
    assert err[-10:].max() < 1e-4


def test_truth_estimator_asks_for_the_true_state(design: DesignModel) -> None:
    ctrl = _controller(design, estimator="truth")
    assert ctrl.wants_true_state
    ctrl.reset(lambda t: np.array([0.0, 0.0]))
    x = np.array([0.01, 0, 0, 0, 0, 0, 0, 0])
    ctrl.observe_true_state(x)
    ctrl.step(0.0, np.zeros(4))
    np.testing.assert_array_equal(ctrl.info().x_hat, x)
    assert not _controller(design).wants_true_state
    res = sim.run("scenario3", "nmpc", preset=FAST, overrides={"estimator": "truth"})
    assert res.meta["estimator"] == "truth (study only)"
    np.testing.assert_array_equal(res.x_hat, res.x)  # the controller used exactly the true state


def test_settings_are_validated(design: DesignModel) -> None:
    with pytest.raises(ValueError, match="horizon_length"):
        _controller(design, horizon_length=3)
    with pytest.raises(ValueError, match="input_set"):
        _controller(design, input_set="cone")
    with pytest.raises(ValueError, match="'Q'"):
        _controller(design, Q=[1, 2, 3])
    with pytest.raises(ValueError, match="estimator"):
        _controller(design, estimator="luenberger")
    with pytest.raises(ValueError, match="'budget_fraction'"):
        _controller(design, budget_fraction=True)
    with pytest.raises(ValueError, match="'sqp_tol'"):
        _controller(design, sqp_tol="abc")
    with pytest.raises(ValueError, match="'sqp_iterations'"):
        _controller(design, sqp_iterations=True)
    # Booleans are not numbers (YAML's true is not 1), and the EKF's limits hold inside 'ekf'.
    with pytest.raises(ValueError, match="setting 'N': expected an integer >= 1 and <= 200, got a boolean"):
        _controller(design, N=True)
    with pytest.raises(ValueError, match="setting 'gamma': expected a finite number > 0, got a boolean"):
        _controller(design, gamma=True)
    with pytest.raises(ValueError, match="ekf: setting 'p0_velocity': expected a finite number > 0"):
        _controller(design, ekf={"p0_velocity": -3})
    with pytest.raises(ValueError, match="setting 'substeps': expected an integer >= 1 and <= 20, got 0"):
        EKFSettings(substeps=0)
    with pytest.raises(ValueError, match="setting 'p0_velocity'"):
        EKFSettings(p0_velocity=-3)


def test_cli_refuses_a_boolean_horizon_naming_the_key(capsys: pytest.CaptureFixture[str]) -> None:
    from uavrig.cli import main

    assert main(["sim", "scenario3", "--ctrl", "nmpc", "--set", "N=true"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrig: error:") and "setting 'N'" in err[0], err


def test_presets_match_the_thesis() -> None:
    assert NMPCController.default_preset == "n30"
    assert [PRESETS[p]["N"] for p in ("n4", "n8", "n30", "q1", "q2", "q3")] == [4, 8, 30, 12, 12, 12]
    assert PRESETS["q3"]["Q"] == [80, 80, 200, 200, 20, 20, 20, 20]
    thesis = ("n4", "n8", "n30", "q1", "q2", "q3")  # the robust preset is not the thesis's (test_nmpc_robust.py)
    assert all(PRESETS[p]["gamma"] == 20.0 and PRESETS[p]["input_set"] == "box" for p in thesis)


def test_cache_builds_once_and_works_without_compiler(
    tmp_path: object, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import casadi as ca

    monkeypatch.setenv("UAVRIG_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 2)
    fn = ca.Function("uavrig_test_fn", [x], [ca.sin(x) * x[0]])
    f1, ok1 = cache.compiled(fn, label="test")
    err1 = capsys.readouterr().err
    f2, ok2 = cache.compiled(fn, label="test")
    err2 = capsys.readouterr().err
    if cache.find_compiler() is None:
        pytest.skip("no C compiler here")
    assert ok1 and ok2 and "building" in err1 and "building" not in err2
    np.testing.assert_allclose(np.array(f2([0.3, -1.0])), np.array(fn([0.3, -1.0])), rtol=1e-14)
    monkeypatch.setattr(cache, "_warned_no_compiler", False)
    monkeypatch.setenv("UAVRIG_NO_COMPILE", "1")
    f3, ok3 = cache.compiled(fn, label="test")
    assert not ok3 and f3 is fn and "UAVRIG_NO_COMPILE" in capsys.readouterr().err
    monkeypatch.setattr(cache, "_warned_no_compiler", False)
    monkeypatch.delenv("UAVRIG_NO_COMPILE")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    f4, ok4 = cache.compiled(fn, label="test")
    err4 = capsys.readouterr().err
    assert not ok4 and f4 is fn and "no-such-cc" in err4 and "was not found" in err4


def test_cache_key_follows_the_problem(params: Params) -> None:
    """Equal problems share an artifact; a changed number (a weight) or horizon gives a new key."""
    src = {
        name: cache.generated_source(OCP(params, OCPSettings(N=n, Q=q), compile=False).lin)
        for name, n, q in (("a", 4, (1.0,) * 8), ("a2", 4, (1.0,) * 8), ("q", 4, (2.0,) * 8), ("n", 5, (1.0,) * 8))
    }
    key = {name: cache.artifact_key(s, "gcc", cache.DEFAULT_FLAGS) for name, s in src.items()}
    assert key["a"] == key["a2"]
    assert len({key["a"], key["q"], key["n"]}) == 3
    assert cache.artifact_key(src["a"], "clang", cache.DEFAULT_FLAGS) != key["a"]


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["n30", "n8", "q1", "q2", "q3"])
def test_presets_closed_loop_scenario3(preset: str) -> None:
    res = sim.run("scenario3", "nmpc", preset=preset)
    assert np.all(np.abs(res.u_cmd[:, 0]) <= 35.0 + BOUND_TOL)
    assert np.all(np.abs(res.u_cmd[:, 1]) <= 1.0 + BOUND_TOL)
    assert np.all(np.abs(res.x) <= np.array(X_MAX) + BOUND_TOL)
    assert np.nansum(res.values["solver_failed"]) == 0
    assert np.linalg.norm(res.x[-1, :2] - res.reference[-1]) < 5e-3  # settled: 1 % of the step


@pytest.mark.slow
def test_n30_ocp_kkt_against_ipopt(params: Params, ipopt_baseline: ModuleType) -> None:
    ocp = OCP(params, OCPSettings(N=30))
    x0, r = _kkt_case(ocp)
    sol = ocp.solve(x0, r, tol=1e-10)
    assert sol.ok
    kkt = ocp.kkt_residual(sol.w, r, sol.lam_g, sol.lam_x)
    assert kkt["stationarity"] < 1e-6 and kkt["feasibility"] < 1e-9  # as in the N = 4 test
    ok, w_ip, _, _ = ipopt_baseline.IpoptOCP(ocp, ipopt_options={"ipopt.tol": 1e-10}).solve(x0, r)
    assert ok
    np.testing.assert_allclose(sol.w, w_ip, atol=1e-4)  # as in the N = 4 test


def test_cache_rebuilds_a_corrupt_artifact(
    tmp_path: object, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import casadi as ca

    if cache.find_compiler() is None:
        pytest.skip("no C compiler here")
    monkeypatch.setenv("UAVRIG_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 1)
    fn = ca.Function("uavrig_test_corrupt", [x], [2 * x])
    cache.compiled(fn, label="test")
    (lib,) = cache.cache_dir().glob("uavrig_test_corrupt_*.so")
    lib.write_bytes(b"not a library")
    capsys.readouterr()
    f2, ok = cache.compiled(fn, label="test")
    assert ok and "rebuilding" in capsys.readouterr().err
    assert float(f2(3.0)) == 6.0  # exact: 2 * 3 in floating point


def test_an_infeasible_step_falls_back_with_a_clear_status(design: DesignModel) -> None:
    """A real infeasible OCP, no injection: x = 0.99 m moving at 1.99 m/s must leave the 1 m bound at x_1."""
    ctrl = _controller(design, estimator="truth")
    ctrl.reset(lambda t: np.array([0.5, 0.5]))
    for k, x in enumerate([np.zeros(8), np.array([0.99, 0, 0, 0, 1.99, 0, 0, 0])]):
        ctrl.observe_true_state(x)
        u = ctrl.step(0.05 * k, x[:4])
        info = ctrl.info()
    assert info.status is Status.FALLBACK and info.values["solver_failed"] == 1.0 and ctrl.failures == 1
    assert "QP failed" in info.message and "HPIPM status" in info.message, info.message
    assert np.all(np.isfinite(u))


def test_warm_up_leaves_the_run_unchanged_bit_for_bit(design: DesignModel) -> None:
    """The first reset's throw-away steps change nothing the run sees: the same commands and
    estimates as a controller that skipped them (tolerance 0: it is the same computation). A huge
    budget takes the wall clock out of it (a late solve would fall back)."""
    from uavrig.rig import Rig, make_plant

    sc = load_scenario("scenario3").replace(duration=2.0)
    runs = []
    for warm in (True, False):
        ctrl = _controller(design, budget_fraction=1e6)
        ctrl._warmed = not warm  # False: the first reset warms up; True: as if it had already
        entered = {"n": 0}
        if ctrl._direct is not None:
            real_advance = ctrl._direct.advance

            def counted(*args: object, real=real_advance, n=entered) -> object:
                n["n"] += 1
                return real(*args)

            ctrl._direct.advance = counted  # type: ignore[method-assign]
        ctrl.reset(sc.reference)
        assert ctrl.warm_up_error == ""
        if ctrl._direct is not None:  # the warm-up's second step went through the direct path
            assert entered["n"] == (1 if warm else 0)
        rig = Rig(sc, make_plant(sc))
        sim.drive(rig, ctrl, {}, name="nmpc")
        runs.append(rig.result({}))
        ctrl.close()
    np.testing.assert_array_equal(runs[0].u_cmd, runs[1].u_cmd)
    np.testing.assert_array_equal(runs[0].x_hat, runs[1].x_hat)
    assert runs[0].complete and runs[0].t.size == 40


def test_close_frees_the_direct_path_and_the_controller_still_steps(design: DesignModel, params: Params) -> None:
    """close() frees HPIPM's workspace (once: a second close is harmless) and hands the state back,
    so a later step runs on CasADi's interface; a solve on the freed object raises, never reads freed memory."""
    ctrl = _controller(design, budget_fraction=1e9)
    if ctrl._direct is None:
        pytest.skip("no C compiler here")
    _manual_loop(ctrl, params, 5)
    direct = ctrl._direct
    assert ctrl._direct_live
    ctrl.close()
    ctrl.close()
    assert ctrl._direct is None and not ctrl._direct_live and direct._handle is None
    with pytest.raises(TypeError):
        direct.solve_qp()
    u = ctrl.step(5 * 0.05, np.zeros(4))
    assert np.all(np.isfinite(u)) and ctrl.info().status is Status.OK


def _short(duration: float = 3.0):
    from uavrig.scenario.schema import Scenario

    sc = load_scenario("scenario3")
    return Scenario.from_dict({**sc.raw, "duration": duration, "name": sc.name}, source=f"scenario3, {duration} s")


@pytest.mark.slow  # each set-up compiles its own fused functions once (10-40 s each on a cold cache)
@pytest.mark.parametrize(("extra", "tol"), [
    ({"estimator": "truth"}, 0.0),
    ({"qp_options": {"iter_max": 30, "mode": "speed"}}, 0.0),
    ({"qp_options": {"warm_start": 1, "mode": "balance", "res_g_max": 1e-8, "pred_corr": 1}}, 0.0),
    ({"sqp_iterations": 3}, 1e-9),
])
def test_direct_path_serves_every_set_up(extra: dict, tol: float) -> None:
    """The true state, every HPIPM option and SQP iterations run on the direct path (its values say
    so: every sample but a run's first), with the CasADi path's inputs: bit for bit where the same
    compiled functions and the same QP run (the shim sets HPIPM's options as CasADi's interface
    does), to round-off for SQP iterations (the fused functions there against the separate ones:
    2.4e-12 N measured on n30; 1e-9 N as the issue's bound)."""
    if cache.find_compiler() is None:
        pytest.skip("no C compiler here: the direct path cannot be built")
    sc = _short()
    direct = sim.run(sc, "nmpc", preset=FAST, overrides=extra)
    slow = sim.run(sc, "nmpc", preset=FAST, overrides={**extra, "qp_interface": "casadi"})
    n = len(direct.t)
    assert direct.metrics["step_paths"] == {"casadi": 1, "direct": n - 1}
    assert "direct" not in slow.metrics["step_paths"]
    assert np.max(np.abs(direct.u_cmd - slow.u_cmd)) <= tol


def test_a_fallback_from_the_direct_path_warns_once(design: DesignModel, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without HPIPM's shim (no C compiler) the controller says so once per process, and names its path."""
    import uavrig.controllers.nmpc as mod

    monkeypatch.setattr(mod, "shim_library", lambda: None)
    monkeypatch.setattr(mod, "_warned", set())
    with pytest.warns(UserWarning, match="fused path runs instead of the direct one: no C compiler") as got:
        first = _controller(design)
        second = _controller(design)
    assert len([w for w in got if "direct one" in str(w.message)]) == 1
    assert first.path == second.path == "fused" and "no C compiler" in first.path_note
    chosen = _controller(design, qp_interface="casadi")  # the user's own choice: no warning, named
    assert chosen.path == "fused" and chosen.path_note == "qp_interface is 'casadi'"


def test_qp_snapshot_copies_the_qp_of_the_direct_path(design: DesignModel, params: Params) -> None:
    """DirectRTI.qp_snapshot (benchmarks/nmpc_qp_variants.py's seam): the shim's QP in its layout, copied."""
    ctrl = _controller(design, budget_fraction=1e9)
    if ctrl._direct is None:
        pytest.skip("no C compiler here")
    _manual_loop(ctrl, params, 5)
    d = ctrl._direct
    snap = d.qp_snapshot()
    N, nx, nu = snap["N"], snap["nx"], snap["nu"]
    nw = (N + 1) * nx + N * nu
    assert (N, nx, nu) == (ctrl.ocp.N, ctrl.ocp.nx, 2)
    assert snap["g"].size == snap["lbx"].size == snap["dw"].size == nw and snap["b"].size == N * nx
    assert snap["A"].size == snap["a_map"].size and snap["Qd"].size == (N + 1) * nx and snap["S"] is None
    np.testing.assert_array_equal(snap["lbx"][:nx], snap["ubx"][:nx])  # x_0's step fixed by equal bounds
    np.testing.assert_array_equal(snap["A"], d.A)
    snap["A"][:] = 0.0  # a copy: the shim's own buffer is untouched
    assert np.any(d.A != 0.0)


def test_the_baselines_explicit_stage_is_the_same_problem(params: Params, ipopt_baseline: ModuleType) -> None:
    """benchmarks/nmpc.py --baseline-stage explicit: the model's explicit-solve stage in IPOPT's OCP gives the
    thesis stage's solution (1e-8: two IPOPT runs to tol 1e-10 on the same problem; measured 1e-13)."""
    ocp = OCP(params, OCPSettings(N=4))
    x0, r = _kkt_case(ocp)
    opts = {"ipopt.tol": 1e-10}
    ok1, w1, _, _ = ipopt_baseline.IpoptOCP(ocp, ipopt_options=opts).solve(x0, r)
    ok2, w2, _, _ = ipopt_baseline.IpoptOCP(ocp, ipopt_options=opts, stage="explicit").solve(x0, r)
    assert ok1 and ok2
    np.testing.assert_allclose(w2, w1, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="baseline stage"):
        ipopt_baseline.IpoptOCP(ocp, stage="fast")
