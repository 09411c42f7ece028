"""The shortcuts in the proof by blocks of consecutive moves (relevance.py).

Three shortcuts, each tested against the answer without it:

- a group's chord may be the line through its ends moved to the middle of
  the members' offsets (:func:`relevance._shape`): every member's points lie
  within the radius of it, checked here on points sampled along each member
  with a distance written in the test;
- ``grow`` from ``|r1|`` over the cell instead of the whole plane
  (:meth:`relevance._Tier.grow_at`): every member's leg vector at designs in
  the cell lies within it of a chord's leg vector, checked the same way;
- the groups built once per pass for all legs (``_SHARED``).

End to end: long paths (more than the first pass's sample of 1,024 moves,
so the tree runs) where one hidden move binds, against a grid of exact
verdicts (``test_relevance``'s brute force) and against the region with
the three shortcuts off.
"""

from __future__ import annotations

import dataclasses
from typing import Any
from unittest import mock

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from test_relevance import _same, assert_matches_grid, cell_centres, grid_verdict, smooth_walk
from test_relevance_paths import path_grid_verdict

from gough_design import LegLength, LegVelocity, Problem, Segment, relevance
from gough_design.region import plane_region, resolve_tolerance
from gough_design.testing import problems as fx

Array = NDArray[np.float64]


def point_segment(q: Array, a: Array, b: Array) -> Array:
    """Distance from points ``q`` (n, 3) to the segment ``[a, b]`` (3,), written here."""
    d = b - a
    dd = float(d @ d)
    t = np.zeros(len(q)) if dd == 0 else np.clip((q - a) @ d / dd, 0.0, 1.0)
    return np.asarray(np.linalg.norm(a + t[:, None] * d - q, axis=1))


def runs(kind: str, m: int, seed: int) -> Array:
    """``m + 1`` points of a run of moves: walks, lines, arcs, zigzags, spikes, repeats."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, m + 1)[:, None]
    if kind == "walk":
        return smooth_walk(m, seed)[0]
    if kind == "line":
        return rng.normal(size=3) + t * rng.normal(size=3)
    if kind == "arc":
        r, a = rng.uniform(0.01, 1), rng.uniform(0.1, 6)
        return np.c_[r * np.cos(a * t), r * np.sin(a * t), 0.01 * t] + rng.normal(size=3)
    if kind == "zigzag":
        return np.c_[t, 0.01 * (np.arange(m + 1)[:, None] % 2), 0 * t]
    if kind == "spike":
        p = np.c_[t, 0 * t, 0 * t]
        p[rng.integers(0, m + 1), 2] = rng.uniform(1e-4, 0.1)
        return p
    if kind == "repeat":
        p = np.repeat(rng.normal(size=(1, 3)), m + 1, axis=0)
        p[rng.integers(0, m + 1)] += 1e-3 * rng.normal(size=3)
        return p
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["walk", "line", "arc", "zigzag", "spike", "repeat"])
@pytest.mark.parametrize("span", [2, 4, 16])
def test_a_groups_chord_holds_every_members_points(kind: str, span: int) -> None:
    """Every point of every member lies within the radius; the radius is attained at an end.

    And it is never more than the old chord's (first start to last end),
    both distances computed here on 33 points along each member.
    """
    for seed in range(4):
        m = 3 * span + 1  # the last group is short
        pts = runs(kind, m, seed)
        S, E = pts[:-1], pts[1:]
        starts = np.arange(0, m, span)
        gid = np.arange(m) // span
        last = np.minimum(starts + span, m) - 1
        lo, hi = np.minimum(S, E), np.maximum(S, E)
        start, end, radius = relevance._shape(S, E, S[starts], E[last], lo, hi, starts, gid)
        lam = np.linspace(0, 1, 33)[:, None]
        for g, a in enumerate(starts):
            b = min(a + span, m)
            along = np.concatenate([S[k] + lam * (E[k] - S[k]) for k in range(a, b)])
            far = point_segment(along, start[g], end[g]).max()
            assert far <= radius[g] * (1 + 1e-12) + 1e-15
            ends = np.r_[S[a:b], E[a:b]]
            assert point_segment(ends, start[g], end[g]).max() >= radius[g] * (1 - 1e-9) - 1e-15
            chord = point_segment(ends, S[a], E[b - 1]).max()
            assert radius[g] <= chord * (1 + 1e-12) + 1e-15


def test_grow_on_a_cell_holds_every_members_leg_vector() -> None:
    """``grow_at``: the members' leg vectors lie within it of the chord's, at designs in the cell.

    A walk with orientations turning (``w_p`` differ); cells low and high in
    ``r1`` (where ``|r1|`` over the cell is far below the plane's largest)
    and designs at the cell's corners and inside.  The leg vector of member
    ``p`` at ``P`` is ``P + r1 w_p - R1 u``; of the chord ``C + r1 w_g - R1 u``:
    their distance is that of ``P + r1 (w_p - w_g)`` to the chord.
    """
    problem = fx.demo()
    pts, euler = smooth_walk(300, seed=5)
    euler = euler * 4  # orientations turning 4 times as much as the walk's
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(300))
    problem = dataclasses.replace(problem, segments=segments)
    stack = relevance.stacked(problem)
    leg = 2
    W = np.einsum("nij,j->ni", stack.rotation, problem.robot.platform_dirs[leg])
    cover = relevance._Cover(shapely.box(*problem.plane.bounds), 1e-6)
    members = np.arange(stack.count)
    tiers = relevance._tree(stack, W, relevance._tests(problem, leg, stack), members, cover)
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = problem.plane.bounds
    lam = np.linspace(0, 1, 9)[:, None]
    tightest = 0.0
    for k, tier in enumerate(tiers[:3]):
        span = relevance._GROUP ** (k + 1)
        for _ in range(10):
            g = int(rng.integers(0, tier.count))
            hy = rng.uniform(0.001, 0.2) * (y1 - y0)
            cy = rng.uniform(y0 + hy, y1 - hy)
            grow = float(tier.grow_at(np.array([g]), np.array([abs(cy) + hy]))[0])
            assert grow <= tier.grow[g]
            r1 = np.r_[cy - hy, cy + hy, rng.uniform(cy - hy, cy + hy, 3)]
            for p in range(g * span, min((g + 1) * span, stack.count)):
                P = stack.start[p] + lam * (stack.end[p] - stack.start[p])
                # R1 u cancels: the same design for member and chord.
                Q = (P[None] + r1[:, None, None] * (W[p] - tier.W[g])).reshape(-1, 3)
                d = point_segment(Q, tier.stack.start[g], tier.stack.end[g]).max()
                assert d <= grow, (k, g, p, cy, hy)
                tightest = max(tightest, d / grow)
    assert tightest > 0.5  # the bound is not loose by orders of magnitude


# --- end to end: one hidden move binds ------------------------------------------------


def no_shortcuts() -> Any:
    """The three shortcuts off: the old chord, ``|r1|`` over the plane, a tree per leg."""

    def chord(
        S: Array, E: Array, A: Array, B: Array, lo: Array, hi: Array, starts: Array, gid: Array
    ) -> tuple[Array, Array, Array]:
        d = np.maximum(
            relevance._point_segment(S, A[gid], B[gid]), relevance._point_segment(E, A[gid], B[gid])
        )
        return A, B, np.maximum.reduceat(d, starts)

    return mock.patch.multiple(relevance, _shape=chord, _SHARED=2.0)


def hidden_fast_move(n: int, seed: int, speed: float, at: int) -> Problem:
    """A walk of slow moves and one fast one at ``at`` (odd: not in the first pass's sample)."""
    pts, euler = smooth_walk(n, seed=seed)
    speeds: list[float | None] = [0.02] * n
    speeds[at] = speed
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k], speed=speeds[k]) for k in range(n))
    return dataclasses.replace(
        fx.demo(),
        segments=segments,
        constraints=(LegVelocity(0.32, [], along_path=True), LegLength(0.9, 1.8)),
    )


def _regions(problem: Problem) -> tuple[shapely.Geometry, shapely.Geometry, float]:
    tol = resolve_tolerance(problem, None)
    fast = relevance.filtered_region(problem, None, tol, plane_region)
    with no_shortcuts(), mock.patch.object(relevance._Tier, "grow_at", lambda t, p, r: t.grow[p]):
        plain = relevance.filtered_region(problem, None, tol, plane_region)
    return fast, plain, tol


@pytest.mark.slow
def test_one_hidden_fast_move_in_a_long_path() -> None:
    """1,100 moves (the first pass samples every second one): one fast move at an odd index.

    Its speed is 0.1 % above the least at which it cuts any of the grid's
    correct designs (found by bisection on the grid), so it cuts a sliver and
    the groups holding it are proved or not on a small margin.  The slow
    moves (0.02 against a bound of 0.32) hold everywhere, so the truth is
    the grid's verdict of the global constraints and of the fast move alone.
    The region equals it and the region with the shortcuts off.
    """
    n, at = 1100, 2 * 311 + 1
    probe = hidden_fast_move(n, 3, 1.0, at)
    R1, r1 = cell_centres(probe, 40)
    base = grid_verdict(probe, R1, r1)

    def fast_ok(speed: float) -> NDArray[np.bool_]:
        one = dataclasses.replace(probe.segments[at], speed=speed)
        return path_grid_verdict(dataclasses.replace(probe, segments=(one,)), R1, r1)

    lo, hi = 0.32, 50.0
    for _ in range(30):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if (base & ~fast_ok(mid)).any() else (mid, hi)
    truth = base & fast_ok(1.001 * hi)
    assert 0 < (base & ~truth).sum() < 0.05 * len(truth)
    problem = hidden_fast_move(n, 3, 1.001 * hi, at)
    fast, plain, tol = _regions(problem)
    assert_matches_grid(problem, fast, R1, r1, truth, tol)
    _same(fast, plain, tol)


@pytest.mark.slow
def test_one_hidden_spike_in_a_long_path() -> None:
    """1,100 moves and one point pulled 4 cm out of the walk's box (two moves out and back).

    The spike binds (the longest legs and the steepest reach it); the groups
    holding it have their farthest point at the spike, where the chord's
    radius is attained (the bound is tight there).  The region equals the
    grid's verdicts and the region with the shortcuts off.
    """
    n = 1100
    pts, euler = smooth_walk(n, seed=21)
    pts[601] = [0.14, 0.14, 1.1]
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    problem = dataclasses.replace(
        fx.demo(),
        segments=segments,
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(0.9, 1.8)),
    )
    R1, r1 = cell_centres(problem, 40)
    truth = grid_verdict(problem, R1, r1)
    without = grid_verdict(
        dataclasses.replace(problem, segments=segments[:600] + segments[602:]), R1, r1
    )
    assert (without & ~truth).sum() >= 5  # the spike alone cuts some of the grid's designs
    fast, plain, tol = _regions(problem)
    assert_matches_grid(problem, fast, R1, r1, truth, tol)
    _same(fast, plain, tol)
    assert not fast.is_empty
