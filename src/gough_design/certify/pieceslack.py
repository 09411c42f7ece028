"""The exact pointwise slack of the contour kinds, each design on its own pieces.

The certified contour engine (:mod:`.contour`) brackets the roots of the
pointwise slack ``P(d)`` on sample lines across its graph boxes.  On a long
path, ``P`` over every piece costs (points x pieces x legs); but in a graph
box only the pieces whose items the subdivision kept can be the worst there
where ``h >= 0`` (docs/derivation.md, section 12, "The working set"), so each
design is evaluated on the (leg, piece) pairs of its own box.

:class:`PieceSlack` holds, once per problem, what the closed forms need per
segment (start, displacement, the platform direction per leg, the path
twist); the boxes of the workspace, few, are evaluated with the constraint's
own slack on a problem holding only them.  The closed forms are those of
``check`` (:func:`gough_design.kinematics.segment_cos_range` and friends),
called the same way as the kinds' ``slack`` do, so that over every piece the
value is the kinds' own (a test compares them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array, Key
from ..kinematics import (
    point_velocity,
    segment_cos_extremes,
    segment_cos_range,
    segment_length_extremes,
)
from ..problem import Problem, RobotKind
from ..workspace import pieces

__all__ = ["PAIR_CHUNK", "PieceSlack", "Pairs"]


#: (design, piece) pairs evaluated at once: bounds the temporaries' memory.
PAIR_CHUNK = 1 << 16


@dataclass
class Pairs:
    """Per box, per leg, the pieces a design of the box is evaluated on (CSR).

    ``start[leg, box] : start[leg, box] + count[leg, box]`` indexes ``piece``
    (each leg's pairs sorted by box).  ``boxes[leg, box]``: some box piece is
    among them (the workspace's boxes are evaluated all together).
    """

    start: NDArray[np.int64]  #: (legs, boxes)
    count: NDArray[np.int64]  #: (legs, boxes)
    piece: NDArray[np.int64]  #: segment numbers (index in ``pieces``), leg by leg
    boxes: NDArray[np.bool_]  #: (legs, boxes)

    @classmethod
    def build(
        cls,
        n_boxes: int,
        n_legs: int,
        box: NDArray[np.int64],
        leg: NDArray[np.int64],
        piece: NDArray[np.int64],
        is_box_piece: NDArray[np.bool_],
    ) -> Pairs:
        """From (box, leg, piece) triples, repeated or not."""
        on_box = is_box_piece[piece]
        boxes = np.zeros((n_legs, n_boxes), bool)
        boxes[leg[on_box], box[on_box]] = True
        seg = ~on_box
        n_pc = int(piece.max()) + 1 if len(piece) else 1
        code = np.unique((leg[seg] * n_boxes + box[seg]) * n_pc + piece[seg])
        lb, pc = np.divmod(code, n_pc)
        count = np.bincount(lb, minlength=n_legs * n_boxes).reshape(n_legs, n_boxes)
        start = (np.cumsum(count.ravel()) - count.ravel()).reshape(n_legs, n_boxes)
        return cls(start, count, pc.astype(np.int64), boxes)

    @classmethod
    def concatenate(cls, parts: Sequence[Pairs], n_legs: int) -> Pairs:
        """The pairs of consecutive blocks of boxes, as one."""
        if not parts:
            z = np.zeros((n_legs, 0), np.int64)
            return cls(z, z.copy(), np.zeros(0, np.int64), np.zeros((n_legs, 0), bool))
        # Re-lay leg by leg: each leg's pairs of every block, in block order.
        pieces_out = []
        starts = []
        offset = 0
        for leg in range(n_legs):
            for p in parts:
                s, c = p.start[leg], p.count[leg]
                idx = _ranges(s, c)
                pieces_out.append(p.piece[idx])
                starts.append(offset + np.cumsum(c) - c)
                offset += int(c.sum())
        count = np.concatenate([p.count for p in parts], axis=1)
        start = np.concatenate(starts).reshape(n_legs, -1)
        return cls(
            start,
            count,
            np.concatenate(pieces_out) if pieces_out else np.zeros(0, np.int64),
            np.concatenate([p.boxes for p in parts], axis=1),
        )


def _ranges(start: NDArray[np.int64], count: NDArray[np.int64]) -> NDArray[np.int64]:
    """``concatenate([arange(s, s + c) for s, c in zip(start, count)])``, vectorised."""
    total = int(count.sum())
    if not total:
        return np.zeros(0, np.int64)
    first = np.cumsum(count) - count
    out: NDArray[np.int64] = np.repeat(start - first, count) + np.arange(total)
    return out


@dataclass
class _Velocity:
    """A ``leg_velocity`` constraint's data per segment, for one leg."""

    bound: float
    V: Array  #: (k, 3) unit translations
    speed: Array  #: (k,)
    twists: list[tuple[Array, Array]]  #: rotating twists (v, omega in rad/s)
    path_row: NDArray[np.int64]  #: per piece: its row in the path, -1 if none
    path: Any  #: the constraint's path (``LegVelocity.path``)
    turns: bool  #: the path has a twist somewhere (its closed form then takes it)


def pointwise_slack(
    problem: Problem,
    key: Key,
    R1: Array,
    r1: Array,
    which: Sequence[int] | None = None,
    legs: NDArray[np.bool_] | None = None,
) -> Array:
    """The exact slack at designs: the largest, over the constraints ``which`` (default:
    all) and the plane's legs, of the worst value minus its bound (``<= 0``: met).

    It is what ``check`` computes (the same closed forms), as a number.  With
    ``legs`` (N, robot legs), each design counts only the legs marked for it
    (the engine marks the legs whose items are left in a box: the others
    cannot change the sign there).
    """
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    out = np.full(R1.shape, -np.inf)
    js = range(len(problem.constraints)) if which is None else which
    with np.errstate(invalid="ignore", divide="ignore"):
        for leg in problem.legs_of(key):
            sel = np.flatnonzero(legs[:, leg]) if legs is not None else None
            if sel is not None and not len(sel):
                continue
            for j in js:
                c = problem.constraints[j]
                if sel is None:
                    out = np.maximum(out, c.slack(problem, leg, R1, r1))
                else:
                    v = c.slack(problem, leg, R1[sel], r1[sel])
                    out[sel] = np.maximum(out[sel], v)
    return out


class PieceSlack:
    """The exact slack of constraints ``which`` at designs, each on given pieces.

    Parameters
    ----------
    problem : Problem
    key : None or int
        The plane.
    which : sequence of int
        The constraints (``leg_velocity`` and ``leg_stroke``; any other is
        evaluated on every piece, with its own ``slack``).

    Examples
    --------
    >>> import dataclasses
    >>> from gough_design import demo_problem
    >>> from gough_design.constraints.leg_stroke import LegStroke
    >>> p = dataclasses.replace(demo_problem(), constraints=(LegStroke(max=0.3),))
    >>> ps = PieceSlack(p, None, [0])
    >>> n = len(ps.pieces)
    >>> box = np.zeros(1, np.int64)
    >>> legs = np.repeat(np.arange(6), n); every = np.tile(np.arange(n), 6)
    >>> pairs = Pairs.build(1, 6, np.zeros(6 * n, np.int64), legs, every, ps.is_box)
    >>> R1, r1 = np.array([0.5]), np.array([0.3])
    >>> bool(np.isclose(ps(R1, r1, box, pairs)[0], ps.full(R1, r1)[0]))
    True
    """

    def __init__(self, problem: Problem, key: Key, which: Sequence[int]) -> None:
        self.problem = problem
        self.key = key
        self.legs = list(problem.legs_of(key))
        self.which = list(which)
        self.pieces = pieces(problem)
        pcs = self.pieces
        self.is_box = np.array([pc.solid for pc in pcs], bool)
        n = len(pcs)
        self.starts = np.array([pc.start if not pc.solid else np.zeros(3) for pc in pcs])
        self.disp = np.array([pc.end - pc.start if not pc.solid else np.zeros(3) for pc in pcs])
        self.starts = self.starts.reshape(n, 3)
        self.disp = self.disp.reshape(n, 3)
        robot = problem.robot
        rot = np.array([pc.rotation for pc in pcs]).reshape(n, 3, 3)
        #: per leg (robot's numbering): the platform direction on each piece
        self.w = {leg: rot @ robot.platform_dirs[leg] for leg in self.legs}
        self.u = {leg: np.asarray(robot.base_dirs[leg], float) for leg in self.legs}
        index = {id(pc): i for i, pc in enumerate(pcs)}
        self.kinds: list[str] = []
        self.velocity: dict[tuple[int, int], _Velocity] = {}
        for j in self.which:
            c = problem.constraints[j]
            kind = c.kind if c.kind in ("leg_velocity", "leg_stroke") else "other"
            if problem.robot.kind is not RobotKind.GOUGH:  # a rail speed: its own slack
                kind = "other"
            self.kinds.append(kind)
            if kind != "leg_velocity":
                continue
            vel: Any = c
            V = np.asarray(vel.translations, np.float64).reshape(-1, 3)
            speed = np.linalg.norm(V, axis=1)
            twists = [
                (np.asarray(t[:3], float), np.radians(np.asarray(t[3:], float)))
                for t in vel.rotating_twists
            ]
            for leg in self.legs:
                path = c.path(problem, leg)  # type: ignore[attr-defined]
                row = np.full(n, -1, np.int64)
                for r, lp in enumerate(path.poses):
                    row[index[id(lp.piece)]] = r
                self.velocity[(j, leg)] = _Velocity(
                    c.bound(leg),  # type: ignore[attr-defined]
                    V / np.where(speed > 0, speed, 1.0)[:, None],
                    speed,
                    twists,
                    row,
                    path,
                    bool(np.any(path.turn)),
                )
        #: every constraint has a pair form (else the engine evaluates every piece)
        self.complete = "other" not in self.kinds
        self._box_problem: Problem | None = None
        if self.is_box.any():
            self._box_problem = problem.on(problem.workspace.part((), problem.boxes))

    # --- every piece ---

    def full(self, R1: Array, r1: Array, legs: NDArray[np.bool_] | None = None) -> Array:
        """The slack on every piece (the kinds' own ``slack``), legs masked per design."""
        return pointwise_slack(self.problem, self.key, R1, r1, self.which, legs)

    # --- each design on its pieces ---

    def __call__(self, R1: Array, r1: Array, box: NDArray[np.int64], pairs: Pairs) -> Array:
        """The slack at designs ``(R1, r1)``, each on the pairs of its box ``box``.

        A design with no pair for a leg does not count that leg; with no pair
        at all its slack is ``-inf``.
        """
        R1 = np.asarray(R1, float).ravel()
        r1 = np.asarray(r1, float).ravel()
        out = np.full(R1.shape, -np.inf)
        with np.errstate(invalid="ignore", divide="ignore"):
            for li, leg in enumerate(self.legs):
                cnt = pairs.count[li, box]
                sel = np.flatnonzero(cnt)
                bsel = np.flatnonzero(pairs.boxes[li, box])
                if not len(sel) and not len(bsel):
                    continue
                # Per constraint: the largest |speed| (a velocity) or the longest and
                # shortest leg (a stroke: its two sides are shared by segments and boxes).
                top = np.full((len(self.which), len(R1)), -np.inf)
                low = np.full((len(self.which), len(R1)), np.inf)
                if len(sel):
                    t, lw = self._segments(
                        leg, R1[sel], r1[sel], pairs.start[li, box[sel]], cnt[sel], pairs.piece
                    )
                    top[:, sel], low[:, sel] = t, lw
                if len(bsel):
                    t, lw = self._boxes(leg, R1[bsel], r1[bsel])
                    top[:, bsel] = np.maximum(top[:, bsel], t)
                    low[:, bsel] = np.minimum(low[:, bsel], lw)
                for k, (j, kind) in enumerate(zip(self.which, self.kinds, strict=True)):
                    bound = self.problem.constraints[j].bound(leg)  # type: ignore[attr-defined]
                    s = top[k] - low[k] - bound if kind == "leg_stroke" else top[k] - bound
                    out = np.maximum(out, s)
        return out

    def _segments(
        self,
        leg: int,
        R1: Array,
        r1: Array,
        start: NDArray[np.int64],
        count: NDArray[np.int64],
        piece: NDArray[np.int64],
    ) -> tuple[Array, Array]:
        """Per constraint and design, over its segments ``piece[start : start + count]``:
        the largest |leg speed| or the longest leg (``top``), the shortest (``low``)."""
        top = np.full((len(self.which), len(R1)), -np.inf)
        low = np.full((len(self.which), len(R1)), np.inf)
        # Blocks of designs with at most PAIR_CHUNK pairs (one design may exceed it alone).
        ends = np.cumsum(count)
        lo = 0
        while lo < len(R1):
            base = int(ends[lo - 1]) if lo else 0
            hi = max(int(np.searchsorted(ends, base + PAIR_CHUNK, side="right")), lo + 1)
            c = count[lo:hi]
            pt = np.repeat(np.arange(hi - lo), c)
            pc = piece[_ranges(start[lo:hi], c)]
            first = np.cumsum(c) - c
            top[:, lo:hi], low[:, lo:hi] = self._pairs(leg, R1[lo:hi][pt], r1[lo:hi][pt], pc, first)
            lo = hi
        return top, low

    def _pairs(
        self, leg: int, R1: Array, r1: Array, pc: NDArray[np.int64], first: NDArray[np.int64]
    ) -> tuple[Array, Array]:
        """Pairs (design, segment) grouped by design (``first``: each design's first pair)."""
        u, w = self.u[leg], self.w[leg][pc]
        X0 = self.starts[pc] - (R1[:, None] * u - r1[:, None] * w)
        d = self.disp[pc]
        top = np.full((len(self.which), len(first)), -np.inf)
        low = np.full((len(self.which), len(first)), np.inf)
        for k, (j, kind) in enumerate(zip(self.which, self.kinds, strict=True)):
            if kind == "leg_stroke":
                lmin, _, lmax, _ = segment_length_extremes(X0, d)
                top[k] = np.maximum.reduceat(lmax, first)
                low[k] = np.minimum.reduceat(lmin, first)
            elif kind == "leg_velocity":
                worst = self._speed(self.velocity[(j, leg)], X0, d, r1, w, pc)
                top[k] = np.maximum.reduceat(worst, first)
            else:  # pragma: no cover - the engine sends these to ``full``
                raise ValueError(f"no pair form for {kind}")
        return top, low

    @staticmethod
    def _speed(
        v: _Velocity, X0: Array, d: Array, r1: Array, w: Array, pc: NDArray[np.int64]
    ) -> Array:
        """The largest |leg speed| on each pair's segment, as ``LegVelocity.slack`` finds it."""
        worst = np.zeros(len(X0))
        row = v.path_row[pc]
        on = np.flatnonzero(row >= 0)
        if len(on):
            p = v.path
            rr = row[on]
            if v.turns:
                a, sp = point_velocity(p.axes[rr] * p.speeds[rr, None], p.turn[rr], r1[on])
            else:
                a, sp = p.axes[rr], p.speeds[rr]
            hi, lo = segment_cos_range(X0[on], d[on], a)
            worst[on] = sp * np.maximum(hi, -lo)
        for k in range(len(v.V)):
            hi, lo = segment_cos_range(X0, d, v.V[k])
            worst = np.maximum(worst, v.speed[k] * np.maximum(hi, -lo))
        for vel, om in v.twists:
            Vp = vel[None, :] + r1[:, None] * np.cross(om, w)
            sp = np.linalg.norm(Vp, axis=1)
            a = np.where(sp[:, None] > 0, Vp / np.where(sp > 0, sp, 1.0)[:, None], 0.0)
            gmax, _, gmin, _ = segment_cos_extremes(X0, d, a)
            worst = np.maximum(worst, sp * np.maximum(gmax, -gmin))
        return worst

    def _boxes(self, leg: int, R1: Array, r1: Array) -> tuple[Array, Array]:
        """As :meth:`_segments`, over every box of the workspace (the kinds' own forms)."""
        sub = self._box_problem
        assert sub is not None
        top = np.full((len(self.which), len(R1)), -np.inf)
        low = np.full((len(self.which), len(R1)), np.inf)
        for k, (j, kind) in enumerate(zip(self.which, self.kinds, strict=True)):
            c = self.problem.constraints[j]
            if kind == "leg_stroke":
                low[k], top[k] = c.length_range(sub, leg, R1, r1)  # type: ignore[attr-defined]
            else:
                top[k] = c.slack(sub, leg, R1, r1) + c.bound(leg)  # type: ignore[attr-defined]
        return top, low
