"""plot --levels: one constraint's nested regions, their legend against regions computed here."""

from __future__ import annotations

import dataclasses

import pytest

from gough_design import LegLength, demo_problem
from gough_design.figures.levels import levels_figure


def test_levels_legend_says_when_a_bound_leaves_the_same_region() -> None:
    # The demo's platform centre stays at z >= 1 above the base joints' plane, so
    # every leg is at least 1 long: a leg-length minimum of 0.2 or of 0.5 does not
    # bind, the two levels are one region, and the tighter hides the looser one.
    p = demo_problem()
    p = dataclasses.replace(p, constraints=(*p.constraints, LegLength(min=0.2, max=50.0)))
    fig = levels_figure(p, 2, [0.2, 0.5], which="min", tolerance=1e-3)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == [
        "leg length in [0.5, 50] (the same region as at 0.2)",  # tightest first
        "leg length in [0.2, 50]",
    ]
    # Bounds that bind (the demo's speed limit) keep their plain labels.
    fig = levels_figure(demo_problem(), 1, [0.32, 0.36], tolerance=1e-3)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["leg velocity ≤ 0.32", "leg velocity ≤ 0.36"]


@pytest.mark.slow  # the brute-force reference: a few seconds
def test_each_level_is_the_region_at_its_bound_by_brute_force() -> None:
    # Each level's drawn patch holds the designs the brute-force reference finds
    # feasible at that bound (every other constraint as written), away from the
    # boundary by more than the drawing's tolerance; the legend names the bounds
    # tightest first.
    import numpy as np
    from matplotlib.path import Path

    from gough_design.testing import reference

    p = demo_problem()
    bounds = [0.3, 0.36]
    fig = levels_figure(p, 1, bounds, tolerance=1e-4)
    ax = fig.axes[0]
    patches = {a.get_gid(): a for a in ax.patches if str(a.get_gid()).startswith("level-")}
    assert sorted(patches) == ["level-0", "level-1"]
    # Loosest first: level-0 is 0.36, level-1 is 0.3 (drawn on top).
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = p.plane.bounds
    R1, r1 = rng.uniform(x0, x1, 400), rng.uniform(y0, y1, 400)
    for gid, bound in (("level-0", 0.36), ("level-1", 0.3)):
        (c,) = p.constraints
        at = dataclasses.replace(p, constraints=(dataclasses.replace(c, max=bound),))
        slack = reference.slack(at, None, R1, r1)
        path: Path = patches[gid].get_path()
        inside = path.contains_points(np.c_[R1, r1])
        clear = np.abs(slack) > 1e-3  # the boundary's neighbourhood is undecided here
        assert clear.sum() > 330
        np.testing.assert_array_equal(inside[clear], slack[clear] <= 0)
        assert inside.any() and not inside.all()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["leg velocity ≤ 0.3", "leg velocity ≤ 0.36"]
