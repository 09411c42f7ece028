"""The Region that correct_region returns: a mapping plane -> geometry, and its facts.

The facts are checked against independent truths: the default tolerance is
1e-6 of the rectangle's diagonal (the diagonal computed here from the
rectangle's sides); the method follows the kinds (conic kinds: leg_velocity
without rotation, leg_length; certified contours: leg_stroke); the rectangle's
cuts against the brute-force reference evaluator, sampled just inside and just
outside each edge.  The engine's argument errors name the parameter; the
command line's messages name the option, as before.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from gough_design import ProblemError, Region, correct_region, demo_problem
from gough_design.choose import parse_objective
from gough_design.cli import main
from gough_design.constraints import KINDS
from gough_design.demo import DEMO_TOML
from gough_design.errors import ArgumentError
from gough_design.io.geojson import region_feature_collection
from gough_design.problem import DesignPlane, Problem
from gough_design.testing import reference
from gough_design.tightest import tightest


def test_region_reads_like_the_dict_it_was() -> None:
    p = demo_problem()
    region = correct_region(p)
    assert isinstance(region, Region)
    geometry = region[None]
    assert list(region) == [None] and list(region.keys()) == [None] and len(region) == 1
    assert list(region.items()) == [(None, geometry)] and list(region.values()) == [geometry]
    assert region == {None: geometry} and {None: geometry} == region
    assert region != {None: geometry.buffer(0.01)} and region != {1: geometry}
    assert None in region and 1 not in region and region.get(1) is None
    with pytest.raises(KeyError):
        region[1]
    with pytest.raises(TypeError):
        region[None] = geometry  # type: ignore[index]
    again = pickle.loads(pickle.dumps(region))  # dask sends chunks' regions back
    assert again == region and again.tolerance == region.tolerance and again.method == "conics"


def test_tolerance_default_and_asked() -> None:
    p = demo_problem()
    (a, b), (c, d) = p.plane.R1, p.plane.r1
    diagonal = math.hypot(b - a, d - c)  # 2 sqrt(2) for the demo's [0, 2] x [0, 2]
    region = correct_region(p)
    assert region.tolerance == pytest.approx(1e-6 * diagonal, rel=1e-12)
    assert region.working_tolerance == region.tolerance
    # A coarse tolerance is kept as asked, drawn at 1e-3 of the short side (2 here).
    coarse = correct_region(p, 0.01)
    assert coarse.tolerance == 0.01
    assert coarse.working_tolerance == pytest.approx(1e-3 * min(b - a, d - c), rel=1e-12)
    # The GeoJSON records the tolerance asked, as before.
    fc = region_feature_collection(coarse, p)
    assert {f["properties"]["tolerance"] for f in fc["features"]} == {0.01}


@pytest.mark.slow
def test_method_per_kind() -> None:
    p = demo_problem()  # leg_velocity of a translating platform: conics
    stroke = KINDS["leg_stroke"](max=0.5)  # no conic boundary: certified contours
    cases = {
        "conics": p,
        "certified contour": dataclasses.replace(p, constraints=(stroke,)),
        "conics + certified contour": dataclasses.replace(p, constraints=(*p.constraints, stroke)),
    }
    for method, problem in cases.items():
        region = correct_region(problem)
        assert region.method == method
        fc = region_feature_collection(region, problem)
        assert [f["properties"]["method"] for f in fc["features"]] == [method]


def _reference_cuts(problem: Problem, n: int = 15, offset: float = 1e-3) -> dict[str, int]:
    """Per edge, how many of n points along it are correct just inside and just outside."""
    x0, y0, x1, y1 = problem.plane.bounds
    e = offset * math.hypot(x1 - x0, y1 - y0)
    t = np.linspace(0.02, 0.98, n)
    along_x, along_y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
    const = np.ones(n)
    sides = {
        f"R1 = {x0:g}": ((x0 + e) * const, (x0 - e) * const, along_y, along_y),
        f"R1 = {x1:g}": ((x1 - e) * const, (x1 + e) * const, along_y, along_y),
        f"r1 = {y0:g}": (along_x, along_x, (y0 + e) * const, (y0 - e) * const),
        f"r1 = {y1:g}": (along_x, along_x, (y1 - e) * const, (y1 + e) * const),
    }
    # Every probe in one call of the (slow, thorough) reference.
    X = np.concatenate([np.r_[ix, ox] for ix, ox, _, _ in sides.values()])
    Y = np.concatenate([np.r_[iy, oy] for _, _, iy, oy in sides.values()])
    ok = reference.feasible(problem, None, X, Y).reshape(len(sides), 2, n)
    return {name: int((ok[k, 0] & ok[k, 1]).sum()) for k, name in enumerate(sides)}


@pytest.mark.parametrize(
    ("R1", "r1"),
    [((0.0, 2.0), (0.0, 2.0)), ((0.5, 1.5), (0.0, 1.0)), ((0.2, 1.0), (1.0, 1.8)),
     ((1.0, 2.0), (0.5, 1.5)), ((0.0, 1.0), (0.0, 1.0))],
)  # fmt: skip
def test_cuts_against_the_reference(R1: tuple[float, float], r1: tuple[float, float]) -> None:
    p = dataclasses.replace(demo_problem(), plane=DesignPlane(R1, r1))
    truth = _reference_cuts(p)
    # Clear cases only: an edge is cut along many points or none.
    assert all(count == 0 or count >= 3 for count in truth.values()), truth
    cut = tuple(name for name, count in truth.items() if count)
    region = correct_region(p)
    assert region.cuts == ({None: cut} if cut else {})
    assert region.cuts is not region.cuts and region.cuts == region.cuts  # a copy each time


def test_cuts_per_leg() -> None:
    p = demo_problem()
    per_leg = dataclasses.replace(p, robot=dataclasses.replace(p.robot, planes="per_leg"))
    region = correct_region(per_leg)
    assert list(region) == list(range(1, 7))
    whole = ("R1 = 0", "R1 = 2", "r1 = 0", "r1 = 2")
    for leg in region:
        # Each leg's plane on its own, against the reference.
        t = np.linspace(0.05, 0.95, 9)
        c, s = np.ones_like(t), 2 * t
        # Per edge: points just inside, then just outside.
        X = np.concatenate([0.002 * c, -0.002 * c, 1.998 * c, 2.002 * c, s, s, s, s])
        Y = np.concatenate([s, s, s, s, 0.002 * c, -0.002 * c, 1.998 * c, 2.002 * c])
        ok = reference.feasible(per_leg, leg, X, Y).reshape(4, 2, len(t))
        seen = tuple(name for k, name in enumerate(whole) if (ok[k, 0] & ok[k, 1]).any())
        assert region.cuts.get(leg, ()) == seen


def test_argument_errors_name_the_parameter() -> None:
    p = demo_problem()
    with pytest.raises(ArgumentError) as caught:
        tightest(p, 1, "min")
    assert caught.value.field == "bound" and "--" not in str(caught.value)
    assert str(caught.value).startswith("constraint[1]: bound='min': ")
    with pytest.raises(ArgumentError) as caught:
        tightest(p, 9)
    assert caught.value.field == "constraint" and "--" not in str(caught.value)
    assert str(caught.value) == "constraint: no constraint 9; the problem has 1"
    with pytest.raises(ProblemError) as other:  # still a ProblemError (a ValueError)
        parse_objective("pareto:a")
    assert isinstance(other.value, ValueError) and isinstance(other.value, ArgumentError)
    assert str(other.value) == "objective: pareto: takes two features, 'pareto:A,B'"


@pytest.mark.slow
def test_cli_messages_name_the_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    capsys.readouterr()
    assert main(["tightest", str(path), "--constraint", "1", "--bound", "min"]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"gough-design: error: {path}: constraint[1]: --bound min: a leg_velocity constraint "
        "has a maximum only\n"
    )
    assert main(["choose", str(path), "-o", str(tmp_path / "c"), "--objective", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"gough-design: error: {path}: --objective: unknown feature 'nope'; ")
    assert main(["choose", str(path), "-o", str(tmp_path / "c"), "--objective", "a=x"]) == 2
    err = capsys.readouterr().err
    assert err == "gough-design: error: --objective: weight of 'a' is not a number\n"
