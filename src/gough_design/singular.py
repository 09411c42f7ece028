"""Designs whose Jacobian loses rank: ``tightest`` and ``choose`` never propose them.

The Jacobian of a pose has one row per leg, ``(n_i, (CB_i x n_i) / L)``
(:func:`~.features.inverse_jacobian_rows`; ``L`` the conditioning's
characteristic length, which changes no rank).  It *loses rank* when its rank
is below ``k = min(legs, 6)``: for six legs or more the platform is not fully
constrained (a singular pose); for fewer legs (``J`` has fewer rows than
columns) the legs' lines are dependent.

Two tests, both documented in docs/format.md:

*Structural.*  On a shared plane, ``r1 = 0`` puts every platform joint at C
and ``R1 = 0`` every base joint at O: every leg's line passes through one
point, and lines through a point span at most three dimensions, so ``J`` has
rank at most 3 at *every* pose (singular for four legs or more).  With ``R1 =
r1 = 0`` every leg is the same line (rank 1: singular for two legs or more).
These sets are lines in the plane, so designs arbitrarily close to them are
regular and the infimum of a bound over regular designs may be approached
but not attained there.  We keep a margin: a design within
:data:`SINGULAR_MARGIN` of the rectangle's diagonal of such a line (of the
point, for two or three legs) counts as singular.

*Certified (six legs).*  At a fixed orientation ``det J`` times the legs' lengths is a
polynomial of degree at most 6 in each pose coordinate: its Bernstein coefficients
prove it has no root on a piece (regular) or two values of opposite signs prove one
(singular); a piece neither is subdivided, and one still undecided at the floor counts
as singular (:func:`gough_design.rank.det_sign_test`, docs/derivation.md).  Between any poses, not
sampled.

*Numerical.*  At the sampled poses of the choose step
(:func:`~.features.sample_poses`), ``J`` loses rank where its k-th singular
value is at most :data:`RANK_RATIO` times the largest (a condition number
above ``1 / RANK_RATIO = 1e8``), or where it is not finite (a leg of length
0).  A singular pose between two samples shows as a large condition number
at the samples around it, not as a rank loss.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from ._types import Array
from .choose_settings import ChooseSettings
from .problem import Problem

__all__ = [
    "RANK_RATIO",
    "SINGULAR_MARGIN",
    "singular_band",
    "singular_at_poses",
    "structurally_singular",
    "det_singular",
]


#: ``J`` loses rank where ``sigma_k <= RANK_RATIO * sigma_1`` (condition number above 1e8).
RANK_RATIO = 1e-8
#: Designs this close (a share of the rectangle's diagonal) to a structural singular set are out.
SINGULAR_MARGIN = 1e-3

#: Largest number of design-pose pairs decomposed at once.
_CHUNK = 16384


def _margin(problem: Problem) -> float:
    return SINGULAR_MARGIN * problem.plane.diagonal


def singular_band(problem: Problem) -> BaseGeometry:
    """The designs of a shared plane within the margin of a structural singular set.

    Four legs or more: the strips ``|R1| < m`` and ``|r1| < m``; two or three
    legs: the square ``|R1|, |r1| < m``; one leg: nothing (a single row never
    loses rank).  Clipped to the rectangle; empty when they miss it.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> p = demo_problem()   # [0, 2] x [0, 2]: strips along R1 = 0 and r1 = 0
    >>> m = 1e-3 * p.plane.diagonal
    >>> bool(abs(singular_band(p).area - (4 * m - m * m)) < 1e-12)
    True
    """
    legs = problem.robot.legs
    x0, y0, x1, y1 = problem.plane.bounds
    m = _margin(problem)
    rect = shapely.box(x0, y0, x1, y1)
    big = 2 * problem.plane.diagonal + abs(x0) + abs(x1) + abs(y0) + abs(y1)
    if legs >= 4:
        band = shapely.union(shapely.box(-m, -big, m, big), shapely.box(-big, -m, big, m))
    elif legs >= 2:
        band = shapely.box(-m, -m, m, m)
    else:
        return shapely.Polygon()
    return shapely.intersection(rect, band)


def structurally_singular(problem: Problem, R1: Array, r1: Array) -> NDArray[np.bool_]:
    """Shared designs (N,) within the margin of a structural singular set (see the module).

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> structurally_singular(demo_problem(), np.array([0.0, 1.0, 1.0]), np.array([1.0, 0.0, 1.0]))
    array([ True,  True, False])
    """
    legs = problem.robot.legs
    m = _margin(problem)
    near_R = np.abs(np.asarray(R1, float)) < m
    near_r = np.abs(np.asarray(r1, float)) < m
    if legs >= 4:
        return np.asarray(near_R | near_r)
    if legs >= 2:
        return np.asarray(near_R & near_r)
    return np.zeros(near_R.shape, bool)


def singular_at_poses(
    problem: Problem,
    R1: Array,
    r1: Array,
    settings: ChooseSettings | None = None,
) -> NDArray[np.bool_]:
    """Per design (N,) whether ``J`` loses rank at one of the sampled poses (see the module).

    ``R1``, ``r1`` are (N,) shared or (N, legs) per-leg designs.  In chunks
    of at most ``_CHUNK`` design-pose pairs.

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> singular_at_poses(demo_problem(), np.array([1.5, 0.0, 0.0]), np.array([0.3, 0.3, 0.0]))
    array([False,  True,  True])
    """
    from .features import _scaling, inverse_jacobian_rows, per_leg_columns, sample_poses

    settings = settings or ChooseSettings()
    poses = sample_poses(problem, settings)
    R1m, r1m = per_leg_columns(problem, R1, r1)
    N, legs = R1m.shape
    k = min(legs, 6)
    out = np.zeros(N, bool)
    M = len(poses.P)
    rows = max(1, _CHUNK // max(1, M))
    for a in range(0, N, rows):
        sl = slice(a, min(N, a + rows))
        for b in range(0, M, _CHUNK):
            cols = slice(b, min(M, b + _CHUNK))
            J, _ = inverse_jacobian_rows(problem, R1m[sl], r1m[sl], poses.P[cols], poses.Rot[cols])
            Js = J * _scaling(settings, r1m[sl])[:, None, None, :]
            finite = np.all(np.isfinite(Js), axis=(-1, -2))
            Js = np.where(finite[..., None, None], Js, 0.0)
            # A screen: the k x k Gram matrix G has lambda_min / lambda_max >= det G /
            # trace(G)^k, so det G > 1e-14 trace^k proves sigma_k > 1e-8 sigma_1 (with
            # room for the determinant's rounding); only the others get an SVD.
            G = Js @ np.swapaxes(Js, -1, -2) if legs < 6 else np.swapaxes(Js, -1, -2) @ Js
            trace = np.trace(G, axis1=-2, axis2=-1)
            sure = finite & (np.linalg.det(G) > 1e-14 * trace**k)
            lost = ~finite
            doubt = np.flatnonzero(~sure.ravel() & finite.ravel())
            if len(doubt):
                S = np.linalg.svd(Js.reshape(-1, legs, 6)[doubt], compute_uv=False)
                flat = lost.ravel().copy()
                flat[doubt] = ~(S[:, k - 1] > RANK_RATIO * S[:, 0])
                lost = flat.reshape(lost.shape)
            out[sl] |= lost.any(axis=1)
    if legs == 6:
        out |= det_singular(problem, R1m, r1m)
    return out


def det_singular(problem: Problem, R1: Array, r1: Array) -> NDArray[np.bool_]:
    """Per six-legged design (N,): ``J`` loses rank at a pose of a fixed-orientation piece,
    or that cannot be excluded (:func:`gough_design.rank.det_sign_test`'s ``SINGULAR``
    or ``UNDECIDED``: conservative, never proposed).  False for a sliding robot (its
    rows are not these) and on pieces with orientation ranges (the sampled test's)."""
    from .rank import REGULAR, det_sign_test
    from .sliding_features import is_sliding

    R1a = np.asarray(R1, float)
    if problem.robot.legs != 6 or is_sliding(problem):
        return np.zeros(len(R1a), bool)
    verdict = det_sign_test(problem, R1a, np.asarray(r1, float))[0]
    out: NDArray[np.bool_] = verdict != REGULAR
    return out
