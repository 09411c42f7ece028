"""The certified sign of det J (:func:`gough_design.rank.det_sign_test`) and
``choose`` with it (issue 20's review, D2), against independent truths written here:
``numpy.linalg.det`` of J built from the contract's formula (rows ``[n_i, (CB_i x n_i)
/ length]``) on dense grids of poses (a sign change there proves a root; its smallest
``|det|`` relative to Hadamard's bound says how far from one).
"""

from __future__ import annotations

import itertools
import tomllib
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gough_design.load import parse_problem
from gough_design.rank import REGULAR, SINGULAR, UNDECIDED, det_sign_test
from gough_design.testing.problems import robot_head

SGV = (
    robot_head()
    + """
[[segment]]
from = [0.3, -0.5, 0.3]
to = [0.3, -0.3, 0.3]
euler_deg = [40, 0, 0]
[[constraint]]
kind = "leg_velocity"
max = 0.5
velocities = [[0.0, 0.0, 0.4]]
"""
)


def dets(text: str, R1: float, r1: float, n_seg: int = 2001, n_box: int = 17) -> list[Any]:
    """Per piece: det J / Hadamard's bound on a dense grid (J from the contract)."""
    d = tomllib.loads(text)
    a = np.radians(d["robot"]["base_angles_deg"])
    b = np.radians(d["robot"]["platform_angles_deg"])
    u = np.stack([np.cos(a), np.sin(a), 0 * a], 1)
    v = np.stack([np.cos(b), np.sin(b), 0 * b], 1)
    out = []
    for kind, k0, k1 in (("segment", "from", "to"), ("box", "min", "max")):
        for s in d.get(kind, []):
            rot = Rotation.from_euler("xyz", s.get("euler_deg", [0, 0, 0]), degrees=True)
            lo, hi = np.array(s[k0]), np.array(s[k1])
            if kind == "segment":
                C = lo + np.linspace(0, 1, n_seg)[:, None] * (hi - lo)
            else:
                g = np.array(list(itertools.product(np.linspace(0, 1, n_box), repeat=3)))
                C = lo + g * (hi - lo)
            CB = r1 * v @ rot.as_matrix().T  # (6, 3)
            AB = C[:, None, :] + CB[None] - R1 * u[None]
            n = AB / np.linalg.norm(AB, axis=2)[..., None]
            J = np.concatenate([n, np.cross(CB[None], n) / 0.5], axis=2)
            out.append(np.linalg.det(J) / np.prod(np.linalg.norm(J, axis=2), axis=1))
    return out


def random_problem(rng: Any) -> str:
    a = np.sort(rng.uniform(0, 360, 6))
    b = a + rng.uniform(-60, 60, 6)
    f = rng.uniform([-0.4, -0.4, 0.3], [0.4, 0.4, 1.3])
    t = f + rng.uniform(-0.4, 0.4, 3)
    e = rng.uniform(-30, 30, 3)
    lo = np.minimum(f, t)
    return (
        f"[robot]\nbase_angles_deg = {a.tolist()}\nplatform_angles_deg = {b.tolist()}\n"
        "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
        f"[[segment]]\nfrom = {f.tolist()}\nto = {t.tolist()}\neuler_deg = {e.tolist()}\n"
        f"[[box]]\nmin = {lo.tolist()}\nmax = {(lo + 0.15).tolist()}\neuler_deg = {e.tolist()}\n"
        '[[constraint]]\nkind = "leg_length"\nmin = 0.0\nmax = 10.0\n'
    )


def test_det_sign_against_dense_grids() -> None:
    rng = np.random.default_rng(20)
    seen = set()
    for _ in range(12):
        text = random_problem(rng)
        p = parse_problem(tomllib.loads(text))
        R1, r1 = rng.uniform(0.1, 2, 4), rng.uniform(0.1, 2, 4)
        verdict, covered, piece, _ = det_sign_test(p, R1, r1)
        assert covered
        for k in range(4):
            grids = dets(text, float(R1[k]), float(r1[k]), n_seg=401, n_box=9)
            change = any(g.min() < 0 < g.max() for g in grids)
            seen.add((int(verdict[k]), change))
            if change:  # a root between two grid points: never called regular
                assert verdict[k] != REGULAR
                assert verdict[k] == SINGULAR
            if verdict[k] == REGULAR:  # no root: one strict sign on every grid
                assert all(g.min() > 0 or g.max() < 0 for g in grids)
            if verdict[k] == SINGULAR:
                assert piece[k] >= 0
                assert change  # the proof is a sign change a finer grid sees too
    assert (REGULAR, False) in seen and (SINGULAR, True) in seen


def test_a_tangent_root_is_never_called_regular() -> None:
    # r1 = 0: every platform joint at C, rank <= 3 at every pose: det J = 0 everywhere.
    p = parse_problem(tomllib.loads(SGV))
    verdict, _, _, _ = det_sign_test(p, np.array([0.9]), np.array([0.0]))
    assert verdict[0] in (SINGULAR, UNDECIDED)


@pytest.mark.slow
def test_choose_with_another_objective_proposes_no_singular_robot(tmp_path: Any) -> None:
    # D2: main picked (0.85, 0.55), where det J changes sign at lambda = 0.9993.
    from gough_design.choose import choose

    p = parse_problem(tomllib.loads(SGV))
    c = choose(p, 400, objective="max:ratio_1_leg_velocity")
    R1, r1 = float(c.R1[c.best, 0]), float(c.r1[c.best, 0])
    g = dets(SGV, R1, r1, n_seg=20001)[0]
    assert g.min() > 0 or g.max() < 0  # one strict sign: regular
    # Every node with a sign change on the dense grid is flagged singular.
    flagged = np.asarray(c.singular)
    for k in range(len(c.R1)):
        g = dets(SGV, float(c.R1[k, 0]), float(c.r1[k, 0]), n_seg=401)[0]
        if g.min() < 0 < g.max():
            assert flagged[k]
    assert flagged.sum() > 0
