"""``pave`` against codac 2's paving with separators (SIVIA), same problems, same eps.

Issue 18: codac's boundary area was 3-4x smaller than ours (it contracts its
boxes) and ``pave`` 66-171x faster.  Targets: with the contraction
(``pave(..., contracted=True)``, the default), boundary area no larger than
codac's at the same eps, and still at least 50x faster.

The problems: one leg of the demo robot (its first: base angle -15 deg,
platform angle -45 deg), (a) on the demo's first segment with its first
velocity, (b) on the demo's three segments with both velocities.  The
constraint is the demo's, ``|AB . V| / |AB| <= 0.32`` at every pose.

codac's side: for each segment and velocity, ``f(R1, r1, lambda) = AB . V /
|AB|`` (the same closed form as the engine's, lambda in [0, 1] along the
segment); the designs violating it at some pose are the projection over
lambda of ``SepNot(SepInverse(f, [-v, v]))`` (``SepProj``, its own eps on
lambda); the correct designs are ``SepNot`` of the union of the projections,
paved by ``codac.pave(X, sep, eps)``: boxes are bisected while wider than
eps, as ours.  codac's boundary area is that of its ``bound`` boxes.
``SepProj``'s eps is printed with each line (0.1 and 0.01: the finer, the
smaller codac's boundary and the slower).

Timings: CPU seconds of this process (``time.process_time``; the wall
seconds follow in brackets), ours the best of 3 runs after a warm-up, codac
one run; both in this process, one after the other.  The ratios are of CPU
times: on a machine shared with other jobs the wall times swing by 3x from
one run to the next, the CPU times far less.  Both engines run in one
thread.  Run: ``.venv/bin/python bench/bench_pave_codac.py [--quick]``
(needs the ``bench`` extra: ``pip install -e .[bench]``).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import tomllib

import codac
import numpy as np

from gough_design import Problem
from gough_design.certify import pave
from gough_design.certify.models import Model
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem


def one_leg(all_pieces: bool) -> Problem:
    d = tomllib.loads(DEMO_TOML)
    d["robot"] = {"base_angles_deg": [-15.0], "platform_angles_deg": [-45.0]}
    if not all_pieces:
        d["segment"] = d["segment"][:1]
        d["constraint"][0]["velocities"] = d["constraint"][0]["velocities"][:1]
    return parse_problem(d)


def codac_separator(problem: Problem, proj_eps: float) -> codac.SepBase:
    """The correct designs of a one-leg, fixed-orientation, leg-speed problem."""
    model = Model(problem, [0], for_pave=True)
    T = model.targets
    seps = []
    for t in range(len(T)):
        if T.sign[t] < 0:  # one separator per segment and velocity covers both signs
            continue
        u = T.params["u"][t]
        w = T.params["w_fixed"].mid[t]
        P0 = T.params["start"][t]
        disp = T.params["disp"].mid[t]
        V = T.params["V"][t]
        z = codac.VectorVar(3)  # R1, r1, lambda
        AB = [P0[i] + z[2] * disp[i] + z[1] * w[i] - z[0] * u[i] for i in range(3)]
        num = AB[0] * V[0] + AB[1] * V[1] + AB[2] * V[2]
        norm = codac.sqrt(codac.sqr(AB[0]) + codac.sqr(AB[1]) + codac.sqr(AB[2]))
        f = codac.AnalyticFunction([z], num / norm)
        v = float(T.thr_lo[t])
        bad = codac.SepNot(codac.SepInverse(f, codac.Interval(-v, v)))
        seps.append(codac.SepProj(bad, [0, 1], codac.IntervalVector([[0.0, 1.0]]), proj_eps))
    union = seps[0]
    for s in seps[1:]:
        union = union | s
    return codac.SepNot(union)


def codac_pave(problem: Problem, eps: float, proj_eps: float) -> tuple[float, float, float, float]:
    """CPU seconds, inner area, boundary area, wall seconds."""
    sep = codac_separator(problem, proj_eps)
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    X = codac.IntervalVector([[x0, x1], [y0, y1]])
    w0, t0 = time.perf_counter(), time.process_time()
    result = codac.pave(X, sep, eps)
    elapsed, wall = time.process_time() - t0, time.perf_counter() - w0

    def area(boxes: list[codac.IntervalVector]) -> float:
        return float(sum(b[0].diam() * b[1].diam() for b in boxes))

    return (
        elapsed,
        area(result.boxes(codac.PavingInOut.inner)),
        area(result.boxes(codac.PavingInOut.bound)),
        wall,
    )


def ours(problem: Problem, eps: float, contracted: bool) -> tuple[float, float, float, float]:
    """CPU seconds (best of 3), inner area, boundary area, wall seconds (best of 3)."""
    pave(problem, eps, contracted=contracted)  # warm-up
    best, best_wall = np.inf, np.inf
    for _ in range(3):
        w0, t0 = time.perf_counter(), time.process_time()
        paving = pave(problem, eps, contracted=contracted)
        best = min(best, time.process_time() - t0)
        best_wall = min(best_wall, time.perf_counter() - w0)
    return best, paving.area(None, "inner"), paving.area(None, "boundary"), best_wall


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="eps = 1/32 of the side only")
    args = parser.parse_args()
    print("bench_pave_codac: pave (contracted and not) against codac's SIVIA, same eps")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"codac {codac.version.__version__}, {platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    header = (
        f"{'case':34s} {'eps':>8s} {'engine':>22s} {'CPU s':>8s} {'(wall)':>8s} {'inner':>8s} "
        f"{'boundary':>9s} {'codac/ours time':>15s} {'ours/codac bdry':>15s}"
    )
    print(header)
    met = {0.1: True, 0.01: True}
    parts_list = (32,) if args.quick else (32, 64)
    for label, problem in (
        ("one leg, 1 segment, 1 velocity", one_leg(False)),
        ("demo's first leg (3 seg., 2 vel.)", one_leg(True)),
    ):
        for parts in parts_list:
            eps = 2.0 / parts
            plain = ours(problem, eps, False)
            mine = ours(problem, eps, True)
            print(
                f"{label:34s} {'1/' + str(parts):>8s} {'pave, not contracted':>22s} "
                f"{plain[0]:8.3f} {plain[3]:8.3f} {plain[1]:8.4f} {plain[2]:9.4f}"
            )
            print(
                f"{'':34s} {'':>8s} {'pave, contracted':>22s} "
                f"{mine[0]:8.3f} {mine[3]:8.3f} {mine[1]:8.4f} {mine[2]:9.4f}"
            )
            for proj_eps in (0.1, 0.01):
                c = codac_pave(problem, eps, proj_eps)
                speed = c[0] / mine[0]
                area = mine[2] / c[2]
                print(
                    f"{'':34s} {'':>8s} {'codac, SepProj ' + str(proj_eps):>22s} "
                    f"{c[0]:8.3f} {c[3]:8.3f} {c[1]:8.4f} {c[2]:9.4f} {speed:14.0f}x {area:15.2f}"
                )
                print(
                    f"{'':34s} {'':>8s} {'(not contracted)':>22s} {'':8s} {'':8s} {'':8s} {'':9s} "
                    f"{c[0] / plain[0]:14.0f}x {plain[2] / c[2]:15.2f}"
                )
                met[proj_eps] &= speed >= 50 and area <= 1.0
    for proj_eps, ok in met.items():
        print(
            f"targets against codac with SepProj eps {proj_eps} (contracted: boundary <= "
            f"codac's, >= 50x faster, every line): {'met' if ok else 'MISSED'}"
        )


if __name__ == "__main__":
    main()
