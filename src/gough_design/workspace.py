"""The workspace as pieces the constraint kinds know how to bound: one model, both engines.

A segment is one piece; a box is one piece too, whose extremes come from its
12 edges and from the line/ray tests of :mod:`gough_design.kinematics`.  The
exact engine reads a piece's rotation and corners; the certified engine
(:mod:`gough_design.certify.models`) its ends or corners and its Euler angles
or their ranges.  Both name a pose the same way (:meth:`Piece.describe`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from .kinematics import box_edges
from .problem import Box, Problem, Segment

__all__ = ["SMALL", "Piece", "pieces", "register_pieces"]

#: Up to this many pieces the engines run on the whole workspace directly; above,
#: :mod:`gough_design.relevance` filters it (``check`` does not even import that
#: module for fewer: start-up, ``bench/bench_startup.py``).
SMALL = 40

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Piece:
    """One segment or box of the workspace, with its orientation.

    The Euler angles (``euler_seq``, ``euler_deg``, ``euler_range_deg``) are
    the file's; a piece built from arrays of rotations alone (a restricted
    problem's, :mod:`gough_design.relevance`) has ``euler_deg = None``: only
    its ``rotation`` is known, which is all the exact engine reads.
    """

    kind: str  #: "segment" or "box"
    number: int  #: counted from 1 within its kind, as in the file
    rotation: Array  #: the nominal orientation ``Rot`` (3, 3)
    start: Array  #: segment: OC at lambda = 0; box: min corner
    end: Array  #: segment: OC at lambda = 1; box: max corner
    name: str | None = None  #: the segment's name, if it has one
    velocity: Array | None = None  #: segment: its path velocity (speed along it), if any
    speed: float | None = None  #: segment: its speed, if it has one (0 too: no velocity then)
    euler_seq: str = "xyz"  #: the Euler sequence of the angles below
    euler_deg: Array | None = None  #: the nominal Euler angles (a range's middle)
    #: (3, 2) ``[lo, hi]`` of every Euler angle the piece spans, or None (a fixed orientation)
    euler_range_deg: Array | None = None
    #: segment: the angular part of its path twist, degrees per second (world frame), if any
    omega_deg_s: Array | None = None
    #: segment: ``"from"`` or ``"to"``, the end of a turning move whose orientation it has
    orientation: str | None = None

    @property
    def moves(self) -> bool:
        """Whether the segment has a path twist (a velocity, an angular velocity or both)."""
        return self.velocity is not None or self.omega_deg_s is not None

    @property
    def displacement(self) -> Array:
        return self.end - self.start

    def edge_arrays(self) -> tuple[Array, Array]:
        """Starts and displacements of the edges (the segment itself, or the box's 12).

        (e, 3) arrays, read-only.
        """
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
            if self.orientation is not None:
                record["orientation"] = self.orientation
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
        Piece(
            "segment",
            k,
            s.rotation,
            s.start,
            s.end,
            s.name,
            s.path_velocity,
            s.speed,
            s.euler_seq,
            s.euler_deg,
            s.euler_range_deg,
            s.omega_deg_s,
            s.orientation,
        )
        for k, s in enumerate(problem.segments, start=1)
        if isinstance(s, Segment)
    ]
    out += [
        Piece(
            "box",
            k,
            b.rotation,
            b.lo,
            b.hi,
            euler_seq=b.euler_seq,
            euler_deg=b.euler_deg,
            euler_range_deg=b.euler_range_deg,
        )
        for k, b in enumerate(problem.boxes, start=1)
        if isinstance(b, Box)
    ]
    return out
