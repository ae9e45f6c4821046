"""Sweeps: the file's checks, sampling, rows equal to plain runs, the report, resume, show -> sim."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from uavrig import sim
from uavrig.cli import main
from uavrig.scenario.schema import Scenario
from uavrig.sweep import SweepError, load_sweep, make_report, plan, run_sweep, store
from uavrig.sweep.paths import PathError, parse_path, set_path
from uavrig.sweep.sampling import sample_values
from uavrig.sweep.spec import Sweep
from uavrig.sweep.worker import TIMING_PREFIXES

# A short sweep: 1.0 s of scenario 3 (20 samples of the loop), fast enough for the default suite.
SMALL = {
    "name": "small",
    "scenario": "scenario3",
    "set": {"duration": 1.0},
    # LQR only: a pole-placement design takes 0.3 s here (scipy's place_poles; m1 differs per sample, so
    # nothing is reused), a run of 1 s less
    "controllers": [{"controller": "lqr", "preset": "design2"}, {"controller": "lqr", "preset": "design1"}],
    "uncertain": {
        "params.m1": {"dist": "uniform", "low": 0.2, "high": 0.6},
        "initial_state[3]": {"dist": "normal", "mean": 0.0, "std": 0.05, "clip": [-0.2, 0.2]},
        "sensors.noise_std.x": {"dist": "choice", "values": [0.0, 0.001]},
    },
    "sampling": {"method": "random", "samples": 3, "seed": 4},
}


def write_sweep(tmp_path: Path, data: dict, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def deterministic(row: dict) -> dict:
    """A row without the wall-clock columns (those depend on the machine's load, not on the run)."""
    return {k: v for k, v in row.items() if not k.startswith(TIMING_PREFIXES)}


# --- the file --------------------------------------------------------------------------------------------


def test_key_paths_parse_and_set():
    assert parse_path("reference.steps[0].x") == ("reference", "steps", 0, "x")
    d = {"initial_state": [0.0] * 8}
    set_path(d, "initial_state[3]", 0.1)
    set_path(d, "sensors.noise_std.x", 0.002)  # missing mappings are made
    assert d["initial_state"][3] == 0.1 and d["sensors"] == {"noise_std": {"x": 0.002}}
    with pytest.raises(PathError, match="address its entries by index"):
        set_path(d, "initial_state.phi", 0.1)
    with pytest.raises(PathError, match="malformed"):
        parse_path("params..m1")


@pytest.mark.parametrize("change, message", [
    ({"uncertain": {"params.m9": {"dist": "fixed", "value": 1.0}}}, r"params: unknown key 'm9'"),
    ({"uncertain": {"params.m1": {"dist": "uniform", "low": 0.5, "high": 0.1}}},
     r"uncertain\.params\.m1\.high: expected a number > low"),
    ({"uncertain": {"params.m1": {"dist": "gauss", "mean": 1}}}, r"uncertain\.params\.m1\.dist: expected one of"),
    ({"uncertain": {"params.m1": {"dist": "normal", "mean": 0.3}}}, r"uncertain\.params\.m1\.std: missing"),
    ({"uncertain": {"params.m1": {"dist": "normal", "mean": 0.3, "std": True}}},
     r"uncertain\.params\.m1\.std: expected a finite number > 0, got a boolean"),
    ({"uncertain": {"initial_state.phi": {"dist": "fixed", "value": 0.1}}},
     r"uncertain\.initial_state\.phi: initial_state is a list"),
    ({"sampling": {"method": "halton", "samples": 2}}, r"sampling\.method: expected one of"),
    ({"sampling": {"samples": 0}}, r"sampling\.samples: expected an integer >= 1"),
    ({"controllers": [{"controller": "lqr", "presett": "design2"}]}, r"controllers\[0\]\.presett: unknown key"),
    ({"controllers": []}, r"controllers: expected at least one controller"),
    ({"colour": "red"}, r"colour: unknown key"),
    ({"set": {"duration": -1}}, r"duration: expected a finite number > 0"),
    ({"report": {"map": ["params.m1", "params.l"]}}, r"report\.map\[1\]: expected one of the uncertain quantities"),
])
def test_bad_sweep_files_are_refused_with_the_key_path(tmp_path, change, message):
    data = {**SMALL, **change}
    with pytest.raises(SweepError, match=message):
        load_sweep(write_sweep(tmp_path, data))


def test_bad_controller_choices_are_refused_before_any_run(tmp_path):
    data = {**SMALL, "controllers": [{"controller": "lqr", "preset": "nope"}]}
    with pytest.raises(SweepError, match=r"controllers\[0\]\.preset: .*no preset 'nope'"):
        plan(load_sweep(write_sweep(tmp_path, data)))
    data = {**SMALL, "controllers": [{"controller": "no-such-controller"}]}
    with pytest.raises(SweepError, match=r"controllers\[0\]\.controller"):
        plan(load_sweep(write_sweep(tmp_path, data)))


def test_a_sample_outside_what_scenarios_accept_is_refused_with_its_values(tmp_path):
    data = {**SMALL, "uncertain": {"params.m1": {"dist": "normal", "mean": 0.05, "std": 0.2}},
            "sampling": {"samples": 20, "seed": 0}}
    with pytest.raises(SweepError, match=r"sample \d+: params: key 'm1' expected a positive value.*sampled params.m1"):
        plan(load_sweep(write_sweep(tmp_path, data)))


def test_cli_refuses_a_bad_file_in_one_line_with_exit_2(tmp_path, capsys):
    p = write_sweep(tmp_path, {**SMALL, "uncertain": {"params.m1": {"dist": "uniform", "low": 1}}})
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavrig: error: ") and "uncertain.params.m1.high: missing" in err
    assert not (tmp_path / "o" / "rows.jsonl").exists()


# --- sampling ---------------------------------------------------------------------------------------


def test_sampling_is_seeded_and_a_smaller_count_keeps_the_first_samples():
    sw = Sweep.from_dict(SMALL)
    a, b = sample_values(sw), sample_values(sw)
    assert a == b
    assert sample_values(sw.with_samples(2)) == a[:2]
    for vals in a:
        assert 0.2 <= vals["params.m1"] <= 0.6
        assert -0.2 <= vals["initial_state[3]"] <= 0.2
        assert vals["sensors.noise_std.x"] in (0.0, 0.001)
    sobol = Sweep.from_dict({**SMALL, "sampling": {"method": "sobol", "samples": 8, "seed": 1}})
    assert sample_values(sobol.with_samples(4)) == sample_values(sobol)[:4]
    lhs = Sweep.from_dict({**SMALL, "uncertain": {"params.m1": {"dist": "uniform", "low": 0.0, "high": 1.0}},
                           "sampling": {"method": "lhs", "samples": 10, "seed": 1}})
    # a Latin hypercube puts exactly one point in each tenth of the range
    strata = sorted(int(v["params.m1"] * 10) for v in sample_values(lhs))
    assert strata == list(range(10))


def test_grid_quantities_cross_every_draw():
    data = {**SMALL, "uncertain": {"params.m1": {"dist": "grid", "values": [0.2, 0.4]},
                                   "params.c_y": {"dist": "grid", "low": 0.1, "high": 0.5, "num": 3},
                                   "initial_state[3]": {"dist": "uniform", "low": -0.1, "high": 0.1}},
            "sampling": {"samples": 2}}
    sw = Sweep.from_dict(data)
    vals = sample_values(sw)
    assert sw.n_samples == len(vals) == 12
    assert {(v["params.m1"], v["params.c_y"]) for v in vals[:6]} == {
        (m, c) for m in (0.2, 0.4) for c in (0.1, 0.3, 0.5)}
    assert len({v["initial_state[3]"] for v in vals[:6]}) == 1  # one draw per block of grid points


def test_a_settings_grid_gives_one_controller_per_point():
    sw = Sweep.from_dict({**SMALL, "controllers": [{"controller": "lqr", "preset": "design2",
                                                    "grid": {"anti_windup": ["none", "conditional"]}}]})
    assert [c.label for c in sw.controllers] == ["lqr/design2[anti_windup=none]",
                                                 "lqr/design2[anti_windup=conditional]"]
    assert sw.controllers[0].settings == {"anti_windup": "none"}


# --- running --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """The small sweep run in this process (one worker), and its report."""
    folder = tmp_path_factory.mktemp("sweep") / "out"
    sw = Sweep.from_dict(SMALL)
    p = plan(sw)
    outcome = run_sweep(p, folder, workers=1, progress=False)
    summary = make_report(folder, with_figures=False)
    return folder, p, outcome, summary


def test_every_sample_and_controller_has_one_row_equal_to_a_plain_run(small_run):
    folder, p, outcome, _ = small_run
    rows = store.read_rows(folder)
    assert outcome.ran == len(rows) == p.total == 6
    assert sorted((r["sample"], r["controller"]) for r in rows) == sorted((t.sample, t.label) for t in p.tasks)
    # the row of sample 1 with LQR is the run uavrig.sim.run makes of its scenario, every metric exactly
    task = next(t for t in p.tasks if t.sample == 1 and t.controller == "lqr")
    row = next(r for r in rows if r["sample"] == 1 and r["controller"] == task.label)
    result = sim.run(Scenario.from_dict(dict(task.scenario)), "lqr")
    assert result.metrics["settling_time"]["x"] == row["settling_time.x"]
    assert result.metrics["final_error"]["y"] == row["final_error.y"]
    assert result.metrics["max_abs_phi"] == row["max_abs_phi"]
    assert result.metrics["peak_T"] == row["peak_T"]
    assert row["value.params.m1"] == task.values["params.m1"]
    assert result.params.m1 == task.values["params.m1"]


def test_the_table_is_read_by_pandas_with_one_row_per_run(small_run):
    pd = pytest.importorskip("pandas")
    folder, p, _, _ = small_run
    for name in (store.TABLE_CSV, store.TABLE_PARQUET):
        df = pd.read_csv(folder / name) if name.endswith(".csv") else pd.read_parquet(folder / name)
        assert len(df) == p.total
        assert {"sample", "controller", "status", "reason", "value.params.m1", "settling_time.x",
                "peak_T", "saturated_fraction"} <= set(df.columns)
    assert len(pd.read_json(folder / store.ROWS, lines=True)) == p.total


def test_report_json_keys_and_statistics(small_run):
    folder, p, _, summary = small_run
    assert set(summary["controllers"]) == {"lqr/design2", "lqr/design1"}
    rows = store.read_rows(folder)
    for label, entry in summary["controllers"].items():
        assert entry["runs"] == 3
        assert 0.0 <= entry["success_rate"] <= 1.0
        assert set(entry["metrics"]) == {"settling_time", "final_error", "max_abs_phi", "peak_T", "saturated_fraction"}
        for s in entry["metrics"].values():
            assert set(s) >= {"mean", "median", "p95", "cvar90"}
        # peak thrust over 3 runs: the mean of the worst ceil(0.3) = 1 value is the largest
        peaks = [r["peak_T"] for r in rows if r["controller"] == label]
        assert entry["metrics"]["peak_T"]["cvar90"] == max(peaks)
        assert entry["metrics"]["peak_T"]["mean"] == pytest.approx(np.mean(peaks), rel=1e-12)  # float sum order
    assert summary["worst"] and {"sample", "controller", "values", "status"} <= set(summary["worst"][0])
    assert json.loads((folder / "report.json").read_text())["controllers"].keys() == summary["controllers"].keys()


def test_a_failing_design_is_a_row_with_its_reason(tmp_path):
    # an LQR weight the design refuses: every sample raises inside sim.run
    data = {**SMALL, "controllers": [{"controller": "lqr", "settings": {"R": [1.0, -1.0]}}],
            "sampling": {"samples": 1}}
    sw = Sweep.from_dict(data)
    p = plan(sw, check_controllers=False)  # the check would refuse it up front; here: the row's reason
    run_sweep(p, tmp_path / "o", workers=1, progress=False)
    (row,) = store.read_rows(tmp_path / "o")
    assert row["status"] == "error" and row["reason"]


def test_a_ctrl_c_the_pool_swallowed_stops_the_sweep_at_its_next_row(tmp_path):
    """The latch saw a Ctrl-C whose KeyboardInterrupt was lost (as in a fork's at-fork handler): the sweep
    stops after the row in hand with SweepInterruptedError, the rows so far kept for --resume."""
    from uavrig.sweep.run import CTRL_C, SweepInterruptedError

    p = plan(Sweep.from_dict(SMALL))
    folder = tmp_path / "out"

    def swallowed(rows):
        CTRL_C.seen = True  # what the handler records before its exception is ignored

    with pytest.raises(SweepInterruptedError) as err:
        run_sweep(p, folder, workers=1, progress=False, on_rows=swallowed)
    assert 0 < err.value.done < p.total and len(store.read_rows(folder)) == err.value.done


def test_resume_runs_only_what_is_missing_and_skips_a_torn_line(small_run, tmp_path, monkeypatch):
    from uavrig import progress

    bars = []

    class Recorded(progress.Progress):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            bars.append(kwargs)

    monkeypatch.setattr(progress, "Progress", Recorded)
    folder, p, _, _ = small_run
    rows = store.read_rows(folder)
    copy = tmp_path / "resumed"
    copy.mkdir()
    (copy / store.MANIFEST).write_text((folder / store.MANIFEST).read_text())
    kept = rows[:4]
    torn = json.dumps(rows[4])[:40]  # what a crash mid-write leaves
    (copy / store.ROWS).write_text("".join(json.dumps(r) + "\n" for r in kept) + torn)
    assert len(store.read_rows(copy)) == 4
    outcome = run_sweep(p, copy, workers=1, progress=False, resume=True)
    assert outcome.ran == 2 and outcome.reused == 4
    assert bars[-1]["initial"] == 4  # the rows found count in the bar's position, not in its rate
    again = store.read_rows(copy)
    assert len(again) == 6
    assert sorted((r["sample"], r["controller"]) for r in again) == sorted((r["sample"], r["controller"]) for r in rows)
    by_key = {(r["sample"], r["controller"]): deterministic(r) for r in rows}
    assert all(deterministic(r) == by_key[(r["sample"], r["controller"])] for r in again)


def test_a_resumed_bar_rates_only_the_units_run_since_it_started():
    import io
    import time

    from uavrig.progress import Progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    with Progress(1000, "job", unit="run", stream=tty, initial=990) as bar:
        assert "990/1000" in tty.getvalue()
        time.sleep(0.25)  # past the bar's minimum redraw interval, so that the update sets its rate
        bar.update(1000)
        d = bar._bar.format_dict
        # tqdm's rate is (units since the last redraw) / (time since it): 10 units here, over about the
        # whole elapsed time, so rate x elapsed is near 10; counting the 990 found would make it ~1000
        assert d["initial"] == 990 and d["n"] == 1000
        assert d["rate"] is not None and d["rate"] * d["elapsed"] < 100


def test_the_bar_is_drawn_on_a_terminal_that_reports_no_width(terminal_output):
    import os
    import pty

    from uavrig.progress import Progress

    master, slave = pty.openpty()  # a new pseudo-terminal: 0 columns until someone sets its size
    try:
        with os.fdopen(slave, "w") as tty:
            assert os.get_terminal_size(tty.fileno()).columns == 0
            with Progress(10, "job", unit="run", stream=tty) as bar:
                bar.update(3)
        shown = terminal_output(master)  # everything the bar wrote (several writes)
    finally:
        os.close(master)
    text = shown.decode(errors="replace")
    assert "job" in text and "3/10" in text, text


def test_resume_is_refused_when_the_sweep_changed_and_a_fresh_run_into_a_used_folder(small_run, tmp_path):
    folder, p, _, _ = small_run
    with pytest.raises(SweepError, match="already holds a sweep"):
        run_sweep(p, folder, workers=1, progress=False)
    changed = plan(Sweep.from_dict({**SMALL, "sampling": {**SMALL["sampling"], "seed": 5}}))
    with pytest.raises(SweepError, match="--resume: the sweep changed"):
        run_sweep(changed, folder, workers=1, progress=False, resume=True)
    with pytest.raises(SweepError, match="holds no sweep"):
        run_sweep(p, tmp_path / "empty", workers=1, progress=False, resume=True)


def test_resume_is_refused_when_the_code_changed(small_run, tmp_path):
    folder, p, _, _ = small_run
    copy = tmp_path / "c"
    copy.mkdir()
    manifest = json.loads((folder / store.MANIFEST).read_text())
    manifest["fingerprint"]["code"] = "0" * 16  # as if made by other sources
    (copy / store.MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(SweepError, match="code changed"):
        run_sweep(p, copy, workers=1, progress=False, resume=True)


def test_show_prints_a_scenario_that_sim_reproduces_exactly(small_run, tmp_path, capsys):
    folder, p, _, _ = small_run
    row = next(r for r in store.read_rows(folder) if r["sample"] == 2 and r["controller"] == "lqr/design1")
    assert main(["sweep", "show", str(folder), "--sample", "2", "--controller", "lqr/design1"]) == 0
    text = capsys.readouterr().out
    scenario_file = tmp_path / "sample2.yaml"
    scenario_file.write_text(text)
    assert main(["sim", str(scenario_file), "--ctrl", "lqr", "--json", "--quiet",
                 "--out", str(tmp_path / "run")]) in (0, 1)
    metrics = json.loads(capsys.readouterr().out)
    for key in ("settling_time", "final_error", "rise_time", "overshoot_pct"):
        for ax in ("x", "y"):
            assert metrics[key][ax] == row[f"{key}.{ax}"], (key, ax)
    for key in ("max_abs_phi", "max_abs_theta", "peak_T", "peak_abs_M", "saturated_fraction", "motor_clips"):
        assert metrics[key] == row[key], key
    assert main(["sweep", "show", str(folder), "--sample", "99"]) == 2
    assert "samples 0 to 2" in capsys.readouterr().err


def test_report_cli_json(small_run, capsys):
    folder, _, _, _ = small_run
    assert main(["sweep", "report", str(folder), "--json", "--no-figures"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"controllers", "worst"}
    lqr = out["controllers"]["lqr/design2"]
    assert set(lqr) >= {"runs", "success_rate", "metrics"}
    assert math.isfinite(lqr["metrics"]["peak_T"]["p95"])


def test_builtin_sweeps_load():
    sw = load_sweep("robust-load")
    assert {c.controller for c in sw.controllers} == {"pole-placement", "lqr", "nmpc"}
    assert {q.path for q in sw.quantities} >= {"params.m1", "params.c_y"}


def test_every_builtin_sweep_plans_at_its_full_count():
    """Every sample of each built-in sweep is a valid scenario (the plan refuses the whole sweep
    otherwise), so a change to what scenarios accept cannot silently break a built-in sweep."""
    from uavrig.sweep.spec import builtin_sweeps

    for name in builtin_sweeps():
        sw = load_sweep(name)
        p = plan(sw, check_controllers=False)
        assert len(p.values) == sw.n_samples and len(p.tasks) == sw.n_samples * len(sw.controllers), name


# --- interrupt and resume, other backends (slow: they start processes) -------------------------------


@pytest.mark.slow
def test_ctrl_c_keeps_every_finished_row_and_resume_adds_the_rest(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    data = {**SMALL, "set": {"duration": 2.0}, "controllers": [{"controller": "lqr", "preset": "design2"}],
            "sampling": {"method": "random", "samples": 60, "seed": 2}}
    path = write_sweep(tmp_path, data)
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "uavrig.cli", "sweep", str(path), "--out", str(out), "--workers", "2", "--json",
           "--no-figures"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(store.read_rows(out)) < 3:
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err
    first = store.read_rows(out)
    before = (out / store.ROWS).read_bytes()
    assert 3 <= len(first) < 60
    done = subprocess.run([*cmd, "--resume"], capture_output=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr.decode()
    rows = store.read_rows(out)
    keys = [(r["sample"], r["controller"]) for r in rows]
    assert len(keys) == len(set(keys)) == 60  # nothing repeated, nothing lost
    assert (out / store.ROWS).read_bytes().startswith(before[: before.rfind(b"\n") + 1])
    report = json.loads(done.stdout)
    assert report["controllers"]["lqr/design2"]["runs"] == 60 and report["run"]["reused"] == len(first)


def test_two_local_workers_give_the_rows_of_one(small_run, tmp_path):
    folder, p, _, _ = small_run
    run_sweep(p, tmp_path / "two", workers=2, progress=False)
    one = {(r["sample"], r["controller"]): deterministic(r) for r in store.read_rows(folder)}
    two = {(r["sample"], r["controller"]): deterministic(r) for r in store.read_rows(tmp_path / "two")}
    assert one == two


@pytest.mark.slow
def test_ray_gives_the_rows_of_the_local_backend(small_run, tmp_path):
    ray = pytest.importorskip("ray")
    from uavrig.sweep.run import ray_init

    folder, p, _, _ = small_run
    local = {(r["sample"], r["controller"]): deterministic(r) for r in store.read_rows(folder)}
    ray_init(None, 2)  # one local Ray for both sweeps (run_sweep leaves a Ray it did not start running)
    try:
        # one sample per task, then tasks of two samples (3 samples: a group of two and one of one)
        for per_task in (1, 2):
            out = tmp_path / f"ray{per_task}"
            run_sweep(p, out, backend="ray", workers=2, progress=False, samples_per_task=per_task)
            ray_rows = {(r["sample"], r["controller"]): deterministic(r) for r in store.read_rows(out)}
            assert ray_rows == local  # every metric bit for bit (JSON floats round-trip exactly)
            # each sample's rows are written together, as the local backend writes them
            samples = [r["sample"] for r in store.read_rows(out)]
            assert all(samples[i] == samples[i + 1] for i in range(0, len(samples), 2))
    finally:
        ray.shutdown()


def test_cli_run_with_rig_parameters_and_json(tmp_path, capsys):
    p = write_sweep(tmp_path, {**SMALL, "sampling": {**SMALL["sampling"], "samples": 1}})
    out = tmp_path / "o"
    assert main(["sweep", str(p), "--out", str(out), "--param", "m3=1.2", "--json", "--no-figures"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rows"] == report["tasks"] == 2 and report["run"]["ran"] == 2
    assert store.read_manifest(out)["base"]["params"]["m3"] == 1.2
    assert main(["sweep", str(p), "--out", str(tmp_path / "o2"), "--param", "m3=-1"]) == 2
    assert "m3" in capsys.readouterr().err
    assert main(["sweep", str(p), "--out", str(tmp_path / "o3"), "--address", "auto"]) == 2
    assert "--backend ray" in capsys.readouterr().err


def _nap(seconds: float) -> float:
    import time

    time.sleep(seconds)
    return seconds


def test_the_local_pool_stops_its_runs_in_flight_when_the_sweep_stops():
    # what Ctrl-C or an error in the sweep does to the pool: the loop over the results ends (here by
    # closing it after the first result) and the workers still running are stopped, not waited for
    import multiprocessing

    from uavrig.sweep.run import _pool_results

    before = set(multiprocessing.active_children())
    results = _pool_results(_nap, [0.0, 60.0, 60.0, 60.0], 2)
    workers = [p for p in multiprocessing.active_children() if p not in before]
    assert len(workers) == 2
    assert next(results) == 0.0
    results.close()  # the runs of 60 s in flight are terminated, the last one never starts
    assert not any(p.is_alive() for p in workers)


def test_a_plan_made_like_another_is_the_plan_made_afresh():
    # a tune's trials: the same samples, other settings; the earlier plan's checked samples and code
    # fingerprint serve the next, which is the plan made from nothing; a sweep of other samples ignores it
    import dataclasses

    from uavrig.sweep.spec import ControllerVariant

    first = Sweep.from_dict(SMALL)
    other = dataclasses.replace(first, name="other", controllers=(
        ControllerVariant(label="tuned", controller="lqr", preset="design2", settings={"R": [0.01, 0.02]}),))
    fewer = Sweep.from_dict({**SMALL, "sampling": {**SMALL["sampling"], "samples": 2}})
    earlier = plan(first)
    for sweep in (other, fewer):
        reused, fresh = plan(sweep, like=earlier), plan(sweep)
        assert reused.tasks == fresh.tasks and reused.values == fresh.values
        assert reused.fingerprint == fresh.fingerprint and reused.choice_keys == fresh.choice_keys
    assert plan(other, like=earlier).values is earlier.values  # reused, not made again
    assert plan(fewer, like=earlier).values != earlier.values


def test_a_kept_pool_serves_sweep_after_sweep_and_starts_again_after_an_early_end(tmp_path):
    # a tune's trials: the same workers for every sweep that ran to its end (no new process), the rows
    # those of a plain run in this process; a sweep stopped early takes its workers with it
    import multiprocessing

    from uavrig.sweep import WorkerPool

    p = plan(Sweep.from_dict(SMALL))
    run_sweep(p, tmp_path / "plain", workers=1, progress=False)
    plain = sorted((deterministic(r) for r in store.read_rows(tmp_path / "plain")),
                   key=lambda r: (r["sample"], r["variant"]))
    before = set(multiprocessing.active_children())
    with WorkerPool(2) as pool:
        seen = []
        for k in range(2):
            outcome = run_sweep(p, tmp_path / f"kept{k}", progress=False, pool=pool)
            assert outcome.workers == 2
            seen.append({q.pid for q in multiprocessing.active_children() if q not in before})
            rows = sorted((deterministic(r) for r in store.read_rows(tmp_path / f"kept{k}")),
                          key=lambda r: (r["sample"], r["variant"]))
            assert rows == plain  # bit for bit (the wall-clock columns aside)
        assert pool.starts == 1 and len(seen[0]) == 2 and seen[1] == seen[0]
        results = pool.results(_nap, [0.0, 60.0, 60.0, 60.0])
        assert next(results) == 0.0
        results.close()  # stopped early: the runs of 60 s in flight are terminated, not waited for
        assert not any(q.is_alive() for q in multiprocessing.active_children() if q.pid in seen[0])
        assert pool.starts == 1
        run_sweep(p, tmp_path / "again", progress=False, pool=pool)
        assert pool.starts == 2
    assert not [q for q in multiprocessing.active_children() if q not in before]  # closed: no worker left


def test_a_controller_that_raises_mid_run_is_an_error_row_not_a_divergence(tmp_path):
    toy = Path(__file__).parents[1] / "toy_controller.py"
    data = {**SMALL, "controllers": [{"controller": f"{toy}:RaisesMidRun"}], "sampling": {"samples": 1}}
    p = plan(Sweep.from_dict(data))
    run_sweep(p, tmp_path / "o", workers=1, progress=False)
    (row,) = store.read_rows(tmp_path / "o")
    assert row["status"] == "error", row["status"]
    assert "ZeroDivisionError" in row["reason"] and "a plugin bug" in row["reason"]
    entry = next(iter(make_report(tmp_path / "o", with_figures=False)["controllers"].values()))
    assert entry["errors"] == 1 and entry["diverged"] == 0


def test_a_full_disk_in_a_sweep_is_one_line(tmp_path, capsys, monkeypatch):
    import errno

    from uavrig.sweep import store as store_module

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(store_module, "write_table", full)  # the table, written after the rows
    path = write_sweep(tmp_path, {**SMALL, "controllers": [{"controller": "lqr"}], "sampling": {"samples": 1}})
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrig: error: ") and "No space left on device" in err[0], err


def test_samples_flag_is_bounded_as_the_file_is(tmp_path, capsys):
    # 1e9 draws: the file's sampling.samples is refused beyond MAX_TASKS runs; --samples must be too,
    # at once and before the --out folder is made
    path = write_sweep(tmp_path, {**SMALL, "controllers": [{"controller": "lqr"}]})
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--samples", "1000000000", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--samples" in err and "1000000" in err, err
    assert not out.exists()  # a refused sweep leaves no empty folder


def test_each_part_rate_reads_alone():
    import pandas as pd

    from uavrig.sweep.report import summarize

    rows = pd.DataFrame([
        {"sample": 0, "controller": "c", "status": "completed", "settled.x": True, "settled.y": True,
         "travel_limit_steps": 0},
        {"sample": 1, "controller": "c", "status": "diverged", "settled.x": False, "settled.y": False,
         "travel_limit_steps": 0},  # diverged (e.g. an angle), but never at a travel limit
        {"sample": 2, "controller": "c", "status": "completed", "settled.x": True, "settled.y": True,
         "travel_limit_steps": 3},
    ])
    e = summarize(rows)["controllers"]["c"]
    assert e["completed_rate"] == pytest.approx(2 / 3) and e["settled_rate"] == pytest.approx(2 / 3)
    assert e["no_travel_violation_rate"] == pytest.approx(2 / 3)  # samples 0 and 1
    assert e["success_rate"] == pytest.approx(1 / 3)


def test_the_legend_of_metrics_vs_values_covers_no_panel_and_no_title(tmp_path, monkeypatch):
    import pandas as pd
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from uavrig.sweep import report

    saved = []
    real = Figure.savefig

    def keep(fig, *args, **kwargs):
        saved.append(fig)
        return real(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    rng = np.random.default_rng(0)
    labels = ["lqr/design2", "lqr/design1", "pole-placement/poles1"]
    rows = pd.DataFrame([{"sample": k, "controller": lab, "status": "completed", "settled.x": True, "settled.y": True,
                          "travel_limit_steps": 0, "value.params.m1": float(rng.uniform(0.1, 0.8)),
                          "value.initial_state[3]": float(rng.normal(0, 0.05)), "settling_time.x": 2.0,
                          "settling_time.y": 1.0, "final_error.x": 0.001, "final_error.y": 0.001, "max_abs_phi": 0.2,
                          "peak_T": 30.0, "saturated_fraction": 0.1} for k in range(12) for lab in labels])
    written = report.figures(rows, tmp_path, labels=labels)
    fig = saved[[p.name for p in written].index("metrics_vs_values.png")]
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    assert not any(box.overlaps(ax.get_window_extent()) for ax in fig.axes)
    (title,) = [t for t in fig.findobj(Text) if t.get_text().startswith("metrics against the sampled values")]
    assert not box.overlaps(title.get_window_extent())  # the legend hid the title and the top panel's points


def test_the_pole_map_zoom_holds_every_pole_near_one():
    from uavrig.model.analysis import zoom_window

    poles = np.array([0.958 + 0.188j, 0.958 - 0.188j, 0.991 + 0.093j, 0.991 - 0.093j, 0.995, 1.0, 1.02, 0.2])
    (x0, x1), (y0, y1) = zoom_window(poles)
    near = poles[np.abs(poles - 1) < 0.35]
    assert near.size == 7
    assert np.all((x0 < near.real) & (near.real < x1) & (y0 < near.imag) & (near.imag < y1))


def test_sweep_help_names_every_builtin_sweep(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    from uavrig.sweep import builtin_sweeps

    for name in builtin_sweeps():
        assert name in out, name  # robust-start was missing


def test_local_workers_are_bounded_before_any_is_started(tmp_path, capsys):
    path = write_sweep(tmp_path, {**SMALL, "controllers": [{"controller": "lqr"}]})
    assert main(["sweep", str(path), "--workers", "100000", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--workers 100000" in err, err
    assert not (tmp_path / "o").exists()
