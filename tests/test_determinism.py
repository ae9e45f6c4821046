"""A run depends on nothing that ran before it: the same scenario gives the same bits first, second and
in a fresh process, for every built-in controller.

Per-process state that could break it: the pole-placement cache (a hit must hand out the very array
a miss does, memory layout included: a strided and a contiguous gain round differently in a matrix
product), the compiled NMPC libraries (built in this process or loaded from the cache), the NMPC's
warm-up, the thrust maps kept per process (``lab``), the linearization and every design.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_run_hash import run_hash  # noqa: E402

from uavrig import sim  # noqa: E402
from uavrig.results.run import WALL_CLOCK_VALUES, RunResult  # noqa: E402
from uavrig.scenario import Scenario, load_scenario  # noqa: E402

CONTROLLERS = ("pole-placement", "lqr", "nmpc")
DURATION = 3.0  # [s] of each scenario: the pole-placement cache's layout showed from the first samples


def short(name: str) -> Scenario:
    """The built-in scenario ``name``, cut to DURATION seconds."""
    raw = {**load_scenario(name).raw, "duration": DURATION}
    return Scenario.from_dict(raw, source=f"{name} (short)", name=f"{name}-short")


def run_digest(r: RunResult) -> str:
    """SHA-256 of every array, per-step value and metric of a run, except what the wall clock decides."""
    return run_hash(r, skip_metrics=())


def digests(scenarios: tuple[str, ...], times: int = 1) -> dict[str, list[str]]:
    """``{"scenario/controller": [digest of run 1, run 2, ...]}`` in this process."""
    return {f"{s}/{c}": [run_digest(sim.run(short(s), c)) for _ in range(times)]
            for s in scenarios for c in CONTROLLERS}


def test_wall_clock_values_name_every_timing_the_nmpc_logs() -> None:
    # the NMPC logs its step, feedback and QP times per sample: wall clock, never part of "the same run"
    r = sim.run(short("scenario3"), "nmpc")
    timed = {k for k in r.values if k.endswith("_ms") or k == "budget_overrun"}
    assert timed and timed <= set(WALL_CLOCK_VALUES), timed - set(WALL_CLOCK_VALUES)


def check_fresh_first_second(scenarios: tuple[str, ...], cache_dir: Path | None = None) -> None:
    """A fresh process runs each (scenario, controller) twice (its first runs meet every cache empty);
    both equal each other and a run in this process, whose caches other tests have filled."""
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); import test_determinism as t; "
            f"print(json.dumps(t.digests({scenarios!r}, times=2)))")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
    if cache_dir is not None:  # an empty cache: the fresh process compiles the NMPC's libraries itself
        env["UAVRIG_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent)], capture_output=True, text=True,
                         env=env, timeout=300, check=True)
    fresh = json.loads(out.stdout.strip().splitlines()[-1])
    here = digests(scenarios, times=1)
    for key, (first, second) in fresh.items():
        assert first == second, f"{key}: the second run in a process differs from the first"
        assert here[key] == [first], f"{key}: a run after other work differs from a fresh process's first run"


def test_first_second_and_fresh_process_runs_are_bit_identical() -> None:
    check_fresh_first_second(("scenario3",))


@pytest.mark.slow
def test_first_second_and_fresh_process_runs_are_bit_identical_on_the_lab_rig() -> None:
    check_fresh_first_second(("scenario3", "lab"))


@pytest.mark.slow  # the NMPC's libraries are compiled in the fresh process (tens of seconds)
def test_a_run_that_compiles_the_nmpc_equals_one_that_loads_it(tmp_path: Path) -> None:
    check_fresh_first_second(("scenario3",), cache_dir=tmp_path / "cache")


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_same_run_twice_in_one_process(controller: str) -> None:
    first, second = (run_digest(sim.run(short("scenario3"), controller)) for _ in range(2))
    assert first == second
