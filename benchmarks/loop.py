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
* ``raw_rollout_s``: the loop's own physics, its recorded motor controls step by step, as one
  ``mujoco.rollout.rollout`` call from the same initial state (its final state is checked to be the
  loop's, bit for bit: ``rollout_same_final_state``), for scenarios without load pushes;
* ``run_s``: all of ``uavrig.sim.run`` (set-up and loop) for comparison.

On a machine shared with other work the wall-clock figures wait for the CPU; the same three are
also taken as process CPU time (``loop_cpu_s``, ``raw_mujoco_cpu_s``, and ``controller_cpu_s`` from a
fresh controller replayed on the run's measurements, its commands checked equal to the loop's) with
``loop_overhead_ratio_cpu``.

``loop_overhead_ratio`` = median loop_s / (median raw_mujoco_s + median controller_s): 1.0 would
be a loop that costs nothing beyond the physics and the controller. ``loop_overhead_ratio_rollout``
is the same against ``raw_rollout_s`` (the moving rig's physics rather than the rig at rest).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout as mujoco_rollout

from uavrig import coords, sim
from uavrig.rig import Rig, make_plant

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)


def one_repetition(scenario: str, controller: str) -> dict[str, float]:
    """One raw / loop / run measurement, side by side."""
    t0 = time.perf_counter()
    sc, cls, name, preset, settings = sim.resolve(scenario, controller)
    plant = make_plant(sc)
    design = sim.make_design(sc)
    ctrl = cls(design, settings)
    ctrl.reset(sc.reference)
    rig = Rig(sc, plant)
    setup = time.perf_counter() - t0

    # raw MuJoCo: the same number of physics steps on the same model, one call
    raw_rig = Rig(sc, make_plant(sc))
    m, d = raw_rig.plant.model, raw_rig.plant.data
    n = rig.n_steps * rig.substeps
    t0, c0 = time.perf_counter(), time.process_time()
    mujoco.mj_step(m, d, nstep=n)
    raw, raw_cpu = time.perf_counter() - t0, time.process_time() - c0

    meta: dict[str, Any] = {"controller": name, "preset": preset}
    truth = bool(getattr(ctrl, "wants_true_state", False))
    t0, c0 = time.perf_counter(), time.process_time()
    sim.drive(rig, ctrl, meta, name=name, truth=truth)
    result = rig.result(meta)
    loop, loop_cpu = time.perf_counter() - t0, time.process_time() - c0
    ctrl.close()

    # the controller's CPU time: a fresh instance replayed on the run's measurements (same commands)
    again = cls(design, settings)
    again.reset(sc.reference)
    ctrl_cpu, same_cmds = 0.0, True
    for k in range(result.t.size):
        if truth:
            again.observe_true_state(result.x[k].copy())
        y = result.y[k].copy()
        c0 = time.process_time()
        u = again.step(float(result.t[k]), y)
        ctrl_cpu += time.process_time() - c0
        again.info()
        same_cmds = same_cmds and bool(np.array_equal(np.asarray(u, dtype=float), result.u_cmd[k]))
    again.close()
    if not result.complete:
        raise SystemExit(f"benchmark run did not complete: {result.meta['end_reason']}: {result.meta['message']}")

    rollout_s, same = math.nan, False
    if not sc.disturbances:
        rr = Rig(sc, make_plant(sc))
        m, d = rr.plant.model, rr.plant.data
        s0 = np.empty(mujoco.mj_stateSize(m, _FULL))
        mujoco.mj_getState(m, d, s0, _FULL)
        controls = np.repeat(result.motors, rr.substeps, axis=0)[None]
        t0 = time.perf_counter()
        states, _ = mujoco_rollout.rollout(m, d, s0[None], controls)
        rollout_s = time.perf_counter() - t0
        z = states[0, -1, 1:1 + m.nq + m.nv]  # [time, qpos, qvel, ...]
        same = bool(np.array_equal(coords.state_from_mujoco(z[:m.nq], z[m.nq:]), result.x_fine[-1]))

    t0 = time.perf_counter()
    sim.run(scenario, controller)
    run = time.perf_counter() - t0
    return {"loop_s": loop, "raw_mujoco_s": raw, "controller_s": float(result.compute_time.sum()),
            "raw_rollout_s": rollout_s, "rollout_same_final_state": same,
            "loop_cpu_s": loop_cpu, "raw_mujoco_cpu_s": raw_cpu, "controller_cpu_s": ctrl_cpu,
            "controller_replay_same": same_cmds,
            "setup_s": setup, "run_s": run, "physics_steps": float(n), "samples": float(result.t.size)}


def _finite(v: float) -> float | None:
    return None if math.isnan(v) else v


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
    med = {k: statistics.median(float(r[k]) for r in reps) for k in reps[0]}
    ratios = [r["loop_s"] / (r["raw_mujoco_s"] + r["controller_s"]) for r in reps]
    rollout_ratio = med["loop_s"] / (med["raw_rollout_s"] + med["controller_s"])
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
        "raw_rollout_s": _finite(med["raw_rollout_s"]),
        "loop_overhead_ratio_rollout": _finite(rollout_ratio),
        "rollout_same_final_state": all(r["rollout_same_final_state"] for r in reps) if not math.isnan(
            med["raw_rollout_s"]) else None,
        "loop_cpu_s": med["loop_cpu_s"],
        "raw_mujoco_cpu_s": med["raw_mujoco_cpu_s"],
        "controller_cpu_s": med["controller_cpu_s"],
        "loop_overhead_ratio_cpu": med["loop_cpu_s"] / (med["raw_mujoco_cpu_s"] + med["controller_cpu_s"]),
        "controller_replay_same": all(r["controller_replay_same"] for r in reps),
        "setup_s": med["setup_s"],
        "run_s": med["run_s"],
        "per_run": [{k: _finite(v) if isinstance(v, float) else v for k, v in r.items()} for r in reps],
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
        ("raw_rollout_s", "the loop's own controls, one mujoco.rollout call"),
        ("setup_s", "scenario, plant, design"),
        ("run_s", "all of sim.run"),
    ]
    for key, what in rows:
        if out[key] is not None:
            print(f"  {key:<14} {out[key]:8.3f} s   {what}")
    lo, hi = out["loop_overhead_ratio_range"]
    print(f"  loop_overhead_ratio {out['loop_overhead_ratio']:.2f} (per run {lo:.2f}-{hi:.2f}; target <= 1.3)")
    print(f"  loop_overhead_ratio_cpu {out['loop_overhead_ratio_cpu']:.2f} (process CPU time: loop "
          f"{out['loop_cpu_s']:.3f} s, one call {out['raw_mujoco_cpu_s']:.3f} s, controller replayed "
          f"{out['controller_cpu_s']:.3f} s, same commands: {out['controller_replay_same']})")
    if out["loop_overhead_ratio_rollout"] is not None:
        print(f"  loop_overhead_ratio_rollout {out['loop_overhead_ratio_rollout']:.2f} "
              f"(final state the loop's bit for bit: {out['rollout_same_final_state']})")
    print(f"  load average {', '.join(f'{x:.2f}' for x in out['load_average'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
