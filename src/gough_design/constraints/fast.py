"""The tests a kind gives the fast paths: a few shapes, read by shape, never by kind.

The fast paths (:mod:`gough_design.relevance`'s proof that a piece cannot
bind and its worst pieces at one design, :class:`gough_design.features.WorstCase`'s
one numpy pass over many designs, and through it :mod:`gough_design.pruned`,
``tightest`` and ``choose``) know closed forms for three shapes of test, on
each leg vector ``X = P - A'`` (``P`` a point of a piece, ``A' = R1 u - r1 w``):

* :class:`LinearSpeed`: a leg speed ``|X . V| / |X| <= bound``, with ``V``
  the velocity of the platform joint, one for every piece or one per piece,
  turning with ``r1`` when the platform turns (``V = v + r1 (omega x w)``);
* :class:`CosineAtLevel`: the angle between ``X`` and an axis (fixed in the
  base frame, or in the platform frame and turned by each piece's rotation) at
  most ``max_deg``: the *signed* cosine ``X . a / |X| >= cos(max_deg)``;
* :class:`LengthInRange`: ``lo <= |X| <= hi``.

A kind gives its tests by :meth:`Constraint.fast_tests
<gough_design.constraints.kind.Constraint.fast_tests>`, for one leg and the
workspace's pieces as arrays (:class:`Pieces`).  A kind that gives none (the
default) has no fast path: the region's filter runs the exact engine on every
piece, ``check`` evaluates every piece, and ``choose`` and ``tightest`` read
the kind's own records (or its certified worst values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .._types import Array

__all__ = ["CosineAtLevel", "FastTest", "LengthInRange", "LinearSpeed", "Pieces"]


class Pieces(Protocol):
    """The workspace's pieces as arrays, as a kind's :meth:`fast_tests` reads them.

    Segments first, then boxes, in the file's order.
    """

    @property
    def count(self) -> int:
        """The number of pieces."""
        ...

    @property
    def rotation(self) -> Array:
        """(n, 3, 3) each piece's orientation."""
        ...

    @property
    def velocity(self) -> Array | None:
        """(n, 3) each segment's path velocity (zero: none, and every box), or None for none."""
        ...

    @property
    def omega(self) -> Array | None:
        """(n, 3) each segment's path angular velocity, deg/s (zero: none), or None for none."""
        ...


@dataclass(frozen=True, eq=False)
class LinearSpeed:
    """A leg speed at most ``bound``: ``|X . V| / |X| <= bound`` at every point of a piece.

    ``V = velocity + r1 (omega x w)`` is the velocity of the platform joint
    (``w`` the leg's platform direction turned by the piece's rotation); with
    no ``omega`` it is a translation, the same at every design.
    """

    #: (3,) one velocity on every piece, or (n, 3) one per piece (a zero row: none there).
    velocity: Array
    #: The leg's speed bound.
    bound: float
    #: The angular velocity in rad/s, (3,) or (n, 3); ``None``: a translation.
    omega: Array | None = None

    @property
    def per_piece(self) -> bool:
        """Whether the velocity is one per piece (a path velocity)."""
        return self.velocity.ndim == 2

    def at(self, r1: float, W: Array) -> Array:
        """The joint's velocity at platform radius ``r1``, per piece (``W``: (n, 3) the
        leg's platform directions), or the shared (3,) translation."""
        if self.omega is None:
            return self.velocity
        return self.velocity + r1 * np.cross(self.omega, W)


@dataclass(frozen=True, eq=False)
class CosineAtLevel:
    """The angle between ``X`` and an axis at most ``max_deg``: ``X . a / |X| >= cos(max_deg)``.

    The cosine is signed: an angle of 120 degrees allows ``g >= -0.5``, not
    ``|g| >= 0.5`` (the carriers' conic ``c^2 |X|^2 = (X.a)^2`` is the same for
    ``c`` and ``-c``; the verdict is not).  ``platform``: the axis is given
    in the platform frame, each piece's rotation turns it; else it is fixed
    in the base frame.
    """

    #: (3,) the unit axis, in the base or the platform frame.
    axis: Array
    #: The largest angle allowed, in (0, 180] degrees.
    max_deg: float
    #: Whether the axis turns with the platform.
    platform: bool = False

    @property
    def level(self) -> float:
        """``cos(max_deg)``, exactly 0 at 90 degrees."""
        return 0.0 if self.max_deg == 90 else math.cos(math.radians(self.max_deg))

    def axis_of(self, rotation: Array) -> Array:
        """The axis at one piece of orientation ``rotation`` (3, 3), in the base frame."""
        return self.axis if not self.platform else rotation @ self.axis

    def axes(self, rotations: Array) -> Array:
        """The axis at every piece: (3,) when fixed, else (n, 3) from ``rotations`` (n, 3, 3)."""
        return self.axis if not self.platform else np.einsum("nij,j->ni", rotations, self.axis)


@dataclass(frozen=True, eq=False)
class LengthInRange:
    """``lo <= |X| <= hi`` at every point of a piece (``None``: that side unbounded)."""

    lo: float | None
    hi: float | None


#: A test of :meth:`Constraint.fast_tests <gough_design.constraints.kind.Constraint.fast_tests>`.
FastTest = LinearSpeed | CosineAtLevel | LengthInRange
