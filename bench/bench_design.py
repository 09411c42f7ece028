"""Time a full design problem: the issue-3 case.

Six legs on two circles; leg-velocity, leg-length and joint-angle constraints;
a workspace of three segments and two boxes.  Target: under 100 ms at the
default tolerance (1e-6 of the rectangle's diagonal).

Run with ``python3 dev.py bench`` (or ``.venv/bin/python bench/bench_design.py``).
A plain script: it prints figures and asserts nothing.
"""

from __future__ import annotations

import dataclasses
import platform
import statistics
import tomllib

import numpy as np
import shapely
from bench_region import median_time, timings  # the same timing rules in every bench

import gough_design

#: The problem, as a user would write it (keys of docs/format.md).  The bounds
#: are tuned so that every constraint cuts the plane and the answer is neither
#: empty nor the whole rectangle.
DESIGN_TOML = """\
title = "issue 3: six legs, velocity + leg length + joint angle, two boxes, three segments"

[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]

[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]

[[segment]]
from = [-0.3, -0.2, 1.0]
to   = [ 0.3, -0.2, 1.1]

[[segment]]
from = [ 0.3, -0.2, 1.1]
to   = [ 0.3,  0.3, 1.2]
euler_deg = [0, 0, 10]

[[segment]]
from = [ 0.3,  0.3, 1.2]
to   = [-0.3,  0.3, 1.0]
euler_deg = [5, 0, -10]

[[box]]
min = [-0.1, -0.1, 0.9]
max = [ 0.1,  0.1, 1.1]

[[box]]
min = [-0.2, 0.0, 1.2]
max = [ 0.0, 0.2, 1.3]
euler_deg = [0, 0, 15]

[[constraint]]
kind = "leg_velocity"
max = 0.38
velocities = [[0.0, 0.0, 0.4], [0.3, 0.2, 0.0]]

[[constraint]]
kind = "leg_length"
min = 1.1
max = 2.0

[[constraint]]
kind = "joint_angle"
joint = "base"
axis = [0, 0, 1]
max_deg = 57
"""

TARGET_S = 0.100


def describe(region: shapely.Geometry) -> tuple[int, int, int]:
    """Polygons, holes and vertices of a region."""
    parts = list(shapely.get_parts(region))
    holes = sum(len(p.interiors) for p in parts)
    return len(parts), holes, int(shapely.get_num_coordinates(region))


def main() -> None:
    print("bench_design: the issue-3 case")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"shapely {shapely.__version__}, {platform.machine()}"
    )
    problem = gough_design.parse_problem(tomllib.loads(DESIGN_TOML))
    rect = (problem.plane.R1[1] - problem.plane.R1[0]) * (problem.plane.r1[1] - problem.plane.r1[0])
    print(
        f"    {problem.robot.legs} legs, {len(problem.segments)} segments, "
        f"{len(problem.boxes)} boxes, {len(problem.constraints)} constraints"
    )

    try:
        region = gough_design.correct_region(problem)[None]
    except Exception as exc:  # a failure of the package is a finding: say it, exit 1
        print(f"    correct_region FAILED: {type(exc).__name__}: {exc}")
        raise SystemExit(1) from None
    times = timings(lambda: gough_design.correct_region(problem), runs=9)
    t = statistics.median(times)
    parts, holes, verts = describe(region)
    share = region.area / rect
    print(
        f"    correct_region, default tolerance: {t * 1e3:.2f} ms (median of 9 after a warm-up;"
        f" fastest {min(times) * 1e3:.2f} ms)"
    )
    print(
        f"      area {region.area:.6f} = {share:.1%} of the rectangle;"
        f" {parts} polygons, {holes} holes, {verts} vertices"
    )
    sane = "yes" if 0.05 <= share <= 0.80 else "NO: retune the bounds"
    print(f"      non-trivial (5% to 80% of the rectangle): {sane}")
    verdict = "met" if t < TARGET_S else "MISSED"
    print(f"    target under {TARGET_S * 1e3:.0f} ms: {verdict}")

    print("    each constraint alone (same workspace):")
    for c in problem.constraints:
        alone = dataclasses.replace(problem, constraints=(c,))
        tc = median_time(lambda alone=alone: gough_design.correct_region(alone), runs=5)
        r = gough_design.correct_region(alone)[None]
        p, h, v = describe(r)
        print(
            f"      {c.kind:13s} {tc * 1e3:8.2f} ms  area {r.area / rect:6.1%}"
            f"  {p} polygons, {h} holes, {v} vertices"
        )


if __name__ == "__main__":
    main()
