"""Read a problem file (TOML, format 1) into a validated :class:`Problem`.

Every rejection is a :class:`~gough_design.errors.ProblemError` whose message
names the key, counted the way a user reads the file: ``constraint[2].max``
is the max of the second ``[[constraint]]`` table.
"""

from __future__ import annotations

import itertools
import math
import os
import re
import tomllib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from . import constraints as _kinds
from .constraints import Constraint
from .errors import ProblemError, TomlSyntaxError
from .problem import (
    Box,
    DesignPlane,
    Problem,
    Robot,
    Segment,
)
from .tables import build as _build
from .tables import count as _count
from .tables import floats as _floats
from .tables import keys as _keys
from .tables import list_of as _list
from .tables import number as _number
from .tables import numbers as _numbers
from .tables import required as _required
from .tables import table as _table
from .tables import tables as _tables
from .values import MAX_MAGNITUDE, require_nonnegative, require_positive

if TYPE_CHECKING:
    from pathlib import Path

    from .trajectory import Moves

# The tool path readers (.trajectory, with csv and the G-code reader) are imported by
# the [[trajectory]] tables that need them (start-up, bench/bench_startup.py).

__all__ = ["load_problem", "parse_problem", "read_problem"]

_TOP = {
    "format",
    "title",
    "units",
    "robot",
    "plane",
    "segment",
    "box",
    "constraint",
    "trajectory",
    "choose",
    "sweep",
}
_ROBOT = {
    "base_angles_deg",
    "platform_angles_deg",
    "base_dirs",
    "platform_dirs",
    "base_pairs",
    "platform_pairs",
    "planes",
    "kind",
    "leg_length",
    "rail_dirs",
    "rail_branch",
}
_PLANE = {"R1", "r1"}
_SEGMENT = {
    "from",
    "to",
    "euler_deg",
    "euler_seq",
    "euler_range_deg",
    "name",
    "speed",
    "omega_deg_s",
}
_BOX = {"min", "max", "euler_deg", "euler_seq", "euler_range_deg"}
_TWIST = {"v", "omega_deg_s"}
_TRAJECTORY = {
    "file",
    "scale",
    "origin",
    "tool_offset",
    "euler_deg",
    "euler_seq",
    "euler_range_deg",
    "rapid_speed",
    "arc_tolerance",
    "home",
    "rotary_seq",
}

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
    name = path_text(path)
    try:
        with open(name, "rb") as file:
            raw = file.read()
    except OSError as exc:
        raise ProblemError(name, f"cannot read: {exc.strerror or exc}") from None
    return read_problem(raw, name, base=os.path.dirname(name) or ".")


def path_text(path: str | os.PathLike[str]) -> str:
    """``str(pathlib.Path(path))`` without importing pathlib (some 6 ms of ``check``'s start-up).

    On POSIX, for a ``str``: empty parts and ``.`` parts go, ``..`` stays,
    a leading ``//`` (not ``///``) is kept, nothing is left as ``.``.
    Elsewhere, and for anything but text, pathlib itself.

    Examples
    --------
    >>> [path_text(p) for p in ("./a//b/", "", "//x/./y", "///z", "a/../b")]
    ['a/b', '.', '//x/y', '/z', 'a/../b']
    """
    text = os.fspath(path)
    if os.name != "posix" or not isinstance(text, str):
        from pathlib import Path

        return str(Path(path))
    if text.startswith("//") and not text.startswith("///"):
        root = "//"
    else:
        root = "/" if text.startswith("/") else ""
    parts = [part for part in text.split("/") if part and part != "."]
    return root + "/".join(parts) or "."


def read_problem(raw: bytes, name: str, base: str | Path | None = None) -> Problem:
    """Read and validate a problem file's bytes (``load_problem`` without the file).

    ``name`` is the file's name in messages; ``base`` the folder that
    ``[[trajectory]]`` files are relative to (default: the working directory).
    The command line reads standard input (``PROBLEM`` = ``-``) with it.

    Examples
    --------
    >>> read_problem(b"[robot", "<stdin>")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    gough_design.errors.TomlSyntaxError: <stdin>: malformed TOML: ...
    """
    try:
        data = read_toml(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise TomlSyntaxError(name, f"not UTF-8 text ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise TomlSyntaxError(name, f"malformed TOML: {exc}") from None
    except RecursionError:
        raise TomlSyntaxError(name, "arrays or inline tables nested too deeply to read") from None
    except ValueError as exc:
        # tomllib lets int() refuse an integer of more than 4300 digits.
        raise TomlSyntaxError(name, _long_integer(raw, exc)) from None
    return parse_problem(data, base=base)


#: Files of more characters than this are read with rtoml when it is installed...
FAST_TOML = 1 << 20
#: ... unless they hold more tables than this: rtoml's peak memory is about
#: 5.5 KB per table (tomllib's 1.4 KB), so this keeps it under about 700 MB.
FAST_TABLES = 120_000


def read_toml(text: str) -> dict[str, Any]:
    """A TOML document as Python values: tomllib's answer, read faster when the file is long.

    tomllib is written in Python; rtoml, a TOML 1.0 reader in Rust, reads
    long files several times faster and gives the same values (tested;
    ``bench/bench_load.py`` measures both).  So a file over
    :data:`FAST_TOML` characters is read with rtoml, and anything rtoml
    refuses is read again with tomllib, so that every error (and every
    verdict on an edge of the format: huge integers, deep nesting) is
    tomllib's.  A byte-order mark, which rtoml skips and tomllib refuses,
    goes to tomllib directly.  rtoml's speed costs memory (about four times
    tomllib's per table), so a file of more than :data:`FAST_TABLES` tables
    is left to tomllib: memory stays bounded.  (A short file is tomllib's for
    start-up too: rtoml imports pathlib, which ``check`` does without, and the
    two cost more than tomllib's 3.5 ms.)
    """
    if len(text) > FAST_TOML and not text.startswith("\ufeff") and text.count("[[") <= FAST_TABLES:
        try:
            import rtoml
        except ImportError:  # a platform without its wheel: tomllib alone
            pass
        else:
            try:
                data: dict[str, Any] = rtoml.loads(text)
                return data
            except rtoml.TomlParsingError:  # tomllib words the error
                pass
    return tomllib.loads(text)


def _long_integer(raw: bytes, exc: ValueError) -> str:
    """The message for an integer too long for ``int()``, naming its line if found."""
    match = re.search(rb"[0-9][0-9_]{4300,}", raw)
    if match is None:
        return f"malformed TOML: {exc}"
    line = raw.count(b"\n", 0, match.start()) + 1
    return f"line {line}: number too large ({match.end() - match.start()} digits)"


def parse_problem(
    data: Mapping[str, Any],
    base: str | Path | None = None,
    *,
    memo: dict[Any, Any] | None = None,
) -> Problem:
    """Validate a problem given as a mapping (the parsed TOML document).

    ``base`` is the folder that ``[[trajectory]]`` files are relative to
    (the problem file's; default: the working directory).  ``memo``, a dict
    kept across calls on documents that share tables (a sweep's grid points:
    :func:`gough_design.sweep_settings.write_values` copies only the tables
    it changes), reuses the moves of a ``[[segment]]`` list or a
    ``[[trajectory]]`` table already read, the very same object, instead of
    reading its file again.

    Examples
    --------
    >>> parse_problem({"robot": {}})
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: robot: give base_angles_deg, base_dirs or base_pairs
    """
    _keys(data, _TOP, "")
    fmt = data.get("format", 1)
    if type(fmt) is not int or fmt != 1:
        raise ProblemError("format", f"unknown format {fmt!r}; only 1 exists")
    title = data.get("title", "")
    if not isinstance(title, str):
        raise ProblemError("title", "expected a string")
    units = data.get("units", "")
    if not isinstance(units, str):
        raise ProblemError("units", 'expected a string, the length unit (e.g. "mm")')
    robot = _robot(_table(data, "robot", required=True))
    plane = _plane(_table(data, "plane", required=True))
    segments = _memoised(memo, _tables(data, "segment"), None, _segments)
    for i, t in enumerate(_tables(data, "trajectory"), start=1):
        from pathlib import Path

        folder = Path(base) if base is not None else Path()
        segments += _memoised(
            memo,
            t,
            folder,
            lambda t, i=i, folder=folder: _trajectory(t, f"trajectory[{i}]", folder),
        )
    boxes = tuple(_box(t, f"box[{i}]") for i, t in enumerate(_tables(data, "box"), start=1))
    constraints = tuple(
        _constraint(t, f"constraint[{i}]", robot.legs)
        for i, t in enumerate(_tables(data, "constraint"), start=1)
    )
    # The [choose] and [[sweep]] readers are imported by the files that have those tables.
    choose = None
    if data.get("choose") is not None:
        from .choose_settings import parse_choose

        choose = parse_choose(data["choose"])
    problem = Problem(robot, plane, segments, boxes, constraints, title, choose, units)
    # [[sweep]] tables: checked (every key a number of this document) once the problem as
    # written is, so the file's own errors come first; `sweep` uses them.
    if "sweep" in data:
        from .sweep_settings import parse_sweeps

        parse_sweeps(data)
    return problem


def _memoised(memo: dict[Any, Any] | None, table: Any, base: Any, read: Any) -> Any:
    """``read(table)``, or its answer kept in ``memo`` for this very ``table`` object."""
    if memo is None or not table:
        return read(table)
    key = (id(table), str(base))
    kept = memo.pop(key, None)
    if kept is not None and kept[0] is table:  # the object itself, not a reused id
        memo[key] = kept  # the most recently used last
        return kept[1]
    answer = read(table)
    if len(memo) >= _MEMO:  # tables a sweep changes are new at every grid point
        memo.pop(next(iter(memo)))
    memo[key] = (table, answer)  # the table is held, so its id is not reused meanwhile
    return answer


#: The most tables a ``memo`` keeps (the least recently used go first).
_MEMO = 64


# --- sections -----------------------------------------------------------------


def _robot(t: Mapping[str, Any]) -> Robot:
    _keys(t, _ROBOT, "robot")
    base = _dirs(t, "base", "robot")
    platform = _dirs(t, "platform", "robot")
    if len(base) != len(platform):
        name = next(
            (k for k in ("platform_angles_deg", "platform_pairs") if k in t), "platform_dirs"
        )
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
    angles_key, dirs_key, pairs_key = f"{which}_angles_deg", f"{which}_dirs", f"{which}_pairs"
    given = [k for k in (angles_key, dirs_key, pairs_key) if k in t]
    if len(given) > 1:
        raise ProblemError(
            f"{where}.{given[-1]}",
            f"give one of {angles_key}, {dirs_key} or {pairs_key}, not {' and '.join(given)}",
        )
    if pairs_key in t or angles_key in t:
        if pairs_key in t:
            key = f"{where}.{pairs_key}"
            angles = _pairs(t[pairs_key], key)
        else:
            key = f"{where}.{angles_key}"
            angles = _numbers(t[angles_key], key, length=None)
        # Angles obey the magnitude limit as every other number (cos and sin would
        # quietly take 1e308); checked at once, a robot may have many legs.
        big = np.flatnonzero(np.abs(np.asarray(angles, dtype=float)) > MAX_MAGNITUDE)
        if big.size:
            raise ProblemError(f"{key}[{big[0] + 1}]", "number too large (magnitude above 1e100)")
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
    raise ProblemError(where, f"give {angles_key}, {dirs_key} or {pairs_key}")


_PAIRS = {"centres_deg", "half_spacing_deg"}


def _pairs(value: Any, key: str) -> list[float]:
    """The joint angles of ``{centres_deg = [...], half_spacing_deg = h}``, in leg order.

    Legs 2k-1 and 2k sit at ``centre_k - h`` and ``centre_k + h``.

    Examples
    --------
    >>> _pairs({"centres_deg": [0, 120], "half_spacing_deg": 15}, "robot.base_pairs")
    [-15.0, 15.0, 105.0, 135.0]
    >>> _pairs({"centres_deg": [0]}, "robot.base_pairs")
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: robot.base_pairs.half_spacing_deg: missing required key
    """
    if not isinstance(value, dict):
        raise ProblemError(
            key, "expected a table such as {centres_deg = [0, 120, 240], half_spacing_deg = 15}"
        )
    _keys(value, _PAIRS, key)
    centres = _numbers(_required(value, "centres_deg", key), f"{key}.centres_deg", length=None)
    h = _number(_required(value, "half_spacing_deg", key), f"{key}.half_spacing_deg")
    return [a for c in centres for a in (c - h, c + h)]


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
    name = t.get("name")
    if name is not None and not isinstance(name, str):
        raise ProblemError(f"{where}.name", "expected a string")
    speed = _number(t["speed"], f"{where}.speed") if "speed" in t else None
    omega = None
    if "omega_deg_s" in t:
        omega = _numbers(t["omega_deg_s"], f"{where}.omega_deg_s", length=3)
        if speed is None:
            raise ProblemError(
                f"{where}.omega_deg_s", "a path twist needs a speed (0 for a turn in place)"
            )
    return _build(
        lambda: Segment(
            _floats(start),
            _floats(end),
            _floats(euler),
            seq,
            None if ranges is None else _floats(ranges),
            name=name,
            speed=speed,
            omega_deg_s=None if omega is None else _floats(omega),
        ),
        where,
        prefix="segment.",
    )


_PLAIN = {"from", "to", "euler_deg", "euler_seq", "name", "speed", "omega_deg_s"}
_REAL = (int, float)


def _segments(tables: list[Mapping[str, Any]]) -> tuple[Segment, ...]:
    """Every ``[[segment]]``: checked as arrays at once when they are plain, else one by one.

    Any doubt (a key, a type, a value out of range) sends the whole list
    through :func:`_segment`, which names the offending key.
    """
    fast = _segments_batch(tables) if len(tables) > 16 else None
    if fast is not None:
        return fast
    return tuple(_segment(t, f"segment[{i}]") for i, t in enumerate(tables, start=1))


def _all_plain(tables: list[Mapping[str, Any]]) -> bool:
    """Whether every segment table has only well-typed keys (the batch path reads them).

    The types are gathered key by key over all tables (loops in C, not one
    Python function call per table).
    """
    if not all(t.keys() <= _PLAIN for t in tables):
        return False
    zero = (0.0, 0.0, 0.0)
    for key in ("from", "to", "euler_deg", "omega_deg_s"):
        values = [t.get(key, zero) for t in tables]
        if not set(map(type, values)) <= {list, tuple} or set(map(len, values)) != {3}:
            return False
        if not set(map(type, itertools.chain.from_iterable(values))) <= set(_REAL):
            return False
    return (
        {type(t.get("speed", 0.0)) for t in tables} <= set(_REAL)
        and {type(t.get("name", "")) for t in tables} <= {str}
        and {type(t.get("euler_seq", "xyz")) for t in tables} <= {str}
    )


def _segments_batch(tables: list[Mapping[str, Any]]) -> tuple[Segment, ...] | None:
    if not _all_plain(tables):
        return None
    zero = (0.0, 0.0, 0.0)
    try:
        starts = np.array([t["from"] for t in tables], dtype=float)
        ends = np.array([t["to"] for t in tables], dtype=float)
        speeds = np.array([t.get("speed", math.nan) for t in tables], dtype=float)
    except (KeyError, OverflowError, ValueError, TypeError):
        return None
    if not (np.all(np.isfinite(starts)) and np.all(np.isfinite(ends))):
        return None
    if max(float(np.abs(starts).max()), float(np.abs(ends).max())) > MAX_MAGNITUDE:
        return None  # the one-by-one path names the key
    given = np.array(["speed" in t for t in tables], dtype=bool)
    if np.any(~np.isfinite(speeds[given])) or np.any(speeds[given] < 0):
        return None
    turning = np.array(["omega_deg_s" in t for t in tables], dtype=bool)
    omegas = None
    if turning.any():
        if np.any(turning & ~given):
            return None  # the one-by-one path names the segment without a speed
        nan3 = (math.nan, math.nan, math.nan)
        omegas = np.array([t.get("omega_deg_s", nan3) for t in tables], dtype=float)
        if not np.all(np.isfinite(omegas[turning])):
            return None
        if np.any(np.abs(omegas[turning]) > MAX_MAGNITUDE):
            return None
    if np.any(speeds[given] > MAX_MAGNITUDE):
        return None
    likes: dict[tuple[str, tuple[float, ...]], Segment] = {}
    rows: list[Segment] = []
    for i, t in enumerate(tables, start=1):
        seq = t.get("euler_seq", "xyz")
        euler = t.get("euler_deg", zero)
        key = (seq, tuple(euler))
        like = likes.get(key)
        if like is None:
            try:
                like = likes[key] = _segment(
                    {
                        "from": [0, 0, 0],
                        "to": [0, 0, 0],
                        "euler_deg": list(euler),
                        "euler_seq": seq,
                    },
                    f"segment[{i}]",
                )
            except (ProblemError, OverflowError):
                return None
        rows.append(like)
    names = [t.get("name") for t in tables]
    return Segment.batch(starts, ends, rows, names, speeds, omegas=omegas)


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
    """One ``[[constraint]]`` table, read by the class of its ``kind``."""
    kind = _required(t, "kind", where)
    cls = _kinds.find(kind) if isinstance(kind, str) else None
    if cls is None:
        valid = ", ".join(repr(k) for k in _kinds.KINDS)
        raise ProblemError(f"{where}.kind", f"unknown kind {kind!r}; expected one of {valid}")
    _keys(t, cls.keys, where)
    return cls.from_table(t, where, legs)


def _trajectory(t: Mapping[str, Any], where: str, base: Path) -> tuple[Segment, ...]:
    """The moves of a tool path file as segments (``C = origin + scale P - Rot tool_offset``)."""
    _keys(t, _TRAJECTORY, where)
    file = _required(t, "file", where)
    if not isinstance(file, str) or not file:
        raise ProblemError(f"{where}.file", "expected a file name")
    scale = require_positive(_number(t.get("scale", 1.0), f"{where}.scale"), f"{where}.scale")
    origin = _numbers(t.get("origin", [0.0, 0.0, 0.0]), f"{where}.origin", length=3)
    offset = _numbers(t.get("tool_offset", [0.0, 0.0, 0.0]), f"{where}.tool_offset", length=3)
    euler, seq, ranges = _orientation(t, where)
    if ranges is not None and any(offset):
        # C = origin + scale P - Rot tool_offset would move with every orientation
        # of the range: no segment of C describes that.
        raise ProblemError(
            f"{where}.euler_range_deg",
            "an orientation range with a tool_offset would move the platform centre "
            "with the orientation; give euler_deg, or no tool_offset",
        )
    key = f"{where}.rapid_speed"
    rapid = (
        require_nonnegative(_number(t["rapid_speed"], key), key, "a speed cannot be negative")
        if "rapid_speed" in t
        else None
    )
    key = f"{where}.arc_tolerance"
    tol = require_positive(_number(t.get("arc_tolerance", 0.01), key), key)
    home = _numbers(t["home"], f"{where}.home", length=3) if "home" in t else None
    rotary_seq = t.get("rotary_seq", "xyz")
    if not (isinstance(rotary_seq, str) and re.fullmatch(r"[xyz]{3}|[XYZ]{3}", rotary_seq)):
        raise ProblemError(
            f"{where}.rotary_seq", 'expected three of x, y, z (or of X, Y, Z), e.g. "xyz"'
        )
    # Validate the orientation once, through a segment of this orientation.
    probe = _build(
        lambda: Segment(
            np.zeros(3),
            np.zeros(3),
            _floats(euler),
            seq,
            None if ranges is None else _floats(ranges),
        ),
        where,
        prefix="segment.",
    )
    path = base / file
    if not path.is_file():
        why = (
            "it is a directory, not a file"
            if path.is_dir()
            else "not a regular file"
            if path.exists()
            else "no such file"
        )
        raise ProblemError(f"{where}.file", f"cannot read {str(path)!r}: {why}")
    from .trajectory import read_path

    try:
        moves = read_path(
            path,
            file,
            arc_tolerance=tol,
            scale=scale,
            rotary_seq=rotary_seq,
            home=home,
            euler_seq=probe.euler_seq,
        )
    except OSError as exc:
        raise ProblemError(
            f"{where}.file", f"cannot read {str(path)!r}: {exc.strerror or exc}"
        ) from None
    except UnicodeDecodeError as exc:
        raise ProblemError(f"{where}.file", f"not UTF-8 text ({exc.reason})") from None
    except ProblemError as exc:
        if exc.key in ("", file):
            raise ProblemError(f"{where}.file", exc.message) from None
        if exc.key == "arc_tolerance":  # too many chords: the key to change
            raise ProblemError(f"{where}.arc_tolerance", exc.message) from None
        raise
    if not len(moves):
        raise ProblemError(f"{where}.file", "the file has no moves")
    # Whatever the reader: a point beyond the limit is refused naming its line.
    with np.errstate(invalid="ignore"):
        big = ~(np.abs(np.concatenate([moves.starts, moves.ends], axis=1)) <= MAX_MAGNITUDE)
    if big.any():
        line = moves.name(int(np.flatnonzero(big.any(axis=1))[0]))
        raise ProblemError(line, "a coordinate too large (magnitude above 1e100) or not finite")
    csv_file = path.suffix.lower() == ".csv"
    if (
        moves.start_quat is not None
        and moves.end_quat is not None
        and not (
            # A file whose every orientation is the identity (a 3-axis program read by a
            # 5-axis reader) is the trajectory's own orientation throughout.
            not csv_file and _identity(moves.start_quat) and _identity(moves.end_quat)
        )
    ):
        if csv_file and ("euler_deg" in t or ranges is not None):
            key = "euler_deg" if "euler_deg" in t else "euler_range_deg"
            raise ProblemError(
                f"{where}.{key}",
                f"{file} has orientation columns (roll, pitch, yaw or qx, qy, qz, qw): "
                f"give the orientation by {key} or by the columns, not both",
            )
        if ranges is not None:
            raise ProblemError(
                f"{where}.euler_range_deg",
                f"{file} turns the tool (A, B, C): an orientation range cannot turn with it",
            )
        return _turning_moves(
            moves, probe, np.asarray(origin), np.asarray(offset), scale, rapid, csv_file, where
        )
    shift = np.asarray(origin) - probe.rotation @ np.asarray(offset)
    starts = shift + scale * moves.starts
    ends = shift + scale * moves.ends
    if not (np.all(np.isfinite(starts)) and np.all(np.isfinite(ends))):
        raise ProblemError(f"{where}.scale", "a point of the path overflows")
    # G-code feeds are in file units per second; CSV speeds already in problem units.
    speeds = moves.speeds * (1.0 if path.suffix.lower() == ".csv" else scale)
    if rapid is not None:
        speeds = np.where(moves.rapid, rapid, speeds)
    try:
        return Segment.batch(starts, ends, probe, moves.names(), speeds, moves.rapid)
    except ProblemError as exc:
        raise ProblemError(f"{where}.file", f"its moves: {exc.message}") from None


def _identity(quat: NDArray[np.float64]) -> bool:
    """Whether every quaternion (scalar last) is exactly the identity."""
    q = np.asarray(quat, float)
    return bool(np.all(q[:, :3] == 0) and np.all(np.abs(q[:, 3]) == 1))


def _turning_moves(
    moves: Moves,
    probe: Segment,
    origin: NDArray[np.float64],
    offset: NDArray[np.float64],
    scale: float,
    rapid: float | None,
    csv_file: bool,
    where: str,
) -> tuple[Segment, ...]:
    """The moves of a path that carries orientations (CSV columns, G-code A B C), as segments.

    Move k (rows k-1 -> k) is checked at both ends' orientations ``Rot =
    Rot_traj Rot_file`` (the contract's "Orientation along a path"): one
    segment from ``C(P_{k-1})`` to ``C(P_k)`` at ``Rot_{k-1}`` (``orientation
    = "from"``), one at ``Rot_k`` (``"to"``), each end's centre ``C = origin
    + scale P - Rot tool_offset`` with that segment's ``Rot``; a move that
    does not turn is one segment.  With a duration ``dt`` both carry the
    move's twist ``v = (C_k - C_{k-1}) / dt`` (the centres at their own
    rows' orientations), ``omega = rotvec(Rot_k Rot_{k-1}^-1) / dt``.  Every
    rotation is built in one vectorised SciPy call; the segments' Euler angles
    are the rotations' in the trajectory's ``euler_seq`` (what the certified
    engine reads).
    """
    import warnings

    from scipy.spatial.transform import Rotation

    from .trajectory import quat_mul

    assert moves.start_quat is not None and moves.end_quat is not None
    n = len(moves)
    seq = probe.euler_seq
    # Rot = Rot_traj Rot_file; quaternion products in numpy (SciPy's cost 3 us a row).
    q0, q1 = np.asarray(moves.start_quat, float), np.asarray(moves.end_quat, float)
    if np.any(probe.euler_deg):
        traj = np.asarray(Rotation.from_matrix(probe.rotation).as_quat(), float)
        q0, q1 = quat_mul(traj, q0), quat_mul(traj, q1)
    rot0, rot1 = Rotation.from_quat(q0), Rotation.from_quat(q1)
    p0 = origin + scale * moves.starts
    p1 = origin + scale * moves.ends
    off0, off1 = rot0.apply(offset), rot1.apply(offset)
    c_prev, c_next = p0 - off0, p1 - off1  # the centres at the rows' own orientations
    if not (np.all(np.isfinite(c_prev)) and np.all(np.isfinite(c_next))):
        raise ProblemError(f"{where}.scale", "a point of the path overflows")
    # The rotation vector of Rot_k Rot_{k-1}^-1 (world frame, radians).
    relative = np.asarray(Rotation.from_quat(quat_mul(q1, q0 * [-1, -1, -1, 1])).as_rotvec())
    # Rows of one orientation give the same quaternion (up to sign): no turn, even
    # where the product's rounding leaves a rotation vector of 1e-18.
    same = np.all(q0 == q1, axis=1) | np.all(q0 == -q1, axis=1)
    relative[same] = 0.0
    turns = np.linalg.norm(relative, axis=1) > 0
    # Durations: the reader's, else the length over the speed (G-code feeds are in
    # file units per second, CSV speeds in problem units per second).
    speeds = moves.speeds * (1.0 if csv_file else scale)
    length = np.linalg.norm(p1 - p0, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        derived = np.where((length > 0) & (speeds > 0), length / speeds, np.nan)
        dt = derived if moves.durations is None else np.asarray(moves.durations, float)
        if rapid is not None:
            speeds = np.where(moves.rapid, rapid, speeds)
            fast = np.where((length > 0) & (rapid > 0), length / rapid, np.nan)
            dt = np.where(moves.rapid, fast, dt)
        timed = np.isfinite(dt) & (dt > 0)
        v = np.where(timed[:, None], (c_next - c_prev) / np.where(timed, dt, 1.0)[:, None], 0.0)
        omega = np.where(timed[:, None], relative / np.where(timed, dt, 1.0)[:, None], 0.0)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(omega))):
        raise ProblemError(f"{where}.file", "a move's twist overflows (a duration too short)")
    # Each move's segment speed: |v| with a duration; else the file's speed where
    # the move does not turn (a translation needs no duration), else none.
    seg_speed = np.where(timed, np.linalg.norm(v, axis=1), np.where(turns, np.nan, speeds))
    twist = timed & turns
    nan3 = np.full((n, 3), np.nan)
    vel = np.where(twist[:, None], v, nan3)
    omg = np.where(twist[:, None], np.degrees(omega), nan3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: the angles still fit
        euler0 = rot0.as_euler(seq, degrees=True)
        euler1 = rot1.as_euler(seq, degrees=True)
    # Rows: move k's "from" segment, then (if it turns) its "to" segment.
    second = np.flatnonzero(turns)
    order = np.argsort(np.concatenate([np.arange(n), second]), kind="stable")
    starts = np.concatenate([p0 - off0, p0[second] - off1[second]])[order]
    ends = np.concatenate([p1 - off0, p1[second] - off1[second]])[order]
    euler = np.concatenate([euler0, euler1[second]])[order]
    names_all = moves.names()
    names = [names_all[i] for i in np.concatenate([np.arange(n), second])[order].tolist()]
    take = np.concatenate([np.arange(n), second])[order]
    orient: list[str | None] = [None if not t else "from" for t in turns.tolist()] + ["to"] * len(
        second
    )
    orientations = [orient[i] for i in order.tolist()]
    try:
        return Segment.batch(
            starts,
            ends,
            probe,
            names,
            seg_speed[take],
            moves.rapid[take],
            euler_deg=euler,
            rotations=np.concatenate([rot0.as_matrix(), rot1.as_matrix()[second]])[order],
            velocities=vel[take],
            omegas=omg[take],
            orientations=orientations,
        )
    except ProblemError as exc:
        raise ProblemError(f"{where}.file", f"its moves: {exc.message}") from None
