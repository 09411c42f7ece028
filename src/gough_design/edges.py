"""Does the design rectangle, rather than the constraints, cut the region?"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .problem import Problem
from .region import feasible
from .relevance import at_design

__all__ = ["rectangle_cuts"]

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
    x0, y0, x1, y1 = problem.plane.bounds
    diagonal = problem.plane.diagonal
    frame = shapely.box(x0, y0, x1, y1).exterior
    out: list[int | None] = []
    for key, region in regions.items():
        if region.is_empty:
            continue
        shared = shapely.intersection(region.boundary, frame.buffer(1e-9 * diagonal))
        parts = [
            g
            for g in shapely.get_parts(shapely.line_merge(shapely.intersection(shared, frame)))
            if g.geom_type == "LineString" and g.length > _LENGTH * diagonal
        ]
        if not parts:
            # Fall back on the buffered overlap (noding may split it finely).
            parts = [
                g
                for g in shapely.get_parts(shared)
                if g.geom_type in ("LineString", "Polygon") and g.length > 2 * _LENGTH * diagonal
            ]
        probes = []
        for g in parts:
            mid = g.interpolate(0.5, normalized=True) if g.geom_type == "LineString" else g.centroid
            px, py = mid.x, mid.y
            step = _PROBE * diagonal
            for qx, qy in ((px - step, py), (px + step, py), (px, py - step), (px, py + step)):
                if not (x0 <= qx <= x1 and y0 <= qy <= y1):
                    probes.append((qx, qy))
        legs = problem.legs_of(key)
        for qx, qy in probes:
            # A long workspace: the probe's worst pieces only (the same verdict).
            R1, r1 = np.full(problem.robot.legs, qx), np.full(problem.robot.legs, qy)
            seen = at_design(problem, R1, r1)
            if feasible(seen, legs, np.array([qx]), np.array([qy]))[0]:
                out.append(key)
                break
    return out
