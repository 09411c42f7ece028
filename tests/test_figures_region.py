"""Figures: assert on the drawn data (paths, vertices, texts), not on pixels.

The truths are computed here independently of the plotting code: areas by
the shoelace formula over the drawn path, clipped curve counts by walking
the polylines' vertices, box corners from the paving itself.  One test does
read pixels: whether a hole is left unfilled depends on the fill rule, which
only rendering decides.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import shapely
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.image import imread
from numpy.testing import assert_allclose

from gough_design import LegLength, correct_region, demo_problem, parse_problem
from gough_design.conics import polylines
from gough_design.demo import DEMO_TOML
from gough_design.figures.region import DISPLAY_RELATIVE_TOLERANCE, figure
from gough_design.region import design_curves

MULTI_TOML = (
    DEMO_TOML
    + """
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.3

[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [0, 0, 1]
max_deg = 62.0
"""
)


@pytest.fixture(scope="module")
def demo():
    return demo_problem()


@pytest.fixture(scope="module")
def demo_region(demo):
    return correct_region(demo)[None]


@pytest.fixture(scope="module")
def multi():
    return parse_problem(tomllib.loads(MULTI_TOML))


@pytest.fixture(scope="module")
def per_leg():
    data = tomllib.loads(DEMO_TOML)
    data["robot"]["planes"] = "per_leg"
    return parse_problem(data)


def by_gid(ax, gid):
    """Artists of an axes with a given gid."""
    return [a for a in (*ax.patches, *ax.collections, *ax.texts) if a.get_gid() == gid]


def signed_areas(path):
    """Shoelace area of every closed subpath of a matplotlib path."""
    out = []
    for xy in path.to_polygons(closed_only=True):
        x, y = xy[:, 0], xy[:, 1]
        out.append(0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])))
    return out


def sorted_rows(a):
    a = np.asarray(a, float)
    return a[np.lexsort(a.T[::-1])]


def check_png(fig, path, dpi=50):
    fig.savefig(path, dpi=dpi)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 5_000
    image = imread(path)
    w, h = fig.get_size_inches() * dpi
    assert image.shape[:2] == (round(h), round(w))
    assert image[..., :3].std() > 0.05  # more than a blank page


# --- the final region ---------------------------------------------------------


def test_region_patch_is_the_region(demo, demo_region, tmp_path):
    fig = figure(demo, regions={None: demo_region})
    (ax,) = fig.axes
    (patch,) = by_gid(ax, "correct-region")
    path = patch.get_path()
    # The patch draws in data coordinates: its vertices are the region's.
    assert patch.get_transform() == ax.transData
    rings = [
        np.asarray(r.coords)
        for poly in shapely.get_parts(demo_region)
        for r in (poly.exterior, *poly.interiors)
    ]
    np.testing.assert_array_equal(sorted_rows(path.vertices), sorted_rows(np.concatenate(rings)))
    assert_allclose(sum(signed_areas(path)), demo_region.area, rtol=1e-9)
    assert to_rgba(patch.get_facecolor())[:3] == pytest.approx(to_rgba("#BDBDBD")[:3])
    check_png(fig, tmp_path / "demo.png")


def test_frame_labels_limits_title(demo, demo_region):
    fig = figure(demo, regions={None: demo_region})
    (ax,) = fig.axes
    (frame,) = by_gid(ax, "design-rectangle")
    corners = frame.get_patch_transform().transform(frame.get_path().vertices)
    x0, y0, x1, y1 = demo.plane.bounds
    expected = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    assert_allclose(sorted_rows(np.unique(corners, axis=0)), sorted_rows(expected), atol=1e-12)
    assert not frame.get_fill()
    assert ax.get_xlabel() == "R1 (base joint radius)"
    assert ax.get_ylabel() == "r1 (platform joint radius)"
    assert ax.get_title() == demo.title
    assert ax.get_aspect() == 1.0
    (lo, hi), (blo, bhi) = ax.get_xlim(), ax.get_ylim()
    for (a, b), (c, d) in (((lo, hi), (x0, x1)), ((blo, bhi), (y0, y1))):
        assert a < c and b > d  # a margin on every side ...
        assert (c - a) < 0.1 * (d - c) and (b - d) < 0.1 * (d - c)  # ... a small one
    assert tuple(fig.get_size_inches()) == (6.0, 6.0)
    (area,) = by_gid(ax, "area")
    assert area.get_text().startswith(f"area {demo_region.area:.4g}")
    # One constraint and no curves: nothing for a legend to explain.
    assert not fig.legends


def test_default_title_and_override(demo):
    untitled = dataclasses.replace(demo, title="")
    assert figure(untitled).axes[0].get_title() == "correct region"
    assert figure(demo, title="mine").axes[0].get_title() == "mine"


def test_computes_the_region_when_not_given(demo, demo_region):
    (patch,) = by_gid(figure(demo).axes[0], "correct-region")
    assert_allclose(sum(signed_areas(patch.get_path())), demo_region.area, rtol=1e-9)


def test_holes_are_holes(demo, tmp_path):
    region = shapely.box(0.2, 0.2, 1.8, 1.8).difference(shapely.Point(1, 1).buffer(0.4))
    fig = figure(demo, regions={None: region})
    ax = fig.axes[0]
    (patch,) = by_gid(ax, "correct-region")
    areas = signed_areas(patch.get_path())
    assert len(areas) == 2 and areas[0] > 0 > areas[1]  # the hole runs the other way
    assert_allclose(sum(areas), region.area, rtol=1e-9)
    # Only rendering says what the fill rule makes of it.
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    height = pixels.shape[0]

    def colour_at(x, y):
        px, py = ax.transData.transform((x, y))
        return pixels[height - int(round(py)), int(round(px)), :3]

    assert tuple(colour_at(1.0, 1.0)) == (255, 255, 255)  # the hole
    assert tuple(colour_at(0.4, 1.0)) == (0xBD, 0xBD, 0xBD)  # the ring


def test_empty_region_says_so(demo, tmp_path):
    empty = dataclasses.replace(demo, constraints=(LegLength(max=0.01),))
    fig = figure(empty)
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.texts] == ["no correct design"]
    assert not by_gid(ax, "correct-region")
    assert len(by_gid(ax, "design-rectangle")) == 1
    assert ax.get_xlabel() == "R1 (base joint radius)"
    check_png(fig, tmp_path / "empty.png")


# --- curves -----------------------------------------------------------------


def test_conics_are_the_polylines_clipped(demo, demo_region, tmp_path):
    fig = figure(demo, regions={None: demo_region}, conics=True)
    ax = fig.axes[0]
    (lc,) = by_gid(ax, "conics")
    drawn = lc.get_segments()
    x0, y0, x1, y1 = b = demo.plane.bounds
    lines = polylines(
        design_curves(demo, range(demo.robot.legs)),
        b,
        DISPLAY_RELATIVE_TOLERANCE * demo.plane.diagonal,
    )
    # Each polyline enters the rectangle once per run of vertices inside it.
    runs, inside = 0, []
    for line in lines:
        ins = (line[:, 0] > x0) & (line[:, 0] < x1) & (line[:, 1] > y0) & (line[:, 1] < y1)
        runs += int(ins[0]) + int(np.sum(ins[1:] & ~ins[:-1]))
        inside.append(line[ins])
    assert len(drawn) == runs > 50
    pts = np.concatenate(drawn)
    eps = 1e-12 * demo.plane.diagonal
    assert pts[:, 0].min() >= x0 - eps and pts[:, 0].max() <= x1 + eps
    assert pts[:, 1].min() >= y0 - eps and pts[:, 1].max() <= y1 + eps
    # Inside the rectangle the drawn curves are the polylines, vertex for vertex.
    kept = {tuple(p) for p in pts}
    assert all(tuple(p) in kept for p in np.concatenate(inside))
    assert max(lc.get_linewidths()) < 1.0  # thin lines
    check_png(fig, tmp_path / "conics.png")


# --- several constraints ------------------------------------------------------


def test_each_constraint_outlined_with_a_legend(multi, tmp_path):
    fig = figure(multi)
    ax = fig.axes[0]
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        "correct region",
        "leg velocity ≤ 0.32",
        "leg length in [0.5, 2.3]",
        "base joint angle ≤ 62°",
    ]
    outlines = by_gid(ax, "constraint-outline")
    assert len(outlines) == len(multi.constraints)
    colours = [tuple(c.get_colors()[0]) for c in outlines]
    assert len(set(colours)) == 3
    # Legend keys wear their outline's colour and a tint of it (the allowed side);
    # leg length is dashed (seed figure 9).
    handles = legend.legend_handles[1:]
    for handle, colour in zip(handles, colours, strict=True):
        assert to_rgba(handle.get_edgecolor()) == pytest.approx(colour)
        assert to_rgba(handle.get_facecolor())[:3] == pytest.approx(colour[:3])
        assert 0 < to_rgba(handle.get_facecolor())[3] < 0.5
    dashes = [c.get_linestyle()[0][1] for c in outlines]
    assert dashes[0] is None and dashes[1] is not None and dashes[2] is not None
    # Each outline lies on the boundary of its constraint's own region.
    for c, lc in zip(multi.constraints, outlines, strict=True):
        own = correct_region(dataclasses.replace(multi, constraints=(c,)))[None]
        pts = shapely.points(np.concatenate(lc.get_segments()))
        assert float(shapely.distance(own.boundary, pts).max()) < 1e-9
    # The final region is the intersection, drawn grey.
    (patch,) = by_gid(ax, "correct-region")
    final = correct_region(multi)[None]
    assert 0 < final.area
    assert_allclose(sum(signed_areas(patch.get_path())), final.area, rtol=1e-9)
    check_png(fig, tmp_path / "multi.png")


def test_constraint_legend_marks_an_empty_region(multi):
    data = tomllib.loads(MULTI_TOML)
    data["constraint"][1] = {"kind": "leg_length", "max": 0.01}
    fig = figure(parse_problem(data))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[0] == "correct region (empty)"
    assert labels[2] == "leg length ≤ 0.01 (empty)"
    assert [t.get_text() for t in fig.axes[0].texts] == ["no correct design"]


# --- per-leg planes -----------------------------------------------------------


@pytest.mark.slow
def test_per_leg_grid(per_leg, tmp_path):
    regions = correct_region(per_leg)
    fig = figure(per_leg, regions=regions, conics=True)
    assert len(fig.axes) == per_leg.robot.legs == 6
    assert [ax.get_title() for ax in fig.axes] == [f"leg {i}" for i in range(1, 7)]
    assert fig.get_suptitle() == per_leg.title
    for leg, ax in zip(per_leg.plane_keys, fig.axes, strict=True):
        (patch,) = by_gid(ax, "correct-region")
        assert_allclose(sum(signed_areas(patch.get_path())), regions[leg].area, rtol=1e-9)
        assert len(by_gid(ax, "design-rectangle")) == 1
    # 2 x 3 grid: x labels on the bottom row, y labels on the left column.
    assert [bool(ax.get_xlabel()) for ax in fig.axes] == [False] * 3 + [True] * 3
    assert [bool(ax.get_ylabel()) for ax in fig.axes] == [True, False, False] * 2
    check_png(fig, tmp_path / "per_leg.png")


# --- headless ---------------------------------------------------------------


@pytest.mark.slow
def test_no_pyplot():
    """Drawing a figure never imports pyplot (no global state, no display)."""
    code = (
        "import sys, gough_design.figures.region as p, gough_design as g\n"
        "fig = p.figure(g.demo_problem(), conics=True)\n"
        "print(len(fig.axes), 'matplotlib.pyplot' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    # One set of axes was drawn, and pyplot was never imported.
    assert done.stdout.split() == ["1", "False"]


# --- units --------------------------------------------------------------------


def test_units_in_the_constraint_labels(multi):
    """With units, lengths read "mm" and speeds "mm/s"; angles keep their sign."""
    from gough_design.figures.style import constraint_label

    fig = figure(multi, units="mm")
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "correct region",
        "leg velocity ≤ 0.32 mm/s",
        "leg length in [0.5, 2.3] mm",
        "base joint angle ≤ 62°",
    ]
    assert fig.axes[0].get_xlabel() == "R1 (base joint radius, mm)"
    # Without units, today's words.
    plain = [t.get_text() for t in figure(multi).legends[0].get_texts()]
    assert plain[1:3] == ["leg velocity ≤ 0.32", "leg length in [0.5, 2.3]"]
    data = tomllib.loads(MULTI_TOML)
    data["constraint"][0]["along_path"] = True
    del data["constraint"][0]["velocities"]
    data["constraint"][1] = {"kind": "leg_length", "min": 1e-3}
    data["segment"] = [{"from": [0, 0, 1], "to": [0.1, 0, 1], "speed": 0.2}]
    p = parse_problem(data)
    assert constraint_label(p.constraints[0], "in") == "leg velocity ≤ 0.32 in/s along the path"
    assert constraint_label(p.constraints[1], "in") == "leg length ≥ 0.001 in"
    assert constraint_label(p.constraints[2], "in") == "base joint angle ≤ 62°"


def test_plot_units_end_to_end(tmp_path, monkeypatch):
    """``plot --units mm`` through the command line: the legend of the PNG it writes."""
    from gough_design.cli import exact, main

    drawn = []
    save = exact.save_figure

    def keep(fig, path):
        drawn.append(fig)
        return save(fig, path)

    monkeypatch.setattr(exact, "save_figure", keep)
    source = tmp_path / "multi.toml"
    source.write_text(MULTI_TOML)
    out = tmp_path / "multi.png"
    assert main(["plot", str(source), "-o", str(out), "--units", "mm"]) == 0
    assert imread(str(out)).shape[0] > 100
    (fig,) = drawn
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[1:3] == ["leg velocity ≤ 0.32 mm/s", "leg length in [0.5, 2.3] mm"]
    assert (
        main(["plot", str(source), "-o", str(out), "--levels", "2:2.3,2.5", "--units", "mm"]) == 0
    )
    labels = [t.get_text() for t in drawn[-1].legends[0].get_texts()]
    assert labels == ["leg length in [0.5, 2.3] mm", "leg length in [0.5, 2.5] mm"]
    assert drawn[-1].axes[0].get_ylabel() == "r1 (platform joint radius, mm)"


def test_region_figure_units_in_labels_and_area() -> None:
    fig = figure(demo_problem(), units="mm")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "R1 (base joint radius, mm)"
    assert ax.get_ylabel() == "r1 (platform joint radius, mm)"
    (area,) = [t for t in ax.texts if t.get_gid() == "area"]
    assert area.get_text().split(" (")[0].endswith(" mm²")


def test_a_kind_too_slow_to_outline_is_named_in_the_legend() -> None:
    # The conditioning bounds the region but gets no outline of its own (drawing it
    # alone would double minutes of work): the legend says so, so that the region's
    # edge it makes is accounted for.
    import dataclasses

    from gough_design import demo_problem
    from gough_design.constraints.conditioning import Conditioning
    from gough_design.figures.region import NOT_OUTLINED, figure

    base = demo_problem()
    p = dataclasses.replace(
        base, constraints=(*base.constraints, Conditioning(max=50.0, length=0.5))
    )
    regions = {None: correct_region(base)[None]}  # a stand-in: the legend is the point
    labels = [t.get_text() for t in figure(p, regions=regions).legends[0].get_texts()]
    assert "condition number ≤ 50" + NOT_OUTLINED in labels
    assert any(label.startswith("leg velocity") for label in labels)
