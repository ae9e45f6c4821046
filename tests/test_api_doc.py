"""docs/api.md: every Python block of the page runs, in order, in one namespace (short runs)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parent.parent / "docs" / "api.md"


@pytest.mark.slow  # about 10 s of CPU: three short runs, two videos, a still
def test_every_example_of_the_api_page_runs(tmp_path, monkeypatch, capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 8  # run, replace, arrays, plot, save/load, compare, fingerprint, render
    monkeypatch.chdir(tmp_path)  # the page writes under out/
    namespace: dict = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/api.md block {i + 1}", "exec"), namespace)  # noqa: S102 - the page's own code
    printed = capsys.readouterr().out
    assert printed.splitlines()[0].startswith("RunResult('step', 'lqr / design2'")
    assert "(21, 240, 320, 3) 10.0" in printed  # the page says what read_video gives
    for name in ("inputs.png", "step.mp4", "both.mp4", "frame.png", "compare/compare_step_metrics.md"):
        assert (tmp_path / "out" / "api" / name).is_file(), name
