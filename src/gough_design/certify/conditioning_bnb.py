"""The conditioning's certified worst case, vectorised: a Lipschitz enclosure and its
branch and bound (the engine of ``check``, ``verify`` and ``choose``'s verdicts;
``pave`` keeps :mod:`.coupled`'s interval enclosures, tighter over boxes of designs).

The enclosure (docs/derivation.md section 13)
----------------------------------------------
Row ``i`` of ``J`` is ``[n_i, r1 (w_i x n_i) / L]`` with ``AB_i = P + r1 w_i -
R1 u_i``, ``n_i = AB_i / |AB_i|`` (``u_i`` the base direction, ``w_i = Rot
v_i`` the turned platform direction: fixed per piece).  ``AB_i`` is affine in
the box's variables ``x = (P, R1, r1)``; over a box with centre ``c``,
``|AB_i(x) - AB_i(c)| <= rho = rho_P + rho_R + rho_r`` (the box's half
widths: ``|lambda half width| |end - start|`` on a segment, the half
diagonal of a box of positions).  The map ``a -> a / |a|`` has derivative
``(I - n n^T) / |a|`` of norm ``1 / |a|``, and ``|AB_i| >= m_i = |AB_i(c)| -
rho`` on the (convex) box, so by the mean value theorem along the segment from
``c`` to ``x``

    ``|n_i(x) - n_i(c)| <= dn_i = rho / m_i``  (where ``m_i > 0``),
    ``|m_i(x) - m_i(c)| <= (rho_r + |r1_c| dn_i) / L``,

hence ``||J(x) - J(c)||_2 <= ||J(x) - J(c)||_F <= e = sqrt(sum_i dn_i^2 +
dm_i^2)``.  ``J(c)`` is computed in floats: its entries are within ``f_i =
32 eps (|P_c| + |R1_c| + |r1_c| + 1) / |AB_i(c)|`` of the exact ones (three
products and sums per component, a norm, a division; ``|w_i| = 1`` to 1e-15),
the rotational half within ``(|r1_c| f_i + 8 eps |r1_c|) / L``.  Its singular
values are LAPACK's (backward stable: within :data:`~.coupled.SVD_MARGIN`
``||J_c||_F``).  By Weyl's inequality every singular value of every ``J(x)``
of the box is within ``delta = e + ||F||_F + SVD_MARGIN ||J_c||_F`` of the
computed one, so ``cond`` lies in ``[(s_1 - delta) / (s_n + delta), (s_1 +
delta) / (s_n - delta)]`` (the upper end infinite where ``s_n <= delta``).  The
bounds are evaluated in floats and widened by a relative ``1e-12`` (far
above the few roundings of their formulas).  The box's centre (``rho = 0``)
gives the lower end at a pose: a value reached.

The branch and bound
--------------------
On the pose parameter of every piece (``lambda`` on a segment, the position in
a box), for many designs at once: the pieces start cut in :data:`_FIRST`
parts (a segment's two ends are its first parts' ends: the incumbent is their
best at once), each round encloses every box left (one batched SVD), raises
``L`` (the best lower end at a centre, a value reached), lowers ``U`` (the
largest upper end over the boxes left), drops the boxes whose upper end is
below ``L`` and cuts the others in :data:`_WAYS` across their widest
variable.  No sampling decides anything: ``U`` is an upper bound of the
condition number at every pose.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..problem import Problem
from ..workspace import pieces
from .coupled import SVD_MARGIN, Worst, _bounds, _Frame, frame

__all__ = [
    "CondEnclosure",
    "enclose",
    "gradient_enclosure",
    "loses_rank",
    "ItemBounds",
    "item_bounds",
    "sv_gradient_enclosure",
    "worst_condition",
    "worst_of_items",
]


_EPS = float(np.finfo(float).eps)
#: Relative widening of every bound computed in floats (covers their own roundings).
_WIDEN = 1e-12
#: Parts a piece starts cut into (a segment: 64 sub-segments; a box: 4 x 4 x 4).
_FIRST = 64
#: Parts a box left is cut into per round.
_WAYS = 8
#: Items (design, box) in one round at most; past it the enclosure reached is returned.
MAX_ITEMS = 400_000
#: Items (design, part) at the start of one chunk of :func:`worst_condition` at most.
START_ITEMS = 1 << 16
#: Past this float condition number at a centre, J has lost rank to rounding: infinite.
LOST = 0.25 / _EPS


class CondEnclosure:
    """Per item: ``upper`` and ``box_lower`` over the box (every ``J`` of it has its
    condition number between them), ``lower`` at its centre, the float ``centre``."""

    __slots__ = ("box_lower", "centre", "lower", "upper")

    def __init__(self, lower: Array, upper: Array, box_lower: Array, centre: Array) -> None:
        self.lower, self.upper, self.box_lower, self.centre = lower, upper, box_lower, centre


def _positions(fr: _Frame, piece: NDArray[np.int64], t: Array) -> Array:
    """Positions (N, 3) at pose parameters ``t`` (N, 3): ``start + t0 (end - start)`` on a
    segment, ``t`` itself in a box."""
    seg = fr.start[piece] + t[:, :1] * (fr.end[piece] - fr.start[piece])
    return np.where(fr.is_box[piece][:, None], t, seg)


def enclose(
    fr: _Frame,
    piece: NDArray[np.int64],
    design: Array,
    t_lo: Array,
    t_hi: Array,
    length: float,
    design_rad: Array | None = None,
) -> CondEnclosure:
    """Enclose ``cond_2(J)`` over item boxes (see the module).

    ``design`` (N, 2) the centres ``(R1, r1)``, ``design_rad`` (N, 2) their
    half widths (None: thin); ``t_lo``, ``t_hi`` (N, 3) the pose parameters'
    box (a segment uses column 0 only, the others equal).
    """
    N = len(piece)
    tc = 0.5 * (t_lo + t_hi)
    th = 0.5 * (t_hi - t_lo)
    Pc = _positions(fr, piece, tc)
    seg_len = np.linalg.norm(fr.end[piece] - fr.start[piece], axis=1)
    rho_P = np.where(fr.is_box[piece], np.sqrt(np.sum(th * th, axis=1)), th[:, 0] * seg_len)
    R1, r1 = design[:, 0], design[:, 1]
    if design_rad is None:
        rho_R = rho_r = np.zeros(N)
    else:
        rho_R, rho_r = design_rad[:, 0], design_rad[:, 1]
    rho = (rho_P + rho_R + rho_r) * (1 + _WIDEN)
    w = fr.w_lo[piece] * 0.5 + fr.w_hi[piece] * 0.5  # (N, legs, 3)
    AB = Pc[:, None, :] + r1[:, None, None] * w - R1[:, None, None] * fr.u[None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = np.sqrt(np.sum(AB * AB, axis=2))  # (N, legs)
        n = AB / a[..., None]
        m = r1[:, None, None] * np.cross(w, n) / length
        J = np.concatenate([n, m], axis=2)
        finite = np.all(np.isfinite(J), axis=(1, 2)) & np.all(a > 0, axis=1)
        J = np.where(finite[:, None, None], J, 0.0)
        s = np.linalg.svd(J, compute_uv=False)
        s1, sn = s[:, 0], s[:, -1]
        scale = np.abs(Pc).sum(axis=1) + np.abs(R1) + np.abs(r1) + 1.0
        f = 32 * _EPS * scale[:, None] / a  # (N, legs): each entry of n
        fm = (np.abs(r1)[:, None] * f + 8 * _EPS * np.abs(r1)[:, None]) / length
        float_err = np.sqrt(3 * np.sum(f * f + fm * fm, axis=1))
        frob = np.sqrt(np.sum(J * J, axis=(1, 2)))
        d0 = (float_err + SVD_MARGIN * frob) * (1 + _WIDEN) + 1e-300
        mlow = a - rho[:, None]
        dn = np.where(mlow > 0, rho[:, None] / mlow, np.inf)
        dm = (rho_r[:, None] + np.abs(r1)[:, None] * dn) / length
        e = np.sqrt(np.sum(dn * dn + dm * dm, axis=1))
        delta = (e + d0) * (1 + _WIDEN)
        upper = np.where(sn > delta, (s1 + delta) / (sn - delta) * (1 + _WIDEN), np.inf)
        lower = np.maximum((s1 - d0) / (sn + d0) * (1 - _WIDEN), 1.0)
        box_lower = np.maximum((s1 - delta) / (sn + delta) * (1 - _WIDEN), 1.0)
        centre = np.where(sn > 0, s1 / sn, np.inf)
    upper = np.where(finite & ~np.isnan(upper), upper, np.inf)
    lower = np.where(finite & ~np.isnan(lower), lower, -np.inf)
    box_lower = np.where(finite & ~np.isnan(box_lower), box_lower, 1.0)
    centre = np.where(finite, centre, np.nan)
    return CondEnclosure(lower, upper, box_lower, centre)


def _start(fr: _Frame, first: int) -> tuple[NDArray[np.int64], Array, Array]:
    """Every piece cut in ``first`` parts: ``piece``, ``t_lo``, ``t_hi`` (one row a part)."""
    parts, los, his = [], [], []
    k3 = max(1, round(first ** (1 / 3)))
    for p in range(len(fr.start)):
        if fr.is_box[p]:
            g = [np.linspace(fr.start[p, k], fr.end[p, k], k3 + 1) for k in range(3)]
            ii = np.stack(np.meshgrid(*[np.arange(k3)] * 3, indexing="ij"), -1).reshape(-1, 3)
            lo = np.stack([g[k][ii[:, k]] for k in range(3)], 1)
            hi = np.stack([g[k][ii[:, k] + 1] for k in range(3)], 1)
        else:
            e = np.linspace(0.0, 1.0, first + 1)
            lo = np.zeros((first, 3))
            hi = np.zeros((first, 3))
            lo[:, 0], hi[:, 0] = e[:-1], e[1:]
        parts.append(np.full(len(lo), p, np.int64))
        los.append(lo)
        his.append(hi)
    return np.concatenate(parts), np.concatenate(los), np.concatenate(his)


def _cut(
    fr: _Frame, piece: NDArray[np.int64], lo: Array, hi: Array, ways: int
) -> tuple[NDArray[np.int64], Array, Array, NDArray[np.int64]]:
    """Each box cut in ``ways`` equal parts across its widest variable (relative to its
    piece); the last array is each part's row before the cut."""
    span = np.where(fr.is_box[piece][:, None], fr.end[piece] - fr.start[piece], 1.0)
    span = np.maximum(span, 1e-300)
    rel = (hi - lo) / span
    rel[~fr.is_box[piece], 1:] = -1.0
    j = np.argmax(rel, axis=1)
    rows = np.arange(len(piece))
    a, b = lo[rows, j], hi[rows, j]
    parent = np.tile(rows, ways)
    jj = np.tile(j, ways)
    k = np.repeat(np.arange(ways), len(piece))
    nlo, nhi = lo[parent].copy(), hi[parent].copy()
    aa, bb = a[parent], b[parent]
    cut_lo = np.where(k == 0, aa, aa + (bb - aa) * (k / ways))
    cut_hi = np.where(k == ways - 1, bb, aa + (bb - aa) * ((k + 1) / ways))
    nlo[np.arange(len(parent)), jj] = cut_lo
    nhi[np.arange(len(parent)), jj] = cut_hi
    return piece[parent], nlo, nhi, parent


def _cut_all(
    fr: _Frame, piece: NDArray[np.int64], lo: Array, hi: Array
) -> tuple[NDArray[np.int64], Array, Array, NDArray[np.int64]]:
    """Each segment's cell cut in :data:`_WAYS` (as :func:`_cut`), each box of
    positions halved along every coordinate it spans (up to 8 children: the bounds
    are first order in the box's largest width, so one-way slabs would not sharpen
    them); the last array is each part's row before the cut."""
    box = fr.is_box[piece]
    rows = np.arange(len(piece))
    sp, slo, shi, spar = _cut(fr, piece[~box], lo[~box], hi[~box], _WAYS)
    parts = [(sp, slo, shi, rows[~box][spar])]
    bp, blo, bhi, bpar = piece[box], lo[box].copy(), hi[box].copy(), rows[box]
    for k in range(3):
        wide = bhi[:, k] > blo[:, k]
        mid = 0.5 * (blo[wide, k] + bhi[wide, k])
        lo2, hi2 = blo[wide].copy(), bhi[wide].copy()
        hi2[:, k] = mid
        blo[wide, k] = mid
        bp = np.concatenate([bp, bp[wide]])
        bpar = np.concatenate([bpar, bpar[wide]])
        blo = np.concatenate([blo, lo2])
        bhi = np.concatenate([bhi, hi2])
    parts.append((bp, blo, bhi, bpar))
    return (
        np.concatenate([q[0] for q in parts]),
        np.concatenate([q[1] for q in parts]),
        np.concatenate([q[2] for q in parts]),
        np.concatenate([q[3] for q in parts]),
    )


def _best_per_owner(
    owner: NDArray[np.int64], value: Array
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``(owners, rows)``: each owner's row of largest ``value``."""
    order = np.lexsort((value, owner))
    last = np.ones(len(order), bool)
    last[:-1] = owner[order][1:] != owner[order][:-1]
    best = order[last]
    return owner[best], best


def worst_condition(
    problem: Problem,
    length: float,
    R1: Array,
    r1: Array,
    *,
    rel: float = 1e-7,
    max_rounds: int = 200,
    decide: float | None = None,
) -> Worst:
    """Enclose the largest condition number of J over the workspace, per design (N,).

    The branch and bound of the module.  With ``decide``, a design is done as
    soon as its enclosure is on one side of it (``lower > decide`` or ``upper <=
    decide``): a verdict, not a value (``feasible``).  ``upper`` is infinite where a
    singular pose cannot be excluded (``lower`` infinite: a pose where J has
    lost rank to rounding, the float condition number over :data:`LOST`).
    The witness ``target`` is the piece (from 0), ``point`` (N, 8) the pose
    (``R1, r1, lambda`` or ``R1, r1, x, y, z``).
    """
    fr = frame(problem)
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    # The memory bound: at most START_ITEMS items (design, part) at the start (fewer
    # parts per piece on long paths), the designs in chunks.
    n_pieces = len(fr.start)
    first = int(min(_FIRST, max(1, START_ITEMS // max(1, n_pieces))))
    p0, lo0, hi0 = _start(fr, first)
    per = max(1, START_ITEMS // len(p0))
    if len(R1) > per:
        parts = [
            _worst(
                fr, R1[a : a + per], r1[a : a + per], p0, lo0, hi0, length, rel, max_rounds, decide
            )
            for a in range(0, len(R1), per)
        ]
        return Worst(*(np.concatenate([getattr(w, f) for w in parts]) for f in _FIELDS))
    return _worst(fr, R1, r1, p0, lo0, hi0, length, rel, max_rounds, decide)


_FIELDS = ("lower", "upper", "target", "point", "value", "converged")


def _worst(
    fr: _Frame,
    R1: Array,
    r1: Array,
    p0: NDArray[np.int64],
    lo0: Array,
    hi0: Array,
    length: float,
    rel: float,
    max_rounds: int,
    decide: float | None,
) -> Worst:
    """:func:`worst_condition` on one chunk of designs, from the parts ``p0, lo0, hi0``."""
    N = len(R1)
    T = len(p0)
    owner = np.repeat(np.arange(N, dtype=np.int64), T)
    piece = np.tile(p0, N)
    lo, hi = np.tile(lo0, (N, 1)), np.tile(hi0, (N, 1))
    return _search(fr, R1, r1, owner, piece, lo, hi, length, rel, max_rounds, decide)


def worst_of_items(
    fr: _Frame,
    R1: Array,
    r1: Array,
    owner: NDArray[np.int64],
    piece: NDArray[np.int64],
    lo: Array,
    hi: Array,
    length: float,
    *,
    rel: float | Array = 1e-7,
    max_rounds: int = 200,
    decide: float | None = None,
) -> Worst:
    """:func:`worst_condition` per design (N,) over only its own pose boxes: the rows
    ``owner == k`` of ``piece``, ``lo``, ``hi`` are design ``k``'s (a working set;
    ``target`` and ``point`` as there); ``rel`` a width or one per design.  A design
    with no row gets ``(-inf, inf)``."""
    return _search(
        fr,
        np.asarray(R1, float),
        np.asarray(r1, float),
        np.asarray(owner, np.int64),
        np.asarray(piece, np.int64),
        np.asarray(lo, float),
        np.asarray(hi, float),
        length,
        rel,
        max_rounds,
        decide,
    )


def _search(
    fr: _Frame,
    R1: Array,
    r1: Array,
    owner: NDArray[np.int64],
    piece: NDArray[np.int64],
    lo: Array,
    hi: Array,
    length: float,
    rel: float | Array,
    max_rounds: int,
    decide: float | None,
) -> Worst:
    """The branch and bound from the item boxes ``owner`` (a design), ``piece``,
    ``lo``, ``hi``.

    Each box is bounded once (its bounds kept while it waits).  A round cuts every
    box left, or, past :data:`CUT_BUDGET` of them, best first: the boxes of largest
    upper end relative to their design's incumbent (and each design's
    :data:`CUT_EACH` best), the others waiting with their bounds.  Close to a
    singular pose the bounds are first order only on small boxes and a 3-D box's
    boxes would multiply by :data:`_WAYS` a round; best first, the incumbent
    reaches the maximum (a corner, once its box is thin) while few boxes are cut,
    and then prunes the waiting ones."""
    N = len(R1)
    L, U, w_t, w_x, w_v, converged = _bounds(N)
    design = np.stack([R1, r1], 1)
    n = len(piece)
    # The cached bounds of each box (nan: not bounded yet).
    up = np.full(n, np.nan)
    cv = np.full(n, -np.inf)  # the centre's value reached
    plo = np.full((n, 3), -np.inf)
    phi = np.full((n, 3), np.inf)
    for _ in range(max_rounds):
        if not len(piece):
            break
        new = np.flatnonzero(np.isnan(up))
        if len(new):
            enc = enclose(fr, piece[new], design[owner[new]], lo[new], hi[new], length)
            low = np.where(enc.centre > LOST, np.inf, enc.lower)
            centre, up_new = enc.centre, enc.upper.copy()
            o, bb = _best_per_owner(owner[new], low)
            better = low[bb] > L[o]
            ob, bb = o[better], bb[better]
            L[ob], w_t[ob], w_v[ob] = low[bb], piece[new][bb], centre[bb]
            w_x[ob, 0], w_x[ob, 1] = R1[ob], r1[ob]
            w_x[ob, 2:5] = 0.5 * (lo[new][bb] + hi[new][bb])
            seg = ~fr.is_box[piece[new][bb]]
            w_x[ob[seg], 3:5] = 0.0
            # The boxes the cheap enclosure leaves (above the incumbent, and above
            # decide where there is one) get the mean-value form and the pose gradient.
            need = (up_new >= L[owner[new]]) & np.isfinite(L[owner[new]])
            if decide is not None:
                need &= up_new > decide
            if need.any():
                ix = new[need]
                up_mv, plo[ix], phi[ix] = _pose_bounds(
                    fr, piece[ix], design[owner[ix]], lo[ix], hi[ix], length
                )
                up_new[need] = np.minimum(up_new[need], up_mv)
            up[new] = up_new
            cv[new] = low
        U_now = np.full(N, -np.inf)
        np.maximum.at(U_now, owner, up)
        live = np.unique(owner)
        U[live] = np.minimum(U[live], U_now[live])
        with np.errstate(invalid="ignore"):
            # _tolerance's test, with one width per design allowed.
            done = ((U - L) <= rel * np.maximum(np.abs(L), 1.0)) | np.isinf(L)
        if decide is not None:
            done |= (L > decide) | (U <= decide)
        converged |= done
        keep = ~done[owner] & (up >= L[owner])
        if not keep.any():
            break
        owner, piece, lo, hi = owner[keep], piece[keep], lo[keep].copy(), hi[keep].copy()
        up, cv, plo, phi = up[keep], cv[keep], plo[keep], phi[keep]
        # A monotone coordinate: the box's maximum is on its face at the rising end (the
        # same supremum, one dimension fewer: a maximum at a corner or a segment's end
        # becomes a thin box, its centre that very pose).
        moving = hi > lo
        moving[~fr.is_box[piece], 1:] = False
        rise, fall = moving & (plo > 0), moving & (phi < 0)
        lo[rise] = hi[rise]
        hi[fall] = lo[fall]
        moved = np.any(rise | fall, axis=1)
        up[moved] = np.nan
        plo[moved], phi[moved] = -np.inf, np.inf
        thin = ~np.any(hi > lo, axis=1)
        cut = ~thin
        wait = np.zeros(len(piece), bool)
        if int(cut.sum()) > CUT_BUDGET:
            wait = cut & ~_best_first(owner, up, cv, L, cut)
            cut &= ~wait
        stay = thin | wait
        if _WAYS * int(cut.sum()) + int(stay.sum()) > MAX_ITEMS:
            break
        pc, clo, chi, parent = _cut_all(fr, piece[cut], lo[cut], hi[cut])
        m = len(pc)
        owner = np.concatenate([owner[stay], owner[cut][parent]])
        piece = np.concatenate([piece[stay], pc])
        lo = np.concatenate([lo[stay], clo])
        hi = np.concatenate([hi[stay], chi])
        up = np.concatenate([up[stay], np.full(m, np.nan)])
        cv = np.concatenate([cv[stay], np.full(m, -np.inf)])
        plo = np.concatenate([plo[stay], np.full((m, 3), -np.inf)])
        phi = np.concatenate([phi[stay], np.full((m, 3), np.inf)])
    return Worst(L, np.maximum(U, L), w_t, w_x, w_v, converged)


#: Boxes one round of :func:`_search` cuts at most (past it: best first).
CUT_BUDGET = 1 << 12
#: Boxes of each design cut every round whatever the budget (its best first).
CUT_EACH = 4


def _best_first(
    owner: NDArray[np.int64], up: Array, cv: Array, L: Array, cut: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """Which of the boxes ``cut`` a round of :func:`_search` cuts now: half the
    :data:`CUT_BUDGET` of largest upper end ``up`` and half of largest centre value
    ``cv`` (where the incumbent rises), each relative to their design's incumbent,
    and each design's largest of both, its share of the budget (at least
    :data:`CUT_EACH`; a box not yet bounded, ``nan``, first)."""
    idx = np.flatnonzero(cut)
    # Each design's share of the budget, at least CUT_EACH.
    each = max(CUT_EACH, CUT_BUDGET // max(1, len(np.unique(owner[idx]))))
    Lo = L[owner[idx]]
    scale = np.maximum(np.abs(Lo), 1.0)
    chosen = np.zeros(len(owner), bool)
    for v in (up[idx], cv[idx]):
        with np.errstate(invalid="ignore", over="ignore"):
            score = (v - Lo) / scale
        score = np.where(np.isnan(score), np.inf, score)
        chosen[idx[np.argsort(-score, kind="stable")[: CUT_BUDGET // 2]]] = True
        # Each design's best few: sorted by design, then score, descending.
        order = np.lexsort((-score, owner[idx]))
        o = owner[idx][order]
        rank = np.arange(len(o)) - np.searchsorted(o, o, side="left")
        chosen[idx[order[rank < each]]] = True
    return chosen


#: Items one call of :func:`item_bounds` takes in :func:`_pose_bounds` (its memory).
_BOUNDS_CHUNK = 1 << 15


def _pose_bounds(
    fr: _Frame, piece: NDArray[np.int64], design: Array, lo: Array, hi: Array, length: float
) -> tuple[Array, Array, Array]:
    """Per item at a thin design: an upper end over the pose box (the smaller of the
    first-order form and the mean-value form ``cond_up(p_c) exp(sum_k |g_k| t_k)``,
    ``[g_k]`` :func:`item_bounds`' enclosure of ``d log cond / d t_k`` over the box,
    ``t_k`` its half widths: second order about a maximum, where the Lipschitz form's
    first order leaves ``rho^(-k/2)`` boxes of a ``k``-dimensional flat maximum above
    the incumbent) and ``plo``, ``phi`` (N, 3)."""
    n = len(piece)
    up = np.empty(n)
    plo, phi = np.empty((n, 3)), np.empty((n, 3))
    for a in range(0, n, _BOUNDS_CHUNK):
        sl = slice(a, min(n, a + _BOUNDS_CHUNK))
        m = sl.stop - a
        b = item_bounds(
            fr,
            piece[sl],
            design[sl],
            np.zeros((m, 2)),
            lo[sl],
            hi[sl],
            length,
            pose_gradient=True,
            pose_only=True,
            cluster=True,
        )
        th = 0.5 * (hi[sl] - lo[sl])
        with np.errstate(invalid="ignore", over="ignore"):
            g = np.maximum(np.abs(b.plo), np.abs(b.phi))
            spread = np.sum(np.where(th > 0, g * th, 0.0), axis=1) * (1 + _WIDEN)
            mv = b.centre_upper * np.exp(spread) * (1 + _WIDEN)
        up[sl] = np.minimum(b.upper_thin, np.where(np.isnan(mv), np.inf, mv))
        plo[sl], phi[sl] = b.plo, b.phi
    return up, plo, phi


# --- the design gradient (the region: item_bounds' singular-value form) ---------------


def _rows(
    fr: _Frame, piece: NDArray[np.int64], design: Array, t: Array, length: float
) -> tuple[Array, Array, Array, Array, Array]:
    """At points: ``J`` (N, legs, 6), ``dJ/dR1``, ``dJ/dr1`` (N, legs, 6), ``|AB_i|``
    (N, legs) and the scale of the float error (N,)."""
    P = _positions(fr, piece, t)
    R1, r1 = design[:, 0], design[:, 1]
    w = fr.w_lo[piece] * 0.5 + fr.w_hi[piece] * 0.5
    u = np.broadcast_to(fr.u[None], w.shape)
    AB = P[:, None, :] + r1[:, None, None] * w - R1[:, None, None] * u
    a = np.sqrt(np.sum(AB * AB, axis=2))
    n = AB / a[..., None]

    def perp(b: Array) -> Array:  # (I - n n^T) b / |a|
        out: Array = (b - n * np.sum(n * b, axis=2, keepdims=True)) / a[..., None]
        return out

    nR = perp(-u)
    nr = perp(w)
    rr = r1[:, None, None]
    J = np.concatenate([n, rr * np.cross(w, n) / length], axis=2)
    JR = np.concatenate([nR, rr * np.cross(w, nR) / length], axis=2)
    Jr = np.concatenate([nr, (np.cross(w, n) + rr * np.cross(w, nr)) / length], axis=2)
    scale = np.abs(P).sum(axis=1) + np.abs(R1) + np.abs(r1) + 1.0
    return J, JR, Jr, a, scale


def gradient_enclosure(
    fr: _Frame,
    piece: NDArray[np.int64],
    design: Array,
    design_rad: Array,
    t_lo: Array,
    t_hi: Array,
    length: float,
) -> tuple[Array, Array]:
    """``(lo, hi)`` (N, 2): every ``d log cond_2(J) / d(R1, r1)`` over the item boxes
    (docs/derivation.md section 13; infinite where a gap or a leg's length is not
    bounded away from 0 on the box).

    With ``A = J^T J``, ``lambda_k`` its eigenvalues (``sigma_k^2``), ``v_k`` their
    vectors: ``d lambda_k = v_k^T M v_k``, ``M = dJ^T J + J^T dJ``, and ``d log
    cond = (d lambda_1 / lambda_1 - d lambda_n / lambda_n) / 2``.  Over the box,
    ``||J - J_c|| <= delta`` (:func:`enclose`'s), ``||dJ - dJ_c|| <= delta'`` (the
    map ``a -> (I - n n^T) b / |a|`` has derivative at most :data:`_HESS` ``/ |a|^2``
    for a unit ``b``: ``D^2 N(a)``'s norm, ``2 / sqrt 3`` at most, docs/derivation.md
    section 13, 2c; it was ``6``), so
    ``||A - A_c|| <= eta = delta (2 s_1 + delta)``, ``||M - M_c|| <= mu = 2
    (delta' ||J_c|| + ||dJ_c|| delta + delta' delta)``; the eigenvalues move by
    ``eta`` (Weyl) and the vectors by ``sin theta <= eta / (gap_k - eta)`` (the
    residual bound: the other eigenvalues are ``gap_k - eta`` away), whence
    ``|v^T M v - v_c^T M_c v_c| <= mu + 2 s (||M_c v_c|| + mu) + 2 s^2 (||M_c|| +
    mu)``.
    """
    N = len(piece)
    tc = 0.5 * (t_lo + t_hi)
    th = 0.5 * (t_hi - t_lo)
    seg_len = np.linalg.norm(fr.end[piece] - fr.start[piece], axis=1)
    rho_P = np.where(fr.is_box[piece], np.sqrt(np.sum(th * th, axis=1)), th[:, 0] * seg_len)
    rho_R, rho_r = design_rad[:, 0], design_rad[:, 1]
    rho = (rho_P + rho_R + rho_r) * (1 + _WIDEN)
    r1c = np.abs(design[:, 1])[:, None]
    lo = np.full((N, 2), -np.inf)
    hi = np.full((N, 2), np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        J, JR, Jr, a, scale = _rows(fr, piece, design, tc, length)
        finite = np.all(np.isfinite(J), axis=(1, 2)) & np.all(a > 0, axis=1)
        finite &= np.all(np.isfinite(JR), axis=(1, 2)) & np.all(np.isfinite(Jr), axis=(1, 2))
        if not finite.any():
            return lo, hi
        sel = np.flatnonzero(finite)
        J, JR, Jr, a, scale = J[sel], JR[sel], Jr[sel], a[sel], scale[sel]
        rho, r1c, rho_r = rho[sel], r1c[sel], rho_r[sel][:, None]
        _, s, Vt = np.linalg.svd(J)
        lam = s * s
        frob = np.sqrt(np.sum(J * J, axis=(1, 2)))
        f = 32 * _EPS * scale[:, None] / a
        fm = (r1c * f + 8 * _EPS * r1c) / length
        float_err = np.sqrt(3 * np.sum(f * f + fm * fm, axis=1)) + SVD_MARGIN * frob
        m = a - rho[:, None]
        ok = np.all(m > 0, axis=1)
        dn = rho[:, None] / m
        e = np.sqrt(np.sum(dn * dn + ((rho_r + r1c * dn) / length) ** 2, axis=1))
        delta = (e + float_err) * (1 + _WIDEN)
        # The derivative's variation over the box, per design coordinate.
        d2 = _HESS * rho[:, None] / (m * m)
        dR = np.sqrt(np.sum(d2 * d2 + ((rho_r / m + r1c * d2) / length) ** 2, axis=1))
        dr = np.sqrt(np.sum(d2 * d2 + ((dn + rho_r / m + r1c * d2) / length) ** 2, axis=1))
        g_err = 64 * _EPS * scale[:, None] / (a * a)
        g_float = np.sqrt(6 * np.sum(g_err * g_err * (1 + (1 + r1c) ** 2 / length**2), axis=1))
        s1 = s[:, 0]
        eta = delta * (2 * s1 + delta) * (1 + _WIDEN)
        l1_lo, l1_hi = lam[:, 0] - eta, lam[:, 0] + eta
        ln_lo, ln_hi = lam[:, -1] - eta, lam[:, -1] + eta
        ok &= ln_lo > 0
        normJ = s1
        nv = lam.shape[1]
        out_lo = np.full((len(sel), 2), -np.inf)
        out_hi = np.full((len(sel), 2), np.inf)
        for k, (dJ, dvar) in enumerate(((JR, dR), (Jr, dr))):
            dvar = (dvar + g_float) * (1 + _WIDEN)
            Mc = np.swapaxes(dJ, 1, 2) @ J
            Mc = Mc + np.swapaxes(Mc, 1, 2)
            normdJ = np.sqrt(np.sum(dJ * dJ, axis=(1, 2)))  # >= the 2-norm
            mu = 2 * (dvar * normJ + normdJ * delta + dvar * delta) * (1 + _WIDEN)
            normM = np.sqrt(np.sum(Mc * Mc, axis=(1, 2))) * (1 + 1e-10) + 1e-300
            parts = []
            for top in (True, False):
                # The extreme eigenvector at any point of the box lies within sin <= eta /
                # (gap_j - eta) of the span S of the centre's j extreme vectors (gap_j:
                # to the (j+1)-th); there v^T M v is within the eigenvalues of S^T M S,
                # widened by mu + 2 sin (1 + sin) (||M_c|| + mu).  Each j gives an
                # enclosure: their intersection is one.
                e_lo = np.full(len(sel), -np.inf)
                e_hi = np.full(len(sel), np.inf)
                for j in range(1, min(4, nv)):
                    if top:
                        S = np.swapaxes(Vt[:, :j, :], 1, 2)
                        gap = lam[:, 0] - lam[:, j]
                    else:
                        S = np.swapaxes(Vt[:, nv - j :, :], 1, 2)
                        gap = lam[:, nv - 1 - j] - lam[:, -1]
                    sn_ = np.where(gap > 2 * eta, eta / (gap - eta), np.inf) + 1e-13
                    ev = np.linalg.eigvalsh(np.swapaxes(S, 1, 2) @ Mc @ S)
                    r = mu + 2 * sn_ * (1 + sn_) * (normM + mu)
                    r = r * (1 + 1e-9) + 1e-13 * (normM + 1.0)  # the centre's float error
                    e_lo = np.maximum(e_lo, ev[:, 0] - r)
                    e_hi = np.minimum(e_hi, ev[:, -1] + r)
                parts.append((e_lo, e_hi))
            (a_lo, a_hi), (b_lo, b_hi) = parts
            # d log cond = (d l1 / l1 - d ln / ln) / 2, in interval arithmetic.
            t1 = np.stack([a_lo / l1_lo, a_lo / l1_hi, a_hi / l1_lo, a_hi / l1_hi])
            t2 = np.stack([b_lo / ln_lo, b_lo / ln_hi, b_hi / ln_lo, b_hi / ln_hi])
            glo = 0.5 * (t1.min(axis=0) - t2.max(axis=0))
            ghi = 0.5 * (t1.max(axis=0) - t2.min(axis=0))
            pad = 1e-12 * (np.abs(glo) + np.abs(ghi)) + 1e-300
            good = ok & np.isfinite(glo) & np.isfinite(ghi)
            out_lo[:, k] = np.where(good, glo - pad, -np.inf)
            out_hi[:, k] = np.where(good, ghi + pad, np.inf)
    lo[sel], hi[sel] = out_lo, out_hi
    return lo, hi


def loses_rank(problem: Problem, R1: float, r1: float, ratio: float = 1e-8) -> bool:
    """Whether J loses rank somewhere in the workspace at the shared design ``(R1, r1)``.

    Proved, not sampled: true when the branch and bound of :func:`worst_condition`
    finds a pose whose condition number (``sigma_1 / sigma_k``, ``k = min(legs,
    6)``) is certainly above ``1 / ratio`` (the threshold of
    :data:`gough_design.singular.RANK_RATIO`), between any sampled poses too.
    J's rotational half is scaled by ``|r1|`` (a scale changes no rank).  False
    for workspaces with orientation ranges (not covered here).
    """
    if any(pc.euler_range_deg is not None for pc in pieces(problem)):
        return False
    length = abs(float(r1)) or 1.0
    w = worst_condition(problem, length, np.array([float(R1)]), np.array([float(r1)]), rel=1e-3)
    return bool(w.lower[0] > 1.0 / ratio)


def sv_gradient_enclosure(
    fr: _Frame,
    piece: NDArray[np.int64],
    design: Array,
    design_rad: Array,
    t_lo: Array,
    t_hi: Array,
    length: float,
) -> tuple[Array, Array]:
    """``(lo, hi)`` (N, 2): every ``d log cond_2(J) / d(R1, r1)`` over the item boxes
    (:func:`item_bounds`'s ``glo``, ``ghi``)."""
    b = item_bounds(fr, piece, design, design_rad, t_lo, t_hi, length)
    return b.glo, b.ghi


class ItemBounds:
    """Per item box ``D x B`` (design box ``D``, pose box ``B``), from one SVD at its
    centre ``(c, p_c)``: ``upper`` over ``D x B``; ``upper_thin`` over ``{c} x B``;
    ``lower_pose`` over ``D x {p_c}``; ``centre`` the float condition number at the
    centre and ``centre_lower`` a lower bound of the exact one; ``glo``, ``ghi`` (N, 2)
    the design gradient of ``log cond`` over ``D x B`` (infinite where not proved);
    ``sigma`` (N, 4) brackets ``sigma_1`` and ``sigma_n`` over ``D x B``: ``[s1_lo, s1_hi,
    sn_lo, sn_hi]`` (Weyl's and :meth:`_FirstOrder.separation`'s)."""

    __slots__ = (
        "centre",
        "centre_lower",
        "centre_upper",
        "ghi",
        "glo",
        "lower_pose",
        "phi",
        "plo",
        "sigma",
        "upper",
        "upper_thin",
    )

    def __init__(self, **kw: Array) -> None:
        for k, v in kw.items():
            setattr(self, k, v)

    upper: Array
    upper_thin: Array
    lower_pose: Array
    centre: Array
    centre_lower: Array
    centre_upper: Array
    glo: Array
    ghi: Array
    plo: Array
    phi: Array
    sigma: Array


def item_bounds(
    fr: _Frame,
    piece: NDArray[np.int64],
    design: Array,
    design_rad: Array,
    t_lo: Array,
    t_hi: Array,
    length: float,
    pose_gradient: bool = False,
    pose_only: bool = False,
    sharpen_above: float | Array = 0.0,
    cluster: bool = False,
) -> ItemBounds:
    """:func:`enclose`'s bounds over ``D x B``, ``{c} x B`` and ``D x {p_c}`` and the
    gradient enclosure, all from one SVD of ``J`` at the item's centre; with
    ``pose_gradient``, ``plo``, ``phi`` (N, 3) enclose ``d log cond / d t_k`` over ``D
    x B`` too (the pose coordinates of :func:`_pose_derivatives`; else infinite), and
    with ``pose_only`` not the design gradient (``glo``, ``ghi`` left infinite);
    ``upper`` and ``upper_thin`` take :func:`_vertex_upper`'s bound too where the Weyl
    bound is above ``sharpen_above`` and the centre's condition number below it (one
    value or one per item, 0 for every item; the callers' use: a bound below it is
    decided, and none is below the centre's value); with ``cluster``, that bound
    takes :func:`_cluster_lower`'s too (the check's pose boxes: sharp close to a
    singular pose, where the region's design boxes gain little from it for its price).

    The enclosures are :func:`enclose`'s (the same ``e``, float error and Weyl
    bound, only the radii differ).  The gradient (docs/derivation.md, "The
    conditioning's region"): over the box ``||J - J_c|| <= delta`` (as
    :func:`enclose`), ``||dJ - dJ_c|| <= delta'`` (as :func:`gradient_enclosure`).
    Weyl: every singular value is within ``delta`` of the centre's.  Where ``gap =
    s_{n-1} - s_n > 2 delta`` and ``s_n > 2 delta``, ``sigma_n`` is simple and
    positive on the box, so differentiable, with ``d sigma_n = u^T dJ v``.  In the
    Jordan-Wielandt matrix ``[[0, J], [J^T, 0]]`` (eigenvalues ``+-sigma_k``,
    eigenvectors ``z = (u, +-v) / sqrt 2``) the Davis-Kahan theorem bounds the turn
    of ``z``: ``sin theta <= zeta = delta / min(gap - delta, 2 s_n - delta)``, so
    ``|z - z_c| <= sqrt 2 zeta`` and, with ``K = [[0, dJ], [dJ^T, 0]]`` (``u^T dJ v
    = z^T K z``), ``|u^T dJ v - u_c^T dJ_c v_c| <= delta' + 2 sqrt 2 zeta ||dJ_c||``.
    The same for ``sigma_1`` (``gap = s_1 - s_2``).  Then ``d log cond = d sigma_1
    / sigma_1 - d sigma_n / sigma_n`` in interval arithmetic over ``sigma_k`` in
    ``[s_k - delta, s_k + delta]``.
    """
    N = len(piece)
    tc = 0.5 * (t_lo + t_hi)
    th = 0.5 * (t_hi - t_lo)
    seg_len = np.linalg.norm(fr.end[piece] - fr.start[piece], axis=1)
    rho_P = np.where(fr.is_box[piece], np.sqrt(np.sum(th * th, axis=1)), th[:, 0] * seg_len)
    rho_R, rho_r = design_rad[:, 0], design_rad[:, 1]
    inf = np.full(N, np.inf)
    out = ItemBounds(
        upper=inf.copy(),
        upper_thin=inf.copy(),
        lower_pose=np.ones(N),
        centre=np.full(N, np.nan),
        centre_lower=np.full(N, -np.inf),
        centre_upper=np.full(N, np.inf),
        glo=np.full((N, 2), -np.inf),
        ghi=np.full((N, 2), np.inf),
        plo=np.full((N, 3), -np.inf),
        phi=np.full((N, 3), np.inf),
        sigma=np.tile([0.0, np.inf, 0.0, np.inf], (N, 1)),
    )
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        J, JR, Jr, a, scale = _rows(fr, piece, design, tc, length)
        Jp, rp = _pose_derivatives(fr, piece, design, tc, th, length)
        finite = np.all(np.isfinite(J), axis=(1, 2)) & np.all(a > 0, axis=1)
        finite &= np.all(np.isfinite(JR), axis=(1, 2)) & np.all(np.isfinite(Jr), axis=(1, 2))
        finite &= np.all(np.isfinite(Jp), axis=(1, 2, 3))
        if not finite.any():
            return out
        sel = np.flatnonzero(finite)
        J, JR, Jr, a, scale = J[sel], JR[sel], Jr[sel], a[sel], scale[sel]
        Jp, rp = Jp[sel], rp[sel]
        r1c = np.abs(design[sel, 1])[:, None]
        rP, rR, rr = rho_P[sel], rho_R[sel], rho_r[sel]
        U, s, Vt = np.linalg.svd(J)
        frob = np.sqrt(np.sum(J * J, axis=(1, 2)))
        f = 32 * _EPS * scale[:, None] / a
        fm = (r1c * f + 8 * _EPS * r1c) / length
        d0 = (np.sqrt(3 * np.sum(f * f + fm * fm, axis=1)) + SVD_MARGIN * frob) * (1 + _WIDEN)
        d0 = d0 + 1e-300
        s1, sn = s[:, 0], s[:, -1]
        g_err = 64 * _EPS * scale[:, None] / (a * a)
        g_float = np.sqrt(6 * np.sum(g_err * g_err * (1 + (1 + r1c) ** 2 / length**2), axis=1))
        # The first-order form: J(x) - J_c = sum_k dx_k dJ_k(c) + a remainder (docs/
        # derivation.md, "The conditioning's region": first order), the derivatives
        # along R1, r1 and the pose coordinates with their radii.
        # A segment moves along one pose coordinate: the others (radius 0) are left out
        # where no item is a box's.
        n_pose = Jp.shape[1] if fr.is_box[piece[sel]].any() else 1
        Jp, rp = Jp[:, :n_pose], rp[:, :n_pose]
        derivs = [JR, Jr] + [Jp[:, k] for k in range(n_pose)]
        frobs = [np.sqrt(np.sum(D * D, axis=(1, 2))) * (1 + 1e-10) + g_float for D in derivs]

        def remainder(rho: Array, rho_d: Array) -> Array:
            rho = rho * (1 + _WIDEN)
            m = a - rho[:, None]
            rn = np.where(m > 0, _HESS * 0.5 * rho[:, None] ** 2 / (m * m), np.inf)
            rm = (rho_d[:, None] * rho[:, None] / m + (r1c + rho_d[:, None]) * rn) / length
            out_: Array = np.sqrt(np.sum(rn * rn + rm * rm, axis=1))
            return out_

        def spread(rho: Array, rho_d: Array, radii: list[Array]) -> tuple[Array, Array]:
            rho = rho * (1 + _WIDEN)
            m = a - rho[:, None]
            dn = np.where(m > 0, rho[:, None] / m, np.inf)
            e = np.sqrt(np.sum(dn * dn + ((rho_d[:, None] + r1c * dn) / length) ** 2, axis=1))
            first = sum(r * fk for r, fk in zip(radii, frobs, strict=True)) + remainder(rho, rho_d)
            e = np.minimum(e, first)
            return (e + d0) * (1 + _WIDEN), m

        def upper(delta: Array) -> Array:
            up = np.where(sn > delta, (s1 + delta) / (sn - delta) * (1 + _WIDEN), np.inf)
            return np.where(np.isnan(up), np.inf, up)

        zero = np.zeros(len(sel))
        pose_r = [rp[:, k] for k in range(rp.shape[1])]
        radii = [rR, rr] + pose_r
        delta, m = spread(rP + rR + rr, rr, radii)
        raw = [np.sqrt(np.sum(D * D, axis=(1, 2))) * (1 + 1e-10) for D in derivs]
        up_whole = upper(delta)
        # The brackets of sigma_1 and sigma_n over D x B (2b': first order, any cluster),
        # and their upper end of cond: before the vertex bound, which it often spares.
        first = _FirstOrder(derivs, radii, remainder(rP + rR + rr, rr) + d0, delta, U, Vt)
        s1_lo, s1_hi = s1 - delta, s1 + delta
        sn_lo, sn_hi = sn - delta, sn + delta
        for m_c in range(1, min(CLUSTER, s.shape[1] - 1) + 1):
            _, _, lo_c, hi_c = first.separation(s, m_c, True)
            s1_lo, s1_hi = np.maximum(s1_lo, lo_c), np.minimum(s1_hi, hi_c)
            _, _, lo_c, hi_c = first.separation(s, m_c, False)
            sn_lo, sn_hi = np.maximum(sn_lo, lo_c), np.minimum(sn_hi, hi_c)
        out.sigma[sel] = np.stack([s1_lo, s1_hi, sn_lo, sn_hi], axis=1)
        up_sep = np.where(sn_lo > 0, s1_hi / np.where(sn_lo > 0, sn_lo, 1.0) * (1 + _WIDEN), np.inf)
        up_whole = np.minimum(up_whole, np.where(np.isnan(up_sep), np.inf, up_sep))
        up_thin = upper(spread(rP, zero, [zero, zero] + pose_r)[0])
        above = np.broadcast_to(np.asarray(sharpen_above, float), (N,))[sel]
        thin_design = not (np.any(rR > 0) or np.any(rr > 0))

        def sharpen(up: Array, radii_v: list[Array], rho_d: Array, rho_all: Array) -> None:
            # The first-order form's vertex bound (docs/derivation.md, "The conditioning's
            # region", 2d), over R1, r1 and the pose's first coordinate, where Weyl's is
            # above ``sharpen_above`` and the centre's value below it (else no upper end
            # is); in place.
            rows = np.flatnonzero((up > above) & ((above <= 0) | (s1 < above * sn)))
            if VERTEX_UPPER and len(rows):
                vert = _vertex_upper(
                    J[rows],
                    frob[rows],
                    [D[rows] for D in derivs],
                    [nk[rows] for nk in raw],
                    g_float[rows],
                    [r[rows] for r in radii_v],
                    3,
                    (remainder(rho_all, rho_d) + d0)[rows],
                    (U[rows], s[rows], Vt[rows]) if cluster else None,
                )
                up[rows] = np.minimum(up[rows], vert)

        if not thin_design:
            sharpen(up_whole, radii, rr, rP + rR + rr)
        out.upper[sel] = up_whole
        d_pose, m_pose = spread(rR + rr, rr, [rR, rr] + [zero] * len(pose_r))
        # sigma_n(J(d)) <= |J(d) v_n| for the centre's vector v_n: by the mean value
        # theorem along [c, d], at most s_n + d0 + sum_k r_k sup_D |dJ_k v_n|, with
        # |dJ_k v_n| <= |dJ_k(c) v_n| + delta'_k (over D x {p_B}): the true slope of
        # sigma_n, far below Weyl's ||J - J_c|| where J nears rank loss.
        rho_p = (rR + rr) * (1 + _WIDEN)
        ok_p = np.all(m_pose > 0, axis=1)
        dn_p = rho_p[:, None] / m_pose
        d2_p = _HESS * rho_p[:, None] / (m_pose * m_pose)
        vn = Vt[:, -1, :]
        sn_up = sn + d0
        for rad, dJ, dvar in (
            (
                rR,
                JR,
                np.sqrt(np.sum(d2_p**2 + ((rr[:, None] / m_pose + r1c * d2_p) / length) ** 2, 1)),
            ),
            (
                rr,
                Jr,
                np.sqrt(
                    np.sum(d2_p**2 + ((dn_p + rr[:, None] / m_pose + r1c * d2_p) / length) ** 2, 1)
                ),
            ),
        ):
            slope = np.linalg.norm(np.einsum("nij,nj->ni", dJ, vn), axis=1) * (1 + 1e-10)
            sn_up = sn_up + rad * (slope + (dvar + g_float) * (1 + _WIDEN) + 1e-12)
        sn_up = np.where(ok_p, sn_up * (1 + _WIDEN), np.inf)
        low = np.maximum((s1 - d_pose) / np.minimum(sn + d_pose, sn_up) * (1 - _WIDEN), 1.0)
        out.lower_pose[sel] = np.where(np.isnan(low), 1.0, low)
        out.centre[sel] = np.where(sn > 0, s1 / sn, np.inf)
        c_low = np.maximum((s1 - d0) / (sn + d0) * (1 - _WIDEN), 1.0)
        out.centre_lower[sel] = np.where(np.isnan(c_low), -np.inf, c_low)
        c_up = np.where(sn > d0, (s1 + d0) / (sn - d0) * (1 + _WIDEN), np.inf)
        out.centre_upper[sel] = np.where(np.isnan(c_up), np.inf, c_up)
        # The gradient over D x B.
        ok = np.all(m > 0, axis=1)
        rho = (rP + rR + rr) * (1 + _WIDEN)
        rho_r_ = rr[:, None]
        dn = rho[:, None] / m
        d2 = _HESS * rho[:, None] / (m * m)
        dR = np.sqrt(np.sum(d2 * d2 + ((rho_r_ / m + r1c * d2) / length) ** 2, axis=1))
        dr = np.sqrt(np.sum(d2 * d2 + ((dn + rho_r_ / m + r1c * d2) / length) ** 2, axis=1))
        ok &= sn_lo > 0
        axes = [] if pose_only else [(JR, dR), (Jr, dr)]
        if pose_gradient:
            # d J / d t_k = DN[b_k] (and its rotational half), b_k the pose direction
            # (a segment's end - start, a box's unit axis): it varies by HESS rho |b_k|
            # / m^2 per leg over the box, as the design's derivatives.
            blen = np.where(fr.is_box[piece[sel]], 1.0, seg_len[sel])[:, None]
            d2p = d2 * blen
            dP = np.sqrt(np.sum(d2p * d2p + ((rho_r_ * blen / m + r1c * d2p) / length) ** 2, 1))
            axes += [(Jp[:, k], dP) for k in range(n_pose)]
        out_lo = np.full((len(sel), len(axes)), -np.inf)
        out_hi = np.full((len(sel), len(axes)), np.inf)
        for k, (dJ, dvar) in enumerate(axes):
            dvar = (dvar + g_float) * (1 + _WIDEN)
            normdJ = np.sqrt(np.sum(dJ * dJ, axis=(1, 2))) * (1 + 1e-10)  # >= the 2-norm
            kd = k + (2 if pose_only else 0)  # its place in first's derivatives
            a_lo, a_hi = _cluster_slope(s, first, kd, dvar, normdJ, True)
            b_lo, b_hi = _cluster_slope(s, first, kd, dvar, normdJ, False)
            t1 = np.stack([a_lo / s1_lo, a_lo / s1_hi, a_hi / s1_lo, a_hi / s1_hi])
            t2 = np.stack([b_lo / sn_lo, b_lo / sn_hi, b_hi / sn_lo, b_hi / sn_hi])
            glo = t1.min(axis=0) - t2.max(axis=0)
            ghi = t1.max(axis=0) - t2.min(axis=0)
            pad = 1e-12 * (np.abs(glo) + np.abs(ghi)) + 1e-300
            good = ok & np.isfinite(glo) & np.isfinite(ghi)
            out_lo[:, k] = np.where(good, glo - pad, -np.inf)
            out_hi[:, k] = np.where(good, ghi + pad, np.inf)
        nd = 0 if pose_only else 2
        if not pose_only:
            out.glo[sel], out.ghi[sel] = out_lo[:, :2], out_hi[:, :2]
        # upper_thin serves the mean-value form (and the pose's share of the gap): only
        # where the design gradient is enclosed (every row when there is no design box).
        if not pose_only:
            above = np.where(np.all(np.isfinite(out_lo[:, :2]), axis=1), above, np.inf)
        sharpen(up_thin, [zero, zero] + pose_r, zero, rP)
        out.upper_thin[sel] = up_thin
        if thin_design:
            out.upper[sel] = np.minimum(up_whole, up_thin)
        if pose_gradient:
            k_p = len(axes) - nd
            out.plo[sel, :k_p], out.phi[sel, :k_p] = out_lo[:, nd:], out_hi[:, nd:]
            # A segment's other two pose coordinates do not move it.
            out.plo[sel, k_p:], out.phi[sel, k_p:] = 0.0, 0.0
    return out


#: Largest cluster of singular values whose subspace the gradient enclosure uses.
CLUSTER = 3
#: Rounds of :meth:`_FirstOrder.separation`'s bounds of the turn along each eigenvector.
SEPARATION_ROUNDS = 6
#: ``upper`` and ``upper_thin`` also take :func:`_vertex_upper`'s bound (the smaller).
VERTEX_UPPER = True


def _vertex_upper(
    J: Array,
    frob: Array,
    derivs: list[Array],
    norms: list[Array],
    g_float: Array,
    radii: list[Array],
    n_vert: int,
    rest: Array,
    svd: tuple[Array, Array, Array] | None = None,
) -> Array:
    """An upper bound (N,) of ``cond_2(J)`` over the item boxes from the first-order form
    ``J(x) = J_lin(dx) + R'``, ``J_lin = J_c + sum_k dx_k D_k`` (the float centre ``J``
    and derivatives ``derivs``, ``|dx_k| <= radii[k]``; ``||R'|| <= eps``: ``rest``, the
    remainder and ``J_c``'s float error, plus the derivatives' float error ``g_float``
    and the coordinates past the first ``n_vert``, Weyl's way).

    ``J_lin^T J_lin = A + sum_k dx_k S_k + E^T E`` (``A = J_c^T J_c``, ``S_k = J_c^T D_k
    + D_k^T J_c``, ``E = sum_k dx_k D_k``) and ``E^T E >= 0``, so ``sigma_n(J_lin)^2 >=
    lambda_min(A + sum_k dx_k S_k)``: a concave function of ``dx`` (a minimum of linear
    ones), whose minimum over the box is at a vertex; ``sigma_1(J_lin)^2 <=
    lambda_max(A + sum_k dx_k S_k) + ||E||^2``, convex, its maximum at a vertex.  Then
    Weyl for ``R'``: ``cond <= (sigma_1(J_lin) + eps) / (sigma_n(J_lin) - eps)``.
    The vertices' matrices and eigenvalues are floats: within ``512 eps (||J_c||_F +
    sum_k r_k ||D_k||_F)^2`` (their products, sums and LAPACK's backward error).
    Coordinates whose radii are all zero are left out (their vertices coincide).
    With the centre's float ``svd`` (``U, s, Vt``) of a square ``J`` (six legs),
    ``sigma_n(J_lin)`` is also bounded from below by :func:`_cluster_lower` (the larger
    bound kept).
    """
    N = len(J)
    eps = rest.copy()
    lin = np.zeros(N)
    chosen = _movers(radii, norms, n_vert)
    for k, (r, nk) in enumerate(zip(radii, norms, strict=True)):
        r = r * (1 + 1e-10)
        eps = eps + r * g_float
        if k in chosen:
            lin = lin + r * nk
        else:
            eps = eps + r * nk
    JT = np.swapaxes(J, 1, 2)
    A = JT @ J
    moving = [(radii[k] * (1 + 1e-10), JT @ derivs[k]) for k in sorted(chosen)]
    moving = [(r, S + np.swapaxes(S, 1, 2)) for r, S in moving]
    lmin = np.full(N, np.inf)
    lmax = np.full(N, -np.inf)
    for signs in itertools.product((-1.0, 1.0), repeat=len(moving)):
        M = A.copy()
        for sg, (r, S) in zip(signs, moving, strict=True):
            M += (sg * r)[:, None, None] * S
        ev = np.linalg.eigvalsh(M)
        lmin = np.minimum(lmin, ev[:, 0])
        lmax = np.maximum(lmax, ev[:, -1])
    with np.errstate(invalid="ignore", over="ignore"):
        margin = 512 * _EPS * (frob + lin) ** 2
        eps = eps * (1 + _WIDEN)
        sn_lo = np.sqrt(np.maximum(lmin - margin, 0.0)) * (1 - _WIDEN) - eps
        if svd is not None and J.shape[1] == J.shape[2]:
            chosen_r = [radii[k] for k in sorted(chosen)]
            chosen_d = [derivs[k] for k in sorted(chosen)]
            others = [k for k in range(len(radii)) if k not in chosen and np.any(radii[k] > 0)]
            cl = _cluster_lower(
                J,
                frob,
                svd,
                chosen_d,
                chosen_r,
                [derivs[k] for k in others],
                [radii[k] for k in others],
            )
            g_eps = rest + sum(r * (1 + 1e-10) * g_float for r in radii)
            sn_lo = np.maximum(sn_lo, cl * (1 - _WIDEN) - g_eps * (1 + _WIDEN))
        s1_hi = np.sqrt(lmax + margin + lin * lin) * (1 + _WIDEN) + eps
        up = np.where(sn_lo > 0, s1_hi / sn_lo * (1 + _WIDEN), np.inf)
    out: Array = np.where(np.isnan(up), np.inf, up)
    return out


def _movers(radii: list[Array], norms: list[Array], n_vert: int) -> list[int]:
    """The (at most) ``n_vert`` coordinates that move ``J`` the most (largest mean
    ``r_k ||D_k||_F`` over the items; a coordinate with every radius 0 never): the
    vertex forms' coordinates."""
    weight = [
        float(np.mean(r * nk)) if np.any(r > 0) else -1.0
        for r, nk in zip(radii, norms, strict=True)
    ]
    order = sorted(range(len(radii)), key=lambda k: -weight[k])
    return [k for k in order[:n_vert] if weight[k] >= 0]


def _sym_lmin(M: Array) -> Array:
    """The least eigenvalue of each symmetric ``M`` (N, c, c), ``c`` 1 to 3 (floats)."""
    c = M.shape[1]
    if c == 1:
        return M[:, 0, 0]
    if c == 2:
        mid = 0.5 * (M[:, 0, 0] + M[:, 1, 1])
        out: Array = mid - np.hypot(0.5 * (M[:, 0, 0] - M[:, 1, 1]), M[:, 0, 1])
        return out
    low: Array = np.asarray(np.linalg.eigvalsh(M), float)[:, 0]
    return low


def _cluster_lower(
    J: Array,
    frob: Array,
    svd: tuple[Array, Array, Array],
    derivs: list[Array],
    radii: list[Array],
    other_derivs: list[Array],
    other_radii: list[Array],
) -> Array:
    """A lower bound (N,) of ``sigma_n(J_lin)`` over the box, ``J_lin = J + sum_k dx_k
    D_k`` (``derivs`` with ``|dx_k| <= radii[k]``, the vertices' coordinates, and
    ``other_derivs``, ``other_radii``), sharp where the smallest singular values are
    small: near a singular pose, where :func:`_vertex_upper`'s dropped ``E^T E`` is
    of the order of ``sigma_n^2`` itself.

    In the centre's singular bases, ``M = U^T J_lin V = diag(s) + F + sum_k dx_k W_k``
    (``F = U^T J V - diag(s)``, ``W_k = U^T D_k V``), cut into the first ``n - c``
    indices (``A = M_BB``) and the last ``c`` (``D = M_CC``; ``B = M_BC``, ``C =
    M_CB``), for ``c = 1, 2, 3`` (the best kept).  With ``a <= sigma_min(A)`` (Weyl:
    ``s_{n-c} - ||F|| - sum_k r_k ||W_k,BB||``), ``b >= ||B||``, ``g >= ||C||`` (the
    same way) and the Schur complement ``S = D - C A^{-1} B``, ``sigma_min(S) >=
    sigma_min(D) - g b / a``, and the block inverse, with ``X = A^{-1} B`` and ``Y =
    C A^{-1}`` (``||X|| <= beta = b / a``, ``||Y|| <= gamma = g / a``),
    ``M^{-1} = diag(A^{-1}, S^{-1}) + [[X S^{-1} Y, -X S^{-1}], [-S^{-1} Y, 0]]``,
    gives ``||M^{-1}|| <= max(1 / a, 1 / sigma_min(S)) + (beta gamma + beta + gamma) /
    sigma_min(S)`` (a block matrix's norm is at most the sum of its blocks').
    ``sigma_min(D)``: ``lambda_min(G^T G + sum_k dx_k (G^T W_k,CC + W_k,CC^T G))``,
    ``G = diag(s_C)``, is concave in ``dx`` (its least value at a vertex of the
    vertices' coordinates) and below ``sigma_min(G + sum_k dx_k W_k,CC)^2`` (the
    dropped ``E^T E >= 0``); then Weyl for ``F_CC`` and the other coordinates.  Last,
    ``U``, ``V`` are orthogonal to within ``o_U = ||U^T U - I||_F`` (and ``o_V``):
    ``sigma_n(J_lin) >= sigma_min(M) / sqrt((1 + o_U) (1 + o_V))``.  Products in
    floats: ``64 eps`` times the norms involved.  Zero where no ``c`` gives a bound.
    """
    U, s, Vt = svd
    N, n = s.shape
    V = np.swapaxes(Vt, 1, 2)
    UT = np.swapaxes(U, 1, 2)
    eye = np.eye(n)
    o_u = np.sqrt(np.sum((UT @ U - eye) ** 2, axis=(1, 2))) + 64 * _EPS
    o_v = np.sqrt(np.sum((Vt @ V - eye) ** 2, axis=(1, 2))) + 64 * _EPS
    grow = (1 + o_u) * (1 + o_v)
    F = UT @ J @ V
    F[:, np.arange(n), np.arange(n)] -= s
    f0 = np.sqrt(np.sum(F * F, axis=(1, 2))) + 64 * _EPS * frob * grow
    Ws = [UT @ D @ V for D in derivs]
    Wo = [UT @ D @ V for D in other_derivs]
    w_err = [64 * _EPS * np.sqrt(np.sum(D * D, axis=(1, 2))) * grow for D in derivs + other_derivs]
    rr = [r * (1 + 1e-10) for r in radii + other_radii]
    best = np.zeros(N)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        for c in (1, 2, 3):
            b_, c_ = slice(0, n - c), slice(n - c, n)

            def block(W: Array, rows: slice, cols: slice) -> Array:
                out_: Array = np.sqrt(np.sum(W[:, rows, cols] ** 2, axis=(1, 2)))
                return out_

            spread_bb = sum(
                r * (block(W, b_, b_) + e) for r, W, e in zip(rr, Ws + Wo, w_err, strict=True)
            )
            spread_bc = sum(
                r * (block(W, b_, c_) + e) for r, W, e in zip(rr, Ws + Wo, w_err, strict=True)
            )
            spread_cb = sum(
                r * (block(W, c_, b_) + e) for r, W, e in zip(rr, Ws + Wo, w_err, strict=True)
            )
            a = s[:, n - c - 1] - f0 - spread_bb
            bb = f0 + spread_bc
            gg = f0 + spread_cb
            G = np.zeros((N, c, c))
            G[:, np.arange(c), np.arange(c)] = s[:, c_]
            Sk = []
            for r, W in zip(radii, Ws, strict=True):
                if np.any(r > 0):
                    GW = G @ W[:, c_, c_]
                    Sk.append((r * (1 + 1e-10), GW + np.swapaxes(GW, 1, 2)))
            lmin = np.full(N, np.inf)
            for signs in itertools.product((-1.0, 1.0), repeat=len(Sk)):
                Mv = G @ G
                for sg, (r, S) in zip(signs, Sk, strict=True):
                    Mv = Mv + (sg * r)[:, None, None] * S
                lmin = np.minimum(lmin, _sym_lmin(Mv))
            lin = sum(
                (
                    r * np.sqrt(np.sum(W[:, c_, c_] ** 2, axis=(1, 2)))
                    for r, W in zip(radii, Ws, strict=True)
                ),
                np.zeros(N),
            )
            margin = 512 * _EPS * (s[:, n - c] + lin) ** 2
            d_min = np.sqrt(np.maximum(lmin - margin, 0.0)) * (1 - _WIDEN)
            weyl = f0 + sum(
                r * e for r, e in zip(rr[: len(radii)], w_err[: len(radii)], strict=True)
            )
            weyl = weyl + sum(
                r * (block(W, c_, c_) + e)
                for r, W, e in zip(rr[len(radii) :], Wo, w_err[len(radii) :], strict=True)
            )
            d_min = d_min - weyl * (1 + _WIDEN)
            schur = d_min - gg * bb / a * (1 + _WIDEN)
            beta, gamma = bb / a, gg / a
            inv = np.maximum(1 / a, 1 / schur) + (beta * gamma + beta + gamma) / schur
            ok = (a > 0) & (schur > 0) & np.isfinite(inv)
            low = np.where(ok, 1 / (inv * (1 + _WIDEN)) / np.sqrt(grow), 0.0)
            best = np.maximum(best, np.where(np.isnan(low), 0.0, low))
    return best


#: A bound of the second derivative of ``a -> a / |a|`` times ``|a|^2`` (as a bilinear
#: map: ``2 / sqrt 3`` at most; ``sqrt 2`` by Cauchy-Schwarz, docs/derivation.md).
_HESS = 1.5


def _pose_derivatives(
    fr: _Frame, piece: NDArray[np.int64], design: Array, tc: Array, th: Array, length: float
) -> tuple[Array, Array]:
    """``dJ / dt_k`` (N, 3, legs, 6) at the pose centres ``tc`` along the pose
    coordinates and their radii (N, 3): a segment's ``lambda`` (the others 0), a box's
    ``x, y, z``."""
    P = _positions(fr, piece, tc)
    R1, r1 = design[:, 0], design[:, 1]
    w = fr.w_lo[piece] * 0.5 + fr.w_hi[piece] * 0.5
    AB = P[:, None, :] + r1[:, None, None] * w - R1[:, None, None] * fr.u[None]
    a = np.sqrt(np.sum(AB * AB, axis=2))
    n = AB / a[..., None]
    box = fr.is_box[piece]
    dirs = np.zeros((len(piece), 3, 3))
    dirs[:, 0] = np.where(box[:, None], [1.0, 0.0, 0.0], fr.end[piece] - fr.start[piece])
    dirs[:, 1] = np.where(box[:, None], [0.0, 1.0, 0.0], 0.0)
    dirs[:, 2] = np.where(box[:, None], [0.0, 0.0, 1.0], 0.0)
    radii = np.where(box[:, None], th, np.column_stack([th[:, 0], th[:, 0] * 0, th[:, 0] * 0]))
    b = dirs[:, :, None, :]  # (N, 3, 1, 3)
    nn = n[:, None]
    dn = (b - nn * np.sum(nn * b, axis=3, keepdims=True)) / a[:, None, :, None]
    dm = r1[:, None, None, None] * np.cross(w[:, None], dn) / length
    return np.concatenate([dn, dm], axis=3), np.abs(radii)


class _FirstOrder:
    """The box's first-order form of ``J - J_c``: the centre's derivatives ``derivs``
    (each (N, legs, 6)), their radii, the remainder's bound ``rem`` (float error
    included) and Weyl's ``delta`` (a bound of ``||J - J_c||`` over the box); with the
    centre's SVD ``U, Vt``, the products every cluster reads: ``|D_k v_j|^2``,
    ``|D_k^T u_j|^2`` and ``U^T D_k V``."""

    def __init__(
        self,
        derivs: list[Array],
        radii: list[Array],
        rem: Array,
        delta: Array,
        U: Array,
        Vt: Array,
    ):
        D = np.stack(derivs, axis=1)  # (N, K, legs, 6)
        self.r = np.stack(radii, axis=1)  # (N, K)
        self.rem, self.delta = rem, delta
        DV = D @ np.swapaxes(Vt, 1, 2)[:, None]  # (N, K, legs, 6): D_k v_j in column j
        self.W = np.swapaxes(U, 1, 2)[:, None] @ DV  # U^T D_k V
        self.col2 = np.sum(DV * DV, axis=2)  # (N, K, 6): |D_k v_j|^2
        UD = np.swapaxes(U, 1, 2)[:, None] @ D  # u_j^T D_k in row j
        self.row2 = np.sum(UD * UD, axis=3)  # (N, K, legs): |D_k^T u_j|^2
        self._memo: dict[tuple[int, ...], Array] = {}
        self._memo_sep: dict[bool, tuple[Array, Array, Array, Array]] = {}

    def separation(self, s: Array, m: int, top: bool) -> tuple[Array, Array, Array, Array]:
        """The gaps' own bound of the turn of the cluster of the ``m`` extreme singular
        values (docs/derivation.md, "The conditioning's region", 2b'): ``(zeta, t_max,
        theta_lo, theta_hi)``, each (N,) but ``t_max`` (N, 2n), where over the box every
        unit eigenvector ``z`` of the Jordan-Wielandt matrix ``H(x)`` for ``theta =
        sigma_n(x)`` (``sigma_1(x)`` where ``top``) has ``|Z_perp^T z| <= zeta`` and
        ``|z_j^T z| <= t_max[:, j]`` along the centre's other eigenvectors ``z_j`` (the
        positive ``+s_j``, then the negative ``-s_j``; 0 for the cluster's own), and
        ``theta`` lies in ``[theta_lo, theta_hi]``; ``zeta`` infinite where not proved.

        For each ``z_j`` (eigenvalue ``mu_j`` of ``H_c``): ``(theta - mu_j) z_j^T z =
        z_j^T F z`` (``F = H(x) - H_c``), and with ``z = Z_c y + Z_perp t``, ``|z_j^T F
        z| <= a_j + sum_i f_ji |t_i| + rem |t|``: ``a_j >= ||z_j^T F Z_c||``, ``f_ji >=
        |z_j^T F_1 z_i|`` for the first-order part ``F_1`` (the entries of ``U^T D_k V``
        weighted by the radii), ``rem`` the remainder's.  With ``g_j <= |theta -
        mu_j|`` (``theta`` first bracketed by ``|J(x) v|`` about the centre's vector
        ``v``, in the centre's bases), ``|t_j| <= (a_j + sum_i f_ji |t_i| + rem |t|) /
        g_j``: from ``|t_i| <= 1`` every round of that map keeps bounds that hold
        (:data:`SEPARATION_ROUNDS`).  Then the Rayleigh quotient ``theta = z^T H(x) z``
        brackets ``theta`` again to first order: ``F``'s cluster block and terms
        of second order.  Every ``m`` up to :data:`CLUSTER` at once (memoised)."""
        if top not in self._memo_sep:
            self._memo_sep[top] = self._separations(s, top)
        zeta, t_max, th_lo, th_hi = self._memo_sep[top]
        return zeta[:, m - 1], t_max[:, m - 1], th_lo[:, m - 1], th_hi[:, m - 1]

    def _separations(self, s: Array, top: bool) -> tuple[Array, Array, Array, Array]:
        """:meth:`separation` for every cluster size, stacked on axis 1."""
        N, n = s.shape
        M = min(CLUSTER, n - 1)
        r = self.r * (1 + 1e-10)  # (N, K)
        rem, delta = self.rem, self.delta
        if self.W.shape[2] != self.W.shape[3]:
            # Not six legs (the objective's robots): J is not square, H(x) has other
            # zero eigenvalues; Weyl's brackets alone.
            lo = np.maximum(s[:, 0 if top else -1] - delta, 0.0)
            hi = s[:, 0 if top else -1] + delta
            return (
                np.full((N, M), np.inf),
                np.full((N, M, 2 * n), np.inf),
                np.repeat(lo[:, None], M, axis=1),
                np.repeat(hi[:, None], M, axis=1),
            )
        W = self.W if top else self.W[:, :, ::-1, ::-1]  # the cluster's end first
        sv = s if top else s[:, ::-1]
        K = W.shape[1]
        WT = np.swapaxes(W, 2, 3)
        S, A = 0.5 * (W + WT), 0.5 * (W - WT)
        # Couplings under F's first-order part, z_i^T (sum_k dx_k K_k) z_j: |S_k| between
        # eigenvectors of one sign, |A_k| between opposite signs (rows: +s_0..+s_{n-1},
        # then -s_0..-s_{n-1}); sums over the box's coordinates k as (1, K) products.
        rr = r[:, None, :]
        fS = (rr @ np.abs(S).reshape(N, K, n * n)).reshape(N, n, n)
        fA = (rr @ np.abs(A).reshape(N, K, n * n)).reshape(N, n, n)
        F = np.empty((N, 2 * n, 2 * n))
        F[:, :n, :n] = fS
        F[:, n:, n:] = fS
        F[:, :n, n:] = fA
        F[:, n:, :n] = fA
        cS = np.cumsum(S[..., :M] ** 2, axis=3)  # running sums over the cluster's columns
        cA = np.cumsum(A[..., :M] ** 2, axis=3)
        a_pos = (rr @ np.sqrt(cS).reshape(N, K, n * M)).reshape(N, n, M)
        a_neg = (rr @ np.sqrt(cA).reshape(N, K, n * M)).reshape(N, n, M)
        a_pos = np.swapaxes(a_pos, 1, 2) + rem[:, None, None]  # (N, M, n)
        a_neg = np.swapaxes(a_neg, 1, 2) + rem[:, None, None]
        # theta's first bracket, from U^T J(x) v_0 = (s_0 + sum dx_k W_k[0, 0]) e_0 + sum
        # dx_k W_k[1:, 0] + U^T R' v_0 (the mean value theorem about the centre).
        w00 = np.sum(r * np.abs(W[:, :, 0, 0]), axis=1)
        off = np.sum(r * np.sqrt(np.sum(W[:, :, 1:, 0] ** 2, axis=2)), axis=1)
        if top:
            th_lo = np.maximum(sv[:, 0] - w00 - rem, sv[:, 0] - delta)
            th_hi = sv[:, 0] + delta
            g_pos = th_lo[:, None] - sv
        else:
            th_lo = np.maximum(sv[:, 0] - delta, 0.0)
            first = np.sqrt((sv[:, 0] + w00) ** 2 + off**2) + rem
            th_hi = np.minimum(first * (1 + 1e-12), sv[:, 0] + delta)
            g_pos = sv - th_hi[:, None]
        g_neg = np.maximum(th_lo, 0.0)[:, None] + sv
        zeta = np.full((N, M), np.inf)
        t_max = np.full((N, M, 2 * n), np.inf)
        lo_m = np.repeat(th_lo[:, None], M, axis=1)
        hi_m = np.repeat(th_hi[:, None], M, axis=1)
        g_all = np.concatenate([g_pos, g_neg], axis=1) * (1 - 1e-12)  # (N, 2n)
        a_all = np.concatenate([a_pos, a_neg], axis=2)  # (N, M, 2n)
        rem_c = rem[:, None]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            pos_all = g_all > 0
            for m in range(1, M + 1):
                # The other eigenvectors: +s_m .. +s_{n-1}, then -s_0 .. -s_{n-1} (the
                # rows and columns m .. 2n-1 of F).
                ok = np.all(pos_all[:, m:], axis=1)
                a = a_all[:, m - 1, m:]
                gs = g_all[:, m:]
                Fo = F[:, m:, m:]
                # |t_j| <= (a_j + sum_i F_ji |t_i| + rem |t|) / g_j: from |t| <= 1, each
                # round's bounds hold when the last round's do (F >= 0).
                t = np.ones_like(a)
                for _ in range(SEPARATION_ROUNDS):
                    z = np.minimum(np.sqrt(np.sum(t * t, axis=1)), 1.0)
                    step = (a + (Fo @ t[:, :, None])[:, :, 0] + rem_c * z[:, None]) / gs
                    t = np.minimum(t, step * (1 + 1e-12))
                z = np.sqrt(np.sum(t * t, axis=1)) * (1 + 1e-12)
                good = ok & (z < 1)
                zeta[:, m - 1] = np.where(good, z, np.inf)
                full = np.zeros((N, 2 * n))
                full[:, m:] = t
                t_max[:, m - 1] = np.where(good[:, None], full, np.inf)
                # The Rayleigh quotient theta = y^T (L_C + F_CC) y + 2 y^T F_Cp t + t^T H_p t.
                blk = np.sum(cS[:, :, :m, m - 1], axis=2)  # ||sym(W_k)[C, C]||_F^2
                fcc = np.sum(r * np.sqrt(blk), axis=1) + rem
                cross = 2 * np.sum(a * t, axis=1)
                z2 = np.minimum(z, 1.0) ** 2
                neg_t2 = np.sum(sv * t[:, n - m :] ** 2, axis=1)  # the negative ones
                pos_t2 = np.sum(sv[:, m:] * t[:, : n - m] ** 2, axis=1)
                if top:
                    bound = (sv[:, 0] + fcc + cross + pos_t2 + delta * z2) * (1 + _WIDEN)
                    hi_m[:, m - 1] = np.where(good, np.minimum(th_hi, bound), th_hi)
                else:
                    lead = sv[:, 0] - fcc
                    lead = np.where(lead >= 0, (1 - z2) * lead, lead)
                    bound = (lead - cross - neg_t2 - delta * z2) * (1 - _WIDEN)
                    lo_m[:, m - 1] = np.where(good, np.maximum(th_lo, bound), th_lo)
        if not top:
            # Back to the centre's order: positive j = n-1 ... 0 were reversed.
            t_max = np.concatenate([t_max[:, :, n - 1 :: -1], t_max[:, :, : n - 1 : -1]], axis=2)
        return zeta, t_max, lo_m, hi_m

    def residual(self, idx: NDArray[np.int64]) -> Array:
        """A bound of ``||(H - H_c) Z_c||`` over the box for the cluster ``idx``, ``Z_c
        = [U_C; V_C] / sqrt 2``: ``sqrt((||E V_C||^2 + ||E^T U_C||^2) / 2)``, ``E = J -
        J_c``, each norm at most ``rem + sum_k r_k ||D_k V_C||_F`` (computed once)."""
        key = tuple(int(i) for i in idx)
        if key in self._memo:
            return self._memo[key]
        ev = np.sqrt(np.sum(self.col2[:, :, idx], axis=2))
        eu = np.sqrt(np.sum(self.row2[:, :, idx], axis=2))
        ev = self.rem + np.sum(self.r * ev, axis=1) * (1 + 1e-10)
        eu = self.rem + np.sum(self.r * eu, axis=1) * (1 + 1e-10)
        out: Array = np.minimum(np.sqrt(0.5 * (ev * ev + eu * eu)) * (1 + _WIDEN), self.delta)
        self._memo[key] = out
        return out


def _sym_range(W: Array) -> tuple[Array, Array, Array]:
    """The symmetric part ``Ws`` of ``W`` (N, m, m) and its extreme eigenvalues."""
    Ws = 0.5 * (W + np.swapaxes(W, 1, 2))
    m = W.shape[1]
    if m == 1:
        return Ws, Ws[:, 0, 0], Ws[:, 0, 0]
    if m == 2:
        mid = 0.5 * (Ws[:, 0, 0] + Ws[:, 1, 1])
        rad = np.hypot(0.5 * (Ws[:, 0, 0] - Ws[:, 1, 1]), Ws[:, 0, 1])
        return Ws, mid - rad, mid + rad
    ev = np.asarray(np.linalg.eigvalsh(Ws), float)
    lo_: Array = ev[:, 0]
    hi_: Array = ev[:, -1]
    return Ws, lo_, hi_


def _cluster_slope(
    s: Array,
    first: _FirstOrder,
    k: int,
    dvar: Array,
    normdJ: Array,
    top: bool,
) -> tuple[Array, Array]:
    """``(lo, hi)`` (N,): every one-sided derivative of ``sigma_1`` (``top``) or
    ``sigma_n`` along the box's coordinate ``k`` (``first``'s derivative ``D_k``) at
    every point of the box, from the centre's SVD (``s``; its vectors in ``first``),
    ``||J - J_c|| <= delta`` and ``||D_k - D_k(c)|| <= dvar`` over the box.

    For each cluster ``C`` of the ``m`` extreme singular values (``m`` up to
    :data:`CLUSTER`) separated from the rest by more than ``2 delta`` (Weyl: the
    box's singular values of ``C`` stay apart from the others), the derivative is
    ``z^T K z`` for a unit ``z`` of the cluster's eigenspace ``Z(x)`` of the
    Jordan-Wielandt matrix (``K = [[0, dJ], [dJ^T, 0]]``); Davis-Kahan's sin-theta
    theorem puts ``Z(x)`` within ``zeta = ||(H - H_c) Z_c|| / g`` of the centre's
    ``Z_c``, so the derivative lies in the numerical range ``[q_lo, q_hi]`` of
    ``Z_c^T K_c Z_c = sym(U_C^T dJ V_C)`` widened by ``dvar + 2 zeta kappa + zeta^2
    (||dJ_c|| + max |q|)``, ``kappa = ||(I - Z_c Z_c^T) K_c Z_c||`` (docs/derivation.md,
    "The conditioning's region", 2b).  The clusters give one enclosure each: their
    intersection is returned (infinite where none is separated).
    """
    delta = first.delta
    N, nv = s.shape
    lo = np.full(N, -np.inf)
    hi = np.full(N, np.inf)
    Wk = first.W[:, k]
    for m in range(1, min(CLUSTER, nv - 1) + 1):
        if top:
            idx = np.arange(m)
            gap = s[:, m - 1] - s[:, m]
            g = gap - delta
        else:
            idx = np.arange(nv - m, nv)
            gap = s[:, nv - m - 1] - s[:, nv - m]
            g = np.minimum(gap - delta, 2 * s[:, -1] - delta)
        sep = (gap > 2 * delta) & (g > 0)
        zeta_all = np.full(N, np.inf)
        if sep.any():
            resid = first.residual(idx)
            old = sep & (g > resid)
            zeta_all[old] = resid[old] / g[old]
        # The gaps' own bound (each of the centre's other eigenvalues its own gap).
        z_new, t_max, _, _ = first.separation(s, m, top)
        zeta_all = np.minimum(zeta_all, z_new)
        rows = np.flatnonzero(np.isfinite(zeta_all))
        if not len(rows):
            continue
        zeta = zeta_all[rows]
        Ws, q_lo, q_hi = _sym_range(Wk[rows][:, idx][:, :, idx])
        # ||K_c Z_c||^2 = (||dJ V_C||^2 + ||dJ^T U_C||^2) / 2, of which ||Ws||_F^2 lies
        # in Z_c (Pythagoras); the rest is kappa^2 (its cancellation: 1e-7 ||dJ||).
        c2 = first.col2[rows, k][:, idx]
        r2 = first.row2[rows, k][:, idx]
        kz2 = 0.5 * (np.sum(c2, axis=1) + np.sum(r2, axis=1))
        nd = normdJ[rows]
        kappa = np.sqrt(np.maximum(kz2 - np.sum(Ws * Ws, axis=(1, 2)), 0.0))
        kappa = kappa * (1 + 1e-10) + 1e-7 * nd
        qmax = np.maximum(np.abs(q_lo), np.abs(q_hi))
        # 2 y^T P t: at most 2 zeta kappa, and 2 sum_j ||P_j|| |t_j| (each z_j's own).
        # (t_max is 0 on the cluster's own positive z_j.)
        cross = 2 * zeta * kappa
        if Wk.shape[1] == Wk.shape[2]:  # six legs: separation's t_max is there
            Wr = Wk[rows]
            p_pos = 0.5 * (Wr[:, :, idx] + np.swapaxes(Wr[:, idx], 1, 2))
            p_neg = 0.5 * (Wr[:, :, idx] - np.swapaxes(Wr[:, idx], 1, 2))
            p_j = np.concatenate(
                [np.sqrt(np.sum(p_pos**2, axis=2)), np.sqrt(np.sum(p_neg**2, axis=2))], axis=1
            )
            with np.errstate(invalid="ignore"):
                each = 2 * np.sum(p_j * (1 + 1e-10) * t_max[rows], axis=1)
            cross = np.minimum(cross, np.where(np.isnan(each), np.inf, each))
        # The centre's vectors are LAPACK's (orthonormal to ~1e-15) and the m x m
        # eigenvalues floats: 1e-10 ||dJ_c|| covers both.
        r = dvar[rows] + cross + zeta * zeta * (nd + qmax)
        r = r * (1 + _WIDEN) + 1e-10 * (nd + 1e-300)
        lo[rows] = np.maximum(lo[rows], q_lo - r)
        hi[rows] = np.minimum(hi[rows], q_hi + r)
    return lo, hi
