"""The search of ``choose``: nodes, their features, the objective's node among the eligible.

:func:`choose` runs the steps in order: the region and its nodes
(:mod:`.nodes`), the exact features then the sampled ones (:mod:`.feature`),
the singular nodes, the margin floor and the objective's pick
(:mod:`.objective`), and the chosen design's full check (:mod:`.answer`).

On a long path (more than :data:`~gough_design.features.FULL_PAIRS`
node-pose pairs, the conditioning alone) the conditioning is exact where the
choice depends on it and a lower bound elsewhere
(:class:`~gough_design.features.LazyConditioning`): the pick is repeated,
each round making exact the nodes that could change it, until none could.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .._types import Array
from ..choose_settings import ChooseSettings
from ..errors import ArgumentError
from ..evaluate import check
from ..features import (
    FULL_PAIRS,
    LazyConditioning,
    Poses,
    distinct_poses,
    sample_poses,
    sampled_features,
)
from ..problem import Problem
from ..region import require_exact
from ..singular import RANK_RATIO, det_singular, singular_at_poses, structurally_singular
from ..sliding_features import GOUGH_ONLY, is_sliding
from .answer import Choice, NoDesign, rule_text, sampling_text
from .feature import FEATURES, Feature, problem_features
from .nodes import NodeSet, drawn_regions, node_set, pointwise_kinds
from .objective import DEFAULT_OBJECTIVE, Objective, parse_objective

__all__ = ["choose"]

Progress = Callable[[float, str], None]

#: Nodes made exact together while the lazy conditioning looks for the chosen one.
_LAZY_BATCH = 8


def choose(
    problem: Problem,
    nodes: int = 2000,
    objective: Objective | str | None = None,
    settings: ChooseSettings | None = None,
    progress: Progress | None = None,
    regions: Mapping[int | None, BaseGeometry] | None = None,
) -> Choice:
    """DEMOCRAT's third step: features at the nodes of a grid over the design region.

    Parameters
    ----------
    problem : Problem
    nodes : int
        About this many nodes (default 2000).
    objective : Objective or str, optional
        See :func:`~gough_design.choose.parse_objective`; default: the
        smallest worst condition number, or, where it is undefined at every
        regular node (fewer than six legs), the largest margin
        (:attr:`Choice.warnings` and the rule say so).  Whatever the
        objective, it never chooses a node where the Jacobian loses rank at
        a sampled workspace pose or that lies within 1e-3 of the diagonal
        of ``R1 = 0`` or ``r1 = 0`` (:mod:`gough_design.singular`):
        :class:`NoDesign` if every node does.  And it chooses among the
        nodes whose margin is at least ``settings.margin_floor`` (default
        0.25) times the largest margin among the nodes (about the region's
        inradius): the design keeps a stated distance from the region's
        boundary (:attr:`Choice.rule` says it in words).  A kind no region
        draws (:func:`pointwise_kinds`) is checked at the nodes by its exact
        pointwise verdict; the margin is then also at most the distance to
        the nearest grid node where it fails (within about one grid step).
    settings : ChooseSettings, optional
        Default: the problem's ``[choose]`` table, else the defaults.
    progress : callable, optional
        ``progress(share, text)``, ``share`` from 0 to 1.
    regions : mapping, optional
        The exact region of the constraints the exact engine draws, if
        already computed.

    Raises
    ------
    ProblemError
        :class:`~gough_design.choose.EmptyRegion` if the region is empty; an
        :class:`~gough_design.errors.ArgumentError` (``field``
        ``"objective"``) if the objective names a feature not computed.
    NoDesign
        Every node is a singular robot (an answer: the command exits 0).

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> c = choose(demo_problem(), nodes=200)
    >>> bool(c.check["feasible"]), len(c.R1) > 100
    (True, True)
    """
    require_exact(problem, drawing=False)
    default = objective is None
    if not isinstance(objective, Objective):
        objective = parse_objective(DEFAULT_OBJECTIVE if objective is None else objective)
    goal = objective
    settings = _settings(problem, settings)
    say: Progress = progress or (lambda share, text: None)
    say(0.0, "region")
    # Kinds no region draws (orientation ranges) are checked pointwise at the nodes.
    pointwise = pointwise_kinds(problem)
    if regions is None:
        regions = drawn_regions(
            problem, pointwise, lambda share, text: say(0.08 * share, f"region: {text}")
        )
    regions = dict(regions)
    at = node_set(problem, regions, nodes, pointwise, settings)
    sliding = is_sliding(problem)  # its own features: sliding_features.py
    features = problem_features(problem.constraints, sliding)
    say(0.09, "exact features")
    columns = _exact_columns(at, features, say)
    poses = sample_poses(problem, settings)
    lazy = _sample(at, goal, poses, say)
    for f in features:
        if f.sampled:
            values = f.compute(at)
            if values is not None:
                columns[f.name] = values
    _require_features(goal, columns, skip=default and sliding)
    found = _decide(at, columns, goal, default, lazy, say)
    say(0.97, "check")
    R1, r1 = at.R1, at.r1
    best = found.best
    answer = check(
        problem,
        float(R1[best, 0]) if at.shared else R1[best].tolist(),
        float(r1[best, 0]) if at.shared else r1[best].tolist(),
    )
    if lazy is not None:
        sampling = sampling_text(problem, settings, len(poses.P), lazy.exact, len(lazy.probes))
    else:
        sampling = sampling_text(problem, settings, len(poses.P))
    say(1.0, "done")
    return Choice(
        problem,
        regions,
        R1,
        r1,
        columns,
        _pose_columns(at, lazy, poses),
        found.objective,
        best,
        found.front,
        answer,
        sampling,
        rule_text(
            found.objective, settings, found.eligible, found.singular, found.largest, found.warnings
        ),
        found.eligible,
        {"share": settings.margin_floor, "largest_margin": found.largest, "floor": found.floor},
        found.singular,
        found.warnings,
        None if lazy is None else lazy.exact.copy(),
    )


def _settings(problem: Problem, settings: ChooseSettings | None) -> ChooseSettings:
    """The settings given, else the problem's ``[choose]`` table, else the defaults;
    without a ``characteristic_length``, the first ``conditioning`` constraint's
    ``length`` (so that the conditioning objective and the constraint's
    ``max_condition`` are one number), else the node's ``|r1|``."""
    if settings is None:
        settings = problem.choose if isinstance(problem.choose, ChooseSettings) else None
    settings = settings or ChooseSettings()
    if settings.characteristic_length is None:
        lengths = [
            float(c.length)  # type: ignore[attr-defined]
            for c in problem.constraints
            if c.kind == "conditioning"
        ]
        if lengths:
            settings = replace(settings, characteristic_length=lengths[0])
    return settings


def _exact_columns(at: NodeSet, features: list[Feature], say: Progress) -> dict[str, Array]:
    """The exact features' columns, in column order."""
    columns: dict[str, Array] = {}
    ratios = sum(f.name.startswith("ratio_") for f in features)
    done = 0
    for f in features:
        if f.sampled:
            continue
        values = f.compute(at)
        if values is not None:  # None: the problem does not give what it needs
            columns[f.name] = values
        if f.name == "stroke":
            say(0.12, "exact features")
        elif f.name.startswith("ratio_"):
            done += 1
            say(0.12 + 0.03 * done / ratios, "exact features")
    return columns


def _sample(at: NodeSet, goal: Objective, poses: Poses, say: Progress) -> LazyConditioning | None:
    """Fill ``at.sampled``; on a long path, the lazy conditioning (else ``None``)."""
    problem, settings, R1, r1 = at.problem, at.settings, at.R1, at.r1
    if at.sliding:
        at.sampled = {}  # the Gough Jacobian's features: absent (sliding_features.GOUGH_ONLY)
        return None
    if (
        problem.robot.legs >= 6
        and not settings.leg_length_error
        and not len(settings.wrenches)
        and goal.lower_bounds_suffice
        and len(R1) * len(distinct_poses(poses)) > FULL_PAIRS
    ):
        # A long path: the conditioning exact only where the choice depends on it.
        say(0.15, "sampled features: probes")
        lazy = LazyConditioning(problem, R1, r1, settings, poses=poses)
        at.sampled = {"conditioning": lazy.value}  # updated in place as nodes become exact
        return lazy
    at.sampled = sampled_features(
        problem,
        R1,
        r1,
        settings,
        progress=lambda s: say(0.15 + 0.8 * s, "sampled features"),
        poses=poses,
    )
    return None


def _pose_columns(
    at: NodeSet, lazy: LazyConditioning | None, poses: Poses
) -> dict[str, list[dict[str, Any]]]:
    """Every sampled feature's witness pose at every node."""
    if lazy is not None:
        return {"conditioning": [poses.names[j] for j in lazy.pose]}
    return {
        name: [poses.names[j] for j in at.sampled[name + "_pose"]]
        for name in ("conditioning", "accuracy", "force")
        if name in at.sampled
    }


def _require_features(goal: Objective, columns: Mapping[str, Array], skip: bool = False) -> None:
    """An :class:`~gough_design.errors.ArgumentError` if the objective reads a feature not
    computed, with what the problem file must give where that is why.  ``skip``: the
    default objective on a sliding robot (the margin chooses instead)."""
    if skip:
        return
    for f in goal.features:
        if f not in columns:
            needs = FEATURES[f].needs if f in FEATURES else ""
            if f in GOUGH_ONLY and "conditioning" not in columns:
                needs = "a Gough-robot feature, not computed on a sliding robot"
            hint = f" ({needs})" if needs else ""
            raise ArgumentError(
                "objective", f"unknown feature {f!r}{hint}; known: " + ", ".join(columns)
            )


@dataclass
class _Found:
    """What the search decided: the node, the objective that chose it, and the rule's figures."""

    objective: Objective
    best: int
    front: NDArray[np.intp] | None
    eligible: NDArray[np.bool_]
    singular: NDArray[np.bool_]
    largest: float  #: the largest margin among the regular nodes
    floor: float  #: share x largest
    warnings: list[str]


def _decide(
    at: NodeSet,
    columns: dict[str, Array],
    goal: Objective,
    default: bool,
    lazy: LazyConditioning | None,
    say: Progress,
) -> _Found:
    """The regular nodes, the margin floor and the objective's node among the eligible.

    With the lazy conditioning, repeated until every node that could change the
    choice is exact.
    """
    problem, settings, R1, r1 = at.problem, at.settings, at.R1, at.r1
    legs = problem.robot.legs
    structural = (
        structurally_singular(problem, R1[:, 0], r1[:, 0])
        if at.shared and not at.sliding
        else np.zeros(len(R1), dtype=bool)
    )
    at_poses: NDArray[np.bool_] | None
    if at.sliding:  # singular where a pose is at the edge of reach (e . AB = 0)
        at_poses = ~(columns["reach"] > 0)
    else:
        # Six legs: the certified sign of det J (between the sampled poses too).
        at_poses = (
            det_singular(problem, R1, r1)
            if legs == 6
            else None
            if legs > 6
            else singular_at_poses(problem, R1, r1, settings)
        )
    by_condition = legs >= 6 and not at.sliding

    def singular_now() -> NDArray[np.bool_]:
        # Never a singular robot: the nodes where J loses rank at a workspace pose
        # (six legs: the sign of det J, certified, and the conditioning's sampled
        # value; fewer: at a sampled pose) or that lie within the margin of a
        # structural singular set (R1 = 0, r1 = 0).  A lower bound of the
        # conditioning at or above 1 / RANK_RATIO proves it.
        found = np.zeros(len(R1), bool) if at_poses is None else at_poses
        if by_condition:
            found = found | ~(columns["conditioning"] < 1.0 / RANK_RATIO)
        return np.asarray(found | structural, dtype=bool)

    if lazy is not None:
        _exact_top_margin(columns, lazy, singular_now)
    while True:
        singular = singular_now()
        regular = ~singular
        if not regular.any():
            raise NoDesign(
                f"every one of the {len(R1)} nodes of the correct region is a singular robot (its "
                "Jacobian loses rank at a workspace pose, or it lies within "
                "1e-3 of the diagonal of R1 = 0 or r1 = 0): no design to propose"
            )
        warnings: list[str] = []
        chosen_by = goal
        if default and (at.sliding or not np.isfinite(columns["conditioning"][regular]).any()):
            why = (
                "a Gough-robot feature, not computed on a sliding robot"
                if at.sliding
                else f"{legs} legs: the Jacobian has fewer rows than columns"
                if legs < 6
                else "infinite at every regular node"
            )
            warnings.append(
                f"the default objective, minimise conditioning, is undefined here ({why}): "
                "the design is chosen by the largest margin instead"
            )
            chosen_by = parse_objective("margin")
        # The margin floor: a design on the region's boundary is incorrect after
        # any manufacturing error, so the objective only sees nodes some way in.
        largest = float(np.max(columns["margin"][regular]))
        floor = settings.margin_floor * largest
        eligible = regular & (columns["margin"] >= floor)
        best, front = chosen_by.pick(columns, eligible)
        if lazy is None:
            break
        need = _doubtful(columns, lazy, chosen_by, eligible, best, front)
        if not need:
            break
        say(0.15 + 0.8 * float(lazy.exact.mean()), "sampled features: exact where it matters")
        lazy.exact_at(np.array(need, dtype=np.intp))
    return _Found(chosen_by, best, front, eligible, singular, largest, floor, warnings)


def _exact_top_margin(
    columns: Mapping[str, Array],
    lazy: LazyConditioning,
    singular_now: Callable[[], NDArray[np.bool_]],
) -> None:
    """The margin floor's node (the largest margin among regular nodes) proved regular."""
    while True:
        regular = ~singular_now()
        if not regular.any():
            return
        top = int(np.argmax(np.where(regular, columns["margin"], -np.inf)))
        if lazy.exact[top]:
            return
        lazy.exact_at(np.array([top]))


def _doubtful(
    columns: Mapping[str, Array],
    lazy: LazyConditioning,
    chosen_by: Objective,
    eligible: NDArray[np.bool_],
    best: int,
    front: NDArray[np.intp] | None,
) -> list[int]:
    """The nodes to make exact before the choice can stand (none: it stands).

    The chosen node; every node of a Pareto front (then it is the front over
    the regular nodes alone: a singular node off it is dominated by one on
    it); and, when the objective is the conditioning, up to ``_LAZY_BATCH``
    eligible nodes whose lower bound could beat it (or tie it at a lower index).
    """
    need = [best] if not lazy.exact[best] else []
    if front is not None:
        need += [int(j) for j in front if not lazy.exact[j]]
    if "conditioning" in chosen_by.features and not need:
        v = columns["conditioning"][best]
        low = columns["conditioning"]
        doubt = eligible & ~lazy.exact & ((low < v) | ((low == v) & (np.arange(len(low)) < best)))
        idx = np.flatnonzero(doubt)
        need = idx[np.argsort(low[idx], kind="stable")[:_LAZY_BATCH]].tolist()
    return need
