"""DEMOCRAT's third step: a grid over the design region, features at every node, a choice.

The seed: "a grid is created in the design region and for each node of this
grid we may compute the values of other features of the robot in order to
determine the optimal robot geometry".  :func:`choose` does that, and picks
a node by an :class:`Objective`.

Nodes.  A shared plane: a square grid over the region's bounds whose step
gives about ``nodes`` points inside the region (nodes outside are dropped).
Per-leg planes: such a grid in every leg's region, and node j takes, for
every leg, a point of that leg's grid drawn at random (seeded, so runs
repeat): the product of the grids is too large to enumerate.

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
    Sampled worst cases (:mod:`.features`), each with the pose where it
    occurs in a ``*_pose`` column.  On a long path (more than
    :data:`~.features.FULL_PAIRS` node-pose pairs, the conditioning alone)
    the conditioning is exact where the choice depends on it and a lower
    bound elsewhere (:class:`~.features.LazyConditioning`; column
    ``conditioning_exact``).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .answers import ChooseAnswer
from .choose_settings import ChooseSettings
from .constraints import Constraint, LegLength
from .constraints.leg_stroke import LegStroke
from .errors import ArgumentError, ProblemError
from .evaluate import check
from .features import (
    FULL_PAIRS,
    LazyConditioning,
    WorstCase,
    distinct_poses,
    per_leg_columns,
    sample_poses,
    sampled_features,
    stroke,
    worst_ratios,
)
from .problem import Problem
from .pruned import pruned_lengths, pruned_ratios
from .region import correct_region, require_exact
from .singular import RANK_RATIO, singular_at_poses, structurally_singular

__all__ = [
    "Choice",
    "NoDesign",
    "Objective",
    "choose",
    "design_nodes",
    "parse_objective",
    "pareto_front",
]

Array = NDArray[np.float64]

#: Features a larger value of which is better; every other one is minimised.
MAXIMISED = frozenset({"margin"})


class Sense(enum.Enum):
    MIN = "min"
    MAX = "max"


@dataclass(frozen=True)
class Objective:
    """What to optimise over the nodes.

    ``kind`` is ``"single"`` (one feature), ``"weighted"`` (a weighted sum of
    features, each scaled to [0, 1] over the nodes, maximised ones turned
    round) or ``"pareto"`` (the Pareto front of two features; the chosen node
    is the front's node nearest the ideal point in the scaled features).
    """

    kind: str
    features: tuple[str, ...]
    weights: tuple[float, ...] = ()
    senses: tuple[Sense, ...] = ()

    def describe(self) -> str:
        """The objective in words, for reports."""
        if self.kind == "single":
            return f"{self.senses[0].value}imise {self.features[0]}"
        if self.kind == "weighted":
            parts = [f"{w:g}*{f}" for f, w in zip(self.features, self.weights, strict=True)]
            return "minimise the weighted sum " + " + ".join(parts) + " (features scaled to [0, 1])"
        return f"Pareto front of {self.features[0]} and {self.features[1]}, node nearest the ideal"


#: Why ``choose`` has nothing to choose from, and where to look next.
_EMPTY = (
    "the correct region is empty, no design to choose from: `gough-design tightest "
    "PROBLEM --constraint K` gives the smallest bound of each constraint K that some design meets "
    "with the others as written, or says that the others leave no design"
)


class NoDesign(Exception):
    """An answer, not an error: every node of a non-empty region is a singular robot.

    ``reason`` says why, in words; the command prints it and exits 0.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


#: The default objective (``objective=None``): the smallest worst condition number.
DEFAULT_OBJECTIVE = "conditioning"


def parse_objective(text: str) -> Objective:
    """``"conditioning"``, ``"max:margin"``, ``"stroke=1,conditioning=2"``, ``"pareto:A,B"``.

    Examples
    --------
    >>> parse_objective("pareto:stroke,margin").features
    ('stroke', 'margin')
    >>> parse_objective("stroke=1,conditioning=0.5").weights
    (1.0, 0.5)
    """

    def sense(name: str) -> tuple[str, Sense]:
        if name.startswith(("min:", "max:")):
            return name[4:], Sense(name[:3])
        return name, Sense.MAX if name in MAXIMISED else Sense.MIN

    text = text.strip()
    if text.startswith("pareto:"):
        names = [t.strip() for t in text[len("pareto:") :].split(",")]
        if len(names) != 2 or not all(names):
            raise ArgumentError("objective", "pareto: takes two features, 'pareto:A,B'")
        parsed = [sense(n) for n in names]
        return Objective("pareto", tuple(p[0] for p in parsed), (), tuple(p[1] for p in parsed))
    if "=" in text:
        feats, weights, senses = [], [], []
        for item in text.split(","):
            name, _, w = item.partition("=")
            try:
                weight = float(w)
            except ValueError:
                raise ArgumentError("objective", f"weight of {name!r} is not a number") from None
            if not math.isfinite(weight) or weight < 0:
                raise ArgumentError("objective", f"weight of {name!r} must be >= 0")
            f, s = sense(name.strip())
            feats.append(f)
            weights.append(weight)
            senses.append(s)
        return Objective("weighted", tuple(feats), tuple(weights), tuple(senses))
    f, s = sense(text)
    return Objective("single", (f,), (1.0,), (s,))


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


def _rotating(c: Constraint, problem: Problem) -> bool:
    """A constraint checking a rotation rate (a twist that turns, a path that turns).

    :class:`~.features.WorstCase`'s closed forms have no ``omega x CB`` term;
    :func:`~.features.worst_ratios` takes such a constraint's exact slack.
    """
    return c.rotation_rate(problem) is not None


def pointwise_kinds(problem: Problem) -> list[Constraint]:
    """The constraints ``choose`` checks at each node instead of drawing them in the region.

    Those the conic engine cannot draw (``exact_limit``), except a twist that
    turns the platform where the certified contours draw it
    (:func:`~.certify.contour.supports`): ``leg_stroke`` stays pointwise.
    """
    from .certify.contour import supports

    return [
        c
        for j, c in enumerate(problem.constraints)
        if c.exact_limit(True) is not None
        and not (c.rotation_rate(problem) is not None and supports(problem, j) is None)
    ]


def _drawn_regions(
    problem: Problem,
    pointwise: Sequence[Constraint],
    progress: Callable[[float, str], None] | None = None,
) -> Mapping[int | None, BaseGeometry]:
    """The exact region of the constraints the exact engine draws (the rectangle if none)."""
    drawn = tuple(c for c in problem.constraints if not any(c is d for d in pointwise))
    if drawn:
        return correct_region(dataclasses.replace(problem, constraints=drawn), progress=progress)
    return {key: shapely.box(*problem.plane.bounds) for key in problem.plane_keys}


def _nodes(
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
    lengths (N, legs) (:func:`~.pruned.pruned_lengths`, exact): a leg_stroke's
    verdict ``longest - shortest <= max`` from them, the kind's own closed
    forms without a pass over every move at every node; returned for the
    nodes kept (else ``None``).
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
            if isinstance(c, LegStroke) and leg is None and lengths is not None:
                if span is None:
                    span = lengths(pts[:, 0], pts[:, 1])
                bounds = np.array([c.bound(k) for k in range(problem.robot.legs)])
                ok &= np.all(span[1] - span[0] <= bounds[None], axis=1)
                continue
            for k in range(problem.robot.legs) if leg is None else [leg]:
                ok &= c.feasible(problem, k, pts[:, 0], pts[:, 1])
        if ok.sum() >= 0.8 * n or not ok.any():
            break
        want = int(min(want * 1.3 * n / max(int(ok.sum()), 1), 50 * n))
        pts = design_nodes(region, want)
    if not ok.any():
        raise ProblemError("constraint", _EMPTY)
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


def pareto_front(a: Array, b: Array) -> NDArray[np.intp]:
    """Indices of the nodes no other node beats in both (smaller is better), sorted by a.

    Examples
    --------
    >>> import numpy as np
    >>> pareto_front(np.array([1.0, 2, 3, 2]), np.array([3.0, 1, 2, 3])).tolist()
    [0, 1]
    """
    order = np.lexsort((b, a))
    front = []
    best = math.inf
    for k in order:
        if b[k] < best:
            front.append(k)
            best = b[k]
    return np.array(front, dtype=np.intp)


def _scaled(values: Array, sense: Sense) -> Array:
    v = -values if sense is Sense.MAX else values
    finite = np.isfinite(v)
    if not finite.any():
        return np.zeros_like(v)
    lo, hi = v[finite].min(), v[finite].max()
    out = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    return np.where(finite, out, np.inf)


#: Nodes made exact together while the lazy conditioning looks for the chosen one.
_LAZY_BATCH = 8


def _lazy_objective(objective: Objective) -> bool:
    """Whether lower bounds of the conditioning, made exact on demand, give the objective's
    exact choice: it does not look at the conditioning, or minimises it alone."""
    if "conditioning" not in objective.features:
        return True
    return objective.kind == "single" and objective.senses[0] is Sense.MIN


def _pick(
    objective: Objective, columns: Mapping[str, Array], eligible: NDArray[np.bool_]
) -> tuple[int, NDArray[np.intp] | None]:
    """The objective's node among the eligible ones, and the Pareto front if any."""
    if objective.kind == "pareto":
        a = _scaled(columns[objective.features[0]], objective.senses[0])
        b = _scaled(columns[objective.features[1]], objective.senses[1])
        idx = np.flatnonzero(eligible)
        front = idx[pareto_front(a[idx], b[idx])]
        return int(front[np.argmin(np.hypot(a[front], b[front]))]), front
    score = np.zeros(len(eligible))
    for f, w, s in zip(objective.features, objective.weights, objective.senses, strict=True):
        score = score + w * (
            _scaled(columns[f], s)
            if objective.kind == "weighted"
            else (-columns[f] if s is Sense.MAX else columns[f])
        )
    score = np.where(np.isnan(score) | ~eligible, np.inf, score)
    if not np.isfinite(score).any():
        raise ArgumentError(
            "objective",
            f"{objective.describe()}: infinite at every node above the margin floor (a "
            "singular robot, or fewer than six legs); choose another feature",
        )
    return int(np.argmin(score)), None


def choose(
    problem: Problem,
    nodes: int = 2000,
    objective: Objective | str | None = None,
    settings: ChooseSettings | None = None,
    progress: Callable[[float, str], None] | None = None,
    regions: Mapping[int | None, BaseGeometry] | None = None,
) -> Choice:
    """DEMOCRAT's third step: features at the nodes of a grid over the design region.

    Parameters
    ----------
    problem : Problem
    nodes : int
        About this many nodes (default 2000).
    objective : Objective or str, optional
        See :func:`parse_objective`; default: the smallest worst condition
        number, or, where it is undefined at every regular node (fewer than
        six legs), the largest margin (:attr:`Choice.warnings` and the rule
        say so).  Whatever the objective, it never chooses a node where the
        Jacobian loses rank at a sampled workspace pose or that lies within
        1e-3 of the diagonal of ``R1 = 0`` or ``r1 = 0`` (:mod:`.singular`):
        :class:`NoDesign` if every node does.  And it chooses among the nodes whose
        margin is at least ``settings.margin_floor`` (default 0.25) times
        the largest margin among the nodes (about the region's inradius):
        the design keeps a stated distance from the region's boundary
        (:attr:`Choice.rule` says it in words).  A kind with no exact region
        (``leg_stroke``) is checked at the nodes by its exact pointwise
        verdict; the margin is then also at most the distance to the nearest
        grid node where it fails (within about one grid step).
    settings : ChooseSettings, optional
        Default: the problem's ``[choose]`` table, else the defaults.

    Raises
    ------
    ProblemError
        The region is empty; an :class:`~gough_design.errors.ArgumentError`
        (``field`` ``"objective"``) if the objective names a feature not computed.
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
    if objective is None:
        objective = DEFAULT_OBJECTIVE
    if isinstance(objective, str):
        objective = parse_objective(objective)
    if settings is None:
        settings = problem.choose if isinstance(problem.choose, ChooseSettings) else None
    settings = settings or ChooseSettings()
    say = progress or (lambda share, text: None)
    say(0.0, "region")
    # Kinds with no exact region (leg_stroke) are checked pointwise at the nodes.
    pointwise = pointwise_kinds(problem)
    if regions is None:
        regions = _drawn_regions(
            problem, pointwise, lambda share, text: say(0.08 * share, f"region: {text}")
        )
    regions = dict(regions)
    legs = problem.robot.legs
    if any(g.is_empty for g in regions.values()):
        raise ProblemError("constraint", _EMPTY)
    span: tuple[Array, Array] | None = None
    if list(regions) == [None]:
        lengths_case = WorstCase(LegLength(max=1.0), problem)
        pts, margin, span = _nodes(
            problem,
            regions[None],
            nodes,
            pointwise,
            None,
            lambda x, y: pruned_lengths(lengths_case, x, y),
        )
        R1, r1 = per_leg_columns(problem, pts[:, 0], pts[:, 1])
    else:
        rng = np.random.default_rng(0)
        R1 = np.zeros((nodes, legs))
        r1 = np.zeros((nodes, legs))
        margin = np.full(nodes, np.inf)
        for key, region in regions.items():
            leg = int(key) - 1  # type: ignore[arg-type]
            pts, m, _ = _nodes(problem, region, nodes, pointwise, leg)
            pick = rng.integers(0, len(pts), nodes)
            R1[:, leg], r1[:, leg] = pts[pick, 0], pts[pick, 1]
            margin = np.minimum(margin, m[pick])
    say(0.09, "exact features")
    columns: dict[str, Array] = {"margin": np.asarray(margin, float)}
    shared = list(regions) == [None]
    if shared:
        # Exact, over only the moves that can be each node's worst (proved: .pruned).
        x, y = R1[:, 0], r1[:, 0]
        lo, hi = span if span is not None else pruned_lengths(lengths_case, x, y)
        columns["stroke"] = np.asarray(np.max(hi - lo, axis=1), dtype=float)
        say(0.12, "exact features")
        for k, c in enumerate(problem.constraints, start=1):
            if isinstance(c, LegStroke):
                # The kind's own ratio, (longest - shortest) / max, from the exact lengths.
                bounds = np.array([c.bound(leg) for leg in range(legs)])
                ratio = np.asarray(np.max((hi - lo) / bounds[None], axis=1), dtype=float)
            elif not _rotating(c, problem) and (fast := WorstCase.of(c, problem)) is not None:
                ratio = pruned_ratios(fast, x, y)
            else:
                ratio = worst_ratios(c, problem, R1, r1)
            columns[f"ratio_{k}_{c.kind}"] = ratio
            say(0.12 + 0.03 * k / len(problem.constraints), "exact features")
    else:
        columns["stroke"] = stroke(problem, R1, r1)
        for k, c in enumerate(problem.constraints, start=1):
            columns[f"ratio_{k}_{c.kind}"] = worst_ratios(c, problem, R1, r1)
    columns["base_radius"] = np.abs(R1).max(axis=1)
    columns["platform_radius"] = np.abs(r1).max(axis=1)
    poses = sample_poses(problem, settings)
    lazy: LazyConditioning | None = None
    if (
        legs >= 6
        and not settings.leg_length_error
        and not len(settings.wrenches)
        and _lazy_objective(objective)
        and len(R1) * len(distinct_poses(poses)) > FULL_PAIRS
    ):
        # A long path: the conditioning exact only where the choice depends on it.
        say(0.15, "sampled features: probes")
        lazy = LazyConditioning(problem, R1, r1, settings, poses=poses)
        columns["conditioning"] = lazy.value  # updated in place as nodes become exact
    else:
        sampled = sampled_features(
            problem,
            R1,
            r1,
            settings,
            progress=lambda s: say(0.15 + 0.8 * s, "sampled features"),
            poses=poses,
        )
        for name in ("conditioning", "accuracy", "force"):
            if name in sampled:
                columns[name] = sampled[name]
    for f in objective.features:
        if f not in columns:
            hint = ""
            if f == "accuracy":
                hint = " (give [choose] leg_length_error)"
            elif f == "force":
                hint = " (give [choose] wrenches)"
            raise ArgumentError(
                "objective", f"unknown feature {f!r}{hint}; known: " + ", ".join(columns)
            )
    structural = (
        structurally_singular(problem, R1[:, 0], r1[:, 0])
        if shared
        else np.zeros(len(R1), dtype=bool)
    )
    at_poses = None if legs >= 6 else singular_at_poses(problem, R1, r1, settings)

    def singular_now() -> NDArray[np.bool_]:
        # Never a singular robot: the nodes where J loses rank at a sampled pose
        # (the conditioning already says it for six legs or more) or that lie
        # within the margin of a structural singular set (R1 = 0, r1 = 0).  A
        # lower bound of the conditioning at or above 1 / RANK_RATIO proves it.
        found = ~(columns["conditioning"] < 1.0 / RANK_RATIO) if at_poses is None else at_poses
        return np.asarray(found | structural, dtype=bool)

    if lazy is not None:
        # The margin floor's node (the largest margin among regular nodes) proved regular.
        while True:
            regular = ~singular_now()
            if not regular.any():
                break
            top = int(np.argmax(np.where(regular, columns["margin"], -np.inf)))
            if lazy.exact[top]:
                break
            lazy.exact_at(np.array([top]))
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
        chosen_by = objective
        if default and not np.isfinite(columns["conditioning"][regular]).any():
            why = (
                f"{legs} legs: the Jacobian has fewer rows than columns"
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
        best, front = _pick(chosen_by, columns, eligible)
        if lazy is None:
            break
        # The chosen node exact; and, when the objective is the conditioning, every
        # eligible node whose lower bound could beat it (or tie it at a lower index).
        need = [best] if not lazy.exact[best] else []
        if front is not None:
            # Every node of the front proved regular: then it is the front over the
            # regular nodes alone (a singular node off it is dominated by one on it).
            need += [int(j) for j in front if not lazy.exact[j]]
        if "conditioning" in chosen_by.features and not need:
            v = columns["conditioning"][best]
            low = columns["conditioning"]
            doubt = (
                eligible & ~lazy.exact & ((low < v) | ((low == v) & (np.arange(len(R1)) < best)))
            )
            idx = np.flatnonzero(doubt)
            need = idx[np.argsort(low[idx], kind="stable")[:_LAZY_BATCH]].tolist()
        if not need:
            break
        say(0.15 + 0.8 * float(lazy.exact.mean()), "sampled features: exact where it matters")
        lazy.exact_at(np.array(need, dtype=np.intp))
    objective = chosen_by
    count = int(eligible.sum())
    pose_columns: dict[str, list[dict[str, Any]]] = {}
    if lazy is not None:
        pose_columns["conditioning"] = [poses.names[j] for j in lazy.pose]
    else:
        for name in ("conditioning", "accuracy", "force"):
            if name in sampled:
                pose_columns[name] = [poses.names[j] for j in sampled[name + "_pose"]]
    excluded = (
        f", none of them singular (J losing rank at a workspace pose: {int(singular.sum())} "
        "node(s) excluded)"
        if singular.any()
        else ""
    )
    if settings.margin_floor > 0:
        rule = (
            f"{objective.describe()} over the {count} of {len(R1)} nodes whose margin is at "
            f"least {settings.margin_floor:g} x {largest:.4g} (the largest margin, about the "
            f"region's inradius) = {floor:.4g}{excluded}"
        )
    else:
        rule = (
            f"{objective.describe()} over all {count} regular of {len(R1)} nodes "
            f"(no margin floor){excluded}"
        )
    if warnings:
        rule += " (" + warnings[0] + ")"
    say(0.97, "check")
    answer = check(
        problem,
        float(R1[best, 0]) if shared else R1[best].tolist(),
        float(r1[best, 0]) if shared else r1[best].tolist(),
    )
    box_txt = f", a {settings.box_samples}^3 grid per box" if problem.boxes else ""
    sampling = (
        f"{len(poses.P)} poses: {settings.segment_samples} equally spaced per segment "
        f"(ends included){box_txt}; characteristic length "
        + (
            f"{settings.characteristic_length:g}"
            if settings.characteristic_length is not None
            else "|r1| of the node"
        )
    )
    if lazy is not None:
        sampling += (
            f"; conditioning exact (every pose) at {int(lazy.exact.sum())} of {len(R1)} nodes: "
            "the chosen one, every node whose lower bound could beat or tie it, and the "
            "largest margin's; at the others the worst over "
            f"{len(lazy.probes)} probe poses, a lower bound (column conditioning_exact)"
        )
    say(1.0, "done")
    return Choice(
        problem,
        regions,
        R1,
        r1,
        columns,
        pose_columns,
        objective,
        best,
        front,
        answer,
        sampling,
        rule,
        eligible,
        {"share": settings.margin_floor, "largest_margin": largest, "floor": floor},
        singular,
        warnings,
        None if lazy is None else lazy.exact.copy(),
    )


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


def pose_text(pose: Mapping[str, Any]) -> str:
    """``"segment 2 lambda 0.35"`` or ``"box 1 point (x y z)"``."""
    if "segment" in pose:
        return f"segment {pose['segment']} lambda {pose['lambda']:.6g}"
    x, y, z = pose["point"]
    return f"box {pose['box']} point ({x:.6g} {y:.6g} {z:.6g})"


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
