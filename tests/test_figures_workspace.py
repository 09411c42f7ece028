"""plot --workspace: the drawn data against the problem, computed here; bad options."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

matplotlib.use("Agg")

from gough_design import Box, Segment, demo_problem, load_problem  # noqa: E402
from gough_design.cli import main  # noqa: E402
from gough_design.figures.workspace import path_runs, workspace_figure  # noqa: E402
from gough_design.testing.problems import per_leg_planes  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _collection(fig, gid):
    found = [c for ax in fig.axes for c in ax.collections if c.get_gid() == gid]
    assert found, gid
    return found


def _pairs(collection) -> np.ndarray:
    """Every consecutive vertex pair of a 3D line collection's polylines: (n, 2, 3)."""
    out = []
    for line in collection._segments3d:
        line = np.asarray(line, float)
        out.extend(np.stack([line[:-1], line[1:]], axis=1))
    return np.array(out).reshape(-1, 2, 3)


def _rot(euler, seq="xyz"):
    return Rotation.from_euler(seq, euler, degrees=True).as_matrix()


def test_path_segments_and_legs_are_the_problems(tmp_path) -> None:
    import dataclasses

    p = demo_problem()
    segs = (
        Segment([-0.3, -0.2, 1.0], [0.3, -0.2, 1.1], [5.0, -3.0, 10.0], name="a", speed=0.1),
        Segment([0.3, -0.2, 1.1], [0.3, 0.2, 1.1], [5.0, -3.0, 10.0], speed=0.1),
        Segment([0.3, 0.2, 1.1], [0.0, 0.0, 0.9], speed=0.4),
        Segment([0.5, 0.5, 1.0], [0.6, 0.5, 1.0]),  # no speed
    )
    p = dataclasses.replace(p, segments=segs)
    fig = workspace_figure(p, 1.7, 0.35, pose=2)
    (timed,) = _collection(fig, "path")
    np.testing.assert_allclose(
        _pairs(timed), [[s.start, s.end] for s in segs[:3]], rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(timed.get_array(), [0.1, 0.4])  # two runs of one speed each
    (untimed,) = _collection(fig, "path-no-speed")
    np.testing.assert_allclose(_pairs(untimed), [[segs[3].start, segs[3].end]])
    (overview,) = _collection(fig, "path-overview")
    np.testing.assert_allclose(_pairs(overview), [[s.start, s.end] for s in segs], atol=1e-12)
    # Legs: A_i = R1 u_i, B_i = C + Rot r1 v_i at segment 2's start, written here.
    ang_b = np.radians([-15, 15, 105, 135, 225, 255])
    ang_p = np.radians([-45, 45, 75, 165, 195, 285])
    u = np.c_[np.cos(ang_b), np.sin(ang_b), np.zeros(6)]
    v = np.c_[np.cos(ang_p), np.sin(ang_p), np.zeros(6)]
    C = np.array([0.3, -0.2, 1.1])
    A = 1.7 * u
    B = C + 0.35 * v @ _rot([5.0, -3.0, 10.0]).T
    (legs,) = _collection(fig, "legs")
    np.testing.assert_allclose(np.array(legs._segments3d, float), np.stack([A, B], 1), atol=1e-12)
    assert [t.get_text() for t in fig.legends[0].get_texts()][0] == "path (colour: speed)"


def test_boxes_are_wireframes_of_their_corners() -> None:
    import dataclasses

    p = dataclasses.replace(
        demo_problem(), segments=(), boxes=(Box([-0.1, -0.2, 0.9], [0.1, 0.2, 1.2]),)
    )
    fig = workspace_figure(p, 1.8, 0.3, units="mm")
    boxes = _collection(fig, "boxes")[0]
    edges = np.array(boxes._segments3d, float)
    assert edges.shape == (12, 2, 3)
    # Every edge joins two corners differing in one coordinate, and each corner has 3 edges.
    lo, hi = np.array([-0.1, -0.2, 0.9]), np.array([0.1, 0.2, 1.2])
    corners = {(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])}
    ends = [tuple(e) for e in edges.reshape(-1, 3)]
    assert set(ends) == corners and all(ends.count(c) == 3 for c in corners)
    assert all(np.sum(e[0] != e[1]) == 1 for e in edges)
    # No segment: the robot at the box's centre.
    (legs,) = _collection(fig, "legs")
    np.testing.assert_allclose(np.array(legs._segments3d)[:, 1, 2], 1.05, atol=1e-12)
    assert fig.axes[0].get_xlabel() == "x (mm)"


def test_per_leg_design_draws_one_radius_per_leg() -> None:
    p = per_leg_planes()
    R1, r1 = [1.0, 1.2, 1.4], [0.2, 0.3, 0.4]
    fig = workspace_figure(p, R1, r1)
    (legs,) = _collection(fig, "legs")
    A = np.array(legs._segments3d, float)[:, 0]
    np.testing.assert_allclose(np.linalg.norm(A, axis=1), R1, atol=1e-12)
    B = np.array(legs._segments3d, float)[:, 1]
    C = np.array([-0.2, -0.1, 0.9])
    np.testing.assert_allclose(np.linalg.norm(B - C, axis=1), r1, atol=1e-12)


def test_default_design_lies_in_the_region() -> None:
    from gough_design import check

    fig = workspace_figure(demo_problem())
    (legs,) = _collection(fig, "legs")
    R1 = float(np.linalg.norm(np.array(legs._segments3d)[0, 0]))
    r1 = float(np.linalg.norm(np.array(legs._segments3d)[0, 1] - [-0.3, -0.2, 1.0]))
    assert check(demo_problem(), R1, r1)["feasible"]
    assert "inside the region" in fig.axes[0].get_title()


def test_path_runs_join_only_what_meets() -> None:
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(30, 3))
    starts, ends = pts[:-1].copy(), pts[1:].copy()
    ends[10] += 1.0  # a gap after segment 10
    values = np.where(np.arange(29) < 20, 1.0, 2.0)
    lines, v = path_runs(starts, ends, values)
    assert len(lines) == 3 and v.tolist() == [1.0, 1.0, 2.0]
    pairs = np.concatenate([np.stack([ln[:-1], ln[1:]], 1) for ln in lines])
    np.testing.assert_array_equal(pairs, np.stack([starts, ends], 1))


def test_cli_workspace_on_the_pocket_example(tmp_path) -> None:
    out = tmp_path / "w.png"
    pocket = ROOT / "docs/examples/pocket.toml"
    assert main(["plot", str(pocket), "--workspace", "--R1", "800", "--r1", "400",
                 "--units", "mm", "-o", str(out)]) == 0  # fmt: skip
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(load_problem(pocket).segments) > 300


@pytest.mark.parametrize(
    ("options", "names"),
    [
        (["--R1", "5", "--r1", "0.3"], "--R1: 5 is outside the design rectangle [0, 2]"),
        (["--R1", "1.8", "--r1", "-1"], "--r1: -1 is outside"),
        (["--R1", "1.8"], "--r1: give both"),
        (["--pose", "4"], "--pose: no segment 4; the problem has 3"),
        (["--pose", "0"], "--pose: no segment 0"),
        (["--R1", "1,2", "--r1", "0.3"], "--R1: 2 values"),
    ],
)
def test_cli_workspace_bad_options_are_one_line(tmp_path, capsys, options, names) -> None:
    from gough_design.demo import DEMO_TOML

    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    out = tmp_path / "w.png"
    assert main(["plot", str(path), "--workspace", *options, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and names in err[0], err
    assert not out.exists()


def test_rapid_moves_are_dashed_apart_from_the_cuts(tmp_path) -> None:
    """A program's G0 moves (with rapid_speed) are their own dashed collection, cuts solid."""
    (tmp_path / "p.ngc").write_text(
        "G21 G90\nG0 X0 Y0 Z5\nG1 Z0 F60\nG1 X10 F120\nG0 Z5\nG0 X20\n", encoding="utf-8"
    )
    toml = (ROOT / "docs" / "examples" / "pocket.toml").read_text(encoding="utf-8")
    toml = toml.replace('file = "pocket.ngc"', 'file = "p.ngc"')
    (tmp_path / "p.toml").write_text(toml, encoding="utf-8")
    problem = load_problem(tmp_path / "p.toml")
    rapid = [s.rapid for s in problem.segments]
    assert rapid == [True, False, False, True, True]  # lines 2, 5, 6 are G0, written here
    fig = workspace_figure(problem, units="mm")
    (fast,) = _collection(fig, "path-rapid")
    (cut,) = _collection(fig, "path")
    segs = problem.segments
    np.testing.assert_allclose(_pairs(fast), [[s.start, s.end] for s in segs if s.rapid])
    np.testing.assert_allclose(_pairs(cut), [[s.start, s.end] for s in segs if not s.rapid])
    assert fast.get_linestyle()[0][1] is not None and cut.get_linestyle()[0][1] is None
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "rapid moves, G0 (colour: speed)" in labels


def _gcode_problem(tmp_path):
    """pocket.toml's settings on a five-move program: G0 at 10 mm/s, cuts at 1 and 2 mm/s."""
    (tmp_path / "p.ngc").write_text(
        "G21 G90\nG0 X0 Y0 Z5\nG1 Z0 F60\nG1 X10 F120\nG0 Z5\nG0 X20\n", encoding="utf-8"
    )
    toml = (ROOT / "docs" / "examples" / "pocket.toml").read_text(encoding="utf-8")
    toml = toml.replace('file = "pocket.ngc"', 'file = "p.ngc"')
    (tmp_path / "p.toml").write_text(toml, encoding="utf-8")
    return load_problem(tmp_path / "p.toml")


def test_path_legend_shows_the_colours_drawn(tmp_path) -> None:
    """The legend's path entries wear the colour map's colours of the speeds drawn."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgba

    problem = _gcode_problem(tmp_path)
    fig = workspace_figure(problem, 941.8, 324.9, units="mm")
    legend = fig.legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    cut = legend.legend_handles[texts.index("path (colour: speed)")]
    fast = legend.legend_handles[texts.index("rapid moves, G0 (colour: speed)")]
    viridis = colormaps["viridis"]
    # Speeds 1 (F60) and 2 (F120) mm/s cut, G0 at rapid_speed 10: the scale is [1, 10].
    np.testing.assert_allclose(cut.get_colors(), [viridis(0.0), viridis(1 / 9)], atol=1e-6)
    np.testing.assert_allclose(fast.get_colors(), [viridis(1.0)], atol=1e-6)
    # The drawn collections have the same colours.
    (drawn_cut,) = _collection(fig, "path")
    (drawn_fast,) = _collection(fig, "path-rapid")
    drawn = drawn_cut.to_rgba(drawn_cut.get_array())
    assert {tuple(np.round(c, 6)) for c in drawn} == {
        tuple(np.round(c, 6)) for c in cut.get_colors()
    }
    # A rapid move is told from a cut at its speed: thinner dashes over a dark edge.
    assert drawn_fast.get_linewidths()[0] < drawn_cut.get_linewidths()[0]
    assert drawn_fast.get_linestyle()[0][1] is not None
    for artist in (drawn_fast, fast):
        (effect,) = artist.get_path_effects()
        edge = to_rgba(effect._gc["foreground"])
        assert max(edge[:3]) < 0.3  # dark
        assert effect._gc["linewidth"] > artist.get_linewidths()[0]
    assert not drawn_cut.get_path_effects()


def test_workspace_layout_z_labels_readable_and_in_their_panel() -> None:
    """Each panel's z label lies within its own panel's column; the pocket's ~10 mm z
    range has few z ticks whose labels do not overlap."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    problem = load_problem(ROOT / "docs" / "examples" / "pocket.toml")
    fig = workspace_figure(problem, 941.8, 324.9, units="mm")
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    robot, zoom, bar = fig.axes[:3]
    width = fig.bbox.width
    assert robot.get_zlabel() == zoom.get_zlabel() == "z (mm)"
    # What lies to the right of each panel: the next panel's drawing, the colour bar.
    right_of = {
        robot: zoom.get_tightbbox(renderer).x0,
        zoom: bar.get_window_extent(renderer).x0,
    }
    for panel in (robot, zoom):
        lo, hi = panel.get_zlim()
        ticks = [t for t in panel.zaxis.get_major_ticks() if lo <= t.get_loc() <= hi]
        assert 2 <= len(ticks) <= 5
        label = panel.zaxis.label.get_window_extent(renderer)
        own = max(t.label1.get_window_extent(renderer).x1 for t in ticks)
        # The label sits right of its own tick labels, nearer them than what follows.
        assert own < label.x0 and label.x1 < right_of[panel]
        assert label.x0 - own < right_of[panel] - label.x1, panel
        assert label.x1 < width
        boxes = sorted((t.label1.get_window_extent(renderer) for t in ticks), key=lambda b: b.y0)
        for below, above in zip(boxes, boxes[1:], strict=False):
            assert below.y1 <= above.y0 + 0.5, (below, above)  # no overlap
