"""The Gymnasium environment's speed against the closed loop's own, side by side in one process.

    python benchmarks/env.py [--json] [--repeats 5]

The same scenario (scenario 3, 20 s = 400 samples) with the same constant action (hover thrust) is
stepped three ways: the bare loop (``uavrig.rig.Rig.advance``, what ``uavrig sim`` drives), one
environment (``gymnasium.make("uavrig/Rig-v0")``: reward, observation and checks on top), and
``gymnasium.make_vec(..., num_envs=2, vectorization_mode="async")`` (two worker processes). Keys:
``loop_steps_per_s``, ``env_steps_per_s``, ``async2_steps_per_s`` (all samples of both workers per
second of wall time), ``env_vs_loop_ratio`` = env / loop (the environment's overhead; 1 = none) and
``async2_vs_loop_ratio``. Medians over ``--repeats`` rounds, interleaved so that load hits all alike.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np


def loop_rate(sc) -> float:
    """Samples per second of the bare Rig with a constant hover command."""
    from uavrig.rig import Rig

    rig = Rig(sc)
    u = rig.hover_input
    t0 = time.perf_counter()
    n = 0
    while not rig.done:
        rig.advance(u)
        n += 1
    return n / (time.perf_counter() - t0)


def env_rate(env, action: np.ndarray) -> float:
    """Samples per second of one environment with a constant action."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    n, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(action)
        n += 1
        done = term or trunc
    return n / (time.perf_counter() - t0)


def vec_rate(venv, action: np.ndarray, steps: int) -> float:
    """Samples per second (all workers) of a vector environment (autoreset on) for ``steps`` steps each."""
    venv.reset(seed=0)
    acts = np.tile(action, (venv.num_envs, 1))
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(acts)
    return steps * venv.num_envs / (time.perf_counter() - t0)


def main() -> None:
    """Run the rounds and print a table (or JSON)."""
    import gymnasium as gym

    from uavrig.envs import register_envs
    from uavrig.scenario.schema import load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    register_envs()
    sc = load_scenario("scenario3")
    env = gym.make("uavrig/Rig-v0", scenario="scenario3")
    hover = env.unwrapped.input_to_action(np.array(sc.params.u_hover, dtype=float))
    venv = gym.make_vec("uavrig/Rig-v0", num_envs=2, vectorization_mode="async", scenario="scenario3")
    loop, one, vec = [], [], []
    for _ in range(args.repeats):
        loop.append(loop_rate(sc))
        one.append(env_rate(env, hover))
        vec.append(vec_rate(venv, hover, sc.n_steps))
    venv.close()
    env.close()
    med = {k: statistics.median(v) for k, v in (("loop", loop), ("env", one), ("async2", vec))}
    out = {
        "loop_steps_per_s": med["loop"], "env_steps_per_s": med["env"], "async2_steps_per_s": med["async2"],
        "env_vs_loop_ratio": med["env"] / med["loop"], "async2_vs_loop_ratio": med["async2"] / med["loop"],
        "ranges": {"loop": [min(loop), max(loop)], "env": [min(one), max(one)], "async2": [min(vec), max(vec)]},
        "repeats": args.repeats, "load_average": list(os.getloadavg()), "cpus": os.cpu_count(),
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"{'what':<28} {'samples/s (median)':>18} {'range':>22}")
    for key, label in (("loop", "bare loop (Rig.advance)"), ("env", "one environment"),
                       ("async2", "make_vec async, 2 workers")):
        lo, hi = out["ranges"][key]
        print(f"{label:<28} {med[key]:>18.0f} {lo:>10.0f} - {hi:<10.0f}")
    print(f"env_vs_loop_ratio {out['env_vs_loop_ratio']:.3f}, async2_vs_loop_ratio {out['async2_vs_loop_ratio']:.3f}"
          f"  (load average {out['load_average'][0]:.2f} on {out['cpus']} CPUs)")


if __name__ == "__main__":
    main()
