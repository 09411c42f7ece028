"""The conditioning's region (certify/conditioning_region.py) against independent truths.

The truth is written here: J built from the contract's definition (rows ``[n_i,
(CB_i x n_i) / length]``, ``CB_i = Rot r1 v_i`` with ``Rot`` rebuilt from the Euler
angles by SciPy, :mod:`gough_design.testing.reference`), its condition number by
``numpy.linalg.svd``, on a dense grid of lambda along each segment, the best sample
refined by ``scipy.optimize.minimize_scalar``.  Designs farther than the tolerance
from the region's boundary must have the region's verdict.
"""

from __future__ import annotations

import math
import tomllib
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from gough_design import correct_region
from gough_design.certify.conditioning_bnb import item_bounds
from gough_design.certify.conditioning_region import conditioning_region
from gough_design.certify.coupled import frame
from gough_design.demo import DEMO_TOML
from gough_design.errors import UnsupportedError
from gough_design.load import parse_problem
from gough_design.problem import Problem
from gough_design.testing import reference
from gough_design.tightest import tightest

LENGTH = 0.5


def conditioning(bound: float) -> str:
    return f'\n[[constraint]]\nkind = "conditioning"\nmax = {bound}\nlength = {LENGTH}\n'


def demo_with(
    plane: str | None = None, bound: float | None = 50.0, velocity: bool = False
) -> Problem:
    """The demo's robot and segments, its plane replaced, with the conditioning (unless
    ``bound`` is None) and the demo's leg_velocity (if ``velocity``)."""
    head = DEMO_TOML.split("[[constraint]]")[0]
    if plane is not None:
        head = head.replace("R1 = [0.0, 2.0]\nr1 = [0.0, 2.0]", plane)
    tail = DEMO_TOML[DEMO_TOML.index("[[constraint]]") :] if velocity else ""
    return parse_problem(tomllib.loads(head + tail + (conditioning(bound) if bound else "")))


# --- the truth ---------------------------------------------------------------------


def conds(p: Problem, R1: float, r1: float, piece: reference.Piece, lam: Any) -> Any:
    """cond_2(J) at the design, at positions ``lam`` (K,) of a segment (numpy SVD)."""
    s = svals(p, R1, r1, piece, lam)
    with np.errstate(divide="ignore"):
        return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)


def svals(p: Problem, R1: float, r1: float, piece: reference.Piece, lam: Any) -> Any:
    """J's singular values (K, 6) at the design, at positions ``lam`` (K,) of a segment."""
    lam = np.atleast_1d(np.asarray(lam, float))
    C = reference.piece_point(piece, lam)  # (K, 3)
    rows = []
    for leg in range(p.robot.legs):
        u, v = reference.joint_dirs(p, leg)
        CB = r1 * (piece.rot @ v)
        AB = C + CB - R1 * u
        n = AB / np.linalg.norm(AB, axis=1)[:, None]
        rows.append(np.hstack([n, np.cross(CB, n) / LENGTH]))
    J = np.stack(rows, axis=1)  # (K, 6, 6)
    return np.linalg.svd(J, compute_uv=False)


def log_cond_gradient(
    p: Problem, piece: reference.Piece, d: Any, lam: float, h: float
) -> list[float]:
    """Central differences of ``log cond_2(J)`` along ``R1`` and ``r1`` at design ``d``."""
    out = []
    for j in (0, 1):
        e = np.zeros(2)
        e[j] = h
        up = math.log(float(conds(p, *(d + e), piece, lam)[0]))
        down = math.log(float(conds(p, *(d - e), piece, lam)[0]))
        out.append((up - down) / (2 * h))
    return out


def true_worst(p: Problem, R1: float, r1: float, samples: int = 1201) -> float:
    """The largest condition number over the segments: dense, then refined."""
    best = 0.0
    for piece in reference.pieces(p):
        lam = np.linspace(0.0, 1.0, samples)
        c = conds(p, R1, r1, piece, lam)
        k = int(np.argmax(c))
        best = max(best, float(c[k]))
        if not math.isfinite(best):
            return math.inf
        res = minimize_scalar(
            lambda x, piece=piece: -float(conds(p, R1, r1, piece, x)[0]),
            bounds=(lam[max(k - 1, 0)], lam[min(k + 1, samples - 1)]),
            method="bounded",
            options={"xatol": 1e-12},
        )
        best = max(best, -float(res.fun))
    return best


def disagreements(
    p: Problem, region: Any, bound: float, tol: float, n: int = 9
) -> list[tuple[float, float, float]]:
    """Grid designs farther than ``tol`` from the region's boundary whose verdict
    differs from the truth's: (R1, r1, true worst)."""
    x0, y0, x1, y1 = p.plane.bounds
    edge = region.boundary
    bad = []
    for R1 in np.linspace(x0, x1, n + 2)[1:-1]:
        for r1 in np.linspace(y0, y1, n + 2)[1:-1]:
            pt = shapely.Point(R1, r1)
            if not edge.is_empty and edge.distance(pt) <= tol:
                continue
            w = true_worst(p, float(R1), float(r1))
            if (w <= bound) != region.covers(pt):
                bad.append((float(R1), float(r1), w))
    return bad


# --- the enclosures ----------------------------------------------------------------


def _random_item_boxes(
    p: Any, rng: np.random.Generator, n_items: int, span: tuple[float, float], largest: float
) -> tuple[Any, ...]:
    """Random item boxes of ``p``: pieces, designs in ``span``^2, design and pose half
    widths 10^-5 to 10^largest about pose parameters t in [0.05, 0.95] (segments):
    ``(piece, design, rad, lo, hi, t, th)``, drawn from ``rng``."""
    piece = rng.integers(0, len(reference.pieces(p)), n_items)
    design = np.column_stack([rng.uniform(*span, n_items), rng.uniform(*span, n_items)])
    rad = 10 ** rng.uniform(-5, largest, (n_items, 1)) * np.ones((1, 2))
    t = rng.uniform(0.05, 0.95, n_items)
    th = 10 ** rng.uniform(-5, largest, n_items)
    lo = np.zeros((n_items, 3))
    hi = np.zeros((n_items, 3))
    lo[:, 0], hi[:, 0] = t - th, t + th
    return piece, design, rad, lo, hi, t, th


@pytest.mark.slow
def test_item_bounds_hold_at_points_of_the_boxes() -> None:
    """Every bound of ``item_bounds`` holds at random points of its box, and the
    gradient enclosure holds the central finite differences of ``log cond``."""
    p = demo_with()
    fr = frame(p)
    pcs = reference.pieces(p)
    rng, n_items = np.random.default_rng(7), 120
    piece, design, rad, lo, hi, t, th = _random_item_boxes(p, rng, n_items, (0.1, 2.0), -1.5)
    b = item_bounds(fr, piece, design, rad, lo, hi, LENGTH)
    finite_grads = 0
    h = 1e-7
    for k in range(n_items):
        pc = pcs[int(piece[k])]
        c = float(conds(p, design[k, 0], design[k, 1], pc, t[k])[0])
        assert b.centre_lower[k] <= c * (1 + 1e-9)
        assert b.upper_thin[k] >= c * (1 - 1e-9)
        for _ in range(4):
            d = design[k] + rng.uniform(-1, 1, 2) * rad[k]
            lam = t[k] + rng.uniform(-1, 1) * th[k]
            v = float(conds(p, d[0], d[1], pc, lam)[0])
            assert v <= b.upper[k] * (1 + 1e-9)
            at_centre = float(conds(p, d[0], d[1], pc, t[k])[0])
            assert at_centre >= b.lower_pose[k] * (1 - 1e-9)
            at_c = float(conds(p, design[k, 0], design[k, 1], pc, lam)[0])
            assert at_c <= b.upper_thin[k] * (1 + 1e-9)
            if np.all(np.isfinite(b.glo[k])):
                for j in (0, 1):
                    e = np.zeros(2)
                    e[j] = h
                    up = float(conds(p, *(d + e), pc, lam)[0])
                    dn = float(conds(p, *(d - e), pc, lam)[0])
                    g = (math.log(up) - math.log(dn)) / (2 * h)
                    slack = 1e-5 * (1 + abs(g))
                    assert b.glo[k, j] - slack <= g <= b.ghi[k, j] + slack
        finite_grads += bool(np.all(np.isfinite(b.glo[k])))
    assert finite_grads > 10  # the gradient is enclosed on the small boxes


def cond_points(p: Problem, R1: Any, r1: Any, piece: reference.Piece, where: Any) -> Any:
    """cond_2(J) at designs ``R1, r1`` (K,) and points ``where`` of a piece (K,) lambdas
    of a segment or (K, 3) positions in a box (numpy SVD, the contract's rows)."""
    C = reference.piece_point(piece, where)
    R1 = np.asarray(R1, float)[:, None]
    r1 = np.asarray(r1, float)[:, None]
    rows = []
    for leg in range(p.robot.legs):
        u, v = reference.joint_dirs(p, leg)
        CB = r1 * (piece.rot @ v)
        AB = C + CB - R1 * u
        n = AB / np.linalg.norm(AB, axis=1)[:, None]
        rows.append(np.hstack([n, np.cross(CB, n) / LENGTH]))
    s = np.linalg.svd(np.stack(rows, axis=1), compute_uv=False)
    return s[:, 0] / s[:, -1]


@pytest.mark.parametrize("workspace", ["segments", "box"])
def test_vertex_upper_holds_at_the_corners_and_points_of_its_boxes(
    workspace: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``item_bounds``' upper ends with the first-order form's vertex bound (docs/
    derivation.md, "The conditioning's region", 2d) hold the condition number at every
    corner and at random points of each item box ``D x B`` (``upper``) and of ``{c} x B``
    (``upper_thin``), on the demo's segments and on a box of positions; and the bound is
    not idle: on boxes of half width 0.01 to 0.1 it is finite where Weyl's is not, or
    smaller, on most items."""
    import gough_design.certify.conditioning_bnb as cb

    head = DEMO_TOML.split("[[constraint]]")[0]
    if workspace == "box":
        head = (
            head.split("[[segment]]")[0]
            + "[[box]]\nmin = [-0.2, -0.1, 0.9]\nmax = [0.2, 0.1, 1.2]\n"
        )
    p = parse_problem(tomllib.loads(head + conditioning(50.0)))
    fr = frame(p)
    pcs = reference.pieces(p)
    rng, n = np.random.default_rng(11), 150
    piece = rng.integers(0, len(pcs), n)
    design = rng.uniform(0.15, 1.9, (n, 2))
    rad = 10 ** rng.uniform(-2, -1, (n, 2))
    lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        pc = pcs[int(piece[k])]
        if pc.kind == "segment":
            a, b = sorted(rng.uniform(0, 1, 2))
            lo[k, 0], hi[k, 0] = a, b
        else:
            c = rng.uniform(pc.lo, pc.hi)
            h = rng.uniform(0.005, 0.05, 3)
            lo[k], hi[k] = np.maximum(c - h, pc.lo), np.minimum(c + h, pc.hi)
    b = item_bounds(fr, piece, design, rad, lo, hi, LENGTH)
    monkeypatch.setattr(cb, "VERTEX_UPPER", False)
    weyl = item_bounds(fr, piece, design, rad, lo, hi, LENGTH)
    sharper = 0
    for k in range(n):
        pc = pcs[int(piece[k])]
        box = pc.kind == "box"
        dims = 3 if box else 1
        # The corners of D x B, then random points of it.
        signs = (
            np.array(np.meshgrid(*[[-1.0, 1.0]] * (2 + dims), indexing="ij"))
            .reshape(2 + dims, -1)
            .T
        )
        u = np.vstack([signs, rng.uniform(-1, 1, (60, 2 + dims))])
        d = design[k] + u[:, :2] * rad[k]
        mid, half = 0.5 * (lo[k] + hi[k]), 0.5 * (hi[k] - lo[k])
        where = mid + u[:, 2:] * half[:dims] if box else mid[0] + u[:, 2] * half[0]
        v = cond_points(p, d[:, 0], d[:, 1], pc, where)
        assert v.max() <= b.upper[k] * (1 + 1e-9), k
        centre = np.broadcast_to(design[k], d.shape)
        v = cond_points(p, centre[:, 0], centre[:, 1], pc, where)
        assert v.max() <= b.upper_thin[k] * (1 + 1e-9), k
        assert b.upper[k] <= weyl.upper[k] and b.upper_thin[k] <= weyl.upper_thin[k]
        sharper += bool(b.upper[k] < weyl.upper[k])
    assert sharper > n // 2


# --- the region --------------------------------------------------------------------

NEAR = "R1 = [0.15, 0.3]\nr1 = [1.2, 1.8]"  # the cond = 50 curve crosses it, r1 ~ 1.46


@pytest.mark.slow
def test_region_matches_dense_sampling_away_from_its_boundary() -> None:
    p = demo_with(NEAR)
    tol = 4e-2
    region = conditioning_region(p, LENGTH, 50.0, p.plane.bounds, tol)
    assert region.is_valid
    assert 0 < region.area < p.plane.area  # the curve crosses the rectangle
    assert disagreements(p, region, 50.0, tol) == []


@pytest.mark.slow
def test_a_tighter_max_gives_a_subset() -> None:
    p = demo_with(NEAR)
    tol = 4e-2
    loose = conditioning_region(p, LENGTH, 50.0, p.plane.bounds, tol)
    tight = conditioning_region(p, LENGTH, 40.0, p.plane.bounds, tol)
    assert tight.area < loose.area
    # Each within tol of its true boundary: the tighter one inside the looser's buffer.
    assert tight.difference(loose.buffer(2 * tol)).area == 0.0


def test_region_refuses_tolerances_below_its_floor() -> None:
    # A tolerance below the kind's floor (1e-3 of the rectangle's shorter side, the
    # coarsest tolerance region draws at) is refused in one line, before any work,
    # saying what to pass; asked without one, the region is drawn at the floor.
    from gough_design.region import default_tolerance, raised_default

    p = demo_with()
    with pytest.raises(UnsupportedError, match=r"^--tolerance: the conditioning's region") as err:
        correct_region(p, tolerance=1e-3)
    assert "\n" not in str(err.value)
    assert "pass --tolerance 0.002 or coarser" in str(err.value)
    assert default_tolerance(p) == pytest.approx(2e-3)
    assert "(conditioning)" in (raised_default(p) or "")


def test_region_cli_refusals_are_one_line_exit_2_and_write_nothing(
    tmp_path: Any, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``region`` below the floor, and past the work cap (MAX_WORK made tiny): one line
    on standard error, exit status 2, no traceback, no output file."""
    import gough_design.certify.conditioning_region as engine
    from gough_design.cli import main

    path = tmp_path / "p.toml"
    head = DEMO_TOML.split("[[constraint]]")[0]
    path.write_text(head.replace("R1 = [0.0, 2.0]\nr1 = [0.0, 2.0]", NEAR) + conditioning(50.0))
    out = tmp_path / "r.geojson"
    status = main(["region", str(path), "-o", str(out), "--tolerance", "1e-4"])
    err = capsys.readouterr().err
    assert status == 2 and len(err.splitlines()) == 1, err
    assert "pass --tolerance 0.00015 or coarser" in err and "Traceback" not in err
    assert not out.exists()
    monkeypatch.setattr(engine, "MAX_WORK", 500)
    status = main(["region", str(path), "-o", str(out)])
    # The notes printed as the work started (its cost), then the error in one line.
    lines = capsys.readouterr().err.splitlines()
    assert lines and all(line.startswith("gough-design: note: ") for line in lines[:-1])
    err = lines[-1]
    assert status == 2 and err.startswith("gough-design: error: "), lines
    assert "conditioning: the region stopped at" in err and "Traceback" not in err
    assert not out.exists()


def _boundary_points(region: Any, bounds: tuple[float, ...], tol: float, n: int) -> Any:
    """About ``n`` points of the region's boundary, farther than ``2 tol`` from the
    rectangle's sides (where the region's edge is the rectangle's)."""
    x0, y0, x1, y1 = bounds
    edge = region.boundary
    pts = [edge.interpolate(f, normalized=True) for f in np.linspace(0, 1, 8 * n)]
    inner = [
        (q.x, q.y)
        for q in pts
        if x0 + 2 * tol < q.x < x1 - 2 * tol and y0 + 2 * tol < q.y < y1 - 2 * tol
    ]
    return inner[:: max(1, len(inner) // n)]


@pytest.mark.slow
def test_region_at_the_working_tolerance_keeps_its_promise() -> None:
    """Through ``correct_region`` asked without a tolerance (drawn at the kind's floor,
    the coarsest working tolerance: 1e-3 of the shorter side) on a part of the demo's
    plane across its curve: every grid design farther
    than the tolerance from the boundary has the truth's verdict, and every boundary
    point has, within the tolerance, designs on both sides of ``max`` by the truth
    (the test's own worst condition number: dense sampling refined by
    minimize_scalar), and its progress reported."""
    p = demo_with(NEAR)
    seen: list[tuple[float, str]] = []
    answer = correct_region(p, progress=lambda s, t: seen.append((s, t)))
    # The progress: the subdivision, then the lines, never backwards, to the end.
    shares = [s for s, _ in seen]
    assert shares == sorted(shares) and shares[-1] == 1.0
    assert any("design boxes open" in t for _, t in seen)
    assert any("sample lines" in t for _, t in seen)
    tol = answer.working_tolerance
    assert tol == pytest.approx(1e-3 * 0.15)
    region = answer[None]
    assert region.is_valid and 0 < region.area < p.plane.area
    assert disagreements(p, region, 50.0, tol, n=4) == []
    pts = _boundary_points(region, p.plane.bounds, tol, 8)
    assert len(pts) >= 6
    for x, y in pts:
        # The curve is steep in R1 here (h rises as R1 falls): its two sides along R1.
        left = true_worst(p, x - 0.99 * tol, y)
        right = true_worst(p, x + 0.99 * tol, y)
        assert left >= 50.0 >= right, (x, y, left, right)


def _mixed_verdicts_hold(
    p: Problem, plane: str, region: Any, tol: float, bound: float, rows: Any
) -> set[tuple[bool, bool]]:
    """At the points of a grid (5 columns over the plane's ``R1``, ``rows`` of ``r1``)
    farther than ``tol`` from the region's boundary: the region holds the point exactly
    where the velocity's reference and the conditioning's truth (``<= bound``) both do.
    Returns the pairs of verdicts seen."""
    x0, _, x1, _ = p.plane.bounds
    edge = region.boundary
    velocity_only = demo_with(plane, bound=None, velocity=True)
    seen = set()
    for R1 in np.linspace(x0, x1, 7)[1:-1]:
        for r1 in rows:
            pt = shapely.Point(R1, r1)
            if not edge.is_empty and edge.distance(pt) <= tol:
                continue
            speed_ok = bool(
                reference.feasible(velocity_only, None, np.array([R1]), np.array([r1]))[0]
            )
            cond_ok = true_worst(p, float(R1), float(r1)) <= bound
            assert region.covers(pt) == (speed_ok and cond_ok), (R1, r1)
            seen.add((speed_ok, cond_ok))
    return seen


@pytest.mark.slow
def test_region_mixed_with_the_demos_leg_velocity_is_the_intersection(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # A plane where the velocity's boundary crosses and cond <= 20 holds everywhere
    # (4 to 8 by the truth below): the mixed region is the velocity's, the conditioning's
    # subdivision proving its part inner.
    from gough_design.constraints import conditioning as kind

    monkeypatch.setattr(kind, "FINEST_TOLERANCE", 0.0)
    plane = "R1 = [1.6, 2.0]\nr1 = [0.25, 0.65]"
    p = demo_with(plane, bound=20.0, velocity=True)
    tol = 1e-2
    region = correct_region(p, tolerance=tol)[None]
    assert region.is_valid
    x0, y0, x1, y1 = p.plane.bounds
    grid = np.linspace(y0, y1, 7)[1:-1]
    seen = _mixed_verdicts_hold(p, plane, region, tol, 20.0, grid)
    assert {speed for speed, _ in seen} == {True, False}  # the velocity's boundary crosses


@pytest.mark.slow
def test_tightest_on_the_conditioning_is_a_regular_design() -> None:
    p = demo_with()
    answer = tightest(p, 1)
    assert answer["kind"] == "conditioning" and answer["which"] == "max"
    d = answer["design"]
    truth = true_worst(p, d["R1"], d["r1"])
    assert math.isfinite(truth)  # never a singular design
    # The bound is the worst condition number at the design (the exact engine's).
    np.testing.assert_allclose(answer["bound"], truth, rtol=1e-5)
    # No design of a coarse grid does better (the truth's own search).
    best = min(
        true_worst(p, float(a), float(b), samples=201)
        for a in np.linspace(0.2, 2.0, 7)
        for b in np.linspace(0.2, 2.0, 7)
    )
    assert answer["bound"] <= best * (1 + 1e-6)
    # Unconfirmed: the region is not drawn at the confirming tolerance yet.
    assert answer["confirmed"] is False


# --- near singular poses -----------------------------------------------------------


@pytest.mark.slow
@settings(deadline=None)
@given(twist=st.floats(0.5, 4.0), z=st.floats(0.3, 1.2), bound=st.floats(200.0, 2000.0))
def test_region_near_singular_poses(twist: float, z: float, bound: float) -> None:
    # Platform joints straight above the base joints turned by a few degrees: J is
    # nearly singular where r1 = R1 (legs nearly parallel in pairs), the cond = max curve
    # a thin band about the diagonal.
    base = [0, 10, 120, 130, 240, 250]
    plat = [a + twist for a in base]
    text = (
        f"[robot]\nbase_angles_deg = {base}\nplatform_angles_deg = {plat}\n"
        "[plane]\nR1 = [0.6, 1.0]\nr1 = [0.6, 1.0]\n"
        f"[[segment]]\nfrom = [0.0, 0.0, {z}]\nto = [0.05, 0.0, {z + 0.05}]\n" + conditioning(bound)
    )
    p = parse_problem(tomllib.loads(text))
    tol = 2e-2
    region = conditioning_region(p, LENGTH, bound, p.plane.bounds, tol)
    assert region.is_valid
    assert disagreements(p, region, bound, tol, n=4) == []


# --- clusters of singular values (a symmetric hexapod) -----------------------------

SYMMETRIC = (
    "[robot]\nbase_angles_deg = [-15, 15, 105, 135, 225, 255]\n"
    "platform_angles_deg = [-45, 45, 75, 165, 195, 285]\n"
    "[plane]\nR1 = [0.2, 2.0]\nr1 = [0.2, 2.0]\n"
    # On the axis of the three-fold symmetry: J's singular values come in pairs.
    "[[segment]]\nfrom = [0.0, 0.0, 0.9]\nto = [0.0, 0.0, 1.2]\n"
    # Off the axis by a little: nearly double.
    "[[segment]]\nfrom = [0.0, 0.0, 1.0]\nto = [0.01, 0.005, 1.0]\n"
)


def test_cluster_gradient_holds_finite_differences_at_double_singular_values() -> None:
    """At the symmetric hexapod's neutral poses sigma_5 = sigma_6 (numpy's SVD says so
    here): no simple singular value, yet ``item_bounds`` encloses the design gradient
    of ``log cond`` through the cluster's subspace; central finite differences of the
    numpy-SVD condition number at random points of random boxes lie in it."""
    p = parse_problem(tomllib.loads(SYMMETRIC + conditioning(50.0)))
    fr = frame(p)
    pcs = reference.pieces(p)
    rng, n_items = np.random.default_rng(11), 24
    piece, design, rad, lo, hi, t, th = _random_item_boxes(p, rng, n_items, (0.3, 1.9), -2.5)
    b = item_bounds(fr, piece, design, rad, lo, hi, LENGTH)
    h = 1e-7
    double = finite = 0
    for k in range(n_items):
        pc = pcs[int(piece[k])]
        if pc.number == 1:  # on the axis: check the pair is there (the test's own SVD)
            C = reference.piece_point(pc, np.array([t[k]]))[0]
            rows = []
            for leg in range(6):
                u, v = reference.joint_dirs(p, leg)
                CB = design[k, 1] * (pc.rot @ v)
                AB = C + CB - design[k, 0] * u
                n = AB / np.linalg.norm(AB)
                rows.append(np.hstack([n, np.cross(CB, n) / LENGTH]))
            s = np.linalg.svd(np.array(rows), compute_uv=False)
            double += bool(abs(s[4] - s[5]) <= 1e-9 * s[0])
        if not np.all(np.isfinite(b.glo[k])):
            continue
        finite += 1
        # The box's corners (where the centre's vectors are farthest) and a random point.
        corners = [(sx, sy, sl) for sx in (-1, 1) for sy in (-1, 1) for sl in (-1, 1)]
        for sx, sy, sl in corners[:: 1 + k % 2] + [tuple(rng.uniform(-1, 1, 3))]:
            d = design[k] + np.array([sx, sy]) * rad[k]
            lam = t[k] + sl * th[k]
            for j in (0, 1):
                e = np.zeros(2)
                e[j] = h
                up = float(conds(p, *(d + e), pc, lam)[0])
                dn = float(conds(p, *(d - e), pc, lam)[0])
                g = (math.log(up) - math.log(dn)) / (2 * h)
                slack = 1e-5 * (1 + abs(g))
                assert b.glo[k, j] - slack <= g <= b.ghi[k, j] + slack, (k, j, g)
    assert double > 4  # the pairs are there
    assert finite > n_items // 2  # and the cluster encloses the gradient on most boxes


@settings(deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    symmetric=st.booleans(),
    size=st.floats(-3.5, -1.2),
)
def test_singular_value_brackets_hold_at_points_of_the_boxes(
    seed: int, symmetric: bool, size: float
) -> None:
    """``item_bounds``' brackets of sigma_1 and sigma_n over each item box ``D x B``
    (Weyl's and the gaps' own, docs/derivation.md, "The conditioning's region", 2b'),
    and its upper end of cond, hold the test's own SVD at the corners and at random
    points of random boxes: about the demo's cond = 50 curve (sigma_4..6 a cluster
    far below sigma_3) and at the symmetric hexapod's double singular values."""
    p = parse_problem(tomllib.loads(SYMMETRIC + conditioning(50.0))) if symmetric else demo_with()
    fr = frame(p)
    pcs = reference.pieces(p)
    rng, n = np.random.default_rng(seed), 12
    piece = rng.integers(0, len(pcs), n)
    span = ((0.3, 1.9), (0.3, 1.9)) if symmetric else ((0.1, 0.45), (0.05, 2.0))
    design = np.column_stack([rng.uniform(*span[0], n), rng.uniform(*span[1], n)])
    rad = 10.0 ** (size + rng.uniform(-0.3, 0.3, (n, 2)))
    t = rng.uniform(0.0, 1.0, n)
    th = 10.0 ** rng.uniform(-4.0, -1.0, n)
    lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
    lo[:, 0], hi[:, 0] = np.clip(t - th, 0.0, 1.0), np.clip(t + th, 0.0, 1.0)
    b = item_bounds(fr, piece, design, rad, lo, hi, LENGTH)
    corners = np.array([(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for k in range(n):
        u = np.vstack([corners, rng.uniform(-1, 1, (8, 3))])
        mid, half = 0.5 * (lo[k, 0] + hi[k, 0]), 0.5 * (hi[k, 0] - lo[k, 0])
        for R1, r1, lam in zip(
            design[k, 0] + u[:, 0] * rad[k, 0],
            design[k, 1] + u[:, 1] * rad[k, 1],
            mid + u[:, 2] * half,
            strict=True,
        ):
            s = svals(p, R1, r1, pcs[int(piece[k])], [lam])[0]
            s1_lo, s1_hi, sn_lo, sn_hi = b.sigma[k]
            assert s1_lo * (1 - 1e-9) <= s[0] <= s1_hi * (1 + 1e-9), (k, s, b.sigma[k])
            assert sn_lo * (1 - 1e-9) - 1e-12 <= s[-1] <= sn_hi * (1 + 1e-9), (k, s, b.sigma[k])
            assert s[0] / s[-1] <= b.upper[k] * (1 + 1e-9)


def test_cluster_gradient_is_tight_on_a_wider_box() -> None:
    """On the demo's curve at ``(0.1336, 1)`` (sigma_4..6 = 0.20, 0.072, 0.066 far below
    sigma_3 = 2.0) a design box of half width 0.0078 with a pose cell of 1/32 of the
    third segment from its start: Weyl's bound of ``||J - J_c||`` (about 0.07) exceeds
    sigma_6, so only each gap's own bound (2b') encloses the gradient; it excludes 0
    along R1 and holds the test's own finite differences."""
    p = demo_with()
    fr = frame(p)
    pc = reference.pieces(p)[2]
    lo, hi = np.zeros((1, 3)), np.zeros((1, 3))
    hi[0, 0] = 1.0 / 32
    c, w = np.array([0.1336, 1.0]), 0.0078
    b = item_bounds(fr, np.array([2]), c[None], np.full((1, 2), w), lo, hi, LENGTH)
    assert b.ghi[0, 0] < 0
    rng, h = np.random.default_rng(5), 1e-7
    for _ in range(12):
        d = c + rng.choice([-1.0, 1.0], 2) * w if rng.random() < 0.5 else c + rng.uniform(-w, w, 2)
        lam = rng.uniform(0.0, 1.0 / 32)
        for j, g in enumerate(log_cond_gradient(p, pc, d, lam, h)):
            assert b.glo[0, j] - 1e-5 <= g <= b.ghi[0, j] + 1e-5


def test_cluster_gradient_is_tight_on_the_demo_curve() -> None:
    """Near the demo's cond = 50 curve (sigma_5, sigma_6 about 0.01 apart) a design box
    of half width 1e-3 with a pose cell of 1e-3 gets a gradient enclosure that excludes
    0 along R1 and holds the finite differences of the test's own SVD."""
    p = demo_with()
    fr = frame(p)
    pcs = reference.pieces(p)
    seg = 2  # the third segment's start carries the worst pose there
    pc = pcs[seg]
    seg_len = float(np.linalg.norm(pc.hi - pc.lo))
    th = 1e-3 / seg_len
    lo = np.array([[0.0, 0.0, 0.0]])
    hi = np.array([[2 * th, 0.0, 0.0]])
    b = item_bounds(
        fr, np.array([seg]), np.array([[0.2, 1.46]]), np.full((1, 2), 1e-3), lo, hi, LENGTH
    )
    assert b.ghi[0, 0] < 0  # proved decreasing in R1
    rng = np.random.default_rng(3)
    h = 1e-7
    corners = [(sx, sy, sl) for sx in (-1, 1) for sy in (-1, 1) for sl in (0, 2)]
    for sx, sy, sl in corners + [(*rng.uniform(-1, 1, 2), rng.uniform(0, 2)) for _ in range(4)]:
        d = np.array([0.2 + sx * 1e-3, 1.46 + sy * 1e-3])
        lam = sl * th
        for j, g in enumerate(log_cond_gradient(p, pc, d, lam, h)):
            assert b.glo[0, j] - 1e-5 <= g <= b.ghi[0, j] + 1e-5


@pytest.mark.slow
def test_region_at_1e_3_matches_exact_verdicts_and_draws_graph_boxes() -> None:
    """At a tolerance of 1e-3 on a small square about the demo's curve (where sigma_5
    and sigma_6 are nearly double) the boundary is drawn by graph boxes (the cluster
    gradient), and every grid design farther than the tolerance from it has the
    verdict of the test's own worst condition number (dense sampling refined by
    minimize_scalar)."""
    from gough_design.certify.contour import ContourStats

    p = demo_with("R1 = [0.185, 0.215]\nr1 = [1.445, 1.475]")
    tol = 1e-3
    st = ContourStats()
    region = conditioning_region(p, LENGTH, 50.0, p.plane.bounds, tol, st)
    assert region.is_valid
    assert 0 < region.area < p.plane.area
    assert st.graph > 0 and st.small == 0
    assert st.extra["unconverged"] == 0
    assert disagreements(p, region, 50.0, tol, n=7) == []


def _dominance_holds(p: Problem, node: Any, cells: int, rng: np.random.Generator) -> int:
    """``conditioning_region._dominance_bound`` on the design box ``node`` (every
    segment in ``cells`` pose cells) against the test's own SVD: for every item ``a``,
    ``f(d, p) - f(d, p_b)`` (``f = log cond``, ``p_b`` the reference's centre) at the
    box's corners and random designs, at the cell's ends and random points, is at
    most the bound.  Returns how many items the bound drops."""
    from gough_design.certify import conditioning_region as CR
    from gough_design.certify.conditioning_bnb import _start

    fr = frame(p)
    pcs = reference.pieces(p)
    piece, lo, hi = _start(fr, cells)
    it = CR._Items(np.zeros(len(piece), np.int64), piece, lo, hi)
    box = np.array([node], float)
    _, _, glo, ghi, _, _, u_thin, l_centre = CR._bounds(fr, box, it, LENGTH)
    half = 0.5 * (box[0, 2:] - box[0, :2])
    dr = np.tile(half, (len(piece), 1))
    bound, ref = CR._dominance_bound(it.node, 1, u_thin, l_centre, glo, ghi, dr)
    rows = np.flatnonzero(np.isfinite(bound))
    if not len(rows):
        return 0
    b = int(ref[rows[0]])
    assert np.all(ref[rows] == b)
    mid = 0.5 * (box[0, :2] + box[0, 2:])
    corners = np.array([(x, y) for x in (-1, 1) for y in (-1, 1)], float)
    for u in np.vstack([corners, rng.uniform(-1, 1, (4, 2))]):
        R1, r1 = mid + u * half
        at_ref = math.log(
            float(conds(p, R1, r1, pcs[int(piece[b])], 0.5 * (lo[b, 0] + hi[b, 0]))[0])
        )
        for q in np.unique(piece[rows]):
            mine = rows[piece[rows] == q]
            lam = lo[mine, 0][:, None] + (hi[mine, 0] - lo[mine, 0])[:, None] * np.concatenate(
                [[0.0, 1.0], rng.uniform(0, 1, 4)]
            )
            f = np.log(conds(p, R1, r1, pcs[int(q)], lam.ravel())).reshape(lam.shape)
            worst = np.max(f, axis=1) - at_ref
            assert np.all(worst <= bound[mine] + 1e-9), (node, R1, r1, worst - bound[mine])
    return int(np.sum(CR._dominated(it.node, 1, u_thin, l_centre, glo, ghi, dr)))


def test_dominance_drops_items_on_the_flat_curve_and_only_those_below() -> None:
    """On the ``r1 ~ 0.04`` curve (``cond ~ 1 / r1`` at every pose: the separate
    spreads are wide, their difference is not) a third of the pose cells are proved
    below another, and the bound holds the test's own SVD."""
    dropped = _dominance_holds(
        demo_with(), [0.9961, 0.0391, 1.0039, 0.0469], 16, np.random.default_rng(3)
    )
    assert dropped >= 8


@settings(deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    where=st.sampled_from(["flat", "R1", "anywhere"]),
    size=st.floats(-3.5, -1.0),
    cells=st.sampled_from([4, 16, 64]),
)
def test_dominance_holds_against_sampling(seed: int, where: str, size: float, cells: int) -> None:
    """Random design boxes (on the demo's flat ``r1 ~ 0.04`` curve, on its ``R1 ~ 0.1 -
    0.27`` curve, anywhere in its plane) of half width ``10^size``: the dominance
    bound holds at every sampled design and pose."""
    rng = np.random.default_rng(seed)
    h = 10.0**size
    if where == "flat":
        c = (rng.uniform(0.3, 1.9), rng.uniform(0.03, 0.06))
    elif where == "R1":
        c = (rng.uniform(0.1, 0.27), rng.uniform(0.2, 1.9))
    else:
        c = (rng.uniform(0.05, 1.9), rng.uniform(0.05, 1.9))
    h = min(h, 0.9 * c[1])
    _dominance_holds(demo_with(), [c[0] - h, c[1] - h, c[0] + h, c[1] + h], cells, rng)


@pytest.mark.slow
def test_look_ahead_evaluates_fewer_items_for_the_same_region(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Each node's most promising item first (``conditioning_region._look_ahead``): a
    node it proves outer, and the items its ``G`` leaves below, are never evaluated.
    On a part of the demo's plane across the curve the region is the one drawn
    without it (their difference within the tolerance of both boundaries) from fewer
    item evaluations."""
    from gough_design.certify import conditioning_region as CR
    from gough_design.certify.contour import ContourStats

    p = demo_with("R1 = [0.15, 0.3]\nr1 = [1.2, 1.5]")
    tol = 0.005
    out = {}
    for on in (True, False):
        monkeypatch.setattr(CR, "LOOK_AHEAD", on)
        st_ = ContourStats()
        out[on] = (conditioning_region(p, LENGTH, 50.0, p.plane.bounds, tol, st_), st_.evaluations)
    (a, n_on), (b, n_off) = out[True], out[False]
    assert n_on < 0.9 * n_off, (n_on, n_off)
    diff = shapely.symmetric_difference(a, b)
    band = shapely.union(a.boundary, b.boundary).buffer(tol)
    assert shapely.difference(diff, band).area < 1e-9
    assert abs(a.area - b.area) < 0.05 * a.area


@pytest.mark.slow
def test_known_bounds_are_kept_for_the_same_region(monkeypatch: pytest.MonkeyPatch) -> None:
    """A node whose pose cells are halved keeps its box, so its items not halved keep
    their bounds (``conditioning_region._evaluate``): the same decisions, so the same
    region, boxes and lines, from fewer evaluations.  Across the ``r1 ~ 0.04`` curve,
    where cells are halved in place."""
    from gough_design.certify import conditioning_region as CR
    from gough_design.certify.contour import ContourStats

    p = demo_with("R1 = [0.9, 1.0]\nr1 = [0.0, 0.1]")
    out = {}
    for on in (True, False):
        monkeypatch.setattr(CR, "KEEP_KNOWN", on)
        st_ = ContourStats()
        region = conditioning_region(p, LENGTH, 50.0, p.plane.bounds, 0.01, st_)
        out[on] = (region, st_)
    (a, s_on), (b, s_off) = out[True], out[False]
    assert s_on.evaluations < 0.95 * s_off.evaluations, (s_on.evaluations, s_off.evaluations)
    for name in ("inner", "outer", "graph", "small", "lines", "slack_points"):
        assert getattr(s_on, name) == getattr(s_off, name), name
    assert a.area > 0.0
    assert shapely.symmetric_difference(a, b).area <= 1e-12 * a.area


@pytest.mark.slow
def test_region_mixed_is_drawn_only_where_the_velocity_leaves_designs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Across the velocity's boundary and the ``r1 ~ 0.04`` curve: the conditioning's
    subdivision leaves out the boxes farther than the tolerance from the velocity's
    region (``conditioning_region``'s ``mask``), and the answer is the same as the one
    drawn over the whole plane, and the truth's at points off both boundaries."""
    import gough_design.region as region_module
    from gough_design.certify.contour import ContourStats
    from gough_design.constraints import conditioning as kind

    monkeypatch.setattr(kind, "FINEST_TOLERANCE", 0.0)
    # Drawn at the tolerance asked (not 1e-3 of the short side): the test's time.
    monkeypatch.setattr(region_module, "working_tolerance", lambda problem, t: t)
    plane = "R1 = [1.2, 1.4]\nr1 = [0.0, 0.2]"
    p = demo_with(plane, velocity=True)
    tol = 1e-2
    region = correct_region(p, tolerance=tol)[None]
    assert region.is_valid and region.area > 0
    velocity = correct_region(demo_with(plane, bound=None, velocity=True), tolerance=tol)[None]
    whole, masked = ContourStats(), ContourStats()
    c = p.constraints[-1]
    plain = conditioning_region(p, c.length, c.max, p.plane.bounds, tol, whole)
    cut = conditioning_region(p, c.length, c.max, p.plane.bounds, tol, masked, mask=velocity)
    assert masked.extra["masked"] > 0
    assert masked.evaluations < whole.evaluations, (masked.evaluations, whole.evaluations)
    assert masked.graph < whole.graph
    # The same answer inside the velocity's region (the mask).
    inside = shapely.symmetric_difference(plain.intersection(velocity), cut.intersection(velocity))
    assert inside.area <= 1e-9
    # The curve r1 ~ 0.04 between the first two rows.
    seen = _mixed_verdicts_hold(p, plane, region, tol, 50.0, np.array([0.02, 0.07, 0.12, 0.17]))
    assert seen == {(True, True), (True, False), (False, True), (False, False)}


@pytest.mark.slow
@settings(deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    where=st.sampled_from(["flat", "R1", "anywhere"]),
    size=st.floats(0.05, 0.3),
    shape=st.sampled_from(["triangle", "disk", "sliver"]),
)
def test_a_mask_changes_nothing_inside_it(seed: int, where: str, size: float, shape: str) -> None:
    """Random parts of the demo's plane (across its two curves, or anywhere) and random
    masks (a triangle, a disk, a sliver narrower than the tolerance): inside the mask
    the region drawn with it is the one drawn without it, to the tolerance of their
    boundaries (``conditioning_region``'s ``mask``: only boxes farther than the
    tolerance from it are left out)."""
    rng = np.random.default_rng(seed)
    if where == "flat":
        c = (rng.uniform(0.3, 1.8), 0.04 + rng.uniform(-0.5, 0.5) * size)
    elif where == "R1":
        c = (0.2 + rng.uniform(-0.5, 0.5) * size, rng.uniform(0.3, 1.8))
    else:
        c = (rng.uniform(0.2, 1.8), rng.uniform(0.2, 1.8))
    x0, y0 = max(c[0] - size / 2, 0.0), max(c[1] - size / 2, 0.0)
    bounds = (x0, y0, x0 + size, y0 + size)
    tol = size / 50
    rect = shapely.box(*bounds)
    if shape == "triangle":
        mask = shapely.Polygon(rng.uniform(bounds[:2], bounds[2:], (3, 2))).buffer(0)
    elif shape == "disk":
        mask = shapely.Point(rng.uniform(bounds[:2], bounds[2:])).buffer(
            rng.uniform(0.1, 0.5) * size
        )
    else:
        a, b = rng.uniform(bounds[:2], bounds[2:], (2, 2))
        mask = shapely.LineString([a, b]).buffer(0.2 * tol)
    p = demo_with()
    plain = conditioning_region(p, LENGTH, 50.0, bounds, tol)
    cut = conditioning_region(p, LENGTH, 50.0, bounds, tol, mask=mask)
    a_in, b_in = plain.intersection(mask), cut.intersection(mask)
    diff = shapely.symmetric_difference(a_in, b_in)
    band = shapely.union(plain.boundary, cut.boundary).buffer(tol)
    assert shapely.difference(diff, band).area <= 1e-9 * rect.area, (bounds, mask.wkt)
    # Nothing of the mask's neighbourhood is left undecided: the answer there is as
    # large as without the mask.
    assert abs(a_in.area - b_in.area) <= 4 * tol * max(mask.length, tol), (a_in.area, b_in.area)
