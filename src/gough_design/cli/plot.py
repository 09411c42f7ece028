"""``plot``'s figures from the command line: its options, checked, and the figure each draws.

::

    gough-design plot PROBLEM -o FILE [--conics] [--tolerance T] [--units NAME]
                      [--paving FILE | --levels K:B1,B2,... | --workspace [--R1 X --r1 Y]]

The figures themselves are :mod:`gough_design.figures`'s; here a bad option
value becomes a :class:`~gough_design.errors.UsageError` naming the option.
``plot`` itself (the region, the files, the summary line) is
:mod:`gough_design.cli.exact`'s; a paving file is read by
:func:`gough_design.io.geojson.read_paving`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..argtypes import numbers
from ..errors import ArgumentError, ProblemError, UsageError
from .shared import (
    add_output_argument,
    add_problem_argument,
    add_tolerance_argument,
    design_value,
    headless,
    option_text,
)

if TYPE_CHECKING:
    from ..problem import Problem

__all__ = [
    "levels_figure",
    "parse_levels",
    "plot_arguments",
    "region_figure",
    "workspace_figure",
]


def plot_arguments(parser: argparse.ArgumentParser) -> None:
    """``PROBLEM -o FILE`` and every figure option of ``plot``."""
    add_problem_argument(parser)
    add_output_argument(parser, help="figure file: .png, .svg or .pdf")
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


def region_figure(
    problem: Problem, regions: Mapping[int | None, Any] | None, **options: Any
) -> Any:
    """The region figure (``plot``, ``plot --paving``, ``demo``), drawn headless."""
    headless()
    from ..figures.region import figure

    return figure(problem, regions=regions, **options)


def parse_levels(text: str, problem: Problem) -> tuple[int, str, list[float]]:
    """``"K:b1,b2"`` or ``"K:min:b1,b2"`` -> (K, which, bounds)."""
    parts = text.split(":")
    try:
        k = int(parts[0])
        which = parts[1] if len(parts) == 3 else ""
        bounds = [float(b) for b in parts[-1].split(",")]
    except (ValueError, IndexError):
        raise UsageError("--levels", f"expected K:b1,b2,... got {text!r}") from None
    if len(parts) not in (2, 3) or which not in ("", "min", "max"):
        raise UsageError("--levels", f"expected K:b1,b2,... or K:min:b1,... got {text!r}")
    if not all(math.isfinite(b) for b in bounds):
        raise UsageError("--levels", f"NaN or infinite bound in {text!r}")
    if not 1 <= k <= len(problem.constraints):
        raise UsageError(
            "--levels", f"no constraint {k}; the problem has {len(problem.constraints)}"
        )
    return k, which, bounds


def levels_figure(
    problem: Problem,
    spec: str,
    tolerance: float | None,
    units: str | None = None,
    notes: Sequence[str] = (),
) -> tuple[Any, str]:
    """The figure of ``plot --levels`` and a one-line summary; ``notes`` go to standard
    error once ``spec`` is read (a bad one stays a one-line error)."""
    headless()
    from ..figures.levels import levels_figure as draw

    k, which, bounds = parse_levels(spec, problem)
    for line in notes:
        print(line, file=sys.stderr, flush=True)
    try:
        fig = draw(problem, k, bounds, which=which or None, tolerance=tolerance, units=units)
    except ArgumentError as exc:
        if exc.field == "bound":  # a bound the kind lacks: the level that asked for it
            raise UsageError("--levels", f"{k}:{which}: {exc.detail}") from None
        raise UsageError("--levels", option_text(exc)) from None
    except ProblemError as exc:
        raise UsageError("--levels", f"{exc.key}: {exc.message}") from None
    return fig, f"constraint {k} at {len(bounds)} bounds"


def workspace_figure(problem: Problem, args: argparse.Namespace) -> tuple[Any, str]:
    """The figure of ``plot --workspace`` and a one-line summary; option errors name the option."""
    headless()
    from ..figures.workspace import workspace_figure as draw

    if (args.R1 is None) != (args.r1 is None):
        raise UsageError(
            "--R1" if args.R1 is None else "--r1", "give both --R1 and --r1, or neither"
        )
    design: list[Any] = []
    for option, values in (("--R1", args.R1), ("--r1", args.r1)):
        if values is None:
            design.append(None)
            continue
        value = design_value(values, problem, option)
        x0, y0, x1, y1 = problem.plane.bounds
        lo, hi = (x0, x1) if option == "--R1" else (y0, y1)
        bad = [v for v in values if not (lo <= v <= hi)]
        if bad:
            raise UsageError(option, f"{bad[0]:g} is outside the design rectangle [{lo:g}, {hi:g}]")
        design.append(value)
    if args.pose is not None and not 1 <= args.pose <= len(problem.segments):
        raise UsageError(
            "--pose", f"no segment {args.pose}; the problem has {len(problem.segments)}"
        )
    from ..progress import ProgressBar

    with ProgressBar("region") as bar:  # the default design is inside the region
        fig = draw(problem, design[0], design[1], pose=args.pose, units=args.units, progress=bar)
    n = len(problem.segments) + len(problem.boxes)
    return fig, f"workspace: {n} pieces"
