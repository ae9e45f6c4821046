"""``uavrig sweep``: Monte Carlo and grid sweeps (run, report, show one sample).

* ``uavrig sweep SWEEP.yaml --out DIR [--backend local|ray] [--workers N] [--address ADDR] [--samples N]
  [--resume] [--json]``: run every (sample, controller) of a sweep file (or a built-in sweep), rows
  written as they arrive; then the report. Exit 0 when every run has its row (diverged runs included),
  130 when interrupted (what finished is kept: ``--resume`` runs the rest), 2 for a usage error.
* ``uavrig sweep report DIR [--json]``: the per-controller summary, the table and the figures.
* ``uavrig sweep show RESULTS --sample K [--controller LABEL]``: sample K as a scenario YAML that
  ``uavrig sim`` runs to the same metrics.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from uavrig.cli.common import (
    CLIError,
    OneLineParser,
    add_rig_options,
    add_word_command,
    check_backend,
    check_output_dir,
    dispatch_words,
    out_path_arg,
    print_report,
    rig_overrides,
)
from uavrig.errors import EXIT_INTERRUPTED, EXIT_OK

_SUBCOMMANDS = ("report", "show")


def _int_at_least(lo: int, what: str) -> Any:
    """An argparse type: a whole number >= ``lo`` (``what`` names it in the message)."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = lo - 1
        if n < lo:
            raise argparse.ArgumentTypeError(f"expected {what} (a whole number >= {lo}), got {text!r}")
        return n

    return parse


_positive_int = _int_at_least(1, "a count")
_sample_index = _int_at_least(0, "a sample index")


def _run_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="uavrig sweep",
        description="Run a sweep: every sample of the uncertain quantities with every controller, on the local "
                    "cores or a Ray cluster; rows are written to DIR as they arrive, then the report. "
                    "Also: `uavrig sweep report DIR`, `uavrig sweep show RESULTS --sample K`.",
    )
    p.add_argument("sweep", metavar="SWEEP.yaml",
                   help=f"a sweep file, or a built-in sweep ({', '.join(builtin_names())})")
    p.add_argument("--out", type=out_path_arg, required=True, metavar="DIR",
                   help="folder for the rows, table and report")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local: a process pool over the cores (default); ray: a Ray cluster (pip install "
                        "'uavrig[cluster]')")
    p.add_argument("--workers", type=_positive_int, metavar="N",
                   help="worker processes (local) or CPUs of a local Ray (default: the cores available)")
    p.add_argument("--address", metavar="ADDR",
                   help="Ray cluster to use: 'auto' or the head node (e.g. ray://host:10001); without it a local "
                        "Ray is started")
    p.add_argument("--samples", type=_positive_int, metavar="N",
                   help="number of draws instead of the file's sampling.samples (a quick look at a big sweep)")
    p.add_argument("--resume", action="store_true",
                   help="finish the sweep in DIR: run only the missing (sample, controller) pairs (refused when the "
                        "sweep file or the code changed)")
    p.add_argument("--json", action="store_true", help="no progress bar; print the report as JSON at the end")
    p.add_argument("--no-figures", action="store_true", help="write the table and report without the figures")
    p.add_argument("--settings", type=Path, metavar="FILE", dest="settings_file",
                   help="a settings file (e.g. uavrig tune's best.yaml): every entry of its controller takes its "
                        "preset and settings, labelled controller/<file stem>")
    add_rig_options(p)
    return p


def _settings_file(path: Path) -> Any:
    from uavrig.registry import SettingsFileError, load_settings_file

    try:
        return load_settings_file(path)
    except SettingsFileError as exc:
        raise CLIError(f"--settings: {exc}") from None


def _report_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="uavrig sweep report",
                                description="Summarize a sweep's rows per controller; write the table (Parquet and "
                                            "CSV), report.json, report.md and the figures into DIR.")
    p.add_argument("folder", type=Path, metavar="DIR", help="the sweep's folder (its --out)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--map", metavar="Q1,Q2", help="the success map's two swept quantities (key paths; default: the "
                                                "file's report.map, else the first two)")
    return p


def _show_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="uavrig sweep show",
                                description="Print sample K of a sweep as a scenario YAML; `uavrig sim FILE --ctrl "
                                            "NAME` runs it to the row's metrics.")
    p.add_argument("results", type=Path, metavar="RESULTS", help="the sweep's folder (or a file in it)")
    p.add_argument("--sample", type=_sample_index, required=True, metavar="K", help="the sample's index")
    p.add_argument("--controller", metavar="LABEL",
                   help="whose preset and settings the scenario carries (default: the first controller)")
    return p


def max_local_workers() -> int:
    """The most local worker processes ``--workers`` takes: 4 per core (at least 8)."""
    import os

    return max(8, 4 * (os.cpu_count() or 1))


def builtin_names() -> list[str]:
    """The built-in sweeps' names, from their folder (no import of the sweep package: help stays quick)."""
    import uavrig

    return sorted(p.stem for p in (Path(uavrig.__file__).resolve().parent / "sweep" / "builtin").glob("*.yaml"))


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand (its own parsers read the arguments after the word ``sweep``)."""
    add_word_command(sub, "sweep", "Monte Carlo / grid sweeps over uncertain quantities (run, report, show)",
                     _run_parser().description, cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Dispatch ``sweep``, ``sweep report`` and ``sweep show``."""
    return dispatch_words(args.argv, {"report": (_report_parser, cmd_report), "show": (_show_parser, cmd_show)},
                          (_run_parser, cmd_run))



def cmd_run(args: argparse.Namespace) -> int:
    """``uavrig sweep SWEEP.yaml --out DIR ...``."""
    from uavrig.sweep import SweepInterruptedError, load_sweep, make_report, plan, run_sweep

    check_backend(args)
    most = max_local_workers()
    if args.backend == "local" and args.workers is not None and args.workers > most:
        raise CLIError(f"--workers {args.workers}: expected at most {most} local worker processes (4 per core: "
                       "more only wait for the cores, and each holds MuJoCo and the controllers in memory)")
    made = not Path(args.out).exists()  # the check below makes the folder: a refused sweep removes it again
    check_output_dir(args.out)
    rig, _where = rig_overrides(args)
    try:
        sweep = load_sweep(args.sweep)
        if args.samples is not None:
            sweep = sweep.with_samples(args.samples)
        if rig:
            sweep = sweep.with_params(rig)
        if args.settings_file is not None:  # --settings FILE: its controller's entries take it
            sweep = sweep.with_settings_file(_settings_file(args.settings_file), args.settings_file.stem)
        p = plan(sweep)
        outcome = run_sweep(p, args.out, backend=args.backend, workers=args.workers, address=args.address,
                            resume=args.resume, progress=not args.json)
    except SweepInterruptedError as exc:
        print(f"uavrig: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception:
        if made:  # a refused or failed sweep leaves no empty folder behind
            with contextlib.suppress(OSError):
                Path(args.out).rmdir()  # only when still empty
        raise
    summary = make_report(args.out, with_figures=not args.no_figures)
    summary["run"] = {"backend": outcome.backend, "workers": outcome.workers, "ran": outcome.ran,
                      "reused": outcome.reused, "elapsed_s": round(outcome.elapsed_s, 3)}
    _print_report(summary, args.json, args.out)
    return EXIT_OK


def _print_report(summary: dict[str, Any], as_json: bool, folder: Path) -> None:
    from uavrig.sweep.report import markdown

    print_report(summary, as_json, folder, markdown)


def cmd_report(args: argparse.Namespace) -> int:
    """``uavrig sweep report DIR [--json]``."""
    from uavrig.sweep import make_report, store

    if not args.folder.is_dir() or store.read_manifest(args.folder) is None:
        raise CLIError(f"{args.folder}: not a sweep folder (no {store.MANIFEST}); give the --out of `uavrig sweep`")
    success_map = None
    if args.map:
        success_map = [q.strip() for q in args.map.split(",")]
        known = store.read_manifest(args.folder).get("quantities") or []
        if len(success_map) != 2 or any(q not in known for q in success_map):
            raise CLIError(f"--map expects two of the sweep's quantities ({', '.join(known)}) as Q1,Q2, "
                           f"got {args.map!r}")
    summary = make_report(args.folder, with_figures=not args.no_figures, success_map=success_map)
    _print_report(summary, args.json, args.folder)
    return EXIT_OK


def cmd_show(args: argparse.Namespace) -> int:
    """``uavrig sweep show RESULTS --sample K``: the sample as a scenario YAML on stdout."""
    import yaml

    from uavrig.sweep import store
    from uavrig.sweep.show import sample_yaml_data

    folder = args.results if args.results.is_dir() else args.results.parent
    if store.read_manifest(folder) is None:
        raise CLIError(f"{args.results}: not a sweep folder (no {store.MANIFEST}); give the --out of `uavrig sweep`")
    data, note = sample_yaml_data(folder, args.sample, args.controller)
    if note:
        print(f"uavrig: warning: {note}", file=sys.stderr)
    sys.stdout.write(f"# sample {args.sample} of the sweep in {folder}\n")
    sys.stdout.write(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return EXIT_OK
