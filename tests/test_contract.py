"""The contraction of ``pave``'s boundary boxes (certify/contract.py).

The truth is :func:`reference.slack`, the brute-force evaluator of the
contract (dense sampling of every pose, refined; no engine code): a design
of an inner box must meet every constraint, a design of an outer box must
violate one.  The contraction must also keep the paving a tiling and only
ever shrink what the uncontracted paving leaves undecided.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import reference
import shapely
from fixtures import problems
from hypothesis import given

from gough_design import Problem, demo_problem
from gough_design.certify import Paving, pave
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem

#: Relative slack allowed for the reference's round-off (its worst values are
#: accurate to about 1e-12 relative).
SLACK_TOL = 1e-9


def _one_leg() -> Problem:
    d = tomllib.loads(DEMO_TOML)
    d["robot"] = {"base_angles_deg": [-15.0], "platform_angles_deg": [-45.0]}
    return parse_problem(d)


def _eps(problem: Problem, parts: int) -> float:
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    return max(x1 - x0, y1 - y0) / parts


def _boxes(paving: Paving, key: int | None, cls: str) -> np.ndarray:
    return np.array([b for b, c in paving[key] if c == cls], float).reshape(-1, 4)


def _points(boxes: np.ndarray, rng: np.random.Generator, most: int) -> np.ndarray:
    """Random designs inside random boxes (at most ``most`` of them), corners included."""
    if len(boxes) > most:
        boxes = boxes[rng.choice(len(boxes), most, replace=False)]
    u = rng.random((len(boxes), 2))
    u[: len(u) // 8] = rng.integers(0, 2, (len(u) // 8, 2))  # some corners
    return np.column_stack(
        [
            boxes[:, 0] + u[:, 0] * (boxes[:, 2] - boxes[:, 0]),
            boxes[:, 1] + u[:, 1] * (boxes[:, 3] - boxes[:, 1]),
        ]
    )


def _assert_classes_hold(problem: Problem, paving: Paving, seed: int, most: int = 150) -> None:
    rng = np.random.default_rng(seed)
    for key in problem.plane_keys:
        inner = _points(_boxes(paving, key, "inner"), rng, most)
        outer = _points(_boxes(paving, key, "outer"), rng, most)
        if len(inner):
            s = reference.slack(problem, key, inner[:, 0], inner[:, 1])
            bad = inner[s > SLACK_TOL]
            assert not len(bad), (key, "inner designs violating", bad[:3], s.max())
        if len(outer):
            s = reference.slack(problem, key, outer[:, 0], outer[:, 1])
            bad = outer[s < -SLACK_TOL]
            assert not len(bad), (key, "outer designs meeting every constraint", bad[:3])


def _assert_tiles(problem: Problem, paving: Paving) -> None:
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    for key in paving:
        b = np.array([b for b, _ in paving[key]])
        assert np.all(b[:, 2] > b[:, 0]) and np.all(b[:, 3] > b[:, 1])
        area = float(np.sum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])))
        assert math.isclose(area, (x1 - x0) * (y1 - y0), rel_tol=1e-12)
        # No two boxes overlap: the union's area is the sum of the areas.
        union = shapely.union_all(shapely.box(*b.T))
        assert math.isclose(union.area, area, rel_tol=1e-9)


@pytest.mark.parametrize("name", ["one_leg", "demo"])
def test_classes_hold_at_random_designs(name: str) -> None:
    problem = _one_leg() if name == "one_leg" else demo_problem()
    paving = pave(problem, _eps(problem, 32))
    _assert_classes_hold(problem, paving, seed=1, most=150 if name == "one_leg" else 40)
    _assert_tiles(problem, paving)


@pytest.mark.parametrize("name", ["one_leg", "demo"])
def test_contraction_only_shrinks_the_boundary(name: str) -> None:
    problem = _one_leg() if name == "one_leg" else demo_problem()
    eps = _eps(problem, 32)
    plain = pave(problem, eps, contracted=False)
    tight = pave(problem, eps)
    for cls in ("inner", "outer"):
        assert tight.area(None, cls) >= plain.area(None, cls)
    # At least a third less boundary on these (measured: 3.6-4x less at 1/32).
    assert tight.area(None, "boundary") <= plain.area(None, "boundary") / 3
    kept = shapely.union_all(shapely.box(*_boxes(plain, None, "boundary").T))
    inside = shapely.box(*_boxes(tight, None, "boundary").T)
    assert all(shapely.covers(kept.buffer(1e-12), inside))
    # Boundary boxes stay no wider than eps.
    b = _boxes(tight, None, "boundary")
    assert np.all(np.maximum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]) <= eps)


@pytest.mark.slow
@given(problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="some"))
def test_random_problems(problem: Problem) -> None:
    paving = pave(problem, _eps(problem, 8))
    _assert_classes_hold(problem, paving, seed=2, most=40)
    _assert_tiles(problem, paving)
