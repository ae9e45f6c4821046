"""Running a sweep: plan the tasks, check them before any run, execute them on a backend, keep the rows.

Backends (both run :func:`uavrig.sweep.worker.run_tasks` on chunks of tasks, one chunk = every
controller of one sample, so a row never depends on where it ran):

* ``local``: a process pool over the machine's cores (``concurrent.futures``; on Linux the workers
  are forks of this process, which has imported MuJoCo and the controllers already, see
  :func:`_mp_context`);
* ``ray``: the same chunks as Ray tasks, on a running cluster (``address``: ``auto`` or
  ``ray://host:10001``) or on a local Ray started for the sweep (no address). Ray is the optional extra
  ``cluster`` (``pip install 'uavrig[cluster]'``).

Rows are appended to the sweep folder's log as each chunk finishes (see :mod:`uavrig.sweep.store`);
``resume=True`` runs only the (sample, controller) pairs missing from it, after checking that the sweep
file and the code are those of the runs already there.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavrig.errors import InterruptError
from uavrig.sweep import store
from uavrig.sweep.sampling import sample_scenario, sample_values
from uavrig.sweep.spec import Sweep, SweepError, describe_sweep
from uavrig.sweep.worker import Task, run_chunks, run_tasks, warm_up

BACKENDS: tuple[str, ...] = ("local", "ray")


class SweepInterruptedError(InterruptError):
    """The sweep was stopped (Ctrl-C) before every run finished; what finished is kept."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"interrupted: {done} of {total} runs done and kept; run again with --resume")
        self.done = done
        self.total = total


@dataclass
class Plan:
    """The tasks of a sweep and what decides them."""

    sweep: Sweep
    tasks: list[Task]
    values: list[dict[str, Any]]
    choice_keys: list[str]
    fingerprint: dict[str, str] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """Number of runs (samples x controllers)."""
        return len(self.tasks)


@dataclass
class Outcome:
    """What :func:`run_sweep` did."""

    folder: Path
    total: int
    ran: int
    reused: int
    elapsed_s: float
    workers: int
    backend: str
    setup_s: float = 0.0


# --- planning and checking ------------------------------------------------------------------------------


def _choice_key(spec: str) -> str:
    from uavrig.registry import RegistryError, is_file_spec, load_controller_class, registered

    if not is_file_spec(spec):
        if spec not in registered():
            raise RegistryError(f"unknown controller '{spec}'; registered controllers: "
                                f"{', '.join(sorted(registered()))} (or path/to/file.py:ClassName)")
        return spec
    cls = load_controller_class(spec)
    return cls.name or cls.__name__


def plan(sweep: Sweep, *, check_controllers: bool = True, like: Plan | None = None) -> Plan:
    """Every task of the sweep, after checking each sample's scenario and each controller variant.

    ``like``: the plan of a sweep that differs from this one in its controllers (their settings) and its
    name at most, such as a tune's earlier trial: its samples, checked already, and its code fingerprint
    (the same controller classes) are taken from it instead of being made again. Any other difference
    and it is not used. The plan is the same either way.

    Raises:
        SweepError: a sample that is not a valid scenario (naming the sample, the key path and its
            value), an unknown controller or preset, or settings the controller refuses.

    """
    from uavrig.registry import RegistryError

    if like is not None and not _same_samples(like.sweep, sweep):
        like = None
    values = like.values if like is not None else _checked_values(sweep)
    keys: list[str] = []
    for i, variant in enumerate(sweep.controllers):
        try:
            keys.append(_choice_key(variant.controller))
        except RegistryError as exc:
            raise SweepError(f"{sweep.source}: controllers[{_index(sweep, i)}].controller: {exc}") from exc
    if check_controllers and values:
        _check_controllers(sweep, values[0], keys)
    tasks = [Task(sample=k, variant=j, label=variant.label, controller=variant.controller,
                  scenario=sample_scenario(sweep, k, vals, variant, choice_key=keys[j]), values=vals)
             for k, vals in enumerate(values) for j, variant in enumerate(sweep.controllers)]
    same_code = like is not None and _classes(like.sweep) == _classes(sweep)
    fp = fingerprint(sweep, code=like.fingerprint if same_code else None)
    return Plan(sweep=sweep, tasks=tasks, values=values, choice_keys=keys, fingerprint=fp)


def _same_samples(a: Sweep, b: Sweep) -> bool:
    """True when the sweeps differ in their controllers and name at most (the same samples, checked alike)."""
    import dataclasses

    return dataclasses.replace(a, controllers=(), name="") == dataclasses.replace(b, controllers=(), name="")


def _classes(sweep: Sweep) -> list[str]:
    return sorted({c.controller for c in sweep.controllers})


def _checked_values(sweep: Sweep) -> list[dict[str, Any]]:
    """The samples' values, after checking that each sample is a valid scenario (see :func:`plan`)."""
    from uavrig.scenario.schema import Scenario, ScenarioError

    values = sample_values(sweep)
    problems: list[str] = []
    for k, vals in enumerate(values):
        try:
            Scenario.from_dict(sample_scenario(sweep, k, vals), source=f"{sweep.source}: sample {k}")
        except ScenarioError as exc:
            shown = ", ".join(f"{p} = {_fmt(x)}" for p, x in vals.items())
            problems.append(f"{str(exc).splitlines()[0]} (sampled {shown}; narrow the distribution or add a clip)")
            if len(problems) >= 5:
                break
    if problems:
        raise SweepError("\n".join(problems))
    return values


def _index(sweep: Sweep, variant: int) -> int:
    """The entry of ``controllers`` that variant ``variant`` came from (a grid makes several)."""
    return sweep.controllers[variant].entry


def _check_controllers(sweep: Sweep, vals: dict[str, Any], keys: list[str]) -> None:
    """Build each controller variant once on sample 0's design: a bad preset or setting is refused now."""
    from uavrig import sim
    from uavrig.registry import RegistryError
    from uavrig.scenario.schema import Scenario

    for j, variant in enumerate(sweep.controllers):
        where = f"{sweep.source}: controllers[{_index(sweep, j)}]"
        sc = Scenario.from_dict(sample_scenario(sweep, 0, vals, variant, choice_key=keys[j]), source=where)
        try:
            sc, cls, _name, _preset, settings = sim.resolve(sc, variant.controller)
        except RegistryError as exc:
            raise SweepError(f"{where}.preset: {exc}") from exc
        try:
            ctrl = cls(sim.make_design(sc), settings)
        except (ValueError, TypeError, KeyError, ArithmeticError) as exc:
            raise SweepError(f"{where}.settings ({variant.label}): {exc}") from exc
        ctrl.close()


def _fmt(x: Any) -> str:
    return f"{x:.6g}" if isinstance(x, float) else repr(x)


#: What makes a sweep's rows, beside its controllers' modules: the plan, the workers and the runs they make.
SWEEP_MODULES: tuple[str, ...] = ("uavrig.sweep.run",)


def fingerprint(sweep: Sweep, *, code: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What decides the sweep's rows: ``sweep`` (the resolved base scenario, controllers, quantities,
    sampling and sample count) and ``code`` (the code the sweep and its runs import, and any controller
    plugin's files; :mod:`uavrig.results.provenance`), with ``code_files`` naming each file by a digest.

    ``code``: the fingerprint of a sweep of this process with the same controller classes: its ``code``
    and ``code_files`` are taken as they are (the modules it digested are the ones that run here).
    """
    spec = {
        "base": sweep.base,
        "controllers": [{"label": c.label, "controller": c.controller, "preset": c.preset,
                         "settings": dict(c.settings)} for c in sweep.controllers],
        "quantities": [{"path": q.path, "dist": q.dist, "args": dict(q.args)} for q in sweep.quantities],
        "method": sweep.method, "draws": sweep.samples, "seed": sweep.seed, "seeds": sweep.seeds,
    }
    from uavrig.registry import load_controller_class
    from uavrig.results import provenance

    if code is not None:
        return {"sweep": provenance.digest(spec)[:16], "code": code["code"], "code_files": dict(code["code_files"])}
    classes = {name: load_controller_class(name) for name in sorted({c.controller for c in sweep.controllers})}
    modules = SWEEP_MODULES + tuple(sorted({m for cls in classes.values() for m in provenance.controller_modules(cls)}))
    files = provenance.source_files(modules)
    plugins = {name: provenance.controller_code(name, cls) for name, cls in classes.items()}
    code = {"source": provenance.digest(files), "libraries": provenance.library_versions(), "controllers": plugins}
    named = {**files, **{f: d for c in plugins.values() for f, d in c["files"].items()}}
    return {"sweep": provenance.digest(spec)[:16], "code": provenance.digest(code)[:16],
            "code_files": {k: v[:16] for k, v in sorted(named.items())}}


# --- execution ----------------------------------------------------------------------------------------------


def _chunks(tasks: Sequence[Task]) -> list[list[Task]]:
    """Tasks grouped by sample (the controllers of one sample run together, in one worker)."""
    out: dict[int, list[Task]] = {}
    for t in tasks:
        out.setdefault(t.sample, []).append(t)
    return list(out.values())


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _local(chunks: list[list[Task]], workers: int, pool: WorkerPool | None = None) -> Iterator[list[dict[str, Any]]]:
    """Rows of each chunk as it finishes, from a pool of ``workers`` processes (in this process if 1).

    The pool (``pool``, kept across sweeps, or one for this sweep alone) is started here, at once (not at
    the first ``next``), before anything else of the sweep starts a thread: see :func:`_mp_context`.
    """
    if pool is not None and pool.workers > 1:
        return pool.results(run_tasks, chunks)
    if workers <= 1:
        return (run_tasks(chunk) for chunk in chunks)
    return _pool_results(run_tasks, chunks, workers)


def _pool_results(fn: Callable[[Any], Any], items: Sequence[Any], workers: int) -> Iterator[Any]:
    """``fn(item)`` for every item, in the order they finish, from a pool of ``workers`` processes started now
    and stopped at the end.
    """
    return WorkerPool(workers).results(fn, items, keep=False)


class WorkerPool:
    """Local worker processes kept for several sweeps in a row (the trials of a tune, one after another).

    Started at the first sweep that uses it (:func:`run_sweep`'s ``pool``); a sweep that ran to its end
    leaves the workers for the next, which then starts no process. A sweep that ends early (Ctrl-C, an
    error, a caller that stopped reading its rows) stops the pool at once, its runs in flight terminated,
    and the next sweep starts it again. A worker is the same whatever sweep it ran before: a row depends
    only on its task. Use it as a context manager (or call :meth:`close`).
    """

    def __init__(self, workers: int) -> None:
        self.workers = int(workers)
        self._ex: Any = None
        self._before: set[Any] = set()
        self._procs: list[Any] = []
        self._pending: set[Any] = set()
        #: How many times the worker processes were started (once, plus once after each early end).
        self.starts = 0

    def results(self, fn: Callable[[Any], Any], items: Sequence[Any], *, keep: bool = True) -> Iterator[Any]:
        """``fn(item)`` for every item, in the order they finish; the work is handed to the workers now.

        ``keep``: leave the workers running when every item finished (else stop the pool at the end).
        """
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if any(not f.done() for f in self._pending):  # a sweep that was never read to its end: start afresh
            self._stop(terminate=True)
        if self._ex is None:
            self._before = set(multiprocessing.active_children())
            self._ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=_mp_context(),
                                           initializer=_worker_init)
            self.starts += 1
        pending = {self._ex.submit(fn, c) for c in items}
        self._pending = set(pending)
        # the pool starts its workers as the work is submitted (with fork all of them at the first submit):
        # they are this process's children that were not there before (multiprocessing.active_children)
        self._procs = [p for p in multiprocessing.active_children() if p not in self._before]
        return self._drain(pending, keep)

    def _drain(self, pending: set[Any], keep: bool) -> Iterator[Any]:
        """Results as they finish; whatever ended it early (Ctrl-C, an error, ``close()``), the pool is stopped."""
        from concurrent.futures import FIRST_COMPLETED, wait

        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        finally:
            unfinished = any(not f.done() for f in pending)
            if unfinished or not keep:
                self._stop(terminate=unfinished)

    def _stop(self, *, terminate: bool) -> None:
        """Stop the pool: drop the work not started; with ``terminate``, stop the runs in flight at once.

        The runs in flight are stopped by ``terminate_workers()`` where the pool has it (Python 3.14),
        else by terminating the worker processes (``multiprocessing.Process.terminate``). The pool's
        manager thread is then waited for (``shutdown(wait=True)``, the workers being idle or stopped),
        so that the next pool of this process may fork again (:func:`_mp_context`).
        """
        ex, procs, self._ex, self._procs, self._pending = self._ex, self._procs, None, [], set()
        if ex is None:
            return
        if terminate:  # the work not started is dropped by the shutdown below (cancel_futures)
            stop = getattr(ex, "terminate_workers", None)
            if stop is not None:
                with contextlib.suppress(Exception):
                    stop()
            for proc in procs:
                with contextlib.suppress(Exception):
                    proc.terminate()
            for proc in procs:
                with contextlib.suppress(Exception):
                    proc.join(timeout=5)
        with contextlib.suppress(Exception):
            ex.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        """Stop the workers (the runs in flight, if any, terminated)."""
        self._stop(terminate=any(not f.done() for f in self._pending))

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _mp_context() -> Any:
    """How the workers start.

    ``fork`` on Linux while this process has no other thread: a worker is then a copy of this process,
    which has imported the loop already, so its set-up costs next to nothing. Otherwise
    ``forkserver`` where there is one (a server imports the loop once; every worker is a fork of it),
    else ``spawn`` (each worker imports the loop when it starts).
    """
    import multiprocessing
    import sys
    import threading

    methods = multiprocessing.get_all_start_methods()
    if sys.platform.startswith("linux") and "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["uavrig.sweep.worker", "uavrig.sim", "uavrig.registry"])
        return ctx
    return multiprocessing.get_context("spawn")


def _worker_init() -> None:
    """A pool worker: Ctrl-C is the parent's to handle (it stops the pool); import the loop once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up()


def _ray(chunks: list[list[Task]], workers: int, address: str | None,
         samples_per_task: int | None = None) -> Iterator[list[dict[str, Any]]]:
    """Rows of each chunk as it finishes, from Ray tasks (a local Ray with ``workers`` CPUs without an address).

    A Ray task runs ``samples_per_task`` chunks (default 1: one sample per task); each chunk's rows are
    yielded apart, so the log is the same as the local backend's whatever the grouping. More than one
    sample per task saves Ray's hand-over per task (small against a run on a local Ray; more on a
    remote cluster), but the rows of a task come back together, so an interrupted task loses the runs
    it had finished.
    """
    try:
        import ray
    except ImportError as exc:
        raise SweepError("the ray backend needs Ray: pip install 'uavrig[cluster]'") from exc
    started = not ray.is_initialized()
    if started:
        ray_init(address, workers)
    remote = ray.remote(num_cpus=1, max_retries=0)(run_chunks)
    cpus = int(ray.cluster_resources().get("CPU", workers))
    size = max(1, int(samples_per_task or 1))
    todo = [chunks[i:i + size] for i in range(0, len(chunks), size)]
    todo.reverse()  # popped from the end: first chunks first
    limit = max(2 * cpus, 2)
    inflight: list[Any] = []
    try:
        while todo or inflight:
            while todo and len(inflight) < limit:
                inflight.append(remote.remote(todo.pop()))
            done, inflight = ray.wait(inflight, num_returns=1)
            for ref in done:
                yield from ray.get(ref)
    finally:
        for ref in inflight:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def ray_init(address: str | None, workers: int) -> None:
    """Connect to the Ray cluster at ``address``, or start a local Ray with ``workers`` CPUs (no address).

    Raises:
        SweepError: Ray is not installed, or the cluster cannot be reached.

    """
    try:
        import ray
    except ImportError as exc:
        raise SweepError("the ray backend needs Ray: pip install 'uavrig[cluster]'") from exc
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    if address:
        kwargs["address"] = address
    else:
        kwargs["num_cpus"] = workers
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise SweepError(f"cannot connect to the Ray cluster at {address!r}: {exc}") from exc


def execute(chunks: list[list[Task]], *, backend: str, workers: int, address: str | None,
            samples_per_task: int | None = None, pool: WorkerPool | None = None) -> Iterator[list[dict]]:
    """Rows of each chunk as it finishes, on ``backend`` (``samples_per_task``: Ray's grouping, see :func:`_ray`;
    ``pool``: the local workers to use, kept across sweeps, see :class:`WorkerPool`).
    """
    if backend == "local":
        return _local(chunks, workers, pool)
    if backend == "ray":
        return _ray(chunks, workers, address, samples_per_task)
    raise SweepError(f"unknown backend {backend!r} (expected one of {', '.join(BACKENDS)})")


# --- the sweep ---------------------------------------------------------------------------------------------


def manifest_of(p: Plan) -> dict[str, Any]:
    """The manifest written into the sweep's folder."""
    from uavrig import __version__

    return {
        "format": store.FORMAT,
        "sweep": describe_sweep(p.sweep),
        "sweep_file": _jsonable(p.sweep.raw),
        "base": _jsonable(p.sweep.base),
        "fingerprint": p.fingerprint,
        "tasks": p.total,
        "controllers": [c.label for c in p.sweep.controllers],
        "quantities": [q.path for q in p.sweep.quantities],
        "report": dict(p.sweep.report),
        "uavrig_version": __version__,
    }


def _jsonable(data: Any) -> Any:
    return json.loads(json.dumps(data, default=str))


def prepare_folder(p: Plan, folder: Path, *, resume: bool) -> set[tuple[int, str]]:
    """Check the folder against the plan; returns the (sample, controller) pairs already done.

    Raises:
        SweepError: a fresh sweep into a folder that holds one, ``resume`` without a sweep there, or a
            resume whose sweep file or code changed since the rows were made.

    """
    old = store.read_manifest(folder)
    has_rows = store.rows_path(folder).exists()
    if not resume:
        if old is not None or has_rows:
            raise SweepError(f"{folder} already holds a sweep: add --resume to finish it, or choose another folder")
        store.write_manifest(folder, manifest_of(p))
        return set()
    if old is None:
        raise SweepError(f"--resume: {folder} holds no sweep (no {store.MANIFEST}); run without --resume first")
    was, now = old.get("fingerprint", {}), p.fingerprint
    if was.get("sweep") != now["sweep"]:
        raise SweepError(f"--resume: the sweep changed since {folder} was started (sweep file, base scenario or "
                         f"--samples: fingerprint {was.get('sweep')} then, {now['sweep']} now); its rows would "
                         "not be comparable: start it in another folder")
    if was.get("code") != now["code"]:
        from uavrig.results.provenance import changed_files

        files = changed_files(was.get("code_files"), now["code_files"]) if "code_files" in was else []
        named = f": {', '.join(files[:5])}{f' and {len(files) - 5} more' if len(files) > 5 else ''}" if files else ""
        raise SweepError(f"--resume: the code changed since {folder} was started{named} (code fingerprint "
                         f"{was.get('code')} then, {now['code']} now): the rows there would not be those of this "
                         "code; start the sweep in another folder")
    store.repair(folder)
    labels = {c.label for c in p.sweep.controllers}
    return {(int(r["sample"]), str(r["controller"])) for r in store.read_rows(folder)
            if r.get("controller") in labels and int(r.get("sample", -1)) < len(p.values)}


class CtrlCLatch:
    """Ctrl-C seen by this process, kept also when the KeyboardInterrupt it raised was swallowed.

    Python ignores an exception raised where it cannot propagate (a fork's at-fork handlers, a
    finalizer): a Ctrl-C that lands there is lost, and a sweep's pool forks its workers as it starts
    (a tune's again after every trial stopped early). The latch remembers it, so the sweep (or the
    tune) stops at its next check, a row, all the same. Installing it again inside an installed block
    (a tune's sweeps) keeps what it has seen.
    """

    def __init__(self) -> None:
        self.seen = False
        self._previous: Any = None
        self._depth = 0

    def __call__(self, signum: int, frame: Any) -> None:
        """The SIGINT handler: remember it, then raise KeyboardInterrupt as Python's own handler does."""
        self.seen = True
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def installed(self) -> Iterator[CtrlCLatch]:
        """The latch as the SIGINT handler while the block runs (the main thread only: else a no-op)."""
        import signal
        import threading

        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        if self._depth == 0:
            self.seen, self._previous = False, signal.signal(signal.SIGINT, self)
        self._depth += 1
        try:
            yield self
        finally:
            self._depth -= 1
            if self._depth == 0:
                signal.signal(signal.SIGINT, self._previous)

    def check(self) -> None:
        """Raise KeyboardInterrupt when a Ctrl-C was seen (and perhaps swallowed) since installed."""
        if self.seen:
            raise KeyboardInterrupt


#: The process's latch: :func:`run_sweep` installs it, and a tune around its sweeps.
CTRL_C = CtrlCLatch()


def run_sweep(
    p: Plan,
    folder: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    progress: bool = True,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    samples_per_task: int | None = None,
    pool: WorkerPool | None = None,
) -> Outcome:
    """Run the plan's missing tasks, appending each finished chunk's rows to ``folder``'s log.

    ``pool`` (local backend): worker processes kept from one sweep to the next (:class:`WorkerPool`;
    its ``workers`` then stand for ``workers``); without it the sweep starts its own and stops it.

    Raises:
        SweepError: a bad folder or resume (see :func:`prepare_folder`), or an unavailable backend.
        SweepInterruptedError: on Ctrl-C; every finished run is kept.

    """
    from uavrig.files import check_writable, folder_lock
    from uavrig.progress import Progress

    out = Path(folder)
    check_writable(out, kinds="folder", what="sweep folder")
    n_workers = pool.workers if pool is not None and backend == "local" else int(workers or default_workers())
    with folder_lock(out, what="sweep folder"), CTRL_C.installed():
        done = prepare_folder(p, out, resume=resume)
        todo = [t for t in p.tasks if (t.sample, t.label) not in done]
        t0 = time.perf_counter()
        ran = 0
        label = f"sweep {p.sweep.name} ({backend}, {n_workers} worker{'s' * (n_workers != 1)})"
        rows_in = execute(_chunks(todo), backend=backend, workers=n_workers, address=address,  # workers start
                          samples_per_task=samples_per_task, pool=pool)
        try:
            # the rows already there count in the bar's position, not in its rate or time left
            with Progress(total=p.total, label=label, unit="run", enabled=progress, initial=len(done)) as bar, \
                    store.RowWriter(out) as writer:
                try:
                    for rows in rows_in:
                        writer.write(rows)
                        ran += len(rows)
                        bar.update(len(done) + ran)
                        CTRL_C.check()  # a Ctrl-C the pool's fork swallowed stops the sweep here
                        if on_rows is not None:
                            on_rows(rows)
                except KeyboardInterrupt:
                    bar.note("interrupted")
                    raise SweepInterruptedError(len(done) + ran, p.total) from None
        finally:
            close = getattr(rows_in, "close", None)
            if close is not None:
                close()  # stops the pool (or the Ray tasks) whatever ended the loop
        return Outcome(folder=out, total=p.total, ran=ran, reused=len(done), elapsed_s=time.perf_counter() - t0,
                       workers=n_workers, backend=backend)


__all__ = ["plan", "Plan", "run_sweep", "Outcome", "SweepInterruptedError", "fingerprint", "BACKENDS", "execute",
           "default_workers", "WorkerPool", "CtrlCLatch", "CTRL_C"]
