"""DEMOCRAT's third step: a grid over the design region, features at every node, a choice.

The seed: "a grid is created in the design region and for each node of this
grid we may compute the values of other features of the robot in order to
determine the optimal robot geometry".  :func:`choose` does that, and picks
a node by an :class:`Objective`.

The package, in the order the data flows:

* :mod:`.nodes`: the grid over the region (per-leg planes: a random draw
  from every leg's grid), the pointwise-only kinds checked at its nodes, the
  margins;
* :mod:`.feature`: the :class:`Feature` registry, every column of
  ``nodes.csv`` with its sense, unit and words (the report reads them);
* :mod:`.objective`: the :class:`Objective` classes parsed from
  ``--objective`` (one feature, a weighted sum, a Pareto front);
* :mod:`.search`: :func:`choose`, the steps from the region to the chosen
  node;
* :mod:`.answer`: the :class:`Choice`, ``nodes.csv`` and ``best.json``.

Features at every node (columns of ``nodes.csv``):

``margin``
    The distance to the region's boundary in the design plane (per-leg: the
    smallest over legs): how far a manufacturing error in R1, r1 may go.
    The objective only sees nodes whose margin is at least a share
    (``[choose] margin_floor``, default 0.25) of the largest margin.
``stroke``
    The largest, over legs, of max length minus min length over the
    workspace (exact).
``ratio_K_KIND``
    Constraint K's worst ratio to its bound over the workspace (exact; <= 1).
``base_radius``, ``platform_radius``
    The largest ``|R1|`` and ``|r1|``: the robot's size.
``conditioning``, ``accuracy``, ``force``
    Sampled worst cases (:mod:`gough_design.features`), each with the pose
    where it occurs in a ``*_pose`` column.  On a long path (more than
    :data:`~gough_design.features.FULL_PAIRS` node-pose pairs, the
    conditioning alone) the conditioning is exact where the choice depends
    on it and a lower bound elsewhere
    (:class:`~gough_design.features.LazyConditioning`; column
    ``conditioning_exact``).
"""

from __future__ import annotations

from .answer import Choice, NoDesign, choice_summary, nodes_table, pose_text
from .feature import FEATURES, Feature, Sense, feature_named, problem_features
from .nodes import EmptyRegion, design_nodes, pointwise_kinds
from .objective import (
    DEFAULT_OBJECTIVE,
    Objective,
    ParetoFront,
    SingleFeature,
    WeightedSum,
    pareto_front,
    parse_objective,
    scaled,
)
from .search import choose

__all__ = [
    "DEFAULT_OBJECTIVE",
    "FEATURES",
    "Choice",
    "EmptyRegion",
    "Feature",
    "NoDesign",
    "Objective",
    "ParetoFront",
    "Sense",
    "SingleFeature",
    "WeightedSum",
    "choice_summary",
    "choose",
    "design_nodes",
    "feature_named",
    "nodes_table",
    "parse_objective",
    "pareto_front",
    "pointwise_kinds",
    "pose_text",
    "problem_features",
    "scaled",
]
