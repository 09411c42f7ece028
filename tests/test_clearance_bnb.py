"""The leg clearance's branch and bound on the pose against dense sampling refined by SciPy.

The truths are computed here, independently of the package: the segment to
segment distance in closed form (written here: the two lines' stationary point
if inside, else the four ends against the other segment), then along each
segment of poses a dense grid of lambda refined by ``minimize_scalar``
around the best grid points; in a box of poses a grid of positions refined by
``scipy.optimize.minimize`` (L-BFGS-B, bounded).

The engine's enclosure must hold the truth (``lower`` at most every value
reached by the sampler) and its value must be reached at its witness and be
no worse than the sampler's (within the relative width asked).
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize, minimize_scalar

from gough_design import check
from gough_design.certify.clearance_bnb import clearance_frame, smallest_clearance
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem
from gough_design.problem import Problem
from gough_design.testing.reference import refined_min

HEAD = DEMO_TOML.split("[[segment]]")[0]
SEGMENTS = "[[segment]]" + DEMO_TOML.split("[[segment]]", 1)[1].split("[[constraint]]")[0]
BOXES = (
    "[[box]]\nmin = [-0.1, -0.1, 0.9]\nmax = [0.1, 0.1, 1.1]\n"
    "[[box]]\nmin = [-0.2, 0.0, 1.2]\nmax = [0.0, 0.2, 1.3]\neuler_deg = [0, 0, 15]\n"
)


def clearance(pairs: str = "all", m: float = 0.05) -> str:
    return f'\n[[constraint]]\nkind = "leg_clearance"\nmin = {m}\npairs = "{pairs}"\n'


def problem_of(text: str) -> Problem:
    return parse_problem(tomllib.loads(text))


def pairs_of(legs: int, which: str) -> list[tuple[int, int]]:
    if which == "all":
        return [(i, j) for i in range(legs) for j in range(i + 1, legs)]
    return sorted({tuple(sorted((i, (i + 1) % legs))) for i in range(legs)})  # type: ignore[misc]


# --- independent truths ---------------------------------------------------------------------


def point_segments(p: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances of points p to segments q0 q1 (rows), the projection clamped."""
    d = q1 - q0
    t = np.clip(np.einsum("nk,nk->n", p - q0, d) / np.einsum("nk,nk->n", d, d), 0.0, 1.0)
    return np.linalg.norm(p - q0 - t[:, None] * d, axis=1)


def axis_distances(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distances between segments a0 a1 and b0 b1 (rows): the squared distance is a convex
    quadratic over the unit square, so its minimum is the stationary point of the two
    lines (if it lies in the square) or on an edge of the square: one segment's end
    against the other segment."""
    u, v, w = a1 - a0, b1 - b0, a0 - b0
    uu, uv, vv = (np.einsum("nk,nk->n", x, y) for x, y in ((u, u), (u, v), (v, v)))
    uw, vw = np.einsum("nk,nk->n", u, w), np.einsum("nk,nk->n", v, w)
    den = uu * vv - uv * uv
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (uv * vw - vv * uw) / den
        t = (uu * vw - uv * uw) / den
    inside = (den > 1e-14 * uu * vv) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    s, t = np.where(inside, s, 0.0), np.where(inside, t, 0.0)
    interior = np.where(inside, np.linalg.norm(w + s[:, None] * u - t[:, None] * v, axis=1), np.inf)
    edges = np.minimum.reduce(
        [
            point_segments(a0, b0, b1),
            point_segments(a1, b0, b1),
            point_segments(b0, a0, a1),
            point_segments(b1, a0, a1),
        ]
    )
    out: np.ndarray = np.minimum(interior, edges)
    return out


def legs_at(p: Problem, R1: float, r1: float, C: np.ndarray, rot: np.ndarray):
    A = R1 * p.robot.base_dirs
    B = C + r1 * (p.robot.platform_dirs @ np.asarray(rot).T)
    return A, B


def clearance_at(p: Problem, R1: float, r1: float, C, rot, pairs) -> float:
    A, B = legs_at(p, R1, r1, np.asarray(C, float), rot)
    i, j = np.array(pairs).T
    return float(axis_distances(A[i], B[i], A[j], B[j]).min())


def truth_segments(p: Problem, R1: float, r1: float, pairs) -> float:
    best = math.inf
    for seg in p.segments:

        def g(lam: float, seg=seg) -> float:
            C = seg.start + lam * (seg.end - seg.start)
            return clearance_at(p, R1, r1, C, seg.rotation, pairs)

        grid = np.linspace(0.0, 1.0, 401)
        vals = np.array([g(x) for x in grid])
        for k in np.argsort(vals)[:3]:
            lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, 400)]
            r = minimize_scalar(g, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
            best = min(best, float(r.fun))
        best = min(best, float(vals.min()))
    return best


def truth_boxes(p: Problem, R1: float, r1: float, pairs, n: int = 11) -> float:
    best = math.inf
    for box in p.boxes:
        lo, hi = np.asarray(box.lo, float), np.asarray(box.hi, float)

        def g(x: np.ndarray, box=box) -> float:
            return clearance_at(p, R1, r1, x, box.rotation, pairs)

        axes = [np.linspace(lo[k], hi[k], n) for k in range(3)]
        pts = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
        vals = np.array([g(x) for x in pts])
        for k in np.argsort(vals)[:3]:
            r = minimize(g, pts[k], method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)))
            best = min(best, float(r.fun))
        best = min(best, float(vals.min()))
    return best


def engine(p: Problem, R1: float, r1: float, which: str):
    fr = clearance_frame(p, pairs_of(p.robot.legs, which))
    # check's settings: relative width 1e-6 of the squared clearance, floor min^2.
    return fr, smallest_clearance(fr, np.array([R1]), np.array([r1]), rel=1e-6, floor=0.05**2)


def witness_distance(p: Problem, fr, w, R1: float, r1: float) -> float:
    """The distance of the witness's pair at the witness's pose, by the truth's method."""
    from gough_design.workspace import pieces

    k = int(w.piece[0])
    pc = pieces(p)[k]
    C = pc.start + w.u[0][0] * (pc.end - pc.start) if pc.kind == "segment" else None
    if C is None:
        C = pc.start + w.u[0] * (pc.end - pc.start)
    i, j = fr.pairs[int(w.pair[0])]
    A, B = legs_at(p, R1, r1, C, pc.rotation)
    return float(axis_distances(A[i : i + 1], B[i : i + 1], A[j : j + 1], B[j : j + 1])[0])


DESIGNS = [(1.8, 0.3), (1.2, 0.9), (0.6, 1.5), (0.15, 1.9), (1.9, 0.1), (1.0, 1.0)]


@pytest.mark.parametrize("which", ["all", "neighbours"])
@pytest.mark.parametrize(("R1", "r1"), DESIGNS)
def test_segments_enclose_the_sampled_minimum(R1: float, r1: float, which: str) -> None:
    p = problem_of(HEAD + SEGMENTS + clearance(which))
    pairs = pairs_of(6, which)
    truth = truth_segments(p, R1, r1, pairs)
    fr, w = engine(p, R1, r1, which)
    assert w.converged[0]
    lower, upper = math.sqrt(w.lower[0]), math.sqrt(w.upper[0])
    # The bound holds below every value the sampler reached, the value is no worse.
    assert lower <= truth + 1e-12
    assert upper <= truth * (1 + 1e-6) + 1e-12
    # The value is reached at the witness (the truth's own distance there).
    np.testing.assert_allclose(witness_distance(p, fr, w, R1, r1), upper, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize(("R1", "r1"), [(1.0, 0.5), (1.5, 1.5)])
def test_long_segments_enclose_the_sampled_minimum(R1: float, r1: float) -> None:
    # Smallest distances inside the segments (LONG): the pose term's bound at work.
    p = problem_of(HEAD + LONG + clearance())
    truth = truth_segments(p, R1, r1, pairs_of(6, "all"))
    fr, w = engine(p, R1, r1, "all")
    assert w.converged[0]
    lower, upper = math.sqrt(w.lower[0]), math.sqrt(w.upper[0])
    assert lower <= truth + 1e-12
    assert upper <= truth * (1 + 1e-6) + 1e-12
    np.testing.assert_allclose(witness_distance(p, fr, w, R1, r1), upper, rtol=1e-8, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(("R1", "r1"), DESIGNS[:4])
def test_boxes_enclose_the_sampled_minimum(R1: float, r1: float) -> None:
    p = problem_of(HEAD + BOXES + clearance())
    pairs = pairs_of(6, "all")
    truth = truth_boxes(p, R1, r1, pairs)
    fr, w = engine(p, R1, r1, "all")
    assert w.converged[0]
    lower, upper = math.sqrt(w.lower[0]), math.sqrt(w.upper[0])
    assert lower <= truth + 1e-12
    # The sampler's local minimiser may stop short: the engine's value is no worse.
    assert upper <= truth * (1 + 1e-6) + 1e-12
    np.testing.assert_allclose(witness_distance(p, fr, w, R1, r1), upper, rtol=1e-8, atol=1e-12)


def test_check_on_boxes_names_the_pair_and_the_point() -> None:
    p = problem_of(HEAD + BOXES + clearance())
    R1, r1 = 1.2, 0.9
    rec = check(p, R1, r1)["constraints"][0]
    box = p.boxes[rec["pose"]["box"] - 1]
    i, j = rec["legs"]
    A, B = legs_at(p, R1, r1, np.array(rec["pose"]["point"]), box.rotation)
    at = float(axis_distances(A[i - 1 : i], B[i - 1 : i], A[j - 1 : j], B[j - 1 : j])[0])
    np.testing.assert_allclose(at, rec["min_distance"], rtol=1e-8)
    truth = truth_boxes(p, R1, r1, pairs_of(6, "all"), n=5)
    assert rec["min_distance"] <= truth * (1 + 1e-6) + 1e-12


def test_many_designs_in_chunks_match_one_at_a_time() -> None:
    # Past the items' limit the designs run in chunks; each the same as alone.
    p = problem_of(HEAD + SEGMENTS + clearance())
    fr = clearance_frame(p, pairs_of(6, "all"))
    rng = np.random.default_rng(3)
    R1, r1 = rng.uniform(0.05, 2.0, 600), rng.uniform(0.05, 2.0, 600)
    many = smallest_clearance(fr, R1, r1)
    assert many.converged.all()
    for k in (0, 299, 599):
        one = smallest_clearance(fr, R1[k : k + 1], r1[k : k + 1])
        np.testing.assert_allclose(many.upper[k], one.upper[0], rtol=1e-6)
        assert many.lower[k] <= one.upper[0] and one.lower[0] <= many.upper[k]


@pytest.mark.slow
@given(
    spacing=st.floats(0.5, 6.0),
    R1=st.floats(0.4, 1.6),
    r1=st.floats(0.2, 1.2),
    z=st.floats(0.6, 1.4),
    dx=st.floats(-0.4, 0.4),
)
def test_close_pairs_of_legs(spacing: float, R1: float, r1: float, z: float, dx: float) -> None:
    # Legs in pairs a few degrees apart at the base, crossing over at the platform: the
    # closest points inside both axes, at a pose inside the segment.
    base, plat = [], []
    for c in (0, 120, 240):
        base += [c - spacing, c + spacing]
        plat += [c + 60 + spacing, c + 60 - spacing]
    text = (
        f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
        "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
        f"[[segment]]\nfrom = [{dx}, 0.0, {z}]\nto = [{-dx}, 0.1, {z + 0.1}]\n" + clearance()
    )
    p = problem_of(text)
    pairs = pairs_of(6, "all")
    truth = truth_segments(p, R1, r1, pairs)
    fr, w = engine(p, R1, r1, "all")
    lower, upper = math.sqrt(w.lower[0]), math.sqrt(w.upper[0])
    assert w.converged[0]
    assert lower <= truth + 1e-12
    assert upper <= truth * (1 + 1e-6) + 1e-12
    np.testing.assert_allclose(witness_distance(p, fr, w, R1, r1), upper, rtol=1e-8, atol=1e-12)


#: Long sideways segments: the pose term (s - t) P moves the closest points, so pairs
#: have their smallest distance inside the segment (a dip a cell's ends do not see).
LONG = (
    "[[segment]]\nfrom = [-1.5, 0.0, 0.6]\nto = [1.5, 0.2, 0.6]\n"
    "[[segment]]\nfrom = [0.0, -1.5, 0.5]\nto = [0.2, 1.5, 1.5]\neuler_deg = [0, 0, 20]\n"
)


@pytest.mark.parametrize(
    ("text", "R1", "r1"),
    [
        pytest.param(HEAD + SEGMENTS, 1.8, 0.3, marks=pytest.mark.slow),
        (HEAD + LONG, 1.0, 0.5),  # about 1.5 s of CPU: the default run's one
        pytest.param(HEAD + LONG, 1.5, 1.5, marks=pytest.mark.slow),
    ],
)
@pytest.mark.slow
def test_a_cells_bound_is_below_its_sampled_minimum(text: str, R1: float, r1: float) -> None:
    # The heart of the proof: over a cell [a, b] of a segment, the bound from the two
    # ends (concavity after the pose term, tangent planes in (s, t)) is below the
    # pair's smallest squared distance in the cell, sampled densely and refined.
    # Cells around each pair's own minimum on each segment (on LONG, a dip inside).
    from gough_design.certify.clearance_bnb import _cell_bound, squared_distances

    p = problem_of(text + clearance())
    fr = clearance_frame(p, pairs_of(p.robot.legs, "all"))
    dips = 0
    for k, seg in enumerate(p.segments):
        for n, (i, j) in enumerate(fr.pairs):

            def g(lam: float, seg=seg, i=i, j=j) -> float:
                C = seg.start + lam * (seg.end - seg.start)
                A, B = legs_at(p, R1, r1, C, seg.rotation)
                return float(
                    axis_distances(A[i : i + 1], B[i : i + 1], A[j : j + 1], B[j : j + 1])[0]
                )

            grid = np.linspace(0.0, 1.0, 101)
            centre = grid[int(np.argmin([g(x) for x in grid]))]
            for width in (0.05, 0.3, 1.0):
                a, b = max(centre - width / 2, 0.0), min(centre + width / 2, 1.0)
                vals, least = refined_min(g, a, b)
                truth = least**2
                dips += truth < 0.999 * min(vals[0], vals[-1]) ** 2
                u = np.zeros((2, 3))
                u[:, 0] = a, b
                _, _, _, ell = squared_distances(
                    fr, np.full(2, R1), np.full(2, r1), np.full(2, n), np.full(2, k), u
                )
                K = np.array([fr.col2[k, 0] * (b - a) ** 2])
                bound = float(_cell_bound(ell[:1], ell[1:], K)[0])
                assert bound <= truth + 1e-12, (k, i, j, a, b, bound, truth)
    if LONG in text:
        assert dips > 0  # the case the pose term is for


@pytest.mark.slow
def test_choose_keeps_nodes_with_the_clearance_and_no_singular_design() -> None:
    # choose: leg_clearance has no region, so it is judged at each node (the kind's
    # verdict); the test's own truth at some nodes agrees, and the design chosen is not
    # singular (J keeps its rank at the sampled poses: numpy's rank, written here).
    from gough_design.choose import choose

    m = 0.3  # binding on part of the demo's region
    p = problem_of(DEMO_TOML + clearance(m=m))
    c = choose(p, nodes=120, objective="base_radius")
    assert c.check["feasible"]
    pairs = pairs_of(6, "all")
    rng = np.random.default_rng(0)
    for k in rng.choice(len(c.R1), 6, replace=False):
        truth = truth_segments(p, float(c.R1[k, 0]), float(c.r1[k, 0]), pairs)
        assert truth >= m * (1 - 1e-6)
        np.testing.assert_allclose(c.columns["ratio_2_leg_clearance"][k], m / truth, rtol=1e-5)
    R1, r1 = float(c.R1[c.best, 0]), float(c.r1[c.best, 0])
    for seg in p.segments:
        for lam in np.linspace(0.0, 1.0, 11):
            C = seg.start + lam * (seg.end - seg.start)
            A, B = legs_at(p, R1, r1, C, seg.rotation)
            n = (B - A) / np.linalg.norm(B - A, axis=1)[:, None]
            J = np.hstack([n, np.cross(B - C, n)])
            assert np.linalg.matrix_rank(J) == 6


@given(
    base=st.lists(st.floats(0.0, 360.0), min_size=3, max_size=3),
    plat=st.lists(st.floats(0.0, 360.0), min_size=3, max_size=3),
    start=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(0.3, 1.5)),
    end=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(0.3, 1.5)),
    yaw=st.floats(-40.0, 40.0),
    R1=st.floats(0.1, 2.0),
    r1=st.floats(0.1, 2.0),
    cell=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
)
@pytest.mark.slow
def test_a_random_cells_bound_is_below_its_sampled_minimum(
    base: list[float],
    plat: list[float],
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    yaw: float,
    R1: float,
    r1: float,
    cell: tuple[float, float],
) -> None:
    # The lemma of the proof on random robots, segments and cells: the bound from a
    # cell's two ends is below every pair's smallest squared distance in the cell.
    from gough_design.certify.clearance_bnb import _cell_bound, squared_distances

    text = (
        f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
        "[plane]\nR1 = [0.0, 2.0]\nr1 = [0.0, 2.0]\n"
        f"[[segment]]\nfrom = {list(start)}\nto = {list(end)}\neuler_deg = [0, 0, {yaw}]\n"
        + clearance()
    )
    p = problem_of(text)
    seg = p.segments[0]
    fr = clearance_frame(p, pairs_of(3, "all"))
    for n, (i, j) in enumerate(fr.pairs):

        def g(lam: float, i: int = int(i), j: int = int(j)) -> float:
            A, B = legs_at(p, R1, r1, seg.start + lam * (seg.end - seg.start), seg.rotation)
            return float(axis_distances(A[i : i + 1], B[i : i + 1], A[j : j + 1], B[j : j + 1])[0])

        # A cell around the pair's own sampled minimum (often inside: a dip).
        grid = np.linspace(0.0, 1.0, 41)
        centre = grid[int(np.argmin([g(x) for x in grid]))]
        a = max(centre - 0.3 * cell[0] - 1e-3, 0.0)
        b = min(centre + 0.3 * cell[1] + 1e-3, 1.0)
        _, least = refined_min(g, a, b)
        truth = least**2
        u = np.zeros((2, 3))
        u[:, 0] = a, b
        _, _, _, ell = squared_distances(
            fr, np.full(2, R1), np.full(2, r1), np.full(2, n), np.zeros(2, np.int64), u
        )
        K = np.array([fr.col2[0, 0] * (b - a) ** 2])
        bound = float(_cell_bound(ell[:1], ell[1:], K)[0])
        assert bound <= truth + 1e-12 * (1 + truth)


# --- the region's pointwise slack (certify/clearance_region.py) -----------------------


def test_closest_points_are_the_closed_form_of_the_test() -> None:
    # squared_distances (Ericson's clamping order) against the test's own closed form
    # (stationary point or the four ends against the other segment), on random designs,
    # pieces and poses, zero radii (a leg from the centre, coincident joints) included.
    from gough_design.certify.clearance_bnb import squared_distances
    from gough_design.workspace import pieces

    p = problem_of(HEAD + SEGMENTS + clearance())
    fr = clearance_frame(p, pairs_of(6, "all"))
    pcs = pieces(p)
    rng = np.random.default_rng(7)
    n = 3000
    R1, r1 = rng.uniform(-0.3, 2.0, n), rng.uniform(-0.3, 2.0, n)
    R1[:300], r1[300:600] = 0.0, 0.0
    pair = rng.integers(0, len(fr.pairs), n)
    piece = rng.integers(0, len(pcs), n)
    u = np.zeros((n, 3))
    u[:, 0] = rng.choice([0.0, 1.0, 0.5], n) * (np.arange(n) % 2) + rng.uniform(0, 1, n) * (
        1 - np.arange(n) % 2
    )
    g, s, t, _ = squared_distances(fr, R1, r1, pair, piece, u)
    truth = np.empty(n)
    for k in range(n):
        pc = pcs[piece[k]]
        A, B = legs_at(p, R1[k], r1[k], pc.start + u[k, 0] * (pc.end - pc.start), pc.rotation)
        i, j = fr.pairs[pair[k]]
        truth[k] = axis_distances(A[i : i + 1], B[i : i + 1], A[j : j + 1], B[j : j + 1])[0]
    np.testing.assert_allclose(g, truth**2, rtol=1e-9, atol=1e-13)
    assert ((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)).all()


@pytest.mark.slow
def test_a_width_and_a_target_keep_the_enclosure() -> None:
    # The region's slack asks for an absolute width per design and, away from the
    # target, a tenth of the distance to it: the sampled truth stays inside, the width
    # asked is met, and the side of the target is the truth's.
    from gough_design.certify.clearance_bnb import TARGET_SHARE, smallest_of_items

    p = problem_of(DEMO_TOML + clearance())
    fr = clearance_frame(p, pairs_of(6, "all"))
    m2 = 0.05**2
    designs = [(0.0965, 0.5), (0.0975, 0.5), (0.3, 0.099), (0.3, 0.1035), (1.2, 0.9)]
    R1 = np.array([d[0] for d in designs])
    r1 = np.array([d[1] for d in designs])
    width = np.full(len(R1), 1e-9)
    n_pairs, n_pieces = len(fr.pairs), len(p.segments)
    owner = np.repeat(np.arange(len(R1)), n_pairs * n_pieces)
    pair = np.tile(np.repeat(np.arange(n_pairs), n_pieces), len(R1))
    piece = np.tile(np.arange(n_pieces), len(R1) * n_pairs)
    w = smallest_of_items(
        fr, R1, r1, owner, pair, piece, rel=1e-12, floor=m2, width=width, target=m2
    )
    assert w.converged.all()
    for k, (a, b) in enumerate(designs):
        truth = truth_segments(p, a, b, pairs_of(6, "all")) ** 2
        assert w.lower[k] - 1e-12 <= truth <= w.upper[k] + 1e-12, (k, w.lower[k], truth)
        allowed = max(width[k], TARGET_SHARE * abs(m2 - w.upper[k]), 1e-12 * m2)
        assert w.upper[k] - w.lower[k] <= allowed * (1 + 1e-9)
        if abs(truth - m2) > 2 * width[k]:
            assert (w.upper[k] < m2) == (truth < m2)


@pytest.mark.slow
def test_a_prior_bound_drops_items_and_keeps_the_enclosure() -> None:
    # A lower bound known beforehand per item (here: the test's own per-pair truth
    # lowered by 1%): items far above the incumbent are dropped unevaluated, and the
    # enclosure still holds the sampled truth.
    from gough_design.certify.clearance_bnb import smallest_of_items

    p = problem_of(DEMO_TOML + clearance())
    pairs = pairs_of(6, "all")
    fr = clearance_frame(p, pairs)
    R1, r1 = np.array([0.3]), np.array([0.6])
    n_pairs, n_pieces = len(fr.pairs), len(p.segments)
    pair = np.repeat(np.arange(n_pairs), n_pieces)
    piece = np.tile(np.arange(n_pieces), n_pairs)
    truths = {}
    for n, (i, j) in enumerate(pairs):
        truths[n] = truth_segments(p, 0.3, 0.6, [(i, j)]) ** 2
    prior = np.array([0.99 * truths[int(n)] for n in pair])
    owner = np.zeros(len(pair), np.int64)
    w = smallest_of_items(fr, R1, r1, owner, pair, piece, rel=1e-9, floor=0.05**2, prior=prior)
    truth = min(truths.values())
    assert w.converged[0]
    assert w.lower[0] - 1e-12 <= truth <= w.upper[0] + 1e-12
    np.testing.assert_allclose(w.upper[0], truth, rtol=1e-6)


@pytest.mark.slow
def test_ends_first_keeps_the_enclosure_of_cells_and_skips_programs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # smallest_of_items on pose cells (the region's sample lines): each item is first
    # bounded from its cell's two ends (_ends_first). With and without that stage the
    # enclosure holds the test's truth (every item's cell sampled and refined by
    # minimize_scalar), and with it fewer of the hulls' programs are solved.
    import gough_design.certify.clearance_bnb as cb
    from gough_design.workspace import pieces

    rng = np.random.default_rng(4)
    pts = np.cumsum(rng.normal(0, 0.02, (13, 3)), axis=0) + [0.0, 0.0, 1.0]
    segs = "".join(
        f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\n"
        for a, b in zip(pts[:-1], pts[1:], strict=True)
    )
    p = problem_of(HEAD + segs + clearance())
    pairs = pairs_of(6, "all")
    fr = clearance_frame(p, pairs)
    pcs = pieces(p)
    designs = [(0.0965, 0.5), (0.3, 0.0972), (0.2, 0.25), (1.2, 0.9)]
    R1 = np.array([d[0] for d in designs])
    r1 = np.array([d[1] for d in designs])
    n_items = 16
    owner = np.repeat(np.arange(len(R1)), n_items)
    pair = rng.integers(0, len(pairs), len(owner))
    piece = rng.integers(0, len(pcs), len(owner))
    lo = np.zeros((len(owner), 3))
    hi = np.zeros((len(owner), 3))
    lo[:, 0] = rng.uniform(0, 0.8, len(owner)) * rng.choice([0.0, 1.0], len(owner))
    hi[:, 0] = np.minimum(lo[:, 0] + rng.choice([1 / 8, 1 / 2, 1.0], len(owner)), 1.0)
    truth = np.full(len(R1), np.inf)
    for k in range(len(owner)):
        i, j = pairs[pair[k]]
        pc = pcs[piece[k]]
        d = designs[owner[k]]

        def g(lam: float, pc=pc, d=d, i=i, j=j) -> float:
            A, B = legs_at(p, d[0], d[1], pc.start + lam * (pc.end - pc.start), pc.rotation)
            return float(axis_distances(A[i : i + 1], B[i : i + 1], A[j : j + 1], B[j : j + 1])[0])

        _, least = refined_min(g, lo[k, 0], hi[k, 0])
        truth[owner[k]] = min(truth[owner[k]], least**2)
    m2 = 0.05**2
    solved: list[int] = []
    real = cb.piece_clearance

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        solved.append(len(args[6]))
        return real(*args, **kwargs)

    monkeypatch.setattr(cb, "piece_clearance", counted)
    counts = []
    for on in (True, False):
        monkeypatch.setattr(cb, "ENDS_FIRST", on)
        solved.clear()
        w = cb.smallest_of_items(
            fr, R1, r1, owner, pair, piece, rel=1e-9, floor=m2, target=m2, cells=(lo, hi)
        )
        counts.append(sum(solved))
        assert w.converged.all()
        assert (w.lower - 1e-12 <= truth).all(), (w.lower, truth)
        assert (truth <= w.upper + 1e-12).all(), (w.upper, truth)
        assert ((w.upper < m2) == (truth < m2)).all()
    assert counts[0] < counts[1], counts


def test_segment_values_are_the_closed_form_of_the_test() -> None:
    # segment_values (the region's vertex values): the test's own segment distance at
    # random designs and poses of a long path's segments, and squared_distances' g to the
    # bit.
    from gough_design.certify.clearance_bnb import (
        segment_grid,
        segment_values,
        squared_distances,
    )
    from gough_design.workspace import pieces

    rng = np.random.default_rng(9)
    pts = np.cumsum(rng.normal(0, 0.2, (21, 3)), axis=0) * [1, 1, 0.3] + [0.0, 0.0, 1.0]
    segs = "".join(
        f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\n"
        for a, b in zip(pts[:-1], pts[1:], strict=True)
    )
    p = problem_of(HEAD + segs + clearance())
    fr = clearance_frame(p, pairs_of(6, "all"))
    pcs = pieces(p)
    n = 400
    R1, r1 = rng.uniform(0, 2, n), rng.uniform(0, 2, n)
    pair, piece = rng.integers(0, 15, n), rng.integers(0, len(pcs), n)
    lam = rng.uniform(0, 1, n) * rng.choice([0.0, 1.0, 1.0], n)
    g = segment_values(fr, R1, r1, pair, piece, lam)
    u = np.zeros((n, 3))
    u[:, 0] = lam
    assert np.array_equal(g, squared_distances(fr, R1, r1, pair, piece, u)[0])
    truth = np.empty(n)
    for k in range(n):
        pc = pcs[piece[k]]
        A, B = legs_at(p, R1[k], r1[k], pc.start + lam[k] * (pc.end - pc.start), pc.rotation)
        i, j = fr.pairs[pair[k]]
        truth[k] = axis_distances(A[i : i + 1], B[i : i + 1], A[j : j + 1], B[j : j + 1])[0]
    np.testing.assert_allclose(g, truth**2, rtol=1e-9, atol=1e-13)
    # segment_grid (the children's vertex values): the same items at 3 designs and poses
    # each, to the bit of segment_values at the same points (the truth above).
    m = n // 4
    cols = rng.integers(0, n, (m, 3))  # other items' designs and poses, these items' legs
    cols[:, 0] = np.arange(m)
    grid = segment_grid(fr, R1[cols], r1[cols], pair[:m], piece[:m], lam[cols])
    assert grid.shape == (m, 3)
    flat = segment_values(
        fr,
        R1[cols].ravel(),
        r1[cols].ravel(),
        np.repeat(pair[:m], 3),
        np.repeat(piece[:m], 3),
        lam[cols].ravel(),
    )
    assert np.array_equal(grid.ravel(), flat)
    np.testing.assert_allclose(grid[:, 0], truth[:m] ** 2, rtol=1e-9, atol=1e-13)
