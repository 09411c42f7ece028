"""The workspace as pieces the constraint kinds know how to bound.

A segment is one piece; a box is one piece too, whose extremes come from its
12 edges and from the line/ray tests of :mod:`gough_design.kinematics`.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from .kinematics import box_edges
from .problem import Box, Problem, Segment

__all__ = ["Piece", "pieces", "register_pieces"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Piece:
    """One segment or box of the workspace, with its orientation."""

    kind: str  #: "segment" or "box"
    number: int  #: counted from 1 within its kind, as in the file
    rotation: Array
    start: Array  #: segment: OC at lambda = 0; box: min corner
    end: Array  #: segment: OC at lambda = 1; box: max corner
    name: str | None = None  #: the segment's name, if it has one
    velocity: Array | None = None  #: segment: its path velocity (speed along it), if any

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
        """Starts and displacements of :meth:`edges`, as (e, 3) arrays (read-only)."""
        return self._edge_arrays

    @cached_property
    def _edge_arrays(self) -> tuple[Array, Array]:
        if self.kind == "segment":
            starts, disp = self.start[None, :], self.displacement[None, :]
        else:
            starts, disp = box_edges(self.start, self.end)
        return _frozen(starts), _frozen(disp)

    @cached_property
    def proper_edges(self) -> tuple[Array, Array]:
        """:meth:`edge_arrays` without the edges of zero length (read-only)."""
        starts, disp = self._edge_arrays
        keep = np.any(disp != 0, axis=1)
        return _frozen(starts[keep]), _frozen(disp[keep])

    def corners(self) -> Array:
        """End points of a segment, or the 8 corners of a box (read-only)."""
        return self._corners

    @cached_property
    def _corners(self) -> Array:
        if self.kind == "segment":
            return _frozen(np.stack([self.start, self.end]))
        bits = ((np.arange(8)[:, None] >> np.arange(3)) & 1) == 1
        return _frozen(np.where(bits, self.end, self.start))

    def describe(self, where: Array | float) -> dict[str, object]:
        """The contract's pose record: segment number and lambda, or box and point."""
        if self.kind == "segment":
            record: dict[str, object] = {"segment": self.number, "lambda": float(where)}
            if self.name is not None:
                record["name"] = self.name
            return record
        return {"box": self.number, "point": [float(v) for v in np.ravel(where)]}


def _frozen(a: Array) -> Array:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


# A problem is immutable: its pieces are built once.
_PIECES: weakref.WeakKeyDictionary[Problem, tuple[Piece, ...]] = weakref.WeakKeyDictionary()


def pieces(problem: Problem) -> tuple[Piece, ...]:
    """Every piece of the workspace, segments first, in file order."""
    cached = _PIECES.get(problem)
    if cached is None:
        cached = _PIECES[problem] = tuple(_pieces(problem))
    return cached


def register_pieces(problem: Problem, given: tuple[Piece, ...]) -> None:
    """Use ``given`` as the problem's pieces (a restricted problem keeps the file's numbers)."""
    _PIECES[problem] = given


def _pieces(problem: Problem) -> list[Piece]:
    out = [
        Piece("segment", k, s.rotation, s.start, s.end, s.name, s.path_velocity)
        for k, s in enumerate(problem.segments, start=1)
        if isinstance(s, Segment)
    ]
    out += [
        Piece("box", k, b.rotation, b.lo, b.hi)
        for k, b in enumerate(problem.boxes, start=1)
        if isinstance(b, Box)
    ]
    return out
