"""Does the design rectangle, rather than the constraints, cut the region?"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .problem import Problem
from .region import feasible
from .relevance import at_design

__all__ = ["cut_edges", "rectangle_cuts"]

# Boundary pieces shorter than this share of the diagonal are corners, not edges.
_LENGTH = 1e-6
# How far outside the rectangle the region is probed, as a share of the diagonal.
_PROBE = 1e-4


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
    x0, y0, x1, y1 = problem.plane.bounds
    diagonal = problem.plane.diagonal
    step = _PROBE * diagonal
    # Each edge on its own (a boundary part running round a corner is two parts),
    # with the way out of the rectangle across it.
    sides = (
        (f"R1 = {x0:g}", ((x0, y0), (x0, y1)), (-step, 0.0)),
        (f"R1 = {x1:g}", ((x1, y0), (x1, y1)), (step, 0.0)),
        (f"r1 = {y0:g}", ((x0, y0), (x1, y0)), (0.0, -step)),
        (f"r1 = {y1:g}", ((x0, y1), (x1, y1)), (0.0, step)),
    )
    out: dict[int | None, list[str]] = {}
    for key, region in regions.items():
        if region.is_empty:
            continue
        legs = problem.legs_of(key)
        edges: list[str] = []
        for name, ends, (dx, dy) in sides:
            edge = shapely.LineString(ends)
            shared = shapely.intersection(region.boundary, edge.buffer(1e-9 * diagonal))
            parts = [
                g
                for g in shapely.get_parts(shapely.line_merge(shapely.intersection(shared, edge)))
                if g.geom_type == "LineString" and g.length > _LENGTH * diagonal
            ]
            if not parts:
                # Fall back on the buffered overlap (noding may split it finely).
                parts = [
                    g
                    for g in shapely.get_parts(shared)
                    if g.geom_type in ("LineString", "Polygon")
                    and g.length > 2 * _LENGTH * diagonal
                ]
            for g in parts:
                mid = (
                    g.interpolate(0.5, normalized=True)
                    if g.geom_type == "LineString"
                    else g.centroid
                )
                qx, qy = mid.x + dx, mid.y + dy
                # A long workspace: the probe's worst pieces only (the same verdict).
                R1, r1 = np.full(problem.robot.legs, qx), np.full(problem.robot.legs, qy)
                seen = at_design(problem, R1, r1)
                if feasible(seen, legs, np.array([qx]), np.array([qy]))[0]:
                    edges.append(name)
                    break
        if edges:
            out[key] = edges
    return out
