"""Numbers and math as the panels show them (docs/design.md, "Numbers people can read").

Every number is shown with ``SIG_DIGITS`` significant digits in SI units, with a sign column so
that columns of values line up; a value that is zero by the arm's structure is shown as an exact
``0``. Math comes from ``rpr_core.formulas`` as MathML (viser's markdown renders no LaTeX).

Examples
--------
>>> fmt(1234.5678)
'+1235'
>>> fmt(-0.000123456)
'−1.235e-04'
>>> fmt(0.0)
'+0.000'
>>> fmt(3e-17, structural_zero=True)
'0'
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Sequence

from app.style import SIG_DIGITS
from rpr_core import formulas
from rpr_core._excerpt import excerpt

__all__ = [
    "MINUS",
    "fmt",
    "fmt_unit",
    "math_el",
    "mathml",
    "mathml_block",
    "mathml_matrix",
    "mathml_vector",
    "mi",
    "pad",
    "parse_number",
    "scroll",
]

MINUS = "\u2212"  # a real minus sign: as wide as the plus sign, unlike the hyphen
_FIGURE_SPACE = "\u2007"


def fmt(x: float, *, digits: int = SIG_DIGITS, structural_zero: bool = False,
        signed: bool = True) -> str:
    """Format ``x`` with ``digits`` significant digits.

    Parameters
    ----------
    x : float
        The value.
    digits : int
        Significant digits (>= 1).
    structural_zero : bool
        The value is zero by the arm's structure (C22, C33, ...): show ``"0"`` whatever round-off
        says.
    signed : bool
        Prefix a ``+`` (or a real minus ``−``) so that signs line up in columns.

    Returns
    -------
    str
        Fixed notation for 1e-3 <= |x| < 10**digits, scientific notation otherwise; ``"nan"`` /
        ``"∞"`` for non-finite values.
    """
    if structural_zero:
        return "0"
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return ("+" if signed else "") + "∞" if x > 0 else MINUS + "∞"
    sign = MINUS if x < 0 or (x == 0 and math.copysign(1.0, x) < 0) else ("+" if signed else "")
    a = abs(x)
    if a == 0.0:
        body = f"{0:.{digits - 1}f}"
        sign = "+" if signed else ""
    else:
        # Round first to `digits` significant digits, then choose the notation and the decimals
        # from the rounded value (9.9996 rounds to 10.00, not "10.000").
        rounded = float(f"{a:.{digits - 1}e}")
        if 1e-3 <= rounded < 10 ** digits:
            decimals = max(digits - 1 - math.floor(math.log10(rounded)), 0)
            body = f"{a:.{decimals}f}"
        else:
            body = f"{a:.{digits - 1}e}"
    return sign + body


def fmt_unit(x: float, unit: str, **kw: object) -> str:
    """``fmt(x)`` followed by a thin space and the unit, e.g. ``"+1.250 N·m"``."""
    return f"{fmt(x, **kw)}\u2009{unit}" if unit else fmt(x, **kw)  # type: ignore[arg-type]


def parse_number(text: str) -> float:
    """A number a student typed: ``"2.5"``, ``"−1.25"`` (a real minus), ``"1,38"`` (a decimal
    comma), ``"1e-3"``; ``ValueError`` quoting an excerpt of it otherwise.

    >>> parse_number(" −1,5 ")
    -1.5
    >>> parse_number("1" + "0" * 400)
    Traceback (most recent call last):
    ...
    ValueError: '10000000000000000000000000000000000000… (403 characters) is not a finite number
    """
    t = text.strip().replace(MINUS, "-").replace(",", ".").replace(" ", "")
    try:
        v = float(t)
    except ValueError:
        raise ValueError(f"{excerpt(text.strip())} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{excerpt(text.strip())} is not a finite number")
    return v


def scroll(inner: str) -> str:
    """Wrap wide content so it scrolls sideways instead of overflowing the panel."""
    return f'<div style="overflow-x:auto;overflow-y:hidden;max-width:100%">{inner}</div>'


def mathml(key: str) -> str:
    """The seed's equation ``key`` as MathML (``rpr_core.formulas``)."""
    return formulas.mathml(key)


def mathml_block(key: str, *, with_tag: bool = True) -> str:
    """The seed's equation with its number, "(5)", right-aligned, in a sideways-scrolling box."""
    tag = formulas.tag(key) if with_tag else ""
    tag_html = (f'<span style="flex:none;opacity:.7;padding-left:.6em">{html.escape(tag)}</span>'
                if tag else "")
    # data-label names the box when it scrolls: the page script (app.theme A11Y_SCRIPT) makes
    # it a focusable region "equation (8), scrolls sideways" then.
    label = html.escape(f"equation {tag}" if tag else "equation", quote=True)
    return ('<div style="display:flex;align-items:center;gap:.2em">'
            f'<div style="flex:1;min-width:0;overflow-x:auto;overflow-y:hidden" '
            f'data-label="{label}">{formulas.mathml(key)}</div>{tag_html}</div>')


def mi(name: str, sub: str = "", *, accent: str = "") -> str:
    """A MathML identifier with optional subscript and accent (``"˙"`` / ``"¨"``).

    >>> mi("q", "1", accent="˙")
    '<msub><mover><mi>q</mi><mo>˙</mo></mover><mn>1</mn></msub>'
    """
    base = f"<mi>{html.escape(name)}</mi>"
    if accent:
        base = f"<mover>{base}<mo>{accent}</mo></mover>"
    if sub:
        tag = "mn" if sub.isdigit() else "mi"
        return f"<msub>{base}<{tag}>{html.escape(sub)}</{tag}></msub>"
    return base


def _cell(text: str, style: str = "", attrs: str = "") -> str:
    st = f' style="{style}"' if style else ""
    return f"<mtd{st}{attrs}><mn>{html.escape(text)}</mn></mtd>"


def mathml_matrix(rows: Sequence[Sequence[str]], *, styles: Sequence[Sequence[str]] | None = None,
                  attrs: Sequence[Sequence[str]] | None = None) -> str:
    """A bracketed MathML matrix of already formatted entries (inner MathML, no ``<math>``)."""
    out = ['<mrow><mo>[</mo><mtable columnalign="right">']
    for i, row in enumerate(rows):
        out.append("<mtr>")
        for j, text in enumerate(row):
            out.append(_cell(text, styles[i][j] if styles else "", attrs[i][j] if attrs else ""))
        out.append("</mtr>")
    out.append("</mtable><mo>]</mo></mrow>")
    return "".join(out)


def mathml_vector(values: Iterable[str], *, styles: Sequence[str] | None = None,
                  attrs: Sequence[str] | None = None) -> str:
    """A bracketed MathML column vector of already formatted entries."""
    vals = list(values)
    return mathml_matrix([[v] for v in vals],
                         styles=[[s] for s in styles] if styles else None,
                         attrs=[[a] for a in attrs] if attrs else None)


def math_el(inner: str, *, display: bool = False) -> str:
    """Wrap inner MathML in a ``<math>`` element."""
    d = ' display="block"' if display else ""
    return f'<math xmlns="http://www.w3.org/1998/Math/MathML"{d}>{inner}</math>'


def pad(text: str, width: int) -> str:
    """Left-pad with figure spaces (digit-wide) so that numbers right-align in plain text."""
    return _FIGURE_SPACE * max(0, width - len(text)) + text
