"""The choose command and its files (:mod:`gough_design.cli.choose`, :mod:`gough_design.report`):
nodes.csv, best.json, report.html and the figures; its warnings and errors."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import shapely
from test_choose_feature import ROBOT, TURNING_SEGMENTS, _dense_speed_ratio
from test_choose_search import THREE_LEGS, _rank_ratios, _walk

from gough_design import (
    DesignPlane,
    LegLength,
    LegVelocity,
    Problem,
    Segment,
    correct_region,
    demo_problem,
)
from gough_design.choose import choose
from gough_design.cli import main
from gough_design.demo import DEMO_TOML
from gough_design.edges import rectangle_cuts
from gough_design.testing import problems as fixtures


@pytest.mark.slow
def test_choose_cli_writes_every_file(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "demo.toml"
    path.write_text(
        DEMO_TOML + "\n[choose]\nleg_length_error = 0.001\nwrenches = [[0, 0, -100, 0, 0, 0]]\n"
    )
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "150"]) == 0
    names = {f.name for f in out.iterdir()}
    assert {
        "nodes.csv",
        "best.json",
        "report.html",
        "region.png",
        "maps.png",
        "pareto.png",
        "robot.png",
    } <= names
    head = (out / "nodes.csv").read_text().splitlines()[0].split(",")
    assert head[:4] == ["R1", "r1", "margin", "stroke"]
    assert {"conditioning", "accuracy", "force", "ratio_1_leg_velocity"} <= set(head)
    best = json.loads((out / "best.json").read_text())
    assert best["check"]["feasible"] and set(best["design"]) == {"R1", "r1"}
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 4 and "http" not in page.split("<body>")[1]
    assert "warning" in capsys.readouterr().err  # the demo's region meets R1 = 2
    bad = tmp_path / "bad.toml"
    bad.write_text(DEMO_TOML + "\n[choose]\nleg_length_error = -1\n")
    assert main(["choose", str(bad), "-o", str(tmp_path / "x")]) == 2
    assert "choose.leg_length_error" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    assert main(["choose", str(path), "-o", str(tmp_path / "y"), "--objective", "nope"]) == 2
    assert not (tmp_path / "y" / "nodes.csv").exists()


def test_rectangle_cut_warning_only_when_outside_is_correct() -> None:
    p = demo_problem()
    regions = correct_region(p)
    assert rectangle_cuts(p, regions) == [None]
    # Enlarged until the constraints alone bound the region: no warning.
    big = Problem(
        p.robot,
        DesignPlane((-4.0, 4.0), (-4.0, 4.0)),
        p.segments,
        constraints=(*p.constraints, LegLength(max=2.5)),
    )
    assert rectangle_cuts(big, correct_region(big)) == []
    # A region lying along the edge where the designs beyond it are not correct
    # (R1 near 0 is infeasible on the demo): the edge coincides, nothing cuts.
    fake = {None: shapely.box(0.0, 0.0, 0.3, 0.3)}
    assert rectangle_cuts(p, fake) == []


def _path_area(path) -> float:
    """Area of a compound path whose exteriors run ccw and holes cw (shoelace)."""
    total = 0.0
    for ring in path.to_polygons():
        x, y = ring[:, 0], ring[:, 1]
        total += 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return total


def test_plot_levels(tmp_path) -> None:
    import dataclasses

    from gough_design.figures.levels import levels_figure

    p = demo_problem()
    bounds = [0.32, 0.3, 0.4]
    fig = levels_figure(p, 1, bounds)
    patches = sorted(
        (a for a in fig.axes[0].patches if str(a.get_gid()).startswith("level-")),
        key=lambda a: a.get_gid(),
    )
    drawn = [_path_area(a.get_path()) for a in patches]
    # Loosest first; each level's drawn area is its exact region's.
    for b, area in zip(sorted(bounds, reverse=True), drawn, strict=True):
        c = dataclasses.replace(p.constraints[0], max=b)
        want = correct_region(dataclasses.replace(p, constraints=(c,)))[None].area
        assert area == pytest.approx(want, rel=1e-6)
    assert drawn == sorted(drawn, reverse=True)  # nested: tighter is smaller
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["leg velocity ≤ 0.3", "leg velocity ≤ 0.32", "leg velocity ≤ 0.4"]
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    assert main(["plot", str(path), "--levels", "1:0.3,0.35", "-o", str(tmp_path / "l.png")]) == 0
    assert main(["plot", str(path), "--levels", "1:x", "-o", str(tmp_path / "m.png")]) == 2
    assert not (tmp_path / "m.png").exists()


def test_levels_at_a_bound_the_kind_lacks_names_the_level(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--levels 1:min:...`` on a leg speed (a maximum only): one line naming the
    ``--levels`` value, not ``tightest``'s ``--bound``; exit status 2, no file."""
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    out = tmp_path / "m.png"
    capsys.readouterr()
    assert main(["plot", str(path), "--levels", "1:min:0.3", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "gough-design: error: --levels: 1:min: a leg_velocity constraint has a maximum only"
    ]
    assert not out.exists()


def test_region_and_plot_warn_once_on_stderr(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML)
    assert main(["region", str(path), "-o", str(tmp_path / "r.geojson")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert sum("warning" in line and "enlarge" in line for line in err) == 1
    # The demo's region goes on across all four edges (see test_cut_edges_...).
    (warning,) = [line for line in err if "warning" in line]
    assert "at R1 = 0, R1 = 2, r1 = 0 and r1 = 2 (" in warning
    bounded = (
        DEMO_TOML.replace("R1 = [0.0, 2.0]", "R1 = [-4.0, 4.0]").replace(
            "r1 = [0.0, 2.0]", "r1 = [-4.0, 4.0]"
        )
        + '\n[[constraint]]\nkind = "leg_length"\nmax = 2.5\n'
    )
    path.write_text(bounded)
    assert main(["plot", str(path), "-o", str(tmp_path / "p.png")]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.slow
def test_three_legs_default_objective_falls_back_to_the_margin(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The default objective answers on a three-legged robot, by the
    margin (the largest distance to the region's boundary, by shapely here), and says so
    on stderr, in best.json and in the report."""
    path = tmp_path / "three.toml"
    path.write_text(THREE_LEGS)
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "200"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "margin" in err and "conditioning" in err
    best = json.loads((out / "best.json").read_text())
    assert any("largest margin instead" in w for w in best["warnings"])
    assert best["objective"] == "maximise margin"
    report = (out / "report.html").read_text()
    assert "<li class='warning'>" in report and "largest margin instead" in report
    rows = np.loadtxt(out / "nodes.csv", delimiter=",", skiprows=1, usecols=(0, 1))
    region = correct_region(fixtures.leg_length())[None]
    margin = shapely.distance(shapely.points(rows), region.boundary)
    d = best["design"]
    mine = float(shapely.distance(shapely.Point(d["R1"], d["r1"]), region.boundary))
    assert mine == pytest.approx(margin.max(), rel=1e-9)
    assert _rank_ratios(fixtures.leg_length(), d["R1"], d["r1"]).min() > 1e-8


def test_check_table_rows_from_a_given_record() -> None:
    """The report's table from a check record written here: one row per bound, in words."""
    from gough_design import Joint, JointAngle
    from gough_design.report import check_rows, check_table

    p = Problem(
        ROBOT,
        DesignPlane((0.0, 2.0), (0.0, 2.0)),
        (Segment([0.0, 0.0, 1.0], [0.1, 0.0, 1.0]),),
        constraints=(
            LegVelocity(max=0.5, velocities=[[0.0, 0.0, 0.3]]),
            LegLength(min=0.8, max=1.6),
            JointAngle(joint=Joint.BASE, axis=[0, 0, 1], max_deg=40.0),
        ),
    )
    record = {
        "feasible": False,
        "constraints": [
            {"kind": "leg_velocity", "ok": True, "max_speed": 0.4, "max_ratio": 0.8, "leg": 2,
             "pose": {"segment": 1, "lambda": 0.25, "name": "cut.ngc:12"}, "velocity": 1},
            {"kind": "leg_length", "ok": False, "min_length": 0.64, "max_length": 1.2,
             "min_leg": 6, "min_pose": {"segment": 1, "lambda": 1.0}, "max_leg": 3,
             "max_pose": {"segment": 1, "lambda": 0.0}},
            {"kind": "joint_angle", "ok": True, "joint": "base", "max_angle_deg": 30.0, "leg": 4,
             "pose": {"box": 1, "point": [0.1, 0.2, 1.0]}},
        ],
    }  # fmt: skip
    rows = check_rows(p, record)
    got = [
        (r["constraint"], r["quantity"], r["worst"], r["bound"], r["ratio"], r["ok"]) for r in rows
    ]
    assert got == [
        ("1", "leg speed", "0.4", "0.5", "0.8", "yes"),
        ("2", "largest leg length", "1.2", "1.6", "0.75", "NO"),
        ("2", "smallest leg length (a minimum)", "0.64", "0.8", "1.25", "NO"),
        ("3", "base joint angle (deg)", "30", "40", "0.75", "yes"),
    ]
    assert rows[0]["witness"] == "leg 2, cut.ngc:12 (segment 1 lambda 0.25), velocity 1"
    assert rows[2]["witness"] == "leg 6, segment 1 lambda 1"
    assert rows[3]["witness"] == "leg 4, box 1 point (0.1 0.2 1)"
    table = check_table(rows)
    assert table.count("<tr class='violated'>") == 2
    assert "{" not in table  # no raw JSON
    record["constraints"][0]["pose"]["name"] = "<b>&"
    assert "&lt;b&gt;&amp;" in check_table(check_rows(p, record))


def test_cut_edges_name_the_edges_that_cut() -> None:
    """Each edge of the rectangle across which the region goes on is named, and no other."""
    from gough_design.edges import cut_edges

    p = demo_problem()
    big = dataclasses.replace(p, plane=DesignPlane((-1.0, 3.0), (-1.0, 3.0)))
    beyond = correct_region(big)[None]  # the truth: the region where no rectangle cuts it
    for x0, y0, x1, y1 in [(0.0, 0.0, 2.0, 2.0), (0.0, 0.2, 2.0, 2.0), (0.3, 0.5, 1.9, 1.6)]:
        strips = {
            f"R1 = {x0:g}": shapely.box(x0 - 0.01, y0, x0, y1),
            f"R1 = {x1:g}": shapely.box(x1, y0, x1 + 0.01, y1),
            f"r1 = {y0:g}": shapely.box(x0, y0 - 0.01, x1, y0),
            f"r1 = {y1:g}": shapely.box(x0, y1, x1, y1 + 0.01),
        }
        want = sorted(e for e, strip in strips.items() if beyond.intersection(strip).area > 1e-6)
        assert want  # every rectangle here cuts the region somewhere
        q = dataclasses.replace(p, plane=DesignPlane((x0, x1), (y0, y1)))
        got = cut_edges(q, correct_region(q)).get(None, [])
        assert sorted(got) == want, (x0, y0, x1, y1)


def test_an_empty_region_points_at_tightest(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "tight.toml"
    path.write_text(DEMO_TOML.replace("max = 0.32", "max = 0.01"))
    assert main(["region", str(path), "-o", str(tmp_path / "r.geojson")]) == 0
    err = capsys.readouterr().err
    assert "area 0 " in err and "no design meets every constraint" in err
    assert "tightest PROBLEM --constraint K" in err and "enlarge" not in err
    # An answer, not bad input (as where every node is singular): exit 0, no file.
    assert main(["choose", str(path), "-o", str(tmp_path / "c")]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["design"] is None
    err = captured.err.strip()
    assert "\n" not in err and "tightest" in err and "empty" in err
    assert not (tmp_path / "c").exists()


@pytest.mark.slow
def test_a_margin_set_by_a_cutting_edge_is_warned(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The demo in a thin band of r1: the chosen node's margin is its distance to r1 = 0.3."""
    path = tmp_path / "band.toml"
    path.write_text(DEMO_TOML.replace("r1 = [0.0, 2.0]", "r1 = [0.0, 0.3]"))
    assert main(["choose", str(path), "-o", str(tmp_path / "out"), "--nodes", "300"]) == 0
    err = capsys.readouterr().err
    best = json.loads((tmp_path / "out" / "best.json").read_text())
    margin, r1 = best["features"]["margin"], best["design"]["r1"]
    # The truth, from the answer's own numbers: its margin is its distance to that edge.
    assert abs((0.3 - r1) - margin) <= 1e-9
    assert "margin" in err and "edge r1 = 0.3, which cuts the region" in err
    # Where the constraints alone bound the region, nothing is said.
    bounded = (
        DEMO_TOML.replace("R1 = [0.0, 2.0]", "R1 = [-4.0, 4.0]").replace(
            "r1 = [0.0, 2.0]", "r1 = [-4.0, 4.0]"
        )
        + '\n[[constraint]]\nkind = "leg_length"\nmax = 2.5\n'
    )
    path.write_text(bounded)
    assert main(["choose", str(path), "-o", str(tmp_path / "two"), "--nodes", "200"]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.slow
def test_choose_units_in_every_figure_end_to_end(tmp_path, monkeypatch) -> None:
    """``choose --units mm``: the figures it renders name mm (lengths) and mm/s (speeds)."""
    from gough_design import report

    rendered = []
    render = report.png

    def keep(fig, **kw):
        rendered.append(fig)
        return render(fig, **kw)

    monkeypatch.setattr(report, "png", keep)
    path = tmp_path / "demo.toml"
    path.write_text(DEMO_TOML + '\n[[constraint]]\nkind = "leg_length"\nmin = 0.5\nmax = 2.3\n')
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "80", "--units", "mm"]) == 0
    assert (out / "region.png").stat().st_size > 0 and (out / "maps.png").stat().st_size > 0
    region, robot, pareto, maps = rendered
    ax = region.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == (
        "R1 (base joint radius, mm)",
        "r1 (platform joint radius, mm)",
    )
    assert " mm²" in [t.get_text() for t in ax.texts if t.get_text().startswith("area")][0]
    legend = [t.get_text() for t in region.legends[0].get_texts()]
    assert {"leg velocity ≤ 0.32 mm/s", "leg length in [0.5, 2.3] mm"} <= set(legend)
    assert [robot.axes[0].get_xlabel(), robot.axes[0].get_zlabel()] == ["x (mm)", "z (mm)"]
    # The default objective (conditioning) against margin, a length.
    assert pareto.axes[0].get_ylabel().startswith("margin (mm)")
    labels = [a.get_ylabel() for a in maps.axes]
    assert "R1 (base joint radius, mm)" in [a.get_xlabel() for a in maps.axes]
    assert "r1 (platform joint radius, mm)" in labels
    # A colour bar says the unit alone (the panel's title names the feature in
    # words), so that two rows' labels cannot run into each other.
    titles = [a.get_title() for a in maps.axes]
    for title, bar in (
        ("margin: distance to the region's boundary", "mm"),
        ("stroke: largest max - min leg length", "mm"),
        ("size: base joint radius |R1|", "mm"),
        ("worst condition number (sampled)", "condition number"),
        ("constraint 1 (leg speed): worst / limit", "worst / limit"),
    ):
        panel = titles.index(title)
        assert labels[panel + 1] == bar, (title, labels[panel + 1])  # its colour bar's axes
    assert not any("plane units" in t or "length units" in t for t in labels)
    assert not any("ratio_" in t or "_radius" in t for t in titles + labels)  # words, not columns
    # Without --units, the generic words.
    rendered.clear()
    assert main(["choose", str(path), "-o", str(tmp_path / "plain"), "--nodes", "80"]) == 0
    labels = [a.get_ylabel() for a in rendered[3].axes]
    assert "plane units" in labels and "length units" in labels
    assert rendered[0].axes[0].get_xlabel() == "R1 (base joint radius)"


@pytest.mark.parametrize("lo, hi", [(5.0, 60.0), (3.0, 200.0), (2.0, 900.0), (1.0, 1e5)])
def test_log_colour_bar_has_three_labelled_ticks(lo: float, hi: float) -> None:
    """A feature drawn on a log scale (over a decade) shows at least three labelled ticks."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from gough_design.report import feature_maps

    c = choose(demo_problem(), nodes=60, objective="margin")
    n = len(c.R1)
    c.columns["conditioning"] = np.geomspace(lo, hi, n)
    fig = feature_maps(c)
    FigureCanvasAgg(fig).draw()
    (bar,) = [a for a in fig.axes if a.get_ylabel() == "condition number"]
    assert bar.get_yscale() == "log"
    assert bar.get_ylim() == pytest.approx((lo, hi))
    ticks = [
        (t.get_loc(), t.label2.get_text() or t.label1.get_text())
        for t in bar.yaxis.get_major_ticks()
        if lo * (1 - 1e-9) <= t.get_loc() <= hi * (1 + 1e-9)
    ]
    shown = [(v, s) for v, s in ticks if s]
    assert 3 <= len(shown) <= 12, ticks
    for value, text in shown:  # each label reads its tick's value
        assert float(text.replace("−", "-")) == pytest.approx(value, rel=1e-6)


@pytest.mark.slow
def test_choose_cli_on_turning_segments_writes_the_twists_features(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Segments with omega_deg_s and a constraint's own rotating twist, through the CLI:
    nodes.csv's ratio against dense sampling, best.json's design and report.html."""
    from gough_design.load import load_problem

    head = DEMO_TOML.split("[[segment]]")[0]
    path = tmp_path / "turning.toml"
    path.write_text(head + TURNING_SEGMENTS)
    problem = load_problem(path)
    assert problem.rotation_rate is not None
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "120"]) == 0, (
        capsys.readouterr().err
    )
    assert {"nodes.csv", "best.json", "report.html"} <= {f.name for f in out.iterdir()}
    lines = (out / "nodes.csv").read_text().splitlines()
    assert 108 <= len(lines) - 1 <= 132  # the node count as asked: the twist is in the region
    names = lines[0].split(",")
    numeric = [k for k, n in enumerate(names) if not n.endswith("_pose")]
    rows = np.array([[float(line.split(",")[k]) for k in numeric] for line in lines[1:]])
    col = {names[k]: rows[:, j] for j, k in enumerate(numeric)}
    speed = problem.constraints[0]
    assert isinstance(speed, LegVelocity)
    dense = _dense_speed_ratio(problem, speed, col["R1"], col["r1"])
    got = col["ratio_1_leg_velocity"]
    assert np.all(dense <= got * (1 + 1e-9))
    np.testing.assert_allclose(got, dense, rtol=1e-4)
    still = _dense_speed_ratio(problem, speed, col["R1"], col["r1"], turn=False)
    assert np.max(np.abs(got - still) / got) > 1e-2
    best = json.loads((out / "best.json").read_text())
    assert best["check"]["feasible"]
    k = best["node"] - 1
    assert best["design"]["R1"] == pytest.approx(col["R1"][k], rel=1e-9)  # csv: 10 digits
    assert best["design"]["r1"] == pytest.approx(col["r1"][k], rel=1e-9)
    assert best["features"]["ratio_1_leg_velocity"] == pytest.approx(got[k], rel=1e-9)
    # check's own record at the chosen design is the node's feature
    assert best["check"]["constraints"][0]["max_ratio"] == pytest.approx(got[k], rel=1e-9)
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 4 and "omega_deg_s" in page
    assert "has no exact region" not in page  # drawn by the certified contours


@pytest.mark.slow
def test_long_path_cli_writes_the_exact_column(
    tmp_path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Through the CLI, the lazy conditioning's files: nodes.csv's conditioning_exact
    column (1 at best.json's node), best.json's sampling text, report.html's caveat."""
    import importlib

    monkeypatch.setattr(importlib.import_module("gough_design.choose.search"), "FULL_PAIRS", 0)
    p = _walk(12, seed=2)
    text = DEMO_TOML.split("[[segment]]")[0]
    for s in p.segments:
        text += (
            f"[[segment]]\nfrom = {s.start.tolist()}\nto = {s.end.tolist()}\n"
            f"euler_deg = {s.euler_deg.tolist()}\n"
        )
    text += '[[constraint]]\nkind = "leg_length"\nmin = 0.9\nmax = 1.8\n'
    path = tmp_path / "walk.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["choose", str(path), "-o", str(out), "--nodes", "200"]) == 0
    lines = (out / "nodes.csv").read_text().splitlines()
    col = lines[0].split(",").index("conditioning_exact")
    flags = [int(line.split(",")[col]) for line in lines[1:]]
    best = json.loads((out / "best.json").read_text())
    assert flags[best["node"] - 1] == 1 and 0 in flags
    assert "lower bound" in best["sampling"]
    assert "lower bound" in (out / "report.html").read_text()
    capsys.readouterr()
