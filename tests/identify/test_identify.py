"""Identification: the fitting model equals the plant, and the fits recover what the virtual lab was given."""

import json

import numpy as np
import pytest

from uavrig.cli import main
from uavrig.identify import closed_forms, lab, simulate
from uavrig.identify.fit import fit
from uavrig.params import Params

QUIET = {"quantization": False, "noise_x": 0, "noise_y": 0, "noise_theta": 0, "noise_phi": 0}


@pytest.mark.parametrize("name", lab.experiment_names())
def test_locked_analytic_model_equals_the_locked_mujoco_plant(name):
    """The fit's model (analytic, joints locked, RK4 at 5 ms) against MuJoCo (joints removed, RK4 at 1 ms).

    Tolerance 1e-6 m or rad over 2 s: both integrators are 4th order at these steps (their own errors are
    below 1e-8 here), so anything larger is a modelling difference, not integration error.
    """
    run, doc = lab.run_experiment(name, {**QUIET, "duration": 2.0})
    p = Params()
    lm = simulate.LockedModel(p, (), tuple(sorted(run.locked.items())))
    idx = [("x", "y", "theta", "phi").index(n) for n in lm.free_names]
    x0 = lab.EXPERIMENTS[name].start(doc["settings"], p)
    x0f = np.concatenate([x0[idx], x0[[4 + i for i in idx]]])
    Y = simulate.simulate(p, run.locked, x0f, run.t, run.u)
    assert np.ptp(run.y_true[:, idx], axis=0).min() > 1e-3  # it moved
    assert np.abs(Y - run.y_true[:, idx]).max() < 1e-6


def test_pendulum_decay_round_trip_recovers_c_phi_within_2_percent(tmp_path, capsys):
    """The command pair of the docs: the lab with c_phi = 0.03 (noise and quantization on), then the fit."""
    d = tmp_path / "d.csv"
    assert main(["experiment", "pendulum-decay", "--set", "c_phi=0.03", "--out", str(d)]) == 0
    assert (tmp_path / "d.yaml").exists()
    capsys.readouterr()
    out = tmp_path / "fitted.yaml"
    assert main(["identify", str(d), "--locked", "x,y,theta", "--fit", "c_phi", "--json", "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r) >= {"estimates", "std", "ci95", "fit_percent", "correlation", "converged", "warnings", "cost"}
    est = r["estimates"]["c_phi"]
    assert abs(est / 0.03 - 1) < 0.02
    lo, hi = r["ci95"]["c_phi"]
    assert lo < 0.03 < hi and r["converged"] and r["warnings"] == []
    assert r["fit_percent"]["phi"] > 90  # quantization + 2 mrad noise on a 0.4 rad swing
    (quick,) = r["closed_form"]  # the damped-cosine check beside the fit: c_phi within 1 % too
    assert quick["c_phi"] == pytest.approx(0.03, rel=0.01)
    fitted = Params.from_yaml(out)  # the file is a --params file
    assert fitted.c_phi == pytest.approx(est, rel=1e-12) and fitted.l == Params().l
    assert "95 % CI" in out.read_text()
    # the experiment YAML gives the same answer without --locked
    assert main(["identify", str(tmp_path / "d.yaml"), "--fit", "c_phi", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["estimates"]["c_phi"] == pytest.approx(est, rel=1e-6)


def test_two_parameters_the_experiment_cannot_separate_are_named_both():
    """drag-y moves m1 + m2 + m3 as one mass: m2 and m3 enter only as their sum."""
    run, doc = lab.run_experiment("drag-y", {"duration": 3.0})
    r = fit([lab.to_dataset(run, doc)], ["m2", "m3"])
    text = " ".join(r.warnings)
    assert "cannot tell apart" in text and "m2" in text and "m3" in text
    assert r.std["m2"] is None and r.std["m3"] is None
    assert r.correlation["m2"]["m3"] == pytest.approx(-1.0)
    # the sum is still right (1 % on a 3 s record: the sum is what the data fixes)
    assert r.estimates["m2"] + r.estimates["m3"] == pytest.approx(1.72, rel=0.01)


def test_a_parameter_without_effect_is_reported():
    run, doc = lab.run_experiment("pendulum-decay", {"duration": 4.0})
    r = fit([lab.to_dataset(run, doc)], ["c_phi", "c_theta"])
    assert any("c_theta does not change the simulated outputs" in w for w in r.warnings)
    assert r.std["c_theta"] is None and r.std["c_phi"] is not None


def test_closed_form_decay_reads_c_phi_from_the_envelope():
    """Damped-cosine fit of a 20 s decay: c_phi = 2 (I_S1 + m1 l^2) sigma within 1 % (noise 2 mrad, 12-bit steps)."""
    run, _ = lab.run_experiment("pendulum-decay", {"c_phi": 0.03}, seed=3)
    d = closed_forms.decay_fit(run.t, run.y[:, 3])
    reading = closed_forms.pendulum_from_decay(d.sigma, d.omega, Params())
    assert reading.c_phi.value == pytest.approx(0.03, rel=0.01)
    assert reading.omega_point_mass == pytest.approx(3.7436, abs=1e-3)  # sqrt(9.81 / 0.7), thesis eq. 16
    assert reading.omega_model == pytest.approx(3.146, abs=2e-3)  # the compound pendulum of Table 1


def test_thesis_decay_numbers_through_the_closed_forms():
    """Eq. 17 (omega = 3.23 rad/s, envelope e^(-0.01 t)) read as the compound pendulum of Table 1."""
    r = closed_forms.pendulum_from_decay(0.01, 3.23, Params())
    assert r.c_phi.value == pytest.approx(2 * 0.208 * 0.01, rel=1e-9)  # 0.00416 N m s, not Table 1's 0.013
    assert r.I_S1_from_omega.value == pytest.approx(0.3 * 9.81 * 0.7 / (3.23**2 + 1e-4) - 0.147, rel=1e-12)


def test_force_balance_and_quadratic_fit():
    c = closed_forms.force_balance(closed_forms.Estimate(0.06, 0.006), closed_forms.Estimate(0.2, 0.01))
    assert c.value == pytest.approx(0.3) and c.std == pytest.approx(0.3 * np.hypot(0.1, 0.05))
    x = np.linspace(100, 200, 11)
    coef, cov = closed_forms.quadratic_fit(x, -9.876e-5 * x**2 + 0.02879 * x - 0.8069)
    assert coef == pytest.approx([-9.876e-5, 0.02879, -0.8069], rel=1e-9) and cov.shape == (3, 3)


def test_experiment_refuses_unknown_settings_before_running(tmp_path, capsys):
    assert main(["experiment", "pendulum-decay", "--set", "phi_0=0.3", "--out", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavrig: error: --set phi_0: not a setting of 'pendulum-decay'") and err.count("\n") == 1
    assert main(["experiment", "nope", "--out", str(tmp_path / "d.csv")]) == 2
    assert "unknown experiment 'nope'" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def _recover(name, truth, names, seed=1):
    run, doc = lab.run_experiment(name, truth, seed=seed)
    r = fit([lab.to_dataset(run, doc)], names)
    assert r.converged and not r.warnings, r.warnings
    p = Params()
    out = {}
    for n in names:
        true = truth.get(n, getattr(p, n))
        lo, hi = r.ci95[n]
        assert lo < true < hi, (n, r.estimates[n], r.ci95[n], true)
        out[n] = r.estimates[n] / true - 1
    return out


def test_recovery_c_y_halved_from_drag_y():
    """c_y x 0.5 through drag-y (noise + quantization): within 1 % (measured 2e-4..1.6e-3 over seeds 0-2)."""
    rel = _recover("drag-y", {"c_y": 0.15}, ["c_y"])
    assert abs(rel["c_y"]) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize(("name", "truth", "names", "tol"), [
    # tolerances: about 3-5x the relative errors measured over seeds 0-2 (docs/identify.md)
    ("pendulum-decay", {"c_phi": 0.026}, ["c_phi"], 0.005),            # c_phi x 2
    ("pendulum-decay", {"l": 0.735}, ["c_phi", "l"], {"c_phi": 0.01, "l": 5e-4}),  # l + 5 %
    ("pendulum-decay", {"I_S1": 0.0732}, ["c_phi", "I_S1"], {"c_phi": 0.01, "I_S1": 5e-4}),  # I_S1 + 20 %
    ("quad-decay", {"c_theta": 0.026, "I_S2": 0.024}, ["c_theta", "I_S2"], {"c_theta": 0.03, "I_S2": 0.005}),
    ("drag-x", {"c_x": 0.08}, ["c_x"], 0.01),                          # c_x x 2
])
def test_recovery_from_the_virtual_lab(name, truth, names, tol):
    rel = _recover(name, truth, names)
    for n, e in rel.items():
        assert abs(e) < (tol[n] if isinstance(tol, dict) else tol), (n, e)


@pytest.mark.slow
def test_two_experiments_fitted_together_share_their_parameters():
    """pendulum-decay and quad-decay at once: c_phi, c_theta and I_S2 (c_phi seen by both)."""
    truth = {"c_phi": 0.02, "c_theta": 0.02, "I_S2": 0.025}
    sets = [lab.to_dataset(*lab.run_experiment(n, truth, seed=2)) for n in ("pendulum-decay", "quad-decay")]
    r = fit(sets, ["c_phi", "c_theta", "I_S2"])
    assert r.converged and set(r.fit_percent) == {"pendulum-decay:phi", "theta", "quad-decay:phi"}
    for n, v in truth.items():
        lo, hi = r.ci95[n]
        assert lo < v < hi and abs(r.estimates[n] / v - 1) < 0.03, (n, r.estimates[n], r.ci95[n])


def test_thrust_stand_recovers_the_map_and_writes_a_table_the_actuators_read(tmp_path, capsys):
    """Coefficients 10 % off eq. 18 in a, fitted back by linear least squares (0.02 N noise, 1 g steps):
    each inside its 95 % interval and a within 0.5 % (its interval is about +-0.2 %)."""
    from uavrig.realism.actuators import TableThrustMap

    d = tmp_path / "stand.csv"
    assert main(["experiment", "thrust-stand", "--set", "thrust_a=-1.0864e-4", "--set", "cmd_stop=135",
                 "--out", str(d)]) == 0
    capsys.readouterr()
    out = tmp_path / "map.yaml"
    assert main(["identify", str(tmp_path / "stand.yaml"), "--fit", "thrust_a,thrust_b,thrust_d", "--json",
                 "--out", str(out)]) == 0
    r = json.loads(capsys.readouterr().out)
    truth = {"thrust_a": -1.0864e-4, "thrust_b": 0.02879, "thrust_d": -0.8069}
    for n, v in truth.items():
        lo, hi = r["ci95"][n]
        assert lo < v < hi, (n, r["estimates"][n], r["ci95"][n])
    assert abs(r["estimates"]["thrust_a"] / truth["thrust_a"] - 1) < 0.005
    assert any("thrust_a and thrust_b are strongly correlated" in w for w in r["warnings"])
    assert Params.from_yaml(out).thrust_max == pytest.approx(r["thrust_map"]["peak_thrust_N"])
    table = TableThrustMap.from_csv(d)  # the record is also a thrust-stand table
    assert table.command_range == (35.0, 135.0)


def test_rig_parameters_come_from_param_and_params_too(tmp_path, capsys):
    """`--param K=V` (every command's rig option) sets the lab's rig like `--set`; `identify --params` starts there."""
    d = tmp_path / "d.csv"
    assert main(["experiment", "drag-y", "--param", "c_y=0.2", "--set", "duration=4", "--out", str(d)]) == 0
    assert "c_y: 0.2" in (tmp_path / "d.yaml").read_text()
    base = tmp_path / "base.yaml"
    base.write_text("c_y: 0.25\n")
    capsys.readouterr()
    assert main(["identify", str(tmp_path / "d.yaml"), "--fit", "c_y", "--params", str(base), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    lo, hi = r["ci95"]["c_y"]
    assert lo < 0.2 < hi and hi - lo < 0.04  # a 4 s climb: c_y to about +-10 %


@pytest.mark.slow
def test_recovery_from_the_excitation_experiment():
    """All joints free in closed loop (LQR, reference steps, PRBS), 60 s: four dampings and I_S2 at once,
    each inside its interval and within 2 % (measured 0.01-0.3 % on seed 0)."""
    truth = {"c_theta": 0.026, "I_S2": 0.024, "c_x": 0.04, "c_y": 0.3, "c_phi": 0.013}
    ds, _ = lab.run_excitation({"c_theta": 0.026, "I_S2": 0.024}, seed=0)
    r = fit([ds], list(truth), max_step=0.01)
    assert r.converged
    for n, v in truth.items():
        lo, hi = r.ci95[n]
        assert lo < v < hi and abs(r.estimates[n] / v - 1) < 0.02, (n, r.estimates[n], r.ci95[n])


def test_offset_nuisance_and_the_figure(tmp_path, capsys):
    """A 0.02 rad zero error on phi: --offsets phi finds it (to 1 mrad: 2 mrad noise on 800 samples) and
    c_phi stays right; --plot writes the figure."""
    run, doc = lab.run_experiment("pendulum-decay", {"duration": 8.0})
    ds = lab.to_dataset(run, doc)
    ds.columns["phi"] = ds.columns["phi"] + 0.02
    from uavrig.identify.data import write_csv

    f = tmp_path / "off.csv"
    write_csv(f, ds.t, ds.columns)
    png = tmp_path / "fit.png"
    assert main(["identify", str(f), "--locked", "x,y,theta", "--fit", "c_phi", "--offsets", "phi", "--json",
                 "--plot", str(png)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["nuisance"]["off"]["offset_phi"] == pytest.approx(0.02, abs=1e-3)
    assert r["estimates"]["c_phi"] == pytest.approx(0.013, rel=0.02)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_the_fit_figure_has_a_residual_panel_under_each_output():
    """fit.png: per output the data and the model, and under it measured minus fitted (exactly, to
    1e-12: the plotted points are the difference of the two series the panel above shows)."""
    import numpy as np

    from uavrig.identify.plots import plot_fit

    run, doc = lab.run_experiment("pendulum-decay", {"duration": 3.0})
    ds = lab.to_dataset(run, doc)
    r = fit([ds], ["c_phi"])
    figure = plot_fit(None, [ds], r)
    axes = figure.axes
    assert len(axes) == 2 * len(r.simulated[0][0])  # one output panel and one residual panel per output
    outputs, Y = r.simulated[0]
    for j, o in enumerate(outputs):
        top, bottom = axes[2 * j], axes[2 * j + 1]
        measured, fitted = (line.get_ydata() for line in top.get_lines()[:2])
        residual = bottom.get_lines()[-1]
        assert np.allclose(residual.get_ydata(), ds.columns[o] - Y[:, j], rtol=0, atol=1e-12)
        assert np.allclose(residual.get_ydata(), measured - fitted, rtol=0, atol=1e-12)
        assert "residual" in bottom.get_ylabel() and "RMS" in bottom.get_legend().get_texts()[0].get_text()


def test_a_parameter_set_to_zero_starts_the_fit_from_table_1():
    """--param c_phi=0 then --fit c_phi: 0 lies on the fit's lower bound (SciPy refused the start); the
    fit starts from Table 1's value instead and finds what it finds from there (to 1e-6 relative: the
    same optimum from a different start, within the solver's tolerances of 1e-10)."""
    run, doc = lab.run_experiment("pendulum-decay", {"duration": 3.0, "c_phi": 0.03})
    ds = lab.to_dataset(run, doc)
    from_zero = fit([ds], ["c_phi"], Params().replace(c_phi=0.0))
    from_table = fit([ds], ["c_phi"])
    assert from_zero.estimates["c_phi"] == pytest.approx(from_table.estimates["c_phi"], rel=1e-6)


def test_a_locked_joint_csv_without_locked_uses_what_the_csv_says_or_says_what_is_missing(tmp_path, capsys):
    d = tmp_path / "d.csv"
    assert main(["experiment", "pendulum-decay", "--set", "duration=4", "--out", str(d)]) == 0
    text = d.read_text()
    assert "# locked: x=0, y=0, theta=0\n" in text  # the CSV says which joints were locked
    capsys.readouterr()
    assert main(["identify", str(d), "--fit", "c_phi", "--json"]) == 0  # no --locked: the CSV's own line
    with_csv = json.loads(capsys.readouterr().out)
    assert main(["identify", str(d), "--locked", "x,y,theta", "--fit", "c_phi", "--json"]) == 0
    assert with_csv["estimates"] == json.loads(capsys.readouterr().out)["estimates"]
    # a CSV that names its experiment but not the locked joints is refused at once (it would run for
    # minutes with every joint free, to a fit that misses the truth)
    old = tmp_path / "old.csv"
    old.write_text("".join(line + "\n" for line in text.splitlines() if not line.startswith("# locked")))
    assert main(["identify", str(old), "--fit", "c_phi"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pendulum-decay" in err and "--locked" in err, err


def test_the_text_report_prints_no_cost_that_every_fit_shares(tmp_path, capsys):
    # the residuals are weighted by their own fitted noise: the cost is N/2 for a good fit and a bad one
    d = tmp_path / "d.csv"
    assert main(["experiment", "pendulum-decay", "--set", "duration=4", "--out", str(d)]) == 0
    capsys.readouterr()
    assert main(["identify", str(d), "--locked", "x,y,theta", "--fit", "c_phi"]) == 0
    out = capsys.readouterr().out
    assert "converged: yes" in out and "cost" not in out, out


def test_identify_help_prints_percent_signs_once(capsys):
    with pytest.raises(SystemExit):
        main(["identify", "--help"])
    out = capsys.readouterr().out
    assert "95 % intervals" in " ".join(out.split()) and "%%" not in out
