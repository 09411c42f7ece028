"""The contour engine's working sets on a long path (``certify/pieceslack.py``).

Each graph box's designs are evaluated only on the moves whose items the
subdivision kept there.  A wrong working set (a binding move left out) moves
the boundary; so the region of a path of a few hundred moves, with one move
that binds hidden among them, is compared with a grid of exact verdicts
computed here from the contract's formulas alone (``AB = OC + Rot r1 v - R1 u``):

* under a path twist ``(v, omega)`` at a fixed orientation, B moves at
  ``V' = v + omega x r1 w`` all along the segment, and the leg speed
  ``X(lambda) . V' / |X(lambda)|`` with ``X = X0 + lambda d`` is stationary
  where ``(d.V') |X|^2 = (X.V') (X.d)``, a linear equation in ``lambda``: its
  largest modulus is at an end or at that root;
* a leg's length is convex along a segment: longest at an end, shortest at
  the foot of the perpendicular, clamped.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import load_problem
from gough_design.certify.contour import ContourStats, contour_region
from gough_design.certify.pieceslack import Pairs, PieceSlack
from gough_design.constraints.leg_stroke import LegStroke
from gough_design.constraints.leg_velocity import LegVelocity
from gough_design.problem import Problem, Segment

Array = NDArray[np.float64]

MOVES = 200
HIDDEN = 157  #: the move that binds the leg speed
FAR = 91  #: the move that binds the stroke (it reaches farther than the others)


def long_path(kinds: tuple[str, ...]) -> Problem:
    """A wandering path of MOVES segments, each turning a little (slow moves, all items),
    with one fast twist (HIDDEN) and one far excursion (FAR)."""
    rng = np.random.default_rng(7)
    pts = np.empty((MOVES + 1, 3))
    pts[0] = (0.0, 0.0, 1.05)
    for k in range(MOVES):
        step = rng.normal(size=3) * np.array([0.01, 0.01, 0.004])
        pts[k + 1] = np.clip(pts[k] + step, (-0.08, -0.08, 1.0), (0.08, 0.08, 1.1))
    end = pts[1:].copy()
    end[FAR] = pts[FAR] + np.array([0.12, -0.1, 0.1])
    segs = []
    for k in range(MOVES):
        euler = np.array([4 * np.sin(k / 17), 3 * np.cos(k / 23), 6 * np.sin(k / 31)])
        fast = k == HIDDEN
        segs.append(
            Segment(
                pts[k],
                end[k],
                euler,
                speed=0.3 if fast else 0.04,
                omega_deg_s=np.array([0.0, 10.0, 40.0]) if fast else rng.normal(size=3),
            )
        )
    base = load_problem("docs/examples/twists.toml")
    constraints: list = []
    if "leg_velocity" in kinds:
        constraints.append(LegVelocity(np.array([0.26]), np.zeros((0, 3)), along_path=True))
    if "leg_stroke" in kinds:
        constraints.append(LegStroke(max=0.3))
    return dataclasses.replace(base, segments=tuple(segs), constraints=tuple(constraints))


# --- the truth ---------------------------------------------------------------------


def true_slack(problem: Problem, R1: Array, r1: Array, skip: int | None = None) -> Array:
    """The largest slack over the legs and constraints at designs (N,): leg speed over its
    bound, stroke over its bound (move ``skip`` left out).  Arrays (design, move)."""
    segs = [s for k, s in enumerate(problem.segments) if k != skip]
    P0 = np.array([s.start for s in segs])
    d = np.array([s.end for s in segs]) - P0
    rot = np.stack(
        [Rotation.from_euler(s.euler_seq, s.euler_deg, degrees=True).as_matrix() for s in segs]
    )
    v = np.array([s.speed for s in segs])[:, None] * d / np.linalg.norm(d, axis=1)[:, None]
    om = np.radians(np.array([s.omega_deg_s for s in segs]))
    R1, r1 = R1[:, None, None], r1[:, None, None]
    out = np.full(R1.shape[0], -np.inf)
    for leg in range(problem.robot.legs):
        u = np.asarray(problem.robot.base_dirs[leg], float)
        w = rot @ np.asarray(problem.robot.platform_dirs[leg], float)  # (moves, 3)
        X0 = P0[None] - (R1 * u - r1 * w[None])  # (designs, moves, 3)
        X1 = X0 + d[None]
        dd = (d * d).sum(1)
        # lengths: longest at an end, shortest at the clamped foot
        t = np.clip(-(X0 * d).sum(2) / dd, 0.0, 1.0)
        near = np.linalg.norm(X0 + t[..., None] * d, axis=2).min(axis=1)
        far = np.maximum(np.linalg.norm(X0, axis=2), np.linalg.norm(X1, axis=2)).max(axis=1)
        # speeds: B moves at V' = v + omega x r1 w
        Vp = v[None] + r1 * np.cross(om, w)[None]
        x0a, x0d, x0x0 = (X0 * Vp).sum(2), (X0 * d).sum(2), (X0 * X0).sum(2)
        da = (Vp * d).sum(2)
        c0, c1 = da * x0x0 - x0a * x0d, da * x0d - x0a * dd
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(c1 != 0, -c0 / c1, 0.0)
        lam = np.where((lam > 0) & (lam < 1), lam, 0.0)
        top = np.zeros(out.shape)
        for lm in (0.0, 1.0, lam):
            X = X0 + np.asarray(lm)[..., None] * d
            speed = np.abs((X * Vp).sum(2)) / np.linalg.norm(X, axis=2)
            top = np.maximum(top, speed.max(axis=1))
        for c in problem.constraints:
            if c.kind == "leg_velocity":
                out = np.maximum(out, top - c.bound(leg))
            else:
                out = np.maximum(out, far - near - c.bound(leg))
    return out


def chunked(problem: Problem, R1: Array, r1: Array, skip: int | None = None) -> Array:
    """:func:`true_slack` by blocks of designs (bounded memory)."""
    return np.concatenate(
        [
            true_slack(problem, R1[i : i + 256], r1[i : i + 256], skip)
            for i in range(0, len(R1), 256)
        ]
    )


def assert_agrees(region, problem: Problem, truth, n: int, margin: float) -> None:  # type: ignore[no-untyped-def]
    """On an n x n grid the answer's verdict is the truth's, except at points within
    ``margin`` of the truth's boundary (a circle of that radius holds both verdicts)."""
    x0, y0, x1, y1 = problem.plane.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    X, Y = X.ravel(), Y.ravel()
    ok = truth(X, Y) <= 0
    got = shapely.contains_xy(region, X, Y) | shapely.intersects_xy(region, X, Y)
    bad = np.flatnonzero(ok != got)
    if len(bad):
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        PX = (X[bad, None] + margin * np.cos(ang)[None]).ravel()
        PY = (Y[bad, None] + margin * np.sin(ang)[None]).ravel()
        s = truth(PX, PY).reshape(len(bad), -1)
        near = (s.min(axis=1) <= 0) & (s.max(axis=1) >= 0)
        assert near.all(), f"{int((~near).sum())} grid points wrong away from the boundary"
    assert 0.02 < ok.mean() < 0.98  # the boundary crosses the grid


# --- the tests ---------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["leg_velocity", "leg_stroke"])
def test_hidden_move_binds(kind: str) -> None:
    """The hidden move changes the truth: a working set without it would be wrong."""
    p = long_path((kind,))
    skip = HIDDEN if kind == "leg_velocity" else FAR
    x0, y0, x1, y1 = p.plane.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, 30), np.linspace(y0, y1, 30))
    with_it = chunked(p, X.ravel(), Y.ravel()) <= 0
    without = chunked(p, X.ravel(), Y.ravel(), skip=skip) <= 0
    assert (with_it != without).mean() > 0.05


@pytest.mark.parametrize("kind", ["leg_velocity", "leg_stroke"])
@pytest.mark.slow
def test_long_path_region_against_exact_grid(kind: str) -> None:
    p = long_path((kind,))
    tol = 3e-3
    st = ContourStats()
    region = contour_region(p, None, tol, stats=st)
    assert region.is_valid
    assert st.graph > 0  # the curve was drawn in graph boxes, on their working sets

    def truth(R1: Array, r1: Array) -> Array:
        return chunked(p, R1, r1)

    assert_agrees(region, p, truth, 41, 2 * tol)


def test_pairs_over_every_move_are_the_kinds_slack() -> None:
    """On every move, the working-set slack is the constraints' own (to the bit)."""
    p = long_path(("leg_velocity", "leg_stroke"))
    ps = PieceSlack(p, None, [0, 1])
    n, legs = len(ps.pieces), p.robot.legs
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = p.plane.bounds
    R1, r1 = rng.uniform(x0, x1, 500), rng.uniform(y0, y1, 500)
    every = Pairs.build(
        1,
        legs,
        np.zeros(legs * n, np.int64),
        np.repeat(np.arange(legs), n),
        np.tile(np.arange(n), legs),
        ps.is_box,
    )
    box = np.zeros(len(R1), np.int64)
    np.testing.assert_array_equal(ps(R1, r1, box, every), ps.full(R1, r1))
    np.testing.assert_allclose(ps.full(R1, r1), chunked(p, R1, r1), rtol=0, atol=1e-12)


def test_a_box_without_the_hidden_move_misses_it() -> None:
    """Pairs choose the moves: without the binding one the slack is smaller there."""
    p = long_path(("leg_velocity",))
    ps = PieceSlack(p, None, [0])
    n, legs = len(ps.pieces), p.robot.legs
    keep = np.tile(np.arange(n), legs)
    leg = np.repeat(np.arange(legs), n)
    box = np.repeat([0, 1], [legs * n, legs * n])
    pc = np.concatenate([keep, np.where(keep == HIDDEN, 0, keep)])
    pairs = Pairs.build(2, legs, box, np.concatenate([leg, leg]), pc, ps.is_box)
    R1, r1 = np.full(200, 0.9), np.linspace(0.2, 1.8, 200)
    full = ps(R1, r1, np.zeros(200, np.int64), pairs)
    less = ps(R1, r1, np.ones(200, np.int64), pairs)
    assert np.all(less <= full)
    np.testing.assert_allclose(full, chunked(p, R1, r1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(less, chunked(p, R1, r1, skip=HIDDEN), rtol=0, atol=1e-12)
    assert np.any(less < full - 1e-3)
