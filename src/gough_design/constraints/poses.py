"""Each leg in each piece of the workspace: the joint directions the kinds' curves use."""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .._types import Array, Ints
from ..workspace import LegPose, SegmentPiece

if TYPE_CHECKING:
    from ..problem import Problem

__all__ = ["CHUNK", "LegPose", "SegmentArrays", "as_points", "leg_poses", "segment_arrays"]


def leg_poses(problem: Problem, leg: int) -> tuple[LegPose, ...]:
    """The leg in every piece of the workspace it sees (``problem.workspace``)."""
    return problem.workspace.leg_poses(leg)


#: Pieces x designs one batched call over a leg's segments holds at most (the memory bound).
CHUNK = 1 << 14


class SegmentArrays(NamedTuple):
    """A leg's segments as arrays, in the order of :func:`leg_poses`."""

    position: Ints  #: (n,) each segment's position in ``leg_poses(problem, leg)``
    start: Array  #: (n, 3)
    displacement: Array  #: (n, 3)
    w: Array  #: (n, 3) the platform joint direction turned by the segment's rotation

    def chunks(self, designs: int) -> Iterator[slice]:
        """Slices of segments whose pieces x designs stay within :data:`CHUNK`."""
        step = max(1, CHUNK // max(1, designs))
        for k in range(0, len(self.position), step):
            yield slice(k, k + step)


def segment_arrays(problem: Problem, leg: int) -> SegmentArrays:
    """The segments among the leg's poses as arrays (kept in ``problem.workspace``'s memo)."""

    def build() -> SegmentArrays:
        poses = leg_poses(problem, leg)
        position = [k for k, lp in enumerate(poses) if isinstance(lp.piece, SegmentPiece)]
        if not position:
            empty = np.zeros((0, 3))
            return SegmentArrays(np.zeros(0, np.int64), empty, empty, empty)
        seg = [poses[k] for k in position]
        return SegmentArrays(
            np.array(position, np.int64),
            np.array([lp.piece.start for lp in seg]),
            np.array([lp.piece.displacement for lp in seg]),
            np.array([lp.w for lp in seg]),
        )

    return problem.workspace.memo(("segment arrays", leg), build)


def as_points(R1: Array | float, r1: Array | float) -> tuple[Array, Array]:
    """Design coordinates as two float arrays of the same shape (N,)."""
    R1a, r1a = np.broadcast_arrays(
        np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(np.asarray(r1, float))
    )
    return R1a, r1a
