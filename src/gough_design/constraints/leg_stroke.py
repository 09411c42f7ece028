"""``kind = "leg_stroke"``: ``max rho_i - min rho_i <= s_i`` over the workspace, per leg.

The stroke of leg i at a design is ``S_i = max_W rho_i - min_W rho_i``, the
largest minus the smallest leg length over every pose of the workspace ``W``
(segments, boxes, trajectories; orientation ranges in the certified engine):
what an actuator catalogue gives.  The retracted length itself is free (bound
it with ``leg_length`` if it matters).  ``max`` is one bound for every leg or
one per leg.  Gough robots only (a sliding robot's legs have a fixed length;
its actuators are bounded by ``rail_stroke``).

Everything the kind needs is here, in the class :class:`LegStroke` (the
interface of :mod:`.kind`); the engines find it by its ``kind`` string.

Exact engine (``check``)
------------------------
``max rho`` and ``min rho`` over each piece have closed forms
(:func:`~.length.length_extremes`: ends or corners for the maximum; ends, the
foot of the perpendicular or the distance from ``A'`` to a box for the
minimum): the stroke is exact, with the two poses where they occur.

No exact region (``region``, ``plot``)
--------------------------------------
The boundary ``max rho - min rho = s`` is, on each pair of pieces, ``|X_a| -
|X_b| = s`` with ``X`` affine in the design: squaring twice gives a quartic
in ``(R1, r1)``, not a conic, so the exact engine (an arrangement of conics)
cannot draw it to its accuracy promise.  ``region`` and ``plot`` say so and
point to ``pave`` (:meth:`LegStroke.exact_limit`); so do ``tightest`` and
``choose``, which need an exact region.

Certified engine (``verify``)
-----------------------------
Per leg, two quantities of the ``length`` family: ``max_length`` (targets
``+rho`` on every piece) and ``min_length`` (targets ``-rho``), each enclosed
by the branch and bound in ``[lo, hi]``.  Then ``S_i`` lies in
``[lo(max) - hi(min), hi(max) - lo(min)]`` (rounded outward), and the lower
end is reached at the two witness poses.  With an explicit ``eps`` each length
is enclosed to ``eps / 2``, so the stroke is at most ``eps`` wide.

Certified engine (``pave``): the test and its proof
---------------------------------------------------
The constraint is not of the engine's form ``f(design, pose) <= t`` for every
pose, so it refines the paving of the other constraints
(:meth:`LegStroke.refine_paving`, run by ``pave`` after its main pass): outer
boxes stay outer, inner boxes are split further by the test below, and
boundary boxes become outer when the test proves it.  A shift first: for any
function ``h`` of the design, ``S(d) = max_W (rho - h(d)) - min_W (rho -
h(d))`` (the same ``h(d)`` leaves the difference unchanged).  Each box D of
designs uses ``h(d) = g . (d - c)``, with ``c`` its centre and ``g`` the mean
design gradient of ``rho`` at its best longest and shortest poses: the
design's common effect on both cancels, and only the difference of the two
gradients widens the test (without the shift, their sum did).  Any ``g`` is
sound.

For D, each leg keeps *items* ``(sign, piece, pose box B)`` with ``sign =
+1`` (the maximum side, ``phi_+ = rho - h``) or ``-1`` (the minimum side,
``phi_- = h - rho``); the pose boxes of each side cover ``W`` (they start as
the pieces' boxes and are only bisected, or collapsed by the monotonicity
test, which keeps the supremum over ``D x B``: where ``d phi / d z_j`` has
one sign over ``D x B`` the maximum over ``B`` is on that face for every
design of D; ``h`` does not depend on the pose).  From the engine's
enclosure and gradient of ``sign rho`` over ``D x B`` come ``hi``, an upper
bound of ``phi`` over ``D x B`` (the natural bound plus ``|g| . half-width``,
or the centered form with the shifted gradient, whichever is lower), and
``lo_c``, a lower bound of ``phi`` at the centre ``z_c`` of ``B`` for every
design of D (the mean-value form in the design variables, as ``pave``'s
midpoint test), all rounded outward.  Let, per side, ``U = max(F, max hi)``
and ``G = max lo_c`` over the side's items, where ``F`` is the largest
``hi`` of the items dropped so far.

* **Inner.** ``U_+ >= sup_{D x W} (rho - h)`` and ``U_- >= sup_{D x W} (h -
  rho)``, so for every design d of D, ``S(d) = max_W (rho - h(d)) - min_W
  (rho - h(d)) <= U_+ + U_-``.  If ``U_+ + U_- <= s`` (rounded up), every
  design of D meets the bound: the leg is closed for D and for every part of
  D (a supremum over a part is at most the one over D; a part's own shift
  only re-expresses ``F``, below).
* **Outer.** ``G`` is also raised by *witness poses*: on the pieces of
  fixed orientation, the exact longest and shortest poses at D's centre (the
  closed forms), each evaluated like an item's centre.  Let ``x`` be the
  pose giving ``G_+`` and ``y`` the one giving ``G_-``: both are poses of
  the workspace, fixed for all of D.  For every design d of D, ``S(d) >=
  rho(x, d) - rho(y, d) = phi_+(x, d) + phi_-(y, d) >= G_+ + G_-``.  If
  ``G_+ + G_- > s`` (rounded down), every design of D violates the bound: D
  is outer.
* **Dropping items** keeps both bounds valid.  An item with ``hi < G`` (same
  side) is dropped and ``F`` raised to its ``hi``; for any part D' of D,
  ``sup_{D' x W} phi >= lo_c(G's pose) = G > F``: the supremum over D' is
  reached in the items kept, or is at most ``F``, so ``U`` stays an upper
  bound (and adds no pessimism; ``U`` holds whatever is dropped, since
  ``F`` keeps the dropped items' ``hi``).  Parts of D inherit ``F``, the
  closed legs and the items; a part choosing its own shift ``h'`` raises
  ``F`` by ``sup_{D'} sign (h - h') = sign g . (c' - c) + |g - g'| .
  half-width(D')`` (``phi' = phi + sign (h - h')``).
* Otherwise an item that blocks the inner test (``hi + U_other > s``) and
  whose width comes more from its pose box than from D has its pose box
  bisected (at most ``max(64, 4 x targets)`` items per box); if none does, D
  is bisected across its longer side, or is a boundary box if that side is at
  most ``eps``.

Both bounds shrink to the stroke as D and the pose boxes shrink (the
supremum over ``D x W`` tends to the maximum at a design, and the centres of
the best items to its argmax), so the boundary strip narrows with ``eps``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Self

import numpy as np
from numpy.typing import NDArray

from .. import tables
from .._types import Array, Vec
from ..answers import CheckRecord, Pose
from ..errors import ProblemError
from ..problem import Problem
from ..values import reals, require_positive
from ..vocabulary import Family, Transform, Verdict
from .kind import BoundRow, Constraint, Enclosures, Rows, register
from .length import length_extremes, length_range
from .poses import as_points, leg_poses

# The certified engine (interval arithmetic, the branch and bound) is imported
# by the functions that run it: every kind's module loads with the problem
# file, and ``check`` never needs it (start-up time, bench/bench_startup.py).
if TYPE_CHECKING:
    from ..certify.models import Evaluation, Model

__all__ = ["LegStroke", "LegStrokeCheck"]


#: Why ``region`` and ``plot`` refuse the kind (the docs say it too); the exact
#: engine appends its hint to use ``verify`` or ``pave``.
NO_REGION_REASON = (
    "the leg stroke has no exact region (its boundary, max length - min length = max, "
    "is a quartic, not a conic)"
)


class LegStrokeCheck(CheckRecord):
    """``leg_stroke``: the leg with the largest stroke (over its bound), and every leg's."""

    max_stroke: float
    max_ratio: float  #: stroke / the leg's bound, largest over the legs
    max: float | list[float]
    leg: int
    max_length: float
    max_pose: Pose
    min_length: float
    min_pose: Pose
    strokes: list[float]


@register
@dataclass(frozen=True, eq=False)
class LegStroke(Constraint):
    """``max rho_i - min rho_i <= max_i`` over the workspace, for every leg.

    Attributes
    ----------
    max : (n_legs,) or (1,) array
        The largest stroke, one number for all legs or one per leg (> 0); a
        plain number is accepted and stored as a one-element array.
    """

    kind = "leg_stroke"
    contour: ClassVar[bool] = True
    keys = frozenset({"kind", "max"})

    max: Vec

    def __post_init__(self) -> None:
        m = np.atleast_1d(reals(self.max, "max"))
        if m.ndim != 1 or m.size < 1:
            raise ProblemError("max", "expected a number or one number per leg")
        for i, v in enumerate(m.tolist(), start=1):  # a list's error names its element
            require_positive(v, f"max[{i}]" if m.size > 1 else "max", "stroke bound must be > 0")
        m.setflags(write=False)
        object.__setattr__(self, "max", m)

    def bound(self, leg: int) -> float:
        """The stroke bound of leg ``leg`` (counted from 0)."""
        return float(self.max[leg] if self.max.size > 1 else self.max[0])

    def spread_bounds(self, problem: Problem) -> Array:
        """Every leg's stroke bound (legs,): the constraint is the spread of each
        leg's length over the workspace."""
        return np.array([self.bound(leg) for leg in range(problem.robot.legs)])

    # --- the file ---

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        key = f"{where}.max"
        bounds = tables.per_leg_numbers(tables.required(table, "max", where), key, legs)
        return tables.build(lambda: cls(tables.floats(bounds)), where)

    def check_problem(self, problem: Problem, where: str) -> None:
        super().check_problem(problem, where)
        legs = problem.robot.legs
        if self.max.size not in (1, legs):
            raise ProblemError(
                f"{where}.max", f"{self.max.size} bounds for {legs} legs; give one or one per leg"
            )

    # --- the exact engine ---

    def exact_limit(self, drawing: bool = True) -> tuple[str, str] | None:
        # check's closed forms are exact; a region's boundary is a quartic.
        return ("kind", NO_REGION_REASON) if drawing else None

    def length_range(self, problem: Problem, leg: int, R1: Array, r1: Array) -> tuple[Array, Array]:
        """The leg's exact shortest and longest length over the workspace at designs (N,)."""
        lo, hi, _, _ = length_range(problem, leg, R1, r1)
        return lo, hi

    def slack(self, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
        """The stroke minus its bound at designs (N,): positive where it is violated."""
        lo, hi, _, _ = length_range(problem, leg, R1, r1)
        out: Array = hi - lo - self.bound(leg)
        return out

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        """The exact verdict ``stroke <= max`` of one leg at design points (any shape)."""
        R1, r1 = as_points(R1, r1)
        shape = R1.shape
        R1f, r1f = R1.ravel(), r1.ravel()
        ok = np.empty(R1f.shape, bool)
        for s in range(0, len(R1f), _CHUNK):
            e = slice(s, s + _CHUNK)
            lo, hi, _, _ = length_range(problem, leg, R1f[e], r1f[e])
            ok[e] = hi - lo <= self.bound(leg)
        return ok.reshape(shape)

    def ratios(self, problem: Problem, R1: Array, r1: Array) -> Array:
        """Per design and leg (N, legs): the exact stroke over its bound (<= 1: met).

        ``R1``, ``r1`` are (N, legs), one column per leg (as
        ``features.per_leg_columns`` gives them).
        """
        R1 = np.asarray(R1, float)
        r1 = np.asarray(r1, float)
        legs = problem.robot.legs
        out = np.empty((len(R1), legs))
        for leg in range(legs):
            for s in range(0, len(R1), _CHUNK):
                e = slice(s, s + _CHUNK)
                lo, hi, _, _ = length_range(problem, leg, R1[e, leg], r1[e, leg])
                out[e, leg] = (hi - lo) / self.bound(leg)
        return out

    def report(self, problem: Problem, R1: Array, r1: Array) -> LegStrokeCheck:
        """The ``check`` record at one design ``R1[leg]``, ``r1[leg]``.

        ``max_stroke`` is the stroke of the leg with the largest ratio to its
        bound (the largest stroke, for one bound), ``leg`` that leg (from 1),
        ``max_pose`` and ``min_pose`` where it is longest and shortest, with
        ``max_length`` and ``min_length``; ``strokes`` every leg's stroke.
        """
        legs = problem.robot.legs
        rows = [length_range(problem, leg, *as_points(R1[leg], r1[leg])) for leg in range(legs)]
        strokes = [float(r[1][0] - r[0][0]) for r in rows]
        ratio = [s / self.bound(leg) for leg, s in enumerate(strokes)]
        k = int(np.argmax(ratio))
        pmin, wmin = rows[k][2][0]
        pmax, wmax = rows[k][3][0]
        return {
            "kind": self.kind,
            "ok": all(s <= self.bound(leg) for leg, s in enumerate(strokes)),
            "max_stroke": strokes[k],
            "max_ratio": ratio[k],
            "max": self.bounds_record()["max"],
            "leg": k + 1,
            "max_length": float(rows[k][1][0]),
            "max_pose": pmax.describe(wmax),
            "min_length": float(rows[k][0][0]),
            "min_pose": pmin.describe(wmin),
            "strokes": strokes,
        }

    # --- tightest ---

    tight_sides = ("max",)

    def with_bound(self, side: str, t: float) -> LegStroke:
        return dataclasses.replace(self, max=np.array([t]))

    # --- the certified engine ---

    def certified_rows(self, rows: Rows) -> None:
        """Per leg, a ``max_length_k`` quantity (``+rho`` on every piece) and a
        ``min_length_k`` one (``-rho``), each enclosed to half of an explicit
        ``eps``.  ``pave``'s main pass gets none: the stroke is not ``f <=
        threshold`` at every pose, :meth:`refine_paving` does it.
        """
        if rows.for_pave:
            return
        n = rows.piece_count
        pieces = np.arange(n)
        for leg in rows.legs:
            for name, sign, transform in zip(
                _names(leg), (1.0, -1.0), (Transform.MAX, Transform.MIN), strict=True
            ):
                q = rows.quantity(name, transform, share=0.5)
                rows.add(
                    n,
                    quantity=q,
                    family=Family.LENGTH,
                    leg=leg,
                    piece=pieces,
                    sign=sign,
                    thr_lo=np.inf,
                    thr_hi=np.inf,
                )

    def verify_record(self, found: Enclosures) -> dict[str, Any]:
        """The ``verify`` record from the enclosures of every leg's longest and shortest length.

        ``max_stroke``: the enclosure of the largest stroke over legs; its
        ``leg`` (the largest lower stroke, over its bound for per-leg bounds),
        whose ``witness`` (the pose of the longest leg, as every quantity's)
        and ``witness_min`` (of the shortest) have as ``value`` the stroke
        between those two poses, whose lower end is ``lower``; ``max_ratio``
        for per-leg bounds.  ``legs``: each leg's ``stroke``, ``max_length``,
        ``min_length`` and ``verdict``.  ``max`` the bound; ``verdict`` and
        ``ok`` as every kind's.
        """
        from ..certify.intervals import down, up

        legs = [int(name.rsplit("_", 1)[1]) - 1 for name in found.names if name.startswith("max_")]
        per_leg: list[dict[str, Any]] = []
        raw: list[tuple[float, float]] = []
        at: list[tuple[float, float]] = []
        verdicts: list[Verdict] = []
        for leg in legs:
            top, bottom = _names(leg)
            lo, hi = _stroke_enclosure(found.value(top), found.value(bottom))
            s = self.bound(leg)
            ok = Verdict.of(True if hi <= s else (False if lo > s else None))
            rec_top, rec_bottom = found.record(top), found.record(bottom)
            stroke = found.enclosure(lo, hi)
            stroke["converged"] = bool(rec_top["converged"] and rec_bottom["converged"])
            per_leg.append(
                {
                    "leg": leg + 1,
                    "max": s,
                    "stroke": stroke,
                    "max_length": rec_top,
                    "min_length": rec_bottom,
                    "verdict": ok,
                }
            )
            raw.append((lo, hi))
            at.append(_stroke_enclosure(found.witness_value(top), found.witness_value(bottom)))
            verdicts.append(ok)
        scale = [self.bound(leg) for leg in legs]
        overall = Verdict.all_of(verdicts)
        # The leg reported reaches the largest lower end (of the ratio, for per-leg bounds).
        k = int(np.argmax([lo / s for (lo, _), s in zip(raw, scale, strict=True)]))
        top_w = dict(per_leg[k]["max_length"]["witness"])
        bottom_w = dict(per_leg[k]["min_length"]["witness"])
        top_w["value"] = bottom_w["value"] = [at[k][0], at[k][1]]
        best = found.enclosure(max(lo for lo, _ in raw), max(hi for _, hi in raw))
        best.update(
            converged=all(r["stroke"]["converged"] for r in per_leg),
            leg=legs[k] + 1,
            witness=top_w,
            witness_min=bottom_w,
        )
        rec: dict[str, Any] = {"kind": self.kind, **self.bounds_record(), "max_stroke": best}
        if self.max.size == 1:
            best["verdict"] = overall
        else:
            lows = [float(down(lo / s)) for (lo, _), s in zip(raw, scale, strict=True)]
            highs = [float(up(hi / s)) for (_, hi), s in zip(raw, scale, strict=True)]
            rec["max_ratio"] = found.enclosure(max(lows), max(highs))
            rec["max_ratio"]["verdict"] = overall
        rec["legs"] = per_leg
        rec["verdict"] = overall
        rec["ok"] = overall.ok
        return rec

    def refine_paving(
        self,
        problem: Problem,
        key: int | None,
        boxes: Array,
        classes: NDArray[np.int8],
        eps: float,
        report: Callable[[float, str], None],
        stats: dict[str, Any],
    ) -> tuple[Array, NDArray[np.int8]]:
        """Refine one plane's paving by the stroke test (see the module docstring).

        Outer boxes stay outer.  Inner boxes (every other constraint proved)
        are split by the test down to ``eps``: inner, outer or boundary.
        Boundary boxes become outer where the test proves every design
        violates the stroke bound, else stay boundary.  ``report(share,
        text)`` is called with the share of the refined area decided so far.
        """
        from ..certify.models import Model
        from ..certify.pave import BOUNDARY, INNER, OUTER

        work = np.flatnonzero(classes != OUTER)
        if not len(work):
            return boxes, classes
        legs = problem.legs_of(key)
        model_problem = dataclasses.replace(problem, constraints=(self,))
        model = Model(model_problem, legs, for_pave=False)
        out_boxes = [boxes[classes == OUTER]]
        out_classes = [classes[classes == OUTER]]
        total = float(np.sum(_areas(boxes[work]))) or 1.0
        done = [0.0]

        def finish(b: Array, cls: NDArray[np.int8]) -> None:
            out_boxes.append(b)
            out_classes.append(cls)
            done[0] += float(np.sum(_areas(b)))
            report(done[0] / total, f"leg stroke: {len(np.concatenate(out_boxes))} boxes")

        per_group = max(1, _GROUP_ITEMS // max(1, len(model.targets)))
        for s in range(0, len(work), per_group):
            idx = work[s : s + per_group]
            inner_in = classes[idx] == INNER
            for b, cls, src in _pave_stroke(self, model, boxes[idx], inner_in, eps, stats):
                # A box from a boundary box stays boundary unless the stroke proves it outer.
                cls = np.asarray(np.where(inner_in[src] | (cls == OUTER), cls, BOUNDARY), np.int8)
                finish(b, cls)
        return np.concatenate(out_boxes), np.concatenate(out_classes)

    def bounds_record(self) -> dict[str, Any]:
        return {"max": float(self.max[0]) if self.max.size == 1 else [float(v) for v in self.max]}

    # --- presentation ---

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        leg = int(record["leg"])
        return [
            BoundRow(
                "leg stroke (longest - shortest)",
                float(record["max_stroke"]),
                self.bound(leg - 1),
                float(record["max_ratio"]),
                leg,
                record["max_pose"],
                "where it is longest",
            )
        ]

    def label(self) -> str:
        m = self.max
        return f"leg stroke ≤ {m[0]:g}" if np.all(m == m[0]) else "leg stroke ≤ per-leg bounds"

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        worst = (
            f"stroke {number(record['max_stroke'])} (length {number(record['min_length'])} .. "
            f"{number(record['max_length'])}, max {number(self.bound(record['leg'] - 1))})"
        )
        where = f"longest {pose(record['max_pose'])}; shortest {pose(record['min_pose'])}"
        return worst, str(record["leg"]), where


# --- the exact engine ---------------------------------------------------------------------


#: Designs evaluated at once by :meth:`LegStroke.feasible` and :meth:`LegStroke.ratios`.
_CHUNK = 1 << 16


# --- the certified engine: verify ----------------------------------------------------------


def _names(leg: int) -> tuple[str, str]:
    return f"max_length_{leg + 1}", f"min_length_{leg + 1}"


def _stroke_enclosure(top: tuple[float, float], bottom: tuple[float, float]) -> tuple[float, float]:
    """``[lo(max) - hi(min), hi(max) - lo(min)]``, rounded outward."""
    from ..certify.intervals import down, up

    return float(down(top[0] - bottom[1])), float(up(top[1] - bottom[0]))


# --- the certified engine: pave ----------------------------------------------------------------

#: Items evaluated together in one group of boxes (the group's start; it grows as it splits).
_GROUP_ITEMS = 1 << 16
#: Rounds of one group after which its open boxes are left as boundary boxes (never reached
#: in practice: a guard against a pose box that never stops asking to be split).
_MAX_ROUNDS = 5000


def _areas(b: Array) -> Array:
    return np.asarray((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), dtype=float)


def _witness_items(
    model: Model,
    nodes: Array,
    target_of: NDArray[np.int64],
    ranged: NDArray[np.bool_],
    on_segment: NDArray[np.bool_],
) -> tuple[NDArray[np.int64], Array, NDArray[np.int64]]:
    """Thin items at the exact longest and shortest poses of each leg at each box's centre.

    The closed forms (:func:`~.length.length_extremes`) on the pieces of fixed
    orientation; any pose of the workspace is a valid witness, the best at
    the centre is a good one.  Returns targets, item boxes (lo = hi: a pose,
    the design columns left to the caller) and the box of each.
    """
    problem = model.problem
    T = model.targets
    R1 = 0.5 * (nodes[:, 0] + nodes[:, 2])
    r1 = 0.5 * (nodes[:, 1] + nodes[:, 3])
    n = len(nodes)
    tgs, xs, owners = [], [], []
    for leg in sorted(set(T.leg.tolist())):
        best = [np.full(n, -np.inf), np.full(n, -np.inf)]  # rho, -rho
        pick_t = [np.full(n, -1, np.int64), np.full(n, -1, np.int64)]
        pick_x = [np.zeros((n, 3)), np.zeros((n, 3))]
        for k, lp in enumerate(leg_poses(problem, leg)):
            if ranged[k]:
                continue
            lmin, where_min, lmax, where_max = length_extremes(lp, R1, r1)
            for side, value, where in ((0, lmax, where_max), (1, -lmin, where_min)):
                better = value > best[side]
                best[side] = np.where(better, value, best[side])
                pick_t[side] = np.where(better, target_of[leg, k, side], pick_t[side])
                w = np.asarray(where, float).reshape(n, -1)
                pick_x[side][better, : w.shape[1]] = w[better]
        for side in (0, 1):
            ok = pick_t[side] >= 0
            t = pick_t[side][ok]
            x = T.box_lo[t].copy()
            seg = on_segment[t]
            x[seg, 2] = pick_x[side][ok][seg, 0]
            x[~seg, 2:5] = pick_x[side][ok][~seg]
            tgs.append(t)
            xs.append(x)
            owners.append(np.flatnonzero(ok))
    if not tgs:
        return np.zeros(0, np.int64), np.zeros((0, 8)), np.zeros(0, np.int64)
    return np.concatenate(tgs), np.concatenate(xs), np.concatenate(owners)


def _shifted(
    ev: Evaluation,
    lo: Array,
    hi: Array,
    sigma: Array,
    g: Array,
    c: Array,
) -> tuple[Array, Array, Array, Array]:
    """Enclosures of ``phi = sigma (rho - h)``, ``h(d) = g . (d - c)``, over item boxes.

    ``ev``: the engine's evaluation of the objective ``sigma rho`` over the
    boxes ``[lo, hi]`` (N, 8); ``g`` (N, 2) and ``c`` (N, 2) each item's
    shift.  Returns ``hi_phi`` (an upper bound over the box: the natural
    bound ``ev.hi + |g| . half-width`` or the centered form, whichever is
    lower), ``lo_c`` (a lower bound of ``phi`` at the pose centre for every
    design of the box: the mean-value form in the design variables), and
    the gradient enclosure of ``phi`` (N, 8).  All rounded outward.
    """
    from ..certify.intervals import Interval, down, up

    m = ev.mid
    glo, ghi = ev.grad_lo.copy(), ev.grad_hi.copy()
    shift = Interval(sigma[:, None] * g)  # exact: sigma is +-1
    dlo = Interval(glo[:, :2], ghi[:, :2]) - shift
    glo[:, :2], ghi[:, :2] = dlo.lo, dlo.hi
    # phi at the box's centre: sigma rho(m) - sigma g . (m_d - c)
    at_mid = Interval(ev.mid_lo, ev.mid_hi)
    for j in (0, 1):
        at_mid = at_mid - shift[:, j] * (Interval(m[:, j]) - Interval(c[:, j]))
    centred = at_mid
    design = at_mid
    for j in range(8):
        term = Interval(glo[:, j], ghi[:, j]) * Interval(
            down(lo[:, j] - m[:, j]), up(hi[:, j] - m[:, j])
        )
        centred = centred + term
        if j < 2:
            design = design + term
    half = (Interval(hi[:, :2]) - Interval(lo[:, :2])) * 0.5
    natural = Interval(ev.hi)
    for j in (0, 1):
        natural = natural + Interval(np.abs(g[:, j])) * half[:, j]
    hi_phi = np.minimum(_nan_up(natural.hi), _nan_up(centred.hi))
    lo_c = np.where(np.isnan(design.lo), -np.inf, design.lo)
    return hi_phi, lo_c, glo, ghi


def _reshift(
    sigma: float, g_old: Array, c_old: Array, g_new: Array, c_new: Array, boxes: Array
) -> Array:
    """``sup`` over each box of ``sigma (h_old - h_new)``, ``h(d) = g . (d - c)``, rounded up.

    ``phi_new = phi_old + sigma (h_old - h_new)``: what a floor ``F`` of
    ``phi_old`` becomes under the new shift.  ``h_old - h_new = (g_old -
    g_new) . (d - c_new) + g_old . (c_new - c_old)``, whose supremum over the
    box is ``sigma g_old . (c_new - c_old) + |g_old - g_new| . half-width``.
    ``g_old``, ``g_new``: (n, legs, 2); ``c_old``, ``c_new``: (n, 2);
    ``boxes``: (n, 4).  Returns (n, legs).
    """
    from ..certify.intervals import Interval

    half = Interval(0.5 * np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], 1))
    half = Interval(half.hi)  # the half-width rounded up (halving is exact)
    move = Interval(c_new) - Interval(c_old)
    extra = Interval(np.zeros(g_old.shape[:2]))
    for j in (0, 1):
        dg = Interval(g_old[..., j]) - Interval(g_new[..., j])
        extra = extra + Interval(sigma * g_old[..., j]) * move[:, j][:, None]
        extra = extra + Interval(dg.mag) * half[:, j][:, None]
    return np.asarray(extra.hi, dtype=float)


def _carry(x: NDArray[Any], staying: NDArray[np.intp], split: NDArray[np.intp]) -> NDArray[Any]:
    """Rows of the boxes that stay, then each split box's row twice (its halves)."""
    return np.concatenate([x[staying], np.repeat(x[split], 2, axis=0)])


def _nan_up(x: Array) -> Array:
    return np.where(np.isnan(x), np.inf, x)


def _pave_stroke(
    c: LegStroke,
    model: Model,
    nodes: Array,
    splittable: NDArray[np.bool_],
    eps: float,
    stats: dict[str, Any],
) -> Iterator[tuple[Array, NDArray[np.int8], NDArray[np.int64]]]:
    """Branch and bound of the stroke test over boxes ``nodes`` (n, 4) of one plane.

    Yields ``(boxes, classes, source)`` as boxes are decided; ``source`` is
    the index in ``nodes`` each box comes from.  Boxes not ``splittable``
    are never bisected (only their pose boxes are).
    """
    from ..certify.bnb import collapse as collapse_poses
    from ..certify.bnb import contributions
    from ..certify.pave import BOUNDARY, DESIGN, INNER, OUTER, POSE, advance

    T = model.targets
    legs = sorted(set(T.leg.tolist()))
    slot_of = np.full(max(legs) + 1, -1, np.int64)
    slot_of[legs] = np.arange(len(legs))
    nslots = len(legs)
    t_slot = slot_of[T.leg]
    t_side = (T.sign < 0).astype(np.int64)  # 0: the maximum (rho), 1: the minimum (-rho)
    t_sigma = np.where(t_side == 0, 1.0, -1.0)
    bound = np.array([c.bound(leg) for leg in legs])
    cap = max(64, 4 * len(T))
    # Witnesses: target of each (leg, piece, side); pieces of fixed orientation.
    target_of = np.full((max(legs) + 1, len(model.pieces), 2), -1, np.int64)
    target_of[T.leg, T.piece, t_side] = np.arange(len(T))
    ranged = np.array([pc.euler_range_deg is not None for pc in model.pieces], bool)
    on_segment = np.array([model.groups[g].piece_kind == "segment" for g in T.group], bool)

    def design_columns(x_lo: Array, x_hi: Array, owner: NDArray[np.int64]) -> None:
        x_lo[:, 0], x_hi[:, 0] = nodes[owner, 0], nodes[owner, 2]
        x_lo[:, 1], x_hi[:, 1] = nodes[owner, 1], nodes[owner, 3]

    n = len(nodes)
    source = np.arange(n)
    # Per box and leg: the shift h(d) = g . (d - centre) (see _shifted), the
    # floor F and the witnesses' G (of phi for that shift; NaN: a new box).
    shift_g = np.zeros((n, nslots, 2))
    shift_c = np.stack([0.5 * (nodes[:, 0] + nodes[:, 2]), 0.5 * (nodes[:, 1] + nodes[:, 3])], 1)
    floor = np.full((n, nslots, 2), -np.inf)
    closed = np.zeros((n, nslots), bool)
    witness = np.full((n, nslots, 2), np.nan)
    tg = np.tile(np.arange(len(T), dtype=np.int64), n)
    node = np.repeat(np.arange(n, dtype=np.int64), len(T))
    lo, hi = T.box_lo[tg].copy(), T.box_hi[tg].copy()
    rounds = 0
    while len(nodes):
        rounds += 1
        stats["rounds"] = stats.get("rounds", 0) + 1
        stats["peak_items"] = max(stats.get("peak_items", 0), len(tg))
        stats["evaluations"] = stats.get("evaluations", 0) + len(tg)
        n = len(nodes)
        design_columns(lo, hi, node)
        ev = model.evaluate(tg, lo, hi)
        cell = (node * nslots + t_slot[tg]) * 2 + t_side[tg]
        fresh = np.flatnonzero(np.isnan(witness[:, 0, 0]))
        if len(fresh):
            # A new box: its witness poses, then its shift from the best poses'
            # design gradients (any shift is sound; this one cancels most of the
            # design's common effect on the longest and the shortest leg).
            wt, wx, wn = _witness_items(model, nodes[fresh], target_of, ranged, on_segment)
            wn = fresh[wn]
            wlo, whi = wx.copy(), wx.copy()
            design_columns(wlo, whi, wn)
            wev = model.evaluate(wt, wlo, whi)
            stats["evaluations"] += len(wt)
            is_fresh = np.zeros(n, bool)
            is_fresh[fresh] = True
            pick = is_fresh[node]
            cand_cell = np.concatenate([cell[pick], (wn * nslots + t_slot[wt]) * 2 + t_side[wt]])
            cand_lo = np.concatenate([ev.mid_lo[pick], wev.mid_lo])
            cand_grad = np.concatenate(
                [
                    0.5 * (ev.grad_lo[pick, :2] + ev.grad_hi[pick, :2]),
                    0.5 * (wev.grad_lo[:, :2] + wev.grad_hi[:, :2]),
                ]
            )
            cand_sigma = np.concatenate([t_sigma[tg[pick]], t_sigma[wt]])
            order = np.lexsort((cand_lo, cand_cell))
            sorted_cell = cand_cell[order]
            last = np.ones(len(order), bool)  # the best candidate of each cell: its last
            last[:-1] = sorted_cell[1:] != sorted_cell[:-1]
            best_cell, best = cand_cell[order][last], order[last]
            flat = np.zeros((n * nslots * 2, 2))
            flat[best_cell] = cand_sigma[best, None] * cand_grad[best]
            grad_rho = flat.reshape(n, nslots, 2, 2)  # d rho / d design at the best poses
            finite = np.all(np.isfinite(grad_rho), axis=(2, 3))
            mean = 0.5 * (grad_rho[:, :, 0] + grad_rho[:, :, 1])
            g_new = np.where(finite[..., None], mean, 0.0)[fresh]
            c_new = np.stack(
                [
                    0.5 * (nodes[fresh, 0] + nodes[fresh, 2]),
                    0.5 * (nodes[fresh, 1] + nodes[fresh, 3]),
                ],
                1,
            )
            for side, sig in ((0, 1.0), (1, -1.0)):
                f = floor[fresh, :, side]
                raised = f + _reshift(
                    sig, shift_g[fresh], shift_c[fresh], g_new, c_new, nodes[fresh]
                )
                floor[fresh, :, side] = np.where(np.isfinite(f), np.nextafter(raised, np.inf), f)
            shift_g[fresh], shift_c[fresh] = g_new, c_new
            # The witnesses' G under that shift, once per box.
            w_sigma = t_sigma[wt]
            _, w_lo_c, _, _ = _shifted(wev, wlo, whi, w_sigma, shift_g[wn, t_slot[wt]], shift_c[wn])
            witness[fresh] = -np.inf
            np.maximum.at(witness.reshape(-1), (wn * nslots + t_slot[wt]) * 2 + t_side[wt], w_lo_c)
        ev_hi, out_lo, glo, ghi = _shifted(
            ev, lo, hi, t_sigma[tg], shift_g[node, t_slot[tg]], shift_c[node]
        )
        U = floor.reshape(-1).copy()
        np.maximum.at(U, cell, ev_hi)
        G = witness.reshape(-1).copy()
        np.maximum.at(G, cell, out_lo)
        U3, G3 = U.reshape(n, nslots, 2), G.reshape(n, nslots, 2)
        with np.errstate(invalid="ignore"):
            s_hi = np.nextafter(U3[..., 0] + U3[..., 1], np.inf)
            s_lo = np.nextafter(G3[..., 0] + G3[..., 1], -np.inf)
        leg_in = closed | (s_hi <= bound)
        leg_out = ~leg_in & (s_lo > bound)
        outer = leg_out.any(axis=1)
        inner = leg_in.all(axis=1) & ~outer
        if outer.any():
            yield nodes[outer], np.full(int(outer.sum()), OUTER, np.int8), source[outer]
        if inner.any():
            yield nodes[inner], np.full(int(inner.sum()), INNER, np.int8), source[inner]
        undecided = ~outer & ~inner
        if rounds >= _MAX_ROUNDS:  # a guard: what is left is undecided
            left = int(undecided.sum())
            yield nodes[undecided], np.full(left, BOUNDARY, np.int8), source[undecided]
            return
        alive = undecided[node] & ~leg_in[node, t_slot[tg]]
        drop = alive & (ev_hi < G[cell])
        np.maximum.at(floor.reshape(-1), cell[drop], ev_hi[drop])
        keep = alive & ~drop
        tg, lo, hi, node, cell = tg[keep], lo[keep], hi[keep], node[keep], cell[keep]
        ev_hi, glo, ghi = ev_hi[keep], glo[keep], ghi[keep]
        with np.errstate(invalid="ignore"):
            blocking = np.nextafter(ev_hi + U[cell ^ 1], np.inf) > bound[t_slot[tg]]
        collapse_poses(lo, hi, glo, ghi, POSE)
        cw = contributions(lo, hi, glo, ghi, POSE)
        cx = np.maximum(contributions(lo, hi, glo, ghi, DESIGN), 0.0).sum(axis=1)
        count = np.bincount(node, minlength=n)
        pose_split = blocking & (cw.max(axis=1) > cx) & (count[node] < cap)
        wants_pose = np.bincount(node[pose_split], minlength=n) > 0
        widths = np.maximum(nodes[:, 2] - nodes[:, 0], nodes[:, 3] - nodes[:, 1])
        small = (widths <= eps) | ~splittable[source]
        boundary = undecided & ~wants_pose & small
        split_node = undecided & ~wants_pose & ~small
        if boundary.any():
            yield nodes[boundary], np.full(int(boundary.sum()), BOUNDARY, np.int8), source[boundary]

        step = advance(nodes, tg, lo, hi, glo, ghi, cw, node, pose_split, wants_pose, split_node)
        staying, split_idx = step.staying, step.split
        nodes, tg, lo, hi, node = step.nodes, step.tg, step.lo, step.hi, step.node
        source = _carry(source, staying, split_idx)
        floor = _carry(floor, staying, split_idx)
        closed = _carry(leg_in, staying, split_idx)
        shift_g = _carry(shift_g, staying, split_idx)
        shift_c = _carry(shift_c, staying, split_idx)
        witness = np.concatenate(
            [witness[staying], np.full((2 * len(split_idx), nslots, 2), np.nan)]
        )
