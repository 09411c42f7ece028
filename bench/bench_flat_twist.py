"""Time the twist region where the worst leg speed equals the bound on an open set.

Run with ``.venv/bin/python bench/bench_flat_twist.py [--tol 1e-3]``.  A plain script: it
prints figures and asserts nothing.

One leg, one box (turned by 10 degrees about z), a twist ``v = (0, 0, 0.5)`` with
``omega = 20 deg/s`` along the leg's turned platform direction ``w``: ``omega x w = 0``, so
B moves at ``v`` and the leg speed is ``|n . v|``; with the bound ``|v|`` the worst speed
equals the bound wherever the vertical line through ``A' = R1 u - r1 w`` meets the box (an
open set of designs: a flat slack).  Against, in the same run: the same problem with the
bound 1 % higher (the slack negative everywhere) and with the bound 10 % lower (a
boundary curve).  CPU time (the machine is shared) with the load average.  Found by
tests/test_twist_region.py's author (issue 18): the certified contours subdivide the flat
set down to the tolerance (rail18's flat-slack treatment in certify/contour.py is meant
for it).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.spatial.transform import Rotation

from gough_design import correct_region
from gough_design.constraints import LegVelocity
from gough_design.problem import Box, DesignPlane, Problem, Robot


def problem(bound: float) -> Problem:
    robot = Robot.from_angles([0.0], [30.0])
    box = Box([-0.1, -0.1, 0.9], [0.1, 0.1, 1.1], [0.0, 0.0, 10.0])
    w = Rotation.from_euler("xyz", [0, 0, 10.0], degrees=True).as_matrix() @ robot.platform_dirs[0]
    twist = np.array([[0.0, 0.0, 0.5, *(20.0 * w)]])
    c = LegVelocity(bound, twists=twist)
    return Problem(robot, DesignPlane((0.0, 1.0), (0.0, 1.0)), boxes=(box,), constraints=(c,))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tol", type=float, default=1e-3, help="share of the diagonal")
    args = ap.parse_args()
    cases = [
        ("bound 1.01 |v| (no flat set)", 0.505),
        ("bound 0.9 |v|", 0.45),
        ("bound |v| (flat)", 0.5),
    ]
    base = None
    for name, bound in cases:
        p = problem(bound)
        t = time.process_time()
        r = correct_region(p, args.tol * p.plane.diagonal)[None]
        cpu = time.process_time() - t
        base = base or cpu
        print(
            f"{name:30s} cpu {cpu:8.3f} s  x{cpu / base:8.1f}  area {r.area:.6f}  "
            f"load {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    main()
