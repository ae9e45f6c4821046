"""What a worker does: run one sample with one controller through :func:`uavrig.sim.run`, return its row.

The same function runs in the local process pool, in a Ray task and in a plain loop: a row depends
only on the task (a fully resolved scenario and a controller), never on where it ran. A run that
diverges is a row with ``status = "diverged"`` and its reason; one that raises (a design that fails
for these parameters, a controller whose ``reset`` or ``step`` raised) is a row with ``status = "error"``
and the exception's text (a controller that raised mid-run keeps the metrics of its partial run).
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: Metric keys not copied into a row (they repeat a row's own columns).
_SKIP = {"scenario", "controller", "preset", "message"}
#: Columns whose values depend on the machine's load, not on the run (left out of bit-for-bit checks).
TIMING_PREFIXES: tuple[str, ...] = ("compute_time_ms", "solve_time_ms", "run_s")


@dataclass(frozen=True)
class Task:
    """One run of a sweep: sample ``sample`` (its scenario mapping) with controller variant ``variant``."""

    sample: int
    variant: int
    label: str
    controller: str
    scenario: Mapping[str, Any]
    values: Mapping[str, Any]


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as dotted columns (``settling_time.x``); lists as JSON text; numbers as floats/ints."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        elif isinstance(value, (list, tuple)):
            out[name] = json.dumps(list(value))
        elif isinstance(value, float) and not math.isfinite(value):
            out[name] = None
        else:
            out[name] = value
    return out


def run_task(task: Task) -> dict[str, Any]:
    """The row of one task (never raises for a failing run: the failure is the row's status and reason)."""
    from uavrig import sim
    from uavrig.scenario.schema import Scenario

    row: dict[str, Any] = {"sample": task.sample, "controller": task.label, "controller_name": task.controller,
                           "variant": task.variant}
    row.update({f"value.{k}": (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in task.values.items()})
    t0 = time.perf_counter()
    try:
        sc = Scenario.from_dict(dict(task.scenario), source=f"sample {task.sample}",
                                name=str(task.scenario.get("name", "sample")))
        row["seed"] = sc.seed
        result = sim.run(sc, task.controller)
    except Exception as exc:  # noqa: BLE001 - any failure of one run is that run's row, never a lost sweep
        row.update(status="error", reason=f"{type(exc).__name__}: {exc}".strip(),
                   run_s=time.perf_counter() - t0)
        if os.environ.get("UAVRIG_SWEEP_TRACEBACK"):
            row["traceback"] = traceback.format_exc()
        return row
    m = result.metrics
    row["preset"] = result.meta.get("preset", "")
    row["settings"] = json.dumps(result.meta.get("settings", {}), sort_keys=True)
    if result.meta.get("end_reason") == "controller_error":  # the controller raised: an error, not a divergence
        row["status"] = "error"
        if os.environ.get("UAVRIG_SWEEP_TRACEBACK"):
            row["traceback"] = (result.meta.get("exception") or {}).get("traceback", "")
    else:
        row["status"] = "completed" if m.get("complete", True) and not m.get("diverged") else "diverged"
    row["reason"] = m.get("message", "") or ""
    row.update(flatten({k: val for k, val in m.items() if k not in _SKIP}))
    row["run_s"] = time.perf_counter() - t0
    return row


def run_tasks(tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """The rows of several tasks, in order (one chunk of work)."""
    return [run_task(t) for t in tasks]


def run_chunks(chunks: Sequence[Sequence[Task]]) -> list[list[dict[str, Any]]]:
    """The rows of several chunks, each chunk's rows apart (one Ray task of several samples)."""
    return [run_tasks(c) for c in chunks]


def warm_up() -> int:
    """Import what a run needs (MuJoCo, the controllers): a worker pays this once, at its start."""
    from uavrig import sim  # noqa: F401
    from uavrig.registry import registered

    registered()
    return os.getpid()


__all__ = ["Task", "run_task", "run_tasks", "run_chunks", "flatten", "warm_up", "TIMING_PREFIXES"]
