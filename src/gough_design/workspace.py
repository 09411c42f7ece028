"""The workspace as pieces the constraint kinds know how to bound: one model, both engines.

A segment is one piece; a box is one piece too, whose extremes come from its
12 edges and from the line/ray tests of :mod:`gough_design.kinematics`.  The
exact engine reads a piece's rotation and corners; the certified engine
(:mod:`gough_design.certify.models`) its ends or corners and its Euler angles
or their ranges.  Both name a pose the same way (:meth:`Piece.describe`).

A :class:`Workspace` is built once per problem (``Problem.workspace``) and
holds everything derived from the problem's segments and boxes: the pieces,
each leg in each piece (:class:`LegPose`), the pieces stacked as arrays
(:class:`StackedPieces`), and a memo of what the constraint kinds derive from
them (:meth:`Workspace.memo`).  A part of it is a new workspace
(:meth:`Workspace.subset`, :meth:`Workspace.part`) that a problem is put on
with ``Problem.on``; nothing is kept in a module.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar, cast

import numpy as np

from ._types import Array, Index, Mask
from .kinematics import (
    box_cos_extremes,
    box_edges,
    box_length_extremes,
    rays_meet_box,
    segment_cos_extremes,
    segment_length_extremes,
)
from .rotations import segment_rotations

if TYPE_CHECKING:
    from .problem import Box, Problem, Robot, Segment

__all__ = [
    "SMALL",
    "BoxPiece",
    "LegPose",
    "Piece",
    "SegmentPiece",
    "StackedPieces",
    "Workspace",
    "pieces",
]

#: Up to this many pieces the engines run on the whole workspace directly; above,
#: :mod:`gough_design.relevance` filters it (``check`` does not even import that
#: module for fewer: start-up, ``bench/bench_startup.py``).
SMALL = 40

T = TypeVar("T")

_MISSING = object()


@dataclass(frozen=True, eq=False)
class Piece:
    """One element of the workspace at its orientation: the protocol every element follows.

    A subclass is one kind of element (:class:`SegmentPiece`,
    :class:`BoxPiece`) with its closed forms: its edges and corners, the
    extremes over it of a leg's cosine with an axis and of a leg's length,
    what its interior adds to the cosine's, and how a pose in it is named
    (:meth:`describe`).  The engines ask a piece these, never its class.

    The Euler angles (``euler_seq``, ``euler_deg``, ``euler_range_deg``) are
    the file's; a piece built from arrays of rotations alone (a restricted
    problem's, :mod:`gough_design.relevance`) has ``euler_deg = None``: only
    its ``rotation`` is known, which is all the exact engine reads.
    """

    #: The element's name in answers and messages (``describe``'s key, "segment 3").
    kind: ClassVar[str]
    #: Whether a pose is a point of the piece's volume (three coordinates, a box)
    #: rather than a parameter along a line (one, ``lambda``, a segment).
    solid: ClassVar[bool]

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
        starts, disp = self._edges()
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
        return _frozen(self._corner_points())

    # --- what each element says of itself ---

    def _edges(self) -> tuple[Array, Array]:
        """(e, 3) starts and displacements of the straight edges bounding the piece."""
        raise NotImplementedError

    def _corner_points(self) -> Array:
        """(k, 3) the ends of its edges, each once."""
        raise NotImplementedError

    def describe(self, where: Array | float) -> dict[str, object]:
        """The contract's pose record of the pose ``where`` (a :meth:`where_of` value)."""
        raise NotImplementedError

    def where_of(self, x: Array) -> Array | float:
        """The pose within the piece from a certified variable vector ``(R1, r1, ...)``."""
        raise NotImplementedError

    def cos_extremes(self, Ap: Array, a: Array) -> tuple[Array, Any, Array, Any]:
        """``gmax, where_max, gmin, where_min`` of ``(P - A').a / |P - A'|`` over the piece.

        ``Ap`` (N, 3) are the points ``A'`` of N designs; *where* is a
        :meth:`describe` value per design.
        """
        raise NotImplementedError

    def length_extremes(self, Ap: Array) -> tuple[Array, Any, Array, Any]:
        """``lmin, where_min, lmax, where_max`` of ``|P - A'|`` over the piece."""
        raise NotImplementedError

    def cos_interior(self, Ap: Array, a: Array) -> tuple[Mask, Mask] | None:
        """Where the cosine reaches +1 and -1 inside the piece (not on an edge), or None.

        Two (N,) masks: the designs whose ray ``A' + t a`` (``-a``) meets the
        piece; None for a piece that is all edges.
        """
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class SegmentPiece(Piece):
    """A segment of the path: ``OC = start + lambda (end - start)``, lambda in [0, 1]."""

    kind: ClassVar[str] = "segment"
    solid: ClassVar[bool] = False

    def _edges(self) -> tuple[Array, Array]:
        return self.start[None, :], self.displacement[None, :]

    def _corner_points(self) -> Array:
        return np.stack([self.start, self.end])

    def describe(self, where: Array | float) -> dict[str, object]:
        record: dict[str, object] = {"segment": self.number, "lambda": float(where)}
        if self.name is not None:
            record["name"] = self.name
        if self.orientation is not None:
            record["orientation"] = self.orientation
        return record

    def where_of(self, x: Array) -> Array | float:
        return float(x[2])

    def cos_extremes(self, Ap: Array, a: Array) -> tuple[Array, Any, Array, Any]:
        return segment_cos_extremes(self.start - Ap, self.displacement, a)

    def length_extremes(self, Ap: Array) -> tuple[Array, Any, Array, Any]:
        return segment_length_extremes(self.start - Ap, self.displacement)

    def cos_interior(self, Ap: Array, a: Array) -> tuple[Mask, Mask] | None:
        return None


@dataclass(frozen=True, eq=False)
class BoxPiece(Piece):
    """An axis-aligned box of positions ``start <= OC <= end``: 12 edges, 6 faces."""

    kind: ClassVar[str] = "box"
    solid: ClassVar[bool] = True

    def _edges(self) -> tuple[Array, Array]:
        return box_edges(self.start, self.end)

    def _corner_points(self) -> Array:
        bits = ((np.arange(8)[:, None] >> np.arange(3)) & 1) == 1
        out: Array = np.where(bits, self.end, self.start)
        return out

    def describe(self, where: Array | float) -> dict[str, object]:
        return {"box": self.number, "point": [float(v) for v in np.ravel(where)]}

    def where_of(self, x: Array) -> Array | float:
        return x[2:5]

    def cos_extremes(self, Ap: Array, a: Array) -> tuple[Array, Any, Array, Any]:
        return box_cos_extremes(Ap, self.start, self.end, a)

    def length_extremes(self, Ap: Array) -> tuple[Array, Any, Array, Any]:
        return box_length_extremes(Ap, self.start, self.end)

    def cos_interior(self, Ap: Array, a: Array) -> tuple[Mask, Mask] | None:
        return rays_meet_box(Ap, a, self.start, self.end)


def _frozen(a: Array) -> Array:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def pieces(problem: Problem) -> tuple[Piece, ...]:
    """Every piece of the problem's workspace, segments first, in file order."""
    return problem.workspace.pieces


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


@dataclass(frozen=True, eq=False)
class StackedPieces:
    """Every piece of a workspace as arrays: segments first, then boxes.

    ``start``/``end`` are a segment's ends or a box's min and max corners;
    ``rotation`` the piece's orientation.
    """

    start: Array  #: (n, 3)
    end: Array  #: (n, 3)
    rotation: Array  #: (n, 3, 3)
    segments: int  #: the first ``segments`` pieces are segments
    scale: float  #: largest coordinate magnitude of any piece (for rounding margins)
    #: (n, 3) each segment's path velocity (zero: none, and every box), for ``along_path``
    velocity: Array | None = None
    names: tuple[str | None, ...] = ()  #: each segment's name
    #: (n, 3) each segment's path angular velocity, deg/s (zero: none), or None for none at all
    omega: Array | None = None
    orientations: tuple[str | None, ...] = ()  #: each segment's orientation end, if a turning move

    @property
    def count(self) -> int:
        return len(self.start)

    @cached_property
    def columns(self) -> Array:
        """(6, n): the starts' three coordinates, then the directions' (``end - start``)."""
        return np.ascontiguousarray(np.concatenate([self.start.T, (self.end - self.start).T]))

    def piece(self, i: int) -> Piece:
        """The piece ``i`` (numbered as in the file)."""
        if i < self.segments:
            vel = None
            if self.velocity is not None and self.velocity[i].any():
                vel = self.velocity[i].copy()
            name = self.names[i] if self.names else None
            omega = None
            if self.omega is not None and self.omega[i].any():
                omega = self.omega[i].copy()
            return SegmentPiece(
                i + 1,
                self.rotation[i],
                self.start[i],
                self.end[i],
                name,
                vel,
                omega_deg_s=omega,
                orientation=self.orientations[i] if self.orientations else None,
            )
        return BoxPiece(i - self.segments + 1, self.rotation[i], self.start[i], self.end[i])


@dataclass(frozen=True, eq=False)
class Workspace:
    """A problem's workspace, built once: pieces, each leg's poses, arrays, derived data.

    Immutable: what it derives (:attr:`pieces`, :meth:`leg_poses`,
    :attr:`stacked`, :meth:`memo`) is built at its first use and kept with
    the instance.  ``legs`` and ``given`` describe a subset
    (:meth:`subset`): each leg there sees only its own pieces, which keep
    their numbers in the file.
    """

    robot: Robot
    segments: tuple[Segment, ...]
    boxes: tuple[Box, ...]
    #: each leg's poses on a subset (a leg not in it sees every piece); None: the whole
    legs: Mapping[int, tuple[LegPose, ...]] | None = None
    #: the pieces of a subset (None: built from ``segments`` and ``boxes``)
    given: tuple[Piece, ...] | None = None
    _memo: dict[Hashable, Any] = field(default_factory=dict, init=False, repr=False)

    @classmethod
    def of(cls, problem: Problem) -> Workspace:
        """The workspace of ``problem``'s segments and boxes (use ``problem.workspace``)."""
        return cls(problem.robot, problem.segments, problem.boxes)

    @property
    def restricted(self) -> bool:
        """Whether each leg sees its own subset of the pieces (:meth:`subset`)."""
        return self.legs is not None

    @cached_property
    def pieces(self) -> tuple[Piece, ...]:
        """Every piece, segments first, in file order."""
        if self.given is not None:
            return self.given
        return tuple(_pieces(self.segments, self.boxes))

    def leg_poses(self, leg: int) -> tuple[LegPose, ...]:
        """The leg (counted from 0) in every piece it sees."""
        if self.legs is not None and leg in self.legs:
            return self.legs[leg]
        return self.memo(("poses", leg), lambda: self._leg_poses(leg))

    def _leg_poses(self, leg: int) -> tuple[LegPose, ...]:
        u = self.robot.base_dirs[leg]
        v = self.robot.platform_dirs[leg]
        return tuple(LegPose(leg, piece, u, piece.rotation @ v) for piece in self.pieces)

    @cached_property
    def stacked(self) -> StackedPieces:
        """The pieces as arrays (segments first, then boxes)."""
        return _stacked(self.segments, self.boxes)

    def memo(self, key: Hashable, build: Callable[[], T]) -> T:
        """What ``build()`` derives from this workspace, built once per ``key``.

        A constraint kind keeps its per-leg data here (paths, stacked edges,
        models), keyed by what it depends on beside the workspace (the
        constraint object, the leg).
        """
        got = self._memo.get(key, _MISSING)
        if got is _MISSING:
            got = self._memo[key] = build()
        return cast(T, got)

    def part(self, segments: tuple[Segment, ...], boxes: tuple[Box, ...]) -> Workspace:
        """The workspace of some of the segments and boxes (a chunk of a long path)."""
        return Workspace(self.robot, tuple(segments), tuple(boxes))

    def subset(self, working: Mapping[int, Index]) -> Workspace:
        """The workspace in which each leg sees only the pieces ``working[leg]``.

        ``working`` holds indices into :attr:`stacked`.  The pieces keep
        their numbers in the file (and their names and path twists); those
        of all legs together are the subset's segments and boxes.
        """
        stack = self.stacked
        union = np.unique(np.concatenate([np.asarray(s, np.intp) for s in working.values()]))
        segs = tuple(self.segments[i] for i in union if i < stack.segments)
        boxes = tuple(self.boxes[i - stack.segments] for i in union if i >= stack.segments)
        made: dict[int, Piece] = {int(i): stack.piece(int(i)) for i in union}
        legs: dict[int, tuple[LegPose, ...]] = {}
        for leg, chosen in working.items():
            u = self.robot.base_dirs[leg]
            v = self.robot.platform_dirs[leg]
            legs[leg] = tuple(
                LegPose(leg, made[int(i)], u, made[int(i)].rotation @ v) for i in np.sort(chosen)
            )
        return Workspace(self.robot, segs, boxes, legs, tuple(made[int(i)] for i in union))

    def __getstate__(self) -> dict[str, Any]:
        # What it derives is rebuilt where it is unpickled (a dask worker).
        return {
            "robot": self.robot,
            "segments": self.segments,
            "boxes": self.boxes,
            "legs": self.legs,
            "given": self.given,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state, _memo={})


def _pieces(segments: tuple[Segment, ...], boxes: tuple[Box, ...]) -> list[Piece]:
    out: list[Piece] = [
        SegmentPiece(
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
        for k, s in enumerate(segments, start=1)
    ]
    out += [
        BoxPiece(
            k,
            b.rotation,
            b.lo,
            b.hi,
            euler_seq=b.euler_seq,
            euler_deg=b.euler_deg,
            euler_range_deg=b.euler_range_deg,
        )
        for k, b in enumerate(boxes, start=1)
    ]
    return out


def _stacked(segs: tuple[Segment, ...], boxes: tuple[Box, ...]) -> StackedPieces:
    n, m = len(segs) + len(boxes), len(segs)
    start = np.empty((n, 3))
    end = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    vel = np.zeros((n, 3))
    omega = np.zeros((n, 3))
    if m:
        # Segment.path_velocity, as arrays: one Python call per segment is the cost here.
        start[:m] = [s.start for s in segs]
        end[:m] = [s.end for s in segs]
        rot[:m] = segment_rotations(segs)
        speed = np.array([s.speed or 0.0 for s in segs])
        d = end[:m] - start[:m]
        # The operations of Segment.path_velocity, in its order: the same bits.
        length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
        moving = (speed > 0) & (length > 0) & np.isfinite(length)
        safe = np.where(moving, length, 1.0)
        vel[:m] = np.where(moving[:, None], speed[:, None] * d / safe[:, None], 0.0)
        given = [k for k, s in enumerate(segs) if s.velocity is not None]
        if given:
            vel[given] = [segs[k].velocity for k in given]
        turning = [k for k, s in enumerate(segs) if s.omega_deg_s is not None]
        if turning:
            omega[turning] = [segs[k].omega_deg_s for k in turning]
    for k, b in enumerate(boxes, start=m):
        start[k], end[k], rot[k] = b.lo, b.hi, b.rotation
    scale = float(max(np.abs(start).max(initial=0.0), np.abs(end).max(initial=0.0)))
    return StackedPieces(
        start,
        end,
        rot,
        len(segs),
        scale,
        vel if vel.any() else None,
        tuple(s.name for s in segs),
        omega if omega.any() else None,
        tuple(s.orientation for s in segs),
    )
