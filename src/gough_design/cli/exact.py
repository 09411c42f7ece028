"""The exact engine's commands: ``region``, ``check``, ``plot`` and ``demo``.

::

    gough-design region PROBLEM -o region.geojson [--tolerance T]
                        [--workers N | --scheduler ADDRESS] [--moves M]
    gough-design check  PROBLEM --R1 X --r1 Y [--json]
    gough-design plot   PROBLEM -o figure.png [--conics] [--tolerance T]
    gough-design demo   [-o DIR]

``plot`` also draws a paving (``--paving``, written by ``pave``), nested
regions (``--levels``) and the workspace (``--workspace``): its options and
their figures are :mod:`gough_design.cli.plot`'s.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

# The engines (region, check, the demo) are imported by the command that runs
# them: every call imports this module (start-up, bench/bench_startup.py).
from ..errors import UsageError
from ..figures.save import figure_format, save_figure
from ..io.atomic import (
    atomic_write_bytes,
    check_output_path,
    ensure_directory,
    json_text,
    write_json,
)
from ..io.fmt import number, pose, significant
from ..io.geojson import region_feature_collection
from ..io.table import Column, Table
from . import plot
from .shared import (
    PROG,
    Command,
    add_design_arguments,
    add_json_argument,
    add_output_argument,
    add_problem_argument,
    add_tolerance_argument,
    add_units_argument,
    announcing,
    design,
    load,
    notes_up_front,
    region_notes,
    write_answer,
)

if TYPE_CHECKING:
    from pathlib import Path

    from ..answers import Pose
    from ..problem import Problem

__all__ = ["COMMANDS", "check_table", "runnable_command"]


# --- region -------------------------------------------------------------------------


def _region_arguments(parser: argparse.ArgumentParser) -> None:
    add_problem_argument(parser)
    add_output_argument(parser)
    add_tolerance_argument(parser)
    parser.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="split the workspace into chunks of --moves segments and compute their regions "
        "on a local dask cluster of N processes (the region is their intersection)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="as --workers, on a running dask scheduler (tcp://host:8786)",
    )
    parser.add_argument(
        "--moves",
        type=int,
        metavar="M",
        help="with --workers or --scheduler: segments per chunk (default 20000)",
    )


def _region(args: argparse.Namespace) -> int:
    from ..region import correct_region

    if args.output != "-":
        check_output_path(args.output)
    if args.moves is not None and not (args.workers or args.scheduler):
        raise UsageError("--moves", "only with --workers or --scheduler")
    if args.moves is not None and args.moves < 1:
        raise UsageError("--moves", "must be >= 1")
    problem = load(args)
    started = time.perf_counter()
    from ..progress import ProgressBar

    early = notes_up_front(problem, args.tolerance)
    with ProgressBar("region") as bar:
        if args.workers is not None or args.scheduler:
            regions = _region_in_chunks(problem, args, announcing(early, bar))
        else:
            regions = correct_region(problem, args.tolerance, progress=announcing(early, bar))
    elapsed = time.perf_counter() - started
    collection = region_feature_collection(regions, problem)
    # Everything that can fail runs before the answer is written.
    summary, notes = _areas(regions, problem), region_notes(problem, regions)
    where = write_answer(collection, args.output)
    print(f"{summary}; {elapsed:.2f} s -> {where}", file=sys.stderr)
    _print_notes([n for n in notes if n not in early])
    return 0


def _region_in_chunks(problem: Problem, args: argparse.Namespace, bar: Any) -> Any:
    """``region --workers/--scheduler``: the workspace's chunks on dask.distributed."""
    from ..split import MOVES, region_in_chunks
    from .sweep import cluster_client

    with cluster_client(args) as client:
        return region_in_chunks(
            problem, args.tolerance, moves=args.moves or MOVES, client=client, progress=bar
        )


def _print_notes(notes: list[str]) -> None:
    for line in notes:
        print(line, file=sys.stderr)


def _areas(regions: Mapping[int | None, Any], problem: Problem, units: str | None = None) -> str:
    """``"area 0.634 m² (15.8 % of the rectangle)"``, or per leg (units: default the problem's)."""
    rectangle = problem.plane.area
    units = units or problem.units
    square = f" {units}²" if units else ""
    if list(regions) == [None]:
        area = regions[None].area
        return f"area {significant(area)}{square} ({100 * area / rectangle:.1f} % of the rectangle)"
    areas = (f"leg {key} {significant(region.area)}{square}" for key, region in regions.items())
    return "areas " + ", ".join(areas)


# --- check --------------------------------------------------------------------------


def _check_arguments(parser: argparse.ArgumentParser) -> None:
    add_problem_argument(parser)
    add_design_arguments(parser)
    add_json_argument(parser)
    add_units_argument(parser)


def _check(args: argparse.Namespace) -> int:
    from ..evaluate import check

    problem = load(args)
    R1, r1 = design(args, problem)
    answer: dict[str, Any] = dict(check(problem, R1, r1))
    if args.units:
        answer["units"] = args.units
    text = check_table(answer, problem, args.units)
    sys.stdout.write(json_text(answer) if args.json else text)
    _warn_if_singular(problem, R1, r1)
    return 0


def _warn_if_singular(problem: Problem, R1: float | list[float], r1: float | list[float]) -> None:
    """A warning line where ``J`` of a six-legged design loses rank at a vertex of the
    workspace (a segment's end, a box's corner, at a fixed orientation) and no
    ``conditioning`` constraint says so in the table: the other kinds' verdicts hold
    there, but the robot is singular.  NumPy only (``check`` loads no other engine)."""
    from ..problem import RobotKind

    robot = problem.robot
    if (
        robot.legs != 6
        or robot.kind is not RobotKind.GOUGH
        or any(c.kind == "conditioning" for c in problem.constraints)
    ):
        return
    import numpy as np

    points, turns = [], []
    for seg in problem.segments:
        fixed = seg.euler_range_deg is None and seg.omega_deg_s is None
        if fixed and seg.orientation is None:
            points += [seg.start, seg.end]
            turns += [seg.rotation, seg.rotation]
    for box in problem.boxes:
        if box.euler_range_deg is None:
            lo, hi = box.lo, box.hi
            for k in range(8):
                points.append(np.where([(k >> i) & 1 for i in range(3)], hi, lo))
                turns.append(box.rotation)
    if not points:
        return
    PR = np.unique(np.concatenate([np.array(points), np.array(turns).reshape(-1, 9)], 1), axis=0)
    P, Rot = PR[:, :3], PR[:, 3:].reshape(-1, 3, 3)
    Rm = np.broadcast_to(np.asarray(R1, float), (6,))
    rm = np.broadcast_to(np.asarray(r1, float), (6,))
    A = Rm[:, None] * robot.base_dirs  # (6, 3)
    for a in range(0, len(P), 4096):  # in chunks: memory bounded on a long path
        CB = np.einsum("nij,lj->nli", Rot[a : a + 4096], robot.platform_dirs) * rm[None, :, None]
        AB = P[a : a + 4096, None, :] + CB - A[None]
        n = AB / np.linalg.norm(AB, axis=2, keepdims=True)
        J = np.concatenate([n, np.cross(CB, n) / max(float(np.max(rm)), 1e-300)], axis=2)
        J = np.where(np.isfinite(J), J, 0.0)
        # |det J| = prod sigma_k <= sigma_6 sigma_1^5 and sigma_1 <= ||J||_F: where
        # |det J| > 2e-8 ||J||_F^6, sigma_6 > 1e-8 sigma_1 (an SVD only for the others).
        frob = np.sqrt(np.sum(J * J, axis=(1, 2)))
        doubt = ~(np.abs(np.linalg.det(J)) > 2e-8 * frob**6)
        s = np.linalg.svd(J[doubt], compute_uv=False)
        if np.any(~(s[:, -1] > 1e-8 * s[:, 0])):
            print(
                f"{PROG}: warning: J loses rank at a vertex of the workspace for this design "
                '(a singular robot); a [[constraint]] kind = "conditioning" bounds how close '
                "to singular it may come",
                file=sys.stderr,
            )
            return


#: The ``check`` table's columns.
CHECK_COLUMNS = (
    Column("#", align="r"),
    Column("kind"),
    Column("ok"),
    Column("worst"),
    Column("leg"),
    Column("pose"),
)


def _pose(record: Pose | None) -> str:
    return pose(record, number)


def check_table(answer: Mapping[str, Any], problem: Problem, units: str | None = None) -> str:
    """The ``check`` answer as a short table: one row per constraint.

    The worst value, leg and pose of each record are the kind's own words
    (its ``row``), with the table's number (:func:`~gough_design.io.fmt.number`)
    and pose (:func:`~gough_design.io.fmt.pose`) formatters.  ``units``: the
    problem's length unit (default: its ``units`` key), said after the design
    and below the table.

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
    units = units or problem.units
    unit = f" {units}" if units else ""
    lines = [
        f"design R1 = {_values(design['R1'])}{unit}, r1 = {_values(design['r1'])}{unit}: {verdict}"
    ]
    rows = []
    for i, (row, constraint) in enumerate(
        zip(answer["constraints"], problem.constraints, strict=True), 1
    ):
        worst, leg, where = constraint.row(row, number, _pose)
        ok = "yes" if row["ok"] else "NO"
        rows.append(
            {"#": i, "kind": row["kind"], "ok": ok, "worst": worst, "leg": leg, "pose": where}
        )
    said = [f"lengths in {units}, speeds in {units}/s, angles in degrees"] if units else []
    return "\n".join([*lines, *Table(CHECK_COLUMNS, rows).text(), *said]) + "\n"


def _values(value: float | list[float]) -> str:
    """The design as given, every digit kept: it can be pasted back into --R1/--r1."""
    if isinstance(value, list):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(float(value))


# --- plot ---------------------------------------------------------------------------


def _plot(args: argparse.Namespace) -> int:
    from ..region import correct_region

    figure_format(args.output)  # an unknown suffix fails before any work
    check_output_path(args.output)
    problem = load(args)
    if args.paving:
        from ..io.geojson import read_paving

        paving = read_paving(args.paving, problem)
        save_figure(plot.region_figure(problem, None, paving=paving, units=args.units), args.output)
        count = sum(len(b) for b in paving.values())
        print(f"{count} boxes -> {args.output}", file=sys.stderr)
        return 0
    if args.workspace:
        fig, what = plot.workspace_figure(problem, args)
        save_figure(fig, args.output)
        print(f"{what} -> {args.output}", file=sys.stderr)
        return 0
    early = notes_up_front(problem, args.tolerance)
    if args.levels:
        fig, what = plot.levels_figure(problem, args.levels, args.tolerance, args.units, early)
        save_figure(fig, args.output)
        print(f"{what} -> {args.output}", file=sys.stderr)
        return 0
    started = time.perf_counter()
    from ..progress import ProgressBar

    with ProgressBar("region") as bar:
        regions = correct_region(problem, args.tolerance, progress=announcing(early, bar))
    fig = plot.region_figure(
        problem, regions, conics=args.conics, tolerance=args.tolerance, units=args.units
    )
    elapsed = time.perf_counter() - started
    summary, notes = _areas(regions, problem, args.units), region_notes(problem, regions)
    save_figure(fig, args.output)
    print(f"{summary}; {elapsed:.2f} s -> {args.output}", file=sys.stderr)
    _print_notes([n for n in notes if n not in early])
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
    from pathlib import Path

    from ..demo import DEMO_TOML, demo_problem
    from ..region import correct_region

    directory = Path(args.output)
    problem = demo_problem()
    started = time.perf_counter()
    regions = correct_region(problem)
    elapsed = time.perf_counter() - started  # the region alone, not the figure
    fig = plot.region_figure(problem, regions, conics=True)
    collection = region_feature_collection(regions, problem)
    # The same lines as `region` on demo.toml, computed before any file is written.
    summary, notes = _areas(regions, problem), region_notes(problem, regions)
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
    print(f"  region   {region_path}: {summary}, computed in {1e3 * elapsed:.0f} ms")
    print(f"  figure   {figure_path}")
    _print_notes(notes)
    region = regions[None]
    if not region.is_empty:
        point = region.representative_point()
        import shlex

        command = f"{runnable_command()} check {shlex.quote(str(toml_path))}"
        print(f"try: {command} --R1 {point.x:.3g} --r1 {point.y:.3g}")
    return 0


def runnable_command() -> str:
    """How to run ``gough-design`` from the current directory, as a shell command.

    ``gough-design`` itself when that name on ``PATH`` is this installation's
    script; else the script's path (``.venv/bin/gough-design`` after the quick
    start, which does not put it on ``PATH``); else ``python -m gough_design``.
    """
    import shlex
    import shutil  # here: only the demo needs it (start-up)
    from pathlib import Path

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


#: The exact engine's subcommands, in the order ``--help`` lists them.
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
        blas_threads=False,  # start-up: its sums are elementwise
    ),
    Command(
        "plot",
        "draw the correct region (and with --conics its curves) to .png, .svg or .pdf",
        plot.plot_arguments,
        _plot,
    ),
    Command(
        "demo",
        "solve the built-in example and write its problem file, region and figure",
        _demo_arguments,
        _demo,
    ),
]
