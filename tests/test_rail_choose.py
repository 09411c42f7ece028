"""``choose`` on a sliding robot (``rail_stroke``) against dense sampling.

The truth: seed section 5's formulas (``s = e.D -+ sqrt((e.D)^2 - |D|^2 +
L^2)``), SciPy's rotation, each segment sampled at 2001 values of lambda
and each box at 21^3 points (:mod:`gough_design.testing.sliding`, no package
code).  The chosen design's disc of radius ``margin``
(a little less) must hold only sampled-feasible designs, and a little more
than the margin away some design must fail (the margin is the distance to
the boundary, not a loose lower bound); the node features ``stroke`` (rail
travel) and ``reach`` (smallest discriminant) against their sampled values
at nodes; the Gough-robot features absent and said to be.
"""

from __future__ import annotations

import csv
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gough_design.choose import choose
from gough_design.cli import main
from gough_design.errors import ProblemError
from gough_design.load import parse_problem
from gough_design.testing.sliding import s_extremes

EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "rail.toml"


def _sampled(doc: dict, R1: float, r1: float) -> tuple[bool, float, float]:
    """(every pose in reach and every s in range, largest rail travel, smallest discriminant)."""
    ok, travel, reach = True, -np.inf, np.inf
    for leg in s_extremes(doc, R1, r1, 2001, 21):
        for c in doc["constraint"]:
            ok &= bool(c.get("min", -np.inf) <= leg["min"] and leg["max"] <= c.get("max", np.inf))
        ok &= bool(leg["disc"] >= 0)
        travel, reach = max(travel, leg["max"] - leg["min"]), min(reach, leg["disc"])
    return ok, travel, reach


@pytest.mark.slow
def test_choose_against_sampling() -> None:
    doc = tomllib.loads(EXAMPLE.read_text())
    problem = parse_problem(doc)
    c = choose(problem, nodes=300, objective="max:margin")
    k = c.best
    R1, r1 = float(c.R1[k, 0]), float(c.r1[k, 0])
    margin = float(c.columns["margin"][k])
    assert c.check["feasible"] and margin > 0.01
    assert _sampled(doc, R1, r1)[0]
    angles = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    inner = [
        _sampled(doc, R1 + 0.95 * margin * np.cos(a), r1 + 0.95 * margin * np.sin(a))
        for a in angles
    ]
    assert all(v[0] for v in inner)
    far = margin * 1.05 + 1e-4
    outer = [
        _sampled(doc, R1 + far * np.cos(a), r1 + far * np.sin(a))[0]
        for a in np.linspace(0, 2 * np.pi, 720)
    ]
    assert not all(outer)
    # the node features at a few nodes
    for j in np.linspace(0, len(c.R1) - 1, 5).astype(int):
        _, travel, reach = _sampled(doc, float(c.R1[j, 0]), float(c.r1[j, 0]))
        assert travel - 1e-12 <= c.columns["stroke"][j] <= travel + 1e-4
        assert reach - 1e-6 <= c.columns["reach"][j] <= reach + 1e-12
    assert not {"conditioning", "accuracy", "force"} & set(c.columns)
    assert c.columns["reach"][k] > 0


@pytest.mark.slow
def test_gough_features_refused_by_name() -> None:
    problem = parse_problem(tomllib.loads(EXAMPLE.read_text()))
    with pytest.raises(ProblemError, match="objective.*Gough-robot feature"):
        choose(problem, nodes=100, objective="conditioning")


@pytest.mark.slow
def test_cli_choose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["choose", str(EXAMPLE), "-o", str(out), "--nodes", "200"]) == 0
    err = capsys.readouterr().err
    assert "Gough-robot feature" in err  # the default objective: the margin instead
    with (out / "nodes.csv").open() as f:
        header = next(csv.reader(f))
    assert header[:5] == ["R1", "r1", "margin", "stroke", "reach"]
    assert "ratio_1_rail_stroke" in header and "conditioning" not in header
    import json

    best = json.loads((out / "best.json").read_text())
    assert any("sliding robot" in c for c in best["caveats"])
    assert best["check"]["feasible"] is True


def test_the_robot_figure_puts_the_base_joints_on_their_rails() -> None:
    """choose's robot.png: each A_i on its rail through R1 u_i, at the leg's length from B_i."""
    from gough_design.sliding_features import base_joints

    doc = tomllib.loads(EXAMPLE.read_text())
    problem = parse_problem(doc)
    R1, r1 = np.full(3, 0.97), np.full(3, 0.54)
    seg = doc["segment"][1]
    C = np.array(seg["from"], float)
    Rot = Rotation.from_euler("xyz", seg["euler_deg"], degrees=True).as_matrix()
    A = base_joints(problem, R1, r1, C, Rot)
    for i in range(3):
        a, b = (
            np.radians(doc["robot"]["base_angles_deg"][i]),
            np.radians(doc["robot"]["platform_angles_deg"][i]),
        )
        u = np.array([np.cos(a), np.sin(a), 0.0])
        B = C + Rot @ (0.54 * np.array([np.cos(b), np.sin(b), 0.0]))
        off = A[i] - 0.97 * u
        e = np.array(doc["robot"]["rail_dirs"][i], float)
        np.testing.assert_allclose(np.cross(off, e), 0.0, atol=1e-12)
        assert off @ e > 0  # the high branch: above
        np.testing.assert_allclose(np.linalg.norm(A[i] - B), 1.2, rtol=1e-12)
