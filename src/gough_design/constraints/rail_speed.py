"""The exact worst rail speed of a sliding robot at one design: ``check``'s record of a
``leg_velocity`` constraint there.

With ``D = OC + r1 w - R1 u``, ``D_perp = D - (e.D) e`` and the platform joint's
velocity ``V`` (a translation, ``v + omega x CB`` for a twist, the segment's
path twist), the rail coordinate ``s = e.D + sigma sqrt(L^2 - |D_perp|^2)``
moves at

    s_dot = grad(s) . V = e.V - sigma (D_perp . V) / sqrt(L^2 - |D_perp|^2)

(equal to ``AB . V / (e . AB)``).  On a segment at a fixed orientation ``V``
is constant and ``D_perp = D0 + lambda d`` is affine: with ``a = D0.V``,
``b = d.V``, ``q0 = |D0|^2``, ``q1 = D0.d``, ``q2 = |d|^2`` (perpendicular
parts), ``f = (a + b lambda) / sqrt(Q)``, ``Q = L^2 - q0 - 2 q1 lambda - q2
lambda^2``, the numerator of ``f'`` is linear,
``b (L^2 - q0) + a q1 + lambda (a q2 - b q1)``: the extremes of ``s_dot`` are
at the ends or at its one root.  Over a box, ``f`` depends on ``D_perp``
alone, a point of the box's projection on the plane normal to ``e``, and has
no critical point in that plane (``grad f = 0`` needs ``V_perp (L^2 - |x|^2)
+ (x.V_perp) x = 0``, which gives ``V_perp L^2 = 0``): its extremes are on the
projection's boundary, the projections of the box's edges, each a segment.
A pose out of reach (``Q < 0``, concave in lambda: at an end or a corner)
is a violation; at the edge of reach the rail speed is unbounded.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._types import Array
from ..problem import Branch
from .poses import leg_poses

if TYPE_CHECKING:
    from ..problem import Problem
    from .leg_velocity import LegVelocity

__all__ = ["rail_speed_report", "rail_speed_values", "rail_speed_worst"]


def _motions(c: LegVelocity, piece: Any, cb: Array) -> list[tuple[Array, Any]]:
    """The platform joint's velocities on one piece and their labels (check's record)."""
    out: list[tuple[Array, Any]] = [(V, j) for j, V in enumerate(c.translations)]
    rotating = c.rotating_twists
    twist_index = [k for k, t in enumerate(c.twists) if np.any(t[3:])]
    for k, t in zip(twist_index, rotating, strict=True):
        out.append((t[:3] + np.cross(np.radians(t[3:]), cb), ("twist", k)))
    if c.along_path and piece.kind == "segment" and piece.moves:
        v = piece.velocity if piece.velocity is not None else np.zeros(3)
        if piece.omega_deg_s is not None:
            v = v + np.cross(np.radians(piece.omega_deg_s), cb)
        out.append((np.asarray(v, float), "path"))
    return out


def rail_speed_worst(
    c: LegVelocity, problem: Problem, leg: int, R1: float, r1: float
) -> tuple[float, float, Any, Any, Any]:
    """``(largest |s_dot|, smallest Q, piece, where, label)`` of one leg at one design.

    ``Q = L^2 - |D_perp|^2`` (negative: a pose out of reach, then the speed is
    NaN); ``where`` is a segment's lambda or a box's point; ``label`` the
    motion (``j``: the j-th translation from 0, ``("twist", k)``, ``"path"``).
    """
    robot = problem.robot
    assert robot.rail_dirs is not None and robot.leg_length is not None
    e = np.asarray(robot.rail_dirs[leg], float)
    e = e / np.linalg.norm(e)
    L2 = float(robot.leg_length[leg]) ** 2
    sigma = 1.0 if robot.rail_branch is Branch.HIGH else -1.0
    u = np.asarray(robot.base_dirs[leg], float)
    best: tuple[float, Any, Any, Any] = (-np.inf, None, None, None)
    qmin: tuple[float, Any, Any] = (np.inf, None, None)
    for lp in leg_poses(problem, leg):
        piece = lp.piece
        c0 = r1 * lp.w - R1 * u
        starts, disp = piece.edge_arrays()
        D0 = starts + c0
        P0 = D0 - np.outer(D0 @ e, e)
        dp = disp - np.outer(disp @ e, e)
        q0 = np.einsum("ij,ij->i", P0, P0)
        q1 = np.einsum("ij,ij->i", P0, dp)
        q2 = np.einsum("ij,ij->i", dp, dp)
        # reach: Q at the edges' ends (its least value over the piece)
        ends = np.stack([L2 - q0, L2 - q0 - 2 * q1 - q2], axis=1)
        k = int(np.argmin(ends))
        if ends.flat[k] < qmin[0]:
            edge, end = divmod(k, 2)
            at: Any = float(end) if piece.kind == "segment" else starts[edge] + end * disp[edge]
            qmin = (float(ends.flat[k]), piece, at)
        for V, label in _motions(c, piece, r1 * lp.w):
            a = P0 @ V
            b = dp @ V
            num0 = b * (L2 - q0) + a * q1
            den = a * q2 - b * q1
            with np.errstate(divide="ignore", invalid="ignore"):
                star = np.where(den != 0, -num0 / den, 0.0)
            lams = np.stack([np.zeros_like(a), np.ones_like(a), np.clip(star, 0.0, 1.0)], axis=1)
            Q = L2 - q0[:, None] - 2 * q1[:, None] * lams - q2[:, None] * lams**2
            with np.errstate(divide="ignore", invalid="ignore"):
                sdot = e @ V - sigma * (a[:, None] + b[:, None] * lams) / np.sqrt(Q)
            speed = np.abs(np.where(Q > 0, sdot, np.inf))
            j = int(np.argmax(speed))
            if speed.flat[j] > best[0]:
                edge, which = divmod(j, 3)
                lam = float(lams[edge, which])
                where: Any = lam if piece.kind == "segment" else starts[edge] + lam * disp[edge]
                best = (float(speed.flat[j]), piece, where, label)
    if qmin[0] < 0:
        return np.nan, qmin[0], qmin[1], qmin[2], None
    return best[0], qmin[0], best[1], best[2], best[3]


def rail_speed_report(c: LegVelocity, problem: Problem, R1: Array, r1: Array) -> dict[str, Any]:
    """The ``check`` record of a ``leg_velocity`` constraint on a sliding robot.

    The keys of a Gough robot's (``max_speed`` is the largest ``|s_dot|``), and
    ``reachable``; a pose out of reach is a violation (``max_speed``,
    ``max_ratio``, ``velocity`` are then ``None``; ``leg`` and ``pose`` say
    where the pose out of reach is).
    """
    legs = problem.robot.legs
    rows = [
        rail_speed_worst(c, problem, leg, float(R1[leg]), float(r1[leg])) for leg in range(legs)
    ]
    reach = [r[1] for r in rows]
    far = int(np.argmin(reach))
    if reach[far] < 0:
        _, _, piece, where, _ = rows[far]
        return {
            "kind": c.kind,
            "ok": False,
            "max_speed": None,
            "max_ratio": None,
            "leg": far + 1,
            "pose": piece.describe(where),
            "velocity": None,
            "reachable": False,
            "max": c.bounds_record()["max"],
        }
    ratios = [r[0] / c.bound(leg) for leg, r in enumerate(rows)]
    leg = int(np.argmax(ratios))
    speed, _, piece, where, label = rows[leg]
    record: dict[str, Any] = {
        "kind": c.kind,
        "ok": bool(ratios[leg] <= 1.0),
        "max_speed": max(r[0] for r in rows),
        "max_ratio": float(ratios[leg]),
        "leg": leg + 1,
        "pose": piece.describe(where),
        "velocity": label + 1
        if isinstance(label, int)
        else label
        if isinstance(label, str)
        else "twist",
        "reachable": True,
        "max": c.bounds_record()["max"],
    }
    if isinstance(label, tuple):
        record["twist"] = label[1] + 1
    return record


def rail_speed_values(c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
    """The largest ``|s_dot|`` of one leg at designs (N,), NaN where a pose is out of
    reach: :func:`rail_speed_worst`'s number, every design at once (``choose``'s nodes).

    Examples
    --------
    >>> import tomllib
    >>> from gough_design.load import parse_problem
    >>> from gough_design.testing.problems import SLIDING_RAIL_TOML
    >>> from gough_design.constraints.leg_velocity import LegVelocity
    >>> p = parse_problem(tomllib.loads(SLIDING_RAIL_TOML))
    >>> c = LegVelocity(1.0, velocities=[[0.1, 0.0, 0.0]])
    >>> v = rail_speed_values(c, p, 0, np.array([1.0, 1.0]), np.array([0.3, 0.9]))
    >>> bool(v[0] == rail_speed_worst(c, p, 0, 1.0, 0.3)[0]), bool(np.isnan(v[1]))
    (True, True)
    """
    robot = problem.robot
    assert robot.rail_dirs is not None and robot.leg_length is not None
    e = np.asarray(robot.rail_dirs[leg], float)
    e = e / np.linalg.norm(e)
    L2 = float(robot.leg_length[leg]) ** 2
    sigma = 1.0 if robot.rail_branch is Branch.HIGH else -1.0
    u = np.asarray(robot.base_dirs[leg], float)
    R1 = np.ravel(np.asarray(R1, float))
    r1 = np.ravel(np.asarray(r1, float))
    worst = np.full(len(R1), -np.inf)
    reach = np.full(len(R1), np.inf)
    for lp in leg_poses(problem, leg):
        piece = lp.piece
        starts, disp = piece.edge_arrays()
        dp = disp - np.outer(disp @ e, e)  # (E, 3)
        q2 = np.einsum("ij,ij->i", dp, dp)
        c0 = r1[:, None] * lp.w - R1[:, None] * u  # (N, 3)
        D0 = starts[None] + c0[:, None, :]  # (N, E, 3)
        P0 = D0 - (D0 @ e)[..., None] * e
        q0 = np.einsum("nei,nei->ne", P0, P0)
        q1 = np.einsum("nei,ei->ne", P0, dp)
        reach = np.minimum(reach, np.minimum(L2 - q0, L2 - q0 - 2 * q1 - q2).min(axis=1))
        # the motions: constant on the piece, CB = r1 w per design
        cb = r1[:, None] * lp.w  # (N, 3)
        motions = [np.broadcast_to(V, (len(R1), 3)) for V in c.translations]
        for t in c.rotating_twists:
            motions.append(t[:3] + np.cross(np.radians(t[3:]), cb))
        if c.along_path and piece.kind == "segment" and piece.moves:
            v = piece.velocity if piece.velocity is not None else np.zeros(3)
            if piece.omega_deg_s is not None:
                motions.append(v + np.cross(np.radians(piece.omega_deg_s), cb))
            else:
                motions.append(np.broadcast_to(np.asarray(v, float), (len(R1), 3)))
        for V in motions:
            a = np.einsum("nei,ni->ne", P0, V)
            b = V @ dp.T  # (N, E)
            num0 = b * (L2 - q0) + a * q1
            den = a * q2 - b * q1
            with np.errstate(divide="ignore", invalid="ignore"):
                star = np.where(den != 0, -num0 / den, 0.0)
                for lam in (0.0, 1.0, np.clip(star, 0.0, 1.0)):
                    Q = L2 - q0 - 2 * q1 * lam - q2 * lam**2
                    sdot = (V @ e)[:, None] - sigma * (a + b * lam) / np.sqrt(Q)
                    speed = np.abs(np.where(Q > 0, sdot, np.inf))
                    worst = np.maximum(worst, speed.max(axis=1))
    out: Array = np.where(reach >= 0, worst, np.nan)
    return out
