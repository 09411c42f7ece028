"""Interval gradients (forward mode) and the centered (mean-value) form.

A :class:`Gradient` carries an enclosure of a function's value over a box
and an enclosure of its gradient over the same box.  The gradient gives the
engine its three accelerations:

* the centered form ``f(B) in f(c) + grad f(B) . (B - c)``, whose excess
  over the true range shrinks like the square of the box width, where the
  natural evaluation's shrinks only like the width;
* the monotonicity test: where a partial derivative has one sign over the
  box, the maximum is on one face and the box collapses onto it;
* the bisection choice: the variable contributing most to the width.

Examples
--------
>>> import numpy as np
>>> from gough_design.certify.intervals import Interval
>>> x, = Gradient.variables(Interval(np.array([[0.9]]), np.array([[1.1]])))
>>> f = x * x - 2.0 * x                  # (x - 1)^2 - 1, flat at x = 1
>>> natural = f.v
>>> mid = Interval(np.array([1.0])) * Interval(np.array([1.0])) - 2.0 * Interval(np.array([1.0]))
>>> cen = centered(f, mid, np.array([[0.9]]), np.array([[1.1]]), np.array([[1.0]]))
>>> bool(natural.hi[0] - natural.lo[0] > 0.7), bool(cen.hi[0] - cen.lo[0] < 0.05)
(True, True)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._types import Array
from .intervals import Interval

__all__ = ["Gradient", "centered"]


def _is_const(x: Any) -> bool:
    return isinstance(x, (Interval, float, int, np.ndarray))


class Gradient:
    """Value ``v`` (shape ``(N,)``) and gradient ``d`` (shape ``(K, N)``) enclosures.

    Constants (plain :class:`Interval` values and float arrays) mix freely
    with gradients; their derivative is zero.
    """

    __slots__ = ("v", "d")
    __array_ufunc__ = None

    def __init__(self, v: Interval, d: Interval) -> None:
        self.v = v
        self.d = d

    @classmethod
    def variables(cls, box: Interval) -> list[Gradient]:
        """The ``K`` independent variables of a box given as ``(K, N)`` bounds."""
        K = box.lo.shape[0]
        eye = np.eye(K)[:, :, None] * np.ones(box.lo.shape[1:])[None, None]
        return [cls(box[j], Interval(eye[j])) for j in range(K)]

    def __neg__(self) -> Gradient:
        return Gradient(-self.v, -self.d)

    def __add__(self, other: Any) -> Gradient:
        if isinstance(other, Gradient):
            return Gradient(self.v + other.v, self.d + other.d)
        if _is_const(other):
            return Gradient(self.v + other, self.d)
        return NotImplemented

    __radd__ = __add__

    def __sub__(self, other: Any) -> Gradient:
        if isinstance(other, Gradient):
            return Gradient(self.v - other.v, self.d - other.d)
        if _is_const(other):
            return Gradient(self.v - other, self.d)
        return NotImplemented

    def __rsub__(self, other: Any) -> Gradient:
        if _is_const(other):
            return Gradient(other - self.v, -self.d)
        return NotImplemented

    def __mul__(self, other: Any) -> Gradient:
        if isinstance(other, Gradient):
            return Gradient(self.v * other.v, self.d * other.v + other.d * self.v)
        if _is_const(other):
            return Gradient(self.v * other, self.d * other)
        return NotImplemented

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Gradient:
        if isinstance(other, Gradient):
            q = self.v / other.v
            # (a/b)' = (a' - (a/b) b') / b
            return Gradient(q, (self.d - other.d * q) / other.v)
        if _is_const(other):
            return Gradient(self.v / other, self.d / other)
        return NotImplemented

    def __rtruediv__(self, other: Any) -> Gradient:
        if not _is_const(other):
            return NotImplemented
        q = other / self.v
        return Gradient(q, self.d * (-q / self.v))

    def sqr(self) -> Gradient:
        return Gradient(self.v.sqr(), self.d * (self.v * 2.0))

    def sqrt(self) -> Gradient:
        s = self.v.sqrt()
        return Gradient(s, self.d / (s * 2.0))

    def sin(self) -> Gradient:
        return Gradient(self.v.sin(), self.d * self.v.cos())

    def cos(self) -> Gradient:
        return Gradient(self.v.cos(), self.d * -self.v.sin())


def centered(f: Gradient, f_mid: Interval, lo: Array, hi: Array, mid: Array) -> Interval:
    """The centered form over the box, intersected with the natural enclosure.

    Parameters
    ----------
    f : Gradient
        ``f`` evaluated over the box ``[lo, hi]`` (bounds of shape ``(K, N)``).
    f_mid : Interval
        ``f`` evaluated at the points ``mid`` (shape ``(K, N)``, inside the box).
    """
    acc = f_mid
    for j in range(lo.shape[0]):
        acc = acc + f.d[j] * Interval(down_sub(lo[j], mid[j]), up_sub(hi[j], mid[j]))
    return _sanitize(acc).intersect(_sanitize(f.v))


def down_sub(a: Array, b: Array) -> Array:
    """``a - b`` rounded down."""
    return np.nextafter(a - b, -np.inf)


def up_sub(a: Array, b: Array) -> Array:
    """``a - b`` rounded up."""
    return np.nextafter(a - b, np.inf)


def _sanitize(x: Interval) -> Interval:
    """NaN (it cannot come from finite inputs, but be safe) becomes the whole line."""
    lo = np.where(np.isnan(x.lo), -np.inf, x.lo)
    hi = np.where(np.isnan(x.hi), np.inf, x.hi)
    return Interval(lo, hi)
