"""The certified engine on long paths: ``verify`` and ``pave`` against the number of segments.

Run with ``.venv/bin/python bench/bench_certify_paths.py [--quick]``.  A plain
script: it prints figures and asserts nothing.  Each size runs in a fresh
process, so its peak resident memory (``ru_maxrss``, imports included) is
its own.

The problem: the demo's six legs, the smooth random walk of
``bench_paths.py`` (``n`` segments of 1 cm in a box of 0.2 x 0.2 x 0.1, a
small orientation of its own on every segment) with a feed on every move:
between 0.1 and 0.3 (below the bound, 0.32), and 0.36 (above it: those
bind) on the steep moves (more than 0.95 of their length vertical, about one
in twenty); a ``leg_velocity`` constraint with
``along_path`` and one global velocity ``(0, 0, 0.1)``, and leg lengths in
[0.9, 1.8]; ``verify`` at the design (1.64, 0.56), inside the region.
``--ranges``: every segment spans +-1 degree on each Euler angle instead of
its fixed orientation.
"""

from __future__ import annotations

import dataclasses
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_paths import walk  # noqa: E402

import gough_design  # noqa: E402
from gough_design import LegLength, LegVelocity, Segment, demo_problem  # noqa: E402

BOUND = 0.32
DESIGN = (1.64, 0.56)


def path_problem(n: int, ranges: bool = False) -> gough_design.Problem:
    pts, euler = walk(n)
    rng = np.random.default_rng(3)
    speeds = rng.uniform(0.1, 0.3, n)
    d = pts[1:] - pts[:-1]
    steep = np.abs(d[:, 2]) > 0.95 * np.linalg.norm(d, axis=1)
    speeds[steep] = 0.36  # plunges and climbs: fast, and they bind
    segments = tuple(
        Segment(
            pts[k],
            pts[k + 1],
            euler[k] if not ranges else np.zeros(3),
            euler_range_deg=np.stack([euler[k] - 1, euler[k] + 1], axis=1) if ranges else None,
            speed=float(speeds[k]),
        )
        for k in range(n)
    )
    return dataclasses.replace(
        demo_problem(),
        segments=segments,
        constraints=(
            LegVelocity(BOUND, [(0.0, 0.0, 0.1)], along_path=True),
            LegLength(0.9, 1.8),
        ),
    )


def one(n: int, what: str, ranges: bool) -> dict[str, object]:
    from gough_design.certify import pave, verify

    problem = path_problem(n, ranges)
    started = time.perf_counter()
    if what == "verify":
        answer = verify(problem, *DESIGN)
        extra = {
            "verdict": answer["verdict"],
            "converged": all(
                q["converged"]
                for c in answer["constraints"]
                for q in c.values()
                if isinstance(q, dict) and "converged" in q
            ),
        }
    else:
        paving = pave(problem, 2.0 / 64)
        extra = {
            "inner": round(paving.area(None, "inner"), 4),
            "boundary": round(paving.area(None, "boundary"), 4),
            "peak_items": paving.stats["peak_items"],
        }
    seconds = time.perf_counter() - started
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"n": n, "what": what, "ranges": ranges, "seconds": seconds, "rss_mib": rss, **extra}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        n, what, ranges = int(sys.argv[2]), sys.argv[3], sys.argv[4] == "1"
        print(json.dumps(one(n, what, ranges)))
        return
    quick = "--quick" in sys.argv
    sizes = [10, 100, 1000] if quick else [10, 100, 1000, 10000]
    print("| segments | command | orientation | time (s) | peak RSS (MiB) | answer |")
    print("|---:|---|---|---:|---:|---|")
    for what in ("verify", "pave"):
        for ranges in (False, True):
            for n in sizes:
                if what == "pave" and n > 1000 and ranges:
                    continue
                out = subprocess.run(
                    [sys.executable, __file__, "--one", str(n), what, "1" if ranges else "0"],
                    capture_output=True,
                    text=True,
                    check=True,
                )
                r = json.loads(out.stdout)
                answer = (
                    f"{r['verdict']}, converged {r['converged']}"
                    if what == "verify"
                    else f"inner {r['inner']}, boundary {r['boundary']}, "
                    f"peak items {r['peak_items']}"
                )
                print(
                    f"| {n} | {what} | {'ranges' if ranges else 'fixed'} | "
                    f"{r['seconds']:.2f} | {r['rss_mib']:.0f} | {answer} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
