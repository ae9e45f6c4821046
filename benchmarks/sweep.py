"""Sweep speed: 64 samples of scenario 3 with LQR, sequentially in this process and as a sweep.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/sweep.py [--samples 64] [--workers N] [--json]

The same tasks (quantities m1, c_y and thrust_max; LQR design2; 20 s each) run

1. sequentially, one after the other in this process (``sequential_s``; the process has imported the
   loop already, as any caller of uavrig.sim.run has);
2. as a sweep on the local backend (``local_s``): from the call to the last row, starting the worker
   processes and their set-up (imports, MuJoCo model, linearization, controller design) included;
3. on a local Ray started for it, when Ray is installed: ``ray_s`` from the call to the last row, Ray's
   own start-up included, of which ``ray_startup_s`` (``ray.init``: the cluster's services and its worker
   processes, a fixed cost per cluster, not per sweep on a running one) and ``ray_sweep_s`` (the rest:
   the tasks, the set-up of each worker, its imports, MuJoCo model, linearization and designs,
   included).

``parallel_efficiency_local`` = sequential_s / (local_s x workers); ``parallel_efficiency_ray`` likewise
with ``ray_s`` (the cluster's start-up counted), ``parallel_efficiency_ray_running_cluster`` with
``ray_sweep_s`` (a sweep sent to a cluster that is already up: each worker's set-up still counted).
The rows of each backend are compared with the sequential ones, every metric bit for bit
(``rows_identical_*``). The load average before and after is printed beside the figures: on a shared
machine they move.

Ray is the optional extra: ``pip install -e '.[cluster]'`` (or ``pip install ray``) in the venv, then
the command above; without Ray the Ray keys are null.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _key(r: dict) -> tuple[int, str]:
    return (r["sample"], r["controller"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--workers", type=int, default=None, help="default: the cores available")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray backend even when installed")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ap.add_argument("--ray-samples-per-task", type=int, default=None,
                    help="samples per Ray task (default 1, the backend's default)")
    args = ap.parse_args()

    from uavrig.sweep import plan, run_sweep, store
    from uavrig.sweep.run import default_workers
    from uavrig.sweep.spec import Sweep
    from uavrig.sweep.worker import TIMING_PREFIXES, run_task

    workers = args.workers or default_workers()
    sweep = Sweep.from_dict({
        "name": "bench", "scenario": "scenario3",
        "controllers": [{"controller": "lqr", "preset": "design2"}],
        "uncertain": {
            "params.m1": {"dist": "uniform", "low": 0.1, "high": 0.8},
            "params.c_y": {"dist": "lognormal", "median": 0.3, "sigma": 0.5, "clip": [0.05, 2.0]},
            "params.thrust_max": {"dist": "uniform", "low": 15.89, "high": 17.65},
        },
        "sampling": {"method": "sobol", "samples": args.samples, "seed": 1},
    }, name="bench")
    p = plan(sweep)

    def det(r: dict) -> dict:
        return {k: v for k, v in r.items() if not k.startswith(TIMING_PREFIXES)}

    load_before = os.getloadavg()
    t0 = time.perf_counter()
    seq = [run_task(t) for t in p.tasks]
    sequential_s = time.perf_counter() - t0
    # rows as the sweep stores them (JSON) so that float values compare exactly as written
    seq_rows = {_key(r): det(json.loads(json.dumps(r))) for r in seq}

    out: dict = {"samples": args.samples, "controller": "lqr/design2", "scenario": "scenario3", "workers": workers,
                 "sequential_s": sequential_s}
    with tempfile.TemporaryDirectory() as tmp:
        first: list[float] = []
        t0 = time.perf_counter()
        run_sweep(p, Path(tmp) / "local", workers=workers, progress=False,
                  on_rows=lambda rows: first.append(time.perf_counter() - t0) if not first else None)
        out["local_s"] = time.perf_counter() - t0
        out["local_first_rows_s"] = first[0] if first else None
        raw_local = store.read_rows(Path(tmp) / "local")
        local_rows = {_key(r): det(r) for r in raw_local}
        # the share of the workers' wall time spent inside runs (the rest: start-up, hand-over, idle)
        out["local_busy_fraction"] = sum(r["run_s"] for r in raw_local) / (out["local_s"] * workers)
        out["rows_identical_local"] = local_rows == seq_rows
        out["parallel_efficiency_local"] = sequential_s / (out["local_s"] * workers)
        for key in ("ray_s", "ray_startup_s", "ray_sweep_s", "ray_first_rows_s", "ray_busy_fraction",
                    "parallel_efficiency_ray", "parallel_efficiency_ray_running_cluster", "rows_identical_ray",
                    "ray_samples_per_task", "ray_version"):
            out[key] = None
        try:
            import ray
            have_ray = not args.no_ray
        except ImportError:
            have_ray = False
        if have_ray:
            from uavrig.sweep.run import ray_init

            first = []
            t0 = time.perf_counter()
            ray_init(None, workers)  # what run_sweep does first without an address, timed apart
            t1 = time.perf_counter()
            try:
                run_sweep(p, Path(tmp) / "ray", backend="ray", workers=workers, progress=False,
                          samples_per_task=args.ray_samples_per_task,
                          on_rows=lambda rows: first.append(time.perf_counter() - t1) if not first else None)
                t2 = time.perf_counter()
            finally:
                ray.shutdown()
            out.update(ray_s=t2 - t0, ray_startup_s=t1 - t0, ray_sweep_s=t2 - t1, ray_first_rows_s=first[0],
                       ray_version=ray.__version__,
                       ray_samples_per_task=args.ray_samples_per_task or 1)
            raw_ray = store.read_rows(Path(tmp) / "ray")
            ray_rows = {_key(r): det(r) for r in raw_ray}
            out["ray_busy_fraction"] = sum(r["run_s"] for r in raw_ray) / (out["ray_sweep_s"] * workers)
            out["rows_identical_ray"] = ray_rows == seq_rows
            out["parallel_efficiency_ray"] = sequential_s / (out["ray_s"] * workers)
            out["parallel_efficiency_ray_running_cluster"] = sequential_s / (out["ray_sweep_s"] * workers)
    out["per_run_s"] = sequential_s / len(p.tasks)
    out["load_average_before"] = [round(x, 2) for x in load_before]
    out["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    out["cpus"] = os.cpu_count()
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:28s} {v:.3f}" if isinstance(v, float) else f"{k:28s} {v}")
    ok = out["rows_identical_local"] and out["rows_identical_ray"] in (None, True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
