"""The conditioning's Lipschitz branch and bound and its design gradient, against
independent truths written here.

The truths: ``numpy.linalg.cond`` of J built from the problem's definition
(rows ``[n_i, (CB_i x n_i) / length]``), on dense grids of poses, refined by
``scipy.optimize.minimize_scalar`` along each segment; for the gradient, central
finite differences of ``log cond`` at random points of the boxes.
"""

from __future__ import annotations

import math
import tomllib
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gough_design.certify.conditioning_bnb import gradient_enclosure, worst_condition
from gough_design.certify.coupled import frame
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem
from gough_design.problem import Problem
from gough_design.testing.reference import refined_min
from gough_design.testing.strategies import examples

LENGTH = 0.5
CONDITIONING = f'\n[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = {LENGTH}\n'


def demo() -> Problem:
    head = DEMO_TOML.split("[[constraint]]")[0]
    return parse_problem(tomllib.loads(head + CONDITIONING))


def with_segment(a: list[float], b: list[float], euler: list[float]) -> Problem:
    head = DEMO_TOML.split("[[segment]]")[0]
    seg = f"[[segment]]\nfrom = {a}\nto = {b}\neuler_deg = {euler}\n"
    return parse_problem(tomllib.loads(head + seg + CONDITIONING))


def cond_at(p: Problem, R1: float, r1: float, C: Any, rot: Any, L: float = LENGTH) -> float:
    A = R1 * p.robot.base_dirs
    CB = r1 * p.robot.platform_dirs @ np.asarray(rot).T
    AB = np.asarray(C) + CB - A
    n = AB / np.linalg.norm(AB, axis=1)[:, None]
    J = np.hstack([n, np.cross(CB, n) / L])
    return min(float(np.linalg.cond(J)), 1e300)


def sampled_max(p: Problem, R1: float, r1: float) -> float:
    """Dense lambda grid on every segment, then a bounded minimiser about the best."""
    best = 0.0
    for seg in p.segments:

        def g(lam: float, seg: Any = seg) -> float:
            return -cond_at(p, R1, r1, seg.start + lam * (seg.end - seg.start), seg.rotation)

        best = max(best, -refined_min(g, n=801)[1])
    return best


@pytest.mark.parametrize(("R1", "r1"), [(1.8, 0.3), (0.3, 1.5), (1.0, 0.05), (0.2, 0.2)])
def test_demo_enclosure_holds_the_sampled_maximum(R1: float, r1: float) -> None:
    p = demo()
    w = worst_condition(p, LENGTH, np.array([R1]), np.array([r1]), rel=1e-8)
    truth = sampled_max(p, R1, r1)
    lo, hi = float(w.lower[0]), float(w.upper[0])
    assert bool(w.converged[0])
    assert truth <= hi * (1 + 1e-12)
    # The lower end is reached at the witness pose (recomputed here), so it is at most
    # the true maximum, which the refined sampling approaches.
    seg = p.segments[int(w.target[0])]
    lam = float(w.point[0, 2])
    at = cond_at(p, R1, r1, seg.start + lam * (seg.end - seg.start), seg.rotation)
    assert lo <= at * (1 + 1e-9)
    assert hi - lo <= 1e-8 * lo * 1.01
    np.testing.assert_allclose(lo, truth, rtol=1e-6)


@pytest.mark.slow
@settings(deadline=None)
@given(
    a=st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
    b=st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
    euler=st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3),
    R1=st.floats(0.05, 2.0),
    r1=st.floats(1e-3, 2.0),
)
def test_random_segments_near_singular_designs_too(
    a: list[float], b: list[float], euler: list[float], R1: float, r1: float
) -> None:
    # Small r1 (down to 1e-3) brings J near the structural singular set r1 = 0.
    a = [a[0], a[1], 1.0 + a[2]]
    b = [b[0], b[1], 1.0 + b[2]]
    p = with_segment(a, b, euler)
    w = worst_condition(p, LENGTH, np.array([R1]), np.array([r1]), rel=1e-7)
    truth = sampled_max(p, R1, r1)
    lo, hi = float(w.lower[0]), float(w.upper[0])
    if math.isinf(lo):
        assert truth > 1e12  # J lost rank to rounding at a pose: the sampling sees it too
        return
    assert truth <= hi * (1 + 1e-9)
    seg = p.segments[0]
    lam = float(w.point[0, 2])
    at = cond_at(p, R1, r1, seg.start + lam * (seg.end - seg.start), seg.rotation)
    assert lo <= at * (1 + 1e-7)
    if bool(w.converged[0]) and truth < 1e8:
        np.testing.assert_allclose(lo, truth, rtol=1e-5)


@pytest.mark.slow
def test_box_workspace_against_a_dense_grid() -> None:
    head = DEMO_TOML.split("[[segment]]")[0]
    text = head + "[[box]]\nmin = [-0.1, -0.05, 0.9]\nmax = [0.1, 0.05, 1.1]\n" + CONDITIONING
    p = parse_problem(tomllib.loads(text))
    R1, r1 = 1.2, 0.7
    w = worst_condition(p, LENGTH, np.array([R1]), np.array([r1]), rel=1e-7)
    g = [np.linspace(lo, hi, 15) for lo, hi in zip(p.boxes[0].lo, p.boxes[0].hi, strict=True)]
    rot = np.eye(3)
    best = max(
        cond_at(p, R1, r1, np.array([x, y, z]), rot) for x in g[0] for y in g[1] for z in g[2]
    )
    assert best <= float(w.upper[0]) * (1 + 1e-12)
    # The maximum of a smooth function over a box: the 15^3 grid comes within 5e-3.
    np.testing.assert_allclose(float(w.lower[0]), best, rtol=5e-3)


def test_a_verdict_stops_early_and_agrees_with_the_value() -> None:
    p = demo()
    rng = np.random.default_rng(3)
    R1, r1 = rng.uniform(0.01, 2, 30), rng.uniform(0.01, 2, 30)
    full = worst_condition(p, LENGTH, R1, r1, rel=1e-9)
    quick = worst_condition(p, LENGTH, R1, r1, decide=20.0)
    sure = (quick.upper <= 20.0) | (quick.lower > 20.0)
    assert np.all((quick.upper <= 20.0) <= (full.lower <= 20.0 * (1 + 1e-9)))
    assert np.all((quick.lower > 20.0) <= (full.upper > 20.0))
    assert sure.mean() > 0.9


@settings(max_examples=examples(30), deadline=None)
@given(
    R1=st.floats(0.2, 2.0),
    r1=st.floats(0.05, 2.0),
    piece=st.integers(0, 2),
    t0=st.floats(0.0, 0.99),
    size=st.floats(-6.0, -2.5),
    seed=st.integers(0, 2**31 - 1),
)
def test_gradient_enclosure_holds_finite_differences(
    R1: float, r1: float, piece: int, t0: float, size: float, seed: int
) -> None:
    p = demo()
    fr = frame(p)
    seg = p.segments[piece]
    h = 10.0**size
    t1 = min(1.0, t0 + h)
    glo, ghi = gradient_enclosure(
        fr,
        np.array([piece]),
        np.array([[R1, r1]]),
        np.array([[h, h]]),
        np.array([[t0, 0.0, 0.0]]),
        np.array([[t1, 0.0, 0.0]]),
        LENGTH,
    )
    rng = np.random.default_rng(seed)
    for _ in range(10):
        x, y = R1 + rng.uniform(-h, h), r1 + rng.uniform(-h, h)
        lam = rng.uniform(t0, t1)
        C = seg.start + lam * (seg.end - seg.start)

        def lc(u: float, v: float, C: Any = C) -> float:
            return math.log(cond_at(p, u, v, C, seg.rotation))

        d = 1e-6
        gR = (lc(x + d, y) - lc(x - d, y)) / (2 * d)
        gr = (lc(x, y + d) - lc(x, y - d)) / (2 * d)
        slack = 1e-5 * (1 + abs(gR) + abs(gr))  # the differences' own error
        assert glo[0, 0] - slack <= gR <= ghi[0, 0] + slack
        assert glo[0, 1] - slack <= gr <= ghi[0, 1] + slack


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["conditioning", "stroke"])
def test_choose_with_a_conditioning_constraint_picks_a_regular_design_meeting_it(
    objective: str,
) -> None:
    from gough_design.choose import choose

    # The demo's leg speed and a conditioning bound of 8: the designs near r1 = 0 and
    # R1 = 0 (singular) and many others are out.
    head = DEMO_TOML
    p = parse_problem(tomllib.loads(head + CONDITIONING.replace("50.0", "8.0")))
    c = choose(p, nodes=60, objective=objective)
    R1, r1 = float(c.R1[c.best, 0]), float(c.r1[c.best, 0])
    assert not bool(c.singular[c.best]) if len(c.singular) else True
    truth = sampled_max(p, R1, r1)
    assert math.isfinite(truth) and truth < 1e8  # not singular at any sampled pose
    assert truth <= 8.0 * (1 + 1e-6)  # the constraint holds at the chosen design
