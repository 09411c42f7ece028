"""leg_clearance and conditioning: check and verify against dense sampling refined by SciPy.

The truths are computed here: the distance between two segments in closed form
(a convex quadratic over the unit square), the condition number by numpy's
``cond``; along each segment of poses, a dense grid of lambda, then a bounded
scalar minimiser around the best grid points.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from gough_design import check
from gough_design.certify.verify import verify
from gough_design.cli import main
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem
from gough_design.problem import Problem
from gough_design.testing.problems import robot_head
from gough_design.testing.reference import refined_min

CLEARANCE = '\n[[constraint]]\nkind = "leg_clearance"\nmin = 0.05\n'
CONDITIONING = '\n[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = 0.5\n'


def problem_of(text: str) -> Problem:
    return parse_problem(tomllib.loads(text))


def only(text: str, kind_table: str) -> Problem:
    """The demo's robot and workspace with one constraint, ``kind_table``."""
    head = DEMO_TOML.split("[[constraint]]")[0]
    return problem_of(head + kind_table)


# --- independent truths -------------------------------------------------------------


def rotation(euler_deg: list[float]) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", euler_deg, degrees=True).as_matrix()


def legs_at(p: Problem, R1: float, r1: float, C: np.ndarray, rot: np.ndarray):
    u = p.robot.base_dirs
    w = p.robot.platform_dirs @ rot.T
    A = R1 * u
    B = C + r1 * w
    return A, B, r1 * w


def segment_distance(a0, a1, b0, b1) -> float:
    """min over [0, 1]^2 of |a0 + s (a1 - a0) - b0 - t (b1 - b0)|, in closed form.

    The squared distance is a convex quadratic in (s, t): its minimum over the
    square is the interior stationary point (if inside) or on an edge, where it
    is a point against a segment (a clamped projection).
    """
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    best = math.inf
    a, b, c = d1 @ d1, d1 @ d2, d2 @ d2
    det = a * c - b * b
    if det > 1e-14 * a * c:
        s = (b * (d2 @ r) - c * (d1 @ r)) / det
        t = (a * (d2 @ r) - b * (d1 @ r)) / det
        if 0 <= s <= 1 and 0 <= t <= 1:
            e = r + s * d1 - t * d2
            best = float(e @ e)
    for p, q0, q1 in ((a0, b0, b1), (a1, b0, b1), (b0, a0, a1), (b1, a0, a1)):
        d = q1 - q0
        t = np.clip((p - q0) @ d / (d @ d), 0, 1)
        e = p - q0 - t * d
        best = min(best, float(e @ e))
    return math.sqrt(best)


def true_clearance(p: Problem, R1: float, r1: float, pairs: list[tuple[int, int]]) -> float:
    best = math.inf
    for seg in p.segments:
        rot = seg.rotation

        def g(lam: float, seg: Any = seg, rot: Any = rot) -> float:
            C = seg.start + lam * (seg.end - seg.start)
            A, B, _ = legs_at(p, R1, r1, C, rot)
            return min(segment_distance(A[i], B[i], A[j], B[j]) for i, j in pairs)

        grid = np.linspace(0, 1, 201)
        vals = np.array([g(x) for x in grid])
        k = int(np.argmin(vals))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        r = minimize_scalar(g, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        best = min(best, float(vals.min()), float(r.fun), g(0.0), g(1.0))
    return best


def cond_at(p: Problem, R1: float, r1: float, C: np.ndarray, rot: np.ndarray, L: float) -> float:
    A, B, CB = legs_at(p, R1, r1, C, rot)
    n = (B - A) / np.linalg.norm(B - A, axis=1)[:, None]
    J = np.hstack([n, np.cross(CB, n) / L])
    return min(float(np.linalg.cond(J)), 1e300)  # inf (rank lost) breaks the minimiser


def true_condition(p: Problem, R1: float, r1: float, L: float) -> float:
    best = 0.0
    for seg in p.segments:
        rot = seg.rotation

        def g(lam: float, seg: Any = seg, rot: Any = rot) -> float:
            return -cond_at(p, R1, r1, seg.start + lam * (seg.end - seg.start), rot, L)

        best = max(best, -refined_min(g, n=401)[1])
    return best


ALL_PAIRS = [(i, j) for i in range(6) for j in range(i + 1, 6)]


# --- check and verify on the demo ---------------------------------------------------------


@pytest.mark.parametrize(("R1", "r1"), [(1.8, 0.3), (1.2, 0.9), (0.6, 1.5)])
@pytest.mark.slow
def test_clearance_check_and_verify_match_sampling(R1: float, r1: float) -> None:
    p = only(DEMO_TOML, CLEARANCE)
    truth = true_clearance(p, R1, r1, ALL_PAIRS)
    rec = check(p, R1, r1)["constraints"][0]
    # check's value is reached at its pose: never below the truth, and within 1e-6.
    assert rec["min_distance"] >= truth - 1e-9
    np.testing.assert_allclose(rec["min_distance"], truth, rtol=2e-6, atol=1e-9)
    i, j = rec["legs"]
    seg = p.segments[rec["pose"]["segment"] - 1]
    C = seg.start + rec["pose"]["lambda"] * (seg.end - seg.start)
    A, B, _ = legs_at(p, R1, r1, C, seg.rotation)
    at_pose = segment_distance(A[i - 1], B[i - 1], A[j - 1], B[j - 1])
    np.testing.assert_allclose(at_pose, rec["min_distance"], rtol=1e-9, atol=1e-12)
    enc = verify(p, R1, r1)["constraints"][0]["min_distance"]
    assert enc["lower"] <= truth + 1e-12 and truth <= enc["upper"] + 1e-12


@pytest.mark.parametrize(("R1", "r1"), [(1.8, 0.3), (1.2, 0.9), (1.0, 1.0)])
def test_conditioning_check_and_verify_match_sampling(R1: float, r1: float) -> None:
    p = only(DEMO_TOML, CONDITIONING)
    truth = true_condition(p, R1, r1, 0.5)
    rec = check(p, R1, r1)["constraints"][0]
    assert rec["max_condition"] <= truth * (1 + 1e-9)
    np.testing.assert_allclose(rec["max_condition"], truth, rtol=2e-6)
    enc = verify(p, R1, r1)["constraints"][0]["max_condition"]
    assert enc["lower"] <= truth * (1 + 1e-12) and truth <= enc["upper"] * (1 + 1e-12)


def test_neighbours_are_the_cyclic_pairs() -> None:
    p = only(DEMO_TOML, CLEARANCE.replace("min = 0.05", 'min = 0.05\npairs = "neighbours"'))
    pairs = [(i, (i + 1) % 6) for i in range(6)]
    truth = true_clearance(p, 1.2, 0.9, pairs)
    rec = check(p, 1.2, 0.9)["constraints"][0]
    np.testing.assert_allclose(rec["min_distance"], truth, rtol=2e-6, atol=1e-9)


def test_a_singular_design_is_reported_singular() -> None:
    # r1 = 0: every platform joint at C, all the legs meet there: J has rank 3.
    p = only(DEMO_TOML, CONDITIONING)
    rec = check(p, 1.0, 0.0)["constraints"][0]
    assert rec["singular"] and rec["max_condition"] is None and not rec["ok"]


# --- properties: close pairs of legs, near-singular poses -----------------------------------


@pytest.mark.slow
@given(
    spacing=st.floats(0.5, 6.0),
    R1=st.floats(0.4, 1.6),
    r1=st.floats(0.2, 1.2),
    z=st.floats(0.6, 1.4),
    dx=st.floats(-0.4, 0.4),
)
def test_clearance_of_close_pairs(
    spacing: float, R1: float, r1: float, z: float, dx: float
) -> None:
    # Legs in pairs a few degrees apart at the base, crossing over at the platform.
    base = []
    plat = []
    for c in (0, 120, 240):
        base += [c - spacing, c + spacing]
        plat += [c + 60 + spacing, c + 60 - spacing]
    text = (
        f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
        "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
        f"[[segment]]\nfrom = [{dx}, 0.0, {z}]\nto = [{-dx}, 0.1, {z + 0.1}]\n" + CLEARANCE
    )
    p = problem_of(text)
    truth = true_clearance(p, R1, r1, ALL_PAIRS)
    rec = check(p, R1, r1)["constraints"][0]
    assert rec["min_distance"] >= truth - 1e-9
    np.testing.assert_allclose(rec["min_distance"], truth, rtol=1e-5, atol=1e-8)


@pytest.mark.slow
@given(twist=st.floats(0.0, 8.0), R1=st.floats(0.5, 1.5), z=st.floats(0.5, 1.5))
def test_conditioning_near_singular_poses(twist: float, R1: float, z: float) -> None:
    # Platform joints straight above the base joints (twist 0: a singular pose family
    # for r1 = R1) turned by a few degrees.
    base = [0, 10, 120, 130, 240, 250]
    plat = [a + twist for a in base]
    text = (
        f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
        "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
        f"[[segment]]\nfrom = [0.0, 0.0, {z}]\nto = [0.05, 0.0, {z + 0.05}]\n" + CONDITIONING
    )
    p = problem_of(text)
    rec = check(p, R1, R1)["constraints"][0]
    truth = true_condition(p, R1, R1, 0.5)
    if rec["singular"]:
        assert truth > 1e12  # numerically singular along the segment
    else:
        assert rec["max_condition"] <= truth * (1 + 1e-9) + 1e-9
        np.testing.assert_allclose(rec["max_condition"], truth, rtol=1e-5)


# --- bad input --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "robot", "key"),
    [
        (CLEARANCE.replace("0.05", "0"), "", "constraint[2].min"),
        (CLEARANCE.replace("0.05", "-1"), "", "constraint[2].min"),
        (CLEARANCE + 'pairs = "some"\n', "", "constraint[2].pairs"),
        (CONDITIONING.replace("50.0", "0.5"), "", "constraint[2].max"),
        (CONDITIONING.replace("0.5\n", "0\n"), "", "constraint[2].length"),
        (CLEARANCE, 'planes = "per_leg"\n', "robot.planes"),
        (CONDITIONING, 'planes = "per_leg"\n', "robot.planes"),
    ],
)
def test_bad_input_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: str, robot: str, key: str
) -> None:
    text = DEMO_TOML.replace("[plane]", robot + "\n[plane]") + extra
    path = tmp_path / "p.toml"
    path.write_text(text)
    status = main(["check", str(path), "--R1", "1", "--r1", "1"])
    _, err = capsys.readouterr()
    assert status == 2
    assert len(err.splitlines()) == 1 and key in err, err


def test_conditioning_needs_six_legs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (
        "[robot]\nbase_angles_deg = [0, 72, 144, 216, 288]\n"
        "platform_angles_deg = [30, 102, 174, 246, 318]\n"
        "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
        "[[segment]]\nfrom = [0.0, 0.0, 1.0]\nto = [0.1, 0.0, 1.0]\n" + CONDITIONING
    )
    path = tmp_path / "p.toml"
    path.write_text(text)
    status = main(["check", str(path), "--R1", "1", "--r1", "1"])
    _, err = capsys.readouterr()
    assert status == 2 and len(err.splitlines()) == 1 and "constraint[1].kind" in err, err


def test_loses_rank_is_certified() -> None:
    from gough_design.certify.conditioning_bnb import loses_rank

    p = only(DEMO_TOML, CONDITIONING)
    # r1 = 0: every platform joint at C; the truth: numpy's rank at any pose.
    seg = p.segments[0]
    C = seg.start
    A, B, CB = legs_at(p, 1.0, 0.0, C, seg.rotation)
    n = (B - A) / np.linalg.norm(B - A, axis=1)[:, None]
    assert np.linalg.matrix_rank(np.hstack([n, np.cross(CB, n)])) < 6
    assert loses_rank(p, 1.0, 0.0)
    # The demo's design: far from singular along its workspace (sampled truth below 1e3).
    assert true_condition(p, 1.8, 0.3, 0.3) < 1e3
    assert not loses_rank(p, 1.8, 0.3)


def test_cli_tables_name_the_pair_and_the_singular_design(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "p.toml"
    path.write_text(DEMO_TOML + CLEARANCE + CONDITIONING)
    assert main(["verify", str(path), "--R1", "1.8", "--r1", "0.3"]) == 0
    out, _ = capsys.readouterr()
    assert "min_distance" in out and "max_condition" in out and "all legs" in out
    assert main(["check", str(path), "--R1", "1.0", "--r1", "0.0"]) == 0
    out, _ = capsys.readouterr()
    assert "singular (J loses rank)" in out
    assert main(["check", str(path), "--R1", "1.0", "--r1", "0.0", "--json"]) == 0
    out, _ = capsys.readouterr()
    import json

    rec = json.loads(out)["constraints"]
    assert rec[2]["max_condition"] is None and rec[2]["singular"] is True


@pytest.mark.parametrize("table", [CLEARANCE, CONDITIONING])
def test_ratios_over_many_designs_match_each_check(table: str) -> None:
    # The vectorised pass (choose's features) against check one design at a time.
    p = only(DEMO_TOML, table)
    c = p.constraints[0]
    R1 = np.array([0.6, 1.2, 1.8])
    r1 = np.array([1.5, 0.9, 0.3])
    many = c.ratios(p, np.repeat(R1[:, None], 6, 1), np.repeat(r1[:, None], 6, 1))
    one = [c.ratio(check(p, a, b)["constraints"][0]) for a, b in zip(R1, r1, strict=True)]
    np.testing.assert_allclose(many[:, 0], one, rtol=1e-6)
    assert np.all(many == many[:, :1])


@pytest.mark.slow
def test_tightest_judges_a_clearance_among_the_others_as_met_where_it_is() -> None:
    # tightest's judge of the other constraints (``_Worst.ratios <= 1``) against the
    # clearance computed here: leg_clearance's values are -distance over a bound -min, so
    # their quotient read a met clearance as broken (every design refused).
    from gough_design.tightest import _Worst

    p = only(DEMO_TOML, '\n[[constraint]]\nkind = "leg_clearance"\nmin = 0.2\n')
    R1 = np.array([1.8, 0.3, 2.0, 1.0])
    r1 = np.array([0.3, 0.2, 0.586, 0.1])
    truth = np.array([true_clearance(p, a, b, ALL_PAIRS) for a, b in zip(R1, r1, strict=True)])
    assert (truth >= 0.2).any() and (truth < 0.2).any()  # both verdicts are tried
    judged = _Worst(p.constraints[0], p).ratios(
        np.repeat(R1[:, None], 6, 1), np.repeat(r1[:, None], 6, 1)
    )
    np.testing.assert_array_equal(np.all(judged <= 1.0, axis=1), truth >= 0.2)


@pytest.mark.slow
def test_tightest_with_a_clearance_that_does_not_bind_is_the_tightest_without_it() -> None:
    from gough_design import demo_problem
    from gough_design.tightest import tightest

    alone = tightest(demo_problem(), 1)
    d = alone["design"]
    # Where the clearance holds at the design tightest finds without it (computed here),
    # the bound cannot change with it among the others.
    assert true_clearance(only(DEMO_TOML, CLEARANCE), d["R1"], d["r1"], ALL_PAIRS) > 0.05
    with_it = tightest(problem_of(DEMO_TOML + CLEARANCE), 1)
    assert with_it["bound"] is not None
    np.testing.assert_allclose(with_it["bound"], alone["bound"], rtol=1e-9)


@pytest.mark.slow
def test_choose_writes_its_files_with_a_conditioning_constraint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The figure outlined each constraint's own region, and the conditioning's is
    # refused: choose wrote nothing (exit 2).  Now it is checked at each node, as the
    # legend says, and the design meets it (its condition number computed here).
    import json

    path = tmp_path / "p.toml"
    path.write_text(DEMO_TOML + CONDITIONING)
    out = tmp_path / "c"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "60"]) == 0
    d = json.loads(capsys.readouterr().out)["design"]
    assert {f.name for f in out.iterdir()} >= {"best.json", "region.png", "report.html"}
    assert true_condition(only(DEMO_TOML, CONDITIONING), d["R1"], d["r1"], 0.5) <= 50.0


@pytest.mark.slow
def test_choose_takes_a_clearance_on_a_box_of_poses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Its region is drawn at the box's finest tolerance when none is given (it was
    # refused, and choose has no --tolerance to pass).
    import json

    path = tmp_path / "p.toml"
    path.write_text(
        DEMO_TOML + "[[box]]\nmin = [-0.1, -0.1, 0.9]\nmax = [0.1, 0.1, 1.1]\n" + CLEARANCE
    )
    out = tmp_path / "c"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "60"]) == 0
    d = json.loads(capsys.readouterr().out)["design"]
    assert (out / "best.json").exists()
    # (on its segments, computed here; the box's truth: tests/test_clearance_region.py)
    assert true_clearance(only(DEMO_TOML, CLEARANCE), d["R1"], d["r1"], ALL_PAIRS) >= 0.05


def test_legs_that_cross_to_round_off_have_no_ratio() -> None:
    # A segment of poses through the pose where legs 1 and 2 cross (found by the
    # reviewer): the distance there is round-off (1e-15), and its ratio min / distance
    # would be a number of round-off (1e13); it is null, as where the legs touch exactly.
    text = (
        robot_head()
        + """
[[segment]]
from = [0.47668313489978414, -0.4234610716238917, 0.34824184189419066]
to   = [0.6766831348997842, -0.32346107162389165, 0.5482418418941907]
euler_deg = [40, 0, 0]
"""
        + CLEARANCE
    )
    p = problem_of(text)
    truth = true_clearance(p, 1.0, 0.5, ALL_PAIRS)
    assert truth < 1e-9  # the legs cross (computed here)
    rec = check(p, 1.0, 0.5)["constraints"][0]
    assert rec["min_distance"] < 1e-9 and rec["ratio"] is None and not rec["ok"]
    # Far from touching, the ratio is min / distance.
    far = check(only(DEMO_TOML, CLEARANCE), 1.8, 0.3)["constraints"][0]
    assert far["ratio"] == pytest.approx(0.05 / far["min_distance"], rel=1e-15)
