"""Time to read paths: G-code parsing, and loading many segments (TOML or a trajectory).

Run: ``PYTHONPATH=src python bench/bench_load.py [--sizes 1000 10000 100000]``.
Writes a random-walk program and problem files to a temporary folder and
prints, per size, the time of read_gcode alone, of load_problem on a
``[[trajectory]]`` file, and of load_problem on as many ``[[segment]]``
tables; then the baseline, the standard library's tomllib alone on that
file (load_problem reads files over 1 MB with rtoml, ``load.read_toml``),
and the ratio.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from gough_design.load import load_problem
from gough_design.trajectory import read_gcode

HEAD = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.0, 2.0]
r1 = [0.0, 2.0]
[[constraint]]
kind = "leg_velocity"
max = 0.32
velocities = [[0.0, 0.0, 0.4]]
along_path = true
"""


def program(n: int, rng: np.random.Generator) -> str:
    walk = np.cumsum(rng.normal(0.0, 3.0, (n, 3)), axis=0)
    lines = ["G21 G90 (random walk)", "G0 Z5"]
    for k, (x, y, z) in enumerate(walk):
        if k % 50 == 49:
            lines.append(f"G2 X{x:.3f} Y{y:.3f} Z{z:.3f} R500 F600")
        else:
            lines.append(f"G1 X{x:.3f} Y{y:.3f} Z{z:.3f} F600 ; move {k}")
    return "\n".join(lines) + "\n"


def segments(n: int, rng: np.random.Generator) -> str:
    p = np.cumsum(rng.normal(0.0, 0.003, (n + 1, 3)), axis=0) + [0.0, 0.0, 1.0]
    rows = [HEAD]
    for a, b in zip(p[:-1], p[1:], strict=True):
        rows.append(
            f"[[segment]]\nfrom = [{a[0]:.6f}, {a[1]:.6f}, {a[2]:.6f}]\n"
            f"to = [{b[0]:.6f}, {b[1]:.6f}, {b[2]:.6f}]\neuler_deg = [0, 0, 5]\nspeed = 0.1\n"
        )
    return "\n".join(rows)


def clock(f) -> float:  # noqa: ANN001
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    args = parser.parse_args()
    rng = np.random.default_rng(1)
    print(
        f"{'moves':>8} {'read_gcode':>11} {'load .ngc':>10} {'load .toml':>11}"
        f" {'tomllib alone':>14} {'ratio':>6}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for n in args.sizes:
            text = program(n, rng)
            (d / "walk.ngc").write_text(text)
            traj = d / "traj.toml"
            traj.write_text(
                HEAD + '[[trajectory]]\nfile = "walk.ngc"\nscale = 0.001\n'
                "origin = [0, 0, 1]\ntool_offset = [0, 0, -0.1]\n"
            )
            seg = d / "seg.toml"
            seg.write_text(segments(n, rng))
            t_parse = clock(lambda text=text: read_gcode(text, "walk.ngc"))
            t_traj = clock(lambda traj=traj: load_problem(traj))
            t_seg = clock(lambda seg=seg: load_problem(seg))
            t_toml = clock(lambda seg=seg: tomllib.loads(seg.read_text()))
            print(
                f"{n:>8} {t_parse:>10.3f}s {t_traj:>9.3f}s {t_seg:>10.3f}s {t_toml:>13.3f}s"
                f" {t_toml / t_seg:>5.1f}x"
            )


if __name__ == "__main__":
    main()
