"""``check`` and ``verify`` on the conditioning (issue 20's review: B1, P3, P7), against
independent truths written here: ``numpy.linalg.cond`` / the SVD of J built from the
contract's formula (rows ``[n_i, (CB_i x n_i) / length]``), dense grids of poses polished
by ``scipy.optimize``, and the sign of ``det J`` at a box's corners.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from typing import Any

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial.transform import Rotation

from gough_design import check
from gough_design.certify.conditioning_bnb import worst_condition
from gough_design.certify.verify import verify
from gough_design.load import parse_problem
from gough_design.testing.problems import robot_head

LENGTH = 0.5

# The review's flip.toml: a random six-legged robot, one box and one segment.
FLIP = """
[robot]
base_angles_deg = [40.466066937328435, 172.51073816026494, 214.08655337578028,
  217.3604491140715, 302.46077417702026, 329.56718296460696]
platform_angles_deg = [59.57906773041603, 149.30987706692957, 269.44865474415514,
  213.2612533214065, 317.8328767608091, 345.79432503257254]
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
[[box]]
min = [-0.25288848279224707, -0.3505076654749007, 0.8880617764485824]
max = [-0.15288848279224707, -0.25050766547490066, 0.9880617764485824]
euler_deg = [-15.47180189899108, 16.534194461241817, 12.081463119891353]
[[segment]]
from = [-0.25288848279224707, -0.3505076654749007, 0.8880617764485824]
to = [-0.04166441204147209, -0.09833023484148334, 1.0720531756502343]
euler_deg = [-15.47180189899108, 16.534194461241817, 12.081463119891353]
[[constraint]]
kind = "conditioning"
max = 50.5
length = 0.5
"""
FLIP_DESIGN = (1.7798444599691603, 1.1419474753553192)

BOX = (
    robot_head()
    + """
[[box]]
min = [0.3, -0.5, 0.3]
max = [0.7, -0.3, 0.5]
euler_deg = [40, 0, 0]
[[constraint]]
kind = "conditioning"
max = 50
length = 0.5
"""
)

COND = (
    robot_head((-45, 45, 75, 165, 195, 285))
    + """
[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]
[[segment]]
from = [ 0.3, -0.2, 1.1]
to   = [ 0.3,  0.3, 1.2]
euler_deg = [0, 0, 10]
[[constraint]]
kind = "conditioning"
max = 50.0
length = 0.5
"""
)


def robot(text: str) -> tuple[Any, Any, list[tuple[str, Any, Any, Any]]]:
    """Base and platform directions and the pieces, read from the TOML here."""
    d = tomllib.loads(text)
    a = np.radians(d["robot"]["base_angles_deg"])
    b = np.radians(d["robot"]["platform_angles_deg"])
    u = np.stack([np.cos(a), np.sin(a), 0 * a], 1)
    v = np.stack([np.cos(b), np.sin(b), 0 * b], 1)
    out = []
    for kind, lo, hi in (("segment", "from", "to"), ("box", "min", "max")):
        for s in d.get(kind, []):
            rot = Rotation.from_euler("xyz", s.get("euler_deg", [0, 0, 0]), degrees=True)
            out.append((kind, np.array(s[lo]), np.array(s[hi]), rot.as_matrix()))
    return u, v, out


def jac(u: Any, v: Any, R1: float, r1: float, C: Any, rot: Any) -> Any:
    CB = r1 * v @ rot.T
    AB = np.asarray(C) + CB - R1 * u
    n = AB / np.linalg.norm(AB, axis=1)[:, None]
    return np.hstack([n, np.cross(CB, n) / LENGTH])


def cond(u: Any, v: Any, R1: float, r1: float, C: Any, rot: Any) -> float:
    return float(np.linalg.cond(jac(u, v, R1, r1, C, rot)))


def true_max(text: str, R1: float, r1: float) -> float:
    """Dense grids (801 points a segment, 11^3 a box) polished by scipy."""
    u, v, pcs = robot(text)
    best = 0.0
    for kind, lo, hi, rot in pcs:
        if kind == "segment":

            def f(t: float, lo: Any = lo, hi: Any = hi, rot: Any = rot) -> float:
                return -cond(u, v, R1, r1, lo + t * (hi - lo), rot)

            g = np.linspace(0, 1, 801)
            k = int(np.argmin([f(t) for t in g]))
            r = minimize_scalar(f, bounds=(g[max(k - 1, 0)], g[min(k + 1, 800)]), method="bounded")
            best = max(best, -f(g[k]), -float(r.fun))
        else:
            pts = [np.array(p) for p in itertools.product(np.linspace(0, 1, 11), repeat=3)]

            def h(t: Any, lo: Any = lo, hi: Any = hi, rot: Any = rot) -> float:
                return -cond(u, v, R1, r1, lo + np.clip(t, 0, 1) * (hi - lo), rot)

            vals = [h(p) for p in pts]
            for k in np.argsort(vals)[:3]:
                r = minimize(h, pts[k], method="Nelder-Mead", options={"xatol": 1e-12})
                best = max(best, -float(vals[k]), -float(r.fun))
    return best


@pytest.mark.slow
def test_flip_box_is_infeasible_and_its_value_is_the_true_maximum() -> None:
    # B1: the box's corner has cond 50.58 > 50.5; main called the design feasible.
    p = parse_problem(tomllib.loads(FLIP))
    u, v, pcs = robot(FLIP)
    kind, lo, hi, rot = pcs[1]
    corner = cond(u, v, *FLIP_DESIGN, np.array([lo[0], lo[1], hi[2]]), rot)
    assert kind == "box" and corner > 50.5
    ans = check(p, *FLIP_DESIGN)
    rec = ans["constraints"][0]
    assert not ans["feasible"] and not rec["ok"]
    truth = max(true_max(FLIP, *FLIP_DESIGN), corner)
    assert rec["converged"]
    value = rec["max_condition"]
    assert value is not None and value <= truth * (1 + 1e-9)
    assert value >= truth * (1 - 1e-6)
    # choose's verdict agrees.
    c = p.constraints[0]
    assert not bool(c.feasible(p, 0, np.array([FLIP_DESIGN[0]]), np.array([FLIP_DESIGN[1]]))[0])


def test_a_box_across_a_singular_surface_is_singular() -> None:
    # B1: det J changes sign across the box's corners: J loses rank inside it.
    p = parse_problem(tomllib.loads(BOX))
    u, v, pcs = robot(BOX)
    _, lo, hi, rot = pcs[0]
    dets = [
        np.linalg.det(jac(u, v, 1.0, 0.5, lo + np.array(c) * (hi - lo), rot))
        for c in itertools.product([0, 1], repeat=3)
    ]
    assert min(dets) < 0 < max(dets)
    rec = check(p, 1.0, 0.5)["constraints"][0]
    assert rec["singular"] and rec["max_condition"] is None and not rec["ok"]


@pytest.mark.slow
def test_random_boxes_never_feasible_from_a_lower_end() -> None:
    # B1: rndb.py's recipe (a random robot, a box and a segment at one orientation).
    rng = np.random.default_rng(7)
    for _ in range(3):
        a = np.sort(rng.uniform(0, 360, 6))
        b = a + rng.uniform(-60, 60, 6)
        f = rng.uniform([-0.4, -0.4, 0.6], [0.4, 0.4, 1.3])
        t = f + rng.uniform(-0.4, 0.4, 3)
        e = rng.uniform(-20, 20, 3)
        lo = np.minimum(f, t)
        text = (
            f"[robot]\nbase_angles_deg = {a.tolist()}\nplatform_angles_deg = {b.tolist()}\n"
            "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
            f"[[box]]\nmin = {lo.tolist()}\nmax = {(lo + 0.1).tolist()}\neuler_deg = {e.tolist()}\n"
            f"[[segment]]\nfrom = {f.tolist()}\nto = {t.tolist()}\neuler_deg = {e.tolist()}\n"
            '[[constraint]]\nkind = "conditioning"\nmax = 50\nlength = 0.5\n'
        )
        R1, r1 = rng.uniform(0.2, 2), rng.uniform(0.2, 2)
        p = parse_problem(tomllib.loads(text))
        rec = check(p, R1, r1)["constraints"][0]
        truth = true_max(text, R1, r1)
        if rec["singular"]:
            continue
        value = rec["max_condition"]
        assert value is not None and value <= truth * (1 + 1e-9)
        if rec["converged"]:
            assert value >= truth * (1 - 1e-6)
        if rec["ok"]:
            assert truth <= 50 * (1 + 1e-6)


def test_verify_where_j_loses_rank_gives_a_finite_lower_end_and_no_upper() -> None:
    # P3: R1 = 0 puts every base joint at O: rank <= 3 at every pose.
    p = parse_problem(tomllib.loads(COND))
    u, v, pcs = robot(COND)
    _, lo, _, rot = pcs[0]
    s = np.linalg.svd(jac(u, v, 0.0, 1.0, lo, rot), compute_uv=False)
    assert s[-1] < 1e-12 * s[0]
    ans = verify(p, 0.0, 1.0)
    rec = ans["constraints"][0]["max_condition"]
    assert rec["upper"] is None and rec["unbounded"] and rec["singular"]
    assert rec["lower"] is not None and rec["lower"] > 1e8
    assert ans["constraints"][0]["verdict"] == "infeasible"


def test_a_maximum_at_a_segment_end_is_reported_at_the_end() -> None:
    # P7: cond along a segment monotone in lambda: the maximum is the end itself.
    p = parse_problem(tomllib.loads(COND))
    u, v, pcs = robot(COND)
    R1, r1 = 1.2, 0.7
    vals = []
    for _, lo, hi, rot in pcs:
        vals.append([cond(u, v, R1, r1, lo + t * (hi - lo), rot) for t in np.linspace(0, 1, 2001)])
    k = int(np.argmax([max(x) for x in vals]))
    j = int(np.argmax(vals[k]))
    assert j in (0, 2000)  # the truth: at an end
    w = worst_condition(p, LENGTH, np.array([R1]), np.array([r1]), rel=1e-6)
    assert int(w.target[0]) == k
    assert float(w.point[0, 2]) == (0.0 if j == 0 else 1.0)
    assert math.isclose(float(w.lower[0]), vals[k][j], rel_tol=1e-9)
