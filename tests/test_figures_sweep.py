"""The sweep's figure (figures/sweep.py): the drawn panels and curves against the slices given."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import shapely
from test_sweep import SWEEP

from gough_design.figures.sweep import sweep_figure
from gough_design.sweep import read_sweep


def _slices() -> dict[int, dict[str, Any]]:
    # Grid point k of the 2 x 2 grid: a box of its own size, its best node inside.
    out: dict[int, dict[str, Any]] = {}
    for k in range(4):
        region = shapely.box(0.2, 0.1, 0.6 + 0.3 * k, 0.5 + 0.2 * k)
        x, y = 0.3 + 0.1 * k, 0.2 + 0.05 * k
        out[k] = {
            "planes": [
                {
                    "leg": None,
                    "wkb": shapely.to_wkb(region, hex=True),
                    "area": region.area,
                    "empty": False,
                    "R1": x,
                    "r1": y,
                    "margin": 0.01 * (k + 1),
                }
            ]
        }
    return out


def test_panels_and_curves_are_the_slices(tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP, encoding="utf-8")
    sweep = read_sweep(path)
    slices = _slices()
    read: list[int] = []

    def read_slice(k: int) -> dict[str, Any]:
        read.append(k)
        return slices[k]

    # The best grid point is 1: spacing's first value, the bound's second (strides 2, 1).
    fig = sweep_figure(sweep, read_slice, {"index": 1})
    panels = [ax for ax in fig.axes if ax.patches]
    assert len(panels) == 4
    for ax, k in zip(panels, [0, 2, 1, 3], strict=True):  # rows: the bound; columns: spacing
        (patch,) = ax.patches
        region = shapely.from_wkb(bytes.fromhex(slices[k]["planes"][0]["wkb"]))
        drawn = shapely.Polygon(patch.get_path().vertices[:-1])
        assert drawn.symmetric_difference(region).area < 1e-12
        node = slices[k]["planes"][0]
        dots = [line for line in ax.get_lines() if line.get_marker() == "."]
        assert [(d.get_xdata()[0], d.get_ydata()[0]) for d in dots] == [(node["R1"], node["r1"])]
        stars = [line for line in ax.get_lines() if line.get_marker() == "*"]
        assert len(stars) == (1 if k == 1 else 0)
        assert ("(best: star)" in ax.get_title()) == (k == 1)
    # The curves through the best point: spacing varies at the bound's second value
    # (grid points 1 and 3), the bound at spacing's first (grid points 0 and 1).
    curves = [ax for ax in fig.axes if not ax.patches and ax.get_ylabel() == "area"]
    for ax, through in zip(curves, ([1, 3], [0, 1]), strict=True):
        (area,) = [line for line in ax.get_lines() if line.get_label() == "area"]
        want = [slices[k]["planes"][0]["area"] for k in through]
        np.testing.assert_allclose(area.get_ydata(), want, rtol=1e-12)
    assert sorted(set(read)) == [0, 1, 2, 3]


def test_a_singular_grid_point_says_so_in_its_title(tmp_path: Path) -> None:
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP, encoding="utf-8")
    slices = _slices()
    fig = sweep_figure(read_sweep(path), slices.__getitem__, {"index": 1, "singular": [3]})
    titles = {ax.get_title() for ax in fig.axes if ax.patches}
    assert [t for t in titles if "singular robot" in t] == [
        "robot.base_pairs.half_spacing_deg = 22\nconstraint.1.max = 0.36 (singular robot)"
    ]
