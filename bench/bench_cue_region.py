"""The region of a 6-DOF cue: a path that turns, drawn by certified contours.

A 1,500-row cue (t, x, y, z, roll, pitch, yaw at 400 Hz, docs/examples/cue.toml's
robot and constraints with the leg speed at 0.25 m/s, so that it binds), against
the same rows without the orientation columns (no twist: the conic engine), in
the same process.  Target (issue 19): under 10 s.

    python3 dev.py run ... is not needed: .venv/bin/python bench/bench_cue_region.py
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from gough_design import correct_region, load_problem

ROOT = Path(__file__).resolve().parent.parent
ROWS = 1500


def cue(directory: Path, turning: bool) -> Path:
    t = np.arange(ROWS) * 0.0025
    k = t * 4
    xyz = np.stack([0.05 * np.sin(k * 0.7), 0.04 * np.sin(k * 1.1 + 1), 0.03 * np.sin(k * 0.5)], 1)
    rpy = np.stack([5 * np.sin(k * 0.9), 4 * np.sin(k * 0.6 + 0.5), 8 * np.sin(k * 0.3)], 1)
    name = "turning" if turning else "still"
    head = "t,x,y,z,roll,pitch,yaw" if turning else "t,x,y,z"
    rows = [head] + [
        ",".join(f"{v:.6f}" for v in (a, *p, *(e if turning else ())))
        for a, p, e in zip(t, xyz, rpy, strict=True)
    ]
    (directory / f"{name}.csv").write_text("\n".join(rows) + "\n")
    text = (ROOT / "docs" / "examples" / "cue.toml").read_text()
    text = text.replace('file = "cue.csv"', f'file = "{name}.csv"').replace(
        "max = 0.12", "max = 0.25"
    )
    path = directory / f"{name}.toml"
    path.write_text(text)
    return path


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        times = {}
        for turning in (False, True):
            problem = load_problem(cue(Path(d), turning))
            started = time.perf_counter()
            region = correct_region(problem)[None]
            times[turning] = time.perf_counter() - started
            share = region.area / problem.plane.area
            label = "turning (certified contours)" if turning else "still (conics)"
            print(
                f"{ROWS} rows, {label}: {len(problem.segments)} segments, "
                f"{times[turning]:.2f} s, area {100 * share:.1f} % of the rectangle"
            )
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"turning / still: {times[True] / times[False]:.1f}x; peak {peak:.0f} MiB")
        print(f"target (issue 19): under 10 s: {'met' if times[True] < 10 else 'MISSED'}")


if __name__ == "__main__":
    main()
