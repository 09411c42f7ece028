"""The exact worst case of ``rail_stroke`` at designs: ``check``'s record, ``tightest``'s value.

A sliding leg (seed section 5) has its base joint at ``A = R1 u + s e`` on a
rail of unit direction ``e``, its platform joint at ``B = OC + r1 w``
(``w = Rot v``) and a fixed length ``L``.  With ``D = B - R1 u = P + c``
(``P = OC`` in a piece of the workspace, ``c = r1 w - R1 u``) the rail
coordinates of a pose are the ``t`` with ``|D - t e| = L``: the set
``{t : |D - t e| <= L}`` is ``[s_low, s_high]``, empty where the pose is out
of reach (the discriminant ``L^2 - |e x D|^2`` negative).

**Reach.**  ``|e x D|^2`` is convex in ``P``, so the discriminant is concave:
its minimum over a segment or a box is at an end or a corner.

**The extremes of s.**  ``{(D, t) : |D - t e| <= L}`` is convex, so ``s_low``
(the least ``t`` of it) is a convex function of ``D`` and ``s_high`` a concave
one.  Hence over a piece (a convex set of ``P``):

* the low branch's *largest* ``s`` and the high branch's *smallest* are at an
  end or a corner;
* the low branch's *smallest* ``s`` is the least ``t`` with
  ``dist(t e - c, piece) <= L``: ``h(t) = dist(t e - c, piece)^2`` is convex
  and C^1 in ``t``, and from ``t0 = min e.(P + c) - L`` (no pose reaches a
  lower ``t``) Newton's iterates on ``h(t) = L^2`` rise monotonically to that least
  root (each tangent lies below the convex ``h``), where the nearest point of
  the piece is the pose.  The high branch's *largest* ``s`` is the same with
  ``-e``, negated (``s_high(e) = -s_low(-e)``).

Everything is vectorised over designs and pieces, in chunks of at most
:data:`CHUNK` (design, piece) pairs (memory bound).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..problem import Branch
from .poses import LegPose, leg_poses

if TYPE_CHECKING:
    from ..problem import Problem

__all__ = ["CHUNK", "RailLeg", "RailWorst", "rail_worst"]


#: Most (design, piece) pairs evaluated at once (each holds 8 corners of 3 numbers).
CHUNK = 1 << 15
#: Newton steps at most (a tangency, the pose just in reach, converges linearly).
NEWTON_STEPS = 200


@dataclass(frozen=True)
class RailWorst:
    """One leg's exact extremes over the workspace at designs (N,).

    ``min_s``, ``max_s``: NaN where some pose is out of reach.  ``*_piece``:
    the index of the piece in ``leg_poses(problem, leg)``; ``*_point``: the
    platform centre ``OC`` there (N, 3); ``*_lambda``: a segment's lambda (NaN
    for a box).
    """

    min_disc: Array
    disc_piece: NDArray[np.int64]
    disc_point: Array
    disc_lambda: Array
    min_s: Array
    min_piece: NDArray[np.int64]
    min_point: Array
    min_lambda: Array
    max_s: Array
    max_piece: NDArray[np.int64]
    max_point: Array
    max_lambda: Array

    @property
    def reachable(self) -> NDArray[np.bool_]:
        """Whether every pose is within reach (the discriminant is not negative)."""
        ok: NDArray[np.bool_] = self.min_disc >= 0
        return ok

    def pose(self, problem: Problem, leg: int, which: str, k: int = 0) -> dict[str, object]:
        """The contract's pose record of extreme ``which`` (``"min"``, ``"max"``,
        ``"disc"``) at design ``k``."""
        piece = leg_poses(problem, leg)[int(getattr(self, f"{which}_piece")[k])].piece
        if piece.kind == "segment":
            return piece.describe(float(getattr(self, f"{which}_lambda")[k]))
        return piece.describe(getattr(self, f"{which}_point")[k])


@dataclass(frozen=True)
class _Group:
    """The pieces of one kind (segments or boxes) of one leg, stacked."""

    index: NDArray[np.int64]  #: their indices in leg_poses
    box: bool
    W: Array  #: (P, 3) the platform direction turned
    lo: Array  #: (P, 3) segment start / box min corner
    hi: Array  #: (P, 3) segment end / box max corner

    def corners(self) -> Array:
        """(P, k, 3): a segment's two ends, a box's eight corners."""
        return self._corners

    @cached_property
    def _corners(self) -> Array:
        if not self.box:
            return np.stack([self.lo, self.hi], axis=1)
        bits = ((np.arange(8)[:, None] >> np.arange(3)) & 1) == 1  # (8, 3)
        out: Array = np.where(bits[None], self.hi[:, None, :], self.lo[:, None, :])
        return out

    def nearest(self, Y: Array) -> tuple[Array, Array]:
        """The point of each piece nearest ``Y`` (n, P, 3), and a segment's lambda."""
        if self.box:
            return np.clip(Y, self.lo, self.hi), np.full(Y.shape[:2], np.nan)
        d = self.hi - self.lo
        dd = np.einsum("ij,ij->i", d, d)
        lam = np.einsum("npi,pi->np", Y - self.lo, d) / np.where(dd > 0, dd, 1.0)
        lam = np.where(dd > 0, np.clip(lam, 0.0, 1.0), 0.0)
        near: Array = self.lo + lam[..., None] * d
        return near, lam


def _groups(poses: Sequence[LegPose]) -> list[_Group]:
    out = []
    for box in (False, True):
        idx = [k for k, lp in enumerate(poses) if (lp.piece.kind == "box") is box]
        if not idx:
            continue
        out.append(
            _Group(
                np.array(idx, dtype=np.int64),
                box,
                np.array([poses[k].w for k in idx], float),
                np.array([poses[k].piece.start for k in idx], float),
                np.array([poses[k].piece.end for k in idx], float),
            )
        )
    return out


def _least_root(g: _Group, c: Array, e: Array, L2: float, L: float) -> tuple[Array, Array, Array]:
    """Per (design, piece): the least ``t`` with ``dist(t e - c, piece) <= L``, the
    nearest point there and its lambda (module docstring: Newton from the left)."""
    V = g.corners()[None] + c[:, :, None, :]  # D at the corners (n, P, k, 3)
    # Left of every pose's reach: for t below it each |P + c - t e| >= e.(P + c) - t > L.
    t = (V @ e).min(axis=2) - L
    scale = np.abs(t) + L
    live = np.ones(t.shape, bool)
    for _ in range(NEWTON_STEPS):
        Y = t[..., None] * e - c
        near, _ = g.nearest(Y)
        r = Y - near
        h = np.einsum("...i,...i->...", r, r)
        dh = 2.0 * (r @ e)
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where((h > L2) & (dh < 0), (h - L2) / -dh, 0.0)
        dt = np.where(live & np.isfinite(dt), dt, 0.0)
        t = t + dt
        live &= dt > 1e-16 * scale
        if not live.any():
            break
    near, lam = g.nearest(t[..., None] * e - c)
    return t, near, lam


def _chunk_worst(
    g: _Group, e: Array, u: Array, L: float, sign: float, R1: Array, r1: Array
) -> tuple[Array, ...]:
    """(n, P) arrays: min discriminant, its point and lambda; min s, point, lambda;
    max s, point, lambda (s NaN where the piece is not wholly in reach)."""
    L2 = L * L
    c = r1[:, None, None] * g.W[None] - R1[:, None, None] * u  # (n, P, 3)
    corners = g.corners()  # (P, k, 3)
    D = corners[None] + c[:, :, None, :]
    cross = np.cross(e, D)
    disc = L2 - np.einsum("...i,...i->...", cross, cross)  # (n, P, k)
    kd = np.argmin(disc, axis=2)
    take = np.take_along_axis
    dmin = take(disc, kd[..., None], axis=2)[..., 0]
    dpt = np.broadcast_to(corners[None], (*D.shape[:2], *corners.shape[1:]))
    dpoint = take(dpt, kd[..., None, None], axis=2)[:, :, 0]
    dlam = kd.astype(float) if not g.box else np.full(kd.shape, np.nan)
    s = (D @ e) + sign * np.sqrt(np.maximum(disc, 0.0))
    # The corner extreme: the low branch's max, the high branch's min.
    ks = np.argmax(s, axis=2) if sign < 0 else np.argmin(s, axis=2)
    s_corner = take(s, ks[..., None], axis=2)[..., 0]
    cpoint = take(dpt, ks[..., None, None], axis=2)[:, :, 0]
    clam = ks.astype(float) if not g.box else np.full(ks.shape, np.nan)
    # The other extreme: the least root along e (low), or along -e negated (high).
    ee = e if sign < 0 else -e
    t, near, lam = _least_root(g, c, ee, L2, L)
    s_root = t if sign < 0 else -t
    bad = dmin < 0
    s_corner = np.where(bad, np.nan, s_corner)
    s_root = np.where(bad, np.nan, s_root)
    if sign < 0:
        return dmin, dpoint, dlam, s_root, near, lam, s_corner, cpoint, clam
    return dmin, dpoint, dlam, s_corner, cpoint, clam, s_root, near, lam


class RailLeg:
    """One sliding leg's geometry over the workspace, stacked once: :meth:`worst`
    evaluates any number of designs (``tightest`` calls it many times)."""

    def __init__(self, problem: Problem, leg: int) -> None:
        robot = problem.robot
        assert robot.rail_dirs is not None and robot.leg_length is not None
        e = np.asarray(robot.rail_dirs[leg], float)
        self.e = e / np.linalg.norm(e)
        self.L = float(robot.leg_length[leg])
        self.u = np.asarray(robot.base_dirs[leg], float)
        self.sign = -1.0 if robot.rail_branch is Branch.LOW else 1.0
        self.groups = []
        for group in _groups(leg_poses(problem, leg)):
            for a in range(0, len(group.index), CHUNK):
                self.groups.append(
                    _Group(
                        group.index[a : a + CHUNK],
                        group.box,
                        group.W[a : a + CHUNK],
                        group.lo[a : a + CHUNK],
                        group.hi[a : a + CHUNK],
                    )
                )

    def extremes(self, R1: Array, r1: Array) -> tuple[Array, Array, Array]:
        """``(min_disc, min_s, max_s)`` at designs (N,), as :meth:`worst` gives them
        (NaN ``s`` out of reach), without the poses: ``tightest``'s inner loop."""
        R1 = np.ravel(np.asarray(R1, float))
        r1 = np.ravel(np.asarray(r1, float))
        n = len(R1)
        dmin, smin, smax = np.full(n, np.inf), np.full(n, np.inf), np.full(n, -np.inf)
        L2 = self.L * self.L
        e, sign = self.e, self.sign
        ee = e if sign < 0 else -e
        for g in self.groups:
            step = max(1, CHUNK // len(g.index))
            corners = g.corners()
            for b in range(0, n, step):
                rows = slice(b, b + step)
                c = r1[rows, None, None] * g.W[None] - R1[rows, None, None] * self.u
                D = corners[None] + c[:, :, None, :]
                cross = np.cross(e, D)
                disc = L2 - np.einsum("...i,...i->...", cross, cross)
                s = (D @ e) + sign * np.sqrt(np.maximum(disc, 0.0))
                t, _, _ = _least_root(g, c, ee, L2, self.L)
                corner = s.max(axis=2) if sign < 0 else s.min(axis=2)
                root = t if sign < 0 else -t
                lo, hi = (root, corner) if sign < 0 else (corner, root)
                dmin[rows] = np.minimum(dmin[rows], disc.min(axis=(1, 2)))
                smin[rows] = np.minimum(smin[rows], lo.min(axis=1))
                smax[rows] = np.maximum(smax[rows], hi.max(axis=1))
        reach = dmin >= 0
        return dmin, np.where(reach, smin, np.nan), np.where(reach, smax, np.nan)

    def worst(self, R1: Array, r1: Array) -> RailWorst:
        """:func:`rail_worst` of this leg."""
        R1 = np.ravel(np.asarray(R1, float))
        r1 = np.ravel(np.asarray(r1, float))
        n = len(R1)
        inf = np.full(n, np.inf)
        best: dict[str, list[Any]] = {
            "disc": [inf.copy(), np.zeros(n, np.int64), np.zeros((n, 3)), np.full(n, np.nan)],
            "min": [inf.copy(), np.zeros(n, np.int64), np.zeros((n, 3)), np.full(n, np.nan)],
            "max": [-inf, np.zeros(n, np.int64), np.zeros((n, 3)), np.full(n, np.nan)],
        }
        for g in self.groups:
            step = max(1, CHUNK // len(g.index))
            for b in range(0, n, step):
                rows = slice(b, b + step)
                out = _chunk_worst(g, self.e, self.u, self.L, self.sign, R1[rows], r1[rows])
                for name, (value, point, lam), lower in (
                    ("disc", out[0:3], True),
                    ("min", out[3:6], True),
                    ("max", out[6:9], False),
                ):
                    filled = np.where(np.isnan(value), np.inf if lower else -np.inf, value)
                    k = np.argmin(filled, axis=1) if lower else np.argmax(filled, axis=1)
                    ar = np.arange(len(k))
                    v = filled[ar, k]
                    cur = best[name]
                    better = v < cur[0][rows] if lower else v > cur[0][rows]
                    cur[0][rows] = np.where(better, v, cur[0][rows])
                    cur[1][rows] = np.where(better, g.index[k], cur[1][rows])
                    cur[2][rows] = np.where(better[:, None], point[ar, k], cur[2][rows])
                    cur[3][rows] = np.where(better, lam[ar, k], cur[3][rows])
        reach = best["disc"][0] >= 0
        for name in ("min", "max"):
            best[name][0] = np.where(reach, best[name][0], np.nan)
        return RailWorst(*best["disc"], *best["min"], *best["max"])


def rail_worst(problem: Problem, leg: int, R1: Array, r1: Array) -> RailWorst:
    """The exact extremes of leg ``leg``'s rail coordinate over the workspace at designs (N,).

    Segments and boxes of fixed orientation (the nominal rotation of each
    piece).  Where a pose is out of reach ``min_s`` and ``max_s`` are NaN and
    ``min_disc`` is negative.

    Examples
    --------
    >>> from gough_design.load import parse_problem
    >>> import tomllib
    >>> from gough_design.testing.problems import SLIDING_RAIL_TOML
    >>> p = parse_problem(tomllib.loads(SLIDING_RAIL_TOML))
    >>> w = rail_worst(p, 0, np.array([1.0]), np.array([0.3]))
    >>> bool(w.reachable[0]), bool(w.min_s[0] <= w.max_s[0])
    (True, True)
    """
    return RailLeg(problem, leg).worst(R1, r1)
