"""CPU time of every figure the command line and the report make, built and rendered to PNG.

    PYTHONPATH=src python bench/bench_figures.py [--repeat 3] [--baseline OTHER/src]

Each figure is built through the public API (``region_figure``,
``levels_figure``, ``workspace_figure``, ``feature_maps``, ``robot_figure``)
and rendered to PNG in memory, as ``save_figure`` writes it; the regions and
the choice are computed once, outside the timings, so the figures' own code
is what is timed.  The figure is the least CPU time (``time.process_time``)
of ``--repeat`` runs after a warm-up.

With ``--baseline OTHER/src`` the same figures are timed with that package
too, each tree in its own process, the two taking turns (``--rounds``, the
first to go alternating), so that load on a shared machine falls on both;
the ratio is this tree's time over the baseline's.  Prints the load average
before and after.  A plain script: it prints figures and asserts nothing.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _least_cpu(run: Any, repeat: int) -> float:
    run()
    best = float("inf")
    for _ in range(repeat):
        started = time.process_time()
        run()
        best = min(best, time.process_time() - started)
    return best


def _png(fig: Any) -> int:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return len(buffer.getvalue())


def measure(repeat: int) -> dict[str, float]:
    """Each figure's least CPU time, in seconds."""
    import matplotlib

    matplotlib.use("Agg")
    import gough_design as g

    demo = g.demo_problem()
    pocket = g.load_problem(ROOT / "docs/examples/pocket.toml")
    regions = g.correct_region(demo)
    pocket_regions = g.correct_region(pocket)
    x0, y0, x1, y1 = demo.plane.bounds
    n = 40
    boxes = []
    region = regions[None]
    import shapely

    for i in range(n):
        for j in range(n):
            box = (
                x0 + (x1 - x0) * i / n,
                y0 + (y1 - y0) * j / n,
                x0 + (x1 - x0) * (i + 1) / n,
                y0 + (y1 - y0) * (j + 1) / n,
            )
            cell = shapely.box(*box)
            cls = (
                "inner"
                if region.contains(cell)
                else "boundary"
                if region.intersects(cell)
                else "outer"
            )
            boxes.append((box, cls))
    choice = g.choose(demo, 400)
    pose = {"segment": 1, "lambda": 0.0}
    figures = {
        "region (demo)": lambda: g.region_figure(demo, regions=regions),
        "region --conics (demo)": lambda: g.region_figure(demo, regions=regions, conics=True),
        "region (pocket, 3 constraints)": lambda: g.region_figure(pocket, regions=pocket_regions),
        "paving (40 x 40 boxes)": lambda: g.region_figure(demo, paving={None: boxes}),
        "levels (demo, 3 bounds)": lambda: g.levels_figure(demo, 1, [0.3, 0.32, 0.4]),
        "workspace (pocket)": lambda: g.workspace_figure(pocket, 800.0, 400.0, units="mm"),
        "report: feature maps": lambda: g.feature_maps(choice),
        "report: robot": lambda: g.robot_figure(choice, pose),
    }
    return {
        name: _least_cpu(lambda make=make: _png(make()), repeat) for name, make in figures.items()
    }


def _child(src: str, repeat: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": src}
    done = subprocess.run(
        [sys.executable, __file__, "--child", "--repeat", str(repeat)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, float] = json.loads(done.stdout.splitlines()[-1])
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--baseline", metavar="SRC")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.repeat)))
        return
    print(f"load average before: {os.getloadavg()}")
    here = str(ROOT / "src")
    trees = [("this tree", here)] + ([("baseline", args.baseline)] if args.baseline else [])
    best: dict[str, dict[str, float]] = {name: {} for name, _ in trees}
    for r in range(args.rounds if args.baseline else 1):
        # Each round the other tree goes first: no order favours either.
        for name, src in trees if r % 2 == 0 else trees[::-1]:
            for fig, t in _child(src, args.repeat).items():
                best[name][fig] = min(t, best[name].get(fig, float("inf")))
    print(f"load average after: {os.getloadavg()}")
    width = max(len(f) for f in best["this tree"])
    for fig, t in best["this tree"].items():
        line = f"{fig:<{width}}  {1e3 * t:8.1f} ms CPU"
        if args.baseline:
            b = best["baseline"][fig]
            line += f"   baseline {1e3 * b:8.1f} ms   ratio {t / b:.3f}"
        print(line)
    if args.baseline:
        total, base = sum(best["this tree"].values()), sum(best["baseline"].values())
        print(
            f"{'all':<{width}}  {1e3 * total:8.1f} ms CPU   baseline {1e3 * base:8.1f} ms"
            f"   ratio {total / base:.3f}"
        )


if __name__ == "__main__":
    main()
