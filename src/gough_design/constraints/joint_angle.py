"""``kind = "joint_angle"``: the angle between ``A_iB_i`` and an axis at most ``max_deg``.

The angle is ``arccos(g)`` with ``g = AB.a / |AB|`` (seed section 4 bounds
``|g|``; the contract bounds the angle itself, so the worst case is the
*minimum* of ``g``, not the maximum of ``|g|``).  The axis is fixed in the
base frame, or in the platform frame and turned by the pose's rotation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Self

import numpy as np
from numpy.typing import NDArray

from .. import tables
from .._types import Array
from ..answers import JointAngleCheck, Pose
from ..errors import ProblemError
from ..problem import Joint, Problem
from ..spans import Carrier, Pinches
from ..values import real, unit_rows, vector
from ..vocabulary import Side
from ..workspace import Piece
from .cosine import CosItem, cos_carriers, cos_extremes, cos_pinches, workspace_cos_range
from .fast import CosineAtLevel, FastTest, Pieces
from .kind import BoundRow, Constraint, Limit, Rows, register
from .poses import LegPose, as_points, leg_poses
from .shared import by_group, face_planes


def _axis(c: JointAngle, lp: LegPose) -> Array:
    return c.cosine.axis_of(lp.piece.rotation)


def _level(c: JointAngle) -> float:
    # The carriers' c in c^2 |X|^2 = (X.a)^2, the same conic for g = c and g = -c: so
    # |cos max_deg|.  The verdicts (feasible, report, the fast paths' CosineAtLevel)
    # compare the signed g, as the contract: 120 degrees allows g >= -0.5.
    return abs(c.cosine.level)


def _items(c: JointAngle, problem: Problem, legs: Sequence[int]) -> tuple[list[CosItem], list[int]]:
    items: list[CosItem] = []
    slot: list[int] = []
    for k, leg in enumerate(legs):
        for lp in leg_poses(problem, leg):
            items.append((lp, _axis(c, lp), _level(c)))
            slot.append(k)
    return items, slot


def _worst(
    c: JointAngle, problem: Problem, leg: int, R1: Array, r1: Array
) -> tuple[Array, list[Any]]:
    """Smallest cosine (N,) and, for one point, (piece, where) of it."""
    best = np.full(R1.shape, np.inf)
    where: list[Any] = [None]
    for lp in leg_poses(problem, leg):
        _, _, gmin, wmin = cos_extremes(lp, _axis(c, lp), R1, r1)
        upd = gmin < best
        best = np.where(upd, gmin, best)
        if R1.size == 1 and upd[0]:
            where = [(lp.piece, wmin[0])]
    return best, where


def _degrees(cosine: Array) -> Array:
    return np.asarray(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))), dtype=float)


@register
@dataclass(frozen=True, eq=False)
class JointAngle(Constraint):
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

    kind = "joint_angle"
    keys = frozenset({"kind", "joint", "axis", "max_deg"})

    joint: Joint
    axis: Array
    max_deg: float

    def __post_init__(self) -> None:
        if not isinstance(self.joint, Joint):
            object.__setattr__(self, "joint", Joint.parse(self.joint, "joint"))
        axis, ok = unit_rows(vector(self.axis, "axis", nonzero=True, limit=False))
        if not ok:
            raise ProblemError("axis", "zero vector")
        axis.setflags(write=False)
        object.__setattr__(self, "axis", axis)
        deg = real(self.max_deg, "max_deg")
        if not 0 < deg <= 180:
            raise ProblemError("max_deg", f"must be in (0, 180], got {deg}")
        object.__setattr__(self, "max_deg", deg)
        # The axis at a pose (base frame, or turned with the platform) and the signed
        # threshold, in one place: the engines and the fast paths read this test.
        test = CosineAtLevel(axis, deg, self.joint is Joint.PLATFORM)
        object.__setattr__(self, "cosine", test)

    #: The constraint as a fast-path test (set in ``__post_init__``).
    cosine: CosineAtLevel = dataclasses.field(init=False, repr=False, compare=False)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        joint = tables.required(table, "joint", where)
        axis = tables.numbers(tables.required(table, "axis", where), f"{where}.axis", length=3)
        max_deg = tables.number(tables.required(table, "max_deg", where), f"{where}.max_deg")
        return tables.build(lambda: cls(joint, tables.floats(axis), max_deg), where)

    def carriers(self, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
        """End (corner) curves, and for ``max_deg > 90`` the interior ones too.

        Up to 90 degrees the allowed leg directions form a convex cone ``K``
        (``AB.a >= |AB| cos max_deg``).  ``AB = P - A'`` is affine in the pose
        ``P``, so if ``AB`` lies in ``K`` at the ends of a segment (the corners
        of a box) it lies in ``K`` all along it (all through the box): the
        worst case is always at an end, and the interior critical curves carry
        no boundary.  Beyond 90 degrees the forbidden cone is the convex one and
        the interior curves are needed.

        Beyond 90 degrees the worst angle over a box also jumps where ``A'``
        enters the box through a face whose outward normal ``n`` has
        ``n.a < 0`` (the face ``A'`` would see the box's leg vectors through):
        just outside, every ``AB`` lies in the half-space ``AB.n <= 0`` and the
        angle stays below ``180 - angle(n, -a)``; inside, ``AB`` takes every
        direction near ``A'`` and the angle reaches 180.  So the faces' planes,
        the designs with ``A'`` on them, carry boundaries too.
        """
        out: list[list[Carrier]] = [[] for _ in legs]
        if self.max_deg >= 180:
            return out
        items, slot = _items(self, problem, legs)
        for k, curves in zip(slot, cos_carriers(items, interior=self.max_deg > 90), strict=True):
            out[k] += curves
        if self.max_deg > 90:
            for (lp, _, _), k in zip(items, slot, strict=True):
                if lp.piece.solid:
                    out[k] += face_planes(lp)
        return out

    def pinches(self, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
        # Pinch points are where interior curves touch end curves: none up to 90.
        if self.max_deg >= 180 or self.max_deg <= 90:
            return by_group(cos_pinches([]), [], len(legs))
        items, slot = _items(self, problem, legs)
        return by_group(cos_pinches(items), slot, len(legs))

    def fast_tests(self, leg: int, pieces: Pieces) -> list[FastTest]:
        return [self.cosine]

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        R1, r1 = as_points(R1, r1)

        def axes(piece: Piece) -> Array:
            return self.cosine.axis_of(piece.rotation)[None, :]

        _, gmin = workspace_cos_range(problem, leg, axes, R1, r1, key=self)
        return np.asarray(_degrees(gmin[0]) <= self.max_deg, dtype=bool)

    def report(self, problem: Problem, R1: Array, r1: Array) -> JointAngleCheck:
        rows = [
            _worst(self, problem, leg, *as_points(R1[leg], r1[leg]))
            for leg in range(problem.robot.legs)
        ]
        angles = [float(_degrees(g)[0]) for g, _ in rows]
        leg = int(np.argmax(angles))
        piece, where = rows[leg][1][0]
        return {
            "kind": self.kind,
            "ok": angles[leg] <= self.max_deg,
            "joint": self.joint.value,
            "max_angle_deg": angles[leg],
            "leg": leg + 1,
            "pose": piece.describe(where),
            "max_deg": self.max_deg,
        }

    def certified_rows(self, rows: Rows) -> None:
        # The rows maximise -cos: the largest angle is arccos(-max).
        q = rows.quantity("max_angle_deg", "angle")
        family = "cos_base" if self.joint is Joint.BASE else "cos_platform"
        if rows.for_pave and self.max_deg < 180:
            lo, hi = rows.cos_enclosure(self.max_deg)
            thr = (-hi, -lo)
        else:
            thr = (np.inf, np.inf)
        rows.each_pose(q, family, -1.0, thr, axis=self.axis)

    def verify_floor(self, name: str, problem: Problem, r1: Array, size: float) -> float:
        # Near 0 an angle is known from its cosine to sqrt(2 ulp) only, about 1e-6 degree.
        return 10.0

    def limits(self, reported: Collection[str]) -> list[Limit]:
        return [Limit("max_angle_deg", Side.MAX, self.max_deg)]

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        angle = float(record["max_angle_deg"])
        quantity = f"{self.joint.value} joint angle (deg)"
        return [
            BoundRow(
                quantity, angle, self.max_deg, angle / self.max_deg, record["leg"], record["pose"]
            )
        ]

    def bounds_record(self) -> dict[str, Any]:
        return {"joint": self.joint.value, "max_deg": self.max_deg}

    tight_sides = ("max",)
    largest_bound = 180.0

    def with_bound(self, side: str, t: float) -> JointAngle:
        return dataclasses.replace(self, max_deg=t)

    def label(self) -> str:
        return f"{self.joint.value} joint angle ≤ {self.max_deg:g}°"

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        worst = f"angle {number(record['max_angle_deg'])} deg (max {number(self.max_deg)})"
        return worst, str(record["leg"]), pose(record["pose"])
