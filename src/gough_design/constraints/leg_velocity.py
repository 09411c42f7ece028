"""``kind = "leg_velocity"``: ``|rho_dot_i| <= max_i`` for every pose and velocity.

``rho_dot = AB.V / |AB| = |V| g`` with ``g`` the cosine of the leg with
``V``: the bound holds everywhere iff ``max |g| <= max_i / |V|`` over the
workspace, and it always holds when ``max_i >= |V|``.

With ``along_path``, each segment with a speed adds its path velocity
``speed * (to - from) / |to - from|`` on that segment only: one more
(pose, axis, level) item per such segment, never applied elsewhere.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..kinematics import segment_cos_extremes, segment_cos_range
from ..problem import LegVelocity, Problem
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
        lps, axes, speeds = _path(c, problem, leg)[:3]
        items += [(lp, axes[i], c.bound(leg) / float(speeds[i])) for i, lp in enumerate(lps)]
        slot += [k] * len(lps)
    return items, slot


class _Path(NamedTuple):
    """The leg on the segments whose path velocity is checked, stacked once."""

    poses: list[LegPose]
    axes: Array  #: (m, 3) unit directions of the path velocities
    speeds: Array  #: (m,)
    starts: Array  #: (m, 3)
    disp: Array  #: (m, 3)
    w: Array  #: (m, 3) the platform direction on each segment


_EMPTY = _Path(
    [], np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
)

# A problem is immutable: each (constraint, leg)'s path poses are found once.
_PATHS: weakref.WeakKeyDictionary[Problem, dict[tuple[int, int, bool], _Path]] = (
    weakref.WeakKeyDictionary()
)


def _path(c: LegVelocity, problem: Problem, leg: int, every: bool = False) -> _Path:
    """The leg on every segment whose path velocity can bind (faster than the bound).

    ``every``: on every segment with a path velocity, binding or not (for ``check``).
    """
    if not c.along_path:
        return _EMPTY
    cache = _PATHS.setdefault(problem, {})
    key = (id(c), leg, every)
    if key not in cache:
        cache[key] = _find_path(c, problem, leg, every)
    return cache[key]


def _find_path(c: LegVelocity, problem: Problem, leg: int, every: bool) -> _Path:
    moving = [lp for lp in leg_poses(problem, leg) if lp.piece.velocity is not None]
    if not moving:
        return _EMPTY
    vel = np.array([lp.piece.velocity for lp in moving])
    speeds = np.linalg.norm(vel, axis=1)
    keep = speeds > (-1.0 if every else c.bound(leg))
    lps = [lp for lp, k in zip(moving, keep.tolist(), strict=True) if k]
    if not lps:
        return _EMPTY
    return _Path(
        lps,
        vel[keep] / speeds[keep, None],
        speeds[keep],
        np.array([lp.piece.start for lp in lps]),
        np.array([lp.piece.displacement for lp in lps]),
        np.array([lp.w for lp in lps]),
    )


_CHUNK = 1 << 18  #: segments x design points evaluated at once (memory bound)


def _path_worst(c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
    """Largest |leg speed| (N,) under the path velocities, each on its own segment."""
    worst = np.zeros(R1.shape)
    lps, axes, speeds, starts, disp, w = _path(c, problem, leg)
    if not lps:
        return worst
    u = lps[0].u
    step = max(1, _CHUNK // max(1, R1.size))
    for i in range(0, len(lps), step):
        sl = slice(i, i + step)
        # (segment, point, 3): X0 = start - A', A' = R1 u - r1 w.
        X0 = starts[sl, None, :] - (R1[None, :, None] * u - r1[None, :, None] * w[sl, None, :])
        hi, lo = segment_cos_range(X0, disp[sl, None, :], axes[sl, None, :])
        s = speeds[sl, None] * np.maximum(hi, -lo)
        worst = np.maximum(worst, s.max(axis=0))
    return worst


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
    best: Array = np.full(R1.shape, -np.inf)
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
    lps, axes, speeds, starts, disp, w = _path(c, problem, leg, every=R1.size == 1)
    if lps and R1.size == 1:
        X0 = starts - (R1[0] * lps[0].u - r1[0] * w)
        gmax, lmax, gmin, lmin = segment_cos_extremes(X0, disp, axes)
        s = speeds * np.maximum(gmax, -gmin)
        i = int(np.argmax(s))
        if s[i] > best[0]:
            best = np.array([s[i]])
            where = [(lps[i].piece, lmax[i] if gmax[i] >= -gmin[i] else lmin[i], "path")]
    elif lps:
        best = np.maximum(best, _path_worst(c, problem, leg, R1, r1))
    if R1.size == 1 and where[0] is None:
        # Only path speeds, all zero: no leg moves.
        best = np.zeros(1)
        where = [(leg_poses(problem, leg)[0].piece, 0.0, "path")]
    return best, where


def feasible(c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
    R1, r1 = as_points(R1, r1)
    V = c.translations
    speed = np.linalg.norm(V, axis=1)
    fast = speed > c.bound(leg)  # the others never bind: |leg speed| <= |V|
    worst = _path_worst(c, problem, leg, R1, r1)
    if fast.any():
        V, speed = V[fast], speed[fast]
        gmax, gmin = workspace_cos_range(problem, leg, lambda _: V / speed[:, None], R1, r1, key=c)
        worst = np.maximum(worst, np.max(speed[:, None] * np.maximum(gmax, -gmin), axis=0))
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
        "velocity": j + 1 if isinstance(j, int) else j,
    }
