"""The figures' colours, in one place: the region plots, the workspace and robot views, the
report's maps and the sweep's small multiples all draw from here.

Okabe & Ito's palette: distinguishable with every common colour-vision deficiency, and in
greyscale print.  Each role (a leg, a platform joint, the chosen design, ...) is one name, so
that the same thing has the same colour in every figure.
"""

from __future__ import annotations

__all__ = [
    "BLACK",
    "BLUE",
    "BOX",
    "CHOSEN",
    "GREEN",
    "LEG",
    "NODE",
    "ORANGE",
    "PALETTE",
    "PATH",
    "PINK",
    "PLATFORM_JOINT",
    "SKY",
    "VERMILION",
]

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
#: The platform joints B_i (the base joints are grey).
PLATFORM_JOINT = VERMILION
#: The workspace's segments and paths drawn in one colour.
PATH = GREEN
#: The workspace's boxes.
BOX = PINK
#: The chosen (or best) design: a star with a black edge.
CHOSEN = VERMILION
#: The nodes a design is chosen among.
NODE = BLUE
