"""The uavrig command line: simulate, analyse and control a planar quadrotor with a slung load on a lab rig.

Each group of subcommands lives in its own module with a ``register(subparsers)`` function that
adds its parsers and sets ``func`` (called with the parsed arguments, returning the exit code).
Heavy imports (MuJoCo, CasADi, python-control, the GL stack) happen inside the command functions,
after the command has checked its arguments, so ``uavrig --help`` and every bad-input error are fast
and no command loads what it does not use. What the command modules share (the error type, exit
codes, argparse types, option groups) is in :mod:`uavrig.cli.common`.

Exit codes: 0 done, 1 a run diverged (``check``: a row failed), 2 bad input, 3 the controller's own
code raised, 130 interrupted (Ctrl-C), 141 stdout closed by its reader.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from uavrig import __version__
from uavrig.cli.common import (
    EXIT_BROKEN_PIPE,
    EXIT_CONTROLLER_ERROR,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    CLIError,
    ControllerRaised,
    OneLineParser,
)

# Modules that contribute subcommands (each has register(subparsers)).
COMMAND_MODULES: tuple[str, ...] = (
    "uavrig.cli.model",  # check, analyze, sim-free, export-model, export-controller
    "uavrig.cli.sim",  # sim, list
    "uavrig.cli.render",  # render, compare, demo
    "uavrig.cli.identify",  # experiment, identify
    "uavrig.cli.deploy",  # export-c, hil
    "uavrig.cli.sweep",  # sweep (run, report, show)
    "uavrig.cli.tune",  # tune (run, report)
)


__all__ = ["CLIError", "build_parser", "main"]

EPILOG = ("exit codes: 0 done, 1 a run diverged (check: a row failed), 2 bad input, 3 the controller raised, "
          "4 hil serve: the link was lost or the client said BYE, 130 interrupted (hil serve: the partial run "
          "saved). 'uavrig COMMAND --help' describes a command; "
          "docs/cli.md all of them.")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand."""
    parser = OneLineParser(prog="uavrig", description=__doc__.splitlines()[0], epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"uavrig {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # that group is not part of this build
            raise
        module.register(sub)
    return parser


def _one_line(message: str) -> str:
    """A bad input is one line: several problems become the first and "(and N more problems: ...)"."""
    if "\n" not in message:
        return message
    from uavrig.validate import one_line

    return one_line(message.splitlines())


def _show_warning(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
    print(f"uavrig: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavrig`` command; returns the exit code."""
    warnings.showwarning = _show_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CLIError as exc:
        print(f"uavrig: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    except ControllerRaised as exc:
        print(f"uavrig: error: {exc.message}", file=sys.stderr)
        if exc.details:
            print(exc.details.rstrip("\n"), file=sys.stderr)
        return EXIT_CONTROLLER_ERROR
    except KeyboardInterrupt:
        print("uavrig: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader of stdout went away (e.g. `uavrig check --json | head`): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    # `python -m uavrig.cli.app`: run the imported module's main (this file runs as __main__, a second module)
    from uavrig.cli.app import main as _main

    sys.exit(_main())
