"""The problem's ``units`` key, the report an engineer would send, the figures.

Truths: the units are the file's (or the option's) string, said wherever a
length is; the report's slack comes from the check record written by
``check`` (a leg speed found here by dense sampling, independently); a
constraint whose region holds the whole rectangle cannot bind; a figure
drawn into a given Axes is in those Axes.
"""

from __future__ import annotations

import dataclasses
import html
import json
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from gough_design import (
    LegLength,
    ProblemError,
    check,
    choose,
    correct_region,
    demo_problem,
    parse_problem,
    region_figure,
)
from gough_design.cli import main
from gough_design.demo import DEMO_TOML
from gough_design.report import pose_words, sig, slack_rows, write_choice

# --- the units key ------------------------------------------------------------------


def with_units(units: object) -> dict[str, object]:
    import tomllib

    data = tomllib.loads(DEMO_TOML)
    data["units"] = units
    return data


def test_units_key_is_read_and_defaults_to_none_said() -> None:
    assert parse_problem(with_units("mm")).units == "mm"
    assert demo_problem().units == ""


@pytest.mark.parametrize("bad", [3, ["mm"], "a" * 17, "milli\nmetres", " mm", "mm\t"])
def test_bad_units_name_the_key(bad: object) -> None:
    with pytest.raises(ProblemError) as info:
        parse_problem(with_units(bad))
    assert info.value.key == "units"


def demo_file(tmp_path: Path, units: str | None = "mm") -> Path:
    path = tmp_path / "demo.toml"
    head = f'units = "{units}"\n' if units else ""
    path.write_text(head + DEMO_TOML, encoding="utf-8")
    return path


def test_check_says_the_files_units_and_the_option_overrides(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = demo_file(tmp_path)
    assert main(["check", str(path), "--R1", "1.8", "--r1", "0.3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] == "mm"
    assert main(["check", str(path), "--R1", "1.8", "--r1", "0.3", "--units", "m"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("design R1 = 1.8 m, r1 = 0.3 m: feasible")
    assert out.rstrip().endswith("lengths in m, speeds in m/s, angles in degrees")
    # Without a unit anywhere: no units field, no unit words.
    plain = demo_file(tmp_path, None)
    assert main(["check", str(plain), "--R1", "1.8", "--r1", "0.3", "--json"]) == 0
    assert "units" not in json.loads(capsys.readouterr().out)


def test_check_units_option_is_validated(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = demo_file(tmp_path)
    assert main(["check", str(path), "--R1", "1", "--r1", "1", "--units", "x" * 40]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--units" in err and "Traceback" not in err


def test_region_geojson_carries_the_units(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = demo_file(tmp_path)
    out = tmp_path / "r.geojson"
    assert main(["region", str(path), "-o", str(out)]) == 0
    assert "mm²" in capsys.readouterr().err
    feature = json.loads(out.read_text())["features"][0]
    assert feature["properties"]["units"] == "mm"


# --- the report's words ---------------------------------------------------------------


def test_sig_reads_as_a_designer_writes() -> None:
    assert [sig(v) for v in (0.719995, 48.137, 0.036, 1173.49, 0.0, -0.25)] == [
        "0.72",
        "48.1",
        "0.036",
        "1173",
        "0",
        "-0.25",
    ]


def test_slack_rows_of_the_demo_against_a_dense_sampling() -> None:
    """The leg speed's share of its limit: the record's speed, which dense sampling of
    the demo's segments and velocities (written here) confirms to 1e-6."""
    p = demo_problem()
    R1, r1 = 1.8, 0.3
    (row,) = slack_rows(p, check(p, R1, r1), "m")
    worst = 0.0
    for seg in p.segments:
        lam = np.linspace(0.0, 1.0, 4001)[:, None]
        C = seg.start + lam * (seg.end - seg.start)
        for u, v in zip(p.robot.base_dirs, p.robot.platform_dirs, strict=True):
            leg = C + (seg.rotation @ (r1 * v)) - R1 * u
            n = leg / np.linalg.norm(leg, axis=1, keepdims=True)
            for V in p.constraints[0].velocities:
                worst = max(worst, float(np.abs(n @ V).max()))
    used = float(row["used"].rstrip(" %"))
    assert used == pytest.approx(100 * worst / 0.32, abs=0.06)  # one decimal shown
    assert row["limit"] == "max 0.32 m/s" and row["ok"] == "yes"
    assert row["worst"].endswith(" m/s") and row["spare"].endswith(" m/s")
    assert "segment" in row["where"] and "lambda" not in row["where"]


def test_pose_words_name_the_move() -> None:
    assert pose_words({"segment": 285, "lambda": 1.0, "name": "cue 285"}) == (
        "cue 285 (segment 285), at its end"
    )
    assert pose_words({"segment": 3, "lambda": 0.0}) == "segment 3, at its start"


@pytest.mark.slow
def test_report_and_best_json_of_a_choice(tmp_path: Path) -> None:
    p = dataclasses.replace(demo_problem(), units="m")
    c = choose(p, nodes=80)
    long_text = DEMO_TOML + "\n".join(f"# line {k}" for k in range(500))
    warning = "gough-design: warning: the chosen design's margin is the rectangle's"
    names = write_choice(
        c, str(tmp_path), long_text, warnings=[warning], command="gough-design choose x -o y"
    )
    assert "report.html" in names and "best.json" in names
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    text = html.unescape(re.sub(r"<[^>]+>", " ", re.sub(r"data:image/png;base64,[^\"]+", "", page)))
    assert "Feasible: yes" in re.sub(r"\s+", " ", text)
    assert "the chosen design's margin is the rectangle's" in text
    assert "gough-design choose x -o y" in text and "gough-design 0.1.0" in text
    assert "distance in the design plane" in text
    assert " m/s" in text and "% " in text  # each bound's share of its limit, with units
    assert "ratio_1" not in text and "True" not in text
    assert "<details>" in page and "more lines, not shown" in text
    assert "# line 499" not in text  # cut: the file's tail is not pasted
    best = json.loads((tmp_path / "best.json").read_text(encoding="utf-8"))
    assert best["units"] == "m"
    assert best["warnings"] == ["the chosen design's margin is the rectangle's"]
    assert set(best["made"]) == {"date", "version", "command"}
    assert best["made"]["command"] == "gough-design choose x -o y"
    assert best["caveats"] and best["design"] == c.design(c.best)


# --- the figures ----------------------------------------------------------------------


def test_region_figure_draws_into_a_given_axes() -> None:
    p = demo_problem()
    regions = correct_region(p)
    fig = Figure()
    left, right = fig.subplots(1, 2)
    assert region_figure(p, regions=regions, ax=right) is fig
    assert not left.patches and right.patches
    # The region's outline is drawn: its vertices lie on the region's boundary.
    drawn = np.vstack([patch.get_path().vertices for patch in right.patches])
    boundary = regions[None].boundary
    import shapely

    near = shapely.distance(shapely.points(drawn), boundary) < 1e-6
    assert near.mean() > 0.3


def test_a_constraint_that_holds_everywhere_says_it_does_not_bind() -> None:
    """A leg length range wider than any leg of the rectangle (lengths below 4.5 here)
    holds at every design: its legend entry says it does not bind; the speed binds."""
    p = demo_problem()
    loose = LegLength(min=0.001, max=100.0)
    p = dataclasses.replace(p, constraints=(*p.constraints, loose))
    assert check(p, 2.0, 2.0)["constraints"][1]["ok"] and check(p, 0, 0)["constraints"][1]["ok"]
    fig = region_figure(p)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("leg length") and t.endswith("(does not bind)") for t in labels)
    assert any(t.startswith("leg velocity") and "does not bind" not in t for t in labels)


def test_conics_beyond_the_limit_are_thinned_and_counted(monkeypatch: pytest.MonkeyPatch) -> None:
    from gough_design.figures import region as plotting

    p = demo_problem()
    regions = correct_region(p)
    every = plotting.figure(p, regions=regions, conics=True)
    (all_lines,) = [c for c in every.axes[0].collections if c.get_gid() == "conics"]
    monkeypatch.setattr(plotting, "MAX_CONICS", 1)
    fig = plotting.figure(p, regions=regions, conics=True)
    (lines,) = [c for c in fig.axes[0].collections if c.get_gid() == "conics"]
    assert 0 < len(lines.get_segments()) < len(all_lines.get_segments())
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    (label,) = [t for t in labels if t.startswith("curves of the algorithm")]
    assert re.search(r"\(\d+ of \d+ drawn: those along the region's boundary\)", label)


@pytest.mark.slow
def test_tightest_says_the_units(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = demo_file(tmp_path)
    assert main(["tightest", str(path), "--constraint", "1"]) == 0
    first, second = capsys.readouterr().out.splitlines()[:2]
    assert re.fullmatch(r"constraint 1 \(leg_velocity\): smallest maximum [\d.]+ mm/s", first)
    assert re.fullmatch(r"  attained at R1 = [\d.]+ mm, r1 = [\d.]+ mm", second)
    assert main(["tightest", str(path), "--constraint", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] == "mm"


def test_verify_and_pave_say_the_units(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = demo_file(tmp_path)
    assert main(["verify", str(path), "--R1", "1.8", "--r1", "0.3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("design R1 = 1.8 mm, r1 = 0.3 mm: feasible")
    assert out.rstrip().endswith("lengths in mm, speeds in mm/s, angles in degrees")
    assert main(["verify", str(path), "--R1", "1.8", "--r1", "0.3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"] == "mm"
    assert main(["pave", str(path), "--eps", "0.1", "-o", str(tmp_path / "p.geojson")]) == 0
    assert re.search(r"inner [\d.]+ mm² \(", capsys.readouterr().err)
