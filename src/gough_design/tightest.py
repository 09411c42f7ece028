"""The tightest bound any design allows for one constraint, and a design attaining it.

For ``leg_velocity``, ``joint_angle`` and ``leg_length`` the smallest bound
that a design meets is its exact pointwise worst value ``f`` (the largest leg
speed, joint angle or length over the workspace; for a leg-length *minimum*,
the smallest length, maximised).  So the tightest bound is the minimum of
``f`` over the correct region of the *other* constraints (the constraint's
own other bound included, as written).

1. ``f`` is evaluated on a grid over the rectangle, at the designs the other
   constraints allow (exact pointwise verdict);
2. the best grid points are refined by a local minimisation (Nelder-Mead on
   the exact ``f``, infinite outside the other constraints' region);
3. the exact engine confirms: the correct region with the bound set to
   ``b (1 - 1e-6)`` must be empty, and the design must meet ``b (1 + 1e-6)``
   by the constraint kinds' own pointwise verdict.  If it is not, the lowest ``f`` among
   points of that region (its vertices, inner points and a grid over it),
   refined again, becomes the new candidate, and the test repeats.

The answer's bound is ``f`` at the design returned, so the design meets every
constraint with that bound, and no design meets ``bound * (1 - 1e-6)`` (to
the exact engine's tolerance, here ``1e-7`` of the rectangle's diagonal).

Where the other constraints leave no design at all, no bound of constraint K
helps: that is an answer too (``"bound": None``, ``"design": None`` and the
``"reason"``), found first, by the exact region of the others in every
design plane, before any grid is evaluated (on a long path the grid costs
many such regions).

Never a singular robot (:mod:`.singular`).  On a shared plane the designs
within ``1e-3`` of the diagonal of ``R1 = 0`` or ``r1 = 0`` (where the
Jacobian loses rank at every pose) are left out of the search and of the
confirming regions: the bound is the tightest over the designs that keep that
margin, attained on its edge where the infimum over regular designs would be
approached at a singular design, not attained.  The design found is then
tested at the choose step's sampled poses; if the Jacobian loses rank at one,
the best grid design where it does not is returned instead, unconfirmed.
Where every design the other constraints leave is singular, the answer has
``"bound": null``, ``"design": null`` and a ``"reason"``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from ._types import Array
from .answers import TightestAnswer, plane_designs
from .constraints import Constraint
from .errors import ArgumentError, UnsupportedError
from .features import WorstCase
from .problem import Problem, RobotKind
from .progress import Progress, part
from .region import FINEST_RELATIVE_TOLERANCE, plane_size, region_of_plane, require_exact
from .singular import RANK_RATIO, singular_at_poses, singular_band, structurally_singular
from .vocabulary import Side

__all__ = ["RELATIVE_ACCURACY", "side_of", "tightest"]


#: The answer's bound is certified to this relative accuracy.
RELATIVE_ACCURACY = 1e-6
# Tolerance of the confirming regions, as a share of the diagonal.
_CONFIRM_TOLERANCE = 1e-7
_GRID = 64
# Designs of the grid evaluated at once (8 parts: the progress bar's steps).
_CHUNK = _GRID * _GRID // 8
_ROUNDS = 40


def side_of(c: Constraint, bound: Side | str | None, key: str) -> Side:
    """The bound of ``c`` to tighten (``None``: the kind's default), checked.

    ``MAX``: the smallest maximum; ``MIN``: the largest minimum (leg length
    only).  ``key`` names the constraint in the one-line errors.
    """
    b = Side(bound) if isinstance(bound, str) else bound
    sides = type(c).tight_sides
    if b is None:
        b = Side(c.default_side())
    if b.value not in (sides or ("max",)):
        only = {"max": "maximum", "min": "minimum"}[sides[0] if sides else "max"]
        raise ArgumentError(
            "bound", f"a {c.kind} constraint has a {only} only", key=key, value=b.value
        )
    if not sides:
        raise UnsupportedError(f"{key}: tightest does not handle {c.kind!r}")
    return b


def tightest(
    problem: Problem,
    constraint: int,
    bound: Side | str | None = None,
    progress: Progress | None = None,
) -> TightestAnswer:
    """The smallest bound of one constraint any design allows, and a design attaining it.

    Parameters
    ----------
    problem : Problem
    constraint : int
        The constraint, counted from 1 in file order.
    bound : {"max", "min"}, optional
        For ``leg_length``: which bound (default ``max`` if the constraint
        has one); the others have a maximum only.
    progress : callable, optional
        ``progress(share, text)``, called as the work goes on (a progress bar).

    Returns
    -------
    dict
        ``{"constraint": K, "kind": ..., "bound": b, "design": {"R1", "r1"}}``
        (per-leg planes: ``"design"`` is a list of ``{"leg", "R1", "r1"}``),
        plus ``"which"`` (``"max"`` or ``"min"``) and ``"confirmed"``: the
        exact region at ``b (1 - 1e-6)`` (``b (1 + 1e-6)`` for a minimum)
        was empty and the design meets ``b (1 + 1e-6)`` (``b (1 - 1e-6)``)
        by the kinds' pointwise verdict.  ``b`` is the worst value at the design, so the design
        meets every constraint with the bound ``b``.  ``"reason"`` is ``None``.

        Where the other constraints leave no design, whatever the bound of
        constraint ``K``: ``"bound"`` and ``"design"`` are ``None`` and
        ``"reason"`` says why in words.

    Raises
    ------
    ProblemError
        An :class:`~gough_design.errors.ArgumentError` naming the parameter
        (``field``): no constraint ``K`` (``"constraint"``), or a bound the
        kind does not have (``"bound"``).

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> answer = tightest(demo_problem(), 1)
    >>> answer["kind"], round(answer["bound"], 4), answer["confirmed"]
    ('leg_velocity', 0.2919, True)

    Other constraints that no design meets leave nothing to tighten:

    >>> import dataclasses
    >>> from gough_design import LegLength
    >>> p = demo_problem()
    >>> p = dataclasses.replace(p, constraints=(*p.constraints, LegLength(max=0.01)))
    >>> answer = tightest(p, 1)
    >>> answer["bound"], answer["design"], answer["reason"]  # doctest: +ELLIPSIS
    (None, None, 'no design meets the other constraints...')
    """
    # A sliding robot: rail_tightest (its confirming regions draw the rail speed too).
    require_exact(problem, drawing=problem.robot.kind is RobotKind.GOUGH)
    key = f"constraint[{constraint}]"
    if not 1 <= constraint <= len(problem.constraints):
        raise ArgumentError(
            "constraint",
            f"no constraint {constraint}; the problem has {len(problem.constraints)}",
        )
    c = problem.constraints[constraint - 1]
    which = side_of(c, bound, key)
    rest = [d for j, d in enumerate(problem.constraints) if j != constraint - 1]
    own = c.remainder(which.value)
    if own is not None:
        rest.append(own)
    sign = 1.0 if which is Side.MAX else -1.0
    if problem.robot.kind is not RobotKind.GOUGH:
        # A rail coordinate may be negative or zero: its own worst values and steps.
        from .rail_tightest import Search, sliding_tightest

        search = Search(
            _minimise, _no_design, _NoDesign, _meets, RELATIVE_ACCURACY, _CONFIRM_TOLERANCE
        )
        return sliding_tightest(
            problem, constraint, c, which, rest, own is not None, search, progress
        )

    target = _Worst(c, problem)
    checks = [_Worst(d, problem) for d in rest]
    legs_all = problem.robot.legs
    # The confirming regions keep correct_region's promise (its tolerance
    # checks, drawing and working set), at the finest tolerance it honours
    # if 1e-7 of the diagonal is finer.
    confirm = max(
        _CONFIRM_TOLERANCE * problem.plane.diagonal,
        FINEST_RELATIVE_TOLERANCE * plane_size(problem),
    )
    report = progress if progress is not None else (lambda share, text: None)
    planes = problem.plane_keys
    if rest:  # no other constraint: the whole rectangle
        restricted = dataclasses.replace(problem, constraints=tuple(rest))
        for plane in planes:
            report(0.0, "the other constraints' region")
            try:
                empty = region_of_plane(restricted, plane, confirm).is_empty
            except UnsupportedError:
                # A kind whose region is not drawn at this tolerance yet (conditioning):
                # no proof of emptiness; the grid below finds the others' designs.
                empty = False
            if empty:
                return _no_design(constraint, c, which, own is not None, plane)
    results = []
    notes: list[str] = []  # why a plane's answer is not confirmed
    for k, plane in enumerate(planes):
        legs = list(problem.legs_of(plane))
        share = part(report, k, len(planes), f"leg {plane}" if plane is not None else "")
        # Shared plane: the designs near R1 = 0 or r1 = 0 are singular robots (module doc).
        band = singular_band(problem) if plane is None else shapely.Polygon()

        def g(R1: Array, r1: Array, legs: Sequence[int] = legs, plane: int | None = plane) -> Array:
            """The worst value to minimise, infinite where another constraint fails."""
            R1m = np.repeat(np.asarray(R1, float)[:, None], legs_all, axis=1)
            r1m = np.repeat(np.asarray(r1, float)[:, None], legs_all, axis=1)
            if target.lengthwise:
                lo, hi = target.lengths(R1m, r1m)
                per_leg = hi if which is Side.MAX else -lo
            else:
                per_leg = target.values(R1m, r1m)
            value = per_leg[:, legs].max(axis=1)
            x0, y0, x1, y1 = problem.plane.bounds
            ok = (R1 >= x0) & (R1 <= x1) & (r1 >= y0) & (r1 <= y1)
            if plane is None:
                ok &= ~structurally_singular(problem, R1, r1)
            for w in checks:
                ok &= np.all(w.ratios(R1m, r1m)[:, legs] <= 1.0, axis=1)
            return np.where(ok, value, np.inf)

        def region_at(
            t: float, plane: int | None = plane, band: BaseGeometry = band
        ) -> BaseGeometry:
            tightened = dataclasses.replace(problem, constraints=(*rest, c.with_bound(which, t)))
            return region_of_plane(tightened, plane, confirm).difference(band)

        def others(plane: int | None = plane, band: BaseGeometry = band) -> BaseGeometry:
            if rest:
                restricted = dataclasses.replace(problem, constraints=tuple(rest))
                region = region_of_plane(restricted, plane, confirm)
            else:
                region = shapely.box(*problem.plane.bounds)
            if not region.is_empty and region.difference(band).is_empty:
                raise _AllSingular
            return region.difference(band)

        try:
            t_best, x_best, confirmed, why = _minimise(
                problem, g, region_at, others, key, sign, share
            )
        except _NoDesign:
            if plane is None and not _regular_grid(problem, checks).any():
                # No design is finite because every one the others leave loses rank
                # (the conditioning's value is infinite there): say that, not "slivers".
                return _all_singular(constraint, c, which, _SINGULAR_GRID, confirmed=False)
            return _no_design(constraint, c, which, own is not None, plane, exact=False)
        except _AllSingular:
            return _all_singular(
                constraint,
                c,
                which,
                "within 1e-3 of the diagonal of R1 = 0 or r1 = 0, where the Jacobian loses "
                "rank at every pose",
            )
        if confirmed:
            # The design must meet the bound by the kinds' own pointwise verdict
            # (path velocities included), not only by the features' closed forms.
            t_loose = t_best + RELATIVE_ACCURACY * abs(t_best)
            t_loose = min(t_loose, type(c).largest_bound)  # 180 degrees for an angle
            tightened = dataclasses.replace(
                problem, constraints=(*rest, c.with_bound(which, t_loose))
            )
            confirmed = _meets(tightened, legs, x_best)
            if not confirmed:
                why = "the design found fails a constraint by the kinds' pointwise verdict"
        if why is not None:
            notes.append(why if plane is None else f"leg {plane}: {why}")
        results.append((t_best, x_best, confirmed))

    worst = max(range(len(results)), key=lambda k: results[k][0])
    t_best = results[worst][0]
    confirmed = all(r[2] for r in results)
    if _singular(problem, [r[1] for r in results]):
        # A singular pose of the sampled workspace (not a structural one): the best
        # regular design of a grid instead, unconfirmed.
        regular = _regular_instead(problem, results, target, which, checks)
        if regular is None:
            return _all_singular(constraint, c, which, _SINGULAR_GRID, confirmed=False)
        results, confirmed = regular, False
        notes.append(
            "the best design found loses rank at a workspace pose: the best regular "
            "design of a grid instead"
        )
        worst = max(range(len(results)), key=lambda k: results[k][0])
        t_best = results[worst][0]
    value = sign * t_best
    design = plane_designs(problem.plane_keys, [r[1] for r in results])
    answer: TightestAnswer = {
        "constraint": constraint,
        "kind": c.kind,
        "which": which.value,
        "bound": float(value),
        "design": design,
        "confirmed": bool(confirmed),
        "reason": None,
    }
    if not confirmed:
        answer["note"] = "; ".join(notes) or "not confirmed by the exact engine"
    return answer


#: Why no design is proposed where every grid design the others leave loses rank.
_SINGULAR_GRID = (
    f"J loses rank at a workspace pose at every one of a {_GRID} x {_GRID} grid over the rectangle"
)


def _all_singular(
    constraint: int, c: Constraint, which: Side, why: str, *, confirmed: bool = True
) -> TightestAnswer:
    """The answer when every design the others leave is a singular robot."""
    return {
        "constraint": constraint,
        "kind": c.kind,
        "which": which.value,
        "bound": None,
        "design": None,
        "confirmed": confirmed,
        "reason": f"every design the other constraints leave is a singular robot ({why})",
    }


def _regular_grid(problem: Problem, checks: Sequence[_Worst]) -> NDArray[np.bool_]:
    """Per design of the rectangle's grid, whether it meets the others and is regular
    (no structural singular set, no rank lost at a workspace pose)."""
    R1, r1, _, _, ok = _others_on_grid(problem, checks)
    pick = np.flatnonzero(ok)
    for start in range(0, len(pick), _CHUNK):
        part_ = pick[start : start + _CHUNK]
        ok[part_] &= ~singular_at_poses(problem, R1[part_], r1[part_])
    return ok


def _others_on_grid(
    problem: Problem, checks: Sequence[_Worst]
) -> tuple[Array, Array, Array, Array, NDArray[np.bool_]]:
    """The rectangle's _GRID x _GRID designs ``(R1, r1)``, as one column per leg, and
    whether each meets the other constraints away from the structural singular sets."""
    x0, y0, x1, y1 = problem.plane.bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, _GRID), np.linspace(y0, y1, _GRID))
    R1, r1 = gx.ravel(), gy.ravel()
    legs = problem.robot.legs
    R1m, r1m = np.repeat(R1[:, None], legs, 1), np.repeat(r1[:, None], legs, 1)
    ok = ~structurally_singular(problem, R1, r1)
    for w in checks:
        ok &= np.all(w.ratios(R1m, r1m) <= 1.0, axis=1)
    return R1, r1, R1m, r1m, ok


class _NoDesign(Exception):
    """The others' region is not empty, yet no point of it meets them (a sliver)."""


def _no_design(
    constraint: int,
    c: Constraint,
    which: Side,
    own: bool,
    plane: int | None,
    *,
    exact: bool = True,
) -> TightestAnswer:
    """The answer when the other constraints leave no design, whatever the bound."""
    others = "the other constraints" + (f" and this constraint's {_own_side(which)}" if own else "")
    where = f" for leg {plane}" if plane is not None else ""
    why = (
        "their correct region is empty"
        if exact
        else "their correct region holds only slivers thinner than the engine's tolerance, "
        "where no point meets them"
    )
    return {
        "constraint": constraint,
        "kind": c.kind,
        "which": which.value,
        "bound": None,
        "design": None,
        "confirmed": exact,
        "reason": f"no design meets {others} as written{where} ({why}), "
        f"whatever the bound of constraint {constraint}",
    }


def _own_side(which: Side) -> str:
    """The constraint's other bound, kept as written while ``which`` is tightened."""
    return "minimum" if which is Side.MAX else "maximum"


class _Worst:
    """A constraint's exact worst values: :class:`WorstCase`'s closed forms for the conic
    kinds, :func:`~gough_design.certify.contour.worst_values` for the kinds a region
    draws with certified contours (``leg_stroke``, rotating twists)."""

    def __init__(self, c: Constraint, problem: Problem) -> None:
        self.c, self.problem = c, problem
        self.contour = c.exact_limit(True) is not None or c.path_turn(problem) is not None
        self.fast = None if self.contour else WorstCase.of(c, problem)
        #: Whether the worst values are leg lengths (both sides: ``lengths``).
        self.lengthwise = self.fast is not None and self.fast.family == "length"

    def values(self, R1: Array, r1: Array) -> Array:
        if self.fast is not None:
            return self.fast.values(R1, r1)
        from .certify.contour import worst_values

        return worst_values(self.c, self.problem, R1, r1)

    def lengths(self, R1: Array, r1: Array) -> tuple[Array, Array]:
        assert self.fast is not None
        return self.fast.lengths(R1, r1)

    def ratios(self, R1: Array, r1: Array) -> Array:
        if self.fast is not None:
            return self.fast.ratios(R1, r1)
        own = getattr(self.c, "ratios", None)
        if own is not None:
            # The kind's own (leg_stroke, leg_clearance, conditioning): worst over bound
            # for an upper bound, bound over worst for a lower one (leg_clearance's
            # values are -distance over a bound -min: their quotient would read a met
            # clearance as broken).
            mine: Array = own(self.problem, R1, r1)
            return mine
        bounds = np.array([self.c.bound(leg) for leg in range(self.problem.robot.legs)])  # type: ignore[attr-defined]
        out: Array = self.values(R1, r1) / bounds[None]
        return out


class _AllSingular(Exception):
    """Every design the other constraints leave is singular."""


def _singular(problem: Problem, xs: Sequence[Array]) -> bool:
    """Whether the design (one point per plane) loses rank at a sampled workspace pose,
    or (shared plane) at a pose the certified branch and bound finds between them."""
    R1 = np.zeros((1, problem.robot.legs))
    r1 = np.zeros((1, problem.robot.legs))
    for plane, x in zip(problem.plane_keys, xs, strict=True):
        legs = list(problem.legs_of(plane))
        R1[0, legs], r1[0, legs] = x[0], x[1]
    if bool(singular_at_poses(problem, R1, r1)[0]):
        return True
    if problem.plane_keys != (None,):
        return False
    # Between the sampled poses too: the certified search for a pose where J loses rank.
    from .certify.conditioning_bnb import loses_rank

    return loses_rank(problem, float(R1[0, 0]), float(r1[0, 0]), RANK_RATIO)


def _regular_instead(
    problem: Problem,
    results: list[tuple[float, Array, bool]],
    target: _Worst,
    which: Side,
    checks: Sequence[_Worst],
) -> list[tuple[float, Array, bool]] | None:
    """The plane whose design is the worst gets the best grid design that is regular
    (None: every grid design the others leave is singular)."""
    if problem.plane_keys != (None,):
        return results  # per-leg planes: kept (a sampled singular pose is unusual)
    R1, r1, R1m, r1m, ok = _others_on_grid(problem, checks)
    if target.lengthwise:
        lo, hi = target.lengths(R1m, r1m)
        value = (hi if which is Side.MAX else -lo).max(axis=1)
    else:
        value = target.values(R1m, r1m).max(axis=1)
    order = np.flatnonzero(ok)[np.argsort(value[ok])]
    for start in range(0, len(order), 64):
        pick = order[start : start + 64]
        bad = singular_at_poses(problem, R1[pick], r1[pick])
        if not bad.all():
            k = int(pick[np.argmin(bad)])
            return [(float(value[k]), np.array([R1[k], r1[k]]), False)]
    return None


def _meets(problem: Problem, legs: Sequence[int], x: Array) -> bool:
    """Whether the design ``x`` meets every constraint on these legs (exact, pointwise)."""
    R1, r1 = np.array([x[0]]), np.array([x[1]])
    return all(
        bool(d.feasible(problem, leg, R1, r1)[0]) for d in problem.constraints for leg in legs
    )


#: A best value within this share of the plane's diagonal of 0 is not confirmed.
_ZERO = 1e-9


def _step(t: float) -> float:
    """The bound just below ``t`` that must be infeasible."""
    return t - RELATIVE_ACCURACY * abs(t)


def _valid(t: float, sign: float) -> bool:
    return math.isfinite(t) and (t > 0 if sign > 0 else t <= 0)


def _minimise(
    problem: Problem,
    g: Callable[[Array, Array], Array],
    region_at: Callable[[float], BaseGeometry],
    others: Callable[[], BaseGeometry],
    key: str,
    sign: float,
    progress: Progress,
    step: Callable[[float], float] | None = None,
) -> tuple[float, Array, bool, str | None]:
    """``(min g, argmin, confirmed, why)`` over the rectangle for one design plane
    (``why``: in words, why it is not confirmed; ``None`` when it is).

    ``step(t)``: the bound just below ``t`` that must be infeasible (default: a
    relative step, for a positive ``g``; given, any finite ``g`` is valid).
    Raises :class:`_NoDesign` where no point of the others' region meets them.
    """
    x0, y0, x1, y1 = problem.plane.bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, _GRID), np.linspace(y0, y1, _GRID))
    R1, r1 = gx.ravel(), gy.ravel()
    rows = []
    for i in range(0, R1.size, _CHUNK):  # in parts, so that a progress bar moves
        progress(0.05 + 0.55 * i / R1.size, "the worst value on a grid of designs")
        rows.append(g(R1[i : i + _CHUNK], r1[i : i + _CHUNK]))
    values = np.concatenate(rows)
    if not np.isfinite(values).any():
        # The grid may miss a thin region of the others: ask for points in it.
        pts = _points_in(others(), problem)
        if not len(pts):
            raise _NoDesign
        R1, r1 = pts[:, 0], pts[:, 1]
        values = g(R1, r1)
        if not np.isfinite(values).any():
            raise _NoDesign
    progress(0.6, "refining the best designs")
    order = np.argsort(values)[:4]
    starts = np.column_stack([R1[order], r1[order]])[np.isfinite(values[order])]
    best_t, best_x = _refine(g, starts, problem)
    if step is None and abs(best_t) <= _ZERO * problem.plane.diagonal:
        # No relative step moves off 0, and the region at a bound within a hair of 0
        # is the whole plane on its boundary (two legs that touch at every design:
        # the clearance's subdivision would go on for minutes): said, not confirmed.
        return (
            best_t,
            best_x,
            False,
            f"the best value found is 0 (within {_ZERO:g} of the plane's diagonal): no "
            "tighter bound to confirm (leg_clearance: two legs touch at every design found)",
        )

    for round in range(_ROUNDS):
        progress(0.7 + 0.3 * (1 - 0.5**round), "confirming with the exact engine")
        t = _step(best_t) if step is None else step(best_t)
        if not (_valid(t, sign) if step is None else math.isfinite(t)):
            return best_t, best_x, False, f"no valid bound tighter than {sign * best_t:g}"
        try:
            region = region_at(t)
        except UnsupportedError as e:
            # A kind whose region is not drawn at the confirming tolerance yet
            # (conditioning): the refined minimum, unconfirmed.
            return best_t, best_x, False, f"the exact engine cannot confirm it: {e}"
        if region.is_empty:
            return best_t, best_x, True, None
        pts = _points_in(region, problem)
        thin = (
            "the exact region at a slightly tighter bound is not empty but too thin for "
            "a better design to be found in it"
        )
        if not len(pts):
            return best_t, best_x, False, thin
        vals = g(pts[:, 0], pts[:, 1])
        order = np.argsort(vals)[:3]
        if not np.isfinite(vals[order]).any():
            # A region larger than g's finite set (a sliding robot's, without its rail
            # speed: rail_tightest) with no point where g is: unconfirmed.
            return best_t, best_x, False, thin
        t_new, x_new = _refine(g, pts[order][np.isfinite(vals[order])], problem)
        if not t_new < best_t:
            # A region thinner than the engine can place a point in: as good as empty.
            return best_t, best_x, False, thin
        best_t, best_x = t_new, x_new
    return best_t, best_x, False, f"still improving after {_ROUNDS} rounds of the exact engine"


def _refine(
    g: Callable[[Array, Array], Array], starts: Array, problem: Problem
) -> tuple[float, Array]:
    """Nelder-Mead from each start; the best point found."""
    from scipy.optimize import minimize  # at the call: SciPy is slow to import

    scale = problem.plane.diagonal

    def f(x: Array) -> float:
        return float(g(np.array([x[0]]), np.array([x[1]]))[0])

    best_t, best_x = math.inf, starts[0]
    for x in starts:
        t0 = f(x)
        if t0 < best_t:
            best_t, best_x = t0, np.asarray(x, float)
        step = 0.02 * scale
        simplex = np.array([x, x + [step, 0.0], x + [0.0, step]])
        res = minimize(
            f,
            x,
            method="Nelder-Mead",
            options={
                "initial_simplex": simplex,
                "xatol": 1e-12 * scale,
                "fatol": 0.0,
                "maxfev": 400,
            },
        )
        if res.fun < best_t:
            best_t, best_x = float(res.fun), np.asarray(res.x, float)
    return best_t, best_x


def _points_in(region: BaseGeometry, problem: Problem, n: int = 12) -> Array:
    """Points of a region: its vertices, an inner point per polygon, a grid over it."""
    if region.is_empty:
        return np.zeros((0, 2))
    pts = [shapely.get_coordinates(region)]
    polys = [p for p in shapely.get_parts(region) if not p.is_empty]
    pts.append(np.array([[q.x, q.y] for q in (p.representative_point() for p in polys)]))
    for p in polys:
        bx0, by0, bx1, by1 = p.bounds
        gx, gy = np.meshgrid(np.linspace(bx0, bx1, n), np.linspace(by0, by1, n))
        cand = np.column_stack([gx.ravel(), gy.ravel()])
        inside = shapely.contains_xy(p, cand[:, 0], cand[:, 1])
        pts.append(cand[inside])
    return np.concatenate([q.reshape(-1, 2) for q in pts])
