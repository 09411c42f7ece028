"""One rotation convention for both engines, checked for all 24 Euler sequences.

The contract (docs/format.md) defines a pose's orientation as
``scipy.spatial.transform.Rotation.from_euler(euler_seq, euler_deg,
degrees=True)``: lower case extrinsic (fixed axes, the first angle applied
first), upper case intrinsic (moving axes: ``Rot = R1 R2 R3``).  The exact
engine builds its rotation matrices with NumPy (``problem.rotation_matrix``);
the certified engine turns vectors axis by axis in interval arithmetic
(``certify.models.rotate``, on floats, intervals and interval gradients).

Three independent truths:

* SciPy itself (``Rotation.apply``): both engines agree with it to 1e-12;
* the product of the three elementary rotations written out below, in arb
  ball arithmetic at 200 bits (python-flint): the certified enclosures must
  contain it (a rigorous enclosure contains the exact value; SciPy's own
  floats are only within a few ulps of it) and be no wider than 1e-13, and
  it agrees with SciPy, which confirms that the product is the contract's
  convention;
* its derivatives in each angle, exactly likewise: the interval gradient's
  derivative enclosures must contain them (``verify`` and ``pave`` collapse
  an orientation range onto a face by the sign of these derivatives).
"""

from __future__ import annotations

import itertools

import flint
import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gough_design import Box, Segment
from gough_design.certify.gradient import Gradient
from gough_design.certify.intervals import Interval
from gough_design.certify.models import rotate
from gough_design.problem import rotation_matrix
from gough_design.workspace import pieces

flint.ctx.prec = 200

#: Tait-Bryan (three distinct axes) and proper Euler (first axis = last) sequences.
_LOWER = ["".join(p) for p in itertools.permutations("xyz")] + [
    a + b + a for a in "xyz" for b in "xyz" if a != b
]
#: The 12 extrinsic (lower case) and 12 intrinsic (upper case) sequences.
SEQS = _LOWER + [s.upper() for s in _LOWER]

angles = st.lists(
    st.floats(-720.0, 720.0, allow_nan=False, allow_infinity=False), min_size=3, max_size=3
)
vectors = st.lists(
    st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False), min_size=3, max_size=3
)

Mat = list[list[flint.arb]]


def _elementary(axis: str, deg: float, *, derivative: bool = False) -> Mat:
    """The rotation by ``deg`` degrees about ``axis`` (or its derivative in ``deg``), in arb."""
    t = flint.arb(deg) * flint.arb.pi() / 180  # a float is exact in arb
    c, s = t.cos(), t.sin()
    one, zero = flint.arb(1), flint.arb(0)
    if derivative:  # d/d(deg): (pi / 180) times the derivative in radians
        k = flint.arb.pi() / 180
        c, s, one = -s * k, c * k, zero
    if axis == "x":
        return [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    if axis == "y":
        return [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    return [[c, -s, zero], [s, c, zero], [zero, zero, one]]


def _product(a: Mat, b: Mat) -> Mat:
    return [
        [sum((a[i][k] * b[k][j] for k in range(3)), flint.arb(0)) for j in range(3)]
        for i in range(3)
    ]


def exact(seq: str, deg: list[float], x: list[float], wrt: int | None = None) -> list[flint.arb]:
    """``Rot(deg) x`` (or its derivative in angle ``wrt``) as the contract defines ``Rot``.

    Extrinsic ``abc``: ``Rot = Rc(g) Rb(b) Ra(a)``; intrinsic ``ABC``:
    ``Rot = RA(a) RB(b) RC(g)``.
    """
    mats = [_elementary(seq[k].lower(), deg[k], derivative=k == wrt) for k in range(3)]
    left_to_right = (2, 1, 0) if seq.islower() else (0, 1, 2)
    r = mats[left_to_right[0]]
    for k in left_to_right[1:]:
        r = _product(r, mats[k])
    return [sum((r[i][j] * flint.arb(x[j]) for j in range(3)), flint.arb(0)) for i in range(3)]


def inside(value: flint.arb, lo: float, hi: float) -> bool:
    """The arb ball lies in [lo, hi] for certain."""
    return bool(flint.arb(float(lo)) <= value.lower()) and bool(
        value.upper() <= flint.arb(float(hi))
    )


def scipy_apply(seq: str, deg: list[float], x: list[float]) -> np.ndarray:
    return np.asarray(Rotation.from_euler(seq, deg, degrees=True).apply(x), float)


def test_every_sequence_is_a_contract_sequence() -> None:
    assert len(set(SEQS)) == 24
    for seq in SEQS:
        Rotation.from_euler(seq, [1.0, 2.0, 3.0], degrees=True)  # SciPy accepts each
        Segment([0, 0, 1], [0, 0, 1], [1.0, 2.0, 3.0], seq)  # and so does the problem model


@pytest.mark.parametrize("seq", SEQS)
@given(deg=angles, x=vectors)
@example(deg=[0.0, 0.0, 0.0], x=[1.0, 2.0, 3.0])
@example(deg=[30.0, 90.0, -45.0], x=[1.0, -1.0, 0.5])  # Tait-Bryan gimbal lock
@example(deg=[170.0, 0.0, -60.0], x=[0.0, 0.0, 1.0])  # proper Euler gimbal lock
@example(deg=[720.0, -540.0, 359.999], x=[10.0, 1e-3, -7.0])
def test_both_engines_rotate_as_scipy(seq: str, deg: list[float], x: list[float]) -> None:
    want = scipy_apply(seq, deg, x)
    tol = 1e-12 * (1.0 + float(np.linalg.norm(x)))
    truth = exact(seq, deg, x)
    # The test's own product is the contract's (SciPy's) convention.
    assert all(abs(float(truth[i].mid()) - want[i]) <= tol for i in range(3))

    # Exact engine: the rotation matrix of a piece, as both engines' pieces carry it.
    for matrix in (
        rotation_matrix(deg, seq),
        Segment([0, 0, 1], [1, 0, 1], deg, seq).rotation,
        pieces_rotation(deg, seq),
    ):
        assert np.allclose(matrix @ np.asarray(x), want, rtol=0.0, atol=tol)

    # Certified engine: floats and thin intervals give the same rigorous, tight enclosure.
    on_floats = rotate(x, deg, seq)
    on_thin = rotate(
        [Interval(np.array([v])) for v in x], [Interval(np.array([a])) for a in deg], seq
    )
    for i in range(3):
        for got in (on_floats[i], on_thin[i]):
            lo, hi = float(np.min(got.lo)), float(np.max(got.hi))
            assert inside(truth[i], lo, hi), (i, lo, hi, truth[i])
            assert hi - lo <= 1e-13 * (1.0 + float(np.linalg.norm(x)))
            assert abs(0.5 * (lo + hi) - want[i]) <= tol


def pieces_rotation(deg: list[float], seq: str) -> np.ndarray:
    """The rotation of a box piece of the workspace model both engines read."""
    from gough_design import DesignPlane, LegLength, Problem, Robot

    robot = Robot.from_angles([0, 120, 240], [60, 180, 300])
    problem = Problem(
        robot,
        DesignPlane((0.5, 1.5), (0.1, 0.9)),
        boxes=(Box([0, 0, 1], [0.1, 0.1, 1.1], deg, seq),),
        constraints=(LegLength(0.5, 2.0),),
    )
    (piece,) = pieces(problem)
    assert piece.euler_seq == seq and piece.euler_deg is not None
    assert piece.euler_deg.tolist() == deg
    return piece.rotation


@pytest.mark.parametrize("seq", SEQS)
@given(deg=angles, x=vectors)
@example(deg=[30.0, 90.0, -45.0], x=[1.0, -1.0, 0.5])
def test_interval_gradient_of_rotation_encloses_the_derivatives(
    seq: str, deg: list[float], x: list[float]
) -> None:
    """Angles as gradient variables over a thin box: value and derivatives enclosed."""
    box = Interval(np.array(deg)[:, None], np.array(deg)[:, None])
    seeds = Gradient.variables(box)
    got = rotate([np.array([v]) for v in x], seeds, seq)
    truth = exact(seq, deg, x)
    for i in range(3):
        assert isinstance(got[i], Gradient)
        assert inside(truth[i], got[i].v.lo[0], got[i].v.hi[0])
        for k in range(3):
            d = exact(seq, deg, x, wrt=k)[i]
            lo, hi = float(got[i].d.lo[k, 0]), float(got[i].d.hi[k, 0])
            assert inside(d, lo, hi), (i, k, lo, hi, d)
            assert hi - lo <= 1e-13 * (1.0 + float(np.linalg.norm(x)))
