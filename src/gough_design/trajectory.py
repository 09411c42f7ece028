"""Read a tool path file (G-code or CSV) into straight moves.

The contract (``docs/format.md``, "[[trajectory]]") fixes the subset read:

* G-code (``.ngc .nc .gcode .tap``): G0, G1, G2/G3 in the XY plane (I J or
  R forms), G17, G20 (inch: lengths times 25.4 first), G21, G90, G91, F in
  file units per minute; comments ``( )`` and ``;``; N, S, T, M words,
  G54 to G59, a program number (``O1000``) and dwells (``G4 P...``)
  ignored.  An arc becomes the fewest equal-angle chords whose sagitta is
  at most ``arc_tolerance`` (file units).  Anything else that moves is a
  :class:`~gough_design.errors.ProblemError` naming ``FILE:LINE``.
* CSV: a header with ``x``, ``y``, ``z`` and optionally ``speed`` (problem
  units per second) or ``t`` (seconds); consecutive rows make one move.

No G-code library is used: the maintained ones either only tokenise
(gcodeparser: no modal state, no arcs) or interpret a wider dialect through
one Python object per word (pygcode, last released 2018), far too slow for
10^5 moves; nc-gcode-interpreter reads the Sinumerik dialect.  The subset is
small, so a regular-expression tokeniser and a modal loop read it here.

Moves come back as arrays (:class:`Moves`), not one object per move.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError
from .values import MAX_MAGNITUDE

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
    path: str | Path, label: str, *, arc_tolerance: float = 0.01, scale: float = 1.0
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

    Raises
    ------
    ProblemError
        Keyed ``label:LINE`` for bad content; ``label`` for a wrong suffix.
    """
    suffix = Path(path).suffix.lower()
    if suffix in GCODE_SUFFIXES:
        return read_gcode(
            Path(path).read_text(encoding="utf-8"), label, arc_tolerance=arc_tolerance
        )
    if suffix == ".csv":
        return read_csv(Path(path).read_text(encoding="utf-8"), label, scale=scale)
    known = ", ".join((*GCODE_SUFFIXES, ".csv"))
    raise ProblemError(label, f"unknown file type {suffix!r}; expected one of {known}")


# --- G-code -------------------------------------------------------------------

_WORD = re.compile(r"([A-Z])([-+]?(?:\d+\.?\d*|\.\d+))")
_ANY = re.compile(r"[A-Z][-+]?(?:\d+\.?\d*|\.\d+)")
# G codes that neither move nor change how the subset reads a move.
_QUIET_G = {54.0, 55.0, 56.0, 57.0, 58.0, 59.0, 17.0, 40.0, 49.0, 80.0, 94.0, 61.0, 64.0}
_WHY = {
    41.0: "cutter radius compensation (G41) is not supported",
    42.0: "cutter radius compensation (G42) is not supported",
    93.0: "inverse time feed (G93) is not supported",
    95.0: "feed per revolution (G95) is not supported",
    43.0: "tool length offset (G43) is not supported",
    92.0: "coordinate offsets (G92) are not supported",
    28.0: "G28 (go home) is not supported",
    30.0: "G30 (go home) is not supported",
    53.0: "machine coordinates (G53) are not supported",
    18.0: "only the XY plane (G17) is supported",
    19.0: "only the XY plane (G17) is supported",
    90.1: "absolute arc centres (G90.1) are not supported",
}


def _strip_comments(raw: str) -> str | None:
    """The line without its ``( )`` and ``;`` comments, read left to right; None if unbalanced."""
    out = []
    i = 0
    while i < len(raw):
        ch = raw[i]
        if ch == ";":
            break
        if ch == "(":
            close = raw.find(")", i + 1)
            if close < 0 or "(" in raw[i + 1 : close]:
                return None
            out.append(" ")
            i = close + 1
            continue
        if ch == ")":
            return None
        out.append(ch)
        i += 1
    return "".join(out)


def _bad(label: str, line: int, message: str) -> ProblemError:
    return ProblemError(f"{label}:{line}", message)


def read_gcode(text: str, label: str, *, arc_tolerance: float = 0.01) -> Moves:
    """Interpret the contract's G-code subset.

    The tool starts at the file's zero, in G21 (millimetres), G90, G17 and no
    motion mode; rotary words A, B, C may only repeat their value (0 at the
    start).  Moves of zero length are dropped.  Lengths and feeds under G20
    are converted to millimetres; ``arc_tolerance`` is in those units.  A
    G2/G3 that changes Z is a helix: Z varies linearly along its chords.

    Examples
    --------
    >>> m = read_gcode("G21 G90\\nG1 X10 F600\\nG0 Z5", "p.ngc")
    >>> m.ends.tolist(), m.speeds.tolist(), m.names()
    ([[10.0, 0.0, 0.0], [10.0, 0.0, 5.0]], [10.0, nan], ['p.ngc:2', 'p.ngc:3'])
    """
    if not (math.isfinite(arc_tolerance) and arc_tolerance > 0):
        raise ProblemError("arc_tolerance", "must be a finite number > 0")
    pos = [0.0, 0.0, 0.0]
    rot = {"A": 0.0, "B": 0.0, "C": 0.0}
    motion: int | None = None
    absolute = True
    unit = 1.0
    feed: float | None = None  # file units (mm) per minute
    xs: list[float] = []  # flat start, end triples
    speeds: list[float] = []
    lines: list[int] = []
    rapid: list[bool] = []
    chords = 0  # of arcs, bounded by MAX_CHORDS
    nan = math.nan
    for number, raw in enumerate(text.removeprefix(_BOM).splitlines(), start=1):
        body = _strip_comments(raw) if "(" in raw or ")" in raw else raw.split(";", 1)[0]
        if body is None:
            raise _bad(label, number, "unbalanced or nested parenthesis comment")
        body = body.upper().replace(" ", "").replace("\t", "")
        if not body or body == "%":
            continue
        words = _WORD.findall(body)
        if len("".join(_ANY.findall(body))) != len(body):
            rest = _ANY.sub("", body)
            raise _bad(label, number, f"cannot read {rest[:20]!r} (expected letter-number words)")
        axes: dict[str, float] = {}
        arc: dict[str, float] = {}
        new_motion: int | None = None
        new_feed: float | None = None
        new_unit = unit
        new_absolute = absolute
        dwell = False
        for letter, value in words:
            v = float(value)
            if letter == "G":
                if v == 4.0:
                    dwell = True  # a pause: the tool does not move
                elif v in (0.0, 1.0, 2.0, 3.0):
                    if new_motion is not None:
                        raise _bad(label, number, "two motion modes on one line")
                    new_motion = int(v)
                elif v == 20.0:
                    new_unit = INCH
                elif v == 21.0:
                    new_unit = 1.0
                elif v == 90.0:
                    new_absolute = True
                elif v == 91.0:
                    new_absolute = False
                elif v in _QUIET_G or v == 91.1:
                    pass
                elif v in _WHY:
                    raise _bad(label, number, _WHY[v])
                elif 73.0 <= v <= 89.0:
                    raise _bad(label, number, f"canned cycles (G{value}) are not supported")
                else:
                    raise _bad(label, number, f"G{value} is not supported")
            elif letter in "XYZ":
                if letter in axes:
                    raise _bad(label, number, f"{letter} twice on one line")
                axes[letter] = v
            elif letter in "IJR":
                arc[letter] = v
            elif letter == "F":
                if v < 0:
                    raise _bad(label, number, "negative feed")
                new_feed = v
            elif letter in "ABC":
                if v != rot[letter]:
                    raise _bad(label, number, f"rotary axis {letter} moves; not supported")
            elif letter in "NSTM":
                pass
            elif letter == "O" and words[0] == (letter, value) and value.isdigit():
                pass  # a program number (O1000) at the start of its line
            elif letter == "P" and any(g == "G" and float(x) == 4.0 for g, x in words):
                pass  # the dwell time of G4
            elif letter == "K":
                raise _bad(label, number, "K (arc centre in Z) is not supported in the XY plane")
            else:
                raise _bad(label, number, f"word {letter}{value} is not supported")
        if dwell and (axes or arc or new_motion is not None):
            raise _bad(label, number, "G4 (dwell) shares its line with a move or axis words")
        unit, absolute = new_unit, new_absolute
        if new_feed is not None:
            feed = new_feed * unit
        if new_motion is not None:
            motion = new_motion
        if arc and not (axes and motion in (2, 3)):
            raise _bad(label, number, "I, J or R without a G2/G3 move")
        if not axes:
            continue
        if motion is None:
            raise _bad(label, number, "axis words without a motion mode (G0, G1, G2, G3)")
        end = list(pos)
        for k, letter in enumerate("XYZ"):
            if letter in axes:
                end[k] = axes[letter] * unit + (0.0 if absolute else pos[k])
        if motion == 0:
            speed = nan
        else:
            if feed is None:
                raise _bad(label, number, f"G{motion} without a feed (F)")
            speed = feed / 60.0
        if motion in (0, 1):
            if end != pos:
                xs += pos
                xs += end
                speeds.append(speed)
                lines.append(number)
                rapid.append(motion == 0)
        else:
            room = MAX_CHORDS - chords
            pts = _arc(pos, end, arc, unit, motion == 2, arc_tolerance, label, number, room)
            n = len(pts) - 1
            chords += n
            both = np.empty((n, 6))
            both[:, :3], both[:, 3:] = pts[:-1], pts[1:]
            xs += both.ravel().tolist()
            speeds += [speed] * n
            lines += [number] * n
            rapid += [False] * n
        pos = end
    if not lines:
        return Moves(
            np.zeros((0, 3)),
            np.zeros((0, 3)),
            np.zeros(0),
            np.zeros(0, np.int64),
            np.zeros(0, bool),
            label,
        )
    flat = np.asarray(xs, dtype=float).reshape(-1, 6)
    return Moves(
        np.ascontiguousarray(flat[:, :3]),
        np.ascontiguousarray(flat[:, 3:]),
        np.asarray(speeds, dtype=float),
        np.asarray(lines, dtype=np.int64),
        np.asarray(rapid, dtype=bool),
        label,
    )


def _arc(
    start: list[float],
    end: list[float],
    words: dict[str, float],
    unit: float,
    clockwise: bool,
    tol: float,
    label: str,
    line: int,
    room: int,
) -> Array:
    """The chord points (n + 1, 3) of an XY arc, start and end included."""
    sx, sy, sz = start
    ex, ey, ez = end
    if "R" in words:
        if "I" in words or "J" in words:
            raise _bad(label, line, "give I/J or R, not both")
        R = words["R"] * unit
        dx, dy = ex - sx, ey - sy
        d = math.hypot(dx, dy)
        if d == 0:
            raise _bad(label, line, "an R-form arc cannot be a full circle (end = start)")
        if R == 0:
            raise _bad(label, line, "R = 0")
        half = d / 2
        if half > abs(R) * (1 + 1e-9) + 1e-9:
            raise _bad(label, line, f"R = {R:g} is smaller than half the chord ({half:g})")
        h = math.sqrt(max(R * R - half * half, 0.0))
        # Positive R: the shorter arc; its centre lies left of the travel
        # direction for G3 (counter-clockwise), right for G2.
        side = (1.0 if not clockwise else -1.0) * (1.0 if R > 0 else -1.0)
        cx = (sx + ex) / 2 - side * h * dy / d
        cy = (sy + ey) / 2 + side * h * dx / d
    else:
        if "I" not in words and "J" not in words:
            raise _bad(label, line, "G2/G3 needs I/J or R")
        cx = sx + words.get("I", 0.0) * unit
        cy = sy + words.get("J", 0.0) * unit
    r = math.hypot(sx - cx, sy - cy)
    r_end = math.hypot(ex - cx, ey - cy)
    if r == 0:
        raise _bad(label, line, "arc of zero radius")
    if abs(r_end - r) > 0.002 and abs(r_end - r) > 0.001 * r:
        raise _bad(
            label, line, f"arc end is not on the circle (radius {r:g} at start, {r_end:g} at end)"
        )
    a0 = math.atan2(sy - cy, sx - cx)
    a1 = math.atan2(ey - cy, ex - cx)
    full = sx == ex and sy == ey
    if clockwise:
        sweep = -((a0 - a1) % (2 * math.pi))
        if full or sweep == 0.0:
            sweep = -2 * math.pi
    else:
        sweep = (a1 - a0) % (2 * math.pi)
        if full or sweep == 0.0:
            sweep = 2 * math.pi
    n = _chords(r, abs(sweep), tol, room, f"{label}:{line}")
    if full:
        n = max(n, 2)
    t = np.arange(n + 1) / n
    ang = a0 + sweep * t
    pts = np.empty((n + 1, 3))
    pts[:, 0] = cx + r * np.cos(ang)
    pts[:, 1] = cy + r * np.sin(ang)
    pts[:, 2] = sz + (ez - sz) * t
    pts[0] = start
    pts[-1] = end
    return pts


#: The most chords the arcs of one G-code file are cut into, in all.  Each becomes a
#: segment, and a segment costs about 3 KB through the region engine (bench_paths:
#: 420 MiB at 10^5), so this is some 3 GB: an ``arc_tolerance`` far below the
#: machine's precision (1e-12 on a 1000 mm circle: 7e7 chords) is refused first.
MAX_CHORDS = 10**6


def _chords(r: float, sweep: float, tol: float, room: int = MAX_CHORDS, where: str = "") -> int:
    """The fewest equal-angle chords of an arc whose sagitta is at most ``tol``.

    Refused (before any point is made) when that is more than ``room``, the
    chords left of :data:`MAX_CHORDS` for the file; ``where`` names the line.
    """

    def sagitta(n: int) -> float:
        return r * (1.0 - math.cos(sweep / (2 * n)))

    if tol >= 2 * r:
        return 1
    # The half-angle of a chord of sagitta tol, exact for any tol / r (acos of
    # 1 - tol / r is 0 below 1e-16): the count is known before it is spent.
    half = 2 * math.asin(math.sqrt(tol / (2 * r)))
    least = sweep / (2 * half) if half > 0 else math.inf
    if least > room:
        left = "" if room == MAX_CHORDS else f"the {max(room, 0)} left of "
        raise ProblemError(
            "arc_tolerance",
            f"{tol:g} would cut the arc at {where} (radius {r:g}) into {least:.3g} chords, "
            f"more than {left}the {MAX_CHORDS} a file's arcs may have; give a larger one",
        )
    n = max(1, math.ceil(sweep / (2 * math.acos(max(-1.0, 1.0 - tol / r)))))
    while sagitta(n) > tol:
        n += 1
    while n > 1 and sagitta(n - 1) <= tol:
        n -= 1
    return n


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
            if abs(v) > MAX_MAGNITUDE:  # before the arithmetic would overflow
                raise _bad(label, number, f"column {col}: number too large (magnitude above 1e100)")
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
