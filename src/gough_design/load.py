"""Read a problem file (TOML, format 1) into a validated :class:`Problem`.

Every rejection is a :class:`~gough_design.errors.ProblemError` whose message
names the key, counted the way a user reads the file: ``constraint[2].max``
is the max of the second ``[[constraint]]`` table.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from .choose_settings import parse_choose
from .errors import ProblemError, TomlSyntaxError
from .problem import (
    Box,
    Constraint,
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    RailStroke,
    Robot,
    Segment,
)

__all__ = ["load_problem", "parse_problem"]

_TOP = {"format", "title", "robot", "plane", "segment", "box", "constraint", "choose"}
_ROBOT = {
    "base_angles_deg",
    "platform_angles_deg",
    "base_dirs",
    "platform_dirs",
    "planes",
    "kind",
    "leg_length",
    "rail_dirs",
    "rail_branch",
}
_PLANE = {"R1", "r1"}
_SEGMENT = {"from", "to", "euler_deg", "euler_seq", "euler_range_deg"}
_BOX = {"min", "max", "euler_deg", "euler_seq", "euler_range_deg"}
_KINDS: dict[str, set[str]] = {
    "leg_velocity": {"kind", "max", "velocities", "twists"},
    "leg_length": {"kind", "min", "max"},
    "joint_angle": {"kind", "joint", "axis", "max_deg"},
    "rail_stroke": {"kind", "min", "max"},
}
_TWIST = {"v", "omega_deg_s"}

_T = TypeVar("_T")


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file.

    Parameters
    ----------
    path : str or Path
        A TOML file in the format of ``docs/format.md``.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemError
        The message names the offending key or line.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> text = '''
    ... [robot]
    ... base_angles_deg = [0]
    ... platform_angles_deg = [0]
    ... [plane]
    ... R1 = [0.0, 1.0]
    ... r1 = [0.0, 1.0]
    ... [[segment]]
    ... from = [0, 0, 1]
    ... to = [0.2, 0, 1]
    ... [[constraint]]
    ... kind = "leg_velocity"
    ... max = 0.5
    ... velocities = [[1, 0, 0]]
    ... '''
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = pathlib.Path(d, "p.toml")
    ...     _ = p.write_text(text)
    ...     problem = load_problem(p)
    >>> problem.robot.legs, len(problem.segments)
    (1, 1)
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ProblemError(str(path), f"cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise TomlSyntaxError(str(path), f"not UTF-8 text ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise TomlSyntaxError(str(path), f"malformed TOML: {exc}") from None
    return parse_problem(data)


def parse_problem(data: Mapping[str, Any]) -> Problem:
    """Validate a problem given as a mapping (the parsed TOML document).

    Examples
    --------
    >>> parse_problem({"robot": {}})
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: robot: give base_angles_deg or base_dirs
    """
    _keys(data, _TOP, "")
    fmt = data.get("format", 1)
    if type(fmt) is not int or fmt != 1:
        raise ProblemError("format", f"unknown format {fmt!r}; only 1 exists")
    title = data.get("title", "")
    if not isinstance(title, str):
        raise ProblemError("title", "expected a string")
    robot = _robot(_table(data, "robot", required=True))
    plane = _plane(_table(data, "plane", required=True))
    segments = tuple(
        _segment(t, f"segment[{i}]") for i, t in enumerate(_tables(data, "segment"), start=1)
    )
    boxes = tuple(_box(t, f"box[{i}]") for i, t in enumerate(_tables(data, "box"), start=1))
    constraints = tuple(
        _constraint(t, f"constraint[{i}]", robot.legs)
        for i, t in enumerate(_tables(data, "constraint"), start=1)
    )
    choose = parse_choose(data.get("choose"))
    return Problem(robot, plane, segments, boxes, constraints, title, choose)


# --- sections -----------------------------------------------------------------


def _robot(t: Mapping[str, Any]) -> Robot:
    _keys(t, _ROBOT, "robot")
    base = _dirs(t, "base", "robot")
    platform = _dirs(t, "platform", "robot")
    if len(base) != len(platform):
        name = "platform_angles_deg" if "platform_angles_deg" in t else "platform_dirs"
        raise ProblemError(
            f"robot.{name}",
            f"{_count(len(platform), 'platform joint')} for {_count(len(base), 'base joint')}; "
            "give one per leg",
        )
    planes = t.get("planes", "shared")
    kind = t.get("kind", "gough")
    length: float | list[float] | None = None
    if "leg_length" in t:
        raw = t["leg_length"]
        length = (
            _numbers(raw, "robot.leg_length", length=None)
            if isinstance(raw, list)
            else _number(raw, "robot.leg_length")
        )
    rails = None
    if "rail_dirs" in t:
        rows = _list(t["rail_dirs"], "robot.rail_dirs")
        rails = [
            _numbers(r, f"robot.rail_dirs[{i}]", length=3) for i, r in enumerate(rows, start=1)
        ]
        if len(rails) != len(base):
            raise ProblemError("robot.rail_dirs", f"{len(rails)} rails for {len(base)} legs")
    branch = t.get("rail_branch", "low")
    return _build(
        lambda: Robot(
            _floats(base),
            _floats(platform),
            planes,
            kind,
            None if length is None else _floats(length),
            None if rails is None else _floats(rails),
            branch,
        ),
        "robot",
    )


def _dirs(t: Mapping[str, Any], which: str, where: str) -> list[list[float]]:
    angles_key, dirs_key = f"{which}_angles_deg", f"{which}_dirs"
    if angles_key in t and dirs_key in t:
        raise ProblemError(f"{where}.{dirs_key}", f"give {angles_key} or {dirs_key}, not both")
    if angles_key in t:
        angles = _numbers(t[angles_key], f"{where}.{angles_key}", length=None)
        return [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in angles]
    if dirs_key in t:
        rows = _list(t[dirs_key], f"{where}.{dirs_key}")
        if not rows:
            raise ProblemError(f"{where}.{dirs_key}", "expected at least one direction")
        out = []
        for i, row in enumerate(rows, start=1):
            vec = _numbers(row, f"{where}.{dirs_key}[{i}]", length=3)
            if not any(vec):
                raise ProblemError(f"{where}.{dirs_key}[{i}]", "zero vector")
            out.append(vec)
        return out
    raise ProblemError(where, f"give {angles_key} or {dirs_key}")


def _plane(t: Mapping[str, Any]) -> DesignPlane:
    _keys(t, _PLANE, "plane")
    ranges = {}
    for name in ("R1", "r1"):
        key = f"plane.{name}"
        lo, hi = _numbers(_required(t, name, "plane"), key, length=2)
        if not lo < hi:
            raise ProblemError(key, f"empty range: lo = {lo} must be < hi = {hi}")
        ranges[name] = (lo, hi)
    return DesignPlane(ranges["R1"], ranges["r1"])


def _orientation(
    t: Mapping[str, Any], where: str
) -> tuple[list[float], str, list[list[float]] | None]:
    euler = _numbers(t.get("euler_deg", [0.0, 0.0, 0.0]), f"{where}.euler_deg", length=3)
    seq = t.get("euler_seq", "xyz")
    if not isinstance(seq, str):
        raise ProblemError(f"{where}.euler_seq", 'expected a string such as "xyz"')
    ranges = None
    if "euler_range_deg" in t:
        if "euler_deg" in t:
            raise ProblemError(
                f"{where}.euler_range_deg", "give euler_deg or euler_range_deg, not both"
            )
        key = f"{where}.euler_range_deg"
        rows = _list(t["euler_range_deg"], key)
        if len(rows) != 3:
            raise ProblemError(key, f"expected three [lo, hi] pairs, got {len(rows)}")
        ranges = [_numbers(r, f"{key}[{i}]", length=2) for i, r in enumerate(rows, start=1)]
    return euler, seq, ranges


def _segment(t: Mapping[str, Any], where: str) -> Segment:
    _keys(t, _SEGMENT, where)
    start = _numbers(_required(t, "from", where), f"{where}.from", length=3)
    end = _numbers(_required(t, "to", where), f"{where}.to", length=3)
    euler, seq, ranges = _orientation(t, where)
    return _build(
        lambda: Segment(
            _floats(start),
            _floats(end),
            _floats(euler),
            seq,
            None if ranges is None else _floats(ranges),
        ),
        where,
        prefix="segment.",
    )


def _box(t: Mapping[str, Any], where: str) -> Box:
    _keys(t, _BOX, where)
    lo = _numbers(_required(t, "min", where), f"{where}.min", length=3)
    hi = _numbers(_required(t, "max", where), f"{where}.max", length=3)
    euler, seq, ranges = _orientation(t, where)
    return _build(
        lambda: Box(
            _floats(lo),
            _floats(hi),
            _floats(euler),
            seq,
            None if ranges is None else _floats(ranges),
        ),
        where,
        prefix="box.",
    )


def _constraint(t: Mapping[str, Any], where: str, legs: int) -> Constraint:
    kind = _required(t, "kind", where)
    if not isinstance(kind, str) or kind not in _KINDS:
        valid = ", ".join(repr(k) for k in _KINDS)
        raise ProblemError(f"{where}.kind", f"unknown kind {kind!r}; expected one of {valid}")
    _keys(t, _KINDS[kind], where)
    if kind == "leg_velocity":
        raw_max = _required(t, "max", where)
        if isinstance(raw_max, list):
            bounds = _numbers(raw_max, f"{where}.max", length=None)
            if len(bounds) not in (1, legs):
                raise ProblemError(
                    f"{where}.max", f"{len(bounds)} bounds for {legs} legs; give one or one per leg"
                )
        else:
            bounds = [_number(raw_max, f"{where}.max")]
        if "velocities" not in t and "twists" not in t:
            raise ProblemError(f"{where}.velocities", "missing required key")
        rows = _list(t.get("velocities", []), f"{where}.velocities")
        if "velocities" in t and not rows:
            raise ProblemError(f"{where}.velocities", "expected at least one velocity")
        vels = [
            _numbers(r, f"{where}.velocities[{i}]", length=3) for i, r in enumerate(rows, start=1)
        ]
        twists = [
            _twist(tw, f"{where}.twists[{i}]")
            for i, tw in enumerate(_list(t.get("twists", []), f"{where}.twists"), start=1)
        ]
        if "twists" in t and not twists:
            raise ProblemError(f"{where}.twists", "expected at least one twist")
        return _build(
            lambda: LegVelocity(
                _floats(bounds),
                _floats(vels) if vels else np.zeros((0, 3)),
                _floats(twists) if twists else np.zeros((0, 6)),
            ),
            where,
        )
    if kind in ("leg_length", "rail_stroke"):
        lo = _number(t["min"], f"{where}.min") if "min" in t else None
        hi = _number(t["max"], f"{where}.max") if "max" in t else None
        cls = LegLength if kind == "leg_length" else RailStroke
        return _build(lambda: cls(lo, hi), where)
    joint = _required(t, "joint", where)
    axis = _numbers(_required(t, "axis", where), f"{where}.axis", length=3)
    max_deg = _number(_required(t, "max_deg", where), f"{where}.max_deg")
    return _build(lambda: JointAngle(joint, _floats(axis), max_deg), where)


def _twist(t: Any, where: str) -> list[float]:
    if not isinstance(t, dict):
        raise ProblemError(where, "expected a table {v = [...], omega_deg_s = [...]}")
    _keys(t, _TWIST, where)
    v = _numbers(t.get("v", [0.0, 0.0, 0.0]), f"{where}.v", length=3)
    omega = _numbers(t.get("omega_deg_s", [0.0, 0.0, 0.0]), f"{where}.omega_deg_s", length=3)
    if not any(v) and not any(omega):
        raise ProblemError(where, "zero twist")
    return v + omega


# --- helpers ---


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def _build(make: Callable[[], _T], where: str, prefix: str = "") -> _T:
    """Run a dataclass constructor, re-keying its error to the file's key."""
    try:
        return make()
    except ProblemError as exc:
        key = exc.key
        if prefix and key.startswith(prefix):
            key = key[len(prefix) :]
        # segment.from -> segment[2].from ; max -> constraint[1].max
        key = (
            _FILE_KEYS.get(key, key) if where == "robot" else f"{where}.{_FILE_KEYS.get(key, key)}"
        )
        raise ProblemError(key, exc.message) from None


# Dataclass field names that differ from the file's keys.
_FILE_KEYS = {"lo": "min", "hi": "max", "start": "from", "end": "to"}


def _keys(t: Mapping[str, Any], allowed: set[str], where: str) -> None:
    for key in t:
        if key not in allowed:
            name = f"{where}.{key}" if where else key
            what = "section" if isinstance(t[key], (dict, list)) and not where else "key"
            valid = ", ".join(sorted(allowed))
            raise ProblemError(name, f"unknown {what}; expected one of {valid}")


def _required(t: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in t:
        raise ProblemError(f"{where}.{key}", "missing required key")
    return t[key]


def _table(data: Mapping[str, Any], key: str, *, required: bool) -> Mapping[str, Any]:
    if key not in data:
        if required:
            raise ProblemError(key, f"missing required section [{key}]")
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise ProblemError(key, f"expected a table [{key}]")
    return value


def _tables(data: Mapping[str, Any], key: str) -> list[Mapping[str, Any]]:
    value = data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ProblemError(key, f"expected an array of tables [[{key}]]")
    return value


def _list(value: Any, key: str) -> list[Any]:
    if not isinstance(value, list):
        raise ProblemError(key, f"expected a list, got {type(value).__name__}")
    return value


def _number(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError(key, f"expected a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ProblemError(key, "NaN or infinite number")
    return number


def _floats(numbers: float | list[float] | list[list[float]]) -> NDArray[np.float64]:
    # The dataclasses store arrays; they would convert lists themselves, but
    # their fields are typed as the arrays they hold.
    return np.asarray(numbers, dtype=float)


def _numbers(value: Any, key: str, *, length: int | None) -> list[float]:
    items = _list(value, key)
    if length is not None and len(items) != length:
        raise ProblemError(key, f"expected {length} numbers, got {len(items)}")
    if length is None and not items:
        raise ProblemError(key, "expected at least one number")
    return [_number(v, f"{key}[{i}]") for i, v in enumerate(items, start=1)]
