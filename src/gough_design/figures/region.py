"""The figure of correct regions: ``plot``, ``demo`` and the API's ``region_figure``.

One axes per design plane, drawn with the object-oriented matplotlib API on a
bare :class:`matplotlib.figure.Figure` (no pyplot state, no window), so it
works headless and in threads.  The conventions follow the seed paper's
figures: the correct region filled grey (figures 5, 6, 8), the curves used by
the algorithm in thin lines (figures 6, 7), another constraint's region
outlined with a dashed line (figure 9).  A paving (:mod:`.paving`) is drawn
under the same frame.

Nothing here computes geometry that the rest of the package does not: the
regions come from :func:`~gough_design.region.correct_region`, the curves
from :func:`~gough_design.region.design_curves` and
:func:`~gough_design.conics.polylines`.
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch
from shapely.geometry.base import BaseGeometry

from .._types import Array, Key
from ..conics import polylines
from ..errors import UnsupportedError
from ..io.fmt import significant
from ..problem import Problem, RobotKind
from ..region import contour_constraints, correct_region, design_curves
from . import style
from .paving import PavingBox, area_label, check_paving, draw_paving
from .paving import handles as paving_handles
from .plane import (
    curved_boundary,
    draw_frame,
    draw_lines,
    layout,
    polygons,
    region_path,
)
from .style import constraint_label, legend_columns

__all__ = [
    "DISPLAY_RELATIVE_TOLERANCE",
    "MAX_CONICS",
    "along_boundary",
    "binds",
    "figure",
]

#: Tolerance of the drawn curves, as a share of the rectangle's diagonal:
#: well below a pixel at report sizes, and cheap.
DISPLAY_RELATIVE_TOLERANCE = 1e-3
_EMPTY_TEXT = "no correct design"


def figure(
    problem: Problem,
    *,
    regions: Mapping[Key, BaseGeometry] | None = None,
    conics: bool = False,
    tolerance: float | None = None,
    paving: Mapping[Key, Sequence[PavingBox]] | None = None,
    title: str | None = None,
    units: str | None = None,
    ax: Axes | Sequence[Axes] | None = None,
) -> Figure:
    """A figure of the correct region of every design plane.

    Parameters
    ----------
    problem : Problem
    regions : mapping, optional
        Design plane key (``None`` for a shared plane, else the leg from 1)
        -> region, as :func:`~gough_design.correct_region` returns.  Computed
        when missing, unless a ``paving`` is given.
    conics : bool
        Also draw every curve the algorithm used, in thin lines (seed
        figures 6 and 7), clipped to the design rectangle.  They are drawn
        within ``1e-3`` of the rectangle's diagonal, which is invisible.
    tolerance : float, optional
        Passed to :func:`~gough_design.correct_region` for the regions this
        function computes (the final one and, with several constraints, each
        constraint's own).
    paving : mapping, optional
        Design plane key -> sequence of ``((R1_lo, r1_lo, R1_hi, r1_hi), cls)``
        with ``cls`` one of ``"inner"``, ``"boundary"``, ``"outer"``: inner
        boxes are drawn grey, boundary boxes orange, outer boxes very light.
        A region given with a paving is outlined, not filled, so the boxes
        stay visible.
    title : str, optional
        Default: the problem's title, else ``"correct region"``.
    units : str, optional
        The length unit (``"mm"``): in the axis labels and the area.  Default:
        the problem's ``units`` key.
    ax : matplotlib Axes, or a sequence of them, optional
        Draw into this existing Axes (a shared plane), or into these, one per
        design plane (per-leg planes), instead of a new figure: a notebook's
        subplot.  The legend then goes into the (first) Axes.

    Returns
    -------
    matplotlib.figure.Figure
        The figure ``ax`` belongs to, else a new one: one axes per design
        plane (a grid titled ``"leg i"`` for per-leg planes).  With more
        than one constraint, each constraint's own region is outlined in its
        colour, and a legend below the axes names them (one that bounds the
        region nowhere says "does not bind").

    Raises
    ------
    ValueError
        A paving key that is not a design plane of the problem, or a box
        class outside :data:`~gough_design.figures.paving.PAVING_CLASSES`.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> from gough_design.figures.region import figure
    >>> fig = figure(demo_problem(), conics=True)
    >>> len(fig.axes), fig.axes[0].get_xlabel()
    (1, 'R1 (base joint radius)')

    An empty region still gives a figure, which says so:

    >>> import shapely
    >>> fig = figure(demo_problem(), regions={None: shapely.MultiPolygon()})
    >>> [t.get_text() for t in fig.axes[0].texts]
    ['no correct design']

    Into an existing Axes:

    >>> from matplotlib.figure import Figure
    >>> mine = Figure()
    >>> ax = mine.add_subplot()
    >>> figure(demo_problem(), ax=ax) is mine, len(ax.patches) > 0
    (True, True)
    >>> figure(demo_problem(), ax=[ax, ax])
    Traceback (most recent call last):
    ...
    ValueError: ax: expected one Axes, got 2
    """
    units = units or problem.units or None
    keys = problem.plane_keys
    boxes = check_paving(paving, keys) if paving is not None else None
    if regions is None and boxes is None:
        regions = correct_region(problem, tolerance)
    if regions is not None:
        missing = [k for k in keys if k not in regions]
        if missing:
            raise ValueError(f"regions has no design plane {missing[0]!r}")
    # Each constraint's own region, styled, when there is more than one.
    overlays = _overlays(problem, tolerance, units) if regions is not None else []
    title = title or problem.title or "correct region"
    # A long title would run off a 6-inch figure: wrap it.
    title = "\n".join(textwrap.wrap(title, width=56)) or title

    given = ax is not None  # (the loop below names each plane's axes ax)
    fig, axes = layout(problem, units, ax)
    bounds = problem.plane.bounds
    display_tol = DISPLAY_RELATIVE_TOLERANCE * problem.plane.diagonal
    counts: list[tuple[int, int]] = []  # curves drawn, curves found, per plane
    for key, ax in zip(keys, axes, strict=True):
        if key is not None:
            ax.set_title(f"leg {key}", fontsize=10)
        if boxes is not None and key in boxes:
            draw_paving(ax, *boxes[key])
        if conics:
            lines = polylines(design_curves(problem, problem.legs_of(key)), bounds, display_tol)
            total = len(lines)
            if total > MAX_CONICS and regions is not None:
                lines = along_boundary(lines, regions[key], bounds)
            counts.append((len(lines), total))
            _draw_conics(ax, lines, bounds)
        for overlay in overlays:
            _draw_outline(ax, overlay.regions[key], bounds, overlay.colour, overlay.style)
        if regions is not None:
            region = regions[key]
            _draw_region(ax, region, bounds, filled=boxes is None)
        draw_frame(ax, bounds)
        _annotate(
            ax,
            regions[key] if regions is not None else None,
            boxes.get(key) if boxes else None,
            bounds,
            small=len(keys) > 1,
            units=units,
        )

    if len(keys) == 1:
        axes[0].set_title(title, fontsize=12)
    elif not given:
        fig.suptitle(title, fontsize=12)
    drawn, found = sum(c[0] for c in counts), sum(c[1] for c in counts)
    curves = "curves of the algorithm" + (
        f" ({drawn} of {found} drawn: those along the region's boundary)" if drawn < found else ""
    )
    handles = _legend_handles(problem, regions, boxes, curves if conics else "", overlays, bounds)
    if handles and given:
        axes[0].legend(handles=handles, fontsize=8, loc="best")
    elif handles:
        ncols = legend_columns(fig, handles, 2 if len(keys) == 1 else 4)
        rows = math.ceil(len(handles) / ncols)
        if rows > 2:  # the figure grows by the legend's extra rows: the axes keep their size
            width, height = fig.get_size_inches()
            fig.set_size_inches(width, height + 0.2 * (rows - 2))
        fig.legend(
            handles=handles,
            loc="outside lower center",
            ncols=ncols,
            fontsize=9,
            frameon=False,
        )
    return fig


def _draw_region(ax: Axes, region: BaseGeometry, bounds: Sequence[float], *, filled: bool) -> None:
    if region.is_empty:
        return
    if filled:
        ax.add_patch(
            PathPatch(
                region_path(region),
                facecolor=style.REGION_FACE,
                edgecolor=style.REGION_EDGE,
                linewidth=0.8,
                zorder=2,
                gid="correct-region",
            )
        )
    else:
        draw_lines(ax, curved_boundary(region, bounds), "black", "-", 1.2, "correct-region")


def _annotate(
    ax: Axes,
    region: BaseGeometry | None,
    boxes: tuple[Array, Array] | None,
    bounds: Sequence[float],
    *,
    small: bool,
    units: str | None = None,
) -> None:
    """The area (for a paving alone, its bounds), or "no correct design"."""
    square = f" {units}²" if units else ""
    if region is not None and region.is_empty:
        ax.text(
            0.5,
            0.5,
            _EMPTY_TEXT,
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=12,
            color="0.2",
            zorder=6,
            gid="empty-region",
            bbox=dict(boxstyle="round,pad=0.4", facecolor="white", edgecolor="0.6"),
        )
        return
    if region is not None:
        parts = len(polygons(region))
        label = f"area {significant(region.area)}{square}" + (
            f" ({parts} parts)" if parts > 1 else ""
        )
        covered = region
    elif boxes is not None:
        label, covered = area_label(*boxes, square)
    else:
        return
    # The corner of the rectangle the region leaves most free, inset a little.
    x0, y0, x1, y1 = bounds
    w, h = 0.35 * (x1 - x0), 0.08 * (y1 - y0)
    corners = [
        (x1, y1, "right", "top"),
        (x0, y1, "left", "top"),
        (x1, y0, "right", "bottom"),
        (x0, y0, "left", "bottom"),
    ]

    def overlap(corner: tuple[float, float, str, str]) -> float:
        x, y, ha, va = corner
        cell = shapely.box(
            x - w if ha == "right" else x,
            y - h if va == "top" else y,
            x if ha == "right" else x + w,
            y if va == "top" else y + h,
        )
        return 0.0 if covered is None else float(shapely.intersection(cell, covered).area)

    x, y, ha, va = min(corners, key=overlap)
    dx, dy = 0.02 * (x1 - x0), 0.02 * (y1 - y0)
    ax.text(
        x - dx if ha == "right" else x + dx,
        y - dy if va == "top" else y + dy,
        label,
        ha=ha,
        va=va,
        fontsize=8 if small else 9,
        zorder=6,
        gid="area",
        bbox=dict(boxstyle="round,pad=0.25", facecolor="white", edgecolor="none", alpha=0.85),
    )


# --- curves -----------------------------------------------------------------


def _clip(lines: Sequence[Array], bounds: Sequence[float]) -> list[Array]:
    """The parts of polylines inside the rectangle."""
    if not lines:
        return []
    clipped = shapely.intersection(
        np.array([shapely.LineString(line) for line in lines], dtype=object), shapely.box(*bounds)
    )
    out = []
    for part in shapely.get_parts(clipped):
        for line in shapely.get_parts(part) if part.geom_type != "LineString" else [part]:
            if line.geom_type == "LineString" and not line.is_empty and line.length > 0:
                out.append(np.asarray(line.coords, dtype=float))
    return out


def _draw_conics(ax: Axes, lines: Sequence[Array], bounds: Sequence[float]) -> None:
    ax.add_collection(
        LineCollection(
            _clip(lines, bounds),
            colors=style.CONIC_COLOUR,
            linewidths=style.CONIC_WIDTH,
            alpha=style.CONIC_ALPHA,
            zorder=2.5,
            gid="conics",
        ),
        autolim=False,
    )


# --- constraints ------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Overlay:
    """One constraint's own region, with its legend label and line style."""

    label: str
    colour: str
    style: Any
    regions: Mapping[Key, BaseGeometry]


#: A legend entry's end for a constraint of the region drawn without its own outline.
NOT_OUTLINED = ": the region's edges no outline follows (slow to draw)"


def _overlays(problem: Problem, tolerance: float | None, units: str | None) -> list[_Overlay]:
    """Each constraint's own region, styled, when there are several.  A kind with
    neither conics nor a certified contour has no outline, nor has one whose region is
    refused at this tolerance, nor one too slow to draw twice (``drawn_in_choose``
    false: ``conditioning``, whose region takes minutes; ``choose`` checks it at each
    node and draws the others' region)."""
    if len(problem.constraints) < 2:
        return []
    out = []
    for j, c in enumerate(problem.constraints):
        if c.exact_limit(True) is not None and not _contoured(problem, j):
            continue
        if not type(c).drawn_in_choose:
            continue
        try:
            own = correct_region(dataclasses.replace(problem, constraints=(c,)), tolerance)
        except UnsupportedError:
            continue
        out.append(
            _Overlay(
                constraint_label(c, units, problem.robot.kind is RobotKind.SLIDING),
                style.PALETTE[j % len(style.PALETTE)],
                style.KIND_STYLE.get(c.kind, "-"),
                own,
            )
        )
    return out


def _contoured(problem: Problem, j: int) -> bool:
    """Whether constraint ``j`` is drawn with certified contours (it then has an outline)."""
    return j in contour_constraints(problem)


def _draw_outline(
    ax: Axes, region: BaseGeometry, bounds: Sequence[float], colour: str, linestyle: Any
) -> None:
    """A constraint's own region: its curved boundary and a faint tint."""
    if region.is_empty:
        return
    # A faint tint tells which side of the outline the constraint allows.
    ax.add_patch(
        PathPatch(
            region_path(region),
            facecolor=colour,
            alpha=0.05,
            edgecolor="none",
            zorder=1.5,
            gid="constraint-tint",
        )
    )
    lines = curved_boundary(region, bounds)
    draw_lines(ax, lines, colour, linestyle, style.OUTLINE_WIDTH, "constraint-outline")


# --- legend -----------------------------------------------------------------


def _legend_handles(
    problem: Problem,
    regions: Mapping[Key, BaseGeometry] | None,
    boxes: Mapping[Key, tuple[Array, Array]] | None,
    conics: str,
    overlays: Sequence[_Overlay],
    bounds: Sequence[float],
) -> list[Any]:
    """Legend entries, only when the picture has more than one kind of mark.

    A constraint whose boundary nowhere bounds the correct region says
    "(does not bind)": the other constraints (or the rectangle) decide it.
    """

    def empty(region_of: Mapping[Key, BaseGeometry]) -> str:
        return " (empty)" if all(g.is_empty for g in region_of.values()) else ""

    handles: list[Any] = []
    if boxes:
        handles += paving_handles(boxes)
    for o in overlays:
        # Tint and outline, as drawn: the tinted side of the outline is the allowed one.
        idle = (
            regions is not None
            and not empty(o.regions)
            and not any(binds(o.regions[key], regions[key], bounds) for key in regions)
        )
        handles.append(
            Patch(
                facecolor=to_rgba(o.colour, 0.12),
                edgecolor=o.colour,
                linestyle=o.style,
                linewidth=style.OUTLINE_WIDTH,
                label=o.label + empty(o.regions) + (" (does not bind)" if idle else ""),
            )
        )
    if regions is not None and len(problem.constraints) > 1:
        # The kinds too slow to draw twice bound the region with no outline of their own.
        handles += [
            Line2D(
                [],
                [],
                linestyle="none",
                label=constraint_label(c, None, problem.robot.kind is RobotKind.SLIDING)
                + NOT_OUTLINED,
            )
            for c in problem.constraints
            if not type(c).drawn_in_choose
        ]
    # The region and the curves drawn over it are two kinds of mark already.
    if (handles or conics) and regions is not None:
        label = "correct region" + empty(regions)
        if boxes:
            handles.insert(0, Line2D([], [], color="black", linewidth=1.2, label=label))
        else:
            handles.insert(
                0,
                Patch(
                    facecolor=style.REGION_FACE,
                    edgecolor=style.REGION_EDGE,
                    linewidth=0.8,
                    label=label,
                ),
            )
    if handles and conics:
        handles.append(
            Line2D(
                [],
                [],
                color=style.CONIC_COLOUR,
                alpha=style.CONIC_ALPHA,
                linewidth=style.CONIC_WIDTH,
                label=conics,
            )
        )
    return handles


#: ``conics=True`` draws every curve up to this many per plane; beyond, only those
#: along the region's boundary (400 segments give thousands: a black picture).
MAX_CONICS = 300


def along_boundary(
    lines: Sequence[Array], region: BaseGeometry, bounds: Sequence[float]
) -> list[Array]:
    """The polylines of which a stretch (1e-3 of the diagonal) lies on the region's boundary.

    >>> import numpy as np, shapely
    >>> on = np.array([[0.0, 0.0], [1.0, 0.0]]); across = np.array([[0.5, -1.0], [0.5, 2.0]])
    >>> [len(x) for x in along_boundary([on, across], shapely.box(0, 0, 1, 1), (-2, -2, 2, 2))]
    [2]
    """
    if region.is_empty or not lines:
        return []
    x0, y0, x1, y1 = bounds
    diagonal = math.hypot(x1 - x0, y1 - y0)
    edge = region.boundary.buffer(1e-5 * diagonal)
    geoms = np.array([shapely.LineString(line) for line in lines], dtype=object)
    keep = shapely.length(shapely.intersection(geoms, edge)) > 1e-3 * diagonal
    return [line for line, k in zip(lines, keep, strict=True) if k]


def binds(own: BaseGeometry, final: BaseGeometry, bounds: Sequence[float]) -> bool:
    """Whether a constraint's own region bounds the correct region somewhere.

    True when a stretch of the correct region's boundary (longer than 1e-3 of
    the rectangle's diagonal) lies on the constraint's boundary, away from the
    rectangle's edges (both regions end there when the rectangle cuts them);
    "on" is within 1e-5 of the diagonal, well above the regions' tolerance.
    An empty correct region binds nothing.

    Examples
    --------
    >>> import shapely
    >>> final = shapely.box(0, 0, 1, 1)
    >>> binds(shapely.box(0, 0, 1, 1), final, (0, 0, 2, 2))
    True
    >>> binds(shapely.box(0, 0, 1.5, 1.5), final, (0, 0, 2, 2))
    False
    >>> binds(shapely.box(0, 0, 2, 2), shapely.box(0, 0, 2, 2), (0, 0, 2, 2))
    False
    """
    if final.is_empty or own.is_empty:
        return False
    x0, y0, x1, y1 = bounds
    diagonal = math.hypot(x1 - x0, y1 - y0)
    near = 1e-5 * diagonal
    frame = shapely.box(*bounds).boundary.buffer(near)
    edge = shapely.difference(own.boundary, frame)
    shared = shapely.intersection(final.boundary, edge.buffer(near))
    return bool(shared.length > 1e-3 * diagonal)
