"""The constraint kinds' registry and interface: one class per kind, found by name."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Self

import numpy as np
import pytest

from gough_design import (
    JointAngle,
    LegLength,
    LegVelocity,
    ProblemError,
    UnsupportedError,
    check,
    correct_region,
    parse_problem,
)
from gough_design.answers import design_record
from gough_design.certify import verify
from gough_design.constraints import KINDS, Constraint, RailStroke, kind
from gough_design.testing import problems as fx
from gough_design.values import positive_reals, require_nonnegative, require_positive


def test_every_kind_is_registered_under_its_file_name() -> None:
    assert {"leg_velocity", "leg_length", "joint_angle", "rail_stroke"} <= set(KINDS)
    for name, cls in KINDS.items():
        assert issubclass(cls, Constraint)
        assert cls.kind == name
        assert "kind" in cls.keys
    assert KINDS["leg_length"] is LegLength
    assert KINDS["rail_stroke"] is RailStroke


def test_two_classes_cannot_claim_one_kind(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(kind, "REGISTRY", dict(kind.REGISTRY))

    class Twin(LegLength):
        pass

    with pytest.raises(TypeError, match="two constraint kinds 'leg_length'"):
        kind.register(Twin)


@dataclasses.dataclass(frozen=True)
class _Reach(Constraint):
    """A kind with a file form only: every engine refuses it in one line."""

    kind = "test_reach"
    keys = frozenset({"kind", "max"})

    max: float = 1.0

    def __post_init__(self) -> None:
        require_positive(self.max, "max")

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        from gough_design import tables

        value = tables.number(tables.required(table, "max", where), f"{where}.max")
        return tables.build(lambda: cls(value), where)


def test_refines_paving_says_whether_the_class_overrides_it() -> None:
    """``pave`` calls ``refine_paving`` where ``refines_paving`` says so (not importing kind.py)."""

    class Refining(_Reach):
        def refine_paving(self, *args: Any) -> Any:  # type: ignore[override]
            return args[2], args[3]

    class Inherits(Refining):
        pass

    assert not _Reach.refines_paving and not LegLength.refines_paving
    assert Refining.refines_paving and Inherits.refines_paving
    assert _Reach().refines_paving is False


def _reach_problem(monkeypatch: pytest.MonkeyPatch, max_value: object = 0.5) -> Any:
    monkeypatch.setitem(KINDS, "test_reach", _Reach)
    data = {
        "robot": {"base_angles_deg": [0, 120, 240], "platform_angles_deg": [60, 180, 300]},
        "plane": {"R1": [0.5, 2.0], "r1": [0.1, 1.0]},
        "segment": [{"from": [0, 0, 1], "to": [0.1, 0, 1]}],
        "constraint": [{"kind": "test_reach", "max": max_value}],
    }
    return parse_problem(data)


def test_a_new_kind_is_one_class_the_loader_finds(monkeypatch: pytest.MonkeyPatch) -> None:
    problem = _reach_problem(monkeypatch)
    assert problem.constraints == (_Reach(0.5),)
    with pytest.raises(ProblemError, match=r"^constraint\[1\]\.max: must be > 0$"):
        _reach_problem(monkeypatch, 0.0)
    with pytest.raises(ProblemError, match=r"constraint\[1\]\.max: expected a number, got str"):
        _reach_problem(monkeypatch, "1")


def test_engines_refuse_a_kind_they_cannot_handle_in_one_line(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    problem = _reach_problem(monkeypatch)
    with pytest.raises(
        UnsupportedError, match=r"constraint\[1\]\.kind: 'test_reach' has no exact region"
    ):
        correct_region(problem)
    with pytest.raises(
        UnsupportedError, match=r"constraint\[1\]\.kind: 'test_reach' has no exact worst"
    ):
        check(problem, 1.0, 0.5)
    with pytest.raises(
        UnsupportedError, match=r"constraint\[1\]\.kind: 'test_reach' has no certified"
    ):
        verify(problem, 1.0, 0.5)
    # The presentation defaults: the kind's name, and a record's numbers as they are.
    assert _Reach().label() == "test reach"
    row = {"kind": "test_reach", "ok": True, "worst": 0.25}
    assert _Reach().row(row, "{:.2f}".format, lambda p: repr(p)) == ("worst 0.25", "", "None")


def _three_kinds() -> Any:
    base = fx.demo()
    return dataclasses.replace(
        base,
        constraints=(
            base.constraints[0],
            LegLength(min=0.9, max=1.8),
            LegLength(max=1.9),
            JointAngle("platform", [0.0, 0.2, 1.0], 70.0),
        ),
    )


def test_check_and_verify_share_keys_and_bounds() -> None:
    """Each check record's keys are the verify record's (numbers there, enclosures here)."""
    problem = _three_kinds()
    exact = check(problem, 1.8, 0.3)
    certified = verify(problem, 1.8, 0.3)
    assert exact["design"] == certified["design"] == {"R1": 1.8, "r1": 0.3}
    bounds = [
        {"max": 0.32},
        {"min": 0.9, "max": 1.8},
        {"min": None, "max": 1.9},
        {"joint": "platform", "max_deg": 70.0},
    ]
    for rec, cert, want in zip(exact["constraints"], certified["constraints"], bounds, strict=True):
        got: dict[str, Any] = dict(rec)
        assert {k: got[k] for k in want} == want
        assert {k: cert[k] for k in want} == want  # type: ignore[literal-required]
        # The same worst values under the same names: the exact one in the enclosure.
        for name in ("max_speed", "max_ratio", "min_length", "max_length", "max_angle_deg"):
            if name in got:
                enc: Any = cert[name]  # type: ignore[literal-required]
                assert enc["lower"] - 1e-9 <= got[name] <= enc["upper"] + 1e-9
        assert rec["ok"] == (cert["verdict"] == "feasible")


def test_per_leg_speed_bounds_are_a_list_in_both_answers() -> None:
    base = fx.demo()
    legs = base.robot.legs
    maxes = [0.32 + 0.01 * k for k in range(legs)]
    c = LegVelocity(maxes, base.constraints[0].velocities)
    problem = dataclasses.replace(base, constraints=(c,))
    assert check(problem, 1.8, 0.3)["constraints"][0]["max"] == maxes  # type: ignore[typeddict-item]
    assert verify(problem, 1.8, 0.3)["constraints"][0]["max"] == maxes


def test_design_record_keeps_per_leg_values_only_when_they_differ() -> None:
    assert design_record(np.full(6, 1.5), np.full(6, 0.25)) == {"R1": 1.5, "r1": 0.25}
    got = design_record([1.5, 1.5, 1.6], [0.25, 0.25, 0.25])
    assert got == {"R1": [1.5, 1.5, 1.6], "r1": [0.25, 0.25, 0.25]}


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (0.0, "max: speed bound must be > 0"),
        (-1.0, "max: speed bound must be > 0"),
        (float("nan"), "max: NaN or infinite number"),
        (float("inf"), "max: NaN or infinite number"),
        (1e101, "max: number too large (magnitude above 1e100)"),
        ("1", "max: expected a number, got str"),
        (True, "max: expected a number, got bool"),
    ],
)
def test_one_validation_source_names_the_key(value: object, message: str) -> None:
    with pytest.raises(ProblemError) as err:
        require_positive(value, "max", "speed bound must be > 0")
    assert str(err.value) == message
    with pytest.raises(ProblemError) as err:
        positive_reals([1.0, value], "max", "speed bound must be > 0")
    assert str(err.value) == message
    # The dataclasses use it: the same message from the constraint itself.
    with pytest.raises(ProblemError) as err:
        LegVelocity(value, [[0.0, 0.0, 1.0]])  # type: ignore[arg-type]
    assert str(err.value) == message


def test_nonnegative_allows_zero_and_refuses_below() -> None:
    assert require_nonnegative(0, "speed") == 0.0
    with pytest.raises(ProblemError, match="^speed: a speed cannot be negative$"):
        require_nonnegative(-1e-300, "speed", "a speed cannot be negative")


@dataclasses.dataclass(frozen=True)
class _HalfLength(LegLength):
    """The longest leg, enclosed to half of an explicit eps (``Rows.quantity``'s share)."""

    kind = "test_half_length"

    def certified_rows(self, rows: kind.Rows) -> None:
        q = rows.quantity("max_length", "max", share=0.5)
        rows.each_pose(q, "length", 1.0, (np.inf, np.inf))


def test_a_quantity_share_narrows_its_enclosure() -> None:
    """An orientation range: the longest leg is a real branch and bound, not a corner."""
    from gough_design import Segment

    base = fx.demo()
    turn = [[-20.0, 20.0], [-20.0, 20.0], [-30.0, 30.0]]
    segments = tuple(Segment(s.start, s.end, euler_range_deg=turn) for s in base.segments)
    eps = 0.05

    def longest(c: Constraint) -> Any:
        problem = dataclasses.replace(base, segments=segments, constraints=(c,))
        return verify(problem, 1.8, 0.3, eps=eps)["constraints"][0]["max_length"]

    whole, half = longest(LegLength(max=2.5)), longest(_HalfLength(max=2.5))
    assert eps / 2 < whole["width"] <= eps  # so the share is what narrows the other
    assert half["width"] <= eps / 2
    assert half["lower"] <= whole["upper"] and whole["lower"] <= half["upper"]


@dataclasses.dataclass(frozen=True)
class _LeftOf(Constraint):
    """``R1 <= at``, decided by refining the paving only (no rows for pave)."""

    kind = "test_left_of"
    keys = frozenset({"kind", "at"})

    at: float = 1.0

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        raise NotImplementedError

    def certified_rows(self, rows: kind.Rows) -> None:
        pass

    def refine_paving(
        self,
        problem: Any,
        key: int | None,
        boxes: Any,
        classes: Any,
        eps: float,
        report: Any,
        stats: dict[str, Any],
    ) -> tuple[Any, Any]:
        from gough_design.certify.pave import BOUNDARY, INNER, OUTER

        right = boxes[:, 0] > self.at
        straddle = (boxes[:, 0] <= self.at) & (boxes[:, 2] > self.at)
        out = classes.copy()
        out[right] = OUTER
        out[straddle & (classes == INNER)] = BOUNDARY
        report(1.0, "refined")
        return boxes, out


def test_a_kind_can_refine_the_paving_after_the_main_pass() -> None:
    from gough_design.certify import pave
    from gough_design.certify.pave import INNER, OUTER

    base = fx.demo()
    plain = pave(base, 0.1).planes[None]
    shares: list[float] = []
    problem = dataclasses.replace(base, constraints=(*base.constraints, _LeftOf(1.5)))
    refined = pave(problem, 0.1, progress=lambda share, text: shares.append(share)).planes[None]
    np.testing.assert_array_equal(refined.boxes, plain.boxes)  # the same boxes, reclassified
    assert np.all(refined.classes[plain.classes == OUTER] == OUTER)  # outer stays outer
    inner = refined.classes == INNER
    assert inner.any() and np.all(refined.boxes[inner, 2] <= 1.5)
    assert np.all(refined.classes[refined.boxes[:, 0] > 1.5] == OUTER)
    assert np.all(np.diff(shares) >= 0) and shares[-1] == 1.0
