"""The leg-clearance region against an exact verdict written here.

The truth, independent of the package: the distance between two legs' axes
in closed form (the two lines' stationary point if it lies in the unit square,
else the four ends against the other segment), the smallest over the pairs,
at a dense grid of poses along each segment and then refined by a vectorised
golden-section search about the best grid pose; a box of poses by a grid of
positions.  The region must agree with it at a grid of designs except within
twice the tolerance of the truth's boundary, every vertex of its boundary must
lie within the tolerance of the truth's boundary, and it must be valid, inside
the rectangle, with ``method = "certified contour"``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from gough_design import correct_region, tightest
from gough_design.cli import main
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem
from gough_design.problem import Problem
from gough_design.testing.strategies import examples

Array = NDArray[np.float64]

ROBOT = DEMO_TOML.split("[plane]")[0]
SEGMENT = "[[segment]]\nfrom = [-0.3, -0.2, 1.0]\nto = [0.3, -0.2, 1.1]\n"


def problem_of(text: str) -> Problem:
    return parse_problem(tomllib.loads(text))


def clearance(m: float, pairs: str = "all") -> str:
    return f'\n[[constraint]]\nkind = "leg_clearance"\nmin = {m}\npairs = "{pairs}"\n'


def plane(R1: tuple[float, float], r1: tuple[float, float]) -> str:
    return f"[plane]\nR1 = [{R1[0]}, {R1[1]}]\nr1 = [{r1[0]}, {r1[1]}]\n"


def pair_list(legs: int, which: str) -> list[tuple[int, int]]:
    if which == "all":
        return [(i, j) for i in range(legs) for j in range(i + 1, legs)]
    return sorted({(min(i, (i + 1) % legs), max(i, (i + 1) % legs)) for i in range(legs)})


# --- the truth ------------------------------------------------------------------------


def _point_segment(p: Array, q0: Array, q1: Array) -> Array:
    d = q1 - q0
    t = np.clip(np.einsum("...k,...k->...", p - q0, d) / np.einsum("...k,...k->...", d, d), 0, 1)
    out: Array = np.linalg.norm(p - q0 - t[..., None] * d, axis=-1)
    return out


def _axes(a0: Array, a1: Array, b0: Array, b1: Array) -> Array:
    """Distances between the segments a0 a1 and b0 b1 (broadcast over leading axes)."""
    u, v, w = a1 - a0, b1 - b0, a0 - b0
    dot = lambda x, y: np.einsum("...k,...k->...", x, y)  # noqa: E731
    uu, uv, vv, uw, vw = dot(u, u), dot(u, v), dot(v, v), dot(u, w), dot(v, w)
    den = uu * vv - uv * uv
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (uv * vw - vv * uw) / den
        t = (uu * vw - uv * uw) / den
    inside = (den > 1e-14 * uu * vv) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    s, t = np.where(inside, s, 0.0), np.where(inside, t, 0.0)
    gap = np.linalg.norm(w + s[..., None] * u - t[..., None] * v, axis=-1)
    out: Array = np.minimum.reduce(
        [
            np.where(inside, gap, np.inf),
            _point_segment(a0, b0, b1),
            _point_segment(a1, b0, b1),
            _point_segment(b0, a0, a1),
            _point_segment(b1, a0, a1),
        ]
    )
    return out


def _at(p: Problem, R1: Array, r1: Array, C: Array, rot: Array, pairs: Array) -> Array:
    """(N,) the smallest clearance at designs (N,) and centres C (N, 3)."""
    u = np.asarray(p.robot.base_dirs, float)
    w = np.asarray(p.robot.platform_dirs, float) @ np.asarray(rot, float).T
    A = R1[:, None, None] * u[None]
    B = C[:, None, :] + r1[:, None, None] * w[None]
    i, j = pairs[:, 0], pairs[:, 1]
    d: Array = _axes(A[:, i], B[:, i], A[:, j], B[:, j]).min(axis=1)
    return d


def true_clearance(p: Problem, R1: Array, r1: Array, pairs: list[tuple[int, int]]) -> Array:
    """The smallest clearance over the workspace, per design: segments by a grid of 81
    poses and a golden-section search about the best; boxes by a 9^3 grid of centres."""
    R1 = np.asarray(R1, float).ravel()
    r1 = np.asarray(r1, float).ravel()
    pr = np.asarray(pairs, np.int64)
    best = np.full(len(R1), np.inf)
    for seg in p.segments:
        P0, P1 = np.asarray(seg.start, float), np.asarray(seg.end, float)

        def f(lam: Array, P0: Array = P0, P1: Array = P1, rot: Array = seg.rotation) -> Array:
            return _at(p, R1, r1, P0 + lam[:, None] * (P1 - P0), rot, pr)

        grid = np.linspace(0.0, 1.0, 81)
        vals = np.stack([f(np.full(len(R1), x)) for x in grid], axis=1)
        k = np.argmin(vals, axis=1)
        a, b = grid[np.maximum(k - 1, 0)], grid[np.minimum(k + 1, 80)]
        g = (np.sqrt(5) - 1) / 2
        for _ in range(40):
            c, d = b - g * (b - a), a + g * (b - a)
            left = f(c) < f(d)
            a, b = np.where(left, a, c), np.where(left, d, b)
        best = np.minimum.reduce([best, vals.min(axis=1), f(0.5 * (a + b))])
    for box in p.boxes:
        lo, hi = np.asarray(box.lo, float), np.asarray(box.hi, float)
        axes = [np.linspace(lo[k], hi[k], 9) for k in range(3)]
        for C in np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T:
            best = np.minimum(best, _at(p, R1, r1, np.tile(C, (len(R1), 1)), box.rotation, pr))
    return best


def slack_of(p: Problem) -> object:
    c = p.constraints[0]
    pairs = pair_list(p.robot.legs, c.pairs)  # type: ignore[attr-defined]

    def truth(R1: Array, r1: Array) -> Array:
        out: Array = c.min - true_clearance(p, R1, r1, pairs)  # type: ignore[attr-defined]
        return out

    return truth


def _contains(region: shapely.Geometry, X: Array, Y: Array) -> NDArray[np.bool_]:
    return np.asarray(shapely.contains_xy(region, X, Y) | shapely.intersects_xy(region, X, Y))


def assert_promise(region, p: Problem, tol: float, n: int, count: int = 120) -> None:  # type: ignore[no-untyped-def]
    """Valid, inside the rectangle; at an n x n grid the truth's verdict except within
    2 tol of its boundary; every vertex inside the rectangle within tol of it."""
    truth = slack_of(p)
    assert region.is_valid, shapely.is_valid_reason(region)
    rect = shapely.box(*p.plane.bounds)
    assert region.difference(rect).area <= 1e-12 * rect.area
    x0, y0, x1, y1 = p.plane.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    X, Y = X.ravel(), Y.ravel()
    ok = truth(X, Y) <= 0  # type: ignore[operator]
    bad = np.flatnonzero(ok != _contains(region, X, Y))
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    if len(bad):
        PX = X[bad, None] + 2 * tol * np.cos(ang)[None]
        PY = Y[bad, None] + 2 * tol * np.sin(ang)[None]
        s = truth(PX.ravel(), PY.ravel()).reshape(PX.shape)  # type: ignore[operator]
        near = (s.min(axis=1) <= 0) & (s.max(axis=1) >= 0)
        assert near.all(), (X[bad][~near][:3], Y[bad][~near][:3])
    pts = shapely.get_coordinates(region.boundary)
    inside = (pts[:, 0] > x0 + tol) & (pts[:, 0] < x1 - tol)
    inside &= (pts[:, 1] > y0 + tol) & (pts[:, 1] < y1 - tol)
    pts = pts[inside]
    pts = pts[np.linspace(0, len(pts) - 1, min(len(pts), count)).astype(int)]
    PX = np.concatenate([pts[:, :1], pts[:, :1] + tol * np.cos(ang)[None]], axis=1)
    PY = np.concatenate([pts[:, 1:], pts[:, 1:] + tol * np.sin(ang)[None]], axis=1)
    s = truth(PX.ravel(), PY.ravel()).reshape(PX.shape)  # type: ignore[operator]
    far = ~((s.min(axis=1) <= 0) & (s.max(axis=1) >= 0))
    assert not far.any(), pts[far][:3]


# --- the tests ------------------------------------------------------------------------


@pytest.mark.slow
def test_small_corner_against_the_truth() -> None:
    # The default suite's case: a small part of the same corner, coarse.
    p = problem_of(ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + SEGMENT + clearance(0.05))
    tol = 4e-3
    region = correct_region(p, tol)
    assert region.method == "certified contour"
    assert 0 < region[None].area < 0.0036
    assert_promise(region[None], p, tol, 13, count=40)


@pytest.mark.slow
def test_corner_of_the_demo_robot_against_the_truth() -> None:
    # The corner where the base pairs (A_i A_j: R1 = const), the platform pairs (B_i B_j:
    # r1 = const) and a joint against the other leg's axis meet.
    p = problem_of(ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + SEGMENT + clearance(0.05))
    tol = 2e-3
    region = correct_region(p, tol)
    assert region.method == "certified contour"
    assert 0 < region[None].area < 0.0625
    assert_promise(region[None], p, tol, 21)


@pytest.mark.slow
def test_demo_workspace_against_the_truth() -> None:
    p = problem_of(DEMO_TOML.split("[[constraint]]")[0] + clearance(0.05))
    tol = 1e-3
    region = correct_region(p, tol)[None]
    assert_promise(region, p, tol, 61)


def test_boxes_are_refused_in_one_line() -> None:
    # A box of poses below the finest tolerance drawn for boxes (too slow), said in one
    # line; at 1e-2 it is drawn (tests/test_clearance_region_boxes.py).
    from gough_design.errors import UnsupportedError

    box = "[[box]]\nmin = [-0.05, -0.05, 0.95]\nmax = [0.05, 0.05, 1.05]\n"
    p = problem_of(ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + box + clearance(0.05))
    with pytest.raises(UnsupportedError, match=r"^box\[1\]: ") as err:
        correct_region(p, 1e-6)
    assert "\n" not in str(err.value)
    # It says what to pass: the finest tolerance drawn, 1e-4 of this plane's diagonal.
    finest = 1e-4 * math.hypot(0.06, 0.06)
    assert f"pass --tolerance {finest:.3g} or coarser" in str(err.value)


def test_boxes_without_a_tolerance_are_drawn_at_the_finest_they_take(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Asked without a tolerance (region, plot, choose, sweep), the region is drawn at the
    # box's finest, 1e-4 of the diagonal, and says so (drawn: the slow test below).
    from gough_design.region import default_tolerance, raised_default

    box = "[[box]]\nmin = [-0.05, -0.05, 0.95]\nmax = [0.05, 0.05, 1.05]\n"
    text = ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + box + clearance(0.05)
    p = problem_of(text)
    finest = 1e-4 * math.hypot(0.06, 0.06)
    assert default_tolerance(p) == pytest.approx(finest, rel=1e-12)
    said = raised_default(p)
    assert said is not None and f"{finest:.3g}" in said and "leg_clearance" in said
    # On segments alone nothing is raised.
    plain = problem_of(ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + SEGMENT + clearance(0.05))
    assert raised_default(plain) is None
    assert default_tolerance(plain) == pytest.approx(1e-6 * math.hypot(0.06, 0.06))
    # Asked finer by hand, it is still refused in one line, nothing written.
    path = tmp_path / "box.toml"
    path.write_text(text)
    finer = ["region", str(path), "-o", str(tmp_path / "s.geojson"), "--tolerance", "1e-6"]
    assert main(finer) == 2
    assert not (tmp_path / "s.geojson").exists()


@pytest.mark.slow
def test_boxes_drawn_by_default_keep_the_promise(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The region asked without a tolerance, against the test's own clearance (a 9^3
    # grid of the box's positions refined by SciPy) at the box's finest tolerance, and
    # the command line's note.
    box = "[[box]]\nmin = [-0.05, -0.05, 0.95]\nmax = [0.05, 0.05, 1.05]\n"
    text = ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + box + clearance(0.05)
    p = problem_of(text)
    finest = 1e-4 * math.hypot(0.06, 0.06)
    region = correct_region(p)
    assert region.tolerance == pytest.approx(finest, rel=1e-12)
    assert_promise(region[None], p, finest, 11)
    path = tmp_path / "box.toml"
    path.write_text(text)
    assert main(["region", str(path), "-o", str(tmp_path / "r.geojson")]) == 0
    err = capsys.readouterr().err
    assert f"drawn at a tolerance of {finest:.3g}, the finest constraint 1 (leg_clearance)" in err
    assert (tmp_path / "r.geojson").exists()


@pytest.mark.slow
def test_mixed_with_a_conic_kind_is_the_intersection() -> None:
    # leg_clearance (its own region) with leg_length (conics): the answer is the
    # intersection of the two regions drawn alone.
    base = ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + SEGMENT
    length = '\n[[constraint]]\nkind = "leg_length"\nmax = 1.13\n'
    tol = 2e-3
    both = correct_region(problem_of(base + clearance(0.05) + length), tol)
    assert both.method == "conics + certified contour"
    alone = correct_region(problem_of(base + clearance(0.05)), tol)[None]
    lengths = correct_region(problem_of(base + length), tol)[None]
    meet = alone.intersection(lengths)
    assert both[None].symmetric_difference(meet).area < 4 * tol * (meet.length + 1e-9)


@pytest.mark.slow
@settings(max_examples=examples(6), deadline=None)
@given(
    spacing=st.floats(1.0, 8.0),
    z=st.floats(0.6, 1.4),
    dx=st.floats(-0.4, 0.4),
    m=st.floats(0.02, 0.1),
)
def test_close_pairs_of_legs(spacing: float, z: float, dx: float, m: float) -> None:
    # Legs in pairs a few degrees apart at the base, crossing over at the platform: the
    # closest points inside both axes, at a pose inside the segment.
    base, plat = [], []
    for c in (0, 120, 240):
        base += [c - spacing, c + spacing]
        plat += [c + 60 + spacing, c + 60 - spacing]
    text = (
        f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
        + plane((0.2, 1.2), (0.2, 1.2))
        + f"[[segment]]\nfrom = [{dx}, 0.0, {z}]\nto = [{-dx}, 0.1, {z + 0.1}]\n"
        + clearance(m, "neighbours")
    )
    p = problem_of(text)
    tol = 1e-2
    assert_promise(correct_region(p, tol)[None], p, tol, 25)


@pytest.mark.slow
def test_tightest_is_the_largest_clearance_a_design_allows() -> None:
    # The largest min any design of the rectangle allows: the truth's largest clearance
    # over a grid refined by the test's own search is at most the answer (within the
    # confirmation's 1e-6), and the design returned has that clearance.
    p = problem_of(ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + SEGMENT + clearance(0.05))
    answer = tightest(p, 1)
    assert answer["which"] == "min" and answer["confirmed"]
    d = answer["design"]
    at = float(true_clearance(p, np.array([d["R1"]]), np.array([d["r1"]]), pair_list(6, "all"))[0])
    assert abs(at - answer["bound"]) <= 1e-6 * at
    g = np.linspace(0.05, 0.3, 11)
    X, Y = np.meshgrid(g, g)
    best = float(true_clearance(p, X.ravel(), Y.ravel(), pair_list(6, "all")).max())
    assert best <= answer["bound"] * (1 + 1e-6)


@pytest.mark.slow
def test_region_of_a_tighter_minimum_is_inside() -> None:
    base = ROBOT + plane((0.05, 0.3), (0.05, 0.3)) + SEGMENT
    tol = 2e-3
    loose = correct_region(problem_of(base + clearance(0.04)), tol)[None]
    tight = correct_region(problem_of(base + clearance(0.06)), tol)[None]
    assert tight.difference(loose.buffer(2 * tol)).area == 0.0
    assert tight.area < loose.area


def test_pinned_items_are_the_joints_distance_at_sampled_points() -> None:
    # clearance_region._pinned: where it says the closest points of a pair are its base
    # (or platform) joints over a cell of designs and poses, the test's own segment
    # distance at sampled points of the cell is that joints' distance.
    from gough_design.certify.clearance_bnb import clearance_frame
    from gough_design.certify.clearance_region import _Items, _margin, _pinned
    from gough_design.workspace import pieces

    p = problem_of(DEMO_TOML + clearance(0.05))
    pairs = pair_list(6, "all")
    fr = clearance_frame(p, pairs)
    pcs = pieces(p)
    rng = np.random.default_rng(11)
    n = 4000
    lo_d = rng.uniform(0.0, 1.2, (n, 2))
    nodes = np.column_stack([lo_d, lo_d + rng.choice([0.004, 0.03, 0.2], (n, 1))])
    pose_lo = rng.uniform(0, 1, n) * rng.choice([0.0, 1.0], n)
    pose_hi = np.minimum(pose_lo + rng.choice([1 / 64, 1 / 8, 1.0], n), 1.0)
    it = _Items(
        np.arange(n),
        rng.integers(0, len(pairs), n),
        rng.integers(0, len(pcs), n),
        np.column_stack([pose_lo, np.zeros((n, 2))]),
        np.column_stack([pose_hi, np.zeros((n, 2))]),
    )
    hR, hr = 0.5 * (nodes[:, 2] - nodes[:, 0]), 0.5 * (nodes[:, 3] - nodes[:, 1])
    uc, hu = 0.5 * (it.lo + it.hi), 0.5 * (it.hi - it.lo)
    pinned = _pinned(fr, nodes, it, uc, hu, hR, hr, _margin(fr, nodes))
    assert 100 < pinned.sum() < n  # both answers occur
    w0 = np.asarray(p.robot.platform_dirs, float)
    for k in np.flatnonzero(pinned)[:300]:
        pc = pcs[it.piece[k]]
        i, j = pairs[it.pair[k]]
        x = rng.uniform(0, 1, (12, 3))
        R1 = nodes[k, 0] + x[:, 0] * (nodes[k, 2] - nodes[k, 0])
        r1 = nodes[k, 1] + x[:, 1] * (nodes[k, 3] - nodes[k, 1])
        lam = it.lo[k, 0] + x[:, 2] * (it.hi[k, 0] - it.lo[k, 0])
        C = pc.start + lam[:, None] * (pc.end - pc.start)
        w = w0 @ np.asarray(pc.rotation, float).T
        u = np.asarray(p.robot.base_dirs, float)
        A = R1[:, None, None] * u[None]
        B = C[:, None, :] + r1[:, None, None] * w[None]
        d = _axes(A[:, i], B[:, i], A[:, j], B[:, j])
        joints = np.minimum(
            np.linalg.norm(A[:, i] - A[:, j], axis=1), np.linalg.norm(B[:, i] - B[:, j], axis=1)
        )
        np.testing.assert_allclose(d, joints, rtol=1e-9, atol=1e-12)


def test_the_progress_line_of_the_subdivision_and_the_lines() -> None:
    # A region of the kind reports its progress: shares from 0 to 1 in order, the
    # subdivision's open boxes, then the sample lines drawn.
    p = problem_of(ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + SEGMENT + clearance(0.05))
    seen: list[tuple[float, str]] = []
    correct_region(p, 4e-3, progress=lambda share, text: seen.append((share, text)))
    shares = [s for s, _ in seen]
    assert all(0.0 <= s <= 1.0 for s in shares) and shares[-1] == 1.0
    assert all(b >= a for a, b in zip(shares, shares[1:], strict=False))
    assert any("design boxes open" in t for _, t in seen)
    assert any("sample lines" in t for _, t in seen)


@pytest.mark.slow
def test_sample_lines_guessed_in_small_batches_keep_the_promise(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The sample lines' guesses from their neighbours (PREDICT) at a tolerance where a
    # box has many lines, its graph boxes in batches of a few boxes and items: the
    # region keeps the promise against the truth computed here.
    from gough_design.certify import clearance_region as cr
    from gough_design.certify.contour import ContourStats

    monkeypatch.setattr(cr, "GRAPH_BATCH", 16)
    monkeypatch.setattr(cr, "GRAPH_ITEMS", 200)
    p = problem_of(ROBOT + plane((0.07, 0.13), (0.07, 0.13)) + SEGMENT + clearance(0.05))
    tol = 2e-4
    st = ContourStats()
    region = cr.clearance_region(p, 0.05, pair_list(6, "all"), p.plane.bounds, tol, st)
    assert st.extra.get("guesses", 0) > 0.3 * st.lines
    assert_promise(region, p, tol, 9, count=24)
