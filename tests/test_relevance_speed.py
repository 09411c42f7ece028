"""Issue 21's last speed-ups of the proof (relevance.py), each against the answer without it.

- :func:`relevance._pick` keeps, per (cell, test), the first of the highest
  scores without sorting: checked against a loop written here;
- :meth:`relevance._Cover.meets` takes a cell whose centre lies in the
  region as meeting it before testing boxes: checked against every grown
  cell box intersected with the region by shapely, the boxes built here;
- :func:`relevance._leaves` evaluates large batches in slices: checked to
  give the bits of one pass over the batch, on segments and boxes;
- :func:`relevance._extremes` takes the furthest pieces at ``r1 = 0`` once
  for all legs, and on long workspaces rules out blocks of pieces by their
  bounding boxes: checked against every point projected on every direction
  by a loop over the directions written here;
- the first pass's ``lazy`` proof bounds only the pieces left open by the
  violations: a pair proved on its cell is never violated at its centre
  (checked on random pairs of every kind of test), and the pass's outputs
  are those of the full computation, bit for bit;
- :func:`relevance._dot` sums the coordinates' products in ``np.einsum``'s
  order: checked against einsum, bit for bit;
- a cover of a rectangle (the first pass's) tests points and boxes by
  comparisons: checked against shapely's predicates on the polygon;
- :func:`relevance._groups` asks the centre only of the pairs whose cell
  may split: checked against asking every pair.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from test_relevance import smooth_walk

from gough_design import Box, JointAngle, LegLength, LegVelocity, Segment, relevance
from gough_design.testing import problems as fx

Array = NDArray[np.float64]


def pick_by_loop(p: Any, score: Any, top: Any, which: Any) -> list[int]:
    """Per (cell, test) the first record with the highest score; their pieces, sorted."""
    best: dict[tuple[int, int], int] = {}
    for k in range(len(p)):
        key = (int(top[k]), int(which[k]))
        if key not in best or score[k] > score[best[key]]:
            best[key] = k
    return sorted({int(p[k]) for k in best.values()})


@pytest.mark.parametrize("seed", range(6))
def test_pick_keeps_the_first_highest_score_per_cell_and_test(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3000))
    p = rng.integers(0, 500, n).astype(np.intp)
    # Few distinct scores: many ties, where the first record must win.
    score = rng.integers(1, 6, n) / 7.0 if seed % 2 else rng.uniform(1e-9, 2.0, n)
    top = rng.integers(0, relevance._PICK**2, n).astype(np.int64)
    which = rng.integers(0, 3, n).astype(np.intp)
    got = relevance._pick(p, score, top, which)
    assert got.tolist() == pick_by_loop(p, score, top, which)
    assert relevance._pick(p[:0], score[:0], top[:0], which[:0]).tolist() == []


def test_cover_meets_what_its_grown_boxes_intersect() -> None:
    """Cells of levels 0 to 4, and a batch with repeats, on a region with a hole and a spike."""
    outer = [
        (0.0, 0.0),
        (1.0, 0.05),
        (0.95, 0.4),
        (0.5, 0.42),
        (0.52, 0.9),
        (0.49, 0.9),
        (0.0, 0.6),
    ]
    hole = [(0.2, 0.1), (0.6, 0.12), (0.55, 0.3), (0.25, 0.3)]
    region = shapely.Polygon(outer, [hole])
    grow = 1e-3
    cover = relevance._Cover(region, grow)
    x0, y0, x1, y1 = region.bounds
    wx = (x1 - x0 + 2 * grow) / relevance._ROOT
    wy = (y1 - y0 + 2 * grow) / relevance._ROOT
    hits = 0
    for level in range(5):
        side = relevance._ROOT << level
        ix, iy = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
        ix, iy = ix.ravel(), iy.ravel()
        lv = np.full(len(ix), level, np.int64)
        hx, hy = wx / (1 << level) / 2, wy / (1 << level) / 2
        cx, cy = x0 - grow + (2 * ix + 1) * hx, y0 - grow + (2 * iy + 1) * hy
        boxes = shapely.box(cx - hx - grow, cy - hy - grow, cx + hx + grow, cy + hy + grow)
        want = shapely.intersects(boxes, region)
        got = cover.meets(lv, ix, iy)
        assert (got == want).all(), level
        assert (cover.meets(lv[::-1], ix[::-1], iy[::-1]) == want[::-1]).all()  # known now
        hits += int(want.sum())
        assert 0 < want.sum() < len(want)
    assert hits
    # A batch of new cells with repeats, on a fresh cover.
    cover = relevance._Cover(region, grow)
    rng = np.random.default_rng(1)
    lv = rng.integers(0, 5, 4000).astype(np.int64)
    ix = rng.integers(0, relevance._ROOT << lv)
    iy = rng.integers(0, relevance._ROOT << lv)
    hx, hy = wx / (1 << lv) / 2, wy / (1 << lv) / 2
    cx, cy = x0 - grow + (2 * ix + 1) * hx, y0 - grow + (2 * iy + 1) * hy
    boxes = shapely.box(cx - hx - grow, cy - hy - grow, cx + hx + grow, cy + hy + grow)
    assert (cover.meets(lv, ix, iy) == shapely.intersects(boxes, region)).all()


def whole_as_sliced(
    monkeypatch: pytest.MonkeyPatch, f: Any, args: tuple[Any, ...], leg: int
) -> Any:
    """``f(*args)`` in one slice and in slices of 64 rows: the same arrays, bit for bit
    (asserted); the first."""
    monkeypatch.setattr(relevance, "_SLICE", 1 << 30)
    whole = f(*args)
    monkeypatch.setattr(relevance, "_SLICE", 64)
    sliced = f(*args)
    for a, b in zip(whole, sliced, strict=True):
        assert a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), leg
    return whole


def test_leaves_in_slices_give_the_bits_of_one_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    """Random (piece, cell) pairs on a walk with boxes: sliced and whole, bit for bit."""
    problem = fx.demo()
    pts, euler = smooth_walk(400, seed=3)
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(400))
    boxes = tuple(Box(pts[k] - 0.01, pts[k] + 0.02, euler[k]) for k in range(0, 400, 40))
    problem = dataclasses.replace(problem, segments=segments, boxes=boxes)
    stack = relevance.stacked(problem)
    x0, y0, x1, y1 = problem.plane.bounds
    rng = np.random.default_rng(2)
    m = 5000
    p = np.sort(rng.integers(0, stack.count, m)).astype(np.intp)
    hx = (x1 - x0) * rng.uniform(0.001, 0.1, m)
    hy = (y1 - y0) * rng.uniform(0.001, 0.1, m)
    cx = rng.uniform(x0, x1, m)
    cy = rng.uniform(y0, y1, m)
    Apn = np.abs(cx) + np.abs(cy)
    planes = max(abs(x0), abs(x1)) + max(abs(y0), abs(y1))
    for leg in range(problem.robot.legs):
        u = problem.robot.base_dirs[leg]
        W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
        tests = relevance._tests(problem, leg, stack)
        args = (stack, W, u, tests, p, cx, cy, hx, hy, Apn, planes)
        whole = whole_as_sliced(monkeypatch, relevance._leaves, args, leg)
        ok, score, _ = whole
        assert ok.any() and (~ok).any() and (score > 0).any()


GROUP_PAIRS = 3000


def group_pairs(
    seed: int, legs: tuple[int, ...]
) -> Iterator[tuple[int, np.random.Generator, tuple[Any, ...]]]:
    """The demo on a 600-move walk: per leg of ``legs`` and tier of the tree's first two,
    :data:`GROUP_PAIRS` random (group, cell) pairs, as the arguments of
    ``relevance._groups``; with the leg and the generator (drawn from in order)."""
    problem = fx.demo()
    pts, euler = smooth_walk(600, seed=4)
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(600))
    problem = dataclasses.replace(problem, segments=segments)
    stack = relevance.stacked(problem)
    x0, y0, x1, y1 = problem.plane.bounds
    cover = relevance._Cover(shapely.box(x0, y0, x1, y1), 1e-6)
    rng = np.random.default_rng(seed)
    m = GROUP_PAIRS
    hx = (x1 - x0) * rng.uniform(0.001, 0.05, m)
    hy = (y1 - y0) * rng.uniform(0.001, 0.05, m)
    cx = rng.uniform(x0, x1, m)
    cy = rng.uniform(y0, y1, m)
    scale = stack.scale + np.abs(cx) + np.abs(cy) + max(abs(x0), abs(x1)) + max(abs(y0), abs(y1))
    for leg in legs:
        u = problem.robot.base_dirs[leg]
        W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
        tests = relevance._tests(problem, leg, stack)
        for T in relevance._tree(stack, W, tests, np.arange(stack.count), cover)[:2]:
            p = np.sort(rng.integers(0, T.count, m)).astype(np.intp)
            w = T.W.take(p, axis=0)
            rho0 = np.sqrt(hx * hx + hy * hy + 2 * hx * hy * np.abs(w @ u)) * (1 + 1e-12)
            grow = T.grow_at(p, (np.abs(cy) + hy) * (1 + 1e-12))
            args = (T, u, p, cx, cy, hx, hy, w, rho0, grow, scale)
            yield leg, rng, args


def test_groups_in_slices_give_the_bits_of_one_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    """Random (group, cell) pairs on the tree's first tiers: sliced and whole, bit for bit."""
    seen = [0, 0]
    for leg, _, args in group_pairs(5, (0, 3)):
        whole = whole_as_sliced(monkeypatch, relevance._groups, args, leg)
        undone, point = whole
        seen[0] += len(undone)
        seen[1] += int(point.sum())
    assert 0 < seen[1] < seen[0] < 2 * 2 * GROUP_PAIRS  # some proved, some split, some passed down


def extremes_by_loop(stack: Any, W: Array, r1: list[float], dirs: Array) -> list[int]:
    """Per point set and direction the first furthest piece, with its neighbours, sorted."""
    n = stack.count
    found: set[int] = set()
    for ends in (stack.start, stack.end):
        for r in r1:
            points = ends + r * W
            for d in dirs:
                k = int(np.argmax(points @ d))
                found.update(min(max(k + j, 0), n - 1) for j in (-1, 0, 1))
    return sorted(found)


@pytest.mark.parametrize("prune", [False, True])
@pytest.mark.parametrize("levels", [[0.0, 1.0, 2.0], [-0.5, 0.0, 0.5], [0.2, 0.9, 1.6]])
def test_extremes_share_the_pieces_at_r1_zero_between_legs(
    levels: list[float], prune: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With and without the blocks' bounds (:func:`relevance._furthest`)."""
    if prune:
        monkeypatch.setattr(relevance, "_PRUNE_FROM", 0)
    n = 3000
    pts, euler = smooth_walk(n, seed=8)
    problem = dataclasses.replace(
        fx.demo(), segments=tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    )
    stack = relevance.stacked(problem)
    dirs = relevance._sphere(relevance._DIRECTIONS)
    shared: dict[int, Any] = {}
    for leg in range(problem.robot.legs):
        W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
        got = relevance._extremes(stack, W, levels, shared)
        assert got.tolist() == extremes_by_loop(stack, W, levels, dirs)
        assert np.array_equal(got, relevance._extremes(stack, W, levels))
    assert sorted(shared) == ([0, 1] if 0.0 in levels else [])


def _every_kind(n: int, seed: int) -> Any:
    """A walk with boxes, a path velocity, a leg speed, lengths and both joints' angles."""
    pts, euler = smooth_walk(n, seed=seed)
    speeds = 0.25 + 0.08 * np.sin(np.arange(n) / 29.0) * np.cos(np.arange(n) / 113.0)
    segments = tuple(
        Segment(pts[k], pts[k + 1], euler[k], speed=float(speeds[k])) for k in range(n)
    )
    boxes = tuple(Box(pts[k] - 0.01, pts[k] + 0.02, euler[k]) for k in range(0, n, 40))
    return dataclasses.replace(
        fx.demo(),
        segments=segments,
        boxes=boxes,
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True),
            LegLength(min=0.9, max=1.8),
            JointAngle("platform", [0.3, 0.0, 1.0], 70.0),
            JointAngle("base", [0.0, 0.1, 1.0], 65.0),
        ),
    )


def test_a_pair_proved_on_its_cell_is_not_violated_at_its_centre() -> None:
    problem = _every_kind(300, seed=6)
    stack = relevance.stacked(problem)
    x0, y0, x1, y1 = problem.plane.bounds
    rng = np.random.default_rng(7)
    m = 20000
    p = np.sort(rng.integers(0, stack.count, m)).astype(np.intp)
    h = 10.0 ** rng.uniform(-9, -1, m)
    cx, cy = rng.uniform(x0, x1, m), rng.uniform(y0, y1, m)
    planes = max(abs(x0), abs(x1)) + max(abs(y0), abs(y1))
    seen = np.zeros(3, int)
    for leg in range(problem.robot.legs):
        u = problem.robot.base_dirs[leg]
        W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
        tests = relevance._tests(problem, leg, stack)
        assert len(tests) == 5  # speed, path velocity, lengths, two angles
        ok, score, _ = relevance._leaves(
            stack, W, u, tests, p, cx, cy, h, h, np.abs(cx) + np.abs(cy), planes
        )
        assert not (ok & (score > 0)).any()
        seen += [ok.sum(), (score > 0).sum(), (~ok & (score <= 0)).sum()]
    assert (seen > 0).all()  # proved, violated, and undecided pairs


@pytest.mark.parametrize("seed", [1, 2])
def test_the_lazy_first_pass_gives_the_full_pass(seed: int) -> None:
    """On the whole rectangle (the first pass), and on a disc where some pieces are proved."""
    problem = _every_kind(160, seed=seed)
    stack = relevance.stacked(problem)
    x0, y0, x1, y1 = problem.plane.bounds
    planes = max(abs(x0), abs(x1)) + max(abs(y0), abs(y1))
    proved = 0
    for region in (shapely.box(x0, y0, x1, y1), shapely.Point(1.1, 0.4).buffer(0.05)):
        cover = relevance._Cover(region, 1e-6)
        for leg in range(problem.robot.legs):
            u = problem.robot.base_dirs[leg]
            W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
            tests = relevance._tests(problem, leg, stack)
            args = (stack, leg, u, W, tests, np.arange(stack.count), cover, planes)
            full = relevance._prove(*args)
            lazy = relevance._prove(*args, lazy=True)
            for a, b in zip(full, lazy, strict=True):
                assert a.dtype == b.dtype
                assert a.tobytes() == b.tobytes(), leg
            proved += len(full[0])
    assert proved > 0  # the bounds of open pieces were computed, and some proved


def test_dot_gives_einsums_bits() -> None:
    """:func:`relevance._dot` on columns against ``np.einsum("ij,ij->i")`` on rows, bit for bit.

    Magnitudes from 1e-8 to 1e8 and both signs, so that the order of the sums shows.
    """
    rng = np.random.default_rng(11)
    for n in (1, 7, 1000, 40001):
        a = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-8, 8, (n, 3))
        b = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-8, 8, (n, 3))
        want = np.einsum("ij,ij->i", a, b)
        got = relevance._dot([a[:, 0], a[:, 1], a[:, 2]], [b[:, 0], b[:, 1], b[:, 2]])
        assert got.tobytes() == want.tobytes(), n
        cols = [np.ascontiguousarray(a[:, i]) for i in range(3)]
        assert relevance._dot(cols, cols).tobytes() == np.einsum("ij,ij->i", a, a).tobytes()


def test_is_rectangle() -> None:
    assert relevance._is_rectangle(shapely.box(-1.0, 0.5, 2.0, 3.0))
    assert relevance._is_rectangle(shapely.Polygon([(2, 3), (2, 0.5), (-1, 0.5), (-1, 3)]))
    assert not relevance._is_rectangle(shapely.Polygon([(0, 0), (1, 0), (1, 1)]))
    assert not relevance._is_rectangle(shapely.Polygon([(0, 0), (2, 1), (1, 3), (-1, 2)]))
    assert not relevance._is_rectangle(
        shapely.Polygon([(0, 0), (4, 0), (4, 4), (0, 4)], [[(1, 1), (2, 1), (2, 2), (1, 2)]])
    )
    assert not relevance._is_rectangle(shapely.Polygon([(0, 0), (1, 0), (2, 0), (2, 1), (0, 1)]))
    assert not relevance._is_rectangle(shapely.MultiPolygon([shapely.box(0, 0, 1, 1)]))


def test_cover_of_a_rectangle_contains_and_meets_as_shapely() -> None:
    """The first pass's rectangle: comparisons, against shapely's predicates on the polygon.

    Points inside, outside, on the edges and at the corners; and every cell of
    levels 0 to 3 of the cover against its grown box intersected with the polygon.
    """
    region = shapely.box(0.1, -0.4, 1.9, 0.6)
    cover = relevance._Cover(region, 1e-3)
    assert cover.rect == region.bounds
    x0, y0, x1, y1 = region.bounds
    rng = np.random.default_rng(12)
    x = np.r_[rng.uniform(-0.5, 2.5, 3000), [x0, x1, x0, x1, x0, 1.0, x1, 1.0, 1.0]]
    y = np.r_[rng.uniform(-1.0, 1.0, 3000), [y0, y0, y1, y1, 0.0, y0, 0.0, y1, 0.0]]
    want = shapely.contains_xy(region, x, y)
    assert (cover.contains(x, y) == want).all()
    assert want.any() and (~want).any()
    # The grid spans the bounds grown by ``grow`` and the boxes are grown by as
    # much, so every cell meets a rectangle: the comparisons must say so too.
    grow = 0.3
    cover = relevance._Cover(region, grow)
    wx, wy = (x1 - x0 + 2 * grow) / relevance._ROOT, (y1 - y0 + 2 * grow) / relevance._ROOT
    for level in range(4):
        side = relevance._ROOT << level
        ix, iy = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
        ix, iy = ix.ravel(), iy.ravel()
        hx, hy = wx / (1 << level) / 2, wy / (1 << level) / 2
        cx, cy = x0 - grow + (2 * ix + 1) * hx, y0 - grow + (2 * iy + 1) * hy
        boxes = shapely.box(cx - hx - grow, cy - hy - grow, cx + hx + grow, cy + hy + grow)
        got = cover.meets(np.full(len(ix), level, np.int64), ix, iy)
        assert (got == shapely.intersects(boxes, region)).all(), level


def test_groups_ask_the_centre_only_where_a_cell_may_split() -> None:
    """``split`` given: the same pairs left, and where ``split`` holds the same verdicts at the
    centre as without it (bit for bit); elsewhere False."""
    asked = 0
    for _, rng, args in group_pairs(13, (1, 4)):
        undone, point = relevance._groups(*args)
        split = rng.random(GROUP_PAIRS) < 0.5
        undone2, point2 = relevance._groups(*args, split)
        assert undone2.tobytes() == undone.tobytes()
        where = split[undone]
        assert (point2[where] == point[where]).all() and not point2[~where].any()
        asked += int(point[where].sum())
    assert asked  # some pairs proved at the centre were asked


def test_in_place_formulas_give_the_plain_formulas_bits() -> None:
    """:func:`relevance._widen`, :func:`relevance._alpha`, :func:`relevance._sum3` against the
    formulas written plainly here (fresh arrays), bit for bit, on cosines near +-1 and beyond,
    ratios beyond 1 and infinite, and coordinates of mixed magnitudes."""
    rng = np.random.default_rng(14)
    n = 20000
    g = np.r_[rng.uniform(-1.2, 1.2, n), [-1.0, 1.0, 0.0, -0.0, 1 - 1e-16]]
    alpha = np.r_[rng.uniform(0.0, 0.3, n), [0.0, 1e-15, 0.5, 1.0, 2.0]]
    up = g + alpha * (np.sqrt(np.maximum(0.0, 1 - g * g)) + alpha)
    down = g - alpha * (np.sqrt(np.maximum(0.0, 1 - g * g)) + alpha)
    assert relevance._widen(g, alpha, 1.0).tobytes() == up.tobytes()
    assert relevance._widen(g, alpha, -1.0).tobytes() == down.tobytes()
    ratio = np.r_[rng.uniform(0.0, 1.5, n), [0.0, 1.0, np.inf, 1e-300]]
    plain = np.arcsin(np.minimum(ratio, 1.0)) * (1 + 1e-12) + 1e-15
    assert relevance._alpha(ratio).tobytes() == plain.tobytes()
    a = rng.normal(size=(3, n)) * 10.0 ** rng.uniform(-6, 6, (3, n))
    b = rng.normal(size=(3, n)) * 10.0 ** rng.uniform(-6, 6, (3, n))
    assert relevance._sum3(a, b).tobytes() == (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).tobytes()
    axis = np.array([0.3, -0.2, 0.9])
    want = a[0] * axis[0] + a[1] * axis[1] + a[2] * axis[2]
    assert relevance._sum3(a, axis).tobytes() == want.tobytes()


def test_segment_values_against_kinematics() -> None:
    """The proof's closed forms written per coordinate, against ``kinematics``' own functions
    on (n, 3) arrays (another implementation of the same formulas), within rounding."""
    from gough_design.kinematics import segment_cos_range, segment_length_extremes

    problem = fx.demo()
    pts, euler = smooth_walk(300, seed=9)
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(300))
    problem = dataclasses.replace(problem, segments=segments)
    stack = relevance.stacked(problem)
    rng = np.random.default_rng(15)
    m = 4000
    p = rng.integers(0, stack.count, m).astype(np.intp)
    R1, r1 = rng.uniform(0.0, 2.0, m), rng.uniform(-1.0, 1.0, m)
    leg = 2
    u = problem.robot.base_dirs[leg]
    W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
    tests = relevance._tests(problem, leg, stack)
    v = relevance._values(stack, W, u, tests, p, R1, r1)
    X0 = stack.start[p] - R1[:, None] * u + r1[:, None] * W[p]
    d = stack.end[p] - stack.start[p]
    lmin, _, lmax, _ = segment_length_extremes(X0, d)
    assert np.allclose(v.lmin, lmin, rtol=1e-12, atol=1e-12)
    assert np.allclose(v.lmax, lmax, rtol=1e-12, atol=1e-12)
    assert v.mid is not None and v.half is not None
    assert np.allclose(v.mid, X0 + 0.5 * d, rtol=0, atol=1e-14)
    assert np.allclose(v.half, np.linalg.norm(d, axis=1) / 2, rtol=1e-11, atol=0)
    seen = 0
    for t, cv in zip(tests, v.cos, strict=True):
        if isinstance(t, relevance._Cos):
            assert cv is not None
            gmax, gmin = segment_cos_range(X0, d, t.axis)
            assert np.allclose(cv[0], gmax, rtol=0, atol=1e-9)
            assert np.allclose(cv[1], gmin, rtol=0, atol=1e-9)
            seen += 1
    assert seen
