"""``tightest`` on sliding robots (``rail_stroke``) against a brute force.

The truth: seed section 5's formulas (``s = e.D -+ sqrt((e.D)^2 - |D|^2 +
L^2)``, :mod:`gough_design.testing.sliding`: no package code), SciPy's rotation,
each segment sampled at 1001 values of lambda, on
a grid of designs over the plane: the sampled largest ``s`` (smallest, for a
minimum) of every design that reaches every pose and meets the other
bounds.  A sampled extreme is at most the true one, and the grid misses
designs between its nodes, so the answer must lie between the grid's best
minus what a grid cell can hide and the grid's best plus what sampling can
miss.  Then ``check`` on both sides of the answer: the design meets the bound
moved out by 1e-6 and no grid design meets it moved in by 1e-3.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from gough_design import check
from gough_design.cli import main
from gough_design.load import parse_problem
from gough_design.testing.sliding import (
    design_grid,
    leg_frame,
    leg_lengths,
    piece_samples,
    rail_coordinate,
    rail_speeds,
)
from gough_design.tightest import tightest

Array = NDArray[np.float64]
EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "rail.toml"

ONE_LEG = """
[robot]
kind = "sliding"
base_angles_deg = [0]
platform_angles_deg = [60]
leg_length = 1.2
rail_dirs = [[0, 0, 1]]
rail_branch = "low"
[plane]
R1 = [0.5, 2.0]
r1 = [0.0, 1.0]
[[segment]]
from = [-0.2, -0.1, 1.0]
to = [0.2, 0.1, 1.1]
[[constraint]]
kind = "rail_stroke"
max = 0.4
"""


def _extremes(doc: dict, R1: Array, r1: Array, n: int = 1001) -> tuple[Array, Array, Array]:
    """Per design (N,): the sampled min and max of s over legs and poses, and whether
    every sampled pose is in reach (the docs here have segments only)."""
    robot = doc["robot"]
    lengths = leg_lengths(robot)
    lo = np.full(R1.shape, np.inf)
    hi = np.full(R1.shape, -np.inf)
    reach = np.ones(R1.shape, bool)
    for P, rot in piece_samples(doc, n, 9):
        for leg in range(len(lengths)):
            u, v, e = leg_frame(robot, leg)
            w = rot @ v
            for k in range(0, len(R1), 200):  # bounded memory: 200 designs at a time
                sl = slice(k, k + 200)
                D = P[None] + r1[sl, None, None] * w - R1[sl, None, None] * u
                s, disc = rail_coordinate(D, e, lengths[leg], robot["rail_branch"])
                reach[sl] &= np.all(disc >= 0, axis=1)
                lo[sl] = np.minimum(lo[sl], s.min(axis=1))
                hi[sl] = np.maximum(hi[sl], s.max(axis=1))
    return lo, hi, reach


def _grid(doc: dict, n: int) -> tuple[Array, Array, float]:
    x0, x1 = doc["plane"]["R1"]
    y0, y1 = doc["plane"]["r1"]
    R1, r1 = design_grid(doc, n)
    return R1, r1, float(np.hypot((x1 - x0) / (n - 1), (y1 - y0) / (n - 1)))


def _judge(doc: dict, k: int, side: str, n: int, lipschitz: float) -> dict:
    """tightest of constraint k's ``side`` against the grid's brute force; returns the answer."""
    problem = parse_problem(doc)
    answer = tightest(problem, k, side)
    assert answer["confirmed"] and answer["kind"] == "rail_stroke" and answer["which"] == side
    b = answer["bound"]
    R1, r1, cell = _grid(doc, n)
    lo, hi, ok = _extremes(doc, R1, r1)
    for j, c in enumerate(doc["constraint"], 1):
        if c.get("min") is not None and not (j == k and side == "min"):
            ok &= lo >= c["min"] - 1e-9
        if c.get("max") is not None and not (j == k and side == "max"):
            ok &= hi <= c["max"] + 1e-9
    value = hi if side == "max" else -lo
    best = float(value[ok].min())
    g = b if side == "max" else -b
    # the true minimum is at most the grid's (plus what 1001 samples miss), and at
    # least the grid's minus what half a cell can hide
    assert best - lipschitz * cell <= g <= best + 1e-6, (g, best)
    # check on both sides of the bound, at the answer's design and on the grid
    d = answer["design"]
    moved = [dict(c) for c in doc["constraint"]]
    out, inn = 1e-6 * max(abs(b), 1.2), 1e-3
    moved[k - 1][side] = b + out if side == "max" else b - out
    assert check(parse_problem({**doc, "constraint": moved}), d["R1"], d["r1"])["feasible"]
    moved[k - 1][side] = b - inn if side == "max" else b + inn
    tighter = parse_problem({**doc, "constraint": moved})
    for x, y in zip(
        R1[ok][:: max(1, ok.sum() // 40)], r1[ok][:: max(1, ok.sum() // 40)], strict=True
    ):
        assert not check(tighter, float(x), float(y))["feasible"], (x, y)
    return answer


@pytest.mark.slow
def test_one_leg_max() -> None:
    """A negative tightest maximum: the step past it is absolute near zero."""
    doc = tomllib.loads(ONE_LEG)
    answer = _judge(doc, 1, "max", 101, 3.0)
    assert answer["bound"] < 0


@pytest.mark.slow
def test_one_leg_min_with_the_max_kept() -> None:
    doc = tomllib.loads(ONE_LEG)
    doc["constraint"][0]["min"] = -0.5
    answer = _judge(doc, 1, "min", 151, 3.0)
    assert answer["bound"] > -0.5


@pytest.mark.slow
@pytest.mark.parametrize("side", ["max", "min"])
def test_rail_example(side: str) -> None:
    """docs/examples/rail.toml (three legs, two segments; its box left out of the
    brute force's workspace and the problem's alike), the other bound kept."""
    doc = tomllib.loads(EXAMPLE.read_text())
    doc.pop("box")
    _judge(doc, 1, side, 121, 3.0)


@pytest.mark.slow
def test_another_rail_stroke_present() -> None:
    """Constraint 2's maximum tightened while constraint 1 (a minimum) stays as written."""
    doc = tomllib.loads(EXAMPLE.read_text())
    doc.pop("box")
    doc["constraint"] = [{"kind": "rail_stroke", "min": 1.5}, {"kind": "rail_stroke", "max": 2.3}]
    answer = _judge(doc, 2, "max", 121, 3.0)
    assert answer["constraint"] == 2


def test_no_design(capsys: pytest.CaptureFixture[str]) -> None:
    """The other constraint leaves no design: an answer, not an error."""
    doc = tomllib.loads(ONE_LEG)
    doc["constraint"] = [{"kind": "rail_stroke", "min": 5.0}, {"kind": "rail_stroke", "max": 6.0}]
    answer = tightest(parse_problem(doc), 2)
    assert answer["bound"] is None and answer["design"] is None and "no design" in answer["reason"]


@pytest.mark.slow
def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "one.toml"
    path.write_text(ONE_LEG, encoding="utf-8")
    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["kind"] == "rail_stroke" and answer["confirmed"] is True
    # orientation ranges (sliding.toml): one line naming the key
    sliding = EXAMPLE.parent / "sliding.toml"
    assert main(["tightest", str(sliding), "--constraint", "1"]) == 2
    err = capsys.readouterr().err
    assert "segment[1].euler_range_deg" in err and err.count("\n") == 1
    assert "Traceback" not in err


@pytest.mark.slow
@pytest.mark.parametrize("k", [1, 2])
def test_with_a_rail_speed(k: int) -> None:
    """A rail speed (checked at each design, drawn in the confirming regions)
    beside the rail stroke: tightest of either, against a grid brute force of the
    sampled rail coordinate and rail speed (gough_design.testing.sliding.rail_speeds);
    confirmed, and the design meets every constraint by check."""
    doc = tomllib.loads(EXAMPLE.read_text())
    doc.pop("box")
    doc["constraint"] = [
        {"kind": "rail_stroke", "min": 1.4, "max": 2.1},
        {"kind": "leg_velocity", "max": 0.5, "velocities": [[0.2, 0.1, 0.0]]},
    ]
    problem = parse_problem(doc)
    answer = tightest(problem, k)
    assert answer["confirmed"] is True  # the regions with the rail speed prove the bound
    d = answer["design"]
    assert check(problem, d["R1"], d["r1"])["feasible"]
    b = answer["bound"]
    R1, r1, cell = _grid(doc, 31)
    lo, hi, ok = _extremes(doc, R1, r1, n=401)
    speed = np.array([rail_speeds(doc, x, y, n=401)[0] for x, y in zip(R1, r1, strict=True)])
    if k == 1:
        ok &= (lo >= 1.4 - 1e-9) & (speed <= 0.5 + 1e-9)
        best = float(hi[ok].min())
    else:
        ok &= (lo >= 1.4 - 1e-9) & (hi <= 2.1 + 1e-9)
        best = float(speed[ok].min())
    # no grid design beats the answer by more than sampling misses
    assert b <= best + 1e-5, (b, best)
