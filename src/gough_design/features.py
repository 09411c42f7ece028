"""Features of many designs at once: DEMOCRAT's third step, pure numpy.

Two families:

* exact worst cases over the whole workspace, in closed form (the
  constraint kinds' own extremes): each constraint's worst value and its
  ratio to the bound, and the leg ``stroke`` (largest, over legs, of max
  length minus min length over the workspace);
* sampled ones, over a fixed set of workspace poses (:func:`sample_poses`:
  ``segment_samples`` equally spaced poses per segment, ends included, and a
  ``box_samples``-per-axis grid per box, corners included): the condition
  number of the inverse kinematic Jacobian, the positioning error caused by
  leg-length errors and the actuator force for given platform wrenches.
  Each is the worst over the sampled poses, reported with the pose where it
  occurs (a lower bound of the worst over the continuous workspace).

The inverse kinematic Jacobian of a pose maps the platform twist ``(v,
omega)`` (omega about C, in the base frame) to the leg speeds; its row i is
``(n_i, CB_i x n_i)`` with ``n_i = AB_i / |AB_i|`` and ``CB_i = Rot r1 v_i``.
The conditioning uses the rows ``(n_i, (CB_i x n_i) / L)``.

Memory is bounded: designs go through in chunks of at most ``_CHUNK``
design-pose pairs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .choose_settings import ChooseSettings
from .constraints import joint_angle as _joint_angle
from .constraints import leg_length as _leg_length
from .constraints import leg_velocity as _leg_velocity
from .problem import Constraint, JointAngle, LegLength, LegVelocity, Problem
from .workspace import pieces

__all__ = [
    "Poses",
    "constraint_ratio",
    "inverse_jacobian_rows",
    "sample_poses",
    "sampled_features",
    "stroke",
    "worst_value",
]

Array = NDArray[np.float64]

#: Largest number of design-pose pairs held at once by the sampled features.
_CHUNK = 16384


def worst_value(c: Constraint, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
    """The exact worst value of a constraint for one leg at designs (N,).

    ``leg_velocity``: the largest ``|rho_dot|``; ``joint_angle``: the largest
    angle in degrees; ``leg_length``: the largest length (use
    :func:`length_range` for both ends).

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> p = demo_problem()
    >>> v = worst_value(p.constraints[0], p, 0, np.array([1.8]), np.array([0.3]))
    >>> round(float(v[0]), 4) <= 0.32
    True
    """
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    if isinstance(c, LegVelocity):
        return _leg_velocity._worst(c, problem, leg, R1, r1)[0]
    if isinstance(c, JointAngle):
        return _joint_angle._degrees(_joint_angle._worst(c, problem, leg, R1, r1)[0])
    if isinstance(c, LegLength):
        return length_range(problem, leg, R1, r1)[1]
    raise TypeError(f"no worst value for {type(c).__name__}")


def length_range(problem: Problem, leg: int, R1: Array, r1: Array) -> tuple[Array, Array]:
    """Smallest and largest length of a leg over the workspace, exactly (N,) each."""
    lo, hi, _, _ = _leg_length._extremes(problem, leg, np.asarray(R1, float), np.asarray(r1, float))
    return lo, hi


def constraint_ratio(c: Constraint, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
    """The worst ratio of a constraint's value to its bound for one leg (<= 1: met).

    ``leg_velocity``: speed / max; ``joint_angle``: angle / max_deg;
    ``leg_length``: the larger of max_length / max and min / min_length.
    """
    if isinstance(c, LegVelocity):
        return worst_value(c, problem, leg, R1, r1) / c.bound(leg)
    if isinstance(c, JointAngle):
        return worst_value(c, problem, leg, R1, r1) / c.max_deg
    if isinstance(c, LegLength):
        lo, hi = length_range(problem, leg, R1, r1)
        ratio = np.zeros_like(lo)
        if c.max is not None:
            ratio = np.maximum(ratio, hi / c.max)
        if c.min is not None:
            with np.errstate(divide="ignore"):
                ratio = np.maximum(ratio, np.where(lo > 0, c.min / lo, np.inf))
        return ratio
    raise TypeError(f"no ratio for {type(c).__name__}")


def stroke(problem: Problem, R1: Array, r1: Array) -> Array:
    """The largest, over legs, of max length minus min length over the workspace.

    ``R1``, ``r1`` are (N, legs) (per-leg designs) or (N,) (shared); exact
    (closed-form length extremes on segments and boxes).

    Examples
    --------
    One leg, C moving 0.3 along the leg's own line: the stroke is 0.3.

    >>> import numpy as np
    >>> from gough_design import DesignPlane, LegLength, Problem, Robot, Segment
    >>> p = Problem(Robot.from_angles([0], [0]), DesignPlane((0, 1), (0, 1)),
    ...             (Segment([0, 0, 1.0], [0, 0, 1.3]),), constraints=(LegLength(max=5),))
    >>> stroke(p, np.array([0.0]), np.array([0.0])).round(12).tolist()
    [0.3]
    """
    R1m, r1m = per_leg_columns(problem, R1, r1)
    out = np.zeros(R1m.shape[0])
    for leg in range(problem.robot.legs):
        lo, hi = length_range(problem, leg, R1m[:, leg], r1m[:, leg])
        out = np.maximum(out, hi - lo)
    return out


def per_leg_columns(problem: Problem, R1: Array, r1: Array) -> tuple[Array, Array]:
    """Designs as (N, legs) arrays (a shared design repeated for every leg)."""
    legs = problem.robot.legs
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    if R1.ndim == 1:
        R1 = np.repeat(R1[:, None], legs, axis=1)
        r1 = np.repeat(r1[:, None], legs, axis=1)
    return R1, r1


@dataclass(frozen=True)
class Poses:
    """Sampled workspace poses: platform centres, rotations and their names."""

    P: Array  #: (M, 3) platform centres
    Rot: Array  #: (M, 3, 3) rotations
    names: tuple[dict[str, Any], ...]  #: the contract's pose record of each


def sample_poses(problem: Problem, settings: ChooseSettings | None = None) -> Poses:
    """The poses the sampled features run over (see the module docstring).

    Examples
    --------
    >>> from gough_design import demo_problem
    >>> poses = sample_poses(demo_problem())
    >>> poses.P.shape, poses.names[0]
    ((33, 3), {'segment': 1, 'lambda': 0.0})
    """
    settings = settings or ChooseSettings()
    P: list[Array] = []
    R: list[Array] = []
    names: list[dict[str, Any]] = []
    for piece in pieces(problem):
        if piece.kind == "segment":
            lam = np.linspace(0.0, 1.0, settings.segment_samples)
            pts = piece.start + lam[:, None] * piece.displacement
            names += [piece.describe(float(t)) for t in lam]
        else:
            t = np.linspace(0.0, 1.0, settings.box_samples)
            grid = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1).reshape(-1, 3)
            pts = piece.start + grid * (piece.end - piece.start)
            pts = np.unique(pts, axis=0)  # a flat box repeats points
            names += [piece.describe(p) for p in pts]
        P.append(pts)
        R.append(np.broadcast_to(piece.rotation, (len(pts), 3, 3)))
    return Poses(np.concatenate(P), np.concatenate(R), tuple(names))


def inverse_jacobian_rows(
    problem: Problem, R1: Array, r1: Array, P: Array, Rot: Array
) -> tuple[Array, Array]:
    """The inverse kinematic Jacobian at designs x poses, and ``CB``.

    Parameters
    ----------
    R1, r1 : (N, legs)
    P : (M, 3), Rot : (M, 3, 3)

    Returns
    -------
    J : (N, M, legs, 6)
        Rows ``(n_i, CB_i x n_i)``: leg speeds = ``J @ (v, omega)``.
    CB : (N, M, legs, 3)
    """
    u = problem.robot.base_dirs  # (legs, 3)
    v = problem.robot.platform_dirs
    w = np.einsum("mij,lj->mli", Rot, v)  # (M, legs, 3)
    CB = r1[:, None, :, None] * w[None]  # (N, M, legs, 3)
    AB = P[None, :, None, :] + CB - R1[:, None, :, None] * u[None, None]
    length = np.linalg.norm(AB, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = AB / length
    return np.concatenate([n, np.cross(CB, n)], axis=-1), CB


def sampled_features(
    problem: Problem,
    R1: Array,
    r1: Array,
    settings: ChooseSettings | None = None,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """Worst conditioning, positioning error and actuator force at designs.

    Parameters
    ----------
    R1, r1 : (N,) shared or (N, legs) per-leg designs.
    settings : ChooseSettings, optional

    Returns
    -------
    dict
        ``"conditioning"`` (N,) the largest condition number of the scaled
        Jacobian over the sampled poses, ``"conditioning_pose"`` (N,) index
        into :func:`sample_poses`; with a ``leg_length_error``,
        ``"accuracy"`` and ``"accuracy_pose"``: the largest platform
        position error ``|dp|`` for leg errors ``|drho_i| <= e`` (worst
        vertex of that box, least squares for more than six legs); with
        ``wrenches``, ``"force"`` and ``"force_pose"``: the largest
        ``|f_i|`` solving ``J^T f = w`` (least norm for more than six legs).
        With fewer than six legs the platform is not fully constrained and
        these are infinite.  ``"poses"``: the :class:`Poses`.
    """
    settings = settings or ChooseSettings()
    poses = sample_poses(problem, settings)
    R1m, r1m = per_leg_columns(problem, R1, r1)
    N, legs = R1m.shape
    M = len(poses.P)
    step = max(1, _CHUNK // max(M, 1))
    out: dict[str, Any] = {"poses": poses}
    keys = ["conditioning"]
    if settings.leg_length_error is not None:
        keys.append("accuracy")
    if len(settings.wrenches):
        keys.append("force")
    for k in keys:
        out[k] = np.full(N, np.inf)
        out[k + "_pose"] = np.zeros(N, dtype=int)
    if legs < 6:
        return out
    signs = _sign_vertices(legs) if settings.leg_length_error is not None else None
    if signs is not None:
        signs_outer = (signs[:, :, None] * signs[:, None, :]).reshape(len(signs), -1)
    for start in range(0, N, step):
        sl = slice(start, min(N, start + step))
        J, _ = inverse_jacobian_rows(problem, R1m[sl], r1m[sl], poses.P, poses.Rot)
        L = (
            np.full(J.shape[0], settings.characteristic_length)
            if settings.characteristic_length is not None
            else np.abs(r1m[sl]).mean(axis=1)
        )
        D = np.ones((J.shape[0], 6))
        D[:, 3:] = np.where(L > 0, 1.0 / np.where(L > 0, L, 1.0), 0.0)[:, None]
        Js = J * D[:, None, None, :]
        finite = np.all(np.isfinite(Js), axis=(-1, -2))
        Js = np.where(finite[..., None, None], Js, 0.0)
        S = np.linalg.svd(Js, compute_uv=False)  # (n, M, 6)
        smin = S[..., -1]
        # Below this the matrix is singular to working precision.
        regular = finite & (smin > 1e-12 * S[..., 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = np.where(regular, S[..., 0] / smin, np.inf)
        _worst_into(out, "conditioning", sl, cond)
        if "accuracy" in out or "force" in out:
            # J = Js D^-1, so pinv(J) = D pinv(Js): the translation rows agree.
            safe = np.where(regular[..., None, None], Js, _eye_rows(legs))
            pinv = np.linalg.inv(safe) if legs == 6 else np.linalg.pinv(safe)
        if signs is not None:
            e = float(settings.leg_length_error)  # type: ignore[arg-type]
            A = pinv[..., :3, :]
            # |A s|^2 = s^T (A^T A) s, at every vertex s of the cube at once.
            G = np.einsum("nmil,nmik->nmlk", A, A).reshape(*A.shape[:2], -1)
            quad = G @ signs_outer.T
            err = e * np.sqrt(np.max(quad, axis=-1))
            _worst_into(out, "accuracy", sl, np.where(regular, err, np.inf))
        if "force" in out:
            # f = pinv(J)^T w = pinv(Js)^T D w.
            Wd = settings.wrenches[None, :, :] * D[:, None, :]
            f = np.einsum("nmil,nwi->nmwl", pinv, Wd)
            fmax = np.max(np.abs(f), axis=(-1, -2))
            _worst_into(out, "force", sl, np.where(regular, fmax, np.inf))
        if progress is not None:
            progress(sl.stop / N)
    return out


def _worst_into(out: dict[str, Any], key: str, sl: slice, values: Array) -> None:
    """Per design, the largest value over poses and its pose index."""
    values = np.where(np.isnan(values), np.inf, values)
    k = np.argmax(values, axis=1)
    out[key][sl] = np.take_along_axis(values, k[:, None], axis=1)[:, 0]
    out[key + "_pose"][sl] = k


def _eye_rows(legs: int) -> Array:
    """A well-conditioned stand-in (legs, 6) for singular Jacobians (results discarded)."""
    return np.eye(legs, 6)


def _sign_vertices(legs: int) -> Array:
    """Vertices of the cube [-1, 1]^legs, one of each +-pair (|A s| is even)."""
    if legs > 12:
        raise ValueError("the accuracy feature handles at most 12 legs")
    k = np.arange(2 ** (legs - 1))
    bits = (k[:, None] >> np.arange(legs - 1)) & 1
    s = np.where(bits == 1, -1.0, 1.0)
    return np.concatenate([s, np.ones((len(k), 1))], axis=1)
