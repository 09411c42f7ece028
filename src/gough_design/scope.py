"""The exact (conic) engine's scope: the problems it solves, and the constraints
a region draws with certified contours instead of conics.

Its own module, apart from :mod:`gough_design.region` (which imports both
functions from here), because ``check`` asks :func:`require_exact` and
should not load the region's geometry (shapely) to do so: start-up time,
bench/bench_startup.py.
"""

from __future__ import annotations

from .errors import UnsupportedError
from .problem import Box, Problem, RobotKind, Segment

__all__ = ["contour_constraints", "require_exact"]


def require_exact(problem: Problem, drawing: bool = True) -> None:
    """Reject what the closed-form (conic) engine cannot solve exactly.

    Raises
    ------
    UnsupportedError
        Orientation ranges and sliding robots: their worst cases are not
        conics; ``gough-design verify`` and ``gough-design pave`` (the
        certified engine) solve them.  A kind says what it cannot do
        (``Constraint.exact_limit``); ``drawing``: a region is asked for
        (curves needed), else only ``check``.  For a region, the kinds the
        certified contours draw (:func:`contour_constraints`: ``leg_stroke``,
        rotating twists) pass.
    """
    hint = "; use `gough-design verify` or `gough-design pave` (certified engine)"
    robot = problem.robot.kind
    if robot is not RobotKind.GOUGH:
        # A sliding robot's kinds that give an exact verdict there (rail_stroke) pass.
        # check (no drawing) also takes the kinds whose record it gives there (a rail
        # speed), and a region those the contours' subdivision draws there (the same).
        alien = [
            j
            for j, c in enumerate(problem.constraints, 1)
            if robot not in c.exact_robots
            and (
                robot not in getattr(c, "check_robots", frozenset())
                or (drawing and robot not in type(c).contour_robots)
            )
        ]
        if not problem.constraints:
            raise UnsupportedError(f"robot.kind: the exact engine solves Gough robots only{hint}")
        if alien:
            j = alien[0]
            kind = problem.constraints[j - 1].kind
            raise UnsupportedError(
                f"constraint[{j}].kind: the exact engine solves {kind!r} on Gough robots only "
                f"(on a {robot.value} robot, rail_stroke and the rail speed, leg_velocity, have an "
                f"exact worst case and a region){hint}"
            )
    pieces: tuple[tuple[str, tuple[Segment | Box, ...]], ...] = (
        ("segment", problem.segments),
        ("box", problem.boxes),
    )
    for kind, items in pieces:
        for k, piece in enumerate(items, start=1):
            if piece.euler_range_deg is not None:
                name = getattr(piece, "name", None)  # a trajectory move: FILE:LINE
                where = f"{kind}[{k}]" if name is None else f"{name} ({kind}[{k}])"
                raise UnsupportedError(
                    f"{where}.euler_range_deg: orientation ranges have no exact region{hint}"
                )
    drawn = contour_constraints(problem) if drawing else []
    for j, c in enumerate(problem.constraints, start=1):
        why = c.exact_limit(drawing)
        if why is not None and j - 1 not in drawn:
            raise UnsupportedError(f"constraint[{j}].{why[0]}: {why[1]}{hint}")


def contour_constraints(problem: Problem) -> list[int]:
    """Indices of the constraints a region draws with certified contours, not conics.

    Those whose boundary is not a conic (``Constraint.exact_limit``) and that
    the contour engine takes (:func:`gough_design.certify.contour.supports`).
    """
    from .certify.contour import contour_kinds, supports

    return [j for j in contour_kinds(problem) if supports(problem, j) is None]
