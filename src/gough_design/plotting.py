"""Figures of correct regions: the pipeline's picture at the edge of the package.

One axes per design plane, drawn with the object-oriented matplotlib API on a
bare :class:`matplotlib.figure.Figure` (no pyplot state, no window), so it
works headless and in threads.  The conventions follow the seed paper's
figures: the correct region filled grey (figures 5, 6, 8), the curves used by
the algorithm in thin lines (figures 6, 7), another constraint's region
outlined with a dashed line (figure 9).

Nothing here computes geometry that the rest of the package does not: the
regions come from :func:`~gough_design.region.correct_region`, the curves
from :func:`~gough_design.region.design_curves` and
:func:`~gough_design.conics.polylines`.
"""

from __future__ import annotations

import dataclasses
import math
import re
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import shapely
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch, Rectangle
from matplotlib.path import Path
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from . import style
from .conics import polylines
from .constraints import Constraint
from .output import significant
from .problem import Problem
from .progress import Progress
from .region import contour_constraints, correct_region, design_curves, resolve_tolerance
from .units import BOUND_DIMENSION
from .vocabulary import BoxClass, Side

__all__ = [
    "DISPLAY_RELATIVE_TOLERANCE",
    "PAVING_CLASSES",
    "constraint_label",
    "default_design",
    "equal_aspect_3d",
    "figure",
    "levels_figure",
    "path_runs",
    "region_path",
    "workspace_figure",
    "workspace_pose",
]

Array = NDArray[np.float64]
Key = int | None
PavingBox = tuple[tuple[float, float, float, float], str]

#: The classes a paving box may have.
PAVING_CLASSES = tuple(BoxClass)

_PALETTE = style.PALETTE
_REGION_FACE = "#BDBDBD"
_REGION_EDGE = "#333333"
_PAVING_FACE = {"inner": _REGION_FACE, "boundary": "#E69F00", "outer": "#F2F2F2"}
# Box edges a shade darker than the faces show the paving's subdivision.
_PAVING_EDGE = {"inner": "#A6A6A6", "boundary": "#B87800", "outer": "#E4E4E4"}
_PAVING_ALPHA = {"inner": 1.0, "boundary": 0.55, "outer": 1.0}
_PAVING_LABEL = {"inner": "inner boxes", "boundary": "boundary boxes", "outer": "outer boxes"}
# Seed figure 9 draws the workspace (leg length) region dashed.
_CONIC_COLOUR, _CONIC_WIDTH, _CONIC_ALPHA = "0.1", 0.4, 0.6
_OUTLINE_WIDTH = 1.6
_KIND_STYLE = {"leg_velocity": "-", "leg_length": (0, (5, 2.5)), "joint_angle": (0, (6, 2, 1.5, 2))}

#: Tolerance of the drawn curves, as a share of the rectangle's diagonal:
#: well below a pixel at report sizes, and cheap.
DISPLAY_RELATIVE_TOLERANCE = 1e-3
# Margin around the design rectangle, as a share of its sides.
_MARGIN = 0.03
_SINGLE_SIZE = (6.0, 6.0)
_CELL_SIZE = 3.4
_XLABEL = "R1 (base joint radius)"
_YLABEL = "r1 (platform joint radius)"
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
        class outside :data:`PAVING_CLASSES`.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> from gough_design.plotting import figure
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
    boxes = _check_paving(paving, keys) if paving is not None else None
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
    fig, axes = _layout(problem, units, ax)
    bounds = problem.plane.bounds
    display_tol = DISPLAY_RELATIVE_TOLERANCE * problem.plane.diagonal
    counts: list[tuple[int, int]] = []  # curves drawn, curves found, per plane
    for key, ax in zip(keys, axes, strict=True):
        if key is not None:
            ax.set_title(f"leg {key}", fontsize=10)
        if boxes is not None and key in boxes:
            _draw_paving(ax, *boxes[key])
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
        _draw_frame(ax, bounds)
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


# --- layout -----------------------------------------------------------------


def legend_columns(fig: Figure, handles: Sequence[Any], most: int, fontsize: float = 9) -> int:
    """How many legend columns fit across the figure: at most ``most``, at least one.

    A label takes about 0.55 of the font size per character, plus its swatch:
    more columns of long labels would run off the figure's sides.

    >>> from matplotlib.figure import Figure
    >>> from matplotlib.lines import Line2D
    >>> short = [Line2D([], [], label="a") for _ in range(3)]
    >>> long = [Line2D([], [], label="leg velocity ≤ 0.35 m/s along the path")] * 3
    >>> fig = Figure(figsize=(6, 4))
    >>> legend_columns(fig, short, 3), legend_columns(fig, long, 3)
    (3, 1)
    """
    if not handles:
        return 1
    longest = max(len(str(h.get_label())) for h in handles)
    per_label = (0.55 * longest + 4.5) * fontsize / 72  # inches: text, swatch, gap
    fits = int(0.95 * fig.get_figwidth() // per_label)
    return max(1, min(most, len(handles), fits))


def _layout(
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
    size = (_SINGLE_SIZE[0], height) if n == 1 else (_CELL_SIZE * ncols, _CELL_SIZE * nrows + 0.6)
    unit = f", {units}" if units else ""
    xlabel, ylabel = _XLABEL.replace(")", f"{unit})"), _YLABEL.replace(")", f"{unit})")
    mx, my = _MARGIN * (x1 - x0), _MARGIN * (y1 - y0)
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


def _draw_frame(ax: Axes, bounds: Sequence[float]) -> None:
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


# --- regions ----------------------------------------------------------------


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
    for poly in _polygons(region):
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


def _polygons(region: BaseGeometry) -> list[shapely.Polygon]:
    """The non-empty polygons of a (multi)polygon or collection."""
    out = []
    for part in shapely.get_parts(region):
        if part.geom_type == "Polygon" and not part.is_empty:
            out.append(part)
        elif part.geom_type in ("MultiPolygon", "GeometryCollection"):
            out.extend(_polygons(part))
    return out


def _draw_region(ax: Axes, region: BaseGeometry, bounds: Sequence[float], *, filled: bool) -> None:
    if region.is_empty:
        return
    if filled:
        ax.add_patch(
            PathPatch(
                region_path(region),
                facecolor=_REGION_FACE,
                edgecolor=_REGION_EDGE,
                linewidth=0.8,
                zorder=2,
                gid="correct-region",
            )
        )
    else:
        _draw_lines(ax, _curved_boundary(region, bounds), "black", "-", 1.2, "correct-region")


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
        parts = len(_polygons(region))
        label = f"area {significant(region.area)}{square}" + (
            f" ({parts} parts)" if parts > 1 else ""
        )
        covered = region
    elif boxes is not None:
        xy, cls = boxes
        areas = (xy[:, 2] - xy[:, 0]) * (xy[:, 3] - xy[:, 1])
        inner = float(areas[cls == "inner"].sum())
        upper = inner + float(areas[cls == "boundary"].sum())
        label = f"area in [{significant(inner)}, {significant(upper)}]{square}"
        keep = cls != "outer"
        covered = shapely.union_all(shapely.box(*xy[keep].T)) if keep.any() else None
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
            colors=_CONIC_COLOUR,
            linewidths=_CONIC_WIDTH,
            alpha=_CONIC_ALPHA,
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


def _overlays(problem: Problem, tolerance: float | None, units: str | None) -> list[_Overlay]:
    if len(problem.constraints) < 2:
        return []
    return [
        _Overlay(
            constraint_label(c, units),
            _PALETTE[j % len(_PALETTE)],
            _KIND_STYLE.get(c.kind, "-"),
            correct_region(dataclasses.replace(problem, constraints=(c,)), tolerance),
        )
        for j, c in enumerate(problem.constraints)
        # a kind with neither conics nor a certified contour has no outline
        if c.exact_limit(True) is None or _contoured(problem, j)
    ]


def _contoured(problem: Problem, j: int) -> bool:
    """Whether constraint ``j`` is drawn with certified contours (it then has an outline)."""
    return j in contour_constraints(problem)


# A bound as the labels write it: a number (``:g`` format) or a closing bracket.
_BOUND_TOKEN = re.compile(r"\]|\d(?:[\d.]|[eE][-+]?)*")


def constraint_label(c: Constraint, units: str | None = None) -> str:
    """A short legend label for a constraint, in the problem file's words.

    Parameters
    ----------
    c : Constraint
    units : str, optional
        The problem's length unit (``"mm"``): written after the bound of a
        length (``mm``) or a speed (``mm/s``).  Angles keep their degree sign;
        other kinds are left as they are.

    Examples
    --------
    >>> from gough_design import LegLength, LegVelocity
    >>> constraint_label(LegLength(min=0.6, max=1.4))
    'leg length in [0.6, 1.4]'
    >>> constraint_label(LegLength(min=600, max=1400), "mm")
    'leg length in [600, 1400] mm'
    >>> constraint_label(LegVelocity(max=8, along_path=True), "mm")
    'leg velocity ≤ 8 mm/s along the path'
    """
    label = c.label()
    dimension = BOUND_DIMENSION.get(c.kind)
    if not units or dimension is None:
        return label
    unit = units if dimension == "length" else f"{units}/s"
    ends = [m.end() for m in _BOUND_TOKEN.finditer(label)]
    if not ends:
        return f"{label} ({unit})"
    return f"{label[: ends[-1]]} {unit}{label[ends[-1] :]}"


def _draw_outline(
    ax: Axes, region: BaseGeometry, bounds: Sequence[float], colour: str, style: Any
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
    lines = _curved_boundary(region, bounds)
    _draw_lines(ax, lines, colour, style, _OUTLINE_WIDTH, "constraint-outline")


def _curved_boundary(region: BaseGeometry, bounds: Sequence[float]) -> list[Array]:
    """A region's boundary less the rectangle's edges, which the frame draws."""
    x0, y0, x1, y1 = bounds
    frame = shapely.box(*bounds).exterior.buffer(1e-9 * math.hypot(x1 - x0, y1 - y0))
    rest = shapely.line_merge(shapely.difference(region.boundary, frame))
    return [
        np.asarray(g.coords, dtype=float)
        for g in shapely.get_parts(rest)
        if g.geom_type == "LineString" and not g.is_empty
    ]


def _draw_lines(
    ax: Axes, lines: list[Array], colour: str, style: Any, width: float, gid: str
) -> None:
    if lines:
        ax.add_collection(
            LineCollection(
                lines,
                colors=colour,
                linestyles=[style],
                linewidths=width,
                zorder=3,
                capstyle="butt",
                gid=gid,
            ),
            autolim=False,
        )


# --- paving -----------------------------------------------------------------


def _check_paving(
    paving: Mapping[Key, Sequence[PavingBox]], keys: Sequence[Key]
) -> dict[Key, tuple[Array, Array]]:
    """Paving as arrays: (n, 4) box bounds and (n,) classes, per plane."""
    out: dict[Key, tuple[Array, Array]] = {}
    for key, items in paving.items():
        if key not in keys:
            raise ValueError(f"paving has a design plane {key!r}; the problem has {list(keys)}")
        items = list(items)
        xy = np.array([b for b, _ in items], dtype=float).reshape(-1, 4)
        cls = np.array([c for _, c in items], dtype=object).astype(str)
        bad = ~np.isin(cls, PAVING_CLASSES)
        if bad.any():
            raise ValueError(
                f"unknown paving box class {cls[bad][0]!r}; expected one of "
                + ", ".join(repr(c) for c in PAVING_CLASSES)
            )
        out[key] = (xy, cls)
    return out


def _draw_paving(ax: Axes, xy: Array, cls: Array) -> None:
    """One collection per class, so thousands of boxes are three artists."""
    for name in PAVING_CLASSES:
        b = xy[cls == name]
        if not len(b):
            continue
        x0, y0, x1, y1 = b.T
        quads = np.stack([np.c_[x0, y0], np.c_[x1, y0], np.c_[x1, y1], np.c_[x0, y1]], axis=1)
        ax.add_collection(
            PolyCollection(
                # An (n, 4, 2) array takes matplotlib's fast path; the stubs
                # only name sequences.
                quads,  # type: ignore[arg-type]
                facecolors=_PAVING_FACE[name],
                edgecolors=_PAVING_EDGE[name],
                linewidths=0.2,
                alpha=_PAVING_ALPHA[name],
                zorder=0.5,
                gid=f"paving-{name}",
            ),
            autolim=False,
        )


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
        present = {c for _, cls in boxes.values() for c in np.unique(cls)}
        handles += [
            Patch(
                facecolor=_PAVING_FACE[n],
                edgecolor=_PAVING_EDGE[n],
                alpha=_PAVING_ALPHA[n],
                linewidth=0.5,
                label=_PAVING_LABEL[n],
            )
            for n in PAVING_CLASSES
            if n in present
        ]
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
                linewidth=_OUTLINE_WIDTH,
                label=o.label + empty(o.regions) + (" (does not bind)" if idle else ""),
            )
        )
    # The region and the curves drawn over it are two kinds of mark already.
    if (handles or conics) and regions is not None:
        label = "correct region" + empty(regions)
        if boxes:
            handles.insert(0, Line2D([], [], color="black", linewidth=1.2, label=label))
        else:
            handles.insert(
                0, Patch(facecolor=_REGION_FACE, edgecolor=_REGION_EDGE, linewidth=0.8, label=label)
            )
    if handles and conics:
        handles.append(
            Line2D(
                [],
                [],
                color=_CONIC_COLOUR,
                alpha=_CONIC_ALPHA,
                linewidth=_CONIC_WIDTH,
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


# --- levels -----------------------------------------------------------------


def _same_region(a: BaseGeometry, b: BaseGeometry, tolerance: float) -> bool:
    """Whether two regions drawn at ``tolerance`` are one: their symmetric difference
    is no wider than the tolerance on each side of the boundary."""
    slack = 2.0 * tolerance * max(a.length, b.length)
    return bool(a.symmetric_difference(b).area <= slack)


def levels_figure(
    problem: Problem,
    constraint: int,
    bounds: Sequence[float],
    *,
    which: str | None = None,
    tolerance: float | None = None,
    units: str | None = None,
) -> Figure:
    """Nested exact regions of one constraint at several bounds, as one labelled map.

    Every other constraint stays as written.  The region for each bound is
    filled in a shade of one colour (the loosest bound lightest) and outlined,
    and the legend names each bound: the map of the speed (angle, length)
    each geometry needs.

    Parameters
    ----------
    problem : Problem
    constraint : int
        Counted from 1.
    bounds : sequence of float
        The bounds (``max``, ``max_deg``, or the leg-length bound ``which``).
    which : {"max", "min"}, optional
        leg_length only; default ``max`` if the constraint has one.
    tolerance : float, optional
        Passed to :func:`~gough_design.correct_region`.
    units : str, optional
        The length unit (``"mm"``): in the axis labels and the bounds.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> fig = levels_figure(demo_problem(), 1, [0.3, 0.32, 0.4])
    >>> [t.get_text() for t in fig.legends[0].get_texts()]
    ['leg velocity ≤ 0.3', 'leg velocity ≤ 0.32', 'leg velocity ≤ 0.4']
    """
    from matplotlib import colormaps

    from .tightest import side_of

    c = problem.constraints[constraint - 1]
    side = side_of(c, which, f"constraint[{constraint}]")
    sign = -1.0 if side is Side.MIN else 1.0
    # Loosest first, so that tighter (smaller) regions are drawn on top.
    order = sorted(bounds, key=lambda b: -sign * b)
    regions = []
    for b in order:
        changed = c.with_bound(side, sign * b)
        cons = tuple(
            changed if j == constraint - 1 else d for j, d in enumerate(problem.constraints)
        )
        regions.append(
            (b, changed, correct_region(dataclasses.replace(problem, constraints=cons), tolerance))
        )
    fig, axes = _layout(problem, units)
    box = problem.plane.bounds
    cmap = colormaps["Blues"]
    handles = []
    tol = resolve_tolerance(problem, tolerance)
    for j, (_b, changed, region_of) in enumerate(regions):
        shade = cmap(0.2 + 0.7 * j / max(len(regions) - 1, 1))
        for key, ax in zip(problem.plane_keys, axes, strict=True):
            region = region_of[key]
            if key is not None:
                ax.set_title(f"leg {key}", fontsize=10)
            if not region.is_empty:
                ax.add_patch(
                    PathPatch(
                        region_path(region),
                        facecolor=shade,
                        edgecolor="0.15",
                        linewidth=0.7,
                        zorder=2 + j * 0.01,
                        gid=f"level-{j}",
                    )
                )
        empty = all(g.is_empty for g in region_of.values())
        # A bound that does not bind leaves the looser level's region, which the
        # tighter one then hides: the legend says so.
        same = (
            j > 0
            and not empty
            and all(_same_region(region_of[k], regions[j - 1][2][k], tol) for k in region_of)
        )
        note = (
            " (empty)"
            if empty
            else (f" (the same region as at {regions[j - 1][0]:g})" if same else "")
        )
        handles.append(
            Patch(facecolor=shade, edgecolor="0.15", label=constraint_label(changed, units) + note)
        )
    for ax in axes:
        _draw_frame(ax, box)
    title = f"{problem.title or 'correct region'}: constraint {constraint} at {len(bounds)} bounds"
    title = "\n".join(textwrap.wrap(title, width=56))
    if len(axes) == 1:
        axes[0].set_title(title, fontsize=11)
    else:
        fig.suptitle(title, fontsize=11)
    # Tightest bound first in the legend.
    fig.legend(
        handles=handles[::-1],
        loc="outside lower center",
        ncols=legend_columns(fig, handles, 3, fontsize=9),
        fontsize=9,
        frameon=False,
    )
    return fig


# --- workspace --------------------------------------------------------------

_SPEED_CMAP = "viridis"
_NO_SPEED_COLOUR = "0.55"
_BOX_COLOUR = style.BOX
_BASE_COLOUR = "0.25"
_PLATFORM_COLOUR = style.PLATFORM_JOINT
_LEG_COLOUR = style.LEG
_PATH_COLOUR = style.PATH
# Rapid (G0) moves: thinner dashes in the speed's colour over a dark edge, so a
# rapid move never reads as a cut at the same speed.
#: The platform frame's x, y, z axes along a path that turns (red, green, blue).
_FRAME_COLOURS = ("#D62728", "#2CA02C", "#1F77B4")
#: At most this many frames are drawn along a path (one every so many moves).
_FRAMES = 24
#: A frame's axes, as a share of the workspace's largest extent.
_FRAME_SIZE = 0.07
_RAPID_DASH = (0, (3, 2))
_RAPID_WIDTH, _RAPID_EDGE, _RAPID_EDGE_WIDTH = 1.1, "0.1", 2.5
_CUT_WIDTH = 1.6
# The legend's colour-map swatch: at most this many colours.
_SWATCH_COLOURS = 6
# The workspace figure's fixed layout (figure fractions): robot, workspace, colour bar.
_ROBOT_PANEL = (0.0, 0.1, 0.42, 0.76)
_ZOOM_PANEL = (0.48, 0.1, 0.36, 0.76)
_BAR_PANEL = (0.92, 0.28, 0.013, 0.45)  # clear of the z label, room for 4-digit ticks
_Z_TICKS, _Z_LABELPAD = 4, 3


def _rapid_effects() -> list[Any]:
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=_RAPID_EDGE_WIDTH, foreground=_RAPID_EDGE)]


def _speed_swatch(
    values: Array, cmap: Any, norm: Any, dash: Any, width: float, label: str, edge: bool
) -> LineCollection:
    """A legend entry for a path coloured by speed: the colours of its speeds, in order.

    A proxy artist (never drawn in the axes): :class:`_SwatchHandler` draws
    one short segment per colour, side by side.
    """
    speeds = np.unique(values[np.isfinite(values)])
    if len(speeds) > _SWATCH_COLOURS:
        speeds = speeds[np.linspace(0, len(speeds) - 1, _SWATCH_COLOURS).round().astype(int)]
    proxy = LineCollection(
        [],
        colors=[cmap(norm(float(v))) for v in speeds],
        linestyles=[dash],
        linewidths=width,
        label=label,
    )
    if edge:
        proxy.set_path_effects(_rapid_effects())
    return proxy


def _swatch_handler() -> Any:
    from matplotlib.legend_handler import HandlerBase

    class _SwatchHandler(HandlerBase):
        """Draws a :func:`_speed_swatch` proxy as a line of its colours."""

        def create_artists(  # type: ignore[override]
            self,
            legend: Any,
            orig_handle: LineCollection,
            xdescent: float,
            ydescent: float,
            width: float,
            height: float,
            fontsize: float,
            trans: Any,
        ) -> list[Any]:
            colours = orig_handle.get_colors()
            n = max(len(colours), 1)
            x = np.linspace(-xdescent, width - xdescent, n + 1)
            y = 0.5 * height - ydescent
            segments = [np.array([[x[j], y], [x[j + 1], y]]) for j in range(n)]
            swatch = LineCollection(
                segments,
                colors=colours,
                linestyles=orig_handle.get_linestyle(),
                linewidths=orig_handle.get_linewidth(),
                path_effects=orig_handle.get_path_effects(),
                transform=trans,
                capstyle="butt",
            )
            return [swatch]

    return _SwatchHandler()


def path_runs(starts: Array, ends: Array, values: Array) -> tuple[list[Array], Array]:
    """Consecutive segments joined into polylines where they meet and share a value.

    One polyline is one path for matplotlib to build and draw: a G-code
    program of 10^4 moves at a few feeds becomes a few polylines.

    Returns
    -------
    lines : list of (m, 3) arrays
        The polylines, in order; their consecutive vertex pairs are the
        segments ``(starts[k], ends[k])``, in order.
    run_values : (len(lines),) array
        The value shared by each polyline's segments.

    Examples
    --------
    >>> s = np.array([[0, 0, 0], [1, 0, 0], [5, 5, 5]], float)
    >>> e = np.array([[1, 0, 0], [1, 1, 0], [6, 5, 5]], float)
    >>> lines, v = path_runs(s, e, np.array([2.0, 2.0, 2.0]))
    >>> [len(line) for line in lines], v.tolist()
    ([3, 2], [2.0, 2.0])
    """
    n = len(starts)
    if n == 0:
        return [], np.zeros(0)
    breaks = np.ones(n, dtype=bool)
    if n > 1:
        same_value = (values[1:] == values[:-1]) | (np.isnan(values[1:]) & np.isnan(values[:-1]))
        breaks[1:] = ~(np.all(starts[1:] == ends[:-1], axis=1) & same_value)
    first = np.flatnonzero(breaks)
    last = np.append(first[1:], n)
    lines = [np.vstack([starts[a], ends[a:b]]) for a, b in zip(first, last, strict=True)]
    return lines, values[first]


def default_design(
    problem: Problem, progress: Progress | None = None
) -> tuple[list[float], list[float], bool]:
    """A design to draw: a point inside each plane's region, else the rectangle's centre.

    ``progress`` is :func:`~gough_design.region.correct_region`'s (a long path).

    Returns
    -------
    R1, r1 : list of float
        One value per leg (the same value on every leg for a shared plane).
    inside : bool
        Whether every value lies inside its plane's correct region.
    """
    regions = correct_region(problem, progress=progress)
    x0, y0, x1, y1 = problem.plane.bounds
    legs = problem.robot.legs
    R1, r1 = [0.5 * (x0 + x1)] * legs, [0.5 * (y0 + y1)] * legs
    inside = True
    for key in problem.plane_keys:
        region = regions[key]
        if region.is_empty:
            inside = False
            continue
        p = region.representative_point()
        for leg in problem.legs_of(key):
            R1[leg - 1], r1[leg - 1] = float(p.x), float(p.y)
    return R1, r1, inside


def _per_leg(value: float | Sequence[float], legs: int, name: str) -> Array:
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.shape == (1,):
        v = np.full(legs, v[0])
    if v.shape != (legs,):
        raise ValueError(f"{name}: {v.size} values for {legs} legs; give one or one per leg")
    return v


def workspace_pose(problem: Problem, pose: int | None = None) -> tuple[Array, Array, str]:
    """The platform centre, orientation and a description of the pose drawn.

    ``pose`` is a segment number from 1 (its start is drawn); the default is
    the first segment's start, or the first box's centre when there is no
    segment.

    Raises
    ------
    ValueError
        ``pose`` is not a segment number of the problem.
    """
    segments = problem.segments
    if pose is not None and not 1 <= pose <= len(segments):
        raise ValueError(f"no segment {pose}; the problem has {len(segments)}")
    if segments:
        k = pose or 1
        seg = segments[k - 1]
        name = f" ({seg.name})" if seg.name else ""
        return np.asarray(seg.start, float), seg.rotation, f"start of segment {k}{name}"
    box = problem.boxes[0]
    return 0.5 * (box.lo + box.hi), box.rotation, "centre of box 1"


def orientation_frames(problem: Problem, frames: int = _FRAMES) -> tuple[Array, Array, int] | None:
    """Where the platform's frame is drawn along a path that turns, or None if it never does.

    One frame every ``step`` moves (a turning move's two segments count
    once; at most ``frames`` frames), at the start of the move's first
    segment with that segment's orientation.

    Returns
    -------
    origins : (m, 3) array
    rotations : (m, 3, 3) array
        The orientation there: its columns are the platform's x, y, z axes.
    step : int
        Moves between two frames.
    """
    segs = [s for s in problem.segments if s.orientation != "to"]
    if len(segs) < 1:
        return None
    rot = np.array([s.rotation for s in segs])
    if np.all(rot == rot[0]):
        return None  # one orientation all along: nothing to show
    step = max(1, math.ceil(len(segs) / frames))
    pick = np.arange(0, len(segs), step)
    return np.array([segs[k].start for k in pick]), rot[pick], step


def _draw_frames(zoom: Any, problem: Problem, size: float, handles: list[Any]) -> None:
    """The platform frame (three short axes) every so many moves, on the workspace's panel."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    found = orientation_frames(problem)
    if found is None:
        return
    origins, rotations, step = found
    for k, (colour, axis) in enumerate(zip(_FRAME_COLOURS, "xyz", strict=True)):
        tips = origins + size * rotations[:, :, k]
        zoom.add_collection3d(
            Line3DCollection(
                np.stack([origins, tips], axis=1),
                colors=colour,
                linewidths=1.2,
                gid=f"orientation-{axis}",
            )
        )
    every = "every move" if step == 1 else f"every {step} moves"
    handles.append(
        Line2D(
            [],
            [],
            color=_FRAME_COLOURS[0],
            linewidth=1.2,
            label=f"platform frame x, y, z (red, green, blue), {every}",
        )
    )


def _box_edges(lo: Array, hi: Array) -> Array:
    """The 12 edges of each axis-aligned box: (n, 12, 2, 3)."""
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    pairs = [
        (a, b) for a in range(8) for b in range(a + 1, 8) if np.sum(corners[a] != corners[b]) == 1
    ]
    pts = lo[:, None, :] + corners[None] * (hi - lo)[:, None, :]  # (n, 8, 3)
    idx = np.array(pairs)
    return np.stack([pts[:, idx[:, 0]], pts[:, idx[:, 1]]], axis=2)


def equal_aspect_3d(ax: Any, pts: Array) -> None:
    """Limits around the points and a box aspect from their ranges: one unit, one length."""
    lo_p, hi_p = pts.min(0), pts.max(0)
    span = hi_p - lo_p
    span = np.maximum(span, 0.02 * float(span.max() or 1.0))
    mid = 0.5 * (lo_p + hi_p)
    half = 0.54 * span
    ax.set_xlim(mid[0] - half[0], mid[0] + half[0])
    ax.set_ylim(mid[1] - half[1], mid[1] + half[1])
    ax.set_zlim(mid[2] - half[2], mid[2] + half[2])
    ax.set_box_aspect(tuple(span))


def workspace_figure(
    problem: Problem,
    R1: float | Sequence[float] | None = None,
    r1: float | Sequence[float] | None = None,
    *,
    pose: int | None = None,
    units: str | None = None,
    title: str | None = None,
    progress: Progress | None = None,
) -> Figure:
    """What was checked, in 3D: the path, the boxes and the robot at one pose.

    Segments are drawn as one collection coloured by their ``speed`` (a
    colour bar gives the scale; the legend's swatch shows the colours of the
    speeds drawn), rapid (G0) moves in thinner dashes of the same colours over
    a dark edge; segments without a speed are dashed grey.
    Boxes are wireframes.  The robot is drawn at :func:`workspace_pose`:
    base joints ``A_i = R1_i u_i``, platform joints ``B_i = C + Rot r1_i v_i``,
    and the legs between them.  The axes keep the data's proportions.

    Parameters
    ----------
    problem : Problem
    R1, r1 : float or sequence of float, optional
        The design drawn (one value per leg for per-leg planes).  Default:
        :func:`default_design`.
    pose : int, optional
        Segment number from 1 whose start is drawn.
    units : str, optional
        Length unit for the axis labels (``"mm"``); default ``"length units"``.
    title : str, optional
        Default: the problem's title, else ``"workspace"``.
    progress : callable, optional
        Told how the region of the default design goes (a long path).

    Raises
    ------
    ValueError
        A design with the wrong number of values or outside the design
        rectangle, or a bad ``pose``.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> fig = workspace_figure(demo_problem(), 1.8, 0.3)
    >>> robot, zoom = fig.axes[:2]
    >>> [c.get_gid() for c in robot.collections if c.get_gid() in ("path-overview", "legs")]
    ['path-overview', 'legs']
    >>> [c.get_gid() for c in zoom.collections if c.get_gid() == "path"]
    ['path']
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    legs = problem.robot.legs
    inside: bool | None = None
    if R1 is None or r1 is None:
        dR1, dr1, inside = default_design(problem, progress)
        R1 = dR1 if R1 is None else R1
        r1 = dr1 if r1 is None else r1
    R1v, r1v = _per_leg(R1, legs, "R1"), _per_leg(r1, legs, "r1")
    x0, y0, x1, y1 = problem.plane.bounds
    for name, v, lo, hi in (("R1", R1v, x0, x1), ("r1", r1v, y0, y1)):
        bad = (v < lo) | (v > hi) | ~np.isfinite(v)
        if bad.any():
            raise ValueError(
                f"{name}: {v[bad][0]:g} is outside the design rectangle [{lo:g}, {hi:g}]"
            )
    C, Rot, where = workspace_pose(problem, pose)
    A = R1v[:, None] * problem.robot.base_dirs
    B = C + (Rot @ (r1v[:, None] * problem.robot.platform_dirs).T).T

    # A fixed layout: constrained layout would draw the figure twice.
    fig = Figure(figsize=(12.0, 6.0))
    # The panels do not overlap: a 3D axes draws its z label beyond its right
    # edge, and that label must not land in the next panel (or on the colour bar).
    ax: Any = fig.add_axes(_ROBOT_PANEL, projection="3d")
    zoom: Any = fig.add_axes(_ZOOM_PANEL, projection="3d")
    handles: list[Any] = []
    robot_pts = [A, B]
    work_pts = [C[None]]
    if problem.segments:
        starts = np.array([s.start for s in problem.segments])
        ends = np.array([s.end for s in problem.segments])
        speed = np.array([np.nan if s.speed is None else s.speed for s in problem.segments])
        timed = np.isfinite(speed)
        work_pts += [starts, ends]
        # The robot's panel: the path in one colour, joined runs (one path each).
        lines, _ = path_runs(starts, ends, np.zeros(len(starts)))
        ax.add_collection3d(
            Line3DCollection(lines, colors=_PATH_COLOUR, linewidths=1.0, gid="path-overview")
        )
        norm = None
        if timed.any():
            from matplotlib.colors import Normalize

            lo_s, hi_s = float(speed[timed].min()), float(speed[timed].max())
            if hi_s <= lo_s:
                lo_s, hi_s = lo_s - 0.5 * max(abs(lo_s), 1.0), hi_s + 0.5 * max(abs(hi_s), 1.0)
            norm = Normalize(lo_s, hi_s)
            rapid = np.array([s.rapid for s in problem.segments])
            cut, fast = timed & ~rapid, timed & rapid
            drawn = None
            dashes: list[tuple[NDArray[np.bool_], Any, float, str, str]] = [
                (cut, "solid", _CUT_WIDTH, "path", "path (colour: speed)"),
                (fast, _RAPID_DASH, _RAPID_WIDTH, "path-rapid", "rapid moves, G0 (colour: speed)"),
            ]
            for which, dash, width, gid, label in dashes:
                if not which.any():
                    continue
                lines, values = path_runs(starts[which], ends[which], speed[which])
                path = Line3DCollection(
                    lines, cmap=_SPEED_CMAP, norm=norm, linewidths=width, linestyles=[dash], gid=gid
                )
                path.set_array(values)
                if gid == "path-rapid":
                    path.set_path_effects(_rapid_effects())
                zoom.add_collection3d(path)
                drawn = drawn or path
                handles.append(
                    _speed_swatch(
                        values, path.cmap, norm, dash, width, label, edge=gid == "path-rapid"
                    )
                )
            assert drawn is not None
            unit = units or "length units"
            cax = fig.add_axes(_BAR_PANEL)
            fig.colorbar(drawn, cax=cax, label=f"speed along the path ({unit}/s)")
        if (~timed).any():
            lines, _ = path_runs(starts[~timed], ends[~timed], np.zeros(int((~timed).sum())))
            zoom.add_collection3d(
                Line3DCollection(
                    lines,
                    colors=_NO_SPEED_COLOUR,
                    linewidths=1.0,
                    linestyles=[(0, (4, 2))],
                    gid="path-no-speed" if norm is not None else "path",
                )
            )
            handles.append(
                Line2D(
                    [],
                    [],
                    color=_NO_SPEED_COLOUR,
                    linestyle=(0, (4, 2)),
                    label="segments without a speed" if norm is not None else "segments",
                )
            )
    if problem.segments:
        extent = np.vstack(work_pts)
        size = _FRAME_SIZE * float(np.ptp(extent, axis=0).max() or 1.0)
        _draw_frames(zoom, problem, size, handles)
    if problem.boxes:
        box_lo = np.array([b.lo for b in problem.boxes])
        box_hi = np.array([b.hi for b in problem.boxes])
        edges = _box_edges(box_lo, box_hi).reshape(-1, 2, 3)
        for target in (ax, zoom):
            target.add_collection3d(
                Line3DCollection(edges, colors=_BOX_COLOUR, linewidths=0.8, alpha=0.8, gid="boxes")
            )
        work_pts += [box_lo, box_hi]
        handles.append(Line2D([], [], color=_BOX_COLOUR, linewidth=0.8, label="boxes"))
    for ring, colour, label, gid in (
        (A, _BASE_COLOUR, "base joints A_i", "base"),
        (B, _PLATFORM_COLOUR, "platform joints B_i", "platform"),
    ):
        closed = np.vstack([ring, ring[:1]])
        ax.add_collection3d(
            Line3DCollection([closed], colors=colour, linewidths=1.0, gid=f"{gid}-outline")
        )
        ax.scatter(*ring.T, color=colour, s=18, depthshade=False, gid=f"{gid}-joints")
        handles.append(
            Line2D([], [], color=colour, marker="o", markersize=4, linewidth=1.0, label=label)
        )
    ax.add_collection3d(
        Line3DCollection(np.stack([A, B], axis=1), colors=_LEG_COLOUR, linewidths=2.2, gid="legs")
    )
    handles.append(Line2D([], [], color=_LEG_COLOUR, linewidth=2.2, label="legs"))
    for target in (ax, zoom):
        target.scatter(*C, color="black", marker="x", s=30, depthshade=False, gid="centre")
    handles.append(
        Line2D([], [], color="black", marker="x", linestyle="none", label="platform centre C")
    )
    unit = f" ({units})" if units else ""
    for target, pts in ((ax, robot_pts + work_pts), (zoom, work_pts)):
        equal_aspect_3d(target, np.vstack(pts))
        target.set_xlabel(f"x{unit}", fontsize=9)
        target.set_ylabel(f"y{unit}", fontsize=9)
        # Few z ticks: a flat workspace (a pocket's 10 mm over 60) has a short z axis.
        target.zaxis.set_major_locator(MaxNLocator(_Z_TICKS))
        target.set_zlabel(f"z{unit}", fontsize=9, labelpad=_Z_LABELPAD)
        target.tick_params(labelsize=7)
    if len(set(R1v.tolist())) == 1 and len(set(r1v.tolist())) == 1:
        u = f" {units}" if units else ""
        design = f"R1 = {R1v[0]:.4g}{u}, r1 = {r1v[0]:.4g}{u}"
    else:
        design = "per-leg design"
    if inside is not None:
        design += " (inside the region)" if inside else " (no correct design: rectangle centre)"
    n_seg, n_box = len(problem.segments), len(problem.boxes)
    what = " and ".join(
        t for t in (f"{n_seg} segments" if n_seg else "", f"{n_box} boxes" if n_box else "") if t
    )
    ax.set_title(f"robot {design}\nat the {where}", fontsize=9)
    zoom.set_title(f"the workspace checked: {what}", fontsize=9)
    head = title or problem.title or "workspace"
    fig.suptitle("\n".join(textwrap.wrap(head, width=90)), fontsize=12)
    fig.legend(
        handles=handles,
        loc="lower center",
        ncols=4,
        fontsize=8,
        frameon=False,
        handlelength=3.0,
        handler_map={LineCollection: _swatch_handler()},
    )
    return fig
