"""The workspace: one immutable object per problem, and its pieces' closed forms.

The truth for the closed forms is dense sampling written here (points along
a segment, a grid through a box); the truth for a subset is the restricted
workspace built by hand from the file's segments.
"""

from __future__ import annotations

import ast
import dataclasses
import pickle
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gough_design
from gough_design import Box, LegLength, LegVelocity, Segment, check
from gough_design.testing import problems as fx
from gough_design.workspace import BoxPiece, Piece, SegmentPiece, Workspace

SRC = Path(gough_design.__file__).parent


def _path_problem(n: int = 12) -> gough_design.Problem:
    rng = np.random.default_rng(3)
    pts = np.cumsum(rng.normal(scale=0.02, size=(n + 1, 3)), axis=0) + [0.0, 0.0, 1.0]
    segs = tuple(
        Segment(pts[k], pts[k + 1], rng.normal(scale=3.0, size=3), speed=0.3) for k in range(n)
    )
    boxes = (Box([-0.05, -0.05, 1.0], [0.05, 0.05, 1.04], [2.0, 0.0, 5.0]),)
    return dataclasses.replace(
        fx.demo(),
        segments=segs,
        boxes=boxes,
        constraints=(LegVelocity(0.32, [[0.0, 0.0, 0.4]], along_path=True), LegLength(0.9, 1.8)),
    )


def test_a_problem_builds_its_workspace_once() -> None:
    problem = _path_problem()
    ws = problem.workspace
    assert problem.workspace is ws
    assert ws.leg_poses(2) is ws.leg_poses(2)
    assert ws.stacked is ws.stacked
    kinds = [type(p) for p in ws.pieces]
    assert kinds == [SegmentPiece] * len(problem.segments) + [BoxPiece] * len(problem.boxes)
    # The pieces carry the file's values, in file order, numbered within their kind.
    for k, (seg, pc) in enumerate(zip(problem.segments, ws.pieces, strict=False), start=1):
        assert pc.number == k
        assert np.array_equal(pc.start, seg.start) and np.array_equal(pc.end, seg.end)
        assert np.array_equal(pc.rotation, seg.rotation)
    box = ws.pieces[-1]
    assert box.number == 1 and np.array_equal(box.start, problem.boxes[0].lo)
    # A new problem (another workspace) derives its own data: nothing is shared.
    other = dataclasses.replace(problem, segments=problem.segments[:3])
    assert other.workspace is not ws
    assert len(other.workspace.pieces) == 3 + 1


def test_memo_is_the_workspace_own() -> None:
    problem = _path_problem()
    calls: list[int] = []

    def build() -> int:
        calls.append(1)
        return len(calls)

    assert problem.workspace.memo("x", build) == 1
    assert problem.workspace.memo("x", build) == 1
    other = dataclasses.replace(problem)
    assert other.workspace.memo("x", build) == 2


def test_subset_legs_see_their_pieces_with_the_file_numbers() -> None:
    problem = _path_problem()
    working = {0: np.array([5, 1]), 3: np.array([12, 7])}  # 12 is the box
    sub = problem.on(problem.workspace.subset(working))
    assert sub.workspace.restricted and not problem.workspace.restricted
    assert [lp.piece.number for lp in sub.workspace.leg_poses(0)] == [2, 6]
    got = [(lp.piece.kind, lp.piece.number) for lp in sub.workspace.leg_poses(3)]
    assert got == [("segment", 8), ("box", 1)]
    # The sub-problem's segments and boxes are the file's own objects.
    assert sub.segments == tuple(problem.segments[i] for i in (1, 5, 7))
    assert sub.boxes == problem.boxes
    # A leg outside the working sets sees every piece of the subset.
    assert len(sub.workspace.leg_poses(1)) == 4
    # The poses' directions are the robot's, turned by each piece's rotation.
    robot = problem.robot
    for lp in sub.workspace.leg_poses(3):
        assert_allclose(lp.w, lp.piece.rotation @ robot.platform_dirs[3], rtol=0, atol=0)
        assert np.array_equal(lp.u, robot.base_dirs[3])


def test_a_part_of_the_workspace_is_built_from_its_own_pieces() -> None:
    problem = _path_problem()
    part = problem.on(problem.workspace.part(problem.segments[4:6], ()))
    assert [p.number for p in part.workspace.pieces] == [1, 2]
    assert part.segments == problem.segments[4:6] and part.boxes == ()
    assert part.workspace is not problem.workspace


def test_pickling_leaves_out_a_built_workspace_and_keeps_a_subset() -> None:
    problem = _path_problem()
    before = check(problem, 0.6, 0.3)
    assert "workspace" in problem.__dict__
    again = pickle.loads(pickle.dumps(problem))
    assert "workspace" not in again.__dict__
    assert repr(check(again, 0.6, 0.3)) == repr(before)
    sub = problem.on(problem.workspace.subset({leg: np.array([0, 12]) for leg in range(6)}))
    sub.workspace.leg_poses(0)  # fills the memo: it never travels
    back = pickle.loads(pickle.dumps(sub))
    assert back.workspace.restricted and back.workspace._memo == {}
    assert [lp.piece.number for lp in back.workspace.leg_poses(0)] == [1, 1]


@pytest.mark.slow
def test_no_module_keeps_a_cache_keyed_on_problems() -> None:
    """Derived data lives with the workspace: no WeakKeyDictionary, no register_* channel."""
    found = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr == "WeakKeyDictionary":
                found.append(f"{path.name}:{node.lineno}")
            if isinstance(node, ast.FunctionDef) and node.name.startswith("register_"):
                found.append(f"{path.name}:{node.lineno} {node.name}")
    assert not found


# --- the pieces' closed forms against dense sampling ---


def _leg_origins(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, size=(n, 3))


def _segment(rng: np.random.Generator) -> SegmentPiece:
    a, b = rng.uniform(-0.5, 0.5, size=(2, 3)) + [0.0, 0.0, 1.0]
    return SegmentPiece(1, np.eye(3), a, b)


def _box(rng: np.random.Generator) -> BoxPiece:
    c = rng.uniform(-0.3, 0.3, size=3) + [0.0, 0.0, 1.0]
    h = rng.uniform(0.05, 0.3, size=3)
    return BoxPiece(1, np.eye(3), c - h, c + h)


def _samples(piece: Piece, n: int = 41) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    if isinstance(piece, SegmentPiece):
        return piece.start + t[:, None] * (piece.end - piece.start)
    g = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1).reshape(-1, 3)
    return piece.start + g * (piece.end - piece.start)


@pytest.mark.parametrize("make", [_segment, _box])
def test_length_extremes_bound_the_sampled_lengths(make: object) -> None:
    rng = np.random.default_rng(11)
    for _ in range(6):
        piece = make(rng)  # type: ignore[operator]
        Ap = _leg_origins(rng, 5)
        lmin, where_min, lmax, where_max = piece.length_extremes(Ap)
        pts = _samples(piece)
        dist = np.linalg.norm(pts[None, :, :] - Ap[:, None, :], axis=2)
        # Exact extremes: never above the sampled minimum, below the maximum,
        # and within the sampling step of them.
        step = np.linalg.norm(piece.end - piece.start) / 40
        assert np.all(lmin <= dist.min(axis=1) + 1e-12)
        assert np.all(lmax >= dist.max(axis=1) - 1e-12)
        assert np.all(lmin >= dist.min(axis=1) - step)
        assert np.all(lmax <= dist.max(axis=1) + step)
        for n in range(len(Ap)):  # where they are: a pose of the piece with that length
            record = piece.describe(where_min[n])
            assert record[piece.kind] == 1


@pytest.mark.parametrize("make", [_segment, _box])
def test_cos_extremes_bound_the_sampled_cosines(make: object) -> None:
    rng = np.random.default_rng(12)
    for _ in range(6):
        piece = make(rng)  # type: ignore[operator]
        Ap = _leg_origins(rng, 5)
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        gmax, _, gmin, _ = piece.cos_extremes(Ap, a)
        X = _samples(piece)[None, :, :] - Ap[:, None, :]
        g = X @ a / np.linalg.norm(X, axis=2)
        assert np.all(gmax >= g.max(axis=1) - 1e-12)
        assert np.all(gmin <= g.min(axis=1) + 1e-12)
        # Within the sampling's reach of the sampled extremes (the grid is fine).
        assert np.all(gmax <= g.max(axis=1) + 0.05)
        assert np.all(gmin >= g.min(axis=1) - 0.05)


def test_cos_interior_is_where_the_ray_meets_the_box() -> None:
    rng = np.random.default_rng(13)
    box = _box(rng)
    assert _segment(rng).cos_interior(np.zeros((1, 3)), np.array([0.0, 0.0, 1.0])) is None
    inside = (box.start + box.end) / 2
    Ap = np.array([inside - [0.0, 0.0, 2.0], inside + [0.0, 0.0, 2.0], inside + [2.0, 2.0, 0]])
    up, down = box.cos_interior(Ap, np.array([0.0, 0.0, 1.0]))  # type: ignore[misc]
    assert up.tolist() == [True, False, False]
    assert down.tolist() == [False, True, False]


def test_pieces_name_their_poses_as_the_contract_does() -> None:
    seg = SegmentPiece(4, np.eye(3), np.zeros(3), np.ones(3), name="a.ngc:7", orientation="to")
    x = np.array([0.1, 0.2, 0.25, 9.0, 9.0, 9.0])
    assert seg.describe(seg.where_of(x)) == {
        "segment": 4,
        "lambda": 0.25,
        "name": "a.ngc:7",
        "orientation": "to",
    }
    box = BoxPiece(2, np.eye(3), np.zeros(3), np.ones(3))
    assert box.describe(box.where_of(x)) == {"box": 2, "point": [0.25, 9.0, 9.0]}
    assert len(box.corners()) == 8 and len(box.edge_arrays()[0]) == 12
    assert len(seg.corners()) == 2 and len(seg.edge_arrays()[0]) == 1


def test_workspace_of_a_problem_is_its_workspace() -> None:
    problem = _path_problem(3)
    ws = Workspace.of(problem)
    assert [p.number for p in ws.pieces] == [p.number for p in problem.workspace.pieces]
