"""uavrig's errors, by kind, under one base, and the ``uavrig`` command's exit codes.

Every error uavrig raises on purpose is a :class:`UavrigError`, of one of these kinds:

* :class:`InputError`: a bad input (a file, a setting, an option, a name); exit code 2.
* :class:`OutputError`: an output cannot be made (a folder in use or not a folder, no frame drawn); 2.
* :class:`ControllerError`: the controller's own code raised; 3.
* :class:`RunError`: a run could not go on (the plant diverged); 1.
* :class:`LinkError`: the hardware-in-the-loop link failed; 2.
* :class:`InterruptError`: a long job was stopped (Ctrl-C); 130.

Each concrete error keeps the built-in base it had (a :class:`~uavrig.scenario.ScenarioError` is
a ``ValueError`` too), so ``except ValueError`` still catches it; a command catches by kind. The exit
code of an error is :func:`exit_code`. This module imports nothing: every layer may use it.
"""

from __future__ import annotations

EXIT_OK = 0
#: A run diverged (its partial run is saved and marked); ``check``: a row failed.
EXIT_DIVERGED = 1
#: Bad input: one line "uavrig: error: ..." on stderr.
EXIT_USAGE = 2
#: The controller's own code raised (its traceback is printed below one line).
EXIT_CONTROLLER_ERROR = 3
#: ``hil serve``: the link was lost or the client said BYE before the end.
EXIT_LINK_LOST = 4
#: ``sim``: the run completed, but the travel-safety supervisor took over (``safety_trips`` > 0).
EXIT_SAFETY_TRIP = 5
#: Ctrl-C (the conventional 128 + SIGINT).
EXIT_INTERRUPTED = 130
#: The reader of stdout went away (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141


class UavrigError(Exception):
    """Every error uavrig raises on purpose; its message is one line naming the source and key path."""

    exit_code: int = EXIT_USAGE


class InputError(UavrigError):
    """A bad input (a file, a setting, a command-line option, a name); nothing has run yet."""


class OutputError(UavrigError):
    """An output cannot be made (a folder that is not one or is in use by another process; no frame drawn)."""


class ControllerError(UavrigError):
    """The controller's own code raised."""

    exit_code = EXIT_CONTROLLER_ERROR


class RunError(UavrigError):
    """A run could not go on (the plant's state left the physics' range)."""

    exit_code = EXIT_DIVERGED


class LinkError(UavrigError):
    """The hardware-in-the-loop link failed (no server, a lost link, a malformed message)."""


class InterruptError(UavrigError):
    """A long job was stopped by the user (what was done is kept)."""

    exit_code = EXIT_INTERRUPTED


def exit_code(exc: BaseException) -> int:
    """The ``uavrig`` command's exit code for an error that ended it."""
    if isinstance(exc, UavrigError):
        return exc.exit_code
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, BrokenPipeError):
        return EXIT_BROKEN_PIPE
    return EXIT_USAGE


__all__ = [
    "EXIT_BROKEN_PIPE", "EXIT_CONTROLLER_ERROR", "EXIT_DIVERGED", "EXIT_INTERRUPTED", "EXIT_LINK_LOST", "EXIT_OK",
    "EXIT_SAFETY_TRIP", "EXIT_USAGE", "ControllerError", "InputError", "InterruptError", "LinkError", "OutputError",
    "RunError", "UavrigError", "exit_code",
]
