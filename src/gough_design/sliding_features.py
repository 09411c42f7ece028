"""``choose`` on a sliding robot: the node features that mean something there.

A sliding robot (seed section 5) has legs of fixed length; its actuators are
the joints riding on the rails.  So, at each node, exactly over the whole
workspace (:func:`~gough_design.constraints.rail_check.rail_worst`):

* ``stroke`` is the largest, over legs, of the rail travel ``max s_i - min s_i``
  (the actuator's stroke, as a Gough leg's is its length's range);
* ``reach`` is the smallest discriminant ``L_i^2 - |e_i x D_i|^2`` over legs
  and poses (squared length units): zero where a pose is at the edge of the
  leg's reach, which is also where ``e_i . A_iB_i = 0``, the rail speed
  ``A_iB_i . V / (e_i . A_iB_i)`` is unbounded and the inverse kinematics is
  singular.  A node with ``reach <= 0`` is never chosen (the singular nodes);
* the ratio of each constraint and the radii, as on a Gough robot.

The Gough robot's sampled features (``conditioning``, ``accuracy``,
``force``) use the Gough Jacobian (rows ``n_i, CB_i x n_i``), not a sliding
robot's: they are left out (:data:`GOUGH_ONLY`), and the output says so.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._types import Array
from .problem import RobotKind

if TYPE_CHECKING:
    from .problem import Problem

__all__ = ["GOUGH_ONLY", "absent_note", "exact_columns", "is_sliding"]


#: The node features left out on a sliding robot (the Gough Jacobian's).
GOUGH_ONLY = ("conditioning", "accuracy", "force")


def is_sliding(problem: Problem) -> bool:
    """Whether ``problem``'s robot is a sliding one."""
    return problem.robot.kind is RobotKind.SLIDING


def absent_note() -> str:
    """The sentence ``choose`` says of the features a sliding robot has not (a caveat)."""
    return (
        f"A sliding robot: {', '.join(GOUGH_ONLY)} are Gough-robot features (the Gough "
        "Jacobian) and are not computed; stroke is the rail travel max s - min s, and reach "
        "the smallest discriminant L^2 - |e x D|^2 (0 at the edge of reach, where the rail "
        "speed is unbounded: nodes with reach <= 0 are never chosen)."
    )


def exact_columns(problem: Problem, R1: Array, r1: Array) -> dict[str, Array]:
    """``stroke`` and ``reach`` per node (N,), exact; ``R1``, ``r1`` are (N, legs).

    Examples
    --------
    >>> import tomllib
    >>> from gough_design.load import parse_problem
    >>> from gough_design.testing.problems import SLIDING_RAIL_TOML
    >>> p = parse_problem(tomllib.loads(SLIDING_RAIL_TOML))
    >>> cols = exact_columns(p, np.full((2, 3), 1.0), np.array([[0.3] * 3, [0.9] * 3]))
    >>> bool(cols["stroke"][0] > 0), bool(cols["reach"][0] > 0), bool(cols["reach"][1] < 0)
    (True, True, True)
    >>> bool(np.isinf(cols["stroke"][1]))  # a pose out of reach: no rail travel
    True
    """
    from .constraints.rail_check import RailLeg

    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    stroke = np.full(len(R1), -np.inf)
    reach = np.full(len(R1), np.inf)
    for leg in range(problem.robot.legs):
        disc, lo, hi = RailLeg(problem, leg).extremes(R1[:, leg], r1[:, leg])
        stroke = np.maximum(stroke, np.where(disc >= 0, hi - lo, np.inf))
        reach = np.minimum(reach, disc)
    return {"stroke": stroke, "reach": reach}


def base_joints(problem: Problem, R1: Array, r1: Array, C: Array, Rot: Array) -> Array:
    """The base joints ``A_i = R1_i u_i + s_i e_i`` (legs, 3) at one pose (``choose``'s
    robot figure); ``s_i`` on the robot's branch (the vertex ``e.D`` out of reach)."""
    robot = problem.robot
    assert robot.rail_dirs is not None and robot.leg_length is not None
    e = robot.rail_dirs / np.linalg.norm(robot.rail_dirs, axis=1)[:, None]
    u, v = robot.base_dirs, robot.platform_dirs
    D = C + (Rot @ (np.asarray(r1, float)[:, None] * v).T).T - np.asarray(R1, float)[:, None] * u
    a = np.einsum("ij,ij->i", e, D)
    cross = np.cross(e, D)
    disc = robot.leg_length**2 - np.einsum("ij,ij->i", cross, cross)
    sign = 1.0 if robot.rail_branch.value == "high" else -1.0
    s = a + sign * np.sqrt(np.maximum(disc, 0.0))
    out: Array = np.asarray(R1, float)[:, None] * u + s[:, None] * e
    return out


def figure_pose(check: dict[str, object]) -> dict[str, object] | None:
    """The pose ``choose`` draws the chosen sliding robot at: the nearest the edge of
    reach (its ``check`` record's ``discriminant_pose``), or ``None``."""
    for record in check.get("constraints", []):  # type: ignore[attr-defined]
        if record.get("kind") == "rail_stroke":
            pose: dict[str, object] | None = record.get("discriminant_pose")
            return pose
    return None


def ratio_column(c: Any, problem: Problem, R1: Array, r1: Array) -> Array:
    """A constraint's worst ratio per node (N,) on a sliding robot; ``R1``, ``r1`` (N, legs).

    A rail speed (``leg_velocity``) from its exact ``check`` worst case at each
    node (:mod:`.constraints.rail_speed`; infinite out of reach), the others
    from their own vectorised ratios (:func:`.features.worst_ratios`).
    """
    from .features import worst_ratios

    if c.kind != "leg_velocity":
        return worst_ratios(c, problem, R1, r1)
    from .constraints.rail_speed import rail_speed_values

    out = np.full(len(R1), -np.inf)
    for leg in range(problem.robot.legs):
        speed = rail_speed_values(c, problem, leg, R1[:, leg], r1[:, leg])
        out = np.maximum(out, np.where(np.isnan(speed), np.inf, speed / c.bound(leg)))
    return out
