"""Does the design rectangle, rather than the constraints, cut the region?"""

from __future__ import annotations

from collections.abc import Mapping

from shapely.geometry.base import BaseGeometry

from .problem import Problem
from .region import _cut_edges

__all__ = ["cut_edges", "rectangle_cuts"]


def rectangle_cuts(
    problem: Problem, regions: Mapping[int | None, BaseGeometry]
) -> list[int | None]:
    """The design planes whose region the rectangle cuts: enlarge it.

    A region *touches* the rectangle's edge where a part of its boundary of
    positive length lies on that edge.  That alone may be an accident (a
    constraint's own boundary on the edge); the rectangle cuts the region
    only if designs just outside the edge, next to that part, are correct
    too (exact pointwise verdict at the middle of each part, probed outward).

    Examples
    --------
    >>> from gough_design import correct_region, demo_problem
    >>> p = demo_problem()
    >>> rectangle_cuts(p, correct_region(p))
    [None]
    """
    return list(cut_edges(problem, regions))


def cut_edges(
    problem: Problem, regions: Mapping[int | None, BaseGeometry]
) -> dict[int | None, list[str]]:
    """:func:`rectangle_cuts` with the edges that cut each region (``"R1 = 2"``).

    Each edge is tried on its own: the middle of each part of the region's
    boundary lying on it is probed just outside, across that edge.

    Examples
    --------
    >>> from gough_design import correct_region, demo_problem
    >>> p = demo_problem()
    >>> cut_edges(p, correct_region(p))
    {None: ['R1 = 0', 'R1 = 2', 'r1 = 0', 'r1 = 2']}
    """
    return {key: list(edges) for key, edges in _cut_edges(problem, regions).items()}
