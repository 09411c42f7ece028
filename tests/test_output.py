"""GeoJSON structure, strict JSON, atomic files and figures."""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any

import pytest
import shapely
from matplotlib.figure import Figure
from shapely.geometry import shape

# tests/ is on sys.path (pytest puts it there: it has no __init__.py); the small
# problems and the bad-input table live in test_load.
from test_load import ROBOT, problem_text

from gough_design import OutputError, parse_problem
from gough_design.output import (
    atomic_write_bytes,
    check_output_path,
    ensure_directory,
    figure_format,
    json_text,
    region_feature_collection,
    region_geometry,
    save_figure,
    write_json,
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


# --- JSON -----------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), {1, 2}])
def test_json_text_refuses_what_json_cannot_hold(bad: Any) -> None:
    with pytest.raises(OutputError, match="cannot encode as JSON"):
        json_text({"x": bad})


def test_write_json_writes_nothing_when_encoding_fails(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    with pytest.raises(OutputError) as info:
        write_json({"area": float("nan")}, target)
    assert str(target) in str(info.value) and "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_write_json_round_trip(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    write_json({"leg": None, "area": 0.25, "feasible": True}, target)
    assert json.loads(target.read_text(encoding="utf-8")) == {
        "leg": None,
        "area": 0.25,
        "feasible": True,
    }
    assert target.read_text(encoding="utf-8").endswith("}\n")


# --- atomic writes ---------------------------------------------------------------------


def test_atomic_write_creates_and_replaces(tmp_path: Path) -> None:
    target = tmp_path / "f.bin"
    atomic_write_bytes(target, b"first")
    atomic_write_bytes(target, b"second")
    assert target.read_bytes() == b"second"
    assert [p.name for p in tmp_path.iterdir()] == ["f.bin"]


def test_new_file_mode_follows_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        atomic_write_bytes(tmp_path / "f", b"x")
    finally:
        os.umask(old)
    assert (tmp_path / "f").stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("failing", ["write", "fsync", "replace"])
def test_failed_write_keeps_old_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, failing: str
) -> None:
    target = tmp_path / "region.geojson"
    target.write_bytes(b"old")

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise OSError(28, "No space left on device")

    if failing == "write":
        real_fdopen = os.fdopen

        class FullDisk:
            def __init__(self, fd: int, mode: str) -> None:
                self.file = real_fdopen(fd, mode)

            def __enter__(self) -> FullDisk:
                return self

            def __exit__(self, *exc: object) -> None:
                self.file.close()

            write = staticmethod(boom)

        monkeypatch.setattr(os, "fdopen", FullDisk)
    else:
        monkeypatch.setattr(os, failing, boom)
    with pytest.raises(OutputError) as info:
        atomic_write_bytes(target, b"new content")
    monkeypatch.undo()
    assert str(info.value) == f"{target}: cannot write: No space left on device"
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["region.geojson"]


def test_interrupted_write_keeps_old_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "region.geojson"
    target.write_bytes(b"old")

    def interrupt(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupt)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(target, b"new")
    monkeypatch.undo()
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["region.geojson"]


def test_unwritable_targets_are_output_errors(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="No such file or directory"):
        atomic_write_bytes(tmp_path / "missing" / "f", b"x")
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError, match="cannot write"):
        atomic_write_bytes(tmp_path / "d", b"x")
    assert [p.name for p in tmp_path.iterdir()] == ["d"]
    assert list((tmp_path / "d").iterdir()) == []


def test_check_output_path(tmp_path: Path) -> None:
    check_output_path(tmp_path / "new.geojson")
    with pytest.raises(OutputError, match="no directory"):
        check_output_path(tmp_path / "missing" / "new.geojson")
    with pytest.raises(OutputError, match="is a directory"):
        check_output_path(tmp_path)


def test_ensure_directory(tmp_path: Path) -> None:
    assert ensure_directory(tmp_path / "a" / "b").is_dir()
    ensure_directory(tmp_path / "a")  # exists: fine
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="cannot create directory"):
        ensure_directory(tmp_path / "file")


# --- figures ----------------------------------------------------------------------------


def line_figure() -> Figure:
    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [0, 1])
    return fig


@pytest.mark.parametrize(
    ("name", "magic"),
    [("f.png", b"\x89PNG"), ("f.svg", b"<?xml"), ("f.pdf", b"%PDF"), ("F.SVG", b"<?xml")],
)
def test_save_figure_format_from_suffix(tmp_path: Path, name: str, magic: bytes) -> None:
    save_figure(line_figure(), tmp_path / name)
    assert (tmp_path / name).read_bytes().startswith(magic)
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.mark.parametrize("name", ["f.jpg", "f", "f.png.bak"])
def test_unknown_figure_suffix_writes_nothing(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputError, match=r"use \.png, \.svg or \.pdf"):
        save_figure(line_figure(), tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_figure_format() -> None:
    assert [figure_format(p) for p in ("a.png", "b.svg", "c.PDF")] == ["png", "svg", "pdf"]


def test_failed_rendering_keeps_old_file(tmp_path: Path) -> None:
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    fig = line_figure()

    def broken(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("renderer failed")

    fig.savefig = broken  # type: ignore[method-assign]
    with pytest.raises(RuntimeError):
        save_figure(fig, target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


# --- what -o may point at --------------------------------------------------------------------


def test_symlink_target_is_written_and_link_kept(tmp_path: Path) -> None:
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    check_output_path(link)
    atomic_write_bytes(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "real.json"]


def test_dangling_symlink_creates_its_target(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "sub" / "made.json")
    atomic_write_bytes(link, b"x")
    assert link.is_symlink() and (tmp_path / "sub" / "made.json").read_bytes() == b"x"


def test_fifo_is_written_in_place(tmp_path: Path) -> None:
    import stat
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()), daemon=True)
    reader.start()
    check_output_path(fifo)
    atomic_write_bytes(fifo, b"through the pipe")
    reader.join(timeout=30)
    assert received == [b"through the pipe"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still a pipe, not a regular file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def _null_device(tmp_path: Path) -> Path:
    """A private copy of /dev/null (same device numbers) in ``tmp_path``.

    The test writes to its own node, never to the system's /dev/null: were the
    fix to break, renaming over the node would replace the copy, not /dev/null.
    """
    import stat

    node = tmp_path / "null"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.stat(os.devnull).st_rdev)
        with open(node, "wb") as f:
            f.write(b"probe")
    except OSError as exc:  # not root, or a nodev file system
        pytest.skip(f"cannot make a character device here: {exc}")
    return node


def test_character_device_stays_a_device(tmp_path: Path) -> None:
    import stat

    device = _null_device(tmp_path)
    before = os.stat(device)
    assert stat.S_ISCHR(before.st_mode)
    check_output_path(device)
    atomic_write_bytes(device, b"discarded")
    write_json({"a": 1}, device)
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


def test_name_too_long_is_one_line(tmp_path: Path) -> None:
    long = tmp_path / ("x" * 300 + ".json")
    for write in (check_output_path, lambda p: atomic_write_bytes(p, b"")):
        with pytest.raises(OutputError) as info:
            write(long)
        assert "\n" not in str(info.value) and "name too long" in str(info.value)
    assert list(tmp_path.iterdir()) == []
    # a name of 250 bytes is fine: the temporary's name is shortened
    ok = tmp_path / ("y" * 245 + ".json")
    atomic_write_bytes(ok, b"1")
    assert [p.name for p in tmp_path.iterdir()] == [ok.name]
