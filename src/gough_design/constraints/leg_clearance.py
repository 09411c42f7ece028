"""``kind = "leg_clearance"``: two legs never come closer than ``min``.

The clearance of legs i and j at a pose is the distance between the
segments ``A_iB_i`` and ``A_jB_j`` (the legs' axes between their joints);
the constraint asks it to be at least ``min`` for every pair of legs
(``pairs = "all"``) or every pair of neighbours (leg i and leg i + 1,
cyclic), at every pose of the workspace.  It couples the legs: one design
plane for all (``planes = "shared"``), fixed orientations.

Everything the kind needs is here, in :class:`LegClearance`; the engines find
it by its ``kind`` string.

No closed form
--------------
Along a segment of poses the clearance is the minimum over ``(lambda, s, t)``
of ``|X_i - X_j|``, with ``X_i = A_i + s AB_i`` and ``X_j = A_j + t AB_j``: a
quartic's square root with no closed-form minimum.  Two certified engines:

* ``check``, the slack and ``ratios`` (``choose``): exact by convexity,
  :func:`gough_design.certify.clearance_bnb.smallest_clearance`: at a fixed
  orientation the pose enters ``X_i - X_j`` once, times ``s - t``, so over a
  piece the vectors ``X_i - X_j`` fill two convex hulls of a few points
  (:mod:`gough_design.certify.clearance_qp`) and the smallest distance is the
  origin's to the nearer, found by enumerating the hulls' faces, with a dual
  lower bound (the branch and bound on the pose where round-off leaves the
  enclosure wider than ``1e-6`` of the squared clearance); the record gives
  the distance at the witness pose (a value reached), the pair, the pose and
  the points.
* ``verify``: the certified engine's family ``clearance``
  (:mod:`gough_design.certify.models`), ``-|X_i - X_j|^2`` over boxes of
  ``(pose, s, t)`` in intervals, through
  :func:`gough_design.certify.coupled.worst_per_design` (quantity
  ``min_distance``, enclosure and witness).
* ``pave``: rows ``-|X_i - X_j|^2 <= -min^2`` in ``pave``'s main pass.
* ``region``, ``plot``, ``tightest``: the kind draws its own certified region
  (:attr:`LegClearance.closed_form`, :meth:`LegClearance.closed_region`): the
  subdivision of :mod:`gough_design.certify.clearance_region` on the design
  plane, with items over the pose only (the closest points of the two axes in
  closed form), a joint concavity bound, a gradient enclosure from the
  closest points' drift, and the pose-free joint-joint distances (A_i A_j,
  B_i B_j) as exact items.  The generic contour engine's subdivision over
  ``(pose, s, t)`` boxes did not finish on the demo even at 1e-3 (60 s).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Self, cast

import numpy as np
from numpy.typing import NDArray

from .. import tables
from .._types import Array
from ..answers import CheckRecord, Pose
from ..errors import ProblemError
from ..problem import Problem
from ..values import require_positive
from ..vocabulary import Family, Side, Transform, Verdict
from .coupling import refuse_unsupported
from .kind import BoundRow, Constraint, Limit, Rows, register

__all__ = ["LegClearance", "LegClearanceCheck"]


#: The ``pairs`` values.
PAIRS = ("all", "neighbours")
#: Relative width to which ``check`` and the slack enclose the smallest distance.
CHECK_REL = 1e-6
#: Default relative width of ``verify``'s enclosure (every kind's default).
VERIFY_REL = 1e-6
#: With a box of poses, the region's finest tolerance, in units of the design
#: rectangle's diagonal (the cost grows as 1 / tolerance below it).
BOX_FINEST_TOLERANCE = 1e-4


class LegClearanceCheck(CheckRecord):
    """``leg_clearance``: the closest pair of legs, where and how close."""

    min_distance: float
    ratio: float | None  #: min / min_distance (<= 1: met); None where legs touch
    legs: list[int]
    pose: Pose
    points: list[float]  #: where on each axis (0 at A, 1 at B)
    min: float
    pairs: str


def pair_list(legs: int, pairs: str) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j`` (from 0) of ``pairs = "all"`` or ``"neighbours"``.

    Examples
    --------
    >>> pair_list(4, "neighbours")
    [(0, 1), (1, 2), (2, 3), (0, 3)]
    >>> len(pair_list(6, "all"))
    15
    """
    if pairs == "all":
        return [(i, j) for i in range(legs) for j in range(i + 1, legs)]
    out = {(min(i, (i + 1) % legs), max(i, (i + 1) % legs)) for i in range(legs) if legs > 1}
    return sorted(out, key=lambda p: (p[1] - p[0] != 1, p))


@register
@dataclass(frozen=True, eq=False)
class LegClearance(Constraint):
    """The distance between every two legs' axes is at least ``min`` at every pose.

    Attributes
    ----------
    min : float
        The smallest clearance (> 0, length units).
    pairs : str
        ``"all"`` (every pair ``i < j``) or ``"neighbours"`` (``i``, ``i + 1`` cyclic).
    """

    kind = "leg_clearance"
    keys = frozenset({"kind", "min", "pairs"})
    # The region: its own certified subdivision (certify/clearance_region.py), through
    # the contour engine's closed_form hook (not the generic (pose, s, t) subdivision).
    contour: ClassVar[bool] = True
    closed_form: ClassVar[bool] = True

    min: float
    pairs: str = "all"

    def __post_init__(self) -> None:
        require_positive(self.min, "min", "the clearance must be > 0")
        if self.pairs not in PAIRS:
            raise ProblemError("pairs", f'expected "all" or "neighbours", got {self.pairs!r}')

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        lo = tables.number(tables.required(table, "min", where), f"{where}.min")
        pairs = table.get("pairs", "all")
        if not isinstance(pairs, str):
            raise ProblemError(f"{where}.pairs", f"expected a string, got {type(pairs).__name__}")
        return tables.build(lambda: cls(lo, pairs), where)

    def check_problem(self, problem: Problem, where: str) -> None:
        super().check_problem(problem, where)
        refuse_unsupported(problem, self.kind)
        if problem.robot.legs < 2:
            raise ProblemError(f"{where}.kind", "leg_clearance needs at least two legs")

    # --- the certified engine ---

    def certified_rows(self, rows: Rows) -> None:
        """One ``clearance`` row per pair ``(i, j)`` with ``i`` among ``rows.legs``, per piece.

        The objective is ``-|X_i - X_j|^2`` (the quantity ``min_distance``, squared);
        ``-min^2`` is enclosed in ``[thr_lo, thr_hi]``: proved ``<= thr_lo`` means met,
        ``> thr_hi`` violated.  Only for ``pave``, the contours and the kind's own
        branch and bound; ``verify`` calls :meth:`certified_record`.
        """
        if not rows.for_pave:  # verify: certified_record encloses it (the same rows)
            return
        from ..certify.intervals import Interval  # the certified engine: only when it runs

        q = rows.quantity("min_distance", Transform.MIN)
        square = Interval(self.min).sqr()
        thr_lo, thr_hi = -float(square.hi), -float(square.lo)
        n = rows.piece_count
        wanted = set(rows.legs)
        for i, j in pair_list(rows.robot_legs, self.pairs):
            if i in wanted:
                rows.add(
                    n,
                    quantity=q,
                    family=Family.CLEARANCE,
                    leg=i,
                    pair=j,
                    piece=np.arange(n),
                    sign=-1.0,
                    thr_lo=thr_lo,
                    thr_hi=thr_hi,
                )

    def certified_record(
        self, problem: Problem, R1: Array, r1: Array, eps: float | None
    ) -> dict[str, Any] | None:
        """``min_distance``: the enclosure by :func:`~.coupled.worst_per_design`, its witness
        (the pair, the pose, the points on both axes, the value) and the verdict."""
        from ..certify.coupled import worst_per_design
        from ..certify.verify import enclosure
        from ..workspace import pieces

        model = self._model(problem, None)
        rel = VERIFY_REL if eps is None else max(eps / max(self.min, 1e-300), 1e-15)
        w = worst_per_design(
            model,
            np.asarray(R1[:1], float),
            np.asarray(r1[:1], float),
            rel=rel,
            floor=self.min**2,
            seed=_closest(problem, model),
        )
        from ..certify.intervals import Interval, down, up

        # The rows enclose minus the squared distance: back to a distance, outward.
        sq = Interval(max(-float(w.upper[0]), 0.0), max(-float(w.lower[0]), 0.0)).sqrt()
        lo, hi = float(down(sq.lo)), float(up(sq.hi))
        t = int(w.target[0])
        x = w.point[0]
        T = model.targets
        pc = pieces(problem)[int(T.piece[t])]
        rec = enclosure(max(lo, 0.0), hi)
        # The search's width is on the squared distance (relative: the distance's is at
        # most that, about half); the record's eps is the distance's.
        wanted = VERIFY_REL * hi if eps is None else eps
        rec["converged"] = bool(w.converged[0]) or hi - lo <= wanted
        rec["witness"] = {
            "legs": [int(T.leg[t]) + 1, int(T.params["pair"][t]) + 1],
            "pose": pc.describe(pc.where_of(x)),
            "points": [float(x[5]), float(x[6])],
            "euler_deg": [float(v) for v in (pc.euler_deg if pc.euler_deg is not None else [])],
            "euler_seq": pc.euler_seq,
            "value": math.sqrt(max(-float(w.value[0]), 0.0)),
        }
        ok: bool | None = True if lo >= self.min else (False if hi < self.min else None)
        verdict = Verdict.of(ok)
        rec["verdict"] = verdict
        out: dict[str, Any] = {"kind": self.kind, "min_distance": rec}
        out.update(self.bounds_record())
        out["verdict"] = verdict
        out["ok"] = verdict.ok
        return out

    def limits(self, reported: Collection[str]) -> list[Limit]:
        return [Limit("min_distance", Side.MIN, self.min)] if "min_distance" in reported else []

    def verify_floor(self, name: str, problem: Problem, r1: Array, size: float) -> float:
        return 1e-3 * size

    def bounds_record(self) -> dict[str, Any]:
        return {"min": self.min, "pairs": self.pairs}

    # --- the pointwise worst case (check, feasible, slack) ---

    def _model(self, problem: Problem, first: int | None) -> Any:
        from ..certify.models import Model

        def build() -> Any:
            alone = dataclasses.replace(problem, constraints=(self,))
            legs = range(problem.robot.legs) if first is None else [first]
            return Model(alone, legs, for_pave=True)

        # Built once per constraint and first leg (the slack is called often).
        return problem.workspace.memo(("leg_clearance.model", self, first), build)

    def _frame(self, problem: Problem) -> Any:
        from ..certify.clearance_bnb import clearance_frame

        return problem.workspace.memo(
            ("leg_clearance.frame", self),
            lambda: clearance_frame(problem, pair_list(problem.robot.legs, self.pairs)),
        )

    def distances(
        self, problem: Problem, R1: Array, r1: Array, first: int | None = None
    ) -> tuple[Array, Any]:
        """The smallest clearance at designs (N,), and the branch and bound's answer.

        ``first``: only the pairs whose first leg it is (from 0); ``None``: all.
        No pair (a leg with no later partner) gives ``inf``.  The branch and bound
        of :func:`gough_design.certify.clearance_bnb.smallest_clearance` on the pose
        (the value is reached at its witness, within ``CHECK_REL`` of the smallest).
        """
        from ..certify.clearance_bnb import smallest_clearance

        R1 = np.asarray(R1, float).ravel()
        r1 = np.asarray(r1, float).ravel()
        fr = self._frame(problem)
        mask = None if first is None else fr.pairs[:, 0] == first
        if mask is not None and not mask.any():
            return np.full(R1.shape, np.inf), None
        w = smallest_clearance(fr, R1, r1, rel=CHECK_REL, floor=self.min**2, pair_mask=mask)
        return np.sqrt(np.maximum(w.upper, 0.0)), w

    def slack(self, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
        """``min`` minus the smallest clearance of the pairs whose first leg is ``leg``."""
        d, _ = self.distances(problem, R1, r1, leg)
        out: Array = self.min - d
        return out

    def exact_limit(self, drawing: bool = True) -> tuple[str, str] | None:
        # check's branch and bound is exact to its width; a region is not made of conics:
        # the certified contours draw it (closed_region).
        if drawing:
            return ("kind", "the leg clearance's region is not made of conics")
        return None

    def finest_tolerance(self, problem: Problem) -> float | None:
        """With a box of poses, :data:`BOX_FINEST_TOLERANCE` of the rectangle's diagonal
        (never finer than the tolerance every region is drawn at, 1e-3 of the
        rectangle's shorter side, region.working_tolerance, written here: the kind does
        not import the region module; a thin rectangle is not refused whatever is
        asked); on segments alone, any."""
        if not problem.boxes:
            return None
        x0, y0, x1, y1 = problem.plane.bounds
        diagonal = problem.plane.diagonal
        drawn_at = 1e-3 * max(min(x1 - x0, y1 - y0), 1e-3 * diagonal)
        return min(BOX_FINEST_TOLERANCE * diagonal, drawn_at)

    def closed_region(
        self,
        problem: Problem,
        legs: Sequence[int],
        bounds: tuple[float, float, float, float],
        tolerance: float,
        progress: Any = None,
        mask: Any = None,
    ) -> Any:
        """The designs of ``bounds`` whose legs stay ``min`` apart at every pose, every
        boundary point within ``tolerance`` of the true one
        (:func:`gough_design.certify.clearance_region.clearance_region`)."""
        from ..certify.clearance_region import clearance_region
        from ..errors import UnsupportedError

        del mask  # drawn over the whole of ``bounds`` (2 s or less on the demo: measured)
        finest = self.finest_tolerance(problem)
        if finest is not None and tolerance < finest:
            # Measured (certify/clearance_region.py's hulls, the demo's robot and one
            # box): 0.9 s CPU at 1e-2, 1.9 s at 1e-3, 11 s at 1e-4; where the closest
            # points are a joint against the other leg's axis inside a box of positions
            # the gradient is not enclosed yet, and those boxes are cut down to half the
            # tolerance (their count grows as 1 / tolerance).
            raise UnsupportedError(
                f"box[1]: the leg clearance's region on boxes of poses is drawn at "
                f"tolerances of at least {finest:.3g} ({BOX_FINEST_TOLERANCE:g} of the design "
                f"rectangle's diagonal, or 1e-3 of its shorter side) yet, and this one asks "
                f"{tolerance:.3g}: pass --tolerance {finest:.3g} or coarser "
                "(`gough-design check`, `verify` and `pave` take boxes at any tolerance)"
            )
        pairs = pair_list(problem.robot.legs, self.pairs)
        return clearance_region(problem, self.min, pairs, bounds, tolerance, progress=progress)

    def bound(self, leg: int) -> float:
        """Minus ``min``: :meth:`slack` plus it is the worst value ``tightest`` minimises
        (minus the smallest clearance; :meth:`with_bound` sets ``min = -t``)."""
        return -self.min

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        R1a = np.asarray(R1, float)
        out: NDArray[np.bool_] = (
            self.slack(problem, leg, R1a.ravel(), np.asarray(r1, float).ravel()) <= 0
        ).reshape(R1a.shape)
        return out

    def ratios(self, problem: Problem, R1: Array, r1: Array) -> Array:
        """Per design (N, legs): ``min`` over the smallest clearance, in every column
        (the designs' own, ``R1[:, 0]``, ``r1[:, 0]``: one plane)."""
        R1 = np.asarray(R1, float)
        d, _ = self.distances(problem, R1[:, 0], np.asarray(r1, float)[:, 0])
        with np.errstate(divide="ignore"):
            ratio = np.where(d > 0, self.min / np.where(d > 0, d, 1.0), np.inf)
        return np.repeat(ratio[:, None], R1.shape[1], axis=1)

    def report(self, problem: Problem, R1: Array, r1: Array) -> LegClearanceCheck:
        """The closest pair at the design (one plane: ``R1[0]``, ``r1[0]``)."""
        from ..workspace import pieces

        d, w = self.distances(problem, np.asarray(R1[:1]), np.asarray(r1[:1]))
        fr = self._frame(problem)
        k = int(w.piece[0])
        pc = pieces(problem)[k]
        u = w.u[0]
        where = u[0] if not pc.solid else fr.start[k] + fr.M[k] @ u
        i, j = (int(v) for v in fr.pairs[int(w.pair[0])])
        dist = float(d[0])
        # Legs that touch to round-off: the squared distance is computed within 64 eps
        # of the problem's squared scale (certify/clearance_bnb.py), so a distance below
        # its square root is no distance (its ratio would be a number of round-off).
        design = 1.0 + abs(float(np.asarray(R1).flat[0])) + abs(float(np.asarray(r1).flat[0]))
        touch = math.sqrt(64 * np.finfo(float).eps) * fr.scale * design
        return {
            "kind": self.kind,
            "ok": dist >= self.min,
            "min_distance": dist,
            "ratio": self.min / dist if dist > touch else None,  # JSON has no infinity
            "legs": [i + 1, j + 1],
            "pose": cast(Pose, pc.describe(where)),
            "points": [float(w.s[0]), float(w.t[0])],
            **self.bounds_record(),  # type: ignore[typeddict-item]
        }

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        legs = record["legs"]
        worst = f"distance {number(record['min_distance'])} (min {number(self.min)})"
        return worst, f"{legs[0]}, {legs[1]}", pose(record.get("pose"))

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        d = float(record["min_distance"])
        legs = record["legs"]
        return [
            BoundRow(
                "smallest leg clearance (a minimum)",
                d,
                self.min,
                self.min / d if d > 0 else math.inf,
                legs[0],
                record["pose"],
                f"legs {legs[0]} and {legs[1]}",
            )
        ]

    # --- tightest ---

    tight_sides = ("min",)

    def with_bound(self, side: str, t: float) -> LegClearance:
        return dataclasses.replace(self, min=-t)

    def label(self) -> str:
        return f"leg clearance ≥ {self.min:g}"


def _closest(problem: Problem, model: Any) -> Callable[[NDArray[np.int64], Array], Array]:
    """The branch and bound's seed: at each item's centre pose, the closest points of the
    two axes in closed form (a convex quadratic over the unit square: its stationary
    point if inside, else the best of the four edges' clamped projections)."""
    from ..workspace import pieces

    pcs = pieces(problem)
    T = model.targets
    robot = problem.robot
    start = np.array([pc.start for pc in pcs]).reshape(-1, 3)
    end = np.array([pc.end for pc in pcs]).reshape(-1, 3)
    is_box = np.array([pc.solid for pc in pcs], bool)
    rot = np.array([pc.rotation for pc in pcs]).reshape(-1, 3, 3)
    i_leg, j_leg = T.leg, T.params["pair"]
    wi = np.einsum("nkl,nl->nk", rot[T.piece], robot.platform_dirs[i_leg])
    wj = np.einsum("nkl,nl->nk", rot[T.piece], robot.platform_dirs[j_leg])

    def seed(tg: NDArray[np.int64], x: Array) -> Array:
        pc = T.piece[tg]
        seg_P = start[pc] + x[:, 2:3] * (end[pc] - start[pc])
        P = np.where(is_box[pc][:, None], x[:, 2:5], seg_P)
        R1, r1 = x[:, 0:1], x[:, 1:2]
        Ai, Aj = R1 * robot.base_dirs[i_leg[tg]], R1 * robot.base_dirs[j_leg[tg]]
        d1 = P + r1 * wi[tg] - Ai
        d2 = P + r1 * wj[tg] - Aj
        r = Ai - Aj
        a, b, c = (d1 * d1).sum(1), (d1 * d2).sum(1), (d2 * d2).sum(1)
        e, f = (d1 * r).sum(1), (d2 * r).sum(1)
        with np.errstate(divide="ignore", invalid="ignore"):
            det = a * c - b * b
            cands = [
                ((b * f - c * e) / det, (a * f - b * e) / det),
                (np.zeros_like(a), np.clip(f / c, 0, 1)),
                (np.ones_like(a), np.clip((b + f) / c, 0, 1)),
                (np.clip(-e / a, 0, 1), np.zeros_like(a)),
                (np.clip((b - e) / a, 0, 1), np.ones_like(a)),
            ]
            best = np.full(len(tg), np.inf)
            s_best, t_best = np.full(len(tg), 0.5), np.full(len(tg), 0.5)
            for s, t in cands:
                ok = (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
                dd = r + s[:, None] * d1 - t[:, None] * d2
                q = np.where(ok, (dd * dd).sum(1), np.inf)
                take = q < best
                best = np.where(take, q, best)
                s_best = np.where(take, s, s_best)
                t_best = np.where(take, t, t_best)
        out = x.copy()
        out[:, 5], out[:, 6] = s_best, t_best
        return out

    return seed
