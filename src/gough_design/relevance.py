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
   The run after the first pass (on the whole rectangle) only bounds the
   second pass, so it is drawn at a coarser tolerance (:data:`_COARSE`) and
   its cover grown by as much; the answer is always drawn at the tolerance.
4. From the second pass on, runs of consecutive segments are proved together
   first, as a tree of groups (:func:`_tree`): every leg vector of a group
   lies within ``grow`` of a leg vector of its chord, so the turning bound
   with ``rho + grow`` proves the group's tests for every member; per-piece
   axes (path velocities, platform joint angles) are bounded by a cone of
   axes (:func:`_cone`).  A group never decides a violation: where it is not
   proved, the cell passes to its children, down to single pieces.  A
   group's chord is the nearest of three shapes (:func:`_shape`), its
   ``grow`` takes ``|r1|`` over the cell (:meth:`_Tier.grow_at`), and the
   shapes are built once per pass for all legs (:func:`_shapes`);
   docs/derivation.md section 11 has the proofs.

Every array over (pieces x cells) or (pieces x designs) is built in chunks
of at most :data:`CHUNK` pairs, so memory does not grow with the product of
the two sizes; the cells waiting to be proved are bounded too
(:class:`_Queue`), and drawn in batches as large as a chunk allows, since
numpy's cost is per call more than per pair.  Single pieces' batches are
then evaluated in slices (:data:`_SLICE`), whose temporaries stay in the
cache, with the same bits as one pass.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ._types import Array, Index, Mask

# shapely is imported where a region is drawn or tested: ``check`` runs
# :func:`at_design` only (start-up time, bench/bench_startup.py).
from .constraints.fast import CosineAtLevel, FastTest, LengthInRange, LinearSpeed
from .kinematics import segment_cos_candidates, segment_cos_range
from .problem import Problem
from .progress import Progress
from .workspace import SMALL as _SMALL
from .workspace import StackedPieces

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["CHUNK", "StackedPieces", "filtered_region", "region_of"]


#: Largest number of (piece, design) pairs evaluated in one numpy pass.
CHUNK = 1 << 17

#: Up to this many pieces the engine runs on the whole workspace directly (the
#: workspace's own constant; ``check`` skips this module below it).
SMALL = _SMALL

#: Cells per side of the quadtree's first level, and how many times a cell
#: may be split before an undecided piece joins the working set.
_ROOT = 8
_DEPTH = 7

#: From the second pass on, cells start at this level of the quadtree: a
#: root cell is rarely small enough to prove a piece on the first pass's
#: region, so starting one level down saves the (piece, cell) pairs spent on
#: root cells that only split.  The level is fixed, not learned as a pass
#: goes: the first pieces of a pass do not tell about the rest.  The pairs
#: per start level are in CHANGELOG.md (bench/bench_paths.py's problems).
_START = 1

#: The worst violating piece of each test is picked in each cell of a
#: ``_PICK x _PICK`` grid over the region (several pieces per pass, fewer passes).
_PICK = 8

#: Pieces sampled along the workspace for the first pass, on the whole rectangle.
_SEED = 1024

#: The engine's first run (after the first pass, on the whole rectangle)
#: bounds the second pass, which tests every piece still open on its region;
#: it is the answer only if that pass adds nothing, and is then drawn again.
#: So it draws at this multiple of the tolerance (capped at 1e-3 of the
#: plane's shorter side), and the pass's cover grows by as much
#: (docs/derivation.md section 11): the bench walks' first run costs a
#: quarter less CPU, with the same working sets (CHANGELOG.md).
_COARSE = 10.0


_EPS = float(np.finfo(float).eps)


def stacked(problem: Problem) -> StackedPieces:
    """The problem's pieces as arrays (``problem.workspace.stacked``)."""
    return problem.workspace.stacked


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


def supported(problem: Problem, pointwise: bool = False) -> bool:
    """Whether every constraint of the problem gives fast tests (``Constraint.fast_tests``).

    ``pointwise``: for :func:`worst_pieces` at one design, which takes turning
    speeds too (the region's filter does not: its bounds are for translations).
    """
    if not pointwise and problem.has_rotation_rates:
        return False
    return all(c.has_fast_tests for c in problem.constraints)


def _tests(problem: Problem, leg: int, stack: StackedPieces) -> list[Test]:
    """The region filter's tests of one leg: the constraints' fast tests that can fail."""
    out: list[Test] = []
    for j, c in enumerate(problem.constraints):
        for t in c.fast_tests(leg, stack):
            test = _region_test(t, j, stack)
            if test is not None:
                out.append(test)
    return out


def _region_test(t: FastTest, j: int, stack: StackedPieces) -> Test | None:
    """One fast test as the filter's, or None where it holds everywhere."""
    if isinstance(t, LengthInRange):
        return _Length(t.lo, t.hi, j)
    if isinstance(t, CosineAtLevel):
        if t.max_deg >= 180:
            return None
        return _Cos(t.axes(stack.rotation), t.level, False, j, max_deg=t.max_deg)
    assert t.omega is None, "the region's filter takes no turning speed (supported)"
    if t.per_piece:
        return _path_test(t, j)
    speed = float(np.linalg.norm(t.velocity))
    if speed > t.bound:
        return _Cos(t.velocity / speed, t.bound / speed, True, j, speed, t.bound)
    return None  # |leg speed| <= |V| <= bound everywhere


def _path_test(t: LinearSpeed, j: int) -> _Cos | None:
    """A velocity per piece (``along_path``) as one per-piece test (None: none binds).

    On a segment with a path velocity faster than the leg's bound the test is
    the engine's: ``speed_p |g_p| <= bound`` with ``g_p`` the cosine of the
    leg with the segment's direction.  Elsewhere (no speed, a box, or too
    slow to bind: ``|leg speed| <= speed``) the level is infinite and the
    speed zero, so the test always holds.
    """
    bound = t.bound
    speed = np.sqrt(np.einsum("ij,ij->i", t.velocity, t.velocity))
    fast = speed > bound
    if not fast.any():
        return None
    safe = np.where(fast, speed, 1.0)
    axis = np.where(fast[:, None], t.velocity / safe[:, None], np.array([0.0, 0.0, 1.0]))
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


def _dot(a: Sequence[Array], b: Sequence[Array]) -> Array:
    """Row-by-row dot products of 3-vectors given per coordinate: ``np.einsum("ij,ij->i")``'s bits.

    einsum sums a row in two accumulators, the even and the odd coordinates:
    ``(a0 b0 + a2 b2) + a1 b1`` (tests/test_relevance_speed.py checks the bits),
    here as three products and two sums over whole columns: einsum's inner
    loop runs once per row, far slower on (n, 3) arrays (CHANGELOG.md).
    """
    out: Array = (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1]
    return out


def _columns(x: Array) -> list[Array]:
    """The three columns of an (n, 3) array (views)."""
    return [x[:, 0], x[:, 1], x[:, 2]]


@dataclass
class _Values:
    """Exact extremes at the pairs' designs: lengths, and per cosine test gmax and gmin."""

    lmin: Array
    lmax: Array
    cos: list[tuple[Array, Array] | None]
    #: From ``A'`` at the design to the middle of the piece, and the piece's half size.
    mid: Array | None = None
    half: Array | None = None
    #: ``mid``'s columns, as computed (contiguous), or None: views of ``mid``.
    mid_columns: list[Array] | None = None


def _segment_values(
    stack: StackedPieces,
    W: Array,
    u: Array,
    tests: Sequence[Test],
    p: Index,
    R1: Array,
    r1: Array,
    w: Array | None = None,
    directional: bool = True,
) -> _Values:
    """:func:`_values` on segments: the closed forms of ``kinematics`` written out per component.

    The cosines are :func:`~gough_design.kinematics.segment_cos_candidates`
    (ends and the critical point ``-c0 / c1``, as ``segment_cos_range``), the
    lengths the formulas of :func:`~gough_design.kinematics.segment_length_extremes`
    (the foot ``-X0.d / d.d``), on one array per coordinate: the hot loop of
    the proof.  Also (``directional``) the leg vector to the segment's middle
    and its half length (for :func:`_proved`; not for the violations
    alone).  ``w``: ``W.take(p, axis=0)``, if the caller has it.
    """
    G = stack.columns.take(p, axis=1)  # one gather: starts and directions, row by row
    S, D = G[:3], G[3:]
    # rows, then a view (cheaper than W.T.take(p, axis=1))
    Wp = (W.take(p, axis=0) if w is None else w).T
    # Written with in-place operations (see :func:`_widen`): the operations and
    # their order are those of the formulas in the comments, so are the bits.
    X = []
    for i in range(3):  # S - R1 u + r1 W
        x = R1 * u[i]
        np.subtract(S[i], x, out=x)
        x += r1 * Wp[i]
        X.append(x)
    xx, xd, dd = _sum3(X, X), _sum3(X, D), _sum3(D, D)  # X.X, X.d, d.d
    xd2 = 2 * xd
    x1x1 = xx + xd2  # xx + 2 xd + dd
    x1x1 += dd
    with np.errstate(divide="ignore", invalid="ignore"):
        foot = np.negative(xd)  # clip(where(dd > 0, -xd / dd, 0), 0, 1)
        foot /= dd
    foot = np.where(dd > 0, foot, 0.0)
    np.clip(foot, 0.0, 1.0, out=foot)
    lmin = foot * dd  # sqrt(max(xx + foot (2 xd + foot dd), 0))
    lmin += xd2
    lmin *= foot
    lmin += xx
    np.maximum(lmin, 0.0, out=lmin)
    np.sqrt(lmin, out=lmin)
    lmax = np.maximum(xx, x1x1)
    np.sqrt(lmax, out=lmax)
    cos: list[tuple[Array, Array] | None] = []
    for t in tests:
        if not isinstance(t, _Cos):
            cos.append(None)
            continue
        a = t.axis if t.axis.ndim == 1 else t.axis.T.take(p, axis=1)
        xa, da = _sum3(X, a), _sum3(D, a)
        g0, g1, gs = segment_cos_candidates(xa, xx, xd, da, dd, x1x1)
        gmax = np.maximum(g0, g1)
        np.maximum(gmax, gs, out=gmax)
        np.minimum(g0, g1, out=g0)
        np.minimum(g0, gs, out=g0)
        cos.append((gmax, g0))
    if not directional:
        return _Values(lmin, lmax, cos)
    parts = []
    for i in range(3):  # X + 0.5 d
        m = 0.5 * D[i]
        m += X[i]
        parts.append(m)
    half = np.sqrt(dd)  # sqrt(dd) / 2 (1 + 1e-12)
    half /= 2
    half *= 1 + 1e-12
    return _Values(lmin, lmax, cos, np.stack(parts, axis=1), half, parts)


def _sum3(a: Sequence[Array] | Array, b: Sequence[Array] | Array) -> Array:
    """``a0 b0 + a1 b1 + a2 b2`` (left to right), one temporary."""
    out: Array = a[0] * b[0]
    t = a[1] * b[1]
    out += t
    np.multiply(a[2], b[2], out=t)
    out += t
    return out


def _widen(g: Array, alpha: Array, sign: float) -> Array:
    """``g + sign alpha (sqrt(max(0, 1 - g^2)) + alpha)``: the turning bound, in place.

    ``sign`` 1 or -1; the operations and their order are the formula's (products
    and sums commute in floating point), on one temporary: each fresh array
    of a batch's size costs an allocation and cache misses (CHANGELOG.md).
    """
    t = g * g
    np.subtract(1, t, out=t)
    np.maximum(0.0, t, out=t)
    np.sqrt(t, out=t)
    t += alpha
    t *= alpha
    if sign > 0:
        t += g
    else:
        np.subtract(g, t, out=t)
    return t


def _values(
    stack: StackedPieces,
    W: Array,
    u: Array,
    tests: Sequence[Test],
    p: Index,
    R1: Array,
    r1: Array,
    w: Array | None = None,
    directional: bool = True,
) -> _Values:
    """Exact extremes of piece ``p[k]`` at design ``(R1[k], r1[k])``, for a leg (``u``, ``W``).

    ``w`` and ``directional``: see :func:`_segment_values` (segments only).
    """
    seg = p < stack.segments
    if seg.all():
        return _segment_values(stack, W, u, tests, p, R1, r1, w, directional)
    start, end = stack.start[p], stack.end[p]
    mid = (start + end) / 2 - (R1[:, None] * u - r1[:, None] * W[p])
    half = np.sqrt(np.einsum("ij,ij->i", end - start, end - start)) / 2 * (1 + 1e-12)
    lmin = np.empty(len(p))
    lmax = np.empty(len(p))
    cos: list[tuple[Array, Array] | None] = []
    for t in tests:
        cos.append((np.empty(len(p)), np.empty(len(p))) if isinstance(t, _Cos) else None)
    s, b = np.flatnonzero(seg), np.flatnonzero(~seg)
    if len(s):
        sv = _segment_values(stack, W, u, tests, p[s], R1[s], r1[s], directional=False)
        lmin[s], lmax[s] = sv.lmin, sv.lmax
        for out, got in zip(cos, sv.cos, strict=True):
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
    # In-place operations (see :func:`_widen`), each formula in a comment.
    ml = 64 * _EPS * scale  # rounding of a length at the centre
    delta = v.lmin - ml
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(delta > rho, rho / delta, np.inf)
    ok = np.isfinite(ratio)
    alpha = _alpha(ratio)
    safe = np.where(ok, delta, 1.0)
    mg = ml / safe  # 1e-12 + 64 eps scale / safe: rounding of a cosine
    mg += 1e-12
    directional = v.mid is not None and v.half is not None
    if directional:
        assert v.mid is not None and v.half is not None
        # Dot products with e = mid / |mid| as mid's over |mid|: no (n, 3) array
        # per test (rounding moves them by ulps, far inside the 1e-12 added).
        m = v.mid_columns or _columns(v.mid)
        wc = _columns(w)
        ym = _dot(m, m)
        np.sqrt(ym, out=ym)
        inv = np.where(ym > 0, ym, 1.0)  # 1 / where(ym > 0, ym, 1)
        np.divide(1.0, inv, out=inv)
        e_u = v.mid @ u
        e_u *= inv
        e_w = _dot(m, wc)
        e_w *= inv
        spread = v.half / safe  # half / safe (1 + 1e-12) + 1e-15
        spread *= 1 + 1e-12
        spread += 1e-15
        move = np.abs(e_u)  # min(hx (|e_u| + 1e-12 + spread) + hy (...), rho)
        move += 1e-12
        move += spread
        move *= hx
        t = np.abs(e_w)
        t += 1e-12
        t += spread
        t *= hy
        move += t
        np.minimum(move, rho, out=move)
        second = rho * rho  # rho^2 / (2 safe)
        second /= 2 * safe
        tau = 3 * v.half  # 3 half / safe^2 (1 + 1e-12) + 1e-15
        tau /= safe * safe
        tau *= 1 + 1e-12
        tau += 1e-15
    else:
        move, second = rho, rho * 0.0
    for t_, cv in zip(tests, v.cos, strict=True):
        if isinstance(t_, _Length):
            if t_.lo is not None:
                x = v.lmin - move  # lmin - move - ml
                x -= ml
                ok &= x >= t_.lo
            if t_.hi is not None:
                x = v.lmax + move  # lmax + move + second + ml
                x += second
                x += ml
                ok &= x <= t_.hi
            continue
        assert cv is not None
        gmax, gmin = cv
        hi = gmax + mg
        lo = gmin - mg
        up = _widen(np.minimum(hi, 1.0), alpha, 1.0)
        down = _widen(np.maximum(lo, -1.0), alpha, -1.0)
        if directional:
            assert v.mid is not None and v.half is not None
            # grad g = (a - g_m e) / |mid|, dotted with u and w.
            a_u: float | Array
            if t_.axis.ndim == 2:
                a = t_.axis.take(p, axis=0)
                ac = _columns(a)
                gm = _dot(ac, m)
                a_u, a_w = a @ u, _dot(ac, wc)
            else:
                gm = v.mid @ t_.axis
                a_u, a_w = float(t_.axis @ u), w @ t_.axis
            gm *= inv
            # lin = hx (|(a_u - gm e_u) inv| + 1e-12 + tau) + hy (the same with w)
            lin = gm * e_u
            np.subtract(a_u, lin, out=lin)
            lin *= inv
            np.abs(lin, out=lin)
            lin += 1e-12
            lin += tau
            lin *= hx
            x = gm * e_w
            np.subtract(a_w, x, out=x)
            x *= inv
            np.abs(x, out=x)
            x += 1e-12
            x += tau
            x *= hy
            lin += x
            with np.errstate(divide="ignore", invalid="ignore"):
                x = 1.5 * rho  # where(ok, 1.5 rho rho / (safe - rho)^2, inf)
                x *= rho
                d = safe - rho
                d *= d
                x /= d
            rest = np.where(ok, x, np.inf)
            hi += lin  # min(up, gmax + mg + lin + rest)
            hi += rest
            np.minimum(up, hi, out=up)
            lo -= lin  # max(down, gmin - mg - lin - rest)
            lo -= rest
            np.maximum(down, lo, out=down)
        level = t_.level_at(p)
        if t_.two_sided:
            up += mg
            ok &= up <= level
        down -= mg
        ok &= down >= (-level if t_.two_sided else level)
    return ok


def _alpha(ratio: Array) -> Array:
    """``asin(min(ratio, 1)) (1 + 1e-12) + 1e-15``: the turning angle, widened, in place."""
    a = np.minimum(ratio, 1.0)
    np.arcsin(a, out=a)
    a *= 1 + 1e-12
    a += 1e-15
    return a


# --- the proof pass ---------------------------------------------------------------------


@dataclass
class _Cells:
    """Square-ish cells of the quadtree, one per pair: level, indices, and the node.

    ``tier`` 0: ``node`` is a piece; ``tier`` t >= 1: a group of the tree's
    tier ``t`` (:func:`_tree`).  One tier per batch.
    """

    level: NDArray[np.int64]
    ix: NDArray[np.int64]
    iy: NDArray[np.int64]
    node: Index
    tier: int = 0

    def __len__(self) -> int:
        return len(self.node)

    def take(self, keep: Mask | Index) -> _Cells:
        # A mask as indices first: numpy's boolean indexing of a random mask
        # costs 8x ``flatnonzero`` and ``take`` (branch misses), four times here.
        i = np.flatnonzero(keep) if keep.dtype == np.bool_ else keep
        return _Cells(
            self.level.take(i), self.ix.take(i), self.iy.take(i), self.node.take(i), self.tier
        )

    @staticmethod
    def join(batches: Sequence[_Cells]) -> _Cells:
        """Batches of one tier as one."""
        if len(batches) == 1:
            return batches[0]
        return _Cells(
            np.concatenate([b.level for b in batches]),
            np.concatenate([b.ix for b in batches]),
            np.concatenate([b.iy for b in batches]),
            np.concatenate([b.node for b in batches]),
            batches[0].tier,
        )

    def split(self) -> _Cells:
        """Each cell's four children (same nodes)."""
        return _Cells(
            np.repeat(self.level + 1, 4),
            (2 * self.ix[:, None] + _KIDS_X).ravel(),  # np.tile's values, without its copies
            (2 * self.iy[:, None] + _KIDS_Y).ravel(),
            np.repeat(self.node, 4),
            self.tier,
        )


#: The offsets of a cell's four children in the level below.
_KIDS_X = np.array([0, 1, 0, 1], np.int64)
_KIDS_Y = np.array([0, 0, 1, 1], np.int64)


def _is_rectangle(region: BaseGeometry) -> bool:
    """Whether ``region`` is a polygon whose four corners are its bounding box's."""
    import shapely

    if region.geom_type != "Polygon" or shapely.get_num_interior_rings(region):
        return False
    xy = shapely.get_coordinates(region)
    if len(xy) != 5:
        return False
    x0, y0, x1, y1 = region.bounds
    corners = {(float(x), float(y)) for x, y in xy[:4]}
    return corners == {(x0, y0), (x0, y1), (x1, y0), (x1, y1)}


class _Cover:
    """The quadtree over a bounding box, and which cells meet the (grown) region.

    What is known of each cell (not asked yet, meets, misses) is kept in one
    flat array over the levels ``0 .. _DEPTH`` (1.4 million cells at most).
    """

    def __init__(self, region: BaseGeometry, grow: float) -> None:
        import shapely

        self.region = region
        self.grow = grow
        x0, y0, x1, y1 = region.bounds
        self.x0, self.y0 = x0 - grow, y0 - grow
        self.wx = max(x1 - x0 + 2 * grow, 1e-300) / _ROOT
        self.wy = max(y1 - y0 + 2 * grow, 1e-300) / _ROOT
        shapely.prepare(region)
        #: The region's bounds when it is that rectangle (the first pass's):
        #: its point and box tests are then comparisons (:meth:`contains`).
        self.rect = (x0, y0, x1, y1) if _is_rectangle(region) else None
        sides = _ROOT << np.arange(_DEPTH + 1, dtype=np.int64)
        # Half sides of the cells per level (what ``wx * f / 2``, f = 2^-level, gives).
        f = 1.0 / (1 << np.arange(_DEPTH + 1, dtype=np.int64)).astype(float)
        self._hx, self._hy = self.wx * f / 2, self.wy * f / 2
        self._offset = np.r_[0, np.cumsum(sides * sides)].astype(np.int64)
        self._known = np.zeros(int(self._offset[-1]), np.int8)  # 0 not asked, 1 meets, 2 misses
        self._slot: NDArray[np.intp] | None = None  # scratch for :meth:`meets`

    def contains(self, x: Array, y: Array) -> Mask:
        """``shapely.contains_xy(region, x, y)``: inside, not on the boundary."""
        if self.rect is None:
            import shapely

            got: Mask = shapely.contains_xy(self.region, x, y)
            return got
        x0, y0, x1, y1 = self.rect
        inside: Mask = (x > x0) & (x < x1) & (y > y0) & (y < y1)
        return inside

    def geometry(
        self, level: NDArray[np.int64], ix: NDArray[np.int64], iy: NDArray[np.int64]
    ) -> tuple[Array, Array, Array, Array]:
        hx, hy = self._hx.take(level), self._hy.take(level)
        cx = self.x0 + (2 * ix + 1) * hx
        cy = self.y0 + (2 * iy + 1) * hy
        return cx, cy, hx, hy

    def meets(self, level: NDArray[np.int64], ix: NDArray[np.int64], iy: NDArray[np.int64]) -> Mask:
        key = self._offset[level] + ix * (_ROOT << level) + iy
        state = self._known[key]
        new = np.flatnonzero(state == 0)
        if len(new):
            import shapely

            # The distinct keys, in no order (np.unique sorts): each key
            # writes its position, and the position that stuck is kept.
            fresh = key.take(new)
            if self._slot is None:
                self._slot = np.empty(len(self._known), np.intp)
            at = np.arange(len(fresh))
            self._slot[fresh] = at
            uniq = fresh[self._slot[fresh] == at]
            lv = np.searchsorted(self._offset, uniq, side="right") - 1
            rest = uniq - self._offset[lv]
            side = _ROOT << lv
            cx, cy, hx, hy = self.geometry(lv, rest // side, rest % side)
            # The cell grown by a square of half side ``grow`` holds the cell
            # grown by a disc of that radius: a superset of the cells wanted.
            g = self.grow
            # A box whose centre lies in the region meets it: a point test
            # (a tenth of the cost) first, the boxes only for the others.
            hit = self.contains(cx, cy)
            out = np.flatnonzero(~hit)
            if len(out) and self.rect is not None:
                # Closed boxes meet the rectangle where their ranges overlap.
                ox, oy, ow, oh = cx[out], cy[out], hx[out], hy[out]
                x0, y0, x1, y1 = self.rect
                hit[out] = (
                    (ox - ow - g <= x1)
                    & (ox + ow + g >= x0)
                    & (oy - oh - g <= y1)
                    & (oy + oh + g >= y0)
                )
            elif len(out):
                ox, oy, ow, oh = cx[out], cy[out], hx[out], hy[out]
                boxes = shapely.box(ox - ow - g, oy - oh - g, ox + ow + g, oy + oh + g)
                # The region first: shapely uses a prepared geometry only as the
                # first argument (the boxes first cost 18x, each box scanning
                # the region's edges); the predicate is symmetric.
                hit[out] = shapely.intersects(self.region, boxes)
            self._known[uniq] = np.where(hit, 1, 2)
            state = self._known[key]
        hits: Mask = state == 1
        return hits


class _Queue:
    """Batches of cells waiting to be proved, one list per tier, drawn so as to make large batches.

    numpy's cost is per call far more than per pair, so a batch joins the
    waiting pairs of its tier, the last pushed first, up to :data:`CHUNK`.
    The highest tier is drawn first (its groups prove the most per pair),
    except that a tier holding more than :data:`_FULL` pairs is drained
    first, the lowest such tier first.

    The bound: a batch pushes at most ``4 CHUNK`` pairs into its own tier
    (a split) and as many into the tier below (a group's children); while
    the lowest full tier is drained no tier above it receives anything.  A
    tier reaches at most ``_FULL + 4 CHUNK`` before it is drained, and while
    drained, last in first out, it keeps at most ``3 CHUNK`` per level of
    the quadtree: at most ``_FULL + CHUNK (3 _DEPTH + 7)`` pairs per tier,
    whatever the number of pieces and cells (tested with a small chunk).
    """

    def __init__(self) -> None:
        self.tiers: dict[int, list[_Cells]] = {}
        self.size: dict[int, int] = {}

    def push(self, cells: _Cells) -> None:
        if len(cells):
            self.tiers.setdefault(cells.tier, []).append(cells)
            self.size[cells.tier] = self.size.get(cells.tier, 0) + len(cells)

    def pop(self) -> _Cells | None:
        waiting = [t for t, n in self.size.items() if n]
        if not waiting:
            return None
        full = [t for t in waiting if self.size[t] > _FULL]
        tier = min(full) if full else max(waiting)
        parts = self.tiers[tier]
        taken = [parts.pop()]
        count = len(taken[0])
        while parts and count + len(parts[-1]) <= CHUNK:
            taken.append(parts.pop())
            count += len(taken[-1])
        out = _Cells.join(taken)
        if len(out) > CHUNK:
            parts.append(out.take(np.arange(CHUNK, len(out))))
            out = out.take(np.arange(CHUNK))
        self.size[tier] -= len(out)
        return out


#: A tier's waiting pairs above which it is drawn first (see :class:`_Queue`).
_FULL = CHUNK // 2


@dataclass(frozen=True, eq=False)
class _Tier:
    """One tier of the tree of groups over the candidate segments (see :func:`_tree`)."""

    stack: StackedPieces  #: each group's chord (a segment, or a point where that bounds tighter)
    W: Array  #: (g, 3) the mean of the members' ``w_p``
    grow: Array  #: (g,) every member's leg vector lies within this of the chord's
    tests: list[Test]  #: the tests shared by the members, and the per-piece ones as cones
    below: int  #: nodes of the tier below (tier 1: the members)
    radius: Array  #: (g,) every member's points lie within this of the chord
    dw: Array  #: (g,) the largest ``|w_p - w_g|`` of a member
    slack: float  #: added to ``grow`` for rounding

    def grow_at(self, p: Index, r1max: Array) -> Array:
        """``grow`` of groups ``p`` on cells where ``|r1| <= r1max`` (at most :attr:`grow`)."""
        got: Array = (self.radius[p] + r1max * self.dw[p]) * (1 + 1e-12) + self.slack
        return np.minimum(got, self.grow[p])

    @property
    def count(self) -> int:
        return self.stack.count


#: Children per group of the tree of segments (see :func:`_tree`).
_GROUP = 4

#: The tree is built when a pass has more candidates than this.
_GROUPS_FROM = 512

#: A group that fails on a cell splits the cell while the cell's own reach
#: ``rho`` is above ``_SPLIT`` times the group's ``grow``, else the group.
_SPLIT = 1.0

#: Groups split cells down to this level at most (then their children take them).
_GROUP_DEPTH = 4

#: A leg whose candidates hold this share of the segments uses the pass's shared groups.
_SHARED = 0.9


def _point_segment(q: Array, a: Array, b: Array) -> Array:
    """Distance from points ``q`` to the segments ``[a, b]`` (row by row)."""
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(np.where(dd > 0, np.einsum("ij,ij->i", q - a, d) / dd, 0.0), 0.0, 1.0)
    x = a + t[:, None] * d - q
    out: Array = np.sqrt(np.einsum("ij,ij->i", x, x))
    return out


def _cone(t: _Cos, axis: Array, level: Array, starts: Index, gid: Index) -> tuple[Array, Array]:
    """A per-piece cosine test for whole groups: one axis and one level per group.

    With ``a_g`` the group's axis and ``beta >= angle(a_p, a_g)`` for every
    member ``p`` (two-sided: ``a_p`` signed towards the group's first
    active member), the triangle inequality on the sphere gives
    ``angle(X, a_p) >= angle(X, a_g) - beta`` and ``<= angle(X, a_g) + beta``.

    - Two-sided, ``|g_p| <= l_p`` is ``angle(X, +-a_p) >= theta_p = acos l_p``:
      it holds where ``angle(X, +-a_g) >= theta_p + beta``: for every
      member where ``|g_g| <= cos(max_p theta_p + beta)`` (none where that
      angle reaches 90 degrees: level -1, never proved).
    - One-sided, ``g_p >= l`` is ``angle(X, a_p) <= theta``: it holds where
      ``angle(X, a_g) <= theta - beta``, ``g_g >= cos(theta - beta)`` (none
      where ``beta >= theta``: level 2).

    Angles are widened by 1e-12 (relative and absolute) and levels moved by
    1e-12 against the proof, far beyond the few ulp of ``acos``/``atan2``.
    A group without an active member (every level infinite) keeps an
    infinite level.
    """
    m = len(axis)
    lev = np.broadcast_to(np.asarray(level, float), (m,))
    active = np.isfinite(lev)
    idx = np.where(active, np.arange(m), m)
    first = np.minimum.reduceat(idx, starts)
    has = first < m
    a = axis
    if t.two_sided:
        ref = a[np.minimum(first, m - 1)].take(gid, axis=0)
        a = np.where((np.einsum("ij,ij->i", a, ref) < 0)[:, None], -a, a)
    ag = np.add.reduceat(np.where(active[:, None], a, 0.0), starts, axis=0)
    norm = np.sqrt(np.einsum("ij,ij->i", ag, ag))
    ok = has & (norm > 1e-6)
    ag = np.where(ok[:, None], ag / np.where(ok, norm, 1.0)[:, None], np.array([0.0, 0.0, 1.0]))
    agg = ag.take(gid, axis=0)
    cross = np.cross(a, agg)
    beta_p = np.arctan2(np.sqrt(np.einsum("ij,ij->i", cross, cross)), np.einsum("ij,ij->i", a, agg))
    beta = np.maximum.reduceat(np.where(active, beta_p, 0.0), starts) * (1 + 1e-12) + 1e-12
    if t.two_sided:
        theta_p = np.arccos(np.clip(np.where(active, lev, 0.0), -1.0, 1.0)) * (1 - 1e-12)
        theta = np.maximum.reduceat(np.where(active, theta_p, 0.0), starts)  # the strictest
        angle = theta + beta
        out = np.where(angle < np.pi / 2, np.cos(np.minimum(angle, np.pi / 2)) - 1e-12, -1.0)
    else:
        angle = math.radians(t.max_deg) * (1 - 1e-12) - beta
        out = np.where(angle > 0, np.cos(np.maximum(angle, 0.0)) + 1e-12, 2.0)
    out = np.where(has, np.where(ok, out, -1.0 if t.two_sided else 2.0), np.inf)
    return ag, out


def _members(v: _Values, grow: Array, scale: Array) -> _Values:
    """Bounds at a cell's centre for every member of a group, from its chord's exact values ``v``.

    Every member's leg vector at the centre lies within ``grow`` of one of
    the chord's (:func:`_tree`): lengths move by at most ``grow``; with
    ``delta`` the chord's smallest length, a member's leg vector turns by at
    most ``alpha = asin(grow / delta)`` from one of the chord's, so its cosines
    lie in ``[gmin - alpha (sin + alpha), gmax + alpha (sin + alpha)]`` (the
    turning bound of the module's docstring, at the centre); its points lie
    within ``half + grow`` of the chord's middle.  :func:`_proved` on these
    bounds then covers the cell for every member: its turning bound (from
    the members' angle bound, by at most ``asin(rho / (delta - grow))`` more)
    and its first-order bound (with ``half + grow`` and ``delta - grow``) hold
    for any point within that distance of the middle.
    """
    ml = 64 * _EPS * scale
    delta = v.lmin - ml
    far = delta > grow
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(far, grow / delta, 1.0)
    alpha = _alpha(ratio)
    cos: list[tuple[Array, Array] | None] = []
    for c in v.cos:
        if c is None:
            cos.append(None)
            continue
        up = _widen(np.minimum(c[0], 1.0), alpha, 1.0)
        down = _widen(np.maximum(c[1], -1.0), alpha, -1.0)
        np.minimum(up, 1.0, out=up)
        np.maximum(down, -1.0, out=down)
        cos.append((np.where(far, up, 1.0), np.where(far, down, -1.0)))
    half = None if v.half is None else v.half + grow
    return _Values(v.lmin - grow, v.lmax + grow, cos, v.mid, half, v.mid_columns)


def _shape(
    S: Array, E: Array, A: Array, B: Array, lo: Array, hi: Array, starts: Index, gid: Index
) -> tuple[Array, Array, Array]:
    """Each group's chord (a segment or a point) and the largest distance of a member's end to it.

    Three candidates, the nearest kept: the segment ``[A, B]`` (the first
    start to the last end); the line through ``A`` and ``B`` moved sideways
    to the middle of the ends' offsets from it (half the sagitta of a bent
    run), cut to the ends' projections on it, so that an end's distance to
    it is its distance to the line; the middle ``M`` of the members'
    bounding box, a point.  The distance to a convex set is convex along a
    segment, so a member's points lie within the largest distance of its
    ends.
    """
    d = B - A
    L = np.sqrt(np.einsum("ij,ij->i", d, d))
    dn = np.where((L > 0)[:, None], d / np.where(L > 0, L, 1.0)[:, None], np.array([1.0, 0, 0]))
    dg = dn.take(gid, axis=0)
    Ag = A.take(gid, axis=0)  # take, not A[gid]: 4x faster on (n, 3)
    qs, qe = S - Ag, E - Ag
    ts, te = np.einsum("ij,ij->i", qs, dg), np.einsum("ij,ij->i", qe, dg)
    ps, pe = qs - ts[:, None] * dg, qe - te[:, None] * dg
    # The segment [A, B]: the offset from the line, and how far past an end.
    Lg = L[gid]
    out_s = np.maximum(np.maximum(-ts, ts - Lg), 0.0)
    out_e = np.maximum(np.maximum(-te, te - Lg), 0.0)
    chord = np.sqrt(
        np.maximum(
            np.einsum("ij,ij->i", ps, ps) + out_s * out_s,
            np.einsum("ij,ij->i", pe, pe) + out_e * out_e,
        )
    )
    chord = np.maximum.reduceat(chord, starts)
    # The line moved to the middle of the offsets (projected back across it).
    mid = (
        np.minimum.reduceat(np.minimum(ps, pe), starts, axis=0)
        + np.maximum.reduceat(np.maximum(ps, pe), starts, axis=0)
    ) / 2
    mid = mid - np.einsum("ij,ij->i", mid, dn)[:, None] * dn
    midg = mid.take(gid, axis=0)
    ms = ps - midg
    me = pe - midg
    line = np.sqrt(np.maximum(np.einsum("ij,ij->i", ms, ms), np.einsum("ij,ij->i", me, me)))
    line = np.maximum.reduceat(line, starts)
    tlo = np.minimum.reduceat(np.minimum(ts, te), starts)
    thi = np.maximum.reduceat(np.maximum(ts, te), starts)
    C = A + mid
    LA, LB = C + tlo[:, None] * dn, C + thi[:, None] * dn
    # The middle of the bounding box.
    M = (np.minimum.reduceat(lo, starts, axis=0) + np.maximum.reduceat(hi, starts, axis=0)) / 2
    Mg = M.take(gid, axis=0)
    dS, dE = S - Mg, E - Mg
    reach = np.sqrt(np.maximum(np.einsum("ij,ij->i", dS, dS), np.einsum("ij,ij->i", dE, dE)))
    reach = np.maximum.reduceat(reach, starts)
    radius = np.minimum(np.minimum(chord, line), reach)
    use_line = (line <= chord) & (line <= reach)
    use_point = ~use_line & (reach < chord)
    start = np.where(use_point[:, None], M, np.where(use_line[:, None], LA, A))
    end = np.where(use_point[:, None], M, np.where(use_line[:, None], LB, B))
    return start, end, radius


def _tree(
    stack: StackedPieces,
    W: Array,
    tests: Sequence[Test],
    members: Index,
    cover: _Cover,
    shapes: list[tuple[int, Array, Array, Array]] | None = None,
) -> list[_Tier]:
    """Tiers of groups over ``members`` (candidate segments in file order): a tree of balls.

    Tier ``k`` groups runs of ``_GROUP ** k`` consecutive members (the last
    run may be shorter); tier ``k + 1`` groups ``_GROUP`` groups of tier
    ``k``, up to one group.  For a member ``p`` of a group the leg vector is
    ``X = P + r1 w_p - R1 u = (P + r1 (w_p - w_g)) + r1 w_g - R1 u`` with
    ``w_g`` the mean of the members' ``w_p``.  Every point ``P`` of a member
    lies within ``c`` of the group's *chord* ``C`` (from the first member's
    start to the last one's end; or the middle of the members' bounding box,
    a point, when that is nearer), ``c`` the largest distance of a member's
    ends to ``C`` (the distance to a convex set is convex along a segment);
    and ``|r1 (w_p - w_g)| <= max |r1| max |w_p - w_g|`` (``r1`` over the
    cover's box).  So every leg vector of the group lies within ``grow = c +
    max |r1| max |w_p - w_g|`` of a leg vector of the chord with ``w_g``: a
    test proved for the chord with ``rho + grow`` for ``rho`` (the turning
    bound) holds for every member.  Tests whose axis is per piece (path
    velocities, platform joint angles) are proved as cones (:func:`_cone`).
    """
    m = len(members)
    if m <= _GROUP:
        return []
    if shapes is None:
        shapes = _shapes(stack, members)
    Wm = W.take(members, axis=0)
    r1max = max(abs(cover.y0), abs(cover.y0 + _ROOT * cover.wy))
    shared = [t for t in tests if isinstance(t, _Length) or t.axis.ndim == 1]
    per_piece = [t for t in tests if isinstance(t, _Cos) and t.axis.ndim == 2]
    tiers: list[_Tier] = []
    below = m
    for span, start, end, radius in shapes:
        starts = np.arange(0, m, span)
        g = len(starts)
        gid = np.arange(m) // span
        counts = np.diff(np.r_[starts, m])
        Wg = np.add.reduceat(Wm, starts, axis=0) / counts[:, None]
        dW = Wm - Wg.take(gid, axis=0)
        dw = np.maximum.reduceat(np.sqrt(np.einsum("ij,ij->i", dW, dW)), starts)
        slack = 1e-14 * (1 + stack.scale + r1max)
        grow = (radius + r1max * dw) * (1 + 1e-12) + slack
        gtests: list[Test] = list(shared)
        for t in per_piece:
            assert isinstance(t, _Cos)
            axis, level = _cone(t, t.axis[members], np.asarray(t.level_at(members)), starts, gid)
            gtests.append(dataclasses.replace(t, axis=axis, level=level, speed=0.0))
        gstack = StackedPieces(start, end, np.broadcast_to(np.eye(3), (g, 3, 3)), g, stack.scale)
        tiers.append(_Tier(gstack, Wg, grow, gtests, below, radius, dw, slack))
        below = g
    return tiers


def _shapes(stack: StackedPieces, members: Index) -> list[tuple[int, Array, Array, Array]]:
    """The tiers' groups over ``members`` as :func:`_tree` builds them, less what a leg changes.

    Per tier: the span of its runs, each group's chord (start, end) and the
    largest distance of a member's points to it (:func:`_shape`).  The same
    for every leg: built once per pass and shared by the legs.
    """
    m = len(members)
    S, E = stack.start.take(members, axis=0), stack.end.take(members, axis=0)
    lo_all, hi_all = np.minimum(S, E), np.maximum(S, E)
    out: list[tuple[int, Array, Array, Array]] = []
    span = _GROUP
    while True:
        starts = np.arange(0, m, span)
        gid = np.arange(m) // span
        last = np.minimum(starts + span, m) - 1
        out.append((span, *_shape(S, E, S[starts], E[last], lo_all, hi_all, starts, gid)))
        if len(starts) <= 1:
            return out
        span *= _GROUP


def _prove(
    stack: StackedPieces,
    leg: int,
    u: Array,
    W: Array,
    tests: Sequence[Test],
    candidates: Index,
    cover: _Cover,
    planes_scale: float,
    tree: bool = False,
    depth: int = _DEPTH,
    start: int = 0,
    shapes: Callable[[], list[tuple[int, Array, Array, Array]]] | None = None,
    lazy: bool = False,
) -> tuple[Index, Index, Array, NDArray[np.int64], Index, Index]:
    """One pass for one leg: which candidates fail, and where.

    Returns the pieces proved, then for the violations found at a centre
    inside the region: the piece, its score, its pick cell and its test; and
    the pieces left undecided at the depth limit.

    ``tree``: the candidate segments are first proved by groups
    (:func:`_tree`), from the largest down; a group not proved on a cell
    splits the cell (while the cell is the coarser of the two) or passes the
    cell to its children, down to single pieces.  A group only ever proves:
    violations and the depth limit are a single piece's.

    ``lazy`` (the first pass, on the whole rectangle, where nearly every
    piece is violated at some centre): single pieces' bounds over their
    cells are computed only for the pieces not failed by the batch's
    violations.  A pair proved on its cell is never violated at its centre
    (every bound of :func:`_proved` is the value at the centre moved outward
    by at least ``1e-12``, far beyond the rounding of :func:`_violation`'s
    comparisons), so the violations, and the bounds of the others, are
    those of the full computation.
    """
    n = stack.count
    failed = np.zeros(n, bool)
    deep = np.zeros(n, bool)
    rec_p: list[Index] = []
    rec_s: list[Array] = []
    rec_t: list[NDArray[np.int64]] = []
    rec_w: list[Index] = []
    side = _ROOT << start
    roots = np.arange(side * side, dtype=np.int64)
    rl = np.full_like(roots, start)
    rx, ry = roots % side, roots // side
    live = cover.meets(rl, rx, ry)
    rl, rx, ry = rl[live], rx[live], ry[live]
    per = max(1, CHUNK // max(1, len(rx)))
    members = np.zeros(0, np.intp)
    tiers: list[_Tier] = []
    if tree and len(candidates) > _GROUPS_FROM:
        members = candidates[candidates < stack.segments]
        if shapes is not None and len(members) >= _SHARED * stack.segments:
            # The pass's groups over every segment, shared by the legs: the
            # segments not candidates here are in the groups (a group then
            # proves them too: harmless) but failed from the start, so no
            # single one is tested, recorded or proved.
            # (np.setdiff1d as a mask: its sorts took 0.05 s a run at 3e4 moves.)
            failed[: stack.segments] = True
            failed[members] = False
            members = np.arange(stack.segments)
            tiers = _tree(stack, W, tests, members, cover, shapes())
        else:
            tiers = _tree(stack, W, tests, members, cover)
    # candidates are sorted and unique: the loose ones are the boxes after the segments.
    loose = candidates[candidates >= stack.segments] if tiers else candidates

    def at_roots(nodes: Index, tier: int) -> Iterator[_Cells]:
        m = len(rx)
        for k in range(0, len(nodes), per):
            ps = nodes[k : k + per]
            yield _Cells(
                np.tile(rl, len(ps)),
                np.tile(rx, len(ps)),
                np.tile(ry, len(ps)),
                np.repeat(ps, m),
                tier,
            )

    def batches() -> Iterator[_Cells]:
        if tiers:
            yield from at_roots(np.arange(tiers[-1].count), len(tiers))
        yield from at_roots(loose, 0)

    queue = _Queue()
    source = batches()
    while True:
        got = queue.pop()
        if got is None:
            got = next(source, None)
            if got is None:
                break
        cells = got
        if cells.tier == 0:
            cells = cells.take(~failed[cells.node])
        if not len(cells):
            continue
        if len(cells) > CHUNK:
            queue.push(cells)
            continue
        cx, cy, hx, hy = cover.geometry(cells.level, cells.ix, cells.iy)
        p = cells.node

        Apn = np.abs(cx) + np.abs(cy)
        if cells.tier:
            T = tiers[cells.tier - 1]
            w = T.W.take(p, axis=0)  # numpy's W[p] on (n, 3) costs 4x take
            rho0 = np.sqrt(hx * hx + hy * hy + 2 * hx * hy * np.abs(w @ u)) * (1 + 1e-12)
            # |r1| over the cell, not the whole plane: the members' w_p spread counts less.
            grow = T.grow_at(p, (np.abs(cy) + hy) * (1 + 1e-12))
            scale = stack.scale + Apn + planes_scale
            split = (cells.level < min(depth, _GROUP_DEPTH)) & (rho0 > _SPLIT * grow)
            undone, point = _groups(T, u, p, cx, cy, hx, hy, w, rho0, grow, scale, split)
            if not len(undone):
                continue
            cells = cells.take(undone)
            finer = split[undone] & point
            if finer.any():
                kids = cells.take(finer).split()
                kids = kids.take(cover.meets(kids.level, kids.ix, kids.iy))
                if len(kids):
                    queue.push(kids)
            down = cells.take(~finer)
            if len(down):
                r = np.arange(_GROUP, dtype=np.intp)
                child = (np.repeat(down.node, _GROUP) * _GROUP + np.tile(r, len(down))).astype(
                    np.intp
                )
                keep = np.flatnonzero(child < T.below)
                kids = _Cells(
                    np.repeat(down.level, _GROUP).take(keep),
                    np.repeat(down.ix, _GROUP).take(keep),
                    np.repeat(down.iy, _GROUP).take(keep),
                    child.take(keep) if cells.tier > 1 else members[child.take(keep)],
                    cells.tier - 1,
                )
                queue.push(kids)
            continue
        if lazy:
            held: Mask | None = None
            score, which = _scores(stack, W, u, tests, p, cx, cy)
            bad = score > 0
        else:
            held, score, which = _leaves(stack, W, u, tests, p, cx, cy, hx, hy, Apn, planes_scale)
            bad = (score > 0) & ~held
        if bad.any():
            ib = np.flatnonzero(bad)
            inside = cover.contains(cx[ib], cy[ib])
            ib = ib[inside]
            if len(ib):
                failed[p[ib]] = True
                rec_p.append(p[ib])
                rec_s.append(score[ib])
                sides = _ROOT << cells.level[ib]
                gx = cells.ix[ib] * _PICK // sides
                gy = cells.iy[ib] * _PICK // sides
                rec_t.append(gx * _PICK + gy)
                rec_w.append(which[ib])
        if held is None:
            # The bounds of the pairs whose piece is still open (lazy).
            held = np.zeros(len(p), bool)
            need = np.flatnonzero(~failed[p])
            if len(need):
                held[need] = _leaves(
                    stack,
                    W,
                    u,
                    tests,
                    p[need],
                    cx[need],
                    cy[need],
                    hx[need],
                    hy[need],
                    Apn[need],
                    planes_scale,
                )[0]
        rest = ~held & ~failed[p]
        if not rest.any():
            continue
        cells = cells.take(rest)
        at_limit = cells.level >= depth
        if at_limit.any():
            dp = cells.node[at_limit]
            deep[dp] = True
            failed[dp] = True
            cells = cells.take(~at_limit)
        if not len(cells):
            continue
        kids = cells.split()
        kids = kids.take(cover.meets(kids.level, kids.ix, kids.iy))
        if len(kids):
            queue.push(kids)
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


#: Pairs per numpy pass of :func:`_leaves`: at 8e4 pairs (pass 1's batches)
#: the temporaries (some thirty arrays) leave the cache, and the values and
#: bounds cost 2.5x and 1.6x the CPU per pair of batches of 2e3 to 2e4
#: (bench/bench_onepass.py).  A power of two: every slice but the last
#: starts at a multiple of it, so numpy's and BLAS's kernels see each row at
#: the same alignment as in one pass.
_SLICE = 1 << 14


def _leaves(
    stack: StackedPieces,
    W: Array,
    u: Array,
    tests: Sequence[Test],
    p: Index,
    cx: Array,
    cy: Array,
    hx: Array,
    hy: Array,
    Apn: Array,
    planes_scale: float,
) -> tuple[Mask, Array, NDArray[np.intp]]:
    """For pairs of single pieces and cells: proved on the cell, violation and test at the centre.

    Pair by pair, in slices of at most :data:`_SLICE` pairs: every value is
    computed row by row (elementwise operations, dot products of one row), so
    the slices give the bits of one pass over the whole batch.
    """
    n = len(p)
    if n > _SLICE:
        parts = [
            _leaves(
                stack,
                W,
                u,
                tests,
                p[a : a + _SLICE],
                cx[a : a + _SLICE],
                cy[a : a + _SLICE],
                hx[a : a + _SLICE],
                hy[a : a + _SLICE],
                Apn[a : a + _SLICE],
                planes_scale,
            )
            for a in range(0, n, _SLICE)
        ]
        return (
            np.concatenate([q[0] for q in parts]),
            np.concatenate([q[1] for q in parts]),
            np.concatenate([q[2] for q in parts]),
        )
    w = W.take(p, axis=0)
    v = _values(stack, W, u, tests, p, cx, cy, w)
    uw = np.abs(w @ u)
    rho = np.sqrt(hx * hx + hy * hy + 2 * hx * hy * uw) * (1 + 1e-12)
    ok = _proved(tests, v, rho, stack.scale + Apn + planes_scale, hx, hy, u, w, p)
    score, which = _violation(tests, v, p)
    return ok, score, which


def _scores(
    stack: StackedPieces,
    W: Array,
    u: Array,
    tests: Sequence[Test],
    p: Index,
    cx: Array,
    cy: Array,
) -> tuple[Array, NDArray[np.intp]]:
    """:func:`_leaves`' violation and test at the centres, without the bounds over the cells."""
    n = len(p)
    if n > _SLICE:
        parts = [
            _scores(stack, W, u, tests, p[a : a + _SLICE], cx[a : a + _SLICE], cy[a : a + _SLICE])
            for a in range(0, n, _SLICE)
        ]
        return np.concatenate([q[0] for q in parts]), np.concatenate([q[1] for q in parts])
    return _violation(tests, _values(stack, W, u, tests, p, cx, cy, directional=False), p)


def _groups(
    T: _Tier,
    u: Array,
    p: Index,
    cx: Array,
    cy: Array,
    hx: Array,
    hy: Array,
    w: Array,
    rho0: Array,
    grow: Array,
    scale: Array,
    split: Mask | None = None,
) -> tuple[Index, Mask]:
    """For pairs of groups and cells: the pairs not proved, and whether each is at the centre.

    A cell is split only where the group is proved at its centre alone (a
    cell of size zero): else no finer cell can prove it there (a member
    binds, or a cone is too wide) and the children take the cell.  In
    slices of :data:`_SLICE` pairs, as :func:`_leaves`, with the same bits.
    ``split``: the pairs whose cell :func:`_prove` may split (its other
    conditions); the centre is asked only for those (False for the others).
    """
    n = len(p)
    if n > _SLICE:
        cut = range(0, n, _SLICE)
        parts = []
        for a in cut:
            s = slice(a, a + _SLICE)
            parts.append(
                _groups(
                    T,
                    u,
                    p[s],
                    cx[s],
                    cy[s],
                    hx[s],
                    hy[s],
                    w[s],
                    rho0[s],
                    grow[s],
                    scale[s],
                    None if split is None else split[s],
                )
            )
        return (
            np.concatenate([a + q[0] for a, q in zip(cut, parts, strict=True)]),
            np.concatenate([q[1] for q in parts]),
        )
    v = _members(_values(T.stack, T.W, u, T.tests, p, cx, cy, w), grow, scale)
    ok = _proved(T.tests, v, rho0, scale, hx, hy, u, w, p)
    undone = np.flatnonzero(~ok)
    point = np.zeros(len(undone), bool)
    at = np.arange(len(undone)) if split is None else np.flatnonzero(split.take(undone))
    if len(at):
        ask = undone.take(at)
        at_centre = _Values(
            v.lmin.take(ask),
            v.lmax.take(ask),
            [None if c is None else (c[0].take(ask), c[1].take(ask)) for c in v.cos],
        )
        zero = np.zeros(len(ask))
        point[at] = _proved(
            T.tests, at_centre, zero, scale.take(ask), zero, zero, u, w.take(ask, axis=0), p[ask]
        )
    return undone, point


#: When a pass finds at most this many violating pieces for a leg, all join.
_ALL = 32


def _pick(p: Index, score: Array, top: NDArray[np.int64], which: Index) -> Index:
    """The worst violating piece per (root cell, test)."""
    if not len(p):
        return np.zeros(0, np.intp)
    # The first of the highest scores per key, as a stable sort by (key,
    # -score) would put first, without the sort (np.lexsort took 8 ms a leg
    # on pass 1's 4e4 records): keys are few (64 cells x the tests).
    key = top * 1024 + which
    size = int(key.max()) + 1
    best = np.full(size, -np.inf)
    np.maximum.at(best, key, score)
    top_ = np.flatnonzero(score == best[key])
    first = np.full(size, len(p), np.intp)
    np.minimum.at(first, key[top_], top_)
    return np.unique(p[first[first < len(p)]])


# --- the sub-problem on a working set ----------------------------------------------------


def restricted(problem: Problem, working: dict[int, Index]) -> Problem:
    """The problem on each leg's working set: a new problem whose legs see only their pieces.

    ``working[leg]`` indexes the pieces of :func:`stacked`; they keep their
    numbers in the original file (and their names and path velocities).
    The sub-problem is not validated again (``Problem.on``).
    """
    return problem.on(problem.workspace.subset(working))


#: Values of r1 across the plane at which :func:`_extremes` takes the hull's vertices.
_LEVELS = 3

#: Directions (a Fibonacci sphere) in which the first pass also takes each leg's extreme pieces.
_DIRECTIONS = 128


#: Pieces per product of :func:`_extremes`: OpenBLAS runs a (128, 3) x (3, 512)
#: product or larger on threads, 2x the CPU time for the same bits (each entry
#: is a sum of 3 products); 448 took the least CPU (0.07 s a leg at 10^5 moves,
#: 0.14 s with 1024).
_BLAS_COLUMNS = 448


def _sphere(n: int) -> Array:
    """``n`` unit vectors spread evenly over the sphere (a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    t = np.pi * (1 + 5**0.5) * k
    rr = np.sqrt(1 - z * z)
    return np.stack([rr * np.cos(t), rr * np.sin(t), z], axis=1)


#: From this many pieces on, :func:`_extremes` bounds blocks of
#: :data:`_EXTREME_BLOCK` consecutive pieces first (:func:`_furthest`); below,
#: one product over every piece costs less (bench_paths's walk: 0.09 against
#: 0.05-0.07 s for six legs at 10^4 moves, 0.32 against 0.49 s at 10^5).
_PRUNE_FROM = 1 << 15
_EXTREME_BLOCK = 16


def _products(X: Array, dirs: Array) -> Array:
    """``X @ dirs.T``, (points, directions), in products of at most :data:`_BLAS_COLUMNS` points."""
    step = max(1, min(CHUNK // len(dirs), _BLAS_COLUMNS))
    out = np.empty((len(X), len(dirs)))
    for a in range(0, len(X), step):
        np.matmul(X[a : a + step], dirs.T, out=out[a : a + step])
    return out


def _furthest(dirs: Array, Q: Array, scale: float) -> Index:
    """Per direction, the first of the points ``Q`` furthest along it (``|Q| <= scale``).

    ``Q`` is cut into blocks of :data:`_EXTREME_BLOCK` consecutive points;
    along a direction ``d`` no point of a block goes further than its
    bounding box's corner ``sum_j max(d_j lo_j, d_j hi_j)``, so a block whose
    corner falls short of some block's middle point by more than the
    rounding of a dot product holds no furthest point; only the points of the
    others are evaluated, and the smallest index of the largest value kept.
    """
    n = len(Q)
    B = _EXTREME_BLOCK
    starts = np.arange(0, n, B)
    lo = np.minimum.reduceat(Q, starts, axis=0)
    hi = np.maximum.reduceat(Q, starts, axis=0)
    reach = _products(hi, np.maximum(dirs, 0.0))
    reach += _products(lo, np.minimum(dirs, 0.0))  # (blocks, directions)
    probe = np.minimum(starts + B // 2, n - 1)
    floor = _products(Q.take(probe, axis=0), dirs).max(axis=0)
    floor -= 64 * _EPS * (1.0 + scale)
    b_of, d_of = np.divmod(np.flatnonzero(reach >= floor), len(dirs))
    order = np.argsort(d_of, kind="stable")  # by direction, then block
    b_of, d_of = b_of[order], d_of[order]
    size = np.minimum(starts[b_of] + B, n) - starts[b_of]
    pair = np.repeat(np.arange(len(b_of)), size)
    piece = np.repeat(starts[b_of], size) + (
        np.arange(size.sum()) - np.repeat(np.cumsum(size) - size, size)
    )
    d_pair = d_of.take(pair)
    value = np.einsum("ij,ij->i", Q.take(piece, axis=0), dirs.take(d_pair, axis=0))
    # Every direction keeps the block of its middle point's best: each has a run.
    run = np.flatnonzero(np.r_[True, d_pair[1:] != d_pair[:-1]])
    best = np.maximum.reduceat(value, run)
    at = np.where(value == np.repeat(best, np.diff(np.r_[run, len(value)])), piece, n)
    out: Index = np.minimum.reduceat(at, run)
    return out


def _extremes(
    stack: StackedPieces, W: Array, r1: Sequence[float], shared: dict[int, Index] | None = None
) -> Index:
    """The pieces holding an extreme point of a leg's platform joint path, in many directions.

    The joint's points are ``P + r1 w_p`` (``P`` a piece's end or a box's
    corner) at both ends of the plane's ``r1`` range.  A length's largest
    value, and the cosines' extremes seen from any base joint, are taken on
    the convex hull of these points: its vertices are the likely binding
    pieces, found as the points furthest along :data:`_DIRECTIONS`
    directions.  Only a seed for the first pass: every other piece is still
    proved or tested.

    At ``r1 = 0`` the points are the pieces' own (``P + 0 w_p`` is ``P`` to
    the bit), the same for every leg: ``shared`` (one dict for the legs)
    keeps their furthest pieces, per end, from the first leg.
    """
    dirs = _sphere(_DIRECTIONS)
    sets = [(e, r) for e in (0, 1) for r in r1]
    known = {k: shared[e] for k, (e, r) in enumerate(sets) if r == 0 and shared and e in shared}
    todo = [k for k in range(len(sets)) if k not in known]
    best = np.full((len(sets), _DIRECTIONS), -np.inf)
    arg = np.zeros((len(sets), _DIRECTIONS), np.intp)
    step = max(1, min(CHUNK // _DIRECTIONS, _BLAS_COLUMNS))
    rows = np.arange(_DIRECTIONS)
    if stack.count >= _PRUNE_FROM:
        for k in todo:
            e, r = sets[k]
            arg[k] = _furthest(dirs, (stack.start, stack.end)[e] + r * W, stack.scale + abs(r))
        todo_chunks: list[int] = []
    else:
        todo_chunks = todo
    for a in range(0, stack.count, step) if todo_chunks else ():
        sl = slice(a, min(a + step, stack.count))
        ends = (stack.start[sl], stack.end[sl])
        for k in todo_chunks:
            e, r = sets[k]
            # (directions, pieces): the arg max runs along rows (along columns it was 5x slower).
            proj = dirs @ (ends[e] + r * W[sl]).T
            top = proj.argmax(axis=1)
            val = proj[rows, top]
            better = val > best[k]
            best[k] = np.where(better, val, best[k])
            arg[k] = np.where(better, top + a, arg[k])
    for k, got in known.items():
        arg[k] = got
    if shared is not None:
        for k in todo:
            e, r = sets[k]
            if r == 0:
                shared[e] = arg[k].copy()
    # A path's extreme point ends one segment and starts the next: both, and theirs.
    near = np.unique(arg)[:, None] + np.arange(-1, 2)
    return np.unique(np.clip(near, 0, stack.count - 1))


def _pass_share(step: int) -> tuple[float, float]:
    """The share of the whole run pass ``step`` reports over (a guess: passes are few).

    The first pass, on a sample, is quick; the second, on every piece, is
    most of the work; each later one takes half of what is left.
    """
    if step == 1:
        return 0.0, 0.15
    if step == 2:
        return 0.15, 0.85
    left = 0.15 * 0.5 ** (step - 3)
    return 1.0 - left, 1.0 - left / 2


def filtered_region(
    problem: Problem,
    key: int | None,
    tolerance: float,
    engine: Callable[[Problem, int | None, float], BaseGeometry],
    progress: Progress | None = None,
) -> BaseGeometry:
    """The correct region of plane ``key``, the engine run only on the pieces that can bind.

    ``engine(problem, key, tolerance)`` computes a plane's region exactly
    (``region.plane_region``); it is called on sub-problems whose legs see
    a working set each (:func:`restricted`).  See the module's docstring
    for why the answer is the engine's answer on the whole workspace.
    ``progress(share, text)`` is told each leg's pass and each engine run.
    """
    import shapely

    say = progress or (lambda share, text: None)
    stack = stacked(problem)
    legs = list(problem.legs_of(key))
    robot = problem.robot
    x0, y0, x1, y1 = problem.plane.bounds
    planes_scale = max(abs(x0), abs(x1)) + max(abs(y0), abs(y1))
    W = {leg: np.einsum("nij,j->ni", stack.rotation, robot.platform_dirs[leg]) for leg in legs}
    tests = {leg: _tests(problem, leg, stack) for leg in legs}
    working: dict[int, Index] = {leg: np.zeros(0, np.intp) for leg in legs}
    open_: dict[int, Index] = {leg: np.arange(stack.count) for leg in legs}
    origin: dict[int, Index] = {}  # _extremes at r1 = 0, the same for every leg
    region: BaseGeometry = shapely.box(x0, y0, x1, y1)
    drawn = tolerance  # the tolerance ``region`` was drawn at
    coarse = max(tolerance, min(_COARSE * tolerance, 1e-3 * min(x1 - x0, y1 - y0)))
    bound: BaseGeometry | None = None  # the coarse region the last pass proved on

    def reopen_unless_covered(fine: BaseGeometry) -> None:
        """Test every piece again where ``fine`` leaves the coarse region's cover.

        The coarse run leaves out parts thinner than its tolerance; the
        fine one may draw them, where no piece was proved.  In the cover:
        within ``2 coarse - tolerance`` of the coarse region (a polygonal
        buffer, inside the exact one), the cells grown by ``2 coarse``
        hold the true region (within ``tolerance`` of ``fine``).
        """
        nonlocal bound
        if bound is None:
            return
        grown = shapely.buffer(bound, 2 * coarse - tolerance, quad_segs=2)
        bound = None
        if not shapely.within(fine, grown):
            for leg in legs:
                keep = np.ones(stack.count, bool)
                keep[working[leg]] = False
                open_[leg] = np.flatnonzero(keep)

    step = 0
    while True:
        step += 1
        added = False
        sampled = False  # a pass that tested only a sample proves nothing of the rest
        cover = _Cover(region, 2 * drawn)  # one region per pass: its cells' answers shared
        shapes = functools.cache(lambda: _shapes(stack, np.arange(stack.segments)))
        for k, leg in enumerate(legs):
            if not len(open_[leg]) or not tests[leg]:
                open_[leg] = np.zeros(0, np.intp)
                continue
            candidates = open_[leg]
            if step == 1 and len(candidates) > _SEED:
                # On the whole rectangle nearly every piece fails at once:
                # a sample of the path seeds the working set, the next
                # passes test every piece.
                candidates = np.union1d(
                    candidates[:: -(-len(candidates) // _SEED)],
                    _extremes(stack, W[leg], np.linspace(y0, y1, _LEVELS).tolist(), origin),
                )
                sampled = True
            lo, hi = _pass_share(step)
            say(
                lo + (hi - lo) * k / (len(legs) + 1),
                f"pass {step}, leg {k + 1}/{len(legs)}: proving {len(candidates)} pieces",
            )
            proved, vp, vs, vt, vw, deep = _prove(
                stack,
                leg,
                robot.base_dirs[leg],
                W[leg],
                tests[leg],
                candidates,
                cover,
                planes_scale,
                tree=step > 1,
                start=_START if step > 1 else 0,
                shapes=shapes,
                lazy=step == 1,
            )
            # Few violators left: take them all (extra pieces are harmless;
            # one per pass would cost one engine run each).
            every = np.unique(vp)
            picked = every if len(every) <= _ALL else _pick(vp, vs, vt, vw)
            new = np.union1d(picked, deep)
            if len(new):
                added = True
                working[leg] = np.union1d(working[leg], new)
            # np.setdiff1d twice, as one mask over the pieces (its sorts cost 0.2 s at 10^5).
            keep = np.zeros(stack.count, bool)
            keep[open_[leg]] = True
            keep[proved] = False
            keep[working[leg]] = False
            open_[leg] = np.flatnonzero(keep)
        if not added:
            if sampled:
                continue  # the next pass tests every piece still open
            if drawn > tolerance:  # every piece proved on the coarse region: draw the answer
                region, drawn = engine(restricted(problem, working), key, tolerance), tolerance
                if region.is_empty:
                    return region
                reopen_unless_covered(region)
                if any(len(o) for o in open_.values()):
                    continue  # a part outside the coarse cover: every piece is tested there
            return region
        for leg in legs:
            if not len(working[leg]):
                working[leg] = np.zeros(1, np.intp)  # every leg needs a piece
        lo, hi = _pass_share(step)
        say(
            lo + (hi - lo) * len(legs) / (len(legs) + 1),
            f"pass {step}: the exact region of {sum(len(s) for s in working.values())}"
            " (leg, piece) pairs",
        )
        # After the first pass (on the whole rectangle) the next one tests
        # every open piece: this region only bounds it, drawn coarse.
        drawn = coarse if step == 1 else tolerance
        region = engine(restricted(problem, working), key, drawn)
        if region.is_empty and drawn > tolerance:
            # Parts thinner than the coarse tolerance are left out: draw again.
            drawn = tolerance
            region = engine(restricted(problem, working), key, drawn)
        if region.is_empty:
            return region
        if drawn > tolerance:
            bound = region
        else:
            reopen_unless_covered(region)


def region_of(
    problem: Problem,
    key: int | None,
    tolerance: float,
    engine: Callable[[Problem, int | None, float], BaseGeometry],
    progress: Progress | None = None,
) -> BaseGeometry:
    """The plane's region: filtered when the workspace has many pieces (the region's hook)."""
    n = len(problem.segments) + len(problem.boxes)
    if n <= SMALL or not supported(problem):
        return engine(problem, key, tolerance)
    return filtered_region(problem, key, tolerance, engine, progress)


def at_design(problem: Problem, R1: Array, r1: Array) -> Problem:
    """The problem as one design sees it: on a long workspace, only its worst pieces per leg.

    Every pointwise answer at the design (``R1[leg]``, ``r1[leg]``) is the
    same on the result as on ``problem`` (:func:`worst_pieces`); a workspace
    of at most :data:`SMALL` pieces, or one with constraints the filter does
    not know, is returned as it is.
    """
    if len(problem.segments) + len(problem.boxes) <= SMALL or not supported(problem, True):
        return problem
    return restricted(problem, worst_pieces(problem, R1, r1))


def _speed_test(Vp: Array, j: int) -> _Cos:
    """The test of per-piece velocities ``Vp`` (n, 3) of B (zero: none on that piece)."""
    sp = np.sqrt(np.einsum("ij,ij->i", Vp, Vp))
    safe = np.where(sp > 0, sp, 1.0)
    return _Cos(Vp / safe[:, None], 1.0, True, j, sp)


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
            for f in c.fast_tests(leg, stack):
                if isinstance(f, LinearSpeed):
                    if f.per_piece or f.omega is not None:
                        # A twist at this design moves B at v + r1 (omega x w), per piece.
                        tests.append(_speed_test(np.asarray(f.at(r1[leg], W)), j))
                    else:
                        speed = float(np.linalg.norm(f.velocity))
                        tests.append(_Cos(f.velocity / speed, 1.0, True, j, speed))
                elif isinstance(f, CosineAtLevel):
                    tests.append(_Cos(f.axes(stack.rotation), 1.0, False, j))
                # Lengths: every leg's shortest and longest pieces are kept (the first test).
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
