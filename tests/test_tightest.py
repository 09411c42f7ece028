"""tightest against a brute-force scan written here from the contract's formulas."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gough_design import (
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Planes,
    Problem,
    Robot,
    Segment,
    check,
    demo_problem,
)
from gough_design.cli import main
from gough_design.testing.problems import robot_head
from gough_design.tightest import tightest


def _small() -> Problem:
    return Problem(
        Robot.from_angles([0, 120, 240], [60, 180, 300]),
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        (Segment([-0.2, 0.0, 1.0], [0.3, 0.1, 1.2]),),
        constraints=(
            LegVelocity(max=0.5, velocities=[[0.0, 0.0, 0.4], [0.3, 0.0, 0.0]]),
            LegLength(max=2.2),
        ),
    )


def _brute(problem: Problem, n: int = 161, samples: int = 401) -> tuple[Array, Array, Array]:
    """Worst speed and largest length per design on a dense grid, by dense lambda sampling."""
    seg = problem.segments[0]
    lam = np.linspace(0, 1, samples)
    P = seg.start + lam[:, None] * (seg.end - seg.start)  # (S, 3); no rotation here
    R1, r1 = np.meshgrid(np.linspace(0, 2, n), np.linspace(0, 2, n))
    R1, r1 = R1.ravel(), r1.ravel()
    speed = np.zeros(R1.size)
    longest = np.zeros(R1.size)
    V = np.array([[0.0, 0.0, 0.4], [0.3, 0.0, 0.0]])
    for u, v in zip(problem.robot.base_dirs, problem.robot.platform_dirs, strict=True):
        AB = P[None] + r1[:, None, None] * v - R1[:, None, None] * u  # (N, S, 3)
        L = np.linalg.norm(AB, axis=-1)
        n_ = AB / L[..., None]
        speed = np.maximum(speed, np.abs(n_ @ V.T).max(axis=(1, 2)))
        longest = np.maximum(longest, L.max(axis=1))
    return R1, r1, speed, longest


Array = np.ndarray


@pytest.mark.slow
def test_tightest_speed_matches_a_brute_force_scan() -> None:
    p = _small()
    answer = tightest(p, 1)
    R1, r1, speed, longest = _brute(p)
    allowed = longest <= 2.2
    brute = speed[allowed].min()
    # No grid design does better than the certified bound ...
    assert brute >= answer["bound"] * (1 - 1e-6)
    # ... and the grid comes close to it (grid step 0.0125).
    assert answer["bound"] <= brute
    assert brute - answer["bound"] < 2e-3
    assert answer["confirmed"]
    d = answer["design"]
    tightened = dataclasses.replace(
        p,
        constraints=(dataclasses.replace(p.constraints[0], max=answer["bound"]), p.constraints[1]),
    )
    assert check(tightened, d["R1"], d["r1"])["feasible"]


@pytest.mark.slow
def test_tightest_length_max_and_min() -> None:
    p = _small()
    R1, r1, speed, longest = _brute(p)
    answer = tightest(p, 2)
    # Three legs: R1 = r1 = 0 makes every leg the same line (J of rank 1), a singular
    # robot, and the designs within 1e-3 of the diagonal of it are left out.
    margin = 1e-3 * p.plane.diagonal
    allowed = (speed <= 0.5) & ~((R1 < margin) & (r1 < margin))
    assert longest[allowed].min() >= answer["bound"] * (1 - 1e-6)
    assert longest[allowed].min() - answer["bound"] < 2e-2
    p2 = dataclasses.replace(p, constraints=(p.constraints[0], LegLength(min=0.1)))
    answer = tightest(p2, 2, "min")
    assert answer["which"] == "min"
    # The largest minimum length: brute force by sampling.
    seg = p.segments[0]
    lam = np.linspace(0, 1, 401)
    P = seg.start + lam[:, None] * (seg.end - seg.start)
    shortest = np.full(R1.size, np.inf)
    for u, v in zip(p.robot.base_dirs, p.robot.platform_dirs, strict=True):
        AB = P[None] + r1[:, None, None] * v - R1[:, None, None] * u
        shortest = np.minimum(shortest, np.linalg.norm(AB, axis=-1).min(axis=1))
    best = shortest[speed <= 0.5].max()
    assert best <= answer["bound"] * (1 + 1e-6) + 1e-9
    assert answer["bound"] - best < 2e-2


@pytest.mark.slow
def test_tightest_joint_angle_per_leg_planes() -> None:
    p = dataclasses.replace(
        _small(),
        robot=Robot.from_angles([0, 120, 240], [60, 180, 300], Planes.PER_LEG),
        constraints=(JointAngle("base", [0, 0, 1], 80.0),),
    )
    answer = tightest(p, 1)
    assert [d["leg"] for d in answer["design"]] == [1, 2, 3]
    # Brute force per leg: the angle to z at a dense grid, sampled along the segment.
    R1, r1, _, _ = _brute(p, n=121, samples=201)
    seg = p.segments[0]
    P = seg.start + np.linspace(0, 1, 201)[:, None] * (seg.end - seg.start)
    per_leg = []
    for u, v in zip(p.robot.base_dirs, p.robot.platform_dirs, strict=True):
        AB = P[None] + r1[:, None, None] * v - R1[:, None, None] * u
        cos = AB[..., 2] / np.linalg.norm(AB, axis=-1)
        per_leg.append(np.degrees(np.arccos(cos.min(axis=1))).min())
    assert max(per_leg) >= answer["bound"] * (1 - 1e-6)
    assert max(per_leg) - answer["bound"] < 0.5


def test_tightest_demo_and_cli(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    from gough_design.demo import DEMO_TOML

    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    import json

    answer = json.loads(capsys.readouterr().out)
    assert set(answer) >= {"constraint", "kind", "bound", "design"}
    assert answer["constraint"] == 1 and answer["kind"] == "leg_velocity"
    assert set(answer["design"]) == {"R1", "r1"}
    direct = tightest(demo_problem(), 1)
    assert answer["bound"] == pytest.approx(direct["bound"], rel=1e-12)
    assert main(["tightest", str(path), "--constraint", "3"]) == 2
    assert "--constraint" in capsys.readouterr().err
    assert main(["tightest", str(path), "--constraint", "1", "--bound", "min"]) == 2


def test_others_empty_is_an_answer_not_an_error() -> None:
    """No design whatever the bound: bound and design None, a reason.

    Legs of at most 0.01 cannot reach a workspace at height 1 (the truth, by hand).
    """
    p = dataclasses.replace(_small(), constraints=(_small().constraints[0], LegLength(max=0.01)))
    answer = tightest(p, 1)
    assert answer["bound"] is None and answer["design"] is None
    assert (
        answer["reason"] is not None and "no design meets the other constraints" in answer["reason"]
    )
    assert answer["confirmed"]


def test_per_leg_planes_without_room_answer_no_design_naming_the_leg() -> None:
    """Legs of at most 0.01 reach no pose at height about 1: leg 1's plane already has no
    design, found before any plane is searched."""
    small = _small()
    robot = dataclasses.replace(small.robot, planes=Planes.PER_LEG)
    p = dataclasses.replace(
        small, robot=robot, constraints=(small.constraints[0], LegLength(max=0.01))
    )
    answer = tightest(p, 1)
    assert answer["bound"] is None and answer["design"] is None
    assert "for leg 1" in (answer["reason"] or "")


@pytest.mark.slow
def test_tightest_on_a_long_workspace_matches_the_short_one() -> None:
    """The confirming regions go through correct_region's path (working set of pieces).

    The segment cut into 50 pieces is the same workspace: the same bound.
    """
    p = _small()
    seg = p.segments[0]
    t = np.linspace(0.0, 1.0, 51)
    pieces = tuple(
        Segment(seg.start + a * (seg.end - seg.start), seg.start + b * (seg.end - seg.start))
        for a, b in zip(t[:-1], t[1:], strict=True)
    )
    long = dataclasses.replace(p, segments=pieces)
    short, answer = tightest(p, 1), tightest(long, 1)
    assert answer["confirmed"]
    assert abs(answer["bound"] - short["bound"]) <= 1e-6 * short["bound"]


SIX = Robot.from_angles([-15, 15, 105, 135, 225, 255], [-45, 45, 75, 165, 195, 285])


def _six_on_the_axes(R1=(0.0, 1.5), r1=(0.0, 1.2)) -> Problem:
    """The leg-length maximum is smallest at R1 = r1 = 0 (all joints at one point, a
    singular robot)."""
    return Problem(
        SIX,
        DesignPlane(R1, r1),
        (
            Segment([-0.2, 0.1, 1.0], [0.3, -0.1, 1.1]),
            Segment([0.3, -0.1, 1.1], [0.1, 0.2, 1.0], euler_deg=[5, -3, 10]),
        ),
        constraints=(LegLength(max=5.0),),
    )


def _rank_ratio(problem: Problem, R1: float, r1: float, samples: int = 41) -> float:
    """The smallest sigma_6 / sigma_1 of J = rows (n_i, CB_i x n_i) along the segments,
    by numpy SVD, from the contract's inverse kinematics."""
    robot = problem.robot
    worst = np.inf
    for s in problem.segments:
        for t in np.linspace(0, 1, samples):
            P = s.start + t * (s.end - s.start)
            CB = (s.rotation @ (r1 * robot.platform_dirs).T).T
            AB = P + CB - R1 * robot.base_dirs
            n = AB / np.linalg.norm(AB, axis=1, keepdims=True)
            S = np.linalg.svd(np.hstack([n, np.cross(CB, n)]), compute_uv=False)
            worst = min(worst, S[5] / S[0])
    return worst


def test_tightest_never_proposes_a_singular_robot() -> None:
    p = _six_on_the_axes()
    assert _rank_ratio(p, 0.0, 0.0) < 1e-12  # the old answer: singular
    answer = tightest(p, 1)
    d = answer["design"]
    assert _rank_ratio(p, d["R1"], d["r1"]) > 1e-8
    margin = 1e-3 * p.plane.diagonal
    assert d["R1"] >= margin * (1 - 1e-9) and d["r1"] >= margin * (1 - 1e-9)
    # The bound: the smallest largest leg length over the designs keeping the margin, by a
    # grid over them (the largest length on a segment is at an end).
    R1, r1 = np.meshgrid(np.linspace(margin, 0.05, 201), np.linspace(margin, 0.05, 201))
    longest = np.zeros(R1.size)
    for s in p.segments:
        for P in (s.start, s.end):
            for u, v in zip(SIX.base_dirs, SIX.platform_dirs, strict=True):
                AB = P + r1.ravel()[:, None] * (s.rotation @ v) - R1.ravel()[:, None] * u
                longest = np.maximum(longest, np.linalg.norm(AB, axis=1))
    assert answer["bound"] <= longest.min() * (1 + 1e-7)
    assert answer["bound"] >= longest.min() - 1e-5
    assert answer["confirmed"]


@pytest.mark.slow
def test_tightest_says_so_when_every_design_is_singular(
    capsys: pytest.CaptureFixture[str], tmp_path
) -> None:
    p = _six_on_the_axes(R1=(0.0, 0.001))  # every design within 1e-3 of the diagonal of R1 = 0
    answer = tightest(p, 1)
    assert answer["bound"] is None and answer["design"] is None and "singular" in answer["reason"]
    path = tmp_path / "thin.toml"
    path.write_text(
        """
[robot]
base_angles_deg = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.0, 0.001]
r1 = [0.0, 1.2]
[[segment]]
from = [-0.2, 0.1, 1.0]
to = [0.3, -0.1, 1.1]
[[constraint]]
kind = "leg_length"
max = 5.0
"""
    )
    import json

    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bound"] is None and out["design"] is None and out["reason"]
    assert main(["tightest", str(path), "--constraint", "1"]) == 0
    assert "no design" in capsys.readouterr().out
    assert main(["choose", str(path), "-o", str(tmp_path / "c")]) == 0
    said = capsys.readouterr()
    assert json.loads(said.out)["design"] is None and "singular" in said.err
    assert not (tmp_path / "c" / "best.json").exists()


PARALLEL = (
    robot_head((-15, 15, 105, 135, 225, 255))
    + """
[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]
"""
)


@pytest.mark.parametrize(
    "table",
    [
        '[[constraint]]\nkind = "leg_velocity"\nmax = 0.32\n'
        "velocities = [[0.0, 0.0, 0.4], [0.3, 0.2, 0.0]]\n",
        pytest.param(
            '[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = 0.5\n',
            marks=pytest.mark.slow,
        ),
    ],
)
@pytest.mark.slow
def test_tightest_proposes_nothing_where_every_design_is_singular(
    table: str, capsys: pytest.CaptureFixture[str], tmp_path
) -> None:
    # Joints at the same angles on both circles and no rotation: at every design and pose
    # each leg's line lies in the plane through the z axis at its angle, so the six lines
    # meet the axis and J has rank < 6.  Checked here on random designs and poses.
    import json
    import tomllib

    from gough_design.load import parse_problem

    p = parse_problem(tomllib.loads(PARALLEL + table))
    rng = np.random.default_rng(3)
    seg = p.segments[0]
    for R1, r1, lam in rng.uniform([0.05, 0.05, 0], [2, 2, 1], (20, 3)):
        C = seg.start + lam * (seg.end - seg.start)
        AB = C + r1 * p.robot.platform_dirs - R1 * p.robot.base_dirs
        n = AB / np.linalg.norm(AB, axis=1)[:, None]
        J = np.hstack([n, np.cross(r1 * p.robot.platform_dirs, n)])
        sv = np.linalg.svd(J, compute_uv=False)
        assert sv[-1] < 1e-12 * sv[0]
    answer = tightest(p, 1)
    assert answer["bound"] is None and answer["design"] is None
    assert "singular" in answer["reason"] and "slivers" not in answer["reason"]
    path = tmp_path / "parallel.toml"
    path.write_text(PARALLEL + table)
    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["design"] is None and "singular" in out["reason"]


@pytest.mark.slow
def test_tightest_warns_of_a_nearly_singular_design(
    capsys: pytest.CaptureFixture[str], tmp_path
) -> None:
    # The smallest leg speed of this task is met with every joint near one point (the
    # reviewer's case: R1 = 0.0029, r1 = 0.0028, regular but with legs 1e-18 apart): the
    # design is proposed, with a warning; its condition number computed here.
    from scipy.spatial.transform import Rotation

    text = (
        robot_head()
        + """
[[box]]
min = [0.3, -0.5, 0.3]
max = [0.7, -0.3, 0.5]
euler_deg = [40, 0, 0]
[[constraint]]
kind = "leg_velocity"
max = 0.5
velocities = [[0.0, 0.0, 0.4], [0.3, 0.2, 0.0]]
"""
    )
    path = tmp_path / "near.toml"
    path.write_text(text)
    import json

    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    said = capsys.readouterr()
    d = json.loads(said.out)["design"]
    assert "nearly singular" in said.err
    import tomllib

    from gough_design.load import parse_problem

    p = parse_problem(tomllib.loads(text))
    rot = Rotation.from_euler("xyz", [40, 0, 0], degrees=True).as_matrix()
    worst = 0.0
    for C in np.stack(
        np.meshgrid(
            *[np.linspace(a, b, 5) for a, b in zip([0.3, -0.5, 0.3], [0.7, -0.3, 0.5], strict=True)]
        ),
        -1,
    ).reshape(-1, 3):
        CB = d["r1"] * p.robot.platform_dirs @ rot.T
        AB = C + CB - d["R1"] * p.robot.base_dirs
        n = AB / np.linalg.norm(AB, axis=1)[:, None]
        worst = max(worst, np.linalg.cond(np.hstack([n, np.cross(CB, n) / d["r1"]])))
    assert worst >= 1e3
    # A regular design of the demo gets no such warning.
    demo = tmp_path / "demo.toml"
    from gough_design.demo import DEMO_TOML

    demo.write_text(DEMO_TOML)
    assert main(["tightest", str(demo), "--constraint", "1"]) == 0
    assert "nearly singular" not in capsys.readouterr().err
