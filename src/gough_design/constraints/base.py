"""What every constraint kind provides, and the pieces they share.

A kind is a module with three functions, registered in :data:`KINDS`:

``carriers(constraint, problem, leg) -> list of Carrier``
    Curves of the design plane (3x3 conics) that contain the boundary of the
    kind's correct region for that leg over the whole workspace, each with
    the :class:`Span` of designs where it can carry that boundary (``None``:
    anywhere).  Extra curves are harmless (they only split faces); a missing
    one is a bug.
``pinches(constraint, problem, leg) -> (points, directions)``
    Pinch points: where two carriers touch and the verdict changes across a
    third curve through the point, with that curve's direction there (see
    :func:`cos_pinches`).
``feasible(constraint, problem, leg, R1, r1) -> bool array``
    The exact pointwise verdict at design points (closed-form worst case).
``report(constraint, problem, R1, r1) -> dict``
    The contract's ``check`` record at one design, ``R1[leg]``, ``r1[leg]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import Any, NamedTuple

import math

import numpy as np
from numpy.typing import NDArray

from ..kinematics import (
    box_cos_extremes,
    box_cos_range,
    box_length_extremes,
    segment_cos_extremes,
    segment_cos_range,
    segment_length_extremes,
)
from ..problem import Problem
from ..workspace import Piece, pieces

__all__ = [
    "Carrier",
    "LegPose",
    "Span",
    "cos_carriers",
    "length_carriers",
    "leg_poses",
    "linear_conic",
]

Array = NDArray[np.float64]

E3 = np.array([0.0, 0.0, 1.0])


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


def leg_poses(problem: Problem, leg: int) -> Iterator[LegPose]:
    """The leg in every piece of the workspace."""
    u = problem.robot.base_dirs[leg]
    v = problem.robot.platform_dirs[leg]
    for piece in pieces(problem):
        yield LegPose(leg, piece, u, piece.rotation @ v)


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
    def edge(cls, lp: LegPose, start: Array, disp: Array, a: Array | None = None) -> Span:
        """lambda of the critical point of ``AB.a / |AB|`` (``a`` given) or of the foot."""
        crit = 0.0 if a is None else 1.0
        axis = np.zeros(3) if a is None else a
        return cls(np.concatenate([[crit], start, disp, axis, lp.u, lp.w])[None])

    @classmethod
    def face(cls, lp: LegPose, axes: tuple[int, int]) -> Span:
        """The feet of ``A'`` on the box's edge directions ``axes`` (a face's other two)."""
        lo, hi = lp.piece.start, lp.piece.end
        rows = []
        for k in axes:
            e = np.zeros(3)
            e[k] = 1.0
            rows.append(cls.edge(lp, lo[k] * e, (hi[k] - lo[k]) * e).rows[0])
        return cls(np.array(rows))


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
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(rows[:, 0] > 0, -c0 / c1, -x0d / dd)
    return np.asarray(np.where(np.isfinite(lam), lam, 0.5), dtype=float)


class Carrier(NamedTuple):
    """A curve that may carry a boundary, and where (see :class:`Span`)."""

    Q: Array
    span: Span | None = None


def _leg_matrices(lp: LegPose, P: Array) -> Array:
    """``M = [-u | w | P]`` for many points P (k, 3): shape (k, 3, 3)."""
    M = np.empty((len(P), 3, 3))
    M[:, :, 0] = -lp.u
    M[:, :, 1] = lp.w
    M[:, :, 2] = P
    return M


def _forms(M: Array, S: Array) -> list[Array]:
    """The conics ``M_k^T S M_k``, symmetrised."""
    Q = np.einsum("kji,jl,klm->kim", M, S, M)
    return list(0.5 * (Q + Q.transpose(0, 2, 1)))


def _edges(lp: LegPose) -> tuple[Array, Array]:
    """Starts and displacements of the piece's edges of non-zero length."""
    starts, disp = lp.piece.edge_arrays()
    keep = np.any(disp != 0, axis=1)
    return starts[keep], disp[keep]


def _normals(lp: LegPose) -> Array:
    """``B`` with ``N = X0 x d = B x`` for each edge of non-zero length: (e, 3, 3)."""
    starts, disp = _edges(lp)
    M = _leg_matrices(lp, starts)
    # -[d]_x M: minus d crossed with each column of M.
    d = disp[:, :, None]
    return -np.stack(
        [
            d[:, 1] * M[:, 2] - d[:, 2] * M[:, 1],
            d[:, 2] * M[:, 0] - d[:, 0] * M[:, 2],
            d[:, 0] * M[:, 1] - d[:, 1] * M[:, 0],
        ],
        axis=1,
    )


def cos_carriers(
    lp: LegPose, a: Array, c: float | Array, *, interior: bool = True
) -> list[Carrier]:
    """Curves bounding ``|AB.a| / |AB| <= c`` (a unit, 0 <= c < 1) on a piece.

    ``a`` may be several directions (k, 3) with levels ``c`` (k,): the leg
    matrices of the piece are then built once for all of them.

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
    M = _leg_matrices(lp, lp.piece.corners())
    B = _normals(lp)
    starts, disp = _edges(lp)
    out: list[Carrier] = []
    for ak, ck in zip(np.atleast_2d(a), np.atleast_1d(np.asarray(c, float)), strict=True):
        aa = np.outer(ak, ak)
        if ck == 0:
            # AB.a = 0 is a line: ell . x = 0 with ell = M^T a.
            out += [Carrier(linear_conic(*ell)) for ell in np.einsum("kji,j->ki", M, ak)]
        else:
            out += [Carrier(Q) for Q in _forms(M, ck * ck * np.eye(3) - aa)]
        if interior:
            Qs = _forms(B, (1 - ck * ck) * np.eye(3) - aa)
            out += [
                Carrier(Q, Span.edge(lp, s0, d, ak)) for Q, s0, d in zip(Qs, starts, disp, strict=True)
            ]
    return out


Pinches = tuple[Array, Array]  #: pinch points (k, 2) and separator directions (k, 2)


def _no_pinches() -> Pinches:
    return np.zeros((0, 2)), np.zeros((0, 2))


def join_pinches(parts: list[Pinches]) -> Pinches:
    """Concatenate pinch points of several pieces."""
    if not parts:
        return _no_pinches()
    return np.concatenate([p for p, _ in parts]), np.concatenate([t for _, t in parts])


def cos_pinches(items: list[tuple[LegPose, Array, float]]) -> Pinches:
    """Pinch points of :func:`cos_carriers` for (leg pose, unit axis, level) items.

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
    rows = [(lp, a, c) for lp, a, c in items if c > 0]
    if not rows:
        return _no_pinches()
    edges = [lp.piece.edge_arrays() for lp, _, _ in rows]
    count = np.array([len(e[0]) for e in edges])
    starts = np.concatenate([e[0] for e in edges])
    disp = np.concatenate([e[1] for e in edges])
    a = np.repeat(np.stack([r[1] for r in rows]), count, axis=0)
    c = np.repeat(np.array([r[2] for r in rows]), count)
    u = np.repeat(np.stack([r[0].u for r in rows]), count, axis=0)
    w = np.repeat(np.stack([r[0].w for r in rows]), count, axis=0)
    length = np.sqrt(_rowdot(disp, disp))
    keep = length > 0
    dh = disp[keep] / length[keep, None]
    k = _rowdot(dh, a[keep])
    keep[keep] = np.abs(k) < 1 - 1e-12
    starts, disp, a, c, u, w = (x[keep] for x in (starts, disp, a, c, u, w))
    dh = disp / np.sqrt(_rowdot(disp, disp))[:, None]
    k = _rowdot(dh, a)
    det = 1 - k * k
    alpha = (c - k * k / c) / det
    beta = (k / c - k * c) / det
    v = alpha[:, None] * a + beta[:, None] * dh
    gamma2 = 1 - _rowdot(v, v)
    keep = gamma2 >= 0
    if not keep.any():
        return _no_pinches()
    starts, disp, a, c, u, w, dh, k, v, gamma2 = (
        x[keep] for x in (starts, disp, a, c, u, w, dh, k, v, gamma2)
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
        return _no_pinches()
    P, A, u4, w4, a4, c4 = P[ok], A[ok], u4[ok], w4[ok], a4[ok], four(c)[ok]
    x = np.linalg.solve(A, -P[:, :, None])[:, :2, 0]
    # The gradient of the end curve X^T (c^2 I - a a^T) X, X = M (R1, r1, 1):
    # 2 M[:, :2]^T (c^2 X - a (a.X)).
    X = P - x[:, :1] * u4 + x[:, 1:] * w4
    EX = c4[:, None] ** 2 * X - a4 * _rowdot(a4, X)[:, None]
    grad = 2 * np.stack([-_rowdot(u4, EX), _rowdot(w4, EX)], axis=1)
    norm = np.hypot(grad[:, 0], grad[:, 1])
    good = norm > 0
    return x[good], grad[good] / norm[good, None]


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


def length_pinches(lp: LegPose, length: float) -> Pinches:
    """Pinch points of the minimum-length curves (see :func:`cos_pinches`).

    The foot of the perpendicular reaches an end where ``X.d = 0`` there, a
    line of designs; on it the end curve ``|X| = length`` touches the
    foot-point curve, at the (at most two) designs of that line where
    ``|X| = length``.  The separator runs across the end curve, as in
    :func:`cos_pinches`.
    """
    starts, disp = lp.piece.edge_arrays()
    ud, wd = disp @ lp.u, disp @ lp.w
    norm = np.hypot(ud, wd)
    keep = norm > 0
    if not keep.any():
        return _no_pinches()
    starts, disp, ud, wd, norm = (x[keep] for x in (starts, disp, ud, wd, norm))
    P = np.concatenate([starts, starts + disp])
    d = np.tile(disp, (2, 1))
    ud, wd, norm = np.tile(ud, 2), np.tile(wd, 2), np.tile(norm, 2)
    t = np.stack([wd, ud], axis=1) / norm[:, None]  # along X.d = 0
    # X(x) = P - R1 u + r1 w; X.d = P.d - R1 (u.d) + r1 (w.d) = 0 at x0 + s t.
    x0 = (np.einsum("ij,ij->i", P, d) / norm**2)[:, None] * np.stack([ud, -wd], axis=1)
    X0 = P - x0[:, :1] * lp.u + x0[:, 1:] * lp.w
    Xt = -t[:, :1] * lp.u + t[:, 1:] * lp.w
    # |X0 + s Xt|^2 = length^2
    qa = np.einsum("ij,ij->i", Xt, Xt)
    qb = np.einsum("ij,ij->i", X0, Xt)
    qc = np.einsum("ij,ij->i", X0, X0) - length**2
    disc = qb * qb - qa * qc
    ok = (qa > 0) & (disc >= 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    qa = np.where(ok, qa, 1.0)
    points = np.concatenate(
        [x0 + ((-qb + root) / qa)[:, None] * t, x0 + ((-qb - root) / qa)[:, None] * t]
    )
    ok2 = np.tile(ok, 2)
    points, P2 = points[ok2], np.tile(P, (2, 1))[ok2]
    # The gradient of |X|^2 - length^2: 2 (-u.X, w.X).
    X = P2 - points[:, :1] * lp.u + points[:, 1:] * lp.w
    grad = np.stack([-(X @ lp.u), X @ lp.w], axis=1)
    norm = np.hypot(grad[:, 0], grad[:, 1])
    good = norm > 0
    return points[good], grad[good] / norm[good, None]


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


def face_pinches(lp: LegPose, length: float) -> Pinches:
    """Where a face plane moved out by ``length`` touches an edge's cylinder (box only).

    That is where ``A'`` is on the moved plane and its projection on the face
    reaches the face's border, ``A'_k = lo_k`` or ``hi_k``: two lines of
    designs, which cross at one point.  The separator runs across the face
    line, which is tangent to the cylinder's curve there.
    """
    if lp.piece.kind != "box":
        return _no_pinches()
    lo, hi, u, w = lp.piece.start, lp.piece.end, lp.u, lp.w
    points, dirs = [], []
    for j in range(3):
        normal = np.array([u[j], -w[j]])
        size = math.hypot(*normal)
        if size == 0:
            continue
        for value in (lo[j] - length, hi[j] + length):
            for k in range(3):
                if k == j:
                    continue
                A = np.array([normal, [u[k], -w[k]]])
                det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
                if not abs(det) > 1e-12 * size * math.hypot(u[k], w[k]):
                    continue  # the face line runs along the border line: no crossing
                for bound in (lo[k], hi[k]):
                    points.append(np.linalg.solve(A, [value, bound]))
                    dirs.append(normal / size)
    if not points:
        return _no_pinches()
    return np.array(points), np.array(dirs)


def length_carriers(lp: LegPose, length: float, *, minimum: bool) -> list[Carrier]:
    """Curves bounding ``|AB| = length`` on a piece.

    Ends (corners of a box) always; for a minimum also each edge's foot-point
    conic ``|X0 x d|^2 = length^2 |d|^2`` and, for a box, the face planes
    moved out by ``length``.
    """
    L2 = length * length * np.outer(E3, E3)
    out = [Carrier(Q - L2) for Q in _forms(_leg_matrices(lp, lp.piece.corners()), np.eye(3))]
    if minimum:
        starts, disp = _edges(lp)
        sq = np.einsum("ij,ij->i", disp, disp)
        Qs = _forms(_normals(lp), np.eye(3))
        out += [
            Carrier(Q - d2 * L2, Span.edge(lp, s0, d))
            for Q, d2, s0, d in zip(Qs, sq, starts, disp, strict=True)
        ]
        if lp.piece.kind == "box":
            out += _face_lines(lp, length)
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


def workspace_cos_range(
    problem: Problem,
    leg: int,
    axes: Callable[[Piece], Array],
    R1: Array,
    r1: Array,
) -> tuple[Array, Array]:
    """Max and min of ``AB.a / |AB|`` over the whole workspace, per direction.

    ``axes(piece)`` gives the (k, 3) unit directions on that piece.  All
    segments are done in one vectorised call per direction (the hot path of
    face classification).  Returns ``gmax, gmin`` of shape (k, N).
    """
    lps = list(leg_poses(problem, leg))
    k = len(axes(lps[0].piece))
    gmax = np.full((k, R1.size), -np.inf)
    gmin = np.full((k, R1.size), np.inf)
    segs = [lp for lp in lps if lp.piece.kind == "segment"]
    if segs:
        W = np.stack([lp.w for lp in segs])[:, None, :]
        X0 = np.stack([lp.piece.start for lp in segs])[:, None, :] - (
            R1[None, :, None] * lps[0].u - r1[None, :, None] * W
        )
        D = np.stack([lp.piece.displacement for lp in segs])[:, None, :]
        A = np.stack([axes(lp.piece) for lp in segs])
        for j in range(k):
            hi, lo = segment_cos_range(X0, D, A[:, None, j, :])
            gmax[j] = np.maximum(gmax[j], hi.max(axis=0))
            gmin[j] = np.minimum(gmin[j], lo.min(axis=0))
    for lp in lps:
        if lp.piece.kind == "box":
            Ap = lp.origin(R1, r1)
            for j, a in enumerate(axes(lp.piece)):
                hi, lo = box_cos_range(Ap, lp.piece.start, lp.piece.end, a)
                gmax[j] = np.maximum(gmax[j], hi)
                gmin[j] = np.minimum(gmin[j], lo)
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
