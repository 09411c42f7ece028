"""Pieces the curve families share: the ends and edges of a leg's pieces as
matrices, conic forms, pinch-point batches, and a box's face planes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import Array
from ..spans import Carrier, Pinches, Span, span_rows
from .poses import LegPose

__all__ = ["Owned", "by_group", "face_planes", "join_owned", "linear_conic"]


E3 = np.array([0.0, 0.0, 1.0])


def linear_conic(alpha: float, beta: float, gamma: float) -> Array:
    """The line ``alpha R1 + beta r1 + gamma = 0`` as a conic.

    Examples
    --------
    >>> import numpy as np
    >>> Q = linear_conic(1.0, -1.0, 0.5)
    >>> float(np.array([2.0, 1.0, 1.0]) @ Q @ np.array([2.0, 1.0, 1.0]))
    1.5
    """
    Q = np.zeros((3, 3))
    Q[0, 2] = Q[2, 0] = alpha / 2
    Q[1, 2] = Q[2, 1] = beta / 2
    Q[2, 2] = gamma
    return Q


def corner_rows(lps: Sequence[LegPose]) -> tuple[Array, NDArray[np.intp]]:
    """Ends (corners) of every pose's piece, stacked, and the pose of each."""
    corners = [lp.piece.corners() for lp in lps]
    owner = np.repeat(np.arange(len(lps)), [len(c) for c in corners])
    return np.concatenate(corners), owner


def edge_rows(lps: Sequence[LegPose]) -> tuple[Array, Array, NDArray[np.intp]]:
    """Edges of non-zero length of every pose's piece, stacked, and the pose of each."""
    edges = [lp.piece.proper_edges for lp in lps]
    owner = np.repeat(np.arange(len(lps)), [len(e[0]) for e in edges])
    return np.concatenate([e[0] for e in edges]), np.concatenate([e[1] for e in edges]), owner


def matrices(U: Array, W: Array, P: Array) -> Array:
    """``M = [-u | w | P]`` row by row: shape (k, 3, 3)."""
    return np.stack([-U, W, P], axis=2)


def end_matrices(
    items: Sequence[tuple[Any, ...]],
) -> tuple[list[LegPose], Array, Array, Array, NDArray[np.intp]]:
    """The items' poses (first field), their ``u`` and ``w``, and ``M = [-u | w | P]``
    at every end (corner) of their pieces, with the item of each."""
    lps: list[LegPose] = [item[0] for item in items]
    U = np.array([lp.u for lp in lps])
    W = np.array([lp.w for lp in lps])
    P, po = corner_rows(lps)
    return lps, U, W, matrices(U[po], W[po], P), po


def cross_matrices(d: Array, M: Array) -> Array:
    """``-[d]_x M``: minus d crossed with each column of M, row by row."""
    d = d[:, :, None]
    return -np.stack(
        [
            d[:, 1] * M[:, 2] - d[:, 2] * M[:, 1],
            d[:, 2] * M[:, 0] - d[:, 0] * M[:, 2],
            d[:, 0] * M[:, 1] - d[:, 1] * M[:, 0],
        ],
        axis=1,
    )


def row_forms(M: Array, S: Array) -> Array:
    """The conics ``M_k^T S_k M_k``, symmetrised: (k, 3, 3)."""
    Q = np.einsum("kji,kjl,klm->kim", M, S, M)
    return np.asarray(0.5 * (Q + Q.transpose(0, 2, 1)), dtype=float)


def split_rows(values: Array, owner: NDArray[np.intp], n: int) -> list[Array]:
    """Rows of ``values`` grouped by ``owner`` (sorted), one array per group 0 .. n-1."""
    return np.split(values, np.searchsorted(owner, np.arange(1, n)))


#: Pinch points, directions, and the item (of the batch asked for) of each.
Owned = tuple[Array, Array, NDArray[np.intp]]


def no_owned() -> Owned:
    return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.intp)


def join_owned(parts: Sequence[Owned]) -> Owned:
    """Concatenate batches of pinch points."""
    if not parts:
        return no_owned()
    return (
        np.concatenate([p for p, _, _ in parts]),
        np.concatenate([t for _, t, _ in parts]),
        np.concatenate([o for _, _, o in parts]),
    )


def by_group(owned: Owned, group: Sequence[int], n: int) -> list[Pinches]:
    """Pinch points of a batch, per group 0 .. n-1 (``group[item]``)."""
    points, dirs, item = owned
    g = np.asarray(group, dtype=np.intp)[item] if len(item) else np.zeros(0, np.intp)
    order = np.argsort(g, kind="stable")
    g = g[order]
    return list(zip(split_rows(points[order], g, n), split_rows(dirs[order], g, n), strict=True))


def rowdot(x: Array, y: Array) -> Array:
    out: Array = np.einsum("ij,ij->i", x, y)
    return out


def rowcross(x: Array, y: Array) -> Array:
    return np.stack(
        [
            x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1],
            x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2],
            x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0],
        ],
        axis=1,
    )


def face_lines(lp: LegPose, offset: float) -> list[Carrier]:
    """Designs with ``A'`` on a face plane of the box moved out by ``offset``."""
    out = []
    for j in range(3):
        if lp.u[j] == 0 and lp.w[j] == 0:
            continue
        # A' projects into the face: the feet on its other two edge directions in [0, 1].
        lo, hi = lp.piece.start, lp.piece.end
        E = np.eye(3)[[(j + 1) % 3, (j + 2) % 3]]
        span = Span(span_rows(E * lo, E * (hi - lo), None, lp.u, lp.w))
        for value in (lp.piece.start[j] - offset, lp.piece.end[j] + offset):
            out.append(Carrier(linear_conic(lp.u[j], -lp.w[j], -value), span))
    return out


def face_planes(lp: LegPose) -> list[Carrier]:
    """Designs with ``A'`` on the plane of a face of the box: lines, anywhere.

    Where the leg vector passes through zero (``A'`` inside the box) the
    direction of ``AB`` takes every value; a worst cosine may jump there.
    """
    return [Carrier(Q) for Q, _ in face_lines(lp, 0.0)]
