"""``kind = "leg_velocity"``: ``|rho_dot_i| <= max_i`` for every pose and velocity.

``rho_dot = AB.V / |AB| = |V| g`` with ``g`` the cosine of the leg with
``V``: the bound holds everywhere iff ``max |g| <= max_i / |V|`` over the
workspace, and it always holds when ``max_i >= |V|``.

With ``along_path``, each segment with a speed adds its path velocity
``speed * (to - from) / |to - from|`` on that segment only: one more
(pose, axis, level) item per such segment, never applied elsewhere.

Twists (a constraint's ``twists`` with an angular velocity, a segment's path
twist with ``omega_deg_s``): the leg speed is ``n . (v + omega x CB)``.  At a
fixed design and orientation the velocity of B, ``v + r1 (omega x w)``, is
the same all along a segment (and in a box), so ``check``'s worst case is the
closed form of a translation at that velocity, exact.  Across designs it
turns with ``r1``: no conic carries the boundary, and the commands needing a
region refuse these (:meth:`LegVelocity.rotation_rate`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple, Self

import numpy as np
from numpy.typing import NDArray

from .. import tables
from .._types import Array, Vec
from ..answers import LegVelocityCheck, Pose
from ..errors import ProblemError
from ..kinematics import point_velocity, segment_cos_extremes, segment_cos_range
from ..problem import Problem, RobotKind
from ..spans import Carrier, Pinches
from ..values import positive_reals, reals, row_norms, unit_rows, vector
from ..vocabulary import Side
from ..workspace import SegmentPiece
from .cosine import CosItem, cos_carriers, cos_extremes, cos_pinches, workspace_cos_range
from .fast import FastTest, LinearSpeed, Pieces
from .kind import BoundRow, Constraint, Limit, Rows, register
from .poses import LegPose, as_points, leg_poses, segment_arrays
from .shared import by_group


def _items(
    c: LegVelocity, problem: Problem, legs: Sequence[int]
) -> tuple[list[CosItem], list[int]]:
    """(pose, axis, level) items of every leg's binding velocities, and each item's leg slot."""
    V = c.translations
    speed, axes_of = row_norms(V), unit_rows(V)[0]
    items: list[CosItem] = []
    slot: list[int] = []
    for k, leg in enumerate(legs):
        with np.errstate(over="ignore"):  # a speed of 5e-324: level inf, never binds
            level = c.bound(leg) / speed
        fast = np.flatnonzero(level < 1)  # the others never bind: |leg speed| <= |V|
        for lp in leg_poses(problem, leg):
            items += [(lp, axes_of[j], float(level[j])) for j in fast]
            slot += [k] * len(fast)
        lps, axes, speeds = _path(c, problem, leg)[:3]
        items += [(lp, axes[i], c.bound(leg) / float(speeds[i])) for i, lp in enumerate(lps)]
        slot += [k] * len(lps)
    return items, slot


class _Path(NamedTuple):
    """The leg on the segments whose path twist is checked, stacked once."""

    poses: list[LegPose]
    axes: Array  #: (m, 3) unit directions of the path velocities (z for a turn in place)
    speeds: Array  #: (m,)
    starts: Array  #: (m, 3)
    disp: Array  #: (m, 3)
    w: Array  #: (m, 3) the platform direction on each segment
    #: (m, 3) ``omega x w``, omega the path's angular velocity in rad/s (zero: none):
    #: the velocity of B is ``v + r1 (omega x w)``, constant along the segment
    turn: Array


_EMPTY = _Path(
    [],
    np.zeros((0, 3)),
    np.zeros(0),
    np.zeros((0, 3)),
    np.zeros((0, 3)),
    np.zeros((0, 3)),
    np.zeros((0, 3)),
)


def _path(c: LegVelocity, problem: Problem, leg: int, every: bool = False) -> _Path:
    """The leg on every segment whose path velocity can bind (faster than the bound).

    ``every``: on every segment with a path velocity, binding or not (for ``check``).
    """
    if not c.along_path:
        return _EMPTY
    # Found once per (constraint, leg), kept with the problem's workspace.
    return problem.workspace.memo(
        ("leg_velocity.path", c, leg, every), lambda: _find_path(c, problem, leg, every)
    )


def _find_path(c: LegVelocity, problem: Problem, leg: int, every: bool) -> _Path:
    moving = [lp for lp in leg_poses(problem, leg) if lp.piece.moves]
    if not moving:
        return _EMPTY
    zero = np.zeros(3)
    vel = np.array([zero if lp.piece.velocity is None else lp.piece.velocity for lp in moving])
    omega = np.radians(
        np.array([zero if lp.piece.omega_deg_s is None else lp.piece.omega_deg_s for lp in moving])
    )
    w = np.array([lp.w for lp in moving])
    turn = np.cross(omega, w)
    speeds = row_norms(vel)  # a speed of 1e-308 has no square
    # A translation never binds below the bound (|leg speed| <= |v|); a twist may.
    keep = np.any(turn != 0, axis=1) | (speeds > (-1.0 if every else c.bound(leg)))
    lps = [lp for lp, k in zip(moving, keep.tolist(), strict=True) if k]
    if not lps:
        return _EMPTY
    safe = np.where(speeds[keep] > 0, speeds[keep], 1.0)
    axes = np.where(speeds[keep, None] > 0, vel[keep] / safe[:, None], np.array([0.0, 0.0, 1.0]))
    return _Path(
        lps,
        axes,
        speeds[keep],
        np.array([lp.piece.start for lp in lps]),
        np.array([lp.piece.displacement for lp in lps]),
        w[keep],
        turn[keep],
    )


_CHUNK = 1 << 18  #: segments x design points evaluated at once (memory bound)


def _path_worst(c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
    """Largest |leg speed| (N,) under the path velocities, each on its own segment."""
    worst = np.zeros(R1.shape)
    lps, axes, speeds, starts, disp, w, turn = _path(c, problem, leg)
    if not lps:
        return worst
    u = lps[0].u
    turns = bool(np.any(turn))
    step = max(1, _CHUNK // max(1, R1.size))
    for i in range(0, len(lps), step):
        sl = slice(i, i + step)
        # (segment, point, 3): X0 = start - A', A' = R1 u - r1 w.
        X0 = starts[sl, None, :] - (R1[None, :, None] * u - r1[None, :, None] * w[sl, None, :])
        if turns:
            # A twist: B moves at v + r1 (omega x w), constant along the segment.
            a, sp = point_velocity(
                (axes[sl] * speeds[sl, None])[:, None, :], turn[sl, None, :], r1[None, :]
            )
        else:
            a, sp = axes[sl, None, :], speeds[sl, None]
        hi, lo = segment_cos_range(X0, disp[sl, None, :], a)
        s = sp * np.maximum(hi, -lo)
        worst = np.maximum(worst, s.max(axis=0))
    return worst


def _twist_worst(
    c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array
) -> tuple[Array, list[Any]]:
    """Largest |leg speed| (N,) under the constraint's rotating twists, and where (one point).

    At a fixed design and orientation the velocity of B, ``v + r1 (omega x
    w)``, does not depend on the position: on a segment (or a box) the
    worst case is the closed form of a translation at that velocity, exact.
    """
    worst = np.zeros(R1.shape)
    where: list[Any] = [None] * R1.size
    rotating = [j for j, t in enumerate(c.twists) if np.any(t[3:])]
    if not rotating:
        return worst, where
    lps = leg_poses(problem, leg)
    # Straight segments together in one closed form; any other piece by its own.
    segs = [lp for lp in lps if isinstance(lp.piece, SegmentPiece)]
    boxes = [lp for lp in lps if not isinstance(lp.piece, SegmentPiece)]
    u = lps[0].u
    if segs:
        starts = np.array([lp.piece.start for lp in segs])
        disp = np.array([lp.piece.displacement for lp in segs])
        w = np.array([lp.w for lp in segs])
    step = max(1, _CHUNK // max(1, R1.size))
    for j in rotating:
        v, omega = c.twists[j, :3], np.radians(c.twists[j, 3:])
        if segs:
            turn = np.cross(omega, w)
            for i in range(0, len(segs), step):
                sl = slice(i, i + step)
                X0 = starts[sl, None, :] - (
                    R1[None, :, None] * u - r1[None, :, None] * w[sl, None, :]
                )
                a, sp = point_velocity(v, turn[sl, None, :], r1[None, :])
                gmax, lmax, gmin, lmin = segment_cos_extremes(X0, disp[sl, None, :], a)
                s = sp * np.maximum(gmax, -gmin)
                k = np.argmax(s, axis=0)
                best = s[k, np.arange(R1.size)]
                if R1.size == 1 and best[0] > worst[0]:
                    at = lmax[k[0], 0] if gmax[k[0], 0] >= -gmin[k[0], 0] else lmin[k[0], 0]
                    where = [(segs[i + int(k[0])].piece, float(at), ("twist", j))]
                worst = np.maximum(worst, best)
        for lp in boxes:
            a, sp = point_velocity(v, np.cross(omega, lp.w)[None, :], r1)
            for n in range(R1.size):
                gmax, wmax, gmin, wmin = cos_extremes(lp, a[n], R1[n : n + 1], r1[n : n + 1])
                sn = float(sp[n] * max(gmax[0], -gmin[0]))
                if sn > worst[n]:
                    worst[n] = sn
                    if R1.size == 1:
                        at = wmax if gmax[0] >= -gmin[0] else wmin
                        where = [(lp.piece, at[0], ("twist", j))]
    return worst, where


def _translations_worst(
    c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array
) -> tuple[Array, list[Any]]:
    """:func:`_worst` over the translations alone: (N,), and (piece, where, j) at one point.

    The first (translation, piece) pair, in that order, of the largest speed
    wins (a NaN never does).  When every piece is a segment, every pair is one
    call of the closed form (``check`` on the demo makes 36 calls otherwise,
    each mostly NumPy's per-call overhead, which is most of its start-up:
    bench/bench_startup.py).
    """
    best: Array = np.full(R1.shape, -np.inf)
    where: list[Any] = [None] * R1.size
    V = c.translations
    poses = leg_poses(problem, leg)
    if not len(V) or not poses:
        return best, where
    speeds, axes = row_norms(V), unit_rows(V)[0]
    if all(isinstance(lp.piece, SegmentPiece) for lp in poses):
        X0 = np.stack([lp.piece.start - lp.origin(R1, r1) for lp in poses])  # (S, N, 3)
        d = np.stack([lp.piece.displacement for lp in poses])[:, None, :]  # (S, 1, 3)
        gmax, lmax, gmin, lmin = segment_cos_extremes(
            X0[None], d[None], axes[:, None, None, :]
        )  # each (J, S, N)
        s = speeds[:, None, None] * np.maximum(gmax, -gmin)
        flat = np.where(np.isnan(s), -np.inf, s).reshape(-1, R1.size)
        k = np.argmax(flat, axis=0)  # the first of equal speeds, as the loop below
        best = np.maximum(best, flat[k, np.arange(R1.size)])
        if R1.size == 1 and best[0] > -np.inf:
            j, i = divmod(int(k[0]), len(poses))
            at = lmax[j, i, 0] if gmax[j, i, 0] >= -gmin[j, i, 0] else lmin[j, i, 0]
            where = [(poses[i].piece, at, j)]
        return best, where
    for j in range(len(V)):
        for lp in poses:
            gmax, wmax, gmin, wmin = cos_extremes(lp, axes[j], R1, r1)
            s = speeds[j] * np.maximum(gmax, -gmin)
            upd = s > best
            best = np.where(upd, s, best)
            if R1.size == 1 and upd[0]:
                w = wmax if gmax[0] >= -gmin[0] else wmin
                where = [(lp.piece, w[0], j)]
    return best, where


def _translations_worst_legs(
    c: LegVelocity, problem: Problem, R1: Sequence[Array], r1: Sequence[Array]
) -> list[tuple[Array, list[Any]]] | None:
    """:func:`_translations_worst` of every leg, each at its one design point (``check``),
    in one call of the closed form; ``None`` unless every leg sees the same number of
    pieces, all segments (then each leg on its own)."""
    V = c.translations
    poses = [leg_poses(problem, leg) for leg in range(problem.robot.legs)]
    count = len(poses[0]) if poses else 0
    if (
        not len(V)
        or not count
        or any(len(p) != count for p in poses)
        or any(not isinstance(lp.piece, SegmentPiece) for p in poses for lp in p)
        or any(np.size(x) != 1 for x in (*R1, *r1))
    ):
        return None
    speeds, axes = row_norms(V), unit_rows(V)[0]
    starts = zip(poses, R1, r1, strict=True)
    X0 = np.stack([np.stack([lp.piece.start - lp.origin(R, r) for lp in p]) for p, R, r in starts])
    # X0: (L, S, 1, 3)
    d = np.stack([np.stack([lp.piece.displacement for lp in p]) for p in poses])[:, :, None, :]
    gmax, lmax, gmin, lmin = segment_cos_extremes(
        X0[None], d[None], axes[:, None, None, None, :]
    )  # each (J, L, S, 1)
    s = speeds[:, None, None, None] * np.maximum(gmax, -gmin)
    out: list[tuple[Array, list[Any]]] = []
    for leg in range(len(poses)):
        flat = np.where(np.isnan(s[:, leg]), -np.inf, s[:, leg]).reshape(-1)
        k = int(np.argmax(flat))  # the first of equal speeds, as _translations_worst
        best = np.maximum(np.full(1, -np.inf), flat[k : k + 1])
        where: list[Any] = [None]
        if best[0] > -np.inf:
            j, i = divmod(k, count)
            up = gmax[j, leg, i, 0] >= -gmin[j, leg, i, 0]
            at = lmax[j, leg, i, 0] if up else lmin[j, leg, i, 0]
            where = [(poses[leg][i].piece, at, j)]
        out.append((best, where))
    return out


def _worst(
    c: LegVelocity,
    problem: Problem,
    leg: int,
    R1: Array,
    r1: Array,
    translations: tuple[Array, list[Any]] | None = None,
) -> tuple[Array, list[Any]]:
    """Largest |leg speed| (N,) and, per point, (piece, where, velocity index).

    ``translations``: :func:`_translations_worst`'s answer, when computed already."""
    best, where = translations or _translations_worst(c, problem, leg, R1, r1)
    tw, tw_where = _twist_worst(c, problem, leg, R1, r1)
    if R1.size == 1 and tw_where[0] is not None and tw[0] > best[0]:
        best, where = tw, tw_where
    else:
        best = np.maximum(best, tw)
    lps, axes, speeds, starts, disp, w, turn = _path(c, problem, leg, every=R1.size == 1)
    if lps and R1.size == 1:
        X0 = starts - (R1[0] * lps[0].u - r1[0] * w)
        a, sp = point_velocity(axes * speeds[:, None], turn, r1[0])
        gmax, lmax, gmin, lmin = segment_cos_extremes(X0, disp, a)
        s = sp * np.maximum(gmax, -gmin)
        i = int(np.argmax(s))
        if s[i] > best[0]:
            best = np.array([s[i]])
            where = [(lps[i].piece, lmax[i] if gmax[i] >= -gmin[i] else lmin[i], "path")]
    elif lps:
        best = np.maximum(best, _path_worst(c, problem, leg, R1, r1))
    if R1.size == 1 and where[0] is None:
        # Only path speeds, all zero: no leg moves.
        best = np.zeros(1)
        where = [(leg_poses(problem, leg)[0].piece, 0.0, "path")]
    return best, where


_TWIST = {"v", "omega_deg_s"}


def _twist(t: Any, where: str) -> list[float]:
    if not isinstance(t, dict):
        raise ProblemError(where, "expected a table {v = [...], omega_deg_s = [...]}")
    tables.keys(t, _TWIST, where)
    v = tables.numbers(t.get("v", [0.0, 0.0, 0.0]), f"{where}.v", length=3)
    omega = tables.numbers(t.get("omega_deg_s", [0.0, 0.0, 0.0]), f"{where}.omega_deg_s", length=3)
    if not any(v) and not any(omega):
        raise ProblemError(where, "zero twist")
    return v + omega


def _rays_hit(
    origin: Array, a: Array, lo: Array, hi: Array
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """``kinematics.rays_meet_box`` with one direction per origin (both ``(N, 3)``)."""
    tlo = np.full(origin.shape[:-1], -np.inf)
    thi = np.full(origin.shape[:-1], np.inf)
    ok = np.ones(origin.shape[:-1], bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(3):
            aj = a[..., j]
            zero = aj == 0
            inside = (origin[..., j] >= lo[j]) & (origin[..., j] <= hi[j])
            ok &= ~zero | inside
            t1 = np.where(zero, -np.inf, (lo[j] - origin[..., j]) / np.where(zero, 1, aj))
            t2 = np.where(zero, np.inf, (hi[j] - origin[..., j]) / np.where(zero, 1, aj))
            tlo = np.maximum(tlo, np.minimum(t1, t2))
            thi = np.minimum(thi, np.maximum(t1, t2))
    ok &= tlo <= thi
    return ok & (thi >= 0), ok & (tlo <= 0)


def _slack(c: LegVelocity, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
    """Largest |leg speed| minus the bound: translations, path velocities and twists.

    A twist ``(v, omega)`` on a piece of fixed orientation moves B at the
    constant ``V' = v + r1 omega x w`` (``w = Rot v_i``): the worst speed
    there is ``|V'|`` times the worst cosine between the leg and ``V'``, the
    closed forms of a translation with one direction per design.
    """

    worst = _path_worst(c, problem, leg, R1, r1)
    V = c.translations
    if len(V):
        speed = np.linalg.norm(V, axis=1)
        gmax, gmin = workspace_cos_range(
            problem, leg, lambda _: V / speed[:, None], R1, r1, key=("slack", c)
        )
        worst = np.maximum(worst, np.max(speed[:, None] * np.maximum(gmax, -gmin), axis=0))
    if not len(c.rotating_twists):
        return worst - c.bound(leg)
    poses = leg_poses(problem, leg)
    seg = segment_arrays(problem, leg)
    u = problem.robot.base_dirs[leg]
    for tw in c.rotating_twists:
        v, om = tw[:3], np.radians(tw[3:])
        # The segments, in chunks of pieces x designs: a box's arithmetic, one axis more.
        for k in seg.chunks(len(R1)):
            wk = seg.w[k]
            Vp = v + r1[None, :, None] * np.cross(om, wk)[:, None, :]
            sp = np.linalg.norm(Vp, axis=2)
            with np.errstate(invalid="ignore", divide="ignore"):
                a = np.where(sp[..., None] > 0, Vp / np.where(sp > 0, sp, 1.0)[..., None], 0.0)
            Ap = R1[None, :, None] * u - r1[None, :, None] * wk[:, None, :]
            gmax, _, gmin, _ = segment_cos_extremes(
                seg.start[k, None, :] - Ap,
                np.broadcast_to(seg.displacement[k, None, :], Ap.shape),
                a,
            )
            worst = np.maximum(worst, np.max(sp * np.maximum(gmax, -gmin), axis=0))
        for lp in poses:
            if isinstance(lp.piece, SegmentPiece):
                continue
            Vp = v[None, :] + r1[:, None] * np.cross(om, lp.w)[None, :]
            sp = np.linalg.norm(Vp, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                a = np.where(sp[:, None] > 0, Vp / np.where(sp > 0, sp, 1.0)[:, None], 0.0)
            Ap = lp.origin(R1, r1)
            # A box: its edges, and where the rays from A' along +-a meet it.
            lo, hi = lp.piece.start, lp.piece.end
            edges, along = lp.piece.edge_arrays()
            X0 = edges[:, None, :] - Ap[None]
            gx, _, gn, _ = segment_cos_extremes(
                X0, np.broadcast_to(along[:, None, :], X0.shape), a[None]
            )
            gmax, gmin = gx.max(axis=0), gn.min(axis=0)
            fwd, back = _rays_hit(Ap, a, lo, hi)
            gmax = np.where(fwd, 1.0, gmax)
            gmin = np.where(back, -1.0, gmin)
            worst = np.maximum(worst, sp * np.maximum(gmax, -gmin))
    out: Array = worst - c.bound(leg)
    return out


@register
@dataclass(frozen=True, eq=False)
class LegVelocity(Constraint):
    """``|rho_dot_i| <= max_i`` for every pose and every platform velocity.

    For a sliding robot the bound is on the rail speed ``|s_dot_i|``.

    Attributes
    ----------
    max : (n_legs,) or (1,) array
        The top leg speed, one number for all legs or one per leg (> 0); a
        plain number is accepted and stored as a one-element array.
    velocities : (k, 3) array
        Platform translation velocities ``V`` (non-zero); may be empty when
        ``twists`` are given.
    twists : (t, 6) array
        Platform twists ``(v, omega)``, omega in degrees per second; the leg
        speed is ``n . (v + omega x CB)`` with omega in rad/s.
    along_path : bool
        Also check, on every segment with a ``speed``, its path velocity
        ``speed * (to - from) / |to - from|`` (on that segment only);
        ``velocities`` and ``twists`` may then be empty.
    """

    kind = "leg_velocity"
    contour: ClassVar[bool] = True
    keys = frozenset({"kind", "max", "velocities", "twists", "along_path"})
    robots = frozenset({RobotKind.GOUGH, RobotKind.SLIDING})
    #: ``check`` takes a rail speed too (:mod:`.rail_speed`), and so does ``region``: the
    #: certified contours' subdivision with the rail speed's slack and interval model.
    check_robots: ClassVar[frozenset[RobotKind]] = frozenset({RobotKind.GOUGH, RobotKind.SLIDING})
    contour_robots: ClassVar[frozenset[RobotKind]] = frozenset({RobotKind.GOUGH, RobotKind.SLIDING})

    max: Vec
    velocities: Vec = field(default_factory=lambda: np.zeros((0, 3)))
    twists: Vec = field(default_factory=lambda: np.zeros((0, 6)))
    along_path: bool = False

    def __post_init__(self) -> None:
        m = positive_reals(self.max, "max", "speed bound must be > 0")
        m.setflags(write=False)
        object.__setattr__(self, "max", m)
        v = (
            reals(self.velocities, "velocities").reshape(-1, 3)
            if np.size(self.velocities)
            else np.zeros((0, 3))
        )
        for j, vel in enumerate(v, start=1):
            vector(vel, f"velocities[{j}]", nonzero=True)
        v.setflags(write=False)
        object.__setattr__(self, "velocities", v)
        t = (
            reals(self.twists, "twists").reshape(-1, 6)
            if np.size(self.twists)
            else np.zeros((0, 6))
        )
        for j, tw in enumerate(t, start=1):
            vector(tw[:3], f"twists[{j}].v")
            vector(tw[3:], f"twists[{j}].omega_deg_s")
            if not np.any(tw):
                raise ProblemError(f"twists[{j}]", "zero twist")
        t.setflags(write=False)
        object.__setattr__(self, "twists", t)
        if not isinstance(self.along_path, bool):
            raise ProblemError("along_path", "expected true or false")
        if len(v) == 0 and len(t) == 0 and not self.along_path:
            raise ProblemError("velocities", "give at least one velocity or twist")

    def bound(self, leg: int) -> float:
        """The speed bound of leg ``leg`` (counted from 0)."""
        return float(self.max[leg] if self.max.size > 1 else self.max[0])

    @property
    def translations(self) -> Vec:
        """Every pure translation: the velocities and the twists without omega."""
        pure = self.twists[~np.any(self.twists[:, 3:], axis=1), :3]
        return np.concatenate([self.velocities, pure]) if len(pure) else self.velocities

    @property
    def rotating_twists(self) -> Vec:
        """The twists with a non-zero angular velocity, (t, 6), omega in deg/s."""
        return self.twists[np.any(self.twists[:, 3:], axis=1)]

    # --- the file ---

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        bounds = tables.per_leg_numbers(tables.required(table, "max", where), f"{where}.max", legs)
        along = table.get("along_path", False)
        if not isinstance(along, bool):
            raise ProblemError(f"{where}.along_path", "expected true or false")
        if "velocities" not in table and "twists" not in table and not along:
            raise ProblemError(f"{where}.velocities", "missing required key")
        rows = tables.list_of(table.get("velocities", []), f"{where}.velocities")
        if "velocities" in table and not rows:
            raise ProblemError(f"{where}.velocities", "expected at least one velocity")
        vels = [
            tables.numbers(r, f"{where}.velocities[{i}]", length=3)
            for i, r in enumerate(rows, start=1)
        ]
        twists = [
            _twist(tw, f"{where}.twists[{i}]")
            for i, tw in enumerate(
                tables.list_of(table.get("twists", []), f"{where}.twists"), start=1
            )
        ]
        if "twists" in table and not twists:
            raise ProblemError(f"{where}.twists", "expected at least one twist")
        return tables.build(
            lambda: cls(
                tables.floats(bounds),
                tables.floats(vels) if vels else np.zeros((0, 3)),
                tables.floats(twists) if twists else np.zeros((0, 6)),
                along_path=along,
            ),
            where,
        )

    def check_problem(self, problem: Problem, where: str) -> None:
        super().check_problem(problem, where)
        if self.along_path and not any(s.speed is not None for s in problem.segments):
            raise ProblemError(
                f"{where}.along_path",
                "no segment has a speed (a trajectory's move that turns has one only with "
                "a duration: a t column, or a speed and a length)",
            )
        if self.max.size not in (1, problem.robot.legs):
            raise ProblemError(
                f"{where}.max",
                f"{self.max.size} bounds for {problem.robot.legs} legs; give one or one per leg",
            )

    # --- the exact engine ---

    def rotation_rate(self, problem: Problem) -> tuple[str, str] | None:
        if len(self.rotating_twists):
            return "twists", "a twist turns the platform"
        return self.path_turn(problem)

    def path_turn(self, problem: Problem) -> tuple[str, str] | None:
        if self.along_path:
            for k, seg in enumerate(problem.segments, start=1):
                if seg.omega_deg_s is not None:
                    name = f"segment[{k}]" if seg.name is None else f"{seg.name} (segment[{k}])"
                    return "along_path", f"the path turns at {name}"
        return None

    def fast_tests(self, leg: int, pieces: Pieces) -> list[FastTest]:
        """One speed test per velocity and twist, then the path's own (per piece)."""
        bound = self.bound(leg)
        out: list[FastTest] = [LinearSpeed(vel, bound) for vel in self.translations]
        out += [LinearSpeed(tw[:3], bound, np.radians(tw[3:])) for tw in self.rotating_twists]
        if self.along_path and (pieces.velocity is not None or pieces.omega is not None):
            V = np.zeros((pieces.count, 3)) if pieces.velocity is None else pieces.velocity
            omega = None if pieces.omega is None else np.radians(pieces.omega)
            out.append(LinearSpeed(V, bound, omega))
        return out

    def exact_limit(self, drawing: bool = True) -> tuple[str, str] | None:
        # check's worst case is exact for twists too (B moves at a constant velocity
        # along a segment at a fixed design); the region's boundary is no conic.
        if drawing and len(self.rotating_twists):
            return "twists", "rotating twists have no exact region"
        return None

    def carriers(self, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
        items, slot = _items(self, problem, legs)
        out: list[list[Carrier]] = [[] for _ in legs]
        for k, curves in zip(slot, cos_carriers(items), strict=True):
            out[k] += curves
        return out

    def pinches(self, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
        items, slot = _items(self, problem, legs)
        return by_group(cos_pinches(items), slot, len(legs))

    def path(self, problem: Problem, leg: int) -> _Path:
        """The leg on every segment whose path velocity can bind (the engines' pair forms)."""
        return _path(self, problem, leg)

    def slack(self, problem: Problem, leg: int, R1: Array, r1: Array) -> Array:
        """Largest |leg speed| minus the bound at designs (N,): see :func:`_slack`.

        On a sliding robot the largest rail speed (:func:`.rail_speed.rail_speed_values`)
        minus the bound, ``+inf`` where a pose is out of reach (a violation).
        """
        if problem.robot.kind is RobotKind.SLIDING:
            from .rail_speed import rail_speed_values

            R1, r1 = as_points(R1, r1)
            speeds = rail_speed_values(self, problem, leg, R1, r1)
            out: Array = np.where(np.isnan(speeds), np.inf, speeds) - self.bound(leg)
            return out
        return _slack(self, problem, leg, R1, r1)

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        R1, r1 = as_points(R1, r1)
        if problem.robot.kind is RobotKind.SLIDING:  # the rail speed, design by design
            from .rail_speed import rail_speed_values

            speeds = rail_speed_values(self, problem, leg, R1, r1)
            ok: NDArray[np.bool_] = speeds <= self.bound(leg)  # NaN (out of reach): False
            return ok
        if len(self.rotating_twists):
            # The closed forms of a translation with one direction per design.
            return np.asarray(_slack(self, problem, leg, R1, r1) <= 0, dtype=bool)
        V = self.translations
        speed = row_norms(V)
        fast = speed > self.bound(leg)  # the others never bind: |leg speed| <= |V|
        worst = np.maximum(
            _path_worst(self, problem, leg, R1, r1), _twist_worst(self, problem, leg, R1, r1)[0]
        )
        if fast.any():
            axes, speed = unit_rows(V[fast])[0], speed[fast]
            gmax, gmin = workspace_cos_range(problem, leg, lambda _: axes, R1, r1, key=self)
            worst = np.maximum(worst, np.max(speed[:, None] * np.maximum(gmax, -gmin), axis=0))
        return np.asarray(worst <= self.bound(leg), dtype=bool)

    def report(self, problem: Problem, R1: Array, r1: Array) -> LegVelocityCheck:
        if problem.robot.kind is RobotKind.SLIDING:
            from .rail_speed import rail_speed_report

            out: LegVelocityCheck = rail_speed_report(self, problem, R1, r1)  # type: ignore[assignment]
            return out
        points = [as_points(R1[leg], r1[leg]) for leg in range(problem.robot.legs)]
        legs = _translations_worst_legs(self, problem, *zip(*points, strict=True))
        rows = [
            _worst(self, problem, leg, *points[leg], None if legs is None else legs[leg])
            for leg in range(problem.robot.legs)
        ]
        speeds = [float(speed[0]) for speed, _ in rows]
        ratios = [s / self.bound(leg) for leg, s in enumerate(speeds)]
        leg = int(np.argmax(ratios))
        piece, where, j = rows[leg][1][0]
        record: LegVelocityCheck = {
            "kind": self.kind,
            "ok": ratios[leg] <= 1.0,
            "max_speed": max(speeds),
            "max_ratio": ratios[leg],
            "leg": leg + 1,
            "pose": piece.describe(where),
            "velocity": j + 1 if isinstance(j, int) else j if isinstance(j, str) else "twist",
            "max": self.bounds_record()["max"],
        }
        if isinstance(j, tuple):
            record["twist"] = j[1] + 1  # counted from 1 among the constraint's twists
        return record

    # --- the certified engine ---

    def certified_rows(self, rows: Rows) -> None:
        _speed_rows(rows, self)

    def verify_floor(self, name: str, problem: Problem, r1: Array, size: float) -> float:
        motion = [float(np.linalg.norm(V)) for V in self.velocities]
        motion += [
            float(np.linalg.norm(t[:3]) + np.linalg.norm(np.radians(t[3:])) * np.max(np.abs(r1)))
            for t in self.twists
        ]
        if self.along_path:
            reach = float(np.max(np.abs(r1)))
            motion += [
                float(p.speed or 0.0)
                + (0.0 if p.path_omega is None else float(np.linalg.norm(p.path_omega)) * reach)
                for p in problem.segments
            ]
        m = max(motion, default=0.0)
        return 1e-3 * (m / float(np.min(self.max)) if name == "max_ratio" else m)

    def limits(self, reported: Collection[str]) -> list[Limit]:
        if "max_ratio" in reported:
            return [Limit("max_ratio", Side.MAX, 1.0)]
        return [Limit("max_speed", Side.MAX, float(self.max[0]))]

    def derived(self, reported: Collection[str]) -> dict[str, tuple[str, float]]:
        # One bound for every leg: the ratio is the speed divided by it.
        if "max_ratio" in reported:
            return {}
        return {"max_ratio": ("max_speed", float(self.max[0]))}

    def bound_rows(self, record: Mapping[str, Any]) -> list[BoundRow]:
        leg = int(record["leg"])
        velocity = record.get("velocity")
        detail = "" if velocity is None else f"velocity {velocity}"
        ratio = float(record["max_ratio"])
        return [
            BoundRow(
                "leg speed",
                record["max_speed"],
                self.bound(leg - 1),
                ratio,
                leg,
                record["pose"],
                detail,
            )
        ]

    def bounds_record(self) -> dict[str, Any]:
        maxes = np.atleast_1d(np.asarray(self.max, float))
        return {"max": maxes.tolist() if maxes.size > 1 else float(maxes[0])}

    # --- tightening ---

    tight_sides = ("max",)

    def with_bound(self, side: str, t: float) -> LegVelocity:
        return dataclasses.replace(self, max=np.array([t]))

    # --- presentation ---

    def label(self) -> str:
        m = np.atleast_1d(self.max)
        bound = f"{m[0]:g}" if np.all(m == m[0]) else "per-leg bounds"
        return f"leg velocity ≤ {bound}" + (" along the path" if self.along_path else "")

    def row(
        self,
        record: Mapping[str, Any],
        number: Callable[[float], str],
        pose: Callable[[Pose | None], str],
    ) -> tuple[str, str, str]:
        bound = self.bound(record["leg"] - 1)
        if record.get("reachable") is False:  # a sliding robot's pose out of reach
            return "rail speed: pose out of reach", str(record["leg"]), pose(record["pose"])
        worst = (
            f"speed {number(record['max_speed'])} "
            f"(ratio {number(record['max_ratio'])}, max {number(bound)})"
        )
        return worst, str(record["leg"]), pose(record["pose"])


def _speed_rows(rows: Rows, c: LegVelocity) -> None:
    """The rows of a ``leg_velocity`` constraint: velocities, twists, path velocities."""
    sliding = rows.rails is not None
    for_pave = rows.for_pave
    fam_v, fam_t = ("s_speed", "s_twist") if sliding else ("speed", "twist")
    maxes = np.atleast_1d(np.asarray(c.max, float))
    uniform = maxes.size == 1 or bool(np.all(maxes == maxes[0]))
    names = (
        [("max_speed", False)]
        if for_pave or uniform
        else [("max_speed", False), ("max_ratio", True)]
    )
    n = rows.piece_count
    path = [rows.path_twist(k, c.along_path) for k in range(n)]
    moving = np.array([v is not None for v in path], bool)
    zero = np.zeros(3)
    path_V = np.array([zero if v is None else v[0] for v in path]).reshape(n, 3)
    path_W = np.array([zero if v is None else v[1] for v in path]).reshape(n, 3)
    turning = np.any(path_W != 0, axis=1)
    V, tw = c.velocities, c.twists
    signs = np.array([1.0, -1.0])
    for name, ratio in names:
        q = rows.quantity(name, "max")
        before = len(rows)
        for leg in rows.legs:
            b = c.bound(leg)
            rail = rows.rails[leg] if rows.rails is not None else None
            thr = (b, b) if for_pave else (np.inf, np.inf)
            div = b if ratio else 1.0
            capped = 1.0 if ratio else b  # |f| <= b exactly, so |f / div| <= b / div: 1 or b
            trivial_v = np.array([rows.never_exceeds(v, b, rail) for v in V], bool).reshape(len(V))
            kept_v = np.flatnonzero(~trivial_v) if for_pave else np.arange(len(V))
            trivial_p = np.zeros(n, bool)
            for pi in np.flatnonzero(moving & ~turning):  # a twist: B's speed depends on r1
                trivial_p[pi] = rows.never_exceeds(path_V[pi], b, rail)
            kept_p = np.flatnonzero(moving & ~trivial_p) if for_pave else np.flatnonzero(moving)
            # One block per kind of motion, (piece, k, sign) each; then sorted piece by piece.
            blocks = []
            for cls, ks, pcs_of in (
                (0, kept_v, None),
                (1, np.arange(len(tw)), None),
                (2, np.zeros(1, np.int64), kept_p),
            ):
                p_idx = np.arange(n) if pcs_of is None else pcs_of
                P, K, S = np.meshgrid(p_idx, ks, np.arange(2), indexing="ij")
                blocks.append((cls, P.ravel(), K.ravel(), S.ravel()))
            piece = np.concatenate([b_[1] for b_ in blocks])
            k = np.concatenate([b_[2] for b_ in blocks])
            s = np.concatenate([b_[3] for b_ in blocks])
            kind = np.concatenate([np.full(len(b_[1]), b_[0]) for b_ in blocks])
            order = np.lexsort((s, k, kind, piece))
            piece, k, s, kind = piece[order], k[order], s[order], kind[order]
            vel, twi, pth = kind == 0, kind == 1, kind == 2
            Vrow = np.zeros((len(piece), 3))
            Vrow[vel] = V[k[vel]]
            Vrow[twi] = tw[k[twi], :3]
            Vrow[pth] = path_V[piece[pth]]
            omega = np.zeros((len(piece), 3))
            omega[twi] = tw[k[twi], 3:]
            omega[pth] = path_W[piece[pth]]
            turns = twi | (pth & turning[piece])
            motion = np.where(vel, k, np.where(twi, -1 - k, rows.PATH))
            trivial = np.zeros(len(piece), bool)
            trivial[vel] = trivial_v[k[vel]]
            trivial[pth] = trivial_p[piece[pth]]
            rows.add(
                len(piece),
                quantity=q,
                family=np.where(turns, rows.family(fam_t), rows.family(fam_v)),
                leg=leg,
                piece=piece,
                sign=signs[s],
                thr_lo=thr[0],
                thr_hi=thr[1],
                motion=motion,
                V=Vrow,
                omega_deg=omega,
                divisor=div,
                cap=np.where(trivial, capped, np.inf),
            )
        if not for_pave and len(rows) == before:
            # along_path alone, and no segment moves (speed 0, or no length):
            # every leg is at rest, its speed 0, at a segment with a speed.
            at = rows.resting_piece()
            for leg in rows.legs:
                rows.add(
                    1,
                    quantity=q,
                    family=fam_v,
                    leg=leg,
                    piece=at,
                    motion=rows.PATH,
                    divisor=c.bound(leg) if ratio else 1.0,
                )
