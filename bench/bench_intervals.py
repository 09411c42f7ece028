"""Codac 2 against the numpy interval kernels, on the engine's own function.

The function is the hot one of the benchmark problem (bench/ranges_twist.toml):
the leg speed of a Gough robot for a twist, with the platform's orientation
in a range of Euler angles, over boxes of the eight variables (R1, r1,
lambda, t2, t3, three angles).  Both sides evaluate the same boxes:

* natural extension: codac ``AnalyticFunction.eval(NATURAL, box)`` per box,
  numpy ``Model.natural`` over the whole batch;
* centered form and gradient (what branch and bound needs): codac
  ``eval(CENTERED, box)`` + ``diff(box)`` per box, numpy ``Model.evaluate``.

Run: ``.venv/bin/python bench/bench_intervals.py``.  Prints microseconds per
box and the ratio codac / numpy.
"""

from __future__ import annotations

import time
from pathlib import Path

import codac
import numpy as np

from gough_design import load_problem
from gough_design.certify.intervals import Interval
from gough_design.certify.models import Model

HERE = Path(__file__).parent


def codac_function(model: Model, t: int) -> codac.AnalyticFunction:
    """The target's objective as a codac expression over z = (R1, r1, lambda, -, -, a1, a2, a3)."""
    T = model.targets
    p = {k: v[np.array([t])] for k, v in T.params.items()}
    u, v = p["u"][0], p["v"][0]
    P0, d = p["start"][0], p["disp"].mid[0]
    V = p["V"][0]
    om = p["omega"].mid[0]
    seq = model.groups[int(T.group[t])].seq
    z = codac.VectorVar(8)
    R1, r1, lam = z[0], z[1], z[2]
    k = np.pi / 180

    def rot(axis: int, a, x):  # type: ignore[no-untyped-def]
        ca, sa = codac.cos(a * k), codac.sin(a * k)
        X, Y, Z = x
        if axis == 0:
            return (X, ca * Y - sa * Z, sa * Y + ca * Z)
        if axis == 1:
            return (ca * X + sa * Z, Y, ca * Z - sa * X)
        return (ca * X - sa * Y, sa * X + ca * Y, Z)

    w = (float(v[0]), float(v[1]), float(v[2]))
    for i in range(3):
        w = rot("xyz".index(seq[i]), z[5 + i], w)
    AB = [P0[i] + lam * d[i] + r1 * w[i] - R1 * u[i] for i in range(3)]
    turn = [om[1] * w[2] - om[2] * w[1], om[2] * w[0] - om[0] * w[2], om[0] * w[1] - om[1] * w[0]]
    Vp = [V[i] + r1 * turn[i] for i in range(3)]
    num = AB[0] * Vp[0] + AB[1] * Vp[1] + AB[2] * Vp[2]
    norm = codac.sqrt(codac.sqr(AB[0]) + codac.sqr(AB[1]) + codac.sqr(AB[2]))
    return codac.AnalyticFunction([z], num / norm)


def random_boxes(model: Model, t: int, n: int, rng: np.random.Generator) -> tuple:
    T = model.targets
    lo0, hi0 = T.box_lo[t].copy(), T.box_hi[t].copy()
    lo0[:2], hi0[:2] = (0.0, 0.0), (2.0, 2.0)
    span = hi0 - lo0
    a = lo0 + rng.random((n, 8)) * span * (15 / 16)
    return a, a + span / 16


def timed(fn, repeat: int = 3) -> float:  # type: ignore[no-untyped-def]
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    problem = load_problem(HERE / "ranges_twist.toml")
    model = Model(problem, range(problem.robot.legs), for_pave=True)
    T = model.targets
    groups = [model.groups[g] for g in T.group]
    t = next(i for i, g in enumerate(groups) if g.family == "twist" and T.sign[i] > 0)
    rng = np.random.default_rng(1)
    n_codac, n_numpy = 2000, 50000
    lo, hi = random_boxes(model, t, n_numpy, rng)
    tg = np.full(n_numpy, t)
    f = codac_function(model, t)
    cboxes = [
        codac.IntervalVector([[a, b] for a, b in zip(lo[i], hi[i], strict=True)])
        for i in range(n_codac)
    ]

    # Same boxes, same function: the enclosures must overlap (both are valid).
    nat = model.natural(tg[:50], lo[:50], hi[:50])
    for i in range(50):
        c = f.eval(codac.EvalMode.NATURAL, cboxes[i])
        assert c.lb() <= nat.hi[i] and nat.lo[i] <= c.ub(), (i, c, nat[i])

    rows = []
    t_cn = timed(lambda: [f.eval(codac.EvalMode.NATURAL, b) for b in cboxes]) / n_codac
    t_nn = timed(lambda: model.natural(tg, lo, hi)) / n_numpy
    rows.append(("natural extension", t_cn, t_nn))
    t_cc = (
        timed(lambda: [(f.eval(codac.EvalMode.CENTERED, b), f.diff(b)) for b in cboxes]) / n_codac
    )
    t_nc = timed(lambda: model.evaluate(tg, lo, hi)) / n_numpy
    rows.append(("centered form + gradient", t_cc, t_nc))

    # Raw operations: one product of two intervals.
    a = [codac.Interval(x, y) for x, y in zip(lo[:n_codac, 0], hi[:n_codac, 0], strict=True)]
    b = [codac.Interval(x, y) for x, y in zip(lo[:n_codac, 1], hi[:n_codac, 1], strict=True)]
    ia, ib = Interval(lo[:, 0], hi[:, 0]), Interval(lo[:, 1], hi[:, 1])
    t_cm = timed(lambda: [x * y for x, y in zip(a, b, strict=True)]) / n_codac
    t_nm = timed(lambda: ia * ib) / n_numpy
    rows.append(("one interval product", t_cm, t_nm))

    print(
        f"function: leg speed for a twist, orientation range; {n_numpy} boxes for numpy, "
        f"{n_codac} for codac {codac.version.__version__}"
    )
    print(f"{'':28s} {'codac us/box':>13s} {'numpy us/box':>13s} {'codac/numpy':>12s}")
    for name, c, nmp in rows:
        print(f"{name:28s} {c * 1e6:13.3f} {nmp * 1e6:13.3f} {c / nmp:12.1f}")


if __name__ == "__main__":
    main()
