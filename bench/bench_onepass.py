"""One process on long paths (issue 21): regions of 10^4 and 10^5 moves, building 10^5 segments.

Run: ``PYTHONPATH=src python bench/bench_onepass.py [--baseline REV] [--sizes 10000 100000]``.
A plain script: it prints figures and asserts nothing.

The baseline is the package as it was at ``REV`` (default ``839371b``,
before this work), extracted with ``git archive`` into a temporary folder;
each measurement runs in a fresh process with that copy or this worktree's
``src`` first on ``PYTHONPATH``, the two alternating, so both see the same
load.  Measured, CPU (``process_time``) and wall:

- *build*: bench_paths's random walk of ``N`` segments (a small orientation
  of its own on each), built one by one with ``Segment(start, end,
  euler_deg)`` as a user's script would, then stacked as arrays for the
  region (``relevance.stacked``, where the rotations are now built in one
  batch);
- *region*: ``correct_region`` on that walk with bench_paths's leg speed
  and leg length (six legs), the problem built before the clock starts.

The two regions are compared: their symmetric difference's area and the
Hausdorff distance of their boundaries, against the tolerance (1e-6 of the
plane's diagonal); identical answers give 0.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

CHILD = r"""
import json, sys, time
sys.path.insert(0, {bench!r})
import numpy as np
import gough_design
from gough_design import Segment, relevance
import bench_paths

kind, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
pts, euler = bench_paths.walk(n)
gough_design.correct_region(bench_paths.path_problem(50))  # warm-up: imports, first calls
res = {{}}
if kind == "build":
    t, c = time.perf_counter(), time.process_time()
    segs = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    res["build_wall"], res["build_cpu"] = time.perf_counter() - t, time.process_time() - c
    import dataclasses
    p = dataclasses.replace(bench_paths.path_problem(1), segments=segs)
    t, c = time.perf_counter(), time.process_time()
    relevance.stacked(p)
    res["stack_wall"], res["stack_cpu"] = time.perf_counter() - t, time.process_time() - c
else:
    p = bench_paths.path_problem(n)
    t, c = time.perf_counter(), time.process_time()
    region = gough_design.correct_region(p)[None]
    res["wall"], res["cpu"] = time.perf_counter() - t, time.process_time() - c
    res["area"] = region.area
    import shapely
    open(out, "wb").write(shapely.to_wkb(region))
print(json.dumps(res))
"""


def run(src: Path, kind: str, n: int, out: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(src))
    code = CHILD.format(bench=str(HERE))
    got = subprocess.run(
        [sys.executable, "-c", code, kind, str(n), str(out)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return dict(json.loads(got.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="839371b")
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    parser.add_argument("--build", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    import shapely

    with tempfile.TemporaryDirectory(prefix="bench_onepass_") as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = Path(tmp) / "src.tar"
        subprocess.run(
            ["git", "-C", str(ROOT), "archive", "-o", str(archive), args.baseline, "src"],
            check=True,
        )
        with tarfile.open(archive) as tar:
            tar.extractall(base, filter="data")
        sources = {"baseline": base / "src", "now": ROOT / "src"}
        print(f"bench_onepass: baseline {args.baseline} against this worktree, fresh processes")
        print(f"load average at start: {os.getloadavg()}")

        print(f"\nbuilding {args.build} segments one by one (best of {args.repeat})")
        best: dict[str, dict[str, float]] = {}
        for _ in range(args.repeat):
            for name, src in sources.items():
                r = run(src, "build", args.build, Path(tmp) / "x")
                if name not in best or r["build_cpu"] < best[name]["build_cpu"]:
                    best[name] = r
        for name, r in best.items():
            print(
                f"  {name:8s} Segment x {args.build}: {r['build_cpu']:.2f} s CPU"
                f" ({r['build_wall']:.2f} s wall); stacked: {r['stack_cpu']:.2f} s CPU"
                f" ({r['stack_wall']:.2f} s wall)"
            )
        b, a = best["baseline"], best["now"]
        print(
            f"  ratio baseline / now: build {b['build_cpu'] / a['build_cpu']:.1f}x CPU,"
            " build + stacked"
            f" {(b['build_cpu'] + b['stack_cpu']) / (a['build_cpu'] + a['stack_cpu']):.1f}x CPU"
        )

        for n in args.sizes:
            print(f"\nregion of a {n}-move random walk (best of {args.repeat} by CPU)")
            best = {}
            for _ in range(args.repeat):
                for name, src in sources.items():
                    out = Path(tmp) / f"{name}.wkb"
                    r = run(src, "region", n, out)
                    if name not in best or r["cpu"] < best[name]["cpu"]:
                        best[name] = r
                        (Path(tmp) / f"{name}.best").write_bytes(out.read_bytes())
            for name, r in best.items():
                print(
                    f"  {name:8s} {r['cpu']:6.2f} s CPU  {r['wall']:6.2f} s wall"
                    f"  area {r['area']:.9f}"
                )
            b, a = best["baseline"], best["now"]
            print(
                f"  ratio baseline / now: {b['cpu'] / a['cpu']:.2f}x CPU,"
                f" {b['wall'] / a['wall']:.2f}x wall"
            )
            g0 = shapely.from_wkb((Path(tmp) / "baseline.best").read_bytes())
            g1 = shapely.from_wkb((Path(tmp) / "now.best").read_bytes())
            diff = shapely.symmetric_difference(g0, g1).area
            haus = shapely.hausdorff_distance(g0.boundary, g1.boundary) if not g0.is_empty else 0.0
            tol = 1e-6 * (2.0**2 + 2.0**2) ** 0.5
            print(
                f"  answers: symmetric difference {diff:.3g}, boundary Hausdorff {haus:.3g}"
                f" (tolerance {tol:.3g}); identical: {shapely.equals_exact(g0, g1, 0.0)}"
            )
        print(f"\nload average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
