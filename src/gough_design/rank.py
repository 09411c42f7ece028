"""The certified sign of ``det J`` for six legs: whether J loses rank at a pose of a
workspace piece (:func:`det_sign_test`; docs/derivation.md, "J loses rank: the sign of
det J").  :mod:`gough_design.singular` (``tightest``, ``choose``) and the conditioning's
``check`` and ``verify`` read it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ._types import Array
from .problem import Problem

__all__ = ["REGULAR", "SINGULAR", "UNDECIDED", "det_sign_test"]


#: Points per axis of a cell (the degree of ``det M`` in each pose coordinate, plus one).
_DEG = 6
_GRID = np.arange(_DEG + 1) / _DEG
_BERN = np.array(
    [[math.comb(_DEG, k) * t**k * (1 - t) ** (_DEG - k) for k in range(_DEG + 1)] for t in _GRID]
)
#: Values at the grid -> Bernstein coefficients (one axis), and its infinity norm.
_TO_BERN = np.linalg.inv(_BERN)
_TO_BERN_NORM = float(np.abs(_TO_BERN).sum(axis=1).max())
#: LU with partial pivoting computes the determinant of ``M + E``, ``||E|| <= 3 n g eps
#: ||M||`` (growth ``g <= 2^(n-1) = 32`` for six rows); ``det`` moves by at most
#: ``||adj M|| ||E||`` to first order, ``||adj M||_2 = s_1 ... s_5``: the error bound
#: ``_DET_ERR eps s_1^2 s_2 s_3 s_4 s_5``, doubled for the higher orders.
_DET_ERR = 2 * 3 * 6 * 32 * float(np.finfo(float).eps)
#: Halvings of a cell at most: a segment's 12 (1/4096 of it), a box's 3 per axis (512 cells).
_FLOOR = {1: 12, 3: 3}
#: Grid points (design, cell, point) decomposed at once: the memory bound.
_POINTS = 1 << 16
#: Undecided cells carried at most (past it their designs are undecided: singular).
_CELLS = 1 << 17

SINGULAR, REGULAR, UNDECIDED = 1, 0, -1
#: A cell whose every grid value is within its rounding of 0 (det J vanishing to
#: rounding there, as where J has rank < 6 at every pose): undecided at once, not
#: subdivided to the floor.
_DEAD = -2

#: The 64 row sets of six legs (which rows at a segment cell's far end), their sizes'
#: indicator (64, 7) and the binomials C(6, k).
_SUBSETS = (np.arange(64)[:, None] >> np.arange(6)[None, :]) & 1
_BY_SIZE = (_SUBSETS.sum(axis=1)[:, None] == np.arange(_DEG + 1)[None, :]).astype(float)
_SIZES = np.array([math.comb(_DEG, k) for k in range(_DEG + 1)], float)


def det_sign_test(
    problem: Problem, R1: Array, r1: Array
) -> tuple[NDArray[np.int8], bool, NDArray[np.int64], Array]:
    """Per six-legged design (N,) (``R1``, ``r1`` shared (N,) or per leg (N, 6)): whether
    ``J`` loses rank at a pose of the workspace's fixed-orientation pieces, certified.

    At a fixed orientation row ``i`` of ``J`` times the leg's length ``L_i`` is ``[d_i,
    c_i x d_i / length]``, ``d_i = P + c_i - A_i`` affine in the position ``P``, ``c_i =
    Rot r1 v_i`` constant: ``det M`` (``M`` those rows, ``length`` left out: a column
    scale changes no sign) is ``det J prod L_i`` and a polynomial of degree at most 6
    in each pose coordinate (a segment's ``lambda``; a box's ``x, y, z``: 6 in all).
    ``J`` loses rank at a pose (or a leg has length 0 there) iff ``det M`` vanishes
    there (docs/derivation.md, "J loses rank: the sign of det J").  Per cell its values
    at the 7 (7^3) grid points give the tensor Bernstein coefficients: all of one
    strict sign (past their round-off) proves ``det M != 0`` on the cell (the convex
    hull property); two values of strict opposite signs prove a root between (the
    intermediate value theorem on the convex cell); every value within its rounding of
    0: undecided at once (``det J`` vanishes to rounding there); else the cell is
    halved (every axis) down to :data:`_FLOOR`, then undecided.

    Returns ``(verdict, covered, piece, at)``: :data:`SINGULAR` (a root proved),
    :data:`REGULAR` (none on any fixed-orientation piece) or :data:`UNDECIDED`; whether
    every piece has a fixed orientation (else the others are not tested); for a
    singular design the piece (from 0; else -1) and the pose (N, 3: ``lambda, 0, 0``
    or ``x, y, z``) of the smallest ``|det M|`` at the grid of a cell with a root.
    """
    from .workspace import pieces as _pieces

    pcs = _pieces(problem)
    u = np.asarray(problem.robot.base_dirs, float)
    v = np.asarray(problem.robot.platform_dirs, float)
    R1m = np.asarray(R1, float)
    r1m = np.asarray(r1, float)
    if R1m.ndim == 1:
        R1m = np.repeat(R1m[:, None], len(u), axis=1)
        r1m = np.repeat(r1m[:, None], len(u), axis=1)
    N = len(R1m)
    verdict = np.full(N, REGULAR, np.int8)
    where = np.full(N, -1, np.int64)
    at = np.zeros((N, 3))
    fixed = [k for k, pc in enumerate(pcs) if pc.euler_range_deg is None]
    covered = len(fixed) == len(pcs)
    if not fixed or not N:
        return verdict, covered, where, at
    for dim in (1, 3):
        ks = [k for k in fixed if bool(pcs[k].solid) == (dim == 3)]
        if not ks:
            continue
        rot = np.array([np.asarray(pcs[k].rotation, float) for k in ks])
        start = np.array([np.asarray(pcs[k].start, float) for k in ks])
        end = np.array([np.asarray(pcs[k].end, float) for k in ks])
        w = np.einsum("pkl,il->pik", rot, v)  # (pieces, legs, 3)
        # Cells: (design, piece, lo, hi) in the piece's parameters ([0, 1] or the box).
        owner = np.repeat(np.arange(N), len(ks))
        piece = np.tile(np.arange(len(ks)), N)
        if dim == 1:
            lo, hi = np.zeros((len(owner), 1)), np.ones((len(owner), 1))
        else:
            lo, hi = start[piece].copy(), end[piece].copy()
        for depth in range(_FLOOR[dim] + 1):
            # A design proved singular, or undecided (counted singular), is done.
            live = verdict[owner] == REGULAR
            owner, piece, lo, hi = owner[live], piece[live], lo[live], hi[live]
            if not len(owner):
                break
            out, near = _classify(dim, owner, piece, lo, hi, start, end, w, u, R1m, r1m)
            hit = np.flatnonzero((out == SINGULAR) & (where[owner] < 0))
            where[owner[hit]] = np.asarray(ks)[piece[hit]]
            at[owner[hit], :dim] = near[hit]
            np.maximum.at(verdict, owner[out == SINGULAR], SINGULAR)
            dead = np.unique(owner[out == _DEAD])
            verdict[dead] = np.where(verdict[dead] == SINGULAR, SINGULAR, UNDECIDED)
            left = out == UNDECIDED
            if not left.any():
                break
            if depth == _FLOOR[dim] or (2**dim) * int(left.sum()) > _CELLS:
                und = np.unique(owner[left])
                verdict[und] = np.where(verdict[und] == SINGULAR, SINGULAR, UNDECIDED)
                break
            owner, piece, lo, hi = _halve(owner[left], piece[left], lo[left], hi[left])
    return verdict, covered, where, at


def _halve(
    owner: NDArray[np.int64], piece: NDArray[np.int64], lo: Array, hi: Array
) -> tuple[NDArray[np.int64], NDArray[np.int64], Array, Array]:
    """Every cell cut in two across each of its axes (2 or 8 children)."""
    dim = lo.shape[1]
    mid = 0.5 * (lo + hi)
    kids = np.array(np.meshgrid(*[[0, 1]] * dim, indexing="ij")).reshape(dim, -1).T
    n, c = len(owner), len(kids)
    nlo = np.where(kids[None] == 0, lo[:, None], mid[:, None]).reshape(n * c, dim)
    nhi = np.where(kids[None] == 0, mid[:, None], hi[:, None]).reshape(n * c, dim)
    return np.repeat(owner, c), np.repeat(piece, c), nlo, nhi


def _det(M: Array, precise: bool = True) -> tuple[Array, Array]:
    """``det M`` of the 6 x 6 matrices ``M`` (..., 6, 6) and a bound of its error
    (:data:`_DET_ERR`; non-finite matrices give NaN): from the singular values
    (``precise``, one SVD each) or from ``s_i <= ||M||_F`` (cheap, larger)."""
    ok = np.all(np.isfinite(M), axis=(-1, -2))
    Mf = np.where(ok[..., None, None], M, 0.0)
    val = np.linalg.det(Mf)
    if precise:
        sv = np.linalg.svd(Mf, compute_uv=False)
        err = _DET_ERR * sv[..., 0] * np.prod(sv[..., :5], axis=-1)
    else:
        err = _DET_ERR * np.sum(Mf * Mf, axis=(-1, -2)) ** 3
    return np.where(ok, val, np.nan), np.where(ok, err, np.nan)


def _classify(
    dim: int,
    owner: NDArray[np.int64],
    piece: NDArray[np.int64],
    lo: Array,
    hi: Array,
    start: Array,
    end: Array,
    w: Array,
    u: Array,
    R1m: Array,
    r1m: Array,
) -> tuple[NDArray[np.int8], Array]:
    """:func:`_classify_with` with the cheap error bounds first, then the precise ones
    (an SVD per determinant) on the cells the cheap ones leave undecided."""
    args = (start, end, w, u, R1m, r1m)
    out, near = _classify_with(False, dim, owner, piece, lo, hi, *args)
    again = np.flatnonzero((out == UNDECIDED) | (out == _DEAD))
    if len(again):
        out[again], near[again] = _classify_with(
            True, dim, owner[again], piece[again], lo[again], hi[again], *args
        )
    return out, near


def _classify_with(
    precise: bool,
    dim: int,
    owner: NDArray[np.int64],
    piece: NDArray[np.int64],
    lo: Array,
    hi: Array,
    start: Array,
    end: Array,
    w: Array,
    u: Array,
    R1m: Array,
    r1m: Array,
) -> tuple[NDArray[np.int8], Array]:
    """Per cell: :data:`SINGULAR`, :data:`REGULAR` or :data:`UNDECIDED` (see
    :func:`det_sign_test`) and its grid point of smallest ``|det M|`` (its parameters),
    in chunks of at most :data:`_POINTS` grid points (and row-mixed matrices)."""
    m = (_DEG + 1) ** dim
    grid = np.stack(np.meshgrid(*[_GRID] * dim, indexing="ij"), -1).reshape(m, dim)
    out = np.empty(len(owner), np.int8)
    near = np.empty((len(owner), dim))
    # A segment's cell also builds its 64 row-mixed matrices (its Bernstein coefficients
    # below): the chunk holds _POINTS matrices of either kind.
    step = max(1, _POINTS // (max(m, len(_SUBSETS)) if dim == 1 else m))
    for a in range(0, len(owner), step):
        sl = slice(a, min(len(owner), a + step))
        o, p = owner[sl], piece[sl]
        t = lo[sl, None, :] + grid[None] * (hi[sl] - lo[sl])[:, None, :]  # (n, m, dim)
        if dim == 1:
            P = start[p][:, None] + t * (end[p] - start[p])[:, None]
        else:
            P = t
        c = r1m[o][:, :, None] * w[p]  # (n, legs, 3)
        A = R1m[o][:, :, None] * u[None]
        d = P[:, :, None, :] + (c - A)[:, None]  # (n, m, legs, 3)
        M = np.concatenate([d, np.cross(c[:, None], d)], axis=3)
        with np.errstate(invalid="ignore", over="ignore"):
            val, err = _det(M, precise)  # (n, m)
        finite = np.all(np.isfinite(val), axis=1) & np.all(np.isfinite(err), axis=1)
        pos = np.any(val > err, axis=1)
        neg = np.any(val < -err, axis=1)
        if dim == 1:
            # Exactly, by multilinearity in the rows (each (1 - t) r_i(0) + t r_i(1)):
            # b_k = sum over the row sets S of size k of det(rows of S at 1, the others
            # at 0) / C(6, k); each within its own Hadamard share, no transform.
            # Only where the values show one strict sign (else singular or dead already).
            todo = np.flatnonzero(finite & (pos ^ neg))
            coef = np.zeros((len(o), _DEG + 1))
            cerr = np.full(len(o), np.inf)
            if len(todo):
                ends = M[todo][:, [0, -1]]  # (k, 2, legs, 6)
                mixed = ends[:, _SUBSETS, np.arange(6)[None, :]]  # (k, 64, legs, 6)
                with np.errstate(invalid="ignore", over="ignore"):
                    dm, em = _det(mixed, precise)
                coef[todo] = (dm @ _BY_SIZE) / _SIZES
                cerr[todo] = np.max(em, axis=1) * (1 + 1e-9) + 1e-14 * np.max(np.abs(dm), axis=1)
                finite[todo] &= np.all(np.isfinite(dm), axis=1)
        else:
            coef = val.reshape((len(o),) + (_DEG + 1,) * dim)
            for ax in range(dim):
                coef = np.moveaxis(np.tensordot(coef, _TO_BERN, axes=([1 + ax], [1])), -1, 1 + ax)
            coef = coef.reshape(len(o), m)
            # The coefficients' error: the values' (through the transform) and the
            # transform's own roundings.
            big = np.max(np.abs(val), axis=1)
            cerr = (_TO_BERN_NORM**dim) * (np.max(err, axis=1) + 1e-13 * big) * (1 + 1e-9)
        strict = np.all(coef > cerr[:, None], axis=1) | np.all(coef < -cerr[:, None], axis=1)
        res = np.full(len(o), UNDECIDED, np.int8)
        res[strict & finite] = REGULAR
        res[finite & ~pos & ~neg] = _DEAD
        res[pos & neg & finite] = SINGULAR
        out[sl] = res
        k = np.argmin(np.where(np.isnan(val), np.inf, np.abs(val)), axis=1)
        near[sl] = t[np.arange(len(o)), k]
    return out, near
