"""Sweeps: ``[robot] base_pairs``, ``[[sweep]]`` tables and ``gough-design sweep``.

The truth of every slice is ``region`` on a problem file written by the test
itself (the swept values replaced in the TOML text, not through the
engine's document), and the best node's margin is checked against a dense
sample of the region's points and their distances to its boundary.  The
cluster tests start a local dask cluster on 127.0.0.1 and close it; they
are slow (worker processes take seconds to start).
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from test_cli import assert_one_line_error, files_in, run

from gough_design import load_problem
from gough_design import sweep as sweep_module
from gough_design.demo import DEMO_TOML
from gough_design.errors import ArgumentError, ProblemError
from gough_design.load import parse_problem
from gough_design.region import correct_region
from gough_design.sweep import read_sweep, run_sweep

# The demo with its joints given as pairs (the same angles: -15, 15, 105, ...).
PAIRS = DEMO_TOML.replace(
    "base_angles_deg     = [-15, 15, 105, 135, 225, 255]",
    "base_pairs = {centres_deg = [0, 120, 240], half_spacing_deg = 15}",
).replace(
    "platform_angles_deg = [-45, 45, 75, 165, 195, 285]",
    "platform_pairs = {centres_deg = [0, 120, 240], half_spacing_deg = 45}",
)
assert PAIRS != DEMO_TOML

SPACINGS = (8, 22)
BOUNDS = (0.30, 0.36)
SWEEP = (
    PAIRS
    + f"""
[[sweep]]
key = "robot.base_pairs.half_spacing_deg"
values = {list(SPACINGS)}

[[sweep]]
key = "constraint.1.max"
from = {BOUNDS[0]}
to = {BOUNDS[1]}
steps = 2
"""
)


def written_in(spacing: float, bound: float) -> str:
    """The problem of one grid point, written by hand: the values replaced in the text."""
    text = PAIRS.replace("half_spacing_deg = 15", f"half_spacing_deg = {spacing}")
    return text.replace("max = 0.32", f"max = {bound}")


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


# --- base_pairs ---------------------------------------------------------------------------


def test_pairs_place_legs_at_centre_minus_and_plus_the_half_spacing() -> None:
    import tomllib

    problem = parse_problem(tomllib.loads(PAIRS))
    angles = np.radians([-15, 15, 105, 135, 225, 255])
    expected = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(6)])
    np.testing.assert_allclose(problem.robot.base_dirs, expected, atol=1e-15)
    angles = np.radians([-45, 45, 75, 165, 195, 285])
    expected = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(6)])
    np.testing.assert_allclose(problem.robot.platform_dirs, expected, atol=1e-15)


def test_pairs_of_another_count_than_the_base_name_the_platform_pairs() -> None:
    import tomllib

    text = PAIRS.replace(
        "centres_deg = [0, 120, 240], half_spacing_deg = 45",
        "centres_deg = [0, 120], half_spacing_deg = 45",
    )
    with pytest.raises(ProblemError) as info:
        parse_problem(tomllib.loads(text))
    assert info.value.key == "robot.platform_pairs"
    assert "4 platform joints for 6 base joints" in info.value.message


@pytest.mark.parametrize(
    ("robot", "key"),
    [
        (
            "base_angles_deg = [0, 1]\nbase_pairs = {centres_deg = [0], half_spacing_deg = 1}",
            "robot.base_pairs",
        ),
        ("base_pairs = {centres_deg = [0]}", "robot.base_pairs.half_spacing_deg"),
        ("base_pairs = {centres_deg = [], half_spacing_deg = 1}", "robot.base_pairs.centres_deg"),
        ("base_pairs = {centres = [0], half_spacing_deg = 1}", "robot.base_pairs.centres"),
        ("base_pairs = [0, 1]", "robot.base_pairs"),
        (
            "base_pairs = {centres_deg = [0], half_spacing_deg = nan}",
            "robot.base_pairs.half_spacing_deg",
        ),
    ],
)
def test_bad_pairs_name_the_key(robot: str, key: str) -> None:
    import tomllib

    text = DEMO_TOML.replace("base_angles_deg     = [-15, 15, 105, 135, 225, 255]", robot)
    text = text.replace("[-45, 45, 75, 165, 195, 285]", "[0, 1]")
    with pytest.raises(ProblemError) as info:
        parse_problem(tomllib.loads(text))
    assert info.value.key == key, str(info.value)


# --- bad sweeps ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("table", "needles"),
    [
        ('key = "robot.base_pairs.half_spacing"\nvalues = [1]', ["sweep[1].key", "half_spacing"]),
        ('key = "constraint.2.max"\nvalues = [1]', ["sweep[1].key", "index 2 out of range"]),
        ('key = "constraint.0.max"\nvalues = [1]', ["sweep[1].key", "index 0 out of range"]),
        ('key = "title"\nvalues = [1]', ["sweep[1].key", "not a number"]),
        ('key = "segment.1.from"\nvalues = [1]', ["sweep[1].key", "not a number"]),
        ('key = "segment.x.from"\nvalues = [1]', ["sweep[1].key", "an array"]),
        ('key = "constraint.1.max"\nvalues = []', ["sweep[1].values"]),
        ('key = "constraint.1.max"\nfrom = 1\nto = 2', ["sweep[1].steps"]),
        ('key = "constraint.1.max"\nvalues = [1]\nfrom = 1', ["sweep[1].from"]),
        ('key = "constraint.1.max"\nvalue = [1]', ["sweep[1].value"]),
        # a value the loader refuses: a speed bound <= 0 (checked before any cluster starts)
        ('key = "constraint.1.max"\nvalues = [0.3, -0.1]', ["constraint[1].max", "grid point 1"]),
        (
            'key = "robot.base_pairs.half_spacing_deg"\nvalues = [1, inf]',
            ["sweep[1].values[2]"],
        ),
    ],
)
def test_bad_sweep_is_one_line_naming_the_key_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], table: str, needles: list[str]
) -> None:
    problem = tmp_path / "p.toml"
    problem.write_text(PAIRS + "\n[[sweep]]\n" + table + "\n")
    out = tmp_path / "out"
    status, stdout, err = run(capsys, "sweep", problem, "-o", out)
    assert status == 2
    assert_one_line_error(err, *needles)
    assert not out.exists()
    assert files_in(tmp_path) == ["p.toml"]


def test_a_problem_without_sweep_tables_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem = tmp_path / "p.toml"
    problem.write_text(PAIRS)
    status, _, err = run(capsys, "sweep", problem, "-o", tmp_path / "out")
    assert status == 2
    assert_one_line_error(err, "sweep", "no [[sweep]] table")
    assert files_in(tmp_path) == ["p.toml"]


def test_region_reads_a_sweep_file_as_written(tmp_path: Path) -> None:
    """Other commands take the file as written; its [[sweep]] tables are checked, not used."""
    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    region = correct_region(load_problem(path))[None]
    truth = correct_region(parse_problem(__import__("tomllib").loads(DEMO_TOML)))[None]
    assert abs(region.area - truth.area) < 1e-12


# --- slices equal region ------------------------------------------------------------------


def _distance_sample(region: Any, n: int = 160) -> float:
    """The largest distance to the boundary over a dense grid of the region's points."""
    x0, y0, x1, y1 = region.bounds
    xs, ys = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    inside = shapely.contains_xy(region, pts[:, 0], pts[:, 1])
    d = shapely.distance(shapely.points(pts[inside]), region.boundary)
    return float(np.max(d))


@pytest.mark.slow
def test_each_slice_is_region_on_the_problem_with_the_values_written_in(tmp_path: Path) -> None:
    import geopandas

    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    sweep = read_sweep(path)
    out = tmp_path / "out"
    summary = run_sweep(sweep, out)
    assert (summary.size, summary.computed, summary.reused) == (4, 4, 0)
    rows = csv_rows(out / "slices.csv")
    frame = geopandas.read_parquet(out / "slices.parquet")
    assert len(rows) == len(frame) == 4
    assert frame.crs is None
    expected = [(s, b) for s in SPACINGS for b in BOUNDS]  # the last key varies fastest
    best_margin = -1.0
    for k, (spacing, bound) in enumerate(expected):
        one = tmp_path / f"point{k}.toml"
        one.write_text(written_in(spacing, bound))
        truth = correct_region(load_problem(one))[None]
        row = rows[k]
        assert int(row["index"]) == k
        assert float(row["robot.base_pairs.half_spacing_deg"]) == spacing
        assert math.isclose(float(row["constraint.1.max"]), bound, rel_tol=1e-12)
        geometry = frame.geometry.iloc[k]
        assert geometry.is_valid
        assert math.isclose(float(row["area"]), truth.area, rel_tol=1e-9, abs_tol=1e-12)
        assert math.isclose(frame["area"].iloc[k], truth.area, rel_tol=1e-9, abs_tol=1e-12)
        assert geometry.symmetric_difference(truth).area < 1e-9
        assert row["empty"] == ("true" if truth.is_empty else "false")
        if truth.is_empty:
            assert row["margin"] == "" and row["R1"] == ""
            continue
        # the best node: inside, its margin its distance to the boundary, and no sampled
        # point of the region lies farther from the boundary (beyond the sample's step)
        R1, r1, margin = float(row["R1"]), float(row["r1"]), float(row["margin"])
        assert truth.contains(shapely.Point(R1, r1))
        assert math.isclose(margin, truth.boundary.distance(shapely.Point(R1, r1)), rel_tol=1e-6)
        step = math.hypot(*np.subtract(truth.bounds[2:], truth.bounds[:2])) / 159
        sampled = _distance_sample(truth)
        assert sampled - step <= margin <= sampled + step
        best_margin = max(best_margin, margin)
    best = json.loads((out / "best.json").read_text())
    assert math.isclose(best["margin"], best_margin, rel_tol=1e-12)
    k = best["index"]
    assert best["values"] == {
        "robot.base_pairs.half_spacing_deg": expected[k][0],
        "constraint.1.max": pytest.approx(expected[k][1]),
    }
    assert best["check"]["feasible"] is True
    assert best["check"]["design"] == {"R1": best["design"]["R1"], "r1": best["design"]["r1"]}
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_per_leg_planes_give_one_row_per_plane_and_a_design_per_leg(tmp_path: Path) -> None:
    text = SWEEP.replace("half_spacing_deg = 45}", 'half_spacing_deg = 45}\nplanes = "per_leg"')
    path = tmp_path / "p.toml"
    path.write_text(
        text.replace("steps = 2", "steps = 1").replace(f"to = {BOUNDS[1]}", f"to = {BOUNDS[0]}")
    )
    out = tmp_path / "out"
    summary = run_sweep(read_sweep(path), out, figure=False)
    rows = csv_rows(out / "slices.csv")
    assert [(int(r["index"]), int(r["leg"])) for r in rows] == [
        (k, leg) for k in range(2) for leg in range(1, 7)
    ]
    for k, spacing in enumerate(SPACINGS):
        one = tmp_path / f"point{k}.toml"
        one.write_text(
            written_in(spacing, BOUNDS[0]).replace(
                "half_spacing_deg = 45}", 'half_spacing_deg = 45}\nplanes = "per_leg"'
            )
        )
        truth = correct_region(load_problem(one))
        for row in rows[6 * k : 6 * k + 6]:
            region = truth[int(row["leg"])]
            assert math.isclose(float(row["area"]), region.area, rel_tol=1e-9)
    best = summary.best
    k = best["index"]
    margins = [float(r["margin"]) for r in rows[6 * k : 6 * k + 6]]
    assert best["margin"] == min(margins)
    assert [d["leg"] for d in best["design"]] == list(range(1, 7))
    assert best["check"]["feasible"] is True


COMBINATION = """
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.5

[[sweep]]
key = "constraint.2.min"
values = [0.5, 2.0, 0.6]

[[sweep]]
key = "constraint.2.max"
values = [2.5, 1.5]
"""


def _snapshot(directory: Path) -> dict[str, tuple[int, bytes]]:
    """Every file under ``directory``: its mtime and bytes."""
    return {
        str(p.relative_to(directory)): (p.stat().st_mtime_ns, p.read_bytes())
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def test_a_grid_point_refused_by_a_combination_is_found_before_anything_is_written(
    tmp_path: Path,
) -> None:
    """min > max only where both swept values meet: every grid point is loaded first."""
    path = tmp_path / "p.toml"
    path.write_text(PAIRS + COMBINATION)
    sweep = read_sweep(path)
    with pytest.raises(ProblemError) as info:
        sweep_module.validate(sweep)
    assert "constraint[2]" in str(info.value)
    assert "grid point 3: constraint.2.min = 2.0, constraint.2.max = 1.5" in str(info.value)
    with pytest.raises(ProblemError, match="grid point 3:"):
        run_sweep(sweep, tmp_path / "out", figure=False)
    assert not (tmp_path / "out").exists()
    # beyond the full check's limit, the combinations of one table's axes are still loaded
    path.write_text(SWEEP + COMBINATION)  # 24 grid points, the combinations of one table 6
    with pytest.raises(ProblemError, match="constraint.2.min = 2.0, constraint.2.max = 1.5"):
        sweep_module.validate(read_sweep(path), limit=10)


@pytest.mark.parametrize("existing", [False, True])
def test_a_refused_sweep_leaves_the_directory_as_it_was(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], existing: bool
) -> None:
    """The reviewer's combo_mid.toml: into a DIR holding a whole sweep, and into a fresh one."""
    good = tmp_path / "good.toml"
    good.write_text(SWEEP)
    out = tmp_path / "out"
    if existing:
        run_sweep(read_sweep(good), out, figure=False)
    before = _snapshot(out) if existing else None
    bad = tmp_path / "bad.toml"
    bad.write_text(PAIRS + COMBINATION)
    status, stdout, err = run(capsys, "sweep", bad, "-o", out)
    assert status == 2 and stdout == ""
    assert_one_line_error(err, "constraint[2].max", "grid point 3:")
    if existing:
        assert _snapshot(out) == before
    else:
        assert not out.exists()


def test_a_grid_point_refused_mid_run_removes_the_runs_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A grid too large to load whole beforehand (here: a limit of one point): the refusal
    found as its grid point runs leaves no partial answer, and no DIR it created."""
    monkeypatch.setattr(sweep_module, "FULL_VALIDATION", 1)
    path = tmp_path / "p.toml"
    path.write_text(PAIRS + COMBINATION)
    sweep = read_sweep(path)
    sweep_module.validate(sweep)  # every value alone, and the last point, are fine
    with pytest.raises(ProblemError, match="grid point 3: constraint.2.min = 2.0"):
        run_sweep(sweep, tmp_path / "out", figure=False)
    assert not (tmp_path / "out").exists()


# --- paths: the problem's folder, absolutely ------------------------------------------------

WALK = "x,y,z,speed\n0,0,0,0.05\n0.1,0,0,0.05\n0.1,0.1,0.05,0.05\n"
ON_A_WALK = SWEEP.replace(
    "[[constraint]]",
    '[[trajectory]]\nfile = "walk.csv"\norigin = [0, 0, 1.0]\n\n[[constraint]]',
    1,
)


def on_a_walk(tmp_path: Path) -> Path:
    """A folder ``design`` holding ``p.toml`` (:data:`ON_A_WALK`) and its ``walk.csv``."""
    folder = tmp_path / "design"
    folder.mkdir()
    (folder / "walk.csv").write_text(WALK)
    (folder / "p.toml").write_text(ON_A_WALK)
    return folder


def test_a_relative_trajectory_is_read_by_a_worker_in_another_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What is shipped to a worker names the problem's folder absolutely (review 21, 1)."""
    folder = on_a_walk(tmp_path)
    monkeypatch.chdir(folder)
    sweep = read_sweep("p.toml")  # spelled relative to the client's folder
    assert Path(sweep.base).is_absolute() and Path(sweep.base) == folder.resolve()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the worker's folder
    record = sweep_module.compute_slice(sweep.data, sweep.base, sweep.axes, 0, None)
    assert "error" not in record, record
    # the truth: region on the grid point's file, written out by hand, read from its folder
    text = (
        ON_A_WALK.split("[[sweep]]")[0]
        .replace("max = 0.32", f"max = {BOUNDS[0]}")
        .replace("half_spacing_deg = 15", f"half_spacing_deg = {SPACINGS[0]}")
    )
    (folder / "point0.toml").write_text(text)
    truth = correct_region(load_problem(folder / "point0.toml"))[None]
    assert record["planes"][0]["area"] == pytest.approx(truth.area, rel=1e-12, abs=1e-15)


def test_resume_accepts_the_same_file_spelled_another_way(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``sweep p.toml`` then ``sweep /abs/p.toml --resume``: one sweep (review 21, 2)."""
    folder = on_a_walk(tmp_path)
    monkeypatch.chdir(folder)
    out = tmp_path / "out"
    seen = _counting(monkeypatch)

    def stop(count: int) -> None:
        if count == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(read_sweep("p.toml"), out, on_slice=stop, figure=False)
    seen.clear()
    for spelling in (folder / "p.toml", Path("../design/./p.toml")):
        summary = run_sweep(read_sweep(spelling), out, resume=True, figure=False)
        assert summary.reused + summary.computed == 4
    assert seen == [2, 3]
    # another trajectory file's bytes: another sweep
    (folder / "walk.csv").write_text(WALK.replace("0.1,0.1", "0.1,0.12"))
    with pytest.raises(ArgumentError, match="another sweep"):
        run_sweep(read_sweep("p.toml"), out, resume=True, figure=False)


# --- resume -------------------------------------------------------------------------------


def _counting(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count the grid points the engine computes (in this process)."""
    seen: list[int] = []
    real = sweep_module.compute_slice

    def counted(*args: Any) -> dict[str, Any]:
        seen.append(args[3])
        return real(*args)

    monkeypatch.setattr(sweep_module, "compute_slice", counted)
    return seen


def test_resume_computes_only_the_missing_grid_points(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    sweep = read_sweep(path)
    out = tmp_path / "out"
    seen = _counting(monkeypatch)

    def stop(count: int) -> None:
        if count == 2:
            raise KeyboardInterrupt  # the run stopped midway (Ctrl-C, a lost machine)

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, on_slice=stop, figure=False)
    assert seen == [0, 1]
    assert sorted(p.name for p in (out / "slices").iterdir()) == ["0.json", "1.json"]
    assert not (out / "slices.csv").exists()
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "slices").iterdir()}
    seen.clear()
    summary = run_sweep(sweep, out, resume=True, figure=False)
    assert seen == [2, 3]
    assert (summary.computed, summary.reused) == (2, 2)
    assert {n: (out / "slices" / n).stat().st_mtime_ns for n in kept} == kept
    resumed = (out / "slices.csv").read_text()
    # the same answers as one run from the start
    seen.clear()
    fresh = tmp_path / "fresh"
    run_sweep(sweep, fresh, figure=False)
    assert seen == [0, 1, 2, 3]
    assert (fresh / "slices.csv").read_text() == resumed
    # nothing missing: nothing computed
    seen.clear()
    assert run_sweep(sweep, out, resume=True, figure=False).computed == 0
    assert seen == []


def test_resume_refuses_the_slices_of_another_sweep(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    run_sweep(read_sweep(path), out, figure=False)
    path.write_text(SWEEP.replace("values = [8, 22]", "values = [8, 23]"))
    with pytest.raises(ArgumentError, match="another sweep") as raised:
        run_sweep(read_sweep(path), out, resume=True)
    # An API error names the parameter, not the command line's option.
    assert raised.value.field == "resume" and "--" not in str(raised.value)
    with pytest.raises(ArgumentError, match="another sweep"):
        run_sweep(read_sweep(path), out, resume=True, tolerance=1e-4)
    (out / "sweep.json").unlink()  # slices of no known sweep
    path.write_text(SWEEP)
    with pytest.raises(ArgumentError, match="another sweep"):
        run_sweep(read_sweep(path), out, resume=True)


def test_resume_of_another_sweep_names_the_option_on_the_command_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The command line says the engine's refusal in its own words: ``--resume``."""
    import contextlib

    from gough_design.cli import sweep as cli_sweep

    @contextlib.contextmanager
    def in_process(args: object):  # type: ignore[no-untyped-def]
        yield None  # no cluster: the slices computed in this process

    monkeypatch.setattr(cli_sweep, "cluster_client", in_process)
    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    run_sweep(read_sweep(path), out, figure=False)
    path.write_text(SWEEP.replace("values = [8, 22]", "values = [8, 23]"))
    before = sorted(p.name for p in (out / "slices").iterdir())
    status, _, err = run(capsys, "sweep", path, "-o", out, "--resume")
    assert status == 2
    assert_one_line_error(
        err,
        f"--resume: {out} holds the slices of another sweep",
        "--tolerance); run without --resume to start again",
    )
    assert sorted(p.name for p in (out / "slices").iterdir()) == before


def test_grid_points_follow_itertools_product() -> None:
    import itertools

    from gough_design.sweep_settings import Axis, grid_size, grid_values

    axes = [Axis("a", ("a",), (1, 2, 3)), Axis("b", ("b",), (0.5,)), Axis("c", ("c",), (7, 8))]
    expected = list(itertools.product(*(a.values for a in axes)))
    assert grid_size(axes) == len(expected) == 6
    assert [grid_values(axes, k) for k in range(6)] == expected
    with pytest.raises(IndexError):
        grid_values(axes, 6)


# --- on a cluster -------------------------------------------------------------------------


def _children() -> set[int]:
    """This process's children, less multiprocessing's resource tracker (it lives as long
    as this process, by design)."""
    import psutil

    out = set()
    for child in psutil.Process().children(recursive=True):
        try:
            if child.is_running() and "resource_tracker" not in " ".join(child.cmdline()):
                out.add(child.pid)
        except psutil.Error:
            pass
    return out


def _listening() -> set[tuple[str, int]]:
    """The TCP addresses this process listens on."""
    import psutil

    return {
        (c.laddr.ip, c.laddr.port)
        for c in psutil.Process().net_connections(kind="tcp")
        if c.status == psutil.CONN_LISTEN
    }


def test_other_commands_do_not_import_dask(tmp_path: Path) -> None:
    """dask, pyarrow and geopandas load with the sweep command only (start-up time)."""
    import subprocess
    import sys

    problem = tmp_path / "p.toml"
    problem.write_text(SWEEP)  # a sweep file, even: check reads it as written
    code = (
        "import sys\n"
        "from gough_design.cli import main\n"
        f"assert main(['check', {str(problem)!r}, '--R1', '1.8', '--r1', '0.3']) == 0\n"
        "print(sorted(m for m in ('dask', 'distributed', 'pyarrow', 'geopandas', 'pandas') "
        "if m in sys.modules))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(sweep_module.__file__).parents[1])}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout + done.stderr


@pytest.mark.slow
def test_a_worker_killed_mid_run_costs_only_its_tasks(tmp_path: Path) -> None:
    from gough_design.cli.sweep import local_client

    spacings = list(range(2, 26, 2))  # 12 x 2 = 24 grid points
    path = tmp_path / "p.toml"
    path.write_text(SWEEP.replace("values = [8, 22]", f"values = {spacings}"))
    sweep = read_sweep(path)
    out = tmp_path / "out"
    before = _children()
    ports = _listening()
    killed: list[int] = []
    with local_client(2) as client:
        assert all(ip == "127.0.0.1" for ip, _ in _listening() - ports)  # this machine only

        def kill(count: int) -> None:
            if count == 3:
                pids = client.run(os.getpid)  # worker address -> its process id
                busy = [a for a, keys in client.processing().items() if keys and a in pids]
                pid = int(pids[(busy or list(pids))[0]])
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        summary = run_sweep(sweep, out, client=client, on_slice=kill, window=8)
        assert killed
        assert killed[0] not in client.run(os.getpid).values()
    assert summary.computed == sweep.size == 24
    rows = csv_rows(out / "slices.csv")
    assert [int(r["index"]) for r in rows] == list(range(24))  # each grid point exactly once
    assert sorted(int(p.stem) for p in (out / "slices").iterdir()) == list(range(24))
    # the slices are the engine's in this process
    alone = tmp_path / "alone"
    run_sweep(sweep, alone, figure=False)
    assert (alone / "slices.csv").read_text() == (out / "slices.csv").read_text()
    deadline = time.monotonic() + 10
    while _children() - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _children() - before  # the cluster's processes are gone
    assert _listening() <= ports  # and its ports closed


# A second constraint whose swept min exceeds its max at every odd grid point.
REFUSED_AT_ODD_POINTS = """
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.5

[[sweep]]
key = "constraint.2.min"
values = [0.5, 3.0]
"""


def test_batches_cover_the_points_once_shrinking_to_single_points() -> None:
    """Guided batches: every grid point in one task, none over MAX_BATCH, the last ones single
    points (the workers finish together), far fewer tasks than points."""
    for points, threads in [(100, 2), (24, 2), (1, 4), (7, 1), (10_000, 8)]:
        sizes, remaining = [], points
        while remaining:
            sizes.append(sweep_module.batch_size(remaining, threads))
            remaining -= sizes[-1]
        assert sum(sizes) == points
        assert all(1 <= n <= sweep_module.MAX_BATCH for n in sizes)
        assert sizes == sorted(sizes, reverse=True)
        assert sizes[-1] == 1
        # the first share is about half the points spread over the threads
        assert sizes[0] == min(sweep_module.MAX_BATCH, math.ceil(points / (2 * threads)))
    assert len(sizes) < 10_000 / 20  # tasks, for 10^4 points


def test_a_batch_is_its_slices_and_stops_at_a_bad_grid_point(tmp_path: Path) -> None:
    text = SWEEP.replace("values = [8, 22]", "values = [8, 22, 12]") + REFUSED_AT_ODD_POINTS
    path = tmp_path / "p.toml"
    path.write_text(text)
    sweep = read_sweep(path)
    args = (sweep.data, sweep.base, sweep.axes)
    good = sweep_module.compute_batch(*args, [0, 2, 4], None)
    assert good == [
        {**sweep_module.compute_slice(*args, k, None), "seconds": r["seconds"]}
        for k, r in zip([0, 2, 4], good, strict=True)
    ]
    # grid point 3 has min = 3.0 > max: the batch ends with its error, 5 is not computed
    bad = sweep_module.compute_batch(*args, [2, 3, 5], None)
    assert [r["index"] for r in bad] == [2, 3]
    assert "error" not in bad[0] and "constraint[2]" in bad[1]["error"]
    assert "grid point 3:" in bad[1]["error"]


@pytest.mark.slow
def test_on_a_cluster_tasks_are_batches_and_each_worker_parses_the_file_once(
    tmp_path: Path,
) -> None:
    import dask

    from gough_design.cli.sweep import local_client

    spacings = list(range(2, 26, 2))  # 12 x 2 = 24 grid points
    path = tmp_path / "p.toml"
    path.write_text(SWEEP.replace("values = [8, 22]", f"values = {spacings}"))
    sweep = read_sweep(path)
    alone = tmp_path / "alone"
    run_sweep(sweep, alone, figure=False)

    class Counting:
        """The client, counting the tasks submitted through it."""

        def __init__(self, client: Any) -> None:
            self.client, self.tasks = client, 0
            self.batches: list[list[int]] = []

        def submit(self, *args: Any, **kwargs: Any) -> Any:
            self.tasks += 1
            if args[0] is sweep_module._batch_on_worker:
                self.batches.append(list(args[5]))
            return self.client.submit(*args, **kwargs)

        def __getattr__(self, name: str) -> Any:
            return getattr(self.client, name)

    with local_client(2) as client:
        counting = Counting(client)
        run_sweep(sweep, tmp_path / "out", client=counting, figure=False)
        assert 2 <= counting.tasks <= 24 // 2
        # each worker thread's first task is one grid point: the progress bar moves early
        assert [len(b) for b in counting.batches[:3]] == [1, 1, 6]
        assert sorted(k for b in counting.batches for k in b) == list(range(24))
        assert (tmp_path / "out" / "slices.csv").read_text() == (alone / "slices.csv").read_text()
        # the local cluster's workers run without the statistical profiler (no dashboard)
        profiling = client.run(lambda: dask.config.get("distributed.worker.profile.enabled"))
        assert list(profiling.values()) == [False, False]
        parsed = client.run(lambda: len(sweep_module._DOCUMENTS))
        assert sorted(parsed.values()) == [1, 1]  # both workers worked, each parsed once
        # nothing missing: no task
        batches = counting.tasks
        assert run_sweep(sweep, tmp_path / "out", client=counting, resume=True).computed == 0
        assert counting.tasks == batches
        # a document with no text (built in memory) travels as JSON: the same slices
        bare = sweep_module.Sweep(sweep.data, sweep.base, sweep.axes)
        run_sweep(bare, tmp_path / "bare", client=client, figure=False)
        assert (tmp_path / "bare" / "slices.csv").read_text() == (alone / "slices.csv").read_text()
        # a long file is parsed once by a task of its own, the batches its dependants
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(sweep_module, "INLINE_TEXT", 100)
            batches, counting.tasks = counting.tasks, 0
            run_sweep(sweep, tmp_path / "long", client=counting, figure=False)
            assert counting.tasks == batches + 1
        assert (tmp_path / "long" / "slices.csv").read_text() == (alone / "slices.csv").read_text()
        # a grid point refused on a worker ends the run with its key and the point
        bad = tmp_path / "bad.toml"
        bad.write_text(SWEEP + REFUSED_AT_ODD_POINTS)
        with pytest.raises(ProblemError) as info:
            run_sweep(read_sweep(bad), tmp_path / "badout", client=client, figure=False)
        # (whichever bad point's task ends first: one of the odd ones)
        point = re.search(r"\(at grid point (\d+): ", str(info.value))
        assert "constraint[2]" in str(info.value) and point and int(point[1]) % 2 == 1
        assert not (tmp_path / "badout" / "slices.csv").exists()


@pytest.mark.slow
def test_the_command_runs_on_a_local_cluster(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import geopandas

    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    status, stdout, err = run(capsys, "sweep", path, "-o", out, "--workers", "1")
    assert status == 0, err
    assert files_in(out) == [
        "best.json",
        "slices",
        "slices.csv",
        "slices.parquet",
        "sweep.json",
        "sweep.png",
        "sweep.svg",
    ]
    assert "4 grid points (4 computed)" in err
    alone = tmp_path / "alone"
    run_sweep(read_sweep(path), alone, figure=False)
    assert (alone / "slices.csv").read_text() == (out / "slices.csv").read_text()
    assert len(geopandas.read_parquet(out / "slices.parquet")) == 4
    # --resume, on a running scheduler this time: two slices gone, two computed
    from gough_design.cli.sweep import local_client

    (out / "slices" / "1.json").unlink()
    (out / "slices" / "3.json").unlink()
    with local_client(1) as client:
        address = client.scheduler.address
        status, _, err = run(capsys, "sweep", path, "-o", out, "--scheduler", address, "--resume")
    assert status == 0, err
    assert "(2 computed, 2 found done)" in err
    assert (alone / "slices.csv").read_text() == (out / "slices.csv").read_text()


def test_a_best_margin_set_by_a_cutting_edge_is_warned_of(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The demo's regions run into R1 = 0 (designs at R1 < 0 are correct too)."""
    from gough_design.cli.sweep import _warn_if_margin_is_the_rectangles

    path = tmp_path / "p.toml"
    text = SWEEP.replace("values = [8, 22]", "values = [5, 22]")
    path.write_text(text)
    out = tmp_path / "out"
    best = run_sweep(read_sweep(path), out, figure=False).best
    # R1 = 0 is the nearest boundary (the margin is a distance to the region's polygon,
    # whose edge on R1 = 0 may be a rounding off the line)
    assert best["design"]["R1"] == pytest.approx(best["margin"], rel=1e-12, abs=1e-15)
    # designs just across the edge are correct: the rectangle, not the constraints, cuts
    problem = load_problem(path)
    from gough_design import check

    assert check(problem, -1e-3, best["design"]["r1"])["feasible"]
    _warn_if_margin_is_the_rectangles(read_sweep(path), out, best)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "edge R1 = 0" in err and "enlarge" in err
    # the edge moved out of the way: no warning
    wide = text.replace("R1 = [0.0, 2.0]", "R1 = [-2.0, 2.0]")
    path.write_text(wide)
    best = run_sweep(read_sweep(path), tmp_path / "wide", figure=False).best
    _warn_if_margin_is_the_rectangles(read_sweep(path), tmp_path / "wide", best)
    assert capsys.readouterr().err == ""


# --- the command line's inputs ----------------------------------------------------------


@pytest.mark.parametrize(
    "address", ["localhost", "tcp://127.0.0.1:notaport", "http://127.0.0.1:8786", "tcp://h:70000"]
)
@pytest.mark.parametrize("command", ["sweep", "region"])
def test_a_malformed_scheduler_address_is_one_line_naming_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], address: str, command: str
) -> None:
    """Review 21, 5: a 53-line traceback and exit 1 before."""
    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    out = tmp_path / ("out" if command == "sweep" else "r.geojson")
    status, stdout, err = run(capsys, command, path, "-o", out, "--scheduler", address)
    assert status == 2 and stdout == ""
    assert_one_line_error(err, "--scheduler", repr(address), "tcp://HOST:PORT")
    assert files_in(tmp_path) == ["p.toml"]


def test_a_sweep_read_from_bytes_has_its_paths_from_the_working_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What ``sweep -`` reads: the bytes, the folder the current directory (absolute)."""
    (tmp_path / "walk.csv").write_text(WALK)
    monkeypatch.chdir(tmp_path)
    sweep = read_sweep("<stdin>", ON_A_WALK.encode())
    assert sweep.base == str(tmp_path.resolve()) and sweep.size == 4
    (tmp_path / "p.toml").write_text(ON_A_WALK)
    assert sweep.digest(None) == read_sweep("p.toml").digest(None)
    with pytest.raises(ProblemError, match="walk.csv"):
        monkeypatch.chdir(tmp_path.parent)
        read_sweep("<stdin>", ON_A_WALK.encode())


@pytest.mark.slow
def test_the_sweep_of_standard_input_reads_its_paths_from_the_working_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review 21, 6: ``sweep - -o DIR < p.toml`` as --help says; the same slices as the file."""
    import contextlib
    import io

    from gough_design.cli import sweep as cli_sweep

    @contextlib.contextmanager
    def in_process(args: object):  # type: ignore[no-untyped-def]
        yield None  # no cluster: the slices computed in this process

    monkeypatch.setattr(cli_sweep, "cluster_client", in_process)
    # the figure (a second or two) is not what this test is about
    monkeypatch.setattr("gough_design.figures.sweep.sweep_figure", lambda *args: None)
    monkeypatch.setattr("gough_design.figures.save.save_figure", lambda *args: None)
    (tmp_path / "walk.csv").write_text(WALK)
    (tmp_path / "p.toml").write_text(ON_A_WALK)
    monkeypatch.chdir(tmp_path)
    run_sweep(read_sweep("p.toml"), tmp_path / "file", figure=False)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(ON_A_WALK.encode())))
    status, _, err = run(capsys, "sweep", "-", "-o", "piped")
    assert status == 0, err
    assert (tmp_path / "piped" / "slices.csv").read_text() == (
        tmp_path / "file" / "slices.csv"
    ).read_text()


@pytest.mark.slow
def test_a_cluster_whose_workers_run_in_another_folder_reads_relative_trajectories(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review 21, 1, on a real cluster: its worker processes moved to another folder."""
    from gough_design.cli.sweep import local_client

    folder = on_a_walk(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(folder)
    sweep = read_sweep("p.toml")
    run_sweep(sweep, tmp_path / "alone", figure=False)
    with local_client(2) as client:
        client.run(os.chdir, str(elsewhere))
        assert set(client.run(os.getcwd).values()) == {str(elsewhere)}
        run_sweep(sweep, tmp_path / "out", client=client, figure=False)
    assert (tmp_path / "out" / "slices.csv").read_text() == (
        tmp_path / "alone" / "slices.csv"
    ).read_text()


# --- the best grid point is never a singular robot ---------------------------------------

#: Base and platform pairs of one half-spacing (10 deg): the natural symmetric choice, whose
#: J is singular at every pose (review 21, 4); 5 and 15 deg are regular.
SYMMETRIC = """
[robot]
base_pairs = {centres_deg = [0, 120, 240], half_spacing_deg = 10}
platform_pairs = {centres_deg = [60, 180, 300], half_spacing_deg = 10}

[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]

[[segment]]
from = [-0.1, -0.05, 1.0]
to = [0.1, 0.05, 1.05]

[[segment]]
from = [0.1, 0.05, 1.05]
to = [0.0, 0.15, 0.95]

[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.0

[[sweep]]
key = "robot.base_pairs.half_spacing_deg"
values = VALUES
"""


def _rank_ratio(robot: Any, R1: float, r1: float, segments: Any) -> float:
    """The smallest sigma_6 / sigma_1 of J = rows (n_i, CB_i x n_i) along the segments, by
    numpy's SVD (the contract's formulas, written here)."""
    worst = np.inf
    for s in segments:
        for t in np.linspace(0, 1, 7):
            P = s.start + t * (s.end - s.start)
            CB = (s.rotation @ (r1 * robot.platform_dirs).T).T
            AB = P + CB - R1 * robot.base_dirs
            n = AB / np.linalg.norm(AB, axis=1, keepdims=True)
            S = np.linalg.svd(np.hstack([n, np.cross(CB, n)]), compute_uv=False)
            worst = min(worst, S[5] / S[0])
    return float(worst)


def test_the_best_grid_point_is_never_a_singular_robot(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text(SYMMETRIC.replace("VALUES", "[5, 10, 15]"))
    out = tmp_path / "out"
    sweep = read_sweep(path)
    run_sweep(sweep, out, figure=False)
    rows = csv_rows(out / "slices.csv")
    margins = [float(r["margin"]) for r in rows]
    assert int(np.argmax(margins)) == 1  # 10 deg has the largest margin ...
    ratios = []
    for r in rows:  # ... and is singular: the truth from numpy, at each grid point's node
        spacing = r["robot.base_pairs.half_spacing_deg"]
        one = tmp_path / f"at{spacing}.toml"
        one.write_text(
            SYMMETRIC.split("[[sweep]]")[0].replace(
                "half_spacing_deg = 10}\nplatform", f"half_spacing_deg = {spacing}}}\nplatform"
            )
        )
        p = load_problem(one)
        ratios.append(_rank_ratio(p.robot, float(r["R1"]), float(r["r1"]), p.segments))
    assert ratios[1] < 1e-12 and min(ratios[0], ratios[2]) > 1e-4, ratios
    best = json.loads((out / "best.json").read_text())
    regular = [k for k in range(3) if ratios[k] > 1e-8]
    assert best["index"] == max(regular, key=lambda k: margins[k])
    assert best["singular"] == [1]
    warning = sweep_module.singular_warning(sweep, best)
    assert warning is not None and "singular robot" in warning
    assert warning.startswith("grid point 1: robot.base_pairs.half_spacing_deg = 10:")


@pytest.mark.slow
def test_choose_on_a_sweep_falls_back_to_the_best_regular_grid_point(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Review 21, 4: ``choose tr2.toml`` (10 and 15 deg) answered 'no design to propose'."""
    path = tmp_path / "p.toml"
    path.write_text(SYMMETRIC.replace("VALUES", "[10, 15]"))
    out = tmp_path / "ch"
    status, stdout, err = run(capsys, "choose", path, "-o", out, "--nodes", "200")
    assert status == 0, err
    design = json.loads(stdout)["design"]
    assert design is not None, err
    best = json.loads((out / "best.json").read_text())
    assert best["sweep"]["index"] == 1
    p = load_problem(path)  # 10 deg as written; the chosen design on 15 deg's robot:
    fifteen = tmp_path / "fifteen.toml"
    fifteen.write_text(
        SYMMETRIC.split("[[sweep]]")[0].replace(
            "half_spacing_deg = 10}\nplatform", "half_spacing_deg = 15}\nplatform"
        )
    )
    p = load_problem(fifteen)
    assert _rank_ratio(p.robot, design["R1"], design["r1"], p.segments) > 1e-8


def test_a_corrupt_slice_on_resume_is_one_line_and_nothing_after_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review 21, 8: the right line, then 'Exception ignored in ParquetWriter.__del__'."""
    import contextlib
    import gc
    import sys

    from gough_design.cli import sweep as cli_sweep

    @contextlib.contextmanager
    def in_process(args: object):  # type: ignore[no-untyped-def]
        yield None

    monkeypatch.setattr(cli_sweep, "cluster_client", in_process)
    ignored: list[Any] = []
    monkeypatch.setattr(sys, "unraisablehook", ignored.append)
    path = tmp_path / "p.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    run_sweep(read_sweep(path), out, figure=False)
    (out / "slices" / "2.json").write_text('{"index": 2, "plan')
    before = _snapshot(out)
    status, _, err = run(capsys, "sweep", path, "-o", out, "--resume")
    gc.collect()
    assert status == 2
    assert_one_line_error(err, "2.json", "not a slice file")
    assert ignored == []
    # the answers of the whole sweep kept (sweep.json rewritten, the same), no temporary file
    assert {k: v[1] for k, v in _snapshot(out).items()} == {k: v[1] for k, v in before.items()}


# --- the answers' shape -----------------------------------------------------------------


def test_grid_values_are_the_decimals_meant_and_integers_stay_integers(tmp_path: Path) -> None:
    """from/to/steps without float noise (0.36, not 0.36000000000000004) in every answer,
    integer axes int64 in the parquet file, no empty ``leg`` column for a shared plane."""
    from decimal import Decimal

    import pyarrow.parquet as pq

    text = SWEEP.replace("steps = 2", "steps = 4")
    path = tmp_path / "p.toml"
    path.write_text(text)
    sweep = read_sweep(path)
    lo, hi = Decimal(str(BOUNDS[0])), Decimal(str(BOUNDS[1]))
    meant = [float(lo + (hi - lo) * k / 3) for k in range(4)]  # exact decimal arithmetic
    assert meant == [0.3, 0.32, 0.34, 0.36]
    assert list(sweep.axes[1].values) == meant
    out = tmp_path / "out"
    removed: list[str] = []
    run_sweep(sweep, out, figure=False)
    for name in ("slices.csv", "best.json", "sweep.json"):
        written = (out / name).read_text()
        assert "0000000" not in written and "9999999" not in written, name
    rows = csv_rows(out / "slices.csv")
    assert [r["constraint.1.max"] for r in rows[:4]] == ["0.3", "0.32", "0.34", "0.36"]
    assert "leg" not in rows[0]
    table = pq.read_table(out / "slices.parquet")
    assert str(table.schema.field("robot.base_pairs.half_spacing_deg").type) == "int64"
    assert str(table.schema.field("constraint.1.max").type) == "double"
    assert "leg" not in table.schema.names
    assert table.column("robot.base_pairs.half_spacing_deg").to_pylist()[::4] == list(SPACINGS)
    # a run without --resume says, in one note, that it removes a complete set of slices
    run_sweep(sweep, out, figure=False, note=removed.append)
    assert removed == [f"removed the 8 slices of an earlier sweep in {out}"]
    removed.clear()
    run_sweep(sweep, out, figure=False, note=removed.append, resume=True)
    assert removed == []


@pytest.mark.slow
def test_a_local_cluster_says_nothing_when_another_holds_the_dashboard_port() -> None:
    """Review 21, polish: dask's 4-line 'Port 8787 is already in use' warning, gone."""
    import socket
    import warnings

    from gough_design.cli.sweep import local_client

    holder = socket.socket()
    try:
        try:
            holder.bind(("", 8787))  # as another cluster's dashboard does
            holder.listen()
        except OSError:
            pass  # held already by another process of this machine
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with local_client(1) as client:
                assert client.submit(sum, [1, 2]).result() == 3
                # the scheduler's HTTP routes on a free port of 127.0.0.1, whoever holds 8787
                server = client.cluster.scheduler.http_server
                assert (server.address, server.port != 8787) == ("127.0.0.1", True)
                # ... asked for a free port, not 8787 (whose refusal dask warns of)
                options = client.cluster.scheduler_spec["options"]
                assert options["dashboard_address"] == "127.0.0.1:0"
        assert [str(w.message) for w in caught if "in use" in str(w.message)] == []
    finally:
        holder.close()


@pytest.mark.slow
def test_the_local_clusters_workers_keep_glibcs_dynamic_mmap_threshold() -> None:
    """dask's nanny sets MALLOC_TRIM_THRESHOLD_ in its workers, which turns off glibc's
    dynamic mmap threshold: a 20,000-move region then took 11.3 s of CPU on a worker
    against 5.3 s in this process (CHANGELOG).  The local cluster's workers go without it,
    one BLAS/OpenMP thread each still."""
    from gough_design.cli.sweep import local_client

    def environment() -> tuple[str | None, str | None]:
        return os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS")

    with local_client(1) as client:
        assert list(client.run(environment).values()) == [(None, "1")]


def test_loading_a_large_grid_tells_its_progress(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text(SWEEP.replace("steps = 2", "steps = 300"))  # 600 grid points
    told: list[tuple[float, str]] = []
    sweep_module.validate(read_sweep(path), progress=lambda share, text: told.append((share, text)))
    assert told == [
        (256 / 600, "loaded 256/600 grid points"),
        (512 / 600, "loaded 512/600 grid points"),
    ]
