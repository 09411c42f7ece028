"""What every command of ``gough-design`` shares: arguments, output, errors.

* the :class:`Command` record and the :class:`Parser` whose usage errors are
  one line;
* the shared arguments (:func:`add_problem_argument`,
  :func:`add_tolerance_argument`, :func:`add_design_arguments`, read back with
  :func:`load` and :func:`design`);
* the output: :func:`write_answer` (a file, atomically, or standard output),
  :func:`region_notes` (:func:`warn_if_cut`), :func:`headless` (the tables
  and numbers are :mod:`gough_design.io`'s);
* the exit statuses and :func:`run`, which turns every error into one line on
  stderr and an exit status.

The command modules (:mod:`~gough_design.cli.exact`,
:mod:`~gough_design.cli.certified`, :mod:`~gough_design.cli.choose`) import
this module; it imports none of them, and no engine module imports the CLI.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NoReturn

from .. import _interrupt
from ..argtypes import numbers, positive_number
from ..errors import (
    ArgumentError,
    GcodeWarning,
    GoughDesignError,
    OutputError,
    ProblemError,
    UsageError,
)

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

    from ..problem import Problem

# The engines, the readers and the writers are imported by the functions that
# use them: every command builds the whole parser, and ``check`` should not
# pay for what ``region`` needs (start-up time, bench/bench_startup.py).

__all__ = [
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_RESOURCE",
    "PROG",
    "Command",
    "Parser",
    "add_design_arguments",
    "add_problem_argument",
    "add_tolerance_argument",
    "design",
    "design_value",
    "headless",
    "load",
    "numpy_without_blas_threads",
    "problem_bytes",
    "announcing",
    "notes_up_front",
    "region_notes",
    "run",
    "warn_if_cut",
    "write_answer",
]

PROG = "gough-design"

#: Exit status for bad input, bad options and unwritable files.
EXIT_ERROR = 2
#: Exit status for a resource failure (memory, recursion depth, the system).
EXIT_RESOURCE = 1
#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = _interrupt.EXIT_INTERRUPTED


@dataclass(frozen=True)
class Command:
    """One subcommand of ``gough-design``."""

    name: str
    help: str  #: one line, shown in ``gough-design --help``
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]  #: returns the exit status
    description: str = ""  #: shown in ``gough-design NAME --help``; default: help
    #: False: the command multiplies no large matrices, and runs with NumPy loading
    #: without the OpenBLAS thread pool (:func:`numpy_without_blas_threads`)
    blas_threads: bool = True


def _columns() -> int:
    """The terminal's width as :func:`shutil.get_terminal_size` gives it (``COLUMNS``,
    else standard output's terminal, else 80), without importing :mod:`shutil`."""
    try:
        columns = int(os.environ["COLUMNS"])
    except (KeyError, ValueError):
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns  # type: ignore[union-attr]
        except (AttributeError, ValueError, OSError):
            columns = 0
    return columns or 80


class _Formatter(argparse.HelpFormatter):
    """argparse's help formatter, the same width, without importing :mod:`shutil`.

    argparse makes a formatter for every argument added (to check its metavar),
    and its default one imports :mod:`shutil` (and with it :mod:`bz2`,
    :mod:`lzma`, ...) for the terminal's width: a cost of every ``check``
    (start-up, ``bench/bench_startup.py``).
    """

    def __init__(
        self,
        prog: str,
        indent_increment: int = 2,
        max_help_position: int = 24,
        width: int | None = None,
    ) -> None:
        width = _columns() - 2 if width is None else width
        super().__init__(prog, indent_increment, max_help_position, width)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other error."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{PROG}: error: {message} (see '{self.prog} --help')\n")


# --- shared arguments -----------------------------------------------------------------


def add_problem_argument(parser: argparse.ArgumentParser) -> None:
    """The positional ``PROBLEM`` file (``args.problem``; ``-`` reads standard input)."""
    parser.add_argument(
        "problem",
        metavar="PROBLEM",
        help="problem file (TOML, format 1); '-' reads it from standard input, and its "
        "trajectory files are then relative to the current directory",
    )


#: ``PROBLEM`` for standard input, and its name in messages.
STDIN, STDIN_NAME = "-", "<stdin>"


#: ``-o``'s help for the commands that write a GeoJSON answer.
GEOJSON_OUTPUT = "GeoJSON file to write ('-': standard output)"


def add_output_argument(
    parser: argparse.ArgumentParser, metavar: str = "FILE", help: str = GEOJSON_OUTPUT
) -> None:
    """The required ``-o/--output FILE`` (``DIR`` for the commands writing several files)."""
    parser.add_argument("-o", "--output", required=True, metavar=metavar, help=help)


def add_json_argument(
    parser: argparse.ArgumentParser, help: str = "print the answer as JSON instead of a table"
) -> None:
    """``--json``: the answer as JSON on standard output."""
    parser.add_argument("--json", action="store_true", help=help)


def add_tolerance_argument(parser: argparse.ArgumentParser) -> None:
    """``--tolerance T`` (``args.tolerance``, ``None`` for the default)."""
    parser.add_argument(
        "--tolerance",
        type=positive_number,
        metavar="T",
        help="largest distance, in plane units, between the computed and the true "
        "boundary (default: 1e-6 of the design rectangle's diagonal, coarser where a kind "
        "needs it: conditioning 1e-3 of the shorter side; a note says so before the work)",
    )


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    """``--R1 X[,X...] --r1 Y[,Y...]``: one design (read back with :func:`design`)."""
    for name, what in (("R1", "base joint radius"), ("r1", "platform joint radius")):
        parser.add_argument(
            f"--{name}",
            required=True,
            type=numbers,
            metavar="X[,X...]",
            help=f'the design\'s {what}: one number, or (planes = "per_leg") one per '
            f"leg, comma-separated; write --{name}=-0.5,... when a list starts with a minus",
        )


def load(args: argparse.Namespace) -> Problem:
    """The problem named by ``args.problem`` (``-``: standard input, read once).

    A reader's assumptions (:class:`~gough_design.errors.GcodeWarning`) are
    printed as one warning line each, only once the problem has loaded: bad
    input stays one line.  A command with a ``--units`` option left out takes
    the problem's ``units`` key instead (``args.units`` becomes it, or stays
    ``None``).
    """
    from ..load import load_problem, read_problem

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GcodeWarning)
        if args.problem != STDIN:
            problem = load_problem(args.problem)
        else:
            problem = read_problem(problem_bytes(args), STDIN_NAME, base=os.getcwd())
    for w in caught:
        if issubclass(w.category, GcodeWarning):
            print(f"{PROG}: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if getattr(args, "units", "absent") is None:
        args.units = problem.units or None
    return problem


def problem_bytes(args: argparse.Namespace) -> bytes:
    """The problem file's bytes; standard input's are kept on ``args`` for a second reader."""
    if args.problem != STDIN:
        from pathlib import Path

        return Path(args.problem).read_bytes()
    raw: bytes | None = getattr(args, "stdin_bytes", None)
    if raw is None:
        raw = sys.stdin.buffer.read() if hasattr(sys.stdin, "buffer") else sys.stdin.read().encode()
        args.stdin_bytes = raw
    return raw


def add_units_argument(parser: argparse.ArgumentParser) -> None:
    """``--units NAME``: the length unit of the answer's words, overriding the problem's."""
    parser.add_argument(
        "--units",
        metavar="NAME",
        type=units_name,
        help="the problem's length unit (e.g. mm), in the answer's words and figures; "
        "default: the problem's units key",
    )


def units_name(text: str) -> str:
    """``--units``'s value, validated as the problem's ``units`` key is."""
    from ..problem import check_units

    try:
        return check_units(text, "--units")
    except ProblemError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None


def design(
    args: argparse.Namespace, problem: Problem
) -> tuple[float | list[float], float | list[float]]:
    """``(R1, r1)`` from :func:`add_design_arguments`, checked against the problem.

    Raises
    ------
    UsageError
        More than one value for a shared plane, or neither one nor one per leg.
    """
    return design_value(args.R1, problem, "--R1"), design_value(args.r1, problem, "--r1")


def design_value(values: list[float], problem: Problem, option: str) -> float | list[float]:
    """One radius of a design, as ``option`` gave it: one value, or (per-leg planes) one per leg.

    Raises
    ------
    UsageError
        More than one value for a shared plane, or neither one nor one per leg.
    """
    legs = problem.robot.legs
    if len(values) == 1:
        return values[0]
    from ..problem import Planes  # at the call: --help and --version import no NumPy

    if problem.robot.planes is Planes.SHARED:
        raise UsageError(
            option,
            f"{len(values)} values for a shared design plane; give one number "
            '(one per leg needs planes = "per_leg")',
        )
    if len(values) != legs:
        raise UsageError(option, f"{len(values)} values for {legs} legs; give one or one per leg")
    return values


# --- output -------------------------------------------------------------------------


def write_answer(collection: Mapping[str, Any], output: str) -> str:
    """Write a JSON answer to ``output`` (atomically) or, for ``-``, to stdout; say where."""
    from ..io.atomic import json_text, write_json

    if output == "-":
        sys.stdout.write(json_text(collection))
        sys.stdout.flush()
        return "standard output"
    write_json(collection, output)
    return output


def warn_if_cut(
    problem: Problem,
    regions: Mapping[int | None, BaseGeometry],
    said: list[str] | None = None,
) -> None:
    """Print :func:`region_notes` on stderr; each line also appended to ``said``.

    ``said`` collects them for ``choose``'s report and best.json.
    """
    for line in region_notes(problem, regions):
        print(line, file=sys.stderr)
        if said is not None:
            said.append(line)


def region_notes(problem: Problem, regions: Mapping[int | None, BaseGeometry]) -> list[str]:
    """A line if the rectangle, not the constraints, cuts a region; a line if it is empty.

    The cut names the edges (``R1 = 2``); an edge at a zero radius says what
    lies beyond it (negative radii: the joints across the centre).  An empty
    region points at ``tightest`` and says what it answers.  Every command
    that computes a region (``region``, ``plot``, ``demo``, ``choose``) prints
    these same lines; ``region``, ``plot`` and ``demo`` compute them before
    any file is written.
    """
    raised = _raised_note(problem, regions)
    return raised + _region_lines(problem, regions)


def notes_up_front(problem: Problem, tolerance: float | None) -> list[str]:
    """The notes a user should read before waiting for a region: the default tolerance
    raised for a kind (:func:`gough_design.region.raised_default`, when no
    ``--tolerance`` was given) and the conditioning's cost (:func:`announcing` prints
    them as the work starts; :func:`region_notes` repeats the first after it: leave it
    out then)."""
    from ..region import raised_default

    lines = []
    said = raised_default(problem) if tolerance is None else None
    if said is not None:
        lines.append(f"{PROG}: note: {said}")
    if any(c.kind == "conditioning" for c in problem.constraints):
        lines.append(
            f"{PROG}: note: the conditioning's region is slow to certify (about 11 s of CPU "
            "on the demo at its default tolerance, 45 s where no other constraint bounds "
            "the designs; on a terminal a progress bar shows it); "
            "`check`, `verify` and `pave` answer at a design in milliseconds to seconds"
        )
    return lines


def announcing(lines: list[str], bar: Any) -> Any:
    """``bar``, printing ``lines`` on standard error at its first call: as the work starts,
    after the input's checks (a refusal stays one line)."""
    pending = list(lines)

    def progress(share: float, text: str = "") -> None:
        while pending:
            print(pending.pop(0), file=sys.stderr, flush=True)
        bar(share, text)

    return progress


def _raised_note(problem: Problem, regions: Mapping[int | None, BaseGeometry]) -> list[str]:
    """A line where the region was drawn coarser than the default for one of its kinds
    (:func:`gough_design.region.raised_default`), not for a tolerance the user gave."""
    from ..region import default_tolerance, raised_default

    said = raised_default(problem)
    tolerance = getattr(regions, "tolerance", None)
    if said is None or tolerance is None or tolerance != default_tolerance(problem):
        return []
    return [f"{PROG}: note: {said}"]


def _region_lines(problem: Problem, regions: Mapping[int | None, BaseGeometry]) -> list[str]:
    if all(region.is_empty for region in regions.values()):
        count = len(problem.constraints)
        which = "1" if count == 1 else f"1 to {count}"
        return [
            f"{PROG}: note: no design meets every constraint; `{PROG} tightest PROBLEM "
            f"--constraint K` (K = {which}) gives the smallest bound of constraint K that "
            "some design meets with the others as written, or says that the others leave no "
            "design; `check` at a design names the binding move"
        ]
    cut = _cuts(problem, regions)
    if not cut:
        return []
    found = list(dict.fromkeys(e for edges in cut.values() for e in edges))  # R1, then r1
    at = found[0] if len(found) == 1 else ", ".join(found[:-1]) + " and " + found[-1]
    which = (
        "the region"
        if list(cut) == [None]
        else ("the region of leg " if len(cut) == 1 else "the regions of legs ")
        + ", ".join(map(str, cut))
    )
    verb, it = ("runs", "it") if list(cut) == [None] or len(cut) == 1 else ("run", "them")
    zero = [e for e in found if e.endswith((" = 0", " = -0"))]
    beyond = ""
    if zero:
        # The format allows negative radii, so the rectangle may go on past zero; but
        # that is another robot: each joint across the centre, at the opposite angle.
        past = zero[0] if len(zero) == 1 else " and ".join(zero)
        radii = "radius is" if len(zero) == 1 else "radii are"
        beyond = (
            f" (past {past} the {radii} negative: each joint across the centre, "
            "at the opposite angle)"
        )
    return [
        f"{PROG}: warning: {which} {verb} into the design rectangle's edge at {at} (the "
        f"rectangle, not the constraints, cuts {it}): enlarge [plane]{beyond}"
    ]


def _cuts(
    problem: Problem, regions: Mapping[int | None, BaseGeometry]
) -> Mapping[int | None, Sequence[str]]:
    """The rectangle's edges that cut each region: the Region's own, computed once."""
    from ..region import Region

    if isinstance(regions, Region) and regions.problem is problem:
        return regions.cuts
    from ..edges import cut_edges

    return cut_edges(problem, regions)


def printed(say: Callable[[], None]) -> list[str]:
    """What ``say()`` prints on stderr, printed and returned as lines."""
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stderr(buffer):
        say()
    sys.stderr.write(buffer.getvalue())
    return buffer.getvalue().splitlines()


def command_line(args: argparse.Namespace) -> str:
    """The command line that ran, as a shell would take it (for a report)."""
    import shlex

    return shlex.join([PROG, *getattr(args, "argv", [])])


#: The variable that sizes the thread pool of the OpenBLAS that NumPy's wheels load.
BLAS_THREADS = "OPENBLAS_NUM_THREADS"


@contextlib.contextmanager
def numpy_without_blas_threads() -> Iterator[None]:
    """Within: NumPy, when it loads, loads OpenBLAS on one thread (for a command that
    multiplies no large matrices).

    OpenBLAS starts a thread per core when NumPy loads it, some 40 ms of wall
    time on two cores (``bench/bench_startup.py``: ``import numpy`` with and
    without), more than ``check`` on a small problem computes; ``check`` does
    its sums elementwise and solves nothing larger than 3 x 3, where OpenBLAS
    runs on one thread anyway.  The variable is read once, when the library
    loads: it is set for the command's run alone and removed after it.  A
    user's own setting is left alone, and so is a NumPy already imported (the
    Python API, the tests), whose threads are there already.
    """
    if "numpy" in sys.modules or BLAS_THREADS in os.environ:
        yield
        return
    os.environ[BLAS_THREADS] = "1"
    try:
        yield
    finally:
        os.environ.pop(BLAS_THREADS, None)


def headless() -> None:
    """Select matplotlib's Agg backend: a command line run must work over ssh and in CI."""
    import matplotlib

    matplotlib.use("Agg")


# --- errors and exit status ---------------------------------------------------------


def run(parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None) -> int:
    """Parse ``argv`` with ``parser()`` and run its command; the exit status.

    Every :class:`~gough_design.errors.GoughDesignError` becomes one line on
    stderr and :data:`EXIT_ERROR`, a resource failure one line and
    :data:`EXIT_RESOURCE`, Ctrl-C (at any moment) :data:`EXIT_INTERRUPTED`.
    """
    try:
        with _interrupt.running():
            status = _run(parser, argv)
    except KeyboardInterrupt:  # between the command's end and the handler's reset
        return EXIT_INTERRUPTED
    except Exception:
        # A Ctrl-C that a C extension turned into another error (an import's
        # "initialization failed" when the signal lands in a lazy import).
        if _interrupt.interrupted():
            return EXIT_INTERRUPTED
        raise
    return EXIT_INTERRUPTED if _interrupt.interrupted() else status


def _run(parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None) -> int:
    args: argparse.Namespace | None = None
    try:
        try:
            args = parser().parse_args(argv)
        except SystemExit as exc:  # --help, --version and usage errors
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        args.argv = list(sys.argv[1:] if argv is None else argv)
        try:
            status: int = args.run(args)
            return status
        except GoughDesignError as exc:
            _fail(_message(exc, args))
            return EXIT_ERROR
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`gough-design check ... | head`): not an error of ours.
        _silence_stdout()
        return 1
    except MemoryError:
        _fail(
            f"out of memory while {_doing(args)} (try a coarser --tolerance or a smaller problem)"
        )
        return EXIT_RESOURCE
    except RecursionError:
        _fail(f"recursion too deep while {_doing(args)}")
        return EXIT_RESOURCE
    except OSError as exc:
        # Output files are OutputError (exit 2); what is left is the system's:
        # standard output on a full disk, a file that vanished, ...
        what = exc.strerror or str(exc) or type(exc).__name__
        where = f"{exc.filename}: " if exc.filename else ""
        _silence_stdout()
        _fail(f"{where}system error while {_doing(args)}: {what}")
        return EXIT_RESOURCE


#: The option of each engine parameter an :class:`~gough_design.errors.ArgumentError` names.
OPTIONS = {
    "objective": "--objective",
    "bound": "--bound",
    "constraint": "--constraint",
    "resume": "--resume",
}


def option_text(exc: ArgumentError) -> str:
    """An engine's argument error in the command line's words: its option, not its parameter.

    >>> option_text(ArgumentError("objective", "unknown feature 'x'"))
    "--objective: unknown feature 'x'"
    """
    return exc.text(OPTIONS.get(exc.field, exc.field))


def _message(exc: GoughDesignError, args: argparse.Namespace) -> str:
    """``"<file>: <key>: <message>"`` on one line."""
    text = option_text(exc) if isinstance(exc, ArgumentError) else str(exc)
    problem = getattr(args, "problem", None)
    problem = STDIN_NAME if problem == STDIN else problem
    from pathlib import Path  # an error's path: none of check's start-up

    names_file = isinstance(exc, ProblemError) and exc.key == str(Path(problem or ""))
    if isinstance(exc, ProblemError) and exc.key == "tolerance":
        # The API's tolerance argument is the command line's option, in plane units.
        return " ".join(f"--tolerance (in plane units): {exc.message}".splitlines())
    if problem and not isinstance(exc, (OutputError, UsageError)) and not names_file:
        text = f"{problem}: {text}"
    return " ".join(text.splitlines())


def _doing(args: argparse.Namespace | None) -> str:
    """``"running 'region'"``: what the failed run was doing, for a message."""
    command = getattr(args, "command", None)
    return f"running '{command}'" if command else "starting"


def _fail(message: str) -> None:
    """Print ``gough-design: error: <message>`` as one line on stderr."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        _silence_stdout()
    print(f"{PROG}: error: {' '.join(message.splitlines())}", file=sys.stderr)


def _silence_stdout() -> None:
    """Point stdout at devnull so the interpreter's final flush stays quiet."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
