"""plot --paving: the drawn boxes against the paving given, box by box."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from matplotlib.colors import to_rgba
from numpy.testing import assert_allclose
from test_figures_region import by_gid, check_png

from gough_design import correct_region, demo_problem
from gough_design.figures.region import figure


@pytest.fixture(scope="module")
def demo():
    return demo_problem()


@pytest.fixture(scope="module")
def demo_region(demo):
    return correct_region(demo)[None]


def grid_paving(n=40):
    """A fake paving of the demo rectangle: classes by distance to a circle."""
    edges = np.linspace(0.0, 2.0, n + 1)
    out = []
    for i in range(n):
        for j in range(n):
            box = (edges[i], edges[j], edges[i + 1], edges[j + 1])
            d = np.hypot((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
            cls = "inner" if d < 1.0 else "boundary" if d < 1.1 else "outer"
            out.append((box, cls))
    return out


def test_paving_boxes(demo, monkeypatch, tmp_path):
    def no_region(*args, **kwargs):
        raise AssertionError("a paving alone must not compute regions")

    monkeypatch.setattr("gough_design.figures.region.correct_region", no_region)
    boxes = grid_paving()
    fig = figure(demo, paving={None: boxes})
    ax = fig.axes[0]
    expected = {"inner": "#BDBDBD", "boundary": "#E69F00", "outer": "#F2F2F2"}
    for cls, colour in expected.items():
        mine = [b for b, c in boxes if c == cls]
        (coll,) = by_gid(ax, f"paving-{cls}")
        paths = coll.get_paths()
        assert len(paths) == len(mine) > 0
        (face,) = coll.get_facecolors()
        assert face[:3] == pytest.approx(to_rgba(colour)[:3])
        for path, (bx0, by0, bx1, by1) in zip(paths, mine, strict=True):
            corners = np.unique(path.vertices, axis=0)
            assert_allclose(corners, [[bx0, by0], [bx0, by1], [bx1, by0], [bx1, by1]])
    (boundary,) = by_gid(ax, "paving-boundary")
    assert boundary.get_alpha() < 1  # semi-transparent
    assert not by_gid(ax, "correct-region")
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "inner boxes",
        "boundary boxes",
        "outer boxes",
    ]
    check_png(fig, tmp_path / "paving.png")


def test_paving_with_region_outlines_it(demo, demo_region):
    fig = figure(demo, regions={None: demo_region}, paving={None: grid_paving(8)})
    ax = fig.axes[0]
    (outline,) = by_gid(ax, "correct-region")
    pts = shapely.points(np.concatenate(outline.get_segments()))
    assert float(shapely.distance(demo_region.boundary, pts).max()) < 1e-9
    assert fig.legends[0].get_texts()[0].get_text() == "correct region"


@pytest.mark.parametrize(
    "paving, message",
    [
        ({None: [((0, 0, 1, 1), "maybe")]}, "'maybe'"),
        ({3: [((0, 0, 1, 1), "inner")]}, "design plane 3"),
    ],
)
def test_bad_paving(demo, paving, message):
    with pytest.raises(ValueError, match=message):
        figure(demo, paving=paving)
