"""choose's nodes (:mod:`gough_design.choose.nodes`): inside the region, their count and margins."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from gough_design import (
    correct_region,
    demo_problem,
)
from gough_design.choose import choose, design_nodes, pareto_front
from gough_design.testing import problems as fixtures


def test_nodes_inside_and_margin_against_shapely() -> None:
    p = demo_problem()
    c = choose(p, nodes=300, objective="max:margin")
    region = correct_region(p)[None]
    pts = np.column_stack([c.R1[:, 0], c.r1[:, 0]])
    assert 200 <= len(pts) <= 400
    assert all(region.contains(shapely.Point(x, y)) for x, y in pts)
    expected = [region.boundary.distance(shapely.Point(x, y)) for x, y in pts]
    np.testing.assert_allclose(c.columns["margin"], expected, rtol=1e-12, atol=1e-15)
    assert c.best == int(np.argmax(expected))
    assert c.check["feasible"]


def test_design_nodes_and_pareto() -> None:
    ring = shapely.box(0, 0, 3, 3).difference(shapely.box(1, 1, 2, 2))
    pts = design_nodes(ring, 500)
    assert shapely.contains_xy(ring, pts[:, 0], pts[:, 1]).all()
    assert 400 <= len(pts) <= 650
    rng = np.random.default_rng(0)
    a, b = rng.random(200), rng.random(200)
    front = pareto_front(a, b)
    dominated = [(a < a[k]) & (b < b[k]) for k in front]
    assert not any(d.any() for d in dominated)
    others = np.setdiff1d(np.arange(200), front)
    assert all(((a[front] <= a[k]) & (b[front] <= b[k])).any() for k in others)


def test_per_leg_nodes_inside_every_legs_region() -> None:
    from gough_design.choose import nodes_table

    p = fixtures.per_leg_planes()
    c = choose(p, nodes=120, objective="max:margin")
    regions = correct_region(p)
    margin = np.full(len(c.R1), np.inf)
    for key, region in regions.items():
        leg = key - 1
        assert shapely.contains_xy(region, c.R1[:, leg], c.r1[:, leg]).all()
        d = [
            region.boundary.distance(shapely.Point(x, y))
            for x, y in zip(c.R1[:, leg], c.r1[:, leg], strict=True)
        ]
        margin = np.minimum(margin, d)
    np.testing.assert_allclose(c.columns["margin"], margin, rtol=1e-12)
    head, rows = nodes_table(c)
    legs = p.robot.legs
    assert head[: 2 * legs] == [f"{n}_{k}" for k in range(1, legs + 1) for n in ("R1", "r1")]
    assert [d["leg"] for d in c.design(c.best)] == list(range(1, legs + 1))
    assert c.check["feasible"]


@pytest.mark.slow
def test_node_count_as_asked_within_ten_percent() -> None:
    """The node count is within 10 % of the ask (``--nodes 2000``)."""
    region = correct_region(demo_problem())[None]
    shapes = {
        "demo": region,
        "disk": shapely.Point(0.3, 0.2).buffer(1.0),
        "L": shapely.box(0, 0, 2, 1).union(shapely.box(0, 0, 0.3, 3)),
    }
    for name, shape in shapes.items():
        for n in (50, 500, 2000):
            pts = design_nodes(shape, n)
            assert 0.9 * n <= len(pts) <= 1.1 * n, (name, n, len(pts))
            assert shapely.contains_xy(shape, pts[:, 0], pts[:, 1]).all()
    seen: list[tuple[float, str]] = []
    c = choose(demo_problem(), nodes=2000, progress=lambda share, text: seen.append((share, text)))
    assert 1800 <= len(c.R1) <= 2200
    shares = [s for s, _ in seen]
    assert shares == sorted(shares) and shares[-1] == 1.0
    assert any("sampled" in t for _, t in seen) and any("exact" in t for _, t in seen)
