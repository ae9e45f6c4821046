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
import errno
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from uavrig import __version__
from uavrig.cli.common import OneLineParser
from uavrig.errors import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, ControllerError, UavrigError

# Modules that contribute subcommands (each has register(subparsers)).
COMMAND_MODULES: tuple[str, ...] = (
    "uavrig.cli.model",  # check, analyze, sim-free, export-model, export-controller
    "uavrig.cli.sim",  # sim, list
    "uavrig.cli.render",  # render, compare, demo
    "uavrig.cli.identify",  # experiment, identify
    "uavrig.cli.deploy",  # export-c, hil
    "uavrig.cli.sweep",  # sweep (run, report, show)
    "uavrig.cli.thesis",  # thesis
    "uavrig.cli.tune",  # tune (run, report)
)


__all__ = ["build_parser", "main"]

EPILOG = ("exit codes: 0 done, 1 a run diverged (check: a row failed), 2 bad input, 3 the controller raised, "
          "4 hil serve: the link was lost or the client said BYE, 5 sim: the travel-safety supervisor took over, "
          "130 interrupted (hil serve: the partial run saved). 'uavrig COMMAND --help' describes a command; "
          "docs/cli.md all of them.")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand."""
    parser = OneLineParser(prog="uavrig", description=__doc__.splitlines()[0], epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"uavrig {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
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
    """Entry point of the ``uavrig`` command; returns the exit code.

    A warning is one ``uavrig: warning:`` line on stderr, under Python's default filters (each shown
    once where it arises), whatever filters the caller set (a test run turns unexpected warnings of the
    library into errors; what a command says to its user is its output).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.simplefilter("ignore", ResourceWarning)  # as Python's own defaults have it
        warnings.showwarning = _show_warning
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or EXIT_OK)
    except ControllerError as exc:  # one line, then the plugin's traceback
        print(f"uavrig: error: {exc}", file=sys.stderr)
        details = getattr(exc, "details", "")
        if details:
            print(details.rstrip("\n"), file=sys.stderr)
        return exc.exit_code
    except UavrigError as exc:  # every other kind: one line, the kind's exit code (uavrig.errors)
        print(f"uavrig: error: {_one_line(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("uavrig: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader of stdout went away (e.g. `uavrig check --json | head`): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        if exc.errno not in DISK_ERRNOS:
            raise
        # a full disk (or quota, or a read-only file system) is one line, as any output that cannot be
        # written; the atomic writers have already removed their temporary files
        where = f" {exc.filename}" if exc.filename else ""
        print(f"uavrig: error: cannot write the output{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE


#: The errors of a file system that cannot take what is written: no space, quota, read-only, too large.
DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG})


if __name__ == "__main__":
    # `python -m uavrig.cli.app`: run the imported module's main (this file runs as __main__, a second module)
    from uavrig.cli.app import main as _main

    sys.exit(_main())
