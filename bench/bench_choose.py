"""Timings of ``tightest`` and ``choose`` on the demo problem (targets: 1 s and 5 s).

    PYTHONPATH=src python bench/bench_choose.py [--pocket]

``--pocket`` also times ``choose`` on docs/examples/pocket.toml (356 moves,
3916 sampled poses, 3539 of them distinct) and its sampled features with
and without the shortcuts (equal poses once, the eigenvalue screen), in the
same process (CPU and wall time: the machine is shared).

Each is run once to warm caches, then timed as the median of a few runs.
``choose`` is timed as the computation (region, 2000 nodes, every feature,
the check) and separately with the files (figures, report) written.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from gough_design import demo_problem  # noqa: E402
from gough_design.choose import choose  # noqa: E402
from gough_design.choose_settings import ChooseSettings  # noqa: E402
from gough_design.report import write_choice  # noqa: E402
from gough_design.tightest import tightest  # noqa: E402


def median_time(run, repeat: int = 5) -> float:
    run()
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main() -> None:
    p = demo_problem()
    settings = ChooseSettings(leg_length_error=1e-3, wrenches=[[0, 0, -100, 0, 0, 0]])
    t = median_time(lambda: tightest(p, 1))
    print(f"tightest demo constraint 1: {t:.3f} s (target 1 s)")
    c = choose(p, 2000, settings=settings)
    t = median_time(lambda: choose(p, 2000, settings=settings), repeat=3)
    print(f"choose demo, {len(c.R1)} nodes, computation: {t:.3f} s (target 5 s)")
    with tempfile.TemporaryDirectory() as d:
        t = median_time(
            lambda: write_choice(choose(p, 2000, settings=settings), d, "demo"), repeat=3
        )
    print(f"choose demo, {len(c.R1)} nodes, with figures and report: {t:.3f} s")
    if "--pocket" in sys.argv:
        pocket()


def pocket() -> None:
    from gough_design.choose import design_nodes
    from gough_design.features import sampled_features
    from gough_design.load import load_problem
    from gough_design.region import correct_region

    path = Path(__file__).resolve().parent.parent / "docs" / "examples" / "pocket.toml"
    p = load_problem(path)
    print(f"load average {os.getloadavg()[0]:.1f}")
    cpu, wall = time.process_time(), time.perf_counter()
    c = choose(p, 2000)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    print(f"choose pocket, {len(c.R1)} nodes: {wall:.1f} s wall, {cpu:.1f} s CPU")
    pts = design_nodes(correct_region(p)[None], 2000)[::7]
    for fast in (False, True, False, True):
        cpu, wall = time.process_time(), time.perf_counter()
        sampled_features(p, pts[:, 0], pts[:, 1], dedupe=fast, screen=fast)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        what = "distinct poses, screened" if fast else "every pose, an SVD each"
        print(f"  sampled features, {len(pts)} nodes, {what}: {wall:.2f} s, {cpu:.2f} s CPU")
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
