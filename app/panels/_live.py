"""Small helpers shared by the panels: live HTML blocks, live number cells and page scripts.

Every live number carries ``data-k`` (its name, e.g. ``d11``) and ``data-v`` (the full-precision
value), so tests and lessons can find it; the text is the formatted value.
"""

from __future__ import annotations

import html
from typing import Any

import numpy as np

from app.format import fmt, math_el, mathml_matrix

__all__ = ["Changes", "Live", "check_labels", "fill_input_js", "matrix_html", "num",
           "page_script_html", "wrap"]


class Live:
    """An ``add_html`` handle that is sent only when its content changes."""

    def __init__(self, gui: Any, content: str = "", **kw: Any) -> None:
        self.handle = gui.add_html(content, **kw)
        self._content = content

    def set(self, content: str) -> None:
        if content != self._content:
            self._content = content
            self.handle.content = content

    @property
    def content(self) -> str:
        return self._content


class Changes:
    """Which values changed since the previous display update (to highlight them)."""

    def __init__(self) -> None:
        self._prev: dict[str, float] = {}

    def changed(self, key: str, value: float) -> bool:
        old = self._prev.get(key)
        self._prev[key] = value
        if old is None:
            return False
        return abs(value - old) > 1e-12 * (1.0 + abs(old))


def wrap(inner: str) -> str:
    return f'<div class="rpr">{inner}</div>'


def num(key: str, value: float, *, unit: str = "", cls: str = "",
        structural_zero: bool = False) -> str:
    """A live number as an HTML span: ``<span data-k=.. data-v=..>+1.234</span>``."""
    text = fmt(value, structural_zero=structural_zero)
    u = f"\u2009{html.escape(unit)}" if unit else ""
    c = f"val {cls}".strip()
    return (f'<span class="{c}" data-k="{key}" data-v="{float(value)!r}">{text}</span>'
            f'<span class="muted">{u}</span>')


def matrix_html(name_html: str, keys: list[list[str]], values: np.ndarray,
                changes: Changes, *, const: set[str] = frozenset(),  # type: ignore[assignment]
                zero: set[str] = frozenset(), tag: str = "") -> str:  # type: ignore[assignment]
    """``name = [matrix]`` as MathML, entries highlighted when changed, constants dimmed."""
    rows, styles, attrs = [], [], []
    for i, row in enumerate(keys):
        r, s, a = [], [], []
        for j, key in enumerate(row):
            v = float(values[i][j])
            is_zero = key in zero
            r.append(fmt(v, structural_zero=is_zero))
            cls = ("const" if (key in const or is_zero) else
                   "changed" if changes.changed(key, v) else "")
            s.append("")
            a.append(f' class="{cls}" data-k="{key}" data-v="{v!r}"')
        rows.append(r)
        styles.append(s)
        attrs.append(a)
    inner = f"<mrow>{name_html}<mo>=</mo>{mathml_matrix(rows, attrs=attrs)}</mrow>"
    t = f'<span class="tag">{html.escape(tag)}</span>' if tag else ""
    return f'{t}<div style="overflow-x:auto">{math_el(inner, display=True)}</div>'


def check_labels(*labels: str) -> None:
    """GUI labels a page script looks for go into its JavaScript: letters, digits, spaces only."""
    for text in labels:
        if not all(ch.isalnum() or ch == " " for ch in text):
            raise ValueError(f"labels must be letters, digits and spaces (got {text!r})")


def fill_input_js(label: str, value: str, then: str = "") -> str:
    """JavaScript that waits (up to 15 s) for the text input labelled ``label``, puts the value
    of the JS expression ``value`` in it so that React notices (the native setter plus an
    ``input`` event), then runs the statements ``then``."""
    return (
        "var n=0;(function t(){"
        "var l=Array.prototype.find.call(document.getElementsByTagName('label'),"
        f"function(e){{return e.textContent.trim()==='{label}';}});"
        "var b=l;while(b&&!b.querySelector('input')){b=b.parentElement;}"
        "var i=b?b.querySelector('input'):null;"
        "if(!i){if(n++<150){setTimeout(t,100);}return;}"
        "var s=Object.getOwnPropertyDescriptor(HTMLInputElement.prototype,'value').set;"
        f"s.call(i,{value});i.dispatchEvent(new Event('input',{{bubbles:true}}));{then}}})();"
    )


def page_script_html(js: str, marker: str) -> str:
    """HTML that runs ``js`` when the page shows it (viser's HTML runs no ``<script>``: an image
    that fails to load runs its ``onerror``), with a hidden ``marker`` text."""
    return (f'<img alt="" src="data:," style="display:none" onerror="{html.escape(js)}">'
            f'<span style="display:none">{html.escape(marker)}</span>')
