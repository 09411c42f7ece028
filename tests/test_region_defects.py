"""Regression tests of exact-engine defects found by the audit of issue 8.

The truth comes from tests/reference.py's brute-force evaluator or from a
closed form written here, never from the engine.
"""

from __future__ import annotations

from typing import Any

import fixtures as fx
import numpy as np
import reference as ref
import shapely

from gough_design import correct_region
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
