"""The exceptions gough-design raises on purpose.

::

    GoughDesignError
    ├── ProblemError          a problem file or Problem value is invalid
    │   ├── TomlSyntaxError   the file is not valid TOML
    │   └── ArgumentError     a function's argument is wrong (``field`` names it)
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
    "ArgumentError",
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


class ArgumentError(ProblemError):
    """A function's argument is wrong for this problem: ``field`` names the parameter.

    The message names the parameter (``objective: ...``, or after the key of
    the constraint it concerns, ``constraint[1]: bound='min': ...``); the
    command line names its option instead (:meth:`text`, the option given by
    ``gough_design.cli.shared.OPTIONS``), so its one-line messages read
    ``--objective: ...`` and ``constraint[1]: --bound min: ...``.

    Examples
    --------
    >>> exc = ArgumentError("bound", "a leg_velocity constraint has a maximum only",
    ...                     key="constraint[1]", value="min")
    >>> str(exc)
    "constraint[1]: bound='min': a leg_velocity constraint has a maximum only"
    >>> exc.field, exc.text("--bound")
    ('bound', 'constraint[1]: --bound min: a leg_velocity constraint has a maximum only')
    >>> ArgumentError("objective", "unknown feature 'x'").text("--objective")
    "--objective: unknown feature 'x'"
    """

    def __init__(
        self, field: str, message: str, *, key: str = "", value: str | None = None
    ) -> None:
        self.field = field
        self.value = value
        self.detail = message
        self._keyed = bool(key)
        if key:
            super().__init__(key, self._named(f"{field}={value!r}" if value else field))
        else:
            super().__init__(field if value is None else f"{field}={value!r}", message)

    def _named(self, head: str) -> str:
        return f"{head}: {self.detail}"

    def text(self, name: str) -> str:
        """The whole message with the parameter called ``name`` (a command-line option)."""
        head = name if self.value is None else f"{name} {self.value}"
        return f"{self.key}: {self._named(head)}" if self._keyed else self._named(head)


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
