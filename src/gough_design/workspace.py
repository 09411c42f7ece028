"""The workspace as pieces the constraint kinds know how to bound.

A segment is one piece; a box is one piece too, whose extremes come from its
12 edges and from the line/ray tests of :mod:`gough_design.kinematics`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .kinematics import box_edges
from .problem import Box, Problem, Segment

__all__ = ["Piece", "pieces"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Piece:
    """One segment or box of the workspace, with its orientation."""

    kind: str  #: "segment" or "box"
    number: int  #: counted from 1 within its kind, as in the file
    rotation: Array
    start: Array  #: segment: OC at lambda = 0; box: min corner
    end: Array  #: segment: OC at lambda = 1; box: max corner

    @property
    def displacement(self) -> Array:
        return self.end - self.start

    def edges(self) -> Iterator[tuple[Array, Array]]:
        """(start, displacement) of each edge: the segment itself, or the box's 12."""
        if self.kind == "segment":
            yield self.start, self.displacement
            return
        yield from zip(*box_edges(self.start, self.end), strict=True)

    def edge_arrays(self) -> tuple[Array, Array]:
        """Starts and displacements of :meth:`edges`, as (e, 3) arrays."""
        if self.kind == "segment":
            return self.start[None, :], self.displacement[None, :]
        return box_edges(self.start, self.end)

    def corners(self) -> Array:
        """End points of a segment, or the 8 corners of a box."""
        if self.kind == "segment":
            return np.stack([self.start, self.end])
        return np.where(((np.arange(8)[:, None] >> np.arange(3)) & 1) == 1, self.end, self.start)

    def describe(self, where: Array | float) -> dict[str, object]:
        """The contract's pose record: segment number and lambda, or box and point."""
        if self.kind == "segment":
            return {"segment": self.number, "lambda": float(where)}
        return {"box": self.number, "point": [float(v) for v in np.ravel(where)]}


def pieces(problem: Problem) -> list[Piece]:
    """Every piece of the workspace, segments first, in file order."""
    out = [
        Piece("segment", k, s.rotation, s.start, s.end)
        for k, s in enumerate(problem.segments, start=1)
        if isinstance(s, Segment)
    ]
    out += [
        Piece("box", k, b.rotation, b.lo, b.hi)
        for k, b in enumerate(problem.boxes, start=1)
        if isinstance(b, Box)
    ]
    return out
