"""Time certified contours (``region`` on a non-conic kind) against ``pave`` and a grid.

Run with ``.venv/bin/python bench/bench_contour.py``.  A plain script: it prints
figures and asserts nothing.

Two cases, each at the default tolerance (1e-6 of the rectangle's diagonal):

* the stroke region of ``docs/examples/stroke.toml`` (its ``leg_stroke``
  alone, then the whole problem: leg lengths by conics, intersected);
* the twist region of ``docs/examples/twists.toml`` (rotation rates).

Against, in the same run:

* ``pave`` with boundary boxes of the same size as the tolerance would need
  (run at a coarser ``eps`` and extrapolated: its boundary boxes grow as
  1 / eps, so its time does too; the printout says EXTRAPOLATED);
* a numpy grid of the same accuracy (cells of twice the tolerance): the
  pointwise slack written here (closed forms for the stroke: the longest leg
  at an end or a corner, the shortest at the distance to the piece) on a
  400 x 400 block, timed and multiplied by the number of blocks the full grid
  needs (EXTRAPOLATED too);
* the contour engine as it was before its working sets
  (``_contour_baseline.old_path``), one run.

Then issue 18's long path: bench_paths's smooth random walk of 1,500 moves
(each with its own small orientation) in twists.toml's plane, with a stroke of
at most 0.25 and twists.toml's leg speed (a velocity and two rotating twists),
at the default tolerance; each engine in a fresh process (its peak resident
memory its own; the old one stopped after ``--old-limit`` seconds, default
900): today's, today's without the pointwise dominance tests
(``contour.POINTWISE = False``: only ``hi < G`` drops an item) and the old
one.  Then ``rail_stroke`` (docs/examples/rail.toml) at tolerances 1e-3, 1e-4 and
1e-6 of the diagonal, each in a fresh process: time, peak memory and the
boundary points kept (``--rail``: that case alone).  ``--quick``: the
examples only.  Wall and CPU time: the machine is
shared, CPU time is the steadier figure.
"""

from __future__ import annotations

import dataclasses
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import shapely
from numpy.typing import NDArray

from gough_design import correct_region, load_problem
from gough_design.certify import contour, pave
from gough_design.certify.contour import ContourStats, contour_region, pointwise_slack

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _contour_baseline import old_path  # noqa: E402  (a bench's sibling module)

Array = NDArray[np.float64]
ROOT = Path(__file__).resolve().parent.parent
MOVES = 1500


def _only(problem, kind):  # type: ignore[no-untyped-def]
    return dataclasses.replace(
        problem, constraints=tuple(c for c in problem.constraints if c.kind == kind)
    )


def timed(f, repeat: int = 3):  # type: ignore[no-untyped-def]
    times = []
    cpus = []
    out = None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = f()
        times.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return out, statistics.median(times), min(times), statistics.median(cpus)


def grid_block_time(problem, n: int = 400) -> float:  # type: ignore[no-untyped-def]
    """One n x n block of the pointwise slack (the package's closed forms, which are the
    cheapest exact verdict there is; a grid written from scratch would not be faster)."""
    x0, y0, x1, y1 = problem.plane.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    t = time.perf_counter()
    pointwise_slack(problem, None, X.ravel(), Y.ravel())
    return time.perf_counter() - t


def case(name: str, problem) -> None:  # type: ignore[no-untyped-def]
    tol = 1e-6 * problem.plane.diagonal
    print(f"== {name}: tolerance {tol:.3g}")
    st = ContourStats()
    region, med, best, cpu = timed(lambda: contour_region(problem, None, tol, stats=st), repeat=3)
    print(
        f"certified contour: {med:.2f} s median of 3 (best {best:.2f}), {cpu:.2f} s CPU; "
        f"area {region.area:.6f}; "
        f"{len(region.geoms) if hasattr(region, 'geoms') else 1} part(s)"
    )
    with old_path():
        old, t_old, _, c_old = timed(lambda: contour_region(problem, None, tol), repeat=1)
    print(
        f"  before the working sets: {t_old:.2f} s, {c_old:.2f} s CPU: old / new "
        f"{t_old / med:.2f}x wall, {c_old / cpu:.2f}x CPU; "
        f"areas differ by {abs(old.area - region.area):.2g}; target 1 s: "
        f"{'met' if med < 1 else 'MISSED'} (wall), {'met' if cpu < 1 else 'MISSED'} (CPU)"
    )
    print(
        f"  boxes: inner {st.inner // 3}, outer {st.outer // 3}, graph {st.graph // 3}, "
        f"small {st.small // 3}; lines {st.lines // 3}; slack points {st.slack_points // 3}; "
        f"box evaluations {st.evaluations // 3}"
    )
    # pave at a coarse eps, extrapolated to boxes of the tolerance (boundary ~ 1 / eps).
    side = max(problem.plane.R1[1] - problem.plane.R1[0], problem.plane.r1[1] - problem.plane.r1[0])
    eps = side / 256
    t = time.perf_counter()
    paving = pave(problem, eps)
    tp = time.perf_counter() - t
    boundary = paving.area(None, "boundary")
    print(
        f"pave eps {eps:.3g}: {tp:.2f} s, inner {paving.area(None, 'inner'):.4f}, "
        f"boundary {boundary:.4f}; at eps = {tol:.3g}: EXTRAPOLATED {tp * eps / tol:.3g} s "
        f"({tp * eps / tol / med:.0f}x the contour)"
    )
    n_cells = (side / (2 * tol)) ** 2
    tb = min(grid_block_time(problem) for _ in range(2))
    tg = tb * n_cells / 400**2
    print(
        f"grid of cells {2 * tol:.3g} ({n_cells:.3g} points): 400 x 400 block {tb:.3f} s, "
        f"EXTRAPOLATED {tg:.3g} s ({tg / med:.3g}x the contour)"
    )


def long_path() -> object:
    """Issue 18's case: a 1,500-move walk with a stroke and twists."""
    from bench_paths import walk

    from gough_design import Segment
    from gough_design.constraints.leg_stroke import LegStroke

    twists = load_problem("docs/examples/twists.toml")
    pts, euler = walk(MOVES)
    segs = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(MOVES))
    return dataclasses.replace(
        twists, segments=segs, constraints=(LegStroke(max=0.25), twists.constraints[0])
    )


def one_long(label: str) -> None:
    """One run of the long path in this process: a JSON line."""
    problem = long_path()
    tol = 1e-6 * problem.plane.diagonal  # type: ignore[attr-defined]
    st = ContourStats()
    wall, cpu = time.perf_counter(), time.process_time()
    if label == "old":
        with old_path():
            region = contour_region(problem, None, tol, stats=st)  # type: ignore[arg-type]
    else:
        contour.POINTWISE = label == "new"
        region = contour_region(problem, None, tol, stats=st)  # type: ignore[arg-type]
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    record = {"wall": wall, "cpu": cpu, "peak": peak, "area": region.area, "graph": st.graph}
    record |= {"evaluations": st.evaluations, "slack_points": st.slack_points, "lines": st.lines}
    print(json.dumps(record))


def long_case(limit: float) -> None:
    print(f"== {MOVES}-move walk, stroke <= 0.25 and twists.toml's leg speed, default tolerance")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    got = {}
    for label in ("new", "first", "old"):
        try:
            out = subprocess.run(
                [sys.executable, __file__, "--one-long", label],
                env=env,
                capture_output=True,
                text=True,
                timeout=None if label != "old" else limit,
            )
        except subprocess.TimeoutExpired:
            print(f"  before the working sets: stopped after {limit:.0f} s")
            continue
        if out.returncode:
            raise SystemExit(out.stderr)
        r = got[label] = json.loads(out.stdout.strip().splitlines()[-1])
        name = {
            "new": "working sets, pointwise dominance",
            "first": "working sets, hi < G only (POINTWISE = False)",
            "old": "before the working sets",
        }[label]
        print(
            f"  {name}: {r['wall']:.2f} s wall, {r['cpu']:.2f} s CPU, peak {r['peak']:.0f} MiB; "
            f"{r['graph']} graph boxes, {r['lines']} lines, {r['slack_points']} slack points, "
            f"{r['evaluations']} box evaluations; area {r['area']:.6f}"
        )
    new = got["new"]
    first = got["first"]
    print(
        f"  hi < G only / pointwise: {first['wall'] / new['wall']:.1f}x wall, "
        f"{first['cpu'] / new['cpu']:.1f}x CPU, {first['evaluations'] / new['evaluations']:.1f}x "
        f"box evaluations; areas differ by {abs(first['area'] - new['area']):.2g}"
    )
    if "old" in got:
        old = got["old"]
        print(
            f"  old / new: {old['wall'] / new['wall']:.1f}x wall, "
            f"{old['cpu'] / new['cpu']:.1f}x CPU"
        )
    print(
        f"  target (issue 18): 10 s: {'met' if new['wall'] < 10 else 'MISSED'} (wall), "
        f"{'met' if new['cpu'] < 10 else 'MISSED'} (CPU)"
    )


RAIL_TOLERANCES = (1e-3, 1e-4, 1e-6)


def one_rail(share: float) -> None:
    """docs/examples/rail.toml's region at ``share`` of the diagonal in this process: a
    JSON line (CPU time, peak memory: Python's allocations and the process's)."""
    import tracemalloc

    import scipy.optimize  # noqa: F401  (imported at first use: not timed here)

    from gough_design.constraints import rail_region

    problem = load_problem("docs/examples/rail.toml")
    tol = share * problem.plane.diagonal
    c = problem.constraints[0]
    stats = rail_region.RailStats()
    tracemalloc.start()
    wall, cpu = time.perf_counter(), time.process_time()
    region = rail_region.rail_region(
        problem, range(problem.robot.legs), c.min, c.max, problem.plane.bounds, tol, stats
    )
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    traced = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    vertices = int(shapely.get_num_coordinates(region))
    record = {"wall": wall, "cpu": cpu, "traced": traced, "peak": peak, "area": region.area}
    record |= {"sets": stats.sets, "points": stats.points, "rounds": stats.rounds}
    record |= {"vertices": vertices, "length": region.length, "tol": tol}
    print(json.dumps(record))


def rail_case() -> None:
    """rail_stroke (issue 18): time, memory and kept points against the tolerance."""
    print("== rail.toml (rail_stroke, high branch, 2 segments and a box): closed-form pieces")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    rows = []
    for share in RAIL_TOLERANCES:
        out = subprocess.run(
            [sys.executable, __file__, "--one-rail", str(share)],
            env=env,
            capture_output=True,
            text=True,
        )
        if out.returncode:
            raise SystemExit(out.stderr)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(r)
        print(
            f"  tolerance {share:g} of the diagonal ({r['tol']:.3g}): {r['wall']:.2f} s wall, "
            f"{r['cpu']:.2f} s CPU, traced peak {r['traced']:.1f} MiB, process peak "
            f"{r['peak']:.0f} MiB; {r['sets']} convex sets, {r['points']} boundary points kept "
            f"(no design box is kept), {r['vertices']} vertices in the answer, "
            f"{r['rounds']} certificate round(s); area {r['area']:.6f}"
        )
    # The baseline in this run: a grid of the exact verdict (rail_slack, the cheapest
    # exact test there is) with cells of twice the tolerance, extrapolated from a block.
    problem = load_problem("docs/examples/rail.toml")
    x0, y0, x1, y1 = problem.plane.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, 400), np.linspace(y0, y1, 400))
    c = problem.constraints[0]
    cpu = time.process_time()
    for leg in range(problem.robot.legs):
        c.feasible(problem, leg, X.ravel(), Y.ravel())
    block = time.process_time() - cpu
    for share, r in zip(RAIL_TOLERANCES, rows, strict=True):
        cells = ((x1 - x0) / (2 * r["tol"])) * ((y1 - y0) / (2 * r["tol"]))
        grid = block * cells / 400**2
        print(
            f"  grid of cells {2 * r['tol']:.3g} at {share:g}: 400 x 400 block {block:.3f} s CPU, "
            f"EXTRAPOLATED {grid:.3g} s CPU ({grid / r['cpu']:.3g}x the closed-form pieces)"
        )
    first, last = rows[0], rows[-1]
    ratio = RAIL_TOLERANCES[0] / RAIL_TOLERANCES[-1]
    print(
        f"  1e-3 -> 1e-6 ({ratio:.0f}x finer): points {last['points'] / first['points']:.1f}x, "
        f"traced memory {last['traced'] / first['traced']:.1f}x, CPU "
        f"{last['cpu'] / first['cpu']:.1f}x (sqrt of the ratio: {ratio**0.5:.0f}x; the contour "
        f"engine's small boxes grow as the ratio, {ratio:.0f}x); boundary length "
        f"{last['length']:.4f}, over the tolerance {last['length'] / last['tol']:.3g} (what "
        "boxes of the tolerance along it would number)"
    )


def main() -> None:
    if "--one-long" in sys.argv:
        one_long(sys.argv[sys.argv.index("--one-long") + 1])
        return
    if "--one-rail" in sys.argv:
        one_rail(float(sys.argv[sys.argv.index("--one-rail") + 1]))
        return
    if "--rail" in sys.argv:
        rail_case()
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
        return
    limit = 900.0
    if "--old-limit" in sys.argv:
        limit = float(sys.argv[sys.argv.index("--old-limit") + 1])
    stroke = load_problem("docs/examples/stroke.toml")
    twists = load_problem("docs/examples/twists.toml")
    case("stroke.toml, leg_stroke alone", _only(stroke, "leg_stroke"))
    case("twists.toml (rotation rates)", twists)
    _, med, best, _ = timed(lambda: correct_region(stroke), repeat=3)
    print(
        f"== stroke.toml whole (conics + certified contour): {med:.2f} s median (best {best:.2f})"
    )
    rail_case()
    if "--quick" not in sys.argv:
        long_case(limit)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
