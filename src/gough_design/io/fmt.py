"""Numbers and poses in words: the one formatter of each that every output uses.

Numbers: :func:`significant` (no exponent for everyday sizes: areas, the
report's values) and :func:`number` (``:.Ng``, short and fixed width: the
terminal tables).  Poses: :func:`pose`, a ``check`` pose record
(``{"segment": k, "lambda": t, ["name": s], ["orientation": o]}`` or
``{"box": k, "point": [x, y, z]}``) in one of three :data:`POSE_STYLES`.

Nothing here imports more than :mod:`math`: ``check`` formats its table with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["POSE_STYLES", "number", "pose", "significant"]


def significant(
    x: float | None, digits: int = 4, *, trim: bool = False, infinite: str | None = None
) -> str:
    """``x`` to about ``digits`` significant digits, without an exponent where it reads
    better: 100046 -> "100046" (``:.4g`` would print "1e+05"), 0.63452 -> "0.6345".

    The integer part is always whole; an exponent only below 1e-4 or from 1e9.

    Parameters
    ----------
    x : float or None
        The number; ``None`` means no finite value (an infinite or absent end).
    digits : int
        Significant digits (fewer for a large integer part, which stays whole).
    trim : bool
        Drop trailing zeros (and a trailing point), and write a zero as ``0``
        whatever its sign: the report's style.
    infinite : str, optional
        The word for ``None``, an infinity or NaN; by default Python's
        ``inf``, ``-inf``, ``nan`` (``None`` then needs the word).

    Examples
    --------
    >>> significant(100046.3), significant(0.634519), significant(0.0), significant(3e-9)
    ('100046', '0.6345', '0', '3e-09')
    >>> significant(0.5), significant(0.5, 3, trim=True), significant(1173.49, 3, trim=True)
    ('0.5000', '0.5', '1173')
    >>> significant(float("inf")), significant(None, infinite="infinite")
    ('inf', 'infinite')
    """
    if x is None or not math.isfinite(x):
        if infinite is not None:
            return infinite
        if x is None:
            raise TypeError("significant(None) needs the word for it: infinite=...")
        return f"{x:g}"
    if x == 0:
        return "0" if trim else f"{x:g}"
    magnitude = math.floor(math.log10(abs(x)))
    if not -4 <= magnitude < 9:
        return f"{x:.{digits}g}"
    text = f"{x:.{max(0, digits - 1 - magnitude)}f}"
    return text.rstrip("0").rstrip(".") if trim and "." in text else text


def number(x: float | None, digits: int = 4, infinite: str = "-") -> str:
    """``x`` to ``digits`` significant digits (``:.Ng``); ``None`` (an infinite or absent
    end) is ``infinite``.

    Examples
    --------
    >>> number(2 / 3), number(2 / 3, 10), number(None), number(None, infinite="-inf")
    ('0.6667', '0.6666666667', '-', '-inf')
    >>> number(123456.0), number(123456.0, 6)
    ('1.235e+05', '123456')
    """
    return infinite if x is None else f"{x:.{digits}g}"


#: The pose styles: ``table`` for the terminal tables (``check``, ``verify``),
#: ``words`` for the report (where along a move, in per cent), ``compact`` for
#: the contract's cells (``nodes.csv``, ``best.json``: no commas inside).
POSE_STYLES = ("table", "words", "compact")


def pose(
    record: Mapping[str, Any] | None,
    number: Callable[[float], str] = number,
    *,
    style: str = "table",
) -> str:
    """A pose record in words; ``number`` writes its numbers (lambda, a point).

    ``table``: ``segment 3 (G1 line 12), lambda 0.5, at its end orientation``,
    ``box 1 at (0.1, 0, 1)``; any other record as ``key value, ...``; an empty
    one (or ``None``) as ``""``.
    ``words``: ``G1 line 12 (segment 3), at its end`` or ``segment 3, 25 % along``,
    a box as in ``table``.
    ``compact``: ``segment 3 lambda 0.5``, ``box 1 point (0.1 0 1)``.

    Examples
    --------
    >>> pose({"segment": 3, "lambda": 0.5, "name": "cut", "orientation": "end"})
    'segment 3 (cut), lambda 0.5, at its end orientation'
    >>> pose({"box": 1, "point": [0.1, 0.0, 1.0]}), pose(None)
    ('box 1 at (0.1, 0, 1)', '')
    >>> pose({"segment": 285, "lambda": 1.0, "name": "cue 285"}, style="words")
    'cue 285 (segment 285), at its end'
    >>> pose({"segment": 2, "lambda": 0.25}, style="words")
    'segment 2, 25 % along'
    >>> pose({"segment": 2, "lambda": 0.35}, lambda v: f"{v:.6g}", style="compact")
    'segment 2 lambda 0.35'
    >>> pose({"box": 1, "point": [0.1, 0.0, 1.0]}, lambda v: f"{v:.6g}", style="compact")
    'box 1 point (0.1 0 1)'
    """
    if style not in POSE_STYLES:
        raise ValueError(f"unknown pose style {style!r}; expected one of {', '.join(POSE_STYLES)}")
    if not record:
        return ""
    if "segment" in record:
        k, name = record["segment"], record.get("name")
        if style == "compact":
            return f"segment {k} lambda {number(record['lambda'])}"
        if style == "words":
            t = float(record.get("lambda", 0.0))
            at = "at its start" if t == 0 else "at its end" if t == 1 else f"{100 * t:.0f} % along"
            return f"{name} (segment {k}), {at}" if name else f"segment {k}, {at}"
        named = f" ({name})" if name is not None else ""
        turned = f", at its {record['orientation']} orientation" if "orientation" in record else ""
        return f"segment {k}{named}, lambda {number(record['lambda'])}{turned}"
    if "box" in record:
        if style == "compact":
            return f"box {record['box']} point ({' '.join(number(v) for v in record['point'])})"
        return f"box {record['box']} at ({', '.join(number(float(v)) for v in record['point'])})"
    return ", ".join(f"{k} {v}" for k, v in record.items())
