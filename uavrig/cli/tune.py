"""``uavrig tune``: search a controller's settings for the design whose worst cases over a sweep are best.

* ``uavrig tune FILE --out DIR [--trials N] [--workers K] [--backend local|ray] [--address A] [--resume]
  [--json] [--storage URL]``: an Optuna study in ``DIR/study.db``, each trial a sweep; then
  ``DIR/best.yaml`` and the held-out check. Exit 0 when the study has its trials, 130 when interrupted
  (finished trials kept: ``--resume`` goes on), 2 for a usage error.
* ``uavrig tune report DIR [--json]``: the winner, the held-out check, the trial counts, the Pareto front,
  the figures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from uavrig.cli.common import (
    CLIError,
    OneLineParser,
    add_word_command,
    check_backend,
    check_output_dir,
    dispatch_words,
    one_line_error,
    print_report,
)
from uavrig.errors import EXIT_INTERRUPTED, EXIT_OK


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a count (a whole number >= 1), got {text!r}")
    return n


def _run_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="uavrig tune",
        description="Tune a controller against a sweep: an Optuna study whose every trial is a sweep of the "
                    "tune file's samples; the winner is written as DIR/best.yaml (for --settings) and checked on "
                    "held-out samples. Also: `uavrig tune report DIR`.",
    )
    p.add_argument("tune", metavar="FILE", help="a tune file, or a built-in tune (lqr-lab, nmpc-lab)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the study, trials and best.yaml")
    p.add_argument("--trials", type=_positive_int, metavar="N",
                   help="finished trials the study should have (default: the file's trials)")
    p.add_argument("--workers", type=_positive_int, metavar="K",
                   help="worker processes of each trial's sweep (local) or CPUs of a local Ray (default: the cores)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where each trial's sweep runs: local processes (default) or a Ray cluster")
    p.add_argument("--address", metavar="A", help="Ray cluster: 'auto' or the head node (with --backend ray)")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in DIR (refused when the tune file or the code changed)")
    p.add_argument("--json", action="store_true", help="no progress bar; print the report as JSON at the end")
    p.add_argument("--storage", metavar="URL",
                   help="the study's Optuna storage URL (default sqlite:///DIR/study.db)")
    p.add_argument("--no-heldout", action="store_true", help="skip the held-out re-run of the winner")
    p.add_argument("--no-figures", action="store_true", help="write the report without the figures")
    return p


def _report_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="uavrig tune report",
                      description="The tune's report: best settings, objective and success rate on the tuning and "
                                  "held-out samples, trial counts, the Pareto front, figures (Optuna's plots).")
    p.add_argument("folder", type=Path, metavar="DIR", help="the tune's folder (its --out)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--storage", metavar="URL", help="the study's storage URL (default: the one the tune used)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    return p


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``tune`` subcommand (its own parsers read the arguments after the word ``tune``)."""
    add_word_command(sub, "tune", "tune a controller's settings against a sweep (Optuna; run, report)",
                     _run_parser().description, cmd_tune)


def cmd_tune(args: argparse.Namespace) -> int:
    """Dispatch ``tune`` and ``tune report``."""
    return dispatch_words(args.argv, {"report": (_report_parser, cmd_report)}, (_run_parser, cmd_run))


def _need_optuna() -> None:
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise CLIError("uavrig tune needs Optuna: pip install 'uavrig[tune]'") from None



def cmd_run(args: argparse.Namespace) -> int:
    """``uavrig tune FILE --out DIR ...``."""
    check_backend(args)
    _need_optuna()
    from uavrig.files import OutputPathError
    from uavrig.sweep import SweepError, SweepInterruptedError
    from uavrig.tune import TuneError, TuneInterruptedError, load_tune, run_tune
    from uavrig.tune.report import make_report
    from uavrig.tune.spec import MAX_TRIALS

    try:  # the file and the counts first: a refused tune leaves no folder behind
        tune = load_tune(args.tune)
    except TuneError as exc:
        raise one_line_error(exc) from exc
    if args.trials is not None and args.trials > MAX_TRIALS:
        raise CLIError(f"--trials {args.trials}: expected at most {MAX_TRIALS} (as a tune file's trials)")
    check_output_dir(args.out)
    try:
        outcome = run_tune(tune, args.out, trials=args.trials, backend=args.backend, workers=args.workers,
                           address=args.address, resume=args.resume, storage=args.storage, progress=not args.json,
                           heldout=not args.no_heldout)
    except (TuneInterruptedError, SweepInterruptedError) as exc:
        print(f"uavrig: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (TuneError, SweepError, OutputPathError) as exc:
        raise one_line_error(exc) from exc
    data = make_report(args.out, with_figures=not args.no_figures, storage=args.storage)
    data["run"] = {"backend": args.backend, "workers": args.workers, "ran": outcome.ran,
                   "finished": outcome.finished, "elapsed_s": round(outcome.elapsed_s, 3)}
    _print(data, args.json, args.out)
    return EXIT_OK


def _print(data: dict[str, Any], as_json: bool, folder: Path) -> None:
    from uavrig.tune.report import markdown

    print_report(data, as_json, folder, markdown, default=str)


def cmd_report(args: argparse.Namespace) -> int:
    """``uavrig tune report DIR [--json]``."""
    _need_optuna()
    from uavrig.files import OutputPathError
    from uavrig.tune import TuneError
    from uavrig.tune.report import TuneReportError, make_report

    try:
        data = make_report(args.folder, with_figures=not args.no_figures, storage=args.storage)
    except (TuneReportError, TuneError, OutputPathError) as exc:
        raise one_line_error(exc) from exc
    _print(data, args.json, args.folder)
    return EXIT_OK
