"""The leg clearance over a piece of poses by two convex hulls, against sampling and SciPy.

The truths are computed here: the segment to segment squared distance in closed
form (the lines' stationary point where inside the unit square, else the four
ends projected on the other segment, clamped), on a dense grid of poses along a
segment (or in a box), then refined by ``scipy.optimize.minimize`` (L-BFGS-B,
bounded) over ``(s, t, pose)`` from the best grid points.  The exact engine's
value must be no worse than any value sampled (it is the minimum), be reached at
its witness (the test's own distance there), and its dual lower bound must be at
most the sampled minimum.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from scipy.optimize import minimize

from gough_design.certify.clearance_qp import piece_clearance

# --- independent truths ---------------------------------------------------------------------


def seg_seg2(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Squared distances between segments p0 p1 and q0 q1 (rows)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("nk,nk->n", d1, d1)
    c = np.einsum("nk,nk->n", d2, d2)
    b = np.einsum("nk,nk->n", d1, d2)
    e = np.einsum("nk,nk->n", d1, r)
    f = np.einsum("nk,nk->n", d2, r)
    best = np.full(len(p0), np.inf)

    def at(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        g = p0 + s[:, None] * d1 - q0 - t[:, None] * d2
        return np.einsum("nk,nk->n", g, g)

    with np.errstate(divide="ignore", invalid="ignore"):
        det = a * c - b * b
        s = (b * f - c * e) / det
        t = (a * f - b * e) / det
        inside = (det > 1e-300) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
        best = np.where(inside, at(np.where(inside, s, 0), np.where(inside, t, 0)), best)
        # Ends of one against the other segment: t = clamp((b s + f) / c), s fixed.
        for s_end in (0.0, 1.0):
            s_ = np.full(len(p0), s_end)
            t_ = np.where(c > 0, np.clip((b * s_ + f) / c, 0, 1), 0.0)
            best = np.minimum(best, at(s_, t_))
        for t_end in (0.0, 1.0):
            t_ = np.full(len(p0), t_end)
            s_ = np.where(a > 0, np.clip((b * t_ - e) / a, 0, 1), 0.0)
            best = np.minimum(best, at(s_, t_))
    return best


def legs(geom: dict, R1: float, r1: float, i: int, j: int, y: np.ndarray):  # type: ignore[no-untyped-def]
    """The joints of legs i, j at poses y (n, 3) of the piece: P = start + M y."""
    P = geom["start"] + y @ geom["M"].T
    Ai, Aj = R1 * geom["u"][i], R1 * geom["u"][j]
    Bi = P + r1 * geom["w"][i]
    Bj = P + r1 * geom["w"][j]
    n = len(y)
    return np.tile(Ai, (n, 1)), Bi, np.tile(Aj, (n, 1)), Bj


def sampled_minimum(geom: dict, R1: float, r1: float, i: int, j: int, box: bool) -> float:
    """The smallest squared distance over a grid of poses, refined by SciPy."""
    if box:
        g = np.linspace(0, 1, 11)
        y = np.array(np.meshgrid(g, g, g)).reshape(3, -1).T
    else:
        y = np.zeros((401, 3))
        y[:, 0] = np.linspace(0, 1, 401)
    d = seg_seg2(*legs(geom, R1, r1, i, j, y))
    best = float(d.min())
    dim = 3 if box else 1

    def f(x: np.ndarray) -> float:
        yy = np.zeros((1, 3))
        yy[0, :dim] = x[2:]
        Ai, Bi, Aj, Bj = legs(geom, R1, r1, i, j, yy)
        v = (1 - x[0]) * Ai + x[0] * Bi - (1 - x[1]) * Aj - x[1] * Bj
        return float(np.sum(v * v))

    for k in np.argsort(d)[:2]:
        starts = ((0.5, 0.5), (1.0, 0.0), (0.0, 1.0))
        if not box:
            starts += ((0.0, 0.0), (1.0, 1.0))
        for s0, t0 in starts:
            x0 = np.concatenate([[s0, t0], y[k, :dim]])
            res = minimize(f, x0, method="L-BFGS-B", bounds=[(0, 1)] * (2 + dim))
            best = min(best, float(res.fun))
    return best


def engine(geom: dict, R1: float, r1: float, i: int, j: int, box: bool):  # type: ignore[no-untyped-def]
    M = geom["M"][None]
    return piece_clearance(
        geom["u"],
        geom["w"][None],
        geom["start"][None],
        M,
        np.array([box]),
        np.array([[i, j]]),
        np.array([R1]),
        np.array([r1]),
        np.array([0]),
        np.array([0]),
    )


def witness_value(geom: dict, R1: float, r1: float, i: int, j: int, e) -> float:  # type: ignore[no-untyped-def]
    Ai, Bi, Aj, Bj = legs(geom, R1, r1, i, j, e.u[:1])
    s, t = float(e.s[0]), float(e.t[0])
    v = (1 - s) * Ai + s * Bi - (1 - t) * Aj - t * Bj
    return float(np.sum(v * v))


def agree(geom: dict, R1: float, r1: float, i: int = 0, j: int = 1, box: bool = False) -> None:
    e = engine(geom, R1, r1, i, j, box)
    truth = sampled_minimum(geom, R1, r1, i, j, box)
    scale = 1.0 + float(np.abs(geom["start"]).max() + np.abs(geom["M"]).max()) + R1 + r1
    atol = 1e-12 * scale**2
    upper, lower = float(e.upper[0]), float(e.lower[0])
    assert 0.0 <= lower <= upper + atol
    assert upper <= truth * (1 + 1e-9) + atol  # the minimum: no sample does better
    assert lower <= truth + atol
    assert upper - lower <= 1e-9 * upper + atol  # exact, to round-off
    np.testing.assert_allclose(witness_value(geom, R1, r1, i, j, e), upper, rtol=1e-9, atol=atol)
    assert 0.0 <= e.s[0] <= 1.0 and 0.0 <= e.t[0] <= 1.0


def geometry(u, w, start, M) -> dict:  # type: ignore[no-untyped-def]
    return {
        "u": np.asarray(u, float),
        "w": np.asarray(w, float),
        "start": np.asarray(start, float),
        "M": np.asarray(M, float),
    }


def circle(deg) -> np.ndarray:  # type: ignore[no-untyped-def]
    a = np.radians(np.asarray(deg, float))
    return np.column_stack([np.cos(a), np.sin(a), np.zeros(len(a))])


def segment(a, b) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    M = np.zeros((3, 3))
    M[:, 0] = np.subtract(b, a)
    return np.asarray(a, float), M


# --- cases ------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(12))
def test_random_segments_against_sampling(seed: int) -> None:
    rng = np.random.default_rng(seed)
    u = circle(rng.uniform(0, 360, 2))
    w = circle(rng.uniform(0, 360, 2))
    a = rng.uniform(-0.4, 0.4, 3) + [0, 0, 1.0]
    start, M = segment(a, a + rng.normal(0, 0.4, 3))
    agree(geometry(u, w, start, M), rng.uniform(0, 2), rng.uniform(0, 2))


@pytest.mark.parametrize(
    "name",
    ["parallel", "joints", "in_plane", "R1_zero", "r1_zero", "coincident", "crossing", "one_pose"],
)
def test_degenerate_geometry(name: str) -> None:
    u = circle([0.0, 40.0])
    w = circle([10.0, 30.0])
    start, M = segment([0.1, 0.0, 1.0], [0.3, 0.2, 1.2])
    R1, r1 = 1.0, 0.6
    if name == "parallel":  # every leg along P: B - A = P for w = u, r1 = R1
        w, r1 = u.copy(), R1
    elif name == "joints":  # the base joints nearest, far platform joints: s = t = 0
        u, w, R1, r1 = circle([0.0, 3.0]), circle([-60.0, 90.0]), 1.0, 1.0
    elif name == "in_plane":  # the segment in the plane of the two legs (z and x)
        u, w = circle([0.0, 180.0]), circle([0.0, 180.0])
        start, M = segment([-0.2, 0.0, 1.0], [0.4, 0.0, 1.3])
    elif name == "R1_zero":
        R1 = 0.0
    elif name == "r1_zero":
        r1 = 0.0
    elif name == "coincident":  # both legs from one base joint
        u = circle([25.0, 25.0])
    elif name == "crossing":  # legs crossing inside the workspace: distance 0
        u, w = circle([0.0, 90.0]), circle([180.0, 270.0])
        start, M = segment([-0.2, -0.2, 1.0], [0.2, 0.2, 1.0])
    elif name == "one_pose":
        M = np.zeros((3, 3))
    agree(geometry(u, w, start, M), R1, r1)


@pytest.mark.parametrize("seed", range(4))
def test_boxes_against_sampling(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    u = circle(rng.uniform(0, 360, 2))
    w = circle(rng.uniform(0, 360, 2))
    start = rng.uniform(-0.3, 0.3, 3) + [0, 0, 1.0]
    M = np.diag(rng.uniform(0.0, 0.4, 3))
    agree(geometry(u, w, start, M), rng.uniform(0, 2), rng.uniform(0, 2), box=True)


def test_a_flat_box_and_crossing_legs_in_a_box() -> None:
    # A box flat in z (two sides only), and a box where the legs cross (the origin
    # inside a hull: the faces' subsets alone would miss it).
    u, w = circle([0.0, 90.0]), circle([180.0, 270.0])
    agree(geometry(u, w, [-0.2, -0.2, 1.0], np.diag([0.4, 0.4, 0.0])), 1.0, 0.5, box=True)
    agree(geometry(u, w, [-0.2, -0.2, 0.9], np.diag([0.4, 0.4, 0.2])), 1.0, 1.0, box=True)


def test_a_cell_of_poses_is_its_sub_segment() -> None:
    # cells (lo, hi): the engine on a cell equals the engine on the sub-segment itself.
    rng = np.random.default_rng(5)
    u, w = circle([0.0, 35.0]), circle([20.0, 50.0])
    a = np.array([0.0, 0.1, 1.0])
    b = np.array([0.5, -0.3, 1.3])
    start, M = segment(a, b)
    for _ in range(5):
        lo, hi = np.sort(rng.uniform(0, 1, 2))
        s2, M2 = segment(a + lo * (b - a), a + hi * (b - a))
        whole = engine(geometry(u, w, s2, M2), 0.8, 0.7, 0, 1, False)
        cell = piece_clearance(
            u,
            w[None],
            start[None],
            M[None],
            np.array([False]),
            np.array([[0, 1]]),
            np.array([0.8]),
            np.array([0.7]),
            np.array([0]),
            np.array([0]),
            np.array([[lo, 0, 0]]),
            np.array([[hi, 0, 0]]),
        )
        np.testing.assert_allclose(cell.upper, whole.upper, rtol=1e-12, atol=1e-15)


@pytest.mark.slow
# The thorough profile's find: a segment 2.2e-16 long; the subset of its two end
# points (a rounding apart) read below the minimum and was chosen, 1.3e-4 above it.
@example(spacing=2.0, base=0.0, twist=1.0, R1=0.875, r1=1.0, dx=2.220446049250313e-16, dz=0.0)
@given(
    spacing=st.floats(0.5, 8.0),
    base=st.floats(0.0, 360.0),
    twist=st.floats(-60.0, 60.0),
    R1=st.floats(0.05, 2.0),
    r1=st.floats(0.05, 2.0),
    dx=st.floats(-0.5, 0.5),
    dz=st.floats(-0.3, 0.3),
)
def test_legs_in_close_pairs(
    spacing: float, base: float, twist: float, R1: float, r1: float, dx: float, dz: float
) -> None:
    # Two legs whose joints are a few degrees apart on both circles: nearly parallel,
    # nearly touching legs, the hardest case for the closest points.
    u = circle([base, base + spacing])
    w = circle([base + twist, base + twist + spacing])
    start, M = segment([-0.2, 0.1, 1.0], [-0.2 + dx, 0.1, 1.0 + dz])
    agree(geometry(u, w, start, M), R1, r1)


# --- the whole segment's kernel (six points, two tetrahedra) -----------------------------


def hull_min_norm(P: np.ndarray) -> float:
    """The squared distance from the origin to the convex hull of the rows of ``P``:
    SciPy's SLSQP on the simplex of weights, from every vertex and the centroid."""
    k = len(P)

    def f(w: np.ndarray) -> float:
        v = w @ P
        return float(v @ v)

    def grad(w: np.ndarray) -> np.ndarray:
        return 2.0 * P @ (w @ P)

    cons = [{"type": "eq", "fun": lambda w: np.sum(w) - 1.0, "jac": lambda w: np.ones(k)}]
    best = float(np.min(np.einsum("kc,kc->k", P, P)))
    for w0 in [*np.eye(k), np.full(k, 1.0 / k)]:
        res = minimize(
            f,
            w0,
            jac=grad,
            method="SLSQP",
            bounds=[(0.0, 1.0)] * k,
            constraints=cons,
            options={"ftol": 1e-15, "maxiter": 500},
        )
        w = np.clip(res.x, 0.0, None)
        w /= w.sum()
        best = min(best, f(w))
    return best


@pytest.mark.parametrize("seed", range(6))
def test_segment_kernel_against_slsqp(seed: int) -> None:
    # Six points as hull_vertices lays them out (hulls 0 1 2 3 and 0 1 4 5), random,
    # with degenerate rows: repeated points, a point at the origin, collinear points,
    # and a hull holding the origin.
    from gough_design.certify.clearance_qp import _TABLES, side_distances

    rng = np.random.default_rng(seed)
    V = rng.normal(size=(40, 6, 3))
    V[0, 3] = V[0, 2]
    V[1, 1] = V[1, 0]
    V[2, 1] = 0.0
    V[3, 2] = 0.5 * (V[3, 0] + V[3, 1])
    V[4, 4:] = V[4, 0] + np.outer([1.0, 2.0], V[4, 1] - V[4, 0])
    V[5, 3] = -(V[5, 0] + V[5, 1] + V[5, 2])  # the centroid of hull 0 at the origin
    V[6] *= 1e-3
    V[7, :, 2] = 0.0  # flat: every point in one plane
    best, low, theta = side_distances(V, _TABLES[2])
    hulls = ((0, 1, 2, 3), (0, 1, 4, 5))
    for n in range(len(V)):
        big = float(np.max(np.einsum("kc,kc->k", V[n], V[n])))
        atol = 1e-12 * big
        for h, pts in enumerate(hulls):
            truth = hull_min_norm(V[n, list(pts)])
            w = theta[n, h]
            assert np.all(w >= -1e-12) and abs(w.sum() - 1.0) < 1e-9
            assert np.all(w[[k for k in range(6) if k not in pts]] == 0.0)
            v = w @ V[n]
            np.testing.assert_allclose(best[n, h], v @ v, rtol=1e-12, atol=atol)  # reached
            assert best[n, h] <= truth * (1 + 1e-7) + atol  # the minimum
            assert 0.0 <= low[n, h] <= truth + atol  # a lower bound
            assert best[n, h] - low[n, h] <= 1e-8 * best[n, h] + atol  # exact to round-off


@pytest.mark.parametrize("seed", range(3))
def test_box_kernel_against_slsqp(seed: int) -> None:
    # A box's 18 points as hull_vertices lays them out (hulls 0 1 2..9 and 0 1 10..17:
    # the two axis points, then the 8 corners of a box of points), random, with
    # degenerate rows: a flat box (corners in pairs), a box of one point, a hull
    # holding the origin, and points near the origin.
    from gough_design.certify.clearance_qp import CUBE, hull_sides

    rng = np.random.default_rng(50 + seed)
    n = 16
    V = np.empty((n, 18, 3))
    V[:, :2] = rng.normal(size=(n, 2, 3))
    for h in range(2):
        corner = rng.normal(size=(n, 3))
        sides = rng.uniform(0.0, 1.0, (n, 3))
        V[:, 2 + 8 * h : 10 + 8 * h] = corner[:, None] + sides[:, None] * CUBE[None]
    V[0, 2:10] = V[0, 2:10] * [1.0, 1.0, 0.0]  # flat
    V[1, 10:18] = V[1, 10]  # one point
    V[2, 2:10] -= V[2, 2:10].mean(axis=0)  # the origin inside the box of hull 0
    V[3] *= 1e-3
    best, low, theta = hull_sides(V)
    hulls = ((0, 1, *range(2, 10)), (0, 1, *range(10, 18)))
    for k in range(n):
        big = float(np.max(np.einsum("kc,kc->k", V[k], V[k])))
        atol = 1e-12 * big
        for h, pts in enumerate(hulls):
            truth = hull_min_norm(V[k, list(pts)])
            w = theta[k, h]
            assert np.all(w >= -1e-12) and abs(w.sum() - 1.0) < 1e-9
            assert np.all(w[[q for q in range(18) if q not in pts]] == 0.0)
            v = w @ V[k]
            np.testing.assert_allclose(best[k, h], v @ v, rtol=1e-12, atol=atol)  # reached
            assert best[k, h] <= truth * (1 + 1e-7) + atol  # the minimum
            assert 0.0 <= low[k, h] <= truth + atol  # a lower bound
            assert best[k, h] - low[k, h] <= 1e-8 * best[k, h] + atol  # exact to round-off
