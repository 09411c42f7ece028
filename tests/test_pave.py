"""``pave``: inner boxes lie in the exact region, the exact region in inner + boundary.

The exact region comes from the conic engine (:func:`correct_region`), an
independent computation; its tolerance (1e-6 of the rectangle's diagonal)
is the only slack allowed.  Problems it cannot solve (orientation ranges,
twists) are checked against :func:`verify` at designs inside the boxes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings

from gough_design import (
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    ProblemError,
    correct_region,
    demo_problem,
)
from gough_design.certify import Paving, pave, verify
from gough_design.region import resolve_tolerance
from gough_design.testing.problems import HAND_MADE
from gough_design.testing.strategies import examples, problems


def _eps(problem: Problem, parts: int) -> float:
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    return max(x1 - x0, y1 - y0) / parts


def _boxes(paving: Paving, key: int | None, cls: str) -> np.ndarray:
    return np.array([b for b, c in paving[key] if c == cls], float).reshape(-1, 4)


def _assert_brackets(problem: Problem, paving: Paving) -> None:
    exact = correct_region(problem)
    tol = resolve_tolerance(problem, None)
    for key in problem.plane_keys:
        region = exact[key]
        inner = shapely.box(*_boxes(paving, key, "inner").T)
        boundary = shapely.box(*_boxes(paving, key, "boundary").T)
        grown = region.buffer(tol)
        assert all(shapely.contains(grown, inner)), key
        covered = shapely.union_all(np.concatenate([inner, boundary])).buffer(tol)
        assert region.difference(covered).area <= 1e-12, key
        # The boxes tile the rectangle: their areas add up to its area.
        all_boxes = np.array([b for b, _ in paving[key]])
        area = np.sum((all_boxes[:, 2] - all_boxes[:, 0]) * (all_boxes[:, 3] - all_boxes[:, 1]))
        (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
        assert math.isclose(area, (x1 - x0) * (y1 - y0), rel_tol=1e-12)
        outer = shapely.box(*_boxes(paving, key, "outer").T)
        assert not any(shapely.intersects(region.buffer(-tol), outer)), key


@pytest.mark.parametrize("name", sorted(HAND_MADE))
def test_hand_made_problems(name: str) -> None:
    problem = HAND_MADE[name]()
    _assert_brackets(problem, pave(problem, _eps(problem, 16)))


@settings(max_examples=examples(10))
@given(problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="some"))
def test_random_problems(problem: Problem) -> None:
    # correct_region misses a strip along an edge at a tiny non-zero bound such as
    # r1 = 7e-307 (up to 3e-5 high; check() and verify() call its designs correct):
    # reported, excluded here until fixed.
    assume(all(b == 0 or abs(b) > 1e-200 for b in problem.plane.bounds))
    _assert_brackets(problem, pave(problem, _eps(problem, 8)))


def test_geojson() -> None:
    problem = HAND_MADE["per_leg_planes"]()
    paving = pave(problem, _eps(problem, 8))
    fc = paving.to_geojson()
    assert fc["type"] == "FeatureCollection"
    legs = {f["properties"]["leg"] for f in fc["features"]}
    assert legs <= {1, 2, 3} and legs
    classes = {f["properties"]["class"] for f in fc["features"]}
    assert "outer" not in classes
    every = paving.to_geojson(include_outer=True)
    assert len(every["features"]) == sum(len(paving[k]) for k in paving)
    f = every["features"][0]
    assert f["type"] == "Feature" and f["geometry"]["type"] == "Polygon"
    ring = f["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5
    # counter-clockwise (RFC 7946): positive signed area
    xy = np.array(ring)
    assert np.sum(xy[:-1, 0] * xy[1:, 1] - xy[1:, 0] * xy[:-1, 1]) > 0
    shared = pave(demo_problem(), 0.5).to_geojson()
    assert {f["properties"]["leg"] for f in shared["features"]} == {None}


def test_mapping_and_progress() -> None:
    seen: list[float] = []
    paving = pave(demo_problem(), 0.25, progress=lambda share, text: seen.append(share))
    assert list(paving) == [None] and len(paving) == 1
    assert all(c in ("inner", "boundary", "outer") for _, c in paving[None])
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)


@pytest.mark.parametrize("eps", [0.0, -1.0, math.nan, math.inf])
def test_bad_eps(eps: float) -> None:
    with pytest.raises(ProblemError, match="eps"):
        pave(demo_problem(), eps)


def test_nothing_correct() -> None:
    p = dataclasses.replace(demo_problem(), constraints=(LegLength(max=0.01),))
    paving = pave(p, 0.5)
    assert paving.area(None, "inner") == 0.0 and paving.area(None, "boundary") == 0.0


def test_bound_equal_to_the_speed() -> None:
    """bound = |V| holds everywhere, with equality where the leg is along V: all inner."""
    p = dataclasses.replace(demo_problem(), constraints=(LegVelocity(0.4, [[0.0, 0.0, 0.4]]),))
    assert pave(p, 0.25).area(None, "inner") == 4.0


@pytest.mark.slow
def test_ranges_and_twists_agree_with_verify() -> None:
    """Designs of inner boxes verify feasible, of outer boxes infeasible."""
    from test_verify import _ranged_problem

    base = _ranged_problem()
    speed = base.constraints[0]
    problem = dataclasses.replace(
        base,
        constraints=(
            LegVelocity(0.5, speed.velocities, speed.twists),
            LegLength(0.6, 1.8),
            JointAngle("platform", [0, 0.2, 1], 60.0),
        ),
    )
    paving = pave(problem, _eps(problem, 16))
    rng = np.random.default_rng(3)
    counts = {"inner": 0, "outer": 0}
    for box, cls in paving[None]:
        if cls == "boundary" or counts[cls] >= 4:
            continue
        x0, y0, x1, y1 = box
        R1, r1 = rng.uniform(x0, x1), rng.uniform(y0, y1)
        want = "feasible" if cls == "inner" else "infeasible"
        assert verify(problem, R1, r1, eps=1e-4)["verdict"] == want, (box, cls)
        counts[cls] += 1
    assert counts["inner"] and counts["outer"]


# --- command line ------------------------------------------------------------------------


def test_cli_pave(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from gough_design.cli import main
    from gough_design.demo import DEMO_TOML

    problem = tmp_path / "demo.toml"
    problem.write_text(DEMO_TOML)
    out = tmp_path / "paving.geojson"
    assert main(["pave", str(problem), "--eps", "0.25", "-o", str(out)]) == 0
    fc = json.loads(out.read_text())
    assert fc["type"] == "FeatureCollection"
    assert {f["properties"]["class"] for f in fc["features"]} <= {"inner", "boundary"}
    err = capsys.readouterr().err
    assert "inner" in err and f"({len(fc['features'])} written: outer ones with --all)" in err
    assert main(["pave", str(problem), "--eps", "0.25", "-o", str(out), "--all"]) == 0
    every = json.loads(out.read_text())["features"]
    assert "outer" in {f["properties"]["class"] for f in every}
    assert f"; {len(every)} boxes;" in capsys.readouterr().err  # all of them written
    # Bad input writes nothing.
    bad = tmp_path / "bad.toml"
    bad.write_text(DEMO_TOML.replace("max = 0.32", "max = -1"))
    target = tmp_path / "none.geojson"
    assert main(["pave", str(bad), "--eps", "0.25", "-o", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "constraint[1].max" in err
    assert not target.exists() and sorted(p.name for p in tmp_path.iterdir()) == [
        "bad.toml",
        "demo.toml",
        "paving.geojson",
    ]
    assert main(["pave", str(problem), "--eps", "0", "-o", str(target)]) == 2
    assert main(["pave", str(problem), "--eps", "1", "-o", str(tmp_path / "no" / "x.geojson")]) == 2


def test_cli_pave_subprocess(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Once through ``python -m``: stdout carries the GeoJSON, stderr the summary."""
    import json
    import subprocess
    import sys

    from gough_design.demo import DEMO_TOML

    problem = tmp_path / "demo.toml"
    problem.write_text(DEMO_TOML)
    run = subprocess.run(
        [sys.executable, "-m", "gough_design", "pave", str(problem), "--eps", "0.5", "-o", "-"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["type"] == "FeatureCollection"
    assert "boxes" in run.stderr and "\r" not in run.stderr  # no bar off a terminal


def test_progress_bar() -> None:
    import io

    from gough_design.progress import ProgressBar

    stream = io.StringIO()
    with ProgressBar("pave", stream, delay=0.0, force=True) as bar:
        bar(0.25, "a")
        bar(1.0, "b")
    text = stream.getvalue()
    assert text.startswith("\rpave [") and "100.0%" in text and text.endswith("\n")
    quiet = io.StringIO()
    with ProgressBar("pave", quiet) as bar:
        bar(0.5)
    assert quiet.getvalue() == ""
