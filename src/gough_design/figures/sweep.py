"""The figure of a sweep (``DIR/sweep.png``, and ``DIR/sweep.svg`` its vector copy).

Top: small multiples of the regions over one or two swept parameters (the
first two with more than one value; the panels' columns are the first, their
rows the second, at most :data:`MAX_PANELS` values each, evenly picked with
both ends), every other parameter at the best grid point's value.  Each
panel marks its slice's best node (a dot); the sweep's best design is a star
in its panel; a grid point whose best design is a singular robot (passed
over for the best, ``best.json``'s ``singular``) says so in its title.
Bottom: the area and the best margin against each swept parameter, the
others at the best grid point's values (the curves through the best design).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..sweep_settings import Axis
from . import style

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..sweep import Sweep

__all__ = ["DPI", "MAX_PANELS", "PANEL", "sweep_figure"]

#: The most values of one parameter drawn as panels.
MAX_PANELS = 6
#: A panel's side, in inches.
PANEL = 2.0
#: The resolution of ``sweep.png``: enough to print the figure at its size (``sweep.svg``,
#: written beside it, is the vector copy).
DPI = 200
_COLOURS = style.PALETTE


def _picked(n: int, most: int) -> list[int]:
    """At most ``most`` of ``range(n)``, evenly spread, both ends kept.

    >>> _picked(10, 4), _picked(3, 6)
    ([0, 3, 6, 9], [0, 1, 2])
    """
    if n <= most:
        return list(range(n))
    return sorted({round(j * (n - 1) / (most - 1)) for j in range(most)})


def _strides(axes: Sequence[Axis]) -> list[int]:
    return [math.prod(len(a.values) for a in axes[j + 1 :]) for j in range(len(axes))]


def _position(axes: Sequence[Axis], index: int) -> list[int]:
    """The value positions of grid point ``index`` on each axis."""
    out = []
    for axis, stride in zip(axes, _strides(axes), strict=True):
        out.append(index // stride % len(axis.values))
    return out


def sweep_figure(
    sweep: Sweep,
    read_slice: Callable[[int], Mapping[str, Any]],
    best: Mapping[str, Any],
) -> Figure:
    """The figure: regions over one or two parameters, area and margin along each.

    ``read_slice(k)`` gives grid point k's slice record: only the panels' and the
    curves' grid points are read (at most 36 and the sum of the axes' lengths).
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from .plane import region_path

    axes = list(sweep.axes)
    strides = _strides(axes)
    centre = _position(axes, best["index"]) if best.get("index") is not None else [0] * len(axes)
    varying = [j for j, a in enumerate(axes) if len(a.values) > 1]
    shown = varying[:2]
    cols_at = _picked(len(axes[shown[0]].values), MAX_PANELS) if shown else [0]
    rows_at = _picked(len(axes[shown[1]].values), MAX_PANELS) if len(shown) > 1 else [0]
    ncols = max(len(cols_at), len(varying), 1)
    nrows = len(rows_at)
    lines = 1 if varying else 0
    # No constrained layout: with dozens of panels it took most of the figure's seconds.
    # Square cells of PANEL inches (the panels are square, aspect equal, so a cell of
    # another shape is white space), gaps just wide enough for the tick labels and the
    # curves' right-hand axis, just tall enough for two title lines and the R1 label.
    gap_w, gap_h = 1.0, 0.62
    left, right, bottom, top = 0.6, 0.45, 0.5, 0.7
    curve = 0.85 * PANEL if lines else 0.0
    width = left + ncols * PANEL + (ncols - 1) * gap_w + right
    height = bottom + nrows * PANEL + curve + (nrows - 1 + lines) * gap_h + top
    fig = Figure(figsize=(width, height), dpi=DPI)
    cell_h = (nrows * PANEL + curve) / (nrows + lines)
    grid = fig.add_gridspec(
        nrows + lines,
        ncols,
        height_ratios=[1.0] * nrows + [0.85] * lines,
        left=left / width,
        right=1 - right / width,
        bottom=bottom / height,
        top=1 - top / height,
        wspace=gap_w / PANEL,
        hspace=gap_h / cell_h,
    )
    plane = sweep.problem(0).plane
    # a swept [plane] bound: each panel has its own rectangle (loading it is cheap then)
    own_plane = any(a.key.startswith("plane.") for a in axes)
    first = None
    for r, row_k in enumerate(rows_at):
        for c, col_k in enumerate(cols_at):
            pos = list(centre)
            if shown:
                pos[shown[0]] = col_k
            if len(shown) > 1:
                pos[shown[1]] = row_k
            index = sum(p * s for p, s in zip(pos, strides, strict=True))
            share = None if own_plane else first
            ax = fig.add_subplot(grid[r, c], sharex=share, sharey=share)
            first = first or ax
            record = read_slice(index)
            import shapely

            for j, plane_row in enumerate(record["planes"]):
                region = shapely.from_wkb(bytes.fromhex(plane_row["wkb"]))
                colour = _COLOURS[j % len(_COLOURS)]
                if not region.is_empty:
                    from matplotlib.patches import PathPatch

                    ax.add_patch(
                        PathPatch(
                            region_path(region),
                            facecolor=colour,
                            alpha=0.45,
                            edgecolor=colour,
                            linewidth=0.8,
                        )
                    )
                if plane_row["R1"] is not None:
                    ax.plot(plane_row["R1"], plane_row["r1"], ".", color="black", markersize=4)
            if index == best.get("index"):
                for plane_row in record["planes"]:
                    ax.plot(
                        plane_row["R1"],
                        plane_row["r1"],
                        "*",
                        color=style.CHOSEN,
                        markersize=13,
                        markeredgecolor="black",
                        markeredgewidth=0.6,
                        zorder=5,
                    )
            if all(p["empty"] for p in record["planes"]):
                ax.text(0.5, 0.5, "empty", transform=ax.transAxes, ha="center", fontsize=8)
            rectangle = sweep.problem(index).plane if own_plane else plane
            ax.set_xlim(*rectangle.R1)
            ax.set_ylim(*rectangle.r1)
            ax.set_aspect("equal", adjustable="box")
            ax.tick_params(labelsize=6)
            ax.xaxis.set_major_locator(MaxNLocator(3))
            ax.yaxis.set_major_locator(MaxNLocator(3))
            title = [f"{axes[j].key} = {axes[j].values[pos[j]]:.4g}" for j in shown]
            mark = " (best: star)" if index == best.get("index") else ""
            passed = " (singular robot)" if index in (best.get("singular") or ()) else ""
            text = "\n".join(title) or "the one grid point"
            colour = style.CHOSEN if mark else "black"
            ax.set_title(text + mark + passed, fontsize=6.5, color=colour, pad=3)
            if r == nrows - 1:
                ax.set_xlabel("R1", fontsize=7)
            if c == 0:
                ax.set_ylabel("r1", fontsize=7)
    for c, j in enumerate(varying):
        ax = fig.add_subplot(grid[nrows, c])
        xs, area, margin = [], [], []
        for k, value in enumerate(axes[j].values):
            pos = list(centre)
            pos[j] = k
            index = sum(p * s for p, s in zip(pos, strides, strict=True))
            xs.append(float(value))
            planes = read_slice(index)["planes"]
            area.append(sum(p["area"] for p in planes))
            margins = [p["margin"] for p in planes]
            margin.append(math.nan if None in margins else min(margins))
        ax.plot(xs, area, "o-", color=_COLOURS[0], markersize=3, label="area")
        ax.set_ylabel("area", fontsize=7, color=_COLOURS[0])
        ax.set_xlabel(axes[j].key, fontsize=7)
        ax.tick_params(labelsize=6)
        twin = ax.twinx()
        twin.plot(xs, margin, "s--", color=_COLOURS[2], markersize=3, label="best margin")
        twin.set_ylabel("best margin", fontsize=7, color=_COLOURS[2])
        twin.tick_params(labelsize=6)
        if best.get("index") is not None:
            ax.axvline(float(axes[j].values[centre[j]]), color=style.CHOSEN, linewidth=0.8)
    others = [j for j in range(len(axes)) if j not in shown]
    fixed = ", ".join(f"{axes[j].key} = {axes[j].values[centre[j]]:.4g}" for j in others)
    what = f"{sweep.size} grid points" + (f"; panels at {fixed}" if fixed else "")
    fig.suptitle(f"sweep: {what}", fontsize=8, y=1 - 0.15 / height, va="top")
    return fig
