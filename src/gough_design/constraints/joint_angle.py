"""``kind = "joint_angle"``: the angle between ``A_iB_i`` and an axis at most ``max_deg``.

The angle is ``arccos(g)`` with ``g = AB.a / |AB|`` (seed section 4 bounds
``|g|``; the contract bounds the angle itself, so the worst case is the
*minimum* of ``g``, not the maximum of ``|g|``).  The axis is fixed in the
base frame, or in the platform frame and turned by the pose's rotation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..problem import Joint, JointAngle, Problem
from ..workspace import Piece
from .base import (
    Carrier,
    CosItem,
    LegPose,
    Pinches,
    as_points,
    by_group,
    cos_carriers,
    cos_extremes,
    cos_pinches,
    face_planes,
    leg_poses,
    workspace_cos_range,
)

Array = NDArray[np.float64]


def _axis(c: JointAngle, lp: LegPose) -> Array:
    return c.axis if c.joint is Joint.BASE else lp.piece.rotation @ c.axis


def _level(c: JointAngle) -> float:
    return 0.0 if c.max_deg == 90 else abs(math.cos(math.radians(c.max_deg)))


def _items(c: JointAngle, problem: Problem, legs: Sequence[int]) -> tuple[list[CosItem], list[int]]:
    items: list[CosItem] = []
    slot: list[int] = []
    for k, leg in enumerate(legs):
        for lp in leg_poses(problem, leg):
            items.append((lp, _axis(c, lp), _level(c)))
            slot.append(k)
    return items, slot


def carriers(c: JointAngle, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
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
    if c.max_deg >= 180:
        return out
    items, slot = _items(c, problem, legs)
    for k, curves in zip(slot, cos_carriers(items, interior=c.max_deg > 90), strict=True):
        out[k] += curves
    if c.max_deg > 90:
        for (lp, _, _), k in zip(items, slot, strict=True):
            if lp.piece.kind == "box":
                out[k] += face_planes(lp)
    return out


def pinches(c: JointAngle, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
    # Pinch points are where interior curves touch end curves: none up to 90.
    if c.max_deg >= 180 or c.max_deg <= 90:
        return by_group(cos_pinches([]), [], len(legs))
    items, slot = _items(c, problem, legs)
    return by_group(cos_pinches(items), slot, len(legs))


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


def feasible(c: JointAngle, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
    R1, r1 = as_points(R1, r1)
    axis = c.axis if c.joint is Joint.BASE else None

    def axes(piece: Piece) -> Array:
        return (axis if axis is not None else piece.rotation @ c.axis)[None, :]

    _, gmin = workspace_cos_range(problem, leg, axes, R1, r1, key=c)
    return np.asarray(_degrees(gmin[0]) <= c.max_deg, dtype=bool)


def report(c: JointAngle, problem: Problem, R1: Array, r1: Array) -> dict[str, Any]:
    rows = [
        _worst(c, problem, leg, *as_points(R1[leg], r1[leg])) for leg in range(problem.robot.legs)
    ]
    angles = [float(_degrees(g)[0]) for g, _ in rows]
    leg = int(np.argmax(angles))
    piece, where = rows[leg][1][0]
    return {
        "kind": c.kind,
        "ok": angles[leg] <= c.max_deg,
        "joint": c.joint.value,
        "max_angle_deg": angles[leg],
        "leg": leg + 1,
        "pose": piece.describe(where),
    }
