"""The exact worst case of one design: the ``check`` answer."""

from __future__ import annotations

from collections.abc import Sequence

from .answers import CheckAnswer, CheckRecord, design_record
from .problem import Problem, RobotKind
from .scope import require_exact
from .values import per_leg
from .workspace import SMALL

__all__ = ["check"]


def check(
    problem: Problem, R1: float | Sequence[float], r1: float | Sequence[float]
) -> CheckAnswer:
    """Evaluate one design exactly: every constraint's worst case over the workspace.

    Parameters
    ----------
    problem : Problem
    R1, r1 : float, or one per leg
        The design; per-leg values for ``planes = "per_leg"`` (one value is
        used for every leg).

    Returns
    -------
    CheckAnswer
        ``{"feasible": bool, "design": ..., "constraints": [...]}`` as in the
        contract; legs count from 1, poses name their segment (and lambda) or
        box (and point); each record ends with the constraint's bounds, under
        the names ``verify`` gives them (``max``; ``min``, ``max``; ``joint``,
        ``max_deg``).

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> answer = check(demo_problem(), 1.8, 0.3)
    >>> answer["feasible"], answer["constraints"][0]["kind"]
    (True, 'leg_velocity')
    >>> round(answer["constraints"][0]["max_ratio"], 4)
    0.9365
    >>> check(demo_problem(), 0.5, 0.5)["feasible"]   # legs too upright
    False
    """
    require_exact(problem, drawing=False)
    legs = problem.robot.legs
    R1v = per_leg(R1, legs, "R1")
    r1v = per_leg(r1, legs, "r1")
    # The filter's bounds are Gough leg lengths; a sliding robot's rail_stroke is
    # vectorised over the pieces in chunks (constraints/rail_check.py) and needs none.
    gough = problem.robot.kind is RobotKind.GOUGH
    if gough and len(problem.segments) + len(problem.boxes) > SMALL:
        # Many pieces: find the worst ones in blocks, report on those only.  Imported
        # here: a few pieces need none of the filter (start-up, bench/bench_startup.py).
        from . import relevance

        problem = relevance.at_design(problem, R1v, r1v)
    rows: list[CheckRecord] = [c.report(problem, R1v, r1v) for c in problem.constraints]
    for row in rows:
        row["ok"] = bool(row["ok"])
    return {
        "feasible": all(r["ok"] for r in rows),
        "design": design_record(R1v, r1v),
        "constraints": rows,
    }
