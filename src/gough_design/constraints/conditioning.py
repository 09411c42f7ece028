"""``kind = "conditioning"``: the robot stays far from singular poses.

The 2-norm condition number ``sigma_max(J) / sigma_min(J)`` of the 6 x 6
matrix ``J`` with rows ``[n_i, (CB_i x n_i) / length]`` (``n_i = AB_i /
|AB_i|``, ``CB_i = Rot r1 v_i``; ``length`` makes the two halves of a row
commensurable) must be at most ``max`` at every pose of the workspace.
Infinite where ``J`` loses rank.  Six legs, one design plane
(``planes = "shared"``), fixed orientations.

Everything the kind needs is here, in :class:`Conditioning`; the enclosures
are :mod:`gough_design.certify.coupled`'s.

No closed form
--------------
Along a segment the condition number has no closed-form maximum.  ``check``
and ``verify`` both run the branch and bound of
:func:`~gough_design.certify.conditioning_bnb.worst_condition` on the pose
parameter (``lambda``, or a box's point): every box of poses gets an
enclosure of the singular values (a Lipschitz bound of J over the box, then
Weyl's inequality), never sampling; :meth:`Conditioning.feasible` (``choose``'s
nodes) stops each design once its enclosure is on one side of ``max``.
``check`` reports the condition number at the witness pose (a value
reached; the true maximum is within ``1e-6`` relative of it), ``verify`` the
enclosure to its ``eps``.  ``pave`` refines the paving of the other
constraints with :mod:`~gough_design.certify.coupled`'s interval enclosures
over boxes of designs (:meth:`Conditioning.refine_paving`).

The region has its own certified subdivision
(:mod:`~gough_design.certify.conditioning_region`, through the contour engine's
``closed_form`` hook, :meth:`Conditioning.closed_region`): inner and outer design
boxes proved with the Lipschitz enclosure and its mean-value form, graph boxes
from the singular values' design gradient, small boxes judged at their centre
(docs/derivation.md, "The conditioning's region"), on the shared plane (the
condition number is the robot's, not a leg's).  It is slow: ``region`` and
``plot`` draw the kind at tolerances down to :data:`FINEST_TOLERANCE` of the
rectangle's shorter side (the coarsest they work at, 0.002 on the demo: about
11 s of CPU with the demo's leg velocity, the kind being drawn only where the other
constraints leave designs, 45 s alone over the whole plane, with a progress bar;
asked without a tolerance, a region is drawn
there, :meth:`Conditioning.finest_tolerance`, with a note) and refuse finer ones
in one line; the subdivision's work is capped
(:data:`~gough_design.certify.conditioning_region.MAX_WORK`).
``tightest`` minimises :meth:`slack` (the branch and bound) and answers
unconfirmed (its confirming regions are finer).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Self, cast

import numpy as np
from numpy.typing import NDArray

from .. import tables
from .._types import Array
from ..answers import CheckRecord, Pose
from ..errors import ProblemError
from ..problem import Problem
from ..values import real, require_positive
from ..vocabulary import Verdict
from .coupling import refuse_unsupported
from .kind import BoundRow, Constraint, Rows, register

__all__ = ["Conditioning", "ConditioningCheck"]


def _det_root(problem: Problem, R1: Array, r1: Array) -> tuple[int, Array] | None:
    """Where a root of ``det J`` on a workspace piece is proved at the design (the piece
    from 0 and the witness point ``R1, r1, lambda`` or ``R1, r1, x, y, z``), or None
    (:func:`gough_design.rank.det_sign_test`)."""
    from ..rank import SINGULAR, det_sign_test

    R1f, r1f = np.asarray(R1, float)[:1], np.asarray(r1, float)[:1]
    verdict, _, piece, at = det_sign_test(problem, R1f, r1f)
    if verdict[0] != SINGULAR:
        return None
    x = np.zeros(8)
    x[0], x[1], x[2:5] = R1f[0], r1f[0], at[0]
    return int(piece[0]), x


#: Relative width to which ``check`` encloses the largest condition number.
CHECK_REL = 1e-6
#: Default relative width of ``verify``'s enclosure (as every kind's default).
VERIFY_REL = 1e-6
#: The finest tolerance of the region, relative to the design rectangle's shorter side
#: (the coarsest one ``region`` draws at: 1e-3 of it, region.working_tolerance).
FINEST_TOLERANCE = 1e-3


class ConditioningCheck(CheckRecord):
    """``conditioning``: the largest condition number of J and where."""

    max_condition: float | None  #: None (JSON null) where J loses rank
    singular: bool
    #: false where the branch and bound stopped at its cap: ``max_condition`` is then
    #: a value reached, the maximum may be higher, and ``ok`` holds only if its upper
    #: end is at most ``max``
    converged: bool
    ratio: float | None  #: max_condition / max; None where singular
    pose: Pose
    max: float
    length: float


@register
@dataclass(frozen=True, eq=False)
class Conditioning(Constraint):
    """``cond_2(J) <= max`` at every pose.

    Attributes
    ----------
    max : float
        The largest condition number (>= 1).
    length : float
        The characteristic length of J's rotational half (> 0, length units).
    """

    kind = "conditioning"
    keys = frozenset({"kind", "max", "length"})
    # The region: its own certified subdivision (certify/conditioning_region.py), through
    # the contour engine's closed_form hook.
    contour: ClassVar[bool] = True
    closed_form: ClassVar[bool] = True
    # choose checks it at each node (its verdicts), its region being too slow yet.
    drawn_in_choose: ClassVar[bool] = False
    # Drawn after the other closed-form kinds, where their region leaves designs.
    region_cost: ClassVar[int] = 1

    max: float
    length: float

    def __post_init__(self) -> None:
        m = real(self.max, "max")
        if not m >= 1:
            raise ProblemError("max", "a condition number is >= 1")
        require_positive(self.length, "length", "must be > 0")

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        m = tables.number(tables.required(table, "max", where), f"{where}.max")
        length = tables.number(tables.required(table, "length", where), f"{where}.length")
        return tables.build(lambda: cls(m, length), where)

    def check_problem(self, problem: Problem, where: str) -> None:
        super().check_problem(problem, where)
        if problem.robot.legs != 6:
            raise ProblemError(
                f"{where}.kind", f"conditioning needs six legs, the robot has {problem.robot.legs}"
            )
        refuse_unsupported(problem, self.kind)

    # --- check ---

    def exact_limit(self, drawing: bool = True) -> tuple[str, str] | None:
        # check's branch and bound is exact to its width; a region is not made of conics:
        # the certified contours draw it (closed_region).
        if drawing:
            return "kind", "the conditioning's region is not made of conics"
        return None

    def finest_tolerance(self, problem: Problem) -> float:
        """:data:`FINEST_TOLERANCE` of the rectangle's shorter side: the coarsest
        tolerance a region is drawn at (1e-3 of it, region.working_tolerance, written
        here: the kind does not import the region module); finer is out of reach yet, and
        a region asked without a tolerance is drawn there."""
        x0, y0, x1, y1 = problem.plane.bounds
        short = max(min(x1 - x0, y1 - y0), 1e-3 * problem.plane.diagonal)
        return FINEST_TOLERANCE * short

    def closed_region(
        self,
        problem: Problem,
        legs: Sequence[int],
        bounds: tuple[float, float, float, float],
        tolerance: float,
        progress: Any = None,
        mask: Any = None,
    ) -> Any:
        """The designs of ``bounds`` whose condition number stays at most ``max`` at every
        pose, every boundary point within ``tolerance`` of the true one
        (:func:`gough_design.certify.conditioning_region.conditioning_region`)."""
        from ..certify.conditioning_region import conditioning_region
        from ..errors import UnsupportedError

        finest = self.finest_tolerance(problem)
        if tolerance < finest * (1 - 1e-9):
            # Measured (bench/bench_coupled_kinds.py --region-conditioning, the demo):
            # about 45 s of CPU at 2e-3 (1e-3 of its shorter side), the graph boxes'
            # count growing about as tolerance^-1/2 and their sample lines' as
            # tolerance^-1: hours at the default 1e-6 of the diagonal.
            raise UnsupportedError(
                f"--tolerance: the conditioning's region is drawn at tolerances of at least "
                f"{finest:.3g} ({FINEST_TOLERANCE:g} of the design rectangle's shorter side) "
                f"yet, and this one asks {tolerance:.3g}: pass --tolerance {finest:.3g} or "
                "coarser (`gough-design check`, `verify`, `pave` and `tightest` take the "
                "kind at any tolerance)"
            )
        return conditioning_region(
            problem, self.length, self.max, bounds, tolerance, progress=progress, mask=mask
        )

    def slack(self, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
        """The largest condition number over the workspace minus ``max`` (every leg: the
        robot's; infinite where J loses rank)."""
        R1f = np.asarray(R1, float).ravel()
        r1f = np.asarray(r1, float).ravel()
        # Every leg asks for the same values (the robot's): the last designs' are kept.
        cache: dict[str, Any] = problem.workspace.memo(("conditioning.slack", self), dict)
        key = (R1f.tobytes(), r1f.tobytes())
        if cache.get("key") != key:
            cache["key"] = key
            cache["values"] = self._values(problem, R1f, r1f)
        out: Array = np.asarray(cache["values"]) - self.max
        return out

    def bound(self, leg: int) -> float:
        """``max``: :meth:`slack` plus it is the worst value ``tightest`` minimises."""
        return self.max

    def worst(self, problem: Problem, R1: Array, r1: Array, rel: float = CHECK_REL) -> Any:
        """The branch and bound's answer at designs (N,) (:class:`~.coupled.Worst`)."""
        from ..certify.conditioning_bnb import worst_condition

        return worst_condition(problem, self.length, R1, r1, rel=rel)

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        """The robot's verdict, on leg 0 (the others: true; the verdict couples the legs)."""
        R1a = np.asarray(R1, float)
        if leg != 0:
            return np.ones(R1a.shape, bool)
        from ..certify.conditioning_bnb import worst_condition
        from ..workspace import pieces

        R1f, r1f = R1a.ravel(), np.asarray(r1, float).ravel()
        step = max(1, 8192 // max(1, len(pieces(problem))))
        ok = np.empty(len(R1f), bool)
        for a in range(0, len(R1f), step):
            # A verdict only: each design stops once its enclosure is on one side of max.
            w = worst_condition(
                problem,
                self.length,
                R1f[a : a + step],
                r1f[a : a + step],
                rel=CHECK_REL,
                decide=self.max,
            )
            # Feasible from the enclosure only: its upper end at most max, or the search
            # converged (the value within CHECK_REL of the maximum) and its value is;
            # never from the lower end of a search stopped at its cap.
            ok[a : a + step] = (w.upper <= self.max) | (
                w.converged & np.isfinite(w.lower) & (w.value <= self.max)
            )
        out: NDArray[np.bool_] = ok.reshape(R1a.shape)
        return out

    def _values(self, problem: Problem, R1: Array, r1: Array) -> Array:
        """The largest condition number at designs (N,), in chunks of designs."""
        from ..workspace import pieces

        step = max(1, 8192 // max(1, len(pieces(problem))))
        out = np.empty(len(R1))
        for a in range(0, len(R1), step):
            w = self.worst(problem, R1[a : a + step], r1[a : a + step])
            out[a : a + step] = np.where(np.isinf(w.lower), np.inf, w.value)
        return out

    def ratios(self, problem: Problem, R1: Array, r1: Array) -> Array:
        """Per design (N, legs): the largest condition number over ``max``, in every column."""
        R1 = np.asarray(R1, float)
        ratio = self._values(problem, R1[:, 0], np.asarray(r1, float)[:, 0]) / self.max
        return np.repeat(ratio[:, None], R1.shape[1], axis=1)

    def report(self, problem: Problem, R1: Array, r1: Array) -> ConditioningCheck:
        """The largest condition number at the design (one plane: ``R1[0]``, ``r1[0]``)."""
        from ..workspace import pieces

        # A root of det J (a few ms) proves J loses rank: the value is infinite.  First
        # where a box is (the branch and bound about a singular surface in a box runs to
        # its cap: seconds), else only where the enclosure's upper end is infinite (a
        # finite one proves J regular).
        has_box = any(pc.solid for pc in pieces(problem))
        root = _det_root(problem, R1[:1], r1[:1]) if has_box else None
        w = None if root is not None else self.worst(problem, R1[:1], r1[:1])
        if w is not None and not math.isfinite(float(w.upper[0])) and not has_box:
            root = _det_root(problem, R1[:1], r1[:1])
        if root is not None:
            pc = pieces(problem)[root[0]]
            return {
                "kind": self.kind,
                "ok": False,
                "max_condition": None,
                "singular": True,
                "converged": True,
                "ratio": None,
                "pose": cast(Pose, pc.describe(pc.where_of(root[1]))),
                "max": self.max,
                "length": self.length,
            }
        assert w is not None
        value = float(w.value[0])
        upper = float(w.upper[0])
        singular = not math.isfinite(value) or not math.isfinite(float(w.lower[0]))
        converged = bool(w.converged[0]) or singular
        pc = pieces(problem)[int(w.target[0])]
        x = w.point[0]
        ok = not singular and (upper <= self.max or (converged and value <= self.max))
        return {
            "kind": self.kind,
            "ok": ok,
            "max_condition": None if singular else value,
            "singular": singular,
            "converged": converged,
            "ratio": None if singular else value / self.max,  # JSON has no infinity
            "pose": cast(Pose, pc.describe(pc.where_of(x))),
            "max": self.max,
            "length": self.length,
        }

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        if record.get("singular"):
            worst = f"singular (J loses rank), max {number(self.max)}"
        elif not record.get("converged", True):
            worst = (
                f"condition at least {number(record['max_condition'])} (not converged; "
                f"max {number(self.max)})"
            )
        else:
            worst = f"condition {number(record['max_condition'])} (max {number(self.max)})"
        return worst, "", pose(record.get("pose"))

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        value = record["max_condition"]
        ratio = math.inf if value is None else float(value) / self.max
        return [BoundRow("largest condition number", value, self.max, ratio, None, record["pose"])]

    def bounds_record(self) -> dict[str, Any]:
        return {"max": self.max, "length": self.length}

    # --- verify ---

    def certified_rows(self, rows: Rows) -> None:
        """None: the enclosures are :mod:`~gough_design.certify.coupled`'s, not target rows
        (``verify`` calls :meth:`certified_record`, ``pave`` :meth:`refine_paving`)."""

    def certified_record(
        self, problem: Problem, R1: Array, r1: Array, eps: float | None
    ) -> dict[str, Any] | None:
        """``max_condition``: the enclosure, its witness (pose, value) and verdict."""
        from ..certify.verify import enclosure
        from ..workspace import pieces

        rel = VERIFY_REL
        w = self.worst(problem, np.asarray(R1[:1], float), np.asarray(r1[:1], float), rel=rel)
        lo, hi = float(w.lower[0]), float(w.upper[0])
        if eps is not None and math.isfinite(lo):
            # An explicit width: refine until it holds (relative to the value).
            rel2 = max(eps / max(lo, 1.0), 1e-15)
            if rel2 < rel:
                w = self.worst(
                    problem, np.asarray(R1[:1], float), np.asarray(r1[:1], float), rel=rel2
                )
                lo, hi = float(w.lower[0]), float(w.upper[0])
        pc = pieces(problem)[int(w.target[0])]
        x = w.point[0]
        singular = math.isinf(lo)
        if singular:
            # J has lost rank at the witness (to rounding): the value is infinite and
            # the certified lower end at that pose bounds it from below (finite: JSON).
            lo = self._lower_at(problem, int(w.target[0]), x)
        elif not math.isfinite(hi):
            singular = _det_root(problem, np.asarray(R1[:1]), np.asarray(r1[:1])) is not None
        if singular:
            hi = math.inf
        rec = enclosure(lo, hi)
        rec["singular"] = singular
        rec["converged"] = bool(w.converged[0])
        rec["witness"] = {
            "pose": pc.describe(pc.where_of(x)),
            "euler_deg": [float(v) for v in (pc.euler_deg if pc.euler_deg is not None else [])],
            "euler_seq": pc.euler_seq,
            "value": float(w.value[0]) if math.isfinite(float(w.value[0])) else None,
        }
        ok: bool | None = True if hi <= self.max else (False if lo > self.max else None)
        if singular:
            ok = False  # infinite where J loses rank
        verdict = Verdict.of(ok)
        rec["verdict"] = verdict
        out: dict[str, Any] = {"kind": self.kind, "max_condition": rec}
        out.update(self.bounds_record())
        out["verdict"] = verdict
        out["ok"] = verdict.ok
        return out

    def _lower_at(self, problem: Problem, piece: int, x: Array) -> float:
        """The certified lower end of the condition number at the pose ``x`` (the witness
        ``R1, r1, lambda`` or ``R1, r1, x, y, z``) of ``piece``."""
        from ..certify.conditioning_bnb import enclose
        from ..certify.coupled import frame

        t = np.asarray(x[2:5], float)[None]
        enc = enclose(
            frame(problem), np.array([piece]), np.asarray(x[None, :2], float), t, t, self.length
        )
        return float(max(enc.lower[0], 1.0))

    # --- pave ---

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
        """Inner and boundary boxes tested over the whole box of designs.

        Per design box D: inner if ``cond <= max`` over every pose box of
        ``D x W`` (the upper ends of :func:`~.coupled.condition_enclosure`
        after bisecting the pose boxes up to a cap); outer if at one pose,
        the lower end over D exceeds ``max``; else bisected down to ``eps``,
        then boundary.
        """
        from ..certify.coupled import classify_designs

        return classify_designs(problem, self.length, self.max, boxes, classes, eps, report, stats)

    def verify_floor(self, name: str, problem: Problem, r1: Array, size: float) -> float:
        return 1.0

    # --- tightest ---

    tight_sides = ("max",)

    def with_bound(self, side: str, t: float) -> Conditioning:
        return dataclasses.replace(self, max=t)

    def label(self) -> str:
        return f"condition number ≤ {self.max:g}"

    def with_max(self, m: float) -> Conditioning:
        """The constraint with another bound."""
        return dataclasses.replace(self, max=m)
