"""The smallest leg clearance over a piece of poses, exactly: two convex programs.

At a fixed orientation the platform's position enters the difference of two points
of the legs once, times ``s - t`` (docs/derivation.md section 13, "The clearance
over a piece, exactly"):

    X_i - X_j = (1 - s) A_i + s B_i(P) - (1 - t) A_j - t B_j(P),

and over ``s >= t`` with ``P`` in a cell of poses (a sub-segment, a sub-box) the set
of these vectors is the convex hull of the pose-free ``A_i - A_j``, ``B_i - B_j``
and ``B_i(P_c) - A_j`` at the cell's corners ``P_c`` (``s = 1``, ``t = 0``);
over ``s <= t`` alike with ``A_i - B_j(P_c)``.  So the squared clearance of a
pair over the cell is the squared distance from the origin to the nearer of two
convex hulls of 4 points (a segment's cell) or 10 (a box's), with no branch and
bound: the minimiser lies in the relative interior of the hull of an affinely
independent subset of the points (Caratheodory within the face it lies on), so
the least-squares point of every subset of at most four points, kept where its
barycentric weights are non-negative, finds it.

The value returned is reached (a feasible point's, computed from its weights);
the lower bound is the dual one: with ``n`` the vector to the best point of a hull,
every point of the hull has ``n . v >= min_k n . V_k`` (a linear function's minimum
over a hull is at a point), so ``|v| >= min_k n . V_k / |n|`` and the squared
distance is at least its square where positive (the dot products lowered by a
rounding margin of ``32 eps max_k |V_k|``).  At
the true minimiser the two agree (the hull lies beyond its supporting plane).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from numpy.typing import NDArray

from .._types import Array, Ints

__all__ = [
    "Exact",
    "hull_distances",
    "hull_sides",
    "hull_vertices",
    "piece_clearance",
    "side_distances",
]

#: Items one chunk holds at most (segments; boxes a tenth: 700 subsets an item).
CHUNK = 1 << 14
#: The cube's corners (a box's cell), as pose parameters in [0, 1]^3.
CUBE = np.array([[(c >> k) & 1 for k in range(3)] for c in range(8)], float)


@dataclass(frozen=True)
class _Table:
    """The subsets of the points (rows of indices, by size) and the hulls."""

    by_size: tuple[Ints, ...]  #: (S_m, m) for m = 1..4
    hulls: tuple[Ints, Ints]  #: the points of the hull s >= t, of s <= t


def _table(corners: int, faces: bool) -> _Table:
    """Points: 0 ``A_i - A_j``, 1 ``B_i - B_j``, then ``B_i(P_c) - A_j`` for the
    ``corners`` corners, then ``A_i - B_j(P_c)``.

    ``faces``: only the subsets whose corners lie on one face of the cell (a box's),
    and the origin's tetrahedra left out.  A face of the hull of ``A_i - A_j``,
    ``B_i - B_j`` and a box meets the box in a face of the box (a supporting
    plane's), so a minimiser away from the origin lies in the hull of such a subset;
    the origin inside the hull shows as a dual bound of zero
    (:func:`piece_clearance` then takes the whole table)."""
    plus = [0, 1, *range(2, 2 + corners)]
    minus = [0, 1, *range(2 + corners, 2 + 2 * corners)]
    out = []
    for m in range(1, 5):
        subsets = set(combinations(plus, m)) | set(combinations(minus, m))
        if faces:
            subsets = {c for c in subsets if _on_a_face(c, corners) and m < 4 or _axis(c)}
        out.append(np.array(sorted(subsets), np.int64).reshape(-1, m))
    return _Table(tuple(out), (np.array(plus), np.array(minus)))


def _axis(subset: tuple[int, ...]) -> bool:
    return all(k < 2 for k in subset)


def _on_a_face(subset: tuple[int, ...], corners: int) -> bool:
    """Whether the corners of ``subset`` (at most three) lie on one face of the cube."""
    cs = [(k - 2) % corners for k in subset if k >= 2]
    if len(cs) > 3:
        return False
    if len(cs) <= 1:
        return True
    pts = CUBE[cs]
    return bool(np.any(np.all(pts == pts[0], axis=0)))


_TABLES = {2: _table(2, False), 8: _table(8, False)}
_FACES = _table(8, True)


#: A subset's points are dependent where an edge's squared length or its Gram
#: determinant is below this share of the points' largest squared norm (times its
#: minors): 64 eps, above the few roundings of the Gram entries.
_DEPENDENT = 64 * float(np.finfo(float).eps)


@dataclass
class Exact:
    """Per item: the squared distance ``upper`` (reached), a lower bound, and the
    closest points: ``s``, ``t`` on the two axes and the pose parameter ``u`` (n, 3)."""

    upper: Array
    lower: Array
    s: Array
    t: Array
    u: Array


def hull_distances(V: Array, table: _Table) -> tuple[Array, Array, Array, Ints]:
    """The squared distance from the origin to the nearer of the two hulls of ``V``
    (n, K, 3): ``(value, lower, theta, side)``, the nearer hull's value reached, the
    smaller of the two dual bounds, the nearer hull's barycentric weights (n, K) and
    which hull (0: ``s >= t``, 1: ``s <= t``)."""
    best, low, theta = side_distances(V, table)
    rows = np.arange(len(V))
    side = np.argmin(best, axis=1)
    return best[rows, side], low.min(axis=1), theta[rows, side], side


def side_distances(V: Array, table: _Table) -> tuple[Array, Array, Array]:
    """Each hull's squared distance from the origin, reached (n, 2), its dual lower
    bound (n, 2) and the best point's barycentric weights (n, 2, K).

    The subsets' least-squares points are solved from the points' Gram matrix (the
    candidates' values there lose ``eps |V|^2`` to cancellation: they only choose);
    the value returned is the chosen point's, computed from its weights."""
    if table is _TABLES[2]:
        return _segment_sides(V)
    if table is _FACES:
        return _box_sides(V)
    return _gram_sides(V, table)


def _gram_sides(V: Array, table: _Table) -> tuple[Array, Array, Array]:
    """:func:`side_distances` from the points' Gram matrix, on every subset of ``table``."""
    n, K, _ = V.shape
    G = V @ V.transpose(0, 2, 1)  # (n, K, K)
    best = np.full((n, 2), np.inf)
    theta = np.zeros((n, 2, K))
    masks = np.zeros((2, K), bool)
    for h in (0, 1):
        masks[h, table.hulls[h]] = True
    rows = np.arange(n)
    for m, idx in enumerate(table.by_size, start=1):
        if not len(idx):
            continue
        w, val = _gram_weights(G, idx)  # (n, S, m), (n, S): inf where infeasible
        for h in (0, 1):
            inside = masks[h][idx].all(axis=1)  # the subsets of hull h
            if not inside.any():
                continue
            sub = np.flatnonzero(inside)
            k = np.argmin(val[:, sub], axis=1)
            vk = val[rows, sub[k]]
            take = vk < best[:, h]
            if take.any():
                r = rows[take]
                best[r, h] = vk[take]
                theta[r, h] = 0.0
                pick = sub[k[take]]
                for c in range(m):
                    theta[r, h, idx[pick, c]] = w[r, pick, c]
    # The value at the chosen weights, and the dual bound of each hull there.
    vstar = theta @ V  # (n, 2, 3)
    best = np.sum(vstar * vstar, axis=2)
    norm = np.sqrt(best)
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = np.where(norm[..., None] > 0, vstar / norm[..., None], 0.0)
    proj = unit @ V.transpose(0, 2, 1)  # (n, 2, K)
    proj = np.where(masks[None], proj, np.inf)
    # For any vector n != 0, |v| >= min_k n . V_k / |n| over the hull; the float dot
    # products and norm err by a few eps |V_k| (margin: 32 eps max_k |V_k|).
    size = np.sqrt(np.diagonal(G, axis1=1, axis2=2).max(axis=1))
    unit_norm = np.sqrt(np.sum(unit * unit, axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        reach = proj.min(axis=2) / unit_norm - 32 * np.finfo(float).eps * size[:, None]
    low = np.where(norm > 0, np.maximum(reach, 0.0) ** 2, 0.0)
    return best, low, theta


#: A whole segment's two hulls (:func:`hull_vertices`' order): ``s >= t`` and ``s <= t``.
_SEGMENT_HULLS = ((0, 1, 2, 3), (0, 1, 4, 5))
#: Each hull's points and edges, in the order of :func:`side_distances` (by size, then
#: sorted): the first of the smallest is chosen alike.  The closest points of two legs
#: are mostly a joint's (on the demo at the default tolerance 99.5% of the hulls' best
#: points are a point or on an edge); the rest are found by the Gram path.
_SEGMENT_SUBSETS = tuple(
    tuple(c for m in range(1, 3) for c in combinations(pts, m)) for pts in _SEGMENT_HULLS
)
#: The same with the triangles: the items the points and edges leave (a path whose
#: legs come closest away from the joints), before the Gram path.
_SEGMENT_FACES = tuple(
    tuple(c for m in range(1, 4) for c in combinations(pts, m)) for pts in _SEGMENT_HULLS
)


def _segment_sides(V: Array, faces: bool = False) -> tuple[Array, Array, Array]:
    """:func:`side_distances` on a whole segment's six points (n, 6, 3), by
    :func:`_coordinate_sides`: the points and edges (:data:`_SEGMENT_SUBSETS`;
    ``faces``: the triangles too, :data:`_SEGMENT_FACES`), the items they leave
    again with the triangles, then on every subset by the Gram path."""
    return _segment_coordinates(np.ascontiguousarray(V.transpose(1, 2, 0)), faces)


def _segment_coordinates(X: Array, faces: bool = False) -> tuple[Array, Array, Array]:
    """:func:`_segment_sides` of the points laid out one array per coordinate, ``X``
    (6, 3, n)."""
    best, low, theta, again = _coordinate_sides(
        X, _SEGMENT_HULLS, _SEGMENT_FACES if faces else _SEGMENT_SUBSETS
    )
    if len(again):
        V = X.transpose(2, 0, 1)[again]  # (m, 6, 3)
        got = _gram_sides(V, _TABLES[2]) if faces else _segment_sides(V, True)
        best[again], low[again], theta[again] = got
    return best, low, theta


#: A box's two hulls of :func:`hull_vertices`' 18 points, and each hull's points and
#: edges of :data:`_FACES` (the edges on a face of the cube of poses).
_BOX_HULLS = ((0, 1, *range(2, 10)), (0, 1, *range(10, 18)))
_BOX_SUBSETS = tuple(
    tuple(
        tuple(int(k) for k in c)
        for m in (0, 1)
        for c in _FACES.by_size[m]
        if all(int(k) in pts for k in c)
    )
    for pts in _BOX_HULLS
)


def _box_sides(V: Array) -> tuple[Array, Array, Array]:
    """:func:`side_distances` on a box's 18 points (n, 18, 3) with the faces' table
    :data:`_FACES`: the points and edges by :func:`_coordinate_sides` (on the demo and
    a box of poses, 98.6% of the hulls' best points), the items they leave by the Gram
    path on the faces' table (whose callers take every subset where the dual bound
    shows the origin may be inside a hull)."""
    best, low, theta, again = _coordinate_sides(
        np.ascontiguousarray(V.transpose(1, 2, 0)), _BOX_HULLS, _BOX_SUBSETS
    )
    if len(again):
        best[again], low[again], theta[again] = _gram_sides(V[again], _FACES)
    return best, low, theta


def _coordinate_sides(
    X: Array,
    hulls: tuple[tuple[int, ...], ...],
    subsets: tuple[tuple[tuple[int, ...], ...], ...],
) -> tuple[Array, Array, Array, Ints]:
    """:func:`side_distances` of the points ``X`` laid out one array per coordinate
    (K, 3, n) over each hull's ``subsets`` only (each hull's points first, then in the
    order of :func:`side_distances`: by size, then sorted; the first of the smallest
    is chosen alike): the same formulas on the Gram entries a hull needs (no
    gathers), the subsets the two hulls share solved once.  Also the items whose
    dual bound is not within ``1e-9`` of the value (or round-off) in a hull: those
    whose best point lies in no subset given (or the origin inside a hull, then the
    plane through the best point found does not separate the hull from the origin),
    for the caller to solve again.  Elsewhere the value is the minimum to that share.
    """
    K, _, n = X.shape
    gram: dict[tuple[int, int], Array] = {}

    def g(a: int, b: int) -> Array:
        key = (a, b) if a <= b else (b, a)
        out = gram.get(key)
        if out is None:
            xa, xb = X[key[0]], X[key[1]]
            out = xa[0] * xb[0] + xa[1] * xb[1] + xa[2] * xb[2]
            gram[key] = out
        return out

    solved: dict[tuple[int, ...], tuple[Array, list[Array]]] = {}
    best = np.empty((n, 2))
    low = np.empty((n, 2))
    theta = np.zeros((n, 2, K))
    eps = float(np.finfo(float).eps)
    big = g(0, 0)
    for k in range(1, K):
        big = np.maximum(big, g(k, k))
    size = np.sqrt(big)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for h, pts in enumerate(hulls):
            subs = subsets[h]
            for c in subs:
                if c not in solved:
                    solved[c] = _subset_weights(g, c)
            # The first subset of the smallest value (a point's is always finite).
            value = solved[subs[0]][0].copy()
            pick = np.zeros(n, np.int64)
            for q, c in enumerate(subs[1:], start=1):
                v = solved[c][0]
                lt = v < value
                np.copyto(value, v, where=lt)
                np.copyto(pick, q, where=lt)
            th = theta[:, h]
            for q, c in enumerate(subs):
                rows = np.flatnonzero(pick == q)
                if len(rows):
                    for p, wp in zip(c, solved[c][1], strict=True):
                        th[rows, p] = wp[rows]
            cols = [th[:, p] for p in pts]
            vs = [cols[0] * X[pts[0], d] for d in range(3)]
            for wp, p in zip(cols[1:], pts[1:], strict=True):
                for d in range(3):
                    vs[d] = vs[d] + wp * X[p, d]
            b2 = vs[0] * vs[0] + vs[1] * vs[1] + vs[2] * vs[2]
            norm = np.sqrt(b2)
            pos = norm > 0
            unit = [np.where(pos, x / norm, 0.0) for x in vs]
            proj = unit[0] * X[pts[0], 0] + unit[1] * X[pts[0], 1] + unit[2] * X[pts[0], 2]
            for p in pts[1:]:
                proj = np.minimum(proj, unit[0] * X[p, 0] + unit[1] * X[p, 1] + unit[2] * X[p, 2])
            unit_norm = np.sqrt(unit[0] * unit[0] + unit[1] * unit[1] + unit[2] * unit[2])
            reach = proj / unit_norm - 32 * eps * size
            best[:, h] = b2
            low[:, h] = np.where(pos, np.maximum(reach, 0.0) ** 2, 0.0)
    again = np.flatnonzero((low < best - 1e-9 * best - 1e-12 * big[:, None]).any(axis=1))
    return best, low, theta, again


def _subset_weights(
    g: Callable[[int, int], Array], c: tuple[int, ...]
) -> tuple[Array, list[Array]]:
    """:func:`_gram_weights` of one subset ``c`` of points, from their Gram entries
    ``g(a, b)`` (n,): the squared norm of the affine hull's point nearest the origin
    (``inf`` where a weight is negative or the points are dependent to rounding) and
    its barycentric weights, one array per point of ``c``."""
    m = len(c)
    Gaa = g(c[0], c[0])
    if m == 1:
        return Gaa, [np.ones_like(Gaa)]
    if m == 2:
        Gab, Gbb = g(c[0], c[1]), g(c[1], c[1])
        ee = Gbb - 2 * Gab + Gaa
        f = Gaa - Gab
        t = f / ee
        val = Gaa - t * f
        ok = (ee > _DEPENDENT * np.maximum(Gaa, Gbb)) & (t >= 0) & (t <= 1)
        return np.where(ok, val, np.inf), [1 - t, t]
    g0 = [g(c[0], c[p]) for p in range(m)]
    E = [[g(c[p], c[q]) - g0[p] - g0[q] + Gaa for q in range(1, m)] for p in range(1, m)]
    f_ = [Gaa - g0[p] for p in range(1, m)]
    if m == 3:
        a_, b_, d_ = E[0][0], E[0][1], E[1][1]
        det = a_ * d_ - b_ * b_
        cs = [(f_[0] * d_ - f_[1] * b_) / det, (f_[1] * a_ - f_[0] * b_) / det]
        minors = a_ + d_
    else:
        a_, b_, c_ = E[0][0], E[0][1], E[0][2]
        d_, e_, f2 = E[1][1], E[1][2], E[2][2]
        adj = [
            [d_ * f2 - e_ * e_, c_ * e_ - b_ * f2, b_ * e_ - c_ * d_],
            [c_ * e_ - b_ * f2, a_ * f2 - c_ * c_, b_ * c_ - a_ * e_],
            [b_ * e_ - c_ * d_, b_ * c_ - a_ * e_, a_ * d_ - b_ * b_],
        ]
        det = a_ * adj[0][0] + b_ * adj[0][1] + c_ * adj[0][2]
        cs = [(adj[r][0] * f_[0] + adj[r][1] * f_[1] + adj[r][2] * f_[2]) / det for r in range(3)]
        minors = np.abs(adj[0][0]) + np.abs(adj[1][1]) + np.abs(adj[2][2])
    total = cs[0]
    for x in cs[1:]:
        total = total + x
    w: list[Array] = [1 - total, *cs]
    noise = _DEPENDENT * np.maximum.reduce([g(p, p) for p in c])
    ok = det > noise * minors
    for x in w:
        ok &= x >= 0
    for p in range(m - 1):
        ok &= E[p][p] > noise
    if m == 4:
        return np.where(ok, 0.0, np.inf), w  # the origin itself, inside the tetrahedron
    drop = cs[0] * f_[0]
    for x, fk in zip(cs[1:], f_[1:], strict=True):
        drop = drop + x * fk
    val = Gaa - drop
    return np.where(ok, np.maximum(val, 0.0), np.inf), w


def _gram_weights(G: Array, idx: Ints) -> tuple[Array, Array]:
    """For each subset ``idx`` (S, m) of the points of Gram matrix ``G`` (n, K, K): the
    barycentric weights (n, S, m) of the point of its affine hull nearest the origin
    and its squared norm (n, S), ``inf`` where a weight is negative or the points are
    affinely dependent (a lower subset then holds the minimiser)."""
    n = len(G)
    S, m = idx.shape
    if m == 1:
        a = idx[:, 0]
        return np.ones((n, S, 1)), G[:, a, a]

    def g(p: int, q: int) -> Array:
        out: Array = G[:, idx[:, p], idx[:, q]]
        return out

    Gaa = g(0, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        if m == 2:
            Gab, Gbb = g(0, 1), g(1, 1)
            ee = Gbb - 2 * Gab + Gaa
            f = Gaa - Gab
            c = f / ee
            w = np.stack([1 - c, c], axis=-1)
            val = Gaa - c * f
            ok = (ee > _DEPENDENT * np.maximum(Gaa, Gbb)) & (c >= 0) & (c <= 1)
            return w, np.where(ok, val, np.inf)
        # Edges from the first point: E^T E c = f, f_k = -p0 . e_k.
        E = [[g(p, q) - g(0, p) - g(0, q) + Gaa for q in range(1, m)] for p in range(1, m)]
        f_ = [Gaa - g(0, p) for p in range(1, m)]
        if m == 3:
            a_, b_, d_ = E[0][0], E[0][1], E[1][1]
            det = a_ * d_ - b_ * b_
            c1 = (f_[0] * d_ - f_[1] * b_) / det
            c2 = (f_[1] * a_ - f_[0] * b_) / det
            cs = [c1, c2]
        else:
            a_, b_, c_ = E[0][0], E[0][1], E[0][2]
            d_, e_, f2 = E[1][1], E[1][2], E[2][2]
            adj = [
                [d_ * f2 - e_ * e_, c_ * e_ - b_ * f2, b_ * e_ - c_ * d_],
                [c_ * e_ - b_ * f2, a_ * f2 - c_ * c_, b_ * c_ - a_ * e_],
                [b_ * e_ - c_ * d_, b_ * c_ - a_ * e_, a_ * d_ - b_ * b_],
            ]
            det = a_ * adj[0][0] + b_ * adj[0][1] + c_ * adj[0][2]
            cs = [
                (adj[r][0] * f_[0] + adj[r][1] * f_[1] + adj[r][2] * f_[2]) / det for r in range(3)
            ]
        first = 1 - sum(cs)
        w = np.stack([first, *cs], axis=-1)
        # Dependent to rounding, not only exactly: the edges' Gram entries err by a few
        # eps times the points' largest squared norm, so an edge that short, or a
        # determinant that small against its minors, is noise (a lower subset holds
        # the minimiser; the dual bound stays a bound whichever is chosen).
        big = np.maximum.reduce([g(p, p) for p in range(m)])
        noise = _DEPENDENT * big
        minors = (
            (a_ + d_) if m == 3 else (np.abs(adj[0][0]) + np.abs(adj[1][1]) + np.abs(adj[2][2]))
        )
        ok = (det > noise * minors) & np.all(w >= 0, axis=-1)
        for p in range(m - 1):
            ok &= E[p][p] > noise
        val = Gaa - sum(c * fk for c, fk in zip(cs, f_, strict=True))
        if m == 4:
            val = np.zeros_like(Gaa)  # the origin itself, inside the tetrahedron
        return w, np.where(ok, np.maximum(val, 0.0), np.inf)


def piece_clearance(
    u: Array,
    w: Array,
    start: Array,
    M: Array,
    is_box: NDArray[np.bool_],
    pairs: Ints,
    R1: Array,
    r1: Array,
    pair: Ints,
    piece: Ints,
    lo: Array | None = None,
    hi: Array | None = None,
) -> Exact:
    """The smallest squared clearance of each item: design ``(R1, r1)`` (n,), the
    frame's pair ``pair`` on piece ``piece``, over the cell ``[lo, hi]`` (n, 3) of its
    pose parameters (default: the whole piece; a segment reads the first column).

    ``u`` (legs, 3) the base directions, ``w`` (pieces, legs, 3) the platform
    directions turned, ``start`` (pieces, 3) and ``M`` (pieces, 3, 3): ``P = start +
    M y`` (as :class:`~.clearance_bnb.Frame`).

    Examples
    --------
    Two legs crossing at right angles one unit apart (a one-pose segment):

    >>> import numpy as np
    >>> u = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    >>> w = np.array([[[0.0, 0, 0], [0, 0, 0]]])
    >>> e = piece_clearance(u, w, np.zeros((1, 3)), np.zeros((1, 3, 3)),
    ...     np.array([False]), np.array([[0, 1]]), np.array([1.0]), np.array([0.0]),
    ...     np.array([0]), np.array([0]))
    >>> float(e.upper[0])
    0.0
    """
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    n = len(R1)
    if lo is None or hi is None:
        lo = np.zeros((n, 3))
        hi = np.ones((n, 3))
    out = Exact(np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3)))
    box = is_box[piece]
    for sel_box, corners, chunk in ((False, 2, CHUNK), (True, 8, CHUNK // 16)):
        idx = np.flatnonzero(box == sel_box)
        for a in range(0, len(idx), chunk):
            part = idx[a : a + chunk]
            _part(u, w, start, M, pairs, R1, r1, pair, piece, lo, hi, part, corners, out)
    return out


def _part(
    u: Array,
    w: Array,
    start: Array,
    M: Array,
    pairs: Ints,
    R1: Array,
    r1: Array,
    pair: Ints,
    piece: Ints,
    lo: Array,
    hi: Array,
    part: Ints,
    corners: int,
    out: Exact,
) -> None:
    if corners == 2:
        _segment_part(u, w, start, M, pairs, R1, r1, pair, piece, lo, hi, part, out)
        return
    pr, pc = pair[part], piece[part]
    i, j = pairs[pr, 0], pairs[pr, 1]
    R, r = R1[part][:, None], r1[part][:, None]
    Ai, Aj = R * u[i], R * u[j]
    # Boxes of positions (segments took _segment_part above): the cell's 8 corners.
    y = lo[part][:, None] + (hi[part] - lo[part])[:, None] * CUBE[None]
    P = start[pc][:, None] + np.einsum("nkc,nqc->nqk", M[pc], y)  # (n, corners, 3)
    Bi = P + (r * w[pc, i])[:, None]
    Bj = P + (r * w[pc, j])[:, None]
    V = np.concatenate(
        [
            (Ai - Aj)[:, None],
            (r * (w[pc, i] - w[pc, j]))[:, None],
            Bi - Aj[:, None],
            Ai[:, None] - Bj,
        ],
        axis=1,
    )
    value, lower, theta, side = hull_distances(V, _FACES)
    big = np.einsum("nkc,nkc->nk", V, V).max(axis=1)
    again = np.flatnonzero(lower < value - 1e-9 * value - 1e-12 * big)
    if len(again):  # the origin inside a hull (or round-off): every subset
        got = hull_distances(V[again], _TABLES[8])
        for mine, redone in zip((value, lower, theta, side), got, strict=True):
            mine[again] = redone
    lam_plus = theta[:, 2 : 2 + corners].sum(axis=1)
    lam_minus = theta[:, 2 + corners :].sum(axis=1)
    lam = np.where(side == 0, lam_plus, lam_minus)
    weights = np.where((side == 0)[:, None], theta[:, 2 : 2 + corners], theta[:, 2 + corners :])
    with np.errstate(divide="ignore", invalid="ignore"):
        yy = np.einsum("nq,nqc->nc", weights, y) / lam[:, None]
    centre = 0.5 * (lo[part] + hi[part])
    yy = np.where(lam[:, None] > 0, np.clip(yy, lo[part], hi[part]), centre)
    bb = theta[:, 1]
    out.upper[part] = value
    out.lower[part] = lower
    out.s[part] = np.where(side == 0, bb + lam, bb)
    out.t[part] = np.where(side == 0, bb, bb + lam)
    out.u[part] = yy


def _segment_part(
    u: Array,
    w: Array,
    start: Array,
    M: Array,
    pairs: Ints,
    R1: Array,
    r1: Array,
    pair: Ints,
    piece: Ints,
    lo: Array,
    hi: Array,
    part: Ints,
    out: Exact,
) -> None:
    """:func:`_part` on segments' cells: the same points, values and witnesses, the
    points built one array per coordinate for :func:`_segment_coordinates`."""
    pr, pc = pair[part], piece[part]
    i, j = pairs[pr, 0], pairs[pr, 1]
    R, r = R1[part], r1[part]
    a, b = lo[part, 0], hi[part, 0]
    ui, uj = u[i].T, u[j].T  # (3, n)
    wi, wj = w[pc, i].T, w[pc, j].T
    s0, m = start[pc].T, M[pc, :, 0].T
    Ai, Aj = R * ui, R * uj
    rwi, rwj = r * wi, r * wj
    P0, P1 = s0 + m * a, s0 + m * b
    X = np.empty((6, 3, len(part)))
    X[0] = Ai - Aj
    X[1] = r * (wi - wj)
    X[2] = P0 + rwi - Aj
    X[3] = P1 + rwi - Aj
    X[4] = Ai - (P0 + rwj)
    X[5] = Ai - (P1 + rwj)
    best, low, theta = _segment_coordinates(X)
    # The nearer hull (the first on ties, as hull_distances), its weights and witness.
    minus = best[:, 1] < best[:, 0]
    th = np.where(minus[:, None], theta[:, 1], theta[:, 0])  # (n, 6)
    lam = np.where(minus, th[:, 4] + th[:, 5], th[:, 2] + th[:, 3])
    w0 = np.where(minus, th[:, 4], th[:, 2])
    w1 = np.where(minus, th[:, 5], th[:, 3])
    with np.errstate(divide="ignore", invalid="ignore"):
        yy = (w0 * a + w1 * b) / lam
    yy = np.where(lam > 0, np.clip(yy, a, b), 0.5 * (a + b))
    bb = th[:, 1]
    out.upper[part] = np.where(minus, best[:, 1], best[:, 0])
    out.lower[part] = np.minimum(low[:, 0], low[:, 1])
    out.s[part] = np.where(minus, bb, bb + lam)
    out.t[part] = np.where(minus, bb + lam, bb)
    out.u[part, 0] = yy
    out.u[part, 1:] = 0.0


def hull_vertices(
    corners: int,
    u: Array,
    w: Array,
    start: Array,
    M: Array,
    pairs: Ints,
    R1: Array,
    r1: Array,
    pair: Ints,
    piece: Ints,
) -> Array:
    """The points of a pair's two hulls on a whole segment (``corners = 2``: six, (n,
    6, 3): ``A_i - A_j``, ``B_i - B_j``, ``B_i(P_0) - A_j``, ``B_i(P_1) - A_j``, ``A_i -
    B_j(P_0)``, ``A_i - B_j(P_1)``, the ends ``P_0``, ``P_1``) or box (8: 18, (n, 18,
    3): ``A_i - A_j``, ``B_i - B_j``, ``B_i(P_c) - A_j`` at the 8 corners
    :data:`CUBE`, ``A_i - B_j(P_c)``)."""
    i, j = pairs[pair, 0], pairs[pair, 1]
    R, r = np.asarray(R1, float)[:, None], np.asarray(r1, float)[:, None]
    Ai, Aj = R * u[i], R * u[j]
    wi, wj = r * w[piece, i], r * w[piece, j]
    out: Array
    if corners == 2:
        P0 = start[piece]
        P1 = P0 + M[piece][:, :, 0]
        out = np.stack(
            [Ai - Aj, wi - wj, P0 + wi - Aj, P1 + wi - Aj, Ai - P0 - wj, Ai - P1 - wj], axis=1
        )
    else:
        P = start[piece][:, None] + np.einsum("nkc,qc->nqk", M[piece], CUBE)  # (n, 8, 3)
        out = np.concatenate(
            [
                (Ai - Aj)[:, None],
                (wi - wj)[:, None],
                P + (wi - Aj)[:, None],
                (Ai - wj)[:, None] - P,
            ],
            axis=1,
        )
    return out


def _segment_solve(V: Array) -> tuple[Array, Array, Array]:
    return side_distances(V, _TABLES[2])


def _box_solve(V: Array) -> tuple[Array, Array, Array]:
    """The faces' subsets first, every subset where a hull's dual bound shows the
    origin may be inside it (or round-off)."""
    bp, lp, tp = side_distances(V, _FACES)
    big = np.einsum("nkc,nkc->nk", V, V).max(axis=1)
    again = np.flatnonzero((lp < bp - 1e-9 * bp - 1e-12 * big[:, None]).any(axis=1))
    if len(again):
        got = side_distances(V[again], _TABLES[8])
        bp[again], lp[again], tp[again] = got
    return bp, lp, tp


def hull_sides(V: Array) -> tuple[Array, Array, Array]:
    """Of the points ``V`` (n, k, 3) of :func:`hull_vertices` on whole segments (k =
    6) or boxes (k = 18): each hull's squared distance reached (n, 2), its dual lower
    bound (n, 2) and the best point's weights (n, 2, k); in chunks of :data:`CHUNK`
    items (a sixteenth of that on boxes: :func:`_box_solve`)."""
    if V.shape[1] == 6:
        solve, step = _segment_solve, CHUNK
    else:
        solve, step = _box_solve, max(1, CHUNK // 16)
    n = len(V)
    best = np.empty((n, 2))
    low = np.empty((n, 2))
    theta = np.empty((n, 2, V.shape[1]))
    for a in range(0, n, step):
        b = min(n, a + step)
        best[a:b], low[a:b], theta[a:b] = solve(V[a:b])
    return best, low, theta
