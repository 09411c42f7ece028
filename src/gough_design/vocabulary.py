"""The words the answers and the engines share, as enums.

Each is a :class:`enum.StrEnum`: a member *is* its string (``Verdict.FEASIBLE
== "feasible"``, ``json.dumps`` writes ``"feasible"``), so files and answers
read and write the contract's words while the code names them once.

Examples
--------
>>> Verdict.of(True), Verdict.of(None).ok, BoxClass.INNER == "inner", tuple(BoxClass)
('feasible', None, True, ('inner', 'boundary', 'outer'))
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import StrEnum

__all__ = ["BoxClass", "Family", "Side", "Transform", "Verdict"]


class _Word(StrEnum):
    """A word of the answers: it prints, compares and serialises as its string."""

    def __repr__(self) -> str:
        return repr(self.value)


class Verdict(_Word):
    """A certified verdict: proved true, proved false, or neither."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    UNDECIDED = "undecided"

    @classmethod
    def of(cls, ok: bool | None) -> Verdict:
        """The verdict of ``True`` (proved), ``False`` (disproved) or ``None``."""
        return cls.FEASIBLE if ok is True else (cls.INFEASIBLE if ok is False else cls.UNDECIDED)

    @classmethod
    def all_of(cls, verdicts: Iterable[str]) -> Verdict:
        """The verdict of a conjunction: infeasible if any is, else undecided if any is.

        >>> Verdict.all_of(["feasible", "undecided"]), Verdict.all_of([])
        ('undecided', 'feasible')
        """
        seen = set(verdicts)
        for worst in (cls.INFEASIBLE, cls.UNDECIDED):
            if worst in seen:
                return worst
        return cls.FEASIBLE

    @property
    def ok(self) -> bool | None:
        """The answers' ``ok``: ``True``, ``False``, or ``None`` when undecided."""
        return {Verdict.FEASIBLE: True, Verdict.INFEASIBLE: False}.get(self)


class BoxClass(_Word):
    """A paving box's class, in the order of its code (``pave`` stores codes 0, 1, 2)."""

    INNER = "inner"  #: every constraint holds at every design of the box
    BOUNDARY = "boundary"  #: neither proved, and the box is no wider than eps
    OUTER = "outer"  #: one pose violates a constraint at every design of the box


class Side(_Word):
    """Which side of a bound a quantity must stay on."""

    MAX = "max"  #: at most the bound
    MIN = "min"  #: at least the bound


class Transform(_Word):
    """How a certified quantity's value is read from the maximum of its targets.

    ``MAX``: the maximum itself; ``MIN``: its opposite (the targets maximise
    ``-f``); ``ANGLE``: ``arccos(-max)`` in degrees (the targets maximise ``-cos``).
    """

    MAX = "max"
    MIN = "min"
    ANGLE = "angle"


class Family(_Word):
    """The certified engine's functions of a pose (``certify.models``), by robot kind."""

    SPEED = "speed"  #: a Gough leg's speed for a translation
    TWIST = "twist"  #: a Gough leg's speed for a twist
    LENGTH = "length"  #: a Gough leg's length
    COS_BASE = "cos_base"  #: the cosine at a base joint
    COS_PLATFORM = "cos_platform"  #: the cosine at a platform joint
    S_DISC = "s_disc"  #: a sliding robot's reachability discriminant
    S_STROKE = "s_stroke"  #: a sliding joint's position on its rail
    S_SPEED = "s_speed"  #: a sliding joint's speed for a translation
    S_TWIST = "s_twist"  #: a sliding joint's speed for a twist
    CLEARANCE = "clearance"  #: the distance between two points of two legs' axes
