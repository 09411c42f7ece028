"""Long paths and many boxes: ``correct_region`` against a grid of the same problem, and scaling.

Run with ``.venv/bin/python bench/bench_paths.py`` (``--quick`` skips 10^5
segments).  A plain script: it prints figures and asserts nothing.

The problem: the demo's six legs on two circles, a smooth random walk of
``n`` segments in a box of 0.2 x 0.2 x 0.1 (step 0.01, a small orientation
of its own on every segment), one velocity ``(0, 0, 0.4)`` with a bound of
0.32 and leg lengths in [0.9, 1.8].  The baseline, written here and sharing
no code with the package, is a 200 x 200 grid of exact pointwise worst
cases (ends, the critical point of the cosine, the foot of the
perpendicular), vectorised over the grid and chunked over segments.  Each
size of the table runs in a fresh process, so its peak resident memory
(``ru_maxrss``, imports included) is its own.
"""

from __future__ import annotations

import dataclasses
import json
import resource
import statistics
import subprocess
import sys
import time

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

import gough_design
from gough_design import Box, LegLength, LegVelocity, Segment, demo_problem

Array = NDArray[np.float64]

BOUND, VELOCITY, LMIN, LMAX = 0.32, (0.0, 0.0, 0.4), 0.9, 1.8


def walk(n: int, seed: int = 1, step: float = 0.01) -> tuple[Array, Array]:
    """A smooth random walk (direction turning a little each step) bouncing in a box."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-0.1, -0.1, 1.0]), np.array([0.1, 0.1, 1.1])
    p = (lo + hi) / 2
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    pts = np.empty((n + 1, 3))
    pts[0] = p
    noise = 0.3 * rng.normal(size=(n, 3))
    for k in range(n):
        d = d + noise[k]
        d /= np.linalg.norm(d)
        q = p + step * d
        d = np.where((q < lo) | (q > hi), -d, d)
        p = np.clip(p + step * d, lo, hi)
        pts[k + 1] = p
    t = np.arange(n)
    euler = np.stack([3 * np.sin(t / 37), 2 * np.cos(t / 53), 5 * np.sin(t / 71)], axis=1)
    return pts, euler


def path_problem(n: int) -> gough_design.Problem:
    pts, euler = walk(n)
    segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    return dataclasses.replace(
        demo_problem(),
        segments=segments,
        constraints=(LegVelocity(BOUND, [VELOCITY]), LegLength(LMIN, LMAX)),
    )


def boxes_problem(n: int) -> gough_design.Problem:
    """``n`` boxes of 4 cm along the walk (centres every 20 steps)."""
    pts, euler = walk(20 * n)
    boxes = tuple(Box(pts[20 * k] - 0.02, pts[20 * k] + 0.02, euler[20 * k]) for k in range(n))
    return dataclasses.replace(
        demo_problem(),
        segments=(),
        boxes=boxes,
        constraints=(LegVelocity(BOUND, [VELOCITY]), LegLength(LMIN, LMAX)),
    )


# --- the independent grid baseline --------------------------------------------------------


def grid_verdict(n: int, m: int = 200) -> NDArray[np.bool_]:
    """Exact verdict of the path problem on an m x m grid of cell centres, from the formulas."""
    pts, euler = walk(n)
    rot = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
    base = np.radians([-15, 15, 105, 135, 225, 255])
    plat = np.radians([-45, 45, 75, 165, 195, 285])
    h = 2.0 / m
    xs = (np.arange(m) + 0.5) * h
    R, r = np.meshgrid(xs, xs, indexing="ij")
    R, r = R.ravel(), r.ravel()
    a = np.asarray(VELOCITY) / np.linalg.norm(VELOCITY)
    level = BOUND / np.linalg.norm(VELOCITY)
    ok = np.ones(m * m, bool)
    P0, D = pts[:-1], pts[1:] - pts[:-1]
    for ab, ap in zip(base, plat, strict=True):
        u = np.array([np.cos(ab), np.sin(ab), 0.0])
        w_all = rot @ np.array([np.cos(ap), np.sin(ap), 0.0])
        for s0 in range(0, n, 16):
            P, d, w = P0[s0 : s0 + 16], D[s0 : s0 + 16], w_all[s0 : s0 + 16]
            X0 = P[:, None] + r[None, :, None] * w[:, None] - R[None, :, None] * u
            xx = np.einsum("sgi,sgi->sg", X0, X0)
            xd = np.einsum("sgi,si->sg", X0, d)
            xa = X0 @ a
            dd = np.einsum("si,si->s", d, d)[:, None]
            da = (d @ a)[:, None]
            x1 = xx + 2 * xd + dd
            ok &= np.all((xa * xa <= level**2 * xx) & ((xa + da) ** 2 <= level**2 * x1), axis=0)
            c0 = da * xx - xa * xd
            c1 = da * xd - xa * dd
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = -c0 / c1
            inside = (lam > 0) & (lam < 1)
            lam = np.where(inside, lam, 0.0)
            xs2 = xx + lam * (2 * xd + lam * dd)
            ok &= np.all(~inside | ((xa + lam * da) ** 2 <= level**2 * xs2), axis=0)
            foot = np.clip(-xd / dd, 0, 1)
            lmin2 = xx + foot * (2 * xd + foot * dd)
            ok &= np.all((lmin2 >= LMIN**2) & (np.maximum(xx, x1) <= LMAX**2), axis=0)
    return ok.reshape(m, m)


# --- one measured run, in its own process --------------------------------------------------


def _peak_mib() -> float:
    """This process's peak resident memory (VmHWM; ru_maxrss survives exec on Linux)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def one(kind: str, n: int) -> None:
    t = time.perf_counter()
    problem = path_problem(n) if kind == "path" else boxes_problem(n)
    load = time.perf_counter() - t
    t = time.perf_counter()
    region = gough_design.correct_region(problem)[None]
    took = time.perf_counter() - t
    rss = _peak_mib()
    print(json.dumps({"n": n, "load": load, "region": took, "rss_mib": rss, "area": region.area}))


def run_one(kind: str, n: int) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, __file__, "--one", kind, str(n)],
        capture_output=True,
        text=True,
        check=True,
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    quick = "--quick" in sys.argv
    print("bench_paths: long paths and many boxes (six legs, velocity + leg length)")

    demo = demo_problem()
    from gough_design.region import plane_region, resolve_tolerance

    tol = resolve_tolerance(demo, None)
    hooked, direct = [], []
    for _ in range(15):  # interleaved: the same load on both
        for fn, out in (
            (lambda: gough_design.correct_region(demo), hooked),
            (lambda: plane_region(demo, None, tol), direct),
        ):
            fn()
            t = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t)
    print(
        f"\ndemo (3 segments): correct_region {statistics.median(hooked) * 1e3:.1f} ms,"
        f" the engine without the relevance hook {statistics.median(direct) * 1e3:.1f} ms"
        " (medians of 15 interleaved runs)"
    )

    n = 1500
    problem = path_problem(n)
    gough_design.correct_region(problem)  # warm-up (imports, caches of other problems)
    problem = path_problem(n)
    t = time.perf_counter()
    region = gough_design.correct_region(problem)[None]
    t_region = time.perf_counter() - t
    t = time.perf_counter()
    ok = grid_verdict(n)
    t_grid = time.perf_counter() - t
    m = ok.shape[0]
    xs = (np.arange(m) + 0.5) * 2.0 / m
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    import shapely

    inside = shapely.contains_xy(region, gx, gy)
    print(f"\n{n} segments: region {t_region:.2f} s, grid 200 x 200 {t_grid:.2f} s")
    print(f"  ratio grid / region: {t_grid / t_region:.1f}x")
    print(
        f"  region vs grid at the 40 000 cell centres: {int((inside != ok).sum())} disagree;"
        f" area {region.area:.5f}, grid {ok.mean() * 4:.5f}"
    )

    print("\ntime and peak memory against the number of segments (each in a fresh process)")
    print("  segments   load s   region s   peak MiB   area")
    rows = []
    for n in (10, 100, 1000, 10_000) + (() if quick else (100_000,)):
        r = run_one("path", n)
        rows.append(r)
        print(
            f"  {n:8d} {r['load']:8.2f} {r['region']:10.2f} {r['rss_mib']:10.0f}   {r['area']:.5f}"
        )
    for a, b in zip(rows[:-1], rows[1:], strict=True):
        print(
            f"  x{b['n'] / a['n']:.0f} segments: region time x{b['region'] / a['region']:.1f},"
            f" peak memory x{b['rss_mib'] / a['rss_mib']:.1f}"
        )
    r = run_one("boxes", 50)
    print(
        f"\n50 boxes: region {r['region']:.2f} s, peak {r['rss_mib']:.0f} MiB, area {r['area']:.5f}"
    )


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--one":
        one(sys.argv[2], int(sys.argv[3]))
    else:
        main()
