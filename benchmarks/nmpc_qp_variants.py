"""The NMPC's QP alone: HPIPM on the QPs of a closed-loop run, in the shim's formulation and in variants.

Runs a scenario in closed loop with an NMPC preset (default ``robust`` on scenario 3), keeps some of the QPs
the direct path solved (:meth:`uavrig.nmpc.direct.DirectRTI.qp_snapshot`), and solves each again with the
casadi wheel's HPIPM, ``--reps`` times per variant, timed in C (nmpc_qp_variants.c beside this file, compiled
here with the shim's flags):

* ``shim``: the shim's own formulation and options (every state boxed, x_0 fixed by equal bounds);
* ``bounded states only``: the boxes on the OCP's auxiliary states (lagged input, previous command, bounded
  at +-1e3 so they never bind) left out; ``x0 eliminated``: x_0 taken out of the QP (b_0 += A_0 x_0);
* ``partial condensing N2=...``: HPIPM's ``d_part_cond_qp`` into N2 blocks, the IPM on the condensed QP;
* HPIPM's options: the classical Riccati recursion, no predictor-corrector, HPIPM's ``speed`` mode;
* ``iter_max=1,2,3``: the cost of each interior-point iteration.

For each: the median time per QP, the iterations, the time per iteration, the floating-point rate that
implies (:func:`uavrig.deploy.export_nmpc.hpipm_flops_per_iteration`: the uncondensed QP's count, so for the
condensed variants a comparison of times, not their rate), and the largest difference of its step from the
shim's (the IPM's tolerance; ``iter_max`` 1 and 2 stop some QPs early). It also prints the BLASFEO target
the wheel's HPIPM was built for (``blasfeo_target.h``).

    python benchmarks/nmpc_qp_variants.py [--preset robust] [--scenario scenario3] [--qps 30] [--reps 200] [--json]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent

#: (name, box the auxiliary states, eliminate x_0, N2, [square_root_alg, pred_corr, cond_pred_corr,
#: split_step, lq_fact, iter_max], mode override or None)
VARIANTS: list[tuple[str, bool, bool, int, list[int], str | None]] = [
    ("shim", True, False, 0, [-1] * 6, None),
    ("bounded states only", False, False, 0, [-1] * 6, None),
    ("bounded states only, x0 eliminated", False, True, 0, [-1] * 6, None),
    ("partial condensing N2=5", False, False, 5, [-1] * 6, None),
    ("partial condensing N2=10", False, False, 10, [-1] * 6, None),
    ("partial condensing N2=15", False, False, 15, [-1] * 6, None),
    ("classical Riccati (square_root_alg 0)", True, False, 0, [0, -1, -1, -1, -1, -1], None),
    ("no predictor-corrector", True, False, 0, [-1, 0, -1, -1, -1, -1], None),
    ("mode speed", True, False, 0, [-1] * 6, "speed"),
    ("iter_max=1", True, False, 0, [-1, -1, -1, -1, -1, 1], None),
    ("iter_max=2", True, False, 0, [-1, -1, -1, -1, -1, 2], None),
    ("iter_max=3", True, False, 0, [-1, -1, -1, -1, -1, 3], None),
]


def collect(scenario: str, preset: str, qps: int) -> list[dict[str, Any]]:
    """The QPs of one closed-loop run (every 10th from sample 50, at most ``qps``), each with the shim's step."""
    from uavrig.nmpc import direct

    sys.path.insert(0, str(HERE))
    from nmpc import closed_loop  # this folder's NMPC benchmark: the same closed loop

    kept: list[dict[str, Any]] = []
    count = [0]
    original = direct.DirectRTI.solve_qp

    def solve_qp(self: direct.DirectRTI) -> tuple[int, int]:
        out = original(self)
        count[0] += 1
        if count[0] >= 50 and count[0] % 10 == 0 and len(kept) < qps:
            snap = self.qp_snapshot()  # the data are unchanged by the solve; dw is the shim's step
            snap["iterations"] = out[1]
            kept.append(snap)
        return out

    direct.DirectRTI.solve_qp = solve_qp  # type: ignore[method-assign]
    try:
        closed_loop(scenario, "nmpc", preset, {}, None)
    finally:
        direct.DirectRTI.solve_qp = original  # type: ignore[method-assign]
    if not kept:
        raise SystemExit(f"nmpc_qp_variants: the run of {preset} on {scenario} solved no QP on the direct path")
    return kept


def build_library(tmp: Path) -> ctypes.CDLL:
    """nmpc_qp_variants.c compiled against the casadi wheel's HPIPM with the shim's flags."""
    import casadi as ca

    from uavrig.nmpc import cache

    compiler = cache.find_compiler()
    if compiler is None:
        raise SystemExit("nmpc_qp_variants: no C compiler found")
    cdir = Path(ca.__file__).parent
    flags = (*cache.build_flags(compiler), f"-I{cdir / 'include'}")
    libs = (f"-L{cdir}", "-lhpipm", "-lblasfeo", f"-Wl,-rpath,{cdir}")
    lib = tmp / "nmpc_qp_variants.so"
    cache.build((HERE / "nmpc_qp_variants.c").read_text(), "nmpc_qp_variants", lib, compiler, flags, libs)
    dll = ctypes.CDLL(str(lib))
    P, I = ctypes.c_void_p, ctypes.c_int
    dll.qpv_solve.restype = ctypes.c_double
    dll.qpv_solve.argtypes = [I] * 4 + [P] * 10 + [I, I, I, P, P, P, I, P, P, P]
    return dll


def blasfeo_target() -> str:
    """The BLASFEO target the wheel's headers declare (``TARGET_...`` other than PHANTOM), or "unknown"."""
    import casadi as ca

    path = Path(ca.__file__).parent / "include" / "blasfeo_target.h"
    try:
        found = re.findall(r"#define (TARGET_\w+)", path.read_text())
    except OSError:
        return "unknown"
    names = [t for t in found if t != "TARGET_PHANTOM" and not t.startswith("TARGET_NEED")]
    return names[0] if names else "unknown"


def run_variant(dll: ctypes.CDLL, qp: dict[str, Any], variant: tuple, reps: int) -> tuple[float, int, float]:
    """(seconds per solve, iterations, max |step - the shim's step|) of one variant on one QP."""
    from uavrig.nmpc.direct import HPIPM_MODES

    _, box_aux, elim, n2, io, mode = variant
    N, nx, nu = qp["N"], qp["nx"], qp["nu"]
    bmask = np.array([1 if (i < 8 or box_aux) else 0 for i in range(nx)], dtype=np.int32)
    a_map = np.ascontiguousarray(qp["a_map"], dtype=np.int32)
    ioa = np.array(io, dtype=np.int32)
    opt_set = np.ascontiguousarray(qp["options_set"], dtype=np.int32)
    dw = np.zeros((N + 1) * nx + N * nu)
    it, st = ctypes.c_int(), ctypes.c_int()

    def p(a: np.ndarray | None) -> int | None:
        return None if a is None else a.ctypes.data

    m = qp["mode"] if mode is None else HPIPM_MODES[mode]
    t = dll.qpv_solve(N, nx, nu, a_map.size, p(a_map), p(qp["Qd"]), p(qp["Rm"]), p(qp["S"]), p(qp["A"]), p(qp["g"]),
                      p(qp["b"]), p(qp["lbx"]), p(qp["ubx"]), p(bmask), int(elim), n2, m, p(qp["options"]),
                      p(opt_set), p(ioa), reps, p(dw), ctypes.byref(it), ctypes.byref(st))
    return t, it.value, float(np.max(np.abs(dw - qp["dw"])))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario3")
    ap.add_argument("--preset", default="robust")
    ap.add_argument("--qps", type=int, default=30, help="QPs kept from the run (default 30)")
    ap.add_argument("--reps", type=int, default=200, help="solves per QP and variant (default 200)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not 1 <= args.qps <= 1000 or not 1 <= args.reps <= 100000:
        print("nmpc_qp_variants: --qps must be 1..1000 and --reps 1..100000", file=sys.stderr)
        return 2
    from uavrig.deploy.export_nmpc import hpipm_flops_per_iteration

    load_before = os.getloadavg()
    qps = collect(args.scenario, args.preset, args.qps)
    rows: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="uavrig-qpv-") as tmp:
        dll = build_library(Path(tmp))
        for v in VARIANTS:
            res = [run_variant(dll, qp, v, args.reps) for qp in qps]
            t = np.array([r[0] for r in res]) * 1e3
            its = np.array([r[1] for r in res], float)
            per = t / np.maximum(its, 1)
            rows[v[0]] = {"qp_ms_median": float(np.median(t)), "iterations_median": float(np.median(its)),
                          "iterations_max": int(its.max()), "ms_per_iteration_median": float(np.median(per)),
                          "max_step_difference": float(max(r[2] for r in res))}
    N, nx, nu = qps[0]["N"], qps[0]["nx"], qps[0]["nu"]
    flops = hpipm_flops_per_iteration(N, nx, nu)
    for row in rows.values():
        row["gflops_per_s"] = flops / (row["ms_per_iteration_median"] * 1e-3) / 1e9
    out = {"scenario": args.scenario, "preset": args.preset, "N": N, "nx": nx, "nu": nu, "qps": len(qps),
           "reps": args.reps, "blasfeo_target": blasfeo_target(), "hpipm_flops_per_iteration": flops,
           "shim_iterations_median": float(np.median([q["iterations"] for q in qps])),
           "load_average_1min": {"start": load_before[0], "end": os.getloadavg()[0]}, "variants": rows}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{args.preset} on {args.scenario}: N={N}, nx={nx}, nu={nu}; {len(qps)} QPs x {args.reps} solves; "
          f"BLASFEO {out['blasfeo_target']}; about {flops} flops per IPM iteration; load {load_before[0]:.2f}"
          f" -> {out['load_average_1min']['end']:.2f}")
    print(f"{'variant':40s} {'QP ms':>8s} {'iters':>6s} {'ms/iter':>8s} {'GFlop/s':>8s} {'max |dstep|':>12s}")
    for name, r in rows.items():
        print(f"{name:40s} {r['qp_ms_median']:8.4f} {r['iterations_median']:6.1f} {r['ms_per_iteration_median']:8.4f} "
              f"{r['gflops_per_s']:8.2f} {r['max_step_difference']:12.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
