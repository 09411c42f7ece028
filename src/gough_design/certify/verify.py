"""``verify``: certified enclosures of every constraint's worst value at one design.

For a design (R1, r1) every constraint's worst value over the whole
workspace (every segment point or box point, every orientation of an
orientation range, every velocity and twist, every leg) is enclosed in an
interval ``[lower, upper]`` at most ``eps`` wide, by branch and bound with
interval arithmetic (:mod:`.bnb`).  ``lower`` is reached: it is a rigorous
lower bound of the value at the *witness* pose reported with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..answers import VerifyAnswer, VerifyRecord, design_record
from ..errors import ProblemError
from ..kinematics import segment_cos_extremes, segment_length_extremes
from ..problem import Problem, RobotKind
from ..values import per_leg
from ..vocabulary import Transform, Verdict
from .bnb import Bound, maximize
from .intervals import down, up
from .models import PATH, Model, Quantity, quiet

if TYPE_CHECKING:
    from ..constraints.kind import Constraint

__all__ = ["DEFAULT_RELATIVE_EPS", "verify"]

#: Default width of an enclosure, relative to the value's magnitude.
DEFAULT_RELATIVE_EPS = 1e-6
# Below this magnitude the default (relative) width is taken as absolute.
_TINY = 1e-12


def reported(q: Quantity, L: float, U: float) -> tuple[float, float]:
    """The reported interval of a quantity from the enclosure of its maximum objective."""
    if q.transform is Transform.MAX:
        return L, U
    if q.transform is Transform.MIN:
        return -U, -L
    # angle: the targets maximise -cos; the largest angle is arccos(-max).
    lo = math.degrees(math.acos(min(1.0, max(-1.0, -L))))
    hi = math.degrees(math.acos(min(1.0, max(-1.0, -U))))
    # acos and degrees are within an ulp or two: step four floats outward.
    for _ in range(4):
        lo, hi = float(down(lo)), float(up(hi))
    return max(lo, 0.0), min(hi, 180.0)


def _floors(problem: Problem, model: Model, R1: Array, r1: Array) -> list[float]:
    """The magnitude below which each quantity's default tolerance is absolute.

    Relative widths mean nothing at a value of 0 (a leg along a joint axis
    everywhere: angle 0).  The floor is a thousandth of the quantity's
    natural scale (the velocity's norm, the size of robot and workspace),
    and 10 degrees for angles: near 0 an angle is known from its cosine to
    ``sqrt(2 ulp)`` only, about 1e-6 degree.
    """
    corners = [p.start for p in problem.segments] + [p.end for p in problem.segments]
    corners += [b.lo for b in problem.boxes] + [b.hi for b in problem.boxes]
    size = max(float(np.linalg.norm(c)) for c in corners) + float(np.max(np.abs(R1)))
    size += float(np.max(np.abs(r1)))
    if problem.robot.leg_length is not None:
        size += float(np.max(problem.robot.leg_length))
    out = []
    for q in model.quantities:
        if q.constraint < 0:  # reachability: the smallest discriminant, a squared length
            out.append(1e-3 * size * size)
        else:
            c = problem.constraints[q.constraint]
            out.append(c.verify_floor(q.name, problem, r1, size))
    return out


def _tolerance(eps: float | None, floor: float) -> Any:
    def width_ok(lo: float, hi: float) -> bool:
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return False
        magnitude = max(abs(lo), abs(hi), floor, _TINY)
        tol = eps if eps is not None else DEFAULT_RELATIVE_EPS * magnitude
        return hi - lo <= tol

    return width_ok


def verify(
    problem: Problem,
    R1: float | Sequence[float],
    r1: float | Sequence[float],
    eps: float | None = None,
) -> VerifyAnswer:
    """Certified worst values of every constraint at one design.

    Parameters
    ----------
    problem : Problem
        Any problem: Gough or sliding robot, fixed orientations or ranges,
        translation velocities or twists.
    R1, r1 : float, or one per leg
        The design (per-leg values for ``planes = "per_leg"``).
    eps : float, optional
        Largest width of each enclosure, in the quantity's unit (speed,
        length, degrees, rail coordinate).  Default: ``1e-6`` of the value's
        magnitude; below a floor (a thousandth of the quantity's natural
        scale: the velocity's norm, the size of robot and workspace; 10
        degrees for angles) ``1e-6`` of the floor.

    Returns
    -------
    VerifyAnswer
        JSON-ready: ``verdict`` (``"feasible"``: proved; ``"infeasible"``:
        proved; ``"undecided"``: a bound lies inside an enclosure of width
        ``eps``), ``feasible`` (true, false or null), ``design``, ``eps`` and
        one record per constraint with its enclosures, witnesses and
        verdict (and each bounded quantity's own ``verdict``); sliding
        robots add ``reachability`` (the smallest discriminant of
        ``|A_iB_i| = L_i``, which must be positive).  An infinite end of an
        enclosure is ``None`` (its width too) and its ``unbounded`` is true.

    Examples
    --------
    >>> from gough_design import demo_problem, check
    >>> answer = verify(demo_problem(), 1.8, 0.3)
    >>> answer["verdict"]
    'feasible'
    >>> speed = answer["constraints"][0]["max_speed"]
    >>> exact = check(demo_problem(), 1.8, 0.3)["constraints"][0]["max_speed"]
    >>> speed["lower"] <= exact <= speed["upper"], speed["upper"] - speed["lower"] <= 1e-6 * exact
    (True, True)
    >>> speed["witness"]["leg"], speed["witness"]["pose"]
    (2, {'segment': 1, 'lambda': 0.0})
    """
    if eps is not None and not (math.isfinite(eps) and eps > 0):
        raise ProblemError("eps", f"must be a positive number, got {eps!r}")
    with quiet():
        return _verify(problem, R1, r1, eps)


def _verify(
    problem: Problem,
    R1: float | Sequence[float],
    r1: float | Sequence[float],
    eps: float | None,
) -> VerifyAnswer:
    legs = problem.robot.legs
    R1v = per_leg(R1, legs, "R1")
    r1v = per_leg(r1, legs, "r1")
    model = Model(problem, range(legs), for_pave=False)
    T = model.targets
    qs = model.quantities
    floors = _floors(problem, model, R1v, r1v)
    checks = [
        _tolerance(None if eps is None else eps * q.share, f)
        for q, f in zip(qs, floors, strict=True)
    ]

    # A quantity derived from another (max_ratio from max_speed, divided by the
    # one bound): an explicit eps holds for both, so the source is enclosed until
    # the derived one is also at most eps wide (else eps / bound wide, when the
    # bound is below 1).
    ratio_of: dict[int, float] = {}
    if eps is not None:
        for j, c in enumerate(problem.constraints):
            own = {q.name: i for i, q in enumerate(qs) if q.constraint == j}
            for source, divisor in c.derived(own).values():
                if source in own:
                    ratio_of[own[source]] = divisor

    def done(q: int, L: float, U: float) -> bool:
        lo, hi = reported(qs[q], L, U)
        if q in ratio_of:
            rlo, rhi = derived_ratio(lo, hi, ratio_of[q])
            assert eps is not None
            if not rhi - rlo <= eps:
                return False
        return bool(checks[q](lo, hi))

    lo = T.box_lo.copy()
    hi = T.box_hi.copy()
    lo[:, 0] = hi[:, 0] = R1v[T.leg]
    lo[:, 1] = hi[:, 1] = r1v[T.leg]
    bounds: dict[int, Bound] = {}
    sliding = problem.robot.kind is RobotKind.SLIDING
    reach_q = [i for i, q in enumerate(qs) if q.constraint == -1]
    reachable: bool | None = True
    if sliding:
        sel = np.flatnonzero(np.isin(T.quantity, reach_q))
        bounds.update(maximize(model, sel, lo[sel], hi[sel], done))
        rlo, rhi = reported(qs[reach_q[0]], bounds[reach_q[0]].lower, bounds[reach_q[0]].upper)
        reachable = True if rlo > 0 else (False if rhi < 0 else None)
    if reachable:
        sel = np.flatnonzero(~np.isin(T.quantity, reach_q))
        if len(sel):
            seeds = closed_form_seeds(model, sel, lo)
            bounds.update(maximize(model, sel, lo[sel], hi[sel], done, seeds=seeds))
    records = [
        _own_record(c, problem, R1v, r1v, eps) or _record(problem, model, j, c, bounds, reachable)
        for j, c in enumerate(problem.constraints)
    ]
    out: dict[str, Any] = {}
    verdicts = [r["verdict"] for r in records]
    if sliding:
        q = reach_q[0]
        rec = _quantity(model, q, bounds[q])
        rec["verdict"] = Verdict.of(reachable)
        out["reachability"] = rec
        verdicts.append(rec["verdict"])
    verdict = Verdict.all_of(verdicts)
    head: dict[str, Any] = {
        "verdict": verdict,
        "feasible": verdict.ok,
        "design": design_record(R1v, r1v),
        # One shape either way: {"relative": 1e-06} by default, {"absolute": EPS} asked.
        "eps": {"absolute": eps} if eps is not None else {"relative": DEFAULT_RELATIVE_EPS},
        "constraints": records,
    }
    head.update(out)
    head["stats"] = {"evaluations": model.evaluations, "point_evaluations": model.point_evaluations}
    return cast(VerifyAnswer, head)


_SEEDED = ("speed", "twist", "length", "cos_base", "cos_platform")


def closed_form_seeds(
    model: Model, targets: NDArray[np.int64], lo: Array
) -> tuple[NDArray[np.int64], Array]:
    """The exact worst ``lambda`` of fixed-orientation segments, as starting points.

    At a fixed orientation the velocity of B (a translation, or a twist:
    ``v + omega x CB`` does not depend on lambda) and the joint axes are
    constant along a segment, so the worst cosine is at lambda in
    ``{0, 1, lambda*}`` and the shortest leg at the foot of the perpendicular
    (:mod:`gough_design.kinematics`).  Computed in floats, for all targets
    at once: these only seed the rigorous lower bound, which evaluates them
    in interval arithmetic.
    """
    T = model.targets
    robot = model.problem.robot
    targets = np.asarray(targets, np.int64)
    seeded = np.array(
        [g.piece_kind == "segment" and not g.ranged and g.family in _SEEDED for g in model.groups],
        bool,
    )
    t = targets[seeded[T.group[targets]]] if len(targets) else targets
    if not len(t):
        return t, np.zeros((0, lo.shape[1]))
    family = np.array([g.family for g in model.groups])[T.group[t]]
    segs = [pc for pc in model.pieces if not pc.solid]  # pieces begin with them
    piece = T.piece[t]
    rot = np.stack([s.rotation for s in segs])[piece]
    start = np.stack([s.start for s in segs])[piece]
    d = np.stack([s.end for s in segs])[piece] - start
    leg = T.leg[t]
    R1, r1 = lo[t, 0], lo[t, 1]
    w = np.einsum("nij,nj->ni", rot, robot.platform_dirs[leg])
    X0 = start - (R1[:, None] * robot.base_dirs[leg] - r1[:, None] * w)
    sign = T.sign[t]
    lam = np.full(len(t), np.nan)
    is_len = family == "length"
    if is_len.any():
        _, foot, _, lam_max = segment_length_extremes(X0[is_len], d[is_len])
        lam[is_len] = np.where(sign[is_len] < 0, foot, lam_max)
    a = np.array(T.params["V"][t], float)
    twist = family == "twist"
    if twist.any():
        omega = T.params["omega"].mid[t[twist]]  # rad/s
        a[twist] += np.cross(omega, r1[twist, None] * w[twist])
    base = family == "cos_base"
    a[base] = T.params["axis"][t[base]]
    plat = family == "cos_platform"
    a[plat] = np.einsum("nij,nj->ni", rot[plat], T.params["axis"][t[plat]])
    norm = np.linalg.norm(a, axis=1)
    cos = ~is_len & (norm > 0)
    if cos.any():
        _, lam_hi, _, lam_lo = segment_cos_extremes(X0[cos], d[cos], a[cos] / norm[cos, None])
        lam[cos] = np.where(sign[cos] > 0, lam_hi, lam_lo)
    ok = ~np.isnan(lam)
    x = lo[t[ok]].copy()
    x[:, 2] = np.clip(lam[ok], 0.0, 1.0)
    return t[ok], x


def _pose(model: Model, target: int, x: Array) -> dict[str, Any]:
    """The witness of a target at the item point ``x``: leg, pose (named as by check), angles."""
    T = model.targets
    pc = model.pieces[int(T.piece[target])]
    rec: dict[str, Any] = {"leg": int(T.leg[target]) + 1}
    rec["pose"] = pc.describe(pc.where_of(x))
    rec["euler_deg"] = [float(v) for v in x[5:8]]
    rec["euler_seq"] = pc.euler_seq
    m = int(T.motion[target])
    family = model.groups[int(T.group[target])].family
    if m == PATH and family in ("speed", "s_speed", "twist", "s_twist"):
        rec["velocity"] = "path"  # the segment's path velocity or twist
    elif family in ("speed", "s_speed"):
        rec["velocity"] = m + 1
    elif family in ("twist", "s_twist"):
        rec["twist"] = -m
    return rec


def end(x: float) -> float | None:
    """An end of an enclosure as JSON has it: ``None`` (``null``) for an infinite end.

    Which infinity is meant follows from the side: a lower end is ``-inf``,
    an upper end ``+inf``.
    """
    return float(x) if math.isfinite(x) else None


def enclosure(lo: float, hi: float) -> dict[str, Any]:
    """``lower``, ``upper``, ``width`` and ``unbounded`` of an enclosure, JSON-ready.

    An infinite end (an enclosure unbounded on that side, e.g. a rail speed
    near a singular pose) is ``None``, and so is the width; ``unbounded`` is
    true when either end is infinite.

    Examples
    --------
    >>> enclosure(0.25, 0.5)
    {'lower': 0.25, 'upper': 0.5, 'width': 0.25, 'unbounded': False}
    >>> enclosure(7069.4, float("inf"))
    {'lower': 7069.4, 'upper': None, 'width': None, 'unbounded': True}
    """
    unbounded = not (math.isfinite(lo) and math.isfinite(hi))
    return {
        "lower": end(lo),
        "upper": end(hi),
        "width": None if unbounded else hi - lo,
        "unbounded": unbounded,
    }


def _quantity(model: Model, q: int, b: Bound) -> dict[str, Any]:
    quantity = model.quantities[q]
    lo, hi = reported(quantity, b.lower, b.upper)
    vlo, vhi = reported(quantity, *b.witness_value)
    witness = _pose(model, b.witness_target, b.witness_point)
    witness["value"] = [end(vlo), end(vhi)]
    rec = enclosure(lo, hi)
    rec["converged"] = b.converged
    rec["witness"] = witness
    return rec


def derived_ratio(lo: float, hi: float, bound: float) -> tuple[float, float]:
    """The enclosure of ``max_speed / bound`` from the one of ``max_speed``, outward."""
    return float(down(lo / bound)), float(up(hi / bound))


class _Found:
    """One constraint's enclosures, as its kind reads them (``constraints.kind.Enclosures``)."""

    def __init__(self, model: Model, j: int, bounds: dict[int, Bound]) -> None:
        self._model = model
        self._bounds = bounds
        self._index = {q.name: i for i, q in enumerate(model.quantities) if q.constraint == j}
        self.names: Sequence[str] = list(self._index)

    def value(self, name: str) -> tuple[float, float]:
        q = self._index[name]
        return reported(self._model.quantities[q], self._bounds[q].lower, self._bounds[q].upper)

    def witness_value(self, name: str) -> tuple[float, float]:
        q = self._index[name]
        return reported(self._model.quantities[q], *self._bounds[q].witness_value)

    def record(self, name: str) -> dict[str, Any]:
        q = self._index[name]
        return _quantity(self._model, q, self._bounds[q])

    def enclosure(self, lo: float, hi: float) -> dict[str, Any]:
        return enclosure(lo, hi)

    def divided(self, name: str, divisor: float) -> tuple[float, float]:
        return derived_ratio(*self.value(name), divisor)


def _own_record(
    c: Constraint, problem: Problem, R1: Array, r1: Array, eps: float | None
) -> VerifyRecord | None:
    """The record of a kind that encloses its quantities itself (``certified_record``)."""
    own = c.certified_record(problem, R1, r1, eps)
    return None if own is None else cast(VerifyRecord, own)


def _record(
    problem: Problem,
    model: Model,
    j: int,
    c: Constraint,
    bounds: dict[int, Bound],
    reachable: bool | None,
) -> VerifyRecord:
    if not reachable:
        rec: dict[str, Any] = {"kind": c.kind}
        rec["verdict"] = Verdict.of(reachable)
        rec["ok"] = False if reachable is False else None
        rec["reason"] = "some pose is unreachable" if reachable is False else "reachability"
        return cast(VerifyRecord, rec)
    return cast(VerifyRecord, c.verify_record(_Found(model, j, bounds)))
