"""``region --workers/--scheduler``: the workspace in chunks, the region their intersection.

The truth: the brute-force verdict of test_relevance (every leg, segment and
velocity from the contract's formulas) at random designs away from the
boundary, and the one-process region, whose boundary the chunked one must
follow within the tolerance.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import shape
from test_cli import assert_one_line_error, run
from test_relevance import grid_verdict, walk_150

from gough_design import LegVelocity, Segment, correct_region
from gough_design.region import resolve_tolerance
from gough_design.split import chunk_problems, region_in_chunks


def test_chunks_cover_the_workspace_once_in_order() -> None:
    problem = walk_150()
    parts = list(chunk_problems(problem, 40))
    assert [len(p.segments) for p in parts] == [40, 40, 40, 30]
    assert [s for p in parts for s in p.segments] == list(problem.segments)
    assert [len(p.boxes) for p in parts] == [len(problem.boxes), 0, 0, 0]


@pytest.mark.slow
def test_the_chunked_region_is_the_region_within_the_tolerance() -> None:
    problem = walk_150()
    tol = resolve_tolerance(problem, None)
    whole = correct_region(problem)[None]
    chunked = region_in_chunks(problem, moves=75)[None]
    assert chunked.is_valid and not whole.is_empty
    assert shapely.hausdorff_distance(whole.boundary, chunked.boundary) <= tol
    assert abs(whole.area - chunked.area) <= tol * whole.length
    # the brute force agrees at designs farther than the tolerance from the boundary
    rng = np.random.default_rng(3)
    R1, r1 = rng.uniform(0, 2, 600), rng.uniform(0, 2, 600)
    far = shapely.distance(shapely.points(R1, r1), chunked.boundary) > 2 * tol
    truth = grid_verdict(problem, R1[far], r1[far])
    assert 20 < truth.sum() < far.sum() - 20
    inside = shapely.contains_xy(chunked, R1[far], r1[far])
    assert np.array_equal(inside, truth)


def test_a_chunk_without_path_speeds_still_counts() -> None:
    """along_path: the chunks of moves without a speed have only the fixed velocities."""
    problem = walk_150()
    segs = [
        Segment(s.start, s.end, s.euler_deg, speed=0.102 if k < 75 else None)
        for k, s in enumerate(problem.segments)
    ]
    problem = dataclasses.replace(
        problem,
        segments=tuple(segs),
        constraints=(LegVelocity(0.1, [[0.0, 0.0, 0.05]], along_path=True),),
    )
    parts = list(chunk_problems(problem, 50))
    assert all(s.speed is None for s in parts[2].segments)
    assert correct_region(parts[2])[None].area == 4.0  # the fixed velocity alone never binds
    tol = resolve_tolerance(problem, None)
    whole = correct_region(problem)[None]
    assert 0.05 < whole.area < 1.0  # the path speeds bind
    chunked = region_in_chunks(problem, moves=50)[None]
    assert shapely.hausdorff_distance(whole.boundary, chunked.boundary) <= tol
    assert abs(whole.area - chunked.area) <= tol * whole.length


def test_moves_without_a_cluster_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gough_design.demo import DEMO_TOML

    path = tmp_path / "p.toml"
    path.write_text(DEMO_TOML)
    status, _, err = run(capsys, "region", path, "-o", tmp_path / "r.geojson", "--moves", "10")
    assert status == 2
    assert_one_line_error(err, "--moves")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


def _walk_toml(path: Path) -> None:
    problem = walk_150()
    lines = [
        "[robot]",
        "base_angles_deg = [-15, 15, 105, 135, 225, 255]",
        "platform_angles_deg = [-45, 45, 75, 165, 195, 285]",
        "[plane]",
        "R1 = [0.0, 2.0]",
        "r1 = [0.0, 2.0]",
    ]
    for s in problem.segments:
        lines += [
            "[[segment]]",
            f"from = {s.start.tolist()}",
            f"to = {s.end.tolist()}",
            f"euler_deg = {s.euler_deg.tolist()}",
        ]
    lines += [
        "[[constraint]]",
        'kind = "leg_velocity"',
        "max = 0.32",
        "velocities = [[0.0, 0.0, 0.4]]",
        "[[constraint]]",
        'kind = "leg_length"',
        "min = 0.9",
        "max = 1.8",
    ]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.slow
def test_region_on_a_local_cluster_is_the_chunked_region(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gough_design import load_problem

    path = tmp_path / "walk.toml"
    _walk_toml(path)
    out = tmp_path / "r.geojson"
    status, _, err = run(capsys, "region", path, "-o", out, "--workers", "2", "--moves", "75")
    assert status == 0, err
    got = shape(json.loads(out.read_text())["features"][0]["geometry"])
    problem = load_problem(path)
    alone = region_in_chunks(problem, moves=75)[None]
    assert got.symmetric_difference(alone).area <= 1e-12
    tol = resolve_tolerance(problem, None)
    assert shapely.hausdorff_distance(got.boundary, correct_region(problem)[None].boundary) <= tol
