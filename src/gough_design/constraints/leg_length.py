"""``kind = "leg_length"``: ``min <= rho_i <= max`` for every pose (DEMOCRAT's
workspace-inclusion region).

``|AB|^2`` is convex along a segment and over a box: the maximum is at an
end or a corner; the minimum at an end, at the foot of the perpendicular on
a segment, or the distance from ``A' = R1 u - r1 w`` to the box.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..problem import LegLength, Problem
from .base import (
    Carrier,
    LegPose,
    Pinches,
    as_points,
    by_group,
    face_pinches,
    join_owned,
    leg_poses,
    length_carriers,
    length_extremes,
    length_pinches,
)

Array = NDArray[np.float64]


def carriers(c: LegLength, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
    items: list[tuple[LegPose, float, bool]] = []
    slot: list[int] = []
    for k, leg in enumerate(legs):
        for lp in leg_poses(problem, leg):
            if c.min is not None and c.min > 0:
                items.append((lp, c.min, True))
                slot.append(k)
            if c.max is not None:
                items.append((lp, c.max, False))
                slot.append(k)
    out: list[list[Carrier]] = [[] for _ in legs]
    for k, curves in zip(slot, length_carriers(items), strict=True):
        out[k] += curves
    return out


def pinches(c: LegLength, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
    if c.min is None or c.min <= 0:
        return by_group(join_owned([]), [], len(legs))
    items = [(lp, c.min) for leg in legs for lp in leg_poses(problem, leg)]
    slot = [k for k, leg in enumerate(legs) for _ in leg_poses(problem, leg)]
    return by_group(join_owned([length_pinches(items), face_pinches(items)]), slot, len(legs))


def _extremes(
    problem: Problem, leg: int, R1: Array, r1: Array
) -> tuple[Array, Array, list[Any], list[Any]]:
    lo = np.full(R1.shape, np.inf)
    hi = np.full(R1.shape, -np.inf)
    wlo: list[Any] = [None]
    whi: list[Any] = [None]
    for lp in leg_poses(problem, leg):
        lmin, where_min, lmax, where_max = length_extremes(lp, R1, r1)
        if R1.size == 1:
            if lmin[0] < lo[0]:
                wlo = [(lp.piece, where_min[0])]
            if lmax[0] > hi[0]:
                whi = [(lp.piece, where_max[0])]
        lo = np.minimum(lo, lmin)
        hi = np.maximum(hi, lmax)
    return lo, hi, wlo, whi


def feasible(c: LegLength, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
    R1, r1 = as_points(R1, r1)
    lo, hi, _, _ = _extremes(problem, leg, R1, r1)
    ok = np.ones(R1.shape, bool)
    if c.min is not None:
        ok &= lo >= c.min
    if c.max is not None:
        ok &= hi <= c.max
    return ok


def report(c: LegLength, problem: Problem, R1: Array, r1: Array) -> dict[str, Any]:
    rows = [
        _extremes(problem, leg, *as_points(R1[leg], r1[leg])) for leg in range(problem.robot.legs)
    ]
    mins = [float(r[0][0]) for r in rows]
    maxs = [float(r[1][0]) for r in rows]
    kmin, kmax = int(np.argmin(mins)), int(np.argmax(maxs))
    ok = (c.min is None or mins[kmin] >= c.min) and (c.max is None or maxs[kmax] <= c.max)
    pmin, wmin = rows[kmin][2][0]
    pmax, wmax = rows[kmax][3][0]
    return {
        "kind": c.kind,
        "ok": bool(ok),
        "min_length": mins[kmin],
        "max_length": maxs[kmax],
        "min_leg": kmin + 1,
        "min_pose": pmin.describe(wmin),
        "max_leg": kmax + 1,
        "max_pose": pmax.describe(wmax),
    }
