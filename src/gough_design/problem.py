"""The validated design problem: robot, design plane, workspace, constraints.

Every value here is a frozen dataclass checked in ``__post_init__``; a
:class:`~gough_design.errors.ProblemError` names the offending field.  The
conventions are those of the problem-file contract (``docs/format.md``):

* base joint of leg i: ``OA_i = R1 * u_i``;
* platform joint: ``OB_i = OC + Rot @ (r1 * v_i)``;
* leg vector ``AB_i = OC + Rot @ (r1 * v_i) - R1 * u_i``.
"""

from __future__ import annotations

import copy
import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._types import Vec
from .errors import ProblemError
from .rotations import rotation_matrix, shared_rotation
from .values import (
    MAX_MAGNITUDE,
    check_reals,
    real,
    reals,
    require_nonnegative,
    unit_rows,
    vector,
)
from .workspace import Workspace

if TYPE_CHECKING:
    from .constraints.kind import Constraint

__all__ = [
    "Box",
    "Branch",
    "DesignPlane",
    "Joint",
    "MAX_MAGNITUDE",
    "Planes",
    "Problem",
    "Robot",
    "RobotKind",
    "Segment",
    "rotation_matrix",
    "unit_rows",
]


class ParamEnum(enum.Enum):
    """A string option; an unknown value is an error listing the valid ones."""

    @classmethod
    def parse(cls, value: object, key: str) -> Self:
        for member in cls:
            if member.value == value:
                return member
        valid = ", ".join(repr(m.value) for m in cls)
        raise ProblemError(key, f"unknown value {value!r}; expected one of {valid}")


class Planes(ParamEnum):
    """How the legs share design parameters."""

    SHARED = "shared"  #: one design plane, every leg on the same two circles
    PER_LEG = "per_leg"  #: one design plane (R1_i, r1_i) per leg


class RobotKind(ParamEnum):
    """The family of robot."""

    GOUGH = "gough"  #: legs of variable length between the joints
    SLIDING = "sliding"  #: legs of fixed length, base joints sliding on rails


class Branch(ParamEnum):
    """Which solution of ``|A_iB_i| = L`` a sliding robot works on."""

    LOW = "low"  #: the smaller rail coordinate s_i
    HIGH = "high"  #: the larger one


class Joint(ParamEnum):
    """Which passive joint a joint-angle constraint bounds."""

    BASE = "base"  #: axis fixed in the base frame
    PLATFORM = "platform"  #: axis fixed in the platform frame, turned by Rot


_EULER_AXES = set("xyz")


#: The sequences found valid (a path checks the same one 10^5 times).
_GOOD_SEQS: set[str] = set()


def check_euler_seq(seq: str, key: str) -> str:
    """Validate a SciPy Euler sequence: three axes, all lower or all upper case."""
    if type(seq) is str and seq in _GOOD_SEQS:
        return seq
    ok = (
        isinstance(seq, str)
        and len(seq) == 3
        and (seq.islower() or seq.isupper())
        and set(seq.lower()) <= _EULER_AXES
        and seq[0].lower() != seq[1].lower()
        and seq[1].lower() != seq[2].lower()
    )
    if not ok:
        raise ProblemError(
            key,
            f"unknown Euler sequence {seq!r}; expected three of x, y, z "
            "(lower case: extrinsic, upper case: intrinsic), no axis twice in a row",
        )
    _GOOD_SEQS.add(seq)
    return seq


def _euler_range(value: object, key: str) -> Vec | None:
    if value is None:
        return None
    arr = reals(value, key)
    if arr.shape != (3, 2):
        raise ProblemError(key, "expected three [lo, hi] pairs, one per Euler angle")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(key, "NaN or infinite number")
    if np.any(arr[:, 0] > arr[:, 1]):
        j = int(np.argmax(arr[:, 0] > arr[:, 1]))
        raise ProblemError(f"{key}[{j + 1}]", f"lo = {arr[j, 0]} > hi = {arr[j, 1]}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Robot:
    """Joint directions of a Gough-type robot with joints on known lines.

    Attributes
    ----------
    base_dirs : (n, 3) array
        Unit directions ``u_i`` of the lines through O carrying the base joints.
    platform_dirs : (n, 3) array
        Unit directions ``v_i``, in the platform frame, of the lines through C
        carrying the platform joints.
    planes : Planes
        ``SHARED``: one (R1, r1) for every leg; ``PER_LEG``: one per leg.
    kind : RobotKind
        ``GOUGH`` (default) or ``SLIDING`` (seed section 5).
    leg_length : (n,) array or None
        Sliding robots: the fixed length ``L_i`` of each leg.
    rail_dirs : (n, 3) array or None
        Sliding robots: unit direction ``e_i`` of the rail through ``R1 u_i``;
        base joint ``A_i = R1 u_i + s_i e_i``.
    rail_branch : Branch
        Sliding robots: the solution ``s_i`` of ``|A_iB_i| = L_i`` used.
    """

    base_dirs: Vec
    platform_dirs: Vec
    planes: Planes = Planes.SHARED
    kind: RobotKind = RobotKind.GOUGH
    leg_length: Vec | None = None
    rail_dirs: Vec | None = None
    rail_branch: Branch = Branch.LOW

    def __post_init__(self) -> None:
        for name in ("base_dirs", "platform_dirs"):
            arr = reals(getattr(self, name), f"robot.{name}", limit=False)
            if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
                raise ProblemError(f"robot.{name}", "expected one vector of three numbers per leg")
            arr, ok = unit_rows(arr)
            if not np.all(ok):
                raise ProblemError(f"robot.{name}[{int(np.argmin(ok)) + 1}]", "zero vector")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.base_dirs.shape != self.platform_dirs.shape:
            raise ProblemError(
                "robot.platform_dirs",
                f"{len(self.platform_dirs)} platform joints for {len(self.base_dirs)} base joints",
            )
        if not isinstance(self.planes, Planes):
            object.__setattr__(self, "planes", Planes.parse(self.planes, "robot.planes"))
        if not isinstance(self.kind, RobotKind):
            object.__setattr__(self, "kind", RobotKind.parse(self.kind, "robot.kind"))
        if not isinstance(self.rail_branch, Branch):
            object.__setattr__(
                self, "rail_branch", Branch.parse(self.rail_branch, "robot.rail_branch")
            )
        n = self.legs
        if self.kind is RobotKind.SLIDING:
            if self.leg_length is None:
                raise ProblemError("robot.leg_length", "missing required key for a sliding robot")
            L = np.atleast_1d(reals(self.leg_length, "robot.leg_length"))
            if L.ndim != 1 or L.size not in (1, n):
                raise ProblemError("robot.leg_length", f"give one length or one per leg ({n})")
            if not np.all(np.isfinite(L)):
                raise ProblemError("robot.leg_length", "NaN or infinite number")
            if np.any(L <= 0):
                raise ProblemError("robot.leg_length", "a leg length must be > 0")
            L = np.broadcast_to(L, (n,)).copy()
            L.setflags(write=False)
            object.__setattr__(self, "leg_length", L)
            if self.rail_dirs is None:
                raise ProblemError("robot.rail_dirs", "missing required key for a sliding robot")
            e = reals(self.rail_dirs, "robot.rail_dirs", limit=False)
            if e.shape != (n, 3):
                raise ProblemError("robot.rail_dirs", f"expected {n} vectors of three numbers")
            e, ok = unit_rows(e)
            if not np.all(ok):
                raise ProblemError(f"robot.rail_dirs[{int(np.argmin(ok)) + 1}]", "zero vector")
            e.setflags(write=False)
            object.__setattr__(self, "rail_dirs", e)
        else:
            for name in ("leg_length", "rail_dirs"):
                if getattr(self, name) is not None:
                    raise ProblemError(f"robot.{name}", 'only for kind = "sliding"')

    @property
    def legs(self) -> int:
        """Number of legs."""
        return int(self.base_dirs.shape[0])

    @classmethod
    def from_angles(
        cls,
        base_angles_deg: Sequence[float],
        platform_angles_deg: Sequence[float],
        planes: Planes | str = Planes.SHARED,
    ) -> Robot:
        """Joints on two circles: ``u_i = (cos a_i, sin a_i, 0)``, likewise ``v_i``.

        Examples
        --------
        >>> robot = Robot.from_angles([0, 120, 240], [60, 180, 300])
        >>> robot.legs
        3
        """

        def dirs(angles: Sequence[float], key: str) -> Vec:
            a = np.radians(reals(angles, key))
            if a.ndim != 1 or a.size < 1:
                raise ProblemError(key, "expected a list of at least one angle")
            if not np.all(np.isfinite(a)):
                raise ProblemError(key, "NaN or infinite number")
            return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)

        plane_kind = planes if isinstance(planes, Planes) else Planes.parse(planes, "robot.planes")
        return cls(
            dirs(base_angles_deg, "robot.base_angles_deg"),
            dirs(platform_angles_deg, "robot.platform_angles_deg"),
            plane_kind,
        )


#: Shortest side of the design rectangle, as a share of its size (the larger of its
#: diagonal and its largest coordinate): the finest tolerance the region engine honours
#: (``region.FINEST_RELATIVE_TOLERANCE``), so a narrower side holds nothing but slivers
#: the answer leaves out, and its coordinates differ in too few digits to compute on.
MIN_RELATIVE_SIDE = 1e-9
#: Shortest side in plane units: the reciprocal of the magnitude limit, so that the
#: rectangle's area and the squares of its tolerance stay normal floating-point numbers.
MIN_SIDE = 1.0 / MAX_MAGNITUDE


@dataclass(frozen=True)
class DesignPlane:
    """The rectangle of the design plane searched for correct designs.

    Attributes
    ----------
    R1 : (lo, hi)
        Range of the base joint radius (distance O to A along u).
    r1 : (lo, hi)
        Range of the platform joint radius (distance C to B along v).

    Each range needs ``lo < hi``, and each side ``hi - lo`` at least
    :data:`MIN_RELATIVE_SIDE` of the rectangle's size and at least
    :data:`MIN_SIDE`: a narrower rectangle is degenerate (bad input).

    Examples
    --------
    >>> DesignPlane((0.0, 1e-300), (0.0, 2.0))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: plane.R1: the range [0, 1e-300] is too narrow ...
    """

    R1: tuple[float, float]
    r1: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("R1", "r1"):
            value = getattr(self, name)
            key = f"plane.{name}"
            check_reals(value, key)
            if np.ndim(value) != 1 or len(value) != 2:
                raise ProblemError(key, "expected [lo, hi]")
            lo, hi = (real(v, key) for v in value)
            # A bound within 1e-12 of the range from zero is zero: GEOS's
            # noding and overlay mis-handle coordinates that tiny next to
            # ones of order 1 (a strip along such an edge went missing), and
            # the change is a million times below the default tolerance.
            size = abs(hi - lo) if math.isfinite(hi - lo) else abs(hi)
            lo, hi = (0.0 if abs(v) < 1e-12 * size else v for v in (lo, hi))
            if not lo < hi:
                raise ProblemError(key, f"empty range: lo = {lo} must be < hi = {hi}")
            object.__setattr__(self, name, (lo, hi))
        size = max(self.diagonal, *(abs(b) for b in self.bounds))
        for name in ("R1", "r1"):
            lo, hi = getattr(self, name)
            if hi - lo < MIN_RELATIVE_SIDE * size or hi - lo < MIN_SIDE:
                raise ProblemError(
                    f"plane.{name}",
                    f"the range [{lo:g}, {hi:g}] is too narrow to compute on: each side of the "
                    f"rectangle must be at least {MIN_RELATIVE_SIDE:g} of its size (here "
                    f"{size:.3g}, the larger of its diagonal and its largest coordinate) "
                    f"and at least {MIN_SIDE:g}",
                )

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(R1_lo, r1_lo, R1_hi, r1_hi)``, shapely's bounds order."""
        return (self.R1[0], self.r1[0], self.R1[1], self.r1[1])

    @property
    def diagonal(self) -> float:
        """Length of the rectangle's diagonal."""
        return math.hypot(self.R1[1] - self.R1[0], self.r1[1] - self.r1[0])

    @property
    def area(self) -> float:
        """Area of the rectangle.

        Examples
        --------
        >>> DesignPlane((0.0, 2.0), (0.5, 1.0)).area
        1.0
        """
        return (self.R1[1] - self.R1[0]) * (self.r1[1] - self.r1[0])


@dataclass(frozen=True, eq=False)
class Segment:
    """The platform centre C moving on a segment at constant orientation.

    Attributes
    ----------
    start, end : (3,) arrays
        ``OC`` at ``lambda = 0`` and ``lambda = 1``.
    euler_deg : (3,) array
        Orientation angles in degrees.
    euler_seq : str
        SciPy Euler sequence (``"xyz"``: extrinsic).
    euler_range_deg : (3, 2) array or None
        Instead of a fixed orientation, every orientation whose Euler angles
        lie in these ``[lo, hi]`` ranges (then ``euler_deg`` is their middle).
    name : str or None
        How answers name the segment (trajectory moves: ``"FILE:LINE"``).
    speed : float or None
        The platform moves from ``start`` to ``end`` at this speed (>= 0);
        a ``leg_velocity`` constraint with ``along_path`` checks it here.
    rapid : bool
        A G0 move of a trajectory (checked like any other; figures dash it).
    omega_deg_s : (3,) array or None
        The path's angular velocity (degrees per second, world frame): with
        ``speed``, the segment's path twist is ``(path_velocity, omega)``,
        which a ``leg_velocity`` constraint with ``along_path`` checks here.
    velocity : (3,) array or None
        The path's linear velocity when it is not ``speed`` along the
        segment: a trajectory move that turns has ``v = (C_k - C_{k-1}) / dt``,
        which a tool offset turns away from the segment (and which is zero
        for a turn in place).  Given only with ``speed = |velocity|``.
    orientation : str or None
        A trajectory move that turns is two segments: ``"from"`` at its first
        row's orientation, ``"to"`` at its last row's.  None otherwise.
    """

    start: Vec
    end: Vec
    euler_deg: Vec = field(default_factory=lambda: np.zeros(3))
    euler_seq: str = "xyz"
    euler_range_deg: Vec | None = None
    name: str | None = None
    speed: float | None = None
    rapid: bool = False
    omega_deg_s: Vec | None = None
    velocity: Vec | None = None
    orientation: str | None = None

    def __post_init__(self) -> None:
        # Frozen: fields are set through the instance's dict (a path builds 10^5 segments).
        d = self.__dict__
        d["start"] = vector(self.start, "segment.from")
        d["end"] = vector(self.end, "segment.to")
        d["euler_deg"] = vector(self.euler_deg, "segment.euler_deg")
        check_euler_seq(self.euler_seq, "segment.euler_seq")
        rng = _euler_range(self.euler_range_deg, "segment.euler_range_deg")
        d["euler_range_deg"] = rng
        if rng is not None:
            # The nominal orientation of a range is its middle.
            d["euler_deg"] = np.asarray(rng.mean(axis=1))
        # The rotation is built on first use (:attr:`rotation`), or for many segments
        # at once (``rotations.segment_rotations``): building it here would be most
        # of the cost of a segment.
        if self.name is not None and not isinstance(self.name, str):
            raise ProblemError("segment.name", "expected a string")
        if not isinstance(self.rapid, (bool, np.bool_)):
            raise ProblemError("segment.rapid", "expected true or false")
        d["rapid"] = bool(self.rapid)
        speed = self.speed
        if speed is not None:
            if not (type(speed) is float and 0.0 <= speed <= MAX_MAGNITUDE):  # else the checks
                speed = require_nonnegative(
                    float(speed), "segment.speed", "a speed cannot be negative"
                )
            d["speed"] = speed
        if self.omega_deg_s is not None:
            omega = vector(self.omega_deg_s, "segment.omega_deg_s")
            if self.speed is None:
                raise ProblemError(
                    "segment.omega_deg_s", "a path twist needs a speed (0 for a turn in place)"
                )
            d["omega_deg_s"] = omega if np.any(omega) else None
        if self.velocity is not None:
            vel = vector(self.velocity, "segment.velocity")
            if self.speed is None:
                raise ProblemError("segment.velocity", "a path velocity needs a speed")
            d["velocity"] = vel
        if self.orientation not in (None, "from", "to"):
            raise ProblemError("segment.orientation", 'expected "from", "to" or nothing')

    @property
    def rotation(self) -> Vec:
        """The orientation's rotation matrix (read-only; built on first use)."""
        rot: Vec | None = self.__dict__.get("_rotation")
        if rot is None:
            rot = shared_rotation(self.euler_deg, self.euler_seq)
            self.__dict__["_rotation"] = rot
        return rot

    @property
    def path_velocity(self) -> Vec | None:
        """The linear part of the path twist, or None (no speed, or no motion).

        ``speed * (end - start) / |end - start|`` unless :attr:`velocity` is
        given; None for a zero velocity (a turn in place has only ``omega``).
        """
        if self.velocity is not None:
            return self.velocity if np.any(self.velocity) else None
        if not self.speed:
            return None  # no speed, or at rest: no velocity to check
        d = self.end - self.start
        # Written out (not np.linalg.norm): relevance.stacked computes it as arrays, bit for bit.
        n = float(np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]))
        if n == 0 or not math.isfinite(n):
            return None
        return np.asarray(self.speed * d / n, dtype=float)

    @property
    def path_omega(self) -> Vec | None:
        """The angular part of the path twist in rad/s (world frame), or None."""
        if self.omega_deg_s is None:
            return None
        return np.asarray(np.radians(self.omega_deg_s), dtype=float)

    @classmethod
    def batch(
        cls,
        starts: ArrayLike,
        ends: ArrayLike,
        like: Segment | Sequence[Segment],
        names: Sequence[str | None] | None = None,
        speeds: ArrayLike | None = None,
        rapid: ArrayLike | None = None,
        *,
        euler_deg: ArrayLike | None = None,
        rotations: ArrayLike | None = None,
        velocities: ArrayLike | None = None,
        omegas: ArrayLike | None = None,
        orientations: Sequence[str | None] | None = None,
    ) -> tuple[Segment, ...]:
        """Many segments with ``like``'s orientation, validated as arrays at once.

        ``like`` is one segment for all, or one per segment.  ``euler_deg``
        (n, 3) gives each segment its own angles instead (in ``like``'s
        sequence; no range), their rotations built in one SciPy call, or
        given as ``rotations`` (n, 3, 3), which must be those angles'.
        ``velocities`` and ``omegas`` (n, 3; a row of NaN: none) are the
        path twists (:attr:`velocity`, :attr:`omega_deg_s`, which need a
        speed), ``orientations`` the :attr:`orientation` of each.

        ``speeds`` holds NaN for a segment without a speed; ``rapid`` marks
        G0 moves (default: none).  This is what a
        trajectory's moves become; building them one by one through the
        constructor would check the same orientation 10^5 times.

        Examples
        --------
        >>> segs = Segment.batch([[0, 0, 1]], [[1, 0, 1]], Segment([0, 0, 0], [0, 0, 0]),
        ...                      ["a:1"], [float("nan")])
        >>> segs[0].name, segs[0].speed, segs[0].end.tolist()
        ('a:1', None, [1.0, 0.0, 1.0])
        """
        S = np.array(starts, dtype=float).reshape(-1, 3)
        E = np.array(ends, dtype=float).reshape(-1, 3)
        n = len(S)
        if E.shape != S.shape:
            raise ProblemError("segment.to", "one end per start")
        if not (np.all(np.isfinite(S)) and np.all(np.isfinite(E))):
            raise ProblemError("segment.from", "NaN or infinite number")
        if n and max(float(np.abs(S).max()), float(np.abs(E).max())) > MAX_MAGNITUDE:
            raise ProblemError("segment.from", "number too large (magnitude above 1e100)")
        sp = np.full(n, np.nan) if speeds is None else np.asarray(speeds, dtype=float)
        if sp.shape != (n,):
            raise ProblemError("segment.speed", "one speed per segment")
        if np.any(np.isinf(sp)):
            raise ProblemError("segment.speed", "NaN or infinite number")
        if np.any(sp < 0):
            raise ProblemError("segment.speed", "a speed cannot be negative")
        if np.any(sp > MAX_MAGNITUDE):
            raise ProblemError("segment.speed", "number too large (magnitude above 1e100)")
        S.setflags(write=False)
        E.setflags(write=False)
        name_list = [None] * n if names is None else list(names)
        likes = [like] * n if isinstance(like, Segment) else list(like)
        if len(likes) != n or len(name_list) != n:
            raise ProblemError("segment", "one orientation and one name per segment")
        speed_list: list[float | None] = [None if v != v else v for v in sp.tolist()]
        fast = np.zeros(n, bool) if rapid is None else np.asarray(rapid, dtype=bool)
        if fast.shape != (n,):
            raise ProblemError("segment.rapid", "one flag per segment")
        rapid_list = fast.tolist()
        angles: list[Vec | None] = [None] * n
        turns: list[Vec | None] = [None] * n
        if euler_deg is not None:
            ang = np.array(euler_deg, dtype=float).reshape(-1, 3)
            if ang.shape != (n, 3) or not np.all(np.isfinite(ang)):
                raise ProblemError("segment.euler_deg", "one finite orientation per segment")
            seqs = {one.euler_seq for one in likes}
            if len(seqs) > 1 or any(one.euler_range_deg is not None for one in likes):
                raise ProblemError("segment.euler_seq", "one Euler sequence, no ranges")
            seq = seqs.pop() if seqs else "xyz"
            mats: NDArray[np.float64]
            if rotations is not None:
                mats = np.array(rotations, dtype=float).reshape(-1, 3, 3)
                if mats.shape != (n, 3, 3):
                    raise ProblemError("segment.euler_deg", "one rotation per segment")
            else:
                from scipy.spatial.transform import Rotation  # batched; scipy loads on demand

                mats = np.asarray(
                    Rotation.from_euler(seq, ang, degrees=True).as_matrix() if n else ang, float
                ).reshape(-1, 3, 3)
            ang.setflags(write=False)
            mats.setflags(write=False)
            angles, turns = list(ang), list(mats)
        vel_list, vel_given = _optional_rows(velocities, n, "segment.velocity")
        omega_list, omega_given = _optional_rows(omegas, n, "segment.omega_deg_s", nonzero=True)
        if np.any((vel_given | omega_given) & np.isnan(sp)):
            raise ProblemError("segment.omega_deg_s", "a path twist needs a speed")
        orient = [None] * n if orientations is None else list(orientations)
        if len(orient) != n or not set(orient) <= {None, "from", "to"}:
            raise ProblemError("segment.orientation", 'one of "from", "to" or None per segment')
        out = []
        new = object.__new__
        for k in range(n):
            seg, one = new(cls), likes[k]
            a, r = angles[k], turns[k]
            # One dict update instead of twelve frozen setattrs (10^5 segments).
            seg.__dict__.update(
                start=S[k],
                end=E[k],
                euler_deg=one.euler_deg if a is None else a,
                euler_seq=one.euler_seq,
                euler_range_deg=one.euler_range_deg,
                _rotation=one.__dict__.get("_rotation") if r is None else r,
                name=name_list[k],
                speed=speed_list[k],
                rapid=rapid_list[k],
                omega_deg_s=omega_list[k],
                velocity=vel_list[k],
                orientation=orient[k],
            )
            out.append(seg)
        return tuple(out)

    def point(self, lam: float | Vec) -> Vec:
        """``OC`` at parameter ``lambda``."""
        lam = np.asarray(lam, dtype=float)
        return self.start + lam[..., None] * (self.end - self.start)


def _optional_rows(
    rows: ArrayLike | None, n: int, key: str, nonzero: bool = False
) -> tuple[list[Vec | None], NDArray[np.bool_]]:
    """(n, 3) rows of which a row of NaN means none: read-only rows, or None each.

    ``nonzero``: a row of zeros is none too.  Also returns which rows were given.
    """
    if rows is None:
        return [None] * n, np.zeros(n, bool)
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    if arr.shape != (n, 3):
        raise ProblemError(key, "one row of three numbers per segment")
    given = ~np.all(np.isnan(arr), axis=1)
    if not np.all(np.isfinite(arr[given])):
        raise ProblemError(key, "NaN or infinite number")
    if np.any(np.abs(arr[given]) > MAX_MAGNITUDE):
        raise ProblemError(key, "number too large (magnitude above 1e100)")
    arr.setflags(write=False)
    keep = given & np.any(arr != 0, axis=1) if nonzero else given
    return [row if g else None for row, g in zip(arr, keep.tolist(), strict=True)], given


@dataclass(frozen=True, eq=False)
class Box:
    """C anywhere in an axis-aligned box at constant orientation.

    Attributes
    ----------
    lo, hi : (3,) arrays
        Opposite corners, ``lo <= hi`` component-wise (equal: a flat box).
    euler_deg, euler_seq, euler_range_deg
        As for :class:`Segment`.
    """

    lo: Vec
    hi: Vec
    euler_deg: Vec = field(default_factory=lambda: np.zeros(3))
    euler_seq: str = "xyz"
    euler_range_deg: Vec | None = None
    rotation: Vec = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo", vector(self.lo, "box.min"))
        object.__setattr__(self, "hi", vector(self.hi, "box.max"))
        if np.any(self.lo > self.hi):
            axis = "xyz"[int(np.argmax(self.lo > self.hi))]
            raise ProblemError("box.max", f"min > max on axis {axis}")
        object.__setattr__(self, "euler_deg", vector(self.euler_deg, "box.euler_deg"))
        check_euler_seq(self.euler_seq, "box.euler_seq")
        rng = _euler_range(self.euler_range_deg, "box.euler_range_deg")
        object.__setattr__(self, "euler_range_deg", rng)
        if rng is not None:
            # The nominal orientation of a range is its middle.
            object.__setattr__(self, "euler_deg", np.asarray(rng.mean(axis=1)))
        object.__setattr__(self, "rotation", shared_rotation(self.euler_deg, self.euler_seq))


#: The longest ``units`` name: a unit, not a sentence (it goes into every label).
MAX_UNITS = 16


def check_units(units: object, key: str) -> str:
    """Validate a length unit's name: a short string (``"mm"``, ``"m"``, ``"in"``).

    Examples
    --------
    >>> check_units("mm", "units")
    'mm'
    >>> check_units("milli\\nmetres", "units")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: units: expected a short unit name (e.g. "mm") ...
    """
    if not isinstance(units, str):
        raise ProblemError(key, f'expected a string, the length unit (e.g. "mm"); got {units!r}')
    if len(units) > MAX_UNITS or units != units.strip() or not units.isprintable():
        raise ProblemError(
            key,
            f'expected a short unit name (e.g. "mm") of at most {MAX_UNITS} characters, '
            f"no line break or control character; got {units!r}",
        )
    return units


@dataclass(frozen=True, eq=False)
class Problem:
    """A whole design problem: find every (R1, r1) meeting every constraint.

    Attributes
    ----------
    robot : Robot
    plane : DesignPlane
    segments : tuple of Segment
    boxes : tuple of Box
    constraints : tuple of constraints
        Instances of the kinds of :data:`gough_design.constraints.KINDS`.
    title : str
    units : str
        The length unit of every length in the problem (``"mm"``), for the
        answers' words, figures and ``units`` fields; ``""``: not said.  Up
        to 16 characters, no line break or control character.
    """

    robot: Robot
    plane: DesignPlane
    segments: tuple[Segment, ...] = ()
    boxes: tuple[Box, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    title: str = ""
    #: The ``[choose]`` table (:class:`~gough_design.choose_settings.ChooseSettings`), if any.
    choose: object | None = None
    units: str = ""

    def __post_init__(self) -> None:
        check_units(self.units, "units")
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "boxes", tuple(self.boxes))
        object.__setattr__(self, "constraints", tuple(self.constraints))
        if not self.segments and not self.boxes:
            raise ProblemError("segment", "the workspace needs at least one [[segment]] or [[box]]")
        if not self.constraints:
            raise ProblemError("constraint", "at least one [[constraint]] is required")
        for j, c in enumerate(self.constraints):
            c.check_problem(self, f"constraint[{j + 1}]")

    @cached_property
    def workspace(self) -> Workspace:
        """The workspace's pieces, each leg's poses and their arrays, built once.

        A problem put on a part of its workspace (:meth:`on`) has that part.
        """
        return Workspace.of(self)

    def on(self, workspace: Workspace) -> Problem:
        """This problem on ``workspace`` (a part or a subset of its own), not validated again.

        The problem was: a part may hold no segment with a speed, where a
        ``leg_velocity`` with ``along_path`` is just its global velocities
        (a problem read from a file with no speed at all is refused).
        """
        sub = copy.copy(self)
        object.__setattr__(sub, "segments", workspace.segments)
        object.__setattr__(sub, "boxes", workspace.boxes)
        sub.__dict__["workspace"] = workspace
        return sub

    def __getstate__(self) -> dict[str, Any]:
        # A workspace built from the segments and boxes is rebuilt where the problem is
        # unpickled (a dask worker); a subset's pieces are not theirs, so it travels.
        state = dict(self.__dict__)
        built = state.get("workspace")
        if built is not None and not built.restricted:
            del state["workspace"]
        return state

    @property
    def rotation_rate(self) -> tuple[str, str] | None:
        """The first rotation rate a constraint checks: (its key, what turns), or None.

        A rotation rate is a twist with a non-zero angular velocity: a
        constraint's own (``leg_velocity.twists``) or a segment's path twist
        (``omega_deg_s``, a trajectory that turns) under ``along_path``.  The
        leg speeds then depend on ``r1`` through ``omega x CB``, so the
        boundary of the region is no conic.  This is the one test the
        commands needing a region ask (:func:`gough_design.region.require_exact`).
        """
        for j, c in enumerate(self.constraints, start=1):
            found = c.rotation_rate(self)
            if found is not None:
                return f"constraint[{j}].{found[0]}", found[1]
        return None

    @property
    def has_rotation_rates(self) -> bool:
        """Whether some constraint checks a rotation rate (see :attr:`rotation_rate`)."""
        return self.rotation_rate is not None

    @property
    def plane_keys(self) -> tuple[int | None, ...]:
        """Keys of the design planes: ``(None,)`` if shared, else legs 1..n."""
        if self.robot.planes is Planes.SHARED:
            return (None,)
        return tuple(range(1, self.robot.legs + 1))

    def legs_of(self, key: int | None) -> tuple[int, ...]:
        """Legs (counted from 0) whose joints a design plane places."""
        return tuple(range(self.robot.legs)) if key is None else (key - 1,)
