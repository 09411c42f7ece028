"""The correct region of ``rail_stroke``: convex pieces in closed form, certified.

A sliding leg ``i`` has its base joint at ``A = R1 u + s e`` on a rail of
direction ``e`` (unit), the platform joint at ``B = OC + r1 w`` (``w = Rot v``)
and a fixed length ``L``.  With ``D = B - R1 u = OC + M d``, ``M = [-u, w]``
and ``d = (R1, r1)``, the rail coordinates of a pose are the roots of the
monic quadratic ``p(s) = |D - s e|^2 - L^2`` (vertex ``a = e.D``); the high
branch is the larger root, the low branch the smaller.

**The reformulation** (no square root, no infinity).  For the high branch,
``s_high`` exists and lies in ``[min, max]`` if and only if

1. ``a <= max`` (else ``s_high > a > max``),
2. ``|D - max e| >= L`` (``p(max) >= 0``: ``max`` is not between the roots),
3. ``dist(D, rail) <= L`` with ``rail = {s e : min <= s <= max}`` (some
   point of the rail's stroke is within reach: ``min over [min, max] of p <= 0``),

up to the boundary.  The low branch is the mirror image (``a >= min`` and
``|D - min e| >= L``); a missing bound drops 1 and 2 on its side and leaves
the rail a ray.  Over a piece of the workspace at a fixed orientation ``D``
is ``P + M d`` for ``P`` in the piece, so:

1. is one half-plane of designs (``max`` of ``e.P`` over the piece);
2. says that ``Z = max e - M d`` is at least ``L`` from the piece (a
   segment or a box): the designs *outside* a convex set ``X``;
3. is convex in ``P``, so it holds on the piece iff at its ends (a box's
   corners): per vertex ``V`` the designs of a convex set
   ``K_V = {d : dist(V + M d, rail) <= L}``.

The leg's region is the half-planes and the ``K_V`` intersected, the ``X``
removed.  Its *slack* ``max(a - max, L - dist(Z, piece), dist(V + M d, rail) - L)``
(length units, 1-Lipschitz in ``D``) is continuous and its zero set is the
whole boundary, reach and stroke: :func:`rail_slack`.  The old slack (``s``
itself) has an infinite design gradient where a pose leaves the rail's
reach (``ds = dq / 2 sqrt(L^2 - q)``) and is ``+inf`` beyond: the contour
engine's gradient test failed on every box along that boundary, which it
then split down to the tolerance (12,707 small boxes at 1e-3).

**Drawing a convex set** ``{d : g(d) <= L}``, ``g = dist(A d + c, S)``
(:func:`_convex_polygons`): rays from an interior point, each boundary
point found by bisection of the convex ``g`` along the ray, its supporting
line from ``g``'s gradient.  Between two consecutive points the boundary
lies in the triangle of the chord and the two supporting lines; rays are
added until every triangle's height is at most ``eps``.  The chords make an
inner polygon, the supporting lines an outer one: the true set is between.

**The certificate** (:func:`rail_region`): ``F_in`` = inner ``K`` and
half-planes minus outer ``X``, ``F_out`` = outer ``K`` minus inner ``X``;
``F_in`` is inside the true region ``F`` and ``F`` inside ``F_out``.  The
answer is ``F_in``, accepted when no point of its boundary is deeper than
the tolerance in ``F_out`` (then every boundary point is within the
tolerance of the complement of ``F``, and of ``F`` itself: on its boundary)
and ``F_out`` minus ``F_in`` holds no disc of radius half the tolerance (no
part missed whose inradius exceeds the tolerance); else ``eps`` is halved.
Memory: each convex set keeps ``O(sqrt(size / eps))`` vertices per arc, the
boundary's own length over its chord length; no design box is kept.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .._types import Array
from ..errors import UnsupportedError
from ..problem import Branch
from .poses import leg_poses

if TYPE_CHECKING:
    from ..problem import Problem

__all__ = ["rail_region", "rail_slack"]


#: Rays a convex set starts with (then added where a triangle is too high).
START_RAYS = 64
#: Most boundary points of one convex set (the memory bound): beyond, bad input.
MAX_POINTS = 200_000
#: Most bisection steps along a ray (the root to ~1e-18 of the ray's length).
BISECTIONS = 62
#: Root accuracy along a ray, as a share of ``eps`` (added to each triangle's height).
ROOT_SHARE = 1e-6
#: Removed sets held before they are subtracted (memory: at most this many polygons).
CUT_CHUNK = 64
#: Rounds of quartering ``eps`` before the certificate gives up.
CERTIFY_ROUNDS = 6


# --- the sets -------------------------------------------------------------------------


@dataclass(frozen=True)
class _Dist:
    """``g(d) = dist(A d + c, S)``: S a segment (``lo`` + t ``disp``, t in [0, 1]), a
    box (``lo``..``hi``) or a rail (``t e``, ``t`` in [``tlo``, ``thi``], may be infinite)."""

    A: Array  #: (3, 2)
    c: Array  #: (3,)
    kind: str  #: "segment", "box" or "rail"
    lo: Array
    hi: Array  #: box: max corner; segment: its displacement; rail: its direction
    tlo: float = 0.0
    thi: float = 1.0

    def nearest(self, Y: Array) -> Array:
        """The point of S nearest each row of ``Y`` (N, 3)."""
        if self.kind == "box":
            out: Array = np.clip(Y, self.lo, self.hi)
            return out
        if self.kind == "segment":
            dd = float(self.hi @ self.hi)
            t = np.zeros(len(Y)) if dd == 0 else np.clip((Y - self.lo) @ self.hi / dd, 0.0, 1.0)
            near: Array = self.lo + t[:, None] * self.hi
            return near
        t = np.clip(Y @ self.hi, self.tlo, self.thi)
        rail: Array = t[:, None] * self.hi
        return rail

    def g(self, d: Array) -> Array:
        Y = d @ self.A.T + self.c
        r = Y - self.nearest(Y)
        out: Array = np.sqrt(np.einsum("ij,ij->i", r, r))
        return out

    def grad(self, d: Array) -> Array:
        """The gradient of ``g`` (N, 2), where ``g > 0``."""
        Y = d @ self.A.T + self.c
        r = Y - self.nearest(Y)
        n = np.linalg.norm(r, axis=1)
        out: Array = (r @ self.A) / np.where(n > 0, n, 1.0)[:, None]
        return out


def _leg_sets(
    problem: Problem, leg: int, lo: float | None, hi: float | None
) -> tuple[list[tuple[Array, float]], list[_Dist], list[_Dist], float]:
    """One leg's half-planes ``n.d <= b``, kept sets ``K`` and removed sets ``X`` (all
    ``dist <= L``), and ``L``."""
    robot = problem.robot
    assert robot.rail_dirs is not None and robot.leg_length is not None
    e = np.asarray(robot.rail_dirs[leg], float)
    e = e / np.linalg.norm(e)
    L = float(robot.leg_length[leg])
    high = robot.rail_branch is not Branch.LOW
    side = hi if high else lo  # the bound on the branch's side (1 and 2)
    sign = 1.0 if high else -1.0
    tlo = -math.inf if lo is None else lo
    thi = math.inf if hi is None else hi
    halves: list[tuple[Array, float]] = []
    keep: list[_Dist] = []
    cut: list[_Dist] = []
    vertices: set[tuple[float, ...]] = set()
    for lp in leg_poses(problem, leg):
        piece = lp.piece
        if piece.euler_range_deg is not None:
            raise UnsupportedError(
                f"{piece.kind}[{piece.number}].euler_range_deg: orientation ranges have no "
                "rail_stroke region yet"
            )
        M = np.stack([-lp.u, lp.w], axis=1)  # D = P + M d
        if piece.kind == "box":
            corners = np.array(
                [[(piece.start, piece.end)[(k >> j) & 1][j] for j in range(3)] for k in range(8)]
            )
        else:
            corners = np.array([piece.start, piece.end])
        for V in corners:
            key = tuple(np.round(np.concatenate([V, M.ravel()]), 15).tolist())
            if key in vertices:
                continue
            vertices.add(key)
            keep.append(_Dist(M, V.astype(float), "rail", np.zeros(3), e, tlo, thi))
        if side is None:
            continue
        # 1: sign (e.P + e.M d) <= sign side for every P of the piece.
        reach = float(np.max(sign * (corners @ e)))
        halves.append((sign * (e @ M), sign * side - reach))
        # 2: the piece at least L from Z = side e - M d.
        if piece.kind == "box":
            cut.append(_Dist(-M, side * e, "box", piece.start.copy(), piece.end.copy()))
        else:
            cut.append(
                _Dist(-M, side * e, "segment", piece.start.copy(), piece.displacement.copy())
            )
    return halves, keep, cut, L


def rail_slack(
    problem: Problem, leg: int, lo: float | None, hi: float | None, R1: Array, r1: Array
) -> Array:
    """The continuous slack of one leg at designs (N,): positive where violated.

    ``max(a - max, L - dist(Z, piece), dist(V + M d, rail) - L)`` over the
    pieces (module docstring): zero on the whole boundary, finite everywhere.
    """
    d = np.stack([np.ravel(np.asarray(R1, float)), np.ravel(np.asarray(r1, float))], axis=1)
    halves, keep, cut, L = _leg_sets(problem, leg, lo, hi)
    out = np.full(len(d), -np.inf)
    for n, b in halves:
        out = np.maximum(out, d @ n - b)
    for k in keep:
        out = np.maximum(out, k.g(d) - L)
    for x in cut:
        out = np.maximum(out, L - x.g(d))
    return out


# --- drawing one convex set -----------------------------------------------------------


def _inside_point(s: _Dist, L: float, box: tuple[float, float, float, float]) -> Array | None:
    """A design of ``box`` where ``g < L`` (near the deepest), or None if there is none."""
    from scipy.optimize import minimize

    x0, y0, x1, y1 = box
    gx, gy = np.meshgrid(np.linspace(x0, x1, 33), np.linspace(y0, y1, 33))
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    values = s.g(grid)
    best = grid[int(np.argmin(values))]
    if float(values.min()) >= L:
        # No grid design inside.  g is ||A||-Lipschitz and every design of the box is
        # within half a grid diagonal of a grid point: far above L, the set misses it.
        half = 0.5 * math.hypot((x1 - x0) / 32, (y1 - y0) / 32)
        if float(values.min()) > L + np.linalg.norm(s.A, 2) * half:
            return None
        # Else it may be thin: minimise the convex g^2 over the box (a local
        # minimum is the global one).
        from scipy.optimize import minimize

        def f(x: Array) -> tuple[float, Array]:
            p = x[None, :]
            v = float(s.g(p)[0])
            return v * v, 2.0 * v * s.grad(p)[0]

        res = minimize(f, best, jac=True, method="L-BFGS-B", bounds=[(x0, x1), (y0, y1)])
        if float(s.g(res.x[None, :])[0]) < L:
            best = res.x
        else:
            return None
    c = np.asarray(best, float).copy()
    # Centre it: the middle of its chords along each axis, a few times.
    width = 1e-9 * math.hypot(x1 - x0, y1 - y0)
    for _ in range(2):
        for axis in (0, 1):
            dirs = np.zeros((2, 2))
            dirs[:, axis] = (-1.0, 1.0)
            ends = _ray_hits(s, L, box, c, dirs, width)
            mid = 0.5 * (ends[0] + ends[1])
            if float(s.g(mid[None, :])[0]) < L:
                c = mid
    return c


def _ray_hits(
    s: _Dist,
    L: float,
    box: tuple[float, float, float, float],
    c: Array,
    dirs: Array,
    width: float = 0.0,
) -> Array:
    """The last point of ``{g <= L} & box`` on each ray from ``c`` (inside) along ``dirs``."""
    x0, y0, x1, y1 = box
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dirs[:, 0] > 0, (x1 - c[0]) / dirs[:, 0], (x0 - c[0]) / dirs[:, 0])
        ty = np.where(dirs[:, 1] > 0, (y1 - c[1]) / dirs[:, 1], (y0 - c[1]) / dirs[:, 1])
    tx = np.where(dirs[:, 0] == 0, np.inf, tx)
    ty = np.where(dirs[:, 1] == 0, np.inf, ty)
    tmax = np.maximum(np.minimum(tx, ty), 0.0)
    at_max = c + tmax[:, None] * dirs
    inside = s.g(at_max) <= L
    t = np.where(inside, tmax, _newton(s, L, c, dirs, tmax, width))
    fail = ~inside & ~(t >= 0)
    if not fail.any():
        out0: Array = c + t[:, None] * dirs
        return out0
    dirs, tmax, inside = dirs[fail], tmax[fail], inside[fail]
    lo = np.zeros(len(dirs))
    hi = tmax.copy()
    # Halve until the bracket is below ``width`` (the inner point, lo, is always inside).
    span = float(tmax.max()) if len(tmax) else 0.0
    steps = BISECTIONS
    if span > 0 and width > 0:
        steps = int(np.clip(np.ceil(np.log2(span / width)), 1, BISECTIONS))
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        ok = s.g(c + mid[:, None] * dirs) <= L
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    t[fail] = lo
    out: Array = c + t[:, None] * dirs
    return out


def _newton(s: _Dist, L: float, c: Array, dirs: Array, tmax: Array, width: float) -> Array:
    """The crossing ``g = L`` on each ray by Newton's method from its far end.

    ``g`` is convex along the ray and below ``L`` at ``c``: from beyond the
    crossing each tangent's zero stays beyond it and the steps shrink
    quadratically.  Returns a point inside (``g <= L``) within ``width`` of
    the crossing (a step back by the last step, checked), or ``-1`` where that
    fails (then bisected).
    """
    t = tmax.copy()
    step = np.full(len(t), np.inf)
    live = np.ones(len(t), bool)
    for _ in range(40):
        if not live.any():
            break
        p = c + t[live, None] * dirs[live]
        val = s.g(p) - L
        der = np.einsum("ij,ij->i", s.grad(p), dirs[live])
        with np.errstate(all="ignore"):
            dt = np.where((val > 0) & (der > 0), val / der, 0.0)
        dt = np.where(val > 0, dt, 0.0)
        t[live] -= dt
        step[live] = dt
        idx = np.nonzero(live)[0]
        live[idx[(dt <= width) | ~np.isfinite(dt) | (val <= 0)]] = False
    back = np.maximum(np.where(np.isfinite(step), step, np.inf), width)
    t_in = t - 2.0 * back
    ok = np.isfinite(t_in) & (t_in >= 0)
    ok[ok] &= s.g(c + t_in[ok, None] * dirs[ok]) <= L
    return np.where(ok, t_in, -1.0)


def _normals(
    s: _Dist, L: float, box: tuple[float, float, float, float], p: Array, c: Array
) -> Array:
    """An outward normal of a supporting line at each boundary point (N, 2)."""
    x0, y0, x1, y1 = box
    n = s.grad(p)
    # Points on the box's border (the set runs on beyond): the border's normal.
    span = max(x1 - x0, y1 - y0)
    near = 1e-12 * span
    on = np.stack(
        [
            np.abs(p[:, 0] - x0) <= near,
            np.abs(p[:, 1] - y0) <= near,
            np.abs(p[:, 0] - x1) <= near,
            np.abs(p[:, 1] - y1) <= near,
        ],
        axis=1,
    )
    faces = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    border = on.any(axis=1) & (s.g(p) < L - 1e-9 * max(L, 1e-300))
    if border.any():
        n[border] = faces[np.argmax(on[border], axis=1)]
    norm = np.linalg.norm(n, axis=1)
    out: Array = n / np.where(norm > 0, norm, 1.0)[:, None]
    out[norm == 0] = np.nan
    return out


def _triangles(
    p: Array, n: Array, c: Array, theta: Array, eps: float
) -> tuple[Array, Array, NDArray[np.bool_], Array]:
    """Per pair of consecutive boundary points: the height of the triangle of their
    chord and supporting lines, where those lines meet, whether to refine, the gap."""
    q, m = np.roll(p, -1, axis=0), np.roll(n, -1, axis=0)

    # Where the supporting lines n.(x - p) = 0 and m.(x - q) = 0 meet.
    det = n[:, 0] * m[:, 1] - n[:, 1] * m[:, 0]
    b1 = np.einsum("ij,ij->i", n, p)
    b2 = np.einsum("ij,ij->i", m, q)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = (b1 * m[:, 1] - n[:, 1] * b2) / det
        ty = (n[:, 0] * b2 - b1 * m[:, 0]) / det
    t = np.stack([tx, ty], axis=1)
    chord = q - p
    clen = np.linalg.norm(chord, axis=1)
    # The height of t over the chord (outward: away from c).
    normal = np.stack([chord[:, 1], -chord[:, 0]], axis=1) / np.where(clen > 0, clen, 1.0)[:, None]
    height = np.abs(np.einsum("ij,ij->i", t - p, normal)) + ROOT_SHARE * eps
    # Parallel supporting lines: exact when they are the chord's own line.
    same = (np.abs(det) <= 1e-14) & (np.abs(np.einsum("ij,ij->i", n, chord)) <= 1e-14 * clen)
    t = np.where(same[:, None], p, t)
    # Two points within a hundredth of eps (rays converging on a kink, where the
    # curve meets the box's border): the arc between them is that close too.
    short = clen <= 1e-2 * eps
    t = np.where(short[:, None], p, t)
    height = np.where(same | short, 0.0, height)
    # t must lie in the cone between the two rays (else refine).
    rel_p, rel_q, rel_t = p - c, q - c, t - c
    cross_pt = rel_p[:, 0] * rel_t[:, 1] - rel_p[:, 1] * rel_t[:, 0]
    cross_tq = rel_t[:, 0] * rel_q[:, 1] - rel_t[:, 1] * rel_q[:, 0]
    tiny = 1e-12 * np.maximum(np.linalg.norm(rel_p, axis=1), np.linalg.norm(rel_q, axis=1))
    in_cone = (cross_pt >= -tiny * np.linalg.norm(rel_t, axis=1)) & (
        cross_tq >= -tiny * np.linalg.norm(rel_t, axis=1)
    )
    height = np.where(in_cone | same | short, height, np.inf)
    # Nearly parallel supporting lines (a flat stretch: t is far or lost): each line
    # alone bounds the arc, at most |n.(q - p)| / (n.nu) beyond the chord.
    for k in (n, m):
        along = np.einsum("ij,ij->i", k, normal)
        lift = np.abs(np.einsum("ij,ij->i", k, chord)) / np.where(along > 0.5, along, 1.0)
        height = np.minimum(height, np.where(along > 0.5, lift + ROOT_SHARE * eps, np.inf))
    bad = ~np.isfinite(height) | (height > eps)
    gap = np.diff(np.append(theta, theta[0] + 2.0 * np.pi))
    bad &= gap > 1e-13
    return height, t, bad, gap


def _convex_polygons(
    s: _Dist, L: float, box: tuple[float, float, float, float], eps: float
) -> tuple[BaseGeometry, BaseGeometry, int]:
    """Inner and outer polygons of ``{d in box : g(d) <= L}``, Hausdorff within ``eps``,
    and their number of boundary points."""
    c = _inside_point(s, L, box)
    if c is None:
        return shapely.Polygon(), shapely.Polygon(), 0
    theta = np.linspace(0.0, 2.0 * np.pi, START_RAYS, endpoint=False)
    dirs = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    p = _ray_hits(s, L, box, c, dirs, ROOT_SHARE * eps)
    n = _normals(s, L, box, p, c)
    while True:
        with np.errstate(all="ignore"):  # parallel lines: inf and nan, refined below
            height, t, bad, gap = _triangles(p, n, c, theta, eps)
        if not bad.any():
            break
        if len(theta) + int(bad.sum()) > MAX_POINTS:
            raise UnsupportedError(
                f"rail_stroke: a boundary needs more than {MAX_POINTS} points at this "
                "tolerance; use a coarser tolerance"
            )
        # Only the new rays are cast; the points stay in angular order.
        new = theta[bad] + 0.5 * gap[bad]
        dirs = np.stack([np.cos(new), np.sin(new)], axis=1)
        p_new = _ray_hits(s, L, box, c, dirs, ROOT_SHARE * eps)
        n_new = _normals(s, L, box, p_new, c)
        theta = np.concatenate([theta, new])
        order = np.argsort(theta, kind="stable")
        theta = theta[order]
        p = np.concatenate([p, p_new])[order]
        n = np.concatenate([n, n_new])[order]
    inner = shapely.make_valid(shapely.Polygon(p))
    # Outer: each chord moved out by its height bound (the arc is within it).
    q = np.roll(p, -1, axis=0)
    chord = q - p
    clen = np.linalg.norm(chord, axis=1)
    nu = np.stack([chord[:, 1], -chord[:, 0]], axis=1) / np.where(clen > 0, clen, 1.0)[:, None]
    lift = (height + ROOT_SHARE * eps)[:, None] * nu
    outer = shapely.MultiPoint(np.concatenate([p, p + lift, q + lift])).convex_hull
    return inner, outer, len(theta)


# --- the region -----------------------------------------------------------------------


def _half_plane(n: Array, b: float, box: tuple[float, float, float, float]) -> BaseGeometry:
    """``{d in box : n.d <= b}`` (exact: a polygon clipped by a line)."""
    x0, y0, x1, y1 = box
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    vals = corners @ n - b
    pts: list[Array] = []
    for k in range(4):
        a, z = corners[k], corners[(k + 1) % 4]
        va, vz = vals[k], vals[(k + 1) % 4]
        if va <= 0:
            pts.append(a)
        if (va < 0 < vz) or (vz < 0 < va):
            pts.append(a + (va / (va - vz)) * (z - a))
    if len(pts) < 3:
        return shapely.Polygon()
    return shapely.Polygon(pts)


@dataclass
class RailStats:
    """What :func:`rail_region` did (the bench prints it)."""

    sets: int = 0
    points: int = 0
    rounds: int = 0
    extra: dict[str, Any] | None = None


def rail_region(
    problem: Problem,
    legs: Sequence[int],
    lo: float | None,
    hi: float | None,
    bounds: tuple[float, float, float, float],
    tolerance: float,
    stats: RailStats | None = None,
) -> BaseGeometry:
    """The designs of ``bounds`` where every leg of ``legs`` meets ``lo <= s <= hi``.

    Inside the true region; every boundary point within ``tolerance`` of the
    true boundary and no part of inradius above ``tolerance`` missed
    (module docstring: the certificate).  Fixed orientations only.
    """
    stats = stats if stats is not None else RailStats()
    rect = shapely.box(*bounds)
    x0, y0, x1, y1 = bounds
    pad = 0.05 * math.hypot(x1 - x0, y1 - y0)
    big = (x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    per_leg = [_leg_sets(problem, leg, lo, hi) for leg in legs]
    eps = tolerance / 4
    for round_ in range(CERTIFY_ROUNDS):
        stats.rounds = round_ + 1
        stats.sets = stats.points = 0
        f_in: BaseGeometry = rect
        f_out: BaseGeometry = rect
        cut_in: list[BaseGeometry] = []
        cut_out: list[BaseGeometry] = []
        for halves, keep, cut, L in per_leg:
            for n, b in halves:
                h = _half_plane(n, b, big)
                f_in = f_in.intersection(h)
                f_out = f_out.intersection(h)
            for k in keep:
                inner, outer, count = _convex_polygons(k, L, big, eps)
                stats.sets += 1
                stats.points += count
                f_in = f_in.intersection(inner)
                f_out = f_out.intersection(outer)
                if f_out.is_empty:
                    break
            for x in cut:
                inner, outer, count = _convex_polygons(x, L, big, eps)
                stats.sets += 1
                stats.points += count
                if not inner.is_empty:
                    cut_in.append(inner)
                    cut_out.append(outer)
                if len(cut_out) >= CUT_CHUNK:  # the memory bound: removed a chunk at a time
                    f_in = f_in.difference(shapely.union_all(cut_out))
                    f_out = f_out.difference(shapely.union_all(cut_in))
                    cut_in, cut_out = [], []
            if f_out.is_empty:
                break
        if f_out.is_empty:
            return shapely.MultiPolygon()
        if cut_out:
            f_in = f_in.difference(shapely.union_all(cut_out))
            f_out = f_out.difference(shapely.union_all(cut_in))
        f_in = shapely.make_valid(f_in)
        f_out = shapely.make_valid(f_out)
        if _certified(f_in, f_out, rect, tolerance):
            return _polygons(f_in)
        eps /= 4
    raise UnsupportedError(
        "rail_stroke: the region could not be certified at this tolerance "
        f"({tolerance:g}); use a coarser tolerance"
    )


def _certified(
    f_in: BaseGeometry, f_out: BaseGeometry, rect: BaseGeometry, tolerance: float
) -> bool:
    """Whether ``f_in`` keeps the promise, knowing ``f_in <= F <= f_out`` (module doc).

    Every boundary point of ``f_in`` at most ``tolerance`` deep in ``f_out``
    (the buffer's arcs are polygons: 0.9 of it), and the band ``f_out - f_in``
    without a disc of radius half the tolerance.
    """
    deep = f_out.intersection(rect).buffer(-0.9 * tolerance)
    if not deep.is_empty and f_in.boundary.intersects(deep):
        return False
    band = f_out.difference(f_in)
    return bool(band.is_empty or band.buffer(-0.45 * tolerance).is_empty)


def _polygons(region: BaseGeometry) -> BaseGeometry:
    polys = [p for p in shapely.get_parts(region) if p.geom_type == "Polygon" and p.area > 0]
    if not polys:
        return shapely.MultiPolygon()
    return polys[0] if len(polys) == 1 else shapely.MultiPolygon(polys)
