"""Vectorised interval arithmetic on numpy arrays, rounded outward.

An :class:`Interval` holds two float64 arrays of one shape, ``lo`` and
``hi``; every operation works element-wise on whole arrays, because the
certified engine evaluates thousands of boxes at once (``bench/
bench_intervals.py`` measures why: codac's per-box calls cost far more than
one numpy pass over a batch).

Rounding
--------
IEEE 754 ``+ - * / sqrt`` are correctly rounded (within half an ulp), so
moving each computed bound one float outward (``np.nextafter``) encloses the
exact result.  ``sin`` and ``cos`` come from the C library, which is not
correctly rounded; their bounds are widened by ``2**-52`` (two ulps of
values near one, more of smaller ones) and clipped to ``[-1, 1]``.

Conventions
-----------
* Plain floats and float arrays mixed into an operation are exact values.
* ``0 * inf`` inside a product counts as 0 (IEEE 1788: ``[0, 0] * entire =
  [0, 0]``).
* Division by an interval holding 0 gives the entire line ``[-inf, inf]``.
* :meth:`Interval.sqrt` is domain-restricted: it encloses ``sqrt`` over the
  non-negative part of its argument, and a wholly negative argument (empty
  domain) gives ``[0, 0]``.  Callers that need the argument to be positive
  prove it separately (the sliding robot's reachability).
* No operation produces NaN from finite inputs.

Examples
--------
>>> x = Interval(1.0, 2.0)
>>> y = x * x - x            # the dependency effect: [1 - 2, 4 - 1]
>>> float(y.lo) < -1.0 + 1e-15 and float(y.hi) > 3.0 - 1e-15
True
>>> z = Interval(0.1, 0.1) + 0.2          # 0.1 is not exact: outward rounding
>>> bool(z.lo < 0.30000000000000004 < z.hi or z.lo <= 0.3 <= z.hi)
True
>>> (Interval(1.0, 2.0) / Interval(-1.0, 1.0)).hi
array(inf)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._types import Array

__all__ = [
    "DEG",
    "Interval",
    "cos",
    "down",
    "sin",
    "sqr",
    "sqrt",
    "up",
]


_INF = np.inf
#: Half-width added to library sin/cos bounds (two ulps at 1).
_TRIG_SLACK = 2.0**-52
#: Beyond this |angle| (radians) sin/cos bounds are simply [-1, 1].
_TRIG_LARGE = 1.0e6
#: Safety margin, in periods, when deciding whether an extremum lies inside.
_PERIOD_SLACK = 1.0e-9


#: From this many elements on, :func:`up` and :func:`down` step on the bits (a few
#: numpy calls: faster than ``np.nextafter`` on large arrays, slower on small ones).
_BITS_FROM = 2048


def down(x: ArrayLike) -> Array:
    """The next float below ``x`` (element-wise): ``np.nextafter(x, -inf)``, bit for bit.

    Stepping below ``-max`` gives ``-inf`` (with numpy's overflow warning for
    a scalar; the engine's entry points silence it, ``np.errstate``).
    """
    a = np.asarray(x)
    if a.size < _BITS_FROM or a.dtype != np.float64:
        return np.nextafter(x, -_INF)
    # -(next float above -x): 0.0 - x is -x exactly, with -0 turned into +0.
    out = _step_up(0.0 - a)
    np.negative(out, out=out)
    return out


def up(x: ArrayLike) -> Array:
    """The next float above ``x`` (element-wise): ``np.nextafter(x, inf)``, bit for bit."""
    a = np.asarray(x)
    if a.size < _BITS_FROM or a.dtype != np.float64:
        return np.nextafter(x, _INF)
    return _step_up(a + 0.0)  # + 0.0: -0 becomes +0, whose next float is the same


def _step_up(y: Array) -> Array:
    """The next float above each of ``y`` (a new float64 array, no ``-0`` in it).

    On the bits: an IEEE double's integer image is monotone in its value for
    each sign, so one step up is ``+1`` for ``+0`` and the positives and
    ``-1`` for the negatives (``-inf`` steps to ``-max``).  ``+inf`` and NaN
    stay as they are.  Five times as fast as ``np.nextafter``, which the
    interval kernels call after every operation.
    """
    bits = y.view(np.int64)
    step = bits >> 63  # 0 for a positive, -1 for a negative
    step |= 1
    step += bits
    out: Array = step.view(np.float64)
    fixed = np.less(y, _INF)  # False at +inf and NaN
    if not fixed.all():
        out[~fixed] = y[~fixed]
    return out


def _lohi(x: Any) -> tuple[Any, Any]:
    if isinstance(x, Interval):
        return x.lo, x.hi
    return x, x


class Interval:
    """Closed intervals ``[lo, hi]``, element-wise over numpy arrays.

    Parameters
    ----------
    lo, hi : float or array
        Bounds, broadcast to one shape; ``hi`` defaults to ``lo`` (a point).
        They are not checked: ``lo <= hi`` is the caller's promise.

    Examples
    --------
    >>> import numpy as np
    >>> x = Interval(np.array([-1.0, 2.0]), np.array([3.0, 4.0]))
    >>> x.shape
    (2,)
    >>> (x * x).lo.tolist()          # a product of one interval with itself
    [-3.0000000000000004, 3.9999999999999996]
    >>> x.sqr().lo.tolist()          # sqr knows both factors are equal
    [0.0, 3.9999999999999996]
    """

    __slots__ = ("lo", "hi")
    # numpy defers to our reflected operators: ``array * Interval`` works.
    __array_ufunc__ = None

    def __init__(self, lo: ArrayLike, hi: ArrayLike | None = None) -> None:
        lo_a = np.asarray(lo, dtype=float)
        hi_a = lo_a if hi is None else np.asarray(hi, dtype=float)
        if lo_a.shape != hi_a.shape:
            lo_a, hi_a = np.broadcast_arrays(lo_a, hi_a)
        self.lo: Array = lo_a
        self.hi: Array = hi_a

    # --- structure -----------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.lo.shape)

    def __getitem__(self, index: Any) -> Interval:
        return Interval(self.lo[index], self.hi[index])

    def __repr__(self) -> str:
        return f"Interval({self.lo!r}, {self.hi!r})"

    @property
    def mid(self) -> Array:
        """A float inside the interval, the midpoint rounded (``lo`` or ``hi`` if infinite)."""
        with np.errstate(invalid="ignore", over="ignore"):
            m = 0.5 * self.lo + 0.5 * self.hi
        m = np.where(np.isfinite(m), m, np.where(np.isfinite(self.lo), self.lo, self.hi))
        return np.clip(m, self.lo, self.hi)

    @property
    def width(self) -> Array:
        """``hi - lo`` rounded up."""
        return up(self.hi - self.lo)

    @property
    def mag(self) -> Array:
        """``max |x|`` over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def contains(self, x: Array | float) -> NDArray[np.bool_]:
        """Whether ``x`` lies in the interval (element-wise)."""
        return np.asarray((self.lo <= x) & (x <= self.hi), dtype=bool)

    def intersect(self, other: Interval) -> Interval:
        """The intersection; the caller ensures both enclose the same quantity."""
        return Interval(np.maximum(self.lo, other.lo), np.minimum(self.hi, other.hi))

    # --- arithmetic ----------------------------------------------------------------

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __pos__(self) -> Interval:
        return self

    def __add__(self, other: Any) -> Interval:
        if not isinstance(other, (Interval, float, int, np.ndarray)):
            return NotImplemented
        olo, ohi = _lohi(other)
        with np.errstate(over="ignore", invalid="ignore"):
            return Interval(down(self.lo + olo), up(self.hi + ohi))

    __radd__ = __add__

    def __sub__(self, other: Any) -> Interval:
        if not isinstance(other, (Interval, float, int, np.ndarray)):
            return NotImplemented
        olo, ohi = _lohi(other)
        with np.errstate(over="ignore", invalid="ignore"):
            return Interval(down(self.lo - ohi), up(self.hi - olo))

    def __rsub__(self, other: Any) -> Interval:
        if not isinstance(other, (Interval, float, int, np.ndarray)):
            return NotImplemented
        olo, ohi = _lohi(other)
        with np.errstate(over="ignore", invalid="ignore"):
            return Interval(down(olo - self.hi), up(ohi - self.lo))

    def __mul__(self, other: Any) -> Interval:
        if isinstance(other, Interval):
            return _mul(self.lo, self.hi, other.lo, other.hi)
        if isinstance(other, (float, int, np.ndarray)):
            return _scale(self.lo, self.hi, other)
        return NotImplemented

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Interval:
        if isinstance(other, Interval):
            return _div(self.lo, self.hi, other.lo, other.hi)
        if isinstance(other, (float, int, np.ndarray)):
            return _div(self.lo, self.hi, other, other)
        return NotImplemented

    def __rtruediv__(self, other: Any) -> Interval:
        if not isinstance(other, (float, int, np.ndarray)):
            return NotImplemented
        return _div(other, other, self.lo, self.hi)

    def sqr(self) -> Interval:
        """``x**2``, knowing both factors are the same number."""
        with np.errstate(over="ignore", under="ignore"):
            l2 = self.lo * self.lo
            h2 = self.hi * self.hi
            hi = up(np.maximum(l2, h2))
            lo = np.where(self.lo > 0, l2, np.where(self.hi < 0, h2, 0.0))
            return Interval(np.maximum(down(lo), 0.0), hi)

    def sqrt(self) -> Interval:
        """``sqrt`` over the non-negative part (see the module notes)."""
        lo = np.sqrt(np.maximum(self.lo, 0.0))
        hi = np.sqrt(np.maximum(self.hi, 0.0))
        # sqrt(0) = 0 is exact: keep the empty domain's answer [0, 0].
        with np.errstate(over="ignore"):
            return Interval(np.maximum(down(lo), 0.0), np.where(hi > 0, up(hi), 0.0))

    def sin(self) -> Interval:
        """``sin`` (radians), extrema located by period reduction."""
        return _trig(self.lo, self.hi, np.sin, 0.25)

    def cos(self) -> Interval:
        """``cos`` (radians), extrema located by period reduction."""
        return _trig(self.lo, self.hi, np.cos, 0.0)


def _mul(alo: Any, ahi: Any, blo: Any, bhi: Any) -> Interval:
    with np.errstate(invalid="ignore", over="ignore", under="ignore"):
        p1 = alo * blo
        p2 = alo * bhi
        p3 = ahi * blo
        p4 = ahi * bhi
        # fmin/fmax skip the NaN of 0 * inf: the other corner products bound the set.
        lo = np.fmin(np.fmin(p1, p2), np.fmin(p3, p4))
        hi = np.fmax(np.fmax(p1, p2), np.fmax(p3, p4))
        if np.isnan(lo).any():
            # [0, 0] * [-inf, inf]: every corner is 0 * inf.
            lo = np.where(np.isnan(lo), 0.0, lo)
            hi = np.where(np.isnan(hi), 0.0, hi)
        return Interval(down(lo), up(hi))


def _scale(lo: Array, hi: Array, c: Any) -> Interval:
    with np.errstate(invalid="ignore", over="ignore", under="ignore"):
        p1 = lo * c
        p2 = hi * c
        a = np.fmin(p1, p2)
        b = np.fmax(p1, p2)
        if np.isnan(a).any():
            a = np.where(np.isnan(a), 0.0, a)
            b = np.where(np.isnan(b), 0.0, b)
        return Interval(down(a), up(b))


def _div(alo: Any, ahi: Any, blo: Any, bhi: Any) -> Interval:
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        q1 = alo / blo
        q2 = alo / bhi
        q3 = ahi / blo
        q4 = ahi / bhi
        lo = np.fmin(np.fmin(q1, q2), np.fmin(q3, q4))
        hi = np.fmax(np.fmax(q1, q2), np.fmax(q3, q4))
        zero = (np.asarray(blo) <= 0) & (np.asarray(bhi) >= 0)
        # inf / inf would be NaN: finite denominators bounded away from 0 cannot
        # give it unless the numerator is infinite, and then the quotient is too.
        bad = zero | np.isnan(lo) | np.isnan(hi)
        lo = np.where(bad, -_INF, down(lo))
        hi = np.where(bad, _INF, up(hi))
    return Interval(lo, hi)


def _trig(lo: Array, hi: Array, fn: Any, phase: float) -> Interval:
    """``fn`` = sin (phase 1/4: max at x / 2pi = 1/4 + k) or cos (phase 0)."""
    two_pi = 2.0 * math.pi
    with np.errstate(invalid="ignore"):
        flo = fn(lo)
        fhi = fn(hi)
    a = np.minimum(flo, fhi)
    b = np.maximum(flo, fhi)
    # Extremum k + phase (maximum) or k + phase + 1/2 (minimum) in periods.
    tlo = lo / two_pi - phase
    thi = hi / two_pi - phase
    has_max = np.ceil(tlo - _PERIOD_SLACK) <= np.floor(thi + _PERIOD_SLACK)
    has_min = np.ceil(tlo - 0.5 - _PERIOD_SLACK) <= np.floor(thi - 0.5 + _PERIOD_SLACK)
    wide = (
        ~np.isfinite(lo)
        | ~np.isfinite(hi)
        | (np.abs(lo) > _TRIG_LARGE)
        | (np.abs(hi) > _TRIG_LARGE)
        | (hi - lo >= two_pi * (1.0 - _PERIOD_SLACK))
    )
    a = np.where(has_min | wide, -1.0, np.maximum(a - _TRIG_SLACK, -1.0))
    b = np.where(has_max | wide, 1.0, np.minimum(b + _TRIG_SLACK, 1.0))
    return Interval(a, b)


def sqr(x: Any) -> Any:
    """``x**2`` for an interval, an interval gradient or exact floats."""
    return x.sqr() if hasattr(x, "sqr") else Interval(x).sqr()


def sqrt(x: Any) -> Any:
    """``sqrt`` for an interval, an interval gradient (see :class:`Interval.sqrt`)."""
    return x.sqrt() if hasattr(x, "sqrt") else Interval(x).sqrt()


def sin(x: Any) -> Any:
    """``sin`` (radians) for an interval or an interval gradient."""
    return x.sin()


def cos(x: Any) -> Any:
    """``cos`` (radians) for an interval or an interval gradient."""
    return x.cos()


def _enclose_constant(value: float) -> Interval:
    """Two floats either side of a constant computed within two ulps."""
    return Interval(down(down(value)), up(up(value)))


#: Enclosure of pi / 180, to turn degrees into radians.
DEG = _enclose_constant(math.pi / 180.0)
