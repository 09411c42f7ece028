"""``check`` of a rail speed (``leg_velocity`` on a sliding robot) against dense sampling.

The truth (:func:`gough_design.testing.sliding.rail_speeds`, no package code):
``s`` from seed section 5's formula, ``AB = D - s e`` and the rail speed
``|AB . V / (e . AB)|`` (docs/certified.md), ``V`` the platform joint's
velocity (``v + omega x CB`` for a twist), SciPy's rotation; segments sampled
at 20001 values of lambda, boxes at 41^3 points.  The
segment of the seed's claim has its largest rail speed inside (tests/
test_sliding.py), where the closed form must find it.  Then against
``verify`` on random problems.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given

from gough_design import check
from gough_design.cli import main
from gough_design.load import parse_problem
from gough_design.testing.sliding import rail_speeds
from gough_design.testing.strategies import sliding_speed_problems

EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "sliding.toml"

#: The seed-claim leg of tests/test_sliding.py: L = 1, rail e ~ (-2, -1, -1) through
#: (0.1, 0, 0) (R1 = 0.1, u = x), r1 = 0, C from (-0.3, 0.4, 0.6) to (0.1, -0.1, 1.0).
CLAIM = """
[robot]
kind = "sliding"
base_dirs = [[1, 0, 0]]
platform_dirs = [[1, 0, 0]]
leg_length = 1.0
rail_dirs = [[-2, -1, -1]]
rail_branch = "low"
[plane]
R1 = [0.0, 0.2]
r1 = [-0.1, 0.1]
[[segment]]
from = [-0.3, 0.4, 0.6]
to = [0.1, -0.1, 1.0]
[[constraint]]
kind = "leg_velocity"
max = 0.3
velocities = [[-1, -2, -2]]
"""


def _assert_matches(doc: dict, R1: float, r1: float, tol: float = 1e-6) -> dict:
    record = check(parse_problem(doc), R1, r1)["constraints"][0]
    worst, reach = rail_speeds(doc, R1, r1)
    assert record["reachable"] == (reach >= 0)
    if reach < 0:
        assert record["ok"] is False and record["max_speed"] is None
        return record
    assert worst - 1e-12 <= record["max_speed"] <= worst + tol, (record["max_speed"], worst)
    bound = doc["constraint"][0]["max"]
    assert record["ok"] == (record["max_speed"] <= bound)
    return record


def test_the_seed_claim_segment() -> None:
    """The largest rail speed is inside the segment (lambda about 0.6), not at an end."""
    doc = tomllib.loads(CLAIM)
    record = _assert_matches(doc, 0.1, 0.0)
    assert 0.55 < record["pose"]["lambda"] < 0.65 and record["max_speed"] > 0.5
    assert record["ok"] is False


def _rail_doc(branch: str) -> dict:
    doc = tomllib.loads(EXAMPLE.read_text())
    doc["robot"]["rail_branch"] = branch
    seg = doc["segment"][0]
    seg.pop("euler_range_deg")
    seg["euler_deg"] = [2, -1, 5]
    doc["constraint"] = [doc["constraint"][0]]
    if branch == "high":
        doc["segment"][0]["from"][2] -= 2.0
        doc["segment"][0]["to"][2] -= 2.0
        doc["box"][0]["min"][2] -= 2.0
        doc["box"][0]["max"][2] -= 2.0
    return doc


@pytest.mark.parametrize("branch", ["low", "high"])
@pytest.mark.parametrize("design", [(1.0, 0.3), (0.9, 0.5), (1.2, 0.2)])
def test_segments_boxes_and_twists(branch: str, design: tuple[float, float]) -> None:
    """sliding.toml (a translation, a twist that turns, a box) at fixed orientations."""
    _assert_matches(_rail_doc(branch), *design)


def test_cli_table_and_out_of_reach(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    import json

    path = tmp_path / "claim.toml"
    path.write_text(CLAIM, encoding="utf-8")
    assert main(["check", str(path), "--R1", "0.1", "--r1", "0", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)["constraints"][0]
    assert rec["kind"] == "leg_velocity" and rec["velocity"] == 1 and rec["leg"] == 1
    assert main(["check", str(path), "--R1", "0.1", "--r1", "0"]) == 0
    assert "speed" in capsys.readouterr().out
    # far from the rail: every pose out of reach
    assert main(["check", str(path), "--R1", "2.5", "--r1", "0"]) == 0
    assert "out of reach" in capsys.readouterr().out


# --- against verify ----------------------------------------------------------------------


@given(sliding_speed_problems())
def test_check_agrees_with_verify(case: tuple[dict, float, float]) -> None:
    from gough_design.certify import verify

    doc, R1, r1 = case
    problem = parse_problem(doc)
    record = check(problem, R1, r1)["constraints"][0]
    answer = verify(problem, R1, r1, eps=1e-9)
    reach = answer["reachability"]
    if reach["lower"] < 0 < reach["upper"]:
        return
    assert record["reachable"] == (reach["lower"] >= 0)
    if not record["reachable"]:
        assert not record["ok"] and answer["verdict"] == "infeasible"
        return
    q = answer["constraints"][0]["max_speed"]
    if q["unbounded"]:
        return  # near the edge of reach: verify's enclosure is infinite on one side
    assert q["lower"] - 1e-9 <= record["max_speed"] <= q["upper"] + 1e-9
    if answer["verdict"] != "undecided":
        assert record["ok"] == (answer["verdict"] == "feasible")


@pytest.mark.slow
def test_choose_takes_the_rail_speed() -> None:
    """choose on a sliding robot with a rail speed and a rail stroke (both drawn in the
    region by the certified contours): the chosen design and the ratio column against
    the sampled rail speed."""
    from gough_design.choose import choose

    doc = _rail_doc("low")
    doc["constraint"].append({"kind": "rail_stroke", "min": -0.5, "max": 1.0})
    c = choose(parse_problem(doc), nodes=200)
    assert c.check["feasible"]
    k = c.best
    worst, reach = rail_speeds(doc, float(c.R1[k, 0]), float(c.r1[k, 0]))
    assert reach > 0 and worst <= doc["constraint"][0]["max"] + 1e-9
    for j in np.linspace(0, len(c.R1) - 1, 4).astype(int):
        worst, _ = rail_speeds(doc, float(c.R1[j, 0]), float(c.r1[j, 0]))
        ratio = c.columns["ratio_1_leg_velocity"][j]
        assert worst / 0.6 - 1e-12 <= ratio <= worst / 0.6 + 1e-6


@pytest.mark.parametrize("branch", ["low", "high"])
def test_every_design_at_once_gives_the_same_numbers(branch: str) -> None:
    """rail_speed_values (choose's nodes, the pointwise verdict) is rail_speed_worst's
    number at each design (a translation, a twist, a box; some out of reach)."""
    from gough_design.constraints.rail_speed import rail_speed_values, rail_speed_worst

    problem = parse_problem(_rail_doc(branch))
    c = problem.constraints[0]
    rng = np.random.default_rng(5)
    R1, r1 = rng.uniform(0.5, 1.5, 60), rng.uniform(0.0, 0.8, 60)
    for leg in range(3):
        many = rail_speed_values(c, problem, leg, R1, r1)
        one = [rail_speed_worst(c, problem, leg, x, y)[0] for x, y in zip(R1, r1, strict=True)]
        np.testing.assert_allclose(many, one, rtol=1e-13, atol=0)
        assert np.isnan(many).any() and not np.isnan(many).all()
