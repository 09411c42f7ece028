"""The command-line interface: ``gough-design COMMAND ...``.

::

    gough-design region   PROBLEM -o region.geojson [--tolerance T] [--workers N | --scheduler A]
    gough-design check    PROBLEM --R1 X --r1 Y [--json]
    gough-design plot     PROBLEM -o figure.png [--conics] [--tolerance T]
    gough-design demo     [-o DIR]
    gough-design verify   PROBLEM --R1 X --r1 Y [--eps E] [--json]
    gough-design pave     PROBLEM --eps E -o paving.geojson [--all]
    gough-design tightest PROBLEM --constraint K [--bound max|min] [--json]
    gough-design choose   PROBLEM -o DIR [--nodes N] [--objective SPEC]
    gough-design sweep    PROBLEM -o DIR [--scheduler ADDRESS] [--workers N] [--resume]

Exit status: 0 on success (``check`` included, whether or not the design is
feasible: read its ``feasible`` answer), 2 for bad input, a bad option or a
file that cannot be written (one line on stderr, no traceback, no output file
written), 1 for a resource failure (out of memory, recursion too deep, a system
error: one line on stderr), 130 when interrupted (quietly, at any moment).

Every answer is computed before any file is written, and each file is written
atomically (:mod:`gough_design.io.atomic`), so a failure never leaves a partial
file.

Layout
------
:mod:`~gough_design.cli.shared` holds what every command shares (arguments,
output, tables, the exit statuses and the error handling of :func:`main`);
one module per engine holds its commands: :mod:`~gough_design.cli.exact`
(region, check, plot, demo), :mod:`~gough_design.cli.certified` (verify,
pave), :mod:`~gough_design.cli.choose` (tightest, choose), :mod:`~gough_design.cli.sweep`
(sweep); :mod:`~gough_design.cli.plot` holds ``plot``'s options and the
figures they ask for.  The engines never import the CLI
(``tests/test_imports.py``).

Adding a command
----------------
A command is a :class:`~gough_design.cli.shared.Command`: a name, a one-line
help, a function adding its arguments to its sub-parser, and a function running
it from the parsed arguments and returning the exit status.  Append it to its
engine module's ``COMMANDS``.  Raise
:class:`~gough_design.errors.GoughDesignError` (or
:class:`~gough_design.errors.UsageError` for a bad option value) for anything
the user must fix; :func:`main` turns it into the one-line message.
``add_problem_argument``, ``add_tolerance_argument``, ``add_design_arguments``
and ``load`` of :mod:`~gough_design.cli.shared` are the shared pieces.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from . import certified, choose, exact, sweep
from .shared import PROG, Command, Parser, numpy_without_blas_threads, run

__all__ = ["COMMANDS", "build_parser", "main"]

#: The subcommands, in the order ``--help`` lists them.
COMMANDS: list[Command] = [
    *exact.COMMANDS,
    *certified.COMMANDS,
    *choose.COMMANDS,
    *sweep.COMMANDS,
]


def build_parser(commands: Sequence[Command] | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``gough-design``, one sub-parser per command.

    ``commands`` defaults to :data:`COMMANDS` as it is at the call.

    Examples
    --------
    >>> parser = build_parser()
    >>> args = parser.parse_args(["region", "p.toml", "-o", "r.geojson"])
    >>> args.command, args.problem, args.output, args.tolerance
    ('region', 'p.toml', 'r.geojson', None)
    """
    commands = COMMANDS if commands is None else commands
    parser = Parser(
        prog=PROG,
        description="Correct regions of the design plane of Gough-Stewart parallel robots.",
        epilog="Exit status: 0 success (check: feasible or not), 2 bad input or "
        "unwritable output, 1 out of memory or another resource failure, 130 interrupted.",
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in commands:
        p = sub.add_parser(
            command.name,
            help=command.help,
            description=command.description or command.help,
            allow_abbrev=False,
        )
        command.add_arguments(p)
        p.set_defaults(run=command.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``gough-design`` with ``argv`` (default: ``sys.argv[1:]``); the exit status.

    Examples
    --------
    >>> main(["--version"])  # doctest: +ELLIPSIS
    gough-design ...
    0
    >>> main(["check", "no-such-file.toml", "--R1", "1", "--r1", "1"])
    2
    """
    named = _named(sys.argv[1:] if argv is None else argv)
    if named and not named[0].blas_threads:
        with numpy_without_blas_threads():  # the options' checks import NumPy already
            return run(lambda: build_parser(named), argv)
    return run(lambda: build_parser(named), argv)


def _named(argv: Sequence[str]) -> list[Command] | None:
    """The one command ``argv`` names first, else ``None`` (every command).

    Building the sub-parsers of all ten commands costs more than a ``check``
    on a small problem (argparse looks up its translations for every one);
    a call naming its command needs that command's alone.  Anything else
    (``--help``, a misspelt command) gets the whole parser, whose messages
    list every command; ``--version`` alone needs no command at all.
    """
    if list(argv) == ["--version"]:
        return []
    first = argv[0] if argv else ""
    found = [command for command in COMMANDS if command.name == first]
    return found or None
