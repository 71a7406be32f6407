"""The legend of the 3D view: the links by colour and each arrow layer's scale, as page text.

It sits in the bottom-left corner of the part of the view that the control panel leaves free
(above the bottom sheet on a phone), in a band that the camera's framing keeps clear of the arm
(``legend_band``, subtracted by ``app.scene.free_view``). It is text of the page, not a 3D
label: viser draws each glyph of a 3D label as an instance in every frame (about 25 µs a frame
with software rendering, ``bench/bench_latency.py --frames``), and the legend's lines were more
than half of the scene's glyphs. As page text it is drawn only when it changes, a screen reader
reads it, and it is sharp at any resolution.

How it reaches the page: the tab's hidden panel element (``gui.add_html``) holds the lines,
escaped, each with its colours, and an ``<img onerror>`` (viser's HTML runs no ``<script>``)
that copies them, as text, into one fixed ``<div id="rpr-legend">`` of the page. viser renders
the element again on every new content, so each change runs the copy once.

Examples
--------
>>> from app.drawing import Scales
>>> lines = legend_lines(Scales(force=50.0, moment=10.0, velocity=2.0, acceleration=5.0),
...                      {"show_forces": True, "show_moments": False,
...                       "show_velocities": False, "show_accelerations": False,
...                       "show_grid": False},
...                      ("blue", "orange", "green"))
>>> [text for text, _ in lines]
['links: 1 blue, 2 orange, 3 green', 'forces f (red): 1 m of arrow = 50 N']
>>> 'rpr-legend' in legend_html(lines, presentation=False)
True
"""

from __future__ import annotations

import html
import json
from collections.abc import Mapping, Sequence
from typing import Any

from app.style import ARM_LINK_COLORS, GRID_CELL, VECTOR_COLORS, hex_color

__all__ = ["BOX", "LEGEND_ID", "LEGEND_PX", "PAD_X", "PRESENTATION_LEGEND_PX", "RADIUS",
           "legend_band", "legend_html", "legend_lines"]

LEGEND_ID = "rpr-legend"  # the page element's id
LEGEND_PX = 13.0  # its text [CSS px]
PHONE_LEGEND_PX = 12.0  # on a phone (the bottom-sheet layout), tighter
PRESENTATION_LEGEND_PX = 19.5  # in presentation mode (1.5 ×; no text under 18 px on a projector)
# (text [px], line height [× text], padding above and below [px], margin from the view's edge or
# the sheet's top [px]) without and with the bottom sheet
BOX = {False: (LEGEND_PX, 1.45, 6, 12), True: (PHONE_LEGEND_PX, 1.35, 4, 6)}
PAD_X, RADIUS = 9, 6  # the box's padding left and right, its corners' radius [px]
# One line of the legend: its text and the colours it names (a swatch each, before the text).
Line = tuple[str, tuple[tuple[int, int, int], ...]]
ROWS_KEPT = 3  # the framing keeps room for this many rows: the links, forces and moments of
# the default view (more rows grow upward into the view's bottom-left corner)


def legend_band(*, presentation: bool, sheet: bool = False) -> float:
    """Height of the band at the bottom of the free view that the legend takes [CSS px]
    (``sheet``: on a phone, above viser's bottom sheet)."""
    px, line, pad, margin = BOX[sheet]
    if presentation and not sheet:  # a phone is no projector: its legend stays as it is
        px = PRESENTATION_LEGEND_PX
    return ROWS_KEPT * px * line + 2 * pad + margin


def legend_lines(scales: Any, view: Mapping[str, Any], link_names: Sequence[str]) -> list[Line]:
    """The links named by colour (colour is never the only way to tell them apart), then the
    scale of every arrow layer shown (``scales``: an ``app.drawing.Scales``), then the graph
    paper's squares if it is shown."""
    links = ", ".join(f"{i + 1} {name}" for i, name in enumerate(link_names))
    lines: list[Line] = [(f"links: {links}", ARM_LINK_COLORS[:len(link_names)])]
    layers = (
        ("show_forces", "force", f"forces f (red): 1 m of arrow = {scales.force:g} N"),
        ("show_moments", "moment",
         f"moments τ (purple arcs): quarter turn = {scales.moment:g} N·m"),
        ("show_velocities", "velocity", f"COM velocity (cyan): 1 m = {scales.velocity:g} m/s"),
        ("show_accelerations", "acceleration",
         f"COM acceleration (pink): 1 m = {scales.acceleration:g} m/s²"),
    )
    lines += [(text, (VECTOR_COLORS[kind],)) for key, kind, text in layers if view[key]]
    if view["show_grid"]:
        lines.append((f"graph paper: {GRID_CELL * 100:g} cm squares", ()))
    return lines


# Installs ``window.__rprLegend`` once per page, then runs it for the element that holds it
# (``this``, the image): the next sibling's rows become the legend's rows, their text set as
# text and their colours checked to be "#rrggbb".
_PX, _LINE, _PAD, _MARGIN = BOX[False]
_SHEET_PX, _SHEET_LINE, _SHEET_PAD, _SHEET_MARGIN = BOX[True]
_CSS = (
    f"#{LEGEND_ID}{{position:fixed;left:{_MARGIN}px;bottom:{_MARGIN}px;z-index:5;"
    f"pointer-events:none;max-width:calc(100vw - 440px);padding:{_PAD}px {PAD_X}px;"
    f"border-radius:{RADIUS}px;background:var(--mantine-color-body,#fff);"
    "color:var(--mantine-color-text,#000);font-family:var(--mantine-font-family,sans-serif);"
    f"font-size:{_PX:g}px;line-height:{_LINE:g};box-shadow:0 1px 3px rgba(0,0,0,.25)}}"
    f"#{LEGEND_ID} .rpr-swatch{{display:inline-block;width:.8em;height:.8em;margin-right:.2em;"
    "border-radius:2px;vertical-align:-.08em}"
    f"#{LEGEND_ID} .rpr-swatch-last{{margin-right:.45em}}"
    f"#{LEGEND_ID}.rpr-presentation{{font-size:{PRESENTATION_LEGEND_PX:g}px;"
    "max-width:calc(100vw - 640px)}"
    f"@media (max-width:36em){{#{LEGEND_ID},#{LEGEND_ID}.rpr-presentation{{"
    f"left:{_SHEET_MARGIN}px;"
    f"bottom:calc(60vh + {_SHEET_MARGIN}px);max-width:calc(100vw - {2 * _SHEET_MARGIN}px);"
    f"font-size:{_SHEET_PX:g}px;line-height:{_SHEET_LINE:g};padding:{_SHEET_PAD}px 8px}}}}"
)
_JS = (
    "(function(img){var w=window;if(!w.__rprLegend){"
    "var st=document.createElement('style');"
    f"st.textContent={json.dumps(_CSS)};document.head.appendChild(st);"
    "w.__rprLegend=function(img){var src=img.nextElementSibling;if(!src){return;}"
    f"var o=document.getElementById('{LEGEND_ID}');"
    f"if(!o){{o=document.createElement('div');o.id='{LEGEND_ID}';o.setAttribute('role','note');"
    "o.setAttribute('aria-label','Legend of the 3D view');document.body.appendChild(o);}"
    "var rows=Array.prototype.map.call(src.children,function(r){"
    "var d=document.createElement('div'),cs=(r.getAttribute('data-colors')||'').split(' ')"
    ".filter(function(c){return /^#[0-9a-f]{6}$/.test(c);});"
    "cs.forEach(function(c,k){var s=document.createElement('span');"
    "s.className=k===cs.length-1?'rpr-swatch rpr-swatch-last':'rpr-swatch';"
    "s.setAttribute('aria-hidden','true');s.style.background=c;d.appendChild(s);});"
    "d.appendChild(document.createTextNode(r.textContent));return d;});"
    "o.replaceChildren.apply(o,rows);o.hidden=rows.length===0;"
    "o.classList.toggle('rpr-presentation',src.getAttribute('data-presentation')==='1');};}"
    "w.__rprLegend(img);})(this)"
)


def legend_html(lines: Sequence[Line], *, presentation: bool) -> str:
    """The hidden panel element's content that shows ``lines`` as the page's legend."""
    rows = "".join(
        f'<div data-colors="{" ".join(hex_color(c) for c in colors)}">{html.escape(text)}</div>'
        for text, colors in lines)
    return (f'<img alt="" src="data:," style="display:none" onerror="{html.escape(_JS)}">'
            f'<div style="display:none" data-presentation="{int(presentation)}">{rows}</div>')
