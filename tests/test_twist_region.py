"""Random Gough problems with twists: ``correct_region`` against a truth written here.

A ``leg_velocity`` with ``twists`` (omega in degrees per second) is drawn by the certified
contours (``certify/contour.py``).  The truth uses the contract's formulas alone
(/work/shared/problem-format.md), never the package's slack or ``check``:

* leg i's base joint ``A = R1 u``, platform joint ``B = C + Rot (r1 v)``; with a fixed
  orientation, under a twist ``(v, omega)`` (omega in rad/s) B moves at
  ``V' = v + omega x (Rot r1 v_i)`` whatever C is, so the leg speed is
  ``|(C - A') . V'| / |C - A'|`` with ``A' = R1 u - r1 Rot v_i``;
* it is sampled at 129 values of lambda along each segment and on a 21 x 21 grid of each
  face of each box (the largest ``|X . V'| / |X|`` over a convex set away from X = 0 is on
  its boundary: along the ray through an inside point the value does not change), and
  every sample within a few sampling errors of the bound is refined by SciPy
  (``minimize_scalar`` on the samples' neighbourhood, ``L-BFGS-B`` in the box).

A design of the grid that lies farther than three tolerances from the answer's boundary
(the rectangle's edges left out) and that the truth calls feasible, or infeasible, by a
clear slack must be in, or out of, the answer.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial.transform import Rotation

from gough_design import correct_region
from gough_design.constraints import LegVelocity
from gough_design.problem import Box, DesignPlane, Problem, Robot, Segment
from gough_design.testing.strategies import examples, twists

Array = NDArray[np.float64]

LAM = np.linspace(0.0, 1.0, 129)
_F = np.linspace(0.0, 1.0, 21)


def _faces() -> Array:
    """Points of the unit cube's six faces, a 21 x 21 grid on each, (6 * 441, 3)."""
    a, b = (x.ravel() for x in np.meshgrid(_F, _F))
    out = []
    for k in range(3):
        for side in (0.0, 1.0):
            t = np.empty((len(a), 3))
            t[:, k] = side
            t[:, (k + 1) % 3], t[:, (k + 2) % 3] = a, b
            out.append(t)
    return np.concatenate(out)


FACES = _faces()


def _dirs(problem: Problem, leg: int, euler: Array, seq: str) -> tuple[Array, Array]:
    u = np.asarray(problem.robot.base_dirs[leg], float)
    v = np.asarray(problem.robot.platform_dirs[leg], float)
    rot = Rotation.from_euler(seq, euler, degrees=True).as_matrix()
    return u / np.linalg.norm(u), rot @ (v / np.linalg.norm(v))


def _motions(c: LegVelocity) -> list[tuple[Array, Array]]:
    """(v, omega in rad/s) of every translation and twist of the constraint."""
    out = [(np.asarray(v, float), np.zeros(3)) for v in c.velocities]
    out += [(np.asarray(t[:3], float), np.radians(np.asarray(t[3:], float))) for t in c.twists]
    return out


def _speed(X: Array, V: Array) -> Array:
    return np.asarray(np.abs(np.sum(X * V, -1)) / np.linalg.norm(X, axis=-1))


def _pieces(problem: Problem) -> list[tuple[str, Array, Array, Array, str]]:
    out: list[tuple[str, Array, Array, Array, str]] = []
    for s in problem.segments:
        a = np.asarray(s.start, float)
        out.append(("segment", a, np.asarray(s.end, float) - a, s.euler_deg, s.euler_seq))
    for b in problem.boxes:
        lo = np.asarray(b.lo, float)
        out.append(("box", lo, np.asarray(b.hi, float) - lo, b.euler_deg, b.euler_seq))
    return out


def true_speed_slack(
    problem: Problem,
    legs: list[int],
    R1: Array,
    r1: Array,
    *,
    refine: bool = True,
    clear: float = math.inf,
) -> Array:
    """max over ``legs``, pieces and motions of (largest |leg speed| - the leg's bound).

    ``refine=False``: the samples alone (a lower bound), for drawing bounds.  The
    refinement stops at a design once its slack exceeds ``clear`` (its verdict known:
    refining only raises the value).
    """
    out = np.full(R1.shape, -np.inf)
    todo: list[tuple[float, int, str, Array, Array, Array, Array, int, float]] = []
    for c in problem.constraints:
        assert isinstance(c, LegVelocity)
        m = np.atleast_1d(c.max)
        for leg in legs:
            bound = float(m[leg] if m.size > 1 else m[0])
            for kind, P0, d, euler, seq in _pieces(problem):
                u, w = _dirs(problem, leg, euler, seq)
                Ap = R1[:, None] * u - r1[:, None] * w  # (N, 3)
                pts = P0 + (LAM[:, None] * d if kind == "segment" else FACES * d)  # (K, 3)
                for v, om in _motions(c):
                    Vp = v[None] + r1[:, None] * np.cross(om, w)[None]  # (N, 3)
                    vals = np.empty((len(R1), len(pts)))
                    for i in range(0, len(R1), 64):  # memory: 64 designs at a time
                        X = pts[None] - Ap[i : i + 64, None]
                        vals[i : i + 64] = _speed(X, Vp[i : i + 64, None])
                    k = np.argmax(vals, axis=1)
                    best = vals[np.arange(len(R1)), k]
                    out = np.maximum(out, best - bound)
                    # a sampling error far below these shares of |V'| (module docstring)
                    share = 2e-3 if kind == "segment" else 1e-2
                    near = best - bound > -share * np.linalg.norm(Vp, axis=1)
                    todo += [
                        (best[i] - bound, i, kind, P0, d, Ap[i], Vp[i], int(k[i]), bound)
                        for i in np.flatnonzero(near)
                    ]
    if refine:
        todo.sort(key=lambda t: -t[0])  # the likeliest to decide a design first
        for _, i, kind, P0, d, Ap_i, Vp_i, k, bound in todo:
            if out[i] <= clear:
                out[i] = max(out[i], _refine(kind, P0, d, Ap_i, Vp_i, k) - bound)
    return out


def _refine(kind: str, P0: Array, d: Array, Ap: Array, Vp: Array, k: int) -> float:
    if kind == "segment":
        h = LAM[1] - LAM[0]
        lo, hi = max(0.0, LAM[k] - h), min(1.0, LAM[k] + h)
        r = minimize_scalar(
            lambda lm: -float(_speed(P0 + lm * d - Ap, Vp)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12},
        )
        return float(-r.fun)
    r = minimize(
        lambda t: -float(_speed(P0 + t * d - Ap, Vp)),
        FACES[k],
        method="L-BFGS-B",
        bounds=[(0.0, 1.0)] * 3,
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    return float(-r.fun)


# --- random problems ----------------------------------------------------------------

_f = st.floats


def _fl(lo: float, hi: float) -> st.SearchStrategy[float]:
    return _f(lo, hi, allow_nan=False, allow_subnormal=False)


@st.composite
def _orientation(draw: st.DrawFn) -> tuple[list[float], str]:
    kind = draw(st.sampled_from(["none", "yaw", "tilt"]))
    if kind == "none":
        return [0.0, 0.0, 0.0], "xyz"
    if kind == "yaw":
        return [0.0, 0.0, draw(_fl(-180.0, 180.0))], "xyz"
    return [draw(_fl(-12.0, 12.0)) for _ in range(3)], draw(st.sampled_from(["xyz", "ZYX"]))


@st.composite
def _segment(draw: st.DrawFn) -> Segment:
    a = [draw(_fl(-0.5, 0.5)), draw(_fl(-0.5, 0.5)), draw(_fl(0.7, 1.4))]
    kind = draw(st.sampled_from(["any", "any", "point", "vertical"]))
    if kind == "point":
        b = list(a)
    elif kind == "vertical":
        b = [a[0], a[1], a[2] + draw(_fl(-0.1, 0.1))]
    else:
        b = [a[0] + draw(_fl(-0.4, 0.4)), a[1] + draw(_fl(-0.4, 0.4)), a[2]]
        b[2] = min(1.5, max(0.6, a[2] + draw(_fl(-0.3, 0.3))))
    euler, seq = draw(_orientation())
    return Segment(np.array(a), np.array(b), np.array(euler), seq)


@st.composite
def _box(draw: st.DrawFn) -> Box:
    lo = [draw(_fl(-0.5, 0.3)), draw(_fl(-0.5, 0.3)), draw(_fl(0.7, 1.2))]
    size = [draw(st.sampled_from([0.0, 0.05, 0.2, 0.4])) for _ in range(3)]
    euler, seq = draw(_orientation())
    return Box(lo, [x + s for x, s in zip(lo, size, strict=True)], euler, seq)


@st.composite
def twist_problems(draw: st.DrawFn) -> Problem:
    """1-3 legs (by angles, shared or per-leg planes), 0-2 segments and 0-1 box (at least
    one piece), a ``leg_velocity`` with 1-3 random twists (:func:`twists`) and sometimes a
    translation, its bound a quantile of the sampled worst speeds at 5 x 5 designs (so the
    region is mostly neither empty nor everything); or the degenerate "flat" draw: a pure
    translation ``v`` with a box, bound ``|v|`` exactly: wherever the line through A'
    along v meets the box the worst speed equals the bound, on an open set of designs (a
    twist without omega: the exact engine takes it; the same with a rotation about the
    leg's platform direction goes to the contours and costs minutes at 1e-3 of the
    diagonal on aac163a, bench/bench_flat_twist.py, so it is left out here).
    The rectangle holds R1 or r1 = 0 on an edge or inside, often."""
    legs = draw(st.integers(1, 3))
    base = [draw(_fl(0.0, 359.0)) for _ in range(legs)]
    how = draw(st.sampled_from(["random", "same"]))
    platform = list(base) if how == "same" else [draw(_fl(0.0, 359.0)) for _ in range(legs)]
    robot = Robot.from_angles(base, platform, draw(st.sampled_from(["shared", "per_leg"])))
    wR, wr = draw(_fl(0.3, 2.0)), draw(_fl(0.3, 1.6))
    R0 = draw(st.one_of(st.just(0.0), st.just(-wR / 2), _fl(-1.0, 1.0)))
    r0 = draw(st.one_of(st.just(0.0), st.just(-wr / 2), _fl(-1.0, 1.6 - wr)))
    plane = DesignPlane((R0, R0 + wR), (r0, min(1.6, r0 + wr)))
    flat = draw(st.integers(0, 5)) == 0
    segs = tuple(draw(st.lists(_segment(), min_size=0 if flat else 1, max_size=2)))
    boxes = (draw(_box()),) if flat or draw(st.booleans()) else ()
    if flat:
        s = draw(_fl(0.1, 1.0))
        v = [s * x for x in draw(st.sampled_from([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]]))]
        c = LegVelocity(s, twists=np.array([[*v, 0.0, 0.0, 0.0]]))
        return Problem(robot, plane, segments=segs, boxes=boxes, constraints=(c,))
    tw = np.array(draw(twists()))
    vel = np.array(draw(st.lists(st.sampled_from([[0.0, 0.0, 0.5], [0.3, -0.2, 0.1]]), max_size=1)))
    p = Problem(robot, plane, segments=segs, boxes=boxes, constraints=(LegVelocity(1.0, vel, tw),))
    X, Y = (g.ravel() for g in np.meshgrid(np.linspace(*plane.R1, 5), np.linspace(*plane.r1, 5)))
    bounds = []
    for leg in range(legs) if draw(st.booleans()) else [None]:
        speeds = true_speed_slack(
            p, list(range(legs)) if leg is None else [leg], X, Y, refine=False
        )
        bounds.append(max(1e-3, float(np.quantile(speeds + 1.0, draw(_fl(0.1, 0.9))))))
    c = LegVelocity(bounds[0] if len(bounds) == 1 else bounds, vel, tw)
    return dataclasses.replace(p, constraints=(c,))


# --- the property -------------------------------------------------------------------


def judge(problem: Problem, tol: float, n: int = 21) -> dict[str, float]:
    """Compare the answer with the truth on an n x n grid of each design plane; returns
    how many designs were judged and the area share of the answer (for reports)."""
    regions = correct_region(problem, tol)
    x0, y0, x1, y1 = problem.plane.bounds
    rect = shapely.box(x0, y0, x1, y1)
    X, Y = (g.ravel() for g in np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n)))
    c = problem.constraints[0]
    assert isinstance(c, LegVelocity)
    clear = 1e-6 * float(np.max(c.max))
    judged = 0
    for key, region in regions.items():
        assert region.is_valid, shapely.is_valid_reason(region)
        assert region.geom_type in ("Polygon", "MultiPolygon")
        assert region.difference(rect).area <= 1e-12 * rect.area
        legs = list(range(problem.robot.legs)) if key is None else [key - 1]
        s = true_speed_slack(problem, legs, X, Y, clear=clear)
        edges = shapely.buffer(rect.exterior, 1e-9 * problem.plane.diagonal)
        inner = shapely.difference(region.boundary, edges)
        dist = (
            np.full(X.shape, np.inf)
            if inner.is_empty
            else shapely.distance(shapely.points(X, Y), inner)
        )
        far = dist > 3 * tol
        got = np.asarray(shapely.intersects_xy(region, X, Y))
        out_wrong = far & (s < -clear) & ~got
        in_wrong = far & (s > clear) & got
        judged += int((far & (np.abs(s) > clear)).sum())
        assert not out_wrong.any(), (
            f"plane {key}: {int(out_wrong.sum())} feasible designs left out, e.g. "
            f"{list(zip(X[out_wrong][:3], Y[out_wrong][:3], s[out_wrong][:3], strict=True))}"
        )
        assert not in_wrong.any(), (
            f"plane {key}: {int(in_wrong.sum())} infeasible designs kept, e.g. "
            f"{list(zip(X[in_wrong][:3], Y[in_wrong][:3], s[in_wrong][:3], strict=True))}"
        )
    area = sum(r.area for r in regions.values()) / (rect.area * len(regions))
    return {"judged": judged, "area": area}


@pytest.mark.slow
@given(twist_problems())
def test_random_twist_problems(p: Problem) -> None:
    judge(p, 1e-3 * p.plane.diagonal)


def test_one_twist_problem() -> None:
    """A fixed draw (two legs, a segment and a box, a rotation and a twist) in the default
    run: the property's machinery on one problem, fast."""
    robot = Robot.from_angles([0.0, 130.0], [40.0, 170.0])
    plane = DesignPlane((0.0, 1.5), (-0.4, 1.2))
    seg = Segment(np.array([-0.2, 0.1, 1.0]), np.array([0.25, -0.1, 1.15]), np.array([0, 0, 10.0]))
    box = Box([-0.1, -0.1, 0.9], [0.1, 0.1, 1.0], [3.0, -2.0, 0.0])
    tw = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 30.0], [0.2, 0.1, 0.0, 10.0, -10.0, 0.0]])
    p = Problem(
        robot, plane, segments=(seg,), boxes=(box,), constraints=(LegVelocity(0.2, twists=tw),)
    )
    got = judge(p, 1e-3 * plane.diagonal)
    assert got["judged"] > 300
    assert 0.05 < got["area"] < 0.95


def test_the_truth_is_not_the_samples() -> None:
    """The refinement finds the worst pose between two samples: one leg at R1 = r1 = 0
    (A' = O), C on a segment along y at height 1, a translation v = (0, 0.3, 1): the leg
    is parallel to v (speed |v|, the closed form) half-way between two samples."""
    robot = Robot.from_angles([0.0], [0.0])
    plane = DesignPlane((0.0, 1.0), (0.0, 1.0))
    v = np.array([0.0, 0.3, 1.0])
    at = 76.5 / 128  # half-way between LAM[76] and LAM[77]
    start = np.array([0.0, 0.3 - at, 1.0])  # C(at) = (0, 0.3, 1), parallel to v
    seg = Segment(start, start + np.array([0.0, 1.0, 0.0]))
    p = Problem(robot, plane, segments=(seg,), constraints=(LegVelocity(1.0, [v]),))
    zero = np.array([0.0])
    sampled = true_speed_slack(p, [0], zero, zero, refine=False)[0] + 1.0
    refined = true_speed_slack(p, [0], zero, zero)[0] + 1.0
    vn = float(np.linalg.norm(v))
    assert sampled < vn * (1 - 1e-6)
    assert math.isclose(refined, vn, rel_tol=1e-12)


@pytest.mark.slow
@settings(max_examples=examples(8))
@given(twist_problems())
def test_the_sampling_error_is_inside_the_refined_band(p: Problem) -> None:
    """The truth refines every sample within 2e-3 |V'| (segments) or 1e-2 |V'| (boxes) of
    the bound and trusts the others: the samples must be that close to the largest speed.
    Checked against denser samples (4097 per segment, 81 x 81 per box face) at 5 x 5
    designs."""
    x0, y0, x1, y1 = p.plane.bounds
    X, Y = (g.ravel() for g in np.meshgrid(np.linspace(x0, x1, 5), np.linspace(y0, y1, 5)))
    c = p.constraints[0]
    assert isinstance(c, LegVelocity)
    fine_lam = np.linspace(0.0, 1.0, 4097)
    g = np.linspace(0.0, 1.0, 81)
    a, b = (x.ravel() for x in np.meshgrid(g, g))
    fine_faces = []
    for k in range(3):
        for side in (0.0, 1.0):
            t = np.empty((len(a), 3))
            t[:, k], t[:, (k + 1) % 3], t[:, (k + 2) % 3] = side, a, b
            fine_faces.append(t)
    fine_box = np.concatenate(fine_faces)
    for leg in range(p.robot.legs):
        for kind, P0, d, euler, seq in _pieces(p):
            u, w = _dirs(p, leg, euler, seq)
            Ap = X[:, None] * u - Y[:, None] * w
            coarse = P0 + (LAM[:, None] * d if kind == "segment" else FACES * d)
            fine = P0 + (fine_lam[:, None] * d if kind == "segment" else fine_box * d)
            share = 2e-3 if kind == "segment" else 1e-2
            for v, om in _motions(c):
                Vp = v[None] + Y[:, None] * np.cross(om, w)[None]
                for i in range(len(X)):
                    lo = _speed(coarse - Ap[i], Vp[i]).max()
                    hi = _speed(fine - Ap[i], Vp[i]).max()
                    assert hi - lo <= 0.25 * share * np.linalg.norm(Vp[i]) + 1e-15, (
                        kind,
                        leg,
                        X[i],
                        Y[i],
                        lo,
                        hi,
                    )
