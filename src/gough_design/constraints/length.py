"""Length carriers: ``|AB|`` against a minimum or a maximum over a leg's pieces.

Their curves (:func:`length_carriers`), pinch points (:func:`length_pinches`,
:func:`face_pinches`) and pointwise extremes (:func:`length_extremes`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..kinematics import segment_length_extremes
from ..problem import Problem
from ..spans import Carrier, Span, span_rows
from ..workspace import SegmentPiece
from .poses import LegPose, leg_poses, segment_arrays
from .shared import (
    E3,
    Owned,
    cross_matrices,
    edge_rows,
    end_matrices,
    face_lines,
    matrices,
    no_owned,
    row_forms,
    rowdot,
    split_rows,
)

__all__ = ["face_pinches", "length_carriers", "length_extremes", "length_pinches"]


def length_pinches(items: Sequence[tuple[LegPose, float]]) -> Owned:
    """Pinch points of the minimum-length curves (see :func:`cos_pinches`), per item.

    The foot of the perpendicular reaches an end where ``X.d = 0`` there, a
    line of designs; on it the end curve ``|X| = length`` touches the
    foot-point curve, at the (at most two) designs of that line where
    ``|X| = length``.  The separator runs across the end curve, as in
    :func:`cos_pinches`.
    """
    if not items:
        return no_owned()
    lps = [lp for lp, _ in items]
    starts, disp, eo = edge_rows(lps)
    u = np.array([lp.u for lp in lps])[eo]
    w = np.array([lp.w for lp in lps])[eo]
    L = np.array([length for _, length in items], dtype=float)[eo]
    ud, wd = rowdot(disp, u), rowdot(disp, w)
    norm = np.hypot(ud, wd)
    keep = norm * norm > 0  # not where it squares to zero (a sub-normal edge)
    if not keep.any():
        return no_owned()
    starts, disp, ud, wd, norm, u, w, L = (x[keep] for x in (starts, disp, ud, wd, norm, u, w, L))
    eo = eo[keep]

    def two(x: NDArray[Any]) -> NDArray[Any]:
        return np.concatenate([x, x])

    P = np.concatenate([starts, starts + disp])
    d, u, w, L, eo = two(disp), two(u), two(w), two(L), two(eo)
    ud, wd, norm = two(ud), two(wd), two(norm)
    t = np.stack([wd, ud], axis=1) / norm[:, None]  # along X.d = 0
    # X(x) = P - R1 u + r1 w; X.d = P.d - R1 (u.d) + r1 (w.d) = 0 at x0 + s t.
    x0 = (rowdot(P, d) / norm**2)[:, None] * np.stack([ud, -wd], axis=1)
    X0 = P - x0[:, :1] * u + x0[:, 1:] * w
    Xt = -t[:, :1] * u + t[:, 1:] * w
    # |X0 + s Xt|^2 = length^2
    qa = rowdot(Xt, Xt)
    qb = rowdot(X0, Xt)
    qc = rowdot(X0, X0) - L**2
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
    grad = np.stack([-rowdot(X, u2), rowdot(X, w2)], axis=1)
    norm = np.hypot(grad[:, 0], grad[:, 1])
    good = norm > 0
    return points[good], grad[good] / norm[good, None], owner[good]


def face_pinches(items: Sequence[tuple[LegPose, float]]) -> Owned:
    """Where a face plane moved out by the length touches an edge's cylinder (boxes).

    That is where ``A'`` is on the moved plane and its projection on the face
    reaches the face's border, ``A'_k = lo_k`` or ``hi_k``: two lines of
    designs, which cross at one point.  The separator runs across the face
    line, which is tangent to the cylinder's curve there.
    """
    rows = []  # item, face line (alpha, beta, value), border line (alpha, beta, bound)
    for i, (lp, length) in enumerate(items):
        if not lp.piece.solid:
            continue
        lo, hi, u, w = lp.piece.start, lp.piece.end, lp.u, lp.w
        for j in range(3):
            for value in (lo[j] - length, hi[j] + length):
                for k in ((j + 1) % 3, (j + 2) % 3):
                    for bound in (lo[k], hi[k]):
                        rows.append((i, u[j], -w[j], value, u[k], -w[k], bound))
    if not rows:
        return no_owned()
    item, a0, b0, v0, a1, b1, v1 = np.array(rows).T
    size = np.hypot(a0, b0)
    det = a0 * b1 - b0 * a1
    # No crossing where the face line runs along the border line.
    ok = (size > 0) & (np.abs(det) > 1e-12 * size * np.hypot(a1, b1))
    if not ok.any():
        return no_owned()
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
    lps, U, W, M, po = end_matrices(items)
    lengths = np.array([length for _, length, _ in items], dtype=float)
    L2 = lengths**2
    e33 = np.outer(E3, E3)
    eye = np.broadcast_to(np.eye(3), (1, 3, 3))
    ends = row_forms(M, np.broadcast_to(eye, M.shape)) - L2[po, None, None] * e33
    out = [[Carrier(Q) for Q in group] for group in split_rows(ends, po, n)]
    low = [k for k, (_, _, minimum) in enumerate(items) if minimum]
    if not low:
        return out
    sub = [lps[k] for k in low]
    starts, disp, eo = edge_rows(sub)
    item = np.asarray(low)[eo]
    B = cross_matrices(disp, matrices(U[item], W[item], starts))
    feet = row_forms(B, np.broadcast_to(eye, B.shape))
    feet -= (rowdot(disp, disp) * L2[item])[:, None, None] * e33
    rows = span_rows(starts, disp, None, U[item], W[item])
    groups = zip(split_rows(feet, eo, len(low)), split_rows(rows, eo, len(low)), strict=True)
    for k, (Qs, R) in zip(low, groups, strict=True):
        out[k] += [Carrier(Q, Span(R[e : e + 1])) for e, Q in enumerate(Qs)]
        if lps[k].piece.solid:
            out[k] += face_lines(lps[k], float(lengths[k]))
    return out


def length_extremes(lp: LegPose, R1: Array, r1: Array) -> tuple[Array, Any, Array, Any]:
    """``lmin, where_min, lmax, where_max`` of ``|AB|`` over the piece."""
    return lp.piece.length_extremes(lp.origin(R1, r1))


def length_range(
    problem: Problem, leg: int, R1: Array, r1: Array
) -> tuple[Array, Array, list[Any], list[Any]]:
    """Exact ``min rho``, ``max rho`` of one leg over the workspace at designs (N,).

    Returns ``lo, hi, where_lo, where_hi``; the *where* lists hold, for one
    design (N = 1), the ``(piece, where)`` of the shortest and longest leg
    (``where``: lambda on a segment, the point of a box), else ``[None]``.
    The segments in batches of at most ``poses.CHUNK`` pieces x designs, the boxes
    one at a time: memory grows with N only.
    """
    poses = leg_poses(problem, leg)
    lo = np.full(R1.shape, np.inf)
    hi = np.full(R1.shape, -np.inf)
    one = R1.size == 1
    # With one design, each piece's extremes and where, to name the first piece reaching them.
    lows, highs = np.full(len(poses), np.inf), np.full(len(poses), -np.inf)
    at_low: list[Any] = [None] * len(poses)
    at_high: list[Any] = [None] * len(poses)
    seg = segment_arrays(problem, leg)
    u = problem.robot.base_dirs[leg]
    for k in seg.chunks(R1.size):  # the segments batched: the memory bound of CHUNK
        Ap = R1[None, :, None] * u - r1[None, :, None] * seg.w[k][:, None, :]
        X0 = seg.start[k, None, :] - Ap
        lmin, where_min, lmax, where_max = segment_length_extremes(
            X0, np.broadcast_to(seg.displacement[k, None, :], X0.shape)
        )
        lo = np.minimum(lo, lmin.min(axis=0))
        hi = np.maximum(hi, lmax.max(axis=0))
        if one:
            idx = seg.position[k]
            lows[idx], highs[idx] = lmin[:, 0], lmax[:, 0]
            for j, i in enumerate(idx):
                at_low[i], at_high[i] = where_min[j, 0], where_max[j, 0]
    for i, lp in enumerate(poses):
        if isinstance(lp.piece, SegmentPiece):
            continue
        lmin, where_min, lmax, where_max = length_extremes(lp, R1, r1)
        lo = np.minimum(lo, lmin)
        hi = np.maximum(hi, lmax)
        if one:
            lows[i], highs[i], at_low[i], at_high[i] = lmin[0], lmax[0], where_min[0], where_max[0]
    wlo: list[Any] = [None]
    whi: list[Any] = [None]
    if one and len(poses):
        i, j = int(np.argmin(lows)), int(np.argmax(highs))  # the first piece reaching each
        if lows[i] < np.inf:
            wlo = [(poses[i].piece, at_low[i])]
        if highs[j] > -np.inf:
            whi = [(poses[j].piece, at_high[j])]
    return lo, hi, wlo, whi
