"""Rotation matrices of Euler angles, in the problem-file contract's convention.

One function of the angles, written with Python's floats (:func:`rotation_matrix`)
and on columns of many (:func:`rotation_matrices`), to the same bits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ._types import Vec
from .values import NEGLIGIBLE

if TYPE_CHECKING:
    from .problem import Segment

__all__ = ["rotation_matrices", "rotation_matrix", "segment_rotations", "shared_rotation"]


#: A 3 x 3 matrix as rows of entries: floats, or arrays of one entry of many matrices.
_Rows = tuple[tuple[Any, Any, Any], tuple[Any, Any, Any], tuple[Any, Any, Any]]


def _axis_rotation(axis: str, deg: float) -> _Rows:
    """The rotation by ``deg`` degrees about the coordinate axis ``axis`` (x, y or z), as rows."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return _axis_rows(axis, c, s)


def _axis_rows(axis: str, c: Any, s: Any) -> _Rows:
    """The rotation about ``axis`` of cosine ``c`` and sine ``s`` (floats or arrays)."""
    if axis == "x":
        return ((1.0, 0.0, 0.0), (0.0, c, -s), (0.0, s, c))
    if axis == "y":
        return ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


def _product(a: _Rows, b: _Rows) -> _Rows:
    """``a @ b`` of two 3 x 3 matrices given as rows (written out: no loops).

    On floats or on arrays of many matrices' entries alike: the same IEEE
    operations in the same order, so :func:`rotation_matrices` and
    :func:`rotation_matrix` give the same bits.
    """
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = b
    return (
        (
            a00 * b00 + a01 * b10 + a02 * b20,
            a00 * b01 + a01 * b11 + a02 * b21,
            a00 * b02 + a01 * b12 + a02 * b22,
        ),
        (
            a10 * b00 + a11 * b10 + a12 * b20,
            a10 * b01 + a11 * b11 + a12 * b21,
            a10 * b02 + a11 * b12 + a12 * b22,
        ),
        (
            a20 * b00 + a21 * b10 + a22 * b20,
            a20 * b01 + a21 * b11 + a22 * b21,
            a20 * b02 + a21 * b12 + a22 * b22,
        ),
    )


def rotation_matrix(euler_deg: ArrayLike, euler_seq: str = "xyz") -> Vec:
    """The rotation matrix of a pose orientation, in the contract's convention.

    The contract's convention is SciPy's ``Rotation.from_euler(euler_seq,
    euler_deg, degrees=True)``: lower case turns about the fixed (extrinsic)
    axes, first angle first, so ``"xyz"`` is ``Rz @ Ry @ Rx``; upper case about
    the turned (intrinsic) axes, ``"XYZ"`` is ``Rx @ Ry @ Rz``.  Written with
    Python's floats, not SciPy (importing ``scipy.spatial`` costs more than
    every other start-up import together) nor NumPy (NumPy's per-call cost on
    3 x 3 products is ten times these few float operations: one rotation per
    segment built alone); tests/test_rotation.py compares it with SciPy.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(rotation_matrix([0, 0, 90]) @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    >>> np.round(rotation_matrix([90, 90, 0], "XYZ") @ [0.0, 0.0, 1.0], 12)
    array([ 1., -0.,  0.])
    """
    d0, d1, d2 = np.asarray(euler_deg, dtype=float).reshape(3).tolist()
    seq = euler_seq.lower()
    t0, t1, t2 = _axis_rotation(seq[0], d0), _axis_rotation(seq[1], d1), _axis_rotation(seq[2], d2)
    if euler_seq.islower():
        matrix = _product(_product(t2, t1), t0)
    else:
        matrix = _product(_product(t0, t1), t2)
    # An entry below NEGLIGIBLE (the sine of 1e-308 degrees) is zero: the same rotation to
    # double precision, and nothing downstream divides by a subnormal number.
    return np.array(
        [[0.0 if abs(x) < NEGLIGIBLE else x for x in row] for row in matrix], dtype=float
    )


def rotation_matrices(euler_deg: ArrayLike, euler_seq: str = "xyz") -> Vec:
    """:func:`rotation_matrix` of each row of ``euler_deg`` (n, 3): (n, 3, 3), the same bits.

    The sines and cosines are Python's (``math``, as :func:`rotation_matrix`;
    NumPy's may differ in the last bit), the products NumPy's on columns, so
    the cost per matrix is a small share of one :func:`rotation_matrix` call.

    Examples
    --------
    >>> m = rotation_matrices([[10.0, 20.0, 30.0], [0.0, 0.0, 90.0]], "xyz")
    >>> bool((m[0] == rotation_matrix([10.0, 20.0, 30.0])).all()), m.shape
    (True, (2, 3, 3))
    """
    ang = np.asarray(euler_deg, dtype=float).reshape(-1, 3)
    n = len(ang)
    seq = euler_seq.lower()
    turns = []
    for k in range(3):
        rad = [math.radians(d) for d in ang[:, k].tolist()]
        c = np.array([math.cos(x) for x in rad], dtype=float)
        s = np.array([math.sin(x) for x in rad], dtype=float)
        turns.append(_axis_rows(seq[k], c, s))
    t0, t1, t2 = turns
    if euler_seq.islower():
        matrix = _product(_product(t2, t1), t0)
    else:
        matrix = _product(_product(t0, t1), t2)
    out = np.empty((n, 3, 3))
    for i in range(3):
        for j in range(3):
            out[:, i, j] = matrix[i][j]  # a constant entry broadcasts
    return np.where(np.abs(out) < NEGLIGIBLE, 0.0, out)


# Many pieces share an orientation (a trajectory has one for all its moves):
# their rotation is built once per (sequence, angles) and shared, read-only.
_ROTATIONS: dict[tuple[str, float, float, float], Vec] = {}


def shared_rotation(euler_deg: Vec, euler_seq: str) -> Vec:
    key = (euler_seq, float(euler_deg[0]), float(euler_deg[1]), float(euler_deg[2]))
    rot = _ROTATIONS.get(key)
    if rot is None:
        if len(_ROTATIONS) > 4096:
            _ROTATIONS.clear()
        rot = rotation_matrix(euler_deg, euler_seq)
        rot.setflags(write=False)
        _ROTATIONS[key] = rot
    return rot


def segment_rotations(segments: Sequence[Segment]) -> Vec:
    """The rotation of every segment, (n, 3, 3): those not built yet built together.

    Each is what :attr:`Segment.rotation` gives, to the bit
    (:func:`rotation_matrices`); the segments keep theirs.
    """
    out = np.empty((len(segments), 3, 3))
    missing: dict[str, list[int]] = {}
    for k, seg in enumerate(segments):
        rot = seg.__dict__.get("_rotation")
        if rot is None:
            missing.setdefault(seg.euler_seq, []).append(k)
        else:
            out[k] = rot
    for seq, ks in missing.items():
        mats = rotation_matrices([segments[k].euler_deg for k in ks], seq)
        mats.setflags(write=False)
        out[ks] = mats
        for k, m in zip(ks, mats, strict=True):
            segments[k].__dict__["_rotation"] = m
    return out
