"""Each leg in each piece of the workspace: the joint directions the kinds' curves use."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._types import Array
from ..workspace import LegPose

if TYPE_CHECKING:
    from ..problem import Problem

__all__ = ["LegPose", "as_points", "leg_poses"]


def leg_poses(problem: Problem, leg: int) -> tuple[LegPose, ...]:
    """The leg in every piece of the workspace it sees (``problem.workspace``)."""
    return problem.workspace.leg_poses(leg)


def as_points(R1: Array | float, r1: Array | float) -> tuple[Array, Array]:
    """Design coordinates as two float arrays of the same shape (N,)."""
    R1a, r1a = np.broadcast_arrays(
        np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(np.asarray(r1, float))
    )
    return R1a, r1a
