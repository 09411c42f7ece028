"""``along_path`` path velocities in the features (``WorstCase``), ``tightest`` and ``choose``.

The truth is dense sampling written here: ``rho_dot = AB.V / |AB|`` with the
global velocities on every segment, and each segment's path velocity
``speed * (to - from) / |to - from|`` on that segment only.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gough_design import DesignPlane, LegVelocity, Problem, Robot, Segment, check
from gough_design.cli import main
from gough_design.features import WorstCase
from gough_design.tightest import tightest

BASE = [-15, 15, 105, 135, 225, 255]
PLAT = [-45, 45, 75, 165, 195, 285]
SEGS = [  # (from, to, euler_deg, speed or None)
    ([-0.3, -0.2, 1.0], [0.3, -0.2, 1.1], [0, 0, 0], 0.2),
    ([0.3, -0.2, 1.1], [0.3, 0.3, 1.2], [0, 0, 10], 0.15),
    ([0.3, 0.3, 1.2], [0.3, 0.3, 0.9], [0, 0, 10], 1.5),  # the plunge: fast, vertical
    ([0.3, 0.3, 0.9], [-0.3, 0.3, 1.0], [5, 0, -10], None),
]
GLOBAL = [[0.1, 0.0, 0.05]]
EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"


def _problem(velocities: list[list[float]], max_speed: float = 0.3) -> Problem:
    return Problem(
        Robot.from_angles(BASE, PLAT),
        DesignPlane((0.1, 2.0), (0.1, 2.0)),
        tuple(Segment(a, b, euler_deg=e, speed=s) for a, b, e, s in SEGS),
        constraints=(LegVelocity(max=max_speed, velocities=velocities, along_path=True),),
    )


def _sampled(
    R1: np.ndarray, r1: np.ndarray, velocities: list[list[float]], samples: int
) -> np.ndarray:
    """Largest |leg speed| over legs and sampled poses, per design (N,)."""
    lam = np.linspace(0.0, 1.0, samples)[:, None]
    best = np.zeros(len(R1))
    for a, b, e, speed in SEGS:
        a, b = np.array(a, float), np.array(b, float)
        rot = Rotation.from_euler("xyz", e, degrees=True).as_matrix()
        vels = [np.array(V, float) for V in velocities]
        if speed is not None:
            vels.append(speed * (b - a) / np.linalg.norm(b - a))  # on this segment only
        C = a + lam * (b - a)  # (S, 3)
        for ab, pb in zip(BASE, PLAT, strict=True):
            u = np.array([np.cos(np.radians(ab)), np.sin(np.radians(ab)), 0.0])
            v = rot @ np.array([np.cos(np.radians(pb)), np.sin(np.radians(pb)), 0.0])
            AB = C[None] + r1[:, None, None] * v - R1[:, None, None] * u  # (N, S, 3)
            n = AB / np.linalg.norm(AB, axis=-1, keepdims=True)
            for V in vels:
                best = np.maximum(best, np.abs(n @ V).max(axis=1))
    return best


DESIGNS = [(1.0, 0.5), (1.6, 0.2), (0.4, 1.1), (1.9, 1.9), (0.15, 0.12)]


@pytest.mark.parametrize("velocities", [GLOBAL, []], ids=["global+path", "path only"])
def test_worst_case_honours_path_velocities(velocities: list[list[float]]) -> None:
    problem = _problem(velocities)
    c = problem.constraints[0]
    R1 = np.array([d[0] for d in DESIGNS])
    r1 = np.array([d[1] for d in DESIGNS])
    wc = WorstCase(c, problem)
    speeds = wc.values(np.repeat(R1[:, None], 6, axis=1), np.repeat(r1[:, None], 6, axis=1))
    ratios = wc.ratios(np.repeat(R1[:, None], 6, axis=1), np.repeat(r1[:, None], 6, axis=1))
    sampled = _sampled(R1, r1, velocities, 20001)
    for k, (a, b) in enumerate(DESIGNS):
        row = check(problem, a, b)["constraints"][0]
        assert ratios[k].max() == pytest.approx(row["max_ratio"], rel=1e-9)
        assert speeds[k].max() == pytest.approx(row["max_speed"], rel=1e-9)
        # Sampling is a lower bound, tight to the step squared.
        assert speeds[k].max() >= sampled[k] - 1e-12
        assert speeds[k].max() <= sampled[k] * (1 + 1e-6)
    # The plunge's path velocity is what binds somewhere: without it, far slower.
    assert np.any(sampled > 0.3)


def test_worst_case_path_only_without_moving_segment() -> None:
    """Only path velocities, every segment at rest: no leg moves (no crash)."""
    p = Problem(
        Robot.from_angles(BASE, PLAT),
        DesignPlane((0.1, 2.0), (0.1, 2.0)),
        (Segment([0, 0, 1.0], [0.1, 0, 1.0], speed=0.0),),  # at rest
        constraints=(LegVelocity(max=0.3, along_path=True),),
    )
    out = WorstCase(p.constraints[0], p).values(np.ones((3, 6)), np.full((3, 6), 0.5))
    assert out.shape == (3, 6) and not out.any()


@pytest.mark.slow
def test_tightest_with_path_velocities_not_beaten_by_a_grid() -> None:
    velocities = GLOBAL
    problem = _problem(velocities)
    answer = tightest(problem, 1)
    assert answer["confirmed"]
    bound = answer["bound"]
    design = answer["design"]
    row = check(problem, design["R1"], design["r1"])["constraints"][0]
    assert row["max_speed"] == pytest.approx(bound, rel=1e-9)
    # 61 x 61 designs, 1001 samples a segment: a few seconds (121 x 121 x 2001 took 90 s).
    n = 61
    gx, gy = np.meshgrid(np.linspace(0.1, 2.0, n), np.linspace(0.1, 2.0, n))
    brute = _sampled(gx.ravel(), gy.ravel(), velocities, 1001)
    # Sampling under-estimates each design's worst speed by O(step^2) only.
    assert brute.min() >= bound * (1 - 1e-5)
    # And tightest is not far worse than the grid's best either (grid step 0.032).
    assert bound <= brute.min() * (1 + 3e-2)
    # At the design, the plunge's sampled speed meets the bound, the global one alone is far below.
    s = _sampled(np.array([design["R1"]]), np.array([design["r1"]]), velocities, 20001)[0]
    assert s == pytest.approx(bound, rel=1e-5)


@pytest.mark.slow
def test_pocket_tightest_and_choose_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pocket = str(EXAMPLES / "pocket.toml")
    assert main(["tightest", pocket, "--constraint", "1"]) == 0
    out = capsys.readouterr().out
    assert "smallest maximum" in out and "not confirmed" not in out
    assert main(["choose", pocket, "-o", str(tmp_path / "ch"), "--nodes", "50"]) == 0
    best = json.loads((tmp_path / "ch" / "best.json").read_text())
    leg_velocity = [r for r in best["check"]["constraints"] if r["kind"] == "leg_velocity"][0]
    ratio = [v for k, v in best["features"].items() if k.startswith("ratio_1_")]
    assert ratio and ratio[0] == pytest.approx(leg_velocity["max_ratio"], rel=1e-9)
