"""``region --workers 2`` on a 10^6-move random walk: time and the peak memory of every process.

    PYTHONPATH=src python bench/bench_million.py [--moves N] [--chunk M]

bench_paths.py's smooth random walk of N moves (default 10^6; the demo's
robot, a leg-speed bound for a vertical velocity and a leg-length range),
built in this process one ``Segment`` at a time, its region computed on a
2-worker local cluster (``gough_design.cli.sweep.local_client``: the
scheduler and the nannies run in this process, each worker in a process of
its own) in chunks of M moves (default ``split.MOVES``).  Printed: the
times (walk, building, cluster start-up, region), the area, and the peak
resident memory (VmHWM) of this process (client, scheduler, nannies), of
each worker (and of a nanny process, if any), and their sum against the issue's 4 GiB.  The one
process answer is not computed at this size (bench_split.py compares the two
at 10^4 moves).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import psutil
from bench_paths import walk  # bench/ is the script's folder

from gough_design import LegLength, LegVelocity, Segment, demo_problem
from gough_design.cli.sweep import local_client
from gough_design.split import MOVES, region_in_chunks


def peak_mib(pid: int) -> float:
    """A process's peak resident memory in MiB (VmHWM)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=1_000_000)
    parser.add_argument("--chunk", type=int, default=MOVES)
    args = parser.parse_args()
    n = args.moves
    print(f"bench_million: {n} moves, 2 local workers, chunks of {args.chunk}")
    print(f"load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    t = time.perf_counter()
    pts, euler = walk(n)
    t_walk = time.perf_counter() - t
    t, c = time.perf_counter(), time.process_time()
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    t_build, c_build = time.perf_counter() - t, time.process_time() - c
    del pts, euler
    problem = dataclasses.replace(
        demo_problem(),
        segments=segments,
        constraints=(LegVelocity(0.32, [(0.0, 0.0, 0.4)]), LegLength(0.9, 1.8)),
    )
    print(
        f"walk {t_walk:.1f} s; {n} segments built one by one {t_build:.1f} s"
        f" ({c_build:.1f} s CPU); this process now"
        f" {psutil.Process().memory_info().rss / 2**20:.0f} MiB"
    )
    t = time.perf_counter()
    with local_client(2) as client:
        startup = time.perf_counter() - t
        pids = list(client.run(os.getpid).values())
        # A local cluster's nannies run in this process (the workers are its children);
        # a nanny process of its own, if any, is counted once.
        nannies = sorted({psutil.Process(p).ppid() for p in pids} - {os.getpid()})
        t = time.perf_counter()
        start = time.perf_counter()

        def progress(share: float, text: str) -> None:
            # One line per chunk folded in: how far a long run got, and its rate.
            if text.endswith("chunks"):
                done = int(text.split("/")[0])
                spent = time.perf_counter() - start
                print(
                    f"  {text} at {spent:.0f} s ({spent / done:.1f} s a chunk),"
                    f" load {os.getloadavg()[0]:.1f}",
                    flush=True,
                )

        region = region_in_chunks(problem, moves=args.chunk, client=client, progress=progress)[None]
        took = time.perf_counter() - t
        workers = [peak_mib(p) for p in pids]
        nanny = [peak_mib(p) for p in nannies]
    me = peak_mib(os.getpid())
    print(f"cluster start-up {startup:.1f} s; region {took:.1f} s; area {region.area:.6f}")
    total = me + sum(workers) + sum(nanny)
    nanny_words = f" nannies {', '.join(f'{w:.0f}' for w in nanny)} MiB," if nanny else ""
    print(
        f"peak memory (VmHWM): this process (client, scheduler, nannies) {me:.0f} MiB,"
        f" workers {', '.join(f'{w:.0f}' for w in workers)} MiB,{nanny_words}"
        f" sum {total:.0f} MiB = {total / 1024:.2f} GiB (target < 4 GiB:"
        f" {'met' if total < 4096 else 'MISSED'})"
    )
    print(f"load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
