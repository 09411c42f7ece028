"""The validated design problem: robot, design plane, workspace, constraints.

Every value here is a frozen dataclass checked in ``__post_init__``; a
:class:`~gough_design.errors.ProblemError` names the offending field.  The
conventions are those of the problem-file contract (``docs/format.md``):

* base joint of leg i: ``OA_i = R1 * u_i``;
* platform joint: ``OB_i = OC + Rot @ (r1 * v_i)``;
* leg vector ``AB_i = OC + Rot @ (r1 * v_i) - R1 * u_i``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .errors import ProblemError

__all__ = [
    "Box",
    "Branch",
    "DesignPlane",
    "Joint",
    "JointAngle",
    "LegLength",
    "LegVelocity",
    "Planes",
    "Problem",
    "RailStroke",
    "Robot",
    "RobotKind",
    "Segment",
    "Constraint",
    "rotation_matrix",
]

Vec = NDArray[np.float64]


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


def _vector(value: object, key: str, *, nonzero: bool = False) -> Vec:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ProblemError(key, f"expected a vector of three numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(key, "NaN or infinite number")
    if nonzero and not np.any(arr):
        raise ProblemError(key, "zero vector")
    arr.setflags(write=False)
    return arr


def _finite(value: float, key: str) -> float:
    if not math.isfinite(value):
        raise ProblemError(key, "NaN or infinite number")
    return float(value)


_EULER_AXES = set("xyz")


def check_euler_seq(seq: str, key: str) -> str:
    """Validate a SciPy Euler sequence: three axes, all lower or all upper case."""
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
    return seq


def _euler_range(value: object, key: str) -> Vec | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3, 2):
        raise ProblemError(key, "expected three [lo, hi] pairs, one per Euler angle")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(key, "NaN or infinite number")
    if np.any(arr[:, 0] > arr[:, 1]):
        j = int(np.argmax(arr[:, 0] > arr[:, 1]))
        raise ProblemError(f"{key}[{j + 1}]", f"lo = {arr[j, 0]} > hi = {arr[j, 1]}")
    arr.setflags(write=False)
    return arr


def rotation_matrix(euler_deg: ArrayLike, euler_seq: str = "xyz") -> Vec:
    """The rotation matrix of a pose orientation, in the contract's convention.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(rotation_matrix([0, 0, 90]) @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    """
    return np.asarray(
        Rotation.from_euler(euler_seq, np.asarray(euler_deg, float), degrees=True).as_matrix(),
        dtype=float,
    )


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
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
                raise ProblemError(f"robot.{name}", "expected one vector of three numbers per leg")
            if not np.all(np.isfinite(arr)):
                raise ProblemError(f"robot.{name}", "NaN or infinite number")
            norms = np.linalg.norm(arr, axis=1)
            if np.any(norms == 0):
                raise ProblemError(f"robot.{name}[{int(np.argmin(norms)) + 1}]", "zero vector")
            arr = arr / norms[:, None]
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
            L = np.atleast_1d(np.asarray(self.leg_length, dtype=float))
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
            e = np.asarray(self.rail_dirs, dtype=float)
            if e.shape != (n, 3):
                raise ProblemError("robot.rail_dirs", f"expected {n} vectors of three numbers")
            if not np.all(np.isfinite(e)):
                raise ProblemError("robot.rail_dirs", "NaN or infinite number")
            norms = np.linalg.norm(e, axis=1)
            if np.any(norms == 0):
                raise ProblemError(f"robot.rail_dirs[{int(np.argmin(norms)) + 1}]", "zero vector")
            e = e / norms[:, None]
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
            a = np.radians(np.asarray(angles, dtype=float))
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


@dataclass(frozen=True)
class DesignPlane:
    """The rectangle of the design plane searched for correct designs.

    Attributes
    ----------
    R1 : (lo, hi)
        Range of the base joint radius (distance O to A along u).
    r1 : (lo, hi)
        Range of the platform joint radius (distance C to B along v).
    """

    R1: tuple[float, float]
    r1: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("R1", "r1"):
            value = getattr(self, name)
            key = f"plane.{name}"
            if len(value) != 2:
                raise ProblemError(key, "expected [lo, hi]")
            lo, hi = (_finite(float(v), key) for v in value)
            # A bound within 1e-12 of the range from zero is zero: GEOS's
            # noding and overlay mis-handle coordinates that tiny next to
            # ones of order 1 (a strip along such an edge went missing), and
            # the change is a million times below the default tolerance.
            size = abs(hi - lo) if math.isfinite(hi - lo) else abs(hi)
            lo, hi = (0.0 if abs(v) < 1e-12 * size else v for v in (lo, hi))
            if not lo < hi:
                raise ProblemError(key, f"empty range: lo = {lo} must be < hi = {hi}")
            object.__setattr__(self, name, (lo, hi))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(R1_lo, r1_lo, R1_hi, r1_hi)``, shapely's bounds order."""
        return (self.R1[0], self.r1[0], self.R1[1], self.r1[1])

    @property
    def diagonal(self) -> float:
        """Length of the rectangle's diagonal."""
        return math.hypot(self.R1[1] - self.R1[0], self.r1[1] - self.r1[0])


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
    """

    start: Vec
    end: Vec
    euler_deg: Vec = field(default_factory=lambda: np.zeros(3))
    euler_seq: str = "xyz"
    euler_range_deg: Vec | None = None
    rotation: Vec = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vector(self.start, "segment.from"))
        object.__setattr__(self, "end", _vector(self.end, "segment.to"))
        object.__setattr__(self, "euler_deg", _vector(self.euler_deg, "segment.euler_deg"))
        check_euler_seq(self.euler_seq, "segment.euler_seq")
        rng = _euler_range(self.euler_range_deg, "segment.euler_range_deg")
        object.__setattr__(self, "euler_range_deg", rng)
        if rng is not None:
            # The nominal orientation of a range is its middle.
            object.__setattr__(self, "euler_deg", np.asarray(rng.mean(axis=1)))
        object.__setattr__(self, "rotation", rotation_matrix(self.euler_deg, self.euler_seq))

    def point(self, lam: float | Vec) -> Vec:
        """``OC`` at parameter ``lambda``."""
        lam = np.asarray(lam, dtype=float)
        return self.start + lam[..., None] * (self.end - self.start)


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
        object.__setattr__(self, "lo", _vector(self.lo, "box.min"))
        object.__setattr__(self, "hi", _vector(self.hi, "box.max"))
        if np.any(self.lo > self.hi):
            axis = "xyz"[int(np.argmax(self.lo > self.hi))]
            raise ProblemError("box.max", f"min > max on axis {axis}")
        object.__setattr__(self, "euler_deg", _vector(self.euler_deg, "box.euler_deg"))
        check_euler_seq(self.euler_seq, "box.euler_seq")
        rng = _euler_range(self.euler_range_deg, "box.euler_range_deg")
        object.__setattr__(self, "euler_range_deg", rng)
        if rng is not None:
            # The nominal orientation of a range is its middle.
            object.__setattr__(self, "euler_deg", np.asarray(rng.mean(axis=1)))
        object.__setattr__(self, "rotation", rotation_matrix(self.euler_deg, self.euler_seq))

    @property
    def corners(self) -> Vec:
        """The 8 corners, (8, 3); corner k has bit j of k set where axis j is at ``hi``."""
        k = np.arange(8)
        bits = (k[:, None] >> np.arange(3)) & 1
        return np.where(bits == 1, self.hi, self.lo)

    @property
    def edges(self) -> tuple[tuple[int, int], ...]:
        """The 12 edges as pairs of corner indices (see :attr:`corners`)."""
        return tuple((k, k | (1 << j)) for j in range(3) for k in range(8) if not k & (1 << j))


@dataclass(frozen=True, eq=False)
class LegVelocity:
    """``|rho_dot_i| <= max_i`` for every pose and every platform velocity.

    For a sliding robot the bound is on the rail speed ``|s_dot_i|``.

    Attributes
    ----------
    max : (n_legs,) or (1,) array
        The top leg speed, one number for all legs or one per leg (> 0); a
        plain number is accepted and stored as a one-element array.
    velocities : (k, 3) array
        Platform translation velocities ``V`` (non-zero); may be empty when
        ``twists`` are given.
    twists : (t, 6) array
        Platform twists ``(v, omega)``, omega in degrees per second; the leg
        speed is ``n . (v + omega x CB)`` with omega in rad/s.
    """

    max: Vec
    velocities: Vec = field(default_factory=lambda: np.zeros((0, 3)))
    twists: Vec = field(default_factory=lambda: np.zeros((0, 6)))
    kind: str = field(default="leg_velocity", init=False)

    def __post_init__(self) -> None:
        m = np.atleast_1d(np.asarray(self.max, dtype=float))
        if m.ndim != 1 or m.size < 1:
            raise ProblemError("max", "expected a number or one number per leg")
        if not np.all(np.isfinite(m)):
            raise ProblemError("max", "NaN or infinite number")
        if np.any(m <= 0):
            raise ProblemError("max", "speed bound must be > 0")
        m.setflags(write=False)
        object.__setattr__(self, "max", m)
        v = (
            np.asarray(self.velocities, dtype=float).reshape(-1, 3)
            if np.size(self.velocities)
            else np.zeros((0, 3))
        )
        for j, vel in enumerate(v, start=1):
            _vector(vel, f"velocities[{j}]", nonzero=True)
        v.setflags(write=False)
        object.__setattr__(self, "velocities", v)
        t = (
            np.asarray(self.twists, dtype=float).reshape(-1, 6)
            if np.size(self.twists)
            else np.zeros((0, 6))
        )
        for j, tw in enumerate(t, start=1):
            _vector(tw[:3], f"twists[{j}].v")
            _vector(tw[3:], f"twists[{j}].omega_deg_s")
            if not np.any(tw):
                raise ProblemError(f"twists[{j}]", "zero twist")
        t.setflags(write=False)
        object.__setattr__(self, "twists", t)
        if len(v) == 0 and len(t) == 0:
            raise ProblemError("velocities", "give at least one velocity or twist")

    def bound(self, leg: int) -> float:
        """The speed bound of leg ``leg`` (counted from 0)."""
        return float(self.max[leg] if self.max.size > 1 else self.max[0])

    @property
    def translations(self) -> Vec:
        """Every pure translation: the velocities and the twists without omega."""
        pure = self.twists[~np.any(self.twists[:, 3:], axis=1), :3]
        return np.concatenate([self.velocities, pure]) if len(pure) else self.velocities

    @property
    def rotating_twists(self) -> Vec:
        """The twists with a non-zero angular velocity, (t, 6), omega in deg/s."""
        return self.twists[np.any(self.twists[:, 3:], axis=1)]


@dataclass(frozen=True)
class LegLength:
    """``min <= rho_i <= max`` for every pose; either bound may be ``None``."""

    min: float | None = None
    max: float | None = None
    kind: str = field(default="leg_length", init=False)

    def __post_init__(self) -> None:
        _check_range(self, "a leg length")
        if self.max == 0:
            raise ProblemError("max", "max must be > 0")


@dataclass(frozen=True, eq=False)
class JointAngle:
    """Angle between ``A_iB_i`` and an axis at most ``max_deg`` for every pose.

    Attributes
    ----------
    joint : Joint
        ``BASE``: the axis is fixed in the base frame; ``PLATFORM``: it is
        given in the platform frame and turned by the pose's ``Rot``.
    axis : (3,) array
        The axis (normalised).
    max_deg : float
        Largest angle allowed, in ``(0, 180]`` degrees.
    """

    joint: Joint
    axis: Vec
    max_deg: float
    kind: str = field(default="joint_angle", init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.joint, Joint):
            object.__setattr__(self, "joint", Joint.parse(self.joint, "joint"))
        axis = _vector(self.axis, "axis", nonzero=True)
        axis = axis / np.linalg.norm(axis)
        axis.setflags(write=False)
        object.__setattr__(self, "axis", axis)
        deg = _finite(float(self.max_deg), "max_deg")
        if not 0 < deg <= 180:
            raise ProblemError("max_deg", f"must be in (0, 180], got {deg}")
        object.__setattr__(self, "max_deg", deg)


@dataclass(frozen=True)
class RailStroke:
    """Sliding robots: ``min <= s_i <= max`` for every pose; either may be ``None``."""

    min: float | None = None
    max: float | None = None
    kind: str = field(default="rail_stroke", init=False)

    def __post_init__(self) -> None:
        _check_range(self, None)


def _check_range(bounds: LegLength | RailStroke, nonnegative: str | None) -> None:
    """Validate optional ``min``/``max`` fields in place (``nonnegative``: what they bound)."""
    if bounds.min is None and bounds.max is None:
        raise ProblemError("min", "give min, max or both")
    for name in ("min", "max"):
        value = getattr(bounds, name)
        if value is not None:
            value = _finite(float(value), name)
            if nonnegative and value < 0:
                raise ProblemError(name, f"{nonnegative} cannot be negative")
            object.__setattr__(bounds, name, value)
    if bounds.min is not None and bounds.max is not None and bounds.min > bounds.max:
        raise ProblemError("max", f"min = {bounds.min} > max = {bounds.max}")


Constraint = LegVelocity | LegLength | JointAngle | RailStroke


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
        :class:`LegVelocity`, :class:`LegLength` or :class:`JointAngle`.
    title : str
    """

    robot: Robot
    plane: DesignPlane
    segments: tuple[Segment, ...] = ()
    boxes: tuple[Box, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    title: str = ""
    #: The ``[choose]`` table (:class:`~gough_design.choose_settings.ChooseSettings`), if any.
    choose: object | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "segments", tuple(self.segments))
        object.__setattr__(self, "boxes", tuple(self.boxes))
        object.__setattr__(self, "constraints", tuple(self.constraints))
        if not self.segments and not self.boxes:
            raise ProblemError("segment", "the workspace needs at least one [[segment]] or [[box]]")
        if not self.constraints:
            raise ProblemError("constraint", "at least one [[constraint]] is required")
        sliding = self.robot.kind is RobotKind.SLIDING
        for j, c in enumerate(self.constraints):
            if sliding and not isinstance(c, (LegVelocity, RailStroke)):
                raise ProblemError(
                    f"constraint[{j + 1}].kind",
                    f"{c.kind!r} is not defined for a sliding robot; "
                    'use "leg_velocity" or "rail_stroke"',
                )
            if not sliding and isinstance(c, RailStroke):
                raise ProblemError(
                    f"constraint[{j + 1}].kind", '"rail_stroke" is only for kind = "sliding"'
                )
            if isinstance(c, LegVelocity) and c.max.size not in (1, self.robot.legs):
                raise ProblemError(
                    f"constraint[{j + 1}].max",
                    f"{c.max.size} bounds for {self.robot.legs} legs; give one or one per leg",
                )

    @property
    def has_orientation_ranges(self) -> bool:
        """Whether some piece of the workspace spans a range of orientations."""
        pieces: tuple[Segment | Box, ...] = (*self.segments, *self.boxes)
        return any(p.euler_range_deg is not None for p in pieces)

    @property
    def plane_keys(self) -> tuple[int | None, ...]:
        """Keys of the design planes: ``(None,)`` if shared, else legs 1..n."""
        if self.robot.planes is Planes.SHARED:
            return (None,)
        return tuple(range(1, self.robot.legs + 1))

    def legs_of(self, key: int | None) -> tuple[int, ...]:
        """Legs (counted from 0) whose joints a design plane places."""
        return tuple(range(self.robot.legs)) if key is None else (key - 1,)
