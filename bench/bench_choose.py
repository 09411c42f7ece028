"""Timings of ``tightest`` and ``choose`` on the demo problem (targets: 1 s and 5 s).

    PYTHONPATH=src python bench/bench_choose.py [--pocket] [--walk [MOVES]]

``--pocket`` also times ``choose`` on docs/examples/pocket.toml (356 moves,
3916 sampled poses, 3539 of them distinct) and its sampled features with
and without the shortcuts (equal poses once, the eigenvalue screen), in the
same process (CPU and wall time: the machine is shared).

``--walk`` (issue 16 item 8) times ``choose`` with 2000 nodes on a smooth
random walk of MOVES moves (default 2000; the walk of tests/test_relevance.py,
a feed on every move, leg_velocity along the path and leg_length), then the
same with a leg_stroke constraint, the node count asked and got, an empty
region on the same path (a feed ten times higher), and the exact features
(stroke and every ratio) pruned against every move at every node (the
unpruned path, :class:`WorstCase` over all rows) in the same process, with
their ratio.  On MOVES / 4 moves (on MOVES too with ``--full``: some 200 s of
CPU) ``choose`` is also run with the conditioning of every node over every
pose (the code before :class:`~gough_design.features.LazyConditioning`), with
the CPU ratio, whether the chosen node and the exact values agree, and how far
below the full values the lower bounds are.

Each is run once to warm caches, then timed as the median of a few runs.
``choose`` is timed as the computation (region, 2000 nodes, every feature,
the check) and separately with the files (figures, report) written.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from gough_design import demo_problem  # noqa: E402
from gough_design.choose import choose  # noqa: E402
from gough_design.choose_settings import ChooseSettings  # noqa: E402
from gough_design.report import write_choice  # noqa: E402
from gough_design.tightest import tightest  # noqa: E402


def median_time(run, repeat: int = 5) -> float:
    run()
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main() -> None:
    p = demo_problem()
    settings = ChooseSettings(leg_length_error=1e-3, wrenches=[[0, 0, -100, 0, 0, 0]])
    t = median_time(lambda: tightest(p, 1))
    print(f"tightest demo constraint 1: {t:.3f} s (target 1 s)")
    c = choose(p, 2000, settings=settings)
    t = median_time(lambda: choose(p, 2000, settings=settings), repeat=3)
    print(f"choose demo, {len(c.R1)} nodes, computation: {t:.3f} s (target 5 s)")
    with tempfile.TemporaryDirectory() as d:
        t = median_time(
            lambda: write_choice(choose(p, 2000, settings=settings), d, "demo"), repeat=3
        )
    print(f"choose demo, {len(c.R1)} nodes, with figures and report: {t:.3f} s")
    if "--pocket" in sys.argv:
        pocket()


def pocket() -> None:
    from gough_design.choose import design_nodes
    from gough_design.features import sampled_features
    from gough_design.load import load_problem
    from gough_design.region import correct_region

    path = Path(__file__).resolve().parent.parent / "docs" / "examples" / "pocket.toml"
    p = load_problem(path)
    print(f"load average {os.getloadavg()[0]:.1f}")
    cpu, wall = time.process_time(), time.perf_counter()
    c = choose(p, 2000)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    print(f"choose pocket, {len(c.R1)} nodes: {wall:.1f} s wall, {cpu:.1f} s CPU")
    pts = design_nodes(correct_region(p)[None], 2000)[::7]
    for fast in (False, True, False, True):
        cpu, wall = time.process_time(), time.perf_counter()
        sampled_features(p, pts[:, 0], pts[:, 1], dedupe=fast, screen=fast)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        what = "distinct poses, screened" if fast else "every pose, an SVD each"
        print(f"  sampled features, {len(pts)} nodes, {what}: {wall:.2f} s, {cpu:.2f} s CPU")
    print(f"load average {os.getloadavg()[0]:.1f}")


def walk_problem(moves: int, speed: float = 0.05, stroke: float | None = None):
    """The smooth random walk of tests/test_relevance.py with a feed on every move."""
    import dataclasses

    import numpy as np

    from gough_design import LegLength, LegVelocity, Segment
    from gough_design.constraints.leg_stroke import LegStroke

    rng = np.random.default_rng(3)
    lo, hi = np.array([-0.1, -0.1, 1.0]), np.array([0.1, 0.1, 1.1])
    p = (lo + hi) / 2
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    pts = [p]
    for _ in range(moves):
        d = d + 0.3 * rng.normal(size=3)
        d /= np.linalg.norm(d)
        q = p + 0.01 * d
        d = np.where((q < lo) | (q > hi), -d, d)
        p = np.clip(p + 0.01 * d, lo, hi)
        pts.append(p)
    t = np.arange(moves)
    euler = np.stack([3 * np.sin(t / 37), 2 * np.cos(t / 53), 5 * np.sin(t / 71)], axis=1)
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k], speed=speed) for k in range(moves))
    constraints: tuple = (
        LegVelocity(0.32, [[0.0, 0.0, 0.4]]),
        LegVelocity(0.1, np.zeros((0, 3)), along_path=True),
        LegLength(min=0.9, max=1.8),
    )
    if stroke is not None:
        constraints += (LegStroke(max=np.array([stroke])),)
    return dataclasses.replace(demo_problem(), segments=segments, constraints=constraints)


def walk(moves: int) -> None:
    import numpy as np

    from gough_design.choose import design_nodes
    from gough_design.constraints import LegLength
    from gough_design.errors import ProblemError
    from gough_design.features import WorstCase
    from gough_design.pruned import pruned_lengths, pruned_ratios
    from gough_design.region import correct_region

    print(f"load average {os.getloadavg()[0]:.1f}")
    p = walk_problem(moves)
    region = correct_region(p)[None]
    pts = design_nodes(region, 2000)
    x, y = pts[:, 0], pts[:, 1]
    X, Y = np.repeat(x[:, None], 6, 1), np.repeat(y[:, None], 6, 1)
    print(f"walk of {moves} moves: region area {region.area:.4f}, {len(pts)} nodes (2000 asked)")
    for c in (LegLength(max=1.0), *p.constraints):
        wc = WorstCase(c, p)
        started = time.perf_counter()
        fast = (
            pruned_lengths(wc, x, y)[1]
            if c.max is not None and c.kind == "leg_length" and c.min is None
            else pruned_ratios(wc, x, y)
        )
        t_fast = time.perf_counter() - started
        started = time.perf_counter()
        slow = (
            wc.lengths(X, Y)[1]
            if c.kind == "leg_length" and c.min is None
            else wc.ratios(X, Y).max(axis=1)
        )
        t_slow = time.perf_counter() - started
        name = "stroke lengths" if c.kind == "leg_length" and c.min is None else c.kind
        print(
            f"  {name}: pruned {t_fast:.2f} s, every move {t_slow:.2f} s "
            f"(x{t_slow / t_fast:.1f}), equal: {bool(np.array_equal(fast, slow))}",
            flush=True,
        )
    empty = walk_problem(moves, speed=5.0)
    wall = time.perf_counter()
    try:
        choose(empty, 2000)
    except ProblemError as exc:
        assert "empty" in exc.message
    print(f"  choose on an empty region (feed x100): {time.perf_counter() - wall:.1f} s wall")
    import importlib

    choose_module = importlib.import_module("gough_design.choose.search")
    lazy_pairs = choose_module.FULL_PAIRS
    for size in sorted({max(moves // 4, 1), moves}):
        for label, problem in (
            ("choose", walk_problem(size)),
            ("choose with a leg_stroke", walk_problem(size, stroke=0.5)),
        ):
            cpu, wall = time.process_time(), time.perf_counter()
            c = choose(problem, 2000)
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            exact = c.conditioning_exact
            how = "every node exact" if exact is None else f"{int(exact.sum())} nodes exact"
            print(
                f"  {label}, {size} moves: {len(c.R1)} nodes, {wall:.1f} s wall, {cpu:.1f} s CPU"
                f" (conditioning: {how}; load average {os.getloadavg()[0]:.1f})",
                flush=True,
            )
            if label == "choose" and (size < moves or "--full" in sys.argv) and exact is not None:
                # The old code: the conditioning of every node over every pose.
                choose_module.FULL_PAIRS = 10**18
                try:
                    cpu_f, wall_f = time.process_time(), time.perf_counter()
                    f = choose(problem, 2000)
                    cpu_f, wall_f = time.process_time() - cpu_f, time.perf_counter() - wall_f
                finally:
                    choose_module.FULL_PAIRS = lazy_pairs
                low, full = c.columns["conditioning"], f.columns["conditioning"]
                same = c.best == f.best and bool(np.array_equal(low[exact], full[exact]))
                below = bool(np.all(low <= full))
                gap = float(np.max(1 - low / full))
                print(
                    f"    every node over every pose: {wall_f:.1f} s wall, {cpu_f:.1f} s CPU "
                    f"(x{cpu_f / cpu:.1f} CPU); same node and exact values: {same}; lower "
                    f"bounds below the full values: {below}, largest relative gap {gap:.2e}",
                    flush=True,
                )
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
    if "--walk" in sys.argv:
        k = sys.argv.index("--walk")
        walk(int(sys.argv[k + 1]) if len(sys.argv) > k + 1 else 2000)
