"""The figures and the HTML page of ``gough-design choose`` (I/O edge of the package).

Every figure is a bare :class:`matplotlib.figure.Figure` (no pyplot, no
window).  The page embeds every figure as a base64 PNG, so it opens offline.
"""

from __future__ import annotations

import base64
import html
import io
import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch

from ._types import Array
from .choose import Choice, choice_summary, pointwise_kinds, pose_text
from .choose.feature import FEATURES, feature_named
from .figures import style
from .figures.plane import region_path
from .figures.region import figure as region_figure
from .figures.style import constraint_label
from .figures.workspace import equal_aspect_3d, path_runs
from .io.fmt import number, significant
from .io.fmt import pose as fmt_pose
from .io.table import Column, Table
from .sliding_features import absent_note, base_joints, figure_pose, is_sliding
from .sweep_report import SweepPart, sweep_record, sweep_section
from .units import quantity_unit

__all__ = [
    "feature_map",
    "feature_maps",
    "check_rows",
    "check_table",
    "html_report",
    "pareto_figure",
    "region_with_nodes",
    "robot_figure",
    "write_choice",
]


#: What a feature's map shows on a sliding robot, where the words differ: the rail
#: coordinates' travel and the rail speed instead of the legs' lengths and speeds.
_SLIDING_TITLES = {"stroke": "stroke: largest rail travel max s - min s"}


def _title(name: str, sliding: bool = False) -> str:
    """A feature in words: ``ratio_2_leg_length`` -> ``constraint 2 (leg length): worst / limit``.

    ``sliding``: the robot is a sliding one (its stroke is the rail travel, its
    ``leg_velocity`` the rail speed).

    >>> _title("ratio_1_leg_velocity"), _title("margin")
    ('constraint 1 (leg speed): worst / limit', "margin: distance to the region's boundary")
    >>> _title("stroke", sliding=True), _title("ratio_1_leg_velocity", sliding=True)
    ('stroke: largest rail travel max s - min s', 'constraint 1 (rail speed): worst / limit')
    """
    if sliding and name in _SLIDING_TITLES:
        return _SLIDING_TITLES[name]
    f = feature_named(name)
    title = f.title if f is not None else name.replace("_", " ")
    if sliding and name.startswith("ratio_") and name.endswith("_leg_velocity"):
        title = title.replace("(leg speed)", "(rail speed)")
    return title


def _is_length(name: str) -> bool:
    """Whether a feature is measured in the problem's length unit (``choose --units``)."""
    f = feature_named(name)
    return f is not None and f.length


def _is_log(name: str) -> bool:
    """Whether a feature is drawn on a log scale where it spans a decade or more."""
    f = feature_named(name)
    return f is not None and f.log


def _unit(name: str, units: str | None = None) -> str:
    """A feature's unit: the problem's length unit when given, else the generic words."""
    if units and _is_length(name):
        return units
    f = feature_named(name)
    return f.unit if f is not None else ""


def _short(name: str) -> str:
    """A feature in an axis label: short (the figure's title says the rest)."""
    f = FEATURES.get(name)
    return f.short if f is not None else name


def _label(name: str, units: str | None = None) -> str:
    """An axis label: the feature in a few words and its unit.

    >>> _label("margin", "mm"), _label("conditioning"), _label("ratio_1_leg_velocity")
    ('margin (mm)', 'worst condition number', 'constraint 1 (leg speed): worst / limit')
    """
    if name.startswith("ratio_"):
        return _title(name)
    unit = _unit(name, units)
    f = FEATURES.get(name)
    words = f.short if f is not None else name.replace("_", " ")
    return f"{words} ({unit})" if unit and name != "conditioning" else words


def _row_words(name: str) -> str:
    """A row of per-leg maps, in a few words: ``constraint 1 (leg speed)``, ``base radius``."""
    f = feature_named(name)
    return f.row_words if f is not None else name.replace("_", " ")


def _bar_unit(bar: Any, text: str) -> None:
    """A colour bar's unit: upright when short (a rotated "m" reads as an "E")."""
    if len(text) <= 4:
        bar.set_label(text, fontsize=7, labelpad=4, rotation=0, va="center", ha="left")
    else:
        bar.set_label(text, fontsize=7, labelpad=2)


def _bar_label(name: str, units: str | None = None) -> str:
    """A colour bar's label: the unit alone (the panel's title says what is shown), so
    that the labels of two rows of panels cannot run into each other."""
    unit = _unit(name, units)
    if not name.startswith("ratio_"):
        return unit
    from .choose.feature import quotient

    return quotient(name.split("_", 2)[2])


def _log_ticks(bar: Any) -> None:
    """At least three labelled ticks on a log colour bar.

    A log scale is used from one decade up: over under 1.5 decades the ticks
    are 1, 2, 5 times the powers of ten, under 3 decades 1 and 3 times, else
    the powers alone; each leaves at least three in the range.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    lo, hi = bar.norm.vmin, bar.norm.vmax
    decades = math.log10(hi / lo)
    subs = (1.0, 2.0, 5.0) if decades < 1.5 else (1.0, 3.0) if decades < 3 else (1.0,)
    bar.ax.yaxis.set_major_locator(LogLocator(base=10, subs=subs, numticks=12))
    bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    bar.ax.yaxis.set_minor_locator(NullLocator())


def _frame(
    ax: Any, choice: Choice, key: int | None, *, labels: bool = True, units: str | None = None
) -> None:
    x0, y0, x1, y1 = choice.problem.plane.bounds
    mx, my = style.MARGIN * (x1 - x0), style.MARGIN * (y1 - y0)
    ax.set_xlim(x0 - mx, x1 + mx)
    ax.set_ylim(y0 - my, y1 + my)
    ax.set_aspect("equal", adjustable="box")
    if labels:
        xlabel, ylabel = style.axis_labels(units)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)


def _chosen(ax: Any, x: float, y: float) -> None:
    ax.plot(
        [x],
        [y],
        marker="*",
        markersize=16,
        color=style.CHOSEN,
        markeredgecolor="black",
        linestyle="none",
        label="chosen design",
        zorder=5,
    )


def _lattice(x: Array, y: Array) -> tuple[float, float, float, Any, Any] | None:
    """(x0, y0, h, ix, iy) when the points lie on one square grid of step h, else None."""
    ux = np.unique(x)
    uy = np.unique(y)
    steps = np.concatenate([np.diff(ux), np.diff(uy)])
    if not steps.size:
        return None
    h = float(steps.min())
    if h <= 0:
        return None
    ix = np.rint((x - ux[0]) / h)
    iy = np.rint((y - uy[0]) / h)
    off = max(float(np.abs(x - ux[0] - ix * h).max()), float(np.abs(y - uy[0] - iy * h).max()))
    if off > 1e-6 * h or ix.max() * iy.max() > 4e6:
        return None
    return float(ux[0]), float(uy[0]), h, ix.astype(int), iy.astype(int)


def _grid_image(values: Array, ix: Any, iy: Any) -> Array:
    """The values on their grid, NaN elsewhere; two rings of cells outside the nodes filled
    from their neighbours, so that clipping to the region leaves no white seam."""
    img = np.full((iy.max() + 1, ix.max() + 1), np.nan)
    img[iy, ix] = values
    for _ in range(2):
        pad = np.pad(img, 1, constant_values=np.nan)
        near = np.stack(
            [pad[1:-1, :-2], pad[1:-1, 2:], pad[:-2, 1:-1], pad[2:, 1:-1]]
        )  # left, right, below, above
        count = np.isfinite(near).sum(axis=0)
        total = np.where(np.isfinite(near), near, 0.0).sum(axis=0)
        fill = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        img = np.where(np.isnan(img), fill, img)
    return img


def _norm(name: str, values: Array) -> Any:
    from matplotlib.colors import Normalize

    finite = values[np.isfinite(values)]
    if not finite.size:
        return Normalize(0.0, 1.0)
    lo, hi = float(finite.min()), float(finite.max())
    # Near a singularity these features blow up: a log scale keeps the rest readable.
    if _is_log(name) and lo > 0 and hi > 10 * lo:
        return LogNorm(lo, hi)
    if hi <= lo:
        lo, hi = lo - 0.5 * (abs(lo) or 1.0), hi + 0.5 * (abs(hi) or 1.0)
    return Normalize(lo, hi)


def _draw_feature(ax: Any, choice: Choice, name: str, leg: int, key: int | None, norm: Any) -> Any:
    """One feature's colours over one design plane; returns the mappable."""
    values = choice.columns[name]
    shown = np.where(np.isfinite(values), values, np.nan)
    x, y = choice.R1[:, leg], choice.r1[:, leg]
    grid = _lattice(x, y) if choice.shared else None
    outline = PathPatch(
        region_path(choice.regions[key]), facecolor="none", edgecolor="0.2", linewidth=0.7
    )
    ax.add_patch(outline)
    if grid is not None:
        x0, y0, h, ix, iy = grid
        img = _grid_image(shown, ix, iy)
        art = ax.imshow(
            img,
            origin="lower",
            extent=(
                x0 - h / 2,
                x0 + (img.shape[1] - 0.5) * h,
                y0 - h / 2,
                y0 + (img.shape[0] - 0.5) * h,
            ),
            interpolation="nearest",
            cmap="viridis",
            norm=norm,
            aspect="auto",
            zorder=1,
        )
        art.set_clip_path(outline)
    else:
        art = ax.scatter(
            x, y, c=shown, s=5, cmap="viridis", marker="s", linewidths=0, rasterized=True, norm=norm
        )
    _frame(ax, choice, key, labels=False)
    if not np.isfinite(values).any():
        note = "infinite at every node\n(singular, or fewer than six legs)"
        ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", va="center", fontsize=7)
    ax.plot(
        [x[choice.best]],
        [y[choice.best]],
        marker="*",
        markersize=11,
        color=style.CHOSEN,
        markeredgecolor="black",
        markeredgewidth=0.6,
        linestyle="none",
        zorder=5,
    )
    return art


def feature_map(choice: Choice, name: str, units: str | None = None) -> Figure:
    """One feature as a map over the region (every leg's plane for per-leg planes).

    ``units``: the problem's length unit (``"mm"``), in the axis labels and
    the colour bar of a length.
    """
    return _maps(choice, [name], units)


def feature_maps(choice: Choice, units: str | None = None) -> Figure:
    """Every feature as a map over the region: small multiples, one colour bar each.

    A shared plane: one panel per feature, the nodes' grid drawn as an image
    clipped to the region.  Per-leg planes: one row per feature, one column
    per leg's plane (each node is one point in every leg's plane).  ``units``:
    the problem's length unit (``"mm"``), in the axis labels and the colour
    bars of lengths.  A log colour bar has at least three labelled ticks.
    """
    return _maps(choice, list(choice.columns), units)


def _maps(choice: Choice, names: list[str], units: str | None = None) -> Figure:
    from matplotlib.ticker import MaxNLocator

    keys = list(choice.regions)
    x0, y0, x1, y1 = choice.problem.plane.bounds
    aspect = (y1 - y0) / (x1 - x0) if x1 > x0 else 1.0
    cells: list[tuple[int, int, str, int | None]]
    if choice.shared:
        ncols = min(3, len(names))
        cells = [(j // ncols, j % ncols, name, None) for j, name in enumerate(names)]
    else:
        ncols = len(keys)
        cells = [(j, k, name, key) for j, name in enumerate(names) for k, key in enumerate(keys)]
    nrows = max(r for r, *_ in cells) + 1
    # A fixed layout (constrained layout would measure every tick label once more).
    panel_w = 2.6 if choice.shared else 1.9
    bar_w = 0.75 if choice.shared else 0.0
    panel_h = panel_w * min(max(aspect, 0.4), 2.0)
    left, bottom, top, gap_w, gap_h = 0.7, 0.5, 0.5, 0.25 if choice.shared else 0.1, 0.45
    right_bar = 0.0 if choice.shared else 0.9
    width = left + ncols * (panel_w + bar_w + gap_w) + right_bar
    # The title wrapped to the figure's width (about 0.6 em a character at 10 pt),
    # the top margin grown by a line for each line it takes beyond the first.
    head = (
        f"{choice.problem.title or 'design'}: features over the design region "
        f"({len(choice.R1)} nodes; star: chosen design; outline: the region)"
    )
    lines = textwrap.wrap(head, width=max(30, int(0.92 * width * 72 / 6.0))) or [head]
    top += 0.17 * (len(lines) - 1)
    height = bottom + nrows * (panel_h + gap_h) + top
    fig = Figure(figsize=(width, height))
    norms = {name: _norm(name, choice.columns[name]) for name in names}
    first_ax = None
    for row, col, name, key in cells:
        leg = 0 if key is None else int(key) - 1
        x = left + col * (panel_w + bar_w + gap_w)
        y = height - top - (row + 1) * panel_h - row * gap_h
        ax = fig.add_axes((x / width, y / height, panel_w / width, panel_h / height))
        first_ax = first_ax or ax
        art = _draw_feature(ax, choice, name, leg, key, norms[name])
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.yaxis.set_major_locator(MaxNLocator(4))
        ax.tick_params(labelsize=7, length=2, pad=1.5)
        last_row = row == nrows - 1 or (choice.shared and row * ncols + col + ncols >= len(names))
        # Ticks on the outer edges only: the panels share one rectangle, and
        # every tick is a costly artist.
        xlabel, ylabel = style.axis_labels(units)
        if last_row:
            ax.set_xlabel(xlabel, fontsize=8, labelpad=1)
        else:
            ax.set_xticks([])
        if col == 0:
            ax.set_ylabel(ylabel, fontsize=8, labelpad=1)
        else:
            ax.set_yticks([])
        if choice.shared:
            ax.set_title(_title(name, is_sliding(choice.problem)), fontsize=8.5, pad=3, y=1.0)
            cax = fig.add_axes(((x + panel_w + 0.08) / width, (y + 0.1 * panel_h) / height,
                                0.1 / width, 0.8 * panel_h / height))  # fmt: skip
            bar = fig.colorbar(art, cax=cax)
            bar.ax.tick_params(labelsize=7, length=2, pad=1)
            bar.ax.minorticks_off()
            if isinstance(norms[name], LogNorm):
                _log_ticks(bar)
            _bar_unit(bar, _bar_label(name, units))
        else:
            if row == 0:
                ax.set_title(f"leg {key}", fontsize=9, pad=3, y=1.0)
            if col == 0:
                words = f"{_row_words(name)}\n{style.axis_labels(units, short=True)[1]}"
                ax.set_ylabel(words, fontsize=8, labelpad=1)
            if col == ncols - 1:
                cax = fig.add_axes(((x + panel_w + 0.12) / width, (y + 0.1 * panel_h) / height,
                                    0.1 / width, 0.8 * panel_h / height))  # fmt: skip
                bar = fig.colorbar(art, cax=cax)
                bar.ax.tick_params(labelsize=7, length=2, pad=1)
                if isinstance(norms[name], LogNorm):
                    _log_ticks(bar)
                _bar_unit(bar, _bar_label(name, units))
    fig.suptitle("\n".join(lines), fontsize=10, y=1 - 0.12 / height, va="top")
    return fig


def region_with_nodes(choice: Choice, units: str | None = None) -> Figure:
    """The design region (the region figure, every constraint outlined), nodes, the choice.

    One legend names every mark: the region figure's (each constraint's own region
    when there are several, the correct region), the nodes the objective
    chose among, those below the margin floor, and the chosen design.
    ``units``: the problem's length unit, as :func:`~gough_design.figures.region.figure`
    takes it (axis labels, area, the constraints' bounds).
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig = region_figure(choice.problem, regions=choice.regions, units=units)
    low = ~choice.eligible
    for k, ax in enumerate(fig.axes):
        leg = 0 if choice.shared else k
        x, y = choice.R1[:, leg], choice.r1[:, leg]
        ax.plot(x[low], y[low], ".", markersize=1.2, color=style.BELOW_FLOOR, zorder=3.5)
        ax.plot(x[~low], y[~low], ".", markersize=1.2, color=style.NODE, zorder=3.5)
        _chosen(ax, x[choice.best], y[choice.best])
    handles: list[Any] = []
    for old in list(fig.legends):
        handles += list(old.legend_handles)
        old.remove()
    labels = [h.get_label() for h in handles]
    if not any(str(t).startswith("correct region") for t in labels):
        handles.insert(
            0,
            Patch(
                facecolor=style.REGION_FACE,
                edgecolor=style.REGION_EDGE,
                linewidth=0.8,
                label="correct region",
            ),
        )
    pointwise = pointwise_kinds(choice.problem)
    if pointwise:
        from .figures.region import NOT_OUTLINED

        # choose checks them at its nodes: they are not in its region at all.
        handles = [h for h in handles if not str(h.get_label()).endswith(NOT_OUTLINED)]
        # Kinds no region draws hold at the nodes only: the grey
        # region is the other constraints', and says so.
        for h in handles:
            if str(h.get_label()).startswith("correct region"):
                h.set_label("exact region of the other constraints")
        without = constraint_label(pointwise[0], sliding=is_sliding(choice.problem))
        for ax in fig.axes:
            for t in ax.texts:
                if t.get_text().startswith("area"):
                    t.set_text(f"{t.get_text()} (without {without.split(' ≤')[0]})")
        handles += [
            Line2D(
                [],
                [],
                linestyle="none",
                label=f"{constraint_label(c, units, is_sliding(choice.problem))}: checked at "
                "each node, not drawn"
                + (" (its region: `gough-design region`)" if c.kind == "conditioning" else ""),
            )
            for c in pointwise
        ]
    floor = choice.floor
    dot: dict[str, Any] = {"marker": "o", "linestyle": "none", "markersize": 4}
    handles += [
        Line2D([], [], color=style.NODE, **dot,
               label=f"nodes chosen among: margin >= {floor['floor']:.3g} "
               f"({floor['share']:g} x the largest, {floor['largest_margin']:.3g})"),
        Line2D([], [], color=style.BELOW_FLOOR, **dot, label="nodes below the margin floor"),
        Line2D([], [], marker="*", markersize=12, color=style.CHOSEN, markeredgecolor="black",
               linestyle="none", label="chosen design: " + choice.objective.describe()),
    ]  # fmt: skip
    if not low.any():
        handles = [h for h in handles if h.get_label() != "nodes below the margin floor"]
    # One line per entry below the axes: the figure grows to make room for them.
    width, height = fig.get_size_inches()
    fig.set_size_inches(width, height + 0.17 * max(0, len(handles) - len(labels) // 2))
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=1,
        fontsize=8,
        frameon=False,
    )
    return fig


def pareto_figure(choice: Choice, a: str, b: str, units: str | None = None) -> Figure:
    """Two features of every node, the Pareto front joined, the chosen node starred.

    ``units``: the problem's length unit, in the axis label of a length.
    """
    from .choose.feature import Sense, default_sense
    from .choose.objective import pareto_front, scaled

    # A fixed layout: constrained layout would draw the figure twice.
    fig = Figure(figsize=(6.0, 4.6))
    ax = fig.add_axes((0.13, 0.11, 0.84, 0.78))
    x, y = choice.columns[a], choice.columns[b]
    sa = choice.objective.sense_of(a) or default_sense(a)
    sb = choice.objective.sense_of(b) or default_sense(b)
    ok = choice.eligible
    idx = np.flatnonzero(ok)
    front = idx[pareto_front(scaled(x, sa)[idx], scaled(y, sb)[idx])]
    if (~ok).any():
        ax.plot(x[~ok], y[~ok], ".", color="0.8", markersize=3, label="below the margin floor")
    ax.plot(x[ok], y[ok], ".", color="0.45", markersize=3, label="nodes above the margin floor")
    ax.plot(x[front], y[front], "-o", color=style.NODE, markersize=3, label="Pareto front")
    _chosen(ax, x[choice.best], y[choice.best])
    floor = choice.floor["floor"]
    if floor > 0 and "margin" in (a, b):
        line = ax.axhline if b == "margin" else ax.axvline
        line(floor, color="0.3", linestyle=":", linewidth=1, label=f"margin floor {floor:.3g}")
    ax.set_xlabel(_label(a, units) + (", larger is better" if sa is Sense.MAX else ""))
    ax.set_ylabel(_label(b, units) + (", larger is better" if sb is Sense.MAX else ""))
    for name, values, set_scale in ((a, x, ax.set_xscale), (b, y, ax.set_yscale)):
        finite = values[np.isfinite(values)]
        if _is_log(name) and finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
            set_scale("log")
    ax.legend(fontsize=8)
    ax.set_title(
        f"{_short(a)} against {_short(b)}\n(Pareto front of the nodes above the margin floor)",
        fontsize=10,
    )
    return fig


def robot_figure(choice: Choice, pose: dict[str, Any], units: str | None = None) -> Figure:
    """The chosen robot in 3D at one pose: base and platform joints, the legs.

    ``units``: the problem's length unit, in the axis labels.
    """
    p = choice.problem
    k = choice.best
    R1, r1 = choice.R1[k], choice.r1[k]
    if "segment" in pose:
        seg = p.segments[pose["segment"] - 1]
        C = seg.start + pose["lambda"] * (seg.end - seg.start)
        Rot = seg.rotation
    else:
        box = p.boxes[pose["box"] - 1]
        C = np.asarray(pose["point"], float)
        Rot = box.rotation
    A = R1[:, None] * p.robot.base_dirs
    if is_sliding(p):  # the base joints ride on their rails: A = R1 u + s e
        A = base_joints(p, R1, r1, C, Rot)
    B = C + (Rot @ (r1[:, None] * p.robot.platform_dirs).T).T
    fig = Figure(figsize=(6.0, 5.4))
    ax: Any = fig.add_axes((0.0, 0.0, 0.95, 0.93), projection="3d")
    for ring, colour, name in (
        (A, "0.3", "base joints A_i"),
        (B, style.PLATFORM_JOINT, "platform joints B_i"),
    ):
        closed = np.vstack([ring, ring[:1]])
        ax.plot(*closed.T, color=colour, linewidth=1.2)
        ax.scatter(*ring.T, color=colour, s=20, label=name)
    for i in range(len(A)):
        ax.plot(*np.stack([A[i], B[i]]).T, color=style.LEG, linewidth=2.2)
        ax.text(*((A[i] + B[i]) / 2), str(i + 1), fontsize=8)
    if p.segments:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        starts = np.array([s.start for s in p.segments])
        ends = np.array([s.end for s in p.segments])
        lines, _ = path_runs(starts, ends, np.zeros(len(starts)))
        ax.add_collection3d(
            Line3DCollection(lines, colors=style.PATH, linestyles="--", linewidths=1, gid="path")
        )
    ax.plot([], [], color=style.LEG, linewidth=2.2, label="legs")
    if p.segments:
        ax.plot([], [], color=style.PATH, linestyle="--", linewidth=1, label="segments")
    ax.scatter(*C, color="black", marker="x", s=30, label="platform centre C")
    pts = np.vstack([A, B, C[None], *([starts, ends] if p.segments else [])])
    equal_aspect_3d(ax, pts)  # one length is one length on every axis
    ax.tick_params(labelsize=8)
    unit = f" ({units})" if units else ""
    ax.set_xlabel(f"x{unit}", fontsize=9)
    ax.set_ylabel(f"y{unit}", fontsize=9)
    ax.set_zlabel(f"z{unit}", fontsize=9, labelpad=0)
    ax.legend(fontsize=8, loc="upper left")
    at = "the pose nearest the edge of reach" if is_sliding(p) else "its worst-conditioned pose"
    ax.set_title(f"chosen robot at {at}:\n" + pose_words(pose, p), fontsize=10)
    return fig


def png(fig: Figure, *, tight: bool = False) -> bytes:
    """A figure as PNG bytes (``tight``: cropped to what is drawn, at the cost of one more
    layout pass; for figures whose legend may push the title off the canvas)."""
    buffer = io.BytesIO()
    # Fast zlib: the figures are mostly flat colour, the files barely grow.
    extra: dict[str, Any] = {"bbox_inches": "tight", "pad_inches": 0.08} if tight else {}
    fig.savefig(buffer, format="png", dpi=style.DPI, pil_kwargs={"compress_level": 1}, **extra)
    return buffer.getvalue()


def _num(v: float | None) -> str:
    return "infinite (singular)" if v is None else sig(v)


def sig(x: float | None, digits: int = 3) -> str:
    """``x`` to ``digits`` significant digits as a reader wants it: no exponent for
    everyday sizes, no trailing zeros, the integer part whole (the report's
    :func:`~gough_design.io.fmt.significant`).

    >>> sig(0.719995), sig(48.137), sig(0.0360), sig(1173.49), sig(2.5e-7), sig(None)
    ('0.72', '48.1', '0.036', '1173', '2.5e-07', 'infinite')
    """
    return significant(x, digits, trim=True, infinite="infinite")


def _with(x: float | None, unit: str, digits: int = 3) -> str:
    """``0.72 m``; a degree sign without a space."""
    text = sig(x, digits)
    if not unit or text == "infinite":
        return text
    return f"{text}{unit}" if unit == "°" else f"{text} {unit}"


def _design_words(design: Any, units: str | None = None) -> str:
    """``R1 = 1.8 m, r1 = 0.3 m`` (per leg: ``leg 1: R1 = ..., r1 = ...; ...``), 4 digits."""
    u = units or ""
    if isinstance(design, dict):
        return f"R1 = {_with(design['R1'], u, 4)}, r1 = {_with(design['r1'], u, 4)}"
    return "; ".join(
        f"leg {d['leg']}: R1 = {_with(d['R1'], u, 4)}, r1 = {_with(d['r1'], u, 4)}" for d in design
    )


def pose_words(pose: Mapping[str, Any], problem: Any = None) -> str:
    """A pose as a designer names it: the move's name (a file line), where along it.

    >>> pose_words({"segment": 285, "lambda": 1.0, "name": "cue 285"})
    'cue 285 (segment 285), at its end'
    >>> pose_words({"segment": 2, "lambda": 0.25})
    'segment 2, 25 % along'
    >>> pose_words({"box": 1, "point": [0.1, 0.0, 1.0]}, None)
    'box 1 at (0.1, 0, 1)'
    """
    if "segment" in pose and pose.get("name") is None and problem is not None:
        k = int(pose["segment"])
        name = (
            getattr(problem.segments[k - 1], "name", None)
            if 1 <= k <= len(problem.segments)
            else None
        )
        if name is not None:
            pose = {**pose, "name": name}
    return fmt_pose(pose, sig, style="words")


def _pose_words(pose: Any) -> str:
    """A check record's pose in words: its name (a file line) first, if it has one."""
    if not isinstance(pose, dict):
        return str(pose)
    where = pose_text(pose) if ("segment" in pose or "point" in pose) else ""
    name = pose.get("name")
    return f"{name} ({where})" if name and where else str(name or where)


def _where(b: Any) -> str:
    """A bound row's witness in words: ``leg 2, segment 1 lambda 0, velocity 2``."""
    parts = (
        f"leg {b.leg}" if b.leg is not None else "",
        _pose_words(b.pose) if b.pose is not None else "",
        b.detail,
    )
    return ", ".join(x for x in parts if x)


def _g(v: Any) -> str:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return "infinite" if v == math.inf else number(v, 6)
    return str(v)


def check_rows(problem: Any, check: Mapping[str, Any]) -> list[dict[str, str]]:
    """The chosen design's ``check`` as table rows: one per bound of each constraint.

    Each row: ``constraint`` (its number), ``kind``, ``quantity``, ``worst``
    (the worst value over the workspace), ``bound``, ``ratio`` (worst over
    bound), ``ok`` and ``witness`` (leg and pose where the worst occurs).
    A kind this table does not know gets one row whose witness lists the
    record's other keys as ``key = value``.

    Examples
    --------
    >>> from gough_design import demo_problem, check
    >>> rows = check_rows(demo_problem(), check(demo_problem(), 1.8, 0.3))
    >>> rows[0]["quantity"], rows[0]["bound"], rows[0]["ok"], rows[0]["witness"]
    ('leg speed', '0.32', 'yes', 'leg 2, segment 1 lambda 0, velocity 2')
    """
    from .errors import UnsupportedError

    rows: list[dict[str, str]] = []
    for k, (c, r) in enumerate(zip(problem.constraints, check["constraints"], strict=True), 1):
        head = {
            "constraint": str(k),
            "kind": str(r.get("kind", "")),
            "ok": "yes" if r.get("ok") else "NO",
        }
        try:
            bounds = c.bound_rows(r)
        except UnsupportedError:  # a kind without a ratio still gets its row
            bounds = []
        found: list[tuple[str, Any, Any, Any, str]]
        if bounds and all(b.worst is not None for b in bounds):
            found = [(b.quantity, b.worst, b.bound, b.ratio, _where(b)) for b in bounds]
        else:  # the kind gives its ratio only (or none): list the record's values
            rest = ", ".join(
                f"{key} = {_pose_words(v) if isinstance(v, dict) else _g(v)}"
                for key, v in r.items()
                if key not in ("kind", "ok", "ratio", "max_ratio")
            )
            ratio = max((b.ratio for b in bounds), default="")
            found = [(str(r.get("kind", "")), "", "", ratio, rest)]
        for quantity, worst, bound, ratio, witness in found:
            rows.append(
                {
                    **head,
                    "quantity": quantity,
                    "worst": _g(worst),
                    "bound": _g(bound),
                    "ratio": _g(ratio),
                    "witness": witness,
                }
            )
    return rows


#: The report's check table: a row per bound (:func:`check_rows`).
CHECK_COLUMNS = tuple(
    Column(key)
    for key in ("constraint", "kind", "quantity", "worst", "bound", "ratio", "ok", "witness")
)


def check_table(rows: list[dict[str, str]]) -> str:
    """:func:`check_rows` as an HTML table (escaped); a violated bound's row is marked."""
    marked = [r["ok"] != "yes" for r in rows]
    return Table(CHECK_COLUMNS, rows, marked).html()


#: The problem file shown in the report, at most this many lines (a trajectory of
#: 10^4 moves as tables would make the page unreadable and heavy).
PROBLEM_LINES = 120


def slack_rows(
    problem: Any, check: Mapping[str, Any], units: str | None = None
) -> list[dict[str, str]]:
    """Each bound's slack at a design, in words with units, from its ``check`` answer.

    Keys: ``constraint`` (number and label), ``quantity``, ``worst``, ``limit``,
    ``used`` (the worst over the limit, for a minimum the limit over the worst,
    in %), ``spare`` (how far the worst is from the limit), ``ok``, ``where``.

    Examples
    --------
    >>> from gough_design import demo_problem, check
    >>> row = slack_rows(demo_problem(), check(demo_problem(), 1.8, 0.3), "m")[0]
    >>> row["worst"], row["limit"], row["used"], row["spare"], row["ok"]
    ('0.3 m/s', 'max 0.32 m/s', '93.7 %', '0.02 m/s', 'yes')
    """
    from .errors import UnsupportedError

    rows: list[dict[str, str]] = []
    for k, (c, r) in enumerate(zip(problem.constraints, check["constraints"], strict=True), 1):
        try:
            bounds = c.bound_rows(r)
        except UnsupportedError:
            bounds = []
        label = f"{k}: {constraint_label(c, units, is_sliding(problem))}"
        if not bounds or any(b.worst is None or b.bound is None for b in bounds):
            ratio = max((b.ratio for b in bounds), default=math.nan)
            rows.append(
                {"constraint": label, "quantity": c.kind.replace("_", " "), "worst": "",
                 "limit": "", "used": _percent(ratio), "spare": "",
                 "ok": "yes" if r.get("ok") else "NO", "where": ""}
            )  # fmt: skip
            continue
        for b in bounds:
            unit = quantity_unit(c.kind, b.quantity, units)
            quantity = b.quantity.replace(" (deg)", "").replace(" (a minimum)", "")
            if is_sliding(problem) and c.kind == "leg_velocity":
                quantity = quantity.replace("leg speed", "rail speed")  # what it bounds there
            minimum = "minimum" in b.quantity
            spare = (b.worst - b.bound) if minimum else (b.bound - b.worst)
            where = ", ".join(
                x
                for x in (
                    f"leg {b.leg}" if b.leg is not None else "",
                    pose_words(b.pose, problem) if isinstance(b.pose, dict) else "",
                    b.detail,
                )
                if x
            )
            rows.append(
                {
                    "constraint": label,
                    "quantity": quantity,
                    "worst": _with(b.worst, unit),
                    "limit": ("min " if minimum else "max ") + _with(b.bound, unit),
                    "used": _percent(b.ratio),
                    "spare": _with(spare, unit, 2),
                    "ok": "yes" if b.ratio <= 1 else "NO",
                    "where": where,
                }
            )
    return rows


def _percent(ratio: float) -> str:
    if not math.isfinite(ratio):
        return "infinite" if ratio > 0 else ""
    return f"{100 * ratio:.1f} %"


#: The report's slack table: a row per bound (:func:`slack_rows`), its headings in words.
SLACK_COLUMNS = (
    Column("constraint"),
    Column("quantity"),
    Column("worst"),
    Column("limit"),
    Column("used", "share of the limit"),
    Column("spare", "to spare"),
    Column("ok", "met"),
    Column("where", "where the worst is"),
)


def _slack_table(rows: list[dict[str, str]]) -> str:
    marked = [r["ok"] != "yes" for r in rows]
    return Table(SLACK_COLUMNS, rows, marked).html()


def _span(values: Array) -> str:
    lo, hi = float(np.min(values)), float(np.max(values))
    return sig(lo) if lo == hi else f"{sig(lo)} to {sig(hi)}"


def problem_summary(problem: Any, units: str | None = None) -> list[str]:
    """The problem in a few sentences (robot, plane, workspace, constraints), plain text.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> for line in problem_summary(demo_problem(), "m"):
    ...     print(line)  # doctest: +NORMALIZE_WHITESPACE
    robot: 6 legs, one design plane (R1, r1) for every leg (joints on two circles)
    design plane: R1 from 0 to 2 m, r1 from 0 to 2 m
    workspace: 3 segments; the platform centre C within x -0.3 to 0.3, y -0.2 to 0.3,
        z 1 to 1.2 m; orientations (euler_deg xyz) -10 to 10°
    constraint 1: leg velocity ≤ 0.32 m/s
    """
    from .problem import Planes

    u = f" {units}" if units else ""
    robot = problem.robot
    kind = getattr(getattr(robot, "kind", None), "value", "gough")
    what = f"{robot.legs} legs" + ("" if kind == "gough" else f", {kind} robot")
    if robot.planes is Planes.SHARED:
        what += ", one design plane (R1, r1) for every leg (joints on two circles)"
    else:
        what += ", one design plane (R1_i, r1_i) per leg"
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    lines = [
        f"robot: {what}",
        f"design plane: R1 from {sig(x0)} to {sig(x1)}{u}, r1 from {sig(y0)} to {sig(y1)}{u}",
    ]
    pieces: list[str] = []
    points = []
    angles = []
    if problem.segments:
        files = sorted(
            {
                str(s.name).rsplit(":", 1)[0]
                for s in problem.segments
                if getattr(s, "name", None) and ":" in str(s.name)
            }
        )
        source = f" (from {', '.join(files)})" if files else ""
        count = len(problem.segments)
        pieces.append(f"{count} segment{'s' if count != 1 else ''}{source}")
        points += [np.array([s.start for s in problem.segments])]
        points += [np.array([s.end for s in problem.segments])]
        angles += [np.array([s.euler_deg for s in problem.segments])]
    if problem.boxes:
        count = len(problem.boxes)
        pieces.append(f"{count} box{'es' if count != 1 else ''}")
        points += [np.array([b.lo for b in problem.boxes]), np.array([b.hi for b in problem.boxes])]
        angles += [np.array([b.euler_deg for b in problem.boxes])]
    xyz = np.vstack(points)
    extent = ", ".join(f"{a} {_span(xyz[:, j])}" for j, a in enumerate("xyz"))
    turn = np.vstack(angles)
    orientation = (
        "no rotation" if not np.any(turn) else f"orientations (euler_deg xyz) {_span(turn)}°"
    )
    ranges = [
        p
        for p in (*problem.segments, *problem.boxes)
        if getattr(p, "euler_range_deg", None) is not None
    ]
    if ranges:
        orientation += f"; {len(ranges)} with an orientation range"
    lines.append(
        f"workspace: {'; '.join(pieces)}; the platform centre C within {extent}{u}; {orientation}"
    )
    for k, c in enumerate(problem.constraints, 1):
        lines.append(f"constraint {k}: {constraint_label(c, units, is_sliding(problem))}")
    return lines


def _problem_file(text: str) -> str:
    """The problem file collapsed under a summary line, cut after PROBLEM_LINES lines."""
    esc = html.escape
    lines = text.splitlines()
    shown = "\n".join(lines[:PROBLEM_LINES])
    more = len(lines) - PROBLEM_LINES
    cut = f"\n... ({more} more lines, not shown)" if more > 0 else ""
    return (
        f"<details><summary>The problem file ({len(lines)} lines)</summary>"
        f"<pre>{esc(shown)}{esc(cut)}</pre></details>"
    )


def caveats(choice: Choice) -> list[str]:
    """What a reader of the choice must know about how it was made, in sentences."""
    out = [
        f"The design is the best of {len(choice.R1)} grid nodes inside the region, not the "
        "exact optimum: a better one may lie between nodes."
    ]
    sampled = [name for name in choice.poses]
    if sampled:
        out.append(
            f"Sampled features ({', '.join(sampled)}) are the worst at the sampled poses "
            f"({choice.sampling}), not over the whole workspace; the constraints and the "
            "other features are exact over the whole workspace."
        )
    if is_sliding(choice.problem):
        out.append(absent_note())
    for c in pointwise_kinds(choice.problem):
        out.append(
            f"{constraint_label(c, sliding=is_sliding(choice.problem))} is not drawn in the "
            "region above"
            + (
                " (its certified region takes minutes: `gough-design region` draws it)"
                if c.kind == "conditioning"
                else " (no exact region)"
            )
            + ": it is checked at each node, so the "
            "margin is also at most the distance to the nearest node where it fails (within "
            "about one grid step)."
        )
    return out


def made_record(command: str | None = None) -> dict[str, str]:
    """``{"date", "version", "command"}``: when, by which version and how a file was made."""
    import datetime

    from ._version import __version__

    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return {"date": now, "version": __version__, "command": command or ""}


def html_report(
    choice: Choice,
    figures: dict[str, bytes],
    problem_text: str,
    units: str | None = None,
    *,
    warnings: Sequence[str] = (),
    made: Mapping[str, str] | None = None,
    sweep: SweepPart | None = None,
) -> str:
    """One self-contained page: the chosen design and its slack, the figures, the problem.

    ``units``: the length unit (default: the problem's ``units``); ``warnings``:
    what the command warned of, one sentence each; ``made``: see
    :func:`made_record`; ``sweep``: the sweep the design was chosen in (a
    section of its own, :func:`~gough_design.sweep_report.sweep_section`).
    """
    summary = choice_summary(choice)
    esc = html.escape
    units = units or choice.problem.units or None
    u = units or ""
    made = made or made_record()

    def img(name: str) -> str:
        data = base64.b64encode(figures[name]).decode("ascii")
        return f'<figure><img alt="{esc(name)}" src="data:image/png;base64,{data}"></figure>'

    def value(name: str, v: float | None) -> str:
        unit = units if (units and _is_length(name)) else ""
        return "infinite (singular)" if v is None else _with(v, unit)

    rows = "".join(
        f"<tr><th>{esc(_title(k, is_sliding(choice.problem)))}</th><td>{esc(value(k, v))}</td><td>"
        + (
            esc(f"worst at {pose_words(summary['poses'][k], choice.problem)} (sampled)")
            if k in summary["poses"]
            else "exact, whole workspace"
        )
        + "</td></tr>"
        for k, v in summary["features"].items()
    )
    maps = img("maps").replace("<figure>", "<figure style='width:98%'>")
    square = f" {units}²" if units else ""
    margin = summary["features"].get("margin")
    per_leg = "" if choice.shared else " (the smallest over the legs' planes)"
    feasible = bool(choice.check["feasible"])
    verdict = (
        "every constraint holds everywhere in the workspace (exact check)"
        if feasible
        else "some constraint fails somewhere in the workspace (exact check): see the table"
    )
    said = [w.split("warning: ", 1)[-1] for w in warnings]
    notes = "".join(f"<li class='warning'>{esc(w)}</li>" for w in said)
    notes += "".join(f"<li>{esc(c)}</li>" for c in caveats(choice))
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>gough-design choose: {esc(choice.problem.title or 'design')}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
        "img{max-width:100%}figure{display:inline-block;margin:0.3em;width:48%;"
        "vertical-align:top}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;"
        "text-align:left;font-size:0.9em}pre{background:#f6f6f6;padding:0.6em;overflow:auto}"
        "table.check td:nth-child(3),table.check td:nth-child(4),table.check td:nth-child(5),"
        "table.check td:nth-child(6){text-align:right;font-variant-numeric:tabular-nums;"
        "white-space:nowrap}"
        "tr.violated td{background:#fde2e2}li.warning{color:#8a4b00}"
        "p.made{color:#555;font-size:0.85em}code{background:#f3f3f3;padding:0 0.2em}"
        "</style></head><body>",
        f"<h1>Design choice: {esc(choice.problem.title or 'problem')}</h1>",
        f"<p class='made'>Made {esc(made['date'])} by gough-design {esc(made['version'])}"
        + (f": <code>{esc(made['command'])}</code>" if made.get("command") else "")
        + (
            f". Lengths in {esc(units)}, speeds in {esc(units)}/s, angles in degrees."
            if units
            else ". The problem gives no length unit (its units key)."
        )
        + "</p>",  # fmt: skip
        "<h2>Chosen design</h2>",
        f"<p style='font-size:1.3em'><b>{esc(_design_words(summary['design'], units))}</b></p>",
        f"<p>Feasible: <b>{'yes' if feasible else 'NO'}</b>: {esc(verdict)}.</p>",
        (
            f"<p>Margin: <b>{esc(_with(margin, u))}</b>{esc(per_leg)}: the distance in the design "
            "plane (R1, r1) from this design to the nearest design that fails a constraint, or "
            "to the design rectangle's edge where the rectangle cuts the region. An error in the "
            "built R1 and r1 smaller than this keeps every constraint met. It is not a margin on "
            "the constraints' values: their slack is in the table below.</p>"
            if margin is not None
            else ""
        ),
        f"<p>How it was chosen: {esc(choice.rule)} (node {summary['node']} of "
        f"{summary['nodes']}; objective: {esc(choice.objective.describe())}).</p>",
        "<h3>Each constraint at this design</h3>",
        _slack_table(slack_rows(choice.problem, choice.check, units)),
        "<h3>Warnings and caveats</h3>",
        f"<ul>{notes}</ul>",
        "<h3>Features of this design</h3>",
        f"<table><tr><th>feature</th><th>value</th><th>how</th></tr>{rows}</table>",
        *([] if sweep is None else [sweep_section(sweep, units)]),
        "<h2>Region and robot</h2>",
        _area_sentence(choice, square),
        img("region"),
        img("robot"),
        "<h2>Pareto front</h2>",
        img("pareto"),
        "<h2>Feature maps</h2>",
        maps,
        *(
            []
            if choice.shared
            else [
                "<p>Each node is a design of every leg at once; leg k's panels place "
                "it at leg k's (R1, r1), so neighbouring points of a panel may be "
                "designs far apart in the other legs' planes, and a feature that "
                "depends on every leg (the stroke, the speed ratio, the conditioning) "
                "looks speckled there. The margin is the smallest over the legs.</p>"
            ]
        ),
        "<h2>Problem</h2>",
        "<ul>"
        + "".join(f"<li>{esc(line)}</li>" for line in problem_summary(choice.problem, units))
        + "</ul>",
        _problem_file(problem_text),
        "</body></html>",
    ]
    return "\n".join(parts)


def _area_sentence(choice: Choice, square: str) -> str:
    """The region's area in words: one plane's, or each leg's (per-leg planes)."""
    rectangle = choice.problem.plane.area
    apart = [constraint_label(c) for c in pointwise_kinds(choice.problem)]
    without = f", without {' and '.join(apart)} (checked at each node)" if apart else ""
    if choice.shared:
        area = sum(g.area for g in choice.regions.values())
        return (
            f"<p>The correct region{html.escape(without)}: area "
            f"{html.escape(sig(area, 4))}{html.escape(square)} "
            f"({100 * area / rectangle:.1f} % of the design rectangle).</p>"
        )
    areas = [g.area for g in choice.regions.values()]
    each = ", ".join(f"leg {k} {sig(a, 4)}" for k, a in zip(choice.regions, areas, strict=True))
    return (
        f"<p>The correct regions, one per leg's design plane: areas {html.escape(each)}"
        f"{html.escape(square)} (on average {100 * sum(areas) / len(areas) / rectangle:.1f} % "
        "of the design rectangle).</p>"
    )


def _node_cell(v: Any) -> str:
    """A ``nodes.csv`` cell: a float to 10 significant digits, anything else as it is."""
    return f"{v:.10g}" if isinstance(v, float) else str(v)


def write_choice(
    choice: Choice,
    directory: str,
    problem_text: str,
    units: str | None = None,
    *,
    warnings: Sequence[str] = (),
    command: str | None = None,
    sweep: SweepPart | None = None,
) -> list[str]:
    """Write nodes.csv, best.json, the figures and report.html into ``directory``.

    ``units``: the length unit (default: the problem's ``units``), in the
    figures, the report and best.json.  ``warnings``: the command's warnings,
    one sentence each, and ``command``: its command line, both into
    report.html and best.json (with the date and the version).  ``sweep``: the
    sweep the design was chosen in, into both too.

    Everything is rendered in memory first; each file is written atomically.
    Returns the names written.
    """
    from pathlib import Path

    from .choose import nodes_table
    from .io.atomic import atomic_write_bytes, ensure_directory, json_text

    units = units or choice.problem.units or None
    figures: dict[str, bytes] = {}
    figures["region"] = png(region_with_nodes(choice, units), tight=True)
    worst_pose = next(iter(choice.poses.values()))[choice.best] if choice.poses else None
    if is_sliding(choice.problem):
        worst_pose = figure_pose(dict(choice.check))
    if worst_pose is None:
        worst_pose = (
            {"segment": 1, "lambda": 0.0}
            if choice.problem.segments
            else {"box": 1, "point": choice.problem.boxes[0].lo.tolist()}
        )
    figures["robot"] = png(robot_figure(choice, worst_pose, units), tight=True)
    if choice.objective.kind == "pareto":
        a, b = choice.objective.features
    else:
        a = choice.objective.features[0]
        b = "margin" if a != "margin" else "stroke"
    figures["pareto"] = png(pareto_figure(choice, a, b, units))
    figures["maps"] = png(feature_maps(choice, units))
    head, rows = nodes_table(choice)
    nodes = Table([Column(name, format=_node_cell) for name in head], rows)
    made = made_record(command)
    said = [w.split("warning: ", 1)[-1] for w in warnings]
    said += [w for w in choice.warnings if w not in said]  # the engine's own (API callers)
    page = html_report(choice, figures, problem_text, units, warnings=said, made=made, sweep=sweep)
    best: dict[str, Any] = dict(choice_summary(choice))
    best.update({"units": units or "", "warnings": said, "caveats": caveats(choice), "made": made})
    if sweep is not None:
        best["sweep"] = sweep_record(sweep)
    out = ensure_directory(directory)
    files = {
        "nodes.csv": nodes.csv().encode("utf-8"),
        "best.json": json_text(best).encode("utf-8"),
        "report.html": page.encode("utf-8"),
    }
    files.update({f"{name}.png": data for name, data in figures.items()})
    for name, data in files.items():
        atomic_write_bytes(Path(out) / name, data)
    return list(files)
