"""HPIPM's C API called directly against CasADi's ``conic`` interface, on the NMPC's own QPs.

CasADi's HPIPM interface (``casadi.conic(..., "hpipm")``, what the NMPC uses) creates HPIPM's
dimension, QP, solution, argument and workspace structures and copies the data into them on every
call. This benchmark uses the NMPC's C shim against the ``libhpipm`` / ``libblasfeo`` shipped in the
casadi wheel (uavrig.nmpc.direct) that creates them once, and solves the same QPs, taken from a
scenario 3 run of the n30 NMPC at a converged point, both ways side by side in one process:

    python benchmarks/nmpc_hpipm_direct.py            # table
    python benchmarks/nmpc_hpipm_direct.py --json

It reports the median time of one QP call each way (thread CPU time), HPIPM's own solver time as
CasADi's stats give it, and the largest difference between the two steps (the same solver with the
same options). The shim is the one the controller's direct path uses (uavrig/nmpc/direct.py).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def load_shim() -> ctypes.CDLL:
    """The project's shim (uavrig.nmpc.direct, built into the cache on first use), loaded with its signatures."""
    from uavrig.nmpc.direct import load_shim, shim_library

    lib = shim_library()
    if lib is None:
        raise SystemExit("uavrig: error: no C compiler (or the shim did not build): nothing to measure")
    return load_shim(lib)


def qp_case() -> tuple:
    """A converged point of scenario 3 (n30): the controller and its prepared QP data with x_0 fixed."""
    from uavrig.model.plant import Plant
    from uavrig.scenario.schema import load_scenario
    from uavrig.sim import make_design, resolve

    sc, cls, _, _, settings = resolve("scenario3", "nmpc", preset="n30", overrides={"qp_interface": "casadi"})
    ctrl = cls(make_design(sc), settings)
    ctrl.reset(load_scenario("scenario3").reference)
    plant = Plant(ctrl.design.params, scene=False)
    cases = []
    for k in range(120):
        y = plant.measure()
        if k in (10, 40, 100):  # a transient and a converged point
            _, r, guess, data = ctrl._prepared
            x_u, _ = ctrl.ekf._update_fn(ctrl.ekf.x_dm, ctrl.ekf.P_dm, y)
            cases.append(ctrl.ocp.fix_x0(data, guess, x_u))
        u = ctrl.step(k * 0.05, y)
        plant.apply(u)
        plant.step(50)
    return ctrl, cases


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=500, help="calls per QP and way")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    load_start = os.getloadavg()
    ctrl, cases = qp_case()
    ocp = ctrl.ocp
    from uavrig.nmpc.direct import a_map, option_arrays

    dll = load_shim()
    if dll:
        qd = np.ascontiguousarray(np.array(ocp.stage_state_weights).ravel())
        rm = np.ascontiguousarray(ocp.input_weight.T.ravel())  # HPIPM's Q, R: H's blocks / 2, i.e. the weights
        amap = a_map(ocp)
        mode, opt, given = option_arrays({})  # HPIPM_DEFAULTS, as the controller's direct path
        handle = dll.uavrig_hpipm_create(ocp.N, 8, 2, len(amap), amap.ctypes.data, qd.ctypes.data, rm.ctypes.data,
                                         mode, opt.ctypes.data, given.ctypes.data)
        rows = []
        for case in cases:
            A, g, b, lb, ub = case
            bufs = [np.ascontiguousarray(np.array(A.nonzeros())), np.array(g.nonzeros()), np.array(b.nonzeros()),
                    np.array(lb.nonzeros()), np.array(ub.nonzeros())]
            dw = np.zeros(ocp.nw)
            it = ctypes.c_int(0)
            ptrs = [x.ctypes.data for x in bufs] + [dw.ctypes.data, ctypes.addressof(it)]
            t_cas, t_dir, t_wall = [], [], []
            for _ in range(args.repeat):  # alternated, so both see the same machine
                c0 = time.thread_time_ns()
                sol = ocp.qp(h=ocp.H, g=g, a=A, lba=b, uba=b, lbx=lb, ubx=ub)
                c1 = time.thread_time_ns()
                status = dll.uavrig_hpipm_solve(handle, *ptrs)
                c2 = time.thread_time_ns()
                t_cas.append(c1 - c0)
                t_dir.append(c2 - c1)
                t_wall.append(ocp.qp.stats()["t_wall_solver"])
            st = ocp.qp.stats()
            diff = float(np.max(np.abs(np.array(sol["x"].nonzeros()) - dw)))
            rows.append({"casadi_conic_us": float(np.median(t_cas)) / 1e3, "direct_us": float(np.median(t_dir)) / 1e3,
                         "hpipm_t_wall_solver_us": 1e6 * float(np.median(t_wall)),
                         "iterations_casadi": int(st["iter_count"]), "iterations_direct": it.value,
                         "status_direct": status, "max_abs_step_difference": diff})
    out = {"rows": rows, "load_average_1_5_15min": {"start": list(load_start), "end": list(os.getloadavg())},
           "ratio_casadi_over_direct": [r["casadi_conic_us"] / r["direct_us"] for r in rows]}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"HPIPM through casadi.conic vs its C API directly (N = {ocp.N}), thread CPU time, median of {args.repeat}")
    print(f"{'QP':>3} {'conic us':>9} {'direct us':>9} {'t_wall_solver us':>16} {'iters':>7} {'max |dw diff|':>13}")
    for i, r in enumerate(rows):
        print(f"{i:>3} {r['casadi_conic_us']:>9.1f} {r['direct_us']:>9.1f} {r['hpipm_t_wall_solver_us']:>16.1f} "
              f"{r['iterations_casadi']:>3}/{r['iterations_direct']:<3} {r['max_abs_step_difference']:>13.2e}")
    la = out["load_average_1_5_15min"]
    print("load average at start " + ", ".join(f"{v:.2f}" for v in la["start"])
          + "; at end " + ", ".join(f"{v:.2f}" for v in la["end"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
