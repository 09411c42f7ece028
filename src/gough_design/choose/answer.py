"""The answer of ``choose``: the :class:`Choice`, its ``nodes.csv`` and ``best.json``.

The words of the answer are built here too: the rule that chose the node
(:func:`rule_text`) and how the sampled features were sampled
(:func:`sampling_text`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .._types import Array
from ..answers import ChooseAnswer
from ..choose_settings import ChooseSettings
from ..io.fmt import number
from ..io.fmt import pose as fmt_pose
from ..problem import Problem
from .objective import Objective

__all__ = [
    "Choice",
    "NoDesign",
    "choice_summary",
    "nodes_table",
    "pose_text",
    "rule_text",
    "sampling_text",
]


class NoDesign(Exception):
    """An answer, not an error: every node of a non-empty region is a singular robot.

    ``reason`` says why, in words; the command prints it and exits 0.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


@dataclass
class Choice:
    """The answer of :func:`choose`."""

    problem: Problem
    regions: Mapping[int | None, BaseGeometry]
    R1: Array  #: (N, legs) nodes
    r1: Array
    columns: dict[str, Array]  #: feature name -> (N,) values
    poses: dict[str, list[dict[str, Any]]]  #: sampled feature -> witness pose per node
    objective: Objective
    best: int  #: the chosen node
    front: NDArray[np.intp] | None  #: Pareto front (node indices), if any
    check: Mapping[str, Any]  #: the chosen design's full check answer
    sampling: str  #: how the sampled features were sampled
    rule: str  #: the rule that chose the design, in words
    eligible: NDArray[np.bool_]  #: the regular nodes at or above the margin floor
    floor: dict[str, float]  #: ``share``, ``largest_margin``, ``floor`` (= share x largest)
    #: the nodes where J loses rank at a workspace pose (:mod:`.singular`), never chosen
    singular: NDArray[np.bool_] = dataclasses.field(default_factory=lambda: np.zeros(0, bool))
    #: what the user must know about the choice (the objective's fallback), in words
    warnings: list[str] = dataclasses.field(default_factory=list)
    #: on a long path (:class:`~.features.LazyConditioning`), the nodes whose conditioning
    #: is over every sampled pose (elsewhere a lower bound); ``None``: every node's is
    conditioning_exact: NDArray[np.bool_] | None = None

    @property
    def shared(self) -> bool:
        return list(self.regions) == [None]

    def design(self, k: int) -> dict[str, Any]:
        """Node k's design: ``{"R1", "r1"}`` or per leg a list."""
        if self.shared:
            return {"R1": float(self.R1[k, 0]), "r1": float(self.r1[k, 0])}
        return [
            {"leg": leg + 1, "R1": float(self.R1[k, leg]), "r1": float(self.r1[k, leg])}
            for leg in range(self.R1.shape[1])
        ]  # type: ignore[return-value]


def nodes_table(choice: Choice) -> tuple[list[str], list[list[Any]]]:
    """The contract's ``nodes.csv``: header and rows."""
    legs = choice.R1.shape[1]
    if choice.shared:
        head = ["R1", "r1"]
        coords = np.column_stack([choice.R1[:, 0], choice.r1[:, 0]])
    else:
        head = [f"{n}_{leg}" for leg in range(1, legs + 1) for n in ("R1", "r1")]
        coords = np.stack([choice.R1, choice.r1], axis=2).reshape(len(choice.R1), -1)
    names = ["margin", "stroke"] + [k for k in choice.columns if k not in ("margin", "stroke")]
    exact = choice.conditioning_exact
    head += names + (["conditioning_exact"] if exact is not None else [])
    head += [f"{k}_pose" for k in choice.poses]
    rows = []
    for i in range(len(coords)):
        row: list[Any] = [float(v) for v in coords[i]]
        row += [float(choice.columns[n][i]) for n in names]
        if exact is not None:
            row.append(int(exact[i]))  # 0: the worst over the probe poses, a lower bound
        row += [pose_text(choice.poses[k][i]) for k in choice.poses]
        rows.append(row)
    return head, rows


def _cell_number(x: float | None) -> str:
    """A number in a pose cell: 6 significant digits."""
    return number(x, 6)


def pose_text(pose: Mapping[str, Any]) -> str:
    """A pose in a ``nodes.csv`` cell: :func:`~gough_design.io.fmt.pose`'s compact
    style, its numbers to 6 significant digits.

    Examples
    --------
    >>> pose_text({"segment": 2, "lambda": 0.35}), pose_text({"box": 1, "point": [0.1, 0, 1]})
    ('segment 2 lambda 0.35', 'box 1 point (0.1 0 1)')
    """
    return fmt_pose(pose, _cell_number, style="compact")


def choice_summary(choice: Choice) -> ChooseAnswer:
    """``best.json``: the chosen design, its features and its full check answer."""
    k = choice.best
    return {
        "objective": choice.objective.describe(),
        "rule": choice.rule,
        "margin_floor": {
            **choice.floor,
            "eligible": int(choice.eligible.sum()),
            "singular": int(choice.singular.sum()),
        },
        "warnings": list(choice.warnings),
        "node": k + 1,
        "nodes": len(choice.R1),
        "design": choice.design(k),
        # JSON has no infinity: a singular worst case is null.
        "features": {
            name: float(v[k]) if math.isfinite(v[k]) else None for name, v in choice.columns.items()
        },
        "poses": {name: p[k] for name, p in choice.poses.items()},
        "sampling": choice.sampling,
        "check": choice.check,
    }


def rule_text(
    objective: Objective,
    settings: ChooseSettings,
    eligible: NDArray[np.bool_],
    singular: NDArray[np.bool_],
    largest: float,
    warnings: list[str],
) -> str:
    """The rule that chose the design, in words (``best.json``'s ``rule``)."""
    count, total = int(eligible.sum()), len(eligible)
    floor = settings.margin_floor * largest
    excluded = (
        f", none of them singular (J losing rank at a workspace pose: {int(singular.sum())} "
        "node(s) excluded)"
        if singular.any()
        else ""
    )
    if settings.margin_floor > 0:
        rule = (
            f"{objective.describe()} over the {count} of {total} nodes whose margin is at "
            f"least {settings.margin_floor:g} x {largest:.4g} (the largest margin, about the "
            f"region's inradius) = {floor:.4g}{excluded}"
        )
    else:
        rule = (
            f"{objective.describe()} over all {count} regular of {total} nodes "
            f"(no margin floor){excluded}"
        )
    if warnings:
        rule += " (" + warnings[0] + ")"
    return rule


def sampling_text(
    problem: Problem,
    settings: ChooseSettings,
    poses: int,
    exact: NDArray[np.bool_] | None = None,
    probes: int = 0,
) -> str:
    """How the sampled features were sampled, in words (``best.json``'s ``sampling``).

    ``exact``: on a long path, the nodes whose conditioning is over every
    sampled pose; ``probes``: the number of probe poses elsewhere.
    """
    box_txt = f", a {settings.box_samples}^3 grid per box" if problem.boxes else ""
    sampling = (
        f"{poses} poses: {settings.segment_samples} equally spaced per segment "
        f"(ends included){box_txt}; characteristic length "
        + (
            f"{settings.characteristic_length:g}"
            if settings.characteristic_length is not None
            else "|r1| of the node"
        )
    )
    if exact is not None:
        sampling += (
            f"; conditioning exact (every pose) at {int(exact.sum())} of {len(exact)} nodes: "
            "the chosen one, every node whose lower bound could beat or tie it, and the "
            "largest margin's; at the others the worst over "
            f"{probes} probe poses, a lower bound (column conditioning_exact)"
        )
    return sampling
