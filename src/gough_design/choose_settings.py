"""The ``[choose]`` table of a problem file: what ``choose`` needs beyond the constraints.

::

    [choose]
    characteristic_length = 0.5      # L scaling the Jacobian's rotational rows; default |r1|
    leg_length_error = 0.001         # size of each leg's length error, for the accuracy
    wrenches = [[0, 0, -100, 0, 0, 0]]   # platform wrenches (F, M about C), for the force
    segment_samples = 11             # poses sampled per segment (ends included)
    box_samples = 4                  # poses per box edge of the sampling grid (n^3 points)
    margin_floor = 0.25              # only nodes whose margin is at least this share of
                                     # the largest margin (about the region's inradius)

Every key is optional.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ProblemError
from .values import real, reals, require_positive

__all__ = ["MARGIN_FLOOR", "ChooseSettings", "parse_choose"]

_KEYS = {
    "characteristic_length",
    "leg_length_error",
    "wrenches",
    "segment_samples",
    "box_samples",
    "margin_floor",
}

#: The default margin floor: a quarter of the largest margin among the nodes.
MARGIN_FLOOR = 0.25


@dataclass(frozen=True, eq=False)
class ChooseSettings:
    """Settings of DEMOCRAT's third step (``gough-design choose``).

    Attributes
    ----------
    characteristic_length : float or None
        ``L`` dividing the rotational rows ``CB_i x n_i`` of the inverse
        kinematic Jacobian; ``None``: the node's platform radius ``|r1|``.
    leg_length_error : float or None
        Every leg length may be off by up to this much (independently); the
        accuracy feature is the worst platform position error it causes.
    wrenches : (k, 6) array
        Platform wrenches ``(F, M)``, moments about C; the force feature is
        the worst actuator force that balances one of them.
    segment_samples : int
        Poses per segment for the sampled features (ends included), >= 2.
    box_samples : int
        Grid points per axis of a box for the sampled features, >= 2.
    margin_floor : float
        In [0, 1): the objective chooses among the nodes whose ``margin``
        (distance to the region's boundary) is at least this share of the
        largest margin among the nodes (about the region's inradius), so
        that the design is not on the boundary, where any manufacturing
        error in R1, r1 makes it incorrect.  0: every node.
    """

    characteristic_length: float | None = None
    leg_length_error: float | None = None
    wrenches: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    segment_samples: int = 11
    box_samples: int = 4
    margin_floor: float = MARGIN_FLOOR

    def __post_init__(self) -> None:
        for name in ("characteristic_length", "leg_length_error"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, require_positive(value, f"choose.{name}"))
        floor = real(self.margin_floor, "choose.margin_floor")
        if not 0 <= floor < 1:
            raise ProblemError("choose.margin_floor", "must be >= 0 and < 1")
        object.__setattr__(self, "margin_floor", floor)
        w = reals(self.wrenches, "choose.wrenches")
        if w.size == 0:
            w = np.zeros((0, 6))
        if w.ndim != 2 or w.shape[1] != 6:
            raise ProblemError("choose.wrenches", "expected a list of [Fx, Fy, Fz, Mx, My, Mz]")
        for j, row in enumerate(w, start=1):
            if not np.any(row):
                raise ProblemError(f"choose.wrenches[{j}]", "zero wrench")
        w.setflags(write=False)
        object.__setattr__(self, "wrenches", w)
        for name in ("segment_samples", "box_samples"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise ProblemError(f"choose.{name}", "expected an integer >= 2")
            if value > 1000:
                raise ProblemError(f"choose.{name}", "at most 1000")


def parse_choose(table: Mapping[str, Any] | None) -> ChooseSettings | None:
    """Validate the ``[choose]`` table (``None``: the file has none).

    Examples
    --------
    >>> parse_choose({"leg_length_error": 0.001}).leg_length_error
    0.001
    >>> parse_choose({"speed": 1})
    Traceback (most recent call last):
    ...
    gough_design.errors.ProblemError: choose.speed: unknown key
    """
    if table is None:
        return None
    if not isinstance(table, Mapping):
        raise ProblemError("choose", "expected a table")
    for key in table:
        if key not in _KEYS:
            raise ProblemError(f"choose.{key}", "unknown key")
    for key in ("characteristic_length", "leg_length_error"):
        if key in table and (
            isinstance(table[key], bool) or not isinstance(table[key], (int, float))
        ):
            raise ProblemError(f"choose.{key}", "expected a number")
    try:
        wrenches = np.asarray(table.get("wrenches", []), dtype=float)
    except (TypeError, ValueError):
        raise ProblemError("choose.wrenches", "expected a list of six numbers each") from None
    return ChooseSettings(
        characteristic_length=table.get("characteristic_length"),
        leg_length_error=table.get("leg_length_error"),
        wrenches=wrenches,
        segment_samples=table.get("segment_samples", 11),
        box_samples=table.get("box_samples", 4),
        margin_floor=table.get("margin_floor", MARGIN_FLOOR),
    )
