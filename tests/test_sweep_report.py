"""``choose`` on a problem file with ``[[sweep]]`` tables (``sweep_report``).

The truths are computed here: each grid point's problem is written by hand
(test_sweep's ``written_in``: the values replaced in the TOML text), its
region is ``region``'s, and its margin (the largest distance from a design
inside the region to its boundary, the rectangle's edges included) is taken
over a dense lattice of designs, not from the largest inscribed circle the
sweep uses; the design chosen at the best grid point must be what ``choose``
answers on that hand-written file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from test_cli import assert_one_line_error, run
from test_sweep import BOUNDS, SPACINGS, SWEEP, written_in

from gough_design.load import parse_problem
from gough_design.region import correct_region


def lattice_margin(text: str, m: int = 120) -> float:
    """The largest distance of an m x m lattice's designs inside the region to its boundary."""
    import tomllib

    problem = parse_problem(tomllib.loads(text))
    region = correct_region(problem)[None]
    x0, y0, x1, y1 = problem.plane.bounds
    xs, ys = np.meshgrid(np.linspace(x0, x1, m), np.linspace(y0, y1, m))
    xs, ys = xs.ravel(), ys.ravel()
    inside = shapely.contains_xy(region, xs, ys)
    if not inside.any():
        return -1.0
    edge = shapely.boundary(shapely.box(x0, y0, x1, y1))
    border = shapely.union(region.boundary, edge)
    points = shapely.points(xs[inside], ys[inside])
    return float(shapely.distance(points, border).max())


@pytest.mark.slow
def test_choose_on_a_sweep_file_chooses_at_the_grid_point_of_the_largest_margin(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "sweep.toml").write_text(SWEEP)
    status, out, err = run(capsys, "choose", tmp_path / "sweep.toml", "-o", tmp_path / "out")
    assert status == 0, err
    best = json.loads((tmp_path / "out" / "best.json").read_text())
    grid = [(s, b) for s in SPACINGS for b in BOUNDS]  # the last table fastest
    margins = [lattice_margin(written_in(s, b)) for s, b in grid]
    index = best["sweep"]["index"]
    assert index == int(np.argmax(margins)), (margins, best["sweep"])
    spacing, bound = grid[index]
    assert best["sweep"]["values"] == {
        "robot.base_pairs.half_spacing_deg": spacing,
        "constraint.1.max": bound,
    }
    assert best["sweep"]["grid_points"] == 4
    # The lattice's margin is below the true one by at most half a lattice diagonal.
    step = 2.0 / 119
    assert margins[index] <= best["sweep"]["margin"] + 1e-9
    assert best["sweep"]["margin"] <= margins[index] + step
    # The design: choose's answer on the hand-written file of that grid point.
    (tmp_path / "point.toml").write_text(written_in(spacing, bound))
    status, _, err = run(capsys, "choose", tmp_path / "point.toml", "-o", tmp_path / "one")
    assert status == 0, err
    alone = json.loads((tmp_path / "one" / "best.json").read_text())
    assert best["design"] == alone["design"]
    assert json.loads(out)["design"] == alone["design"]
    # The sweep's own files, and the report's section of its own.
    assert sorted(p.name for p in (tmp_path / "out" / "sweep").iterdir()) == [
        "best.json",
        "slices",
        "slices.csv",
        "slices.parquet",
        "sweep.json",
        "sweep.png",
        "sweep.svg",
    ]
    page = (tmp_path / "out" / "report.html").read_text()
    assert page.count("<h2>Sweep</h2>") == 1
    assert "alt='sweep'" in page
    assert f"<tr class='best'><td>{index}</td>" in page
    assert page.count("<tr class='best'>") == 1
    assert page.count("<tr") - page.count("<tr class='best'>") >= 4  # every grid point's row
    # A second run keeps the slices of the same file.
    status, _, err = run(capsys, "choose", tmp_path / "sweep.toml", "-o", tmp_path / "out")
    assert status == 0, err
    assert "(0 computed, 4 found done)" in err


def test_choose_on_a_sweep_file_from_stdin_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import io
    import sys

    buffer = io.BytesIO(SWEEP.encode())
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(buffer))
    status, out, err = run(capsys, "choose", "-", "-o", tmp_path / "out")
    assert status == 2
    assert out == ""
    assert_one_line_error(err, "PROBLEM", "[[sweep]]")
    assert not (tmp_path / "out").exists()


def test_a_sweep_section_is_left_out_without_sweep_tables() -> None:
    from gough_design.sweep_report import has_sweep_tables

    assert has_sweep_tables(SWEEP)
    assert not has_sweep_tables(SWEEP.replace("[[sweep]]", "# [[sweep]]"))


@pytest.mark.slow
def test_choose_with_no_design_leaves_no_earlier_choice_beside_its_sweep(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Review 21, 9: DIR/sweep replaced, the earlier problem's best.json and report kept."""
    choice_files = ["best.json", "maps.png", "nodes.csv", "pareto.png", "region.png"]
    choice_files += ["report.html", "robot.png"]
    out = tmp_path / "out"
    (tmp_path / "good.toml").write_text(SWEEP)
    status, _, err = run(capsys, "choose", tmp_path / "good.toml", "-o", out, "--nodes", "100")
    assert status == 0, err
    assert sorted(p.name for p in out.iterdir()) == sorted([*choice_files, "sweep"])
    # every grid point's region empty: a leg speed no design meets
    empty = SWEEP.replace(f"from = {BOUNDS[0]}\nto = {BOUNDS[1]}", "from = 0.001\nto = 0.002")
    assert empty != SWEEP
    (tmp_path / "empty.toml").write_text(empty)
    status, stdout, err = run(capsys, "choose", tmp_path / "empty.toml", "-o", out)
    assert status == 0, err
    assert json.loads(stdout)["design"] is None
    assert sorted(p.name for p in out.iterdir()) == ["sweep"]
    assert "removed the earlier choice's" in err
    sweep_best = json.loads((out / "sweep" / "best.json").read_text())
    assert sweep_best["index"] is None
    from gough_design.cli.choose import CHOICE_FILES  # the names the command removes

    assert sorted(CHOICE_FILES) == sorted(choice_files)


@pytest.mark.parametrize(("count", "word"), [(1, "1 parameter over"), (2, "2 parameters over")])
def test_the_sweep_section_counts_its_parameters_in_words(count: int, word: str) -> None:
    from gough_design.sweep_report import SweepPart, sweep_section

    values = {"robot.base_pairs.half_spacing_deg": 8, "constraint.1.max": 0.3}
    best = {"index": 0, "values": dict(list(values.items())[:count]), "margin": 0.1}
    header = ["index", *list(values)[:count], "area", "empty", "R1", "r1", "margin"]
    part = SweepPart(best, 4, "sweep", header, [["0", *["1"] * (len(header) - 1)]])
    page = sweep_section(part)
    assert word in page and "parameter(s)" not in page
