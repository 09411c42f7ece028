"""The figures and the HTML page of ``gough-design choose`` (I/O edge of the package).

Every figure is a bare :class:`matplotlib.figure.Figure` (no pyplot, no
window).  The page embeds every figure as a base64 PNG, so it opens offline.
"""

from __future__ import annotations

import base64
import html
import io
import json
from typing import Any

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch
from numpy.typing import NDArray

from .choose import Choice, choice_summary, pose_text
from .plotting import figure as region_figure
from .plotting import region_path

__all__ = [
    "feature_map",
    "feature_maps",
    "html_report",
    "pareto_figure",
    "region_with_nodes",
    "robot_figure",
    "write_choice",
]

Array = NDArray[np.float64]

_UNITS = {
    "margin": "plane units",
    "stroke": "length units",
    "base_radius": "length units",
    "platform_radius": "length units",
    "conditioning": "condition number",
    "accuracy": "length units",
    "force": "force units",
}


_LOG = frozenset({"conditioning", "accuracy", "force"})


def _label(name: str) -> str:
    unit = _UNITS.get(name, "ratio to the bound" if name.startswith("ratio_") else "")
    return f"{name} ({unit})" if unit else name


def _frame(ax: Any, choice: Choice, key: int | None) -> None:
    x0, y0, x1, y1 = choice.problem.plane.bounds
    ax.add_patch(
        PathPatch(
            region_path(choice.regions[key]), facecolor="none", edgecolor="0.2", linewidth=0.8
        )
    )
    mx, my = 0.03 * (x1 - x0), 0.03 * (y1 - y0)
    ax.set_xlim(x0 - mx, x1 + mx)
    ax.set_ylim(y0 - my, y1 + my)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("R1 (base joint radius)")
    ax.set_ylabel("r1 (platform joint radius)")


def _chosen(ax: Any, x: float, y: float) -> None:
    ax.plot(
        [x],
        [y],
        marker="*",
        markersize=16,
        color="#D55E00",
        markeredgecolor="black",
        linestyle="none",
        label="chosen design",
        zorder=5,
    )


def feature_map(choice: Choice, name: str, ax: Any | None = None) -> Figure:
    """One feature as a map over the region: a colour per node, the chosen design starred.

    With ``ax``, drawn there (a panel of :func:`feature_maps`).
    """
    fig = Figure(figsize=(6.0, 5.2), layout="constrained") if ax is None else ax.figure
    if ax is None:
        ax = fig.add_subplot()
    leg = 0
    key = None if choice.shared else 1
    values = choice.columns[name]
    shown = np.where(np.isfinite(values), values, np.nan)
    finite = shown[np.isfinite(shown)]
    # Near a singularity these features blow up: a log scale keeps the rest readable.
    log = name in _LOG and finite.size and finite.min() > 0 and finite.max() > 10 * finite.min()
    norm = LogNorm(finite.min(), finite.max()) if log else None
    sc = ax.scatter(
        choice.R1[:, leg],
        choice.r1[:, leg],
        c=shown,
        s=6,
        cmap="viridis",
        marker="s",
        linewidths=0,
        rasterized=True,
        norm=norm,
    )
    _frame(ax, choice, key)
    _chosen(ax, choice.R1[choice.best, leg], choice.r1[choice.best, leg])
    fig.colorbar(sc, ax=ax, label=_label(name), shrink=0.85)
    ax.set_title(name + ("" if choice.shared else " (leg 1's plane)"), fontsize=10)
    return fig


def feature_maps(choice: Choice) -> Figure:
    """Every feature as a map over the region, one panel each, in one figure."""
    names = list(choice.columns)
    ncols = 2
    nrows = -(-len(names) // ncols)
    fig = Figure(figsize=(11.0, 4.4 * nrows), layout="constrained")
    for j, name in enumerate(names):
        feature_map(choice, name, fig.add_subplot(nrows, ncols, j + 1))
    fig.axes[0].legend(loc="upper left", fontsize=8)
    return fig


def region_with_nodes(choice: Choice) -> Figure:
    """The design region (plotting's figure, every constraint outlined), nodes, the choice."""
    fig = region_figure(choice.problem, regions=choice.regions)
    for k, ax in enumerate(fig.axes):
        leg = 0 if choice.shared else k
        ax.plot(
            choice.R1[:, leg], choice.r1[:, leg], ".", markersize=1.2, color="#0072B2", zorder=3.5
        )
        _chosen(ax, choice.R1[choice.best, leg], choice.r1[choice.best, leg])
    return fig


def pareto_figure(choice: Choice, a: str, b: str) -> Figure:
    """Two features of every node, the Pareto front joined, the chosen node starred."""
    from .choose import Sense, _scaled, pareto_front

    fig = Figure(figsize=(6.0, 4.6), layout="constrained")
    ax = fig.add_subplot()
    x, y = choice.columns[a], choice.columns[b]
    senses = dict(zip(choice.objective.features, choice.objective.senses, strict=False))
    sa = senses.get(a, Sense.MAX if a == "margin" else Sense.MIN)
    sb = senses.get(b, Sense.MAX if b == "margin" else Sense.MIN)
    front = pareto_front(_scaled(x, sa), _scaled(y, sb))
    ax.plot(x, y, ".", color="0.6", markersize=3, label="nodes")
    ax.plot(x[front], y[front], "-o", color="#0072B2", markersize=3, label="Pareto front")
    _chosen(ax, x[choice.best], y[choice.best])
    ax.set_xlabel(_label(a) + (" (larger is better)" if sa is Sense.MAX else ""))
    ax.set_ylabel(_label(b) + (" (larger is better)" if sb is Sense.MAX else ""))
    for name, values, set_scale in ((a, x, ax.set_xscale), (b, y, ax.set_yscale)):
        finite = values[np.isfinite(values)]
        if name in _LOG and finite.size and finite.min() > 0 and finite.max() > 10 * finite.min():
            set_scale("log")
    ax.legend(fontsize=8)
    ax.set_title(f"{a} against {b}", fontsize=11)
    return fig


def robot_figure(choice: Choice, pose: dict[str, Any]) -> Figure:
    """The chosen robot in 3D at one pose: base and platform joints, the legs."""
    p = choice.problem
    k = choice.best
    R1, r1 = choice.R1[k], choice.r1[k]
    if "segment" in pose:
        seg = p.segments[pose["segment"] - 1]
        C = seg.start + pose["lambda"] * (seg.end - seg.start)
        Rot = seg.rotation
    else:
        box = p.boxes[pose["box"] - 1]
        C = np.asarray(pose["point"], float)
        Rot = box.rotation
    A = R1[:, None] * p.robot.base_dirs
    B = C + (Rot @ (r1[:, None] * p.robot.platform_dirs).T).T
    fig = Figure(figsize=(6.0, 5.4), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for ring, colour, name in (
        (A, "0.3", "base joints A_i"),
        (B, "#D55E00", "platform joints B_i"),
    ):
        closed = np.vstack([ring, ring[:1]])
        ax.plot(*closed.T, color=colour, linewidth=1.2)
        ax.scatter(*ring.T, color=colour, s=20, label=name)
    for i in range(len(A)):
        ax.plot(*np.stack([A[i], B[i]]).T, color="#0072B2", linewidth=2.2)
        ax.text(*((A[i] + B[i]) / 2), str(i + 1), fontsize=8)
    for seg in p.segments:
        ax.plot(*np.stack([seg.start, seg.end]).T, color="#009E73", linestyle="--", linewidth=1)
    ax.scatter(*C, color="black", marker="x", s=30, label="platform centre C")
    pts = np.vstack([A, B, C[None]])
    centre = (pts.max(0) + pts.min(0)) / 2
    half = (pts.max(0) - pts.min(0)).max() / 2 or 1.0
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"chosen robot at its worst-conditioned pose: {pose_text(pose)}", fontsize=10)
    return fig


def png(fig: Figure) -> bytes:
    """A figure as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    return buffer.getvalue()


def _num(v: float | None) -> str:
    return "infinite (singular)" if v is None else f"{v:.6g}"


def html_report(choice: Choice, figures: dict[str, bytes], problem_text: str) -> str:
    """One self-contained page: problem, region, maps, the chosen design, the robot."""
    summary = choice_summary(choice)
    esc = html.escape

    def img(name: str) -> str:
        data = base64.b64encode(figures[name]).decode("ascii")
        return f'<figure><img alt="{esc(name)}" src="data:image/png;base64,{data}"></figure>'

    rows = "".join(
        f"<tr><th>{esc(k)}</th><td>{_num(v)}</td><td>{esc(pose_text(summary['poses'][k]))}"
        f"</td></tr>"
        if k in summary["poses"]
        else f"<tr><th>{esc(k)}</th><td>{_num(v)}</td><td>exact, whole workspace</td></tr>"
        for k, v in summary["features"].items()
    )
    check_rows = "".join(
        f"<tr><th>{esc(r['kind'])}</th><td>{'ok' if r['ok'] else 'VIOLATED'}</td>"
        f"<td><code>{esc(json.dumps({k: v for k, v in r.items() if k not in ('kind', 'ok')}))}"
        f"</code></td></tr>"
        for r in choice.check["constraints"]
    )
    maps = img("maps").replace("<figure>", "<figure style='width:98%'>")
    area = sum(g.area for g in choice.regions.values())
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>gough-design choose: {esc(choice.problem.title or 'design')}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
        "img{max-width:100%}figure{display:inline-block;margin:0.3em;width:48%}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;"
        "text-align:left;font-size:0.9em}pre{background:#f6f6f6;padding:0.6em;overflow:auto}"
        "</style></head><body>",
        f"<h1>Design choice: {esc(choice.problem.title or 'problem')}</h1>",
        f"<p>{len(choice.R1)} nodes of a grid inside the design region (area {area:.4g}); "
        f"objective: <b>{esc(choice.objective.describe())}</b>. Sampled features: "
        f"{esc(choice.sampling)}; their value is the worst at the sampled poses, at the pose "
        "named.</p>",
        "<h2>Chosen design</h2>",
        f"<p><code>{esc(json.dumps(summary['design']))}</code> (node {summary['node']})</p>",
        f"<table><tr><th>feature</th><th>value</th><th>where</th></tr>{rows}</table>",
        "<h3>Its check (exact, whole workspace)</h3>",
        f"<p>feasible: <b>{choice.check['feasible']}</b></p>",
        f"<table><tr><th>constraint</th><th>verdict</th><th>worst case</th></tr>{check_rows}"
        "</table>",
        "<h2>Region and robot</h2>",
        img("region"),
        img("robot"),
        "<h2>Pareto front</h2>",
        img("pareto"),
        "<h2>Feature maps</h2>",
        maps,
        "<h2>Problem</h2>",
        f"<pre>{esc(problem_text)}</pre>",
        "</body></html>",
    ]
    return "\n".join(parts)


def write_choice(choice: Choice, directory: str, problem_text: str) -> list[str]:
    """Write nodes.csv, best.json, the figures and report.html into ``directory``.

    Everything is rendered in memory first; each file is written atomically.
    Returns the names written.
    """
    import csv
    from pathlib import Path

    from .choose import nodes_table
    from .output import atomic_write_bytes, ensure_directory, json_text

    figures: dict[str, bytes] = {}
    figures["region"] = png(region_with_nodes(choice))
    worst_pose = next(iter(choice.poses.values()))[choice.best] if choice.poses else None
    if worst_pose is None:
        worst_pose = (
            {"segment": 1, "lambda": 0.0}
            if choice.problem.segments
            else {"box": 1, "point": choice.problem.boxes[0].lo.tolist()}
        )
    figures["robot"] = png(robot_figure(choice, worst_pose))
    if choice.objective.kind == "pareto":
        a, b = choice.objective.features
    else:
        a = choice.objective.features[0]
        b = "margin" if a != "margin" else "stroke"
    figures["pareto"] = png(pareto_figure(choice, a, b))
    figures["maps"] = png(feature_maps(choice))
    head, rows = nodes_table(choice)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(head)
    writer.writerows([[f"{v:.10g}" if isinstance(v, float) else v for v in r] for r in rows])
    page = html_report(choice, figures, problem_text)
    out = ensure_directory(directory)
    files = {
        "nodes.csv": buffer.getvalue().encode("utf-8"),
        "best.json": json_text(choice_summary(choice)).encode("utf-8"),
        "report.html": page.encode("utf-8"),
    }
    files.update({f"{name}.png": data for name, data in figures.items()})
    for name, data in files.items():
        atomic_write_bytes(Path(out) / name, data)
    return list(files)
