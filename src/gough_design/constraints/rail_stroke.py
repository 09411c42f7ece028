"""``kind = "rail_stroke"``: sliding robots, ``min <= s_i <= max`` for every pose.

``s_i`` is the base joint's coordinate on its rail (seed section 5).  Only
the certified engine bounds it: the exact (conic) engine solves Gough robots
only.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any, Self

from .. import tables
from ..problem import RobotKind
from .kind import Constraint, Limit, Rows, register
from .leg_length import check_range, range_from_table, range_limits, range_rows

_NAMES = ("min_s", "max_s")


@register
@dataclass(frozen=True)
class RailStroke(Constraint):
    """Sliding robots: ``min <= s_i <= max`` for every pose; either may be ``None``."""

    kind = "rail_stroke"
    keys = frozenset({"kind", "min", "max"})
    robots = frozenset({RobotKind.SLIDING})

    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        check_range(self, None)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        lo, hi = range_from_table(table, where)
        return tables.build(lambda: cls(lo, hi), where)

    def certified_rows(self, rows: Rows) -> None:
        range_rows(rows, self.min, self.max, "s_stroke", _NAMES)

    def limits(self, reported: Collection[str]) -> list[Limit]:
        return range_limits(self.min, self.max, _NAMES, reported)

    def bounds_record(self) -> dict[str, Any]:
        return {"min": self.min, "max": self.max}
