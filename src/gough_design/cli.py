"""The command-line interface: ``gough-design COMMAND ...``.

::

    gough-design region PROBLEM -o region.geojson [--tolerance T]
    gough-design check  PROBLEM --R1 X --r1 Y [--json]
    gough-design plot   PROBLEM -o figure.png [--conics] [--tolerance T]
    gough-design demo   [-o DIR]
    gough-design verify PROBLEM --R1 X --r1 Y [--eps E] [--json]
    gough-design pave   PROBLEM --eps E -o paving.geojson [--all]

Exit status: 0 on success (``check`` included, whether or not the design is
feasible: read its ``feasible`` answer), 2 for bad input, a bad option or a
file that cannot be written (one line on stderr, no traceback, no output file
written), 1 for a resource failure (out of memory, recursion too deep, a system
error: one line on stderr), 130 when interrupted (quietly, at any moment).

Every answer is computed before any file is written, and each file is written
atomically (:mod:`gough_design.output`), so a failure never leaves a partial
file.

Adding a command
----------------
A command is a :class:`Command`: a name, a one-line help, a function adding
its arguments to its sub-parser, and a function running it from the parsed
arguments and returning the exit status.  Append it to :data:`COMMANDS`.
Raise :class:`~gough_design.errors.GoughDesignError` (or :class:`UsageError`
for a bad option value) for anything the user must fix; :func:`main` turns it
into the one-line message.  :func:`add_problem_argument`,
:func:`add_tolerance_argument` and :func:`load` are the shared pieces.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from . import __version__, _interrupt, choose_commands
from .argtypes import numbers, positive_number
from .certify import commands as certified
from .demo import DEMO_TOML, demo_problem
from .errors import GoughDesignError, OutputError, ProblemError
from .evaluate import check
from .load import load_problem
from .output import (
    atomic_write_bytes,
    check_output_path,
    ensure_directory,
    figure_format,
    json_text,
    region_feature_collection,
    save_figure,
    significant,
    write_json,
)
from .problem import JointAngle, LegLength, LegVelocity, Planes, Problem
from .region import correct_region

__all__ = [
    "COMMANDS",
    "Command",
    "UsageError",
    "add_problem_argument",
    "add_design_arguments",
    "add_tolerance_argument",
    "design",
    "write_answer",
    "build_parser",
    "load",
    "main",
]

PROG = "gough-design"

#: Exit status for bad input, bad options and unwritable files.
EXIT_ERROR = 2
#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = _interrupt.EXIT_INTERRUPTED


class UsageError(GoughDesignError):
    """A command-line option whose value is wrong for this problem.

    The message is ``"--R1: <what is wrong>"``.
    """

    def __init__(self, option: str, message: str) -> None:
        self.option = option
        self.message = message
        super().__init__(f"{option}: {message}")


@dataclass(frozen=True)
class Command:
    """One subcommand of ``gough-design``."""

    name: str
    help: str  #: one line, shown in ``gough-design --help``
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]  #: returns the exit status
    description: str = ""  #: shown in ``gough-design NAME --help``; default: help


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other error."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{PROG}: error: {message} (see '{self.prog} --help')\n")


# --- shared arguments -----------------------------------------------------------------


def add_problem_argument(parser: argparse.ArgumentParser) -> None:
    """The positional ``PROBLEM`` file (``args.problem``)."""
    parser.add_argument("problem", metavar="PROBLEM", help="problem file (TOML, format 1)")


def add_tolerance_argument(parser: argparse.ArgumentParser) -> None:
    """``--tolerance T`` (``args.tolerance``, ``None`` for the default)."""
    parser.add_argument(
        "--tolerance",
        type=positive_number,
        metavar="T",
        help="largest distance, in plane units, between the computed and the true "
        "boundary (default: 1e-6 of the design rectangle's diagonal)",
    )


def load(args: argparse.Namespace) -> Problem:
    """The problem named by ``args.problem``."""
    return load_problem(args.problem)


# --- region -------------------------------------------------------------------------


def _region_arguments(parser: argparse.ArgumentParser) -> None:
    add_problem_argument(parser)
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="FILE",
        help="GeoJSON file to write ('-': standard output)",
    )
    add_tolerance_argument(parser)


def _region(args: argparse.Namespace) -> int:
    if args.output != "-":
        check_output_path(args.output)
    problem = load(args)
    started = time.perf_counter()
    regions = correct_region(problem, args.tolerance)
    elapsed = time.perf_counter() - started
    collection = region_feature_collection(regions, problem, tolerance=args.tolerance)
    where = write_answer(collection, args.output)
    print(f"{_areas(regions, problem)}; {elapsed:.2f} s -> {where}", file=sys.stderr)
    choose_commands.warn_if_cut(problem, regions)
    return 0


def write_answer(collection: dict[str, Any], output: str) -> str:
    """Write a JSON answer to ``output`` (atomically) or, for ``-``, to stdout; say where."""
    if output == "-":
        sys.stdout.write(json_text(collection))
        sys.stdout.flush()
        return "standard output"
    write_json(collection, output)
    return output


def _areas(regions: dict[int | None, Any], problem: Problem) -> str:
    """``"area 0.634 (15.8 % of the rectangle)"``, or per leg."""
    rectangle = problem.plane.area
    if list(regions) == [None]:
        area = regions[None].area
        return f"area {significant(area)} ({100 * area / rectangle:.1f} % of the rectangle)"
    areas = (f"leg {key} {significant(region.area)}" for key, region in regions.items())
    return "areas " + ", ".join(areas)


# --- check --------------------------------------------------------------------------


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


def _check_arguments(parser: argparse.ArgumentParser) -> None:
    add_problem_argument(parser)
    add_design_arguments(parser)
    parser.add_argument(
        "--json", action="store_true", help="print the answer as JSON instead of a table"
    )


def design(
    args: argparse.Namespace, problem: Problem
) -> tuple[float | list[float], float | list[float]]:
    """``(R1, r1)`` from :func:`add_design_arguments`, checked against the problem."""
    return _design_value(args.R1, problem, "--R1"), _design_value(args.r1, problem, "--r1")


def _design_value(values: list[float], problem: Problem, option: str) -> float | list[float]:
    legs = problem.robot.legs
    if len(values) == 1:
        return values[0]
    if problem.robot.planes is Planes.SHARED:
        raise UsageError(
            option,
            f"{len(values)} values for a shared design plane; give one number "
            '(one per leg needs planes = "per_leg")',
        )
    if len(values) != legs:
        raise UsageError(option, f"{len(values)} values for {legs} legs; give one or one per leg")
    return values


def _check(args: argparse.Namespace) -> int:
    problem = load(args)
    R1, r1 = design(args, problem)
    answer = check(problem, R1, r1)
    sys.stdout.write(json_text(answer) if args.json else check_table(answer, problem))
    return 0


def _number(x: float) -> str:
    return f"{x:.4g}"


def _pose(pose: dict[str, Any] | None) -> str:
    if not pose:
        return ""
    if "segment" in pose:
        named = f" ({pose['name']})" if "name" in pose else ""
        return f"segment {pose['segment']}{named}, lambda {_number(pose['lambda'])}"
    if "box" in pose:
        point = ", ".join(_number(v) for v in pose["point"])
        return f"box {pose['box']} at ({point})"
    return ", ".join(f"{k} {v}" for k, v in pose.items())


def _row(row: dict[str, Any], constraint: Any) -> tuple[str, str, str]:
    """(worst value, leg, pose) of one ``check`` record, in words."""
    if isinstance(constraint, LegVelocity):
        bound = constraint.bound(row["leg"] - 1)
        worst = (
            f"speed {_number(row['max_speed'])} "
            f"(ratio {_number(row['max_ratio'])}, max {_number(bound)})"
        )
        return worst, str(row["leg"]), _pose(row["pose"])
    if isinstance(constraint, LegLength):
        lo, hi = row["min_length"], row["max_length"]
        allowed = " .. ".join(
            "-" if b is None else _number(b) for b in (constraint.min, constraint.max)
        )
        # The side with the smaller margin is the one that binds.
        low_margin = math.inf if constraint.min is None else lo - constraint.min
        high_margin = math.inf if constraint.max is None else constraint.max - hi
        side = "min" if low_margin < high_margin else "max"
        worst = f"length {_number(lo)} .. {_number(hi)} (allowed {allowed})"
        return worst, f"{row[f'{side}_leg']} ({side})", _pose(row[f"{side}_pose"])
    if isinstance(constraint, JointAngle):
        worst = f"angle {_number(row['max_angle_deg'])} deg (max {_number(constraint.max_deg)})"
        return worst, str(row["leg"]), _pose(row["pose"])
    # A kind this table does not know yet: show its numbers as they are.
    numbers = [
        f"{k} {_number(v)}" for k, v in row.items() if isinstance(v, float) and k not in ("ok",)
    ]
    return ", ".join(numbers), str(row.get("leg", "")), _pose(row.get("pose"))


def check_table(answer: dict[str, Any], problem: Problem) -> str:
    """The ``check`` answer as a short table: one row per constraint.

    Examples
    --------
    >>> from gough_design import check, demo_problem
    >>> problem = demo_problem()
    >>> print(check_table(check(problem, 0.5, 0.5), problem), end="")  # doctest: +ELLIPSIS
    design R1 = 0.5, r1 = 0.5: ...feasible
      #  kind          ok...worst...leg...pose
      1  leg_velocity  ...  speed ...segment ..., lambda ...
    """
    design = answer["design"]
    verdict = "feasible" if answer["feasible"] else "NOT feasible"
    lines = [f"design R1 = {_values(design['R1'])}, r1 = {_values(design['r1'])}: {verdict}"]
    header = ("#", "kind", "ok", "worst", "leg", "pose")
    rows = [header]
    for i, (row, constraint) in enumerate(
        zip(answer["constraints"], problem.constraints, strict=True), 1
    ):
        worst, leg, pose = _row(row, constraint)
        rows.append((str(i), row["kind"], "yes" if row["ok"] else "NO", worst, leg, pose))
    widths = [max(len(r[j]) for r in rows) for j in range(len(header))]
    for r in rows:
        cells = [r[0].rjust(widths[0])] + [
            c.ljust(w) for c, w in zip(r[1:], widths[1:], strict=True)
        ]
        lines.append(("  " + "  ".join(cells)).rstrip())
    return "\n".join(lines) + "\n"


def _values(value: float | list[float]) -> str:
    """The design as given, every digit kept: it can be pasted back into --R1/--r1."""
    if isinstance(value, list):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))


# --- plot ---------------------------------------------------------------------------


def _plot_arguments(parser: argparse.ArgumentParser) -> None:
    add_problem_argument(parser)
    parser.add_argument(
        "-o", "--output", required=True, metavar="FILE", help="figure file: .png, .svg or .pdf"
    )
    parser.add_argument(
        "--conics", action="store_true", help="also draw the curves the region is built from"
    )
    parser.add_argument(
        "--paving",
        metavar="FILE",
        help="draw this paving (GeoJSON written by 'pave') instead of the exact region: "
        "inner boxes grey, boundary boxes orange",
    )
    parser.add_argument(
        "--levels",
        metavar="K:B1,B2,...",
        help="draw the nested exact regions of constraint K at each bound B "
        "(leg_length: K:min:B1,... for its minimum), every other constraint as written",
    )
    parser.add_argument(
        "--workspace",
        action="store_true",
        help="draw the workspace in 3D instead: the path (coloured by speed), the boxes "
        "and the robot at one pose for the design --R1/--r1 (default: inside the region)",
    )
    for name, what in (("R1", "base joint radius"), ("r1", "platform joint radius")):
        parser.add_argument(
            f"--{name}",
            type=numbers,
            metavar="X[,X...]",
            help=f"--workspace: the design's {what} (one number, or one per leg)",
        )
    parser.add_argument(
        "--pose",
        type=int,
        metavar="K",
        help="--workspace: draw the robot at the start of segment K (default 1)",
    )
    parser.add_argument(
        "--units",
        metavar="NAME",
        help="the problem's length unit, for the axis labels and the area (e.g. mm)",
    )
    add_tolerance_argument(parser)


def _read_paving(path: str, problem: Problem) -> dict[int | None, list[Any]]:
    """Boxes of a paving file, per plane key, as ``plotting.figure`` takes them."""
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
        features = document["features"]
        boxes: dict[int | None, list[Any]] = {key: [] for key in problem.plane_keys}
        for feature in features:
            props = feature["properties"]
            ring = feature["geometry"]["coordinates"][0]
            xs = [float(p[0]) for p in ring]
            ys = [float(p[1]) for p in ring]
            key = props["leg"]
            if key not in boxes:
                raise ProblemError(
                    path, f"a box of leg {key!r}, which this problem has no plane for"
                )
            boxes[key].append(((min(xs), min(ys), max(xs), max(ys)), str(props["class"])))
    except OSError as exc:
        raise ProblemError(path, f"cannot read: {exc.strerror or exc}") from None
    except (ValueError, KeyError, IndexError, TypeError) as exc:
        raise ProblemError(
            path, f"not a paving written by 'pave' ({type(exc).__name__}: {exc})"
        ) from None
    return boxes


def _figure(problem: Problem, regions: dict[int | None, Any] | None, **options: Any) -> Any:
    import matplotlib

    # No display: a command line run must work over ssh and in CI.
    matplotlib.use("Agg")
    from .plotting import figure

    return figure(problem, regions=regions, **options)


def _plot(args: argparse.Namespace) -> int:
    figure_format(args.output)  # an unknown suffix fails before any work
    check_output_path(args.output)
    problem = load(args)
    if args.paving:
        paving = _read_paving(args.paving, problem)
        save_figure(_figure(problem, None, paving=paving, units=args.units), args.output)
        count = sum(len(b) for b in paving.values())
        print(f"{count} boxes -> {args.output}", file=sys.stderr)
        return 0
    if args.workspace:
        fig, what = choose_commands.workspace_figure(problem, args)
        save_figure(fig, args.output)
        print(f"{what} -> {args.output}", file=sys.stderr)
        return 0
    if args.levels:
        fig, what = choose_commands.levels_figure(problem, args.levels, args.tolerance)
        save_figure(fig, args.output)
        print(f"{what} -> {args.output}", file=sys.stderr)
        return 0
    started = time.perf_counter()
    regions = correct_region(problem, args.tolerance)
    fig = _figure(problem, regions, conics=args.conics, tolerance=args.tolerance, units=args.units)
    elapsed = time.perf_counter() - started
    save_figure(fig, args.output)
    print(f"{_areas(regions, problem)}; {elapsed:.2f} s -> {args.output}", file=sys.stderr)
    choose_commands.warn_if_cut(problem, regions)
    return 0


# --- demo ---------------------------------------------------------------------------


def _demo_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        default="gough-design-demo",
        help="directory to write demo.toml, demo.png and region.geojson into "
        "(default: %(default)s, created if missing)",
    )


def _demo(args: argparse.Namespace) -> int:
    directory = Path(args.output)
    problem = demo_problem()
    started = time.perf_counter()
    regions = correct_region(problem)
    elapsed = time.perf_counter() - started  # the region alone, not the figure
    fig = _figure(problem, regions, conics=True)
    collection = region_feature_collection(regions, problem)
    ensure_directory(directory)
    toml_path, region_path, figure_path = (
        directory / "demo.toml",
        directory / "region.geojson",
        directory / "demo.png",
    )
    atomic_write_bytes(toml_path, DEMO_TOML.encode("utf-8"))
    write_json(collection, region_path)
    save_figure(fig, figure_path)
    print(f"{PROG} demo: {problem.title}")
    print(f"  problem  {toml_path}")
    print(
        f"  region   {region_path}: {_areas(regions, problem)}, computed in {1e3 * elapsed:.0f} ms"
    )
    print(f"  figure   {figure_path}")
    region = regions[None]
    if not region.is_empty:
        point = region.representative_point()
        command = f"{runnable_command()} check {shlex.quote(str(toml_path))}"
        print(f"try: {command} --R1 {point.x:.3g} --r1 {point.y:.3g}")
    return 0


def runnable_command() -> str:
    """How to run ``gough-design`` from the current directory, as a shell command.

    ``gough-design`` itself when that name on ``PATH`` is this installation's
    script; else the script's path (``.venv/bin/gough-design`` after the quick
    start, which does not put it on ``PATH``); else ``python -m gough_design``.
    """
    script = Path(sys.executable).with_name(PROG)
    found = shutil.which(PROG)
    if found and (not script.exists() or Path(found).resolve() == script.resolve()):
        return PROG
    if script.exists():
        return shlex.quote(_relative(script))
    return f"{shlex.quote(_relative(Path(sys.executable)))} -m gough_design"


def _relative(path: Path) -> str:
    """``path`` relative to the current directory when that is shorter and explicit."""
    try:
        rel = os.path.relpath(path)
    except ValueError:  # another drive (Windows)
        return str(path)
    if rel.startswith(os.pardir) or len(rel) >= len(str(path)):
        return str(path)
    return rel if os.sep in rel else os.curdir + os.sep + rel


#: The subcommands, in the order ``--help`` lists them.
COMMANDS: list[Command] = [
    Command(
        "region",
        "compute the correct region and write it as GeoJSON",
        _region_arguments,
        _region,
    ),
    Command(
        "check",
        "evaluate one design: every constraint's worst case over the workspace",
        _check_arguments,
        _check,
        "Evaluate one design exactly. Exits 0 whether or not the design is feasible; "
        "the answer says which.",
    ),
    Command(
        "plot",
        "draw the correct region (and with --conics its curves) to .png, .svg or .pdf",
        _plot_arguments,
        _plot,
    ),
    Command(
        "demo",
        "solve the built-in example and write its problem file, region and figure",
        _demo_arguments,
        _demo,
    ),
    Command(
        "verify",
        certified.VERIFY_HELP,
        certified.verify_arguments,
        certified.run_verify,
        "Enclose every constraint's worst value at one design, by interval branch and "
        "bound (orientation ranges, twists and sliding robots included). Exits 0 whatever "
        "the verdict; the answer says it.",
    ),
    Command(
        "pave",
        certified.PAVE_HELP,
        certified.pave_arguments,
        certified.run_pave,
    ),
    Command(
        "tightest",
        choose_commands.TIGHTEST_HELP,
        choose_commands.tightest_arguments,
        choose_commands.run_tightest,
    ),
    Command(
        "choose",
        choose_commands.CHOOSE_HELP,
        choose_commands.choose_arguments,
        choose_commands.run_choose,
    ),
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
    parser = _Parser(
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


def _message(exc: GoughDesignError, args: argparse.Namespace) -> str:
    """``"<file>: <key>: <message>"`` on one line."""
    text = str(exc)
    problem = getattr(args, "problem", None)
    names_file = isinstance(exc, ProblemError) and exc.key == str(Path(problem or ""))
    if isinstance(exc, ProblemError) and exc.key == "tolerance":
        # The API's tolerance argument is the command line's option, in plane units.
        return " ".join(f"--tolerance (in plane units): {exc.message}".splitlines())
    if problem and not isinstance(exc, (OutputError, UsageError)) and not names_file:
        text = f"{problem}: {text}"
    return " ".join(text.splitlines())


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
    try:
        with _interrupt.running():
            status = _main(argv)
    except KeyboardInterrupt:  # between the command's end and the handler's reset
        return EXIT_INTERRUPTED
    return EXIT_INTERRUPTED if _interrupt.interrupted() else status


#: Exit status for a resource failure (memory, recursion depth, the system).
EXIT_RESOURCE = 1


def _main(argv: list[str] | None) -> int:
    args: argparse.Namespace | None = None
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:  # --help, --version and usage errors
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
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
