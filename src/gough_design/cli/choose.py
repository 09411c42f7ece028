"""The choose step's commands: ``tightest`` and ``choose``.

::

    gough-design tightest PROBLEM --constraint K [--bound max|min] [--json]
    gough-design choose   PROBLEM -o DIR [--nodes N] [--objective SPEC] [--units NAME]
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING, Any

from ..errors import ArgumentError, OutputError, UsageError
from ..io.atomic import check_output_path, json_text
from .shared import (
    OPTIONS,
    PROG,
    Command,
    add_problem_argument,
    command_line,
    headless,
    load,
    printed,
    problem_bytes,
    warn_if_cut,
)

if TYPE_CHECKING:
    from pathlib import Path

    from ..problem import Problem

__all__ = [
    "CHOOSE_HELP",
    "COMMANDS",
    "TIGHTEST_HELP",
    "choose_arguments",
    "run_choose",
    "run_tightest",
    "tightest_arguments",
]

TIGHTEST_HELP = "the smallest bound of one constraint any design allows, and that design"
CHOOSE_HELP = (
    "choose one design in the region: features on a grid of designs, the best by an objective"
)


#: Why ``choose`` has nothing to choose from, and where to look next.
EMPTY_REGION = (
    "the correct region is empty, no design to choose from: `gough-design tightest "
    "PROBLEM --constraint K` gives the smallest bound of each constraint K that some design meets "
    "with the others as written, or says that the others leave no design"
)


def tightest_arguments(parser: argparse.ArgumentParser) -> None:
    """``PROBLEM --constraint K [--bound max|min] [--json]``."""
    add_problem_argument(parser)
    parser.add_argument(
        "--constraint",
        required=True,
        type=int,
        metavar="K",
        help="the constraint to tighten, counted from 1 in file order",
    )
    parser.add_argument(
        "--bound",
        choices=("max", "min"),
        help="leg_length: which bound (default: max if given)",
    )
    parser.add_argument("--json", action="store_true", help="print the answer as JSON")


def run_tightest(args: argparse.Namespace) -> int:
    """Print the tightest bound and its design, or that no design exists (exit 0 either way).

    Warns when the design is on the rectangle's edge.
    """
    from ..progress import ProgressBar
    from ..tightest import tightest

    problem = load(args)
    if not 1 <= args.constraint <= len(problem.constraints):
        raise UsageError(
            "--constraint",
            f"no constraint {args.constraint}; the problem has {len(problem.constraints)}",
        )
    started = time.perf_counter()
    with ProgressBar("tightest") as bar:
        answer = tightest(problem, args.constraint, args.bound, progress=bar)
    elapsed = time.perf_counter() - started
    units = problem.units
    d = answer["design"]
    warnings = _tightest_warnings(problem, d)
    if args.json:
        out: dict[str, Any] = {**answer, "units": units} if units else {**answer}
        sys.stdout.write(json_text({**out, "warnings": warnings}))
    elif d is None or answer["bound"] is None:
        print(
            f"constraint {answer['constraint']} ({answer['kind']}): no design: {answer['reason']}"
        )
    else:
        from ..units import bound_unit

        word = "largest minimum" if answer["which"] == "min" else "smallest maximum"
        u = f" {units}" if units else ""
        where = (
            f"R1 = {d['R1']:.9g}{u}, r1 = {d['r1']:.9g}{u}"
            if isinstance(d, dict)
            else "; ".join(
                f"leg {x['leg']}: R1 = {x['R1']:.9g}{u}, r1 = {x['r1']:.9g}{u}" for x in d
            )
        )
        note = "" if answer["confirmed"] else " (not confirmed by the exact engine)"
        unit = bound_unit(answer["kind"], units)
        unit = unit if unit in ("", "°") else f" {unit}"
        print(
            f"constraint {answer['constraint']} ({answer['kind']}): {word} "
            f"{answer['bound']:.9g}{unit}{note}"
        )
        print(f"  attained at {where}")
        if "note" in answer:
            print(f"  not confirmed: {answer['note']}")
    print(f"tightest: {elapsed:.2f} s", file=sys.stderr)
    for w in warnings:
        print(f"{PROG}: warning: {w}", file=sys.stderr)
    return 0


def _tightest_warnings(problem: Any, d: Any) -> list[str]:
    """The warnings about ``tightest``'s design ``d`` (on the stderr of the text form,
    in the ``"warnings"`` list of ``--json``): on the rectangle's edge, nearly singular."""
    if d is None:
        return []
    out = []
    designs = d if isinstance(d, list) else [d]
    x0, y0, x1, y1 = problem.plane.bounds
    scale = 1e-9 * problem.plane.diagonal
    if any(
        min(abs(d["R1"] - x0), abs(d["R1"] - x1), abs(d["r1"] - y0), abs(d["r1"] - y1)) <= scale
        for d in designs
    ):
        out.append(
            "the design lies on the design rectangle's edge: "
            "a larger [plane] may allow a tighter bound"
        )
    if isinstance(d, dict):
        near = _nearly_singular(problem, d["R1"], d["r1"])
        if near is not None:
            out.append(near)
    return out


#: ``tightest`` warns where its design's condition number reaches this on the workspace.
NEARLY_SINGULAR = 1e3


def _nearly_singular(problem: Any, R1: float, r1: float) -> str | None:
    """The warning where a shared plane's design is regular but nearly singular (its
    condition number, with the characteristic length ``|r1|`` as ``choose`` takes it, at
    least :data:`NEARLY_SINGULAR`) and no ``conditioning`` constraint bounds it: the
    smallest bound is often met by joints gathered near one point."""
    if problem.robot.legs != 6 or any(c.kind == "conditioning" for c in problem.constraints):
        return None
    import numpy as np

    from ..constraints.conditioning import Conditioning

    length = abs(r1) if r1 else 1.0
    rec = Conditioning(max=NEARLY_SINGULAR, length=length).report(
        problem, np.array([[R1] * 6]), np.array([[r1] * 6])
    )
    value = rec["max_condition"]
    if value is not None and value < NEARLY_SINGULAR:
        return None
    said = "infinite" if value is None else f"{value:.3g}"
    return (
        f"the design is nearly singular: its condition number reaches "
        f'{said} on the workspace (length |r1|); a [[constraint]] kind = "conditioning" '
        '(and kind = "leg_clearance") keeps the design away from singular robots'
    )


def choose_arguments(parser: argparse.ArgumentParser) -> None:
    """``PROBLEM -o DIR [--nodes N] [--objective SPEC] [--units NAME]``."""
    add_problem_argument(parser)
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="DIR",
        help="directory for nodes.csv, best.json, figures, report.html",
    )
    parser.add_argument(
        "--nodes",
        type=int,
        default=2000,
        metavar="N",
        help="about this many grid nodes inside the region (default 2000)",
    )
    parser.add_argument(
        "--objective",
        default=None,
        metavar="SPEC",
        help="FEATURE (minimised; margin maximised; 'max:F'/'min:F' to say), "
        "'F1=w1,F2=w2' (weighted sum of features scaled to [0, 1]) or 'pareto:F1,F2' "
        "(default: conditioning; the margin where it is undefined, as with fewer than six legs, "
        "with a warning). No objective chooses a singular robot (J losing rank at a workspace "
        "pose). Every objective chooses among the nodes whose margin is at "
        "least [choose] margin_floor (default 0.25) x the largest margin, about the region's "
        "inradius; best.json's 'rule' says so",
    )
    parser.add_argument(
        "--units",
        metavar="NAME",
        help="the problem's length unit, for the figures' axis labels and colour bars (e.g. mm)",
    )


def run_choose(args: argparse.Namespace) -> int:
    """Write the nodes, the best design, the figures and the report; print the best design."""
    import json

    from ..choose import EmptyRegion, NoDesign, choose, parse_objective
    from ..progress import ProgressBar
    from ..report import write_choice

    if args.nodes < 1 or args.nodes > 10**6:
        raise UsageError("--nodes", "must be between 1 and 1000000")
    from pathlib import Path

    target = Path(args.output)
    if target.exists() and not target.is_dir():
        raise UsageError("--output", f"{target} exists and is not a directory")
    if target.is_dir():
        check_output_path(target / "nodes.csv")
    problem = load(args)
    try:
        objective = None if args.objective is None else parse_objective(args.objective)
    except ArgumentError as exc:  # the engine names its parameter, the command line its option
        raise UsageError(OPTIONS[exc.field], exc.detail) from None
    headless()
    started = time.perf_counter()
    from ..sweep_report import has_sweep_tables

    part = None
    if has_sweep_tables(problem_bytes(args).decode("utf-8")):
        problem, part = sweep_first(args, target)
        if part is None:  # every grid point's region is empty: no design, nothing chosen
            reason = (
                "every grid point's best design of the sweep is a singular robot"
                if sweep_has_singular(target)
                else "every grid point's region of the sweep is empty"
            )
            print(json.dumps({"design": None, "reason": reason}))
            print(
                f"{PROG}: {reason} (the sweep's files are in {target / 'sweep'})", file=sys.stderr
            )
            _remove_earlier_choice(target)
            return 0
    try:
        with ProgressBar("choose") as bar:
            choice = choose(problem, args.nodes, objective, progress=bar)
    except (NoDesign, EmptyRegion) as exc:
        # An answer, not bad input: no file written, the reason on both streams (an
        # empty region says where to look next, in the command line's words).
        reason = EMPTY_REGION if isinstance(exc, EmptyRegion) else exc.reason
        print(json.dumps({"design": None, "reason": reason}))
        print(f"{PROG}: {reason}", file=sys.stderr)
        if part is not None:  # DIR/sweep is this file's now: no earlier choice beside it
            _remove_earlier_choice(target)
        return 0
    text = problem_bytes(args).decode("utf-8")
    said: list[str] = []  # the warnings, on stderr and into report.html and best.json
    warn_if_cut(problem, choice.regions, said)
    said += printed(lambda: warn_if_margin_is_the_rectangles(problem, choice))
    for warning in choice.warnings:
        line = f"{PROG}: warning: {warning}"
        print(line, file=sys.stderr)
        said.append(line)
    names = write_choice(
        choice,
        str(target),
        text,
        args.units,
        warnings=said,
        command=command_line(args),
        sweep=part,
    )
    elapsed = time.perf_counter() - started
    best = choice.design(choice.best)
    print(json.dumps({"design": best, "objective": choice.objective.describe()}))
    print(
        f"{len(choice.R1)} nodes, {len(names)} files -> {target}; {elapsed:.2f} s", file=sys.stderr
    )
    return 0


def sweep_first(args: argparse.Namespace, target: Path) -> tuple[Problem, Any]:
    """A file with ``[[sweep]]`` tables: its sweep into ``DIR/sweep``, then the best grid point.

    Computed in this process, the slices already in ``DIR/sweep`` kept when
    they are this file's (``gough-design sweep PROBLEM -o DIR/sweep`` run
    first, on a cluster).  Returns the best grid point's problem and the
    report's part (:class:`~gough_design.sweep_report.SweepPart`), or the
    problem as written and None when every region is empty.
    """
    import json

    from ..progress import ProgressBar
    from ..sweep import read_sweep, run_sweep, singular_warning, validate
    from ..sweep_report import read_part
    from .shared import STDIN

    if args.problem == STDIN:
        raise UsageError("PROBLEM", "a file with [[sweep]] tables is read from a file, not stdin")
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise UsageError(
            "PROBLEM",
            "a file with [[sweep]] tables needs pyarrow: pip install 'gough-design[sweep]'",
        ) from None
    sweep = read_sweep(args.problem)
    validate(sweep)
    where = target / "sweep"
    try:
        old = json.loads((where / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = None
    resume = isinstance(old, dict) and old.get("sweep") == sweep.digest(None)
    with ProgressBar("sweep") as bar:
        summary = run_sweep(
            sweep,
            where,
            resume=resume,
            progress=bar,
            validated=True,
            note=lambda text: print(f"{PROG}: note: {text}", file=sys.stderr),
        )
    reused = f", {summary.reused} found done" if summary.reused else ""
    print(
        f"sweep: {summary.size} grid points ({summary.computed} computed{reused}) -> {where}",
        file=sys.stderr,
    )
    best = summary.best
    warning = singular_warning(sweep, best)
    if warning is not None:
        print(f"{PROG}: warning: {warning}", file=sys.stderr)
    if best.get("index") is None:
        return load(args), None
    values = ", ".join(f"{k} = {v}" for k, v in best["values"].items())
    print(f"choosing at grid point {best['index']} ({values})", file=sys.stderr)
    return sweep.problem(int(best["index"])), read_part(target)


#: The files of a choice in DIR (report.write_choice's names; a test keeps them in step).
CHOICE_FILES = (
    "nodes.csv",
    "best.json",
    "report.html",
    "region.png",
    "robot.png",
    "pareto.png",
    "maps.png",
)


def _remove_earlier_choice(target: Path) -> None:
    """Remove an earlier choice's files from DIR, whose sweep this run replaced: DIR holds
    one consistent set (this file's sweep, and no design), with one note line if any went."""
    removed = []
    for name in CHOICE_FILES:
        try:
            (target / name).unlink()
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise OutputError(f"{target / name}: cannot remove: {exc.strerror or exc}") from None
        removed.append(name)
    if removed:
        print(
            f"{PROG}: note: removed the earlier choice's {', '.join(removed)} from {target}",
            file=sys.stderr,
        )


def sweep_has_singular(target: Path) -> bool:
    """Whether the sweep's best.json in ``DIR/sweep`` passed over singular grid points."""
    import json

    try:
        return bool(json.loads((target / "sweep" / "best.json").read_text()).get("singular"))
    except (OSError, ValueError, AttributeError):
        return False


def warn_if_margin_is_the_rectangles(problem: Problem, choice: Any) -> None:
    """One line on stderr if the chosen design's margin is its distance to a cutting edge.

    Where the rectangle cuts the region (:func:`~gough_design.edges.cut_edges`)
    the region's boundary there is the rectangle's, not a constraint's: a
    margin measured to it depends on where ``[plane]`` was drawn.
    """
    from ..edges import cut_edges

    margin = float(choice.columns["margin"][choice.best])
    tol = 1e-9 * problem.plane.diagonal + 1e-9 * abs(margin)
    x0, y0, x1, y1 = problem.plane.bounds
    at = {f"R1 = {x0:g}": (0, x0), f"R1 = {x1:g}": (0, x1)}
    at.update({f"r1 = {y0:g}": (1, y0), f"r1 = {y1:g}": (1, y1)})
    for key, edges in cut_edges(problem, choice.regions).items():
        legs = [0] if key is None else [key - 1]
        for edge in edges:
            axis, value = at[edge]
            coords = choice.R1 if axis == 0 else choice.r1
            if any(abs(abs(coords[choice.best, leg] - value) - margin) <= tol for leg in legs):
                unit = f" {problem.units}" if problem.units else ""
                print(
                    f"{PROG}: warning: the chosen design's margin ({margin:.4g}{unit}) is its "
                    "distance "
                    f"to the rectangle's edge {edge}, which cuts the region: the choice "
                    "depends on [plane]; enlarge it",
                    file=sys.stderr,
                )
                return


#: The choose step's subcommands, in the order ``--help`` lists them.
COMMANDS: list[Command] = [
    Command("tightest", TIGHTEST_HELP, tightest_arguments, run_tightest),
    Command("choose", CHOOSE_HELP, choose_arguments, run_choose),
]
