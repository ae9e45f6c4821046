"""Run every linear-controller preset on scenarios 1-3 and write the metric tables into docs/controllers.md.

Usage (from the repository root)::

    .venv/bin/python tools/controller_table.py            # rewrite the tables in docs/controllers.md
    .venv/bin/python tools/controller_table.py --print    # print them instead

The tables go between the marker comments ``<!-- controller-table:begin -->`` /
``<!-- controller-table:end -->`` (and likewise ``loop-variants`` and ``lqr-poles``);
everything else in the file is left as it is. The runs are deterministic (noise-free scenarios), so
the tables change only when the model, the controllers or the loop change.
"""

from __future__ import annotations

import argparse
import functools
import re
import sys
from pathlib import Path
from typing import Any

from uavrig.sim import run

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "controllers.md"
SCENARIOS = ("scenario1", "scenario2", "scenario3")
CASES = (
    ("pole-placement", "poles1"), ("pole-placement", "poles2"), ("pole-placement", "poles3"),
    ("lqr", "design1"), ("lqr", "design2"), ("lqr", "design3"),
)
# Loop variants: the default loop and the ones the defaults were chosen against (see docs/controllers.md).
VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("default (current form, conditional integration)", {}),
    ("no anti-windup", {"anti_windup": "none"}),
    ("predictor form", {"observer_form": "predictor"}),
    ("predictor, no anti-windup (thesis loop)", {"observer_form": "predictor", "anti_windup": "none"}),
)


@functools.cache
def _metrics(scenario: str, ctrl: str, preset: str, overrides: tuple[tuple[str, Any], ...] = ()) -> dict[str, Any]:
    """The metrics of one run (memoized: the default loop appears in both tables; the runs are deterministic)."""
    return run(scenario, ctrl, preset=preset, overrides=dict(overrides) or None).metrics


def metrics_table(progress: bool = True) -> str:
    """Markdown table of the default loop's metrics, every preset on scenarios 1-3 (the columns of
    uavrig.results.tables.COLUMNS, x and y paired, without the step times: they depend on the machine).
    """
    from uavrig.results import tables

    columns = [c for c in tables.COLUMNS if not c.key.startswith("compute_time_ms")]
    rows = []
    for ctrl, preset in CASES:
        for sc in SCENARIOS:
            m = _metrics(sc, ctrl, preset)
            if progress:
                print(f"{ctrl} {preset} {sc}", file=sys.stderr)
            rows.append(([ctrl, preset, sc, tables.status(m)], m))
    return tables.markdown_table(rows, ["controller", "preset", "scenario", "status"], columns, pair_axes=True)


def variants_table(progress: bool = True) -> str:
    """Markdown table: final error [mm] (or where it diverged) and peak thrust command, per loop variant."""
    head = "| controller | preset | scenario | " + " | ".join(name for name, _ in VARIANTS) + " |\n"
    head += "|---|---|---|" + "---|" * len(VARIANTS) + "\n"
    rows = []
    for ctrl, preset in CASES:
        for sc in SCENARIOS:
            cells = []
            for _, overrides in VARIANTS:
                m = _metrics(sc, ctrl, preset, tuple(sorted(overrides.items())))
                if m["diverged"]:
                    cells.append(f"**diverged** at {m['simulated_time']:.2f} s (T cmd {m['peak_T_cmd']:.0f} N)")
                else:
                    err = max(abs(m["final_error"]["x"]), abs(m["final_error"]["y"])) * 1e3
                    cells.append(f"{err:.3f} mm (T cmd {m['peak_T_cmd']:.1f} N)")
            if progress:
                print(f"variants: {ctrl} {preset} {sc}", file=sys.stderr)
            rows.append(f"| {ctrl} | {preset} | {sc} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows) + "\n"


THESIS_LQR_POLES = {  # thesis eq. 54, 57, 60 (computed there on the model with the printed errors)
    "design1": "0.937 +- 0.245i, 0.918 +- 0.149i, 0.867 +- 0.144i, 0.848 +- 0.066i, 0.743, 0.002",
    "design2": "0.95 +- 0.241i, 0.866 +- 0.235i, 0.749 +- 0.088i, 0.625 +- 0.291i, 0.423, 0.00",
    "design3": "0.954 +- 0.242i, 0.852 +- 0.246i, 0.722 +- 0.089i, 0.541 +- 0.304i, 0.323, 0.0",
}


def _fmt_poles(poles: Any) -> str:
    import numpy as np

    out = []
    for z in sorted(np.asarray(poles, complex), key=lambda z: (-abs(z), -z.imag)):
        if z.imag < -1e-9:
            continue
        out.append(f"{z.real:.3f} +- {z.imag:.3f}i" if z.imag > 1e-9 else f"{z.real:.3f}")
    return ", ".join(out)


def lqr_poles_table() -> str:
    """Markdown table: the LQR closed-loop poles on this model's linearization beside the thesis's."""
    from uavrig.controllers.lqr import LQRController

    from uavrig.scenario.schema import load_scenario
    from uavrig.sim import make_design

    design = make_design(load_scenario("scenario1"))
    head = (
        "| preset | eig(A_aug - B_aug K) here | thesis (eq. 54, 57, 60) | Kalman observer poles here |\n"
        "|---|---|---|---|\n"
    )
    rows = []
    for preset in sorted(LQRController.presets):
        c = LQRController(design, LQRController.presets[preset])
        poles = c.poles()
        rows.append(f"| {preset} | {_fmt_poles(poles['closed loop'])} | {THESIS_LQR_POLES[preset]} "
                    f"| {_fmt_poles(poles['observer'])} |")
    return head + "\n".join(rows) + "\n"


def replace_block(text: str, name: str, body: str) -> str:
    """Replace what lies between ``<!-- name:begin -->`` and ``<!-- name:end -->`` in ``text``."""
    pattern = re.compile(rf"(<!-- {name}:begin -->\n).*?(<!-- {name}:end -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"{DOC}: marker comments <!-- {name}:begin --> / <!-- {name}:end --> not found")
    return pattern.sub(lambda mo: mo.group(1) + body + mo.group(2), text)


def main(argv: list[str] | None = None) -> int:
    """Run the cases and write (or print) the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--print", action="store_true", help="print the tables instead of writing the doc")
    ap.add_argument("--doc", type=Path, default=DOC, help=f"document to update (default {DOC.relative_to(ROOT)})")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = ap.parse_args(argv)
    table = metrics_table(progress=not args.quiet)
    variants = variants_table(progress=not args.quiet)
    lqr_poles = lqr_poles_table()
    if args.print:
        print(table)
        print(variants)
        print(lqr_poles)
        return 0
    text = args.doc.read_text()
    text = replace_block(text, "controller-table", table)
    text = replace_block(text, "loop-variants", variants)
    text = replace_block(text, "lqr-poles", lqr_poles)
    args.doc.write_text(text)
    print(f"updated {args.doc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
