"""The ``[[sweep]]`` tables of a problem file: which numbers to vary, over which values.

::

    [[sweep]]
    key = "robot.base_pairs.half_spacing_deg"   # a dotted path to a number of the file
    values = [5, 10, 15, 20, 25]                # or: from = 5, to = 25, steps = 5

A key walks the parsed document: a table by its key, an array (of tables
or of numbers) by an index counted from 1 (``"constraint.2.max"``,
``"trajectory.1.origin.3"``), and ends on a number written in the file.  The
grid is the product of the tables' values, the last table's varying
fastest (:func:`itertools.product`'s order); grid point ``k`` counts from 0.

Nothing here imports the loader: :func:`gough_design.load.parse_problem`
calls :func:`parse_sweeps` to refuse a bad ``[[sweep]]`` table in any
command, and :mod:`gough_design.sweep` writes the values in
(:func:`write_values`) and loads each grid point's problem.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ProblemError
from .tables import keys as _keys
from .tables import number as _number
from .tables import tables as _tables

__all__ = ["Axis", "grid_size", "grid_values", "parse_sweeps", "write_values"]

_SWEEP = {"key", "values", "from", "to", "steps"}

#: The most grid points one sweep may have (a grid larger than this is surely a typo).
MAX_GRID = 10**7


@dataclass(frozen=True)
class Axis:
    """One swept number: its dotted key, the path it walks, and its values.

    Attributes
    ----------
    key : str
        As written (``"constraint.2.max"``).
    path : tuple of str or int
        Table keys and array positions counted from 0 (``("constraint", 1, "max")``).
    values : tuple of float or int
        Ints when the file's number is an integer and every value is whole
        (``steps``-like keys stay integers).
    """

    key: str
    path: tuple[str | int, ...]
    values: tuple[float | int, ...]


def parse_sweeps(data: Mapping[str, Any]) -> tuple[Axis, ...]:
    """Every ``[[sweep]]`` table of ``data``, each key checked against ``data`` itself.

    Raises
    ------
    ProblemError
        Named ``sweep[i].key`` (no such number in the file, an index out of
        range, a key swept twice) or ``sweep[i].values`` / ``.from`` / ...

    Examples
    --------
    >>> doc = {"constraint": [{"kind": "leg_velocity", "max": 0.3}],
    ...        "sweep": [{"key": "constraint.1.max", "from": 0.2, "to": 0.4, "steps": 3}]}
    >>> parse_sweeps(doc)[0].values
    (0.2, 0.3, 0.4)
    >>> parse_sweeps({"constraint": [{"max": 0.3}], "sweep": [{"key": "constraint.2.max",
    ...                                                    "values": [1]}]})
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: sweep[1].key: 'constraint.2.max': index 2 out of range \
(constraint has 1 entry)
    """
    axes: list[Axis] = []
    for i, t in enumerate(_tables(data, "sweep"), start=1):
        where = f"sweep[{i}]"
        _keys(t, _SWEEP, where)
        if "key" not in t:
            raise ProblemError(f"{where}.key", "missing required key")
        key = t["key"]
        if not isinstance(key, str) or not key:
            raise ProblemError(f"{where}.key", 'expected a dotted key such as "constraint.1.max"')
        path, original = resolve(data, key, f"{where}.key")
        for j, other in enumerate(axes, start=1):
            if other.path == path:
                raise ProblemError(f"{where}.key", f"{key!r} is swept already by sweep[{j}]")
        values = _values(t, where)
        whole = all(float(v).is_integer() and abs(v) < 2**53 for v in values)
        if type(original) is int and whole:
            values = [int(v) for v in values]
        axes.append(Axis(key, path, tuple(values)))
    if axes and grid_size(axes) > MAX_GRID:
        raise ProblemError("sweep", f"{grid_size(axes)} grid points; at most {MAX_GRID}")
    return tuple(axes)


def _values(t: Mapping[str, Any], where: str) -> list[float]:
    if "values" in t:
        for other in ("from", "to", "steps"):
            if other in t:
                raise ProblemError(f"{where}.{other}", "give values or from/to/steps, not both")
        raw = t["values"]
        if not isinstance(raw, list) or not raw:
            raise ProblemError(f"{where}.values", "expected a list of at least one number")
        return [_number(v, f"{where}.values[{k}]") for k, v in enumerate(raw, start=1)]
    for name in ("from", "to", "steps"):
        if name not in t:
            raise ProblemError(f"{where}.{name}", "missing required key (or give values)")
    lo = _number(t["from"], f"{where}.from")
    hi = _number(t["to"], f"{where}.to")
    steps = t["steps"]
    if type(steps) is not int or steps < 1:
        raise ProblemError(f"{where}.steps", "expected a whole number >= 1")
    if steps == 1 and lo != hi:
        raise ProblemError(f"{where}.steps", "1 step from one value to another; give steps >= 2")
    if steps > MAX_GRID:
        raise ProblemError(f"{where}.steps", f"at most {MAX_GRID}")
    return _grid(lo, hi, steps)


def _grid(lo: float, hi: float, steps: int) -> list[float]:
    """``steps`` values from ``lo`` to ``hi`` evenly, without float noise.

    ``lo + (hi - lo) * k / (steps - 1)``, rounded to 12 significant digits
    (the decimal a designer meant: ``0.36``, not ``0.36000000000000004``), unless
    rounding would make two values equal (steps finer than that); the ends are
    ``lo`` and ``hi`` exactly.

    >>> _grid(0.2, 0.4, 3), _grid(1.0, 1.0 + 1e-13, 3)[1] > 1.0, _grid(5, 5, 1)
    ([0.2, 0.3, 0.4], True, [5.0])
    """
    if steps == 1:
        return [float(lo)]
    exact = [lo + (hi - lo) * k / (steps - 1) for k in range(steps)]
    exact[0], exact[-1] = lo, hi
    rounded = [float(f"{v:.12g}") for v in exact]
    rounded[0], rounded[-1] = lo, hi
    steps_of = np.diff(rounded)
    if (np.all(steps_of > 0) or np.all(steps_of < 0)) if lo != hi else True:
        return [float(v) for v in rounded]
    return [float(v) for v in exact]


def resolve(data: Any, key: str, where: str) -> tuple[tuple[str | int, ...], float | int]:
    """The path of a dotted key through ``data`` and the number it ends on.

    Examples
    --------
    >>> resolve({"trajectory": [{"origin": [0, 0, 1.5]}]}, "trajectory.1.origin.3", "k")
    (('trajectory', 0, 'origin', 2), 1.5)
    >>> resolve({"robot": {"planes": "shared"}}, "robot.planes", "k")
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: k: 'robot.planes' is not a number (a string in the file)
    """
    parts = key.split(".")
    if parts[0] == "sweep":
        raise ProblemError(where, f"{key!r}: the sweep cannot sweep itself")
    path: list[str | int] = []
    node = data
    walked: list[str] = []
    for part in parts:
        here = ".".join(walked) or "the file"
        if isinstance(node, Mapping):
            if part not in node:
                raise ProblemError(where, f"{key!r}: no key {part!r} in {here}")
            path.append(part)
            node = node[part]
        elif isinstance(node, list):
            if not part.isdigit():
                raise ProblemError(
                    where, f"{key!r}: {here} is an array; expected an index from 1, got {part!r}"
                )
            k = int(part)
            if not 1 <= k <= len(node):
                entries = f"{len(node)} entr{'y' if len(node) == 1 else 'ies'}"
                raise ProblemError(where, f"{key!r}: index {k} out of range ({here} has {entries})")
            path.append(k - 1)
            node = node[k - 1]
        else:
            raise ProblemError(where, f"{key!r}: {here} is a number; nothing lies below it")
        walked.append(part)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ProblemError(where, f"{key!r} is not a number ({_kind(node)} in the file)")
    return tuple(path), node


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "true or false"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, Mapping):
        return "a table"
    return f"a {type(value).__name__}"


def grid_size(axes: Sequence[Axis]) -> int:
    """The number of grid points: the product of the axes' value counts."""
    return math.prod(len(a.values) for a in axes)


def grid_values(axes: Sequence[Axis], index: int) -> tuple[float | int, ...]:
    """The values of grid point ``index`` (from 0), the last axis varying fastest.

    Examples
    --------
    >>> axes = [Axis("a", ("a",), (1, 2)), Axis("b", ("b",), (10, 20, 30))]
    >>> [grid_values(axes, k) for k in (0, 1, 3, 5)]
    [(1, 10), (1, 20), (2, 10), (2, 30)]
    """
    if not 0 <= index < grid_size(axes):
        raise IndexError(index)
    out: list[float | int] = []
    for axis in reversed(axes):
        index, k = divmod(index, len(axis.values))
        out.append(axis.values[k])
    return tuple(reversed(out))


def write_values(
    data: Mapping[str, Any], axes: Sequence[Axis], values: Sequence[float | int]
) -> dict[str, Any]:
    """``data`` with each axis's number replaced by its value; ``data`` is not changed.

    Only the tables and arrays on the axes' paths are copied (a long
    ``[[segment]]`` list is shared, not copied).  The ``[[sweep]]`` tables
    are dropped: the result is the plain problem of one grid point.

    Examples
    --------
    >>> doc = {"constraint": [{"max": 0.3}], "plane": {"R1": [0, 2]}}
    >>> axes = [Axis("constraint.1.max", ("constraint", 0, "max"), (0.1,))]
    >>> write_values(doc, axes, [0.1]), doc["constraint"][0]["max"]
    ({'constraint': [{'max': 0.1}], 'plane': {'R1': [0, 2]}}, 0.3)
    """
    out: dict[str, Any] = {k: v for k, v in data.items() if k != "sweep"}
    for axis, value in zip(axes, values, strict=True):
        node: Any = out
        for step in axis.path[:-1]:
            child = node[step]
            copy = dict(child) if isinstance(child, Mapping) else list(child)
            node[step] = copy
            node = copy
        node[axis.path[-1]] = value
    return out
