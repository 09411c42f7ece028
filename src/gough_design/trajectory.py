"""Read a tool path file (G-code or CSV) into straight moves.

The contract (``docs/format.md``, "[[trajectory]]") fixes the subset read:

* G-code (``.ngc .nc .gcode .tap``): read as LinuxCNC's interpreter reads
  it, as far as it moves the tool, by :mod:`gough_design.gcode` (its
  docstring lists the words, and why no G-code library is used).
* CSV: a header with ``x``, ``y``, ``z`` and optionally ``speed`` (problem
  units per second) or ``t`` (seconds); consecutive rows make one move.

Moves come back as arrays (:class:`Moves`), not one object per move.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError

__all__ = ["GCODE_SUFFIXES", "Moves", "read_csv", "read_gcode", "read_path"]

Array = NDArray[np.float64]

GCODE_SUFFIXES = (".ngc", ".nc", ".gcode", ".tap")

INCH = 25.4

_BOM = "\ufeff"  # a UTF-8 byte-order mark (Excel's "CSV UTF-8"), ignored


@dataclass(frozen=True, eq=False)
class Moves:
    """Straight moves of a tool path, in file units (G-code: millimetres).

    Attributes
    ----------
    starts, ends : (n, 3) arrays
        The point the file moves, at the start and end of each move.
    speeds : (n,) array
        G-code: the feed in file units per second (F / 60, inch feeds
        converted); G0 moves have NaN (no speed).  CSV: problem units per
        second (the ``speed`` column, or the distance over the time step,
        already in problem units), NaN without either column.
    lines : (n,) int array
        The line of the file each move comes from (counted from 1).
    rapid : (n,) bool array
        Whether the move is a G0 (always False for CSV).
    label : str
        The file's name as the user wrote it: move k is named ``f"{label}:{lines[k]}"``.
    start_quat, end_quat : (n, 4) arrays or None
        The tool's orientation in the file's frame at each end of each move,
        as unit quaternions in SciPy's scalar-last order (CSV ``roll pitch
        yaw`` or ``qx qy qz qw`` columns, G-code A B C words); None when the
        file carries no orientation (every move at the trajectory's own).
    durations : (n,) array or None
        Each move's duration in seconds (NaN where the file gives none);
        None when the reader does not give durations.  With orientations,
        the move's twist is ``v = (C_k - C_{k-1}) / dt`` and ``omega =
        rotvec(Rot_k Rot_{k-1}^-1) / dt``.
    """

    starts: Array
    ends: Array
    speeds: Array
    lines: NDArray[np.int64]
    rapid: NDArray[np.bool_]
    label: str
    start_quat: Array | None = None
    end_quat: Array | None = None
    durations: Array | None = None

    def __len__(self) -> int:
        return int(len(self.lines))

    def name(self, k: int) -> str:
        """The name ``FILE:LINE`` of move ``k``."""
        return f"{self.label}:{int(self.lines[k])}"

    def names(self) -> list[str]:
        """Every move's name, ``FILE:LINE``."""
        return [f"{self.label}:{n}" for n in self.lines.tolist()]


def read_path(
    path: str | Path,
    label: str,
    *,
    arc_tolerance: float = 0.01,
    scale: float = 1.0,
    rotary_seq: str = "xyz",
    home: Sequence[float] | None = None,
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
        return read_csv(Path(path).read_text(encoding="utf-8"), label, scale=scale)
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


_COLUMNS = ("x", "y", "z", "speed", "t")
_HOLDS = "x, y, z and optionally speed or t"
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
    return header


def read_csv(text: str, label: str, *, scale: float = 1.0) -> Moves:
    """Rows of ``x, y, z`` (and ``speed`` or ``t``); consecutive rows make one move.

    The first line that is not blank is the header; it is checked before
    any row.  A move takes the speed of the row it ends on (the first row's
    speed is read but belongs to no move) and is named after that row's
    line.  Speeds are in problem units per second: ``scale`` does not apply
    to them.  With ``t``, the speed is the distance (times ``scale``) over
    the time step, which must be > 0.  Moves of zero length are dropped.  A
    leading UTF-8 byte-order mark is ignored.

    Examples
    --------
    >>> m = read_csv("x,y,z,t\\n0,0,0,0\\n3,4,0,2\\n", "p.csv")
    >>> m.speeds.tolist(), m.names()
    ([2.5], ['p.csv:3'])
    """
    rows = csv.reader(text.removeprefix(_BOM).splitlines())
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
            values.append(v)
        data.append(values)
        numbers.append(number)
    if header is None:
        raise ProblemError(label, "empty CSV file")
    if len(data) < 2:
        raise ProblemError(label, "a CSV path needs at least two rows")
    table = np.asarray(data, dtype=float)
    line = np.asarray(numbers, dtype=np.int64)
    pts = table[:, [header.index(c) for c in ("x", "y", "z")]]
    starts, ends = pts[:-1], pts[1:]
    length = np.linalg.norm(ends - starts, axis=1)
    if "speed" in header:
        speed = table[1:, header.index("speed")]
        if np.any(speed < 0):
            k = int(np.argmax(speed < 0))
            raise _bad(label, int(line[k + 1]), "negative speed")
    elif "t" in header:
        dt = np.diff(table[:, header.index("t")])
        if np.any(dt <= 0):
            k = int(np.argmax(dt <= 0))
            raise _bad(label, int(line[k + 1]), "t must increase from row to row")
        speed = abs(scale) * length / dt
    else:
        speed = np.full(len(starts), np.nan)
    keep = length > 0
    return Moves(
        np.ascontiguousarray(starts[keep]),
        np.ascontiguousarray(ends[keep]),
        np.ascontiguousarray(speed[keep]),
        line[1:][keep],
        np.zeros(int(keep.sum()), bool),
        label,
    )
