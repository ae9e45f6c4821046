"""How close the closed loop is to raw MuJoCo: the loop against the same physics steps in one call.

    python benchmarks/loop.py [--scenario scenario3] [--ctrl lqr] [--runs 5] [--json]

Each repetition, in one process, side by side:

* ``raw_mujoco_s``: the scenario's physics steps (duration / physics step, 20,000 for scenario 3) as
  one ``mujoco.mj_step(m, d, nstep=N)`` call on the same compiled plant, motors at hover;
* ``loop_s``: the closed loop (:func:`uavrig.sim.drive` on a :class:`uavrig.rig.Rig`: every sample's
  measurement, controller step, mixer and clip, physics, fine log, checks) and building the RunResult
  with its metrics; the scenario loading, the plant's compilation and the controller's design are
  before it (``setup_s``);
* ``controller_s``: the time inside the controller's ``step`` calls of that loop (``compute_time``);
* ``run_s``: all of ``uavrig.sim.run`` (set-up and loop) for comparison.

``loop_overhead_ratio`` = median loop_s / (median raw_mujoco_s + median controller_s): 1.0 would
be a loop that costs nothing beyond the physics and the controller.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Any

import mujoco

from uavrig import sim
from uavrig.rig import Rig


def one_repetition(scenario: str, controller: str) -> dict[str, float]:
    """One raw / loop / run measurement, side by side."""
    t0 = time.perf_counter()
    sc, cls, name, preset, settings = sim.resolve(scenario, controller)
    plant = sim.make_plant(sc)
    design = sim.make_design(sc)
    ctrl = cls(design, settings)
    ctrl.reset(sc.reference)
    rig = Rig(sc, plant)
    setup = time.perf_counter() - t0

    # raw MuJoCo: the same number of physics steps on the same model, one call
    raw_rig = Rig(sc, sim.make_plant(sc))
    m, d = raw_rig.plant.model, raw_rig.plant.data
    n = rig.n_steps * rig.substeps
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    raw = time.perf_counter() - t0

    meta: dict[str, Any] = {"controller": name, "preset": preset}
    truth = bool(getattr(ctrl, "wants_true_state", False))
    t0 = time.perf_counter()
    sim.drive(rig, ctrl, meta, name=name, truth=truth)
    result = rig.result(meta)
    loop = time.perf_counter() - t0
    ctrl.close()
    if not result.complete:
        raise SystemExit(f"benchmark run did not complete: {result.meta['end_reason']}: {result.meta['message']}")

    t0 = time.perf_counter()
    sim.run(scenario, controller)
    run = time.perf_counter() - t0
    return {"loop_s": loop, "raw_mujoco_s": raw, "controller_s": float(result.compute_time.sum()),
            "setup_s": setup, "run_s": run, "physics_steps": float(n), "samples": float(result.t.size)}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print a table or JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="scenario3")
    ap.add_argument("--ctrl", default="lqr")
    ap.add_argument("--runs", type=int, default=5, help="repetitions (medians are reported; default 5)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be at least 1")

    one_repetition(args.scenario, args.ctrl)  # warm-up: imports, caches, first compilation
    reps = [one_repetition(args.scenario, args.ctrl) for _ in range(args.runs)]
    med = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
    ratios = [r["loop_s"] / (r["raw_mujoco_s"] + r["controller_s"]) for r in reps]
    out = {
        "scenario": args.scenario,
        "controller": args.ctrl,
        "runs": args.runs,
        "physics_steps": int(med["physics_steps"]),
        "samples": int(med["samples"]),
        "loop_s": med["loop_s"],
        "raw_mujoco_s": med["raw_mujoco_s"],
        "controller_s": med["controller_s"],
        "loop_overhead_ratio": med["loop_s"] / (med["raw_mujoco_s"] + med["controller_s"]),
        "loop_overhead_ratio_range": [min(ratios), max(ratios)],
        "setup_s": med["setup_s"],
        "run_s": med["run_s"],
        "per_run": reps,
        "load_average": list(os.getloadavg()),
        "machine": {"python": platform.python_version(), "mujoco": mujoco.__version__,
                    "cpu_count": os.cpu_count(), "processor": platform.processor() or platform.machine()},
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"closed loop vs raw MuJoCo: {args.scenario} with {args.ctrl}, {out['physics_steps']} physics steps, "
          f"{out['samples']} samples, median of {args.runs}")
    rows = [
        ("loop_s", "closed loop + RunResult"),
        ("raw_mujoco_s", "one mj_step(nstep) call"),
        ("controller_s", "inside controller.step"),
        ("setup_s", "scenario, plant, design"),
        ("run_s", "all of sim.run"),
    ]
    for key, what in rows:
        print(f"  {key:<14} {out[key]:8.3f} s   {what}")
    lo, hi = out["loop_overhead_ratio_range"]
    print(f"  loop_overhead_ratio {out['loop_overhead_ratio']:.2f} (per run {lo:.2f}-{hi:.2f}; target <= 1.3)")
    print(f"  load average {', '.join(f'{x:.2f}' for x in out['load_average'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
