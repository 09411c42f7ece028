"""The one row model (:mod:`gough_design.io.table`) against the renderings it replaced.

Run: ``PYTHONPATH=src python bench/bench_io.py [--nodes 2000] [--repeat 7]``.

In one process, on the same rows, times (CPU, ``time.process_time``: the
machine is shared) the former code, written out below as it was, and the
:class:`~gough_design.io.table.Table` rendering that replaced it, and asserts
that both give the same text:

* ``nodes.csv`` of ``choose`` on the demo (``--nodes`` nodes): ``csv.writer``
  over the rows, against ``Table.csv``;
* the report's check table (HTML) of the pocket's check at its middle design,
  its rows repeated to a few hundred: the former f-string loop against
  ``Table.html``;
* the ``check`` terminal table of the same rows: the former
  ``cli.shared.table`` against ``Table.text``;
* the sweep section's table: 1000 grid points of 12 columns.

Prints the median CPU time of each, the ratio new / former, and the load
average before and after.  The lead reruns it on an idle machine.
"""

from __future__ import annotations

import argparse
import csv
import html
import io
import os
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gough_design
from gough_design.io.table import Column, Table

# --- the former renderings (before io/table.py), verbatim but for names ---------------


def former_nodes_csv(head: list[str], rows: list[list[Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(head)
    writer.writerows([[f"{v:.10g}" if isinstance(v, float) else v for v in r] for r in rows])
    return buffer.getvalue()


def former_check_html(rows: list[dict[str, str]]) -> str:
    esc = html.escape
    head = ("constraint", "kind", "quantity", "worst", "bound", "ratio", "ok", "witness")
    out = ["<table class='check'><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for r in rows:
        mark = " class='violated'" if r["ok"] != "yes" else ""
        out.append(f"<tr{mark}>" + "".join(f"<td>{esc(r[h])}</td>" for h in head) + "</tr>")
    out.append("</table>")
    return "".join(out)


def former_text_table(rows: Sequence[Sequence[str]], align: str = "") -> list[str]:
    count = len(rows[0])
    align = align or "r" + "l" * (count - 1)
    widths = [max(len(r[j]) for r in rows) for j in range(count)]
    lines = []
    for r in rows:
        cells = [
            c.rjust(w) if a == "r" else c.ljust(w) for c, w, a in zip(r, widths, align, strict=True)
        ]
        lines.append(("  " + "  ".join(cells)).rstrip())
    return lines


def former_sweep_html(header: list[str], rows: list[list[str]], index: int, cell: Any) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = []
    for row in rows:
        mark = " class='best'" if row[0] == str(index) else ""
        body.append(f"<tr{mark}>" + "".join(f"<td>{esc(cell(c))}</td>" for c in row) + "</tr>")
    return f"<table class='sweep'><tr>{head}</tr>{''.join(body)}</table>"


# --- timing ------------------------------------------------------------------------------


def cpu(run: Callable[[], Any], repeat: int) -> float:
    run()
    times = []
    for _ in range(repeat):
        started = time.process_time()
        run()
        times.append(time.process_time() - started)
    return statistics.median(times)


def compare(name: str, former: Callable[[], Any], new: Callable[[], Any], repeat: int) -> None:
    assert former() == new(), f"{name}: the renderings differ"
    t0, t1 = cpu(former, repeat), cpu(new, repeat)
    print(f"{name:<44} former {1e3 * t0:8.2f} ms  new {1e3 * t1:8.2f} ms  ratio {t1 / t0:5.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}")
    from gough_design import check, choose, demo_problem, load_problem
    from gough_design.choose import nodes_table
    from gough_design.report import CHECK_COLUMNS, _node_cell, check_rows
    from gough_design.sweep_report import _cell

    choice = choose(demo_problem(), args.nodes)
    head, rows = nodes_table(choice)
    nodes = [Column(name, format=_node_cell) for name in head]
    compare(
        f"nodes.csv, {len(rows)} rows x {len(head)}",
        lambda: former_nodes_csv(head, rows),
        lambda: Table(nodes, rows).csv(),
        args.repeat,
    )

    root = Path(gough_design.__file__).resolve().parents[2]
    pocket = load_problem(root / "docs" / "examples" / "pocket.toml")
    (a, b), (c, d) = pocket.plane.R1, pocket.plane.r1
    records = check_rows(pocket, check(pocket, (a + b) / 2, (c + d) / 2)) * 200
    compare(
        f"report check table (HTML), {len(records)} rows",
        lambda: former_check_html(records),
        lambda: Table(CHECK_COLUMNS, records, [r["ok"] != "yes" for r in records]).html(),
        args.repeat,
    )
    keys = ("constraint", "kind", "quantity", "worst", "bound", "ratio", "ok", "witness")
    columns = [Column(k, align="r" if j == 0 else "l") for j, k in enumerate(keys)]
    compare(
        f"terminal table (text), {len(records)} rows",
        lambda: former_text_table([keys, *([r[k] for k in keys] for r in records)]),
        lambda: Table(columns, records).text(),
        args.repeat,
    )

    header = ["index", "constraint[1].max", *(f"column {j}" for j in range(10))]
    grid = [
        [str(i), f"{0.1 + i / 1000:.6g}", *(f"{(i * j) % 97 / 7:.9g}" for j in range(10))]
        for i in range(1, 1001)
    ]
    sweep_columns = [Column(str(j), h, format=_cell) for j, h in enumerate(header)]
    compare(
        f"sweep table (HTML), {len(grid)} rows x {len(header)}",
        lambda: former_sweep_html(header, grid, 500, _cell),
        lambda: Table(
            sweep_columns,
            grid,
            [row[0] == "500" for row in grid],
        ).html("sweep", "best"),
        args.repeat,
    )
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
