"""G-code as LinuxCNC reads it (``gough_design.gcode``).

Every expected path is written here by hand from LinuxCNC's G-code and
O-code documentation (the canned-cycle examples are the documentation's own,
with the moves it lists), or computed here (circles by their parametrisation,
expressions by Python's arithmetic, orientations by SciPy); never by the code
under test.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gough_design import gcode, load_problem
from gough_design.cli import main
from gough_design.errors import ProblemError
from gough_design.gcode import GcodeWarning, read_gcode
from gough_design.trajectory import read_path


def read(text: str, tol: float = 0.01, **kw):  # noqa: ANN003, ANN201 - a Moves
    """Read ``text`` in G21 (no unit warning), the first line being line 1 of the text."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", GcodeWarning)
        return read_gcode("G21\n" + text, "p.ngc", arc_tolerance=tol, **kw)


def points(m) -> np.ndarray:  # noqa: ANN001
    """The path as its vertices: the first start, then every end."""
    return np.vstack([m.starts[:1], m.ends])


def refused(text: str, line: int, *needles: str, **kw) -> str:  # noqa: ANN003
    with pytest.raises(ProblemError) as info:
        read(text, **kw)
    assert info.value.key == f"p.ngc:{line + 1}", info.value  # +1: read's G21 line
    for needle in needles:
        assert needle in info.value.message, info.value.message
    return info.value.message


def fewest_chords(r: float, sweep: float, tol: float) -> int:
    n = 1
    while r * (1 - math.cos(abs(sweep) / (2 * n))) > tol:
        n += 1
    return n


def circle(centre, r, a0, sweep, n, first: int, second: int, normal=None):  # noqa: ANN001, ANN201
    """n + 1 equal-angle points of an arc in the plane of axes (first, second)."""
    ang = a0 + sweep * np.arange(n + 1) / n
    pts = np.zeros((n + 1, 3))
    pts[:, first] = centre[0] + r * np.cos(ang)
    pts[:, second] = centre[1] + r * np.sin(ang)
    if normal is not None:
        axis, z0, z1 = normal
        pts[:, axis] = np.linspace(z0, z1, n + 1)
    return pts


# --- arcs in every plane, helices, path control, comments, the program end ------------


def test_full_circles_with_only_centre_words() -> None:
    # From (8, 0): G3 I-8 J0 is a whole counter-clockwise turn around the origin.
    m = read("G0 X8\nG3 I-8 J0 F60\n")
    arc = m.lines == 3
    n = fewest_chords(8, 2 * math.pi, 0.01)
    assert arc.sum() == n
    np.testing.assert_allclose(
        np.vstack([m.starts[arc][:1], m.ends[arc]]),
        circle((0, 0), 8, 0.0, 2 * math.pi, n, 0, 1),
        atol=1e-9,
    )
    # From the origin: G2 J-1 turns clockwise around (0, -1), starting at 90 degrees.
    m = read("G2 J-1 F60\n")
    n = fewest_chords(1, 2 * math.pi, 0.01)
    np.testing.assert_allclose(
        points(m), circle((0, -1), 1, math.pi / 2, -2 * math.pi, n, 0, 1), atol=1e-9
    )


def test_xz_plane_runs_from_z_to_x() -> None:
    # G18: LinuxCNC's arcs run in (Z, X) (interp_cycles.cc: first = Z, second = X),
    # so G3 turns from +Z towards +X. From X10 (angle 90 deg in (Z, X)) to Z10
    # (angle 0) counter-clockwise: the long way, 270 degrees, through Z = -10.
    m = read("G0 X10\nG18 G3 X0 Z10 I-10 K0 F60\n")
    arc = m.lines == 3
    n = fewest_chords(10, 1.5 * math.pi, 0.01)
    assert arc.sum() == n
    expect = circle((0, 0), 10, math.pi / 2, 1.5 * math.pi, n, 2, 0)
    np.testing.assert_allclose(np.vstack([m.starts[arc][:1], m.ends[arc]]), expect, atol=1e-9)
    assert m.ends[arc][:, 2].min() == pytest.approx(-10, abs=0.01)  # within a sagitta


def test_yz_plane_r_form() -> None:
    # G19: (Y, Z). G2 R10 from Y10 to Z10: the short clockwise arc around (Y10, Z10),
    # from -90 deg to -180 deg.
    m = read("G0 Y10\nG19 G2 Y0 Z10 R10 F60\n")
    arc = m.lines == 3
    n = fewest_chords(10, math.pi / 2, 0.01)
    expect = circle((10, 10), 10, -math.pi / 2, -math.pi / 2, n, 1, 2)
    np.testing.assert_allclose(np.vstack([m.starts[arc][:1], m.ends[arc]]), expect, atol=1e-9)
    # and with J K centre words: the same arc.
    m2 = read("G0 Y10\nG19 G2 Y0 Z10 J0 K10 F60\n")
    np.testing.assert_allclose(m2.ends, m.ends, atol=1e-9)


def test_helix_is_linear_in_the_third_axis_and_p_adds_turns() -> None:
    m = read("G0 X10\nG3 X-10 Y0 Z5 I-10 J0 F600\n")
    arc = m.lines == 3
    n = fewest_chords(10, math.pi, 0.01)
    expect = circle((0, 0), 10, 0.0, math.pi, n, 0, 1, normal=(2, 0.0, 5.0))
    np.testing.assert_allclose(np.vstack([m.starts[arc][:1], m.ends[arc]]), expect, atol=1e-9)
    # Duration: the helix's length over the feed (600 mm/min), split evenly.
    length = math.hypot(math.pi * 10, 5)
    assert m.durations[arc].sum() == pytest.approx(60 * length / 600)
    # P2: one more whole turn (LinuxCNC's "turn" of arc_data_ijk).
    m = read("G0 X10\nG3 X-10 Y0 I-10 J0 P2 F600\n")
    arc = m.lines == 3
    n = fewest_chords(10, 3 * math.pi, 0.01)
    np.testing.assert_allclose(
        np.vstack([m.starts[arc][:1], m.ends[arc]]),
        circle((0, 0), 10, 0.0, 3 * math.pi, n, 0, 1),
        atol=1e-9,
    )


def test_path_control_and_block_delete_and_comments() -> None:
    m = read("G64 P0.01 Q0.001\nG61\nG61.1\nG64\n/G1 X5 F10\n/ G0 Y9\nG1 X1 F10\n")
    assert m.ends.tolist() == [[1, 0, 0]]
    assert m.names() == ["p.ngc:8"]


def test_latin1_comment_reads_and_non_ascii_code_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "p.ngc"
    f.write_bytes(b"G21 (caf\xe9 cr\xe8me)\nG1 X2 F60 ; \xb0C\n")
    m = read_path(f, "p.ngc")
    assert m.ends.tolist() == [[2, 0, 0]]
    f.write_bytes("G21\nG1 X2 F60 (ok é)\nG1 Xé2\n".encode())
    with pytest.raises(ProblemError) as info:
        read_path(f, "p.ngc")
    assert info.value.key == "p.ngc:3" and "non-ASCII" in info.value.message


def test_arc_end_tolerances_are_linuxcncs() -> None:
    # I J K arcs: the end may be off the circle by 2 * 0.01 * sqrt(2) = 0.0283 mm
    # (CENTER_ARC_RADIUS_TOLERANCE_MM) when the error is over 0.1 % of the radius.
    m = read("G0 X10\nG3 X0 Y10.028 I-10 J0 F60\n")
    assert m.ends[-1].tolist() == [0, 10.028, 0]  # the end is the programmed one
    # the radius goes from 10 to 10.028 linearly in the angle (LinuxCNC's spiral)
    mid = m.ends[len(m) // 2 - 1]
    assert 10 < math.hypot(mid[0], mid[1]) < 10.028
    message = refused("G0 X10\nG3 X0 Y10.029 I-10 J0 F60\n", 2, "not on the circle", "mm")
    assert "10.029" in message
    # In inches: 0.0028 in (CENTER_ARC_RADIUS_TOLERANCE_INCH), the message in inches.
    read("G20 G0 X1\nG3 X0 Y1.0028 I-1 J0 F60\n")
    message = refused("G20 G0 X1\nG3 X0 Y1.0029 I-1 J0 F60\n", 2, "not on the circle", " in")
    assert "1.0029" in message
    # Under 0.1 % of the radius, up to 100 times the tolerance: a 1000 mm arc 0.5 mm off.
    read("G0 X1000\nG3 X0 Y1000.5 I-1000 J0 F60\n", tol=1.0)
    refused("G0 X1000\nG3 X0 Y1003 I-1000 J0 F60\n", 2, "not on the circle")
    # R form: the half chord may exceed R by 0.00127 mm (RADIUS_TOLERANCE_MM).
    m = read("G2 X10.002 Y0 R5 F60\n")
    assert m.ends[-1].tolist() == [10.002, 0, 0]
    refused("G2 X10.003 Y0 R5 F60\n", 1, "smaller than half the chord")
    read("G20 G2 X1.0001 Y0 R0.5 F60\n")  # 0.00005 in over
    refused("G20 G2 X1.0002 Y0 R0.5 F60\n", 1, "smaller than half the chord", "in")


@pytest.mark.parametrize("end", ["M2", "M30", "M02", "%"])
def test_nothing_after_the_end_is_read(end: str) -> None:
    text = f"G21\nG1 X1 F60\n{end}\nG1 X50\nthis is not G-code [\n"
    if end == "%":
        text = "\n%\n" + text  # the first % opens the program, the next one closes it
    m = read_gcode(text, "p.ngc")
    assert m.ends.tolist() == [[1, 0, 0]]


def test_zero_feed_and_g80_are_refused_as_linuxcnc_does() -> None:
    refused("G1 X10 F0\n", 1, "zero feed", "G1")
    refused("G1 X10\n", 1, "zero feed")  # no F yet: LinuxCNC's feed is 0
    refused("G1 X1 F60\nF0\nG2 X2 Y1 R1\n", 3, "zero feed", "G2")
    refused("G1 X1 F60\nG80\nX20\n", 3, "G80")
    refused("G2 X1 Y1 R1 F60\nG80 X20\n", 2, "axis words with G80")
    refused("G81 X1 Y1 Z-1 R1 F60\nG80\nY3\n", 3, "after G80")


def test_a_file_without_units_is_millimetres_with_one_warning() -> None:
    with pytest.warns(GcodeWarning, match=r"^p\.ngc:2: no G20/G21.*millimetres") as got:
        m = read_gcode("(no units)\nG1 X1 F60\nG1 X2\nG21 G1 X3\n", "p.ngc")
    assert len(got) == 1
    assert m.ends[:, 0].tolist() == [1, 2, 3]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_gcode("G20\nG1 X1 F60\n", "p.ngc")
        read_gcode("G4 P1\n", "p.ngc")  # no move, nothing assumed


HEAD = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.5, 2.0]
r1 = [0.2, 1.0]
[[constraint]]
kind = "leg_length"
min = 0.1
max = 10.0
"""


def problem(tmp_path: Path, program: str, extra: str = "") -> Path:
    (tmp_path / "p.ngc").write_text(program)
    path = tmp_path / "problem.toml"
    path.write_text(
        HEAD + f'[[trajectory]]\nfile = "p.ngc"\nscale = 0.001\norigin = [0, 0, 1]\n{extra}'
    )
    return path


def test_cli_prints_the_units_warning_once(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    path = problem(tmp_path, "G1 X10 F600\nG1 Y10\n")
    assert main(["check", str(path), "--R1", "1", "--r1", "0.5"]) == 0
    err = capsys.readouterr().err
    assert err.count("warning") == 1 and "p.ngc:1" in err and "millimetres" in err


# --- the contract's list -----------------------------------------------------------------


def test_absolute_arc_centres() -> None:
    # G90.1: I J are the centre's coordinates (with G92 offsets), not increments.
    m = read("G0 X10\nG90.1 G3 X0 Y10 I0 J0 F60\n")
    m2 = read("G0 X10\nG3 X0 Y10 I-10 J0 F60\n")
    np.testing.assert_allclose(m.ends, m2.ends)
    refused("G0 X10\nG90.1 G3 X0 Y10 I0 F60\n", 2, "J missing")
    m3 = read("G0 X10\nG90.1\nG91.1\nG3 X0 Y10 I-10 J0 F60\n")
    np.testing.assert_allclose(m3.ends, m2.ends)


def test_inverse_time_and_feeds() -> None:
    # G94: duration = length / feed. G93: 1/F minutes, F on every feed line.
    m = read("G1 X30 F600\nG93 G1 X60 F2\nG1 Y40 F0.5\nG94 G1 X0 F1200\nG0 Z9\n")
    np.testing.assert_allclose(m.durations[:4], [3.0, 30.0, 120.0, 3.0])
    np.testing.assert_allclose(m.speeds[:4], [10.0, 1.0, 40 / 120, 20.0])
    assert math.isnan(m.durations[4]) and math.isnan(m.speeds[4])
    refused("G93 G1 X1 F2\nX2\n", 2, "inverse time")
    refused("G93 G81 X1 Y1 Z-1 R1 F2\n", 1, "inverse time")
    # An inch feed: F10 in/min over 1 in is 6 s.
    m = read("G20 G1 X1 F10\n")
    assert m.durations.tolist() == [6.0]


def test_dwell_tool_length_and_modes_do_not_move() -> None:
    m = read("G1 X1 F60\nG4 P2.5\nG43 H1 Z50\nG43.1 Z40\nG49\nG54 G40 G17 G97 S100 M3 T1 M6\n")
    # G43 lines move as programmed: the programmed point is the tool tip.
    assert m.ends.tolist() == [[1, 0, 0], [1, 0, 50], [1, 0, 40]]
    refused("G1 X1 F60\nG4\n", 2, "dwell")


def test_home_positions() -> None:
    home = [100.0, 200.0, 50.0]
    # G28 alone: a rapid to home. G28 G91 Z0: through the current point, Z only.
    m = read("G0 X1 Y2 Z3\nG28\n", home=home)
    assert m.ends[-1].tolist() == home and m.rapid[-1]
    m = read("G0 X1 Y2 Z3\nG28 G91 Z0\n", home=home)
    assert m.ends.tolist() == [[1, 2, 3], [1, 2, 50]]
    # G28 X5 (absolute): to the intermediate point X5, then X home only.
    m = read("G0 X1 Y2 Z3\nG30 X5\n", home=home)
    assert m.ends.tolist() == [[1, 2, 3], [5, 2, 3], [100, 2, 3]]
    # home in inches in a G20 program.
    m = read("G20\nG28\n", home=[1, 2, 3])
    np.testing.assert_allclose(m.ends[-1], [25.4, 50.8, 76.2])
    # G28.1 stores the current position.
    m = read("G0 X7 Y8 Z9\nG28.1\nG0 X0 Y0 Z0\nG28\n")
    assert m.ends[-1].tolist() == [7, 8, 9]
    refused("G1 X1 F60\nG28 G91 Z0\n", 2, "home = [x, y, z]", "[[trajectory]]")


def test_g92_offsets_and_g53() -> None:
    m = read(
        "G0 X10 Y5\n"
        "G92 X0 Y0\n"  # here is now (0, 0): offsets (10, 5)
        "G1 X5 F60\n"  # machine X15
        "G53 G0 X0\n"  # machine X0
        "G0 Y0\n"  # program Y0: machine Y5 (it is already)
        "G92.2\n"  # offsets off, kept
        "G0 X1\n"  # machine X1
        "G92.3\n"  # offsets back
        "G0 X1\n"  # machine X11
        "G92.1\n"  # off and cleared
        "G92.3\n"
        "G0 X2\n"  # machine X2
        "G91 G92 Z3\n"  # G92 values are absolute: Z here is now 3
        "G90 G0 Z0\n"  # machine Z-3
    )
    assert m.ends.tolist() == [
        [10, 5, 0],
        [15, 5, 0],
        [0, 5, 0],
        [1, 5, 0],
        [11, 5, 0],
        [2, 5, 0],
        [2, 5, -3],
    ]
    refused("G1 X1 F60\nG53 G2 X1 Y1 R1\n", 2, "G53")


def test_g81_examples_of_the_linuxcnc_documentation() -> None:
    # G-code docs, G81 Example 1: from (1, 2, 3), "G90 G98 G81 X4 Y5 Z1.5 R2.8".
    m = read("G0 X1 Y2 Z3\nG90 G98 G81 X4 Y5 Z1.5 R2.8 F10\n")
    assert points(m)[1:].tolist() == [[1, 2, 3], [4, 5, 3], [4, 5, 2.8], [4, 5, 1.5], [4, 5, 3]]
    assert m.rapid.tolist() == [True, True, True, False, True]
    # Example 2: "G91 G98 G81 X4 Y5 Z-0.6 R1.8 L3" from (1, 2, 3): clear Z 4.8,
    # bottom 4.2, holes at (5, 7), (9, 12), (13, 17).
    m = read("G0 X1 Y2 Z3\nG91 G98 G81 X4 Y5 Z-0.6 R1.8 L3 F10\n")
    expect = [[1, 2, 3], [1, 2, 4.8]]
    for x, y in ((5, 7), (9, 12), (13, 17)):
        expect += [[x, y, 4.8], [x, y, 4.2], [x, y, 4.8]]
    np.testing.assert_allclose(points(m)[1:], expect, atol=1e-12)
    # G80 Example 1: eight holes, Z sticky; the Z0.5 line changes the depth.
    m = read(
        "G90 G0 X0 Y0 Z0\nG1 X0 G4 P0.1 F10\nG81 X1 Y0 Z0 R1\nX2\nX3\nX4\nY1 Z0.5\n"
        "X3\nX2\nX1\nG80\nG0 X0\nY0\nZ0\nM2\n"
    )
    bottoms = m.ends[~m.rapid]
    assert bottoms.tolist() == [
        [1, 0, 0],
        [2, 0, 0],
        [3, 0, 0],
        [4, 0, 0],
        [4, 1, 0.5],
        [3, 1, 0.5],
        [2, 1, 0.5],
        [1, 1, 0.5],
    ]
    assert m.ends[-1].tolist() == [0, 0, 0]


def test_g98_g99_and_the_other_cycles() -> None:
    # G99: retract to R, not to the start; G98 keeps the start level over a series.
    m = read("G0 Z10\nG99 G81 X1 Z-2 R1 F60\nX2\n")
    assert points(m)[1:].tolist() == [
        [0, 0, 10],
        [1, 0, 10],
        [1, 0, 1],
        [1, 0, -2],
        [1, 0, 1],
        [2, 0, 1],
        [2, 0, -2],
        [2, 0, 1],
    ]
    # G83: Q pecks from R, back to R, down to 1 mm (default clearance) above.
    m = read("G0 Z5\nG98 G83 X0 Z-5 R1 Q2.5 F60\n")
    assert points(m)[1:].tolist() == [
        [0, 0, 5],
        [0, 0, 1],
        [0, 0, -1.5],
        [0, 0, 1],
        [0, 0, -0.5],
        [0, 0, -4],
        [0, 0, 1],
        [0, 0, -3],
        [0, 0, -5],
        [0, 0, 5],
    ]
    # G73 with D0.2: chip breaks of 0.2, no return to R.
    m = read("G0 Z5\nG98 G73 X0 Z-4 R1 Q2 D0.2 F60\n")
    np.testing.assert_allclose(points(m)[2:, 2], [1, -1, -0.8, -3, -2.8, -4, 5], atol=1e-12)
    # G85: feed in and feed out to R, then rapid to clear. G89: dwell, feed out to clear.
    # G82 and G86: dwell, rapid out. G84 and G74: feed in, feed out.
    for code, rapids in (
        ("G85", [True, True, False, False, True]),
        ("G89 P1", [True, True, False, False]),
        ("G82 P1", [True, True, False, True]),
        ("G86 P1", [True, True, False, True]),
        ("G84", [True, True, False, False]),
        ("G74", [True, True, False, False]),
    ):
        m = read(f"G0 Z5\nG98 {code} X1 Z-1 R1 F60\n")
        assert m.rapid.tolist()[1:] == rapids, code  # after the G0 Z5
        assert m.ends[-1].tolist() == [1, 0, 5], code
    refused("G81 X1 Z2 R1 F60\n", 1, "below")
    refused("G83 X1 Z-2 R1 F60\n", 1, "Q word")
    refused("G82 X1 Z-2 R1 F60\n", 1, "P word")
    refused("G81 X1 Z-2 R1 L0 F60\n", 1, "L")
    refused("G88 X1 Z-2 R1 P1 F60\n", 1, "G88")


def test_canned_cycle_in_the_xz_plane() -> None:
    # G18: the cycle runs along Y (the normal), holes in (Z, X).
    m = read("G0 Y5\nG18 G98 G81 X2 Z3 Y-1 R1 F60\n")
    assert points(m)[1:].tolist() == [[0, 5, 0], [2, 5, 3], [2, 1, 3], [2, -1, 3], [2, 5, 3]]


EXPRESSIONS = [
    ("1 + 2 * 3", 1 + 2 * 3),
    ("2 ** 3 ** 2", (2**3) ** 2),  # left to right, as LinuxCNC
    ("12 / 2 / 3", 12 / 2 / 3),
    ("2 - 3 - 4", 2 - 3 - 4),
    ("7 MOD 3", 1.0),
    ("-7 MOD 3", 2.0),  # LinuxCNC adds |b| to a negative fmod
    ("1 EQ 1", 1.0),
    ("1 NE 1", 0.0),
    ("3 GT 2 AND 1 LT 0", 0.0),
    ("1 GE 1 OR 0", 1.0),
    ("1 XOR 1", 0.0),
    ("2 LE 1 XOR 1", 1.0),
    ("ATAN[1]/[-1]", math.degrees(math.atan2(1, -1))),
    ("SIN[30] + COS[60]", math.sin(math.radians(30)) + math.cos(math.radians(60))),
    ("TAN[45]", math.tan(math.radians(45))),
    ("ASIN[0.5] + ACOS[0]", math.degrees(math.asin(0.5)) + 90.0),
    ("FIX[-2.5] + FUP[2.1]", -3 + 3),
    ("ROUND[2.5] * 10 + ROUND[-2.5]", 30 - 3),
    ("ABS[-3] + SQRT[16]", 7.0),
    ("LN[EXP[2]]", 2.0),
    ("[1 + 2] * -[3]", -9.0),
    ("-SIN[90]", -1.0),
]


@pytest.mark.parametrize(("expr", "value"), EXPRESSIONS)
def test_expressions(expr: str, value: float) -> None:
    m = read(f"G0 X[{expr}] Y1\n")
    assert m.ends[0][0] == pytest.approx(value, abs=1e-12)


def test_parameters() -> None:
    m = read(
        "#1 = 5\n"
        "#<depth> = [#1 * 2]\n"
        "#<_g> = 3\n"
        "#[#1 + 1] = 7\n"  # #6
        "##1 = 8\n"  # #5 = 8
        "G0 X#<depth> Y#6 Z#5\n"
        "#1 = 1\n"
        "#1 = 2 #2 = #1\n"  # settings take effect after the line is read
        "G0 X#2 Y#<_g> Z[EXISTS[#<depth>] + EXISTS[#<nope>] * 10]\n"
        "G0 X#<_x> Y#3\n"  # #<_x>: the current X; #3 was never set: 0
    )
    assert m.ends.tolist() == [[10, 7, 8], [1, 3, 1], [1, 0, 1]]
    refused("G0 X#<nope>\n", 1, "not defined")
    refused("#5602 = 1\n", 1, "out of range")  # LinuxCNC: #1 to #5601
    refused("G0 X[1/0]\n", 1, "division by zero")
    refused("G0 X[SQRT[-1]]\n", 1, "SQRT")


def test_subroutines_and_their_scopes() -> None:
    m = read(
        "#1 = 100\n"
        "#<here> = 1\n"
        "o<move> sub\n"
        "  #<here> = 50\n"  # local to the sub
        "  #<_seen> = #1\n"  # global
        "  G1 X#1 Y#2 F60\n"
        "  o<move> return [#1 + #2]\n"
        "  G1 X999\n"  # not run
        "o<move> endsub\n"
        "o<move> call [3] [4]\n"
        "G0 Z#<_value>\n"  # 7
        "G0 Y[#1 + #<here> + #<_seen>]\n"  # #1 restored: 100 + 1 + 3
    )
    assert m.ends.tolist() == [[3, 4, 0], [3, 4, 7], [3, 104, 7]]
    refused("o2 call\no1 sub\no1 endsub\n", 1, "not defined")
    # A subroutine may follow the main program (LinuxCNC's tests/interp/subs-follow-main).
    m = read("o1 call [4]\nM30\no1 sub\nG0 X#1\no1 endsub\n")
    assert m.ends.tolist() == [[4, 0, 0]]
    refused("o1 sub\nG0 X1\n", 1, "endsub")
    refused("o1 endsub\n", 1, "outside a subroutine")
    refused("o1 sub\no1 call\no1 endsub\no1 call\n", 2, "nested calls")


def test_recursion_linuxcnc_factorial() -> None:
    # nc_files/factorial.ngc's subroutine, called: 5! = 120.
    m = read(
        "o<factorial> sub\n"
        "o<factorialif> if [[#1] EQ 0]\n"
        "o<factorial>     return [1]\n"
        "o<factorialif> else\n"
        "o<factorial>     call [[#1] - 1]\n"
        "o<factorial>     return  [#<_value> * #1]\n"
        "o<factorialif> endif\n"
        "o<factorial> endsub\n"
        "o<factorial> call [5]\n"
        "G0 X#<_value>\n"
    )
    assert m.ends.tolist() == [[120, 0, 0]]


def test_control_flow() -> None:
    m = read(
        "#1 = 0\n"
        "o1 while [#1 LT 10]\n"
        "  #1 = [#1 + 1]\n"
        "  o2 if [#1 EQ 2]\n"
        "    o1 continue\n"
        "  o2 elseif [#1 EQ 4]\n"
        "    o1 break\n"
        "  o2 else\n"
        "    G0 X#1\n"
        "  o2 endif\n"
        "o1 endwhile\n"  # X1 X3, then break at 4
        "o3 repeat [3]\n"
        "  G91 G0 Y1\n"
        "o3 endrepeat\n"
        "G90\n"
        "o4 do\n"
        "  G0 Z[#1]\n"
        "  #1 = [#1 + 1]\n"
        "o4 while [#1 LT 6]\n"  # a do loop runs once before its test: Z4, Z5
        "o5 repeat [0]\n"
        "  G0 X99\n"
        "o5 endrepeat\n"
        "o6 while [0]\n"
        "  G0 X99\n"
        "o6 endwhile\n"
    )
    assert points(m)[1:].tolist() == [
        [1, 0, 0],
        [3, 0, 0],
        [3, 1, 0],
        [3, 2, 0],
        [3, 3, 0],
        [3, 3, 4],
        [3, 3, 5],
    ]


def test_loops_and_moves_are_bounded(monkeypatch) -> None:  # noqa: ANN001
    monkeypatch.setattr(gcode, "MAX_BLOCKS", 1000)
    refused("o1 while [1]\no1 endwhile\n", 2, "lines executed")
    monkeypatch.setattr(gcode, "MAX_MOVES", 100)
    refused("o1 repeat [1000]\nG91 G0 X1\no1 endrepeat\n", 2, "moves")
    # A 1000 mm circle at arc_tolerance 1e-12 would be 7e7 chords: refused before.
    monkeypatch.setattr(gcode, "MAX_MOVES", 5_000_000)
    refused("G0 X1000\nG2 I-1000 F60\n", 2, "chords", tol=1e-12)


def test_refusals_name_line_and_word() -> None:
    refused("G1 X1 F60\nG41 D1\n", 2, "G41")
    refused("G1 X1 F60\nG42.1 D1\n", 2, "G42.1")
    refused("G1 X1 F60\nG95\n", 2, "G95")
    refused("G1 X1 E2 F60\n", 1, "E2")
    refused("G5 X1 Y1 I1 J1 P1 Q1 F60\n", 1, "G5")
    refused("G0 X1 X2\n", 1, "X twice")
    refused("G0 G1 X1\n", 1, "two motion")
    refused("G20 G21\n", 1, "G20", "G21")
    refused("M98 P100\n", 1, "M98")
    # R: G64's planner and M19's angle use it; on one line it is ambiguous, alone unused.
    read("G64 P0.01 R1\nM19 R90\n")
    refused("G64 M19 R90\n", 1, "ambiguous")
    refused("G61 R0.5\n", 1, "R0.5")


def test_rotary_axes_give_orientations_and_durations() -> None:
    m = read("G1 X10 A30 B-20 F600\nG1 C90 F45\nG0 A0 B0 C0\nG1 X0 F600\n", rotary_seq="zyx")
    assert m.start_quat is not None and m.end_quat is not None
    ends = [[30, -20, 0], [30, -20, 90], [0, 0, 0], [0, 0, 0]]
    starts = [[0, 0, 0], *ends[:-1]]
    np.testing.assert_allclose(
        m.start_quat, Rotation.from_euler("zyx", starts, degrees=True).as_quat(), atol=1e-12
    )
    np.testing.assert_allclose(
        m.end_quat, Rotation.from_euler("zyx", ends, degrees=True).as_quat(), atol=1e-12
    )
    # 10 mm at 600 mm/min: 1 s; 90 degrees at 45 deg/min: 2 min; G0: no duration.
    assert m.durations[:2].tolist() == [1.0, 120.0]
    assert math.isnan(m.durations[2]) and m.durations[3] == 1.0
    assert len(m) == 4  # a move that only turns is kept
    # Without rotary words: no orientations.
    assert read("G1 X1 F60\n").start_quat is None
    # An arc that turns A: linear in A along its chords.
    m = read("G0 X10\nG3 X-10 Y0 I-10 J0 A90 F600\n", tol=0.5)
    arc = m.lines == 3
    n = fewest_chords(10, math.pi, 0.5)
    a = 90 * np.arange(n + 1) / n
    np.testing.assert_allclose(
        m.end_quat[arc], Rotation.from_euler("x", a[1:, None], degrees=True).as_quat(), atol=1e-12
    )


# --- [[trajectory]] keys -------------------------------------------------------------------


def test_trajectory_home_and_rotary_seq_keys(tmp_path: Path) -> None:
    path = problem(tmp_path, "G21\nG0 X10\nG28\n", "home = [0, 0, 50]\n")
    segs = load_problem(path).segments
    np.testing.assert_allclose(segs[-1].end, [0, 0, 1.05])
    for extra, key in (
        ("home = [0, 0]\n", "trajectory[1].home"),
        ('rotary_seq = "xyw"\n', "trajectory[1].rotary_seq"),
        ("rotary_seq = 3\n", "trajectory[1].rotary_seq"),
    ):
        path = problem(tmp_path, "G21\nG0 X10\n", extra)
        with pytest.raises(ProblemError) as info:
            load_problem(path)
        assert info.value.key == key
    path = problem(tmp_path, "G21\nG0 X10\nG28\n")
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    assert info.value.key == "p.ngc:3" and "home" in info.value.message


# --- LinuxCNC's example programs (tests/data/linuxcnc, read by hand) -----------------------

LINUXCNC = Path(__file__).parent / "data" / "linuxcnc"


def example(name: str, **kw):  # noqa: ANN003, ANN201 - a Moves
    with warnings.catch_warnings():
        warnings.simplefilter("error", GcodeWarning)
        return read_path(LINUXCNC / name, name, **kw)


def test_linuxcnc_b_index() -> None:
    m = example("b-index.ngc")
    inch = 25.4
    # g1x1f70, g0x2, b45, x3, b90, x2, b0, x1 (g0b0 and g0x0y0z0 do not move).
    np.testing.assert_allclose(m.ends[:, 0] / inch, [1, 2, 2, 3, 3, 2, 2, 1])
    assert m.lines.tolist() == [6, 7, 8, 9, 10, 11, 12, 13]
    b = [0, 0, 45, 45, 90, 90, 0, 0]
    np.testing.assert_allclose(
        m.end_quat,
        Rotation.from_euler("xyz", [[0, v, 0] for v in b], degrees=True).as_quat(),
        atol=1e-12,
    )
    assert m.durations[0] == pytest.approx(60 / 70)  # 1 in at 70 in/min
    assert m.rapid.tolist() == [False] + [True] * 7


def test_linuxcnc_skeleton() -> None:
    m = example("skeleton.ngc")
    inch = 25.4
    # N0090 G0 X1 Y1, N0100 Z0.25 (N0110 repeats it), N0130 G53 G0 Z0, N0140 X0 Y0.
    np.testing.assert_allclose(
        m.ends / inch, [[1, 1, 0], [1, 1, 0.25], [1, 1, 0], [0, 0, 0]], atol=1e-12
    )
    assert m.lines.tolist() == [12, 13, 16, 17]


def test_linuxcnc_daisy() -> None:
    text = (LINUXCNC / "daisy.ngc").read_text()
    calls = [line for line in text.splitlines() if line.startswith("O200 call")]
    # Each O200 call is one G93 move with F = 60/#1: 1/F minutes = #1 seconds,
    # #1 the call's first argument; then the closing G0 to the origin.
    lengths = [float(line.split("[")[1].split("]")[0]) for line in calls]
    m = example("daisy.ngc")
    assert len(m) == len(calls) + 1
    np.testing.assert_allclose(m.durations[:-1], lengths)
    assert math.isnan(m.durations[-1]) and m.ends[-1].tolist() == [0, 0, 0]
    # The first note: O200 call [1] [#107] [#100/2.0] [#104/2.0] [0] with the axis
    # scales 6400 6400 8000 80: X = #107 / 6400 in, Y = #100 / 2 / 6400, Z = #104 / 2 / 8000.
    g = 440 * 1.781797
    first = np.array([g * 1.498307 / 6400, g / 2 / 6400, g * 1.259921 / 2 / 8000]) * 25.4
    np.testing.assert_allclose(m.ends[0], first, rtol=1e-12)


def test_linuxcnc_arcspiral() -> None:
    text = (LINUXCNC / "arcspiral.ngc").read_text().splitlines()
    arcs = [s for s in text if s.startswith(("g2 r", "r"))]
    # With arc_tolerance above every diameter each arc is one chord: g0z1,
    # g0 x1.72 y-1.01, g1z-.1, the arcs (g1 to the same point does not move), g0z1.
    m = example("arcspiral.ngc", arc_tolerance=100.0)
    assert len(m) == 3 + len(arcs) + 1
    last = arcs[-1].split()
    x, y = float(last[1][1:]), float(last[2][1:])
    np.testing.assert_allclose(m.ends[-2], [x * 25.4, y * 25.4, -0.1 * 25.4], atol=1e-12)
    np.testing.assert_allclose(m.ends[-1], [x * 25.4, y * 25.4, 25.4], atol=1e-12)


def test_linuxcnc_cone_is_refused_where_it_moves_w() -> None:
    text = (LINUXCNC / "cone.ngc").read_text().splitlines()
    line = next(k for k, s in enumerate(text, start=1) if "w100" in s)
    with pytest.raises(ProblemError) as info:
        example("cone.ngc", home=[0.0, 0.0, 0.0])
    assert info.value.key == f"cone.ngc:{line}" and "W axis" in info.value.message
    with pytest.raises(ProblemError) as info:
        example("cone.ngc")
    assert info.value.key == "cone.ngc:2" and "home" in info.value.message


def test_a_turning_move_is_two_segments_with_its_twist(tmp_path: Path) -> None:
    """A G1 that turns B: workspace at both ends' orientations, its twist from SciPy."""
    from scipy.spatial.transform import Rotation

    path = problem(tmp_path, "G21\nG0 X10 A0\nG1 X20 B5 F600\n")
    segments = load_problem(path).segments
    turning = [s for s in segments if s.name == "p.ngc:3"]
    assert len(turning) == 2
    start, end = Rotation.identity(), Rotation.from_euler("xyz", [0, 5, 0], degrees=True)
    dt = 10.0 / (600 / 60)  # 10 mm at 600 mm/min
    omega = np.degrees((end * start.inv()).as_rotvec()) / dt
    for seg, rot in zip(turning, (start, end), strict=True):
        np.testing.assert_allclose(seg.rotation, rot.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(seg.start, [0.010, 0, 1], atol=1e-12)
        np.testing.assert_allclose(seg.end, [0.020, 0, 1], atol=1e-12)
        np.testing.assert_allclose(seg.omega_deg_s, omega, atol=1e-9)
    # A/B/C words that never turn: the trajectory's own orientation, one segment a move.
    path = problem(tmp_path, "G21\nG0 X10 A0 B0 C0\nG1 X20 F600\n")
    assert len(load_problem(path).segments) == 2


def test_coordinate_systems_set_by_g10() -> None:
    m = read(
        "G10 L2 P1 X10 Y20\n"  # G54 (active) offsets: X10 Y20
        "G0 X1 Y1\n"  # machine (11, 21)
        "G10 L2 P2 X-5\n"  # G55: X-5
        "G55 G0 X1\n"  # machine X-4; Y: G55's Y offset is 0, Y stays machine 21
        "G0 Y0\n"  # machine Y0
        "G10 L20 P0 X100\n"  # G55 offset so that here (machine X-4) is X100
        "G0 X101\n"  # machine X-3
        "G54 G0 X0 Y0\n"  # machine (10, 20)
        "G92 X5\n"  # here is X5 in G54: G92 offset -5
        "G0 X5\n"  # no move
        "G0 X6\n"  # machine X11
    )
    assert m.ends.tolist() == [
        [11, 21, 0],
        [-4, 21, 0],
        [-4, 0, 0],
        [-3, 0, 0],
        [10, 20, 0],
        [11, 20, 0],
    ]
    refused("G10 L2 P10 X1\n", 1, "P")


def canon_moves(path: Path) -> np.ndarray:
    """The end points (mm) of rs274's STRAIGHT_TRAVERSE / STRAIGHT_FEED calls in ``path``."""
    ends, unit = [], 1.0
    for line in path.read_text().splitlines():
        if "USE_LENGTH_UNITS(CANON_UNITS_INCHES)" in line:
            unit = 25.4
        elif "USE_LENGTH_UNITS(CANON_UNITS_MM)" in line:
            unit = 1.0
        elif "STRAIGHT_TRAVERSE(" in line or "STRAIGHT_FEED(" in line:
            values = line.split("(", 1)[1].rstrip(")").split(",")
            ends.append([float(v) * unit for v in values[:3]])
    return np.asarray(ends)


@pytest.mark.parametrize("name", ["g17-g98-g81", "g18-g99-g81", "g19-g98-g81"])
def test_linuxcnc_interpreter_g81_in_every_plane(name: str) -> None:
    expect = canon_moves(LINUXCNC / "interp" / f"{name}.expected")
    m = example(f"interp/{name}.ngc")
    # rs274 writes moves of zero length too; this reader drops them.
    keep = np.r_[True, np.any(np.abs(np.diff(expect, axis=0)) > 1e-9, axis=1)]
    keep[0] = np.any(np.abs(expect[0]) > 1e-9)
    np.testing.assert_allclose(m.ends, expect[keep], atol=1e-4 * 25.4)


def test_linuxcnc_interpreter_subs_follow_main() -> None:
    # %-delimited, O1 called above its definition, after M30: no move, no refusal.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GcodeWarning)
        m = read_path(LINUXCNC / "interp" / "subs-follow-main.ngc", "subs-follow-main.ngc")
    assert len(m) == 0


# --- properties ------------------------------------------------------------------------------

coords = st.lists(
    st.tuples(*[st.integers(-5000, 5000).map(lambda v: v / 100)] * 3), min_size=1, max_size=12
)


@given(points=coords, inch=st.booleans())
def test_incremental_equals_absolute(points, inch: bool) -> None:  # noqa: ANN001
    """The same path in G90 and in G91 (increments computed here) reads the same."""
    unit = "G20" if inch else "G21"
    absolute = [f"{unit} G90 G1 F100"] + [f"X{x:.2f} Y{y:.2f} Z{z:.2f}" for x, y, z in points]
    prev = np.zeros(3)
    incremental = [f"{unit} G91 G1 F100"]
    for p in points:
        d = np.round(np.asarray(p) - prev, 2)
        incremental.append(f"X{d[0]:.2f} Y{d[1]:.2f} Z{d[2]:.2f}")
        prev = prev + d
    a = read_gcode("\n".join(absolute), "a.ngc")
    b = read_gcode("\n".join(incremental), "b.ngc")
    scale = 25.4 if inch else 1.0
    expect = np.asarray(points) * scale
    # Both paths visit the points (zero-length moves dropped alike).
    np.testing.assert_allclose(points_of(a), points_of(b), atol=1e-9)
    last = expect[-1]
    np.testing.assert_allclose(a.ends[-1] if len(a) else np.zeros(3), last, atol=1e-9)


def points_of(m) -> np.ndarray:  # noqa: ANN001
    return np.vstack([np.zeros((1, 3)), m.ends])


@given(
    r=st.integers(1, 500).map(lambda v: v / 10),
    a0=st.integers(0, 359),
    sweep=st.integers(5, 355),
    dz=st.integers(-50, 50).map(lambda v: v / 10),
    clockwise=st.booleans(),
)
def test_the_three_planes_are_one_arc(r, a0, sweep, dz, clockwise) -> None:  # noqa: ANN001
    """G17 (X, Y, normal Z), G18 (Z, X, normal Y), G19 (Y, Z, normal X): one arc, permuted."""
    signed = math.radians(-sweep if clockwise else sweep)
    s = (r * math.cos(math.radians(a0)), r * math.sin(math.radians(a0)))
    e = (r * math.cos(math.radians(a0) + signed), r * math.sin(math.radians(a0) + signed))
    g = "G2" if clockwise else "G3"
    i, j = -s[0], -s[1]
    plain = {}
    for plane, (fa, sa, na), (fc, sc) in (
        ("G17", "XYZ", "IJ"),
        ("G18", "ZXY", "KI"),
        ("G19", "YZX", "JK"),
    ):
        text = (
            f"G21 G0 {fa}{s[0]:.6f} {sa}{s[1]:.6f}\n"
            f"{plane} {g} {fa}{e[0]:.6f} {sa}{e[1]:.6f} {na}{dz:.1f} {fc}{i:.6f} {sc}{j:.6f} F60\n"
        )
        m = read_gcode(text, "p.ngc", arc_tolerance=0.05)
        order = ["XYZ".index(c) for c in fa + sa + na]
        plain[plane] = points_of(m)[:, order]  # back to (first, second, normal)
    np.testing.assert_allclose(plain["G18"], plain["G17"], atol=1e-9)
    np.testing.assert_allclose(plain["G19"], plain["G17"], atol=1e-9)
    # and on the circle, the normal axis linear
    pts = plain["G17"][1:]
    np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), r, atol=1e-5)


def test_fanuc_style_numbered_subprograms() -> None:
    # The O-code documentation's "Numbered Subprogram Full Example", with a move
    # in o200 (25 calls) and the final #1 (5.25, as the documentation says) shown.
    m = read(
        "o1\n"
        "  #1 = 0\n"
        "  M98 P100 L5\n"
        "  G90 G0 Y#1\n"
        "M30\n"
        "o100\n"
        "  #1 = [#1 + 1]\n"
        "  M98 P200 L5\n"
        "M99\n"
        "o200\n"
        "  #1 = [#1 + 0.01]\n"
        "  G91 G0 X1\n"
        "M99\n"
    )
    assert len(m) == 26
    assert m.ends[-2].tolist() == [25, 0, 0]
    assert m.ends[-1].tolist() == pytest.approx([25, 5.25, 0])
    m = read("M98 P7 L0\nG0 X1\nM30\nO7\nG0 Y9\nM99\n")
    assert m.ends.tolist() == [[1, 0, 0]]
    refused("M98 P7\nM30\n", 1, "O7")
    refused("o1 sub\nM99\no1 endsub\no1 call\n", 2, "endsub")
    # M99 in the main program: an endless program, read once.
    m = read("G0 X1\nG0 X2\nM99\n")
    assert m.ends.tolist() == [[1, 0, 0], [2, 0, 0]]


def test_polar_coordinates() -> None:
    # LinuxCNC's overview, "Polar Coordinates": the polar square (G91 adds to the
    # angle about the XY zero) and the spiral (G91 @ adds to the distance too).
    m = read("F100 G1 @.5 ^90\nG91 ^90\n^90\n^90\n^90\nG90 G0 X0 Y0 M2\n")
    np.testing.assert_allclose(
        m.ends[:, :2], [[0, 0.5], [-0.5, 0], [0, -0.5], [0.5, 0], [0, 0.5], [0, 0]], atol=1e-12
    )
    m = read("F100 G1 @.5 ^90\nG91 @.5 ^90\n@.5 ^90\n")
    np.testing.assert_allclose(m.ends[:, :2], [[0, 0.5], [-1, 0], [0, -1.5]], atol=1e-12)
    refused("G1 @1 X1 F60\n", 1, "polar")
    refused("G91 G1 ^90 F60\n", 1, "XY zero")


def test_linuxcnc_hole_circle() -> None:
    # nc_files/hole-circle.ngc: six G81 holes 60 degrees apart on a 1.5 in radius,
    # "G91 G81 R.1 Z-.5 ^60 L6" from (1.5, 0, 0): R .1 above, Z .5 below R.
    m = example("hole-circle.ngc")
    inch = 25.4
    bottoms = m.ends[~m.rapid] / inch
    angles = np.radians(60 * np.arange(1, 7))
    expect = np.stack([1.5 * np.cos(angles), 1.5 * np.sin(angles), np.full(6, -0.4)], axis=1)
    np.testing.assert_allclose(bottoms, expect, atol=1e-12)
    assert len(m) == 1 + 1 + 6 * 3  # G0 to the circle, up to R, 3 moves a hole


def test_non_ascii_that_upper_case_would_hide_is_refused() -> None:
    # "ß".upper() is "SS": the check comes before the upper case.
    refused("G1 Xß F60\n", 1, "non-ASCII")


def test_overflow_and_deep_nesting_are_one_line() -> None:
    refused("G0 X" + "9" * 400 + "\n", 1, "infinite")
    refused("#1 = 1e300\nG0 X[#1 * #1]\n".replace("1e300", "1" + "0" * 300), 2, "infinite")
    refused("G0 X" + "[" * 3000 + "1" + "]" * 3000 + "\n", 1, "nested too deeply")
