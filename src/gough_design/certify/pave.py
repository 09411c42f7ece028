"""``pave``: boxes of the design plane proved correct, proved wrong, or undecided.

For each design plane, a box X of designs is

* ``inner`` when every constraint holds at every design of X and every pose
  (its enclosure over X and the workspace lies within the bounds);
* ``outer`` when one pose violates a constraint at every design of X (the
  midpoint test: the enclosure over X at one pose lies beyond the bound);
* ``boundary`` when neither is proved and X is no wider than ``eps``.

How (branch and bound over the design box and the workspace together)
-------------------------------------------------------------------------
Each box X carries the *items* still open for it: a target (a constraint's
function for one leg, piece, velocity and sign, see :mod:`.models`) and a
box of its pose variables.  Each round evaluates every open item over
X x pose box (centered form and gradient, one vectorised batch):

1. an item whose enclosure is within the bound is closed for X and for
   every part of X;
2. an item whose enclosure at the pose box's centre, over all of X (the
   centered form in the design variables only), is beyond the bound proves
   X outer;
3. where a derivative in a pose variable has one sign, the pose box
   collapses onto the face holding the maximum (monotonicity);
4. an item whose width comes more from its pose box than from X
   (``|df/dz| * width`` summed) has its pose box bisected; when no item of X
   needs that, X is bisected and its halves inherit the open items.

X is inner when no item is left open.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array, Key
from ..answers import PavingCollection, PavingFeature
from ..errors import ProblemError
from ..problem import Problem
from ..progress import Progress, part
from ..vocabulary import BoxClass
from .bnb import collapse, contributions
from .contract import BoundaryItems, contract
from .intervals import Interval, down, up
from .models import Model, quiet

if TYPE_CHECKING:
    # Types only: the engine reaches the kinds through the problem's constraint objects,
    # never by importing constraints/ (a kind's paving refinement imports this module).
    from ..constraints.kind import Constraint

__all__ = [
    "BOUNDARY",
    "CLASSES",
    "DESIGN",
    "INNER",
    "OUTER",
    "POSE",
    "Paving",
    "PavingBox",
    "bisect_pose",
    "pave",
    "Step",
    "advance",
    "split_nodes",
]

PavingBox = tuple[tuple[float, float, float, float], str]

#: Box classes, in the order of their codes.
CLASSES = tuple(BoxClass)
#: The codes of the classes (a kind's :meth:`Constraint.refine_paving` gets and returns them).
INNER, BOUNDARY, OUTER = 0, 1, 2

#: Items evaluated in one vectorised batch (bounds the memory).
CHUNK = 16384
#: Open items of boundary boxes contracted together (each grows to at most
#: ``2 ** contract.POSE_SPLITS`` pose pieces: this bounds the contraction's memory).
CONTRACT_BATCH = 4096
#: The columns of an item box (``models.NVAR`` variables) that are pose variables.
POSE = np.arange(2, 8)
#: The columns that are the design ``(R1, r1)``.
DESIGN = np.arange(0, 2)


@dataclass
class PlanePaving:
    """The boxes of one design plane: (n, 4) bounds ``(R1_lo, r1_lo, R1_hi, r1_hi)``, classes."""

    boxes: Array
    classes: NDArray[np.int8]

    def area(self, cls: str) -> float:
        b = self.boxes[self.classes == CLASSES.index(cls)]
        return float(np.sum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])))


@dataclass
class Paving(Mapping[Key, list[PavingBox]]):
    """A paving of every design plane of a problem.

    A mapping: plane key (``None`` for a shared plane, else the leg number
    from 1) -> list of ``((R1_lo, r1_lo, R1_hi, r1_hi), cls)``, ``cls`` in
    ``"inner"``, ``"boundary"``, ``"outer"``; what
    ``figures.region.figure(problem, paving=...)`` draws.
    """

    problem: Problem
    eps: float
    planes: dict[Key, PlanePaving]
    stats: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: Key) -> list[PavingBox]:
        p = self.planes[key]
        return [
            ((float(b[0]), float(b[1]), float(b[2]), float(b[3])), CLASSES[c])
            for b, c in zip(p.boxes, p.classes, strict=True)
        ]

    def __iter__(self) -> Iterator[Key]:
        return iter(self.planes)

    def __len__(self) -> int:
        return len(self.planes)

    def area(self, key: Key, cls: str) -> float:
        """Total area of the boxes of one class in one plane."""
        return self.planes[key].area(cls)

    def to_geojson(self, *, include_outer: bool = False) -> PavingCollection:
        """One GeoJSON ``FeatureCollection``: a ``Polygon`` feature per box.

        Properties: ``class``, ``leg`` (``None`` for a shared plane, else the
        leg number), ``eps``.  Outer boxes are left out unless asked for.

        Examples
        --------
        >>> from gough_design import demo_problem
        >>> paving = pave(demo_problem(), 0.0625)
        >>> fc = paving.to_geojson()
        >>> fc["type"], sorted({f["properties"]["class"] for f in fc["features"]})
        ('FeatureCollection', ['boundary', 'inner'])
        >>> ring = fc["features"][0]["geometry"]["coordinates"][0]
        >>> len(ring), ring[0] == ring[-1]
        (5, True)
        """
        features: list[PavingFeature] = []
        for key, p in self.planes.items():
            for b, c in zip(p.boxes, p.classes, strict=True):
                if c == OUTER and not include_outer:
                    continue
                x0, y0, x1, y1 = (float(v) for v in b)
                ring = [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]  # counter-clockwise
                features.append(
                    {
                        "type": "Feature",
                        "geometry": {"type": "Polygon", "coordinates": [ring]},
                        "properties": {"class": CLASSES[c], "leg": key, "eps": self.eps},
                    }
                )
        return {
            "type": "FeatureCollection",
            "features": features,
            "properties": {
                "title": self.problem.title,
                "eps": self.eps,
                "R1": list(self.problem.plane.R1),
                "r1": list(self.problem.plane.r1),
            },
        }


def pave(
    problem: Problem, eps: float, progress: Progress | None = None, *, contracted: bool = True
) -> Paving:
    """Pave every design plane: inner, boundary and outer boxes.

    Parameters
    ----------
    problem : Problem
        Any problem (Gough or sliding, orientation ranges, twists).
    eps : float
        Boundary boxes are at most this wide (plane units, larger side).
    progress : callable, optional
        Called now and then with the share of the plane's area decided so
        far (0 to 1, over all planes) and a short text.
    contracted : bool, default True
        Contract the boundary boxes (:mod:`.contract`): cut off their slabs
        proved inner or outer.  ``False``: every undecided box of width
        ``eps`` stays whole (what the benches compare against).

    Returns
    -------
    Paving

    Raises
    ------
    ProblemError
        ``eps`` is not a positive number.

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> paving = pave(demo_problem(), 0.125)
    >>> list(paving)
    [None]
    >>> inner = paving.area(None, "inner")
    >>> boundary = paving.area(None, "boundary")
    >>> inner <= 0.634 <= inner + boundary   # the exact region's area is 0.634
    True

    A problem no design solves has no inner box:

    >>> import dataclasses
    >>> from gough_design import LegLength
    >>> p = dataclasses.replace(demo_problem(), constraints=(LegLength(max=0.01),))
    >>> pave(p, 0.5).area(None, "inner")
    0.0
    """
    if not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0):
        raise ProblemError("eps", f"must be a positive number, got {eps!r}")
    keys = problem.plane_keys
    planes: dict[Key, PlanePaving] = {}
    stats: dict[str, Any] = {"evaluations": 0, "rounds": 0, "peak_items": 0}
    for n, key in enumerate(keys):
        report = part(progress or (lambda share, text: None), n, len(keys))
        with quiet():
            planes[key] = _pave_plane(problem, key, float(eps), report, stats, contracted)
    if progress is not None:
        progress(1.0, "done")
    return Paving(problem, float(eps), planes, stats)


def _pave_plane(
    problem: Problem,
    key: Key,
    eps: float,
    report: Callable[[float, str], None],
    stats: dict[str, Any],
    contracting: bool = True,
) -> PlanePaving:
    # Kinds whose test is not f <= threshold at every pose refine the paving after
    # the main pass (Constraint.refine_paving); each refinement is a share of the progress.
    refining: list[Constraint] = [c for c in problem.constraints if c.refines_paving]
    parts = 1 + len(refining)
    whole = report
    report = part(whole, 0, parts)

    model = Model(problem, problem.legs_of(key), for_pave=True)
    T = model.targets
    total_area = problem.plane.area
    done_boxes: list[Array] = []
    done_classes: list[NDArray[np.int8]] = []
    decided = 0.0
    cap = max(64, 4 * len(T))
    edge: list[BoundaryItems] = []

    nodes = np.array([problem.plane.bounds], float)
    item_node = np.zeros(len(T), np.int64)
    tg = np.arange(len(T), dtype=np.int64)
    lo, hi = T.box_lo.copy(), T.box_hi.copy()

    def flush() -> None:
        # Contract the boundary boxes kept so far (batches bound the contraction's memory).
        if edge:
            found = BoundaryItems.concatenate(edge)
            edge.clear()
            b, c = contract(
                model,
                found,
                lambda t, a, z: _evaluate(model, t, a, z),
                POSE,
                (INNER, BOUNDARY, OUTER),
                stats,
            )
            done_boxes.append(b)
            done_classes.append(c)

    def finish(boxes: Array, cls: int) -> None:
        nonlocal decided
        if len(boxes):
            done_boxes.append(boxes)
            done_classes.append(np.full(len(boxes), cls, np.int8))
            decided += float(np.sum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])))

    while len(nodes):
        stats["rounds"] += 1
        stats["peak_items"] = max(stats["peak_items"], len(tg))
        lo[:, 0], hi[:, 0] = nodes[item_node, 0], nodes[item_node, 2]
        lo[:, 1], hi[:, 1] = nodes[item_node, 1], nodes[item_node, 3]
        ev_hi, out_lo, glo, ghi, mid, mid_lo, mid_hi = _evaluate(model, tg, lo, hi)
        stats["evaluations"] += len(tg)
        strict = T.strict[tg]
        thr_lo = T.thr_lo[tg]
        satisfied = np.where(strict, ev_hi < thr_lo, ev_hi <= thr_lo)
        violated = out_lo > T.thr_hi[tg]
        n_nodes = len(nodes)
        outer = np.bincount(item_node[violated], minlength=n_nodes) > 0
        open_ = ~satisfied & ~outer[item_node]
        count = np.bincount(item_node[open_], minlength=n_nodes)
        inner = (count == 0) & ~outer
        finish(nodes[outer], OUTER)
        finish(nodes[inner], INNER)

        # What is left: open items of undecided boxes.
        tg, lo, hi = tg[open_], lo[open_], hi[open_]
        item_node, glo, ghi, mid = item_node[open_], glo[open_], ghi[open_], mid[open_]
        mid_lo, mid_hi = mid_lo[open_], mid_hi[open_]
        before = (lo.copy(), hi.copy()) if contracting else (lo, hi)
        collapse(lo, hi, glo, ghi, POSE)
        cw = contributions(lo, hi, glo, ghi, POSE)
        cx = np.maximum(contributions(lo, hi, glo, ghi, DESIGN), 0.0).sum(axis=1)
        pose_split = (cw.max(axis=1) > cx) & (count[item_node] < cap)
        wants_pose = np.bincount(item_node[pose_split], minlength=n_nodes) > 0
        widths = np.maximum(nodes[:, 2] - nodes[:, 0], nodes[:, 3] - nodes[:, 1])
        undecided = ~outer & ~inner
        small = widths <= eps
        boundary = undecided & ~wants_pose & small
        split_node = undecided & ~wants_pose & ~small
        if contracting:
            # Kept with their open items (as evaluated, before the collapse) for the contraction.
            at = boundary[item_node]
            number = np.cumsum(boundary) - 1
            edge.append(
                BoundaryItems(
                    nodes[boundary],
                    tg[at],
                    number[item_node[at]],
                    before[0][at],
                    before[1][at],
                    glo[at],
                    ghi[at],
                    mid[at],
                    mid_lo[at],
                    mid_hi[at],
                )
            )
        else:
            finish(nodes[boundary], BOUNDARY)

        step = advance(
            nodes, tg, lo, hi, glo, ghi, cw, item_node, pose_split, wants_pose, split_node
        )
        nodes, tg, lo, hi, item_node = step.nodes, step.tg, step.lo, step.hi, step.node
        report(decided / total_area, f"{len(nodes)} boxes open, {len(tg)} items")
        if contracting and sum(len(e.tg) for e in edge) >= CONTRACT_BATCH:
            flush()
    if contracting:
        flush()
    boxes = np.concatenate(done_boxes) if done_boxes else np.zeros((0, 4))
    classes = np.concatenate(done_classes) if done_classes else np.zeros(0, np.int8)
    for k, c in enumerate(refining, start=1):
        boxes, classes = c.refine_paving(
            problem, key, boxes, classes, eps, part(whole, k, parts), stats
        )
    return PlanePaving(boxes, classes)


def _evaluate(
    model: Model, tg: NDArray[np.int64], lo: Array, hi: Array
) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
    """Upper enclosure over the box, lower enclosure at the pose centre over X, gradients,
    centre, value at the centre."""
    n = len(tg)
    ev_hi = np.empty(n)
    out_lo = np.empty(n)
    mid_lo = np.empty(n)
    mid_hi = np.empty(n)
    glo = np.empty((n, 8))
    ghi = np.empty((n, 8))
    mid = np.empty((n, 8))
    for s in range(0, n, CHUNK):
        e = slice(s, min(n, s + CHUNK))
        ev = model.evaluate(tg[e], lo[e], hi[e])
        ev_hi[e] = ev.hi
        glo[e], ghi[e], mid[e] = ev.grad_lo, ev.grad_hi, ev.mid
        mid_lo[e], mid_hi[e] = ev.mid_lo, ev.mid_hi
        # f(X, pose centre) in f(centre) + grad_X f . (X - centre): the gradient
        # over X x pose box holds the one over X x {pose centre}.
        acc = Interval(ev.mid_lo, ev.mid_hi)
        for j in (0, 1):
            dev = Interval(down(lo[e, j] - ev.mid[:, j]), up(hi[e, j] - ev.mid[:, j]))
            acc = acc + Interval(ev.grad_lo[:, j], ev.grad_hi[:, j]) * dev
        out_lo[e] = np.where(np.isnan(acc.lo), -np.inf, acc.lo)
    return ev_hi, out_lo, glo, ghi, mid, mid_lo, mid_hi


def bisect_pose(
    tg: NDArray[np.int64],
    lo: Array,
    hi: Array,
    glo: Array,
    ghi: Array,
    cw: Array,
    node: NDArray[np.int64],
) -> tuple[NDArray[np.int64], Array, Array, NDArray[np.int64]]:
    """Bisect each item's pose box across its widest pose variable.

    Parameters
    ----------
    tg, node : (n,) int arrays
        Each item's target and design box.
    lo, hi : (n, NVAR) arrays
        The items' boxes.
    glo, ghi : (n, NVAR) arrays
        Their gradient enclosures (unused: the cut is chosen by ``cw``).
    cw : (n, len(POSE)) array
        Each pose variable's contribution to the width (``bnb.contributions``).

    Returns
    -------
    tg, lo, hi, node
        The ``2 n`` halves: every item's lower half, then every upper half.
    """
    j = POSE[np.argmax(cw, axis=1)]
    r = np.arange(len(tg))
    cut = 0.5 * (lo[r, j] + hi[r, j])
    lo2, hi1 = lo.copy(), hi.copy()
    hi1[r, j] = cut
    lo2[r, j] = cut
    return (
        np.concatenate([tg, tg]),
        np.concatenate([lo, lo2]),
        np.concatenate([hi1, hi]),
        np.concatenate([node, node]),
    )


@dataclass(frozen=True)
class Step:
    """The design boxes and items of the next round (see :func:`advance`)."""

    nodes: Array
    tg: NDArray[np.int64]
    lo: Array
    hi: Array
    node: NDArray[np.int64]
    #: The old boxes kept whole (first in ``nodes``), and those split (two halves each, after).
    staying: NDArray[np.intp]
    split: NDArray[np.intp]


def advance(
    nodes: Array,
    tg: NDArray[np.int64],
    lo: Array,
    hi: Array,
    glo: Array,
    ghi: Array,
    cw: Array,
    node: NDArray[np.int64],
    pose_split: NDArray[np.bool_],
    wants_pose: NDArray[np.bool_],
    split_node: NDArray[np.bool_],
) -> Step:
    """One round's bisections: pose boxes inside the design boxes that stay, or design boxes.

    A design box that ``wants_pose`` stays whole: its items marked
    ``pose_split`` are bisected across their widest pose variable
    (:func:`bisect_pose`), its other items kept.  A box marked ``split_node``
    is halved (:func:`split_nodes`) and each of its items goes to both
    halves.  Every other box (decided, or left as a boundary box) drops out
    with its items.  Boxes are renumbered: the staying ones first, in order,
    then the halves.
    """
    stay = wants_pose[node]
    ps = pose_split & stay
    new_tg, new_lo, new_hi, new_node = bisect_pose(
        tg[ps], lo[ps], hi[ps], glo[ps], ghi[ps], cw[ps], node[ps]
    )
    same = stay & ~ps
    moving = split_node[node]
    halves, child_of = split_nodes(nodes, split_node)
    a, b = child_of[:, node[moving]]
    staying = np.flatnonzero(wants_pose)
    renumber = np.full(len(nodes), -1, np.int64)
    renumber[staying] = np.arange(len(staying))
    offset = len(staying)
    return Step(
        np.concatenate([nodes[staying], halves]),
        np.concatenate([tg[same], new_tg, tg[moving], tg[moving]]),
        np.concatenate([lo[same], new_lo, lo[moving], lo[moving]]),
        np.concatenate([hi[same], new_hi, hi[moving], hi[moving]]),
        np.concatenate([renumber[node[same]], renumber[new_node], a + offset, b + offset]),
        staying,
        np.flatnonzero(split_node),
    )


def split_nodes(nodes: Array, which: NDArray[np.bool_]) -> tuple[Array, NDArray[np.int64]]:
    """Halve the chosen boxes across their longer side; child numbers per old box."""
    idx = np.flatnonzero(which)
    b = nodes[idx]
    wide_x = (b[:, 2] - b[:, 0]) >= (b[:, 3] - b[:, 1])
    mx = 0.5 * (b[:, 0] + b[:, 2])
    my = 0.5 * (b[:, 1] + b[:, 3])
    first = b.copy()
    second = b.copy()
    first[wide_x, 2] = mx[wide_x]
    second[wide_x, 0] = mx[wide_x]
    first[~wide_x, 3] = my[~wide_x]
    second[~wide_x, 1] = my[~wide_x]
    halves = np.empty((2 * len(idx), 4))
    halves[0::2] = first
    halves[1::2] = second
    child = np.full((2, len(nodes)), -1, np.int64)
    child[0, idx] = 2 * np.arange(len(idx))
    child[1, idx] = 2 * np.arange(len(idx)) + 1
    return halves, child
