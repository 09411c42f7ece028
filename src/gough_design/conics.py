"""Conics of the design plane and their polygonal approximation.

A conic is a symmetric 3x3 matrix ``Q``: the curve ``x^T Q x = 0`` with
``x = (R1, r1, 1)``.  Every boundary of a correct region lies on such curves
(lines are conics with no quadratic part), so this module is the one place
that turns curves into polylines.

How a conic is drawn, whatever its type
---------------------------------------
The rectangle is mapped to a unit disc, ``Q`` is normalised, and the conic is
written in the eigenframe of its quadratic part, ``lambda1`` the eigenvalue of
largest magnitude::

    lambda1 e1^2 + lambda2 e2^2 + 2 g1 e1 + 2 g2 e2 + f = 0

Solving for ``e1`` gives two branches ``e1 = (-g1 -+ sqrt(D(e2))) / lambda1``
with ``D`` a quadratic in ``e2``; they are graphs over ``e2`` with no centre,
no asymptote and no case analysis, so ellipses, parabolas, hyperbolas, line
pairs and near-degenerate mixtures of these are one code path.  The roots are
taken in the cancellation-free form, so a nearly linear conic (``lambda1``
tiny) loses no digits.  Branches meet at the roots of ``D`` (turning points),
where a change of parameter ``e2 = r + h s^2`` removes the square root; each
branch is cut exactly where it crosses the (slightly enlarged) rectangle.

Each piece is then sampled until the deviation between every chord and the
curve at the chord's middle parameter is below the tolerance, all pieces of
all conics at once in numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from ._types import Array

__all__ = [
    "CurveSet",
    "crossings",
    "distinct",
    "evaluate",
    "newton_crossings",
    "polylines",
    "polylines_by_conic",
    "quadratic_form",
]

# Parameter intervals of pieces being drawn: the piece (a row of the piece
# table), the interval's ends s0 and s1, and its end points p0 and p1, (k, 2).
Intervals = tuple[NDArray[np.intp], Array, Array, Array, Array]
# Which coarse chords to draw: (conic, P0, P1, deviation) -> mask (see CurveSet.polylines).
Keep = Callable[[NDArray[np.intp], Array, Array, float], NDArray[np.bool_]]

# Share of the rectangle's half-diagonal by which curves run past its edges, so
# that noding against the rectangle always finds a proper crossing.
_MARGIN = 0.01
# Relative size below which a normalised coefficient is taken as zero.
_TINY = 1e-13
# D(e2) this far below zero is round-off on a double line (D == 0 exactly):
# drawing a double line, or a pair of complex lines that close, costs nothing.
_DOUBLE = 1e-15


def quadratic_form(M: Array, S: Array) -> Array:
    """``M^T S M``, symmetrised: the conic of ``X^T S X`` with ``X = M x``.

    Examples
    --------
    >>> import numpy as np
    >>> M = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 0]])
    >>> quadratic_form(M, np.eye(3))  # R1^2 + r1^2: a point conic
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 0.]])
    """
    Q = M.T @ S @ M
    return np.asarray(0.5 * (Q + Q.T), dtype=float)


def evaluate(Q: Array, R1: Array, r1: Array) -> Array:
    """``x^T Q x`` at design points, vectorised.

    Examples
    --------
    >>> import numpy as np
    >>> Q = np.diag([1.0, 1.0, -1.0])  # the unit circle
    >>> evaluate(Q, np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    array([-1.,  0.])
    """
    return np.asarray(
        Q[0, 0] * R1 * R1
        + 2 * Q[0, 1] * R1 * r1
        + Q[1, 1] * r1 * r1
        + 2 * Q[0, 2] * R1
        + 2 * Q[1, 2] * r1
        + Q[2, 2],
        dtype=float,
    )


def distinct(conics: Sequence[Array]) -> tuple[Array, NDArray[np.intp]]:
    """The distinct conics, in order of first appearance, and each input's index among them.

    Equal means equal bit for bit; the zero matrix (no curve) gets index -1.
    Consecutive segments share an end pose bit for bit, so the conic of that
    pose is the same from both and is discretised once; drawing it twice
    would leave slivers between two nearly equal polylines.

    Examples
    --------
    >>> import numpy as np
    >>> unique, index = distinct([np.eye(3), np.zeros((3, 3)), 2 * np.eye(3), np.eye(3)])
    >>> len(unique), index.tolist()
    (2, [0, -1, 1, 0])
    """
    if not len(conics):
        return np.zeros((0, 3, 3)), np.zeros(0, np.intp)
    Q = np.ascontiguousarray(np.stack(conics), dtype=float).reshape(len(conics), 9)
    keys = Q.view(np.dtype((np.void, Q.itemsize * 9)))[:, 0]
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    order = np.argsort(first)  # the distinct keys in order of first appearance
    rank = np.empty(len(first), np.intp)
    rank[order] = np.arange(len(first))
    index = rank[inverse.ravel()]
    unique = Q[first[order]].reshape(-1, 3, 3)
    zero: NDArray[np.bool_] = np.asarray(~unique.any(axis=(1, 2)))
    if zero.any():
        # Drop the zero matrix and renumber the rest.
        shift: NDArray[np.intp] = np.cumsum(zero) - zero
        index = np.where(zero[index], -1, index - shift[index])
        unique = unique[~zero]
    return unique, index.astype(np.intp)


@dataclass(frozen=True)
class _Frame:
    """The map between design coordinates and the unit-disc frame."""

    centre: Array
    scale: float
    half: Array  # half sizes of the rectangle, in disc units

    @classmethod
    def of(cls, bounds: Sequence[float]) -> _Frame:
        x0, y0, x1, y1 = bounds
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        scale = math.hypot(x1 - x0, y1 - y0) / 2
        half = np.array([(x1 - x0) / 2, (y1 - y0) / 2]) / scale
        return cls(centre, scale, half)

    def normalise(self, Q: Array) -> Array:
        """Conics (k, 3, 3) in the disc frame, each scaled to largest entry 1."""
        T = np.array(
            [[self.scale, 0, self.centre[0]], [0, self.scale, self.centre[1]], [0, 0, 1.0]]
        )
        N = np.einsum("ji,kjl,lm->kim", T, Q, T)
        norm = np.max(np.abs(N), axis=(1, 2), keepdims=True)
        N = N / np.where(norm > 0, norm, 1.0)
        # Entries 1e-30 of the largest move nothing, and sub-normal ones would
        # overflow the divisions of the cutting.
        return np.asarray(np.where(np.abs(N) < 1e-30, 0.0, N), dtype=float)


# A piece is one branch of one conic over one parameter interval: one row of
# the piece table, with these columns.
_L1, _L2, _G1, _G2, _F, _E1X, _E1Y, _E2X, _E2Y, _BRANCH, _A, _B, _MODE, _OWNER = range(14)
# _L1.._F      normalised eigenframe coefficients
# _E1X.._E2Y   eigenvectors in the disc frame (a line: its point and direction)
# _BRANCH      -1 or +1 (see _branch_e1)
# _A, _B       the e2 interval
# _MODE        0: plain, 1: turning point at a, 2: at b, 3: at both, 4: a line
# _OWNER       index of the conic


def _roots(A: Array, B: Array, C: Array) -> Array:
    """Real roots of ``A t^2 + 2 B t + C`` without cancellation, (K, 2), NaN if none."""
    # Inputs come from conics normalised to largest entry 1: coefficients far
    # below 1 are round-off, and must not be blown up into roots.
    scale = np.maximum(np.maximum(np.maximum(np.abs(A), np.abs(B)), np.abs(C)), 1.0)
    A, B, C = A / scale, B / scale, C / scale
    out = np.full(A.shape + (2,), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        linear = np.abs(A) < _TINY
        out[..., 0] = np.where(linear & (np.abs(B) >= _TINY), -C / (2 * B), np.nan)
        disc = B * B - A * C
        double = ~linear & (disc < 0) & (disc >= -1e-15)
        out[..., 0] = np.where(double, -B / A, out[..., 0])
        real = ~linear & (disc >= 0)
        q = -(B + np.where(B >= 0, 1.0, -1.0) * np.sqrt(np.maximum(disc, 0.0)))
        out[..., 0] = np.where(real, q / A, out[..., 0])
        out[..., 1] = np.where(real & (q != 0), C / q, np.nan)
    return out


def _branch_e1(
    l1: Array, l2: Array, g1: Array, g2: Array, f: Array, e2: Array, branch: Array
) -> Array:
    """e1 on a branch: the two roots of ``l1 e1^2 + 2 g1 e1 + c(e2) = 0``.

    Branch -1 is ``-(g1 + s sqrt D) / l1`` (the root far from the axis when
    ``l1`` is small), branch +1 is ``c / -(g1 + s sqrt D)``, with ``s`` the sign
    of ``g1``; both are free of cancellation and continuous in ``e2``.
    """
    # In place, each formula's operations in its order (the same bits).
    c = l2 * e2  # (l2 e2 + 2 g2) e2 + f
    c += 2 * g2
    c *= e2
    c += f
    D = g1 * g1  # max(g1^2 - l1 c, 0)
    D -= l1 * c
    np.maximum(D, 0.0, out=D)
    s = np.where(g1 >= 0, 1.0, -1.0)
    np.sqrt(D, out=D)
    D *= s  # s sqrt(D), in q and in plain
    q = g1 + D  # -(g1 + s sqrt(D))
    np.negative(q, out=q)
    with np.errstate(divide="ignore", invalid="ignore"):
        far = q / l1
        # c / q loses nothing to cancellation unless q itself is round-off
        # (g1 and D both ~0, at a point conic); then the plain formula is exact
        # enough.
        plain = np.negative(g1)  # (-g1 + s sqrt(D)) / l1
        plain += D
        plain /= l1
        c /= q
        near = np.where(np.abs(q) > 1e-8 * np.abs(l1), c, plain)
    out: Array = np.where(branch < 0, far, near)
    return out


def _pieces(N: Array, half: Array) -> Array:
    """Cut normalised conics (K, 3, 3) into branch pieces inside the enlarged rectangle.

    Returns the piece table, one row per piece (columns ``_L1`` ... ``_OWNER``).
    """
    K = len(N)
    hx, hy = float(half[0]) + _MARGIN, float(half[1]) + _MARGIN
    radius = math.hypot(hx, hy) * 1.001
    b0, b1, f = N[:, 0, 2], N[:, 1, 2], N[:, 2, 2]
    w, V = np.linalg.eigh(N[:, :2, :2])
    first = np.abs(w[:, 0]) > np.abs(w[:, 1])
    l1 = np.where(first, w[:, 0], w[:, 1])
    l2 = np.where(first, w[:, 1], w[:, 0])
    e1 = np.where(first[:, None], V[:, :, 0], V[:, :, 1])
    e2 = np.where(first[:, None], V[:, :, 1], V[:, :, 0])
    owner = np.arange(K, dtype=float)
    tables = []

    # Lines 2 b.p + f = 0 (the quadratic part is round-off): a point and a direction.
    nb = np.hypot(b0, b1)
    with np.errstate(divide="ignore", invalid="ignore"):
        px, py = -f * b0 / (2 * nb * nb), -f * b1 / (2 * nb * nb)
        line = (np.abs(l1) < _TINY) & (nb >= _TINY) & (np.hypot(px, py) <= radius)
        if line.any():
            k = np.flatnonzero(line)
            rows = np.zeros((k.size, 14))
            rows[:, _E1X], rows[:, _E1Y] = px[k], py[k]
            rows[:, _E2X], rows[:, _E2Y] = -b1[k] / nb[k], b0[k] / nb[k]
            rows[:, _A], rows[:, _B], rows[:, _MODE], rows[:, _OWNER] = -radius, radius, 4, k
            tables.append(rows)

    conic = np.abs(l1) >= _TINY
    if conic.any():
        k = np.flatnonzero(conic)
        l1, l2, f = l1[k], l2[k], f[k]
        e1, e2, Nk = e1[k], e2[k], N[k]
        g1 = e1[:, 0] * b0[k] + e1[:, 1] * b1[k]
        g2 = e2[:, 0] * b0[k] + e2[:, 1] * b1[k]
        l2 = np.where(np.abs(l2) < _TINY * np.abs(l1), 0.0, l2)
        # D(e2) = -l1 l2 e2^2 - 2 l1 g2 e2 + (g1^2 - l1 f) >= 0 where the curve is real.
        dA, dB, dC = -l1 * l2, -l1 * g2, g1 * g1 - l1 * f
        turning = _roots(dA, dB, dC)
        turning = np.where(np.abs(turning) < radius, turning, np.nan)
        cuts = np.concatenate(
            [np.full((k.size, 2), [-radius, radius]), turning, _edge_crossings(Nk, e2, hx, hy)],
            axis=1,
        )
        cuts.sort(axis=1)  # NaN last
        lo, hi = cuts[:, :-1], cuts[:, 1:]
        mid = 0.5 * (lo + hi)
        with np.errstate(invalid="ignore"):
            # An interval this short is a point (a double root of D: a point
            # conic, or a tangency); it bounds nothing.
            real = (hi - lo > 1e-12) & (
                ((dA[:, None] * mid + 2 * dB[:, None]) * mid + dC[:, None]) >= -_DOUBLE
            )
        mode = (
            np.any(lo[..., None] == turning[:, None, :], axis=2) * 1
            + np.any(hi[..., None] == turning[:, None, :], axis=2) * 2
        )
        for branch in (-1.0, 1.0):
            l1m, l2m, g1m, g2m, fm = (
                np.broadcast_to(v[:, None], mid.shape) for v in (l1, l2, g1, g2, f)
            )
            e1m = _branch_e1(l1m, l2m, g1m, g2m, fm, mid, np.full(mid.shape, branch))
            x = e1m * e1[:, 0, None] + mid * e2[:, 0, None]
            y = e1m * e1[:, 1, None] + mid * e2[:, 1, None]
            keep = real & (np.abs(x) <= hx) & (np.abs(y) <= hy)
            ci, ii = np.nonzero(keep)
            rows = np.empty((ci.size, 14))
            for c_, v in ((_L1, l1), (_L2, l2), (_G1, g1), (_G2, g2), (_F, f)):
                rows[:, c_] = v[ci]
            rows[:, _E1X], rows[:, _E1Y] = e1[ci, 0], e1[ci, 1]
            rows[:, _E2X], rows[:, _E2Y] = e2[ci, 0], e2[ci, 1]
            rows[:, _BRANCH] = branch
            rows[:, _A], rows[:, _B] = lo[ci, ii], hi[ci, ii]
            rows[:, _MODE] = mode[ci, ii]
            rows[:, _OWNER] = owner[k][ci]
            tables.append(rows)
    if not tables:
        return np.zeros((0, 14))
    table = np.concatenate(tables)
    # Pieces in order along each branch, so that a conic's polylines come out
    # in a stable order.
    return table[np.lexsort((table[:, _A], table[:, _BRANCH], table[:, _OWNER]))]


def _edge_crossings(N: Array, e2: Array, hx: float, hy: float) -> Array:
    """The e2 parameter of every crossing of the enlarged rectangle's edges, (K, 8)."""
    a, b, c = N[:, 0, 0], N[:, 0, 1], N[:, 1, 1]
    d, e, f = N[:, 0, 2], N[:, 1, 2], N[:, 2, 2]
    out = []
    for y in (-hy, hy):  # a x^2 + 2 (b y + d) x + (c y^2 + 2 e y + f) = 0
        xs = _roots(a, b * y + d, (c * y + 2 * e) * y + f)
        out.append(np.where(np.abs(xs) <= hx, xs * e2[:, 0, None] + y * e2[:, 1, None], np.nan))
    for x in (-hx, hx):
        ys = _roots(c, b * x + e, (a * x + 2 * d) * x + f)
        out.append(np.where(np.abs(ys) <= hy, x * e2[:, 0, None] + ys * e2[:, 1, None], np.nan))
    return np.concatenate(out, axis=1)


def _points(rows: Array, s: Array) -> Array:
    """Disc-frame points of pieces ``rows`` (m, 14) at parameters ``s`` in [0, 1]."""
    # The columns as contiguous rows (one copy): every column below is read
    # whole several times, and a column of (m, 14) strides over two cache lines.
    rows = np.ascontiguousarray(rows.T)
    a, b, mode = rows[_A], rows[_B], rows[_MODE]
    # Turning points get e2 = r + h s^2 so that sqrt(D) is smooth in s.
    e2 = a + (b - a) * s
    turn = np.flatnonzero((mode >= 1) & (mode <= 3))
    if turn.size:
        at, bt, st, mt = a[turn], b[turn], s[turn], mode[turn]
        e2[turn] = np.where(
            mt == 1,
            at + (bt - at) * st * st,
            np.where(
                mt == 2,
                bt - (bt - at) * (1 - st) ** 2,
                at + (bt - at) * (1 - np.cos(np.pi * st)) / 2,
            ),
        )
    # Pieces of a branch that meet at a cut must share the end point bit for
    # bit, or the arrangement sees a gap there.
    e2 = np.where(s == 0, a, np.where(s == 1, b, e2))
    l1, g1 = rows[_L1], rows[_G1]
    e1 = _branch_e1(l1, rows[_L2], g1, rows[_G2], rows[_F], e2, rows[_BRANCH])
    if turn.size:
        # Both branches reach a turning point at e1 = -g1/l1: make them meet exactly.
        mt, st = mode[turn], s[turn]
        at_turn = (mt != 2) & (st == 0) | (mt != 1) & (st == 1)
        e1[turn[at_turn]] = -g1[turn[at_turn]] / l1[turn[at_turn]]
    e1 = np.where(mode == 4, 1.0, e1)
    out = np.empty((len(e1), 2))
    x = e1 * rows[_E1X]  # e1 e1x + e2 e2x, and the same for y
    x += e2 * rows[_E2X]
    out[:, 0] = x
    np.multiply(e1, rows[_E1Y], out=x)
    x += e2 * rows[_E2Y]
    out[:, 1] = x
    return out


def _refine(
    table: Array,
    tol: float,
    piece: NDArray[np.intp],
    s0: Array,
    s1: Array,
    p0: Array,
    p1: Array,
) -> Intervals:
    """Split intervals until each chord's middle is within ``tol`` of its curve.

    Intervals are refined only while their own midpoint test fails, so each
    point is computed once.  Returns the accepted intervals, unordered.
    """
    out: list[Intervals] = []
    # Masks as indices first: NumPy's boolean indexing costs more than flatnonzero and take.
    for _ in range(60):
        if piece.size == 0:
            break
        pm = _points(table.take(piece, axis=0), 0.5 * (s0 + s1))
        dev = _distance_to_chord(pm, p0, p1)
        # Intervals this short in the parameter are round-off, not curve.
        bad = (dev > tol) & (s1 - s0 > 1e-12)
        ig, ib = np.flatnonzero(~bad), np.flatnonzero(bad)
        out.append((piece.take(ig), s0.take(ig), s1.take(ig), p0.take(ig, 0), p1.take(ig, 0)))
        piece, s0, s1, dev = piece.take(ib), s0.take(ib), s1.take(ib), dev.take(ib)
        p0, p1 = p0.take(ib, axis=0), p1.take(ib, axis=0)
        if piece.size == 0:
            break
        # For a smooth arc the deviation falls as the step squared: split into
        # as many parts as that predicts, at least two.
        parts = np.clip(np.ceil(np.sqrt(dev / tol) * 1.1), 2, 256).astype(int)
        rep = np.repeat(np.arange(piece.size), parts)
        k = np.arange(rep.size) - np.repeat(np.cumsum(parts) - parts, parts)
        last = k + 1 == parts[rep]
        h = (s1 - s0)[rep] / parts[rep]
        new_s0 = s0[rep] + k * h
        new_s1 = np.where(last, s1[rep], s0[rep] + (k + 1) * h)
        new_p1 = np.empty((rep.size, 2))
        il, inner = np.flatnonzero(last), np.flatnonzero(~last)
        new_p1[il] = p1
        new_p1[inner] = _points(table.take(piece.take(rep.take(inner)), axis=0), new_s1[inner])
        new_p0 = np.empty((rep.size, 2))
        first = k == 0
        ifirst, later = np.flatnonzero(first), np.flatnonzero(~first)
        new_p0[ifirst] = p0
        new_p0[later] = new_p1[later - 1]
        piece, s0, s1, p0, p1 = piece[rep], new_s0, new_s1, new_p0, new_p1
    out.append((piece, s0, s1, p0, p1))
    piece, s0, s1, p0, p1 = (np.concatenate(col) for col in zip(*out, strict=True))
    return piece, s0, s1, p0, p1


def _initial(table: Array) -> Intervals:
    """Eight equal parameter intervals per piece (one for a line), with end points."""
    n = len(table)
    parts = np.where(table[:, _MODE] == 4, 1, 8)
    piece = np.repeat(np.arange(n), parts)
    k = np.arange(piece.size) - np.repeat(np.cumsum(parts) - parts, parts)
    s0 = k / parts[piece]
    s1 = (k + 1) / parts[piece]
    p0 = _points(table[piece], s0)
    p1 = np.empty_like(p0)
    last = np.r_[piece[1:] != piece[:-1], True]
    p1[~last] = p0[1:][~last[:-1]]
    p1[last] = _points(table[piece[last]], s1[last])
    return piece, s0, s1, p0, p1


# Chord tolerance, in disc units, of the coarse drawing that decides which
# parts of the curves are drawn finely.
_COARSE = 1e-3


class CurveSet:
    """Conics prepared for drawing, in parts, near changing regions.

    Cutting the conics into pieces and a coarse drawing of every piece are
    done once, for all conics of a design plane; :meth:`polylines` then
    refines only the chosen conics, and only near a region.  Vertices lie on
    the curves; the midpoint test bounds each chord's deviation (exact for
    circular arcs) at 0.8 of the tolerance.

    Examples
    --------
    >>> import numpy as np, shapely
    >>> circles = [np.diag([1.0, 1.0, -0.25]), np.diag([1.0, 1.0, -0.64])]
    >>> curves = CurveSet(circles, (-1, -1, 1, 1), 1e-6)
    >>> near = shapely.box(0.4, -0.1, 1.0, 0.1)    # only the right end of both
    >>> lines = curves.polylines([0, 1], near)
    >>> [len(ls) > 0 for ls in lines]
    [True, True]
    >>> pts = np.vstack(lines[0])
    >>> bool(pts[:, 0].min() > 0)    # the far side of the circle was not drawn
    True
    """

    def __init__(
        self, conics: Sequence[Array] | Array, bounds: Sequence[float], tol: float
    ) -> None:
        self.frame = _Frame.of(bounds)
        self.count = len(conics)
        self.tol = tol / self.frame.scale * 0.8
        if not self.count:
            self.table = np.zeros((0, 14))
        else:
            stacked = np.asarray(conics, dtype=float).reshape(-1, 3, 3)
            self.table = _pieces(self.frame.normalise(stacked), self.frame.half)
        self.coarse = len(self.table) > 0 and self.tol < _COARSE
        intervals: Intervals = _initial(self.table) if len(self.table) else (np.zeros(0, int),) * 5
        if self.coarse:
            intervals = _refine(self.table, _COARSE, *intervals)
        self.intervals = intervals
        self.owner = self.table[:, _OWNER].astype(int)

    def polylines(
        self,
        which: Sequence[int],
        within: BaseGeometry | None = None,
        keep: Keep | None = None,
    ) -> list[list[Array]]:
        """Polylines of conics ``which``, one list per conic, near ``within`` if given.

        ``keep(conic, P0, P1, deviation)`` may drop coarse chords (plane
        units, with the largest distance of their arcs from them) whose arcs
        the caller does not need; it must keep every chord whose arc it may.
        """
        out: list[list[Array]] = [[] for _ in which]
        if not len(self.table) or not len(which):
            return out
        slot = np.full(self.count, -1)
        slot[np.asarray(which)] = np.arange(len(which))
        piece, s0, s1, p0, p1 = self.intervals
        # The chosen intervals as indices (boolean indexing costs more than take).
        sel = np.flatnonzero(slot[self.owner[piece]] >= 0)
        if within is not None and self.coarse:
            sel = sel[self._near(p0.take(sel, axis=0), p1.take(sel, axis=0), within)]
        if keep is not None and self.coarse:
            P0 = self.frame.centre + self.frame.scale * p0.take(sel, axis=0)
            P1 = self.frame.centre + self.frame.scale * p1.take(sel, axis=0)
            deviation = 2 * _COARSE * self.frame.scale  # twice: the midpoint test is not a bound
            sel = sel[keep(self.owner[piece.take(sel)], P0, P1, deviation)]
        accepted = _refine(
            self.table,
            self.tol,
            piece.take(sel),
            s0.take(sel),
            s1.take(sel),
            p0.take(sel, axis=0),
            p1.take(sel, axis=0),
        )
        run, pts, run_piece = _runs(*accepted)
        if not len(run):
            return out
        pts = self.frame.centre + self.frame.scale * pts
        cuts = np.flatnonzero(run[1:] != run[:-1]) + 1
        owner = slot[self.owner[run_piece]].tolist()
        # Slices of the points, run by run: what np.split gives, without its overhead.
        starts, ends = np.r_[0, cuts].tolist(), np.r_[cuts, len(pts)].tolist()
        for r, a, b in zip(run[starts].tolist(), starts, ends, strict=True):
            if b - a >= 2:
                out[owner[r]].append(pts[a:b])
        return out

    def _near(self, p0: Array, p1: Array, within: BaseGeometry) -> NDArray[np.bool_]:
        """Coarse chords whose arc may come into ``within``.

        A coarse chord is within ``_COARSE`` of its arc, so the arc lies in
        the chord's box grown by that much.  The arc may enter the region if
        the box meets its boundary (judged on a conservative raster of it),
        or else if the box, and so the chord's end, lies inside it.
        """
        P0 = self.frame.centre + self.frame.scale * p0
        P1 = self.frame.centre + self.frame.scale * p1
        slack = self.frame.scale * _COARSE
        lo = np.minimum(P0, P1) - slack
        hi = np.maximum(P0, P1) + slack
        # Boxes clear of the region's bounding box: no shapely call needed.
        x0, y0, x1, y1 = within.bounds
        keep: NDArray[np.bool_] = (
            (hi[:, 0] >= x0) & (lo[:, 0] <= x1) & (hi[:, 1] >= y0) & (lo[:, 1] <= y1)
        )
        test = np.flatnonzero(keep)
        if not test.size:
            return keep
        # A box that meets no cell of the boundary lies wholly inside the
        # region or wholly outside it: one end of its chord tells which.
        clear = test[~_BoundaryCells(within).meets(lo[test], hi[test])]
        if clear.size:
            shapely.prepare(within)
            keep[clear] = shapely.contains_xy(within, P0[clear, 0], P0[clear, 1])
        return keep


class _BoundaryCells:
    """The grid cells a region's boundary passes through, for box queries.

    A conservative raster: every cell that a boundary segment touches is
    marked (segments are first cut into pieces shorter than half a cell, so
    a piece's bounding box spans at most 2 x 2 cells, those of its ends'
    coordinates), so a box that meets the boundary meets a marked cell.
    A summed-area table answers each box in four look-ups.
    """

    N = 128

    def __init__(self, region: BaseGeometry) -> None:
        rings = shapely.get_rings(shapely.get_parts(region))
        xy, ring = shapely.get_coordinates(rings, return_index=True)
        join = ring[1:] == ring[:-1]
        a, b = xy[:-1][join], xy[1:][join]
        x0, y0, x1, y1 = region.bounds
        self.origin = np.array([x0, y0])
        self.cell = np.maximum(np.array([x1 - x0, y1 - y0]) / self.N, np.finfo(float).tiny)
        # Pieces no longer than half a cell along either axis.
        span = np.abs(b - a) / self.cell
        parts = np.maximum(np.ceil(2 * span.max(axis=1, initial=0)).astype(int), 1)
        k = np.repeat(np.arange(len(a)), parts)
        n = parts[k]
        t = (np.arange(k.size) - np.repeat(np.cumsum(parts) - parts, parts)) / n
        p = a[k] + t[:, None] * (b - a)[k]
        q = a[k] + np.minimum(t + 1 / n, 1)[:, None] * (b - a)[k]
        ip, iq = self._index(p), self._index(q)
        marked = np.zeros((self.N, self.N), bool)
        for i in (ip[:, 0], iq[:, 0]):
            for j in (ip[:, 1], iq[:, 1]):
                marked[i, j] = True
        self.table = np.zeros((self.N + 1, self.N + 1), np.int32)
        self.table[1:, 1:] = marked.astype(np.int32).cumsum(axis=0).cumsum(axis=1)

    def _index(self, xy: Array) -> NDArray[np.intp]:
        cells = np.floor((xy - self.origin) / self.cell).astype(np.intp)
        out: NDArray[np.intp] = np.clip(cells, 0, self.N - 1)
        return out

    def meets(self, lo: Array, hi: Array) -> NDArray[np.bool_]:
        """Whether each box [lo, hi] (k, 2) meets a marked cell."""
        i0, i1 = self._index(lo), self._index(hi) + 1
        T = self.table
        count = T[i1[:, 0], i1[:, 1]] - T[i0[:, 0], i1[:, 1]] - T[i1[:, 0], i0[:, 1]]
        return np.asarray(count + T[i0[:, 0], i0[:, 1]] > 0)


def _runs(
    piece: NDArray[np.intp], s0: Array, s1: Array, p0: Array, p1: Array
) -> tuple[NDArray[np.intp], Array, NDArray[np.intp]]:
    """Order accepted intervals into runs of vertices, labelled by run."""
    if piece.size == 0:
        return np.zeros(0, int), np.zeros((0, 2)), np.zeros(0, int)
    order = np.lexsort((s0, piece))
    piece, s0, s1, p0, p1 = piece[order], s0[order], s1[order], p0[order], p1[order]
    # A run ends where the next interval is of another piece or does not start
    # where this one ends.
    end = np.r_[(piece[1:] != piece[:-1]) | (s0[1:] != s1[:-1]), True]
    run = np.cumsum(np.r_[True, end[:-1]]) - 1
    # Each interval gives its start point; each run also gives its last end,
    # right after its intervals: every earlier run has shifted it by one.
    n, last = len(p0), np.flatnonzero(end)
    count = len(last)
    pts = np.empty((n + count, 2))
    label = np.empty(n + count, dtype=run.dtype)
    at = np.arange(n) + run
    pts[at], label[at] = p0, run
    at = last + np.arange(count) + 1
    pts[at], label[at] = p1[end], np.arange(count)
    return label, pts, piece[end]


def _distance_to_chord(p: Array, a: Array, b: Array) -> Array:
    d = b - a
    q = p - a
    # Row dot products of 2-vectors as einsum sums them (its bits), without its per-row loop.
    L2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(np.where(L2 > 0, (q[:, 0] * d[:, 0] + q[:, 1] * d[:, 1]) / L2, 0.0), 0.0, 1.0)
    return np.asarray(np.hypot(*(q - t[:, None] * d).T), dtype=float)


def _gradient(Q: Array, xy: Array) -> Array:
    """Gradients of ``x^T Q x`` at points, for conics ``Q`` (k, 3, 3) and points (k, 2)."""
    h = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    out: Array = 2 * np.einsum("kij,kj->ki", Q[:, :2, :], h)
    return out


def _densify(line: Array, step: float) -> Array:
    """The polyline with extra vertices on its chords, none longer than ``step``.

    A coarse polyline (a line has two vertices) can step over two crossings
    at once; this only looks for sign changes more closely.
    """
    seg = np.hypot(*np.diff(line, axis=0).T)
    parts = np.maximum(np.ceil(seg / step).astype(int), 1)
    if np.all(parts == 1):
        return line
    t = np.concatenate([np.arange(n) / n for n in parts])
    i = np.repeat(np.arange(len(seg)), parts)
    pts = line[i] + t[:, None] * (line[i + 1] - line[i])
    return np.concatenate([pts, line[-1:]])


def newton_crossings(Qa: Array, Qb: Array, x: Array, steps: int = 8) -> Array:
    """Newton's method on both equations for crossings of conics ``Qa[k]``, ``Qb[k]`` near ``x[k]``.

    Rows whose Jacobian becomes singular stop moving there; rows that leave
    the finite numbers come back as NaN.
    """
    x = np.array(x, dtype=float)
    h = np.ones((len(x), 3))
    with np.errstate(all="ignore"):
        for _ in range(steps):
            h[:, :2] = x
            Ah, Bh = np.einsum("kij,kj->ki", Qa, h), np.einsum("kij,kj->ki", Qb, h)
            fa, fb = np.einsum("ki,ki->k", h, Ah), np.einsum("ki,ki->k", h, Bh)
            # J = 2 [Ah[:2]; Bh[:2]]; delta = J^-1 F by Cramer's rule.
            det = 2 * (Ah[:, 0] * Bh[:, 1] - Ah[:, 1] * Bh[:, 0])
            ok = np.isfinite(det) & (np.abs(det) > 1e-300)
            det = np.where(ok, det, 1.0)
            dx = np.where(ok, (Bh[:, 1] * fa - Ah[:, 1] * fb) / det, 0.0)
            dy = np.where(ok, (Ah[:, 0] * fb - Bh[:, 0] * fa) / det, 0.0)
            x = x - np.stack([dx, dy], axis=1)
            if not np.any(np.abs(dx) + np.abs(dy) > 1e-15 * (1 + np.abs(x).sum(axis=1))):
                break
    return np.where(np.isfinite(x), x, np.nan)


def crossings(
    pairs: Sequence[tuple[Array, Array]], bounds: Sequence[float], coarse: float
) -> tuple[Array, Array]:
    """Points where the first conic of each pair crosses the second.

    The first conic is drawn at the tolerance ``coarse``; sign changes of the
    second along it give starting points, which Newton's method on both
    equations takes to full precision.  Tangential contacts are not found.

    Returns
    -------
    points : (k, 2) crossing points inside the rectangle
    tangents : (k, 2) unit tangents of the first conic there

    Examples
    --------
    >>> import numpy as np
    >>> circle = np.diag([1.0, 1.0, -1.0])
    >>> line = np.array([[0, 0, 0.5], [0, 0, 0], [0.5, 0, -0.5]])  # R1 = 0.5
    >>> pts, _ = crossings([(circle, line)], (-2, -2, 2, 2), 1e-3)
    >>> np.round(pts[np.argsort(pts[:, 1])], 12)
    array([[ 0.5      , -0.8660254],
           [ 0.5      ,  0.8660254]])
    """
    empty = np.zeros((0, 2)), np.zeros((0, 2))
    if not pairs:
        return empty
    A = np.stack([a for a, _ in pairs])
    B = np.stack([b for _, b in pairs])
    starts, owners = [], []
    step = math.hypot(bounds[2] - bounds[0], bounds[3] - bounds[1]) / 256
    for k, lines in enumerate(polylines_by_conic(list(A), bounds, coarse)):
        for line in lines:
            line = _densify(line, step)
            v = evaluate(B[k], line[:, 0], line[:, 1])
            i = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))
            if i.size:
                with np.errstate(invalid="ignore", divide="ignore"):
                    t = np.nan_to_num(v[i] / (v[i] - v[i + 1]), nan=0.5)
                starts.append(line[i] + t[:, None] * (line[i + 1] - line[i]))
                owners.append(np.full(i.size, k))
    if not starts:
        return empty
    x = np.concatenate(starts)
    own = np.concatenate(owners)
    Qa, Qb = A[own], B[own]
    x = newton_crossings(Qa, Qb, x)
    x0, y0, x1, y1 = bounds
    inside = np.all(np.isfinite(x), axis=1) & (x[:, 0] >= x0) & (x[:, 0] <= x1)
    inside &= (x[:, 1] >= y0) & (x[:, 1] <= y1)
    x, Qa = x[inside], Qa[inside]
    g = _gradient(Qa, x)
    norm = np.hypot(g[:, 0], g[:, 1])
    keep = norm > 0
    tangents = np.stack([-g[keep, 1], g[keep, 0]], axis=1) / norm[keep, None]
    return x[keep], tangents


def polylines(conics: Iterable[Array], bounds: Sequence[float], tol: float) -> list[Array]:
    """Polylines of every conic within ``tol`` of the curve (see :func:`polylines_by_conic`).

    Examples
    --------
    >>> import numpy as np
    >>> circle = np.diag([1.0, 1.0, -0.25])       # R1^2 + r1^2 = 0.25
    >>> lines = polylines([circle], (-1, -1, 1, 1), 1e-4)
    >>> pts = np.vstack(lines)
    >>> bool(np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.5))
    True
    >>> polylines([np.diag([1.0, 1.0, 1.0])], (-1, -1, 1, 1), 1e-4)  # no real point
    []
    >>> pair = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, 0]])  # R1^2 = r1^2: two lines
    >>> len(polylines([pair], (-1, -1, 1, 1), 1e-4)) >= 2
    True
    """
    return [line for lines in polylines_by_conic(conics, bounds, tol) for line in lines]


def polylines_by_conic(
    conics: Iterable[Array],
    bounds: Sequence[float],
    tol: float,
    within: BaseGeometry | None = None,
) -> list[list[Array]]:
    """Polylines of every conic within ``tol`` of the curve, inside the rectangle.

    The curves run a little past the rectangle's edges (1% of its
    half-diagonal) so that the assembly can node them against it.

    Parameters
    ----------
    conics : iterable of (3, 3) arrays
    bounds : (R1_lo, r1_lo, R1_hi, r1_hi)
    tol : float
        Largest distance, in plane units, between a chord and the curve.
    within : shapely geometry, optional
        Only the parts of the curves near this region are needed: the rest is
        drawn coarsely and dropped.  Every part that enters the region is
        kept, and runs on until it is out of it.

    Returns
    -------
    list, one entry per conic, of lists of (k, 2) arrays: vertices on the curve.

    Examples
    --------
    >>> import numpy as np
    >>> hyperbola = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -0.01]])
    >>> [len(lines) for lines in polylines_by_conic([hyperbola, np.eye(3)], (-1, -1, 1, 1), 1e-3)]
    [2, 0]
    """
    conics = [np.asarray(Q, float) for Q in conics]
    return CurveSet(conics, bounds, tol).polylines(range(len(conics)), within)
