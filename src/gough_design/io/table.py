"""One row model for every table an answer is shown in: terminal text, HTML, CSV.

A :class:`Table` is its :class:`Column` s (a key, a heading, a unit, an
alignment, a cell format) and its rows (mappings key -> value); rows can be
marked (a violated bound).  It renders as

* :meth:`Table.text`: fixed-width lines for the terminal (``check``,
  ``verify``), each column as wide as its widest cell;
* :meth:`Table.html`: an escaped ``<table>`` for ``report.html``, marked rows
  of class ``violated``;
* :meth:`Table.csv`: comma-separated text (``nodes.csv``), quoted as
  :mod:`csv` quotes.

The cells are the same in all three: a column's ``format`` turns a value into
its text (default :class:`str`; a text stays as it is).  Only the standard
library's :mod:`html` and :mod:`csv` are imported, by the rendering that needs
them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Column", "Table"]


@dataclass(frozen=True)
class Column:
    """One column of a :class:`Table`.

    Attributes
    ----------
    key : str
        The row's key of this column's values.
    heading : str
        What the header shows (default: ``key``), followed by `` (unit)`` when
        the column has a unit.
    unit : str
        The values' unit, said once in the heading; ``""`` for none.
    align : str
        ``"l"`` (left) or ``"r"`` (right), in the terminal text.
    format : callable, optional
        Value -> cell text (default :class:`str`).
    """

    key: str
    heading: str = ""
    unit: str = ""
    align: str = "l"
    format: Callable[[Any], str] | None = None

    def __post_init__(self) -> None:
        if self.align not in ("l", "r"):
            raise ValueError(f"column {self.key!r}: align {self.align!r}; expected 'l' or 'r'")

    @property
    def title(self) -> str:
        """The header cell: the heading and the unit."""
        name = self.heading or self.key
        return f"{name} ({self.unit})" if self.unit else name

    def cell(self, value: Any) -> str:
        """A value as this column's text."""
        return (self.format or str)(value)


def _cut(row: Sequence[Any], n: int) -> Sequence[Any]:
    """A row of values in column order, made ``n`` long: empty cells added, extra ones cut."""
    return row if len(row) == n else [*row[:n], *[""] * (n - len(row))]


@dataclass(frozen=True)
class Table:
    """Rows under named columns, rendered as text, HTML or CSV.

    Attributes
    ----------
    columns : sequence of Column
        In the order shown.
    rows : sequence of mapping or of sequence
        Each row: column key -> value (keys not in ``columns`` are ignored, a
        missing one is an empty cell), or the values in column order.
    marked : sequence of bool
        One per row, or empty for none: a marked row is drawn as such (HTML:
        ``class='violated'``).

    Examples
    --------
    >>> t = Table(
    ...     [Column("#", align="r"), Column("kind"), Column("worst", unit="m/s")],
    ...     [{"#": 1, "kind": "leg_velocity", "worst": 0.3}, {"#": 12, "kind": "a<b", "worst": ""}],
    ...     marked=[False, True],
    ... )
    >>> print("\\n".join(t.text()))
       #  kind          worst (m/s)
       1  leg_velocity  0.3
      12  a<b
    >>> print(t.html().replace("</tr>", "</tr>\\n"))
    <table class='check'><tr><th>#</th><th>kind</th><th>worst (m/s)</th></tr>
    <tr><td>1</td><td>leg_velocity</td><td>0.3</td></tr>
    <tr class='violated'><td>12</td><td>a&lt;b</td><td></td></tr>
    </table>
    >>> print(t.csv(), end="")
    #,kind,worst (m/s)
    1,leg_velocity,0.3
    12,a<b,
    """

    columns: Sequence[Column]
    rows: Sequence[Mapping[str, Any] | Sequence[Any]]
    marked: Sequence[bool] = field(default=())

    def __post_init__(self) -> None:
        if self.marked and len(self.marked) != len(self.rows):
            raise ValueError(f"{len(self.marked)} marks for {len(self.rows)} rows")

    def cells(self) -> list[tuple[str, ...]]:
        """Every row's cells as text, in column order (no header)."""
        keys = [c.key for c in self.columns]
        formats = [c.format or str for c in self.columns]
        n = len(keys)
        if not self.rows or not n:
            return [() for _ in self.rows]
        by_key = [row for row in self.rows if isinstance(row, Mapping)]
        if len(by_key) == len(self.rows):
            pairs = list(zip(keys, formats, strict=True))
            return [tuple([f(row.get(k, "")) for k, f in pairs]) for row in by_key]
        ordered = [
            [row.get(k, "") for k in keys] if isinstance(row, Mapping) else _cut(row, n)
            for row in self.rows
        ]
        # Column by column: one map per column, not a Python call per cell.
        columns = zip(formats, zip(*ordered, strict=True), strict=True)
        return list(zip(*[list(map(f, values)) for f, values in columns], strict=True))

    def _marks(self) -> Sequence[bool]:
        return self.marked or [False] * len(self.rows)

    def text(self) -> list[str]:
        """The lines of a fixed-width table, the header first.

        Each column is as wide as its widest cell, aligned as the column says;
        every line is indented by two spaces, the columns are two spaces
        apart, and trailing spaces are dropped.
        """
        lines = [tuple(c.title for c in self.columns), *self.cells()]
        widths = [max(len(r[j]) for r in lines) for j in range(len(self.columns))]
        out = []
        for r in lines:
            cells = [
                text.rjust(w) if c.align == "r" else text.ljust(w)
                for text, w, c in zip(r, widths, self.columns, strict=True)
            ]
            out.append(("  " + "  ".join(cells)).rstrip())
        return out

    def html(self, css_class: str = "check", mark_class: str = "violated") -> str:
        """The table as one line of HTML of class ``css_class``, every cell escaped;
        marked rows of class ``mark_class``."""
        import html

        esc = html.escape
        head = "".join(f"<th>{esc(c.title)}</th>" for c in self.columns)
        out = [f"<table class='{esc(css_class)}'><tr>{head}</tr>"]
        attr = f" class='{esc(mark_class)}'"
        for cells, mark in zip(self.cells(), self._marks(), strict=True):
            row = "".join(f"<td>{esc(c)}</td>" for c in cells)
            out.append(f"<tr{attr if mark else ''}>{row}</tr>")
        out.append("</table>")
        return "".join(out)

    def csv(self) -> str:
        """The table as CSV text: the header, then a line per row, each ending in ``\\n``."""
        import csv
        import io  # the standard library's (an absolute import)

        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([c.title for c in self.columns])
        writer.writerows(self.cells())
        return buffer.getvalue()
