"""Pinned run hashes: the closed loop gives the same numbers, bit for bit, through any rewrite of its
internals (the rig, batched physics steps, preallocated logs).

The hashes were computed once with the loop as it was before those rewrites (one ``mj_step`` per
physics step, lists of per-sample arrays) and written here. A change of any array element, metric or
event count in these runs changes the hash. If a change of the physics or of a controller is
intended, recompute them (``python tests/test_run_hash.py`` prints them) and say why in the commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from toy_controller import FullThrust  # noqa: E402

from uavrig import sim  # noqa: E402
from uavrig.results.run import ARRAY_FIELDS, WALL_CLOCK_METRICS, WALL_CLOCK_VALUES, RunResult, to_jsonable  # noqa: E402
from uavrig.scenario.schema import Scenario, load_scenario  # noqa: E402

#: Metrics added after the hashes were pinned (the realism models' counts, tested in test_realrig.py);
#: left out so that the pins keep showing that every earlier number is unchanged.
ADDED_METRICS = ("min_travel_margin", "safety_trips", "sensor_dropouts", "command_delay_s")


def run_hash(r: RunResult, *, skip_metrics: tuple[str, ...] = ADDED_METRICS) -> str:
    """SHA-256 of everything a run computed except what depends on the wall clock.

    Every array (name, dtype, shape, bytes), every per-step value, the metrics (JSON, exact float
    repr) but ``skip_metrics``, the plant's events and how the run ended.
    """
    h = hashlib.sha256()
    for name in ARRAY_FIELDS:
        if name == "compute_time":
            continue
        a = np.ascontiguousarray(getattr(r, name))
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    for key in sorted(set(r.values) - set(WALL_CLOCK_VALUES)):
        a = np.ascontiguousarray(r.values[key], dtype=float)
        h.update(f"values/{key}|{a.shape}|".encode())
        h.update(a.tobytes())
    m = {k: v for k, v in to_jsonable(r.metrics).items() if k not in WALL_CLOCK_METRICS and k not in skip_metrics}
    h.update(json.dumps(m, sort_keys=True).encode())
    h.update(json.dumps(to_jsonable(r.meta["events"]), sort_keys=True).encode())
    h.update(f"{r.meta['complete']}|{r.meta['end_reason']}|{r.meta['message']}".encode())
    return h.hexdigest()


def scenario3_noisy() -> Scenario:
    """Scenario 3 with Gaussian noise on all four outputs and the encoders' quantization."""
    raw = dict(load_scenario("scenario3").raw)
    raw["sensors"] = {"noise_std": {"x": 5e-4, "y": 5e-4, "theta": 2e-3, "phi": 2e-3}, "quantization": "encoders"}
    raw["seed"] = 7
    return Scenario.from_dict(raw, source="scenario3-noisy", name="scenario3-noisy")


def full_thrust() -> Scenario:
    """3 s of full thrust: the rig runs into the top of its travel (limit events counted)."""
    return Scenario.from_dict({"duration": 3.0, "reference": {"steps": [{"t": 0.0, "x": 0.3, "y": 0.2}]}},
                              source="full-thrust", name="full-thrust")


CASES = {
    "scenario3-lqr-noise": (scenario3_noisy, "lqr"),
    "disturbance-lqr": (lambda: load_scenario("disturbance"), "lqr"),
    "full-thrust-limits": (full_thrust, FullThrust),
}

#: The hashes per OpenBLAS kernel (threadpoolctl's ``architecture``): a matrix product's round-off
#: depends on the kernel, so bit-for-bit equality is defined for one kernel at a time. SkylakeX is the
#: kernel the hashes were first pinned with; Haswell is what OPENBLAS_CORETYPE=Haswell selects (set on
#: some machines); both were computed from the same code.
PINNED_BY_KERNEL = {
    "SkylakeX": {
        "scenario3-lqr-noise": "a4706119d0ad8131972c992b6d644acfe77e93a05509d4eb6aa65cadd2647a61",
        "disturbance-lqr": "58a17cb859e6abdeebdac4f159d7c0bb1b01f072a468d52348002a497e7db8d1",
        "full-thrust-limits": "aea34f38ce4aab6e9f432b004199d41caed5a122a397ace2dfd3332a7e175651",
    },
    "Haswell": {
        "scenario3-lqr-noise": "1a827ec0edb4d1312d427de89a10eb62b6224e06d6edf6a77507a1a6748ddc6c",
        "disturbance-lqr": "f02ef610ef267c4e3409f767a6fc621fde3f376d7d3b8d5d78805c7b4df3c35d",
        "full-thrust-limits": "aea34f38ce4aab6e9f432b004199d41caed5a122a397ace2dfd3332a7e175651",
    },
}


def blas_kernel() -> str:
    """The OpenBLAS kernel numpy runs (threadpoolctl's ``architecture``), or ``"unknown"``."""
    from threadpoolctl import threadpool_info

    kernels = [i.get("architecture") for i in threadpool_info() if i.get("internal_api") == "openblas"]
    return kernels[0] if kernels and kernels[0] else "unknown"


def pinned(case: str) -> str:
    """The pinned hash of ``case`` for this machine's BLAS kernel (skips on a kernel with no pins)."""
    kernel = blas_kernel()
    if kernel not in PINNED_BY_KERNEL:
        pytest.skip(f"no pinned hashes for the OpenBLAS kernel {kernel!r}: add them from "
                    "`python tests/test_run_hash.py` run on the unchanged code")
    return PINNED_BY_KERNEL[kernel][case]



@pytest.mark.parametrize("case", sorted(CASES))
def test_run_hash_is_pinned(case: str) -> None:
    make, ctrl = CASES[case]
    r = sim.run(make(), ctrl)
    assert run_hash(r) == pinned(case)


def test_stepping_again_from_a_snapshot_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """The rig's per-step path (taken near a travel limit) replays a sample from a MuJoCo snapshot:
    forced on every sample, the run must still hash to the pinned value."""
    from uavrig.rig import Rig

    monkeypatch.setattr(Rig, "_replay_always", True)
    make, ctrl = CASES["disturbance-lqr"]
    assert run_hash(sim.run(make(), ctrl)) == pinned("disturbance-lqr")


if __name__ == "__main__":
    print(f"# OpenBLAS kernel {blas_kernel()}")
    for case, (make, ctrl) in sorted(CASES.items()):
        print(f'    "{case}": "{run_hash(sim.run(make(), ctrl))}",')
