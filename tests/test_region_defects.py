"""Regression tests of exact-engine defects found by the audit of issue 8.

The truth comes from tests/reference.py's brute-force evaluator or from a
closed form written here, never from the engine.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import fixtures as fx
import numpy as np
import pytest
import reference as ref
import shapely

from gough_design import DesignPlane, correct_region
from gough_design.errors import ProblemError
from gough_design.load import parse_problem
from gough_design.region import _cut


def _one_leg(angle_b: float, angle_p: float, plane: tuple[list[float], list[float]]) -> dict:
    return {
        "robot": {"base_angles_deg": [angle_b], "platform_angles_deg": [angle_p]},
        "plane": {"R1": plane[0], "r1": plane[1]},
    }


# --- item 2: a face merged through a gap of one ulp ------------------------------------


def _issue8_item2() -> Any:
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


def test_issue8_item2_infeasible_wedge_is_not_merged_with_a_feasible_face() -> None:
    # The interior curve of the segment (a pair of lines) is drawn as several
    # polylines; _cut rebuilt the end of one as V[i] + 1 * (V[i+1] - V[i]),
    # an ulp away from where the next one starts, so polygonize dropped both
    # as dangles and the infeasible wedge between them and the end curve was
    # judged with the feasible face beside it (area 8.937 instead of 6.875).
    problem = _issue8_item2()
    region = correct_region(problem)[None]
    assert not ref.feasible(problem, None, [-1.5], [1.2])[0]
    assert not region.contains(shapely.Point(-1.5, 1.2))
    fx.assert_matches_reference(problem, seed=8, points=200, boundary=12)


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


# --- item 3: corners moved out of the rectangle, coarse tolerances ---------------------


def _issue8_item3() -> Any:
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


def test_issue8_item3_sharpened_corner_stays_in_the_rectangle() -> None:
    # A corner where a curve meets the rectangle's edge at a sharp angle was
    # moved onto the crossing of two curves outside it (R1 = -0.0015).
    problem = _issue8_item3()
    region = correct_region(problem)[None]
    _inside_rectangle(problem, region)
    fx.assert_matches_reference(problem, seed=3, points=150, boundary=12)


@pytest.mark.parametrize("tolerance", [0.01, 0.05, 0.3, 1e308])
def test_issue8_item3_coarse_tolerance_on_the_demo_keeps_its_promise(tolerance: float) -> None:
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


# --- tolerance floor and huge planes -----------------------------------------------------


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


def test_huge_plane_is_bad_input() -> None:
    # The plane refuses coordinates the conics could not square (problem.MAX_MAGNITUDE).
    with pytest.raises(ProblemError, match=r"^plane.R1: .*too large"):
        DesignPlane((0.0, 1e200), (0.0, 2.0))


def test_cli_refuses_a_too_fine_tolerance_in_one_line(tmp_path: Any, capsys: Any) -> None:
    from gough_design.cli import main

    problem = tmp_path / "p.toml"
    problem.write_text(
        "[robot]\nbase_angles_deg = [0]\nplatform_angles_deg = [0]\n"
        "[plane]\nR1 = [0, 2]\nr1 = [0, 2]\n"
        "[[segment]]\nfrom = [0, 0, 1]\nto = [0.5, 0, 1]\n"
        '[[constraint]]\nkind = "leg_length"\nmax = 2\n'
    )
    out = tmp_path / "r.geojson"
    code = main(["region", str(problem), "-o", str(out), "--tolerance", "1e-300"])
    assert code == 2
    assert not out.exists()
    # It names the option, not a key of the file (a new user read it as one).
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("gough-design: error: --tolerance (in plane units)")


# --- item 4: the worst angle jumps where the leg vector passes through zero ------------


def test_issue8_item4_angle_jumps_where_the_box_holds_the_base_joint() -> None:
    # A' = R1 u - r1 w = (-r1, 0, R1) and the box [-0.2, 0.2]^3, a = e_z.  By
    # hand: A' inside the box gives every direction (180 degrees); below it
    # every AB points up (at most 90); beside it (|r1| > 0.2, R1 > -0.2) the
    # worst is towards the near bottom edge, at eps = |r1| - 0.2 across:
    # cos = -(R1 + 0.2) / hypot(eps, R1 + 0.2).  So, with t = tan(180 - max):
    # infeasible iff R1 > -0.2 and max(0, |r1| - 0.2) < (R1 + 0.2) t.
    d = {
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


# --- item 6: zero-area parts and slivers ------------------------------------------------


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


def test_issue8_item6_planar_legs_leave_no_zero_area_parts() -> None:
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


# --- hunt seg-11 #15: a line pair's crossing cut out by round-off in lambda ---------------


def _line_pair_crossing() -> Any:
    """Two legs, one segment, platform joint angle <= 135 (hunt seg-11 #15, reduced).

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
    # The designs the hunt found in the answer, infeasible by the reference.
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


# --- hunt seg-11 #20-25: a coarse tolerance on a narrow rectangle left nothing -------------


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


# --- P6: the worst speed where a leg nearly vanishes -------------------------------------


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
    from gough_design import check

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
