"""The ``joint_angle`` kind: the angle between ``A_iB_i`` and an axis at most ``max_deg``.

The contract (docs/format.md) bounds the angle between the leg vector
``AB = OC + Rot (r1 v) - R1 u`` and the axis (fixed in the base frame, or in
the platform frame and turned by ``Rot``): ``arccos`` of the *signed* cosine
``AB.a / |AB|``, in [0, 180] degrees.  So an axis pointing away from the legs
gives angles near 180, and a ``max_deg`` above 90 is a real bound (every leg
must lean at least ``180 - max_deg`` away from the axis).  The angle to the
axis's *line* (``arccos |AB.a| / |AB|``) would be a different constraint: it
is never above 90, so every bound from 90 on would hold everywhere.

The truth in this file is a dense sampling of that angle with numpy and
SciPy's rotations, written here from the contract's formulas; the problems
are built through the public classes from the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import (
    DesignPlane,
    JointAngle,
    Problem,
    Robot,
    Segment,
    check,
    correct_region,
)
from gough_design.load import parse_problem
from gough_design.testing import reference as ref

Array = NDArray[np.float64]

#: Three legs: base joints on a circle, platform joints turned by 60 degrees.
BASE = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (0, 120, 240)]
PLATFORM = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (60, 180, 300)]
PLANE = ((-1.0, 2.0), (-1.0, 2.0))


@dataclass(frozen=True)
class Path:
    """Segments ``(start, end, euler_deg)`` (sequence ``xyz``) above the base."""

    segments: tuple[tuple[list[float], list[float], list[float]], ...]


SHORT = Path(
    (
        ([-0.3, -0.2, 0.8], [0.3, 0.1, 1.0], [10.0, 0.0, 0.0]),
        ([0.3, 0.1, 1.0], [0.0, 0.3, 1.2], [0.0, -8.0, 15.0]),
    )
)


def _long_path(n: int = 48) -> Path:
    """``n`` segments of a helix (more than the region's filter threshold of pieces)."""
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    pts = np.stack([0.35 * np.cos(t), 0.35 * np.sin(t), 0.9 + 0.1 * np.sin(3 * t)], axis=1)
    return Path(
        tuple(
            (pts[k].tolist(), pts[k + 1].tolist(), [4.0 * math.sin(k), 0.0, 3.0 * k % 20.0])
            for k in range(n)
        )
    )


def _problem(path: Path, joint: str, axis: list[float], max_deg: float) -> Problem:
    return Problem(
        Robot(np.array(BASE), np.array(PLATFORM)),
        DesignPlane(*PLANE),
        segments=tuple(Segment(s, e, eu) for s, e, eu in path.segments),
        constraints=(JointAngle(joint, axis, max_deg),),
    )


def worst_angle(
    path: Path,
    joint: str,
    axis: list[float],
    R1: Any,
    r1: Any,
    samples: int = 2001,
    legs: tuple[int, ...] = (0, 1, 2),
) -> Array:
    """Largest angle (degrees) over the legs and sampled poses, per design (N,)."""
    R1 = np.atleast_1d(np.asarray(R1, float))
    r1 = np.atleast_1d(np.asarray(r1, float))
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    lam = np.linspace(0.0, 1.0, samples)
    out = np.full(R1.shape, -np.inf)
    for start, end, euler in path.segments:
        rot = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
        C = np.asarray(start) + lam[:, None] * (np.asarray(end) - np.asarray(start))
        ax = a if joint == "base" else rot @ a
        for leg in legs:
            u, v = BASE[leg], PLATFORM[leg]
            AB = (
                C[None, :, :]
                + r1[:, None, None] * (rot @ np.asarray(v))[None, None, :]
                - R1[:, None, None] * np.asarray(u)[None, None, :]
            )
            cos = (AB @ ax) / np.linalg.norm(AB, axis=2)
            out = np.maximum(out, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max(axis=1))
    return out


def _grid(n: int) -> tuple[Array, Array]:
    (x0, x1), (y0, y1) = PLANE
    gx, gy = np.meshgrid(np.linspace(x0, x1, n + 2)[1:-1], np.linspace(y0, y1, n + 2)[1:-1])
    return gx.ravel(), gy.ravel()


def _assert_region_is_the_sampled_one(
    problem: Problem, path: Path, joint: str, axis: list[float], max_deg: float, n: int
) -> tuple[int, int]:
    """The region's membership on an ``n x n`` grid is the sampled angle's verdict.

    Designs within 0.05 degree of the bound are not judged (the sampling
    reaches the worst pose within far less).  Returns the numbers of judged
    feasible and infeasible designs.
    """
    region = correct_region(problem)[None]
    R1, r1 = _grid(n)
    angle = worst_angle(path, joint, axis, R1, r1)
    judged = np.abs(angle - max_deg) > 0.05
    truth = angle <= max_deg
    inside = shapely.contains_xy(region, R1, r1)
    wrong = np.flatnonzero(judged & (inside != truth))
    assert not wrong.size, [
        (float(R1[i]), float(r1[i]), float(angle[i]), bool(inside[i])) for i in wrong[:5]
    ]
    return int(np.sum(judged & truth)), int(np.sum(judged & ~truth))


# The cases: (joint, axis, max_deg, whether some designs hold, whether some fail).
CASES = [
    ("base", [0.0, 0.0, 1.0], 40.0, True, True),
    ("base", [0.0, 0.0, -1.0], 150.0, True, True),  # away from the legs, above 90
    ("base", [0.0, 0.0, -1.0], 60.0, False, True),  # away, below 90: nothing holds
    ("base", [1.0, 0.2, 0.5], 135.0, True, True),
    ("platform", [0.3, 1.0, 0.4], 120.0, True, True),
    ("platform", [0.2, -0.1, -1.0], 150.0, True, True),  # platform axis away from the legs
]


@pytest.mark.parametrize(("joint", "axis", "max_deg", "some_hold", "some_fail"), CASES)
def test_region_is_decided_by_the_signed_angle(
    joint: str, axis: list[float], max_deg: float, some_hold: bool, some_fail: bool
) -> None:
    problem = _problem(SHORT, joint, axis, max_deg)
    hold, fail = _assert_region_is_the_sampled_one(problem, SHORT, joint, axis, max_deg, 21)
    assert (hold > 0) == some_hold and (fail > 0) == some_fail, (hold, fail)


def test_an_axis_away_from_the_legs_below_90_leaves_nothing() -> None:
    # Every leg points up (C is at least 0.8 above the base plane, the platform
    # tilts by at most 10 degrees and |r1| <= 2), so its angle with -z exceeds 90.
    problem = _problem(SHORT, "base", [0.0, 0.0, -1.0], 60.0)
    R1, r1 = _grid(9)
    assert worst_angle(SHORT, "base", [0.0, 0.0, -1.0], R1, r1).min() > 90
    assert correct_region(problem)[None].is_empty


@pytest.mark.parametrize(("joint", "axis", "max_deg", "some_hold", "some_fail"), CASES)
def test_check_reports_the_sampled_worst_angle(
    joint: str, axis: list[float], max_deg: float, some_hold: bool, some_fail: bool
) -> None:
    problem = _problem(SHORT, joint, axis, max_deg)
    for R1, r1 in [(0.2, 0.3), (1.5, -0.6), (-0.8, 1.7), (0.9, 0.9)]:
        sampled = float(worst_angle(SHORT, joint, axis, R1, r1, samples=20001)[0])
        row = check(problem, R1, r1)["constraints"][0]
        assert row["kind"] == "joint_angle"
        got = row["max_angle_deg"]
        # A sampled pose's angle is attained: the worst is no smaller; and the
        # samples (1/20000 of a segment apart) come within 1e-4 degree of it.
        assert sampled - 1e-9 <= got <= sampled + 1e-4, (R1, r1, got, sampled)
        assert row["ok"] == (got <= max_deg)


def test_feasible_is_the_signed_angle_pointwise() -> None:
    # The kind's own pointwise verdict, leg by leg, with max_deg above 90 and
    # an axis away from the legs.
    axis, max_deg = [0.0, 0.0, -1.0], 150.0
    problem = _problem(SHORT, "base", axis, max_deg)
    c = problem.constraints[0]
    R1, r1 = _grid(15)
    for leg in range(3):
        angle = worst_angle(SHORT, "base", axis, R1, r1, legs=(leg,))
        judged = np.abs(angle - max_deg) > 0.05
        got = c.feasible(problem, leg, R1, r1)
        assert np.array_equal(got[judged], (angle <= max_deg)[judged]), leg


@pytest.mark.slow
@pytest.mark.parametrize(
    ("joint", "axis", "max_deg"),
    [("base", [0.0, 0.0, -1.0], 150.0), ("platform", [0.2, -0.1, -1.0], 150.0)],
)
def test_long_path_region_and_check_use_the_signed_angle(
    joint: str, axis: list[float], max_deg: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # More pieces than the region's filter threshold: the working-set filter
    # (relevance.py) proves most pieces with its own cosine bounds, and check
    # evaluates the worst pieces it picks; both must follow the signed angle.
    from gough_design import relevance

    calls: list[str] = []
    for name in ("filtered_region", "worst_pieces"):
        real = getattr(relevance, name)

        def counted(*args: Any, _real: Any = real, _name: str = name, **kw: Any) -> Any:
            calls.append(_name)
            return _real(*args, **kw)

        monkeypatch.setattr(relevance, name, counted)
    path = _long_path()
    problem = _problem(path, joint, axis, max_deg)
    hold, fail = _assert_region_is_the_sampled_one(problem, path, joint, axis, max_deg, 13)
    assert hold > 0 and fail > 0, (hold, fail)
    for R1, r1 in [(0.2, 0.3), (1.5, -0.6)]:
        sampled = float(worst_angle(path, joint, axis, R1, r1, samples=4001)[0])
        got = check(problem, R1, r1)["constraints"][0]["max_angle_deg"]
        assert sampled - 1e-9 <= got <= sampled + 1e-3, (R1, r1, got, sampled)
    assert set(calls) == {"filtered_region", "worst_pieces"}  # the fast paths ran


# --- over a box: the worst angle jumps where the box holds the base joint ----------------


def test_angle_jumps_where_the_box_holds_the_base_joint() -> None:
    # A' = R1 u - r1 w = (-r1, 0, R1) and the box [-0.2, 0.2]^3, a = e_z.  By
    # hand: A' inside the box gives every direction (180 degrees); below it
    # every AB points up (at most 90); beside it (|r1| > 0.2, R1 > -0.2) the
    # worst is towards the near bottom edge, at eps = |r1| - 0.2 across:
    # cos = -(R1 + 0.2) / hypot(eps, R1 + 0.2).  So, with t = tan(180 - max):
    # infeasible iff R1 > -0.2 and max(0, |r1| - 0.2) < (R1 + 0.2) t.
    d: dict[str, Any] = {
        "robot": {"base_dirs": [[0, 0, 1]], "platform_dirs": [[1, 0, 0]]},
        "plane": {"R1": [-1, 1], "r1": [-1, 1]},
        "box": [{"min": [-0.2, -0.2, -0.2], "max": [0.2, 0.2, 0.2]}],
        "constraint": [
            {"kind": "joint_angle", "joint": "platform", "axis": [0, 0, 1], "max_deg": 174.25}
        ],
    }
    problem = parse_problem(d)
    region = correct_region(problem)[None]
    t = np.tan(np.radians(180 - 174.25))
    # Infeasible: the 1.2 x 0.4 rectangle and two triangles of legs 1.2, 1.2 t.
    area = 4 - (1.2 * 0.4 + 2 * 0.5 * 1.2 * 1.2 * t)
    tol = 1e-6 * problem.plane.diagonal
    assert abs(region.area - area) <= 2 * region.length * tol
    g = np.linspace(-0.99, 0.99, 67)
    R1, r1 = (x.ravel() for x in np.meshgrid(g, g))
    slack = (R1 + 0.2) * t - np.maximum(0, np.abs(r1) - 0.2)
    judged = (np.abs(R1 + 0.2) > 1e-3) & (np.abs(slack) > 1e-3)
    truth = ~((R1 > -0.2) & (slack > 0))
    inside = shapely.contains_xy(region, R1, r1)
    assert np.array_equal(inside[judged], truth[judged])
    # The reference agrees at designs inside the box (the answer's old error).
    assert not ref.feasible(problem, None, [-0.1975, 0.1], [-0.1975, 0.0]).any()
