"""benchmarks/loop.py runs and reports the keys it promises (a short scenario; no time is asserted)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "loop.py"


@pytest.mark.slow  # several set-ups (plant compiles, designs, sim.run) even for a 0.5 s scenario
def test_loop_benchmark_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = importlib.util.spec_from_file_location("loop_benchmark", BENCH)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    scenario = tmp_path / "short.yaml"
    scenario.write_text("duration: 0.5\nreference:\n  steps:\n    - {t: 0, x: 0.1, y: 0.1}\n")
    assert bench.main(["--scenario", str(scenario), "--runs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("loop_s", "raw_mujoco_s", "controller_s", "loop_overhead_ratio", "raw_rollout_s",
                "loop_overhead_ratio_cpu", "load_average"):
        assert key in out
    assert out["physics_steps"] == 500 and out["samples"] == 10
    assert out["loop_overhead_ratio"] == pytest.approx(out["loop_s"] / (out["raw_mujoco_s"] + out["controller_s"]))
    # the same physics, checked: the rollout of the loop's controls ends where the loop ended; the
    # replayed controller gives the loop's commands
    assert out["rollout_same_final_state"] is True and out["controller_replay_same"] is True
