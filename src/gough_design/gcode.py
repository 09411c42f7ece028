"""Read G-code as LinuxCNC's interpreter (rs274ngc) reads it, as far as it moves the tool.

The contract (``docs/format.md``, "G-code") fixes what is read; the semantics
of each word follow LinuxCNC's G-code and O-code documentation, and the few
numbers its documentation leaves out come from its interpreter's source
(``src/emc/rs274ngc``): the arc end-point tolerances, the default peck
clearance of G73/G83.

* Motion: G0, G1, G2/G3 in the three planes G17 G18 G19 (I J K or R forms,
  full circles with only centre words, helices linear in the third axis,
  P turns), canned cycles G73 G74 G81-G87 G89 (expanded into their moves,
  with G98/G99, sticky R/Z/Q/P words, L repeats, G91 increments), G80,
  G28/G30 (with ``home``), G53, polar coordinates ``@ ^`` in G17.
* Modes: G20/G21, G90/G91, G90.1/G91.1, G93/G94, G92 G92.1 G92.2 G92.3,
  G54-G59.3 (offsets zero unless the program sets them with G10 L2/L20);
  ignored as they do not change the programmed path: G4, G40, G43 G43.1
  G43.2 G49 (the programmed point is the tool tip), G61 G61.1 G64, G96
  G97, G98 G99 outside cycles, N S T H D words, M words but M2 and M30
  (which end the program).
* Rotary words A B C (degrees) interpolate with X Y Z; the orientation is
  ``Rotation.from_euler(rotary_seq, [A, B, C], degrees=True)``.
* Parameters ``#1``-``#5601`` (0 until set), named parameters (local to the
  subroutine, or global when the name starts with ``_``), expressions in
  ``[...]`` with LinuxCNC's operators and functions, O-word subroutines
  (defined in the file, above or below their call; at most 10 deep), ``if``,
  ``while``, ``do``, ``repeat``, ``break``, ``continue``, ``return``;
  Fanuc-style numbered subprograms (``M98 P.. L..`` to ``O..`` ... ``M99``).
* Block delete ``/`` lines are skipped (LinuxCNC's block-delete switch is on
  by default, ``emccanon.cc``); nothing after M2, M30 or a closing ``%``
  is read.  A comment may hold any byte; the code outside comments is ASCII.

Anything else that would move the tool, or that LinuxCNC refuses (cutter
compensation G41/G42, a zero feed on G1/G2/G3, axis words after G80, ...),
is a :class:`~gough_design.errors.ProblemError` naming ``FILE:LINE`` and
the word.  At most :data:`MAX_MOVES` moves and :data:`MAX_BLOCKS` executed
lines are read, so that an endless ``while`` ends in one line.

No library is used: the maintained Python G-code packages either only
tokenise (gcodeparser: no modal state, no arcs), interpret a wider dialect
through one Python object per word without parameters or O-words (pygcode,
last released 2018; far too slow for 10^5 moves), or read other dialects
(nc-gcode-interpreter: Sinumerik; gcode-machine, gcode-simulator: no
O-words or expressions).  Here a plain line goes through one regular
expression and a modal step; lines with ``#``, ``[`` or O-words go through a
small recursive-descent parser whose expressions are evaluated at run time.
"""

from __future__ import annotations

import gc
import math
import re
import warnings
from array import array
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .errors import ProblemError
from .io.fmt import number
from .moves import INCH, GcodeWarning, Moves

__all__ = ["MAX_BLOCKS", "MAX_MOVES", "GcodeWarning", "decode", "read_gcode"]

#: Most moves one program may make (arcs count their chords): the region engine
#: holds a few kilobytes a segment, so this bounds a region's memory to a few GB.
MAX_MOVES = 2_000_000
#: Most lines one program may execute (loops and calls count every pass).
MAX_BLOCKS = 10_000_000
#: Deepest nesting of O-word calls (LinuxCNC's limit).
MAX_CALL_DEPTH = 10

# LinuxCNC's interp_internal.hh: an I J K arc's end may be off its circle
# by CENTER_ARC_RADIUS_TOLERANCE (2 * 0.01 mm * sqrt 2, 2 * 0.001 in * sqrt 2)
# absolutely, or by 0.1 % (SPIRAL_RELATIVE_TOLERANCE) up to 100 times that;
# an R arc's half chord may exceed R by RADIUS_TOLERANCE (0.00005 in).
_CENTER_TOL = {False: 2 * 0.01 * math.sqrt(2), True: 2 * 0.001 * math.sqrt(2)}
_RADIUS_TOL = {False: 0.00005 * INCH, True: 0.00005}
_SPIRAL_REL = 0.001
# rs274ngc_pre.cc: G73/G83 peck clearance without a D word (1 mm, 0.050 in).
_PECK = {False: 1.0, True: 0.050}

_NAN = math.nan
_SIMPLE = frozenset("XYZABCF")
_V = r"([-+]?(?:\d+\.?\d*|\.\d+))"
_CANON = re.compile(
    r"(?:N\d+)?(?:G(0?[01](?:\.0?)?)(?![\d.]))?" + "".join(f"(?:{c}{_V})?" for c in "XYZABCF")
)
_INDEX = {c: k for k, c in enumerate("XYZABC")}


def decode(data: bytes) -> str:
    """The text of a G-code file: UTF-8 if it is, else Latin-1 (every byte a character).

    Comments may hold any byte; :func:`read_gcode` refuses a non-ASCII
    character outside a comment, naming its line.
    """
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


# --- lexing --------------------------------------------------------------------

_WORD = re.compile(r"([A-Z])([-+]?(?:\d+\.?\d*|\.\d+))")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)")
_SPACE = str.maketrans("", "", " \t\r\f\v")
_FUNCS = ("ABS", "ACOS", "ASIN", "ATAN", "COS", "EXISTS", "EXP", "FIX", "FUP", "LN", "ROUND")
_FUNCS2 = ("SIN", "SQRT", "TAN")
# Binary operators by precedence (LinuxCNC: ** > * / MOD > + - > relations > logic).
_OPS = (
    ("**", 5),
    ("*", 4),
    ("/", 4),
    ("MOD", 4),
    ("+", 3),
    ("-", 3),
    ("EQ", 2),
    ("NE", 2),
    ("GT", 2),
    ("GE", 2),
    ("LT", 2),
    ("LE", 2),
    ("AND", 1),
    ("OR", 1),
    ("XOR", 1),
)
_OKEYS = (
    "ENDSUB",
    "ENDIF",
    "ENDWHILE",
    "ENDREPEAT",
    "ELSEIF",
    "ELSE",
    "SUB",
    "CALL",
    "IF",
    "WHILE",
    "DO",
    "REPEAT",
    "BREAK",
    "CONTINUE",
    "RETURN",
)


class _Bad(Exception):
    """A reading error of the current line (its message)."""


def _strip(raw: str) -> str | None:
    """The line without its ``( )`` and ``;`` comments; None if a parenthesis is unbalanced."""
    if "(" not in raw and ")" not in raw:
        return raw.split(";", 1)[0]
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


# Expression nodes: a float, or a tuple ("#", ref) | ("-", node) | ("f", name, node)
# | ("atan", node, node) | ("exists", name) | ("op", op, node, node); a
# parameter ref is an int, a str (a named parameter) or a node (computed).


class _Parser:
    """Recursive descent over one line's code (upper case, no blanks)."""

    def __init__(self, s: str) -> None:
        self.s = s
        self.i = 0

    def peek(self) -> str:
        return self.s[self.i] if self.i < len(self.s) else ""

    def real(self) -> Any:
        s, i = self.s, self.i
        c = s[i] if i < len(s) else ""
        if c == "[":
            return self.expr()
        if c == "#":
            self.i += 1
            return ("#", self.ref())
        if c in "+-" and i + 1 < len(s) and s[i + 1] in "#[ABCDEFGHIJKLMNOPQRSTUVWXYZ":
            self.i += 1
            inner = self.real()
            return ("-", inner) if c == "-" else inner
        if c.isalpha():
            for name in (*_FUNCS, *_FUNCS2):
                if s.startswith(name, i):
                    self.i = i + len(name)
                    return self.function(name)
            raise _Bad(f"cannot read {s[i : i + 20]!r}: expected a number")
        m = _NUMBER.match(s, i)
        if not m:
            raise _Bad(f"cannot read {s[i : i + 20]!r}: expected a number")
        self.i = m.end()
        return float(m.group())

    def function(self, name: str) -> Any:
        if self.peek() != "[":
            raise _Bad(f"{name} needs its argument in [ ]")
        if name == "EXISTS":
            self.i += 1
            if not self.s.startswith("#<", self.i):
                raise _Bad("EXISTS needs a named parameter: EXISTS[#<name>]")
            close = self.s.find(">", self.i)
            if close < 0 or not self.s.startswith("]", close + 1):
                raise _Bad("EXISTS needs a named parameter: EXISTS[#<name>]")
            ref = self.s[self.i + 2 : close]
            self.i = close + 2
            return ("exists", ref)
        arg = self.expr()
        if name == "ATAN":
            if not self.s.startswith("/[", self.i):
                raise _Bad("ATAN needs two arguments: ATAN[y]/[x]")
            self.i += 1
            return ("atan", arg, self.expr())
        return ("f", name, arg)

    def ref(self) -> Any:
        """What follows ``#``: a number, ``<name>``, or any real value (``##1``, ``#[..]``)."""
        if self.peek() == "<":
            close = self.s.find(">", self.i)
            if close < 0:
                raise _Bad("a named parameter without its closing '>'")
            name = self.s[self.i + 1 : close]
            if not name:
                raise _Bad("a named parameter without a name: #<>")
            self.i = close + 1
            return name
        node = self.real()
        if isinstance(node, float):
            return _index(node)
        return node

    def expr(self) -> Any:
        """``[ ... ]``: binary operators by precedence, left to right."""
        self.i += 1  # the '['
        values = [self.real()]
        ops: list[tuple[str, int]] = []
        while True:
            if self.i >= len(self.s):
                raise _Bad("an expression without its closing ']'")
            if self.s[self.i] == "]":
                self.i += 1
                break
            for op, rank in _OPS:  # noqa: B007 - rank is the one found, used below
                if self.s.startswith(op, self.i):
                    self.i += len(op)
                    break
            else:
                raise _Bad(f"cannot read {self.s[self.i : self.i + 20]!r} in an expression")
            while ops and ops[-1][1] >= rank:
                right, left = values.pop(), values.pop()
                values.append(("op", ops.pop()[0], left, right))
            ops.append((op, rank))
            values.append(self.real())
        while ops:
            right, left = values.pop(), values.pop()
            values.append(("op", ops.pop()[0], left, right))
        return values[0]


def _index(v: float) -> int:
    k = round(v)
    if abs(v - k) > 1e-4:
        raise _Bad(f"parameter number {v:g} is not an integer")
    if not 1 <= k <= 5601:
        raise _Bad(f"parameter #{k} is out of range (#1 to #5601)")
    return int(k)


def _fmt(v: float) -> str:
    return number(v, 6)


class _Line:
    """One parsed line: its words, its parameter settings, its O-word."""

    __slots__ = ("assigns", "dynamic", "oname", "okey", "oargs", "words")

    def __init__(self) -> None:
        self.words: list[tuple[str, Any]] = []
        self.assigns: list[tuple[Any, Any]] = []
        self.dynamic = False
        self.oname: str | None = None
        self.okey: str | None = None
        self.oargs: list[Any] = []


def _parse(body: str) -> _Line | tuple[float | None, dict[str, float]]:
    """Parse one line's code (upper case, no blanks, no comments).

    A line of only G0/G1, X Y Z A B C and F words (and N) comes back as the
    tuple (its G0/G1 as 0 or 10, or None; its words): the common case, run
    by :meth:`_Interp.simple` when the motion mode is G0 or G1.
    """
    m = _CANON.fullmatch(body)
    if m is not None:  # the order CAM systems post: G1 X Y Z A B C F
        gw, x, y, z, a, b, c, f = m.groups()
        w: dict[str, float] = {}
        if x is not None:
            w["X"] = float(x)
        if y is not None:
            w["Y"] = float(y)
        if z is not None:
            w["Z"] = float(z)
        if a is not None:
            w["A"] = float(a)
        if b is not None:
            w["B"] = float(b)
        if c is not None:
            w["C"] = float(c)
        if f is not None:
            w["F"] = float(f)
        return (None if gw is None else 10.0 * float(gw), w)
    line = _Line()
    pairs = _WORD.findall(body)
    g: float | None = None
    w = {}
    size = 0
    simple = True
    for c, v in pairs:
        size += len(v) + 1
        if not simple:
            continue
        if c in _SIMPLE and c not in w:
            w[c] = float(v)
        elif c == "G" and g is None and float(v) in (0.0, 1.0):
            g = 10.0 * float(v)
        elif c != "N":
            simple = False
    if size == len(body):  # letter-number words only
        if simple:
            return (g, w)
        if "O" in body:
            for k, (c, v) in enumerate(pairs):
                if c == "O":
                    if k == 0 and len(pairs) == 1 and float(v) == int(float(v)) >= 0:
                        line.oname = str(int(float(v)))
                        return line  # a program number (O1000), or a numbered subprogram
                    raise _Bad(f"word O{v} is not supported here")
        line.words = [(c, float(v)) for c, v in pairs]
        return line
    line.dynamic = True
    p = _Parser(body)
    if body.startswith("N"):
        m = re.match(r"N\d+(?:\.\d+)?", body)
        if m:
            p.i = m.end()
    if p.peek() == "O":
        p.i += 1
        if p.peek() == "<":
            close = body.find(">", p.i)
            if close < 0:
                raise _Bad("an O-word name without its closing '>'")
            name = body[p.i + 1 : close]
            p.i = close + 1
        else:
            m = re.compile(r"\d+").match(body, p.i)
            if not m:
                raise _Bad(f"cannot read the O-word {body[p.i - 1 : p.i + 19]!r}")
            name = str(int(m.group()))
            p.i = m.end()
        for key in _OKEYS:
            if body.startswith(key, p.i):
                p.i += len(key)
                break
        else:
            if p.i == len(body):
                line.oname = name
                return line  # a program number (O1000), or a numbered subprogram
            raise _Bad(f"O{name}: unknown O-word {body[p.i : p.i + 12]!r}")
        line.oname, line.okey = name, key
        while p.peek() == "[":
            line.oargs.append(p.expr())
        if p.i != len(body):
            raise _Bad(f"O{name} {key.lower()}: cannot read {body[p.i : p.i + 20]!r}")
        if key != "CALL" and len(line.oargs) > 1:
            raise _Bad(f"O{name} {key.lower()}: one [expression] at most")
        if key in ("IF", "ELSEIF", "REPEAT") and not line.oargs:
            raise _Bad(f"O{name} {key.lower()} needs an [expression]")
        return line
    while p.i < len(body):
        c = body[p.i]
        if c == "#":
            p.i += 1
            ref = p.ref()
            if p.peek() != "=":
                raise _Bad("a parameter setting needs '=' (#1 = value)")
            p.i += 1
            line.assigns.append((ref, p.real()))
        elif c.isalpha() or c in "@^":
            if c == "O":
                raise _Bad("an O-word must start its line")
            p.i += 1
            if not p.peek():
                raise _Bad(f"word {c} without a value")
            line.words.append((c, p.real()))
        else:
            raise _Bad(f"cannot read {body[p.i : p.i + 20]!r} (expected letter-number words)")
    return line


# --- evaluation ----------------------------------------------------------------


def _deg(f: Callable[[float], float]) -> Callable[[float], float]:
    return lambda x: f(math.radians(x))


def _need(ok: bool, why: str) -> None:
    if not ok:
        raise _Bad(why)


def _round(x: float) -> float:
    return float(math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5))


def _checked(name: str, x: float) -> float:
    if name in ("ACOS", "ASIN"):
        _need(-1.0 <= x <= 1.0, f"{name}[{_fmt(x)}] is out of its domain [-1, 1]")
        return math.degrees((math.acos if name == "ACOS" else math.asin)(x))
    if name == "LN":
        _need(x > 0, f"LN[{_fmt(x)}] of a number <= 0")
        return math.log(x)
    if name == "SQRT":
        _need(x >= 0, f"SQRT[{_fmt(x)}] of a negative number")
        return math.sqrt(x)
    if name == "EXP":
        _need(x < 700, f"EXP[{_fmt(x)}] overflows")
        return math.exp(x)
    return _F[name](x)


_F: dict[str, Callable[[float], float]] = {
    "ABS": abs,
    "COS": _deg(math.cos),
    "SIN": _deg(math.sin),
    "TAN": _deg(math.tan),
    "FIX": lambda x: float(math.floor(x)),
    "FUP": lambda x: float(math.ceil(x)),
    "ROUND": _round,
}


def _binary(op: str, a: float, b: float) -> float:
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        _need(b != 0, "division by zero")
        return a / b
    if op == "MOD":
        _need(b != 0, "MOD by zero")
        r = math.fmod(a, b)
        return r + abs(b) if r < 0 else r
    if op == "**":
        try:
            p: Any = a**b
        except (OverflowError, ZeroDivisionError):
            raise _Bad(f"{_fmt(a)} ** {_fmt(b)} cannot be computed") from None
        _need(isinstance(p, float) and math.isfinite(p), f"{_fmt(a)} ** {_fmt(b)} is not real")
        return float(p)
    if op == "EQ":
        return float(a == b)
    if op == "NE":
        return float(a != b)
    if op == "GT":
        return float(a > b)
    if op == "GE":
        return float(a >= b)
    if op == "LT":
        return float(a < b)
    if op == "LE":
        return float(a <= b)
    if op == "AND":
        return float(a != 0 and b != 0)
    if op == "OR":
        return float(a != 0 or b != 0)
    return float((a != 0) != (b != 0))  # XOR


# --- arcs ------------------------------------------------------------------------


def _chords(r: float, sweep: float, tol: float) -> int:
    """The fewest equal-angle chords of an arc whose sagitta is at most ``tol``."""

    def sagitta(n: int) -> float:
        return r * (1.0 - math.cos(sweep / (2 * n)))

    if tol >= 2 * r:
        return 1
    # acos(1 - tol/r), written as 2 asin(sqrt(tol / 2r)): no cancellation at tiny tolerances
    n = max(1, math.ceil(sweep / (4 * math.asin(math.sqrt(tol / (2 * r))))))
    if n > MAX_MOVES:
        return n
    while sagitta(n) > tol:
        n += 1
    while n > 1 and sagitta(n - 1) <= tol:
        n -= 1
    return n


# Plane -> (first axis, second axis, normal axis), as LinuxCNC orders them:
# G18's arcs and cycles run in (Z, X) with Y normal.
_PLANES = {17: (0, 1, 2), 18: (2, 0, 1), 19: (1, 2, 0)}
_PLANE_NAME = {17: "XY plane (G17)", 18: "XZ plane (G18)", 19: "YZ plane (G19)"}
_OFFSET = "IJK"  # the centre word of each axis X Y Z


# --- the interpreter ----------------------------------------------------------------


_GROUPS: dict[int, str] = {}
for _g in (0, 10, 20, 30, 730, 740, 800, 810, 820, 830, 840, 850, 860, 870, 880, 890):
    _GROUPS[_g] = "motion"
for _g in (170, 180, 190):
    _GROUPS[_g] = "plane"
for _g in (200, 210):
    _GROUPS[_g] = "units"
for _g in (900, 910):
    _GROUPS[_g] = "distance"
for _g in (901, 911):
    _GROUPS[_g] = "arc distance"
for _g in (930, 940, 950):
    _GROUPS[_g] = "feed mode"
for _g in (400, 410, 420, 411, 421):
    _GROUPS[_g] = "cutter compensation"
for _g in (430, 431, 432, 490):
    _GROUPS[_g] = "tool length"
for _g in (540, 550, 560, 570, 580, 590, 591, 592, 593):
    _GROUPS[_g] = "coordinate system"
for _g in (610, 611, 640):
    _GROUPS[_g] = "path control"
for _g in (980, 990):
    _GROUPS[_g] = "return level"
for _g in (960, 970):
    _GROUPS[_g] = "spindle mode"
for _g in (40, 100, 280, 281, 300, 301, 530, 920, 921, 922, 923):
    _GROUPS[_g] = "non-modal"

_REFUSED = {
    410: "cutter radius compensation (G41) is not supported",
    420: "cutter radius compensation (G42) is not supported",
    411: "dynamic cutter radius compensation (G41.1) is not supported",
    421: "dynamic cutter radius compensation (G42.1) is not supported",
    950: "feed per revolution (G95) is not supported: the spindle speed is not known",
    880: "G88 stops the program for a manual retract: the path is not known",
    50: "cubic splines (G5) are not supported",
    51: "quadratic splines (G5.1) are not supported",
    52: "NURBS (G5.2) are not supported",
    330: "spindle-synchronised motion (G33) is not supported",
    331: "rigid tapping (G33.1) is not supported",
    760: "threading cycles (G76) are not supported",
    520: "local offsets (G52) are not supported",
    70: "lathe diameter mode (G7) is not supported",
}
_SYSTEMS = (540, 550, 560, 570, 580, 590, 591, 592, 593)
_CYCLES = (730, 740, 810, 820, 830, 840, 850, 860, 870, 890)
_AXES = "XYZABC"
_EVALUATED = {"CALL", "IF", "WHILE", "REPEAT", "RETURN", "ENDSUB"}


class _Frame:
    """A subroutine call: where to come back, what to restore."""

    __slots__ = ("left", "loops", "name", "ret", "saved", "start", "locals")

    def __init__(self, name: str, ret: int, saved: list[float], loops: list[list[Any]]) -> None:
        self.name = name
        self.ret = ret
        self.saved = saved  # #1-#30 of the caller; empty for an M98 call (they are global)
        self.loops = loops
        self.locals: dict[str, float] = {}
        self.start = -1  # M98: the subprogram's O line, run ``left`` more times
        self.left = 0


class _Interp:
    def __init__(
        self,
        lines: Sequence[str],
        label: str,
        tol: float,
        home: Sequence[float] | None,
    ) -> None:
        self.src = lines
        self.label = label
        self.tol = tol
        self.home = None if home is None else [float(v) for v in home]
        self.home28: list[float] | None = None  # G28.1 / G30.1, machine mm
        self.home30: list[float] | None = None
        self.parsed: list[_Line | tuple[float | None, dict[str, float]] | None]
        self.parsed = [None] * len(lines)
        # Parsed lines are kept once the program has O-words or M98 (loops and
        # calls run lines again); a plain program keeps none.
        self.flow = False
        # Modal state (LinuxCNC's start: G17 G21 G90 G91.1 G94 G98, no motion mode).
        self.pos = [0.0] * 6  # machine X Y Z (mm), A B C (degrees)
        self.off = [0.0] * 6  # program = machine - off: G54-G59.3's plus G92's
        self.g92 = [0.0] * 6
        self.saved92 = [0.0] * 6
        self.g5x = [[0.0] * 6 for _ in range(9)]  # G54 ... G59.3, zero unless G10 sets them
        self.cs = 0
        self.inch = False
        self.units_given = False
        self.absolute = True
        self.arc_absolute = False
        self.plane = 17
        self.motion: int | None = None
        self.feed = 0.0  # F in the current units (or degrees) per minute
        self.inverse = False
        self.retract_r = False  # G99
        self.cycle_r = 0.0
        self.cycle_z = 0.0
        self.cycle_q = -1.0
        self.cycle_p = -1.0
        self.cycle_i = self.cycle_j = self.cycle_k = 0.0
        self.cycle_il: float | None = None
        self.rotary = False
        self.number = 0  # the line being executed (1-based)
        # Parameters.
        self.params: dict[int, float] = {}
        self.globals: dict[str, float] = {}
        self.frames: list[_Frame] = []
        self.main_locals: dict[str, float] = {}
        self.loops: list[list[Any]] = []
        self.fanuc: tuple[int, dict[str, float]] | None = None  # an M98 or M99 to run
        self.polar_step: tuple[float, float] | None = None  # G91 polar cycle: (d@ mm, d^ rad)
        self.subs: dict[str, int] = {}
        self.jumps: dict[tuple[int, str], int] = {}
        # Output, flat.
        self.xyz = array("d")  # start xyz, end xyz
        self.buf: list[float] = []  # the latest of them, before they go to xyz
        self.abc = array("d")  # start abc, end abc
        self.speeds: list[float] = []
        self.durations: list[float] = []
        self.lines: list[int] = []
        self.rapid: list[bool] = []
        self.count = 0
        self.warn_line: int | None = None  # the first move before any G20/G21

    # -- errors -------------------------------------------------------------------
    def fail(self, message: str, line: int | None = None) -> ProblemError:
        return ProblemError(f"{self.label}:{line or self.number}", message)

    # -- reading lines --------------------------------------------------------------
    def code(self, k: int) -> str:
        """Line k's code: upper case, no blanks or comments ('' for a deleted block)."""
        raw = self.src[k]
        body = _strip(raw)
        if body is None:
            raise _Bad("unbalanced or nested parenthesis comment")
        if not body.isascii():
            ch = next(c for c in body if not c.isascii())
            raise _Bad(f"non-ASCII character {ch!r} outside a comment")
        body = body.translate(_SPACE).upper()
        if body.startswith("/"):
            return ""  # block delete, on by default in LinuxCNC
        return body

    def line(self, k: int) -> _Line | tuple[float | None, dict[str, float]]:
        got = self.parsed[k]
        if got is None:
            got = _parse(self.code(k))
            self.parsed[k] = got
        return got

    def oword(self, k: int) -> tuple[str | None, str | None]:
        """Line k's O-word (name, keyword), reading only lines that start with O."""
        try:
            body = self.code(k)
        except _Bad:
            return None, None
        if not body.startswith("O") and not (body.startswith("N") and "O" in body):
            return None, None
        try:
            ln = self.line(k)
        except _Bad:
            return None, None
        if isinstance(ln, tuple):
            return None, None
        return ln.oname, ln.okey

    def find(self, k: int, name: str, keys: tuple[str, ...], stop: tuple[str, ...] = ()) -> int:
        """The first line after k with O-word ``name`` and a keyword in ``keys``."""
        hit = self.jumps.get((k, name + "|" + ",".join(keys)))
        if hit is not None:
            return hit
        for j in range(k + 1, len(self.src)):
            oname, okey = self.oword(j)
            if oname == name and okey in keys:
                self.jumps[(k, name + "|" + ",".join(keys))] = j
                return j
            if okey in stop and oname is not None:
                break
        want = " or ".join(key.lower() for key in keys)
        raise self.fail(f"O{name}: no matching {want} below this line")

    # -- parameters -------------------------------------------------------------------
    def scope(self) -> dict[str, float]:
        return self.frames[-1].locals if self.frames else self.main_locals

    def get(self, ref: Any) -> float:
        if isinstance(ref, int):
            return self.params.get(ref, 0.0)
        if isinstance(ref, str):
            table = self.globals if ref.startswith("_") else self.scope()
            if ref in table:
                return table[ref]
            if ref.startswith("_"):
                v = self.predefined(ref)
                if v is not None:
                    return v
            raise _Bad(f"named parameter #<{ref.lower()}> is not defined")
        return self.get(_index(self.eval(ref)))

    def predefined(self, ref: str) -> float | None:
        k = _AXES.find(ref[1]) if len(ref) == 2 else -1
        if k >= 0:
            v = self.pos[k] - self.off[k]
            return v / INCH if self.inch and k < 3 else v
        return {
            "_METRIC": float(not self.inch),
            "_IMPERIAL": float(self.inch),
            "_ABSOLUTE": float(self.absolute),
            "_INCREMENTAL": float(not self.absolute),
            "_FEED": self.feed,
            "_VALUE": 0.0,
            "_VALUE_RETURNED": 0.0,
        }.get(ref)

    def set(self, ref: Any, v: float) -> None:
        if isinstance(ref, int):
            self.params[ref] = v
        elif isinstance(ref, str):
            (self.globals if ref.startswith("_") else self.scope())[ref] = v
        else:
            self.params[_index(self.eval(ref))] = v

    def eval(self, node: Any) -> float:
        if isinstance(node, float):
            return node
        kind = node[0]
        if kind == "#":
            return self.get(node[1])
        if kind == "op":
            return _binary(node[1], self.eval(node[2]), self.eval(node[3]))
        if kind == "-":
            return -self.eval(node[1])
        if kind == "f":
            return _checked(node[1], self.eval(node[2]))
        if kind == "atan":
            return math.degrees(math.atan2(self.eval(node[1]), self.eval(node[2])))
        name = node[1]  # exists
        return float(name in (self.globals if name.startswith("_") else self.scope()))

    # -- running ------------------------------------------------------------------------
    def run(self) -> None:
        src = self.src
        parsed = self.parsed
        n = len(src)
        first = next((k for k in range(n) if src[k].strip()), n)
        percent = first < n and src[first].strip() == "%"
        k = first + 1 if percent else 0
        executed = 0
        while k < n:
            executed += 1
            if executed > MAX_BLOCKS:
                raise self.fail(
                    f"more than {MAX_BLOCKS:,} lines executed (a loop that never ends?)", k + 1
                )
            self.number = k + 1
            try:
                got = parsed[k]
                if got is None:
                    raw = src[k]
                    if "(" in raw or ")" in raw or not raw.isascii() or "/" in raw:
                        body = self.code(k)
                    else:
                        body = raw.split(";", 1)[0].translate(_SPACE).upper()
                    if not body:
                        k += 1
                        continue
                    if body == "%":
                        return  # the closing '%': nothing after it is read
                    got = _parse(body)
                    if self.flow:
                        parsed[k] = got
                if got.__class__ is tuple:
                    g, w = got
                    if (self.motion if g is None else g) in (0, 10):
                        self.simple(g, w)
                        k += 1
                        continue
                    ln = _Line()
                    ln.words = [*([] if g is None else [("G", g / 10)]), *w.items()]
                    got = ln
                assert isinstance(got, _Line)
                if got.okey is not None:
                    self.flow = True
                    parsed[k] = got
                    k = self.control(k, got)
                    continue
                if self.execute(got):
                    return  # M2 or M30
                if self.fanuc is not None:
                    self.flow = True
                    k = self.numbered(k)
                    continue
            except _Bad as exc:
                raise self.fail(str(exc)) from None
            except RecursionError:
                raise self.fail("expressions or calls nested too deeply") from None
            k += 1
        if self.frames:
            raise self.fail(f"O{self.frames[-1].name}: the file ends inside the subroutine", n)

    def numbered(self, k: int) -> int:
        """Run line k's M98 (call a numbered subprogram ``O<P>``, L times) or M99 (return)."""
        assert self.fanuc is not None
        m, w = self.fanuc
        self.fanuc = None
        if m == 99:
            if not self.frames:
                # An "endless program": it would start again, along the same
                # path; reading it once is its workspace.
                return len(self.src)
            frame = self.frames[-1]
            if frame.start < 0:
                raise _Bad(f"M99 ends the O{frame.name} sub: use O{frame.name} endsub")
            frame.left -= 1
            if frame.left > 0:
                return frame.start + 1
            self.frames.pop()
            return frame.ret
        if "P" not in w:
            raise _Bad("M98 needs a P word (the subprogram's number)")
        name = str(round(w["P"]))
        count = round(w.get("L", 1.0))
        if count < 0:
            raise _Bad("M98: L (repeats) cannot be negative")
        start = next(
            (
                j
                for j in range(k + 1, len(self.src))
                if (ln := self.numbered_line(j)) is not None and ln == name
            ),
            None,
        )
        if start is None:
            raise _Bad(f"M98 P{name}: no numbered subprogram O{name} below this line")
        if count == 0:
            return k + 1
        if len(self.frames) >= MAX_CALL_DEPTH:
            raise _Bad(f"M98 P{name}: more than {MAX_CALL_DEPTH} nested calls")
        frame = _Frame(name, k + 1, [], [])
        frame.locals = self.scope()
        frame.start, frame.left = start, count
        self.frames.append(frame)
        return start + 1

    def numbered_line(self, j: int) -> str | None:
        """The number of line j if it is a bare O-number (a numbered subprogram's start)."""
        try:
            body = self.code(j)
            if not body.startswith("O"):
                return None
            ln = self.line(j)
        except _Bad:
            return None
        if isinstance(ln, tuple) or ln.okey is not None:
            return None
        return ln.oname

    def control(self, k: int, ln: _Line) -> int:
        """Run line k's O-word; the next line to run."""
        name, key = ln.oname, ln.okey
        assert name is not None and key is not None
        args = [self.eval(a) for a in ln.oargs] if key in _EVALUATED else []
        loops = self.frames[-1].loops if self.frames else self.loops
        if key == "SUB":
            if self.frames:
                raise _Bad(f"O{name} sub: a subroutine cannot be defined inside another")
            end = self.find(k, name, ("ENDSUB",), ("SUB",))
            self.subs[name] = k
            return end + 1
        if key == "CALL":
            if name not in self.subs:
                # Not defined above: LinuxCNC looks for it below (subroutines
                # may follow the main program, tests/interp/subs-follow-main).
                try:
                    self.subs[name] = self.find(k, name, ("SUB",))
                except ProblemError:
                    raise _Bad(
                        f"O{name} call: subroutine O{name} is not defined in this file"
                    ) from None
            if len(self.frames) >= MAX_CALL_DEPTH:
                raise _Bad(f"O{name} call: more than {MAX_CALL_DEPTH} nested calls")
            saved = [self.params.get(j, 0.0) for j in range(1, 31)]
            for j in range(1, 31):
                self.params[j] = args[j - 1] if j <= len(args) else saved[j - 1]
            self.globals.pop("_VALUE", None)
            self.globals["_VALUE_RETURNED"] = 0.0
            self.frames.append(_Frame(name, k + 1, saved, []))
            return self.subs[name] + 1
        if key in ("ENDSUB", "RETURN"):
            if not self.frames:
                if key == "ENDSUB":
                    raise _Bad(f"O{name} endsub outside a subroutine")
                raise _Bad(f"O{name} return outside a subroutine")
            if self.frames[-1].start >= 0:
                raise _Bad(f"O{name} {key.lower()} inside the numbered subprogram (M98)")
            frame = self.frames.pop()
            for j in range(1, 31):
                self.params[j] = frame.saved[j - 1]
            if args:
                self.globals["_VALUE"] = args[0]
                self.globals["_VALUE_RETURNED"] = 1.0
            return frame.ret
        if key == "IF":
            j = k
            if args[0] != 0:
                return k + 1
            while True:
                j = self.find(j, name, ("ELSEIF", "ELSE", "ENDIF"))
                other = self.line(j)
                assert isinstance(other, _Line)
                if other.okey == "ELSEIF":
                    try:
                        if self.eval(other.oargs[0]) != 0:
                            return j + 1
                    except _Bad as exc:
                        raise self.fail(str(exc), j + 1) from None
                    continue
                return j + 1
        if key in ("ELSEIF", "ELSE"):
            return self.find(k, name, ("ENDIF",)) + 1
        if key == "ENDIF":
            return k + 1
        if key == "DO":
            loops.append(["DO", name, k])
            return k + 1
        if key == "WHILE":
            if loops and loops[-1][1] == name and loops[-1][0] == "DO":
                if args and args[0] != 0:
                    return int(loops[-1][2]) + 1
                loops.pop()
                return k + 1
            if not args:
                raise _Bad(f"O{name} while needs an [expression]")
            if args[0] != 0:
                if not (loops and loops[-1][1] == name and loops[-1][2] == k):
                    loops.append(["WHILE", name, k])
                return k + 1
            if loops and loops[-1][1] == name and loops[-1][2] == k:
                loops.pop()
            return self.find(k, name, ("ENDWHILE",)) + 1
        if key == "ENDWHILE":
            if not (loops and loops[-1][1] == name and loops[-1][0] == "WHILE"):
                raise _Bad(f"O{name} endwhile without its while")
            return int(loops[-1][2])
        if key == "REPEAT":
            count = round(args[0])
            if count <= 0:
                return self.find(k, name, ("ENDREPEAT",)) + 1
            loops.append(["REPEAT", name, k, count])
            return k + 1
        if key == "ENDREPEAT":
            if not (loops and loops[-1][1] == name and loops[-1][0] == "REPEAT"):
                raise _Bad(f"O{name} endrepeat without its repeat")
            loops[-1][3] -= 1
            if loops[-1][3] > 0:
                return int(loops[-1][2]) + 1
            loops.pop()
            return k + 1
        # BREAK, CONTINUE: the innermost loop of that name
        while loops and loops[-1][1] != name:
            loops.pop()
        if not loops:
            raise _Bad(f"O{name} {key.lower()} outside a loop O{name}")
        kind, _, start = loops[-1][:3]
        if key == "BREAK":
            loops.pop()
            if kind == "WHILE":
                return self.find(start, name, ("ENDWHILE",)) + 1
            if kind == "REPEAT":
                return self.find(start, name, ("ENDREPEAT",)) + 1
            return self.find(start, name, ("WHILE",)) + 1
        if kind == "WHILE":
            return int(start)
        if kind == "REPEAT":
            return self.find(start, name, ("ENDREPEAT",))
        return self.find(start, name, ("WHILE",))

    # -- one line -------------------------------------------------------------------
    def execute(self, ln: _Line) -> bool:
        """Run one line's words; True at the program's end (M2, M30)."""
        if ln.dynamic:
            words = [(c, self.eval(v)) for c, v in ln.words]
            if ln.assigns:
                values = [(ref, self.eval(v)) for ref, v in ln.assigns]
                for ref, v in values:
                    self.set(ref, v)
        else:
            words = ln.words
        if not words:
            return False
        gs: list[int] = []
        ms: list[int] = []
        w: dict[str, float] = {}
        for c, v in words:
            if c == "G":
                g = round(v * 10)
                if abs(v * 10 - g) > 1e-6:
                    raise _Bad(f"G{_fmt(v)} is not supported")
                gs.append(g)
            elif c == "M":
                ms.append(round(v))
            elif c == "N":
                continue
            elif c in w:
                raise _Bad(f"{c} twice on one line")
            else:
                if not math.isfinite(v):
                    raise _Bad(f"word {c}: NaN or infinite number")
                w[c] = v
        return self.block(gs, ms, w)

    def simple(self, g: float | None, w: dict[str, float]) -> None:
        """A line of only G0/G1, X Y Z A B C and F words, in G0 or G1: the common case.

        What :meth:`straight` and :meth:`move_to` do, in one step.
        """
        if g is not None:
            self.motion = int(g)
            self.cycle_il = None
        f = w.get("F")
        if f is not None:
            if f < 0:
                raise _Bad("negative feed")
            self.feed = f
            if len(w) == 1:
                return
        elif not w:
            return
        rapid = self.motion == 0
        if not rapid and (self.inverse or self.feed <= 0):
            self.feed_check("G1", w)
        pos = self.pos
        end = pos[:]
        scale = INCH if self.inch else 1.0
        absolute, off = self.absolute, self.off
        for c, v in w.items():
            k = _INDEX.get(c)
            if k is None:
                continue
            if k < 3:
                v *= scale
            elif not self.rotary:
                self.rotary_on()
            end[k] = v + off[k] if absolute else end[k] + v
        if (
            self.rotary
            or self.inverse
            or self.count >= MAX_MOVES
            or (self.warn_line is None and not self.units_given)
        ):
            self.move_to(end, rapid)
            return
        x0, y0, z0, x1, y1, z1 = pos[0], pos[1], pos[2], end[0], end[1], end[2]
        if x0 == x1 and y0 == y1 and z0 == z1:
            return
        if not math.isfinite(x1 + y1 + z1):
            raise _Bad("a coordinate overflows (NaN or infinite)")
        self.count += 1
        buf = self.buf
        buf += (x0, y0, z0, x1, y1, z1)
        if len(buf) > 65536:
            self.xyz.extend(buf)
            buf.clear()
        if rapid:
            self.speeds.append(_NAN)
            self.durations.append(_NAN)
        else:
            per_min = self.feed * scale
            self.speeds.append(per_min / 60.0)
            self.durations.append(
                60.0 * math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2) / per_min
            )
        self.lines.append(self.number)
        self.rapid.append(rapid)
        self.pos = end

    def block(self, gs: list[int], ms: list[int], w: dict[str, float]) -> bool:
        seen: dict[str, int] = {}
        motion_word: int | None = None
        nonmodal: int | None = None
        for g in gs:
            group = _GROUPS.get(g)
            if g in _REFUSED:
                raise _Bad(_REFUSED[g])
            if group is None:
                raise _Bad(f"G{_fmt(g / 10)} is not supported")
            if group in seen and not (group == "non-modal" and 530 in (g, seen[group])):
                if group == "motion":
                    raise _Bad("two motion modes on one line")
                raise _Bad(
                    f"G{_fmt(seen[group] / 10)} and G{_fmt(g / 10)} on one line "
                    f"(both of the {group} group)"
                )
            seen[group] = g
            if group == "motion":
                motion_word = g
            elif group == "non-modal" and g != 530 and g != 40:
                nonmodal = g
        g53 = 530 in gs
        dwell = 40 in gs
        if 98 in ms or 99 in ms:
            self.fanuc = (98, w) if 98 in ms else (99, w)
        for c in w:
            if c in "UVW":
                raise _Bad(f"the {c} axis is not supported (X Y Z A B C only)")
            if c not in "ABCDFHIJKLPQRSTXYZ@^":
                raise _Bad(f"word {c}{_fmt(w[c])} is not supported")
        if "feed mode" in seen:
            self.inverse = seen["feed mode"] == 930
        if dwell and "P" not in w:
            raise _Bad("G4 (dwell) needs a P word (seconds)")
        if "plane" in seen:
            self.plane = seen["plane"] // 10
        if "units" in seen:
            inch = seen["units"] == 200
            if inch != self.inch and not self.inverse:
                self.feed = self.feed / INCH if inch else self.feed * INCH
            self.inch = inch
            self.units_given = True
        # F in the units of its line (G20 G1 X1 F10: 10 in/min)
        if "F" in w:
            if w["F"] < 0:
                raise _Bad("negative feed")
            self.feed = w["F"]
        if "distance" in seen:
            self.absolute = seen["distance"] == 900
        if "arc distance" in seen:
            self.arc_absolute = seen["arc distance"] == 901
        if "return level" in seen:
            self.retract_r = seen["return level"] == 990
        if "coordinate system" in seen:
            self.cs = _SYSTEMS.index(seen["coordinate system"])
            self.off = [a + b for a, b in zip(self.g5x[self.cs], self.g92, strict=True)]
        axes = {c: w[c] for c in _AXES if c in w}
        self.polar_step = None
        if "@" in w or "^" in w:
            self.polar(w, axes, motion_word if motion_word is not None else self.motion)
        if not self.rotary and ("A" in axes or "B" in axes or "C" in axes):
            self.rotary_on()
        # Non-modal group 0.
        if nonmodal is not None:
            if motion_word is not None and axes and nonmodal in (100, 280, 300, 920):
                raise _Bad(
                    f"G{_fmt(nonmodal / 10)} and G{_fmt(motion_word / 10)} both use "
                    "the axis words of one line"
                )
            self.nonmodal(nonmodal, w, axes)
            if nonmodal in (100, 280, 300, 920):
                axes = {}
        if motion_word is not None:
            if motion_word not in _CYCLES:
                self.cycle_il = None
            if motion_word == 800 and axes:
                raise _Bad(
                    "axis words with G80 (canned cycle cancel): LinuxCNC refuses them; "
                    "give G0 or G1 for a move"
                )
            was = self.motion
            self.motion = motion_word
        else:
            was = self.motion
        motion = self.motion
        if g53 and (motion not in (0, 10) or not axes):
            raise _Bad("G53 needs a G0 or G1 move with axis words on its line")
        if axes:
            if motion is None:
                raise _Bad("axis words without a motion mode (G0, G1, G2, G3)")
            if motion == 800:
                raise _Bad(
                    "axis words after G80 (canned cycle cancel): LinuxCNC refuses them; "
                    "give G0 or G1 for a move"
                )
        centre = any(c in w for c in "IJK")
        arc_now = motion in (20, 30) and (axes or motion_word in (20, 30))
        if centre and not (arc_now or (motion in _CYCLES and axes)):
            raise _Bad("I, J or K without a G2/G3 move")
        if "R" in w:
            # R: an arc's radius, a cycle's plane, G10 L2's rotation, G64's
            # planner, M19's angle (LinuxCNC refuses it ambiguous or unused).
            users = [
                bool(arc_now) or (motion in _CYCLES and bool(axes)),
                nonmodal == 100,
                seen.get("path control") == 640,
                19 in ms,
            ]
            if not any(users):
                raise _Bad(f"word R{_fmt(w['R'])} without a G2/G3 move or a word that uses it")
            if sum(users) > 1:
                raise _Bad(f"word R{_fmt(w['R'])} is ambiguous: two words on this line use R")
        if "P" in w and not (
            dwell
            or arc_now
            or nonmodal == 100
            or seen.get("path control") == 640
            or (motion in _CYCLES and axes)
            or ms
        ):
            raise _Bad(f"word P{_fmt(w['P'])} is not supported on this line")
        if "Q" in w and not (
            seen.get("path control") == 640 or (motion in (730, 830) and axes) or ms
        ):
            raise _Bad(f"word Q{_fmt(w['Q'])} is not supported on this line")
        if "L" in w and not (nonmodal == 100 or (motion in _CYCLES and axes) or ms):
            raise _Bad(f"word L{_fmt(w['L'])} is not supported on this line")
        if motion is not None and (axes or (arc_now and centre) or (arc_now and "R" in w)):
            if motion in (0, 10):
                self.straight(motion == 0, axes, g53, w)
            elif motion in (20, 30):
                self.arc(motion == 20, axes, w)
            else:
                self.cycle(motion, was, axes, w)
        elif arc_now:
            assert motion is not None
            raise _Bad(f"G{motion // 10} needs {self.centre_words()} or R")
        return any(m in (2, 30) for m in ms)

    def polar(self, w: dict[str, float], axes: dict[str, float], motion: int | None) -> None:
        """``@`` (distance) and ``^`` (angle, degrees) as X and Y words, about the XY zero.

        G91 adds them to the current point's distance and angle (LinuxCNC's
        overview, "Polar Coordinates"); in a G91 canned cycle they step each
        repeat (CYCLE_MACRO).
        """
        if "X" in w or "Y" in w:
            raise _Bad("polar coordinates (@ ^) and X or Y on one line")
        if self.plane != 17:
            raise _Bad("polar coordinates (@ ^) are read in the XY plane (G17) only")
        unit = INCH if self.inch else 1.0
        px, py = (self.pos[0] - self.off[0]) / unit, (self.pos[1] - self.off[1]) / unit
        if not self.absolute and motion in _CYCLES:
            self.polar_step = (w.get("@", 0.0) * unit, math.radians(w.get("^", 0.0)))
            axes["X"] = axes["Y"] = 0.0  # the cycle's position: zero increments, then the step
            return
        if self.absolute:
            r = w["@"] if "@" in w else math.hypot(px, py)
            theta = math.radians(w["^"]) if "^" in w else math.atan2(py, px)
        else:
            if px == 0 and py == 0:
                raise _Bad("incremental polar coordinates (@ ^) from the XY zero")
            r = math.hypot(px, py) + w.get("@", 0.0)
            theta = math.atan2(py, px) + math.radians(w.get("^", 0.0))
        x, y = r * math.cos(theta), r * math.sin(theta)
        axes["X"], axes["Y"] = (x, y) if self.absolute else (x - px, y - py)

    def centre_words(self) -> str:
        a, b, _ = _PLANES[self.plane]
        return f"{_OFFSET[a]}/{_OFFSET[b]}"

    # -- group 0 ---------------------------------------------------------------------
    def nonmodal(self, g: int, w: dict[str, float], axes: dict[str, float]) -> None:
        if g in (280, 300):
            stored = self.home28 if g == 280 else self.home30
            if stored is None:
                if self.home is None:
                    raise _Bad(f"G{g // 10} needs home = [x, y, z] in [[trajectory]] (file units)")
                scale = INCH if self.inch else 1.0
                stored = [v * scale for v in self.home]
            if axes:
                self.move_to(self.target(axes, False), True)
            end = list(self.pos)
            for k in range(3):
                if not axes or _AXES[k] in axes:
                    end[k] = stored[k]
            self.move_to(end, True)
        elif g in (281, 301):
            if g == 281:
                self.home28 = self.pos[:3]
            else:
                self.home30 = self.pos[:3]
        elif g == 920:
            if not axes:
                raise _Bad("G92 needs axis words")
            for k, c in enumerate(_AXES):
                if c in axes:
                    scale = INCH if (self.inch and k < 3) else 1.0
                    self.g92[k] = self.pos[k] - self.g5x[self.cs][k] - axes[c] * scale
            self.saved92 = list(self.g92)
        elif g == 921:
            self.g92 = [0.0] * 6
            self.saved92 = [0.0] * 6
        elif g == 922:
            self.g92 = [0.0] * 6
        elif g == 923:
            self.g92 = list(self.saved92)
        elif g == 100:
            key = round(w.get("L", -1))
            if key in (2, 20):
                self.g10(key, w, axes)
            elif key not in (1, 10, 11):
                raise _Bad(f"G10 L{key} is not supported")
        self.off = [a + b for a, b in zip(self.g5x[self.cs], self.g92, strict=True)]

    def g10(self, key: int, w: dict[str, float], axes: dict[str, float]) -> None:
        """G10 L2 (set) and L20 (make here the given coordinates) of coordinate system P."""
        p = w.get("P", -1)
        if p != round(p) or not 0 <= p <= 9:
            raise _Bad(f"G10 L{key}: P must be a coordinate system 0 to 9")
        if w.get("R", 0.0) != 0.0:
            raise _Bad(f"G10 L{key}: rotated coordinate systems (R) are not supported")
        system = self.g5x[self.cs if p == 0 else round(p) - 1]
        for k, c in enumerate(_AXES):
            if c in axes:
                v = axes[c] * INCH if (self.inch and k < 3) else axes[c]
                system[k] = v if key == 2 else self.pos[k] - self.g92[k] - v

    # -- moves -----------------------------------------------------------------------
    def target(self, axes: dict[str, float], g53: bool) -> list[float]:
        end = list(self.pos)
        inch = self.inch
        for k, c in enumerate(_AXES):
            if c in axes:
                v = axes[c] * INCH if (inch and k < 3) else axes[c]
                if g53:
                    end[k] = v
                elif self.absolute:
                    end[k] = v + self.off[k]
                else:
                    end[k] = self.pos[k] + v
        return end

    def feed_check(self, what: str, w: dict[str, float]) -> None:
        if self.inverse:
            if "F" not in w:
                raise _Bad(f"{what} in inverse time (G93) needs an F word on its line")
            if w["F"] <= 0:
                raise _Bad(f"{what} with a zero feed (F0): LinuxCNC refuses it")
        elif self.feed <= 0:
            raise _Bad(f"{what} with a zero feed (F0 or no F yet): LinuxCNC refuses it")

    def straight(self, rapid: bool, axes: dict[str, float], g53: bool, w: dict[str, float]) -> None:
        if not rapid:
            self.feed_check("G1", w)
        self.move_to(self.target(axes, g53), rapid)

    def timing(self, length: float, turn: float) -> tuple[float, float]:
        """(speed in mm/s, duration in s) of a feed move of this length (mm) and turn (deg)."""
        if self.inverse:
            dt = 60.0 / self.feed
            return (length / dt, dt)
        per_min = self.feed * INCH if self.inch else self.feed
        if length > 0:
            return (per_min / 60.0, 60.0 * length / per_min)
        return (per_min / 60.0, 60.0 * turn / self.feed if turn > 0 else _NAN)

    def rotary_on(self) -> None:
        """Record A B C from now on (the moves so far all had A = B = C = 0)."""
        if not self.rotary:
            self.rotary = True
            self.abc.extend([0.0] * (6 * self.count))

    def move_to(self, end: list[float], rapid: bool) -> None:
        pos = self.pos
        if end == pos:
            return
        if not math.isfinite(sum(end)):
            raise _Bad("a coordinate overflows (NaN or infinite)")
        if self.count >= MAX_MOVES:
            raise _Bad(f"more than {MAX_MOVES:,} moves: the limit of one program")
        self.count += 1
        if self.warn_line is None and not self.units_given:
            self.warn_line = self.number
        x0, y0, z0, x1, y1, z1 = pos[0], pos[1], pos[2], end[0], end[1], end[2]
        buf = self.buf
        buf += (x0, y0, z0, x1, y1, z1)
        if len(buf) > 65536:
            self.xyz.extend(buf)
            buf.clear()
        if self.rotary:
            self.abc.extend(pos[3:])
            self.abc.extend(end[3:])
        if rapid:
            self.speeds.append(_NAN)
            self.durations.append(_NAN)
        else:
            length = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)
            if length > 0 and not self.inverse:
                per_min = self.feed * INCH if self.inch else self.feed
                self.speeds.append(per_min / 60.0)
                self.durations.append(60.0 * length / per_min)
            else:
                turn = max(abs(end[3] - pos[3]), abs(end[4] - pos[4]), abs(end[5] - pos[5]))
                speed, dt = self.timing(length, turn)
                self.speeds.append(speed)
                self.durations.append(dt)
        self.lines.append(self.number)
        self.rapid.append(rapid)
        self.pos = end

    def arc(self, clockwise: bool, axes: dict[str, float], w: dict[str, float]) -> None:
        name = "G2" if clockwise else "G3"
        self.feed_check(name, w)
        a, b, c = _PLANES[self.plane]
        la, lb, lc = _OFFSET[a], _OFFSET[b], _OFFSET[c]
        start = self.pos
        end = self.target(axes, False)
        inch = self.inch
        unit = INCH if inch else 1.0
        sa, sb, ea, eb = start[a], start[b], end[a], end[b]
        has_r = "R" in w
        has_c = any(x in w for x in "IJK")
        if has_r and has_c:
            raise _Bad(f"{name}: give {la}/{lb} or R, not both")
        if not has_r and not has_c:
            raise _Bad(f"{name} needs {la}/{lb} or R")
        turns = 1
        if "P" in w:
            turns = round(w["P"])
            if turns < 1 or abs(w["P"] - turns) > 1e-9:
                raise _Bad(f"{name}: P (turns) must be a positive integer")
        if has_r:
            R = w["R"] * unit
            if ea == sa and eb == sb:
                raise _Bad(f"{name}: an R-form arc cannot be a full circle (end = start)")
            if R == 0:
                raise _Bad(f"{name}: R = 0")
            half = math.hypot(ea - sa, eb - sb) / 2
            if half - abs(R) > _RADIUS_TOL[inch] * unit:
                raise _Bad(
                    f"{name}: R = {_fmt(abs(R) / unit)} is smaller than half the chord "
                    f"({_fmt(half / unit)}) by more than {_fmt(_RADIUS_TOL[inch])}"
                    f" {'in' if inch else 'mm'}"
                )
            if half / abs(R) > 1 - 1e-12:
                half = abs(R)
            # LinuxCNC's arc_data_r: the centre on the chord's bisector.
            left = (clockwise and R > 0) or (not clockwise and R < 0)
            theta = math.atan2(eb - sb, ea - sa) + (-math.pi / 2 if left else math.pi / 2)
            offset = abs(R) * math.cos(math.asin(half / abs(R)))
            ca = (sa + ea) / 2 + offset * math.cos(theta)
            cb = (sb + eb) / 2 + offset * math.sin(theta)
        else:
            if lc in w:
                raise _Bad(f"{lc} is not a centre word of the {_PLANE_NAME[self.plane]}")
            if self.arc_absolute:
                for x in (la, lb):
                    if x not in w:
                        raise _Bad(f"{name}: {x} missing in absolute centre mode (G90.1)")
                ca = w[la] * unit + self.off[a]
                cb = w[lb] * unit + self.off[b]
            else:
                ca = sa + w.get(la, 0.0) * unit
                cb = sb + w.get(lb, 0.0) * unit
        r0 = math.hypot(sa - ca, sb - cb)
        r1 = math.hypot(ea - ca, eb - cb)
        if has_c:
            if r0 < _RADIUS_TOL[inch] * unit or r1 < _RADIUS_TOL[inch] * unit:
                raise _Bad(f"{name}: an arc of zero radius")
            err = abs(r0 - r1)
            tol = _CENTER_TOL[inch] * unit
            if err > 100 * tol or (err / max(r0, r1) > _SPIRAL_REL and err > tol):
                u = "in" if inch else "mm"
                raise _Bad(
                    f"{name}: the arc end is not on the circle (radius {_fmt(r0 / unit)} at "
                    f"the start, {_fmt(r1 / unit)} at the end; LinuxCNC accepts "
                    f"{_fmt(_CENTER_TOL[inch])} {u})"
                )
        a0 = math.atan2(sb - cb, sa - ca)
        a1 = math.atan2(eb - cb, ea - ca)
        if clockwise:
            sweep = -((a0 - a1) % (2 * math.pi))
            if sweep == 0.0 or (ea == sa and eb == sb):
                sweep = -2 * math.pi
            sweep -= 2 * math.pi * (turns - 1)
        else:
            sweep = (a1 - a0) % (2 * math.pi)
            if sweep == 0.0 or (ea == sa and eb == sb):
                sweep = 2 * math.pi
            sweep += 2 * math.pi * (turns - 1)
        n = _chords(max(r0, r1), abs(sweep), self.tol)
        if abs(sweep) >= 2 * math.pi:
            n = max(n, 2)
        if self.count + n > MAX_MOVES:
            raise _Bad(
                f"{name} needs {n:,} chords at arc_tolerance {self.tol:g}: more than "
                f"{MAX_MOVES:,} moves, the limit of one program"
            )
        t = np.arange(n + 1) / n
        ang = a0 + sweep * t
        rad = r0 + (r1 - r0) * t
        pts = np.empty((n + 1, 6))
        sv, ev = np.asarray(start), np.asarray(end)
        pts[:] = sv + (ev - sv) * t[:, None]  # the normal axis and A B C: linear
        pts[:, a] = ca + rad * np.cos(ang)
        pts[:, b] = cb + rad * np.sin(ang)
        pts[0] = sv
        pts[-1] = ev
        both = np.empty((n, 12))
        both[:, :3], both[:, 3:6] = pts[:-1, :3], pts[1:, :3]
        both[:, 6:9], both[:, 9:] = pts[:-1, 3:], pts[1:, 3:]
        self.buf += both[:, :6].ravel().tolist()
        if self.rotary:
            self.abc.extend(both[:, 6:].ravel().tolist())
        length = math.hypot(abs(sweep) * (r0 + r1) / 2, end[c] - start[c])
        turn = max(abs(end[k] - start[k]) for k in (3, 4, 5))
        speed, dt = self.timing(length, turn)
        self.speeds += [speed] * n
        self.durations += [dt / n] * n
        self.lines += [self.number] * n
        self.rapid += [False] * n
        self.count += n
        if not self.units_given and self.warn_line is None:
            self.warn_line = self.number
        self.pos = end

    def cycle(
        self, code: int, was: int | None, axes: dict[str, float], w: dict[str, float]
    ) -> None:
        name = f"G{code // 10}"
        if self.inverse:
            raise _Bad(f"{name}: canned cycles cannot run in inverse time (G93)")
        if self.feed <= 0:
            raise _Bad(f"{name} with a zero feed (F0 or no F yet): LinuxCNC refuses it")
        if any(c in axes for c in "ABC"):
            raise _Bad(f"{name}: rotary axis words are not allowed in a canned cycle")
        first = was != code
        a, b, c = _PLANES[self.plane]
        la, lb, lc = _AXES[a], _AXES[b], _AXES[c]
        unit = INCH if self.inch else 1.0
        if "R" in w:
            r_raw = w["R"]
        elif not first:
            r_raw = self.cycle_r
        else:
            raise _Bad(f"{name} needs an R word (the retract plane)")
        if lc in axes:
            z_raw = axes[lc]
        elif not first:
            z_raw = self.cycle_z
        else:
            raise _Bad(f"{name} needs a {lc} word (the bottom of the cycle)")
        reps = w.get("L", 1.0)
        if reps != round(reps) or reps < 1:
            raise _Bad(f"{name}: L (repeats) must be a positive integer")
        off = self.off
        cur_c = self.pos[c] - off[c]
        if self.cycle_il is None:
            self.cycle_il = cur_c
        old_c = self.cycle_il
        pa, pb = self.pos[a] - off[a], self.pos[b] - off[b]
        if self.absolute:
            r = r_raw * unit
            cc = z_raw * unit
            da = db = 0.0
            aa = axes[la] * unit if la in axes else pa
            bb = axes[lb] * unit if lb in axes else pb
        else:
            da = axes.get(la, 0.0) * unit
            db = axes.get(lb, 0.0) * unit
            r = r_raw * unit + old_c
            cc = r + z_raw * unit
            aa, bb = pa, pb
        if r < cc:
            raise _Bad(f"{name}: R ({_fmt(r / unit)}) is below {lc} ({_fmt(cc / unit)})")
        q = self.cycle_q
        p = self.cycle_p
        if code in (730, 830):
            if "Q" in w:
                q = w["Q"]
            elif first:
                raise _Bad(f"{name} needs a Q word (the peck)")
            if q <= 0:
                raise _Bad(f"{name}: Q must be > 0")
            self.cycle_q = q
        if code in (820, 860, 890):
            if "P" in w:
                p = w["P"]
            elif first:
                raise _Bad(f"{name} needs a P word (the dwell)")
            self.cycle_p = p
        if code == 870:
            for x in ("I", "J", "K"):
                if x not in w and first:
                    raise _Bad("G87 needs I, J and K words")
            self.cycle_i = w.get("I", self.cycle_i)
            self.cycle_j = w.get("J", self.cycle_j)
            self.cycle_k = w.get("K", self.cycle_k)
        peck = w["D"] * unit if "D" in w else _PECK[self.inch] * unit

        def go(u: float, v: float, h: float, rapid: bool) -> None:
            end = list(self.pos)
            end[a], end[b], end[c] = u + off[a], v + off[b], h + off[c]
            self.move_to(end, rapid)

        if old_c < r:
            go(pa, pb, r, True)
            old_c = cur_c = r
        clear = r if self.retract_r else old_c
        step = self.polar_step
        for rep in range(int(reps)):
            aa += da
            bb += db
            if step is not None:
                if aa == 0 and bb == 0:
                    raise _Bad("incremental polar coordinates (@ ^) from the XY zero")
                radius = math.hypot(aa, bb) + step[0]
                theta = math.atan2(bb, aa) + step[1]
                aa, bb = radius * math.cos(theta), radius * math.sin(theta)
            if rep == 0 and cur_c > r:
                go(aa, bb, cur_c, True)
                go(aa, bb, r, True)
            else:
                go(aa, bb, clear, True)
                if clear > r:
                    go(aa, bb, r, True)
            if code in (810, 820, 860):
                go(aa, bb, cc, False)
                go(aa, bb, clear, True)
            elif code in (730, 830):
                depth = r - q
                while depth > cc:
                    go(aa, bb, depth, False)
                    if code == 830:
                        go(aa, bb, r, True)
                    go(aa, bb, depth + peck, True)
                    depth -= q
                    if self.count >= MAX_MOVES:
                        raise _Bad(f"more than {MAX_MOVES:,} moves: the limit of one program")
                go(aa, bb, cc, False)
                go(aa, bb, clear, True)
            elif code in (740, 840, 890):
                go(aa, bb, cc, False)
                go(aa, bb, clear, False)
            elif code == 850:
                go(aa, bb, cc, False)
                go(aa, bb, r, False)
                go(aa, bb, clear, True)
            else:  # G87, back boring
                oa, ob = aa + self.cycle_i * unit, bb + self.cycle_j * unit
                mid = cc + self.cycle_k * unit if not self.absolute else self.cycle_k * unit
                go(oa, ob, r, True)
                go(oa, ob, cc, True)
                go(aa, bb, cc, True)
                go(aa, bb, mid, False)
                go(aa, bb, cc, False)
                go(oa, ob, cc, True)
                go(oa, ob, clear, True)
                go(aa, bb, clear, True)
        self.cycle_r = r_raw
        self.cycle_z = z_raw

    # -- result ------------------------------------------------------------------------
    def moves(self, rotary_seq: str) -> Moves:
        self.xyz.extend(self.buf)
        self.buf.clear()
        n = self.count
        flat = np.frombuffer(self.xyz, dtype=float).reshape(n, 6) if n else np.zeros((0, 6))
        start_q = end_q = None
        if self.rotary and n:
            angles = np.frombuffer(self.abc, dtype=float).reshape(n, 6)
            from scipy.spatial.transform import Rotation  # only a program that turns needs it

            start_q = Rotation.from_euler(rotary_seq, angles[:, :3], degrees=True).as_quat()
            end_q = Rotation.from_euler(rotary_seq, angles[:, 3:], degrees=True).as_quat()
        elif self.rotary:
            start_q = end_q = np.zeros((0, 4))
        return Moves(
            np.array(flat[:, :3]),
            np.array(flat[:, 3:]),
            np.asarray(self.speeds, dtype=float),
            np.asarray(self.lines, dtype=np.int64),
            np.asarray(self.rapid, dtype=bool),
            self.label,
            start_q,
            end_q,
            np.asarray(self.durations, dtype=float),
        )


_SEQ = re.compile(r"[xyz]{3}|[XYZ]{3}")


def read_gcode(
    text: str,
    label: str,
    *,
    arc_tolerance: float = 0.01,
    rotary_seq: str = "xyz",
    home: Sequence[float] | None = None,
) -> Moves:
    """Interpret a G-code program as LinuxCNC does, into straight moves.

    The tool starts at the file's zero, in G17 G21 G90 G91.1 G94 G98, no
    motion mode, a zero feed and A = B = C = 0.  Moves of zero length that do
    not turn are dropped.  Lengths and feeds under G20 are converted to
    millimetres; ``arc_tolerance`` is in those units.  An arc becomes the
    fewest equal-angle chords whose sagitta is at most ``arc_tolerance``;
    the normal axis and A B C vary linearly along them.  ``home`` is the
    G28/G30 position (machine coordinates, in the units in force at the
    G28/G30 line).  A program that moves before any G20/G21 is read in
    millimetres, with one :class:`GcodeWarning`.

    Returns
    -------
    Moves
        With ``durations`` (NaN for G0), and ``start_quat``/``end_quat``
        when the program has an A, B or C word.

    Examples
    --------
    >>> m = read_gcode("G21 G90\\nG1 X10 F600\\nG0 Z5", "p.ngc")
    >>> m.ends.tolist(), m.speeds.tolist(), m.names(), m.durations.tolist()
    ([[10.0, 0.0, 0.0], [10.0, 0.0, 5.0]], [10.0, nan], ['p.ngc:2', 'p.ngc:3'], [1.0, nan])
    """
    if not (math.isfinite(arc_tolerance) and arc_tolerance > 0):
        raise ProblemError("arc_tolerance", "must be a finite number > 0")
    if not _SEQ.fullmatch(rotary_seq):
        raise ProblemError("rotary_seq", 'expected three of x, y, z (or X, Y, Z), e.g. "xyz"')
    lines = text.removeprefix("\ufeff").splitlines()
    interp = _Interp(lines, label, arc_tolerance, home)
    # A program with loops keeps its parsed lines: up to 10^5 small objects
    # that the cyclic garbage collector would walk again and again, for
    # nothing (they hold no cycles).
    collecting = gc.isenabled()
    gc.disable()
    try:
        interp.run()
    finally:
        if collecting:
            gc.enable()
    if interp.warn_line is not None:
        warnings.warn(
            f"{label}:{interp.warn_line}: no G20/G21 before the first move; "
            "read in millimetres (G21)",
            GcodeWarning,
            stacklevel=2,
        )
    return interp.moves(rotary_seq)
