"""An exported linear design, run by a plain numpy loop written from the export alone, gives the
same commands as the controller itself on a real closed-loop run."""

import json

import numpy as np
import pytest

from uavrig import sim
from uavrig.cli import main


def replay(g: dict, ys: np.ndarray, rs: np.ndarray) -> np.ndarray:
    """The exported law (its 'law' lines), implemented from the JSON alone."""
    A, B, C = (np.array(g[k]) for k in ("A_d", "B_d", "C_d"))
    K, L, Mc = (np.array(g[k]) for k in ("K", "L", "M_current"))
    x_e, u_e, a1, tmax = np.array(g["x_e"]), np.array(g["u_e"]), g["a1"], g["thrust_max"]
    x_pred, x_int = np.zeros(8), np.zeros(2)
    out = []
    for k, (y, r) in enumerate(zip(ys, rs, strict=True)):
        if k == 0 and g["observer_init"] == "measurement":
            x_pred[:4] = y - C @ x_e
        e = (y - C @ x_e) - C @ x_pred
        xh = x_pred + Mc @ e if g["observer_form"] == "current" else x_pred
        u = u_e - K @ np.concatenate([xh, x_int])
        m = np.array([(u[0] - u[1] / a1) / 2, (u[0] + u[1] / a1) / 2])
        mc = np.clip(m, 0.0, tmax)
        ua = np.array([mc[0] + mc[1], a1 * (mc[1] - mc[0])])
        x_pred = A @ x_pred + B @ (ua - u_e) + L @ e
        if not (g["anti_windup"] == "conditional" and np.any(mc != m)):
            x_int = x_int + (r - x_e[:2]) - (y[:2] - x_e[:2])
        out.append(u)
    return np.array(out)


@pytest.mark.parametrize(("ctrl", "preset"), [("lqr", "design2"), ("pole-placement", "poles3")])
def test_exported_law_reproduces_the_controller(tmp_path, ctrl, preset, capsys):
    f = tmp_path / "gains.json"
    assert main(["export-controller", str(f), "--ctrl", ctrl, "--preset", preset]) == 0
    g = json.loads(f.read_text())
    assert len(g["law"]) >= 6 and g["preset"] == preset
    # scenario 3 saturates the motors early on, so the clipping and anti-windup branches are exercised
    result = sim.run("scenario3", ctrl, preset=preset)
    assert result.saturated.any()
    u = replay(g, result.y, result.reference)
    # the same floating-point operations in a different order: agreement to round-off
    np.testing.assert_allclose(u, result.u_cmd, rtol=1e-9, atol=1e-9)


def test_export_refuses_a_controller_without_a_fixed_law(tmp_path, capsys):
    assert main(["export-controller", str(tmp_path / "g.json"), "--ctrl", "nmpc"]) == 2
    assert "no fixed-gain law" in capsys.readouterr().err


def replay_latency(g: dict, ys: np.ndarray, rs: np.ndarray) -> np.ndarray:
    """The exported latency law (its 'law' lines: the estimate, the commands in flight), from the JSON alone."""
    A, B, Gp, C = (np.array(g[k]) for k in ("A_d", "B_d", "G_past", "C_d"))
    K, L, Mc = (np.array(g[k]) for k in ("K", "L", "M_current"))
    x_e, u_e, a1, tmax = np.array(g["x_e"]), np.array(g["u_e"]), g["a1"], g["thrust_max"]
    xi, p, x_int = np.zeros(g["n_xi"]), np.zeros(g["n_past"]), np.zeros(2)
    y_e = C[:, :8] @ x_e
    out = []
    for k, (y, r) in enumerate(zip(ys, rs, strict=True)):
        if k == 0 and g["observer_init"] == "measurement":
            xi[:4] = y - y_e
        e = (y - y_e) - C @ xi
        xh = xi + Mc @ e if g["observer_form"] == "current" else xi
        u = u_e - K @ np.concatenate([xh, p, x_int])
        m = np.array([(u[0] - u[1] / a1) / 2, (u[0] + u[1] / a1) / 2])
        mc = np.clip(m, 0.0, tmax)
        du = np.array([mc[0] + mc[1], a1 * (mc[1] - mc[0])]) - u_e
        xi = A @ xi + B @ du + Gp @ p + L @ e
        p = np.concatenate([du, p[:-2]])
        if not (g["anti_windup"] == "conditional" and np.any(mc != m)):
            x_int = x_int + (r - x_e[:2]) - (y[:2] - x_e[:2])
        out.append(u)
    return np.array(out)


@pytest.mark.parametrize("ctrl", ["lqr", "pole-placement"])
def test_a_latency_design_is_exported_with_its_law(tmp_path, ctrl, capsys):
    """The robust presets (latency designs) export their estimator with the motors' state and the commands
    in flight; that law, run from the JSON alone, gives the controller's commands on a rig with their
    latency and noise (round-off: 1e-9)."""
    from uavrig.scenario.schema import load_scenario

    f = tmp_path / "gains.json"
    assert main(["export-controller", str(f), "--ctrl", ctrl, "--preset", "robust"]) == 0
    g = json.loads(f.read_text())
    assert g["latency"] == {"motor_tau": 0.04, "command_delay": 0.01, "measurement_delay": 0.01}
    assert (g["n_xi"], g["n_past"]) == (10, 2) and np.shape(g["K"]) == (2, 14)
    late = load_scenario("scenario3").replace(
        actuators={"motor_tau": 0.04}, timing={"command_delay": 0.01, "measurement_delay": 0.01},
        sensors={"noise_std": {"x": 0.0005, "y": 0.0005, "theta": 0.002, "phi": 0.002}})
    result = sim.run(late, ctrl, preset="robust")
    np.testing.assert_allclose(replay_latency(g, result.y, result.reference), result.u_cmd, rtol=1e-9, atol=1e-9)
