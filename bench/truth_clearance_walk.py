"""The leg clearance's region on bench_coupled_kinds.py's random walk against the truth.

Run with ``.venv/bin/python bench/truth_clearance_walk.py [--moves 1500] [--vertices 24]``.
Not named ``bench_*.py`` (``dev.py bench`` leaves it out): about 10 s of CPU a vertex.
A plain script: it prints what it finds and asserts nothing.

The region at the default tolerance, then at ``--vertices`` of its boundary vertices
(evenly spread, inside the rectangle): the truth's slack ``min^2 - G^2`` at the vertex
and at 24 designs a tolerance away must change sign (the promise: every boundary
point within the tolerance of the true boundary).  The truth is written here,
independent of the package: tests/test_clearance_region.py's closed-form distance of
two segments, over every pair and every move of the problem as written (not the
region's reduced pieces) at 33 poses each, then a golden-section search about the
best 24 (pair, move)s of each design.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "tests"))

from bench_coupled_kinds import KINDS, path_head, with_kind  # noqa: E402
from test_clearance_region import _axes, pair_list  # noqa: E402

from gough_design.certify.clearance_region import clearance_region  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=1500)
    ap.add_argument("--vertices", type=int, default=24)
    args = ap.parse_args()
    p = with_kind(path_head(args.moves), KINDS[0])
    tol = 1e-6 * p.plane.diagonal
    pairs = np.array(pair_list(6, "all"))
    t = time.process_time()
    region = clearance_region(p, 0.05, pair_list(6, "all"), p.plane.bounds, tol)
    print(
        f"region on {args.moves} moves, tol {tol:.2e}: {time.process_time() - t:.2f} s CPU, "
        f"area {region.area!r}, load {os.getloadavg()[0]:.1f}"
    )
    u = np.asarray(p.robot.base_dirs, float)
    S = np.array([s.start for s in p.segments], float)
    E = np.array([s.end for s in p.segments], float)
    rot = np.asarray(p.segments[0].rotation, float)
    w = np.asarray(p.robot.platform_dirs, float) @ rot.T  # every move the same rotation

    def g2(R1: np.ndarray, r1: np.ndarray, pair: np.ndarray, C: np.ndarray) -> np.ndarray:
        i, j = pair[:, 0], pair[:, 1]
        A_i, A_j = R1[:, None] * u[i], R1[:, None] * u[j]
        B_i, B_j = C + r1[:, None] * w[i], C + r1[:, None] * w[j]
        out: np.ndarray = _axes(A_i, B_i, A_j, B_j) ** 2
        return out

    x0, y0, x1, y1 = p.plane.bounds
    pts = shapely.get_coordinates(region.boundary)
    inside = (pts[:, 0] > x0 + tol) & (pts[:, 0] < x1 - tol)
    inside &= (pts[:, 1] > y0 + tol) & (pts[:, 1] < y1 - tol)
    pts = pts[inside]
    pts = pts[np.linspace(0, len(pts) - 1, args.vertices).astype(int)]
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = tol * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    D = np.concatenate([pts[:, None], pts[:, None] + ring[None]], axis=1)
    R1, r1 = D[..., 0].ravel(), D[..., 1].ravel()
    t = time.process_time()
    grid = np.linspace(0.0, 1.0, 33)
    K = 24
    C = (S[:, None] + grid[None, :, None] * (E - S)[:, None]).reshape(-1, 3)
    n_c = len(C)
    best = np.full((len(R1), K), np.inf)
    which = np.zeros((len(R1), K), np.int64)  # (pair, move, grid pose) flattened
    for d in range(len(R1)):
        pr = np.repeat(np.arange(len(pairs)), n_c)
        v = g2(
            np.full(len(pr), R1[d]), np.full(len(pr), r1[d]), pairs[pr], np.tile(C, (len(pairs), 1))
        )
        v = v.reshape(len(pairs), len(S), len(grid))
        k = v.argmin(axis=2)
        m = v.min(axis=2).ravel()
        top = np.argsort(m)[:K]
        best[d] = m[top]
        which[d] = top * len(grid) + k.ravel()[top]
    flat = which.ravel()
    pp = pairs[flat // (len(S) * len(grid))]
    mv = (flat // len(grid)) % len(S)
    lam0 = grid[flat % len(grid)]
    a, b = np.maximum(lam0 - 1 / 32, 0.0), np.minimum(lam0 + 1 / 32, 1.0)
    Rd, rd = np.repeat(R1, K), np.repeat(r1, K)

    def f(lam: np.ndarray) -> np.ndarray:
        return g2(Rd, rd, pp, S[mv] + lam[:, None] * (E - S)[mv])

    gr = (np.sqrt(5) - 1) / 2
    for _ in range(60):
        c, e = b - gr * (b - a), a + gr * (b - a)
        left = f(c) < f(e)
        a, b = np.where(left, a, c), np.where(left, e, b)
    G2 = np.minimum(best.ravel(), f(0.5 * (a + b))).reshape(len(R1), K).min(axis=1)
    h = (0.05**2 - G2).reshape(D.shape[:2])
    ok = (h.min(axis=1) <= 0) & (h.max(axis=1) >= 0)
    print(
        f"{args.vertices} boundary vertices: the truth's sign changes within the tolerance "
        f"at {int(ok.sum())} of {len(ok)} ({time.process_time() - t:.1f} s CPU for the truth, "
        f"load {os.getloadavg()[0]:.1f})"
    )
    for q, lo, hi in zip(pts[~ok], h.min(axis=1)[~ok], h.max(axis=1)[~ok], strict=True):
        print(f"  at {q.tolist()}: the truth's slack in [{lo:.3e}, {hi:.3e}]")


if __name__ == "__main__":
    main()
