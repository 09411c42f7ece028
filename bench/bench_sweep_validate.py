"""What loading every grid point before a sweep starts costs (``sweep.validate``).

    PYTHONPATH=src python bench/bench_sweep_validate.py

Two sweeps: bench_sweep.py's 100-point sweep of the demo (three segments),
and a 2,000-move CSV random walk swept over 5 base half spacings x 4 length
bounds (20 points).  Printed, in CPU seconds of this process: ``validate``
per grid point (the moves of the tables no axis changes read once, the
``memo``), the same loading without the memo (every grid point reads its
trajectory file again: the baseline), and one grid point's region, so that
the share validation adds to a sweep is read off; and the load average.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from bench_sweep import SWEEP as DEMO_SWEEP

from gough_design.region import correct_region
from gough_design.sweep import read_sweep, validate

WALK_SWEEP = """
[robot]
base_pairs = {centres_deg = [0, 120, 240], half_spacing_deg = 15}
platform_pairs = {centres_deg = [60, 180, 300], half_spacing_deg = 10}
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
[[trajectory]]
file = "walk.csv"
origin = [0, 0, 1.0]
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.0
[[sweep]]
key = "robot.base_pairs.half_spacing_deg"
values = [5, 8, 12, 15, 20]
[[sweep]]
key = "constraint.1.max"
from = 1.8
to = 2.1
steps = 4
"""


def _walk(path: Path, moves: int) -> None:
    rng = np.random.default_rng(3)
    p = np.cumsum(rng.normal(0, 0.004, (moves + 1, 3)), axis=0).clip(-0.2, 0.2)
    rows = "\n".join(f"{x:.5f},{y:.5f},{z:.5f},0.05" for x, y, z in p)
    path.write_text("x,y,z,speed\n" + rows + "\n")


def _cpu(f: Callable[[], object]) -> float:
    started = time.process_time()
    f()
    return time.process_time() - started


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        _walk(Path(d, "walk.csv"), 2000)
        for name, text in (("demo, 100 points", DEMO_SWEEP), ("2,000-move walk", WALK_SWEEP)):
            path = Path(d, "sweep.toml")
            path.write_text(text)
            sweep = read_sweep(path)
            n = sweep.size
            memo = _cpu(lambda s=sweep: validate(s)) / n
            plain = _cpu(lambda s=sweep, n=n: [s.problem(k) for k in range(n)]) / n
            region = _cpu(lambda s=sweep, n=n: correct_region(s.problem(n // 2)))
            print(
                f"{name}: validate {memo * 1e3:.2f} ms CPU a grid point "
                f"(without the memo {plain * 1e3:.2f} ms: {plain / memo:.1f}x); "
                f"one grid point's region {region:.3f} s: validation adds "
                f"{100 * memo / region:.2f} % of the sweep's CPU"
            )
    print(f"load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
