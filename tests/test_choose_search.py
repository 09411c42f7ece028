"""choose's search (:mod:`gough_design.choose.search`): the margin floor, no singular robot,
the lazy conditioning of long paths, against independent computations written here."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import shapely
from test_choose_feature import ROBOT

from gough_design import (
    DesignPlane,
    LegLength,
    LegVelocity,
    Problem,
    Robot,
    Segment,
    correct_region,
    demo_problem,
)
from gough_design.choose import choose
from gough_design.choose_settings import ChooseSettings
from gough_design.testing import problems as fixtures


def _jacobian(robot: Robot, R1: float, r1: float, P: np.ndarray, Rot: np.ndarray) -> np.ndarray:
    """The contract's inverse kinematic Jacobian: rows (n_i, CB_i x n_i), written here."""
    CB = (Rot @ (r1 * robot.platform_dirs).T).T
    AB = P + CB - R1 * robot.base_dirs
    n = AB / np.linalg.norm(AB, axis=1, keepdims=True)
    return np.hstack([n, np.cross(CB, n)])


def _rank_ratios(problem: Problem, R1: float, r1: float, samples: int = 21) -> np.ndarray:
    """sigma_k / sigma_1 (k = min(legs, 6)) of J at poses along every segment, by numpy SVD."""
    k = min(problem.robot.legs, 6)
    out = []
    for s in problem.segments:
        for t in np.linspace(0, 1, samples):
            P = s.start + t * (s.end - s.start)
            S = np.linalg.svd(_jacobian(problem.robot, R1, r1, P, s.rotation), compute_uv=False)
            out.append(S[k - 1] / S[0])
    return np.array(out)


THREE_LEGS = """
[robot]
base_angles_deg = [0, 120, 240]
platform_angles_deg = [60, 180, 300]
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
[[segment]]
from = [-0.3, -0.2, 0.8]
to = [0.3, 0.1, 1.0]
[[segment]]
from = [0.3, 0.1, 1.0]
to = [0.0, 0.3, 1.2]
euler_deg = [0, 0, 15]
[[constraint]]
kind = "leg_length"
min = 0.9
max = 2.2
"""


@pytest.mark.parametrize("share", [0.25, 0.6, 0.0])
def test_default_rule_a_margin_floor_then_the_objective(share: float) -> None:
    """The objective sees only nodes whose distance to the boundary (shapely, here) is at
    least the floor's share of the largest; best.json says the rule."""
    from gough_design.choose import choice_summary

    p = demo_problem()
    settings = None if share == 0.25 else ChooseSettings(margin_floor=share)
    c = choose(p, nodes=300, settings=settings)
    pts = np.column_stack([c.R1[:, 0], c.r1[:, 0]])
    margin = shapely.distance(shapely.points(pts), c.regions[None].boundary)
    ok = margin >= share * margin.max()
    assert ok.sum() < len(pts) or share == 0
    want = np.flatnonzero(ok)[np.argmin(c.columns["conditioning"][ok])]
    assert c.best == want
    assert margin[c.best] >= share * margin.max()
    summary = json.loads(json.dumps(choice_summary(c)))
    assert summary["margin_floor"]["eligible"] == int(ok.sum())
    assert summary["margin_floor"]["share"] == share
    assert summary["margin_floor"]["floor"] == pytest.approx(share * margin.max(), rel=1e-12)
    assert summary["rule"].startswith("minimise conditioning over ")
    assert ("no margin floor" in summary["rule"]) == (share == 0)
    if share == 0:
        # Without a floor: the design with the best conditioning, on the boundary here.
        assert c.best == int(np.argmin(c.columns["conditioning"]))
        assert margin[c.best] < 0.15 * margin.max()  # the outer ring of nodes


def test_margin_floor_key() -> None:
    from gough_design.choose_settings import parse_choose

    assert parse_choose({"margin_floor": 0.5}).margin_floor == 0.5
    assert parse_choose({}).margin_floor == 0.25
    for bad, message in ((1.0, "< 1"), (-0.1, ">= 0"), (True, "a number"), ("x", "a number")):
        with pytest.raises(Exception, match=f"choose.margin_floor: .*{message}"):
            parse_choose({"margin_floor": bad})


@pytest.mark.slow
def test_choose_never_proposes_a_singular_robot() -> None:
    """The smallest platform lies on r1 = 0, where every platform joint is at
    C (J of rank 3 at every pose); the nodes within 1e-3 of the diagonal of it are never
    chosen, and the design chosen is regular by a numpy SVD of J along the path."""
    p = Problem(
        ROBOT,
        DesignPlane((0.5, 2.0), (0.0, 0.006)),
        (Segment([-0.2, 0.1, 1.0], [0.3, -0.1, 1.1]),),
        constraints=(LegLength(max=5.0),),
    )
    c = choose(p, nodes=2000, objective="min:platform_radius")
    margin = 1e-3 * p.plane.diagonal
    assert (c.r1[:, 0] < margin).any()  # such nodes exist ...
    assert c.singular[c.r1[:, 0] < margin].all()  # ... are singular ...
    assert c.r1[c.best, 0] >= margin  # ... and not chosen
    regular = c.r1[:, 0] >= margin
    assert c.r1[c.best, 0] == c.r1[regular, 0].min()
    assert _rank_ratios(p, c.R1[c.best, 0], c.r1[c.best, 0]).min() > 1e-8
    assert _rank_ratios(p, 1.0, 0.0).max() < 1e-12  # r1 = 0: singular at every pose


def test_singular_at_poses_against_a_numpy_svd() -> None:
    """The rank test (with its determinant screen) against the SVD of J from the contract's
    formulas at every sampled pose, six and three legs, regular and singular designs."""
    from gough_design.features import sample_poses
    from gough_design.singular import singular_at_poses

    rng = np.random.default_rng(7)
    for p in (demo_problem(), fixtures.leg_length()):
        R1 = np.concatenate([rng.uniform(0.1, 2, 40), [0.0, 1.0, 0.0]])
        r1 = np.concatenate([rng.uniform(0.1, 2, 40), [0.3, 0.0, 0.0]])
        poses = sample_poses(p)
        k = min(p.robot.legs, 6)
        truth = []
        for x, y in zip(R1, r1, strict=True):
            worst = np.inf
            for P, Rot in zip(poses.P, poses.Rot, strict=True):
                S = np.linalg.svd(_jacobian(p.robot, x, y, P, Rot), compute_uv=False)
                worst = min(worst, S[k - 1] / S[0])
            truth.append(worst < 1e-10)
        got = singular_at_poses(p, R1, r1)
        np.testing.assert_array_equal(got, truth)
        assert got[-1]  # R1 = r1 = 0: one line for every leg
        assert got[-2] == (p.robot.legs >= 6)  # r1 = 0: lines through C


# --- the conditioning on long paths: lower bounds, exact where the choice depends on it ---


def _walk(moves: int, seed: int) -> Problem:
    from test_relevance import smooth_walk

    pts, euler = smooth_walk(moves, seed=seed, step=0.04)
    segments = tuple(Segment(pts[k], pts[k + 1], 4 * euler[k]) for k in range(moves))
    return dataclasses.replace(
        demo_problem(),
        segments=segments,
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]]), LegLength(min=0.9, max=1.8)),
    )


def _brute_conditioning(problem: Problem, R1: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """(nodes, poses): the condition number of J with rows (n_i, CB_i x n_i / |r1|) at 11
    equally spaced poses a segment (ends included), by numpy SVD; inf where s6 <= 1e-12 s1."""
    t = np.linspace(0.0, 1.0, 11)
    P = np.concatenate([s.start + t[:, None] * (s.end - s.start) for s in problem.segments])
    Rot = np.concatenate([np.broadcast_to(s.rotation, (11, 3, 3)) for s in problem.segments])
    u, v = problem.robot.base_dirs, problem.robot.platform_dirs
    out = []
    for x, y in zip(R1, r1, strict=True):
        CB = y * np.einsum("mij,lj->mli", Rot, v)  # (poses, legs, 3)
        AB = P[:, None, :] + CB - x * u[None]
        n = AB / np.linalg.norm(AB, axis=2, keepdims=True)
        J = np.concatenate([n, np.cross(CB, n) / abs(y)], axis=2)
        S = np.linalg.svd(J, compute_uv=False)
        out.append(np.where(S[:, -1] > 1e-12 * S[:, 0], S[:, 0] / S[:, -1], np.inf))
    return np.array(out)


def _pose_condition(problem: Problem, R1: float, r1: float, pose: dict) -> float:
    s = problem.segments[pose["segment"] - 1]
    J = _jacobian(problem.robot, R1, r1, s.start + pose["lambda"] * (s.end - s.start), s.rotation)
    J[:, 3:] /= abs(r1)
    S = np.linalg.svd(J, compute_uv=False)
    return float(S[0] / S[-1])


@pytest.mark.slow
@pytest.mark.parametrize("probes", ["default", "poor"])
def test_long_path_conditioning_lower_bounds_and_exact_choice(
    monkeypatch: pytest.MonkeyPatch, probes: str
) -> None:
    """Above FULL_PAIRS node-pose pairs, choose's conditioning is a lower bound at most nodes
    and exact where the choice depends on it: against a numpy SVD at every node and pose
    written here, every value is at most the node's worst and is the condition number at
    its reported pose; exact nodes equal the worst; the chosen node is the smallest worst
    among the eligible nodes (the same node as the full computation), and nodes.csv says
    which values are exact.  "poor": one scout and the first pose the only probe, none
    added as nodes become exact: the bounds stay loose and the search for the chosen
    node takes rounds."""
    import importlib

    from gough_design.features import LazyConditioning

    choose_module = importlib.import_module("gough_design.choose.search")  # where it reads them

    p = _walk(30, seed=5)
    full = choose(p, nodes=300)
    assert full.conditioning_exact is None  # 300 x 330 pairs: below FULL_PAIRS
    full_stroke = choose(p, nodes=300, objective="stroke")
    full_front = choose(p, nodes=300, objective="pareto:stroke,margin")
    monkeypatch.setattr(choose_module, "FULL_PAIRS", 0)
    if probes == "poor":

        class Poor(LazyConditioning):
            """One scout, the first pose the only probe, and no probes added later."""

            def __init__(self, *args: object, **kwargs: object) -> None:
                super().__init__(*args, scouts=1, top=0, spread=1, **kwargs)  # type: ignore[arg-type]
                self.frozen = True

            def add_probes(self, poses: np.ndarray) -> None:
                if not getattr(self, "frozen", False):
                    super().add_probes(poses)

        monkeypatch.setattr(choose_module, "LazyConditioning", Poor)
    c = choose(p, nodes=300)
    exact = c.conditioning_exact
    assert exact is not None and exact[c.best]
    R1, r1 = c.R1[:, 0], c.r1[:, 0]
    brute = _brute_conditioning(p, R1, r1).max(axis=1)
    got = c.columns["conditioning"]
    assert np.all(got <= brute * (1 + 1e-12))
    np.testing.assert_allclose(got[exact], brute[exact], rtol=1e-12)
    for k in np.flatnonzero(np.isfinite(got))[::7]:
        at = _pose_condition(p, R1[k], r1[k], c.poses["conditioning"][k])
        assert at == pytest.approx(got[k], rel=1e-12)
    if probes == "poor":
        assert np.any(got < brute * (1 - 1e-6))  # the bounds are bounds, not the values
        assert exact.sum() > 1 + 8  # the search took more than one round of nodes
    # the choice: the smallest exact worst over the eligible nodes (computed from brute)
    regular = np.isfinite(brute) & (brute < 1e8) & ~full.singular
    floor = c.floor["share"] * c.columns["margin"][regular].max()
    eligible = regular & (c.columns["margin"] >= floor)
    assert np.array_equal(eligible, full.eligible)
    assert brute[c.best] <= brute[eligible].min() * (1 + 1e-12)
    assert c.best == full.best
    np.testing.assert_allclose(full.columns["conditioning"], brute, rtol=1e-12)
    from gough_design.choose import nodes_table

    head, rows = nodes_table(c)
    col = head.index("conditioning_exact")
    assert [row[col] for row in rows] == exact.astype(int).tolist()
    assert "lower bound" in c.sampling
    if probes == "default":
        # An objective without the conditioning: the chosen node still proved regular.
        s = choose(p, nodes=300, objective="stroke")
        assert s.conditioning_exact is not None and s.conditioning_exact[s.best]
        assert brute[s.best] < 1e8
        assert s.best == full_stroke.best
        f = choose(p, nodes=300, objective="pareto:stroke,margin")
        assert f.front is not None and full_front.front is not None
        assert f.conditioning_exact is not None and f.conditioning_exact[f.front].all()
        assert f.best == full_front.best and f.front.tolist() == full_front.front.tolist()


def test_an_empty_region_is_refused_in_the_apis_words() -> None:
    """No design to choose from: an EmptyRegion (a ProblemError) that points at tightest()
    and names no command-line option (the command line words it itself: test_choose_cli)."""
    from gough_design.choose import EmptyRegion
    from gough_design.errors import ProblemError

    tight = dataclasses.replace(
        demo_problem(), constraints=(LegVelocity(max=0.01, velocities=[[0.0, 0.0, 0.3]]),)
    )
    assert correct_region(tight)[None].is_empty  # by the exact engine: nothing to choose
    with pytest.raises(EmptyRegion) as raised:
        choose(tight, nodes=50)
    assert isinstance(raised.value, ProblemError) and raised.value.key == "constraint"
    assert "tightest(problem, k)" in str(raised.value) and "--" not in str(raised.value)
