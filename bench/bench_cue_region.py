"""The region of a 6-DOF cue: a path that turns, drawn by certified contours.

A 1,500-row cue (t, x, y, z, roll, pitch, yaw at 400 Hz, docs/examples/cue.toml's
robot and constraints with the leg speed at 0.25 m/s, so that it binds), against
the same rows without the orientation columns (no twist: the conic engine), and
against the contour engine as it was before its working sets
(``_contour_baseline.old_path``).  Each run in a fresh process, so that its peak
resident memory is its own; wall and CPU time (the machine is shared: CPU time
is the steadier figure).  Target (issue 19): under 10 s.

    .venv/bin/python bench/bench_cue_region.py [--no-old]
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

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


def one(label: str) -> None:
    """One run in this process: prints a JSON line."""
    from gough_design import correct_region, load_problem

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _contour_baseline import old_path

    with tempfile.TemporaryDirectory() as d:
        problem = load_problem(cue(Path(d), label != "still"))
        wall, cpu = time.perf_counter(), time.process_time()
        if label == "old":
            with old_path():
                region = correct_region(problem)[None]
        else:
            region = correct_region(problem)[None]
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        json.dumps(
            {
                "segments": len(problem.segments),
                "wall": wall,
                "cpu": cpu,
                "share": region.area / problem.plane.area,
                "peak": peak,
            }
        )
    )


def run(label: str) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = subprocess.run(
        [sys.executable, __file__, "--one", label], env=env, capture_output=True, text=True
    )
    if out.returncode:
        raise SystemExit(out.stderr)
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    if "--one" in sys.argv:
        one(sys.argv[sys.argv.index("--one") + 1])
        return
    labels = {
        "still": "still (conics)",
        "turning": "turning (certified contours, working sets)",
        "old": "turning, the contour engine before its working sets",
    }
    if "--no-old" in sys.argv:
        del labels["old"]
    got = {}
    for label, text in labels.items():
        r = got[label] = run(label)
        print(
            f"{ROWS} rows, {text}: {int(r['segments'])} segments, {r['wall']:.2f} s wall, "
            f"{r['cpu']:.2f} s CPU, peak {r['peak']:.0f} MiB, "
            f"area {100 * r['share']:.2f} % of the rectangle"
        )
    new, still = got["turning"], got["still"]
    print(
        f"turning / still: {new['wall'] / still['wall']:.1f}x wall, "
        f"{new['cpu'] / still['cpu']:.1f}x CPU"
    )
    if "old" in got:
        old = got["old"]
        print(
            f"old / new: {old['wall'] / new['wall']:.1f}x wall, "
            f"{old['cpu'] / new['cpu']:.1f}x CPU; "
            f"same area: {abs(old['share'] - new['share']) < 1e-6}"
        )
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(
        f"target (issue 19): under 10 s: wall {'met' if new['wall'] < 10 else 'MISSED'}, "
        f"CPU {'met' if new['cpu'] < 10 else 'MISSED'}"
    )


if __name__ == "__main__":
    main()
