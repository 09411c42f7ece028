"""What was checked, in 3D (``plot --workspace``): the path, the boxes and the robot.

Two panels side by side (the robot with the workspace, and the workspace
alone), the path coloured by its speed with a colour bar, rapid moves dashed
apart from the cuts, the platform frame along a path that turns.  The
report's robot figure reuses :func:`path_runs` and :func:`equal_aspect_3d`.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from .._types import Array
from ..problem import Problem
from ..progress import Progress
from ..region import correct_region
from . import style

__all__ = [
    "default_design",
    "equal_aspect_3d",
    "orientation_frames",
    "path_runs",
    "workspace_figure",
    "workspace_pose",
]

#: At most this many frames are drawn along a path (one every so many moves).
_FRAMES = 24
#: A frame's axes, as a share of the workspace's largest extent.
_FRAME_SIZE = 0.07
# Rapid (G0) moves: thinner dashes in the speed's colour over a dark edge, so a
# rapid move never reads as a cut at the same speed.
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
    for k, (colour, axis) in enumerate(zip(style.FRAME_COLOURS, "xyz", strict=True)):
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
            color=style.FRAME_COLOURS[0],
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
            Line3DCollection(lines, colors=style.PATH, linewidths=1.0, gid="path-overview")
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
                    lines,
                    cmap=style.SPEED_CMAP,
                    norm=norm,
                    linewidths=width,
                    linestyles=[dash],
                    gid=gid,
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
                    colors=style.NO_SPEED,
                    linewidths=1.0,
                    linestyles=[(0, (4, 2))],
                    gid="path-no-speed" if norm is not None else "path",
                )
            )
            handles.append(
                Line2D(
                    [],
                    [],
                    color=style.NO_SPEED,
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
                Line3DCollection(edges, colors=style.BOX, linewidths=0.8, alpha=0.8, gid="boxes")
            )
        work_pts += [box_lo, box_hi]
        handles.append(Line2D([], [], color=style.BOX, linewidth=0.8, label="boxes"))
    for ring, colour, label, gid in (
        (A, style.BASE_JOINT, "base joints A_i", "base"),
        (B, style.PLATFORM_JOINT, "platform joints B_i", "platform"),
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
        Line3DCollection(np.stack([A, B], axis=1), colors=style.LEG, linewidths=2.2, gid="legs")
    )
    handles.append(Line2D([], [], color=style.LEG, linewidth=2.2, label="legs"))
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
