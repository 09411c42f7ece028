"""The ``verify`` and ``pave`` subcommands (registered in :mod:`gough_design.cli`).

::

    gough-design verify PROBLEM --R1 X --r1 Y [--eps E] [--json]
    gough-design pave   PROBLEM --eps E -o paving.geojson [--all]

The shared command-line pieces come from :mod:`gough_design.cli`, imported
when a command runs (the CLI imports this module to register the commands).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from ..argtypes import positive_number
from ..output import check_output_path, json_text
from .pave import Paving, pave
from .progress import ProgressBar
from .verify import verify

__all__ = [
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
    from ..cli import add_design_arguments, add_problem_argument

    add_problem_argument(parser)
    add_design_arguments(parser)
    parser.add_argument(
        "--eps",
        type=positive_number,
        metavar="E",
        help="largest width of each enclosure, in the quantity's unit (default: 1e-6 of the value)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print the answer as JSON instead of a table"
    )


def run_verify(args: argparse.Namespace) -> int:
    """Print the enclosures; exit 0 whatever the verdict (the answer says it)."""
    from ..cli import design, load

    problem = load(args)
    R1, r1 = design(args, problem)
    answer = verify(problem, R1, r1, args.eps)
    sys.stdout.write(json_text(answer) if args.json else verify_table(answer))
    return 0


def _g(x: float | None, infinite: str) -> str:
    """An end of an enclosure; ``None`` is an infinite end (``infinite``: its sign)."""
    return infinite if x is None else f"{x:.10g}"


def _witness(w: dict[str, Any]) -> str:
    pose = w["pose"]
    name = f" ({pose['name']})" if pose.get("name") is not None else ""
    where = (
        f"segment {pose['segment']}{name}, lambda {pose['lambda']:.6g}"
        if "segment" in pose
        else "box {} at ({})".format(pose["box"], ", ".join(f"{v:.6g}" for v in pose["point"]))
    )
    euler = ", ".join(f"{v:.6g}" for v in w["euler_deg"])
    motion = f", velocity {w['velocity']}" if "velocity" in w else ""
    motion += f", twist {w['twist']}" if "twist" in w else ""
    return f"leg {w['leg']}, {where}, euler ({euler}) deg{motion}"


def verify_table(answer: dict[str, Any]) -> str:
    """The ``verify`` answer as a table: one row per enclosed quantity.

    Examples
    --------
    >>> from gough_design import demo_problem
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
    lines = [f"design R1 = {d['R1']}, r1 = {d['r1']}: {words}"]
    rows = [("#", "kind", "verdict", "quantity", "lower", "upper", "width", "witness")]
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
        names = [k for k, v in rec.items() if isinstance(v, dict) and "witness" in v]
        if not names:
            rows.append(
                (str(i), rec["kind"], rec["verdict"], "-", "-", "-", "-", rec.get("reason", ""))
            )
        for name in names:
            q = rec[name]
            # A quantity's own verdict (a length's minimum and maximum each have
            # one); "-" for a quantity without a bound of its own.
            verdict = q.get("verdict", rec["verdict"] if len(names) == 1 else "-")
            width = "unbounded" if q["width"] is None else f"{q['width']:.2g}"
            rows.append(
                (
                    str(i),
                    rec["kind"],
                    verdict,
                    name,
                    _g(q["lower"], "-inf"),
                    _g(q["upper"], "inf"),
                    width + ("" if q["converged"] else " (eps not reached)"),
                    _witness(q["witness"]),
                )
            )
            i = ""  # type: ignore[assignment]
    widths = [max(len(r[j]) for r in rows) for j in range(len(rows[0]))]
    for r in rows:
        cells = [r[0].rjust(widths[0])] + [
            c.ljust(w) for c, w in zip(r[1:], widths[1:], strict=True)
        ]
        lines.append(("  " + "  ".join(cells)).rstrip())
    return "\n".join(lines) + "\n"


# --- pave ----------------------------------------------------------------------------


def pave_arguments(parser: argparse.ArgumentParser) -> None:
    """``PROBLEM --eps E -o FILE [--all]``."""
    from ..cli import add_problem_argument

    add_problem_argument(parser)
    parser.add_argument(
        "--eps",
        required=True,
        type=positive_number,
        metavar="E",
        help="largest side of a boundary box, in plane units",
    )
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="FILE",
        help="GeoJSON file to write ('-': standard output)",
    )
    parser.add_argument(
        "--all", action="store_true", help="also write the outer boxes (proved wrong)"
    )


def pave_summary(paving: Paving) -> str:
    """``"inner 1.99 (49.7 %), boundary 0.035, outer 1.98; 8123 boxes"``, per plane."""
    rectangle = paving.problem.plane.area
    parts = []
    for key in paving:
        inner = paving.area(key, "inner")
        text = (
            f"inner {inner:.4g} ({100 * inner / rectangle:.1f} %), "
            f"boundary {paving.area(key, 'boundary'):.4g}, outer {paving.area(key, 'outer'):.4g}; "
            f"{len(paving[key])} boxes"
        )
        parts.append(text if key is None else f"leg {key}: {text}")
    return "; ".join(parts)


def run_pave(args: argparse.Namespace) -> int:
    """Compute the paving, then write it (atomically) and a summary on stderr."""
    from ..cli import load, write_answer

    if args.output != "-":
        check_output_path(args.output)
    problem = load(args)
    started = time.perf_counter()
    with ProgressBar("pave") as bar:
        paving = pave(problem, args.eps, progress=bar)
    elapsed = time.perf_counter() - started
    where = write_answer(paving.to_geojson(include_outer=args.all), args.output)
    print(f"{pave_summary(paving)}; {elapsed:.2f} s -> {where}", file=sys.stderr)
    return 0
