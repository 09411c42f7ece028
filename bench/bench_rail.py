"""``check``, ``tightest`` and ``choose`` on a sliding robot (issue 18: rail_stroke).

    PYTHONPATH=src python bench/bench_rail.py [--moves N]

``check`` of docs/examples/rail.toml (two segments, a box) and of a random walk
of N moves (default 2000) on its robot, against ``verify`` (the certified
engine, the only way before) on the same design in the same process, with
their answers compared; then ``tightest --constraint 1`` (both bounds) and
``choose`` (2000 nodes) on rail.toml.  CPU time (the machine is shared) and
wall time, with the load average.
"""

from __future__ import annotations

import argparse
import os
import time
import tomllib
from pathlib import Path

import numpy as np

from gough_design import check, load_problem
from gough_design.certify import verify
from gough_design.choose import choose
from gough_design.load import parse_problem
from gough_design.tightest import tightest

RAIL = Path(__file__).resolve().parent.parent / "docs" / "examples" / "rail.toml"
DESIGN = (0.97, 0.54)  # inside rail.toml's region


def timed(run):  # type: ignore[no-untyped-def]
    wall, cpu = time.perf_counter(), time.process_time()
    value = run()
    return value, time.process_time() - cpu, time.perf_counter() - wall


def _walk(moves: int) -> object:
    doc = tomllib.loads(RAIL.read_text())
    rng = np.random.default_rng(1)
    pts = np.cumsum(rng.normal(0.0, 0.002, (moves + 1, 3)), axis=0) + [0.0, 0.0, 1.0]
    doc["segment"] = [{"from": pts[k].tolist(), "to": pts[k + 1].tolist()} for k in range(moves)]
    doc.pop("box")
    return parse_problem(doc)


def _compare(problem, name: str) -> None:  # type: ignore[no-untyped-def]
    a, ca, wa = timed(lambda: check(problem, *DESIGN))
    b, cb, wb = timed(lambda: verify(problem, *DESIGN, eps=1e-12))
    rec, enc = a["constraints"][0], b["constraints"][0]
    inside = all(
        enc[q]["lower"] - 1e-12 <= rec[q] <= enc[q]["upper"] + 1e-12 for q in ("min_s", "max_s")
    )
    print(
        f"{name}: check {1e3 * ca:.1f} ms CPU ({1e3 * wa:.1f} wall), verify --eps 1e-12 "
        f"{1e3 * cb:.1f} ms CPU ({1e3 * wb:.1f} wall): x{cb / ca:.1f}; check's min_s, max_s "
        f"inside verify's enclosures: {inside}"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--moves", type=int, default=2000)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} (2 shared CPUs)")
    rail = load_problem(RAIL)
    _compare(rail, "rail.toml")
    _compare(_walk(args.moves), f"{args.moves}-move walk")
    for side in ("max", "min"):
        answer, cpu, wall = timed(lambda side=side: tightest(rail, 1, side))
        print(
            f"tightest --bound {side}: {answer['bound']:.9g} confirmed {answer['confirmed']}, "
            f"{cpu:.2f} s CPU ({wall:.2f} wall)"
        )
    c, cpu, wall = timed(lambda: choose(rail, nodes=2000))
    print(f"choose (2000 nodes): {len(c.R1)} nodes, {cpu:.2f} s CPU ({wall:.2f} wall)")
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
