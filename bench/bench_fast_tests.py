"""The fast paths fed by the kinds' tests (``Constraint.fast_tests``): a baseline against now.

Run: ``PYTHONPATH=src python bench/bench_fast_tests.py [--baseline REV] [--moves N]``.
A plain script: it prints figures and asserts nothing.

The problem: bench_paths's random walk of ``N`` moves (default 10^4) with a
feed on every move, ``leg_velocity`` (a velocity, and ``along_path``),
``leg_length`` and a platform ``joint_angle`` (six legs).  Each measurement
runs in a fresh process with the package at ``REV`` (``git archive``, default
``9a19c15``, before the kinds gave their tests) or this worktree's ``src``
first on ``PYTHONPATH``, the two alternating, so both see the same load.
Measured, CPU (``process_time``):

- *worst cases*: ``features.WorstCase`` of each constraint (its rows, one
  Python pass over legs and pieces), then ``pruned.pruned_ratios`` at 400
  designs (``choose``'s exact ratio columns);
- *check*: ``check`` at 5 designs (``relevance.worst_pieces``, then the
  kinds' records on the worst pieces).

The answers (the ratios' bytes, the check records) are hashed and compared.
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
import dataclasses, hashlib, json, sys, time
import numpy as np
sys.path.insert(0, {bench!r})
import bench_paths
from gough_design import JointAngle, check
from gough_design.features import WorstCase
from gough_design.pruned import pruned_ratios

kind, n = sys.argv[1], int(sys.argv[2])
p = bench_paths.path_problem(n, True)
p = dataclasses.replace(
    p, constraints=(*p.constraints, JointAngle("platform", [0.2, -0.1, 1.0], 40.0))
)
rng = np.random.default_rng(3)
x0, y0, x1, y1 = p.plane.bounds
R1, r1 = rng.uniform(x0, x1, 400), rng.uniform(y0, y1, 400)
digest = hashlib.sha256()
t = time.process_time()
if kind == "worst":
    build = 0.0
    for c in p.constraints:
        b = time.process_time()
        wc = WorstCase(c, p)
        build += time.process_time() - b
        with np.errstate(all="ignore"):
            digest.update(pruned_ratios(wc, R1, r1).tobytes())
    res = dict(cpu=time.process_time() - t, build=build)
else:
    for k in range(5):
        rec = check(p, float(R1[k]), float(r1[k]))
        digest.update(json.dumps(rec, sort_keys=True, default=str).encode())
    res = dict(cpu=time.process_time() - t)
res["digest"] = digest.hexdigest()[:16]
print(json.dumps(res))
"""


def run(src: Path, kind: str, n: int) -> dict[str, float | str]:
    env = dict(os.environ, PYTHONPATH=str(src))
    got = subprocess.run(
        [sys.executable, "-c", CHILD.format(bench=str(HERE)), kind, str(n)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return dict(json.loads(got.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="9a19c15")
    parser.add_argument("--moves", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_fast_tests_") as tmp:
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
        print(f"bench_fast_tests: baseline {args.baseline} against now, {args.moves} moves")
        print(f"load average at start: {os.getloadavg()}")
        for kind in ("worst", "check"):
            best: dict[str, dict[str, float | str]] = {}
            for _ in range(args.repeat):
                for name, src in sources.items():
                    r = run(src, kind, args.moves)
                    if name not in best or float(r["cpu"]) < float(best[name]["cpu"]):
                        best[name] = r
            print(f"\n{kind} (best of {args.repeat} by CPU)")
            for name, r in best.items():
                extra = f" (WorstCase rows {float(r['build']):.2f} s)" if "build" in r else ""
                print(f"  {name:8s} {float(r['cpu']):6.2f} s CPU{extra}  answers {r['digest']}")
            b, a = best["baseline"], best["now"]
            print(
                f"  ratio baseline / now: {float(b['cpu']) / float(a['cpu']):.2f}x CPU;"
                f" identical answers: {b['digest'] == a['digest']}"
            )
        print(f"\nload average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
