"""Certified worst cases of the kinds that couple the legs: clearance and conditioning.

Two branch and bounds over the workspace's pose boxes, vectorised over many
designs at once (``check`` gives one, the certified contours' sample lines
and ``pave`` many):

* :func:`worst_per_design` maximises the objective of a :class:`~.models.Model`'s
  targets (``leg_clearance`` builds the ``clearance`` family, minus the
  distance between two points of two legs' axes) over every target's pose
  box, for each design separately; it is :func:`~.bnb.maximize` with the
  design as one more index.
* :func:`jacobian_enclosure` encloses the matrix ``J`` (rows ``[n_i, (CB_i x
  n_i) / length]``) over a box of designs and poses, entry by entry (the
  centered form with interval gradients, intersected with the natural
  extension), and :func:`condition_enclosure` turns it into an enclosure of
  ``sigma_max / sigma_min`` by Weyl's inequality: every matrix of the box is
  ``Jc + E`` with ``|E_kl| <= rad_kl``, so each singular value is within
  ``||E||_2 <= ||rad||_F`` of the midpoint matrix's.  The midpoint matrix's
  singular values are LAPACK's (backward stable: the exact ones of a matrix
  within ``p(n) eps ||Jc||``); that error is added as the margin
  :data:`SVD_MARGIN` ``* ||Jc||_F``.  ``pave`` refines with it
  (:func:`classify_designs`: the centered form is tight over boxes of designs);
  ``check``, ``verify`` and ``tightest``'s rank test run the faster Lipschitz
  enclosure of :mod:`.conditioning_bnb` (``worst_condition``, ``loses_rank``).

Proof of both branch and bounds (docs/derivation.md, "Coupled kinds"): the
lower bound ``L`` is a value reached at a pose (an enclosure's lower end at
a box's centre), the upper bound ``U`` the largest upper end over the boxes
left; a box is dropped only when its upper end is below ``L``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..problem import Problem
from ..workspace import Piece, pieces
from .bnb import WORKSPACE, collapse, contributions
from .gradient import Gradient, centered
from .intervals import Interval, down, sqr, sqrt, up
from .models import NVAR, Model, quiet

__all__ = [
    "SVD_MARGIN",
    "Worst",
    "classify_designs",
    "condition_enclosure",
    "jacobian_enclosure",
    "worst_per_design",
]


#: The SVD's backward error, relative to ``||Jc||_F`` (a generous ``p(n) eps`` for n = 6).
SVD_MARGIN = 256 * np.finfo(float).eps
#: Bisections of every box per round of :func:`worst_per_design`.
_CUTS = 3
#: Items (design, target, box) evaluated in one round at most; past it, a design's
#: enclosure is the one reached (``converged`` false).
MAX_ITEMS = 200_000


@dataclass
class Worst:
    """Per design: the enclosure ``[lower, upper]`` of the maximum and where it is reached.

    ``target`` (-1 for conditioning: all legs) and ``point`` (N, 8) give the
    witness, whose objective encloses ``lower``; ``value`` is the float value
    there.
    """

    lower: Array
    upper: Array
    target: NDArray[np.int64]
    point: Array
    value: Array
    converged: NDArray[np.bool_]


def _tolerance(L: Array, U: Array, rel: float, floor: float) -> NDArray[np.bool_]:
    with np.errstate(invalid="ignore"):
        out: NDArray[np.bool_] = (U - L) <= rel * np.maximum(np.abs(L), floor)
    return out


def _bounds(N: int) -> tuple[Array, Array, NDArray[np.int64], Array, Array, NDArray[np.bool_]]:
    """A branch and bound's state per design: ``L``, ``U``, the witness's target, point
    and value, and whether it converged."""
    return (
        np.full(N, -np.inf),
        np.full(N, np.inf),
        np.full(N, -1, np.int64),
        np.zeros((N, NVAR)),
        np.full(N, np.nan),
        np.zeros(N, bool),
    )


def _start_boxes(
    R1: Array, r1: Array, box_lo: Array, box_hi: Array
) -> tuple[NDArray[np.int64], NDArray[np.int64], Array, Array]:
    """Every design's box over every target: ``owner``, ``target``, ``lo``, ``hi`` (the
    design's two coordinates fixed, the others the target's box)."""
    N, T = len(R1), len(box_lo)
    owner = np.repeat(np.arange(N, dtype=np.int64), T)
    tg = np.tile(np.arange(T, dtype=np.int64), N)
    lo, hi = box_lo[tg].copy(), box_hi[tg].copy()
    lo[:, 0] = hi[:, 0] = R1[owner]
    lo[:, 1] = hi[:, 1] = r1[owner]
    return owner, tg, lo, hi


def worst_per_design(
    model: Model,
    R1: Array,
    r1: Array,
    *,
    rel: float = 1e-9,
    floor: float = 1e-6,
    max_rounds: int = 200,
    seed: Callable[[NDArray[np.int64], Array], Array] | None = None,
) -> Worst:
    """Enclose ``max`` of the objective over every target and pose, per design.

    Parameters
    ----------
    model : Model
        Its targets' objectives (one quantity: every target counts for each design).
    R1, r1 : (N,) designs.
    rel, floor : a design is done when ``U - L <= rel * max(|L|, floor)``.
    max_rounds : past it the enclosures reached are returned (``converged`` false).
    seed : optional ``(targets, centres) -> points`` (N, 8): a good point of each
        item's target near its box's centre (a closed form); its enclosure's lower
        end raises ``L`` like a centre's (any point of the target's box is valid).
    """
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    N = len(R1)
    L, U, w_t, w_x, w_v, converged = _bounds(N)
    owner, tg, lo, hi = _start_boxes(R1, r1, model.targets.box_lo, model.targets.box_hi)
    with quiet():
        for _ in range(max_rounds):
            if not len(tg):
                break
            ev = model.evaluate(tg, lo, hi)
            # L: the best centre (a value reached), with its witness.
            order = np.lexsort((ev.mid_lo, owner))
            last = np.ones(len(order), bool)
            last[:-1] = owner[order][1:] != owner[order][:-1]
            best = order[last]
            o = owner[best]
            better = ev.mid_lo[best] > L[o]
            ob, bb = o[better], best[better]
            L[ob] = ev.mid_lo[bb]
            w_t[ob] = tg[bb]
            w_x[ob] = ev.mid[bb]
            if seed is not None:
                x = seed(tg, ev.mid)
                v = model.points(tg, x).lo
                v = np.where(np.isnan(v), -np.inf, v)
                order = np.lexsort((v, owner))
                last = np.ones(len(order), bool)
                last[:-1] = owner[order][1:] != owner[order][:-1]
                best = order[last]
                o = owner[best]
                better = v[best] > L[o]
                ob, bb = o[better], best[better]
                L[ob], w_t[ob], w_x[ob] = v[bb], tg[bb], x[bb]
            U_now = np.full(N, -np.inf)
            np.maximum.at(U_now, owner, ev.hi)
            live = np.unique(owner)
            U[live] = np.minimum(U[live], U_now[live])
            done = _tolerance(L, U, rel, floor)
            converged |= done
            keep = ~done[owner] & (ev.hi >= L[owner])
            if not keep.any():
                tg = tg[:0]
                break
            tg, owner, lo, hi = tg[keep], owner[keep], lo[keep], hi[keep]
            glo, ghi = ev.grad_lo[keep], ev.grad_hi[keep]
            collapse(lo, hi, glo, ghi, WORKSPACE)
            if (1 << _CUTS) * len(tg) > MAX_ITEMS:
                break
            # Three cuts a round (eight parts): rounds cost numpy's per-call overhead more
            # than their boxes, and the second cut's gradient is the parent's (valid on
            # a part).
            T_ = model.targets
            for _cut in range(_CUTS):
                tg, owner, lo, hi, parent = _bisect(
                    T_.box_lo, T_.box_hi, tg, owner, lo, hi, glo, ghi
                )
                glo, ghi = glo[parent], ghi[parent]
        # Designs left open keep U over their boxes left (U was lowered each round).
    if (w_t >= 0).any():
        sel = np.flatnonzero(w_t >= 0)
        pt = model.points(w_t[sel], w_x[sel])
        w_v[sel] = 0.5 * (pt.lo + pt.hi)
    return Worst(L, np.maximum(U, L), w_t, w_x, w_v, converged)


def _bisect(
    span_lo: Array,
    span_hi: Array,
    tg: NDArray[np.int64],
    owner: NDArray[np.int64],
    lo: Array,
    hi: Array,
    glo: Array,
    ghi: Array,
) -> tuple[NDArray[np.int64], NDArray[np.int64], Array, Array, NDArray[np.int64]]:
    """Cut each box in two across its largest contribution; the last array is each new
    box's row before the cut."""
    c = contributions(lo, hi, glo, ghi, WORKSPACE)
    # An unknown derivative (the norm's at 0) makes every contribution infinite:
    # then the widest variable relative to its target's box is cut, not the first.
    unknown = np.isinf(c).any(axis=1)
    if unknown.any():
        span = np.maximum(span_hi[tg[unknown]] - span_lo[tg[unknown]], 1e-300)[:, WORKSPACE]
        rel = (hi[unknown][:, WORKSPACE] - lo[unknown][:, WORKSPACE]) / span
        c[unknown] = np.where(rel > 0, rel, -1.0)
    best = np.argmax(c, axis=1)
    rows = np.flatnonzero(c[np.arange(len(tg)), best] > 0)
    j = WORKSPACE[best[rows]]
    cut = 0.5 * (lo[rows, j] + hi[rows, j])
    lo2, hi2 = lo[rows].copy(), hi[rows].copy()
    hi[rows, j] = cut
    lo2[np.arange(len(rows)), j] = cut
    return (
        np.concatenate([tg, tg[rows]]),
        np.concatenate([owner, owner[rows]]),
        np.concatenate([lo, lo2]),
        np.concatenate([hi, hi2]),
        np.concatenate([np.arange(len(tg)), rows]),
    )


# --- conditioning ----------------------------------------------------------------------


@dataclass(frozen=True)
class _Frame:
    """The robot and workspace as conditioning reads them: per piece, fixed rotations."""

    u: Array  #: (legs, 3) base directions
    w_lo: Array  #: (pieces, legs, 3) platform directions turned by Rot, enclosed
    w_hi: Array
    start: Array  #: (pieces, 3) segment start or box min corner
    end: Array  #: (pieces, 3)
    is_box: NDArray[np.bool_]


def frame(problem: Problem) -> _Frame:
    """The per-piece numbers of :func:`jacobian_enclosure` (fixed orientations only)."""
    pcs: Sequence[Piece] = pieces(problem)
    v = problem.robot.platform_dirs
    rot = np.array([np.asarray(pc.rotation, float) for pc in pcs]).reshape(-1, 3, 3)
    w = np.einsum("pkl,il->pik", rot, v)
    # A rotation matrix and one product with it: a few ulps; 1e-15 each covers it.
    return _Frame(
        np.asarray(problem.robot.base_dirs, float),
        w - 1e-15,
        w + 1e-15,
        np.array([pc.start for pc in pcs], float).reshape(-1, 3),
        np.array([pc.end for pc in pcs], float).reshape(-1, 3),
        np.array([pc.solid for pc in pcs], bool),
    )


def _entries(
    fr: _Frame, piece: NDArray[np.int64], leg: NDArray[np.int64], x: list[Any], length: float
) -> list[Any]:
    """The 6 entries of row ``leg`` of J over items; ``x``: R1, r1, t1, t2, t3 (any arithmetic).

    One item per (box, leg): every leg's row in one vectorised pass.
    """
    R1, r1 = x[0], x[1]
    starts, ends = fr.start[piece], fr.end[piece]
    box = fr.is_box[piece]
    # A piece's position: start + t1 (end - start) on a segment, (t1, t2, t3) in a box.
    P = []
    for k in range(3):
        seg = x[2] * Interval(down(ends[:, k] - starts[:, k]), up(ends[:, k] - starts[:, k]))
        seg = seg + starts[:, k]
        P.append(_select(box, x[2 + k], seg))
    wl = Interval(fr.w_lo[piece, leg], fr.w_hi[piece, leg])
    u = fr.u[leg]
    CB = [r1 * wl[:, k] for k in range(3)]
    AB = [P[k] + CB[k] - R1 * u[:, k] for k in range(3)]
    norm = sqrt(sqr(AB[0]) + sqr(AB[1]) + sqr(AB[2]))
    n = [AB[k] / norm for k in range(3)]
    m = [
        (CB[1] * n[2] - CB[2] * n[1]) / length,
        (CB[2] * n[0] - CB[0] * n[2]) / length,
        (CB[0] * n[1] - CB[1] * n[0]) / length,
    ]
    return n + m


def _select(box: NDArray[np.bool_], a: object, b: object) -> object:
    """``a`` where ``box``, else ``b`` (intervals or gradients, element-wise)."""
    if not box.any():
        return b
    if box.all():
        return a

    def pick(x: Interval, y: Interval) -> Interval:
        return Interval(np.where(box, x.lo, y.lo), np.where(box, x.hi, y.hi))

    if isinstance(a, Gradient) or isinstance(b, Gradient):
        ga = a if isinstance(a, Gradient) else None
        gb = b if isinstance(b, Gradient) else None
        assert ga is not None and gb is not None
        return Gradient(pick(ga.v, gb.v), pick(ga.d, gb.d))
    assert isinstance(a, Interval) and isinstance(b, Interval)
    return pick(a, b)


#: Item columns J depends on: R1, r1, t1, t2, t3.
_VARS = np.arange(5)


def jacobian_enclosure(
    fr: _Frame, piece: NDArray[np.int64], lo: Array, hi: Array, length: float
) -> tuple[Array, Array]:
    """``(Jc, rad)``: every J over the item boxes ``[lo, hi]`` (N, 8) lies in ``Jc +- rad``.

    ``Jc`` (N, 6, 6) floats, ``rad`` (N, 6, 6) rounded up: the centered form of
    each entry (interval gradients over the box) intersected with its natural
    extension.  A box's unused columns (t2, t3 on a segment) must be thin.
    """
    N = len(piece)
    legs = len(fr.u)
    piece6 = np.repeat(piece, legs)
    leg6 = np.tile(np.arange(legs, dtype=np.int64), N)
    lo = np.repeat(lo, legs, axis=0)
    hi = np.repeat(hi, legs, axis=0)
    with quiet():
        mid = Interval(lo, hi).mid
        at_mid = _entries(fr, piece6, leg6, [Interval(mid[:, j]) for j in _VARS], length)
        active = [j for j in _VARS if np.any(lo[:, j] < hi[:, j])]
        if active:
            box = Interval(lo[:, active].T, hi[:, active].T)
            seeds = Gradient.variables(box)
            xs: list[Any] = [Interval(lo[:, j], hi[:, j]) for j in _VARS]
            for k, j in enumerate(active):
                xs[j] = seeds[k]
            f = _entries(fr, piece6, leg6, xs, length)
        ncols = len(at_mid)
        elo = np.empty((N * legs, ncols))
        ehi = np.empty((N * legs, ncols))
        for e in range(ncols):
            fm = at_mid[e]
            assert isinstance(fm, Interval)
            enc = fm
            if active:
                fe = f[e]
                if isinstance(fe, Gradient):
                    enc = centered(fe, fm, lo[:, active].T, hi[:, active].T, mid[:, active].T)
                else:
                    assert isinstance(fe, Interval)
                    enc = fe
            elo[:, e] = np.where(np.isnan(enc.lo), -np.inf, enc.lo)
            ehi[:, e] = np.where(np.isnan(enc.hi), np.inf, enc.hi)
        Jc = 0.5 * (elo + ehi)
        rad = up(np.maximum(up(ehi - Jc), up(Jc - elo)))
        bad = ~np.isfinite(Jc) | ~np.isfinite(rad)
        Jc = np.where(bad, 0.0, Jc)
        rad = np.where(bad, np.inf, rad)
    return Jc.reshape(N, legs, ncols), rad.reshape(N, legs, ncols)


def condition_enclosure(Jc: Array, rad: Array) -> tuple[Array, Array, Array]:
    """``(lower, upper, at_centre)`` of ``cond_2(J)`` over every ``J`` in ``Jc +- rad``.

    By Weyl, ``|sigma_k(J) - sigma_k(Jc)| <= ||rad||_F``; the SVD margin is added.
    ``upper`` is infinite where the smallest singular value may be 0 (a
    singular pose may lie in the box); ``at_centre`` is the float condition
    number of ``Jc``.
    """
    with quiet():
        s = np.linalg.svd(Jc, compute_uv=False)
        frob = up(np.sqrt(up(np.sum(up(Jc * Jc), axis=(1, 2)))))
        delta = up(np.sqrt(up(np.sum(up(rad * rad), axis=(1, 2)))) + SVD_MARGIN * frob)
        delta = np.where(np.isnan(delta), np.inf, delta)
        smax, smin = s[:, 0], s[:, -1]
        top = up(smax + delta)
        bottom = down(smin - delta)
        upper = np.where(bottom > 0, up(top / np.where(bottom > 0, bottom, 1.0)), np.inf)
        low_top = down(smax - delta)
        lower = np.where(low_top > 0, down(low_top / up(smin + delta)), 1.0)
        lower = np.maximum(lower, 1.0)
        centre = np.where(smin > 0, smax / np.where(smin > 0, smin, 1.0), np.inf)
    return lower, upper, centre


def _piece_boxes(fr: _Frame) -> tuple[Array, Array]:
    n = len(fr.start)
    lo = np.zeros((n, NVAR))
    hi = np.zeros((n, NVAR))
    hi[~fr.is_box, 2] = 1.0
    lo[fr.is_box, 2:5] = fr.start[fr.is_box]
    hi[fr.is_box, 2:5] = fr.end[fr.is_box]
    return lo, hi


def classify_designs(
    problem: Problem,
    length: float,
    bound: float,
    boxes: Array,
    classes: NDArray[np.int8],
    eps: float,
    report: Callable[[float, str], None],
    stats: dict[str, Any],
) -> tuple[Array, NDArray[np.int8]]:
    """``pave``'s refinement by ``cond(J) <= bound`` (see ``Conditioning.refine_paving``).

    ``boxes`` (n, 4) ``[R1 lo, r1 lo, R1 hi, r1 hi]``.  Outer boxes stay outer.
    A box of designs D is *proved* when every pose box left has an upper end
    ``<= bound`` over D (the others are dropped as they pass), and *outer*
    when the enclosure at one pose box's centre, over all of D, has its lower
    end above ``bound``.  Inner boxes become inner (proved), outer, or are
    bisected while wider than ``eps`` (then boundary); boundary boxes become
    outer or stay boundary.  Pose boxes are bisected first, up to
    ``_POSE_CAP`` per box of designs.
    """
    from .pave import BOUNDARY, INNER, OUTER

    fr = frame(problem)
    p_lo, p_hi = _piece_boxes(fr)
    span = np.maximum(p_hi - p_lo, 1e-300)
    T = len(fr.start)
    cap = max(64, 8 * T)
    keep_boxes = [boxes[classes == OUTER]]
    keep_classes = [classes[classes == OUTER]]
    nodes = boxes[classes != OUTER].copy()
    origin = classes[classes != OUTER].copy()
    total = max(len(nodes), 1)

    def fresh(nd: Array) -> tuple[NDArray[np.int64], NDArray[np.int64], Array, Array]:
        owner = np.repeat(np.arange(len(nd), dtype=np.int64), T)
        tg = np.tile(np.arange(T, dtype=np.int64), len(nd))
        lo, hi = p_lo[tg].copy(), p_hi[tg].copy()
        return owner, tg, lo, hi

    owner, tg, lo, hi = fresh(nodes)
    rounds = 0
    while len(nodes):
        rounds += 1
        stats["conditioning_rounds"] = stats.get("conditioning_rounds", 0) + 1
        n = len(nodes)
        lo[:, 0], hi[:, 0] = nodes[owner, 0], nodes[owner, 2]
        lo[:, 1], hi[:, 1] = nodes[owner, 1], nodes[owner, 3]
        Jc, rad = jacobian_enclosure(fr, tg, lo, hi, length)
        _, upper, _ = condition_enclosure(Jc, rad)
        mid = 0.5 * (lo + hi)
        mid[:, :2] = lo[:, :2]
        mhi = mid.copy()
        mhi[:, :2] = hi[:, :2]
        Jm, rm = jacobian_enclosure(fr, tg, mid, mhi, length)
        lower, _, _ = condition_enclosure(Jm, rm)
        outer = np.zeros(n, bool)
        outer[owner[lower > bound]] = True
        open_item = upper > bound
        count = np.bincount(owner[open_item], minlength=n)
        proved = (count == 0) & ~outer
        widths = np.maximum(nodes[:, 2] - nodes[:, 0], nodes[:, 3] - nodes[:, 1])
        undecided = ~outer & ~proved
        # A boundary box of the others cannot become inner: only outer is worth proving.
        give_up = undecided & ((origin == BOUNDARY) | (widths <= eps) | (rounds > 400))
        pose_split = undecided & ~give_up & (count < cap)
        design_split = undecided & ~give_up & ~pose_split
        for sel, cls in ((outer, OUTER), (give_up, BOUNDARY)):
            keep_boxes.append(nodes[sel])
            keep_classes.append(np.full(int(sel.sum()), cls, np.int8))
        keep_boxes.append(nodes[proved])
        keep_classes.append(np.where(origin[proved] == INNER, INNER, BOUNDARY).astype(np.int8))
        # Next round: pose boxes of the pose-split nodes (bisected), fresh items for halves.
        item_on = pose_split[owner] & open_item
        i_tg, i_owner, i_lo, i_hi = tg[item_on], owner[item_on], lo[item_on], hi[item_on]
        rel_w = (i_hi[:, 2:5] - i_lo[:, 2:5]) / span[i_tg, 2:5]
        j = 2 + np.argmax(rel_w, axis=1)
        rows = np.flatnonzero(rel_w[np.arange(len(i_tg)), j - 2] > 0)
        jr = j[rows]
        cut = 0.5 * (i_lo[rows, jr] + i_hi[rows, jr])
        lo2, hi2 = i_lo[rows].copy(), i_hi[rows].copy()
        i_hi[rows, jr] = cut
        lo2[np.arange(len(rows)), jr] = cut
        i_tg = np.concatenate([i_tg, i_tg[rows]])
        i_owner = np.concatenate([i_owner, i_owner[rows]])
        i_lo, i_hi = np.concatenate([i_lo, lo2]), np.concatenate([i_hi, hi2])
        stay = np.flatnonzero(pose_split)
        halves, parent = _halve(nodes[design_split], np.flatnonzero(design_split))
        renumber = np.full(n, -1, np.int64)
        renumber[stay] = np.arange(len(stay))
        h_owner, h_tg, h_lo, h_hi = fresh(halves)
        nodes = np.concatenate([nodes[stay], halves])
        origin = np.concatenate([origin[stay], origin[parent]])
        owner = np.concatenate([renumber[i_owner], h_owner + len(stay)])
        tg = np.concatenate([i_tg, h_tg])
        lo, hi = np.concatenate([i_lo, h_lo]), np.concatenate([i_hi, h_hi])
        done_share = sum(len(b) for b in keep_boxes[1:]) / (total + len(nodes))
        report(min(done_share, 1.0), "conditioning")
    return np.concatenate(keep_boxes), np.concatenate(keep_classes)


def _halve(nodes: Array, parent: NDArray[np.int64]) -> tuple[Array, NDArray[np.int64]]:
    """Each box cut across its longer side: the two halves, and each half's parent."""
    wide_R1 = (nodes[:, 2] - nodes[:, 0]) >= (nodes[:, 3] - nodes[:, 1])
    a, b = nodes.copy(), nodes.copy()
    mR = 0.5 * (nodes[:, 0] + nodes[:, 2])
    mr = 0.5 * (nodes[:, 1] + nodes[:, 3])
    a[:, 2] = np.where(wide_R1, mR, nodes[:, 2])
    b[:, 0] = np.where(wide_R1, mR, nodes[:, 0])
    a[:, 3] = np.where(wide_R1, nodes[:, 3], mr)
    b[:, 1] = np.where(wide_R1, nodes[:, 1], mr)
    return np.concatenate([a, b]), np.concatenate([parent, parent])
