"""``check`` on sliding robots: the exact extremes of ``rail_stroke`` against dense sampling.

The truth: seed section 5's formulas (``D = OB_i - R1 u_i``,
``s = e.D -+ sqrt((e.D)^2 - |D|^2 + L^2)``), SciPy's rotation, every segment
sampled at 20001 values of lambda and every box at 41^3 points
(:mod:`gough_design.testing.sliding`, which imports no module of the package).  Sampling
finds an extreme from inside (a sampled minimum is at least the true one):
the exact answer must be at most the sampled minimum (at least the sampled
maximum) and within the sampling's reach of it, and the value recomputed
here at the reported pose must be the reported value.  The workspaces put
the extremes inside the pieces (a segment passing over a rail, a box whose
face the rail's axis crosses), where the seed's claim (extremes at the ends)
fails.  Then ``check`` against ``verify`` (interval enclosures, another
engine) on random sliding problems.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gough_design import check
from gough_design.cli import main
from gough_design.load import parse_problem
from gough_design.testing.problems import SLIDING_RAIL_TOML
from gough_design.testing.sliding import (
    leg_frame,
    leg_lengths,
    rail_coordinate,
    rotation,
    s_extremes,
)
from gough_design.testing.strategies import sliding_stroke_problems

EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "rail.toml"


def _doc(branch: str, *, box: bool) -> dict:
    """Three legs on vertical / tilted rails; a segment passing right over leg 1's
    rail at R1 = 0.5, r1 = 0.3 (``D = C + (-0.2, 0, 0)``, zero in x at C = 0.2), so
    that leg's extreme of s is inside the segment; a box whose top and bottom
    faces that rail's axis crosses."""
    d = tomllib.loads(SLIDING_RAIL_TOML)
    d["robot"]["rail_branch"] = branch
    d["robot"]["platform_angles_deg"] = [0, 180, 300]
    z2 = 1.15 if branch == "low" else 0.85  # segment 2 never holds the extreme
    d["segment"] = [
        {"from": [0.0, -0.1, 1.0], "to": [0.4, 0.1, 1.05]},
        {"from": [0.2, 0.1, z2], "to": [0.0, 0.2, z2 + 0.05], "euler_deg": [5, 0, 10]},
    ]
    if box:
        d["box"] = [{"min": [0.05, -0.1, 0.95], "max": [0.35, 0.1, 1.05], "euler_deg": [0, 3, 0]}]
    d["constraint"][0] = {"kind": "rail_stroke", "min": -0.3, "max": 0.4}
    if branch == "high":
        d["constraint"][0] = {"kind": "rail_stroke", "min": 1.4, "max": 2.1}
    return d


def _s_at(doc: dict, leg: int, R1: float, r1: float, pose: dict) -> float:
    """s of one leg at one pose record, from the formulas above."""
    robot = doc["robot"]
    if "segment" in pose:
        seg = doc["segment"][pose["segment"] - 1]
        a, b = np.array(seg["from"], float), np.array(seg["to"], float)
        C, piece = a + pose["lambda"] * (b - a), seg
    else:
        piece = doc["box"][pose["box"] - 1]
        C = np.array(pose["point"], float)
        assert np.all(C >= np.array(piece["min"]) - 1e-12) and np.all(
            C <= np.array(piece["max"]) + 1e-12
        )
    u, v, e = leg_frame(robot, leg)
    D = C + r1 * (rotation(piece) @ v) - R1 * u
    s, _ = rail_coordinate(D, e, leg_lengths(robot)[leg], robot["rail_branch"])
    return float(s)


def _assert_matches(doc: dict, R1: float, r1: float, tol: float = 2e-6) -> dict:
    record = check(parse_problem(doc), R1, r1)["constraints"][0]
    truth = s_extremes(doc, R1, r1, 20001, 41)
    disc = min(t["disc"] for t in truth)
    assert record["min_discriminant"] <= disc + 1e-12
    assert record["reachable"] == (disc >= 0)
    if not record["reachable"]:
        assert record["ok"] is False and record["min_s"] is None
        return record
    lo, hi = min(t["min"] for t in truth), max(t["max"] for t in truth)
    assert lo - tol <= record["min_s"] <= lo + 1e-12
    assert hi - 1e-12 <= record["max_s"] <= hi + tol
    for side in ("min", "max"):
        leg = record[f"{side}_leg"] - 1
        at = _s_at(doc, leg, R1, r1, record[f"{side}_pose"])
        np.testing.assert_allclose(at, record[f"{side}_s"], rtol=0, atol=1e-9)
    c = doc["constraint"][0]
    assert record["ok"] == (c["min"] <= record["min_s"] and record["max_s"] <= c["max"])
    return record


@pytest.mark.parametrize("branch", ["low", "high"])
def test_extremes_inside_a_segment(branch: str) -> None:
    doc = _doc(branch, box=False)
    record = _assert_matches(doc, 0.5, 0.3)
    # the low branch's least s (the high branch's largest) is inside segment 1
    side = "min" if branch == "low" else "max"
    pose = record[f"{side}_pose"]
    assert pose["segment"] == 1 and 0.05 < pose["lambda"] < 0.95, pose


@pytest.mark.parametrize("branch", ["low", "high"])
def test_extremes_inside_a_box(branch: str) -> None:
    doc = _doc(branch, box=True)
    doc["segment"] = doc["segment"][1:]
    record = _assert_matches(doc, 0.5, 0.3)
    side = "min" if branch == "low" else "max"
    pose = record[f"{side}_pose"]
    assert "box" in pose
    x, y, _ = pose["point"]
    assert 0.05 < x < 0.35 and -0.1 < y < 0.1, pose  # on a face, not at a corner


@pytest.mark.parametrize("design", [(1.0, 0.9), (2.0, 0.0), (0.5, 0.3)])
def test_out_of_reach_is_a_violation(design: tuple[float, float]) -> None:
    doc = _doc("low", box=True)
    record = _assert_matches(doc, *design)
    if design == (1.0, 0.9):
        assert not record["reachable"]


def test_cli_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(EXAMPLE), "--R1", "0.3", "--r1", "0.2", "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    rec = answer["constraints"][0]
    assert rec["kind"] == "rail_stroke" and rec["min"] == 1.4 and rec["max"] == 2.1
    assert answer["feasible"] is False and rec["max_s"] > 2.1
    assert main(["check", str(EXAMPLE), "--R1", "0.3", "--r1", "0.2"]) == 0
    text = capsys.readouterr().out
    assert "rail_stroke" in text and "allowed 1.4 .. 2.1" in text and "NOT feasible" in text
    assert main(["check", str(EXAMPLE), "--R1", "1.2", "--r1", "0.3"]) == 0
    assert "out of reach" in capsys.readouterr().out


def test_an_orientation_range_is_refused_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    sliding = EXAMPLE.parent / "sliding.toml"  # its segment turns over a range
    assert main(["check", str(sliding), "--R1", "1", "--r1", "0.3"]) == 2
    err = capsys.readouterr().err
    assert "segment[1].euler_range_deg" in err and err.count("\n") == 1 and "Traceback" not in err


# --- against verify ------------------------------------------------------------------


#: A random sliding robot, one or two segments (and a box, half the time), a random
#: stroke range (s is about z -+ 0.9 L here: ranges around it, some holding every
#: pose's s), and a design.
RAIL_CASES = st.tuples(
    sliding_stroke_problems(spread=0.4, box=0.3, share=0.9, least=0.0),
    st.floats(0.0, 1.2),
    st.floats(0.0, 0.8),
)


@given(RAIL_CASES)
def test_check_agrees_with_verify(case: tuple[dict, float, float]) -> None:
    from gough_design.certify import verify

    doc, R1, r1 = case
    problem = parse_problem(doc)
    record = check(problem, R1, r1)["constraints"][0]
    answer = verify(problem, R1, r1, eps=1e-9)
    reach = answer["reachability"]
    assert reach["lower"] - 1e-9 <= record["min_discriminant"] <= reach["upper"] + 1e-9
    if reach["lower"] < 0 < reach["upper"]:
        return  # undecided by verify: a pose at the edge of reach
    assert record["reachable"] == (reach["lower"] >= 0)
    if record["reachable"]:
        enclosed = answer["constraints"][0]
        for name in ("min_s", "max_s"):
            q = enclosed[name]
            assert q["lower"] - 1e-9 <= record[name] <= q["upper"] + 1e-9, name
        if answer["verdict"] != "undecided":
            assert record["ok"] == (answer["verdict"] == "feasible")
    else:
        assert not record["ok"] and answer["verdict"] == "infeasible"


def test_extremes_without_poses_are_the_same_numbers() -> None:
    """RailLeg.extremes (tightest's and choose's fast path) gives worst()'s numbers."""
    from gough_design.constraints.rail_check import RailLeg

    for branch in ("low", "high"):
        problem = parse_problem(_doc(branch, box=True))
        rng = np.random.default_rng(3)
        R1, r1 = rng.uniform(0.0, 2.0, 300), rng.uniform(0.0, 1.0, 300)
        for leg in range(3):
            rail = RailLeg(problem, leg)
            w = rail.worst(R1, r1)
            disc, lo, hi = rail.extremes(R1, r1)
            np.testing.assert_array_equal(disc, w.min_disc)
            np.testing.assert_array_equal(lo, w.min_s)
            np.testing.assert_array_equal(hi, w.max_s)
            assert w.reachable.any() and not w.reachable.all()
