"""The design plane's axes and the shapes drawn on them, shared by the plane's figures.

The region (:mod:`.region`), paving (:mod:`.paving`) and levels
(:mod:`.levels`) figures lay out one axes per design plane the same way
(:func:`layout`), frame the design rectangle (:func:`draw_frame`) and fill
regions as compound paths (:func:`region_path`); the report and the sweep's
figure fill theirs with :func:`region_path` too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.path import Path
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from .._types import Array
from ..problem import Problem
from . import style

__all__ = [
    "curved_boundary",
    "draw_frame",
    "draw_lines",
    "layout",
    "polygons",
    "region_path",
]


def layout(
    problem: Problem, units: str | None = None, given: Axes | Sequence[Axes] | None = None
) -> tuple[Figure, list[Axes]]:
    """The figure and one axes per design plane, labelled and framed.

    ``given``: draw into these axes (one per design plane) instead of a new figure.
    """
    n = len(problem.plane_keys)
    ncols = math.ceil(math.sqrt(n))
    nrows = math.ceil(n / ncols)
    x0, y0, x1, y1 = problem.plane.bounds
    # A flat rectangle gets a flatter figure (no band of white above and below).
    aspect = (y1 - y0) / (x1 - x0) if x1 > x0 else 1.0
    height = min(max(5.0 * aspect + 1.9, 3.6), 6.0)
    cell = style.CELL_SIZE
    size = (style.SINGLE_SIZE[0], height) if n == 1 else (cell * ncols, cell * nrows + 0.6)
    xlabel, ylabel = style.axis_labels(units)
    mx, my = style.MARGIN * (x1 - x0), style.MARGIN * (y1 - y0)
    into: list[Axes] = []
    if given is not None:
        into = [given] if isinstance(given, Axes) else list(given)
        if len(into) != n:
            raise ValueError(
                f"ax: expected {n} axes (one per design plane), got {len(into)}"
                if n > 1
                else f"ax: expected one Axes, got {len(into)}"
            )
        parent = into[0].get_figure()
        if not isinstance(parent, Figure):
            raise ValueError("ax: the axes belong to no figure")
        fig = parent
    else:
        fig = Figure(figsize=size, layout="constrained")
    axes: list[Axes] = []
    for i in range(n):
        ax = into[i] if into else fig.add_subplot(nrows, ncols, i + 1)
        ax.set_xlim(x0 - mx, x1 + mx)
        ax.set_ylim(y0 - my, y1 + my)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(False)
        ax.tick_params(labelsize=8 if n > 1 else 9)
        # Planes share one rectangle: label the outer edges of the grid only.
        if i + ncols >= n:
            ax.set_xlabel(xlabel, fontsize=9 if n > 1 else 10)
        if i % ncols == 0:
            ax.set_ylabel(ylabel, fontsize=9 if n > 1 else 10)
        axes.append(ax)
    return fig, axes


def draw_frame(ax: Axes, bounds: Sequence[float]) -> None:
    """The design rectangle, a thin black frame over everything but the labels."""
    x0, y0, x1, y1 = bounds
    ax.add_patch(
        Rectangle(
            (x0, y0),
            x1 - x0,
            y1 - y0,
            fill=False,
            edgecolor="black",
            linewidth=0.8,
            zorder=4,
            gid="design-rectangle",
        )
    )


def region_path(region: BaseGeometry) -> Path:
    """A compound path of a region's polygons, holes as holes.

    Exteriors run counter-clockwise and holes clockwise, so the path fills
    the same set under both the even-odd and the non-zero winding rules.

    Examples
    --------
    >>> import shapely
    >>> ring = shapely.box(0, 0, 3, 3).difference(shapely.box(1, 1, 2, 2))
    >>> path = region_path(ring)
    >>> len(path.vertices), [shapely.LinearRing(xy).is_ccw for xy in path.to_polygons()]
    (10, [True, False])
    >>> len(region_path(shapely.MultiPolygon()).vertices)
    0
    """
    verts: list[Array] = []
    codes: list[NDArray[np.uint8]] = []
    for poly in polygons(region):
        poly = orient(poly, 1.0)
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords, dtype=float)
            c = np.full(len(xy), Path.LINETO, dtype=np.uint8)
            c[0], c[-1] = Path.MOVETO, Path.CLOSEPOLY
            verts.append(xy)
            codes.append(c)
    if not verts:
        return Path(np.zeros((0, 2)))
    return Path(np.concatenate(verts), np.concatenate(codes))


def polygons(region: BaseGeometry) -> list[shapely.Polygon]:
    """The non-empty polygons of a (multi)polygon or collection."""
    out = []
    for part in shapely.get_parts(region):
        if part.geom_type == "Polygon" and not part.is_empty:
            out.append(part)
        elif part.geom_type in ("MultiPolygon", "GeometryCollection"):
            out.extend(polygons(part))
    return out


def curved_boundary(region: BaseGeometry, bounds: Sequence[float]) -> list[Array]:
    """A region's boundary less the rectangle's edges, which the frame draws."""
    x0, y0, x1, y1 = bounds
    frame = shapely.box(*bounds).exterior.buffer(1e-9 * math.hypot(x1 - x0, y1 - y0))
    rest = shapely.line_merge(shapely.difference(region.boundary, frame))
    return [
        np.asarray(g.coords, dtype=float)
        for g in shapely.get_parts(rest)
        if g.geom_type == "LineString" and not g.is_empty
    ]


def draw_lines(
    ax: Axes, lines: list[Array], colour: str, linestyle: Any, width: float, gid: str
) -> None:
    """Polylines as one collection, over the regions' fills and under the frame."""
    if lines:
        ax.add_collection(
            LineCollection(
                lines,
                colors=colour,
                linestyles=[linestyle],
                linewidths=width,
                zorder=3,
                capstyle="butt",
                gid=gid,
            ),
            autolim=False,
        )
