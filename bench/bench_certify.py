"""The certified engine's speed: ``verify`` and ``pave`` on the issue's case.

The case (``ranges_twist.toml``): six legs, three segments, orientation
ranges of +-5 degrees on every Euler angle, one translation velocity and one
twist.  Targets of the issue:

* ``verify`` at E = 1e-6 (absolute, the speeds are about 0.3 to 0.9): under 2 s;
* ``pave`` at E = 1/256 of the plane's larger side: under 60 s and 1 GiB.

Memory: the process's peak resident set (``resource.getrusage``, the Python
interpreter and libraries included) and the peak of Python allocations
during ``pave`` alone (``tracemalloc``, numpy arrays included; a second run,
since tracing slows it down).  The codac line multiplies pave's number of
item evaluations by codac's time per box (centered form + gradient) on the
same function, measured here on a sample: what the same algorithm would
cost on codac.

Run: ``.venv/bin/python bench/bench_certify.py``.  Prints figures only.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from gough_design import LegVelocity, demo_problem, load_problem
from gough_design.certify import pave, verify

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def bench_verify(problem, eps: float) -> tuple[int, int]:  # type: ignore[no-untyped-def]
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    designs = [
        (x0 + fx * (x1 - x0), y0 + fy * (y1 - y0))
        for fx in (0.1, 0.5, 0.9)
        for fy in (0.1, 0.5, 0.9)
    ]
    verify(problem, *designs[0], eps=eps)  # warm-up
    times, widths, verdicts, items = [], [], [], []
    for d in designs:
        t0 = time.perf_counter()
        answer = verify(problem, *d, eps=eps)
        times.append(time.perf_counter() - t0)
        items.append((answer["stats"]["evaluations"], answer["stats"]["point_evaluations"]))
        q = answer["constraints"][0].get("max_speed")  # absent where some pose is unreachable
        widths.append(q["width"] if q and q["converged"] else (0.0 if not q else float("nan")))
        verdicts.append(answer["verdict"])
    print(f"  verify, E = {eps:g}, 9 designs on a 3 x 3 grid of the plane:")
    print(
        f"    median {statistics.median(times):.3f} s, max {max(times):.3f} s "
        f"(target under 2 s: {'met' if max(times) < 2 else 'MISSED'})"
    )
    print(
        f"    widest enclosure {max(widths):.2g} (all <= E: {all(w <= eps for w in widths)}); "
        f"verdicts {', '.join(sorted(set(verdicts)))}"
    )
    worst = max(items)
    print(f"    at most {worst[0]} boxes (gradient) and {worst[1]} points evaluated for one design")
    return worst


def bench_pave(problem, label: str, parts: int = 256) -> int:  # type: ignore[no-untyped-def]
    (x0, x1), (y0, y1) = problem.plane.R1, problem.plane.r1
    eps = max(x1 - x0, y1 - y0) / parts
    before = peak_rss_mib()
    t0 = time.perf_counter()
    paving = pave(problem, eps)
    elapsed = time.perf_counter() - t0
    after = peak_rss_mib()
    tracemalloc.start()
    pave(problem, eps)
    _, traced = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    boxes = sum(len(paving[k]) for k in paving)
    areas = {c: sum(paving.area(k, c) for k in paving) for c in ("inner", "boundary", "outer")}
    print(f"  pave {label}, E = 1/{parts} of the larger side ({eps:g}):")
    print(
        f"    {elapsed:.2f} s; {boxes} boxes; areas inner {areas['inner']:.4g}, "
        f"boundary {areas['boundary']:.4g}, outer {areas['outer']:.4g}"
    )
    print(
        f"    peak RSS of the process {after:.0f} MiB (before pave {before:.0f} MiB); "
        f"peak traced allocations of pave {traced / 2**20:.0f} MiB"
    )
    print(
        f"    {paving.stats['evaluations']} item evaluations in {paving.stats['rounds']} rounds, "
        f"at most {paving.stats['peak_items']} items open at once"
    )
    return int(paving.stats["evaluations"]), elapsed


def codac_cost_per_box(problem) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Seconds per item (box, centered form, gradient, centre value) and per point."""
    import codac
    from bench_intervals import codac_function, random_boxes

    from gough_design.certify.models import Model

    model = Model(problem, range(problem.robot.legs), for_pave=True)
    T = model.targets
    t = next(
        i for i, g in enumerate(T.group) if model.groups[g].family == "twist" and T.sign[i] > 0
    )
    f = codac_function(model, t)
    lo, hi = random_boxes(model, t, 300, np.random.default_rng(0))
    mid = 0.5 * (lo + hi)
    t0 = time.perf_counter()
    # What one item costs the engine: its box from numpy rows, the centered form,
    # the gradient, and the value at the centre.
    for i in range(len(lo)):
        b = codac.IntervalVector([[a, c] for a, c in zip(lo[i], hi[i], strict=True)])
        f.eval(codac.EvalMode.CENTERED, b)
        f.diff(b)
        f.eval(codac.EvalMode.NATURAL, codac.IntervalVector([[m, m] for m in mid[i]]))
    per_item = (time.perf_counter() - t0) / len(lo)
    t0 = time.perf_counter()
    for i in range(len(lo)):
        f.eval(codac.EvalMode.NATURAL, codac.IntervalVector([[m, m] for m in mid[i]]))
    return per_item, (time.perf_counter() - t0) / len(lo)


def main() -> None:
    import numpy
    import scipy

    print("bench_certify: the certified engine (verify, pave)")
    print(
        f"python {platform.python_version()}, numpy {numpy.__version__}, "
        f"scipy {scipy.__version__}, {platform.machine()}, {os.cpu_count()} CPUs"
    )
    base = load_problem(HERE / "ranges_twist.toml")
    per_box, per_point = codac_cost_per_box(base)
    speed = base.constraints[0]
    # The file's bound (0.32) leaves 3 % of the plane correct; 0.45 about half of it.
    for bound in (float(speed.max[0]), 0.45):
        problem = dataclasses.replace(
            base, constraints=(LegVelocity(bound, speed.velocities, speed.twists),)
        )
        print(f"case: {problem.title}, speed bound {bound}")
        print(f"    {problem.robot.legs} legs, {len(problem.segments)} segments")
        boxes, points = bench_verify(problem, 1e-6)
        print(
            f"  the same verify on codac ({per_box * 1e3:.2f} ms per box, {per_point * 1e3:.2f} ms "
            f"per point): about {boxes * per_box + points * per_point:.1f} s for that design"
        )
        evaluations, elapsed = bench_pave(problem, "ranges_twist")
        met = elapsed < 60 and peak_rss_mib() < 1024
        print(f"    target under 60 s and 1 GiB: {'met' if met else 'MISSED'}")
        print(
            f"  the same pave on codac ({per_box * 1e3:.2f} ms per item: box, centered form, "
            f"gradient, centre value): about {evaluations * per_box:.0f} s for its "
            f"{evaluations} items (numpy: {elapsed:.1f} s)"
        )
    print("other problems:")
    bench_pave(demo_problem(), "demo (fixed orientations, translations)")
    sliding = load_problem(HERE.parent / "docs" / "examples" / "sliding.toml")
    bench_pave(sliding, "docs/examples/sliding.toml (sliding robot, a range, a twist, a box)")
    bench_verify(sliding, 1e-6)


if __name__ == "__main__":
    main()
