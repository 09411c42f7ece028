"""A progress bar on standard error, for computations longer than a second.

It draws only on a terminal (a log file or a pipe gets nothing: no ``\\r``
litter) and only once the computation has run for ``delay`` seconds, and it
redraws at most ten times a second.

Examples
--------
>>> import io
>>> bar = ProgressBar("pave", stream=io.StringIO())   # not a terminal: silent
>>> bar(0.5, "halfway"); bar.close()
>>> bar.stream.getvalue()
''
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

__all__ = ["Progress", "ProgressBar", "part"]

#: ``progress(share, text)``: how a long computation reports, ``share`` from 0 to 1.
Progress = Callable[[float, str], None]


def part(progress: Progress, k: int, parts: int, label: str = "") -> Progress:
    """Progress of part ``k`` (from 0) of ``parts`` equal parts, as a share of the whole.

    >>> seen = []
    >>> third = part(lambda share, text: seen.append((share, text)), 2, 4, "leg 3")
    >>> third(0.5, "halfway"); seen
    [(0.625, 'leg 3: halfway')]
    """

    def report(share: float, text: str) -> None:
        progress((k + share) / parts, f"{label}: {text}" if label else text)

    return report


class ProgressBar:
    """``bar(share, text)`` with ``share`` in [0, 1]; ``close()`` ends the line.

    Parameters
    ----------
    label : str
        Shown before the bar.
    stream : text file, optional
        Default: ``sys.stderr``.
    delay : float
        Seconds before the first drawing.
    force : bool
        Draw even when ``stream`` is not a terminal (tests).
    """

    def __init__(
        self,
        label: str,
        stream: TextIO | None = None,
        *,
        delay: float = 1.0,
        force: bool = False,
        width: int = 30,
    ) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.delay = delay
        self.width = width
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = force or bool(isatty())
        self.started = time.monotonic()
        self.last = -1.0
        self.shown = False

    def __call__(self, share: float, text: str = "") -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.started < self.delay or (now - self.last < 0.1 and share < 1.0):
            return
        self.last = now
        share = min(max(share, 0.0), 1.0)
        filled = int(round(share * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        line = f"\r{self.label} [{bar}] {100 * share:5.1f}%  {now - self.started:6.1f} s  {text}"
        self.stream.write(line[:200] + "\x1b[K")  # clear what a longer line left
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the bar's line (only if one was drawn)."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
