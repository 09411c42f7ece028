"""Hunt for issue 16 item 2: wrong cells at coarse tolerances on large rectangles.

Run with ``.venv/bin/python bench/hunt_coarse.py [--count N] [--seed S] [--shares ...]``.
A plain script: it prints figures and asserts nothing.

Draws problems of the shape the audit named ("two boxes, joint_angle, large
rectangle, tolerance 1e-2"): 1 to 6 legs (shared or per-leg planes), two boxes
of size 0.1 to 1 at heights about 1 (with or without Euler angles), one or two
joint_angle constraints (base or platform joint, any axis, max_deg 20 to 170),
sometimes a leg_length or leg_velocity besides, on rectangles 1e2 to 1e4 times
the workspace's size (centred, off-centre, or like issue 16 item 1's
R1 = [-3500, 8000], r1 = [-7000, 8500]), at 1e-2, 3e-3 and 1e-3 of the diagonal.

For every answer (each design plane):

* wrong cells: designs drawn uniformly over the rectangle, over the
  neighbourhood of the answer and of the workspace's scale, and 1.1 to 4
  tolerances off the answer's boundary along its normals (both sides); those
  farther than 1.05 tolerances from the answer's boundary are judged by the
  exact pointwise verdict (``region.feasible``, the closed form, not the
  arrangement).  One on the other side, whose verdict does not change within
  a tolerance of it (it is not in a part or hole the promise lets the answer
  leave out), is a wrong cell: it is confirmed with the brute-force
  reference (``gough_design.testing.reference``).
* the pointwise verdict itself: a few of those designs (near the boundary and
  anywhere) are judged by the reference too; a disagreement is reported.
* boundary: every vertex and edge midpoint's distance to the true boundary,
  in tolerances (bench_boundary.py's method; the promise is 1).
* area: against a grid of exact verdicts over the answer's and the true
  set's neighbourhood (250 x 250 cells); the difference is reported against
  tolerance x perimeter (the band the promise allows).

Prints one line per problem and a summary.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import warnings

import numpy as np
import shapely
from scipy import ndimage

sys.path.insert(0, os.path.dirname(__file__))

import bench_boundary  # noqa: E402
from bench_boundary import measure  # noqa: E402

from gough_design import (  # noqa: E402
    Box,
    DesignPlane,
    JointAngle,
    LegLength,
    LegVelocity,
    Problem,
    Robot,
    correct_region,
)
from gough_design.region import feasible  # noqa: E402
from gough_design.testing import reference as ref  # noqa: E402
from gough_design.testing.strategies import problem_toml  # noqa: E402

bench_boundary.MAX_POINTS = 1500  # boundary points measured per answer


def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def unit(rng: np.random.Generator) -> list[float]:
    v = rng.normal(size=3)
    if rng.random() < 0.2:  # near an axis
        v = np.zeros(3)
        v[rng.integers(3)] = rng.choice([-1.0, 1.0])
        v += rng.normal(size=3) * rng.choice([0.0, 1e-3, 0.1])
    return list(v / np.linalg.norm(v))


def draw(rng: np.random.Generator, small: float = 0.0) -> Problem:
    """A problem of the audit's shape; with probability ``small`` one whose region is small
    and bounded (base and platform axes near the vertical, max_deg 20 to 85, at most
    three legs): the shape of "area 153.5 against a true 146.3"."""
    if rng.random() < small:
        return draw_small(rng)
    legs = int(rng.integers(1, 7))
    planes = "per_leg" if rng.random() < 0.4 else "shared"
    if rng.random() < 0.7:
        a = rng.uniform(0, 360, legs)
        b = rng.uniform(0, 360, legs) if rng.random() < 0.8 else a.copy()
        robot = Robot.from_angles(list(a), list(b), planes)
    else:
        robot = Robot(
            np.array([unit(rng) for _ in range(legs)]),
            np.array([unit(rng) for _ in range(legs)]),
            planes,
        )
    boxes = []
    for _ in range(2):
        lo = [rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(0.6, 1.5)]
        size = [10 ** rng.uniform(-1, 0) * rng.choice([1.0, 1.0, 1.0, 0.0]) for _ in range(3)]
        euler = [0.0, 0.0, 0.0] if rng.random() < 0.4 else list(rng.uniform(-30, 30, 3))
        if rng.random() < 0.15:
            euler = list(rng.uniform(-180, 180, 3))
        boxes.append(Box(lo, [x + s for x, s in zip(lo, size, strict=True)], euler, "xyz"))
    cs: list[JointAngle | LegLength | LegVelocity] = []
    for _ in range(int(rng.integers(1, 3))):
        joint = "base" if rng.random() < 0.5 else "platform"
        axis = unit(rng)
        if rng.random() < 0.5:  # near the legs' direction: bounded regions, small areas
            axis = list(np.array([0.0, 0.0, 1.0]) + rng.normal(size=3) * rng.uniform(0, 0.5))
        cs.append(JointAngle(joint, axis, float(rng.uniform(20, 170))))
    if rng.random() < 0.3:
        if rng.random() < 0.5:
            lo = float(rng.uniform(0.3, 2.0))
            cs.append(LegLength(lo if rng.random() < 0.6 else None, lo * rng.uniform(1.5, 1e3)))
        else:
            v = np.array(unit(rng)) * rng.uniform(0.2, 1.0)
            cs.append(LegVelocity(float(np.linalg.norm(v) * rng.uniform(0.5, 0.99)), [list(v)]))
    how = rng.random()
    size = 10 ** rng.uniform(2, 4)
    if how < 0.2:  # issue 16 item 1's rectangle, scaled
        s = size / 19000
        plane = DesignPlane((-3500 * s, 8000 * s), (-7000 * s, 8500 * s))
    else:
        aspect = 10 ** rng.uniform(-1, 1)
        w, h = size * math.sqrt(aspect), size / math.sqrt(aspect)
        if how < 0.55:
            x0, y0 = -w / 2, -h / 2
        elif how < 0.8:
            x0, y0 = -w * rng.uniform(0, 1), -h * rng.uniform(0, 1)
        else:  # a corner near the origin
            x0, y0 = -w * rng.uniform(0, 0.05), -h * rng.uniform(0, 0.05)
        plane = DesignPlane((x0, x0 + w), (y0, y0 + h))
    return Problem(robot, plane, segments=(), boxes=tuple(boxes), constraints=tuple(cs))


def draw_small(rng: np.random.Generator) -> Problem:
    legs = int(rng.integers(1, 4))
    planes = "per_leg" if rng.random() < 0.3 else "shared"
    a = rng.uniform(0, 360, legs)
    b = rng.uniform(0, 360, legs) if rng.random() < 0.8 else a + rng.normal(size=legs) * 5
    robot = Robot.from_angles(list(a), list(b), planes)
    boxes = []
    for _ in range(2):
        lo = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0.7, 1.4)]
        size = [10 ** rng.uniform(-1, 0) for _ in range(3)]
        euler = [0.0, 0.0, 0.0] if rng.random() < 0.5 else list(rng.uniform(-15, 15, 3))
        boxes.append(Box(lo, [x + s for x, s in zip(lo, size, strict=True)], euler, "xyz"))
    cs: list[JointAngle | LegLength | LegVelocity] = []
    for _ in range(int(rng.integers(1, 3))):
        joint = "base" if rng.random() < 0.6 else "platform"
        axis = list(np.array([0.0, 0.0, 1.0]) + rng.normal(size=3) * rng.uniform(0, 0.3))
        cs.append(JointAngle(joint, axis, float(rng.uniform(20, 85))))
    if rng.random() < 0.2:
        cs.append(LegLength(None, float(rng.uniform(3, 30))))
    size = 10 ** rng.uniform(2, 3.3)
    aspect = 10 ** rng.uniform(-0.5, 0.5)
    w, h = size * math.sqrt(aspect), size / math.sqrt(aspect)
    how = rng.random()
    if how < 0.25:
        s = size / 19000
        plane = DesignPlane((-3500 * s, 8000 * s), (-7000 * s, 8500 * s))
    elif how < 0.6:
        plane = DesignPlane((-w / 2, w / 2), (-h / 2, h / 2))
    else:
        x0, y0 = -w * rng.uniform(0, 1), -h * rng.uniform(0, 1)
        plane = DesignPlane((x0, x0 + w), (y0, y0 + h))
    return Problem(robot, plane, segments=(), boxes=tuple(boxes), constraints=tuple(cs))


def verdict(problem: Problem, key: int | None, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = problem.plane.bounds
    inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    out = np.zeros(x.shape, bool)
    if inside.any():
        out[inside] = feasible(problem, problem.legs_of(key), x[inside], y[inside])
    return out


def changes_within(problem, key, x, y, r, n=48) -> np.ndarray:
    """Whether the exact verdict changes within radius r of each point (n directions, 3 radii)."""
    t = 2 * np.pi * np.arange(n) / n
    ring = np.concatenate([f * np.stack([np.cos(t), np.sin(t)], 1) for f in (0.35, 0.7, 1.0)])
    X = x[:, None] + r * ring[None, :, 0]
    Y = y[:, None] + r * ring[None, :, 1]
    v = verdict(problem, key, X.ravel(), Y.ravel()).reshape(X.shape)
    c = verdict(problem, key, x, y)
    return np.asarray((v != c[:, None]).any(axis=1))


def local_box(problem, region, tol) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = problem.plane.bounds
    bx = [-4.0, -4.0, 4.0, 4.0]
    if not region.is_empty:
        a = region.bounds
        bx = [min(bx[0], a[0]), min(bx[1], a[1]), max(bx[2], a[2]), max(bx[3], a[3])]
    pad = 5 * tol
    return (
        max(x0, bx[0] - pad),
        max(y0, bx[1] - pad),
        min(x1, bx[2] + pad),
        min(y1, bx[3] + pad),
    )


def judge(problem, key, region, tol, rng) -> dict:
    x0, y0, x1, y1 = problem.plane.bounds
    lb = local_box(problem, region, tol)
    pts = [
        np.column_stack([rng.uniform(x0, x1, 3000), rng.uniform(y0, y1, 3000)]),
        np.column_stack([rng.uniform(lb[0], lb[2], 3000), rng.uniform(lb[1], lb[3], 3000)]),
    ]
    shapely.prepare(region)
    boundary = region.boundary
    if not region.is_empty:
        along = shapely.get_coordinates(
            shapely.line_interpolate_point(boundary, rng.uniform(0, boundary.length, 3000))
        )
        # Normals from the nearest vertex pair: offset by random directions instead (robust).
        t = rng.uniform(0, 2 * np.pi, len(along))
        s = rng.choice([1.1, 1.3, 1.6, 2.0, 3.0, 4.0], len(along))
        pts.append(along + (s * tol)[:, None] * np.column_stack([np.cos(t), np.sin(t)]))
    P = np.concatenate(pts)
    P = P[(P[:, 0] >= x0) & (P[:, 0] <= x1) & (P[:, 1] >= y0) & (P[:, 1] <= y1)]
    if region.is_empty:
        far = np.full(len(P), np.inf)
    else:
        far = shapely.distance(boundary, shapely.points(P)) / tol
    P, far = P[far > 1.05], far[far > 1.05]
    ins = shapely.contains_xy(region, P[:, 0], P[:, 1])
    truth = verdict(problem, key, P[:, 0], P[:, 1])
    bad = np.flatnonzero(ins != truth)
    wrong = []
    if len(bad):
        moving = changes_within(problem, key, P[bad, 0], P[bad, 1], tol)
        for i in bad[~moving][:5]:
            m = float(ref.slack(problem, key, P[i : i + 1, 0], P[i : i + 1, 1])[0])
            wrong.append((float(P[i, 0]), float(P[i, 1]), float(far[i]), bool(ins[i]), m))
        wrong_count = int(np.count_nonzero(~moving))
    else:
        wrong_count = 0
    # The pointwise verdict against the reference at a few designs near the boundary.
    near = np.flatnonzero(far < 5)
    pick = np.r_[rng.permutation(near)[:6], rng.permutation(len(P))[:3]].astype(int)
    m = ref.slack(problem, key, P[pick, 0], P[pick, 1])
    sure = np.abs(m) > 1e-9
    ref_bad = int(np.count_nonzero(sure & ((m <= 0) != truth[pick])))
    # Boundary distance (bench_boundary's method).
    worst, _ = measure(problem, key, region, tol, rng)
    # Area on a grid of exact verdicts over the neighbourhood of both sets.
    n = 250
    gx = lb[0] + (lb[2] - lb[0]) * (np.arange(n) + 0.5) / n
    gy = lb[1] + (lb[3] - lb[1]) * (np.arange(n) + 0.5) / n
    X, Y = np.meshgrid(gx, gy)
    G = verdict(problem, key, X.ravel(), Y.ravel())
    cell = (lb[2] - lb[0]) * (lb[3] - lb[1]) / n**2
    local = shapely.box(*lb)
    true_area = float(np.count_nonzero(G)) * cell
    # The grid's designs, judged as the others: farther than the tolerance from the
    # answer's boundary, and in no part or hole the promise lets the answer leave out.
    gxy = np.column_stack([X.ravel(), Y.ravel()])
    gin = shapely.contains_xy(region, gxy[:, 0], gxy[:, 1])
    # Every grid design where the answer is wrong: how far from both boundaries
    # (the true one by a distance transform of the grid's verdicts: the nearest
    # design of the other verdict, less half a cell; outside the rectangle is
    # infeasible, beyond the grid's window unknown, so the window's edge caps it).
    hx, hy = (lb[2] - lb[0]) / n, (lb[3] - lb[1]) / n
    grid = G.reshape(n, n)
    pad = np.pad(grid, 1, constant_values=False)
    dt = np.where(
        pad,
        ndimage.distance_transform_edt(pad, sampling=(hy, hx)),
        ndimage.distance_transform_edt(~pad, sampling=(hy, hx)),
    )[1:-1, 1:-1].ravel() - 0.5 * math.hypot(hx, hy)
    x0, y0, x1, y1 = problem.plane.bounds
    edge = np.full(len(gxy), np.inf)
    for k, (at, side) in enumerate(((lb[0], x0), (lb[1], y0), (lb[2], x1), (lb[3], y1))):
        if at != side:  # the window ends inside the rectangle
            edge = np.minimum(edge, np.abs(gxy[:, k % 2] - at))
    off = np.flatnonzero(gin != G)
    off_by = 0.0
    if len(off):
        da = (
            np.full(len(off), np.inf)
            if region.is_empty
            else shapely.distance(boundary, shapely.points(gxy[off]))
        )
        off_by = float(np.max(np.minimum(np.minimum(da, dt[off]), edge[off])) / tol)
    odd = np.flatnonzero(gin != G)
    if len(odd):
        if not region.is_empty:
            d = shapely.distance(boundary, shapely.points(gxy[odd])) / tol
            odd = odd[d > 1.05]
        odd = rng.permutation(odd)[:1000]
        moving = changes_within(problem, key, gxy[odd, 0], gxy[odd, 1], tol)
        for i in odd[~moving][: max(0, 5 - len(wrong))]:
            m = float(ref.slack(problem, key, gxy[i : i + 1, 0], gxy[i : i + 1, 1])[0])
            wrong.append((float(gxy[i, 0]), float(gxy[i, 1]), -1.0, bool(gin[i]), m))
        wrong_count += int(np.count_nonzero(~moving))
    area = float(region.intersection(local).area)
    # Feasible designs outside the local box: the uniform sample says whether any.
    outside_truth = int(
        np.count_nonzero(
            truth
            & ~((P[:, 0] >= lb[0]) & (P[:, 0] <= lb[2]) & (P[:, 1] >= lb[1]) & (P[:, 1] <= lb[3]))
        )
    )
    return {
        "area": float(region.area),
        "local_area": area,
        "grid_area": true_area,
        "perimeter": float(region.length),
        "wrong": wrong,
        "wrong_count": wrong_count,
        "judged": len(P),
        "ref_bad": ref_bad,
        "boundary": worst,
        "outside": outside_truth,
        "cell": math.sqrt(cell),
        "off_by": off_by,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shares", type=float, nargs="*", default=[1e-2, 3e-3, 1e-3])
    ap.add_argument("--only", type=int, nargs="*", default=None, help="these draws only")
    ap.add_argument("--small", type=float, default=0.0, help="share of small-region draws")
    ap.add_argument("--save", default=None, help="write failing problems as TOML here")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)  # the judges' draws
    failures = 0
    interesting = 0
    start = cpu()
    worst_ratio = 0.0
    worst_grid = 0.0  # wrong grid designs: farthest from both boundaries, in tolerances
    closest: list[tuple[float, str]] = []
    for n in range(args.count):
        if args.only is not None and n not in args.only:
            continue
        # Each problem from its own stream: --only reruns one as it was drawn.
        problem = draw(np.random.default_rng([args.seed, n]), args.small)
        share = float(args.shares[n % len(args.shares)])
        tol = share * problem.plane.diagonal
        t0 = cpu()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # a warning is a finding, as in the tests
                regions = correct_region(problem, tol)
        except Exception as e:  # a crash is a finding too
            print(f"#{n:4d} CRASH {type(e).__name__}: {e}", flush=True)
            failures += 1
            continue
        took = cpu() - t0
        for key, region in regions.items():
            r = judge(problem, key, region, tol, rng)
            full = problem.plane.diagonal
            trivial = r["area"] == 0 and r["grid_area"] == 0
            interesting += not trivial
            diff = r["local_area"] - r["grid_area"]
            # An empty answer: a part left out has inradius under the tolerance.
            band = tol * r["perimeter"] if r["perimeter"] > 0 else math.pi * tol * tol
            # Grid error: cells the answer's boundary cuts (half a cell each side).
            grid_err = r["cell"] * max(r["perimeter"], 0.0)
            bad = (
                r["wrong_count"] > 0
                or r["ref_bad"] > 0
                or r["boundary"] > 1.0
                or r["off_by"] > 1.0 + 2 * r["cell"] / tol
            )
            worst_ratio = max(worst_ratio, r["boundary"])
            worst_grid = max(worst_grid, r["off_by"])
            if not trivial:
                closest.append(
                    (
                        abs(diff) / band,
                        f"#{n} plane {key}: area {r['area']:.6g} grid {r['grid_area']:.6g} "
                        f"diff {diff:.3g}, tol*perimeter {band:.3g}, tol {tol:.3g}",
                    )
                )
            flag = "  <-- FAIL" if bad else ""
            print(
                f"#{n:4d} plane {key} legs {problem.robot.legs} cs "
                f"{'+'.join(c.kind[:5] for c in problem.constraints)} diag {full:8.3g} "
                f"share {share:g} tol {tol:8.3g} area {r['area']:10.4g} "
                f"grid {r['grid_area']:10.4g} "
                f"diff {diff:9.3g} (tol*perim {band:9.3g}, grid err {grid_err:8.2g}) "
                f"boundary/tol {r['boundary']:5.2f} wrong {r['wrong_count']}/{r['judged']} "
                f"ref-bad {r['ref_bad']} out {r['outside']} wrong-grid/tol {r['off_by']:.2f} "
                f"({took:.2f} s){flag}",
                flush=True,
            )
            for w in r["wrong"]:
                print(f"        wrong at {w}", flush=True)
            if bad:
                failures += 1
                if args.save:
                    os.makedirs(args.save, exist_ok=True)
                    path = os.path.join(args.save, f"fail_{args.seed}_{n}.toml")
                    with open(path, "w") as f:
                        f.write(problem_toml(problem, f"hunt seed {args.seed} #{n} share {share}"))
    closest.sort(reverse=True)
    print("largest |area - grid area| / (tol * perimeter):")
    for ratio, text in closest[:6]:
        print(f"  {ratio:.3f}  {text}")
    print(
        f"{args.count} problems (seed {args.seed}), {interesting} non-trivial planes, "
        f"{failures} failing; worst boundary/tol {worst_ratio:.2f}, worst wrong grid design "
        f"{worst_grid:.2f} tol from both boundaries; CPU {cpu() - start:.0f} s, "
        f"load {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    main()
