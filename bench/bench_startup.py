"""Start-up: the wall time of short command-line calls, each in a fresh process.

Run: ``PYTHONPATH=src python bench/bench_startup.py [--runs 15]``.
Writes the demo problem to a temporary folder, then times, each ``--runs``
times in a fresh interpreter (the same one as this script):

* ``python -c pass`` -- the baseline: the interpreter's own start-up;
* ``python -c 'import numpy'`` -- the floor any command stands on; and the
  same with ``OPENBLAS_NUM_THREADS=1``, the import ``check`` makes (without
  the thread pool OpenBLAS starts when it loads);
* ``python -c 'import gough_design'`` -- the package's import alone;
* ``python -m gough_design check demo.toml --R1 1.8 --r1 0.3`` -- the
  target of issue 22: under 200 ms wall;
* ``python -m gough_design --version``.

With ``--baseline SRC`` (the ``src`` folder of another checkout, e.g. the
main branch's), ``import gough_design`` and the ``check`` call are also timed
with that package first on ``PYTHONPATH``: the change against what it
changes, in the same run.  The calls take turns, one run of each per round,
so that a burst of load on the shared machine falls on all of them.

Prints the minimum, median and maximum of each (the minimum is the least
disturbed by other processes on a shared machine), its median over the
baseline's, the CPU time (user + system) of each, and the load average
before and after.  The calls run as an
installed package does, with bytecode caches (in a temporary
``PYTHONPYCACHEPREFIX``, after one warm-up call, whatever
``PYTHONDONTWRITEBYTECODE`` says): without them every call compiles the
package's 11 000 lines again, a cost no installation pays.  Then the slowest
imports of the ``check`` call (``-X importtime``), to show where the time
goes.  Asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gough_design.demo import DEMO_TOML


def once(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system) of ``argv`` in a fresh process (output
    discarded).  On a loaded machine the CPU time moves far less than the wall time."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
    elapsed = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return elapsed, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def timed(
    cases: list[tuple[str, list[str], dict[str, str]]], runs: int
) -> dict[str, tuple[list[float], list[float]]]:
    """Each case's wall and CPU seconds over ``runs`` rounds, one run of each per round
    (after one warm-up run of each: the bytecode caches)."""
    for _, argv, env in cases:
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
    found: dict[str, tuple[list[float], list[float]]] = {label: ([], []) for label, _, _ in cases}
    for _ in range(runs):
        for label, argv, env in cases:
            t, c = once(argv, env)
            found[label][0].append(t)
            found[label][1].append(c)
    return found


def slowest_imports(
    argv: list[str], env: dict[str, str], count: int = 8
) -> list[tuple[float, str]]:
    """The ``count`` packages (undotted names) whose import by ``argv`` takes longest,
    cumulative ms (a package first imported inside another counts in both)."""
    done = subprocess.run(
        [argv[0], "-X", "importtime", *argv[1:]],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    rows = []
    for line in done.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = line.split("|")
        if cumulative.strip().isdigit() and "." not in name and not name.strip().startswith("_"):
            rows.append((int(cumulative) / 1e3, name.strip()))
    return sorted(rows, reverse=True)[:count]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument(
        "--baseline",
        metavar="SRC",
        help="also time the import and check with this package folder first on PYTHONPATH",
    )
    args = parser.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        demo = Path(tmp) / "demo.toml"
        demo.write_text(DEMO_TOML, encoding="utf-8")
        one_thread = dict(env, OPENBLAS_NUM_THREADS="1")
        check = [py, "-m", "gough_design", "check", str(demo), "--R1", "1.8", "--r1", "0.3"]
        cases = [
            ("python -c pass (baseline)", [py, "-c", "pass"], env),
            ("import numpy", [py, "-c", "import numpy"], env),
            # without the OpenBLAS thread pool, as check imports it (cli.shared)
            ("import numpy, 1 BLAS thread", [py, "-c", "import numpy"], one_thread),
            ("import gough_design", [py, "-c", "import gough_design"], env),
            ("check demo --R1 1.8 --r1 0.3", check, env),
            ("--version", [py, "-m", "gough_design", "--version"], env),
        ]
        if args.baseline:
            old = dict(env, PYTHONPATH=str(Path(args.baseline).resolve()))
            old["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache-baseline")
            cases += [
                ("import gough_design (--baseline)", [py, "-c", "import gough_design"], old),
                ("check demo (--baseline)", check, old),
            ]
            print(f"--baseline: {old['PYTHONPATH']}")
        print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        print(
            f"{'call':32} {'wall min':>9} {'median':>8} {'max':>8} {'/ baseline':>11}"
            f" {'cpu min':>8} {'median':>8}  (ms)"
        )
        base = None
        found = timed(cases, args.runs)
        for label, (t, cpu) in found.items():
            med = statistics.median(t)
            base = base or med
            print(
                f"{label:32} {1e3 * min(t):9.1f} {1e3 * med:8.1f} {1e3 * max(t):8.1f}"
                f" {med / base:10.1f}x {1e3 * min(cpu):8.1f} {1e3 * statistics.median(cpu):8.1f}"
            )
        print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        if args.baseline:
            for new, old in (
                ("import gough_design", "import gough_design (--baseline)"),
                ("check demo --R1 1.8 --r1 0.3", "check demo (--baseline)"),
            ):
                n, o = (statistics.median(found[k][1]) for k in (new, old))
                print(f"{new}: CPU median {1e3 * n:.1f} ms against {1e3 * o:.1f} ms "
                      f"(--baseline): {o / n:.2f}x")  # fmt: skip
        print("target: check under 200 ms wall")
        print("slowest packages imported by the check call (cumulative ms, one run):")
        for ms, name in slowest_imports(check, env):
            print(f"  {ms:8.1f}  {name}")


if __name__ == "__main__":
    main()
