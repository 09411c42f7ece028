"""Any bench script under a baseline commit's package and this worktree's, taking turns.

    python bench/ab.py [--baseline COMMIT] [--rounds N] SCRIPT [ARGS ...]

For a change meant to leave the speed alone (a structural change): the
baseline's ``src`` is extracted with ``git archive`` into a temporary folder
(default ``HEAD``), and SCRIPT runs in fresh processes with one package or
the other on ``PYTHONPATH``, in turns (ABBA: base, now, now, base, ...), so
that both see the same load.  Prints each run's CPU time (the child's user
and system time), wall time, load average and output, then the medians and
the ratio now / baseline.  CPU time because the machine is shared.

Example: ``python bench/ab.py --baseline 9a19c15 bench/bench_choose.py``.
Not named ``bench_*.py``: ``dev.py bench`` runs those without arguments.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="HEAD", help="commit of the baseline package")
    parser.add_argument("--rounds", type=int, default=4, help="runs of each (default 4)")
    parser.add_argument("script", help="the bench script")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="its arguments")
    args = parser.parse_args()
    script = str(Path(args.script).resolve())
    with tempfile.TemporaryDirectory(prefix="bench_ab_") as tmp:
        archive = Path(tmp) / "src.tar"
        subprocess.run(
            ["git", "-C", str(ROOT), "archive", "-o", str(archive), args.baseline, "src"],
            check=True,
        )
        with tarfile.open(archive) as tar:
            tar.extractall(Path(tmp) / "base", filter="data")
        sources = {"baseline": Path(tmp) / "base" / "src", "now": ROOT / "src"}
        print(f"ab: {args.script} {' '.join(args.args)}")
        print(f"baseline {args.baseline} against this worktree; load average {os.getloadavg()}")
        cpu: dict[str, list[float]] = {"baseline": [], "now": []}
        for k in range(args.rounds):
            order = ("baseline", "now") if k % 2 == 0 else ("now", "baseline")
            for label in order:
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                wall = time.perf_counter()
                done = subprocess.run(
                    [sys.executable, script, *args.args],
                    env={**os.environ, "PYTHONPATH": str(sources[label])},
                    capture_output=True,
                    text=True,
                    cwd=tmp,
                )
                wall = time.perf_counter() - wall
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                used = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
                cpu[label].append(used)
                print(
                    f"{label}: {used:.2f} s CPU, {wall:.1f} s wall, "
                    f"load average {os.getloadavg()[0]:.1f}",
                    flush=True,
                )
                for line in done.stdout.splitlines():
                    print(f"    {line}")
                if done.returncode:
                    print(done.stderr[-2000:])
                    raise SystemExit(f"{label}: exit status {done.returncode}")
    base, now = statistics.median(cpu["baseline"]), statistics.median(cpu["now"])
    print(f"median CPU: baseline {base:.2f} s, now {now:.2f} s, now / baseline {now / base:.3f}")


if __name__ == "__main__":
    main()
