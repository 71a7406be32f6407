"""rpr_core.formulas: every seed equation is there, numbered as printed, and renders as MathML."""

from __future__ import annotations

import doctest
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from rpr_core import _generated, formulas

SEED_TEXT = Path(__file__).resolve().parents[1] / "docs" / "seed" / "problem-7.9-rpr.txt"
MATHML_NS = "{http://www.w3.org/1998/Math/MathML}"


def test_every_numbered_equation_has_exactly_one_key():
    numbers = [formulas.equation_number(k) for k in formulas.keys()]
    numbered = [n for n in numbers if n is not None]
    assert sorted(numbered) == list(range(1, 47))
    assert numbers.count(None) == 1  # a_c,2, printed between (27) and (28)
    assert formulas.equation_number("a_c2") is None


@pytest.mark.parametrize("key, number", [("J_w", 1), ("d11", 5), ("d33", 10), ("C11", 14),
                                         ("C33", 22), ("P", 23), ("g", 24), ("R", 26),
                                         ("f3x", 31), ("tau2z", 38), ("tau1y", 43), ("u3", 46)])
def test_numbers_follow_the_seed(key, number):
    assert formulas.equation_number(key) == number
    assert formulas.tag(key) == f"({number})"


def test_unnumbered_tag_is_empty():
    assert formulas.tag("a_c2") == ""


def test_keys_named_in_the_brief_exist():
    for key in ("d11", "d12", "d13", "d22", "d23", "d33", "C11", "C12", "C13", "C21", "C22",
                "C23", "C31", "C32", "C33", "P", "g", "euler_lagrange", "R", "a_c1", "a_c2",
                "a_c3", "f3x", "f3y", "tau3z", "f2x", "f2y", "tau2z", "f1x", "f1z", "tau1y",
                "u1", "u2", "u3", "J_w", "J_v", "D_def", "christoffel", "C_def"):
        assert key in formulas.keys()


@pytest.mark.parametrize("key", formulas.keys())
def test_mathml_parses_as_xml(key):
    root = ET.fromstring(formulas.mathml(key))
    assert root.tag == f"{MATHML_NS}math"
    assert root.get("display") == "block"
    assert len(list(root.iter())) > 3


@pytest.mark.parametrize("key", sorted(_generated.CHRISTOFFEL_MATHML))
def test_christoffel_mathml_parses_as_xml(key):
    root = ET.fromstring(_generated.CHRISTOFFEL_MATHML[key])
    assert root.tag == f"{MATHML_NS}math"
    assert _generated.CHRISTOFFEL_LATEX[key].startswith(f"c_{{{key[1:]}}} = ")


def test_unknown_key_is_a_value_error():
    for f in (formulas.latex, formulas.mathml, formulas.equation_number, formulas.tag):
        with pytest.raises(ValueError, match="unknown formula 'nope'"):
            f("nope")


def _normalise(tex: str) -> str:
    return re.sub(r"\s+|\{|\}", "", tex)


@pytest.mark.parametrize("key", ["d11", "d12", "d13", "d22", "d33", "C11", "C12", "C13", "C21",
                                 "C23", "C31", "C32", "P", "f3x", "f2x", "f2y", "f1x", "f1z",
                                 "u3"])
def test_latex_is_the_seed_text(key):
    """The display LaTeX is the seed's own (up to spaces and braces), equation by equation."""
    text = _normalise(SEED_TEXT.read_text().replace("l_{c_3}", "l_{c3}"))  # an OCR variant
    assert _normalise(formulas.latex(key)) in text


def test_doctests():
    result = doctest.testmod(formulas)
    assert result.attempted > 0 and result.failed == 0
