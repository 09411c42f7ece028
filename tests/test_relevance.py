"""The filtered engine (relevance.py) against the whole-workspace engine and a brute-force grid.

The truth is never the code under test: a long path's region is compared
with a dense grid of exact pointwise worst cases written here from the
contract's formulas, and on random small problems the filtered region is
compared with the engine run on every piece (``region.plane_region``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

from gough_design import Box, LegLength, LegVelocity, Problem, Segment, correct_region, relevance
from gough_design.region import plane_region, resolve_tolerance
from gough_design.testing import problems as fx
from gough_design.testing.strategies import problems as random_problems

Array = NDArray[np.float64]


def smooth_walk(n: int, seed: int, step: float = 0.01) -> tuple[Array, Array]:
    """Points of a smooth random walk in a box, and a small orientation per segment."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-0.1, -0.1, 1.0]), np.array([0.1, 0.1, 1.1])
    p = (lo + hi) / 2
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    pts = [p]
    for _ in range(n):
        d = d + 0.3 * rng.normal(size=3)
        d /= np.linalg.norm(d)
        q = p + step * d
        d = np.where((q < lo) | (q > hi), -d, d)
        p = np.clip(p + step * d, lo, hi)
        pts.append(p)
    t = np.arange(n)
    euler = np.stack([3 * np.sin(t / 37), 2 * np.cos(t / 53), 5 * np.sin(t / 71)], axis=1)
    return np.array(pts), euler


# --- a brute-force worst case over segments, from the contract's formulas ---------------


def grid_verdict(problem: Problem, R1: Array, r1: Array) -> NDArray[np.bool_]:
    """Exact verdict at designs: every leg, segment, velocity, and the leg-length bounds.

    ``AB(lambda) = P0 + lambda d + r1 Rot v - R1 u``.  ``|AB.a| / |AB|`` is
    largest at an end or where its derivative's numerator ``c0 + c1 lambda``
    vanishes; ``|AB|`` is largest at an end and smallest at an end or at the
    foot of the perpendicular.
    """
    ok = np.ones(R1.shape, bool)
    for u, v in zip(problem.robot.base_dirs, problem.robot.platform_dirs, strict=True):
        for s in problem.segments:
            w = s.rotation @ v
            X0 = s.start[None] + r1[:, None] * w - R1[:, None] * u
            d = s.end - s.start
            lam = np.linspace(0, 1, 2)
            X = X0[:, None] + lam[None, :, None] * d
            norm = np.linalg.norm(X, axis=2)
            for c in problem.constraints:
                if isinstance(c, LegLength):
                    dd = d @ d
                    foot = np.clip(-(X0 @ d) / dd, 0, 1)
                    lmin = np.linalg.norm(X0 + foot[:, None] * d, axis=1)
                    if c.min is not None:
                        ok &= np.minimum(lmin, norm.min(axis=1)) >= c.min
                    if c.max is not None:
                        ok &= norm.max(axis=1) <= c.max
                elif isinstance(c, LegVelocity):
                    for V in c.velocities:
                        a = V / np.linalg.norm(V)
                        level = c.max[0] / np.linalg.norm(V)
                        worst = np.abs(X @ a / norm).max(axis=1)
                        x0a, x0d, x0x0 = X0 @ a, X0 @ d, np.einsum("ij,ij->i", X0, X0)
                        c0 = (d @ a) * x0x0 - x0a * x0d
                        c1 = (d @ a) * x0d - x0a * (d @ d)
                        with np.errstate(divide="ignore", invalid="ignore"):
                            ls = -c0 / c1
                        inside = (ls > 0) & (ls < 1)
                        Xs = X0 + np.where(inside, ls, 0)[:, None] * d
                        gs = np.abs(Xs @ a) / np.linalg.norm(Xs, axis=1)
                        worst = np.where(inside, np.maximum(worst, gs), worst)
                        ok &= worst <= level
    return ok


@pytest.mark.slow
def test_long_path_matches_a_brute_force_grid() -> None:
    n = 400
    pts, euler = smooth_walk(n, seed=3)
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    problem = dataclasses.replace(
        fx.demo(),
        segments=segments,
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4]]),
            LegLength(min=0.9, max=1.8),
        ),
    )
    region = correct_region(problem)[None]
    tol = resolve_tolerance(problem, None)
    assert not region.is_empty
    R1, r1 = cell_centres(problem, 200)
    assert_matches_grid(problem, region, R1, r1, grid_verdict(problem, R1, r1), tol)


def cell_centres(problem: Problem, m: int) -> tuple[Array, Array]:
    """The centres of an m x m grid of cells over the plane, flattened."""
    x0, y0, x1, y1 = problem.plane.bounds
    gx, gy = np.meshgrid(
        x0 + (np.arange(m) + 0.5) * (x1 - x0) / m, y0 + (np.arange(m) + 0.5) * (y1 - y0) / m
    )
    return gx.ravel(), gy.ravel()


def assert_matches_grid(
    problem: Problem, region: Any, R1: Array, r1: Array, truth: NDArray[np.bool_], tol: float
) -> None:
    """``region`` agrees with a grid of verdicts at cell centres (from :func:`cell_centres`)."""
    inside = shapely.contains_xy(region, R1, r1)
    differ = np.flatnonzero(truth != inside)
    # Every disagreement lies within the tolerance of the region's boundary.
    if len(differ):
        dist = shapely.distance(region.boundary, shapely.points(R1[differ], r1[differ]))
        assert dist.max() <= 5 * tol
    # Area: the grid's share of correct designs matches the region's.
    x0, y0, x1, y1 = problem.plane.bounds
    cell = (x1 - x0) * (y1 - y0) / len(R1)
    assert abs(truth.sum() * cell - region.area) <= 0.02 * region.area + 4 * math.sqrt(cell)


# --- filtered == unfiltered on random small problems ----------------------------------


@st.composite
def walk_problems(draw: st.DrawFn) -> Problem:
    """A random problem (robot, plane, constraints, maybe a box) on a short random walk.

    A *spike* (a short segment poking out of the walk, or a small box above
    it) often binds in a tiny part of the plane only.
    """
    kinds = draw(
        st.sampled_from(
            [
                ("leg_velocity",),
                ("leg_length",),
                ("joint_angle",),
                ("leg_velocity", "leg_length"),
                ("leg_velocity", "leg_length", "joint_angle"),
            ]
        )
    )
    base = draw(random_problems(kinds=kinds, boxes="some"))
    n = draw(st.integers(9, 14))
    pts, euler = smooth_walk(
        n, seed=draw(st.integers(0, 2**16)), step=draw(st.sampled_from([0.01, 0.04]))
    )
    segments = [Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)]
    spike = draw(st.sampled_from(["none", "segment", "box"]))
    size = draw(st.sampled_from([1e-4, 1e-3, 1e-2]))
    k = draw(st.integers(0, n))
    if spike == "segment":
        segments.append(Segment(pts[k], pts[k] + size * np.array([0.3, -0.2, 1.0]), euler[0]))
    boxes = list(base.boxes)
    if spike == "box":
        boxes.append(Box(pts[k] - size, pts[k] + size * np.array([1.0, 1.0, 3.0])))
    return dataclasses.replace(base, segments=tuple(segments) + base.segments, boxes=tuple(boxes))


def _same(a: shapely.Geometry, b: shapely.Geometry, tol: float) -> None:
    assert a.is_empty == b.is_empty
    if a.is_empty:
        return
    assert a.symmetric_difference(b).area <= 1e-9 + 1e3 * tol * tol + 50 * tol * a.length
    assert a.hausdorff_distance(b) <= 10 * tol


@given(walk_problems())
@pytest.mark.slow
def test_filtered_region_equals_the_engine_on_every_piece(problem: Problem) -> None:
    tol = resolve_tolerance(problem, 1e-5 * problem.plane.diagonal)
    for key in problem.plane_keys:
        whole = plane_region(problem, key, tol)
        filtered = relevance.filtered_region(problem, key, tol, plane_region)
        _same(filtered, whole, tol)


@pytest.mark.slow
def test_a_spike_binding_in_a_tiny_corner_is_kept() -> None:
    """A segment pokes just past a long walk's far corner: it binds only in a sliver."""
    n = 60
    pts, euler = smooth_walk(n, seed=5)
    corner = pts.max(axis=0) + 0.002
    near = pts[np.argmin(np.linalg.norm(pts - corner, axis=1))]
    segments = [Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)]
    segments.append(Segment(near, corner))
    problem = dataclasses.replace(
        fx.demo(), segments=tuple(segments), constraints=(LegLength(max=1.5),)
    )
    tol = resolve_tolerance(problem, None)
    whole = plane_region(problem, None, tol)
    without = plane_region(dataclasses.replace(problem, segments=tuple(segments[:-1])), None, tol)
    shrink = without.area - whole.area
    assert 1e-6 < shrink < 0.05 * whole.area  # the spike binds, in a small part
    _same(relevance.filtered_region(problem, None, tol, plane_region), whole, tol)


def test_small_workspaces_bypass_the_filter() -> None:
    problem = fx.demo()
    tol = resolve_tolerance(problem, None)
    calls: list[int] = []

    def engine(p: Problem, key: int | None, t: float) -> shapely.Geometry:
        calls.append(len(p.segments))
        return plane_region(p, key, t)

    relevance.region_of(problem, None, tol, engine)
    assert calls == [len(problem.segments)]


@pytest.mark.slow
def test_feasible_in_blocks_matches_the_brute_force_verdict(monkeypatch) -> None:
    """Face classification over many edges and points runs in blocks, with the same verdicts."""
    from gough_design.constraints import cosine as base
    from gough_design.region import feasible

    n = 120
    pts, euler = smooth_walk(n, seed=11)
    problem = dataclasses.replace(
        fx.demo(),
        segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)),
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(min=0.9, max=1.8)),
    )
    rng = np.random.default_rng(2)
    R1, r1 = rng.uniform(0, 2, 2000), rng.uniform(0, 2, 2000)
    monkeypatch.setattr(base, "_CHUNK", 1000)  # far fewer than 120 edges x 2000 points
    got = feasible(problem, range(problem.robot.legs), R1, r1)
    truth = grid_verdict(problem, R1, r1)
    assert 0 < truth.sum() < len(truth)
    np.testing.assert_array_equal(got, truth)


@pytest.mark.slow
def test_check_on_many_pieces_reports_what_the_whole_loop_reports(monkeypatch) -> None:
    """``check`` finds the worst pieces in blocks first; its answer is unchanged, numbers too."""
    from gough_design import JointAngle, check

    n = 80
    pts, euler = smooth_walk(n, seed=7)
    problem = dataclasses.replace(
        fx.demo(),
        segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)),
        boxes=(Box(pts[10] - 0.02, pts[10] + 0.02, [1.0, 2.0, 3.0]),),
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4], [0.01, 0.0, 0.0]]),
            LegLength(min=0.9, max=1.8),
            JointAngle("platform", [0.1, 0.0, 1.0], 40.0),
        ),
    )
    designs = [(1.8, 0.3), (1.2, 0.9), (0.4, 1.7), ([1.8, 1.7, 1.6, 1.5, 1.4, 1.3], 0.5)]
    fast = [check(problem, R1, r1) for R1, r1 in designs]
    monkeypatch.setattr(relevance, "SMALL", 10**9)
    whole = [check(problem, R1, r1) for R1, r1 in designs]
    assert fast == whole
    assert any(
        row["pose"].get("segment", 0) > 1 for a in fast for row in a["constraints"] if "pose" in row
    )


def walk_150() -> Problem:
    """A 150-segment walk with the demo's robot, one velocity and leg lengths."""
    pts, euler = smooth_walk(150, seed=5)
    return dataclasses.replace(
        fx.demo(),
        segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(150)),
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(min=0.9, max=1.8)),
    )


@pytest.mark.slow
def test_one_designs_worst_pieces_give_the_whole_verdict() -> None:
    """``at_design``: the pointwise verdict on the design's worst pieces is the brute force's."""
    from gough_design.region import feasible

    n = 150
    problem = walk_150()
    rng = np.random.default_rng(8)
    R1, r1 = rng.uniform(0, 2, 300), rng.uniform(0, 2, 300)
    truth = grid_verdict(problem, R1, r1)
    assert 20 < truth.sum() < 280
    legs = range(problem.robot.legs)
    for x, y, want in zip(R1, r1, truth, strict=True):
        seen = relevance.at_design(problem, np.full(6, x), np.full(6, y))
        assert len(seen.segments) < n
        assert feasible(seen, legs, np.array([x]), np.array([y]))[0] == want


@pytest.mark.slow
def test_the_rectangle_cut_warning_on_a_long_path() -> None:
    """A long path's region cut by the rectangle is named; inside a larger one it is not."""
    from gough_design.edges import rectangle_cuts
    from gough_design.problem import DesignPlane

    whole = dataclasses.replace(walk_150(), plane=DesignPlane((-3.0, 3.0), (-3.0, 3.0)))
    region = correct_region(whole)[None]
    x0, y0, x1, y1 = region.bounds
    assert -3 < x0 and -3 < y0 and x1 < 3 and y1 < 3  # the lengths bound it inside
    assert rectangle_cuts(whole, {None: region}) == []
    # Designs just beyond an edge through the region's middle are correct (brute force).
    mid = region.representative_point()
    assert grid_verdict(whole, np.array([mid.x + 1e-3]), np.array([mid.y]))[0]
    cut = dataclasses.replace(whole, plane=DesignPlane((-3.0, mid.x), (-3.0, 3.0)))
    assert rectangle_cuts(cut, correct_region(cut)) == [None]


# --- the first engine run drawn coarse -----------------------------------------------------


def _engine_spy(calls: list[tuple[float, int]]) -> Any:
    """``plane_region``, recording each run's tolerance and number of segments."""

    def engine(p: Problem, key: int | None, t: float) -> shapely.Geometry:
        calls.append((t, len(p.segments)))
        return plane_region(p, key, t)

    return engine


@pytest.mark.slow
def test_the_first_run_is_drawn_coarse_and_the_answer_at_the_tolerance() -> None:
    """The run after the first pass bounds the next pass only; the answer is drawn fine."""
    n = 60
    pts, euler = smooth_walk(n, seed=1)
    problem = dataclasses.replace(
        fx.demo(),
        segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)),
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(min=0.9, max=1.8)),
    )
    tol = resolve_tolerance(problem, None)
    calls: list[tuple[float, int]] = []
    filtered = relevance.filtered_region(problem, None, tol, _engine_spy(calls))
    x0, y0, x1, y1 = problem.plane.bounds
    assert len(calls) >= 2
    assert calls[0][0] == min(10 * tol, 1e-3 * min(x1 - x0, y1 - y0)) > tol
    assert all(t == tol for t, _ in calls[1:])
    # The truth: the engine on every piece, and a grid of exact pointwise verdicts.
    _same(filtered, plane_region(problem, None, tol), tol)
    R1, r1 = cell_centres(problem, 100)
    assert_matches_grid(problem, filtered, R1, r1, grid_verdict(problem, R1, r1), tol)


@pytest.mark.slow
def test_a_pass_that_adds_nothing_after_the_coarse_run_draws_the_answer_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """One long segment and 24 pieces of its middle half: only it binds, found in the first pass.

    Every pose of a sub-segment is a pose of the long one (same orientation),
    and a leg's length is convex along a segment, so the sub-segments' longest
    legs are strictly shorter: the second pass proves them all, adds nothing,
    and the answer, the long segment's region, is drawn again at the tolerance.
    """
    a, b = np.array([-0.1, -0.05, 1.0]), np.array([0.12, 0.08, 1.1])
    rng = np.random.default_rng(4)
    segments = [Segment(a, b)]
    for _ in range(24):
        s, e = np.sort(rng.uniform(0.25, 0.75, 2))
        segments.append(Segment(a + s * (b - a), a + e * (b - a)))
    problem = dataclasses.replace(
        fx.demo(), segments=tuple(segments), constraints=(LegLength(max=1.3),)
    )
    tol = resolve_tolerance(problem, None)
    calls: list[tuple[float, int]] = []
    sets: list[dict[int, list[int]]] = []
    restricted = relevance.restricted

    def spy(p: Problem, working: dict[int, Any]) -> Problem:
        sets.append({leg: list(w) for leg, w in working.items()})
        return restricted(p, working)

    monkeypatch.setattr(relevance, "restricted", spy)
    filtered = relevance.filtered_region(problem, None, tol, _engine_spy(calls))
    assert [t for t, _ in calls] == [calls[0][0], tol] and calls[0][0] > tol
    assert len(sets) == 2 and sets[0] == sets[1]  # the same working sets, drawn twice
    assert all(0 in w for w in sets[0].values())  # the long segment, for every leg
    alone = dataclasses.replace(problem, segments=(segments[0],))
    _same(filtered, plane_region(alone, None, tol), tol)
    R1, r1 = cell_centres(problem, 60)
    assert_matches_grid(problem, filtered, R1, r1, grid_verdict(problem, R1, r1), tol)


def test_an_empty_coarse_run_is_drawn_again_at_the_tolerance() -> None:
    """A coarse run leaves out parts thinner than its tolerance: empty, it is drawn again."""
    n = 30
    pts, euler = smooth_walk(n, seed=2)
    problem = dataclasses.replace(
        fx.demo(),
        segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)),
        constraints=(LegLength(min=0.9, max=1.8),),
    )
    tol = resolve_tolerance(problem, None)
    calls: list[tuple[float, int]] = []

    def engine(p: Problem, key: int | None, t: float) -> shapely.Geometry:
        calls.append((t, len(p.segments)))
        return shapely.MultiPolygon() if t > tol else plane_region(p, key, t)

    filtered = relevance.filtered_region(problem, None, tol, engine)
    assert calls[0][0] > tol and calls[1] == (tol, calls[0][1])
    _same(filtered, plane_region(problem, None, tol), tol)


@pytest.mark.slow
def test_a_part_the_coarse_run_left_out_is_proved_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """The coarse run drops thin parts; where the fine one draws outside its cover, all is tested.

    Here the coarse run loses the half of its region right of its middle (as
    if it were a thin part): the pass after it proves nothing there, so the
    next pass must test every piece on the fine region.
    """
    n = 60
    pts, euler = smooth_walk(n, seed=2)
    problem = dataclasses.replace(
        fx.demo(),
        segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n)),
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(min=0.9, max=1.8)),
    )
    tol = resolve_tolerance(problem, None)
    events: list[tuple[str, int]] = []

    def engine(p: Problem, key: int | None, t: float) -> shapely.Geometry:
        events.append(("engine", int(t > tol)))
        got = plane_region(p, key, t)
        if t > tol:
            x0, y0, x1, y1 = got.bounds
            got = got.intersection(shapely.box(x0, y0, (x0 + x1) / 2, y1))
        return got

    prove = relevance._prove

    def spy(*args: Any, **kwargs: Any) -> Any:
        events.append(("prove", len(args[5])))
        return prove(*args, **kwargs)

    monkeypatch.setattr(relevance, "_prove", spy)
    filtered = relevance.filtered_region(problem, None, tol, engine)
    runs = [k for k, e in enumerate(events) if e[0] == "engine"]
    assert events[runs[0]] == ("engine", 1) and len(runs) >= 2
    # After the first fine run, a pass tests (nearly) every piece again.
    after = [size for kind, size in events[runs[1] :] if kind == "prove"]
    assert after and max(after) > n // 2
    _same(filtered, plane_region(problem, None, tol), tol)
