"""The contract's GeoJSON: regions written and read back, pavings read back."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import pytest
import shapely
from shapely.geometry import shape

# tests/ is on sys.path (pytest puts it there: it has no __init__.py); the small
# problems and the bad-input table live in test_load.
from test_load import ROBOT, problem_text

from gough_design import ProblemError, parse_problem
from gough_design.io.atomic import json_text, write_json
from gough_design.io.geojson import (
    read_paving,
    read_regions,
    region_feature_collection,
    region_geometry,
)
from gough_design.problem import Problem
from gough_design.region import DEFAULT_RELATIVE_TOLERANCE, correct_region


def small_problem(planes: str = "shared") -> Problem:
    return parse_problem(tomllib.loads(problem_text(robot=ROBOT + f'planes = "{planes}"\n')))


def signed_area(ring: list[list[float]]) -> float:
    """Shoelace formula, written here: > 0 for a counter-clockwise ring."""
    return 0.5 * sum(
        x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring[:-1], ring[1:], strict=True)
    )


def polygons_of(geometry: dict[str, Any]) -> list[list[list[list[float]]]]:
    if geometry["type"] == "Polygon":
        return [geometry["coordinates"]]
    assert geometry["type"] == "MultiPolygon"
    return geometry["coordinates"]


def assert_rfc7946_polygons(geometry: dict[str, Any]) -> None:
    """Closed rings of >= 4 positions [x, y]; exterior CCW, holes CW."""
    for rings in polygons_of(geometry):
        assert rings, "a polygon needs an exterior ring"
        for j, ring in enumerate(rings):
            assert len(ring) >= 4
            assert ring[0] == ring[-1]
            assert all(len(p) == 2 and all(type(c) is float for c in p) for p in ring)
            area = signed_area(ring)
            assert area > 0 if j == 0 else area < 0


# A square with a square hole, given the wrong way round (exterior clockwise,
# hole counter-clockwise) so that orientation must be fixed on output.
CW_SQUARE = [(0, 0), (0, 2), (2, 2), (2, 0), (0, 0)]
CCW_HOLE = [(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5), (0.5, 0.5)]
HOLED = shapely.Polygon(CW_SQUARE, [CCW_HOLE])


def test_polygon_with_hole_is_oriented_and_closed() -> None:
    geometry = region_geometry(HOLED)
    assert geometry["type"] == "Polygon"
    assert len(geometry["coordinates"]) == 2
    assert_rfc7946_polygons(geometry)
    assert signed_area(geometry["coordinates"][0]) == pytest.approx(4.0)
    assert signed_area(geometry["coordinates"][1]) == pytest.approx(-1.0)


def test_multipolygon_keeps_parts_and_holes() -> None:
    region = shapely.MultiPolygon([HOLED, shapely.box(3, 0, 4, 1)])
    geometry = region_geometry(region)
    assert geometry["type"] == "MultiPolygon"
    assert [len(rings) for rings in geometry["coordinates"]] == [2, 1]
    assert_rfc7946_polygons(geometry)
    assert shape(geometry).equals(region)


@pytest.mark.parametrize(
    "empty",
    [shapely.MultiPolygon(), shapely.Polygon(), shapely.GeometryCollection()],
    ids=["multipolygon", "polygon", "collection"],
)
def test_empty_region_is_empty_multipolygon(empty: Any) -> None:
    assert region_geometry(empty) == {"type": "MultiPolygon", "coordinates": []}


def test_collection_keeps_only_polygons() -> None:
    mixed = shapely.GeometryCollection(
        [
            shapely.box(0, 0, 1, 1),
            shapely.LineString([(0, 0), (2, 2)]),
            shapely.MultiPolygon([shapely.box(2, 2, 3, 3)]),
        ]
    )
    geometry = region_geometry(mixed)
    assert geometry["type"] == "MultiPolygon"
    assert len(geometry["coordinates"]) == 2
    assert_rfc7946_polygons(geometry)


def test_feature_collection_structure_and_properties() -> None:
    problem = small_problem()
    fc = region_feature_collection({None: HOLED}, problem)
    assert fc["type"] == "FeatureCollection"
    assert len(fc["features"]) == 1
    feature = fc["features"][0]
    assert feature["type"] == "Feature"
    assert set(feature) == {"type", "geometry", "properties"}
    props = feature["properties"]
    assert props["leg"] is None
    assert props["area"] == pytest.approx(3.0, rel=1e-15)
    assert props["parts"] == 1 and props["holes"] == 1
    assert props["R1"] == [0.0, 2.0] and props["r1"] == [0.0, 2.0]
    # 1e-6 of the rectangle's diagonal, 2 * sqrt(2)
    assert props["tolerance"] == pytest.approx(DEFAULT_RELATIVE_TOLERANCE * 8**0.5, rel=1e-12)
    assert props["title"] == problem.title
    # strict JSON: no NaN, no tuples, nothing json cannot encode
    assert json.loads(json_text(fc)) == fc


def test_feature_collection_of_computed_per_leg_regions() -> None:
    problem = small_problem("per_leg")
    regions = correct_region(problem, tolerance=1e-3)
    fc = region_feature_collection(regions, problem, tolerance=1e-3)
    assert [f["properties"]["leg"] for f in fc["features"]] == [1, 2, 3]
    for feature, region in zip(fc["features"], regions.values(), strict=True):
        assert feature["properties"]["tolerance"] == 1e-3
        assert feature["properties"]["area"] == pytest.approx(region.area, rel=1e-12)
        assert_rfc7946_polygons(feature["geometry"])
        assert shape(feature["geometry"]).area == pytest.approx(region.area, rel=1e-9, abs=1e-12)


def test_empty_feature_has_area_zero() -> None:
    fc = region_feature_collection({2: shapely.MultiPolygon()}, small_problem("per_leg"))
    feature = fc["features"][0]
    assert feature["geometry"] == {"type": "MultiPolygon", "coordinates": []}
    assert feature["properties"]["leg"] == 2
    assert feature["properties"]["area"] == 0.0
    assert feature["properties"]["parts"] == 0


# --- reading back ----------------------------------------------------------------------


def _area_apart(a: Any, b: Any) -> float:
    """The area of the symmetric difference: 0 for the same region."""
    return float(a.symmetric_difference(b).area)


@pytest.mark.parametrize(
    "region",
    [
        HOLED,
        shapely.MultiPolygon([HOLED, shapely.box(3, 0, 4, 1)]),
        shapely.MultiPolygon(),
    ],
    ids=["holed", "multipolygon", "empty"],
)
def test_region_round_trip(tmp_path: Path, region: Any) -> None:
    path = tmp_path / "region.geojson"
    write_json(region_feature_collection({None: region}, small_problem()), path)
    (key, back), *more = read_regions(str(path)).items()
    assert key is None and more == []
    assert back.is_empty == region.is_empty
    assert back.area == pytest.approx(region.area, rel=1e-15, abs=0.0)
    assert _area_apart(back, region) == 0.0


def test_computed_per_leg_regions_round_trip_through_the_cli(tmp_path: Path) -> None:
    """``region`` writes a file; read back, each leg's region is the one computed here."""
    from gough_design.cli import main

    problem_path = tmp_path / "p.toml"
    problem_path.write_text(problem_text(robot=ROBOT + 'planes = "per_leg"\n'), encoding="utf-8")
    out = tmp_path / "r.geojson"
    assert main(["region", str(problem_path), "-o", str(out), "--tolerance", "1e-3"]) == 0
    back = read_regions(str(out))
    computed = correct_region(small_problem("per_leg"), tolerance=1e-3)
    assert list(back) == list(computed) == [1, 2, 3]
    for key, region in computed.items():
        # coordinates go through JSON as repr'd floats: the same numbers
        assert _area_apart(back[key], region) <= 1e-12 * max(region.area, 1.0)
        assert back[key].area == pytest.approx(region.area, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("{not json", "not a region"),
        ('{"type": "FeatureCollection"}', "KeyError"),
        (
            '{"features": [{"properties": {"leg": null}, '
            '"geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}]}',
            "LineString",
        ),
        ('{"features": [{"properties": {"leg": "2"}, "geometry": {}}]}', "neither null"),
    ],
    ids=["syntax", "no-features", "line", "leg-text"],
)
def test_a_file_that_is_not_a_region_is_one_line(tmp_path: Path, text: str, what: str) -> None:
    path = tmp_path / "bad.geojson"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProblemError) as info:
        read_regions(str(path))
    message = str(info.value)
    assert "\n" not in message and str(path) in message and what in message
    with pytest.raises(ProblemError, match="cannot read"):
        read_regions(str(tmp_path / "missing.geojson"))


def test_paving_round_trip(tmp_path: Path) -> None:
    """``pave``'s GeoJSON read back: the boxes of every class the file holds, per plane."""
    from gough_design.certify.pave import pave

    problem = small_problem("per_leg")
    paving = pave(problem, 0.25)
    path = tmp_path / "paving.geojson"
    write_json(paving.to_geojson(), path)
    boxes = read_paving(str(path), problem)
    assert list(boxes) == [1, 2, 3]
    for key in boxes:
        # the file leaves the outer boxes out (no --all)
        written = [b for b in paving[key] if b[1] != "outer"]
        assert sorted(boxes[key]) == sorted(written)
    # every box is an axis-aligned rectangle of the rectangle R1 x r1 = [0, 2] x [0, 2]
    for (x0, y0, x1, y1), cls in (b for key in boxes for b in boxes[key]):
        assert 0.0 <= x0 < x1 <= 2.0 and 0.0 <= y0 < y1 <= 2.0 and cls in ("inner", "boundary")


def test_paving_of_another_problem_is_refused(tmp_path: Path) -> None:
    from gough_design.certify.pave import pave

    per_leg = small_problem("per_leg")
    path = tmp_path / "paving.geojson"
    write_json(pave(per_leg, 0.5).to_geojson(), path)
    with pytest.raises(ProblemError) as info:
        read_paving(str(path), small_problem())  # a shared plane: no leg 1
    assert "\n" not in str(info.value) and "no plane for" in str(info.value)
