"""The G-code reader as it was before gough_design.gcode (commit d830ab8), the bench's baseline.

A frozen copy of ``trajectory.read_gcode`` (the contract's first subset: G0-G3
in the XY plane, no parameters), kept only so that bench_gcode.py can time
the new reader against it in the same process.
"""

from __future__ import annotations

import math
import re

import numpy as np
from numpy.typing import NDArray

from gough_design.errors import ProblemError
from gough_design.trajectory import Moves

Array = NDArray[np.float64]
INCH = 25.4
_BOM = "\ufeff"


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
            pts = _arc(pos, end, arc, unit, motion == 2, arc_tolerance, label, number)
            n = len(pts) - 1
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
    n = _chords(r, abs(sweep), tol)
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


def _chords(r: float, sweep: float, tol: float) -> int:
    """The fewest equal-angle chords of an arc whose sagitta is at most ``tol``."""

    def sagitta(n: int) -> float:
        return r * (1.0 - math.cos(sweep / (2 * n)))

    if tol >= 2 * r:
        return 1
    n = max(1, math.ceil(sweep / (2 * math.acos(max(-1.0, 1.0 - tol / r)))))
    while sagitta(n) > tol:
        n += 1
    while n > 1 and sagitta(n - 1) <= tol:
        n -= 1
    return n
