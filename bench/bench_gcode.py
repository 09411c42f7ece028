"""Time to read G-code: the LinuxCNC reader (gough_design.gcode) against the old subset reader.

Run: ``PYTHONPATH=src python bench/bench_gcode.py [--sizes 1000 21901 100000]``.
Per size, a plain program (the random walk of bench_load.py: G1 lines with a
comment, a G2 R-form arc every 50 lines) is read by the old reader
(``bench/_gcode_baseline.py``, a frozen copy of the reader of commit d830ab8)
and by the new one, in turns, best of five, in the same process (CPU time of
this process: the machine is shared); the ratio is
new / old (the target: at most 1.5).  Then programs only the new reader
reads: the same walk written through a subroutine called in a while loop
with parameters and expressions, and a grid of G81 canned cycles.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _gcode_baseline import read_gcode as read_old  # noqa: E402

from gough_design.gcode import read_gcode as read_new  # noqa: E402


def program(n: int, rng: np.random.Generator) -> str:
    walk = np.cumsum(rng.normal(0.0, 3.0, (n, 3)), axis=0)
    lines = ["G21 G90 (random walk)", "G0 Z5"]
    for k, (x, y, z) in enumerate(walk):
        if k % 50 == 49:
            lines.append(f"G2 X{x:.3f} Y{y:.3f} Z{z:.3f} R500 F600")
        else:
            lines.append(f"G1 X{x:.3f} Y{y:.3f} Z{z:.3f} F600 ; move {k}")
    return "\n".join(lines) + "\n"


def looped(n: int) -> str:
    return (
        "G21 G90\n"
        "o<step> sub\n"
        "  G1 X[#1 * 0.5] Y[SIN[#1] * 10] Z[#1 MOD 7] F600\n"
        "o<step> endsub\n"
        "#<k> = 0\n"
        f"o1 while [#<k> LT {n}]\n"
        "  o<step> call [#<k>]\n"
        "  #<k> = [#<k> + 1]\n"
        "o1 endwhile\n"
        "M2\n"
    )


def drilled(n: int) -> str:
    side = max(1, int(n**0.5) // 2)
    rows = ["G21 G90 G0 Z10", "G98 G81 X0 Y0 Z-5 R2 F100"]
    rows += [f"X{5 * (k % side)} Y{5 * (k // side)}" for k in range(1, side * side)]
    return "\n".join([*rows, "G80", "M2"]) + "\n"


def best(f, text: str, runs: int = 3) -> tuple[float, int]:  # noqa: ANN001
    times = []
    for _ in range(runs):
        t = time.process_time()
        m = f(text, "bench.ngc")
        times.append(time.process_time() - t)
    return min(times), len(m)


def both(text: str, rounds: int = 5) -> tuple[float, float, int]:
    """Best times of the old and the new reader, run in turns (the machine is shared)."""
    t_old = t_new = math.inf
    for _ in range(rounds):
        a, n_old = best(read_old, text, 1)
        b, n_new = best(read_new, text, 1)
        assert n_old == n_new, (n_old, n_new)
        t_old, t_new = min(t_old, a), min(t_new, b)
    return t_old, t_new, n_new


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 21901, 100000])
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(1)
    print(f"{'lines':>8} {'moves':>8} {'old (s)':>9} {'new (s)':>9} {'new/old':>8}")
    for n in args.sizes:
        text = program(n, rng)
        t_old, t_new, n_new = both(text)
        print(f"{n:>8} {n_new:>8} {t_old:>9.3f} {t_new:>9.3f} {t_new / t_old:>8.2f}")
    print(f"\n{'program':>22} {'moves':>8} {'new (s)':>9} {'us/move':>8}")
    for n in args.sizes:
        for name, text in (("sub + while", looped(n)), ("G81 grid", drilled(n))):
            t_new, moves = best(read_new, text)
            print(f"{name + f' ({n})':>22} {moves:>8} {t_new:>9.3f} {1e6 * t_new / moves:>8.1f}")


if __name__ == "__main__":
    main()
