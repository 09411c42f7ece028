"""The certified engine with path velocities (``along_path``) and trajectory orientation ranges.

The truth is dense sampling written here from the contract's formulas: a
``leg_velocity`` constraint with ``along_path`` applies its own velocities
at every pose and each segment's ``speed * (to - from) / |to - from|`` on
that segment only.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gough_design import DesignPlane, LegVelocity, Problem, Robot, Segment, load_problem
from gough_design.certify import pave, verify
from gough_design.cli import main

BASE = [-15, 15, 105, 135, 225, 255]
PLAT = [-45, 45, 75, 165, 195, 285]
ROBOT = Robot.from_angles(BASE, PLAT)
PLUNGE = 0.12  # the plunge's feed
BOUND = 0.1
SEGMENTS = (
    Segment([0.0, 0.0, 1.1], [0.0, 0.0, 1.0], speed=PLUNGE, name="plunge"),
    Segment([0.0, 0.0, 1.0], [0.3, 0.0, 1.0], speed=0.05),
    Segment([0.3, 0.0, 1.0], [0.3, 0.3, 1.0], speed=0.05),
)


def plunge_problem(velocities: list[list[float]] | None = None) -> Problem:
    return Problem(
        ROBOT,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        segments=SEGMENTS,
        constraints=(
            LegVelocity(BOUND, velocities or np.zeros((0, 3)), along_path=velocities is None),
        ),
    )


def sampled_speed(
    segments: tuple[Segment, ...],
    R1: float,
    r1: float,
    velocities: list[list[float]],
    *,
    along: bool,
    samples: int = 20001,
    euler_grid: np.ndarray | None = None,
) -> tuple[float, int]:
    """Largest |leg speed| by dense sampling, and the segment (from 1) where it is."""
    lam = np.linspace(0.0, 1.0, samples)[:, None]
    best, where = -1.0, 0
    for k, s in enumerate(segments, start=1):
        vels = [np.asarray(v, float) for v in velocities]
        d = s.end - s.start
        if along and s.speed and np.linalg.norm(d) > 0:
            vels.append(s.speed * d / np.linalg.norm(d))  # on this segment only
        if euler_grid is None:
            rots = Rotation.from_euler(s.euler_seq, s.euler_deg, degrees=True).as_matrix()[None]
        else:
            rots = Rotation.from_euler(s.euler_seq, euler_grid, degrees=True).as_matrix()
        C = s.start + lam * d
        for ab, pb in zip(BASE, PLAT, strict=True):
            u = np.array([math.cos(math.radians(ab)), math.sin(math.radians(ab)), 0.0])
            v = np.array([math.cos(math.radians(pb)), math.sin(math.radians(pb)), 0.0])
            for rot in rots:
                AB = C + r1 * (rot @ v) - R1 * u
                n = AB / np.linalg.norm(AB, axis=1, keepdims=True)
                for V in vels:
                    speed = float(np.max(np.abs(n @ V)))
                    if speed > best:
                        best, where = speed, k
    return best, where


@pytest.mark.parametrize(
    "design", [(1.0, 0.5), (1.6, 0.2), (0.4, 1.1), (1.9, 1.9), (0.1, 0.1), (1.2, 0.9)]
)
def test_verify_path_velocity_against_sampling(design: tuple[float, float]) -> None:
    problem = plunge_problem()
    answer = verify(problem, *design)
    q = answer["constraints"][0]["max_speed"]
    truth, seg = sampled_speed(SEGMENTS, *design, [], along=True)
    # The sampled maximum is a lower bound of the true one, within 1e-6 of it here.
    assert q["lower"] <= truth + 1e-6 * truth and truth <= q["upper"] + 1e-12
    assert q["upper"] - q["lower"] <= 1e-6 * q["upper"]
    if abs(truth - BOUND) > 1e-4:
        assert answer["verdict"] == ("feasible" if truth <= BOUND else "infeasible")
    assert q["witness"]["velocity"] == "path"
    assert q["witness"]["pose"]["segment"] == seg
    if seg == 1:
        assert q["witness"]["pose"]["name"] == "plunge"


def test_plunge_feed_is_not_applied_elsewhere() -> None:
    """At a design the plunge passes on its own segment but would fail on the others."""
    along = plunge_problem()
    everywhere = plunge_problem([[0.0, 0.0, -PLUNGE], [0.05, 0.0, 0.0], [0.0, 0.05, 0.0]])
    found = None
    for R1 in np.linspace(0.1, 1.9, 19):
        for r1 in np.linspace(0.1, 1.9, 19):
            on_plunge = sampled_speed(SEGMENTS[:1], R1, r1, [], along=True, samples=2001)[0]
            elsewhere = sampled_speed(
                SEGMENTS[1:], R1, r1, [[0.0, 0.0, -PLUNGE]], along=False, samples=2001
            )[0]
            rest = sampled_speed(SEGMENTS[1:], R1, r1, [], along=True, samples=2001)[0]
            if on_plunge < 0.95 * BOUND and rest < 0.95 * BOUND and elsewhere > 1.05 * BOUND:
                found = (float(R1), float(r1))
                break
        if found:
            break
    assert found is not None
    assert verify(along, *found)["verdict"] == "feasible"
    assert verify(everywhere, *found)["verdict"] == "infeasible"


@pytest.mark.slow
def test_pave_inner_centres_feasible_by_sampling() -> None:
    problem = plunge_problem()
    paving = pave(problem, 2.0 / 16)
    inner = [b for b, cls in paving[None] if cls == "inner"]
    outer = [b for b, cls in paving[None] if cls == "outer"]
    assert inner and outer
    for x0, y0, x1, y1 in inner:
        R1, r1 = (x0 + x1) / 2, (y0 + y1) / 2
        assert sampled_speed(SEGMENTS, R1, r1, [], along=True, samples=2001)[0] <= BOUND * (
            1 + 1e-9
        )
    for x0, y0, x1, y1 in outer:
        R1, r1 = (x0 + x1) / 2, (y0 + y1) / 2
        assert sampled_speed(SEGMENTS, R1, r1, [], along=True, samples=2001)[0] > BOUND * (1 - 1e-9)


def test_pave_skips_slow_path_velocities() -> None:
    """Feeds at most the bound never bind on a Gough leg: the paving is the whole plane."""
    slow = tuple(Segment(s.start, s.end, speed=0.1) for s in SEGMENTS)
    problem = Problem(
        ROBOT,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        segments=slow,
        constraints=(LegVelocity(BOUND, along_path=True),),
    )
    paving = pave(problem, 0.5)
    assert paving.area(None, "inner") == pytest.approx(4.0)
    answer = verify(problem, 1.0, 0.5)
    assert answer["verdict"] == "feasible"  # a bound met with equality where a leg is along


def test_sliding_path_velocity_against_sampling() -> None:
    """A rail's speed for the path velocity, on its segment only."""
    robot = Robot(
        np.array([[1.0, 0.0, 0.0]]),
        np.array([[1.0, 0.0, 0.0]]),
        kind="sliding",
        leg_length=np.array([1.2]),
        rail_dirs=np.array([[0.0, 0.0, 1.0]]),
    )
    segs = (
        Segment([0.0, 0.0, 1.0], [0.2, 0.1, 1.1], speed=0.3),
        Segment([0.2, 0.1, 1.1], [0.2, 0.1, 1.0], speed=0.1),
    )
    problem = Problem(
        robot,
        DesignPlane((0.5, 1.5), (0.0, 1.0)),
        segments=segs,
        constraints=(LegVelocity(0.5, along_path=True),),
    )
    R1, r1 = 1.0, 0.4
    lam = np.linspace(0, 1, 200001)[:, None]
    truth = 0.0
    e, L = np.array([0.0, 0.0, 1.0]), 1.2
    for s in segs:
        d = s.end - s.start
        V = s.speed * d / np.linalg.norm(d)
        D = s.start + lam * d + r1 * np.array([1.0, 0, 0]) - R1 * np.array([1.0, 0, 0])
        eD = D @ e
        disc = eD**2 - np.einsum("ij,ij->i", D, D) + L**2
        sr = eD - np.sqrt(disc)  # "low" branch
        AB = D - sr[:, None] * e
        truth = max(truth, float(np.max(np.abs(AB @ V / (AB @ e)))))
    q = verify(problem, R1, r1)["constraints"][0]["max_speed"]
    assert q["lower"] <= truth * (1 + 1e-6) and truth <= q["upper"] + 1e-12
    assert q["witness"]["velocity"] == "path"


# --- a trajectory with an orientation range ------------------------------------------

HEAD = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]

[[trajectory]]
file = "path.csv"
euler_range_deg = [[-3, 3], [-3, 3], [0, 10]]

[[constraint]]
kind = "leg_velocity"
max = 0.1
along_path = true
velocities = [[0.03, 0.0, 0.0]]
"""

CSV = """x,y,z,speed
0,0,1.1,0.1
0,0,1.0,0.12
0.3,0,1.0,0.05
0.3,0.3,1.0,0.05
"""


def _trajectory(tmp_path: Path) -> Path:
    (tmp_path / "path.csv").write_text(CSV)
    p = tmp_path / "problem.toml"
    p.write_text(HEAD)
    return p


def test_trajectory_orientation_range_reaches_every_move(tmp_path: Path) -> None:
    problem = load_problem(_trajectory(tmp_path))
    assert len(problem.segments) == 3
    for s in problem.segments:
        assert s.euler_range_deg is not None
        assert s.euler_range_deg.tolist() == [[-3, 3], [-3, 3], [0, 10]]


@pytest.mark.parametrize("design", [(1.0, 0.5), (1.6, 0.3), (0.3, 1.5)])
def test_trajectory_orientation_range_through_verify(
    tmp_path: Path, design: tuple[float, float]
) -> None:
    problem = load_problem(_trajectory(tmp_path))
    q = verify(problem, *design)["constraints"][0]["max_speed"]
    grid = np.stack(
        np.meshgrid(
            np.linspace(-3, 3, 7), np.linspace(-3, 3, 7), np.linspace(0, 10, 11), indexing="ij"
        ),
        -1,
    ).reshape(-1, 3)
    truth = sampled_speed(
        problem.segments, *design, [[0.03, 0.0, 0.0]], along=True, samples=401, euler_grid=grid
    )[0]
    # The sampled value is reached (below the enclosure's top); the witness's orientation
    # is in the range.
    assert truth <= q["upper"] + 1e-12
    assert q["lower"] >= truth - 2e-3 * truth  # sampling to a fraction of a degree
    w = q["witness"]
    assert all(
        lo <= a <= hi
        for a, (lo, hi) in zip(w["euler_deg"], [[-3, 3], [-3, 3], [0, 10]], strict=True)
    )
    assert w["pose"]["name"].startswith("path.csv:")


def test_trajectory_orientation_range_refused_by_exact_engine(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    path = _trajectory(tmp_path)
    for args in (
        ["region", str(path), "-o", str(tmp_path / "r.json")],
        ["check", str(path), "--R1", "1", "--r1", "0.5"],
    ):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "euler_range_deg" in err and "verify" in err
    assert not (tmp_path / "r.json").exists()
    assert main(["verify", str(path), "--R1", "1", "--r1", "0.5"]) == 0


def test_trajectory_orientation_range_with_a_tool_offset_is_bad_input(tmp_path: Path) -> None:
    """C would move with the orientation: refused, naming the key."""
    from gough_design import ProblemError

    path = _trajectory(tmp_path)
    path.write_text(
        HEAD.replace('file = "path.csv"', 'file = "path.csv"\ntool_offset = [0, 0, -0.1]')
    )
    with pytest.raises(ProblemError, match=r"trajectory\[1\]\.euler_range_deg"):
        load_problem(path)
    assert main(["verify", str(path), "--R1", "1", "--r1", "0.5"]) == 2
