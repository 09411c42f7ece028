"""``rail_stroke`` (sliding robots): the exact pointwise slack on segments.

The truth is computed by dense sampling with the formulas of seed
section 5 (``D = OB_i - R1 u_i``, ``s = e.D -+ sqrt((e.D)^2 - |D|^2 + L^2)``),
the rotation from SciPy: the verdict of a design is "every sampled pose
reachable and its ``s`` within the range".  No engine code is used for it
(:mod:`gough_design.testing.sliding` imports no module of the package).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from gough_design import Problem
from gough_design.constraints import RailStroke
from gough_design.load import parse_problem
from gough_design.testing.problems import SLIDING_RAIL_TOML
from gough_design.testing.sliding import leg_frame, piece_samples, rail_coordinate

TOML = SLIDING_RAIL_TOML

#: branch -> (min, max): both bounds bind somewhere in the plane
BOUNDS = {"low": (0.0, 0.4), "high": (1.5, 2.1)}


def _problem(branch: str) -> Problem:
    d = tomllib.loads(TOML)
    d["robot"]["rail_branch"] = branch
    lo, hi = BOUNDS[branch]
    d["constraint"][0].update({"min": lo, "max": hi})
    return parse_problem(d)


def _sampled(problem: Problem, R1: np.ndarray, r1: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per design: the smallest discriminant over the sampled poses of every leg, and the
    margin ``max(s - max, min - s)`` (200 designs at a time: bounded memory)."""
    parts = [
        _sampled_block(problem, R1[k : k + 200], r1[k : k + 200]) for k in range(0, len(R1), 200)
    ]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _sampled_block(problem: Problem, R1: np.ndarray, r1: np.ndarray) -> tuple[np.ndarray, ...]:
    doc = tomllib.loads(TOML)
    d = doc["robot"]
    c = problem.constraints[0]
    assert isinstance(c, RailStroke)
    branch = problem.robot.rail_branch.value
    disc_min = np.full(R1.shape, np.inf)
    margin = np.full(R1.shape, -np.inf)
    for leg in range(3):
        u, v, e = leg_frame(d, leg)
        for P, rot in piece_samples(doc, 4001, 9):  # the segments (TOML has no box)
            # D (designs, poses, 3)
            D = P[None] + r1[:, None, None] * (rot @ v) - R1[:, None, None] * u
            s, disc = rail_coordinate(D, e, d["leg_length"], branch)
            disc_min = np.minimum(disc_min, disc.min(axis=1))
            margin = np.maximum(margin, np.maximum(s.max(axis=1) - c.max, c.min - s.min(axis=1)))
    return disc_min, margin


@pytest.mark.parametrize("branch", sorted(BOUNDS))
def test_slack_against_sampling(branch: str) -> None:
    problem = _problem(branch)
    rng = np.random.default_rng(3)
    R1 = rng.uniform(0.5, 2.0, 400)
    r1 = rng.uniform(0.0, 1.0, 400)
    disc_min, margin = _sampled(problem, R1, r1)
    c = problem.constraints[0]
    slack = np.max([c.slack(problem, leg, R1, r1) for leg in range(3)], axis=0)
    reach = disc_min > 1e-6
    assert reach.sum() > 50 and (~reach).sum() > 50  # both kinds of designs drawn
    # Sampling finds each extreme to about (1/4000)^2 of the curvature: within 1e-6.
    np.testing.assert_allclose(slack[reach], margin[reach], atol=1e-6, rtol=0)
    assert np.all(slack[disc_min < -1e-6] == np.inf)
