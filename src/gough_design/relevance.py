"""Which pieces of a long workspace can touch the region's boundary, proved.

The correct region is the intersection, over the pieces of the workspace
(segments and boxes) and the legs, of each one's correct region.  On a long
path almost every piece lies strictly inside the region its neighbours
already cut: drawing its curves only splits faces.  So the exact engine runs
on a small *working set* ``S`` of pieces per leg, and every other piece is
*proved* to hold everywhere on the working set's region ``R(S)``:

1. ``R(S)`` contains the true region (fewer pieces, fewer conditions).
2. ``R(S)``, grown by twice the tolerance (the engine's answer lies within
   the tolerance of the true ``R(S)``), is covered by square cells of a
   quadtree.  For a piece ``p`` and a cell with centre ``x_c``, the leg
   vector is ``X = P - A'(x)`` with ``A' = R1 u - r1 w``; over the cell
   ``|A'(x) - A'(x_c)| <= rho`` (the largest of ``|dR1 u - dr1 w|`` over the
   cell's corners).  With ``delta`` the distance from ``A'(x_c)`` to the
   piece (its smallest leg length), every ``X`` turns by at most
   ``alpha = asin(rho / delta)`` from its value at the centre, and lengths
   change by at most ``rho``.  So with the exact closed-form extremes at the
   centre (the engine's own formulas),

   - ``max g <= gmax_c + alpha (sqrt(1 - gmax_c^2) + alpha)`` and likewise
     for ``min g`` (``|cos(theta - alpha) - cos theta| <= alpha (sin theta + alpha)``),
     for every cosine ``g = X.a / |X|`` (speeds, joint angles);
   - ``min |X| >= lmin_c - rho``, ``max |X| <= lmax_c + rho``.

   If those bounds meet every constraint of the leg with an outward margin
   for rounding, ``p`` holds on the whole cell.  Where they do not, the cell
   is split; where ``p`` is violated at a centre inside ``R(S)`` it binds
   and joins ``S``; past a depth limit it joins ``S`` too (extra pieces only
   cost time).
3. Repeat until a pass adds nothing; the answer is ``R(S)``.  A piece proved
   in one pass stays proved: ``S`` only grows, so ``R(S)`` only shrinks.

Every array over (pieces x cells) or (pieces x designs) is built in chunks
of at most :data:`CHUNK` pairs, so memory does not grow with the product of
the two sizes.
"""

from __future__ import annotations

import copy
import math
import sys
import weakref
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .constraints import poses as base
from .constraints.joint_angle import JointAngle
from .constraints.leg_length import LegLength
from .constraints.leg_velocity import LegVelocity
from .kinematics import segment_cos_range
from .problem import Box, Joint, Problem, Segment
from .workspace import Piece

__all__ = ["CHUNK", "StackedPieces", "filtered_region", "region_of"]

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]

#: Largest number of (piece, design) pairs evaluated in one numpy pass.
CHUNK = 1 << 17

#: Up to this many pieces the engine runs on the whole workspace directly.
SMALL = 40

#: Cells per side of the quadtree's first level, and how many times a cell
#: may be split before an undecided piece joins the working set.
_ROOT = 8
_DEPTH = 7

#: The worst violating piece of each test is picked in each cell of a
#: ``_PICK x _PICK`` grid over the region (several pieces per pass, fewer passes).
_PICK = 8

#: Pieces sampled along the workspace for the first pass, on the whole rectangle.
_SEED = 1024

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True, eq=False)
class StackedPieces:
    """Every piece of a problem's workspace as arrays: segments first, then boxes.

    ``start``/``end`` are a segment's ends or a box's min and max corners;
    ``rotation`` the piece's orientation.
    """

    start: Array  #: (n, 3)
    end: Array  #: (n, 3)
    rotation: Array  #: (n, 3, 3)
    segments: int  #: the first ``segments`` pieces are segments
    scale: float  #: largest coordinate magnitude of any piece (for rounding margins)
    #: (n, 3) each segment's path velocity (zero: none, and every box), for ``along_path``
    velocity: Array | None = None
    names: tuple[str | None, ...] = ()  #: each segment's name

    @property
    def count(self) -> int:
        return len(self.start)

    def piece(self, i: int) -> Piece:
        """The piece ``i`` (numbered as in the file)."""
        if i < self.segments:
            vel = None
            if self.velocity is not None and self.velocity[i].any():
                vel = self.velocity[i].copy()
            name = self.names[i] if self.names else None
            return Piece("segment", i + 1, self.rotation[i], self.start[i], self.end[i], name, vel)
        return Piece("box", i - self.segments + 1, self.rotation[i], self.start[i], self.end[i])


_STACKS: weakref.WeakKeyDictionary[Problem, StackedPieces] = weakref.WeakKeyDictionary()


def stacked(problem: Problem) -> StackedPieces:
    """The problem's pieces as arrays (built once per problem)."""
    got = _STACKS.get(problem)
    if got is None:
        segs = [s for s in problem.segments if isinstance(s, Segment)]
        boxes = [b for b in problem.boxes if isinstance(b, Box)]
        n = len(segs) + len(boxes)
        start = np.empty((n, 3))
        end = np.empty((n, 3))
        rot = np.empty((n, 3, 3))
        vel = np.zeros((n, 3))
        for k, s in enumerate(segs):
            start[k], end[k], rot[k] = s.start, s.end, s.rotation
            if s.speed:
                pv = s.path_velocity
                if pv is not None:
                    vel[k] = pv
        for k, b in enumerate(boxes, start=len(segs)):
            start[k], end[k], rot[k] = b.lo, b.hi, b.rotation
        scale = float(max(np.abs(start).max(initial=0.0), np.abs(end).max(initial=0.0)))
        names = tuple(s.name for s in segs)
        got = _STACKS[problem] = StackedPieces(
            start, end, rot, len(segs), scale, vel if vel.any() else None, names
        )
    return got


# --- the constraints of one leg, as per-piece tests ------------------------------------


@dataclass(frozen=True)
class _Cos:
    """``|g| <= level`` (two-sided, a speed) or ``g >= level`` (a joint angle)."""

    axis: Array  #: (3,) or (n, 3) per piece
    level: float | Array  #: one level, or (n,) per piece (a path velocity: inf off its pieces)
    two_sided: bool
    constraint: int
    #: The velocity's norm (two-sided): the engine compares speeds; or (n,) per
    #: piece, 0 on the pieces a path velocity does not apply to.
    speed: float | Array = 1.0
    bound: float = 1.0  #: the engine's bound on ``speed * |g|``
    max_deg: float = 180.0

    def axis_at(self, p: Index) -> Array:
        """The axis at pieces ``p``: (3,) or (len(p), 3)."""
        return self.axis if self.axis.ndim == 1 else self.axis[p]

    def level_at(self, p: Index) -> float | Array:
        return self.level if np.ndim(self.level) == 0 else np.asarray(self.level)[p]

    def speed_at(self, p: Index) -> float | Array:
        return self.speed if np.ndim(self.speed) == 0 else np.asarray(self.speed)[p]


@dataclass(frozen=True)
class _Length:
    lo: float | None
    hi: float | None
    constraint: int


Test = _Cos | _Length


def supported(problem: Problem) -> bool:
    """Whether the filter knows every constraint of the problem (path velocities too)."""
    for c in problem.constraints:
        if isinstance(c, LegVelocity):
            if len(c.rotating_twists):
                return False
        elif not isinstance(c, (LegLength, JointAngle)):
            return False
    return True


def _tests(problem: Problem, leg: int, stack: StackedPieces) -> list[Test]:
    out: list[Test] = []
    for j, c in enumerate(problem.constraints):
        if isinstance(c, LegVelocity):
            V = c.translations
            for vel in V:
                speed = float(np.linalg.norm(vel))
                if speed > c.bound(leg):
                    out.append(
                        _Cos(vel / speed, c.bound(leg) / speed, True, j, speed, c.bound(leg))
                    )
            path = _path_test(c, j, leg, stack)
            if path is not None:
                out.append(path)
        elif isinstance(c, LegLength):
            out.append(_Length(c.min, c.max, j))
        elif isinstance(c, JointAngle) and c.max_deg < 180:
            axis = (
                c.axis if c.joint is Joint.BASE else np.einsum("nij,j->ni", stack.rotation, c.axis)
            )
            level = 0.0 if c.max_deg == 90 else math.cos(math.radians(c.max_deg))
            out.append(_Cos(axis, level, False, j, max_deg=c.max_deg))
    return out


def _path_test(c: LegVelocity, j: int, leg: int, stack: StackedPieces) -> _Cos | None:
    """``along_path``: each segment's own velocity, as one per-piece test (None: none binds).

    On a segment with a path velocity faster than the leg's bound the test is
    the engine's: ``speed_p |g_p| <= bound`` with ``g_p`` the cosine of the
    leg with the segment's direction.  Elsewhere (no speed, a box, or too
    slow to bind: ``|leg speed| <= speed``) the level is infinite and the
    speed zero, so the test always holds.
    """
    if not c.along_path or stack.velocity is None:
        return None
    bound = c.bound(leg)
    speed = np.sqrt(np.einsum("ij,ij->i", stack.velocity, stack.velocity))
    fast = speed > bound
    if not fast.any():
        return None
    safe = np.where(fast, speed, 1.0)
    axis = np.where(fast[:, None], stack.velocity / safe[:, None], np.array([0.0, 0.0, 1.0]))
    level = np.where(fast, bound / safe, np.inf)
    return _Cos(axis, level, True, j, np.where(fast, speed, 0.0), bound)


# --- exact extremes at designs, pair by pair --------------------------------------------


def _box_cos(Ap: Array, lo: Array, hi: Array, a: Array) -> tuple[Array, Array]:
    """Max and min of ``(P - A').a / |P - A'|`` over boxes, pair by pair (the engine's maths)."""
    gmax = np.full(len(Ap), -np.inf)
    gmin = np.full(len(Ap), np.inf)
    size = hi - lo
    for j in range(3):
        d = np.zeros_like(lo)
        d[:, j] = size[:, j]
        k1, k2 = (j + 1) % 3, (j + 2) % 3
        for b1 in (0, 1):
            for b2 in (0, 1):
                s = lo.copy()
                if b1:
                    s[:, k1] = hi[:, k1]
                if b2:
                    s[:, k2] = hi[:, k2]
                gx, gn = segment_cos_range(s - Ap, d, a)
                gmax = np.maximum(gmax, gx)
                gmin = np.minimum(gmin, gn)
    # Inside a face g is critical only where P - A' is parallel to +-a (slab test).
    tlo = np.full(len(Ap), -np.inf)
    thi = np.full(len(Ap), np.inf)
    ok = np.ones(len(Ap), bool)
    a = np.broadcast_to(a, Ap.shape)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(3):
            zero = a[:, j] == 0
            ok &= ~zero | ((Ap[:, j] >= lo[:, j]) & (Ap[:, j] <= hi[:, j]))
            t1 = (lo[:, j] - Ap[:, j]) / a[:, j]
            t2 = (hi[:, j] - Ap[:, j]) / a[:, j]
            tlo = np.where(zero, tlo, np.maximum(tlo, np.minimum(t1, t2)))
            thi = np.where(zero, thi, np.minimum(thi, np.maximum(t1, t2)))
    ok &= tlo <= thi
    gmax = np.where(ok & (thi >= 0), 1.0, gmax)
    gmin = np.where(ok & (tlo <= 0), -1.0, gmin)
    return gmax, gmin


def _box_lengths(Ap: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    near = np.clip(Ap, lo, hi) - Ap
    far = np.where(np.abs(Ap - lo) > np.abs(Ap - hi), lo, hi) - Ap
    return np.sqrt(np.einsum("ij,ij->i", near, near)), np.sqrt(np.einsum("ij,ij->i", far, far))


@dataclass
class _Values:
    """Exact extremes at the pairs' designs: lengths, and per cosine test gmax and gmin."""

    lmin: Array
    lmax: Array
    cos: list[tuple[Array, Array] | None]
    #: From ``A'`` at the design to the middle of the piece, and the piece's half size.
    mid: Array | None = None
    half: Array | None = None


def _segment_values(
    stack: StackedPieces, W: Array, u: Array, tests: Sequence[Test], p: Index, R1: Array, r1: Array
) -> tuple[Array, Array, list[tuple[Array, Array] | None]]:
    """:func:`_values` on segments: the closed forms of ``kinematics`` written out per component.

    The same formulas as :func:`~gough_design.kinematics.segment_cos_range` and
    :func:`~gough_design.kinematics.segment_length_extremes` (ends, the
    critical point ``-c0 / c1``, the foot ``-X0.d / d.d``), on one array per
    coordinate: the hot loop of the proof.
    """
    S = [stack.start[p, i] for i in range(3)]
    D = [stack.end[p, i] - S[i] for i in range(3)]
    X = [S[i] - R1 * u[i] + r1 * W[p, i] for i in range(3)]
    xx = X[0] * X[0] + X[1] * X[1] + X[2] * X[2]
    xd = X[0] * D[0] + X[1] * D[1] + X[2] * D[2]
    dd = D[0] * D[0] + D[1] * D[1] + D[2] * D[2]
    x1x1 = xx + 2 * xd + dd
    with np.errstate(divide="ignore", invalid="ignore"):
        foot = np.clip(np.where(dd > 0, -xd / dd, 0.0), 0.0, 1.0)
    lmin = np.sqrt(np.maximum(xx + foot * (2 * xd + foot * dd), 0.0))
    lmax = np.sqrt(np.maximum(xx, x1x1))
    cos: list[tuple[Array, Array] | None] = []
    for t in tests:
        if not isinstance(t, _Cos):
            cos.append(None)
            continue
        a = [t.axis[i] if t.axis.ndim == 1 else t.axis[p, i] for i in range(3)]
        xa = X[0] * a[0] + X[1] * a[1] + X[2] * a[2]
        da = D[0] * a[0] + D[1] * a[1] + D[2] * a[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            g0 = np.where(xx > 0, xa / np.sqrt(xx), 0.0)
            g1 = np.where(x1x1 > 0, (xa + da) / np.sqrt(x1x1), 0.0)
            c0 = da * xx - xa * xd
            c1 = da * xd - xa * dd
            lam = np.where(c1 != 0, -c0 / c1, -1.0)
            inside = (lam > 0) & (lam < 1)
            lam = np.where(inside, lam, 0.0)
            xsxs = xx + lam * (2 * xd + lam * dd)
            gs = np.where(inside & (xsxs > 0), (xa + lam * da) / np.sqrt(xsxs), g0)
        cos.append((np.maximum(np.maximum(g0, g1), gs), np.minimum(np.minimum(g0, g1), gs)))
    return lmin, lmax, cos


def _values(
    stack: StackedPieces, W: Array, u: Array, tests: Sequence[Test], p: Index, R1: Array, r1: Array
) -> _Values:
    """Exact extremes of piece ``p[k]`` at design ``(R1[k], r1[k])``, for a leg (``u``, ``W``)."""
    seg = p < stack.segments
    start, end = stack.start[p], stack.end[p]
    mid = (start + end) / 2 - (R1[:, None] * u - r1[:, None] * W[p])
    half = np.sqrt(np.einsum("ij,ij->i", end - start, end - start)) / 2 * (1 + 1e-12)
    if seg.all():
        return _Values(*_segment_values(stack, W, u, tests, p, R1, r1), mid, half)
    lmin = np.empty(len(p))
    lmax = np.empty(len(p))
    cos: list[tuple[Array, Array] | None] = []
    for t in tests:
        cos.append((np.empty(len(p)), np.empty(len(p))) if isinstance(t, _Cos) else None)
    s, b = np.flatnonzero(seg), np.flatnonzero(~seg)
    if len(s):
        lo_, hi_, cs = _segment_values(stack, W, u, tests, p[s], R1[s], r1[s])
        lmin[s], lmax[s] = lo_, hi_
        for out, got in zip(cos, cs, strict=True):
            if out is not None and got is not None:
                out[0][s], out[1][s] = got
    if len(b):
        Ap = R1[b, None] * u - r1[b, None] * W[p[b]]
        lo, hi = stack.start[p[b]], stack.end[p[b]]
        lmin[b], lmax[b] = _box_lengths(Ap, lo, hi)
        for t, out in zip(tests, cos, strict=True):
            if isinstance(t, _Cos) and out is not None:
                a = t.axis if t.axis.ndim == 1 else t.axis[p[b]]
                out[0][b], out[1][b] = _box_cos(Ap, lo, hi, a)
    return _Values(lmin, lmax, cos, mid, half)


def _violation(tests: Sequence[Test], v: _Values, p: Index) -> tuple[Array, NDArray[np.intp]]:
    """Largest relative violation at the pairs (> 0: the engine's verdict fails) and its test."""
    worst = np.full(len(v.lmin), -np.inf)
    which = np.zeros(len(v.lmin), np.intp)
    for k, (t, cv) in enumerate(zip(tests, v.cos, strict=True)):
        if isinstance(t, _Length):
            parts = []
            if t.lo is not None:
                parts.append(np.where(v.lmin >= t.lo, -1.0, (t.lo - v.lmin) / max(t.lo, 1e-300)))
            if t.hi is not None:
                parts.append(np.where(v.lmax <= t.hi, -1.0, (v.lmax - t.hi) / t.hi))
            score = np.maximum.reduce(parts) if parts else np.full(len(worst), -1.0)
        else:
            assert cv is not None
            gmax, gmin = cv
            if t.two_sided:
                s = t.speed_at(p) * np.maximum(gmax, -gmin)
                score = np.where(s <= t.bound, -1.0, s / t.bound - 1)
            else:
                deg = np.degrees(np.arccos(np.clip(gmin, -1.0, 1.0)))
                score = np.where(deg <= t.max_deg, -1.0, (deg - t.max_deg) / 180)
        upd = score > worst
        worst = np.where(upd, score, worst)
        which = np.where(upd, k, which)
    return worst, which


def _proved(
    tests: Sequence[Test],
    v: _Values,
    rho: Array,
    scale: Array,
    hx: Array,
    hy: Array,
    u: Array,
    w: Array,
    p: Index,
) -> Mask:
    """Whether every test holds on the whole cell (see the module's docstring).

    Two bounds, the smaller taken.  Turning: every leg vector turns by at
    most ``alpha`` over the cell.  First order: at the piece's middle ``M``,
    ``Y = M - A'``, ``e = Y / |Y|`` and ``grad g = (a - g e) / |Y|``; over the
    cell ``A'`` moves by ``dR1 u - dr1 w``.  For a point ``P`` of the piece
    (``|P - M| <= half``, every ``|P - A'| >= delta``) the unit vector moves
    by at most ``half / delta`` from ``e`` and ``grad g`` by at most
    ``3 half / delta^2`` (``|D^2 g| <= 3 / |Y|^2``), so

    - ``|X| <= |Y_P| + e_P . D + |D|^2 / (2 |Y_P|)`` and ``|X| >= |Y_P| + e_P . D``;
    - ``g(Y_P + D) <= g(Y_P) + grad g_P . D + 1.5 |D|^2 / (delta - rho)^2``,

    with ``|e_P . D| <= hx (|e.u| + s) + hy (|e.w| + s)``, ``s = half / delta``,
    and the same with ``grad g`` and ``3 half / delta^2``.
    """
    ml = 64 * _EPS * scale  # rounding of a length at the centre
    delta = v.lmin - ml
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(delta > rho, rho / delta, np.inf)
    ok = np.isfinite(ratio)
    alpha = np.arcsin(np.minimum(ratio, 1.0)) * (1 + 1e-12) + 1e-15
    safe = np.where(ok, delta, 1.0)
    mg = 1e-12 + 64 * _EPS * scale / safe  # rounding of a cosine
    directional = v.mid is not None and v.half is not None
    if directional:
        assert v.mid is not None and v.half is not None
        ym = np.sqrt(np.einsum("ij,ij->i", v.mid, v.mid))
        e = v.mid / np.where(ym > 0, ym, 1.0)[:, None]
        eu = np.abs(e @ u) + 1e-12
        ew = np.abs(np.einsum("ij,ij->i", e, w)) + 1e-12
        spread = v.half / safe * (1 + 1e-12) + 1e-15
        move = np.minimum(hx * (eu + spread) + hy * (ew + spread), rho)
        second = rho * rho / (2 * safe)
    else:
        move, second = rho, rho * 0.0
    for t, cv in zip(tests, v.cos, strict=True):
        if isinstance(t, _Length):
            if t.lo is not None:
                ok &= v.lmin - move - ml >= t.lo
            if t.hi is not None:
                ok &= v.lmax + move + second + ml <= t.hi
            continue
        assert cv is not None
        gmax, gmin = cv
        turn_hi = np.minimum(gmax + mg, 1.0)
        turn_lo = np.maximum(gmin - mg, -1.0)
        up = turn_hi + alpha * (np.sqrt(np.maximum(0.0, 1 - turn_hi * turn_hi)) + alpha)
        down = turn_lo - alpha * (np.sqrt(np.maximum(0.0, 1 - turn_lo * turn_lo)) + alpha)
        if directional:
            assert v.mid is not None and v.half is not None
            a = t.axis[p] if t.axis.ndim == 2 else np.broadcast_to(t.axis, v.mid.shape)
            gm = np.einsum("ij,ij->i", a, e)
            grad = (a - gm[:, None] * e) / np.where(ym > 0, ym, 1.0)[:, None]
            tau = 3 * v.half / (safe * safe) * (1 + 1e-12) + 1e-15
            lin = hx * (np.abs(grad @ u) + 1e-12 + tau) + hy * (
                np.abs(np.einsum("ij,ij->i", grad, w)) + 1e-12 + tau
            )
            with np.errstate(divide="ignore", invalid="ignore"):
                rest = np.where(ok, 1.5 * rho * rho / (safe - rho) ** 2, np.inf)
            up = np.minimum(up, gmax + mg + lin + rest)
            down = np.maximum(down, gmin - mg - lin - rest)
        level = t.level_at(p)
        if t.two_sided:
            ok &= up + mg <= level
        ok &= down - mg >= (-level if t.two_sided else level)
    return ok


# --- the proof pass ---------------------------------------------------------------------


@dataclass
class _Cells:
    """Square-ish cells of the quadtree, one per pair: level, indices, and the piece."""

    level: NDArray[np.int64]
    ix: NDArray[np.int64]
    iy: NDArray[np.int64]
    top: NDArray[np.int64]
    piece: Index

    def __len__(self) -> int:
        return len(self.piece)

    def take(self, keep: Mask | Index) -> _Cells:
        return _Cells(
            self.level[keep], self.ix[keep], self.iy[keep], self.top[keep], self.piece[keep]
        )


class _Cover:
    """The quadtree over a bounding box, and which cells meet the (grown) region."""

    def __init__(self, region: BaseGeometry, grow: float) -> None:
        self.region = region
        self.grow = grow
        x0, y0, x1, y1 = region.bounds
        self.x0, self.y0 = x0 - grow, y0 - grow
        self.wx = max(x1 - x0 + 2 * grow, 1e-300) / _ROOT
        self.wy = max(y1 - y0 + 2 * grow, 1e-300) / _ROOT
        shapely.prepare(region)
        self._meets: dict[int, bool] = {}

    def geometry(self, level: NDArray[np.int64], ix: NDArray[np.int64], iy: NDArray[np.int64]):
        f = 1.0 / (1 << level).astype(float)
        hx, hy = self.wx * f / 2, self.wy * f / 2
        cx = self.x0 + (2 * ix + 1) * hx
        cy = self.y0 + (2 * iy + 1) * hy
        return cx, cy, hx, hy

    def meets(self, level: NDArray[np.int64], ix: NDArray[np.int64], iy: NDArray[np.int64]) -> Mask:
        key = (level << 56) | (ix << 28) | iy
        uniq, inv = np.unique(key, return_inverse=True)
        known = np.array([self._meets.get(int(k), None) is not None for k in uniq], bool)
        out = np.array([bool(self._meets.get(int(k), False)) for k in uniq], bool)
        new = np.flatnonzero(~known)
        if len(new):
            lv, jx, jy = (
                uniq[new] >> 56,
                (uniq[new] >> 28) & ((1 << 28) - 1),
                uniq[new] & ((1 << 28) - 1),
            )
            cx, cy, hx, hy = self.geometry(lv, jx, jy)
            # The cell grown by a square of half side ``grow`` holds the cell
            # grown by a disc of that radius: a superset of the cells wanted.
            g = self.grow
            boxes = shapely.box(cx - hx - g, cy - hy - g, cx + hx + g, cy + hy + g)
            hit = shapely.intersects(boxes, self.region)
            out[new] = hit
            for k, h in zip(uniq[new].tolist(), hit.tolist(), strict=True):
                self._meets[k] = h
        return out[inv.ravel()]


def _prove(
    stack: StackedPieces,
    leg: int,
    u: Array,
    W: Array,
    tests: Sequence[Test],
    candidates: Index,
    cover: _Cover,
    planes_scale: float,
    grow: Array | None = None,
    depth: int = _DEPTH,
) -> tuple[Index, Index, Array, NDArray[np.int64], Index, Index]:
    """One pass for one leg: which candidates fail, and where.

    Returns the pieces proved, then for the violations found at a centre
    inside the region: the piece, its score, its root cell and its test; and
    the pieces left undecided at the depth limit.

    ``grow`` (per piece): every leg vector the piece stands for lies within
    ``grow`` of the piece's own at every design of the cover (a group of
    segments, :func:`_groups`); the turning bound alone is used, with ``rho +
    grow`` for ``rho``.
    """
    n = stack.count
    failed = np.zeros(n, bool)
    deep = np.zeros(n, bool)
    rec_p: list[Index] = []
    rec_s: list[Array] = []
    rec_t: list[NDArray[np.int64]] = []
    rec_w: list[Index] = []
    roots = np.arange(_ROOT * _ROOT, dtype=np.int64)
    rl = np.zeros_like(roots)
    rx, ry = roots % _ROOT, roots // _ROOT
    live = cover.meets(rl, rx, ry)
    rl, rx, ry, roots = rl[live], rx[live], ry[live], roots[live]
    per = max(1, CHUNK // max(1, len(roots)))

    def batches() -> Iterator[_Cells]:
        for k in range(0, len(candidates), per):
            ps = candidates[k : k + per]
            m = len(roots)
            yield _Cells(
                np.repeat(rl[None], len(ps), 0).ravel(),
                np.repeat(rx[None], len(ps), 0).ravel(),
                np.repeat(ry[None], len(ps), 0).ravel(),
                np.repeat(roots[None], len(ps), 0).ravel(),
                np.repeat(ps, m),
            )

    stackq: list[_Cells] = []
    source = batches()
    while True:
        if stackq:
            cells = stackq.pop()
        else:
            nxt = next(source, None)
            if nxt is None:
                break
            cells = nxt
        cells = cells.take(~failed[cells.piece])
        if not len(cells):
            continue
        if len(cells) > CHUNK:
            for k in range(0, len(cells), CHUNK):
                stackq.append(cells.take(np.arange(k, min(k + CHUNK, len(cells)))))
            continue
        cx, cy, hx, hy = cover.geometry(cells.level, cells.ix, cells.iy)
        p = cells.piece
        v = _values(stack, W, u, tests, p, cx, cy)
        w = W[p]
        uw = np.abs(w @ u)
        rho = np.sqrt(hx * hx + hy * hy + 2 * hx * hy * uw) * (1 + 1e-12)
        if grow is not None:
            rho = rho + grow[p]
            v.mid = v.half = None  # the first-order bound knows only the piece itself
        Apn = np.abs(cx) + np.abs(cy)
        scale = stack.scale + Apn + planes_scale
        ok = _proved(tests, v, rho, scale, hx, hy, u, w, p)
        score, which = _violation(tests, v, p)
        bad = (score > 0) & ~ok
        if bad.any():
            ib = np.flatnonzero(bad)
            inside = shapely.contains_xy(cover.region, cx[ib], cy[ib])
            ib = ib[inside]
            if len(ib):
                failed[p[ib]] = True
                rec_p.append(p[ib])
                rec_s.append(score[ib])
                side = _ROOT << cells.level[ib]
                gx = cells.ix[ib] * _PICK // side
                gy = cells.iy[ib] * _PICK // side
                rec_t.append(gx * _PICK + gy)
                rec_w.append(which[ib])
        rest = ~ok & ~failed[p]
        if not rest.any():
            continue
        cells = cells.take(rest)
        at_limit = cells.level >= depth
        if at_limit.any():
            dp = cells.piece[at_limit]
            deep[dp] = True
            failed[dp] = True
            cells = cells.take(~at_limit)
        if not len(cells):
            continue
        level = np.repeat(cells.level + 1, 4)
        ix = np.repeat(2 * cells.ix, 4) + np.tile([0, 1, 0, 1], len(cells))
        iy = np.repeat(2 * cells.iy, 4) + np.tile([0, 0, 1, 1], len(cells))
        kids = _Cells(level, ix, iy, np.repeat(cells.top, 4), np.repeat(cells.piece, 4))
        kids = kids.take(cover.meets(kids.level, kids.ix, kids.iy))
        if len(kids):
            stackq.append(kids)
    proved = candidates[~failed[candidates]]
    if rec_p:
        return (
            proved,
            np.concatenate(rec_p),
            np.concatenate(rec_s),
            np.concatenate(rec_t),
            np.concatenate(rec_w),
            np.flatnonzero(deep),
        )
    none = np.zeros(0, np.intp)
    return proved, none, np.zeros(0), np.zeros(0, np.int64), none, np.flatnonzero(deep)


#: When a pass finds at most this many violating pieces for a leg, all join.
_ALL = 32

#: Consecutive candidate segments proved together as one ball (see :func:`_groups`).
_GROUP = 4

#: Groups are tried when a pass has more candidates than this; a group not
#: proved after this many splits of the root cells is left to its members.
_GROUPS_FROM = 512
_GROUP_DEPTH = 4


def _groups(
    stack: StackedPieces,
    W: Array,
    tests: Sequence[Test],
    candidates: Index,
    cover: _Cover,
) -> tuple[StackedPieces, Array, Array, list[Test], Index, Index] | None:
    """Runs of :data:`_GROUP` candidate segments, each bounded by one ball of leg vectors.

    For a segment ``p`` of a group the leg vector is ``X = P + r1 w_p - R1 u
    = (P + r1 (w_p - w_g)) + r1 w_g - R1 u`` with ``w_g`` the mean of the
    group's ``w_p``: the point ``P + r1 (w_p - w_g)`` lies within ``grow =
    max |P - M| + max |r1| max |w_p - w_g|`` of the group's centre ``M``
    (``P`` on the segment: within the largest distance of its ends; ``r1``
    over the cover's box).  So a test proved for the degenerate segment
    ``M`` (with ``w_g``) whose leg vectors are grown by ``grow`` holds for
    every segment of the group.  Only tests whose axis is the same for every
    piece are proved that way (a path velocity is not: a segment whose path
    velocity can bind stays a candidate on its own).

    Returns the groups' stack, ``W`` and ``grow``, the tests, the members of
    each group (as an (groups, _GROUP) index array, padded with -1) and the
    candidates left out (boxes, and the tail).
    """
    shared = [t for t in tests if isinstance(t, _Length) or t.axis.ndim == 1]
    per_piece = [t for t in tests if isinstance(t, _Cos) and t.axis.ndim == 2]
    for t in per_piece:
        if np.ndim(t.level) == 0:
            return None  # a per-piece axis everywhere (a platform joint angle)
    segs = candidates[candidates < stack.segments]
    seg_set = segs
    for t in per_piece:
        active = np.isfinite(np.asarray(t.level)[seg_set])
        seg_set = seg_set[~active]
    g = len(seg_set) // _GROUP
    if g < 2 or not shared:
        return None
    members = seg_set[: g * _GROUP].reshape(g, _GROUP)
    ends = np.concatenate([stack.start[members], stack.end[members]], axis=1)  # (g, 2G, 3)
    lo, hi = ends.min(axis=1), ends.max(axis=1)
    mid = (lo + hi) / 2
    reach = np.sqrt(np.einsum("gki,gki->gk", ends - mid[:, None], ends - mid[:, None])).max(axis=1)
    Wm = W[members]  # (g, G, 3)
    Wg = Wm.mean(axis=1)
    dw = np.sqrt(np.einsum("gki,gki->gk", Wm - Wg[:, None], Wm - Wg[:, None])).max(axis=1)
    r1max = max(abs(cover.y0), abs(cover.y0 + _ROOT * cover.wy))
    grow = (reach + r1max * dw) * (1 + 1e-12) + 1e-15 * (1 + stack.scale)
    gstack = StackedPieces(mid, mid.copy(), np.broadcast_to(np.eye(3), (g, 3, 3)), g, stack.scale)
    rest = np.setdiff1d(candidates, members.ravel())
    return gstack, Wg, grow, shared, members, rest


def _prove_grouped(
    stack: StackedPieces,
    leg: int,
    u: Array,
    W: Array,
    tests: Sequence[Test],
    candidates: Index,
    cover: _Cover,
    planes_scale: float,
) -> tuple[Index, Index, Array, NDArray[np.int64], Index, Index]:
    """:func:`_prove`, groups of segments first: a proved group proves its members."""
    got = _groups(stack, W, tests, candidates, cover) if len(candidates) > _GROUPS_FROM else None
    if got is None:
        return _prove(stack, leg, u, W, tests, candidates, cover, planes_scale)
    gstack, Wg, grow, shared, members, _rest = got
    ok_groups = _prove(
        gstack, leg, u, Wg, shared, np.arange(len(members)), cover, planes_scale, grow, _GROUP_DEPTH
    )[0]
    done = members[ok_groups].ravel()
    left = np.setdiff1d(candidates, done)
    proved, *others = _prove(stack, leg, u, W, tests, left, cover, planes_scale)
    return (np.union1d(proved, done), *others)  # type: ignore[return-value]


def _pick(p: Index, score: Array, top: NDArray[np.int64], which: Index) -> Index:
    """The worst violating piece per (root cell, test)."""
    if not len(p):
        return np.zeros(0, np.intp)
    key = top * 1024 + which
    order = np.lexsort((-score, key))
    key = key[order]
    first = np.r_[True, key[1:] != key[:-1]]
    return np.unique(p[order][first])


# --- the sub-problem on a working set ----------------------------------------------------


def restricted(problem: Problem, stack: StackedPieces, working: dict[int, Index]) -> Problem:
    """The problem on each leg's working set: a new problem whose legs see only their pieces.

    Its pieces keep their numbers in the original file (and their names and
    path velocities).  The sub-problem is not validated again: the problem
    was, and a working set may hold no segment with a speed, where a
    ``leg_velocity`` with ``along_path`` is just its global velocities
    (a problem read from a file with no speed at all is refused).
    """
    union = np.unique(np.concatenate([np.asarray(s, np.intp) for s in working.values()]))
    segs = tuple(problem.segments[i] for i in union if i < stack.segments)
    boxes = tuple(problem.boxes[i - stack.segments] for i in union if i >= stack.segments)
    sub = copy.copy(problem)  # a new identity: the caches keyed by problem start empty
    object.__setattr__(sub, "segments", segs)
    object.__setattr__(sub, "boxes", boxes)
    made: dict[int, Piece] = {int(i): stack.piece(int(i)) for i in union}
    poses: dict[int, tuple[base.LegPose, ...]] = {}
    for leg, chosen in working.items():
        u = problem.robot.base_dirs[leg]
        v = problem.robot.platform_dirs[leg]
        poses[leg] = tuple(
            base.LegPose(leg, made[int(i)], u, made[int(i)].rotation @ v) for i in np.sort(chosen)
        )
    base.register_poses(sub, poses, tuple(made[int(i)] for i in union))
    return sub


def _progress(text: str) -> None:
    if sys.stderr.isatty():
        sys.stderr.write("\r" + text[:100] + "\x1b[K")
        sys.stderr.flush()


def filtered_region(
    problem: Problem,
    key: int | None,
    tolerance: float,
    engine: Callable[[Problem, int | None, float], BaseGeometry],
) -> BaseGeometry:
    """The correct region of plane ``key``, the engine run only on the pieces that can bind.

    ``engine(problem, key, tolerance)`` computes a plane's region exactly
    (``region.plane_region``); it is called on sub-problems whose legs see
    a working set each (:func:`restricted`).  See the module's docstring
    for why the answer is the engine's answer on the whole workspace.
    """
    stack = stacked(problem)
    legs = list(problem.legs_of(key))
    robot = problem.robot
    x0, y0, x1, y1 = problem.plane.bounds
    planes_scale = max(abs(x0), abs(x1)) + max(abs(y0), abs(y1))
    W = {leg: np.einsum("nij,j->ni", stack.rotation, robot.platform_dirs[leg]) for leg in legs}
    tests = {leg: _tests(problem, leg, stack) for leg in legs}
    working: dict[int, Index] = {leg: np.zeros(0, np.intp) for leg in legs}
    open_: dict[int, Index] = {leg: np.arange(stack.count) for leg in legs}
    region: BaseGeometry = shapely.box(x0, y0, x1, y1)
    step = 0
    try:
        while True:
            step += 1
            added = False
            for k, leg in enumerate(legs):
                if not len(open_[leg]) or not tests[leg]:
                    open_[leg] = np.zeros(0, np.intp)
                    continue
                _progress(
                    f"region: pass {step}, leg {k + 1}/{len(legs)}, "
                    f"{len(open_[leg])} pieces to prove"
                )
                cover = _Cover(region, 2 * tolerance)
                candidates = open_[leg]
                if step == 1 and len(candidates) > _SEED:
                    # On the whole rectangle nearly every piece fails at once:
                    # a sample of the path seeds the working set, the next
                    # passes test every piece.
                    candidates = candidates[:: -(-len(candidates) // _SEED)]
                proved, vp, vs, vt, vw, deep = (_prove if step == 1 else _prove_grouped)(
                    stack,
                    leg,
                    robot.base_dirs[leg],
                    W[leg],
                    tests[leg],
                    candidates,
                    cover,
                    planes_scale,
                )
                # Few violators left: take them all (extra pieces are harmless;
                # one per pass would cost one engine run each).
                every = np.unique(vp)
                picked = every if len(every) <= _ALL else _pick(vp, vs, vt, vw)
                new = np.union1d(picked, deep)
                if len(new):
                    added = True
                    working[leg] = np.union1d(working[leg], new)
                still = np.setdiff1d(open_[leg], proved)
                open_[leg] = np.setdiff1d(still, working[leg])
            if not added:
                return region
            for leg in legs:
                if not len(working[leg]):
                    working[leg] = np.zeros(1, np.intp)  # every leg needs a piece
            _progress(
                f"region: pass {step}, exact region on "
                f"{sum(len(s) for s in working.values())} leg pieces"
            )
            region = engine(restricted(problem, stack, working), key, tolerance)
            if region.is_empty:
                return region
    finally:
        if sys.stderr.isatty():
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


def region_of(
    problem: Problem,
    key: int | None,
    tolerance: float,
    engine: Callable[[Problem, int | None, float], BaseGeometry],
) -> BaseGeometry:
    """The plane's region: filtered when the workspace has many pieces (the region's hook)."""
    n = len(problem.segments) + len(problem.boxes)
    if n <= SMALL or not supported(problem):
        return engine(problem, key, tolerance)
    return filtered_region(problem, key, tolerance, engine)


def worst_pieces(problem: Problem, R1: Array, r1: Array) -> dict[int, Index]:
    """Per leg, the pieces where some constraint of ``check`` takes its worst value.

    At the design ``(R1[leg], r1[leg])`` every piece is evaluated in blocks
    of :data:`CHUNK`; for each velocity (all of them, as ``check`` reports),
    each length bound and each joint angle, every piece within ``1e-9`` of the
    worst value is kept (so rounding cannot change which piece ``check``
    names).  ``check`` then runs on the problem restricted to these pieces
    (:func:`restricted`), whose numbers are the file's.
    """
    stack = stacked(problem)
    robot = problem.robot
    out: dict[int, Index] = {}
    for leg in range(robot.legs):
        u = robot.base_dirs[leg]
        W = np.einsum("nij,j->ni", stack.rotation, robot.platform_dirs[leg])
        tests: list[Test] = [_Length(None, None, -1)]
        for j, c in enumerate(problem.constraints):
            if isinstance(c, LegVelocity):
                for vel in c.translations:
                    speed = float(np.linalg.norm(vel))
                    tests.append(_Cos(vel / speed, 1.0, True, j, speed))
                if c.along_path and stack.velocity is not None:
                    # Every segment's own path velocity (check reports them all).
                    sp = np.sqrt(np.einsum("ij,ij->i", stack.velocity, stack.velocity))
                    safe = np.where(sp > 0, sp, 1.0)
                    tests.append(_Cos(stack.velocity / safe[:, None], 1.0, True, j, sp))
            elif isinstance(c, JointAngle):
                axis = (
                    c.axis
                    if c.joint is Joint.BASE
                    else np.einsum("nij,j->ni", stack.rotation, c.axis)
                )
                tests.append(_Cos(axis, 1.0, False, j))
        columns: list[list[Array]] = [[] for _ in range(2 * len(tests))]
        for a in range(0, stack.count, CHUNK):
            p = np.arange(a, min(a + CHUNK, stack.count))
            v = _values(stack, W, u, tests, p, np.full(len(p), R1[leg]), np.full(len(p), r1[leg]))
            columns[0].append(-v.lmin)
            columns[1].append(v.lmax)
            for k, (t, cv) in enumerate(zip(tests, v.cos, strict=True)):
                if isinstance(t, _Cos) and cv is not None:
                    gmax, gmin = cv
                    if not t.two_sided:
                        columns[2 * k].append(-gmin)
                    elif np.ndim(t.speed) == 0:
                        columns[2 * k].append(np.maximum(gmax, -gmin))
                    else:
                        sp = np.asarray(t.speed_at(p))
                        g = sp * np.maximum(gmax, -gmin)
                        columns[2 * k].append(np.where(sp > 0, g, -np.inf))
        chosen: list[Index] = []
        for col in columns:
            if col:
                values = np.concatenate(col)
                best = values.max()
                if np.isfinite(best):
                    chosen.append(np.flatnonzero(values >= best - 1e-9 * (1 + abs(best))))
        out[leg] = np.unique(np.concatenate(chosen))
    return out
