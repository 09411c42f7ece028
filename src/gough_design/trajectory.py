"""Read a tool path file (G-code or CSV) into straight moves.

The contract (``docs/format.md``, "[[trajectory]]") fixes the subset read:

* G-code (``.ngc .nc .gcode .tap``): read as LinuxCNC's interpreter reads
  it, as far as it moves the tool, by :mod:`gough_design.gcode` (its
  docstring lists the words, and why no G-code library is used).
* CSV: a header with ``x``, ``y``, ``z`` and optionally ``speed`` (problem
  units per second) or ``t`` (seconds), and optionally the orientation:
  ``roll``, ``pitch``, ``yaw`` (degrees, the trajectory's ``euler_seq``) or
  ``qx``, ``qy``, ``qz``, ``qw`` (a quaternion, scalar last); consecutive
  rows make one move.

Moves come back as arrays (:class:`Moves`), not one object per move.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ._types import Array
from .errors import ProblemError
from .moves import Moves
from .values import MAX_MAGNITUDE

__all__ = [
    "GCODE_SUFFIXES",
    "Moves",
    "euler_quat",
    "quat_mul",
    "read_csv",
    "read_gcode",
    "read_path",
]


GCODE_SUFFIXES = (".ngc", ".nc", ".gcode", ".tap")


_BOM = "\ufeff"  # a UTF-8 byte-order mark (Excel's "CSV UTF-8"), ignored


def read_path(
    path: str | Path,
    label: str,
    *,
    arc_tolerance: float = 0.01,
    scale: float = 1.0,
    rotary_seq: str = "xyz",
    home: Sequence[float] | None = None,
    euler_seq: str = "xyz",
) -> Moves:
    """Read a G-code or CSV file by its suffix.

    Parameters
    ----------
    path : str or Path
        The file to read.
    label : str
        Its name in messages and move names (``label:LINE``).
    arc_tolerance : float
        G-code: largest sagitta of an arc's chords, in file units.
    scale : float
        CSV with a ``t`` column: file lengths to problem units, for the
        speed (distance / time step) in problem units per second.
    rotary_seq, home : str, sequence of 3 floats
        G-code: the axes of A B C, and the G28/G30 position (see
        :func:`gough_design.gcode.read_gcode`).
    euler_seq : str
        CSV ``roll pitch yaw`` columns: their SciPy Euler sequence.

    Raises
    ------
    ProblemError
        Keyed ``label:LINE`` for bad content; ``label`` for a wrong suffix.
    """
    suffix = Path(path).suffix.lower()
    if suffix in GCODE_SUFFIXES:
        from .gcode import decode

        return read_gcode(
            decode(Path(path).read_bytes()),
            label,
            arc_tolerance=arc_tolerance,
            rotary_seq=rotary_seq,
            home=home,
        )
    if suffix == ".csv":
        return read_csv(
            Path(path).read_text(encoding="utf-8"), label, scale=scale, euler_seq=euler_seq
        )
    known = ", ".join((*GCODE_SUFFIXES, ".csv"))
    raise ProblemError(label, f"unknown file type {suffix!r}; expected one of {known}")


# --- G-code -------------------------------------------------------------------


def read_gcode(
    text: str,
    label: str,
    *,
    arc_tolerance: float = 0.01,
    rotary_seq: str = "xyz",
    home: Sequence[float] | None = None,
) -> Moves:
    """Interpret a G-code program as LinuxCNC does: :func:`gough_design.gcode.read_gcode`.

    Examples
    --------
    >>> m = read_gcode("G21 G90\\nG1 X10 F600\\nG0 Z5", "p.ngc")
    >>> m.ends.tolist(), m.speeds.tolist(), m.names()
    ([[10.0, 0.0, 0.0], [10.0, 0.0, 5.0]], [10.0, nan], ['p.ngc:2', 'p.ngc:3'])
    """
    from .gcode import read_gcode as read

    return read(text, label, arc_tolerance=arc_tolerance, rotary_seq=rotary_seq, home=home)


def _bad(label: str, line: int, message: str) -> ProblemError:
    return ProblemError(f"{label}:{line}", message)


# --- CSV ----------------------------------------------------------------------


_EULER = ("roll", "pitch", "yaw")
_QUATERNION = ("qx", "qy", "qz", "qw")
_COLUMNS = ("x", "y", "z", "speed", "t", *_EULER, *_QUATERNION)
_HOLDS = "x, y, z and optionally speed or t, and roll, pitch, yaw or qx, qy, qz, qw"
#: A quaternion column's norm below this is no orientation (bad input).
QUATERNION_FLOOR = 1e-9
_SEPARATORS = re.compile(r"[;\t| ]")


def _number_or_none(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def _header(cells: list[str], label: str, line: int) -> list[str]:
    """The header's column names (lower case), or a :class:`ProblemError` naming ``line``."""
    first = cells[0]
    must = f"the first line must be the header ({_HOLDS}, separated by commas)"
    if first.startswith("#"):
        shown = ",".join(cells)
        raise _bad(
            label, line, f"{shown[:40]!r} is not a header: comment lines are not read; {must}"
        )
    if len(cells) == 1 and _SEPARATORS.search(first):
        raise _bad(
            label,
            line,
            f"a header of one column {first[:40]!r}: columns are separated by commas ({_HOLDS})",
        )
    if all(_number_or_none(c) is not None for c in cells if c):
        raise _bad(label, line, f"no header: this line is numbers; {must}")
    header = [c.lower() for c in cells]
    for col in header:
        if col not in _COLUMNS:
            raise _bad(label, line, f"unknown column {col!r}; a header holds {_HOLDS}")
    if len(set(header)) != len(header):
        raise _bad(label, line, "a column appears twice")
    for col in ("x", "y", "z"):
        if col not in header:
            raise _bad(label, line, f"missing column {col!r}; a header holds {_HOLDS}")
    if "speed" in header and "t" in header:
        raise _bad(label, line, "give a speed or a t column, not both")
    for group, other in ((_EULER, _QUATERNION), (_QUATERNION, _EULER)):
        given = [c for c in group if c in header]
        if given and len(given) < len(group):
            missing = next(c for c in group if c not in header)
            raise _bad(
                label,
                line,
                f"column {given[0]!r} without {missing!r}: an orientation needs {', '.join(group)}",
            )
        if given and any(c in header for c in other):
            raise _bad(
                label,
                line,
                f"give the orientation as {', '.join(_EULER)} or as {', '.join(_QUATERNION)}, "
                "not both",
            )
    return header


def read_csv(text: str, label: str, *, scale: float = 1.0, euler_seq: str = "xyz") -> Moves:
    """Rows of ``x, y, z`` (and ``speed`` or ``t``, and an orientation); rows pair into moves.

    The first line that is not blank is the header; it is checked before
    any row.  A move takes the speed of the row it ends on (the first row's
    speed is read but belongs to no move) and is named after that row's
    line.  Speeds are in problem units per second: ``scale`` does not apply
    to them.  With ``t``, the speed is the distance (times ``scale``) over
    the time step, which must be > 0.  A leading UTF-8 byte-order mark is
    ignored.

    With ``roll pitch yaw`` (degrees, ``euler_seq``) or ``qx qy qz qw``
    (normalised; bad input below a norm of :data:`QUATERNION_FLOOR`), each
    move has its two rows' orientations (``start_quat``, ``end_quat``,
    scalar last).  Every move has a duration: the time step, or ``scale``
    times its length over its speed; NaN without either, or for a move of
    zero length with only a speed.  Moves of zero length are dropped unless
    they turn.

    Examples
    --------
    >>> m = read_csv("x,y,z,t\\n0,0,0,0\\n3,4,0,2\\n", "p.csv")
    >>> m.speeds.tolist(), m.names(), m.durations.tolist()
    ([2.5], ['p.csv:3'], [2.0])
    >>> m = read_csv("t,x,y,z,roll,pitch,yaw\\n0,0,0,0,0,0,0\\n1,0,0,0,0,0,90\\n", "c.csv")
    >>> [round(float(v), 6) for v in m.end_quat[0]]
    [0.0, 0.0, 0.707107, 0.707107]
    """
    lines = text.removeprefix(_BOM).splitlines()
    fast = _table_fast(lines, label)
    header, table, line = fast if fast is not None else _table(lines, label)
    pts = table[:, [header.index(c) for c in ("x", "y", "z")]]
    starts, ends = pts[:-1], pts[1:]
    length = np.linalg.norm(ends - starts, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        if "speed" in header:
            speed = table[1:, header.index("speed")]
            if np.any(speed < 0):
                k = int(np.argmax(speed < 0))
                raise _bad(label, int(line[k + 1]), "negative speed")
            dt = abs(scale) * length / speed
            dt[(length == 0) | (speed == 0)] = np.nan  # no duration: a turn in place, or at rest
        elif "t" in header:
            dt = np.diff(table[:, header.index("t")])
            if np.any(dt <= 0):
                k = int(np.argmax(dt <= 0))
                raise _bad(label, int(line[k + 1]), "t must increase from row to row")
            speed = abs(scale) * length / dt
        else:
            speed = np.full(len(starts), np.nan)
            dt = np.full(len(starts), np.nan)
    quat = _orientations(table, header, line, label, euler_seq)
    if quat is None:
        keep = length > 0
    else:
        # A move that only turns is kept: the platform turns in place.
        keep = (length > 0) | np.any(quat[1:] != quat[:-1], axis=1)
    return Moves(
        np.ascontiguousarray(starts[keep]),
        np.ascontiguousarray(ends[keep]),
        np.ascontiguousarray(speed[keep]),
        line[1:][keep],
        np.zeros(int(keep.sum()), bool),
        label,
        None if quat is None else np.ascontiguousarray(quat[:-1][keep]),
        None if quat is None else np.ascontiguousarray(quat[1:][keep]),
        np.ascontiguousarray(dt[keep]),
    )


def _table(lines: list[str], label: str) -> tuple[list[str], Array, NDArray[np.int64]]:
    """The header, the rows as a table and each row's line: read row by row, naming errors."""
    rows = csv.reader(lines)
    header: list[str] | None = None
    data: list[list[float]] = []
    numbers: list[int] = []
    for number, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if not any(cells):
            continue
        if header is None:
            header = _header(cells, label, number)
            continue
        if cells[0].startswith("#"):
            raise _bad(
                label, number, "comment lines are not read: every row after the header is numbers"
            )
        if len(cells) != len(header):
            n = len(cells)
            raise _bad(
                label,
                number,
                f"{n} value{'s' * (n != 1)} for {len(header)} columns ({', '.join(header)})",
            )
        values = []
        for col, cell in zip(header, cells, strict=True):
            v = _number_or_none(cell)
            if v is None:
                raise _bad(label, number, f"column {col}: {cell[:40]!r} is not a number")
            if not math.isfinite(v):
                raise _bad(label, number, f"column {col}: NaN or infinite number ({cell[:40]!r})")
            if abs(v) > MAX_MAGNITUDE:  # before the arithmetic would overflow
                raise _bad(label, number, f"column {col}: number too large (magnitude above 1e100)")
            values.append(v)
        data.append(values)
        numbers.append(number)
    if header is None:
        raise ProblemError(label, "empty CSV file")
    if len(data) < 2:
        raise ProblemError(label, "a CSV path needs at least two rows")
    return header, np.asarray(data, dtype=float), np.asarray(numbers, dtype=np.int64)


def _table_fast(lines: list[str], label: str) -> tuple[list[str], Array, NDArray[np.int64]] | None:
    """:func:`_table` in one numpy conversion, or None where the careful reading is needed.

    A plain file (no blank or quoted line after the header, as many commas on
    every row, every cell a finite number) is converted at once; anything
    else goes through :func:`_table`, which names the line and the column.
    """
    first = next((k for k, raw in enumerate(lines) if raw.strip(" \t,")), None)
    if first is None or '"' in lines[first]:
        return None
    rows = lines[first + 1 :]
    if len(rows) < 2:
        return None
    header = _header([c.strip() for c in lines[first].split(",")], label, first + 1)
    commas = len(header) - 1
    if any(raw.count(",") != commas or '"' in raw for raw in rows):
        return None
    try:
        table = np.array(",".join(rows).split(","), dtype=float).reshape(len(rows), len(header))
    except ValueError:
        return None
    if not np.all(np.abs(table) <= MAX_MAGNITUDE):  # NaN, infinite or too large: named there
        return None
    return header, table, np.arange(first + 2, first + 2 + len(rows), dtype=np.int64)


def quat_mul(p: Array, q: Array) -> Array:
    """The Hamilton products ``p q`` of unit quaternions, scalar last, row by row.

    ``p q`` is the rotation ``q`` followed by ``p`` (SciPy's ``P * Q``); a
    numpy expression because SciPy's product costs about 3 us a row.
    """
    px, py, pz, pw = np.moveaxis(np.asarray(p, float), -1, 0)
    qx, qy, qz, qw = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=-1,
    )


def euler_quat(seq: str, angles_deg: Array) -> Array:
    """``Rotation.from_euler(seq, angles, degrees=True).as_quat()`` (n, 4), without SciPy.

    Lower case (extrinsic): ``R = R3 R2 R1``; upper case (intrinsic): ``R = R1 R2 R3``,
    each an elementary rotation about its axis.  Tested against SciPy for
    every sequence (``tests/test_sixdof.py``).
    """
    half = np.radians(np.asarray(angles_deg, float)) / 2
    out: Array | None = None
    for k, letter in enumerate(seq):
        q = np.zeros((len(half), 4))
        q[:, "xyz".index(letter.lower())] = np.sin(half[:, k])
        q[:, 3] = np.cos(half[:, k])
        if out is None:
            out = q
        else:
            out = quat_mul(q, out) if seq.islower() else quat_mul(out, q)
    assert out is not None
    return out


def _orientations(
    table: Array, header: list[str], line: NDArray[np.int64], label: str, euler_seq: str
) -> Array | None:
    """Each row's orientation as a unit quaternion (scalar last), or None without the columns."""
    if "roll" in header:
        angles = table[:, [header.index(c) for c in _EULER]]
        return euler_quat(euler_seq, angles)
    if "qx" in header:
        q = table[:, [header.index(c) for c in _QUATERNION]]
        norm = np.linalg.norm(q, axis=1)
        small = ~(norm >= QUATERNION_FLOOR)  # NaN too (an overflowing norm is not small)
        if small.any():
            k = int(np.argmax(small))
            raise _bad(
                label,
                int(line[k]),
                f"columns qx, qy, qz, qw: a quaternion of norm {norm[k]:.3g} "
                f"(below {QUATERNION_FLOOR:g}) is no orientation",
            )
        with np.errstate(over="ignore", invalid="ignore"):
            if not np.all(np.isfinite(norm)):
                k = int(np.argmax(~np.isfinite(norm)))
                raise _bad(label, int(line[k]), "columns qx, qy, qz, qw: number too large")
        return np.asarray(q / norm[:, None], float)
    return None
