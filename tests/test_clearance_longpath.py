"""The leg-clearance region on long paths (the pose cells' subdivision, more than
``HULL_PIECES`` segments) against the truth written in tests/test_clearance_region.py
(closed-form segment distances at a dense grid of poses refined by golden section),
and the subdivision's shared vertices and look-ahead against the test's own distances.

The truth never comes from the package: ``_axes`` is the test's closed form of the
distance between two segments, evaluated at sampled designs and poses.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from test_clearance_region import (
    ROBOT,
    _axes,
    assert_promise,
    clearance,
    pair_list,
    plane,
    problem_of,
)

from gough_design import correct_region
from gough_design._types import Array
from gough_design.certify import clearance_region as cr
from gough_design.certify.clearance_bnb import Frame, clearance_frame
from gough_design.problem import Problem
from gough_design.testing.strategies import examples
from gough_design.workspace import pieces


def walk(moves: int, seed: int, step: float = 0.03) -> str:
    """A random walk of ``moves`` segments about z = 1.05 (as bench/'s long paths)."""
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.normal(0, step, (moves + 1, 3)), axis=0)
    pts = np.clip(pts, -0.25, 0.25) + np.array([0.0, 0.0, 1.05])
    return "".join(
        f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\n"
        for a, b in zip(pts[:-1], pts[1:], strict=True)
    )


def _true_g(p: Problem, pair: Array, piece: Array, R1: Array, r1: Array, lam: Array) -> Array:
    """The test's squared distance of pairs' axes at designs and pose parameters: ``pair``
    (n, 2), ``piece`` (n,), ``R1``, ``r1``, ``lam`` (n, k): (n, k)."""
    pcs = pieces(p)
    start = np.array([pcs[k].start for k in piece], float)[:, None]
    end = np.array([pcs[k].end for k in piece], float)[:, None]
    rot = np.array([pcs[k].rotation for k in piece], float)
    C = start + lam[..., None] * (end - start)
    u = np.asarray(p.robot.base_dirs, float)
    w = np.einsum("lk,nck->nlc", np.asarray(p.robot.platform_dirs, float), rot)
    rows = np.arange(len(piece))
    i, j = pair[:, 0], pair[:, 1]
    A_i, A_j = R1[..., None] * u[i][:, None], R1[..., None] * u[j][:, None]
    B_i = C + r1[..., None] * w[rows, i][:, None]
    B_j = C + r1[..., None] * w[rows, j][:, None]
    out: Array = _axes(A_i, B_i, A_j, B_j) ** 2
    return out


def _random_items(
    p: Problem, n: int, seed: int, sides: tuple[float, ...] = (0.002, 0.02, 0.2)
) -> tuple[cr._Items, np.ndarray]:
    rng = np.random.default_rng(seed)
    n_pairs, n_pieces = 15, len(pieces(p))
    lo_d = rng.uniform(0.05, 1.0, (n, 2))
    nodes = np.column_stack([lo_d, lo_d + rng.choice(sides, (n, 1))])
    pose_lo = rng.uniform(0, 1, n) * rng.choice([0.0, 1.0], n)
    pose_hi = np.minimum(pose_lo + rng.choice([1 / 16, 1 / 2, 1.0], n), 1.0)
    it = cr._Items(
        np.arange(n),
        rng.integers(0, n_pairs, n),
        rng.integers(0, n_pieces, n),
        np.column_stack([pose_lo, np.zeros((n, 2))]),
        np.column_stack([pose_hi, np.zeros((n, 2))]),
    )
    return it, nodes


def test_shared_vertices_are_the_childrens_distances() -> None:
    # _child_vertices: the values handed to the four children (with the pose cells
    # halved or not) are the test's own squared distances at each child's design
    # corners and pose ends.
    p = problem_of(ROBOT + plane((0.0, 1.2), (0.0, 1.2)) + walk(12, 3) + clearance(0.05))
    fr = clearance_frame(p, pair_list(6, "all"))
    norms = cr._Norms(fr)
    it, nodes = _random_items(p, 200, 5)
    *_, vert = cr._bounds(fr, norms, nodes, it)
    rows = np.flatnonzero(np.random.default_rng(1).uniform(size=len(it)) < 0.5)
    mid = 0.5 * (it.lo[rows, 0] + it.hi[rows, 0])
    a = it.take(np.arange(len(it)))
    a.hi = a.hi.copy()
    a.hi[rows, 0] = mid
    out = cr._child_vertices(fr, nodes, it, vert, rows, np.zeros(len(rows), np.int64), mid)
    kids = cr.quarters(nodes)
    pairs = pair_list(6, "all")
    lo = np.concatenate([a.lo[:, 0], mid])
    hi = np.concatenate([a.hi[:, 0], it.hi[rows, 0]])
    owner = np.concatenate([np.arange(len(it)), rows])
    pr = np.asarray(pairs)[it.pair[owner]]
    R1 = np.empty((len(owner), 4, 4, 2))
    r1 = np.empty_like(R1)
    lam = np.empty_like(R1)
    for child in range(4):
        b = kids[4 * owner + child]
        for c in range(4):
            R1[:, child, c] = (b[:, 2] if c & 1 else b[:, 0])[:, None]
            r1[:, child, c] = (b[:, 3] if c >> 1 else b[:, 1])[:, None]
            lam[:, child, c, 0], lam[:, child, c, 1] = lo, hi
    n = len(owner)
    want = _true_g(
        p, pr, it.piece[owner], R1.reshape(n, -1), r1.reshape(n, -1), lam.reshape(n, -1)
    ).reshape(out.shape)
    assert np.isfinite(out).all()
    np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-12)


def test_look_ahead_is_below_the_sampled_distance_on_each_child() -> None:
    # _child_lower: the lower bound each child inherits (from which items are dropped
    # before the child evaluates them) is at most the test's squared distance at
    # designs and poses sampled in the child's cell (its corners included).
    p = problem_of(ROBOT + plane((0.0, 1.2), (0.0, 1.2)) + walk(12, 4, 0.2) + clearance(0.05))
    fr = clearance_frame(p, pair_list(6, "all"))
    norms = cr._Norms(fr)
    it, nodes = _random_items(p, 400, 6, (0.02, 0.2, 0.8))
    _, _, _, _, lam, _, _, vert = cr._bounds(fr, norms, nodes, it)
    rows = np.zeros(0, np.int64)
    out = cr._Items(it.node, it.pair, it.piece, it.lo, it.hi)
    out.vert = cr._child_vertices(fr, nodes, it, vert, rows, rows, np.zeros(0))
    low = cr._child_lower(fr, nodes, out, lam)
    assert np.isfinite(low).all()
    kids = cr.quarters(nodes)
    pairs = np.asarray(pair_list(6, "all"))
    rng = np.random.default_rng(2)
    n = len(it)
    # A grid of the child's cell (its vertices included: the bound's own values) and
    # random points: 3 x 3 designs times 9 poses, and 20 more.
    g3, g9 = np.linspace(0, 1, 3), np.linspace(0, 1, 9)
    grid = np.array(np.meshgrid(g3, g3, g9, indexing="ij")).reshape(3, -1).T
    x = np.concatenate([np.broadcast_to(grid, (n, 4, 81, 3)), rng.uniform(0, 1, (n, 4, 20, 3))], 2)
    b = kids.reshape(n, 4, 1, 4)
    R1 = b[..., 0] + x[..., 0] * (b[..., 2] - b[..., 0])
    r1 = b[..., 1] + x[..., 1] * (b[..., 3] - b[..., 1])
    lam = it.lo[:, 0, None, None] + x[..., 2] * (it.hi[:, 0] - it.lo[:, 0])[:, None, None]
    vals = _true_g(
        p, pairs[it.pair], it.piece, R1.reshape(n, -1), r1.reshape(n, -1), lam.reshape(n, -1)
    ).reshape(n, 4, -1)
    smallest = vals.min(axis=2)
    assert (low <= smallest + 1e-12).all(), np.argwhere(low > smallest + 1e-12)[:3]
    tight = int((low > 0.5 * smallest).sum())
    assert tight > 200  # the bound is not vacuous


@settings(max_examples=examples(12), deadline=None)
@given(
    spacing=st.floats(1.0, 30.0),
    seed=st.integers(0, 2**16),
    step=st.floats(0.005, 0.3),
    side=st.sampled_from([0.004, 0.05, 0.4]),
    halve=st.booleans(),
)
def test_look_ahead_on_close_pairs_of_legs(
    spacing: float, seed: int, step: float, side: float, halve: bool
) -> None:
    # The look-ahead's bound on robots whose legs come in close pairs (a few degrees
    # apart at the base, crossing over at the platform: closest points inside both axes,
    # nearly parallel legs), random walks, with the pose cells halved or not: at most
    # the test's squared distance on a grid of each child's cell.
    base, plat = [], []
    for c in (0, 120, 240):
        base += [c - spacing, c + spacing]
        plat += [c + 60 + spacing, c + 60 - spacing]
    robot = f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
    p = problem_of(robot + plane((0.0, 1.5), (0.0, 1.5)) + walk(9, seed, step) + clearance(0.05))
    pairs = np.asarray(pair_list(6, "all"))
    fr = clearance_frame(p, [tuple(x) for x in pairs.tolist()])
    it, nodes = _random_items(p, 60, seed, (side,))
    _, _, _, _, lam, _, _, vert = cr._bounds(fr, cr._Norms(fr), nodes, it)
    rows = np.arange(0, len(it), 2) if halve else np.zeros(0, np.int64)
    mid = 0.5 * (it.lo[rows, 0] + it.hi[rows, 0])
    hi = it.hi.copy()
    hi[rows, 0] = mid
    lo_b = it.lo[rows].copy()
    lo_b[:, 0] = mid
    out = cr._Items(
        np.concatenate([it.node, it.node[rows]]),
        np.concatenate([it.pair, it.pair[rows]]),
        np.concatenate([it.piece, it.piece[rows]]),
        np.concatenate([it.lo, lo_b]),
        np.concatenate([hi, it.hi[rows]]),
    )
    out.vert = cr._child_vertices(fr, nodes, it, vert, rows, np.zeros(len(rows), np.int64), mid)
    low = cr._child_lower(fr, nodes, out, np.concatenate([lam, lam[rows]]))
    n = len(out)
    g3, g9 = np.linspace(0, 1, 3), np.linspace(0, 1, 9)
    grid = np.array(np.meshgrid(g3, g3, g9, indexing="ij")).reshape(3, -1).T
    b = cr.quarters(nodes)[4 * out.node[:, None] + np.arange(4)][:, :, None, :]
    R1 = b[..., 0] + grid[None, None, :, 0] * (b[..., 2] - b[..., 0])
    r1 = b[..., 1] + grid[None, None, :, 1] * (b[..., 3] - b[..., 1])
    lam_u = out.lo[:, 0, None, None] + grid[None, None, :, 2] * (out.hi - out.lo)[:, 0, None, None]
    lam_u = np.broadcast_to(lam_u, R1.shape)
    vals = _true_g(
        p, pairs[out.pair], out.piece, R1.reshape(n, -1), r1.reshape(n, -1), lam_u.reshape(n, -1)
    ).reshape(n, 4, -1)
    smallest = vals.min(axis=2)
    known = np.isfinite(low)
    assert known.all()
    assert (low <= smallest + 1e-12 * (1 + smallest)).all(), np.argwhere(low > smallest)[:3]


@pytest.mark.slow
def test_long_path_against_the_truth() -> None:
    # 10 moves (the pose cells' subdivision) on the corner of the demo robot where the
    # base pairs, the platform pairs and a joint against the other leg's axis meet.
    p = problem_of(ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + walk(10, 7) + clearance(0.05))
    assert len(pieces(p)) > cr.HULL_PIECES
    tol = 2e-3
    region = correct_region(p, tol)
    assert region.method == "certified contour"
    assert 0 < region[None].area < 0.0625
    assert_promise(region[None], p, tol, 11, count=30)


def test_shared_vertices_change_no_answer(monkeypatch: pytest.MonkeyPatch) -> None:
    # The subdivision with the children's vertices shared and looked ahead, against the
    # same subdivision evaluating every child's items itself: the same region, fewer
    # items evaluated.
    from gough_design.certify.contour import ContourStats

    p = problem_of(ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + walk(10, 8) + clearance(0.05))
    assert len(pieces(p)) > cr.HULL_PIECES
    tol = 4e-3
    pairs = pair_list(6, "all")

    def region(stats: ContourStats) -> object:
        return cr.clearance_region(p, 0.05, pairs, p.plane.bounds, tol, stats)

    st_on, st_off = ContourStats(), ContourStats()
    on = region(st_on)
    monkeypatch.setattr(cr, "SHARE_VERTICES", False)
    off = region(st_off)
    assert on.area > 0  # type: ignore[attr-defined]
    assert abs(on.area - off.area) <= 1e-9 * off.area  # type: ignore[attr-defined]
    assert on.symmetric_difference(off).area <= 1e-9 * off.area  # type: ignore[attr-defined]
    assert st_on.evaluations < st_off.evaluations


def pressed(moves: int, seed: int, step: float = 0.08, half: float = 0.05) -> str:
    """A walk of large steps clipped to a small box: most moves pressed against its faces,
    edges and corners (repeated along axis-parallel lines, zero-length at a corner),
    then a move repeated backwards and a point on another move."""
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.normal(0, step, (moves + 1, 3)), axis=0)
    pts = np.clip(pts, -half, half) + np.array([0.0, 0.0, 1.05])
    segs = list(zip(pts[:-1], pts[1:], strict=True))
    segs.append((pts[3], pts[2]))
    segs.append((pts[5], pts[5]))
    # A point inside a move along an axis-parallel line (if any), and one off every move.
    for a, b in segs:
        if (a == b).sum() == 2:
            segs.append((0.5 * (a + b), 0.5 * (a + b)))
            break
    far = pts[0] + np.array([0.0, 0.0, 2.5 * half + 0.01])
    segs.append((far, far))
    return "".join(f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\n" for a, b in segs)


def _off(points: Array, starts: Array, ends: Array) -> Array:
    """The test's distance of each point (n, 3) to the nearest of the segments."""
    d = ends - starts  # (m, 3)
    rel = points[:, None] - starts[None]
    dd = np.einsum("mk,mk->m", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dd > 0, np.einsum("nmk,mk->nm", rel, d) / dd, 0.0)
    t = np.clip(t, 0.0, 1.0)
    out: Array = np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1)
    return out


def test_union_of_pieces_keeps_every_pose_and_no_other() -> None:
    # _union_of_pieces: fewer segments, the same platform orientation, and the same
    # union of poses: every point sampled on the problem's moves lies on a segment of
    # the reduced frame and every point sampled on those lies on a move (the test's own
    # point-to-segment distances).
    p = problem_of(ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + pressed(60, 4) + clearance(0.05))
    red = _assert_same_poses(p)
    assert len(red.is_box) < 0.7 * len(pieces(p))


@given(
    moves=st.integers(5, 40),
    seed=st.integers(0, 2**16),
    step=st.floats(0.002, 0.2),
    half=st.sampled_from([0.003, 0.02, 0.1, 1.0]),
)
def test_union_of_pieces_keeps_the_poses_of_any_pressed_walk(
    moves: int, seed: int, step: float, half: float
) -> None:
    # Walks of any step against boxes of any size (none pressed, some, nearly all moves
    # at a corner): the reduced frame's poses are the moves' (the test's distances).
    p = problem_of(
        ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + pressed(moves, seed, step, half) + clearance(0.05)
    )
    red = _assert_same_poses(p)
    assert len(red.is_box) <= len(pieces(p))


def _assert_same_poses(p: Problem) -> Frame:
    """The reduced frame of ``p``, its poses checked against the moves' both ways."""
    fr = clearance_frame(p, pair_list(6, "all"))
    red = cr._union_of_pieces(fr)
    pcs = pieces(p)
    starts = np.array([pc.start for pc in pcs], float)
    ends = np.array([pc.end for pc in pcs], float)
    r_start, r_end = red.start, red.start + red.M[:, :, 0]
    assert (red.M[:, :, 1:] == 0).all()
    lam = np.linspace(0.0, 1.0, 17)
    on_moves = (starts[:, None] + lam[None, :, None] * (ends - starts)[:, None]).reshape(-1, 3)
    on_red = (r_start[:, None] + lam[None, :, None] * (r_end - r_start)[:, None]).reshape(-1, 3)
    assert _off(on_moves, r_start, r_end).max() <= 1e-12
    assert _off(on_red, starts, ends).max() <= 1e-12
    np.testing.assert_array_equal(red.w, np.broadcast_to(fr.w[0], red.w.shape))
    assert red.scale == fr.scale
    np.testing.assert_allclose(red.col2[:, 0], np.sum((r_end - r_start) ** 2, axis=1))
    return red


def _pressed_problem() -> Problem:
    return problem_of(ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + pressed(20, 0) + clearance(0.05))


def test_union_of_pieces_changes_the_region_within_the_tolerance(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The region on a pressed walk with its pieces reduced (24 pieces to 14, still the
    # pose cells' subdivision) against the region on every move: within the tolerance
    # of each other (each is within it of the true boundary).
    p = _pressed_problem()
    pairs = pair_list(6, "all")
    fr = clearance_frame(p, pairs)
    assert cr.HULL_PIECES < len(cr._union_of_pieces(fr).is_box) < len(fr.is_box)
    tol = 4e-3
    on, off = _with_and_without_union(p, pairs, monkeypatch, tol)
    assert abs(on.area - off.area) <= 2 * tol * off.length  # type: ignore[attr-defined]


@pytest.mark.slow
def test_union_of_pieces_against_the_truth() -> None:
    # The region on the pressed walk (its pieces reduced) keeps the promise against the
    # truth on the problem's own moves.
    p = _pressed_problem()
    tol = 2e-3
    region = correct_region(p, tol)
    assert region.method == "certified contour"
    assert 0 < region[None].area < 0.0625
    assert_promise(region[None], p, tol, 11, count=30)


def test_union_of_pieces_per_orientation_and_boxes_kept() -> None:
    # The same moves at two platform orientations are different poses: each orientation
    # is reduced apart (the same count each), a box of poses is kept as it is, and each
    # orientation's poses are its moves' (the test's distances).
    walk_text = pressed(30, 2)
    turned = walk_text.replace("\n[[segment]]", "\neuler_deg = [0, 0, 10]\n[[segment]]")
    turned += "euler_deg = [0, 0, 10]\n"
    box = "[[box]]\nmin = [-0.05, -0.05, 1.0]\nmax = [0.05, 0.05, 1.1]\neuler_deg = [0, 0, 5]\n"
    p = problem_of(
        ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + walk_text + turned + box + clearance(0.05)
    )
    fr = clearance_frame(p, pair_list(6, "all"))
    red = cr._union_of_pieces(fr)
    pcs = pieces(p)
    solid = [k for k, pc in enumerate(pcs) if pc.solid]
    assert len(solid) == 1 and red.is_box.sum() == 1
    b = int(np.flatnonzero(red.is_box)[0])
    np.testing.assert_array_equal(red.start[b], fr.start[solid[0]])
    np.testing.assert_array_equal(red.M[b], fr.M[solid[0]])
    np.testing.assert_array_equal(red.w[b], fr.w[solid[0]])
    counts = []
    for turn in (0.0, 10.0):
        mine = [
            k
            for k, pc in enumerate(pcs)
            if not pc.solid and np.allclose(np.asarray(pc.rotation, float), _yaw(turn), atol=1e-12)
        ]
        w_of = fr.w[mine[0]]
        assert all(np.array_equal(fr.w[k], w_of) for k in mine)
        kept = [
            k
            for k in range(len(red.is_box))
            if not red.is_box[k] and np.array_equal(red.w[k], w_of)
        ]
        starts = np.array([pcs[k].start for k in mine], float)
        ends = np.array([pcs[k].end for k in mine], float)
        r_start, r_end = red.start[kept], red.start[kept] + red.M[kept, :, 0]
        lam = np.linspace(0.0, 1.0, 17)
        on_moves = (starts[:, None] + lam[None, :, None] * (ends - starts)[:, None]).reshape(-1, 3)
        on_red = (r_start[:, None] + lam[None, :, None] * (r_end - r_start)[:, None]).reshape(-1, 3)
        assert _off(on_moves, r_start, r_end).max() <= 1e-12
        assert _off(on_red, starts, ends).max() <= 1e-12
        assert len(kept) < len(mine)
        counts.append(len(kept))
    assert counts[0] == counts[1]
    assert len(red.is_box) == 1 + sum(counts)


def _yaw(deg: float) -> Array:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    out: Array = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return out


def test_union_of_pieces_down_to_the_hulls(monkeypatch: pytest.MonkeyPatch) -> None:
    # Moves back and forth along one rail and a point on it: one piece, so the hulls'
    # subdivision (HULL_PIECES) instead of the pose cells'; the region within the
    # tolerance of the one on every move.
    rail = "".join(
        f"[[segment]]\nfrom = [{a}, 0.02, 1.05]\nto = [{b}, 0.02, 1.05]\n"
        for a, b in [(-0.05, 0.03), (0.03, -0.01), (-0.01, 0.05), (0.05, 0.0), (0.0, 0.0)] * 3
    )
    p = problem_of(ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + rail + clearance(0.05))
    pairs = pair_list(6, "all")
    fr = clearance_frame(p, pairs)
    assert len(fr.is_box) > cr.HULL_PIECES
    assert len(cr._union_of_pieces(fr).is_box) == 1
    _with_and_without_union(p, pairs, monkeypatch, 4e-3)


def _with_and_without_union(
    p: Any, pairs: Any, monkeypatch: pytest.MonkeyPatch, tol: float
) -> tuple[Any, Any]:
    """The region with its pieces reduced and on every move, within ``2 tol`` of each
    other in Hausdorff distance (each is within ``tol`` of the true boundary)."""
    on = cr.clearance_region(p, 0.05, pairs, p.plane.bounds, tol)
    monkeypatch.setattr(cr, "UNION_PIECES", False)
    off = cr.clearance_region(p, 0.05, pairs, p.plane.bounds, tol)
    assert 0 < on.area < 0.0625
    assert shapely.hausdorff_distance(on.boundary, off.boundary) <= 2 * tol
    return on, off
