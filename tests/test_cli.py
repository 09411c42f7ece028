"""The command line, in process through ``main(argv)`` and once as a real process."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import shapely
from shapely.geometry import shape

# tests/ is on sys.path (pytest puts it there: it has no __init__.py); the small
# problems and the bad-input table live in test_load.
from test_load import (
    ANGLE,
    BOX,
    LENGTH,
    ROBOT,
    SEGMENT,
    VELOCITY,
    bad_input_params,
    problem_text,
    write,
)

import gough_design
from gough_design import UnsupportedError, cli, load_problem
from gough_design import region as region_module
from gough_design.cli import COMMANDS, build_parser, exact, main, shared
from gough_design.cli.shared import Command
from gough_design.region import correct_region

ALL_KINDS = problem_text(workspace=SEGMENT + BOX, constraints=VELOCITY + LENGTH + ANGLE)
PER_LEG = problem_text(robot=ROBOT + 'planes = "per_leg"\n')


def run(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(err: str, *needles: str) -> None:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert err.endswith("\n")
    assert lines[0].startswith("gough-design: error: ")
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0]


def files_in(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


# --- region -------------------------------------------------------------------------


def test_region_writes_geojson_matching_the_region(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem_path = write(tmp_path, problem_text())
    out = tmp_path / "region.geojson"
    status, stdout, stderr = run(capsys, "region", problem_path, "-o", out, "--tolerance", "1e-4")
    assert status == 0
    assert stdout == ""
    # One line, and the rectangle-edge warning (this region meets the edge).
    lines = [line for line in stderr.splitlines() if "warning" not in line]
    assert len(lines) == 1 and "area" in stderr and str(out) in stderr
    fc = json.loads(out.read_text(encoding="utf-8"))
    assert fc["type"] == "FeatureCollection"
    [feature] = fc["features"]
    assert feature["type"] == "Feature"
    assert feature["geometry"]["type"] in ("Polygon", "MultiPolygon")
    assert feature["properties"]["leg"] is None
    assert feature["properties"]["tolerance"] == 1e-4
    region = correct_region(load_problem(problem_path), tolerance=1e-4)[None]
    assert feature["properties"]["area"] == pytest.approx(region.area, rel=1e-12)
    drawn = shape(feature["geometry"])
    assert drawn.area == pytest.approx(region.area, rel=1e-9)
    assert shapely.symmetric_difference(drawn, region).area < 1e-9
    assert files_in(tmp_path) == ["problem.toml", "region.geojson"]


def test_region_per_leg_has_one_feature_per_leg(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, stderr = run(capsys, "region", write(tmp_path, PER_LEG), "-o", tmp_path / "r.json")
    assert status == 0
    assert "leg 1" in stderr and "leg 3" in stderr
    fc = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    assert [f["properties"]["leg"] for f in fc["features"]] == [1, 2, 3]


def test_region_to_stdout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, stdout, stderr = run(capsys, "region", write(tmp_path, problem_text()), "-o", "-")
    assert status == 0
    assert json.loads(stdout)["type"] == "FeatureCollection"
    assert "standard output" in stderr
    assert files_in(tmp_path) == ["problem.toml"]


def test_empty_region_is_empty_multipolygon(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    impossible = '[[constraint]]\nkind = "leg_length"\nmax = 0.01\n'
    path = write(tmp_path, problem_text(constraints=impossible))
    status, _, _ = run(capsys, "region", path, "-o", tmp_path / "r.geojson")
    assert status == 0
    feature = json.loads((tmp_path / "r.geojson").read_text())["features"][0]
    assert feature["geometry"] == {"type": "MultiPolygon", "coordinates": []}
    assert feature["properties"]["area"] == 0.0


# --- check --------------------------------------------------------------------------

POSE_KEYS = ({"segment", "lambda"}, {"box", "point"})


def assert_pose(pose: dict[str, Any]) -> None:
    assert set(pose) in POSE_KEYS
    if "box" in pose:
        assert len(pose["point"]) == 3


def test_check_json_has_the_contract_keys(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, ALL_KINDS)
    status, stdout, stderr = run(capsys, "check", path, "--R1", "0.8", "--r1", "0.6", "--json")
    assert status == 0 and stderr == ""
    answer = json.loads(stdout)
    assert {"feasible", "constraints"} <= set(answer)
    assert isinstance(answer["feasible"], bool)
    velocity, length, angle = answer["constraints"]
    assert velocity["kind"] == "leg_velocity"
    assert {"ok", "max_speed", "max_ratio", "leg", "pose"} <= set(velocity)
    assert length["kind"] == "leg_length"
    assert {"ok", "min_length", "max_length", "min_leg", "min_pose", "max_leg", "max_pose"} <= set(
        length
    )
    assert angle["kind"] == "joint_angle"
    assert {"ok", "max_angle_deg", "leg", "pose"} <= set(angle)
    for row in (velocity, angle):
        assert 1 <= row["leg"] <= 3
        assert_pose(row["pose"])
    assert_pose(length["min_pose"])
    assert_pose(length["max_pose"])
    assert answer["feasible"] == all(r["ok"] for r in answer["constraints"])
    # max_ratio is max_speed over the bound (one bound for all legs here)
    assert velocity["max_ratio"] == pytest.approx(velocity["max_speed"] / 0.5, rel=1e-12)


def test_check_table_prints_the_design_to_every_digit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A new user could not paste "R1 = 1016" back for 1016.2432 (4 digits).
    path = write(tmp_path, ALL_KINDS)
    status, stdout, _ = run(capsys, "check", path, "--R1", "0.81234567", "--r1", "0.6")
    assert status == 0
    assert stdout.startswith("design R1 = 0.81234567, r1 = 0.6: ")


def test_check_table_one_row_per_constraint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, ALL_KINDS)
    status, stdout, _ = run(capsys, "check", path, "--R1", "0.8", "--r1", "0.6")
    assert status == 0
    lines = stdout.splitlines()
    assert lines[0].startswith("design R1 = 0.8, r1 = 0.6: ")
    assert lines[1].split() == ["#", "kind", "ok", "worst", "leg", "pose"]
    assert [line.split()[1] for line in lines[2:]] == ["leg_velocity", "leg_length", "joint_angle"]
    assert len(lines) == 5


def test_check_exits_0_for_an_infeasible_design(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    impossible = '[[constraint]]\nkind = "leg_length"\nmax = 0.01\n'
    path = write(tmp_path, problem_text(constraints=impossible))
    status, stdout, _ = run(capsys, "check", path, "--R1", "1", "--r1", "1", "--json")
    assert status == 0
    assert json.loads(stdout)["feasible"] is False
    status, stdout, _ = run(capsys, "check", path, "--R1", "1", "--r1", "1")
    assert status == 0 and "NOT feasible" in stdout


def test_check_per_leg_values(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, PER_LEG)
    status, stdout, _ = run(capsys, "check", path, "--R1", "0.5,0.6,0.7", "--r1=-0.1", "--json")
    assert status == 0
    assert json.loads(stdout)["design"] == {"R1": [0.5, 0.6, 0.7], "r1": [-0.1, -0.1, -0.1]}


@pytest.mark.parametrize(
    ("text", "R1", "needle"),
    [
        (PER_LEG, "0.5,0.6", "--R1: 2 values for 3 legs"),
        (problem_text(), "0.5,0.6,0.7", "--R1: 3 values for a shared design plane"),
        (problem_text(), "abc", "argument --R1"),
        (problem_text(), "nan", "argument --R1"),
        (problem_text(), "0.5,,0.6", "argument --R1"),
    ],
    ids=["per-leg-count", "shared-list", "not-a-number", "nan", "empty-item"],
)
def test_check_bad_design_values(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, R1: str, needle: str
) -> None:
    status, stdout, stderr = run(capsys, "check", write(tmp_path, text), f"--R1={R1}", "--r1", "1")
    assert status == 2 and stdout == ""
    assert_one_line_error(stderr, needle)


@pytest.mark.parametrize(
    ("text", "R1"),
    [(PER_LEG, "0.5,0.6"), (problem_text(), "0.5,0.6,0.7")],
    ids=["per-leg", "shared"],
)
def test_design_counts_checked_in_one_place(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, R1: str
) -> None:
    """``check``, ``verify`` and ``plot --workspace`` refuse a wrong count in the same words."""
    path = write(tmp_path, text)
    design = [f"--R1={R1}", "--r1", "0.5"]
    figure = ["-o", tmp_path / "w.png", "--workspace"]
    errors = []
    for argv in (["check", path], ["verify", path], ["plot", path, *figure]):
        status, stdout, stderr = run(capsys, *argv, *design)
        assert status == 2 and stdout == ""
        assert_one_line_error(stderr, "--R1: ")
        errors.append(stderr)
    assert errors[0] == errors[1] == errors[2]
    assert files_in(tmp_path) == ["problem.toml"]


# --- plot ---------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_plot_writes_a_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], suffix: str
) -> None:
    out = tmp_path / f"figure{suffix}"
    status, _, stderr = run(
        capsys,
        "plot",
        write(tmp_path, problem_text()),
        "-o",
        out,
        "--conics",
        "--tolerance",
        "1e-3",
    )
    assert status == 0, stderr
    magic = b"\x89PNG" if suffix == ".png" else b"<?xml"
    assert out.read_bytes().startswith(magic)
    assert files_in(tmp_path) == sorted(["problem.toml", out.name])


def test_plot_draws_a_paving_written_by_pave(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    problem = write(tmp_path, problem_text())
    paving = tmp_path / "paving.geojson"
    status, _, stderr = run(capsys, "pave", problem, "--eps", "0.1", "--all", "-o", paving)
    assert status == 0, stderr
    boxes = json.loads(paving.read_text())["features"]
    seen: dict[str, Any] = {}
    from gough_design.figures import region as plotting

    real = plotting.figure
    monkeypatch.setattr(
        plotting, "figure", lambda problem, **kw: (seen.update(kw), real(problem, **kw))[1]
    )
    out = tmp_path / "paving.png"
    status, _, stderr = run(capsys, "plot", problem, "--paving", paving, "-o", out)
    assert status == 0, stderr
    assert out.read_bytes().startswith(b"\x89PNG")
    assert seen["regions"] is None
    drawn = [box for key in seen["paving"] for box in seen["paving"][key]]
    assert len(drawn) == len(boxes)
    assert {cls for _, cls in drawn} == {f["properties"]["class"] for f in boxes}


def test_plot_rejects_a_file_that_is_not_a_paving(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "FeatureCollection"}')
    out = tmp_path / "x.png"
    status, _, stderr = run(
        capsys, "plot", write(tmp_path, problem_text()), "--paving", bad, "-o", out
    )
    assert status == 2
    assert len(stderr.strip().splitlines()) == 1 and "bad.geojson" in stderr
    assert not out.exists()


def test_plot_calls_figure_with_regions_and_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib

    from gough_design.figures import region as plotting

    seen: dict[str, Any] = {}
    real = plotting.figure

    def spy(problem: Any, **options: Any) -> Any:
        seen.update(options, backend=matplotlib.get_backend())
        return real(problem, **options)

    monkeypatch.setattr(plotting, "figure", spy)
    path = write(tmp_path, problem_text())
    status, _, _ = run(capsys, "plot", path, "-o", tmp_path / "f.svg", "--tolerance", "0.01")
    assert status == 0
    assert seen["conics"] is False and seen["tolerance"] == 0.01
    assert seen["backend"].lower() == "agg"
    region = correct_region(load_problem(path), tolerance=0.01)[None]
    assert seen["regions"][None].equals(region)


def test_plot_unknown_suffix_fails_before_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def never(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("computed a region for an unwritable figure")

    monkeypatch.setattr(region_module, "correct_region", never)
    path = write(tmp_path, problem_text())
    status, _, stderr = run(capsys, "plot", path, "-o", tmp_path / "figure.jpg")
    assert status == 2
    assert_one_line_error(stderr, "figure.jpg", "unknown figure format '.jpg'")
    assert files_in(tmp_path) == ["problem.toml"]


# --- demo ---------------------------------------------------------------------------


def test_demo_writes_problem_region_and_figure_in_default_dir(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    status, stdout, stderr = run(capsys, "demo")
    assert status == 0, stderr
    directory = tmp_path / "gough-design-demo"
    assert files_in(directory) == ["demo.png", "demo.toml", "region.geojson"]
    assert (directory / "demo.png").read_bytes().startswith(b"\x89PNG")
    assert "gough-design-demo/demo.png" in stdout
    assert "area" in stdout and " s" in stdout
    # The written problem is the demo, and the region file answers it.
    problem = load_problem(directory / "demo.toml")
    assert problem.title == gough_design.demo_problem().title
    fc = json.loads((directory / "region.geojson").read_text())
    assert fc["features"][0]["properties"]["area"] == pytest.approx(
        correct_region(problem)[None].area, rel=1e-12
    )
    # Again into an explicit, nested directory: created, and rerunning overwrites.
    status, stdout, _ = run(capsys, "demo", "-o", tmp_path / "a" / "b")
    assert status == 0
    assert files_in(tmp_path / "a" / "b") == ["demo.png", "demo.toml", "region.geojson"]


def test_demo_into_a_file_fails_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "taken").write_text("x")
    status, _, stderr = run(capsys, "demo", "-o", tmp_path / "taken")
    assert status == 2
    assert_one_line_error(stderr, "taken", "cannot create directory")
    assert (tmp_path / "taken").read_text() == "x"


# --- bad input: the contract's list -----------------------------------------------------


@pytest.mark.parametrize(("text", "key"), bad_input_params())
def test_bad_input_is_one_line_exit_2_and_no_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, key: str
) -> None:
    problem_path = write(tmp_path, text)
    out = tmp_path / "region.geojson"
    status, stdout, stderr = run(capsys, "region", problem_path, "-o", out)
    assert status == 2
    assert stdout == ""
    assert_one_line_error(stderr, f"gough-design: error: {problem_path}: ", key)
    assert not out.exists()
    assert files_in(tmp_path) == ["problem.toml"]  # no temporary file either


@pytest.mark.parametrize("command", ["check", "plot"])
def test_bad_input_in_other_commands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    path = write(tmp_path, problem_text(constraints=VELOCITY.replace("0.5", "-1")))
    extra = ["--R1", "1", "--r1", "1"] if command == "check" else ["-o", tmp_path / "f.png"]
    status, stdout, stderr = run(capsys, command, path, *extra)
    assert status == 2 and stdout == ""
    assert_one_line_error(stderr, f"{path}: constraint[1].max: ")
    assert files_in(tmp_path) == ["problem.toml"]


def test_missing_problem_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing.toml"
    status, _, stderr = run(capsys, "region", missing, "-o", tmp_path / "r.geojson")
    assert status == 2
    # The file is named once: the key of a read error is the file itself.
    assert_one_line_error(stderr, f"gough-design: error: {missing}: cannot read")
    assert stderr.count(str(missing)) == 1
    assert files_in(tmp_path) == []


# --- usage errors, output errors, interrupts ---------------------------------------------


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], "COMMAND"),
        (["tesselate"], "invalid choice"),
        (["region", "p.toml"], "-o"),
        (["region", "p.toml", "-o", "r.geojson", "--tolerance", "-1"], "--tolerance"),
        (["region", "p.toml", "-o", "r.geojson", "--tolerance", "0"], "--tolerance"),
        (["region", "p.toml", "-o", "r.geojson", "--tolerance", "nan"], "--tolerance"),
        (["region", "p.toml", "-o", "r.geojson", "--tolerance", "fine"], "--tolerance"),
        (["region", "p.toml", "-o", "r.geojson", "--tol", "1"], "--tol"),
        (["check", "p.toml", "--R1", "1"], "--r1"),
        (["plot", "p.toml", "-o", "f.png", "--colour"], "--colour"),
    ],
    ids=[
        "no-command",
        "unknown-command",
        "missing-output",
        "negative-tolerance",
        "zero-tolerance",
        "nan-tolerance",
        "word-tolerance",
        "abbreviated-option",
        "missing-r1",
        "unknown-option",
    ],
)
def test_usage_errors(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argv: list[str],
    needle: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    write(tmp_path, problem_text(), "p.toml")
    status, stdout, stderr = run(capsys, *argv)
    assert status == 2 and stdout == ""
    assert_one_line_error(stderr, needle)
    assert files_in(tmp_path) == ["p.toml"]


def test_version_and_help(capsys: pytest.CaptureFixture[str]) -> None:
    status, stdout, _ = run(capsys, "--version")
    assert status == 0 and stdout == f"gough-design {gough_design.__version__}\n"
    status, stdout, _ = run(capsys, "--help")
    assert status == 0
    for command in ("region", "check", "plot", "demo"):
        assert command in stdout
    status, stdout, _ = run(capsys, "check", "--help")
    assert status == 0 and "--R1" in stdout and "whether or not" in stdout


@pytest.mark.parametrize("where", ["missing-dir", "is-a-dir"])
def test_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str) -> None:
    path = write(tmp_path, problem_text())
    out = tmp_path / "nowhere" / "r.geojson" if where == "missing-dir" else tmp_path
    status, _, stderr = run(capsys, "region", path, "-o", out)
    assert status == 2
    assert_one_line_error(stderr, str(out), "cannot write")
    assert stderr.count(str(path)) == 0  # an output error names the output, not the problem
    assert files_in(tmp_path) == ["problem.toml"]


def test_keyboard_interrupt_exits_130_quietly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(region_module, "correct_region", interrupted)
    path = write(tmp_path, problem_text())
    status, stdout, stderr = run(capsys, "region", path, "-o", tmp_path / "r.geojson")
    assert (status, stdout, stderr) == (130, "", "")
    assert files_in(tmp_path) == ["problem.toml"]


def test_unsupported_problem_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def unsupported(*args: Any, **kwargs: Any) -> Any:
        raise UnsupportedError("robot: a degenerate robot this version cannot solve\n(sorry)")

    monkeypatch.setattr(region_module, "correct_region", unsupported)
    path = write(tmp_path, problem_text())
    status, _, stderr = run(capsys, "region", path, "-o", tmp_path / "r.geojson")
    assert status == 2
    assert_one_line_error(stderr, f"{path}: robot: a degenerate robot")
    assert files_in(tmp_path) == ["problem.toml"]


# --- adding commands --------------------------------------------------------------------


def test_a_registered_command_runs(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def add_arguments(parser: argparse.ArgumentParser) -> None:
        shared.add_problem_argument(parser)
        shared.add_tolerance_argument(parser)

    def run_hello(args: argparse.Namespace) -> int:
        print(f"hello {args.problem} {args.tolerance}")
        return 0

    hello = Command("hello", "say hello", add_arguments, run_hello)
    monkeypatch.setattr(cli, "COMMANDS", [*COMMANDS, hello])
    status, stdout, _ = run(capsys, "hello", "p.toml", "--tolerance", "0.5")
    assert (status, stdout) == (0, "hello p.toml 0.5\n")
    assert "hello" in build_parser([hello]).format_help()


# --- as a real process --------------------------------------------------------------------

SCRIPT = Path(sys.executable).with_name("gough-design")


@pytest.mark.slow
@pytest.mark.parametrize(
    "launcher",
    [
        pytest.param(
            [str(SCRIPT)],
            id="console-script",
            marks=pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed"),
        ),
        pytest.param([sys.executable, "-m", "gough_design"], id="python-m"),
    ],
)
def test_subprocess(tmp_path: Path, launcher: list[str]) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "tkagg"  # must be overridden: no display is needed
    good = write(tmp_path, problem_text(), "good.toml")
    out = tmp_path / "region.geojson"
    done = subprocess.run(
        [*launcher, "region", str(good), "-o", str(out), "--tolerance", "1e-3"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["type"] == "FeatureCollection"

    figure = tmp_path / "figure.png"
    done = subprocess.run(
        [*launcher, "plot", str(good), "-o", str(figure), "--tolerance", "1e-3"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert figure.read_bytes().startswith(b"\x89PNG")

    bad = write(tmp_path, problem_text(constraints=VELOCITY.replace("0.5", "nan")), "bad.toml")
    out.unlink()
    done = subprocess.run(
        [*launcher, "region", str(bad), "-o", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stdout == ""
    assert_one_line_error(done.stderr, f"{bad}: constraint[1].max: NaN or infinite number")
    assert not out.exists()


# --- resource failures and Ctrl-C: one line, exit status 1 (130 interrupted), no partial file --

LAUNCHERS = [
    pytest.param(
        [str(SCRIPT)],
        id="console-script",
        marks=pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed"),
    ),
    pytest.param([sys.executable, "-m", "gough_design"], id="python-m"),
]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    # The sources under test first, for the console script too.
    src = str(Path(gough_design.__file__).parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


@pytest.mark.parametrize(
    ("error", "needle"),
    [
        (MemoryError, "out of memory while running 'region'"),
        (RecursionError, "recursion too deep while running 'region'"),
    ],
)
def test_resource_failure_is_one_line_exit_1(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    error: type[BaseException],
    needle: str,
) -> None:
    def fail(*args: Any, **kwargs: Any) -> Any:
        raise error("Unable to allocate 56.7 GiB for an array")

    monkeypatch.setattr(region_module, "correct_region", fail)
    out = tmp_path / "region.geojson"
    status, stdout, stderr = run(capsys, "region", write(tmp_path, problem_text()), "-o", out)
    assert (status, stdout) == (1, "")
    assert_one_line_error(stderr, needle)
    assert files_in(tmp_path) == ["problem.toml"]


def test_system_error_on_stdout_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    class Full:
        def write(self, text: str) -> int:
            raise OSError(28, "No space left on device")

        def flush(self) -> None:
            pass

        def fileno(self) -> int:
            raise ValueError("no descriptor")

    path = write(tmp_path, problem_text())
    monkeypatch.setattr(sys, "stdout", Full())
    status = main(["check", str(path), "--R1", "1", "--r1", "1"])
    _, stderr = capsys.readouterr()
    assert status == 1
    assert_one_line_error(stderr, "system error while running 'check': No space left on device")


def test_out_of_memory_as_a_process(tmp_path: Path) -> None:
    """The same through a real interpreter: exit status 1, one line, no traceback."""
    path = write(tmp_path, problem_text())
    code = (
        "import sys\n"
        "from gough_design import cli\n"
        "from gough_design import region\n"
        "def boom(*a, **k):\n"
        "    raise MemoryError\n"
        "region.correct_region = boom\n"
        f"sys.exit(cli.main(['region', {str(path)!r}, '-o', {str(tmp_path / 'r.geojson')!r}]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=120
    )
    assert done.returncode == 1
    assert_one_line_error(done.stderr, "out of memory while running 'region'")
    assert files_in(tmp_path) == ["problem.toml"]


def _loading(pid: int) -> bool:
    """Whether process ``pid`` has got as far as mapping NumPy (Linux /proc)."""
    try:
        return "numpy" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("launcher", LAUNCHERS)
@pytest.mark.slow
def test_ctrl_c_at_any_moment_exits_130_quietly(tmp_path: Path, launcher: list[str]) -> None:
    """SIGINT during the imports, the computation and the writing: 130, no traceback.

    Each run is interrupted a chosen time after the child began loading NumPy
    (seen in /proc/PID/maps), so the signal lands in the package's start-up or
    later whatever the machine's load: the interpreter's own first few
    milliseconds, before any of the package runs, are out of its reach.
    Before the fix most of these printed a KeyboardInterrupt traceback.
    """
    import signal
    import time

    env = _env()
    env["MPLBACKEND"] = "agg"
    delays = [0.0, 0.01, 0.05, 0.1, 0.2, 0.35, 0.5, 0.8, 1.2]
    interrupted = 0
    for delay in delays:
        out = tmp_path / f"demo-{delay}"
        child = subprocess.Popen(
            [*launcher, "demo", "-o", str(out)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        try:
            deadline = time.monotonic() + 120
            while not _loading(child.pid) and child.poll() is None:
                assert time.monotonic() < deadline, "the child never loaded NumPy"
                time.sleep(0.001)
            time.sleep(delay)
            running = child.poll() is None
            child.send_signal(signal.SIGINT)
            stdout, stderr = child.communicate(timeout=120)
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
        assert "Traceback" not in stderr and "Exception ignored" not in stderr, (delay, stderr)
        assert "KeyboardInterrupt" not in stderr, (delay, stderr)
        if running:
            interrupted += 1
            # 130, or death by SIGINT itself, which a shell reports as 130 too:
            # that happens when the signal lands in the interpreter's own
            # teardown, after Python has put the default handler back.
            assert child.returncode in (130, -signal.SIGINT), (delay, child.returncode, stderr)
            # Nothing but the demo's own notes (printed before the signal came).
            said = [line for line in stderr.splitlines() if line]
            assert all(line.startswith("gough-design: warning: ") for line in said), (delay, stderr)
            # No temporary file left behind, whatever was being written.
            if out.exists():
                assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
        else:
            assert child.returncode == 0, (delay, stderr)
    # Most delays must have caught the child at work, or the test proved nothing.
    assert interrupted >= len(delays) // 2


# --- where -o points: a bad path is one line, exit status 2, nothing written -------------------


def test_region_onto_a_symlink_writes_its_target(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem_path = write(tmp_path, problem_text())
    real = tmp_path / "real.geojson"
    real.write_text("old")
    link = tmp_path / "link.geojson"
    link.symlink_to(real)
    status, _, stderr = run(capsys, "region", problem_path, "-o", link, "--tolerance", "1e-3")
    assert status == 0, stderr
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert json.loads(real.read_text())["type"] == "FeatureCollection"
    assert files_in(tmp_path) == ["link.geojson", "problem.toml", "real.geojson"]


def test_region_onto_a_device_leaves_the_device(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import stat

    from test_io_atomic import _null_device

    device = _null_device(tmp_path)
    before = os.stat(device)
    problem_path = write(tmp_path, problem_text())
    status, _, stderr = run(capsys, "region", problem_path, "-o", device, "--tolerance", "1e-3")
    assert status == 0, stderr
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and (after.st_ino, after.st_rdev) == (
        before.st_ino,
        before.st_rdev,
    )
    assert files_in(tmp_path) == ["null", "problem.toml"]


@pytest.mark.parametrize("command", ["region", "plot"])
def test_output_name_too_long_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    problem_path = write(tmp_path, problem_text())
    out = tmp_path / ("x" * 300 + (".geojson" if command == "region" else ".png"))
    status, stdout, stderr = run(capsys, command, problem_path, "-o", out)
    assert (status, stdout) == (2, "")
    assert_one_line_error(stderr, "File name too long")
    assert files_in(tmp_path) == ["problem.toml"]


@pytest.mark.parametrize(
    ("name", "text", "needle"),
    [
        (
            "deep",
            problem_text(top="title = " + "[" * 5000 + "]" * 5000 + "\n"),
            "nested too deeply",
        ),
        (
            "digits",
            problem_text(constraints=VELOCITY.replace("max = 0.5", "max = 1" + "0" * 400)),
            "constraint[1].max: number too large",
        ),
        ("long-name", None, "File name too long"),
    ],
)
def test_edge_inputs_as_a_process(tmp_path: Path, name: str, text: str | None, needle: str) -> None:
    """Deep nesting, a 400-digit integer, a 300-byte name: one line, exit 2, as a process."""
    path = write(tmp_path, problem_text() if text is None else text)
    out = tmp_path / ("y" * 300 if text is None else "region.geojson")
    done = subprocess.run(
        [sys.executable, "-m", "gough_design", "region", str(path), "-o", str(out)],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
    )
    assert done.returncode == 2, done.stderr[-2000:]
    assert done.stdout == ""
    assert_one_line_error(done.stderr, needle)
    if text is not None:
        assert done.stderr.startswith(f"gough-design: error: {path}: ")
    assert files_in(tmp_path) == ["problem.toml"]


# --- the demo's suggestion works as printed ---------------------------------------------------


@pytest.mark.parametrize("on_path", [False, True], ids=["quick-start", "script-on-path"])
def test_demo_suggests_a_command_that_runs(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    on_path: bool,
) -> None:
    """After the quick start ``gough-design`` is not on PATH: the hint must not assume it."""
    import shlex

    here = tmp_path / "work dir"  # a space, to check the quoting too
    here.mkdir()
    monkeypatch.chdir(here)
    bin_dir = str(Path(sys.executable).parent)
    others = [p for p in os.environ.get("PATH", "").split(os.pathsep) if p and p != bin_dir]
    path = os.pathsep.join(([bin_dir] if on_path and SCRIPT.exists() else []) + others)
    monkeypatch.setenv("PATH", path)
    status, stdout, stderr = run(capsys, "demo")
    assert status == 0, stderr
    [hint] = [line for line in stdout.splitlines() if line.startswith("try: ")]
    argv = shlex.split(hint.removeprefix("try: "))
    assert argv[1:3] == ["check", "gough-design-demo/demo.toml"]
    env = {**_env(), "PATH": path}
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=here, timeout=120)
    assert done.returncode == 0, (hint, done.stderr)
    assert done.stdout.startswith("design R1 = ") and ": feasible" in done.stdout.splitlines()[0]


def test_swallowed_interrupt_still_exits_130_quietly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A Ctrl-C that lands where it cannot propagate (a ``__del__``) is not lost.

    Python prints "Exception ignored in ..." and carries on: the run would
    complete with exit 0, as the issue saw twice.  The status must be 130 and
    stderr stay quiet.
    """
    import gc
    import signal

    class Finalised:
        def __del__(self) -> None:
            # What the SIGINT handler does when the signal lands here.
            handler = signal.getsignal(signal.SIGINT)
            assert callable(handler)
            handler(signal.SIGINT, None)

    real = region_module.correct_region

    def region_then_interrupt(*args: Any, **kwargs: Any) -> Any:
        Finalised()
        gc.collect()
        return real(*args, **kwargs)

    monkeypatch.setattr(region_module, "correct_region", region_then_interrupt)
    # Python's own hook, as in a real process (pytest's would turn it into a warning).
    monkeypatch.setattr(sys, "unraisablehook", sys.__unraisablehook__)
    before = signal.getsignal(signal.SIGINT)
    out = tmp_path / "region.geojson"
    problem_path = write(tmp_path, problem_text())
    status, stdout, stderr = run(capsys, "region", problem_path, "-o", out, "--tolerance", "1e-3")
    assert (status, stdout) == (130, "")
    assert "Exception ignored" not in stderr and "KeyboardInterrupt" not in stderr
    # In process (not the command line's own process) the caller's handler is back.
    assert signal.getsignal(signal.SIGINT) is before


def test_an_interrupt_turned_into_another_error_still_exits_130_quietly(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A Ctrl-C landing in a C extension's import comes out as an ImportError
    ("initialization failed"): the run was interrupted all the same, 130 and quiet."""
    from gough_design import _interrupt

    def interrupted_import(args: object) -> None:
        _interrupt._state["interrupted"] = True  # what the SIGINT handler records
        raise ImportError("initialization failed")

    monkeypatch.setattr(exact, "load", interrupted_import)
    status = main(["check", "problem.toml", "--R1", "1", "--r1", "1"])
    out, err = capsys.readouterr()
    assert (status, out, err) == (130, "", "")
    # The same error without an interrupt is no interrupt: it propagates.
    monkeypatch.setattr(exact, "load", lambda args: (_ for _ in ()).throw(ImportError("x")))
    with pytest.raises(ImportError):
        main(["check", "problem.toml", "--R1", "1", "--r1", "1"])


# --- start-up: what --help, --version and check import (bench/bench_startup.py) -----------

_STARTUP = """
import contextlib, io, sys
from gough_design.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    for argv in (["--version"], ["--help"], ["check", "--help"]):
        assert main(argv) == 0, argv
print(sorted(m for m in sys.modules if m == "numpy" or m.startswith("numpy.")))
path = sys.argv[1]  # the demo problem (the test writes it: gough_design.demo imports NumPy)
before = set(sys.modules)
with contextlib.redirect_stdout(io.StringIO()) as out:
    assert main(["check", path, "--R1", "1.8", "--r1", "0.3"]) == 0
assert "feasible" in out.getvalue(), out.getvalue()
print(sorted(set(sys.modules) - before))
import os
threads = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else 1
print([threads, "OPENBLAS_NUM_THREADS" in os.environ])
"""


def test_help_and_version_import_no_numpy_and_check_no_unneeded_engine(tmp_path: Path) -> None:
    """A fresh interpreter: ``--version`` and ``--help`` load no NumPy; ``check`` on the
    demo (leg speeds only, 6 segments) loads neither the certified engine, nor the region
    filter, nor the kinds it does not use, nor shapely, shutil, shlex or json, nor pathlib
    (with urllib and ipaddress), nor the [choose] and [[sweep]] readers, nor the tool
    paths' moves (GcodeWarning is in errors); and its NumPy
    starts no OpenBLAS thread, nor leaves the variable that says so behind (the costs
    bench/bench_startup.py measured)."""
    from gough_design.demo import DEMO_TOML

    (tmp_path / "demo.toml").write_text(DEMO_TOML, encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    done = subprocess.run(
        [sys.executable, "-c", _STARTUP, str(tmp_path / "demo.toml")],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env=env,
    )
    numpy_modules, loaded, (threads, variable_left) = (
        eval(line) for line in done.stdout.splitlines()
    )
    assert numpy_modules == []
    assert "gough_design.evaluate" in loaded  # the check did run
    assert (threads, variable_left) == (1, False)
    unneeded = [
        m
        for m in loaded
        if m.startswith(("gough_design.certify.", "shapely", "scipy", "matplotlib"))
        and m != "gough_design.certify.intervals"
        or m
        in (
            "gough_design.relevance",
            "gough_design.constraints.leg_stroke",
            "gough_design.constraints.leg_clearance",
            "gough_design.constraints.conditioning",
            "gough_design.constraints.joint_angle",
            "gough_design.constraints.leg_length",
            "gough_design.constraints.rail_stroke",
            "gough_design.trajectory",
            "gough_design.moves",
            "gough_design.choose_settings",
            "gough_design.sweep_settings",
            "shutil",
            "shlex",
            "json",
            "pathlib",
            "urllib.parse",
            "ipaddress",
        )
    ]
    assert unneeded == []
