"""choose's figures (report.py): the drawn data against the choice's nodes."""

from __future__ import annotations

import numpy as np
import pytest

from gough_design import demo_problem
from gough_design.testing.problems import per_leg_planes


@pytest.mark.slow
def test_choose_maps_show_every_leg_for_per_leg_planes() -> None:
    from gough_design.choose import choose
    from gough_design.report import feature_maps

    c = choose(per_leg_planes(), nodes=60, objective="margin")
    fig = feature_maps(c)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title().startswith("leg ")]
    assert titles == ["leg 1", "leg 2", "leg 3"]
    # One panel per (feature, leg) and one colour bar per feature.
    assert len(fig.axes) == len(c.columns) * 3 + len(c.columns)
    # Leg k's panels place node j at (R1[j, k], r1[j, k]).
    (panel,) = [ax for ax in fig.axes if ax.get_title() == "leg 2"]  # the first feature's row
    offsets = panel.collections[0].get_offsets()
    np.testing.assert_allclose(offsets, np.c_[c.R1[:, 1], c.r1[:, 1]])


def test_choose_maps_image_holds_the_node_values() -> None:
    from gough_design.choose import choose
    from gough_design.report import feature_maps

    c = choose(demo_problem(), nodes=300, objective="margin")
    fig = feature_maps(c)
    ax = fig.axes[0]
    (img,) = ax.images
    data = np.asarray(img.get_array())
    x0, x1, y0, y1 = img.get_extent()
    h = (x1 - x0) / data.shape[1]
    ix = np.floor((c.R1[:, 0] - x0) / h).astype(int)
    iy = np.floor((c.r1[:, 0] - y0) / h).astype(int)
    np.testing.assert_allclose(data[iy, ix], c.columns["margin"])
