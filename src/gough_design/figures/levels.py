"""The nested regions of one constraint at several bounds (``plot --levels``).

One map per design plane: each bound's exact region filled in a shade of one
colour (the loosest lightest), outlined, and named in the legend, the other
constraints as written.
"""

from __future__ import annotations

import dataclasses
import textwrap
from collections.abc import Sequence

from matplotlib.figure import Figure
from matplotlib.patches import Patch, PathPatch
from shapely.geometry.base import BaseGeometry

from ..problem import Problem, RobotKind
from ..region import correct_region, resolve_tolerance
from ..vocabulary import Side
from . import style
from .plane import draw_frame, layout, region_path
from .style import constraint_label, legend_columns

__all__ = ["levels_figure"]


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

    from ..tightest import side_of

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
    fig, axes = layout(problem, units)
    box = problem.plane.bounds
    cmap = colormaps[style.LEVEL_CMAP]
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
                        edgecolor=style.LEVEL_EDGE,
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
            Patch(
                facecolor=shade,
                edgecolor=style.LEVEL_EDGE,
                label=constraint_label(changed, units, problem.robot.kind is RobotKind.SLIDING)
                + note,
            )
        )
    for ax in axes:
        draw_frame(ax, box)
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
