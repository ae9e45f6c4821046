"""NMPC on a late rig: the augmented model (motor lag, delays, input disturbances, motor-rate penalty),
offset-free tracking, the delay compensation, the fast path with every addition, the robust preset.

The model's pieces are checked against a tight ODE solution and finite differences on small
horizons; the closed-loop tests run the robust preset (N = 30) on the lab scenarios, as issue 22's
done-means ask, and offset-free tracking on scenario 3 with weaker motors.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from uavrig.controllers.nmpc import PRESETS, NMPCController

from uavrig import sim
from uavrig.controller import DesignModel
from uavrig.model.equations import f as model_f
from uavrig.model.linearize import linearize
from uavrig.nmpc.augment import Augmentation, Latency, detectability
from uavrig.nmpc.ekf import EKF, EKFSettings
from uavrig.nmpc.ocp import OCP, OCPSettings, model_jacobian
from uavrig.params import Params
from uavrig.scenario.schema import Scenario, load_scenario

TS = 0.05
LAB = Latency(motor_tau=0.04, command_delay=0.01, measurement_delay=0.01)
# a state and inputs well away from hover (the model's nonlinearity matters)
X0 = np.array([0.1, 0.2, 0.05, -0.1, 0.3, -0.2, 0.1, 0.2])
M0, C1, D0 = np.array([18.0, 0.1]), np.array([22.0, -0.2]), np.array([-1.0, 0.05])


def _aug(latency: Latency = LAB, offset_free: bool = True, rate: tuple[float, float] = (0.1, 5.0)) -> Augmentation:
    return Augmentation(latency, offset_free, rate, TS)


def _ode(x0: np.ndarray, m0: np.ndarray, segments: list[tuple[float, np.ndarray]], d: np.ndarray, tau: float,
         params: Params) -> np.ndarray:
    """[x, m] after the command segments (duration, command), the lag and the model integrated tightly."""
    s = np.concatenate([x0, m0])
    for duration, c in segments:
        def rhs(_t: float, z: np.ndarray, c: np.ndarray = c) -> np.ndarray:
            return np.concatenate([model_f(z[:8], z[8:] + d, params), (c - z[8:]) / tau])
        s = solve_ivp(rhs, (0.0, duration), s, rtol=1e-12, atol=1e-12).y[:, -1]
    return s


def test_flow_with_lag_matches_a_tight_ode_solution_and_its_jacobian_finite_differences(params: Params) -> None:
    aug = _aug()
    phi = aug.flow(model_jacobian(params), 0, TS, 2)
    x1, m1, J = (np.array(v) for v in phi(X0, M0, C1, D0))
    ref = _ode(X0, M0, [(TS, C1)], D0, LAB.motor_tau, params)
    # RK4 x2 on an aggressive state (0.3 m/s, thrust 2 N off hover): its error is about 1e-5 here
    # (1e-6 near hover, docs/nmpc.md); the lag itself is exact
    assert np.max(np.abs(x1.ravel() - ref[:8])) < 5e-5
    assert np.max(np.abs(m1.ravel() - ref[8:])) < 1e-9  # the ODE solver's own tolerance (1e-12 relative on 20 N)
    th = np.concatenate([X0, M0, C1, D0])

    def F(v: np.ndarray) -> np.ndarray:
        a, b, _ = phi(v[:8], v[8:10], v[10:12], v[12:14])
        return np.concatenate([np.array(a).ravel(), np.array(b).ravel()])

    h = 1e-6
    fd = np.column_stack([(F(th + h * e) - F(th - h * e)) / (2 * h) for e in np.eye(14)])
    assert np.max(np.abs(J - fd)) < 1e-7  # central differences: error about h^2 times the third derivative


def test_ekf_prediction_applies_the_commands_in_flight_and_the_ocp_starts_after_the_delay(params: Params) -> None:
    aug = _aug()  # D = 20 ms: 20 ms of the command in flight, then 30 ms of the new one
    assert aug.delay_split() == (0, pytest.approx(0.02)) and aug.nbuf == 1
    ekf = EKF(params, EKFSettings(Ts=TS), compile=False, aug=aug)
    assert ekf.nx == 8 + 2 + 2 + 2
    c_prev = np.array([19.0, 0.05])
    xe = np.concatenate([X0, M0, D0, c_prev])
    ekf.x, ekf.P = xe, np.eye(ekf.nx)
    x0_ocp = np.array(ekf.ocp_state_dm()).ravel()
    ref = _ode(X0, M0, [(0.02, c_prev)], D0, LAB.motor_tau, params)
    assert np.max(np.abs(x0_ocp[:10] - ref)) < 1e-5  # one RK4 step over 20 ms
    assert np.array_equal(x0_ocp[10:], c_prev)  # the previous command (rate penalty)
    xn = ekf.predict(C1)
    ref = _ode(X0, M0, [(0.02, c_prev), (0.03, C1)], D0, LAB.motor_tau, params)
    assert np.max(np.abs(xn[:10] - ref)) < 1e-5
    assert np.array_equal(xn[10:12], D0) and np.array_equal(xn[12:], C1)  # d kept, C1 now in flight
    # the commands in flight are known exactly: no covariance is given to them
    assert np.all(ekf.P[12:, :] == 0.0) and np.all(ekf.P[:, 12:] == 0.0)


def test_two_whole_samples_and_a_fraction_of_delay(params: Params) -> None:
    aug = _aug(Latency(motor_tau=0.0, command_delay=0.06, measurement_delay=0.06), offset_free=False, rate=(0.0, 0.0))
    assert aug.delay_split() == (2, pytest.approx(0.02)) and aug.in_flight == 3 and aug.na == 0
    ekf = EKF(params, EKFSettings(Ts=TS), compile=False, aug=aug)
    cmds = [np.array([20.0, 0.1]), np.array([19.0, -0.1]), np.array([21.0, 0.02])]  # latest first
    ekf.x, ekf.P = np.concatenate([X0, *cmds]), np.eye(ekf.nx)
    x0 = np.array(ekf.ocp_state_dm()).ravel()
    seg = [(0.02, cmds[2]), (TS, cmds[1]), (TS, cmds[0])]
    s = X0.copy()
    for duration, c in seg:
        s = solve_ivp(lambda _t, z, c=c: model_f(z, c, params), (0.0, duration), s, rtol=1e-12, atol=1e-12).y[:, -1]
    assert np.max(np.abs(x0 - s)) < 2e-5


def test_input_disturbances_are_the_detectable_model_and_output_offsets_are_not(params: Params) -> None:
    table = detectability(params, TS)
    assert table["input [T, M]"]["detectable"]
    assert table["generalized forces [x, y, theta, phi]"]["detectable"]
    # the rig integrates: a constant offset on a measured position looks like the position itself
    assert not table["output [x, y]"]["detectable"]
    assert table["output [x, y]"]["rank"] == 8 and table["output [x, y]"]["needed"] == 10


def test_all_additions_off_is_the_thesis_ocp(params: Params) -> None:
    off = Augmentation(Latency(), False, (0.0, 0.0), TS)
    assert not off.active
    ocp = OCP(params, OCPSettings(N=4), compile=False, aug=off)
    assert ocp.aug is None and ocp.nx == 8 and ocp.nw == 4 * 10 + 8


@pytest.mark.parametrize(
    ("settings", "needle"),
    [
        ({"latency": {"motor_tau": -0.01}}, "latency: setting 'motor_tau'"),
        ({"latency": {"delay": 0.01}}, "delay"),
        ({"rate_weight": [1.0]}, "rate_weight"),
        ({"offset_free": "yes"}, "offset_free"),
        ({"estimator": "truth", "offset_free": True}, "truth"),
        ({"ekf": {"Q_disturbance": [0.0, 1.0]}}, "Q_disturbance"),
        ({"sqp_iterations": 101}, "sqp_iterations"),
    ],
)
def test_bad_additions_are_refused_naming_the_key(settings: dict, needle: str) -> None:
    with pytest.raises(ValueError, match=needle.replace(".", r"\.")):
        NMPCController.check_settings({**PRESETS["n4"], **settings}, Ts=TS)


def _weak_motors(scale: float, duration: float = 12.0) -> Scenario:
    raw = dict(load_scenario("scenario3").raw)
    raw["actuators"] = {"thrust_scale": scale}
    raw["duration"] = duration
    return Scenario.from_dict(raw, source="weak-motors", name="weak-motors")


def test_offset_free_removes_the_offset_of_weaker_motors() -> None:
    sc = _weak_motors(0.94)
    plain = sim.run(sc, "nmpc", preset="n30")
    free = sim.run(sc, "nmpc", preset="n30", overrides={"offset_free": True})
    # without it the 6 % shortfall leaves a y offset (about 24 mm, docs/sweeps.md: 4 mm per %);
    # with it the EKF's d_T takes the shortfall up and y converges (0.1 mm is 0.02 % of the step)
    assert plain.metrics["final_error"]["y"] > 0.01
    assert free.metrics["final_error"]["y"] < 1e-4 and free.metrics["final_error"]["x"] < 1e-4
    d_T = free.values["d_T_hat"][-1]
    # the disturbance estimate is the shortfall: 6 % of the thrust that holds the rig (19.8 N)
    hover = Params().u_hover[0] / 0.94
    assert d_T == pytest.approx(-0.06 * hover, rel=0.05)


def test_direct_path_serves_every_addition_as_casadi_does() -> None:
    sc = _weak_motors(0.95, duration=3.0)
    raw = dict(sc.raw)
    raw["timing"] = {"command_delay": 0.01, "measurement_delay": 0.01}
    raw["actuators"] = {"thrust_scale": 0.95, "motor_tau": 0.03}
    sc = Scenario.from_dict(raw, source="late", name="late")
    over = {**PRESETS["robust"], "N": 6}
    direct = sim.run(sc, "nmpc", overrides=over)
    fused = sim.run(sc, "nmpc", overrides={**over, "qp_interface": "casadi"})
    plain = sim.run(sc, "nmpc", overrides={**over, "compile": False})
    assert direct.metrics["solver_failures"] == 0
    # the same QPs through HPIPM's C API and CasADi's interface (the S block included): round-off
    # apart, the same commands; 1e-7 N is far below the 19 mN of one PWM step
    assert np.max(np.abs(direct.u_cmd - fused.u_cmd)) < 1e-7
    assert np.max(np.abs(direct.u_cmd - plain.u_cmd)) < 1e-7


def _late_rig(duration: float = 3.0) -> Scenario:
    """Scenario 3 with weaker, lagged motors and the lab's delays."""
    raw = dict(_weak_motors(0.95, duration=duration).raw)
    raw["timing"] = {"command_delay": 0.01, "measurement_delay": 0.01}
    raw["actuators"] = {"thrust_scale": 0.95, "motor_tau": 0.03}
    return Scenario.from_dict(raw, source="late", name="late")


@pytest.mark.parametrize("extra", [{"sqp_iterations": 3, "sqp_tol": 1e-12}, {"parametric": True}],
                         ids=["sqp", "parametric"])
def test_direct_path_serves_the_additions_with_sqp_iterations_and_parameters(extra: dict) -> None:
    # SQP iterations after the first fix x_0 to the OCP's first state predicted through the commands
    # in flight (rti_in's x_0), and a parametric build passes p to rti_in for that prediction
    sc = _late_rig(duration=1.5)
    over = {**PRESETS["robust"], "N": 6, **extra}
    direct = sim.run(sc, "nmpc", overrides=over)
    casadi = sim.run(sc, "nmpc", overrides={**over, "qp_interface": "casadi"})
    n = len(direct.u_cmd)
    assert direct.metrics["step_paths"] == {"casadi": 1, "direct": n - 1}
    assert "direct" not in casadi.metrics["step_paths"]
    assert direct.metrics["solver_failures"] == 0
    # the same QPs through HPIPM's C API and CasADi's interface: round-off apart (as above)
    assert np.max(np.abs(direct.u_cmd - casadi.u_cmd)) < 1e-7


@pytest.mark.parametrize("scenario", ["lab", "lab-dropout"])
def test_robust_preset_flies_the_lab(scenario: str) -> None:
    res = sim.run(scenario, "nmpc", preset="robust")
    m = res.metrics
    assert res.meta["end_reason"] == "completed" and m["safety_trips"] == 0
    assert m["settled"]["x"] and m["settled"]["y"]
    assert m["min_travel_margin"] > 0.3
    assert m["solver_failures"] == 0


def test_robust_preset_is_the_documented_one() -> None:
    p = PRESETS["robust"]
    assert p["input_set"] == "motors" and p["offset_free"] is True
    assert p["latency"] == {"motor_tau": 0.03, "command_delay": 0.01, "measurement_delay": 0.01}
    # the thesis's presets carry none of the additions
    for name in ("n4", "n8", "n30", "q1", "q2", "q3"):
        assert not {"latency", "offset_free", "rate_weight"} & set(PRESETS[name])


def test_the_controller_with_additions_builds_on_a_design(params: Params) -> None:
    design = DesignModel(params=params, linear=linearize(params, Ts=TS, source="analytic"), Ts=TS)
    ctrl = NMPCController(design, {**PRESETS["robust"], "N": 4, "compile": False})
    assert ctrl.aug is not None and ctrl.ocp.nx == 12 and ctrl.ekf.nx == 14
    assert math.isclose(ctrl.reference_shift, 0.01)  # stage k of the OCP is t + d_c + k Ts


@pytest.mark.parametrize("input_set", ["box", "motors"])
def test_augmented_ocp_converges_to_ipopts_solution_of_the_same_problem(params: Params, input_set: str,
                                                                       ipopt_baseline: ModuleType) -> None:
    """The SQP of the augmented OCP (lag, delay-free start, target, rate penalty with its S block) and
    the benchmark's IPOPT baseline on the same problem reach the same optimum."""
    ocp = OCP(params, OCPSettings(N=4, input_set=input_set), compile=False, aug=_aug())
    ocp.set_disturbance([-1.2, 0.03])
    x0 = np.concatenate([[0.1, -0.05, 0.1, -0.15, 0.2, 0.0, 0.3, -0.2], params.u_hover, params.u_hover])
    r = ocp.reference_vector(lambda t: np.array([0.5, 0.5]), 0.0)
    sol = ocp.solve(x0, r, tol=1e-10)
    assert sol.ok, sol.status
    ok, w_ip, _, _ = ipopt_baseline.IpoptOCP(ocp, ipopt_options={"ipopt.tol": 1e-10}).solve(x0, r)
    assert ok
    # as for eq. 65's OCP (tests/controllers/test_nmpc.py): IPOPT stays ~1e-7 inside active bounds
    np.testing.assert_allclose(sol.w, w_ip, atol=1e-4)
    assert abs(ocp.cost(sol.w, r) - ocp.cost(w_ip, r)) <= 1e-6 * ocp.cost(w_ip, r)


@pytest.mark.parametrize(
    "name", ["robust-load-nmpc-robust", "robust-load-nmpc-offset-free", "robust-timing-nmpc-robust"]
)
def test_the_documented_nmpc_sweeps_are_the_builtin_samples(name: str) -> None:
    """tools/sweeps/*.yaml (docs/nmpc.md's sweep runs) plan at full count with their controllers checked,
    on the built-in sweep's samples (the same quantities, values and seeds)."""
    from pathlib import Path

    from uavrig.sweep.run import plan
    from uavrig.sweep.spec import load_sweep

    path = Path(__file__).resolve().parents[2] / "tools" / "sweeps" / f"{name}.yaml"
    sw = load_sweep(str(path))
    p = plan(sw, check_controllers=True)
    builtin = load_sweep(name.split("-nmpc")[0])
    pb = plan(builtin, check_controllers=False)
    assert len(p.values) == sw.n_samples == builtin.n_samples and len(sw.controllers) == 1
    assert np.array_equal(np.asarray(p.values, dtype=object), np.asarray(pb.values, dtype=object))


def test_latency_scenario_takes_the_values_the_scenario_declares() -> None:
    design = sim.make_design(load_scenario("lab"))
    assert design.latency is not None
    ctrl = NMPCController(design, {**PRESETS["robust"], "N": 4, "compile": False, "latency": "scenario"})
    assert ctrl.aug is not None
    declared = Latency(**{k: float(design.latency.get(k, 0.0)) for k in ("motor_tau", "command_delay",
                                                                           "measurement_delay")})
    assert ctrl.aug.latency == declared and declared.motor_tau > 0  # lab declares a motor lag and both delays
    assert math.isclose(ctrl.reference_shift, declared.command_delay)


def test_latency_scenario_is_checked_without_a_design_and_refused_on_a_design_without_one(params: Params) -> None:
    NMPCController.check_settings({**PRESETS["n4"], "latency": "scenario"}, Ts=TS)  # accepted: taken when built
    for off in (None, "off"):
        NMPCController.check_settings({**PRESETS["n4"], "latency": off}, Ts=TS)
    with pytest.raises(ValueError, match="truth"):
        NMPCController.check_settings({**PRESETS["n4"], "latency": "scenario", "estimator": "truth"}, Ts=TS)
    with pytest.raises(ValueError, match="latency"):
        NMPCController.check_settings({**PRESETS["n4"], "latency": "lab"}, Ts=TS)
    design = DesignModel(params=params, linear=linearize(params, Ts=TS, source="analytic"), Ts=TS)
    with pytest.raises(ValueError, match="'latency': 'scenario' needs a scenario"):
        NMPCController(design, {**PRESETS["n4"], "compile": False, "latency": "scenario"})
