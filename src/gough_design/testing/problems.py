"""Hand-made design problems, one feature each, and the tolerance the tests judge with.

Every problem is built through the public problem classes only.  Each pins
one feature (a degenerate robot, a conic type in the design plane, a
workspace kind, a constraint kind); :data:`HAND_MADE` names them all.
Random problems are :mod:`gough_design.testing.strategies`' business.

Geometry used by several hand-made problems: with ``u = (1, 0, 0)``,
``v = (0, 1, 0)`` and no rotation, a point workspace ``C = P`` gives the leg
vector ``AB = (P_x - R1, P_y + r1, P_z)``, so the design plane is the
horizontal plane ``z = P_z`` of leg vectors and ``|AB.a| <= c |AB|`` is a
section of a cone of axis ``a``: a circle for a vertical ``a``, a hyperbola
of two branches for a horizontal one.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..constraints import JointAngle, LegLength, LegVelocity
from ..demo import demo_problem
from ..problem import Box, DesignPlane, Problem, Robot, Segment
from . import reference as ref

__all__ = [
    "HAND_MADE",
    "SLIDING_RAIL_TOML",
    "assert_matches_reference",
    "robot_head",
    "relative_tol",
    "boxes_velocity",
    "boxes_length",
    "box_face_trap",
    "demo",
    "ellipse_inside",
    "hyperbola_two_branches",
    "joint_angle",
    "leg_length",
    "conic_misses_rectangle",
    "one_leg_one_segment",
    "parallel_dirs",
    "parallel_roundoff",
    "per_leg_bounds",
    "per_leg_planes",
    "several_velocities",
]

#: The platform angles of a robot whose legs cross at some poses (a reviewer's: legs 1 and 2
#: meet near C = (0.5767, -0.3735, 0.4482) at R1 = 1, r1 = 0.5, a 40-degree roll).
CROSSING_PLATFORM = (10, -20, 130, 100, 250, 220)


def robot_head(platform_angles_deg: tuple[float, ...] = CROSSING_PLATFORM) -> str:
    """A problem file's ``[robot]`` and ``[plane]`` tables: the demo's base angles, these
    platform angles (default :data:`CROSSING_PLATFORM`), R1 and r1 from 0 to 2.

    >>> from gough_design.load import parse_problem
    >>> import tomllib
    >>> rest = {"segment": [{"from": [0, 0, 1], "to": [0, 0, 1.1]}],
    ...         "constraint": [{"kind": "leg_length", "max": 2.0}]}
    >>> parse_problem(tomllib.loads(robot_head()) | rest).robot.legs
    6
    """
    angles = ", ".join(f"{a:g}" for a in platform_angles_deg)
    return (
        "\n[robot]\nbase_angles_deg     = [-15, 15, 105, 135, 225, 255]\n"
        f"platform_angles_deg = [{angles}]\n[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
    )


#: A sliding robot (seed section 5): three legs of length 1.2 on rails (one tilted), the low
#: branch, two segments (the second turned) and a rail stroke in [0, 0.4]; as a problem file.
SLIDING_RAIL_TOML = """
[robot]
kind = "sliding"
base_angles_deg     = [0, 120, 240]
platform_angles_deg = [60, 180, 300]
leg_length = 1.2
rail_dirs = [[0, 0, 1], [0, 0, 1], [0.1, 0, 1]]
rail_branch = "low"

[plane]
R1 = [0.5, 2.0]
r1 = [0.0, 1.0]

[[segment]]
from = [-0.2, -0.1, 1.0]
to   = [ 0.2,  0.1, 1.1]

[[segment]]
from = [0.2, 0.1, 1.1]
to   = [0.0, 0.2, 0.95]
euler_deg = [5, 0, 10]

[[constraint]]
kind = "rail_stroke"
min = 0.0
max = 0.4
"""

SQUARE = DesignPlane((0.0, 2.0), (0.0, 2.0))
X_Y_ROBOT = Robot.from_angles([0.0], [90.0])  # u = x, v = y


def demo() -> Problem:
    """The package's demo: six legs, three segments, two velocities."""
    return demo_problem()


def one_leg_one_segment() -> Problem:
    return Problem(
        Robot.from_angles([30.0], [100.0]),
        SQUARE,
        segments=(Segment([-0.2, 0.1, 1.0], [0.3, -0.1, 1.3], [0.0, 5.0, 10.0]),),
        constraints=(LegVelocity(0.3, [[0.1, 0.2, 0.4]]),),
    )


def parallel_dirs() -> Problem:
    """Platform direction equal to the base direction, no rotation: AB depends on r1 - R1."""
    return Problem(
        Robot.from_angles([0.0, 120.0, 240.0], [0.0, 120.0, 240.0]),
        DesignPlane((-1.0, 1.5), (-1.0, 1.5)),
        segments=(Segment([-0.2, 0.0, 1.0], [0.2, 0.1, 1.2]),),
        constraints=(LegVelocity(0.25, [[0.3, 0.0, 0.2], [0.0, 0.0, 0.4]]),),
    )


def parallel_roundoff() -> Problem:
    """A rotation turns v onto u, up to round-off (Rot v = u + O(1e-17))."""
    return Problem(
        Robot.from_angles([0.0, 90.0], [90.0, 180.0]),
        DesignPlane((-1.0, 1.5), (-1.0, 1.5)),
        segments=(
            Segment([-0.2, 0.0, 1.0], [0.2, 0.1, 1.2], [0.0, 0.0, -90.0]),
            Segment([0.2, 0.1, 1.2], [0.0, 0.3, 1.1], [0.0, 0.0, -90.0]),
        ),
        constraints=(LegVelocity(0.25, [[0.3, 0.0, 0.2], [0.0, 0.1, 0.4]]),),
    )


def conic_misses_rectangle() -> Problem:
    """The only curve is a circle around (0.5, 0.5); the rectangle is far from it."""
    return Problem(
        X_Y_ROBOT,
        DesignPlane((3.0, 4.0), (-1.0, 1.0)),
        segments=(Segment([0.5, -0.5, 1.0], [0.5, -0.5, 1.0]),),
        constraints=(LegVelocity(0.9, [[0.0, 0.0, 1.0]]),),
    )


def ellipse_inside() -> Problem:
    """A closed curve inside the rectangle: an ellipse of infeasible designs (legs too
    close to a tilted velocity), the region is the rectangle with a hole."""
    return Problem(
        X_Y_ROBOT,
        DesignPlane((-0.5, 1.5), (-0.5, 1.5)),
        segments=(Segment([0.5, -0.5, 1.0], [0.5, -0.5, 1.0]),),
        constraints=(LegVelocity(0.9, [[0.0, 0.2, 1.0]]),),
    )


def hyperbola_two_branches() -> Problem:
    """``3 s^2 - t^2 = 1`` (s = 0.5 - R1, t = r1 - 0.5): both branches in the rectangle;
    feasible between them."""
    return Problem(
        X_Y_ROBOT,
        DesignPlane((-1.5, 2.5), (-1.0, 2.0)),
        segments=(Segment([0.5, -0.5, 1.0], [0.5, -0.5, 1.0]),),
        constraints=(LegVelocity(0.5, [[1.0, 0.0, 0.0]]),),
    )


def per_leg_planes() -> Problem:
    return Problem(
        Robot.from_angles([0.0, 120.0, 240.0], [60.0, 180.0, 300.0], planes="per_leg"),
        DesignPlane((0.0, 1.5), (0.0, 1.5)),
        segments=(
            Segment([-0.2, -0.1, 0.9], [0.2, 0.1, 1.1], [3.0, 0.0, 0.0]),
            Segment([0.2, 0.1, 1.1], [0.0, 0.2, 1.0]),
        ),
        constraints=(LegVelocity(0.3, [[0.0, 0.0, 0.4], [0.3, 0.1, 0.0]]),),
    )


def per_leg_bounds() -> Problem:
    """One speed bound per leg, shared plane."""
    return Problem(
        Robot.from_angles([0.0, 120.0, 240.0], [60.0, 180.0, 300.0]),
        DesignPlane((0.0, 1.5), (0.0, 1.5)),
        segments=(Segment([-0.2, -0.1, 0.9], [0.2, 0.1, 1.1]),),
        constraints=(LegVelocity([0.3, 0.35, 0.25], [[0.0, 0.0, 0.4], [0.3, 0.1, 0.0]]),),
    )


def several_velocities() -> Problem:
    return Problem(
        Robot.from_angles([0.0, 180.0], [45.0, 225.0]),
        DesignPlane((-0.5, 1.5), (-0.5, 1.5)),
        segments=(Segment([-0.1, 0.0, 1.0], [0.3, 0.2, 1.2], [0.0, 10.0, 0.0]),),
        constraints=(
            LegVelocity(
                0.24,
                [[0.0, 0.0, 0.3], [0.3, 0.0, 0.0], [0.0, 0.25, 0.1], [0.1, -0.1, 0.2]],
            ),
        ),
    )


def boxes_velocity() -> Problem:
    return Problem(
        Robot.from_angles([0.0, 120.0], [60.0, 180.0]),
        DesignPlane((0.0, 1.5), (0.0, 1.5)),
        boxes=(Box([-0.2, -0.1, 0.9], [0.2, 0.2, 1.1], [0.0, 0.0, 10.0]),),
        constraints=(LegVelocity(0.3, [[0.0, 0.0, 0.4], [0.3, 0.1, 0.0]]),),
    )


def box_face_trap() -> Problem:
    """A wide, flat box over the designs where A' = (R1, -r1, 0) is under its centre.

    At the design (0.5, 0.5) the leg is vertical at the centre of the lower
    face (|rho_dot| = |V|), while on the 12 edges the legs lean by at least
    atan(0.5 / 1.2): |rho_dot| <= 0.923 |V| there.
    """
    return Problem(
        X_Y_ROBOT,
        DesignPlane((-0.5, 1.5), (-0.5, 1.5)),
        boxes=(Box([0.0, -1.0, 1.0], [1.0, 0.0, 1.2]),),
        constraints=(LegVelocity(0.95, [[0.0, 0.0, 1.0]]),),
    )


def boxes_length() -> Problem:
    """Leg length over a box with a tilted platform direction.

    ``A' = R1 u - r1 w = (R1, -0.8 r1, -0.6 r1)`` moves across the face planes,
    which bound the minimum length.  At the design (0.5, 0.625), A' is 0.3
    under the middle of the lower face, 0.5 from every edge.
    """
    robot = Robot(np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 0.8, 0.6]]))
    return Problem(
        robot,
        DesignPlane((-0.5, 1.5), (-1.0, 1.0)),
        boxes=(Box([0.1, -0.9, -0.075], [0.9, -0.1, 0.125]),),
        constraints=(LegLength(min=0.35, max=1.6),),
    )


def leg_length() -> Problem:
    return Problem(
        Robot.from_angles([0.0, 120.0, 240.0], [60.0, 180.0, 300.0]),
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        segments=(
            Segment([-0.3, -0.2, 0.8], [0.3, 0.1, 1.0]),
            Segment([0.3, 0.1, 1.0], [0.0, 0.3, 1.2], [0.0, 0.0, 15.0]),
        ),
        constraints=(LegLength(min=0.9, max=2.2),),
    )


def joint_angle(joint: str, max_deg: float) -> Problem:
    """A joint-angle bound; from 90 degrees on, about a leaning axis so that it binds."""
    if max_deg < 90:
        axis = [0.0, 0.0, 1.0] if joint == "base" else [0.1, 0.0, 1.0]
    else:
        axis = [1.0, 0.2, 0.5] if joint == "base" else [0.3, 1.0, 0.4]
    return Problem(
        Robot.from_angles([0.0, 120.0, 240.0], [60.0, 180.0, 300.0]),
        DesignPlane((-1.0, 2.0), (-1.0, 2.0)),
        segments=(
            Segment([-0.3, -0.2, 0.8], [0.3, 0.1, 1.0], [10.0, 0.0, 0.0]),
            Segment([0.3, 0.1, 1.0], [0.0, 0.3, 1.2], [0.0, -8.0, 15.0]),
        ),
        constraints=(JointAngle(joint, axis, max_deg),),
    )


#: Name -> builder of every hand-made problem (the parametrisation of many tests).
HAND_MADE = {
    "demo": demo,
    "one_leg_one_segment": one_leg_one_segment,
    "parallel_dirs": parallel_dirs,
    "parallel_roundoff": parallel_roundoff,
    "conic_misses_rectangle": conic_misses_rectangle,
    "ellipse_inside": ellipse_inside,
    "hyperbola_two_branches": hyperbola_two_branches,
    "per_leg_planes": per_leg_planes,
    "per_leg_bounds": per_leg_bounds,
    "several_velocities": several_velocities,
    "boxes_velocity": boxes_velocity,
    "box_face_trap": box_face_trap,
    "boxes_length": boxes_length,
    "leg_length": leg_length,
    "joint_angle_base_60": lambda: joint_angle("base", 60.0),
    "joint_angle_base_90": lambda: joint_angle("base", 90.0),
    "joint_angle_base_120": lambda: joint_angle("base", 120.0),
    "joint_angle_platform_30": lambda: joint_angle("platform", 30.0),
    "joint_angle_platform_90": lambda: joint_angle("platform", 90.0),
    "joint_angle_platform_135": lambda: joint_angle("platform", 135.0),
}


def relative_tol(problem: Problem, share: float = 1e-6) -> float:
    """The tests' tolerance: ``share`` of the design rectangle's diagonal."""
    return share * problem.plane.diagonal


def assert_matches_reference(
    problem: Problem,
    regions: Mapping[int | None, Any],
    seed: int,
    *,
    tolerance: float | None = None,
    **kw: int,
) -> None:
    """An answer ``regions`` (plane key -> shapely geometry) agrees with the reference.

    ``tolerance``: the one the answer was computed with (default
    :func:`relative_tol`).  ``kw`` go to :func:`reference.region_mismatches`
    (numbers of points); ``seed`` seeds its random designs.
    """
    tol = tolerance if tolerance is not None else relative_tol(problem)
    assert list(regions) == ref.plane_keys(problem)
    rng = np.random.default_rng(seed)
    problems = []
    for key, region in regions.items():
        problems += [
            f"plane {key}: {m}" for m in ref.region_mismatches(problem, key, region, tol, rng, **kw)
        ]
    assert not problems, "\n".join(problems[:12]) + f"\n({len(problems)} disagreements)"
