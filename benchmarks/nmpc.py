"""NMPC speed benchmark: ours (RTI + HPIPM, compiled) against IPOPT via casadi.Opti cold-started.

Runs the closed loop of a scenario (default scenario 3, the thesis's comparison case) with the NMPC
presets and with the baseline (the same OCP solved by IPOPT, cold start each step, the thesis's
way), all in this one process, and prints a table: solve time median / p95 / max, iterations,
failures and overruns, closed-loop final error, peak commanded thrust, and the speed ratio
(baseline median / ours median, both on the first preset given: n30 by default).

    python benchmarks/nmpc.py                  # the table
    python benchmarks/nmpc.py --json           # one JSON object (speedup_vs_ipopt_cold, step_ms, qp_ms, overhead_ratio)
    python benchmarks/nmpc.py --repeat 3 --baseline-steps 100
    python benchmarks/nmpc.py --compare        # NMPC / LQR / pole placement and the NMPC presets (no timing)
    python benchmarks/nmpc.py --presets robust --json   # the robust preset against IPOPT on its own problem
    python benchmarks/nmpc.py --baseline-stage explicit  # n30's IPOPT baseline with the explicit-solve stage

Compiled artifacts come from the cache (see uavrig/nmpc/cache.py); a preset whose artifact is not
there yet is built first (the build time is reported, not counted in the solve times).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: small matrices, no threads

import numpy as np  # noqa: E402

PRESETS = ("n30", "n4", "n8", "q1", "q2", "q3")
#: The baseline controller (IPOPT via casadi.Opti, cold start each step), loaded from its file.
BASELINE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "nmpc_baseline.py") + ":IpoptBaselineController"


@dataclass
class Run:
    """What the table needs from one closed-loop run."""

    label: str
    solve_ms: np.ndarray  # (K,) wall clock: the OCP's preparation + QP
    step_ms: np.ndarray  # (K,) the whole controller step (estimator, QP, preparation, logging)
    qp_ms: np.ndarray  # (K,) the QP solver call alone
    cpu_ms: np.ndarray  # (K,) the whole step on the thread's CPU clock
    iterations: np.ndarray  # (K,)
    failures: int
    overruns: int
    final_error: float  # [m] |p - r| at the last sample
    peak_T: float  # [N] largest commanded thrust
    steps: int
    complete: bool


def closed_loop(scenario: Any, controller: str, preset: str, overrides: dict[str, Any], steps: int | None) -> Any:
    """One closed-loop run through uavrig.sim.run (the scenario cut to ``steps`` samples if given)."""

    from uavrig import sim
    from uavrig.scenario.schema import load_scenario

    sc = load_scenario(scenario)
    if steps is not None and steps < sc.n_steps:
        sc = sc.replace(duration=steps * sc.Ts)
    return sim.run(sc, controller, preset=preset, overrides=overrides)


def summarize(label: str, res: Any) -> Run:
    """Reduce a RunResult to a :class:`Run`."""
    v = res.values
    err = float(np.linalg.norm(res.x[-1, :2] - res.reference[-1]))
    return Run(
        label=label,
        solve_ms=np.asarray(v["solve_time_ms"], float),
        step_ms=np.asarray(v.get("step_time_ms", np.full(len(res.t), np.nan)), float),
        qp_ms=np.asarray(v.get("qp_time_ms", np.full(len(res.t), np.nan)), float),
        cpu_ms=np.asarray(v.get("solve_cpu_ms", np.full(len(res.t), np.nan)), float),
        iterations=np.asarray(v["iterations"], float),
        failures=int(np.nansum(v["solver_failed"])),
        overruns=int(np.nansum(v["budget_overrun"])),
        final_error=err,
        peak_T=float(np.max(res.u_cmd[:, 0])),
        steps=len(res.t),
        complete=bool(res.complete),
    )


def stats(runs: list[Run]) -> dict[str, Any]:
    """Pooled statistics over repeats of one set-up."""
    s = np.concatenate([r.solve_ms for r in runs])
    it = np.concatenate([r.iterations for r in runs])
    c = np.concatenate([r.cpu_ms for r in runs])
    st = np.concatenate([r.step_ms for r in runs])
    qp = np.concatenate([r.qp_ms for r in runs])
    return {
        "step_ms": {"median": float(np.median(st)), "p95": float(np.percentile(st, 95)), "max": float(np.max(st))},
        "qp_ms": {"median": float(np.nanmedian(qp)) if np.any(np.isfinite(qp)) else None},
        "waits": int(np.sum(st - c > 5.0)),
        "cpu_median_ms": float(np.median(c)),
        "cpu_max_ms": float(np.max(c)),
        "median_ms": float(np.median(s)),
        "p95_ms": float(np.percentile(s, 95)),
        "max_ms": float(np.max(s)),
        "run_medians_ms": [float(np.median(r.solve_ms)) for r in runs],
        "iterations_median": float(np.median(it)),
        "iterations_max": float(np.max(it)),
        "failures": sum(r.failures for r in runs),
        "overruns": sum(r.overruns for r in runs),
        "final_error_m": runs[0].final_error,
        "peak_T_N": runs[0].peak_T,
        "steps": runs[0].steps,
        "repeats": len(runs),
        "complete": runs[0].complete,
    }


def prebuild(scenario: str, preset: str, overrides: dict[str, Any]) -> float:
    """Build (or load from the cache) the compiled functions of a preset; seconds taken."""
    from uavrig.sim import make_design, resolve

    sc, cls, _, _, settings = resolve(scenario, "nmpc", preset=preset, overrides=overrides)
    t0 = time.perf_counter()
    cls(make_design(sc), settings)  # the same controller set-up the closed loop does
    return time.perf_counter() - t0


def steal_seconds() -> float | None:
    """Total CPU time the hypervisor gave to others while this VM wanted it (/proc/stat 'steal') [s]."""
    try:
        with open("/proc/stat") as fh:
            fields = fh.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def machine() -> dict[str, Any]:
    """The machine the numbers come from."""
    import casadi

    info: dict[str, Any] = {"nproc": os.cpu_count(), "python": platform.python_version(), "casadi": casadi.__version__}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return info


def compare(scenario: str, runs: list[tuple[str, str | None]] | None = None) -> list[dict[str, Any]]:
    """Controllers on ``scenario``: one metrics row per (controller, preset); preset None = the scenario's."""
    from uavrig import sim

    rows = []
    for ctrl, preset in runs or [("nmpc", None), ("lqr", None), ("pole-placement", None)]:
        m = sim.run(scenario, ctrl, preset=preset).metrics
        rows.append(
            {
                "controller": f"{ctrl}/{m.get('preset', '')}",
                "peak_T_cmd": m["peak_T_cmd"],
                "peak_T": m["peak_T"],
                "peak_abs_M_cmd": m["peak_abs_M_cmd"],
                "peak_abs_M": m["peak_abs_M"],
                "rise_x": m["rise_time"]["x"],
                "rise_y": m["rise_time"]["y"],
                "overshoot_x": m["overshoot_pct"]["x"],
                "settling_x": m["settling_time"]["x"],
                "settling_y": m["settling_time"]["y"],
                "max_abs_phi": m["max_abs_phi"],
                "saturated_fraction": m["saturated_fraction"],
            }
        )
    return rows


def print_compare(rows: list[dict[str, Any]]) -> None:
    """The comparison as a Markdown table."""

    def f(v: Any, fmt: str) -> str:
        return "never" if v is None else format(v, fmt)

    print(
        "| controller | peak T cmd / applied [N] | peak abs M cmd / applied [N m] | rise x / y [s] "
        "| overshoot x [%] | settling x / y [s] | max abs phi [rad] |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['controller']} | {r['peak_T_cmd']:.1f} / {r['peak_T']:.1f} | {r['peak_abs_M_cmd']:.2f} / "
            f"{r['peak_abs_M']:.2f} | {f(r['rise_x'], '.2f')} / {f(r['rise_y'], '.2f')} | {r['overshoot_x']:.1f} | "
            f"{f(r['settling_x'], '.2f')} / {f(r['settling_y'], '.2f')} | "
            f"{r['max_abs_phi']:.3f} |"
        )


def qp_med(row: dict[str, Any]) -> str:
    """The QP median of a row for the table."""
    v = row["qp_ms"]["median"]
    return "-" if v is None else f"{v:.3f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario3")
    ap.add_argument("--presets", default=",".join(PRESETS),
                    help="comma-separated NMPC presets; the first is timed against the baseline (default n30)")
    ap.add_argument("--repeat", type=int, default=3, help="closed-loop runs of ours for the first preset (pooled)")
    ap.add_argument("--baseline-steps", type=int, default=None, help="run the baseline for this many samples only")
    ap.add_argument("--no-baseline", action="store_true", help="skip the IPOPT baseline")
    ap.add_argument("--baseline-stage", default="thesis", choices=("thesis", "explicit"),
                    help="the baseline's stage for the thesis's presets: discrete_model's symbolic solve (thesis, "
                         "the default) or the model's explicit Cholesky solve, as the robust problem's (explicit)")
    ap.add_argument("--input-set", default=None, choices=("box", "motors"),
                    help="override the presets' input set (default: each preset's own)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("--json-out", metavar="FILE", help="also write the JSON object to FILE")
    ap.add_argument("--compare", action="store_true", help="only compare NMPC, LQR and pole placement (no timing)")
    args = ap.parse_args(argv)
    if args.compare:
        rows_c = compare(args.scenario)
        rows_p = compare(args.scenario, [("nmpc", p) for p in PRESETS])
        if args.json:
            print(json.dumps({"controllers": rows_c, "nmpc_presets": rows_p}, indent=2))
        else:
            print_compare(rows_c)
            print()
            print_compare(rows_p)
        return 0

    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    overrides: dict[str, Any] = {} if args.input_set is None else {"input_set": args.input_set}
    main_preset = presets[0]
    ours_key, base_key = f"ours {main_preset}", f"IPOPT cold {main_preset}"
    log = sys.stderr
    load_start = os.getloadavg()
    steal_start = steal_seconds()
    builds = {}
    for p in presets:
        builds[p] = prebuild(args.scenario, p, overrides)
    rows: dict[str, dict[str, Any]] = {}
    for p in presets:
        reps = args.repeat if p == main_preset else 1
        runs = []
        for i in range(reps):
            print(f"[nmpc] ours {p} run {i + 1}/{reps} ...", file=log, flush=True)
            runs.append(summarize(f"ours {p}", closed_loop(args.scenario, "nmpc", p, overrides, None)))
        rows[f"ours {p}"] = stats(runs)
    note = ""
    if not args.no_baseline:
        # the same problem as the first preset's (its model, additions, weights, bounds), solved by IPOPT
        print(f"[nmpc] baseline {base_key} ...", file=log, flush=True)
        base_overrides = dict(overrides)
        if args.baseline_stage != "thesis":
            base_overrides["baseline_stage"] = args.baseline_stage
        b = summarize(base_key, closed_loop(args.scenario, BASELINE, main_preset, base_overrides, args.baseline_steps))
        rows[base_key] = stats([b])
        if args.baseline_steps is not None:
            note = f"baseline ran the first {b.steps} samples only (its final error is not comparable)"
    out: dict[str, Any] = {
        "scenario": args.scenario,
        "load_average_1min": {"start": load_start[0], "end": os.getloadavg()[0]},
        "load_average_1_5_15min": {"start": list(load_start), "end": list(os.getloadavg())},
        "steal_s": None if steal_start is None else (steal_seconds() or 0.0) - steal_start,
        "input_set": args.input_set or "preset",
        "baseline_stage": args.baseline_stage,
        "timed_preset": main_preset,
        "machine": machine(),
        "build_or_load_s": builds,
        "rows": rows,
        "note": note,
    }
    if ours_key in rows and base_key in rows:
        out["speedup_vs_ipopt_cold"] = rows[base_key]["median_ms"] / rows[ours_key]["median_ms"]
        # the same on the thread's CPU clock, whole step against whole step: on a loaded machine a long
        # IPOPT solve is preempted many times while a sub-millisecond step mostly is not, so the
        # wall-clock ratio then flatters ours; this one does not
        out["speedup_vs_ipopt_cold_cpu"] = rows[base_key]["cpu_median_ms"] / rows[ours_key]["cpu_median_ms"]
    if ours_key in rows:
        ours = rows[ours_key]
        out["step_ms"] = ours["step_ms"]
        out["qp_ms"] = ours["qp_ms"]
        out["overhead_ratio"] = ours["step_ms"]["median"] / ours["qp_ms"]["median"]
        out["targets"] = {
            "step_median_le_0.6ms": ours["step_ms"]["median"] <= 0.6,
            "step_max_le_3ms": ours["step_ms"]["max"] <= 3.0,
            "overhead_ratio_le_2": out["overhead_ratio"] <= 2.0,
        }
        if "speedup_vs_ipopt_cold" in out:
            out["targets"]["speedup_ge_300"] = out["speedup_vs_ipopt_cold"] >= 300.0
    if args.json_out:
        with open(args.json_out, "w") as fh:
            json.dump(out, fh, indent=2)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    m = out["machine"]
    iset = args.input_set or "of each preset"
    print(f"NMPC benchmark, {args.scenario}, input set {iset}; {m.get('cpu', '?')}, nproc {m['nproc']}")
    la = out["load_average_1_5_15min"]
    print(
        "load average (1, 5, 15 min) at start " + ", ".join(f"{v:.2f}" for v in la["start"])
        + "; at end " + ", ".join(f"{v:.2f}" for v in la["end"]) + " (other work on the machine)"
    )
    if out["steal_s"] is not None:
        print(f"CPU time stolen by the hypervisor during the benchmark: {out['steal_s']:.1f} s")
    hdr = (
        f"{'set-up':<16} {'steps':>5} {'median ms':>9} {'p95 ms':>7} {'max ms':>7} {'step med':>8} {'step p95':>8} "
        f"{'step max':>8} {'qp med':>6} {'iter med':>8} "
        f"{'iter max':>8} {'fail':>4} {'overrun':>7} {'final err m':>11} {'peak T N':>8} {'cpu med':>7} "
        f"{'cpu max':>7} {'waits':>5}"
    )
    print(hdr)
    print("-" * len(hdr))
    for name, r in rows.items():
        print(
            f"{name:<16} {r['steps'] * r['repeats']:>5} {r['median_ms']:>9.3f} {r['p95_ms']:>7.3f} "
            f"{r['max_ms']:>7.3f} {r['step_ms']['median']:>8.3f} {r['step_ms']['p95']:>8.3f} "
            f"{r['step_ms']['max']:>8.3f} "
            f"{qp_med(r):>6} {r['iterations_median']:>8.0f} {r['iterations_max']:>8.0f} {r['failures']:>4} "
            f"{r['overruns']:>7} {r['final_error_m']:>11.2e} {r['peak_T_N']:>8.2f} {r['cpu_median_ms']:>7.3f} "
            f"{r['cpu_max_ms']:>7.3f} {r['waits']:>5}"
        )
    if "speedup_vs_ipopt_cold" in out:
        print(f"speed ratio (IPOPT cold median / ours median, {main_preset}): {out['speedup_vs_ipopt_cold']:.1f}x")
        print(f"the same on the CPU clock (whole steps): {out['speedup_vs_ipopt_cold_cpu']:.1f}x")
    if "overhead_ratio" in out:
        print(f"overhead ratio (whole step median / QP call median, {main_preset}): {out['overhead_ratio']:.2f}")
        print("targets: " + ", ".join(f"{k} {'met' if v else 'MISSED'}" for k, v in out["targets"].items()))
    print("build or load of the compiled functions [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in builds.items()))
    if ours_key in rows:
        print(f"{ours_key} per-run medians [ms]: " + ", ".join(f"{v:.3f}" for v in rows[ours_key]["run_medians_ms"]))
    if note:
        print("note: " + note)
    print("median/p95/max: preparation + QP (the solve); 'step': the whole controller step (estimator, QP,")
    print("preparation of the next sample, logging); 'qp med': the QP solver call alone (IPOPT: its solve)")
    print("iterations: ours = SQP iterations (1 = real-time iteration); IPOPT = interior-point iterations")
    print("times are wall clock; 'cpu' columns: the whole step on the thread's CPU clock (ours; IPOPT: its")
    print("step too); 'waits': steps whose wall time exceeded their CPU time by > 5 ms (the process was not running);")
    print("time stolen by the hypervisor counts as CPU time in a virtual machine, so it shows in both")
    return 0


if __name__ == "__main__":
    sys.exit(main())
