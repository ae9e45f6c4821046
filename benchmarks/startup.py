"""Start-up and bad-input times of the ``uavrig`` command, each run as a fresh subprocess.

Every command is run ``--repeat`` times (interleaved, so a change of load hits all of them alike) and
its wall time from start to exit is reported as the median and the range. Beside the absolute times,
each command's median is given as a ratio to the median of the baseline ``python -c pass`` measured
in the same rounds (the interpreter's own start-up on this machine at this load). The load average
before and after the runs is printed too: on a shared machine the figures move with it.

With ``--baseline DIR`` (a checkout of another version of the source tree, e.g. made with
``git worktree add /tmp/old <commit>``), every command is also run with ``PYTHONPATH=DIR`` in the same
rounds, and the table gives that version's median and the ratio of the two.

Usage (from the repository root)::

    .venv/bin/python benchmarks/startup.py              # table
    .venv/bin/python benchmarks/startup.py --json       # one JSON object
    .venv/bin/python benchmarks/startup.py --repeat 9 --baseline /tmp/old

The bad-input commands must end with exit code 2 (and the others with 0); a command that does not
is reported and the script exits 1, so the table never times a command that did something else.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BASELINE = ("python -c pass", [sys.executable, "-c", "pass"], 0)


#: (arguments of ``uavrig``, expected exit code); TMP stands for a fresh temporary folder.
CASES: tuple[tuple[tuple[str, ...], int], ...] = (
    (("--help",), 0),
    (("list",), 0),
    (("sim", "nope", "--ctrl", "lqr"), 2),
    (("sim", "scenario1", "--ctrl", "nope"), 2),
    (("sim", "scenario1", "--ctrl", "lqr", "--preset", "nope"), 2),
    (("sim", "scenario1", "--ctrl", "lqr", "--param", "m1=3"), 2),
    (("sim", "scenario1", "--ctrl", "lqr", "--video", "/proc/v.mp4"), 2),
    (("check", "--set", "m1=3"), 2),
    (("analyze", "--plot", "TMP/p.xyz"), 2),
    (("export-model", "/proc/x.xml"), 2),
    (("render", "TMP/missing", "--video", "v.mp4"), 2),
    (("compare", "nope", "--ctrl", "lqr"), 2),
)


def commands(tmp: Path) -> list[tuple[str, list[str], int]]:
    """(label, argv, expected exit code) of every timed command."""
    out = []
    for args, expected in CASES:
        argv = [a.replace("TMP", str(tmp)) for a in args]
        label = "uavrig " + " ".join(a.replace("TMP/", "") for a in args)
        out.append((label, [sys.executable, "-m", "uavrig.cli", *argv], expected))
    return out


def _time(argv: list[str], cwd: Path, pythonpath: str | None = None) -> tuple[float, int, str]:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    lines = proc.stderr.strip().splitlines()
    return time.perf_counter() - t0, proc.returncode, lines[-1] if lines else ""


def _load() -> list[float]:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []


def measure(repeat: int, baseline: str | None = None) -> dict:
    """Run every command ``repeat`` times (interleaved, with the ``baseline`` source tree too when
    given); the times per command and the machine.
    """
    load_before = _load()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        cases = [BASELINE, *commands(tmp)]
        times: dict[str, list[float]] = {label: [] for label, _, _ in cases}
        old: dict[str, list[float]] = {label: [] for label, _, _ in cases}
        problems: list[str] = []
        for _ in range(repeat):
            for label, argv, expected in cases:
                dt, rc, err = _time(argv, tmp)
                if rc != expected:
                    problems.append(f"{label}: exit {rc}, expected {expected}: {err}")
                times[label].append(dt)
                if baseline:
                    old[label].append(_time(argv, tmp, baseline)[0])  # its exit code may differ: it is the old code
    base = statistics.median(times[BASELINE[0]])
    rows = []
    for label, values in times.items():
        med = statistics.median(values)
        row = {"command": label, "median_s": round(med, 3), "min_s": round(min(values), 3),
               "max_s": round(max(values), 3), "ratio_to_python": round(med / base, 2), "runs": len(values)}
        if baseline:
            old_med = statistics.median(old[label])
            row.update(baseline_median_s=round(old_med, 3), baseline_min_s=round(min(old[label]), 3),
                       baseline_max_s=round(max(old[label]), 3), ratio_to_baseline=round(med / old_med, 3))
        rows.append(row)
    return {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "load_before": load_before, "load_after": _load()},
        "rows": rows,
        "baseline": baseline or "",
        "problems": problems,
    }


def table(data: dict) -> str:
    """The measurements as a markdown table with the machine and load below it."""
    with_base = "ratio_to_baseline" in data["rows"][0]
    head = "| command | median [s] | range [s] | / python -c pass |"
    rule = "|---|---|---|---|"
    if with_base:
        head += " baseline median [s] | baseline range [s] | / baseline |"
        rule += "---|---|---|"
    lines = [head, rule]
    for r in data["rows"]:
        line = (f"| `{r['command']}` | {r['median_s']:.2f} | {r['min_s']:.2f}-{r['max_s']:.2f} "
                f"| {r['ratio_to_python']:.1f} |")
        if with_base:
            line += (f" {r['baseline_median_s']:.2f} | {r['baseline_min_s']:.2f}-{r['baseline_max_s']:.2f} "
                     f"| {r['ratio_to_baseline']:.2f} |")
        lines.append(line)
    m = data["machine"]
    lines.append("")
    base = f"; baseline {data['baseline']}" if data.get("baseline") else ""
    lines.append(f"{data['rows'][0]['runs']} runs each, interleaved{base}; {m['platform']}, Python {m['python']}, "
                 f"{m['cpus']} CPUs; load average {m['load_before']} before, {m['load_after']} after")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each command (default 5)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("--baseline", metavar="DIR", help="also time the source tree in DIR (PYTHONPATH=DIR), side by side")
    args = ap.parse_args(argv)
    data = measure(max(1, args.repeat), args.baseline)
    print(json.dumps(data, indent=2) if args.json else table(data))
    for p in data["problems"]:
        print(f"startup.py: {p}", file=sys.stderr)
    return 1 if data["problems"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
