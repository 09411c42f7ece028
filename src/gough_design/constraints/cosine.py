"""Cosine carriers: ``AB.a / |AB|`` against a level over a leg's pieces.

Shared by the kinds that bound a leg's cosine with an axis (a leg speed for
a translation, a joint angle): their curves (:func:`cos_carriers`), pinch
points (:func:`cos_pinches`) and pointwise extremes (:func:`cos_extremes`,
:func:`workspace_cos_range`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..kinematics import segment_cos_range
from ..problem import Problem
from ..spans import Carrier, Span, span_rows
from ..workspace import Piece
from .poses import LegPose, leg_poses
from .shared import (
    Owned,
    cross_matrices,
    edge_rows,
    end_matrices,
    matrices,
    no_owned,
    row_forms,
    rowcross,
    rowdot,
    split_rows,
)

__all__ = ["CosItem", "cos_carriers", "cos_extremes", "cos_pinches", "workspace_cos_range"]


#: Largest number of (edge, direction, point) triples in one block of face classification.
_CHUNK = 1 << 18


CosItem = tuple[LegPose, Array, float]  #: a leg pose, a unit axis ``a`` and a level ``c``


def cos_carriers(items: Sequence[CosItem], *, interior: bool = True) -> list[list[Carrier]]:
    """Curves bounding ``|AB.a| / |AB| <= c`` (a unit, 0 <= c < 1), per item.

    All items (leg poses with their axis and level) are done in one batch.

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
    n = len(items)
    if not n:
        return []
    lps, U, W, M, po = end_matrices(items)
    a = np.array([ai for _, ai, _ in items], dtype=float)
    c = np.array([ci for _, _, ci in items], dtype=float)
    aa = a[:, :, None] * a[:, None, :]
    eye = np.eye(3)
    ends = row_forms(M, (c * c)[po, None, None] * eye - aa[po])
    zero = c[po] == 0
    if zero.any():
        # AB.a = 0 is a line: ell . x = 0 with ell = M^T a.
        ell = np.einsum("kji,kj->ki", M[zero], a[po][zero])
        ends[zero] = 0.0
        ends[zero, 0, 2] = ends[zero, 2, 0] = ell[:, 0] / 2
        ends[zero, 1, 2] = ends[zero, 2, 1] = ell[:, 1] / 2
        ends[zero, 2, 2] = ell[:, 2]
    out = [[Carrier(Q) for Q in group] for group in split_rows(ends, po, n)]
    if interior:
        starts, disp, eo = edge_rows(lps)
        B = cross_matrices(disp, matrices(U[eo], W[eo], starts))
        inner = row_forms(B, (1 - c * c)[eo, None, None] * eye - aa[eo])
        rows = span_rows(starts, disp, a[eo], U[eo], W[eo])
        for k, (Qs, R) in enumerate(
            zip(split_rows(inner, eo, n), split_rows(rows, eo, n), strict=True)
        ):
            out[k] += [Carrier(Q, Span(R[e : e + 1])) for e, Q in enumerate(Qs)]
    return out


def cos_pinches(items: Sequence[CosItem]) -> Owned:
    """Pinch points of :func:`cos_carriers` for (leg pose, unit axis, level) items.

    Returns the points, the separators' directions and the item of each.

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
    live = [i for i, (_, _, c) in enumerate(items) if c > 0]
    if not live:
        return no_owned()
    lps = [items[i][0] for i in live]
    starts, disp, eo = edge_rows(lps)
    a = np.array([items[i][1] for i in live], dtype=float)[eo]
    c = np.array([items[i][2] for i in live], dtype=float)[eo]
    u = np.array([lp.u for lp in lps])[eo]
    w = np.array([lp.w for lp in lps])[eo]
    item = np.asarray(live)[eo]
    length = np.sqrt(rowdot(disp, disp))  # 0 for a sub-normal edge
    keep = length > 0
    k = np.zeros(len(length))
    k[keep] = rowdot(disp[keep] / length[keep, None], a[keep])
    keep &= np.abs(k) < 1 - 1e-12
    starts, disp, a, c, u, w, item = (x[keep] for x in (starts, disp, a, c, u, w, item))
    dh = disp / np.sqrt(rowdot(disp, disp))[:, None]
    k = rowdot(dh, a)
    det = 1 - k * k
    alpha = (c - k * k / c) / det
    beta = (k / c - k * c) / det
    v = alpha[:, None] * a + beta[:, None] * dh
    gamma2 = 1 - rowdot(v, v)
    keep = gamma2 >= 0
    if not keep.any():
        return no_owned()
    starts, disp, a, c, u, w, dh, k, v, gamma2, item = (
        x[keep] for x in (starts, disp, a, c, u, w, dh, k, v, gamma2, item)
    )
    n = rowcross(a, dh)
    n /= np.sqrt(rowdot(n, n))[:, None]

    # Every (edge, end, sign): the end P, the direction X^, and S for the edge.
    def four(x: NDArray[Any]) -> NDArray[Any]:
        return np.concatenate([x, x, x, x])

    P = np.concatenate([starts, starts + disp, starts, starts + disp])
    sign = np.repeat([1.0, 1.0, -1.0, -1.0], len(k))[:, None]
    Xh = four(v) + sign * four(np.sqrt(gamma2)[:, None] * n)
    a4, u4, w4 = four(a), four(u), four(w)
    A = np.stack([-u4, w4, -Xh], axis=2)
    ok = np.abs(np.linalg.det(A)) > 1e-12
    if not ok.any():
        return no_owned()
    P, A, u4, w4, a4, c4 = P[ok], A[ok], u4[ok], w4[ok], a4[ok], four(c)[ok]
    item4 = four(item)[ok]
    x = np.linalg.solve(A, -P[:, :, None])[:, :2, 0]
    # The gradient of the end curve X^T (c^2 I - a a^T) X, X = M (R1, r1, 1):
    # 2 M[:, :2]^T (c^2 X - a (a.X)).
    X = P - x[:, :1] * u4 + x[:, 1:] * w4
    EX = c4[:, None] ** 2 * X - a4 * rowdot(a4, X)[:, None]
    grad = 2 * np.stack([-rowdot(u4, EX), rowdot(w4, EX)], axis=1)
    norm = np.hypot(grad[:, 0], grad[:, 1])
    good = norm > 0
    return x[good], grad[good] / norm[good, None], item4[good]


def cos_extremes(lp: LegPose, a: Array, R1: Array, r1: Array) -> tuple[Array, Any, Array, Any]:
    """Extremes of ``AB.a / |AB|`` over the piece at design points.

    Returns ``gmax, where_max, gmin, where_min``; *where* is lambda (N,) on a
    segment, the point of the box (N, 3) on a box.
    """
    return lp.piece.cos_extremes(lp.origin(R1, r1), a)


@dataclass(frozen=True, eq=False)
class _CosPlan:
    """A leg's edges and directions over the whole workspace, stacked once."""

    u: Array
    starts: Array  #: (E, 1, 1, 3) every edge of every piece (a segment is its own)
    disp: Array  #: (E, 1, 1, 3)
    w: Array  #: (E, 1, 1, 3) the platform direction on the edge's piece
    axis: Array  #: (E, k, 1, 3)
    #: the poses on pieces with an interior (a box) and their (k, 3) directions
    solids: tuple[tuple[LegPose, Array], ...]


def _cos_plan(problem: Problem, leg: int, axes: Callable[[Piece], Array]) -> _CosPlan:
    lps = leg_poses(problem, leg)
    A = [np.atleast_2d(axes(lp.piece)) for lp in lps]
    edges = [lp.piece.edge_arrays() for lp in lps]
    count = [len(e[0]) for e in edges]
    W = np.repeat(np.array([lp.w for lp in lps]), count, axis=0)
    return _CosPlan(
        u=lps[0].u,
        starts=np.concatenate([e[0] for e in edges])[:, None, None, :],
        disp=np.concatenate([e[1] for e in edges])[:, None, None, :],
        w=W[:, None, None, :],
        axis=np.repeat(np.array(A), count, axis=0)[:, :, None, :],
        solids=tuple((lp, a) for lp, a in zip(lps, A, strict=True) if lp.piece.solid),
    )


def workspace_cos_range(
    problem: Problem,
    leg: int,
    axes: Callable[[Piece], Array],
    R1: Array,
    r1: Array,
    key: object = None,
) -> tuple[Array, Array]:
    """Max and min of ``AB.a / |AB|`` over the whole workspace, per direction.

    ``axes(piece)`` gives the (k, 3) unit directions on that piece.  Every
    edge of every piece and every direction go in one vectorised call (the
    hot path of face classification); inside a box's faces ``g`` is critical
    only where ``P - A'`` is parallel to ``+-a``, which the ray tests add.
    With a ``key`` (the same axes each time), the stacked edges are kept
    in the problem's workspace (``Workspace.memo``).  Returns ``gmax, gmin`` of shape (k, N).
    """
    if key is None:
        plan = _cos_plan(problem, leg, axes)
    else:
        plan = problem.workspace.memo(
            ("cosine.plan", leg, key), lambda: _cos_plan(problem, leg, axes)
        )
    edges, k = plan.starts.shape[0], plan.axis.shape[1]
    if edges * k * len(R1) <= _CHUNK:
        # Shapes (edge, direction, point, 3).
        X0 = plan.starts - (R1[:, None] * plan.u - r1[:, None] * plan.w)
        hi, lo = segment_cos_range(X0, plan.disp, plan.axis)
        gmax, gmin = hi.max(axis=0), lo.min(axis=0)
    else:
        # Many edges or points: blocks of at most _CHUNK (edge, direction, point)
        # triples, so memory does not grow with their product.
        gmax = np.full((k, len(R1)), -np.inf)
        gmin = np.full((k, len(R1)), np.inf)
        step_n = max(1, min(len(R1), _CHUNK // max(1, k)))
        step_e = max(1, _CHUNK // (k * step_n))
        for n0 in range(0, len(R1), step_n):
            n1 = n0 + step_n
            A = R1[n0:n1, None] * plan.u
            for e0 in range(0, edges, step_e):
                e1 = e0 + step_e
                X0 = plan.starts[e0:e1] - (A - r1[n0:n1, None] * plan.w[e0:e1])
                hi, lo = segment_cos_range(X0, plan.disp[e0:e1], plan.axis[e0:e1])
                gmax[:, n0:n1] = np.maximum(gmax[:, n0:n1], hi.max(axis=0))
                gmin[:, n0:n1] = np.minimum(gmin[:, n0:n1], lo.min(axis=0))
    for lp, a in plan.solids:
        Ap = lp.origin(R1, r1)
        for j in range(len(a)):
            met = lp.piece.cos_interior(Ap, a[j])
            if met is None:
                continue
            up, down = met
            gmax[j] = np.where(up, 1.0, gmax[j])
            gmin[j] = np.where(down, -1.0, gmin[j])
    return gmax, gmin
