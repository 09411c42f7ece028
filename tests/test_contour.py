"""Certified contours (``certify/contour.py``) against brute force written here.

The truth: the stroke and the twist leg speed computed in this file from the
contract's formulas alone (``AB = OC + Rot r1 v - R1 u``), with elementary
facts, never the engine's code:

* a leg's length is convex along a segment and over a box, so its maximum is
  at an end or a corner; its minimum is the distance from ``A' = R1 u - r1 w``
  to the segment (or the box), the foot of the perpendicular clamped;
* under a twist ``(v, omega)`` with a fixed orientation, B moves at
  ``V' = v + omega x r1 w`` whatever C's position: the leg speed
  ``AB(lambda) . V' / |AB(lambda)|`` is sampled at 101 values of lambda and
  the best refined by golden-section search.

The answer is judged on a grid (every point of the grid where the answer and
the truth disagree must lie within a few tolerances of the truth's boundary)
and on its own boundary (a disk of radius of the tolerance about every vertex
inside the rectangle holds designs of both verdicts).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import correct_region, load_problem
from gough_design.certify.contour import contour_region
from gough_design.constraints.leg_length import LegLength
from gough_design.constraints.leg_stroke import LegStroke
from gough_design.problem import DesignPlane, Problem, Robot, Segment

Array = NDArray[np.float64]
EXAMPLES = "docs/examples/"


# --- the truth ---------------------------------------------------------------------


def _dirs(problem: Problem, leg: int, euler: Array, seq: str) -> tuple[Array, Array]:
    u = np.asarray(problem.robot.base_dirs[leg], float)
    v = np.asarray(problem.robot.platform_dirs[leg], float)
    rot = Rotation.from_euler(seq, euler, degrees=True).as_matrix()
    return u / np.linalg.norm(u), rot @ (v / np.linalg.norm(v))


def _segment_lengths(P0: Array, P1: Array, Ap: Array) -> tuple[Array, Array]:
    """Shortest and longest |P - A'| for P on [P0, P1], per row of ``Ap`` (N, 3)."""
    d = P1 - P0
    X0 = P0 - Ap
    t = np.clip(-(X0 @ d) / (d @ d), 0.0, 1.0) if d @ d > 0 else np.zeros(len(Ap))
    near = np.linalg.norm(X0 + t[:, None] * d, axis=1)
    far = np.maximum(np.linalg.norm(X0, axis=1), np.linalg.norm(P1 - Ap, axis=1))
    return near, far


def _box_lengths(lo: Array, hi: Array, Ap: Array) -> tuple[Array, Array]:
    near = np.linalg.norm(np.clip(Ap, lo, hi) - Ap, axis=1)
    corners = np.array([[(lo, hi)[(k >> j) & 1][j] for j in range(3)] for k in range(8)])
    far = np.max(np.linalg.norm(corners[:, None, :] - Ap[None], axis=2), axis=0)
    return near, far


def _leg_lengths(problem: Problem, leg: int, R1: Array, r1: Array) -> tuple[Array, Array]:
    """Shortest and longest length of ``leg`` over the workspace (closed forms above)."""
    near = np.full(R1.shape, np.inf)
    far = np.full(R1.shape, -np.inf)
    for s in problem.segments:
        u, w = _dirs(problem, leg, s.euler_deg, s.euler_seq)
        Ap = R1[:, None] * u - r1[:, None] * w
        n, f = _segment_lengths(np.asarray(s.start), np.asarray(s.end), Ap)
        near, far = np.minimum(near, n), np.maximum(far, f)
    for b in problem.boxes:
        u, w = _dirs(problem, leg, b.euler_deg, b.euler_seq)
        Ap = R1[:, None] * u - r1[:, None] * w
        n, f = _box_lengths(np.asarray(b.lo), np.asarray(b.hi), Ap)
        near, far = np.minimum(near, n), np.maximum(far, f)
    return near, far


def true_stroke_slack(problem: Problem, R1: Array, r1: Array) -> Array:
    """max over legs and stroke constraints of (longest - shortest - bound)."""
    out = np.full(R1.shape, -np.inf)
    for c in problem.constraints:
        if c.kind != "leg_stroke":
            continue
        for leg in range(problem.robot.legs):
            near, far = _leg_lengths(problem, leg, R1, r1)
            m = np.atleast_1d(c.max)
            bound = float(m[leg] if m.size > 1 else m[0])
            out = np.maximum(out, far - near - bound)
    return out


def true_length_slack(problem: Problem, R1: Array, r1: Array) -> Array:
    """max over legs of the leg-length constraints' violation (closed forms above)."""
    out = np.full(R1.shape, -np.inf)
    for c in problem.constraints:
        if c.kind != "leg_length":
            continue
        for leg in range(problem.robot.legs):
            near, far = _leg_lengths(problem, leg, R1, r1)
            if c.max is not None:
                out = np.maximum(out, far - c.max)
            if c.min is not None:
                out = np.maximum(out, c.min - near)
    return out


def _golden_max(f, a: Array, b: Array, steps: int = 45) -> Array:  # type: ignore[no-untyped-def]
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = f(x1), f(x2)
    for _ in range(steps):
        left = f1 > f2
        b = np.where(left, x2, b)
        a = np.where(left, a, x1)
        x1n = np.where(left, b - g * (b - a), x2)
        x2n = np.where(left, x1, a + g * (b - a))
        f1n = np.where(left, f(x1n), f2)
        f2n = np.where(left, f1, f(x2n))
        x1, x2, f1, f2 = x1n, x2n, f1n, f2n
    return np.maximum(f1, f2)


def true_twist_slack(problem: Problem, R1: Array, r1: Array) -> Array:
    """Largest |leg speed| over segments (fixed orientation) and twists, minus the bound.

    Translations (``velocities``) count too, as twists without omega.
    """
    out = np.full(R1.shape, -np.inf)
    lam = np.linspace(0.0, 1.0, 101)
    for c in problem.constraints:
        if c.kind != "leg_velocity":
            continue
        motions = [np.concatenate([v, np.zeros(3)]) for v in c.velocities] + list(c.twists)
        for leg in range(problem.robot.legs):
            m = np.atleast_1d(c.max)
            bound = float(m[leg] if m.size > 1 else m[0])
            for s in problem.segments:
                u, w = _dirs(problem, leg, s.euler_deg, s.euler_seq)
                P0, d = np.asarray(s.start, float), np.asarray(s.end, float) - s.start
                X0 = P0[None] - (R1[:, None] * u - r1[:, None] * w)  # (N, 3)
                for tw in motions:
                    Vp = tw[:3][None] + r1[:, None] * np.cross(np.radians(tw[3:]), w)[None]

                    def speed(lm: Array, X0: Array = X0, Vp: Array = Vp, d: Array = d) -> Array:
                        X = X0 + lm[..., None] * d
                        return np.abs(np.sum(X * Vp, -1)) / np.linalg.norm(X, axis=-1)

                    vals = np.concatenate(
                        [
                            speed(
                                np.broadcast_to(lam, (min(400, len(R1) - i), len(lam))).T,
                                X0[None, i : i + 400],
                                Vp[None, i : i + 400],
                            ).T
                            for i in range(0, len(R1), 400)
                        ]
                    )
                    k = np.argmax(vals, axis=1)
                    h = lam[1] - lam[0]
                    best = _golden_max(speed, np.clip(lam[k] - h, 0, 1), np.clip(lam[k] + h, 0, 1))
                    best = np.maximum(best, vals.max(axis=1))
                    out = np.maximum(out, best - bound)
    return out


# --- judging an answer -------------------------------------------------------------


def _contains(region: shapely.Geometry, X: Array, Y: Array) -> NDArray[np.bool_]:
    return np.asarray(shapely.contains_xy(region, X, Y) | shapely.intersects_xy(region, X, Y))


def assert_grid(region, truth, problem: Problem, n: int, slack_tol: float, margin: float):  # type: ignore[no-untyped-def]
    """At an n x n grid, the answer agrees with the truth, except within ``margin`` of the
    truth's boundary (a point whose disk of radius ``margin`` holds both verdicts)."""
    x0, y0, x1, y1 = problem.plane.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    X, Y = X.ravel(), Y.ravel()
    ok = truth(X, Y) <= 0
    got = _contains(region, X, Y)
    bad = np.flatnonzero(ok != got)
    if not len(bad):
        return
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    PX = X[bad, None] + margin * np.cos(ang)[None]
    PY = Y[bad, None] + margin * np.sin(ang)[None]
    s = truth(PX.ravel(), PY.ravel()).reshape(PX.shape)
    near = (s.min(axis=1) <= slack_tol) & (s.max(axis=1) >= -slack_tol)
    assert near.all(), (
        f"{int((~near).sum())} grid points wrong away from the boundary, e.g. "
        + str((X[bad][~near][:3], Y[bad][~near][:3]))
    )


def assert_boundary(region, truth, problem: Problem, tol: float, count: int = 400) -> None:  # type: ignore[no-untyped-def]
    """Every sampled vertex of the answer inside the rectangle is within ``tol`` of the
    truth's boundary: the disk of radius ``tol`` about it holds both verdicts."""
    x0, y0, x1, y1 = problem.plane.bounds
    pts = shapely.get_coordinates(region.boundary)
    inside = (pts[:, 0] > x0 + tol) & (pts[:, 0] < x1 - tol)
    inside &= (pts[:, 1] > y0 + tol) & (pts[:, 1] < y1 - tol)
    pts = pts[inside]
    if len(pts) > count:
        pts = pts[np.linspace(0, len(pts) - 1, count).astype(int)]
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    PX = np.concatenate([pts[:, :1], pts[:, :1] + tol * np.cos(ang)[None]], axis=1)
    PY = np.concatenate([pts[:, 1:], pts[:, 1:] + tol * np.sin(ang)[None]], axis=1)
    s = truth(PX.ravel(), PY.ravel()).reshape(PX.shape)
    both = (s.min(axis=1) <= 0) & (s.max(axis=1) >= 0)
    assert both.all(), f"{int((~both).sum())} of {len(pts)} vertices farther than {tol} " + str(
        pts[~both][:3]
    )


def assert_valid(region, problem: Problem) -> None:  # type: ignore[no-untyped-def]
    assert region.is_valid, shapely.is_valid_reason(region)
    assert region.geom_type in ("Polygon", "MultiPolygon")
    box = shapely.box(*problem.plane.bounds)
    assert region.difference(box).area <= 1e-12 * box.area


def _only(problem: Problem, kind: str) -> Problem:
    return dataclasses.replace(
        problem, constraints=tuple(c for c in problem.constraints if c.kind == kind)
    )


# --- the tests ---------------------------------------------------------------------


def test_stroke_against_closed_forms() -> None:
    p = _only(load_problem(EXAMPLES + "stroke.toml"), "leg_stroke")
    tol = 1e-4
    region = contour_region(p, None, tol)
    assert_valid(region, p)

    def truth(R1: Array, r1: Array) -> Array:
        return true_stroke_slack(p, R1, r1)

    assert 0.1 < region.area < 0.5
    assert_grid(region, truth, p, 161, 0.0, 2 * tol)
    assert_boundary(region, truth, p, tol)


@pytest.mark.parametrize("tol, n", [(2e-3, 25), pytest.param(2e-4, 41, marks=pytest.mark.slow)])
def test_twists_against_sampling(tol: float, n: int) -> None:
    p = load_problem(EXAMPLES + "twists.toml")
    region = correct_region(p, tol)[None]
    assert_valid(region, p)

    def truth(R1: Array, r1: Array) -> Array:
        return true_twist_slack(p, R1, r1)

    assert_grid(region, truth, p, n, 1e-9, 2 * tol)
    assert_boundary(region, truth, p, tol, count=2 * n)


def test_twists_matter() -> None:
    """The rotation rates change the answer: the region without them is larger."""
    p = load_problem(EXAMPLES + "twists.toml")
    c = p.constraints[0]
    still = dataclasses.replace(c, twists=np.zeros((0, 6)))
    with_twists = correct_region(p, 1e-3)[None]
    without = correct_region(dataclasses.replace(p, constraints=(still,)), 1e-3)[None]
    assert with_twists.area < without.area - 0.01
    assert with_twists.difference(without).area < 1e-3 * with_twists.area


@pytest.mark.slow
def test_mixed_is_the_intersection() -> None:
    """leg_length (conics) and leg_stroke (contours): the answer is their intersection,
    and agrees with the closed forms of both."""
    p = load_problem(EXAMPLES + "stroke.toml")
    tol = 1e-4
    both = correct_region(p, tol)[None]
    lengths = correct_region(_only(p, "leg_length"), tol)[None]
    stroke = contour_region(_only(p, "leg_stroke"), None, tol)
    meet = lengths.intersection(stroke)
    assert both.symmetric_difference(meet).area < 4 * tol * (meet.length + 1e-9)
    assert_valid(both, p)

    def truth(R1: Array, r1: Array) -> Array:
        return np.maximum(true_stroke_slack(p, R1, r1), true_length_slack(p, R1, r1))

    assert_grid(both, truth, p, 121, 0.0, 2 * tol)


def test_geojson_method() -> None:
    from gough_design.io.geojson import region_feature_collection

    p = load_problem(EXAMPLES + "stroke.toml")
    regions = correct_region(p, 1e-3)
    fc = region_feature_collection(regions, p, tolerance=1e-3)
    assert fc["features"][0]["properties"]["method"] == "conics + certified contour"
    fc = region_feature_collection(regions, _only(p, "leg_stroke"), tolerance=1e-3)
    assert fc["features"][0]["properties"]["method"] == "certified contour"
    fc = region_feature_collection(regions, _only(p, "leg_length"), tolerance=1e-3)
    assert fc["features"][0]["properties"]["method"] == "conics"


@pytest.mark.slow
def test_per_leg_planes() -> None:
    p = _only(load_problem(EXAMPLES + "stroke.toml"), "leg_stroke")
    robot = dataclasses.replace(p.robot, planes="per_leg")
    p = dataclasses.replace(p, robot=robot)
    tol = 5e-4
    assert set(correct_region(p, 1e-2)) == {1, 2, 3, 4, 5, 6}
    for key in (1, 4):
        region = contour_region(p, key, tol)
        assert_valid(region, p)
        single = dataclasses.replace(
            p,
            robot=Robot(p.robot.base_dirs[key - 1 : key], p.robot.platform_dirs[key - 1 : key]),
        )

        def truth(R1: Array, r1: Array, single: Problem = single) -> Array:
            return true_stroke_slack(single, R1, r1)

        assert_grid(region, truth, p, 81, 0.0, 2 * tol)


@pytest.mark.slow
def test_stroke_at_the_default_tolerance() -> None:
    p = _only(load_problem(EXAMPLES + "stroke.toml"), "leg_stroke")
    tol = 1e-6 * p.plane.diagonal
    region = correct_region(p)[None]
    assert_valid(region, p)

    def truth(R1: Array, r1: Array) -> Array:
        return true_stroke_slack(p, R1, r1)

    assert_boundary(region, truth, p, tol, count=2000)
    assert_grid(region, truth, p, 201, 0.0, 3 * tol)


@st.composite
def stroke_problems(draw: st.DrawFn) -> Problem:
    """Two or three legs, one or two segments (small turns), a stroke bound between the
    smallest and the largest stroke over a few designs (so the region is neither empty
    nor everything, mostly); sometimes a leg-length maximum too."""
    legs = draw(st.integers(2, 3))
    angles = st.floats(0.0, 360.0, allow_nan=False)
    robot = Robot.from_angles(
        [draw(angles) for _ in range(legs)], [draw(angles) for _ in range(legs)]
    )
    coord = st.floats(-0.4, 0.4, allow_nan=False)
    height = st.floats(0.8, 1.3, allow_nan=False)
    segs = []
    for _ in range(draw(st.integers(1, 2))):
        a = [draw(coord), draw(coord), draw(height)]
        b = [draw(coord), draw(coord), draw(height)]
        turn = [0.0, 0.0, draw(st.floats(-20.0, 20.0, allow_nan=False))]
        segs.append(Segment(np.array(a), np.array(b), np.array(turn)))
    plane = DesignPlane((0.0, 1.5), (0.0, 1.5))
    base = Problem(robot, plane, segments=tuple(segs), constraints=(LegStroke(max=1.0),))
    X, Y = np.meshgrid(np.linspace(0, 1.5, 7), np.linspace(0, 1.5, 7))
    s = true_stroke_slack(base, X.ravel(), Y.ravel()) + 1.0
    q = draw(st.floats(0.2, 0.8))
    bound = float(np.quantile(s, q))
    cons: tuple = (LegStroke(max=max(bound, 1e-3)),)
    if draw(st.booleans()):
        cons = (*cons, LegLength(max=float(draw(st.floats(1.2, 2.0)))))
    return Problem(robot, plane, segments=tuple(segs), constraints=cons)


@pytest.mark.slow
@given(stroke_problems())
def test_random_stroke_problems(p: Problem) -> None:
    tol = 1e-3 * p.plane.diagonal
    region = correct_region(p, tol)[None]
    assert_valid(region, p)

    def truth(R1: Array, r1: Array) -> Array:
        return np.maximum(true_stroke_slack(p, R1, r1), true_length_slack(p, R1, r1))

    assert_grid(region, truth, p, 61, 0.0, 2 * tol)
    if not region.is_empty:
        assert_boundary(region, truth, p, tol, count=200)


# --- the dominance tests of the subdivision -----------------------------------------


def _walk_stroke(n: int, seed: int) -> Problem:
    """A random walk of ``n`` moves, each with its own orientation, and a stroke."""
    rng = np.random.default_rng(seed)
    pts = np.cumsum(0.03 * rng.normal(size=(n + 1, 3)), axis=0) + [0.0, 0.0, 1.0]
    eul = rng.uniform(-8.0, 8.0, size=(n, 3))
    base = load_problem(EXAMPLES + "twists.toml")
    segs = tuple(Segment(pts[k], pts[k + 1], eul[k]) for k in range(n))
    return dataclasses.replace(base, segments=segs, constraints=(LegStroke(max=0.25),))


@pytest.mark.parametrize("seed", range(6))
def test_dropped_stroke_items_are_never_the_longest_or_shortest(seed: int) -> None:
    """Every item the two dominance tests drop in a design box is, at sampled designs
    of the box, strictly below the longest leg (side 0) or above the shortest (side 1):
    the lengths written here (closed forms over each item's part of its segment)."""
    from gough_design.certify import contour as ct

    rng = np.random.default_rng(100 + seed)
    p = _walk_stroke(40, seed)
    sets, thr = ct._item_sets(p, None, [0])
    (s,) = sets
    T = s.model.targets
    # pose boxes: each segment's lambda range cut at a random point (two items each)
    cut = rng.uniform(0.2, 0.8, size=len(s.tg))
    tg = np.concatenate([s.tg, s.tg])
    lo = np.concatenate([s.lo, s.lo])
    hi = np.concatenate([s.hi, s.hi])
    hi[: len(s.tg), 2] = cut
    lo[len(s.tg) :, 2] = cut
    w = rng.uniform(0.02, 0.4)
    R0, r0 = rng.uniform(0.0, 2.0 - w, size=2)
    box = np.array([[R0, r0, R0 + w, r0 + w]])
    lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1] = R0, R0 + w, r0, r0 + w
    s.tg, s.lo, s.hi, s.node = tg, lo, hi, np.zeros(len(tg), np.int64)
    ev = s.model.evaluate(tg, lo, hi)
    g, sd = s.group[tg], s.side[tg]
    n_groups = len(thr)
    flat = g * 2 + sd
    every = np.ones(len(tg), bool)
    drop_1 = ct._pointwise_dominated(ev, s, flat, n_groups * 2, every)
    drop_2 = ct._stroke_dominated(ct._Legs.of(p), s, ev, box, flat, n_groups * 2, every)
    dropped = drop_1 | drop_2
    assert drop_2.sum() > 0.2 * len(tg)  # the exact test drops on wide boxes
    # the truth at 30 x 30 designs of the box
    RR, rr = np.meshgrid(np.linspace(R0, R0 + w, 30), np.linspace(r0, r0 + w, 30))
    R1, r1 = RR.ravel(), rr.ravel()
    longest: dict[int, Array] = {}
    shortest: dict[int, Array] = {}
    item_far = np.empty((len(tg), len(R1)))
    item_near = np.empty((len(tg), len(R1)))
    for i in range(len(tg)):
        seg = p.segments[int(T.piece[tg[i]])]
        leg = int(T.leg[tg[i]])
        u, wv = _dirs(p, leg, seg.euler_deg, seg.euler_seq)
        Ap = R1[:, None] * u - r1[:, None] * wv
        a, b = np.asarray(seg.start), np.asarray(seg.end)
        P0, P1 = a + lo[i, 2] * (b - a), a + hi[i, 2] * (b - a)
        item_near[i], item_far[i] = _segment_lengths(P0, P1, Ap)
    for leg in np.unique(T.leg[tg]):
        on = T.leg[tg] == leg  # each side's pose boxes cover the moves
        longest[int(leg)] = item_far[on & (sd == 0)].max(axis=0)
        shortest[int(leg)] = item_near[on & (sd == 1)].min(axis=0)
    for i in np.flatnonzero(dropped):
        leg = int(T.leg[tg[i]])
        if sd[i] == 0:
            assert np.all(item_far[i] < longest[leg] - 1e-12), i
        else:
            assert np.all(item_near[i] > shortest[leg] + 1e-12), i
    # and the items kept hold each design's longest and shortest leg
    for leg in longest:
        on = (T.leg[tg] == leg) & ~dropped
        assert np.array_equal(item_far[on & (sd == 0)].max(axis=0), longest[leg])
        assert np.array_equal(item_near[on & (sd == 1)].min(axis=0), shortest[leg])


FLAT_SPEED = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]
[[segment]]
from = [ 0.3, -0.2, 1.1]
to   = [ 0.3,  0.3, 1.2]
euler_deg = [0, 0, 10]
[[box]]
min = [-0.1, -0.1, 1.0]
max = [ 0.1,  0.1, 1.1]
[[constraint]]
kind = "leg_stroke"
max = 0.3
[[constraint]]
kind = "leg_velocity"
max = {max}
velocities = [[0.0, 0.0, 0.3]]
twists = [
  {{v = [0.2, 0.1, 0.0], omega_deg_s = [0.0, 0.0, 30.0]}},
  {{omega_deg_s = [10.0, -10.0, 0.0]}},
]
"""


@pytest.mark.slow
def test_a_speed_met_with_equality_on_an_open_set_is_kept(tmp_path: Path) -> None:
    """A leg can be vertical in the box for an open set of designs: there the heave's leg
    speed is |V| = max exactly (slack 0 to round-off), beside the stroke's boundary.

    The truth is continuity: raising the bound by 1e-7 relative adds only the designs
    whose speed lies in (0.3, 0.3000001], a band about the speed's own curve, so the two
    regions differ by far less than their size.  Reading the exact 0 as violated (the
    graph boxes' root finders take f >= 0 as out) dropped a staircase of 1.8 % of the
    region, up to 255 tolerances deep (a reviewer's case, 2026-12-24).
    """
    regions = []
    for bound in ("0.3", "0.3000001"):
        path = tmp_path / f"flat{bound}.toml"
        path.write_text(FLAT_SPEED.format(max=bound))
        regions.append(correct_region(load_problem(path))[None])
    at, above = regions
    tol = 1e-6 * math.hypot(2.0, 2.0)
    assert at.area > 0.01
    assert at.difference(above.buffer(2 * tol)).is_empty  # a higher bound: a superset
    assert above.area - at.area < 1e-3 * above.area
