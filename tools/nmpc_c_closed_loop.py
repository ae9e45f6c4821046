"""The NMPC's real-time iteration as generated C (qrqp) against the Python NMPC (HPIPM), in closed loop.

    python tools/nmpc_c_closed_loop.py [--scenario scenario3] [--preset n30] [--out build/nmpc-c]

Generates and compiles the step (uavrig.deploy.nmpc_c), runs the scenario with it on the true state,
runs `uavrig sim` with the NMPC on the true state (estimator: truth), and prints the largest state
difference and the step times of both (docs/deploy.md).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from uavrig import sim
from uavrig.deploy.nmpc_c import GeneratedRTI, build
from uavrig.nmpc.ocp import OCP
from uavrig.registry import load_controller_class, resolve_settings
from uavrig.rig import Rig
from uavrig.scenario.schema import load_scenario


def main() -> None:
    """Build, run both, print the comparison."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario3")
    ap.add_argument("--preset", default="n30")
    ap.add_argument("--out", type=Path, default=Path("build/nmpc-c"))
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    design = sim.make_design(sc)
    cls = load_controller_class("nmpc")
    _, settings = resolve_settings(cls, args.preset, {"estimator": "truth"})
    ocp = OCP(design.params, cls(design, settings).ocp_settings, compile=False)
    t0 = time.perf_counter()
    lib = build(ocp, args.out)
    print(f"generated and compiled {lib} ({lib.stat().st_size / 1e3:.0f} kB) in {time.perf_counter() - t0:.1f} s")
    gen, rig, times = GeneratedRTI(ocp, lib), Rig(sc), []
    while not rig.done:
        r = ocp.reference_vector(sc.reference, rig.t)
        r_next = ocp.reference_vector(sc.reference, rig.t + sc.Ts)
        t1 = time.perf_counter()
        u = gen.step(rig.true_state, r, r_next)
        times.append(time.perf_counter() - t1)
        rig.advance(u)
    res = rig.result({})
    ref = sim.run(sc, "nmpc", preset=args.preset, overrides={"estimator": "truth"})
    dx = np.abs(res.x - ref.x).max()
    py = ref.values["step_time_ms"]
    ms = np.array(times) * 1e3
    print(f"{args.scenario}, {args.preset}: largest state difference {dx:.1e} over {len(res.t)} samples; "
          f"settling (C, Python) x {res.metrics['settling_time']['x']}, {ref.metrics['settling_time']['x']} s")
    print(f"step time [ms] median / p95 / max: generated C (qrqp) {np.median(ms):.2f} / {np.percentile(ms, 95):.2f}"
          f" / {ms.max():.2f}; Python NMPC (HPIPM) {np.median(py):.2f} / {np.percentile(py, 95):.2f} / {py.max():.2f}")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
