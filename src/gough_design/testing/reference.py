"""An independent, brute-force evaluator of the problem-file contract.

Everything here is written from the problem-file contract's formulas alone
(``docs/format.md``, "Geometry and conventions"), never from the engine:

* ``OA_i = R1 u_i``, ``OB_i = OC + Rot (r1 v_i)``, ``AB_i = OB_i - OA_i``;
* ``rho_dot_i = AB_i . V / |AB_i|`` for a platform translation velocity ``V``;
* ``Rot = Rotation.from_euler(euler_seq, euler_deg, degrees=True)``;
* the joint angle is the angle between ``AB_i`` and the axis (the platform
  axis turned by ``Rot``).

Only the validated input values of a :class:`gough_design.Problem` are read
(directions, segment ends, box corners, Euler angles, bounds); the rotation is
rebuilt here from the Euler angles.  No closed form of the engine is used:

* on a segment every function of the pose is sampled at ``SEGMENT_SAMPLES``
  values of lambda and the best sample is refined by a golden-section search
  on its two neighbouring sample intervals;
* on a box the function is sampled on the corners, densely on the 12 edges
  and the 6 faces and coarsely in the volume; the best samples are refined by
  bounded SLSQP over the box (which slides along faces and edges when the
  bounds are active).  In particular the fact that ``|rho_dot|`` reaches
  ``|V|`` when the line through A along V meets the translated box is *not*
  used: it has to come out of the sampling.

Worst values are accurate to about 1e-12 relative for the smooth functions of
the contract (the refinement converges quadratically in the value).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]

SEGMENT_SAMPLES = 2001
EDGE_SAMPLES = 201
FACE_SAMPLES = 41
VOLUME_SAMPLES = 9
GOLDEN_STEPS = 80
BOX_STARTS = 3

_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


# --- geometry of the contract ----------------------------------------------------------


def rotation(euler_deg: Sequence[float], euler_seq: str = "xyz") -> Array:
    """The contract's ``Rot``."""
    return np.asarray(
        Rotation.from_euler(euler_seq, np.asarray(euler_deg, float), degrees=True).as_matrix()
    )


@dataclass(frozen=True)
class Piece:
    """One segment or box of the workspace, rebuilt from the problem's input values."""

    kind: str  # "segment" or "box"
    number: int  # from 1 within its kind
    rot: Array
    lo: Array  # segment: OC at lambda = 0; box: min corner
    hi: Array  # segment: OC at lambda = 1; box: max corner


def pieces(problem: Any) -> list[Piece]:
    out = [
        Piece(
            "segment",
            k,
            rotation(s.euler_deg, s.euler_seq),
            np.asarray(s.start, float),
            np.asarray(s.end, float),
        )
        for k, s in enumerate(problem.segments, start=1)
    ]
    out += [
        Piece(
            "box",
            k,
            rotation(b.euler_deg, b.euler_seq),
            np.asarray(b.lo, float),
            np.asarray(b.hi, float),
        )
        for k, b in enumerate(problem.boxes, start=1)
    ]
    return out


def unit(v: Sequence[float] | Array) -> Array:
    w = np.asarray(v, float)
    return np.asarray(w / np.linalg.norm(w))


def joint_dirs(problem: Any, leg: int) -> tuple[Array, Array]:
    """``u_i`` and ``v_i`` (normalised here again, from the robot's input directions)."""
    return unit(problem.robot.base_dirs[leg]), unit(problem.robot.platform_dirs[leg])


def leg_vector(problem: Any, leg: int, R1: Any, r1: Any, piece: Piece, OC: Any) -> Array:
    """``AB = OC + Rot (r1 v) - R1 u``, broadcast over designs and positions of C."""
    u, v = joint_dirs(problem, leg)
    R1 = np.asarray(R1, float)[..., None]
    r1 = np.asarray(r1, float)[..., None]
    OA = R1 * u
    OB = np.asarray(OC, float) + r1 * (piece.rot @ v)
    return np.asarray(OB - OA)


def piece_point(piece: Piece, where: Any) -> Array:
    """``OC`` at a segment's lambda, or a box's point itself."""
    if piece.kind == "segment":
        lam = np.asarray(where, float)
        return np.asarray(piece.lo + lam[..., None] * (piece.hi - piece.lo))
    return np.asarray(where, float)


# --- functions of the leg vector -------------------------------------------------------
#
# An objective is ``f(X) -> values`` with a gradient ``df(X) -> (..., 3)``, X a leg
# vector.  A zero leg vector has no direction: its cosine is taken as -inf (never a
# maximum), which only matters for designs where a joint meets the other.


def _norm(X: Array) -> Array:
    return np.asarray(np.sqrt(np.einsum("...i,...i->...", X, X)))


def cosine(a: Array) -> tuple[Callable[[Array], Array], Callable[[Array], Array]]:
    """``X . a / |X|`` and its gradient."""

    def f(X: Array) -> Array:
        n = _norm(X)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(n > 0, (X @ a) / n, -np.inf)

    def df(X: Array) -> Array:
        n = _norm(X)[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.nan_to_num(a / n - (X @ a)[..., None] * X / n**3)

    return f, df


def length(sign: float) -> tuple[Callable[[Array], Array], Callable[[Array], Array]]:
    """``sign * |X|`` and its gradient."""

    def f(X: Array) -> Array:
        return sign * _norm(X)

    def df(X: Array) -> Array:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.nan_to_num(sign * X / _norm(X)[..., None])

    return f, df


# --- maximisation over a piece ---------------------------------------------------------


def _golden(f: Callable[[Array], Array], a: Array, b: Array) -> tuple[Array, Array]:
    """Vectorised golden-section search for a maximum of ``f`` on each [a, b]."""
    c = b - _INVPHI * (b - a)
    e = a + _INVPHI * (b - a)
    fc, fe = f(c), f(e)
    for _ in range(GOLDEN_STEPS):
        left = fc >= fe  # the maximum is in [a, e]
        a, b = np.where(left, a, c), np.where(left, e, b)
        c, e = np.where(left, b - _INVPHI * (b - a), e), np.where(left, c, a + _INVPHI * (b - a))
        new = f(np.where(left, c, e))
        fc, fe = np.where(left, new, fe), np.where(left, fc, new)
    t = 0.5 * (a + b)
    return f(t), t


def refined_min(
    g: Callable[[float], float], a: float = 0.0, b: float = 1.0, n: int = 41
) -> tuple[list[float], float]:
    """``g`` at ``n`` equally spaced points of ``[a, b]``, and its least value: the best
    sample's, or SciPy's bounded minimiser between that sample's neighbours if lower.

    A scalar function of the pose parameter (a distance, a condition number
    negated) sampled, then refined: the tests' truth for a worst case along a
    segment.
    """
    from scipy.optimize import minimize_scalar

    inner = np.linspace(a, b, n)
    vals = [float(g(x)) for x in inner]
    m = int(np.argmin(vals))
    r = minimize_scalar(
        g,
        bounds=(inner[max(m - 1, 0)], inner[min(m + 1, n - 1)]),
        method="bounded",
        options={"xatol": 1e-12},
    )
    return vals, min(min(vals), float(r.fun))


def segment_extremes(
    f: Callable[[Array], Array], X0: Array, d: Array
) -> tuple[Array, Array, Array, Array]:
    """Max and min of ``f(X0 + lambda d)`` over lambda in [0, 1], for X0 of shape (N, 3).

    Dense sampling, then a golden-section search on the two sample intervals
    around the best sample.  Returns ``max, argmax, min, argmin`` (lambdas).
    """
    X0 = np.atleast_2d(np.asarray(X0, float))
    d = np.asarray(d, float)
    lam = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
    n = X0.shape[0]
    hi, whi, lo, wlo = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    chunk = max(1, 1_000_000 // SEGMENT_SAMPLES)
    for s in range(0, n, chunk):
        vals = f(X0[s : s + chunk, None, :] + lam[None, :, None] * d)
        rows = np.arange(vals.shape[0])
        k = np.argmax(vals, axis=1)
        hi[s : s + chunk], whi[s : s + chunk] = vals[rows, k], lam[k]
        vals = np.where(np.isfinite(vals), vals, np.inf)  # a zero leg vector is no minimum
        k = np.argmin(vals, axis=1)
        lo[s : s + chunk], wlo[s : s + chunk] = vals[rows, k], lam[k]
    step = lam[1] - lam[0]
    out = []
    for best, where, sign in ((hi, whi, 1.0), (lo, wlo, -1.0)):

        def signed(t: Array, sign: float = sign) -> Array:
            return sign * f(X0 + t[:, None] * d)

        val, t = _golden(
            signed,
            np.clip(where - step, 0.0, 1.0),
            np.clip(where + step, 0.0, 1.0),
        )
        better = val > sign * best
        out += [np.where(better, sign * val, best), np.where(better, t, where)]
    return out[0], out[1], out[2], out[3]


_BOX_SAMPLE_CACHE: dict[bytes, tuple[Array, NDArray[np.intp]]] = {}
#: Boxes whose samples are kept (about 0.3 MB each; the oldest goes first).
_BOX_SAMPLE_KEEP = 64


def box_samples(lo: Array, hi: Array) -> tuple[Array, NDArray[np.intp]]:
    """Sample points of a box and where each group starts.

    Groups: the 12 edges (dense, corners included), the 6 faces (dense grids)
    and the volume (coarse grid).  Returns the points (M, 3) and the start
    index of each group (19,).
    """
    key = np.concatenate([lo, hi]).tobytes()
    if key in _BOX_SAMPLE_CACHE:
        return _BOX_SAMPLE_CACHE[key]
    groups = []
    e = np.linspace(0.0, 1.0, EDGE_SAMPLES)
    fgrid = np.linspace(0.0, 1.0, FACE_SAMPLES)
    vgrid = np.linspace(0.0, 1.0, VOLUME_SAMPLES)
    for j in range(3):  # edges along axis j
        o1, o2 = (k for k in range(3) if k != j)
        for b1 in (0.0, 1.0):
            for b2 in (0.0, 1.0):
                t = np.zeros((EDGE_SAMPLES, 3))
                t[:, j], t[:, o1], t[:, o2] = e, b1, b2
                groups.append(t)
    g1, g2 = (g.ravel() for g in np.meshgrid(fgrid, fgrid, indexing="ij"))
    for j in range(3):  # faces normal to axis j
        o1, o2 = (k for k in range(3) if k != j)
        for side in (0.0, 1.0):
            t = np.zeros((FACE_SAMPLES**2, 3))
            t[:, j], t[:, o1], t[:, o2] = side, g1, g2
            groups.append(t)
    groups.append(np.stack(np.meshgrid(vgrid, vgrid, vgrid, indexing="ij"), -1).reshape(-1, 3))
    starts = np.cumsum([0] + [len(g) for g in groups[:-1]]).astype(np.intp)
    out = (lo + np.concatenate(groups) * (hi - lo), starts)
    if len(_BOX_SAMPLE_CACHE) >= _BOX_SAMPLE_KEEP:
        del _BOX_SAMPLE_CACHE[next(iter(_BOX_SAMPLE_CACHE))]
    _BOX_SAMPLE_CACHE[key] = out
    return out


def box_max(
    f: Callable[[Array], Array],
    df: Callable[[Array], Array],
    Ap: Array,
    lo: Array,
    hi: Array,
) -> tuple[float, Array]:
    """``max f(P - Ap)`` for P in the box [lo, hi] (one design, Ap of shape (3,)).

    ``P - Ap`` is the leg vector.  Dense sampling of edges, faces and volume,
    then bounded SLSQP (which slides along a face or an edge when bounds
    are active) from the best sample of each of the best few groups.
    Returns the value and the point.
    """
    P, starts = box_samples(lo, hi)
    vals = f(P - Ap)
    gbest = np.maximum.reduceat(vals, starts)
    best_val, best_p = -np.inf, P[0].copy()
    bounds = list(zip(lo, hi, strict=True))
    for g in np.argsort(-gbest)[:BOX_STARTS]:
        end = starts[g + 1] if g + 1 < len(starts) else len(P)
        p0 = P[starts[g] + int(np.argmax(vals[starts[g] : end]))]
        if vals[starts[g] : end].max() > best_val:
            best_val, best_p = float(vals[starts[g] : end].max()), p0.copy()
        res = minimize(
            lambda p: -float(f(p - Ap)),
            p0,
            jac=lambda p: -df(p - Ap),
            method="SLSQP",
            bounds=bounds,
            options={"ftol": 1e-16, "maxiter": 200},
        )
        p = np.clip(res.x, lo, hi)
        val = float(f(p - Ap))
        if val > best_val:
            best_val, best_p = val, p
    return best_val, best_p


def piece_extremes(
    objective: tuple[Callable[[Array], Array], Callable[[Array], Array]],
    problem: Any,
    leg: int,
    R1: Array,
    r1: Array,
    piece: Piece,
) -> tuple[Array, Array, Array, Array]:
    """Max and min of ``f(AB)`` over a piece for designs (N,).

    Returns ``max, where_max, min, where_min``; a *where* is ``(lambda, 0, 0)``
    on a segment and the point of C in a box, (N, 3).
    """
    f, df = objective
    R1 = np.atleast_1d(np.asarray(R1, float))
    r1 = np.atleast_1d(np.asarray(r1, float))
    if piece.kind == "segment":
        X0 = leg_vector(problem, leg, R1, r1, piece, piece.lo)
        hi, lhi, lo, llo = segment_extremes(f, X0, piece.hi - piece.lo)
        pad = np.zeros((R1.size, 2))
        return hi, np.column_stack([lhi, pad]), lo, np.column_stack([llo, pad])
    # AB = P - Ap for C = P in the box, with Ap = OA - Rot r1 v = -AB(OC = 0).
    Aps = -leg_vector(problem, leg, R1, r1, piece, np.zeros(3))
    hi, lo = np.empty(R1.size), np.empty(R1.size)
    whi, wlo = np.empty((R1.size, 3)), np.empty((R1.size, 3))

    def neg_f(X: Array) -> Array:
        return -f(X)

    def neg_df(X: Array) -> Array:
        return -df(X)

    for i, Ap in enumerate(Aps):
        hi[i], whi[i] = box_max(f, df, Ap, piece.lo, piece.hi)
        m, wlo[i] = box_max(neg_f, neg_df, Ap, piece.lo, piece.hi)
        lo[i] = -m
    return hi, whi, lo, wlo


def pose_record(piece: Piece | None, where: Array) -> dict[str, Any]:
    assert piece is not None, "no worst pose: every leg vector vanished"
    if piece.kind == "segment":
        return {"segment": piece.number, "lambda": float(where[0])}
    return {"box": piece.number, "point": [float(x) for x in where]}


def piece_of(problem: Any, record: dict[str, Any]) -> tuple[Piece, Any]:
    """The piece and the ``where`` (lambda or point) of a ``check`` pose record."""
    ps = pieces(problem)
    if "segment" in record:
        return [p for p in ps if p.kind == "segment"][record["segment"] - 1], record["lambda"]
    return [p for p in ps if p.kind == "box"][record["box"] - 1], np.asarray(record["point"])


# --- worst cases per constraint kind ---------------------------------------------------


@dataclass
class Worst:
    """A worst value per design (N,) and where it happens."""

    value: Array
    piece: list[Piece | None]
    where: Array  # (N, 3)
    velocity: Array  # (N,) index of the velocity (from 0), -1 if none

    @classmethod
    def empty(cls, n: int) -> Worst:
        return cls(np.full(n, -np.inf), [None] * n, np.zeros((n, 3)), np.full(n, -1))

    def update(self, value: Array, piece: Piece, where: Array, tag: int = -1) -> None:
        """Keep the larger of the current and the new values."""
        upd = value > self.value
        self.value = np.where(upd, value, self.value)
        self.where[upd] = where[upd]
        self.velocity = np.where(upd, tag, self.velocity)
        for i in np.flatnonzero(upd):
            self.piece[i] = piece


def translations(c: Any) -> Array:
    """The constraint's velocities, plus any twist without angular velocity."""
    vels = [np.asarray(v, float) for v in c.velocities]
    for tw in getattr(c, "twists", np.zeros((0, 6))):
        tw = np.asarray(tw, float)
        if not np.any(tw[3:]):
            vels.append(tw[:3])
    return np.asarray(vels, float).reshape(-1, 3)


def speed_bound(c: Any, leg: int) -> float:
    m = np.atleast_1d(np.asarray(c.max, float))
    return float(m[leg] if m.size > 1 else m[0])


def _designs(R1: Any, r1: Any) -> tuple[Array, Array]:
    R1, r1 = np.broadcast_arrays(np.atleast_1d(np.asarray(R1, float)), np.atleast_1d(r1))
    return R1.astype(float), r1.astype(float)


def worst_speed(c: Any, problem: Any, leg: int, R1: Any, r1: Any) -> Worst:
    """Largest ``|rho_dot| = |V| max(g, -g)`` over poses and velocities."""
    R1, r1 = _designs(R1, r1)
    out = Worst.empty(R1.size)
    for j, V in enumerate(translations(c)):
        speed = float(np.linalg.norm(V))
        for piece in pieces(problem):
            hi, whi, lo, wlo = piece_extremes(cosine(V / speed), problem, leg, R1, r1, piece)
            out.update(speed * hi, piece, whi, j)
            out.update(-speed * lo, piece, wlo, j)
    return out


def _axis(c: Any, piece: Piece) -> Array:
    axis = unit(c.axis)
    joint = getattr(c.joint, "value", c.joint)
    return axis if joint == "base" else piece.rot @ axis


def worst_angle(c: Any, problem: Any, leg: int, R1: Any, r1: Any) -> Worst:
    """Largest angle (degrees) between AB and the axis: from the smallest cosine."""
    R1, r1 = _designs(R1, r1)
    out = Worst.empty(R1.size)
    for piece in pieces(problem):
        _, _, lo, wlo = piece_extremes(cosine(_axis(c, piece)), problem, leg, R1, r1, piece)
        out.update(-lo, piece, wlo)
    out.value = np.degrees(np.arccos(np.clip(-out.value, -1.0, 1.0)))
    return out


def length_extremes(problem: Any, leg: int, R1: Any, r1: Any) -> tuple[Worst, Worst]:
    """The shortest and the longest leg over the workspace."""
    R1, r1 = _designs(R1, r1)
    short, long = Worst.empty(R1.size), Worst.empty(R1.size)
    for piece in pieces(problem):
        hi, whi, lo, wlo = piece_extremes(length(1.0), problem, leg, R1, r1, piece)
        short.update(-lo, piece, wlo)
        long.update(hi, piece, whi)
    short.value = -short.value
    return short, long


def legs_of(problem: Any, key: int | None) -> list[int]:
    return list(range(problem.robot.legs)) if key is None else [key - 1]


def plane_keys(problem: Any) -> list[int | None]:
    planes = getattr(problem.robot.planes, "value", problem.robot.planes)
    return [None] if planes == "shared" else list(range(1, problem.robot.legs + 1))


def slack(problem: Any, key: int | None, R1: Any, r1: Any) -> Array:
    """A continuous margin per design: ``<= 0`` exactly where every constraint holds.

    The largest relative violation over constraints and legs of the plane.
    """
    R1 = np.atleast_1d(np.asarray(R1, float))
    r1 = np.atleast_1d(np.asarray(r1, float))
    out = np.full(R1.shape, -np.inf)
    for leg in legs_of(problem, key):
        for c in problem.constraints:
            if c.kind == "leg_velocity":
                s = worst_speed(c, problem, leg, R1, r1).value / speed_bound(c, leg) - 1.0
            elif c.kind == "leg_length":
                s = np.full(R1.shape, -np.inf)
                short, long = length_extremes(problem, leg, R1, r1)
                if c.min is not None and c.min > 0:
                    s = np.maximum(s, (c.min - short.value) / c.min)
                if c.max is not None:
                    s = np.maximum(s, (long.value - c.max) / c.max)
            elif c.kind == "joint_angle":
                s = worst_angle(c, problem, leg, R1, r1).value / c.max_deg - 1.0
            else:  # pragma: no cover - a kind this reference does not know
                raise NotImplementedError(c.kind)
            out = np.maximum(out, s)
    return out


def feasible(problem: Any, key: int | None, R1: Any, r1: Any) -> NDArray[np.bool_]:
    return np.asarray(slack(problem, key, R1, r1) <= 0.0)


# --- the check answer ------------------------------------------------------------------


def check(problem: Any, R1: Any, r1: Any) -> dict[str, Any]:
    """The contract's ``check`` values, computed by brute force.

    ``R1``/``r1``: one value or one per leg.  Returns per constraint the values
    (``max_speed``, ``max_ratio``, ``min_length``, ``max_length``,
    ``max_angle_deg``) and, for each, the leg (from 1) and the pose record.
    """
    n = problem.robot.legs
    R1 = np.broadcast_to(np.atleast_1d(np.asarray(R1, float)), (n,))
    r1 = np.broadcast_to(np.atleast_1d(np.asarray(r1, float)), (n,))
    rows = []
    for c in problem.constraints:
        if c.kind == "leg_velocity":
            ws = [worst_speed(c, problem, leg, R1[leg], r1[leg]) for leg in range(n)]
            speeds = [float(w.value[0]) for w in ws]
            ratios = [s / speed_bound(c, leg) for leg, s in enumerate(speeds)]
            leg = int(np.argmax(ratios))
            rows.append(
                {
                    "kind": c.kind,
                    "ok": ratios[leg] <= 1.0,
                    "max_speed": max(speeds),
                    "max_ratio": ratios[leg],
                    "leg": leg + 1,
                    "pose": pose_record(ws[leg].piece[0], ws[leg].where[0]),
                    "velocity": int(ws[leg].velocity[0]) + 1,
                }
            )
        elif c.kind == "leg_length":
            both = [length_extremes(problem, leg, R1[leg], r1[leg]) for leg in range(n)]
            lo = [b[0] for b in both]
            hi = [b[1] for b in both]
            kmin = int(np.argmin([float(w.value[0]) for w in lo]))
            kmax = int(np.argmax([float(w.value[0]) for w in hi]))
            lmin, lmax = float(lo[kmin].value[0]), float(hi[kmax].value[0])
            rows.append(
                {
                    "kind": c.kind,
                    "ok": (c.min is None or lmin >= c.min) and (c.max is None or lmax <= c.max),
                    "min_length": lmin,
                    "max_length": lmax,
                    "min_leg": kmin + 1,
                    "max_leg": kmax + 1,
                }
            )
        else:
            ws = [worst_angle(c, problem, leg, R1[leg], r1[leg]) for leg in range(n)]
            angles = [float(w.value[0]) for w in ws]
            leg = int(np.argmax(angles))
            rows.append(
                {
                    "kind": c.kind,
                    "ok": angles[leg] <= c.max_deg,
                    "max_angle_deg": angles[leg],
                    "leg": leg + 1,
                    "pose": pose_record(ws[leg].piece[0], ws[leg].where[0]),
                }
            )
    return {"feasible": all(r["ok"] for r in rows), "constraints": rows}


# --- values at one pose (to re-evaluate what check reports) ----------------------------


def speed_at(
    problem: Any, c: Any, leg: int, R1: float, r1: float, record: dict[str, Any], velocity: int
) -> float:
    """``|rho_dot|`` of leg ``leg`` (from 1) at a pose record, velocity (from 1)."""
    piece, where = piece_of(problem, record)
    AB = leg_vector(problem, leg - 1, R1, r1, piece, piece_point(piece, where))
    V = translations(c)[velocity - 1]
    return float(abs(AB @ V) / np.linalg.norm(AB))


def length_at(problem: Any, leg: int, R1: float, r1: float, record: dict[str, Any]) -> float:
    piece, where = piece_of(problem, record)
    return float(
        np.linalg.norm(leg_vector(problem, leg - 1, R1, r1, piece, piece_point(piece, where)))
    )


def angle_at(problem: Any, c: Any, leg: int, R1: float, r1: float, record: dict[str, Any]) -> float:
    piece, where = piece_of(problem, record)
    AB = leg_vector(problem, leg - 1, R1, r1, piece, piece_point(piece, where))
    a = _axis(c, piece)
    cosv = float(AB @ a / np.linalg.norm(AB))
    return math.degrees(math.acos(max(-1.0, min(1.0, cosv))))


def in_piece(piece: Piece, where: Any, atol: float = 1e-12) -> bool:
    """Whether a reported pose lies in its piece."""
    if piece.kind == "segment":
        return -atol <= float(where) <= 1 + atol
    p = np.asarray(where, float)
    return bool(np.all(p >= piece.lo - atol) and np.all(p <= piece.hi + atol))


# --- comparing a computed region with the reference ------------------------------------


def region_mismatches(
    problem: Any,
    key: int | None,
    region: Any,
    tol: float,
    rng: np.random.Generator,
    *,
    points: int = 150,
    boundary: int = 16,
    far: float = 10.0,
    radius: float = 2.0,
    angles: int = 12,
) -> list[str]:
    """Disagreements between a computed region (a shapely geometry) and the reference.

    * Membership: ``points`` uniform designs farther than ``far * tol`` from
      the computed boundary must be inside it exactly when the reference
      finds them feasible.
    * Boundary: at ``boundary`` points of the computed boundary (half of them
      vertices, half anywhere on its chords), away from the rectangle's
      edges, the circle of radius ``radius * tol`` must hold both feasible and
      infeasible designs: the true boundary passes within ``tol``.

    Designs whose reference margin is within 1e-11 of zero are not judged.
    Returns one line per disagreement (empty: agreement).
    """
    import shapely

    x0, y0, x1, y1 = (float(b) for b in problem.plane.bounds)
    out: list[str] = []
    rect = shapely.box(x0, y0, x1, y1)
    if not region.is_valid:
        out.append(f"invalid geometry: {shapely.is_valid_reason(region)}")
    if region.difference(rect.buffer(tol)).area > 0:
        out.append("region reaches outside the design rectangle")
    edge = region.boundary
    # Membership far from the boundary.
    R1 = rng.uniform(x0, x1, points)
    r1 = rng.uniform(y0, y1, points)
    if region.is_empty:
        dist = np.full(points, np.inf)
    else:
        dist = shapely.distance(edge, shapely.points(R1, r1))
    keep = dist > far * tol
    R1, r1 = R1[keep], r1[keep]
    margin = slack(problem, key, R1, r1)
    inside = shapely.contains_xy(region, R1, r1)
    judged = np.abs(margin) > 1e-11
    for i in np.flatnonzero(judged & (inside != (margin <= 0))):
        out.append(
            f"design ({float(R1[i])!r}, {float(r1[i])!r}): region says "
            f"{'in' if inside[i] else 'out'}, reference margin {margin[i]:.3e}"
        )
    # The computed boundary is near the true one.
    if region.is_empty:
        return out
    verts = shapely.get_coordinates(edge)
    along = shapely.get_coordinates(
        shapely.line_interpolate_point(edge, rng.uniform(0.0, edge.length, 4 * boundary))
    )
    cand = np.concatenate([verts[rng.permutation(len(verts))[: 4 * boundary]], along])
    off_edges = (
        (cand[:, 0] > x0 + 3 * radius * tol)
        & (cand[:, 0] < x1 - 3 * radius * tol)
        & (cand[:, 1] > y0 + 3 * radius * tol)
        & (cand[:, 1] < y1 - 3 * radius * tol)
    )
    nv = min(len(verts), 4 * boundary)
    is_vertex = np.arange(len(cand)) < nv
    picks = np.concatenate(
        [
            np.flatnonzero(off_edges & is_vertex)[: boundary // 2],
            np.flatnonzero(off_edges & ~is_vertex)[: boundary - boundary // 2],
        ]
    )
    if picks.size == 0:
        return out
    theta = 2 * np.pi * (np.arange(angles) + 0.5) / angles
    ring = radius * tol * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    pts = cand[picks][:, None, :] + ring[None, :, :]
    m = slack(problem, key, pts[..., 0].ravel(), pts[..., 1].ravel()).reshape(len(picks), angles)
    # Where the ring sees one sign only (a thin wedge at a sharp corner may
    # slip between its points), look again on a dense polar grid of the disc.
    theta = 2 * np.pi * np.arange(180) / 180
    rho = radius * tol * np.linspace(0.1, 1.0, 10)
    disc = (rho[:, None, None] * np.stack([np.cos(theta), np.sin(theta)], -1)[None]).reshape(-1, 2)

    # A margin within 1e-11 of zero is on the boundary as far as the reference can tell.
    def both_signs(m: Array) -> bool:
        return bool(np.any(m <= 1e-11) and np.any(m > -1e-11))

    for p, row in zip(cand[picks], m, strict=True):
        if both_signs(row):
            continue
        dense = slack(problem, key, p[0] + disc[:, 0], p[1] + disc[:, 1])
        if both_signs(dense):
            continue
        out.append(
            f"boundary point ({float(p[0])!r}, {float(p[1])!r}): reference margins within "
            f"{radius} tol all {'<= 0' if np.all(dense <= 0) else '> 0'} "
            f"(from {dense.min():.3e} to {dense.max():.3e})"
        )
    return out
