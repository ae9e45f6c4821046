"""One progress display for every long job (the closed loop, video rendering, comparisons, sweeps).

A :class:`Progress` draws a tqdm bar on a terminal and nothing anywhere else: it is silent when it
is disabled (``--quiet``, ``--json``, ``--no-progress``), when its stream is not a terminal (a pipe,
a log file, a test's captured stderr), and tqdm is imported only when a bar is actually drawn, so
a quiet command does not pay for it. tqdm is a dependency for this: it redraws at a bounded rate,
adapts to the terminal width and shows rate and time left, which a hand-written bar did only in
part (and the package had two of those).

Usage::

    with Progress(total=K, label="scenario3 / lqr", unit="step", enabled=show) as bar:
        for k in range(K):
            ...
            bar.update(k + 1, t=f"{t:.2f} s")
        bar.note("diverged")  # optional: shown at the end of the final line
"""

from __future__ import annotations

import sys
from types import TracebackType
from typing import IO, Any


def is_terminal(stream: IO[str] | None = None) -> bool:
    """True when ``stream`` (default stderr) is an interactive terminal."""
    stream = stream if stream is not None else sys.stderr
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def _columns(stream: IO[str]) -> int | None:
    """The terminal's width in columns, or None when the stream cannot tell."""
    import os

    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):  # no fileno (io.UnsupportedOperation is an OSError)
        return None


class Progress:
    """A progress bar of ``total`` units on ``stream`` (stderr by default), drawn only on a terminal.

    Args:
        total: Number of units of the whole job (at least 1 is assumed).
        label: What is running, shown before the bar.
        unit: Name of one unit ("step", "frame", "run").
        enabled: False to show nothing whatever the stream is.
        stream: Where to draw (default ``sys.stderr``).
        initial: Units already done when the bar starts (a resumed job): shown in the count, left out
            of the rate and the time left.

    """

    def __init__(self, total: int, label: str = "", *, unit: str = "it", enabled: bool = True,
                 stream: IO[str] | None = None, initial: int = 0) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(enabled) and is_terminal(self.stream)
        self.done = min(max(int(initial), 0), self.total)
        self._note = ""
        self._bar: Any = None
        if self.enabled:
            from tqdm import tqdm

            # initial: units done before this bar started (a resumed job) count in the position, not in
            # the rate or the time left (tqdm's rate is (n - initial) / elapsed)
            # a terminal that reports a width of 0 (a pseudo-terminal whose size was never set, as
            # `script` or some CI runners make) would get an empty bar from tqdm: draw 80 columns there
            unsized = _columns(self.stream) == 0
            self._bar = tqdm(total=self.total, desc=label, unit=unit, file=self.stream, mininterval=0.2,
                             dynamic_ncols=not unsized, ncols=80 if unsized else None, leave=True,
                             initial=self.done)

    def update(self, done: int, **info: Any) -> None:
        """Show that ``done`` units of ``total`` are finished; ``info`` (e.g. ``t="1.25 s"``) goes after the bar."""
        self.done = min(int(done), self.total)
        if self._bar is None:
            return
        if info:
            self._bar.set_postfix_str(", ".join(f"{k} = {v}" for k, v in info.items()), refresh=False)
        self._bar.update(self.done - self._bar.n)

    def note(self, text: str) -> None:
        """A word shown at the end of the final line (e.g. why the job stopped early)."""
        self._note = text

    def close(self) -> None:
        """End the bar's line (idempotent)."""
        if self._bar is None:
            return
        if self._note:
            self._bar.set_postfix_str(self._note, refresh=False)
        self._bar.close()
        self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is KeyboardInterrupt:
            self.note("interrupted")
        self.close()


__all__ = ["Progress", "is_terminal"]
