"""The correct region of ``conditioning``: a certified subdivision of the design plane.

The region is ``{d : h(d) <= 0}`` with ``h = log W(d) - log max``, ``W(d)``
the largest condition number of ``J`` over the workspace at the shared design
``d = (R1, r1)`` (docs/derivation.md, "The conditioning's region").  Per design
box ``D`` the subdivision keeps *items*: a piece and a cell ``B`` of its pose
parameter (``lambda`` on a segment, the position in a box), standing for
``f(d, p) = log cond_2(J(d, p))``, ``p`` in ``B``.  Each item gets, from one SVD
at its centre (:func:`~.conditioning_bnb.item_bounds`):

* ``hi >= sup_{D x B} f``: the smaller of the Lipschitz enclosure over the
  whole box ``D x B`` (as :func:`~.conditioning_bnb.enclose`, with the design's
  half widths; or sharper, the first-order form's bound at the box's vertices,
  :func:`~.conditioning_bnb._vertex_upper`) and the *mean-value form*
  ``log U(c, B) + sum_k |g_k| r_k``
  (``U(c, B)`` the enclosure over ``B`` at ``D``'s centre ``c``, ``[g]`` the
  design gradient's enclosure over ``D x B`` from the singular values, ``r``
  the half widths of ``D``): the mean value theorem in ``d`` at each fixed pose;
* ``lo <= f(d, p_B)`` at the centre ``p_B`` of ``B``, for every ``d`` of ``D``:
  the larger of the enclosure's lower end over ``D x {p_B}`` (``sigma_n``
  bounded by ``|J(d) v_n|``) and ``log cond(c, p_B) - sum_k |g_k| r_k`` (the
  value at the centre, enclosed);
* ``[g]`` itself.

Per box: ``G = max lo`` (at every design of ``D``, one pose reaches it);
``G > log max`` proves ``D`` outer.  Items with ``hi < G`` (never the argmax)
or ``hi < log max`` (wherever they are the argmax, ``h < 0``) are dropped, and
so are those proved below the box's reference item at every design by the
difference of their gradients (:func:`_dominance_bound`); no item left proves
``D`` inner.  A child box first evaluates its parent's most promising item
(:func:`_look_ahead`): a box it proves outer, and the items whose parent's ``hi``
is below its ``G``, are not evaluated.  Where the hull ``H`` of the kept items'
``[g]`` excludes 0 in one coordinate, ``h`` is strictly monotone along it on
``D`` and the boundary is a graph (docs/derivation.md section 12): drawn by
:mod:`.contour`'s sample lines, the roots of the pointwise slack on the box's
kept items (the working set: where ``h >= 0`` its argmax item is kept, so the
slack over the kept items has the sign of ``h``), with
:func:`~.conditioning_bnb.worst_of_items` to a relative width of :data:`REL`.
Where a gradient enclosure is infinite (the extreme singular values not
separated from the others by more than the box's perturbation, or ``J`` not
bounded away from rank loss) the box is not a graph box: it is cut, down to
a side of half the tolerance, and then judged at its centre.

On the lines, each design's branch and bound over its box's pose cells starts
with one SVD without vectors per cell (a value reached) and drops the cells
whose upper end over the whole graph box, kept from its pruning, is below it.
The work is capped at :data:`MAX_WORK` evaluations of item boxes (one line
past it: the time is bounded); ``progress`` reports the subdivision by the area
decided, then the lines.  Measured on the demo (``max = 50``, ``length = 0.5``,
``bench/ab.py`` against b3b70ac, ABBA at load 1.5-1.9): 48 s at a tolerance of
2e-3 (0.20 M items, 971 graph boxes, 0.14 M cells on the lines), 81 s before
dominance and the look-ahead, 161 s before each gap got its own bound
(docs/derivation.md, 2b'); 0.18 M items since a node whose cells are halved keeps
its other items' bounds (:func:`_evaluate`).  In a mixed problem the contour engine
passes the region of the other constraints as ``mask``: the boxes farther than the
tolerance from it are left out, and ``region`` of the demo (its leg velocity and
this kind) takes 11 s (``bench_coupled_kinds.py --region-mixed``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .._types import Array, Ints
from ..errors import UnsupportedError
from ..problem import Problem
from ..progress import Progress
from .conditioning_bnb import (
    LOST,
    ItemBounds,
    _cut,
    _start,
    enclose,
    item_bounds,
    worst_condition,
    worst_of_items,
)
from .contour import (
    ContourStats,
    _as_polygons,
    _Graph,
    _graph_axes,
    _graph_polygons,
    _without_thin,
    quarters,
)
from .coupled import _Frame, frame

__all__ = ["REL", "conditioning_region"]


#: Relative width of the pointwise worst condition number on the sample lines.
REL = 1e-10
#: The sample lines' roots' accuracy, as a share of the tolerance, and as much again for
#: the slack's own width (``rel = ROOT_SHARE tol rate``): with the chords' 0.5, the
#: boundary drawn is within 0.9 tolerance of the true one (docs/derivation.md).
ROOT_SHARE = 0.2
#: Largest relative width of the pointwise worst condition number on a graph box's lines.
MAX_REL = 1e-2
#: The graph boxes' lines use :func:`_line_worst` (the pose's mean-value form).
MEAN_VALUE_LINES = True
#: Rounds of halving a graph box's pose cells (and dropping those proved never the
#: argmax over the box) before its lines.
GRAPH_PRUNE = 1
#: The sample lines' coarse step (:func:`~.contour._predicted_roots`: the lines between
#: every ``PREDICT``-th first tried at their neighbours' interpolation); 0: none.
PREDICT = 8
#: Sample lines across one graph box at most (more: the box is cut; its children's
#: slopes are narrower, so their lines fewer in all: 24, the other kinds', took twice
#: the lines on the demo and 1.8 times the time on ``R1 = [0.15, 0.3], r1 = [1.2, 1.8]``).
MAX_LINES = 8
#: Pose cells a graph box keeps at most (more: the box is cut, its lines would cost more).
GRAPH_ITEMS = 32
#: The graph boxes' monotone segment cells become their upper ends (thin cells).
MONOTONE_CELLS = True
#: Drop the items proved below another of their node (:func:`_dominated`).
DOMINANCE = True
#: Evaluate each node's most promising item first (:func:`_look_ahead`).
LOOK_AHEAD = True
#: A node whose pose cells are halved keeps the bounds of its items not halved
#: (:func:`_evaluate`).
KEEP_KNOWN = True
#: The lines' cells take :func:`~.conditioning_bnb.item_bounds`' vertex bound too.
LINE_VERTEX = False
#: Pose cells of one call of :func:`_line_worst` at most (past it: unconverged).
MAX_LINE_ITEMS = 400_000
#: Items (node, piece, pose cell) one batch holds at most (the memory bound).
ITEM_LIMIT = 1 << 15
#: Designs on sample lines per call of the pointwise branch and bound, at most.
LINE_CHUNK = 512
#: Small boxes judged over their own kept items (else over the whole workspace).
SMALL_WORKING_SET = True
#: Depth of the quadtree at most (each level halves the boxes).
MAX_DEPTH = 60
#: Parts a segment starts cut into at the root box (a box of positions: 2 x 2 x 2).
FIRST = 8
#: A pose cell is halved while its pose half width is above this share of the design
#: box's (and its pose share of the enclosure's gap is the larger).
POSE_FLOOR = 1e-2
#: Where the gradient is not enclosed, a pose cell is halved while its half width
#: (length units) is above this share of the design box's half widths summed.
POSE_SHARE = 1.0
#: Relative widening of the logarithms computed in floats.
_WIDEN = 1e-12
#: Evaluations of item boxes (the subdivision's items and the lines' pose cells) one
#: region takes at most; past it, one line refuses (the demo's at 2e-3 takes about 0.3
#: million, 40 s of CPU): the time is bounded.
MAX_WORK = 6_000_000
#: The progress line's share of the subdivision (the rest: the sample lines).
SUBDIVISION_SHARE = 0.45
#: Graph boxes drawn per batch (a progress line between batches).
GRAPH_BATCH = 256


def _too_much(work: int) -> UnsupportedError:
    return UnsupportedError(
        f"conditioning: the region stopped at {work:,} evaluations of pose cells "
        f"(at most {MAX_WORK:,}; the demo's at 2e-3 takes about 0.3 million, 40 s of CPU): "
        "draw it on a smaller design rectangle ([plane] R1, r1) or a workspace of fewer "
        "pieces, or use `gough-design check`, `verify` or `pave`"
    )


def _work(work: int) -> str:
    """The work so far against its cap, for the progress line (the cap refuses)."""
    return f"{work / 1e6:.2f} M of at most {MAX_WORK / 1e6:g} M evaluations"


def _area(b: Array) -> float:
    return float(np.sum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])))


@dataclass
class _Items:
    node: Ints
    piece: Ints
    lo: Array  #: (n, 3) pose cell
    hi: Array
    #: (n, 2): each item's ``hi`` and ``lo`` at its parent (the look-ahead), or None
    prior: Array | None = None
    #: (n, 10): each item's :func:`_bounds` where already evaluated on its own node and
    #: cell (:func:`_pack`; NaN rows: not yet), or None
    known: Array | None = None

    def take(self, sel: Any) -> _Items:
        prior = None if self.prior is None else self.prior[sel]
        known = None if self.known is None else self.known[sel]
        return _Items(self.node[sel], self.piece[sel], self.lo[sel], self.hi[sel], prior, known)

    def __len__(self) -> int:
        return len(self.node)


@dataclass
class _Found:
    inner: list[Array] = field(default_factory=list)
    small: list[Array] = field(default_factory=list)
    #: per batch of small boxes: each box's kept items (counts, then the items)
    small_items: list[tuple[Ints, _Items]] = field(default_factory=list)
    graph: list[tuple[Array, Ints, NDArray[np.bool_], Ints, Array, Array]] = field(
        default_factory=list
    )
    #: per batch of graph boxes: each box's kept items (counts, then the items)
    items: list[tuple[Ints, _Items]] = field(default_factory=list)
    #: per batch of graph boxes: each kept item's upper end of ``log cond`` over ``D x B``
    caps: list[Array] = field(default_factory=list)


def _log(x: Array) -> Array:
    with np.errstate(divide="ignore", invalid="ignore"):
        out: Array = np.where(x > 0, np.log(np.where(x > 0, x, 1.0)), -np.inf)
    return np.where(np.isnan(x), np.nan, out)


def _pose_radius(fr: _Frame, it: _Items) -> Array:
    """Each item's pose cell half width in length units (as :func:`enclose`'s ``rho_P``)."""
    th = 0.5 * (it.hi - it.lo)
    seg_len = np.linalg.norm(fr.end[it.piece] - fr.start[it.piece], axis=1)
    out: Array = np.where(fr.is_box[it.piece], np.sqrt(np.sum(th * th, axis=1)), th[:, 0] * seg_len)
    return out


def _bounds(
    fr: _Frame, nodes: Array, it: _Items, length: float, sharpen_above: float = 0.0
) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """Per item: ``hi``, ``lo`` (module), the gradient enclosure ``glo``, ``ghi`` (n, 2)
    of ``log cond``, the pose's and the design's shares of the gap, and the upper end
    of ``log cond`` over ``{c} x B`` and its lower end at ``(c, p_B)``."""
    box = nodes[it.node]
    dc = 0.5 * (box[:, :2] + box[:, 2:])
    dr = 0.5 * (box[:, 2:] - box[:, :2])
    b = item_bounds(fr, it.piece, dc, dr, it.lo, it.hi, length, sharpen_above=sharpen_above)
    return _of_bounds(b, dr)


def _pack(bounds: tuple[Array, ...]) -> Array:
    """:func:`_bounds`' eight results as the columns of one (n, 10) array."""
    hi, lo, glo, ghi, pose_gap, design_gap, u_thin, l_centre = bounds
    return np.column_stack([hi, lo, glo, ghi, pose_gap, design_gap, u_thin, l_centre])


def _unpack(known: Array) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """:func:`_pack`'s inverse."""
    k = known
    return k[:, 0], k[:, 1], k[:, 2:4], k[:, 4:6], k[:, 6], k[:, 7], k[:, 8], k[:, 9]


def _evaluate(
    fr: _Frame, nodes: Array, it: _Items, length: float, bound: float, stats: ContourStats
) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """:func:`_bounds` of the items ``it``, taken from ``it.known`` where it holds them
    (a node whose pose cells were halved keeps its box: its items not halved have the
    same bounds as before), the others evaluated and counted in ``stats``."""
    if not KEEP_KNOWN or it.known is None:
        stats.evaluations += len(it)
        return _bounds(fr, nodes, it, length, bound)
    new = np.isnan(it.known[:, 0])
    out = it.known.copy()
    if new.any():
        out[new] = _pack(_bounds(fr, nodes, it.take(new), length, bound))
        stats.evaluations += int(new.sum())
    return _unpack(out)


def _of_bounds(
    b: ItemBounds, dr: Array
) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """:func:`_bounds` from the items' :class:`~.conditioning_bnb.ItemBounds` ``b`` and
    their design boxes' half widths ``dr``."""
    glo, ghi = b.glo, b.ghi
    with np.errstate(invalid="ignore", over="ignore"):
        gabs = np.maximum(np.abs(glo), np.abs(ghi))
        spread = np.sum(gabs * dr, axis=1) * (1 + _WIDEN)
        spread = np.where(np.isfinite(spread), spread, np.inf)
        u_whole = _log(b.upper)
        u_thin = _log(b.upper_thin)
        centre = np.where(b.centre > LOST, np.inf, b.centre_lower)
        l_centre = _log(centre)
        mean_hi = np.where(np.isfinite(spread), u_thin + spread, np.inf)
        hi = np.minimum(u_whole, mean_hi)
        hi = np.where(np.isnan(hi), np.inf, hi)
        hi = hi + _WIDEN * (1.0 + np.abs(np.where(np.isfinite(hi), hi, 0.0)))
        mean_lo = np.where(np.isfinite(spread), l_centre - spread, -np.inf)
        lo = np.maximum(_log(b.lower_pose), np.where(np.isnan(mean_lo), -np.inf, mean_lo))
        lo = lo - _WIDEN * (1.0 + np.abs(np.where(np.isfinite(lo), lo, 0.0)))
        pose_gap = u_thin - l_centre
        pose_gap = np.where(np.isnan(pose_gap), np.inf, pose_gap)
    return hi, lo, glo, ghi, pose_gap, 2 * spread, u_thin, l_centre


def _dominance_bound(
    node: Ints, N: int, u_thin: Array, l_centre: Array, glo: Array, ghi: Array, dr: Array
) -> tuple[Array, Ints]:
    """Per item ``a``: an upper end of ``f(d, p) - f(d, p_b)`` over ``d`` in its node's
    box ``D`` and ``p`` in its cell ``B_a``, and the reference ``b`` (its row; -1 and
    an infinite bound where there is none): docs/derivation.md, "The conditioning's
    region", dominance.

    Per node the reference is the item of largest ``l_centre`` (a lower end of
    ``f(c, p_b)``) with a finite gradient enclosure.  By the mean value theorem in
    the design at each fixed pose, ``f(d, p) - f(d, p_b) <= u_thin_a - l_centre_b +
    sum_k max |[g_a]_k - [g_b]_k| r_k`` (``[g_a]`` over ``D x B_a``, ``[g_b]`` over
    ``D x B_b``, which holds ``D x {p_b}``).  The difference of the gradients cancels
    what they share (on the ``r1 ~ 0.04`` curve ``cond ~ 1 / r1`` at every pose),
    where the separate spreads add."""
    bound = np.full(len(node), np.inf)
    ref = np.full(len(node), -1, np.int64)
    finite = np.all(np.isfinite(glo), axis=1) & np.all(np.isfinite(ghi), axis=1)
    finite &= np.isfinite(l_centre) & np.isfinite(u_thin)
    if not finite.any():
        return bound, ref
    cand = np.flatnonzero(finite)
    best = np.full(N, -np.inf)
    np.maximum.at(best, node[cand], l_centre[cand])
    is_best = cand[l_centre[cand] == best[node[cand]]]
    of_node = np.full(N, -1, np.int64)
    of_node[node[is_best]] = is_best  # one of the ties: any does
    b = of_node[node[cand]]
    a, b = cand[b >= 0], b[b >= 0]
    with np.errstate(invalid="ignore", over="ignore"):
        diff = np.maximum(np.abs(ghi[a] - glo[b]), np.abs(glo[a] - ghi[b]))
        up = u_thin[a] - l_centre[b] + np.sum(diff * dr[a], axis=1) * (1 + _WIDEN)
        up = up + _WIDEN * (1.0 + np.abs(u_thin[a]) + np.abs(l_centre[b]))
    bound[a] = np.where(np.isnan(up), np.inf, up)
    ref[a] = b
    return bound, ref


def _dominated(
    node: Ints, N: int, u_thin: Array, l_centre: Array, glo: Array, ghi: Array, dr: Array
) -> NDArray[np.bool_]:
    """The items proved strictly below their node's reference at every design of its
    box (:func:`_dominance_bound` negative): never the argmax."""
    bound, ref = _dominance_bound(node, N, u_thin, l_centre, glo, ghi, dr)
    out: NDArray[np.bool_] = (bound < 0) & (ref != np.arange(len(node)))
    return out


def _subdivide(
    fr: _Frame,
    log_max: float,
    bounds: tuple[float, float, float, float],
    tol: float,
    length: float,
    stats: ContourStats,
    progress: Progress | None = None,
    near: BaseGeometry | None = None,
) -> _Found:
    """The quadtree over ``bounds`` (the module); with ``near`` (prepared), the boxes
    that miss it are left out undecided."""
    found = _Found()

    def area(b: Array) -> float:
        # The area of boxes (N, 4) drawn: inside ``near`` where there is one.
        if near is None or not len(b):
            return _area(b)
        boxes = shapely.box(*b.T)
        inside = shapely.contains(near, boxes)
        cut = shapely.area(shapely.intersection(near, boxes[~inside]))
        return _area(b[inside]) + float(np.sum(cut))

    total = max((bounds[2] - bounds[0]) * (bounds[3] - bounds[1]), 1e-300)
    if near is not None:
        # The progress is the share decided of the area drawn: the mask's part (a box
        # left out counts its part inside it, none in all).
        total = max(shapely.intersection(near, shapely.box(*bounds)).area, 1e-300)
    decided = 0.0
    # An item whose upper end is below max is dropped whatever its sharper bound.
    bound = float(np.exp(log_max))
    small_side = 0.5 * tol
    chord = 0.5 * tol
    piece, lo, hi = _start(fr, FIRST)
    root = np.array([bounds], float)
    stack: list[tuple[Array, _Items, int]] = [
        (root, _Items(np.zeros(len(piece), np.int64), piece, lo, hi), 0)
    ]
    while stack:
        nodes, it, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise UnsupportedError(
                "conditioning: the region's subdivision went deeper than "
                f"{MAX_DEPTH} levels (a tolerance too fine for this problem?)"
            )
        if near is not None:
            hit = shapely.intersects(near, shapely.box(*nodes.T))
            if not hit.all():
                # Boxes left out miss the mask's neighbourhood: none of the area drawn.
                stats.extra["masked"] = stats.extra.get("masked", 0) + int((~hit).sum())
                if not hit.any():
                    continue
                nodes, it = nodes[hit], _only(it, hit)
        stats.rounds += 1
        N = len(nodes)
        if stats.evaluations + len(it) > MAX_WORK:
            raise _too_much(stats.evaluations + len(it))
        it, (up, low, glo, ghi, pose_gap, design_gap, u_thin, l_centre) = _look_ahead(
            fr, nodes, it, length, bound, log_max, stats
        )
        it.known = _pack((up, low, glo, ghi, pose_gap, design_gap, u_thin, l_centre))
        G = np.full(N, -np.inf)
        np.maximum.at(G, it.node, low)
        outer = G > log_max
        keep = ~outer[it.node] & (up >= log_max) & (up >= G[it.node])
        if DOMINANCE and keep.any():
            kk = np.flatnonzero(keep)
            half = 0.5 * (nodes[it.node[kk], 2:] - nodes[it.node[kk], :2])
            below = _dominated(it.node[kk], N, u_thin[kk], l_centre[kk], glo[kk], ghi[kk], half)
            keep[kk[below]] = False
        it, up, glo, ghi = it.take(keep), up[keep], glo[keep], ghi[keep]
        pose_gap, design_gap = pose_gap[keep], design_gap[keep]
        it.prior = np.column_stack([up, low[keep]])
        count = np.bincount(it.node, minlength=N)
        inner = (count == 0) & ~outer
        stats.outer += int(outer.sum())
        stats.inner += int(inner.sum())
        if inner.any():
            found.inner.append(nodes[inner])
        open_ = ~inner & ~outer
        decided += area(nodes[~open_])
        if not open_.any():
            continue
        # The hull of h's gradient over each node's kept items.
        hlo = np.full((N, 2), np.inf)
        hhi = np.full((N, 2), -np.inf)
        for k in (0, 1):
            np.minimum.at(hlo[:, k], it.node, glo[:, k])
            np.maximum.at(hhi[:, k], it.node, ghi[:, k])
        finite = np.all(np.isfinite(hlo), 1) & np.all(np.isfinite(hhi), 1)
        # A graph box keeps at most GRAPH_ITEMS pose cells (its lines' work: else cut).
        few = count <= GRAPH_ITEMS
        graph, axis, inc, lines, slope, rate = _graph_axes(
            hlo, hhi, nodes, open_ & finite & few, chord, MAX_LINES
        )
        if graph.any():
            if GRAPH_PRUNE:
                cnt, own = _own_items(it, graph)
                own, cap = _prune_graph_items(fr, nodes[graph], own, log_max, length, GRAPH_PRUNE)
                # A graph box left with no item has h < 0 at every design: inner (its
                # argmax item, which reaches G, was dropped below max).
                g_idx = np.flatnonzero(graph)
                empty = np.bincount(own.node, minlength=len(g_idx)) == 0
                if empty.any():
                    found.inner.append(nodes[g_idx[empty]])
                    stats.inner += int(empty.sum())
                    renumber = np.cumsum(~empty) - 1
                    own.node = renumber[own.node]
                    graph = graph.copy()
                    graph[g_idx[empty]] = False
                order = np.argsort(own.node, kind="stable")
                own, cap = own.take(order), cap[order]
                cnt = np.bincount(own.node, minlength=int(graph.sum()))
            else:
                cnt, own = _own_items(it, graph)
                cap = np.full(len(own), np.inf)
            if graph.any():
                stats.graph += int(graph.sum())
                found.graph.append(
                    (nodes[graph], axis[graph], inc[graph], lines[graph], slope[graph], rate[graph])
                )
                found.items.append((cnt, own))
                found.caps.append(cap)
            decided += area(nodes[g_idx[empty]]) if GRAPH_PRUNE and empty.any() else 0.0
        rest = open_ & ~graph
        decided += area(nodes[graph])
        if not rest.any():
            continue
        going = rest[it.node]
        it, pose_gap, design_gap = it.take(going), pose_gap[going], design_gap[going]
        # A pose cell is halved where its share of the gap is the larger (down to a
        # share of the design box's size); a node none of whose cells is halved is cut
        # in four, the children inheriting its items, or is small.
        box = nodes[it.node]
        rho_d = 0.5 * np.sum(box[:, 2:] - box[:, :2], axis=1)
        rho_p = _pose_radius(fr, it)
        heavy = (pose_gap > design_gap) | (np.isinf(design_gap) & (rho_p > POSE_SHARE * rho_d))
        heavy &= rho_p > POSE_FLOOR * rho_d
        node_heavy = np.zeros(N, bool)
        node_heavy[it.node[heavy]] = True
        widths = np.maximum(nodes[:, 2] - nodes[:, 0], nodes[:, 3] - nodes[:, 1])
        tiny = rest & ~node_heavy & (widths <= small_side)
        if tiny.any():
            found.small.append(nodes[tiny])
            stats.small += int(tiny.sum())
            found.small_items.append(_own_items(it, tiny))
        stay = rest & node_heavy
        split = rest & ~node_heavy & ~tiny
        decided += area(nodes[tiny])
        if progress is not None:
            progress(
                SUBDIVISION_SHARE * min(1.0, decided / total),
                f"{sum(len(f[0]) for f in stack) + int(stay.sum()) + 4 * int(split.sum())} "
                f"design boxes open, {_work(stats.evaluations)}",
            )
        if stay.any():
            sel = np.flatnonzero(stay)
            index = np.full(N, -1, np.int64)
            index[sel] = np.arange(len(sel))
            mine = stay[it.node]
            halves = _halve_some(fr, it.take(mine), heavy[mine])
            halves.node = index[halves.node]
            _push(stack, nodes[sel], halves, depth)
        if split.any():
            sel = np.flatnonzero(split)
            index = np.full(N, -1, np.int64)
            index[sel] = np.arange(len(sel))
            mine = it.take(split[it.node])
            kids = quarters(nodes[sel])
            base = 4 * index[mine.node]
            child = _Items(
                (base[:, None] + np.arange(4)).ravel(),
                np.repeat(mine.piece, 4),
                np.repeat(mine.lo, 4, axis=0),
                np.repeat(mine.hi, 4, axis=0),
                None if mine.prior is None else np.repeat(mine.prior, 4, axis=0),
                None,  # a child's box is new: no bound is known
            )
            _push(stack, kids, child, depth + 1)
    return found


def _look_ahead(
    fr: _Frame,
    nodes: Array,
    it: _Items,
    length: float,
    bound: float,
    log_max: float,
    stats: ContourStats,
) -> tuple[_Items, tuple[Array, ...]]:
    """:func:`_bounds` of the items ``it`` that can matter, and those items: first, per
    node, the item of largest ``lo`` at its parent (``it.prior``); a node whose ``G``
    from it exceeds ``log max`` is outer, its other items never evaluated; elsewhere an
    item whose parent's ``hi`` (an upper end over the parent's box and cell, so over
    its own) is below that ``G`` is never the argmax and is dropped unevaluated (the
    working set's rule).  Counts the evaluations in ``stats``."""
    if not LOOK_AHEAD or it.prior is None or not len(it):
        return it, _evaluate(fr, nodes, it, length, bound, stats)
    N = len(nodes)
    order = np.lexsort((-it.prior[:, 1], it.node))
    head = order[np.r_[True, np.diff(it.node[order]) != 0]]
    one = _evaluate(fr, nodes, it.take(head), length, bound, stats)
    G1 = np.full(N, -np.inf)
    np.maximum.at(G1, it.node[head], one[1])
    rest = np.ones(len(it), bool)
    rest[head] = False
    rest &= ~(G1 > log_max)[it.node] & (it.prior[:, 0] >= G1[it.node])
    more = np.flatnonzero(rest)
    if not len(more):
        return it.take(head), one
    two = _evaluate(fr, nodes, it.take(more), length, bound, stats)
    rows = np.concatenate([head, more])
    return it.take(rows), tuple(np.concatenate([a, b]) for a, b in zip(one, two, strict=True))


def _halve_some(fr: _Frame, it: _Items, which: NDArray[np.bool_]) -> _Items:
    """The items ``it`` with the pose cells ``which`` halved (the others kept first)."""
    kept, cut = it.take(~which), it.take(which)
    pc, clo, chi, row = _cut(fr, cut.piece, cut.lo, cut.hi, 2)
    prior = known = None
    if kept.prior is not None and cut.prior is not None:
        prior = np.concatenate([kept.prior, cut.prior[row]])
    if kept.known is not None:
        # The halves are new cells: their bounds are not known.
        known = np.concatenate([kept.known, np.full((len(row), kept.known.shape[1]), np.nan)])
    return _Items(
        np.concatenate([kept.node, cut.node[row]]),
        np.concatenate([kept.piece, pc]),
        np.concatenate([kept.lo, clo]),
        np.concatenate([kept.hi, chi]),
        prior,
        known,
    )


def _prune_graph_items(
    fr: _Frame, nodes: Array, it: _Items, log_max: float, length: float, rounds: int
) -> tuple[_Items, Array]:
    """The graph boxes' kept items, their pose cells halved ``rounds`` times, each time
    keeping those whose upper end over ``D x B`` is at least ``G`` and ``log max`` (the
    working set's rule), the upper end the smaller of :func:`_bounds`'s and the
    mean-value form in the design and the pose together: ``log cond_up(c, p_B) + sum_k
    |g_k| r_k + sum_j |g_j| t_j`` (``[g]`` over ``D x B``, docs/derivation.md); with
    each kept item's upper end (its cap on the lines, :func:`_line_worst`)."""
    bound = float(np.exp(log_max))
    cap = np.full(len(it), np.inf)
    for _ in range(rounds):
        if not len(it):
            break
        thin = ~np.any(it.hi > it.lo, axis=1)
        if thin.all():
            break
        # A thin cell (a segment's end, from a monotone cell) is kept as it is.
        it = _halve_some(fr, it, ~thin)
        box = nodes[it.node]
        dc = 0.5 * (box[:, :2] + box[:, 2:])
        dr = 0.5 * (box[:, 2:] - box[:, :2])
        b = item_bounds(
            fr, it.piece, dc, dr, it.lo, it.hi, length, pose_gradient=True, sharpen_above=bound
        )
        th = 0.5 * (it.hi - it.lo)
        with np.errstate(invalid="ignore", over="ignore"):
            gd = np.sum(np.maximum(np.abs(b.glo), np.abs(b.ghi)) * dr, axis=1)
            gp = np.maximum(np.abs(b.plo), np.abs(b.phi))
            gp = np.sum(np.where(th > 0, gp * th, 0.0), axis=1)
            mv = _log(b.centre_upper) + (gd + gp) * (1 + _WIDEN)
            up = np.minimum(_log(b.upper), np.where(np.isnan(mv), np.inf, mv))
            up = up + _WIDEN * (1.0 + np.abs(np.where(np.isfinite(up), up, 0.0)))
        _, low, *_ = _of_bounds(b, dr)
        G = np.full(len(nodes), -np.inf)
        np.maximum.at(G, it.node, low)
        kept = (up >= log_max) & (up >= G[it.node])
        if MONOTONE_CELLS:
            # A segment's cell whose pose gradient over D x B excludes 0 has its maximum
            # at one end at every design of D: the cell becomes that end (thin).
            seg = ~fr.is_box[it.piece] & np.any(it.hi > it.lo, axis=1)
            rise = seg & (b.plo[:, 0] > 0)
            fall = seg & (b.phi[:, 0] < 0)
            it.lo, it.hi = it.lo.copy(), it.hi.copy()
            it.lo[rise, 0] = it.hi[rise, 0]
            it.hi[fall, 0] = it.lo[fall, 0]
        it, cap = it.take(kept), up[kept]
    return it, cap


def _only(it: _Items, which: NDArray[np.bool_]) -> _Items:
    """The items of the nodes ``which``, renumbered among them."""
    index = np.full(len(which), -1, np.int64)
    index[which] = np.arange(int(which.sum()))
    own = it.take(which[it.node])
    own.node = index[own.node]
    return own


def _own_items(it: _Items, which: NDArray[np.bool_]) -> tuple[Ints, _Items]:
    """The items of the nodes ``which``, renumbered among them and sorted: each
    node's number of items, and the items."""
    own = _only(it, which)
    own.known = None  # not needed past the subdivision
    own = own.take(np.argsort(own.node, kind="stable"))
    return np.bincount(own.node, minlength=int(which.sum())), own


def _flat(parts: list[tuple[Ints, _Items]]) -> tuple[Ints, Ints, _Items]:
    """Batches of :func:`_own_items` joined: counts, first rows and items."""
    counts = np.concatenate([k[0] for k in parts])
    items = [k[1] for k in parts]
    flat = _Items(
        np.concatenate([k.node for k in items]),
        np.concatenate([k.piece for k in items]),
        np.concatenate([k.lo for k in items]),
        np.concatenate([k.hi for k in items]),
    )
    return counts, np.cumsum(counts) - counts, flat


def _of_boxes(
    fr: _Frame,
    length: float,
    counts: Ints,
    first: Ints,
    flat: _Items,
    R1: Array,
    r1: Array,
    owner: Ints,
    decide: float | None,
    rel: float | Array = REL,
    cap: Array | None = None,
    work: list[int] | None = None,
) -> Any:
    """The branch and bound at designs ``R1, r1`` over their boxes' (``owner``) kept
    items, in chunks of :data:`LINE_CHUNK` designs: the enclosures (lower, upper, value,
    converged), each (N,); ``cap`` (flat's rows) each item's upper end of ``log cond``
    over its box (:func:`_line_worst`'s first pass); ``work[0]`` counts the lines'
    pose cells evaluated."""
    out = [np.empty(len(owner)) for _ in range(3)] + [np.empty(len(owner), bool)]
    rel_of = np.broadcast_to(np.asarray(rel, float), (len(counts),))
    for a in range(0, len(owner), LINE_CHUNK):
        own = owner[a : a + LINE_CHUNK]
        c = counts[own]
        who = np.repeat(np.arange(len(own), dtype=np.int64), c)
        at = np.repeat(first[own] - (np.cumsum(c) - c), c) + np.arange(int(c.sum()))
        # The chunk's designs and their items, as both pointwise solves take them.
        items = (
            fr,
            R1[a : a + LINE_CHUNK],
            r1[a : a + LINE_CHUNK],
            who,
            flat.piece[at],
            flat.lo[at],
            flat.hi[at],
            length,
        )
        if MEAN_VALUE_LINES and decide is None:
            res = _line_worst(*items, rel_of[own], cap=None if cap is None else cap[at], work=work)
        else:
            w = worst_of_items(*items, rel=rel_of[own], decide=decide)
            res = (w.lower, w.upper, w.value, w.converged)
        for k, v in enumerate(res):
            out[k][a : a + LINE_CHUNK] = v
    return out


def _line_worst(
    fr: _Frame,
    R1: Array,
    r1: Array,
    owner: Ints,
    piece: Ints,
    lo: Array,
    hi: Array,
    length: float,
    rel: Array,
    max_rounds: int = 200,
    cap: Array | None = None,
    work: list[int] | None = None,
) -> tuple[Array, Array, Array, NDArray[np.bool_]]:
    """The largest condition number per design (N,) over its own pose cells (the rows
    ``owner == k``), to the relative width ``rel`` (N,): ``lower``, ``upper``, the
    value (``lower``) and whether it converged.

    A branch and bound on the pose cells with :func:`~.conditioning_bnb.item_bounds`
    at thin designs: each cell's upper end is the smaller of the Lipschitz
    enclosure and the pose's mean-value form ``cond_up(p_B) exp(sum_k |g_k| t_k)``
    (``[g]`` the enclosure of ``d log cond / d t_k`` over the cell, ``t_k`` its half
    widths), second order about an interior maximum; a segment's cell whose
    ``[g]`` excludes 0 has its maximum at one end and is replaced by that end (a
    thin cell, whose bounds are the float value's).  The lower end is the best
    centre's value enclosed from below: a value reached.  (A first pass of the
    cheap Lipschitz enclosure alone dropped almost no cell on the demo's graph
    boxes and cost a fifth of the lines' time: left out.)

    With ``cap`` (each cell's upper end of ``log cond`` over its design box ``D x B``,
    valid at every design of ``D``), a first pass takes each cell's condition number
    at its centre (:func:`~.conditioning_bnb.enclose` at the thin design: one SVD
    without vectors, its lower end a value reached) and drops the cells whose cap (or
    Lipschitz upper end) is below their design's best: never the argmax.  On the
    demo's graph boxes most cells go there, for a sixth of the branch and bound's
    price per cell.
    """
    N = len(R1)
    L = np.full(N, -np.inf)
    U = np.full(N, np.inf)
    converged = np.zeros(N, bool)
    design = np.stack([R1, r1], 1)
    zero = np.zeros((1, 2))
    if cap is not None and len(piece):
        enc = enclose(fr, piece, design[owner], lo, hi, length)
        low = np.where(enc.centre > LOST, np.inf, enc.lower)
        np.maximum.at(L, owner, low)
        with np.errstate(over="ignore"):
            up0 = np.minimum(np.exp(cap) * (1 + _WIDEN), enc.upper)
        # The best cell keeps itself: its cap and upper end are at least its lower end.
        keep = up0 >= L[owner]
        owner, piece, lo, hi = owner[keep], piece[keep], lo[keep], hi[keep]
    for _ in range(max_rounds):
        if not len(piece):
            break
        if work is not None:
            work[0] += len(piece)
        b = item_bounds(
            fr,
            piece,
            design[owner],
            np.broadcast_to(zero, (len(piece), 2)),
            lo,
            hi,
            length,
            pose_gradient=True,
            pose_only=True,
            # A cell whose upper end is below its design's value reached is dropped.
            sharpen_above=L[owner] if LINE_VERTEX else np.inf,
        )
        low = np.where(b.centre > LOST, np.inf, b.centre_lower)
        th = 0.5 * (hi - lo)
        with np.errstate(invalid="ignore", over="ignore"):
            g = np.maximum(np.abs(b.plo), np.abs(b.phi))
            spread = np.sum(np.where(th > 0, g * th, 0.0), axis=1) * (1 + _WIDEN)
            mv = b.centre_upper * np.exp(spread) * (1 + _WIDEN)
        up = np.minimum(b.upper, np.where(np.isnan(mv), np.inf, mv))
        np.maximum.at(L, owner, low)
        U_now = np.full(N, -np.inf)
        np.maximum.at(U_now, owner, up)
        live = np.unique(owner)
        U[live] = np.minimum(U[live], U_now[live])
        with np.errstate(invalid="ignore"):
            done = ((U - L) <= rel * np.maximum(np.abs(L), 1.0)) | np.isinf(L)
        converged |= done
        keep = ~done[owner] & (up >= L[owner])
        if not keep.any() or 2 * int(keep.sum()) > MAX_LINE_ITEMS:
            break
        owner, piece, lo, hi = owner[keep], piece[keep], lo[keep], hi[keep]
        plo, phi, th = b.plo[keep], b.phi[keep], th[keep]
        thin = ~np.any(th > 0, axis=1)
        # A segment's monotone cell: its maximum is at one end.
        seg = ~fr.is_box[piece] & ~thin
        rise = seg & (plo[:, 0] > 0)
        fall = seg & (phi[:, 0] < 0)
        lo = lo.copy()
        hi = hi.copy()
        lo[rise, 0] = hi[rise, 0]
        hi[fall, 0] = lo[fall, 0]
        still = thin | rise | fall
        cut = ~still
        pc, clo, chi, row = _cut(fr, piece[cut], lo[cut], hi[cut], 2)
        owner = np.concatenate([owner[still], owner[cut][row]])
        piece = np.concatenate([piece[still], pc])
        lo = np.concatenate([lo[still], clo])
        hi = np.concatenate([hi[still], chi])
    return L, np.maximum(U, L), L, converged


def _push(stack: list[tuple[Array, _Items, int]], nodes: Array, it: _Items, depth: int) -> None:
    """Push ``nodes`` and their items in batches of at most :data:`ITEM_LIMIT` items
    (whole nodes each): the memory bound, depth first."""
    order = np.argsort(it.node, kind="stable")
    it = it.take(order)
    starts = np.searchsorted(it.node, np.arange(len(nodes) + 1))
    batch = starts[:-1] // ITEM_LIMIT
    cuts = np.flatnonzero(np.diff(batch)) + 1
    for a0, b0 in zip(
        np.concatenate([[0], cuts]), np.concatenate([cuts, [len(nodes)]]), strict=True
    ):
        part = it.take(slice(starts[a0], starts[b0]))
        part.node = part.node - a0
        stack.append((nodes[a0:b0], part, depth))


def _verdicts(problem: Problem, length: float, bound: float, R1: Array, r1: Array) -> Array:
    """At designs (N,): the slack's sign at each, ``<= 0`` where every pose's condition
    number is at most ``bound`` (the full branch and bound, a verdict)."""
    w = worst_condition(problem, length, R1, r1, rel=REL, decide=bound)
    value = np.where(w.upper <= bound, w.upper, np.where(np.isinf(w.lower), np.inf, w.value))
    out: Array = np.where(value <= bound, -1.0, 1.0)
    return out


def conditioning_region(
    problem: Problem,
    length: float,
    bound: float,
    bounds: tuple[float, float, float, float],
    tolerance: float,
    stats: ContourStats | None = None,
    progress: Progress | None = None,
    mask: BaseGeometry | None = None,
) -> BaseGeometry:
    """The designs of ``bounds`` whose condition number stays at most ``bound`` at every
    pose (the shared plane), every boundary point within ``tolerance`` of the true
    boundary (the module's proof); parts and holes of inradius below a quarter of it
    are left out.  ``progress(share, text)``: the subdivision (:data:`SUBDIVISION_SHARE`
    of the work, by the area decided), then the graph boxes' sample lines, in batches
    of :data:`GRAPH_BATCH` boxes.  Past :data:`MAX_WORK` evaluations of item boxes,
    :class:`~gough_design.errors.UnsupportedError` (one line).

    With ``mask`` (a shapely geometry the caller intersects the answer with: the
    region of the other constraints), the design boxes farther than ``tolerance``
    from it are left out undecided (``stats.extra["masked"]`` counts them): the
    answer is the region inside ``mask``'s ``tolerance`` neighbourhood, with the
    same promise there."""
    stats = stats if stats is not None else ContourStats()
    rectangle = shapely.box(*bounds)
    fr = frame(problem)
    log_max = float(np.log(bound))
    near = None
    if mask is not None:
        near = shapely.buffer(mask, tolerance)
        shapely.prepare(near)
    found = _subdivide(fr, log_max, bounds, tolerance, length, stats, progress, near)
    polys: list[BaseGeometry] = []
    for boxes in found.inner:
        polys += list(shapely.box(*boxes.T))
    if found.graph:
        g_boxes = np.concatenate([g[0] for g in found.graph])
        counts, first, flat = _flat(found.items)
        caps = np.concatenate(found.caps)
        graph = _Graph(
            g_boxes,
            np.concatenate([g[1] for g in found.graph]),
            np.concatenate([g[2] for g in found.graph]),
            np.concatenate([g[3] for g in found.graph]),
            np.concatenate([g[4] for g in found.graph]),
            np.zeros((len(g_boxes), 0), bool),
            None,  # type: ignore[arg-type]
        )
        unconverged = [0]
        # The root's error from the slack's relative width: at most width / rate (the
        # rate a lower bound of |dh / d axis| on the box), kept to the roots' own share.
        rate = np.concatenate([g[5] for g in found.graph])
        rel = np.clip(ROOT_SHARE * tolerance * rate, REL, MAX_REL)

        work = [stats.evaluations]

        def on_box(R1: Array, r1: Array, owner: Ints) -> Array:
            lower, _, _, converged = _of_boxes(
                fr, length, counts, first, flat, R1, r1, owner, None, rel, caps, work
            )
            if work[0] > MAX_WORK:
                raise _too_much(work[0])
            unconverged[0] += int((~converged).sum())
            out: Array = _log(lower) - log_max
            return out

        n_lines = max(int(graph.lines.sum()), 1)
        done = 0
        for a in range(0, len(g_boxes), GRAPH_BATCH):
            # A batch of graph boxes (its own _Graph, boxes renumbered from 0): a
            # progress line between batches.
            b = min(len(g_boxes), a + GRAPH_BATCH)
            batch = _Graph(
                graph.boxes[a:b],
                graph.axis[a:b],
                graph.increasing[a:b],
                graph.lines[a:b],
                graph.slope[a:b],
                graph.legs[a:b],
                graph.pairs,
            )

            def on_batch(R1: Array, r1: Array, owner: Ints, a: int = a) -> Array:
                return on_box(R1, r1, owner + a)

            polys += _graph_polygons(
                batch, on_batch, tolerance, stats, PREDICT, root_share=ROOT_SHARE
            )
            done += int(graph.lines[a:b].sum())
            if progress is not None:
                share = SUBDIVISION_SHARE + (1 - SUBDIVISION_SHARE) * done / n_lines
                progress(share, f"boundary: {done} of {n_lines} sample lines, {_work(work[0])}")
        stats.extra["unconverged"] = unconverged[0]
        stats.extra["line_cells"] = work[0] - stats.evaluations
    if found.small:
        small = np.concatenate(found.small)
        R1c, r1c = 0.5 * (small[:, 0] + small[:, 2]), 0.5 * (small[:, 1] + small[:, 3])
        if SMALL_WORKING_SET:
            # The centre's verdict over the box's kept items (the working set: where h >= 0
            # the argmax item is kept, so the sign is h's).
            s_counts, s_first, s_flat = _flat(found.small_items)
            lower, upper, value, _ = _of_boxes(
                fr,
                length,
                s_counts,
                s_first,
                s_flat,
                R1c,
                r1c,
                np.arange(len(small), dtype=np.int64),
                bound,
            )
            value = np.where(upper <= bound, upper, np.where(np.isinf(lower), np.inf, value))
            h = np.where(value <= bound, -1.0, 1.0)
        else:
            h = _verdicts(problem, length, bound, R1c, r1c)
        stats.slack_points += len(small)
        keep = small[h <= 0]
        polys += list(shapely.box(*keep.T)) if len(keep) else []
    if not polys:
        return shapely.MultiPolygon()
    region = shapely.union_all(polys)
    region = shapely.make_valid(region.intersection(rectangle))
    region = _without_thin(region, tolerance)
    if progress is not None:
        progress(1.0, "done")
    return _as_polygons(region)
