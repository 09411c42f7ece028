"""The built-in example: six legs on two circles, three segments (seed figure 8 kind)."""

from __future__ import annotations

from .load import parse_problem
from .problem import Problem

__all__ = ["DEMO_TOML", "demo_problem"]

#: The demo as a problem file, also written out by ``gough-design demo``.
DEMO_TOML = """\
title = "six legs on two circles, three segments"

[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]

[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]

[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]

[[segment]]
from = [ 0.3, -0.2, 1.1]
to   = [ 0.3,  0.3, 1.2]
euler_deg = [0, 0, 10]

[[segment]]
from = [ 0.3,  0.3, 1.2]
to   = [-0.3,  0.3, 1.0]
euler_deg = [5, 0, -10]

[[constraint]]
kind = "leg_velocity"
max = 0.32
velocities = [[0.0, 0.0, 0.4], [0.3, 0.2, 0.0]]
"""


def demo_problem() -> Problem:
    """The demo problem as a :class:`Problem`.

    Examples
    --------
    >>> p = demo_problem()
    >>> p.robot.legs, len(p.segments), p.plane_keys
    (6, 3, (None,))
    """
    import tomllib

    return parse_problem(tomllib.loads(DEMO_TOML))
