"""Shared design problems and hypothesis strategies for the tests.

Every problem is built through the public API only.  The hand-made ones pin
one feature each (a degenerate robot, a conic type in the design plane, a
workspace kind, a constraint kind); :func:`problems` draws random ones,
degenerate robots included.

Geometry used by several hand-made problems: with ``u = (1, 0, 0)``,
``v = (0, 1, 0)`` and no rotation, a point workspace ``C = P`` gives the leg
vector ``AB = (P_x - R1, P_y + r1, P_z)``, so the design plane is the
horizontal plane ``z = P_z`` of leg vectors and ``|AB.a| <= c |AB|`` is a
section of a cone of axis ``a``: a circle for a vertical ``a``, a hyperbola
of two branches for a horizontal one.
"""

from __future__ import annotations

import math

import numpy as np
import reference as ref
from hypothesis import strategies as st

from gough_design import (
    Box,
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    Robot,
    Segment,
    correct_region,
    demo_problem,
)

__all__ = [
    "HAND_MADE",
    "assert_matches_reference",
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
    "problems",
    "several_velocities",
]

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


# --- comparing with the reference -------------------------------------------------------


def relative_tol(problem: Problem, share: float = 1e-6) -> float:
    return share * problem.plane.diagonal


def assert_matches_reference(
    problem: Problem, seed: int, *, tolerance: float | None = None, **kw: int
) -> dict:
    """correct_region agrees with the reference on every design plane.

    ``kw`` go to :func:`reference.region_mismatches` (numbers of points).
    Returns the regions.
    """
    tol = tolerance if tolerance is not None else relative_tol(problem)
    regions = correct_region(problem, tolerance)
    assert list(regions) == ref.plane_keys(problem)
    rng = np.random.default_rng(seed)
    problems = []
    for key, region in regions.items():
        problems += [
            f"plane {key}: {m}" for m in ref.region_mismatches(problem, key, region, tol, rng, **kw)
        ]
    assert not problems, "\n".join(problems[:12]) + f"\n({len(problems)} disagreements)"
    return regions


# --- random problems -----------------------------------------------------------------


def _floats(lo: float, hi: float, **kw: bool) -> st.SearchStrategy[float]:
    # No subnormal numbers: they get a test of their own (test_region.py).
    return st.floats(lo, hi, allow_nan=False, allow_subnormal=False, **kw)


_coord = _floats(-0.5, 0.5)
_height = _floats(0.7, 1.4)
# Angles snap to 0 below 1e-9 degrees: their sines would be subnormal numbers.
_angle = _floats(0.0, 360.0, exclude_max=True).map(lambda a: 0.0 if a < 1e-9 else a)
_tilt = _floats(-12.0, 12.0).map(lambda a: 0.0 if abs(a) < 1e-9 else a)


@st.composite
def _orientation(draw: st.DrawFn) -> tuple[list[float], str]:
    kind = draw(st.sampled_from(["none", "yaw", "any", "unparallel"]))
    seq = draw(st.sampled_from(["xyz", "ZYX", "zxz"]))
    if kind == "none":
        return [0.0, 0.0, 0.0], "xyz"
    if kind == "yaw":
        return [0.0, 0.0, draw(_tilt) * 15.0], "xyz"
    if kind == "unparallel":  # turns the platform direction at 90 degrees onto the base's
        return [0.0, 0.0, -90.0], "xyz"
    if seq == "zxz":
        return [draw(_angle), draw(_tilt), draw(_angle)], seq
    return [draw(_tilt), draw(_tilt), draw(_tilt)], seq


@st.composite
def _segment(draw: st.DrawFn) -> Segment:
    start = [draw(_coord), draw(_coord), draw(_height)]
    if draw(st.integers(0, 9)) == 0:
        end = list(start)  # a point
    else:
        end = [
            start[0] + draw(_floats(-0.4, 0.4)),
            start[1] + draw(_floats(-0.4, 0.4)),
            min(1.5, max(0.6, start[2] + draw(_floats(-0.3, 0.3)))),
        ]
    euler, seq = draw(_orientation())
    return Segment(start, end, euler, seq)


@st.composite
def _velocity(draw: st.DrawFn) -> list[float]:
    kind = draw(st.sampled_from(["vertical", "horizontal", "any"]))
    speed = draw(_floats(0.2, 1.0))
    if kind == "vertical":
        return [0.0, 0.0, speed]
    theta = math.radians(draw(_angle))
    if kind == "horizontal":
        return [speed * math.cos(theta), speed * math.sin(theta), 0.0]
    phi = math.radians(draw(_floats(5.0, 175.0)))  # never vertical nor horizontal
    return [
        speed * math.sin(phi) * math.cos(theta),
        speed * math.sin(phi) * math.sin(theta),
        speed * math.cos(phi),
    ]


@st.composite
def _box(draw: st.DrawFn) -> Box:
    lo = [draw(_coord), draw(_coord), draw(_height)]
    size = [draw(st.sampled_from([0.0, 0.05, 0.2, 0.4])) for _ in range(3)]
    hi = [lo[0] + size[0], lo[1] + size[1], min(1.5, lo[2] + size[2])]
    euler, seq = draw(_orientation())
    return Box(lo, hi, euler, seq)


@st.composite
def problems(
    draw: st.DrawFn,
    *,
    kinds: tuple[str, ...] = ("leg_velocity",),
    boxes: str = "none",
    max_legs: int = 3,
) -> Problem:
    """A random problem: 1-3 legs, 1-2 segments, constraints of the given kinds.

    ``boxes``: ``"none"``, ``"some"`` (0-1 box besides the segments) or
    ``"only"`` (one box, no segment); box sides may be zero (flat boxes).

    Degenerate robots are drawn on purpose: platform angles equal to the base
    angles (parallel directions without rotation), or 90 degrees ahead (made
    parallel by a -90 degree yaw, up to round-off).  The rectangle keeps
    |r1| <= 1.6 so that no leg vector vanishes (C is at least 0.6 above the base,
    tilts are at most 12 degrees).
    """
    legs = draw(st.integers(1, max_legs))
    base = [draw(_angle) for _ in range(legs)]
    robot_kind = draw(st.sampled_from(["random", "same", "quarter"]))
    if robot_kind == "same":
        platform = list(base)
    elif robot_kind == "quarter":
        platform = [a + 90.0 for a in base]
    else:
        platform = [draw(_angle) for _ in range(legs)]
    planes = draw(st.sampled_from(["shared", "per_leg"]))
    robot = Robot.from_angles(base, platform, planes)
    R1lo = draw(_floats(-1.0, 1.0))
    r1lo = draw(_floats(-1.0, 0.8))
    plane = DesignPlane(
        (R1lo, R1lo + draw(_floats(0.3, 2.0))), (r1lo, min(1.6, r1lo + draw(_floats(0.3, 2.0))))
    )
    segments = () if boxes == "only" else tuple(draw(st.lists(_segment(), min_size=1, max_size=2)))
    box_list = {
        "none": (),
        "some": tuple(draw(st.lists(_box(), max_size=1))),
        "only": (draw(_box()),),
    }[boxes]
    constraints = []
    for kind in kinds:
        if kind == "leg_velocity":
            vels = draw(st.lists(_velocity(), min_size=1, max_size=2))
            slowest = min(float(np.linalg.norm(v)) for v in vels)
            if draw(st.booleans()):
                bound: float | list[float] = slowest * draw(_floats(0.3, 0.98))
            else:
                bound = [slowest * draw(_floats(0.3, 0.98)) for _ in range(legs)]
            constraints.append(LegVelocity(bound, vels))
        elif kind == "leg_length":
            lo = draw(st.one_of(st.none(), _floats(0.6, 1.3)))
            hi = draw(st.one_of(st.none(), _floats(1.2, 2.5))) if lo is not None else None
            if lo is None and hi is None:
                hi = draw(_floats(1.0, 2.5))
            if lo is not None and hi is not None and hi < lo:
                lo, hi = hi, lo
            constraints.append(LegLength(lo, hi))
        elif kind == "joint_angle":
            joint = draw(st.sampled_from(["base", "platform"]))
            axis = draw(st.sampled_from([[0.0, 0.0, 1.0], [0.2, -0.1, 1.0], [1.0, 0.0, 0.3]]))
            max_deg = draw(st.sampled_from([20.0, 45.0, 90.0, 110.0, 150.0]))
            constraints.append(JointAngle(joint, axis, max_deg))
    return Problem(robot, plane, segments=segments, boxes=box_list, constraints=tuple(constraints))
