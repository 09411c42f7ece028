"""What every constraint kind provides, and the pieces they share.

A kind is a module with three functions, registered in :data:`KINDS`:

``carriers(constraint, problem, leg) -> list of 3x3 conics``
    Curves of the design plane that contain the boundary of the kind's
    correct region for that leg over the whole workspace.  Extra curves are
    harmless (they only split faces); a missing one is a bug.
``feasible(constraint, problem, leg, R1, r1) -> bool array``
    The exact pointwise verdict at design points (closed-form worst case).
``report(constraint, problem, R1, r1) -> dict``
    The contract's ``check`` record at one design, ``R1[leg]``, ``r1[leg]``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..conics import quadratic_form
from ..kinematics import (
    box_cos_extremes,
    box_length_extremes,
    cross_matrix,
    leg_matrix,
    segment_cos_extremes,
    segment_length_extremes,
)
from ..problem import Problem
from ..workspace import Piece, pieces

__all__ = [
    "LegPose",
    "cos_carriers",
    "length_carriers",
    "leg_poses",
    "linear_conic",
]

Array = NDArray[np.float64]

E3 = np.array([0.0, 0.0, 1.0])


def linear_conic(alpha: float, beta: float, gamma: float) -> Array:
    """The line ``alpha R1 + beta r1 + gamma = 0`` as a conic.

    Examples
    --------
    >>> import numpy as np
    >>> Q = linear_conic(1.0, -1.0, 0.5)
    >>> float(np.array([2.0, 1.0, 1.0]) @ Q @ np.array([2.0, 1.0, 1.0]))
    1.5
    """
    Q = np.zeros((3, 3))
    Q[0, 2] = Q[2, 0] = alpha / 2
    Q[1, 2] = Q[2, 1] = beta / 2
    Q[2, 2] = gamma
    return Q


@dataclass(frozen=True, eq=False)
class LegPose:
    """One leg in one piece of the workspace: its joint directions there."""

    leg: int  #: counted from 0
    piece: Piece
    u: Array  #: base joint direction
    w: Array  #: platform joint direction turned by the piece's rotation

    def origin(self, R1: Array, r1: Array) -> Array:
        """``A' = R1 u - r1 w``: the leg vector is ``OC - A'``. Shape (N, 3)."""
        return np.asarray(R1, float)[:, None] * self.u - np.asarray(r1, float)[:, None] * self.w


def leg_poses(problem: Problem, leg: int) -> Iterator[LegPose]:
    """The leg in every piece of the workspace."""
    u = problem.robot.base_dirs[leg]
    v = problem.robot.platform_dirs[leg]
    for piece in pieces(problem):
        yield LegPose(leg, piece, u, piece.rotation @ v)


def cos_carriers(lp: LegPose, a: Array, c: float) -> list[Array]:
    """Curves bounding ``|AB.a| / |AB| <= c`` (a unit, 0 <= c < 1) on a piece.

    On a segment: ``c^2 |X|^2 - (X.a)^2 = 0`` at both ends, and at the
    interior critical point ``(1 - c^2)|N|^2 - (N.a)^2 = 0`` with
    ``N = X0 x d``.  A box adds, for each edge, the designs whose line
    through A along ``a`` touches that edge, and the face planes (where the
    ray's origin enters the box).
    """
    out: list[Array] = []
    end_form = c * c * np.eye(3) - np.outer(a, a)
    mid_form = (1 - c * c) * np.eye(3) - np.outer(a, a)
    for P0, d in lp.piece.edges():
        for P in (P0, P0 + d):
            M = leg_matrix(lp.u, lp.w, P)
            if c == 0:
                ell = M.T @ a  # AB.a = 0 is a line
                out.append(linear_conic(*ell))
            else:
                out.append(quadratic_form(M, end_form))
        if np.any(d):
            B = -cross_matrix(d) @ leg_matrix(lp.u, lp.w, P0)
            out.append(quadratic_form(B, mid_form))
    if lp.piece.kind == "box":
        out += _box_lines(lp, a)
    return out


def _box_lines(lp: LegPose, a: Array) -> list[Array]:
    out = []
    for c0, e in lp.piece.edges():
        n = np.cross(a, e)
        if np.any(n):
            # n . (A' - c0) = 0 with A' = R1 u - r1 w
            out.append(linear_conic(n @ lp.u, -(n @ lp.w), -(n @ c0)))
    out += _face_lines(lp, 0.0)
    return out


def _face_lines(lp: LegPose, offset: float) -> list[Array]:
    """Designs with ``A'`` on a face plane of the box moved out by ``offset``."""
    out = []
    for j in range(3):
        if lp.u[j] == 0 and lp.w[j] == 0:
            continue
        for value in (lp.piece.start[j] - offset, lp.piece.end[j] + offset):
            out.append(linear_conic(lp.u[j], -lp.w[j], -value))
    return out


def length_carriers(lp: LegPose, length: float, *, minimum: bool) -> list[Array]:
    """Curves bounding ``|AB| = length`` on a piece.

    Ends (corners of a box) always; for a minimum also each edge's foot-point
    conic ``|X0 x d|^2 = length^2 |d|^2`` and, for a box, the face planes
    moved out by ``length``.
    """
    out: list[Array] = []
    L2 = length * length * np.outer(E3, E3)
    for P in lp.piece.corners():
        out.append(quadratic_form(leg_matrix(lp.u, lp.w, P), np.eye(3)) - L2)
    if minimum:
        for P0, d in lp.piece.edges():
            if np.any(d):
                B = -cross_matrix(d) @ leg_matrix(lp.u, lp.w, P0)
                out.append(quadratic_form(B, np.eye(3)) - (d @ d) * L2)
        if lp.piece.kind == "box":
            out += _face_lines(lp, length)
    return out


def cos_extremes(lp: LegPose, a: Array, R1: Array, r1: Array) -> tuple[Array, Any, Array, Any]:
    """Extremes of ``AB.a / |AB|`` over the piece at design points.

    Returns ``gmax, where_max, gmin, where_min``; *where* is lambda (N,) on a
    segment, the point of the box (N, 3) on a box.
    """
    Ap = lp.origin(R1, r1)
    if lp.piece.kind == "segment":
        return segment_cos_extremes(lp.piece.start - Ap, lp.piece.displacement, a)
    return box_cos_extremes(Ap, lp.piece.start, lp.piece.end, a)


def length_extremes(lp: LegPose, R1: Array, r1: Array) -> tuple[Array, Any, Array, Any]:
    """``lmin, where_min, lmax, where_max`` of ``|AB|`` over the piece."""
    Ap = lp.origin(R1, r1)
    if lp.piece.kind == "segment":
        return segment_length_extremes(lp.piece.start - Ap, lp.piece.displacement)
    return box_length_extremes(Ap, lp.piece.start, lp.piece.end)


def as_points(R1: Array | float, r1: Array | float) -> tuple[Array, Array]:
    """Design coordinates as two float arrays of the same shape (N,)."""
    R1a, r1a = np.broadcast_arrays(
        np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(np.asarray(r1, float))
    )
    return R1a, r1a


def kind_of(constraint: object) -> ModuleType:
    """The module implementing a constraint's kind."""
    from . import KINDS

    return KINDS[type(constraint)]
