"""``choose`` on a problem file with ``[[sweep]]`` tables: the sweep, then its best grid point.

``choose PROBLEM -o DIR`` on a sweep file computes the sweep into
``DIR/sweep`` (the files of ``gough-design sweep PROBLEM -o DIR/sweep``, in
this process; slices already there for this very file are reused, so a
sweep run first on a cluster into ``DIR/sweep`` is not computed again),
takes the grid point of the largest margin (the sweep's ``best.json``), and
chooses the design on that grid point's problem as on any file.
``report.html`` gains a section of its own (:func:`sweep_section`): the
sweep's figure and the table of its grid points with the best one marked;
``best.json`` gains ``"sweep"`` (:func:`sweep_record`): the grid point, its
values and where the sweep's files are.
"""

from __future__ import annotations

import csv
import html
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .io.fmt import number
from .io.table import Column, Table

__all__ = [
    "MAX_ROWS",
    "SweepPart",
    "has_sweep_tables",
    "read_part",
    "sweep_record",
    "sweep_section",
]

#: The most grid points the report's table lists (slices.csv has them all).
MAX_ROWS = 200

_TABLE = re.compile(r"^\s*\[\[\s*sweep\s*\]\]", re.MULTILINE)


def has_sweep_tables(text: str) -> bool:
    """Whether a problem file's text has a ``[[sweep]]`` table (a line that opens one).

    >>> has_sweep_tables('[[sweep]]\\nkey = "constraint.1.max"\\nvalues = [1, 2]\\n')
    True
    >>> has_sweep_tables('title = "[[sweep]] in a string"\\n')
    False
    """
    return _TABLE.search(text) is not None


@dataclass(frozen=True)
class SweepPart:
    """What the report and best.json say of the sweep a choice was made in."""

    best: dict[str, Any]  #: the sweep's best.json
    size: int  #: grid points
    directory: str  #: the sweep's files, relative to choose's DIR
    header: list[str]  #: slices.csv's header
    rows: list[list[str]] = field(default_factory=list)  #: its first rows, and the best's
    figure: bytes | None = None  #: sweep.png


def read_part(directory: Path, name: str = "sweep") -> SweepPart:
    """The sweep's answers in ``directory / name`` (written by ``sweep.run_sweep``).

    At most :data:`MAX_ROWS` rows of slices.csv are kept (the best grid
    point's rows always): the table of a grid of 10^4 points is in the file.
    """
    where = directory / name
    best = json.loads((where / "best.json").read_text(encoding="utf-8"))
    size = json.loads((where / "sweep.json").read_text(encoding="utf-8"))["size"]
    index = best.get("index")
    rows: list[list[str]] = []
    with open(where / "slices.csv", newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        for row in reader:
            if len(rows) < MAX_ROWS or (index is not None and row[0] == str(index)):
                rows.append(row)
    png = where / "sweep.png"
    return SweepPart(
        best, int(size), name, header, rows, png.read_bytes() if png.exists() else None
    )


def sweep_record(part: SweepPart) -> dict[str, Any]:
    """``best.json``'s ``"sweep"``: the grid point chosen in, its values, margin and area."""
    best = part.best
    return {
        "index": best.get("index"),
        "values": best.get("values"),
        "margin": best.get("margin"),
        "area": best.get("area"),
        "grid_points": part.size,
        "directory": part.directory,
        "rule": "the grid point of the largest margin (the sweep's best.json); "
        "the design chosen on its problem",
    }


def _cell(text: str) -> str:
    """A slices.csv cell as the report shows it: a number to 4 digits, a text as it is."""
    try:
        return number(float(text))
    except ValueError:
        return text


def sweep_section(part: SweepPart, units: str | None = None) -> str:
    """The report's section on the sweep: how the grid point was chosen, the figure, the table."""
    esc = html.escape
    best = part.best
    index = best.get("index")
    values = best.get("values") or {}
    where = f"{part.directory}/"
    said = ", ".join(
        f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items()
    )
    u = f" {units}" if units else ""
    margin, area = f"{best.get('margin') or 0:.4g}", f"{best.get('area') or 0:.4g}"
    lines = [
        "<h2>Sweep</h2>",
        f"<p>The problem file sweeps {len(values)} "
        f"parameter{'' if len(values) == 1 else 's'} over {part.size} grid points "
        f"(the files of <code>gough-design sweep</code> are in <code>{esc(where)}</code>). "
        f"The design above was chosen on grid point <b>{index}</b> ({esc(said)}): the grid "
        f"point whose region has the largest margin, {esc(margin)}{esc(u)} (region area "
        f"{esc(area)}).</p>",
    ]
    if part.figure is not None:
        import base64

        data = base64.b64encode(part.figure).decode("ascii")
        lines.append(
            "<figure style='width:98%'><img alt='sweep' "
            f"src='data:image/png;base64,{data}'><figcaption>Each panel is one grid point's "
            "region; its dot is that region's design of the largest margin, and the star "
            f"marks grid point {index}'s, the sweep's best. The design chosen above is "
            "chosen inside that grid point's region by the report's objective, so it need "
            "not sit at the star.</figcaption></figure>"
        )
    # A row of slices.csv is its header's cells in order.
    columns = [Column(str(j), h, format=_cell) for j, h in enumerate(part.header)]
    table = Table(
        columns,
        part.rows,
        [index is not None and row[0] == str(index) for row in part.rows],
    )
    shown = len({r[0] for r in part.rows})
    more = (
        f" The first {shown} of {part.size} grid points (and the best); all are in "
        f"<code>{esc(where)}slices.csv</code>."
        if shown < part.size
        else ""
    )
    lines += [
        f"<p>Each grid point's region, its best node and margin (the chosen grid point "
        f"highlighted).{more}</p>",
        "<style>tr.best td{background:#e2f5e2;font-weight:bold}</style>",
        table.html("sweep", "best"),
    ]
    return "\n".join(lines)
