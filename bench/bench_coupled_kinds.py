"""Time ``check``, ``verify`` and ``pave`` of the coupled kinds (leg_clearance, conditioning).

Run with ``.venv/bin/python bench/bench_coupled_kinds.py [--moves N]``.  A plain
script: it prints figures and asserts nothing.

Cases, on the demo's robot and workspace (three segments):

* ``check`` of ``leg_clearance`` alone, of ``conditioning`` alone, against
  ``check`` of the demo's ``leg_velocity`` in the same run (the baseline: a
  closed form); the issue's target is 50 ms for each kind;
* ``verify`` of each;
* ``pave --eps 0.05`` of each (``region`` does not take them yet);
* ``check`` of both on a path of N moves (default 1500) along a zig-zag;
* ``--region``: the leg clearance's region on the demo at 1e-2, 1e-3 and the
  default tolerance, on the demo joined with a box of poses at 1e-2 and 1e-3,
  and on the path at 1e-2 and the default (and at the default with every move its own
  piece: ``clearance_region.UNION_PIECES`` off), against the demo's leg_velocity region in
  the same run
  (:func:`region_figures`);
* ``--region-mixed [--moves N]``: ``region`` as the command line draws it, the demo
  with the conditioning and with both kinds, drawn where the demo's leg_velocity
  leaves designs and over the whole plane (:func:`mixed_region_figures`);
* ``--region-conditioning [--tolerances T ...] [--near]``: the conditioning's region
  on the demo (default at 0.1 and 0.05; ``--near``: on a part of its plane across
  the curve), against the same baseline (:func:`conditioning_region_figures`).

Figures are medians of 3 runs (1 for the long ones): CPU time of this process
(``time.process_time``: the machine is shared) with the wall time beside it, and the
load average printed first; the ratios are against the baseline's CPU time.
``--conditioning`` prints the conditioning's figures alone, in CPU time
(:func:`conditioning_figures`).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time
import tomllib

import numpy as np

from gough_design import check, demo_problem
from gough_design.certify import pave
from gough_design.certify.verify import verify
from gough_design.demo import DEMO_TOML
from gough_design.load import parse_problem

KINDS = (
    '[[constraint]]\nkind = "leg_clearance"\nmin = 0.05\n',
    '[[constraint]]\nkind = "conditioning"\nmax = 50.0\nlength = 0.5\n',
)


def timed(f, repeat: int = 3):  # type: ignore[no-untyped-def]
    """The answer and the median CPU time (the wall time is in ``WALL``)."""
    times, walls = [], []
    out = None
    for _ in range(repeat):
        t, w = time.process_time(), time.perf_counter()
        out = f()
        times.append(time.process_time() - t)
        walls.append(time.perf_counter() - w)
    WALL[0] = statistics.median(walls)
    return out, statistics.median(times)


WALL = [0.0]


def with_kind(head: str, table: str):  # type: ignore[no-untyped-def]
    return parse_problem(tomllib.loads(head + table))


def path_head(moves: int) -> str:
    head = DEMO_TOML.split("[[segment]]")[0]
    rng = np.random.default_rng(1)
    pts = np.cumsum(rng.normal(0, 0.01, (moves + 1, 3)), axis=0)
    pts = np.clip(pts, -0.3, 0.3) + np.array([0.0, 0.0, 1.1])
    segs = "".join(
        f"[[segment]]\nfrom = {a.tolist()}\nto = {b.tolist()}\n"
        for a, b in zip(pts[:-1], pts[1:], strict=True)
    )
    return head + segs


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=1500)
    args = ap.parse_args()
    head = DEMO_TOML.split("[[constraint]]")[0]
    base = demo_problem()
    print(f"load average {os.getloadavg()[0]:.1f}; CPU times (wall in brackets)")
    check(base, 1.8, 0.3)  # warm the imports
    _, t_base = timed(lambda: check(base, 1.8, 0.3))
    print(
        f"baseline: check of the demo's leg_velocity  {1e3 * t_base:8.1f} ms [{1e3 * WALL[0]:.1f}]"
    )
    for table in KINDS:
        p = with_kind(head, table)
        kind = p.constraints[0].kind
        rec, t = timed(lambda p=p: check(dataclasses.replace(p), 1.8, 0.3))
        c = rec["constraints"][0]
        value = c.get("min_distance", c.get("max_condition"))
        print(
            f"check {kind:14s} {1e3 * t:8.1f} ms [{1e3 * WALL[0]:.1f}] ({t / t_base:5.1f} x "
            f"baseline; target 50 ms)  value {value}"
        )
        v, t = timed(lambda p=p: verify(dataclasses.replace(p), 1.8, 0.3))
        q = v["constraints"][0]
        enc = q.get("min_distance", q.get("max_condition"))
        print(
            f"verify {kind:13s} {1e3 * t:8.1f} ms  width {enc['width']:.2e}  "
            f"converged {enc['converged']}"
        )
        paving, t = timed(lambda p=p: pave(p, 0.05), repeat=1)
        areas = {cls: paving.area(None, cls) for cls in ("inner", "boundary", "outer")}
        print(
            f"pave  {kind:14s} {t:8.2f} s   inner {areas['inner']:.3f} "
            f"boundary {areas['boundary']:.3f} outer {areas['outer']:.3f}"
        )
    long_head = path_head(args.moves)
    long_base = with_kind(long_head, DEMO_TOML[DEMO_TOML.index("[[constraint]]") :])
    _, t_long = timed(lambda: check(long_base, 1.8, 0.3), repeat=1)
    print(f"baseline: check of leg_velocity on {args.moves} moves {t_long:8.2f} s")
    for table in KINDS:
        p = with_kind(long_head, table)
        kind = p.constraints[0].kind
        rec, t = timed(lambda p=p: check(p, 1.8, 0.3), repeat=1)
        c = rec["constraints"][0]
        value = c.get("min_distance", c.get("max_condition"))
        print(
            f"check {kind:14s} on {args.moves} moves {t:8.2f} s [{WALL[0]:.2f}] "
            f"({t / t_long:5.1f} x baseline; target 20 s)  value {value}"
        )


def cpu(f, repeat: int = 3):  # type: ignore[no-untyped-def]
    """Median CPU time (process_time) of ``f`` over ``repeat`` runs, and its result."""
    times = []
    out = None
    for _ in range(repeat):
        t = time.process_time()
        out = f()
        times.append(time.process_time() - t)
    return out, statistics.median(times)


def conditioning_figures(moves: int) -> None:
    """The conditioning's figures in CPU time (the machine is shared), against the
    demo's leg_velocity check in the same run: check (target 50 ms), verify, pave,
    check on a path of ``moves`` moves, and the verdict mode of choose's grid."""
    import os

    from gough_design.certify.conditioning_bnb import worst_condition

    print(f"-- conditioning (CPU time; load average {os.getloadavg()[0]:.1f})")
    head = DEMO_TOML.split("[[constraint]]")[0]
    base = demo_problem()
    check(base, 1.8, 0.3)
    _, t_base = cpu(lambda: check(base, 1.8, 0.3), 5)
    print(f"baseline: check of the demo's leg_velocity  {1e3 * t_base:8.1f} ms CPU")
    p = with_kind(head, KINDS[1])
    rec, t = cpu(lambda: check(dataclasses.replace(p), 1.8, 0.3), 5)
    c = rec["constraints"][0]
    print(
        f"check conditioning       {1e3 * t:8.1f} ms CPU ({t / t_base:5.2f} x baseline; "
        f"target 50 ms)  value {c['max_condition']:.9g} at {c['pose']}"
    )
    v, t = cpu(lambda: verify(dataclasses.replace(p), 1.8, 0.3))
    enc = v["constraints"][0]["max_condition"]
    print(f"verify conditioning      {1e3 * t:8.1f} ms CPU  width {enc['width']:.2e}")
    paving, t = cpu(lambda: pave(p, 0.05), 1)
    areas = {cls: paving.area(None, cls) for cls in ("inner", "boundary", "outer")}
    print(
        f"pave conditioning        {t:8.2f} s CPU   inner {areas['inner']:.3f} "
        f"boundary {areas['boundary']:.3f} outer {areas['outer']:.3f}"
    )
    rng = np.random.default_rng(0)
    R1, r1 = rng.uniform(0.01, 2, 500), rng.uniform(0.01, 2, 500)
    _, t_val = cpu(lambda: worst_condition(p, 0.5, R1, r1, rel=1e-6), 1)
    _, t_dec = cpu(lambda: worst_condition(p, 0.5, R1, r1, decide=50.0), 1)
    print(
        f"500 designs: values {t_val:6.2f} s CPU, verdicts {t_dec:6.2f} s CPU "
        f"({t_val / max(t_dec, 1e-9):4.1f} x faster: choose's feasible)"
    )
    long = with_kind(path_head(moves), KINDS[1])
    rec, t = cpu(lambda: check(long, 1.8, 0.3), 1)
    c = rec["constraints"][0]
    print(
        f"check conditioning on {moves} moves {t:8.2f} s CPU (target 20 s for region)  "
        f"value {c['max_condition']:.9g}"
    )


def region_figures(moves: int, tolerances: list[float], path_tolerances: list[float]) -> None:
    """The leg clearance's region (certify/clearance_region.py) in CPU time, against
    the demo's leg_velocity region (conics) in the same run: the demo at each of
    ``tolerances`` (0: the default, 1e-6 of the diagonal), then a path of ``moves``
    moves at each of ``path_tolerances`` (0 alike).  Targets: 2 s on the demo, 20 s on
    1,500 moves (at the default tolerance)."""
    from gough_design import correct_region
    from gough_design.certify.clearance_region import clearance_region
    from gough_design.certify.contour import ContourStats
    from gough_design.constraints.leg_clearance import pair_list

    def clearance_run(problem, tol):  # type: ignore[no-untyped-def]
        """The region of ``min = 0.05`` over every pair, its CPU time (one run), its stats."""
        st = ContourStats()
        r, t = cpu(
            lambda: clearance_region(
                problem, 0.05, pair_list(6, "all"), problem.plane.bounds, tol, st
            ),
            1,
        )
        return r, t, st

    print(f"-- leg_clearance region (CPU time; load average {os.getloadavg()[0]:.1f})")
    head = DEMO_TOML.split("[[constraint]]")[0]
    base = demo_problem()
    correct_region(base)
    _, t_base = cpu(lambda: correct_region(base), 3)
    print(f"baseline: region of the demo's leg_velocity  {t_base:8.3f} s CPU")
    p = with_kind(head, KINDS[0])
    for tol in tolerances:
        asked = tol if tol > 0 else 1e-6 * p.plane.diagonal
        r, t, st = clearance_run(p, asked)
        print(
            f"region leg_clearance tol {asked:.1e} {t:8.2f} s CPU ({t / t_base:7.1f} x "
            f"baseline; target 2 s)  area {r.area:.6f} valid {r.is_valid}  "
            f"items {st.evaluations} graph {st.graph} small {st.small} "
            f"slack points {st.slack_points}  load {os.getloadavg()[0]:.1f}"
        )
    # The sample lines' knobs (clearance_region.PREDICT, GRAPH_BATCH) at the default
    # tolerance, against every line solved from its box's sides in batches of 256 boxes
    # (as before them), in turns (ABBA).
    from gough_design.certify import clearance_region as cr

    default = 1e-6 * p.plane.diagonal
    knobs = {"PREDICT 0, GRAPH_BATCH 256": (0, 256), "now": (cr.PREDICT, cr.GRAPH_BATCH)}
    saved = cr.PREDICT, cr.GRAPH_BATCH
    times: dict[str, list[float]] = {k: [] for k in knobs}
    for order in (list(knobs), list(knobs)[::-1]):
        for name in order:
            cr.PREDICT, cr.GRAPH_BATCH = knobs[name]
            r, t, st = clearance_run(p, default)
            times[name].append(t)
            print(
                f"  sample lines, {name:26s} {t:6.2f} s CPU  area {r.area:.12f}  "
                f"lines {st.lines} slack points {st.slack_points}  load {os.getloadavg()[0]:.1f}"
            )
    cr.PREDICT, cr.GRAPH_BATCH = saved
    t_old, t_now = (min(times[k]) for k in knobs)
    print(f"  sample lines' knobs: now / before {t_now / t_old:.3f} (best of 2 each)")
    # The demo joined with a box of poses (drawn at tolerances of at least 1e-4 of the
    # diagonal).
    boxed = with_kind(head + "[[box]]\nmin = [-0.1, -0.1, 0.9]\nmax = [0.1, 0.1, 1.1]\n", KINDS[0])
    for tol in (1e-2, 1e-3):
        r, t, st = clearance_run(boxed, tol)
        print(
            f"region leg_clearance, demo + a box, tol {tol:.1e} {t:8.2f} s CPU  area {r.area:.6f} "
            f"valid {r.is_valid}  items {st.evaluations} graph {st.graph} small {st.small}  "
            f"load {os.getloadavg()[0]:.1f}"
        )
    if moves:
        from gough_design.certify.clearance_bnb import clearance_frame

        long = with_kind(path_head(moves), KINDS[0])
        fr = clearance_frame(long, pair_list(6, "all"))
        print(
            f"  the walk's {len(fr.is_box)} moves: {len(cr._union_of_pieces(fr).is_box)} pieces "
            "of the same poses (clearance_region._union_of_pieces: the walk is clipped to "
            "its cube, moves along its edges repeat)"
        )
        for tol in path_tolerances:
            asked = tol if tol > 0 else 1e-6 * long.plane.diagonal
            r, t, st = clearance_run(long, asked)
            print(
                f"region leg_clearance on {moves} moves, tol {asked:.1e} {t:8.2f} s CPU "
                f"(target 20 s)  area {r.area:.9f}  items {st.evaluations}  "
                f"graph {st.graph} slack points {st.slack_points}  "
                f"load {os.getloadavg()[0]:.1f}"
            )
        # Every move its own piece (UNION_PIECES off): what a path that never repeats a
        # move gets, at the default tolerance.
        cr.UNION_PIECES = False
        try:
            asked = 1e-6 * long.plane.diagonal
            r, t, st = clearance_run(long, asked)
            print(
                f"  without the union of pieces, tol {asked:.1e} {t:8.2f} s CPU  "
                f"area {r.area:.9f}  items {st.evaluations}  load {os.getloadavg()[0]:.1f}"
            )
        finally:
            cr.UNION_PIECES = True


#: ``--near``: a part of the demo's plane across its cond = 50 curve (where sigma_5 and
#: sigma_6 are nearly double), for tolerances the whole plane takes minutes at.
NEAR = "R1 = [0.15, 0.3]\nr1 = [1.2, 1.8]"


def conditioning_region_figures(tolerances: list[float], near: bool = False) -> None:
    """The conditioning's region (certify/conditioning_region.py) on the demo in CPU time,
    at each of ``tolerances``, against the demo's leg_velocity region (conics) in the
    same run.  Target: 2 s for ``region`` with both coupled kinds on the demo.  With
    ``near``, on :data:`NEAR`'s part of the plane."""
    from gough_design import correct_region
    from gough_design.certify.conditioning_region import conditioning_region
    from gough_design.certify.contour import ContourStats

    print(f"-- conditioning region (CPU time; load average {os.getloadavg()[0]:.1f})")
    head = DEMO_TOML.split("[[constraint]]")[0]
    base = demo_problem()
    correct_region(base)
    _, t_base = cpu(lambda: correct_region(base), 3)
    print(f"baseline: region of the demo's leg_velocity  {t_base:8.3f} s CPU")
    if near:
        head = head.replace("R1 = [0.0, 2.0]\nr1 = [0.0, 2.0]", NEAR)
        print(f"plane {NEAR!r}")
    p = with_kind(head, KINDS[1])
    c = p.constraints[0]
    for tol in tolerances:
        st = ContourStats()
        r, t = cpu(
            lambda tol=tol, st=st: conditioning_region(p, c.length, c.max, p.plane.bounds, tol, st),
            1,
        )
        print(
            f"region conditioning tol {tol:.1e} {t:8.2f} s CPU ({t / t_base:7.1f} x "
            f"baseline; target 2 s)  area {r.area:.6f} valid {r.is_valid}  "
            f"items {st.evaluations} inner {st.inner} outer {st.outer} graph {st.graph} "
            f"small {st.small}  load {os.getloadavg()[0]:.1f}"
        )


def mixed_region_figures(moves: int) -> None:
    """``region`` as the command line draws it (:func:`gough_design.correct_region`, its
    default tolerance): the demo with the conditioning, and with both coupled kinds,
    each drawn where the demo's leg_velocity leaves designs (``closed_region``'s mask)
    and, in the same run, over the whole plane (the mask ignored: as before it);
    with ``moves``, the bench's walk with the demo's leg_velocity and both kinds.
    Target: 2 s with both on the demo, 20 s on 1,500 moves."""
    from gough_design import correct_region
    from gough_design.constraints.conditioning import Conditioning

    print(f"-- region, mixed (CPU time; load average {os.getloadavg()[0]:.1f})")
    base = demo_problem()
    correct_region(base)
    _, t_base = cpu(lambda: correct_region(base), 3)
    print(f"baseline: region of the demo's leg_velocity  {t_base:8.3f} s CPU")
    masked = Conditioning.closed_region

    def whole(self, *a, mask=None, **k):  # type: ignore[no-untyped-def]
        del mask
        return masked(self, *a, **k)

    cases = {"conditioning": KINDS[1], "both kinds": KINDS[0] + KINDS[1]}
    for name, tables in cases.items():
        p = parse_problem(tomllib.loads(DEMO_TOML + tables))
        for label, method in (("masked", masked), ("whole plane", whole)):
            Conditioning.closed_region = method  # type: ignore[method-assign]
            try:
                r, t = cpu(lambda p=p: correct_region(p)[None], 1)
            finally:
                Conditioning.closed_region = masked  # type: ignore[method-assign]
            print(
                f"region demo + {name:12s} {label:11s} {t:8.2f} s CPU ({t / t_base:7.1f} x "
                f"baseline; target 2 s with both)  area {r.area:.6f}  "
                f"load {os.getloadavg()[0]:.1f}"
            )
    if moves:
        long = parse_problem(
            tomllib.loads(
                path_head(moves)
                + DEMO_TOML[DEMO_TOML.index("[[constraint]]") :]
                + KINDS[0]
                + KINDS[1]
            )
        )
        r, t = cpu(lambda: correct_region(long)[None], 1)
        print(
            f"region walk of {moves} moves + both kinds {t:8.2f} s CPU (target 20 s)  "
            f"area {r.area:.6f}  load {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    import sys

    if "--region-mixed" in sys.argv:
        sys.argv.remove("--region-mixed")
        ap = argparse.ArgumentParser()
        ap.add_argument("--moves", type=int, default=0)
        mixed_region_figures(ap.parse_args().moves)
        sys.exit(0)

    if "--region-conditioning" in sys.argv:
        sys.argv.remove("--region-conditioning")
        ap = argparse.ArgumentParser()
        ap.add_argument("--tolerances", type=float, nargs="*", default=[0.1, 0.05])
        ap.add_argument("--near", action="store_true", help="the plane NEAR, not the demo's")
        a = ap.parse_args()
        conditioning_region_figures(a.tolerances, a.near)
    elif "--region" in sys.argv:
        sys.argv.remove("--region")
        ap = argparse.ArgumentParser()
        ap.add_argument("--moves", type=int, default=1500)
        ap.add_argument("--tolerances", type=float, nargs="*", default=[1e-2, 1e-3, 0.0])
        ap.add_argument("--path-tolerances", type=float, nargs="*", default=[1e-2, 0.0])
        a = ap.parse_args()
        region_figures(a.moves, a.tolerances, a.path_tolerances)
    elif "--conditioning" in sys.argv:
        sys.argv.remove("--conditioning")
        ap = argparse.ArgumentParser()
        ap.add_argument("--moves", type=int, default=1500)
        conditioning_figures(ap.parse_args().moves)
    else:
        main()
