"""The smallest leg clearance over a workspace, per design: exact by convexity, with a
branch and bound on the pose as the fallback.

:func:`smallest_clearance` and :func:`smallest_of_items` take the exact value of
:mod:`.clearance_qp` (per pair and piece, the distance from the origin to two
convex hulls: the value reached and a dual lower bound); a design whose
enclosure is wider than asked (round-off in degenerate geometry) is enclosed
again by the branch and bound below (:func:`bnb_clearance`, :func:`bnb_of_items`).
On short pose cells (the region's sample lines on long paths) :func:`smallest_of_items`
bounds each item from its cell's ends first and solves the program only for the
items that bound leaves within reach (:func:`_ends_first`).

The clearance of legs ``i`` and ``j`` at a pose is the distance between the
segments ``A_iB_i`` and ``A_jB_j``; its square is

    g(u) = min over (s, t) in [0, 1]^2 of q(s, t, u),
    q = |R1 [(1 - s) u_i - (1 - t) u_j] + r1 [s w_i - t w_j] + (s - t) P(u)|^2,

with ``P(u) = start + M u`` the platform's position on a piece (a segment:
``u`` in [0, 1], ``M`` its displacement; a box: ``u`` in [0, 1]^3, ``M`` the
diagonal of its sides) and ``w`` the platform directions turned by the piece's
fixed orientation.  At one pose ``g`` has a closed form (a convex quadratic
over the unit square: its stationary point if inside, else the best of the
four edges' clamped projections, :func:`squared_distances`).

No closed form along a piece; the bound used (docs/derivation.md section 13):
for fixed ``(s, t)``, ``q`` is a quadratic in ``u`` whose Hessian
``2 (s - t)^2 M^T M`` is at most ``2 diag(|M_k|^2)`` (``|s - t| <= 1``, the
columns of ``M`` orthogonal), so ``q - sum_k |M_k|^2 (u_k - c_k)^2`` is concave
in ``u`` for every ``(s, t)``, and so is ``g - sum_k |M_k|^2 (u_k - c_k)^2`` (a
minimum of concave functions).  A concave function's minimum over a box is at
a vertex: over a cell of half-widths ``h_k``,

    g >= min over the cell's vertices of g  -  sum_k |M_k|^2 h_k^2

(on a segment, the sharper form: ``g`` is at least the chord of its two end
values minus ``|M|^2 (u - a)(b - u)``, minimised in closed form).  The bound's
gap shrinks as the square of the cell: a few rounds of cuts reach a relative
width of ``1e-6``.  The branch and bound keeps, per design, the smallest value
reached at a vertex (``upper``: a clearance the design has) and drops a cell
only when its bound is within the tolerance of it; ``lower`` is the smallest
bound of the cells dropped and left.

Floats, not intervals: every bound is lowered by a rounding margin of
``64 eps`` times the square of the problem's scale (the lengths summed).
``verify`` encloses the clearance with outward rounding instead (the
``clearance`` family of :mod:`.models`).  Orientation ranges are not covered
(the kind refuses them).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .._types import Array, Ints
from ..problem import Problem
from ..workspace import pieces
from .clearance_qp import piece_clearance

__all__ = [
    "Clearance",
    "Frame",
    "bnb_clearance",
    "bnb_of_items",
    "clearance_frame",
    "segment_grid",
    "segment_values",
    "smallest_clearance",
    "smallest_of_items",
    "squared_distances",
]


#: Cells a segment starts with, per (design, pair, piece).
START_CELLS = 8
#: Parts a segment's cell is cut into per round (a box's: two, across its widest side).
WAYS = 4
#: Items (design, pair, piece, cell) one chunk of designs starts with, at most (memory).
ITEM_LIMIT = 1 << 17
#: Rounds at most; past them the enclosure reached is returned (``converged`` false).
MAX_ROUNDS = 60
#: With a ``target`` (:func:`smallest_of_items`): a design is done once its enclosure's
#: width is at most this share of its distance to the target.
TARGET_SHARE = 0.1
#: :func:`smallest_of_items` bounds each item on a segment cell from its ends before
#: solving the hulls' program (:func:`_ends_first`).
ENDS_FIRST = True


@dataclass(frozen=True)
class Frame:
    """The robot and workspace as the branch and bound reads them (fixed orientations)."""

    u: Array  #: (legs, 3) base directions
    w: Array  #: (pieces, legs, 3) platform directions turned by each piece's rotation
    start: Array  #: (pieces, 3)
    M: Array  #: (pieces, 3, 3): P(u) = start + M u (orthogonal columns)
    col2: Array  #: (pieces, 3): |M_k|^2
    is_box: NDArray[np.bool_]
    pairs: Ints  #: (n, 2) leg pairs, from 0
    scale: float  #: the lengths summed (the rounding margin's scale)
    #: ``u`` (3, legs), ``w`` (3, pieces, legs), ``start`` (3, pieces) and ``M_0`` (3,
    #: pieces) coordinate first: :func:`_closest`'s gathers contiguous per coordinate.
    columns: tuple[Array, Array, Array, Array] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        cols = (
            np.ascontiguousarray(self.u.T),
            np.ascontiguousarray(self.w.transpose(2, 0, 1)),
            np.ascontiguousarray(self.start.T),
            np.ascontiguousarray(self.M[:, :, 0].T),
        )
        object.__setattr__(self, "columns", cols)


def clearance_frame(problem: Problem, pairs: Sequence[tuple[int, int]]) -> Frame:
    """The per-piece numbers of :func:`smallest_clearance` for ``pairs`` (from 0)."""
    pcs = pieces(problem)
    robot = problem.robot
    rot = np.array([np.asarray(pc.rotation, float) for pc in pcs]).reshape(-1, 3, 3)
    w = np.einsum("pkl,il->pik", rot, np.asarray(robot.platform_dirs, float))
    start = np.array([pc.start for pc in pcs], float).reshape(-1, 3)
    end = np.array([pc.end for pc in pcs], float).reshape(-1, 3)
    is_box = np.array([pc.solid for pc in pcs], bool)
    M = np.zeros((len(pcs), 3, 3))
    M[~is_box, :, 0] = (end - start)[~is_box]
    for k in range(3):
        M[is_box, k, k] = (end - start)[is_box, k]
    col2 = np.einsum("pkc,pkc->pc", M, M)
    u = np.asarray(robot.base_dirs, float)
    reach = float(np.abs(start).max(initial=0.0) + np.abs(end).max(initial=0.0))
    scale = 1.0 + reach + float(np.abs(u).max(initial=0.0) + np.abs(w).max(initial=0.0))
    return Frame(u, w, start, M, col2, is_box, np.asarray(pairs, np.int64).reshape(-1, 2), scale)


@dataclass
class Clearance:
    """Per design: the smallest squared clearance enclosed in ``[lower, upper]``.

    ``upper`` is reached: at pair ``pair`` (an index into the frame's pairs),
    piece ``piece``, pose parameter ``u`` (N, 3) and points ``s``, ``t`` on the
    two axes (0 at A, 1 at B).
    """

    lower: Array
    upper: Array
    pair: Ints
    piece: Ints
    u: Array
    s: Array
    t: Array
    converged: NDArray[np.bool_]

    @classmethod
    def blank(cls, N: int) -> Clearance:
        """``N`` designs with no item evaluated yet: ``lower = upper = inf``."""
        return cls(
            np.full(N, np.inf),
            np.full(N, np.inf),
            np.zeros(N, np.int64),
            np.zeros(N, np.int64),
            np.zeros((N, 3)),
            np.zeros(N),
            np.zeros(N),
            np.ones(N, bool),
        )


def _designs(
    fr: Frame, R1: Array, r1: Array, pair_mask: NDArray[np.bool_] | None
) -> tuple[Array, Array, Ints]:
    """The designs as flat arrays and the indices of the frame's pairs that count."""
    pairs = np.arange(len(fr.pairs), dtype=np.int64)
    if pair_mask is not None:
        pairs = pairs[pair_mask]
    return np.asarray(R1, float).ravel(), np.asarray(r1, float).ravel(), pairs


def _cells(cells: tuple[Array, Array] | None) -> tuple[Array | None, Array | None]:
    """The items' pose cells ``(lo, hi)`` as (n, 3) arrays (None: the whole pieces)."""
    if cells is None:
        return None, None
    return np.asarray(cells[0], float).reshape(-1, 3), np.asarray(cells[1], float).reshape(-1, 3)


def squared_distances(
    fr: Frame, R1: Array, r1: Array, pair: Ints, piece: Ints, u: Array
) -> tuple[Array, Array, Array, Array]:
    """``(g, s, t, ell)`` per item: the squared distance of the two axes, its closest
    points, and ``ell`` (n, 4): the tangent plane of ``q(., ., u)`` at ``(s, t)`` at the
    unit square's vertices :data:`VERTICES` (a minorant of ``q`` there: ``q`` is convex
    in ``(s, t)``, whatever point the tangent is taken at).

    ``R1``, ``r1`` per item; ``u`` (n, 3) the pose parameters on the piece.
    """
    if fr.is_box[piece].any():
        P = (fr.start[piece] + np.einsum("nkc,nc->nk", fr.M[piece], u)).T
    else:
        # Segments: M's one column (the same values: the other products are zeros).
        start, M0 = fr.columns[2:]
        P = np.stack([start[k][piece] + M0[k][piece] * u[:, 0] for k in range(3)])
    best, s_best, t_best, (a, b, c, e, f) = _closest(fr, R1, r1, pair, piece, P)
    # dq/ds = 2 e . d1, dq/dt = -2 e . d2 at e = r + s d1 - t d2 (expanded as above).
    ps = 2 * (e + s_best * a - t_best * b)
    pt = -2 * (f + s_best * b - t_best * c)
    ell = (
        best[:, None]
        + ps[:, None] * (VERTICES[None, :, 0] - s_best[:, None])
        + pt[:, None] * (VERTICES[None, :, 1] - t_best[:, None])
    )
    ell = np.where(np.isfinite(ell), ell, -np.inf)
    return best, s_best, t_best, ell


def segment_values(fr: Frame, R1: Array, r1: Array, pair: Ints, piece: Ints, lam: Array) -> Array:
    """The squared distances ``g`` of :func:`squared_distances` alone, on segments
    (``lam`` (n,) the pose parameter): the same arithmetic, to the bit (``P = start +
    lam M_0``: the other columns' products are zeros), without the tangent planes."""
    start, M0 = fr.columns[2:]
    P = [start[k][piece] + M0[k][piece] * lam for k in range(3)]
    return _closest(fr, R1, r1, pair, piece, P)[0]


def segment_grid(fr: Frame, R1: Array, r1: Array, pair: Ints, piece: Ints, lam: Array) -> Array:
    """:func:`segment_values` of each item (n,) at several designs and pose parameters
    ``R1``, ``r1``, ``lam`` (n, m): (n, m), each item's directions and piece gathered
    once (the same arithmetic as :func:`segment_values`, to the bit)."""
    i, j = fr.pairs[pair, 0], fr.pairs[pair, 1]
    u, w, start, M0 = fr.columns
    legs = (
        [u[k][i][:, None] for k in range(3)],
        [u[k][j][:, None] for k in range(3)],
        [w[k][piece, i][:, None] for k in range(3)],
        [w[k][piece, j][:, None] for k in range(3)],
    )
    P = [start[k][piece][:, None] + M0[k][piece][:, None] * lam for k in range(3)]
    return _closest_of(legs, R1, r1, P)[0]


def _closest(
    fr: Frame, R1: Array, r1: Array, pair: Ints, piece: Ints, P: Array | list[Array]
) -> tuple[Array, Array, Array, tuple[Array, Array, Array, Array, Array]]:
    """``(g, s, t, (a, b, c, e, f))`` per item at platform centres ``P`` (3, n), one array
    per coordinate: the squared distance of the two axes, its closest points, and the
    quadratic's coefficients (``q = a s^2 - 2 b s t + c t^2 + 2 e s - 2 f t + |r|^2``).
    Coordinate by coordinate (contiguous arrays; the dot products as two sums of three
    products, in the order of the coordinates)."""
    i, j = fr.pairs[pair, 0], fr.pairs[pair, 1]
    u, w = fr.columns[:2]
    legs = (
        [u[k][i] for k in range(3)],
        [u[k][j] for k in range(3)],
        [w[k][piece, i] for k in range(3)],
        [w[k][piece, j] for k in range(3)],
    )
    return _closest_of(legs, R1, r1, P)


def _closest_of(
    legs: tuple[list[Array], list[Array], list[Array], list[Array]],
    R1: Array,
    r1: Array,
    P: Array | list[Array],
) -> tuple[Array, Array, Array, tuple[Array, Array, Array, Array, Array]]:
    """:func:`_closest` on the legs' directions ``u_i``, ``u_j``, ``w_i``, ``w_j`` gathered
    already (per coordinate, broadcasting against ``R1``, ``r1`` and ``P``'s arrays)."""
    ui, uj, wi, wj = legs
    d1, d2, r = [], [], []
    for k in range(3):
        Ai = R1 * ui[k]
        Aj = R1 * uj[k]
        d1.append(P[k] + r1 * wi[k] - Ai)
        d2.append(P[k] + r1 * wj[k] - Aj)
        r.append(Ai - Aj)

    def dot(x: list[Array], y: list[Array]) -> Array:
        out: Array = x[0] * y[0]
        out += x[1] * y[1]
        out += x[2] * y[2]
        return out

    a, b, c, e, f = dot(d1, d1), dot(d1, d2), dot(d2, d2), dot(d1, r), dot(d2, r)
    # The convex quadratic's minimiser over the unit square (Ericson, Real-Time Collision
    # Detection 5.1.9; docs/derivation.md): the lines' closest points with s clamped,
    # then t, then s again on the side of the square t was clamped to.
    with np.errstate(divide="ignore", invalid="ignore"):
        det = a * c - b * b
        s_best = np.where(det > 0, _unit((b * f - c * e) / det), 0.0)
        t_free = (b * s_best + f) / c
        t_best = _unit(t_free)
        off = t_best != t_free  # clamped (NaN where c is not > 0: overridden below)
        if off.any():
            s_best = np.where(off, _unit((b * t_best - e) / a), s_best)
        # A zero-length axis (A = B): the distance of a point to the other axis.
        point_i, point_j = ~(a > 0), ~(c > 0)
        if point_i.any() or point_j.any():
            s_best = np.where(point_i, 0.0, np.where(point_j, _unit(-e / a), s_best))
            t_best = np.where(point_j, 0.0, np.where(point_i, _unit(f / c), t_best))
            # Only here can the points be NaN (a and c > 0 leave them finite).
            bad = ~(np.isfinite(s_best) & np.isfinite(t_best))
            if bad.any():
                s_best[bad] = t_best[bad] = 0.0
    # The value at the points chosen without the expansion's cancellation (legs that
    # nearly touch: the expanded form's error is eps |d|^2, not eps |e|^2).
    gap = [r[k] + s_best * d1[k] - t_best * d2[k] for k in range(3)]
    best = dot(gap, gap)
    return best, s_best, t_best, (a, b, c, e, f)


def _unit(x: Array) -> Array:
    """``x`` clamped to [0, 1] (NaN stays NaN, as ``np.clip``)."""
    out: Array = np.minimum(np.maximum(x, 0.0), 1.0)
    return out


#: The unit square's vertices (s, t): the first two with s = t (no pose term in q).
VERTICES = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])


def _cell_bound(ea: Array, eb: Array, K: Array) -> Array:
    """A segment cell's bound from its ends' minorants ``ea``, ``eb`` (n, 4) and ``K =
    |M|^2 h^2``: at a vertex with ``s = t`` the pose term vanishes (the smaller end),
    else the chord minus ``K theta (1 - theta)``."""
    same = np.minimum(np.minimum(ea[:, 0], eb[:, 0]), np.minimum(ea[:, 1], eb[:, 1]))
    cross = np.minimum(_chord_bound(ea[:, 2], eb[:, 2], K), _chord_bound(ea[:, 3], eb[:, 3], K))
    out: Array = np.minimum(same, cross)
    return out


def _chord_bound(ga: Array, gb: Array, K: Array) -> Array:
    """``min over t in [0, 1]`` of ``ga + (gb - ga) t - K t (1 - t)`` (K >= 0: convex)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(K > 0, np.clip((K - (gb - ga)) / (2 * K), 0.0, 1.0), 0.0)
    t = np.where(K > 0, t, np.where(gb < ga, 1.0, 0.0))
    out: Array = ga + (gb - ga) * t - K * t * (1 - t)
    return out


class _State:
    """Per design: the incumbent and its witness, the smallest bound dropped; the
    absolute width ``width`` and the ``target`` of :func:`smallest_of_items`."""

    def __init__(self, N: int, width: Array | None = None, target: float | None = None) -> None:
        self.width = np.zeros(N) if width is None else width
        self.target = target
        self.upper = np.full(N, np.inf)
        self.dropped = np.full(N, np.inf)
        self.pair = np.zeros(N, np.int64)
        self.piece = np.zeros(N, np.int64)
        self.u = np.zeros((N, 3))
        self.s = np.zeros(N)
        self.t = np.zeros(N)

    def offer(
        self, owner: Ints, g: Array, pair: Ints, piece: Ints, u: Array, s: Array, t: Array
    ) -> None:
        _fold(self, owner, g, pair, piece, u, s, t)


def _smallest_per(key: Array, owner: Ints) -> Ints:
    """Per owner present, the index of its item of the smallest ``key`` (owners in
    increasing order; the first such item on ties)."""
    n = len(owner)
    if n and not np.isnan(key).any():
        step = owner[1:] != owner[:-1]
        if n == 1 or (owner[1:] >= owner[:-1]).all():
            # Owners sorted (the region's lines, a design's keys together): each run's
            # smallest by a reduction, its first item holding it; no sort.
            starts = np.concatenate([[0], np.flatnonzero(step) + 1])
            low = np.minimum.reduceat(key, starts)
            run = np.cumsum(np.concatenate([[False], step]))
            hit = np.flatnonzero(key == low[run])
            firsts = np.ones(len(hit), bool)
            firsts[1:] = run[hit][1:] != run[hit][:-1]
            fast: Ints = hit[firsts]
            return fast
    order = np.lexsort((key, owner))
    first = np.ones(len(order), bool)
    first[1:] = owner[order][1:] != owner[order][:-1]
    out: Ints = order[first]
    return out


def _fold(
    into: _State | Clearance,
    owner: Ints,
    g: Array,
    pair: Ints,
    piece: Ints,
    u: Array,
    s: Array,
    t: Array,
) -> None:
    """Fold the values ``g`` reached (and their witnesses) into ``into`` per design
    ``owner``: each design's smallest, where below its ``upper``."""
    best = _smallest_per(g, owner)
    o = owner[best]
    better = g[best] < into.upper[o]
    ob, bb = o[better], best[better]
    into.upper[ob] = g[bb]
    into.pair[ob], into.piece[ob] = pair[bb], piece[bb]
    into.u[ob], into.s[ob], into.t[ob] = u[bb], s[bb], t[bb]


def smallest_clearance(
    fr: Frame,
    R1: Array,
    r1: Array,
    *,
    rel: float = 1e-6,
    floor: float = 1e-12,
    pair_mask: NDArray[np.bool_] | None = None,
) -> Clearance:
    """Enclose the smallest squared clearance over every pair and pose, per design (N,).

    Exact by convexity (:func:`.clearance_qp.piece_clearance`: two convex hulls per
    pair and piece, the value reached and a dual lower bound); a design whose
    enclosure is wider than asked (round-off in degenerate geometry) is enclosed
    again by the branch and bound on the pose (:func:`bnb_clearance`).

    Parameters
    ----------
    fr : Frame
        :func:`clearance_frame` of the problem and pairs.
    R1, r1 : (N,) designs.
    rel, floor : a design is done when ``upper - lower <= rel * max(upper, floor)``.
    pair_mask : which of the frame's pairs count (default: all).
    """
    R1, r1, pairs = _designs(fr, R1, r1, pair_mask)
    N = len(R1)
    n_pieces = len(fr.is_box)
    per = max(1, len(pairs) * n_pieces)
    step = max(1, ITEM_LIMIT // per)
    out = Clearance.blank(N)
    if not len(pairs) or not n_pieces:
        return out
    for a in range(0, N, step):
        b = min(N, a + step)
        n = b - a
        owner = np.repeat(np.arange(a, b, dtype=np.int64), per)
        pair = np.tile(np.repeat(pairs, n_pieces), n)
        piece = np.tile(np.arange(n_pieces, dtype=np.int64), n * len(pairs))
        _exact_into(fr, R1, r1, owner, pair, piece, None, out)
    out.lower = np.maximum(out.lower, 0.0)  # the dual bounds carry their margin
    wide = np.flatnonzero(~((out.upper - out.lower) <= rel * np.maximum(out.upper, floor)))
    if len(wide):
        again = bnb_clearance(fr, R1[wide], r1[wide], rel=rel, floor=floor, pair_mask=pair_mask)
        for f in Clearance.__annotations__:
            getattr(out, f)[wide] = getattr(again, f)
    out.converged = (out.upper - out.lower) <= rel * np.maximum(out.upper, floor)
    return out


def _exact_into(
    fr: Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    pair: Ints,
    piece: Ints,
    cells: tuple[Array, Array] | None,
    out: Clearance,
) -> None:
    """The exact value of each item (design ``owner``, ``pair``, ``piece``, on its cell),
    folded into ``out`` per design: the smallest reached (and its witness) and the
    smallest lower bound (the dual bounds carry their rounding margin)."""
    lo = hi = None
    if cells is not None:
        lo, hi = cells
    e = piece_clearance(
        fr.u, fr.w, fr.start, fr.M, fr.is_box, fr.pairs, R1[owner], r1[owner], pair, piece, lo, hi
    )
    np.minimum.at(out.lower, owner, e.lower)
    _fold(out, owner, e.upper, pair, piece, e.u, e.s, e.t)


def bnb_clearance(
    fr: Frame,
    R1: Array,
    r1: Array,
    *,
    rel: float = 1e-6,
    floor: float = 1e-12,
    pair_mask: NDArray[np.bool_] | None = None,
) -> Clearance:
    """The branch and bound on the pose of :func:`smallest_clearance` (its fallback),
    with its parameters."""
    R1, r1, pairs = _designs(fr, R1, r1, pair_mask)
    N = len(R1)
    # Memory: designs in chunks, and within a chunk pieces in groups (_chunk), so that no
    # array outgrows ITEM_LIMIT items (and the cells' cap) however long the path.
    per = max(1, len(pairs) * (START_CELLS + 1))
    step = max(1, ITEM_LIMIT // per)
    parts = [
        _chunk(fr, R1[a : a + step], r1[a : a + step], pairs, rel, floor) for a in range(0, N, step)
    ]
    if len(parts) == 1:
        return parts[0]
    return Clearance(
        *(np.concatenate([getattr(p, f) for p in parts]) for f in Clearance.__annotations__)
    )


def smallest_of_items(
    fr: Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    pair: Ints,
    piece: Ints,
    *,
    rel: float = 1e-6,
    floor: float = 1e-12,
    width: Array | None = None,
    target: float | None = None,
    cells: tuple[Array, Array] | None = None,
    prior: Array | None = None,
) -> Clearance:
    """:func:`smallest_clearance` over explicit items: design ``R1[owner]``, ``r1[owner]``
    against the frame's pair ``pair`` on piece ``piece`` (each design its own list),
    each on its cell of pose parameters ``cells`` (default: the whole piece).

    Exact by convexity (:func:`.clearance_qp.piece_clearance`); ``prior`` (a lower
    bound of each item known beforehand, n,): each design's item of the smallest is
    evaluated first and the items whose prior is within the width of it are dropped
    unevaluated.  A design whose enclosure is wider than the width asked (round-off
    in degenerate geometry) is enclosed again by the branch and bound on the pose
    (:func:`bnb_of_items`, the same arguments).  The width: the largest of ``rel *
    max(upper, floor)``, ``width`` (N,) and ``TARGET_SHARE * |target - upper|``.

    A design with no item gets ``lower = upper = inf``.
    """
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    N = len(R1)
    owner = np.asarray(owner, np.int64)
    lo_all, hi_all = _cells(cells)
    out = Clearance.blank(N)
    st = _State(N, None if width is None else np.asarray(width, float).ravel(), target)
    live = np.arange(len(owner))
    dropped = np.full(N, np.inf)
    if prior is not None and len(owner):
        prior = np.asarray(prior, float).ravel()
        f = _smallest_per(prior, owner)
        span = None if lo_all is None or hi_all is None else (lo_all[f], hi_all[f])
        _exact_into(fr, R1, r1, owner[f], pair[f], piece[f], span, out)
        st.upper = out.upper
        drop = prior >= out.upper[owner] - _tol(st, rel, floor)[owner]
        drop[f] = False
        np.minimum.at(dropped, owner[drop], prior[drop])
        live = np.flatnonzero(~drop)
        live = live[~np.isin(live, f)]
    if ENDS_FIRST and lo_all is not None and hi_all is not None and len(live):
        live = _ends_first(
            fr, R1, r1, owner, pair, piece, (lo_all, hi_all), live, out, st, dropped, rel, floor
        )
    for a in range(0, len(live), ITEM_LIMIT):
        sel = live[a : a + ITEM_LIMIT]
        span = None if lo_all is None or hi_all is None else (lo_all[sel], hi_all[sel])
        _exact_into(fr, R1, r1, owner[sel], pair[sel], piece[sel], span, out)
    st.upper = out.upper
    out.lower = np.maximum(np.minimum(out.lower, dropped), 0.0)
    tol = _tol(st, rel, floor)
    with np.errstate(invalid="ignore"):  # a design with no item: inf - inf
        wide = ~((out.upper - out.lower) <= tol) & np.isfinite(out.upper)
    if wide.any():
        mine = wide[owner]
        idx = np.flatnonzero(wide)
        renum = np.full(N, -1, np.int64)
        renum[idx] = np.arange(len(idx))
        again = bnb_of_items(
            fr,
            R1[idx],
            r1[idx],
            renum[owner[mine]],
            pair[mine],
            piece[mine],
            rel=rel,
            floor=floor,
            width=None if width is None else np.asarray(width, float).ravel()[idx],
            target=target,
            cells=None if lo_all is None or hi_all is None else (lo_all[mine], hi_all[mine]),
        )
        for name in Clearance.__annotations__:
            getattr(out, name)[idx] = getattr(again, name)
        st.upper = out.upper
        tol = _tol(st, rel, floor)
    with np.errstate(invalid="ignore"):
        out.converged = (out.upper - out.lower) <= tol
    return out


def _ends_first(
    fr: Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    pair: Ints,
    piece: Ints,
    cells: tuple[Array, Array],
    live: Ints,
    out: Clearance,
    st: _State,
    dropped: Array,
    rel: float,
    floor: float,
) -> Ints:
    """The items ``live`` of :func:`smallest_of_items` left for the exact programs: each
    item on a segment is first evaluated at its cell's two ends (values reached, folded
    into ``out``) and bounded on its cell by their tangent planes (the branch and bound's
    cell bound, :func:`_cell_bound`: docs/derivation.md section 13, "the pose alone");
    an item whose bound is within the width of its design's best is dropped (its bound
    folded into ``dropped``), as the prior drops one.  Two closest-point solves an item
    instead of the hulls' program, which most items near a tie never need.  Only the
    cells whose pose term ``|M|^2 (b - a)^2`` is at most ``floor`` (short moves)."""
    lo, hi = cells
    K2 = fr.col2[:, 0]
    # Only short cells: the bound's pose term |M|^2 (b - a)^2 / 4 at most a quarter of
    # the floor (min^2 on the region's lines), else it rarely drops a key (the demo's
    # long segments: 12% slower with every cell).
    pose_term = K2[piece[live]] * (hi[live, 0] - lo[live, 0]) ** 2
    on_seg = ~fr.is_box[piece[live]] & (pose_term <= floor)
    seg, rest = live[on_seg], live[~on_seg]
    if not len(seg):
        return live
    margin = 64 * np.finfo(float).eps * (fr.scale * (1.0 + np.abs(R1) + np.abs(r1))) ** 2
    bound = np.empty(len(seg))
    step = max(1, ITEM_LIMIT // 2)
    for a in range(0, len(seg), step):
        sel = seg[a : a + step]
        rep = np.repeat(sel, 2)
        u = np.zeros((len(rep), 3))
        u[0::2, 0] = lo[sel, 0]
        u[1::2, 0] = hi[sel, 0]
        o = owner[rep]
        g, s_, t_, ell = squared_distances(fr, R1[o], r1[o], pair[rep], piece[rep], u)
        _fold(out, o, g, pair[rep], piece[rep], u, s_, t_)
        ell = ell.reshape(len(sel), 2, 4)
        width2 = (hi[sel, 0] - lo[sel, 0]) ** 2
        bound[a : a + len(sel)] = (
            _cell_bound(ell[:, 0], ell[:, 1], K2[piece[sel]] * width2) - margin[owner[sel]]
        )
    st.upper = out.upper
    drop = bound >= out.upper[owner[seg]] - _tol(st, rel, floor)[owner[seg]]
    np.minimum.at(dropped, owner[seg][drop], bound[drop])
    kept: Ints = np.sort(np.concatenate([seg[~drop], rest]))
    return kept


def bnb_of_items(
    fr: Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    pair: Ints,
    piece: Ints,
    *,
    rel: float = 1e-6,
    floor: float = 1e-12,
    width: Array | None = None,
    target: float | None = None,
    cells: tuple[Array, Array] | None = None,
    prior: Array | None = None,
) -> Clearance:
    """The branch and bound of :func:`smallest_of_items` (its fallback): design
    ``R1[owner]``, ``r1[owner]`` against the frame's pair ``pair`` on piece ``piece``.

    ``cells``: each item's cell of pose parameters ``(lo, hi)`` (n, 3), the only poses
    it stands for (default: the whole piece); a segment's cell starts whole, not in
    :data:`START_CELLS` (the cells of :mod:`.clearance_region` are small already).
    ``prior``: a lower bound of each item's squared clearance known beforehand (n,):
    each design's item of the smallest is evaluated first, at its cell's centre (an
    incumbent), and the items whose
    prior is within the width of it are dropped before any other evaluation
    (:mod:`.clearance_region`'s bounds over a design box, the same for every design of
    the box).

    A design is done when ``upper - lower`` is at most the largest of ``rel * max(upper,
    floor)``, its ``width`` (N,) if given, and ``TARGET_SHARE * |target - upper|`` if a
    ``target`` is given (then ``upper - target`` has the sign of the true value's and
    is within that share of it: what a root finder on ``target`` minus the clearance
    needs away from the root).  Each term changes by less than ``upper`` does, so a
    cell dropped against an earlier, larger ``upper`` still keeps the final width.

    A design with no item gets ``lower = upper = inf``.  Memory: the items in chunks of
    at most ``ITEM_LIMIT // (START_CELLS + 1)``, whole designs per chunk.
    """
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    N = len(R1)
    order = np.argsort(owner, kind="stable")
    owner, pair, piece = owner[order], pair[order], piece[order]
    lo_all, hi_all = _cells(cells)
    if lo_all is not None and hi_all is not None:
        lo_all, hi_all = lo_all[order], hi_all[order]
    st = _State(N, None if width is None else np.asarray(width, float).ravel(), target)
    if prior is not None and len(owner):
        prior = np.asarray(prior, float).ravel()[order]
        f = _smallest_per(prior, owner)
        uc = np.full((len(f), 3), 0.5)
        if lo_all is not None and hi_all is not None:
            uc = 0.5 * (lo_all[f] + hi_all[f])
        g, s_, t_, _ = squared_distances(fr, R1[owner[f]], r1[owner[f]], pair[f], piece[f], uc)
        st.offer(owner[f], g, pair[f], piece[f], uc, s_, t_)
        drop = prior >= st.upper[owner] - _tol(st, rel, floor)[owner]
        _drop(st, owner, prior, drop)
        owner, pair, piece = owner[~drop], pair[~drop], piece[~drop]
        if lo_all is not None and hi_all is not None:
            lo_all, hi_all = lo_all[~drop], hi_all[~drop]
    lower = np.full(N, np.inf)
    open_ = np.zeros(N, bool)
    margin = 64 * np.finfo(float).eps * (fr.scale * (1.0 + np.abs(R1) + np.abs(r1))) ** 2
    step = max(1, ITEM_LIMIT // (START_CELLS + 1))
    a = 0
    while a < len(owner):
        b = min(len(owner), a + step)
        # Whole designs per chunk (the incumbent is per design).
        b = int(np.searchsorted(owner, owner[b - 1], side="right"))
        o, p, k = owner[a:b], pair[a:b], piece[a:b]
        box = fr.is_box[k]
        for sel, run in ((~box, _segment_items), (box, _box_items)):
            if sel.any():
                span = None
                if lo_all is not None and hi_all is not None:
                    span = (lo_all[a:b][sel], hi_all[a:b][sel])
                low, op = run(fr, R1, r1, o[sel], p[sel], k[sel], st, margin, rel, floor, span)
                lower = np.minimum(lower, low)
                open_ |= op
        a = b
    lower = np.maximum(np.minimum(lower, np.minimum(st.dropped, st.upper)), 0.0)
    with np.errstate(invalid="ignore"):  # a design with no item: inf - inf
        converged = ~open_ & ((st.upper - lower) <= _tol(st, rel, floor))
    return Clearance(lower, st.upper, st.pair, st.piece, st.u, st.s, st.t, converged)


def _chunk(fr: Frame, R1: Array, r1: Array, pairs: Ints, rel: float, floor: float) -> Clearance:
    N = len(R1)
    st = _State(N)
    margin = 64 * np.finfo(float).eps * (fr.scale * (1.0 + np.abs(R1) + np.abs(r1))) ** 2
    seg = np.flatnonzero(~fr.is_box)
    box = np.flatnonzero(fr.is_box)
    lows = []
    group = max(1, ITEM_LIMIT // max(1, N * len(pairs) * (START_CELLS + 1)))
    if len(pairs):
        for a in range(0, len(seg), group):
            lows.append(
                _every(
                    _segment_items, fr, R1, r1, pairs, seg[a : a + group], st, margin, rel, floor
                )
            )
        for a in range(0, len(box), group):
            lows.append(
                _every(_box_items, fr, R1, r1, pairs, box[a : a + group], st, margin, rel, floor)
            )
    lower = np.minimum(st.dropped, st.upper)
    converged = np.ones(N, bool)
    for low, open_ in lows:
        lower = np.minimum(lower, low)
        converged &= ~open_
    lower = np.maximum(lower, 0.0)
    converged &= (st.upper - lower) <= rel * np.maximum(st.upper, floor)
    return Clearance(lower, st.upper, st.pair, st.piece, st.u, st.s, st.t, converged)


def _tol(st: _State, rel: float, floor: float) -> Array:
    out: Array = np.maximum(rel * np.maximum(st.upper, floor), st.width)
    if st.target is not None:
        with np.errstate(invalid="ignore"):
            share = TARGET_SHARE * np.abs(st.target - st.upper)
        out = np.maximum(out, np.where(np.isfinite(share), share, 0.0))
    return out


def _drop(st: _State, owner: Ints, bound: Array, drop: NDArray[np.bool_]) -> None:
    np.minimum.at(st.dropped, owner[drop], bound[drop])


def _every(
    run: Callable[..., tuple[Array, NDArray[np.bool_]]],
    fr: Frame,
    R1: Array,
    r1: Array,
    pairs: Ints,
    pcs: Ints,
    st: _State,
    margin: Array,
    rel: float,
    floor: float,
) -> tuple[Array, NDArray[np.bool_]]:
    """``run`` (:func:`_segment_items` or :func:`_box_items`) on every (design, pair,
    piece of ``pcs``)."""
    N = len(R1)
    owner = np.repeat(np.arange(N, dtype=np.int64), len(pairs) * len(pcs))
    pr = np.tile(np.repeat(pairs, len(pcs)), N)
    pc = np.tile(pcs, N * len(pairs))
    return run(fr, R1, r1, owner, pr, pc, st, margin, rel, floor)


def _segment_items(
    fr: Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    pr: Ints,
    pc: Ints,
    st: _State,
    margin: Array,
    rel: float,
    floor: float,
    span: tuple[Array, Array] | None = None,
) -> tuple[Array, NDArray[np.bool_]]:
    """The segments' cells (design ``owner``, pair ``pr``, segment ``pc``), each on the
    whole segment (:data:`START_CELLS` cells) or on its cell of ``span``: their ends'
    minorants kept, ``WAYS - 1`` new points per cut."""
    N = len(R1)
    m = len(owner)
    n0 = START_CELLS if span is None else 1
    unit = np.linspace(0.0, 1.0, n0 + 1)
    if span is None:
        grid = np.tile(unit, m)
    else:
        u_lo, u_hi = span[0][:, 0], span[1][:, 0]
        grid = (u_lo[:, None] + (u_hi - u_lo)[:, None] * unit).ravel()
    o_pts, p_pts, k_pts = (np.repeat(x, n0 + 1) for x in (owner, pr, pc))
    u = np.zeros((m * (n0 + 1), 3))
    u[:, 0] = grid
    g, s, t, ell = squared_distances(fr, R1[o_pts], r1[o_pts], p_pts, k_pts, u)
    st.offer(o_pts, g, p_pts, k_pts, u, s, t)
    ell = ell.reshape(m, n0 + 1, 4)
    # The cells: owner, pair, piece, ends a < b and the ends' minorants ea, eb (n, 4).
    owner, pr, pc = (np.repeat(x, n0) for x in (owner, pr, pc))
    grid = grid.reshape(m, n0 + 1)
    a = grid[:, :-1].ravel()
    b = grid[:, 1:].ravel()
    ea = ell[:, :-1].reshape(-1, 4)
    eb = ell[:, 1:].reshape(-1, 4)
    K2 = fr.col2[:, 0]
    open_ = np.zeros(N, bool)
    low = np.full(N, np.inf)
    cap = 4 * ITEM_LIMIT
    for _ in range(MAX_ROUNDS):
        bound = _cell_bound(ea, eb, K2[pc] * (b - a) ** 2) - margin[owner]
        drop = bound >= st.upper[owner] - _tol(st, rel, floor)[owner]
        _drop(st, owner, bound, drop)
        keep = ~drop
        if not keep.any():
            return low, open_
        owner, pr, pc, a, b, ea, eb, bound = (x[keep] for x in (owner, pr, pc, a, b, ea, eb, bound))
        # Memory: the cells stay within ``cap``; near it, only the cells furthest below
        # their design's best are cut, and at it the branch and bound stops (open).
        room = (cap - len(owner)) // (WAYS - 1)
        if room <= 0:
            break
        cut = np.arange(len(owner))
        if len(owner) > room:
            cut = np.argpartition(bound - st.upper[owner], room - 1)[:room]
        rest = np.ones(len(owner), bool)
        rest[cut] = False
        o, pr_c, pc_c, a_c, b_c, ea_c, eb_c = (x[cut] for x in (owner, pr, pc, a, b, ea, eb))
        # Cut each cell into WAYS parts: WAYS - 1 new points.
        n = len(o)
        h = (b_c - a_c) / WAYS
        lam = (a_c[:, None] + h[:, None] * np.arange(1, WAYS)).ravel()
        o_pts, p_pts, k_pts = (np.repeat(x, WAYS - 1) for x in (o, pr_c, pc_c))
        u = np.zeros((len(lam), 3))
        u[:, 0] = lam
        g, s, t, em = squared_distances(fr, R1[o_pts], r1[o_pts], p_pts, k_pts, u)
        st.offer(o_pts, g, p_pts, k_pts, u, s, t)
        ends = np.concatenate([ea_c[:, None], em.reshape(n, WAYS - 1, 4), eb_c[:, None]], axis=1)
        edges = np.concatenate([a_c[:, None], lam.reshape(n, WAYS - 1), b_c[:, None]], axis=1)
        owner = np.concatenate([owner[rest], np.repeat(o, WAYS)])
        pr = np.concatenate([pr[rest], np.repeat(pr_c, WAYS)])
        pc = np.concatenate([pc[rest], np.repeat(pc_c, WAYS)])
        a = np.concatenate([a[rest], edges[:, :-1].ravel()])
        b = np.concatenate([b[rest], edges[:, 1:].ravel()])
        ea = np.concatenate([ea[rest], ends[:, :-1].reshape(-1, 4)])
        eb = np.concatenate([eb[rest], ends[:, 1:].reshape(-1, 4)])
    # Out of rounds: the cells left bound the rest.
    bound = _cell_bound(ea, eb, K2[pc] * (b - a) ** 2) - margin[owner]
    np.minimum.at(low, owner, bound)
    open_[owner] = True
    return low, open_


_CORNERS = np.array([[(c >> k) & 1 for k in range(3)] for c in range(8)], float)


def _box_items(
    fr: Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    pr: Ints,
    pc: Ints,
    st: _State,
    margin: Array,
    rel: float,
    floor: float,
    span: tuple[Array, Array] | None = None,
) -> tuple[Array, NDArray[np.bool_]]:
    """The boxes' cells (design ``owner``, pair ``pr``, box ``pc``), each on the whole box
    or on its cell of ``span``: the 8 vertices evaluated, halved across the widest side."""
    N = len(R1)
    if span is None:
        lo = np.zeros((len(owner), 3))
        hi = np.ones((len(owner), 3))
    else:
        lo, hi = span[0].copy(), span[1].copy()
    open_ = np.zeros(N, bool)
    low = np.full(N, np.inf)
    cap = max(1, ITEM_LIMIT // 8)
    bound = np.zeros(0)
    for _ in range(MAX_ROUNDS):
        n = len(owner)
        v = (lo[:, None, :] + (hi - lo)[:, None, :] * _CORNERS[None]).reshape(-1, 3)
        o8, p8, k8 = (np.repeat(x, 8) for x in (owner, pr, pc))
        g, s, t, ell = squared_distances(fr, R1[o8], r1[o8], p8, k8, v)
        st.offer(o8, g, p8, k8, v, s, t)
        half = 0.5 * (hi - lo)
        phi = np.einsum("nc,nc->n", fr.col2[pc], half * half)
        ell = ell.reshape(n, 8, 4).min(axis=1)
        # At the square's vertices with s = t the pose term vanishes; else minus phi.
        bound = np.minimum(ell[:, :2].min(axis=1), ell[:, 2:].min(axis=1) - phi) - margin[owner]
        drop = bound >= st.upper[owner] - _tol(st, rel, floor)[owner]
        _drop(st, owner, bound, drop)
        keep = ~drop
        if not keep.any():
            return low, open_
        owner, pr, pc, lo, hi, bound = (x[keep] for x in (owner, pr, pc, lo, hi, bound))
        if len(owner) > cap:
            break
        wide = np.argmax(fr.col2[pc] * (hi - lo) ** 2, axis=1)
        rows = np.arange(len(owner))
        mid = 0.5 * (lo[rows, wide] + hi[rows, wide])
        lo2, hi2 = lo.copy(), hi.copy()
        hi[rows, wide] = mid
        lo2[rows, wide] = mid
        owner, pr, pc = (np.concatenate([x, x]) for x in (owner, pr, pc))
        lo, hi = np.concatenate([lo, lo2]), np.concatenate([hi, hi2])
        bound = np.concatenate([bound, bound])
    np.minimum.at(low, owner, bound)
    open_[owner] = True
    return low, open_
