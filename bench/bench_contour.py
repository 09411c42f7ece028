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
  needs (EXTRAPOLATED too).
"""

from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np
from numpy.typing import NDArray

from gough_design import correct_region, load_problem
from gough_design.certify import pave
from gough_design.certify.contour import ContourStats, contour_region, pointwise_slack

Array = NDArray[np.float64]


def _only(problem, kind):  # type: ignore[no-untyped-def]
    return dataclasses.replace(
        problem, constraints=tuple(c for c in problem.constraints if c.kind == kind)
    )


def timed(f, repeat: int = 3):  # type: ignore[no-untyped-def]
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times), min(times)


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
    region, med, best = timed(lambda: contour_region(problem, None, tol, stats=st), repeat=3)
    print(
        f"certified contour: {med:.2f} s median of 3 (best {best:.2f}); area {region.area:.6f}; "
        f"{len(region.geoms) if hasattr(region, 'geoms') else 1} part(s)"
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


def main() -> None:
    stroke = load_problem("docs/examples/stroke.toml")
    twists = load_problem("docs/examples/twists.toml")
    case("stroke.toml, leg_stroke alone", _only(stroke, "leg_stroke"))
    case("twists.toml (rotation rates)", twists)
    _, med, best = timed(lambda: correct_region(stroke), repeat=3)
    print(
        f"== stroke.toml whole (conics + certified contour): {med:.2f} s median (best {best:.2f})"
    )


if __name__ == "__main__":
    main()
