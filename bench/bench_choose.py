"""Timings of ``tightest`` and ``choose`` on the demo problem (targets: 1 s and 5 s).

    PYTHONPATH=src python bench/bench_choose.py

Each is run once to warm caches, then timed as the median of a few runs.
``choose`` is timed as the computation (region, 2000 nodes, every feature,
the check) and separately with the files (figures, report) written.
"""

from __future__ import annotations

import statistics
import tempfile
import time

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


if __name__ == "__main__":
    main()
