"""The C library's error against the Python controller, double and float builds (docs/deploy.md's table).

    python tools/export_c_errors.py

Exports LQR design2 and pole placement poles1, builds each in double and float with the system C
compiler, replays scenarios 1-3 with sensor noise and encoder quantization through the compiled
example, and prints the largest differences.
"""

from __future__ import annotations

import contextlib
import io
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "deploy"))
from test_export_c import build, noisy, replay  # noqa: E402 - the tests' own export/replay helpers

from uavrig import sim  # noqa: E402


def main() -> None:
    """Print one row per scenario and controller."""
    tmp = Path(tempfile.mkdtemp(prefix="uavrig-c-"))
    print("| scenario | controller | double: max abs error of [T, M] | float vs double: max abs error of motors [N] |")
    print("|---|---|---|---|")
    for sc in ("scenario1", "scenario2", "scenario3"):
        for ctrl, preset in (("lqr", "design2"), ("pole-placement", "poles1")):
            with contextlib.redirect_stdout(io.StringIO()):  # export-c's 'wrote ...' lines
                d, f = build(tmp, ctrl, preset), build(tmp, ctrl, preset, float_=True)
            r = sim.run(noisy(sc), ctrl, preset=preset)
            cd, cf = replay(d, r), replay(f, r)
            print(f"| {sc} | {ctrl} {preset} | {np.abs(cd[:, :2] - r.u_cmd).max():.1e} | "
                  f"{np.abs(cf[:, 2:4] - cd[:, 2:4]).max():.1e} |")


if __name__ == "__main__":
    main()
