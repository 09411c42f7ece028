"""The truth of sliding robots' tests, from their problem-file tables alone.

Seed section 5's formulas, written here independently of the engine (this
module imports no module of the package, as :mod:`.reference`): a leg's base
joint rides on a rail through ``R1 u`` of unit direction ``e``, its platform
joint is ``B = P + r1 Rot v`` (``P`` the platform centre, ``Rot`` from SciPy),
``D = B - R1 u``, and the rail coordinate ``s`` is the root of
``|D - s e| = L`` on the robot's branch:
``s = e.D -+ sqrt(disc)``, ``disc = (e.D)^2 - |D|^2 + L^2`` (``low``: minus),
a pose out of reach where ``disc < 0``.

Everything reads the problem file's tables (``tomllib.loads`` of a file, as a
test builds them): ``robot``'s ``base_angles_deg``/``platform_angles_deg`` or
``base_dirs``/``platform_dirs``, ``rail_dirs``, ``leg_length``,
``rail_branch``; ``segment``'s ``from``, ``to``, ``euler_deg``; ``box``'s ``min``,
``max``, ``euler_deg`` (the ``xyz`` sequence); ``plane``'s ``R1``, ``r1``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]

__all__ = [
    "flat_rail_doc",
    "design_grid",
    "grid_disagreements",
    "leg_frame",
    "leg_lengths",
    "piece_samples",
    "rail_coordinate",
    "rail_speeds",
    "rotation",
    "s_extremes",
]


def flat_rail_doc() -> dict[str, Any]:
    """A sliding robot whose rail speed is its bound at every design: three vertical
    rails, one pose, the twist along the rails at the bound (``max`` 0.1), beside a
    translation that is not (the rail speed property's first draw; its bench's too)."""
    return {
        "robot": {
            "kind": "sliding",
            "base_angles_deg": [0, 120, 240],
            "platform_angles_deg": [60, 180, 300],
            "leg_length": 0.9,
            "rail_dirs": [[0.0, 0, 1], [0, 0.0, 1], [0, 0, 1]],
            "rail_branch": "low",
        },
        "plane": {"R1": [0.0, 2.0], "r1": [0.0, 1.2]},
        "segment": [{"from": [0.0, 0.0, 0.6], "to": [0.0, 0.0, 0.6], "euler_deg": [0, 0, 0.0]}],
        "box": [],
        "constraint": [
            {
                "kind": "leg_velocity",
                "max": 0.1,
                "velocities": [[0.05, 0.0, 0.1]],
                "twists": [{"v": [0.0, 0.0, 0.1], "omega_deg_s": [0.0, 0.0, 0.0]}],
            }
        ],
    }


def rotation(table: Mapping[str, Any]) -> Array:
    """A piece's ``Rot`` (3, 3) from its ``euler_deg`` (none: the identity)."""
    rot = Rotation.from_euler("xyz", table.get("euler_deg", [0, 0, 0]), degrees=True)
    out: Array = rot.as_matrix()
    return out


def piece_samples(doc: Mapping[str, Any], n: int, m: int) -> list[tuple[Array, Array]]:
    """``(positions (k, 3), Rot (3, 3))`` of every piece: each segment at ``n`` values of
    lambda (its ends included), then each box on an ``m^3`` grid (corners and faces
    included)."""
    out = []
    lam = np.linspace(0.0, 1.0, n)
    for seg in doc.get("segment", []):
        a, b = np.array(seg["from"], float), np.array(seg["to"], float)
        out.append((a + lam[:, None] * (b - a), rotation(seg)))
    t = np.linspace(0.0, 1.0, m)
    for box in doc.get("box", []):
        lo, hi = np.array(box["min"], float), np.array(box["max"], float)
        g = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1).reshape(-1, 3)
        out.append((lo + g * (hi - lo), rotation(box)))
    return out


def leg_lengths(robot: Mapping[str, Any]) -> Array:
    """Every leg's length (legs,): ``leg_length`` is one number or one per leg."""
    legs = len(robot.get("base_dirs", robot.get("base_angles_deg", [])))
    out: Array = np.broadcast_to(np.asarray(robot["leg_length"], float), (legs,))
    return out


def leg_frame(robot: Mapping[str, Any], leg: int) -> tuple[Array, Array, Array]:
    """``(u, v, e)`` of leg ``leg`` (from 0): the base and platform joint directions (from
    the angles, or the given directions made unit) and the unit rail direction."""
    if "base_dirs" in robot:
        u = np.array(robot["base_dirs"][leg], float)
        v = np.array(robot["platform_dirs"][leg], float)
        u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    else:
        a = np.radians(robot["base_angles_deg"][leg])
        b = np.radians(robot["platform_angles_deg"][leg])
        u = np.array([np.cos(a), np.sin(a), 0.0])
        v = np.array([np.cos(b), np.sin(b), 0.0])
    e = np.array(robot["rail_dirs"][leg], float)
    e /= np.linalg.norm(e)
    return u, v, e


def rail_coordinate(D: Array, e: Array, L: float, branch: str) -> tuple[Array, Array]:
    """``(s, disc)`` for ``D = B - R1 u`` of any shape (..., 3): the rail coordinate on
    ``branch`` (``"low"`` or ``"high"``; ``s`` at ``disc = 0`` out of reach) and the
    discriminant ``(e.D)^2 - |D|^2 + L^2``."""
    eD = D @ e
    disc = eD**2 - np.einsum("...i,...i->...", D, D) + L**2
    root = np.sqrt(np.maximum(disc, 0.0))
    s = eD - root if branch == "low" else eD + root
    return s, disc


def s_extremes(
    doc: Mapping[str, Any], R1: float, r1: float, n: int, m: int
) -> list[dict[str, float]]:
    """Per leg at one design: the sampled ``min`` and ``max`` of ``s`` and the smallest
    discriminant ``disc`` over :func:`piece_samples` ``(doc, n, m)``."""
    robot = doc["robot"]
    lengths = leg_lengths(robot)
    pieces = piece_samples(doc, n, m)
    out = []
    for leg in range(len(lengths)):
        u, v, e = leg_frame(robot, leg)
        s_all, d_all = [], []
        for P, rot in pieces:
            s, disc = rail_coordinate(
                P + r1 * (rot @ v) - R1 * u, e, lengths[leg], robot["rail_branch"]
            )
            s_all.append(s)
            d_all.append(disc)
        s, disc = np.concatenate(s_all), np.concatenate(d_all)
        out.append({"min": float(s.min()), "max": float(s.max()), "disc": float(disc.min())})
    return out


def rail_speeds(
    doc: Mapping[str, Any], R1: float, r1: float, n: int = 20001, m: int = 41
) -> tuple[float, float]:
    """(largest sampled rail speed over legs, poses and motions, smallest discriminant) at
    one design, of ``doc``'s first ``leg_velocity`` constraint over :func:`piece_samples`
    ``(doc, n, m)``.

    The rail speed is ``|AB . V / (e . AB)|`` (docs/certified.md), ``AB = D - s e``, ``V``
    each translation of ``velocities`` and ``v + omega x CB`` (``CB = r1 Rot v``) of each
    twist; a pose out of reach (``disc <= 0``) has none.
    """
    robot = doc["robot"]
    c = next(c for c in doc["constraint"] if c["kind"] == "leg_velocity")
    lengths = leg_lengths(robot)
    pieces = piece_samples(doc, n, m)
    worst, reach = 0.0, np.inf
    for leg in range(len(lengths)):
        u, v, e = leg_frame(robot, leg)
        for P, rot in pieces:
            CB = r1 * (rot @ v)
            D = P + CB - R1 * u
            s, disc = rail_coordinate(D, e, lengths[leg], robot["rail_branch"])
            reach = min(reach, float(disc.min()))
            AB = D - s[:, None] * e
            motions = [np.array(V, float) for V in c.get("velocities", [])]
            for tw in c.get("twists", []):
                omega = np.radians(np.array(tw.get("omega_deg_s", [0, 0, 0]), float))
                motions.append(np.array(tw.get("v", [0, 0, 0]), float) + np.cross(omega, CB))
            inside = disc > 0  # out of reach (a violation found above): no speed
            for V in motions:
                if inside.any():
                    speed = np.abs(AB[inside] @ V / (AB[inside] @ e))
                    worst = max(worst, float(np.max(speed)))
    return worst, float(reach)


def design_grid(doc: Mapping[str, Any], n: int) -> tuple[Array, Array]:
    """An ``n`` x ``n`` grid of designs over ``doc``'s plane, flattened: ``(R1, r1)``."""
    x0, x1 = doc["plane"]["R1"]
    y0, y1 = doc["plane"]["r1"]
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    return gx.ravel(), gy.ravel()


def grid_disagreements(
    region: Any,
    doc: Mapping[str, Any],
    truth: Callable[[Array, Array], NDArray[np.bool_]],
    n: int,
    margin: float,
) -> tuple[int, int]:
    """Judge a region (a shapely geometry) on :func:`design_grid` ``(doc, n)`` against
    ``truth(R1, r1)`` (the sampled verdicts): every design where they disagree must lie
    within ``margin`` of the region's boundary.  Returns (designs the truth accepts,
    disagreements)."""
    import shapely

    R1, r1 = design_grid(doc, n)
    right = truth(R1, r1)
    answer = shapely.contains_xy(region, R1, r1) if not region.is_empty else np.zeros_like(right)
    wrong = np.nonzero(answer != right)[0]
    if len(wrong):
        dist = shapely.distance(region.boundary, shapely.points(R1[wrong], r1[wrong]))
        assert np.all(dist <= margin), (len(wrong), float(dist.max()))
    return int(right.sum()), len(wrong)
