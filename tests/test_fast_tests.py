"""Kinds give the fast paths their tests (``Constraint.fast_tests``, constraints/fast.py).

A kind written here, unknown to the package, gets the long path's fast path
(the region's filter proves most pieces and the exact engine runs on a
working set), ``check``'s worst pieces and ``choose``'s numpy pass, with no
edit in ``src/``.  The joint angle's threshold is the signed cosine: at
``max_deg = 120`` a leg at 100 degrees from the axis is allowed (``|cos|``
against ``cos 60`` would refuse it: the angles 60 and 120 would be one bound).

The truth in this file is a dense sampling of the leg vectors
``AB = C + Rot (r1 v) - R1 u`` along every segment, written here with numpy
and SciPy's rotations from the contract's formulas.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gough_design import (
    DesignPlane,
    JointAngle,
    LegLength,
    Problem,
    Robot,
    Segment,
    check,
    correct_region,
)
from gough_design.constraints import Constraint
from gough_design.constraints.fast import CosineAtLevel, FastTest, LengthInRange, Pieces
from gough_design.spans import Carrier, Pinches

Array = NDArray[np.float64]

BASE = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (0, 120, 240)]
PLATFORM = [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0] for a in (60, 180, 300)]
PLANE = ((-1.0, 2.0), (-1.0, 2.0))


def _path(n: int = 60) -> list[tuple[list[float], list[float], list[float]]]:
    """``n`` segments of a wavy helix (more pieces than the filter's threshold, 40)."""
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    pts = np.stack([0.35 * np.cos(t), 0.35 * np.sin(t), 0.9 + 0.1 * np.sin(3 * t)], axis=1)
    return [
        (pts[k].tolist(), pts[k + 1].tolist(), [4.0 * math.sin(k), 0.0, 3.0 * k % 20.0])
        for k in range(n)
    ]


PATH = _path()


def _problem(*constraints: Constraint, segments: tuple[Segment, ...] | None = None) -> Problem:
    return Problem(
        Robot(np.array(BASE), np.array(PLATFORM)),
        DesignPlane(*PLANE),
        segments=segments or tuple(Segment(s, e, eu) for s, e, eu in PATH),
        constraints=constraints,
    )


def _sampled(R1: Array, r1: Array, axis: Array, samples: int = 201) -> tuple[Array, Array]:
    """Per design (N,): the largest leg length and the largest angle (degrees) between a
    leg and ``axis`` (base frame), over the legs and ``samples`` poses a segment."""
    lam = np.linspace(0.0, 1.0, samples)
    longest = np.full(R1.shape, -np.inf)
    widest = np.full(R1.shape, -np.inf)
    for start, end, euler in PATH:
        rot = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
        C = np.asarray(start) + lam[:, None] * (np.asarray(end) - np.asarray(start))
        for u, v in zip(BASE, PLATFORM, strict=True):
            AB = (
                C[None]
                + r1[:, None, None] * (rot @ np.asarray(v))[None, None]
                - R1[:, None, None] * np.asarray(u)[None, None]
            )
            length = np.linalg.norm(AB, axis=2)
            cos = np.clip((AB @ axis) / length, -1.0, 1.0)
            longest = np.maximum(longest, length.max(axis=1))
            widest = np.maximum(widest, np.degrees(np.arccos(cos)).max(axis=1))
    return longest, widest


def _grid(n: int) -> tuple[Array, Array]:
    (x0, x1), (y0, y1) = PLANE
    gx, gy = np.meshgrid(np.linspace(x0, x1, n + 2)[1:-1], np.linspace(y0, y1, n + 2)[1:-1])
    return gx.ravel(), gy.ravel()


@dataclasses.dataclass(frozen=True, eq=False)
class Tether(Constraint):
    """A kind unknown to the package: each leg at most ``length`` long and within
    ``cone_deg`` of the vertical.  Its exact engine is the two kinds' it combines; its
    fast tests are two shapes of constraints/fast.py."""

    kind: ClassVar[str] = "tether"
    keys: ClassVar[frozenset[str]] = frozenset({"kind", "length", "cone_deg"})
    length: float
    cone_deg: float

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Tether:
        raise NotImplementedError  # built in the test, never read from a file

    def _parts(self) -> tuple[LegLength, JointAngle]:
        return LegLength(max=self.length), JointAngle("base", [0.0, 0.0, 1.0], self.cone_deg)

    def fast_tests(self, leg: int, pieces: Pieces) -> list[FastTest]:
        return [
            LengthInRange(None, self.length),
            CosineAtLevel(np.array([0.0, 0.0, 1.0]), self.cone_deg),
        ]

    def carriers(self, problem: Problem, legs: Sequence[int]) -> list[list[Carrier]]:
        a, b = (part.carriers(problem, legs) for part in self._parts())
        return [x + y for x, y in zip(a, b, strict=True)]

    def pinches(self, problem: Problem, legs: Sequence[int]) -> list[Pinches]:
        a, b = (part.pinches(problem, legs) for part in self._parts())
        return [
            (np.concatenate([pa, pb]), np.concatenate([da, db]))
            for (pa, da), (pb, db) in zip(a, b, strict=True)
        ]

    def feasible(self, problem: Problem, leg: int, R1: Array, r1: Array) -> NDArray[np.bool_]:
        a, b = (part.feasible(problem, leg, R1, r1) for part in self._parts())
        return a & b

    def report(self, problem: Problem, R1: Array, r1: Array) -> Any:
        length, angle = (part.report(problem, R1, r1) for part in self._parts())
        ratio = max(length["max_length"] / self.length, angle["max_angle_deg"] / self.cone_deg)
        return {
            "kind": self.kind,
            "ok": bool(length["ok"] and angle["ok"]),
            "max_length": length["max_length"],
            "max_angle_deg": angle["max_angle_deg"],
            "ratio": ratio,
        }


@pytest.fixture
def spied(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[Any]]:
    """What the fast paths of relevance.py saw: each working set, and each worst-pieces call."""
    from gough_design import relevance

    seen: dict[str, list[Any]] = {"working": [], "worst": []}
    restricted, worst = relevance.restricted, relevance.worst_pieces

    def spy_restricted(problem: Problem, working: dict[int, Any]) -> Problem:
        seen["working"].append({leg: len(s) for leg, s in working.items()})
        return restricted(problem, working)

    def spy_worst(problem: Problem, R1: Array, r1: Array) -> dict[int, Any]:
        out = worst(problem, R1, r1)
        seen["worst"].append({leg: len(s) for leg, s in out.items()})
        return out

    monkeypatch.setattr(relevance, "restricted", spy_restricted)
    monkeypatch.setattr(relevance, "worst_pieces", spy_worst)
    return seen


@pytest.mark.slow
def test_a_kind_written_here_gets_the_long_paths_fast_path(spied: dict[str, list[Any]]) -> None:
    c = Tether(length=1.5, cone_deg=55.0)
    problem = _problem(c)
    region = correct_region(problem)[None]
    # The fast path ran: the exact engine saw working sets, each far smaller than the path.
    assert spied["working"], "the region's filter did not run"
    assert max(max(w.values()) for w in spied["working"]) < len(PATH) // 2, spied["working"]
    R1, r1 = _grid(25)
    longest, widest = _sampled(R1, r1, np.array([0.0, 0.0, 1.0]))
    judged = (np.abs(longest - c.length) > 1e-3) & (np.abs(widest - c.cone_deg) > 0.05)
    truth = (longest <= c.length) & (widest <= c.cone_deg)
    inside = shapely.contains_xy(region, R1, r1)
    wrong = np.flatnonzero(judged & (inside != truth))
    assert not wrong.size, [(R1[i], r1[i], longest[i], widest[i]) for i in wrong[:5]]
    # Both tests bind somewhere: designs fail on the length alone, on the angle alone.
    assert np.any(judged & (longest > c.length) & (widest <= c.cone_deg))
    assert np.any(judged & (longest <= c.length) & (widest > c.cone_deg))
    assert np.any(judged & truth)
    # check at one design evaluates only its worst pieces (relevance.worst_pieces), and
    # reports the sampled worst values.
    for x, y in [(0.3, 0.4), (1.2, -0.5)]:
        row = check(problem, x, y)["constraints"][0]
        want_len, want_deg = _sampled(np.array([x]), np.array([y]), np.array([0, 0, 1.0]), 4001)
        assert want_len[0] - 1e-12 <= row["max_length"] <= want_len[0] + 1e-6, row
        assert want_deg[0] - 1e-9 <= row["max_angle_deg"] <= want_deg[0] + 1e-4, row
    assert spied["worst"] and max(max(w.values()) for w in spied["worst"]) < len(PATH)


def test_a_kind_without_fast_tests_takes_every_piece(spied: dict[str, list[Any]]) -> None:
    """The default (no ``fast_tests``): no filter, no worst pieces; the engine on every piece."""
    from gough_design import relevance

    @dataclasses.dataclass(frozen=True, eq=False)
    class Slow(Tether):
        kind: ClassVar[str] = "slow_tether"
        fast_tests = Constraint.fast_tests  # type: ignore[assignment]

    assert not Slow.has_fast_tests and Tether.has_fast_tests
    problem = _problem(Slow(length=1.9, cone_deg=55.0))
    assert not relevance.supported(problem) and not relevance.supported(problem, True)
    assert relevance.at_design(problem, np.zeros(3), np.zeros(3)) is problem
    assert not spied["worst"]


@pytest.mark.slow
def test_choose_takes_a_single_family_kind_through_the_numpy_pass() -> None:
    """A kind written here whose only test is a length: WorstCase takes it (no record per
    design), and its ratio is the sampled longest leg over the bound."""
    from gough_design.features import WorstCase, worst_ratios

    @dataclasses.dataclass(frozen=True, eq=False)
    class Reach(Tether):
        kind: ClassVar[str] = "reach"

        def fast_tests(self, leg: int, pieces: Pieces) -> list[FastTest]:
            return [LengthInRange(None, self.length)]

        def report(self, problem: Problem, R1: Array, r1: Array) -> Any:
            raise AssertionError("the numpy pass reads no record")

    c = Reach(length=1.9, cone_deg=180.0)
    problem = _problem(c)
    wc = WorstCase.of(c, problem)
    assert wc is not None and wc.family == "length"
    R1, r1 = _grid(7)
    got = worst_ratios(c, problem, np.repeat(R1[:, None], 3, 1), np.repeat(r1[:, None], 3, 1))
    longest, _ = _sampled(R1, r1, np.array([0.0, 0.0, 1.0]), 1001)
    np.testing.assert_allclose(got, longest / c.length, rtol=1e-6)
    assert np.all(got >= longest / c.length - 1e-12)  # sampled poses are attained
    # Tests of two families (Tether's): no single numpy pass.
    assert WorstCase.of(Tether(length=1.9, cone_deg=55.0), problem) is None


@pytest.mark.slow
def test_joint_angle_above_90_is_the_signed_cosine_on_a_long_path(
    spied: dict[str, list[Any]],
) -> None:
    """max_deg = 120 against a sideways axis, through the region's filter: the region is
    the sampled signed angle's verdict, and it holds designs whose worst angle lies
    between 60 and 120 degrees (which ``|cos| >= cos 60`` would refuse)."""
    axis = np.array([1.0, 0.5, 0.2]) / math.sqrt(1.29)
    problem = _problem(JointAngle("base", axis.tolist(), 120.0))
    region = correct_region(problem)[None]
    # The filter proved most pieces with the signed threshold (|cos| >= 0.5 would hold
    # on almost none of them: every piece would join the working set).
    assert spied["working"], "the region's filter did not run"
    assert max(max(w.values()) for w in spied["working"]) < len(PATH) // 2, spied["working"]
    R1, r1 = _grid(25)
    _, widest = _sampled(R1, r1, axis)
    judged = np.abs(widest - 120.0) > 0.05
    truth = widest <= 120.0
    inside = shapely.contains_xy(region, R1, r1)
    wrong = np.flatnonzero(judged & (inside != truth))
    assert not wrong.size, [(R1[i], r1[i], widest[i]) for i in wrong[:5]]
    assert np.any(judged & truth) and np.any(judged & ~truth)
    assert np.any(inside & (widest > 60.0) & (widest < 119.0))  # |cos| would refuse these


# --- the package's kinds: their fast tests give their own verdicts ----------------------


class _Arrays:
    """The pieces as Pieces arrays, built here from the path's numbers (SciPy's rotations)."""

    def __init__(self, speeds: list[float] | None) -> None:
        self.count = len(PATH)
        self.rotation = np.array(
            [Rotation.from_euler("xyz", eu, degrees=True).as_matrix() for _, _, eu in PATH]
        )
        self.velocity = None
        self.omega = None
        if speeds is not None:
            d = np.array([np.subtract(e, s) for s, e, _ in PATH])
            self.velocity = np.asarray(speeds)[:, None] * d / np.linalg.norm(d, axis=1)[:, None]


def _shape_verdict(
    arrays: _Arrays, tests: Sequence[FastTest], leg: int, R1: Array, r1: Array
) -> Array:
    """Per design (N,): the largest relative violation of the tests over ``leg``'s sampled
    poses (<= 0: every test holds), each test evaluated from its own definition."""
    from gough_design.constraints.fast import LinearSpeed

    lam = np.linspace(0.0, 1.0, 201)
    u, v = np.asarray(BASE[leg]), np.asarray(PLATFORM[leg])
    worst = np.full(R1.shape, -np.inf)
    for k, (start, end, _) in enumerate(PATH):
        rot = arrays.rotation[k]
        w = rot @ v
        C = np.asarray(start) + lam[:, None] * (np.asarray(end) - np.asarray(start))
        AB = C[None] + r1[:, None, None] * w[None, None] - R1[:, None, None] * u[None, None]
        L = np.linalg.norm(AB, axis=2)
        for t in tests:
            if isinstance(t, LengthInRange):
                if t.hi is not None:
                    worst = np.maximum(worst, (L - t.hi).max(axis=1) / t.hi)
                if t.lo is not None:
                    worst = np.maximum(worst, (t.lo - L).max(axis=1) / t.lo)
            elif isinstance(t, CosineAtLevel):
                a = rot @ t.axis if t.platform else t.axis
                deg = np.degrees(np.arccos(np.clip((AB @ a) / L, -1.0, 1.0)))
                worst = np.maximum(worst, (deg - t.max_deg).max(axis=1) / 180)
            else:
                assert isinstance(t, LinearSpeed)
                V = t.velocity[k] if t.per_piece else t.velocity
                V = np.broadcast_to(V, (len(R1), 3))
                if t.omega is not None:
                    om = t.omega[k] if np.ndim(t.omega) == 2 else t.omega
                    V = V + r1[:, None] * np.cross(om, w)[None]
                speed = np.abs(np.einsum("nsi,ni->ns", AB, V)) / L
                worst = np.maximum(worst, (speed.max(axis=1) - t.bound) / t.bound)
    return worst


_ARRAYS = _Arrays([0.3 + 0.1 * math.sin(k) for k in range(len(PATH))])


@pytest.mark.slow
@pytest.mark.parametrize(
    "c",
    [
        pytest.param(LegLength(1.0, 1.7), id="leg_length"),
        pytest.param(JointAngle("base", [0.2, 0.1, 1.0], 50.0), id="joint_angle-base"),
        pytest.param(JointAngle("platform", [0.3, 1.0, 0.4], 120.0), id="joint_angle-platform"),
        pytest.param("velocity", id="leg_velocity"),
        pytest.param("along_path", id="leg_velocity-along_path"),
        pytest.param("twist", id="leg_velocity-twist"),
    ],
)
def test_the_kinds_fast_tests_give_their_own_verdicts(c: Any) -> None:
    """Each kind's fast tests, evaluated here from the shapes' definitions over sampled
    poses, decide what the kind's own exact verdict (``feasible``) decides."""
    from gough_design import LegVelocity

    segments = None
    if not isinstance(c, Constraint):
        speeds = _ARRAYS.velocity
        assert speeds is not None
        if c == "velocity":
            c = LegVelocity(0.2, [[0.3, 0.1, 0.0], [0.0, 0.2, 0.1]])
        elif c == "along_path":
            c = LegVelocity(0.3, [[0.05, 0.0, 0.1]], along_path=True)
            norms = np.linalg.norm(speeds, axis=1)
            segments = tuple(
                Segment(s, e, eu, speed=float(n)) for (s, e, eu), n in zip(PATH, norms, strict=True)
            )
        else:
            c = LegVelocity(0.25, twists=[[0.1, 0.0, 0.2, 0.0, 8.0, 20.0]])
    problem = _problem(c, segments=segments)
    arrays = _ARRAYS if segments is not None else _Arrays(None)
    R1, r1 = _grid(11)
    judged_any = [0, 0]
    for leg in range(3):
        tests = c.fast_tests(leg, arrays)  # type: ignore[arg-type]
        assert tests, c
        violation = _shape_verdict(arrays, tests, leg, R1, r1)
        judged = np.abs(violation) > 1e-3
        got = c.feasible(problem, leg, R1, r1)
        want = violation <= 0
        assert np.array_equal(got[judged], want[judged]), (c, leg)
        judged_any[0] += int(np.sum(judged & want))
        judged_any[1] += int(np.sum(judged & ~want))
    assert judged_any[0] > 0 and judged_any[1] > 0, judged_any  # both verdicts occur


# --- the fast paths read shapes, not kinds ----------------------------------------------

#: The modules of the fast paths: none asks a constraint which kind it is.
FAST_PATHS = (
    "relevance",
    "features",
    "pruned",
    "tightest",
    "choose.nodes",
    "choose.feature",
    "choose.search",
    "choose.objective",
    "choose.answer",
)


@pytest.mark.parametrize("name", FAST_PATHS)
def test_the_fast_paths_ask_no_constraint_its_kind(name: str) -> None:
    """No ``isinstance`` against a kind's class (every class of the registry), and no
    import of a kind's module, in the modules of the fast paths (parsed with ast)."""
    import ast
    import importlib.util
    from pathlib import Path

    from gough_design.constraints import KINDS

    kinds = {cls.__name__ for cls in KINDS.values()} | {"Constraint"}
    modules = {cls.__module__ for cls in KINDS.values()}
    spec = importlib.util.find_spec(f"gough_design.{name}")
    assert spec is not None and spec.origin is not None
    tree = ast.parse(Path(spec.origin).read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance":
            types = node.args[1]
            names = types.elts if isinstance(types, ast.Tuple) else [types]
            asked = {getattr(n, "id", getattr(n, "attr", None)) for n in names}
            assert not asked & kinds, f"{name}.py:{node.lineno} asks the kind: {asked & kinds}"
        if isinstance(node, ast.ImportFrom) and node.module:
            module = node.module.lstrip(".")
            full = f"gough_design.{module}" if node.level else module
            assert full not in modules, f"{name}.py:{node.lineno} imports the kind module {full}"
