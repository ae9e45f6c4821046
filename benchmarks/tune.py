"""Tune speed: the same study with one worker and with two, in this process, as trials per hour.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/tune.py [--tune lqr-lab] [--trials 6] [--samples 8]
                                                              [--workers 2] [--no-pruning] [--json]

The tune (default the built-in ``lqr-lab``, at ``--samples`` samples per trial, without its held-out
check) runs ``--trials`` trials into a fresh folder with ``--workers 1`` and again with ``--workers N``
(each trial's sweep on N local worker processes), from the call to the last trial, every trial's
planning, the pools' start and the study's storage included. ``parallel_speedup`` is the ratio of the
trials per hour (N workers over one); ``same_study`` says whether both studies asked for the same
settings and got the same objective values, trial by trial (they should: the trials run one after
another, each sampler seeded from the tune's seed and the trials before it). ``--no-pruning`` runs
every trial to its last sample: a pruned trial stops after its first failures, often its first run,
which a second worker cannot share, so with pruning the ratio depends on how many trials are
hopeless, without it it measures the sweeps' parallel throughput. The load average before
and after is printed beside the figures: on a shared machine they move.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _study(tune, folder: Path) -> list[tuple]:
    from uavrig.tune.study import open_study

    study = open_study(tune, folder, None, create=False)
    return [(tuple(sorted(t.params.items())), t.state.name, tuple(t.values or ())) for t in study.trials]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tune", default="lqr-lab")
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-pruning", action="store_true",
                    help="run every trial to its last sample (the sweeps' parallel throughput alone)")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = ap.parse_args()

    from uavrig.tune import load_tune, run_tune

    tune = load_tune(args.tune)
    tune = dataclasses.replace(tune, sweep=tune.sweep.with_samples(args.samples), heldout_seed=None,
                               pruning=tune.pruning and not args.no_pruning)
    load_before = os.getloadavg()
    times: dict[int, float] = {}
    studies: dict[int, list] = {}
    with tempfile.TemporaryDirectory() as tmp:
        # a one-trial study with each worker count first, untimed: the process's first imports and the
        # per-process caches (placements, compiled code) are paid before either timed study
        for workers in (1, args.workers):
            run_tune(tune, Path(tmp) / f"warm{workers}", trials=1, workers=workers, progress=False, heldout=False)
        for workers in (1, args.workers):
            folder = Path(tmp) / f"w{workers}"
            t0 = time.perf_counter()
            run_tune(tune, folder, trials=args.trials, workers=workers, progress=False, heldout=False)
            times[workers] = time.perf_counter() - t0
            studies[workers] = _study(tune, folder)
    load_after = os.getloadavg()
    per_hour = {w: 3600.0 * args.trials / t for w, t in times.items()}
    out = {
        "tune": tune.name, "trials": args.trials, "samples": args.samples, "workers": args.workers,
        "pruning": tune.pruning,
        "one_worker_s": round(times[1], 3), "n_workers_s": round(times[args.workers], 3),
        "trials_per_hour_one": round(per_hour[1], 1), "trials_per_hour_n": round(per_hour[args.workers], 1),
        "parallel_speedup": round(per_hour[args.workers] / per_hour[1], 3),
        "same_study": studies[1] == studies[args.workers],
        "load_before": [round(x, 2) for x in load_before], "load_after": [round(x, 2) for x in load_after],
        "cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
