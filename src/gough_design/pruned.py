"""The exact features of ``choose`` at many nodes, without every move at every node.

A node's exact feature (a constraint's worst ratio, a leg's longest and
shortest length) is a worst case over every edge row of
:class:`~.features.WorstCase` (leg x piece edge x direction).  On a long path
only a few rows can be a node's worst, and neighbouring nodes share them.  So
the nodes of a shared plane go down a quadtree of square cells, each cell
keeping the rows that may be the worst at one of its nodes, *proved* as in
:mod:`.relevance`:

For a cell with centre ``c`` and nodes ``x``, the leg origin ``A'(x) = R1 u -
r1 w`` is within ``rho = max |R1 - R1_c| + |r1 - r1_c|`` of ``A'(c)`` (``u``,
``w`` unit vectors), so every leg vector ``X = P - A'`` of an edge moves by at
most ``rho``: its smallest and largest lengths move by at most ``rho``, and,
with ``delta`` the smallest length at ``c``, its direction turns by at most
``alpha = asin(rho / delta)`` (for ``rho < delta``), so the largest and
smallest cosine ``g = X.a / |X|`` move by at most ``alpha (sqrt(1 - g^2) +
alpha)`` (``|cos(theta -+ alpha) - cos theta| <= alpha (sin theta + alpha)``).
Those give each row an interval ``[lo, hi]`` of its value over the cell; the
feature is at least the largest ``lo``, so a row whose ``hi`` is below it
(with a relative margin of ``1e-9`` for rounding) is the worst at no node of
the cell, nor of any part of it: the children only test the rows their
parent kept.  At a leaf (at most :data:`LEAF` nodes) the nodes are computed
by :meth:`~.features.WorstCase.subset` over the kept rows, by the very code of
the full computation, row for row: the values are those of every row, to the
bit (tests compare them with a brute force over every move).

Boxes' interiors (rays meeting a box, the distance to it) are always kept:
they are few.  Memory: one cell's rows at a time, and leaves of at most
:data:`LEAF` nodes (the full computation's own chunks beyond).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ._types import Array, Index, Mask
from .features import WorstCase
from .kinematics import segment_cos_extremes, segment_length_extremes

__all__ = ["LEAF", "pruned_lengths", "pruned_ratios"]


#: Nodes computed together at a leaf of the quadtree.
LEAF = 12
#: Relative margin, for rounding, before a row is dropped.
_SLACK = 1e-9
_DEPTH = 40


def _bounds_at(
    wc: WorstCase, rows: Index, R1c: float, r1c: float, rho: float, cosines: bool
) -> dict[str, Array]:
    """Each row's value interval over a cell of centre ``(R1c, r1c)`` and radius ``rho``."""
    u, w = wc._u[rows], wc._w[rows]
    X0 = wc._s0[rows] - (R1c * u - r1c * w)
    d = wc._d[rows]
    lmin, _, lmax, _ = segment_length_extremes(X0, d)
    out = {
        "lmin_lo": lmin - rho,
        "lmin_hi": lmin + rho,
        "lmax_lo": lmax - rho,
        "lmax_hi": lmax + rho,
    }
    if cosines:
        gmax, lam_max, gmin, lam_min = segment_cos_extremes(X0, d, wc._a[rows])
        out.update(X0=X0, lmin=lmin, gmax=gmax, lam_max=lam_max, gmin=gmin, lam_min=lam_min)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(lmin > 0, rho / np.where(lmin > 0, lmin, 1.0), np.inf)
        turn = np.arcsin(np.minimum(ratio, 1.0))
        wide = ratio >= 1.0  # the leg may pass through A': nothing is known

        def move(g: Array) -> Array:
            return np.where(
                wide, 2.0, turn * (np.sqrt(np.maximum(1.0 - g * g, 0.0)) + turn) * (1 + 1e-12)
            )

        mmax, mmin = move(gmax), move(gmin)
        out.update(
            gmax_lo=np.maximum(gmax - mmax, -1.0),
            gmax_hi=np.minimum(gmax + mmax, 1.0),
            gmin_lo=np.maximum(gmin - mmin, -1.0),
            gmin_hi=np.minimum(gmin + mmin, 1.0),
        )
    return out


def _ratio_intervals(wc: WorstCase, rows: Index, b: dict[str, Array]) -> tuple[Array, Array]:
    """Per row, an interval of its ratio to the constraint's bound over the cell."""
    leg = wc._leg[rows]
    if wc.family == "speed":
        bound = wc.bounds[leg]
        scale = wc._scale[rows] / bound
        lo = scale * np.maximum(b["gmax_lo"], -b["gmin_hi"])
        hi = scale * np.maximum(b["gmax_hi"], -b["gmin_lo"])
        return lo, hi
    if wc.family == "angle":
        lo = np.degrees(np.arccos(np.clip(b["gmin_hi"], -1.0, 1.0))) / wc.max_deg
        hi = np.degrees(np.arccos(np.clip(b["gmin_lo"], -1.0, 1.0))) / wc.max_deg
        return lo, hi
    least, most = wc.length_range
    lo = np.zeros(len(rows))
    hi = np.zeros(len(rows))
    if most is not None:
        lo = np.maximum(lo, b["lmax_lo"] / most)
        hi = np.maximum(hi, b["lmax_hi"] / most)
    if least is not None:
        with np.errstate(divide="ignore"):
            low = b["lmin_lo"]
            hi = np.maximum(hi, np.where(low > 0, least / np.where(low > 0, low, 1.0), np.inf))
            high = b["lmin_hi"]
            lo = np.maximum(lo, np.where(high > 0, least / np.where(high > 0, high, 1.0), np.inf))
    return lo, hi


def _keep_ratio(wc: WorstCase) -> Callable[[Index, float, float, float], Mask]:
    cosines = wc.family != "length"

    def keep(rows: Index, R1c: float, r1c: float, rho: float) -> Mask:
        b = _bounds_at(wc, rows, R1c, r1c, rho, cosines)
        lo, hi = _ratio_intervals(wc, rows, b)
        floor = float(np.max(lo))
        if not np.isfinite(floor):
            return np.ones(len(rows), bool)
        out = np.asarray(hi >= floor - _SLACK * abs(floor) - 1e-300)
        if cosines and out.sum() > 64 and rho < 0.25 * float(np.min(b["lmin"])):
            # Then, on the rows left, per leg with the shift (each test alone is sound).
            left = np.flatnonzero(out)
            out[left] = _keep_cosines_per_leg(
                wc, rows[left], {k: v[left] for k, v in b.items()}, rho
            )
        return out

    return keep


def _keep_cosines_per_leg(wc: WorstCase, rows: Index, b: dict[str, Array], rho: float) -> Mask:
    """Per leg, the rows that may hold the leg's worst cosine value, with a shift.

    A row's value is ``scale * s * g`` at its worst point (``s = +1`` or ``-1``: a speed
    takes the larger of both, a joint angle ``-g``).  With ``k`` the gradient of the
    leg's best value at the centre, ``phi = value(x) + k . e`` (``e`` the move of ``A'``,
    ``|e| <= rho``, against the best row's platform direction): as for the lengths, the
    common first order cancels.  ``g = X.a / |X|`` has gradient ``(a - g n) / |X|``,
    Lipschitz with constant ``3 / |X|^2`` (``|D^2 n| <= 3 / |X|^2``), so
    ``|g(X - e) - g(X) + grad g . e| <= 1.5 |e|^2 / (|X| - |e|)^2``.
    """
    w, a, d = wc._w[rows], wc._a[rows], wc._d[rows]
    X0, lmin = b["X0"], b["lmin"]
    gmax, lam_max, gmin, lam_min = b["gmax"], b["lam_max"], b["gmin"], b["lam_min"]
    room = lmin - rho
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(room > 0, 1.5 * rho * rho / np.where(room > 0, room, 1.0) ** 2, np.inf)
        along = np.where(lmin > 0, 3 * np.linalg.norm(d, axis=1) / lmin**2, np.inf)
    speed = wc.family == "speed"
    sides = [(1.0, gmax, lam_max), (-1.0, gmin, lam_min)] if speed else []
    if wc.family == "angle":
        sides = [(-1.0, gmin, lam_min)]
    scale = wc._scale[rows] if speed else np.ones(len(rows))
    values, grads, exact, where = [], [], [], []
    for sign, g_side, lam in sides:
        X = X0 + lam[:, None] * d
        L = np.linalg.norm(X, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            n = X / L[:, None]
            g_at = np.einsum("ij,ij->i", n, a)
            grad = (a - g_at[:, None] * n) / L[:, None]
        values.append(scale * sign * g_side)
        exact.append(scale * sign * g_at)
        grads.append(scale[:, None] * sign * grad)
        where.append(sign)
    leg = wc._leg[rows]
    out = np.zeros(len(rows), bool)
    for k in np.unique(leg):
        on = np.flatnonzero(leg == k)
        if not (np.all(np.isfinite(q[on])) and np.all(np.isfinite(along[on]))):
            out[on] = True
            continue
        v = np.stack([x[on] for x in values])  # (sides, rows)
        best = np.unravel_index(int(np.argmax(v)), v.shape)
        ref = grads[best[0]][on[best[1]]]
        turn = np.linalg.norm(w[on] - w[on[best[1]]], axis=1) * np.linalg.norm(ref) * rho
        lows, highs = [], []
        for j in range(len(sides)):
            gap = np.linalg.norm(grads[j][on] - ref, axis=1)
            err = scale[on] * q[on]
            highs.append(values[j][on] + (gap + scale[on] * along[on]) * rho + turn + err)
            lows.append(exact[j][on] - gap * rho - turn - err)
        floor = float(np.max(lows))
        if not np.isfinite(floor):
            out[on] = True
            continue
        out[on] = np.max(highs, axis=0) >= floor - _SLACK * abs(floor) - 1e-300
    return out


def _keep_lengths(wc: WorstCase) -> Callable[[Index, float, float, float], Mask]:
    """Per leg, the rows that may hold a node's longest or shortest leg (module: the shift)."""

    def keep(rows: Index, R1c: float, r1c: float, rho: float) -> Mask:
        u, w = wc._u[rows], wc._w[rows]
        X0 = wc._s0[rows] - (R1c * u - r1c * w)
        d = wc._d[rows]
        lmin, lam_min, lmax, lam_max = segment_length_extremes(X0, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            n_max = (X0 + lam_max[:, None] * d) / lmax[:, None]
            n_min = (X0 + lam_min[:, None] * d) / lmin[:, None]
            room = lmin - rho
            q = np.where(room > 0, rho * rho / (2 * np.where(room > 0, room, 1.0)), np.inf)
            along = np.where(lmin > 0, np.linalg.norm(d, axis=1) / lmin, np.inf)
        leg = wc._leg[rows]
        out = np.zeros(len(rows), bool)
        for k in np.unique(leg):
            on = np.flatnonzero(leg == k)
            if not np.all(np.isfinite(q[on])):
                out[on] = True  # a leg vector may vanish over the cell: keep the leg's rows
                continue
            # The longest side: phi = lmax(x) + m . e(x), m the centre's longest direction,
            # e = dR1 u - dr1 w the move of A' (|e| <= rho): the common first order
            # cancels, |X - e| + m.e <= |X| + |m - n| rho + rho^2 / (2 (|X| - rho)) (the
            # Hessian of |X| is 1 / |X|), and >= |X| - |m - n| rho (convexity), with
            # |n_lambda - n*| <= |d| / lmin along the edge.
            # Rows of other orientations have another e (w turns with the platform):
            # |e_r - e_top| <= |w_r - w_top| |dr1|, added to both sides.
            top = on[np.argmax(lmax[on])]
            gap = np.linalg.norm(n_max[on] - n_max[top], axis=1)
            turn = np.linalg.norm(w[on] - w[top], axis=1) * rho
            hi = lmax[on] + (gap + along[on]) * rho + q[on] + turn
            lo = lmax[on] - gap * rho - turn
            floor = float(np.max(lo))
            out[on] |= hi >= floor - _SLACK * abs(floor)
            # The shortest side: psi = lmin(x) + m' . e(x).
            bottom = on[np.argmin(lmin[on])]
            gap = np.linalg.norm(n_min[on] - n_min[bottom], axis=1)
            turn = np.linalg.norm(w[on] - w[bottom], axis=1) * rho
            hi = lmin[on] + gap * rho + q[on] + turn
            lo = lmin[on] - (gap + along[on]) * rho - turn
            ceiling = float(np.min(hi))
            out[on] |= lo <= ceiling + _SLACK * abs(ceiling)
        return out

    return keep


def _walk(
    R1: Array,
    r1: Array,
    rows: int,
    keep: Callable[[Index, float, float, float], Mask],
    leaf: Callable[[Index, Mask], None],
) -> None:
    """Down the quadtree of the nodes; ``leaf(nodes, kept rows)`` at each leaf."""
    stack: list[tuple[Index, Index, int]] = [(np.arange(len(R1)), np.arange(rows), 0)]
    # A leaf is a few nodes close together: about a node's spacing apart on a grid.
    spacing = math.sqrt(max(np.ptp(R1) * np.ptp(r1), 0.0) / max(len(R1), 1))
    while stack:
        nodes, kept, depth = stack.pop()
        x, y = R1[nodes], r1[nodes]
        x0, x1, y0, y1 = float(x.min()), float(x.max()), float(y.min()), float(y.max())
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        rho = float(np.max(np.abs(x - cx) + np.abs(y - cy)))
        # Every cell tests its parent's rows on its own nodes' box (a leaf too: a few
        # nodes left in a large cell by a scattered region get their own small box).
        leafy = len(nodes) <= LEAF or len(nodes) == 1
        if not leafy or len(kept) > 16 * len(nodes):
            kept = kept[keep(kept, cx, cy, rho)]
        small = len(nodes) <= LEAF and rho <= 4 * spacing
        if small or len(nodes) == 1 or depth >= _DEPTH or (x0 == x1 and y0 == y1):
            mask = np.zeros(rows, bool)
            mask[kept] = True
            leaf(nodes, mask)
            continue
        right, up = x > cx, y > cy
        for part in (~right & ~up, right & ~up, ~right & up, right & up):
            if part.any():
                stack.append((nodes[part], kept, depth + 1))


def pruned_ratios(wc: WorstCase, R1: Array, r1: Array) -> Array:
    """Per shared design (N,), the constraint's worst ratio over legs and workspace, exactly.

    The same values as ``wc.ratios`` over every row, max over legs (see the module).
    """
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    out = np.empty(len(R1))
    if not wc._rows:
        return np.asarray(wc.ratios(_cols(wc, R1), _cols(wc, r1)).max(axis=1), dtype=float)

    def leaf(nodes: Index, mask: Mask) -> None:
        sub = wc.subset(mask)
        out[nodes] = sub.ratios(_cols(wc, R1[nodes]), _cols(wc, r1[nodes])).max(axis=1)

    # Leg lengths: per leg, the rows of the longest and the shortest (the exact
    # per-leg extremes, so the exact ratio); other kinds: the rows of the worst ratio.
    keep = _keep_lengths(wc) if wc.family == "length" else _keep_ratio(wc)
    _walk(R1, r1, wc._rows, keep, leaf)
    return out


def pruned_lengths(wc: WorstCase, R1: Array, r1: Array) -> tuple[Array, Array]:
    """Per shared design and leg (N, legs), the smallest and largest leg length, exactly.

    The same values as ``wc.lengths`` over every row (see the module).
    """
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    lo = np.empty((len(R1), wc.legs))
    hi = np.empty((len(R1), wc.legs))
    if not wc._rows:
        return wc.lengths(_cols(wc, R1), _cols(wc, r1))

    def leaf(nodes: Index, mask: Mask) -> None:
        lo[nodes], hi[nodes] = wc.subset(mask).lengths(_cols(wc, R1[nodes]), _cols(wc, r1[nodes]))

    _walk(R1, r1, wc._rows, _keep_lengths(wc), leaf)
    return lo, hi


def _cols(wc: WorstCase, x: Array) -> Array:
    return np.repeat(x[:, None], wc.legs, axis=1)
