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

Each set of equal poses (a path's shared segment ends) is computed once.
With the conditioning alone, every 8th distinct pose is decomposed first:
its condition number is a floor of the design's worst, and Weyl's bound
(each singular value moves by at most ``|Js - Js_ref|_F``) from it rules out
most of the poses that follow it; the eigenvalues of ``Js^T Js`` bracket
the others' condition numbers, and only the poses that may be a design's
worst get a singular value decomposition; the values and poses are those
of the full computation either way (tests compare them exactly).

On a long path, :class:`LazyConditioning` gives every node a lower bound
(its worst over a few probe poses) and the full computation's worst where
``choose`` asks for it.

Memory is bounded: designs go through in chunks of at most ``_CHUNK``
design-pose pairs.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._types import Array
from .choose_settings import ChooseSettings
from .constraints import Constraint, LegLength
from .constraints.fast import CosineAtLevel, FastTest, LengthInRange, LinearSpeed
from .kinematics import segment_cos_range, segment_length_extremes
from .problem import Problem
from .values import row_norms, unit_rows
from .workspace import Piece, pieces

__all__ = [
    "FULL_PAIRS",
    "LazyConditioning",
    "Poses",
    "WorstCase",
    "worst_ratios",
    "inverse_jacobian_rows",
    "sample_poses",
    "sampled_features",
    "stroke",
]


#: Largest number of design-pose pairs held at once by the sampled features.
_CHUNK = 16384
#: Largest number of design-row pairs held at once by :class:`WorstCase`.
_ROW_CHUNK = 1 << 17


#: How a test gives :class:`WorstCase` its rows' axes.
_FIXED, _TURNED, _PATH = 0, 1, 2


class _NoFamily(Exception):
    """A constraint's fast tests are not of one family :class:`WorstCase` takes."""


def _family(t: FastTest) -> str:
    if isinstance(t, LengthInRange):
        return "length"
    if isinstance(t, CosineAtLevel):
        return "angle"
    return "turning" if t.omega is not None else "speed"


class _PieceArrays:
    """The pieces of :func:`~.workspace.pieces` as the arrays a kind's fast tests read,
    each built at its first reading (most kinds read none)."""

    def __init__(self, every: Sequence[Piece]) -> None:
        self._every = every

    @property
    def count(self) -> int:
        return len(self._every)

    @functools.cached_property
    def rotation(self) -> Array:
        return np.array([p.rotation for p in self._every], dtype=float).reshape(-1, 3, 3)

    @functools.cached_property
    def velocity(self) -> Array | None:
        return self._column([None if p.solid else p.velocity for p in self._every])

    @functools.cached_property
    def omega(self) -> Array | None:
        return self._column([None if p.solid else p.omega_deg_s for p in self._every])

    @staticmethod
    def _column(values: list[Array | None]) -> Array | None:
        if all(v is None for v in values):
            return None
        return np.array([np.zeros(3) if v is None else v for v in values], dtype=float)


class WorstCase:
    """Exact worst values of one constraint, every leg and piece in one numpy pass.

    The same closed forms as the constraint kinds (:mod:`.kinematics`), with
    every edge of every piece, every leg and every direction stacked once,
    so that a batch of designs costs a few array operations, not a Python
    loop per leg and piece (the hot path of :func:`~.tightest.tightest`'s
    local search and of ``choose``).  With ``along_path``, each segment's
    path velocity is one more row, on that segment only (as in
    :mod:`.constraints.leg_velocity`).  Designs go through in chunks of at
    most ``_ROW_CHUNK`` design-row pairs.

    The rows come from the constraint's fast tests (``Constraint.fast_tests``,
    :mod:`.constraints.fast`): a kind whose tests are all speeds
    (:class:`~.constraints.fast.LinearSpeed` translations), all angles
    (:class:`~.constraints.fast.CosineAtLevel`) or all lengths
    (:class:`~.constraints.fast.LengthInRange`) is taken; :meth:`of` says
    which constraints are.  :attr:`family` names which.

    Parameters
    ----------
    constraint : Constraint
        A constraint whose kind gives fast tests of one family (:meth:`of`).
    problem : Problem

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> p = demo_problem()
    >>> speed = WorstCase(p.constraints[0], p).values(np.full((1, 6), 1.8), np.full((1, 6), 0.3))
    >>> round(float(speed.max() / 0.32), 4)   # check's max_ratio at (1.8, 0.3)
    0.9365
    """

    #: What :meth:`values` gives: the largest leg speed, joint angle (degrees) or leg length.
    family: str
    #: Per leg: the speed bound (``"speed"``), else 1.
    bounds: Array
    #: The largest angle (``"angle"``).
    max_deg: float = 180.0
    #: The length range (``"length"``).
    length_range: tuple[float | None, float | None] = (None, None)

    @staticmethod
    def of(constraint: Constraint, problem: Problem) -> WorstCase | None:
        """The worst cases of ``constraint``, or None where its kind has no closed forms here
        (no fast tests, a speed that turns with ``r1``, or tests of two families)."""
        if not constraint.has_fast_tests:
            return None
        try:
            return WorstCase(constraint, problem)
        except _NoFamily:
            return None

    def __init__(self, constraint: Constraint, problem: Problem) -> None:
        self.constraint = constraint
        self.legs = problem.robot.legs
        rows: list[tuple[Array, Array, Array, Array, Array, float, int]] = []
        boxes: list[tuple[Array, Array, Array, Array, Array, float, int]] = []
        every = pieces(problem)
        arrays = _PieceArrays(every)
        per_leg = [constraint.fast_tests(leg, arrays) for leg in range(self.legs)]
        families = {_family(t) for tests in per_leg for t in tests}
        if len(families) > 1 or "turning" in families:
            raise _NoFamily(f"{constraint.kind!r}: fast tests {sorted(families)}")
        self.family = families.pop() if families else "speed"  # no test: every value 0
        self.bounds = np.ones(self.legs)
        for leg, tests in enumerate(per_leg):
            shared = [t for t in tests if isinstance(t, LinearSpeed) and not t.per_piece]
            speeds: list[tuple[Array, float] | None] = [None] * len(tests)
            if shared:
                self.bounds[leg] = shared[0].bound
                V = np.array([t.velocity for t in shared])
                # Scale-safe: a velocity of 1e-308 has no square (values.row_norms).
                dirs = iter(zip(unit_rows(V)[0], row_norms(V).tolist(), strict=True))
                speeds = [
                    next(dirs) if isinstance(t, LinearSpeed) and not t.per_piece else None
                    for t in tests
                ]
            # Per test: a fixed (axis, scale), a per-piece axis or a path velocity.
            plan: list[tuple[int, Any]] = []
            for t, speed in zip(tests, speeds, strict=True):
                if speed is not None:
                    plan.append((_FIXED, speed))
                elif isinstance(t, CosineAtLevel):
                    self.max_deg = t.max_deg
                    plan.append((_TURNED, t) if t.platform else (_FIXED, (t.axis, 1.0)))
                elif isinstance(t, LengthInRange):
                    self.length_range = (t.lo, t.hi)
                    plan.append((_FIXED, (np.zeros(3), 1.0)))
                else:
                    self.bounds[leg] = t.bound
                    plan.append((_PATH, t.velocity))
            u = problem.robot.base_dirs[leg]
            v_leg = problem.robot.platform_dirs[leg]
            for k, piece in enumerate(every):
                w = piece.rotation @ v_leg
                starts, disp = piece.edge_arrays()
                box = piece.solid  # a volume: its interior is tested too
                for how, what in plan:
                    if how == _PATH:
                        # A path velocity, on its segment only.
                        vel = what[k]
                        if not box and vel.any():
                            v = float(np.linalg.norm(vel))
                            if v > 0:
                                rows.append((starts[0], disp[0], u, w, vel / v, v, leg))
                        continue
                    a, scale = what if how == _FIXED else (what.axis_of(piece.rotation), 1.0)
                    for s0, d in zip(starts, disp, strict=True):
                        rows.append((s0, d, u, w, a, scale, leg))
                    if box:
                        boxes.append((piece.start, piece.end, u, w, a, scale, leg))
        order = sorted(range(len(rows)), key=lambda k: rows[k][6])
        rows = [rows[k] for k in order]
        self._rows = len(rows)
        self._s0, self._d, self._u, self._w, self._a = (
            np.array([r[j] for r in rows]) for j in range(5)
        )
        self._scale = np.array([r[5] for r in rows])
        leg_of = np.array([r[6] for r in rows])
        self._leg = leg_of
        self._cuts = np.searchsorted(leg_of, np.arange(self.legs))
        self._has = np.isin(np.arange(self.legs), leg_of)
        if boxes:
            self._blo, self._bhi, self._bu, self._bw, self._ba = (
                np.array([b[j] for b in boxes]) for j in range(5)
            )
            self._bscale = np.array([b[5] for b in boxes])
            self._bleg = np.array([b[6] for b in boxes])
        self._boxes = bool(boxes)

    def _origins(self, R1: Array, r1: Array, leg: NDArray[np.intp], u: Array, w: Array) -> Array:
        """``A' = R1 u - r1 w`` per design and row: (N, E, 3)."""
        return R1[:, leg, None] * u[None] - r1[:, leg, None] * w[None]

    def _per_leg(self, values: Array, reduce: np.ufunc, fill: float) -> Array:
        if self._cuts[-1] >= values.shape[1]:
            # A subset (:meth:`subset`) whose last legs have no rows: reduceat cannot.
            return _fold(values, self._leg, self.legs, reduce, fill)
        out = reduce.reduceat(values, self._cuts, axis=1)
        return np.where(self._has[None, :], out, fill)

    def subset(self, keep: NDArray[np.bool_]) -> WorstCase:
        """The same worst cases over the kept edge rows only (every box's interior kept).

        Each row's value does not depend on the others, so the worst over a
        subset that holds a design's worst rows is that design's worst, to
        the bit (:mod:`.pruned` proves which rows those are).
        """
        out = copy.copy(self)
        out._s0, out._d, out._u, out._w, out._a = (
            x[keep] for x in (self._s0, self._d, self._u, self._w, self._a)
        )
        out._scale = self._scale[keep]
        out._leg = self._leg[keep]
        out._rows = int(np.count_nonzero(keep))
        out._cuts = np.searchsorted(out._leg, np.arange(self.legs))
        out._has = np.isin(np.arange(self.legs), out._leg)
        return out

    def _chunks(self, R1: Array, r1: Array) -> Iterator[tuple[slice, Array, Array]]:
        """Designs in slices of at most ``_ROW_CHUNK`` design-row pairs."""
        N = len(R1)
        step = max(1, _ROW_CHUNK // max(1, self._rows + len(getattr(self, "_bleg", ()))))
        for start in range(0, N, step):
            sl = slice(start, min(N, start + step))
            yield sl, R1[sl], r1[sl]

    def values(self, R1: Array, r1: Array) -> Array:
        """Per design and leg (N, legs): the largest speed, angle (deg) or length."""
        R1 = np.asarray(R1, float)
        r1 = np.asarray(r1, float)
        out = np.empty((len(R1), self.legs))
        for sl, R1c, r1c in self._chunks(R1, r1):
            out[sl] = self._values(R1c, r1c)
        return out

    def _values(self, R1: Array, r1: Array) -> Array:
        if not self._rows:
            # Only path velocities and no moving segment: no leg ever moves.
            return np.zeros((len(R1), self.legs))
        X0 = self._s0[None] - self._origins(R1, r1, self._leg, self._u, self._w)
        if self.family == "length":
            return self._lengths(R1, r1)[1]
        gmax, gmin = segment_cos_range(X0, self._d[None], self._a[None])
        if self._boxes:
            Ap = self._origins(R1, r1, self._bleg, self._bu, self._bw)
            up, down = _rays_meet_boxes(Ap, self._ba, self._blo, self._bhi)
            # A box's rows follow its edges' rows only in leg order: fold by leg.
            bmax = np.where(up, 1.0, -np.inf)
            bmin = np.where(down, -1.0, np.inf)
        if self.family == "speed":
            value = self._scale[None] * np.maximum(gmax, -gmin)
            out = self._per_leg(value, np.maximum, -np.inf)
            if self._boxes:
                bval = self._bscale[None] * np.maximum(bmax, -bmin)
                out = np.maximum(out, _fold(bval, self._bleg, self.legs, np.maximum, -np.inf))
            return out
        gworst = self._per_leg(gmin, np.minimum, np.inf)
        if self._boxes:
            gworst = np.minimum(gworst, _fold(bmin, self._bleg, self.legs, np.minimum, np.inf))
        return np.asarray(np.degrees(np.arccos(np.clip(gworst, -1.0, 1.0))), dtype=float)

    def lengths(self, R1: Array, r1: Array) -> tuple[Array, Array]:
        """Per design and leg (N, legs): smallest and largest leg length."""
        R1 = np.asarray(R1, float)
        r1 = np.asarray(r1, float)
        lo = np.empty((len(R1), self.legs))
        hi = np.empty((len(R1), self.legs))
        for sl, R1c, r1c in self._chunks(R1, r1):
            lo[sl], hi[sl] = self._lengths(R1c, r1c)
        return lo, hi

    def _lengths(self, R1: Array, r1: Array) -> tuple[Array, Array]:
        X0 = self._s0[None] - self._origins(R1, r1, self._leg, self._u, self._w)
        lmin, _, lmax, _ = segment_length_extremes(X0, self._d[None])
        lo = self._per_leg(lmin, np.minimum, np.inf)
        hi = self._per_leg(lmax, np.maximum, -np.inf)
        if self._boxes:
            # Inside a box's faces: the distance from A' to the box.
            Ap = self._origins(R1, r1, self._bleg, self._bu, self._bw)
            near = np.clip(Ap, self._blo[None], self._bhi[None])
            dist = np.sqrt(np.einsum("nki,nki->nk", near - Ap, near - Ap))
            lo = np.minimum(lo, _fold(dist, self._bleg, self.legs, np.minimum, np.inf))
        return lo, hi

    def ratios(self, R1: Array, r1: Array) -> Array:
        """Per design and leg: the worst value over the bound (<= 1: met)."""
        if self.family == "speed":
            ratio: Array = self.values(R1, r1) / self.bounds[None]
            return ratio
        if self.family == "angle":
            return self.values(R1, r1) / self.max_deg
        lo, hi = self.lengths(R1, r1)
        least, most = self.length_range
        ratio = np.zeros_like(lo)
        if most is not None:
            ratio = np.maximum(ratio, hi / most)
        if least is not None:
            with np.errstate(divide="ignore"):
                ratio = np.maximum(ratio, np.where(lo > 0, least / np.where(lo > 0, lo, 1), np.inf))
        return ratio


def worst_ratios(constraint: Constraint, problem: Problem, R1: Array, r1: Array) -> Array:
    """Per design (N,), a constraint's worst ratio to its bound over the workspace, exactly.

    ``R1``, ``r1`` are (N, legs).  A kind whose fast tests :class:`WorstCase`
    takes (:meth:`WorstCase.of`) takes its one numpy pass; a speed that turns
    (a twist, a turning path), the kind's exact slack at every design at once
    (:meth:`Constraint.slack`); any other kind its own ``check`` record at each
    design (``Constraint.ratio``), so that a new kind needs no edit here.

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> p = demo_problem()
    >>> worst_ratios(p.constraints[0], p, np.full((1, 6), 1.8), np.full((1, 6), 0.3)).round(4)
    array([0.9365])
    """
    R1 = np.asarray(R1, float)
    r1 = np.asarray(r1, float)
    # A twist that turns (the constraint's own, or the path's under along_path) adds
    # omega x CB, which WorstCase's closed forms lack.
    rotating = constraint.rotation_rate(problem) is not None
    fast = None if rotating else WorstCase.of(constraint, problem)
    if fast is not None:
        return np.asarray(fast.ratios(R1, r1).max(axis=1), dtype=float)
    bounds = _speed_bounds(constraint, problem) if rotating else None
    if bounds is not None:
        # Speeds that turn with r1: the kind's exact slack (largest |n . (v + omega x CB)|
        # minus the bound), every design at once: the closed forms of check's own record.
        ratio = np.full(len(R1), -np.inf)
        for leg, bound in enumerate(bounds):
            slack = constraint.slack(problem, leg, R1[:, leg], r1[:, leg])
            ratio = np.maximum(ratio, (slack + bound) / bound)
        return ratio
    vectorised = getattr(constraint, "ratios", None)
    if callable(vectorised):
        # A kind's own numpy pass over every design (leg_stroke): (N, legs).
        return np.asarray(np.max(vectorised(problem, R1, r1), axis=1), dtype=float)
    return np.array(
        [constraint.ratio(constraint.report(problem, R1[j], r1[j])) for j in range(len(R1))],
        dtype=float,
    )


def _speed_bounds(constraint: Constraint, problem: Problem) -> list[float] | None:
    """Each leg's bound, for a kind whose fast tests are all speeds and that has a slack."""
    if not constraint.has_fast_tests or type(constraint).slack is Constraint.slack:
        return None
    arrays = _PieceArrays(pieces(problem))
    bounds: list[float] = []
    for leg in range(problem.robot.legs):
        tests = constraint.fast_tests(leg, arrays)
        if not tests or not all(isinstance(t, LinearSpeed) for t in tests):
            return None
        bounds.append(next(t.bound for t in tests if isinstance(t, LinearSpeed)))
    return bounds


def _fold(values: Array, leg: Array, legs: int, reduce: np.ufunc, fill: float) -> Array:
    """Reduce (N, K) columns by their leg into (N, legs)."""
    out = np.full((values.shape[0], legs), fill)
    for k in range(legs):
        cols = leg == k
        if cols.any():
            out[:, k] = reduce.reduce(values[:, cols], axis=1)
    return out


def _rays_meet_boxes(
    origin: Array, a: Array, lo: Array, hi: Array
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """:func:`~.kinematics.rays_meet_box` with one direction and box per column."""
    N = origin.shape[0]
    tlo = np.full(origin.shape[:-1], -np.inf)
    thi = np.full(origin.shape[:-1], np.inf)
    ok = np.ones(origin.shape[:-1], bool)
    for j in range(3):
        aj = np.broadcast_to(a[:, j], (N, a.shape[0]))
        zero = aj == 0
        inside = (origin[..., j] >= lo[:, j]) & (origin[..., j] <= hi[:, j])
        ok &= ~zero | inside
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            t1 = (lo[:, j] - origin[..., j]) / np.where(zero, 1.0, aj)
            t2 = (hi[:, j] - origin[..., j]) / np.where(zero, 1.0, aj)
        tlo = np.where(zero, tlo, np.maximum(tlo, np.minimum(t1, t2)))
        thi = np.where(zero, thi, np.minimum(thi, np.maximum(t1, t2)))
    ok &= tlo <= thi
    return ok & (thi >= 0), ok & (tlo <= 0)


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
    lo, hi = WorstCase(LegLength(max=1.0), problem).lengths(R1m, r1m)
    return np.asarray(np.max(hi - lo, axis=1), dtype=float)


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
        if not piece.solid:  # a line: samples of lambda
            lam = np.linspace(0.0, 1.0, settings.segment_samples)
            pts = piece.start + lam[:, None] * piece.displacement
            names += [piece.describe(float(t)) for t in lam]
        else:  # a volume: a grid of points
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
    out = np.empty(AB.shape[:-1] + (6,))
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.divide(AB, length, out=out[..., :3])
    # CB x n by components, into the same array (np.cross and a concatenation cost
    # a third of the call; the products are np.cross's own).
    a0, a1, a2 = CB[..., 0], CB[..., 1], CB[..., 2]
    n0, n1, n2 = n[..., 0], n[..., 1], n[..., 2]
    out[..., 3] = a1 * n2 - a2 * n1
    out[..., 4] = a2 * n0 - a0 * n2
    out[..., 5] = a0 * n1 - a1 * n0
    return out, CB


def sampled_features(
    problem: Problem,
    R1: Array,
    r1: Array,
    settings: ChooseSettings | None = None,
    progress: Callable[[float], None] | None = None,
    *,
    dedupe: bool = True,
    screen: bool = True,
    poses: Poses | None = None,
) -> dict[str, Any]:
    """Worst conditioning, positioning error and actuator force at designs.

    Parameters
    ----------
    R1, r1 : (N,) shared or (N, legs) per-leg designs.
    settings : ChooseSettings, optional
    dedupe : bool
        Compute each set of equal poses once (:func:`distinct_poses`); the
        answer is the same as without (``dedupe=False``, for tests).
    screen : bool
        With the conditioning alone: bracket every pose's condition number
        from the eigenvalues of ``Js^T Js`` (:func:`_conditioning_candidates`)
        and decompose only the poses that may be a design's worst; the
        answer is the same as without (``screen=False``, for tests).
    poses : Poses, optional
        :func:`sample_poses` of the problem and settings, if already made.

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
    poses = poses if poses is not None else sample_poses(problem, settings)
    R1m, r1m = per_leg_columns(problem, R1, r1)
    N, legs = R1m.shape
    out: dict[str, Any] = {"poses": poses}
    keys = _feature_keys(settings)
    for k in keys:
        out[k] = np.full(N, np.inf)
        out[k + "_pose"] = np.zeros(N, dtype=int)
    if legs < 6 or N == 0:
        return out
    which = distinct_poses(poses) if dedupe else np.arange(len(poses.P))
    for start in range(0, N, _NODE_BLOCK):
        rows = np.arange(start, min(N, start + _NODE_BLOCK))
        if screen and keys == ["conditioning"]:
            which_rows = _conditioning_candidates(problem, R1m, r1m, poses, settings, rows, which)
            for j, cand in zip(rows, which_rows, strict=True):
                _worst_at(problem, R1m, r1m, poses, settings, keys, np.array([j]), cand, out)
        else:
            _worst_at(problem, R1m, r1m, poses, settings, keys, rows, which, out)
        if progress is not None:
            progress((rows[-1] + 1) / N)
    return out


def distinct_poses(poses: Poses) -> NDArray[np.intp]:
    """The first of each set of equal poses (same centre and rotation), in order.

    A path's segments share their ends: the pose ending one segment starts
    the next, and its features need computing once.  Ties go to the first
    pose in any case, so skipping the later copies changes no answer.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[0.0, 0, 1], [1, 0, 1], [1, 0, 1], [2, 0, 1]])
    >>> poses = Poses(P, np.broadcast_to(np.eye(3), (4, 3, 3)), ({},) * 4)
    >>> distinct_poses(poses).tolist()
    [0, 1, 3]
    """
    rows = np.concatenate([poses.P, poses.Rot.reshape(len(poses.P), 9)], axis=1)
    _, first = np.unique(rows, axis=0, return_index=True)
    return np.sort(first).astype(np.intp)


def _feature_keys(settings: ChooseSettings) -> list[str]:
    keys = ["conditioning"]
    if settings.leg_length_error is not None:
        keys.append("accuracy")
    if len(settings.wrenches):
        keys.append("force")
    return keys


#: Designs evaluated together by the sampled features.
_NODE_BLOCK = 64


def _pair_features(
    problem: Problem,
    R1: Array,
    r1: Array,
    P: Array,
    Rot: Array,
    settings: ChooseSettings,
    keys: list[str],
) -> dict[str, Array]:
    """Every sampled feature at designs x poses, (n, m) each (NaN made infinite).

    A pair's value does not depend on which other pairs it is computed with
    (no BLAS product whose rounding follows the batch's shape).
    """
    legs = R1.shape[1]
    J, _ = inverse_jacobian_rows(problem, R1, r1, P, Rot)
    D = _scaling(settings, r1)
    Js = J * D[:, None, None, :]
    finite = np.all(np.isfinite(Js), axis=(-1, -2))
    Js = np.where(finite[..., None, None], Js, 0.0)
    S = np.linalg.svd(Js, compute_uv=False)  # (n, m, 6)
    smin = S[..., -1]
    # Below this the matrix is singular to working precision.
    regular = finite & (smin > 1e-12 * S[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(regular, S[..., 0] / smin, np.inf)
    out = {"conditioning": cond}
    if "accuracy" in keys or "force" in keys:
        # J = Js D^-1, so pinv(J) = D pinv(Js): the translation rows agree.
        safe = np.where(regular[..., None, None], Js, _eye_rows(legs))
        pinv = np.linalg.inv(safe) if legs == 6 else np.linalg.pinv(safe)
    if "accuracy" in keys:
        e = float(settings.leg_length_error)  # type: ignore[arg-type]
        signs = _sign_vertices(legs)
        signs_outer = (signs[:, :, None] * signs[:, None, :]).reshape(len(signs), -1)
        A = pinv[..., :3, :]
        # |A s|^2 = s^T (A^T A) s, at every vertex s of the cube at once.
        G = np.einsum("nmil,nmik->nmlk", A, A).reshape(*A.shape[:2], -1)
        # einsum, not matmul: BLAS may round differently with the batch's shape.
        quad = np.einsum("nmq,sq->nms", G, signs_outer)
        err = e * np.sqrt(np.max(quad, axis=-1))
        out["accuracy"] = np.where(regular, err, np.inf)
    if "force" in keys:
        # f = pinv(J)^T w = pinv(Js)^T D w.
        Wd = settings.wrenches[None, :, :] * D[:, None, :]
        f = np.einsum("nmil,nwi->nmwl", pinv, Wd)
        fmax = np.max(np.abs(f), axis=(-1, -2))
        out["force"] = np.where(regular, fmax, np.inf)
    for k in keys[1:]:
        out[k] = np.where(np.isnan(out[k]), np.inf, out[k])
    return out


def _lengths_L(settings: ChooseSettings, r1: Array) -> Array:
    """The characteristic length of each design (n,)."""
    if settings.characteristic_length is not None:
        return np.full(len(r1), settings.characteristic_length)
    return np.asarray(np.abs(r1).mean(axis=1), dtype=float)


def _scaling(settings: ChooseSettings, r1: Array) -> Array:
    """``D`` (n, 6): 1 on the translation columns, ``1 / L`` on the rotation ones."""
    L = _lengths_L(settings, r1)
    D = np.ones((len(r1), 6))
    D[:, 3:] = np.where(L > 0, 1.0 / np.where(L > 0, L, 1.0), 0.0)[:, None]
    return D


def _worst_at(
    problem: Problem,
    R1m: Array,
    r1m: Array,
    poses: Poses,
    settings: ChooseSettings,
    keys: list[str],
    rows: NDArray[np.intp],
    which: NDArray[np.intp],
    out: dict[str, Any],
) -> None:
    """Per design of ``rows``, the worst of each feature over the poses ``which`` (sorted).

    In blocks of at most ``_CHUNK`` design-pose pairs; ties go to the
    first pose, as in one ``argmax`` over every pose.
    """
    step = max(1, _CHUNK // max(1, len(rows)))
    best = {k: np.full(len(rows), -np.inf) for k in keys}
    where = {k: np.zeros(len(rows), dtype=int) for k in keys}
    for a in range(0, len(which), step):
        cols = which[a : a + step]
        vals = _pair_features(
            problem, R1m[rows], r1m[rows], poses.P[cols], poses.Rot[cols], settings, keys
        )
        for k in keys:
            j = np.argmax(vals[k], axis=1)
            v = np.take_along_axis(vals[k], j[:, None], axis=1)[:, 0]
            better = v > best[k]
            best[k] = np.where(better, v, best[k])
            where[k] = np.where(better, cols[j], where[k])
    for k in keys:
        out[k][rows] = best[k]
        out[k + "_pose"][rows] = where[k]


#: Allowance, in units of eps * |Js|_F^2, for the rounding of the Gram matrix, its
#: eigenvalues and the singular values the answer is made of (LAPACK's backward
#: errors for 6 x 6 matrices are a few tens of eps; this is far above them).
_SCREEN_SLACK = 1e3 * float(np.finfo(float).eps)


#: Every this many distinct poses, a reference whose singular values bound its neighbours'.
_REFERENCE_STEP = 8


def _conditioning_candidates(
    problem: Problem,
    R1m: Array,
    r1m: Array,
    poses: Poses,
    settings: ChooseSettings,
    rows: NDArray[np.intp],
    which: NDArray[np.intp],
) -> list[NDArray[np.intp]]:
    """Per design of ``rows``, the poses of ``which`` that may be its worst conditioned.

    The eigenvalues of ``G = Js^T Js`` (cheaper than the singular values
    of ``Js``) bracket each pose's condition number: with ``d = slack
    |Js|_F^2``, the singular values the full computation would give lie in
    ``sqrt(lambda -+ d)`` widened by ``sqrt(d)``.  A pose whose upper end is
    below the largest lower end over the design's poses is not its worst;
    every other pose (a near tie, a near-singular or non-finite Jacobian)
    is a candidate, decomposed as in the full computation, so the value
    and pose are the full computation's.
    """
    G = _REFERENCE_STEP
    step = max(G, (_CHUNK // max(1, len(rows))) // G * G)
    upper = np.empty((len(rows), len(which)))
    lower = np.empty((len(rows), len(which)))
    scaling = _scaling(settings, r1m[rows])[:, None, None, :]

    def scaled(cols: NDArray[np.intp]) -> tuple[Array, NDArray[np.bool_]]:
        J, _ = inverse_jacobian_rows(problem, R1m[rows], r1m[rows], poses.P[cols], poses.Rot[cols])
        Js = J * scaling
        finite = np.all(np.isfinite(Js), axis=(-1, -2))
        return np.where(finite[..., None, None], Js, 0.0), finite

    # First every G-th pose (a reference): its singular values, and the largest
    # condition number among them, a floor of each design's worst.
    refs = which[::G]
    s_first = np.empty((len(rows), len(refs)))
    s_last = np.empty((len(rows), len(refs)))
    ref_ok = np.empty((len(rows), len(refs)), bool)
    for a in range(0, len(refs), step):
        Js, finite = scaled(refs[a : a + step])
        S = np.linalg.svd(Js, compute_uv=False)
        s_first[:, a : a + len(Js[0])] = S[..., 0]
        s_last[:, a : a + len(Js[0])] = S[..., -1]
        ref_ok[:, a : a + len(Js[0])] = finite & (S[..., -1] > 1e-6 * S[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        floor0 = np.max(np.where(ref_ok, s_first / s_last, 0.0), axis=1) * (1 - 1e-9)
    for a in range(0, len(which), step):
        cols = which[a : a + step]
        Js, finite = scaled(cols)
        # Weyl: each singular value moves by at most |Js - Js_ref|_2 <= |Js - Js_ref|_F from
        # the nearest reference before the pose (a neighbour along the path).
        k = np.arange(a, a + len(cols)) // G
        Jr, _ = scaled(refs[np.unique(k)])
        ref_at = np.searchsorted(np.unique(k), k)
        diff = Js - Jr[:, ref_at]
        E = np.sqrt(np.einsum("nmij,nmij->nm", diff, diff)) * (1 + 1e-9) + 1e-300
        s1, s6 = s_first[:, k], s_last[:, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            weyl_hi = np.where(ref_ok[:, k] & (s6 > E), (s1 + E) / (s6 - E), np.inf)
        weyl_hi = weyl_hi * (1 + 1e-9)
        # The eigenvalue bracket only where the references do not already rule the pose out.
        doubt = ~(finite & (weyl_hi < floor0[:, None]))
        hi = np.where(finite, weyl_hi, np.inf)
        lo = np.zeros_like(hi)
        sl = slice(a, a + len(cols))
        if not doubt.any():
            upper[:, sl] = hi
            lower[:, sl] = np.where(finite, lo, np.inf)
            continue
        Jd = Js[doubt]
        lam = np.linalg.eigvalsh(np.matmul(np.swapaxes(Jd, -1, -2), Jd))
        d = _SCREEN_SLACK * np.einsum("kij,kij->k", Jd, Jd)
        grow = np.sqrt(d)
        smax_hi = np.sqrt(lam[..., -1] + d) + grow
        smax_lo = np.sqrt(np.maximum(lam[..., -1] - d, 0.0)) - grow
        smin_hi = np.sqrt(np.maximum(lam[..., 0] + d, 0.0)) + grow
        smin_lo = np.sqrt(np.maximum(lam[..., 0] - d, 0.0)) - grow
        # Certainly regular (smin > 1e-12 smax in the full computation) with room to spare.
        sure = finite[doubt] & (smin_lo > 1e-6 * smax_hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            hi[doubt] = np.where(sure, smax_hi / np.where(sure, smin_lo, 1.0), np.inf)
            lo[doubt] = np.where(sure, np.maximum(smax_lo, 0.0) / smin_hi, 0.0)
        upper[:, sl] = hi
        lower[:, sl] = np.where(finite, lo, np.inf)  # a non-finite Jacobian is infinite
    floor = lower.max(axis=1)
    return [which[upper[k] >= floor[k]] for k in range(len(rows))]


#: Above this many node-pose pairs, ``choose`` computes the conditioning exactly only
#: where its choice depends on it (:class:`LazyConditioning`); at or below, everywhere.
FULL_PAIRS = 2_000_000


class LazyConditioning:
    """The sampled conditioning of many nodes: a proven lower bound at every node, exact on demand.

    A long path has tens of thousands of sampled poses; the worst condition
    number of every node over every pose is a node-pose product (2,000 nodes
    x 22,000 poses is 44 million Jacobians), and on a workspace small beside
    the robot the condition numbers of one node's poses lie within a few per
    cent of each other, so no perturbation bound rules poses out.  But
    ``choose`` needs the exact worst only where the choice depends on it.

    * ``scouts`` nodes spread over the nodes (farthest first) get every pose
      exactly; the ``top`` worst poses of each, and every pose of an even
      spread of about ``spread`` of them, are the *probes*.
    * Every node gets the worst over the probes: the condition number the
      full computation gives at those poses (each pair's value is computed
      alone, :func:`_pair_features`), so it is at most the node's exact
      worst: a lower bound (:attr:`value`, with :attr:`exact` false).
    * :meth:`exact_at` gives nodes the full computation's worst (value and
      pose, to the bit: the screened SVDs of :func:`sampled_features`) and
      adds each one's worst pose to the probes of the nodes still bounded.

    Memory: the full computation's chunks (``_CHUNK`` node-pose pairs).

    Examples
    --------
    >>> import numpy as np
    >>> from gough_design import demo_problem
    >>> p = demo_problem()
    >>> lazy = LazyConditioning(p, np.array([1.8, 1.5, 1.2]), np.array([0.3, 0.4, 0.5]), scouts=1)
    >>> full = sampled_features(p, np.array([1.8, 1.5, 1.2]), np.array([0.3, 0.4, 0.5]))
    >>> bool(np.all(lazy.value <= full["conditioning"])), int(lazy.exact.sum())
    (True, 1)
    >>> lazy.exact_at(np.arange(3))
    >>> bool(np.array_equal(lazy.value, full["conditioning"]))
    True
    """

    def __init__(
        self,
        problem: Problem,
        R1: Array,
        r1: Array,
        settings: ChooseSettings | None = None,
        *,
        scouts: int = 6,
        top: int = 16,
        spread: int = 64,
        poses: Poses | None = None,
    ) -> None:
        self.problem = problem
        self.settings = settings or ChooseSettings()
        #: :func:`sample_poses` (given, if already made)
        self.poses = poses if poses is not None else sample_poses(problem, self.settings)
        self.which = distinct_poses(self.poses)
        self.R1m, self.r1m = per_leg_columns(problem, R1, r1)
        N = len(self.R1m)
        self.value = np.full(N, -np.inf)  #: the worst condition number found at each node
        self.pose = np.zeros(N, dtype=int)  #: its pose (an index into :attr:`poses`)
        self.exact = np.zeros(N, dtype=bool)  #: where :attr:`value` is over every pose
        self.probes = np.zeros(0, dtype=np.intp)  #: the poses every node has
        if N == 0:
            return
        picks = _spread_nodes(np.column_stack([self.R1m, self.r1m]), scouts)
        found = []
        for j in picks:
            cond = self._every_pose(int(j))
            k = int(np.argmax(cond))  # ties: the first pose, as in the full computation
            self.value[j], self.pose[j], self.exact[j] = cond[k], self.which[k], True
            order = np.argsort(-cond, kind="stable")[:top]
            found.append(self.which[order])
        even = self.which[:: max(1, math.ceil(len(self.which) / spread))]
        self.add_probes(np.concatenate([even, *found]))

    def _every_pose(self, j: int) -> Array:
        """Node j's condition number at every distinct pose (the full computation's values)."""
        rows = np.array([j])
        out = np.empty(len(self.which))
        for a in range(0, len(self.which), _CHUNK):
            cols = self.which[a : a + _CHUNK]
            vals = _pair_features(
                self.problem,
                self.R1m[rows],
                self.r1m[rows],
                self.poses.P[cols],
                self.poses.Rot[cols],
                self.settings,
                ["conditioning"],
            )
            out[a : a + len(cols)] = vals["conditioning"][0]
        return out

    def add_probes(self, poses: NDArray[np.intp]) -> None:
        """Raise the bounded nodes' values to their worst over these poses too."""
        new = np.setdiff1d(np.asarray(poses, dtype=np.intp), self.probes)
        if not len(new):
            return
        self.probes = np.union1d(self.probes, new)
        rows = np.flatnonzero(~self.exact)
        for start in range(0, len(rows), 4 * _NODE_BLOCK):
            block = rows[start : start + 4 * _NODE_BLOCK]
            out = self._columns()
            _worst_at(
                self.problem,
                self.R1m,
                self.r1m,
                self.poses,
                self.settings,
                ["conditioning"],
                block,
                new,
                out,
            )
            v, where = out["conditioning"][block], out["conditioning_pose"][block]
            higher = v > self.value[block]
            self.value[block] = np.where(higher, v, self.value[block])
            self.pose[block] = np.where(higher, where, self.pose[block])

    def _columns(self) -> dict[str, Any]:
        """The columns :func:`_worst_at` fills: a value and a pose per node."""
        return {
            "conditioning": np.empty(len(self.R1m)),
            "conditioning_pose": np.zeros(len(self.R1m), dtype=int),
        }

    def exact_at(self, nodes: NDArray[np.intp]) -> None:
        """The full computation's worst at ``nodes``; their worst poses become probes."""
        rows = np.unique(np.asarray(nodes, dtype=np.intp))
        rows = rows[~self.exact[rows]]
        if not len(rows):
            return
        out = self._columns()
        for start in range(0, len(rows), _NODE_BLOCK):
            block = rows[start : start + _NODE_BLOCK]
            cands = _conditioning_candidates(
                self.problem, self.R1m, self.r1m, self.poses, self.settings, block, self.which
            )
            for j, cand in zip(block, cands, strict=True):
                _worst_at(
                    self.problem,
                    self.R1m,
                    self.r1m,
                    self.poses,
                    self.settings,
                    ["conditioning"],
                    np.array([j]),
                    cand,
                    out,
                )
        self.value[rows] = out["conditioning"][rows]
        self.pose[rows] = out["conditioning_pose"][rows]
        self.exact[rows] = True
        worst = self.pose[rows][np.isfinite(self.value[rows])]
        if (~self.exact).any():
            self.add_probes(np.unique(worst).astype(np.intp))


def _spread_nodes(points: Array, k: int) -> NDArray[np.intp]:
    """``k`` row indices of ``points`` spread over them: farthest-point order from the first.

    Coordinates are scaled by their ranges first (R1 and r1 may differ in size).
    """
    n = len(points)
    if n == 0 or k < 1:
        return np.zeros(0, dtype=np.intp)
    span = np.ptp(points, axis=0)
    x = (points - points.min(axis=0)) / np.where(span > 0, span, 1.0)
    first = int(np.argmin(np.einsum("ij,ij->i", x - x.mean(0), x - x.mean(0))))
    picks = [first]
    dist = np.einsum("ij,ij->i", x - x[first], x - x[first])
    for _ in range(min(k, n) - 1):
        j = int(np.argmax(dist))
        if dist[j] <= 0:
            break
        picks.append(j)
        dist = np.minimum(dist, np.einsum("ij,ij->i", x - x[j], x - x[j]))
    return np.array(picks, dtype=np.intp)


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
