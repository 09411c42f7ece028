"""Tool path files (G-code, CSV), segment names and speeds, and ``along_path``.

Every expected value is computed here by hand or by dense sampling, never by
the code under test.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gough_design import load_problem
from gough_design.cli import main
from gough_design.errors import ProblemError
from gough_design.evaluate import check
from gough_design.region import correct_region
from gough_design.trajectory import read_csv, read_gcode

#: Many G-code snippets here leave out G20/G21 (units are not what they test); the
#: reader then says it read millimetres, a GcodeWarning, which test_gcode.py tests.
pytestmark = pytest.mark.filterwarnings(
    r"ignore:.*no G20/G21 before the first move; read in millimetres:"
    "gough_design.gcode.GcodeWarning"
)

# --- G-code, by hand ------------------------------------------------------------


def gcode(text: str, tol: float = 0.01):  # noqa: ANN201 - a Moves
    return read_gcode(text, "p.ngc", arc_tolerance=tol)


def test_linear_moves_feed_is_modal_and_comments_are_ignored() -> None:
    m = gcode(
        "%\n"
        "(pocket) G21 G90 G54\n"
        "N10 G0 X1 Y2 ; rapid\n"
        "N20 S1000 M3 T1\n"
        "G1 Z-1 F120 (plunge)\n"
        "X4\n"  # G1 and F120 are modal
        "G1 Y6 F600\n"
        "G0 Z5\n"
        "M30\n"
    )
    assert m.starts.tolist() == [[0, 0, 0], [1, 2, 0], [1, 2, -1], [4, 2, -1], [4, 6, -1]]
    assert m.ends.tolist() == [[1, 2, 0], [1, 2, -1], [4, 2, -1], [4, 6, -1], [4, 6, 5]]
    speeds = m.speeds.tolist()
    assert math.isnan(speeds[0]) and math.isnan(speeds[4])
    assert speeds[1:4] == [2.0, 2.0, 10.0]  # F / 60, file units per second
    assert m.names() == ["p.ngc:3", "p.ngc:5", "p.ngc:6", "p.ngc:7", "p.ngc:8"]
    assert m.rapid.tolist() == [True, False, False, False, True]


def test_semicolon_inside_a_parenthesis_comment_and_a_parenthesis_after_a_semicolon() -> None:
    m = gcode("(tool; 10 mm) G1 X1 F60 (a) ; then (unbalanced\nG1 X2 (b;c) Y3\n")
    assert m.ends.tolist() == [[1, 0, 0], [2, 3, 0]]


def test_program_numbers_and_dwells_do_not_move() -> None:
    # What post-processors write around the moves: O1000, G4 P dwells.
    m = gcode("%\nO1000 (part)\nG21 G90\nG1 X1 F60\nG4 P0.5\nG04 P2\nY2\nM30\n%\n")
    assert m.ends.tolist() == [[1, 0, 0], [1, 2, 0]]
    assert m.names() == ["p.ngc:4", "p.ngc:7"]


def test_incremental_and_inch() -> None:
    m = gcode("G91 G1 X1 Y1 F60\nX1\nG90 X0\nG20 G1 X1 F10\nG21 X1\n")
    assert m.ends.tolist() == [[1, 1, 0], [2, 1, 0], [0, 1, 0], [25.4, 1, 0], [1, 1, 0]]
    assert m.speeds.tolist() == [1.0, 1.0, 1.0, 25.4 * 10 / 60, 25.4 * 10 / 60]
    # G91 under G20: the increment is converted, the position is not.
    m = gcode("G1 X10 F60\nG20 G91 X1\n")
    assert m.ends[-1].tolist() == [35.4, 0, 0]


def fewest_chords(r: float, sweep: float, tol: float) -> int:
    """Brute force: the first n whose equal chords have sagitta <= tol."""
    n = 1
    while r * (1 - math.cos(abs(sweep) / (2 * n))) > tol:
        n += 1
    return n


def arc_check(m, centre, r, a0, sweep, tol, z=(0.0, 0.0)) -> None:  # noqa: ANN001
    n = fewest_chords(r, sweep, tol)
    assert len(m) == n
    pts = np.vstack([m.starts, m.ends[-1:]])
    ang = a0 + sweep * np.arange(n + 1) / n
    expect = np.stack(
        [centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang), np.linspace(*z, n + 1)], axis=1
    )
    np.testing.assert_allclose(pts, expect, atol=1e-9)
    np.testing.assert_array_equal(m.starts[1:], m.ends[:-1])
    # Sagitta of each chord: r minus the distance from the centre to its middle.
    mid = (m.starts[:, :2] + m.ends[:, :2]) / 2
    sag = r - np.linalg.norm(mid - np.asarray(centre), axis=1)
    assert np.all(sag <= tol + 1e-12)
    if n > 1:  # one chord fewer would not do
        assert r * (1 - math.cos(abs(sweep) / (2 * (n - 1)))) > tol


@pytest.mark.parametrize("tol", [0.01, 0.5, 3.0])
def test_arcs_ij_both_directions(tol: float) -> None:
    # G3: counter-clockwise quarter from (10, 0) to (0, 10) around the origin.
    m = gcode("G1 X10 F60\nG3 X0 Y10 I-10 J0", tol)
    m = m.__class__(*(a[1:] for a in (m.starts, m.ends, m.speeds, m.lines, m.rapid)), m.label)
    arc_check(m, (0, 0), 10, 0.0, math.pi / 2, tol)
    assert set(m.names()) == {"p.ngc:2"}
    assert np.all(m.speeds == 1.0)
    # G2: clockwise, three quarters from (10, 0) to (0, 10).
    m = gcode("G0 X10\nG2 X0 Y10 I-10 J0 F60", tol)
    m = m.__class__(*(a[1:] for a in (m.starts, m.ends, m.speeds, m.lines, m.rapid)), m.label)
    arc_check(m, (0, 0), 10, 0.0, -1.5 * math.pi, tol)


def drop_first(m):  # noqa: ANN001, ANN201
    return m.__class__(*(a[1:] for a in (m.starts, m.ends, m.speeds, m.lines, m.rapid)), m.label)


@pytest.mark.parametrize("word", ["G2", "G3"])
def test_full_circles(word: str) -> None:
    m = drop_first(gcode(f"G0 X10 Y5\n{word} X10 Y5 I-4 J0 F60", 0.01))
    sweep = -2 * math.pi if word == "G2" else 2 * math.pi
    arc_check(m, (6, 5), 4, 0.0, sweep, 0.01)


def test_arcs_r_form() -> None:
    # G3 R10 from (10, 0) to (0, 10): the short arc around the origin.
    m = drop_first(gcode("G0 X10\nG3 X0 Y10 R10 F60"))
    arc_check(m, (0, 0), 10, 0.0, math.pi / 2, 0.01)
    # G3 R-10: the long arc, around (10, 10), from angle -90 deg to 180 deg ccw.
    m = drop_first(gcode("G0 X10\nG3 X0 Y10 R-10 F60"))
    arc_check(m, (10, 10), 10, -math.pi / 2, 1.5 * math.pi, 0.01)
    # G2 R10: the short clockwise arc, around (10, 10).
    m = drop_first(gcode("G0 X10\nG2 X0 Y10 R10 F60"))
    arc_check(m, (10, 10), 10, -math.pi / 2, -math.pi / 2, 0.01)
    # G2 R-10: the long clockwise arc, around the origin.
    m = drop_first(gcode("G0 X10\nG2 X0 Y10 R-10 F60"))
    arc_check(m, (0, 0), 10, 0.0, -1.5 * math.pi, 0.01)
    # Inch R form and a helix: Z varies linearly along the chords.
    m = drop_first(gcode("G0 X254\nG20 G3 X0 Y10 Z-1 R10 F6", 0.1))
    arc_check(m, (0, 0), 254, 0.0, math.pi / 2, 0.1, z=(0.0, -25.4))
    assert np.allclose(m.speeds, 25.4 * 6 / 60)


@pytest.mark.parametrize(
    ("text", "line", "needle"),
    [
        # The contract's "G-code as CAM systems post it" reads canned cycles,
        # G93, G18/G19, A B C, G92 and parameters: what is still refused.
        ("G1 X1 F60\nG81 X1 Y1 Z-2\n", 2, "R word"),
        ("G1 X1 F60\nG83 X1 Z-2 R1\n", 2, "Q word"),
        ("G41 D1\n", 1, "compensation"),
        ("G1 X1 F60\nG42 X2\n", 2, "compensation"),
        ("G93 G1 X1 F2\nX2\n", 2, "inverse time"),
        ("G18\nG2 X1 Z1 J1 F60\n", 2, "XZ plane"),
        ("G17.1\n", 1, "G17.1"),
        ("G1 X1 F60\n\nG81 X2 Z-1 R1 A10\n", 3, "rotary"),
        ("G1 X1 F60\nG1 X2 U1\n", 2, "U axis"),
        ("G92\n", 1, "axis words"),
        ("G10 L2 P1 R30 X0\n", 1, "rotated"),
        ("G28\n", 1, "home"),
        ("G1 X#<nope> F60\n", 1, "not defined"),
        ("G1 X[1+] F60\n", 1, "cannot read"),
        ("G1 X1\n", 1, "feed"),
        ("X1\n", 1, "motion mode"),
        ("G1 X1 E3 F60\n", 1, "E3"),
        ("G0 X10\nG3 X0 Y11 I-10 J0 F60\n", 2, "not on the circle"),
        ("G0 X10\nG3 X-10 Y0 R5 F60\n", 2, "smaller than half"),
        ("G0 X10\nG3 X10 Y0 R5 F60\n", 2, "full circle"),
        ("G0 X10\nG3 X0 Y10 F60\n", 2, "I/J or R"),
        ("G0 X10\nG3 X0 Y10 I-10 K1 F60\n", 2, "K"),
        ("G1 X1 F60 (open\n", 1, "parenthesis"),
        ("G0 G1 X1 F60\n", 1, "two motion"),
        ("G1 X1 F60\nI3\n", 2, "without a G2/G3"),
        ("G1 X1 F60\nG2.5 X1\n", 2, "G2.5"),
        ("G1 X1 F60\nG4 X2\n", 2, "dwell"),
        ("G1 X1 F60\nG1 X2 P3\n", 2, "P3"),
        ("G1 X1 F60\nX2 O100\n", 2, "O100"),
    ],
)
def test_rejected_constructs_name_their_line(text: str, line: int, needle: str) -> None:
    with pytest.raises(ProblemError) as info:
        gcode(text)
    assert info.value.key == f"p.ngc:{line}"
    assert needle in info.value.message


# --- CSV ------------------------------------------------------------------------


def test_csv_with_speed_and_with_t() -> None:
    m = read_csv("x,y,z,speed\n0,0,0,9\n3,4,0,0.5\n3,4,0,0.7\n3,4,2,0.25\n", "p.csv")
    # The zero-length move (rows 3 -> 4) is dropped; a move takes its end row's speed.
    assert m.ends.tolist() == [[3, 4, 0], [3, 4, 2]]
    assert m.speeds.tolist() == [0.5, 0.25]
    assert m.names() == ["p.csv:3", "p.csv:5"]
    m = read_csv("t, x, y, z\n0, 0,0,0\n2, 3,4,0\n\n2.5, 3,4,1\n", "p.csv", scale=0.1)
    assert np.allclose(m.speeds, [0.1 * 5 / 2, 0.1 * 1 / 0.5])
    assert m.names() == ["p.csv:3", "p.csv:5"]
    m = read_csv("x,y,z\n0,0,0\n1,0,0\n", "p.csv")
    assert np.isnan(m.speeds).all()


@pytest.mark.parametrize(
    ("text", "key", "needle"),
    [
        ("x,y,z,t\n0,0,0,1\n1,0,0,1\n", "p.csv:3", "increase"),
        ("x,y,z,w\n0,0,0,1\n1,0,0,1\n", "p.csv:1", "unknown column"),
        ("x,y\n0,0\n1,0\n", "p.csv:1", "missing column 'z'"),
        ("x,y,z,t,speed\n0,0,0,0,1\n1,0,0,1,1\n", "p.csv:1", "not both"),
        ("x,y,z\n0,0,0\n1,a,0\n", "p.csv:3", "column y: 'a' is not a number"),
        ("x,y,z\n0,0,0\n1,0\n", "p.csv:3", "columns"),
        ("x,y,z,speed\n0,0,0,1\n1,0,0,-1\n", "p.csv:3", "negative"),
        ("x,y,z\n0,0,0\n", "p.csv", "two rows"),
    ],
)
def test_csv_bad_input(text: str, key: str, needle: str) -> None:
    with pytest.raises(ProblemError) as info:
        read_csv(text, "p.csv")
    assert info.value.key == key and needle in info.value.message


HOLDS = "x, y, z and optionally speed or t, and roll, pitch, yaw or qx, qy, qz, qw"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # A comment line first: refused at line 1, even though line 2 is a good header.
        (
            "# my path\nx,y,z,speed\n0,0,0,5\n1,0,0,5\n",
            "'# my path' is not a header: comment lines are not read; "
            f"the first line must be the header ({HOLDS}, separated by commas)",
        ),
        (
            "x;y;z;speed\n0;0;0;5\n1;0;0;5\n",
            f"a header of one column 'x;y;z;speed': columns are separated by commas ({HOLDS})",
        ),
        (
            "x\ty\tz\n0\t0\t0\n1\t0\t0\n",
            f"a header of one column 'x\\ty\\tz': columns are separated by commas ({HOLDS})",
        ),
        (
            "0,0,0,5\n1,0,0,5\n",
            "no header: this line is numbers; "
            f"the first line must be the header ({HOLDS}, separated by commas)",
        ),
        # The header is judged before the rows: its error wins over a bad row's.
        ("x,y,feed\n0,0,abc\n", f"unknown column 'feed'; a header holds {HOLDS}"),
        ("x,y\n0\n", f"missing column 'z'; a header holds {HOLDS}"),
    ],
)
def test_csv_header_is_checked_first_and_says_what_it_must_hold(text: str, message: str) -> None:
    with pytest.raises(ProblemError) as info:
        read_csv(text, "p.csv")
    assert (info.value.key, info.value.message) == ("p.csv:1", message)


def test_csv_header_after_blank_lines_is_named_by_its_line() -> None:
    with pytest.raises(ProblemError) as info:
        read_csv("\n\n# a comment\nx,y,z\n0,0,0\n1,0,0\n", "p.csv")
    assert info.value.key == "p.csv:3" and "is not a header" in info.value.message


@pytest.mark.parametrize(
    ("text", "key", "message"),
    [
        ("x,y,z,speed\n0,0,0,5\n1,0,abc,5\n", "p.csv:3", "column z: 'abc' is not a number"),
        ("x,y,z,speed\n0,0,0,5\n1,0,0,\n", "p.csv:3", "column speed: '' is not a number"),
        (
            "x,y,z\n0,0,0\n# a note\n1,0,0\n",
            "p.csv:3",
            "comment lines are not read: every row after the header is numbers",
        ),
        ("x,y,z,speed\n0,0,0,5\n1,0\n", "p.csv:3", "2 values for 4 columns (x, y, z, speed)"),
        ("x,y,z\n0,0,0\n7\n", "p.csv:3", "1 value for 3 columns (x, y, z)"),
        ("t,x,y,z\n0,0,0,0\n1,inf,0,0\n", "p.csv:3", "column x: NaN or infinite number ('inf')"),
    ],
)
def test_csv_bad_number_names_its_column_and_value(text: str, key: str, message: str) -> None:
    with pytest.raises(ProblemError) as info:
        read_csv(text, "p.csv")
    assert (info.value.key, info.value.message) == (key, message)


def test_a_byte_order_mark_is_ignored(tmp_path: Path) -> None:
    from gough_design.trajectory import read_path

    plain_csv = "x,y,z,speed\n0,0,0,5\n1,0,0,5\n"
    (tmp_path / "p.csv").write_text(plain_csv, encoding="utf-8-sig")  # Excel's "CSV UTF-8"
    assert (tmp_path / "p.csv").read_bytes().startswith(b"\xef\xbb\xbfx,")
    m = read_path(tmp_path / "p.csv", "p.csv")
    assert m.ends.tolist() == [[1.0, 0.0, 0.0]]
    assert m.speeds.tolist() == [5.0] and m.names() == ["p.csv:3"]
    plain_ngc = "G21 G90\nG1 X10 F600\n"
    (tmp_path / "p.ngc").write_text(plain_ngc, encoding="utf-8-sig")
    m = read_path(tmp_path / "p.ngc", "p.ngc")
    assert m.ends.tolist() == [[10.0, 0.0, 0.0]]
    assert m.speeds.tolist() == [10.0] and m.names() == ["p.ngc:2"]
    # Only a leading mark: one inside the text is still bad input.
    with pytest.raises(ProblemError) as info:
        read_csv("x,y,z\n0,0,0\n\ufeff1,0,0\n", "p.csv")
    assert info.value.key == "p.csv:3"


# --- the loader -----------------------------------------------------------------

HEAD = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
"""

VELOCITY = """
[[constraint]]
kind = "leg_velocity"
max = 0.3
along_path = true
"""


def write(tmp_path: Path, toml: str, files: dict[str, str] | None = None) -> Path:
    for name, text in (files or {}).items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    p = tmp_path / "problem.toml"
    p.write_text(toml)
    return p


def test_trajectory_places_the_platform_centre(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    prog = "G21 G90\nG0 X10 Y0 Z5\nG1 Z-2 F150\nG1 X30 F600\nG0 Z5\n"
    toml = (
        HEAD
        + VELOCITY
        + """
[[trajectory]]
file = "sub/p.ngc"
scale = 0.001
origin = [0.1, -0.2, 1.0]
tool_offset = [0, 0.05, -0.15]
euler_deg = [5, -3, 20]
euler_seq = "xyz"
rapid_speed = 0.2
"""
    )
    path = write(tmp_path, toml, {"sub/p.ngc": prog})
    monkeypatch.chdir("/")  # the file is found relative to the problem file
    problem = load_problem(path)
    rot = Rotation.from_euler("xyz", [5, -3, 20], degrees=True).as_matrix()
    shift = np.array([0.1, -0.2, 1.0]) - rot @ np.array([0, 0.05, -0.15])
    P = np.array([[0, 0, 0], [10, 0, 5], [10, 0, -2], [30, 0, -2], [30, 0, 5]], float)
    C = shift + 0.001 * P
    segs = problem.segments
    assert len(segs) == 4
    for k, s in enumerate(segs):
        np.testing.assert_allclose(s.start, C[k], atol=1e-15)
        np.testing.assert_allclose(s.end, C[k + 1], atol=1e-15)
        np.testing.assert_allclose(s.rotation, rot, atol=1e-15)
    assert [s.name for s in segs] == ["sub/p.ngc:2", "sub/p.ngc:3", "sub/p.ngc:4", "sub/p.ngc:5"]
    assert [s.speed for s in segs] == pytest.approx([0.2, 150 * 0.001 / 60, 600 * 0.001 / 60, 0.2])
    # Without rapid_speed the G0 moves are workspace without a speed.
    path.write_text(toml.replace("rapid_speed = 0.2\n", ""))
    segs = load_problem(path).segments
    assert [s.speed is None for s in segs] == [True, False, False, True]


@pytest.mark.parametrize(
    ("extra", "files", "key"),
    [
        ('[[trajectory]]\nfile = "nope.ngc"\n', {}, "trajectory[1].file"),
        ('[[trajectory]]\nfile = "p.txt"\n', {"p.txt": "G1 X1 F1\n"}, "trajectory[1].file"),
        ('[[trajectory]]\nfile = "p.ngc"\n', {"p.ngc": "(nothing)\n"}, "trajectory[1].file"),
        ('[[trajectory]]\nfile = "p.ngc"\nfeed = 1\n', {"p.ngc": "G1 X1 F1"}, "trajectory[1].feed"),
        (
            '[[trajectory]]\nfile = "p.ngc"\nscale = 0\n',
            {"p.ngc": "G1 X1 F1"},
            "trajectory[1].scale",
        ),
        (
            '[[trajectory]]\nfile = "p.ngc"\norigin = [0, 0]\n',
            {"p.ngc": "G1 X1 F1"},
            "trajectory[1].origin",
        ),
        (
            '[[trajectory]]\nfile = "p.ngc"\neuler_seq = "xxy"\n',
            {"p.ngc": "G1 X1 F1"},
            "trajectory[1].euler_seq",
        ),
        (
            '[[trajectory]]\nfile = "p.ngc"\nrapid_speed = -1\n',
            {"p.ngc": "G1 X1 F1"},
            "trajectory[1].rapid_speed",
        ),
        (
            '[[trajectory]]\nfile = "p.ngc"\narc_tolerance = 0\n',
            {"p.ngc": "G1 X1 F1"},
            "trajectory[1].arc_tolerance",
        ),
        ('[[trajectory]]\nfile = "p.ngc"\n', {"p.ngc": "G1 X1 F1\nG81 Z1\n"}, "p.ngc:2"),
        (
            '[[trajectory]]\nfile = "p.ngc"\nscale = 1e99\n',
            {"p.ngc": "G1 X100 F1"},
            "trajectory[1].file",
        ),
        ("[[segment]]\nfrom = [0, 0, 1]\nto = [1, 0, 1]\nspeed = -1\n", {}, "segment[1].speed"),
        ("[[segment]]\nfrom = [0, 0, 1]\nto = [1, 0, 1]\nname = 3\n", {}, "segment[1].name"),
        ("[[segment]]\nfrom = [0, 0, 1]\nto = [1, 0, 1]\n", {}, "constraint[1].along_path"),
    ],
)
def test_bad_trajectory_input(tmp_path: Path, extra: str, files: dict, key: str, capsys) -> None:  # noqa: ANN001
    path = write(tmp_path, HEAD + VELOCITY + extra, files)
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    assert info.value.key == key
    status = main(["check", str(path), "--R1", "1", "--r1", "0.5"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and key in err and "Traceback" not in err


def test_a_directory_or_a_missing_file_says_which(tmp_path: Path) -> None:
    (tmp_path / "adir.ngc").mkdir()
    path = write(tmp_path, HEAD + VELOCITY + '[[trajectory]]\nfile = "adir.ngc"\n')
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    where = str(tmp_path / "adir.ngc")
    assert info.value.key == "trajectory[1].file"
    assert info.value.message == f"cannot read {where!r}: it is a directory, not a file"
    path.write_text(HEAD + VELOCITY + '[[trajectory]]\nfile = "nope.ngc"\n')
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    where = str(tmp_path / "nope.ngc")
    assert info.value.message == f"cannot read {where!r}: no such file"


def test_csv_speeds_are_per_end_row_and_not_scaled(tmp_path: Path) -> None:
    # Row k's speed is the speed of the move from row k - 1 to row k; the first
    # row's (here 99) belongs to no move.  scale maps lengths only: speeds are
    # already in problem units per second.
    rows = "x,y,z,speed\n0,0,0,99\n10,0,0,0.25\n10,20,0,0.5\n"
    toml = HEAD + VELOCITY + '[[trajectory]]\nfile = "p.csv"\nscale = 0.001\norigin = [0, 0, 1]\n'
    segs = load_problem(write(tmp_path, toml, {"p.csv": rows})).segments
    assert [s.speed for s in segs] == [0.25, 0.5]
    assert [s.name for s in segs] == ["p.csv:3", "p.csv:4"]
    np.testing.assert_allclose(segs[1].end, [0.010, 0.020, 1.0], atol=1e-15)


@pytest.mark.parametrize(
    ("name", "content", "expected"),
    [
        (
            "c.csv",
            "# my path\nx,y,z,speed\n0,0,0,5\n1,0,0,5\n",
            "c.csv:1: '# my path' is not a header",
        ),
        (
            "s.csv",
            "x;y;z;speed\n0;0;0;5\n1;0;0;5\n",
            "s.csv:1: a header of one column 'x;y;z;speed': columns are separated by commas",
        ),
        ("n.csv", "x,y,z,speed\n0,0,0,5\n1,0,abc,5\n", "n.csv:3: column z: 'abc' is not a number"),
        ("adir.ngc", None, "trajectory[1].file: cannot read "),
    ],
)
def test_cli_refuses_a_bad_path_file_in_one_line(  # noqa: ANN001
    tmp_path: Path, name: str, content: str | None, expected: str, capsys
) -> None:
    if content is None:
        (tmp_path / name).mkdir()
    else:
        (tmp_path / name).write_text(content)
    path = write(tmp_path, HEAD + VELOCITY + f'[[trajectory]]\nfile = "{name}"\n')
    out = tmp_path / "o.geojson"
    before = sorted(p.name for p in tmp_path.iterdir())
    status = main(["region", str(path), "-o", str(out)])
    captured = capsys.readouterr()
    assert status == 2 and captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert lines[0].startswith(f"gough-design: error: {path}: {expected}"), lines[0]
    if content is None:
        assert lines[0].endswith("it is a directory, not a file")
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == before


def test_along_path_must_be_boolean(tmp_path: Path) -> None:
    seg = "[[segment]]\nfrom = [0, 0, 1]\nto = [1, 0, 1]\nspeed = 1\n"
    path = write(tmp_path, HEAD + VELOCITY.replace("true", "1") + seg)
    with pytest.raises(ProblemError, match=r"constraint\[1\].along_path"):
        load_problem(path)


def test_many_plain_segments_load_like_one_by_one(tmp_path: Path) -> None:
    """The batch path of the loader and the per-segment path agree, bit for bit."""
    rng = np.random.default_rng(3)
    rows = []
    for k in range(40):
        a, b = rng.uniform(-0.3, 0.3, 3) + [0, 0, 1], rng.uniform(-0.3, 0.3, 3) + [0, 0, 1]
        e = [0, 0, int(k % 3) * 5]
        extra = f'speed = {k / 10}\nname = "s{k}"\n' if k % 2 else ""
        rows.append(
            f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\neuler_deg = {e}\n{extra}"
        )
    path = write(tmp_path, HEAD + VELOCITY + "\n".join(rows))
    batch = load_problem(path).segments
    # One bad value sends everything through the one-by-one path: same segments
    # but for that one, and the message names it.
    bad = rows[:]
    bad[7] = bad[7].replace("speed = 0.7", "speed = -0.7")
    path.write_text(HEAD + VELOCITY + "\n".join(bad))
    with pytest.raises(ProblemError, match=r"segment\[8\].speed"):
        load_problem(path)
    single = [load_problem(write(tmp_path, HEAD + VELOCITY + r)).segments[0] for r in rows[1::2]]
    for s, t in zip(batch[1::2], single, strict=True):
        assert s.start.tolist() == t.start.tolist() and s.end.tolist() == t.end.tolist()
        assert s.rotation.tolist() == t.rotation.tolist()
        assert (s.name, s.speed) == (t.name, t.speed)
    assert batch[0].name is None and batch[0].speed is None
    np.testing.assert_allclose(
        batch[4].rotation, Rotation.from_euler("xyz", [0, 0, 5], degrees=True).as_matrix()
    )


# --- along_path: the semantics, against dense sampling ---------------------------

PATH = (
    HEAD
    + """
[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]
speed = 0.5
name = "pass 1"

[[segment]]
from = [ 0.3, -0.2, 1.1]
to   = [ 0.3,  0.3, 1.2]
euler_deg = [0, 0, 10]
speed = 0.2

[[segment]]
from = [ 0.3,  0.3, 1.2]
to   = [-0.3,  0.3, 1.0]
euler_deg = [5, 0, -10]

[[constraint]]
kind = "leg_velocity"
max = 0.3
along_path = true
velocities = [[0.0, 0.0, 0.25]]
"""
)

SEGS = [  # (from, to, euler, path speed or None)
    ([-0.3, -0.2, 1.0], [0.3, -0.2, 1.1], [0, 0, 0], 0.5),
    ([0.3, -0.2, 1.1], [0.3, 0.3, 1.2], [0, 0, 10], 0.2),
    ([0.3, 0.3, 1.2], [-0.3, 0.3, 1.0], [5, 0, -10], None),
]
BASE = [-15, 15, 105, 135, 225, 255]
PLAT = [-45, 45, 75, 165, 195, 285]


def sampled_worst(R1: float, r1: float, samples: int = 20001) -> tuple[float, int, int]:
    """Largest |leg speed| by dense sampling: (speed, leg from 1, segment from 1)."""
    lam = np.linspace(0, 1, samples)[:, None]
    best = (-1.0, 0, 0)
    for k, (a, b, e, speed) in enumerate(SEGS, start=1):
        a, b = np.array(a), np.array(b)
        rot = Rotation.from_euler("xyz", e, degrees=True).as_matrix()
        vels = [np.array([0.0, 0.0, 0.25])]
        if speed is not None:
            vels.append(speed * (b - a) / np.linalg.norm(b - a))
        C = a + lam * (b - a)
        for leg, (ab, pb) in enumerate(zip(BASE, PLAT, strict=True), start=1):
            u = np.array([math.cos(math.radians(ab)), math.sin(math.radians(ab)), 0])
            v = np.array([math.cos(math.radians(pb)), math.sin(math.radians(pb)), 0])
            AB = C + r1 * (rot @ v) - R1 * u
            n = AB / np.linalg.norm(AB, axis=1, keepdims=True)
            for V in vels:
                s = float(np.max(np.abs(n @ V)))
                if s > best[0]:
                    best = (s, leg, k)
    return best


@pytest.mark.parametrize("design", [(1.0, 0.5), (1.6, 0.2), (0.4, 1.1), (1.9, 1.9), (0.1, 0.1)])
def test_check_path_velocity_against_sampling(tmp_path: Path, design: tuple[float, float]) -> None:
    problem = load_problem(write(tmp_path, PATH))
    answer = check(problem, *design)
    row = answer["constraints"][0]
    speed, leg, seg = sampled_worst(*design)
    assert row["max_speed"] >= speed - 1e-12
    assert row["max_speed"] <= speed + 1e-6
    assert row["ok"] == (row["max_speed"] <= 0.3)
    if row["pose"]["segment"] == 1:
        assert row["pose"]["name"] == "pass 1"
    else:
        assert "name" not in row["pose"]


def test_region_path_velocity_against_sampling(tmp_path: Path) -> None:
    problem = load_problem(write(tmp_path, PATH))
    region = correct_region(problem)[None]

    rng = np.random.default_rng(7)
    pts = rng.uniform(0, 2, (150, 2))
    agree = 0
    for R1, r1 in pts:
        speed = sampled_worst(R1, r1, 4001)[0]
        if abs(speed - 0.3) < 2e-3:
            continue  # too near the boundary for sampling to tell
        inside = region.contains(shapely.Point(R1, r1))
        assert inside == (speed <= 0.3), (R1, r1, speed)
        agree += 1
    assert agree > 100


# --- the plunge: a fast feed on one segment no longer empties the region ----------

PLUNGE = (
    HEAD
    + """
[[segment]]
from = [0.0, 0.0, 1.1]
to   = [0.0, 0.0, 1.0]
speed = 0.12     # the plunge
name = "plunge"

[[segment]]
from = [0.0, 0.0, 1.0]
to   = [0.3, 0.0, 1.0]
speed = 0.05

[[segment]]
from = [0.3, 0.0, 1.0]
to   = [0.3, 0.3, 1.0]
speed = 0.05

[[constraint]]
kind = "leg_velocity"
max = 0.1
along_path = true
"""
)


def test_plunge_velocity_applies_to_the_plunge_only(tmp_path: Path) -> None:
    along = load_problem(write(tmp_path, PLUNGE))
    # The old way: the plunge velocity at every pose.
    everywhere = load_problem(
        write(
            tmp_path,
            PLUNGE.replace(
                "along_path = true", "velocities = [[0, 0, -0.12], [0.05, 0, 0], [0, 0.05, 0]]"
            ),
        )
    )
    ra, rb = correct_region(along)[None], correct_region(everywhere)[None]
    # Applied everywhere, the plunge feed costs half the region.
    assert rb.difference(ra).area < 1e-9 and ra.area > rb.area + 1.0
    p = ra.difference(rb).representative_point()
    design = (p.x, p.y)
    assert check(along, *design)["feasible"] and not check(everywhere, *design)["feasible"]
    # Hand check at that design: the plunge's speed on the other segments would
    # exceed the bound, on the plunge itself it does not.
    R1, r1 = design
    lam = np.linspace(0, 1, 20001)[:, None]
    ends = [
        ([0, 0, 1.1], [0, 0, 1.0]),
        ([0, 0, 1.0], [0.3, 0, 1.0]),
        ([0.3, 0, 1.0], [0.3, 0.3, 1.0]),
    ]
    plunge = np.array([0, 0, -0.12])
    worst = []
    for a, b in ends:
        C = np.array(a) + lam * (np.array(b) - np.array(a))
        w = 0.0
        for ab, pb in zip(BASE, PLAT, strict=True):
            u = np.array([math.cos(math.radians(ab)), math.sin(math.radians(ab)), 0])
            v = np.array([math.cos(math.radians(pb)), math.sin(math.radians(pb)), 0])
            AB = C + r1 * v - R1 * u
            w = max(w, float(np.max(np.abs(AB @ plunge) / np.linalg.norm(AB, axis=1))))
        worst.append(w)
    assert worst[0] <= 0.1 + 1e-9 and max(worst[1:]) > 0.1


def test_check_table_and_json_name_the_segment(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    path = write(tmp_path, PLUNGE)
    assert main(["check", str(path), "--R1", "1.0", "--r1", "0.1", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["constraints"][0]
    assert row["pose"]["segment"] in (1, 2, 3)
    if row["pose"]["segment"] == 1:
        assert row["pose"]["name"] == "plunge"
    assert main(["check", str(tmp_path / "problem.toml"), "--R1", "0.5", "--r1", "0.05"]) == 0


def test_certified_engine_reads_along_path(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """verify and pave take along_path (tests/test_certify_paths.py checks the values)."""
    problem = load_problem(write(tmp_path, PLUNGE))
    status = main(["verify", str(tmp_path / "problem.toml"), "--R1", "1", "--r1", "0.5"])
    out = capsys.readouterr().out
    assert status == 0 and "segment 1 (plunge)" in out and "velocity path" in out
    assert problem.constraints[0].along_path


def test_only_zero_path_speeds(tmp_path: Path) -> None:
    """Speed 0 is a speed (not bad input) but no velocity: every design is fine."""
    seg = "[[segment]]\nfrom = [0, 0, 1]\nto = [0.2, 0, 1]\nspeed = 0\n"
    problem = load_problem(write(tmp_path, HEAD + VELOCITY + seg))
    row = check(problem, 1.0, 0.5)["constraints"][0]
    assert row["ok"] and row["max_speed"] == 0.0
    assert correct_region(problem)[None].area == pytest.approx(4.0)


@given(
    cx=st.floats(-50, 50),
    cy=st.floats(-50, 50),
    r=st.floats(0.5, 100),
    a0=st.floats(-math.pi, math.pi),
    sweep=st.floats(0.05, 2 * math.pi - 0.05),
    clockwise=st.booleans(),
    form=st.sampled_from(["IJ", "R"]),
    tol=st.sampled_from([0.001, 0.01, 0.1, 1.0]),
)
def test_random_arcs(cx, cy, r, a0, sweep, clockwise, form, tol) -> None:  # noqa: ANN001
    """Any arc: chords end to end on the circle, equal angles, the fewest within tol."""
    signed = -sweep if clockwise else sweep
    sx, sy = cx + r * math.cos(a0), cy + r * math.sin(a0)
    ex, ey = cx + r * math.cos(a0 + signed), cy + r * math.sin(a0 + signed)
    if form == "IJ":
        words = f"I{cx - sx:.12f} J{cy - sy:.12f}"
    else:
        words = f"R{r if sweep <= math.pi else -r:.12f}"
    text = f"G0 X{sx:.12f} Y{sy:.12f}\nG{2 if clockwise else 3} X{ex:.12f} Y{ey:.12f} {words} F60"
    m = gcode(text, tol)
    keep = m.lines == 2  # the G0 may be of zero length (dropped), or not
    m = m.__class__(*(a[keep] for a in (m.starts, m.ends, m.speeds, m.lines, m.rapid)), m.label)
    n = fewest_chords(r, sweep, tol)
    # Written to 12 decimals, the angle may round to one chord either side of a
    # bound; never more.
    assert abs(len(m) - n) <= 1
    pts = np.vstack([m.starts, m.ends[-1:]])[:, :2]
    np.testing.assert_allclose(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy), r, atol=1e-6 * (1 + r))
    ang = np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx)
    off = np.diff(ang) - signed / len(m)  # each chord's angle, modulo a turn
    np.testing.assert_allclose(np.angle(np.exp(1j * off)), 0.0, atol=1e-6)
    mid = (m.starts[:, :2] + m.ends[:, :2]) / 2
    assert np.all(r - np.hypot(mid[:, 0] - cx, mid[:, 1] - cy) <= tol * (1 + 1e-6) + 1e-9)


def test_pocket_example(capsys) -> None:  # noqa: ANN001
    """docs/examples/pocket.toml loads, names its moves and has a non-empty region."""
    path = Path(__file__).parent.parent / "docs" / "examples" / "pocket.toml"
    problem = load_problem(path)
    names = {s.name.split(":")[0] for s in problem.segments}
    assert names == {"pocket.ngc"}
    # Feeds in mm/s: plunges F150 (2.5), cuts F600 (10), rapids at rapid_speed = 10.
    assert {round(s.speed, 9) for s in problem.segments} == {2.5, 10.0}
    region = correct_region(problem)[None]
    assert not region.is_empty
    p = region.representative_point()
    assert check(problem, p.x, p.y)["feasible"]


def test_verify_names_the_segment(tmp_path: Path) -> None:
    """A named segment's witness pose in verify carries its name (no along_path here)."""
    from gough_design.certify import verify

    text = HEAD + (
        '[[segment]]\nfrom = [-0.3, -0.2, 1.0]\nto = [0.3, -0.2, 1.1]\nname = "only one"\n'
        '[[constraint]]\nkind = "leg_velocity"\nmax = 0.3\nvelocities = [[0, 0, 0.4]]\n'
    )
    answer = verify(load_problem(write(tmp_path, text)), 1.0, 0.5)
    pose = answer["constraints"][0]["max_speed"]["witness"]["pose"]
    assert pose["segment"] == 1 and pose["name"] == "only one"


def test_exact_engine_names_a_trajectory_move_by_its_line(tmp_path: Path) -> None:
    """An orientation range on a trajectory: the refusal names FILE:LINE (the contract)."""
    from gough_design.errors import UnsupportedError

    toml = (
        HEAD
        + VELOCITY
        + """
[[trajectory]]
file = "w.csv"
origin = [0, 0, 1]
euler_range_deg = [[-1, 1], [0, 0], [0, 0]]
"""
    )
    p = write(tmp_path, toml, {"w.csv": "x,y,z,speed\n0,0,0,0.5\n0.1,0,0,0.5\n0.1,0.1,0,0.5\n"})
    with pytest.raises(UnsupportedError, match=r"^w\.csv:3 \(segment\[1\]\)\.euler_range_deg: "):
        correct_region(load_problem(p))
