"""One source for checking the values of a problem: real, finite, bounded, signed.

Every dataclass of :mod:`gough_design.problem` and of the constraint kinds
checks its values here; a rejection is a
:class:`~gough_design.errors.ProblemError` naming the key.  (The loader
checks the *shapes and types* of a file's tables, :mod:`gough_design.tables`.)

Examples
--------
>>> require_positive(0.5, "max")
0.5
>>> require_positive(0, "max", "speed bound must be > 0")
Traceback (most recent call last):
...
gough_design.errors.ProblemError: max: speed bound must be > 0
>>> require_nonnegative(float("nan"), "speed")
Traceback (most recent call last):
...
gough_design.errors.ProblemError: speed: NaN or infinite number
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._types import Vec
from .errors import ProblemError

__all__ = [
    "MAX_MAGNITUDE",
    "check_reals",
    "per_leg",
    "positive_reals",
    "real",
    "reals",
    "require_nonnegative",
    "require_positive",
    "row_norms",
    "unit_rows",
    "vector",
]


#: Largest magnitude of a length, speed or angle (every number but a direction's
#: components, which are normalised): a product of four such numbers stays finite.
MAX_MAGNITUDE = 1e100


#: A unit vector's component below this is zero (``unit_rows``): 2^-60, far below
#: the 2^-53 spacing of doubles next to 1.
NEGLIGIBLE = 2.0**-60


def type_name(value: object) -> str:
    """The name of a value's type as a message gives it (``bool`` for NumPy's too)."""
    return "bool" if isinstance(value, (bool, np.bool_)) else type(value).__name__


def check_reals(value: object, key: str) -> None:
    """Raise unless ``value`` is a real number or (nested) sequence/array of them.

    Booleans, strings, ``None`` and other objects are refused with the message a
    problem file gets (``expected a number, got str``); NumPy would quietly
    convert ``"0.65"`` or ``True``.
    """
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return
        if value.dtype.kind != "O":
            kind = {"b": "bool", "U": "str", "S": "bytes"}.get(value.dtype.kind, str(value.dtype))
            raise ProblemError(key, f"expected a number, got {kind}")
        items: Sequence[object] = list(value.flat)
    elif isinstance(value, (list, tuple)):
        items = value
    elif isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ProblemError(key, f"expected a number, got {type_name(value)}")
    elif isinstance(value, np.complexfloating):
        raise ProblemError(key, f"expected a number, got {type_name(value)}")
    else:
        return
    for item in items:
        check_reals(item, key)


def reals(value: object, key: str, *, limit: bool = True) -> Vec:
    """``value`` as a float array: real numbers only, finite, and (``limit``) at
    most :data:`MAX_MAGNITUDE` in magnitude."""
    check_reals(value, key)
    try:
        arr = np.asarray(value, dtype=float)
    except OverflowError:  # a Python int beyond the largest float
        raise ProblemError(key, "number too large (magnitude above 1e100)") from None
    except ValueError as exc:  # ragged nesting
        raise ProblemError(key, f"expected numbers of a regular shape ({exc})") from None
    if not np.all(np.isfinite(arr)):
        raise ProblemError(key, "NaN or infinite number")
    if limit and np.any(np.abs(arr) > MAX_MAGNITUDE):
        raise ProblemError(key, "number too large (magnitude above 1e100)")
    return arr


def real(value: object, key: str, *, limit: bool = True) -> float:
    """One real number, finite and (``limit``) at most :data:`MAX_MAGNITUDE` in magnitude."""
    arr = reals(value, key, limit=limit)
    if arr.ndim != 0:
        raise ProblemError(key, f"expected a number, got {type_name(value)}")
    return float(arr)


def require_positive(
    value: object, key: str, message: str = "must be > 0", *, limit: bool = True
) -> float:
    """One real number (as :func:`real`) that is > 0; else ``message`` for ``key``."""
    number = real(value, key, limit=limit)
    if not number > 0:
        raise ProblemError(key, message)
    return number


def require_nonnegative(value: object, key: str, message: str = "cannot be negative") -> float:
    """One real number (as :func:`real`) that is >= 0; else ``message`` for ``key``."""
    number = real(value, key)
    if number < 0:
        raise ProblemError(key, message)
    return number


def positive_reals(value: object, key: str, message: str = "must be > 0") -> Vec:
    """One number or a list of them (a 1-d array, at least one), each > 0 (as :func:`reals`)."""
    arr = np.atleast_1d(reals(value, key))
    if arr.ndim != 1 or arr.size < 1:
        raise ProblemError(key, "expected a number or one number per leg")
    if np.any(arr <= 0):
        raise ProblemError(key, message)
    return arr


def unit_rows(arr: Vec) -> tuple[Vec, Vec]:
    """Rows of ``arr`` (n, 3) scaled to length 1 without overflow or underflow.

    Each row is first divided by its largest absolute component, so that
    components of 1e300 or 1e-320 normalise as exactly as those of 1.  A unit
    component below :data:`NEGLIGIBLE` (``[1, 1e-308, 0]``, or the sine of an
    angle of 1e-308 degrees) is zero: it changes nothing a double can hold next
    to the others, and divided by, it would overflow.  Returns ``(units, ok)``:
    ``ok[i]`` is false for a row that is zero.

    Examples
    --------
    >>> units, ok = unit_rows(np.array([[3e300, 4e300, 0.0], [0.0, 0.0, 0.0]]))
    >>> units[0].round(12).tolist(), ok.tolist()
    ([0.6, 0.8, 0.0], [True, False])
    >>> unit_rows(np.array([[1.0, 1e-308, 0.0]]))[0].tolist()
    [[1.0, 0.0, 0.0]]
    """
    big = np.max(np.abs(arr), axis=-1, keepdims=True)
    ok = big[..., 0] > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = np.where(big > 0, arr / np.where(big > 0, big, 1.0), 0.0)
        norms = np.linalg.norm(scaled, axis=-1, keepdims=True)
        units = np.where(norms > 0, scaled / np.where(norms > 0, norms, 1.0), 0.0)
    units = np.where(np.abs(units) < NEGLIGIBLE, 0.0, units)
    return units, ok & np.all(np.isfinite(units), axis=-1)


def row_norms(arr: Vec) -> Vec:
    """Lengths of the rows of ``arr`` (n, 3) without overflow or underflow.

    ``np.linalg.norm`` squares first: a row of 1e-200 has length 0 there, 1e200 infinity.

    Examples
    --------
    >>> row_norms(np.array([[0.0, 3e-200, 4e-200], [0.0, 0.0, 0.0]])).tolist()
    [5e-200, 0.0]
    """
    big = np.max(np.abs(arr), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = arr / np.where(big > 0, big, 1.0)[..., None]
    return np.asarray(big * np.linalg.norm(scaled, axis=-1), dtype=float)


def vector(value: object, key: str, *, nonzero: bool = False, limit: bool = True) -> Vec:
    """Three real numbers (as :func:`reals`), read-only; ``nonzero``: not all zero."""
    arr = _plain_vector(value, limit)
    if arr is None:  # not three plain finite floats: the full checks, and their messages
        arr = reals(value, key, limit=limit)
    if arr.shape != (3,):
        raise ProblemError(key, f"expected a vector of three numbers, got shape {arr.shape}")
    if nonzero and not np.any(arr):
        raise ProblemError(key, "zero vector")
    arr.setflags(write=False)
    return arr


def _plain_vector(value: object, limit: bool) -> Vec | None:
    """``value`` as :func:`reals` returns it when it is plainly three good floats, else None.

    A float array of shape (3,) (itself, as ``np.asarray`` gives it) or a list
    or tuple of three Python floats or ints, finite and within the limit: the
    checks in Python's floats, 1 us where :func:`reals`'s take 15 (a segment
    built alone checks three vectors; a path has 10^5 segments).
    """
    arr: Vec
    if type(value) is np.ndarray:  # not a subclass: a matrix or masked array takes the checks
        if value.dtype != np.float64 or value.shape != (3,):
            return None
        arr = value
    elif type(value) is list or type(value) is tuple:
        if len(value) != 3 or not all(type(x) is float or type(x) is int for x in value):
            return None
        try:
            arr = np.array(value, dtype=float)
        except OverflowError:
            return None
    else:
        return None
    top = MAX_MAGNITUDE if limit else _LARGEST
    x, y, z = arr.tolist()
    if not (abs(x) <= top and abs(y) <= top and abs(z) <= top):  # NaN fails too
        return None
    return arr


_LARGEST = float(np.finfo(float).max)


def per_leg(value: float | Sequence[float], legs: int, name: str) -> Vec:
    """A design coordinate as one value per leg (one value is for every leg).

    Used by ``check`` and ``verify`` for ``R1`` and ``r1``.

    Examples
    --------
    >>> per_leg(0.5, 3, "R1").tolist()
    [0.5, 0.5, 0.5]
    >>> per_leg([1, 2], 3, "r1")
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: r1: give one value or one per leg (3)
    """
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or arr.size not in (1, legs):
        raise ProblemError(name, f"give one value or one per leg ({legs})")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(name, "NaN or infinite number")
    return np.broadcast_to(arr, (legs,)).copy()
