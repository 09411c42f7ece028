"""The closed-form extremes of gough_design.kinematics against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from gough_design import Robot, Segment
from gough_design.kinematics import (
    box_cos_extremes,
    box_length_extremes,
    leg_matrix,
    ray_meets_box,
    rays_meet_box,
    segment_cos_extremes,
    segment_length_extremes,
)
from gough_design.problem import rotation_matrix
from gough_design.testing import reference as ref

RTOL = 1e-9

coord = st.floats(-2.0, 2.0, allow_nan=False, allow_subnormal=False)
vec = st.tuples(coord, coord, coord).map(np.array)
# Directions: components zero or not tiny (a subnormal one has its own test).
unit_vec = (
    vec.filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(lambda v: v / np.linalg.norm(v))
    .map(lambda v: np.where(np.abs(v) < 1e-6, 0.0, v))
    .map(lambda v: v / np.linalg.norm(v))
)
small = st.sampled_from([0.0, 0.1, 0.5, 1.0])


@st.composite
def boxes(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    lo = draw(vec)
    return lo, lo + np.array([draw(small), draw(small), draw(small)])


def cosine_at(X: np.ndarray, a: np.ndarray) -> float:
    return float(X @ a / np.linalg.norm(X))


# --- the leg vector and the rotation ------------------------------------------------------


@given(vec, vec, vec, coord, coord)
def test_leg_matrix_is_the_contract_leg_vector(u, w, P, R1, r1) -> None:
    # AB = OC + Rot (r1 v) - R1 u, with w = Rot v.
    assert_allclose(
        leg_matrix(u, w, P) @ [R1, r1, 1.0], P + r1 * w - R1 * u, rtol=1e-12, atol=1e-12
    )


@pytest.mark.parametrize("seq", ["xyz", "zyx", "XYZ", "ZXZ", "zxz", "yxy"])
def test_rotation_is_scipy_from_euler_in_degrees(seq: str) -> None:
    angles = [10.0, -35.0, 170.0]
    want = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
    assert_allclose(rotation_matrix(angles, seq), want, rtol=0, atol=1e-15)
    assert_allclose(Segment([0, 0, 1], [0, 0, 1], angles, seq).rotation, want, rtol=0, atol=1e-15)


def test_joint_directions_follow_the_angles_and_are_normalised() -> None:
    robot = Robot.from_angles([0.0, 90.0, 200.0], [45.0, 180.0, -30.0])
    a = np.radians([0.0, 90.0, 200.0])
    assert_allclose(robot.base_dirs, np.stack([np.cos(a), np.sin(a), 0 * a], 1), atol=1e-15)
    robot = Robot(np.array([[2.0, 0, 0]]), np.array([[0, 3.0, 4.0]]))
    assert_allclose(robot.platform_dirs, [[0, 0.6, 0.8]], atol=1e-15)


# --- segments -----------------------------------------------------------------------------


@given(vec, vec, unit_vec)
def test_segment_cos_extremes(X0, d, a) -> None:
    # Keep the leg vector away from zero along the segment (no direction there).
    lam = np.linspace(0, 1, 2001)
    assume(np.min(np.linalg.norm(X0 + lam[:, None] * d, axis=1)) > 0.05)
    gmax, lmax, gmin, lmin = (float(v[0]) for v in segment_cos_extremes(X0[None], d, a))
    want = ref.segment_extremes(ref.cosine(a)[0], X0[None], d)
    assert_allclose([gmax, gmin], [want[0][0], want[2][0]], rtol=RTOL, atol=1e-12)
    assert 0 <= lmax <= 1 and 0 <= lmin <= 1
    assert_allclose(cosine_at(X0 + lmax * d, a), gmax, rtol=RTOL, atol=1e-12)
    assert_allclose(cosine_at(X0 + lmin * d, a), gmin, rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize(
    "X0, d",
    [
        ([1.0, 0.5, 1.0], [0.0, 0.0, 0.0]),  # a point
        ([0.0, 0.0, 1.0], [0.0, 0.0, 2.0]),  # along the leg: constant direction
        ([0.2, 0.1, 1.0], [0.4, 0.2, 2.0]),  # parallel to X0
        ([1.0, 0.0, 0.0], [-2.0, 0.0, 0.1]),  # turns by nearly 180 degrees
    ],
)
@pytest.mark.parametrize("a", [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, 0.8]])
def test_segment_cos_extremes_degenerate(X0, d, a) -> None:
    X0, d, a = np.array(X0), np.array(d), np.array(a)
    got = segment_cos_extremes(X0[None], d, a)
    want = ref.segment_extremes(ref.cosine(a)[0], X0[None], d)
    assert_allclose([got[0][0], got[2][0]], [want[0][0], want[2][0]], rtol=RTOL, atol=1e-9)


@given(vec, vec)
def test_segment_length_extremes(X0, d) -> None:
    lmin, lam_min, lmax, lam_max = (float(v[0]) for v in segment_length_extremes(X0[None], d))
    want = ref.segment_extremes(ref.length(1.0)[0], X0[None], d)
    assert_allclose([lmax, lmin], [want[0][0], want[2][0]], rtol=RTOL, atol=1e-12)
    assert_allclose(np.linalg.norm(X0 + lam_min * d), lmin, rtol=RTOL, atol=1e-12)
    assert_allclose(np.linalg.norm(X0 + lam_max * d), lmax, rtol=RTOL, atol=1e-12)


# --- boxes --------------------------------------------------------------------------------


def away_from_box(Ap: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float = 0.05) -> bool:
    return float(np.linalg.norm(np.clip(Ap, lo, hi) - Ap)) > margin


@given(vec, boxes(), unit_vec)
def test_box_cos_extremes(Ap, box, a) -> None:
    lo, hi = box
    assume(away_from_box(Ap, lo, hi))
    gmax, pmax, gmin, pmin = box_cos_extremes(Ap[None], lo, hi, a)
    f, df = ref.cosine(a)
    want_max, _ = ref.box_max(f, df, Ap, lo, hi)
    want_min, _ = ref.box_max(lambda X: -f(X), lambda X: -df(X), Ap, lo, hi)
    assert_allclose([gmax[0], gmin[0]], [want_max, -want_min], rtol=RTOL, atol=1e-12)
    for g, p in ((gmax[0], pmax[0]), (gmin[0], pmin[0])):
        assert np.all(p >= lo - 1e-12) and np.all(p <= hi + 1e-12)
        assert_allclose(cosine_at(p - Ap, a), g, rtol=RTOL, atol=1e-12)


def test_box_cos_maximum_inside_a_face() -> None:
    # A' under the middle of a wide box, a vertical: the leg is vertical at the
    # middle of the lower face, while every edge leans.
    lo, hi, Ap, a = (
        np.array([-1.0, -1, 1]),
        np.array([1.0, 1, 1.5]),
        np.zeros(3),
        np.array([0, 0, 1.0]),
    )
    gmax, pmax, _, _ = box_cos_extremes(Ap[None], lo, hi, a)
    want, where = ref.box_max(*ref.cosine(a), Ap, lo, hi)
    assert_allclose([gmax[0], want], [1.0, 1.0], rtol=1e-12)
    assert_allclose(cosine_at(pmax[0] - Ap, a), 1.0, rtol=1e-12)
    edges_only = max(
        ref.segment_extremes(ref.cosine(a)[0], (s - Ap)[None], e - s)[0][0]
        for s, e in _box_edges(lo, hi)
    )
    assert edges_only < 0.85


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    corners = [np.where([(k >> j) & 1 for j in range(3)], hi, lo) for k in range(8)]
    return [(corners[k], corners[k | 1 << j]) for j in range(3) for k in range(8) if not k & 1 << j]


@given(vec, boxes())
def test_box_length_extremes(Ap, box) -> None:
    lo, hi = box
    lmin, pmin, lmax, pmax = box_length_extremes(Ap[None], lo, hi)
    f, df = ref.length(1.0)
    want_max, _ = ref.box_max(f, df, Ap, lo, hi)
    want_min, _ = ref.box_max(lambda X: -f(X), lambda X: -df(X), Ap, lo, hi)
    assert_allclose([lmax[0], lmin[0]], [want_max, -want_min], rtol=RTOL, atol=1e-9)
    assert_allclose(np.linalg.norm(pmin[0] - Ap), lmin[0], rtol=RTOL, atol=1e-12)
    assert_allclose(np.linalg.norm(pmax[0] - Ap), lmax[0], rtol=RTOL, atol=1e-12)


@given(vec, unit_vec, boxes(), st.booleans())
@example(  # a point box 2e-174 below the start of an upward ray
    np.array([1.0, 0.0, 1.9519836537056184e-174]),
    np.array([0.0, 0.0, 1.0]),
    (np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])),
    False,
)
def test_ray_meets_box(origin, a, box, both_ways) -> None:
    lo, hi = box

    def gap(t: float) -> float:
        # The largest coordinate of the way into the box, not its norm: a
        # norm squares 1e-174 to zero (found by the thorough profile).
        p = origin + t * a
        return float(np.max(np.abs(np.clip(p, lo, hi) - p)))

    # The gap is convex in t: its minimum over the ray is found to round-off.
    res = minimize_scalar(
        gap, bounds=(-20.0 if both_ways else 0.0, 20.0), method="bounded", options={"xatol": 1e-13}
    )
    nearest = min(res.fun, gap(0.0) if not both_ways else res.fun)
    # A hit leaves no gap at all where the ray is inside the box; only a flat
    # box can leave round-off there, and a near miss a tiny gap: skip both.
    assume(nearest == 0.0 or nearest > 1e-6)
    got = bool(ray_meets_box(origin[None], a, lo, hi, both_ways=both_ways)[0])
    assert got == (nearest == 0.0)


@given(vec, unit_vec, boxes())
def test_rays_meet_box_both_ways(origin, a, box) -> None:
    lo, hi = box

    def gap(t: float) -> float:
        # The largest coordinate of the way into the box, not its norm: a
        # norm squares 1e-174 to zero (found by the thorough profile).
        p = origin + t * a
        return float(np.max(np.abs(np.clip(p, lo, hi) - p)))

    # Forward: t in [0, 20]; backward: t in [-20, 0] (the gap is convex in t).
    near = []
    for bounds in ((0.0, 20.0), (-20.0, 0.0)):
        res = minimize_scalar(gap, bounds=bounds, method="bounded", options={"xatol": 1e-13})
        near.append(min(res.fun, gap(0.0)))
    assume(all(g == 0.0 or g > 1e-6 for g in near))
    forward, backward = rays_meet_box(origin[None], a, lo, hi)
    assert [bool(forward[0]), bool(backward[0])] == [g == 0.0 for g in near]


def test_ray_meets_box_with_a_subnormal_direction_component() -> None:
    # A velocity such as (0, 1, 1e-310) is valid input: the slab test must not
    # overflow (RuntimeWarnings from the package are errors in this suite).
    a = np.array([0.0, 1.0, 2.2250738585e-313])
    lo, hi = np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.1])
    assert ray_meets_box(np.zeros((1, 3)), a, lo, hi, both_ways=False).tolist() == [True]
    gmax, _, _, _ = box_cos_extremes(np.zeros((1, 3)), lo, hi, a)
    assert_allclose(gmax, [1.0], rtol=1e-12)


def test_critical_point_far_off_a_tiny_edge_does_not_overflow() -> None:
    """A box edge of length ~3e-235: the critical lambda is near the largest float,
    and ``t * t * d.d`` overflowed (a RuntimeWarning, an error under pytest) though
    the point is off the segment and unused.  The leg speed is the closed form."""
    import warnings

    from gough_design import Box, DesignPlane, JointAngle, LegLength, LegVelocity, Problem, Robot
    from gough_design import check as check_design

    V = np.array([0.9998477, 0.01745241, 0.0])
    p = Problem(
        Robot(np.array([[1.0, 0, 0]]), np.array([[1.0, 0, 0]])),
        DesignPlane((0.0, 1.0), (0.0, 1.0)),
        boxes=(Box(np.array([0.0, 2.99258869e-235, 1.0]), np.array([0.05, 2.99258869e-235, 1.0])),),
        constraints=(
            LegVelocity(np.array([0.5]), V[None]),
            LegLength(max=1.0),
            JointAngle("base", np.array([0, 0, 1.0]), 20.0),
        ),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        answer = check_design(p, 0.0, 0.0)
    # R1 = r1 = 0: the leg is OC = (x, y, 1), x in [0, 0.05]; its speed n.V grows with x.
    x, y = 0.05, 2.99258869e-235
    want = (x * V[0] + y * V[1]) / np.sqrt(x * x + y * y + 1.0)
    assert answer["constraints"][0]["max_speed"] == pytest.approx(want, rel=1e-12)
