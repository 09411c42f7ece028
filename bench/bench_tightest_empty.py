"""``tightest`` where the other constraints leave no design (issue 16, item 7).

    PYTHONPATH=src python bench/bench_tightest_empty.py

The problem is docs/examples/pocket.toml (356 moves) with the joint angle
bounded at 5 degrees: no design meets it and the leg lengths, so
``tightest --constraint 1`` (the leg speed) has no answer but "no design".
It used to evaluate the leg speed on its 64 x 64 grid of designs over every
move before it looked at the other constraints' region, and then stopped
with exit status 2 (25-30 s in the audit).  It now computes that region
first.  Printed, in the same process (CPU time, the machine is shared, and
wall time): the answer as it is now, the region of the others alone, and the
grid evaluation the old path began with, as the baseline.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from gough_design import JointAngle, load_problem
from gough_design.features import WorstCase
from gough_design.region import region_of_plane
from gough_design.tightest import tightest

POCKET = Path(__file__).resolve().parent.parent / "docs" / "examples" / "pocket.toml"


def timed(run):  # type: ignore[no-untyped-def]
    wall, cpu = time.perf_counter(), time.process_time()
    value = run()
    return value, time.process_time() - cpu, time.perf_counter() - wall


def main() -> None:
    p = load_problem(POCKET)
    angle = next(c for c in p.constraints if isinstance(c, JointAngle))
    tight = dataclasses.replace(angle, max_deg=5.0)
    p = dataclasses.replace(p, constraints=tuple(tight if c is angle else c for c in p.constraints))
    print(f"pocket.toml, joint angle <= 5 deg: {len(p.segments)} segments")

    answer, cpu, wall = timed(lambda: tightest(p, 1))
    assert answer["bound"] is None, answer
    print(f"  tightest --constraint 1 (no design): {cpu:.2f} s CPU, {wall:.2f} s wall")

    rest = dataclasses.replace(p, constraints=p.constraints[1:])
    region, cpu_r, wall_r = timed(lambda: region_of_plane(rest, None, 1e-7 * p.plane.diagonal))
    assert region.is_empty
    print(f"  the others' region alone:             {cpu_r:.2f} s CPU, {wall_r:.2f} s wall")

    def grid() -> np.ndarray:
        x0, y0, x1, y1 = p.plane.bounds
        gx, gy = np.meshgrid(np.linspace(x0, x1, 64), np.linspace(y0, y1, 64))
        R1 = np.repeat(gx.ravel()[:, None], p.robot.legs, axis=1)
        r1 = np.repeat(gy.ravel()[:, None], p.robot.legs, axis=1)
        target = WorstCase(p.constraints[0], p)
        checks = [WorstCase(d, p) for d in p.constraints[1:]]
        values = target.values(R1, r1)
        for w in checks:
            w.ratios(R1, r1)
        return values

    _, cpu_g, wall_g = timed(grid)
    print(
        f"  baseline, the old path's first step (the 64 x 64 grid): {cpu_g:.2f} s CPU, "
        f"{wall_g:.2f} s wall; x{cpu_g / cpu:.1f} the whole answer now (CPU)"
    )


if __name__ == "__main__":
    main()
