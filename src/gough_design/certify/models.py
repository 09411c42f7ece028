"""Interval enclosures of every bounded quantity, for Gough and sliding robots.

The certified engine bounds functions of the design (R1, r1) and of the
pose: the position parameter of a segment (``lambda``) or the point of a box,
and the Euler angles.  One *target* is one such function: a constraint's
quantity for one leg, on one piece of the workspace, for one velocity or
twist, with a sign (the engine always maximises, so a minimum is the maximum
of the opposite).  A batch of *items* (target, box) is evaluated at once.

Variables
---------
Every item is a box of eight variables, in this order:

``R1, r1``
    the design; thin in ``verify``, a box of the design plane in ``pave``;
``t1, t2, t3``
    the position: ``lambda`` in ``[0, 1]`` on a segment (``t2 = t3 = 0``),
    the point of C itself in a box;
``a1, a2, a3``
    the Euler angles in degrees (thin for a fixed orientation).

Functions (seed and contract notation, legs dropped)
---------------------------------------------------
With ``w = Rot(a) v`` and ``P`` the position of C:

* Gough leg vector ``AB = P + r1 w - R1 u``; leg speed for a translation
  ``V``: ``AB.V / |AB|``; for a twist ``(V, omega)``: ``AB.(V + omega x r1 w)
  / |AB|`` (omega in rad/s); length ``|AB|``; joint cosine ``AB.a / |AB|``
  with ``a`` the axis (turned by ``Rot`` for a platform joint).
* Sliding robot (seed section 5), ``D = P + r1 w - R1 u`` (``OB - R1 u``):
  discriminant ``L^2 - |e x D|^2`` (``= (e.D)^2 - |D|^2 + L^2`` without the
  cancellation), rail coordinate ``s = e.D -+ sqrt(disc)``, joint velocity
  ``s_dot = AB.V' / (e.AB)`` with ``AB = D - s e``, ``e.AB = +-sqrt(disc)``
  and ``V'`` the velocity of B.
* Clearance between legs i and j (``leg_clearance``): the squared distance
  ``|X_i - X_j|^2`` between the points ``X_i = A_i + s AB_i`` and ``X_j = A_j
  + t AB_j`` of their axes; ``s`` and ``t`` in ``[0, 1]`` take the place of
  ``a1, a2`` (the kind is for fixed orientations only), so the maximum of
  ``-|X_i - X_j|^2`` over the pose box is minus the squared distance between
  the segments ``A_iB_i``, ``A_jB_j``, minimised over the poses.  Squared: a
  polynomial, whose gradient enclosures stay finite where the legs nearly
  touch (the norm's derivative is unbounded there).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..problem import (
    Branch,
    Problem,
    RobotKind,
)
from ..vocabulary import Family, Transform
from ..workspace import Piece, pieces
from .gradient import Gradient, centered
from .intervals import DEG, Interval, cos, sin, sqr, sqrt

__all__ = [
    "NVAR",
    "PATH",
    "Evaluation",
    "Model",
    "Quantity",
    "Targets",
    "build",
    "path_twist",
    "path_velocity",
]

Num = Any  # float array, Interval or Gradient

#: Number of variables of an item box: R1, r1, t1, t2, t3, a1, a2, a3.
NVAR = 8


# --- the targets -------------------------------------------------------------------


@dataclass(frozen=True)
class Quantity:
    """One reported worst value of one constraint (``max_speed``, ``min_length``...).

    ``transform`` maps the maximum of the targets' objective onto the
    reported value (a :class:`~gough_design.vocabulary.Transform`).
    """

    constraint: int  #: index of the constraint (from 0); -1 for reachability
    name: str
    transform: Transform
    share: float = 1.0  #: the share of an explicit ``eps`` its enclosure may take


@dataclass
class Targets:
    """The static table of targets: one row each, columns as arrays."""

    quantity: NDArray[np.int64]
    group: NDArray[np.int64]
    leg: NDArray[np.int64]
    piece: NDArray[np.int64]
    #: velocity index (>= 0), twist index (< 0: -1 - j), :data:`PATH` (the piece's
    #: path velocity), or 0
    motion: NDArray[np.int64]
    sign: Array
    divisor: Array  #: the objective is sign * f / divisor
    #: ``|objective| <= cap`` is known exactly (a translation within its bound at
    #: every pose, see :func:`_never_exceeds`): the enclosure is cut there; inf if not
    cap: Array
    thr_lo: Array  #: satisfied where the objective is <= thr_lo (< if strict)
    thr_hi: Array  #: violated where the objective is > thr_hi (>= if strict)
    strict: NDArray[np.bool_]
    box_lo: Array  #: (T, 8) the target's whole box (design columns unused)
    box_hi: Array
    params: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.quantity.size)


@dataclass(frozen=True)
class Group:
    """Targets evaluated by one code path."""

    family: Family
    piece_kind: str  #: "segment" or "box"
    ranged: bool  #: orientation range (else the rotation is precomputed)
    seq: str


@dataclass
class Evaluation:
    """What one evaluation of a batch of items returns (objective = sign f / divisor).

    ``lo, hi``: enclosure over the box (natural intersected with centered);
    ``grad_lo, grad_hi``: (N, 8) gradient enclosure over the box (zero for
    variables not varied); ``mid``: (N, 8) the centre used; ``mid_lo,
    mid_hi``: enclosure of the objective at the centre.
    """

    lo: Array
    hi: Array
    grad_lo: Array
    grad_hi: Array
    mid: Array
    mid_lo: Array
    mid_hi: Array


_EVALUATION_FIELDS = ("lo", "hi", "grad_lo", "grad_hi", "mid", "mid_lo", "mid_hi")

#: Items evaluated at once by :class:`Model` (bounds the temporaries' memory).
CHUNK = 8192


# --- kinematics, generic over floats, intervals and gradients -------------------------


def _axis_index(letter: str) -> int:
    return "xyz".index(letter.lower())


def rotate(x: Sequence[Num], ang: Sequence[Num], seq: str) -> tuple[Num, Num, Num]:
    """An enclosure of ``Rot(ang) @ x`` with SciPy's Euler convention (angles in degrees).

    Lower case: extrinsic, ``Rot = R3 R2 R1`` (R1 applied first); upper
    case: intrinsic, ``Rot = R1 R2 R3`` (R3 applied first).  The angles are
    floats, intervals or interval gradients; the result is an interval (or
    gradient) enclosure, even for float angles.  Float rotations (the exact
    engine's, and the certified engine's starting points) are the pieces'
    matrices, :func:`gough_design.problem.rotation_matrix` (SciPy's convention): one
    convention, tested against SciPy and exact arithmetic for all 24
    sequences in ``tests/test_rotation.py``.
    """
    order = (0, 1, 2) if seq.islower() else (2, 1, 0)
    X, Y, Z = x
    for k in order:
        rad = ang[k] * DEG
        c, s = cos(rad), sin(rad)
        axis = _axis_index(seq[k])
        if axis == 0:
            Y, Z = c * Y - s * Z, s * Y + c * Z
        elif axis == 1:
            X, Z = c * X + s * Z, c * Z - s * X
        else:
            X, Y = c * X - s * Y, s * X + c * Y
    return X, Y, Z


def _dot(a: Sequence[Num], b: Sequence[Num]) -> Num:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Sequence[Num], b: Sequence[Num]) -> tuple[Num, Num, Num]:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def _norm(a: Sequence[Num]) -> Num:
    return sqrt(sqr(a[0]) + sqr(a[1]) + sqr(a[2]))


def _col(arr: Array, k: int) -> Array:
    return np.ascontiguousarray(arr[:, k])


class _Ctx:
    """What a family function sees: the numbers of one batch of one group."""

    def __init__(
        self,
        p: dict[str, Any],
        R1: Num,
        r1: Num,
        P: tuple[Num, Num, Num],
        w: tuple[Num, Num, Num],
        ang: tuple[Num, Num, Num],
        group: Group,
        branch: Branch,
    ) -> None:
        self.p, self.R1, self.r1, self.P, self.w, self.ang = p, R1, r1, P, w, ang
        self.group, self.branch = group, branch

    def vec(self, name: str) -> tuple[Any, Any, Any]:
        a = self.p[name]
        if isinstance(a, Interval):
            return a[:, 0], a[:, 1], a[:, 2]
        return _col(a, 0), _col(a, 1), _col(a, 2)

    def leg_vector(self) -> tuple[Num, Num, Num]:
        """``P + r1 w - R1 u``: the Gough leg, the sliding robot's ``D``."""
        u = self.vec("u")
        return tuple(self.P[k] + self.r1 * self.w[k] - self.R1 * u[k] for k in range(3))

    def point_velocity(self) -> tuple[Num, Num, Num]:
        """Velocity of B: ``V`` or ``V + omega x (r1 w)``."""
        V = self.vec("V")
        if self.group.family.endswith("twist"):
            turn = _cross(self.vec("omega"), self.w)
            return tuple(V[k] + self.r1 * turn[k] for k in range(3))
        return V


def _clip(f: Num, m: Num) -> Num:
    """``f`` known to lie in ``[-m, m]`` (Cauchy-Schwarz): tighten its value enclosure.

    Where the maximum is reached on a whole curve of poses (the leg parallel
    to the velocity) no subdivision tightens the enclosure; this bound does.
    """
    bound = m.v.hi if isinstance(m, Gradient) else _as_iv(m).hi
    if isinstance(f, Gradient):
        return Gradient(_clip(f.v, m), f.d)
    f = _as_iv(f)
    return Interval(np.maximum(f.lo, -bound), np.minimum(f.hi, bound))


def _gough_speed(c: _Ctx) -> Num:
    AB = c.leg_vector()
    Vp = c.point_velocity()
    return _clip(_dot(AB, Vp) / _norm(AB), _norm(Vp))


def _gough_length(c: _Ctx) -> Num:
    return _norm(c.leg_vector())


def _gough_cos(c: _Ctx) -> Num:
    AB = c.leg_vector()
    axis = c.vec("axis")
    if c.group.family == "cos_platform":
        axis = c.vec("axis_turned") if not c.group.ranged else rotate(axis, c.ang, c.group.seq)
    return _clip(_dot(AB, axis) / _norm(AB), 1.0)


def _disc(c: _Ctx, D: Sequence[Num]) -> Num:
    exd = _cross(c.vec("e"), D)
    return c.p["L2"] - (sqr(exd[0]) + sqr(exd[1]) + sqr(exd[2]))


def _slide_disc(c: _Ctx) -> Num:
    return _disc(c, c.leg_vector())


def _slide_s(c: _Ctx) -> Num:
    D = c.leg_vector()
    root = sqrt(_disc(c, D))
    eD = _dot(c.vec("e"), D)
    return eD - root if c.branch is Branch.LOW else eD + root


def _slide_speed(c: _Ctx) -> Num:
    D = c.leg_vector()
    e = c.vec("e")
    root = sqrt(_disc(c, D))
    eD = _dot(e, D)
    Vp = c.point_velocity()
    if c.branch is Branch.LOW:
        s, eAB = eD - root, root  # e.AB = e.D - s
    else:
        s, eAB = eD + root, -root
    # With V' = (V'.e) e + V'_perp, s_dot = V'.e + AB.V'_perp / (e.AB): a velocity
    # along the rail moves every base joint at V'.e, whatever the pose, and a
    # constant maximum is one no subdivision would pin down otherwise.
    Vi = [x if isinstance(x, (Interval, Gradient)) else Interval(x) for x in Vp]
    ve = _dot(e, Vi)  # intervals: e and a translation V are both exact floats
    perp = [Vi[k] - ve * e[k] for k in range(3)]
    return ve + (_dot(D, perp) - s * _dot(e, perp)) / eAB


def _clearance(c: _Ctx) -> Num:
    # X_i - X_j with s = a1, t = a2, grouped so that P (which moves along the
    # segment) appears once, times s - t: the form without the dependency of
    # s AB_i - t AB_j, whose natural enclosure stays as wide as P's range.
    s, t = c.ang[0], c.ang[1]
    u, u2, w2 = c.vec("u"), c.vec("u2"), c.vec("w2_fixed")
    si, ti = 1.0 - s, 1.0 - t
    st = s - t
    d = tuple(
        c.R1 * (si * u[k] - ti * u2[k]) + c.r1 * (s * c.w[k] - t * w2[k]) + st * c.P[k]
        for k in range(3)
    )
    return sqr(d[0]) + sqr(d[1]) + sqr(d[2])


_FAMILIES: dict[Family, Callable[[_Ctx], Num]] = {
    Family.SPEED: _gough_speed,
    Family.TWIST: _gough_speed,
    Family.LENGTH: _gough_length,
    Family.COS_BASE: _gough_cos,
    Family.COS_PLATFORM: _gough_cos,
    Family.S_DISC: _slide_disc,
    Family.S_STROKE: _slide_s,
    Family.S_SPEED: _slide_speed,
    Family.S_TWIST: _slide_speed,
    Family.CLEARANCE: _clearance,
}


# --- building the targets of a problem ------------------------------------------------


def _never_exceeds(V: Array, bound: float, rail: Array | None = None) -> bool:
    """Whether the joint speed for the translation ``V`` is at most ``bound`` at every pose.

    Decided exactly (rational arithmetic: no rounding at equality).  A Gough
    leg's speed ``AB.V / |AB|`` is at most ``|V|`` (Cauchy-Schwarz): true
    when ``|V| <= bound``.  A rail's speed ``AB.V / (e.AB)`` has no such
    bound (it grows without limit near a singular pose); only a velocity
    along the rail, ``V = c e``, gives the same speed ``c`` at every pose:
    true when ``V`` is exactly parallel to ``rail`` and ``|c| <= bound``.
    """
    # Far from equality a float computation decides it (relative error a few
    # ulps); near it, rational arithmetic does.
    Va = np.asarray(V, float)
    v2, bb = float(Va @ Va), float(bound) ** 2
    if rail is None and abs(v2 - bb) > 1e-9 * max(v2, bb):
        return v2 < bb
    if rail is not None:
        ea = np.asarray(rail, float)
        off = np.cross(Va, ea)
        if float(off @ off) > 1e-18 * v2 * float(ea @ ea):
            return False  # clearly not along the rail
    Vq = [Fraction(float(x)) for x in V]
    b2 = Fraction(float(bound)) ** 2
    if rail is None:
        return sum(x * x for x in Vq) <= b2
    e = [Fraction(float(x)) for x in rail]
    k = max(range(3), key=lambda i: abs(e[i]))
    if e[k] == 0:
        return False
    c = Vq[k] / e[k]
    return all(Vq[i] == c * e[i] for i in range(3)) and c * c <= b2


#: The ``motion`` of a target whose velocity is its segment's path velocity.
PATH = np.iinfo(np.int64).max


def path_velocity(along_path: bool, pc: Piece) -> Array | None:
    """The path velocity a ``leg_velocity`` constraint checks on piece ``pc``, if any.

    With ``along_path``, a segment with a speed (and a length) moves at
    ``speed * (to - from) / |to - from|``: one more velocity, on that
    segment only.
    """
    if not along_path or pc.solid:
        return None
    return pc.velocity


def path_twist(along_path: bool, pc: Piece) -> tuple[Array, Array] | None:
    """The path twist ``(v, omega_deg_s)`` checked on piece ``pc``, if any (zeros for none).

    A segment that turns (``omega_deg_s``) moves B at ``v + omega x CB``; a
    turn in place has ``v = 0``.
    """
    if not along_path or pc.solid or not pc.moves:
        return None
    zero = np.zeros(3)
    v = zero if pc.velocity is None else np.asarray(pc.velocity, float)
    w = zero if pc.omega_deg_s is None else np.asarray(pc.omega_deg_s, float)
    return v, w


def _piece_box(pc: Piece) -> tuple[Array, Array]:
    """The piece's item box: design columns 0, then its position and orientation ranges.

    Position: ``lambda`` in ``[0, 1]`` on a segment, C's box in a box; orientation:
    the Euler range, or the fixed angles (a thin range).
    """
    lo = np.zeros(NVAR)
    hi = np.zeros(NVAR)
    if not pc.solid:
        hi[2] = 1.0
    else:
        lo[2:5] = pc.start
        hi[2:5] = pc.end
    if pc.euler_range_deg is not None:
        lo[5:8] = pc.euler_range_deg[:, 0]
        hi[5:8] = pc.euler_range_deg[:, 1]
    elif pc.euler_deg is not None:
        lo[5:8] = hi[5:8] = pc.euler_deg
    else:
        raise ValueError(f"{pc.kind} {pc.number}: a piece without its Euler angles")
    return lo, hi


_FAMILY_NAMES = tuple(_FAMILIES)

# Columns of a target row: name -> (default, width).
_COLUMNS: dict[str, tuple[Any, int]] = {
    "quantity": (0, 1),
    "family": (0, 1),
    "leg": (0, 1),
    "piece": (0, 1),
    "sign": (1.0, 1),
    "thr_lo": (np.inf, 1),
    "thr_hi": (np.inf, 1),
    "strict": (False, 1),
    "motion": (0, 1),
    "V": (0.0, 3),
    "omega_deg": (0.0, 3),
    "divisor": (1.0, 1),
    "cap": (np.inf, 1),
    "axis": (0.0, 3),
    "pair": (0, 1),  #: clearance: the other leg (from 0)
}


class _Rows:
    """Collects target rows block by block (columns as arrays), then stacks them."""

    def __init__(self) -> None:
        self.blocks: list[tuple[int, dict[str, Any]]] = []

    def add(self, n: int, **cols: Any) -> None:
        """``n`` rows; each column an array of ``n`` (rows) or one value for all."""
        if n:
            if isinstance(cols["family"], str):
                cols["family"] = _FAMILY_NAMES.index(cols["family"])
            self.blocks.append((n, cols))

    def __len__(self) -> int:
        return sum(n for n, _ in self.blocks)

    def distinct(self, name: str) -> tuple[Array, NDArray[np.int64]]:
        """The distinct rows of a 3-column, and each row's index among them.

        A block gives a column one value for all its rows (the cheap case) or
        an array of rows.
        """
        values: list[tuple[float, ...]] = []
        index: dict[tuple[float, ...], int] = {}
        parts = []
        default = (float(_COLUMNS[name][0]),) * 3
        for n, cols in self.blocks:
            value = np.asarray(cols.get(name, default), float)
            flat = value.reshape(-1, 3)
            ids = np.empty(len(flat), np.int64)
            for r, row in enumerate(map(tuple, flat.tolist())):
                ids[r] = index.setdefault(row, len(index))
                if ids[r] == len(values):
                    values.append(row)
            parts.append(np.broadcast_to(ids, (n,)) if value.ndim == 1 else ids)
        ids_all = np.concatenate(parts) if parts else np.zeros(0, np.int64)
        return np.array(values, float).reshape(-1, 3), ids_all

    def column(self, name: str) -> NDArray[Any]:
        default, width = _COLUMNS[name]
        dtype = np.asarray(default).dtype
        parts = []
        for n, cols in self.blocks:
            value = np.asarray(cols.get(name, default), dtype=dtype)
            parts.append(np.broadcast_to(value, (n, width) if width > 1 else (n,)))
        if not parts:
            return np.zeros((0, width) if width > 1 else (0,), dtype)
        return np.concatenate(parts)


class _Builder:
    """The rows of one constraint, as its kind adds them (see ``constraints.kind.Rows``)."""

    PATH = PATH

    def __init__(
        self,
        rows: _Rows,
        quantities: list[Quantity],
        problem: Problem,
        pcs: Sequence[Piece],
        legs: Sequence[int],
        for_pave: bool,
        j: int,
    ) -> None:
        self._rows = rows
        self._quantities = quantities
        self._pcs = pcs
        self._j = j
        self.legs = legs
        self.robot_legs = problem.robot.legs
        self.for_pave = for_pave
        sliding = problem.robot.kind is RobotKind.SLIDING
        self.rails: Array | None = problem.robot.rail_dirs if sliding else None
        self.where = f"constraint[{j + 1}]"
        self.piece_count = len(pcs)

    def quantity(self, name: str, transform: str, share: float = 1.0) -> int:
        self._quantities.append(Quantity(self._j, name, Transform(transform), share))
        return len(self._quantities) - 1

    def each_pose(
        self, q: int, family: str, sign: float, thr: tuple[float, float], **extra: Any
    ) -> None:
        every = np.arange(len(self._pcs))
        for leg in self.legs:
            self._rows.add(
                len(self._pcs),
                quantity=q,
                family=family,
                leg=leg,
                piece=every,
                sign=sign,
                thr_lo=thr[0],
                thr_hi=thr[1],
                **extra,
            )

    def add(self, n: int, **cols: Any) -> None:
        self._rows.add(n, **cols)

    def __len__(self) -> int:
        return len(self._rows)

    def family(self, name: str) -> int:
        return _FAMILY_NAMES.index(name)

    def path_velocity(self, piece: int, along_path: bool) -> Array | None:
        return path_velocity(along_path, self._pcs[piece])

    def path_twist(self, piece: int, along_path: bool) -> tuple[Array, Array] | None:
        return path_twist(along_path, self._pcs[piece])

    def never_exceeds(self, V: Array, bound: float, rail: Array | None) -> bool:
        return _never_exceeds(V, bound, rail)

    def resting_piece(self) -> int:
        return next(i for i, pc in enumerate(self._pcs) if pc.speed is not None)

    def cos_enclosure(self, degrees: float) -> tuple[float, float]:
        cm = (Interval(degrees) * DEG).cos()
        return float(cm.lo), float(cm.hi)


def build(
    problem: Problem, legs: Sequence[int], *, for_pave: bool
) -> tuple[Targets, list[Group], list[Quantity]]:
    """Every target of the problem's constraints for the given legs.

    ``for_pave``: thresholds are the constraints' bounds and only bounded
    sides are kept; otherwise (``verify``) every reported quantity gets its
    targets.  Rows come leg by leg, then piece by piece (for a velocity
    bound: the velocities, the twists, then the piece's path velocity, each
    with both signs); the tables are built as arrays, once per block.  Each
    constraint adds its own (``Constraint.certified_rows``).
    """
    rows = _Rows()
    quantities: list[Quantity] = []
    pcs = pieces(problem)
    if problem.robot.kind is RobotKind.SLIDING:
        reach = _Builder(rows, quantities, problem, pcs, legs, for_pave, -1)
        q = reach.quantity("min_discriminant", Transform.MIN)
        reach.each_pose(q, "s_disc", -1.0, (0.0, 0.0), strict=True)
    for j, c in enumerate(problem.constraints):
        c.certified_rows(_Builder(rows, quantities, problem, pcs, legs, for_pave, j))
    targets, groups = _stack(problem, rows, pcs)
    return targets, groups, quantities


def _stack(problem: Problem, rows: _Rows, pcs: Sequence[Piece]) -> tuple[Targets, list[Group]]:
    robot = problem.robot
    col = rows.column
    piece = col("piece").astype(np.int64)
    legs = col("leg").astype(np.int64)
    family = col("family").astype(np.int64)
    T = len(piece)
    # Per piece, once: its box, ends, kind, orientation.
    n = len(pcs)
    pboxes = [_piece_box(pc) for pc in pcs]
    p_lo = np.array([b[0] for b in pboxes]).reshape(n, NVAR)
    p_hi = np.array([b[1] for b in pboxes]).reshape(n, NVAR)
    zero = np.zeros(3)
    p_start = np.array([pc.start if not pc.solid else zero for pc in pcs]).reshape(n, 3)
    p_end = np.array([pc.end if not pc.solid else zero for pc in pcs]).reshape(n, 3)
    seq_names = sorted({pc.euler_seq for pc in pcs})
    p_seq = np.array([seq_names.index(pc.euler_seq) for pc in pcs], np.int64)
    p_box = np.array([pc.solid for pc in pcs], np.int64)
    p_ranged = np.array([pc.euler_range_deg is not None for pc in pcs], np.int64)

    # Groups (family, kind of piece, orientation range, sequence), in order of appearance.
    nseq = max(1, len(seq_names))
    key = ((family * 2 + p_box[piece]) * 2 + p_ranged[piece]) * nseq + p_seq[piece]
    uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    gid = rank[inverse.reshape(-1)]
    groups = []
    for code in uniq[order].tolist():
        rest, sq = divmod(code, nseq)
        rest, ranged = divmod(rest, 2)
        f, is_box = divmod(rest, 2)
        groups.append(
            Group(_FAMILY_NAMES[f], "box" if is_box else "segment", bool(ranged), seq_names[sq])
        )
    box_lo, box_hi = p_lo[piece], p_hi[piece]
    pair = col("pair").astype(np.int64)
    clearance = family == _FAMILY_NAMES.index(Family.CLEARANCE)
    if clearance.any():  # the points of the two axes, s and t, in the first two angles
        box_lo[np.ix_(clearance, [5, 6])] = 0.0
        box_hi[np.ix_(clearance, [5, 6])] = 1.0
    start = p_start[piece]
    omega = Interval(col("omega_deg")) * DEG
    v = robot.platform_dirs[legs] if T else np.zeros((0, 3))
    axis = col("axis")
    # Fixed orientations: turn v and the platform axes once per (piece, vector),
    # as thin intervals.
    w = _turn_rows(piece, legs, robot.platform_dirs, p_lo, p_seq, seq_names)
    axes, axis_id = rows.distinct("axis")
    axis_turned = _turn_rows(piece, axis_id, axes, p_lo, p_seq, seq_names)
    params: dict[str, Any] = {
        "u": robot.base_dirs[legs] if T else np.zeros((0, 3)),
        "v": v,
        "w_fixed": w,
        "start": start,
        "disp": Interval(p_end[piece]) - start,
        "V": col("V"),
        "omega": omega,
        "axis": axis,
        "axis_turned": axis_turned,
    }
    if clearance.any():  # else nothing reads them
        params["pair"] = pair
        params["u2"] = robot.base_dirs[pair]
        params["w2_fixed"] = _turn_rows(piece, pair, robot.platform_dirs, p_lo, p_seq, seq_names)
    if robot.kind is RobotKind.SLIDING:
        assert robot.leg_length is not None and robot.rail_dirs is not None
        params["e"] = robot.rail_dirs[legs]
        params["L2"] = Interval(robot.leg_length[legs]).sqr()
    targets = Targets(
        quantity=col("quantity").astype(np.int64),
        group=gid,
        leg=legs,
        piece=piece,
        motion=col("motion").astype(np.int64),
        sign=col("sign"),
        divisor=col("divisor"),
        cap=col("cap"),
        thr_lo=col("thr_lo"),
        thr_hi=col("thr_hi"),
        strict=col("strict"),
        box_lo=box_lo,
        box_hi=box_hi,
        params=params,
    )
    return targets, groups


def _turn_rows(
    piece: NDArray[np.int64],
    which: NDArray[np.int64],
    vectors: Array,
    p_lo: Array,
    p_seq: NDArray[np.int64],
    seq_names: list[str],
) -> Interval:
    """``Rot(piece) vectors[which]`` row by row, once per distinct (piece, vector).

    The rotation is the piece's fixed orientation (its box's lower angles),
    in interval arithmetic: a thin, rigorous enclosure.
    """
    T = len(piece)
    if not T:
        return Interval(np.zeros((0, 3)))
    nw = int(which.max()) + 1
    pairs, inverse = np.unique(piece * nw + which, return_inverse=True)
    inverse = inverse.reshape(-1)
    pp, ww = np.divmod(pairs, nw)
    x = vectors[ww]
    lo = np.zeros((len(pairs), 3))
    hi = np.zeros((len(pairs), 3))
    seq_of = p_seq[pp]
    for sq in np.unique(seq_of):
        sel = seq_of == sq
        a = tuple(Interval(p_lo[pp[sel], 5 + k]) for k in range(3))
        r = rotate((x[sel, 0], x[sel, 1], x[sel, 2]), a, seq_names[int(sq)])
        for k in range(3):
            rk = r[k] if isinstance(r[k], Interval) else Interval(r[k])
            lo[sel, k] = rk.lo
            hi[sel, k] = rk.hi
    return Interval(lo[inverse], hi[inverse])


# --- evaluating items -------------------------------------------------------------------


class Model:
    """Evaluates items (target, box) of one problem's targets.

    Parameters
    ----------
    problem : Problem
    legs : sequence of int
        Legs (from 0) whose targets are built.
    for_pave : bool
        Thresholds of the constraints (``pave``) or reporting (``verify``).
    """

    def __init__(self, problem: Problem, legs: Sequence[int], *, for_pave: bool) -> None:
        self.problem = problem
        self.targets, self.groups, self.quantities = build(problem, legs, for_pave=for_pave)
        self.pieces = pieces(problem)
        self.branch = problem.robot.rail_branch
        #: boxes evaluated with gradient and centered form so far (for the benches)
        self.evaluations = 0
        #: boxes or points evaluated without gradient so far
        self.point_evaluations = 0

    def _params(self, tgt: NDArray[np.int64]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in self.targets.params.items():
            out[k] = v[tgt]
        return out

    def _numbers(
        self, g: Group, p: dict[str, Any], x: list[Num]
    ) -> tuple[Num, Num, tuple[Num, Num, Num], tuple[Num, Num, Num], tuple[Num, Num, Num]]:
        R1, r1 = x[0], x[1]
        if g.piece_kind == "segment":
            lam = x[2]
            disp = p["disp"]
            P = tuple(lam * disp[:, k] + _col(p["start"], k) for k in range(3))
        else:
            P = (x[2], x[3], x[4])
        ang = (x[5], x[6], x[7])
        if g.ranged:
            v = p["v"]
            w = rotate((_col(v, 0), _col(v, 1), _col(v, 2)), ang, g.seq)
        else:
            wf = p["w_fixed"]
            w = (wf[:, 0], wf[:, 1], wf[:, 2])
        return R1, r1, P, w, ang

    def _objective(self, g: Group, tgt: NDArray[np.int64], x: list[Num]) -> Num:
        p = self._params(tgt)
        R1, r1, P, w, ang = self._numbers(g, p, x)
        f = _FAMILIES[g.family](_Ctx(p, R1, r1, P, w, ang, g, self.branch))
        sign = self.targets.sign[tgt]
        div = self.targets.divisor[tgt]
        if np.any(sign < 0):
            f = f * sign  # exact, but one ulp wider: only where needed
        if np.any(div != 1.0):
            f = f / div
        cap = self.targets.cap[tgt]
        if np.any(cap < np.inf):
            f = _clip(f, Interval(cap))  # a bound known exactly, beyond the rounding
        return f

    def points(self, tgt: NDArray[np.int64], x: Array) -> Interval:
        """Enclosure of the objective at points ``x`` (N, 8)."""
        return self.natural(tgt, x, x)

    def natural(self, tgt: NDArray[np.int64], lo: Array, hi: Array) -> Interval:
        """The natural interval extension of the objective over boxes (no gradient).

        Evaluated :data:`CHUNK` items at a time: the temporaries of the
        interval arithmetic are bounded whatever the number of items.
        """
        with quiet():
            n = len(tgt)
            if n <= CHUNK:
                return self._natural(tgt, lo, hi)
            out_lo, out_hi = np.empty(n), np.empty(n)
            for s in range(0, n, CHUNK):
                e = slice(s, s + CHUNK)
                f = self._natural(tgt[e], lo[e], hi[e])
                out_lo[e], out_hi[e] = f.lo, f.hi
            return Interval(out_lo, out_hi)

    def _natural(self, tgt: NDArray[np.int64], lo: Array, hi: Array) -> Interval:
        tgt = np.asarray(tgt, np.int64)
        self.point_evaluations += len(tgt)
        out_lo = np.empty(len(tgt))
        out_hi = np.empty(len(tgt))
        groups = self.targets.group[tgt]
        for gi in np.unique(groups):
            sel = np.flatnonzero(groups == gi)
            g = self.groups[gi]
            xs = [Interval(lo[sel, j], hi[sel, j]) for j in range(NVAR)]
            f = _as_iv(self._objective(g, tgt[sel], xs))
            out_lo[sel] = _nan_to(f.lo, -np.inf)
            out_hi[sel] = _nan_to(f.hi, np.inf)
        return Interval(out_lo, out_hi)

    def evaluate(self, tgt: NDArray[np.int64], lo: Array, hi: Array) -> Evaluation:
        """Enclosures over item boxes ``[lo, hi]`` (N, 8) of targets ``tgt`` (N,).

        Evaluated :data:`CHUNK` items at a time, as :meth:`natural`.
        """
        with quiet():
            n = len(tgt)
            if n <= CHUNK:
                return self._evaluate(tgt, lo, hi)
            parts = [
                self._evaluate(tgt[s : s + CHUNK], lo[s : s + CHUNK], hi[s : s + CHUNK])
                for s in range(0, n, CHUNK)
            ]
            return Evaluation(
                *(np.concatenate([getattr(p, f) for p in parts]) for f in _EVALUATION_FIELDS)
            )

    def _evaluate(self, tgt: NDArray[np.int64], lo: Array, hi: Array) -> Evaluation:
        tgt = np.asarray(tgt, np.int64)
        N = len(tgt)
        self.evaluations += N
        out = Evaluation(
            lo=np.empty(N),
            hi=np.empty(N),
            grad_lo=np.zeros((N, NVAR)),
            grad_hi=np.zeros((N, NVAR)),
            mid=np.empty((N, NVAR)),
            mid_lo=np.empty(N),
            mid_hi=np.empty(N),
        )
        mid = Interval(lo, hi).mid
        out.mid[:] = mid
        groups = self.targets.group[tgt]
        for gi in np.unique(groups):
            sel = np.flatnonzero(groups == gi)
            g = self.groups[gi]
            glo, ghi, gmid = lo[sel], hi[sel], mid[sel]
            active = np.array([j for j in range(NVAR) if np.any(glo[:, j] < ghi[:, j])], np.intp)
            at_mid = self._objective(g, tgt[sel], [Interval(gmid[:, j]) for j in range(NVAR)])
            at_mid = at_mid if isinstance(at_mid, Interval) else Interval(at_mid)
            if len(active):
                box = Interval(glo[:, active].T, ghi[:, active].T)
                seeds = Gradient.variables(box)
                xs: list[Num] = [Interval(glo[:, j]) for j in range(NVAR)]
                for k, j in enumerate(active):
                    xs[j] = seeds[k]
                f = self._objective(g, tgt[sel], xs)
                if not isinstance(f, Gradient):  # the function ignores the varied inputs
                    f = Gradient(_as_iv(f), Interval(np.zeros((len(active), len(sel)))))
                enc = centered(f, at_mid, glo[:, active].T, ghi[:, active].T, gmid[:, active].T)
                out.grad_lo[np.ix_(sel, active)] = _nan_to(f.d.lo.T, -np.inf)
                out.grad_hi[np.ix_(sel, active)] = _nan_to(f.d.hi.T, np.inf)
            else:
                enc = at_mid
            out.lo[sel] = _nan_to(enc.lo, -np.inf)
            out.hi[sel] = _nan_to(enc.hi, np.inf)
            out.mid_lo[sel] = _nan_to(at_mid.lo, -np.inf)
            out.mid_hi[sel] = _nan_to(at_mid.hi, np.inf)
        return out


def quiet() -> Any:
    """Overflow to infinity and 0 * inf are part of interval arithmetic, not errors."""
    return np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore")


def _as_iv(f: Any) -> Interval:
    return f if isinstance(f, Interval) else Interval(f)


def _nan_to(a: Array, value: float) -> Array:
    return np.where(np.isnan(a), value, a)
