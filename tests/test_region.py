"""correct_region against the brute-force reference, and closed-form areas."""

from __future__ import annotations

import dataclasses

import fixtures as fx
import numpy as np
import pytest
import shapely
from fixtures import assert_matches_reference, relative_tol
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import quad

from gough_design import (
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    Robot,
    Segment,
    correct_region,
)

# --- hand-made problems ------------------------------------------------------------------


#: The hand-made problems whose reference takes more than a few seconds.
SLOW_HAND_MADE = {"boxes_velocity"}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.slow) if n in SLOW_HAND_MADE else n
        for n in sorted(fx.HAND_MADE)
    ],
)
def test_hand_made_problem_matches_reference(name: str) -> None:
    problem = fx.HAND_MADE[name]()
    heavy = bool(problem.boxes) or problem.robot.legs > 3
    assert_matches_reference(
        problem, seed=len(name), points=120 if heavy else 300, boundary=12 if heavy else 30
    )


def test_hyperbola_two_branches_region_is_the_band_between_them() -> None:
    # Feasible where 3 s^2 - t^2 <= 1 (s = 0.5 - R1, t = r1 - 0.5): the band
    # |s| <= sqrt((1 + t^2) / 3) for t in [-1.5, 1.5], inside the rectangle.
    problem = fx.hyperbola_two_branches()
    region = correct_region(problem)[None]
    area, _ = quad(lambda t: 2 * np.sqrt((1 + t * t) / 3), -1.5, 1.5, epsabs=1e-14)
    tol = relative_tol(problem)
    assert_allclose(region.area, area, rtol=0, atol=region.length * tol)
    assert region.geom_type == "Polygon"
    outside = shapely.box(*problem.plane.bounds).difference(region)
    assert len(shapely.get_parts(outside)) == 2  # one piece beyond each branch


def test_ellipse_inside_is_a_hole_of_the_closed_form_area() -> None:
    # |rho_dot| <= c |V|  <=>  c^2 |X|^2 >= (X.a)^2 with X = (0.5 - R1, r1 - 0.5, 1):
    # infeasible inside the ellipse of that conic, area pi |det Q| / det(Q2)^1.5.
    problem = fx.ellipse_inside()
    region = correct_region(problem)[None]
    V = np.array([0.0, 0.2, 1.0])
    a, c = V / np.linalg.norm(V), 0.9 / np.linalg.norm(V)
    M = np.array([[-1.0, 0.0, 0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])  # X = M (R1, r1, 1)
    Q = M.T @ (c * c * np.eye(3) - np.outer(a, a)) @ M
    ellipse = np.pi * abs(np.linalg.det(Q)) / np.linalg.det(Q[:2, :2]) ** 1.5
    tol = relative_tol(problem)
    assert region.geom_type == "Polygon" and len(region.interiors) == 1
    hole = shapely.Polygon(region.interiors[0])
    assert_allclose(hole.area, ellipse, rtol=0, atol=hole.length * tol)
    assert_allclose(region.area, 4.0 - ellipse, rtol=0, atol=hole.length * tol)


def test_conic_missing_the_rectangle_leaves_all_of_it() -> None:
    problem = fx.conic_misses_rectangle()
    region = correct_region(problem)[None]
    rect = shapely.box(*problem.plane.bounds)
    assert region.geom_type == "Polygon"
    assert_allclose(region.area, rect.area, rtol=1e-12)
    assert region.symmetric_difference(rect).area < 1e-12


def test_impossible_constraint_gives_an_empty_multipolygon() -> None:
    problem = dataclasses.replace(fx.one_leg_one_segment(), constraints=(LegLength(max=0.01),))
    region = correct_region(problem)[None]
    assert region.is_empty and region.geom_type == "MultiPolygon"


def test_parallel_up_to_roundoff_matches_exactly_parallel() -> None:
    # Rot(-90 deg about z) v = u up to 1e-17: the region of the exact twin.
    problem = fx.parallel_roundoff()
    twin = dataclasses.replace(
        problem,
        robot=Robot.from_angles([0.0, 90.0], [0.0, 90.0]),
        segments=tuple(Segment(s.start, s.end) for s in problem.segments),
    )
    a, b = correct_region(problem)[None], correct_region(twin)[None]
    tol = relative_tol(problem)
    assert a.area > 0.1
    assert a.symmetric_difference(b).area <= 2 * (a.length + b.length) * tol


def test_segment_of_sub_normal_length_is_its_one_pose() -> None:
    # Found by the thorough profile: an edge 1.8e-274 long, whose length
    # squares to zero.  It is one pose, and the region is that of the pose.
    pose = np.array([0.0, 0.0, 1.0])
    base = Problem(
        Robot.from_angles([0.0], [0.0]),
        DesignPlane((0.0, 1.0), (0.0, 1.0)),
        segments=(Segment(pose, pose),),
        constraints=(LegVelocity(0.9, [[0.0, 0.0, 1.0]]),),
    )
    tiny = dataclasses.replace(base, segments=(Segment(pose, pose + [1.77904009e-274, 0, 0]),))
    a, b = correct_region(base)[None], correct_region(tiny)[None]
    tol = relative_tol(base)
    # |g| = 1 / sqrt(1 + (R1 - r1)^2) <= 0.9: two corner triangles.
    side = 1 - np.sqrt(1 / 0.81 - 1)
    assert_allclose(a.area, side**2, rtol=1e-4)
    assert a.symmetric_difference(b).area <= 2 * (a.length + b.length) * tol


def test_length_bound_reached_only_on_a_double_line_leaves_nothing() -> None:
    # Found by the thorough profile.  u = w, so |AB|^2 = (R1 - r1)^2 + 1 and
    # |AB| <= 1 only on the line R1 = r1, a double line whose two branches
    # coincide: at most a sliver within the tolerance of it.
    pose = [0.0, 0.0, 1.0]
    problem = Problem(
        Robot.from_angles([0.0], [0.0]),
        DesignPlane((0.0, 1.0), (0.0, 1.6)),
        segments=(Segment(pose, pose),),
        constraints=(LegLength(max=1.0),),
    )
    region = correct_region(problem)[None]
    assert region.area <= 2 * region.length * relative_tol(problem)


def test_minimum_length_over_a_sub_normal_edge() -> None:
    # Found by the thorough profile: an edge whose projection squares to zero.
    problem = Problem(
        Robot.from_angles([0.0], [0.0]),
        DesignPlane((0.0, 1.0), (0.0, 1.0)),
        segments=(Segment([0.0, 0.0, 1.0], [9.14846148e-181, 0.0, 1.0]),),
        constraints=(LegLength(min=1.0),),
    )
    # |AB|^2 = (R1 - r1)^2 + 1 >= 1: every design.
    assert_allclose(correct_region(problem)[None].area, 1.0, rtol=1e-12)


def test_per_leg_planes_are_the_one_leg_problems() -> None:
    problem = fx.per_leg_planes()
    regions = correct_region(problem)
    assert list(regions) == [1, 2, 3]
    tol = relative_tol(problem)
    for key, region in regions.items():
        one = dataclasses.replace(
            problem,
            robot=Robot(
                problem.robot.base_dirs[key - 1 : key], problem.robot.platform_dirs[key - 1 : key]
            ),
        )
        alone = correct_region(one)[None]
        assert region.symmetric_difference(alone).area <= 2 * (region.length + alone.length) * tol


def test_plane_not_at_the_origin_and_not_square() -> None:
    problem = dataclasses.replace(
        fx.one_leg_one_segment(), plane=DesignPlane((0.7, 0.95), (-0.4, 2.6))
    )
    assert_matches_reference(problem, seed=3)


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), float("inf")])
def test_tolerance_must_be_a_positive_number(bad: float) -> None:
    with pytest.raises(ValueError, match="tolerance"):
        correct_region(fx.one_leg_one_segment(), bad)


# --- random problems ---------------------------------------------------------------------

seeds = st.integers(0, 2**32 - 1)


@given(fx.problems(kinds=("leg_velocity",)), seeds)
def test_random_velocity_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, seed)


@given(fx.problems(kinds=("leg_length",)), seeds)
def test_random_length_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, seed)


@given(fx.problems(kinds=("joint_angle",)), seeds)
def test_random_joint_angle_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, seed)


@given(fx.problems(kinds=("leg_velocity", "leg_length", "joint_angle")), seeds)
def test_random_mixed_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, seed)


@given(fx.problems(kinds=("leg_velocity",)), seeds, st.sampled_from([1e-4, 1e-3]))
def test_coarse_tolerance_is_honoured(problem: Problem, seed: int, share: float) -> None:
    tol = share * problem.plane.diagonal
    assert_matches_reference(problem, seed, tolerance=tol)


def test_default_tolerance_is_a_millionth_of_the_diagonal() -> None:
    problem = fx.demo()
    default = correct_region(problem)[None]
    explicit = correct_region(problem, 1e-6 * problem.plane.diagonal)[None]
    assert default.equals_exact(explicit, 0.0)
    coarse = correct_region(problem, 1e-2 * problem.plane.diagonal)[None]
    assert shapely.get_num_coordinates(coarse) < shapely.get_num_coordinates(default)


@pytest.mark.parametrize("lo", [2.2250738585072014e-308, 1e-307, 2.2250738585e-313, 1e-300])
def test_tiny_rectangle_bound_is_like_zero(lo: float) -> None:
    def problem(r1_lo: float) -> Problem:
        return Problem(
            Robot.from_angles([0.0], [0.0]),
            DesignPlane((0.0, 0.90625), (r1_lo, 1.0)),
            segments=(Segment([0.0, 0.0, 1.125], [0.0, 0.0, 1.125]),),
            constraints=(JointAngle("base", [0.95782629, 0.0, 0.28734789], 110.0),),
        )

    tiny, zero = correct_region(problem(lo))[None], correct_region(problem(0.0))[None]
    tol = relative_tol(problem(0.0))
    assert tiny.symmetric_difference(zero).area <= 2 * (tiny.length + zero.length) * tol
    assert_matches_reference(problem(lo), seed=5)
