"""choose and its features against independent computations written here."""

from __future__ import annotations

import dataclasses
import json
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
from gough_design.choose import choose, design_nodes, pareto_front, parse_objective
from gough_design.choose_settings import ChooseSettings
from gough_design.cli import main
from gough_design.demo import DEMO_TOML
from gough_design.edges import rectangle_cuts
from gough_design.features import inverse_jacobian_rows, sampled_features, stroke
from gough_design.testing import problems as fixtures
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


def test_nodes_inside_and_margin_against_shapely() -> None:
    p = demo_problem()
    c = choose(p, nodes=300, objective="max:margin")
    region = correct_region(p)[None]
    pts = np.column_stack([c.R1[:, 0], c.r1[:, 0]])
    assert 200 <= len(pts) <= 400
    assert all(region.contains(shapely.Point(x, y)) for x, y in pts)
    expected = [region.boundary.distance(shapely.Point(x, y)) for x, y in pts]
    np.testing.assert_allclose(c.columns["margin"], expected, rtol=1e-12, atol=1e-15)
    assert c.best == int(np.argmax(expected))
    assert c.check["feasible"]


def test_design_nodes_and_pareto() -> None:
    ring = shapely.box(0, 0, 3, 3).difference(shapely.box(1, 1, 2, 2))
    pts = design_nodes(ring, 500)
    assert shapely.contains_xy(ring, pts[:, 0], pts[:, 1]).all()
    assert 400 <= len(pts) <= 650
    rng = np.random.default_rng(0)
    a, b = rng.random(200), rng.random(200)
    front = pareto_front(a, b)
    dominated = [(a < a[k]) & (b < b[k]) for k in front]
    assert not any(d.any() for d in dominated)
    others = np.setdiff1d(np.arange(200), front)
    assert all(((a[front] <= a[k]) & (b[front] <= b[k])).any() for k in others)


def test_objectives() -> None:
    assert parse_objective("margin").senses[0].value == "max"
    assert parse_objective("min:margin").senses[0].value == "min"
    c = choose(demo_problem(), nodes=200, objective="pareto:stroke,conditioning")
    assert c.front is not None and c.best in c.front.tolist()
    c = choose(demo_problem(), nodes=200, objective="stroke=1,margin=1")
    assert c.objective.kind == "weighted"
    with pytest.raises(Exception, match="accuracy"):
        choose(demo_problem(), nodes=50, objective="accuracy")


@pytest.mark.slow
def test_choose_cli_writes_every_file(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "demo.toml"
    path.write_text(
        DEMO_TOML + "\n[choose]\nleg_length_error = 0.001\nwrenches = [[0, 0, -100, 0, 0, 0]]\n"
    )
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "150"]) == 0
    names = {f.name for f in out.iterdir()}
    assert {
        "nodes.csv",
        "best.json",
        "report.html",
        "region.png",
        "maps.png",
        "pareto.png",
        "robot.png",
    } <= names
    head = (out / "nodes.csv").read_text().splitlines()[0].split(",")
    assert head[:4] == ["R1", "r1", "margin", "stroke"]
    assert {"conditioning", "accuracy", "force", "ratio_1_leg_velocity"} <= set(head)
    best = json.loads((out / "best.json").read_text())
    assert best["check"]["feasible"] and set(best["design"]) == {"R1", "r1"}
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 4 and "http" not in page.split("<body>")[1]
    assert "warning" in capsys.readouterr().err  # the demo's region meets R1 = 2
    bad = tmp_path / "bad.toml"
    bad.write_text(DEMO_TOML + "\n[choose]\nleg_length_error = -1\n")
    assert main(["choose", str(bad), "-o", str(tmp_path / "x")]) == 2
    assert "choose.leg_length_error" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    assert main(["choose", str(path), "-o", str(tmp_path / "y"), "--objective", "nope"]) == 2
    assert not (tmp_path / "y" / "nodes.csv").exists()


def test_rectangle_cut_warning_only_when_outside_is_correct() -> None:
    p = demo_problem()
    regions = correct_region(p)
    assert rectangle_cuts(p, regions) == [None]
    # Enlarged until the constraints alone bound the region: no warning.
    big = Problem(
        p.robot,
        DesignPlane((-4.0, 4.0), (-4.0, 4.0)),
        p.segments,
        constraints=(*p.constraints, LegLength(max=2.5)),
    )
    assert rectangle_cuts(big, correct_region(big)) == []
    # A region lying along the edge where the designs beyond it are not correct
    # (R1 near 0 is infeasible on the demo): the edge coincides, nothing cuts.
    fake = {None: shapely.box(0.0, 0.0, 0.3, 0.3)}
    assert rectangle_cuts(p, fake) == []


def _path_area(path) -> float:
    """Area of a compound path whose exteriors run ccw and holes cw (shoelace)."""
    total = 0.0
    for ring in path.to_polygons():
        x, y = ring[:, 0], ring[:, 1]
        total += 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return total


def test_plot_levels(tmp_path) -> None:
    import dataclasses

    from gough_design.figures.levels import levels_figure

    p = demo_problem()
    bounds = [0.32, 0.3, 0.4]
    fig = levels_figure(p, 1, bounds)
    patches = sorted(
        (a for a in fig.axes[0].patches if str(a.get_gid()).startswith("level-")),
        key=lambda a: a.get_gid(),
    )
    drawn = [_path_area(a.get_path()) for a in patches]
    # Loosest first; each level's drawn area is its exact region's.
    for b, area in zip(sorted(bounds, reverse=True), drawn, strict=True):
        c = dataclasses.replace(p.constraints[0], max=b)
        want = correct_region(dataclasses.replace(p, constraints=(c,)))[None].area
        assert area == pytest.approx(want, rel=1e-6)
    assert drawn == sorted(drawn, reverse=True)  # nested: tighter is smaller
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["leg velocity ≤ 0.3", "leg velocity ≤ 0.32", "leg velocity ≤ 0.4"]
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    assert main(["plot", str(path), "--levels", "1:0.3,0.35", "-o", str(tmp_path / "l.png")]) == 0
    assert main(["plot", str(path), "--levels", "1:x", "-o", str(tmp_path / "m.png")]) == 2
    assert not (tmp_path / "m.png").exists()


@given(
    problem=random_problems(kinds=("leg_velocity", "leg_length", "joint_angle"), boxes="some"),
    data=st.data(),
)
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


def test_region_and_plot_warn_once_on_stderr(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    assert main(["region", str(path), "-o", str(tmp_path / "r.geojson")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert sum("warning" in line and "enlarge" in line for line in err) == 1
    # The demo's region goes on across all four edges (see test_cut_edges_...).
    (warning,) = [line for line in err if "warning" in line]
    assert "at R1 = 0, R1 = 2, r1 = 0 and r1 = 2 (" in warning
    bounded = (
        DEMO_TOML.replace("R1 = [0.0, 2.0]", "R1 = [-4.0, 4.0]").replace(
            "r1 = [0.0, 2.0]", "r1 = [-4.0, 4.0]"
        )
        + '\n[[constraint]]\nkind = "leg_length"\nmax = 2.5\n'
    )
    path.write_text(bounded)
    assert main(["plot", str(path), "-o", str(tmp_path / "p.png")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_per_leg_nodes_inside_every_legs_region() -> None:
    from gough_design.choose import nodes_table

    p = fixtures.per_leg_planes()
    c = choose(p, nodes=120, objective="max:margin")
    regions = correct_region(p)
    margin = np.full(len(c.R1), np.inf)
    for key, region in regions.items():
        leg = key - 1
        assert shapely.contains_xy(region, c.R1[:, leg], c.r1[:, leg]).all()
        d = [
            region.boundary.distance(shapely.Point(x, y))
            for x, y in zip(c.R1[:, leg], c.r1[:, leg], strict=True)
        ]
        margin = np.minimum(margin, d)
    np.testing.assert_allclose(c.columns["margin"], margin, rtol=1e-12)
    head, rows = nodes_table(c)
    legs = p.robot.legs
    assert head[: 2 * legs] == [f"{n}_{k}" for k in range(1, legs + 1) for n in ("R1", "r1")]
    assert [d["leg"] for d in c.design(c.best)] == list(range(1, legs + 1))
    assert c.check["feasible"]


def test_three_legs_conditioning_is_infinite_and_refused_as_objective() -> None:
    p = fixtures.leg_length()  # three legs: the platform is not fully constrained
    with pytest.raises(Exception, match="infinite at every node"):
        choose(p, nodes=50, objective="conditioning")  # asked for: refused
    c = choose(p, nodes=50, objective="stroke", settings=ChooseSettings(margin_floor=0))
    assert np.isinf(c.columns["conditioning"]).all()
    regular = ~c.singular
    assert c.best == np.flatnonzero(regular)[np.argmin(c.columns["stroke"][regular])]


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


def test_three_legs_default_objective_falls_back_to_the_margin(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 16 item 5: the default objective answers on a three-legged robot, by the
    margin (the largest distance to the region's boundary, by shapely here), and says so
    on stderr, in best.json and in the report."""
    path = tmp_path / "three.toml"
    path.write_text(THREE_LEGS)
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "200"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "margin" in err and "conditioning" in err
    best = json.loads((out / "best.json").read_text())
    assert any("largest margin instead" in w for w in best["warnings"])
    assert best["objective"] == "maximise margin"
    report = (out / "report.html").read_text()
    assert "<li class='warning'>" in report and "largest margin instead" in report
    rows = np.loadtxt(out / "nodes.csv", delimiter=",", skiprows=1, usecols=(0, 1))
    region = correct_region(fixtures.leg_length())[None]
    margin = shapely.distance(shapely.points(rows), region.boundary)
    d = best["design"]
    mine = float(shapely.distance(shapely.Point(d["R1"], d["r1"]), region.boundary))
    assert mine == pytest.approx(margin.max(), rel=1e-9)
    assert _rank_ratios(fixtures.leg_length(), d["R1"], d["r1"]).min() > 1e-8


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


def test_check_table_rows_from_a_given_record() -> None:
    """The report's table from a check record written here: one row per bound, in words."""
    from gough_design import Joint, JointAngle
    from gough_design.report import check_rows, check_table

    p = Problem(
        ROBOT,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        (Segment([0.0, 0.0, 1.0], [0.1, 0.0, 1.0]),),
        constraints=(
            LegVelocity(max=0.5, velocities=[[0.0, 0.0, 0.3]]),
            LegLength(min=0.8, max=1.6),
            JointAngle(joint=Joint.BASE, axis=[0, 0, 1], max_deg=40.0),
        ),
    )
    record = {
        "feasible": False,
        "constraints": [
            {"kind": "leg_velocity", "ok": True, "max_speed": 0.4, "max_ratio": 0.8, "leg": 2,
             "pose": {"segment": 1, "lambda": 0.25, "name": "cut.ngc:12"}, "velocity": 1},
            {"kind": "leg_length", "ok": False, "min_length": 0.64, "max_length": 1.2,
             "min_leg": 6, "min_pose": {"segment": 1, "lambda": 1.0}, "max_leg": 3,
             "max_pose": {"segment": 1, "lambda": 0.0}},
            {"kind": "joint_angle", "ok": True, "joint": "base", "max_angle_deg": 30.0, "leg": 4,
             "pose": {"box": 1, "point": [0.1, 0.2, 1.0]}},
        ],
    }  # fmt: skip
    rows = check_rows(p, record)
    got = [
        (r["constraint"], r["quantity"], r["worst"], r["bound"], r["ratio"], r["ok"]) for r in rows
    ]
    assert got == [
        ("1", "leg speed", "0.4", "0.5", "0.8", "yes"),
        ("2", "largest leg length", "1.2", "1.6", "0.75", "NO"),
        ("2", "smallest leg length (a minimum)", "0.64", "0.8", "1.25", "NO"),
        ("3", "base joint angle (deg)", "30", "40", "0.75", "yes"),
    ]
    assert rows[0]["witness"] == "leg 2, cut.ngc:12 (segment 1 lambda 0.25), velocity 1"
    assert rows[2]["witness"] == "leg 6, segment 1 lambda 1"
    assert rows[3]["witness"] == "leg 4, box 1 point (0.1 0.2 1)"
    table = check_table(rows)
    assert table.count("<tr class='violated'>") == 2
    assert "{" not in table  # no raw JSON
    record["constraints"][0]["pose"]["name"] = "<b>&"
    assert "&lt;b&gt;&amp;" in check_table(check_rows(p, record))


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


def test_cut_edges_name_the_edges_that_cut() -> None:
    """Each edge of the rectangle across which the region goes on is named, and no other."""
    from gough_design.edges import cut_edges

    p = demo_problem()
    big = dataclasses.replace(p, plane=DesignPlane((-1.0, 3.0), (-1.0, 3.0)))
    beyond = correct_region(big)[None]  # the truth: the region where no rectangle cuts it
    for x0, y0, x1, y1 in [(0.0, 0.0, 2.0, 2.0), (0.0, 0.2, 2.0, 2.0), (0.3, 0.5, 1.9, 1.6)]:
        strips = {
            f"R1 = {x0:g}": shapely.box(x0 - 0.01, y0, x0, y1),
            f"R1 = {x1:g}": shapely.box(x1, y0, x1 + 0.01, y1),
            f"r1 = {y0:g}": shapely.box(x0, y0 - 0.01, x1, y0),
            f"r1 = {y1:g}": shapely.box(x0, y1, x1, y1 + 0.01),
        }
        want = sorted(e for e, strip in strips.items() if beyond.intersection(strip).area > 1e-6)
        assert want  # every rectangle here cuts the region somewhere
        q = dataclasses.replace(p, plane=DesignPlane((x0, x1), (y0, y1)))
        got = cut_edges(q, correct_region(q)).get(None, [])
        assert sorted(got) == want, (x0, y0, x1, y1)


def test_an_empty_region_points_at_tightest(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "tight.toml"
    path.write_text(DEMO_TOML.replace("max = 0.32", "max = 0.01"))
    assert main(["region", str(path), "-o", str(tmp_path / "r.geojson")]) == 0
    err = capsys.readouterr().err
    assert "area 0 " in err and "no design meets every constraint" in err
    assert "tightest PROBLEM --constraint K" in err and "enlarge" not in err
    assert main(["choose", str(path), "-o", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "tightest" in err and "empty" in err


@pytest.mark.slow
def test_a_margin_set_by_a_cutting_edge_is_warned(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The demo in a thin band of r1: the chosen node's margin is its distance to r1 = 0.3."""
    path = tmp_path / "band.toml"
    path.write_text(DEMO_TOML.replace("r1 = [0.0, 2.0]", "r1 = [0.0, 0.3]"))
    assert main(["choose", str(path), "-o", str(tmp_path / "out"), "--nodes", "300"]) == 0
    err = capsys.readouterr().err
    best = json.loads((tmp_path / "out" / "best.json").read_text())
    margin, r1 = best["features"]["margin"], best["design"]["r1"]
    # The truth, from the answer's own numbers: its margin is its distance to that edge.
    assert abs((0.3 - r1) - margin) <= 1e-9
    assert "margin" in err and "edge r1 = 0.3, which cuts the region" in err
    # Where the constraints alone bound the region, nothing is said.
    bounded = (
        DEMO_TOML.replace("R1 = [0.0, 2.0]", "R1 = [-4.0, 4.0]").replace(
            "r1 = [0.0, 2.0]", "r1 = [-4.0, 4.0]"
        )
        + '\n[[constraint]]\nkind = "leg_length"\nmax = 2.5\n'
    )
    path.write_text(bounded)
    assert main(["choose", str(path), "-o", str(tmp_path / "two"), "--nodes", "200"]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.slow
def test_choose_units_in_every_figure_end_to_end(tmp_path, monkeypatch) -> None:
    """``choose --units mm``: the figures it renders name mm (lengths) and mm/s (speeds)."""
    from gough_design import report

    rendered = []
    render = report.png

    def keep(fig, **kw):
        rendered.append(fig)
        return render(fig, **kw)

    monkeypatch.setattr(report, "png", keep)
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML + '\n[[constraint]]\nkind = "leg_length"\nmin = 0.5\nmax = 2.3\n')
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "80", "--units", "mm"]) == 0
    assert (out / "region.png").stat().st_size > 0 and (out / "maps.png").stat().st_size > 0
    region, robot, pareto, maps = rendered
    ax = region.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == (
        "R1 (base joint radius, mm)",
        "r1 (platform joint radius, mm)",
    )
    assert " mm²" in [t.get_text() for t in ax.texts if t.get_text().startswith("area")][0]
    legend = [t.get_text() for t in region.legends[0].get_texts()]
    assert {"leg velocity ≤ 0.32 mm/s", "leg length in [0.5, 2.3] mm"} <= set(legend)
    assert [robot.axes[0].get_xlabel(), robot.axes[0].get_zlabel()] == ["x (mm)", "z (mm)"]
    # The default objective (conditioning) against margin, a length.
    assert pareto.axes[0].get_ylabel().startswith("margin (mm)")
    labels = [a.get_ylabel() for a in maps.axes]
    assert "R1 (base joint radius, mm)" in [a.get_xlabel() for a in maps.axes]
    assert "r1 (platform joint radius, mm)" in labels
    # A colour bar says the unit alone (the panel's title names the feature in
    # words), so that two rows' labels cannot run into each other.
    titles = [a.get_title() for a in maps.axes]
    for title, bar in (
        ("margin: distance to the region's boundary", "mm"),
        ("stroke: largest max - min leg length", "mm"),
        ("size: base joint radius |R1|", "mm"),
        ("worst condition number (sampled)", "condition number"),
        ("constraint 1 (leg speed): worst / limit", "worst / limit"),
    ):
        panel = titles.index(title)
        assert labels[panel + 1] == bar, (title, labels[panel + 1])  # its colour bar's axes
    assert not any("plane units" in t or "length units" in t for t in labels)
    assert not any("ratio_" in t or "_radius" in t for t in titles + labels)  # words, not columns
    # Without --units, the generic words.
    rendered.clear()
    assert main(["choose", str(path), "-o", str(tmp_path / "plain"), "--nodes", "80"]) == 0
    labels = [a.get_ylabel() for a in rendered[3].axes]
    assert "plane units" in labels and "length units" in labels
    assert rendered[0].axes[0].get_xlabel() == "R1 (base joint radius)"


@pytest.mark.parametrize("lo, hi", [(5.0, 60.0), (3.0, 200.0), (2.0, 900.0), (1.0, 1e5)])
def test_log_colour_bar_has_three_labelled_ticks(lo: float, hi: float) -> None:
    """A feature drawn on a log scale (over a decade) shows at least three labelled ticks."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from gough_design.report import feature_maps

    c = choose(demo_problem(), nodes=60, objective="margin")
    n = len(c.R1)
    c.columns["conditioning"] = np.geomspace(lo, hi, n)
    fig = feature_maps(c)
    FigureCanvasAgg(fig).draw()
    (bar,) = [a for a in fig.axes if a.get_ylabel() == "condition number"]
    assert bar.get_yscale() == "log"
    assert bar.get_ylim() == pytest.approx((lo, hi))
    ticks = [
        (t.get_loc(), t.label2.get_text() or t.label1.get_text())
        for t in bar.yaxis.get_major_ticks()
        if lo * (1 - 1e-9) <= t.get_loc() <= hi * (1 + 1e-9)
    ]
    shown = [(v, s) for v, s in ticks if s]
    assert 3 <= len(shown) <= 12, ticks
    for value, text in shown:  # each label reads its tick's value
        assert float(text.replace("−", "-")) == pytest.approx(value, rel=1e-6)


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


def test_pruned_exact_features_are_every_moves_worst() -> None:
    """Issue 16 item 8: the exact features, computed on the moves proved to be able to set each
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


def test_node_count_as_asked_within_ten_percent() -> None:
    """Issue 16 item 8: ``--nodes 2000`` gave 2601; the count is within 10 % of the ask."""
    region = correct_region(demo_problem())[None]
    shapes = {
        "demo": region,
        "disk": shapely.Point(0.3, 0.2).buffer(1.0),
        "L": shapely.box(0, 0, 2, 1).union(shapely.box(0, 0, 0.3, 3)),
    }
    for name, shape in shapes.items():
        for n in (50, 500, 2000):
            pts = design_nodes(shape, n)
            assert 0.9 * n <= len(pts) <= 1.1 * n, (name, n, len(pts))
            assert shapely.contains_xy(shape, pts[:, 0], pts[:, 1]).all()
    seen: list[tuple[float, str]] = []
    c = choose(demo_problem(), nodes=2000, progress=lambda share, text: seen.append((share, text)))
    assert 1800 <= len(c.R1) <= 2200
    shares = [s for s, _ in seen]
    assert shares == sorted(shares) and shares[-1] == 1.0
    assert any("sampled" in t for _, t in seen) and any("exact" in t for _, t in seen)


def test_choose_never_proposes_a_singular_robot() -> None:
    """Issue 16 item 6: the smallest platform lies on r1 = 0, where every platform joint is at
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


@given(problem=walk_problems(), data=st.data())
def test_pruned_features_equal_every_row_on_random_problems(
    problem: Problem, data: st.DataObject
) -> None:
    """pruned.py on random robots, planes, kinds, boxes and walks (test_relevance's
    problems, with their spikes): to the bit the closed forms over every row, at random
    designs of the plane and at a grid's nodes."""
    from gough_design.features import FAST_KINDS, WorstCase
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
        if not isinstance(c, FAST_KINDS):
            continue
        wc = WorstCase(c, problem)
        with np.errstate(all="ignore"):
            want = wc.ratios(X, Y).max(axis=1)
            got = pruned_ratios(wc, R1, r1)
        np.testing.assert_array_equal(got, want)
        lo, hi = pruned_lengths(wc, R1, r1)
        full = wc.lengths(X, Y)
        np.testing.assert_array_equal(lo, full[0])
        np.testing.assert_array_equal(hi, full[1])


# --- choose on a path that turns (issue 18) -------------------------------------------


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


@pytest.mark.slow
def test_choose_cli_on_turning_segments_writes_the_twists_features(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Segments with omega_deg_s and a constraint's own rotating twist, through the CLI:
    nodes.csv's ratio against dense sampling, best.json's design and report.html."""
    from gough_design.load import load_problem

    head = DEMO_TOML.split("[[segment]]")[0]
    path = tmp_path / "turning.toml"
    path.write_text(head + TURNING_SEGMENTS)
    problem = load_problem(path)
    assert problem.rotation_rate is not None
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "120"]) == 0, (
        capsys.readouterr().err
    )
    assert {"nodes.csv", "best.json", "report.html"} <= {f.name for f in out.iterdir()}
    lines = (out / "nodes.csv").read_text().splitlines()
    assert 108 <= len(lines) - 1 <= 132  # the node count as asked: the twist is in the region
    names = lines[0].split(",")
    numeric = [k for k, n in enumerate(names) if not n.endswith("_pose")]
    rows = np.array([[float(line.split(",")[k]) for k in numeric] for line in lines[1:]])
    col = {names[k]: rows[:, j] for j, k in enumerate(numeric)}
    speed = problem.constraints[0]
    assert isinstance(speed, LegVelocity)
    dense = _dense_speed_ratio(problem, speed, col["R1"], col["r1"])
    got = col["ratio_1_leg_velocity"]
    assert np.all(dense <= got * (1 + 1e-9))
    np.testing.assert_allclose(got, dense, rtol=1e-4)
    still = _dense_speed_ratio(problem, speed, col["R1"], col["r1"], turn=False)
    assert np.max(np.abs(got - still) / got) > 1e-2
    best = json.loads((out / "best.json").read_text())
    assert best["check"]["feasible"]
    k = best["node"] - 1
    assert best["design"]["R1"] == pytest.approx(col["R1"][k], rel=1e-9)  # csv: 10 digits
    assert best["design"]["r1"] == pytest.approx(col["r1"][k], rel=1e-9)
    assert best["features"]["ratio_1_leg_velocity"] == pytest.approx(got[k], rel=1e-9)
    # check's own record at the chosen design is the node's feature
    assert best["check"]["constraints"][0]["max_ratio"] == pytest.approx(got[k], rel=1e-9)
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 4 and "omega_deg_s" in page
    assert "has no exact region" not in page  # drawn by the certified contours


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

    choose_module = importlib.import_module(
        "gough_design.choose"
    )  # the package's choose: a function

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


@pytest.mark.slow
def test_long_path_cli_writes_the_exact_column(
    tmp_path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Through the CLI, the lazy conditioning's files: nodes.csv's conditioning_exact
    column (1 at best.json's node), best.json's sampling text, report.html's caveat."""
    import importlib

    monkeypatch.setattr(importlib.import_module("gough_design.choose"), "FULL_PAIRS", 0)
    p = _walk(12, seed=2)
    text = DEMO_TOML.split("[[segment]]")[0]
    for s in p.segments:
        text += (
            f"[[segment]]\nfrom = {s.start.tolist()}\nto = {s.end.tolist()}\n"
            f"euler_deg = {s.euler_deg.tolist()}\n"
        )
    text += '[[constraint]]\nkind = "leg_length"\nmin = 0.9\nmax = 1.8\n'
    path = tmp_path / "walk.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "200"]) == 0
    lines = (out / "nodes.csv").read_text().splitlines()
    col = lines[0].split(",").index("conditioning_exact")
    flags = [int(line.split(",")[col]) for line in lines[1:]]
    best = json.loads((out / "best.json").read_text())
    assert flags[best["node"] - 1] == 1 and 0 in flags
    assert "lower bound" in best["sampling"]
    assert "lower bound" in (out / "report.html").read_text()
    capsys.readouterr()
