"""The leg clearance's region on boxes of poses against the test's own verdicts on a grid.

The truth at a design: the smallest distance between every pair of legs' axes
over the box of positions, computed here: the segment to segment distance in
closed form (the lines' stationary point where inside the unit square, else the
four ends projected on the other segment, clamped) on a grid of 9^3 positions
of the box, the best positions refined by ``scipy.optimize.minimize`` over
``(s, t, position)``.  A design whose sampled clearance is below ``min`` is
infeasible for sure (a value reached); one whose sampled clearance is above
``min`` by a margin is feasible (the sampler is within the margin of the
minimum).  The region must hold the feasible designs and leave out the
infeasible ones, up to its tolerance.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import shapely
from scipy.optimize import minimize

from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem
from gough_design.region import correct_region

ROBOT = DEMO_TOML.split("[plane]")[0]
BOX_LO, BOX_HI, TURN = [0.0, 0.1, 1.0], [0.3, 0.4, 1.3], 20.0
BOX = f"[[box]]\nmin = {BOX_LO}\nmax = {BOX_HI}\neuler_deg = [0, 0, {TURN}]\n"


def seg_seg2(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Squared distances between segments p0 p1 and q0 q1 (rows of the last axis)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, c, b = (d1 * d1).sum(-1), (d2 * d2).sum(-1), (d1 * d2).sum(-1)
    e, f = (d1 * r).sum(-1), (d2 * r).sum(-1)

    def at(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        g = p0 + s[..., None] * d1 - q0 - t[..., None] * d2
        out: np.ndarray = (g * g).sum(-1)
        return out

    with np.errstate(divide="ignore", invalid="ignore"):
        det = a * c - b * b
        s = (b * f - c * e) / det
        t = (a * f - b * e) / det
        inside = (det > 1e-300) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
        best = np.where(inside, at(np.where(inside, s, 0), np.where(inside, t, 0)), np.inf)
        for end in (0.0, 1.0):
            s_ = np.full(a.shape, end)
            best = np.minimum(best, at(s_, np.where(c > 0, np.clip((b * s_ + f) / c, 0, 1), 0)))
            t_ = np.full(a.shape, end)
            best = np.minimum(best, at(np.where(a > 0, np.clip((b * t_ - e) / a, 0, 1), 0), t_))
    return best


def joints(R1: float, r1: float, P: np.ndarray):  # type: ignore[no-untyped-def]
    """Base joints (6, 3) and platform joints (n, 6, 3) at positions P (n, 3)."""
    u, w = DIRS
    A = R1 * u
    B = P[:, None, :] + r1 * w[None]
    return A, B


def _dirs() -> tuple[np.ndarray, np.ndarray]:
    # The robot's joint directions, the platform's turned by the box's euler_deg
    # [0, 0, TURN] (a turn about z, written here).
    p = parse_problem(tomllib.loads(DEMO_TOML))
    c, s = np.cos(np.radians(TURN)), np.sin(np.radians(TURN))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(p.robot.base_dirs, float), np.asarray(p.robot.platform_dirs, float) @ rot.T


DIRS = _dirs()
CL = '[[constraint]]\nkind = "leg_clearance"\nmin = 0.05\n'


def clearance_truth(R1: float, r1: float) -> float:
    """The smallest clearance over the box, sampled and refined (a value reached)."""
    lo, hi = np.array(BOX_LO), np.array(BOX_HI)
    g = np.linspace(0, 1, 9)
    y = np.array(np.meshgrid(g, g, g)).reshape(3, -1).T
    P = lo + y * (hi - lo)
    A, B = joints(R1, r1, P)
    pairs = [(i, j) for i in range(6) for j in range(i + 1, 6)]
    n = len(P)
    best = np.inf
    for i, j in pairs:
        d = seg_seg2(np.tile(A[i], (n, 1)), B[:, i], np.tile(A[j], (n, 1)), B[:, j])
        k = int(np.argmin(d))
        best_ij = float(d[k])
        if best_ij < 0.06**2:  # near min: refine (the others are far above it)

            def f(x: np.ndarray, i: int = i, j: int = j) -> float:
                Pk = (lo + x[2:] * (hi - lo))[None]
                Ak, Bk = joints(R1, r1, Pk)
                v = (1 - x[0]) * Ak[i] + x[0] * Bk[0, i] - (1 - x[1]) * Ak[j] - x[1] * Bk[0, j]
                return float(v @ v)

            for s0, t0 in ((0.5, 0.5), (1.0, 0.0), (0.0, 1.0)):
                res = minimize(
                    f, np.concatenate([[s0, t0], y[k]]), method="L-BFGS-B", bounds=[(0, 1)] * 5
                )
                best_ij = min(best_ij, float(res.fun))
        best = min(best, best_ij)
    return float(np.sqrt(best))


@pytest.mark.slow
def test_a_box_region_against_verdicts_on_a_grid() -> None:
    # A strip across the boundary where two platform joints bind over the whole box
    # (r1 about 0.1): the region must hold the designs sampled feasible and leave out
    # those sampled infeasible, within its tolerance.
    bounds = (0.3, 0.05, 0.7, 0.15)
    text = ROBOT + "[plane]\nR1 = [0.3, 0.7]\nr1 = [0.05, 0.15]\n" + BOX + CL
    tol = 5e-4
    region = correct_region(parse_problem(tomllib.loads(text)), tol)[None]
    area = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    assert region.is_valid and 0 < region.area < area
    inner = region.buffer(-tol)
    outer = region.buffer(tol)
    # Designs on both sides of the region's boundary, 4 tolerances away from it,
    # along lines of constant R1 (where a boundary crossing is), and random ones.
    designs = []
    for R1 in np.linspace(0.32, 0.68, 7):
        line = shapely.LineString([(R1, bounds[1]), (R1, bounds[3])])
        cut = line.intersection(region.boundary)
        for q in getattr(cut, "geoms", [cut]):
            if q.is_empty or q.geom_type != "Point":
                continue
            if bounds[1] + 0.01 < q.y < bounds[3] - 0.01:
                designs += [(R1, q.y - 4 * tol), (R1, q.y + 4 * tol)]
    assert len(designs) >= 8
    rng = np.random.default_rng(3)
    designs += list(
        zip(rng.uniform(bounds[0], bounds[2], 8), rng.uniform(bounds[1], bounds[3], 8), strict=True)
    )
    both = 0
    for R1, r1 in designs:
        d = clearance_truth(R1, r1)
        pt = shapely.Point(R1, r1)
        if d < 0.05:  # reached: infeasible for sure
            assert not inner.contains(pt), (R1, r1, d)
            both |= 1
        elif d > 0.05 * (1 + 1e-3):
            assert outer.contains(pt), (R1, r1, d)
            both |= 2
    assert both == 3  # both verdicts occur


@pytest.mark.slow
def test_a_box_is_drawn_at_a_coarse_tolerance() -> None:
    # Drawn, not refused, at 1e-2: valid, inside the rectangle, holding a design far
    # from the legs' contacts (large radii) and leaving out one with touching joints.
    text = ROBOT + "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n" + BOX + CL
    region = correct_region(parse_problem(tomllib.loads(text)), 1e-2)[None]
    assert region.is_valid
    assert 0 < region.area < 4.0
    assert not region.contains(shapely.Point(0.02, 1.0))  # base joints 0.01 apart
    d = clearance_truth(1.0, 1.0)
    assert (d > 0.06) == region.contains(shapely.Point(1.0, 1.0))


def test_the_sample_lines_of_a_box_read_the_whole_box() -> None:
    # A box's items stand for every position of the box: the working sets that the
    # sample lines and the small boxes read carry the whole cube of pose parameters
    # (an item with the first side alone, as a segment's, read an edge of the box:
    # its region was larger than the true one by up to 1e-3 at a tolerance of 2e-3).
    from gough_design.certify.clearance_region import _subdivide_hulls, clearance_frame
    from gough_design.certify.contour import ContourStats

    text = ROBOT + "[plane]\nR1 = [0.3, 0.7]\nr1 = [0.05, 0.15]\n" + BOX + CL
    p = parse_problem(tomllib.loads(text))
    fr = clearance_frame(p, [(i, j) for i in range(6) for j in range(i + 1, 6)])
    found = _subdivide_hulls(fr, 0.05**2, (0.3, 0.05, 0.7, 0.15), 1e-2, ContourStats())
    keys = found.keys + found.small_keys
    assert keys
    for _, _, lo, hi, _ in keys:
        np.testing.assert_array_equal(lo, 0.0)
        np.testing.assert_array_equal(hi, 1.0)
