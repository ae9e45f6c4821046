"""Stability margins (uavrig.margins): a loop whose margins have a closed form, and a design's margins
checked by the closed loop's eigenvalues."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uavrig.margins.analysis import LOOPS, MARGIN_KEYS, margins
from uavrig.margins.loop import closed_loop_radius, loop_margins, loop_system, plant_model


@pytest.mark.parametrize("k", [0.2, 0.5, 1.0, 1.5])
def test_first_order_loop_margins_equal_their_closed_form(k: float) -> None:
    """L(z) = k / (z - 1) (a discrete integrator, Ts = 0.05 s): gain margin 2 / k (the closed-loop pole
    1 - g k reaches -1), crossover w_c Ts = 2 asin(k / 2), phase margin acos(k / 2), delay margin
    PM / w_c, balanced disk margin 2 (2 - k) / (2 + k) (1 / max |S - 1/2|, at z = -1).

    Tolerances: the gain and disk margins are read where the closed form puts them (the Nyquist
    frequency, on the grid): 1e-9; the phase and delay margins are interpolated between grid points
    (4000 log-spaced): 1e-4 relative.
    """
    Ts = 0.05
    m = loop_margins(np.array([[1.0]]), np.array([[1.0]]), np.array([[k]]), Ts)
    w_c = 2 * math.asin(k / 2) / Ts
    pm = math.acos(k / 2)
    assert m["gain_margin_db"] == pytest.approx(20 * math.log10(2 / k), abs=1e-9)
    assert m["disk_margin"] == pytest.approx(2 * (2 - k) / (2 + k), abs=1e-9)
    assert m["phase_margin_deg"] == pytest.approx(math.degrees(pm), rel=1e-4)
    assert m["delay_margin_ms"] == pytest.approx(1e3 * pm / w_c, rel=1e-4)
    # python-control's own gain margin on the FRD agrees
    assert m["gain_margin_control"] == pytest.approx(2 / k, rel=1e-9)


@pytest.fixture(scope="module")
def lab_design():
    from uavrig import sim
    from uavrig.scenario.schema import load_scenario

    return sim.make_design(load_scenario("lab"))


@pytest.fixture(scope="module")
def robust_lqr_margins(lab_design):
    from uavrig.registry import build_controller

    ctrl = build_controller("lqr", lab_design, preset="robust")
    lin = lab_design.linear
    law = ctrl.feedback_law()
    return law, margins(law, lin.A_c, lin.B_c, lin.C_d, a1=lab_design.params.a1, latency=lab_design.latency)


def test_margins_have_every_key_per_loop(robust_lqr_margins) -> None:
    _, m = robust_lqr_margins
    assert tuple(m) == LOOPS
    for loop in LOOPS:
        assert m[loop]["stable"] is True
        for key in MARGIN_KEYS:
            assert isinstance(m[loop][key], float) and m[loop][key] > 0, (loop, key, m[loop][key])


def test_margins_agree_with_the_closed_loop_eigenvalues(robust_lqr_margins, lab_design) -> None:
    """Each motor's gain and phase margin (from the frequency response) is where the closed loop, with
    that motor's command scaled or rotated, reaches the unit circle; the simultaneous ones likewise.

    Tolerance: 1 % on either side of the margin (the frequency grid's interpolation is far finer).
    """
    law, m = robust_lqr_margins
    lin, p = lab_design.linear, lab_design.params
    lat = lab_design.latency
    mix = np.array([[1.0, 1.0], [-p.a1, p.a1]])
    plant = plant_model(lin.A_c, lin.B_c @ mix, lin.C_d, law.Ts, lat["motor_tau"], lat["command_delay"],
                        lat["measurement_delay"])
    A, B, C = loop_system(law, plant, mix=mix)
    for i, loop in enumerate(LOOPS[:2]):
        def radius(d: complex, i: int = i) -> float:
            delta = np.eye(2, dtype=complex)
            delta[i, i] = d
            return closed_loop_radius(A, B, C, delta)
        g = 10 ** (m[loop]["gain_margin_db"] / 20)
        up = radius(g * 0.99) < 1 < radius(g * 1.01)
        down = radius(1 / g * 1.01) < 1 < radius(1 / g * 0.99)
        assert up or down, loop
        th = math.radians(m[loop]["phase_margin_deg"])
        assert radius(np.exp(1j * th * 0.99)) < 1 < radius(np.exp(1j * th * 1.01)), loop
    both = m["both_motors"]
    th = math.radians(both["phase_margin_deg"])
    assert closed_loop_radius(A, B, C, np.exp(1j * th * 0.99) * np.eye(2)) < 1
    assert closed_loop_radius(A, B, C, np.exp(1j * th * 1.01) * np.eye(2)) > 1


def test_delay_margin_from_the_phase_agrees_with_the_exact_delayed_loop(robust_lqr_margins) -> None:
    """Per motor: the classical PM / w_c and the smallest extra delay that destabilizes the exact sampled
    model (eigenvalues) are two independent computations; here they agree to 2 % (they differ in
    general: a fractional sample delay in a sampled loop also changes its gain near Nyquist)."""
    _, m = robust_lqr_margins
    for loop in LOOPS[:2]:
        assert m[loop]["delay_margin_ms"] == pytest.approx(m[loop]["delay_margin_pm_ms"], rel=0.02)


def test_analyze_margins_json(capsys) -> None:
    """``uavrig analyze --margins --json``: per loop the four margins; the NMPC's from its hover gain."""
    import json

    from uavrig.cli.app import main

    assert main(["analyze", "--ctrl", "nmpc", "--preset", "n30", "--margins", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["margins"]
    assert out["controller"] == "nmpc" and out["preset"] == "n30" and out["plant"]["scenario"] is None
    assert tuple(out["loops"]) == LOOPS
    for loop in LOOPS:
        for key in MARGIN_KEYS:
            assert out["loops"][loop][key] > 0, (loop, key)


def test_analyze_margins_refuses_bad_input(capsys) -> None:
    from uavrig.cli.app import main

    assert main(["analyze", "--margins"]) == 2
    assert "--margins needs --ctrl" in capsys.readouterr().err
    assert main(["analyze", "--ctrl", "lqr", "--preset", "design9", "--margins"]) == 2
    assert "design9" in capsys.readouterr().err


def test_analyze_margins_says_when_the_nominal_loop_is_unstable(capsys) -> None:
    """NMPC n30's hover law on the lab rig with its latency: the linear loop itself is unstable, which
    the command says instead of margins (and the JSON has stable: false and no margins)."""
    import json

    from uavrig.cli.app import main

    assert main(["analyze", "--ctrl", "nmpc", "--preset", "n30", "--margins", "--scenario", "lab"]) == 0
    text = capsys.readouterr().out
    assert "rig: lab, motor lag 40 ms, command delay 10 ms, measurement delay 10 ms" in text
    assert "unstable nominal loop" in text
    assert main(["analyze", "--ctrl", "nmpc", "--preset", "n30", "--margins", "--scenario", "lab", "--json"]) == 0
    loops = json.loads(capsys.readouterr().out)["margins"]["loops"]
    for loop in LOOPS:
        assert loops[loop]["stable"] is False and loops[loop]["spectral_radius"] > 1
        assert all(loops[loop][k] is None for k in MARGIN_KEYS)


def test_analyze_margins_of_a_settings_file_are_its_design(capsys, tmp_path) -> None:
    """``--settings FILE``: the margins are the file's design (its preset, its settings), not the default's."""
    import json

    from uavrig.cli.app import main

    def both_motors(*argv: str) -> tuple[str, float]:
        assert main(["analyze", "--ctrl", "lqr", "--margins", "--scenario", "lab", "--json", *argv]) == 0
        m = json.loads(capsys.readouterr().out)["margins"]
        return m["preset"], m["loops"]["both_motors"]["gain_margin_db"]

    f = tmp_path / "best.yaml"
    f.write_text("controller: lqr\npreset: design1\nsettings: {R: [1.0, 1.0]}\n")
    preset, tuned = both_motors("--settings", str(f))
    assert preset == "design1"
    assert tuned != both_motors("--preset", "design1")[1]  # the file's R, not design1's
    assert tuned != both_motors()[1]  # nor the default preset (design2)


def _open_loop_inputs(law, dy: np.ndarray) -> np.ndarray:
    """The law's input changes du (K, 2) on the output changes dy (K, 4), from rest."""
    A, B, C, D = law.system()
    s, out = np.zeros(A.shape[0]), []
    for e in dy:
        out.append(C @ s + D @ e)
        s = A @ s + B @ e
    return np.array(out)


@pytest.mark.parametrize("extra", [
    {},  # the robust preset: a 20 ms delay (a fraction of a sample), lag, offset-free, rate penalty
    {"latency": {"command_delay": 0.06, "measurement_delay": 0.03, "motor_tau": 0.02}},  # whole samples + a fraction
    {"offset_free": False},  # no disturbance states: at rest a little off hover (the input cost is on |u|)
])
def test_the_nmpc_hover_law_with_additions_is_the_controllers_own_linearization(lab_design, extra) -> None:
    """The real NMPC (its EKF converged at hover, then small output changes dy) against the law on the
    same dy: the difference is the controller's nonlinearity, second order in the size of dy.

    Tolerance: with dy of 1e-5 (m, rad) the difference is below 0.5 % of the largest du and at least
    three times smaller, relatively, than with dy of 1e-4 (measured 0.03 % against 0.3 %; a first-order
    mistake in the law would give the same relative difference at both sizes). 20 samples: a law
    that is open-loop unstable (the second set-up's: spectral radius 1.12) is compared before it grows.
    """
    from uavrig.controllers.nmpc import PRESETS, NMPCController

    from uavrig.margins.designs import nmpc_augmented_law

    settings = {**PRESETS["robust"], "budget_fraction": 1e9, "compile": False, **extra}
    law = nmpc_augmented_law(lab_design, settings)
    rng = np.random.default_rng(1)
    rel = {}
    for eps in (1e-4, 1e-5):
        ctrl = NMPCController(lab_design, settings)
        ctrl.reset(lambda t: np.zeros(2))
        for k in range(300):  # the EKF's covariance converges to the law's steady state
            u_rest = ctrl.step(k * lab_design.Ts, np.zeros(4))
        dy = eps * rng.standard_normal((20, 4))
        du = np.array([ctrl.step((300 + k) * lab_design.Ts, e) - u_rest for k, e in enumerate(dy)])
        ctrl.close()
        du_law = _open_loop_inputs(law, dy)
        rel[eps] = float(np.max(np.abs(du - du_law)) / np.max(np.abs(du_law)))
    assert rel[1e-5] < 5e-3 and rel[1e-5] < rel[1e-4] / 3, rel


def test_analyze_margins_of_the_robust_nmpc(capsys) -> None:
    from uavrig.cli.app import main

    assert main(["analyze", "--ctrl", "nmpc", "--preset", "robust", "--margins", "--scenario", "lab", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["margins"]
    assert "augmented" in m["law"] and set(m["loops"]) == set(LOOPS)
    for loop in LOOPS:
        assert set(MARGIN_KEYS) <= set(m["loops"][loop]), loop
    both = m["loops"]["both_motors"]
    assert 0 < both["delay_margin_ms"] < 1000 and both["gain_margin_db"] > 0  # the loop is stable on the lab rig


def test_analyze_margins_refuses_what_it_cannot_analyse_and_names_what_it_took(tmp_path, capsys) -> None:
    from uavrig.cli.app import main

    assert main(["analyze", "--ctrl", "nmpc", "--margins", "--scenario", ""]) == 2  # not the ideal rig in silence
    assert "--scenario: an empty name" in capsys.readouterr().err
    truth = tmp_path / "truth.yaml"
    truth.write_text("controller: nmpc\npreset: n30\nsettings: {estimator: truth}\n")
    assert main(["analyze", "--ctrl", "nmpc", "--margins", "--settings", str(truth)]) == 2
    assert "estimator 'truth'" in capsys.readouterr().err
    assert main(["analyze", "--ctrl", "lqr", "--margins", "--set", "latency.motor_tau=0.03"]) == 2
    err = capsys.readouterr().err
    assert "--set gives rig parameters" in err and "--settings FILE" in err and err.count("\n") == 1
    tuned = tmp_path / "r.yaml"
    tuned.write_text("controller: lqr\npreset: robust\nsettings: {R: [0.02, 0.02]}\n")
    assert main(["analyze", "--ctrl", "lqr", "--margins", "--settings", str(tuned), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["margins"]
    assert m["preset"] == "robust" and m["settings"] == {"R": [0.02, 0.02]}
    assert main(["analyze", "--ctrl", "lqr", "--margins", "--settings", str(tuned)]) == 0
    assert "settings over the preset: R=[0.02, 0.02]" in capsys.readouterr().out
