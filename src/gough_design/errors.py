"""The exceptions gough-design raises on purpose.

::

    GoughDesignError
    ├── ProblemError          a problem file or Problem value is invalid
    │   └── TomlSyntaxError   the file is not valid TOML
    ├── UnsupportedError      valid input that this version cannot solve
    ├── OutputError           an output file cannot be written
    └── UsageError            a command-line option's value is wrong for this problem

The command-line interface turns each of these into one line on stderr and
exit status 2.  Resource failures (``MemoryError``, ``RecursionError``, an
``OSError`` of the system) become one line and exit status 1, Ctrl-C exit
status 130; anything else reaching a user is a bug.
"""

from __future__ import annotations

__all__ = [
    "GcodeWarning",
    "GoughDesignError",
    "OutputError",
    "ProblemError",
    "TomlSyntaxError",
    "UnsupportedError",
    "UsageError",
]


class GoughDesignError(Exception):
    """Base class of every error gough-design raises deliberately."""


class ProblemError(GoughDesignError, ValueError):
    """An invalid problem: the message names the key (``constraint[2].max``)."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}" if key else message)


class TomlSyntaxError(ProblemError):
    """The problem file is not valid TOML; the message names the line."""


class UnsupportedError(GoughDesignError):
    """Valid input that this version of gough-design cannot solve yet."""


class OutputError(GoughDesignError, OSError):
    """An output file cannot be written."""


class UsageError(GoughDesignError):
    """A command-line option whose value is wrong for this problem.

    Raised by the commands of :mod:`gough_design.cli` once the problem is read
    (``--R1`` with three values for a shared plane, ``--constraint 9`` of a
    problem with two); a value wrong in itself (``--eps 0``) is refused by
    :mod:`argparse` before, through :mod:`gough_design.argtypes`.  The message
    is ``"--R1: <what is wrong>"``.

    Examples
    --------
    >>> str(UsageError("--nodes", "must be between 1 and 1000000"))
    '--nodes: must be between 1 and 1000000'
    """

    def __init__(self, option: str, message: str) -> None:
        self.option = option
        self.message = message
        super().__init__(f"{option}: {message}")


class GcodeWarning(UserWarning):
    """An assumption made while reading a G-code file (the CLI prints it as a warning).

    Defined here, with the errors, so that the command line catches a reader's
    warnings without importing any reader (start-up); :mod:`gough_design.moves`
    and :mod:`gough_design.gcode` export it too.
    """
