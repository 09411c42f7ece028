"""The certified engine's commands: ``verify`` and ``pave``.

::

    gough-design verify PROBLEM --R1 X --r1 Y [--eps E] [--json]
    gough-design pave   PROBLEM --eps E -o paving.geojson [--all]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ..argtypes import positive_number
from ..errors import UsageError
from ..io.atomic import check_output_path, json_text
from ..io.fmt import number, pose
from ..io.table import Column, Table
from .shared import (
    Command,
    add_design_arguments,
    add_json_argument,
    add_output_argument,
    add_problem_argument,
    design,
    load,
    write_answer,
)

if TYPE_CHECKING:
    from ..certify.pave import Paving

__all__ = [
    "COMMANDS",
    "PAVE_HELP",
    "VERIFY_HELP",
    "pave_arguments",
    "pave_summary",
    "run_pave",
    "run_verify",
    "verify_arguments",
    "verify_table",
]

VERIFY_HELP = "certified enclosures of every constraint's worst value at one design"
PAVE_HELP = "pave the design plane with boxes proved correct, proved wrong or undecided"


# --- verify --------------------------------------------------------------------------


def verify_arguments(parser: argparse.ArgumentParser) -> None:
    """``PROBLEM --R1 X --r1 Y [--eps E] [--json]``."""
    add_problem_argument(parser)
    add_design_arguments(parser)
    parser.add_argument(
        "--eps",
        type=positive_number,
        metavar="E",
        help="largest width of each enclosure, in the quantity's unit (default: 1e-6 of the value)",
    )
    add_json_argument(parser)


def run_verify(args: argparse.Namespace) -> int:
    """Print the enclosures; exit 0 whatever the verdict (the answer says it)."""
    from ..certify.verify import verify  # at the call: the other commands never need it

    problem = load(args)
    R1, r1 = design(args, problem)
    answer: dict[str, Any] = dict(verify(problem, R1, r1, args.eps))
    if problem.units:
        answer["units"] = problem.units
    sys.stdout.write(json_text(answer) if args.json else verify_table(answer, problem.units))
    return 0


def _six(x: float) -> str:
    """A witness's numbers: six significant digits."""
    return number(x, 6)


def _witness(w: dict[str, Any]) -> str:
    where = pose(w["pose"], _six)
    euler = ", ".join(_six(v) for v in w.get("euler_deg", ()))
    motion = f", velocity {w['velocity']}" if "velocity" in w else ""
    motion += f", twist {w['twist']}" if "twist" in w else ""
    # A pair of legs (leg_clearance), one leg, or all of them (conditioning).
    if "legs" in w:
        who = f"legs {w['legs'][0]} and {w['legs'][1]}"
    else:
        who = f"leg {w['leg']}" if "leg" in w else "all legs"
    angles = f", euler ({euler}) deg" if euler else ""
    return f"{who}, {where}{angles}{motion}"


#: The ``verify`` table's columns.
VERIFY_KEYS = ("#", "kind", "verdict", "quantity", "lower", "upper", "width", "witness")
VERIFY_COLUMNS = tuple(Column(key, align="r" if key == "#" else "l") for key in VERIFY_KEYS)


def verify_table(answer: Mapping[str, Any], units: str = "") -> str:
    """The ``verify`` answer as a table: one row per enclosed quantity.

    ``units``: the problem's length unit, said after the design and below the table.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> from gough_design.certify.verify import verify
    >>> print(verify_table(verify(demo_problem(), 1.8, 0.3)), end="")  # doctest: +ELLIPSIS
    design R1 = 1.8, r1 = 0.3: feasible (proved)
      #  kind          verdict   quantity   lower ... upper ... width ... witness
      1  leg_velocity  feasible  max_speed  0.29969124... leg 2, segment 1, lambda 0, ...
    """
    d = answer["design"]
    verdict = answer["verdict"]
    words = {
        "feasible": "feasible (proved)",
        "infeasible": "NOT feasible (proved)",
        "undecided": "undecided within eps",
    }[verdict]
    u = f" {units}" if units else ""
    lines = [f"design R1 = {d['R1']}{u}, r1 = {d['r1']}{u}: {words}"]
    rows: list[tuple[str, ...]] = []
    records: list[tuple[Any, dict[str, Any]]] = list(enumerate(answer["constraints"], start=1))
    if "reachability" in answer:
        records.append(
            (
                "-",
                {
                    "kind": "reachability",
                    "verdict": answer["reachability"]["verdict"],
                    "min_discriminant": answer["reachability"],
                },
            )
        )
    for i, rec in records:
        label = str(i)  # on the record's first row only
        names = [k for k, v in rec.items() if isinstance(v, dict) and "witness" in v]
        if not names:
            rows.append(
                (label, rec["kind"], rec["verdict"], "-", "-", "-", "-", rec.get("reason", ""))
            )
        for name in names:
            q = rec[name]
            # A quantity's own verdict (a length's minimum and maximum each have
            # one); "-" for a quantity without a bound of its own.
            verdict = q.get("verdict", rec["verdict"] if len(names) == 1 else "-")
            width = number(q["width"], 2, infinite="unbounded")
            rows.append(
                (
                    label,
                    rec["kind"],
                    verdict,
                    name,
                    number(q["lower"], 10, infinite="-inf"),
                    number(q["upper"], 10, infinite="inf"),
                    width + ("" if q["converged"] else " (eps not reached)"),
                    _witness(q["witness"]),
                )
            )
            label = ""
    said = [f"lengths in {units}, speeds in {units}/s, angles in degrees"] if units else []
    table = Table(VERIFY_COLUMNS, [dict(zip(VERIFY_KEYS, r, strict=True)) for r in rows])
    return "\n".join([*lines, *table.text(), *said]) + "\n"


#: Finest ``pave --eps``, as a share of the rectangle's diagonal: memory is bounded
#: (boundary boxes of side eps along a boundary the diagonal's length: 10^6 of them).
FINEST_PAVING = 1e-6


# --- pave ----------------------------------------------------------------------------


def pave_arguments(parser: argparse.ArgumentParser) -> None:
    """``PROBLEM --eps E -o FILE [--all]``."""
    add_problem_argument(parser)
    parser.add_argument(
        "--eps",
        required=True,
        type=positive_number,
        metavar="E",
        help="largest side of a boundary box, in plane units",
    )
    add_output_argument(parser)
    parser.add_argument(
        "--all", action="store_true", help="also write the outer boxes (proved wrong)"
    )


def pave_summary(paving: Paving) -> str:
    """``"inner 1.99 (49.7 %), boundary 0.035, outer 1.98; 8123 boxes"``, per plane."""
    rectangle = paving.problem.plane.area
    square = f" {paving.problem.units}²" if paving.problem.units else ""
    parts = []
    for key in paving:
        inner = paving.area(key, "inner")
        text = (
            f"inner {number(inner)}{square} ({100 * inner / rectangle:.1f} %), "
            f"boundary {number(paving.area(key, 'boundary'))}{square}, "
            f"outer {number(paving.area(key, 'outer'))}{square}; "
            f"{len(paving[key])} boxes"
        )
        parts.append(text if key is None else f"leg {key}: {text}")
    return "; ".join(parts)


def run_pave(args: argparse.Namespace) -> int:
    """Compute the paving, then write it (atomically) and a summary on stderr."""
    from ..certify.pave import pave  # at the call: the other commands never need it

    if args.output != "-":
        check_output_path(args.output)
    problem = load(args)
    finest = FINEST_PAVING * problem.plane.diagonal
    if args.eps < finest:
        # A boundary as long as the diagonal takes diagonal / eps boxes: bounded first.
        raise UsageError(
            "--eps",
            f"{args.eps:g} would cut a boundary the length of the rectangle's diagonal into "
            f"{problem.plane.diagonal / args.eps:.3g} boxes; give at least {finest:.3g} "
            f"({FINEST_PAVING:g} of the diagonal)",
        )
    started = time.perf_counter()
    from ..progress import ProgressBar

    with ProgressBar("pave") as bar:
        paving = pave(problem, args.eps, progress=bar)
    elapsed = time.perf_counter() - started
    collection = paving.to_geojson(include_outer=args.all)
    summary = pave_summary(paving)  # before the answer is written: it may fail too
    where = write_answer(collection, args.output)
    written = "" if args.all else f" ({len(collection['features'])} written: outer ones with --all)"
    print(f"{summary}{written}; {elapsed:.2f} s -> {where}", file=sys.stderr)
    return 0


#: The certified engine's subcommands, in the order ``--help`` lists them.
COMMANDS: list[Command] = [
    Command(
        "verify",
        VERIFY_HELP,
        verify_arguments,
        run_verify,
        "Enclose every constraint's worst value at one design, by interval branch and "
        "bound (orientation ranges, twists and sliding robots included). Exits 0 whatever "
        "the verdict; the answer says it.",
    ),
    Command("pave", PAVE_HELP, pave_arguments, run_pave),
]
