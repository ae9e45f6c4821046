"""The default test run fails on a warning no test expects (pyproject's filterwarnings), and passes one
a test expects (pytest.warns)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_an_unexpected_warning_fails_the_run_and_an_expected_one_does_not(tmp_path: Path) -> None:
    (tmp_path / "test_w.py").write_text(
        "import warnings\n\nimport numpy as np\nimport pytest\n\n\n"
        "def test_unexpected():\n    np.array([1e308]) * 10\n\n\n"
        "def test_expected():\n    with pytest.warns(UserWarning, match='known'):\n"
        "        warnings.warn('a known warning', UserWarning)\n")
    argv = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-c", str(ROOT / "pyproject.toml"),
            "--rootdir", str(tmp_path), str(tmp_path / "test_w.py")]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 1, proc.stdout
    assert "1 failed, 1 passed" in proc.stdout and "overflow encountered in multiply" in proc.stdout, proc.stdout
