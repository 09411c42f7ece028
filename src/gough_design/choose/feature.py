"""The features ``choose`` computes at every node: one registry, read by choose and the report.

A :class:`Feature` is a column of ``nodes.csv`` and of ``best.json``'s
``features``: its name, its sense (is larger better?), its unit and words
for the figures, and how to compute it at a :class:`~.nodes.NodeSet`.
:func:`problem_features` lists them in column order: the exact ones
(``margin``, ``stroke``, one ``ratio_K_KIND`` per constraint, the radii),
then the sampled ones (:mod:`gough_design.features`), each computed only
where the problem's ``[choose]`` table allows (``accuracy`` needs
``leg_length_error``, ``force`` needs ``wrenches``).

A new feature is one :class:`Feature` in :data:`FEATURES` (and, if sampled,
its column from :func:`~gough_design.features.sampled_features`).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._types import Array
from ..features import WorstCase, stroke, worst_ratios
from ..pruned import pruned_ratios
from ..sliding_features import ratio_column

if TYPE_CHECKING:
    from ..constraints import Constraint
    from ..problem import Problem
    from .nodes import NodeSet

__all__ = [
    "FEATURES",
    "SAMPLED",
    "Feature",
    "Sense",
    "constraint_ratio",
    "default_sense",
    "feature_named",
    "problem_features",
    "ratio_feature",
]


class Sense(enum.Enum):
    """Whether a smaller (``MIN``) or a larger (``MAX``) value of a feature is better."""

    MIN = "min"
    MAX = "max"


@dataclass(frozen=True)
class Feature:
    """One feature of the nodes.

    Attributes
    ----------
    name : str
        The column's name (``margin``, ``ratio_1_leg_velocity``).
    sense : Sense
        ``MAX``: a larger value is better (the objective maximises it unless
        told ``min:``); ``MIN``: a smaller one.
    unit : str
        The unit in generic words (``length units``); see :attr:`length`.
    title : str
        What a map of it shows, as its title.
    short : str
        The feature in a few words, for an axis label.
    compute : callable
        ``compute(nodes) -> (N,) array``, or ``None`` where the problem does
        not give what it needs (:attr:`needs`).
    length : bool
        Measured in the problem's length unit (``choose --units``).
    log : bool
        Drawn on a log colour scale when it spans a decade or more.
    sampled : bool
        A worst case over the sampled poses (computed after the exact ones,
        with its pose in a ``*_pose`` column).
    row : str
        The feature in a few words, for a row of per-leg maps (default: the
        name with spaces).
    needs : str
        Where it may be absent, what the problem file must give, in words.
    """

    name: str
    sense: Sense
    unit: str
    title: str
    short: str
    compute: Callable[[NodeSet], Array | None]
    length: bool = False
    log: bool = False
    sampled: bool = False
    row: str = ""
    needs: str = ""

    @property
    def row_words(self) -> str:
        return self.row or self.name.replace("_", " ")


def _margin(nodes: NodeSet) -> Array:
    return nodes.margin


def _stroke(nodes: NodeSet) -> Array:
    if nodes.sliding:  # the rail travel max s - min s
        return nodes.rail_columns()["stroke"]
    if nodes.shared:
        lo, hi = nodes.lengths()
        return np.asarray(np.max(hi - lo, axis=1), dtype=float)
    return stroke(nodes.problem, nodes.R1, nodes.r1)


def _reach(nodes: NodeSet) -> Array | None:
    return nodes.rail_columns()["reach"] if nodes.sliding else None


def _base_radius(nodes: NodeSet) -> Array:
    return np.asarray(np.abs(nodes.R1).max(axis=1), dtype=float)


def _platform_radius(nodes: NodeSet) -> Array:
    return np.asarray(np.abs(nodes.r1).max(axis=1), dtype=float)


def _sampled(name: str) -> Callable[[NodeSet], Array | None]:
    def compute(nodes: NodeSet) -> Array | None:
        return nodes.sampled.get(name)

    return compute


#: The features every problem has, by name, in column order around the constraints'
#: ratios (:func:`problem_features`).
FEATURES: dict[str, Feature] = {
    f.name: f
    for f in (
        Feature(
            "margin",
            Sense.MAX,
            "plane units",
            "margin: distance to the region's boundary",
            "margin",
            _margin,
            length=True,
        ),
        Feature(
            "stroke",
            Sense.MIN,
            "length units",
            "stroke: largest max - min leg length",
            "stroke",
            _stroke,
            length=True,
        ),
        Feature(
            "reach",
            Sense.MAX,
            "squared length units",
            "reach: smallest L^2 - |e x D|^2 (0 at the edge of reach)",
            "reach",
            _reach,
            needs="a sliding robot",
        ),
        Feature(
            "base_radius",
            Sense.MIN,
            "length units",
            "size: base joint radius |R1|",
            "base radius |R1|",
            _base_radius,
            length=True,
            row="base radius",
        ),
        Feature(
            "platform_radius",
            Sense.MIN,
            "length units",
            "size: platform joint radius |r1|",
            "platform radius |r1|",
            _platform_radius,
            length=True,
            row="platform radius",
        ),
        Feature(
            "conditioning",
            Sense.MIN,
            "condition number",
            "worst condition number (sampled)",
            "worst condition number",
            _sampled("conditioning"),
            log=True,
            sampled=True,
        ),
        Feature(
            "accuracy",
            Sense.MIN,
            "length units",
            "worst position error (sampled)",
            "worst position error",
            _sampled("accuracy"),
            length=True,
            log=True,
            sampled=True,
            needs="give [choose] leg_length_error",
        ),
        Feature(
            "force",
            Sense.MIN,
            "force units",
            "worst actuator force (sampled)",
            "worst actuator force",
            _sampled("force"),
            log=True,
            sampled=True,
            needs="give [choose] wrenches",
        ),
    )
}

#: The sampled features' names, in column order.
SAMPLED = tuple(name for name, f in FEATURES.items() if f.sampled)

#: A constraint kind in words, for a ``ratio_K_KIND`` feature.
_KIND_WORDS = {
    "leg_velocity": "leg speed",
    "leg_length": "leg length",
    "joint_angle": "joint angle",
    "leg_stroke": "leg stroke",
    "rail_stroke": "rail stroke",
}


def _ratio_words(k: str, kind: str) -> str:
    return f"constraint {k} ({_KIND_WORDS.get(kind, kind.replace('_', ' '))}): {quotient(kind)}"


def quotient(kind: str) -> str:
    """What a ``ratio_K_KIND`` feature divides: the worst over the limit, or for a kind
    bounded from below (``leg_clearance``) the limit over the worst (<= 1: met, both).

    >>> quotient("leg_velocity"), quotient("leg_clearance")
    ('worst / limit', 'limit / worst')
    """
    from ..constraints import find

    cls = find(kind)
    lower = cls is not None and cls.tight_sides == ("min",)
    return "limit / worst" if lower else "worst / limit"


def _rotating(c: Constraint, problem: Problem) -> bool:
    """A constraint checking a rotation rate (a twist that turns, a path that turns).

    :class:`~gough_design.features.WorstCase`'s closed forms have no ``omega x CB``
    term; :func:`~gough_design.features.worst_ratios` takes such a constraint's exact
    slack.
    """
    return c.rotation_rate(problem) is not None


def constraint_ratio(nodes: NodeSet, c: Constraint) -> Array:
    """Constraint c's worst ratio to its bound over the workspace at every node (exact).

    On a shared plane, over only the moves that can be each node's worst
    (proved: :mod:`gough_design.pruned`); a ``leg_stroke`` from the nodes'
    exact leg lengths.
    """
    problem, R1, r1 = nodes.problem, nodes.R1, nodes.r1
    if nodes.sliding:
        return ratio_column(c, problem, R1, r1)
    if not nodes.shared:
        return worst_ratios(c, problem, R1, r1)
    x, y = R1[:, 0], r1[:, 0]
    bounds = c.spread_bounds(problem)
    if bounds is not None:
        # The kind's own ratio, (longest - shortest) / max, from the exact lengths.
        lo, hi = nodes.lengths()
        return np.asarray(np.max((hi - lo) / bounds[None], axis=1), dtype=float)
    if not _rotating(c, problem) and (fast := WorstCase.of(c, problem)) is not None:
        return pruned_ratios(fast, x, y)
    return worst_ratios(c, problem, R1, r1)


def ratio_feature(k: int, constraint: Constraint) -> Feature:
    """``ratio_K_KIND``: constraint K's worst ratio to its bound over the workspace (<= 1)."""
    title = _ratio_words(str(k), constraint.kind)

    def compute(nodes: NodeSet) -> Array:
        return constraint_ratio(nodes, constraint)

    return Feature(
        f"ratio_{k}_{constraint.kind}",
        Sense.MIN,
        "ratio to the bound",
        title,
        title,
        compute,
        row=title.split(":")[0],
    )


def problem_features(constraints: tuple[Constraint, ...], sliding: bool = False) -> list[Feature]:
    """Every feature of a problem with these constraints, in column order.

    ``reach`` only on a sliding robot (``sliding``), after ``stroke``.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> names = [f.name for f in problem_features(demo_problem().constraints)]
    >>> names[:4]
    ['margin', 'stroke', 'ratio_1_leg_velocity', 'base_radius']
    >>> names[4:]
    ['platform_radius', 'conditioning', 'accuracy', 'force']
    """
    fixed = [f for f in FEATURES.values() if f.name != "reach"]
    ratios = [ratio_feature(k, c) for k, c in enumerate(constraints, start=1)]
    return fixed[:2] + [FEATURES["reach"]] * sliding + ratios + fixed[2:]


def feature_named(name: str) -> Feature | None:
    """The feature of a column name (a ``ratio_K_KIND`` without its constraint's compute);
    ``None``: no feature of that name.

    Examples
    --------
    >>> feature_named("ratio_2_leg_length").title
    'constraint 2 (leg length): worst / limit'
    >>> feature_named("margin").sense
    <Sense.MAX: 'max'>
    """
    if name in FEATURES:
        return FEATURES[name]
    if name.startswith("ratio_"):
        k, _, kind = name[len("ratio_") :].partition("_")
        title = _ratio_words(k, kind)

        def compute(nodes: NodeSet) -> Array | None:
            return None  # named from a column: the constraint is not known here

        return Feature(
            name, Sense.MIN, "ratio to the bound", title, title, compute, row=title.split(":")[0]
        )
    return None


def default_sense(name: str) -> Sense:
    """The sense of feature ``name`` when the objective does not say ``min:``/``max:``."""
    feature = feature_named(name)
    return Sense.MIN if feature is None else feature.sense
