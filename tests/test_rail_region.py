"""``rail_stroke`` regions (sliding robots) against dense sampling.

The truth: seed section 5's formulas alone (``D = OB_i - R1 u_i``,
``s = e.D -+ sqrt((e.D)^2 - |D|^2 + L^2)``, the rotation from SciPy), every
segment sampled at 1201 values of lambda (401 in the quick tests) and every box at
9^3 points (its
corners and faces included): a design is correct when every sampled pose is
reachable and its ``s`` within the range.  No engine code is used for it
(:mod:`gough_design.testing.sliding` imports no module of the package).

The answer is judged on a grid of designs: where it and the truth disagree
the design must lie within a small margin of the answer's boundary (the
tolerance, plus what sampling can miss); the answer must be GEOS-valid and
in the rectangle.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given
from numpy.typing import NDArray

from gough_design import correct_region
from gough_design.cli import main
from gough_design.load import parse_problem
from gough_design.testing.problems import SLIDING_RAIL_TOML
from gough_design.testing.sliding import (
    grid_disagreements,
    leg_frame,
    leg_lengths,
    piece_samples,
    rail_coordinate,
)
from gough_design.testing.strategies import sliding_stroke_problems

Array = NDArray[np.float64]
EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "rail.toml"

TOML = SLIDING_RAIL_TOML

#: branch -> (min, max): both bounds bind somewhere in the plane (and the reach)
BOUNDS = {"low": (-0.3, 0.4), "high": (1.4, 2.1)}


def _doc(branch: str, box: bool = False) -> dict:
    d = tomllib.loads(TOML)
    d["robot"]["rail_branch"] = branch
    lo, hi = BOUNDS[branch]
    d["constraint"][0].update({"min": lo, "max": hi})
    if box:
        d["box"] = [{"min": [-0.1, -0.1, 0.95], "max": [0.1, 0.05, 1.05], "euler_deg": [0, 3, 0]}]
    return d


def _truth(
    doc: dict, R1: Array, r1: Array, n: int = 1201, only: int | None = None
) -> NDArray[np.bool_]:
    """The sampled verdict at designs (N,), 100 designs at a time (bounded memory);
    ``only``: one leg (from 0)."""
    robot = doc["robot"]
    c = doc["constraint"][0]
    lo, hi = c.get("min", -np.inf), c.get("max", np.inf)
    lengths = leg_lengths(robot)
    ok = np.ones(R1.shape, bool)
    poses = piece_samples(doc, n, 9)
    for k in range(0, len(R1), 100):
        R, r = R1[k : k + 100], r1[k : k + 100]
        good = np.ones(R.shape, bool)
        for leg in range(len(lengths)) if only is None else [only]:
            u, v, e = leg_frame(robot, leg)
            for P, rot in poses:
                D = P[None] + r[:, None, None] * (rot @ v) - R[:, None, None] * u
                s, disc = rail_coordinate(D, e, lengths[leg], robot["rail_branch"])
                good &= np.all((disc >= 0) & (s >= lo) & (s <= hi), axis=1)
        ok[k : k + 100] = good
    return ok


def _judge(
    region, doc: dict, n: int, margin: float, samples: int = 1201, only: int | None = None
) -> tuple[int, int]:
    """Grid designs where answer and truth agree / disagree; every disagreement within
    ``margin`` of the answer's boundary.  Returns (correct designs, disagreements)."""

    def truth(R1: Array, r1: Array) -> NDArray[np.bool_]:
        return _truth(doc, R1, r1, samples, only)

    return grid_disagreements(region, doc, truth, n, margin)


@pytest.mark.parametrize("branch", sorted(BOUNDS))
def test_region_against_sampling(branch: str) -> None:
    doc = _doc(branch)
    problem = parse_problem(doc)
    tol = 1e-4 * problem.plane.diagonal
    region = correct_region(problem, tol)[None]
    assert region.is_valid and not region.is_empty
    assert shapely.box(*problem.plane.bounds).buffer(1e-12).contains(region)
    inside, _ = _judge(region, doc, 41, 3 * tol + 2e-4, samples=401)
    assert 0 < inside < 41 * 41  # the grid sees both verdicts


def test_per_leg_planes_against_sampling() -> None:
    doc = _doc("high")
    doc["robot"]["planes"] = "per_leg"
    problem = parse_problem(doc)
    tol = 1e-4 * problem.plane.diagonal
    regions = correct_region(problem, tol)
    assert sorted(regions) == [1, 2, 3]
    inside, _ = _judge(regions[3], doc, 41, 3 * tol + 2e-4, samples=401, only=2)
    assert 0 < inside < 41 * 41


@pytest.mark.slow
@pytest.mark.parametrize("branch", sorted(BOUNDS))
def test_region_with_a_box_against_sampling(branch: str) -> None:
    doc = _doc(branch, box=True)
    problem = parse_problem(doc)
    region = correct_region(problem)[None]  # the default tolerance, 1e-6 of the diagonal
    assert region.is_valid
    inside, _ = _judge(region, doc, 101, 2e-4)
    assert 0 < inside < 101 * 101


def test_near_the_reach_boundary() -> None:
    """Along r1 = 0.3 the sampled verdict of a reach-only problem (a stroke range
    wider than the rail's reach) changes at a design found here by bisection; the
    answer's boundary passes within the tolerance of it, and designs 3
    tolerances either side get the sampled verdict."""
    doc = tomllib.loads(TOML)
    doc["constraint"][0] = {"kind": "rail_stroke", "min": -3.0, "max": 3.0}
    problem = parse_problem(doc)
    r1 = 0.3
    R1s = np.linspace(0.5, 2.0, 301)
    verdict = _truth(doc, R1s, np.full(301, r1))
    assert verdict.any() and not verdict.all()
    k = int(np.nonzero(verdict[:-1] != verdict[1:])[0][0])
    a, b = R1s[k], R1s[k + 1]  # verdict(a) != verdict(b)
    va = verdict[k]
    for _ in range(40):
        mid = 0.5 * (a + b)
        if _truth(doc, np.array([mid]), np.array([r1]))[0] == va:
            a = mid
        else:
            b = mid
    edge = 0.5 * (a + b)
    tol = 1e-5 * problem.plane.diagonal
    region = correct_region(problem, tol)[None]
    assert region.boundary.distance(shapely.Point(edge, r1)) <= tol + 1e-7
    side = 1.0 if va else -1.0  # from inside to outside along R1
    assert region.contains(shapely.Point(edge - side * 3 * tol, r1))
    assert not region.contains(shapely.Point(edge + side * 3 * tol, r1))


def test_cli_region(tmp_path: Path) -> None:
    out = tmp_path / "r.geojson"
    assert main(["region", str(EXAMPLE), "-o", str(out), "--tolerance", "1e-3"]) == 0
    props = json.loads(out.read_text())["features"][0]["properties"]
    assert props["method"] == "certified contour"


@pytest.mark.slow
def test_cli_plot_and_levels(tmp_path: Path) -> None:
    png = tmp_path / "r.png"
    assert main(["plot", str(EXAMPLE), "-o", str(png), "--tolerance", "2e-4"]) == 0
    assert png.stat().st_size > 0
    levels = tmp_path / "l.png"
    args = ["plot", str(EXAMPLE), "-o", str(levels), "--levels", "1:2.0,2.1,2.2"]
    assert main([*args, "--tolerance", "1e-3"]) == 0
    assert levels.stat().st_size > 0


def test_levels_nest() -> None:
    """A looser max leaves a larger region, which holds the tighter one."""
    doc = _doc("high")
    areas = []
    for hi in (2.1, 2.3):
        doc["constraint"][0]["max"] = hi
        problem = parse_problem(doc)
        areas.append(correct_region(problem, 1e-4 * problem.plane.diagonal)[None])
    assert areas[1].buffer(1e-9).contains(areas[0]) and areas[1].area > areas[0].area


# --- random problems -----------------------------------------------------------------


#: A random sliding robot, one or two segments (and a box, half the time), a random
#: stroke range (both bounds or one).
RAIL_DOCS = sliding_stroke_problems(
    spread=0.2, box=0.15, share=0.5, least=0.1, one_sided=True, plane_R1=(0.3, 2.0)
)


@pytest.mark.slow
@given(RAIL_DOCS)
def test_random_rail_regions(doc: dict) -> None:
    problem = parse_problem(doc)
    tol = 1e-3 * problem.plane.diagonal
    region = correct_region(problem, tol)[None]
    assert region.is_valid
    _judge(region, doc, 25, 3 * tol + 2e-4, samples=301)


@pytest.mark.slow
def test_region_agrees_with_verify() -> None:
    """Designs of rail.toml (two segments and a box) at least 1e-3 from the answer's
    boundary: ``verify`` (interval enclosures, another engine) proves each verdict."""
    from gough_design import load_problem
    from gough_design.certify import verify

    problem = load_problem(EXAMPLE)
    region = correct_region(problem, 1e-4 * problem.plane.diagonal)[None]
    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for R1, r1 in zip(rng.uniform(0.5, 2.0, 400), rng.uniform(0.0, 1.0, 400), strict=True):
        point = shapely.Point(R1, r1)
        if region.boundary.distance(point) < 1e-3 or seen[region.contains(point)] >= 4:
            continue
        inside = bool(region.contains(point))
        answer = verify(problem, float(R1), float(r1), eps=1e-6)
        assert answer["verdict"] == ("feasible" if inside else "infeasible"), (R1, r1)
        seen[inside] += 1
    assert seen[True] and seen[False]


def test_an_orientation_range_is_refused_cleanly(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """One line, exit status 2, no traceback (``check`` and ``tightest`` on
    rail_stroke: tests/test_rail_check.py, tests/test_rail_tightest.py)."""
    # sliding.toml: a rail speed (which has a region now: tests/test_rail_speed_region.py)
    # on a segment with an orientation range, which has none: named, one line.
    sliding = EXAMPLE.parent / "sliding.toml"
    out = tmp_path / "r.geojson"
    assert main(["region", str(sliding), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "segment[1].euler_range_deg" in err and err.count("\n") == 1 and not out.exists()


@pytest.mark.slow
def test_plot_outlines_each_rail_constraint() -> None:
    """Two rail_stroke constraints (a min, a max): each gets its own outline in the
    plot, as the other kinds do, and their regions intersect to the problem's."""
    from matplotlib import pyplot as plt

    from gough_design.figures.region import figure

    doc = _doc("high")
    lo, hi = BOUNDS["high"]
    doc["constraint"] = [{"kind": "rail_stroke", "min": lo}, {"kind": "rail_stroke", "max": hi}]
    problem = parse_problem(doc)
    tol = 1e-4 * problem.plane.diagonal
    fig = figure(problem, tolerance=tol)
    outlines = [a for a in fig.axes[0].get_children() if a.get_gid() == "constraint-outline"]
    assert len(outlines) == 2
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[1:] == ["rail stroke s ≥ 1.4", "rail stroke s ≤ 2.1"]
    plt.close(fig)
    both = correct_region(problem, tol)[None]
    parts = [
        correct_region(parse_problem({**doc, "constraint": [c]}), tol)[None]
        for c in doc["constraint"]
    ]
    assert both.symmetric_difference(parts[0].intersection(parts[1])).area < 1e-6
