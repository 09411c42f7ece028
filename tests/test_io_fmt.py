"""The one number formatter and the one pose formatter.

The numbers are checked by reading them back: the text is within half a unit
of its last digit of the number (a closed-form bound), has the digits asked
for, and an exponent only outside [1e-4, 1e9).  The poses against sentences
written here.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from gough_design.io.fmt import number, pose, significant

_finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)


def _decimals(text: str) -> int:
    mantissa = text.split("e")[0]
    return len(mantissa.split(".")[1]) if "." in mantissa else 0


@given(_finite, st.integers(1, 10))
@example(100046.3, 4)
@example(0.634519, 4)
@example(999.96, 4)  # rounds up to the next power of ten
@example(1e-4, 3)
@example(-2.5e-7, 3)
@example(123456789.0, 4)
def test_significant_reads_back_within_half_its_last_digit(x: float, digits: int) -> None:
    for trim in (False, True):
        text = significant(x, digits, trim=trim)
        if x == 0:
            assert text == ("0" if trim else f"{x:g}")
            continue
        back = float(text)
        magnitude = math.floor(math.log10(abs(x)))
        if 1e-4 <= abs(x) < 1e9:
            # log10 may round across a power of ten at the range's ends: either reading
            assert "e" not in text or not -4 <= magnitude < 9
        elif not -4 <= magnitude < 9:
            assert "e" in text
        if "e" not in text:
            # within half a unit of the last digit printed ...
            assert abs(back - x) <= 0.5 * 10.0 ** -_decimals(text) * (1 + 1e-9)
            if not trim:  # ... and at least `digits` of them (the integer part whole)
                assert len(text.lstrip("-").replace(".", "").lstrip("0")) >= digits
        else:
            assert abs(back - x) <= 0.5 * 10.0 ** (magnitude - digits + 1) * (1 + 1e-9)
        if trim:
            mantissa = text.split("e")[0]
            assert not ("." in mantissa and mantissa.endswith(("0", ".")))
            assert back == float(significant(x, digits))  # the same number, shorter


def test_significant_words_for_what_is_not_finite() -> None:
    assert significant(math.inf) == "inf" and significant(-math.inf) == "-inf"
    assert significant(math.nan) == "nan"
    assert significant(None, infinite="infinite") == "infinite"
    assert significant(math.inf, infinite="-") == "-"
    with pytest.raises(TypeError, match="infinite"):
        significant(None)
    assert significant(-0.0) == "-0" and significant(-0.0, trim=True) == "0"


@given(_finite, st.integers(1, 12))
def test_number_has_the_digits_asked_for(x: float, digits: int) -> None:
    text = number(x, digits)
    back = float(text)
    if x == 0:
        assert back == 0
        return
    magnitude = math.floor(math.log10(abs(x)))
    assert abs(back - x) <= 0.5 * 10.0 ** (magnitude - digits + 1) * (1 + 1e-9)
    significant_digits = text.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    assert len(significant_digits) <= digits


def test_number_of_no_value() -> None:
    assert number(None) == "-" and number(None, infinite="inf") == "inf"


SEGMENT = {"segment": 3, "lambda": 0.125, "name": "pocket.ngc:12", "orientation": "end"}
BOX = {"box": 2, "point": [0.1, -0.25, 1]}


@pytest.mark.parametrize(
    ("record", "style", "words"),
    [
        (SEGMENT, "table", "segment 3 (pocket.ngc:12), lambda 0.125, at its end orientation"),
        ({"segment": 1, "lambda": 0.0}, "table", "segment 1, lambda 0"),
        (BOX, "table", "box 2 at (0.1, -0.25, 1)"),
        ({"legs": [1, 2]}, "table", "legs [1, 2]"),
        (None, "table", ""),
        ({}, "words", ""),
        (SEGMENT, "words", "pocket.ngc:12 (segment 3), 12 % along"),
        ({"segment": 1, "lambda": 0.0}, "words", "segment 1, at its start"),
        ({"segment": 1, "lambda": 1.0, "name": ""}, "words", "segment 1, at its end"),
        (BOX, "words", "box 2 at (0.1, -0.25, 1)"),
        (SEGMENT, "compact", "segment 3 lambda 0.125"),
        (BOX, "compact", "box 2 point (0.1 -0.25 1)"),
    ],
)
def test_pose_styles(record: dict[str, object] | None, style: str, words: str) -> None:
    assert pose(record, style=style) == words


def test_pose_numbers_are_the_callers() -> None:
    assert pose({"segment": 1, "lambda": 1 / 3}) == "segment 1, lambda 0.3333"
    six = pose({"segment": 1, "lambda": 1 / 3}, lambda v: number(v, 6))
    assert six == "segment 1, lambda 0.333333"
    with pytest.raises(ValueError, match="table, words, compact"):
        pose(BOX, style="prose")


@given(
    st.integers(1, 10**6),
    st.floats(0, 1),
    st.lists(st.floats(-1e6, 1e6, allow_subnormal=False), min_size=3, max_size=3),
)
def test_nodes_csv_pose_cells_are_the_compact_pose(k: int, t: float, point: list[float]) -> None:
    """``nodes.csv``'s pose cells (``choose``'s ``pose_text``): the compact style, the
    numbers written ``:.6g`` as the contract's example cells are."""
    from gough_design.choose import pose_text

    x, y, z = point
    assert pose_text({"segment": k, "lambda": t}) == f"segment {k} lambda {t:.6g}"
    cell = pose_text({"box": k, "point": point})
    assert cell == f"box {k} point ({x:.6g} {y:.6g} {z:.6g})"
