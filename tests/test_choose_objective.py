"""choose's objectives (:mod:`gough_design.choose.objective`): parsed once, each picks a node."""

from __future__ import annotations

import numpy as np
import pytest

from gough_design import demo_problem
from gough_design.choose import (
    FEATURES,
    Feature,
    ParetoFront,
    Sense,
    SingleFeature,
    WeightedSum,
    choose,
    feature_named,
    nodes_table,
    parse_objective,
)
from gough_design.choose_settings import ChooseSettings
from gough_design.errors import ArgumentError
from gough_design.testing import problems as fixtures


def test_objectives() -> None:
    assert parse_objective("margin").senses[0].value == "max"
    assert parse_objective("min:margin").senses[0].value == "min"
    c = choose(demo_problem(), nodes=200, objective="pareto:stroke,conditioning")
    assert c.front is not None and c.best in c.front.tolist()
    c = choose(demo_problem(), nodes=200, objective="stroke=1,margin=1")
    assert c.objective.kind == "weighted"
    with pytest.raises(Exception, match="accuracy"):
        choose(demo_problem(), nodes=50, objective="accuracy")


def test_three_legs_conditioning_is_infinite_and_refused_as_objective() -> None:
    p = fixtures.leg_length()  # three legs: the platform is not fully constrained
    with pytest.raises(Exception, match="infinite at every node"):
        choose(p, nodes=50, objective="conditioning")  # asked for: refused
    c = choose(p, nodes=50, objective="stroke", settings=ChooseSettings(margin_floor=0))
    assert np.isinf(c.columns["conditioning"]).all()
    regular = ~c.singular
    assert c.best == np.flatnonzero(regular)[np.argmin(c.columns["stroke"][regular])]


def test_each_form_parses_once_into_its_class() -> None:
    single = parse_objective("  max:stroke ")
    assert isinstance(single, SingleFeature) and single.kind == "single"
    assert (single.features, single.senses, single.weights) == (("stroke",), (Sense.MAX,), (1.0,))
    weighted = parse_objective("stroke=1,max:conditioning=0.5,margin=2")
    assert isinstance(weighted, WeightedSum) and weighted.kind == "weighted"
    assert weighted.features == ("stroke", "conditioning", "margin")
    assert weighted.senses == (Sense.MIN, Sense.MAX, Sense.MAX)  # margin: larger is better
    assert weighted.weights == (1.0, 0.5, 2.0)
    front = parse_objective("pareto:margin,min:stroke")
    assert isinstance(front, ParetoFront) and front.kind == "pareto"
    assert front.senses == (Sense.MAX, Sense.MIN)
    assert single.describe() == "maximise stroke"
    assert front.describe() == "Pareto front of margin and stroke, node nearest the ideal"
    assert weighted.describe() == (
        "minimise the weighted sum 1*stroke + 0.5*conditioning + 2*margin "
        "(features scaled to [0, 1])"
    )


@pytest.mark.parametrize(
    "text, words",
    [
        ("pareto:stroke", "pareto: takes two features"),
        ("pareto:stroke,", "pareto: takes two features"),
        ("stroke=x", "weight of 'stroke' is not a number"),
        ("stroke=-1", "weight of 'stroke' must be >= 0"),
        ("stroke=nan", "weight of 'stroke' must be >= 0"),
    ],
)
def test_a_bad_objective_names_the_field_not_an_option(text: str, words: str) -> None:
    with pytest.raises(ArgumentError, match=words) as raised:
        parse_objective(text)
    assert raised.value.field == "objective" and "--" not in str(raised.value)


def _scaled_here(v: np.ndarray, larger_is_better: bool) -> np.ndarray:
    """Min-max scaling over the finite values, 0 the best, written out."""
    v = -v if larger_is_better else v
    finite = v[np.isfinite(v)]
    lo, hi = finite.min(), finite.max()
    return np.where(np.isfinite(v), (v - lo) / (hi - lo), np.inf)


def test_each_objective_picks_what_a_direct_computation_picks() -> None:
    """On random columns (ties and infinities included), against a brute-force choice."""
    rng = np.random.default_rng(7)
    for _ in range(30):
        n = int(rng.integers(5, 60))
        a = np.round(rng.uniform(0, 4, n), 1)  # rounded: ties
        b = rng.uniform(1, 10, n)
        b[rng.integers(0, n)] = np.inf
        eligible = rng.uniform(size=n) < 0.7
        eligible[int(np.argmin(b))] = True
        columns = {"a": a, "b": b}
        best, front = SingleFeature(("a",), (1.0,), (Sense.MAX,)).pick(columns, eligible)
        idx = np.flatnonzero(eligible)
        assert front is None and best == idx[np.argmax(a[idx])]  # first of the ties
        best, _ = SingleFeature(("b",), (1.0,), (Sense.MIN,)).pick(columns, eligible)
        assert best == idx[np.argmin(b[idx])]
        best, _ = WeightedSum(("a", "b"), (2.0, 1.0), (Sense.MAX, Sense.MIN)).pick(
            columns, eligible
        )
        score = 2.0 * _scaled_here(a, True) + _scaled_here(b, False)
        score[~eligible] = np.inf
        assert best == int(np.argmin(score))
        # Pareto: no eligible node better in both scaled features (O(n^2), written here)
        best, front = ParetoFront(("a", "b"), (), (Sense.MAX, Sense.MIN)).pick(columns, eligible)
        sa, sb = _scaled_here(a, True), _scaled_here(b, False)
        # a node whose feature is infinite (a singular robot's) is on no front
        want = [
            i
            for i in idx
            if np.isfinite(sa[i]) and np.isfinite(sb[i])
            if not any(
                (sa[j] <= sa[i] and sb[j] <= sb[i]) and (sa[j] < sa[i] or sb[j] < sb[i])
                for j in idx
            )
        ]
        # among equal nodes the front keeps one (the smallest b, then index)
        assert front is not None and set(front.tolist()) <= set(want)
        assert {(sa[i], sb[i]) for i in front} == {(sa[i], sb[i]) for i in want}
        assert best in front.tolist()
        assert np.hypot(sa[best], sb[best]) == min(np.hypot(sa[i], sb[i]) for i in want)


def test_every_column_of_choose_is_a_registered_feature() -> None:
    """One registry: choose's columns, nodes.csv and the report's words all come from it."""
    c = choose(demo_problem(), nodes=80)
    head, _ = nodes_table(c)
    for name in c.columns:
        feature = feature_named(name)
        assert feature is not None and feature.name == name and feature.unit, name
        assert name in head
    assert feature_named("margin").sense is Sense.MAX  # type: ignore[union-attr]
    assert all(f.sense is Sense.MIN for name, f in FEATURES.items() if name != "margin")
    assert feature_named("nope") is None


def test_a_new_feature_is_one_registry_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    """A feature added to FEATURES alone: a column of choose, an objective, a map's words."""
    from gough_design.report import _label, _title

    def aspect(nodes: object) -> np.ndarray:
        return np.asarray(nodes.r1[:, 0] / nodes.R1[:, 0])  # type: ignore[attr-defined]

    monkeypatch.setitem(
        FEATURES,
        "aspect",
        Feature("aspect", Sense.MAX, "", "aspect: r1 / R1", "aspect r1 / R1", aspect),
    )
    c = choose(demo_problem(), nodes=80, objective="aspect")
    want = c.r1[:, 0] / c.R1[:, 0]  # written here
    np.testing.assert_array_equal(c.columns["aspect"], want)
    assert c.best == np.flatnonzero(c.eligible)[np.argmax(want[c.eligible])]
    assert c.objective.senses == (Sense.MAX,)  # its registered sense
    assert _title("aspect") == "aspect: r1 / R1" and _label("aspect") == "aspect r1 / R1"
