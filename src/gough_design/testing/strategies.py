"""Hypothesis strategies for random design problems, and helpers to judge answers.

Reusable by every engine's property tests (exact region, certified pavings,
path work).  Built through the public problem classes only.  This module
imports hypothesis (a test dependency).

:func:`problems` draws small ones (1-3 legs, 1-2 segments, a box or not,
degenerate robots on purpose), the base of most property tests.

:func:`wide_problems` draws far more varied problems than
:func:`problems`: one to six legs given by angles or by 3-D
directions, shared or per-leg planes, elongated rectangles (aspect ratios up
to 1e3) that may hold negative R1 and r1, segments and boxes with degenerate
ones on purpose (zero-length segments, flat and point boxes, segments through
the base joint line, legs nearly vertical or horizontal), any of the 24 SciPy
Euler sequences with random angles, and every constraint kind, several at
once.  Each draw stays inside the exact engine's contract (Gough robots,
fixed orientations, pure translation velocities).

:func:`problem_toml` writes a drawn problem as a problem file (format 1), so
that a failure becomes a reproduction file.

:func:`sliding_stroke_problems` and :func:`sliding_speed_problems` draw sliding
robots (seed section 5) with a rail stroke or a rail speed, as problem-file
tables (their truth: :mod:`gough_design.testing.sliding`).

:func:`twists` draws platform twists ``(v, omega)`` for a ``leg_velocity``
(pure rotations, pure translations, large rates, omega along an axis).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st

from ..constraints import JointAngle, LegLength, LegVelocity
from ..problem import Box, DesignPlane, Problem, Robot, Segment

__all__ = [
    "EULER_SEQS",
    "constraints",
    "design_planes",
    "euler_orientations",
    "problem_toml",
    "problems",
    "robots",
    "sliding_speed_problems",
    "sliver_parts",
    "twists",
    "unit_vectors",
    "wide_problems",
    "workspace",
]

_AXES = "xyz"
#: The 12 extrinsic (lower case) and 12 intrinsic (upper case) SciPy sequences.
EULER_SEQS: tuple[str, ...] = tuple(
    s
    for a in _AXES
    for b in _AXES
    for c in _AXES
    if a != b and b != c
    for s in (a + b + c, (a + b + c).upper())
)


def _floats(lo: float, hi: float, *, exclude_max: bool = False) -> st.SearchStrategy[float]:
    # No subnormal numbers: they get tests of their own (test_region.py).
    return st.floats(lo, hi, allow_nan=False, allow_subnormal=False, exclude_max=exclude_max)


def _snap(x: float, eps: float = 1e-9) -> float:
    """Values below ``eps`` in magnitude become 0 (their squares would be subnormal)."""
    return 0.0 if abs(x) < eps else x


_angle = _floats(-180.0, 180.0).map(_snap)


@st.composite
def unit_vectors(draw: st.DrawFn, *, special: bool = True) -> list[float]:
    """A direction: axis-aligned, nearly axis-aligned (1e-7 to 1e-3 off) or any."""
    kind = draw(st.sampled_from(["axis", "near_axis", "any"] if special else ["any"]))
    if kind in ("axis", "near_axis"):
        k = draw(st.integers(0, 2))
        v = [0.0, 0.0, 0.0]
        v[k] = draw(st.sampled_from([1.0, -1.0]))
        if kind == "near_axis":
            off = 10.0 ** draw(_floats(-7.0, -3.0))
            v[(k + 1) % 3] = off * draw(st.sampled_from([1.0, -1.0]))
        return v
    theta = math.radians(draw(_floats(0.0, 360.0)))
    z = draw(_floats(-1.0, 1.0))
    s = math.sqrt(max(0.0, 1.0 - z * z))
    return [_snap(s * math.cos(theta)), _snap(s * math.sin(theta)), _snap(z)]


@st.composite
def euler_orientations(draw: st.DrawFn) -> tuple[list[float], str]:
    """Euler angles (degrees) and one of the 24 sequences."""
    seq = draw(st.sampled_from(EULER_SEQS))
    kind = draw(st.sampled_from(["none", "small", "any", "quarter"]))
    if kind == "none":
        return [0.0, 0.0, 0.0], seq
    if kind == "small":
        return [draw(_floats(-5.0, 5.0).map(_snap)) for _ in range(3)], seq
    if kind == "quarter":  # exact quarter turns: directions parallel up to round-off
        return [draw(st.sampled_from([0.0, 90.0, -90.0, 180.0])) for _ in range(3)], seq
    return [draw(_angle) for _ in range(3)], seq


@st.composite
def robots(draw: st.DrawFn, *, max_legs: int = 6) -> Robot:
    """One to ``max_legs`` legs, by angles (horizontal joints) or 3-D directions."""
    legs = draw(st.integers(1, max_legs))
    planes = draw(st.sampled_from(["shared", "per_leg"]))
    how = draw(st.sampled_from(["angles", "same_angles", "dirs"]))
    if how == "dirs":
        base = [draw(unit_vectors()) for _ in range(legs)]
        platform = [draw(unit_vectors()) for _ in range(legs)]
        return Robot(np.array(base), np.array(platform), planes)
    a = [draw(_floats(0.0, 360.0, exclude_max=True).map(_snap)) for _ in range(legs)]
    b = list(a) if how == "same_angles" else [draw(_floats(0.0, 360.0).map(_snap)) for _ in a]
    return Robot.from_angles(a, b, planes)


@st.composite
def design_planes(draw: st.DrawFn, *, large: bool = False) -> DesignPlane:
    """A rectangle of aspect ratio 1 to 1e3 (either way), near or around the origin.

    ``large``: sizes 10 to 1e4 (the workspace's is about 1) and aspect ratios
    up to 10, holding the origin's neighbourhood or anywhere near it, so that
    the tolerance (a share of the diagonal) is near the workspace's features.
    """
    if large:
        size = 10.0 ** draw(_floats(1.0, 4.0))
        aspect = 10.0 ** draw(_floats(-1.0, 1.0))
        w, h = size * math.sqrt(aspect), size / math.sqrt(aspect)
        x0 = -w * draw(st.one_of(st.just(0.5), _floats(0.0, 1.0)))
        y0 = -h * draw(st.one_of(st.just(0.5), _floats(0.0, 1.0)))
        return DesignPlane((x0, x0 + w), (y0, y0 + h))
    size = draw(_floats(0.2, 3.0))
    aspect = 10.0 ** draw(st.one_of(st.just(0.0), _floats(-3.0, 3.0)))
    w, h = size * math.sqrt(aspect), size / math.sqrt(aspect)
    x0 = draw(st.one_of(st.just(0.0), st.just(-w / 2), _floats(-2.0, 2.0)))
    y0 = draw(st.one_of(st.just(0.0), st.just(-h / 2), _floats(-2.0, 2.0)))
    return DesignPlane((x0, x0 + w), (y0, y0 + h))


_coord = _floats(-1.0, 1.0).map(_snap)


@st.composite
def _point(draw: st.DrawFn) -> list[float]:
    # Mostly above the base (legs that lean little), sometimes near or under it.
    z = draw(st.one_of(_floats(0.6, 2.0), _floats(0.6, 2.0), _floats(-0.5, 2.0).map(_snap)))
    return [draw(_coord), draw(_coord), z]


@st.composite
def _segment(draw: st.DrawFn, robot: Robot) -> Segment:
    kind = draw(st.sampled_from(["any", "point", "long", "axis", "base_line", "near_vertical"]))
    euler, seq = draw(euler_orientations())
    start = draw(_point())
    if kind == "point":
        end = list(start)
    elif kind == "long":
        end = [x + draw(_floats(-4.0, 4.0)) for x in start]
    elif kind == "axis":  # parallel to a coordinate axis
        k = draw(st.integers(0, 2))
        end = list(start)
        end[k] += draw(_floats(-1.5, 1.5).filter(lambda d: d != 0))
    elif kind == "base_line":  # crosses the line through O carrying a base joint
        u = robot.base_dirs[draw(st.integers(0, robot.legs - 1))]
        t = draw(_floats(-1.5, 1.5))
        d = np.array(draw(unit_vectors(special=False))) * draw(_floats(0.1, 1.5))
        s = draw(_floats(0.1, 0.9))
        start = list(t * u - s * d)
        end = list(t * u + (1 - s) * d)
    else:
        end = [x + draw(_floats(-0.4, 0.4)) for x in start]
        if kind == "near_vertical":
            end[0] = start[0] + draw(_floats(-1e-6, 1e-6))
            end[1] = start[1]
    return Segment([_snap(x) for x in start], [_snap(x) for x in end], euler, seq)


@st.composite
def _box(draw: st.DrawFn) -> Box:
    lo = draw(_point())
    sizes = [draw(st.sampled_from([0.0, 1e-6, 0.05, 0.05, 0.2, 0.2, 1.0])) for _ in range(3)]
    euler, seq = draw(euler_orientations())
    return Box(lo, [x + s for x, s in zip(lo, sizes, strict=True)], euler, seq)


@st.composite
def workspace(
    draw: st.DrawFn, robot: Robot, *, boxes: str = "some", max_boxes: int = 1, min_boxes: int = 1
) -> tuple[tuple[Segment, ...], tuple[Box, ...]]:
    """Segments and boxes: ``boxes`` is ``"none"``, ``"some"`` (0 to ``max_boxes`` boxes
    besides segments) or ``"only"`` (``min_boxes`` to ``max_boxes`` boxes, no segment)."""
    # Drawn whatever ``boxes`` is, as it always was: the examples of max_boxes=1 stay the same.
    some = draw(st.integers(0, max_boxes))
    if boxes == "none":
        n_box = 0
    elif boxes == "some":
        n_box = some
    else:
        n_box = draw(st.integers(min_boxes, max_boxes)) if max_boxes > min_boxes else max_boxes
    n_seg = 0 if boxes == "only" else draw(st.integers(1 if n_box == 0 else 0, 3))
    segs = tuple(draw(_segment(robot)) for _ in range(n_seg))
    return segs, tuple(draw(_box()) for _ in range(n_box))


@st.composite
def _velocity(draw: st.DrawFn) -> list[float]:
    speed = draw(_floats(0.1, 2.0))
    return [speed * x for x in draw(unit_vectors())]


@st.composite
def _twist(draw: st.DrawFn) -> list[float]:
    kind = draw(st.sampled_from(["both", "rotation", "translation", "large", "axis"]))
    v = [0.0, 0.0, 0.0]
    omega = [0.0, 0.0, 0.0]
    if kind != "rotation":
        v = [draw(_floats(0.05, 1.0)) * x for x in draw(unit_vectors())]
    if kind == "axis":  # omega along a coordinate axis, v any or none
        omega[draw(st.integers(0, 2))] = draw(st.sampled_from([1.0, -1.0])) * draw(
            _floats(1.0, 60.0)
        )
        if draw(st.booleans()):
            v = [0.0, 0.0, 0.0]
    elif kind != "translation":
        # degrees per second: up to 60 (about 1 rad/s), or up to 2000 for "large"
        rate = draw(_floats(1.0, 2000.0 if kind == "large" else 60.0))
        omega = [rate * x for x in draw(unit_vectors())]
    return [*v, *omega]


@st.composite
def twists(draw: st.DrawFn, *, max_count: int = 3) -> list[list[float]]:
    """One to ``max_count`` twists ``[vx, vy, vz, wx, wy, wz]`` (omega in degrees per second,
    as in a problem file): v and omega both, a pure rotation (v = 0), a pure translation
    (omega = 0), large rates (up to 2000 deg/s) or omega along a coordinate axis."""
    return draw(st.lists(_twist(), min_size=1, max_size=max_count))


KINDS = ("leg_velocity", "leg_length", "joint_angle")


@st.composite
def constraints(
    draw: st.DrawFn, legs: int, kinds: Sequence[str] = KINDS, *, max_count: int = 3
) -> tuple[LegVelocity | LegLength | JointAngle, ...]:
    """One to ``max_count`` constraints of the given kinds (repeats allowed)."""
    out: list[LegVelocity | LegLength | JointAngle] = []
    for kind in draw(st.lists(st.sampled_from(list(kinds)), min_size=1, max_size=max_count)):
        if kind == "leg_velocity":
            vels = draw(st.lists(_velocity(), min_size=1, max_size=3))
            slowest = min(float(np.linalg.norm(v)) for v in vels)
            # Mostly loose bounds: with many legs and constraints tight ones leave nothing.
            share = st.one_of(_floats(0.05, 0.999), _floats(0.7, 0.999), _floats(0.9, 0.999))
            if draw(st.booleans()):
                bound: float | list[float] = slowest * draw(share)
            else:
                bound = [slowest * draw(share) for _ in range(legs)]
            out.append(LegVelocity(bound, vels))
        elif kind == "leg_length":
            which = draw(st.sampled_from(["min", "max", "both"]))
            lo = draw(_floats(0.05, 1.5)) if which != "max" else None
            hi = draw(_floats(0.5, 5.0)) if which != "min" else None
            if lo is not None and hi is not None and hi < lo:
                lo, hi = hi, lo
            out.append(LegLength(lo, hi))
        else:
            joint = draw(st.sampled_from(["base", "platform"]))
            max_deg = draw(
                st.one_of(
                    _floats(0.5, 179.5),
                    _floats(60.0, 179.5),
                    _floats(170.0, 180.0),
                    st.sampled_from([1.0, 45.0, 90.0, 135.0, 179.0, 180.0]),
                )
            )
            out.append(JointAngle(joint, draw(unit_vectors()), max_deg))
    return tuple(out)


@st.composite
def wide_problems(
    draw: st.DrawFn,
    *,
    max_legs: int = 6,
    boxes: str = "some",
    kinds: Sequence[str] = KINDS,
    max_constraints: int = 3,
    large: bool = False,
    max_boxes: int = 1,
    min_boxes: int = 1,
) -> Problem:
    """A random problem for the exact engine (see the module docstring).

    ``large``: a rectangle up to 1e4 times the workspace's size
    (:func:`design_planes`).  ``max_boxes``, ``min_boxes``: how many boxes
    (:func:`workspace`).  ``kinds`` may repeat a kind to draw it more often.
    """
    robot = draw(robots(max_legs=max_legs))
    plane = draw(design_planes(large=large))
    segs, bxs = draw(workspace(robot, boxes=boxes, max_boxes=max_boxes, min_boxes=min_boxes))
    cs = draw(constraints(robot.legs, kinds, max_count=max_constraints))
    return Problem(robot, plane, segments=segs, boxes=bxs, constraints=cs)


# --- small random problems (1-3 legs, 1-2 segments) --------------------------------


_small_coord = _floats(-0.5, 0.5)
_small_height = _floats(0.7, 1.4)
# Angles snap to 0 below 1e-9 degrees: their sines would be subnormal numbers.
_small_angle = _floats(0.0, 360.0, exclude_max=True).map(lambda a: 0.0 if a < 1e-9 else a)
_small_tilt = _floats(-12.0, 12.0).map(lambda a: 0.0 if abs(a) < 1e-9 else a)


@st.composite
def _small_orientation(draw: st.DrawFn) -> tuple[list[float], str]:
    kind = draw(st.sampled_from(["none", "yaw", "any", "unparallel"]))
    seq = draw(st.sampled_from(["xyz", "ZYX", "zxz"]))
    if kind == "none":
        return [0.0, 0.0, 0.0], "xyz"
    if kind == "yaw":
        return [0.0, 0.0, draw(_small_tilt) * 15.0], "xyz"
    if kind == "unparallel":  # turns the platform direction at 90 degrees onto the base's
        return [0.0, 0.0, -90.0], "xyz"
    if seq == "zxz":
        return [draw(_small_angle), draw(_small_tilt), draw(_small_angle)], seq
    return [draw(_small_tilt), draw(_small_tilt), draw(_small_tilt)], seq


@st.composite
def _small_segment(draw: st.DrawFn) -> Segment:
    start = [draw(_small_coord), draw(_small_coord), draw(_small_height)]
    if draw(st.integers(0, 9)) == 0:
        end = list(start)  # a point
    else:
        end = [
            start[0] + draw(_floats(-0.4, 0.4)),
            start[1] + draw(_floats(-0.4, 0.4)),
            min(1.5, max(0.6, start[2] + draw(_floats(-0.3, 0.3)))),
        ]
    euler, seq = draw(_small_orientation())
    return Segment(start, end, euler, seq)


@st.composite
def _small_velocity(draw: st.DrawFn) -> list[float]:
    kind = draw(st.sampled_from(["vertical", "horizontal", "any"]))
    speed = draw(_floats(0.2, 1.0))
    if kind == "vertical":
        return [0.0, 0.0, speed]
    theta = math.radians(draw(_small_angle))
    if kind == "horizontal":
        return [speed * math.cos(theta), speed * math.sin(theta), 0.0]
    phi = math.radians(draw(_floats(5.0, 175.0)))  # never vertical nor horizontal
    return [
        speed * math.sin(phi) * math.cos(theta),
        speed * math.sin(phi) * math.sin(theta),
        speed * math.cos(phi),
    ]


@st.composite
def _small_box(draw: st.DrawFn) -> Box:
    lo = [draw(_small_coord), draw(_small_coord), draw(_small_height)]
    size = [draw(st.sampled_from([0.0, 0.05, 0.2, 0.4])) for _ in range(3)]
    hi = [lo[0] + size[0], lo[1] + size[1], min(1.5, lo[2] + size[2])]
    euler, seq = draw(_small_orientation())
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
    base = [draw(_small_angle) for _ in range(legs)]
    robot_kind = draw(st.sampled_from(["random", "same", "quarter"]))
    if robot_kind == "same":
        platform = list(base)
    elif robot_kind == "quarter":
        platform = [a + 90.0 for a in base]
    else:
        platform = [draw(_small_angle) for _ in range(legs)]
    planes = draw(st.sampled_from(["shared", "per_leg"]))
    robot = Robot.from_angles(base, platform, planes)
    R1lo = draw(_floats(-1.0, 1.0))
    r1lo = draw(_floats(-1.0, 0.8))
    plane = DesignPlane(
        (R1lo, R1lo + draw(_floats(0.3, 2.0))), (r1lo, min(1.6, r1lo + draw(_floats(0.3, 2.0))))
    )
    segments = (
        () if boxes == "only" else tuple(draw(st.lists(_small_segment(), min_size=1, max_size=2)))
    )
    box_list = {
        "none": (),
        "some": tuple(draw(st.lists(_small_box(), max_size=1))),
        "only": (draw(_small_box()),),
    }[boxes]
    constraints: list[LegVelocity | LegLength | JointAngle] = []
    for kind in kinds:
        if kind == "leg_velocity":
            vels = draw(st.lists(_small_velocity(), min_size=1, max_size=2))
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


# --- judging an answer ------------------------------------------------------------------


def sliver_parts(region: object, tolerance: float, short_side: float = math.inf) -> list[str]:
    """Zero-area parts and rings, and slivers: a polygon or hole with no point deep inside.

    A part of zero area (below 1e-9 tol * perimeter) is always reported; a
    sliver (area < tol * perimeter, and nothing left when shrunk by 0.9 tol:
    every point within the tolerance of its edge, a strip under two
    tolerances wide) only where the rectangle's short side is at least 20
    tolerances (in a rectangle narrower than that every part is "thin").  A
    part with a point farther inside is a feature of the region, which the
    membership property judges.
    """
    import shapely

    out = []
    thin = 20 * tolerance <= short_side
    for k, part in enumerate(shapely.get_parts(region)):
        if part.geom_type != "Polygon":
            out.append(f"part {k} is a {part.geom_type}")
            continue
        rings = [("shell", part.exterior)] + [
            (f"hole {j}", ring) for j, ring in enumerate(part.interiors)
        ]
        for name, ring in rings:
            polygon = shapely.Polygon(ring)
            area, length = polygon.area, ring.length
            if area <= 1e-9 * tolerance * length or (
                thin
                and area < tolerance * length
                and shapely.buffer(polygon, -0.9 * tolerance).is_empty
            ):
                out.append(
                    f"part {k} {name}: area {area:.3e} for perimeter {length:.3e} "
                    f"(tolerance {tolerance:.3e})"
                )
    return out


# --- writing a problem file -------------------------------------------------------------


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: Sequence[float]) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


def problem_toml(problem: Problem, title: str = "") -> str:
    """The problem as a problem file (format 1); reloading gives the same values.

    Directions are written as the normalised vectors the problem holds.
    """
    r = problem.robot
    lines = ["format = 1"]
    if title:
        # A JSON string is a TOML basic string: quotes, backslashes and
        # control characters escaped the same way.
        lines.append(f"title = {json.dumps(title, ensure_ascii=False)}")
    lines += [
        "",
        "[robot]",
        "base_dirs = [" + ", ".join(_vec(u) for u in r.base_dirs) + "]",
        "platform_dirs = [" + ", ".join(_vec(v) for v in r.platform_dirs) + "]",
        f'planes = "{r.planes.value}"',
        "",
        "[plane]",
        f"R1 = {_vec(problem.plane.R1)}",
        f"r1 = {_vec(problem.plane.r1)}",
    ]
    for s in problem.segments:
        lines += [
            "",
            "[[segment]]",
            f"from = {_vec(s.start)}",
            f"to = {_vec(s.end)}",
            f"euler_deg = {_vec(s.euler_deg)}",
            f'euler_seq = "{s.euler_seq}"',
        ]
    for b in problem.boxes:
        lines += [
            "",
            "[[box]]",
            f"min = {_vec(b.lo)}",
            f"max = {_vec(b.hi)}",
            f"euler_deg = {_vec(b.euler_deg)}",
            f'euler_seq = "{b.euler_seq}"',
        ]
    for c in problem.constraints:
        lines += ["", "[[constraint]]", f'kind = "{c.kind}"']
        if isinstance(c, LegVelocity):
            m = c.max
            lines.append(f"max = {_num(m[0]) if m.size == 1 else _vec(m)}")
            lines.append("velocities = [" + ", ".join(_vec(v) for v in c.velocities) + "]")
        elif isinstance(c, LegLength):
            if c.min is not None:
                lines.append(f"min = {_num(c.min)}")
            if c.max is not None:
                lines.append(f"max = {_num(c.max)}")
        else:
            assert isinstance(c, JointAngle), f"no problem-file writer for {c.kind}"
            lines.append(f'joint = "{c.joint.value}"')
            lines.append(f"axis = {_vec(c.axis)}")
            lines.append(f"max_deg = {_num(c.max_deg)}")
    return "\n".join(lines) + "\n"


def sliding_robot_table(L: float, tilt: float, branch: str) -> dict[str, Any]:
    """The ``[robot]`` table of the random sliding robots: three legs of length ``L`` at
    0, 120, 240 degrees (platform 60, 180, 300), rails 1 and 2 tilted by ``tilt`` (in x,
    in y), rail 3 vertical, on ``branch``."""
    return {
        "kind": "sliding",
        "base_angles_deg": [0, 120, 240],
        "platform_angles_deg": [60, 180, 300],
        "leg_length": L,
        "rail_dirs": [[tilt, 0, 1], [0, tilt, 1], [0, 0, 1]],
        "rail_branch": branch,
    }


@st.composite
def sliding_stroke_problems(
    draw: st.DrawFn,
    *,
    spread: float,
    box: float,
    share: float,
    least: float,
    one_sided: bool = False,
    plane_R1: tuple[float, float] = (0.0, 2.0),
) -> dict[str, Any]:
    """A random three-leg sliding robot (problem-file tables, :func:`sliding_robot_table`),
    one or two segments within ``spread`` of the axis (and a box of sides up to ``box``,
    half the time) about a height ``z``, and a random ``rail_stroke`` range about
    ``z -+ share L`` (the branch's ``s`` there), each end ``least`` to 0.6 away;
    ``one_sided``: both bounds, the min or the max alone.  The plane: ``plane_R1`` x
    [0, 1.2]."""
    tilt = draw(st.floats(-0.3, 0.3))
    branch = draw(st.sampled_from(["low", "high"]))
    L = draw(st.floats(0.8, 1.6))
    z = draw(st.floats(0.6, 1.2))
    segs = []
    for _ in range(draw(st.integers(1, 2))):
        a = [draw(st.floats(-spread, spread)) for _ in range(2)] + [z + draw(st.floats(-0.1, 0.1))]
        b = [draw(st.floats(-spread, spread)) for _ in range(2)] + [z + draw(st.floats(-0.1, 0.1))]
        segs.append({"from": a, "to": b, "euler_deg": [0, 0, draw(st.floats(-15, 15))]})
    mid = z - share * L if branch == "low" else z + share * L
    lo = mid - draw(st.floats(least, 0.6))
    hi = mid + draw(st.floats(least, 0.6))
    bound = draw(st.sampled_from(["both", "min", "max"])) if one_sided else "both"
    c: dict[str, Any] = {"kind": "rail_stroke"}
    if bound != "max":
        c["min"] = lo
    if bound != "min":
        c["max"] = hi
    boxes = []
    if draw(st.booleans()):
        low = [draw(st.floats(-box, 0.0)), draw(st.floats(-box, 0.0)), z - 0.05]
        high = [low[0] + draw(st.floats(0.0, box)), low[1] + draw(st.floats(0.0, box)), z + 0.05]
        boxes.append({"min": low, "max": high, "euler_deg": [draw(st.floats(-5, 5)), 0, 0]})
    return {
        "box": boxes,
        "robot": sliding_robot_table(L, tilt, branch),
        "plane": {"R1": list(plane_R1), "r1": [0.0, 1.2]},
        "segment": segs,
        "constraint": [c],
    }


@st.composite
def sliding_speed_problems(draw: st.DrawFn) -> tuple[dict[str, Any], float, float]:
    """A random three-leg sliding robot (problem-file tables), a segment (and a box, half
    the time), a rail speed with a translation and a twist, and a design ``(R1, r1)``."""
    tilt = draw(st.floats(-0.3, 0.3))
    z = draw(st.floats(0.6, 1.2))
    L = draw(st.floats(0.9, 1.6))
    a = [draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3)), z + draw(st.floats(-0.1, 0.1))]
    b = [draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3)), z + draw(st.floats(-0.1, 0.1))]
    branch = draw(st.sampled_from(["low", "high"]))
    doc: dict[str, Any] = {
        "robot": sliding_robot_table(L, tilt, branch),
        "plane": {"R1": [0.0, 2.0], "r1": [0.0, 1.2]},
        "segment": [{"from": a, "to": b, "euler_deg": [0, 0, draw(st.floats(-15, 15))]}],
        "box": [],
        "constraint": [
            {
                "kind": "leg_velocity",
                "max": draw(st.floats(0.1, 1.0)),
                "velocities": [[draw(st.floats(0.05, 0.3)), draw(st.floats(-0.3, 0.3)), 0.1]],
                "twists": [
                    {"v": [0.0, 0.0, 0.1], "omega_deg_s": [0.0, 0.0, draw(st.floats(-20, 20))]}
                ],
            }
        ],
    }
    if draw(st.booleans()):
        lo = [draw(st.floats(-0.2, 0.0)), draw(st.floats(-0.2, 0.0)), z - 0.05]
        hi = [lo[0] + draw(st.floats(0.0, 0.2)), lo[1] + draw(st.floats(0.0, 0.2)), z + 0.05]
        doc["box"].append({"min": lo, "max": hi})
    return doc, draw(st.floats(0.2, 1.2)), draw(st.floats(0.0, 0.8))


#: The default profile's examples per test (tests/conftest.py).
DEFAULT_EXAMPLES = 12


def examples(n: int) -> int:
    """``max_examples`` for a test that takes ``n`` under the default profile: ``n``
    there, and at least the loaded profile's count under a larger one (the thorough
    profile's 300), which a fixed ``max_examples`` would override."""
    loaded = settings().max_examples
    return n if loaded <= DEFAULT_EXAMPLES else max(n, loaded)
