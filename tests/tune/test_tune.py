"""Tuning: the tune file's checks, a trial's settings, the objective, pruning, interrupt and resume, the
winner as a settings file, the report."""

from __future__ import annotations

import cmath
import json
import math
from pathlib import Path

import pytest
import yaml

pytest.importorskip("optuna")

from uavrig.cli import main  # noqa: E402
from uavrig.tune import TuneError, load_tune, run_tune, trial_settings  # noqa: E402
from uavrig.tune.spec import Tune, builtin_tunes, pair_poles  # noqa: E402
from uavrig.tune.study import evaluate, excess_failures  # noqa: E402

# A short study: 2 s of scenario 3 with three samples of the load mass and the motors' strength; the
# LQR's position weights and input weights searched.
SWEEP = {
    "scenario": "scenario3",
    "set": {"duration": 2.0},
    "uncertain": {"params.m1": {"dist": "uniform", "low": 0.2, "high": 0.5},
                  "actuators.thrust_scale": {"dist": "uniform", "low": 0.95, "high": 1.0}},
    "sampling": {"method": "random", "samples": 3, "seed": 4},
}
SMALL = {
    "name": "small",
    "sweep": SWEEP,
    "controller": {"controller": "lqr", "preset": "design2"},
    "space": {"Q[0]": {"low": 0.1, "high": 100, "log": True}, "Q[1]": {"low": 0.1, "high": 100, "log": True},
              "R[0]": {"low": 1e-4, "high": 0.1, "log": True}, "noise_input": {"choices": ["all", "velocities"]}},
    "objective": {"cvar90(settling_time)": 1.0, "cvar90(max_abs_phi)": 2.0},
    "constraints": ["completed_rate >= 0.5"],
    "sampler": {"seed": 3, "startup_trials": 2},
    "trials": 4,
    "heldout": {"seed": 11, "samples": 2, "baselines": [{"controller": "lqr", "preset": "design1"}]},
}


def write(tmp_path: Path, data: dict, name: str = "t.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


# --- the file --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("change", "message"), [
    ({"space": {"Q9": {"low": 1, "high": 2}}}, "space.Q9: unknown setting 'Q9' of controller 'lqr'"),
    ({"space": {"Q[0]": {"low": 5, "high": 5}}}, "space.Q[0].high: the range is empty"),
    ({"space": {"R[0]": {"low": 0, "high": 1, "log": True}}}, "space.R[0].low: a log-scale range needs low > 0"),
    ({"space": {"noise_input": {"choices": []}}}, "space.noise_input.choices"),
    ({"objective": {"cvar90(settle)": 1}}, "objective.cvar90(settle): unknown objective term"),
    ({"objective": {"p99(settling_time)": 1}}, "objective.p99(settling_time): unknown objective term"),
    ({"constraints": ["overshoot_rate >= 0.9"]}, "constraints[0]: unknown metric 'overshoot_rate'"),
    ({"constraints": ["success_rate > 0.9"]}, "constraints[0]: expected 'NAME >= NUMBER'"),
    ({"controller": {"controller": "lqr", "preset": "design9"}}, "controller.preset: controller 'lqr' has no preset"),
    ({"heldout": {"seed": 4}}, "heldout.seed: expected a seed other than the tuning sweep's"),
    ({"sampler": {"kind": "cmaes"}}, "sampler.kind"),
    ({"space": {"Q[12]": {"low": 1, "high": 2}}}, "space.Q[12]"),
])
def test_bad_tune_files_exit_2_with_one_line_naming_the_key_path(tmp_path, capsys, change, message):
    path = write(tmp_path, {**SMALL, **change})
    with pytest.raises(TuneError, match=None) as info:
        load_tune(path)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert main(["tune", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and str(path.name) in err
    assert not (tmp_path / "o" / "study.db").exists()  # refused before any work


def test_builtin_tunes_load_and_their_space_fits_the_controller():
    assert {"lqr-lab", "nmpc-lab"} <= set(builtin_tunes())
    for name in ("lqr-lab", "nmpc-lab"):
        tune = load_tune(name)
        assert tune.sweep.base["name"] == "lab" and tune.heldout_seed != tune.sweep.seed
        assert tune.params and tune.constraints


def test_a_trials_settings_set_each_value_at_its_key_path_and_leave_the_preset_alone():
    from uavrig.controllers.lqr import Q2, LQRController

    tune = Tune.from_dict(SMALL)
    s = trial_settings(tune, {"Q[0]": 7.0, "Q[1]": 3.0, "R[0]": 0.01, "noise_input": "velocities"})
    assert s["Q"] == [7.0, 3.0, *Q2[2:]] and s["R"] == [0.01, 0.001] and s["noise_input"] == "velocities"
    assert list(LQRController.presets["design2"]["Q"]) == Q2  # the preset's list was not changed


def test_pole_pairs_are_ten_stable_conjugate_poles_of_the_given_frequencies():
    Ts = 0.05
    poles = [complex(p.replace(" ", "")) for p in pair_poles(4.0, 0.7, 1.5, Ts)]
    assert len(poles) == 10 and all(abs(p) < 1 for p in poles)
    for k in range(5):
        a, b = poles[2 * k], poles[2 * k + 1]
        assert a == pytest.approx(b.conjugate(), abs=1e-12)
        s = cmath.log(a) / Ts  # back to continuous time: |s| = wn spread^k (1e-9: the 12 digits written)
        assert abs(s) == pytest.approx(4.0 * 1.5**k, rel=1e-9) and -s.real / abs(s) == pytest.approx(0.7, rel=1e-9)
    real = [complex(p) for p in pair_poles(2.0, 1.0, 1.0, Ts)]
    assert len(set(real)) == 10 and all(p.imag == 0 for p in real)  # no pole repeats


def test_a_pole_shape_in_a_pole_placement_tune_makes_the_poles_setting(tmp_path):
    data = {**SMALL, "controller": {"controller": "pole-placement", "preset": "poles1"},
            "space": {"poles": {"shape": "pairs", "wn": {"low": 2, "high": 8, "log": True},
                                "zeta": {"low": 0.5, "high": 1.0}, "spread": {"low": 1.0, "high": 1.6}}}}
    tune = Tune.from_dict(data)
    assert [p.name for p in tune.params] == ["poles.wn", "poles.zeta", "poles.spread"]
    s = trial_settings(tune, {"poles.wn": 4.0, "poles.zeta": 0.8, "poles.spread": 1.2})
    assert len(s["poles"]) == 10 and s["poles_Ts"] == 0.05
    with pytest.raises(TuneError, match=r"space.poles.zeta"):
        Tune.from_dict({**data, "space": {"poles": {**data["space"]["poles"], "zeta": {"low": 0.5, "high": 2}}}})


# --- objective and pruning -----------------------------------------------------------------------------


def _row(k: int, *, ok: bool, st: float = 3.0, phi: float = 0.1) -> dict:
    return {"sample": k, "controller": "tuned", "variant": 0, "status": "completed" if ok else "diverged",
            "settled.x": ok, "settled.y": ok, "settling_time.x": st if ok else None,
            "settling_time.y": st if ok else None,
            "final_error.x": 0.0, "final_error.y": 0.0, "max_abs_phi": phi, "peak_T": 30.0, "saturated_fraction": 0.0,
            "travel_limit_steps": 0}


def test_a_failed_run_counts_as_never_settled_in_the_objective():
    tune = Tune.from_dict({**SMALL, "objective": {"cvar90(settling_time)": 1.0, "mean(max_abs_phi)": 10.0},
                           "constraints": ["success_rate >= 0.9"]})
    rows = [_row(k, ok=True, st=2.0 + k) for k in range(9)] + [_row(9, ok=False, phi=0.5)]
    ev = evaluate(tune, rows, duration=20.0)
    # cvar90 of 10 values: the worst ceil(1) = the failed run's 20 s; mean phi (9 x 0.1 + 0.5) / 10 = 0.14
    assert ev["values"][0] == pytest.approx(20.0 + 10.0 * 0.14, rel=1e-12)
    assert ev["success_rate"] == pytest.approx(0.9) and ev["constraints"] == [pytest.approx(0.0, abs=1e-12)]
    assert ev["feasible"]


def test_a_trial_is_hopeless_only_once_the_bound_cannot_be_met_over_every_sample():
    tune = Tune.from_dict({**SMALL, "constraints": ["success_rate >= 0.9"]})
    # 20 runs at >= 90 %: two failures are allowed, the third makes the constraint unreachable
    two = [_row(0, ok=False), _row(1, ok=False), _row(2, ok=True)]
    assert excess_failures(tune, two, 20) == 0.0
    assert excess_failures(tune, [*two, _row(3, ok=False)], 20) == 1.0
    assert excess_failures(Tune.from_dict({**SMALL, "constraints": []}), two, 20) == -math.inf


def test_the_pruning_count_kept_row_by_row_is_the_rule_over_all_rows():
    """FailureCount (the check at every arriving run) against excess_failures (the rows so far re-derived as
    the sweep report does), at every arrival of many random sequences of rows: equal, exactly (integers)."""
    import numpy as np

    from uavrig.tune.study import FailureCount

    rng = np.random.default_rng(23)
    missing = object()
    statuses = ["completed", "completed", "diverged", "error"]
    flags = [True, False, np.True_, np.False_, 1, 0, None, missing]
    limits = [0, 0, 0.0, np.int64(0), 2, np.int64(5), None, float("nan"), missing]
    constraint_sets = [["success_rate >= 0.9"], ["completed_rate >= 0.5"], ["settled_rate >= 0.75"],
                       ["no_travel_violation_rate >= 0.95"], ["success_rate >= 0.8", "completed_rate >= 0.9"],
                       ["success_rate >= 1.0", "no_travel_violation_rate >= 0.5", "settled_rate >= 0.6"], []]
    checked = 0
    for case in range(300):
        tune = Tune.from_dict({**SMALL, "constraints": constraint_sets[case % len(constraint_sets)]})
        total = int(rng.integers(1, 25))
        count = FailureCount(tune, total)
        rows: list[dict] = []
        while len(rows) < total:
            batch = []
            for _ in range(min(int(rng.integers(1, 4)), total - len(rows))):
                row = {"sample": len(rows) + len(batch), "controller": "tuned", "variant": 0,
                       "status": statuses[rng.integers(len(statuses))]}
                for key, choices in (("settled.x", flags), ("settled.y", flags), ("travel_limit_steps", limits)):
                    value = choices[rng.integers(len(choices))]
                    if value is not missing:
                        row[key] = value
                batch.append(row)
            rows.extend(batch)
            assert count.add(batch) == excess_failures(tune, rows, total), (case, rows)
            checked += 1
    assert checked > 1000  # many arrivals compared, not a few


# --- studies -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tune") / "o"
    tune = Tune.from_dict(SMALL)
    outcome = run_tune(tune, folder, workers=1, progress=False)
    return tune, folder, outcome


@pytest.mark.slow
def test_a_study_writes_its_trials_best_yaml_and_the_heldout_check(small_study, capsys):
    from uavrig.registry import load_settings_file
    from uavrig.sweep import store

    tune, folder, outcome = small_study
    assert outcome.finished == 4 and (folder / "study.db").exists()
    trials = sorted((folder / "trials").iterdir())
    assert [p.name for p in trials] == ["0000", "0001", "0002", "0003"]
    for p in trials:  # each trial's rows are a sweep of the tune's samples with the trial's design
        rows = store.read_rows(p)
        assert sorted(r["sample"] for r in rows) == [0, 1, 2] and {r["controller"] for r in rows} == {"tuned"}
    sf = load_settings_file(folder / "best.yaml", controller="lqr")
    assert sf.preset == "design2" and len(sf.settings["Q"]) == 10
    assert main(["tune", "report", str(folder), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["best"]) >= {"settings", "objective", "success_rate"}
    assert set(data["heldout"]) >= {"objective", "success_rate"}
    assert set(data["trials"]) >= {"complete", "pruned", "failed"} and "pareto" in data and data["pareto"] is None
    assert data["best"]["settings"] == dict(sf.settings)
    assert data["trials"]["complete"] + data["trials"]["pruned"] + data["trials"]["failed"] == 4
    assert set(data["heldout"]["controllers"]) == {"tuned", "lqr/design1"}
    assert data["heldout"]["samples"] == 2
    for name in ("history.png", "importances.png"):
        assert (folder / name).stat().st_size > 0
    # the winner's own rows give its objective back
    best = data["best"]["trial"]
    rows = store.read_rows(folder / "trials" / f"{best:04d}")
    assert evaluate(tune, rows, 2.0)["values"][0] == pytest.approx(data["best"]["objective"], rel=1e-12)


@pytest.mark.slow
def test_sim_runs_the_winner_with_settings(small_study, tmp_path, capsys):
    _tune, folder, _ = small_study
    best = yaml.safe_load((folder / "best.yaml").read_text())
    args = ["sim", "scenario3", "--ctrl", "lqr", "--json", "--param", "m1=0.3"]
    assert main([*args, "--settings", str(folder / "best.yaml"), "--out", str(tmp_path / "a")]) in (0, 1)
    with_file = json.loads(capsys.readouterr().out)
    sets = [f"--set={k}={json.dumps(v)}" for k, v in best["settings"].items()]
    assert main([*args, "--preset", "design2", *sets, "--out", str(tmp_path / "b")]) in (0, 1)
    by_hand = json.loads(capsys.readouterr().out)
    assert with_file["settling_time"] == by_hand["settling_time"] and with_file["max_abs_phi"] == by_hand["max_abs_phi"]
    assert main(["sim", "scenario3", "--ctrl", "nmpc", "--settings", str(folder / "best.yaml")]) == 2
    assert "not for 'nmpc'" in capsys.readouterr().err


@pytest.mark.slow
def test_a_hopeless_design_is_pruned_after_its_first_failures(tmp_path):
    from uavrig.tune.study import counts, open_study

    # R so large that the integrators barely act: no run settles in 2 s, so the first failure already
    # makes success_rate >= 0.5 over three samples unreachable
    data = {**SMALL, "space": {"R[0]": {"low": 50.0, "high": 100.0}, "R[1]": {"low": 50.0, "high": 100.0}},
            "constraints": ["success_rate >= 0.5"], "trials": 2}
    tune = Tune.from_dict(data)
    run_tune(tune, tmp_path / "o", workers=1, progress=False, heldout=False)
    study = open_study(tune, tmp_path / "o", None, create=False)
    assert counts(study)["pruned"] == 2
    for t in study.trials:  # stopped after the runs that decided it, not after all three
        assert t.user_attrs["pruned_after_runs"] == 2 and t.user_attrs["success_rate"] == 0.0
        # one report at the step of the whole sweep; its constraint recorded as violated, whatever the order
        assert t.intermediate_values == {3: 1.0} and t.constraints == {"success_rate >= 0.5": 1.0}


@pytest.mark.slow
def test_ctrl_c_then_resume_gives_the_study_of_an_uninterrupted_run(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from uavrig.tune.study import counts, open_study

    data = {**SMALL, "trials": 8}
    path = write(tmp_path, data)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}

    def cmd(out: Path) -> list[str]:
        return [sys.executable, "-m", "uavrig.cli", "tune", str(path), "--out", str(out), "--workers", "2", "--json",
                "--no-heldout", "--no-figures"]

    out = tmp_path / "o"
    proc = subprocess.Popen(cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True)
    deadline = time.monotonic() + 180
    tune = Tune.from_dict(data)

    def done() -> int:
        if not (out / "tune.json").exists():  # written once the study is created
            return 0
        c = counts(open_study(tune, out, None, create=False))
        return c["complete"] + c["pruned"] + c["failed"]

    while time.monotonic() < deadline and proc.poll() is None and done() < 2:
        time.sleep(0.1)
    assert proc.poll() is None, "the study ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err and b"--resume" in err
    resumed = subprocess.run([*cmd(out), "--resume"], capture_output=True, env=env, timeout=300)
    assert resumed.returncode == 0, resumed.stderr.decode()
    report = json.loads(resumed.stdout)
    t = report["trials"]
    assert t["complete"] + t["pruned"] + t["failed"] == 8 and t["running"] == 0 and t["waiting"] == 0

    whole = tmp_path / "w"
    assert subprocess.run(cmd(whole), capture_output=True, env=env, timeout=300).returncode == 0

    def finished_trials(folder: Path) -> list[tuple]:
        study = open_study(tune, folder, None, create=False)
        return [(tuple(sorted(x.params.items())), x.state.name, tuple(x.values or ()))
                for x in study.trials if x.state.name in ("COMPLETE", "PRUNED")
                or (x.state.name == "FAIL" and not any(y.user_attrs.get("requeued_from") == x.number
                                                       for y in study.trials))]

    a, b = finished_trials(out), finished_trials(whole)
    assert len(a) == 8 and len({x[0] for x in a}) == 8  # none lost, none run twice
    assert a == b  # the same settings, in the same order, with the same objective values


def test_a_setting_inside_a_group_is_searched_by_its_dotted_path():
    # the way a settings group (the NMPC's ekf here; a latency group likewise) becomes tunable: by name
    data = {**SMALL, "controller": {"controller": "nmpc", "preset": "n30"},
            "space": {"ekf.p0_velocity": {"low": 0.1, "high": 2.0, "log": True}, "N": {"choices": [10, 20]}}}
    tune = Tune.from_dict(data)
    assert trial_settings(tune, {"ekf.p0_velocity": 0.7, "N": 20}) == {"ekf": {"p0_velocity": 0.7}, "N": 20}
    with pytest.raises(TuneError, match=r"space\.ekf\.p0_speed: .*p0_speed"):
        Tune.from_dict({**data, "space": {"ekf.p0_speed": {"low": 0.1, "high": 2.0}}})
    with pytest.raises(TuneError, match=r"space\.horizon: .*horizon"):  # a controller without a settings class
        Tune.from_dict({**data, "space": {"horizon": {"low": 5, "high": 9, "int": True}}})


@pytest.mark.slow
def test_several_objectives_give_a_pareto_front_and_its_figure(tmp_path, capsys):
    data = {**SMALL, "objective": [{"cvar90(settling_time)": 1.0}, {"cvar90(max_abs_phi)": 1.0}],
            "sampler": {"seed": 2, "population": 2}, "trials": 4, "heldout": {"seed": 11, "samples": 1}}
    tune = Tune.from_dict(data)
    assert tune.multi and tune.sampler == "nsga2"
    run_tune(tune, tmp_path / "o", workers=1, progress=False)
    assert main(["tune", "report", str(tmp_path / "o"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    front = report["pareto"]
    assert front and all(len(p["values"]) == 2 for p in front)
    for a in front:  # no trial of the front is dominated by another
        assert not any(all(y <= x for x, y in zip(a["values"], b["values"], strict=True)) and b["values"] != a["values"]
                       for b in front)
    assert report["best"]["trial"] in [p["trial"] for p in front]
    assert isinstance(report["best"]["objective"], list) and (tmp_path / "o" / "pareto.png").stat().st_size > 0


def test_a_storage_that_cannot_be_opened_is_one_line_with_exit_2(tmp_path, capsys):
    path = write(tmp_path, SMALL)
    assert main(["tune", str(path), "--out", str(tmp_path / "o"), "--storage", "nosuchdb://x/y"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--storage nosuchdb://x/y: cannot open the study" in err


@pytest.mark.slow
def test_the_progress_bar_shows_the_trials_and_the_best_so_far(tmp_path, terminal_output):
    import fcntl
    import os
    import pty
    import struct
    import subprocess
    import sys
    import termios

    path = write(tmp_path, {**SMALL, "trials": 3})
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # a terminal 120 columns wide
    cmd = [sys.executable, "-m", "uavrig.cli", "tune", str(path), "--out", str(tmp_path / "o"), "--workers", "1",
           "--no-heldout", "--no-figures"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=slave, env=env)
    os.close(slave)
    try:
        shown = terminal_output(master, lambda: proc.poll() is not None)
        assert proc.wait(timeout=300) == 0
    finally:
        os.close(master)
    text = shown.decode(errors="replace")
    assert "tune small" in text and "3/3" in text and "best = #" in text, text


def test_a_ctrl_c_swallowed_where_python_ignores_exceptions_still_stops_the_tune():
    """A SIGINT that lands in a fork's at-fork handler raises there and is ignored ("Exception ignored
    in ..."); the latch keeps it, so the tune stops at its next check instead of running on."""
    import os
    import signal

    from uavrig.sweep.run import CtrlCLatch

    latch = CtrlCLatch()
    with latch.installed():
        try:  # the KeyboardInterrupt the handler raises, swallowed as a finalizer would
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            pass
        assert latch.seen
        with latch.installed():  # installed again inside (a tune's sweep): what it saw is kept
            with pytest.raises(KeyboardInterrupt):
                latch.check()
        assert signal.getsignal(signal.SIGINT) is latch  # the outer block still has it
    assert signal.getsignal(signal.SIGINT) is not latch  # the previous handler is back


def test_a_refused_tune_leaves_no_folder_and_names_the_key_that_does_not_fit(tmp_path, capsys):
    out = tmp_path / "o"
    bad = {**SMALL, "space": {"R[0]": {"low": 0.1, "high": 1.0}, "R[5]": {"low": 0.1, "high": 1.0}}}
    assert main(["tune", str(write(tmp_path, bad)), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "space.R[5]: R has 2 entries; index 5 is out of range" in err and err.count("\n") == 1
    (tmp_path / "y.yaml").write_text("bad: [\n")
    assert main(["tune", str(tmp_path / "y.yaml"), "--out", str(out)]) == 2
    assert not out.exists()  # neither refusal made the folder


def test_trials_flag_is_bounded_as_the_file_is(tmp_path, capsys):
    from uavrig.tune.spec import MAX_TRIALS

    out = tmp_path / "o"
    assert main(["tune", str(write(tmp_path, SMALL)), "--out", str(out), "--trials", str(10 * MAX_TRIALS)]) == 2
    assert f"--trials {10 * MAX_TRIALS}: expected at most {MAX_TRIALS}" in capsys.readouterr().err
    assert not out.exists()
