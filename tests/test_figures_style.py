"""The figures' style: one colour per role and one set of words in every figure."""

from __future__ import annotations

from typing import Any


def test_a_role_has_one_colour_in_every_figure() -> None:
    # The legs, the platform joints and the chosen design: the same colour in the
    # workspace view, the report's robot view and the report's region figure,
    # all from gough_design.figures.style.
    from matplotlib.colors import to_hex

    from gough_design import choose, demo_problem
    from gough_design.figures import style
    from gough_design.figures.workspace import workspace_figure
    from gough_design.report import region_with_nodes, robot_figure

    def colours(fig: Any) -> set[str]:
        out = set()
        for ax in fig.axes:
            for line in ax.get_lines():
                out.add(to_hex(line.get_color()))
                out.add(to_hex(line.get_markerfacecolor()))
            for coll in ax.collections:
                for rgba in (*coll.get_edgecolor(), *coll.get_facecolor()):
                    out.add(to_hex(rgba))
        return out

    p = demo_problem()
    c = choose(p, nodes=40)
    ws = colours(workspace_figure(p, 1.0, 0.5))
    robot = colours(robot_figure(c, {"segment": 1, "lambda": 0.0}))
    region = colours(region_with_nodes(c))
    leg, joint, chosen = (to_hex(x) for x in (style.LEG, style.PLATFORM_JOINT, style.CHOSEN))
    assert {leg, joint} <= ws and {leg, joint} <= robot, (ws, robot)
    assert chosen in region and to_hex(style.NODE) in region, region


def test_the_plane_has_the_same_labels_and_margin_in_every_figure() -> None:
    # The region figure, the levels figure and the report's maps label and frame
    # the design plane alike (the words written here, the 3 % margin computed here).
    from gough_design import choose, demo_problem
    from gough_design.figures.levels import levels_figure
    from gough_design.figures.region import figure
    from gough_design.report import region_with_nodes

    p = demo_problem()
    c = choose(p, nodes=40)
    x0, y0, x1, y1 = p.plane.bounds
    limits = (
        (x0 - 0.03 * (x1 - x0), x1 + 0.03 * (x1 - x0)),
        (y0 - 0.03 * (y1 - y0), y1 + 0.03 * (y1 - y0)),
    )
    for fig in (
        figure(p, units="mm"),
        levels_figure(p, 1, [0.32, 0.4], units="mm", tolerance=1e-3),
        region_with_nodes(c, units="mm"),
    ):
        ax = fig.axes[0]
        assert ax.get_xlabel() == "R1 (base joint radius, mm)"
        assert ax.get_ylabel() == "r1 (platform joint radius, mm)"
        assert (ax.get_xlim(), ax.get_ylim()) == limits


def test_the_reports_legend_shows_the_region_as_drawn() -> None:
    # One constraint: the region figure draws no legend of its own, and the
    # report's legend adds the region's swatch: it is the colour the region's
    # patch is drawn in, face and edge.
    from matplotlib.colors import to_hex

    from gough_design import choose, demo_problem
    from gough_design.report import region_with_nodes

    fig = region_with_nodes(choose(demo_problem(), nodes=40))
    (drawn,) = [p for p in fig.axes[0].patches if p.get_gid() == "correct-region"]
    (swatch,) = [h for h in fig.legends[0].legend_handles if h.get_label() == "correct region"]
    assert to_hex(swatch.get_facecolor()) == to_hex(drawn.get_facecolor())
    assert to_hex(swatch.get_edgecolor()) == to_hex(drawn.get_edgecolor())
