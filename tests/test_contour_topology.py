"""The certified contour engine on zero sets with a node and a cusp.

A test-only kind, ``closed_curve``, is one pose-independent function of the
design, ``h(R1, r1)``, whose zero set is known in closed form:

* the lemniscate of Bernoulli ``(R1^2 + r1^2)^2 - 2 a^2 (R1^2 - r1^2)``: a
  node (self-crossing) at the origin; ``h <= 0`` is two lobes touching there,
  ``h >= 0`` the rectangle with the two lobes as holes;
* the semicubical parabola ``r1^2 - R1^3``: a cusp at the origin; ``h <= 0``
  is the region between its branches.

The kind gives the engine its enclosures through a family function
registered for the test only (the engine's own interval and gradient
arithmetic evaluates it) and its exact slack (``slack``).  The polygons the
engine draws are compared with a dense grid of the closed form, away from a
band of a few tolerances around the true curve (computed from its
parametrisation, not from the engine), and their parts and holes are counted;
every boundary vertex inside the rectangle must lie within the tolerance of
the true curve.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar, Self

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from gough_design import demo_problem
from gough_design.certify import contour, models
from gough_design.certify.intervals import sqr
from gough_design.constraints.kind import Constraint, Rows
from gough_design.load import parse_problem

A = 1.0  # the lemniscate's half-width is A * sqrt(2)
TOL = 1e-4


def _lemniscate(R1: Any, r1: Any, sign: float) -> Any:
    a2 = sqr(R1)
    b2 = sqr(r1)
    return sign * (sqr(a2 + b2) - 2.0 * A * A * (a2 - b2))


def _cusp(R1: Any, r1: Any, sign: float) -> Any:
    return sign * (sqr(r1) - sqr(R1) * R1)


CURVES = {"lemniscate": _lemniscate, "cusp": _cusp}


def exact(curve: str, R1: np.ndarray, r1: np.ndarray, sign: float) -> np.ndarray:
    """The closed form in plain floats (the test's truth and the kind's slack)."""
    if curve == "lemniscate":
        return sign * ((R1**2 + r1**2) ** 2 - 2.0 * A * A * (R1**2 - r1**2))
    return sign * (r1**2 - R1**3)


@dataclasses.dataclass(frozen=True)
class ClosedCurve(Constraint):
    """Test only: ``h(R1, r1) <= 0`` (``sign = -1``: ``h >= 0``), whatever the pose."""

    kind: ClassVar[str] = "closed_curve"
    keys: ClassVar[frozenset[str]] = frozenset({"kind"})

    curve: str = "lemniscate"
    sign: float = 1.0

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, legs: int) -> Self:
        raise NotImplementedError  # never read from a file

    def exact_limit(self, drawing: bool = True) -> tuple[str, str] | None:
        return ("kind", "a closed-form test curve")

    def slack(self, problem: Any, leg: int, R1: Any, r1: Any) -> Any:
        return exact(self.curve, np.asarray(R1, float), np.asarray(r1, float), self.sign)

    def bound(self, leg: int) -> float:
        return 0.0

    def certified_rows(self, rows: Rows) -> None:
        q = rows.quantity("h", "max")
        rows.each_pose(q, f"test_{self.curve}_{'pos' if self.sign > 0 else 'neg'}", 1.0, (0, 0))


@pytest.fixture
def engine(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test kind's families in the certified engine, and the kind in the contour's list."""
    families = dict(models._FAMILIES)
    for name, fn in CURVES.items():
        for tag, sign in (("pos", 1.0), ("neg", -1.0)):
            families[f"test_{name}_{tag}"] = (  # type: ignore[index]
                lambda c, fn=fn, sign=sign: fn(c.R1, c.r1, sign)
            )
    monkeypatch.setattr(models, "_FAMILIES", families)
    monkeypatch.setattr(models, "_FAMILY_NAMES", tuple(families))
    monkeypatch.setattr(ClosedCurve, "contour", True)  # the kind's capability flag


def _problem(curve: str, sign: float, plane: tuple[list[float], list[float]]) -> Any:
    d = {
        "robot": {"base_angles_deg": [0.0], "platform_angles_deg": [0.0]},
        "plane": {"R1": plane[0], "r1": plane[1]},
        "segment": [{"from": [0.0, 0.0, 1.0], "to": [0.0, 0.0, 1.1]}],
        "constraint": [{"kind": "leg_length", "max": 10.0}],
    }
    p = parse_problem(d)
    return dataclasses.replace(p, constraints=(ClosedCurve(curve, sign),))


def _true_curve(curve: str) -> np.ndarray:
    """Dense points of the zero set, from its parametrisation (spacing below TOL / 4)."""
    t = np.linspace(-np.pi, np.pi, 400_001)
    if curve == "lemniscate":
        s = 1.0 + np.sin(t) ** 2
        root2a = np.sqrt(2.0) * A
        return np.column_stack([root2a * np.cos(t) / s, root2a * np.sin(t) * np.cos(t) / s])
    u = np.linspace(-1.6, 1.6, 400_001)  # R1 = u^2, r1 = u^3 (R1 up to 2.56)
    return np.column_stack([u**2, u**3])


def _parts_and_holes(region: Any) -> tuple[int, int]:
    parts = [p for p in shapely.get_parts(region) if p.geom_type == "Polygon" and p.area > 0]
    return len(parts), sum(len(p.interiors) for p in parts)


def _true_region(curve: str, sign: float, rect: Any) -> Any:
    """The region as a polygon of the dense parametrisation (independent of the engine)."""
    if curve == "lemniscate":
        t = np.linspace(-np.pi / 2, np.pi / 2, 20_001)
        s = 1.0 + np.sin(t) ** 2
        x = np.sqrt(2.0) * A * np.cos(t) / s
        y = np.sqrt(2.0) * A * np.sin(t) * np.cos(t) / s
        inside = shapely.MultiPolygon(
            [shapely.Polygon(np.column_stack([x, y])), shapely.Polygon(np.column_stack([-x, y]))]
        )
    else:
        u = np.linspace(-1.6, 1.6, 40_001)
        inside = shapely.Polygon(np.column_stack([u**2, u**3]))  # closed at R1 = 2.56
    return rect.intersection(inside) if sign > 0 else rect.difference(inside)


# name: curve, sign, plane, (parts, holes) of the region opened and closed by 3 TOL
CASES = {
    # Two lobes touching at the node: apart once opened, one once closed.
    "lemniscate lobes": ("lemniscate", 1.0, ([-1.7, 1.7], [-0.6, 0.6]), (2, 0), (1, 0)),
    # The rectangle less the lobes: one hole once opened (the lobes meet), two once closed.
    "around the lemniscate": ("lemniscate", -1.0, ([-1.7, 1.7], [-0.6, 0.6]), (1, 1), (1, 2)),
    "cusp": ("cusp", 1.0, ([-0.5, 2.0], [-1.5, 1.5]), (1, 0), (1, 0)),
    "outside the cusp": ("cusp", -1.0, ([-0.5, 2.0], [-1.5, 1.5]), (1, 0), (1, 0)),
}


@pytest.mark.usefixtures("engine")
@pytest.mark.parametrize("name", sorted(CASES))
def test_node_and_cusp(name: str) -> None:
    curve, sign, plane, opened, closed = CASES[name]
    problem = _problem(curve, sign, plane)
    region = contour.contour_region(problem, None, TOL)
    assert region.is_valid
    rect = shapely.box(plane[0][0], plane[1][0], plane[0][1], plane[1][1])
    assert rect.buffer(1e-12).covers(region)

    # Topology: at a node or a cusp the answer may join or part what touches at one
    # point (within the tolerance); opened and closed by a few tolerances it must be
    # the true region's, opened and closed the same way.
    truth = _true_region(curve, sign, rect)
    k = 3 * TOL
    for grown, want in ((-k, opened), (k, closed)):
        got = _parts_and_holes(region.buffer(grown).intersection(rect))
        true = _parts_and_holes(truth.buffer(grown).intersection(rect))
        assert true == want, (name, grown, true)  # the expectation itself, from the curve
        assert got == want, (name, grown, got)
    # Within a band of the tolerance around the curve: the area of the difference.
    assert region.symmetric_difference(truth).area <= 2 * TOL * truth.boundary.length

    # A dense grid of the closed form, away from the curve.
    tree = cKDTree(_true_curve(curve))
    gx = np.linspace(plane[0][0], plane[0][1], 301)
    gy = np.linspace(plane[1][0], plane[1][1], 301)
    X, Y = (a.ravel() for a in np.meshgrid(gx, gy))
    # (distance_upper_bound: a nearest-neighbour search far from a curve is slow)
    far = tree.query(np.column_stack([X, Y]), distance_upper_bound=3 * TOL)[0] > 3 * TOL
    inside = exact(curve, X, Y, sign) <= 0
    got = shapely.intersects_xy(region, X, Y)  # the rectangle's sides included
    wrong = far & (got != inside)
    assert not wrong.any(), (name, int(wrong.sum()), X[wrong][:3], Y[wrong][:3])

    # Every boundary vertex off the rectangle's sides lies within TOL of the curve.
    xy = shapely.get_coordinates(region.boundary)
    off = (
        (np.abs(xy[:, 0] - plane[0][0]) > 1e-12)
        & (np.abs(xy[:, 0] - plane[0][1]) > 1e-12)
        & (np.abs(xy[:, 1] - plane[1][0]) > 1e-12)
        & (np.abs(xy[:, 1] - plane[1][1]) > 1e-12)
    )
    dist = tree.query(xy[off], distance_upper_bound=2 * TOL)[0]
    assert dist.max() <= TOL, (name, float(dist.max()))


def test_the_test_kind_stays_out_of_the_engine() -> None:
    """Without the fixture the engine refuses the kind (nothing leaked from the tests)."""
    problem = _problem("cusp", 1.0, ([-0.5, 2.0], [-1.5, 1.5]))
    assert contour.supports(problem, 0) is not None
    assert not ClosedCurve.contour  # the capability flag (contour.KINDS before it)
    assert type(demo_problem().constraints[0]).contour
