"""``region --workers 2``: a long random walk's region in chunks against one process.

    PYTHONPATH=src python bench/bench_split.py [--moves N] [--chunk M]

bench_paths.py's smooth random walk of N moves (default 10^4: the demo's
robot, its leg-speed bound for a vertical velocity and a leg-length range); its region in
this process (``correct_region``) and on a 2-worker local cluster in chunks of M
moves (default N/4: two chunks per worker), in the same run.  Printed: the wall
times, their ratio, the cluster's start-up (not in the ratio), the peak
resident memory (VmHWM) of this process and of each worker, whether the two
answers' boundaries lie within the tolerance of each other, and the load
average (the machine is shared: 2 cores).
"""

from __future__ import annotations

import os
import sys
import time

import shapely
from bench_paths import path_problem  # bench/ is the script's folder

from gough_design import correct_region
from gough_design.cli.sweep import local_client
from gough_design.region import resolve_tolerance
from gough_design.split import region_in_chunks


def peak_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    n = int(sys.argv[sys.argv.index("--moves") + 1]) if "--moves" in sys.argv else 10_000
    chunk = int(sys.argv[sys.argv.index("--chunk") + 1]) if "--chunk" in sys.argv else n // 4
    problem = path_problem(n)
    tol = resolve_tolerance(problem, None)
    started = time.perf_counter()
    whole = correct_region(problem)[None]
    one = time.perf_counter() - started
    print(f"{n} moves, one process: {one:.2f} s, area {whole.area:.6f}")
    started = time.perf_counter()
    with local_client(2) as client:
        startup = time.perf_counter() - started
        pids = list(client.run(os.getpid).values())
        started = time.perf_counter()
        chunked = region_in_chunks(problem, moves=chunk, client=client)[None]
        two = time.perf_counter() - started
        workers = [peak_mib(p) for p in pids]
    print(f"{n} moves, 2 workers, chunks of {chunk}: {two:.2f} s, area {chunked.area:.6f}")
    print(f"ratio {one / two:.2f}x; cluster start-up {startup:.2f} s (not in it)")
    gap = shapely.hausdorff_distance(whole.boundary, chunked.boundary) if not whole.is_empty else 0
    print(f"boundaries {gap:.3g} apart (tolerance {tol:.3g}): {'ok' if gap <= tol else 'NO'}")
    print(
        f"peak memory: this process {peak_mib(os.getpid()):.0f} MiB, workers "
        + ", ".join(f"{w:.0f}" for w in workers)
        + " MiB"
    )
    print(f"load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
