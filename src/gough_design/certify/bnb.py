"""Branch and bound: enclose the maximum of each quantity over its targets' boxes.

Used by :func:`~gough_design.certify.verify` with the design fixed: the
boxes span the workspace (position and Euler angles).  Every quantity keeps a
rigorous lower bound ``L`` (the best enclosure's lower end at a sampled
point, whose pose is the *witness*) and an upper bound ``U`` (the largest
enclosure's upper end over the boxes left).  Each round evaluates every box
left (one vectorised batch), then

1. raises ``L`` with the boxes' centres;
2. drops the boxes whose upper end is below ``L`` (they hold no maximum);
3. collapses a box onto its upper face in a variable where the derivative
   is positive over the box (lower face where negative): the maximum over the
   box is there (the monotonicity test);
4. bisects each box left in the variable contributing most to its width
   (``|df/dz_j| * width_j``).

A quantity is done when its reported interval is at most its tolerance wide.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from .models import NVAR, Model

__all__ = ["Bound", "maximize"]

Tolerance = Callable[[int, float, float], bool]

#: Workspace variables (position, angles): the ones verify refines.
WORKSPACE = np.arange(2, NVAR)


@dataclass
class Bound:
    """The enclosure ``[lower, upper]`` of one quantity's maximum objective."""

    lower: float
    upper: float
    witness_target: int
    witness_point: Array
    witness_value: tuple[float, float]
    converged: bool
    rounds: int = 0
    boxes: int = 0


def corner_points(lo: Array, hi: Array, free: NDArray[np.int64]) -> Array:
    """The box's vertices in the varying variables ``free`` and its centre, (n, 8)."""
    varying = [j for j in free if lo[j] < hi[j]]
    pts = []
    for corner in itertools.product((0, 1), repeat=len(varying)):
        x = 0.5 * (lo + hi)
        for bit, j in zip(corner, varying, strict=True):
            x[j] = hi[j] if bit else lo[j]
        pts.append(x)
    pts.append(np.clip(0.5 * (lo + hi), lo, hi))
    return np.array(pts)


def all_corner_points(
    targets: NDArray[np.int64], lo: Array, hi: Array, free: NDArray[np.int64]
) -> tuple[NDArray[np.int64], Array]:
    """:func:`corner_points` of every box, vectorised: (targets, points), box by box.

    The order is that of calling :func:`corner_points` on each box in turn.
    """
    n = len(targets)
    if not n:
        return targets, np.zeros((0, lo.shape[1]))
    free = np.asarray(free, np.int64)
    varying = lo[:, free] < hi[:, free]
    code = varying.astype(np.int64) @ (1 << np.arange(len(free), dtype=np.int64))
    count = (1 << varying.sum(axis=1)) + 1  # vertices and the centre
    offset = np.concatenate([[0], np.cumsum(count)[:-1]])
    out = np.empty((int(count.sum()), lo.shape[1]))
    for c in np.unique(code):
        rows = np.flatnonzero(code == c)
        cols = free[varying[rows[0]]]
        mid = 0.5 * (lo[rows] + hi[rows])
        for rank, corner in enumerate(itertools.product((0, 1), repeat=len(cols))):
            x = mid.copy()
            for bit, j in zip(corner, cols, strict=True):
                x[:, j] = hi[rows, j] if bit else lo[rows, j]
            out[offset[rows] + rank] = x
        out[offset[rows] + (1 << len(cols))] = np.clip(mid, lo[rows], hi[rows])
    return np.repeat(targets, count), out


#: Targets whose corner points are evaluated together when seeding :func:`maximize`.
_SEED_BLOCK = 16384


def maximize(
    model: Model,
    targets: NDArray[np.int64],
    lo: Array,
    hi: Array,
    done: Tolerance,
    *,
    max_rounds: int = 200,
    max_boxes: int = 100_000,
    free: NDArray[np.int64] = WORKSPACE,
    seeds: tuple[NDArray[np.int64], Array] | None = None,
) -> dict[int, Bound]:
    """Enclose ``max`` of the objective over each quantity's targets.

    Parameters
    ----------
    model : Model
    targets : (T,) target indices; their quantities are bounded separately.
    lo, hi : (T, 8) each target's box.
    done : callable ``(quantity, L, U) -> bool``
        Whether the enclosure ``[L, U]`` of the quantity's maximum is tight enough.
    max_rounds, max_boxes : the limits: past ``max_rounds`` rounds, or with more
        boxes left than ``max_boxes`` (or twice the targets, if more), the
        enclosures reached are returned, not converged.
    free : variables refined (the others must be thin).
    seeds : optional ``(targets, points)`` evaluated first for ``L`` (closed forms).

    Returns
    -------
    dict
        quantity -> :class:`Bound`.
    """
    q_of = model.targets.quantity
    quantities = np.unique(q_of[targets])
    L = {int(q): -np.inf for q in quantities}
    wit: dict[int, tuple[int, Array, tuple[float, float]]] = {}

    def raise_lower(tg: NDArray[np.int64], x: Array, vlo: Array, vhi: Array) -> None:
        qs = q_of[tg]
        for q in np.unique(qs):
            sel = np.flatnonzero(qs == q)
            k = sel[int(np.argmax(vlo[sel]))]
            if vlo[k] > L[int(q)] or int(q) not in wit:
                L[int(q)] = max(L[int(q)], float(vlo[k]))
                wit[int(q)] = (int(tg[k]), x[k].copy(), (float(vlo[k]), float(vhi[k])))

    # Seed L with the vertices and centres of every target's box, then the
    # seeds, a block of targets at a time (a long path has 10^5 targets and
    # more, each several points; only each quantity's best is kept).
    targets = np.asarray(targets, np.int64)
    for s in range(0, len(targets), _SEED_BLOCK):
        e = slice(s, s + _SEED_BLOCK)
        st, sx = all_corner_points(targets[e], lo[e], hi[e], free)
        sv = model.points(st, sx)
        raise_lower(st, sx, sv.lo, sv.hi)
    if seeds is not None:
        for s in range(0, len(seeds[0]), _SEED_BLOCK):
            st, sx = seeds[0][s : s + _SEED_BLOCK], seeds[1][s : s + _SEED_BLOCK]
            sv = model.points(st, sx)
            raise_lower(st, sx, sv.lo, sv.hi)

    box_of = {int(t): i for i, t in enumerate(targets)}

    def lower_of(qs: NDArray[np.int64]) -> Array:
        """``L`` of each entry's quantity."""
        keys = np.fromiter(L, np.int64, len(L))
        values = np.fromiter(L.values(), float, len(L))
        return values[np.searchsorted(keys, qs)] if len(keys) else np.zeros(0)

    def polish() -> None:
        """Local ascent from each unfinished quantity's witness: a better ``L`` prunes more."""
        for q, (t, x, _) in list(wit.items()):
            if q in finished:
                continue
            i = box_of[t]
            y = local_max(model, t, x, lo[i], hi[i], free)
            if y is not None:
                v = model.points(np.array([t]), y[None])
                raise_lower(np.array([t]), y[None], v.lo, v.hi)

    tg = np.asarray(targets, np.int64).copy()
    blo, bhi = lo.copy(), hi.copy()
    U: dict[int, float] = {q: np.inf for q in L}
    finished: dict[int, bool] = {}

    rounds = 0
    peak = len(tg)
    while len(tg):
        rounds += 1
        if rounds & (rounds - 1) == 0:  # rounds 1, 2, 4, 8...
            polish()
        ev = model.evaluate(tg, blo, bhi)
        raise_lower(tg, ev.mid, ev.mid_lo, ev.mid_hi)
        qs = q_of[tg]
        Lq = lower_of(qs)
        keep = ev.hi >= Lq
        for q in L:
            if q in finished:
                continue
            sel = keep & (qs == q)
            U[q] = max(L[q], float(ev.hi[sel].max())) if sel.any() else L[q]
            if done(q, L[q], U[q]) or not sel.any():
                finished[q] = True
        keep &= ~np.isin(qs, np.fromiter(finished, np.int64, len(finished)))
        if not keep.any():
            break
        # The boxes left, against the limit: at least twice the targets, which the
        # first round evaluates all of (one per target) and mostly drops.
        if rounds >= max_rounds or int(keep.sum()) > max(max_boxes, 2 * len(targets)):
            for q in L:
                finished.setdefault(q, False)
            break
        tg, blo, bhi = tg[keep], blo[keep], bhi[keep]
        glo, ghi = ev.grad_lo[keep], ev.grad_hi[keep]
        collapse(blo, bhi, glo, ghi, free)
        tg, blo, bhi = _bisect(tg, blo, bhi, glo, ghi, free)
        peak = max(peak, len(tg))
    out = {}
    for q in L:
        t, x, v = wit[q]
        out[q] = Bound(L[q], U[q], t, x, v, bool(finished.get(q, True)), rounds, peak)
    return out


def local_max(
    model: Model, target: int, x0: Array, lo: Array, hi: Array, free: NDArray[np.int64]
) -> Array | None:
    """A local maximiser of the target's objective near ``x0`` (floats, not certified)."""
    from scipy.optimize import minimize

    dims = [int(j) for j in free if lo[j] < hi[j]]
    if not dims:
        return None
    k = len(dims)
    tg = np.full(1 + 2 * k, target)

    def value_and_gradient(y: Array) -> tuple[float, Array]:
        X = np.repeat(x0[None], 1 + 2 * k, axis=0)
        X[:, dims] = y
        h = 1e-7 * np.maximum(1.0, np.abs(y))
        for i, j in enumerate(dims):
            X[1 + 2 * i, j] = min(y[i] + h[i], hi[j])
            X[2 + 2 * i, j] = max(y[i] - h[i], lo[j])
        v = model.points(tg, X).mid
        steps = X[1::2, dims].diagonal() - X[2::2, dims].diagonal()
        grad = np.where(steps > 0, (v[1::2] - v[2::2]) / np.where(steps > 0, steps, 1.0), 0.0)
        if not np.all(np.isfinite(grad)) or not np.isfinite(v[0]):
            return float("inf"), np.zeros(k)
        return -float(v[0]), -grad

    try:
        res = minimize(
            value_and_gradient,
            x0[dims],
            jac=True,
            method="L-BFGS-B",
            bounds=[(lo[j], hi[j]) for j in dims],
            options={"maxiter": 50},
        )
    except (ValueError, FloatingPointError):  # pragma: no cover - defensive
        return None
    y = x0.copy()
    y[dims] = np.clip(res.x, lo[dims], hi[dims])
    return y


def collapse(lo: Array, hi: Array, glo: Array, ghi: Array, free: NDArray[np.int64]) -> None:
    """The monotonicity test, in place: move to the face where the maximum is.

    For each column ``j`` of ``free`` where a box is wide, a derivative
    enclosure ``[glo, ghi]`` of one sign collapses the box onto its face at
    ``hi`` (non-decreasing) or at ``lo`` (non-increasing).  ``verify`` and
    ``pave`` both use it, on the pose variables.
    """
    for j in free:
        wide = lo[:, j] < hi[:, j]
        inc = wide & (glo[:, j] >= 0)
        dec = wide & (ghi[:, j] <= 0) & ~inc
        lo[inc, j] = hi[inc, j]
        hi[dec, j] = lo[dec, j]


def contributions(lo: Array, hi: Array, glo: Array, ghi: Array, cols: NDArray[np.int64]) -> Array:
    """``|df/dz_j| * width_j`` for the given columns; -1 where the width is 0."""
    width = hi[:, cols] - lo[:, cols]
    mag = np.maximum(np.abs(glo[:, cols]), np.abs(ghi[:, cols]))
    with np.errstate(invalid="ignore"):
        c = mag * width
    # An unknown derivative (inf * width) counts as the widest; width 0 never splits.
    c = np.where(np.isnan(c), np.inf, c)
    c = np.where(width > 0, np.maximum(c, width * 1e-300), -1.0)
    return c


def _bisect(
    tg: NDArray[np.int64],
    lo: Array,
    hi: Array,
    glo: Array,
    ghi: Array,
    free: NDArray[np.int64],
) -> tuple[NDArray[np.int64], Array, Array]:
    c = contributions(lo, hi, glo, ghi, free)
    best = np.argmax(c, axis=1)
    split = c[np.arange(len(tg)), best] > 0
    j = free[best]
    rows = np.flatnonzero(split)
    cut = 0.5 * (lo[rows, j[rows]] + hi[rows, j[rows]])
    lo2, hi2 = lo[rows].copy(), hi[rows].copy()
    hi[rows, j[rows]] = cut
    lo2[np.arange(len(rows)), j[rows]] = cut
    return (
        np.concatenate([tg, tg[rows]]),
        np.concatenate([lo, lo2]),
        np.concatenate([hi, hi2]),
    )
