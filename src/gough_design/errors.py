"""The exceptions gough-design raises on purpose.

::

    GoughDesignError
    ├── ProblemError          a problem file or Problem value is invalid
    │   └── TomlSyntaxError   the file is not valid TOML
    ├── UnsupportedError      valid input that this version cannot solve
    └── OutputError           an output file cannot be written

The command-line interface turns each of these into one line on stderr and
exit status 2.  Resource failures (``MemoryError``, ``RecursionError``, an
``OSError`` of the system) become one line and exit status 1, Ctrl-C exit
status 130; anything else reaching a user is a bug.
"""

from __future__ import annotations

__all__ = [
    "GoughDesignError",
    "OutputError",
    "ProblemError",
    "TomlSyntaxError",
    "UnsupportedError",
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
