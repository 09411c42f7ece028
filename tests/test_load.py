"""Reading problem files: valid files load, every kind of bad input names its key.

``BAD_INPUT`` is the contract's "Bad input" list as a table; ``test_cli.py``
runs the same table through the command line.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from gough_design import (
    JointAngle,
    LegLength,
    LegVelocity,
    Planes,
    ProblemError,
    load_problem,
)
from gough_design.errors import TomlSyntaxError

# --- a small valid problem, section by section -------------------------------------

ROBOT = """\
[robot]
base_angles_deg = [0, 120, 240]
platform_angles_deg = [60, 180, 300]
"""
PLANE = """\
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
"""
SEGMENT = """\
[[segment]]
from = [0.0, 0.0, 1.0]
to = [0.2, 0.0, 1.0]
"""
BOX = """\
[[box]]
min = [-0.1, -0.1, 0.9]
max = [0.1, 0.1, 1.1]
"""
VELOCITY = """\
[[constraint]]
kind = "leg_velocity"
max = 0.5
velocities = [[0.0, 0.0, 1.0]]
"""
LENGTH = """\
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.5
"""
ANGLE = """\
[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [0, 0, 1]
max_deg = 60.0
"""


def problem_text(
    robot: str = ROBOT,
    plane: str = PLANE,
    workspace: str = SEGMENT,
    constraints: str = VELOCITY,
    top: str = "",
) -> str:
    """A problem file from its sections (each replaceable by a bad one)."""
    return "\n".join(part for part in (top, robot, plane, workspace, constraints) if part)


def _sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def _robot(**lines: str) -> str:
    return "[robot]\n" + "".join(f"{k} = {v}\n" for k, v in lines.items())


ANGLES = {"base_angles_deg": "[0, 120, 240]", "platform_angles_deg": "[60, 180, 300]"}
DIRS = {
    "base_dirs": "[[1, 0, 0], [0, 1, 0], [-1, 0, 0]]",
    "platform_dirs": "[[1, 0, 0], [0, 1, 0], [-1, 0, 0]]",
}

#: (id, problem text, the key the message must name).
BAD_INPUT: list[tuple[str, str, str]] = [
    # malformed TOML: the message names the line
    ("toml-unclosed-table", problem_text(robot="[robot\nbase_angles_deg = [0]\n"), "line 1"),
    ("toml-missing-value", problem_text(top="title =\n"), "line 1"),
    ("toml-duplicate-key", problem_text(plane=PLANE + "R1 = [0.0, 1.0]\n"), "line"),
    # format and title
    ("format-unknown", problem_text(top="format = 2\n"), "format"),
    ("title-not-string", problem_text(top="title = 3\n"), "title"),
    # unknown section or key
    ("unknown-section", problem_text(top="[robots]\nlegs = 6\n"), "robots"),
    ("unknown-array-section", problem_text(constraints=VELOCITY + "[[pose]]\nx = 1\n"), "pose"),
    ("unknown-top-key", problem_text(top="colour = 'red'\n"), "colour"),
    ("unknown-key-robot", problem_text(robot=ROBOT + "legs = 3\n"), "robot.legs"),
    ("unknown-key-plane", problem_text(plane=PLANE + "R2 = [0.0, 1.0]\n"), "plane.R2"),
    (
        "unknown-key-segment",
        problem_text(workspace=SEGMENT + "sped = 1.0\n"),
        "segment[1].sped",
    ),
    ("unknown-key-box", problem_text(workspace=BOX + "size = 1.0\n"), "box[1].size"),
    (
        "unknown-key-leg-velocity",
        problem_text(constraints=VELOCITY + "min = 0.1\n"),
        "constraint[1].min",
    ),
    (
        "unknown-key-leg-length",
        problem_text(constraints=LENGTH + "axis = [0, 0, 1]\n"),
        "constraint[1].axis",
    ),
    (
        "unknown-key-joint-angle",
        problem_text(constraints=ANGLE + "max = 1.0\n"),
        "constraint[1].max",
    ),
    (
        "unknown-key-second-constraint",
        problem_text(constraints=VELOCITY + LENGTH + "speed = 1\n"),
        "constraint[2].speed",
    ),
    # missing required key or section
    ("missing-robot", problem_text(robot=""), "robot"),
    ("missing-plane", problem_text(plane=""), "plane"),
    ("missing-workspace", problem_text(workspace=""), "segment"),
    ("missing-constraint", problem_text(constraints=""), "constraint"),
    ("missing-base-angles", problem_text(robot=_robot(platform_angles_deg="[0]")), "robot"),
    ("missing-platform-angles", problem_text(robot=_robot(base_angles_deg="[0]")), "robot"),
    ("missing-plane-R1", problem_text(plane="[plane]\nr1 = [0.0, 1.0]\n"), "plane.R1"),
    ("missing-plane-r1", problem_text(plane="[plane]\nR1 = [0.0, 1.0]\n"), "plane.r1"),
    ("missing-segment-from", problem_text(workspace="[[segment]]\nto = [0, 0, 1]\n"), "from"),
    ("missing-segment-to", problem_text(workspace="[[segment]]\nfrom = [0, 0, 1]\n"), "to"),
    ("missing-box-min", problem_text(workspace="[[box]]\nmax = [0, 0, 1]\n"), "box[1].min"),
    ("missing-box-max", problem_text(workspace="[[box]]\nmin = [0, 0, 1]\n"), "box[1].max"),
    (
        "missing-kind",
        problem_text(constraints="[[constraint]]\nmax = 0.5\n"),
        "constraint[1].kind",
    ),
    (
        "missing-velocity-max",
        problem_text(constraints=_sub(VELOCITY, "max = 0.5\n", "")),
        "constraint[1].max",
    ),
    (
        "missing-velocities",
        problem_text(constraints=_sub(VELOCITY, "velocities = [[0.0, 0.0, 1.0]]\n", "")),
        "constraint[1].velocities",
    ),
    (
        "missing-length-bounds",
        problem_text(constraints='[[constraint]]\nkind = "leg_length"\n'),
        "constraint[1].min",
    ),
    (
        "missing-joint",
        problem_text(constraints=_sub(ANGLE, 'joint = "base"\n', "")),
        "constraint[1].joint",
    ),
    (
        "missing-axis",
        problem_text(constraints=_sub(ANGLE, "axis = [0, 0, 1]\n", "")),
        "constraint[1].axis",
    ),
    (
        "missing-max-deg",
        problem_text(constraints=_sub(ANGLE, "max_deg = 60.0\n", "")),
        "constraint[1].max_deg",
    ),
    # a list of the wrong length: angles and directions (platform vs base count) ...
    (
        "platform-angles-count",
        problem_text(robot=_robot(base_angles_deg="[0, 120, 240]", platform_angles_deg="[0]")),
        "robot.platform_angles_deg",
    ),
    (
        "platform-dirs-count",
        problem_text(robot=_robot(base_dirs=DIRS["base_dirs"], platform_dirs="[[1, 0, 0]]")),
        "robot.platform_dirs",
    ),
    ("angles-empty", problem_text(robot=_robot(**{**ANGLES, "base_angles_deg": "[]"})), "robot"),
    (
        "both-angles-and-dirs",
        problem_text(robot=_robot(**ANGLES, base_dirs=DIRS["base_dirs"])),
        "robot.base_dirs",
    ),
    # ... and vectors of three
    (
        "base-dir-length",
        problem_text(robot=_robot(**{**DIRS, "base_dirs": "[[1, 0], [0, 1, 0], [-1, 0, 0]]"})),
        "robot.base_dirs",
    ),
    (
        "segment-from-length",
        problem_text(workspace=_sub(SEGMENT, "[0.0, 0.0, 1.0]", "[0.0, 1.0]")),
        "segment[1].from",
    ),
    (
        "segment-euler-length",
        problem_text(workspace=SEGMENT + "euler_deg = [0, 10]\n"),
        "segment[1].euler_deg",
    ),
    (
        "box-max-length",
        problem_text(workspace=_sub(BOX, "[0.1, 0.1, 1.1]", "[0.1, 0.1, 1.1, 0.0]")),
        "box[1].max",
    ),
    (
        "velocity-length",
        problem_text(constraints=_sub(VELOCITY, "[[0.0, 0.0, 1.0]]", "[[0.0, 1.0]]")),
        "constraint[1].velocities",
    ),
    (
        "axis-length",
        problem_text(constraints=_sub(ANGLE, "[0, 0, 1]", "[0, 0, 1, 0]")),
        "constraint[1].axis",
    ),
    (
        "plane-range-length",
        problem_text(plane=_sub(PLANE, "R1 = [0.0, 2.0]", "R1 = [0.0, 1.0, 2.0]")),
        "plane.R1",
    ),
    (
        "per-leg-max-count",
        problem_text(constraints=_sub(VELOCITY, "max = 0.5", "max = [0.5, 0.5]")),
        "constraint[1].max",
    ),
    # NaN and infinite numbers (TOML has nan and inf literals)
    ("nan-plane", problem_text(plane=_sub(PLANE, "[0.0, 2.0]", "[nan, 2.0]")), "plane.R1"),
    ("inf-plane", problem_text(plane=_sub(PLANE, "[0.0, 2.0]\n", "[0.0, inf]\n")), "plane.R1"),
    (
        "nan-angle",
        problem_text(robot=_robot(**{**ANGLES, "base_angles_deg": "[0, nan, 240]"})),
        "robot.base_angles_deg",
    ),
    (
        "inf-dir",
        problem_text(
            robot=_robot(**{**DIRS, "platform_dirs": "[[1, 0, 0], [0, -inf, 0], [1, 1, 0]]"})
        ),
        "robot.platform_dirs",
    ),
    (
        "inf-segment",
        problem_text(workspace=_sub(SEGMENT, "to = [0.2, 0.0, 1.0]", "to = [0.2, 0.0, +inf]")),
        "segment[1].to",
    ),
    (
        "nan-box",
        problem_text(workspace=_sub(BOX, "[-0.1, -0.1, 0.9]", "[nan, 0, 0]")),
        "box[1].min",
    ),
    (
        "nan-euler",
        problem_text(workspace=SEGMENT + "euler_deg = [0, nan, 0]\n"),
        "segment[1].euler_deg",
    ),
    (
        "nan-speed",
        problem_text(constraints=_sub(VELOCITY, "max = 0.5", "max = nan")),
        "constraint[1].max",
    ),
    (
        "inf-speed",
        problem_text(constraints=_sub(VELOCITY, "max = 0.5", "max = inf")),
        "constraint[1].max",
    ),
    (
        "inf-velocity",
        problem_text(constraints=_sub(VELOCITY, "[[0.0, 0.0, 1.0]]", "[[0.0, 0.0, -inf]]")),
        "constraint[1].velocities",
    ),
    (
        "nan-length",
        problem_text(constraints=_sub(LENGTH, "min = 0.5", "min = nan")),
        "constraint[1].min",
    ),
    (
        "inf-max-deg",
        problem_text(constraints=_sub(ANGLE, "max_deg = 60.0", "max_deg = inf")),
        "constraint[1].max_deg",
    ),
    # a rectangle with lo >= hi
    ("R1-equal", problem_text(plane=_sub(PLANE, "R1 = [0.0, 2.0]", "R1 = [1.0, 1.0]")), "plane.R1"),
    (
        "r1-inverted",
        problem_text(plane=_sub(PLANE, "r1 = [0.0, 2.0]", "r1 = [2.0, 0.0]")),
        "plane.r1",
    ),
    # a zero vector as direction, axis or velocity
    (
        "zero-base-dir",
        problem_text(robot=_robot(**{**DIRS, "base_dirs": "[[1, 0, 0], [0, 0, 0], [-1, 0, 0]]"})),
        "robot.base_dirs",
    ),
    (
        "zero-platform-dir",
        problem_text(
            robot=_robot(**{**DIRS, "platform_dirs": "[[0, 0, 0], [0, 1, 0], [1, 0, 0]]"})
        ),
        "robot.platform_dirs",
    ),
    (
        "zero-axis",
        problem_text(constraints=_sub(ANGLE, "[0, 0, 1]", "[0, 0, 0]")),
        "constraint[1].axis",
    ),
    (
        "zero-velocity",
        problem_text(constraints=_sub(VELOCITY, "[[0.0, 0.0, 1.0]]", "[[0, 0, 1], [0, 0, 0]]")),
        "constraint[1].velocities",
    ),
    # a negative or zero speed bound
    ("zero-speed", problem_text(constraints=_sub(VELOCITY, "0.5", "0")), "constraint[1].max"),
    (
        "negative-speed",
        problem_text(constraints=_sub(VELOCITY, "0.5", "-0.5")),
        "constraint[1].max",
    ),
    (
        "per-leg-zero-speed",
        problem_text(constraints=_sub(VELOCITY, "0.5", "[0.5, 0.0, 0.5]")),
        "constraint[1].max",
    ),
    # min > max
    (
        "length-min-above-max",
        problem_text(constraints=_sub(LENGTH, "max = 2.5", "max = 0.2")),
        "constraint[1].max",
    ),
    ("box-min-above-max", problem_text(workspace=_sub(BOX, "0.9]", "1.2]")), "box[1].max"),
    # other impossible values
    (
        "negative-length",
        problem_text(constraints=_sub(LENGTH, "min = 0.5", "min = -0.5")),
        "constraint[1].min",
    ),
    (
        "max-deg-range",
        problem_text(constraints=_sub(ANGLE, "max_deg = 60.0", "max_deg = 200")),
        "constraint[1].max_deg",
    ),
    ("zero-max-deg", problem_text(constraints=_sub(ANGLE, "60.0", "0")), "constraint[1].max_deg"),
    # wrong types
    (
        "speed-string",
        problem_text(constraints=_sub(VELOCITY, "0.5", "'fast'")),
        "constraint[1].max",
    ),
    ("speed-bool", problem_text(constraints=_sub(VELOCITY, "0.5", "true")), "constraint[1].max"),
    ("robot-not-table", problem_text(robot="robot = 3\n"), "robot"),
    ("segment-not-array", problem_text(workspace="[segment]\nfrom = [0, 0, 1]\n"), "segment"),
    # an unknown kind, joint, planes or euler_seq
    (
        "unknown-kind",
        problem_text(constraints=_sub(VELOCITY, "leg_velocity", "leg_speed")),
        "constraint[1].kind",
    ),
    (
        "kind-not-string",
        problem_text(constraints=_sub(VELOCITY, '"leg_velocity"', "['leg_velocity']")),
        "constraint[1].kind",
    ),
    (
        "unknown-joint",
        problem_text(constraints=_sub(ANGLE, '"base"', '"elbow"')),
        "constraint[1].joint",
    ),
    ("unknown-planes", problem_text(robot=ROBOT + 'planes = "each"\n'), "robot.planes"),
    (
        "unknown-euler-seq",
        problem_text(workspace=SEGMENT + 'euler_seq = "xxy"\n'),
        "segment[1].euler_seq",
    ),
    (
        "unknown-euler-seq-box",
        problem_text(workspace=BOX + 'euler_seq = "xYz"\n'),
        "box[1].euler_seq",
    ),
    (
        "euler-seq-not-string",
        problem_text(workspace=SEGMENT + "euler_seq = 3\n"),
        "segment[1].euler_seq",
    ),
    # nesting too deep for the reader
    (
        "toml-deep-arrays",
        problem_text(top="title = " + "[" * 3000 + "]" * 3000 + "\n"),
        "nested too deeply",
    ),
    (
        "toml-deep-inline-tables",
        problem_text(top="title = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n"),
        "nested too deeply",
    ),
    # numbers at the edge of floating point
    (
        "integer-beyond-float",
        problem_text(constraints=VELOCITY.replace("max = 0.5", "max = 1" + "0" * 400)),
        "constraint[1].max: number too large",
    ),
    (
        "integer-beyond-int-digits",
        problem_text(constraints=VELOCITY.replace("max = 0.5", "max = 1" + "0" * 5000)),
        "line 15: number too large",
    ),
    (
        "segment-end-1e308",
        problem_text(workspace=SEGMENT.replace("to = [0.2,", "to = [1e308,")),
        "segment[1].to: number too large",
    ),
    (
        "velocity-1e308",
        problem_text(constraints=VELOCITY.replace("[[0.0, 0.0, 1.0]]", "[[0.0, 0.0, 1e308]]")),
        "constraint[1].velocities",
    ),
    (
        "box-corner-1e308",
        problem_text(workspace=BOX.replace("max = [0.1,", "max = [1e308,")),
        "box[1].max: number too large",
    ),
    (
        "plane-1e200",
        problem_text(plane=PLANE.replace("R1 = [0.0, 2.0]", "R1 = [0.0, 1e200]")),
        "plane.R1: number too large",
    ),
    (
        "length-bound-1e101",
        problem_text(constraints=LENGTH.replace("max = 2.5", "max = 1e101")),
        "constraint[1].max: number too large",
    ),
    (
        "speed-bound-1e101",
        problem_text(constraints=VELOCITY.replace("max = 0.5", "max = 1.1e100")),
        "constraint[1].max: number too large",
    ),
]


def write(tmp_path: Path, text: str, name: str = "problem.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --- valid files --------------------------------------------------------------------


def test_small_problem_loads(tmp_path: Path) -> None:
    text = problem_text(workspace=SEGMENT + BOX, constraints=VELOCITY + LENGTH + ANGLE)
    problem = load_problem(write(tmp_path, text))
    assert problem.robot.legs == 3
    assert problem.robot.planes is Planes.SHARED
    assert problem.plane.R1 == (0.0, 2.0) and problem.plane.r1 == (0.0, 2.0)
    assert len(problem.segments) == 1 and len(problem.boxes) == 1
    kinds = [type(c) for c in problem.constraints]
    assert kinds == [LegVelocity, LegLength, JointAngle]
    # u_i = (cos a_i, sin a_i, 0), from the contract, written out here
    a = np.radians([0.0, 120.0, 240.0])
    expected = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    np.testing.assert_allclose(problem.robot.base_dirs, expected, rtol=0, atol=1e-15)


def test_contract_example_loads(tmp_path: Path) -> None:
    """The example of the contract's "Sections", nearly verbatim, is valid."""
    text = """\
format = 1
title = "six legs, three segments"

[robot]
base_angles_deg     = [0, 120, 120, 240, 240, 0]
platform_angles_deg = [-30, 150, 90, 270, 210, 30]
planes = "shared"

[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]

[[segment]]
from = [0.0, 0.0, 1.0]
to   = [0.3, 0.1, 1.2]
euler_deg = [0, 0, 10]
euler_seq = "xyz"

[[box]]
min = [-0.1, -0.1, 0.9]
max = [ 0.1,  0.1, 1.1]
euler_deg = [0, 0, 0]

[[constraint]]
kind = "leg_velocity"
max = 0.2
velocities = [[0.0, 0.0, 0.5], [0.3, 0.0, 0.0]]

[[constraint]]
kind = "leg_length"
min = 0.6
max = 1.4

[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [0, 0, 1]
max_deg = 45.0
"""
    problem = load_problem(write(tmp_path, text))
    assert problem.title == "six legs, three segments"
    assert problem.robot.legs == 6 and len(problem.constraints) == 3


def test_dirs_are_normalised(tmp_path: Path) -> None:
    robot = _robot(base_dirs="[[2, 0, 0], [0, 3, 0]]", platform_dirs="[[0, 0, 5], [1, 1, 0]]")
    problem = load_problem(write(tmp_path, problem_text(robot=robot)))
    np.testing.assert_allclose(np.linalg.norm(problem.robot.base_dirs, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(
        problem.robot.platform_dirs[1], [math.sqrt(0.5), math.sqrt(0.5), 0.0], rtol=1e-15
    )


def test_per_leg_planes_and_bounds(tmp_path: Path) -> None:
    text = problem_text(
        robot=ROBOT + 'planes = "per_leg"\n',
        constraints=_sub(VELOCITY, "max = 0.5", "max = [0.5, 0.6, 0.7]"),
    )
    problem = load_problem(write(tmp_path, text))
    assert problem.plane_keys == (1, 2, 3)
    velocity = problem.constraints[0]
    assert isinstance(velocity, LegVelocity)
    assert [velocity.bound(leg) for leg in range(3)] == [0.5, 0.6, 0.7]


def test_flat_box_and_one_sided_length(tmp_path: Path) -> None:
    flat = "[[box]]\nmin = [0, 0, 1]\nmax = [0.1, 0, 1]\n"
    text = problem_text(
        workspace=flat, constraints='[[constraint]]\nkind = "leg_length"\nmax = 2\n'
    )
    problem = load_problem(write(tmp_path, text))
    length = problem.constraints[0]
    assert isinstance(length, LegLength) and length.min is None and length.max == 2.0


# --- bad input ------------------------------------------------------------------------


#: Cases load.py gets wrong today: id -> reason. Strict xfail, so a fix shows up.
KNOWN_BUGS: dict[str, str] = {}


def bad_input_params() -> list[pytest.ParameterSet]:
    """``BAD_INPUT`` as pytest params, known bugs marked strict xfail."""
    return [
        pytest.param(
            text,
            key,
            id=name,
            marks=[pytest.mark.xfail(reason=KNOWN_BUGS[name], raises=TypeError, strict=True)]
            if name in KNOWN_BUGS
            else [],
        )
        for name, text, key in BAD_INPUT
    ]


@pytest.mark.parametrize(("text", "key"), bad_input_params())
def test_bad_input_names_the_key(tmp_path: Path, text: str, key: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    message = str(info.value)
    assert key in message
    assert "\n" not in message
    assert message == f"{info.value.key}: {info.value.message}"


def test_bad_input_table_cases_differ_from_valid() -> None:
    """Guard against a case that silently equals the valid problem."""
    valid = problem_text()
    assert all(text != valid for _, text, _ in BAD_INPUT)
    assert len({name for name, _, _ in BAD_INPUT}) == len(BAD_INPUT)


def test_malformed_toml_is_a_syntax_error_naming_file_and_line(tmp_path: Path) -> None:
    path = write(tmp_path, problem_text(plane="[plane]\nR1 = [0.0, 2.0\n"))
    with pytest.raises(TomlSyntaxError) as info:
        load_problem(path)
    assert info.value.key == str(path)
    assert "line" in info.value.message


def test_unreadable_and_non_utf8_files(tmp_path: Path) -> None:
    with pytest.raises(ProblemError, match="cannot read"):
        load_problem(tmp_path / "missing.toml")
    with pytest.raises(ProblemError, match="cannot read"):
        load_problem(tmp_path)  # a directory
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(problem_text(top='title = "caf\xe9"\n').encode("latin-1"))
    with pytest.raises(TomlSyntaxError, match="UTF-8"):
        load_problem(bad)


def test_constraints_count_from_one_in_keys(tmp_path: Path) -> None:
    text = problem_text(constraints=VELOCITY + VELOCITY + _sub(LENGTH, "0.5", "-1"))
    with pytest.raises(ProblemError) as info:
        load_problem(write(tmp_path, text))
    assert info.value.key == "constraint[3].min"


# --- directions of any magnitude ---------------------------------------------------------

ONE_LEG = _robot(base_dirs="[[{u}, 0, {u}]]", platform_dirs="[[{v}, {v}, 0]]")


@pytest.mark.parametrize("scale", ["1e154", "1e300", "1.7e308", "1e-320"])
def test_huge_and_tiny_directions_normalise_exactly(tmp_path: Path, scale: str) -> None:
    """A direction written 1e300 times larger (or smaller) is the same direction.

    Before the fix, squaring components of 1e154 overflowed: the norm was inf and
    the direction became (0, 0, 0), a wrong region with exit 0.
    """
    scaled = problem_text(robot=ONE_LEG.format(u=scale, v=scale))
    plain = problem_text(robot=ONE_LEG.format(u="1", v="1"))
    big = load_problem(write(tmp_path, scaled, "big.toml"))
    small = load_problem(write(tmp_path, plain, "small.toml"))
    h = 1 / math.sqrt(2)  # (1, 0, 1) / sqrt(2), written out
    assert np.allclose(big.robot.base_dirs, [[h, 0, h]], rtol=0, atol=1e-15)
    assert np.allclose(big.robot.platform_dirs, [[h, h, 0]], rtol=0, atol=1e-15)
    assert np.array_equal(big.robot.base_dirs, small.robot.base_dirs)
    assert np.array_equal(big.robot.platform_dirs, small.robot.platform_dirs)


def test_huge_rail_and_axis_directions_normalise() -> None:
    from gough_design.problem import Robot

    robot = Robot(
        [[1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]], kind="sliding", leg_length=1.0,
        rail_dirs=[[0.0, 3e300, 4e300]],
    )  # fmt: skip
    assert robot.rail_dirs is not None
    assert np.allclose(robot.rail_dirs, [[0.0, 0.6, 0.8]], rtol=0, atol=1e-15)
    angle = JointAngle("base", [0.0, 1e-320, 1e-320], 60.0)
    h = 1 / math.sqrt(2)
    assert np.allclose(angle.axis, [0.0, h, h], rtol=0, atol=1e-15)


# --- the API checks types as files do -----------------------------------------------------


def _api_cases() -> list[pytest.ParameterSet]:
    from gough_design.problem import Box, DesignPlane, Robot, Segment

    v = [[0.0, 0.0, 1.0]]
    cases = [
        ("speed-str", lambda: LegVelocity("0.65", v), "max", "str"),
        ("speed-bool", lambda: LegVelocity(True, v), "max", "bool"),
        ("speed-none", lambda: LegVelocity(None, v), "max", "NoneType"),  # type: ignore[arg-type]
        ("speed-list-str", lambda: LegVelocity(["0.5"], v), "max", "str"),
        ("velocity-str", lambda: LegVelocity(0.5, [["0", "0", "1"]]), "velocities", "str"),
        ("velocity-bool", lambda: LegVelocity(0.5, np.array([[True, False, True]])), "", "bool"),
        ("length-min-str", lambda: LegLength("0.5", 2.0), "min", "str"),  # type: ignore[arg-type]
        ("length-max-bool", lambda: LegLength(0.5, True), "max", "bool"),
        ("angle-max-str", lambda: JointAngle("base", [0, 0, 1], "60"), "max_deg", "str"),  # type: ignore[arg-type]
        ("axis-none", lambda: JointAngle("base", [0, None, 1], 60.0), "axis", "NoneType"),  # type: ignore[arg-type]
        ("plane-str", lambda: DesignPlane(("0", 1.0), (0.0, 1.0)), "plane.R1", "str"),  # type: ignore[arg-type]
        ("plane-bool", lambda: DesignPlane((0.0, 1.0), (False, 1.0)), "plane.r1", "bool"),
        ("segment-str", lambda: Segment(["0", 0, 1], [0, 0, 1]), "segment.from", "str"),  # type: ignore[arg-type]
        ("box-none", lambda: Box([0, 0, 0], [1, 1, None]), "box.max", "NoneType"),  # type: ignore[arg-type]
        ("euler-bool", lambda: Segment([0, 0, 1], [0, 0, 1], [True, 0, 0]), "euler_deg", "bool"),  # type: ignore[arg-type]
        ("dirs-str", lambda: Robot([["1", 0, 0]], [[1, 0, 0]]), "robot.base_dirs", "str"),  # type: ignore[list-item]
        ("angles-str", lambda: Robot.from_angles(["0"], [0]), "base_angles_deg", "str"),  # type: ignore[list-item]
    ]
    return [pytest.param(make, key, what, id=name) for name, make, key, what in cases]


@pytest.mark.parametrize(("make", "key", "what"), _api_cases())
def test_api_refuses_non_numbers_as_files_do(make: Any, key: str, what: str) -> None:
    """Before the fix ``LegVelocity("0.65", ...)`` was a speed bound of 0.65."""
    with pytest.raises(ProblemError) as info:
        make()
    assert key in info.value.key
    assert info.value.message == f"expected a number, got {what}"


def test_api_refuses_huge_numbers() -> None:
    from gough_design.problem import Segment

    with pytest.raises(ProblemError, match=r"segment\.to: number too large"):
        Segment([0, 0, 1], [0, 0, 10**400])
    with pytest.raises(ProblemError, match=r"max: number too large"):
        LegVelocity(1e101, [[0.0, 0.0, 1.0]])
    # 1e100 itself is accepted, and numpy numbers are numbers.
    assert LegVelocity(np.float32(1e30), [[0, 0, 1e100]]).velocities[0, 2] == 1e100


@given(
    st.lists(
        st.floats(min_value=-1e6, max_value=1e6, allow_nan=False).filter(
            lambda x: x == 0 or abs(x) > 1e-6
        ),
        min_size=3,
        max_size=3,
    ).filter(any),
    st.integers(min_value=-1070, max_value=1000),
)
def test_direction_scaled_by_any_power_of_two_is_the_same(
    vector: list[float], exponent: int
) -> None:
    """Scaling by 2**k is exact, so the normalised direction must not change at all;
    and it is the unit vector, by a sum of squares computed here in exact rationals."""
    from fractions import Fraction

    from gough_design.problem import Robot

    scaled = [math.ldexp(x, exponent) for x in vector]
    assume(all(math.isfinite(x) for x in scaled))
    # No component may fall into the subnormals, where scaling loses bits.
    assume(all(x == 0 or abs(x) >= 2.2250738585072014e-308 for x in scaled))
    robot = Robot([scaled], [vector])
    assert np.array_equal(robot.base_dirs, robot.platform_dirs)
    norm = math.sqrt(float(sum(Fraction(x) ** 2 for x in vector)))
    expected = [x / norm for x in vector]
    assert np.allclose(robot.base_dirs[0], expected, rtol=0, atol=4e-16)


# --- the fast reader for long files ---------------------------------------------------

EXAMPLES = sorted((Path(__file__).parent.parent / "docs" / "examples").glob("*.toml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_fast_reader_gives_tomllib_values_on_the_examples(path: Path) -> None:
    import tomllib

    from gough_design import load

    text = path.read_text(encoding="utf-8")
    with mock.patch.object(load, "FAST_TOML", 0):
        assert load.read_toml(text) == tomllib.loads(text)


@pytest.mark.parametrize(("text", "key"), bad_input_params())
def test_fast_reader_words_every_bad_input_as_tomllib(tmp_path: Path, text: str, key: str) -> None:
    """Every bad file gives the same one-line message whichever reader reads it first."""
    from gough_design import load

    path = write(tmp_path, text)
    messages = []
    for limit in (load.FAST_TOML, 0):
        with mock.patch.object(load, "FAST_TOML", limit):
            try:
                load_problem(path)
            except ProblemError as exc:
                messages.append(str(exc))
            except TypeError as exc:  # the table's known bugs (xfail there) fail alike here
                messages.append(f"TypeError: {exc}")
    assert len(messages) == 2
    assert messages[0] == messages[1]


@pytest.mark.parametrize(
    "text",
    [
        "x = " + "9" * 5000 + "\n",  # tomllib: int() refuses it; rtoml: overflow
        "x = " + "[" * 2000 + "]" * 2000 + "\n",  # nesting
        "\ufeff[robot]\n",  # a byte-order mark (rtoml skips it)
        "x = 1e400\n",
        "a = 1\na = 2\n",
    ],
    ids=["long-integer", "deep", "bom", "huge-float", "duplicate"],
)
def test_fast_reader_leaves_the_edges_of_toml_to_tomllib(text: str) -> None:
    """Where rtoml refuses (or would differ), tomllib's verdict and message stand."""
    import tomllib

    from gough_design import load

    def verdict(limit: int) -> str:
        with mock.patch.object(load, "FAST_TOML", limit):
            try:
                return repr(load.read_toml(text))
            except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
                return f"{type(exc).__name__}: {exc}"

    import sys

    with mock.patch.dict(sys.modules, {"rtoml": None}):  # tomllib alone: the reference
        reference = verdict(0)
    assert verdict(0) == reference


@pytest.mark.slow
def test_a_long_file_reads_as_with_tomllib(tmp_path: Path) -> None:
    """Over the size limit (rtoml reads it) the problem is the one tomllib's values give."""
    import sys

    from gough_design import load

    rng = np.random.default_rng(3)
    pts = np.cumsum(rng.normal(0.0, 0.01, (8001, 3)), axis=0) + [0.0, 0.0, 1.0]
    tables = [
        f"[[segment]]\nfrom = {pts[k].tolist()}\nto = {pts[k + 1].tolist()}\n"
        f'euler_deg = [{k % 7}, 0, 0]\nspeed = {0.2 + k * 1e-5!r}\nname = "s{k}"\n'
        for k in range(8000)
    ]
    text = problem_text(workspace="".join(tables), constraints=VELOCITY)
    assert len(text) > load.FAST_TOML
    path = write(tmp_path, text)
    import rtoml  # a dependency: the fast path is the one taken

    real = rtoml.loads
    with mock.patch.object(rtoml, "loads", side_effect=real) as spy:
        fast = load_problem(path)
    assert spy.call_count == 1
    with mock.patch.dict(sys.modules, {"rtoml": None}):
        slow = load_problem(path)
    assert len(fast.segments) == len(slow.segments) == 8000
    with mock.patch.object(load, "FAST_TABLES", 7999), mock.patch.object(rtoml, "loads") as never:
        many = load_problem(path)  # too many tables for rtoml's memory: tomllib reads it
    never.assert_not_called()
    assert len(many.segments) == 8000
    for a, b in zip(fast.segments, slow.segments, strict=True):
        assert a.name == b.name and a.speed == b.speed
        assert np.array_equal(a.start, b.start) and np.array_equal(a.end, b.end)
        assert np.array_equal(a.rotation, b.rotation)


def test_huge_plane_is_bad_input() -> None:
    from gough_design.problem import DesignPlane

    # The plane refuses coordinates the conics could not square (problem.MAX_MAGNITUDE).
    with pytest.raises(ProblemError, match=r"^plane.R1: .*too large"):
        DesignPlane((0.0, 1e200), (0.0, 2.0))


def test_path_text_is_pathlibs_spelling() -> None:
    """load_problem names its file as str(pathlib.Path(file)) did, without pathlib (start-up):
    the file's name in messages, and the folder of its [[trajectory]] files."""
    import itertools
    import os
    import pathlib

    from gough_design.load import path_text

    parts = ["", "/", "//", "///", ".", "..", "a", "b.toml", " ", ".x"]
    for n in range(5):
        for combo in itertools.product(parts, repeat=n):
            text = "".join(combo)
            assert path_text(text) == str(pathlib.Path(text)), text
            assert (os.path.dirname(path_text(text)) or ".") == str(pathlib.Path(text).parent)
    assert path_text(pathlib.Path("x/./y.toml")) == "x/y.toml"
