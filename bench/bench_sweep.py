"""A 100-point sweep of the demo: a 2-worker local dask cluster against one process.

    PYTHONPATH=src python bench/bench_sweep.py [--rounds N]

The demo (``gough-design demo``'s problem) with its joints as pairs, swept
over 5 base half spacings x 5 platform half spacings x 4 speed bounds: 100
correct regions.  The same sweep runs in this process (``run_sweep`` without a
client) and on a local cluster of 2 worker processes of one thread each,
in alternating order, ``--rounds`` times (default 2); the figure is left out
of both (it is the same work on both sides), and each side runs the sweep
once before it is timed (imports and caches, on the workers too).  Printed: the wall time of each
run, the medians, their ratio (target >= 1.7x) and the cluster's start-up
time (not in the ratio: a cluster serves many sweeps), the CPU of the one
process, of the busiest worker and of this process on the cluster's side (the
client and the local scheduler, which runs in it), and the load average:
the machine is shared, and another process on one of its two cores halves
what the second worker can give.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from gough_design.cli.sweep import local_client
from gough_design.demo import DEMO_TOML
from gough_design.sweep import read_sweep, run_sweep

SWEEP = (
    DEMO_TOML.replace(
        "base_angles_deg     = [-15, 15, 105, 135, 225, 255]",
        "base_pairs = {centres_deg = [0, 120, 240], half_spacing_deg = 15}",
    ).replace(
        "platform_angles_deg = [-45, 45, 75, 165, 195, 285]",
        "platform_pairs = {centres_deg = [0, 120, 240], half_spacing_deg = 45}",
    )
    + """
[[sweep]]
key = "robot.base_pairs.half_spacing_deg"
from = 5
to = 25
steps = 5

[[sweep]]
key = "robot.platform_pairs.half_spacing_deg"
from = 25
to = 45
steps = 5

[[sweep]]
key = "constraint.1.max"
values = [0.30, 0.32, 0.34, 0.36]
"""
)


def _cpu(pid: int) -> float:
    import psutil

    t = psutil.Process(pid).cpu_times()
    return float(t.user + t.system)


def main() -> None:
    rounds = int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 2
    with tempfile.TemporaryDirectory() as d:
        path = Path(d, "sweep.toml")
        path.write_text(SWEEP)
        sweep = read_sweep(path)
        assert sweep.size == 100
        run_sweep(sweep, Path(d, "warm"), figure=False)  # warm caches and imports
        started = time.perf_counter()
        with local_client(2) as client:
            startup = time.perf_counter() - started
            # the workers' imports and caches, as the warm run above is this process's
            run_sweep(sweep, Path(d, "warm-cluster"), client=client, figure=False)
            pids = list(client.run(os.getpid).values())
            serial, cluster, serial_cpu, worker_cpu, client_cpu = [], [], [], [], []
            for k in range(rounds):
                for kind in ("serial", "cluster") if k % 2 == 0 else ("cluster", "serial"):
                    out = Path(d, f"{kind}{k}")
                    started = time.perf_counter()
                    cpu = time.process_time()
                    if kind == "serial":
                        run_sweep(sweep, out, figure=False)
                        serial.append(time.perf_counter() - started)
                        serial_cpu.append(time.process_time() - cpu)
                        extra = f"CPU {serial_cpu[-1]:.2f} s"
                    else:
                        before = [_cpu(p) for p in pids]
                        run_sweep(sweep, out, client=client, figure=False)
                        cluster.append(time.perf_counter() - started)
                        used = [_cpu(p) - b for p, b in zip(pids, before, strict=True)]
                        worker_cpu.append(max(used))
                        client_cpu.append(time.process_time() - cpu)
                        workers = " + ".join(f"{u:.2f}" for u in used)
                        extra = f"CPU workers {workers} s, client {client_cpu[-1]:.2f} s"
                    print(
                        f"round {k + 1} {kind:7s} {time.perf_counter() - started:7.2f} s  {extra}"
                    )
            same = (
                Path(d, "serial0", "slices.csv").read_text()
                == Path(d, "cluster0", "slices.csv").read_text()
            )
    one, two = statistics.median(serial), statistics.median(cluster)
    print(f"100-point sweep of the demo, one process:      {one:6.2f} s (median of {rounds})")
    print(f"100-point sweep of the demo, 2-worker cluster: {two:6.2f} s (median of {rounds})")
    print(f"ratio {one / two:.2f}x (target >= 1.7x); cluster start-up {startup:.2f} s (not in it)")
    one_cpu, busiest = statistics.median(serial_cpu), statistics.median(worker_cpu)
    print(
        f"CPU: one process {one_cpu:.2f} s, busiest worker {busiest:.2f} s: "
        f"{one_cpu / busiest:.2f}x with a core per worker; "
        f"client (and scheduler) {statistics.median(client_cpu):.2f} s"
    )
    print(f"same slices.csv from both: {same}")
    print(f"load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
