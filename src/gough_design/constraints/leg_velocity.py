"""``kind = "leg_velocity"``: ``|rho_dot_i| <= max_i`` for every pose and velocity.

``rho_dot = AB.V / |AB| = |V| g`` with ``g`` the cosine of the leg with
``V``: the bound holds everywhere iff ``max |g| <= max_i / |V|`` over the
workspace, and it always holds when ``max_i >= |V|``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..problem import LegVelocity, Problem
from .base import (
    Carrier,
    CosItem,
    Pinches,
    as_points,
    by_group,
    cos_carriers,
    cos_extremes,
    cos_pinches,
    leg_poses,
    workspace_cos_range,
)

Array = NDArray[np.float64]


def _items(
    c: LegVelocity, problem: Problem, legs: Sequence[int]
) -> tuple[list[CosItem], list[int]]:
    """(pose, axis, level) items of every leg's binding velocities, and each item's leg slot."""
    V = c.translations
    speed = np.linalg.norm(V, axis=1)
    items: list[CosItem] = []
    slot: list[int] = []
    for k, leg in enumerate(legs):
        level = c.bound(leg) / speed
        fast = np.flatnonzero(level < 1)  # the others never bind: |leg speed| <= |V|
        for lp in leg_poses(problem, leg):
            items += [(lp, V[j] / speed[j], float(level[j])) for j in fast]
            slot += [k] * len(fast)
    return items, slot


def carriers(c: LegVelocity, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
    items, slot = _items(c, problem, legs)
    out: list[list[Carrier]] = [[] for _ in legs]
    for k, curves in zip(slot, cos_carriers(items), strict=True):
        out[k] += curves
    return out


def pinches(c: LegVelocity, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
    items, slot = _items(c, problem, legs)
    return by_group(cos_pinches(items), slot, len(legs))


def _worst(
    c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array
) -> tuple[Array, list[Any]]:
    """Largest |leg speed| (N,) and, per point, (piece, where, velocity index)."""
    best = np.full(R1.shape, -np.inf)
    where: list[Any] = [None] * R1.size
    for j, V in enumerate(c.translations):
        speed = float(np.linalg.norm(V))
        for lp in leg_poses(problem, leg):
            gmax, wmax, gmin, wmin = cos_extremes(lp, V / speed, R1, r1)
            s = speed * np.maximum(gmax, -gmin)
            upd = s > best
            best = np.where(upd, s, best)
            if R1.size == 1 and upd[0]:
                w = wmax if gmax[0] >= -gmin[0] else wmin
                where = [(lp.piece, w[0], j)]
    return best, where


def feasible(c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
    R1, r1 = as_points(R1, r1)
    V = c.translations
    speed = np.linalg.norm(V, axis=1)
    fast = speed > c.bound(leg)  # the others never bind: |leg speed| <= |V|
    if not fast.any():
        return np.ones(R1.shape, bool)
    V, speed = V[fast], speed[fast]
    gmax, gmin = workspace_cos_range(problem, leg, lambda _: V / speed[:, None], R1, r1, key=c)
    worst = np.max(speed[:, None] * np.maximum(gmax, -gmin), axis=0)
    return np.asarray(worst <= c.bound(leg), dtype=bool)


def report(c: LegVelocity, problem: Problem, R1: Array, r1: Array) -> dict[str, Any]:
    rows = [
        _worst(c, problem, leg, *as_points(R1[leg], r1[leg])) for leg in range(problem.robot.legs)
    ]
    speeds = [float(speed[0]) for speed, _ in rows]
    ratios = [s / c.bound(leg) for leg, s in enumerate(speeds)]
    leg = int(np.argmax(ratios))
    piece, where, j = rows[leg][1][0]
    return {
        "kind": c.kind,
        "ok": ratios[leg] <= 1.0,
        "max_speed": max(speeds),
        "max_ratio": ratios[leg],
        "leg": leg + 1,
        "pose": piece.describe(where),
        "velocity": j + 1,
    }
