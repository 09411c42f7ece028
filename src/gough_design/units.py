"""The length unit in words: which unit each constraint kind's bound is in.

A problem's lengths are in its ``units`` (``"mm"``), its speeds in that unit
per second, its angles in degrees; the program converts nothing, it only says
the unit.  No dependency: the command line's text needs it without loading
matplotlib.
"""

from __future__ import annotations

__all__ = ["BOUND_DIMENSION", "bound_unit", "quantity_unit"]

#: The dimension of each kind's bounds: a length, or a speed (a length per second).
BOUND_DIMENSION = {
    "leg_length": "length",
    "leg_stroke": "length",
    "rail_stroke": "length",
    "leg_velocity": "speed",
}


def bound_unit(kind: str, units: str | None) -> str:
    """The unit of a constraint kind's bound: ``mm``, ``mm/s``, ``°`` or ``""``.

    >>> bound_unit("leg_velocity", "mm"), bound_unit("joint_angle", None), bound_unit("x", "m")
    ('mm/s', '°', '')
    """
    return quantity_unit(kind, "", units)


def quantity_unit(kind: str, quantity: str, units: str | None) -> str:
    """The unit of one bound's quantity: the length unit, per second, or degrees.

    >>> quantity_unit("leg_velocity", "leg speed", "mm"), quantity_unit("joint_angle", "", "mm")
    ('mm/s', '°')
    >>> quantity_unit("leg_length", "largest leg length", None)
    ''
    """
    if kind == "joint_angle" or "angle" in quantity:
        return "°"
    dimension = BOUND_DIMENSION.get(kind)
    if not units or dimension is None:
        return ""
    return units if dimension == "length" else f"{units}/s"
