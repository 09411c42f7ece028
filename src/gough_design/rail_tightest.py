"""``tightest`` on a sliding robot: the tightest ``rail_stroke`` bound any design allows.

The smallest maximum of ``s`` (the largest minimum) for which the correct
region of the other constraints and the constraint's other bound is not
empty is the minimum over that region of the worst value ``f``: the largest
``s`` over legs and poses (minus the smallest), infinite where a pose is out
of reach.  :func:`~gough_design.constraints.rail_check.rail_worst` gives
``f`` exactly at any design, and the verdict of every other ``rail_stroke``
(they share the extremes of ``s``).  The search is :mod:`gough_design.tightest`'s
(a grid, Nelder-Mead from the best points, then the certified region of
:mod:`gough_design.constraints.rail_region` with the bound moved past the
answer must be empty, else the search restarts from points of it) with one
change: the step past the answer is ``1e-6 * max(|b|, L)`` (``L`` the longest
leg), absolute near zero, because a rail coordinate may be negative or zero.

A rail speed (``leg_velocity``, as constraint K or another) is checked at each
design (:func:`~gough_design.constraints.rail_speed.rail_speed_values`) and
drawn in the confirming regions by the certified contours (docs/derivation.md
section 16), as the rail strokes are.

Sliding robots have no singular-design margin here (the Gough robot's
``R1 = 0`` / ``r1 = 0`` lines are no singularity of a sliding one).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from ._types import Array
from .answers import TightestAnswer, plane_designs
from .constraints.rail_check import RailLeg
from .errors import ProblemError, UnsupportedError
from .progress import Progress, part
from .region import FINEST_RELATIVE_TOLERANCE, plane_size, region_of_plane
from .vocabulary import Side

if TYPE_CHECKING:
    from .constraints import Constraint
    from .problem import Problem

__all__ = ["Search", "sliding_tightest"]


class Search(NamedTuple):
    """What :mod:`gough_design.tightest` lends its caller here: its search and answers.

    Passed in, not imported: ``tightest`` calls this module, so importing it
    back would be a cycle (tests/test_imports.py).
    """

    minimise: Callable[..., tuple[float, Array, bool, str | None]]  #: ``tightest._minimise``
    no_design: Callable[..., TightestAnswer]  #: ``tightest._no_design``
    NoDesign: type[Exception]  #: ``tightest._NoDesign``
    meets: Callable[[Any, Sequence[int], Array], bool]  #: ``tightest._meets``
    relative_accuracy: float  #: ``tightest.RELATIVE_ACCURACY``
    confirm_tolerance: float  #: ``tightest._CONFIRM_TOLERANCE``


def sliding_tightest(
    problem: Problem,
    constraint: int,
    c: Constraint,
    which: Side,
    rest: Sequence[Constraint],
    own: bool,
    search: Search,
    progress: Progress | None = None,
) -> TightestAnswer:
    """:func:`gough_design.tightest.tightest` for a sliding robot (module docstring).

    ``c`` is constraint ``constraint`` (a ``rail_stroke``), ``which`` its bound
    to tighten, ``rest`` the other constraints with ``c``'s other bound
    (``own``: whether it has one); ``search``: ``tightest``'s helpers.

    Examples
    --------
    One leg whose rail coordinate must stay below 0.4: the tightest maximum
    any design of the plane allows is below zero (``s`` is a coordinate):

    >>> import tomllib
    >>> from gough_design.load import parse_problem
    >>> from gough_design.tightest import tightest
    >>> problem = parse_problem(tomllib.loads('''
    ... [robot]
    ... kind = "sliding"
    ... base_angles_deg = [0]
    ... platform_angles_deg = [60]
    ... leg_length = 1.2
    ... rail_dirs = [[0, 0, 1]]
    ... rail_branch = "low"
    ... [plane]
    ... R1 = [0.5, 2.0]
    ... r1 = [0.0, 1.0]
    ... [[segment]]
    ... from = [-0.2, -0.1, 1.0]
    ... to = [0.2, 0.1, 1.1]
    ... [[constraint]]
    ... kind = "rail_stroke"
    ... max = 0.4
    ... '''))
    >>> answer = tightest(problem, 1)
    >>> answer["which"], round(answer["bound"], 4), answer["confirmed"]
    ('max', -0.0454, True)
    """
    from .constraints.leg_velocity import LegVelocity
    from .constraints.rail_speed import rail_speed_values
    from .constraints.rail_stroke import RailStroke

    key = f"constraint[{constraint}]"
    for j, d in enumerate(problem.constraints, 1):
        if not isinstance(d, RailStroke | LegVelocity):
            raise UnsupportedError(
                f"constraint[{j}].kind: on a sliding robot tightest takes rail_stroke and "
                "leg_velocity (the rail speed)"
            )
    strokes = [d for d in rest if isinstance(d, RailStroke)]
    speeds = [d for d in rest if isinstance(d, LegVelocity)]
    # What a region draws: the rail strokes and the rail speeds (certified contours,
    # docs/derivation.md section 16); each is also checked at each design.
    drawn = (*strokes, *speeds)
    speed_target = isinstance(c, LegVelocity)
    robot = problem.robot
    assert robot.leg_length is not None
    scale = float(np.max(robot.leg_length))
    sign = 1.0 if which is Side.MAX else -1.0
    confirm = max(
        search.confirm_tolerance * problem.plane.diagonal,
        FINEST_RELATIVE_TOLERANCE * plane_size(problem),
    )
    report = progress if progress is not None else (lambda share, text: None)

    def step(t: float) -> float:
        if speed_target:  # a speed: positive, the relative step of tightest
            return t - search.relative_accuracy * abs(t)
        return t - search.relative_accuracy * max(abs(t), scale)

    def meets_others(R1: Array, r1: Array, legs: Sequence[int], rails: Sequence[RailLeg]) -> Any:
        """(ok (N,), per leg (min_disc, min_s, max_s)) of the other constraints, exactly."""
        ok = np.ones(np.shape(R1), bool)
        values = []
        with np.errstate(invalid="ignore"):
            for leg, rail in zip(legs, rails, strict=True):
                disc, lo, hi = rail.extremes(R1, r1)
                values.append((disc, lo, hi))
                ok &= disc >= 0
                for d in strokes:
                    ok &= (d.min is None or lo >= d.min) & (d.max is None or hi <= d.max)
                for v in speeds:
                    ok &= rail_speed_values(v, problem, leg, R1, r1) <= v.bound(leg)
        return ok, values

    if rest:
        # A design of a 64 x 64 grid meeting the others (exact, cheap here) proves
        # their region not empty; only without one is it computed (a region costs
        # hundreds of grid passes at the confirming tolerance).
        x0, y0, x1, y1 = problem.plane.bounds
        gx, gy = np.meshgrid(np.linspace(x0, x1, 64), np.linspace(y0, y1, 64))
        for plane in problem.plane_keys:
            report(0.0, "the other constraints' region")
            legs = list(problem.legs_of(plane))
            met, _ = meets_others(
                gx.ravel(), gy.ravel(), legs, [RailLeg(problem, leg) for leg in legs]
            )
            if met.any():
                continue
            restricted = dataclasses.replace(problem, constraints=drawn)
            if not drawn or not region_of_plane(restricted, plane, confirm).is_empty:
                continue
            return search.no_design(constraint, c, which, own, plane)
    results = []
    coarse: list[float] = []  # the coarser tolerances a confirming region needed
    planes = problem.plane_keys
    for k, plane in enumerate(planes):
        legs = list(problem.legs_of(plane))
        share = part(report, k, len(planes), f"leg {plane}" if plane is not None else "")

        rails = [RailLeg(problem, leg) for leg in legs]

        def g(
            R1: Array, r1: Array, legs: Sequence[int] = legs, rails: Sequence[RailLeg] = rails
        ) -> Array:
            """The worst value to minimise, infinite out of reach or where another fails."""
            R1 = np.asarray(R1, float)
            r1 = np.asarray(r1, float)
            x0, y0, x1, y1 = problem.plane.bounds
            inside = (R1 >= x0) & (R1 <= x1) & (r1 >= y0) & (r1 <= y1)
            ok, values = meets_others(R1, r1, legs, rails)
            value = np.full(R1.shape, -np.inf)
            with np.errstate(invalid="ignore"):
                for leg, (disc, lo, hi) in zip(legs, values, strict=True):
                    if speed_target:
                        v = rail_speed_values(c, problem, leg, R1, r1)  # type: ignore[arg-type]
                    else:
                        v = hi if which is Side.MAX else -lo
                    value = np.maximum(value, np.where(disc >= 0, v, np.inf))
            out: Array = np.where(inside & ok & ~np.isnan(value), value, np.inf)
            return out

        def region_at(t: float, plane: int | None = plane) -> BaseGeometry:
            try:
                tight = c.with_bound(which.value, t)
            except ProblemError:  # the bound moved past the other one: nothing left
                return shapely.Polygon()
            kept = (*drawn, tight)
            tightened = dataclasses.replace(problem, constraints=kept)
            if not kept:
                return shapely.box(*problem.plane.bounds)
            tol = confirm
            while True:
                try:
                    return region_of_plane(tightened, plane, tol)
                except UnsupportedError:
                    # Too many boundary points at this tolerance (a nearly degenerate
                    # convex piece): a coarser one, and the answer is not confirmed.
                    tol *= 10
                    coarse.append(tol)
                    if tol > 1e-3 * problem.plane.diagonal:
                        raise

        def others(plane: int | None = plane) -> BaseGeometry:
            if drawn:
                restricted = dataclasses.replace(problem, constraints=drawn)
                return region_of_plane(restricted, plane, confirm)
            return shapely.box(*problem.plane.bounds)

        try:
            t_best, x_best, confirmed, _ = search.minimise(
                problem, g, region_at, others, key, sign, share, step=step
            )
        except search.NoDesign:
            return search.no_design(constraint, c, which, own, plane, exact=False)
        confirmed = confirmed and not coarse
        if confirmed:
            # The design meets the bound by the kinds' own verdict (the continuous
            # slack of rail_region, another computation than rail_worst's).
            loose = t_best + search.relative_accuracy * (
                abs(t_best) if speed_target else max(abs(t_best), scale)
            )
            tightened = dataclasses.replace(
                problem, constraints=(*rest, c.with_bound(which.value, loose))
            )
            confirmed = search.meets(tightened, legs, x_best)
        results.append((t_best, x_best, confirmed))
    worst = max(range(len(results)), key=lambda k: results[k][0])
    return {
        "constraint": constraint,
        "kind": c.kind,
        "which": which.value,
        "bound": float(sign * results[worst][0]),
        "design": plane_designs(planes, [r[1] for r in results]),
        "confirmed": bool(all(r[2] for r in results)),
        "reason": None,
    }
