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
CPU time (the machine is shared) and wall time, with the load average.
"""

from __future__ import annotations

import argparse
import os
import time
import tomllib
from pathlib import Path

from gough_design import correct_region
from gough_design.certify import contour
from gough_design.certify.contour import ContourStats, contour_region
from gough_design.load import parse_problem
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


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tolerance", type=float, default=1e-6)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} (2 shared CPUs)")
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
            f"vertices, valid {g.is_valid}, method {r.method!r}"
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
            f"{st.evaluations} item evaluations; area {g.area:.6f}"
        )
    contour.SPLIT_UNBOUNDED_POSE = True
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
