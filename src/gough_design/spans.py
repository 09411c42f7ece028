"""The drawing step's spans: where a curve can carry a boundary.

The constraint kinds give their curves as :class:`Carrier` (a conic and,
for an interior curve of an edge or a face, the :class:`Span` of designs
where it is a boundary); :mod:`gough_design.region` draws each curve only
over its span (:func:`span_params`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._types import Array

__all__ = ["Carrier", "Pinches", "Span", "span_params", "span_rows"]


@dataclass(frozen=True, eq=False)
class Span:
    """Where an edge's (or a face's) curve can carry a boundary.

    An interior curve of an edge (critical point of the cosine, or foot of
    the perpendicular) holds the designs whose extreme *on the edge's line*
    reaches the bound; it is part of a boundary only where that extreme lies
    on the edge itself, ``0 <= lambda <= 1``.  Elsewhere the edge's extreme
    is at an end, on the end curves.  Where lambda crosses 0 or 1 on the
    curve, it touches an end curve: a pinch point, which gets a separator
    (:func:`cos_pinches`, :func:`length_pinches`), so a curve cut there a
    little past the crossing still closes its faces.

    A box face's plane moved out by the minimum length is the distance to
    the box only where ``A'`` projects into the face: the feet on the two
    edge directions of the face both in [0, 1] (:func:`face_pinches` puts
    the separators where they leave it).

    Each row is one condition, all of which must hold:
    ``[critical, start (3), displacement (3), a (3), u (3), w (3)]``.
    """

    rows: Array


def span_rows(starts: Array, disp: Array, a: Array | None, u: Array, w: Array) -> Array:
    """Span rows (see :class:`Span`) of edges: the critical point along ``a``, or the foot.

    ``a``, ``u`` and ``w`` are one vector for all edges or one per edge.
    """
    rows = np.zeros((len(starts), 16))
    rows[:, 0] = a is not None
    rows[:, 1:4], rows[:, 4:7] = starts, disp
    if a is not None:
        rows[:, 7:10] = a
    rows[:, 10:13], rows[:, 13:16] = u, w
    return rows


def span_params(rows: Array, R1: Array, r1: Array, undefined: float = 0.5) -> Array:
    """lambda of each condition row (n, 16) at its own design (n,): shape (n,).

    Where the critical point is undefined (``c1 = 0``, or a flat edge) the
    value is ``undefined``: by default 0.5, inside the span, so that such
    designs are kept.
    """
    S, d, a, u, w = rows[:, 1:4], rows[:, 4:7], rows[:, 7:10], rows[:, 10:13], rows[:, 13:16]
    X0 = S - R1[:, None] * u + r1[:, None] * w

    def dot(x: Array, y: Array) -> Array:
        out: Array = np.einsum("ij,ij->i", x, y)
        return out

    x0d, dd = dot(X0, d), dot(d, d)
    da, x0a = dot(d, a), dot(X0, a)
    c0 = da * dot(X0, X0) - x0a * x0d
    c1 = da * x0d - x0a * dd
    # Where A' nears the edge's line both c0 and c1 cancel to round-off (a
    # cosine's interior curve is a line pair crossing there, lambda affine on
    # each line with a finite limit): -c0 / c1 would be noise, and an end
    # of a kept part there would leave a gap at the crossing.  Such designs
    # are kept, as where lambda is undefined.
    noise = 1e-8 * (np.abs(da * x0d) + np.abs(x0a * dd))
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(rows[:, 0] > 0, np.where(np.abs(c1) > noise, -c0 / c1, np.nan), -x0d / dd)
    return np.asarray(np.where(np.isfinite(lam), lam, undefined), dtype=float)


class Carrier(NamedTuple):
    """A curve that may carry a boundary, and where (see :class:`Span`)."""

    Q: Array
    span: Span | None = None


Pinches = tuple[Array, Array]  #: pinch points (k, 2) and separator directions (k, 2)
