"""What the kinds that couple the legs share (``leg_clearance``, ``conditioning``).

Both read every leg at once at one design, so a design plane per leg means
nothing for them (bad input), and their certified engine
(:mod:`gough_design.certify.coupled`) is for fixed orientations: a piece with
an orientation range is refused with a message naming it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import ProblemError

if TYPE_CHECKING:
    from ..problem import Problem

__all__ = ["refuse_unsupported"]


def refuse_unsupported(problem: Problem, kind: str) -> None:
    """Raise the one-line error of a problem a coupling kind cannot take."""
    if problem.robot.planes.value != "shared":
        raise ProblemError("robot.planes", f'{kind!r} couples the legs: it needs planes = "shared"')
    for name, items in (("segment", problem.segments), ("box", problem.boxes)):
        for k, piece in enumerate(items, start=1):
            if getattr(piece, "euler_range_deg", None) is not None:
                raise ProblemError(
                    f"{name}[{k}].euler_range_deg",
                    f"{kind!r} is for fixed orientations only (no orientation ranges)",
                )
