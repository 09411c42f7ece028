"""Ctrl-C for the command line: exit status 130, quietly, at any moment.

Imported first, before NumPy, SciPy, shapely and matplotlib take their
second or so to load, and itself as light as can be: only ``os``, ``sys``
(loaded with the interpreter) and the C module ``_signal`` (``signal``
would import ``enum``, 20 ms of start-up during which Ctrl-C would still
print a traceback).

Three phases:

* **start-up** (imports): :func:`install_early`, run when the package's
  ``__init__`` imports this module first, acts only when this process *is* the command line (the
  ``gough-design`` script or ``python -m gough_design``), makes SIGINT end the
  process at once with status 130.  Nothing has been written yet, so there is
  nothing to clean up, and no ``KeyboardInterrupt`` can surface as a
  traceback from the middle of an import.
* **running** (:func:`running`, around a command): SIGINT raises
  ``KeyboardInterrupt`` as usual, so that ``finally`` blocks run (an atomic
  write removes its temporary file), and is remembered: even if some library
  swallows the exception, the command's status becomes 130.
* **exit**: after the command, SIGINT again ends the process at once with
  130, so the interpreter's shutdown cannot print a traceback either.

A library user (``import gough_design`` in their own program) is not
affected: their SIGINT handling is restored after :func:`running`.
"""

from __future__ import annotations

import _signal
import os
import sys

TYPE_CHECKING = False
if TYPE_CHECKING:
    from collections.abc import Callable
    from types import FrameType, TracebackType
    from typing import Any

__all__ = ["EXIT_INTERRUPTED", "install_early", "is_command_line", "running"]

#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130

_state = {"command_line": False, "interrupted": False}


def is_command_line() -> bool:
    """Whether this process was started as ``gough-design`` or ``python -m gough_design``."""
    argv0 = os.path.basename(sys.argv[0]) if sys.argv else ""
    if argv0.removesuffix(".exe") in ("gough-design", "gough-design-script.py"):
        return True
    if not sys.argv or sys.argv[0] != "-m":  # runpy's mark while it imports the package
        return False
    orig = list(getattr(sys, "orig_argv", []))
    pairs = zip(orig, orig[1:], strict=False)
    return "-mgough_design" in orig or ("-m", "gough_design") in pairs


def _exit_now(signum: int, frame: FrameType | None) -> None:
    os._exit(EXIT_INTERRUPTED)


def _interrupt(signum: int, frame: FrameType | None) -> None:
    _state["interrupted"] = True
    raise KeyboardInterrupt


def _quiet_unraisable(hook: Callable[[Any], object]) -> Callable[[Any], object]:
    """An unraisable-exception hook that drops our KeyboardInterrupt.

    A SIGINT landing in a ``__del__`` or a C callback cannot propagate; Python
    would print "Exception ignored in ..." with its traceback.  It is still
    remembered (the status becomes 130), so it is dropped quietly.
    """

    def quiet(unraisable: Any) -> object:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            _state["interrupted"] = True
            return None
        return hook(unraisable)

    return quiet


def install_early() -> None:
    """If this process is the command line, make SIGINT exit 130 at once (start-up)."""
    if not is_command_line():
        return
    _state["command_line"] = True
    # An inherited "ignore" (a background job of a non-interactive shell) is kept.
    try:
        if _signal.getsignal(_signal.SIGINT) != _signal.SIG_IGN:
            _signal.signal(_signal.SIGINT, _exit_now)
    except ValueError:  # not the main thread: signals are not ours to handle
        pass


def interrupted() -> bool:
    """Whether SIGINT arrived during :func:`running`."""
    return _state["interrupted"]


class running:
    """Run a command: SIGINT raises ``KeyboardInterrupt`` and is remembered.

    A context manager.  On leaving, the command line's process goes back to
    exiting 130 at once on SIGINT; any other caller gets its own handler back.
    """

    def __enter__(self) -> None:
        import signal

        self._previous: Any = None
        self._handled = False
        _state["interrupted"] = False
        try:
            self._previous = signal.getsignal(signal.SIGINT)
            if self._previous is not signal.SIG_IGN:
                signal.signal(signal.SIGINT, _interrupt)
                self._handled = True
        except ValueError:  # not the main thread
            pass
        self._hook = sys.unraisablehook
        sys.unraisablehook = _quiet_unraisable(self._hook)

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        import signal

        sys.unraisablehook = self._hook
        if self._handled:
            after = _exit_now if _state["command_line"] else self._previous
            signal.signal(signal.SIGINT, signal.SIG_DFL if after is None else after)


install_early()
