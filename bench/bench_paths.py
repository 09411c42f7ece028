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
import os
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


def feeds(n: int) -> Array:
    """The path's speed on each segment: a feed varying smoothly, above the bound at times."""
    t = np.arange(n)
    return np.asarray(0.25 + 0.08 * np.sin(t / 29.0) * np.cos(t / 113.0))


def path_problem(n: int, along: bool = False) -> gough_design.Problem:
    """The walk; ``along``: each segment has its feed, checked by a path velocity too."""
    pts, euler = walk(n)
    if along:
        f = feeds(n).tolist()
        segments = tuple(Segment(pts[k], pts[k + 1], euler[k], speed=f[k]) for k in range(n))
    else:
        segments = tuple(Segment(pts[k], pts[k + 1], euler[k]) for k in range(n))
    return dataclasses.replace(
        demo_problem(),
        segments=segments,
        constraints=(LegVelocity(BOUND, [VELOCITY], along_path=along), LegLength(LMIN, LMAX)),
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


def pocket_gcode(rings: int = 25, levels: int = 12) -> str:
    """A contour-parallel pocket program: ``levels`` depths, ``rings`` rounded rectangles each.

    Millimetres (G21), absolute (G90); each ring is four G1 sides and four
    G3 corner arcs (I/J form, radius 5 mm), stepping out 1 mm per ring from
    a 10 x 0 mm slot to 60 x 40 mm; a plunge at F150, cuts at F600 (10 mm/s),
    a finishing pass along a wavy wall of 400 short G1 moves per level, G0
    retracts.  Several thousand moves (the arcs are chorded on top).
    """
    out = ["%", "(bench pocket)", "G21 G90 G17", "G0 Z5"]
    for lv in range(1, levels + 1):
        z = -0.5 * lv
        out += ["G0 X-5 Y-5", f"G1 Z{z:.3f} F150"]
        for k in range(rings):
            hx, hy, rc = 5 + k, 0 + k * 0.8, 5.0
            out += [
                f"G1 X{-hx:.3f} Y{-hy - rc:.3f} F600",
                f"G1 X{hx:.3f}",
                f"G3 X{hx + rc:.3f} Y{-hy:.3f} I0 J{rc:.3f}",
                f"G1 Y{hy:.3f}",
                f"G3 X{hx:.3f} Y{hy + rc:.3f} I{-rc:.3f} J0",
                f"G1 X{-hx:.3f}",
                f"G3 X{-hx - rc:.3f} Y{hy:.3f} I0 J{-rc:.3f}",
                f"G1 Y{-hy:.3f}",
                f"G3 X{-hx:.3f} Y{-hy - rc:.3f} I{rc:.3f} J0",
            ]
        # The finishing pass: a wavy wall, in short moves.
        t = np.linspace(0, 2 * np.pi, 401)[1:]
        wall = 30 + 0.3 * np.sin(12 * t)
        for x, y in zip(wall * np.cos(t), 0.7 * wall * np.sin(t), strict=True):
            out.append(f"G1 X{x:.4f} Y{y:.4f} F480")
        out.append("G0 Z5")
    out += ["M30", "%"]
    return "\n".join(out) + "\n"


POCKET_TOML = """title = "bench: a generated pocket program (millimetres)"
[robot]
base_angles_deg     = [-15, 15, 105, 135, 225, 255]
platform_angles_deg = [-45, 45, 75, 165, 195, 285]
[plane]
R1 = [200.0, 1200.0]
r1 = [50.0, 600.0]
[[trajectory]]
file = "pocket.ngc"
origin = [0.0, 0.0, 600.0]
tool_offset = [0.0, 0.0, -150.0]
euler_deg = [0, 0, 0]
rapid_speed = 10.0
arc_tolerance = 0.01
[[constraint]]
kind = "leg_velocity"
max = 8.0
velocities = [[0.0, 0.0, 9.0]]
along_path = true
[[constraint]]
kind = "leg_length"
min = 650.0
max = 1100.0
"""


def gcode_problem(rings: int) -> gough_design.Problem:
    """Write the generated program and its problem file in a temporary folder, and load them."""
    import tempfile
    from pathlib import Path

    from gough_design.load import load_problem

    folder = Path(tempfile.mkdtemp(prefix="bench_gcode_"))
    (folder / "pocket.ngc").write_text(pocket_gcode(rings))
    (folder / "pocket.toml").write_text(POCKET_TOML)
    return load_problem(folder / "pocket.toml")


# --- the independent grid baseline --------------------------------------------------------


def grid_verdict(n: int, m: int = 200, along: bool = False) -> NDArray[np.bool_]:
    """Exact verdict of the path problem on an m x m grid of cell centres, from the formulas.

    ``along``: each segment's feed along it too, on the segments faster than the bound.
    """
    pts, euler = walk(n)
    rot = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
    base = np.radians([-15, 15, 105, 135, 225, 255])
    plat = np.radians([-45, 45, 75, 165, 195, 285])
    h = 2.0 / m
    xs = (np.arange(m) + 0.5) * h
    R, r = np.meshgrid(xs, xs, indexing="ij")
    R, r = R.ravel(), r.ravel()
    ok = np.ones(m * m, bool)
    P0, D = pts[:-1], pts[1:] - pts[:-1]
    # (segment, axis, level) of every velocity check: the global one everywhere,
    # and the feeds on their own segments.
    seg = np.arange(n)
    axes = np.tile(np.asarray(VELOCITY) / np.linalg.norm(VELOCITY), (n, 1))
    levels = np.full(n, BOUND / np.linalg.norm(VELOCITY))
    if along:
        f = feeds(n)
        fast = np.flatnonzero(f > BOUND)
        seg = np.r_[seg, fast]
        axes = np.r_[axes, D[fast] / np.linalg.norm(D[fast], axis=1)[:, None]]
        levels = np.r_[levels, BOUND / f[fast]]
    for ab, ap in zip(base, plat, strict=True):
        u = np.array([np.cos(ab), np.sin(ab), 0.0])
        w_all = rot @ np.array([np.cos(ap), np.sin(ap), 0.0])
        for s0 in range(0, len(seg), 16):
            sl = seg[s0 : s0 + 16]
            P, d, w = P0[sl], D[sl], w_all[sl]
            a, level = axes[s0 : s0 + 16], levels[s0 : s0 + 16, None]
            X0 = P[:, None] + r[None, :, None] * w[:, None] - R[None, :, None] * u
            xx = np.einsum("sgi,sgi->sg", X0, X0)
            xd = np.einsum("sgi,si->sg", X0, d)
            xa = np.einsum("sgi,si->sg", X0, a)
            dd = np.einsum("si,si->s", d, d)[:, None]
            da = np.einsum("si,si->s", d, a)[:, None]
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
    if kind == "gcode":
        problem = gcode_problem(n)
    elif kind == "boxes":
        problem = boxes_problem(n)
    else:
        problem = path_problem(n, along=kind == "along")
    load = time.perf_counter() - t
    t, c = time.perf_counter(), time.process_time()
    region = gough_design.correct_region(problem)[None]
    took, cpu = time.perf_counter() - t, time.process_time() - c
    rss = _peak_mib()
    moves = len(problem.segments)
    print(
        json.dumps(
            {
                "n": n,
                "moves": moves,
                "load": load,
                "region": took,
                "cpu": cpu,
                "loadavg": os.getloadavg()[0],
                "rss_mib": rss,
                "area": region.area,
            }
        )
    )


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

    import shapely

    n = 1500
    for along in (True, False):
        problem = path_problem(n, along)
        gough_design.correct_region(problem)  # warm-up (imports, caches of other problems)
        walls, cpus = [], []
        for _ in range(3):  # best of three (a fresh problem each: no cache)
            problem = path_problem(n, along)
            t, c = time.perf_counter(), time.process_time()
            region = gough_design.correct_region(problem)[None]
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
        t_region, c_region = min(walls), min(cpus)
        load_region = os.getloadavg()[0]
        t, c = time.perf_counter(), time.process_time()
        ok = grid_verdict(n, along=along)
        t_grid, c_grid = time.perf_counter() - t, time.process_time() - c
        m = ok.shape[0]
        xs = (np.arange(m) + 0.5) * 2.0 / m
        gx, gy = np.meshgrid(xs, xs, indexing="ij")
        inside = shapely.contains_xy(region, gx, gy)
        what = "path velocity + global velocity + leg length" if along else "no path velocity"
        print(
            f"\n{n} segments, {what}: region {t_region:.2f} s (CPU {c_region:.2f} s, best of 3,"
            f" load {load_region:.1f}), grid 200 x 200 {t_grid:.2f} s (CPU {c_grid:.2f} s,"
            f" load {os.getloadavg()[0]:.1f})"
        )
        print(f"  ratio grid / region: {t_grid / t_region:.1f}x wall, {c_grid / c_region:.1f}x CPU")
        print(
            f"  region vs grid at the 40 000 cell centres: {int((inside != ok).sum())} disagree;"
            f" area {region.area:.5f}, grid {ok.mean() * 4:.5f}"
        )

    sizes = (10, 100, 1000, 10_000) + (() if quick else (100_000,))
    for kind in ("along", "path"):
        what = "with along_path (feeds)" if kind == "along" else "without along_path"
        print(f"\ntime and peak memory against the number of segments, {what} (fresh processes)")
        print("  segments   load s   region s    CPU s   peak MiB   load avg   area")
        rows = []
        for n in sizes:
            r = run_one(kind, n)
            rows.append(r)
            print(
                f"  {n:8d} {r['load']:8.2f} {r['region']:10.2f} {r['cpu']:8.2f}"
                f" {r['rss_mib']:10.0f} {r['loadavg']:10.1f}   {r['area']:.5f}"
            )
        for a, b in zip(rows[:-1], rows[1:], strict=True):
            print(
                f"  x{b['n'] / a['n']:.0f} segments: region time x{b['region'] / a['region']:.1f},"
                f" peak memory x{b['rss_mib'] / a['rss_mib']:.1f}"
            )
    r = run_one("gcode", 25)
    print(
        f"\nG-code pocket, {r['moves']:.0f} moves: load {r['load']:.2f} s, region"
        f" {r['region']:.2f} s (CPU {r['cpu']:.2f} s, load {r['loadavg']:.1f}),"
        f" peak {r['rss_mib']:.0f} MiB, area {r['area']:.5f}"
    )
    best = min((run_one("boxes", 50) for _ in range(3)), key=lambda r: r["cpu"])
    print(
        f"\n50 boxes: region {best['region']:.2f} s (CPU {best['cpu']:.2f} s, best of 3,"
        f" load {best['loadavg']:.1f}), peak {best['rss_mib']:.0f} MiB, area {best['area']:.5f}"
    )


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--one":
        one(sys.argv[2], int(sys.argv[3]))
    else:
        main()
