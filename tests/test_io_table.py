"""The one row model: the same cells as terminal text, as HTML and as CSV.

The renderings are read back by independent means: the text by column offsets
computed here from the widest cells, the HTML by the standard library's
:class:`html.parser.HTMLParser`, the CSV by :mod:`csv`.
"""

from __future__ import annotations

import csv
import io
from html.parser import HTMLParser
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gough_design.io.table import Column, Table

COLUMNS = (
    Column("#", align="r"),
    Column("kind"),
    Column("worst", unit="m/s", format=lambda v: f"{v:.3g}" if isinstance(v, float) else str(v)),
    Column("where", "where the worst is"),
)
ROWS = [
    {"#": 1, "kind": "leg_velocity", "worst": 0.299691, "where": "leg 2, segment 1"},
    {"#": 12, "kind": "<b>&", "worst": "", "where": 'say "a, b"'},
]
CELLS = [
    ["1", "leg_velocity", "0.3", "leg 2, segment 1"],
    ["12", "<b>&", "", 'say "a, b"'],
]
HEADER = ["#", "kind", "worst (m/s)", "where the worst is"]


class _Cells(HTMLParser):
    """The header cells, each row's cells and each row's class, as a browser reads them."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.rows: list[list[str]] = []
        self.classes: list[str | None] = []
        self.tables: list[str | None] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "table":
            self.tables.append(dict(attrs).get("class"))
        elif tag == "tr":
            self.rows.append([])
            self.classes.append(dict(attrs).get("class"))
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def parse_html(text: str) -> _Cells:
    parser = _Cells()
    parser.feed(text)
    parser.close()
    return parser


def text_cells(lines: list[str], widths: list[int], aligns: list[str]) -> list[list[str]]:
    """Cut each line at the offsets two-space indent and two-space gaps give."""
    out = []
    for line in lines:
        line = line.ljust(2 + sum(widths) + 2 * (len(widths) - 1))
        cells, at = [], 2
        for w in widths:
            cells.append(line[at : at + w])
            at += w + 2
        out.append(cells)
    for row in out:
        for j, (cell, a) in enumerate(zip(row, aligns, strict=True)):
            # right-aligned cells are padded on the left, left-aligned on the right
            row[j] = cell.lstrip(" ") if a == "r" else cell.rstrip(" ")
    return out


def test_text_rendering() -> None:
    lines = Table(COLUMNS, ROWS).text()
    assert lines == [
        "   #  kind          worst (m/s)  where the worst is",
        "   1  leg_velocity  0.3          leg 2, segment 1",
        '  12  <b>&                       say "a, b"',
    ]


def test_html_rendering_escapes_and_marks() -> None:
    page = Table(COLUMNS, ROWS, marked=[False, True]).html()
    assert page.startswith("<table class='check'><tr><th>") and page.endswith("</table>")
    assert "&lt;b&gt;&amp;" in page and "<b>" not in page
    read = parse_html(page)
    assert read.tables == ["check"]
    assert read.rows == [HEADER, *CELLS]
    assert read.classes == [None, None, "violated"]
    assert parse_html(Table(COLUMNS, ROWS).html()).classes == [None, None, None]
    assert parse_html(Table(COLUMNS, ROWS).html("slack")).tables == ["slack"]


def test_csv_rendering_quotes_what_it_must() -> None:
    text = Table(COLUMNS, ROWS).csv()
    assert text.splitlines()[0] == "#,kind,worst (m/s),where the worst is"
    assert text.endswith("\n") and "\r" not in text
    assert list(csv.reader(io.StringIO(text))) == [HEADER, *CELLS]


def test_a_missing_key_is_an_empty_cell_and_extra_keys_are_ignored() -> None:
    table = Table([Column("a"), Column("b")], [{"a": 1, "z": "not shown"}, {"b": "x"}])
    assert table.cells() == [("1", ""), ("", "x")]
    assert "not shown" not in table.html() + table.csv() + "".join(table.text())


def test_bad_tables_are_refused() -> None:
    with pytest.raises(ValueError, match="align"):
        Column("a", align="c")
    with pytest.raises(ValueError, match="1 marks for 2 rows"):
        Table([Column("a")], [{"a": 1}, {"a": 2}], marked=[True])


# Cells of any printable text: markup, quotes, commas, spaces; no line breaks (a
# terminal row is one line) and no carriage returns (HTML folds them into newlines).
_cell = st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=12)


@given(
    st.integers(1, 4).flatmap(
        lambda n: st.tuples(
            st.lists(st.sampled_from("lr"), min_size=n, max_size=n),
            st.lists(st.lists(_cell, min_size=n, max_size=n), max_size=6),
            st.lists(
                st.text("abcdefgh", min_size=1, max_size=6), min_size=n, max_size=n, unique=True
            ),
        )
    ),
    st.data(),
)
def test_three_renderings_hold_the_same_cells(shape: Any, data: st.DataObject) -> None:
    aligns, cells, keys = shape
    marked = data.draw(st.lists(st.booleans(), min_size=len(cells), max_size=len(cells)))
    columns = [Column(k, align=a) for k, a in zip(keys, aligns, strict=True)]
    rows = [dict(zip(keys, r, strict=True)) for r in cells]
    table = Table(columns, rows, marked)
    # CSV
    assert list(csv.reader(io.StringIO(table.csv()))) == [keys, *cells]
    # HTML
    read = parse_html(table.html())
    assert read.rows == [keys, *cells]
    assert read.classes == [None, *("violated" if m else None for m in marked)]
    # text: columns at the offsets the widest cells give, trailing spaces dropped
    lines = table.text()
    assert len(lines) == 1 + len(cells)
    assert all(line == line.rstrip() for line in lines)
    widths = [max(len(r[j]) for r in [keys, *cells]) for j in range(len(keys))]
    # (padding is spaces; a line's trailing whitespace, any, is dropped: compare stripped)
    expected = [[c.strip() for c in r] for r in [keys, *cells]]
    got = [[c.strip() for c in r] for r in text_cells(lines, widths, aligns)]
    assert got == expected


def test_rows_in_column_order_are_the_same_table() -> None:
    by_key = Table(COLUMNS, ROWS, marked=[True, False])
    in_order = Table(COLUMNS, [[r[c.key] for c in COLUMNS] for r in ROWS], marked=[True, False])
    assert in_order.text() == by_key.text()
    assert in_order.html() == by_key.html() and in_order.csv() == by_key.csv()
    # a short row gets empty cells, a long one is cut to the columns
    ragged = Table([Column("a"), Column("b")], [["1"], ["2", "3", "4"]])
    assert list(csv.reader(io.StringIO(ragged.csv()))) == [["a", "b"], ["1", ""], ["2", "3"]]
