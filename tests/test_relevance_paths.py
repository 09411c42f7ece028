"""The filtered engine (relevance.py) on path velocities (``along_path``).

A path velocity is a per-segment velocity: ``speed * (to - from) / |to - from|``
on that segment only.  The truth is never the code under test: the filtered
region is compared with the engine run on every piece
(``region.plane_region``), and a long path's region with a grid of exact
pointwise worst cases written here from the contract's formulas.
"""

from __future__ import annotations

import dataclasses
import math
from unittest import mock

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry
from test_relevance import (
    _same,
    assert_matches_grid,
    cell_centres,
    grid_verdict,
    smooth_walk,
    walk_problems,
)

from gough_design import LegLength, LegVelocity, Problem, Segment, check, correct_region, relevance
from gough_design.region import plane_region, resolve_tolerance
from gough_design.testing import problems as fx
from gough_design.testing.strategies import problems as random_problems

Array = NDArray[np.float64]


def path_grid_verdict(problem: Problem, R1: Array, r1: Array) -> NDArray[np.bool_]:
    """Exact verdict with the path velocities: each segment's own speed along it, on it only.

    The global constraints come from :func:`test_relevance.grid_verdict`; for a
    segment with speed ``s`` and direction ``a`` the leg speed is
    ``s |AB.a| / |AB|``, largest at an end or where ``c0 + c1 lambda`` vanishes.
    """
    ok = grid_verdict(problem, R1, r1)
    for c in problem.constraints:
        if not (isinstance(c, LegVelocity) and c.along_path):
            continue
        for leg, (u, v) in enumerate(
            zip(problem.robot.base_dirs, problem.robot.platform_dirs, strict=True)
        ):
            bound = float(c.max[leg] if c.max.size > 1 else c.max[0])
            for s in problem.segments:
                d = s.end - s.start
                if not s.speed or not np.any(d):
                    continue
                a = d / np.linalg.norm(d)
                X0 = s.start[None] + r1[:, None] * (s.rotation @ v) - R1[:, None] * u
                ends = [X0, X0 + d]
                worst = np.max([np.abs(X @ a) / np.linalg.norm(X, axis=1) for X in ends], axis=0)
                x0a, x0d, x0x0 = X0 @ a, X0 @ d, np.einsum("ij,ij->i", X0, X0)
                c0 = (d @ a) * x0x0 - x0a * x0d
                c1 = (d @ a) * x0d - x0a * (d @ d)
                with np.errstate(divide="ignore", invalid="ignore"):
                    ls = -c0 / c1
                inside = (ls > 0) & (ls < 1)
                Xs = X0 + np.where(inside, ls, 0)[:, None] * d
                gs = np.abs(Xs @ a) / np.linalg.norm(Xs, axis=1)
                worst = np.where(inside, np.maximum(worst, gs), worst)
                ok &= s.speed * worst <= bound
    return ok


def speeds_of(n: int, seed: int, fast: float, share: float) -> list[float | None]:
    """Feeds: mostly slow (never binding), a share ``share`` of them fast, some none."""
    rng = np.random.default_rng(seed)
    out: list[float | None] = []
    for _ in range(n):
        x = rng.uniform()
        out.append(None if x < 0.1 else fast * rng.uniform(0.8, 1.2) if x < 0.1 + share else 0.2)
    return out


def path_problem(n: int, seed: int, constraints: tuple, fast: float = 0.5, share: float = 0.2):
    pts, euler = smooth_walk(n, seed=seed)
    speeds = speeds_of(n, seed, fast, share)
    segments = tuple(
        Segment(pts[k], pts[k + 1], euler[k], name=f"p.nc:{k + 10}", speed=speeds[k])
        for k in range(n)
    )
    return dataclasses.replace(fx.demo(), segments=segments, constraints=constraints)


@pytest.mark.slow
def test_long_path_with_path_velocities_matches_a_brute_force_grid() -> None:
    n = 400
    problem = path_problem(
        n,
        seed=4,
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True),
            LegLength(min=0.9, max=1.8),
        ),
        fast=0.27,
        share=0.5,
    )
    assert relevance.supported(problem)
    region = correct_region(problem)[None]
    tol = resolve_tolerance(problem, None)
    assert not region.is_empty
    R1, r1 = cell_centres(problem, 120)
    truth = path_grid_verdict(problem, R1, r1)
    # The path velocities cut the region (else this test would not test them).
    plain = grid_verdict(problem, R1, r1)
    assert (plain & ~truth).sum() > 30
    assert_matches_grid(problem, region, R1, r1, truth, tol)


@st.composite
def path_problems(draw: st.DrawFn) -> Problem:
    """A random problem on a short random walk whose segments have speeds, along_path on."""
    kinds = draw(
        st.sampled_from([("leg_velocity",), ("leg_velocity", "leg_length"), ("leg_velocity",)])
    )
    base = draw(random_problems(kinds=kinds, boxes="some"))
    n = draw(st.integers(9, 16))
    seed = draw(st.integers(0, 2**16))
    pts, euler = smooth_walk(n, seed=seed, step=draw(st.sampled_from([0.01, 0.04])))
    keep_global = draw(st.booleans())
    bound = draw(st.sampled_from([0.1, 0.2, 0.3]))
    given = next((c for c in base.constraints if isinstance(c, LegVelocity)), None)
    if keep_global and given is not None:
        bound = float(np.min(given.max))
    # Feeds around the bound: some bind, on a part of the plane.
    fast = bound * draw(st.sampled_from([0.9, 1.05, 1.3, 2.0]))
    share = draw(st.sampled_from([0.05, 0.3, 0.9]))
    speeds = speeds_of(n, seed, fast, share)
    segments = [Segment(pts[k], pts[k + 1], euler[k], speed=speeds[k]) for k in range(n)] + [
        dataclasses.replace(s, speed=draw(st.sampled_from([None, fast]))) for s in base.segments
    ]
    if not any(s.speed for s in segments):
        segments[0] = dataclasses.replace(segments[0], speed=fast)
    constraints = []
    for c in base.constraints:
        if isinstance(c, LegVelocity):
            c = LegVelocity(
                c.max if keep_global else bound,
                c.velocities if keep_global else [],
                along_path=True,
            )
        constraints.append(c)
    return dataclasses.replace(base, segments=tuple(segments), constraints=tuple(constraints))


@given(path_problems())
@pytest.mark.slow
def test_filtered_region_with_path_velocities_equals_the_engine_on_every_piece(
    problem: Problem,
) -> None:
    tol = resolve_tolerance(problem, 1e-5 * problem.plane.diagonal)
    for key in problem.plane_keys:
        whole = plane_region(problem, key, tol)
        filtered = relevance.filtered_region(problem, key, tol, plane_region)
        _same(filtered, whole, tol)


def test_a_working_set_without_speeds_is_its_global_velocities() -> None:
    """``restricted`` on pieces with no speed: no 'no segment has a speed' refusal."""
    problem = path_problem(
        30,
        seed=2,
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True), LegLength(max=1.8)),
    )
    slow = [k for k, s in enumerate(problem.segments) if not s.speed][:3]
    assert slow
    legs = range(problem.robot.legs)
    sub = relevance.restricted(problem, {leg: np.array(slow) for leg in legs})
    tol = resolve_tolerance(problem, None)
    got = plane_region(sub, None, tol)
    # The same pieces with the global velocity only, built as a plain problem.
    plain = dataclasses.replace(
        problem,
        segments=tuple(dataclasses.replace(problem.segments[k], speed=None) for k in slow),
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(max=1.8)),
    )
    _same(got, plane_region(plain, None, tol), tol)


def test_only_path_velocities_working_set_may_hold_no_fast_segment() -> None:
    """A path velocity and a length limit: most legs' working sets hold no fast segment."""
    problem = path_problem(
        120,
        seed=9,
        constraints=(LegVelocity(0.2, [], along_path=True), LegLength(min=0.9, max=1.8)),
        fast=0.3,
        share=0.03,
    )
    tol = resolve_tolerance(problem, None)
    whole = plane_region(problem, None, tol)
    _same(relevance.filtered_region(problem, None, tol, plane_region), whole, tol)


def test_check_with_path_velocities_reports_what_the_whole_loop_reports(monkeypatch) -> None:
    """``check`` on many pieces with ``along_path``: the same answer, names included."""
    problem = path_problem(
        80,
        seed=7,
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True),
            LegLength(min=0.9, max=1.8),
        ),
    )
    designs = [(1.8, 0.3), (1.2, 0.9), (0.4, 1.7), ([1.8, 1.7, 1.6, 1.5, 1.4, 1.3], 0.5)]
    fast = [check(problem, R1, r1) for R1, r1 in designs]
    monkeypatch.setattr(relevance, "SMALL", 10**9)
    whole = [check(problem, R1, r1) for R1, r1 in designs]
    assert fast == whole
    rows = [row for a in fast for row in a["constraints"] if row["kind"] == "leg_velocity"]
    assert any(row["velocity"] == "path" and "name" in row["pose"] for row in rows)


@given(
    st.one_of(path_problems(), walk_problems()),
    st.sampled_from([2, 3, 5]),
    st.sampled_from([0.0, 1.0, 1e9]),
    st.sampled_from([relevance.CHUNK, 40]),
)
@pytest.mark.slow
def test_groups_of_segments_prove_only_what_holds(
    problem: Problem, size: int, split: float, chunk: int
) -> None:
    """The tree of groups on small problems too (every pass grouped): still the engine's region.

    ``split`` 0: a group that fails passes the cell to its children at once;
    1e9: it splits the cell down to the depth limit first.  A chunk of 40
    pairs makes the queue split, join and drain its tiers in every order.
    """
    tol = resolve_tolerance(problem, 1e-5 * problem.plane.diagonal)
    with (
        mock.patch.object(relevance, "_GROUPS_FROM", 0),
        mock.patch.object(relevance, "_GROUP", size),
        mock.patch.object(relevance, "_SPLIT", split),
        mock.patch.object(relevance, "CHUNK", chunk),
        mock.patch.object(relevance, "_FULL", chunk // 2),
    ):
        for key in problem.plane_keys:
            whole = plane_region(problem, key, tol)
            filtered = relevance.filtered_region(problem, key, tol, plane_region)
            _same(filtered, whole, tol)


@st.composite
def cones(draw: st.DrawFn) -> tuple[Array, Array, bool, float, Array]:
    """Axes of a group (some spread, some flipped), levels (some inactive), leg vectors."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    m = draw(st.integers(1, 6))
    spread = draw(st.sampled_from([0.0, 1e-3, 0.1, 0.5, 2.0]))
    a0 = rng.normal(size=3)
    a = a0 + spread * rng.normal(size=(m, 3))
    a /= np.linalg.norm(a, axis=1)[:, None]
    two_sided = draw(st.booleans())
    if two_sided:
        a *= rng.choice([-1.0, 1.0], size=(m, 1))
        level = rng.uniform(0.05, 0.999, m)
        level[rng.uniform(size=m) < 0.3] = np.inf
    else:
        level = np.full(m, 0.0)
    max_deg = float(rng.uniform(1.0, 179.0))
    X = rng.normal(size=(400, 3))
    return a, level, two_sided, max_deg, X


@given(cones())
def test_a_cone_of_axes_bounds_every_member(case: tuple[Array, Array, bool, float, Array]) -> None:
    """Wherever the group's test holds, every member's own test holds (sampled leg vectors).

    Direct check of :func:`relevance._cone`'s lemma: the member's cosine is
    computed here from its own axis, never from the code under test.
    """
    a, level, two_sided, max_deg, X = case
    m = len(a)
    t = relevance._Cos(
        a,
        level if two_sided else math.cos(math.radians(max_deg)),
        two_sided,
        0,
        max_deg=max_deg if not two_sided else 180.0,
    )
    starts = np.array([0])
    gid = np.zeros(m, np.intp)
    ag, L = relevance._cone(t, a, level if two_sided else np.full(m, t.level), starts, gid)
    unit = X / np.linalg.norm(X, axis=1)[:, None]
    # Leg vectors near the group's axis (where the group's test is tight) as well.
    near = ag[0] + 0.3 * unit
    unit = np.r_[unit, near / np.linalg.norm(near, axis=1)[:, None]]
    gg = unit @ ag[0]
    holds = np.abs(gg) <= L[0] if two_sided else gg >= L[0]
    for p in range(m):
        gp = unit @ a[p]
        if two_sided:
            assert np.all(np.abs(gp[holds]) <= level[p] + 1e-12)
        else:
            assert np.all(np.degrees(np.arccos(np.clip(gp[holds], -1, 1))) <= max_deg + 1e-9)
    if not np.isfinite(level).any() and two_sided:
        assert L[0] == np.inf


def test_a_cone_of_equal_axes_keeps_the_level() -> None:
    """Collinear moves back and forth: one axis up to sign, the level barely moves."""
    a = np.array([[1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0]])
    level = np.array([0.5, 0.6, np.inf])
    t = relevance._Cos(a, level, True, 0)
    ag, L = relevance._cone(t, a, level, np.array([0]), np.zeros(3, np.intp))
    assert abs(abs(ag[0, 0]) - 1) < 1e-15
    assert 0.5 - 1e-9 < L[0] <= 0.5


def _pairs_on_pieces(problem: Problem, tol: float) -> int:
    """How many (piece, cell) pairs the proof evaluates on single pieces."""
    stack = relevance.stacked(problem)
    count = [0]
    real = relevance._values

    def counting(st_, *args, **kwargs):  # type: ignore[no-untyped-def]
        if st_ is stack:
            count[0] += len(args[3])
        return real(st_, *args, **kwargs)

    with mock.patch.object(relevance, "_values", counting):
        relevance.filtered_region(problem, None, tol, plane_region)
    return count[0]


def feed_walk(n: int) -> Problem:
    """An ``n``-segment walk, a tenth of it at binding feeds; a global velocity, leg lengths."""
    return path_problem(
        n,
        seed=4,
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True),
            LegLength(min=0.9, max=1.8),
        ),
        fast=0.27,
        share=0.1,
    )


@pytest.mark.slow
def test_groups_prove_most_of_a_long_path() -> None:
    """On a long walk the groups prove most segments: fewer single-segment proofs."""
    n = 600
    problem = feed_walk(n)
    tol = resolve_tolerance(problem, None)
    grouped = relevance.filtered_region(problem, None, tol, plane_region)
    with_groups = _pairs_on_pieces(problem, tol)
    with mock.patch.object(relevance, "_GROUPS_FROM", 10**9):
        alone = _pairs_on_pieces(problem, tol)
    assert with_groups < 0.5 * alone
    # Against the brute force on a grid (the whole engine on 600 segments is slow).
    R1, r1 = cell_centres(problem, 70)
    truth = path_grid_verdict(problem, R1, r1)
    assert 0 < truth.sum() < len(truth)
    differ = np.flatnonzero(truth != shapely.contains_xy(grouped, R1, r1))
    if len(differ):
        dist = shapely.distance(grouped.boundary, shapely.points(R1[differ], r1[differ]))
        assert dist.max() <= 5 * tol


def _most_waiting(n: int, chunk: int) -> tuple[int, int, BaseGeometry, BaseGeometry, float]:
    """The most cells the proof's queue holds at once on an ``n``-segment walk, and all it took.

    Also the filtered region with that chunk, the one with the default chunk,
    and the tolerance.
    """
    problem = feed_walk(n)
    tol = resolve_tolerance(problem, None)
    default = relevance.filtered_region(problem, None, tol, plane_region)
    most, total = [0], [0]
    real_push = relevance._Queue.push

    def push(self: relevance._Queue, cells: relevance._Cells) -> None:
        real_push(self, cells)
        total[0] += len(cells)
        most[0] = max(most[0], sum(self.size.values()))

    with (
        mock.patch.object(relevance, "CHUNK", chunk),
        mock.patch.object(relevance, "_FULL", chunk // 2),
        mock.patch.object(relevance._Queue, "push", push),
    ):
        small = relevance.filtered_region(problem, None, tol, plane_region)
    return most[0], total[0], small, default, tol


@pytest.mark.slow
def test_waiting_cells_stay_within_the_queues_bound() -> None:
    """The proof's waiting cells are bounded by the chunk size, not by pieces x cells.

    :class:`relevance._Queue` promises at most, per tier of the tree,
    ``_FULL + CHUNK (3 depth + 7)`` waiting pairs.  With a chunk of 64 the
    600-segment walk pushes over four times that bound in all, so a queue
    that held every piece's cells at once would break it.  The region is the
    one computed with the default chunk.
    """
    chunk, n = 64, 600
    most, total, small, default, tol = _most_waiting(n, chunk)
    _same(small, default, tol)
    tiers = math.ceil(math.log(n, relevance._GROUP)) + 1
    bound = tiers * (chunk // 2 + chunk * (3 * relevance._DEPTH + 7))
    assert total > 4 * bound
    assert most <= bound


@pytest.mark.slow
def test_a_long_path_reports_its_progress() -> None:
    """``correct_region(progress=...)``: shares rise from 0 to 1, each pass and leg named."""
    problem = feed_walk(300)
    seen: list[tuple[float, str]] = []
    region = correct_region(problem, progress=lambda share, text: seen.append((share, text)))
    shares = [s for s, _ in seen]
    assert shares == sorted(shares) and 0 <= shares[0] and seen[-1] == (1.0, "done")
    assert any("pass 2, leg 6/6" in text for _, text in seen)
    assert any("exact region" in text for _, text in seen)
    assert not region[None].is_empty
    _same(region[None], correct_region(problem)[None], resolve_tolerance(problem, None))


@pytest.mark.slow
def test_a_long_path_whose_one_binding_move_the_first_sample_skips() -> None:
    """More than 1,024 moves: the first pass tests a sample; the one fast move lies between.

    A single fast plunge among slow moves, path velocity only.  A pass that
    proved nothing of the unsampled moves must not end the loop with the whole
    rectangle.
    """
    n = 1025  # the first pass samples every second move; move 513 is not among them
    pts, euler = smooth_walk(n, seed=11)
    speeds: list[float | None] = [0.02] * n
    speeds[513] = 0.5
    segments = tuple(
        Segment(pts[k], pts[k + 1], euler[k], name=f"p.nc:{k + 1}", speed=speeds[k])
        for k in range(n)
    )
    problem = dataclasses.replace(
        fx.demo(), segments=segments, constraints=(LegVelocity(0.32, [], along_path=True),)
    )
    region = correct_region(problem)[None]
    R1, r1 = cell_centres(problem, 40)
    truth = path_grid_verdict(problem, R1, r1)
    assert 0.05 < 1 - truth.mean() < 0.95  # the fast move cuts the plane, not all of it
    assert_matches_grid(problem, region, R1, r1, truth, resolve_tolerance(problem, None))
