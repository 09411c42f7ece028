"""correct_region against the brute-force reference, and closed-form areas.

Also the drawing's rules, each pinned by a problem where it once failed:
faces are not merged through round-off gaps, corners stay in the rectangle,
no zero-area parts or slivers, and the tolerance's floor.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
import shapely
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
from gough_design.errors import ProblemError
from gough_design.load import parse_problem
from gough_design.region import _cut
from gough_design.testing import problems as fx
from gough_design.testing import reference as ref
from gough_design.testing.problems import assert_matches_reference, relative_tol
from gough_design.testing.strategies import problems as random_problems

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
        problem,
        correct_region(problem),
        seed=len(name),
        points=120 if heavy else 300,
        boundary=12 if heavy else 30,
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
    assert_matches_reference(problem, correct_region(problem), seed=3)


@pytest.mark.parametrize("bad", [0.0, -1e-3, float("nan"), float("inf")])
def test_tolerance_must_be_a_positive_number(bad: float) -> None:
    with pytest.raises(ValueError, match="tolerance"):
        correct_region(fx.one_leg_one_segment(), bad)


# --- random problems ---------------------------------------------------------------------

seeds = st.integers(0, 2**32 - 1)


@given(random_problems(kinds=("leg_velocity",)), seeds)
def test_random_velocity_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, correct_region(problem), seed)


@given(random_problems(kinds=("leg_length",)), seeds)
def test_random_length_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, correct_region(problem), seed)


@given(random_problems(kinds=("joint_angle",)), seeds)
def test_random_joint_angle_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, correct_region(problem), seed)


@given(random_problems(kinds=("leg_velocity", "leg_length", "joint_angle")), seeds)
@pytest.mark.slow
def test_random_mixed_problems_match_reference(problem: Problem, seed: int) -> None:
    assert_matches_reference(problem, correct_region(problem), seed)


@given(random_problems(kinds=("leg_velocity",)), seeds, st.sampled_from([1e-4, 1e-3]))
@pytest.mark.slow
def test_coarse_tolerance_is_honoured(problem: Problem, seed: int, share: float) -> None:
    tol = share * problem.plane.diagonal
    assert_matches_reference(problem, correct_region(problem, tol), seed, tolerance=tol)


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
    assert_matches_reference(problem(lo), correct_region(problem(lo)), seed=5)


# --- faces, corners and slivers of the drawn region -----------------------------------


def _one_leg(angle_b: float, angle_p: float, plane: tuple[list[float], list[float]]) -> dict:
    return {
        "robot": {"base_angles_deg": [angle_b], "platform_angles_deg": [angle_p]},
        "plane": {"R1": plane[0], "r1": plane[1]},
    }


def _wedge_next_to_a_feasible_face() -> Any:
    a = -29.92649333650151
    d = _one_leg(a, a, ([-2.113977, 1.120719], [-1.72106, 1.516304]))
    d["segment"] = [
        {
            "from": [-0.547289, 0.31735, -0.879839],
            "to": [-3.327741, 1.520295, 0.830568],
            "euler_deg": [3.1, 3.6, 3.8],
            "euler_seq": "ZXZ",
        }
    ]
    d["constraint"] = [
        {"kind": "leg_velocity", "max": 0.672613, "velocities": [[0.21619, -0.231604, 0.618818]]}
    ]
    return parse_problem(d)


def test_infeasible_wedge_is_not_merged_with_a_feasible_face() -> None:
    # The interior curve of the segment (a pair of lines) is drawn as several
    # polylines; _cut rebuilt the end of one as V[i] + 1 * (V[i+1] - V[i]),
    # an ulp away from where the next one starts, so polygonize dropped both
    # as dangles and the infeasible wedge between them and the end curve was
    # judged with the feasible face beside it (area 8.937 instead of 6.875).
    problem = _wedge_next_to_a_feasible_face()
    region = correct_region(problem)[None]
    assert not ref.feasible(problem, None, [-1.5], [1.2])[0]
    assert not region.contains(shapely.Point(-1.5, 1.2))
    fx.assert_matches_reference(problem, correct_region(problem), seed=8, points=200, boundary=12)


def test_cut_keeps_the_vertices_it_starts_and_ends_at_bit_for_bit() -> None:
    # Two polylines of one line that meet at a vertex whose coordinates do not
    # survive x0 + 1 * (x1 - x0); a span (a foot, lambda = x . d) keeping all.
    # A span whose lambda is 0.5 everywhere (u = w = 0, a foot): all kept.
    shared = [0.3, 1e-17]  # 0.5 + (1e-17 - 0.5) == 0.0 != 1e-17
    a = np.array([[0.1, 0.5], shared])
    b = np.array([shared, [-1.19, -0.9578]])
    assert a[0, 1] + (a[1, 1] - a[0, 1]) != a[1, 1]
    row = np.zeros((1, 16))
    row[0, 4:7] = [1.0, 0.0, 0.0]
    row[0, 1:4] = [-0.5, 0.0, 0.0]
    rows = (np.array([0, 1]), np.vstack([row, row]), np.array([0, 0]))
    parts = _cut([a, b], rows, 0.01)
    assert np.array_equal(parts[0][0][-1], a[-1])
    assert np.array_equal(parts[1][0][0], b[0])
    assert np.array_equal(parts[0][0][0], a[0])
    assert np.array_equal(parts[1][0][-1], b[-1])


def _sharp_corner_at_the_edge() -> Any:
    d = _one_leg(-11.771936269720996, 29.968466366414944, ([0, 1.4930396914387765], [0, 50]))
    d["box"] = [
        {
            "min": [-0.058526632595570074, 0.9434579155403636, 0.7737766918219678],
            "max": [-0.04865689901204299, 1.0475668167846925, 0.8107043752489735],
            "euler_deg": [4.4168997454290135, -2.0768679535090158, 4.593255591107017],
        }
    ]
    V = [-0.048825254139514024, -0.2951759740793974, -0.1989512609444873]
    d["constraint"] = [{"kind": "leg_velocity", "max": 0.35880007163060285, "velocities": [V]}]
    return parse_problem(d)


def _inside_rectangle(problem: Any, region: Any) -> None:
    x0, y0, x1, y1 = region.bounds
    X0, Y0, X1, Y1 = problem.plane.bounds
    assert X0 <= x0 and Y0 <= y0 and x1 <= X1 and y1 <= Y1, (region.bounds, problem.plane.bounds)


@pytest.mark.slow
def test_sharpened_corner_stays_in_the_rectangle() -> None:
    # A corner where a curve meets the rectangle's edge at a sharp angle was
    # moved onto the crossing of two curves outside it (R1 = -0.0015).
    problem = _sharp_corner_at_the_edge()
    region = correct_region(problem)[None]
    _inside_rectangle(problem, region)
    fx.assert_matches_reference(problem, correct_region(problem), seed=3, points=150, boundary=12)


@pytest.mark.parametrize("tolerance", [0.01, 0.05, 0.3, 1e308])
@pytest.mark.slow
def test_coarse_tolerance_on_the_demo_keeps_its_promise(
    tolerance: float,
) -> None:
    # At 0.01 the answer had area 0.6866 (true 0.6345) and reached r1 = 2.119.
    problem = fx.demo()
    region = correct_region(problem, tolerance)[None]
    _inside_rectangle(problem, region)
    assert region.is_valid
    rng = np.random.default_rng(31)
    # The promise, with the tolerance asked for (capped to the rectangle's size
    # for the test's own sampling circles to mean anything).
    tol = min(tolerance, 0.05)
    bad = ref.region_mismatches(problem, None, region, tol, rng, points=150, boundary=12)
    assert not bad, bad[:5]


def _slivers(region: Any, tol: float) -> list[str]:
    """Parts or holes of mean width (2 area / perimeter) at most ``tol``."""
    out = []
    for part in shapely.get_parts(region):
        shell = shapely.Polygon(part.exterior)
        if 2 * shell.area <= tol * shell.length:
            out.append(f"part of area {shell.area:.3g}")
        for hole in part.interiors:
            h = shapely.Polygon(hole)
            if 2 * h.area <= tol * h.length:
                out.append(f"hole of area {h.area:.3g}")
    return out


def test_planar_legs_leave_no_zero_area_parts() -> None:
    # u = x, v = -x, C on the segment (0, 0, 0) -> (0, -0.5, 0): AB = (-(R1 + r1), y, 0)
    # with y in [-0.5, 0], so the leg speed for V = (0.1, 0, 0) is 0.1 |R1 + r1| / |AB|,
    # reaching 0.1 (at y = 0) wherever R1 + r1 != 0: only the line R1 + r1 = 0 is
    # correct, and the answer is empty (it had two zero-area rings along that line).
    d = {
        "robot": {"base_dirs": [[1, 0, 0]], "platform_dirs": [[-1, 0, 0]]},
        "plane": {"R1": [-0.1, 0.1], "r1": [0.0, 0.2]},
        "segment": [{"from": [0, 0, 0], "to": [0, -0.5, 0]}],
        "constraint": [{"kind": "leg_velocity", "max": 0.05, "velocities": [[0.1, 0, 0]]}],
    }
    problem = parse_problem(d)
    for tolerance in (None, 1e-4, 1e-2):
        region = correct_region(problem, tolerance)[None]
        assert region.is_valid
        assert region.is_empty, region.wkt[:200]


def test_sliver_filter_drops_thin_parts_and_holes_only() -> None:
    from gough_design.region import _without_slivers

    tol = 1e-3
    big = shapely.box(0, 0, 1, 1).difference(shapely.box(0.2, 0.2, 0.2 + 0.5 * tol, 0.8))
    big = big.difference(shapely.box(0.5, 0.5, 0.6, 0.6))  # a real hole stays
    thin = shapely.box(2, 0, 2 + 0.9 * tol, 1)  # a strip narrower than the tolerance
    flat = shapely.Polygon([(3, 0), (3.5, 0), (4, 0), (3, 0)])  # zero area
    small_disc = shapely.Point(5, 5).buffer(3 * tol)  # mean width 3 tol: stays
    region = shapely.MultiPolygon([big, thin, small_disc, flat])
    out = _without_slivers(region, tol)
    assert out.is_valid
    assert len(shapely.get_parts(out)) == 2
    assert abs(out.area - (1 - 0.01 + small_disc.area)) < 1e-12
    assert not _slivers(out, tol)


def _line_pair_crossing() -> Any:
    """Two legs, one segment, platform joint angle <= 135.

    Leg 2's cosine interior curve is a pair of lines crossing where ``A'``
    lies on the segment's line; there ``lambda = -c0 / c1`` is 0 / 0 and
    round-off gave a vertex exactly at the crossing a lambda far outside
    [0, 1], so the four rays were cut back from it by 0.0015 and polygonize
    dropped them as dangles: an infeasible part (area 0.069) joined a
    feasible face.
    """
    d = {
        "robot": {
            "base_dirs": [
                [-0.08903999279398588, -0.6454048055721723, 0.7586333215906045],
                [0.0, -1.0, 0.0],
            ],
            "platform_dirs": [
                [0.9996573249755574, 0.026176948307873156, 0.0],
                [0.26543346990146, 0.8779128672558196, -0.39851483104488883],
            ],
        },
        "plane": {
            "R1": [-0.41161994045235406, 0.41161994045235406],
            "r1": [-0.41161994045235406, 0.41161994045235406],
        },
        "segment": [
            {
                "from": [-0.2904333497802176, -0.1682749856911774, 0.17178052798552493],
                "to": [0.265174065591956, 0.18203209998610623, -0.1568406005368365],
            }
        ],
        "constraint": [
            {"kind": "joint_angle", "joint": "platform", "axis": [0.0, -1.0, 0.0], "max_deg": 135.0}
        ],
    }
    return parse_problem(d)


def test_line_pair_crossing_is_not_cut_out_of_an_interior_curve() -> None:
    problem = _line_pair_crossing()
    region = correct_region(problem)[None]
    tol = 1e-6 * problem.plane.diagonal
    # Two designs of that part, infeasible by the reference.
    for design in [(-0.07054811429725916, 0.347142964614783), (0.0499, 0.1061)]:
        assert float(ref.slack(problem, None, *design)[0]) > 0.1
        assert not region.contains(shapely.Point(design))
    # And a grid of reference verdicts, away from the boundary.
    x0, y0, x1, y1 = problem.plane.bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, 15)[1:-1], np.linspace(y0, y1, 15)[1:-1])
    gx, gy = gx.ravel(), gy.ravel()
    ok = ref.slack(problem, None, gx, gy) <= 0
    far = shapely.distance(region.boundary, shapely.points(gx, gy)) > 3 * tol
    inside = shapely.contains_xy(region, gx, gy)
    assert np.array_equal(inside[far], ok[far])


def test_coarse_tolerance_on_a_narrow_rectangle_keeps_the_region() -> None:
    """A rectangle 0.036 x 35.5 at 1e-2 of its diagonal (0.36, ten times its width).

    The region was drawn at 1e-3 of the diagonal, the width itself, and the
    sliver rule then dropped every part: an empty answer where half the
    rectangle is feasible (by the reference).  Drawn at 1e-3 of the short
    side, and slivers judged against at most a twentieth of it, the answer
    keeps its area.
    """
    w, h = 0.017775434953442228, 17.77543495344223
    d = {
        "robot": {
            "base_dirs": [[-0.29348581168865473, 0.9559634293933276, 0.0]],
            "platform_dirs": [[0.9787680818424271, -0.20497083198956853, 0.0]],
        },
        "plane": {"R1": [-w, w], "r1": [-h, h]},
        "segment": [
            {
                "from": [-0.5, 0.0, -0.3912123901788618],
                "to": [0.2610312990728909, 0.0, 0.16420778224728516],
            }
        ],
        "constraint": [
            {
                "kind": "joint_angle",
                "joint": "base",
                "axis": [0.9178872675156388, 9.777926623710907e-07, -0.3968412329026786],
                "max_deg": 135.0,
            }
        ],
    }
    problem = parse_problem(d)
    # The reference's verdict on a grid of cell centres (8 x 400 cells).
    gx, gy = np.meshgrid(
        -w + 2 * w * (np.arange(8) + 0.5) / 8, -h + 2 * h * (np.arange(400) + 0.5) / 400
    )
    share = np.mean(ref.slack(problem, None, gx.ravel(), gy.ravel()) <= 0)
    assert 0.3 < share < 0.7
    for tolerance in (None, 1e-2 * problem.plane.diagonal):
        region = correct_region(problem, tolerance)[None]
        # Up to the cells the boundary crosses (a few rows of 400).
        assert abs(region.area / (4 * w * h) - share) < 0.02, (tolerance, region.area)


def test_sliver_rule_drops_strips_under_two_tolerances_and_keeps_deeper_parts() -> None:
    from gough_design.region import _without_slivers

    tol = 1e-3
    strip = shapely.box(0, 0, 1.8 * tol, 1)  # every point within 0.9 tol of its edge
    disc = shapely.Point(5, 5).buffer(1.5 * tol)  # its centre is 1.5 tol deep: a feature
    out = _without_slivers(shapely.MultiPolygon([strip, disc]), tol)
    assert abs(out.area - disc.area) < 1e-15


# --- the tolerance's floor -------------------------------------------------------------


@pytest.mark.parametrize("tolerance", [1e-12, 1e-300, 5e-324])
def test_tolerance_finer_than_double_precision_is_refused(tolerance: float) -> None:
    with pytest.raises(ProblemError, match=r"^tolerance: .*double precision"):
        correct_region(fx.demo(), tolerance)


def test_tolerance_floor_is_relative_to_the_plane_coordinates() -> None:
    # A small rectangle far from the origin: 1e-9 of its diagonal is below the
    # spacing of doubles near 1e4 times that size.
    problem = dataclasses.replace(fx.demo(), plane=DesignPlane((1e4, 1e4 + 2), (0.0, 2.0)))
    with pytest.raises(ProblemError, match="tolerance"):
        correct_region(problem, 1e-8)
