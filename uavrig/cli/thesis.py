"""``uavrig thesis``: the thesis's reported numbers beside ours, on its own model and loop (docs/thesis.md)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uavrig.cli.common import CLIError, check_output_dir
from uavrig.errors import EXIT_OK

MODELS = ("thesis", "correct")  # uavrig.thesis.config.MODELS, without importing it before the input is checked


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``thesis`` subcommand."""
    p = sub.add_parser(
        "thesis", help="the thesis's reported numbers reproduced, beside ours",
        description="Build the thesis's configuration (its printed model with the parameters it designed on, "
                    "its loop without hover feed-forward, an unlimited actuator, the analytic plant) and print "
                    "every number the thesis reports that a simulation gives: Appendix B, the pole sets, the "
                    "peaks and the y drop, with the thesis's value, ours and a status with its reason.",
    )
    p.add_argument("--model", choices=MODELS, default="thesis",
                   help="thesis (the printed Appendix A model, default) or correct (Table 1, the correct equations)")
    p.add_argument("--json", action="store_true", help='print {"rows": [...]} as one JSON object on stdout')
    p.add_argument("--plots", type=Path, metavar="DIR",
                   help="write the thesis's simulation figures (Fig. 22-27, 31-36, 41-42) into DIR")
    p.set_defaults(func=cmd_thesis)


def cmd_thesis(args: argparse.Namespace) -> int:
    """Run ``uavrig thesis``."""
    if args.model not in MODELS:  # argparse refuses it first; kept for callers that build args themselves
        raise CLIError(f"--model {args.model}: expected one of {', '.join(MODELS)}")
    folder = check_output_dir(args.plots, "--plots") if args.plots is not None else None

    from uavrig.progress import Progress
    from uavrig.thesis import figures, table

    runs_total = len(table.RUNS)
    with Progress(runs_total, f"thesis ({args.model} model)", unit="run") as bar:
        runs = table.run_all(args.model, on_run=lambda done, _total: bar.update(done))
    rows = table.build_rows(args.model, runs=runs)
    if folder is not None:
        with Progress(len(figures.runs_needed()), "thesis figures", unit="run") as bar:
            runs = figures.run_for_figures(args.model, runs, on_run=lambda done, _total: bar.update(done))
        folder.mkdir(parents=True, exist_ok=True)
        figures.write_figures(folder, args.model, runs)
    if args.json:
        print(json.dumps({"rows": rows}))
    else:
        print(table.format_table(rows))
    return EXIT_OK
