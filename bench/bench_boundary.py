"""How far the conic region's boundary lies from the true boundary, in tolerances (issue 16).

Run with ``.venv/bin/python bench/bench_boundary.py [--count N] [--kind segments|boxes]
[--share S]``.  A plain script: it prints figures and asserts nothing.

Random problems on rectangles 10 to 1e4 times the workspace's size (the test
suite's ``wide_problems(large=True)``, drawn deterministically), at the
default tolerance (1e-6 of the diagonal) or ``--share`` of it.  For every
region, each boundary vertex and each edge's midpoint is measured against the
truth: the exact pointwise verdict (``gough_design.region.feasible``, closed
form; the region code's arrangement and chords are what is measured) on 32
directions (28 on a circle, and along the edges, their bisector and
normal) at radii from 0.25 to 50 tolerances around it.  A point's distance
to the true boundary is the smallest radius whose disc holds both verdicts
(outside the rectangle counts as infeasible).  The promise is 1.

It also judges points 1.1 to 4 tolerances from the region's boundary (along
its edges' normals, both sides): one the verdict puts on the other side than
the region is a cell classified wrong.

Prints, per problem, the largest ratio, and the distribution over problems.
"""

from __future__ import annotations

import argparse
import math
import pickle
import time
from pathlib import Path

import numpy as np
import shapely
from hypothesis import HealthCheck, Phase, given, settings

from gough_design import Problem, correct_region
from gough_design.region import feasible
from gough_design.testing import strategies as S

RADII = np.array([0.25, 0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0, 50.0])
DIRS = 32
MAX_POINTS = 4000


def draw(count: int, boxes: str, seed: int) -> list[Problem]:
    """``count`` problems of ``wide_problems(large=True)``, the same on every run."""
    out: list[Problem] = []
    kw = {"max_legs": 4} if boxes == "none" else {"max_legs": 3, "max_constraints": 2}

    @settings(
        max_examples=8 * count,
        derandomize=True,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
        deadline=None,
    )
    @given(S.wide_problems(boxes=boxes, large=True, **kw))
    def collect(problem: Problem) -> None:
        out.append(problem)

    collect()
    # Hypothesis mutates its examples: keep one per rectangle, spread over the run.
    seen: dict[tuple[float, ...], Problem] = {}
    for p in out:
        seen.setdefault(tuple(p.plane.bounds), p)
    unique = list(seen.values())
    step = max(1, len(unique) // count)
    return unique[::step][:count]


def verdict(problem: Problem, key: int | None, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = problem.plane.bounds
    inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    out = np.zeros(x.shape, bool)
    out[inside] = feasible(problem, problem.legs_of(key), x[inside], y[inside])
    return out


def boundary_points(region) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices and edge midpoints of the region's rings: points (k, 2), each edge's unit
    normal (k, 2), and 4 directions to probe besides the circle's (k, 4, 2): at a vertex its
    two edges and their bisector both ways (a sharp wedge is thinner than the circle's
    spacing), at a midpoint the normal and the edge both ways."""
    pts, normals, extra = [], [], []
    for ring in shapely.get_rings(shapely.get_parts(region)):
        xy = shapely.get_coordinates(ring)[:-1]
        if len(xy) < 3:
            continue
        d = np.roll(xy, -1, axis=0) - xy
        length = np.hypot(*d.T)
        ok = length > 0
        xy, d, length = xy[ok], d[ok], length[ok]
        if len(xy) < 3:
            continue
        e = d / length[:, None]
        n = np.stack([-e[:, 1], e[:, 0]], axis=1)
        back = -np.roll(e, 1, axis=0)
        bis = e + back
        bis /= np.maximum(np.hypot(*bis.T), 1e-300)[:, None]
        pts += [xy, xy + 0.5 * d]
        normals += [n, n]
        extra += [np.stack([e, back, bis, -bis], axis=1), np.stack([n, -n, e, -e], axis=1)]
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 4, 2))
    return np.concatenate(pts), np.concatenate(normals), np.concatenate(extra)


def measure(problem: Problem, key: int | None, region, tol: float, rng) -> tuple[float, float]:
    """(largest distance of a boundary point to the true boundary, largest distance of a
    wrongly classified point to the region's boundary), both in tolerances."""
    P, N, E = boundary_points(region)
    if not len(P):
        return 0.0, 0.0
    if len(P) > MAX_POINTS:
        pick = rng.choice(len(P), MAX_POINTS, replace=False)
        P, N, E = P[pick], N[pick], E[pick]
    t = 2 * np.pi * np.arange(DIRS - 4) / (DIRS - 4)
    circle = np.stack([np.cos(t), np.sin(t)], axis=1)
    worst = 0.0
    for chunk in range(0, len(P), 500):
        p = P[chunk : chunk + 500]
        ring = np.concatenate(
            [np.broadcast_to(circle, (len(p), DIRS - 4, 2)), E[chunk : chunk + 500]], axis=1
        )
        c = verdict(problem, key, p[:, 0], p[:, 1])
        both = np.zeros(len(p), bool)
        dist = np.full(len(p), RADII[-1] * 2)
        for r in RADII:
            Q = p[:, None, :] + r * tol * ring
            v = verdict(problem, key, Q[..., 0].ravel(), Q[..., 1].ravel()).reshape(len(p), DIRS)
            now = ~both & ((v != c[:, None]).any(axis=1))
            dist[now] = r
            both |= now
        # Bisect the radius of those over the tolerance (between two radii of the ladder).
        over = np.flatnonzero(both & (dist > 1.0))
        if len(over):
            hi = dist[over].copy()
            lo = RADII[np.searchsorted(RADII, hi) - 1]
            for _ in range(6):
                mid = 0.5 * (lo + hi)
                Q = p[over, None, :] + mid[:, None, None] * tol * ring[over]
                v = verdict(problem, key, Q[..., 0].ravel(), Q[..., 1].ravel())
                hit = (v.reshape(len(over), DIRS) != c[over, None]).any(axis=1)
                hi = np.where(hit, mid, hi)
                lo = np.where(hit, lo, mid)
            dist[over] = hi
        worst = max(worst, float(dist.max()))
    # Points off the boundary by more than the tolerance, judged.
    wrong = 0.0
    shapely.prepare(region)
    boundary = region.boundary
    for s in (1.1, 1.5, 2.0, 4.0):
        for sign in (1.0, -1.0):
            Q = P + sign * s * tol * N
            far = shapely.distance(boundary, shapely.points(Q)) / tol
            judge = far > 1.0
            if not judge.any():
                continue
            q, f = Q[judge], far[judge]
            bad = shapely.contains_xy(region, q[:, 0], q[:, 1]) != verdict(
                problem, key, q[:, 0], q[:, 1]
            )
            if bad.any():
                wrong = max(wrong, float(f[bad].max()))
    return worst, wrong


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=30)
    ap.add_argument("--kind", choices=["segments", "boxes"], default="segments")
    ap.add_argument("--share", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", type=int, nargs="*", default=None)
    ap.add_argument(
        "--problems",
        help="a pickle of problems: read it if it exists, else draw "
        "and write it (hypothesis's draws can change from run to run under load; "
        "a before/after comparison reads one file)",
    )
    args = ap.parse_args()
    if args.problems and Path(args.problems).exists():
        problems = pickle.loads(Path(args.problems).read_bytes())
    else:
        problems = draw(args.count, "none" if args.kind == "segments" else "some", args.seed)
        if args.problems:
            Path(args.problems).write_bytes(pickle.dumps(problems))
    rng = np.random.default_rng(args.seed)
    ratios, wrongs = [], []
    start = time.perf_counter()
    for n, problem in enumerate(problems):
        if args.only is not None and n not in args.only:
            continue
        share = args.share if args.share is not None else 1e-6
        tol = share * problem.plane.diagonal
        t0 = time.perf_counter()
        regions = correct_region(problem, None if args.share is None else tol)
        took = time.perf_counter() - t0
        worst = wrong = 0.0
        for key, region in regions.items():
            a, b = measure(problem, key, region, tol, rng)
            worst, wrong = max(worst, a), max(wrong, b)
        ratios.append(worst)
        wrongs.append(wrong)
        flag = "  <-- over" if worst > 1.0 or wrong > 0 else ""
        print(
            f"#{n:3d} diag {problem.plane.diagonal:9.3g} tol {tol:9.3g} "
            f"boundary/tol {worst:6.2f} wrong-at/tol {wrong:5.2f} ({took:.1f} s){flag}",
            flush=True,
        )
    r = np.array(ratios)
    w = np.array(wrongs)
    print(
        f"{args.kind}, share {args.share or 1e-6:g}, {len(r)} problems, "
        f"{time.perf_counter() - start:.0f} s"
    )
    for lo, hi in ((0, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, math.inf)):
        print(f"  boundary/tol in ({lo}, {hi}]: {np.count_nonzero((r > lo) & (r <= hi))}")
    print(
        f"  max boundary/tol {r.max():.2f}; problems with a wrong point beyond the "
        f"tolerance: {np.count_nonzero(w > 0)}"
    )


if __name__ == "__main__":
    main()
