"""The NMPC's C library (`uavrig export-c --ctrl nmpc`) against the Python NMPC's direct path, same run.

Exports the NMPC for a scenario (default scenario 3, preset n30), builds it with the system compiler,
and steps both on the same measurements and references (a closed-loop run's, the reference held
over the horizon as the HIL link gives it): the C library through its example (its own clock
around ``uavrig_nmpc_step``), the Python NMPC on its direct path (the clock around ``step``, what a
Python control loop pays). Both run the same compiled functions and the same HPIPM QP; the inputs
are compared too. Also in the same process: the Python NMPC's step median with the true state
against the EKF's (both on the direct path), and the library's sizes and operation counts.

    python benchmarks/nmpc_c.py                 # a table
    python benchmarks/nmpc_c.py --json          # one JSON object
    python benchmarks/nmpc_c.py --repeat 5 --preset n8

JSON keys: ``c_step_ms`` {median, p95, max}, ``python_step_ms`` {median, p95, max},
``c_vs_python_ratio`` (C median / Python median), ``max_input_difference_N``, ``static_bytes``
(``sizeof(uavrig_nmpc)``: every vector, fixed at export), ``workspace_bytes`` (HPIPM's structures,
allocated once by ``uavrig_nmpc_init``), ``qp_iterations`` {median, max}, ``flops_per_step`` (at
the median QP iterations) and ``flops`` (its parts: each generated function's operations counted on
its graph, HPIPM's estimated per iteration), ``truth_vs_ekf_step_ratio``, ``samples``, ``repeat``,
``load_avg``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: small matrices, no threads

import numpy as np  # noqa: E402


def stats(ms: np.ndarray) -> dict[str, float]:
    """Median, 95th percentile and maximum [ms]."""
    return {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95)), "max": float(np.max(ms))}


def export_and_build(sc: Any, preset: str, folder: Path) -> Path:
    """The scenario's NMPC exported into ``folder`` and built; the folder."""
    from uavrig import sim
    from uavrig.deploy.export_nmpc import write_nmpc_library
    from uavrig.registry import build_controller

    _, cls, _, preset_name, settings = sim.resolve(sc, "nmpc", preset=preset)
    ctrl = build_controller(cls, sim.make_design(sc), preset=preset_name, settings=settings)
    write_nmpc_library(ctrl, folder, preset=preset_name, source=f"scenario {sc.name}")
    ctrl.close()
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("uavrig: error: no C compiler (cc or gcc): nothing to measure")
    subprocess.run(["make", "-s", "-C", str(folder), f"CC={cc}", "example"], check=True, capture_output=True)
    return folder


def run_c(lib: Path, lines: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """The example on the samples: u (K, 2), status (K,), QP iterations (K,), step ms (K,), the sizes."""
    r = subprocess.run([str(lib / "example")], input=lines, capture_output=True, text=True, check=True)
    out = np.loadtxt(r.stdout.splitlines(), ndmin=2)
    words = r.stderr.split()
    sizes = {k: int(words[words.index(k) + 1]) for k in ("static_bytes", "workspace_bytes")}
    return out[:, :2], out[:, 2], out[:, 3], out[:, 4] / 1e3, sizes


def run_python(sc: Any, preset: str, y: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Python NMPC on the samples, reference held: (u (K, 2), step ms (K,))."""
    from uavrig import sim
    from uavrig.hil.client import HeldReference
    from uavrig.registry import build_controller

    _, cls, _, preset_name, settings = sim.resolve(sc, "nmpc", preset=preset)
    ctrl = build_controller(cls, sim.make_design(sc), preset=preset_name, settings=settings)
    if ctrl.path != "direct":
        raise SystemExit(f"uavrig: error: the Python NMPC runs the {ctrl.path} path here ({ctrl.path_note})")
    held = HeldReference()
    ctrl.reset(held)
    u, ms = np.empty((len(y), 2)), np.empty(len(y))
    for k in range(len(y)):
        held.value = ref[k].copy()
        t0 = time.perf_counter()
        u[k] = ctrl.step(k * sc.Ts, y[k])
        ms[k] = 1e3 * (time.perf_counter() - t0)
    ctrl.close()
    return u, ms


def truth_vs_ekf(sc: Any, preset: str) -> float:
    """Step median with the true state over the EKF's, both closed loops on the direct path."""
    from uavrig import sim

    med = {}
    for est in ("ekf", "truth"):
        r = sim.run(sc, "nmpc", preset=preset, overrides={"estimator": est})
        med[est] = float(np.median(r.values["step_time_ms"][1:]))
    return med["truth"] / med["ekf"]


def measure(scenario: str, preset: str, repeat: int) -> dict[str, Any]:
    """Everything of the module docstring, in one process."""
    from uavrig import sim
    from uavrig.scenario.schema import load_scenario

    sc = load_scenario(scenario)
    run = sim.run(sc, "nmpc", preset=preset)
    y, ref = run.y, run.reference
    lines = "\n".join(" ".join(repr(float(v)) for v in (*r, *yy)) for r, yy in zip(ref, y, strict=True)) + "\n"
    with tempfile.TemporaryDirectory(prefix="uavrig-nmpc-c-") as tmp:
        lib = export_and_build(sc, preset, Path(tmp) / "nmpc")
        info = json.loads((lib / "nmpc.json").read_text())
        c_ms, py_ms, iters, diff = [], [], [], 0.0
        for _ in range(repeat):  # interleaved: the machine's load falls on both alike
            u_c, _status, it, ms, _sizes = run_c(lib, lines)
            u_py, ms_py = run_python(sc, preset, y, ref)
            c_ms.append(ms[1:])  # the first sample prepares its QP on the spot in both
            py_ms.append(ms_py[1:])
            iters.append(it)
            diff = max(diff, float(np.max(np.abs(u_c - u_py))))
        sizes = run_c(lib, lines)[-1]
    c_all, py_all, it_all = np.concatenate(c_ms), np.concatenate(py_ms), np.concatenate(iters)
    ops = info["operations"]
    generated = ops["rti_in"]["total"] + ops["rti_out"]["total"]
    hp_iter = info["hpipm_flops_per_iteration"]
    it_med = float(np.median(it_all))
    return {
        "scenario": sc.name, "preset": preset, "samples": len(y), "repeat": repeat,
        "c_step_ms": stats(c_all), "python_step_ms": stats(py_all),
        "c_vs_python_ratio": float(np.median(c_all) / np.median(py_all)),
        "max_input_difference_N": diff,
        "static_bytes": sizes["static_bytes"], "workspace_bytes": sizes["workspace_bytes"],
        "qp_iterations": {"median": it_med, "max": float(np.max(it_all))},
        "flops_per_step": int(generated + hp_iter * it_med),
        "flops": {"generated_rti_in": ops["rti_in"]["total"], "generated_rti_out": ops["rti_out"]["total"],
                  "hpipm_per_iteration": hp_iter},
        "truth_vs_ekf_step_ratio": truth_vs_ekf(sc, preset),
        "load_avg": list(os.getloadavg()),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print a table or, with ``--json``, one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario3")
    ap.add_argument("--preset", default="n30")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repetitions (default %(default)s)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    res = measure(args.scenario, args.preset, args.repeat)
    if args.json:
        print(json.dumps(res))
        return 0
    c, p = res["c_step_ms"], res["python_step_ms"]
    print(f"{res['scenario']} / {res['preset']}, {res['samples']} samples x {res['repeat']}")
    print(f"  C step       median {c['median']:.3f} ms  p95 {c['p95']:.3f}  max {c['max']:.3f}")
    print(f"  Python step  median {p['median']:.3f} ms  p95 {p['p95']:.3f}  max {p['max']:.3f}")
    print(f"  C / Python {res['c_vs_python_ratio']:.2f}; inputs differ by at most "
          f"{res['max_input_difference_N']:.1e} N")
    print(f"  static {res['static_bytes']} B, HPIPM workspace {res['workspace_bytes']} B; QP iterations median "
          f"{res['qp_iterations']['median']:g}, max {res['qp_iterations']['max']:g}; {res['flops_per_step']} flop/step")
    print(f"  truth / EKF step median {res['truth_vs_ekf_step_ratio']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
