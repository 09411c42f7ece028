"""Certified contours: the correct region of kinds whose boundary is not a conic.

For the constraints of a design plane that the conic engine cannot draw
(``leg_stroke``; ``leg_velocity`` with rotating twists), the region is
``{d : h(d) <= 0}`` with ``h`` the largest *slack* of those constraints.  The
engine (proof in docs/derivation.md, "Certified contours"):

1. **Subdivision.**  A quadtree of design boxes ``D``; each carries *items*
   (a target of :mod:`.models` and a box of its pose variables), grouped:
   one group for every ``f <= t at every pose`` constraint together
   (``h_f = max over items of f - t``), one group per leg of a stroke
   (``h_i = sup rho + sup (-rho) - s_i``: two *sides*).  Per group and side,
   ``U`` bounds the side's supremum over ``D`` from above, ``G`` from below
   (at one fixed pose, for every design of ``D``).  ``sum U <= t_g`` closes
   the group on ``D``; ``sum G > t_g`` makes ``D`` outer; all groups closed
   makes ``D`` inner.  An item that cannot reach its group's zero set
   (``hi + U_other < t_g``), is dominated (``hi < G`` on its side) or is
   below another item of its side at every design of ``D`` (pointwise: a
   first-order bound of their difference, or for a stroke the exact squared
   lengths at the box's corners) is dropped: none changes the sign of ``h``
   anywhere in ``D``.
2. **Graph boxes.**  The design gradients of the items left are enclosed over
   ``D x pose box``; their hull (summed over sides) encloses every difference
   quotient of ``h`` on ``D``.  Where it excludes zero in one coordinate,
   ``h`` is strictly monotone along it: the zero set in ``D`` is the graph of
   a continuous function of the other coordinate, with slope in the interval
   ``-g_other / g_mono``.  Sample lines across ``D`` carry the exact root of
   the pointwise slack (bisection of a monotone function), spaced so that the
   chord error ``(slope width) * spacing / 4`` is at most half the tolerance.
3. **Small boxes.**  A box whose gradient hull contains zero in both
   coordinates is bisected (pose boxes first, as ``pave``) down to a side of
   half the tolerance; there it is judged by the exact slack at its centre
   (its error within its diagonal, below the tolerance).

The region is the union of inner boxes, the graph boxes' feasible polygons
and the feasible small boxes, clipped to the rectangle, made valid, with the
parts and holes of inradius below the tolerance removed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from .._types import Array, Key
from ..errors import UnsupportedError
from ..problem import Problem, RobotKind
from ..progress import Progress
from ..progress import part as progress_part
from ..workspace import pieces as workspace_pieces
from .bnb import collapse, contributions
from .intervals import Interval, down, up
from .models import Model, quiet
from .pave import DESIGN, POSE, advance
from .pieceslack import Pairs, PieceSlack, pointwise_slack

__all__ = [
    "ContourStats",
    "contour_kinds",
    "contour_region",
    "pointwise_slack",
    "supports",
]


#: Most sample lines across one graph box; beyond, the box is bisected.
MAX_LINES = 24
#: Root accuracy on a sample line, as a share of the tolerance.
ROOT_SHARE = 1e-3
#: The sample lines' coarse step in :func:`contour_region`: 0, every line's root from
#: its box's sides; else the lines between every ``PREDICT``-th are first tried at
#: their neighbours' interpolation (:func:`_predicted_roots`).
PREDICT = 0
#: The sample lines :func:`_predicted_roots` solves from the sides take the local secant
#: of :func:`_roots` (``local``).
LOCAL = True
#: Each graph box's designs evaluated on its working set (its kept items' legs and
#: pieces, :mod:`.pieceslack`); False: on every piece, as before the working sets
#: (``bench/`` times the two in one run).
WORKING_SET = True
#: Most items (target, pose box) in the boxes one round evaluates at once (the
#: memory bound: beyond, the round's boxes are cut into batches).
ITEM_LIMIT = 1 << 16
#: Rounds of the subdivision before giving up (a bound on the work, never reached
#: on the examples: each round halves the boxes left).
MAX_ROUNDS = 400
#: Drop the items below another of their side at every design of their box
#: (``_pointwise_dominated``, ``_stroke_dominated``); False: only ``hi < G``
#: (``bench/bench_contour.py`` times both in one run).
POINTWISE = True
#: The round-off scale of a bound, relative: an item whose enclosure over its box lies
#: within ``[t - delta, t + delta]`` of its bound ``t`` (``delta = FLAT_ROUNDOFF |t|``)
#: meets its constraint with equality to round-off at every design of the box (a
#: slack that vanishes on an open set: a velocity along a rail at the bound), and
#: is decided met there instead of subdividing a box whose sign no subdivision can
#: settle (``_flat_items``, docs/derivation.md section 12).  0: off, as before.
FLAT_ROUNDOFF = 2.0**-40
#: Split the pose boxes of an item whose pose and design contributions are both
#: unbounded (a sliding leg whose pose box holds the edge of reach for some design:
#: the rail speed has no bound there); False: the design box, as before
#: (``bench/bench_rail_speed_region.py`` counts the small boxes of both in one run).
SPLIT_UNBOUNDED_POSE = True


@dataclass
class ContourStats:
    """What the engine did (the bench prints it)."""

    rounds: int = 0
    evaluations: int = 0
    inner: int = 0
    outer: int = 0
    graph: int = 0
    small: int = 0
    lines: int = 0
    slack_points: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def contour_kinds(problem: Problem) -> list[int]:
    """Indices of the constraints the conic engine cannot draw: a kind's own limit
    (``exact_limit``) or a path that turns under it (``path_turn``)."""
    gough = problem.robot.kind is RobotKind.GOUGH  # the conics are a Gough robot's
    return [
        j
        for j, c in enumerate(problem.constraints)
        if not gough or c.exact_limit(True) is not None or c.path_turn(problem) is not None
    ]


def supports(problem: Problem, j: int) -> str | None:
    """Why the contour engine cannot draw constraint ``j`` (a message), or ``None``."""
    c = problem.constraints[j]
    # A kind that draws its own region (``closed_form``) may be on any robot it is for;
    # the subdivision takes the robots of the kind's ``contour_robots``.
    if not type(c).contour:  # the kind's capability (constraints.kind.Constraint.contour)
        return f"constraint[{j + 1}].kind: {c.kind!r} has no certified contour yet"
    robot = problem.robot.kind
    if not type(c).closed_form and robot not in type(c).contour_robots:
        return (
            f"constraint[{j + 1}].kind: {c.kind!r} has no certified contour on a "
            f"{robot.value} robot yet"
        )
    for name, items in (("segment", problem.segments), ("box", problem.boxes)):
        for k, piece in enumerate(items, start=1):
            if getattr(piece, "euler_range_deg", None) is not None:
                return f"{name}[{k}].euler_range_deg: orientation ranges have no contour yet"
    return None


# --- the exact pointwise slack --------------------------------------------------------


# --- the subdivision ----------------------------------------------------------------


@dataclass
class _ItemSet:
    """The open items of one model: targets, boxes, design box, group and side."""

    model: Model
    group: NDArray[np.int64]  #: per target
    side: NDArray[np.int64]  #: per target
    shift: Array  #: per target: the objective minus this is the item's value
    tg: NDArray[np.int64]
    lo: Array
    hi: Array
    node: NDArray[np.int64]


def _item_sets(problem: Problem, key: Key, which: Sequence[int]) -> tuple[list[_ItemSet], Array]:
    """Item sets and each group's threshold (group 0: every ``f <= t`` constraint)."""
    legs = problem.legs_of(key)
    sets: list[_ItemSet] = []
    thr: list[float] = [0.0]
    plain = [problem.constraints[j] for j in which if problem.constraints[j].kind != "leg_stroke"]
    strokes = [problem.constraints[j] for j in which if problem.constraints[j].kind == "leg_stroke"]

    def add(model: Model, group: NDArray[np.int64], side: NDArray[np.int64], shift: Array) -> None:
        T = model.targets
        n = len(T)
        sets.append(
            _ItemSet(
                model,
                group,
                side,
                shift,
                np.arange(n, dtype=np.int64),
                T.box_lo.copy(),
                T.box_hi.copy(),
                np.zeros(n, np.int64),
            )
        )

    if plain:
        m = Model(dataclasses.replace(problem, constraints=tuple(plain)), legs, for_pave=True)
        n = len(m.targets)
        add(m, np.zeros(n, np.int64), np.zeros(n, np.int64), m.targets.thr_lo.copy())
    for c in strokes:
        m = Model(dataclasses.replace(problem, constraints=(c,)), legs, for_pave=False)
        T = m.targets
        groups = np.empty(len(T), np.int64)
        for leg in np.unique(T.leg):
            groups[T.leg == leg] = len(thr)
            thr.append(c.bound(int(leg)))  # type: ignore[attr-defined]
        add(m, groups, (T.sign < 0).astype(np.int64), np.zeros(len(T)))
    return sets, np.array(thr)


def _shifted(
    ev: Any, lo: Array, hi: Array, sigma: Array, g: Array, c: Array
) -> tuple[Array, Array, Array, Array]:
    """An item's bounds for ``phi = f - sigma h(d)``, ``h(d) = g . (d - c)``.

    A stroke group's value is ``sup phi_+ + sup phi_- - s`` whatever ``h``
    (``phi_+ = rho - h``, ``phi_- = -rho + h``: the shift cancels), and with
    ``g`` near the common design gradient of the longest and the shortest leg
    the sum's enclosure loses the design's common effect on both (as in
    ``LegStroke.refine_paving``).  Returns ``hi`` (over the box: the natural
    bound plus the shift's range, or the centered form with the shifted
    gradient, the lower), ``lo_c`` (at the pose box's centre, for every design
    of the box) and the gradient's enclosure (N, 8) with the design columns
    shifted, all rounded outward.  ``sigma = 0`` or ``g = 0``: no shift.
    """
    m = ev.mid
    dg_lo = down(ev.grad_lo[:, :2] - sigma[:, None] * g)
    dg_hi = up(ev.grad_hi[:, :2] - sigma[:, None] * g)
    # -sigma g . (m_d - c), enclosed
    at_mid = Interval(np.zeros(len(m)))
    shift_rng = Interval(np.zeros(len(m)))
    for j in (0, 1):
        coef = Interval(-sigma * g[:, j])
        at_mid = at_mid + coef * Interval(down(m[:, j] - c[:, j]), up(m[:, j] - c[:, j]))
        shift_rng = shift_rng + coef * Interval(down(lo[:, j] - c[:, j]), up(hi[:, j] - c[:, j]))
    design = Interval(np.zeros(len(m)))
    for j in (0, 1):
        design = design + Interval(dg_lo[:, j], dg_hi[:, j]) * Interval(
            down(lo[:, j] - m[:, j]), up(hi[:, j] - m[:, j])
        )
    pose = Interval(np.zeros(len(m)))
    for j in range(2, lo.shape[1]):
        if np.any(lo[:, j] < hi[:, j]):
            pose = pose + Interval(ev.grad_lo[:, j], ev.grad_hi[:, j]) * Interval(
                down(lo[:, j] - m[:, j]), up(hi[:, j] - m[:, j])
            )
    base = Interval(ev.mid_lo, ev.mid_hi) + at_mid
    centred = base + design + pose
    natural = up(ev.hi + shift_rng.hi)
    hi_out = np.minimum(np.where(np.isnan(centred.hi), np.inf, centred.hi), natural)
    lo_c = base + design
    lo_out = np.where(np.isnan(lo_c.lo), -np.inf, lo_c.lo)
    glo = ev.grad_lo.copy()
    ghi = ev.grad_hi.copy()
    glo[:, :2], ghi[:, :2] = dg_lo, dg_hi
    return hi_out, lo_out, glo, ghi


def _no_item_left(
    sets: list[_ItemSet],
    evs: list[Any],
    closed: NDArray[np.bool_],
    U: Array,
    G: Array,
    thr: Array,
    n_groups: int,
    N: int,
) -> NDArray[np.bool_]:
    """Boxes where every item of every open group fails the reach test.

    At every design of such a box, each open group's supremum is reached by an
    item that cannot bring the group to its threshold (or by a dominated one,
    below another that cannot): every group is negative on the whole box, so
    it is inner.
    """
    reaching = np.zeros(N, np.int64)
    for s, (vh, _glo, _ghi, g, sd, _flat) in zip(sets, evs, strict=True):
        nd = s.node
        with np.errstate(invalid="ignore"):
            reach = (up(vh + U[nd, g, 1 - sd]) >= thr[g]) & ~closed[nd, g]
        reaching += np.bincount(nd[reach], minlength=N)
    out: NDArray[np.bool_] = reaching == 0
    return out


def _pointwise_dominated(
    ev: Any, s: _ItemSet, flat: NDArray[np.int64], n_keys: int, among: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """Items below another item of their side at every design of the box (a proof).

    Per side (``flat``: node, group and side), the reference ``b`` is the item
    of ``among`` with the highest value at the box's centre.  For an item ``k``
    with pose box ``B_k``, ``phi_b(d, c_b) - phi_k(d, p)`` for ``d`` in ``D`` and
    ``p`` in ``B_k`` is at least ``phi_b(m, c_b) - sup_p phi_k(m, p) + min_d
    ([g_b] - [g_k]) . (d - m)`` (mean value theorem in ``d`` for each of the two,
    at fixed poses; ``m`` the design box's centre, ``c_b`` the pose box's,
    ``[g]`` the design gradients' enclosures over ``D x B``).  Where that is
    positive ``k`` is strictly below ``b``, so below its side's supremum, at
    every design and pose: never the argmax (docs/derivation.md, section 12).
    Unlike ``hi < G`` this compares the two at the same design, so a design
    gradient common to both cancels: it drops items on boxes wider than the
    spread of the values.  ``b`` itself is never dropped (its bound is <= 0).
    """
    lo, hi, m = s.lo, s.hi, ev.mid
    shift = s.shift[s.tg]
    val = down(ev.mid_lo - shift)
    val_among = np.where(among, val, -np.inf)
    top = _max_at(n_keys, flat, val_among, -np.inf)
    ref = np.full(n_keys, -1, np.int64)
    at_top = among & (val_among >= top[flat]) & np.isfinite(val_among)
    ref[flat[at_top]] = np.flatnonzero(at_top)
    b = ref[flat]
    has = among & (b >= 0)
    out = np.zeros(len(val), bool)
    if not has.any():
        return out
    k = np.flatnonzero(has)
    b = b[k]
    # sup over the item's pose box of its value at the design centre
    pose = Interval(np.zeros(len(k)))
    for j in range(2, lo.shape[1]):
        if np.any(lo[k, j] < hi[k, j]):
            pose = pose + Interval(ev.grad_lo[k, j], ev.grad_hi[k, j]) * Interval(
                down(lo[k, j] - m[k, j]), up(hi[k, j] - m[k, j])
            )
    bound = Interval(val[b]) - (Interval(up(ev.mid_hi[k] - shift[k])) + pose)
    for j in (0, 1):
        dg = Interval(
            down(ev.grad_lo[b, j] - ev.grad_hi[k, j]), up(ev.grad_hi[b, j] - ev.grad_lo[k, j])
        )
        bound = bound + dg * Interval(down(lo[k, j] - m[k, j]), up(hi[k, j] - m[k, j]))
    with np.errstate(invalid="ignore"):
        out[k] = bound.lo > 0  # NaN (an unbounded enclosure): not dropped
    return out


@dataclass
class _Legs:
    """What a stroke's leg vectors need per segment: ``X = S + lam D - R1 u + r1 w``."""

    start: Array  #: (pieces, 3)
    disp: Array  #: (pieces, 3)
    u: Array  #: (robot legs, 3) base directions
    w: Array  #: (robot legs, pieces, 3) platform directions on each piece
    segment: NDArray[np.bool_]  #: (pieces,)

    @classmethod
    def of(cls, problem: Problem) -> _Legs:
        pcs = workspace_pieces(problem)
        n = len(pcs)
        seg = np.array([not pc.solid for pc in pcs], bool)
        start = np.array([pc.start if not pc.solid else np.zeros(3) for pc in pcs])
        disp = np.array([pc.end - pc.start if not pc.solid else np.zeros(3) for pc in pcs])
        rot = np.array([pc.rotation for pc in pcs]).reshape(n, 3, 3)
        robot = problem.robot
        w = np.stack([rot @ np.asarray(v, float) for v in robot.platform_dirs])
        u = np.array([np.asarray(v, float) for v in robot.base_dirs]).reshape(-1, 3)
        return cls(start.reshape(n, 3), disp.reshape(n, 3), u, w, seg)


#: Relative margin of the exact stroke test against rounding: the squared lengths
#: are sums of a few products, whose rounding error is below 1e-14 of the size of
#: the terms (and ``|w|`` is 1 within 1e-15): the margin is 1e-9 of that size.
STROKE_MARGIN = 1e-9


def _stroke_dominated(
    legs: _Legs,
    s: _ItemSet,
    ev: Any,
    nodes: Array,
    flat: NDArray[np.int64],
    n_keys: int,
    among: NDArray[np.bool_],
) -> NDArray[np.bool_]:
    """A stroke's items that are neither the longest (side 0) nor the shortest (side 1)
    leg anywhere in their design box: a proof with the exact lengths.

    Per side the references ``b`` are the items of ``among`` with the highest value
    at the box's centre and at each of its corners (five tries), each taken at its
    pose box's centre ``c_b`` (a pose of the path, so ``rho_b(d, c_b)`` is at most
    the side's supremum at every ``d``).  For an item
    ``k`` on a segment (``X_k = S + lam D - R1 u + r1 w``, ``lam`` in its pose box):
    ``Delta = |X_b|^2 - |X_k|^2`` is bilinear in ``(R1, r1)`` (the squares cancel,
    ``|u| = |w| = 1``) and concave in ``lam`` (``-|D|^2 lam^2``), so its minimum over
    ``D x [lam]`` is at one of the 4 x 2 corners; ``k`` is strictly below ``b`` at every
    design and pose of its box where that minimum is positive.  Side 1 (the
    shortest): ``-Delta`` is convex in ``lam`` and bilinear in the design, so its
    minimum is at a design corner and the clipped vertex in ``lam``.  No enclosure
    of a gradient enters: the test holds on boxes much wider than the spread of the
    moves' lengths, where ``hi < G`` and the first-order test cannot drop anything.
    """
    T = s.model.targets
    out = np.zeros(len(s.tg), bool)
    tg = s.tg
    pc = T.piece[tg]
    ok = among & legs.segment[pc] & (T.divisor[tg] == 1.0)
    if not ok.any():
        return out
    k = np.flatnonzero(ok)
    leg = T.leg[tg[k]]
    u = legs.u[leg]
    box = nodes[s.node[k]]
    side0 = s.side[tg[k]] == 0
    sign = np.where(side0, 1.0, -1.0)
    lam_c = 0.5 * (s.lo[k, 2] + s.hi[k, 2])
    Sk, Dk, wk = legs.start[pc[k]], legs.disp[pc[k]], legs.w[leg, pc[k]]
    Ak = Sk + lam_c[:, None] * Dk  # each item's pose centre
    lam_lo, lam_hi = s.lo[k, 2], s.hi[k, 2]
    corners = [(box[:, i], box[:, j]) for i in (0, 2) for j in (1, 3)]
    # References: per side, the item highest at the box's centre and at each corner.
    values = [np.where(ok, ev.mid_lo, -np.inf)]
    for R1, r1 in corners:
        v = np.full(len(tg), -np.inf)
        v[k] = sign * np.linalg.norm(Ak - R1[:, None] * u + r1[:, None] * wk, axis=1)
        values.append(v)
    for val in values:
        top = _max_at(n_keys, flat, val, -np.inf)
        ref = np.full(n_keys, -1, np.int64)
        at_top = ok & (val >= top[flat]) & np.isfinite(val)
        ref[flat[at_top]] = np.flatnonzero(at_top)
        has = ref[flat[k]] >= 0
        b = np.searchsorted(k, ref[flat[k]])  # the reference's row among k
        b = np.where(has, b, 0)
        Ab, wb = Ak[b], wk[b]
        worst = np.where(has, np.inf, -np.inf)
        # The size of the terms summed (a bound of the rounding error, times 1e-14).
        scale = 1.0 + np.einsum("ij,ij->i", Ab, Ab) + np.einsum("ij,ij->i", Sk, Sk)
        scale += np.einsum("ij,ij->i", Dk, Dk) + np.abs(box).max(axis=1) ** 2 * 2.0
        dd = np.einsum("ij,ij->i", Dk, Dk)
        for R1, r1 in corners:
            Xb = Ab - R1[:, None] * u + r1[:, None] * wb
            X0 = Sk - R1[:, None] * u + r1[:, None] * wk
            lb = np.einsum("ij,ij->i", Xb, Xb)
            xd = np.einsum("ij,ij->i", X0, Dk)
            x0 = np.einsum("ij,ij->i", X0, X0)
            with np.errstate(invalid="ignore", divide="ignore"):
                star = np.clip(np.where(dd > 0, -xd / dd, lam_lo), lam_lo, lam_hi)
            # Side 0's minimum is at an end, side 1's at the vertex; a minimum over
            # more points is only lower.
            for lam in (lam_lo, lam_hi, star):
                lk = x0 + lam * (2.0 * xd + lam * dd)
                worst = np.minimum(worst, np.where(side0, lb - lk, lk - lb))
                scale = np.maximum(scale, lb + np.abs(lk))
        with np.errstate(invalid="ignore"):
            out[k] |= worst > STROKE_MARGIN * scale  # NaN: not dropped
    return out


def _flat_items(ev: Any, s: _ItemSet, vh: Array) -> NDArray[np.bool_]:
    """Items of a ``f <= t`` group whose value is within round-off of their bound over
    their whole box: ``-delta <= lo`` and ``hi <= delta`` (``vh``: the upper bound of
    ``f - t``, ``ev.lo``: the lower bound of ``f``; ``delta = FLAT_ROUNDOFF |t|``).

    Both bounds are rigorous, so on the box ``|f - t| <= delta``: the constraint holds
    there to within ``delta`` of its bound, the round-off of the bound itself, and the
    item is decided met (docs/derivation.md section 12, "Flat items").  Only an item whose
    enclosure is that narrow qualifies: one whose value changes over the box by more
    than ``2 delta`` never does, so the rule leaves every other answer as it was.
    """
    shift = s.shift[s.tg]
    delta = FLAT_ROUNDOFF * np.abs(shift)
    with np.errstate(invalid="ignore"):
        out: NDArray[np.bool_] = (
            (s.group[s.tg] == 0) & (vh <= delta) & (down(ev.lo - shift) >= -delta) & (delta > 0)
        )
    return out


def _max_at(n: int, idx: NDArray[np.int64], values: Array, init: float) -> Array:
    out = np.full(n, init)
    np.maximum.at(out, idx, values)
    return out


def _min_at(n: int, idx: NDArray[np.int64], values: Array, init: float) -> Array:
    out = np.full(n, init)
    np.minimum.at(out, idx, values)
    return out


@dataclass
class _Graph:
    """Boxes where ``h`` is strictly monotone along ``axis`` (0: R1, 1: r1)."""

    boxes: Array  #: (n, 4)
    axis: NDArray[np.int64]
    increasing: NDArray[np.bool_]
    lines: NDArray[np.int64]  #: sample lines across each box (>= 1 interval)
    slope: Array  #: (n, 2) enclosure of d(axis coordinate) / d(other coordinate)
    legs: NDArray[np.bool_]  #: (n, robot legs) the legs whose items are left in the box
    #: per box and leg of the plane, the pieces whose items are left (the working set)
    pairs: Pairs


def _subdivide(
    problem: Problem,
    key: Key,
    which: Sequence[int],
    tol: float,
    stats: ContourStats,
    report: Callable[[float, str], None],
    bounds: tuple[float, float, float, float],
    is_box_piece: NDArray[np.bool_],
) -> tuple[Array, _Graph, Array]:
    """Inner boxes, graph boxes, small (undecided) boxes of one plane's ``bounds``.

    ``is_box_piece``: per piece of the workspace, whether it is a box.
    """
    sets, thr = _item_sets(problem, key, which)
    is_stroke = [bool(len(s.group)) and bool(np.all(s.group > 0)) for s in sets]
    geo = _Legs.of(problem)
    n_groups = len(thr)
    two = np.zeros(n_groups, bool)
    two[1:] = True  # stroke groups have two sides; group 0 one (side 1 stays 0)
    nodes = np.array([bounds], float)
    F = np.full((1, n_groups, 2), -np.inf)
    F[:, ~two, 1] = 0.0
    shift_g = np.zeros((1, n_groups, 2))  # h(d) = g . (d - c) per node and group
    shift_c = np.zeros((1, n_groups, 2))
    closed = np.zeros((1, n_groups), bool)
    inner: list[Array] = []
    small: list[Array] = []
    g_boxes: list[Array] = []
    g_axis: list[NDArray[np.int64]] = []
    g_inc: list[NDArray[np.bool_]] = []
    g_lines: list[NDArray[np.int64]] = []
    g_slope: list[Array] = []
    g_legs: list[NDArray[np.bool_]] = []
    g_pairs: list[Pairs] = []
    n_legs = problem.robot.legs
    plane_legs = list(problem.legs_of(key))
    leg_pos = np.full(n_legs, -1, np.int64)
    leg_pos[plane_legs] = np.arange(len(plane_legs))
    total = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    decided = 0.0
    caps = [max(64, 4 * len(s.model.targets)) for s in sets]
    small_side = 0.5 * tol
    chord = 0.5 * tol

    def area(b: Array) -> float:
        return float(np.sum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])))

    # Frontiers of boxes (and their items), taken last in, first out; one holding more
    # than ITEM_LIMIT items is first cut in two by its boxes, which are independent:
    # a round's memory is bounded whatever the moves times the boxes open.
    stack = [(0, nodes, F, shift_g, shift_c, closed, [(s.tg, s.lo, s.hi, s.node) for s in sets])]
    while stack:
        depth, nodes, F, shift_g, shift_c, closed, items = stack.pop()
        for s, (tg_, lo_, hi_, nd_) in zip(sets, items, strict=True):
            s.tg, s.lo, s.hi, s.node = tg_, lo_, hi_, nd_
        if not len(nodes):
            continue
        if sum(len(it[0]) for it in items) > ITEM_LIMIT and len(nodes) > 1:
            half = np.arange(len(nodes)) < len(nodes) // 2
            for part in (~half, half):  # the first half is taken first
                renumber = np.cumsum(part) - 1
                cut = []
                for tg_, lo_, hi_, nd_ in items:
                    m = part[nd_]
                    cut.append((tg_[m], lo_[m], hi_[m], renumber[nd_[m]]))
                stack.append(
                    (depth, nodes[part], F[part], shift_g[part], shift_c[part], closed[part], cut)
                )
            stats.extra["frontier_cuts"] = stats.extra.get("frontier_cuts", 0) + 1
            continue
        depth += 1
        stats.rounds = max(stats.rounds, depth)
        if depth > MAX_ROUNDS:
            raise UnsupportedError(
                "certified contour: the subdivision did not finish within "
                f"{MAX_ROUNDS} rounds (a tolerance too fine for this problem?)"
            )
        N = len(nodes)
        evs = []
        U = F.copy()
        G = np.full((N, n_groups, 2), -np.inf)
        G[:, ~two, 1] = 0.0
        raws = []
        for s in sets:
            s.lo[:, 0], s.hi[:, 0] = nodes[s.node, 0], nodes[s.node, 2]
            s.lo[:, 1], s.hi[:, 1] = nodes[s.node, 1], nodes[s.node, 3]
            ev = s.model.evaluate(s.tg, s.lo, s.hi)
            stats.evaluations += len(s.tg)
            raws.append(ev)
        # The shift of each stroke group (see _shifted): set anew where nothing was
        # dropped yet (F = -inf on both sides), else kept (F was bounded with it).
        fresh = np.all(F == -np.inf, axis=2) & two[None, :]
        if fresh.any():
            best = np.full((N, n_groups, 2), -np.inf)
            pick = np.zeros((N, n_groups, 2, 2))
            for s, ev in zip(sets, raws, strict=True):
                g, sd = s.group[s.tg], s.side[s.tg]
                flat = (s.node * n_groups + g) * 2 + sd
                top = _max_at(N * n_groups * 2, flat, ev.mid_lo, -np.inf)
                at_top = ev.mid_lo >= top[flat]
                gm = 0.5 * (ev.grad_lo[:, :2] + ev.grad_hi[:, :2])
                for c in (0, 1):
                    pick.reshape(-1, 2)[flat[at_top], c] = gm[at_top, c]
                best = np.maximum(best, top.reshape(best.shape))
            ok = np.isfinite(best).all(axis=2) & fresh
            vec = 0.5 * (pick[:, :, 0, :] - pick[:, :, 1, :])
            shift_g = np.where(ok[..., None], vec, shift_g)
            centre = np.stack(
                [0.5 * (nodes[:, 0] + nodes[:, 2]), 0.5 * (nodes[:, 1] + nodes[:, 3])], 1
            )
            shift_c = np.where(ok[..., None], centre[:, None, :], shift_c)
        for s, ev in zip(sets, raws, strict=True):
            g, sd = s.group[s.tg], s.side[s.tg]
            sigma = np.where(sd == 0, 1.0, -1.0)
            vh, vl, glo, ghi = _shifted(
                ev, s.lo, s.hi, sigma, shift_g[s.node, g], shift_c[s.node, g]
            )
            vh = up(vh - s.shift[s.tg])
            vl = down(vl - s.shift[s.tg])
            met = _flat_items(ev, s, vh)
            if met.any():
                # Met on the whole box to round-off: out of every test, as a closed item.
                vh = np.where(met, -np.inf, vh)
                vl = np.where(met, -np.inf, vl)
                stats.extra["flat"] = stats.extra.get("flat", 0) + int(met.sum())
            flat = (s.node * n_groups + g) * 2 + sd
            U = np.maximum(U, _max_at(N * n_groups * 2, flat, vh, -np.inf).reshape(U.shape))
            G = np.maximum(G, _max_at(N * n_groups * 2, flat, vl, -np.inf).reshape(G.shape))
            evs.append((vh, glo, ghi, g, sd, flat))
        with np.errstate(invalid="ignore"):
            closing = up(U[:, :, 0] + U[:, :, 1]) <= thr[None, :]
            closed = closed | closing
            outer_g = (down(G[:, :, 0] + G[:, :, 1]) > thr[None, :]) & ~closed
        outer = outer_g.any(axis=1)
        is_inner = closed.all(axis=1) & ~outer
        is_inner |= _no_item_left(sets, evs, closed, U, G, thr, n_groups, N) & ~outer
        stats.outer += int(outer.sum())
        stats.inner += int(is_inner.sum())
        decided += area(nodes[outer]) + area(nodes[is_inner])
        inner.append(nodes[is_inner])
        alive = ~outer & ~is_inner

        # Drop the items that cannot change the sign of h in their box.
        hull = np.stack(
            [np.full((N, 2), np.inf), np.full((N, 2), -np.inf)]
        )  # (lo/hi, node, coord) of the union over groups of the side sums
        side_lo = np.full((N, n_groups, 2, 2), np.inf)
        side_hi = np.full((N, n_groups, 2, 2), -np.inf)
        side_lo[:, ~two, 1, :] = 0.0
        side_hi[:, ~two, 1, :] = 0.0
        counts = np.zeros(N, np.int64)
        live_legs = np.zeros((N, n_legs), bool)
        kept: list[NDArray[np.bool_]] = []
        for si, (s, ev, (vh, glo, ghi, g, sd, flat)) in enumerate(
            zip(sets, raws, evs, strict=True)
        ):
            nd = s.node
            other = U[nd, g, 1 - sd]
            with np.errstate(invalid="ignore"):
                reach = up(vh + other) >= thr[g]
            dominated = vh < G[nd, g, sd]
            keep = alive[nd] & ~closed[nd, g] & reach & ~dominated
            if POINTWISE:
                # Never the argmax at any design of the box: dropped, F unchanged (an
                # argmax is kept or cannot reach, so U over the kept items still bounds
                # the side wherever h >= 0; docs/derivation.md section 12).
                below = _pointwise_dominated(ev, s, flat, N * n_groups * 2, keep)
                stats.extra["pointwise"] = stats.extra.get("pointwise", 0) + int(below.sum())
                keep &= ~below
            if POINTWISE and is_stroke[si]:
                below = _stroke_dominated(geo, s, ev, nodes, flat, N * n_groups * 2, keep)
                stats.extra["stroke_exact"] = stats.extra.get("stroke_exact", 0) + int(below.sum())
                keep &= ~below
            # A dominated item raises F (its value stays a bound of its side).
            drop = alive[nd] & dominated & ~closed[nd, g]
            if drop.any():
                fl = (nd[drop] * n_groups + g[drop]) * 2 + sd[drop]
                F = np.maximum(F, _max_at(N * n_groups * 2, fl, vh[drop], -np.inf).reshape(F.shape))
            kept.append(keep)
            np.logical_or.at(live_legs, (nd[keep], s.model.targets.leg[s.tg[keep]]), True)
            for c in (0, 1):
                fl = (nd[keep] * n_groups + g[keep]) * 2 + sd[keep]
                side_lo[..., c] = np.minimum(
                    side_lo[..., c],
                    _min_at(N * n_groups * 2, fl, glo[keep, c], np.inf).reshape(N, n_groups, 2),
                )
                side_hi[..., c] = np.maximum(
                    side_hi[..., c],
                    _max_at(N * n_groups * 2, fl, ghi[keep, c], -np.inf).reshape(N, n_groups, 2),
                )
            counts += np.bincount(nd[keep], minlength=N)
        with np.errstate(invalid="ignore"):
            sum_lo = down(side_lo[:, :, 0, :] + side_lo[:, :, 1, :])  # (N, groups, coord)
            sum_hi = up(side_hi[:, :, 0, :] + side_hi[:, :, 1, :])
        live = ~closed & np.isfinite(sum_lo[..., 0])  # groups with items left
        for c in (0, 1):
            hull[0, :, c] = np.where(live, sum_lo[..., c], np.inf).min(axis=1)
            hull[1, :, c] = np.where(live, sum_hi[..., c], -np.inf).max(axis=1)
        graph, axis, inc, lines, slope, _ = _graph_axes(hull[0], hull[1], nodes, alive, chord)
        if graph.any():
            g_boxes.append(nodes[graph])
            g_axis.append(axis[graph])
            g_inc.append(inc[graph])
            g_lines.append(lines[graph])
            g_slope.append(slope[graph])
            g_legs.append(live_legs[graph])
            # The working set of each graph box: the (leg, piece) of its kept items.
            gi = np.full(N, -1, np.int64)
            gi[graph] = np.arange(int(graph.sum()))
            t_box, t_leg, t_pc = [], [], []
            for s, keep in zip(sets, kept, strict=True):
                m = keep & graph[s.node]
                t_box.append(gi[s.node[m]])
                t_leg.append(leg_pos[s.model.targets.leg[s.tg[m]]])
                t_pc.append(s.model.targets.piece[s.tg[m]])
            g_pairs.append(
                Pairs.build(
                    int(graph.sum()),
                    len(plane_legs),
                    np.concatenate(t_box),
                    np.concatenate(t_leg),
                    np.concatenate(t_pc),
                    is_box_piece,
                )
            )
            stats.graph += int(graph.sum())
            decided += area(nodes[graph])
        widths = np.maximum(nodes[:, 2] - nodes[:, 0], nodes[:, 3] - nodes[:, 1])
        undecided = alive & ~graph
        wants_pose = np.zeros(N, bool)
        splits = []
        for s, keep, (_vh, glo, ghi, _g, _sd, _flat), cap in zip(
            sets, kept, evs, caps, strict=True
        ):
            sel = keep & undecided[s.node]
            lo, hi = s.lo[sel], s.hi[sel]
            gl, gh = glo[sel], ghi[sel]
            collapse(lo, hi, gl, gh, POSE)
            cw = contributions(lo, hi, gl, gh, POSE)
            cx = np.maximum(contributions(lo, hi, gl, gh, DESIGN), 0.0).sum(axis=1)
            top = cw.max(axis=1, initial=-np.inf)
            # Both unbounded (a sliding leg's pose box holding the edge of reach for
            # some design of the box, where the rail speed has no bound): split the
            # pose, which separates the poses out of reach from those in it.
            both_inf = np.isinf(top) & np.isinf(cx) if SPLIT_UNBOUNDED_POSE else False
            ps = ((top > cx) | both_inf) & (counts[s.node[sel]] < cap)
            wants_pose |= np.bincount(s.node[sel][ps], minlength=N) > 0
            splits.append((sel, lo, hi, gl, gh, cw, ps))
        tiny = undecided & ~wants_pose & (widths <= small_side)
        if tiny.any():
            small.append(nodes[tiny])
            stats.small += int(tiny.sum())
            decided += area(nodes[tiny])
        split_node = undecided & ~wants_pose & ~tiny
        wants_pose &= undecided & ~tiny
        new_nodes = None
        for s, (sel, lo, hi, gl, gh, cw, ps) in zip(sets, splits, strict=True):
            nd = s.node[sel]
            step = advance(nodes, s.tg[sel], lo, hi, gl, gh, cw, nd, ps, wants_pose, split_node)
            s.tg, s.lo, s.hi, s.node = step.tg, step.lo, step.hi, step.node
            new_nodes = step
        if new_nodes is None:  # pragma: no cover - there is always one item set
            continue
        staying, split = new_nodes.staying, new_nodes.split
        F = np.concatenate([F[staying], np.repeat(F[split], 2, axis=0)])
        shift_g = np.concatenate([shift_g[staying], np.repeat(shift_g[split], 2, axis=0)])
        shift_c = np.concatenate([shift_c[staying], np.repeat(shift_c[split], 2, axis=0)])
        closed = np.concatenate([closed[staying], np.repeat(closed[split], 2, axis=0)])
        nodes = new_nodes.nodes
        stack.append(
            (depth, nodes, F, shift_g, shift_c, closed, [(s.tg, s.lo, s.hi, s.node) for s in sets])
        )
        open_boxes = sum(len(f[1]) for f in stack)
        report(min(1.0, decided / total), f"{open_boxes} boxes open")
    cat = np.concatenate
    graphs = _Graph(
        cat(g_boxes) if g_boxes else np.zeros((0, 4)),
        cat(g_axis) if g_axis else np.zeros(0, np.int64),
        cat(g_inc) if g_inc else np.zeros(0, bool),
        cat(g_lines) if g_lines else np.zeros(0, np.int64),
        cat(g_slope) if g_slope else np.zeros((0, 2)),
        cat(g_legs) if g_legs else np.zeros((0, n_legs), bool),
        Pairs.concatenate(g_pairs, len(plane_legs)),
    )
    return (
        cat(inner) if inner else np.zeros((0, 4)),
        graphs,
        cat(small) if small else np.zeros((0, 4)),
    )


def _graph_axes(
    hlo: Array,
    hhi: Array,
    nodes: Array,
    alive: NDArray[np.bool_],
    chord: float,
    max_lines: int = MAX_LINES,
) -> tuple[
    NDArray[np.bool_], NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64], Array, Array
]:
    """Which of the boxes ``nodes`` (N, 4) ``alive`` are graphs of the boundary, from the
    hull ``[hlo, hhi]`` (N, 2) of ``h``'s difference quotients: where it excludes 0 in
    coordinate ``c``, ``h`` is strictly monotone along it and the boundary is a graph
    over the other coordinate, with slopes ``d c / d other`` in ``[s_lo, s_hi]``; the
    axis kept is the one needing the fewest sample lines (at most ``max_lines``)
    for chords within ``chord``.

    Returns ``graph``, ``axis``, ``increasing``, ``lines``, ``slope`` (N, 2) and
    ``rate`` (a lower bound of ``|dh / d axis|`` on the box).
    """
    N = len(nodes)
    graph = np.zeros(N, bool)
    axis = np.zeros(N, np.int64)
    inc = np.zeros(N, bool)
    lines = np.zeros(N, np.int64)
    fewest = np.full(N, np.inf)
    slope = np.zeros((N, 2))
    rate = np.zeros(N)
    for c in (0, 1):
        pos = hlo[:, c] > 0
        neg = hhi[:, c] < 0
        mono = alive & (pos | neg)
        if not mono.any():
            continue
        o = 1 - c
        with np.errstate(invalid="ignore", divide="ignore"):
            # slope of the graph: d(coord c)/d(coord o) = -h_o / h_c
            a_lo = np.where(pos, hlo[:, c], -hhi[:, c])
            a_hi = np.where(pos, hhi[:, c], -hlo[:, c])
            b_lo = np.where(pos, hlo[:, o], -hhi[:, o])
            b_hi = np.where(pos, hhi[:, o], -hlo[:, o])
            cands = np.stack([b_lo / a_lo, b_lo / a_hi, b_hi / a_lo, b_hi / a_hi])
            s_lo = -cands.max(axis=0)
            s_hi = -cands.min(axis=0)
            width = np.where(np.isfinite(s_hi - s_lo), s_hi - s_lo, np.inf)
            extent = nodes[:, 2 + o] - nodes[:, o]
            need = np.ceil(width * extent / (4.0 * chord))
        ok = mono & (need <= max_lines) & (need < fewest)
        fewest = np.where(ok, need, fewest)
        graph |= ok
        axis[ok] = c
        inc[ok] = pos[ok]
        lines[ok] = np.maximum(need[ok], 1).astype(np.int64)
        slope[ok, 0], slope[ok, 1] = s_lo[ok], s_hi[ok]
        rate[ok] = a_lo[ok]
    return graph, axis, inc, lines, slope, rate


# --- the curves -------------------------------------------------------------------


def quarters(boxes: Array) -> Array:
    """Each box ``(x0, y0, x1, y1)`` of ``boxes`` (N, 4) cut in four at its centre: (4N, 4),
    a box's four children in a row (lower left, lower right, upper left, upper right)."""
    x0, y0, x1, y1 = boxes.T
    xm, ym = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    out: Array = np.stack(
        [
            np.column_stack([x0, y0, xm, ym]),
            np.column_stack([xm, y0, x1, ym]),
            np.column_stack([x0, ym, xm, y1]),
            np.column_stack([xm, ym, x1, y1]),
        ],
        axis=1,
    ).reshape(-1, 4)
    return out


def _roots(
    slack: Callable[[Array, Array, NDArray[np.int64]], Array],
    owner: NDArray[np.int64],
    a: Array,
    b: Array,
    t: Array,
    axis: NDArray[np.int64],
    inc: NDArray[np.bool_],
    accuracy: float,
    stats: ContourStats,
    local: bool = False,
) -> Array:
    """On each line (coordinate ``axis`` from ``a`` to ``b``, the other one ``t``), the
    end of the feasible part: the root of the monotone slack, or an end.

    ``local``: the next estimate is the secant of the last two points about the
    estimate (a slope measured ``0.8 accuracy`` wide, near the root: Newton's step,
    nearly), where it falls strictly inside the bracket, instead of Illinois' from
    the bracket's ends; every sixth step still bisects, and the bracket still holds
    the change of sign.

    For an increasing slack the feasible part is ``[a, root]`` (``root = a``: none;
    ``b``: all); for a decreasing one ``[root, b]``.  Bisection to ``accuracy``.
    """

    def at(x: Array, sel: NDArray[np.intp]) -> Array:
        R1 = np.where(axis[sel] == 0, x, t[sel])
        r1 = np.where(axis[sel] == 0, t[sel], x)
        stats.slack_points += len(sel)
        return slack(R1, r1, owner[sel])

    every = np.arange(len(a))
    fa = at(a, every)
    fb = at(b, every)
    # Increasing: f(a) >= 0 means nothing feasible (root a); f(b) <= 0 all (root b).
    root = np.where(inc, np.where(fa >= 0, a, b), np.where(fb >= 0, b, a))
    sign_change = np.where(inc, (fa < 0) & (fb > 0), (fa > 0) & (fb < 0))
    # Illinois (regula falsi, the retained end's value halved when it is kept
    # twice), with a bisection every third step: the bracket always holds the
    # change of sign, and the loop ends when it is at most ``accuracy`` wide.
    lo, hi = a.copy(), b.copy()
    flo, fhi = fa.copy(), fb.copy()
    side = np.zeros(len(a), np.int8)  # which end was kept last: -1 lo, +1 hi
    act = np.flatnonzero(sign_change)
    near = np.full(len(a), np.nan)  # local: the last pair's secant estimate
    step = 0
    while len(act):
        step += 1
        l, h, fl, fh = lo[act], hi[act], flo[act], fhi[act]
        with np.errstate(invalid="ignore", divide="ignore"):
            x = h - fh * (h - l) / (fh - fl)
        if local:
            xn = near[act]
            x = np.where(np.isfinite(xn) & (xn > l) & (xn < h), xn, x)
        w = h - l
        bad = ~np.isfinite(x) | (x <= l) | (x >= h) | (step % 6 == 0)
        x = np.where(bad, 0.5 * (l + h), x)
        # Two points about the estimate: once it is within 0.4 accuracy of the
        # root, they bracket it and the loop ends for that line.
        d = np.minimum(0.4 * accuracy, 0.25 * w)
        xm = np.clip(x - d, l, h)
        xp = np.clip(x + d, l, h)
        both = at(np.concatenate([xm, xp]), np.concatenate([act, act]))
        fm, fp = both[: len(act)], both[len(act) :]
        if local:
            with np.errstate(invalid="ignore", divide="ignore"):
                near[act] = xm - fm * (xp - xm) / (fp - fm)
        up_m = np.where(inc[act], fm < 0, fm > 0)  # the change is above xm
        up_p = np.where(inc[act], fp < 0, fp > 0)
        kept = side[act]
        # [lo, xm], [xm, xp] or [xp, hi]
        nl = np.where(up_p, xp, np.where(up_m, xm, l))
        nfl = np.where(up_p, fp, np.where(up_m, fm, fl))
        nh = np.where(~up_m, xm, np.where(~up_p, xp, h))
        nfh = np.where(~up_m, fm, np.where(~up_p, fp, fh))
        moved_lo = up_m & up_p  # lo moved, hi kept
        moved_hi = ~up_m  # hi moved, lo kept
        nfh = np.where(moved_lo & (kept == 1), 0.5 * nfh, nfh)
        nfl = np.where(moved_hi & (kept == -1), 0.5 * nfl, nfl)
        lo[act], flo[act], hi[act], fhi[act] = nl, nfl, nh, nfh
        side[act] = np.where(moved_lo, 1, np.where(moved_hi, -1, 0))
        act = act[(hi[act] - lo[act]) > accuracy]
    root = np.where(sign_change, 0.5 * (lo + hi), root)
    return root


def _predicted_roots(
    slack: Callable[[Array, Array, NDArray[np.int64]], Array],
    owner: NDArray[np.int64],
    a: Array,
    b: Array,
    t: Array,
    axis: NDArray[np.int64],
    inc: NDArray[np.bool_],
    accuracy: float,
    stats: ContourStats,
    step: int,
) -> Array:
    """:func:`_roots` on the sample lines of graph boxes (``owner`` in runs, each box's
    lines in order of ``t``), most of them from their neighbours' roots.

    The lines ``k = 0, step, 2 step, ...`` and each box's last one are solved by
    :func:`_roots`; then, halving the step, each line between two solved lines whose
    roots are inside the box is tried at two points ``accuracy / 2`` either side of
    the roots' linear interpolation: where the slack changes sign between them (the
    root is there: the slack is monotone along the line, the same test as
    :func:`_roots`'), the root is their secant's point, within ``accuracy`` of any
    point of the bracket (:func:`_roots` stops at a bracket that wide).  The lines
    missed, or next to a root at a side of the box, are solved by :func:`_roots`.
    The neighbours only guess: every root kept is bracketed by the slack's own signs.
    ``stats.extra``: ``guesses`` (lines tried), ``guesses_missed`` (then solved).
    """
    n = len(owner)
    root = np.full(n, np.nan)
    if not n:
        return root
    head = np.ones(n, bool)
    head[1:] = owner[1:] != owner[:-1]
    first = np.flatnonzero(head)
    run = np.diff(np.append(first, n))
    start = np.repeat(first, run)
    k = np.arange(n) - start
    last = np.repeat(run - 1, run)
    solved = (k % step == 0) | (k == last)

    def full(sel: NDArray[np.intp]) -> None:
        root[sel] = _roots(
            slack,
            owner[sel],
            a[sel],
            b[sel],
            t[sel],
            axis[sel],
            inc[sel],
            accuracy,
            stats,
            LOCAL,
        )

    full(np.flatnonzero(solved))
    d = 0.5 * accuracy
    s = step // 2
    while s >= 1:
        mine = np.flatnonzero(~solved & (k % (2 * s) == s))
        stats.extra["guesses"] = stats.extra.get("guesses", 0) + len(mine)
        left = mine - s
        right = start[mine] + np.minimum(k[mine] + s, last[mine])
        rl, rr = root[left], root[right]
        am, bm = a[mine], b[mine]
        inside = (rl > am) & (rl < bm) & (rr > am) & (rr < bm)
        with np.errstate(invalid="ignore", divide="ignore"):
            guess = rl + (rr - rl) * (t[mine] - t[left]) / (t[right] - t[left])
        xm, xp = guess - d, guess + d
        inside &= np.isfinite(guess) & (xm > am) & (xp < bm)
        try_ = mine[inside]
        xm, xp = xm[inside], xp[inside]
        if len(try_):
            x = np.concatenate([xm, xp])
            both = np.concatenate([try_, try_])
            R1 = np.where(axis[both] == 0, x, t[both])
            r1 = np.where(axis[both] == 0, t[both], x)
            stats.slack_points += len(both)
            f = slack(R1, r1, owner[both])
            fm, fp = f[: len(try_)], f[len(try_) :]
            up = inc[try_]
            hit = np.where(up, (fm < 0) & ~(fp < 0), (fm > 0) & ~(fp > 0))
            with np.errstate(invalid="ignore", divide="ignore"):
                x = xm - fm * (xp - xm) / (fp - fm)
            x = np.where(np.isfinite(x), np.clip(x, xm, xp), 0.5 * (xm + xp))
            root[try_[hit]] = x[hit]
            miss = np.concatenate([mine[~inside], try_[~hit]])
        else:
            miss = mine
        if len(miss):
            stats.extra["guesses_missed"] = stats.extra.get("guesses_missed", 0) + len(miss)
            full(np.sort(miss))
        solved[mine] = True
        s //= 2
    return root


def _side_crossing(
    slack: Callable[[Array, Array, NDArray[np.int64]], Array],
    owner: NDArray[np.int64],
    c: Array,
    t0: Array,
    t1: Array,
    axis: NDArray[np.int64],
    beyond_at_t0: NDArray[np.bool_],
    accuracy: float,
    stats: ContourStats,
) -> Array:
    """Where the curve crosses the side ``coordinate axis = c`` between ``t0`` and ``t1``.

    The side's points at ``t0`` (if ``beyond_at_t0``, else at ``t1``) are on the
    side where the curve lies beyond it; the feasibility of the side's points
    changes once between (the curve is strictly monotone): bisection on that
    change, to ``accuracy``.
    """
    lo, hi = t0.copy(), t1.copy()
    f_lo = slack(np.where(axis == 0, c, lo), np.where(axis == 0, lo, c), owner) <= 0
    stats.slack_points += len(c)
    act = np.arange(len(c))
    while len(act):
        mid = 0.5 * (lo[act] + hi[act])
        R1 = np.where(axis[act] == 0, c[act], mid)
        r1 = np.where(axis[act] == 0, mid, c[act])
        f = slack(R1, r1, owner[act]) <= 0
        stats.slack_points += len(act)
        left = f == f_lo[act]  # the change is above mid
        lo[act] = np.where(left, mid, lo[act])
        hi[act] = np.where(left, hi[act], mid)
        act = act[(hi[act] - lo[act]) > accuracy]
    del beyond_at_t0
    return 0.5 * (lo + hi)


def _graph_polygons(
    g: _Graph,
    slack: Callable[[Array, Array, NDArray[np.int64]], Array],
    tol: float,
    stats: ContourStats,
    predict: int = 0,
    root_share: float = ROOT_SHARE,
) -> list[BaseGeometry]:
    """The feasible polygon of every graph box (empty ones left out).

    Each box gets ``lines + 1`` sample lines across it (both edges included),
    each carrying the root of the slack (or the end of the box it is clamped
    to).  A chord between two samples is within ``(s_hi - s_lo) * spacing / 4
    + root accuracy`` of the curve if the curve cannot leave the box between
    them: both roots strictly inside, and the cones of slopes ``[s_lo, s_hi]``
    from each one stay inside the box over the chord.  A chord failing that is
    cut into more chords, bounded with the slopes ``[s_lo, s_hi]`` and ``0``
    (the clamped curve's slope along the box's side), which always holds.

    ``root_share``: the roots' accuracy as a share of ``tol`` (the chords take 0.5).

    ``predict``: 0, every line's root by :func:`_roots`; else the coarse step of
    :func:`_predicted_roots` (the other lines tried at their neighbours' interpolation
    first: two slack points a line where it holds the root, instead of six or so).
    """
    if not len(g.boxes):
        return []
    acc = root_share * tol
    n_box = len(g.boxes)
    o_lo = np.where(g.axis == 1, g.boxes[:, 0], g.boxes[:, 1])  # the other coordinate
    o_hi = np.where(g.axis == 1, g.boxes[:, 2], g.boxes[:, 3])
    c_lo = np.where(g.axis == 0, g.boxes[:, 0], g.boxes[:, 1])  # the graph's coordinate
    c_hi = np.where(g.axis == 0, g.boxes[:, 2], g.boxes[:, 3])

    masked = slack

    def solve(owner: NDArray[np.int64], t: Array) -> Array:
        stats.lines += len(owner)
        if predict:
            return _predicted_roots(
                masked,
                owner,
                c_lo[owner],
                c_hi[owner],
                t,
                g.axis[owner],
                g.increasing[owner],
                acc,
                stats,
                predict,
            )
        return _roots(
            masked,
            owner,
            c_lo[owner],
            c_hi[owner],
            t,
            g.axis[owner],
            g.increasing[owner],
            acc,
            stats,
        )

    counts = g.lines + 1
    owner = np.repeat(np.arange(n_box), counts)
    k = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    frac = k / np.repeat(g.lines, counts)
    t = np.where(frac >= 1.0, o_hi[owner], o_lo[owner] + frac * (o_hi[owner] - o_lo[owner]))
    root = solve(owner, t)
    # Where the slope interval excludes 0 the curve is strictly monotone: it meets
    # each side of the box (c = c_lo, c = c_hi) at most once, so the samples
    # clamped to a side are a prefix or a suffix.  On a chord from a clamped
    # sample to one that is not clamped to the same side, the crossing of that
    # side is located (one sign change of the slack along the side) and added:
    # between samples the clamped part is then exact and the rest is a graph
    # inside the box with slopes in the interval.  Where the interval holds 0 it
    # bounds the clamped curve's slope as it is.
    same = owner[1:] == owner[:-1]
    i0 = np.flatnonzero(same)
    i1 = i0 + 1
    b = owner[i0]
    strict = (g.slope[b, 0] > 0) | (g.slope[b, 1] < 0)
    at_lo = root <= c_lo[owner]
    at_hi = root >= c_hi[owner]
    new_owner: list[NDArray[np.int64]] = []
    new_t: list[Array] = []
    new_root: list[Array] = []
    for at, side in ((at_lo, c_lo), (at_hi, c_hi)):
        cross = strict & (at[i0] != at[i1])
        if not cross.any():
            continue
        k0, k1 = i0[cross], i1[cross]
        own = owner[k0]
        # Along the side c = side[own], from t[k0] to t[k1]: the sample clamped to
        # the side is where the curve is beyond it.
        tc = _side_crossing(masked, own, side[own], t[k0], t[k1], g.axis[own], at[k0], acc, stats)
        new_owner.append(own)
        new_t.append(tc)
        new_root.append(side[own])
        stats.extra["side_crossings"] = stats.extra.get("side_crossings", 0) + len(own)
    if new_owner:
        owner = np.concatenate([owner, *new_owner])
        t = np.concatenate([t, *new_t])
        root = np.concatenate([root, *new_root])
        order = np.lexsort((t, owner))
        owner, t, root = owner[order], t[order], root[order]
    # Rings: the roots in order of t, then back along the box's far side.
    counts = np.bincount(owner, minlength=n_box)
    first = np.cumsum(counts) - counts
    far = np.where(g.increasing, c_lo, c_hi)
    # A box is empty when every root is at its far side.
    every_far = np.minimum.reduceat(
        np.where(g.increasing[owner], root <= far[owner], root >= far[owner]), first
    )
    keep_box = ~every_far.astype(bool)
    polys: list[BaseGeometry] = []
    ring_c: list[Array] = []
    ring_t: list[Array] = []
    ring_id: list[NDArray[np.int64]] = []
    for_box = np.flatnonzero(keep_box)
    sel = keep_box[owner]
    c_pts, t_pts, id_pts = root[sel], t[sel], owner[sel]
    ring_c.append(c_pts)
    ring_t.append(t_pts)
    ring_id.append(id_pts)
    # The two corners on the far side: at the last t, then at the first.
    ring_c.append(far[for_box])
    ring_t.append(o_hi[for_box])
    ring_id.append(for_box)
    ring_c.append(far[for_box])
    ring_t.append(o_lo[for_box])
    ring_id.append(for_box)
    cc = np.concatenate(ring_c)
    tt = np.concatenate(ring_t)
    ids = np.concatenate(ring_id)
    # Sort by box; inside a box the roots (in order), then the two corners.
    rank = np.concatenate(
        [np.arange(len(c_pts)), np.full(len(for_box), 1 << 40), np.full(len(for_box), 1 << 41)]
    )
    order = np.lexsort((rank, ids))
    cc, tt, ids = cc[order], tt[order], ids[order]
    ax = g.axis[ids]
    xy = np.column_stack([np.where(ax == 0, cc, tt), np.where(ax == 0, tt, cc)])
    if not len(ids):
        return polys
    _, dense = np.unique(ids, return_inverse=True)
    rings = shapely.linearrings(xy, indices=dense)
    out = shapely.polygons(rings)
    valid = shapely.is_valid(out)
    if not valid.all():
        out[~valid] = shapely.make_valid(out[~valid])
    out = out[shapely.area(out) > 0]
    return list(out)


def _without_thin(region: BaseGeometry, tol: float) -> BaseGeometry:
    """Drop parts and holes of inradius below ``tol / 4`` (they vanish under a
    negative buffer): the promise allows it, and round-off leaves such slivers
    where two boxes' crossings of a shared edge differ by the root accuracy."""
    parts = []
    for p in shapely.get_parts(region):
        if p.geom_type != "Polygon" or p.buffer(-tol / 4).is_empty:
            continue
        holes = [h for h in p.interiors if not shapely.Polygon(h).buffer(-tol / 4).is_empty]
        parts.append(shapely.Polygon(p.exterior, holes))
    if not parts:
        return shapely.MultiPolygon()
    out = shapely.union_all(parts)
    return out


def contour_region(
    problem: Problem,
    key: Key,
    tolerance: float,
    which: Sequence[int] | None = None,
    progress: Progress | None = None,
    stats: ContourStats | None = None,
    within: tuple[float, float, float, float] | None = None,
    mask: BaseGeometry | None = None,
) -> BaseGeometry:
    """The correct region of plane ``key`` for the constraints ``which`` (default: all).

    Parameters
    ----------
    problem : Problem
    key : None or int
        The plane (``None``: shared; else the leg number from 1).
    tolerance : float
        Every boundary point within it of the true boundary (plane units).
    which : sequence of int, optional
        Indices of the constraints (each ``leg_stroke`` or ``leg_velocity``).
    within : (R1_lo, r1_lo, R1_hi, r1_hi), optional
        Only this part of the rectangle is drawn (the region outside it is
        left out): a mixed problem's conic region's bounding box.
    mask : shapely geometry, optional
        The caller intersects the answer with it (a mixed problem's conic region):
        the :attr:`~gough_design.constraints.kind.Constraint.closed_form` kinds are
        drawn, cheapest first, only where it and the kinds before leave designs
        (``closed_region``'s ``mask``), so the answer is right inside ``mask`` only.

    Returns
    -------
    shapely Polygon or MultiPolygon (empty: no design is correct).

    Examples
    --------
    >>> import dataclasses
    >>> from gough_design import demo_problem
    >>> from gough_design.constraints.leg_stroke import LegStroke
    >>> p = dataclasses.replace(demo_problem(), constraints=(LegStroke(max=0.3),))
    >>> r = contour_region(p, None, 1e-4)
    >>> r.is_valid, 0 < r.area < p.plane.area
    (True, True)
    """
    which = list(range(len(problem.constraints)) if which is None else which)
    for j in which:
        why = supports(problem, j)
        if why is not None:
            raise UnsupportedError(why)
    stats = stats if stats is not None else ContourStats()
    report = (lambda s, t: None) if progress is None else progress
    bounds = problem.plane.bounds
    if within is not None:
        bounds = (
            max(bounds[0], within[0]),
            max(bounds[1], within[1]),
            min(bounds[2], within[2]),
            min(bounds[3], within[3]),
        )
        if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
            return shapely.MultiPolygon()
    rectangle = shapely.box(*bounds)
    if not which:
        return rectangle
    closed = [j for j in which if type(problem.constraints[j]).closed_form]
    if closed:
        # Kinds that draw their own certified region (``Constraint.closed_region``):
        # intersected with the subdivision's region of the others, over its bounds.
        legs = list(problem.legs_of(key))
        region: BaseGeometry = rectangle
        rest = [j for j in which if j not in closed]
        parts = len(closed) + (1 if rest else 0)
        closed.sort(key=lambda j: type(problem.constraints[j]).region_cost)
        for n, j in enumerate(closed):
            sub = None if progress is None else progress_part(progress, n, parts)
            # Each kind is needed only where the answer can be: inside the mask and
            # the regions of the kinds before it.
            where = region if mask is None else region.intersection(mask)
            if where.is_empty:
                return shapely.MultiPolygon()
            region = region.intersection(
                problem.constraints[j].closed_region(
                    problem, legs, bounds, tolerance, sub, mask=where
                )
            )
            if region.is_empty:
                return shapely.MultiPolygon()
        if rest:
            last = None if progress is None else progress_part(progress, parts - 1, parts)
            region = region.intersection(
                contour_region(problem, key, tolerance, rest, last, stats, region.bounds)
            )
        elif progress is not None:
            progress(1.0, "done")
        return _as_polygons(shapely.make_valid(region))

    def slack(R1: Array, r1: Array, legs: NDArray[np.bool_] | None = None) -> Array:
        return pointwise_slack(problem, key, R1, r1, which, legs)

    per_piece = PieceSlack(problem, key, which)
    with quiet():
        inner, graphs, small = _subdivide(
            problem, key, which, tolerance, stats, report, bounds, per_piece.is_box
        )
    # The pointwise slack is met to the bounds' round-off, as a flat item is: the lines'
    # roots and sides see a value within delta of 0 (a slack that vanishes on an open
    # set of designs, a few ulps either side) as met.  Else a box where the slack is 0
    # over a part of its lines reads that part as violated (the root finders take
    # f >= 0 as out), by round-off: a staircase of dropped designs.
    delta = _round_off(problem, which)

    def on_box(R1: Array, r1: Array, box: NDArray[np.int64]) -> Array:
        # Each design on its graph box's working set (docs/derivation.md section 12).
        if per_piece.complete and WORKING_SET:
            out = per_piece(R1, r1, box, graphs.pairs)
        else:
            out = slack(R1, r1, graphs.legs[box])
        if delta > 0:
            out = np.where(out <= delta, np.minimum(out, 0.0) - delta, out)
        return out

    pieces: list[BaseGeometry] = list(shapely.box(*inner.T)) if len(inner) else []
    pieces += _graph_polygons(graphs, on_box, tolerance, stats, PREDICT)
    if len(small):
        centre_ok = slack(0.5 * (small[:, 0] + small[:, 2]), 0.5 * (small[:, 1] + small[:, 3]))
        stats.slack_points += len(small)
        # Met to the bounds' round-off (as ``_flat_items``): a slack that vanishes on an open
        # set is 0 there up to a few ulps of either sign.
        keep = small[centre_ok <= _round_off(problem, which)]
        pieces += list(shapely.box(*keep.T)) if len(keep) else []
    if not pieces:
        return shapely.MultiPolygon()
    region = shapely.union_all(pieces)
    region = shapely.make_valid(region.intersection(rectangle))
    region = _without_thin(region, tolerance)
    if progress is not None:
        progress(1.0, "done")
    return _as_polygons(region)


def _round_off(problem: Problem, which: Sequence[int]) -> float:
    """``FLAT_ROUNDOFF`` times the largest bound of the constraints ``which`` (of a
    ``f <= t`` kind: a stroke's slack has no such flat case)."""
    bounds = [0.0]
    for j in which:
        c = problem.constraints[j]
        if c.kind != "leg_stroke" and hasattr(c, "bound"):
            legs = problem.legs_of(None)
            bounds += [abs(float(c.bound(leg))) for leg in legs]
    return FLAT_ROUNDOFF * max(bounds)


def _as_polygons(region: BaseGeometry) -> BaseGeometry:
    """A Polygon or MultiPolygon of the region's polygons of positive area."""
    if region.is_empty:
        return shapely.MultiPolygon()
    if region.geom_type == "Polygon":
        return region
    polys = [p for p in shapely.get_parts(region) if p.geom_type == "Polygon" and p.area > 0]
    if not polys:
        return shapely.MultiPolygon()
    return shapely.MultiPolygon(polys) if len(polys) != 1 else polys[0]


def mixed_region(
    problem: Problem,
    key: Key,
    tolerance: float,
    drawn: Sequence[int],
    conic: Callable[[Problem, Progress | None], BaseGeometry],
    progress: Progress | None = None,
) -> BaseGeometry:
    """The region of a problem some of whose constraints (``drawn``) need contours.

    ``conic(problem, progress)`` draws the region of a problem of conic kinds
    only (the exact engine); the contour engine draws the others, over the
    bounding box of the conic region (the plane if there is no conic kind),
    and the two are intersected.  Both keep their promise, so the
    intersection does: its boundary lies on one of the two boundaries.
    """
    from ..progress import part

    rest = tuple(c for j, c in enumerate(problem.constraints) if j not in set(drawn))
    region: BaseGeometry = shapely.box(*problem.plane.bounds)
    first = None if progress is None else part(progress, 0, 2)
    second = None if progress is None else part(progress, 1, 2)
    if rest:
        region = conic(dataclasses.replace(problem, constraints=rest), first)
        if region.is_empty:
            return shapely.MultiPolygon()
    contour = contour_region(
        problem,
        key,
        tolerance,
        list(drawn),
        second,
        within=region.bounds,
        mask=region if rest else None,
    )
    out = shapely.make_valid(region.intersection(contour))
    polys = [p for p in shapely.get_parts(out) if p.geom_type == "Polygon" and p.area > 0]
    if progress is not None:
        progress(1.0, "done")
    if not polys:
        return shapely.MultiPolygon()
    merged = shapely.union_all(polys) if len(polys) > 1 else polys[0]
    if merged.geom_type == "Polygon":
        return merged
    return shapely.MultiPolygon([p for p in shapely.get_parts(merged) if p.geom_type == "Polygon"])


def worst_values(c: Any, problem: Problem, R1: Array, r1: Array) -> Array:
    """Per design and leg (N, legs): the exact worst value of a contour kind.

    The largest stroke (``leg_stroke``) or leg speed, twists included
    (``leg_velocity``); ``R1``, ``r1`` are (N, legs), one column per leg.
    What ``tightest`` minimises and how it judges the other constraints.
    """
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    legs = problem.robot.legs
    out = np.empty((len(R1), legs))
    with np.errstate(invalid="ignore", divide="ignore"):
        for leg in range(legs):
            out[:, leg] = c.slack(problem, leg, R1[:, leg], r1[:, leg]) + c.bound(leg)
    return out
