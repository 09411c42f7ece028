"""Random problems for the certified engine: pavings against ``verify`` and sampling.

For random problems (Gough and sliding robots, one to three legs, shared and
per-leg planes, segments and boxes, degenerate ones included: point
segments, flat boxes, thin orientation ranges; fixed orientations and
orientation ranges; translations and twists; path velocities, ``along_path``,
on segments with a feed), a coarse paving is checked at
the centre of every inner and every outer box:

* inner: ``verify`` proves the design feasible, and a dense sampling of the
  workspace written here (the contract's formulas, SciPy's rotations) finds
  no pose violating a constraint; for Gough robots at fixed orientations
  with translations only, ``tests/reference.py`` agrees too;
* outer: ``verify`` proves it infeasible, and the pose it names as the
  witness of a violated quantity violates it by the formulas written here
  (and ``tests/reference.py`` agrees where it applies).

A plane of a per-leg problem places one leg only: its boxes are checked on
the one-leg problem of that leg.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import event, example, given, seed, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gough_design import (
    Box,
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    Robot,
    Segment,
)
from gough_design.certify import pave, verify
from gough_design.constraints import RailStroke
from gough_design.problem import Planes, RobotKind
from gough_design.testing import reference as ref

# Rounding slack of the sampled values against a bound (relative).
SLACK = 1e-9


# --- random problems -----------------------------------------------------------------


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_subnormal=False)


_angle = _floats(0.0, 360.0).map(lambda a: 0.0 if a < 1e-9 else a)
_coord = _floats(-0.5, 0.5)
_height = _floats(0.7, 1.4)
_seq = st.sampled_from(["xyz", "ZYX", "zxz", "XZX"])


@st.composite
def _orientation(draw: st.DrawFn) -> dict[str, Any]:
    kind = draw(st.sampled_from(["none", "fixed", "range", "thin"]))
    seq = draw(_seq)
    if kind == "none":
        return {}
    mid = [draw(_floats(-8.0, 8.0)) for _ in range(3)]
    if kind == "fixed":
        return {"euler_deg": mid, "euler_seq": seq}
    half = [0.0 if kind == "thin" else draw(st.sampled_from([0.0, 1.0, 4.0])) for _ in range(3)]
    return {
        "euler_range_deg": [[m - h, m + h] for m, h in zip(mid, half, strict=True)],
        "euler_seq": seq,
    }


@st.composite
def _segment(draw: st.DrawFn) -> Segment:
    start = [draw(_coord), draw(_coord), draw(_height)]
    if draw(st.integers(0, 5)) == 0:
        end = list(start)  # a point
    else:
        end = [
            start[0] + draw(_floats(-0.4, 0.4)),
            start[1] + draw(_floats(-0.4, 0.4)),
            min(1.4, max(0.7, start[2] + draw(_floats(-0.3, 0.3)))),
        ]
    return Segment(start, end, **draw(_orientation()))


@st.composite
def _box(draw: st.DrawFn) -> Box:
    lo = [draw(_coord), draw(_coord), draw(_height)]
    size = [draw(st.sampled_from([0.0, 0.05, 0.2])) for _ in range(3)]
    return Box(lo, [lo[0] + size[0], lo[1] + size[1], lo[2] + size[2]], **draw(_orientation()))


@st.composite
def _velocity(draw: st.DrawFn) -> list[float]:
    kind = draw(st.sampled_from(["vertical", "horizontal", "any"]))
    speed = draw(_floats(0.2, 1.0))
    theta = math.radians(draw(_angle))
    if kind == "vertical":
        return [0.0, 0.0, speed]
    if kind == "horizontal":
        return [speed * math.cos(theta), speed * math.sin(theta), 0.0]
    phi = math.radians(draw(_floats(5.0, 175.0)))
    return [
        speed * math.sin(phi) * math.cos(theta),
        speed * math.sin(phi) * math.sin(theta),
        speed * math.cos(phi),
    ]


@st.composite
def _twist(draw: st.DrawFn) -> list[float]:
    v = draw(_velocity()) if draw(st.booleans()) else [0.0, 0.0, 0.0]
    omega = [draw(_floats(-30.0, 30.0)) for _ in range(3)]
    if not any(omega):
        omega[2] = 10.0
    return [*v, *omega]


@st.composite
def certified_problems(draw: st.DrawFn) -> Problem:
    """A random problem the certified engine reads (see the module's docstring)."""
    sliding = draw(st.booleans())
    legs = draw(st.integers(1, 3))
    base = [draw(_angle) for _ in range(legs)]
    same = draw(st.booleans())
    platform = list(base) if same else [draw(_angle) for _ in range(legs)]
    planes = draw(st.sampled_from(["shared", "per_leg"]))
    dirs = Robot.from_angles(base, platform)
    if sliding:
        tilts = []
        for _ in range(legs):
            if draw(st.booleans()):
                tilts.append([0.0, 0.0, 1.0])
            else:
                t, p = math.radians(draw(_floats(0.0, 25.0))), math.radians(draw(_angle))
                tilts.append([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])
        robot = Robot(
            dirs.base_dirs,
            dirs.platform_dirs,
            planes,
            kind="sliding",
            leg_length=np.array([draw(_floats(1.0, 1.6)) for _ in range(legs)]),
            rail_dirs=np.array(tilts),
            rail_branch=draw(st.sampled_from(["low", "high"])),
        )
    else:
        robot = Robot(dirs.base_dirs, dirs.platform_dirs, planes)
    R1lo, r1lo = draw(_floats(-0.5, 1.0)), draw(_floats(-0.5, 0.8))
    plane = DesignPlane(
        (R1lo, R1lo + draw(_floats(0.2, 1.5))), (r1lo, min(1.6, r1lo + draw(_floats(0.2, 1.5))))
    )
    segments = draw(st.lists(_segment(), min_size=0, max_size=2))
    boxes = draw(st.lists(_box(), min_size=0 if segments else 1, max_size=1))
    kinds = (
        ["leg_velocity", "rail_stroke"]
        if sliding
        else ["leg_velocity", "leg_length", "joint_angle"]
    )
    chosen = draw(st.lists(st.sampled_from(kinds), min_size=1, max_size=2, unique=True))
    constraints: list[Any] = []
    for kind in chosen:
        if kind == "leg_velocity":
            vels = draw(st.lists(_velocity(), min_size=0, max_size=2))
            twists = draw(st.lists(_twist(), min_size=0 if vels else 1, max_size=1))
            motions = [*vels, *(t[:3] for t in twists)]
            scale = (
                min(float(np.linalg.norm(v)) for v in motions if any(v))
                if any(any(v) for v in motions)
                else 0.3
            )
            # of the slowest |V|: Gough speeds are at most |V|, rail speeds may be more
            low, top = (0.5, 3.0) if sliding else (0.5, 1.0)
            if draw(st.booleans()):
                bound: float | list[float] = scale * draw(_floats(low, top))
            else:
                bound = [scale * draw(_floats(low, top)) for _ in range(legs)]
            constraints.append(
                LegVelocity(bound, vels or np.zeros((0, 3)), twists or np.zeros((0, 6)))
            )
        elif kind == "leg_length":
            lo = draw(st.one_of(st.none(), _floats(0.6, 1.3)))
            hi = (
                draw(st.one_of(st.none(), _floats(1.2, 2.5)))
                if lo is not None
                else draw(_floats(1.0, 2.5))
            )
            if lo is not None and hi is not None and hi < lo:
                lo, hi = hi, lo
            constraints.append(LegLength(lo, hi))
        elif kind == "joint_angle":
            joint = draw(st.sampled_from(["base", "platform"]))
            axis = draw(st.sampled_from([[0.0, 0.0, 1.0], [0.2, -0.1, 1.0], [1.0, 0.0, 0.3]]))
            constraints.append(
                JointAngle(joint, axis, draw(st.sampled_from([20.0, 45.0, 90.0, 150.0])))
            )
        else:
            lo = draw(st.one_of(st.none(), _floats(-1.0, 0.2)))
            hi = (
                draw(st.one_of(st.none(), _floats(0.3, 1.5)))
                if lo is not None
                else draw(_floats(0.0, 1.5))
            )
            constraints.append(RailStroke(lo, hi))
    # Feeds and along_path drawn last: the draws before them (the default profile's
    # examples) stay what they were.
    if segments and any(isinstance(c, LegVelocity) for c in constraints) and draw(st.booleans()):
        # none, at rest, or a speed of the velocities' order (bounds: 0.1 to 3)
        speeds = [draw(st.sampled_from([None, 0.0, 0.3, 0.6, 1.0])) for _ in segments]
        segments = [
            Segment(s.start, s.end, s.euler_deg, s.euler_seq, s.euler_range_deg, speed=v)
            for s, v in zip(segments, speeds, strict=True)
        ]
        if any(v is not None for v in speeds):
            constraints = [
                LegVelocity(c.max, c.velocities, c.twists, along_path=True)
                if isinstance(c, LegVelocity)
                else c
                for c in constraints
            ]
    return Problem(robot, plane, tuple(segments), tuple(boxes), tuple(constraints))


# --- the truth: dense sampling with the contract's formulas ---------------------------


def one_leg(problem: Problem, leg: int) -> Problem:
    """The problem of one leg (from 0), on a shared plane: what plane ``leg + 1`` decides."""
    r = problem.robot
    sl = slice(leg, leg + 1)
    if r.kind is RobotKind.SLIDING:
        assert r.leg_length is not None and r.rail_dirs is not None
        robot = Robot(
            r.base_dirs[sl],
            r.platform_dirs[sl],
            kind="sliding",
            leg_length=r.leg_length[sl],
            rail_dirs=r.rail_dirs[sl],
            rail_branch=r.rail_branch,
        )
    else:
        robot = Robot(r.base_dirs[sl], r.platform_dirs[sl])
    constraints = [
        LegVelocity(c.bound(leg), c.velocities, c.twists, along_path=c.along_path)
        if isinstance(c, LegVelocity)
        else c
        for c in problem.constraints
    ]
    return Problem(robot, problem.plane, problem.segments, problem.boxes, tuple(constraints))


def _rotations(item: Segment | Box, n: int) -> np.ndarray:
    if item.euler_range_deg is None:
        return Rotation.from_euler(item.euler_seq, item.euler_deg, degrees=True).as_matrix()[None]
    rng = item.euler_range_deg
    axes = [np.unique(np.linspace(rng[k, 0], rng[k, 1], n)) for k in range(3)]
    ang = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return Rotation.from_euler(item.euler_seq, ang, degrees=True).as_matrix()


def _positions(item: Segment | Box, n: int) -> np.ndarray:
    if isinstance(item, Segment):
        return item.point(np.linspace(0.0, 1.0, 8 * n + 1))
    axes = [np.unique(np.linspace(item.lo[k], item.hi[k], n)) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def sampled(problem: Problem, R1: float, r1: float, n: int = 5) -> dict[str, float]:
    """Worst values over a grid of poses (every leg, piece, orientation, motion).

    Keys: ``speed/<j>`` the largest joint speed over bound of constraint j
    (a ratio), ``min_len``, ``max_len``, ``angle/<j>`` (degrees), ``min_s``,
    ``max_s``, ``disc``.
    """
    r = problem.robot
    sliding = r.kind is RobotKind.SLIDING
    out: dict[str, float] = {"min_len": np.inf, "max_len": -np.inf, "disc": np.inf}
    out.update({"min_s": np.inf, "max_s": -np.inf})
    for item in (*problem.segments, *problem.boxes):
        P = _positions(item, n)  # (p, 3)
        rots = _rotations(item, n)  # (a, 3, 3)
        for leg in range(r.legs):
            CB = r1 * np.einsum("aij,j->ai", rots, r.platform_dirs[leg])  # (a, 3)
            D = P[:, None, :] + CB[None] - R1 * r.base_dirs[leg]  # (p, a, 3)
            if sliding:
                e, L = r.rail_dirs[leg], r.leg_length[leg]
                eD = D @ e
                disc = eD**2 - np.einsum("...i,...i", D, D) + L**2
                out["disc"] = min(out["disc"], float(disc.min()))
                if disc.min() <= 0:
                    continue
                root = np.sqrt(disc)
                s = eD - root if r.rail_branch.value == "low" else eD + root
                out["min_s"] = min(out["min_s"], float(s.min()))
                out["max_s"] = max(out["max_s"], float(s.max()))
                AB = D - s[..., None] * e
                den = AB @ e
            else:
                AB = D
                den = np.linalg.norm(AB, axis=-1)
                out["min_len"] = min(out["min_len"], float(den.min()))
                out["max_len"] = max(out["max_len"], float(den.max()))
            for j, c in enumerate(problem.constraints):
                if isinstance(c, LegVelocity):
                    worst = 0.0
                    vels = list(c.velocities)
                    # along_path: the segment's own velocity, speed * (to - from) / |to - from|
                    if c.along_path and isinstance(item, Segment) and item.speed:
                        d = item.end - item.start
                        if np.linalg.norm(d) > 0:
                            vels.append(item.speed * d / np.linalg.norm(d))
                    for V in vels:
                        worst = max(worst, float(np.abs(AB @ V / den).max()))
                    for tw in c.twists:
                        Vp = tw[:3] + np.cross(np.radians(tw[3:]), CB)  # (a, 3)
                        worst = max(
                            worst, float(np.abs(np.einsum("pai,ai->pa", AB, Vp) / den).max())
                        )
                    key = f"speed/{j}"
                    out[key] = max(out.get(key, 0.0), worst / c.bound(leg))
                elif isinstance(c, JointAngle):
                    if c.joint.value == "base":
                        cos = (AB @ c.axis) / den
                    else:
                        axis = np.einsum("aij,j->ai", rots, c.axis)
                        cos = np.einsum("pai,ai->pa", AB, axis) / den
                    deg = float(np.degrees(np.arccos(np.clip(cos.min(), -1.0, 1.0))))
                    out[f"angle/{j}"] = max(out.get(f"angle/{j}", 0.0), deg)
    return out


def violations(problem: Problem, worst: dict[str, float]) -> list[str]:
    """Constraints the sampled worst values violate (beyond rounding)."""
    bad = []
    if problem.robot.kind is RobotKind.SLIDING and worst["disc"] <= 0:
        return ["reachability"]
    for j, c in enumerate(problem.constraints):
        if isinstance(c, LegVelocity) and worst[f"speed/{j}"] > 1 + SLACK:
            bad.append(f"speed {worst[f'speed/{j}']}")
        elif isinstance(c, JointAngle) and worst[f"angle/{j}"] > c.max_deg * (1 + SLACK):
            bad.append(f"angle {worst[f'angle/{j}']}")
        elif isinstance(c, (LegLength, RailStroke)):
            lo, hi = ("min_len", "max_len") if isinstance(c, LegLength) else ("min_s", "max_s")
            if c.min is not None and worst[lo] < c.min - SLACK * max(1.0, abs(c.min)):
                bad.append(f"{lo} {worst[lo]}")
            if c.max is not None and worst[hi] > c.max + SLACK * max(1.0, abs(c.max)):
                bad.append(f"{hi} {worst[hi]}")
    return bad


def _witness_value(
    problem: Problem, R1: float, r1: float, w: dict[str, Any], j: int, name: str
) -> float:
    """The quantity ``name`` of constraint j at the witness pose, by the formulas here."""
    r = problem.robot
    pose = w["pose"]
    if "segment" in pose:
        item: Segment | Box = problem.segments[pose["segment"] - 1]
        P = item.point(pose["lambda"])
    else:
        item = problem.boxes[pose["box"] - 1]
        P = np.asarray(pose["point"], float)
    rot = Rotation.from_euler(w["euler_seq"], w["euler_deg"], degrees=True).as_matrix()
    leg = w["leg"] - 1
    CB = r1 * rot @ r.platform_dirs[leg]
    D = P + CB - R1 * r.base_dirs[leg]
    if r.kind is RobotKind.SLIDING:
        e, L = r.rail_dirs[leg], r.leg_length[leg]
        disc = (D @ e) ** 2 - D @ D + L**2
        if name == "min_discriminant":
            return float(disc)
        s = D @ e - math.sqrt(disc) if r.rail_branch.value == "low" else D @ e + math.sqrt(disc)
        if name in ("min_s", "max_s"):
            return float(s)
        AB = D - s * e
        den = float(AB @ e)
    else:
        AB = D
        den = float(np.linalg.norm(AB))
        if name in ("min_length", "max_length"):
            return den
    c = problem.constraints[j]
    if isinstance(c, JointAngle):
        axis = c.axis if c.joint.value == "base" else rot @ c.axis
        return math.degrees(math.acos(max(-1.0, min(1.0, float(AB @ axis) / den))))
    assert isinstance(c, LegVelocity)
    if w.get("velocity") == "path":
        assert isinstance(item, Segment) and c.along_path and item.speed is not None
        d = item.end - item.start
        Vp = item.speed * d / np.linalg.norm(d) if item.speed else np.zeros(3)
    elif "velocity" in w:
        Vp = c.velocities[w["velocity"] - 1]
    else:
        tw = c.twists[w["twist"] - 1]
        Vp = tw[:3] + np.cross(np.radians(tw[3:]), CB)
    speed = abs(float(AB @ Vp) / den)
    return speed / c.bound(leg) if name == "max_ratio" else speed


def _violated_by_witness(problem: Problem, R1: float, r1: float, answer: dict[str, Any]) -> bool:
    """Some quantity proved violated has a witness pose that violates it by the formulas here."""
    if answer.get("reachability", {}).get("verdict") == "infeasible":
        rec = answer["reachability"]
        return _witness_value(problem, R1, r1, rec["witness"], -1, "min_discriminant") < 0
    for j, rec in enumerate(answer["constraints"]):
        for name, q in rec.items():
            if not (isinstance(q, dict) and q.get("verdict") == "infeasible"):
                continue
            value = _witness_value(problem, R1, r1, q["witness"], j, name)
            c = problem.constraints[j]
            tol = SLACK * max(1.0, abs(value))
            if name in ("min_length", "min_s"):
                assert isinstance(c, (LegLength, RailStroke)) and c.min is not None
                if value < c.min + tol:
                    return True
            elif name in ("max_length", "max_s"):
                assert isinstance(c, (LegLength, RailStroke)) and c.max is not None
                if value > c.max - tol:
                    return True
            elif name == "max_angle_deg":
                assert isinstance(c, JointAngle)
                if value > c.max_deg - tol:
                    return True
            elif name == "max_speed":
                assert isinstance(c, LegVelocity)
                if value > c.bound(q["witness"]["leg"] - 1) - tol:
                    return True
            elif name == "max_ratio" and value > 1 - tol:
                return True
    return False


def _reference_applies(problem: Problem) -> bool:
    return (
        problem.robot.kind is RobotKind.GOUGH
        and all(p.euler_range_deg is None for p in (*problem.segments, *problem.boxes))
        and all(
            len(c.twists) == 0 and not c.along_path
            for c in problem.constraints
            if isinstance(c, LegVelocity)
        )
    )


def check_paving_centres(problem: Problem, parts: int) -> dict[str, int]:
    """Pave, then check every inner and outer box centre (see the module docstring)."""
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    paving = pave(problem, max(x1 - x0, y1 - y0) / parts)
    counts = {"inner": 0, "outer": 0}
    for key in paving:
        sub = problem if key is None else one_leg(problem, key - 1)
        for (bx0, by0, bx1, by1), cls in paving[key]:
            if cls == "boundary":
                continue
            R1, r1 = 0.5 * (bx0 + bx1), 0.5 * (by0 + by1)
            answer = verify(sub, R1, r1)
            where = f"plane {key}, box {(bx0, by0, bx1, by1)} {cls}, centre {(R1, r1)}"
            if cls == "inner":
                assert answer["verdict"] == "feasible", (where, answer)
                bad = violations(sub, sampled(sub, R1, r1))
                assert not bad, (where, bad)
            else:
                assert answer["verdict"] == "infeasible", (where, answer)
                assert _violated_by_witness(sub, R1, r1, answer), (where, answer)
            if _reference_applies(sub):
                assert bool(ref.feasible(sub, None, R1, r1)[0]) == (cls == "inner"), where
            counts[cls] += 1
    return counts


# Found by the thorough profile: V along the rail with the bound |V|, met with equality
# at every pose (pave proved it inner; verify said undecided).
EQUALITY_ON_A_RAIL = Problem(
    Robot(
        np.array([[1.0, 0.0, 0.0]]),
        np.array([[1.0, 0.0, 0.0]]),
        kind="sliding",
        leg_length=np.array([1.0]),
        rail_dirs=np.array([[0.0, 0.0, 1.0]]),
    ),
    DesignPlane((0.0, 1.0), (0.0, 1.0)),
    boxes=(Box([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]),),
    constraints=(LegVelocity(1.0, [[0.0, 0.0, 1.0]]),),
)


# along_path always in the default profile: a fast plunge on one segment, slow moves
# elsewhere, two legs, a global velocity too.
PLUNGE_EXAMPLE = Problem(
    Robot.from_angles([0, 120], [30, 150]),
    DesignPlane((0.3, 1.8), (0.0, 1.2)),
    segments=(
        Segment([0.0, 0.0, 1.2], [0.0, 0.0, 1.0], speed=0.4),
        Segment([0.0, 0.0, 1.0], [0.3, 0.1, 1.0], speed=0.2),
    ),
    constraints=(LegVelocity(0.35, [[0.1, 0.0, 0.0]], along_path=True),),
)


# Each example runs a paving and a few dozen verify calls: a third of the default
# profile's examples keeps it at a few seconds; the thorough profile runs all of its own.
_PROFILE = settings().max_examples
_EXAMPLES = max(3, _PROFILE // 3) if _PROFILE <= 12 else _PROFILE


# The default profile's examples come from a fixed seed (chosen so that they stay a few
# seconds: some sliding problems near a singular pose take far longer); the thorough
# profile draws at random.
_DEFAULT_SEED = seed(3) if _PROFILE <= 12 else (lambda f: f)


@_DEFAULT_SEED
@settings(max_examples=_EXAMPLES)
@given(certified_problems(), st.sampled_from([4, 6]))
@example(EQUALITY_ON_A_RAIL, 4)
@example(PLUNGE_EXAMPLE, 6)
@pytest.mark.slow
def test_paving_centres(problem: Problem, parts: int) -> None:
    counts = check_paving_centres(problem, parts)
    event(f"{problem.robot.kind.value}, {problem.robot.planes.value} planes")
    event(f"inner boxes: {'some' if counts['inner'] else 'none'}")
    event(f"outer boxes: {'some' if counts['outer'] else 'none'}")
    along = any(isinstance(c, LegVelocity) and c.along_path for c in problem.constraints)
    event(f"along_path: {along}")


def test_one_rail_example() -> None:
    """The one-leg sliding example (test_sliding.ONE_RAIL), through the same checks."""
    from test_sliding import ONE_RAIL

    counts = check_paving_centres(ONE_RAIL, 8)
    assert counts["inner"] and counts["outer"]


@pytest.mark.slow
def test_planes_per_leg_use_one_leg() -> None:
    robot = Robot.from_angles([0, 120], [30, 150], Planes.PER_LEG)
    problem = Problem(
        robot,
        DesignPlane((0.5, 2.0), (0.0, 1.0)),
        segments=(Segment([-0.2, 0.0, 1.0], [0.2, 0.1, 1.1]),),
        constraints=(LegVelocity([0.3, 0.35], [[0.1, 0.3, 0.2]]),),
    )
    counts = check_paving_centres(problem, 8)
    assert counts["inner"] and counts["outer"]
