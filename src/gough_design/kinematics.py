"""Leg vectors and their extremes over a segment or a box, in closed form.

For a design point ``x = (R1, r1, 1)`` and a pose (``OC = P``, rotation ``Rot``)
the leg vector is linear in ``x``::

    AB = P + r1 w - R1 u = M x,   M = [-u | w | P],   w = Rot v.

Two functions of ``AB`` carry every constraint of the contract:

* ``g = AB . a / |AB|`` for a unit direction ``a``: the leg speed for the
  platform velocity ``|V| a``, the cosine of a joint angle for the axis ``a``;
* ``|AB|``, the leg length.

On a segment ``AB(lambda) = X0 + lambda d`` (derivation in docs/derivation.md):

* ``dg/dlambda`` has the sign of ``c0 + c1 lambda``: one critical point at
  most; its value is ``+-|a_P|``, the norm of the projection of ``a`` onto
  the plane of the leg's line, i.e. ``|a x n|`` with ``n = X0 x d / |X0 x d|``;
* ``|AB|^2`` is convex: the maximum is at an end, the minimum at an end or at
  the foot of the perpendicular, where ``|AB| = |X0 x d| / |d|``.

On a box (C anywhere in it): with ``A' = R1 u - r1 w`` the leg vector is
``P - A'`` for ``P`` in the box.  ``g`` has no critical point inside the box
or a face except where ``AB`` is parallel to ``+-a``, i.e. where the line
through A along ``a`` meets the translated box; elsewhere the extremes are on
the 12 edges.  The length extremes are the distance from ``A'`` to the box and
the largest distance to a corner.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._types import Array

__all__ = [
    "box_cos_extremes",
    "box_edges",
    "box_length_extremes",
    "leg_matrix",
    "ray_meets_box",
    "rays_meet_box",
    "segment_cos_extremes",
    "segment_cos_candidates",
    "segment_cos_range",
    "segment_length_extremes",
]


def leg_matrix(u: Array, w: Array, P: Array) -> Array:
    """``M`` with ``AB = M @ (R1, r1, 1)``.

    Examples
    --------
    >>> import numpy as np
    >>> M = leg_matrix(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 2.0]))
    >>> M @ [0.5, 0.25, 1.0]   # AB = P + r1 w - R1 u
    array([-0.5 ,  0.25,  2.  ])
    """
    return np.column_stack([-np.asarray(u, float), np.asarray(w, float), np.asarray(P, float)])


def _dot(a: Array, b: Array) -> Array:
    out: Array = np.einsum("...i,...i->...", a, b)
    return out


def _critical(X0: Array, d: Array, a: Array) -> tuple[Array, NDArray[np.bool_], Array]:
    """The critical lambda of ``g`` on the segment's line, whether in (0, 1), and g there.

    ``g'(lambda) |X|^3 = c0 + c1 lambda`` (docs/derivation.md), solved about
    the point of the line closest to the origin, ``Xc = X0 + lc d`` with
    ``lc = -X0.d / d.d``: with ``t = lambda - lc``, ``p = Xc.a`` and
    ``r2 = |Xc|^2`` (``Xc`` is orthogonal to ``d``), ``t* = (d.a) r2 / (p d.d)``
    and ``g = (p + t* d.a) / sqrt(r2 + t*^2 d.d)``.  Where the leg nearly
    vanishes (``|Xc|`` far below ``|X0|``) ``c0`` and ``c1`` cancel to
    round-off, and so did the critical point; these have no cancellation
    beyond that of ``Xc`` itself, the input's own precision.
    """
    dd, da = _dot(d, d), _dot(d, a)
    # t may be infinite (p * dd tiny or zero): `inside` keeps finite ones only.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lc = np.where(dd > 0, -_dot(X0, d) / dd, 0.0)
        Xc = X0 + lc[..., None] * d
        # Once more: Xc orthogonal to d to the last bits, not to eps |X0|.
        more = np.where(dd > 0, -_dot(Xc, d) / dd, 0.0)
        lc, Xc = lc + more, Xc + more[..., None] * d
        p, r2 = _dot(Xc, a), _dot(Xc, Xc)
        t = da * r2 / (p * dd)
        lam = lc + t
        inside = np.isfinite(lam) & (lam > 0) & (lam < 1)
        # Only where the point is on the segment (|t d| is then at most about |X0|):
        # elsewhere t may be near the largest float, and t * t overflow.
        ti = np.where(inside, t, 0.0)
        xs = r2 + ti * (ti * dd)
        ok = inside & (xs > 0)
        gs = np.where(ok, (p + ti * da) / np.sqrt(np.where(ok, xs, 1.0)), 0.0)
    return np.where(inside, lam, -1.0), ok, np.clip(gs, -1.0, 1.0)


def segment_cos_extremes(X0: Array, d: Array, a: Array) -> tuple[Array, Array, Array, Array]:
    """Extremes of ``g(lambda) = X(lambda).a / |X(lambda)|`` for lambda in [0, 1].

    Parameters
    ----------
    X0 : (..., 3) leg vectors at lambda = 0
    d : (3,) or (..., 3) displacement of the segment
    a : (3,) unit direction

    Returns
    -------
    gmax, lam_max, gmin, lam_min : arrays of shape ``X0.shape[:-1]``

    Examples
    --------
    The leg turns from along x to along y: ``g`` for a = x goes from 1 to 0.

    >>> import numpy as np
    >>> X0 = np.array([[1.0, 0, 0]]); d = np.array([-1.0, 1, 0])
    >>> [float(v[0]) for v in segment_cos_extremes(X0, d, np.array([1.0, 0, 0]))]
    [1.0, 0.0, 0.0, 1.0]
    """
    X0 = np.asarray(X0, float)
    d = np.broadcast_to(np.asarray(d, float), X0.shape)
    X1 = X0 + d
    n0 = np.sqrt(_dot(X0, X0))
    n1 = np.sqrt(_dot(X1, X1))
    with np.errstate(divide="ignore", invalid="ignore"):
        g0 = np.where(n0 > 0, _dot(X0, a) / n0, 0.0)
        g1 = np.where(n1 > 0, _dot(X1, a) / n1, 0.0)
        lam, inside, gs = _critical(X0, d, a)
        gs = np.where(inside, gs, g0)
    candidates = np.stack([g0, g1, gs], axis=-1)
    lams = np.stack([np.zeros_like(g0), np.ones_like(g0), np.where(inside, lam, 0.0)], axis=-1)
    imax = np.argmax(candidates, axis=-1)[..., None]
    imin = np.argmin(candidates, axis=-1)[..., None]
    take = np.take_along_axis
    return (
        take(candidates, imax, -1)[..., 0],
        take(lams, imax, -1)[..., 0],
        take(candidates, imin, -1)[..., 0],
        take(lams, imin, -1)[..., 0],
    )


def segment_cos_candidates(
    x0a: Array, x0x0: Array, x0d: Array, da: Array, dd: Array, x1x1: Array
) -> tuple[Array, Array, Array]:
    """``g(lambda) = X(lambda).a / |X(lambda)|`` at a segment's ends and its critical point.

    ``X(lambda) = X0 + lambda d`` on [0, 1]; the arguments are the dot products
    ``X0.a``, ``X0.X0``, ``X0.d``, ``d.a``, ``d.d`` and ``|X0 + d|^2``.  The
    critical point solves ``c0 + lambda c1 = 0`` (``c0 = d.a X0.X0 - X0.a X0.d``,
    ``c1 = d.a X0.d - X0.a d.d``); where it is not inside (0, 1), ``g(0)`` stands
    for it.  The cosine closed form of :func:`segment_cos_range` and of the
    region's filter (``relevance``), one array per coordinate there.  Returns
    ``(g(0), g(1), g at the critical point)``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        g0 = np.where(x0x0 > 0, x0a / np.sqrt(x0x0), 0.0)
        g1 = np.where(x1x1 > 0, (x0a + da) / np.sqrt(x1x1), 0.0)
        c0 = da * x0x0 - x0a * x0d
        c1 = da * x0d - x0a * dd
        lam = np.where(c1 != 0, -c0 / c1, -1.0)
        inside = (lam > 0) & (lam < 1)
        lam = np.where(inside, lam, 0.0)
        xsxs = x0x0 + lam * (2 * x0d + lam * dd)
        gs = np.where(inside & (xsxs > 0), (x0a + lam * da) / np.sqrt(xsxs), g0)
    return g0, g1, gs


def segment_cos_range(X0: Array, d: Array, a: Array) -> tuple[Array, Array]:
    """Max and min of ``g(lambda)`` on [0, 1], as :func:`segment_cos_extremes`, without where.

    The hot path of face classification: everything comes from five dot
    products, since ``X(lambda) = X0 + lambda d``.

    Examples
    --------
    >>> import numpy as np
    >>> X0 = np.array([[1.0, 0, 0]]); d = np.array([-1.0, 1, 0])
    >>> [float(v[0]) for v in segment_cos_range(X0, d, np.array([1.0, 0, 0]))]
    [1.0, 0.0]
    """
    x0a = _dot(X0, a)
    x0d = _dot(X0, d)
    x0x0 = _dot(X0, X0)
    da = _dot(d, a)
    dd = _dot(d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        x1x1 = x0x0 + 2 * x0d + dd
    g0, g1, gs = segment_cos_candidates(x0a, x0x0, x0d, da, dd, x1x1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Where the line passes close to the origin c0 and c1 cancel: those
        # (few) take the closed form about the closest point (_critical).
        near = (dd > 0) & (x0x0 * dd - x0d * x0d <= 1e-6 * x0x0 * dd)
    if near.any():
        near = np.broadcast_to(near, np.broadcast_shapes(near.shape, gs.shape))
        shape = near.shape + (3,)
        X0n = np.broadcast_to(X0, shape)[near]
        _, ok, gn = _critical(X0n, np.broadcast_to(d, shape)[near], np.broadcast_to(a, shape)[near])
        gs = np.array(np.broadcast_to(gs, near.shape))
        gs[near] = np.where(ok, gn, np.broadcast_to(g0, near.shape)[near])
    return np.maximum(np.maximum(g0, g1), gs), np.minimum(np.minimum(g0, g1), gs)


def segment_length_extremes(X0: Array, d: Array) -> tuple[Array, Array, Array, Array]:
    """Extremes of ``|X0 + lambda d|`` over lambda in [0, 1].

    Returns
    -------
    lmin, lam_min, lmax, lam_max

    Examples
    --------
    >>> import numpy as np
    >>> X0 = np.array([[-1.0, 1, 0]]); d = np.array([2.0, 0, 0])
    >>> [float(v[0]) for v in segment_length_extremes(X0, d)]
    [1.0, 0.5, 1.4142135623730951, 0.0]
    """
    X0 = np.asarray(X0, float)
    d = np.broadcast_to(np.asarray(d, float), X0.shape)
    dd = _dot(d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        foot = np.clip(np.where(dd > 0, -_dot(X0, d) / dd, 0.0), 0.0, 1.0)
    Xf = X0 + foot[..., None] * d
    lmin = np.sqrt(_dot(Xf, Xf))
    n0 = np.sqrt(_dot(X0, X0))
    X1 = X0 + d
    n1 = np.sqrt(_dot(X1, X1))
    lmax = np.maximum(n0, n1)
    lam_max = np.where(n1 > n0, 1.0, 0.0)
    return lmin, foot, lmax, lam_max


def ray_meets_box(
    origin: Array, a: Array, lo: Array, hi: Array, *, both_ways: bool
) -> NDArray[np.bool_]:
    """Does the ray ``origin + t a`` (t >= 0, or any t) meet the closed box?

    Slab test, vectorised over origins ``(..., 3)``.

    Examples
    --------
    >>> import numpy as np
    >>> o = np.array([[0.0, 0, -2], [3.0, 0, -2]])
    >>> ray_meets_box(o, np.array([0, 0, 1.0]), -np.ones(3), np.ones(3), both_ways=False)
    array([ True, False])
    """
    forward, backward = rays_meet_box(origin, a, lo, hi)
    return forward | backward if both_ways else forward


def rays_meet_box(
    origin: Array, a: Array, lo: Array, hi: Array
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Do the rays ``origin + t a`` and ``origin - t a`` (t >= 0) meet the closed box?

    One slab pass for both: the line meets the box for t in [tlo, thi]; the
    forward ray where that interval reaches t >= 0, the backward one where
    it reaches t <= 0 (the same, bit for bit, as the forward ray along
    ``-a``: negating t is exact).

    Examples
    --------
    >>> import numpy as np
    >>> o = np.array([[0.0, 0, -2], [0.0, 0, 2], [3.0, 0, 0]])
    >>> fwd, back = rays_meet_box(o, np.array([0, 0, 1.0]), -np.ones(3), np.ones(3))
    >>> fwd.tolist(), back.tolist()
    ([True, False, False], [False, True, False])
    """
    origin = np.asarray(origin, float)
    tlo = np.full(origin.shape[:-1], -np.inf)
    thi = np.full(origin.shape[:-1], np.inf)
    ok = np.ones(origin.shape[:-1], bool)
    for j in range(3):
        if a[j] == 0:
            ok &= (origin[..., j] >= lo[j]) & (origin[..., j] <= hi[j])
            continue
        with np.errstate(over="ignore"):
            t1 = (lo[j] - origin[..., j]) / a[j]
            t2 = (hi[j] - origin[..., j]) / a[j]
        tlo = np.maximum(tlo, np.minimum(t1, t2))
        thi = np.minimum(thi, np.maximum(t1, t2))
    ok &= tlo <= thi
    return np.asarray(ok & (thi >= 0), dtype=bool), np.asarray(ok & (tlo <= 0), dtype=bool)


def box_cos_extremes(
    Ap: Array, lo: Array, hi: Array, a: Array
) -> tuple[Array, Array, Array, Array]:
    """Extremes of ``g = (P - A').a / |P - A'|`` for P in the box [lo, hi].

    Returns
    -------
    gmax, P_max, gmin, P_min
        values (...,) and the points of the box (..., 3) where they occur.

    Examples
    --------
    A' under the box looks at it along +z: g reaches 1; its minimum is at the
    corners of the near face, ``0.5 / sqrt(0.75)``.

    >>> import numpy as np
    >>> gmax, pmax, gmin, pmin = box_cos_extremes(
    ...     np.array([[0.0, 0, -1]]), -np.ones(3) / 2, np.ones(3) / 2, np.array([0, 0, 1.0]))
    >>> float(gmax[0]), round(float(gmin[0]), 6)
    (1.0, 0.57735)
    """
    Ap = np.asarray(Ap, float)
    starts, disp = box_edges(lo, hi)
    # All 12 edges at once: X0 has shape (12, ..., 3).
    X0 = starts.reshape((12,) + (1,) * (Ap.ndim - 1) + (3,)) - Ap
    D = np.broadcast_to(disp.reshape((12,) + (1,) * (Ap.ndim - 1) + (3,)), X0.shape)
    gx, lx, gn, ln = segment_cos_extremes(X0, D, a)
    kmax = np.argmax(gx, axis=0)
    kmin = np.argmin(gn, axis=0)
    best_max = np.take_along_axis(gx, kmax[None], 0)[0]
    best_min = np.take_along_axis(gn, kmin[None], 0)[0]
    pmax = starts[kmax] + np.take_along_axis(lx, kmax[None], 0)[0][..., None] * disp[kmax]
    pmin = starts[kmin] + np.take_along_axis(ln, kmin[None], 0)[0][..., None] * disp[kmin]
    # Inside a face g is critical only where P - A' is parallel to +-a.
    hit_plus, hit_minus = rays_meet_box(Ap, a, lo, hi)
    best_max = np.where(hit_plus, 1.0, best_max)
    best_min = np.where(hit_minus, -1.0, best_min)
    pmax = np.where(hit_plus[..., None], _ray_point(Ap, a, lo, hi), pmax)
    pmin = np.where(hit_minus[..., None], _ray_point(Ap, -a, lo, hi), pmin)
    return best_max, pmax, best_min, pmin


def _ray_point(origin: Array, a: Array, lo: Array, hi: Array) -> Array:
    """A point where the ray meets the box (the entry point), where it does."""
    tlo = np.zeros(origin.shape[:-1])
    for j in range(3):
        if a[j] != 0:
            with np.errstate(over="ignore"):
                t1 = (lo[j] - origin[..., j]) / a[j]
                t2 = (hi[j] - origin[..., j]) / a[j]
            tlo = np.maximum(tlo, np.minimum(t1, t2))
    with np.errstate(invalid="ignore", over="ignore"):
        point = origin + np.where(np.isfinite(tlo), tlo, 0.0)[..., None] * a
    return np.clip(point, lo, hi)


def box_edges(lo: Array, hi: Array) -> tuple[Array, Array]:
    """Start points and displacements of a box's 12 edges, (12, 3) each.

    Examples
    --------
    >>> import numpy as np
    >>> starts, disp = box_edges(np.zeros(3), np.array([1.0, 2.0, 3.0]))
    >>> sorted(set(np.linalg.norm(disp, axis=1).round(6).tolist()))
    [1.0, 2.0, 3.0]
    """
    corners = np.where(((np.arange(8)[:, None] >> np.arange(3)) & 1) == 1, hi, lo)
    pairs = [(k, k | (1 << j)) for j in range(3) for k in range(8) if not k & (1 << j)]
    starts = np.array([corners[i] for i, _ in pairs])
    ends = np.array([corners[k] for _, k in pairs])
    return starts, ends - starts


def box_length_extremes(Ap: Array, lo: Array, hi: Array) -> tuple[Array, Array, Array, Array]:
    """Extremes of ``|P - A'|`` for P in the box: distance and farthest corner.

    Returns
    -------
    lmin, P_min, lmax, P_max

    Examples
    --------
    >>> import numpy as np
    >>> lmin, _, lmax, _ = box_length_extremes(np.array([[0.0, 0, 3]]), -np.ones(3), np.ones(3))
    >>> float(lmin[0]), round(float(lmax[0]), 6)
    (2.0, 4.242641)
    """
    Ap = np.asarray(Ap, float)
    near = np.clip(Ap, lo, hi)
    lmin = np.sqrt(_dot(near - Ap, near - Ap))
    far = np.where(np.abs(Ap - lo) > np.abs(Ap - hi), lo, hi)
    lmax = np.sqrt(_dot(far - Ap, far - Ap))
    return lmin, near, lmax, far


def point_velocity(vel: Array, turn: Array, r1: Array | float) -> tuple[Array, Array]:
    """The velocity of B, ``v + r1 (omega x w)``, as unit directions and norms (0: none)."""
    Vp = vel + np.asarray(r1, float)[..., None] * turn
    sp = np.sqrt(np.einsum("...i,...i->...", Vp, Vp))
    safe = np.where(sp > 0, sp, 1.0)
    return Vp / safe[..., None], sp
