"""conics.polylines: every conic type, drawn within tolerance, with no piece missing.

The truth is computed here, independently of the module:

* a vertex is on the curve when ``|q| / |grad q|`` (the first-order distance)
  is below 1e-9 of the rectangle's diagonal, or when Newton projection moves
  it by less than that (at singular points, where the gradient vanishes);
* a chord is within tolerance when points along it project onto the curve
  within tolerance (Newton projection gives a point of the curve, so the
  distance to it bounds the true distance from above);
* no piece is missing when every point of the curve found by solving the
  quadratic along dense horizontal and vertical lines is within tolerance of
  the polylines, and every cell of a fine grid where ``q`` changes sign has a
  polyline through or next to it;
* polylines are connected: a piece ending inside the rectangle ends exactly
  (bit for bit) where another piece ends, otherwise the arrangement sees a
  dangling curve and merges the faces on its two sides.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import shapely
from hypothesis import assume, given
from hypothesis import strategies as st

from gough_design.conics import polylines

Array = np.ndarray


def conic(a=0.0, b=0.0, c=0.0, d=0.0, e=0.0, f=0.0) -> Array:
    """``a x^2 + 2 b x y + c y^2 + 2 d x + 2 e y + f``."""
    return np.array([[a, b, d], [b, c, e], [d, e, f]], dtype=float)


def product(l1: tuple[float, float, float], l2: tuple[float, float, float]) -> Array:
    """The line pair ``(p x + q y + r)(s x + t y + u) = 0``."""
    A, B = np.array(l1, float), np.array(l2, float)
    return 0.5 * (np.outer(A, B) + np.outer(B, A))


def q_of(Q: Array, x: Array, y: Array) -> Array:
    X = np.stack(
        [np.asarray(x, np.longdouble), np.asarray(y, np.longdouble), np.ones_like(x, np.longdouble)]
    )
    Ql = Q.astype(np.longdouble)
    return np.einsum("i...,ij,j...->...", X, Ql, X)


def grad_of(Q: Array, x: Array, y: Array) -> Array:
    X = np.stack(
        [np.asarray(x, np.longdouble), np.asarray(y, np.longdouble), np.ones_like(x, np.longdouble)]
    )
    return 2 * np.einsum("ij,j...->i...", Q[:2].astype(np.longdouble), X)


def project(Q: Array, p: Array, steps: int = 80) -> Array:
    """Newton projection of points (N, 2) onto ``q = 0``; returns the feet (N, 2).

    Each step moves along the gradient to the zero of the linearisation; near a
    simple point this converges quadratically to a point of the curve next to
    p, near a singular point linearly.  Points with no real curve nearby keep
    moving; callers check ``q`` at the feet.
    """
    x = np.asarray(p, np.longdouble).copy()
    active = np.ones(len(x), bool)
    for _ in range(steps):
        xa = x[active]
        g = grad_of(Q, xa[:, 0], xa[:, 1])
        n2 = g[0] ** 2 + g[1] ** 2
        qv = q_of(Q, xa[:, 0], xa[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(n2 > 0, qv / n2, 0.0)
        move = (step * g).T
        x[active] = xa - move
        still = np.abs(move).max(axis=1) > 1e-19 * (1 + np.abs(xa).max(axis=1))
        active[np.flatnonzero(active)[~still]] = False
        if not active.any():
            break
    return np.asarray(x, float)


def ray_distance(Q: Array, p: Array, rays: int = 1440) -> Array:
    """The distance of points (N, 2) to the curve, by casting rays from each point.

    The nearest point of the curve lies on the ray from p towards it, so the
    smallest root ``|t|`` of ``q(p + t d(theta)) = 0`` over directions is the
    distance; it is refined by a golden-section search in theta.  Robust where
    Newton projection is not (saddles, singular points).  In long double: at
    a crossing of two lines q(p) is round-off, whose square root would
    otherwise pass for a distance.
    """
    p = np.atleast_2d(np.asarray(p, float)).astype(np.longdouble)
    Q2, b = Q[:2, :2].astype(np.longdouble), Q[:2, 2].astype(np.longdouble)
    C0 = q_of(Q, p[:, 0], p[:, 1])[:, None]
    Pb = p @ Q2 + b

    def nearest_root(theta: Array) -> Array:
        d = np.stack([np.cos(theta), np.sin(theta)], axis=-1)  # (N, K, 2)
        A = np.einsum("nki,ij,nkj->nk", d, Q2, d)
        B = np.einsum("nki,ni->nk", d, Pb)
        C = C0 * np.ones_like(A)
        disc = B * B - A * C
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = np.sqrt(np.maximum(disc, 0.0))
            qq = -(B + np.where(B >= 0, s, -s))
            r1 = np.where(np.abs(A) > 0, qq / A, np.inf)
            r2 = np.where(qq != 0, C / qq, np.where(C == 0, 0.0, np.inf))
        pos1 = np.where(r1 >= 0, r1, np.inf)
        pos2 = np.where(r2 >= 0, r2, np.inf)
        t = np.where(disc >= 0, np.minimum(pos1, pos2), np.inf)
        return np.asarray(np.nan_to_num(np.minimum(t, 1e300), nan=np.inf), float)

    theta = np.linspace(0, 2 * np.pi, rays, endpoint=False)[None, :] * np.ones((len(p), 1))
    theta = theta.astype(np.longdouble)
    t = nearest_root(theta)
    k = np.argmin(t, axis=1)
    best = t[np.arange(len(p)), k]
    lo = theta[np.arange(len(p)), k] - 2 * np.pi / rays
    hi = lo + 4 * np.pi / rays
    phi = (math.sqrt(5) - 1) / 2
    for _ in range(60):
        c, e = hi - phi * (hi - lo), lo + phi * (hi - lo)
        fc, fe = nearest_root(c[:, None])[:, 0], nearest_root(e[:, None])[:, 0]
        left = fc <= fe
        lo, hi = np.where(left, lo, c), np.where(left, e, hi)
        best = np.minimum(best, np.minimum(fc, fe))
    return best


def distance_to_curve(Q: Array, p: Array, scale: float, bound: float) -> Array:
    """The distance of points to the curve (inf if there is none), where it matters.

    Newton projection first (a point of the curve next to p, so an upper
    bound of the distance); where that is above ``bound``, ray casting decides.
    """
    p = np.atleast_2d(np.asarray(p, float))
    foot = project(Q, p)
    qs = np.asarray(np.minimum(np.abs(q_of(Q, foot[:, 0], foot[:, 1])), 1e300), float)
    g = np.asarray(grad_of(Q, foot[:, 0], foot[:, 1]), float)
    on = (
        qs
        <= 1e-14 * np.max(np.abs(Q)) * max(1.0, scale) ** 2 + np.hypot(g[0], g[1]) * 1e-13 * scale
    )
    d = np.where(on, np.hypot(*(foot - p).T), np.inf)
    redo = ~(d <= bound)
    if redo.any():
        d[redo] = np.minimum(d[redo], ray_distance(Q, p[redo]))
    return d


def backward_stable(Q: Array, p: Array) -> Array:
    """Points on the curve of a conic within 1e-14 of Q (relative, at their scale)."""
    scale = np.max(np.abs(Q)) * (1 + np.hypot(*np.asarray(p).T)) ** 2
    return np.asarray(np.abs(q_of(Q, p[:, 0], p[:, 1])), float) <= 1e-14 * scale


def curve_points(Q: Array, bounds: tuple[float, float, float, float], n: int = 1500) -> Array:
    """Points of the curve on n vertical and n horizontal lines across the rectangle."""
    x0, y0, x1, y1 = bounds
    out = []
    for axis in (0, 1):
        # Solve along lines of constant coordinate `axis` for the other one.
        P = Q if axis == 0 else Q[[1, 0, 2]][:, [1, 0, 2]]
        lo, hi, olo, ohi = (x0, x1, y0, y1) if axis == 0 else (y0, y1, x0, x1)
        s = np.linspace(lo, hi, n)
        A = np.full_like(s, P[1, 1])
        B = P[0, 1] * s + P[1, 2]
        C = (P[0, 0] * s + 2 * P[0, 2]) * s + P[2, 2]
        disc = B * B - A * C
        for sign in (-1.0, 1.0):
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                qq = -(B + np.copysign(np.sqrt(np.maximum(disc, 0)), B))
                roots = np.where(sign < 0, qq / A, C / qq)
                roots = np.where(np.abs(A) <= 1e-300, -C / (2 * B), roots)
            ok = (disc >= 0) & np.isfinite(roots) & (roots >= olo) & (roots <= ohi)
            pts = np.stack([s[ok], roots[ok]], axis=1)
            out.append(pts if axis == 0 else pts[:, ::-1])
    return np.concatenate(out) if out else np.zeros((0, 2))


def sign_changes_near(Q: Array, p: Array, r: float) -> Array:
    """Whether q takes both signs on the circle of radius r around each point."""
    theta = 2 * np.pi * np.arange(16) / 16
    ring = p[:, None, :] + r * np.stack([np.cos(theta), np.sin(theta)], -1)[None]
    s = np.asarray(q_of(Q, ring[..., 0], ring[..., 1]), float)
    return np.asarray((s.max(axis=1) > 0) & (s.min(axis=1) < 0))


def sign_change_cells(Q: Array, bounds: tuple[float, float, float, float], n: int = 160) -> Array:
    """Centres of grid cells whose corners see both signs of q (a curve crosses them)."""
    x0, y0, x1, y1 = bounds
    xs, ys = np.linspace(x0, x1, n + 1), np.linspace(y0, y1, n + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    s = np.sign(np.asarray(q_of(Q, X, Y), float))
    corners = np.stack([s[:-1, :-1], s[1:, :-1], s[:-1, 1:], s[1:, 1:]])
    change = (corners.max(axis=0) > 0) & (corners.min(axis=0) < 0)
    cx = 0.5 * (X[:-1, :-1] + X[1:, 1:])
    cy = 0.5 * (Y[:-1, :-1] + Y[1:, 1:])
    return np.stack([cx[change], cy[change]], axis=1)


def assert_drawn(
    Q: Array,
    bounds: tuple[float, float, float, float],
    tol: float,
    *,
    known: Array | None = None,
) -> list[Array]:
    """Every check of the module docstring, for one conic."""
    x0, y0, x1, y1 = bounds
    diag = math.hypot(x1 - x0, y1 - y0)
    lines = polylines([Q], bounds, tol)
    # The truth is computed from Q / max|Q| (the same curve): no underflow.
    if np.any(Q):
        Q = Q / np.max(np.abs(Q))
    assert all(line.ndim == 2 and line.shape[1] == 2 and len(line) >= 2 for line in lines)
    verts = np.concatenate(lines) if lines else np.zeros((0, 2))
    assert np.all(np.isfinite(verts))
    # Vertices on the curve, near the rectangle (curves run a little past it).
    if len(verts):
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        assert np.all(np.hypot(*(verts - centre).T) <= 1.5 * diag)
        g = grad_of(Q, verts[:, 0], verts[:, 1])
        qv = np.abs(q_of(Q, verts[:, 0], verts[:, 1]))
        with np.errstate(divide="ignore", invalid="ignore"):
            first_order = qv / np.hypot(g[0], g[1])
        off = ~(first_order < 1e-9 * diag)
        if off.any():
            d = distance_to_curve(Q, verts[off], diag, 1e-9 * diag)
            # Near a singular point (the crossing of a line pair, a double
            # line, the apex of a nearly degenerate hyperbola) the curve moves
            # by sqrt(eps) under round-off of Q: there a vertex must lie on the
            # curve of a conic within 1e-14 of Q instead (backward error).
            bad = ~((d < 1e-9 * diag) | backward_stable(Q, verts[off]))
            assert not bad.any(), (
                f"vertices off the curve: {verts[off][bad][:5].tolist()}, distances {d[bad][:5]}"
            )
    # Chords within tolerance of the curve.
    for line in lines:
        for t in (0.25, 0.5, 0.75):
            p = (1 - t) * line[:-1] + t * line[1:]
            d = np.where(backward_stable(Q, p), 0.0, distance_to_curve(Q, p, diag, tol))
            worst = int(np.argmax(d))
            assert d[worst] <= tol, f"chord point {p[worst]} at {d[worst]:.3e} > tol {tol:.3e}"
    # No missing piece.
    union = shapely.MultiLineString([line for line in lines]) if lines else None
    truth = curve_points(Q, bounds)
    # Points where q keeps its sign around (a point conic, a double line) bound
    # nothing; they must be drawn only when given as known points.
    truth = truth[sign_changes_near(Q, truth, tol / 4)]
    if known is not None:
        truth = np.concatenate([truth, known])
    if len(truth):
        assert union is not None, f"{len(truth)} curve points but no polyline"
        d = shapely.distance(union, shapely.points(truth))
        worst = int(np.argmax(d))
        assert d[worst] <= tol, f"curve point {truth[worst]} is {d[worst]:.3e} from the polylines"
    cells = sign_change_cells(Q, bounds)
    if len(cells):
        assert union is not None, "q changes sign but nothing is drawn"
        half = 0.5 * math.hypot((x1 - x0) / 160, (y1 - y0) / 160)
        d = shapely.distance(union, shapely.points(cells))
        assert np.all(d <= half + tol), f"sign change at {cells[np.argmax(d)]} with no curve near"
    # Connected: interior ends meet another end exactly.
    ends = [(k, line[i]) for k, line in enumerate(lines) for i in (0, -1)]
    inner = 1e-9 * diag
    for j, (k, e) in enumerate(ends):
        if not (x0 + inner < e[0] < x1 - inner and y0 + inner < e[1] < y1 - inner):
            continue
        mates = [m for i, (_, m) in enumerate(ends) if i != j and np.array_equal(m, e)]
        if not mates:
            gap = min(
                (float(np.max(np.abs(m - e))) for i, (_, m) in enumerate(ends) if i != j),
                default=math.inf,
            )
            raise AssertionError(
                f"piece {k} ends inside the rectangle at {e.tolist()}; nearest end {gap:.3e} away"
            )
    return lines


UNIT = (-1.0, -1.0, 1.0, 1.0)


def rot(Q: Array, degrees: float, centre: tuple[float, float] = (0.0, 0.0)) -> Array:
    """The conic turned by ``degrees`` about ``centre``."""
    t = math.radians(degrees)
    cx, cy = centre
    # x_old = R^T (x_new - c) + c
    R = np.array([[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]])
    T = np.eye(3)
    T[:2, :2] = R
    T[:2, 2] = np.array([cx, cy]) - R @ np.array([cx, cy])
    return T.T @ Q @ T


def line_points(p: tuple[float, float], d: tuple[float, float], bounds, n: int = 400) -> Array:
    """Points of the line p + t d inside the rectangle."""
    x0, y0, x1, y1 = bounds
    t = np.linspace(-10, 10, 200001)
    pts = np.array(p) + t[:, None] * np.array(d)
    inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
    pts = pts[inside]
    return pts[:: max(1, len(pts) // n)]


CASES: dict[str, tuple[Array, tuple[float, float, float, float], Callable[[], Array] | None]] = {
    "circle": (conic(1, 0, 1, f=-0.25), UNIT, None),
    "ellipse_inside": (
        rot(
            conic(1 / 0.09, 0, 1 / 0.25, -0.2 / 0.09, 0.1 / 0.25, 0.04 / 0.09 + 0.01 / 0.25 - 1),
            30,
            (0.2, -0.1),
        ),
        UNIT,
        None,
    ),
    "ellipse_crossing": (conic(1, 0.3, 4, -0.2, 0.1, -1.5), UNIT, None),
    "parabola": (conic(1, e=-0.5, f=-0.5), UNIT, None),
    "parabola_turned": (rot(conic(1, e=-0.5, f=-0.3), 65), UNIT, None),
    "hyperbola_one_branch": (conic(1, 0, -1, f=-0.25), (0.0, -1.0, 1.5, 1.0), None),
    "hyperbola_two_branches": (conic(1, 0, -1, f=-0.1), UNIT, None),
    "hyperbola_turned": (rot(conic(2, 0, -1, f=-0.05), 20), UNIT, None),
    "lines_crossing": (product((1, -1, 0), (1, 2, -0.3)), UNIT, None),
    "lines_crossing_at_the_centre": (product((1, -1, 0), (1, 1, 0)), UNIT, None),
    "lines_parallel": (product((1, 1, -0.5), (1, 1, 0.3)), UNIT, None),
    "lines_crossing_at_a_corner": (product((0, 1, 1), (1, 0, 1)), UNIT, None),
    "lines_nearly_parallel_1e-6_apart": (product((0, 1.14, 0), (1e-6, 2, 1e-6)), UNIT, None),
    "double_line": (
        product((1, -0.3, -0.1), (1, -0.3, -0.1)),
        UNIT,
        lambda: line_points((0.1, 0.0), (0.3, 1.0), UNIT),
    ),
    "single_line": (conic(d=1.0, e=-0.5, f=0.3), UNIT, None),
    "vertical_line": (conic(d=0.5, f=-0.1), UNIT, None),
    "empty": (conic(1, 0, 1, f=1), UNIT, None),
    "point_conic_at_origin": (conic(1, 0, 1), UNIT, None),
    "point_conic_off_centre": (conic(1, 0, 2, -0.2, -0.6, 0.04 + 0.18), UNIT, None),
    "near_degenerate_crossing": (
        product((1, -1, 0), (1, 2, -0.3)) + 1e-15 * np.diag([0, 0, 1.0]),
        UNIT,
        None,
    ),
    "near_degenerate_crossing_at_the_centre": (
        product((-0.156, -0.425, 0), (-0.156, -0.156, 0)) + 1e-15 * np.diag([0, 0, 1.0]),
        UNIT,
        None,
    ),
    "near_degenerate_parallel": (
        product((1, 1, -0.5), (1, 1, 0.3)) + 1e-15 * np.eye(3),
        UNIT,
        None,
    ),
    "near_double_line_two_close_lines": (
        product((1, -0.3, -0.1), (1, -0.3, -0.1)) - 1e-15 * np.diag([0, 0, 1.0]),
        UNIT,
        None,
    ),
    "near_double_line_empty": (conic(c=1.0, f=1e-12), UNIT, None),  # r1^2 = -1e-12
    "near_degenerate_circle": (conic(1, 1e-15, 1 + 1e-15, 1e-15, 0, -0.25), UNIT, None),
    "nearly_linear": (conic(1e-14, 0, 0, 0.5, -0.25, 0.1), UNIT, None),
    "circle_tangent_to_all_edges": (conic(1, 0, 1, f=-1), UNIT, None),
    "parabola_tangent_to_the_bottom": (conic(1, e=-0.5, f=-0.5), UNIT, None),
    "circle_tangent_inside_an_edge": (
        conic(1, 0, 1, 0, -0.5, 0.25 - 0.25),
        (-1.0, 0.0, 1.0, 2.0),
        None,
    ),
    "line_along_an_edge": (conic(e=0.5, f=-0.5), UNIT, None),  # r1 = 1
    "huge_coefficients": (1e150 * conic(1, 0.2, 2, -0.1, 0.3, -0.5), UNIT, None),
    "tiny_coefficients": (1e-150 * conic(1, 0.2, 2, -0.1, 0.3, -0.5), UNIT, None),
    "far_from_origin_not_square": (
        conic(1, 0, 1, -1000.25, 0, 1000.25**2 - 0.04),
        (1000.0, -3.0, 1000.5, 40.0),
        None,
    ),
    "hyperbola_far_from_origin": (
        conic(1, 0, -1, -2e3, 2.0, 1e6 - 1.0 - 0.01),
        (999.0, -0.5, 1001.0, 2.5),
        None,
    ),
}


# Known bugs of the module (see the report of the test suite): strict, so that a
# fix shows up as an unexpected pass.
KNOWN_BUGS = {
    "lines_nearly_parallel_1e-6_apart": "vertices of the line pair r1 (2 r1 + 1e-6 R1 + 1e-6) = 0 "
    "(two lines 1e-6 apart) are up to 2.5e-7 off the lines (conditioning allows 1e-10)",
}
# Known bugs that only a tolerance below the default shows.
KNOWN_TIGHT_BUGS = {**KNOWN_BUGS}


def cases(names: list[str], known: dict[str, str] = KNOWN_BUGS) -> list:
    return [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=known[n])) if n in known else n
        for n in names
    ]


@pytest.mark.parametrize("share", [1e-6, 1e-3])
@pytest.mark.parametrize("name", cases(list(CASES)))
def test_polylines(name: str, share: float) -> None:
    Q, bounds, known = CASES[name]
    x0, y0, x1, y1 = bounds
    tol = share * math.hypot(x1 - x0, y1 - y0)
    assert_drawn(Q, bounds, tol, known=known() if known else None)


TIGHT = [
    "circle",
    "double_line",
    "lines_nearly_parallel_1e-6_apart",
    "near_degenerate_crossing_at_the_centre",
    "ellipse_crossing",
    "hyperbola_two_branches",
    "lines_crossing",
    "lines_parallel",
    "near_degenerate_crossing",
    "lines_crossing_at_a_corner",
    "far_from_origin_not_square",
]


@pytest.mark.parametrize("name", cases(TIGHT, KNOWN_TIGHT_BUGS))
@pytest.mark.slow
def test_polylines_at_a_tight_tolerance(name: str) -> None:
    # 1e-9 of the diagonal: a user may ask for it (correct_region's tolerance).
    Q, bounds, known = CASES[name]
    x0, y0, x1, y1 = bounds
    assert_drawn(Q, bounds, 1e-9 * math.hypot(x1 - x0, y1 - y0), known=known() if known else None)


def test_subnormal_coefficient() -> None:
    # The circle R1^2 + (r1 - 2.2e-313)^2 = 1: a subnormal linear coefficient.
    Q = conic(1, 0, 1, 0, -2.2250738585e-313, -1.0)
    assert_drawn(Q, UNIT, 1e-5)


def test_no_real_point_draws_nothing() -> None:
    assert polylines([conic(1, 0, 1, f=1)], UNIT, 1e-6) == []
    assert polylines([conic(f=1.0)], UNIT, 1e-6) == []  # no curve at all


def test_conic_missing_the_rectangle_draws_nothing_inside() -> None:
    circle = conic(1, 0, 1, -3.0, 0.0, 9.0 - 0.25)  # centre (3, 0), radius 0.5
    lines = polylines([circle], UNIT, 1e-6)
    assert not lines or not shapely.MultiLineString(lines).intersects(shapely.box(*UNIT))


def test_several_conics_at_once_are_each_drawn() -> None:
    Qs = [CASES[k][0] for k in ("circle", "hyperbola_two_branches", "single_line")]
    together = polylines(Qs, UNIT, 1e-6)
    alone = [polylines([Q], UNIT, 1e-6) for Q in Qs]
    assert len(together) == sum(len(a) for a in alone)
    for Q in Qs:
        assert_drawn(Q, UNIT, 1e-6)


def test_scaling_the_matrix_does_not_change_the_drawing() -> None:
    Q = CASES["ellipse_crossing"][0]
    a = polylines([Q], UNIT, 1e-6)
    b = polylines([-3.7e20 * Q], UNIT, 1e-6)
    ua, ub = shapely.MultiLineString(a), shapely.MultiLineString(b)
    assert shapely.hausdorff_distance(ua, ub) <= 2e-6


# --- random conics -----------------------------------------------------------------------

coef = st.floats(-2.0, 2.0, allow_nan=False, allow_subnormal=False)


@given(st.tuples(coef, coef, coef, coef, coef, coef))
def test_random_conics(c: tuple[float, ...]) -> None:
    # Entries below 1e-30 of the largest are taken as zero, by design (they
    # move the curve by far less than any tolerance): x^2 + y^2 = 6e-189, a
    # circle of radius 8e-95, is the point conic x^2 + y^2 = 0, which bounds
    # nothing and is not drawn.  Found by the thorough profile.
    # Such entries are set to zero here rather than filtered out with
    # assume(): hypothesis draws many tiny floats, and filtering them failed
    # its filter_too_much health check in some runs of the full suite.
    big = max(abs(v) for v in c)
    c = tuple(0.0 if abs(v) < 1e-30 * big else v for v in c)
    assert_drawn(conic(*c), UNIT, 1e-5)


def test_circle_far_below_the_tolerance_is_not_drawn() -> None:
    assert polylines([conic(-1.0, 0.0, -1.0, 0.0, 0.0, 5.781132235610452e-189)], UNIT, 1e-5) == []


@given(
    st.tuples(coef, coef, coef),
    st.tuples(coef, coef, coef),
    st.sampled_from([0.0, 1e-15, -1e-15, 1e-9]),
)
def test_random_line_pairs_and_their_perturbations(l1, l2, eps: float) -> None:
    Q = product(l1, l2) + eps * np.diag([0.0, 0.0, 1.0])
    # Products of tiny coefficients underflow to subnormal entries (a known
    # bug with a test of its own, test_subnormal_coefficient).
    assume(np.all((Q == 0) | (np.abs(Q) > 1e-300)))
    assert_drawn(Q, UNIT, 1e-5)


@given(
    st.floats(-0.8, 0.8, allow_subnormal=False),
    st.floats(-0.8, 0.8, allow_subnormal=False),
    st.floats(0.05, 1.5),
    st.floats(0.05, 1.5),
    st.floats(0.0, 180.0, allow_subnormal=False),
)
def test_random_ellipses(cx: float, cy: float, a: float, b: float, degrees: float) -> None:
    Q = rot(
        conic(1 / a**2, 0, 1 / b**2, -cx / a**2, -cy / b**2, cx**2 / a**2 + cy**2 / b**2 - 1),
        degrees,
        (cx, cy),
    )
    assert_drawn(Q, UNIT, 1e-5)


@given(
    st.integers(0, 2**31 - 1),
    st.floats(0.001, 0.3),
)
def test_boundary_cells_never_miss_a_box_that_meets_the_boundary(seed: int, size: float) -> None:
    """The raster behind the near test is conservative: shapely is the judge."""
    from gough_design.conics import _BoundaryCells

    rng = np.random.default_rng(seed)
    # A region with a hole and a second part, some edges long, some tiny.
    angles = np.sort(rng.uniform(0, 2 * math.pi, 40))
    radii = rng.uniform(0.3, 1.0, 40)
    outer = shapely.Polygon(np.c_[radii * np.cos(angles), radii * np.sin(angles)])
    region = shapely.union(
        shapely.difference(outer.buffer(0), shapely.box(-0.1, -0.1, 0.1, 0.1)),
        shapely.box(1.5, -0.5, 1.6, 2.0),
    )
    lo = rng.uniform(-1.2, 1.8, (400, 2))
    hi = lo + rng.uniform(0, size, (400, 2))
    boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
    truth = shapely.intersects(boxes, region.boundary)
    found = _BoundaryCells(region).meets(lo, hi)
    assert not np.any(truth & ~found)
    # And it is a filter worth having: most boxes clear of the boundary are dropped.
    if (~truth).sum() > 100:
        assert (found & ~truth).sum() < 0.5 * (~truth).sum()
