"""app/format.py: fixed significant digits, signs, structural zeros, MathML wrappers."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest
from hostile_text import LONG
from hypothesis import given, settings
from hypothesis import strategies as st

from app.format import (
    MINUS,
    fmt,
    fmt_unit,
    math_el,
    mathml_block,
    mathml_matrix,
    mi,
    pad,
    parse_number,
)


@pytest.mark.parametrize(("x", "text"), [
    (1.0, "+1.000"),
    (-1.0, MINUS + "1.000"),
    (0.0, "+0.000"),
    (-0.0, "+0.000"),  # no "negative zero" on screen
    (12.3456, "+12.35"),
    (1234.56, "+1235"),
    (9999.6, "+1.000e+04"),  # rounds up out of fixed range
    (9.9996, "+10.00"),  # rounding changes the exponent
    (0.0123456, "+0.01235"),
    (0.00099996, "+0.001000"),
    (0.000123456, "+1.235e-04"),
    (1.5e-17, "+1.500e-17"),  # round-off stays visible unless the zero is structural
    (float("nan"), "nan"),
])
def test_fmt_table(x, text):
    assert fmt(x) == text


def test_structural_zero_is_exact():
    assert fmt(3.2e-17, structural_zero=True) == "0"
    assert fmt(-1e-300, structural_zero=True) == "0"


def test_unsigned_and_units():
    assert fmt(2.5, signed=False) == "2.500"
    assert fmt(-2.5, signed=False) == MINUS + "2.500"
    assert fmt_unit(1.25, "N·m") == "+1.250\u2009N·m"


def _parse(text: str) -> float:
    return float(text.replace(MINUS, "-"))


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=-1e12, max_value=1e12, allow_nan=False, allow_infinity=False))
def test_fmt_keeps_four_significant_digits(x):
    text = fmt(x)
    assert text[0] in "+" + MINUS
    y = _parse(text)
    # Four significant digits: relative error at most half a unit in the 4th digit.
    assert math.isclose(y, x, rel_tol=5.001e-4, abs_tol=1e-300)
    digits = text.lstrip("+" + MINUS).split("e")[0].replace(".", "").lstrip("0")
    if x != 0:
        assert len(digits) == 4, text


def test_signs_align_in_columns():
    col = [fmt(v) for v in (1.5, -2.25, 3.125)]
    assert {len(c) for c in col} == {6}  # same width: sign column + 4 digits + point


def test_mathml_pieces_are_well_formed():
    m = math_el(mathml_matrix([["1", "2"], ["3", "4"]]), display=True)
    root = ET.fromstring(m)
    assert root.tag.endswith("math")
    assert len(root.findall(".//{*}mtd")) == 4 or len(root.findall(".//mtd")) == 4
    ET.fromstring(math_el(mi("q", "1", accent="˙")))
    block = mathml_block("d22")
    assert "(8)" in block and "overflow-x:auto" in block
    assert 'data-label="equation (8)"' in block  # the region's name when it scrolls


def test_pad_uses_figure_spaces():
    assert pad("1.0", 5) == "\u2007\u20071.0"


# --- typed numbers (the Lessons panel's answers, the State panel's triples) ---------------
@pytest.mark.parametrize(("text", "value"), [("2.5", 2.5), (" −1,25 ", -1.25), ("1e-3", 1e-3),
                                             ("-0", 0.0)])
def test_parse_number(text: str, value: float) -> None:
    assert parse_number(text) == value


@pytest.mark.parametrize("text", ["two", "", "nan", "inf", "1.2.3"])
def test_parse_number_rejects(text: str) -> None:
    with pytest.raises(ValueError):
        parse_number(text)


def test_parse_number_quotes_an_excerpt() -> None:
    with pytest.raises(ValueError, match="is not a finite number") as info:
        parse_number("1" + "0" * 400)  # a float too large: the same error as "inf"
    assert len(str(info.value)) < 100
    with pytest.raises(ValueError, match="is not a number") as info:
        parse_number(LONG)
    assert len(str(info.value)) < 100
