"""Contraction of ``pave``'s boundary boxes: slabs proved inner or outer are cut off.

A boundary box ``X`` (no wider than ``eps``, neither inner nor outer) keeps
its open items: a target and a box of its pose variables, with the
evaluation over ``X x pose box`` (value at the centre ``m``, gradient
enclosure ``[g]``).  For any slab ``S`` of ``X`` cut along one of its four
sides, the mean value theorem over the convex ``X x pose box`` (which holds
``S x pose box`` and the centre) gives, for every design ``x`` of ``S``:

* at the pose box's centre ``c``: ``f(x, c) >= f(m) + sum_design [g_j] (S_j - m_j)``
  (lower ends): above the bound for one item, ``S`` is **outer** (one pose
  violates the constraint at every design of ``S``, as ``pave``'s midpoint test);
* at every pose ``z``: ``f(x, z) <= f(m) + sum_all [g_j] (S_j x Z_j - m_j)``
  (upper ends): within the bound for every open item, ``S`` is **inner**
  (the items closed before were closed for every part of ``X``).

Both bounds are evaluated with the outward-rounded interval arithmetic of
:mod:`.intervals`, on slabs whose ends are the very floats of the boxes
emitted, so the slabs' classes are proved.  Each bound is monotone in the
slab (a larger slab has a wider enclosure): per item and side, bisection on
the slab's share of the side finds the largest slab proved; a box's outer
slab on a side is the largest of its items', its inner slab the smallest.
The two cuts across ``R1`` are applied first (slabs of the box's full
height), then the two across ``r1`` on what is left (proved on the full
width, so on any part of it).  Then, for a few rounds (:data:`SPLITS`), every
item's pose box is collapsed onto its maximum's face where a pose derivative
has one sign (``bnb.collapse``), else bisected; the items are evaluated over
what is left of the box (smaller box, tighter gradient: it may now be
decided whole), dominated items are dropped, and the box is contracted
again; what is left then is the boundary box.

The emitted boxes tile the boundary box: the paving still tiles the plane.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from .bnb import collapse
from .intervals import Interval, down, up
from .models import Model

__all__ = ["BoundaryItems", "contract"]


#: Bisection steps on a slab's share of its side (resolution 2**-STEPS).
STEPS = 10
#: Bisections of every item's pose box before each round of contraction after the
#: first (which uses ``pave``'s evaluation): (split, evaluate, cut) per entry.
SPLITS = (2, 2, 1)
#: Pose pieces an item may become, at most.
POSE_SPLITS = sum(SPLITS)
#: A round that shrinks no box's area by more than this share ends the contraction.
MIN_GAIN = 0.02

#: Sides: (coordinate, from the low end).
_SIDES = ((0, True), (0, False), (1, True), (1, False))


@dataclass
class BoundaryItems:
    """Boundary boxes and their open items, with the items' evaluation over them.

    ``node`` numbers the box of each item; ``lo, hi`` (n, 8) hold the items'
    boxes (design columns: the box); ``glo, ghi, mid`` (n, 8) and ``mid_lo,
    mid_hi`` (n,) the evaluation (gradient enclosure, centre, value at the
    centre).
    """

    boxes: Array
    tg: NDArray[np.int64]
    node: NDArray[np.int64]
    lo: Array
    hi: Array
    glo: Array
    ghi: Array
    mid: Array
    mid_lo: Array
    mid_hi: Array

    @staticmethod
    def concatenate(parts: list[BoundaryItems]) -> BoundaryItems:
        offsets = np.cumsum([0] + [len(p.boxes) for p in parts])
        if not parts:
            z2, z8 = np.zeros((0, 4)), np.zeros((0, 8))
            zi = np.zeros(0, np.int64)
            return BoundaryItems(z2, zi, zi, z8, z8, z8, z8, z8, np.zeros(0), np.zeros(0))
        return BoundaryItems(
            np.concatenate([p.boxes for p in parts]),
            np.concatenate([p.tg for p in parts]),
            np.concatenate([p.node + o for p, o in zip(parts, offsets, strict=False)]),
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in ("lo", "hi", "glo", "ghi", "mid", "mid_lo", "mid_hi")
            ),
        )


Evaluator = Callable[
    [NDArray[np.int64], Array, Array], tuple[Array, Array, Array, Array, Array, Array, Array]
]


def _slabs(box: Array, q: Array) -> tuple[Array, Array, Array, Array]:
    """The slabs ``(R1_lo, R1_hi, r1_lo, r1_hi)`` (n, 4k) of shares ``q`` (n, 4k), the
    columns taking the sides of :data:`_SIDES` in turn: the floats of the boxes emitted."""
    k = q.shape[1] // 4
    x0, y0, x1, y1 = (box[:, i : i + 1] for i in range(4))
    side = np.tile(np.arange(4), k)
    a = x0 + q * (x1 - x0)  # left: [x0, a]
    b = x1 - q * (x1 - x0)  # right: [b, x1]
    c = y0 + q * (y1 - y0)  # bottom: [y0, c]
    d = y1 - q * (y1 - y0)  # top: [d, y1]
    s0lo = np.where(side == 1, b, x0)
    s0hi = np.where(side == 0, a, x1)
    s1lo = np.where(side == 3, d, y0)
    s1hi = np.where(side == 2, c, y1)
    return s0lo, s0hi, s1lo, s1hi


def _bounds(it: BoundaryItems, box: Array, q: Array, pose_hi: Interval) -> tuple[Array, Array]:
    """Per item and column of ``q``: lower bound at the pose centre, upper bound over the
    pose box, on the slab (outward rounded)."""
    s0lo, s0hi, s1lo, s1hi = _slabs(box, q)
    m0, m1 = it.mid[:, 0:1], it.mid[:, 1:2]
    design = Interval(it.glo[:, 0:1], it.ghi[:, 0:1]) * Interval(
        down(s0lo - m0), up(s0hi - m0)
    ) + Interval(it.glo[:, 1:2], it.ghi[:, 1:2]) * Interval(down(s1lo - m1), up(s1hi - m1))
    at_centre = Interval(it.mid_lo[:, None], it.mid_hi[:, None]) + design
    over_pose = at_centre + Interval(pose_hi.lo[:, None], pose_hi.hi[:, None])
    lo = np.where(np.isnan(at_centre.lo), -np.inf, at_centre.lo)
    hi = np.where(np.isnan(over_pose.hi), np.inf, over_pose.hi)
    return lo, hi


def _pose_term(it: BoundaryItems, pose: NDArray[np.int64]) -> Interval:
    acc = Interval(np.zeros(len(it.tg)))
    for j in pose:
        if np.any(it.lo[:, j] < it.hi[:, j]):
            acc = acc + Interval(it.glo[:, j], it.ghi[:, j]) * Interval(
                down(it.lo[:, j] - it.mid[:, j]), up(it.hi[:, j] - it.mid[:, j])
            )
    return acc


def _cuts(model: Model, it: BoundaryItems, pose: NDArray[np.int64]) -> tuple[Array, Array]:
    """Per box and side (n, 4): the share proved outer, the share proved inner.

    The largest share per item and side is searched in plain floats (bisection,
    all sides at once), then proved with the outward-rounded bounds of
    :func:`_bounds`; a share that fails the proof (rounding at the margin) is 0.
    """
    T = model.targets
    n_box = len(it.boxes)
    box = it.boxes[it.node]
    thr_hi = T.thr_hi[it.tg]
    thr_lo = T.thr_lo[it.tg]
    strict = T.strict[it.tg]
    pose_hi = _pose_term(it, pose)
    m = it.mid
    # Per side k (n, 4): the varying coordinate's gradient, the slab's fixed end and
    # its moving end at share 1, relative to the centre; the other coordinate's term.
    coord = np.array([c for c, _ in _SIDES])
    gl, gh = it.glo[:, coord], it.ghi[:, coord]
    lo_c = box[:, coord] - m[:, coord]  # box low end in the varying coordinate
    hi_c = box[:, coord + 2] - m[:, coord]
    from_lo = np.array([f for _, f in _SIDES])
    fixed = np.where(from_lo, lo_c, hi_c)
    width = box[:, coord + 2] - box[:, coord]
    sign = np.where(from_lo, 1.0, -1.0)
    other = 1 - coord
    ol = box[:, other] - m[:, other]
    oh = box[:, other + 2] - m[:, other]
    ogl, ogh = it.glo[:, other], it.ghi[:, other]
    with np.errstate(invalid="ignore", over="ignore"):
        prods = np.stack([ogl * ol, ogl * oh, ogh * ol, ogh * oh])
        o_lo = np.nanmin(np.where(np.isnan(prods), -np.inf, prods), axis=0)
        o_hi = np.nanmax(np.where(np.isnan(prods), np.inf, prods), axis=0)
        base_lo = it.mid_lo[:, None] + o_lo
        base_hi = (it.mid_hi + pose_hi.hi)[:, None] + o_hi
        f_lo = np.minimum(gl * fixed, gh * fixed)
        f_hi = np.maximum(gl * fixed, gh * fixed)
        need_o = thr_hi[:, None]
        need_i = thr_lo[:, None]
        o_ok, o_no = np.zeros(gl.shape), np.ones(gl.shape)
        i_ok, i_no = np.zeros(gl.shape), np.ones(gl.shape)
        for _ in range(STEPS):
            qo = 0.5 * (o_ok + o_no)
            qi = 0.5 * (i_ok + i_no)
            mo = fixed + sign * qo * width
            mi = fixed + sign * qi * width
            low = base_lo + np.minimum(f_lo, np.minimum(gl * mo, gh * mo))
            high = base_hi + np.maximum(f_hi, np.maximum(gl * mi, gh * mi))
            violated = low > need_o
            satisfied = high < need_i
            o_ok = np.where(violated, qo, o_ok)
            o_no = np.where(violated, o_no, qo)
            i_ok = np.where(satisfied, qi, i_ok)
            i_no = np.where(satisfied, i_no, qi)
    # The proof, rounded outward, of the shares found (every side at once).
    lo, hi = _bounds(it, box, np.concatenate([o_ok, i_ok], axis=1), pose_hi)
    qo = np.where(lo[:, :4] > thr_hi[:, None], o_ok, 0.0)
    fine = np.where(strict[:, None], hi[:, 4:] < thr_lo[:, None], hi[:, 4:] <= thr_lo[:, None])
    qi = np.where(fine, i_ok, 0.0)
    out = np.zeros((n_box, 4))
    inn = np.ones((n_box, 4))
    np.maximum.at(out, it.node, qo)
    np.minimum.at(inn, it.node, qi)
    return out, inn


def contract(
    model: Model,
    it: BoundaryItems,
    evaluate: Evaluator,
    pose: NDArray[np.int64],
    codes: tuple[int, int, int],
    stats: dict[str, int] | None = None,
) -> tuple[Array, NDArray[np.int8]]:
    """Tile the boundary boxes ``it.boxes``: slabs proved inner or outer, boundary rest.

    ``evaluate(tg, lo, hi)`` evaluates items as ``pave`` does: ``(upper
    enclosure over the box, lower enclosure at the pose centre, grad_lo,
    grad_hi, mid, mid_lo, mid_hi)``; ``codes`` are the class codes ``(inner,
    boundary, outer)``.  Returns the boxes (m, 4) and their classes.
    """
    INNER, BOUNDARY, OUTER = codes
    T = model.targets
    out_boxes: list[Array] = []
    out_cls: list[NDArray[np.int8]] = []

    def emit(b: Array, cls: int | NDArray[np.int8]) -> None:
        keep = (b[:, 2] > b[:, 0]) & (b[:, 3] > b[:, 1])
        if keep.any():
            out_boxes.append(b[keep])
            c = np.broadcast_to(np.asarray(cls, np.int8), (len(b),))[keep]
            out_cls.append(np.array(c, np.int8))

    for rnd in range(len(SPLITS) + 1):
        if not len(it.boxes):
            break
        if rnd:
            it = _split_poses(it, pose, SPLITS[rnd - 1])
            # Evaluate the items over the boxes left; decide those that now can be.
            it.lo[:, 0], it.hi[:, 0] = it.boxes[it.node, 0], it.boxes[it.node, 2]
            it.lo[:, 1], it.hi[:, 1] = it.boxes[it.node, 1], it.boxes[it.node, 3]
            ev_hi, out_lo, glo, ghi, mid, mlo, mhi = evaluate(it.tg, it.lo, it.hi)
            if stats is not None:
                stats["contraction_evaluations"] = stats.get("contraction_evaluations", 0) + len(
                    it.tg
                )
            strict = T.strict[it.tg]
            satisfied = np.where(strict, ev_hi < T.thr_lo[it.tg], ev_hi <= T.thr_lo[it.tg])
            violated = out_lo > T.thr_hi[it.tg]
            nb = len(it.boxes)
            outer = np.bincount(it.node[violated], minlength=nb) > 0
            open_ = ~satisfied & ~outer[it.node]
            inner = (np.bincount(it.node[open_], minlength=nb) == 0) & ~outer
            # Dominated items: ub_i - t_i < lb_j - t_j for an item j of the same box (lb_j
            # at j's pose centre, for every design of the box) gives, wherever j is
            # satisfied at its pose centre, f_i - t_i <= ub_i - t_i < lb_j - t_j <= 0:
            # i is satisfied wherever j is; i adds nothing to the proofs.
            best = np.full(nb, -np.inf)
            np.maximum.at(best, it.node[open_], down(out_lo - T.thr_lo[it.tg])[open_])
            open_ &= ~(up(ev_hi - T.thr_lo[it.tg]) < best[it.node])
            emit(it.boxes[outer], OUTER)
            emit(it.boxes[inner], INNER)
            it = _keep(
                BoundaryItems(it.boxes, it.tg, it.node, it.lo, it.hi, glo, ghi, mid, mlo, mhi),
                open_,
                ~outer & ~inner,
            )
            if not len(it.boxes):
                break
        out, inn = _cuts(model, it, pose)
        before = (it.boxes[:, 2] - it.boxes[:, 0]) * (it.boxes[:, 3] - it.boxes[:, 1])
        b = it.boxes
        # One class per side: the larger proved share (a slab proved both cannot be).
        share = np.maximum(out, inn)
        cls = np.where(out >= inn, OUTER, INNER).astype(np.int8)
        whole = np.zeros(len(b), bool)
        x0, y0, x1, y1 = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
        a = np.where(share[:, 0] > 0, x0 + share[:, 0] * (x1 - x0), x0)
        c = np.where(share[:, 1] > 0, x1 - share[:, 1] * (x1 - x0), x1)
        # Slabs that meet cover the box: one class (else, impossible, keep the box).
        meet = a >= c
        same = cls[:, 0] == cls[:, 1]
        whole_x = meet & same
        keep_x = meet & ~whole_x
        a = np.where(keep_x, x0, a)
        c = np.where(keep_x, x1, c)
        # Whole box of one class: the slab that reaches over it.
        whole_cls = np.where(share[:, 0] >= share[:, 1], cls[:, 0], cls[:, 1])
        emit(b[whole_x], whole_cls[whole_x])
        whole |= whole_x
        r = ~whole
        emit(np.column_stack([x0, y0, a, y1])[r], cls[r, 0])
        emit(np.column_stack([c, y0, x1, y1])[r], cls[r, 1])
        d = np.where(share[:, 2] > 0, y0 + share[:, 2] * (y1 - y0), y0)
        e = np.where(share[:, 3] > 0, y1 - share[:, 3] * (y1 - y0), y1)
        meet = (d >= e) & r
        same = cls[:, 2] == cls[:, 3]
        whole_y = meet & same
        keep_y = meet & ~whole_y
        d = np.where(keep_y, y0, d)
        e = np.where(keep_y, y1, e)
        whole_cls = np.where(share[:, 2] >= share[:, 3], cls[:, 2], cls[:, 3])
        emit(np.column_stack([a, y0, c, y1])[whole_y], whole_cls[whole_y])
        whole |= whole_y
        r = ~whole
        emit(np.column_stack([a, y0, c, d])[r], cls[r, 2])
        emit(np.column_stack([a, e, c, y1])[r], cls[r, 3])
        rest = np.column_stack([a, d, c, e])
        after = np.where(whole, 0.0, (c - a) * (e - d))
        it.boxes = np.where(whole[:, None], b, rest)
        gain = np.max(1.0 - after / np.where(before > 0, before, 1.0), initial=0.0)
        it = _keep(it, ~whole[it.node], ~whole)
        if gain <= MIN_GAIN and rnd >= len(SPLITS):
            break
    emit(it.boxes, BOUNDARY)
    if not out_boxes:
        return np.zeros((0, 4)), np.zeros(0, np.int8)
    return np.concatenate(out_boxes), np.concatenate(out_cls)


def _split_poses(it: BoundaryItems, pose: NDArray[np.int64], times: int) -> BoundaryItems:
    """Bisect every item's pose box ``times`` times, across its widest contribution."""
    tg, lo, hi, node, glo, ghi = it.tg, it.lo, it.hi, it.node, it.glo, it.ghi
    # Where a pose derivative has one sign over the box, every design's maximum over the
    # pose box is on one face: the item keeps that face (bnb.collapse; it copies nothing).
    lo, hi = lo.copy(), hi.copy()
    collapse(lo, hi, glo, ghi, pose)
    for _ in range(times):
        width = hi[:, pose] - lo[:, pose]
        mag = np.maximum(np.abs(glo[:, pose]), np.abs(ghi[:, pose]))
        with np.errstate(invalid="ignore"):
            cw = np.where(width > 0, np.nan_to_num(mag * width, nan=np.inf) + width * 1e-300, -1.0)
        wide = cw.max(axis=1) > 0
        j = pose[np.argmax(cw, axis=1)]
        r = np.flatnonzero(wide)
        cut = 0.5 * (lo[r, j[r]] + hi[r, j[r]])
        lo2, hi1 = lo[r].copy(), hi[r].copy()
        hi1[np.arange(len(r)), j[r]] = cut
        lo2[np.arange(len(r)), j[r]] = cut
        keep = ~wide
        tg = np.concatenate([tg[keep], tg[r], tg[r]])
        node = np.concatenate([node[keep], node[r], node[r]])
        lo = np.concatenate([lo[keep], lo[r], lo2])
        hi = np.concatenate([hi[keep], hi1, hi[r]])
        glo = np.concatenate([glo[keep], glo[r], glo[r]])
        ghi = np.concatenate([ghi[keep], ghi[r], ghi[r]])
    n = len(tg)
    z = np.zeros(n)
    return BoundaryItems(it.boxes, tg, node, lo, hi, glo, ghi, np.zeros((n, 8)), z, z)


def _keep(it: BoundaryItems, items: NDArray[np.bool_], boxes: NDArray[np.bool_]) -> BoundaryItems:
    """The items and boxes kept, boxes renumbered."""
    renumber = np.cumsum(boxes) - 1
    sel = items & boxes[it.node]
    return BoundaryItems(
        it.boxes[boxes],
        it.tg[sel],
        renumber[it.node[sel]],
        it.lo[sel],
        it.hi[sel],
        it.glo[sel],
        it.ghi[sel],
        it.mid[sel],
        it.mid_lo[sel],
        it.mid_hi[sel],
    )
