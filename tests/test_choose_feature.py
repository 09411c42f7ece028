"""choose's features (:mod:`gough_design.choose.feature`, :mod:`gough_design.features`,
:mod:`gough_design.pruned`) against independent computations written here."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import event, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from test_relevance import walk_problems

from gough_design import (
    Box,
    DesignPlane,
    LegLength,
    LegVelocity,
    Problem,
    Robot,
    Segment,
    correct_region,
    demo_problem,
)
from gough_design.choose import choose, design_nodes
from gough_design.choose_settings import ChooseSettings
from gough_design.features import inverse_jacobian_rows, sampled_features, stroke
from gough_design.testing.strategies import problems as random_problems

ROBOT = Robot.from_angles([-15, 15, 105, 135, 225, 255], [-45, 45, 75, 165, 195, 285])


def _rho(robot: Robot, R1: float, r1: float, P: np.ndarray, Rot: np.ndarray) -> np.ndarray:
    """Inverse kinematics from the contract: |OC + Rot r1 v - R1 u| per leg."""
    return np.linalg.norm(P + (Rot @ (r1 * robot.platform_dirs).T).T - R1 * robot.base_dirs, axis=1)


def _fd_jacobian(robot: Robot, R1: float, r1: float, P: np.ndarray, Rot: np.ndarray) -> np.ndarray:
    """d rho / d(translation, rotation vector about C in the base frame), central differences."""
    h = 1e-6
    J = np.zeros((robot.legs, 6))
    for k in range(3):
        e = np.eye(3)[k] * h
        J[:, k] = (_rho(robot, R1, r1, P + e, Rot) - _rho(robot, R1, r1, P - e, Rot)) / (2 * h)
        turn = Rotation.from_rotvec(e).as_matrix()
        back = Rotation.from_rotvec(-e).as_matrix()
        J[:, 3 + k] = (_rho(robot, R1, r1, P, turn @ Rot) - _rho(robot, R1, r1, P, back @ Rot)) / (
            2 * h
        )
    return J


def test_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        R1, r1 = rng.uniform(0.3, 2.0, 2)
        P = rng.uniform(-0.3, 0.3, 3) + [0, 0, 1.0]
        Rot = Rotation.from_euler("xyz", rng.uniform(-20, 20, 3), degrees=True).as_matrix()
        J, _ = inverse_jacobian_rows(
            demo_problem(), np.full((1, 6), R1), np.full((1, 6), r1), P[None], Rot[None]
        )
        np.testing.assert_allclose(J[0, 0], _fd_jacobian(ROBOT, R1, r1, P, Rot), atol=1e-8)


def _one_segment(settings: ChooseSettings) -> Problem:
    return Problem(
        ROBOT,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        (Segment([-0.2, 0.1, 1.0], [0.3, -0.1, 1.2], euler_deg=[5, -3, 10]),),
        constraints=(LegVelocity(max=0.5, velocities=[[0.0, 0.0, 0.3]]),),
        choose=settings,
    )


def test_force_accuracy_conditioning_against_statics_at_each_pose() -> None:
    wrenches = np.array([[0.0, 0.0, -100.0, 0.0, 0.0, 0.0], [20.0, -5.0, 0.0, 1.0, 0.0, 3.0]])
    settings = ChooseSettings(
        characteristic_length=0.4, leg_length_error=1e-3, wrenches=wrenches, segment_samples=7
    )
    p = _one_segment(settings)
    designs = np.array([[1.6, 0.5], [1.2, 0.9], [1.9, 0.2]])
    out = sampled_features(p, designs[:, 0], designs[:, 1], settings)
    seg = p.segments[0]
    Rot = Rotation.from_euler("xyz", [5, -3, 10], degrees=True).as_matrix()
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
    for k, (R1, r1) in enumerate(designs):
        forces, errors, conds = [], [], []
        for lam in np.linspace(0, 1, 7):
            P = seg.start + lam * (seg.end - seg.start)
            J = _fd_jacobian(ROBOT, R1, r1, P, Rot)
            # Statics: the leg forces f along the legs balance the wrench, J^T f = w.
            forces.append(max(np.abs(np.linalg.solve(J.T, w)).max() for w in wrenches))
            dp = np.linalg.solve(J, 1e-3 * signs.T)[:3]  # every vertex of the error box
            errors.append(np.linalg.norm(dp, axis=0).max())
            conds.append(np.linalg.cond(J * [1, 1, 1, 1 / 0.4, 1 / 0.4, 1 / 0.4]))
        assert out["force"][k] == pytest.approx(max(forces), rel=1e-5)
        assert out["accuracy"][k] == pytest.approx(max(errors), rel=1e-5)
        assert out["conditioning"][k] == pytest.approx(max(conds), rel=1e-5)
        assert out["force_pose"][k] == int(np.argmax(forces))


def test_stroke_by_dense_sampling() -> None:
    p = Problem(
        ROBOT,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        (
            Segment([-0.3, -0.2, 1.0], [0.3, -0.2, 1.1]),
            Segment([0.3, -0.2, 1.1], [0.3, 0.3, 1.2], euler_deg=[0, 0, 10]),
        ),
        (Box([-0.1, -0.1, 0.9], [0.1, 0.05, 1.0], euler_deg=[4, 0, 0]),),
        constraints=(LegLength(max=5.0),),
    )
    designs = np.array([[1.5, 0.4], [0.2, 1.3], [1.0, 1.0]])
    got = stroke(p, designs[:, 0], designs[:, 1])
    lam = np.linspace(0, 1, 2001)
    t = np.linspace(0, 1, 41)
    grid = np.stack(np.meshgrid(t, t, t, indexing="ij"), -1).reshape(-1, 3)
    for k, (R1, r1) in enumerate(designs):
        lengths = []
        for seg in p.segments:
            Rot = Rotation.from_euler("xyz", seg.euler_deg, degrees=True).as_matrix()
            for P in seg.start + lam[:, None] * (seg.end - seg.start):
                lengths.append(_rho(ROBOT, R1, r1, P, Rot))
        box = p.boxes[0]
        Rot = Rotation.from_euler("xyz", box.euler_deg, degrees=True).as_matrix()
        pts = box.lo + grid * (box.hi - box.lo)
        W = (Rot @ (r1 * ROBOT.platform_dirs).T).T
        box_l = np.linalg.norm(pts[:, None] + W[None] - R1 * ROBOT.base_dirs[None], axis=-1)
        L = np.vstack([np.array(lengths), box_l])
        sampled = (L.max(0) - L.min(0)).max()
        # Sampling can only see a smaller stroke, and is dense enough to be close.
        assert got[k] >= sampled - 1e-12
        assert got[k] - sampled < 5e-3


@given(
    problem=random_problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="some"),
    data=st.data(),
)
@pytest.mark.slow
def test_worst_case_agrees_with_the_reference_evaluator(problem: Problem, data: st.DataObject):
    """WorstCase (all legs and pieces stacked) against tests/reference.py's brute force."""
    from gough_design.features import WorstCase
    from gough_design.testing import reference as ref

    x0, y0, x1, y1 = problem.plane.bounds
    R1 = data.draw(st.floats(x0, x1))
    r1 = data.draw(st.floats(y0, y1))
    legs = problem.robot.legs
    for c in problem.constraints:
        w = WorstCase(c, problem)
        for leg in range(legs):
            if c.kind == "leg_velocity":
                got = w.values(np.full((1, legs), R1), np.full((1, legs), r1))[0, leg]
                want = ref.worst_speed(c, problem, leg, R1, r1).value[0]
            elif c.kind == "joint_angle":
                got = w.values(np.full((1, legs), R1), np.full((1, legs), r1))[0, leg]
                want = ref.worst_angle(c, problem, leg, R1, r1).value[0]
            else:
                lo, hi = w.lengths(np.full((1, legs), R1), np.full((1, legs), r1))
                got, want = hi[0, leg], ref.length_extremes(problem, leg, R1, r1)[1].value[0]
            assert got == pytest.approx(want, rel=1e-7, abs=1e-9)


_SOME_LEGS = random_problems(kinds=("leg_length",), boxes="some", max_legs=7)


@given(
    # Half of them with six or seven legs: the features are finite there.
    problem=st.one_of(_SOME_LEGS.filter(lambda p: p.robot.legs >= 6), _SOME_LEGS),
    samples=st.integers(2, 5),
    chained=st.booleans(),
    data=st.data(),
)
def test_equal_poses_computed_once_give_the_full_answer(
    problem: Problem, samples: int, chained: bool, data: st.DataObject
) -> None:
    """sampled_features over distinct poses only, and (conditioning alone) decomposing only
    the poses the eigenvalue screen keeps: the very values and poses of every pose."""
    import dataclasses

    if chained and problem.segments:
        # A path whose segments share their ends, and one move repeated.
        s = problem.segments[0]
        back = Segment(s.end, s.start, euler_deg=s.euler_deg, euler_seq=s.euler_seq)
        problem = dataclasses.replace(problem, segments=(*problem.segments, back, s))
    # Conditioning alone goes through the eigenvalue screen; with the others, not.
    extras = data.draw(st.booleans())
    settings = ChooseSettings(
        segment_samples=samples,
        box_samples=2,
        leg_length_error=1e-3 if extras else None,
        wrenches=[[0.0, 0.0, -10.0, 0.0, 1.0, 0.0]] if extras else [],
        characteristic_length=data.draw(st.sampled_from([None, 0.7])),
    )
    legs = problem.robot.legs
    event(f"six legs or more: {legs >= 6}; screened: {not extras}")
    x0, y0, x1, y1 = problem.plane.bounds
    n = data.draw(st.integers(1, 70))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
    R1 = rng.uniform(x0, x1, (n, legs))
    r1 = rng.uniform(y0, y1, (n, legs))
    if data.draw(st.booleans()):
        R1, r1 = R1[:, 0], r1[:, 0]
    a = sampled_features(problem, R1, r1, settings)
    b = sampled_features(problem, R1, r1, settings, dedupe=False, screen=False)
    for k in ("conditioning", "accuracy", "force") if extras else ("conditioning",):
        np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_array_equal(a[k + "_pose"], b[k + "_pose"])
    if legs >= 6:
        # Every value is the feature at the pose named (statics, written here).
        poses = a["poses"]
        R1m = np.broadcast_to(np.asarray(R1).reshape(n, -1), (n, legs))
        r1m = np.broadcast_to(np.asarray(r1).reshape(n, -1), (n, legs))
        for j in range(min(n, 5)):
            k = a["conditioning_pose"][j]
            J, CB = inverse_jacobian_rows(problem, R1m[j : j + 1], r1m[j : j + 1],
                                          poses.P[k : k + 1], poses.Rot[k : k + 1])  # fmt: skip
            L = 0.7 if settings.characteristic_length else np.abs(r1m[j]).mean()
            Js = J[0, 0] * np.r_[np.ones(3), np.full(3, 1 / L)]
            s = np.linalg.svd(Js, compute_uv=False)
            if s[-1] > 1e-9 * s[0]:
                assert a["conditioning"][j] == pytest.approx(s[0] / s[-1], rel=1e-9)


def test_a_new_kind_needs_no_edit_in_choose(monkeypatch: pytest.MonkeyPatch) -> None:
    """A kind unknown to features.py: its ratio column comes from its own check record."""
    import dataclasses
    from collections.abc import Sequence
    from typing import ClassVar

    from gough_design.constraints import Constraint
    from gough_design.report import check_rows
    from gough_design.spans import Carrier

    @dataclasses.dataclass(frozen=True, eq=False)
    class Reach(Constraint):
        kind: ClassVar[str] = "reach"
        keys: ClassVar[frozenset[str]] = frozenset({"kind", "limit"})
        limit: float = 3.0

        @classmethod
        def from_table(cls, table: object, where: str, legs: int) -> Reach:
            raise NotImplementedError  # built in the test, never read from a file

        def carriers(self, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
            circle = np.diag([1.0, 1.0, -(self.limit**2)])  # R1^2 + r1^2 = limit^2
            return [[Carrier(circle)] for _ in legs]

        def feasible(
            self, problem: Problem, leg: int, R1: np.ndarray, r1: np.ndarray
        ) -> np.ndarray:
            return np.hypot(R1, r1) <= self.limit

        def report(self, problem: Problem, R1: np.ndarray, r1: np.ndarray) -> dict:  # type: ignore[override]
            value = float(np.max(np.hypot(R1, r1)))
            return {
                "kind": "reach",
                "ok": value <= self.limit,
                "reach": value,
                "ratio": value / self.limit,
            }

    p = demo_problem()
    p = dataclasses.replace(p, constraints=(*p.constraints, Reach()))
    regions = correct_region(demo_problem())
    c = choose(p, nodes=80, regions=regions, objective="ratio_2_reach")
    want = np.hypot(c.R1[:, 0], c.r1[:, 0]) / 3.0
    np.testing.assert_allclose(c.columns["ratio_2_reach"], want, rtol=1e-15)
    ok = c.eligible
    assert c.best == np.flatnonzero(ok)[np.argmin(want[ok])]
    row = check_rows(p, c.check)[-1]
    assert (row["kind"], row["ratio"]) == ("reach", f"{want[c.best]:.6g}")
    assert row["witness"].startswith("reach = ")


@pytest.mark.parametrize("length", [None, 0.05])
def test_screen_keeps_the_full_answer_on_the_demo_rectangle(length: float | None) -> None:
    """Over the whole rectangle (upright legs, r1 = 0 where the scaling vanishes, near
    singular designs), screened and unscreened conditioning agree exactly."""
    p = demo_problem()
    settings = ChooseSettings(segment_samples=21, characteristic_length=length)
    gx, gy = np.meshgrid(np.linspace(0.0, 2.0, 23), np.linspace(0.0, 2.0, 23))
    R1, r1 = gx.ravel(), gy.ravel()
    a = sampled_features(p, R1, r1, settings)
    b = sampled_features(p, R1, r1, settings, dedupe=False, screen=False)
    np.testing.assert_array_equal(a["conditioning"], b["conditioning"])
    np.testing.assert_array_equal(a["conditioning_pose"], b["conditioning_pose"])
    assert np.isinf(b["conditioning"]).any() and np.isfinite(b["conditioning"]).any()
    assert (b["conditioning"][np.isfinite(b["conditioning"])] > 20).any()


def _brute_worst(problem: Problem, R1: np.ndarray, r1: np.ndarray) -> dict[str, np.ndarray]:
    """Per design (N,) and leg: every move's exact extremes, from the contract's formulas.

    On a segment ``X(lambda) = X0 + lambda d`` (``X0 = P0 + r1 Rot v - R1 u``): the length is
    largest at an end and smallest at an end or at the foot of the perpendicular; the cosine
    ``X.a / |X|`` is extreme at an end or where its derivative's numerator, linear in lambda,
    ``(d.a |X0|^2 - X0.a X0.d) + lambda (d.a X0.d - X0.a |d|^2)``, vanishes.
    """
    legs = problem.robot.legs
    N = len(R1)
    lo = np.full((N, legs), np.inf)
    hi = np.full((N, legs), -np.inf)
    speed = np.zeros((N, legs))
    c = problem.constraints[0]
    assert isinstance(c, LegVelocity)
    dirs = zip(problem.robot.base_dirs, problem.robot.platform_dirs, strict=True)
    for k, (u, v) in enumerate(dirs):
        for s in problem.segments:
            X0 = s.start + r1[:, None] * (s.rotation @ v) - R1[:, None] * u
            d = s.end - s.start
            foot = np.clip(-(X0 @ d) / (d @ d), 0, 1)
            for lam in (np.zeros(N), np.ones(N), foot):
                L = np.linalg.norm(X0 + lam[:, None] * d, axis=1)
                lo[:, k] = np.minimum(lo[:, k], L)
                hi[:, k] = np.maximum(hi[:, k], L)
            axes = [(a / np.linalg.norm(a), np.linalg.norm(a)) for a in c.velocities]
            if s.speed:
                axes.append((d / np.linalg.norm(d), s.speed))
            for a, scale in axes:
                x0a, x0d, x0x0, da, dd = X0 @ a, X0 @ d, np.sum(X0 * X0, 1), d @ a, d @ d
                c0, c1 = da * x0x0 - x0a * x0d, da * x0d - x0a * dd
                with np.errstate(divide="ignore", invalid="ignore"):
                    crit = np.where(c1 != 0, -c0 / c1, 0.0)
                crit = np.where((crit > 0) & (crit < 1), crit, 0.0)
                for lam in (np.zeros(N), np.ones(N), crit):
                    X = X0 + lam[:, None] * d
                    g = (X @ a) / np.linalg.norm(X, axis=1)
                    speed[:, k] = np.maximum(speed[:, k], scale * np.abs(g))
    return {"lo": lo, "hi": hi, "speed": speed}


@pytest.mark.slow
def test_pruned_exact_features_are_every_moves_worst() -> None:
    """The exact features, computed on the moves proved to be able to set each
    node's value only, are those of every move: against a brute force over every move written
    here (to rounding) and the unpruned closed forms over every row (to the bit), at random
    designs, a grid's nodes and choose's own columns."""
    from test_relevance import smooth_walk

    from gough_design import JointAngle
    from gough_design.features import WorstCase
    from gough_design.pruned import pruned_lengths, pruned_ratios

    n = 300
    pts, euler = smooth_walk(n, seed=4)
    speeds = np.where(np.arange(n) % 7 == 0, 0.3, 0.05)
    p = dataclasses.replace(
        demo_problem(),
        segments=tuple(
            Segment(pts[k], pts[k + 1], euler[k], speed=float(speeds[k])) for k in range(n)
        ),
        constraints=(
            LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True),
            LegLength(min=0.9, max=1.8),
            JointAngle("platform", [0.1, 0.0, 1.0], 40.0),
        ),
    )
    rng = np.random.default_rng(5)
    R1, r1 = rng.uniform(0.2, 2.0, 400), rng.uniform(0.05, 2.0, 400)
    grid = design_nodes(shapely.box(0.2, 0.05, 2.0, 2.0), 400)
    truth_at = {"random": _brute_worst(p, R1, r1), "grid": _brute_worst(p, *grid.T)}
    for name, (x, y) in {"random": (R1, r1), "grid": tuple(grid.T)}.items():
        X, Y = np.repeat(x[:, None], 6, 1), np.repeat(y[:, None], 6, 1)
        truth = truth_at[name]
        wl = WorstCase(LegLength(max=1.0), p)
        lo, hi = pruned_lengths(wl, x, y)
        np.testing.assert_allclose(lo, truth["lo"], rtol=1e-12)
        np.testing.assert_allclose(hi, truth["hi"], rtol=1e-12)
        full = wl.lengths(X, Y)
        assert np.array_equal(lo, full[0]) and np.array_equal(hi, full[1])
        speed = pruned_ratios(WorstCase(p.constraints[0], p), x, y)
        np.testing.assert_allclose(speed, truth["speed"].max(axis=1) / 0.32, rtol=1e-9)
        for c in p.constraints:
            wc = WorstCase(c, p)
            assert np.array_equal(pruned_ratios(wc, x, y), wc.ratios(X, Y).max(axis=1))
        length = np.maximum(truth["hi"] / 1.8, 0.9 / truth["lo"]).max(axis=1)
        np.testing.assert_allclose(pruned_ratios(WorstCase(p.constraints[1], p), x, y), length)
    # A box too (its interior is never pruned), and choose's own columns.
    boxed = dataclasses.replace(p, boxes=(Box(pts[10] - 0.02, pts[10] + 0.02, [1.0, 2.0, 3.0]),))
    X, Y = np.repeat(R1[:, None], 6, 1), np.repeat(r1[:, None], 6, 1)
    for c in (LegLength(max=1.0), *boxed.constraints):
        wc = WorstCase(c, boxed)
        assert np.array_equal(pruned_ratios(wc, R1, r1), wc.ratios(X, Y).max(axis=1))
        assert np.array_equal(pruned_lengths(wc, R1, r1)[0], wc.lengths(X, Y)[0])
    few = dataclasses.replace(p, constraints=p.constraints[:2])
    ch = choose(few, nodes=150, objective="stroke")
    truth = _brute_worst(few, ch.R1[:, 0], ch.r1[:, 0])
    np.testing.assert_allclose(ch.columns["stroke"], (truth["hi"] - truth["lo"]).max(axis=1))
    np.testing.assert_allclose(
        ch.columns["ratio_1_leg_velocity"], truth["speed"].max(axis=1) / 0.32, rtol=1e-9
    )


@given(problem=walk_problems(), data=st.data())
@pytest.mark.slow
def test_pruned_features_equal_every_row_on_random_problems(
    problem: Problem, data: st.DataObject
) -> None:
    """pruned.py on random robots, planes, kinds, boxes and walks (test_relevance's
    problems, with their spikes): to the bit the closed forms over every row, at random
    designs of the plane and at a grid's nodes."""
    from gough_design.features import WorstCase
    from gough_design.pruned import pruned_lengths, pruned_ratios

    x0, y0, x1, y1 = problem.plane.bounds
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
    R1 = np.concatenate(
        [rng.uniform(x0, x1, 80), design_nodes(shapely.box(x0, y0, x1, y1), 80)[:, 0]]
    )
    r1 = np.concatenate(
        [rng.uniform(y0, y1, 80), design_nodes(shapely.box(x0, y0, x1, y1), 80)[:, 1]]
    )
    legs = problem.robot.legs
    X, Y = np.repeat(R1[:, None], legs, 1), np.repeat(r1[:, None], legs, 1)
    for c in (LegLength(max=1.0), *problem.constraints):
        wc = WorstCase.of(c, problem)
        if wc is None:
            continue
        with np.errstate(all="ignore"):
            want = wc.ratios(X, Y).max(axis=1)
            got = pruned_ratios(wc, R1, r1)
        np.testing.assert_array_equal(got, want)
        lo, hi = pruned_lengths(wc, R1, r1)
        full = wc.lengths(X, Y)
        np.testing.assert_array_equal(lo, full[0])
        np.testing.assert_array_equal(hi, full[1])


# --- choose on a path that turns -----------------------------------------------------


def _dense_speed_ratio(
    problem: Problem, c: LegVelocity, R1: np.ndarray, r1: np.ndarray, *, turn: bool = True
) -> np.ndarray:
    """Per shared design, the worst |leg speed| / bound over the segments, sampled densely
    (401 poses a segment), from the contract's formula rho_dot = n . (v + omega x CB),
    CB = Rot r1 v_i: the constraint's velocities and twists everywhere, and under
    along_path each segment's own twist on that segment.  ``turn=False`` drops every
    omega (what a closed form without omega x CB would see)."""
    u, w = np.asarray(problem.robot.base_dirs), np.asarray(problem.robot.platform_dirs)
    lam = np.linspace(0.0, 1.0, 401)
    twists = [np.concatenate([v, np.zeros(3)]) for v in c.velocities] + list(c.twists)
    worst = np.zeros(len(R1))
    for s in problem.segments:
        d = s.end - s.start
        C = s.start[None] + lam[:, None] * d[None]
        here = list(twists)
        if c.along_path and s.speed is not None:
            v = s.velocity if s.velocity is not None else s.speed * d / np.linalg.norm(d)
            om = s.omega_deg_s if s.omega_deg_s is not None else np.zeros(3)
            here.append(np.concatenate([v, om]))
        for i in range(len(u)):
            CB = r1[:, None] * (s.rotation @ w[i])[None, :]
            X = C[None] + CB[:, None, :] - R1[:, None, None] * u[i][None, None, :]
            n = X / np.linalg.norm(X, axis=2, keepdims=True)
            for tw in here:
                omega = np.radians(tw[3:]) if turn else np.zeros(3)
                VB = tw[None, :3] + np.cross(omega[None, :], CB)
                speed = np.abs(np.einsum("nlk,nk->nl", n, VB)).max(axis=1)
                worst = np.maximum(worst, speed / c.bound(i))
    return worst


TURNING_SEGMENTS = """
[[segment]]
from = [-0.1, 0.0, 1.1]
to = [0.1, 0.05, 1.15]
euler_deg = [0, 0, 5]
speed = 0.05
omega_deg_s = [0, 0, 25]

[[segment]]
from = [0.1, 0.05, 1.15]
to = [0.1, -0.1, 1.05]
euler_deg = [3, -2, 10]
speed = 0.04
omega_deg_s = [10, -5, 0]

[[constraint]]
kind = "leg_velocity"
max = 0.06
along_path = true
twists = [{v = [0.0, 0.0, 0.02], omega_deg_s = [0, 0, 15]}]

[[constraint]]
kind = "leg_length"
min = 0.8
max = 1.8
"""


@pytest.mark.slow
def test_choose_on_a_turning_cue_against_dense_twists() -> None:
    """choose takes the cue's path twists: every node's leg-speed ratio is the exact worst
    of n . (v + omega x CB) (dense sampling below it, within 1e-4 of it), not the ratio
    without omega x CB; and the chosen design checks feasible."""
    from gough_design.load import load_problem

    problem = load_problem(Path(__file__).parent.parent / "docs" / "examples" / "cue.toml")
    assert problem.rotation_rate is not None
    c = choose(problem, nodes=150)
    R1, r1 = c.R1[:, 0], c.r1[:, 0]
    speed = problem.constraints[0]
    assert isinstance(speed, LegVelocity)
    got = c.columns["ratio_1_leg_velocity"]
    dense = _dense_speed_ratio(problem, speed, R1, r1)
    assert np.all(dense <= got * (1 + 1e-9))
    np.testing.assert_allclose(got, dense, rtol=1e-4)
    assert np.all(got <= 1 + 1e-9)  # every node lies in the correct region
    still = _dense_speed_ratio(problem, speed, R1, r1, turn=False)
    assert np.max(np.abs(got - still) / got) > 1e-2  # the twists change the feature
    assert c.check["feasible"]
