"""CPU time of ``choose`` on the demo (200 nodes) with and without the certified sign of
det J (the six-legged singular test, :func:`gough_design.singular.det_singular`), in
turns (ABBA) in one process; and of the test alone on the nodes.

    PYTHONPATH=src python bench/bench_singular.py [ROUNDS]

"Without" replaces the test by "no node singular" (the code before it: the sampled
conditioning alone).  CPU time (``time.process_time``): the machine is shared.
"""

from __future__ import annotations

import importlib
import os
import statistics
import sys
import time

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from gough_design import demo_problem  # noqa: E402
from gough_design.choose import choose  # noqa: E402
from gough_design.singular import det_singular  # noqa: E402

search = importlib.import_module("gough_design.choose.search")


def _none(problem: object, R1: np.ndarray, r1: np.ndarray) -> np.ndarray:
    return np.zeros(len(np.asarray(R1)), bool)


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    p = demo_problem()
    real = search.det_singular
    choose(p, 200)  # warm
    times: dict[str, list[float]] = {"without": [], "with": []}
    for k in range(rounds):
        for name in ("without", "with") if k % 2 == 0 else ("with", "without"):
            search.det_singular = real if name == "with" else _none  # type: ignore[assignment]
            t = time.process_time()
            c = choose(p, 200)
            times[name].append(time.process_time() - t)
    search.det_singular = real
    R1, r1 = c.R1, c.r1
    t = time.process_time()
    for _ in range(5):
        flags = det_singular(p, R1, r1)
    alone = (time.process_time() - t) / 5
    a, b = statistics.median(times["without"]), statistics.median(times["with"])
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(
        f"choose demo 200 nodes: without the det test {a:.3f} s CPU, with {b:.3f} s ({b / a:.3f}x)"
    )
    print(
        f"det test alone on the {len(R1)} nodes: {alone * 1e3:.1f} ms CPU, "
        f"{int(flags.sum())} singular"
    )


if __name__ == "__main__":
    main()
