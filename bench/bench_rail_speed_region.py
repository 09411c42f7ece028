"""The rail speed's region (issue 18: ``leg_velocity`` on a sliding robot): ``region``.

    PYTHONPATH=src python bench/bench_rail_speed_region.py [--tolerance REL]

docs/examples/rail.toml with a rail speed added (``max = 0.5``, the velocities
``[0, 0, 0.3]`` and ``[0.2, 0.1, 0]``): the region at the default tolerance
(1e-6 of the diagonal unless ``--tolerance``), against, in the same process,
rail.toml's own ``rail_stroke`` region (the baseline: the closed form of
docs/derivation.md section 14) and the rail speed alone (reach as its only
other bound).  Then the contour engine's pose-split rule for unbounded
enclosures (``certify.contour.SPLIT_UNBOUNDED_POSE``) on and off at 1e-3 of the
diagonal: its small boxes (decided at the tolerance, one by one) and CPU time.
Last ``tightest`` of each constraint of rail.toml + the rail speed (its
confirming regions now draw the rail speed: ``confirmed`` true where it binds).
CPU time (the machine is shared) and wall time, with the load average; each
region's WKB hashed (``sha``), so that two runs (``bench/ab.py --baseline``)
show whether the answers are identical.

``--degenerate``: the random property's degenerate robots (vertical or tilted
parallel rails, one pose, motions along the rails at the bound: the rail
speed's slack vanishes on an open set), the contour engine at 1e-2 and 1e-3 of
the diagonal with its flat rule on and off (``certify.contour.FLAT_ROUNDOFF``,
0: off, the engine as before) in the same process.  The rule off is skipped
for both motions along the rails at 1e-3 unless ``--all-off`` (the vertical
case did not finish in 10 minutes before the rule: every box of the reach
region is a boundary box, about 10^6 of them).
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import os
import time
import tomllib
from pathlib import Path

import numpy as np
import shapely

from gough_design import correct_region
from gough_design.certify import contour
from gough_design.certify.contour import ContourStats, contour_region
from gough_design.load import parse_problem
from gough_design.testing.sliding import flat_rail_doc
from gough_design.tightest import tightest

RAIL = Path(__file__).resolve().parent.parent / "docs" / "examples" / "rail.toml"
SPEED = {"kind": "leg_velocity", "max": 0.5, "velocities": [[0.0, 0.0, 0.3], [0.2, 0.1, 0.0]]}


def timed(run):  # type: ignore[no-untyped-def]
    wall, cpu = time.perf_counter(), time.process_time()
    value = run()
    return value, time.process_time() - cpu, time.perf_counter() - wall


def _problem(stroke: bool, speed: bool):  # type: ignore[no-untyped-def]
    doc = tomllib.loads(RAIL.read_text())
    doc["constraint"] = ([doc["constraint"][0]] if stroke else []) + ([SPEED] if speed else [])
    return parse_problem(doc)


def sha(g) -> str:  # type: ignore[no-untyped-def]
    return hashlib.sha256(shapely.to_wkb(g)).hexdigest()[:12]


def _along(rail: list[float]) -> dict:  # type: ignore[type-arg]
    """The first draw with parallel rails along ``rail`` and both motions along them at
    the bound: the rail speed is the bound at every reachable design."""
    doc = flat_rail_doc()
    e = np.array(rail, float)
    v = (0.1 * e / np.linalg.norm(e)).tolist()
    doc["robot"]["rail_dirs"] = [list(rail)] * 3
    doc["constraint"][0]["velocities"] = [v]
    doc["constraint"][0]["twists"] = [{"v": v, "omega_deg_s": [0.0, 0.0, 0.0]}]
    return doc


def degenerate(all_off: bool) -> None:
    cases = [
        ("first draw (twist at the bound, translation not)", flat_rail_doc()),
        ("vertical rails, both motions along them", _along([0.0, 0.0, 1.0])),
        ("tilted rails, both motions along them", _along([0.3, 0.0, 1.0])),
    ]
    flat = getattr(contour, "FLAT_ROUNDOFF", None)
    for name, doc in cases:
        p = parse_problem(copy.deepcopy(doc))
        for rel in (1e-2, 1e-3):
            tol = rel * p.plane.diagonal
            for rule in (flat, 0.0) if flat is not None else (None,):
                if rule is not None:
                    contour.FLAT_ROUNDOFF = rule
                if rule == 0.0 and rel < 1e-2 and "along" in name and not all_off:
                    print(f"{name} at {rel:g}, flat rule off: skipped (--all-off)")
                    continue
                st = ContourStats()
                g, cpu, wall = timed(
                    lambda st=st, tol=tol, p=p: contour_region(p, None, tol, stats=st)
                )
                label = "on" if rule else "off" if rule == 0.0 else "n/a"
                print(
                    f"{name} at {rel:g}, flat rule {label}: {cpu:.2f} s CPU ({wall:.2f} wall, "
                    f"load {os.getloadavg()[0]:.1f}); {st.small} small, {st.inner} inner, "
                    f"{st.outer} outer, {st.graph} graph boxes, {st.extra.get('flat', 0)} flat "
                    f"items; area {g.area:.6f} sha {sha(g)}",
                    flush=True,
                )
            if flat is not None:
                contour.FLAT_ROUNDOFF = flat


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tolerance", type=float, default=1e-6)
    parser.add_argument("--degenerate", action="store_true")
    parser.add_argument("--all-off", action="store_true")
    parser.add_argument("--no-tightest", action="store_true")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} (2 shared CPUs)")
    if args.degenerate:
        degenerate(args.all_off)
        print(f"load average {os.getloadavg()[0]:.1f}")
        return
    cases = [
        ("rail_stroke alone (baseline)", True, False),
        ("rail_stroke + rail speed", True, True),
        ("rail speed alone", False, True),
    ]
    base = None
    for name, stroke, speed in cases:
        p = _problem(stroke, speed)
        tol = args.tolerance * p.plane.diagonal
        r, cpu, wall = timed(lambda p=p, tol=tol: correct_region(p, tol))
        g = r[None]
        base = cpu if base is None else base
        print(
            f"{name}: {cpu:.2f} s CPU ({wall:.2f} wall), x{cpu / base:.2f} the baseline; "
            f"area {g.area:.6f}, {len(g.exterior.coords) if g.geom_type == 'Polygon' else '-'} "
            f"vertices, valid {g.is_valid}, method {r.method!r}, sha {sha(g)}"
        )
    p = _problem(False, True)
    tol = 1e-3 * p.plane.diagonal
    for on in (True, False):
        contour.SPLIT_UNBOUNDED_POSE = on
        st = ContourStats()
        g, cpu, wall = timed(lambda st=st: contour_region(p, None, tol, stats=st))
        print(
            f"rail speed alone at 1e-3, SPLIT_UNBOUNDED_POSE={on}: {cpu:.2f} s CPU "
            f"({wall:.2f} wall); {st.small} small boxes, {st.graph} graph, {st.outer} outer, "
            f"{st.evaluations} item evaluations; area {g.area:.6f} sha {sha(g)}"
        )
    contour.SPLIT_UNBOUNDED_POSE = True
    if args.no_tightest:
        print(f"load average {os.getloadavg()[0]:.1f}")
        return
    both = _problem(True, True)
    for k, side in ((1, "max"), (1, "min"), (2, "max")):
        answer, cpu, wall = timed(lambda k=k, side=side: tightest(both, k, side))
        print(
            f"tightest --constraint {k} --bound {side}: {answer['bound']:.9g} confirmed "
            f"{answer['confirmed']}, {cpu:.2f} s CPU ({wall:.2f} wall)"
        )
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
