"""Six-degree-of-freedom cues: loading a CSV with roll, pitch, yaw and t, and ``check`` on it.

Run: ``PYTHONPATH=src python bench/bench_sixdof.py [--sizes 1000 10000]``.
Writes a smooth random motion-simulator cue (rows of t, x, y, z, roll, pitch,
yaw at 100 Hz) and a problem with a leg-speed bound along the path (twists
included) and a leg-length range, then prints per size: the time of
``load_problem`` (each turning move becomes two segments), of ``check`` at
one design, and, as the baseline in the same run, of ``load_problem`` on the
same positions without the orientation columns (one segment a move, no
twist) and ``check`` on it.  Targets (issue 19): a 10^4-row cue loads in
under 1 s and ``check`` at one design takes under 1 s.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from gough_design.evaluate import check
from gough_design.load import load_problem

HEAD = """
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [0.5, 2.0]
r1 = [0.2, 1.0]
[[trajectory]]
file = "{file}"
origin = [0.0, 0.0, 1.0]
[[constraint]]
kind = "leg_velocity"
max = 0.5
along_path = true
[[constraint]]
kind = "leg_length"
min = 0.5
max = 2.0
"""


def cue(n: int, rng: np.random.Generator, orientation: bool) -> str:
    """A smooth random cue: positions within +-0.1, angles within +-10 degrees."""
    t = np.arange(n) * 0.01
    smooth = np.cumsum(rng.normal(0.0, 1.0, (n, 6)), axis=0)
    smooth -= smooth.mean(axis=0)
    smooth /= np.abs(smooth).max(axis=0)
    xyz = 0.1 * smooth[:, :3]
    rpy = 10.0 * smooth[:, 3:]
    if orientation:
        rows = ["t,x,y,z,roll,pitch,yaw"]
        rows += [
            f"{a:.2f},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},{e[0]:.4f},{e[1]:.4f},{e[2]:.4f}"
            for a, p, e in zip(t, xyz, rpy, strict=True)
        ]
    else:
        rows = ["t,x,y,z"]
        rows += [f"{a:.2f},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f}" for a, p in zip(t, xyz, strict=True)]
    return "\n".join(rows) + "\n"


def timed(fn, repeat: int = 3):  # type: ignore[no-untyped-def]
    """Best wall time, best CPU time of this process (a shared machine's load inflates
    the wall time only), and the answer."""
    best, cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return best, cpu, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    args = ap.parse_args()
    rng = np.random.default_rng(19)
    print(
        f"{'rows':>7} {'case':>15} {'segments':>9} {'load s':>8} {'(cpu)':>7} "
        f"{'check s':>8} {'(cpu)':>7}  feasible"
    )
    with tempfile.TemporaryDirectory() as d:
        for n in args.sizes:
            seed = int(rng.integers(1 << 30))
            base: dict[str, float] = {}
            for case, orient in (("xyz only", False), ("6-DOF", True)):
                csv = Path(d, f"cue{n}_{int(orient)}.csv")
                csv.write_text(cue(n, np.random.default_rng(seed), orient))
                toml = Path(d, f"cue{n}_{int(orient)}.toml")
                toml.write_text(HEAD.format(file=csv.name))
                t_load, c_load, problem = timed(lambda p=toml: load_problem(p))
                # Each check on a fresh problem (its caches empty, as in the CLI).
                fresh = [load_problem(toml) for _ in range(3)]
                t_check, c_check, answer = timed(lambda f=fresh: check(f.pop(), 1.2, 0.5))
                print(
                    f"{n:>7} {case:>15} {len(problem.segments):>9} {t_load:8.3f} {c_load:7.3f} "
                    f"{t_check:8.3f} {c_check:7.3f}  {answer['feasible']}"
                )
                if not orient:
                    base = {"load": t_load, "check": t_check}
                else:
                    print(
                        f"{'':>7} {'ratio 6-DOF/xyz':>15} {'':>9} {t_load / base['load']:8.2f} "
                        f"{'':>7} {t_check / max(base['check'], 1e-9):8.2f}"
                    )


if __name__ == "__main__":
    main()
