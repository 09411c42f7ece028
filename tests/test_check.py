"""check: every worst value against the brute-force reference, and its pose re-evaluated."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from gough_design import LegLength, LegVelocity, Problem, check, correct_region
from gough_design.load import parse_problem
from gough_design.testing import problems as fx
from gough_design.testing import reference as ref
from gough_design.testing.strategies import problems as random_problems

RTOL = 1e-9


def design_of(problem: Problem, R1: float | list[float], r1: float | list[float], leg: int):
    """The (R1, r1) of leg ``leg`` (from 1)."""
    R1v = np.broadcast_to(np.atleast_1d(R1), (problem.robot.legs,))
    r1v = np.broadcast_to(np.atleast_1d(r1), (problem.robot.legs,))
    return float(R1v[leg - 1]), float(r1v[leg - 1])


def assert_pose_in_workspace(problem: Problem, record: dict) -> None:
    piece, where = ref.piece_of(problem, record)
    assert ref.in_piece(piece, where), record


def assert_check_matches(problem: Problem, R1, r1) -> None:
    got = check(problem, R1, r1)
    want = ref.check(problem, R1, r1)
    assert isinstance(got["feasible"], bool)
    near_bound = False
    assert len(got["constraints"]) == len(problem.constraints)
    for g, w, c in zip(got["constraints"], want["constraints"], problem.constraints, strict=True):
        assert g["kind"] == w["kind"] == c.kind
        assert isinstance(g["ok"], bool)
        if c.kind == "leg_velocity":
            assert_allclose(g["max_speed"], w["max_speed"], rtol=RTOL, atol=0)
            assert_allclose(g["max_ratio"], w["max_ratio"], rtol=RTOL, atol=0)
            leg = g["leg"]
            assert 1 <= leg <= problem.robot.legs
            assert_pose_in_workspace(problem, g["pose"])
            at_pose = ref.speed_at(
                problem, c, leg, *design_of(problem, R1, r1, leg), g["pose"], g["velocity"]
            )
            assert_allclose(
                at_pose, g["max_ratio"] * ref.speed_bound(c, leg - 1), rtol=RTOL, atol=1e-15
            )
            value, bound = w["max_ratio"], 1.0
        elif c.kind == "leg_length":
            assert_allclose(g["min_length"], w["min_length"], rtol=RTOL, atol=1e-15)
            assert_allclose(g["max_length"], w["max_length"], rtol=RTOL, atol=0)
            for which in ("min", "max"):
                leg, pose = g[f"{which}_leg"], g[f"{which}_pose"]
                assert_pose_in_workspace(problem, pose)
                at_pose = ref.length_at(problem, leg, *design_of(problem, R1, r1, leg), pose)
                assert_allclose(at_pose, g[f"{which}_length"], rtol=RTOL, atol=1e-15)
            value = None
            for bound, v in ((c.min, w["min_length"]), (c.max, w["max_length"])):
                if bound is not None and abs(v - bound) <= RTOL * bound:
                    near_bound = True
        else:
            # arccos near 0 or 180 degrees turns a cosine's round-off (1e-16)
            # into 1e-6 degrees: below 0.01 degree compare absolutely.
            atol = 2e-6 if min(w["max_angle_deg"], 180 - w["max_angle_deg"]) < 0.01 else 0.0
            assert_allclose(g["max_angle_deg"], w["max_angle_deg"], rtol=RTOL, atol=atol)
            leg = g["leg"]
            assert_pose_in_workspace(problem, g["pose"])
            at_pose = ref.angle_at(problem, c, leg, *design_of(problem, R1, r1, leg), g["pose"])
            assert_allclose(at_pose, g["max_angle_deg"], rtol=RTOL, atol=atol)
            value, bound = w["max_angle_deg"], c.max_deg
        if value is not None and abs(value - bound) <= RTOL * bound:
            near_bound = True
        elif not near_bound:
            assert g["ok"] == w["ok"], (g, w)
    if not near_bound:
        assert got["feasible"] == want["feasible"]


def random_designs(problem: Problem, n: int, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = problem.plane.bounds
    return [(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))) for _ in range(n)]


@pytest.mark.parametrize("name", sorted(fx.HAND_MADE))
def test_hand_made_problem_values_match_reference(name: str) -> None:
    problem = fx.HAND_MADE[name]()
    for R1, r1 in random_designs(problem, 3, seed=len(name)):
        assert_check_matches(problem, R1, r1)


def test_per_leg_designs() -> None:
    problem = fx.per_leg_planes()
    assert_check_matches(problem, [0.3, 0.9, 1.2], [1.1, 0.2, 0.7])
    got = check(problem, [0.3, 0.9, 1.2], [1.1, 0.2, 0.7])
    assert got["design"] == {"R1": [0.3, 0.9, 1.2], "r1": [1.1, 0.2, 0.7]}


def test_one_design_for_every_leg() -> None:
    got = check(fx.demo(), 1.8, 0.3)
    assert got["design"] == {"R1": 1.8, "r1": 0.3}


def test_per_leg_speed_bounds_give_the_ratio_of_the_leg() -> None:
    # max_speed is over every leg; max_ratio divides each leg's speed by its own bound.
    problem = fx.per_leg_bounds()
    c = problem.constraints[0]
    got = check(problem, 0.6, 0.8)["constraints"][0]
    speeds = [ref.worst_speed(c, problem, leg, 0.6, 0.8).value[0] for leg in range(3)]
    assert_allclose(got["max_speed"], max(speeds), rtol=RTOL)
    assert_allclose(
        got["max_ratio"], max(s / b for s, b in zip(speeds, c.max, strict=True)), rtol=RTOL
    )


def test_designs_of_the_region_pass_check_and_designs_outside_fail() -> None:
    problem = fx.demo()
    region = correct_region(problem)[None]
    inside = region.buffer(-1e-3).representative_point()
    assert check(problem, inside.x, inside.y)["feasible"]
    rect = shapely.box(*problem.plane.bounds)
    outside = rect.difference(region.buffer(1e-3)).representative_point()
    assert not check(problem, outside.x, outside.y)["feasible"]


@pytest.mark.parametrize("bad", [[0.1, 0.2], [float("nan")]])
def test_design_must_be_one_value_or_one_per_leg(bad: list[float]) -> None:
    with pytest.raises(ValueError, match="R1"):
        check(fx.demo(), bad, 0.5)


def test_leg_length_with_only_a_minimum_or_only_a_maximum() -> None:
    base = fx.leg_length()
    for c in (LegLength(min=0.9), LegLength(max=2.0)):
        problem = Problem(base.robot, base.plane, base.segments, constraints=(c,))
        assert_check_matches(problem, 0.7, 1.3)


def test_several_constraints_are_reported_in_order() -> None:
    base = fx.leg_length()
    cs = (LegLength(min=0.9, max=2.2), LegVelocity(0.3, [[0.0, 0.0, 0.4]]), LegLength(max=1.9))
    problem = Problem(base.robot, base.plane, base.segments, constraints=cs)
    got = check(problem, 0.5, 0.9)
    assert [row["kind"] for row in got["constraints"]] == [c.kind for c in cs]
    assert_check_matches(problem, 0.5, 0.9)


# --- random problems ---------------------------------------------------------------------

_share = st.floats(0.0, 1.0)


@given(
    random_problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="some"),
    _share,
    _share,
)
@pytest.mark.slow
def test_random_problem_values_match_reference(problem: Problem, s: float, t: float) -> None:
    x0, y0, x1, y1 = problem.plane.bounds
    assert_check_matches(problem, x0 + s * (x1 - x0), y0 + t * (y1 - y0))


@given(
    random_problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="only"),
    _share,
    _share,
)
def test_random_box_problem_values_match_reference(problem: Problem, s: float, t: float) -> None:
    x0, y0, x1, y1 = problem.plane.bounds
    assert_check_matches(problem, x0 + s * (x1 - x0), y0 + t * (y1 - y0))


# --- a leg that nearly vanishes ------------------------------------------------------


@pytest.mark.parametrize(
    ("half", "r1"),
    [
        ([-0.6317071082430643, 0.9945229996597038, 0.0], 1.1920928955078125e-07),
        ([-0.648688758794882, 0.7263578446997732, 0.0], 9.313225746154785e-10),
    ],
)
def test_check_finds_the_speed_where_the_leg_nearly_vanishes(half: list[float], r1: float) -> None:
    """u = v = x, a segment -h -> h through O in the base plane, V = x, R1 = 0.

    The leg vector is ``C(lambda) + r1 x``: at lambda = 1/2 it is ``r1 x``,
    along V, so the worst speed is exactly 1 (and never above: |V| = 1).
    check answered 0.99987 and 0.668: the critical point ``-c0 / c1`` was
    round-off where ``c0`` and ``c1`` cancel.
    """
    h = np.array(half)
    d = {
        "robot": {"base_dirs": [[1.0, 0.0, 0.0]], "platform_dirs": [[1.0, 0.0, 0.0]]},
        "plane": {"R1": [0.0, 1.0], "r1": [0.0, 1.0]},
        "segment": [{"from": (-h).tolist(), "to": h.tolist()}],
        "constraint": [{"kind": "leg_velocity", "max": 0.5, "velocities": [[1.0, 0.0, 0.0]]}],
    }
    problem = parse_problem(d)
    speed = check(problem, 0.0, r1)["constraints"][0]["max_speed"]
    assert abs(speed - 1.0) <= 1e-9
    # The hot path of the region's verdicts says the same.
    from gough_design.kinematics import segment_cos_range

    hi, lo = segment_cos_range(np.array([-h + [r1, 0.0, 0.0]]), 2 * h, np.array([1.0, 0.0, 0.0]))
    assert abs(float(hi[0]) - 1.0) <= 1e-9
