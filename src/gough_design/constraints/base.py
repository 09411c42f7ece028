"""What every constraint kind provides, and the pieces they share.

A kind is a module with three functions, registered in :data:`KINDS`:

``carriers(constraint, problem, legs) -> per leg, a list of Carrier``
    Curves of the design plane (3x3 conics) that contain the boundary of the
    kind's correct region for each leg over the whole workspace, each with
    the :class:`Span` of designs where it can carry that boundary (``None``:
    anywhere).  Extra curves are harmless (they only split faces); a missing
    one is a bug.
``pinches(constraint, problem, legs) -> per leg, (points, directions)``
    Pinch points: where two carriers touch and the verdict changes across a
    third curve through the point, with that curve's direction there (see
    :func:`cos_pinches`).  Both take all legs at once: the numpy work is
    done in one batch.
``feasible(constraint, problem, leg, R1, r1) -> bool array``
    The exact pointwise verdict at design points (closed-form worst case).
``report(constraint, problem, R1, r1) -> dict``
    The contract's ``check`` record at one design, ``R1[leg]``, ``r1[leg]``.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..kinematics import (
    box_cos_extremes,
    box_length_extremes,
    rays_meet_box,
    segment_cos_extremes,
    segment_cos_range,
    segment_length_extremes,
)
from ..problem import Problem
from ..workspace import Piece, pieces, register_pieces

__all__ = [
    "Carrier",
    "LegPose",
    "Span",
    "cos_carriers",
    "face_planes",
    "length_carriers",
    "leg_poses",
    "linear_conic",
]

Array = NDArray[np.float64]

E3 = np.array([0.0, 0.0, 1.0])

#: Largest number of (edge, direction, point) triples in one block of face classification.
_CHUNK = 1 << 18


def linear_conic(alpha: float, beta: float, gamma: float) -> Array:
    """The line ``alpha R1 + beta r1 + gamma = 0`` as a conic.

    Examples
    --------
    >>> import numpy as np
    >>> Q = linear_conic(1.0, -1.0, 0.5)
    >>> float(np.array([2.0, 1.0, 1.0]) @ Q @ np.array([2.0, 1.0, 1.0]))
    1.5
    """
    Q = np.zeros((3, 3))
    Q[0, 2] = Q[2, 0] = alpha / 2
    Q[1, 2] = Q[2, 1] = beta / 2
    Q[2, 2] = gamma
    return Q


@dataclass(frozen=True, eq=False)
class LegPose:
    """One leg in one piece of the workspace: its joint directions there."""

    leg: int  #: counted from 0
    piece: Piece
    u: Array  #: base joint direction
    w: Array  #: platform joint direction turned by the piece's rotation

    def origin(self, R1: Array, r1: Array) -> Array:
        """``A' = R1 u - r1 w``: the leg vector is ``OC - A'``. Shape (N, 3)."""
        return np.asarray(R1, float)[:, None] * self.u - np.asarray(r1, float)[:, None] * self.w


# A problem is immutable: each leg's poses are built once.
_POSES: weakref.WeakKeyDictionary[Problem, dict[int, tuple[LegPose, ...]]] = (
    weakref.WeakKeyDictionary()
)


def leg_poses(problem: Problem, leg: int) -> tuple[LegPose, ...]:
    """The leg in every piece of the workspace."""
    legs = _POSES.setdefault(problem, {})
    if leg not in legs:
        u = problem.robot.base_dirs[leg]
        v = problem.robot.platform_dirs[leg]
        legs[leg] = tuple(LegPose(leg, piece, u, piece.rotation @ v) for piece in pieces(problem))
    return legs[leg]


def register_poses(
    problem: Problem, poses: dict[int, tuple[LegPose, ...]], pieces_: tuple[Piece, ...]
) -> None:
    """Give a problem's legs their poses (and the problem its pieces) instead of building them.

    For a problem restricted to a working set per leg (``relevance.restricted``):
    each leg sees only its own pieces, which keep their numbers in the file.
    """
    _POSES[problem] = dict(poses)
    register_pieces(problem, pieces_)


@dataclass(frozen=True, eq=False)
class Span:
    """Where an edge's (or a face's) curve can carry a boundary.

    An interior curve of an edge (critical point of the cosine, or foot of
    the perpendicular) holds the designs whose extreme *on the edge's line*
    reaches the bound; it is part of a boundary only where that extreme lies
    on the edge itself, ``0 <= lambda <= 1``.  Elsewhere the edge's extreme
    is at an end, on the end curves.  Where lambda crosses 0 or 1 on the
    curve, it touches an end curve: a pinch point, which gets a separator
    (:func:`cos_pinches`, :func:`length_pinches`), so a curve cut there a
    little past the crossing still closes its faces.

    A box face's plane moved out by the minimum length is the distance to
    the box only where ``A'`` projects into the face: the feet on the two
    edge directions of the face both in [0, 1] (:func:`face_pinches` puts
    the separators where they leave it).

    Each row is one condition, all of which must hold:
    ``[critical, start (3), displacement (3), a (3), u (3), w (3)]``.
    """

    rows: Array

    @classmethod
    def face(cls, lp: LegPose, axes: tuple[int, int]) -> Span:
        """The feet of ``A'`` on the box's edge directions ``axes`` (a face's other two)."""
        lo, hi = lp.piece.start, lp.piece.end
        E = np.eye(3)[list(axes)]
        return cls(span_rows(E * lo, E * (hi - lo), None, lp.u, lp.w))


def span_rows(starts: Array, disp: Array, a: Array | None, u: Array, w: Array) -> Array:
    """Span rows (see :class:`Span`) of edges: the critical point along ``a``, or the foot.

    ``a``, ``u`` and ``w`` are one vector for all edges or one per edge.
    """
    rows = np.zeros((len(starts), 16))
    rows[:, 0] = a is not None
    rows[:, 1:4], rows[:, 4:7] = starts, disp
    if a is not None:
        rows[:, 7:10] = a
    rows[:, 10:13], rows[:, 13:16] = u, w
    return rows


def span_params(rows: Array, R1: Array, r1: Array) -> Array:
    """lambda of each condition row (n, 16) at its own design (n,): shape (n,).

    Where the critical point is undefined (``c1 = 0``, or a flat edge) the
    value is 0.5, inside the span: such designs are kept.
    """
    S, d, a, u, w = rows[:, 1:4], rows[:, 4:7], rows[:, 7:10], rows[:, 10:13], rows[:, 13:16]
    X0 = S - R1[:, None] * u + r1[:, None] * w

    def dot(x: Array, y: Array) -> Array:
        return np.einsum("ij,ij->i", x, y)

    x0d, dd = dot(X0, d), dot(d, d)
    da, x0a = dot(d, a), dot(X0, a)
    c0 = da * dot(X0, X0) - x0a * x0d
    c1 = da * x0d - x0a * dd
    # Where A' nears the edge's line both c0 and c1 cancel to round-off (a
    # cosine's interior curve is a line pair crossing there, lambda affine on
    # each line with a finite limit): -c0 / c1 would be noise, and an end
    # of a kept part there would leave a gap at the crossing.  Such designs
    # are kept, as where lambda is undefined.
    noise = 1e-8 * (np.abs(da * x0d) + np.abs(x0a * dd))
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(rows[:, 0] > 0, np.where(np.abs(c1) > noise, -c0 / c1, np.nan), -x0d / dd)
    return np.asarray(np.where(np.isfinite(lam), lam, 0.5), dtype=float)


class Carrier(NamedTuple):
    """A curve that may carry a boundary, and where (see :class:`Span`)."""

    Q: Array
    span: Span | None = None


CosItem = tuple[LegPose, Array, float]  #: a leg pose, a unit axis ``a`` and a level ``c``


def _corner_rows(lps: Sequence[LegPose]) -> tuple[Array, NDArray[np.intp]]:
    """Ends (corners) of every pose's piece, stacked, and the pose of each."""
    corners = [lp.piece.corners() for lp in lps]
    owner = np.repeat(np.arange(len(lps)), [len(c) for c in corners])
    return np.concatenate(corners), owner


def _edge_rows(lps: Sequence[LegPose]) -> tuple[Array, Array, NDArray[np.intp]]:
    """Edges of non-zero length of every pose's piece, stacked, and the pose of each."""
    edges = [lp.piece.proper_edges for lp in lps]
    owner = np.repeat(np.arange(len(lps)), [len(e[0]) for e in edges])
    return np.concatenate([e[0] for e in edges]), np.concatenate([e[1] for e in edges]), owner


def _matrices(U: Array, W: Array, P: Array) -> Array:
    """``M = [-u | w | P]`` row by row: shape (k, 3, 3)."""
    return np.stack([-U, W, P], axis=2)


def _end_matrices(
    items: Sequence[tuple[Any, ...]],
) -> tuple[list[LegPose], Array, Array, Array, NDArray[np.intp]]:
    """The items' poses (first field), their ``u`` and ``w``, and ``M = [-u | w | P]``
    at every end (corner) of their pieces, with the item of each."""
    lps: list[LegPose] = [item[0] for item in items]
    U = np.array([lp.u for lp in lps])
    W = np.array([lp.w for lp in lps])
    P, po = _corner_rows(lps)
    return lps, U, W, _matrices(U[po], W[po], P), po


def _cross_matrices(d: Array, M: Array) -> Array:
    """``-[d]_x M``: minus d crossed with each column of M, row by row."""
    d = d[:, :, None]
    return -np.stack(
        [
            d[:, 1] * M[:, 2] - d[:, 2] * M[:, 1],
            d[:, 2] * M[:, 0] - d[:, 0] * M[:, 2],
            d[:, 0] * M[:, 1] - d[:, 1] * M[:, 0],
        ],
        axis=1,
    )


def _row_forms(M: Array, S: Array) -> Array:
    """The conics ``M_k^T S_k M_k``, symmetrised: (k, 3, 3)."""
    Q = np.einsum("kji,kjl,klm->kim", M, S, M)
    return np.asarray(0.5 * (Q + Q.transpose(0, 2, 1)), dtype=float)


def _split(values: Array, owner: NDArray[np.intp], n: int) -> list[Array]:
    """Rows of ``values`` grouped by ``owner`` (sorted), one array per group 0 .. n-1."""
    return np.split(values, np.searchsorted(owner, np.arange(1, n)))


def cos_carriers(items: Sequence[CosItem], *, interior: bool = True) -> list[list[Carrier]]:
    """Curves bounding ``|AB.a| / |AB| <= c`` (a unit, 0 <= c < 1), per item.

    All items (leg poses with their axis and level) are done in one batch.

    On a segment: ``c^2 |X|^2 - (X.a)^2 = 0`` at both ends, and at the
    interior critical point ``(1 - c^2)|N|^2 - (N.a)^2 = 0`` with
    ``N = X0 x d``.  On a box, the same for each of its 12 edges.  With
    ``interior=False`` only the ends (corners) are given: enough when the
    set bounded is convex in ``AB`` (see ``joint_angle.carriers``).

    A box needs nothing more.  Where the line through A along ``a`` meets a
    face, ``|g| = 1 > c`` there, and the worst case over the box is continuous
    in the design; so its level set ``{worst = c}`` only meets maxima on edges
    and corners.  The designs whose line crosses a face form a polygon that
    the edge curves cut into faces, and the exact classification (which does
    the line test) rejects those faces even where every edge is under the
    bound.
    """
    n = len(items)
    if not n:
        return []
    lps, U, W, M, po = _end_matrices(items)
    a = np.array([ai for _, ai, _ in items], dtype=float)
    c = np.array([ci for _, _, ci in items], dtype=float)
    aa = a[:, :, None] * a[:, None, :]
    eye = np.eye(3)
    ends = _row_forms(M, (c * c)[po, None, None] * eye - aa[po])
    zero = c[po] == 0
    if zero.any():
        # AB.a = 0 is a line: ell . x = 0 with ell = M^T a.
        ell = np.einsum("kji,kj->ki", M[zero], a[po][zero])
        ends[zero] = 0.0
        ends[zero, 0, 2] = ends[zero, 2, 0] = ell[:, 0] / 2
        ends[zero, 1, 2] = ends[zero, 2, 1] = ell[:, 1] / 2
        ends[zero, 2, 2] = ell[:, 2]
    out = [[Carrier(Q) for Q in group] for group in _split(ends, po, n)]
    if interior:
        starts, disp, eo = _edge_rows(lps)
        B = _cross_matrices(disp, _matrices(U[eo], W[eo], starts))
        inner = _row_forms(B, (1 - c * c)[eo, None, None] * eye - aa[eo])
        rows = span_rows(starts, disp, a[eo], U[eo], W[eo])
        for k, (Qs, R) in enumerate(zip(_split(inner, eo, n), _split(rows, eo, n), strict=True)):
            out[k] += [Carrier(Q, Span(R[e : e + 1])) for e, Q in enumerate(Qs)]
    return out


Pinches = tuple[Array, Array]  #: pinch points (k, 2) and separator directions (k, 2)


#: Pinch points, directions, and the item (of the batch asked for) of each.
Owned = tuple[Array, Array, NDArray[np.intp]]


def _no_owned() -> Owned:
    return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.intp)


def join_owned(parts: Sequence[Owned]) -> Owned:
    """Concatenate batches of pinch points."""
    if not parts:
        return _no_owned()
    return (
        np.concatenate([p for p, _, _ in parts]),
        np.concatenate([t for _, t, _ in parts]),
        np.concatenate([o for _, _, o in parts]),
    )


def by_group(owned: Owned, group: Sequence[int], n: int) -> list[Pinches]:
    """Pinch points of a batch, per group 0 .. n-1 (``group[item]``)."""
    points, dirs, item = owned
    g = np.asarray(group, dtype=np.intp)[item] if len(item) else np.zeros(0, np.intp)
    order = np.argsort(g, kind="stable")
    g = g[order]
    return list(zip(_split(points[order], g, n), _split(dirs[order], g, n), strict=True))


def cos_pinches(items: Sequence[CosItem]) -> Owned:
    """Pinch points of :func:`cos_carriers` for (leg pose, unit axis, level) items.

    Returns the points, the separators' directions and the item of each.

    ``g'(lambda)`` has the sign of ``(d.a)|X|^2 - (X.a)(X.d)``; its zero set
    at an end of an edge bounds where the critical point lies inside the
    edge.  That curve never carries the exact boundary (there the interior
    value equals the end value), but where it meets the end curve
    ``|g| = c``, the end and interior curves touch: two polylines drawn
    within the tolerance can leave a gap at that pinch point, and a face
    where the critical point is inside merges with one where it is not.

    The pinch points have a closed form.  With ``k = a.d^``, the leg
    direction there satisfies ``X^.a = c`` and ``X^.d^ = k / c``: at most two
    unit vectors (up to sign), ``alpha a + beta d^ +- gamma n``.  The design
    puts the end of the leg on that line: ``P + r1 w - R1 u = rho X^``, three
    linear equations in ``(R1, r1, rho)``.  The separator runs across the
    end curve (along its gradient): there the two touching curves are within
    a sliver of each other, so a segment a few tolerances long crosses both
    polylines whatever the angle of the critical-at-end curve.
    """
    live = [i for i, (_, _, c) in enumerate(items) if c > 0]
    if not live:
        return _no_owned()
    lps = [items[i][0] for i in live]
    starts, disp, eo = _edge_rows(lps)
    a = np.array([items[i][1] for i in live], dtype=float)[eo]
    c = np.array([items[i][2] for i in live], dtype=float)[eo]
    u = np.array([lp.u for lp in lps])[eo]
    w = np.array([lp.w for lp in lps])[eo]
    item = np.asarray(live)[eo]
    length = np.sqrt(_rowdot(disp, disp))  # 0 for a sub-normal edge
    keep = length > 0
    k = np.zeros(len(length))
    k[keep] = _rowdot(disp[keep] / length[keep, None], a[keep])
    keep &= np.abs(k) < 1 - 1e-12
    starts, disp, a, c, u, w, item = (x[keep] for x in (starts, disp, a, c, u, w, item))
    dh = disp / np.sqrt(_rowdot(disp, disp))[:, None]
    k = _rowdot(dh, a)
    det = 1 - k * k
    alpha = (c - k * k / c) / det
    beta = (k / c - k * c) / det
    v = alpha[:, None] * a + beta[:, None] * dh
    gamma2 = 1 - _rowdot(v, v)
    keep = gamma2 >= 0
    if not keep.any():
        return _no_owned()
    starts, disp, a, c, u, w, dh, k, v, gamma2, item = (
        x[keep] for x in (starts, disp, a, c, u, w, dh, k, v, gamma2, item)
    )
    n = _rowcross(a, dh)
    n /= np.sqrt(_rowdot(n, n))[:, None]
    # Every (edge, end, sign): the end P, the direction X^, and S for the edge.
    four = lambda x: np.concatenate([x, x, x, x])  # noqa: E731
    P = np.concatenate([starts, starts + disp, starts, starts + disp])
    sign = np.repeat([1.0, 1.0, -1.0, -1.0], len(k))[:, None]
    Xh = four(v) + sign * four(np.sqrt(gamma2)[:, None] * n)
    a4, u4, w4 = four(a), four(u), four(w)
    A = np.stack([-u4, w4, -Xh], axis=2)
    ok = np.abs(np.linalg.det(A)) > 1e-12
    if not ok.any():
        return _no_owned()
    P, A, u4, w4, a4, c4 = P[ok], A[ok], u4[ok], w4[ok], a4[ok], four(c)[ok]
    item4 = four(item)[ok]
    x = np.linalg.solve(A, -P[:, :, None])[:, :2, 0]
    # The gradient of the end curve X^T (c^2 I - a a^T) X, X = M (R1, r1, 1):
    # 2 M[:, :2]^T (c^2 X - a (a.X)).
    X = P - x[:, :1] * u4 + x[:, 1:] * w4
    EX = c4[:, None] ** 2 * X - a4 * _rowdot(a4, X)[:, None]
    grad = 2 * np.stack([-_rowdot(u4, EX), _rowdot(w4, EX)], axis=1)
    norm = np.hypot(grad[:, 0], grad[:, 1])
    good = norm > 0
    return x[good], grad[good] / norm[good, None], item4[good]


def _rowdot(x: Array, y: Array) -> Array:
    return np.einsum("ij,ij->i", x, y)


def _rowcross(x: Array, y: Array) -> Array:
    return np.stack(
        [
            x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1],
            x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2],
            x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0],
        ],
        axis=1,
    )


def length_pinches(items: Sequence[tuple[LegPose, float]]) -> Owned:
    """Pinch points of the minimum-length curves (see :func:`cos_pinches`), per item.

    The foot of the perpendicular reaches an end where ``X.d = 0`` there, a
    line of designs; on it the end curve ``|X| = length`` touches the
    foot-point curve, at the (at most two) designs of that line where
    ``|X| = length``.  The separator runs across the end curve, as in
    :func:`cos_pinches`.
    """
    if not items:
        return _no_owned()
    lps = [lp for lp, _ in items]
    starts, disp, eo = _edge_rows(lps)
    u = np.array([lp.u for lp in lps])[eo]
    w = np.array([lp.w for lp in lps])[eo]
    L = np.array([length for _, length in items], dtype=float)[eo]
    ud, wd = _rowdot(disp, u), _rowdot(disp, w)
    norm = np.hypot(ud, wd)
    keep = norm * norm > 0  # not where it squares to zero (a sub-normal edge)
    if not keep.any():
        return _no_owned()
    starts, disp, ud, wd, norm, u, w, L = (x[keep] for x in (starts, disp, ud, wd, norm, u, w, L))
    eo = eo[keep]
    two = lambda x: np.concatenate([x, x])  # noqa: E731
    P = np.concatenate([starts, starts + disp])
    d, u, w, L, eo = two(disp), two(u), two(w), two(L), two(eo)
    ud, wd, norm = two(ud), two(wd), two(norm)
    t = np.stack([wd, ud], axis=1) / norm[:, None]  # along X.d = 0
    # X(x) = P - R1 u + r1 w; X.d = P.d - R1 (u.d) + r1 (w.d) = 0 at x0 + s t.
    x0 = (_rowdot(P, d) / norm**2)[:, None] * np.stack([ud, -wd], axis=1)
    X0 = P - x0[:, :1] * u + x0[:, 1:] * w
    Xt = -t[:, :1] * u + t[:, 1:] * w
    # |X0 + s Xt|^2 = length^2
    qa = _rowdot(Xt, Xt)
    qb = _rowdot(X0, Xt)
    qc = _rowdot(X0, X0) - L**2
    disc = qb * qb - qa * qc
    ok = (qa > 0) & (disc >= 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    qa = np.where(ok, qa, 1.0)
    points = np.concatenate(
        [x0 + ((-qb + root) / qa)[:, None] * t, x0 + ((-qb - root) / qa)[:, None] * t]
    )
    ok2 = two(ok)
    points, P2, u2, w2, owner = points[ok2], two(P)[ok2], two(u)[ok2], two(w)[ok2], two(eo)[ok2]
    # The gradient of |X|^2 - length^2: 2 (-u.X, w.X).
    X = P2 - points[:, :1] * u2 + points[:, 1:] * w2
    grad = np.stack([-_rowdot(X, u2), _rowdot(X, w2)], axis=1)
    norm = np.hypot(grad[:, 0], grad[:, 1])
    good = norm > 0
    return points[good], grad[good] / norm[good, None], owner[good]


def _face_lines(lp: LegPose, offset: float) -> list[Carrier]:
    """Designs with ``A'`` on a face plane of the box moved out by ``offset``."""
    out = []
    for j in range(3):
        if lp.u[j] == 0 and lp.w[j] == 0:
            continue
        span = Span.face(lp, ((j + 1) % 3, (j + 2) % 3))
        for value in (lp.piece.start[j] - offset, lp.piece.end[j] + offset):
            out.append(Carrier(linear_conic(lp.u[j], -lp.w[j], -value), span))
    return out


def face_planes(lp: LegPose) -> list[Carrier]:
    """Designs with ``A'`` on the plane of a face of the box: lines, anywhere.

    Where the leg vector passes through zero (``A'`` inside the box) the
    direction of ``AB`` takes every value; a worst cosine may jump there.
    """
    return [Carrier(Q) for Q, _ in _face_lines(lp, 0.0)]


def face_pinches(items: Sequence[tuple[LegPose, float]]) -> Owned:
    """Where a face plane moved out by the length touches an edge's cylinder (boxes).

    That is where ``A'`` is on the moved plane and its projection on the face
    reaches the face's border, ``A'_k = lo_k`` or ``hi_k``: two lines of
    designs, which cross at one point.  The separator runs across the face
    line, which is tangent to the cylinder's curve there.
    """
    rows = []  # item, face line (alpha, beta, value), border line (alpha, beta, bound)
    for i, (lp, length) in enumerate(items):
        if lp.piece.kind != "box":
            continue
        lo, hi, u, w = lp.piece.start, lp.piece.end, lp.u, lp.w
        for j in range(3):
            for value in (lo[j] - length, hi[j] + length):
                for k in ((j + 1) % 3, (j + 2) % 3):
                    for bound in (lo[k], hi[k]):
                        rows.append((i, u[j], -w[j], value, u[k], -w[k], bound))
    if not rows:
        return _no_owned()
    item, a0, b0, v0, a1, b1, v1 = np.array(rows).T
    size = np.hypot(a0, b0)
    det = a0 * b1 - b0 * a1
    # No crossing where the face line runs along the border line.
    ok = (size > 0) & (np.abs(det) > 1e-12 * size * np.hypot(a1, b1))
    if not ok.any():
        return _no_owned()
    item, a0, b0, v0, a1, b1, v1, size, det = (
        x[ok] for x in (item, a0, b0, v0, a1, b1, v1, size, det)
    )
    points = np.stack([(v0 * b1 - b0 * v1) / det, (a0 * v1 - v0 * a1) / det], axis=1)
    return points, np.stack([a0, b0], axis=1) / size[:, None], item.astype(np.intp)


def length_carriers(items: Sequence[tuple[LegPose, float, bool]]) -> list[list[Carrier]]:
    """Curves bounding ``|AB| = length``, per (leg pose, length, minimum) item.

    Ends (corners of a box) always; for a minimum also each edge's foot-point
    conic ``|X0 x d|^2 = length^2 |d|^2`` and, for a box, the face planes
    moved out by ``length``.
    """
    n = len(items)
    if not n:
        return []
    lps, U, W, M, po = _end_matrices(items)
    lengths = np.array([length for _, length, _ in items], dtype=float)
    L2 = lengths**2
    e33 = np.outer(E3, E3)
    eye = np.broadcast_to(np.eye(3), (1, 3, 3))
    ends = _row_forms(M, np.broadcast_to(eye, M.shape)) - L2[po, None, None] * e33
    out = [[Carrier(Q) for Q in group] for group in _split(ends, po, n)]
    low = [k for k, (_, _, minimum) in enumerate(items) if minimum]
    if not low:
        return out
    sub = [lps[k] for k in low]
    starts, disp, eo = _edge_rows(sub)
    item = np.asarray(low)[eo]
    B = _cross_matrices(disp, _matrices(U[item], W[item], starts))
    feet = _row_forms(B, np.broadcast_to(eye, B.shape))
    feet -= (_rowdot(disp, disp) * L2[item])[:, None, None] * e33
    rows = span_rows(starts, disp, None, U[item], W[item])
    groups = zip(_split(feet, eo, len(low)), _split(rows, eo, len(low)), strict=True)
    for k, (Qs, R) in zip(low, groups, strict=True):
        out[k] += [Carrier(Q, Span(R[e : e + 1])) for e, Q in enumerate(Qs)]
        if lps[k].piece.kind == "box":
            out[k] += _face_lines(lps[k], float(lengths[k]))
    return out


def cos_extremes(lp: LegPose, a: Array, R1: Array, r1: Array) -> tuple[Array, Any, Array, Any]:
    """Extremes of ``AB.a / |AB|`` over the piece at design points.

    Returns ``gmax, where_max, gmin, where_min``; *where* is lambda (N,) on a
    segment, the point of the box (N, 3) on a box.
    """
    Ap = lp.origin(R1, r1)
    if lp.piece.kind == "segment":
        return segment_cos_extremes(lp.piece.start - Ap, lp.piece.displacement, a)
    return box_cos_extremes(Ap, lp.piece.start, lp.piece.end, a)


@dataclass(frozen=True, eq=False)
class _CosPlan:
    """A leg's edges and directions over the whole workspace, stacked once."""

    u: Array
    starts: Array  #: (E, 1, 1, 3) every edge of every piece (a segment is its own)
    disp: Array  #: (E, 1, 1, 3)
    w: Array  #: (E, 1, 1, 3) the platform direction on the edge's piece
    axis: Array  #: (E, k, 1, 3)
    boxes: tuple[tuple[LegPose, Array], ...]  #: box poses and their (k, 3) directions


_PLANS: weakref.WeakKeyDictionary[Problem, dict[object, _CosPlan]] = weakref.WeakKeyDictionary()


def _cos_plan(problem: Problem, leg: int, axes: Callable[[Piece], Array]) -> _CosPlan:
    lps = leg_poses(problem, leg)
    A = [np.atleast_2d(axes(lp.piece)) for lp in lps]
    edges = [lp.piece.edge_arrays() for lp in lps]
    count = [len(e[0]) for e in edges]
    W = np.repeat(np.array([lp.w for lp in lps]), count, axis=0)
    return _CosPlan(
        u=lps[0].u,
        starts=np.concatenate([e[0] for e in edges])[:, None, None, :],
        disp=np.concatenate([e[1] for e in edges])[:, None, None, :],
        w=W[:, None, None, :],
        axis=np.repeat(np.array(A), count, axis=0)[:, :, None, :],
        boxes=tuple((lp, a) for lp, a in zip(lps, A, strict=True) if lp.piece.kind == "box"),
    )


def workspace_cos_range(
    problem: Problem,
    leg: int,
    axes: Callable[[Piece], Array],
    R1: Array,
    r1: Array,
    key: object = None,
) -> tuple[Array, Array]:
    """Max and min of ``AB.a / |AB|`` over the whole workspace, per direction.

    ``axes(piece)`` gives the (k, 3) unit directions on that piece.  Every
    edge of every piece and every direction go in one vectorised call (the
    hot path of face classification); inside a box's faces ``g`` is critical
    only where ``P - A'`` is parallel to ``+-a``, which the ray tests add.
    With a ``key`` (the same axes each time), the stacked edges are kept
    with the problem.  Returns ``gmax, gmin`` of shape (k, N).
    """
    plans = _PLANS.setdefault(problem, {}) if key is not None else {}
    plan = plans.get((leg, key))
    if plan is None:
        plan = plans[(leg, key)] = _cos_plan(problem, leg, axes)
    edges, k = plan.starts.shape[0], plan.axis.shape[1]
    if edges * k * len(R1) <= _CHUNK:
        # Shapes (edge, direction, point, 3).
        X0 = plan.starts - (R1[:, None] * plan.u - r1[:, None] * plan.w)
        hi, lo = segment_cos_range(X0, plan.disp, plan.axis)
        gmax, gmin = hi.max(axis=0), lo.min(axis=0)
    else:
        # Many edges or points: blocks of at most _CHUNK (edge, direction, point)
        # triples, so memory does not grow with their product.
        gmax = np.full((k, len(R1)), -np.inf)
        gmin = np.full((k, len(R1)), np.inf)
        step_n = max(1, min(len(R1), _CHUNK // max(1, k)))
        step_e = max(1, _CHUNK // (k * step_n))
        for n0 in range(0, len(R1), step_n):
            n1 = n0 + step_n
            A = R1[n0:n1, None] * plan.u
            for e0 in range(0, edges, step_e):
                e1 = e0 + step_e
                X0 = plan.starts[e0:e1] - (A - r1[n0:n1, None] * plan.w[e0:e1])
                hi, lo = segment_cos_range(X0, plan.disp[e0:e1], plan.axis[e0:e1])
                gmax[:, n0:n1] = np.maximum(gmax[:, n0:n1], hi.max(axis=0))
                gmin[:, n0:n1] = np.minimum(gmin[:, n0:n1], lo.min(axis=0))
    for lp, a in plan.boxes:
        Ap = lp.origin(R1, r1)
        box = lp.piece.start, lp.piece.end
        for j in range(len(a)):
            up, down = rays_meet_box(Ap, a[j], *box)
            gmax[j] = np.where(up, 1.0, gmax[j])
            gmin[j] = np.where(down, -1.0, gmin[j])
    return gmax, gmin


def length_extremes(lp: LegPose, R1: Array, r1: Array) -> tuple[Array, Any, Array, Any]:
    """``lmin, where_min, lmax, where_max`` of ``|AB|`` over the piece."""
    Ap = lp.origin(R1, r1)
    if lp.piece.kind == "segment":
        return segment_length_extremes(lp.piece.start - Ap, lp.piece.displacement)
    return box_length_extremes(Ap, lp.piece.start, lp.piece.end)


def as_points(R1: Array | float, r1: Array | float) -> tuple[Array, Array]:
    """Design coordinates as two float arrays of the same shape (N,)."""
    R1a, r1a = np.broadcast_arrays(
        np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(np.asarray(r1, float))
    )
    return R1a, r1a


def kind_of(constraint: object) -> ModuleType:
    """The module implementing a constraint's kind."""
    from . import KINDS

    return KINDS[type(constraint)]
