"""The correct region of ``leg_clearance``: a certified subdivision of the design plane.

Two subdivisions.  :func:`_subdivide_hulls` (boxes of poses, and workspaces of at
most :data:`HULL_PIECES` segments): one item per (pair, piece), the pose eliminated
by convexity (:mod:`.clearance_qp`; its docstring and docs/derivation.md section
13, "The leg-clearance region by convexity").  :func:`_subdivide` (longer paths of
segments), items with pose cells, the steps below.  Both read the workspace through a
frame whose segments are first reduced to fewer of the same union of poses
(:func:`_union_of_pieces`: moves repeated along one axis-parallel line merged, equal
moves and points on other moves left out; the region depends on the poses alone, not
on how a path visits them).

The region is ``{d : h(d) <= 0}`` with ``h = min^2 - G(d)^2``, ``G(d)`` the
smallest distance between two legs' axes over the pairs and the poses.  Its
square is a minimum over *items* (a pair, a piece, a cell ``U`` of its pose
parameters) of ``g(d, u) = min over (s, t) in [0, 1]^2 of q``, with

    q(s, t; x) = |v|^2,  v = R1 alpha + r1 beta + (s - t) P(u),
    alpha = (1 - s) u_i - (1 - t) u_j,  beta = s w_i - t w_j,

``x = (R1, r1, u)`` and ``P(u) = start + M u`` (docs/derivation.md, "The
leg-clearance region").  Three facts, each proved there:

1. **Joint concavity.**  For fixed ``(s, t)``, ``q`` is a convex quadratic
   in ``x`` with Hessian ``2 J^T J``, ``J = [alpha, beta, (s - t) M]``, and
   ``J^T J <= diag(lambda)`` with ``lambda_k = n_k sum_l n_l`` (``n_k``
   bounds ``|J_k|`` over the square; Cauchy-Schwarz).  So ``g - sum_k
   lambda_k (x_k - c_k)^2`` is concave (a minimum of concave functions) and
   over a cell ``D x U`` of half-widths ``h``, ``g >= min over its vertices of
   g - sum_k lambda_k h_k^2``: an item proved ``>= min^2`` on ``D`` cannot
   change the sign of ``h`` there and is dropped; ``D`` with no item left is
   inner.  At the centre's closest points ``theta = (s0, t0, u0)``, ``q`` is
   convex in ``d``: its largest value over ``D`` is at a corner, and where it
   is below ``min^2`` every design of ``D`` is infeasible (outer).
2. **Gradients.**  ``q`` is strictly convex in ``(s, t)`` (modulus ``mu >= 2
   |d1 x d2|^2 / (|d1|^2 + |d2|^2)``, ``d1``, ``d2`` the legs), so the
   minimiser ``z*(x)`` is unique and ``g`` is C^1 with ``grad_d g = 2 [alpha
   . v, beta . v]`` at ``z*`` (Danskin).  From the variational inequalities
   at ``x`` and at the centre ``x0``, ``|z*(x) - z0| <= (|grad_z q(z0; x) -
   grad_z q(z0; x0)| + r0) / mu`` (``r0``: the centre's projected residual,
   the round-off of its closed form), and the bilinear ``alpha . v``,
   ``beta . v`` are enclosed over the cell by their first-order expansion.
   The difference quotients of ``h`` on ``D`` lie in the hull of the kept
   items' ``-grad_d g``: where it excludes zero in one coordinate, ``h`` is
   strictly monotone along it and the boundary is a graph, drawn by
   :mod:`.contour`'s sample lines (exact roots of the pointwise slack, chords
   within the tolerance).
3. **The pointwise slack** on a graph box is ``min^2`` minus the branch and
   bound of :mod:`.clearance_bnb` over the box's kept (pair, piece) items (the
   others are ``>= min^2`` on the box: the same sign), the axis items in closed
   form, to the width its roots need (``rate * WIDTH_SHARE * tolerance``, the
   box's ``|dh / d axis| >= rate``; at least :data:`REL` of ``min^2``) or a
   tenth of the slack (its sign), the subdivision's bounds over the box as
   priors (:func:`_on_keys`).

Boxes whose gradient hull holds zero in both coordinates are cut down to a
side of half the tolerance and judged at their centre.  A node cut hands its items'
values at its children's corners down (the four share 9 design points:
:func:`_child_vertices`), and an item whose step-1 bound on a child, from those
values and the parent's weights, is ``>= min^2`` is not handed to that child
(:func:`_child_lower`; docs/derivation.md section 13, step 7).  Floats, not
intervals: every bound is widened by ``64 eps`` times the square of the
problem's scale (as :mod:`.clearance_bnb`).
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .._types import Array, Ints
from ..errors import UnsupportedError
from ..problem import Problem
from ..progress import Progress
from .clearance_bnb import (
    Frame,
    _closest,
    clearance_frame,
    segment_grid,
    segment_values,
    smallest_of_items,
    squared_distances,
)
from .clearance_qp import hull_sides, hull_vertices
from .contour import (
    ContourStats,
    _as_polygons,
    _Graph,
    _graph_axes,
    _graph_polygons,
    _without_thin,
    quarters,
)

__all__ = ["REL", "clearance_region", "clearance_slack"]


#: Relative width of the pointwise squared clearance on the sample lines, at least.
REL = 1e-9
#: The progress line's share of the subdivision (the rest: the sample lines).
SUBDIVISION_SHARE = 0.4
#: Graph boxes whose sample lines one call of the contour engine draws at most (1024:
#: 0.95 times the CPU of 256 on the demo at the default tolerance, fewer and larger
#: calls of the slack), and (line, working-set key) items at most (the memory bound).
GRAPH_BATCH = 1024
GRAPH_ITEMS = 1 << 16
#: The share of the tolerance a root on a sample line may move by the pointwise slack's
#: width (the rest: the chords' half and the roots' bracket, :mod:`.contour`).
WIDTH_SHARE = 0.05
#: The sample lines' coarse step: the lines ``0, PREDICT, 2 PREDICT, ...`` of a graph box
#: are solved from its sides, the others first tried at their neighbours' interpolation
#: (:func:`.contour._predicted_roots`; 0: every line from the sides).
PREDICT = 8
#: Items (node, pair, piece, pose cell) one batch holds at most (the memory bound).
ITEM_LIMIT = 1 << 15
#: Merge the cells of one (node, pair, piece) none of which was dropped (:func:`_merge`).
MERGE = False
#: A pose cell is cut for the gradient where its share of the drift exceeds HEAVY times
#: the design box's.
HEAVY = 1.0
#: Workspaces of segments with at most this many pieces take the hulls' subdivision
#: (:func:`_subdivide_hulls`), longer paths the pose cells' (:func:`_subdivide`).
#: Measured at 1e-2 on random walks of 0.01-long moves (load 6): 10 moves 1.2 s CPU
#: with the hulls, 0.3 s with pose cells; 100 moves 9.4 and 2.0 s (short segments:
#: the pose cells' bounds are tight at once, the hulls' items cost 3 times more);
#: the demo's three long segments at the default tolerance 1.1 s and 6 s.
HULL_PIECES = 8
#: Evaluate the children's vertex values once per parent item (:func:`_child_vertices`).
SHARE_VERTICES = True
#: Reduce the segments to fewer of the same union of poses first (:func:`_union_of_pieces`:
#: repeated moves along one axis-parallel line, equal segments, points on other pieces).
UNION_PIECES = True
#: Depth of the quadtree at most (each level halves the boxes).
MAX_DEPTH = 60
#: The pointwise slack of a box searches each of its kept pose cells apart; False: per
#: kept (pair, piece), the hull of its kept cells (the poses outside are proved ``>=
#: min^2`` on the box; measured faster on the demo: fewer items a design).
CELLS = False

_SQ = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])  # design corners
_CUBE = np.array([[(c >> k) & 1 for k in range(3)] for c in range(8)], float)


@dataclass
class _Items:
    node: Ints
    pair: Ints
    piece: Ints
    lo: Array  #: (n, 3) pose cell
    hi: Array
    #: (n, 4, 2) or None: ``g`` at the node's design corners (:data:`_SQ`) and the pose
    #: cell's two ends (items on segments; NaN where not known yet): computed once per
    #: parent for its four children (:func:`_child_vertices`), which share 9 corners.
    vert: Array | None = None

    def take(self, sel: Any) -> _Items:
        vert = None if self.vert is None else self.vert[sel]
        return _Items(
            self.node[sel], self.pair[sel], self.piece[sel], self.lo[sel], self.hi[sel], vert
        )

    def __len__(self) -> int:
        return len(self.node)


class _Norms:
    """Per (pair, piece): the bounds ``n_k`` of ``|J_k|`` over the unit square."""

    def __init__(self, fr: Frame) -> None:
        i, j = fr.pairs[:, 0], fr.pairs[:, 1]
        u = fr.u
        nu = np.linalg.norm(u, axis=1)
        self.n_alpha = np.maximum(np.linalg.norm(u[i] - u[j], axis=1), np.maximum(nu[i], nu[j]))
        w = fr.w  # (pieces, legs, 3)
        nw = np.linalg.norm(w, axis=2)
        self.n_beta = np.maximum(
            np.linalg.norm(w[:, i] - w[:, j], axis=2), np.maximum(nw[:, i], nw[:, j])
        )  # (pieces, pairs)
        self.n_M = np.sqrt(fr.col2)  # (pieces, 3)
        self.nu, self.nw = nu, nw

    def lam(self, pair: Ints, piece: Ints) -> Array:
        """(n, 5) the concavity weights ``lambda`` of (R1, r1, u1, u2, u3)."""
        n = np.column_stack(
            [self.n_alpha[pair], self.n_beta[piece, pair], self.n_M[piece]]
        )  # (n, 5)
        out: Array = n * n.sum(axis=1, keepdims=True)
        return out


def _weights(
    norms: _Norms,
    it: _Items,
    s0: Array,
    t0: Array,
    dS: Array,
    dT: Array,
    ui: Array,
    uj: Array,
    wi: Array,
    wj: Array,
) -> Array:
    """(n, 5) the concavity weights ``lambda`` of (R1, r1, u1, u2, u3) over the square
    ``Z`` of ``(s, t)`` within ``dS``, ``dT`` of the centre's minimiser: every minimiser over
    the cell lies in ``Z``, so ``g = min over Z of q`` there, and ``|alpha|``,
    ``|beta|``, ``|s - t|`` (convex in ``(s, t)``) are bounded at ``Z``'s corners."""
    s_lo, s_hi = np.maximum(s0 - dS, 0.0), np.minimum(s0 + dS, 1.0)
    t_lo, t_hi = np.maximum(t0 - dT, 0.0), np.minimum(t0 + dT, 1.0)
    # |alpha|^2 and |beta|^2 from the directions' dot products (quadratic forms in (s,
    # t)), each widened by the expansion's rounding: at most 8 eps (|x_i| + |x_j|)^2.
    eps = np.finfo(float).eps
    uu_i, uu_j, u_ij = _dot(ui, ui), _dot(uj, uj), _dot(ui, uj)
    ww_i, ww_j, w_ij = _dot(wi, wi), _dot(wj, wj), _dot(wi, wj)
    slack_a = 8 * eps * (np.sqrt(uu_i) + np.sqrt(uu_j)) ** 2
    slack_b = 8 * eps * (np.sqrt(ww_i) + np.sqrt(ww_j)) ** 2
    na2 = np.zeros(len(s0))
    nb2 = np.zeros(len(s0))
    nst = np.zeros(len(s0))
    for s, t in ((s_lo, t_lo), (s_hi, t_lo), (s_lo, t_hi), (s_hi, t_hi)):
        a, b = 1 - s, 1 - t
        na2 = np.maximum(na2, a * a * uu_i - 2 * a * b * u_ij + b * b * uu_j)
        nb2 = np.maximum(nb2, s * s * ww_i - 2 * s * t * w_ij + t * t * ww_j)
        nst = np.maximum(nst, np.abs(s - t))
    na = np.sqrt(na2 + slack_a)
    nb = np.sqrt(nb2 + slack_b)
    # Round-off: the norms at the corners are computed in floats.
    n = np.empty((len(s0), 5))
    n[:, 0], n[:, 1] = na, nb
    n[:, 2:] = nst[:, None] * norms.n_M[it.piece]
    n *= 1 + 1e-12
    out: Array = n * n.sum(axis=1, keepdims=True)
    return out


def _dot(x: Array, y: Array) -> Array:
    """Row by row ``x . y`` of (n, 3) arrays."""
    out: Array = np.einsum("nk,nk->n", x, y)
    return out


def _norm(x: Array) -> Array:
    """Row by row ``|x|`` of an (n, 3) array."""
    out: Array = np.sqrt(np.einsum("nk,nk->n", x, x))
    return out


def _margin(fr: Frame, nodes: Array) -> Array:
    big = np.maximum(np.abs(nodes[:, [0, 2]]).max(axis=1), np.abs(nodes[:, [1, 3]]).max(axis=1))
    out: Array = 64 * np.finfo(float).eps * (fr.scale * (1.0 + 2.0 * big)) ** 2
    return out


def _general_bounds(
    fr: Frame, norms: _Norms, nodes: Array, it: _Items, m2: float = np.inf
) -> tuple[Array, Array, Array, Array, Array, NDArray[np.bool_], NDArray[np.bool_], Array]:
    """Per item: ``lower`` (g over the cell), ``upper`` (a bound of G^2 at every design of
    the node), the enclosure ``[glo, ghi]`` (n, 2) of ``grad_d g`` over the cell, and
    the concavity weights (n, 5) of :func:`_weights`, whether the pose cell is what
    widens the gradient most, whether the item is its pair's axis item on the cell,
    and ``g`` at the cell's vertices (:attr:`_Items.vert`; NaN on boxes).  The axis
    test only where ``lower < m2`` (elsewhere False: such items are dropped anyway).
    ``it.vert``'s known values are taken, not computed again."""
    n = len(it)
    box = nodes[it.node]
    cR, cr = 0.5 * (box[:, 0] + box[:, 2]), 0.5 * (box[:, 1] + box[:, 3])
    hR, hr = 0.5 * (box[:, 2] - box[:, 0]), 0.5 * (box[:, 3] - box[:, 1])
    uc = 0.5 * (it.lo + it.hi)
    hu = 0.5 * (it.hi - it.lo)
    margin = _margin(fr, nodes)[it.node]
    is_box = fr.is_box[it.piece]
    # 1. the centre's closest points; q at them over the node's corners.
    P = _centres(fr, it.piece, uc, not is_box.any())
    g0, s0, t0, _ = _closest(fr, cR, cr, it.pair, it.piece, P.T)
    i, j = fr.pairs[it.pair, 0], fr.pairs[it.pair, 1]
    ui, uj = fr.u[i], fr.u[j]
    wi, wj = fr.w[it.piece, i], fr.w[it.piece, j]
    alpha = (1 - s0)[:, None] * ui - (1 - t0)[:, None] * uj
    beta = s0[:, None] * wi - t0[:, None] * wj
    v0 = cR[:, None] * alpha + cr[:, None] * beta + (s0 - t0)[:, None] * P
    upper = np.full(n, -np.inf)
    for a, b in ((-1, -1), (1, -1), (-1, 1), (1, 1)):
        vc = v0 + (a * hR)[:, None] * alpha + (b * hr)[:, None] * beta
        upper = np.maximum(upper, np.einsum("nk,nk->n", vc, vc))
    upper = upper + margin
    # 2-3. the gradient: the minimiser's drift over the cell, then alpha.v and beta.v.
    d1 = P + cr[:, None] * wi - cR[:, None] * ui
    d2 = P + cr[:, None] * wj - cR[:, None] * uj
    nd1, nd2 = _norm(d1), _norm(d2)
    mh = (norms.n_M[it.piece] * hu).sum(axis=1)
    dl1 = norms.nu[i] * hR + norms.nw[it.piece, i] * hr + mh
    dl2 = norms.nu[j] * hR + norms.nw[it.piece, j] * hr + mh
    na, nb, nv = (_norm(x) for x in (alpha, beta, v0))
    dv = na * hR + nb * hr + np.abs(s0 - t0) * mh
    e1 = dl1 * nv + nd1 * dv + dl1 * dv
    e2 = dl2 * nv + nd2 * dv + dl2 * dv
    # The centre's projected residual (round-off of the closed form's minimiser).
    gs = 2 * np.einsum("nk,nk->n", d1, v0)
    gt = -2 * np.einsum("nk,nk->n", d2, v0)
    rs = np.where(s0 <= 0, np.maximum(-gs, 0), np.where(s0 >= 1, np.maximum(gs, 0), np.abs(gs)))
    rt = np.where(t0 <= 0, np.maximum(-gt, 0), np.where(t0 >= 1, np.maximum(gt, 0), np.abs(gt)))
    kappa = _norm(np.cross(d1, d2)) - (dl1 * nd2 + nd1 * dl2 + dl1 * dl2)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = 2 * np.maximum(kappa, 0) ** 2 / ((nd1 + dl1) ** 2 + (nd2 + dl2) ** 2)
        rho = (2 * np.hypot(e1, e2) + np.hypot(rs, rt) + margin) / mu
    # Both minimisers lie in the unit square: a drift of at most 1 per coordinate.
    ds = np.where(mu > 0, np.minimum(rho, 1.0), 1.0)
    # A coordinate at a side of the square stays there when q's partial derivative
    # along it points out of the square at every (s, t) within the drift and every x
    # of the cell (the minimiser's optimality condition forbids leaving the side).
    dS, dT = ds.copy(), ds.copy()
    # At a vertex of the square, convexity: the vertex is the minimiser wherever both
    # partial derivatives point out of the square (no drift at all).
    at_s, at_t = (s0 == 0) | (s0 == 1), (t0 == 0) | (t0 == 1)
    ps0 = 2 * (dl1 * nv + nd1 * dv + dl1 * dv) + margin
    pt0 = 2 * (dl2 * nv + nd2 * dv + dl2 * dv) + margin
    out_s = np.where(s0 == 0, gs - ps0 > 0, gs + ps0 < 0)
    out_t = np.where(t0 == 0, gt - pt0 > 0, gt + pt0 < 0)
    vertex = at_s & at_t & out_s & out_t
    dS[vertex] = 0.0
    dT[vertex] = 0.0
    dV = dv + dS * (nd1 + dl1) + dT * (nd2 + dl2)
    for _ in range(2):
        part_s = 2 * (dl1 * nv + nd1 * dV + dl1 * dV) + margin
        part_t = 2 * (dl2 * nv + nd2 * dV + dl2 * dV) + margin
        pin_s = ((s0 == 0) & (gs - part_s > 0)) | ((s0 == 1) & (gs + part_s < 0))
        pin_t = ((t0 == 0) & (gt - part_t > 0)) | ((t0 == 1) & (gt + part_t < 0))
        dS = np.where(pin_s, 0.0, dS)
        dT = np.where(pin_t, 0.0, dT)
        dV = dv + dS * (nd1 + dl1) + dT * (nd2 + dl2)
    da = norms.nu[i] * dS + norms.nu[j] * dT
    db = norms.nw[it.piece, i] * dS + norms.nw[it.piece, j] * dT
    # 4. the vertices' smallest g, minus the concavity gap.
    vmin = np.full(n, np.inf)
    vert = np.full((n, 4, 2), np.nan) if it.vert is None else it.vert.copy()
    known = ~is_box & ~np.isnan(vert).any(axis=(1, 2))
    for sel, corners in ((~is_box & ~known, _CUBE[:2]), (is_box, _CUBE)):
        idx = np.flatnonzero(sel)
        if not len(idx):
            continue
        nc = len(corners) * 4
        o = np.repeat(idx, nc)
        dc = np.tile(np.repeat(_SQ, len(corners), axis=0), (len(idx), 1))
        pc_ = np.tile(np.tile(corners, (4, 1)), (len(idx), 1))
        # The corners themselves (not lo + 1 * (hi - lo), which may round off them).
        R1 = np.where(dc[:, 0] > 0, box[o, 2], box[o, 0])
        r1 = np.where(dc[:, 1] > 0, box[o, 3], box[o, 1])
        u = np.where(pc_ > 0, it.hi[o], it.lo[o])
        if len(corners) == 2:
            g = segment_values(fr, R1, r1, it.pair[o], it.piece[o], u[:, 0])
            vert[idx] = g.reshape(len(idx), 4, 2)
        else:
            g, *_ = squared_distances(fr, R1, r1, it.pair[o], it.piece[o], u)
        vmin[idx] = g.reshape(len(idx), nc).min(axis=1)
    if known.all():
        vmin = vert.reshape(n, -1).min(axis=1)
    elif known.any():
        vmin[known] = vert[known].min(axis=(1, 2))
    lam = _weights(norms, it, s0, t0, dS, dT, ui, uj, wi, wj)
    h2 = np.column_stack([hR, hr, hu]) ** 2
    lower = vmin - (lam * h2).sum(axis=1) - margin
    # The closest-point vector itself, v* = the point of the parallelogram {v(z, x)} nearest
    # the origin, moves by at most sqrt(delta (|a| + |b|)) when the parallelogram moves by
    # delta (Hausdorff; the two projections' optimality conditions), often far less than
    # the drift bound's change of v over every z within the drift.
    delta = (norms.n_alpha[it.pair] * hR + norms.n_beta[it.piece, it.pair] * hr + mh) * (
        1 + 1e-12
    ) + margin
    dVstar = np.minimum(dV, np.sqrt(delta * (2 * nv + delta)) * (1 + 1e-12) + margin)
    grad = np.empty((n, 2, 2))  # (item, lo/hi, coordinate)
    for k, (x, dx) in enumerate(((alpha, da), (beta, db))):
        mid = 2 * np.einsum("nk,nk->n", x, v0)
        rad = 2 * (dx * nv + _norm(x) * dVstar + dx * dVstar) + margin
        grad[:, 0, k] = mid - rad
        grad[:, 1, k] = mid + rad
    # The pose's share of the minimiser's drift outweighs the design's: the gradient
    # needs a finer pose cell.
    heavy = ((dS > 0) | (dT > 0)) & (mh > HEAVY * (norms.nu[i] * hR + norms.nw[it.piece, i] * hr))
    # Pinned at a vertex with s = t: the item is the pair's AA (s = t = 0) or BB (1)
    # distance on the whole cell, which an axis item of the node carries exactly.
    # Only where it matters: an item with lower >= min^2 is dropped whatever it is.
    same = np.zeros(n, bool)
    low = lower < m2
    r = np.flatnonzero(low)
    if 2 * len(r) > n:  # most items: on all of them (no copies), then masked
        pinned = _pinned(fr, box, it, uc, hu, hR, hr, margin, (ui, uj, wi, wj, d1, d2))
        same = low & ((vertex & (s0 == t0)) | pinned)
    elif len(r):
        sub = _Items(it.node[r], it.pair[r], it.piece[r], it.lo[r], it.hi[r])
        legs = (ui[r], uj[r], wi[r], wj[r], d1[r], d2[r])
        pinned = _pinned(fr, box[r], sub, uc[r], hu[r], hR[r], hr[r], margin[r], legs)
        same[r] = (vertex[r] & (s0[r] == t0[r])) | pinned
    del g0
    return lower, upper, grad[:, 0], grad[:, 1], lam, heavy, same, vert


def _pinned(
    fr: Frame,
    box: Array,
    it: _Items,
    uc: Array,
    hu: Array,
    hR: Array,
    hr: Array,
    margin: Array,
    legs: tuple[Array, Array, Array, Array, Array, Array] | None = None,
) -> NDArray[np.bool_]:
    """Whether the closest points are the joints ``A_i``, ``A_j`` (or ``B_i``, ``B_j``)
    at every ``x`` of the item's cell, by the exact range of the partial derivatives
    at that vertex of the square.

    At ``(s, t) = (0, 0)``, ``v = R1 (u_i - u_j)`` and ``dq/ds = 2 R1 d1 . du``,
    ``dq/dt = -2 R1 d2 . du`` (``du = u_i - u_j``, ``d1``, ``d2`` the legs): with
    ``R1 >= 0`` on the cell and ``d1 . du >= 0 >= d2 . du`` (affine in ``x``: exact
    ranges over the cell from its centre and half-widths), ``q`` (convex in ``(s, t)``)
    cannot decrease into the square from the vertex, which is its minimiser.  At
    ``(1, 1)``, ``v = r1 (w_i - w_j)``: ``r1 >= 0`` and ``d1 . dw <= 0 <= d2 . dw``.
    """
    segments = not fr.is_box[it.piece].any()
    if legs is None:
        i, j = fr.pairs[it.pair, 0], fr.pairs[it.pair, 1]
        cR, cr = 0.5 * (box[:, 0] + box[:, 2]), 0.5 * (box[:, 1] + box[:, 3])
        ui, uj = fr.u[i], fr.u[j]
        wi, wj = fr.w[it.piece, i], fr.w[it.piece, j]
        P = _centres(fr, it.piece, uc, segments)
        d1 = P + cr[:, None] * wi - cR[:, None] * ui
        d2 = P + cr[:, None] * wj - cR[:, None] * uj
    else:
        ui, uj, wi, wj, d1, d2 = legs
    out = np.zeros(len(it), bool)
    for dv, lo_side, bb in ((ui - uj, box[:, 0], False), (wi - wj, box[:, 1], True)):
        # The pose's share of the range, the same for both legs: |M^T dv| . hu (on
        # segments M's one column).
        if segments:
            pose = np.abs(np.einsum("nk,nk->n", fr.M[it.piece, :, 0], dv)) * hu[:, 0]
        else:
            pose = (np.abs(np.einsum("nkc,nk->nc", fr.M[it.piece], dv)) * hu).sum(axis=1)
        ends = []
        for ul, wl, d in ((ui, wi, d1), (uj, wj, d2)):
            c = np.einsum("nk,nk->n", d, dv)
            rad = (
                np.abs(np.einsum("nk,nk->n", ul, dv)) * hR
                + np.abs(np.einsum("nk,nk->n", wl, dv)) * hr
                + pose
            ) * (1 + 1e-12) + margin
            ends.append((c - rad, c + rad))
        (lo1, hi1), (lo2, hi2) = ends
        if bb:
            out |= (lo_side >= 0) & (hi1 <= 0) & (lo2 >= 0)
        else:
            out |= (lo_side >= 0) & (lo1 >= 0) & (hi2 <= 0)
    return out


def _centres(fr: Frame, piece: Ints, u: Array, segments: bool) -> Array:
    """(n, 3) the platform centres ``P(u) = start + M u`` of the items (``segments``:
    every piece a segment, ``M``'s one column alone: the same values, the other
    columns' products being zeros)."""
    if segments:
        out: Array = fr.start[piece] + fr.M[piece, :, 0] * u[:, :1]
    else:
        out = fr.start[piece] + np.einsum("nkc,nc->nk", fr.M[piece], u)
    return out


#: The pose-free items of every pair: its base joints (AA) and platform joints (BB).
AA, BB = -1, -2


def _bounds(
    fr: Frame, norms: _Norms, nodes: Array, it: _Items, m2: float = np.inf
) -> tuple[Array, Array, Array, Array, Array, NDArray[np.bool_], NDArray[np.bool_], Array]:
    """:func:`_general_bounds` for the items on a piece; exact for the axis items
    (``piece`` :data:`AA`: ``g = R1^2 |u_i - u_j|^2``; :data:`BB`: ``r1^2 |w_i - w_j|^2``,
    the same on every piece: a rotation keeps the distance)."""
    n = len(it)
    lower, upper = np.empty(n), np.empty(n)
    glo, ghi = np.empty((n, 2)), np.empty((n, 2))
    lam = np.zeros((n, 5))
    heavy = np.zeros(n, bool)
    same = np.zeros(n, bool)
    vert = np.full((n, 4, 2), np.nan)
    gen = it.piece >= 0
    if gen.any():
        out = _general_bounds(fr, norms, nodes, it.take(gen), m2)
        lower[gen], upper[gen], glo[gen], ghi[gen], lam[gen], heavy[gen], same[gen] = out[:7]
        vert[gen] = out[7]
    ax = np.flatnonzero(~gen)
    if len(ax):
        i, j = fr.pairs[it.pair[ax], 0], fr.pairs[it.pair[ax], 1]
        bb = it.piece[ax] == BB
        c2 = np.where(
            bb,
            np.einsum("nk,nk->n", fr.w[0, i] - fr.w[0, j], fr.w[0, i] - fr.w[0, j]),
            np.einsum("nk,nk->n", fr.u[i] - fr.u[j], fr.u[i] - fr.u[j]),
        )
        box = nodes[it.node[ax]]
        lo_x = np.where(bb, box[:, 1], box[:, 0])
        hi_x = np.where(bb, box[:, 3], box[:, 2])
        a_lo = np.where(lo_x > 0, lo_x, np.where(hi_x < 0, -hi_x, 0.0))
        a_hi = np.maximum(np.abs(lo_x), np.abs(hi_x))
        margin = _margin(fr, nodes)[it.node[ax]]
        lower[ax] = a_lo**2 * c2 - margin
        upper[ax] = a_hi**2 * c2 + margin
        k = bb.astype(np.int64)
        glo[ax] = 0.0
        ghi[ax] = 0.0
        glo[ax, k] = 2 * lo_x * c2 - margin
        ghi[ax, k] = 2 * hi_x * c2 + margin
    return lower, upper, glo, ghi, lam, heavy, same, vert


@dataclass
class _Found:
    inner: list[Array]
    small: list[Array]
    graph: list[tuple[Array, Ints, NDArray[np.bool_], Ints, Array]]
    #: per batch of graph boxes: each box's number of keys, the keys (a (pair, piece)
    #: ``pair * pieces + piece``; an axis item ``pairs * pieces + 2 * pair + (0 AA, 1 BB)``)
    #: their pose cells (lo, hi) and the lower bounds of their squared clearance there
    keys: list[tuple[Ints, Ints, Array, Array, Array]]
    #: per batch of graph boxes: a lower bound of ``|dh / d axis|`` over each box
    rate: list[Array]
    #: per batch of small boxes: their working sets, as ``keys``
    small_keys: list[tuple[Ints, Ints, Array, Array, Array]]


def _piece_items(fr: Frame) -> tuple[Ints, Ints, Array, Array]:
    """One item per (pair, piece): its pair, piece and pose cell (a segment's ``lambda``
    in [0, 1]; a box's cell the whole box)."""
    n_pairs, n_pieces = len(fr.pairs), len(fr.is_box)
    pr = np.repeat(np.arange(n_pairs, dtype=np.int64), n_pieces)
    pc = np.tile(np.arange(n_pieces, dtype=np.int64), n_pairs)
    lo = np.zeros((len(pr), 3))
    hi = np.zeros((len(pr), 3))
    hi[:, 0] = 1.0
    hi[fr.is_box[pc]] = 1.0
    return pr, pc, lo, hi


#: ``prune(nodes, items) -> (items, lower, glo, ghi, outer, extra)``: the items kept
#: (those that may reach below ``min^2`` on their node, on nodes not outer), their
#: lower bounds and gradient bounds of ``g``, the nodes proved outer, and what the
#: engine's ``split`` needs of the kept items.
_Prune = Callable[[Array, "_Items"], tuple["_Items", Array, Array, Array, NDArray[np.bool_], Any]]
#: ``split(nodes, items, lower, going, extra) -> (items, live)``: the items of the nodes
#: cut (``going``), in their parent's numbering, that the four children inherit, and
#: ``live`` (n, 4) or None: which of the four children each may reach below ``min^2``
#: in (the others are proved ``>= min^2`` there and not handed down).
_Split = Callable[
    [Array, "_Items", Array, NDArray[np.bool_], Any],
    tuple["_Items", NDArray[np.bool_] | None],
]


def _quadtree(
    fr: Frame,
    items: _Items,
    bounds: tuple[float, float, float, float],
    tol: float,
    stats: ContourStats,
    progress: Progress | None,
    prune: _Prune,
    split: _Split,
) -> _Found:
    """The quadtree both engines share (the module's steps 1-2): the stack, the depth
    guard, the per-round counters, the inner, graph and small box decisions and the
    batches of children; ``prune`` bounds each node's items, ``split`` hands the
    items of the nodes cut to their children.  ``progress(share, text)``: the share
    of the rectangle's area decided (inner, outer, graph or small boxes)."""
    found = _Found([], [], [], [], [], [])
    small_side = 0.5 * tol
    chord = 0.5 * tol
    n_pairs, n_pieces = len(fr.pairs), len(fr.is_box)
    root = np.array([bounds], float)
    stack: list[tuple[Array, _Items, int]] = [(root, items, 0)]
    total = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    decided = 0.0
    while stack:
        nodes, it, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise UnsupportedError(
                "leg_clearance: the region's subdivision went deeper than "
                f"{MAX_DEPTH} levels (a tolerance too fine for this problem?)"
            )
        stats.rounds += 1
        N = len(nodes)
        stats.evaluations += len(it)
        it, lower, glo, ghi, outer, extra = prune(nodes, it)
        count = np.bincount(it.node, minlength=N)
        inner = (count == 0) & ~outer
        stats.outer += int(outer.sum())
        stats.inner += int(inner.sum())
        if inner.any():
            found.inner.append(nodes[inner])
        open_ = ~inner & ~outer
        if progress is not None:
            decided += _area(nodes[~open_])
        if not open_.any():
            continue
        # The hull of h's gradient (h = m^2 - g: minus g's) over each node's items.
        hlo = np.full((N, 2), np.inf)
        hhi = np.full((N, 2), -np.inf)
        for k in (0, 1):
            np.minimum.at(hlo[:, k], it.node, -ghi[:, k])
            np.maximum.at(hhi[:, k], it.node, -glo[:, k])
        graph, axis, inc, lines, slope, rate = _graph_axes(hlo, hhi, nodes, open_, chord)
        if graph.any():
            stats.graph += int(graph.sum())
            found.graph.append((nodes[graph], axis[graph], inc[graph], lines[graph], slope[graph]))
            found.rate.append(rate[graph])
            found.keys.append(_working_set(it, lower, graph, n_pairs, n_pieces))
        rest = open_ & ~graph
        widths = np.maximum(nodes[:, 2] - nodes[:, 0], nodes[:, 3] - nodes[:, 1])
        tiny = rest & (widths <= small_side)
        if tiny.any():
            found.small.append(nodes[tiny])
            found.small_keys.append(_working_set(it, lower, tiny, n_pairs, n_pieces))
            stats.small += int(tiny.sum())
        cut = rest & ~tiny
        if progress is not None:
            decided += _area(nodes[open_ & ~cut])
            open_now = sum(len(f[0]) for f in stack) + 4 * int(cut.sum())
            progress(min(1.0, decided / total), f"{open_now} design boxes open")
        if not cut.any():
            continue
        # Four children per node cut; each inherits its parent's items (``split``).
        sel = np.flatnonzero(cut)
        new_index = np.full(N, -1, np.int64)
        new_index[sel] = np.arange(len(sel))
        halves, live = split(nodes, it, lower, cut[it.node], extra)
        kids = quarters(nodes[sel])
        base = 4 * new_index[halves.node]
        # Each item handed to each of the four children it may reach below min^2 in
        # (``live``), in the children's order: one gather of the halves' arrays.
        node4 = (base[:, None] + np.arange(4)).ravel()
        pick = np.arange(len(node4)) if live is None else np.flatnonzero(live.ravel())
        pick = pick[np.argsort(node4[pick], kind="stable")]
        src = pick // 4
        vert = None
        if halves.vert is not None:
            # ``split``'s per child values (n, 4 children, ...): in the children's order.
            vert = halves.vert.reshape(-1, *halves.vert.shape[2:])[pick]
        child = _Items(
            node4[pick], halves.pair[src], halves.piece[src], halves.lo[src], halves.hi[src], vert
        )
        # Batches of at most ITEM_LIMIT items (whole nodes each, a node's items may
        # exceed it alone): the memory bound, depth first.
        starts = np.searchsorted(child.node, np.arange(len(kids) + 1))
        batch = starts[:-1] // ITEM_LIMIT
        cuts = np.flatnonzero(np.diff(batch)) + 1
        for a0, b0 in zip(
            np.concatenate([[0], cuts]), np.concatenate([cuts, [len(kids)]]), strict=True
        ):
            part = child.take(slice(starts[a0], starts[b0]))
            part.node = part.node - a0
            stack.append((kids[a0:b0], part, depth + 1))
    return found


def _child_vertices(
    fr: Frame,
    nodes: Array,
    it: _Items,
    vert: Array,
    rows: Ints,
    widest: Ints,
    mid: Array,
) -> Array:
    """``g`` at the design corners and pose ends of the four children of each item
    (:attr:`_Items.vert`, (n + len(rows), 4 children, 4, 2), NaN where not known), the
    items ``it`` of the nodes cut (``vert`` their values at the node's corners) followed
    by the upper halves of the pose cells ``rows`` halved at ``mid`` along ``widest``
    (the first halves keep their row, with ``hi = mid``; :func:`_subdivide`'s split).

    The four children (:func:`~.contour.quarters`) share the 3 x 3 grid of the node's
    corners, edge midpoints and centre: the node's 4 corners are known, the other 5
    points are evaluated once for the four children (and, for a cell halved, the 9 at
    its midpoint), instead of 16 corners a pose end in the children.  The midpoints are
    the children's corners to the bit (``0.5 * (x0 + x1)``, as ``quarters``)."""
    n = len(it)
    box = nodes[it.node]
    X = np.stack([box[:, 0], 0.5 * (box[:, 0] + box[:, 2]), box[:, 2]], axis=1)
    Y = np.stack([box[:, 1], 0.5 * (box[:, 1] + box[:, 3]), box[:, 3]], axis=1)
    grid = np.full((n, 3, 3, 3), np.nan)  # (item, gx, gy, pose end: lo, mid, hi)
    for c in range(4):
        bx, by = c & 1, c >> 1
        grid[:, 2 * bx, 2 * by, 0] = vert[:, c, 0]
        grid[:, 2 * bx, 2 * by, 2] = vert[:, c, 1]
    seg = (it.piece >= 0) & ~fr.is_box[np.maximum(it.piece, 0)] & ~np.isnan(vert).any(axis=(1, 2))
    halved = np.zeros(n, bool)
    halved[rows] = True
    ok_half = np.zeros(n, bool)
    ok_half[rows] = widest == 0
    mid_of = np.zeros(n)
    mid_of[rows] = mid
    # A segment's cell is halved along its one parameter; any other cut: not shared.
    seg &= ~halved | ok_half
    # The 5 new points of the 3 x 3 grid at both pose ends, and for a cell halved the 9
    # at its midpoint: each item's directions gathered once (segment_grid).
    odd = [(gx, gy) for gx in range(3) for gy in range(3) if gx % 2 or gy % 2]
    gx = np.array([p[0] for p in odd for _ in (0, 2)])
    gy = np.array([p[1] for p in odd for _ in (0, 2)])
    ge = np.array([e for _ in odd for e in (0, 2)])
    idx = np.flatnonzero(seg)
    if len(idx):
        lam = np.where(ge[None] == 0, it.lo[idx, :1], it.hi[idx, :1])
        g = segment_grid(fr, X[idx][:, gx], Y[idx][:, gy], it.pair[idx], it.piece[idx], lam)
        grid[idx[:, None], gx[None], gy[None], ge[None]] = g
    idx_h = np.flatnonzero(seg & halved)
    if len(idx_h):
        hx = np.repeat(np.arange(3), 3)
        hy = np.tile(np.arange(3), 3)
        lam = np.broadcast_to(mid_of[idx_h, None], (len(idx_h), 9))
        g = segment_grid(fr, X[idx_h][:, hx], Y[idx_h][:, hy], it.pair[idx_h], it.piece[idx_h], lam)
        grid[idx_h[:, None], hx[None], hy[None], 1] = g
    grid[~seg] = np.nan
    # Each child's corner c at the grid point (cx + (c & 1), cy + (c >> 1)).
    child, corner = np.arange(4)[:, None], np.arange(4)[None, :]
    cells = grid[:, (child & 1) + (corner & 1), (child >> 1) + (corner >> 1)]  # (n, 4, 4, 3)
    out = np.empty((n + len(rows), 4, 4, 2))
    out[:n, :, :, 0] = cells[..., 0]
    out[:n, :, :, 1] = np.where(halved[:, None, None], cells[..., 1], cells[..., 2])
    out[n:] = cells[rows][..., 1:]
    return out


def _child_lower(fr: Frame, nodes: Array, it: _Items, lam: Array) -> Array:
    """(n, 4) step 1's lower bound of each item over each of its node's four children,
    from :func:`_child_vertices`' values (``it.vert``, per child) and the parent's
    concavity weights ``lam`` (n, 5); NaN where a vertex value is not known.

    Valid on a child: its cell lies in the parent's, where every minimiser lies in the
    square ``Z`` the weights were taken over, so ``g - sum_k lam_k (x_k - c_k)^2`` is
    concave there too (any centre ``c``: the child's), at least its smallest value at the
    child's vertices; with the children's half-widths (a quarter of the node's sides, the
    pose cell's own) and the parent's margin (at least the child's)."""
    assert it.vert is not None
    box = nodes[it.node]
    h2 = np.column_stack([(0.25 * (box[:, 2:] - box[:, :2])) ** 2, (0.5 * (it.hi - it.lo)) ** 2])
    gap = (lam * h2).sum(axis=1) * (1 + 1e-12) + _margin(fr, nodes)[it.node]
    out: Array = it.vert.min(axis=(2, 3)) - gap[:, None]
    return out


def _outer(N: int, node: Ints, upper: Array, m2: float) -> NDArray[np.bool_]:
    """The nodes (of ``N``) proved outer: an item's upper bound below ``min^2``."""
    node_upper = np.full(N, np.inf)
    np.minimum.at(node_upper, node, upper)
    out: NDArray[np.bool_] = node_upper < m2
    return out


def _subdivide(
    fr: Frame,
    m2: float,
    bounds: tuple[float, float, float, float],
    tol: float,
    stats: ContourStats,
    progress: Progress | None = None,
) -> _Found:
    """The quadtree (the module's steps 1-2) on pose cells: :func:`_quadtree` with
    :func:`_bounds`; ``progress(share, text)``: the share of the rectangle's area
    decided (inner, outer, graph or small boxes)."""
    norms = _Norms(fr)
    n_pairs, n_pieces = len(fr.pairs), len(fr.is_box)
    pr, pc, lo, hi = _piece_items(fr)
    axis_pr = np.repeat(np.arange(n_pairs, dtype=np.int64), 2)
    axis_pc = np.tile(np.array([AA, BB], np.int64), n_pairs)
    pr = np.concatenate([pr, axis_pr])
    pc = np.concatenate([pc, axis_pc])
    lo = np.concatenate([lo, np.zeros((2 * n_pairs, 3))])
    hi = np.concatenate([hi, np.zeros((2 * n_pairs, 3))])

    def prune(
        nodes: Array, it: _Items
    ) -> tuple[_Items, Array, Array, Array, NDArray[np.bool_], Any]:
        lower, upper, glo, ghi, lam, heavy, same, vert = _bounds(fr, norms, nodes, it, m2)
        outer = _outer(len(nodes), it.node, upper, m2)
        keep = (lower < m2) & ~outer[it.node] & ~same
        if MERGE:
            group = (it.node * n_pairs + it.pair) * n_pieces + it.piece
            before = np.unique(group, return_counts=True)
        # The values handed down are in ``vert`` (the bounds' copy): not taken again.
        it = _Items(it.node, it.pair, it.piece, it.lo, it.hi)
        it, glo, ghi, lam = it.take(keep), glo[keep], ghi[keep], lam[keep]
        lower, heavy, vert = lower[keep], heavy[keep], vert[keep]
        if MERGE:
            it, glo, ghi, lam = _merge(it, glo, ghi, lam, group[keep], before)
            vert = np.full((len(it), 4, 2), np.nan)
        return it, lower, glo, ghi, outer, (lam, heavy, vert)

    def split(
        nodes: Array, it: _Items, lower: Array, going: NDArray[np.bool_], extra: Any
    ) -> tuple[_Items, NDArray[np.bool_] | None]:
        # The items' pose cells are halved where their concavity gap outweighs the
        # children's design gap.
        lam, heavy, vert = extra
        it, lam, lower, heavy = it.take(going), lam[going], lower[going], heavy[going]
        vert = vert[going]
        box = nodes[it.node]
        hd = 0.25 * (box[:, 2:] - box[:, :2]) ** 2 / 4  # the children's half-widths squared
        design_gap = (lam[:, :2] * hd).sum(axis=1)
        hu2 = (0.5 * (it.hi - it.lo)) ** 2 * lam[:, 2:]
        widest = np.argmax(hu2, axis=1)
        # Only where the pose's share of the gap keeps the item from being dropped.
        pose_gap = hu2.sum(axis=1)
        halve = ((hu2.max(axis=1) > design_gap) & (lower + pose_gap >= m2)) | heavy
        rows = np.flatnonzero(halve)
        mid = 0.5 * (it.lo[rows, widest[rows]] + it.hi[rows, widest[rows]])
        # The items, then the upper halves of the cells ``rows`` (the first halves keep
        # their row, with ``hi = mid``).
        lo = np.concatenate([it.lo, it.lo[rows]])
        hi = np.concatenate([it.hi, it.hi[rows]])
        hi[rows, widest[rows]] = mid
        lo[len(it) + np.arange(len(rows)), widest[rows]] = mid
        out = _Items(
            np.concatenate([it.node, it.node[rows]]),
            np.concatenate([it.pair, it.pair[rows]]),
            np.concatenate([it.piece, it.piece[rows]]),
            lo,
            hi,
        )
        if not SHARE_VERTICES:
            return out, None
        out.vert = _child_vertices(fr, nodes, it, vert, rows, widest[rows], mid)
        low = _child_lower(fr, nodes, out, np.concatenate([lam, lam[rows]]))
        with np.errstate(invalid="ignore"):
            return out, ~(low >= m2)  # NaN (not known): kept

    items = _Items(np.zeros(len(pr), np.int64), pr, pc, lo, hi)
    return _quadtree(fr, items, bounds, tol, stats, progress, prune, split)


class _SideNorms:
    """Per pair and hull (0: ``s >= t``, 1: ``s <= t``): the bounds ``n_alpha``,
    ``n_beta`` of ``|alpha|``, ``|beta|`` over the hull's points (pairs, 2), and the
    joints' direction norms of each pair's legs."""

    def __init__(self, fr: Frame) -> None:
        i, j = fr.pairs[:, 0], fr.pairs[:, 1]
        u, w = fr.u, fr.w[0] if len(fr.w) else np.zeros((len(fr.u), 3))
        nu = np.linalg.norm(u, axis=1)
        nw = np.linalg.norm(w, axis=1)  # a rotation keeps the norms: any piece's
        du = np.linalg.norm(u[i] - u[j], axis=1)
        dw = np.linalg.norm(w[i] - w[j], axis=1)
        # The hull s >= t: A_i - A_j (alpha = u_i - u_j, beta = 0), B_i - B_j (0,
        # w_i - w_j), B_i(P) - A_j (-u_j, w_i); s <= t: A_i - B_j(P) (u_i, -w_j).
        self.alpha = np.column_stack([np.maximum(du, nu[j]), np.maximum(du, nu[i])])
        self.beta = np.column_stack([np.maximum(dw, nw[i]), np.maximum(dw, nw[j])])
        self.nu_i, self.nu_j = nu[i], nu[j]
        self.nw_i, self.nw_j = nw[i], nw[j]


def _hull_bounds(
    fr: Frame, sn: _SideNorms, nodes: Array, it: _Items, m2: float
) -> tuple[Array, Array, Array, Array]:
    """:func:`_piece_bounds` of the items on segments and of those on boxes."""
    n = len(it)
    lower, upper = np.empty((n, 2)), np.empty((n, 2))
    glo, ghi = np.empty((n, 2, 2)), np.empty((n, 2, 2))
    on_box = fr.is_box[it.piece]
    for sel, corners in ((~on_box, 2), (on_box, 8)):
        if sel.any():
            out = _piece_bounds(fr, sn, nodes, it.take(sel), m2, corners)
            lower[sel], upper[sel], glo[sel], ghi[sel] = out
    return lower, upper, glo, ghi


def _piece_bounds(
    fr: Frame, sn: _SideNorms, nodes: Array, it: _Items, m2: float, corners: int
) -> tuple[Array, Array, Array, Array]:
    """Per item (a pair on a whole segment, ``corners = 2``, or box, 8) and hull (n,
    2): ``lower`` (its smallest
    squared clearance over the node, step 1 of :func:`_subdivide_hulls`), ``upper``
    (at most that at every design of the node), and the enclosure ``[glo, ghi]`` (n, 2,
    2) of its gradient in ``(R1, r1)`` over the node (infinite where not proved)."""
    n = len(it)
    box = nodes[it.node]
    cR, cr = 0.5 * (box[:, 0] + box[:, 2]), 0.5 * (box[:, 1] + box[:, 3])
    hR, hr = 0.5 * (box[:, 2] - box[:, 0]), 0.5 * (box[:, 3] - box[:, 1])
    margin = _margin(fr, nodes)[it.node]
    # The hulls at the centre, exactly (clearance_qp); their points at the corners.
    hulls = _hulls(corners)
    V0 = hull_vertices(corners, fr.u, fr.w, fr.start, fr.M, fr.pairs, cR, cr, it.pair, it.piece)
    best0, low0, theta0 = hull_sides(V0)
    A, B = _coefficients(fr, it, corners)  # V_k = R1 A_k + r1 B_k + C_k
    # 1. the dual bound, held over the node: with n0 the centre's best point of a hull,
    # every point v of the hull at a design d has n0 . v >= min_k n0 . V_k(d), affine
    # in d: at least its centre value minus |n0 . A_k| hR + |n0 . B_k| hr.
    v0 = theta0 @ V0  # (n, 2, 3)
    nv = np.sqrt(np.sum(v0 * v0, axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        n0 = np.where(nv[..., None] > 0, v0 / nv[..., None], 0.0)
    at0 = n0 @ V0.transpose(0, 2, 1)  # (n, 2, 6)
    slope = (
        np.abs(n0 @ A.transpose(0, 2, 1)) * hR[:, None, None]
        + np.abs(n0 @ B.transpose(0, 2, 1)) * hr[:, None, None]
    )
    size = (
        np.sqrt(np.sum(V0 * V0, axis=2)).max(axis=1)
        + np.sqrt(np.sum(A * A, axis=2)).max(axis=1) * hR
        + np.sqrt(np.sum(B * B, axis=2)).max(axis=1) * hr
    )
    reach = np.full((n, 2), np.inf)
    for h, pts in enumerate(hulls):
        reach[:, h] = (at0[:, h, pts] - slope[:, h, pts] * (1 + 1e-12)).min(axis=1)
    n0_norm = np.sqrt(np.sum(n0 * n0, axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        reach = reach / n0_norm - 32 * np.finfo(float).eps * size[:, None]
    lower = np.where(nv > 0, np.maximum(reach, 0.0) ** 2, 0.0) - margin[:, None]
    # Where that leaves a hull below min^2, the sharper bound by concavity in the
    # design: g - sum lambda_k (d_k - c_k)^2 is concave on the node (lambda from
    # the bounds of |alpha|, |beta| over the hull), so g is at least its smallest
    # exact value at the node's corners (their dual bounds) minus sum lambda_k h_k^2.
    nA, nB = sn.alpha[it.pair], sn.beta[it.pair]  # (n, 2)
    doubt = np.flatnonzero((lower < m2).any(axis=1))
    if len(doubt):
        bx = box[doubt]
        R = np.concatenate([bx[:, 0] + c[0] * (bx[:, 2] - bx[:, 0]) for c in _SQ])
        r = np.concatenate([bx[:, 1] + c[1] * (bx[:, 3] - bx[:, 1]) for c in _SQ])
        pr, pc = np.tile(it.pair[doubt], 4), np.tile(it.piece[doubt], 4)
        _, low_c, _ = hull_sides(
            hull_vertices(corners, fr.u, fr.w, fr.start, fr.M, fr.pairs, R, r, pr, pc)
        )
        a_, b_ = nA[doubt], nB[doubt]
        hR2, hr2 = (hR[doubt] ** 2)[:, None], (hr[doubt] ** 2)[:, None]
        gap = (a_ * (a_ + b_) * hR2 + b_ * (a_ + b_) * hr2) * (1 + 1e-12)
        sharp = low_c.reshape(4, len(doubt), 2).min(axis=0) - gap - margin[doubt, None]
        lower[doubt] = np.maximum(lower[doubt], sharp)
    # 2. the centre's best point, held: q is convex in the design, largest at a corner.
    upper = np.zeros((n, 2))
    for c in _SQ:
        dR = (2 * c[0] - 1) * hR
        dr = (2 * c[1] - 1) * hr
        vc = v0 + dR[:, None, None] * (theta0 @ A) + dr[:, None, None] * (theta0 @ B)
        upper = np.maximum(upper, np.sum(vc * vc, axis=2))
    upper = upper + margin[:, None]
    glo = np.full((n, 2, 2), -np.inf)
    ghi = np.full((n, 2, 2), np.inf)
    if corners == 2:
        _drift_gradients(fr, sn, it, V0, theta0, v0, nv, best0, low0, hR, hr, margin, glo, ghi)
    else:
        _pin_box_faces(it, V0, theta0, v0, nv, A, B, hR, hr, margin, glo, ghi)
    _pin_vertices(V0, theta0, A, B, hulls, hR, hr, margin, glo, ghi)
    return lower, upper, glo, ghi


def _drift_gradients(
    fr: Frame,
    sn: _SideNorms,
    it: _Items,
    V0: Array,
    theta0: Array,
    v0: Array,
    nv: Array,
    best0: Array,
    low0: Array,
    hR: Array,
    hr: Array,
    margin: Array,
    glo: Array,
    ghi: Array,
) -> None:
    """Step 3 of :func:`_subdivide_hulls` on segments (in place)."""
    nA, nB = sn.alpha[it.pair], sn.beta[it.pair]
    # 3. the gradient: the minimiser z = (s, t, mu) of |L z + c|^2 over each hull's
    # polytope drifts by at most Dz over the node (strong convexity, sigma_min(L)).
    L0 = np.stack([V0[:, 2] - V0[:, 0], V0[:, 1] - V0[:, 2], V0[:, 3] - V0[:, 2]], axis=2)
    sv = np.linalg.svd(L0, compute_uv=False)
    L_max = sv[:, 0] * (1 + 1e-12)
    sigma0 = sv[:, -1] - 16 * np.finfo(float).eps * sv[:, 0]
    i_n, j_n = sn.nu_i[it.pair], sn.nu_j[it.pair]
    iw, jw = sn.nw_i[it.pair], sn.nw_j[it.pair]
    dL = np.hypot(i_n * hR + iw * hr, j_n * hR + jw * hr) * (1 + 1e-12)
    dv = (nA * hR[:, None] + nB * hr[:, None]) * (1 + 1e-12)  # (n, 2)
    eps_ = np.maximum(best0 - low0, 0.0) + margin[:, None]
    # In the norm |L0 z|, q(., d) is strongly convex with modulus 2 (1 - kappa)^2,
    # kappa = |Delta L| / sigma_0; the variational inequalities at d and at the centre
    # bound |L0 (z_d - z0)| by the dual norm of the gradients' change, |L0^-T g| <=
    # 2 (|Delta L| (|v0| + dv) / sigma_0 + dv), plus the centre's own gap sqrt(eps).
    kappa = np.where(sigma0 > 0, dL / np.where(sigma0 > 0, sigma0, 1.0), np.inf)
    good = kappa < 1
    with np.errstate(divide="ignore", invalid="ignore"):
        moved = (
            np.sqrt(eps_)
            + (dL[:, None] * (nv + dv) / sigma0[:, None] + dv) / ((1 - kappa) ** 2)[:, None]
        )
        Dz = moved / sigma0[:, None]
    moved = np.where(good[:, None], moved * (1 + 1e-12), np.inf)
    Dz = np.where(good[:, None], Dz * (1 + 1e-12), np.inf)
    Dz1 = np.minimum(Dz, 1.0)  # s and t stay in [0, 1]
    rho = dv + np.minimum(moved, L_max[:, None] * np.sqrt(3.0))
    bb = theta0[:, :, 1]
    lam_plus = theta0[:, 0, 2] + theta0[:, 0, 3]
    lam_minus = theta0[:, 1, 4] + theta0[:, 1, 5]
    s0 = np.column_stack([bb[:, 0] + lam_plus, bb[:, 1]])
    t0 = np.column_stack([bb[:, 0], bb[:, 1] + lam_minus])
    i, j = fr.pairs[it.pair, 0], fr.pairs[it.pair, 1]
    ui, uj = fr.u[i][:, None], fr.u[j][:, None]
    wi, wj = fr.w[it.piece, i][:, None], fr.w[it.piece, j][:, None]
    alpha = (1 - s0)[..., None] * ui - (1 - t0)[..., None] * uj
    beta = s0[..., None] * wi - t0[..., None] * wj
    for k, (x, dx) in enumerate(
        ((alpha, (i_n + j_n)[:, None] * Dz1), (beta, (iw + jw)[:, None] * Dz1))
    ):
        mid = 2 * np.einsum("nhc,nhc->nh", x, v0)
        nx = np.linalg.norm(x, axis=2)
        rad = 2 * (dx * nv + nx * rho + dx * rho) * (1 + 1e-12) + margin[:, None]
        glo[:, :, k] = np.where(np.isfinite(rad), mid - rad, -np.inf)
        ghi[:, :, k] = np.where(np.isfinite(rad), mid + rad, np.inf)


def _coefficients(fr: Frame, it: _Items, corners: int) -> tuple[Array, Array]:
    """The points of :func:`~.clearance_qp.hull_vertices` (``corners = 2`` or 8) as
    ``V_k = R1 A_k + r1 B_k + C_k``:
    ``A``, ``B`` (n, 2 + 2 corners, 3)."""
    i, j = fr.pairs[it.pair, 0], fr.pairs[it.pair, 1]
    ui, uj = fr.u[i], fr.u[j]
    wi, wj = fr.w[it.piece, i], fr.w[it.piece, j]
    zero = np.zeros_like(ui)
    A = np.stack([ui - uj, zero, *([-uj] * corners), *([ui] * corners)], axis=1)
    B = np.stack([zero, wi - wj, *([wi] * corners), *([-wj] * corners)], axis=1)
    return A, B


def _hulls(corners: int) -> tuple[Ints, Ints]:
    """The points of each hull (``s >= t``, ``s <= t``) among the ``2 + 2 corners``."""
    return (
        np.array([0, 1, *range(2, 2 + corners)]),
        np.array([0, 1, *range(2 + corners, 2 + 2 * corners)]),
    )


def _pin_box_faces(
    it: _Items,
    V0: Array,
    theta0: Array,
    v0: Array,
    nv: Array,
    A: Array,
    B: Array,
    hR: Array,
    hr: Array,
    margin: Array,
    glo: Array,
    ghi: Array,
) -> None:
    """On a box: where a hull's best point lies on its box of corners (``s = 1``,
    ``t = 0`` on the hull ``s >= t``: the platform joint ``B_i`` against the base
    joint ``A_j`` over the box of positions; ``A_i - B_j`` alike) and stays there
    over the node, the gradient (in place).

    The corners share ``a_c``, ``b_c``: the box moves by the translation ``R1 a_c +
    r1 b_c``, and the nearest point of a translated convex set moves by at most the
    translation (``I - proj`` is non-expansive), ``|dv| <= delta = |a_c| hR + |b_c|
    hr``.  It is the hull's minimiser while ``A_i - A_j`` and ``B_i - B_j`` stay
    strictly beyond its supporting plane, ``V . v* > |v*|^2`` (bounded below from the
    centre's values and the moves); then ``grad g = 2 [a_c . v*, b_c . v*]``.
    """
    K = V0.shape[1]
    c = (K - 2) // 2
    for h, first in ((0, 2), (1, 2 + c)):
        on_box = (theta0[:, h, 0] == 0) & (theta0[:, h, 1] == 0) & (nv[:, h] > 0)
        if not on_box.any():
            continue
        ac, bc = A[:, first], B[:, first]
        delta = (np.linalg.norm(ac, axis=1) * hR + np.linalg.norm(bc, axis=1) * hr) * (1 + 1e-12)
        vh, nvh = v0[:, h], nv[:, h]
        ok = on_box.copy()
        for k in (0, 1):
            Vk = V0[:, k]
            dVk = np.linalg.norm(A[:, k], axis=1) * hR + np.linalg.norm(B[:, k], axis=1) * hr
            phi = np.einsum("nc,nc->n", Vk, vh) - nvh * nvh
            loss = (
                dVk * nvh
                + np.linalg.norm(Vk, axis=1) * delta
                + dVk * delta
                + 2 * nvh * delta
                + delta * delta
            ) * (1 + 1e-12)
            ok &= phi - loss - margin > 0
        if not ok.any():
            continue
        p = np.flatnonzero(ok)
        for col, x in enumerate((ac, bc)):
            mid = 2 * np.einsum("nc,nc->n", x[p], vh[p])
            rad = 2 * np.linalg.norm(x[p], axis=1) * delta[p] * (1 + 1e-12) + margin[p]
            glo[p, h, col] = mid - rad
            ghi[p, h, col] = mid + rad


def _pin_vertices(
    V0: Array,
    theta0: Array,
    A: Array,
    B: Array,
    hulls: tuple[Ints, Ints],
    hR: Array,
    hr: Array,
    margin: Array,
    glo: Array,
    ghi: Array,
) -> None:
    """Where a hull's best point at the centre is one of its points ``V_k`` and stays
    its minimiser over the node, the exact gradient range (in place).

    ``V_k`` minimises ``|v|^2`` over the hull iff ``phi_l = V_k . (V_l - V_k) >= 0``
    for its other points (the convex function cannot decrease along an edge), and
    ``phi_l`` is a quadratic in the design: at least its centre value minus its
    gradient's and its second-order term's largest change over the node.  Strictly
    positive: ``V_k`` is the unique minimiser, and ``grad g = 2 [a_k . V_k, b_k .
    V_k]`` (``V_k = R1 a_k + r1 b_k + c_k``), affine in the design: exact at the
    corners.
    """
    n = len(V0)
    nA = np.linalg.norm(A, axis=2)
    nB = np.linalg.norm(B, axis=2)
    rows = np.arange(n)
    for h, pts in enumerate(hulls):
        th = theta0[:, h][:, pts]
        k_local = np.argmax(th, axis=1)
        at_vertex = th[rows, k_local] == 1.0
        if not at_vertex.any():
            continue
        k = pts[k_local]
        Vk, ak, bk = V0[rows, k], A[rows, k], B[rows, k]
        pinned = at_vertex.copy()
        for ell in pts:
            other = k != ell
            d = V0[:, ell] - Vk
            e, f = A[:, ell] - ak, B[:, ell] - bk
            phi = np.einsum("nc,nc->n", Vk, d)
            dR = np.einsum("nc,nc->n", ak, d) + np.einsum("nc,nc->n", Vk, e)
            dr = np.einsum("nc,nc->n", bk, d) + np.einsum("nc,nc->n", Vk, f)
            second = (nA[rows, k] * hR + nB[rows, k] * hr) * (
                np.linalg.norm(e, axis=1) * hR + np.linalg.norm(f, axis=1) * hr
            )
            low = phi - (np.abs(dR) * hR + np.abs(dr) * hr + second) * (1 + 1e-12) - margin
            pinned &= ~other | (low > 0)
        if not pinned.any():
            continue
        p = np.flatnonzero(pinned)
        for c, x in enumerate((ak, bk)):
            mid = 2 * np.einsum("nc,nc->n", x[p], Vk[p])
            rad = (
                2
                * (
                    np.abs(np.einsum("nc,nc->n", x[p], ak[p])) * hR[p]
                    + np.abs(np.einsum("nc,nc->n", x[p], bk[p])) * hr[p]
                )
                * (1 + 1e-12)
                + margin[p]
            )
            glo[p, h, c] = mid - rad
            ghi[p, h, c] = mid + rad


def _subdivide_hulls(
    fr: Frame,
    m2: float,
    bounds: tuple[float, float, float, float],
    tol: float,
    stats: ContourStats,
    progress: Progress | None = None,
) -> _Found:
    """The quadtree on segments of poses, each (pair, segment) one item with no pose
    cell (docs/derivation.md section 13, "The leg-clearance region by convexity").

    Each item's squared clearance is ``min(g_+, g_-)``, ``g_h`` the squared distance
    from the origin to a convex hull ``H_h(d)`` of points ``V_k(d) = R1 a_k + r1 b_k
    + c_k`` (:mod:`.clearance_qp`), equivalently the minimum of ``q(z; d) = |L z +
    c|^2`` over a fixed polytope of ``z = (s, t, mu)``, ``L = [a1, a2, D]``.

    1. *Lower bounds.*  With ``n0`` the centre's best point of a hull, every point
       of ``H_h(d)`` has ``n0 . v >= min_k n0 . V_k(d)``, affine in ``d``: over the
       node at least its centre value minus ``|n0 . a_k| hR + |n0 . b_k| hr``, so
       ``g_h`` is at least its square where positive (no program solved at the
       corners).  Where that stays below ``min^2``, the sharper concavity bound:
       ``g_h - sum_k lambda_k (d_k - c_k)^2`` is concave (``lambda = n (n_alpha +
       n_beta)``, ``n`` the bounds of ``|alpha|``, ``|beta|`` over the hull's
       points), at least its smallest exact value at the corners.
    2. *Upper bounds.*  ``q`` at the centre's best point is convex in ``d``: at most
       its largest corner value on the node (outer where below ``min^2``).
    3. *Gradients.*  ``q(., d)`` is strongly convex in the norm ``|L0 z|`` with
       modulus ``2 (1 - kappa)^2``, ``kappa = |Delta L| / sigma_min(L0) < 1``; the
       variational inequalities at ``d`` and at the centre bound the minimiser's
       drift ``|L0 (z_d - z0)| <= sqrt(eps) + (|Delta L| (|v0| + dv) / sigma_0 +
       dv) / (1 - kappa)^2`` (``eps`` the centre's dual gap, ``dv`` the points'
       largest move), and Danskin gives ``grad g_h = 2 [alpha . v, beta . v]`` at
       the minimiser, enclosed from the drift.
    4. *Pinned points.*  Where the centre's best point is a point ``V_k`` of the
       hull that stays its minimiser over the node (``V_k . (V_l - V_k) > 0`` for
       the others, a quadratic in ``d`` bounded below), the gradient ``2 [a_k .
       V_k, b_k . V_k]`` is affine in ``d``: exact (the joints' distances, whatever
       ``sigma_min(L0)``).
    """
    sn = _SideNorms(fr)

    def prune(
        nodes: Array, it: _Items
    ) -> tuple[_Items, Array, Array, Array, NDArray[np.bool_], Any]:
        side_lower, side_upper, side_glo, side_ghi = _hull_bounds(fr, sn, nodes, it, m2)
        lower = side_lower.min(axis=1)
        outer = _outer(len(nodes), it.node, side_upper.min(axis=1), m2)
        keep = (lower < m2) & ~outer[it.node]
        it, lower = it.take(keep), lower[keep]
        active = side_lower[keep] < m2  # (n, 2): the hulls that may reach below min^2
        glo = np.where(active[..., None], side_glo[keep], np.inf).min(axis=1)
        ghi = np.where(active[..., None], side_ghi[keep], -np.inf).max(axis=1)
        return it, lower, glo, ghi, outer, None

    def split(
        nodes: Array, it: _Items, lower: Array, going: NDArray[np.bool_], extra: Any
    ) -> tuple[_Items, NDArray[np.bool_] | None]:
        return it.take(going), None  # no pose cell to halve

    pr, pc, lo, hi = _piece_items(fr)
    items = _Items(np.zeros(len(pr), np.int64), pr, pc, lo, hi)
    return _quadtree(fr, items, bounds, tol, stats, progress, prune, split)


def _working_set(
    it: _Items, lower: Array, sel: NDArray[np.bool_], n_pairs: int, n_pieces: int
) -> tuple[Ints, Ints, Array, Array, Array]:
    """The working set of the nodes ``sel``: their kept items (the others are ``>=
    min^2`` on them), each node's count and, per item, its key (:class:`_Found`), its
    pose cell and its lower bound over the node; with :data:`CELLS` false, one item per
    (node, key): the hull of its cells and their smallest lower bound."""
    n_sel = int(sel.sum())
    index = np.full(len(sel), -1, np.int64)
    index[sel] = np.arange(n_sel)
    mine = sel[it.node]
    items = it.take(mine)
    order = np.argsort(index[items.node], kind="stable")
    items = items.take(order)
    key = np.where(
        items.piece >= 0,
        items.pair * n_pieces + items.piece,
        n_pairs * n_pieces + 2 * items.pair + (items.piece == BB),
    )
    owner = index[items.node]
    lo, hi = items.lo, items.hi
    low = lower[mine][order]
    if not CELLS:
        n_keys = n_pairs * (n_pieces + 2)
        code = owner * n_keys + key
        first = np.lexsort((low, code))
        head = np.ones(len(first), bool)
        head[1:] = code[first][1:] != code[first][:-1]
        f = first[head]
        group = np.cumsum(head) - 1  # each item's (node, key), in the order of first
        lo_h = np.full((len(f), 3), np.inf)
        hi_h = np.full((len(f), 3), -np.inf)
        for k in range(3):
            np.minimum.at(lo_h[:, k], group, lo[first, k])
            np.maximum.at(hi_h[:, k], group, hi[first, k])
        owner, key, low = owner[f], key[f], low[f]
        lo, hi = lo_h, hi_h
    return np.bincount(owner, minlength=n_sel), key, lo, hi, low


def _on_boxes(
    fr: Frame, m2: float, keys: list[tuple[Ints, Ints, Array, Array, Array]], width: Array
) -> Callable[[Array, Array, Ints], Array]:
    """``on_box(R1, r1, owner)``: the slack of designs on their boxes' working sets
    (``keys``, batches of :func:`_working_set` in the boxes' order), to ``width`` (per
    box)."""
    counts = np.concatenate([k[0] for k in keys])
    flat = np.concatenate([k[1] for k in keys])
    flat_lo = np.concatenate([k[2] for k in keys])
    flat_hi = np.concatenate([k[3] for k in keys])
    flat_low = np.concatenate([k[4] for k in keys])
    first = np.cumsum(counts) - counts

    def on_box(R1: Array, r1: Array, owner: Ints) -> Array:
        c = counts[owner]
        who = np.repeat(np.arange(len(owner), dtype=np.int64), c)
        at = np.repeat(first[owner] - (np.cumsum(c) - c), c) + np.arange(int(c.sum()))
        span = (flat_lo[at], flat_hi[at], flat_low[at])
        return _on_keys(fr, m2, R1, r1, who, flat[at], width[owner], span)

    return on_box


def _area(b: Array) -> float:
    return float(np.sum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])))


def _merge(
    it: _Items,
    glo: Array,
    ghi: Array,
    lam: Array,
    group: Ints,
    before: tuple[Ints, Ints],
) -> tuple[_Items, Array, Array, Array]:
    """The cells of one (node, pair, piece) kept whole (none dropped) in one item, their
    hull: the refinement did not pay.  Valid: a cell's item is the minimum over its
    poses, and poses added back were proved ``>= min^2`` on the node or an ancestor."""
    keys, inv, after = np.unique(group, return_inverse=True, return_counts=True)
    if not len(keys):
        return it, glo, ghi, lam
    was = before[1][np.searchsorted(before[0], keys)]
    whole = (after == was) & (after > 1)
    if not whole.any():
        return it, glo, ghi, lam
    merged = whole[inv]
    n_g = len(keys)
    lo = np.full((n_g, 3), np.inf)
    hi = np.full((n_g, 3), -np.inf)
    gl = np.full((n_g, 2), np.inf)
    gh = np.full((n_g, 2), -np.inf)
    lm = np.zeros((n_g, lam.shape[1]))
    for k in range(3):
        np.minimum.at(lo[:, k], inv[merged], it.lo[merged, k])
        np.maximum.at(hi[:, k], inv[merged], it.hi[merged, k])
    for k in range(2):
        np.minimum.at(gl[:, k], inv[merged], glo[merged, k])
        np.maximum.at(gh[:, k], inv[merged], ghi[merged, k])
    for k in range(lam.shape[1]):
        np.maximum.at(lm[:, k], inv[merged], lam[merged, k])
    first = np.zeros(n_g, np.int64)
    first[inv[::-1]] = np.arange(len(inv))[::-1]  # each group's first item
    g = np.flatnonzero(whole)
    rep = first[g]
    one = _Items(it.node[rep], it.pair[rep], it.piece[rep], lo[g], hi[g])
    rest = ~merged
    out = _Items(
        np.concatenate([it.node[rest], one.node]),
        np.concatenate([it.pair[rest], one.pair]),
        np.concatenate([it.piece[rest], one.piece]),
        np.concatenate([it.lo[rest], one.lo]),
        np.concatenate([it.hi[rest], one.hi]),
    )
    return (
        out,
        np.concatenate([glo[rest], gl[g]]),
        np.concatenate([ghi[rest], gh[g]]),
        np.concatenate([lam[rest], lm[g]]),
    )


def _union_of_pieces(fr: Frame) -> Frame:
    """The frame with its segments reduced to fewer of the same union of poses: the
    region reads the workspace only through ``G(d)``, the smallest clearance over every
    pose, and a pose repeated on two pieces counts once.  Exact float tests alone, per
    platform orientation (the rows of ``w`` equal to the bit):

    * segments along one axis-parallel line (two coordinates equal at both ends, to the
      bit: a path pressed against a face, edge or corner of its clipping box, a tool
      going back and forth along a rail) are replaced by the union of their intervals
      on the line (each a segment from its smallest to its largest coordinate);
    * a segment equal to another (the same two ends, in either order) is left out;
    * a point (a zero-length segment) equal to an end of a segment kept, or on one of
      the lines' intervals, is left out.

    The ends are the frame's (``start + M_0``, the poses the engines read).  Boxes of
    poses are kept as they are.  The rounding margin's scale is the frame's (a union has
    no larger coordinates than its pieces).  One pass over the pieces (a set and a dict
    of lines; a point looked up by bisection on its line's intervals): linear in the
    pieces, 0.5 s on 10^5 moves."""
    seg = np.flatnonzero(~fr.is_box)
    if len(seg) < 2:
        return fr
    end = fr.start + fr.M[:, :, 0]
    same = (fr.start == end).sum(axis=1)  # coordinates equal at both ends
    keep: list[int] = [int(k) for k in np.flatnonzero(fr.is_box)]
    made: list[tuple[int, Array, Array]] = []  # (piece whose w it takes, start, end)
    groups: dict[bytes, list[int]] = {}
    for k in seg.tolist():
        groups.setdefault(fr.w[k].tobytes(), []).append(k)
    for members in groups.values():
        # Per axis-parallel line (axis, the other two coordinates): its intervals.
        lines: dict[tuple[int, float, float], list[tuple[float, float]]] = {}
        points: list[int] = []
        seen: set[tuple[tuple[float, ...], tuple[float, ...]]] = set()
        ends: set[tuple[float, ...]] = set()
        for k in members:
            a, b = tuple(fr.start[k].tolist()), tuple(end[k].tolist())
            if same[k] == 3:
                points.append(k)
            elif same[k] == 2:
                ax = next(c for c in range(3) if a[c] != b[c])
                o1, o2 = (c for c in range(3) if c != ax)
                iv = (min(a[ax], b[ax]), max(a[ax], b[ax]))
                lines.setdefault((ax, a[o1], a[o2]), []).append(iv)
            elif (min(a, b), max(a, b)) not in seen:
                seen.add((min(a, b), max(a, b)))
                ends |= {a, b}
                keep.append(k)
        unions: dict[tuple[int, float, float], tuple[list[float], list[float]]] = {}
        for key, ivs in lines.items():
            ivs.sort()
            lo_s: list[float] = []
            hi_s: list[float] = []
            for lo, hi in ivs:
                if hi_s and lo <= hi_s[-1]:
                    hi_s[-1] = max(hi_s[-1], hi)
                else:
                    lo_s.append(lo)
                    hi_s.append(hi)
            unions[key] = (lo_s, hi_s)
            ax, f1, f2 = key
            o1, o2 = (c for c in range(3) if c != ax)
            for lo, hi in zip(lo_s, hi_s, strict=True):
                pa, pb = np.empty(3), np.empty(3)
                pa[o1] = pb[o1] = f1
                pa[o2] = pb[o2] = f2
                pa[ax], pb[ax] = lo, hi
                made.append((members[0], pa, pb))
                ends |= {tuple(pa.tolist()), tuple(pb.tolist())}
        for k in points:
            q = tuple(fr.start[k].tolist())
            if q in ends:
                continue
            on_line = False
            for ax in range(3):
                o1, o2 = (c for c in range(3) if c != ax)
                if (ax, q[o1], q[o2]) in unions:
                    lo_s, hi_s = unions[(ax, q[o1], q[o2])]
                    at = bisect.bisect_right(lo_s, q[ax]) - 1
                    on_line |= at >= 0 and q[ax] <= hi_s[at]
            if not on_line:
                ends.add(q)
                keep.append(k)
    if len(keep) + len(made) >= len(fr.is_box):
        return fr
    keep.sort()
    idx = np.array(keep + [m[0] for m in made], np.int64)
    new_start = np.array([m[1] for m in made], float).reshape(-1, 3)
    start = np.concatenate([fr.start[keep].reshape(-1, 3), new_start])
    M = fr.M[idx].copy()
    for n, (_, pa, pb) in enumerate(made):
        M[len(keep) + n] = 0.0
        M[len(keep) + n, :, 0] = pb - pa
    col2 = np.einsum("pkc,pkc->pc", M, M)
    return replace(fr, w=fr.w[idx], start=start, M=M, col2=col2, is_box=fr.is_box[idx])


def clearance_slack(fr: Frame, m2: float, R1: Array, r1: Array) -> Array:
    """``min^2`` minus the squared clearance at designs (N,), over every pair and piece:
    its sign, and its value to a tenth of it or :data:`REL` of ``min^2`` (the branch
    and bound's ``target``)."""
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    N = len(R1)
    n_pairs, n_pieces = len(fr.pairs), len(fr.is_box)
    owner = np.repeat(np.arange(N, dtype=np.int64), n_pairs * n_pieces)
    pair = np.tile(np.repeat(np.arange(n_pairs, dtype=np.int64), n_pieces), N)
    piece = np.tile(np.arange(n_pieces, dtype=np.int64), N * n_pairs)
    w = smallest_of_items(fr, R1, r1, owner, pair, piece, rel=REL, floor=m2, target=m2)
    out: Array = m2 - w.upper
    return out


def _on_keys(
    fr: Frame,
    m2: float,
    R1: Array,
    r1: Array,
    who: Ints,
    key: Ints,
    width: Array,
    span: tuple[Array, Array, Array],
) -> Array:
    """``min^2`` minus the smallest squared clearance of each design ``(R1, r1)`` (N,)
    over its keys (``who`` the design of each key, ``key`` as in :class:`_Found`): the
    (pair, piece) keys by the branch and bound, to ``width`` (N,) or a tenth of the
    slack (its ``target``), with ``span`` (lo, hi and a lower bound of the item there,
    :func:`smallest_of_items`'s ``prior``): each item on its pose cell only, the
    axis keys in closed form (exact: ``R1^2 |u_i - u_j|^2``, ``r1^2 |w_i - w_j|^2``).
    A design with no (pair, piece) key makes no call."""
    n_pairs, n_pieces = len(fr.pairs), len(fr.is_box)
    best = np.full(len(R1), np.inf)
    ax = key >= n_pairs * n_pieces
    if ax.any():
        a = key[ax] - n_pairs * n_pieces
        pr, bb = a // 2, (a % 2) == 1
        i, j = fr.pairs[pr, 0], fr.pairs[pr, 1]
        du, dw = fr.u[i] - fr.u[j], fr.w[0, i] - fr.w[0, j]
        c2 = np.where(bb, np.einsum("nk,nk->n", dw, dw), np.einsum("nk,nk->n", du, du))
        x = np.where(bb, r1[who[ax]], R1[who[ax]])
        np.minimum.at(best, who[ax], x * x * c2)
    gen = ~ax
    if gen.any():
        k = key[gen]
        w = smallest_of_items(
            fr,
            R1,
            r1,
            who[gen],
            k // n_pieces,
            k % n_pieces,
            rel=REL,
            floor=m2,
            width=width,
            target=m2,
            cells=(span[0][gen], span[1][gen]),
            prior=span[2][gen],
        )
        best = np.minimum(best, w.upper)
    out: Array = m2 - best
    return out


def clearance_region(
    problem: Problem,
    minimum: float,
    pairs: list[tuple[int, int]],
    bounds: tuple[float, float, float, float],
    tolerance: float,
    stats: ContourStats | None = None,
    progress: Progress | None = None,
) -> BaseGeometry:
    """The designs of ``bounds`` whose legs ``pairs`` stay ``minimum`` apart at every pose.

    Every boundary point within ``tolerance`` of the true boundary (the module's
    proof); parts and holes of inradius below a quarter of it are left out.
    ``progress(share, text)``: the subdivision (:data:`SUBDIVISION_SHARE` of the work),
    then the graph boxes' sample lines, in batches of :data:`GRAPH_BATCH` boxes.
    """
    stats = stats if stats is not None else ContourStats()
    rectangle = shapely.box(*bounds)
    if not pairs:
        return rectangle
    fr = clearance_frame(problem, pairs)
    if UNION_PIECES:
        fr = _union_of_pieces(fr)
    m2 = float(minimum) ** 2
    first_part: Progress | None = None
    if progress is not None:
        report = progress

        def first_part(share: float, text: str) -> None:
            report(SUBDIVISION_SHARE * share, text)

    if fr.is_box.any() or len(fr.is_box) <= HULL_PIECES:
        found = _subdivide_hulls(fr, m2, bounds, tolerance, stats, first_part)
    else:
        found = _subdivide(fr, m2, bounds, tolerance, stats, first_part)
    polys: list[BaseGeometry] = []
    for boxes in found.inner:
        polys += list(shapely.box(*boxes.T))
    if found.graph:
        g_boxes = np.concatenate([g[0] for g in found.graph])
        # The width the roots need: a slack within ``rate * WIDTH_SHARE * tolerance`` of
        # the true one moves a root by at most that share of the tolerance (the graph
        # box's |dh / d axis| is at least ``rate``; docs/derivation.md).
        width = np.concatenate(found.rate) * (WIDTH_SHARE * tolerance)
        on_box = _on_boxes(fr, m2, found.keys, width)
        graph = _Graph(
            g_boxes,
            np.concatenate([g[1] for g in found.graph]),
            np.concatenate([g[2] for g in found.graph]),
            np.concatenate([g[3] for g in found.graph]),
            np.concatenate([g[4] for g in found.graph]),
            np.zeros((len(g_boxes), 0), bool),
            cast(Any, None),
        )

        n_lines = int(graph.lines.sum())
        done = 0
        # Batches of at most GRAPH_BATCH boxes and GRAPH_ITEMS (line, key) items (a line's
        # slack point reads every key of its box's working set).
        keys = np.concatenate([k[0] for k in found.keys])
        weight = np.cumsum((graph.lines + 1) * np.maximum(keys, 1))
        a = 0
        while a < len(g_boxes):
            # A batch of graph boxes (its own _Graph, boxes renumbered from 0): the
            # memory of one round of roots, and a progress line between batches.
            before = weight[a - 1] if a else 0
            fits = int(np.searchsorted(weight, before + GRAPH_ITEMS, side="right"))
            b = min(len(g_boxes), a + GRAPH_BATCH, max(fits, a + 1))
            batch = _Graph(
                graph.boxes[a:b],
                graph.axis[a:b],
                graph.increasing[a:b],
                graph.lines[a:b],
                graph.slope[a:b],
                graph.legs[a:b],
                graph.pairs,
            )

            def on_batch(R1: Array, r1: Array, owner: Ints, a: int = a) -> Array:
                return on_box(R1, r1, owner + a)

            polys += _graph_polygons(batch, on_batch, tolerance, stats, PREDICT)
            done += int(graph.lines[a:b].sum())
            if progress is not None:
                share = SUBDIVISION_SHARE + (1 - SUBDIVISION_SHARE) * done / max(n_lines, 1)
                progress(share, f"boundary: {done} of {n_lines} sample lines")
            a = b
    if found.small:
        # Judged at the centre, on the box's working set: the sign alone (the target).
        small = np.concatenate(found.small)
        on_small = _on_boxes(fr, m2, found.small_keys, np.zeros(len(small)))
        h = on_small(
            0.5 * (small[:, 0] + small[:, 2]),
            0.5 * (small[:, 1] + small[:, 3]),
            np.arange(len(small), dtype=np.int64),
        )
        stats.slack_points += len(small)
        keep = small[h <= 0]
        polys += list(shapely.box(*keep.T)) if len(keep) else []
    if not polys:
        return shapely.MultiPolygon()
    region = shapely.union_all(polys)
    region = shapely.make_valid(region.intersection(rectangle))
    region = _without_thin(region, tolerance)
    if progress is not None:
        progress(1.0, "done")
    return _as_polygons(region)
