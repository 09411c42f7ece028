"""``verify``: the enclosures hold the exact worst values and are as narrow as asked.

Truths come from elsewhere: the exact engine (:func:`gough_design.check`)
where the orientation is fixed and velocities are translations, and dense
sampling with SciPy's rotations (written here) for orientation ranges and
twists.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gough_design import (
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    ProblemError,
    Robot,
    Segment,
    check,
    demo_problem,
)
from gough_design.certify import verify
from gough_design.testing.problems import demo
from gough_design.testing.strategies import examples, problems

# check() computes in floats: its value may sit a few ulps outside a rigorous enclosure.
ROUNDOFF = 1e-12


def _within(value: float, q: dict, tol: float = ROUNDOFF) -> bool:
    scale = max(1.0, abs(value))
    return q["lower"] - tol * scale <= value <= q["upper"] + tol * scale


def _narrow(q: dict, floor: float = 1e-3) -> bool:
    """The default width: 1e-6 of the value, of ``floor`` below it (10 for degrees)."""
    return q["upper"] - q["lower"] <= 1e-6 * max(abs(q["lower"]), abs(q["upper"]), floor)


@settings(max_examples=examples(25))
@given(
    problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="some"),
    st.floats(0, 1),
    st.floats(0, 1),
)
def test_encloses_the_exact_worst_case(problem: Problem, fx: float, fy: float) -> None:
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    R1, r1 = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
    exact = check(problem, R1, r1)
    answer = verify(problem, R1, r1)
    for want, got in zip(exact["constraints"], answer["constraints"], strict=True):
        assert want["kind"] == got["kind"]
        if want["kind"] == "leg_velocity":
            names = [("max_speed", "max_speed"), ("max_ratio", "max_ratio")]
        elif want["kind"] == "leg_length":
            names = [("min_length", "min_length"), ("max_length", "max_length")]
        else:
            names = [("max_angle_deg", "max_angle_deg")]
        for exact_name, name in names:
            q = got[name]
            assert _within(want[exact_name], q, 1e-9 if name == "max_angle_deg" else ROUNDOFF), (
                name,
                want[exact_name],
                q,
            )
            if "converged" in q:
                assert q["converged"] and _narrow(q, 10.0 if "angle" in name else 1e-3), q
                assert q["witness"]["value"][1] >= q["lower"] or name.startswith("min")
        if got["verdict"] != "undecided":
            assert got["ok"] == want["ok"]
    if answer["verdict"] != "undecided":
        assert answer["feasible"] == exact["feasible"]


def test_demo_record() -> None:
    answer = verify(demo_problem(), 1.8, 0.3)
    assert answer["verdict"] == "feasible" and answer["feasible"] is True
    rec = answer["constraints"][0]
    assert rec["kind"] == "leg_velocity" and rec["verdict"] == "feasible"
    w = rec["max_speed"]["witness"]
    assert w["leg"] == 2 and w["pose"] == {"segment": 1, "lambda": 0.0} and w["velocity"] == 2
    assert w["euler_deg"] == [0.0, 0.0, 0.0]
    assert verify(demo_problem(), 0.5, 0.5)["verdict"] == "infeasible"


def test_absolute_eps() -> None:
    answer = verify(demo(), 1.0, 0.7, eps=1e-3)
    q = answer["constraints"][0]["max_speed"]
    assert q["upper"] - q["lower"] <= 1e-3
    assert answer["eps"] == {"absolute": 1e-3}


@pytest.mark.parametrize("eps", [0.0, -1.0, math.nan, math.inf])
def test_bad_eps(eps: float) -> None:
    with pytest.raises(ProblemError, match="eps"):
        verify(demo_problem(), 1.0, 1.0, eps=eps)


def test_bad_design() -> None:
    with pytest.raises(ProblemError, match="R1"):
        verify(demo_problem(), [1.0, 2.0], 1.0)
    with pytest.raises(ProblemError, match="r1"):
        verify(demo_problem(), 1.0, math.nan)


def test_per_leg_design() -> None:
    p = demo_problem()
    R1 = [1.8, 1.7, 1.9, 1.8, 1.6, 1.8]
    answer = verify(p, R1, 0.3)
    exact = check(p, R1, 0.3)["constraints"][0]["max_speed"]
    assert _within(exact, answer["constraints"][0]["max_speed"])
    assert answer["design"] == {"R1": R1, "r1": [0.3] * 6}


# --- orientation ranges and twists: dense sampling ------------------------------------


def _ranged_problem() -> Problem:
    robot = Robot.from_angles([-15, 15, 105], [-45, 45, 75])
    segs = (
        Segment([-0.3, -0.2, 1.0], [0.3, -0.2, 1.1], euler_range_deg=[[-5, 5], [-5, 5], [-5, 5]]),
        Segment(
            [0.3, -0.2, 1.1],
            [0.3, 0.3, 1.2],
            euler_range_deg=[[0, 8], [-4, 0], [5, 15]],
            euler_seq="ZYX",
        ),
    )
    speed = LegVelocity(
        0.4,
        velocities=[[0.0, 0.0, 0.4]],
        twists=[[0.3, 0.2, 0.0, 0.0, 0.0, 20.0], [0.0, 0.1, 0.1, 15.0, -10.0, 5.0]],
    )
    return Problem(
        robot,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        segments=segs,
        constraints=(speed, LegLength(0.8, 1.6), JointAngle("platform", [0, 0.2, 1], 40.0)),
    )


def _samples(problem: Problem, R1: float, r1: float, n: int = 9) -> dict[str, list]:
    """Every quantity at a grid of poses: (value, leg, segment, lambda, angles, motion)."""
    out: dict[str, list] = {"speed": [], "length": [], "angle": []}
    robot = problem.robot
    g = np.linspace(0, 1, n)
    for k, seg in enumerate(problem.segments, start=1):
        rng = seg.euler_range_deg
        grids = [rng[i, 0] + g * (rng[i, 1] - rng[i, 0]) for i in range(3)]
        angles = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, 3)
        rots = Rotation.from_euler(seg.euler_seq, angles, degrees=True).as_matrix()
        lam = np.linspace(0, 1, 4 * n + 1)
        P = seg.start + lam[:, None] * (seg.end - seg.start)
        for leg in range(robot.legs):
            CB = r1 * np.einsum("aij,j->ai", rots, robot.platform_dirs[leg])
            AB = P[:, None, :] + CB[None] - R1 * robot.base_dirs[leg]
            rho = np.linalg.norm(AB, axis=-1)
            n_ = AB / rho[..., None]
            c = problem.constraints
            for j, V in enumerate(c[0].velocities):
                s = np.abs(n_ @ V)
                out["speed"].append((s.max(), leg, k, None, None, ("velocity", j + 1)))
            for j, tw in enumerate(c[0].twists):
                Vp = tw[:3] + np.cross(np.radians(tw[3:]), CB)
                s = np.abs(np.einsum("lai,ai->la", n_, Vp))
                out["speed"].append((s.max(), leg, k, None, None, ("twist", j + 1)))
            out["length"].append((rho.min(), rho.max()))
            axis = np.einsum("aij,j->ai", rots, c[2].axis)
            cosines = np.einsum("lai,ai->la", n_, axis)
            out["angle"].append(np.degrees(np.arccos(np.clip(cosines.min(), -1, 1))))
    return out


def _pose_speed(problem: Problem, R1: float, r1: float, w: dict) -> float:
    seg = problem.segments[w["pose"]["segment"] - 1]
    rot = Rotation.from_euler(seg.euler_seq, w["euler_deg"], degrees=True).as_matrix()
    leg = w["leg"] - 1
    CB = r1 * rot @ problem.robot.platform_dirs[leg]
    AB = seg.point(w["pose"]["lambda"]) + CB - R1 * problem.robot.base_dirs[leg]
    c = problem.constraints[0]
    if "velocity" in w:
        Vp = c.velocities[w["velocity"] - 1]
    else:
        tw = c.twists[w["twist"] - 1]
        Vp = tw[:3] + np.cross(np.radians(tw[3:]), CB)
    return float(abs(AB @ Vp) / np.linalg.norm(AB))


@pytest.mark.parametrize("design", [(1.8, 0.3), (0.9, 1.1), (0.4, 0.2)])
def test_ranges_and_twists_against_sampling(design: tuple[float, float]) -> None:
    problem = _ranged_problem()
    R1, r1 = design
    answer = verify(problem, R1, r1)
    speed, length, angle = (c for c in answer["constraints"])
    samples = _samples(problem, R1, r1)
    q = speed["max_speed"]
    assert _narrow(q) and q["converged"]
    sampled = max(s[0] for s in samples["speed"])
    # The maximum lies between the densest sample and the enclosure's top.
    assert sampled <= q["upper"] + 1e-12
    assert q["lower"] >= sampled - 0.02  # the grid misses little on +-5 degrees
    # The witness pose really reaches the lower end (recomputed with SciPy).
    assert _pose_speed(problem, R1, r1, q["witness"]) >= q["lower"] - 1e-12
    lmin = min(s[0] for s in samples["length"])
    lmax = max(s[1] for s in samples["length"])
    assert length["min_length"]["lower"] <= lmin + 1e-12
    assert length["max_length"]["upper"] >= lmax - 1e-12
    assert _narrow(length["min_length"]) and _narrow(length["max_length"])
    assert angle["max_angle_deg"]["upper"] >= max(samples["angle"]) - 1e-9
    assert _narrow(angle["max_angle_deg"], 10.0)


def test_twist_at_fixed_orientation_is_a_translation() -> None:
    """At a fixed orientation the twist moves B with V' = v + omega x CB: use check per leg."""
    base = _ranged_problem()
    segs = tuple(
        Segment(s.start, s.end, euler_deg=[3.0, -2.0, 7.0], euler_seq=s.euler_seq)
        for s in base.segments
    )
    tw = np.array([[0.3, 0.2, 0.0, 10.0, 0.0, 20.0]])
    problem = Problem(
        base.robot, base.plane, segments=segs, constraints=(LegVelocity(0.4, twists=tw),)
    )
    R1, r1 = 1.1, 0.7
    got = verify(problem, R1, r1)["constraints"][0]["max_speed"]
    best = 0.0
    for leg in range(problem.robot.legs):
        for seg in segs:
            CB = r1 * seg.rotation @ problem.robot.platform_dirs[leg]
            Vp = tw[0, :3] + np.cross(np.radians(tw[0, 3:]), CB)
            one = Problem(
                Robot(
                    problem.robot.base_dirs[leg : leg + 1],
                    problem.robot.platform_dirs[leg : leg + 1],
                ),
                problem.plane,
                segments=(seg,),
                constraints=(LegVelocity(10.0, velocities=[Vp]),),
            )
            best = max(best, check(one, R1, r1)["constraints"][0]["max_speed"])
    assert _within(best, got)
    assert _narrow(got)


def test_degenerate_maximum_on_a_curve() -> None:
    """The leg parallel to V on a curve of poses: the bound |V| closes the gap."""
    problem = dataclasses.replace(
        _ranged_problem(), constraints=(LegVelocity(0.3, velocities=[[0.0, 0.0, 0.4]]),)
    )
    q = verify(problem, 0.4, 0.2)["constraints"][0]["max_speed"]
    assert q["converged"] and q["upper"] <= 0.4 * (1 + 1e-15) and _narrow(q)


# --- command line ------------------------------------------------------------------------


def test_cli_verify(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from gough_design.cli import main
    from gough_design.demo import DEMO_TOML

    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    assert main(["verify", str(path), "--R1", "1.8", "--r1", "0.3", "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["verdict"] == "feasible"
    assert main(["verify", str(path), "--R1", "0.5", "--r1", "0.5", "--eps", "1e-3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("design R1 = 0.5, r1 = 0.5: NOT feasible (proved)")
    assert "max_speed" in out and "leg " in out
    # Bad input: one line on stderr, status 2.
    assert main(["verify", str(path), "--R1", "1,2", "--r1", "0.3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--R1" in err
    assert main(["verify", str(path), "--R1", "1", "--r1", "0.3", "--eps", "-1"]) == 2
    assert "--eps" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["orientation_ranges", "twists", "sliding", "plunge"])
def test_documented_examples(name: str) -> None:
    """docs/certified.md's example files load, verify and pave."""
    from pathlib import Path

    from gough_design import load_problem
    from gough_design.certify import pave

    problem = load_problem(Path(__file__).parents[1] / "docs" / "examples" / f"{name}.toml")
    answer = verify(problem, 1.2, 0.5)
    assert answer["verdict"] in ("feasible", "infeasible")
    paving = pave(problem, 0.25)
    assert paving.area(None, "inner") > 0 and paving.area(None, "outer") > 0


# --- unbounded enclosures, one verdict per bound, the derived ratio's width --------------


def _strict_json(text: str) -> dict:
    import json

    def refuse(name: str) -> None:
        raise AssertionError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.slow
def test_unbounded_enclosure_in_json(capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Item 7: 1.4e-9 from where a leg cannot reach, the rail speed's enclosure has no top.

    The engine's box budget is cut (to reach, in a second, the state 100 000 boxes
    reach in 12 s); ``--json`` must still answer, with ``null`` for the infinite end.
    """
    import functools
    import sys
    from pathlib import Path

    from gough_design import load_problem
    from gough_design.certify.bnb import maximize
    from gough_design.cli import main

    module = sys.modules["gough_design.certify.verify"]
    monkeypatch.setattr(module, "maximize", functools.partial(maximize, max_boxes=3000))
    path = Path(__file__).parents[1] / "docs" / "examples" / "sliding.toml"
    design = ["--R1", "1.0383752578905332", "--r1", "0.42203699910534775"]
    assert main(["verify", str(path), *design, "--json"]) == 0
    answer = _strict_json(capsys.readouterr().out)
    q = answer["constraints"][0]["max_speed"]
    assert q["upper"] is None and q["width"] is None and q["unbounded"] is True
    assert not q["converged"] and q["lower"] > 0.6 and q["verdict"] == "infeasible"
    assert answer["constraints"][0]["max_ratio"]["upper"] is None
    # The witness is a real pose, and its rail speed (by the formula, here) is above lower.
    w = q["witness"]
    problem = load_problem(path)
    seg = problem.segments[w["pose"]["segment"] - 1]
    rot = Rotation.from_euler(w["euler_seq"], w["euler_deg"], degrees=True).as_matrix()
    leg = w["leg"] - 1
    R1, r1 = float(design[1]), float(design[3])
    D = seg.point(w["pose"]["lambda"]) + r1 * rot @ problem.robot.platform_dirs[leg]
    D = D - R1 * problem.robot.base_dirs[leg]
    e = problem.robot.rail_dirs[leg]
    root = math.sqrt((e @ D) ** 2 - D @ D + 1.2**2)
    AB = D - (e @ D - root) * e
    speed = abs(AB @ problem.constraints[0].velocities[w["velocity"] - 1] / (e @ AB))
    assert speed >= q["lower"] * (1 - 1e-6)
    # Every finite enclosure keeps its numbers.
    for rec in [answer["reachability"], *answer["constraints"][1].values()]:
        if isinstance(rec, dict) and "witness" in rec:
            assert rec["unbounded"] is False and rec["width"] == rec["upper"] - rec["lower"]
    # The table says inf.
    assert main(["verify", str(path), *design]) == 0
    row = next(r for r in capsys.readouterr().out.splitlines() if "max_speed" in r)
    assert " inf " in row and "unbounded" in row


def test_the_failing_bound_is_named() -> None:
    """Item 11: a leg too short everywhere fails min_length only; max_length holds."""
    from gough_design.cli.certified import verify_table

    # One leg, u = v, no rotation, C on a segment at height 1: |AB| in [1, sqrt(1.01)]
    # at R1 = r1 (by hand); min 1.2 fails, max 2 holds.
    robot = Robot.from_angles([0.0], [0.0])
    problem = Problem(
        robot,
        DesignPlane((0.0, 1.0), (0.0, 1.0)),
        segments=(Segment([0.0, 0.0, 1.0], [0.1, 0.0, 1.0]),),
        constraints=(LegLength(1.2, 2.0),),
    )
    answer = verify(problem, 0.5, 0.5)
    rec = answer["constraints"][0]
    assert rec["verdict"] == "infeasible"
    assert rec["min_length"]["verdict"] == "infeasible"
    assert rec["max_length"]["verdict"] == "feasible"
    assert rec["min_length"]["lower"] <= 1.0 <= rec["min_length"]["upper"]
    assert rec["max_length"]["lower"] <= math.sqrt(1.01) <= rec["max_length"]["upper"]
    # In the table, the verdict is the word before the quantity's name.
    words = [r.split() for r in verify_table(answer).splitlines()[2:]]
    names = ("min_length", "max_length")
    verdicts = {w[k]: w[k - 1] for w in words for k in range(len(w)) if w[k] in names}
    assert verdicts == {"min_length": "infeasible", "max_length": "feasible"}
    # Without a maximum, max_length is reported with no verdict of its own.
    only_min = dataclasses.replace(problem, constraints=(LegLength(min=1.2),))
    rec = verify(only_min, 0.5, 0.5)["constraints"][0]
    assert "verdict" not in rec["max_length"] and rec["min_length"]["verdict"] == "infeasible"


@pytest.mark.parametrize("bound", [0.05, 0.1, 3.0])
def test_derived_ratio_is_eps_wide(bound: float) -> None:
    """Item 13: with one bound and an explicit eps, max_ratio is at most eps wide too.

    (It was eps / bound wide: 0.05 for eps 0.01 at bound 0.05.)
    """
    base = _ranged_problem()
    speed = LegVelocity(bound, velocities=[[0.3, 0.0, 0.1]])
    problem = dataclasses.replace(base, constraints=(speed, *base.constraints[1:]))
    eps, R1, r1 = 1e-2, 0.5, 0.2
    rec = verify(problem, R1, r1, eps=eps)["constraints"][0]
    q, ratio = rec["max_speed"], rec["max_ratio"]
    assert q["width"] <= eps and ratio["upper"] - ratio["lower"] <= eps
    # The enclosures hold the sampled maximum and the witness's speed (SciPy, here).
    sampled = max(s[0] for s in _samples(problem, R1, r1)["speed"])
    reached = _pose_speed(problem, R1, r1, q["witness"])
    assert q["lower"] <= reached + 1e-12 and sampled <= q["upper"] + 1e-12
    assert ratio["lower"] <= reached / bound * (1 + 1e-12)
    assert sampled / bound <= ratio["upper"] * (1 + 1e-12)


@pytest.mark.parametrize("bound", [0.4, [0.4]])
def test_bound_met_with_equality(bound: float | list[float]) -> None:
    """A bound equal to |V| holds, with equality where the leg is along V: feasible.

    One leg, u = v = (1, 0, 0), C from (-0.1, 0, 1) to (0.1, 0, 1), R1 = r1 = 0.5:
    AB = (x, 0, 1), rho_dot = 0.4 / sqrt(1 + x^2), largest (0.4, the bound) at x = 0.
    It was "undecided": the enclosure's top was |V| rounded up.
    """
    problem = Problem(
        Robot.from_angles([0.0], [0.0]),
        DesignPlane((0.0, 1.0), (0.0, 1.0)),
        segments=(Segment([-0.1, 0.0, 1.0], [0.1, 0.0, 1.0]),),
        constraints=(LegVelocity(bound, [[0.0, 0.0, 0.4]]),),
    )
    answer = verify(problem, 0.5, 0.5)
    q = answer["constraints"][0]["max_speed"]
    assert q["lower"] <= 0.4 <= q["upper"] <= 0.4
    assert answer["verdict"] == "feasible"
