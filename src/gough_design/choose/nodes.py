"""The nodes ``choose`` chooses among: a grid over the design region, and their margins.

A shared plane: a square grid over the region's bounds whose step gives
about ``nodes`` points inside the region (nodes outside are dropped).
Per-leg planes: such a grid in every leg's region, and node j takes, for
every leg, a point of that leg's grid drawn at random (seeded, so runs
repeat): the product of the grids is too large to enumerate.

The constraints the exact engine cannot draw (:func:`pointwise_kinds`) are
checked at the grid's nodes instead; the nodes where one fails are dropped.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .._types import Array
from ..choose_settings import ChooseSettings
from ..constraints import Constraint, LegLength
from ..errors import ProblemError
from ..features import WorstCase, per_leg_columns
from ..problem import Problem
from ..pruned import pruned_lengths
from ..region import correct_region
from ..sliding_features import exact_columns, is_sliding

__all__ = ["EmptyRegion", "NodeSet", "design_nodes", "drawn_regions", "node_set", "pointwise_kinds"]


class EmptyRegion(ProblemError):
    """The correct region is empty: ``choose`` has no design to choose from.

    A :class:`~gough_design.errors.ProblemError` (key ``constraint``) whose
    message says where to look next, in the API's words (the command line
    says it in its own).
    """

    def __init__(self) -> None:
        super().__init__(
            "constraint",
            "the correct region is empty, no design to choose from: tightest(problem, k) gives "
            "the smallest bound of each constraint k that some design meets with the others as "
            "written, or says that the others leave no design",
        )


@dataclass
class NodeSet:
    """The nodes of a choice and what every feature reads (:mod:`.feature`).

    ``R1``, ``r1``: (N, legs) the nodes' designs (on a shared plane every
    column is the same); ``margin``: (N,) each node's distance to the
    region's boundary (per-leg: the smallest over legs).  ``sampled``: the
    sampled features' columns (filled by the search once they are computed).
    """

    problem: Problem
    settings: ChooseSettings
    R1: Array
    r1: Array
    margin: Array
    shared: bool
    #: every node's shortest and longest leg lengths (N, legs), when already known
    span: tuple[Array, Array] | None = None
    sampled: dict[str, Array] = field(default_factory=dict)
    #: the closed forms of every leg's length over the workspace (built once: on a long
    #: path they take a share of a second)
    length_case: WorstCase | None = None
    #: a sliding robot's ``stroke`` and ``reach`` columns (:mod:`gough_design.sliding_features`)
    rail: dict[str, Array] | None = None

    @property
    def sliding(self) -> bool:
        """Whether the robot is a sliding one (its own features: ``sliding_features``)."""
        return is_sliding(self.problem)

    def rail_columns(self) -> dict[str, Array]:
        """A sliding robot's exact ``stroke`` (rail travel) and ``reach``; computed once."""
        if self.rail is None:
            self.rail = exact_columns(self.problem, self.R1, self.r1)
        return self.rail

    def lengths(self) -> tuple[Array, Array]:
        """On a shared plane, every node's shortest and longest leg lengths (N, legs).

        Exact, over only the moves that can be each node's worst (proved:
        :mod:`gough_design.pruned`); computed once.
        """
        if self.span is None:
            if self.length_case is None:
                self.length_case = WorstCase(LegLength(max=1.0), self.problem)
            self.span = pruned_lengths(self.length_case, self.R1[:, 0], self.r1[:, 0])
        return self.span


def pointwise_kinds(problem: Problem) -> list[Constraint]:
    """The constraints ``choose`` checks at each node instead of drawing them in the region.

    Those :func:`~gough_design.region.correct_region` cannot draw: not conic
    (:func:`~gough_design.certify.contour.contour_kinds`) and refused by the
    certified contours (:func:`~gough_design.certify.contour.supports`, e.g. an
    orientation range).  Every other kind is in the drawn region, so a node's
    margin is its distance to the boundary of every constraint.
    """
    from ..certify.contour import contour_kinds, supports

    return [
        problem.constraints[j]
        for j in contour_kinds(problem)
        # drawn_in_choose: a kind whose region choose's tolerance would refuse (conditioning)
        if supports(problem, j) is not None or not type(problem.constraints[j]).drawn_in_choose
    ]


def drawn_regions(
    problem: Problem,
    pointwise: Sequence[Constraint],
    progress: Callable[[float, str], None] | None = None,
) -> Mapping[int | None, BaseGeometry]:
    """The exact region of the constraints the exact engine draws (the rectangle if none)."""
    drawn = tuple(c for c in problem.constraints if not any(c is d for d in pointwise))
    if drawn:
        return correct_region(dataclasses.replace(problem, constraints=drawn), progress=progress)
    return {key: shapely.box(*problem.plane.bounds) for key in problem.plane_keys}


def node_set(
    problem: Problem,
    regions: Mapping[int | None, BaseGeometry],
    nodes: int,
    pointwise: Sequence[Constraint],
    settings: ChooseSettings,
) -> NodeSet:
    """About ``nodes`` nodes in the regions where every pointwise-only kind holds.

    Raises :class:`EmptyRegion` if a region is empty or no node meets the
    pointwise kinds.
    """
    if any(g.is_empty for g in regions.values()):
        raise EmptyRegion
    legs = problem.robot.legs
    if list(regions) == [None]:
        lengths_case = WorstCase(LegLength(max=1.0), problem)
        pts, margin, span = _grid_nodes(
            problem,
            regions[None],
            nodes,
            pointwise,
            None,
            lambda x, y: pruned_lengths(lengths_case, x, y),
        )
        R1, r1 = per_leg_columns(problem, pts[:, 0], pts[:, 1])
        return NodeSet(
            problem,
            settings,
            R1,
            r1,
            np.asarray(margin, float),
            True,
            span,
            length_case=lengths_case,
        )
    rng = np.random.default_rng(0)
    R1 = np.zeros((nodes, legs))
    r1 = np.zeros((nodes, legs))
    margin = np.full(nodes, np.inf)
    for key, region in regions.items():
        leg = int(key) - 1  # type: ignore[arg-type]
        pts, m, _ = _grid_nodes(problem, region, nodes, pointwise, leg)
        pick = rng.integers(0, len(pts), nodes)
        R1[:, leg], r1[:, leg] = pts[pick, 0], pts[pick, 1]
        margin = np.minimum(margin, m[pick])
    return NodeSet(problem, settings, R1, r1, np.asarray(margin, float), False)


def _grid_nodes(
    problem: Problem,
    region: BaseGeometry,
    n: int,
    pointwise: Sequence[Constraint],
    leg: int | None,
    lengths: Callable[[Array, Array], tuple[Array, Array]] | None = None,
) -> tuple[Array, Array, tuple[Array, Array] | None]:
    """About ``n`` nodes inside ``region`` where every pointwise-only kind holds, and margins.

    The margin is the distance to the region's boundary; with pointwise-only
    kinds (no exact curve), also to the nearest grid node where one fails: an
    upper bound of the distance to their boundary, within about one grid step.
    ``leg``: the leg of a per-leg plane (``None``: the shared plane, every leg).
    ``lengths``: on a shared plane, every node's shortest and longest leg
    lengths (N, legs) (:func:`~gough_design.pruned.pruned_lengths`, exact): a
    leg_stroke's verdict ``longest - shortest <= max`` from them, the kind's
    own closed forms without a pass over every move at every node; returned
    for the nodes kept (else ``None``).
    """
    want = n
    pts = design_nodes(region, want)
    ok = np.ones(len(pts), bool)
    span: tuple[Array, Array] | None = None
    for _ in range(3):
        if not pointwise:
            break
        ok = np.ones(len(pts), bool)
        span = None
        for c in pointwise:
            bounds = c.spread_bounds(problem)
            if bounds is not None and leg is None and lengths is not None:
                if span is None:
                    span = lengths(pts[:, 0], pts[:, 1])
                ok &= np.all(span[1] - span[0] <= bounds[None], axis=1)
                continue
            for k in range(problem.robot.legs) if leg is None else [leg]:
                ok &= c.feasible(problem, k, pts[:, 0], pts[:, 1])
        if ok.sum() >= 0.8 * n or not ok.any():
            break
        want = int(min(want * 1.3 * n / max(int(ok.sum()), 1), 50 * n))
        pts = design_nodes(region, want)
    if not ok.any():
        raise EmptyRegion
    margin = shapely.distance(shapely.points(pts[ok]), region.boundary)
    if not ok.all():
        from scipy.spatial import cKDTree  # at the call: scipy.spatial is slow to import

        near, _ = cKDTree(pts[~ok]).query(pts[ok])
        margin = np.minimum(margin, near)
    kept = None if span is None else (span[0][ok], span[1][ok])
    return pts[ok], np.asarray(margin, float), kept


def design_nodes(region: BaseGeometry, n: int, *, rng: np.random.Generator | None = None) -> Array:
    """About ``n`` nodes (within 10 % where the region allows) of a square grid inside it.

    (m, 2); the step is searched until the count is within 10 % of ``n``.

    Examples
    --------
    >>> import shapely
    >>> pts = design_nodes(shapely.box(0, 0, 2, 1), 200)
    >>> 180 <= len(pts) <= 220, bool(shapely.contains_xy(shapely.box(0, 0, 2, 1), *pts.T).all())
    (True, True)
    >>> design_nodes(shapely.MultiPolygon(), 10).shape
    (0, 2)
    """
    if region.is_empty or n < 1:
        return np.zeros((0, 2))
    x0, y0, x1, y1 = region.bounds
    area = region.area

    def grid(h: float) -> Array | None:
        if math.ceil((x1 - x0) / h + 1) * math.ceil((y1 - y0) / h + 1) > 400 * n + 400:
            return None  # far too fine (a sliver's step): never built
        xs = np.arange(x0 + h / 2, x1, h) if x1 - x0 > h else np.array([(x0 + x1) / 2])
        ys = np.arange(y0 + h / 2, y1, h) if y1 - y0 > h else np.array([(y0 + y1) / 2])
        gx, gy = np.meshgrid(xs, ys)
        cand = np.column_stack([gx.ravel(), gy.ravel()])
        inside: Array = cand[shapely.contains_xy(region, cand[:, 0], cand[:, 1])]
        return inside

    h = math.sqrt(area / n) if area > 0 else max(x1 - x0, y1 - y0) / max(n, 1)
    best = np.zeros((0, 2))
    # The step giving about n nodes (within 10 %): the count goes as 1 / h^2.
    for k in range(40):
        pts = grid(h)
        if pts is None:
            h *= 2.0
            continue
        if abs(len(pts) - n) < abs(len(best) - n):
            best = pts
        if 0.9 * n <= len(pts) <= 1.1 * n or area == 0:
            break
        h *= math.sqrt(max(len(pts), 0.5) / n) ** (0.5 if k > 10 else 1.0)
    pts = best
    if not len(pts):
        p = region.representative_point()
        pts = np.array([[p.x, p.y]])
    return pts
