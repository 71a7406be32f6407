"""Lesson text to HTML: a small Markdown subset with LaTeX math turned into MathML.

viser's markdown shows no LaTeX, so the app shows lesson text as HTML (``gui.add_html``) in which
every ``$...$`` (inline) and ``$$...$$`` (display) is MathML from ``latex2mathml``; browsers render
MathML natively, with no script and no network. The Markdown subset: paragraphs, ``###`` headings,
``-`` and ``1.`` lists, ``**bold**``, ``*italic*``, ```` `code` ````, and ``\\$`` for a dollar sign.

Examples
--------
>>> html = to_html("Eq. (8): $d_{22} = m_2 + m_3$ is **constant**.")
>>> "<math" in html and "<strong>constant</strong>" in html
True
>>> math_fragments("a $x$ and $$y^2$$")
[('x', False), ('y^2', True)]
"""

from __future__ import annotations

import html
import re
import xml.etree.ElementTree as ET

from latex2mathml.converter import convert

__all__ = ["MathError", "math_fragments", "to_html", "to_mathml"]

_MATH = re.compile(r"(?<!\\)\$\$(.+?)(?<!\\)\$\$|(?<!\\)\$(.+?)(?<!\\)\$", re.S)
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_ITALIC = re.compile(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])")
_CODE = re.compile(r"`([^`]+)`")


class MathError(ValueError):
    """A LaTeX fragment that latex2mathml cannot convert (or that converts to unsafe markup)."""


_MATHML_NS = "{http://www.w3.org/1998/Math/MathML}"
# The app puts this HTML into the page with innerHTML: only MathML elements may come out of a
# formula, and no attribute that loads or runs anything (\text{<img onerror=...>}, \href{...}).
_MATHML_TAGS = frozenset(
    "math mrow mi mn mo ms mtext mspace msub msup msubsup munder mover munderover mfrac msqrt "
    "mroot mtable mtr mtd mlabeledtr mstyle merror mpadded mphantom menclose mfenced "
    "mmultiscripts mprescripts none semantics".split())


def _check_safe(mathml: str, latex: str) -> None:
    try:
        root = ET.fromstring(mathml)
    except ET.ParseError:
        raise MathError(f"LaTeX {latex!r} gives malformed MathML") from None
    for el in root.iter():
        tag = el.tag.removeprefix(_MATHML_NS)
        if tag not in _MATHML_TAGS:
            raise MathError(f"LaTeX {latex!r} gives a <{tag}> element, which is not MathML")
        for attr in el.attrib:
            name = attr.rsplit("}", 1)[-1].lower()
            if name.startswith("on") or name in ("href", "src", "style"):
                raise MathError(f"LaTeX {latex!r} gives a {name}= attribute, not allowed")


def to_mathml(latex: str, *, display: bool) -> str:
    """One LaTeX fragment as a ``<math>`` element; ``MathError`` if it does not convert."""
    try:
        out = convert(latex, display="block" if display else "inline")
    except Exception as e:  # latex2mathml raises assorted exception types
        raise MathError(f"LaTeX {latex!r} does not convert to MathML: {e}") from None
    _check_safe(out, latex)
    if display:
        # a block-level span, so that display math may sit inside a paragraph
        return f'<span style="display:block;overflow-x:auto">{out}</span>'
    return out


def math_fragments(text: str) -> list[tuple[str, bool]]:
    """The LaTeX fragments of ``text`` as ``(latex, display)`` pairs, in order."""
    out = []
    for m in _MATH.finditer(text):
        if m.group(1) is not None:
            out.append((m.group(1).strip(), True))
        else:
            out.append((m.group(2).strip(), False))
    return out


def _inline(text: str, maths: list[str]) -> str:
    """Escape and format one run of text; math was replaced by placeholders before."""
    codes: list[str] = []

    def keep_code(m: re.Match[str]) -> str:
        codes.append(f"<code>{html.escape(m.group(1))}</code>")
        return f"\x00C{len(codes) - 1}\x00"

    text = _CODE.sub(keep_code, text)
    text = html.escape(text, quote=False).replace("\\$", "$")
    text = _BOLD.sub(r"<strong>\1</strong>", text)
    text = _ITALIC.sub(r"<em>\1</em>", text)
    text = re.sub(r"\x00C(\d+)\x00", lambda m: codes[int(m.group(1))], text)
    return re.sub(r"\x00M(\d+)\x00", lambda m: maths[int(m.group(1))], text)


def _math_to_placeholders(text: str, maths: list[str]) -> str:
    """``text`` with each math fragment converted into ``maths`` and replaced by a
    placeholder (so that Markdown formatting never reaches inside a formula)."""
    def keep_math(m: re.Match[str]) -> str:
        if m.group(1) is not None:
            maths.append(to_mathml(m.group(1).strip(), display=True))
        else:
            maths.append(to_mathml(m.group(2).strip(), display=False))
        return f"\x00M{len(maths) - 1}\x00"

    return _MATH.sub(keep_math, text)


class _Blocks:
    """The HTML blocks of a text: paragraphs, headings and lists, built line by line."""

    def __init__(self, maths: list[str]) -> None:
        self.maths = maths
        self.blocks: list[str] = []
        self.para: list[str] = []
        self.items: list[str] = []
        self.list_tag = ""

    def flush(self) -> None:
        """End the paragraph or list being collected."""
        if self.para:
            self.blocks.append(f"<p>{_inline(' '.join(self.para), self.maths)}</p>")
            self.para.clear()
        if self.items:
            lis = "".join(f"<li>{_inline(i, self.maths)}</li>" for i in self.items)
            self.blocks.append(f"<{self.list_tag}>{lis}</{self.list_tag}>")
            self.items.clear()
            self.list_tag = ""

    def heading(self, hashes: str, text: str) -> None:
        self.flush()
        level = min(6, len(hashes) + 2)  # the step title is the page's heading
        self.blocks.append(f"<h{level}>{_inline(text, self.maths)}</h{level}>")

    def item(self, tag: str, text: str) -> None:
        if self.para or (self.items and self.list_tag != tag):
            self.flush()
        self.list_tag = tag
        self.items.append(text)

    def line(self, raw: str) -> None:
        line = raw.strip()
        bullet = re.match(r"^[-*]\s+(.*)$", line)
        numbered = re.match(r"^\d+[.)]\s+(.*)$", line)
        heading = re.match(r"^(#{1,6})\s+(.*)$", line)
        if not line:
            self.flush()
        elif heading:
            self.heading(heading.group(1), heading.group(2))
        elif bullet:
            self.item("ul", bullet.group(1))
        elif numbered:
            self.item("ol", numbered.group(1))
        elif self.items and raw[:1] in (" ", "\t"):
            self.items[-1] += " " + line  # continuation of a list item
        else:
            if self.items:
                self.flush()
            self.para.append(line)


def to_html(text: str) -> str:
    """Render lesson Markdown with LaTeX math to an HTML fragment (MathML inside).

    Raises
    ------
    MathError
        If a math fragment does not convert.
    """
    maths: list[str] = []
    blocks = _Blocks(maths)
    for raw in _math_to_placeholders(text, maths).splitlines():
        blocks.line(raw)
    blocks.flush()
    return "\n".join(blocks.blocks)
