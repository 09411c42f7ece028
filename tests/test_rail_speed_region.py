"""The rail speed's region (``leg_velocity`` on a sliding robot) against dense sampling.

The truth is written here from seed section 5's geometry alone: at a pose
(position ``P``, rotation from SciPy) the platform joint is ``B = P + r1 Rot v``,
the rail coordinate ``s`` the root of ``|B - R1 u - s e| = L`` on the robot's
branch, the base joint ``A = R1 u + s e``, and the rail speed
``s_dot = AB . V' / (e . AB)`` (``V'`` the platform joint's velocity: a
translation ``V``, or ``v + omega x (B - P)`` for a twist).  A design is
correct when every sampled pose is reachable and every ``|s_dot|`` is at most
the bound.  Segments are sampled at many values of lambda, boxes on their
edges (where the extremes are) and on a grid.  No package code computes the
truth.

The answer is judged on a grid of designs: where it and the truth disagree,
the design must lie within a small margin of the answer's boundary (the
tolerance plus what sampling can miss).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import example, given
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import correct_region
from gough_design.cli import main
from gough_design.load import parse_problem
from gough_design.testing.problems import SLIDING_RAIL_TOML
from gough_design.testing.sliding import flat_rail_doc
from gough_design.testing.strategies import sliding_speed_problems

Array = NDArray[np.float64]
EXAMPLE = Path(__file__).parents[1] / "docs" / "examples" / "rail.toml"

SPEED = {"kind": "leg_velocity", "max": 0.5, "velocities": [[0.0, 0.0, 0.3], [0.2, 0.1, 0.0]]}


def _rail_doc(stroke: bool = True, **speed: object) -> dict:
    """docs/examples/rail.toml with a rail speed (and its rail_stroke unless ``stroke``
    is false)."""
    d = tomllib.loads(EXAMPLE.read_text())
    c = {**SPEED, **speed}
    d["constraint"] = ([d["constraint"][0]] if stroke else []) + [c]
    return d


def _poses(doc: dict, n: int) -> list[tuple[Array, Array, Array | None]]:
    """(positions (k, 3), rotation (3, 3), path velocity or None) of every piece, densely
    sampled: segments at
    ``n`` values of lambda, boxes on their 12 edges (``n`` points each) and a 9^3 grid."""
    out = []
    lam = np.linspace(0.0, 1.0, n)
    for seg in doc.get("segment", []):
        rot = Rotation.from_euler("xyz", seg.get("euler_deg", [0, 0, 0]), degrees=True)
        a, b = np.array(seg["from"], float), np.array(seg["to"], float)
        path = None if "speed" not in seg else seg["speed"] * (b - a) / np.linalg.norm(b - a)
        out.append((a + lam[:, None] * (b - a), rot.as_matrix(), path))
    t = np.linspace(0.0, 1.0, 9)
    for box in doc.get("box", []):
        rot = Rotation.from_euler("xyz", box.get("euler_deg", [0, 0, 0]), degrees=True)
        lo, hi = np.array(box["min"], float), np.array(box["max"], float)
        g = np.stack(np.meshgrid(t, t, t, indexing="ij"), axis=-1).reshape(-1, 3)
        pts = [g]
        for axis in range(3):
            others = [k for k in range(3) if k != axis]
            for c0 in (0.0, 1.0):
                for c1 in (0.0, 1.0):
                    e = np.zeros((n, 3))
                    e[:, axis] = lam
                    e[:, others[0]], e[:, others[1]] = c0, c1
                    pts.append(e)
        out.append((lo + np.concatenate(pts) * (hi - lo), rot.as_matrix(), None))
    return out


def _truth(
    doc: dict, R1: Array, r1: Array, n: int, only: int | None = None, rel: float = 0.0
) -> NDArray[np.bool_]:
    """The sampled verdict of every constraint of ``doc`` at designs (N,), 50 at a time;
    ``only``: one leg (from 0); ``rel``: a speed within ``rel`` of its bound (relative)
    is at it (a motion along parallel rails at the bound: equality to round-off)."""
    robot = doc["robot"]
    legs = len(robot["base_angles_deg"])
    lengths = np.broadcast_to(np.asarray(robot["leg_length"], float), (legs,))
    high = robot["rail_branch"] == "high"
    poses = _poses(doc, n)
    ok = np.ones(R1.shape, bool)
    for k in range(0, len(R1), 50):
        R, r = R1[k : k + 50, None], r1[k : k + 50, None]
        good = np.ones(len(R), bool)
        for leg in range(legs) if only is None else [only]:
            a = np.radians(robot["base_angles_deg"][leg])
            b = np.radians(robot["platform_angles_deg"][leg])
            u = np.array([np.cos(a), np.sin(a), 0.0])
            v = np.array([np.cos(b), np.sin(b), 0.0])
            e = np.array(robot["rail_dirs"][leg], float)
            e /= np.linalg.norm(e)
            L = lengths[leg]
            for P, rot, path in poses:
                w = rot @ v
                B = P[None] + r[..., None] * w  # (m, k, 3)
                D = B - R[..., None] * u
                eD = D @ e
                disc = eD**2 - np.einsum("...i,...i->...", D, D) + L**2
                root = np.sqrt(np.maximum(disc, 0.0))
                s = eD + root if high else eD - root
                good &= np.all(disc >= 0, axis=1)
                A = R[..., None] * u + s[..., None] * e
                AB = B - A
                eAB = AB @ e
                for c in doc["constraint"]:
                    if c["kind"] == "rail_stroke":
                        lo, hi = c.get("min", -np.inf), c.get("max", np.inf)
                        good &= np.all((s >= lo) & (s <= hi), axis=1)
                        continue
                    vels = c.get("velocities", [])
                    motions = [np.broadcast_to(np.array(V, float), B.shape) for V in vels]
                    if c.get("along_path") and path is not None:
                        motions.append(np.broadcast_to(path, B.shape))
                    for tw in c.get("twists", []):
                        om = np.radians(np.array(tw["omega_deg_s"], float))
                        motions.append(np.array(tw["v"], float) + np.cross(om, r[..., None] * w))
                    for Vp in motions:
                        # over: e.AB of a subnormal size (a rail tilted by 5e-324): the
                        # speed is then infinite, a violation, as at the edge of reach.
                        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                            sdot = np.einsum("...i,...i->...", AB, Vp) / eAB
                        speed = np.abs(np.where(disc > 0, sdot, np.inf))
                        good &= np.all(speed <= c["max"] * (1.0 + rel), axis=1)
        ok[k : k + 50] = good
    return ok


def _judge(
    region,
    doc: dict,
    n: int,
    margin: float,
    samples: int,
    only: int | None = None,
    rel: float = 0.0,
    ring: bool = False,
) -> tuple[int, int]:
    """Grid designs the truth accepts, and disagreements (each within ``margin`` of the
    answer's boundary).  With ``ring``, a disagreement may instead be within ``margin``
    of the truth's own boundary (a design on a ring about it, of radius ``margin`` or
    half, where the sampled verdict differs): an empty answer has no boundary, and a
    part of the truth thinner than the tolerance may be left out."""
    x0, x1 = doc["plane"]["R1"]
    y0, y1 = doc["plane"]["r1"]
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    R1, r1 = gx.ravel(), gy.ravel()
    truth = _truth(doc, R1, r1, samples, only, rel)
    answer = shapely.intersects_xy(region, R1, r1) if not region.is_empty else np.zeros_like(truth)
    wrong = np.nonzero(answer != truth)[0]
    if len(wrong):
        dist = (
            shapely.distance(region.boundary, shapely.points(R1[wrong], r1[wrong]))
            if not region.is_empty
            else np.full(len(wrong), np.inf)
        )
        far = wrong[dist > margin]
        if ring and len(far):
            angle = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
            radius = np.repeat([0.5 * margin, margin], len(angle))
            dx, dy = radius * np.cos(np.tile(angle, 2)), radius * np.sin(np.tile(angle, 2))
            x = np.clip(R1[far, None] + dx, x0, x1).ravel()
            y = np.clip(r1[far, None] + dy, y0, y1).ravel()
            near = _truth(doc, x, y, samples, only, rel).reshape(len(far), -1)
            changes = np.any(near != truth[far, None], axis=1)
            dist[dist > margin] = np.where(changes, margin, np.inf)
        assert np.all(dist <= margin), (len(wrong), float(dist.max()))
    return int(truth.sum()), len(wrong)


def _check_shape(region, problem) -> None:
    assert region.is_valid and not region.is_empty
    assert shapely.box(*problem.plane.bounds).buffer(1e-12).contains(region)


@pytest.mark.slow
def test_rail_speed_region_quick() -> None:
    """rail.toml with a rail speed and its rail_stroke, on a coarse grid."""
    doc = _rail_doc(True)
    problem = parse_problem(doc)
    answer = correct_region(problem, 1e-3 * problem.plane.diagonal)
    assert answer.method == "certified contour"
    region = answer[None]
    _check_shape(region, problem)
    inside, wrong = _judge(region, doc, 15, 6e-3, 151)
    assert inside > 3 and wrong <= 3


@pytest.mark.slow
@pytest.mark.parametrize("stroke", [True, False])
def test_rail_speed_region_against_sampling(stroke: bool) -> None:
    """rail.toml with a rail speed, with and without its rail_stroke (then the reach
    alone bounds the speed's region)."""
    doc = _rail_doc(stroke)
    problem = parse_problem(doc)
    answer = correct_region(problem, 1e-4 * problem.plane.diagonal)
    assert answer.method == "certified contour"
    region = answer[None]
    _check_shape(region, problem)
    inside, wrong = _judge(region, doc, 41, 4e-3, 401)
    assert inside > 10 and wrong <= 6


@pytest.mark.slow
def test_rail_speed_region_with_a_twist_low_branch() -> None:
    """The testing package's low-branch robot (a tilted rail, a turned segment), a
    translation and a rotating twist: the rail speed alone."""
    doc = tomllib.loads(SLIDING_RAIL_TOML)
    doc["constraint"] = [
        {
            "kind": "leg_velocity",
            "max": 0.4,
            "velocities": [[0.1, 0.0, 0.1]],
            "twists": [{"v": [0.0, 0.05, 0.0], "omega_deg_s": [0.0, 0.0, 10.0]}],
        }
    ]
    problem = parse_problem(doc)
    region = correct_region(problem, 1e-4 * problem.plane.diagonal)[None]
    _check_shape(region, problem)
    inside, wrong = _judge(region, doc, 41, 4e-3, 401)
    assert inside > 10 and wrong <= 6


@pytest.mark.slow
def test_rail_speed_along_the_path() -> None:
    """A path velocity (``along_path``, a segment's ``speed``) as the only motion."""
    doc = _rail_doc(False, along_path=True, max=0.5)
    del doc["constraint"][0]["velocities"]
    doc["segment"][0]["speed"] = 0.3
    doc["segment"][1]["speed"] = 0.2
    problem = parse_problem(doc)
    region = correct_region(problem, 1e-4 * problem.plane.diagonal)[None]
    _check_shape(region, problem)
    inside, wrong = _judge(region, doc, 41, 4e-3, 401)
    assert 10 < inside < 41 * 41 and wrong <= 6


@pytest.mark.slow
def test_per_leg_planes() -> None:
    """Per-leg planes: leg 3's region of the rail speed and the stroke, its leg alone
    sampled."""
    doc = _rail_doc(True)
    doc["robot"]["planes"] = "per_leg"
    problem = parse_problem(doc)
    regions = correct_region(problem, 1e-4 * problem.plane.diagonal)
    assert sorted(regions) == [1, 2, 3]
    for key in (1, 3):
        _check_shape(regions[key], problem)
        inside, wrong = _judge(regions[key], doc, 41, 4e-3, 401, only=key - 1)
        assert 10 < inside < 41 * 41 and wrong <= 6


@pytest.mark.slow
def test_the_speed_region_is_inside_the_reach_and_meets_the_stroke() -> None:
    """With rail_stroke the region is the stroke's region and the speed's intersected
    (each drawn alone), and the speed's region lies in the reach region (a rail_stroke
    whose max no reachable pose passes is reach alone)."""
    doc = _rail_doc(True)
    problem = parse_problem(doc)
    tol = 1e-4 * problem.plane.diagonal
    both = correct_region(problem, tol)[None]
    speed = correct_region(parse_problem(_rail_doc(False)), tol)[None]
    stroke_doc = tomllib.loads(EXAMPLE.read_text())
    stroke = correct_region(parse_problem(stroke_doc), tol)[None]
    assert both.symmetric_difference(speed.intersection(stroke)).area < 1e-6
    reach_doc = {**stroke_doc, "constraint": [{"kind": "rail_stroke", "max": 1e3}]}
    reach = correct_region(parse_problem(reach_doc), tol)[None]
    assert speed.difference(reach.buffer(tol)).is_empty


@pytest.mark.slow
def test_cli_region_and_plot(tmp_path: Path) -> None:
    import json

    path = tmp_path / "p.toml"
    text = EXAMPLE.read_text() + (
        '\n[[constraint]]\nkind = "leg_velocity"\nmax = 0.5\n'
        "velocities = [[0.0, 0.0, 0.3], [0.2, 0.1, 0.0]]\n"
    )
    path.write_text(text)
    out = tmp_path / "r.geojson"
    assert main(["region", str(path), "-o", str(out), "--tolerance", "1e-3"]) == 0
    data = json.loads(out.read_text())
    assert "certified contour" in json.dumps(data)
    png = tmp_path / "r.png"
    assert main(["plot", str(path), "-o", str(png), "--tolerance", "1e-3"]) == 0
    assert png.stat().st_size > 0


# --- random sliding robots ----------------------------------------------------------------


def _flat_case(doc: dict, rails: str, motion: str) -> dict:
    """``doc`` made degenerate: parallel rails (``vertical`` or ``tilted``) and a motion
    along them at the bound (``both``: the translation and the twist, so the rail speed
    is the bound at every reachable design; ``twist``: the twist alone, the translation
    as drawn; ``still``: a twist that does not turn, the bound as drawn)."""
    e = np.array([0.0, 0.0, 1.0]) if rails == "vertical" else np.array([0.3, 0.0, 1.0])
    doc["robot"]["rail_dirs"] = [e.tolist()] * 3
    c = doc["constraint"][0]
    along = (0.1 * e / np.linalg.norm(e)).tolist()
    if motion == "still":
        c["twists"] = [{"v": along, "omega_deg_s": [0.0, 0.0, 0.0]}]
        return doc
    c["max"] = 0.1
    c["twists"] = [{"v": along, "omega_deg_s": [0.0, 0.0, 0.0]}]
    if motion == "both":
        c["velocities"] = [along]
    return doc


@st.composite
def _speed_docs(draw: st.DrawFn) -> dict:
    """``sliding_speed_problems``' robots, a fifth of them made degenerate (``_flat_case``)."""
    doc = draw(sliding_speed_problems())[0]
    if draw(st.integers(0, 4)) == 0:
        rails = draw(st.sampled_from(["vertical", "tilted"]))
        doc = _flat_case(doc, rails, draw(st.sampled_from(["both", "twist", "still"])))
    return doc


def _subnormal_tilt() -> dict:
    """The thorough profile's find: rails tilted by 5e-324, where the truth's ``e . AB``
    overflowed a division (the speed is infinite there: a violation)."""
    doc = flat_rail_doc()
    doc["robot"]["leg_length"] = 1.4
    doc["robot"]["rail_dirs"] = [[-5e-324, 0, 1], [0, -5e-324, 1], [0, 0, 1]]
    z = 1.192532109804056
    doc["segment"] = [{"from": [0.0, 0.0, z], "to": [0.0, 0.0, z], "euler_deg": [0, 0, 0.0]}]
    doc["constraint"][0]["velocities"] = [[0.1, 0.05, 0.1]]
    return doc


def _flat_and_binding() -> dict:
    """The thorough profile's second find: the twist at the bound everywhere and a
    translation that binds; the graph boxes' roots saw the flat twist's exact 0 as
    violated and the answer was empty (the truth's region about 0.11)."""
    doc = flat_rail_doc()
    doc["robot"]["leg_length"] = 1.0
    doc["robot"]["rail_branch"] = "high"
    doc["segment"] = [{"from": [0.25, 0.0, 1.0], "to": [0.25, 0.0, 1.0], "euler_deg": [0, 0, 0]}]
    doc["constraint"][0]["velocities"] = [[0.25, 0.0, 0.1]]
    return doc


#: The truth's round-off of a bound (relative): a speed of a motion along parallel rails
#: is the bound to a few ulps, either side.
ROUND_OFF = 1e-9


@pytest.mark.slow
@given(_speed_docs())
@example(flat_rail_doc())
@example(_flat_case(flat_rail_doc(), "vertical", "both"))
@example(_flat_case(flat_rail_doc(), "tilted", "both"))
@example(_flat_case(flat_rail_doc(), "vertical", "still"))
@example(_subnormal_tilt())
@example(_flat_and_binding())
def test_random_rail_speed_regions(doc: dict) -> None:
    """Random three-leg sliding robots with a rail speed (a translation and a twist),
    degenerate ones among them: the contour engine's region at 1e-2 of the diagonal
    against the sampled truth on a 12 x 12 grid.  A design where the two disagree lies
    within three tolerances (and what 151 samples per segment can miss) of the answer's
    boundary or of the truth's (``_judge``'s ring).  The engine is called at that
    tolerance (``correct_region`` would draw at 1e-3 of the short side, ten times
    finer and as many times slower)."""
    from gough_design.certify.contour import contour_region

    problem = parse_problem(doc)
    tol = 1e-2 * problem.plane.diagonal
    region = contour_region(problem, None, tol)
    assert region.is_valid
    if not region.is_empty:
        assert shapely.box(*problem.plane.bounds).buffer(1e-12).contains(region)
    _judge(region, doc, 12, 3 * tol + 2e-3, 151, rel=ROUND_OFF, ring=True)


@pytest.mark.slow
def test_a_rail_speed_at_its_bound_everywhere() -> None:
    """Vertical rails and every motion along them at the bound: the rail speed is the
    bound at every reachable design, so the region is the reach region (the reach's
    closed form, ``rail_stroke`` with a max no pose passes: another engine), to the
    tolerance; the subdivision decides the flat boxes whole (no small box inside)."""
    from gough_design.certify.contour import ContourStats, contour_region

    doc = _flat_case(flat_rail_doc(), "vertical", "both")
    problem = parse_problem(doc)
    tol = 1e-2 * problem.plane.diagonal
    stats = ContourStats()
    region = contour_region(problem, None, tol, stats=stats)
    reach_doc = {**doc, "constraint": [{"kind": "rail_stroke", "max": 1e3}]}
    reach = correct_region(parse_problem(reach_doc), tol)[None]
    assert region.is_valid and not region.is_empty
    assert region.difference(reach.buffer(2 * tol)).is_empty
    assert reach.difference(region.buffer(2 * tol)).is_empty
    assert stats.extra["flat"] > 0
    # Small boxes only along the edge of reach (length about that of the reach
    # region's boundary over half the tolerance), none in the flat interior.
    assert stats.small <= 2 * reach.boundary.length / (0.5 * tol)


@pytest.mark.slow
def test_the_legend_says_rail_speed() -> None:
    """On a sliding robot the plot's legend names a ``leg_velocity`` the rail speed
    (what it bounds: the base joints' speed along their rails)."""
    from gough_design.figures.region import figure

    problem = parse_problem(_rail_doc(True))
    fig = figure(problem, tolerance=1e-3 * problem.plane.diagonal)
    (legend,) = fig.legends
    texts = [t.get_text() for t in legend.get_texts()]
    assert any(t.startswith("rail speed ≤ 0.5") for t in texts), texts
    assert not any("leg velocity" in t for t in texts), texts


def test_the_report_says_rail_speed_and_rail_travel() -> None:
    """The report's words on a sliding robot: its slack table's quantity and the
    stroke map's title (the rail travel, not a leg's max - min length)."""
    from gough_design import check
    from gough_design.report import _title, slack_rows

    problem = parse_problem(_rail_doc(True))
    rows = slack_rows(problem, check(problem, 0.9, 0.1))
    speed = [r for r in rows if r["constraint"].startswith("2:")]
    assert speed and all(r["quantity"] == "rail speed" for r in speed), speed
    assert speed[0]["constraint"] == "2: rail speed ≤ 0.5"
    assert "rail travel" in _title("stroke", sliding=True)
    assert "leg length" in _title("stroke")
