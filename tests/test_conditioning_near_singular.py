"""The conditioning's branch and bound close to a singular pose, against independent
truths written here.

``check`` of a box of positions where ``J`` is near rank loss (cond 150-560) hit its
item cap after 10-13 s, unconverged, its value below the corner's maximum.  The
bounds it needs there: :func:`~gough_design.certify.conditioning_bnb._cluster_lower`
(the small singular values' block and its Schur complement), checked against
``numpy.linalg.svd`` of ``J + sum_k dx_k D_k`` at every vertex and at random points of
the box; the search's cuts, checked to tile their boxes; and the value, checked
against ``numpy.linalg.cond`` of J (rows ``[n_i, (CB_i x n_i) / length]``) on a dense
grid of the box refined by ``scipy.optimize.minimize`` from its best point.
"""

from __future__ import annotations

import itertools
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from gough_design.certify.conditioning_bnb import (
    CUT_EACH,
    _best_first,
    _cluster_lower,
    _cut_all,
    worst_condition,
)
from gough_design.certify.coupled import frame
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem
from gough_design.problem import Problem
from gough_design.testing.strategies import examples

LENGTH = 0.5


def box_problem(lo: list[float], hi: list[float]) -> Problem:
    head = DEMO_TOML.split("[[segment]]")[0]
    text = (
        head
        + f"[[box]]\nmin = {lo}\nmax = {hi}\n"
        + f'[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = {LENGTH}\n'
    )
    return parse_problem(tomllib.loads(text))


def cond_of(p: Problem, R1: float, r1: float, P: np.ndarray) -> np.ndarray:
    """cond_2(J) at positions P (n, 3), the box's orientation the identity."""
    A = R1 * p.robot.base_dirs
    CB = r1 * p.robot.platform_dirs
    AB = P[:, None, :] + CB[None] - A[None]
    n = AB / np.linalg.norm(AB, axis=2, keepdims=True)
    J = np.concatenate([n, np.cross(np.broadcast_to(CB, n.shape), n) / LENGTH], axis=2)
    s = np.linalg.svd(J, compute_uv=False)
    out: np.ndarray = s[:, 0] / s[:, -1]
    return out


def dense_max(p: Problem, R1: float, r1: float, lo: np.ndarray, hi: np.ndarray) -> float:
    """A 21^3 grid, then a bounded minimiser from its best point."""
    t = np.linspace(0.0, 1.0, 21)
    grid = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
    P = lo + grid * (hi - lo)
    c = cond_of(p, R1, r1, P)
    x0 = P[int(np.argmax(c))]
    res = minimize(
        lambda x: -float(cond_of(p, R1, r1, x[None])[0]),
        x0,
        bounds=list(zip(lo, hi, strict=True)),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    return max(float(c.max()), -float(res.fun))


def near_singular(rng: np.random.Generator, tiny: float) -> np.ndarray:
    """A 6 x 6 matrix with singular values about 3, 2.5, 2, 1, tiny and tiny (a pair)."""
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    s = np.array([3.0, 2.5, 2.0, 1.0, tiny * 1.05, tiny])
    out: np.ndarray = U @ np.diag(s) @ V.T
    return out


@settings(max_examples=examples(40), deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    tiny=st.sampled_from([1e-1, 1e-2, 1e-3]),
    rad=st.sampled_from([1e-1, 1e-2, 1e-3, 1e-4]),
    n_vert=st.integers(1, 3),
    n_other=st.integers(0, 2),
)
@pytest.mark.slow
def test_cluster_lower_is_below_the_least_singular_value_on_the_box(
    seed: int, tiny: float, rad: float, n_vert: int, n_other: int
) -> None:
    rng = np.random.default_rng(seed)
    J = near_singular(rng, tiny)[None]
    D = [rng.normal(size=(1, 6, 6)) for _ in range(n_vert + n_other)]
    r = [np.array([rad * rng.uniform(0.2, 1.0)]) for _ in D]
    U, s, Vt = np.linalg.svd(J)
    frob = np.sqrt(np.sum(J * J, axis=(1, 2)))
    low = _cluster_lower(J, frob, (U, s, Vt), D[:n_vert], r[:n_vert], D[n_vert:], r[n_vert:])[0]
    # The truth: sigma_n of J + sum dx_k D_k at every vertex and 400 random points.
    pts = [np.array(v) for v in itertools.product((-1.0, 1.0), repeat=len(D))]
    pts += list(rng.uniform(-1.0, 1.0, size=(400, len(D))))
    least = min(
        float(
            np.linalg.svd(
                J[0] + sum(x * rk[0] * Dk[0] for x, rk, Dk in zip(dx, r, D, strict=True))
            )[1][-1]
        )
        for dx in pts
    )
    assert 0.0 <= low <= least * (1 + 1e-12) + 1e-300
    if rad * 6 * 3 < 0.2 * tiny:
        # A box small beside sigma_n: the bound is first order, not Weyl's (which
        # loses ||E|| ~ sum r_k ||D_k|| at once).
        assert (
            low
            >= least
            - 4
            * sum(float(rk[0]) * np.linalg.norm(Dk[0], 2) for rk, Dk in zip(r, D, strict=True))
            * 0.5
        )


def test_cut_all_tiles_boxes_and_segments() -> None:
    p = box_problem([-0.05, -0.05, 1.05], [0.05, 0.05, 1.15])
    fr = frame(p)
    lo = np.array([[-0.05, -0.05, 1.05], [0.0, 0.01, 1.1], [-0.02, 0.0, 1.07]])
    hi = np.array([[0.05, 0.05, 1.15], [0.02, 0.01, 1.12], [-0.02, 0.0, 1.07]])
    piece = np.zeros(3, np.int64)
    pc, clo, chi, parent = _cut_all(fr, piece, lo, hi)
    # A full box: 8 octants; a face (one coordinate thin): 4; a point: itself.
    assert np.bincount(parent, minlength=3).tolist() == [8, 4, 1]
    for k in range(3):
        mine = parent == k
        assert np.all(clo[mine] >= lo[k]) and np.all(chi[mine] <= hi[k])
        vol = np.prod(np.where(hi[k] > lo[k], chi[mine] - clo[mine], 1.0), axis=1).sum()
        assert vol == pytest.approx(np.prod(np.where(hi[k] > lo[k], hi[k] - lo[k], 1.0)))
        # Children pairwise disjoint in their interiors: their centres are distinct.
        centres = np.round(0.5 * (clo[mine] + chi[mine]), 12)
        assert len(np.unique(centres, axis=0)) == int(mine.sum())


@settings(max_examples=examples(50), deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 6))
def test_best_first_keeps_each_designs_best(seed: int, designs: int) -> None:
    rng = np.random.default_rng(seed)
    n = 3000
    owner = rng.integers(0, designs, n)
    up = rng.uniform(1.0, 2.0, n)
    up[rng.uniform(size=n) < 0.05] = np.nan
    cv = up - rng.uniform(0.0, 0.5, n)
    L = np.full(designs, 1.0)
    cut = rng.uniform(size=n) < 0.9
    chosen = _best_first(owner, up, cv, L, cut)
    assert not np.any(chosen & ~cut)
    for d in range(designs):
        mine = np.flatnonzero(cut & (owner == d))
        if not len(mine):
            continue
        key = np.where(np.isnan(up[mine]), np.inf, up[mine])
        top = mine[np.argsort(-key, kind="stable")[:CUT_EACH]]
        assert chosen[top].all()


@pytest.mark.slow
@pytest.mark.parametrize(("R1", "r1"), [(0.02, 0.5), (1.0, 0.01)])
def test_check_of_a_box_near_a_singular_pose_converges_to_the_maximum(R1: float, r1: float) -> None:
    lo, hi = np.array([-0.05, -0.05, 1.05]), np.array([0.05, 0.05, 1.15])
    p = box_problem(lo.tolist(), hi.tolist())
    w = worst_condition(p, LENGTH, np.array([R1]), np.array([r1]), rel=1e-7)
    truth = dense_max(p, R1, r1, lo, hi)
    assert truth > 100  # near a singular pose
    assert bool(w.converged[0])
    assert w.lower[0] <= truth * (1 + 1e-12)
    assert w.upper[0] >= truth * (1 - 1e-12)
    assert w.upper[0] - w.lower[0] <= 1e-7 * w.lower[0] * (1 + 1e-9)
    # The witness is a pose of the box whose value is the lower end.
    x = w.point[0, 2:5]
    assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
    assert float(cond_of(p, R1, r1, x[None])[0]) >= w.lower[0] * (1 - 1e-9)
