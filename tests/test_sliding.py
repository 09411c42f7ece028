"""Sliding robots (seed section 5): legs of fixed length, base joints on rails.

The truths are computed here, by dense sampling with the formulas of the
issue: ``D = OB_i - R1 u_i``, ``s = e.D -+ sqrt((e.D)^2 - |D|^2 + L^2)``,
``s_dot = A_iB_i . V' / (e . A_iB_i)`` with ``V'`` the velocity of B_i.

The seed claims (section 5) that on a segment the rail speed is extremal at
an end.  It is not: :func:`test_seed_claim_is_false` shows a segment whose
largest ``|s_dot|`` is five times the larger of its two ends.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gough_design import Box, DesignPlane, LegVelocity, Problem, Robot, Segment, load_problem
from gough_design.certify import pave, verify
from gough_design.constraints import RailStroke

EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "sliding.toml"


def _rail(D: np.ndarray, e: np.ndarray, L: float, branch: str) -> tuple[np.ndarray, ...]:
    """(disc, s, AB) at leg vectors D (..., 3)."""
    eD = D @ e
    disc = eD**2 - np.einsum("...i,...i->...", D, D) + L**2
    root = np.sqrt(np.maximum(disc, 0.0))
    s = eD - root if branch == "low" else eD + root
    return disc, s, D - s[..., None] * e


def _sample(problem: Problem, R1: float, r1: float, n: int = 7) -> dict[str, float]:
    """Extremes over a grid of poses of every piece (segments and boxes)."""
    robot = problem.robot
    g = np.linspace(0, 1, n)
    pieces = []
    for seg in problem.segments:
        if seg.euler_range_deg is None:
            rots = seg.rotation[None]
        else:
            rng = seg.euler_range_deg
            axes = [rng[i, 0] + g * (rng[i, 1] - rng[i, 0]) for i in range(3)]
            ang = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
            rots = Rotation.from_euler(seg.euler_seq, ang, degrees=True).as_matrix()
        pieces.append(
            (seg.start + np.linspace(0, 1, 6 * n + 1)[:, None] * (seg.end - seg.start), rots)
        )
    for box in problem.boxes:
        axes = [np.linspace(box.lo[i], box.hi[i], n + 2) for i in range(3)]
        pieces.append(
            (np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3), box.rotation[None])
        )
    out = {"disc": np.inf, "s_min": np.inf, "s_max": -np.inf, "speed": 0.0}
    speed = problem.constraints[0]
    assert isinstance(speed, LegVelocity)
    for P, rots in pieces:
        for i in range(robot.legs):
            CB = r1 * np.einsum("aij,j->ai", rots, robot.platform_dirs[i])
            D = P[:, None, :] + CB[None] - R1 * robot.base_dirs[i]
            disc, s, AB = _rail(D, robot.rail_dirs[i], robot.leg_length[i], robot.rail_branch.value)
            out["disc"] = min(out["disc"], float(disc.min()))
            out["s_min"] = min(out["s_min"], float(s.min()))
            out["s_max"] = max(out["s_max"], float(s.max()))
            den = AB @ robot.rail_dirs[i]
            for V in speed.velocities:
                out["speed"] = max(out["speed"], float(np.abs(AB @ V / den).max()))
            for tw in speed.twists:
                Vp = tw[:3] + np.cross(np.radians(tw[3:]), CB)
                out["speed"] = max(
                    out["speed"], float(np.abs(np.einsum("lai,ai->la", AB, Vp) / den).max())
                )
    return out


# --- the seed's claim ---------------------------------------------------------------------

# One leg (L = 1) on the rail e ~ (-2, -1, -1) through A0 = R1 u = (0.1, 0, 0);
# r1 = 0, so B = C, which moves from (-0.3, 0.4, 0.6) to (0.1, -0.1, 1.0); V = (-1, -2, -2).
CLAIM_ROBOT = Robot(
    np.array([[1.0, 0.0, 0.0]]),
    np.array([[1.0, 0.0, 0.0]]),
    kind="sliding",
    leg_length=np.array([1.0]),
    rail_dirs=np.array([[-2.0, -1.0, -1.0]]),
)
CLAIM_SEGMENT = Segment([-0.3, 0.4, 0.6], [0.1, -0.1, 1.0])
CLAIM_V = np.array([-1.0, -2.0, -2.0])


def test_seed_claim_is_false() -> None:
    """The largest |s_dot| on the segment is inside it, 5x the larger end's."""
    e = CLAIM_ROBOT.rail_dirs[0]
    lam = np.linspace(0.0, 1.0, 100001)
    D = CLAIM_SEGMENT.point(lam) - 0.1 * CLAIM_ROBOT.base_dirs[0]
    disc, _, AB = _rail(D, e, 1.0, "low")
    assert disc.min() > 0.1  # reachable all along, far from the singularity
    speed = np.abs(AB @ CLAIM_V / (AB @ e))
    k = int(np.argmax(speed))
    assert 0.55 < lam[k] < 0.65
    ends = max(speed[0], speed[-1])
    assert ends < 0.1 and speed[k] > 0.5 > 5 * ends
    # The certified engine does not trust the claim: it finds the interior maximum,
    # and a bound between the ends' value and the true maximum is violated.
    problem = Problem(
        CLAIM_ROBOT,
        DesignPlane((0.0, 0.2), (-0.1, 0.1)),
        segments=(CLAIM_SEGMENT,),
        constraints=(LegVelocity(0.3, velocities=[CLAIM_V]),),
    )
    answer = verify(problem, 0.1, 0.0)
    q = answer["constraints"][0]["max_speed"]
    # (the grid misses the top by ~1e-11)
    assert q["lower"] <= speed[k] + 1e-9 and speed.max() <= q["upper"] + 1e-12
    assert abs(q["witness"]["pose"]["lambda"] - lam[k]) < 1e-3
    assert answer["verdict"] == "infeasible"


# --- enclosures against sampling -----------------------------------------------------------


@pytest.mark.parametrize("branch", ["low", "high"])
@pytest.mark.parametrize("design", [(1.0, 0.5), (0.8, 0.9)])
def test_against_sampling(branch: str, design: tuple[float, float]) -> None:
    base = load_problem(EXAMPLE)
    robot = Robot(
        base.robot.base_dirs,
        base.robot.platform_dirs,
        kind="sliding",
        leg_length=base.robot.leg_length,
        rail_dirs=base.robot.rail_dirs,
        rail_branch=branch,
    )
    problem = Problem(robot, base.plane, base.segments, base.boxes, base.constraints)
    answer = verify(problem, *design)
    truth = _sample(problem, *design)
    reach = answer["reachability"]
    assert reach["verdict"] == "feasible"
    assert reach["lower"] <= truth["disc"] + 1e-12  # the grid's minimum is above the true one
    speed, stroke = answer["constraints"]
    q = speed["max_speed"]
    assert truth["speed"] <= q["upper"] + 1e-12 and q["converged"]
    assert q["upper"] - q["lower"] <= 1e-6 * q["upper"]
    assert truth["s_min"] >= stroke["min_s"]["lower"] - 1e-12
    assert truth["s_max"] <= stroke["max_s"]["upper"] + 1e-12
    assert stroke["min_s"]["converged"] and stroke["max_s"]["converged"]


def test_unreachable_design() -> None:
    """A pose out of reach (negative discriminant) makes the design infeasible."""
    problem = load_problem(EXAMPLE)
    answer = verify(problem, 1.9, 0.1)
    assert answer["verdict"] == "infeasible"
    assert answer["reachability"]["verdict"] == "infeasible"
    assert answer["reachability"]["upper"] < 0
    for rec in answer["constraints"]:
        assert rec["verdict"] == "infeasible" and rec["ok"] is False
    w = answer["reachability"]["witness"]
    # The witness pose really is out of reach.
    seg = problem.segments[w["pose"]["segment"] - 1] if "segment" in w["pose"] else None
    P = seg.point(w["pose"]["lambda"]) if seg is not None else np.array(w["pose"]["point"])
    rot = Rotation.from_euler(w["euler_seq"], w["euler_deg"], degrees=True).as_matrix()
    leg = w["leg"] - 1
    D = P + 0.1 * rot @ problem.robot.platform_dirs[leg] - 1.9 * problem.robot.base_dirs[leg]
    disc, _, _ = _rail(D, problem.robot.rail_dirs[leg], 1.2, "low")
    assert disc < 0


@pytest.mark.slow
def test_pave_agrees_with_verify_and_sampling() -> None:
    problem = load_problem(EXAMPLE)
    paving = pave(problem, 1.5 / 16)
    rng = np.random.default_rng(5)
    seen = {"inner": 0, "outer": 0}
    speed, stroke = problem.constraints
    assert isinstance(stroke, RailStroke)
    for (x0, y0, x1, y1), cls in paving[None]:
        if cls == "boundary" or seen[cls] >= 3:
            continue
        R1, r1 = rng.uniform(x0, x1), rng.uniform(y0, y1)
        answer = verify(problem, R1, r1, eps=1e-4)
        assert answer["verdict"] == ("feasible" if cls == "inner" else "infeasible")
        if cls == "inner":
            truth = _sample(problem, R1, r1, n=4)
            assert truth["disc"] > 0 and truth["speed"] <= float(speed.max[0])
            assert stroke.min <= truth["s_min"] and truth["s_max"] <= stroke.max
        seen[cls] += 1
    assert seen["inner"] and seen["outer"]


# --- a rail's speed is not bounded by |V| ---------------------------------------------------

# One leg, u = v = (1, 0, 0), no rotation, C = (0, 0, 1), rail e = (0, 0, 1), "low" branch:
# D = (r1 - R1, 0, 1), disc = 1 - d^2 with d = r1 - R1, AB = (d, 0, sqrt(1 - d^2)), and
# for V = (0.4, 0, 0) the rail speed is s_dot = 0.4 d / sqrt(1 - d^2), above |V| for
# |d| > 1/sqrt(2).  |s_dot| <= 0.5 exactly where |d| <= 0.5 / sqrt(0.41).
ONE_RAIL = Problem(
    Robot(
        np.array([[1.0, 0.0, 0.0]]),
        np.array([[1.0, 0.0, 0.0]]),
        kind="sliding",
        leg_length=np.array([1.0]),
        rail_dirs=np.array([[0.0, 0.0, 1.0]]),
        rail_branch="low",
    ),
    DesignPlane((0.0, 1.5), (0.0, 0.5)),
    segments=(Segment([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]),),
    constraints=(LegVelocity(0.5, velocities=[[0.4, 0.0, 0.0]]),),
)
ONE_RAIL_DMAX = 0.5 / np.sqrt(0.41)


def test_rail_speed_above_the_velocity() -> None:
    """Inner boxes hold only designs with |s_dot| <= 0.5; outer ones only designs without."""
    d = 0.1 - 0.9
    assert abs(0.4 * d / np.sqrt(1 - d * d)) == pytest.approx(0.5333333333333)
    paving = pave(ONE_RAIL, 0.05)
    inner = [b for b, c in paving[None] if c == "inner"]
    outer = [b for b, c in paving[None] if c == "outer"]
    assert inner and outer
    for x0, y0, x1, y1 in inner:
        # |d| is largest at a corner: R1 high, r1 low (or the reverse)
        assert max(x1 - y0, y1 - x0) <= ONE_RAIL_DMAX, (x0, y0, x1, y1)
    for x0, y0, x1, y1 in outer:
        assert max(x0 - y1, y0 - x1) > ONE_RAIL_DMAX, (x0, y0, x1, y1)  # one sign of d
    # The correct area, by the closed form: the rectangle less R1 > r1 + dmax.
    area = 0.75 - (0.5 * (1.5 - ONE_RAIL_DMAX) - 0.125)
    got = paving.area(None, "inner")
    assert got <= area <= got + paving.area(None, "boundary")


def test_velocity_along_the_rail() -> None:
    """V = c e moves the base joint at c at every pose: bound c is met with equality."""
    robot = Robot(
        np.array([[1.0, 0.0, 0.0]]),
        np.array([[1.0, 0.0, 0.0]]),
        kind="sliding",
        leg_length=np.array([1.0]),
        rail_dirs=np.array([[0.0, 1.0, 2.0]]),
        rail_branch="low",
    )
    e = robot.rail_dirs[0]
    problem = Problem(
        robot,
        DesignPlane((0.0, 0.5), (0.0, 0.5)),
        segments=(Segment([0.0, 0.0, 1.0], [0.1, 0.0, 1.0]),),
        constraints=(LegVelocity(0.5, velocities=[0.5 * e]),),
    )
    # Every design reaches every pose: D = (d, 0, 1), |e x D|^2 = d^2 + 1/5 < 0.6.
    R1, r1, lam = np.meshgrid(*[np.linspace(0, 0.5, 21)] * 2, np.linspace(0, 1, 5))
    D = np.stack([0.1 * lam + r1 - R1, 0 * R1, 1 + 0 * R1], -1)
    assert np.all(1 - np.sum(np.cross(e, D) ** 2, -1) > 0.4)
    assert pave(problem, 0.25).area(None, "inner") == 0.25


def test_verify_velocity_along_the_rail() -> None:
    """s_dot = c at every pose for V = c e: a bound equal to |c| is met, feasible."""
    problem = Problem(
        ONE_RAIL.robot,
        ONE_RAIL.plane,
        boxes=(Box([0.0, 0.0, 1.0], [0.1, 0.0, 1.0]),),
        constraints=(LegVelocity(1.0, velocities=[[0.0, 0.0, 1.0]]),),
    )
    answer = verify(problem, 0.25, 0.25)
    q = answer["constraints"][0]["max_speed"]
    assert q["lower"] <= 1.0 <= q["upper"] <= 1.0 and answer["verdict"] == "feasible"
    # by the formula: AB = (d, 0, sqrt(1 - d^2)), s_dot = AB.V / (e.AB) = 1
    d = np.linspace(0.0, 0.1, 11)
    AB = np.stack([d, 0 * d, np.sqrt(1 - d**2)], -1)
    assert np.allclose(AB @ [0.0, 0.0, 1.0] / AB[:, 2], 1.0, rtol=0, atol=1e-15)
