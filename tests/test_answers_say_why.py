"""Answers that say why: tightest where two legs touch at every design, check on a
singular robot (found by a new user trying the tool).

The truths are written here: the legs' distance and ``det J`` from the contract's
formulas (``OA_i = R1 u_i``, ``B_i = C + R r1 v_i``), not from the package.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from gough_design.cli import main
from gough_design.demo import DEMO_TOML
from gough_design.testing.problems import robot_head

#: Legs 1 and 2 mirror each other about the plane y = 0 at every design and pose of the
#: segment: base joints at -15 and 15 degrees (the demo's), platform joints at 15 and -15.
CROSSING = (
    robot_head((15, -15, 75, 165, 195, 285))
    + "[[segment]]\nfrom = [0.0, 0.0, 1.0]\nto = [0.3, 0.0, 1.1]\n\n"
    + '[[constraint]]\nkind = "leg_clearance"\nmin = 0.05\n'
)

#: The demo robot on its first segment, its platform turned 90 degrees about z.
TURNED = (
    DEMO_TOML.split("[[segment]]")[0]
    + "[[segment]]\nfrom = [-0.3, -0.2, 1.0]\nto = [0.3, -0.2, 1.1]\neuler_deg = [0, 0, 90]\n\n"
    + "[[constraint]]"
    + DEMO_TOML.split("[[constraint]]", 1)[1]
)


def _unit(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a), math.sin(a), 0.0])


def _axis_distance(A1, B1, A2, B2) -> float:
    """The distance between segments A1B1 and A2B2, by a dense grid on both (a test's
    truth: an upper bound within the grid's step of the exact one)."""
    s = np.linspace(0.0, 1.0, 401)
    P = A1 + s[:, None] * (B1 - A1)
    Q = A2 + s[:, None] * (B2 - A2)
    return float(np.min(np.linalg.norm(P[:, None] - Q[None], axis=2)))


@pytest.mark.slow
def test_tightest_says_why_where_two_legs_touch_at_every_design(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The truth: at three designs and the segment's start, legs 1 and 2 meet.
    for R1, r1 in ((0.5, 1.5), (1.0, 1.0), (1.9, 0.3)):
        C = np.array([0.0, 0.0, 1.0])
        d = _axis_distance(R1 * _unit(-15), C + r1 * _unit(15), R1 * _unit(15), C + r1 * _unit(-15))
        assert d < 5e-3
    path = tmp_path / "cross.toml"
    path.write_text(CROSSING)
    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert answer["bound"] is not None and abs(answer["bound"]) < 1e-9
    assert answer["confirmed"] is False
    assert "touch" in answer["note"]
    assert answer["warnings"] == []


def _sigma_ratio(R1: float, r1: float, yaw_deg: float, C: np.ndarray | None = None) -> float:
    """sigma_6 / sigma_1 of J at the platform centre ``C`` (default: the segment's start),
    from the contract's rows (the rotational block divided by ``max(r1, tiny)``, as check
    scales it: a ratio of the rank test, not the robot's conditioning)."""
    C = np.array([-0.3, -0.2, 1.0]) if C is None else C
    rows = []
    for a, b in zip([-15, 15, 105, 135, 225, 255], [-45, 45, 75, 165, 195, 285], strict=True):
        A = R1 * _unit(a)
        CB = r1 * _unit(b + yaw_deg)
        n = (C + CB - A) / np.linalg.norm(C + CB - A)
        rows.append(np.concatenate([n, np.cross(CB, n) / max(r1, 1e-300)]))
    s = np.linalg.svd(np.array(rows), compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def test_check_warns_where_the_design_is_singular(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _sigma_ratio(1.8, 0.3, 90.0) < 1e-9  # the truth: turned, J loses rank
    path = tmp_path / "turned.toml"
    path.write_text(TURNED)
    assert main(["check", str(path), "--R1", "1.8", "--r1", "0.3"]) == 0
    captured = capsys.readouterr()
    assert "feasible" in captured.out
    assert "loses rank" in captured.err
    # Not turned, the same design is regular (the truth) and nothing is said.
    assert _sigma_ratio(1.8, 0.3, 0.0) > 1e-3
    path.write_text(TURNED.replace("euler_deg = [0, 0, 90]\n", ""))
    assert main(["check", str(path), "--R1", "1.8", "--r1", "0.3"]) == 0
    assert "loses rank" not in capsys.readouterr().err


def _worst_condition(problem, R1: float, r1: float, length: float) -> float:
    """The largest 2-norm condition number of J (rows [n_i, (CB_i x n_i) / length]) over
    201 poses per segment: the test's truth, from the contract's formulas."""
    worst = 0.0
    u, v = problem.robot.base_dirs, problem.robot.platform_dirs
    for seg in problem.segments:
        for lam in np.linspace(0.0, 1.0, 201):
            C = seg.start + lam * (seg.end - seg.start)
            CB = r1 * v @ seg.rotation.T
            n = C + CB - R1 * u
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            s = np.linalg.svd(np.hstack([n, np.cross(CB, n) / length]), compute_uv=False)
            worst = max(worst, float(s[0] / s[-1]))
    return worst


@pytest.mark.slow
def test_choose_takes_the_conditioning_constraints_length() -> None:
    """With a conditioning constraint and no [choose] characteristic_length, the
    conditioning objective is the constraint's condition number (its length), not the
    one with the node's |r1|: best.json shows one number."""
    from gough_design.choose import choose
    from gough_design.load import read_problem

    text = DEMO_TOML + '\n[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = 0.5\n'
    p = read_problem(text.encode(), "demo+conditioning")
    c = choose(p, nodes=60)
    k = c.best
    R1, r1 = float(np.ravel(c.R1[k])[0]), float(np.ravel(c.r1[k])[0])  # a shared plane
    value = float(c.columns["conditioning"][k])
    truth, other = _worst_condition(p, R1, r1, 0.5), _worst_condition(p, R1, r1, abs(r1))
    assert abs(r1 - 0.5) > 0.05 and abs(truth - other) > 1e-3 * truth  # the two differ
    assert value == pytest.approx(truth, rel=2e-3)
    assert value <= c.check["constraints"][-1]["max_condition"] * (1 + 1e-9)


@given(
    st.one_of(st.just(0.0), st.floats(0.0, 2.0)),
    st.one_of(st.just(0.0), st.floats(0.0, 2.0)),
    st.sampled_from([0.0, 90.0, 45.0]),
)
def test_check_warns_exactly_where_the_vertices_lose_rank(R1: float, r1: float, yaw: float) -> None:
    """Random designs (0 included) and turns: the warning against the SVD of J at the
    segment's two ends written in the test (draws within a factor 10 of the threshold
    1e-8 left out)."""
    import contextlib
    import io

    from gough_design.cli.exact import _warn_if_singular
    from gough_design.load import read_problem

    ratios = []
    for C in (np.array([-0.3, -0.2, 1.0]), np.array([0.3, -0.2, 1.1])):
        ratios.append(_sigma_ratio(R1, r1, yaw, C))
    worst = min(ratios)
    assume(not (1e-9 <= worst <= 1e-7))
    text = TURNED.replace("euler_deg = [0, 0, 90]", f"euler_deg = [0, 0, {yaw:g}]")
    problem = read_problem(text.encode(), "turned")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        _warn_if_singular(problem, R1, r1)
    assert ("loses rank" in err.getvalue()) == (worst < 1e-8)


def test_a_bad_levels_spec_stays_one_line_with_the_notes_up_front(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The conditioning's notes are said as the work starts, after the input's checks:
    a bad ``--levels`` is one line, exit 2, no file."""
    path = tmp_path / "c.toml"
    path.write_text(
        DEMO_TOML + '\n[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = 0.5\n'
    )
    out = tmp_path / "levels.png"
    assert main(["plot", str(path), "--levels", "10,20,50", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--levels" in err and "note" not in err
    assert not out.exists()
