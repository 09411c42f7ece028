"""The ``leg_velocity`` kind: ``|rho_dot_i| <= max_i`` for every pose and velocity.

The contract: ``rho_dot_i = AB_i . V / |AB_i|`` with
``AB_i = OC + Rot (r1 v_i) - R1 u_i``; with a twist ``(v, omega)`` the leg
speed is ``n_i . (v + omega x CB_i)``, ``CB_i = Rot (r1 v_i)``, omega in
degrees per second; with ``along_path`` a segment's own velocity
``speed (to - from) / |to - from|`` applies on that segment only.

The truth in this file is a dense sampling of those formulas with numpy and
SciPy's rotations, written here; the problems are built through the public
classes from the same numbers.  Over a box the sampling covers the whole box
(faces and interior), not only its edges: the paper's claim that the edges
suffice is false where the line through a base joint along V crosses a face.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import (
    Box,
    DesignPlane,
    LegVelocity,
    Problem,
    Robot,
    Segment,
    check,
    correct_region,
)

Array = NDArray[np.float64]

BASE = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (0, 120, 240)]
PLATFORM = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (60, 180, 300)]
PLANE = ((0.0, 2.0), (0.0, 1.5))

#: Segments ``(start, end, euler_deg)`` (sequence ``xyz``), the second one turned.
SEGMENTS = (
    ([-0.3, -0.2, 0.8], [0.3, 0.1, 1.0], [0.0, 0.0, 0.0]),
    ([0.3, 0.1, 1.0], [0.0, 0.3, 1.2], [5.0, -8.0, 15.0]),
)
VELOCITIES = [[0.0, 0.0, 0.5], [0.3, 0.1, 0.0]]


def _rot(euler: list[float]) -> Array:
    return Rotation.from_euler("xyz", euler, degrees=True).as_matrix()


def _poses(segments: Any, samples: int) -> list[tuple[Array, Array]]:
    """``(C (m, 3), Rot)`` for each segment, sampled at ``samples`` lambdas."""
    lam = np.linspace(0.0, 1.0, samples)[:, None]
    return [
        (np.asarray(s) + lam * (np.asarray(e) - np.asarray(s)), _rot(eu)) for s, e, eu in segments
    ]


def _box_poses(lo: list[float], hi: list[float], euler: list[float], n: int) -> list[Any]:
    """Every point of an ``n^3`` lattice filling the box (faces and interior)."""
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi, strict=True)]
    C = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    return [(C, _rot(euler))]


def worst_speed(
    poses: list[tuple[Array, Array]],
    R1: Any,
    r1: Any,
    velocities: list[list[float]],
    twists: Sequence[tuple[list[float], list[float]]] = (),
    legs: tuple[int, ...] = (0, 1, 2),
    chunk: int = 64,
) -> Array:
    """Largest ``|rho_dot|`` over the legs, sampled poses and velocities, per design.

    Designs go ``chunk`` at a time, so no array exceeds ``chunk x poses``.
    """
    R1 = np.atleast_1d(np.asarray(R1, float))
    r1 = np.atleast_1d(np.asarray(r1, float))
    out = np.zeros(R1.shape)
    for k in range(0, R1.size, chunk):
        a, b = R1[k : k + chunk, None], r1[k : k + chunk, None]  # (n, 1)
        for C, rot in poses:
            for leg in legs:
                u, v = np.asarray(BASE[leg]), rot @ np.asarray(PLATFORM[leg])
                # AB = C + w with w = r1 v - R1 u: |AB|^2 and AB . V expanded.
                norm = np.sqrt(
                    (C * C).sum(1)
                    + 2 * (b * (C @ v) - a * (C @ u))
                    + b * b
                    - 2 * a * b * (u @ v)
                    + a * a
                )
                for V in velocities:
                    V = np.asarray(V, float)
                    dot = (C @ V) + b * (v @ V) - a * (u @ V)
                    out[k : k + chunk] = np.maximum(
                        out[k : k + chunk], (np.abs(dot) / norm).max(axis=1)
                    )
                for lin, omega in twists:
                    # n . (lin + w x r1 v) = (AB . lin + r1 AB . (w x v)) / |AB|
                    w = np.radians(np.asarray(omega, float))
                    wv = np.cross(w, v)
                    dot = (C @ np.asarray(lin)) + b * (v @ lin) - a * (u @ lin)
                    dot = dot + b * ((C @ wv) + b * (v @ wv) - a * (u @ wv))
                    out[k : k + chunk] = np.maximum(
                        out[k : k + chunk], (np.abs(dot) / norm).max(axis=1)
                    )
    return out


def _problem(segments: Any = SEGMENTS, boxes: Any = (), **constraint: Any) -> Problem:
    return Problem(
        Robot(np.array(BASE), np.array(PLATFORM)),
        DesignPlane(*PLANE),
        segments=tuple(Segment(s, e, eu) for s, e, eu in segments),
        boxes=tuple(Box(lo, hi, eu) for lo, hi, eu in boxes),
        constraints=(LegVelocity(**constraint),),
    )


def _grid(n: int) -> tuple[Array, Array]:
    (x0, x1), (y0, y1) = PLANE
    gx, gy = np.meshgrid(np.linspace(x0, x1, n + 2)[1:-1], np.linspace(y0, y1, n + 2)[1:-1])
    return gx.ravel(), gy.ravel()


def _assert_region_is_the_sampled_one(
    problem: Problem, speed: Array, bound: float, R1: Array, r1: Array, margin: float
) -> tuple[int, int]:
    """The region's membership is the sampled verdict away from the bound."""
    region = correct_region(problem)[None]
    judged = np.abs(speed - bound) > margin * bound
    truth = speed <= bound
    inside = shapely.contains_xy(region, R1, r1)
    wrong = np.flatnonzero(judged & (inside != truth))
    assert not wrong.size, [
        (float(R1[i]), float(r1[i]), float(speed[i]), bool(inside[i])) for i in wrong[:5]
    ]
    return int(np.sum(judged & truth)), int(np.sum(judged & ~truth))


@pytest.mark.parametrize("bound", [0.30, 0.42, 0.47])
def test_region_on_segments_is_the_sampled_one(bound: float) -> None:
    problem = _problem(max=bound, velocities=VELOCITIES)
    R1, r1 = _grid(23)
    speed = worst_speed(_poses(SEGMENTS, 2001), R1, r1, VELOCITIES)
    hold, fail = _assert_region_is_the_sampled_one(problem, speed, bound, R1, r1, 1e-3)
    assert hold > 0 and fail > 0, (hold, fail)


def test_per_leg_bounds_are_each_legs_own() -> None:
    bounds = [0.5, 0.36, 0.44]
    problem = _problem(max=np.array(bounds), velocities=VELOCITIES)
    R1, r1 = _grid(19)
    poses = _poses(SEGMENTS, 2001)
    ratio = np.max(
        [worst_speed(poses, R1, r1, VELOCITIES, legs=(k,)) / bounds[k] for k in range(3)], axis=0
    )
    hold, fail = _assert_region_is_the_sampled_one(problem, ratio, 1.0, R1, r1, 1e-3)
    assert hold > 0 and fail > 0, (hold, fail)


def test_check_reports_the_sampled_worst_speed_leg_and_pose() -> None:
    bound = 0.42
    problem = _problem(max=bound, velocities=VELOCITIES)
    poses = _poses(SEGMENTS, 20001)
    for R1, r1 in [(0.2, 0.3), (1.5, 0.6), (0.8, 1.4), (1.9, 0.1)]:
        sampled = float(worst_speed(poses, R1, r1, VELOCITIES)[0])
        row = check(problem, R1, r1)["constraints"][0]
        assert row["kind"] == "leg_velocity"
        got = row["max_speed"]
        # Sampled poses are attained, and 1/20000 of a segment apart they
        # come within 1e-7 of the worst (|d rho_dot / d lambda| < 2 here).
        assert sampled - 1e-12 <= got <= sampled + 1e-6, (R1, r1, got, sampled)
        assert row["max_ratio"] == pytest.approx(got / bound, rel=1e-12)
        assert row["ok"] == (got <= bound)
        # The reported leg and pose attain it.
        leg, pose = row["leg"] - 1, row["pose"]
        s, e, eu = SEGMENTS[pose["segment"] - 1]
        C = np.asarray(s) + pose["lambda"] * (np.asarray(e) - np.asarray(s))
        at = worst_speed([(C[None, :], _rot(eu))], R1, r1, VELOCITIES, legs=(leg,))
        assert at[0] == pytest.approx(got, abs=1e-9)


@pytest.mark.slow
def test_region_over_a_box_is_the_sampled_one_faces_included() -> None:
    # V along x: the line through a base joint along V crosses the box's
    # faces for some designs, where the worst pose is not on an edge.
    velocities = [[0.4, 0.0, 0.0]]
    # The box straddles the base joints' height, so legs can lie along V.
    box = ([0.6, -0.15, -0.1], [0.8, 0.15, 0.1], [0.0, 0.0, 0.0])
    bound = 0.39
    problem = _problem(segments=(), boxes=(box,), max=bound, velocities=velocities)
    R1, r1 = _grid(19)
    speed = worst_speed(_box_poses(*box, 33), R1, r1, velocities)
    hold, fail = _assert_region_is_the_sampled_one(problem, speed, bound, R1, r1, 2e-3)
    assert hold > 0 and fail > 0, (hold, fail)
    # Edges alone would be wrong somewhere: a design whose sampled worst is
    # well above its edges' worst, and the region leaves it out.
    lo, hi, eu = box
    edges = []
    for axis in range(3):
        for c in np.array(np.meshgrid(*[[lo[k], hi[k]] for k in range(3) if k != axis])).T.reshape(
            -1, 2
        ):
            t = np.linspace(lo[axis], hi[axis], 801)
            pts = np.zeros((t.size, 3))
            pts[:, axis] = t
            pts[:, [k for k in range(3) if k != axis]] = c
            edges.append(pts)
    edge_speed = worst_speed([(np.concatenate(edges), _rot(eu))], R1, r1, velocities)
    face_only = (speed > bound * 1.005) & (edge_speed < bound * 0.995)
    assert face_only.any()
    region = correct_region(problem)[None]
    assert not shapely.contains_xy(region, R1[face_only], r1[face_only]).any()


def test_twists_are_n_dot_v_plus_omega_cross_cb() -> None:
    twists = [([0.1, 0.0, 0.2], [0.0, 0.0, 30.0]), ([0.0, 0.2, 0.0], [20.0, 0.0, 0.0])]
    bound = 0.4
    problem = _problem(
        max=bound,
        twists=np.array([lin + om for lin, om in twists], float),
    )
    poses = _poses(SEGMENTS, 20001)
    for R1, r1 in [(0.2, 0.3), (1.5, 0.6), (0.8, 1.4)]:
        sampled = float(worst_speed(poses, R1, r1, [], twists)[0])
        got = check(problem, R1, r1)["constraints"][0]["max_speed"]
        assert sampled - 1e-12 <= got <= sampled + 1e-6, (R1, r1, got, sampled)


def test_along_path_applies_each_segments_velocity_on_it_only() -> None:
    # Segment 1 at speed 0.5 (its own direction), segment 2 at speed 0.1:
    # no other velocity.  A design's worst is the larger of the two legs'
    # speeds, each on its own segment.
    p = Problem(
        Robot(np.array(BASE), np.array(PLATFORM)),
        DesignPlane(*PLANE),
        segments=(
            Segment(SEGMENTS[0][0], SEGMENTS[0][1], SEGMENTS[0][2], speed=0.5),
            Segment(SEGMENTS[1][0], SEGMENTS[1][1], SEGMENTS[1][2], speed=0.1),
        ),
        constraints=(LegVelocity(max=np.array([0.3]), along_path=True),),
    )
    poses = _poses(SEGMENTS, 20001)
    for R1, r1 in [(0.2, 0.3), (1.5, 0.6), (0.8, 1.4)]:
        worst = 0.0
        for (s, e, _), pose, speed in zip(SEGMENTS, poses, (0.5, 0.1), strict=True):
            d = np.asarray(e, float) - np.asarray(s, float)
            V = (speed * d / np.linalg.norm(d)).tolist()
            worst = max(worst, float(worst_speed([pose], R1, r1, [V])[0]))
        got = check(p, R1, r1)["constraints"][0]["max_speed"]
        assert worst - 1e-12 <= got <= worst + 1e-6, (R1, r1, got, worst)


def test_feasible_is_the_sampled_verdict_leg_by_leg() -> None:
    bound = 0.42
    problem = _problem(max=bound, velocities=VELOCITIES)
    c = problem.constraints[0]
    R1, r1 = _grid(15)
    poses = _poses(SEGMENTS, 2001)
    for leg in range(3):
        speed = worst_speed(poses, R1, r1, VELOCITIES, legs=(leg,))
        judged = np.abs(speed - bound) > 1e-3 * bound
        got = c.feasible(problem, leg, R1, r1)
        assert np.array_equal(got[judged], (speed <= bound)[judged]), leg
