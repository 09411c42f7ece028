"""The ``leg_length`` kind: ``min <= rho_i <= max`` at every pose.

The contract: ``rho_i = |AB_i|`` with ``AB_i = OC + Rot (r1 v_i) - R1 u_i``.
At a fixed orientation ``AB_i = C - P`` with ``P = R1 u_i - Rot (r1 v_i)``,
so over a segment or a box of C the extreme lengths are the distances from
the point ``P`` to that set: the nearest is the projection (clamped to the
segment, or each coordinate clamped to the box) and the farthest an end of
the segment or a corner of the box.  Those closed forms, and a dense sampling
beside them, are the truth in this file; the problems are built through the
public classes from the same numbers.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import (
    Box,
    DesignPlane,
    LegLength,
    Problem,
    Robot,
    Segment,
    check,
    correct_region,
)

Array = NDArray[np.float64]

BASE = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (0, 110, 250)]
PLATFORM = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (50, 170, 290)]
PLANE = ((-0.5, 2.0), (-0.5, 1.5))

SEGMENTS = (
    ([-0.3, -0.2, 0.8], [0.3, 0.1, 1.0], [0.0, 0.0, 0.0]),
    ([0.3, 0.1, 1.0], [0.0, 0.3, 1.2], [5.0, -8.0, 15.0]),
)
BOX = ([-0.2, -0.1, 0.7], [0.25, 0.3, 1.1], [0.0, 10.0, -20.0])


def _rot(euler: list[float]) -> Array:
    return Rotation.from_euler("xyz", euler, degrees=True).as_matrix()


def _points(leg: int, euler: list[float], R1: Array, r1: Array) -> Array:
    """``P = R1 u - Rot (r1 v)`` per design, (N, 3): the leg is ``C - P``."""
    u = np.asarray(BASE[leg])
    v = _rot(euler) @ np.asarray(PLATFORM[leg])
    return R1[:, None] * u[None, :] - r1[:, None] * v[None, :]


def closed_form_range(
    R1: Any,
    r1: Any,
    segments: Any = SEGMENTS,
    boxes: Any = (),
    legs: tuple[int, ...] = (0, 1, 2),
) -> tuple[Array, Array]:
    """Shortest and longest leg over the legs and the workspace, per design."""
    R1 = np.atleast_1d(np.asarray(R1, float))
    r1 = np.atleast_1d(np.asarray(r1, float))
    lo, hi = np.full(R1.shape, np.inf), np.zeros(R1.shape)
    for leg in legs:
        for s, e, eu in segments:
            P = _points(leg, eu, R1, r1)
            s, e = np.asarray(s, float), np.asarray(e, float)
            d = e - s
            t = np.clip(((P - s) @ d) / (d @ d), 0.0, 1.0)
            near = np.linalg.norm(s + t[:, None] * d - P, axis=1)
            far = np.maximum(np.linalg.norm(s - P, axis=1), np.linalg.norm(e - P, axis=1))
            lo, hi = np.minimum(lo, near), np.maximum(hi, far)
        for blo, bhi, eu in boxes:
            P = _points(leg, eu, R1, r1)
            blo, bhi = np.asarray(blo, float), np.asarray(bhi, float)
            near = np.linalg.norm(np.clip(P, blo, bhi) - P, axis=1)
            far = np.max(
                [
                    np.linalg.norm(np.asarray(c) - P, axis=1)
                    for c in itertools.product(*zip(blo, bhi, strict=True))
                ],
                axis=0,
            )
            lo, hi = np.minimum(lo, near), np.maximum(hi, far)
    return lo, hi


def sampled_range(R1: float, r1: float, segments: Any, boxes: Any, n: int) -> tuple[float, float]:
    """The same by sampling (segments at ``n`` points, boxes on an ``n^3`` lattice)."""
    lengths = []
    for leg in range(3):
        for s, e, eu in segments:
            P = _points(leg, eu, np.array([R1]), np.array([r1]))[0]
            lam = np.linspace(0.0, 1.0, n)[:, None]
            C = np.asarray(s) + lam * (np.asarray(e) - np.asarray(s))
            lengths.append(np.linalg.norm(C - P, axis=1))
        for blo, bhi, eu in boxes:
            P = _points(leg, eu, np.array([R1]), np.array([r1]))[0]
            axes = [np.linspace(a, b, n) for a, b in zip(blo, bhi, strict=True)]
            C = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
            lengths.append(np.linalg.norm(C - P, axis=1))
    every = np.concatenate(lengths)
    return float(every.min()), float(every.max())


def _problem(
    lo: float | None, hi: float | None, segments: Any = SEGMENTS, boxes: Any = ()
) -> Problem:
    return Problem(
        Robot(np.array(BASE), np.array(PLATFORM)),
        DesignPlane(*PLANE),
        segments=tuple(Segment(s, e, eu) for s, e, eu in segments),
        boxes=tuple(Box(a, b, eu) for a, b, eu in boxes),
        constraints=(LegLength(lo, hi),),
    )


def _grid(n: int) -> tuple[Array, Array]:
    (x0, x1), (y0, y1) = PLANE
    gx, gy = np.meshgrid(np.linspace(x0, x1, n + 2)[1:-1], np.linspace(y0, y1, n + 2)[1:-1])
    return gx.ravel(), gy.ravel()


def test_the_closed_forms_of_this_file_agree_with_sampling() -> None:
    # The test's own truth, checked once against brute force.
    for R1, r1 in [(0.2, 0.3), (1.7, -0.4), (-0.3, 1.2)]:
        lo, hi = closed_form_range(R1, r1, SEGMENTS, (BOX,))
        slo, shi = sampled_range(R1, r1, SEGMENTS, (BOX,), 61)
        assert lo[0] <= slo + 1e-12 and shi <= hi[0] + 1e-12
        assert slo - lo[0] < 5e-3 and hi[0] - shi < 1e-12  # corners are sampled


@pytest.mark.parametrize(
    ("lo", "hi", "boxes"),
    [
        (0.95, None, ()),
        (None, 1.6, ()),
        (0.9, 2.0, ()),
        (0.75, 1.9, (BOX,)),
        (0.7, None, (BOX,)),  # the shortest leg can end inside a face of the box
    ],
)
def test_region_is_the_closed_form_verdict(lo: float | None, hi: float | None, boxes: Any) -> None:
    problem = _problem(lo, hi, boxes=boxes)
    region = correct_region(problem)[None]
    R1, r1 = _grid(29)
    near, far = closed_form_range(R1, r1, SEGMENTS, boxes)
    slack = np.minimum(
        near - lo if lo is not None else np.inf, hi - far if hi is not None else np.inf
    )
    judged = np.abs(slack) > 1e-4
    inside = shapely.contains_xy(region, R1, r1)
    wrong = np.flatnonzero(judged & (inside != (slack >= 0)))
    assert not wrong.size, [(float(R1[i]), float(r1[i]), float(slack[i])) for i in wrong[:5]]
    assert (judged & (slack > 0)).any() and (judged & (slack < 0)).any()


def test_check_reports_both_ends_legs_and_poses() -> None:
    problem = _problem(0.7, 1.6, boxes=(BOX,))
    for R1, r1 in [(0.2, 0.3), (1.7, -0.4), (-0.3, 1.2), (0.9, 0.9)]:
        per_leg = [closed_form_range(R1, r1, SEGMENTS, (BOX,), legs=(k,)) for k in range(3)]
        lo = min(float(a[0]) for a, _ in per_leg)
        hi = max(float(b[0]) for _, b in per_leg)
        row = check(problem, R1, r1)["constraints"][0]
        assert row["kind"] == "leg_length"
        assert row["min_length"] == pytest.approx(lo, abs=1e-12)
        assert row["max_length"] == pytest.approx(hi, abs=1e-12)
        assert row["ok"] == (lo >= 0.7 and hi <= 1.6)
        # The legs it names attain the ends.
        assert float(per_leg[row["min_leg"] - 1][0][0]) == pytest.approx(lo, abs=1e-12)
        assert float(per_leg[row["max_leg"] - 1][1][0]) == pytest.approx(hi, abs=1e-12)


def test_feasible_is_the_closed_form_verdict_leg_by_leg() -> None:
    problem = _problem(0.7, 1.6, boxes=(BOX,))
    c = problem.constraints[0]
    R1, r1 = _grid(17)
    for leg in range(3):
        near, far = closed_form_range(R1, r1, SEGMENTS, (BOX,), legs=(leg,))
        slack = np.minimum(near - 0.7, 1.6 - far)
        judged = np.abs(slack) > 1e-9
        got = c.feasible(problem, leg, R1, r1)
        assert np.array_equal(got[judged], (slack >= 0)[judged]), leg


def test_a_leg_through_the_box_has_length_zero_at_its_shortest() -> None:
    # A box at the joints' height: where P = R1 u - Rot (r1 v) lies inside
    # it, some pose puts B on A.
    low = ([0.1, -0.2, -0.1], [0.6, 0.2, 0.1], [0.0, 0.0, 0.0])
    problem = _problem(0.05, None, segments=(), boxes=(low,))
    R1, r1 = _grid(41)
    near, _ = closed_form_range(R1, r1, (), (low,))
    hit = near == 0.0
    assert hit.any()
    region = correct_region(problem)[None]
    assert not shapely.contains_xy(region, R1[hit], r1[hit]).any()
    i = int(np.flatnonzero(hit)[0])
    row = check(problem, float(R1[i]), float(r1[i]))["constraints"][0]
    assert row["min_length"] == pytest.approx(0.0, abs=1e-12) and not row["ok"]
