"""The loader's table helpers: the shapes and types of a problem file's tables.

Each reads one key of a parsed TOML table and raises a
:class:`~gough_design.errors.ProblemError` naming it the way the file does
(``constraint[2].max``).  The values themselves are checked by the
dataclasses (:mod:`gough_design.values`).  Shared by :mod:`gough_design.load`
and the constraint kinds' ``from_table``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Set
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError

__all__ = [
    "build",
    "count",
    "floats",
    "keys",
    "list_of",
    "number",
    "numbers",
    "per_leg_numbers",
    "required",
    "table",
    "tables",
]

_T = TypeVar("_T")


def count(n: int, what: str) -> str:
    """``n`` and ``what``, plural when ``n != 1``."""
    return f"{n} {what}" + ("" if n == 1 else "s")


def build(make: Callable[[], _T], where: str, prefix: str = "") -> _T:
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


def keys(t: Mapping[str, Any], allowed: Set[str], where: str) -> None:
    """Refuse a key of ``t`` not in ``allowed``, listing the valid ones."""
    for key in t:
        if key not in allowed:
            name = f"{where}.{key}" if where else key
            what = "section" if isinstance(t[key], (dict, list)) and not where else "key"
            valid = ", ".join(sorted(allowed))
            raise ProblemError(name, f"unknown {what}; expected one of {valid}")


def required(t: Mapping[str, Any], key: str, where: str) -> Any:
    """``t[key]``, or the error that it is missing."""
    if key not in t:
        raise ProblemError(f"{where}.{key}", "missing required key")
    return t[key]


def table(data: Mapping[str, Any], key: str, *, required: bool) -> Mapping[str, Any]:
    """The table ``data[key]`` (``{}`` if absent and not ``required``)."""
    if key not in data:
        if required:
            raise ProblemError(key, f"missing required section [{key}]")
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise ProblemError(key, f"expected a table [{key}]")
    return value


def tables(data: Mapping[str, Any], key: str) -> list[Mapping[str, Any]]:
    """The array of tables ``data[key]`` (``[]`` if absent)."""
    value = data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ProblemError(key, f"expected an array of tables [[{key}]]")
    return value


def list_of(value: Any, key: str) -> list[Any]:
    """``value`` if it is a list."""
    if not isinstance(value, list):
        raise ProblemError(key, f"expected a list, got {type(value).__name__}")
    return value


def number(value: Any, key: str) -> float:
    """A TOML number (not a boolean) as a finite float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError(key, f"expected a number, got {type(value).__name__}")
    try:
        result = float(value)
    except OverflowError:  # an integer beyond the largest float
        raise ProblemError(key, "number too large for a floating-point number") from None
    if not math.isfinite(result):
        raise ProblemError(key, "NaN or infinite number")
    return result


def floats(numbers: float | list[float] | list[list[float]]) -> NDArray[np.float64]:
    """Numbers as a float array."""
    # The dataclasses store arrays; they would convert lists themselves, but
    # their fields are typed as the arrays they hold.
    return np.asarray(numbers, dtype=float)


def numbers(value: Any, key: str, *, length: int | None) -> list[float]:
    """A list of numbers: exactly ``length`` of them, or (``None``) at least one."""
    items = list_of(value, key)
    if length is not None and len(items) != length:
        raise ProblemError(key, f"expected {length} numbers, got {len(items)}")
    if length is None and not items:
        raise ProblemError(key, "expected at least one number")
    return [number(v, f"{key}[{i}]") for i, v in enumerate(items, start=1)]


def per_leg_numbers(value: Any, key: str, legs: int) -> list[float]:
    """One number for every leg, or a list of one or one per leg (``legs`` of them).

    The form of a per-leg bound (``leg_velocity``'s and ``leg_stroke``'s
    ``max``); the values themselves are the dataclass's to check.

    Examples
    --------
    >>> per_leg_numbers(0.5, "constraint[1].max", 6), per_leg_numbers([1, 2, 3], "max", 3)
    ([0.5], [1.0, 2.0, 3.0])
    >>> per_leg_numbers([1, 2], "max", 6)
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: max: 2 bounds for 6 legs; give one or one per leg
    """
    if not isinstance(value, list):
        return [number(value, key)]
    values = numbers(value, key, length=None)
    if len(values) not in (1, legs):
        raise ProblemError(key, f"{len(values)} bounds for {legs} legs; give one or one per leg")
    return values
