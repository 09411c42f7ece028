"""Time ``correct_region`` against a grid evaluation of the same leg-velocity constraint.

Run with ``python3 dev.py bench`` (or ``.venv/bin/python bench/bench_region.py``).
A plain script: it prints figures and asserts nothing.

The grid evaluator below is written here, from the problem file alone, and
shares no code with the package.  At each grid point (R1, r1) it takes, for
every leg, segment and velocity V (a = V / |V|), the exact worst case of
``|g(lambda)| = |AB(lambda).a| / |AB(lambda)|`` over lambda in [0, 1]: the
largest of ``|g|`` at lambda = 0, lambda = 1 and, when it lies in (0, 1), the
critical point ``lambda* = -c0 / c1`` of ``g`` (the numerator of ``g'`` is
``c0 + c1 lambda``; docs/derivation.md).  No lambda sampling: each grid point's
verdict is exact, so the grid's only error is its resolution.  Scalar products
are expanded in (R1, r1) so that each field is an outer sum over the grid; the
comparison with the region is fair to the grid.
"""

from __future__ import annotations

import math
import platform
import statistics
import time
import tomllib
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

import gough_design
from gough_design.demo import DEMO_TOML

Array = NDArray[np.float64]

#: The seed paper's times (SUN-4 workstation, about 1990).
SEED_FIG8_S = 59.89  # six legs on two circles, several segments
SEED_FIG5_S = 2.6  # one leg, one segment

#: One leg, one segment, one velocity: the kind of case of seed figures 3 and 5.
ONE_LEG_TOML = """\
title = "one leg, one segment"

[robot]
base_angles_deg     = [0]
platform_angles_deg = [40]

[plane]
R1 = [-2.0, 2.0]
r1 = [-2.0, 2.0]

[[segment]]
from = [-0.3, 0.1, 1.0]
to   = [ 0.4, 0.3, 1.2]
euler_deg = [0, 0, 15]

[[constraint]]
kind = "leg_velocity"
max = 0.25
velocities = [[0.3, 0.1, 0.2]]
"""


# --- the independent grid evaluator ------------------------------------------------


def _dirs(angles_deg: list[float]) -> Array:
    a = np.radians(np.asarray(angles_deg, float))
    return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)


class GridEvaluator:
    """Exact leg-velocity verdict on a grid of designs, read from a problem file.

    Only what the two bench problems use: joints on two circles (angles),
    segments with a fixed orientation, one ``leg_velocity`` constraint with a
    single bound.  Conventions of docs/format.md: ``AB = P + r1 w - R1 u``
    with ``w = Rot v``.
    """

    def __init__(self, doc: Mapping[str, Any]) -> None:
        self.u = _dirs(doc["robot"]["base_angles_deg"])
        self.v = _dirs(doc["robot"]["platform_angles_deg"])
        (c,) = doc["constraint"]
        assert c["kind"] == "leg_velocity" and not isinstance(c["max"], list)
        self.bound = float(c["max"])
        self.velocities = np.asarray(c["velocities"], float)
        self.segments = []
        for s in doc["segment"]:
            rot = Rotation.from_euler(
                s.get("euler_seq", "xyz"), s.get("euler_deg", [0, 0, 0]), degrees=True
            ).as_matrix()
            start = np.asarray(s["from"], float)
            self.segments.append((start, np.asarray(s["to"], float) - start, rot))

    def feasible(self, R1: Array, r1: Array) -> NDArray[np.bool_]:
        """Verdict on the grid ``R1 x r1``: shape ``(len(R1), len(r1))``."""
        R = R1[:, None]
        r = r1[None, :]
        ok = np.ones((R1.size, r1.size), bool)
        for u, v in zip(self.u, self.v, strict=True):
            for P0, d, rot in self.segments:
                w = rot @ v
                # X0 = P0 + r1 w - R1 u:  |X0|^2 and X0.d as fields over the grid
                xx = (
                    (R * R) * (u @ u)
                    + (r * r) * (w @ w)
                    - 2 * (R * r) * (u @ w)
                    - 2 * R * (u @ P0)
                    + 2 * r * (w @ P0)
                    + P0 @ P0
                )
                xd = -R * (u @ d) + r * (w @ d) + P0 @ d
                dd = d @ d
                xx1 = xx + 2 * xd + dd  # |X0 + d|^2
                for V in self.velocities:
                    a = V / np.linalg.norm(V)
                    level = self.bound / np.linalg.norm(V)
                    if level >= 1:
                        continue  # |leg speed| <= |V| always
                    xa = -R * (u @ a) + r * (w @ a) + P0 @ a
                    da = d @ a
                    c0 = da * xx - xa * xd
                    c1 = da * xd - xa * dd
                    # Squared comparisons: |g| <= level  <=>  (X.a)^2 <= level^2 |X|^2.
                    lev2 = level * level
                    ok &= xa * xa <= lev2 * xx
                    ok &= (xa + da) ** 2 <= lev2 * xx1
                    with np.errstate(divide="ignore", invalid="ignore"):
                        lam = -c0 / c1
                    inside = (lam > 0) & (lam < 1)
                    lam = np.where(inside, lam, 0.0)
                    xs = xa + lam * da
                    xxs = xx + lam * (2 * xd + lam * dd)
                    ok &= ~inside | (xs * xs <= lev2 * xxs)
        return ok


def cell_centres(lo: float, hi: float, n: int) -> Array:
    h = (hi - lo) / n
    return lo + h * (np.arange(n) + 0.5)


# --- timing ---------------------------------------------------------------------------


#: Seconds of untimed runs before each timing (at least one run): the machine's state at
#: the start of a timing must be the one its runs leave (see :func:`timings`).
WARM_UP_S = 0.5


def warm_up(fn: Callable[[], object], seconds: float = WARM_UP_S) -> None:
    """Run ``fn`` untimed until ``seconds`` have passed (at least once)."""
    end = time.perf_counter() + seconds
    fn()
    while time.perf_counter() < end:
        fn()


def timings(fn: Callable[[], object], runs: int, cpu: list[float] | None = None) -> list[float]:
    """Wall seconds of ``runs`` runs of ``fn`` after :func:`warm_up` (CPU seconds into ``cpu``).

    The warm-up runs for a fixed time, not once: the demo's headline used to
    follow a single untimed run at the start of the process and printed
    51-53 ms on an idle machine where the tolerance table of the same process,
    after seconds of work, printed 25 ms for the same call (and a direct
    timing 24-27 ms).  The call is the same in both places (the default
    tolerance is the table's 1e-6 row to the bit), and so is the code's
    state: measured in CPU time, the headline and the table's row agree
    within 12 % (load 2-3); a fresh ``demo_problem()`` per call gives the same
    time (no cache keyed by the problem helps); no collection of the oldest
    generation runs during its runs (0.01 ms of collection per call); its page
    faults are a few dozen per call.  What is left is the machine's state in
    the first second of the process, after an idle spell on a shared virtual
    machine (its clock; not reproduced here, the machine was never idle while
    this was written).  Hence the fixed warm-up, the default tolerance timed
    again after the table, and :func:`machine_speed` before the headline and
    the table, which shows any such drift.
    """
    warm_up(fn)
    times = []
    for _ in range(runs):
        t, c = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t)
        if cpu is not None:
            cpu.append(time.process_time() - c)
    return times


def _fixed_work() -> float:
    total = 0.0
    for i in range(100_000):
        total += i * 0.5
    return total


def machine_speed() -> float:
    """Median wall seconds of a fixed piece of pure-Python work (7 runs, some 5 ms each):
    printed next to the timings, it shows the machine's own speed changing during a run."""
    return statistics.median(timings(_fixed_work, runs=7))


def median_time(fn: Callable[[], object], runs: int) -> float:
    return statistics.median(timings(fn, runs))


def paired_ratio(fast: Callable[[], object], slow: Callable[[], object], pairs: int) -> float:
    """Median over interleaved pairs of runs of ``time(slow) / time(fast)``.

    The machines are shared: a burst of load that lands on one block of runs
    skews a ratio of two separate medians.  Runs taken in pairs, in
    alternating order, see the same load.  Each timed run follows an untimed
    run of the same function: right after the grid (160 000 points, arrays
    of megabytes) the region would start with cold caches, about 15% slower,
    which says nothing about either method.
    """
    ratios = []
    for k in range(pairs):
        order = (fast, slow) if k % 2 == 0 else (slow, fast)
        took = {}
        for fn in order:
            fn()  # warm-up: the caches as this function leaves them
            t = time.perf_counter()
            fn()
            took[fn] = time.perf_counter() - t
        ratios.append(took[slow] / took[fast])
    return statistics.median(ratios)


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:9.2f} ms"


def vertices(region: shapely.Geometry) -> int:
    return int(shapely.get_num_coordinates(region))


def bench(name: str, toml_text: str, seed_seconds: float, seed_figure: str) -> dict[str, float]:
    doc = tomllib.loads(toml_text)
    problem = gough_design.parse_problem(doc)
    plane = problem.plane
    diag = plane.diagonal
    grid = GridEvaluator(doc)
    print(f"\n### {name}")
    print(
        f"    {problem.robot.legs} legs, {len(problem.segments)} segments, "
        f"{len(grid.velocities)} velocities; plane R1 {list(plane.R1)}, r1 {list(plane.r1)}"
    )

    # The region at the default tolerance (1e-6 of the diagonal).
    speed_first = machine_speed()
    region_cpu: list[float] = []
    region_times = timings(lambda: gough_design.correct_region(problem), 15, region_cpu)
    t_region = statistics.median(region_times)
    region = gough_design.correct_region(problem)[None]
    tol = 1e-6 * diag

    # The 400 x 400 grid of cell centres.
    n = 400
    xs = cell_centres(*plane.R1, n)
    ys = cell_centres(*plane.r1, n)
    t_grid = median_time(lambda: grid.feasible(xs, ys), runs=7)
    ok = grid.feasible(xs, ys)
    paired = paired_ratio(
        lambda: gough_design.correct_region(problem), lambda: grid.feasible(xs, ys), pairs=11
    )

    # The grid that matches the default tolerance: half a cell = 1e-6 diagonal.
    cell = 2 * tol
    nx = math.ceil((plane.R1[1] - plane.R1[0]) / cell)
    ny = math.ceil((plane.r1[1] - plane.r1[0]) / cell)
    fine_x = cell_centres(*plane.R1, nx)
    fine_y = cell_centres(*plane.r1, ny)
    # Evaluated block by block (400 x 400 cells, the size that stays in cache):
    # time a few blocks spread over the plane and multiply by the block count.
    blocks = math.ceil(nx / n) * math.ceil(ny / n)
    block_times = []
    for fx, fy in ((0.0, 0.0), (0.5, 0.5), (0.9, 0.2)):
        i, j = int(fx * (nx - n)), int(fy * (ny - n))
        bx, by = fine_x[i : i + n], fine_y[j : j + n]
        block_times.append(median_time(lambda bx=bx, by=by: grid.feasible(bx, by), runs=3))
    t_block = statistics.median(block_times)
    t_fine = t_block * blocks

    print(
        f"    correct_region, default tolerance {tol:.3g}: {ms(t_region)}  (median of 15;"
        f" fastest {ms(min(region_times)).strip()};"
        f" CPU {ms(statistics.median(region_cpu)).strip()})"
    )
    print(f"      area {region.area:.6f}, {vertices(region)} vertices")
    print(f"    grid {n} x {n}:                     {ms(t_grid)}  (median of 7)")
    print(f"      ratio grid / region: {t_grid / t_region:8.1f}x")
    print(f"      ratio in 11 interleaved pairs of runs (median): {paired:.1f}x")
    print(
        f"    grid {nx} x {ny} (cell {cell:.3g} = 2e-6 diagonal, the same accuracy):"
        f"\n      EXTRAPOLATED, not run: {t_fine:.4g} s = {blocks} blocks of {n} x {n} cells"
        f" x {ms(t_block).strip()} per block (median over 3 blocks of the fine grid)"
    )
    print(f"      ratio grid / region: {t_fine / t_region:8.3g}x")
    print(
        f"    seed paper ({seed_figure}, SUN-4): {seed_seconds} s;"
        f" ratio seed / region: {seed_seconds / t_region:.0f}x (different machine and decade)"
    )

    # Region against the 400 x 400 grid: both verdicts are exact at the cell
    # centres, so any disagreement must come from the region's discretisation
    # and lie within the tolerance of its boundary.
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = shapely.contains_xy(region, gx, gy)
    differ = inside != ok
    boundary = region.boundary
    dist = shapely.distance(boundary, shapely.points(gx.ravel(), gy.ravel())).reshape(gx.shape)
    h = max(xs[1] - xs[0], ys[1] - ys[0])
    cut = dist < h * math.sqrt(2) / 2
    grid_area = ok.sum() * (xs[1] - xs[0]) * (ys[1] - ys[0])
    far = float(dist[differ].max()) if differ.any() else 0.0
    print(f"    region vs {n} x {n} grid at cell centres:")
    print(
        f"      disagreeing cells: {int(differ.sum())} of {ok.size}"
        f" ({differ.mean():.2e}); farthest from the region's boundary: {far:.3g}"
        f" (tolerance {tol:.3g})"
    )
    print(
        f"      cells within half a cell diagonal of the boundary (grid answer ambiguous):"
        f" {int(cut.sum())} ({cut.mean():.2%})"
    )
    print(
        f"      area: region {region.area:.6f}, grid {grid_area:.6f}"
        f" (grid error {abs(grid_area - region.area) / region.area:.2%})"
    )

    speed_table = machine_speed()
    print("    time and vertices vs tolerance:")
    print("      tolerance/diag     time   vertices         area")
    for rel in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        t = median_time(lambda rel=rel: gough_design.correct_region(problem, rel * diag), runs=7)
        r = gough_design.correct_region(problem, rel * diag)[None]
        print(f"      {rel:14.0e} {ms(t)} {vertices(r):10d} {r.area:12.7f}")
    again = median_time(lambda: gough_design.correct_region(problem), runs=15)
    print(
        f"    the default tolerance again, after the table: {ms(again).strip()}"
        f" (headline {ms(t_region).strip()}: {again / t_region:.2f}x)"
    )
    print(
        f"    machine speed (a fixed loop): {ms(speed_first).strip()} before the headline,"
        f" {ms(speed_table).strip()} before the table ({speed_table / speed_first:.2f}x)"
    )
    return {"region": t_region, "grid": t_grid, "fine": t_fine, "paired": paired}


def main() -> None:
    print("bench_region: correct_region vs a numpy grid (leg-velocity constraint)")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, shapely "
        f"{shapely.__version__}, {platform.machine()}, {platform.processor() or 'cpu ?'}"
    )
    demo = bench("demo (gough_design.demo_problem)", DEMO_TOML, SEED_FIG8_S, "figure 8")
    one = bench("one leg, one segment", ONE_LEG_TOML, SEED_FIG5_S, "figure 5")
    print("\n### targets")
    verdict = "met" if demo["region"] < 0.050 else "MISSED"
    took = ms(demo["region"]).strip()
    print(f"    demo under 50 ms at the default tolerance: {took} ({verdict})")
    ratio, paired = demo["grid"] / demo["region"], demo["paired"]
    verdict = "met" if paired >= 10 else "MISSED"
    print(
        f"    demo at least 10x faster than the 400 x 400 grid: {paired:.1f}x in interleaved"
        f" pairs ({verdict}); {ratio:.1f}x as a ratio of the two medians"
    )
    print(f"    one leg, one segment: {ms(one['region']).strip()} (seed: {SEED_FIG5_S} s)")


if __name__ == "__main__":
    main()
