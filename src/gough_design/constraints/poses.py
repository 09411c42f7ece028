"""Each leg in each piece of the workspace: the joint directions the kinds' curves use."""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..problem import Problem
from ..workspace import Piece, pieces, register_pieces

__all__ = ["LegPose", "as_points", "leg_poses", "register_poses"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LegPose:
    """One leg in one piece of the workspace: its joint directions there."""

    leg: int  #: counted from 0
    piece: Piece
    u: Array  #: base joint direction
    w: Array  #: platform joint direction turned by the piece's rotation

    def origin(self, R1: Array, r1: Array) -> Array:
        """``A' = R1 u - r1 w``: the leg vector is ``OC - A'``. Shape (N, 3)."""
        out: Array = (
            np.asarray(R1, float)[:, None] * self.u - np.asarray(r1, float)[:, None] * self.w
        )
        return out


# A problem is immutable: each leg's poses are built once.
_POSES: weakref.WeakKeyDictionary[Problem, dict[int, tuple[LegPose, ...]]] = (
    weakref.WeakKeyDictionary()
)


def leg_poses(problem: Problem, leg: int) -> tuple[LegPose, ...]:
    """The leg in every piece of the workspace."""
    legs = _POSES.setdefault(problem, {})
    if leg not in legs:
        u = problem.robot.base_dirs[leg]
        v = problem.robot.platform_dirs[leg]
        legs[leg] = tuple(LegPose(leg, piece, u, piece.rotation @ v) for piece in pieces(problem))
    return legs[leg]


def register_poses(
    problem: Problem, poses: dict[int, tuple[LegPose, ...]], pieces_: tuple[Piece, ...]
) -> None:
    """Give a problem's legs their poses (and the problem its pieces) instead of building them.

    For a problem restricted to a working set per leg (``relevance.restricted``):
    each leg sees only its own pieces, which keep their numbers in the file.
    """
    _POSES[problem] = dict(poses)
    register_pieces(problem, pieces_)


def as_points(R1: Array | float, r1: Array | float) -> tuple[Array, Array]:
    """Design coordinates as two float arrays of the same shape (N,)."""
    R1a, r1a = np.broadcast_arrays(
        np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(np.asarray(r1, float))
    )
    return R1a, r1a
