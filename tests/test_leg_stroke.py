"""``kind = "leg_stroke"``: max length minus min length per leg, in every engine.

The truth comes from outside the engine: the brute-force reference
(``reference.length_extremes``: sampling refined by golden-section search and
SLSQP) for fixed orientations, and dense sampling of the workspace written
here (segments with their ends, boxes with their corners, orientation ranges
with the ends of every range) with a Lipschitz bound of its error where a
proof of violation must be checked (:func:`_sampled`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from test_cli import assert_one_line_error, run

from gough_design import (
    Box,
    DesignPlane,
    LegLength,
    LegVelocity,
    Problem,
    ProblemError,
    Robot,
    Segment,
    check,
    correct_region,
    parse_problem,
)
from gough_design.certify import pave, verify
from gough_design.constraints.leg_stroke import LegStroke
from gough_design.testing import reference as ref
from gough_design.testing.strategies import problems

EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "stroke.toml"

HEX = Robot.from_angles([-15, 15, 105, 135, 225, 255], [-45, 45, 75, 165, 195, 285])
TRIPOD_PER_LEG = Robot.from_angles([0.0, 120.0, 240.0], [60.0, 180.0, 300.0], "per_leg")


def _segments_problem(bound: Any = 0.35, robot: Robot = HEX) -> Problem:
    return Problem(
        robot,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        segments=(
            Segment([-0.3, -0.2, 1.0], [0.3, -0.2, 1.1]),
            Segment([0.3, -0.2, 1.1], [0.3, 0.3, 1.2], [0.0, 0.0, 10.0]),
            Segment([0.3, 0.3, 1.2], [-0.3, 0.3, 1.0], [5.0, 0.0, -10.0]),
        ),
        constraints=(LegStroke(bound),),
    )


def _box_problem(bound: Any = 0.3, robot: Robot = HEX) -> Problem:
    return Problem(
        robot,
        DesignPlane((0.0, 1.5), (0.0, 1.5)),
        segments=(Segment([0.0, 0.0, 0.9], [0.1, 0.0, 1.3]),),
        boxes=(Box([-0.2, -0.1, 0.8], [0.1, 0.2, 1.0], [0.0, 5.0, 0.0]),),
        constraints=(LegStroke(bound),),
    )


def _range_problem(bound: float = 0.25) -> Problem:
    """A segment with a range on one Euler angle (the certified engine only)."""
    return Problem(
        Robot.from_angles([0.0, 120.0, 240.0], [60.0, 180.0, 300.0]),
        DesignPlane((0.0, 1.5), (0.0, 1.5)),
        segments=(
            Segment(
                [-0.1, 0.0, 0.9],
                [0.2, 0.1, 1.1],
                euler_range_deg=[[0.0, 0.0], [0.0, 0.0], [-20.0, 20.0]],
            ),
        ),
        constraints=(LegStroke(bound),),
    )


# --- dense sampling (the test's own truth) ------------------------------------------------


def _poses(problem: Problem, n_lam: int, n_box: int, n_ang: int) -> list[tuple[Any, ...]]:
    """Per piece: OC (M, 3), rotations (M, 3, 3), the step in lambda/box and in angle."""
    out = []
    for piece in (*problem.segments, *problem.boxes):
        rng = piece.euler_range_deg
        if rng is None:
            angles = np.asarray(piece.euler_deg, float)[None]
            step_a = 0.0
        else:
            axes = [np.linspace(lo, hi, n_ang) if hi > lo else np.array([lo]) for lo, hi in rng]
            angles = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
            step_a = max((hi - lo) / (n_ang - 1) for lo, hi in rng)
        if isinstance(piece, Segment):
            lam = np.linspace(0.0, 1.0, n_lam)
            pts = piece.start + lam[:, None] * (piece.end - piece.start)
            step_p = float(np.linalg.norm(piece.end - piece.start)) / (n_lam - 1)
        else:
            t = np.linspace(0.0, 1.0, n_box)
            grid = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
            pts = piece.lo + grid * (piece.hi - piece.lo)
            step_p = float(np.linalg.norm(piece.hi - piece.lo)) / (n_box - 1)
        rots = Rotation.from_euler(piece.euler_seq, angles, degrees=True).as_matrix()
        P = np.repeat(pts, len(rots), axis=0)
        R = np.tile(rots, (len(pts), 1, 1))
        out.append((P, R, step_p, math.radians(step_a)))
    return out


def _sampled(
    problem: Problem,
    leg: int,
    R1: float,
    r1: float,
    n_lam: int = 2001,
    n_box: int = 21,
    n_ang: int = 65,
) -> tuple[float, float]:
    """(sampled stroke, its error bound) of one leg at one design.

    The sampled stroke is a lower bound of the stroke; the stroke is at most
    the sampled one plus the error: every pose is within half a step of a
    sample, and the length is 1-Lipschitz in OC and ``r1``-Lipschitz in each
    angle (radians), so the true max (min) is at most that much above (below).
    """
    u, v = ref.joint_dirs(problem, leg)
    lo, hi, err = math.inf, -math.inf, 0.0
    for P, R, step_p, step_a in _poses(problem, n_lam, n_box, n_ang):
        AB = P + r1 * np.einsum("mij,j->mi", R, v) - R1 * u
        rho = np.linalg.norm(AB, axis=1)
        lo, hi = min(lo, float(rho.min())), max(hi, float(rho.max()))
        err = max(err, 0.5 * step_p + 1.5 * abs(r1) * step_a)
    return hi - lo, 2 * err


def _exact(problem: Problem, leg: int, R1: Any, r1: Any) -> np.ndarray:
    """The reference's stroke of one leg at designs (N,)."""
    short, long = ref.length_extremes(problem, leg, R1, r1)
    return np.asarray(long.value - short.value)


def _length_at(problem: Problem, leg: int, R1: float, r1: float, pose: dict[str, Any]) -> float:
    piece, where = ref.piece_of(problem, pose)
    X = ref.leg_vector(problem, leg, R1, r1, piece, ref.piece_point(piece, where))
    return float(np.linalg.norm(X))


# --- check ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make",
    [
        lambda: _segments_problem(0.35),
        lambda: _segments_problem([0.3, 0.35, 0.4, 0.45, 0.5, 0.55]),
        lambda: _box_problem(0.3),
        lambda: _segments_problem(0.5, TRIPOD_PER_LEG),
    ],
    ids=["segments", "per_leg_bounds", "boxes", "per_leg_planes"],
)
@pytest.mark.parametrize("design", [(1.0, 0.5), (0.2, 0.1), (1.7, 1.9)])
def test_check_is_exact(make: Any, design: tuple[float, float]) -> None:
    problem = make()
    c = problem.constraints[0]
    legs = problem.robot.legs
    R1 = [design[0] * (1 + 0.05 * k) for k in range(legs)]  # per leg (used per leg or shared)
    r1 = [design[1] * (1 - 0.03 * k) for k in range(legs)]
    if problem.robot.planes.value == "shared":
        R1, r1 = [design[0]] * legs, [design[1]] * legs
    rec = check(problem, R1, r1)["constraints"][0]
    strokes = [float(_exact(problem, k, R1[k], r1[k])[0]) for k in range(legs)]
    assert np.allclose(rec["strokes"], strokes, rtol=1e-9, atol=1e-12)
    for k in range(legs):  # nothing sampled beats the exact extremes
        s, _ = _sampled(problem, k, R1[k], r1[k])
        assert s <= rec["strokes"][k] + 1e-12
    ratio = [s / c.bound(k) for k, s in enumerate(strokes)]
    k = int(np.argmax(ratio))
    assert rec["leg"] == k + 1
    assert math.isclose(rec["max_stroke"], strokes[k], rel_tol=1e-9, abs_tol=1e-12)
    assert math.isclose(rec["max_ratio"], ratio[k], rel_tol=1e-9)
    assert rec["ok"] is all(s <= c.bound(j) for j, s in enumerate(strokes))
    assert rec["max"] == (float(c.max[0]) if c.max.size == 1 else c.max.tolist())
    # The witnesses: the lengths at the named poses are the reported extremes.
    top = _length_at(problem, k, R1[k], r1[k], rec["max_pose"])
    bottom = _length_at(problem, k, R1[k], r1[k], rec["min_pose"])
    assert math.isclose(top, rec["max_length"], rel_tol=1e-12)
    assert math.isclose(bottom, rec["min_length"], rel_tol=1e-12, abs_tol=1e-12)
    assert math.isclose(top - bottom, rec["max_stroke"], rel_tol=1e-9, abs_tol=1e-12)


@pytest.mark.slow
def test_feasible_is_vectorised() -> None:
    problem = _box_problem(0.3)
    c = problem.constraints[0]
    rng = np.random.default_rng(1)
    R1, r1 = rng.uniform(0, 1.5, 40), rng.uniform(0, 1.5, 40)
    for leg in range(problem.robot.legs):
        ok = c.feasible(problem, leg, R1, r1)
        assert ok.shape == R1.shape
        assert np.array_equal(ok, _exact(problem, leg, R1, r1) <= c.bound(leg))
    ratios = c.ratios(problem, np.repeat(R1[:5, None], 6, 1), np.repeat(r1[:5, None], 6, 1))
    exact = np.stack([_exact(problem, leg, R1[:5], r1[:5]) for leg in range(6)], 1) / 0.3
    assert np.allclose(ratios, exact, rtol=1e-9)


def test_check_on_a_trajectory(tmp_path: Path) -> None:
    (tmp_path / "path.csv").write_text("x,y,z\n0,0,1\n0.2,0,1.1\n0.2,0.3,1.0\n-0.1,0.1,0.95\n")
    problem = parse_problem(
        {
            "robot": {"base_angles_deg": [0, 120, 240], "platform_angles_deg": [60, 180, 300]},
            "plane": {"R1": [0, 1], "r1": [0, 1]},
            "trajectory": [{"file": "path.csv"}],
            "constraint": [{"kind": "leg_stroke", "max": 0.2}],
        },
        tmp_path,
    )
    rec = check(problem, 0.6, 0.3)["constraints"][0]
    for leg in range(3):
        s, _ = _sampled(problem, leg, 0.6, 0.3)
        assert s <= rec["strokes"][leg] + 1e-12
        assert math.isclose(
            rec["strokes"][leg], float(_exact(problem, leg, 0.6, 0.3)[0]), rel_tol=1e-9
        )


# --- region draws it with certified contours (tests/test_contour.py checks the answer) ----------


def test_region_is_a_certified_contour() -> None:
    region = correct_region(_segments_problem(), 1e-3)[None]
    assert region.is_valid and 0 < region.area < 4.0


# --- verify -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make", [_segments_problem, _box_problem, lambda: _segments_problem(0.5, TRIPOD_PER_LEG)]
)
def test_verify_encloses_the_exact_stroke(make: Any) -> None:
    problem = make()
    legs = problem.robot.legs
    R1, r1 = [0.9 + 0.02 * k for k in range(legs)], [0.4 - 0.01 * k for k in range(legs)]
    if problem.robot.planes.value == "shared":
        R1, r1 = [0.9] * legs, [0.4] * legs
    rec = verify(problem, R1, r1)["constraints"][0]
    for k in range(legs):
        exact = float(_exact(problem, k, R1[k], r1[k])[0])
        enc = rec["legs"][k]["stroke"]
        assert enc["lower"] <= exact <= enc["upper"]
        assert enc["width"] <= 1e-5 * max(1.0, exact)  # default eps: 1e-6 of the lengths
    exact_all = [float(_exact(problem, k, R1[k], r1[k])[0]) for k in range(legs)]
    best = rec["max_stroke"]
    assert best["lower"] <= max(exact_all) <= best["upper"]
    expected = "feasible" if max(exact_all) <= 0.35 - 1e-6 else "infeasible"
    if make is _segments_problem:
        assert rec["verdict"] == expected


def test_verify_orientation_range_witnesses_and_width() -> None:
    problem = _range_problem()
    answer = verify(problem, 0.8, 0.5, eps=1e-7)
    rec = answer["constraints"][0]
    for k in range(3):
        leg = rec["legs"][k]
        enc = leg["stroke"]
        assert enc["width"] <= 1e-7
        sampled, err = _sampled(problem, k, 0.8, 0.5)
        assert sampled <= enc["upper"]
        assert enc["lower"] <= sampled + err
        # The witnesses: the stroke between the two named poses, computed here,
        # is a lower bound of the stroke, and the enclosure is tight above it.
        top, bottom = leg["max_length"]["witness"], leg["min_length"]["witness"]
        between = _length_at_witness(problem, k, 0.8, 0.5, top) - _length_at_witness(
            problem, k, 0.8, 0.5, bottom
        )
        assert between <= enc["upper"]
        assert enc["upper"] - between <= 1e-6
    w = rec["max_stroke"]["witness"]
    assert w["value"][0] >= rec["max_stroke"]["lower"]
    assert "witness_min" in rec["max_stroke"]


def _length_at_witness(
    problem: Problem, leg: int, R1: float, r1: float, w: dict[str, Any]
) -> float:
    seg = problem.segments[w["pose"]["segment"] - 1]
    OC = seg.start + w["pose"]["lambda"] * (seg.end - seg.start)
    rot = Rotation.from_euler(w["euler_seq"], w["euler_deg"], degrees=True).as_matrix()
    u, v = ref.joint_dirs(problem, leg)
    return float(np.linalg.norm(OC + r1 * rot @ v - R1 * u))


def test_verify_per_leg_bounds_ratio() -> None:
    bounds = [0.3, 0.35, 0.4, 0.45, 0.5, 0.55]
    problem = _segments_problem(bounds)
    rec = verify(problem, 1.0, 0.5)["constraints"][0]
    exact = [float(_exact(problem, k, 1.0, 0.5)[0]) for k in range(6)]
    ratio = max(s / b for s, b in zip(exact, bounds, strict=True))
    assert rec["max_ratio"]["lower"] <= ratio <= rec["max_ratio"]["upper"]
    assert rec["max"] == bounds
    assert rec["ok"] is (ratio <= 1)


# --- pave -----------------------------------------------------------------------------------------


def _assert_paving(
    problem: Problem, eps: float, points: int = 4, n_lam: int = 2001, n_ang: int = 129
) -> None:
    """Inner boxes (centre and random points) meet the bound, outer centres violate it.

    Judged by dense sampling (:func:`_sampled`): inner where the sampled stroke
    (a lower bound) is within the bound, outer where the sampled stroke plus
    its error bound (an upper bound) is beyond it.  For fixed orientations the
    exact engine (``check``'s closed forms, another engine) must agree too.
    """
    rng = np.random.default_rng(7)
    paving = pave(problem, eps)
    c = next(k for k in problem.constraints if isinstance(k, LegStroke))
    rest = tuple(k for k in problem.constraints if not isinstance(k, LegStroke))
    others = dataclasses.replace(problem, constraints=rest) if rest else None
    fixed = all(p.euler_range_deg is None for p in (*problem.segments, *problem.boxes))
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    for key in problem.plane_keys:
        boxes = paving[key]
        area = sum((b[2] - b[0]) * (b[3] - b[1]) for b, _ in boxes)
        assert math.isclose(area, (x1 - x0) * (y1 - y0), rel_tol=1e-12)
        for box, cls in boxes:
            bx0, by0, bx1, by1 = box
            if cls == "boundary":
                assert max(bx1 - bx0, by1 - by0) <= eps
                continue
            if cls == "outer" and others is not None:
                continue  # another constraint may be the one violated
            R = np.concatenate([[0.5 * (bx0 + bx1)], rng.uniform(bx0, bx1, points)])
            r = np.concatenate([[0.5 * (by0 + by1)], rng.uniform(by0, by1, points)])
            if cls == "outer":
                R, r = R[:1], r[:1]
            for leg in ref.legs_of(problem, key):
                sampled = [
                    _sampled(problem, leg, R[i], r[i], n_lam=n_lam, n_ang=n_ang)
                    for i in range(len(R))
                ]
                if cls == "inner":
                    assert all(s <= c.bound(leg) for s, _ in sampled), (key, leg, box)
                    if fixed:
                        assert c.feasible(problem, leg, R, r).all(), (key, leg, box)
            if cls == "outer":
                legs = ref.legs_of(problem, key)
                assert any(
                    sum(_sampled(problem, leg, R[0], r[0], n_lam=n_lam, n_ang=n_ang)) > c.bound(leg)
                    for leg in legs
                ), (key, box)
                if fixed:
                    assert not all(c.feasible(problem, leg, R, r)[0] for leg in legs), (
                        key,
                        box,
                    )
            if cls == "inner" and others is not None:
                assert np.all(ref.feasible(others, key, R, r)), (key, box)


@pytest.mark.parametrize("width", [1.5, 0.3, 0.01])
def test_shifted_enclosures_hold(width: float) -> None:
    """``phi = sign (rho - g.(d - c))``: its upper bound over a box and its lower bound at
    the pose centre hold at sampled designs and poses (large boxes: the natural
    bound; small ones: the centered form)."""
    from gough_design.certify.models import Model
    from gough_design.constraints.leg_stroke import _shifted

    problem = _box_problem(0.3)
    model = Model(problem, range(6), for_pave=False)
    T = model.targets
    rng = np.random.default_rng(3)
    t = np.arange(len(T))
    lo, hi = T.box_lo.copy(), T.box_hi.copy()
    x0, y0 = rng.uniform(0, 1.5 - width, (2, len(t)))
    lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1] = x0, x0 + width, y0, y0 + width
    centre = np.stack([x0 + width / 2, y0 + width / 2], 1)
    g = rng.uniform(-2, 2, (len(t), 2))
    sigma = T.sign.copy()
    ev = model.evaluate(t, lo, hi)
    hi_phi, lo_c, _, _ = _shifted(ev, lo, hi, sigma, g, centre)
    pieces = ref.pieces(problem)
    for k in t:
        z = rng.uniform(lo[k], hi[k], (400, 8))
        mid = 0.5 * (lo[k] + hi[k])
        for pose, bound, below in ((z, hi_phi[k], True), (np.tile(mid, (400, 1)), lo_c[k], False)):
            pose = pose.copy()
            pose[:, :2] = z[:, :2]
            piece = pieces[int(T.piece[k])]
            where = pose[:, 2] if piece.kind == "segment" else pose[:, 2:5]
            OC = ref.piece_point(piece, where)
            X = ref.leg_vector(problem, int(T.leg[k]), pose[:, 0], pose[:, 1], piece, OC)
            rho = np.linalg.norm(X, axis=-1)
            phi = sigma[k] * (rho - ((pose[:, :2] - centre[k]) * g[k]).sum(axis=1))
            if below:
                assert np.all(phi <= bound), (k, float(phi.max() - bound))
            else:
                assert np.all(phi >= bound), (k, float(bound - phi.min()))


def test_reshift_bounds_the_change_of_shift() -> None:
    """A floor re-expressed under a box's new shift: ``sigma (h_old - h_new) <= _reshift``
    at sampled designs of the box."""
    from gough_design.constraints.leg_stroke import _reshift

    rng = np.random.default_rng(5)
    n, legs = 50, 3
    lo = rng.uniform(-1, 1, (n, 2))
    boxes = np.concatenate([lo, lo + rng.uniform(0.01, 0.5, (n, 2))], axis=1)
    c_new = 0.5 * (boxes[:, :2] + boxes[:, 2:])
    c_old = c_new + rng.uniform(-0.5, 0.5, (n, 2))
    g_old, g_new = rng.uniform(-2, 2, (2, n, legs, 2))
    for sigma in (1.0, -1.0):
        bound = _reshift(sigma, g_old, c_old, g_new, c_new, boxes)
        t = rng.uniform(0, 1, (200, n, 2))
        d = boxes[None, :, :2] + t * (boxes[None, :, 2:] - boxes[None, :, :2])  # (200, n, 2)
        h_old = np.einsum("nlk,snk->snl", g_old, d - c_old[None])
        h_new = np.einsum("nlk,snk->snl", g_new, d - c_new[None])
        assert np.all(sigma * (h_old - h_new) <= bound[None])


@pytest.mark.slow
def test_pave_segments() -> None:
    _assert_paving(_segments_problem(0.35), 1 / 32)


@pytest.mark.slow
def test_pave_boxes_and_per_leg_planes() -> None:
    _assert_paving(_box_problem(0.3), 1 / 16)
    _assert_paving(_segments_problem(0.45, TRIPOD_PER_LEG), 1 / 16)


@pytest.mark.slow
def test_pave_orientation_range() -> None:
    _assert_paving(_range_problem(0.25), 1 / 16, points=2, n_lam=257, n_ang=65)


def test_pave_with_another_constraint() -> None:
    problem = dataclasses.replace(
        _segments_problem(0.4),
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4], [0.3, 0.2, 0.0]]), LegStroke(0.4)),
    )
    _assert_paving(problem, 1 / 16)
    paving = pave(problem, 1 / 16)
    alone = pave(dataclasses.replace(problem, constraints=problem.constraints[:1]), 1 / 16)
    # The stroke only removes designs.
    assert paving.area(None, "inner") < alone.area(None, "inner")


def test_pave_narrows_with_eps() -> None:
    problem = _segments_problem(0.35)
    coarse, fine = pave(problem, 1 / 16), pave(problem, 1 / 64)
    assert fine.area(None, "boundary") < 0.5 * coarse.area(None, "boundary")
    assert fine.area(None, "inner") >= coarse.area(None, "inner")


def test_pave_progress_goes_forward() -> None:
    shares: list[float] = []
    pave(_segments_problem(0.35), 1 / 16, progress=lambda s, _t: shares.append(s))
    assert shares == sorted(shares)
    assert shares[-1] == 1.0


def test_boundary_boxes_of_other_constraints_become_outer() -> None:
    """A box left undecided by another constraint is outer where the stroke is clearly violated.

    ``min = 0.8`` is met with equality at the box's bottom face for a strip
    of designs, where the main pass leaves boundary boxes; the stroke is
    2-Lipschitz in ``|dR1| + |dr1|`` (unit joint directions), so a box whose
    centre's stroke exceeds the bound by twice its width sum violates it
    everywhere, and must not stay boundary (the outer test's poses include
    the exact extremes at the box's centre).
    """
    from gough_design import LegLength

    length = dataclasses.replace(_box_problem(0.5), constraints=(LegLength(min=0.8),))
    assert pave(length, 1 / 32).area(None, "boundary") > 0.01
    problem = dataclasses.replace(length, constraints=(LegLength(min=0.8), LegStroke(0.5)))
    for (bx0, by0, bx1, by1), cls in pave(problem, 1 / 32)[None]:
        if cls != "boundary":
            continue
        cx, cy = 0.5 * (bx0 + bx1), 0.5 * (by0 + by1)
        worst = max(float(_exact(problem, leg, cx, cy)[0]) for leg in range(6))
        assert worst - 0.5 <= 2 * ((bx1 - bx0) + (by1 - by0)), (bx0, by0, bx1, by1)


@st.composite
def _stroke_problems(draw: st.DrawFn) -> Problem:
    kinds = draw(st.sampled_from([(), ("leg_velocity",)]))
    base = draw(
        problems(kinds=kinds or ("leg_velocity",), boxes=draw(st.sampled_from(["none", "some"])))
    )
    legs = base.robot.legs
    (x0, x1), (y0, y1) = base.plane.R1, base.plane.r1
    centre = [float(_exact(base, leg, 0.5 * (x0 + x1), 0.5 * (y0 + y1))[0]) for leg in range(legs)]
    scale = draw(st.floats(0.6, 1.6))
    if draw(st.booleans()):
        bound: Any = max(1e-3, scale * max(centre))
    else:
        bound = [max(1e-3, scale * s) for s in centre]
    others = base.constraints if kinds else ()
    return dataclasses.replace(base, constraints=(*others, LegStroke(bound)))


@settings(max_examples=max(4, settings().max_examples // 2))
@given(_stroke_problems(), st.floats(0.05, 0.95), st.floats(0.05, 0.95))
@pytest.mark.slow
def test_random_problems(problem: Problem, fx: float, fy: float) -> None:
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    R1, r1 = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
    legs = problem.robot.legs
    c = problem.constraints[-1]
    exact = [float(_exact(problem, leg, R1, r1)[0]) for leg in range(legs)]
    rec = check(problem, R1, r1)["constraints"][-1]
    assert np.allclose(rec["strokes"], exact, rtol=1e-9, atol=1e-12)
    enc = verify(problem, R1, r1)["constraints"][-1]
    for leg in range(legs):
        e = enc["legs"][leg]["stroke"]
        assert e["lower"] - 1e-12 <= exact[leg] <= e["upper"] + 1e-12
    assert isinstance(c, LegStroke)
    _assert_paving(problem, max(x1 - x0, y1 - y0) / 8, points=2)


# --- bad input ------------------------------------------------------------------------------------

_TOML = """\
[robot]
base_angles_deg     = [0, 120, 240]
platform_angles_deg = [60, 180, 300]
{robot_extra}
[plane]
R1 = [0.0, 1.0]
r1 = [0.0, 1.0]

[[segment]]
from = [0.0, 0.0, 1.0]
to   = [0.2, 0.1, 1.2]

[[constraint]]
kind = "leg_stroke"
{constraint}
"""


@pytest.mark.parametrize(
    ("constraint", "needles"),
    [
        ("max = 0", ["constraint[1].max", "> 0"]),
        ("max = -0.2", ["constraint[1].max", "> 0"]),
        ('max = "0.3"', ["constraint[1].max", "expected a number"]),
        ("max = true", ["constraint[1].max", "expected a number"]),
        ("max = nan", ["constraint[1].max", "NaN"]),
        ("max = inf", ["constraint[1].max", "infinite"]),
        ("max = []", ["constraint[1].max", "at least one"]),
        ("max = [0.1, 0.2]", ["constraint[1].max", "2 bounds for 3 legs"]),
        ("max = [0.1, 0.2, 0]", ["constraint[1].max[3]", "> 0"]),
        ("", ["constraint[1].max", "missing"]),
        ("max = 0.3\nmin = 0.1", ["constraint[1].min", "unknown key"]),
    ],
)
def test_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], constraint: str, needles: list[str]
) -> None:
    path = tmp_path / "p.toml"
    path.write_text(_TOML.format(robot_extra="", constraint=constraint))
    status, out, err = run(capsys, "check", path, "--R1", "0.5", "--r1", "0.5")
    assert status == 2 and out == ""
    assert_one_line_error(err, *needles)


def test_sliding_robot_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    extra = 'kind = "sliding"\nleg_length = 1.2\nrail_dirs = [[0, 0, 1], [0, 0, 1], [0, 0, 1]]\n'
    path = tmp_path / "p.toml"
    path.write_text(_TOML.format(robot_extra=extra, constraint="max = 0.3"))
    status, _, err = run(capsys, "verify", path, "--R1", "0.5", "--r1", "0.5")
    assert status == 2
    assert_one_line_error(err, "constraint[1].kind", "rail_stroke")


@pytest.mark.parametrize("command", ["region", "plot"])
def test_region_and_plot_take_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    path = tmp_path / "p.toml"
    path.write_text(_TOML.format(robot_extra="", constraint="max = 0.3"))
    out = tmp_path / ("r.geojson" if command == "region" else "r.png")
    status, _, err = run(capsys, command, path, "-o", out, "--tolerance", "1e-3")
    assert status == 0, err
    assert out.exists()
    if command == "region":
        fc = json.loads(out.read_text())
        assert fc["features"][0]["properties"]["method"] == "certified contour"


@pytest.mark.slow
def test_tightest_takes_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """tightest on another constraint with a stroke beside it, and on the stroke itself."""
    path = tmp_path / "p.toml"
    text = _TOML.format(robot_extra="", constraint="max = 0.3")
    path.write_text(text + '\n[[constraint]]\nkind = "leg_length"\nmax = 2.0\n')
    for k in ("1", "2"):
        status, out, err = run(capsys, "tightest", path, "--constraint", k)
        assert status == 0, err
        assert "smallest maximum" in out


@pytest.mark.slow
@pytest.mark.parametrize(
    "make",
    [lambda: _segments_problem(0.35), lambda: _segments_problem(0.5, TRIPOD_PER_LEG)],
    ids=["shared", "per_leg_planes"],
)
def test_choose_keeps_the_nodes_where_the_stroke_holds(make: Any) -> None:
    """choose: the stroke is drawn in the region (certified contours); every node meets it
    by the reference's closed forms, and the margin is at most the distance to the nearest
    grid node where it fails (here the reference's own verdict on a grid)."""
    from gough_design.choose import choose

    p = dataclasses.replace(make(), constraints=(*make().constraints, LegLength(max=2.2)))
    c = choose(p, nodes=300, objective="base_radius")
    bound = p.constraints[0].max
    legs = p.robot.legs
    for leg in range(legs):
        b = float(bound[leg] if bound.size > 1 else bound[0])
        assert (_exact(p, leg, c.R1[:, leg], c.r1[:, leg]) <= b * (1 + 1e-12)).all()
    assert c.check["feasible"]
    ratio = c.columns["ratio_1_leg_stroke"]
    want = np.max(
        [_exact(p, k, c.R1[:, k], c.r1[:, k]) / float(bound[0]) for k in range(legs)], axis=0
    )
    np.testing.assert_allclose(ratio, want, rtol=1e-9)
    if c.shared:
        # A grid node where the reference says the stroke fails bounds every margin.
        g = np.linspace(0.0, 2.0, 81)
        gx, gy = (a.ravel() for a in np.meshgrid(g, g))
        fails = np.any([_exact(p, k, gx, gy) > float(bound[0]) for k in range(legs)], axis=0)
        inside = LegLength(max=2.2).feasible(p, 0, gx, gy)
        assert (fails & inside).any()
        bad = np.column_stack([gx, gy])[fails]
        nodes = np.column_stack([c.R1[:, 0], c.r1[:, 0]])
        nearest = np.min(np.linalg.norm(nodes[:, None] - bad[None], axis=2), axis=1)
        # The margin is the distance to the drawn region's boundary, stroke included:
        # never beyond a design where the stroke fails (to the region's tolerance).
        assert (c.columns["margin"] <= nearest + 1e-6 * 2.0 * np.sqrt(2)).all()


def test_python_api_bound_count() -> None:
    with pytest.raises(ProblemError, match=r"constraint\[1\]\.max: 2 bounds for 6 legs"):
        _segments_problem([0.3, 0.4])
    with pytest.raises(ProblemError, match="max"):
        LegStroke(0.0)


def test_example_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "check", EXAMPLE, "--R1", "1.0", "--r1", "0.5")
    assert status == 0 and "leg_stroke" in out and "longest" in out
    status, out, _ = run(capsys, "verify", EXAMPLE, "--R1", "1.0", "--r1", "0.5")
    assert status == 0 and "max_stroke" in out
    status, _, err = run(capsys, "pave", EXAMPLE, "--eps", "0.05", "-o", tmp_path / "p.geojson")
    assert status == 0 and (tmp_path / "p.geojson").exists()


def test_report_table_row_gives_the_stroke_and_its_bound() -> None:
    """choose's report.html: the stroke's row says its worst value, bound and ratio
    (the reference's closed forms), not a dump of the record."""
    from gough_design.report import check_rows

    p = _segments_problem(0.35)
    rows = check_rows(p, check(p, 1.0, 0.5))
    (row,) = rows
    worst = max(float(_exact(p, leg, np.array([1.0]), np.array([0.5]))[0]) for leg in range(6))
    assert row["quantity"].startswith("leg stroke")
    assert float(row["worst"]) == pytest.approx(worst, rel=1e-5)
    assert (row["bound"], row["ok"]) == ("0.35", "yes" if worst <= 0.35 else "NO")
    assert float(row["ratio"]) == pytest.approx(worst / 0.35, rel=1e-5)
    assert row["witness"].startswith("leg ") and "longest" in row["witness"]
