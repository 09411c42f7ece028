"""The shapes of the ``check`` and ``verify`` answers (the contract's JSON), as types.

``check`` (exact) and ``verify`` (certified) report the same quantity under
the same key: a number in ``check``, an enclosure (:class:`Enclosure`) in
``verify``; both end a constraint's record with its bounds under the file's
names (``max``, ``min``, ``max_deg``; see each kind's ``bounds_record``).

A kind's own ``check`` record subclasses :class:`CheckRecord` (the three of
the original kinds are here; a new kind may define its own in its module).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NotRequired, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from .vocabulary import Verdict

__all__ = [
    "CheckAnswer",
    "CheckRecord",
    "ChooseAnswer",
    "Design",
    "Enclosure",
    "JointAngleCheck",
    "LegLengthCheck",
    "LegVelocityCheck",
    "PavingCollection",
    "PavingFeature",
    "Pose",
    "QuantityEnclosure",
    "TightestAnswer",
    "VerifyAnswer",
    "VerifyRecord",
    "Witness",
    "design_record",
    "verdict",
]

#: Where a worst case is: ``{"segment": k, "lambda": t, ["name": s]}`` or
#: ``{"box": k, "point": [x, y, z]}`` (pieces counted from 1 within their kind).
#: A trajectory move that turns is two segments: ``"orientation"`` says which
#: end's orientation the segment has (``"from"``: the move's first row, ``"to"``: its last).
Pose = TypedDict(
    "Pose",
    {
        "segment": int,
        "lambda": float,
        "name": str,
        "orientation": str,
        "box": int,
        "point": list[float],
    },
    total=False,
)


class Design(TypedDict):
    """The design of an answer: one ``R1``, ``r1`` for every leg, or one list each."""

    R1: float | list[float]
    r1: float | list[float]


class CheckRecord(TypedDict):
    """The keys every ``check`` record has."""

    kind: str
    ok: bool


class LegVelocityCheck(CheckRecord):
    """``leg_velocity``: the fastest leg over every pose and velocity."""

    max_speed: float
    max_ratio: float  #: speed / the leg's bound, largest over the legs
    leg: int
    pose: Pose
    #: from 1 (velocities then pure twists), ``"path"`` (the segment's path twist),
    #: or ``"twist"`` (a rotating twist: ``twist`` gives its number)
    velocity: int | str
    twist: NotRequired[int]  #: from 1 among the constraint's ``twists``
    max: float | list[float]


class LegLengthCheck(CheckRecord):
    """``leg_length``: the shortest and the longest leg."""

    min_length: float
    max_length: float
    min_leg: int
    min_pose: Pose
    max_leg: int
    max_pose: Pose
    min: float | None
    max: float | None


class JointAngleCheck(CheckRecord):
    """``joint_angle``: the largest angle between a leg and the joint's axis."""

    joint: str
    max_angle_deg: float
    leg: int
    pose: Pose
    max_deg: float


class CheckAnswer(TypedDict):
    """The ``check`` answer."""

    feasible: bool
    design: Design
    constraints: list[CheckRecord]


class Enclosure(TypedDict):
    """A certified interval; an infinite end is ``None`` (and then the width)."""

    lower: float | None
    upper: float | None
    width: float | None
    unbounded: bool


class Witness(TypedDict):
    """The pose where an enclosure's lower end is reached."""

    leg: int
    pose: Pose
    euler_deg: list[float]
    euler_seq: str
    velocity: NotRequired[int | str]
    twist: NotRequired[int]
    value: list[float | None]


class QuantityEnclosure(Enclosure):
    """One quantity of a ``verify`` record."""

    converged: bool
    witness: Witness
    verdict: NotRequired[str]  #: a bounded quantity's own verdict


class VerifyRecord(TypedDict, total=False):
    """One constraint of the ``verify`` answer: its quantities (those of ``check``,
    as enclosures), its bounds, its verdict."""

    kind: str
    verdict: str  #: ``"feasible"``, ``"infeasible"`` or ``"undecided"``
    ok: bool | None
    reason: str  #: why no quantity is given (an unreachable pose)
    max_speed: QuantityEnclosure
    max_ratio: QuantityEnclosure | Enclosure
    min_length: QuantityEnclosure
    max_length: QuantityEnclosure
    min_s: QuantityEnclosure
    max_s: QuantityEnclosure
    max_angle_deg: QuantityEnclosure
    max: float | list[float] | None
    min: float | None
    joint: str
    max_deg: float


class VerifyAnswer(TypedDict):
    """The ``verify`` answer."""

    verdict: str
    feasible: bool | None
    design: Design
    eps: float | dict[str, float]
    constraints: list[VerifyRecord]
    reachability: NotRequired[dict[str, Any]]
    stats: dict[str, int]


class TightestAnswer(TypedDict):
    """The ``tightest`` answer: the smallest bound any design allows, and that design."""

    constraint: int  #: counted from 1 in file order
    kind: str
    which: str  #: ``"max"`` or ``"min"``
    bound: float | None  #: ``None``: no design, whatever the bound (see ``reason``)
    design: dict[str, float] | list[dict[str, float]] | None
    confirmed: bool
    reason: str | None  #: why there is no design, in words; ``None`` when there is one
    #: Why an unconfirmed bound is not confirmed, in words (only where ``confirmed`` is false).
    note: NotRequired[str]


class ChooseAnswer(TypedDict):
    """``choose``'s ``best.json``: the chosen design, its features and its full check."""

    objective: str
    rule: str  #: the rule that chose the design, in words
    #: ``share``, ``largest_margin``, ``floor``, ``eligible``, ``singular`` (nodes excluded)
    margin_floor: dict[str, Any]
    #: what the user must know, in words (the default objective's fallback to the margin)
    warnings: list[str]
    node: int  #: counted from 1, the row of ``nodes.csv``
    nodes: int
    design: dict[str, Any] | list[dict[str, Any]]
    features: dict[str, float | None]  #: ``None`` for an infinite (singular) value
    poses: dict[str, Any]  #: the witness pose of each sampled feature
    sampling: str  #: how the sampled features were sampled, in words
    check: Mapping[str, Any]  #: the chosen design's full ``check`` answer (a CheckAnswer)


class PavingFeature(TypedDict):
    """One box of a paving: a GeoJSON ``Polygon`` feature."""

    type: str
    geometry: dict[str, Any]
    properties: dict[str, Any]  #: ``class``, ``leg``, ``eps``


class PavingCollection(TypedDict):
    """``pave``'s answer as written: a GeoJSON ``FeatureCollection`` of boxes."""

    type: str
    features: list[PavingFeature]
    properties: dict[str, Any]  #: ``title``, ``eps``, ``R1``, ``r1`` (the rectangle)


def verdict(ok: bool | None) -> str:
    """A certified verdict as answers name it: proved true, proved false, or neither.

    Examples
    --------
    >>> verdict(True), verdict(False), verdict(None)
    ('feasible', 'infeasible', 'undecided')
    """
    return Verdict.of(ok)


def design_record(R1: ArrayLike, r1: ArrayLike) -> Design:
    """A design as answers give it: plain numbers when every leg has the same, else lists.

    Examples
    --------
    >>> design_record([1.5, 1.5], [0.3, 0.3])
    {'R1': 1.5, 'r1': 0.3}
    >>> design_record([1.5, 1.6], 0.3)
    {'R1': [1.5, 1.6], 'r1': [0.3, 0.3]}
    """
    R1v, r1v = np.broadcast_arrays(np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(r1))
    r1v = np.asarray(r1v, float)
    if np.all(R1v == R1v[0]) and np.all(r1v == r1v[0]):
        return {"R1": float(R1v[0]), "r1": float(r1v[0])}
    return {"R1": R1v.tolist(), "r1": r1v.tolist()}


def plane_designs(
    keys: Sequence[int | None], points: Sequence[ArrayLike]
) -> dict[str, float] | list[dict[str, float]]:
    """The design of a per-plane answer (``tightest``): one ``{"R1", "r1"}`` for a
    shared plane, else ``{"leg", "R1", "r1"}`` per leg's plane.

    Examples
    --------
    >>> plane_designs([None], [(1.5, 0.3)])
    {'R1': 1.5, 'r1': 0.3}
    >>> plane_designs([1, 2], [(1.5, 0.3), (1.6, 0.4)])
    [{'leg': 1, 'R1': 1.5, 'r1': 0.3}, {'leg': 2, 'R1': 1.6, 'r1': 0.4}]
    """
    xs = [np.asarray(p, float) for p in points]
    if tuple(keys) == (None,):
        return {"R1": float(xs[0][0]), "r1": float(xs[0][1])}
    return [
        {"leg": int(k), "R1": float(x[0]), "r1": float(x[1])}
        for k, x in zip(keys, xs, strict=True)
        if k is not None
    ]
