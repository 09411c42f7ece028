"""``kind = "rail_stroke"``: sliding robots, ``min <= s_i <= max`` for every pose.

``s_i`` is the base joint's coordinate on its rail (seed section 5).  The
conic engine solves Gough robots only; the certified engine bounds it
(``verify``, ``pave``).  ``region``, ``plot`` and ``plot --levels`` draw it
from convex pieces in closed form (:mod:`.rail_region`: a continuous slack
whose zero set is the whole boundary, reach and stroke, and certified
polygons of the pieces), through the contour engine's ``closed_form`` hook.
:meth:`RailStroke.slack` is the exact slack in ``s`` on segments with fixed
orientations; :meth:`RailStroke.feasible` reads boxes too
(:func:`.rail_region.rail_slack`).

The exact slack on a segment: with ``D(lambda) = D0 + lambda d`` (``D = OB -
R1 u``), ``a = e.D = a0 + a1 lambda`` and ``q = |e x D|^2 = q0 + 2 q1 lambda
+ q2 lambda^2``, the rail coordinate is ``s = a -+ sqrt(L^2 - q)`` (``low``:
minus).  The discriminant ``L^2 - q`` is concave in lambda: its minimum is
at an end, so a segment is reachable iff both ends are.  ``ds/dlambda = 0``
gives ``a1 sqrt(L^2 - q) = +-(q1 + q2 lambda)``, squared a quadratic,
``q2 (a1^2 + q2) lambda^2 + 2 q1 (a1^2 + q2) lambda + q1^2 - a1^2 (L^2 - q0) = 0``:
the extremes of ``s`` are among the ends and its roots in [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..problem import Branch, RobotKind
from .kind import BoundRow, Rows, register
from .leg_length import RangeConstraint, check_range, range_label, range_rows

if TYPE_CHECKING:
    from ..answers import CheckRecord, Pose
    from ..problem import Problem


@register
@dataclass(frozen=True)
class RailStroke(RangeConstraint):
    """Sliding robots: ``min <= s_i <= max`` for every pose; either may be ``None``."""

    kind = "rail_stroke"
    keys = frozenset({"kind", "min", "max"})
    robots = frozenset({RobotKind.SLIDING})
    exact_robots = frozenset({RobotKind.SLIDING})
    contour = True
    closed_form = True
    names = ("min_s", "max_s")
    word = "s"
    bound_labels = ("smallest rail coordinate s (a minimum)", "largest rail coordinate s")

    def __post_init__(self) -> None:
        check_range(self, None)

    def certified_rows(self, rows: Rows) -> None:
        range_rows(rows, self.min, self.max, "s_stroke", self.names)

    def slack(self, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
        """The largest of ``s - max`` and ``min - s`` over the poses (N,); ``+inf``
        where a pose is out of reach (no real ``s``), so positive where violated.

        Segments with fixed orientations only (boxes are not read); the
        closed form of the module's docstring.
        """
        R1 = np.asarray(R1, float)
        r1 = np.asarray(r1, float)
        robot = problem.robot
        assert robot.rail_dirs is not None and robot.leg_length is not None
        e = robot.rail_dirs[leg]
        L2 = float(robot.leg_length[leg]) ** 2
        u = robot.base_dirs[leg]
        v = robot.platform_dirs[leg]
        sign = -1.0 if robot.rail_branch is Branch.LOW else 1.0
        out = np.full(R1.shape, -np.inf)
        with np.errstate(invalid="ignore"):
            for seg in problem.segments:
                w = seg.rotation @ v
                # D0 = start + r1 w - R1 u, d = end - start (N, 3) and (3,)
                D0 = seg.start[None, :] + r1[:, None] * w[None, :] - R1[:, None] * u[None, :]
                d = seg.end - seg.start
                c0 = np.cross(e, D0)
                c1 = np.cross(e, d)
                a0, a1 = D0 @ e, float(d @ e)
                q0 = np.einsum("ij,ij->i", c0, c0)
                q1 = c0 @ c1
                q2 = float(c1 @ c1)
                # The critical points: roots of A lam^2 + B lam + C in [0, 1].
                A = q2 * (a1 * a1 + q2)
                B = 2.0 * q1 * (a1 * a1 + q2)
                C = q1 * q1 - a1 * a1 * (L2 - q0)
                lams = [np.zeros_like(R1), np.ones_like(R1)]
                if A > 0:
                    root = np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0))
                    lams += [(-B - root) / (2.0 * A), (-B + root) / (2.0 * A)]
                elif a1 * a1 + q2 > 0 and q1.any():
                    lams.append(np.where(B != 0, -C / np.where(B != 0, B, 1.0), 0.0))
                reach = np.minimum(L2 - q0, L2 - (q0 + 2.0 * q1 + q2)) > 0
                for lam in lams:
                    lam = np.clip(np.nan_to_num(lam, nan=0.0), 0.0, 1.0)
                    disc = L2 - (q0 + 2.0 * q1 * lam + q2 * lam * lam)
                    s = a0 + a1 * lam + sign * np.sqrt(np.maximum(disc, 0.0))
                    if self.max is not None:
                        out = np.maximum(out, s - self.max)
                    if self.min is not None:
                        out = np.maximum(out, self.min - s)
                out = np.where(reach, out, np.inf)
        return out

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        """The exact verdict of one leg at designs (any shape): every pose reachable and
        its rail coordinate within the range (segments and boxes, fixed orientations;
        the continuous slack of :func:`.rail_region.rail_slack`)."""
        from .rail_region import rail_slack

        R1a, r1a = np.broadcast_arrays(np.asarray(R1, float), np.asarray(r1, float))
        h = rail_slack(problem, leg, self.min, self.max, R1a.ravel(), r1a.ravel())
        ok: NDArray[np.bool_] = h <= 0
        return ok.reshape(R1a.shape)

    def report(self, problem: Problem, R1: Array, r1: Array) -> CheckRecord:
        """The ``check`` record: the smallest and largest ``s`` over legs and poses and
        where, and the reach (the smallest discriminant ``L^2 - |e x D|^2``, where).

        Exact (:func:`.rail_check.rail_worst`: corners, and the least root of a
        convex function along the rail).  A pose out of reach is a violation:
        ``reachable`` is false and ``min_s``, ``max_s`` (and their legs and
        poses) are ``None``, as ``verify`` gives no enclosure then.
        """
        from .rail_check import rail_worst

        legs = problem.robot.legs
        worst = [
            rail_worst(problem, leg, np.array([R1[leg]], float), np.array([r1[leg]], float))
            for leg in range(legs)
        ]
        discs = [float(w.min_disc[0]) for w in worst]
        kd = int(np.argmin(discs))
        reach = discs[kd] >= 0
        record: dict[str, Any] = {"kind": self.kind}
        if reach:
            mins = [float(w.min_s[0]) for w in worst]
            maxs = [float(w.max_s[0]) for w in worst]
            record |= self.extremes_record(
                mins, maxs, lambda leg, side: worst[leg].pose(problem, leg, side)
            )
        else:
            record |= {
                "ok": False,
                "min_s": None,
                "max_s": None,
                "min_leg": None,
                "min_pose": None,
                "max_leg": None,
                "max_pose": None,
            }
        record |= {
            "reachable": bool(reach),
            "min_discriminant": discs[kd],
            "discriminant_leg": kd + 1,
            "discriminant_pose": worst[kd].pose(problem, kd, "disc"),
            **self.bounds_record(),
        }
        out: CheckRecord = record  # type: ignore[assignment]
        return out

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        """One row per bound; the ratio is ``1 + (s - max) / w`` (``1 + (min - s) / w``),
        ``w`` the stroke ``max - min`` if both bounds are given, else the bound's
        magnitude (1 for a bound of 0): ``s`` may be negative or zero, so its
        quotient with the bound means nothing.  Infinite for a pose out of reach."""
        if not record["reachable"]:
            row = BoundRow(
                "reach (smallest discriminant)",
                float(record["min_discriminant"]),
                0.0,
                math.inf,
                record["discriminant_leg"],
                record["discriminant_pose"],
            )
            return [row]
        return super().bound_rows(record)

    def bound_ratio(self, side: str, value: float, bound: float) -> float:
        gap = value - bound if side == "max" else bound - value
        return 1.0 + gap / self._ratio_scale()

    def ratios(self, problem: Problem, R1: Array, r1: Array) -> Array:
        """Per design and leg (N, legs) the worst ratio of :meth:`bound_rows` (``choose``'s
        ``ratio_K_rail_stroke``), infinite where a pose is out of reach; ``R1``, ``r1``
        are (N, legs)."""
        from .rail_check import RailLeg

        R1 = np.asarray(R1, float)
        r1 = np.asarray(r1, float)
        w = self._ratio_scale()
        out = np.empty(R1.shape)
        with np.errstate(invalid="ignore"):
            for leg in range(problem.robot.legs):
                disc, lo, hi = RailLeg(problem, leg).extremes(R1[:, leg], r1[:, leg])
                ratio = np.full(len(R1), -np.inf)
                if self.max is not None:
                    ratio = np.maximum(ratio, 1.0 + (hi - self.max) / w)
                if self.min is not None:
                    ratio = np.maximum(ratio, 1.0 + (self.min - lo) / w)
                out[:, leg] = np.where(disc >= 0, ratio, np.inf)
        return out

    def _ratio_scale(self) -> float:
        if self.min is not None and self.max is not None and self.max > self.min:
            return self.max - self.min
        bound = self.max if self.max is not None else self.min
        return abs(bound) if bound else 1.0

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        if not record["reachable"]:
            worst = f"out of reach (discriminant {number(record['min_discriminant'])})"
            return worst, str(record["discriminant_leg"]), pose(record["discriminant_pose"])
        return super().row(record, number, pose)

    def closed_region(
        self,
        problem: Problem,
        legs: Sequence[int],
        bounds: tuple[float, float, float, float],
        tolerance: float,
        progress: Any = None,
        mask: Any = None,
    ) -> Any:
        from .rail_region import rail_region

        del mask  # drawn over the whole of ``bounds`` (closed form, fast)
        return rail_region(problem, legs, self.min, self.max, bounds, tolerance)

    def label(self) -> str:
        return range_label("rail stroke s", self.min, self.max)
