"""Six-degree-of-freedom paths: orientation along a path and its twist.

Every expected value is computed here with SciPy (``Rotation``) and numpy from
the contract's formulas ("Orientation along a path", "Twists at a pose"):
move k is workspace at ``Rot_{k-1}`` and at ``Rot_k``, each segment's ends
``C = origin + scale P - Rot tool_offset``; its twist ``v = (C_k - C_{k-1}) /
dt``, ``omega = rotvec(Rot_k Rot_{k-1}^-1) / dt``; the leg speed ``n . (v +
omega x CB)``.  Leg speeds are sampled densely along segments, never taken
from the package.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation
from test_cli import assert_one_line_error, run

from gough_design import Problem, load_problem, parse_problem
from gough_design.certify.pave import pave
from gough_design.certify.verify import verify
from gough_design.evaluate import check
from gough_design.load import _turning_moves
from gough_design.problem import Segment
from gough_design.trajectory import Moves, euler_quat, quat_mul, read_csv

ROBOT = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.5, 2.0]
r1 = [0.2, 1.0]
"""

SPEED = """
[[constraint]]
kind = "leg_velocity"
max = 0.3
along_path = true
"""

LENGTH = """
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.0
"""

U = np.array(
    [
        [math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0]
        for a in (-15, 15, 105, 135, 225, 255)
    ]
)
V = np.array(
    [
        [math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0]
        for a in (-45, 45, 75, 165, 195, 285)
    ]
)


def cue_rows(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, xyz, rpy of a random cue; row 5 turns in place, row 8 moves without turning."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    xyz = np.cumsum(rng.normal(0.0, 0.02, (n, 3)), axis=0)
    rpy = np.cumsum(rng.normal(0.0, 3.0, (n, 3)), axis=0)
    xyz[5] = xyz[4]
    rpy[8] = rpy[7]
    return t, xyz, rpy


def csv_text(t: np.ndarray, xyz: np.ndarray, rpy: np.ndarray) -> str:
    rows = ["t,x,y,z,roll,pitch,yaw"]
    rows += [
        ",".join(repr(float(v)) for v in (a, *p, *e)) for a, p, e in zip(t, xyz, rpy, strict=True)
    ]
    return "\n".join(rows) + "\n"


def write_problem(tmp_path: Path, csv: str, trajectory: str = "", extra: str = SPEED) -> Path:
    (tmp_path / "cue.csv").write_text(csv)
    path = tmp_path / "cue.toml"
    path.write_text(ROBOT + f'[[trajectory]]\nfile = "cue.csv"\n{trajectory}\n' + extra)
    return path


def expected_segments(
    t: np.ndarray,
    xyz: np.ndarray,
    rots: Rotation,
    origin: np.ndarray,
    scale: float,
    offset: np.ndarray,
    lines: list[int],
) -> list[dict[str, Any]]:
    """The contract's segments of every move, computed with SciPy, in the file's order."""
    out = []
    for k in range(1, len(t)):
        r0, r1 = rots[k - 1], rots[k]
        p0, p1 = origin + scale * xyz[k - 1], origin + scale * xyz[k]
        dt = t[k] - t[k - 1]
        v = ((p1 - r1.apply(offset)) - (p0 - r0.apply(offset))) / dt
        omega = (r1 * r0.inv()).as_rotvec() / dt
        turns = np.linalg.norm(omega) > 0
        for rot, end in ((r0, "from"), (r1, "to")) if turns else ((r0, None),):
            out.append(
                {
                    "start": p0 - rot.apply(offset),
                    "end": p1 - rot.apply(offset),
                    "rotation": rot.as_matrix(),
                    "v": v,
                    "omega": omega,
                    "name": f"cue.csv:{lines[k]}",
                    "orientation": end,
                }
            )
    return out


def assert_segments(segments: tuple[Segment, ...], expected: list[dict[str, Any]]) -> None:
    assert len(segments) == len(expected)
    for seg, exp in zip(segments, expected, strict=True):
        assert seg.name == exp["name"]
        assert seg.orientation == exp["orientation"]
        assert_allclose(seg.start, exp["start"], rtol=0, atol=1e-12)
        assert_allclose(seg.end, exp["end"], rtol=0, atol=1e-12)
        assert_allclose(seg.rotation, exp["rotation"], rtol=0, atol=1e-12)
        # The Euler angles the certified engine reads give the same rotation.
        again = Rotation.from_euler(seg.euler_seq, seg.euler_deg, degrees=True).as_matrix()
        assert_allclose(again, exp["rotation"], rtol=0, atol=1e-12)
        v = seg.path_velocity if seg.path_velocity is not None else np.zeros(3)
        assert_allclose(v, exp["v"], rtol=0, atol=1e-12)
        omega = seg.path_omega if seg.path_omega is not None else np.zeros(3)
        assert_allclose(omega, exp["omega"], rtol=0, atol=1e-12)
        assert seg.speed is not None
        assert seg.speed == pytest.approx(float(np.linalg.norm(exp["v"])), abs=1e-12)


# --- each move's orientation and twist ------------------------------------------------


@pytest.mark.parametrize("seq", ["xyz", "ZYX", "zxz"])
def test_roll_pitch_yaw_moves_and_twists_match_scipy(tmp_path: Path, seq: str) -> None:
    t, xyz, rpy = cue_rows(12, 1)
    origin, scale, offset = np.array([0.1, -0.2, 1.0]), 0.5, np.array([0.02, -0.01, 0.15])
    path = write_problem(
        tmp_path,
        csv_text(t, xyz, rpy),
        f"scale = {scale}\norigin = {origin.tolist()}\ntool_offset = {offset.tolist()}\n"
        f'euler_seq = "{seq}"',
    )
    problem = load_problem(path)
    rots = Rotation.from_euler(seq, rpy, degrees=True)
    lines = list(range(2, len(t) + 2))  # row k (from 0) is on line k + 2
    expected = expected_segments(t, xyz, rots, origin, scale, offset, lines)
    assert_segments(problem.segments, expected)
    # The move that turns in place is kept (two segments of zero length), with its twist.
    still = [s for s in problem.segments if s.name == "cue.csv:7"]
    assert len(still) == 2
    assert_allclose(still[0].start, still[0].end, rtol=0, atol=0)
    assert still[0].path_omega is not None
    # The move that does not turn is one segment.
    assert len([s for s in problem.segments if s.name == "cue.csv:10"]) == 1


def test_quaternion_columns_are_normalised_and_match_scipy(tmp_path: Path) -> None:
    t, xyz, rpy = cue_rows(10, 2)
    rots = Rotation.from_euler("xyz", rpy, degrees=True)
    q = rots.as_quat()
    q[1] *= -3.0  # the same orientation: any norm, either sign
    q[4] *= 0.25
    rows = ["t,qw,x,qx,y,qy,z,qz"]  # any column order
    rows += [
        ",".join(repr(float(v)) for v in (a, c[3], p[0], c[0], p[1], c[1], p[2], c[2]))
        for a, p, c in zip(t, xyz, q, strict=True)
    ]
    offset = np.array([0.0, 0.05, 0.1])
    path = write_problem(tmp_path, "\n".join(rows) + "\n", f"tool_offset = {offset.tolist()}")
    problem = load_problem(path)
    expected = expected_segments(t, xyz, rots, np.zeros(3), 1.0, offset, list(range(2, 12)))
    assert_segments(problem.segments, expected)


def test_file_orientations_compose_with_the_trajectorys_as_gcode_asks() -> None:
    """``Rot = Rot_traj Rot_file`` and durations from the feed, as a G-code reader gives them."""
    rng = np.random.default_rng(3)
    n = 6
    starts = rng.normal(0.0, 10.0, (n, 3))
    ends = starts + rng.normal(0.0, 5.0, (n, 3))
    r_start = Rotation.from_euler("xyz", rng.uniform(-30, 30, (n, 3)), degrees=True)
    r_end = Rotation.from_euler("xyz", rng.uniform(-30, 30, (n, 3)), degrees=True)
    feeds = rng.uniform(5.0, 20.0, n)  # file units (mm) per second
    moves = Moves(
        starts,
        ends,
        feeds,
        np.arange(1, n + 1, dtype=np.int64),
        np.zeros(n, bool),
        "p.ngc",
        r_start.as_quat(),
        r_end.as_quat(),
        None,  # no durations from the reader: length over feed
    )
    euler, scale = [10.0, -5.0, 30.0], 0.001
    origin, offset = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -0.15])
    probe = Segment(np.zeros(3), np.zeros(3), euler, "xyz")
    segs = _turning_moves(moves, probe, origin, offset, scale, None, False, "trajectory[1]")
    traj = Rotation.from_euler("xyz", euler, degrees=True)
    k = 0
    for m in range(n):
        r0, r1 = traj * r_start[m], traj * r_end[m]
        p0, p1 = origin + scale * starts[m], origin + scale * ends[m]
        dt = np.linalg.norm(ends[m] - starts[m]) / feeds[m]
        v = ((p1 - r1.apply(offset)) - (p0 - r0.apply(offset))) / dt
        omega = (r1 * r0.inv()).as_rotvec() / dt
        for rot, end in ((r0, "from"), (r1, "to")):
            seg = segs[k]
            k += 1
            assert (seg.name, seg.orientation) == (f"p.ngc:{m + 1}", end)
            assert_allclose(seg.start, p0 - rot.apply(offset), atol=1e-12)
            assert_allclose(seg.end, p1 - rot.apply(offset), atol=1e-12)
            assert_allclose(seg.rotation, rot.as_matrix(), atol=1e-12)
            assert seg.path_velocity is not None and seg.path_omega is not None
            assert_allclose(seg.path_velocity, v, atol=1e-12)
            assert_allclose(seg.path_omega, omega, atol=1e-12)
    assert k == len(segs)


def test_moves_without_a_duration_get_no_twist(tmp_path: Path) -> None:
    # A speed column: the move that only turns has no duration, the others do.
    text = "x,y,z,roll,pitch,yaw,speed\n0,0,0,0,0,0,1\n0.1,0,0,0,0,10,0.5\n0.1,0,0,5,0,10,0.5\n"
    problem = load_problem(write_problem(tmp_path, text))
    first = [s for s in problem.segments if s.name == "cue.csv:3"]
    turn = [s for s in problem.segments if s.name == "cue.csv:4"]
    assert [s.orientation for s in first] == ["from", "to"]
    dt = 0.1 / 0.5
    omega = Rotation.from_euler("xyz", [0, 0, 10], degrees=True).as_rotvec() / dt
    for s in first:
        assert s.path_omega is not None
        assert_allclose(s.path_omega, omega, atol=1e-12)
    assert [s.speed for s in turn] == [None, None]
    assert all(s.path_omega is None for s in turn)


def test_euler_to_quaternion_matches_scipy_for_every_sequence() -> None:
    rng = np.random.default_rng(4)
    angles = rng.uniform(-180, 180, (40, 3))
    for seq in ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz"):
        for s in (seq, seq.upper()):
            mine = Rotation.from_quat(euler_quat(s, angles)).as_matrix()
            assert_allclose(
                mine, Rotation.from_euler(s, angles, degrees=True).as_matrix(), atol=1e-14
            )
    p, q = Rotation.random(8, random_state=5), Rotation.random(8, random_state=6)
    assert_allclose(
        Rotation.from_quat(quat_mul(p.as_quat(), q.as_quat())).as_matrix(),
        (p * q).as_matrix(),
        atol=1e-14,
    )


def test_read_csv_fills_orientations_and_durations() -> None:
    m = read_csv("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n2,3,4,0,0,0,90\n", "c.csv", scale=2.0)
    assert m.durations is not None and m.start_quat is not None and m.end_quat is not None
    assert m.durations.tolist() == [2.0]
    assert_allclose(m.speeds, [2.0 * 5.0 / 2.0])
    assert_allclose(m.start_quat[0], [0, 0, 0, 1], atol=1e-15)
    assert_allclose(
        m.end_quat[0], Rotation.from_euler("xyz", [0, 0, 90], degrees=True).as_quat(), atol=1e-15
    )


# --- check: exact worst cases -----------------------------------------------------------


def sampled_speed(
    segments: list[dict[str, Any]], R1: float, r1: float, samples: int = 4001
) -> float:
    """Largest |n . (v + omega x CB)| over legs and densely sampled lambda (numpy, no package)."""
    lam = np.linspace(0.0, 1.0, samples)[:, None, None]
    worst = 0.0
    for s in segments:
        P = s["start"] + lam * (s["end"] - s["start"])  # (L, 1, 3)
        CB = r1 * (s["rotation"] @ V.T).T  # (6, 3)
        AB = P + CB[None] - R1 * U[None]
        n = AB / np.linalg.norm(AB, axis=-1, keepdims=True)
        Vb = s["v"] + np.cross(s["omega"], CB)  # (6, 3)
        worst = max(worst, float(np.abs(np.einsum("lij,ij->li", n, Vb)).max()))
    return worst


def segment_tables(segments: list[dict[str, Any]]) -> str:
    """The moves as [[segment]] tables, each with its orientation, speed and omega_deg_s."""
    out = []
    for s in segments:
        euler = Rotation.from_matrix(s["rotation"]).as_euler("xyz", degrees=True)
        speed = float(np.linalg.norm(s["v"]))
        out.append(
            "[[segment]]\n"
            f"from = {s['start'].tolist()}\nto = {s['end'].tolist()}\n"
            f"euler_deg = {euler.tolist()}\nspeed = {speed!r}\n"
            f"omega_deg_s = {np.degrees(s['omega']).tolist()}\nname = {json.dumps(s['name'])}\n"
        )
    return "\n".join(out)


@pytest.mark.parametrize("rows", [12, 60])  # 60 rows: more pieces than check's filter skips
def test_check_on_a_cue_equals_check_on_its_segment_tables(tmp_path: Path, rows: int) -> None:
    t, xyz, rpy = cue_rows(rows, 7)
    origin = np.array([0.0, 0.0, 1.0])
    problem = load_problem(
        write_problem(
            tmp_path, csv_text(t, xyz, rpy), f"origin = {origin.tolist()}", SPEED + LENGTH
        )
    )
    rots = Rotation.from_euler("xyz", rpy, degrees=True)
    expected = expected_segments(t, xyz, rots, origin, 1.0, np.zeros(3), list(range(2, rows + 2)))
    tables = tmp_path / "tables.toml"
    tables.write_text(ROBOT + segment_tables(expected) + SPEED + LENGTH)
    as_tables = load_problem(tables)
    for R1, r1 in ((1.2, 0.5), (0.7, 0.9), (1.9, 0.25)):
        a, b = check(problem, R1, r1), check(as_tables, R1, r1)
        assert a["feasible"] == b["feasible"]
        for ra, rb in zip(a["constraints"], b["constraints"], strict=True):
            for key, value in ra.items():
                if isinstance(value, float):
                    assert value == pytest.approx(rb[key], rel=1e-9, abs=1e-12), key
                elif isinstance(value, dict):  # a pose: the cue's also says which orientation
                    # Ties (a move's "to" segment ends where the next "from" begins)
                    # may be named either way: the pose itself must be the same.
                    other = dict(rb[key])
                    mine = {k: v for k, v in value.items() if k != "orientation"}
                    assert mine.keys() == other.keys()
                    sa = problem.segments[mine["segment"] - 1]
                    sb = as_tables.segments[other["segment"] - 1]
                    assert_allclose(sa.point(mine["lambda"]), sb.point(other["lambda"]), atol=1e-9)
                    assert_allclose(sa.rotation, sb.rotation, atol=1e-9)
                else:
                    assert value == rb[key], key
        speed = a["constraints"][0]["max_speed"]
        truth = sampled_speed(expected, R1, r1)
        assert truth <= speed * (1 + 1e-12)
        assert speed <= truth * (1 + 1e-6)


def twisting_segment() -> dict[str, Any]:
    """One segment (a :func:`segment_tables` entry) turning at a constant rate while it
    moves at 0.4 along itself."""
    seg = {
        "start": np.array([-0.2, 0.1, 0.9]),
        "end": np.array([0.3, -0.1, 1.1]),
        "rotation": Rotation.from_euler("xyz", [5, -10, 20], degrees=True).as_matrix(),
        "omega": np.radians([20.0, -35.0, 50.0]),
        "name": "twisting",
    }
    seg["v"] = 0.4 * (seg["end"] - seg["start"]) / np.linalg.norm(seg["end"] - seg["start"])
    return seg


def test_check_is_exact_on_a_twisting_segment_and_verify_encloses_it(tmp_path: Path) -> None:
    seg = twisting_segment()
    path = tmp_path / "p.toml"
    path.write_text(ROBOT + segment_tables([seg]) + SPEED)
    problem = load_problem(path)
    for R1, r1 in ((1.0, 0.3), (0.6, 0.95), (1.8, 0.6)):
        speed = check(problem, R1, r1)["constraints"][0]["max_speed"]
        truth = sampled_speed([seg], R1, r1, samples=200_001)
        assert truth <= speed * (1 + 1e-12)
        assert speed <= truth * (1 + 1e-9)
        got = verify(problem, R1, r1)["constraints"][0]["max_speed"]
        assert got["lower"] <= speed * (1 + 1e-12) and speed <= got["upper"] * (1 + 1e-12)


def test_check_takes_constraint_twists_on_segments_and_boxes(tmp_path: Path) -> None:
    """Rotating twists, once refused by check: exact there, against sampling."""
    rot = Rotation.from_euler("xyz", [0, 0, 10], degrees=True).as_matrix()
    text = (
        ROBOT
        + """
[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]
euler_deg = [0, 0, 10]
[[box]]
min = [-0.1, -0.1, 0.9]
max = [ 0.1,  0.1, 1.0]
euler_deg = [0, 0, 10]
[[constraint]]
kind = "leg_velocity"
max = 0.4
twists = [{v = [0.2, 0.1, 0.0], omega_deg_s = [0.0, 10.0, 30.0]}]
"""
    )
    path = tmp_path / "p.toml"
    path.write_text(text)
    problem = load_problem(path)
    v, omega = np.array([0.2, 0.1, 0.0]), np.radians([0.0, 10.0, 30.0])
    grid = np.linspace(0.0, 1.0, 61)
    X, Y, Z = np.meshgrid(grid, grid, grid, indexing="ij")
    lo, hi = np.array([-0.1, -0.1, 0.9]), np.array([0.1, 0.1, 1.0])
    box_points = lo + np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1) * (hi - lo)
    for R1, r1 in ((1.0, 0.3), (0.6, 0.95)):
        record = check(problem, R1, r1)["constraints"][0]
        seg = {
            "start": np.array([-0.3, -0.2, 1.0]),
            "end": np.array([0.3, -0.2, 1.1]),
            "rotation": rot,
            "v": v,
            "omega": omega,
        }
        truth = sampled_speed([seg], R1, r1, samples=100_001)
        CB = r1 * (rot @ V.T).T
        AB = box_points[:, None, :] + CB[None] - R1 * U[None]
        n = AB / np.linalg.norm(AB, axis=-1, keepdims=True)
        box = float(np.abs(np.einsum("pij,ij->pi", n, v + np.cross(omega, CB))).max())
        truth = max(truth, box)
        assert truth <= record["max_speed"] * (1 + 1e-12)
        assert record["max_speed"] <= truth * (1 + 1e-3)  # the box's grid is coarser
        assert record["velocity"] == "twist" and record["twist"] == 1


@pytest.mark.slow
def test_pave_encloses_the_region_with_a_path_twist(tmp_path: Path) -> None:
    seg = twisting_segment()
    path = tmp_path / "p.toml"
    path.write_text(ROBOT + segment_tables([seg]) + SPEED.replace("max = 0.3", "max = 0.6"))
    problem = load_problem(path)
    paving = pave(problem, 0.1)
    classes = {"inner": 0, "outer": 0}
    for (x0, y0, x1, y1), cls in paving[None]:
        if cls == "boundary":
            continue
        classes[cls] += 1
        for R1, r1 in ((x0, y0), (x1, y1), (x0, y1), (x1, y0), ((x0 + x1) / 2, (y0 + y1) / 2)):
            speed = sampled_speed([seg], R1, r1, samples=2001)
            if cls == "inner":
                assert speed <= 0.6 * (1 + 1e-9)
            elif (R1, r1) == ((x0 + x1) / 2, (y0 + y1) / 2):
                # An outer box holds no correct design: its centre's true worst case is
                # at least the sampled one, and check says which way it goes.
                assert check(problem, R1, r1)["constraints"][0]["max_speed"] > 0.6
    assert classes["inner"] and classes["outer"]


# --- the commands -------------------------------------------------------------------


def test_cue_example_runs_through_check_and_verify(
    capsys: pytest.CaptureFixture[str],
) -> None:
    example = Path(__file__).parent.parent / "docs" / "examples" / "cue.toml"
    status, out, err = run(capsys, "check", example, "--R1", "1.2", "--r1", "0.6", "--json")
    assert status == 0, err
    answer = json.loads(out)
    assert answer["feasible"] is True
    pose = answer["constraints"][0]["pose"]
    assert pose["name"].startswith("cue.csv:") and pose["orientation"] in ("from", "to")
    status, out, err = run(capsys, "verify", example, "--R1", "1.2", "--r1", "0.6", "--json")
    assert status == 0, err
    proved = json.loads(out)["constraints"][0]["max_speed"]
    speed = answer["constraints"][0]["max_speed"]
    assert proved["lower"] <= speed * (1 + 1e-12) and speed <= proved["upper"] * (1 + 1e-12)


@pytest.mark.slow
def test_choose_takes_rotation_rates(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """choose takes a CSV cue's path twists (its features: tests/test_choose.py's dense
    sampling of n . (v + omega x CB)); it writes its files and exits 0."""
    t, xyz, rpy = cue_rows(10, 8)
    fast = SPEED.replace("max = 0.3", "max = 2.0")  # a bound the cue's twists leave room in
    path = write_problem(tmp_path, csv_text(t, xyz, rpy), "origin = [0, 0, 1.2]", fast)
    status, out, err = run(capsys, "choose", path, "-o", tmp_path / "chosen", "--nodes", "60")
    assert status == 0, err
    written = {f.name for f in (tmp_path / "chosen").iterdir()}
    assert {"nodes.csv", "best.json", "report.html"} <= written


def _cue_verdict(problem: Problem, R1: np.ndarray, r1: np.ndarray) -> np.ndarray:
    """Leg lengths and leg speeds under each segment's path twist, sampled densely (201
    points a segment): rho_dot = n . (v + omega x CB), from the contract's formulas."""
    u, w = np.asarray(problem.robot.base_dirs), np.asarray(problem.robot.platform_dirs)
    speed, length = problem.constraints
    lam = np.linspace(0.0, 1.0, 201)
    ok = np.ones(R1.shape, bool)
    for s in problem.segments:
        C = s.start[None] + lam[:, None] * (s.end - s.start)[None]
        d = s.end - s.start
        v = s.velocity if s.velocity is not None else s.speed * d / np.linalg.norm(d)
        omega = np.radians(s.omega_deg_s if s.omega_deg_s is not None else np.zeros(3))
        for i in range(len(u)):
            CB = r1[:, None] * (s.rotation @ w[i])[None, :]
            X = C[None] + CB[:, None, :] - R1[:, None, None] * u[i][None, None, :]
            rho = np.linalg.norm(X, axis=2)
            ok &= (rho.min(axis=1) >= length.min) & (rho.max(axis=1) <= length.max)
            VB = v[None, :] + np.cross(omega[None, :], CB)
            leg_speed = np.abs(np.einsum("nlk,nk->nl", X, VB)) / rho
            ok &= leg_speed.max(axis=1) <= speed.bound(i)
    return ok


@pytest.mark.slow
def test_region_of_a_turning_path_matches_dense_sampling(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The cue's region (certified contours: its twists are no conics) against a grid."""
    import shapely

    from gough_design import correct_region

    example = Path(__file__).parent.parent / "docs" / "examples" / "cue.toml"
    problem = load_problem(example)
    assert any(s.omega_deg_s is not None for s in problem.segments)
    region = correct_region(problem)[None]
    x0, y0, x1, y1 = problem.plane.bounds
    m = 30
    gx, gy = np.meshgrid(
        x0 + (np.arange(m) + 0.5) * (x1 - x0) / m, y0 + (np.arange(m) + 0.5) * (y1 - y0) / m
    )
    R1, r1 = gx.ravel(), gy.ravel()
    truth = _cue_verdict(problem, R1, r1)
    assert 0.1 < truth.mean() < 0.9  # the constraints cut the plane
    # The twists matter: without their omega x CB term the verdict differs somewhere.
    still = dataclasses.replace(
        problem,
        segments=tuple(dataclasses.replace(s, omega_deg_s=None) for s in problem.segments),
    )
    assert (_cue_verdict(still, R1, r1) != truth).any()
    inside = shapely.contains_xy(region, R1, r1)
    differ = np.flatnonzero(inside != truth)
    if len(differ):  # only within a cell of the boundary (the sampling's own error)
        dist = shapely.distance(region.boundary, shapely.points(R1[differ], r1[differ]))
        assert dist.max() <= 0.5 * (x1 - x0) / m
    status, _, err = run(capsys, "region", example, "-o", tmp_path / "r.geojson")
    assert status == 0, err
    feature = json.loads((tmp_path / "r.geojson").read_text())["features"][0]
    assert feature["properties"]["method"] == "conics + certified contour"  # leg_length


def test_a_constraint_twist_is_drawn_by_region_and_checked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A constraint's rotating twists: region draws them (certified contours), check takes them."""
    example = Path(__file__).parent.parent / "docs" / "examples" / "twists.toml"
    assert load_problem(example).has_rotation_rates
    status, _, err = run(capsys, "region", example, "-o", tmp_path / "r.geojson")
    assert status == 0, err
    feature = json.loads((tmp_path / "r.geojson").read_text())["features"][0]
    assert feature["properties"]["method"] == "certified contour"
    status, out, err = run(capsys, "check", example, "--R1", "1", "--r1", "0.5")
    assert status == 0, err


@pytest.mark.slow
def test_plot_workspace_draws_the_orientation_along_the_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gough_design.figures.workspace import workspace_figure

    t, xyz, rpy = cue_rows(30, 9)
    problem = load_problem(write_problem(tmp_path, csv_text(t, xyz, rpy)))
    fig = workspace_figure(problem, 1.2, 0.6)
    zoom = fig.axes[1]
    frames = {c.get_gid(): c for c in zoom.collections if str(c.get_gid()).startswith("orient")}
    assert sorted(frames) == ["orientation-x", "orientation-y", "orientation-z"]
    moves = [s for s in problem.segments if s.orientation != "to"]  # 29 moves
    step = math.ceil(len(moves) / 24)
    for k, axis in enumerate("xyz"):
        segs = frames[f"orientation-{axis}"]._segments3d  # the 3D data (as test_workspace_plot)
        assert len(segs) == len(range(0, len(moves), step))
        for drawn, move in zip(segs, moves[::step], strict=True):
            base, tip = np.asarray(drawn)[0], np.asarray(drawn)[1]
            assert_allclose(base, move.start, atol=1e-12)
            # The frame's axis k is the platform's: the k-th column of its rotation.
            direction = (tip - base) / np.linalg.norm(tip - base)
            assert_allclose(direction, move.rotation[:, k], atol=1e-9)
    status, out, err = run(
        capsys, "plot", "--workspace", tmp_path / "cue.toml", "-o", tmp_path / "w.png"
    )
    assert status == 0, err  # the default design: a point of the region (certified contours)
    assert (tmp_path / "w.png").exists()


# --- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("csv", "trajectory", "needles"),
    [
        (
            "x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,1\n1,0,0,0,0,0,0\n",
            "",
            ("cue.csv:3", "qx, qy, qz, qw", "norm"),
        ),
        (
            "x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,1\n1,0,0,1e-10,0,0,0\n",
            "",
            ("cue.csv:3", "qx", "1e-09"),
        ),
        ("t,x,y,z,roll,pitch\n0,0,0,0,0,0\n1,1,0,0,0,0\n", "", ("cue.csv:1", "'yaw'")),
        ("t,x,y,z,roll,pitch,yaw,qw\n0,0,0,0,0,0,0,1\n", "", ("cue.csv:1", "not both")),
        (
            "t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n1,1,0,0,0,0,5\n",
            "euler_deg = [0, 0, 10]",
            ("trajectory[1].euler_deg", "roll, pitch, yaw", "not both"),
        ),
        ("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n1,1,0,0,0,x,5\n", "", ("cue.csv:3", "pitch")),
        (
            "x,y,z,roll,pitch,yaw\n0,0,0,0,0,0\n0,0,0,0,0,5\n",  # turns, no duration
            "",
            ("constraint[1].along_path", "speed"),
        ),
    ],
)
def test_bad_input_is_one_line_naming_file_line_and_column(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    csv: str,
    trajectory: str,
    needles: tuple[str, ...],
) -> None:
    path = write_problem(tmp_path, csv, trajectory)
    out_file = tmp_path / "region.geojson"
    for argv in (
        ["check", path, "--R1", "1", "--r1", "0.5"],
        ["pave", path, "--eps", "0.1", "-o", out_file],
    ):
        status, out, err = run(capsys, *argv)
        assert status == 2
        assert out == ""
        assert_one_line_error(err, *needles)
        assert not out_file.exists()


def test_omega_deg_s_needs_a_speed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "p.toml"
    path.write_text(
        ROBOT + "[[segment]]\nfrom = [0, 0, 1]\nto = [0.1, 0, 1]\nomega_deg_s = [0, 0, 5]\n" + SPEED
    )
    status, out, err = run(capsys, "check", path, "--R1", "1", "--r1", "0.5")
    assert status == 2 and out == ""
    assert_one_line_error(err, "segment[1].omega_deg_s", "speed")
    path.write_text(
        ROBOT + "[[segment]]\nfrom = [0, 0, 1]\nto = [0.1, 0, 1]\nspeed = 0.1\n"
        "omega_deg_s = [0, 5]\n" + SPEED
    )
    status, out, err = run(capsys, "check", path, "--R1", "1", "--r1", "0.5")
    assert status == 2
    assert_one_line_error(err, "segment[1].omega_deg_s")


def test_segment_tables_with_omega_read_alike_in_batch_and_one_by_one() -> None:
    from gough_design.load import _segment, _segments

    rng = np.random.default_rng(11)
    tables: list[dict[str, Any]] = []
    for k in range(20):
        table: dict[str, Any] = {
            "from": rng.normal(size=3).tolist(),
            "to": rng.normal(size=3).tolist(),
            "euler_deg": rng.uniform(-20, 20, 3).tolist(),
            "speed": float(rng.uniform(0, 1)),
        }
        if k % 3:
            table["omega_deg_s"] = [0.0, 0.0, 0.0] if k == 4 else rng.normal(0, 20, 3).tolist()
        tables.append(table)
    batch = _segments(tables)  # more than 16 plain tables: read as arrays
    for k, (seg, table) in enumerate(zip(batch, tables, strict=True)):
        one = _segment(table, f"segment[{k + 1}]")
        for name in ("start", "end", "euler_deg", "rotation"):
            assert_allclose(getattr(seg, name), getattr(one, name), rtol=0, atol=0)
        assert seg.speed == one.speed
        if one.omega_deg_s is None:
            assert seg.omega_deg_s is None
        else:
            assert seg.omega_deg_s is not None
            assert_allclose(seg.omega_deg_s, one.omega_deg_s, rtol=0, atol=0)


_angle = st.floats(-60.0, 60.0, allow_nan=False)
_rate = st.floats(-90.0, 90.0, allow_nan=False)
_coord = st.floats(-0.4, 0.4, allow_nan=False)


@given(
    start=st.tuples(_coord, _coord, st.floats(0.7, 1.3)),
    end=st.tuples(_coord, _coord, st.floats(0.7, 1.3)),
    euler=st.tuples(_angle, _angle, _angle),
    omega=st.tuples(_rate, _rate, _rate),
    speed=st.floats(0.0, 1.0, allow_nan=False),
    R1=st.floats(0.5, 2.0),
    r1=st.floats(0.2, 1.0),
)
def test_check_on_random_twisting_segments_matches_dense_sampling(
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    euler: tuple[float, float, float],
    omega: tuple[float, float, float],
    speed: float,
    R1: float,
    r1: float,
) -> None:
    a, b = np.array(start), np.array(end)
    assume(np.linalg.norm(b - a) > 1e-3)
    seg = {
        "start": a,
        "end": b,
        "rotation": Rotation.from_euler("xyz", euler, degrees=True).as_matrix(),
        "omega": np.radians(omega),
        "v": speed * (b - a) / np.linalg.norm(b - a),
        "name": "s",
    }
    assume(np.linalg.norm(seg["v"]) + np.linalg.norm(seg["omega"]) > 1e-6)
    problem = parse_problem(tomllib.loads(ROBOT + segment_tables([seg]) + SPEED))
    got = check(problem, R1, r1)["constraints"][0]["max_speed"]
    truth = sampled_speed([seg], R1, r1, samples=20001)
    assert truth <= got * (1 + 1e-12) + 1e-15
    # Sampling misses the peak by at most O(h^2): well within 1e-5 here.
    assert got <= truth * (1 + 1e-5) + 1e-12


def test_a_cue_without_rotation_rates_has_a_region(tmp_path: Path) -> None:
    """Orientations alone (no along_path) are conic pieces: region takes them, and agrees."""
    from shapely import Point

    from gough_design.region import correct_region

    t, xyz, rpy = cue_rows(12, 12)
    velocity = '[[constraint]]\nkind = "leg_velocity"\nmax = 0.12\nvelocities = [[0.1, 0, 0.1]]\n'
    path = write_problem(tmp_path, csv_text(t, xyz, rpy), "origin = [0, 0, 1.0]", velocity)
    problem = load_problem(path)
    assert not problem.has_rotation_rates
    region = correct_region(problem, tolerance=1e-4)[None]
    assert 0 < region.area < 1.5 * 0.8
    rng = np.random.default_rng(13)
    for R1, r1 in zip(rng.uniform(0.5, 2.0, 40), rng.uniform(0.2, 1.0, 40), strict=True):
        if region.exterior.distance(Point(R1, r1)) < 1e-3:
            continue  # too close to the boundary to judge at this tolerance
        assert check(problem, R1, r1)["feasible"] == region.contains(Point(R1, r1))


def test_identity_orientations_from_a_reader_keep_the_plain_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A 3-axis G-code program read by a 5-axis reader (every quaternion the identity)."""
    import gough_design.trajectory as trajectory

    moves = Moves(
        np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]),
        np.array([[10.0, 0.0, 0.0], [10.0, 5.0, 0.0]]),
        np.array([10.0, 10.0]),
        np.array([2, 3], dtype=np.int64),
        np.zeros(2, bool),
        "p.ngc",
        np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)),
        np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)),
        np.array([1.0, 0.5]),
    )
    # load imports the readers when a [[trajectory]] table asks for them
    monkeypatch.setattr(trajectory, "read_path", lambda *args, **kwargs: moves)
    (tmp_path / "p.ngc").write_text("")
    path = tmp_path / "p.toml"
    path.write_text(
        ROBOT + '[[trajectory]]\nfile = "p.ngc"\nscale = 0.01\neuler_deg = [0, 0, 10]\n' + SPEED
    )
    problem = load_problem(path)
    assert [s.name for s in problem.segments] == ["p.ngc:2", "p.ngc:3"]
    assert [s.orientation for s in problem.segments] == [None, None]
    rot = Rotation.from_euler("xyz", [0, 0, 10], degrees=True).as_matrix()
    for s in problem.segments:
        assert_allclose(s.rotation, rot, atol=1e-15)
        assert s.euler_deg.tolist() == [0.0, 0.0, 10.0]
        assert s.speed == pytest.approx(0.1)
        assert s.omega_deg_s is None


def test_feasible_at_many_designs_agrees_with_check_under_rotation_rates(tmp_path: Path) -> None:
    """The pointwise verdict the contour engine will call, against check design by design."""
    t, xyz, rpy = cue_rows(10, 14)
    twist = (
        '[[constraint]]\nkind = "leg_velocity"\nmax = 0.6\nalong_path = true\n'
        "twists = [{v = [0.05, 0, 0], omega_deg_s = [0, 0, 20]}]\n"
    )
    box = "[[box]]\nmin = [-0.05, -0.05, 0.95]\nmax = [0.05, 0.05, 1.05]\neuler_deg = [0, 5, 0]\n"
    (tmp_path / "cue.csv").write_text(csv_text(t, xyz, rpy))
    path = tmp_path / "p.toml"
    path.write_text(ROBOT + box + '[[trajectory]]\nfile = "cue.csv"\norigin = [0, 0, 1]\n' + twist)
    problem = load_problem(path)
    c = problem.constraints[0]
    rng = np.random.default_rng(15)
    R1, r1 = rng.uniform(0.5, 2.0, 30), rng.uniform(0.2, 1.0, 30)
    ok = np.ones(30, bool)
    for leg in range(problem.robot.legs):
        ok &= c.feasible(problem, leg, R1, r1)
    for k in range(30):
        record = check(problem, float(R1[k]), float(r1[k]))["constraints"][0]
        if abs(record["max_ratio"] - 1) > 1e-9:
            assert ok[k] == (record["max_ratio"] <= 1), k
    assert ok.any() and not ok.all()


@pytest.mark.slow
def test_check_on_a_long_cue_with_a_constraint_twist_against_sampling(tmp_path: Path) -> None:
    """More pieces than check's filter skips: the filter must keep the worst under twists."""
    t, xyz, rpy = cue_rows(60, 16)
    twist = (
        '[[constraint]]\nkind = "leg_velocity"\nmax = 0.6\nalong_path = true\n'
        "twists = [{v = [0.05, 0, 0.02], omega_deg_s = [10, 0, 40]}]\n"
    )
    origin = np.array([0.0, 0.0, 1.0])
    problem = load_problem(
        write_problem(tmp_path, csv_text(t, xyz, rpy), f"origin = {origin.tolist()}", twist)
    )
    rots = Rotation.from_euler("xyz", rpy, degrees=True)
    moves = expected_segments(t, xyz, rots, origin, 1.0, np.zeros(3), list(range(2, 62)))
    turned = [
        {**s, "v": np.array([0.05, 0, 0.02]), "omega": np.radians([10.0, 0.0, 40.0])} for s in moves
    ]
    for R1, r1 in ((1.2, 0.5), (0.7, 0.9), (1.9, 0.25)):
        record = check(problem, R1, r1)["constraints"][0]
        truth = max(sampled_speed(moves, R1, r1), sampled_speed(turned, R1, r1))
        assert truth <= record["max_speed"] * (1 + 1e-12)
        assert record["max_speed"] <= truth * (1 + 1e-6)


def test_twist_speeds_and_leg_lengths_batched_in_chunks_match_sampling(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The segments' batched extremes (chunks of pieces x designs) against dense sampling.

    A chunk limit far below the path's size makes every chunk boundary fall inside it,
    the last chunk a short one.
    """
    from gough_design.constraints import leg_velocity, poses
    from gough_design.constraints.length import length_range

    monkeypatch.setattr(poses, "CHUNK", 12)  # 5 designs: chunks of 2 of the 13 segments
    rng = np.random.default_rng(21)
    points = rng.uniform([-0.3, -0.3, 0.8], [0.3, 0.3, 1.2], (14, 3))
    eulers = rng.uniform(-20.0, 20.0, (13, 3))
    v, omega = np.array([0.05, 0.0, 0.02]), np.array([10.0, 0.0, 40.0])
    tables = "".join(
        f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\neuler_deg = {e.tolist()}\n"
        for a, b, e in zip(points[:-1], points[1:], eulers, strict=True)
    )
    twist = (
        '[[constraint]]\nkind = "leg_velocity"\nmax = 0.3\n'
        f"twists = [{{v = {v.tolist()}, omega_deg_s = {omega.tolist()}}}]\n"
    )
    problem = parse_problem(tomllib.loads(ROBOT + tables + twist))
    c = problem.constraints[0]
    segs = [
        {
            "start": a,
            "end": b,
            "rotation": Rotation.from_euler("xyz", e, degrees=True).as_matrix(),
            "v": v,
            "omega": np.radians(omega),
        }
        for a, b, e in zip(points[:-1], points[1:], eulers, strict=True)
    ]
    R1, r1 = rng.uniform(0.5, 2.0, 5), rng.uniform(0.2, 1.0, 5)
    worst = np.max([leg_velocity._slack(c, problem, leg, R1, r1) for leg in range(6)], axis=0)
    lam = np.linspace(0.0, 1.0, 4001)[:, None]
    for k in range(5):
        truth = sampled_speed(segs, float(R1[k]), float(r1[k]))
        got = worst[k] + 0.3
        assert truth <= got * (1 + 1e-12)
        assert got <= truth * (1 + 1e-5)
        for leg in range(6):
            lengths = np.concatenate(
                [
                    np.linalg.norm(
                        s["start"]
                        + lam * (s["end"] - s["start"])
                        + r1[k] * (s["rotation"] @ V[leg])
                        - R1[k] * U[leg],
                        axis=1,
                    )
                    for s in segs
                ]
            )
            lo, hi, where_lo, where_hi = length_range(problem, leg, R1[k : k + 1], r1[k : k + 1])
            assert hi[0] == pytest.approx(lengths.max(), rel=1e-14)  # at an end: sampled
            assert lengths.min() - 1e-6 <= lo[0] <= lengths.min() * (1 + 1e-14)
            # The named piece and lambda give the extreme.
            for (piece, t), value in ((where_lo[0], lo[0]), (where_hi[0], hi[0])):
                P = piece.start + t * (piece.end - piece.start)
                AB = P + r1[k] * (piece.rotation @ V[leg]) - R1[k] * U[leg]
                assert np.linalg.norm(AB) == pytest.approx(value, rel=1e-12)
        # Many designs at once give the same extremes as one at a time.
        many = length_range(problem, 2, R1, r1)
        one = length_range(problem, 2, R1[k : k + 1], r1[k : k + 1])
        assert many[0][k] == one[0][0] and many[1][k] == one[1][0]
