"""Box workspaces: the whole volume counts, not only its 12 edges.

A box's worst case can lie inside a face: the leg speed reaches |V| where the
line through A along V crosses the translated box, and the shortest leg is
the distance to the box, at a face's foot point.  An answer built from the
edges only accepts designs that are wrong; these tests build such designs and
prove them wrong with the reference (dense face sampling, then bounded
optimisation), and check the box regions against the reference.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from gough_design import (
    Box,
    DesignPlane,
    JointAngle,
    LegLength,
    Problem,
    Robot,
    Segment,
    check,
    correct_region,
)
from gough_design.testing import problems as fx
from gough_design.testing import reference as ref
from gough_design.testing.problems import assert_matches_reference, relative_tol
from gough_design.testing.strategies import examples
from gough_design.testing.strategies import problems as random_problems


def edges_only(problem: Problem) -> Problem:
    """The problem with each box replaced by its 12 edges (as segments)."""
    segments = list(problem.segments)
    for b in problem.boxes:
        corners = [np.where([(k >> j) & 1 for j in range(3)], b.hi, b.lo) for k in range(8)]
        for j in range(3):
            for k in range(8):
                if not k & (1 << j):
                    segments.append(
                        Segment(corners[k], corners[k | (1 << j)], b.euler_deg, b.euler_seq)
                    )
    return dataclasses.replace(problem, segments=tuple(segments), boxes=())


@pytest.mark.slow
def test_edges_only_answer_accepts_too_fast_designs() -> None:
    problem = fx.box_face_trap()
    edges = edges_only(problem)
    box_region = correct_region(problem)[None]
    edge_region = correct_region(edges)[None]
    c = problem.constraints[0]
    # A' = (R1, -r1, 0) under the middle of the box: the edges lean, the face does not.
    R1, r1 = 0.5, 0.5
    assert edge_region.contains(shapely.Point(R1, r1))
    assert not box_region.contains(shapely.Point(R1, r1))
    on_edges = ref.worst_speed(c, edges, 0, R1, r1)
    in_box = ref.worst_speed(c, problem, 0, R1, r1)
    assert on_edges.value[0] < 0.95 * 0.98
    assert_allclose(in_box.value[0], 1.0, rtol=1e-12)  # > max = 0.95
    # The reference found it inside the lower face, not on an edge.
    x, y, z = in_box.where[0]
    assert 0.0 < x < 1.0 and -1.0 < y < 0.0 and 1.0 <= z <= 1.2  # not on an edge
    # The contract formula at that pose, written out.
    AB = np.array([x, y, z]) - np.array([R1, -r1, 0.0])
    assert_allclose(abs(AB @ [0, 0, 1.0]) / np.linalg.norm(AB), 1.0, rtol=1e-12)
    # check agrees and reports a pose in the box.
    row = check(problem, R1, r1)["constraints"][0]
    assert not row["ok"]
    assert_allclose(row["max_speed"], 1.0, rtol=1e-9)
    assert "box" in row["pose"]
    # The wrong designs are a real part of the edges-only answer; the box answer is inside it.
    tol = relative_tol(problem)
    wrong = edge_region.difference(box_region)
    assert wrong.area > 0.02
    assert box_region.difference(edge_region).area <= box_region.length * tol
    assert_matches_reference(problem, correct_region(problem), seed=1, points=200, boundary=20)


@pytest.mark.slow
def test_edges_only_answer_accepts_too_short_legs() -> None:
    problem = fx.boxes_length()
    edges = edges_only(problem)
    box_region = correct_region(problem)[None]
    edge_region = correct_region(edges)[None]
    R1, r1 = 0.5, 0.625  # A' = (0.5, -0.5, -0.375): 0.3 under the lower face's middle
    assert edge_region.contains(shapely.Point(R1, r1))
    assert not box_region.contains(shapely.Point(R1, r1))
    short_edges, _ = ref.length_extremes(edges, 0, R1, r1)
    short_box, _ = ref.length_extremes(problem, 0, R1, r1)
    assert_allclose(short_edges.value[0], 0.5, rtol=1e-9)  # every edge at least 0.5 away
    # The distance from A' to the box, in closed form: to the lower face's plane.
    Ap = np.array([R1, -0.8 * r1, -0.6 * r1])
    b = problem.boxes[0]
    assert_allclose(np.linalg.norm(np.clip(Ap, b.lo, b.hi) - Ap), 0.3, rtol=1e-12)
    assert_allclose(short_box.value[0], 0.3, rtol=1e-9)  # < min = 0.35
    row = check(problem, R1, r1)["constraints"][0]
    assert not row["ok"]
    assert_allclose(row["min_length"], 0.3, rtol=1e-9)
    tol = relative_tol(problem)
    assert edge_region.difference(box_region).area > 0.01
    assert box_region.difference(edge_region).area <= box_region.length * tol
    assert_matches_reference(problem, correct_region(problem), seed=2, points=200, boundary=20)


@pytest.mark.slow
def test_box_with_joint_angle_bound() -> None:
    base = fx.box_face_trap()
    problem = dataclasses.replace(
        base, constraints=(JointAngle("platform", [0.3, 0.0, 1.0], 25.0),)
    )
    assert_matches_reference(problem, correct_region(problem), seed=3, points=120, boundary=12)


@pytest.mark.slow
@pytest.mark.parametrize("flat", [(2,), (0, 1), (0, 1, 2)])
def test_flat_boxes_are_the_lower_dimensional_workspaces(flat: tuple[int, ...]) -> None:
    # A box with zero sides is a rectangle, a segment or a point: the segment
    # and the point have the same region as the equivalent segment problem.
    base = fx.boxes_velocity()
    b = base.boxes[0]
    hi = np.array(b.hi, float)
    hi[list(flat)] = np.asarray(b.lo)[list(flat)]
    problem = dataclasses.replace(base, boxes=(Box(b.lo, hi, b.euler_deg, b.euler_seq),))
    regions = correct_region(problem)
    assert_matches_reference(problem, regions, seed=4, points=100, boundary=10)
    if len(flat) >= 2:
        seg = dataclasses.replace(
            problem, boxes=(), segments=(Segment(b.lo, hi, b.euler_deg, b.euler_seq),)
        )
        a, s = regions[None], correct_region(seg)[None]
        tol = relative_tol(problem)
        assert a.symmetric_difference(s).area <= 2 * (a.length + s.length) * tol


# A box costs the reference ~1 s per example: no shrinking (minutes), the
# failing example is reported as found.
@pytest.mark.slow
@settings(max_examples=examples(6), phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(
    random_problems(kinds=("leg_velocity",), boxes="only", max_legs=2),
    st.integers(0, 2**32 - 1),
)
def test_random_box_velocity_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, correct_region(problem), seed, points=60, boundary=8)


# A box costs the reference ~1 s per example: no shrinking (minutes), the
# failing example is reported as found.
@pytest.mark.slow
@settings(max_examples=examples(6), phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(
    random_problems(kinds=("leg_length", "joint_angle"), boxes="only", max_legs=2),
    st.integers(0, 2**32 - 1),
)
def test_random_box_length_and_angle_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, correct_region(problem), seed, points=60, boundary=8)


def test_box_length_bound_that_always_holds_gives_the_whole_rectangle() -> None:
    # Found by test_random_box_length_and_angle_problems_match_reference.  A' =
    # (R1 - r1, ~0, 0) (v turned onto u up to 6e-17): the box is at least
    # 1.2287 away, more than the minimum 0.996, for every design.
    problem = Problem(
        Robot.from_angles([0.0], [90.0]),
        DesignPlane(
            (-0.8745218413418376, 0.12647815865816225), (-0.8119430765031412, 0.6914354044445157)
        ),
        boxes=(
            Box(
                [0.065900254637372702, 0.0, 1.2286603472367177],
                [0.2659002546373727, 0.2, 1.4286603472367176],
                [0.0, 0.0, -90.0],
            ),
        ),
        constraints=(LegLength(min=0.9960440427897213),),
    )
    region = correct_region(problem)[None]
    rect = shapely.box(*problem.plane.bounds)
    assert check(problem, -0.7200838311947542, 0.2100599569575945)["feasible"]
    assert region.contains(shapely.Point(-0.7200838311947542, 0.2100599569575945))
    assert shapely.hausdorff_distance(region.boundary, rect.boundary) <= relative_tol(problem)
