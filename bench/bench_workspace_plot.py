"""Timings of ``plot --workspace``: the pocket example and a 10^4-segment path.

    PYTHONPATH=src python bench/bench_workspace_plot.py

The figure is built and rendered to PNG in memory (what ``save_figure``
writes); the design is given, so no region is computed.  Medians of a few
runs after a warm-up.  A plain script: it prints figures and asserts nothing.
"""

from __future__ import annotations

import io
import statistics
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from gough_design import Segment, demo_problem, load_problem  # noqa: E402
from gough_design.figures.workspace import workspace_figure  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def median_time(run, repeat: int = 3) -> float:
    run()
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def render(problem, R1, r1) -> int:
    buffer = io.BytesIO()
    workspace_figure(problem, R1, r1, units="mm").savefig(buffer, format="png")
    return len(buffer.getvalue())


def main() -> None:
    import dataclasses

    pocket = load_problem(ROOT / "docs/examples/pocket.toml")
    t = median_time(lambda: render(pocket, 800.0, 400.0))
    print(f"pocket.toml, {len(pocket.segments)} segments: {t:.3f} s")
    rng = np.random.default_rng(1)
    n = 10_000
    pts = np.cumsum(rng.normal(scale=0.01, size=(n + 1, 3)), axis=0) + [0, 0, 1.0]
    speeds = rng.uniform(0.1, 0.5, size=n)
    like = Segment([0, 0, 1], [0, 0, 1])
    segs = Segment.batch(pts[:-1], pts[1:], like, None, speeds)
    long = dataclasses.replace(demo_problem(), segments=segs, boxes=())
    t = median_time(lambda: render(long, 1.8, 0.3))
    print(f"random walk, {n} segments: {t:.3f} s")


if __name__ == "__main__":
    main()
