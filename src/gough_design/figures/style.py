"""The figures' look, in one place: colours, sizes, resolution, axis labels and legends.

The region plots, the levels and paving maps, the workspace and robot views,
the report's maps and the sweep's small multiples all draw from here, so the
same thing has the same colour (and the same words) in every figure.

Colours follow Okabe & Ito's palette: distinguishable with every common
colour-vision deficiency, and in greyscale print.  Each role (a leg, a
platform joint, the chosen design, ...) is one name.  Greys are matplotlib
grey levels (``"0.25"``: dark) or hex codes.

No matplotlib here: the command line's start-up may import this module.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from ..units import BOUND_DIMENSION

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..constraints import Constraint

__all__ = [
    "BASE_JOINT",
    "BELOW_FLOOR",
    "BLACK",
    "BLUE",
    "BOX",
    "CELL_SIZE",
    "CHOSEN",
    "CONIC_ALPHA",
    "CONIC_COLOUR",
    "CONIC_WIDTH",
    "DPI",
    "FRAME_COLOURS",
    "GREEN",
    "KIND_STYLE",
    "LEG",
    "LEVEL_CMAP",
    "LEVEL_EDGE",
    "MARGIN",
    "NODE",
    "NO_SPEED",
    "ORANGE",
    "OUTLINE_WIDTH",
    "PALETTE",
    "PATH",
    "PAVING_ALPHA",
    "PAVING_EDGE",
    "PAVING_FACE",
    "PINK",
    "PLATFORM_JOINT",
    "REGION_EDGE",
    "REGION_FACE",
    "SINGLE_SIZE",
    "SKY",
    "SPEED_CMAP",
    "VERMILION",
    "axis_labels",
    "constraint_label",
    "legend_columns",
]

# --- colours ------------------------------------------------------------------------

BLUE = "#0072B2"
VERMILION = "#D55E00"
GREEN = "#009E73"
PINK = "#CC79A7"
SKY = "#56B4E9"
ORANGE = "#E69F00"
BLACK = "#000000"

#: One colour per constraint (or per curve of a figure), in this order.
PALETTE = (BLUE, VERMILION, GREEN, PINK, SKY, ORANGE, BLACK)

#: The legs of a drawn robot.
LEG = BLUE
#: The platform joints B_i.
PLATFORM_JOINT = VERMILION
#: The base joints A_i of the workspace figure.
BASE_JOINT = "0.25"
#: The workspace's segments and paths drawn in one colour.
PATH = GREEN
#: The workspace's boxes.
BOX = PINK
#: The chosen (or best) design: a star with a black edge.
CHOSEN = VERMILION
#: The nodes a design is chosen among.
NODE = BLUE
#: The nodes below the margin floor, which no objective chooses.
BELOW_FLOOR = "0.55"

#: The correct region: filled grey, as the seed paper's figures 5, 6 and 8.
REGION_FACE = "#BDBDBD"
REGION_EDGE = "#333333"
#: A paving's boxes by class: inner boxes the region's grey, boundary boxes orange,
#: outer boxes very light; box edges a shade darker than the faces show the
#: paving's subdivision.
PAVING_FACE = {"inner": REGION_FACE, "boundary": "#E69F00", "outer": "#F2F2F2"}
PAVING_EDGE = {"inner": "#A6A6A6", "boundary": "#B87800", "outer": "#E4E4E4"}
PAVING_ALPHA = {"inner": 1.0, "boundary": 0.55, "outer": 1.0}
#: The curves the algorithm used, in thin lines (the seed's figures 6 and 7).
CONIC_COLOUR, CONIC_WIDTH, CONIC_ALPHA = "0.1", 0.4, 0.6
#: Another constraint's own region, outlined (the seed's figure 9 draws the
#: workspace's, leg length, dashed): the line's width and its dashes by kind.
OUTLINE_WIDTH = 1.6
KIND_STYLE = {
    "leg_velocity": "-",
    "leg_length": (0, (5, 2.5)),
    "joint_angle": (0, (6, 2, 1.5, 2)),
    "conditioning": (0, (1.2, 1.8)),  # dotted: the robot's, not a leg's
}
#: The nested regions of ``plot --levels``: shades of one colour map, dark edges.
LEVEL_CMAP = "Blues"
LEVEL_EDGE = "0.15"
#: A path coloured by its speed; the segments without a speed.
SPEED_CMAP = "viridis"
NO_SPEED = "0.55"
#: The platform frame's x, y, z axes along a path that turns (red, green, blue).
FRAME_COLOURS = ("#D62728", "#2CA02C", "#1F77B4")

# --- sizes --------------------------------------------------------------------------

#: Margin around the design rectangle, as a share of its sides.
MARGIN = 0.03
#: A figure of one design plane (its height follows the rectangle's shape), in inches.
SINGLE_SIZE = (6.0, 6.0)
#: One cell of a grid of per-leg planes, in inches.
CELL_SIZE = 3.4
#: Resolution of the report's PNG figures: sharp on screen and in print at their size.
DPI = 120

# --- words ----------------------------------------------------------------------------


def axis_labels(units: str | None = None, short: bool = False) -> tuple[str, str]:
    """The design plane's axis labels, with the length unit if given.

    >>> axis_labels("mm")
    ('R1 (base joint radius, mm)', 'r1 (platform joint radius, mm)')
    >>> axis_labels(short=True)
    ('R1 (base joint radius)', 'r1 (platform radius)')
    """
    unit = f", {units}" if units else ""
    platform = "platform radius" if short else "platform joint radius"
    return f"R1 (base joint radius{unit})", f"r1 ({platform}{unit})"


# A bound as the labels write it: a number (``:g`` format) or a closing bracket.
_BOUND_TOKEN = re.compile(r"\]|\d(?:[\d.]|[eE][-+]?)*")


def constraint_label(c: Constraint, units: str | None = None, sliding: bool = False) -> str:
    """A short legend label for a constraint, in the problem file's words.

    Parameters
    ----------
    c : Constraint
    units : str, optional
        The problem's length unit (``"mm"``): written after the bound of a
        length (``mm``) or a speed (``mm/s``).  Angles keep their degree sign;
        other kinds are left as they are.
    sliding : bool
        The robot is a sliding one: a ``leg_velocity`` bounds the rail speed
        (how fast each base joint runs along its rail), and says so.

    Examples
    --------
    >>> from gough_design import LegLength, LegVelocity
    >>> constraint_label(LegLength(min=0.6, max=1.4))
    'leg length in [0.6, 1.4]'
    >>> constraint_label(LegLength(min=600, max=1400), "mm")
    'leg length in [600, 1400] mm'
    >>> constraint_label(LegVelocity(max=8, along_path=True), "mm")
    'leg velocity ≤ 8 mm/s along the path'
    >>> constraint_label(LegVelocity(max=0.5, velocities=[[0, 0, 0.1]]), "m", sliding=True)
    'rail speed ≤ 0.5 m/s'
    """
    label = c.label()
    if sliding and c.kind == "leg_velocity" and label.startswith("leg velocity"):
        label = "rail speed" + label[len("leg velocity") :]
    dimension = BOUND_DIMENSION.get(c.kind)
    if not units or dimension is None:
        return label
    unit = units if dimension == "length" else f"{units}/s"
    ends = [m.end() for m in _BOUND_TOKEN.finditer(label)]
    if not ends:
        return f"{label} ({unit})"
    return f"{label[: ends[-1]]} {unit}{label[ends[-1] :]}"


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
