"""Bad inputs at the edges of floating point, answers that are not errors, and the CLI's
rough edges, through ``main`` in process.

Each test's truth is written here: closed forms (a chord count, a leg that cannot reach
the workspace), the contract's rules (one line, exit 2, no file, no warning), or the same
answer reached another way (a file against standard input).
"""

from __future__ import annotations

import io
import json
import math
import sys
import tomllib
import warnings
from pathlib import Path

import pytest
from test_cli import assert_one_line_error, files_in
from test_load import ANGLE, BOX, LENGTH, ROBOT, SEGMENT, VELOCITY, problem_text, write

from gough_design import gcode, load_problem
from gough_design.cli import main
from gough_design.cli import shared as cli_shared
from gough_design.demo import DEMO_TOML
from gough_design.tightest import tightest


def run_quietly(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    """``main(argv)``: status, stdout, stderr; fails if any warning was issued."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert not seen, [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in seen]
    return status, out, err


def assert_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, path: Path, *needles: str
) -> None:
    """check, region and plot each refuse ``path``: one line naming the key, no file."""
    before = files_in(tmp_path)
    for argv in (
        ("check", path, "--R1", "1", "--r1", "1"),
        ("region", path, "-o", tmp_path / "r.geojson"),
        ("plot", path, "-o", tmp_path / "r.png"),
    ):
        status, out, err = run_quietly(capsys, *argv)
        assert status == 2, (argv, err)
        assert out == ""
        assert_one_line_error(err, *needles)
        assert files_in(tmp_path) == before


# --- angles, planes, chords, CSV numbers ---------------------------------------------


@pytest.mark.parametrize(
    ("robot", "key"),
    [
        (ROBOT.replace("[0, 120, 240]", "[0, 120, 1e308]"), "robot.base_angles_deg[3]"),
        (ROBOT.replace("[60, 180, 300]", "[60, -1e101, 300]"), "robot.platform_angles_deg[2]"),
    ],
)
def test_angles_obey_the_magnitude_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], robot: str, key: str
) -> None:
    path = write(tmp_path, problem_text(robot=robot))
    assert_refused(capsys, tmp_path, path, key, "number too large")


def test_an_angle_at_the_limit_is_an_angle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """1e100 degrees is allowed; its direction is what cos and sin say (math, here)."""
    path = write(tmp_path, problem_text(robot=ROBOT.replace("[0, 120, 240]", "[0, 120, 1e100]")))
    u = load_problem(path).robot.base_dirs[2]
    a = math.radians(1e100)
    assert u.tolist() == pytest.approx([math.cos(a), math.sin(a), 0.0], abs=1e-12)
    assert run_quietly(capsys, "check", path, "--R1", "1", "--r1", "1")[0] == 0


@pytest.mark.parametrize(
    ("plane", "key"),
    [
        ("[plane]\nR1 = [0.0, 1e-300]\nr1 = [0.0, 2.0]\n", "plane.R1"),
        # area 1e-600 = 0: this one ended in a ZeroDivisionError after writing the file
        ("[plane]\nR1 = [0.0, 1e-300]\nr1 = [0.0, 1e-300]\n", "plane.R1"),
        ("[plane]\nR1 = [0.0, 2.0]\nr1 = [1.0, 1.0000000000000002]\n", "plane.r1"),
        ("[plane]\nR1 = [-1e100, 1e100]\nr1 = [0.0, 2.0]\n", "plane.r1"),
    ],
)
def test_degenerate_planes_are_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], plane: str, key: str
) -> None:
    path = write(tmp_path, problem_text(plane=plane))
    assert_refused(capsys, tmp_path, path, key, "too narrow")


def test_the_narrowest_plane_side_is_1e_9_of_its_size(tmp_path: Path) -> None:
    """The rule as documented: the size here is the diagonal, hypot(w, 2) ~ 2."""
    for width, ok in ((2.1e-9, True), (1.9e-9, False)):
        plane = f"[plane]\nR1 = [0.0, {width}]\nr1 = [0.0, 2.0]\n"
        path = write(tmp_path, problem_text(plane=plane))
        if ok:
            assert load_problem(path).plane.R1 == (0.0, width)
        else:
            with pytest.raises(ValueError, match="too narrow"):
                load_problem(path)


def test_no_file_when_the_summary_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Everything that can fail runs before the answer is written (region, plot, demo)."""
    from gough_design.cli import exact
    from gough_design.errors import ProblemError

    def fail(*args: object) -> list[str]:
        raise ProblemError("plane", "made to fail after the region was computed")

    monkeypatch.setattr(exact, "region_notes", fail)
    path = write(tmp_path, problem_text())
    for argv in (
        ("region", path, "-o", tmp_path / "r.geojson"),
        ("plot", path, "-o", tmp_path / "r.png"),
        ("demo", "-o", tmp_path / "demo"),
    ):
        status, _, err = run_quietly(capsys, *argv)
        assert status == 2
        assert_one_line_error(err, "made to fail")
        assert files_in(tmp_path) == ["problem.toml"]


def _circle_problem(tmp_path: Path, tolerance: float, program: str) -> Path:
    (tmp_path / "circle.ngc").write_text(program)
    trajectory_table = (
        '[[trajectory]]\nfile = "circle.ngc"\nscale = 0.001\norigin = [0.0, 0.0, 1.0]\n'
        f"arc_tolerance = {tolerance!r}\n"
    )
    return write(tmp_path, problem_text(workspace=trajectory_table))


def _chords_needed(r: float, sweep: float, tol: float) -> float:
    """The closed form: chords of half-angle theta, r (1 - cos theta) = tol."""
    return sweep / (2 * 2 * math.asin(math.sqrt(tol / (2 * r))))


def test_too_many_chords_is_one_line_before_the_memory_is_spent(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """arc_tolerance 1e-12 on a 1000 mm circle: 7.02e7 chords (it grew past 15 GB)."""
    path = _circle_problem(tmp_path, 1e-12, "G21 G90\nG1 X1000 F600\nG2 X1000 Y0 I-1000 J0\n")
    needed = _chords_needed(1000.0, 2 * math.pi, 1e-12)
    assert needed > gcode.MAX_MOVES
    assert_refused(
        capsys,
        tmp_path,
        path,
        "circle.ngc:3",
        f"needs {math.ceil(needed):,} chords at arc_tolerance 1e-12",
        f"more than {gcode.MAX_MOVES:,} moves",
    )


def test_the_chord_bound_counts_every_arc_of_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Three half circles of radius 10 at tolerance 0.01 each need 36 chords (closed form,
    rounded up); with room for the G1 and two of them, the third is refused."""
    program = "G21 G90\nG1 X20 F600\nG2 X0 Y0 I-10 J0\nG2 X20 Y0 I10 J0\nG2 X0 Y0 I-10 J0\n"
    path = _circle_problem(tmp_path, 0.01, program)
    need = math.ceil(_chords_needed(10.0, math.pi, 0.01))
    assert need == 36
    monkeypatch.setattr(gcode, "MAX_MOVES", 1 + 2 * need + 20)
    status, _, err = run_quietly(capsys, "check", path, "--R1", "1", "--r1", "1")
    assert status == 2
    assert_one_line_error(err, "circle.ngc:5", "needs 36 chords")
    monkeypatch.setattr(gcode, "MAX_MOVES", 1 + 3 * need)
    status, out, err = run_quietly(capsys, "check", path, "--R1", "1", "--r1", "1", "--json")
    assert status == 0, err
    assert len(load_problem(path).segments) == 1 + 3 * need


def test_a_csv_number_of_1e308_is_refused_without_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "p.csv").write_text("x,y,z\n0,0,0\n1e308,0,0\n-1e308,0,0\n")
    path = write(tmp_path, problem_text(workspace='[[trajectory]]\nfile = "p.csv"\n'))
    assert_refused(capsys, tmp_path, path, "p.csv:3", "column x", "number too large")


def test_a_g_code_coordinate_beyond_the_limit_names_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A 400-digit X (infinite as a float) was blamed on trajectory[1].scale."""
    (tmp_path / "p.ngc").write_text("G21 G90\nG1 X10 F600\nG1 X" + "9" * 400 + "\n")
    path = write(tmp_path, problem_text(workspace='[[trajectory]]\nfile = "p.ngc"\n'))
    assert_refused(capsys, tmp_path, path, "p.ngc:3", "coordinate overflows")


# --- the fuzz: extreme values at the contract's keys -------------------------------------

#: (key path in the file, value): each through check and region.  Found by a fuzz of every
#: number and list of the contract with 1e308, -1e308, 1e-308, 5e-324, -0.0, 0, 10**400,
#: +-1e100, 1e-100, [] and 10^5-long lists (its finds are here, with their neighbours).
EXTREMES: list[tuple[str, str]] = [
    ("robot.base_angles_deg", "[0, 120, 1e308]"),
    ("robot.platform_angles_deg", "[1e-308, 180, 300]"),
    ("robot.platform_angles_deg", "[5e-324, 180, 300]"),
    ("robot.base_angles_deg", "[0, 120, " + "1" * 400 + "]"),
    ("robot.base_angles_deg", "[]"),
    ("robot.base_angles_deg", "[" + ", ".join(["0.0"] * 100_000) + "]"),
    ("plane.R1", "[-0.0, 2.0]"),
    ("plane.R1", "[0.0, 1e-308]"),
    ("plane.r1", "[5e-324, 2.0]"),
    ("segment.from", "[0.0, 0.0, 1e308]"),
    ("segment.from", "[-0.0, 1e-308, 1.0]"),
    ("segment.euler_deg", "[0, 0, 1e308]"),
    ("segment.euler_deg", "[0, 0, 5e-324]"),
    ("segment.speed", "1e-308"),
    ("segment.speed", "5e-324"),
    ("constraint.max", "1e-308"),
    ("constraint.max", "5e-324"),
    ("constraint.velocities", "[[0.0, 0.0, 1e-308]]"),
    ("constraint.velocities", "[[0.0, 0.0, 5e-324]]"),
    ("constraint.velocities", "[]"),
]


def _with(key: str, value: str) -> str:
    section, name = key.split(".")
    # The segment has a speed, applied along the path.
    text = problem_text(
        workspace=SEGMENT + "speed = 0.1\n", constraints=VELOCITY + "along_path = true\n"
    )
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip("[]") == section)
    found = [i for i in range(start, len(lines)) if lines[i].startswith(f"{name} =")]
    if found:
        lines[found[0]] = f"{name} = {value}"
    else:  # a key the small problem leaves out
        lines.insert(start + 1, f"{name} = {value}")
    return "\n".join(lines) + "\n"


#: Found by the same fuzz and not fixed: lengths at the magnitude limit overflow in products
#: of four lengths (|X0|^2 |d|^2 in kinematics.segment_cos_range, qb^2 in the length
#: crossings): RuntimeWarnings, and the numbers are not resolved anyway (a segment from
#: x = 1e100 to x = 0.2 cannot place a pose near x = 0.5 to better than 1e84).
KNOWN = [
    ("segment.from", "[1e100, 0.0, 1.0]"),
    ("segment.from", "[0.0, 0.0, -1e100]"),
]


def _extreme_params() -> list[pytest.ParameterSet]:
    known = pytest.mark.xfail(reason="overflow at 1e100 (KNOWN)", strict=True)
    return [pytest.param(k, v, id=f"{k}={v[:16]}") for k, v in EXTREMES] + [
        pytest.param(k, v, id=f"{k}={v[:16]}", marks=known) for k, v in KNOWN
    ]


@pytest.mark.slow
@pytest.mark.parametrize(("key", "value"), _extreme_params())
def test_extreme_values_answer_or_refuse_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], key: str, value: str
) -> None:
    path = write(tmp_path, _with(key, value))
    for argv in (
        ("check", path, "--R1", "1", "--r1", "1"),
        ("region", path, "-o", tmp_path / "r.geojson"),
    ):
        status, out, err = run_quietly(capsys, *argv)
        assert status in (0, 2), err
        assert "Traceback" not in err
        if status == 2:
            assert_one_line_error(err)
            assert files_in(tmp_path) == ["problem.toml"]
        (tmp_path / "r.geojson").unlink(missing_ok=True)


# --- no design is an answer -------------------------------------------------------------

# Legs at most 0.01 long cannot reach a workspace at height 1 (|AB| >= |z| = 1): no design
# meets constraint 2, whatever the bound of constraint 1.
NO_ROOM = problem_text(constraints=VELOCITY + '[[constraint]]\nkind = "leg_length"\nmax = 0.01\n')


def test_tightest_without_room_answers_no_design(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, NO_ROOM)
    status, out, err = run_quietly(capsys, "tightest", path, "--constraint", "1", "--json")
    assert status == 0, err
    answer = json.loads(out)
    assert answer["bound"] is None and answer["design"] is None
    assert "no design meets the other constraints" in answer["reason"]
    status, out, err = run_quietly(capsys, "tightest", path, "--constraint", "1")
    assert status == 0
    assert out.startswith("constraint 1 (leg_velocity): no design: no design meets")
    # Constraint 2 with the other one as written has an answer: the shortest longest leg.
    status, out, _ = run_quietly(capsys, "tightest", path, "--constraint", "2", "--json")
    assert status == 0 and json.loads(out)["bound"] >= 1.0


def test_the_empty_region_note_says_what_tightest_answers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, NO_ROOM)
    status, _, err = run_quietly(capsys, "region", path, "-o", tmp_path / "r.geojson")
    assert status == 0
    [note] = [line for line in err.splitlines() if line.startswith("gough-design: note:")]
    assert "tightest" in note and "or says that the others leave no design" in note


def test_tightest_reports_progress() -> None:
    from gough_design import demo_problem

    seen: list[float] = []
    answer = tightest(demo_problem(), 1, progress=lambda share, text: seen.append(share))
    assert answer["bound"] is not None
    assert len(seen) >= 9 and seen == sorted(seen) and 0 <= seen[0] and seen[-1] <= 1


def test_tightest_draws_a_progress_bar_on_a_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from gough_design import progress

    class Terminal(progress.ProgressBar):
        def __init__(self, label: str, stream: object = None, **kw: object) -> None:
            super().__init__(label, delay=0.0, force=True)

    monkeypatch.setattr(progress, "ProgressBar", Terminal)
    path = write(tmp_path, DEMO_TOML, "demo.toml")
    status, _, err = run_quietly(capsys, "tightest", path, "--constraint", "1")
    assert status == 0
    assert "\rtightest [" in err


# --- standard input, the check table, warnings that agree ---------------------------------


def _stdin(monkeypatch: pytest.MonkeyPatch, text: str) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text.encode("utf-8"))))


def test_problem_from_standard_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``-`` reads the problem from standard input: the same answers as from the file;
    its trajectory files are relative to the current directory."""
    (tmp_path / "p.csv").write_text("x,y,z\n0,0,1\n0.2,0,1\n")
    text = problem_text(workspace='[[trajectory]]\nfile = "p.csv"\n')
    path = write(tmp_path, text)
    monkeypatch.chdir(tmp_path)
    for argv in (
        ("check", "{p}", "--R1", "1", "--r1", "0.5", "--json"),
        ("region", "{p}", "-o", "-"),
        ("tightest", "{p}", "--constraint", "1", "--json"),
    ):
        _, from_file, _ = run_quietly(capsys, *(a.format(p=path) for a in argv))
        _stdin(monkeypatch, text)
        status, from_stdin, err = run_quietly(capsys, *(a.format(p="-") for a in argv))
        assert status == 0, err
        assert json.loads(from_stdin) == json.loads(from_file)
    _stdin(monkeypatch, "[robot")
    status, _, err = run_quietly(capsys, "check", "-", "--R1", "1", "--r1", "1")
    assert status == 2
    assert_one_line_error(err, "<stdin>: malformed TOML")


def test_check_table_shows_both_legs_of_a_length_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, problem_text(workspace=SEGMENT + BOX, constraints=LENGTH + ANGLE))
    _, out, _ = run_quietly(capsys, "check", path, "--R1", "1.5", "--r1", "0.3", "--json")
    record = json.loads(out)["constraints"][0]
    _, table, _ = run_quietly(capsys, "check", path, "--R1", "1.5", "--r1", "0.3")
    [row] = [line for line in table.splitlines() if "leg_length" in line]
    assert f"{record['min_leg']} (min), {record['max_leg']} (max)" in row
    assert row.count("min: ") == 1 and row.count("; max: ") == 1
    # One bound only: its own leg and pose, as before.
    path = write(
        tmp_path, problem_text(constraints='[[constraint]]\nkind = "leg_length"\nmax = 3\n')
    )
    _, table, _ = run_quietly(capsys, "check", path, "--R1", "1", "--r1", "1")
    [row] = [line for line in table.splitlines() if "leg_length" in line]
    assert "(max)" in row and "(min)" not in row


def test_demo_and_region_print_the_same_warnings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, demo_err = run_quietly(capsys, "demo", "-o", tmp_path / "demo")
    assert status == 0
    status, _, region_err = run_quietly(
        capsys, "region", tmp_path / "demo" / "demo.toml", "-o", tmp_path / "r.geojson"
    )
    assert status == 0
    warned = [line for line in region_err.splitlines() if line.startswith("gough-design: ")]
    assert warned and warned == [line for line in demo_err.splitlines() if line in warned]
    # The demo's rectangle starts at R1 = 0 and r1 = 0: beyond them the radii are negative.
    assert "past R1 = 0 and r1 = 0 the radii are negative" in warned[0]


def test_region_notes_is_what_the_commands_print() -> None:
    """One source for the notes (region, plot, demo, choose print region_notes)."""
    from gough_design import correct_region, demo_problem

    problem = demo_problem()
    [line] = cli_shared.region_notes(problem, correct_region(problem))
    assert line.startswith("gough-design: warning: the region runs into")


def test_region_notes_name_the_cut_legs_in_number() -> None:
    # Per-leg planes: the regions of the legs the rectangle cuts, one leg or several.
    import shapely

    from gough_design import parse_problem

    problem = parse_problem(
        tomllib.loads(DEMO_TOML.replace("[robot]\n", '[robot]\nplanes = "per_leg"\n', 1))
    )
    inside = shapely.box(0.5, 0.5, 1.5, 1.5)  # clear of the rectangle [0, 2] x [0, 2]
    edge = shapely.box(1.5, 0.5, 2.0, 1.0)  # along R1 = 2
    regions = {key: inside for key in problem.plane_keys}
    [line] = cli_shared.region_notes(problem, {**regions, 3: edge})
    assert "the region of leg 3 runs into the design rectangle's edge at R1 = 2 " in line
    assert "(the rectangle, not the constraints, cuts it)" in line
    [line] = cli_shared.region_notes(problem, {**regions, 2: edge, 5: edge})
    assert "the regions of legs 2, 5 run into the design rectangle's edge at R1 = 2 " in line
    assert "(the rectangle, not the constraints, cuts them)" in line


def test_pave_refuses_an_eps_that_would_not_fit_in_memory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--eps 1e-9 on the demo's 2 x 2 rectangle: 2.83e9 boxes along a diagonal-long boundary
    (it ran on, growing); one line naming --eps, before any work."""
    path = write(tmp_path, DEMO_TOML, "demo.toml")
    out = tmp_path / "paving.geojson"
    status, _, err = run_quietly(capsys, "pave", path, "--eps", "1e-9", "-o", out)
    assert status == 2
    assert_one_line_error(err, "--eps", f"{math.hypot(2, 2) / 1e-9:.3g} boxes")
    assert not out.exists()


def test_cli_refuses_a_too_fine_tolerance_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem = tmp_path / "p.toml"
    problem.write_text(
        "[robot]\nbase_angles_deg = [0]\nplatform_angles_deg = [0]\n"
        "[plane]\nR1 = [0, 2]\nr1 = [0, 2]\n"
        "[[segment]]\nfrom = [0, 0, 1]\nto = [0.5, 0, 1]\n"
        '[[constraint]]\nkind = "leg_length"\nmax = 2\n'
    )
    out = tmp_path / "r.geojson"
    code = main(["region", str(problem), "-o", str(out), "--tolerance", "1e-300"])
    assert code == 2
    assert not out.exists()
    # It names the option, not a key of the file (a new user read it as one).
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("gough-design: error: --tolerance (in plane units)")
