"""Running a tune: an Optuna study whose every trial is a sweep run through the sweep engine.

* The study lives in ``DIR/study.db`` (SQLite through Optuna's ``RDBStorage``; any storage URL with
  ``storage=``); ``DIR/tune.json`` says what it is (the tune as read, its fingerprint, the code's).
* Trial n's settings (:func:`uavrig.tune.spec.trial_settings`) run as a sweep of the tune's samples
  into ``DIR/trials/<n>/``: its rows, report and table are that sweep's (``uavrig sweep report`` reads
  them). Its objective values and constraint values come from those rows (:func:`evaluate`).
* The trials run one after another, each sweep on ``workers`` processes (or a Ray cluster): the
  study is then the same for the same file, whatever the number of workers. The local workers are
  started once and kept from trial to trial (:class:`uavrig.sweep.WorkerPool`; started again after a
  pruned trial, whose runs in flight are stopped). Each trial's sampler is
  seeded from the tune's seed and the number of trials finished before it, so a resumed study asks
  for the same settings an uninterrupted one would.
* A trial is pruned (Optuna's ``trial.report`` / ``should_prune``, state PRUNED) as soon as its rows
  show it cannot meet a rate constraint any more (more runs failed than the bound allows over all
  samples), and stopped there: the pruned trials are exactly the trials that could not meet it.
* Ctrl-C stops the sweep at once; the trial that was running is marked FAIL with the user attribute
  ``interrupted`` and its settings are queued again (``study.enqueue_trial``), so ``resume=True``
  runs it first: no finished trial is lost or run twice. A trial left RUNNING by a crash is treated
  the same way at the resume.
* At the end the winner (the best trial that meets the constraints) is written as ``DIR/best.yaml``
  and re-run, beside the baselines, on the held-out samples into ``DIR/heldout/trial-<n>/``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavrig.errors import InterruptError, RunError
from uavrig.sweep.run import CTRL_C
from uavrig.tune.spec import FAILURE_TERMS, RATES, Constraint, Tune, describe_tune, trial_settings

STUDY_DB = "study.db"
MANIFEST = "tune.json"
BEST = "best.yaml"
TRIALS_DIR = "trials"
HELDOUT_DIR = "heldout"
TUNED_LABEL = "tuned"
#: An objective term with no value (every run raised) counts as this.
NO_VALUE = 1.0e6
FORMAT = 1


class TuneInterruptedError(InterruptError):
    """The tune was stopped (Ctrl-C); finished trials are kept, the running one is queued again."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"interrupted: {done} of {total} trials finished and kept; run again with --resume")
        self.done = done
        self.total = total


#: The process's Ctrl-C latch (:class:`uavrig.sweep.run.CtrlCLatch`), shared with the sweeps a tune runs.
_CTRL_C = CTRL_C


class _HopelessError(RunError):
    """Raised from the sweep's row callback to stop a trial that can no longer meet a rate constraint."""


@dataclass
class TuneOutcome:
    """What :func:`run_tune` did."""

    folder: Path
    ran: int
    finished: int
    target: int
    elapsed_s: float
    best_trial: int | None
    heldout: dict[str, Any] | None


# --- objectives and constraints --------------------------------------------------------------------------


def sweep_duration(sweep: Any) -> float:
    from uavrig.scenario.schema import Scenario

    return float(Scenario.from_dict(dict(sweep.base), source=sweep.source).duration)


def _stat(values: np.ndarray, stat: str) -> float | None:
    from uavrig.sweep.report import cvar

    a = np.asarray(values, float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return None
    if stat == "mean":
        return float(np.mean(a))
    if stat == "median":
        return float(np.median(a))
    if stat == "p95":
        return float(np.percentile(a, 95))
    if stat == "max":
        return float(np.max(a))
    return cvar(a, 0.9)


def metric_columns(d: Any, duration: float) -> dict[str, np.ndarray]:
    """The per-run values the terms read (from :func:`uavrig.sweep.report.derive`'s rows): a run that is
    not a success counts as never settled (``settling_time`` = the run's duration).
    """
    from uavrig.sweep.report import METRICS

    out = {m: np.asarray(d[m], float).copy() for m in METRICS}
    ok = np.asarray(d["success"], bool)
    out["settling_time"][~ok] = duration
    return out


def rates(d: Any) -> dict[str, float]:
    """The sweep report's rates of the rows ``d`` (derived)."""
    n = max(len(d), 1)
    return {"success_rate": float(np.sum(d["success"]) / n), "completed_rate": float(np.sum(d["completed"]) / n),
            "settled_rate": float(np.sum(d["settled"]) / n),
            "no_travel_violation_rate": float(np.sum(d["no_travel_violation"]) / n)}


def _quantity(metric: str, stat: str, cols: Mapping[str, np.ndarray], r: Mapping[str, float]) -> float:
    if metric in RATES:
        return r[metric]
    if metric in FAILURE_TERMS:
        return 1.0 - r[FAILURE_TERMS[metric]]
    x = _stat(cols[metric], stat)
    return NO_VALUE if x is None else x


def evaluate(tune: Tune, rows: Sequence[Mapping[str, Any]], duration: float) -> dict[str, Any]:
    """The objective values, constraint values (<= 0: met) and rates of one design's rows."""
    from uavrig.sweep.report import derive
    from uavrig.sweep.store import dataframe

    d = derive(dataframe(list(rows)))
    cols = metric_columns(d, duration)
    r = rates(d)
    values = [float(sum(t.weight * _quantity(t.metric, t.stat, cols, r) for t in obj)) for obj in tune.objectives]
    cons = [constraint_value(k, _quantity(k.metric, k.stat, cols, r)) for k in tune.constraints]
    terms = {t.text: _quantity(t.metric, t.stat, cols, r) for obj in tune.objectives for t in obj}
    return {"values": values, "constraints": cons, "feasible": all(x <= 0 for x in cons), "runs": int(len(d)),
            **r, "terms": terms}


def constraint_value(k: Constraint, x: float) -> float:
    """Optuna's convention: <= 0 when ``k`` is met."""
    return float(k.bound - x) if k.op == ">=" else float(x - k.bound)


def _flag_of(rate: str) -> str:
    return {"success_rate": "success", "completed_rate": "completed", "settled_rate": "settled",
            "no_travel_violation_rate": "no_travel_violation"}[rate]


def excess_failures(tune: Tune, rows: Sequence[Mapping[str, Any]], total: int) -> float:
    """How many more runs failed a ``rate >= bound`` constraint than the bound allows over ``total`` runs
    (the largest over such constraints; > 0: the constraint can no longer be met; -inf without one).
    """
    from uavrig.sweep.report import derive
    from uavrig.sweep.store import dataframe

    rate_cons = [k for k in tune.constraints if k.metric in RATES and k.op == ">="]
    if not rate_cons or not rows:
        return -math.inf
    d = derive(dataframe(list(rows)))
    worst = -math.inf
    for k in rate_cons:
        failed = int(np.sum(~np.asarray(d[_flag_of(k.metric)], bool)))
        allowed = math.floor((1.0 - k.bound) * total + 1e-9)
        worst = max(worst, float(failed - allowed))
    return worst


class FailureCount:
    """The runs that failed each ``rate >= bound`` constraint, counted as the rows arrive: at every row the
    number :func:`excess_failures` gives for all the rows so far, without re-deriving them (a trial's
    pruning check runs at every arriving run, on the process that waits for the workers).
    """

    def __init__(self, tune: Tune, total: int) -> None:
        self.bounds = [(_flag_of(k.metric), math.floor((1.0 - k.bound) * total + 1e-9))
                       for k in tune.constraints if k.metric in RATES and k.op == ">="]
        self.failed = {flag: 0 for flag, _ in self.bounds}
        self.rows = 0

    def add(self, rows: Sequence[Mapping[str, Any]]) -> float:
        """Count ``rows``; returns the excess failures of every row counted so far (as :func:`excess_failures`)."""
        from uavrig.sweep.report import row_flags

        for row in rows:
            flags = row_flags(row)
            for flag in self.failed:
                self.failed[flag] += not flags[flag]
        self.rows += len(rows)
        return self.excess()

    def excess(self) -> float:
        """How many more runs failed than a bound allows (the largest; -inf without a rate constraint or rows)."""
        if not self.bounds or not self.rows:
            return -math.inf
        return max(float(self.failed[flag] - allowed) for flag, allowed in self.bounds)


def hopeless_pruner() -> Any:
    """An Optuna pruner: prune when the last reported value (the excess failures) is above 0."""
    import optuna

    class HopelessPruner(optuna.pruners.BasePruner):
        """Prunes a trial whose reported excess failures are > 0: it cannot meet its rate constraint."""

        def prune(self, study: Any, trial: Any) -> bool:
            step = trial.last_step
            return step is not None and trial.intermediate_values[step] > 0

    return HopelessPruner()


# --- the study -----------------------------------------------------------------------------------------------


def storage_url(folder: Path, storage: str | None) -> str:
    """The study's storage: ``storage`` when given, else ``sqlite:///DIR/study.db``."""
    return storage or f"sqlite:///{(folder / STUDY_DB).resolve()}"


def fingerprint(tune: Tune) -> dict[str, str]:
    """What decides the trials: ``tune`` (the tune as resolved, the sweep's own fingerprint) and ``code``."""
    from uavrig.results import provenance
    from uavrig.sweep.run import fingerprint as sweep_fingerprint

    sw = sweep_fingerprint(dataclasses.replace(tune.sweep, controllers=()))
    spec = {"tune": describe_tune(tune), "sweep": sw["sweep"]}
    return {"tune": provenance.digest(spec)[:16], "code": sw["code"]}


def make_sampler(tune: Tune, finished: int) -> Any:
    """The sampler of the next trial, seeded from the tune's seed and the trials finished before it."""
    import optuna

    seed = int(np.random.SeedSequence([tune.seed, finished]).generate_state(1)[0])
    if tune.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if tune.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=tune.population)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=tune.startup_trials, multivariate=True)


def constraint_values(t: Any) -> list[float]:
    """A trial's constraint values (Optuna's ``FrozenTrial.constraints``: <= 0 when met), in file order."""
    return [float(x) for x in (getattr(t, "constraints", None) or {}).values()]


def feasible(t: Any) -> bool:
    """True when the trial meets every constraint."""
    return all(x <= 0 for x in constraint_values(t))


def suggest(trial: Any, tune: Tune) -> dict[str, Any]:
    """Every parameter of the space, asked of the Optuna trial (define-by-run)."""
    out: dict[str, Any] = {}
    for p in tune.params:
        if p.kind == "choice":
            out[p.name] = trial.suggest_categorical(p.name, list(p.choices))
        elif p.kind == "int":
            out[p.name] = trial.suggest_int(p.name, int(p.low), int(p.high), step=p.step, log=p.log)
        else:
            out[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
    return out


def trial_sweep(tune: Tune, settings: Mapping[str, Any], number: int) -> Any:
    """The sweep of one trial: the tune's samples with the trial's design as its only controller."""
    from uavrig.sweep.spec import ControllerVariant

    variant = ControllerVariant(label=TUNED_LABEL, controller=tune.controller, preset=tune.preset,
                                settings=dict(settings))
    return dataclasses.replace(tune.sweep, controllers=(variant,), name=f"{tune.name}-trial{number}")


def _quiet_optuna() -> Any:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def open_study(tune: Tune, folder: Path, storage: str | None, *, create: bool) -> Any:
    """The tune's Optuna study (created with ``create``, else loaded).

    Raises:
        TuneError: the storage cannot be opened, already holds a study of this name (``create``) or holds
            none (not ``create``).

    """
    from uavrig.tune.spec import TuneError

    try:
        return _open_study(tune, folder, storage, create=create)
    except Exception as exc:  # noqa: BLE001 - Optuna and SQLAlchemy raise many kinds; each is one line here
        import optuna

        url = storage_url(folder, storage)
        if isinstance(exc, optuna.exceptions.DuplicatedStudyError):
            raise TuneError(f"--storage {url}: it already holds a study named '{tune.name}' (another folder's "
                            "tune?): give the tune another name, or --resume in that folder") from exc
        if isinstance(exc, KeyError):
            raise TuneError(f"--storage {url}: it holds no study named '{tune.name}'") from exc
        raise TuneError(f"--storage {url}: cannot open the study ({type(exc).__name__}: "
                        f"{str(exc).splitlines()[0] if str(exc) else exc!r})") from exc


def _open_study(tune: Tune, folder: Path, storage: str | None, *, create: bool) -> Any:
    optuna = _quiet_optuna()
    url = storage_url(folder, storage)
    kwargs: dict[str, Any] = {"study_name": tune.name, "storage": url, "pruner": hopeless_pruner()}
    if create:
        if tune.multi:
            kwargs["directions"] = ["minimize"] * len(tune.objectives)
        else:
            kwargs["direction"] = "minimize"
        study = optuna.create_study(**kwargs, load_if_exists=False)
        if tune.multi:
            study.set_metric_names([" + ".join(t.text for t in obj) for obj in tune.objectives])
        return study
    return optuna.load_study(**kwargs)


def counts(study: Any) -> dict[str, int]:
    """Trials by state: ``complete``, ``pruned``, ``failed`` (not counting the ``interrupted`` ones, whose
    settings were queued again), ``interrupted``, ``running``, ``waiting``.
    """
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    requeued = {t.user_attrs.get("requeued_from") for t in trials}
    out = {"complete": 0, "pruned": 0, "failed": 0, "interrupted": 0, "running": 0, "waiting": 0}
    for t in trials:
        if t.state == TrialState.COMPLETE:
            out["complete"] += 1
        elif t.state == TrialState.PRUNED:
            out["pruned"] += 1
        elif t.state == TrialState.FAIL:
            out["interrupted" if t.number in requeued else "failed"] += 1
        elif t.state == TrialState.RUNNING:
            out["running"] += 1
        elif t.state == TrialState.WAITING:
            out["waiting"] += 1
    return out


def finished(study: Any) -> int:
    """Trials that ran to an end (complete, pruned, failed by themselves)."""
    c = counts(study)
    return c["complete"] + c["pruned"] + c["failed"]


def _requeue(study: Any, number: int, params: Mapping[str, Any]) -> None:
    """Queue an interrupted trial's settings again (user attribute ``requeued_from``), then mark it FAIL."""
    from optuna.trial import TrialState

    study.enqueue_trial(dict(params), user_attrs={"requeued_from": int(number)}, skip_if_exists=False)
    study.tell(int(number), state=TrialState.FAIL)


def _recover(study: Any) -> int:
    """Trials left RUNNING (a crash, a kill): interrupted, their settings queued again. Returns how many."""
    from optuna.trial import TrialState

    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    for t in stale:
        _requeue(study, t.number, t.params)
    return len(stale)


def run_trial(tune: Tune, study: Any, folder: Path, *, duration: float, backend: str, workers: int | None,
              address: str | None, pool: Any = None, plans: list[Any] | None = None,
              done: int | None = None) -> tuple[str, Any]:
    """Ask, run and tell one trial; returns (state name, the frozen trial). ``pool``: the local workers kept
    from trial to trial (:class:`uavrig.sweep.WorkerPool`; none: the sweep starts its own). ``plans``: a
    list holding the last trial's plan, if any (its checked samples are reused, see
    :func:`uavrig.sweep.plan`), where this trial's is left. ``done``: the finished trials (counted if None).

    Raises:
        TuneInterruptedError: on Ctrl-C (the trial is marked interrupted and queued again).

    """
    import optuna
    from optuna.trial import TrialState

    from uavrig.sweep import SweepError, SweepInterruptedError, plan, run_sweep

    study.sampler = make_sampler(tune, finished(study) if done is None else done)
    trial = study.ask()
    params: dict[str, Any] = {}
    try:
        params = suggest(trial, tune)
        try:
            settings = trial_settings(tune, params)
        except ValueError as exc:
            return _fail(study, trial, f"settings: {exc}")
        trial.set_user_attr("settings", settings)
        sweep = trial_sweep(tune, settings, trial.number)
        out = folder / TRIALS_DIR / f"{trial.number:04d}"
        trial.set_user_attr("folder", str(out.relative_to(folder)))
        try:
            p = plan(sweep, like=plans[-1] if plans else None)
            if plans is not None:
                plans[:] = [p]
        except SweepError as exc:  # the design cannot be made (e.g. a Riccati equation without a solution)
            return _fail(study, trial, str(exc).splitlines()[0])
        total = p.total
        failures = FailureCount(tune, total)

        def on_rows(new: list[dict[str, Any]]) -> None:
            _CTRL_C.check()  # a Ctrl-C the pool's fork swallowed stops the sweep here
            if not tune.pruning:
                return
            excess = failures.add(new)  # = excess_failures(tune, rows so far, total), counted row by row
            if not math.isfinite(excess):
                return
            if excess <= 0:
                return
            if not tune.multi:  # Optuna's pruning (single objective only): one report, at a step that does
                # not depend on the order the rows arrived in (the excess is 1 at its first row above 0)
                trial.report(excess, step=total)
                if not trial.should_prune():
                    return
            raise _HopelessError

        pruned = False
        resume = (out / "sweep.json").exists()
        try:
            run_sweep(p, out, backend=backend, workers=workers, address=address, resume=resume, progress=False,
                      on_rows=on_rows, pool=pool)
        except _HopelessError:
            pruned = True
        except SweepInterruptedError:
            raise KeyboardInterrupt from None
        from uavrig.sweep.store import read_rows

        rows = [r for r in read_rows(out) if r.get("controller") == TUNED_LABEL]
        ev = evaluate(tune, rows, duration)
        for k, value in zip(tune.constraints, ev["constraints"], strict=True):
            # the samplers and best_trial read them (Optuna 5); a pruned trial's are "violated" (1.0), not
            # those of its first rows, which depend on the order the runs finished in
            trial.set_constraint(k.text, 1.0 if pruned else value)
        trial.set_user_attr("success_rate", ev["success_rate"])
        trial.set_user_attr("runs", ev["runs"])
        trial.set_user_attr("terms", ev["terms"])
        if pruned:
            trial.set_user_attr("pruned_after_runs", len(rows))
            study.tell(trial, state=TrialState.PRUNED)
        else:
            study.tell(trial, ev["values"] if tune.multi else ev["values"][0])
    except KeyboardInterrupt:
        with contextlib.suppress(Exception):
            _requeue(study, trial.number, params or trial.params)
        raise TuneInterruptedError(finished(study), 0) from None
    except optuna.exceptions.TrialPruned:  # pragma: no cover - pruning is told above
        study.tell(trial, state=TrialState.PRUNED)
    frozen = study.get_trials(deepcopy=False)[trial.number]
    return frozen.state.name, frozen


def _fail(study: Any, trial: Any, reason: str) -> tuple[str, Any]:
    from optuna.trial import TrialState

    trial.set_user_attr("reason", reason)
    study.tell(trial, state=TrialState.FAIL)
    return "FAIL", study.get_trials(deepcopy=False)[trial.number]


def best_trial(study: Any, tune: Tune) -> Any:
    """The winner: the best trial that meets the constraints (several objectives: of the Pareto front, the
    one with the lowest first objective); without one that meets them, the complete trial that misses them
    least. None before any trial completed.
    """
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not done:
        return None
    good = [t for t in done if feasible(t)]
    if good:
        if tune.multi:
            front = pareto_trials(study, tune)
            return min(front or good, key=lambda t: (t.values[0], t.number))
        return min(good, key=lambda t: (t.value, t.number))
    return min(done, key=lambda t: (sum(max(0.0, x) for x in constraint_values(t)), t.values[0], t.number))


def pareto_trials(study: Any, tune: Tune) -> list[Any]:
    """The Pareto front of the complete trials that meet the constraints (several objectives)."""
    from optuna.trial import TrialState

    done = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)) if feasible(t)]

    def dominated(a: Any) -> bool:
        return any(all(y <= x for x, y in zip(a.values, b.values, strict=True))
                   and any(y < x for x, y in zip(a.values, b.values, strict=True)) for b in done if b is not a)

    return sorted((t for t in done if not dominated(t)), key=lambda t: t.number)


# --- the folder ----------------------------------------------------------------------------------------------


def manifest_of(tune: Tune, fp: dict[str, str], url: str) -> dict[str, Any]:
    """The tune's manifest (``DIR/tune.json``)."""
    from uavrig import __version__

    return {"format": FORMAT, "tune": describe_tune(tune), "tune_file": json.loads(json.dumps(tune.raw, default=str)),
            "fingerprint": fp, "storage": url, "study": tune.name, "uavrig_version": __version__}


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """The manifest of the tune in ``folder``, or None."""
    p = Path(folder) / MANIFEST
    return json.loads(p.read_text()) if p.exists() else None


def prepare(tune: Tune, folder: Path, storage: str | None, *, resume: bool) -> Any:
    """Check the folder (fresh or resumed) and open the study.

    Raises:
        TuneError: a fresh tune into a folder that holds one, a resume without one, or a resume whose tune
            file or code changed.

    """
    from uavrig.files import atomic_write_text
    from uavrig.tune.spec import TuneError

    old = read_manifest(folder)
    fp = fingerprint(tune)
    url = storage_url(folder, storage)
    if not resume:
        if old is not None or (folder / STUDY_DB).exists():
            raise TuneError(f"{folder} already holds a tune: add --resume to finish it, or choose another folder")
        folder.mkdir(parents=True, exist_ok=True)
        study = open_study(tune, folder, storage, create=True)
        atomic_write_text(folder / MANIFEST, json.dumps(manifest_of(tune, fp, url), indent=2) + "\n")
        return study
    if old is None:
        raise TuneError(f"--resume: {folder} holds no tune (no {MANIFEST}); run without --resume first")
    was = old.get("fingerprint", {})
    if was.get("tune") != fp["tune"]:
        raise TuneError(f"--resume: the tune changed since {folder} was started (tune file or sweep: fingerprint "
                        f"{was.get('tune')} then, {fp['tune']} now); start it in another folder")
    if was.get("code") != fp["code"]:
        raise TuneError(f"--resume: uavrig's code changed since {folder} was started (code fingerprint "
                        f"{was.get('code')} then, {fp['code']} now); start the tune in another folder")
    return open_study(tune, folder, storage or (old.get("storage") if storage is None else storage), create=False)


def write_best(tune: Tune, study: Any, folder: Path, heldout: Mapping[str, Any] | None = None) -> Any:
    """Write ``DIR/best.yaml`` (atomically) for the winner; returns its trial (None: nothing to write)."""
    from uavrig.files import atomic_write_text
    from uavrig.registry import settings_file_text

    t = best_trial(study, tune)
    if t is None:
        return None
    info: dict[str, Any] = {"name": tune.name, "trial": int(t.number),
                            "objective": t.values[0] if not tune.multi else list(t.values),
                            "success_rate": t.user_attrs.get("success_rate"),
                            "feasible": feasible(t),
                            "samples": tune.sweep.n_samples, "sweep": tune.sweep.name}
    if heldout:
        info["heldout"] = {"objective": heldout.get("objective"), "success_rate": heldout.get("success_rate"),
                           "samples": heldout.get("samples")}
    text = settings_file_text(tune.controller, tune.preset, t.user_attrs.get("settings", {}), info,
                              comment=f"the winner of `uavrig tune {tune.source}` (trial {t.number}); "
                                      f"use it with --settings {BEST}")
    atomic_write_text(folder / BEST, text)
    return t


def run_heldout(tune: Tune, trial: Any, folder: Path, *, duration: float, backend: str, workers: int | None,
                address: str | None, progress: bool) -> dict[str, Any] | None:
    """The winner, beside the baselines, on the held-out samples: a sweep in ``DIR/heldout/trial-<n>/``.

    Returns the held-out summary: ``objective`` and ``success_rate`` of the winner, and per design
    (``controllers``) its objective, success rate and the report's metrics.
    """
    from uavrig.sweep import make_report, plan, run_sweep
    from uavrig.sweep.spec import ControllerVariant

    sw = tune.heldout_sweep()
    if sw is None or trial is None:
        return None
    variants = [ControllerVariant(label=TUNED_LABEL, controller=tune.controller, preset=tune.preset,
                                  settings=dict(trial.user_attrs.get("settings", {})))]
    variants += [ControllerVariant(label=b.label, controller=b.controller, preset=b.preset,
                                   settings=dict(b.settings), entry=i + 1) for i, b in enumerate(tune.baselines)]
    sw = dataclasses.replace(sw, controllers=tuple(variants))
    out = folder / HELDOUT_DIR / f"trial-{trial.number:04d}"
    p = plan(sw)
    run_sweep(p, out, backend=backend, workers=workers, address=address, resume=(out / "sweep.json").exists(),
              progress=progress)
    make_report(out, with_figures=True)
    return heldout_summary(tune, out, duration, trial.number)


def heldout_summary(tune: Tune, out: Path, duration: float, number: int) -> dict[str, Any]:
    """The held-out sweep's summary (see :func:`run_heldout`)."""
    from uavrig.sweep.report import derive, summarize
    from uavrig.sweep.store import dataframe, read_manifest, read_rows

    rows = read_rows(out)
    summary = summarize(dataframe(rows), read_manifest(out))
    per: dict[str, Any] = {}
    for label, entry in summary["controllers"].items():
        mine = [r for r in rows if r.get("controller") == label]
        ev = evaluate(tune, mine, duration)
        settling = _stat(metric_columns(derive(dataframe(mine)), duration)["settling_time"], "cvar90")
        per[label] = {"objective": ev["values"][0] if not tune.multi else ev["values"],
                      "success_rate": ev["success_rate"], "feasible": ev["feasible"], "runs": entry["runs"],
                      "metrics": {m: s.get("cvar90") for m, s in entry.get("metrics", {}).items()},
                      "settling_time_cvar90": settling, "terms": ev["terms"]}
    mine = per.get(TUNED_LABEL, {})
    return {"trial": int(number), "folder": str(out), "samples": summary["samples"], "seed": tune.heldout_seed,
            "objective": mine.get("objective"), "success_rate": mine.get("success_rate"), "controllers": per}


def run_tune(
    tune: Tune,
    folder: str | Path,
    *,
    trials: int | None = None,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    storage: str | None = None,
    progress: bool = True,
    heldout: bool = True,
    on_trial: Callable[[str, Any], None] | None = None,
) -> TuneOutcome:
    """Run the tune's study until it has ``trials`` finished trials, then write the winner and check it on the
    held-out samples.

    Raises:
        TuneError: a bad folder or resume (see :func:`prepare`).
        TuneInterruptedError: on Ctrl-C (finished trials kept; the running one queued again).
        uavrig.sweep.SweepInterruptedError: on Ctrl-C during the held-out sweep (its finished rows kept).

    """
    from uavrig.files import check_writable, folder_lock
    from uavrig.progress import Progress
    from uavrig.sweep.run import WorkerPool, default_workers

    out = Path(folder)
    check_writable(out, kinds="folder", what="tune folder")
    target = int(trials or tune.trials)
    duration = sweep_duration(tune.sweep)
    t0 = time.perf_counter()
    ran = 0
    with folder_lock(out, what="tune folder"):
        study = prepare(tune, out, storage, resume=resume)
        _recover(study)
        start = finished(study)
        if backend == "ray":
            from uavrig.sweep.run import ray_init

            ray_init(address, int(workers or 1))  # once for every trial (run_sweep keeps a running Ray)
        try:
            _no_tqdm_thread()  # the sweep's pool forks (cheap) only while this process has one thread
            # the trials' local workers, started once and kept from trial to trial (again after a pruned one)
            pool = WorkerPool(int(workers or default_workers())) if backend == "local" else None
            with _CTRL_C.installed(), Progress(total=target, label=f"tune {tune.name}", unit="trial",
                                                enabled=progress, initial=min(start, target)) as bar, \
                    pool or contextlib.nullcontext():
                plans: list[Any] = []  # the last trial's plan: its checked samples serve the next
                done = start
                while done < target:
                    try:
                        state, frozen = run_trial(tune, study, out, duration=duration, backend=backend,
                                                  workers=workers, address=address, pool=pool, plans=plans,
                                                  done=done)
                        _CTRL_C.check()  # the trial finished (kept), but a Ctrl-C came during it
                    except (TuneInterruptedError, KeyboardInterrupt):  # a trial left RUNNING (Ctrl-C in
                        bar.note("interrupted")  # Optuna's own calls) is queued again at the resume
                        raise TuneInterruptedError(finished(study), target) from None
                    ran += 1
                    done = finished(study)
                    best = best_trial(study, tune)
                    info = {"best": _best_text(best, tune)} if best is not None else {}
                    bar.update(done, **info)
                    if on_trial is not None:
                        on_trial(state, frozen)
            best = write_best(tune, study, out)
            summary = None
            if heldout and best is not None and tune.heldout_seed is not None:
                summary = run_heldout(tune, best, out, duration=duration, backend=backend, workers=workers,
                                      address=address, progress=progress)
                write_best(tune, study, out, summary)
        finally:
            if backend == "ray":
                import ray

                with contextlib.suppress(Exception):
                    ray.shutdown()
    return TuneOutcome(folder=out, ran=ran, finished=finished(study), target=target,
                       elapsed_s=time.perf_counter() - t0, best_trial=None if best is None else int(best.number),
                       heldout=summary)


def _best_text(t: Any, tune: Tune) -> str:
    vals = ", ".join(f"{x:.4g}" for x in t.values)
    return f"#{t.number} {vals}" + ("" if feasible(t) else " (constraints not met)")


def _no_tqdm_thread() -> None:
    """The tqdm module starts a monitor thread with its first bar; off, so that the sweeps' pools may fork."""
    with contextlib.suppress(ImportError):
        import tqdm

        tqdm.tqdm.monitor_interval = 0


__all__ = ["run_tune", "TuneOutcome", "TuneInterruptedError", "evaluate", "best_trial", "pareto_trials", "counts",
           "open_study", "read_manifest", "storage_url", "heldout_summary", "STUDY_DB", "MANIFEST", "BEST",
           "TUNED_LABEL"]
