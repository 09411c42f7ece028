"""Properties of the exact engine over wide random problems (gough_design.testing.strategies).

For every drawn problem and tolerance:

1. the region is GEOS-valid, inside the rectangle (1e-12 relative), and has
   no zero-area parts or rings and no slivers (a polygon or hole whose area is
   below tolerance * perimeter, where the rectangle is 20 tolerances wide);
2. at random designs farther than 3 tolerances from its boundary, membership
   agrees with ``check`` and with the brute-force reference (gough_design.testing.reference);
   designs whose worst ratio is within 1e-6 of its bound are not judged;
3. its area agrees with a dense grid of the reference's verdict, up to the
   grid cells the boundary cuts;
4. ``check``'s worst values agree with the reference (rel 1e-9).

The judges return lists of disagreements, so that a hunt script can run them
over many problems; the tests assert the lists are empty.  Cases of known,
reported defects are pinned below as strict ``xfail`` examples (a fix makes
one pass, which fails the run until it moves to ``FIXED``); the properties
themselves stay live.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry.base import BaseGeometry
from test_check import assert_check_matches

from gough_design import (
    Box,
    DesignPlane,
    JointAngle,
    LegVelocity,
    Problem,
    Robot,
    Segment,
    check,
    correct_region,
)
from gough_design.testing import reference as ref
from gough_design.testing import strategies as S

#: Tolerances as a share of the diagonal: None is the default (1e-6).
SHARES = (None, None, 1e-5, 1e-3, 1e-2)
#: Designs whose worst ratio is this close to the bound are not judged.
NEAR = 1e-6
FAR = 3.0  # judge designs farther than FAR tolerances from the boundary


def tolerance_of(problem: Problem, share: float | None) -> float:
    return (share if share is not None else 1e-6) * problem.plane.diagonal


def sub_problem(problem: Problem, key: int | None) -> Problem:
    """The problem of one design plane: a per-leg plane is the one-leg problem."""
    if key is None:
        return problem
    k = key - 1
    robot = Robot(problem.robot.base_dirs[k : k + 1], problem.robot.platform_dirs[k : k + 1])
    cs = tuple(
        LegVelocity(c.bound(k), c.velocities) if isinstance(c, LegVelocity) else c
        for c in problem.constraints
    )
    return dataclasses.replace(problem, robot=robot, constraints=cs)


def check_margin(answer: dict) -> float:
    """The largest relative violation in a ``check`` answer (<= 0: feasible)."""
    out = -math.inf
    for row in answer["constraints"]:
        if row["kind"] == "leg_velocity":
            out = max(out, row["max_ratio"] - 1.0)
        elif row["kind"] == "joint_angle":
            out = max(out, row["max_angle_deg"] / row["_bound"] - 1.0)
        else:
            lo, hi = row["_bound"]
            if lo is not None and lo > 0:
                out = max(out, (lo - row["min_length"]) / lo)
            if hi is not None:
                out = max(out, (row["max_length"] - hi) / hi)
    return out


def checked(problem: Problem, R1: float, r1: float) -> tuple[bool, float]:
    """``check``'s verdict and margin at one design of a shared-plane problem."""
    answer = check(problem, R1, r1)
    for row, c in zip(answer["constraints"], problem.constraints, strict=True):
        if isinstance(c, JointAngle):
            row["_bound"] = c.max_deg
        elif not isinstance(c, LegVelocity):
            row["_bound"] = (c.min, c.max)
    return answer["feasible"], check_margin(answer)


# --- the judges ----------------------------------------------------------------------------


def geometry_problems(problem: Problem, region: BaseGeometry, tol: float) -> list[str]:
    """Property 1: valid, inside the rectangle, no zero-area parts, no slivers."""
    out = []
    if not shapely.is_valid(region):
        out.append(f"invalid geometry: {shapely.is_valid_reason(region)}")
    x0, y0, x1, y1 = problem.plane.bounds
    if not region.is_empty:
        xy = shapely.get_coordinates(region)
        scale = max(abs(x0), abs(x1), abs(y0), abs(y1), problem.plane.diagonal)
        slack = 1e-12 * scale
        over = max(
            x0 - xy[:, 0].min(), xy[:, 0].max() - x1, y0 - xy[:, 1].min(), xy[:, 1].max() - y1
        )
        if over > slack:
            out.append(f"region leaves the rectangle by {over:.3e} (bounds {region.bounds})")
    out += S.sliver_parts(region, tol, min(x1 - x0, y1 - y0))
    return out


def near_truth(problem: Problem, key: int | None, x: float, y: float, tol: float) -> bool:
    """Whether the reference's verdict changes within ``tol`` of a design (16 directions).

    Such a design may be on either side: parts and holes no wider than the
    tolerance may be left out (only a design far from the region's boundary
    is judged, but an empty region, or one without that part, has no
    boundary near it).
    """
    x0, y0, x1, y1 = problem.plane.bounds
    t = 2 * np.pi * np.arange(17) / 16
    X = np.clip(x + np.r_[0.0, tol * np.cos(t[:16])], x0, x1)
    Y = np.clip(y + np.r_[0.0, tol * np.sin(t[:16])], y0, y1)
    s = ref.slack(problem, key, X, Y) <= 0
    return bool(s.any() and not s.all())


def membership_problems(
    problem: Problem,
    key: int | None,
    region: BaseGeometry,
    tol: float,
    rng: np.random.Generator,
    *,
    points: int = 40,
    reference_points: int = 12,
    local: bool = False,
) -> list[str]:
    """Property 2: membership against ``check`` and the reference, far from the boundary.

    ``local``: half the designs are drawn near the answer and the workspace's
    scale (the box around the region and [-4, 4]^2, within the rectangle), the
    other half over the rectangle: on a rectangle 1e4 times the workspace's
    size a uniform draw would hardly ever come near a small region.
    """
    x0, y0, x1, y1 = problem.plane.bounds
    R1 = rng.uniform(x0, x1, 4 * points)
    r1 = rng.uniform(y0, y1, 4 * points)
    if local:
        a0, b0, a1, b1 = (-4.0, -4.0, 4.0, 4.0) if region.is_empty else region.bounds
        pad = 5 * tol
        a0, b0 = max(x0, min(a0, -4.0) - pad), max(y0, min(b0, -4.0) - pad)
        a1, b1 = min(x1, max(a1, 4.0) + pad), min(y1, max(b1, 4.0) + pad)
        half = 2 * points
        # Interleaved, so that the first points (those the reference judges) mix both.
        R1[::2], r1[::2] = rng.uniform(a0, a1, half), rng.uniform(b0, b1, half)
    if not region.is_empty:
        far = shapely.distance(region.boundary, shapely.points(R1, r1)) > FAR * tol
        R1, r1 = R1[far][:points], r1[far][:points]
    else:
        R1, r1 = R1[:points], r1[:points]
    inside = shapely.contains_xy(region, R1, r1)
    one = sub_problem(problem, key)
    out = []
    for x, y, ins in zip(R1, r1, inside, strict=True):
        ok, margin = checked(one, float(x), float(y))
        if abs(margin) > NEAR and ok != ins and not near_truth(problem, key, x, y, tol):
            out.append(
                f"plane {key} design ({float(x)!r}, {float(y)!r}): region says "
                f"{'in' if ins else 'out'}, check says {'feasible' if ok else 'infeasible'} "
                f"(margin {margin:.3e})"
            )
    n = reference_points
    margin = ref.slack(problem, key, R1[:n], r1[:n])
    for x, y, ins, m in zip(R1[:n], r1[:n], inside[:n], margin, strict=True):
        if abs(m) > NEAR and (m <= 0) != ins and not near_truth(problem, key, x, y, tol):
            out.append(
                f"plane {key} design ({float(x)!r}, {float(y)!r}): region says "
                f"{'in' if ins else 'out'}, reference margin {m:.3e}"
            )
    return out


def area_problems(
    problem: Problem, key: int | None, region: BaseGeometry, tol: float, *, cells: int = 24
) -> list[str]:
    """Property 3: the area against a grid of the reference's verdicts.

    Cells the region's boundary cuts (and cells whose centre the reference
    cannot decide, or where it decides a second point or a corner otherwise)
    may go either way; every other cell is wholly in or out
    of a correct region, and its centre tells which.
    """
    x0, y0, x1, y1 = problem.plane.bounds
    hx, hy = (x1 - x0) / cells, (y1 - y0) / cells
    gx, gy = np.meshgrid(x0 + hx * (np.arange(cells) + 0.5), y0 + hy * (np.arange(cells) + 0.5))
    gx, gy = gx.ravel(), gy.ravel()
    margin = ref.slack(problem, key, gx, gy)
    # A second point of each cell: where the two verdicts differ the true
    # boundary crosses the cell, which is then not sure (a centre may lie on
    # a feasible set of zero area, such as a line where a leg vector vanishes).
    other = ref.slack(problem, key, gx + 0.3 * hx, gy + 0.2 * hy)
    # And its corners: a band thinner than a cell along its diagonal (a
    # sliver the answer may leave out) holds the centre and the second point.
    corners = [
        ref.slack(problem, key, gx + sx * 0.5 * hx, gy + sy * 0.5 * hy)
        for sx in (-1, 1)
        for sy in (-1, 1)
    ]
    half = 0.5 * math.hypot(hx, hy) + 2 * tol
    if region.is_empty:
        cut = np.zeros(gx.shape, bool)
    else:
        cut = shapely.distance(region.boundary, shapely.points(gx, gy)) <= half
    differs = (margin <= 0) != (other <= 0)
    for corner in corners:
        differs |= (margin <= 0) != (corner <= 0)
    unsure = cut | (np.abs(margin) <= NEAR) | differs
    estimate = np.count_nonzero((margin <= 0) & ~unsure) * hx * hy
    slack = np.count_nonzero(unsure) * hx * hy
    out = []
    # A sure cell is wholly in or out of a correct region, as its centre says;
    # the unsure ones may hold any share of it.
    area = region.area
    if not estimate - 1e-9 * hx * hy <= area <= estimate + slack + 1e-9 * hx * hy:
        out.append(
            f"plane {key}: area {area:.6g}, the reference grid {estimate:.6g} "
            f"+ up to {slack:.3g} in {np.count_nonzero(unsure)} cut or undecided cells"
        )
    return out


def judge(
    problem: Problem,
    share: float | None,
    seed: int,
    *,
    points: int = 40,
    reference_points: int = 12,
    area: bool = True,
    cells: int = 24,
    local: bool = False,
) -> list[str]:
    """Every property at once; the disagreements (empty: none).

    ``local``: membership also near the region (see :func:`membership_problems`)."""
    tol = tolerance_of(problem, share)
    regions = correct_region(problem, None if share is None else tol)
    out = []
    if list(regions) != list(problem.plane_keys):
        out.append(f"planes {list(regions)}, expected {list(problem.plane_keys)}")
    rng = np.random.default_rng(seed)
    # The budget of designs is for the whole problem, shared among its planes.
    n = len(regions)
    points, reference_points = -(-points // n), -(-reference_points // n)
    for key, region in regions.items():
        out += [f"plane {key}: {m}" for m in geometry_problems(problem, region, tol)]
        out += membership_problems(
            problem,
            key,
            region,
            tol,
            rng,
            points=points,
            reference_points=reference_points,
            local=local,
        )
        if area:
            out += area_problems(problem, key, region, tol, cells=cells)
    return out


def report(problems: list[str]) -> str:
    return "\n".join(problems[:12]) + f"\n({len(problems)} disagreements)"


# --- the properties ------------------------------------------------------------------------

seeds = st.integers(0, 2**32 - 1)
# The heavier properties run two thirds of the profile's examples (8 by default).
# They do not shrink: one heavy example takes seconds, and a shrink minutes.
heavy = settings(
    max_examples=max(4, settings.default.max_examples * 2 // 3),
    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target],
)
shares = st.sampled_from(SHARES)


@pytest.mark.slow
@given(S.wide_problems(boxes="none"), shares, seeds)
def test_segment_problems(problem: Problem, share: float | None, seed: int) -> None:
    problems = judge(problem, share, seed, points=30, reference_points=10, cells=16)
    assert not problems, report(problems)


@heavy
@given(S.wide_problems(boxes="only", max_legs=3, max_constraints=2), shares, seeds)
@pytest.mark.slow
def test_box_problems(problem: Problem, share: float | None, seed: int) -> None:
    # The reference maximises over a box by sampling and SLSQP, one design at a
    # time: few reference designs, and check's verdict for the rest.
    problems = judge(problem, share, seed, reference_points=4, area=False)
    assert not problems, report(problems)


@heavy
@given(S.wide_problems(boxes="some", max_legs=4), shares, seeds)
@pytest.mark.slow
def test_geometry_and_check_membership(problem: Problem, share: float | None, seed: int) -> None:
    problems = judge(problem, share, seed, points=30, reference_points=0, area=False)
    assert not problems, report(problems)


# Rectangles up to 1e4 times the workspace's size, at the default tolerance
# and coarse ones (up to 1e-2 of the diagonal): the region stays right.
large_shares = st.sampled_from((None, None, 1e-4, 1e-3, 1e-2))


@pytest.mark.slow
@heavy
@given(S.wide_problems(boxes="none", max_legs=4, large=True), large_shares, seeds)
def test_large_plane_segment_problems(problem: Problem, share: float | None, seed: int) -> None:
    problems = judge(problem, share, seed, points=30, reference_points=10, cells=16, local=True)
    assert not problems, report(problems)


@pytest.mark.slow
@heavy
@given(
    S.wide_problems(boxes="some", max_legs=3, max_constraints=2, large=True, max_boxes=2),
    large_shares,
    seeds,
)
def test_large_plane_box_problems(problem: Problem, share: float | None, seed: int) -> None:
    problems = judge(problem, share, seed, points=30, reference_points=3, area=False, local=True)
    assert not problems, report(problems)


# Two boxes, one or two joint_angle constraints (sometimes another kind besides),
# rectangles 10 to 1e4 times the workspace's size, mostly coarse tolerances.
coarse_shares = st.sampled_from((1e-2, 1e-2, 3e-3, 1e-3, None))
two_box_angle_problems = S.wide_problems(
    boxes="only",
    min_boxes=2,
    max_boxes=2,
    max_legs=4,
    max_constraints=2,
    large=True,
    kinds=("joint_angle", "joint_angle", "joint_angle", "leg_length", "leg_velocity"),
).filter(lambda p: any(isinstance(c, JointAngle) for c in p.constraints))


@pytest.mark.slow
@heavy
@given(two_box_angle_problems, coarse_shares, seeds)
def test_large_plane_two_box_joint_angle_problems(
    problem: Problem, share: float | None, seed: int
) -> None:
    problems = judge(problem, share, seed, points=30, reference_points=3, area=False, local=True)
    assert not problems, report(problems)


_share = st.floats(0.0, 1.0)


@given(S.wide_problems(boxes="some", max_legs=4), _share, _share)
def test_check_values_match_reference(problem: Problem, s: float, t: float) -> None:
    x0, y0, x1, y1 = problem.plane.bounds
    R1, r1 = x0 + s * (x1 - x0), y0 + t * (y1 - y0)
    # A leg vector that vanishes has no direction: no speed or angle to compare.
    shortest = min(
        float(ref.length_extremes(problem, leg, R1, r1)[0].value[0])
        for leg in range(problem.robot.legs)
    )
    assume(shortest > 1e-9 * max(1.0, problem.plane.diagonal))
    assert_check_matches(problem, R1, r1)


# --- defects once found, kept as examples the engine must answer right -------------------


def zxz_long_segment() -> Problem:
    """One leg, a long segment at ZXZ Euler angles: the region was wrong."""
    a = -29.92649333650151
    return Problem(
        Robot.from_angles([a], [a]),
        DesignPlane((-2.113977, 1.120719), (-1.72106, 1.516304)),
        segments=(
            Segment(
                [-0.547289, 0.31735, -0.879839],
                [-3.327741, 1.520295, 0.830568],
                [3.1, 3.6, 3.8],
                "ZXZ",
            ),
        ),
        constraints=(LegVelocity(0.672613, [[0.21619, -0.231604, 0.618818]]),),
    )


def leaves_rectangle() -> Problem:
    """A small box: the answer reached R1 = -0.0015, below the rectangle."""
    return Problem(
        Robot.from_angles([-11.771936269720996], [29.968466366414944]),
        DesignPlane((0.0, 1.4930396914387765), (0.0, 50.0)),
        boxes=(
            Box(
                [-0.058526632595570074, 0.9434579155403636, 0.7737766918219678],
                [-0.04865689901204299, 1.0475668167846925, 0.8107043752489735],
                [4.4168997454290135, -2.0768679535090158, 4.593255591107017],
            ),
        ),
        constraints=(
            LegVelocity(
                0.35880007163060285,
                [[-0.048825254139514024, -0.2951759740793974, -0.1989512609444873]],
            ),
        ),
    )


def angle_over_box_holding_a_zero_leg(max_deg: float, base_dir: list[float]) -> Problem:
    """Found by this suite: a box around O holds designs' zero leg vectors.

    ``u`` = ``base_dir``, ``v`` = axis = z.  With ``u = z`` the leg vector is
    ``C + (r1 - R1) z``: it vanishes in the box where ``|r1 - R1| <= 0.5``
    (180 degrees), its angle is below 90 degrees where ``r1 - R1 > 0.5`` and
    ``180 - atan(sqrt(0.5) / (R1 - r1 - 0.5))`` where ``R1 - r1 > 0.5``: a
    true area of about 0.246 at 120 degrees, where the engine answered 0.0223
    (and an empty region from 170 degrees on).  With ``u = x`` designs inside
    the answer reach 180 degrees.
    """
    return Problem(
        Robot(np.array([base_dir]), np.array([[0.0, 0.0, 1.0]])),
        DesignPlane((0.0, 1.0), (0.0, 1.0)),
        boxes=(Box([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]),),
        constraints=(JointAngle("base", [0.0, 0.0, 1.0], max_deg),),
    )


def planar_legs_zero_area_parts() -> Problem:
    """Found by this suite: every leg vector in the base plane, no correct design.

    ``AB = (-(R1 + r1), y, 0)`` for C = (0, y, 0): the speed is 0.1 except on
    the line R1 + r1 = 0, where AB vanishes at y = 0.  The true region is
    empty; the engine answered two zero-area parts along that line (fixed by
    the sliver rule).  The test's grid has centres on that line, where the
    reference finds the design feasible: a second point per cell shows such
    cells are cut by the (zero-area) feasible set.
    """
    return Problem(
        Robot(np.array([[1.0, 0.0, 0.0]]), np.array([[-1.0, 0.0, 0.0]])),
        DesignPlane((-0.1, 0.1), (0.0, 0.2)),
        segments=(Segment([0.0, 0.0, 0.0], [0.0, -0.5, 0.0]),),
        constraints=(LegVelocity(0.05, [[0.1, 0.0, 0.0]]),),
    )


def flat_box_leaves_rectangle() -> Problem:
    """Found by this suite: the region reaches r1 = -3.5e-5 at the default tolerance."""
    return Problem(
        Robot(
            np.array([[-0.24826021451553024, 0.9686933807395934, 0.0]]),
            np.array([[-0.18140768630844342, 0.9834079780783851, 0.0]]),
        ),
        DesignPlane((0.0, 1.1), (0.0, 1.1000000000001)),
        boxes=(
            Box(
                [-0.11830377162261141, 0.0, 0.0],
                [-0.11830377162261141, 0.05, 1e-06],
                [1.6360425017064486, -4.774959215629737, 1.3853377889713627],
                "YXZ",
            ),
        ),
        constraints=(JointAngle("base", [1.0, 0.0, 0.0], 170.0),),
    )


def one_pose_two_legs_coarse() -> Problem:
    """Found by this suite: at 1e-3 of the diagonal a part of the region went missing.

    The design (-0.36636, 0.96266) was 0.0475 (13 tolerances) from the answer
    while check and the reference find it feasible (margin -0.28).  It lies
    0.0016 from the rectangle's left side, which is exact in the answer;
    every other part of the boundary is 0.48 away.  Cause: a corner on that
    side was sharpened onto a crossing outside the rectangle and the face
    clipped away (the rule now: side corners move along the side only,
    clipping comes last).
    """
    return Problem(
        Robot(
            np.array(
                [
                    [0.5981573529472195, -0.8013786752311141, 0.0],
                    [-0.35781835644641874, 0.9337912099554074, 0.0],
                ]
            ),
            np.array(
                [
                    [0.49339952026077105, -0.8698028014478, 0.0],
                    [0.8710883152060623, 0.49112640644895483, 0.0],
                ]
            ),
        ),
        DesignPlane((-0.3679570993243497, 2.1532395356450644), (0.0, 2.521196576916717)),
        segments=(
            Segment(
                [0.2103946637475198, 0.47843018482457267, 0.8283639318620695],
                [0.2103946637475198, 0.47843018482457267, 0.8283639318620695],
            ),
        ),
        constraints=(
            LegVelocity(
                [1.162345374092105, 0.8948588478686009],
                [[-0.0004521979772941514, 0.0, -1.390567201130307]],
            ),
        ),
    )


# Defects the suite found, fixed in the exact engine: kept as regression examples.
FIXED = {
    "zxz_long_segment": (zxz_long_segment, None),
    "leaves_rectangle": (leaves_rectangle, None),
    "leaves_rectangle_coarse": (leaves_rectangle, 1e-2),
    "angle_120_box_too_small": (
        lambda: angle_over_box_holding_a_zero_leg(120.0, [0, 0, 1.0]),
        None,
    ),
    "angle_174_box_empty": (lambda: angle_over_box_holding_a_zero_leg(174.25, [0, 0, 1.0]), None),
    "angle_150_box_too_large": (
        lambda: angle_over_box_holding_a_zero_leg(150.0, [1.0, 0, 0]),
        None,
    ),
    "flat_box_leaves_rectangle": (flat_box_leaves_rectangle, None),
    "planar_legs_zero_area_parts": (planar_legs_zero_area_parts, None),
}

# Defects found and not fixed yet.
KNOWN: dict[str, tuple[object, float | None]] = {}


@pytest.mark.parametrize("name", sorted(FIXED))
def test_fixed_defect_examples(name: str) -> None:
    build, share = FIXED[name]
    problem = build()
    problems = judge(problem, share, seed=1, points=60, reference_points=6, area=not problem.boxes)
    assert not problems, report(problems)


def test_coarse_region_keeps_the_part_by_the_rectangles_side() -> None:
    """P7: the feasible design the hunt found is in the region at 1e-3 of the diagonal."""
    problem = one_pose_two_legs_coarse()
    tol = tolerance_of(problem, 1e-3)
    region = correct_region(problem, tol)[None]
    design = shapely.Point(-0.36635742056964066, 0.9626649136655973)
    ok, margin = checked(problem, design.x, design.y)
    assert ok and margin < -0.1
    assert float(ref.slack(problem, None, design.x, design.y)[0]) < -0.1
    # The boundary near the design is the rectangle's side, kept exactly; the
    # rest of the region's boundary is far from it: the design must be inside.
    sides = shapely.box(*problem.plane.bounds).boundary.buffer(1e-9 * problem.plane.diagonal)
    assert shapely.distance(region.boundary.difference(sides), design) > FAR * tol
    assert region.contains(design)
    problems = judge(problem, 1e-3, seed=1, points=60, reference_points=6)
    assert not problems, report(problems)


@pytest.mark.xfail(strict=True, reason="a known defect: once fixed it passes, and moves to FIXED")
@pytest.mark.parametrize("name", sorted(KNOWN) or ["none"])
def test_known_defect_examples(name: str) -> None:
    if name == "none":
        pytest.skip("no known defect left")
    build, share = KNOWN[name]  # type: ignore[misc]
    problem = build()
    problems = judge(problem, share, seed=1, points=60, reference_points=6, area=not problem.boxes)
    assert not problems, report(problems)


@pytest.mark.slow
def test_a_band_thinner_than_a_cell_along_its_diagonal() -> None:
    """Found by the thorough profile: the reference grid must see such a band cut its cells.

    Three identical legs, one point, ``|R1 - r1| <= 0.0548`` for the third:
    a band 0.077 wide across the diagonal cells of a 16 x 16 grid; at 1 % of
    the diagonal (0.042) it is a sliver the answer leaves out.  The cells'
    centres and second points all lie in it: only the corners show the
    boundary crosses them.  A wrong area is still caught.
    """
    p = Problem(
        Robot(np.array([[1.0, 0.0, 0.0]] * 3), np.array([[1.0, 0.0, 0.0]] * 3)),
        DesignPlane((0.0, 3.0), (0.0, 3.0)),
        (Segment([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], euler_seq="xyx"),),
        constraints=(LegVelocity([0.5, 0.5, 0.0546875], [[1.0, 0.0, 0.0]]),),
    )
    assert judge(p, 0.01, 0, points=30, reference_points=10, cells=16) == []
    assert correct_region(p)[None].area == pytest.approx(0.3256, abs=1e-3)  # finely: the band
    tol = tolerance_of(p, 1e-6)
    wrong = shapely.box(0.0, 0.0, 3.0, 3.0)
    assert area_problems(p, None, wrong, tol, cells=16)
