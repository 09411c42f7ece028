"""Regions on design rectangles much larger than the workspace: every vertex within a tolerance.

The tolerance is a share of the rectangle's diagonal (1e-6 by default), so
on a rectangle of diagonal 1e3 to 2e4 around a workspace of size 1 it is
comparable to the workspace's features.  Each case below is one the audit or
a hunt over random large-rectangle problems found, with a window where the
answer's boundary was many tolerances from the true one.

The truth is tests/reference.py's brute-force evaluator: on a grid of
designs in the window, a design whose reference verdict is the same at it
and at 12 designs on a circle of radius ``1.2 * tolerance`` around it lies
farther than the tolerance from the true boundary (the boundary is smooth at
that scale), so a correct region must hold it exactly when the reference
finds it feasible.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import shapely

from gough_design import Box, DesignPlane, JointAngle, Problem, Robot, correct_region
from gough_design.load import parse_problem, read_toml
from gough_design.testing import reference as ref

ROBOT_ONE_LEG = """
[robot]
base_angles_deg = [8.0]
platform_angles_deg = [80.0]
"""


def problem_of(text: str):
    return parse_problem(read_toml(text))


def far_disagreements(
    problem, region, tol: float, window: tuple[float, float, float, float], n: int
) -> tuple[int, list[str]]:
    """(designs judged, those farther than the tolerance from the truth the region gets wrong)."""
    x0, y0, x1, y1 = window
    X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    X, Y = X.ravel(), Y.ravel()
    t = 2 * np.pi * np.arange(12) / 12
    r = 1.2 * tol
    CX = np.concatenate([X[:, None], X[:, None] + r * np.cos(t)], axis=1)
    CY = np.concatenate([Y[:, None], Y[:, None] + r * np.sin(t)], axis=1)
    s = ref.slack(problem, None, CX.ravel(), CY.ravel()).reshape(CX.shape)
    sure = np.all(s < -1e-9, axis=1) | np.all(s > 1e-9, axis=1)
    inside = shapely.contains_xy(region, X, Y)
    wrong = sure & (inside != (s[:, 0] < 0))
    return int(sure.sum()), [
        f"({x!r}, {y!r}): region {'in' if i else 'out'}, reference slack {m:.3g}"
        for x, y, i, m in zip(X[wrong], Y[wrong], inside[wrong], s[wrong, 0], strict=True)
    ]


def assert_window(problem, share, window, n) -> None:
    tol = (share or 1e-6) * problem.plane.diagonal
    region = correct_region(problem, None if share is None else tol)[None]
    judged, wrong = far_disagreements(problem, region, tol, window, n)
    assert judged >= n * n // 2, f"only {judged} designs far enough from the boundary"
    assert not wrong, "\n".join(wrong[:10]) + f"\n({len(wrong)} of {judged})"


# The minimal example: a wedge 3 tolerances wide and 11
# long, between two nearly parallel curves, was judged at its far end,
# between a chord and its arc; its near end, 0.4 from the true boundary, was
# left out of the region.
ISSUE16_ITEM1 = (
    ROBOT_ONE_LEG
    + """
[plane]
R1 = [-3500.0, 8000.0]
r1 = [-7000.0, 8500.0]
[[box]]
min = [0.5, -0.2, 1.3]
max = [0.6, 0.2, 1.4]
euler_deg = [10.0, 10.0, 10.0]
[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [-0.8, -0.7, -0.15]
max_deg = 124.0
"""
)


def test_thin_face_judged_clear_of_its_curves() -> None:
    assert_window(problem_of(ISSUE16_ITEM1), None, (0.6, 0.3, 0.8, 1.0), 4)


# A random leg_velocity problem (hunt, diagonal 2.8e3): a cosine's interior
# curve, a line pair crossing at the workspace's scale, was cut by a guess
# of lambda = 0.5 at the crossing, and a part of the boundary went missing
# (0.025, 8 tolerances).
LINE_PAIR_CUT = """
[robot]
base_dirs = [
    [-0.20331221367765118, -0.9791139585204028, 0.0],
    [-0.1924602770475892, 0.9813047649730257, 0.0],
    [0.8679304643685969, 0.49668572459948135, 0.0],
]
platform_dirs = [
    [0.9820169992676269, -0.18879251348876536, 0.0],
    [-0.9204118883914266, -0.39095006804926874, 0.0],
    [-0.6162726776639159, -0.787532848054573, 0.0],
]
[plane]
R1 = [-252.50694583035437, 1810.4247609516594]
r1 = [-684.690912196806, 1498.6617055782149]
[[segment]]
from = [0.8147780660966633, 0.7772038903527756, 1.9276492346179186]
to = [0.34018198746830697, 1.0152424755518967, 2.1002493111864067]
euler_deg = [7.511258429341304, 8.25745127478394, -22.42374650808796]
[[segment]]
from = [0.25233222203288563, 0.5741836213721931, 0.6103614550543836]
to = [0.6733760492472605, 0.20481479878525466, 0.48606752777723816]
euler_deg = [3.041912813094399, 6.495326629309275, 2.9657165305873434]
[[constraint]]
kind = "leg_velocity"
max = 0.9027258041844941
velocities = [[-0.6107589649670472, 0.22350279282430155, -0.7596183175201335]]
"""


def test_line_pair_cut_at_its_crossing() -> None:
    assert_window(problem_of(LINE_PAIR_CUT), None, (-0.83, -0.14, -0.76, -0.06), 8)


# A random one-box leg_velocity problem (hunt, diagonal 1.6e3): a sharp tip
# was moved onto the crossing of the two curves nearest to it, not of the
# two its edges lie on: 0.011 (8 tolerances) along another curve.
SHARP_TIP = """
[robot]
base_dirs = [
    [-0.9992110987695517, -0.03971372679244942, 0.0],
    [-0.9927064046125988, -0.1205570165570091, 0.0],
    [-0.09537940046498383, 0.9954409927097339, 0.0],
]
platform_dirs = [
    [0.6881039626660894, 0.7256121116431458, 0.0],
    [0.9915285554780501, 0.12988888971583085, 0.0],
    [-0.785620095445868, 0.61870919310418, 0.0],
]
[plane]
R1 = [-103.0896155233736, 329.67501694042096]
r1 = [-1021.8441395830332, 274.7373215290843]
[[box]]
min = [0.9655866528942505, 0.7222237582895688, 1.4840008748651927]
max = [1.1655866528942505, 0.8222237582895687, 1.5340008748651928]
euler_deg = [20.51365567957918, -4.724810019610047, -28.295609105962768]
[[constraint]]
kind = "leg_velocity"
max = 0.6404690262372825
velocities = [[0.44226967782260873, 0.5343429897463057, 0.7203298559602158]]
"""


@pytest.mark.slow
def test_sharp_tip_moves_onto_its_own_curves() -> None:
    assert_window(problem_of(SHARP_TIP), None, (2.563, -4.634, 2.573, -4.626), 3)


# A random two-box leg_velocity problem (hunt, diagonal 2.1e4): faces of area
# below tolerance^2, long and thin at this scale, were kept as inside the
# region whatever their position, so the second leg added back the faces of
# a thin hole the first had cut; the hole then filled as a sliver, leaving an
# infeasible tendril 0.4 long (64 tolerances from the true boundary).
TINY_FACES = """
[robot]
base_dirs = [
    [-0.2292716624036455, 0.9733624735003239, 0.0],
    [-0.7972328544667544, -0.6036719106922162, 0.0],
]
platform_dirs = [
    [0.17214005681133257, -0.9850724850694955, 0.0],
    [-0.2115488342435838, -0.9773674287238042, 0.0],
]
[plane]
R1 = [-17722.549080237466, 1578.0638761243135]
r1 = [-223.79933171413896, 8193.59072409847]
[[box]]
min = [-0.12550399974098259, -0.03011134604542387, 0.6912158763181505]
max = [0.07449600025901743, 0.019888653954576133, 0.7412158763181506]
euler_deg = [28.99813465717053, 17.076591160360778, -11.063790601303612]
[[box]]
min = [0.41066740917890754, -0.40163785360350657, 1.637047876026048]
max = [0.9106674091789075, 0.09836214639649343, 1.7370478760260482]
euler_deg = [16.955454919687888, 29.2644448136746, 29.174312956814305]
[[constraint]]
kind = "leg_velocity"
max = 0.9370343635684522
velocities = [[-0.30442762166916604, 0.640965221045539, -0.7046186263326413]]
"""


@pytest.mark.slow
def test_tiny_faces_outside_the_region_stay_out() -> None:
    assert_window(problem_of(TINY_FACES), None, (0.40, 0.46, 0.45, 0.51), 2)


# A random one-segment one-box joint_angle problem at 1e-2 of the diagonal
# (hunt, diagonal 5.3e3; drawn at 3.7): a face 0.2 wide and 3500 long, lying
# within a chord-arc gap everywhere, touches the feasible set at one end.
# Judged at its point farthest from the curves (there, in the gap) it became
# a spike of the region 480 from the true boundary; the vote over its area
# keeps it out.  (A guard of this branch's own change: today's code judges
# it right.)
THIN_FACE_VOTE = """
[robot]
base_dirs = [[0.6269127703831817, 0.7790894546395067, 0.0]]
platform_dirs = [[-0.9136754716051433, 0.4064445012386307, 0.0]]
[plane]
R1 = [-3043.473389275636, 1672.9234764255789]
r1 = [-1598.5264918201551, 2076.882664989358]
[[segment]]
from = [0.6544865549821268, -0.8364807603294437, 1.9235779285430796]
to = [0.5523462007701093, -0.8375141033698136, 2.2670388349817943]
euler_deg = [-4.005374556254811, -21.740209971484205, -16.787741115602955]
[[box]]
min = [0.785122239040954, -0.781454795633735, 0.8241301840457456]
max = [0.985122239040954, -0.7314547956337349, 0.8741301840457456]
euler_deg = [3.4589005232148438, -20.004345317614405, -10.972108226119005]
[[constraint]]
kind = "joint_angle"
joint = "platform"
axis = [-0.8701643865228071, 0.2634798884117132, 0.416403997134919]
max_deg = 69.20672675203707
"""


def test_thin_face_at_a_coarse_tolerance_is_judged_by_most_of_it() -> None:
    problem = problem_of(THIN_FACE_VOTE)
    region = correct_region(problem, 1e-2 * problem.plane.diagonal)[None]
    # Along the face, far from the true boundary (the reference: infeasible
    # on a circle of radius 1.2 tolerances, 72 of them here).
    X = np.linspace(-2900.0, -400.0, 6)
    Y = np.interp(X, [-3043.47, 0.0], [1704.0, 4.06])
    assert not shapely.contains_xy(region, X, Y).any()
    assert (ref.slack(problem, None, X, Y) > 0).all()


# A leg_length case on a rectangle of diagonal 1.9e4:
# a random two-box problem whose region had a vertex 1.5 length units over
# the bound (relative slack 2.2e-4; the tolerance, 0.019, is 2.8e-6 of it).
LENGTH_VERTEX = """
[robot]
base_dirs = [
    [0.9445545065636733, -0.3283546621113448, 0.0],
    [0.37209146934365145, 0.9281960668100693, 0.0],
]
platform_dirs = [
    [0.4298035290334097, 0.9029224365527899, 0.0],
    [-0.5872220973920114, 0.8094258510416671, 0.0],
]
[plane]
R1 = [-3500.0, 8000.0]
r1 = [-7000.0, 8500.0]
[[box]]
min = [0.0829323234375885, -0.7862974519525201, 0.9611369422653864]
max = [0.13293232343758848, -0.6862974519525201, 1.0611369422653865]
euler_deg = [-2.7830326888034094, -1.9112045433659617, 25.651002052339578]
[[box]]
min = [-0.48245782115569913, -0.6242195784309241, 1.5387146636763003]
max = [-0.2824578211556991, -0.12421957843092413, 1.6387146636763004]
euler_deg = [22.81499999540842, -26.138658244583112, 26.201767495748022]
[[constraint]]
kind = "leg_length"
max = 6899.476004634365
"""


@pytest.mark.slow
def test_length_region_vertices_lie_on_the_boundary() -> None:
    problem = problem_of(LENGTH_VERTEX)
    region = correct_region(problem)[None]
    xy = shapely.get_coordinates(region)
    near = np.hypot(xy[:, 0] - 6900.0, xy[:, 1]) < 100.0
    assert near.sum() >= 5
    # A vertex within the tolerance of the true boundary exceeds the bound
    # by at most about the tolerance's share of it.
    slack = ref.slack(problem, None, xy[near, 0], xy[near, 1])
    assert slack.max() < 2e-5


# --- every boundary vertex within one tolerance ----------------------------------------------
# Found by bench/bench_boundary.py (random problems on large rectangles, each
# vertex's distance to the true boundary).  The truth is the reference's
# slack on a circle of exactly one tolerance around each vertex, and along
# its two edges and their bisector (a sharp wedge is thinner than the
# circle's spacing): both signs must appear, outside the rectangle counting
# as infeasible.


def assert_vertices_within_tolerance(
    problem, key, centre, radius: float, least: int = 1, share: float | None = None
) -> None:
    tol = (share or 1e-6) * problem.plane.diagonal
    region = correct_region(problem, None if share is None else tol)[key]
    assert region.is_valid
    x0, y0, x1, y1 = problem.plane.bounds
    t = 2 * np.pi * np.arange(32) / 32
    circle = np.stack([np.cos(t), np.sin(t)], axis=1)
    judged, far = 0, []
    for ring in shapely.get_rings(shapely.get_parts(region)):
        xy = shapely.get_coordinates(ring)[:-1]
        for i, v in enumerate(xy):
            if np.hypot(*(v - centre)) > radius:
                continue
            a, b = xy[i - 1] - v, xy[(i + 1) % len(xy)] - v
            a, b = a / np.hypot(*a), b / np.hypot(*b)
            bis = (a + b) / max(np.hypot(*(a + b)), 1e-300)
            dirs = np.concatenate([circle, [a, b, bis, -bis]])
            P = np.concatenate([v[None], v + tol * dirs])
            s = ref.slack(problem, key, P[:, 0], P[:, 1])
            out = (P[:, 0] < x0) | (P[:, 0] > x1) | (P[:, 1] < y0) | (P[:, 1] > y1)
            feasible = (s <= 0) & ~out
            judged += 1
            if feasible.all() or not feasible.any():
                far.append(f"vertex ({v[0]!r}, {v[1]!r}): reference slack {s[0]:.3g} all around")
    assert judged >= least, f"only {judged} vertices near {centre}"
    assert not far, "\n".join(far[:10]) + f"\n({len(far)} of {judged})"


# A random four-leg problem (per-leg planes, diagonal 96): a curve meets the
# rectangle's top side at 0.9 degrees, and the corner where its chord did lay
# 7 tolerances along the side from the true crossing (now moved onto the
# crossing of the curve with the side).
SIDE_CORNER = """
[robot]
base_dirs = [
    [0.0, 0.9999999998504987, -1.729169378528942e-05],
    [2.9537758591033846e-05, 0.0, -0.9999999995637605],
    [1.0, 0.0, 0.0],
    [0.9999999999994327, 1.0652644360314941e-06, 0.0],
]
platform_dirs = [
    [0.999999500000375, 0.000999999500000375, 0.0],
    [0.720789443634069, 0.19919707178355422, -0.6639149829146401],
    [0.0, 0.9999999998373392, 1.8036676109086833e-05],
    [1.0, 0.0, 0.0],
]
planes = "per_leg"

[plane]
R1 = [-46.59487423771899, 46.59487423771899]
r1 = [-24.79089142716228, 0.00024791139338375956]

[[segment]]
from = [0.984190403892653, 0.6823771985663982, 0.02]
to = [0.984190403892653, 0.6823771985663982, 0.02]
euler_deg = [145.428496687323, 111.56397059092103, -93.24951297247945]
euler_seq = "YXY"

[[segment]]
from = [0.0, -0.13647063541355098, 0.2557268016262215]
to = [0.0, -0.13647063541355098, 1.433704887032854]
euler_deg = [3.847157843450038, 0.1, 0.0]
euler_seq = "YXY"

[[segment]]
from = [0.3156385553795189, 0.0, 1.7160778974625504]
to = [0.3156385553795189, 0.0, 1.7160778974625504]
euler_deg = [0.0, 180.0, -90.0]
euler_seq = "XYX"

[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [0.0, -1.0, 0.0]
max_deg = 179.0

[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [0.0, 0.0, 1.0]
max_deg = 163.70584109555097

[[constraint]]
kind = "leg_velocity"
max = [1.9300539183986622, 1.7, 1.898017076149416, 1.9801365920637324]
velocities = [
    [1.9757245562870704, 0.31066457423442795, 0.0],
    [2.3045425816538582e-05, 0.0, 1.9999999999999998],
]
"""


def test_corner_on_a_side_lies_on_the_curves_crossing_with_it() -> None:
    problem = problem_of(SIDE_CORNER)
    assert_vertices_within_tolerance(problem, 4, np.array([-44.766, 0.0]), 0.05)


# A random three-leg problem (diagonal 22): two curves cross at 62 degrees,
# just over the old 60-degree limit of the corners moved onto their curves'
# crossing; the chords' crossing was 1.4 tolerances from the true boundary.
BLUNT_CORNER = """
[robot]
base_dirs = [
    [0.9999404720042573, 0.010911115795503098, 0.0],
    [1.0, 0.0, 0.0],
    [0.9975758464164798, 0.06958757537408441, 0.0],
]
platform_dirs = [
    [-0.9878201967208607, -0.15559967529002156, 0.0],
    [0.7391749300799703, -0.6735134911353085, 0.0],
    [-0.9359493908691177, 0.35213454492811075, 0.0],
]
planes = "shared"

[plane]
R1 = [-10.531573392201706, 10.531573392201706]
r1 = [-3.762242196485752, 3.762242196485752]

[[segment]]
from = [0.6251732900144016, 0.0, 0.4515894541165062]
to = [0.4334766635838354, 0.32202497746889436, 0.6960984473823227]
euler_deg = [0.0, 2.722776985125819, -167.17245730294852]
euler_seq = "XYX"

[[segment]]
from = [-0.41298026815550626, 0.06457781335167678, 0.10771833580902168]
to = [-0.41298026815550626, 0.06457781335167678, 0.10771833580902168]
euler_deg = [0.1281499916756781, -0.3776952227566168, 4.327129671685109]
euler_seq = "yzx"

[[segment]]
from = [-0.21306670753971946, 0.48150803140117326, 0.4515894541165062]
to = [-0.2130658929276155, 0.48150803140117326, 0.7842828039455442]
euler_deg = [0.0, 0.0, 0.0]
euler_seq = "xyz"

[[constraint]]
kind = "leg_length"
max = 4.299036970400614

[[constraint]]
kind = "leg_velocity"
max = 1.3469235647790117
velocities = [[1.159046823566796, -0.3914982864106712, 1.416086417644476]]

[[constraint]]
kind = "leg_length"
min = 0.9119573963985506
"""


def test_corner_of_two_curves_at_62_degrees_lies_within_the_tolerance() -> None:
    problem = problem_of(BLUNT_CORNER)
    assert_vertices_within_tolerance(problem, None, np.array([1.11065, 1.88656]), 1e-3)


# A random one-box joint_angle problem at 1e-2 of the diagonal (bench_boundary.py
# --share 1e-2): moving its corners onto their curves' crossings made the
# region invalid (a corner pulled across a nearby edge).  The moves that do
# so are undone one by one, where GEOS finds the self-intersection (the first
# version of that repair failed there); the others stay.
REPAIRED_CORNERS = """
[robot]
base_dirs = [
    [0.8568156467269669, -0.5156228733520744, 0.0],
    [0.0, 0.9999999999172071, -1.2868012336856308e-05],
]
platform_dirs = [[-0.5519944233302602, -0.8338478018273439, 0.0], [-1.0, 0.0, 0.0]]
planes = "shared"

[plane]
R1 = [-6.3200144054230565, 6.3200144054230565]
r1 = [-2.951079879707942, 9.688948931138171]

[[segment]]
from = [-0.5353110465459049, 0.8517585958938234, 0.8279717711099717]
to = [-0.5353110465459049, 0.8517585958938234, 0.8279717711099717]
euler_deg = [0.85, 2.9649758934932935, 0.0]
euler_seq = "zyz"

[[box]]
min = [0.27774987127020867, 0.0, 0.0]
max = [0.32774987127020866, 0.2, 0.2]
euler_deg = [0.0, 4.5971745788953005, 1.2220657220565592]
euler_seq = "ZYZ"

[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [-1.0, 0.0, 0.0]
max_deg = 118.90816485468403
"""


@pytest.mark.slow
def test_corner_moves_that_cross_an_edge_are_undone_alone() -> None:
    problem = problem_of(REPAIRED_CORNERS)
    assert_vertices_within_tolerance(problem, None, np.array([0.18, 0.32]), 0.5, 3, 1e-2)


# A random two-box joint_angle problem (test_random_region.py's two-box
# joint_angle property, at 1e-2 of the diagonal): u = v on every leg, and the second
# box's edges along x, leg 1's u; such an edge's interior curve is a constant
# conic (N = X0 x d does not depend on the design), whose gradient vanishes
# everywhere: _sharpen's first-order distance to it overflowed, a
# RuntimeWarning (an error in the test run, noise on the command line).
CONSTANT_CONIC = Problem(
    Robot(
        np.array([[1.0, 0.0, 0.0], [-0.17382234, 0.98477703, 0.0], [0.92665763, 0.37590643, 0.0]]),
        np.array([[1.0, 0.0, 0.0], [-0.17382234, 0.98477703, 0.0], [0.92665763, 0.37590643, 0.0]]),
    ),
    DesignPlane((-20.00613163292892, 20.00613163292892), (-5.354650820887682, 5.354650820887682)),
    boxes=(
        Box([-0.63432949, 0.0, 1.9], [0.36567051, 1e-6, 2.9], [180.0, 0.0, -90.0], "XZX"),
        Box([0.0, -0.05135572, 1.1], [0.05, -0.05135572, 1.3], [0.0, 0.0, 0.0], "yxy"),
    ),
    constraints=(JointAngle("base", [1.0, 0.0, 0.0], 108.05903445286518),),
)


def test_a_constant_conic_is_far_from_every_corner() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        region = correct_region(CONSTANT_CONIC, 1e-2 * CONSTANT_CONIC.plane.diagonal)[None]
    assert region.area > 0


@pytest.mark.slow
def test_a_constant_conic_region_against_the_reference() -> None:
    tol = 1e-2 * CONSTANT_CONIC.plane.diagonal
    region = correct_region(CONSTANT_CONIC, tol)[None]
    x0, y0, x1, y1 = CONSTANT_CONIC.plane.bounds
    window = (x0 + 2 * tol, y0 + 2 * tol, x1 - 2 * tol, y1 - 2 * tol)
    judged, wrong = far_disagreements(CONSTANT_CONIC, region, tol, window, 6)
    assert judged >= 10, judged
    assert not wrong, "\n".join(wrong)
