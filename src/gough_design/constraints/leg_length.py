"""``kind = "leg_length"``: ``min <= rho_i <= max`` for every pose (DEMOCRAT's
workspace-inclusion region).

``|AB|^2`` is convex along a segment and over a box: the maximum is at an
end or a corner; the minimum at an end, at the foot of the perpendicular on
a segment, or the distance from ``A' = R1 u - r1 w`` to the box.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Self, cast

import numpy as np
from numpy.typing import NDArray

from .. import tables
from .._types import Array
from ..answers import LegLengthCheck, Pose
from ..errors import ProblemError
from ..problem import Problem
from ..spans import Carrier, Pinches
from ..values import real
from ..vocabulary import Side
from .fast import FastTest, LengthInRange, Pieces
from .kind import BoundRow, Constraint, Limit, Rows, register
from .length import face_pinches, length_carriers, length_pinches, length_range
from .poses import LegPose, as_points, leg_poses
from .shared import by_group, join_owned


def check_range(bounds: Any, nonnegative: str | None) -> None:
    """Validate optional ``min``/``max`` fields in place (``nonnegative``: what they bound)."""
    if bounds.min is None and bounds.max is None:
        raise ProblemError("min", "give min, max or both")
    for name in ("min", "max"):
        value = getattr(bounds, name)
        if value is not None:
            value = real(value, name)
            if nonnegative and value < 0:
                raise ProblemError(name, f"{nonnegative} cannot be negative")
            object.__setattr__(bounds, name, value)
    if bounds.min is not None and bounds.max is not None and bounds.min > bounds.max:
        raise ProblemError("max", f"min = {bounds.min} > max = {bounds.max}")


def range_from_table(table: Mapping[str, Any], where: str) -> tuple[float | None, float | None]:
    """The optional ``min`` and ``max`` of a table."""
    lo = tables.number(table["min"], f"{where}.min") if "min" in table else None
    hi = tables.number(table["max"], f"{where}.max") if "max" in table else None
    return lo, hi


def range_label(what: str, lo: float | None, hi: float | None) -> str:
    """``what in [lo, hi]``, ``what ≥ lo`` or ``what ≤ hi``."""
    if lo is not None and hi is not None:
        return f"{what} in [{lo:g}, {hi:g}]"
    return f"{what} ≥ {lo:g}" if lo is not None else f"{what} ≤ {hi:g}"


def range_limits(
    lo: float | None, hi: float | None, names: tuple[str, str], reported: Collection[str]
) -> list[Limit]:
    """The limits of an optional (min, max) pair on quantities ``names`` (min's, max's)."""
    out = []
    if lo is not None and names[0] in reported:
        out.append(Limit(names[0], Side.MIN, lo))
    if hi is not None and names[1] in reported:
        out.append(Limit(names[1], Side.MAX, hi))
    return out


def range_rows(
    rows: Rows, lo: float | None, hi: float | None, family: str, names: tuple[str, str]
) -> None:
    """The rows of a (min, max) bound on one function per leg and pose: its minimum and maximum."""
    if not rows.for_pave or lo is not None:
        q = rows.quantity(names[0], "min")
        m = -lo if (rows.for_pave and lo is not None) else np.inf
        rows.each_pose(q, family, -1.0, (m, m))
    if not rows.for_pave or hi is not None:
        q = rows.quantity(names[1], "max")
        m = hi if (rows.for_pave and hi is not None) else np.inf
        rows.each_pose(q, family, 1.0, (m, m))


@dataclass(frozen=True)
class RangeConstraint(Constraint):
    """A kind bounding one quantity of each leg at every pose by an optional ``min`` and
    ``max`` (``leg_length``, ``rail_stroke``): what they share, from the problem file's
    table to ``check``'s record, row and bound rows and ``tightest``'s sides.

    A subclass names the record's smallest and largest value (:attr:`names`), the
    quantity in ``check``'s table (:attr:`word`) and in its bound rows
    (:attr:`bound_labels`), and a bound row's ratio (:meth:`bound_ratio`).
    """

    #: The ``check`` record's keys of the smallest and the largest value.
    names: ClassVar[tuple[str, str]]
    #: The quantity in ``check``'s table: ``word lo .. hi (allowed min .. max)``.
    word: ClassVar[str]
    #: The bound rows' quantities: the smallest value's (a minimum), the largest's.
    bound_labels: ClassVar[tuple[str, str]]

    min: float | None = None
    max: float | None = None

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        lo, hi = range_from_table(table, where)
        return tables.build(lambda: cls(lo, hi), where)

    def limits(self, reported: Collection[str]) -> list[Limit]:
        return range_limits(self.min, self.max, self.names, reported)

    def bounds_record(self) -> dict[str, Any]:
        return {"min": self.min, "max": self.max}

    def extremes_record(
        self, mins: Sequence[float], maxs: Sequence[float], pose: Callable[[int, str], object]
    ) -> dict[str, Any]:
        """``check``'s ``ok``, smallest and largest value, and their legs (from 1) and poses,
        from each leg's smallest and largest value; ``pose(leg, side)`` (leg from 0, side
        ``"min"`` or ``"max"``): the pose record of that leg's extreme."""
        kmin, kmax = int(np.argmin(mins)), int(np.argmax(maxs))
        ok = (self.min is None or mins[kmin] >= self.min) and (
            self.max is None or maxs[kmax] <= self.max
        )
        return {
            "ok": bool(ok),
            self.names[0]: mins[kmin],
            self.names[1]: maxs[kmax],
            "min_leg": kmin + 1,
            "min_pose": pose(kmin, "min"),
            "max_leg": kmax + 1,
            "max_pose": pose(kmax, "max"),
        }

    @abc.abstractmethod
    def bound_ratio(self, side: str, value: float, bound: float) -> float:
        """A bound row's ratio: the worst ``value`` on ``side`` (``"min"``, ``"max"``)
        against its ``bound``, <= 1 when met."""

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        rows = []
        for side, bound, name, quantity in (
            ("max", self.max, self.names[1], self.bound_labels[1]),
            ("min", self.min, self.names[0], self.bound_labels[0]),
        ):
            if bound is not None:
                value = float(record[name])
                ratio = self.bound_ratio(side, value, bound)
                leg, pose = record[f"{side}_leg"], record[f"{side}_pose"]
                rows.append(BoundRow(quantity, value, bound, ratio, leg, pose))
        return rows

    # --- levels (plot --levels) and tightest: a bound moved, the other kept ---------

    tight_sides = ("max", "min")

    def default_side(self) -> str:
        return "max" if self.max is not None else "min"

    def with_bound(self, side: str, t: float) -> Self:
        if side == "max":
            return dataclasses.replace(self, max=t)
        return dataclasses.replace(self, min=-t)

    def remainder(self, side: str) -> Self | None:
        keep = self.min if side == "max" else self.max
        if keep is None:
            return None
        return type(self)(min=keep) if side == "max" else type(self)(max=keep)

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        lo, hi = record[self.names[0]], record[self.names[1]]
        allowed = " .. ".join("-" if b is None else number(b) for b in (self.min, self.max))
        # The side with the smaller margin is the one that binds.
        low_margin = math.inf if self.min is None else lo - self.min
        high_margin = math.inf if self.max is None else self.max - hi
        side = "min" if low_margin < high_margin else "max"
        worst = f"{self.word} {number(lo)} .. {number(hi)} (allowed {allowed})"
        if self.min is not None and self.max is not None:
            # A range: either end may bind, so both legs and poses are shown.
            legs = f"{record['min_leg']} (min), {record['max_leg']} (max)"
            where = f"min: {pose(record['min_pose'])}; max: {pose(record['max_pose'])}"
            return worst, legs, where
        return worst, f"{record[f'{side}_leg']} ({side})", pose(record[f"{side}_pose"])


@register
@dataclass(frozen=True)
class LegLength(RangeConstraint):
    """``min <= rho_i <= max`` for every pose; either bound may be ``None``."""

    kind = "leg_length"
    keys = frozenset({"kind", "min", "max"})
    names = ("min_length", "max_length")
    word = "length"
    bound_labels = ("smallest leg length (a minimum)", "largest leg length")

    def __post_init__(self) -> None:
        check_range(self, "a leg length")
        if self.max == 0:
            raise ProblemError("max", "max must be > 0")

    def fast_tests(self, leg: int, pieces: Pieces) -> list[FastTest]:
        return [LengthInRange(self.min, self.max)]

    def carriers(self, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
        items: list[tuple[LegPose, float, bool]] = []
        slot: list[int] = []
        for k, leg in enumerate(legs):
            for lp in leg_poses(problem, leg):
                if self.min is not None and self.min > 0:
                    items.append((lp, self.min, True))
                    slot.append(k)
                if self.max is not None:
                    items.append((lp, self.max, False))
                    slot.append(k)
        out: list[list[Carrier]] = [[] for _ in legs]
        for k, curves in zip(slot, length_carriers(items), strict=True):
            out[k] += curves
        return out

    def pinches(self, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
        if self.min is None or self.min <= 0:
            return by_group(join_owned([]), [], len(legs))
        items = [(lp, self.min) for leg in legs for lp in leg_poses(problem, leg)]
        slot = [k for k, leg in enumerate(legs) for _ in leg_poses(problem, leg)]
        return by_group(join_owned([length_pinches(items), face_pinches(items)]), slot, len(legs))

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        R1, r1 = as_points(R1, r1)
        lo, hi, _, _ = length_range(problem, leg, R1, r1)
        ok = np.ones(R1.shape, bool)
        if self.min is not None:
            ok &= lo >= self.min
        if self.max is not None:
            ok &= hi <= self.max
        return ok

    def report(self, problem: Problem, R1: Array, r1: Array) -> LegLengthCheck:
        rows = [
            length_range(problem, leg, *as_points(R1[leg], r1[leg]))
            for leg in range(problem.robot.legs)
        ]

        def pose(leg: int, side: str) -> dict[str, object]:
            piece, where = rows[leg][2 if side == "min" else 3][0]
            described: dict[str, object] = piece.describe(where)
            return described

        mins = [float(r[0][0]) for r in rows]
        maxs = [float(r[1][0]) for r in rows]
        record = {"kind": self.kind, **self.extremes_record(mins, maxs, pose)}
        return cast(LegLengthCheck, record | self.bounds_record())

    def certified_rows(self, rows: Rows) -> None:
        range_rows(rows, self.min, self.max, "length", self.names)

    def bound_ratio(self, side: str, value: float, bound: float) -> float:
        if side == "max":
            return value / bound
        return bound / value if value > 0 else math.inf

    def label(self) -> str:
        return range_label("leg length", self.min, self.max)
