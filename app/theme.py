"""Light and dark themes with strong contrast, and the presentation mode (larger everything).

viser's theme covers the widgets; the panels' own HTML (matrices, tables) is styled by one
``<style>`` element per tab, added through ``gui.add_html`` (innerHTML: styles apply, scripts
would not run). Presentation mode scales the root font size, which Mantine's rem units follow.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

from app.style import LINK_COLORS, VECTOR_COLORS, hex_color

if TYPE_CHECKING:
    from app.session import Session

__all__ = ["BRAND", "KEY_GUARD", "css", "apply"]

BRAND = (31, 119, 180)

_PALETTE = {
    "light": {"fg": "#111111", "muted": "#5c5c5c", "changed": "#fff1a8", "changed_fg": "#000000",
              "rule": "#d0d0d0", "ok": "#1b7f2a", "bad": "#b3261e", "panel": "#f4f6f8"},
    "dark": {"fg": "#f2f2f2", "muted": "#a8a8a8", "changed": "#6b5a00", "changed_fg": "#ffffff",
             "rule": "#4a4a4a", "ok": "#6fdc7f", "bad": "#ff8a80", "panel": "#25262b"},
}


# Arrow keys on a focused slider thumb move the slider, but they also reach viser's keyboard camera
# controls (a listener on ``document`` that skips only form inputs, and the thumb is a <div>).
# A listener on <body>, which runs after React's (on #root) and before the document's, stops
# those key presses there. An <img onerror> handler installs it once per page (add_html content
# runs inline handlers, not <script>).
_GUARD_JS = (
    "(function(){if(window.__rprKeyGuard){return;}window.__rprKeyGuard=1;"
    "document.body.addEventListener('keydown',function(e){var t=e.target;"
    "if(t&&t.getAttribute&&t.getAttribute('role')==='slider'&&/^(Arrow|Page|Home|End)/"
    ".test(e.key)){e.stopPropagation();}});})()"
)
KEY_GUARD = f'<img alt="" src="data:," style="display:none" onerror="{html.escape(_GUARD_JS)}">'


def css(theme: str, presentation: bool) -> str:
    """The tab's stylesheet for the panels' HTML."""
    p = _PALETTE[theme]
    links = "".join(
        f".rpr-l{i + 1}{{color:{hex_color(c) if theme == 'light' else _lighter(c)};"
        f"font-weight:600}}"
        for i, c in enumerate(LINK_COLORS))
    vectors = "".join(f".rpr-v-{k}{{color:{hex_color(c)};font-weight:600}}"
                      for k, c in VECTOR_COLORS.items())
    root = ":root{font-size:125%}" if presentation else ""
    return f"""<style>
{root}
.rpr{{color:{p['fg']};font-size:0.92rem;line-height:1.35}}
.rpr math{{font-size:1.05em}}
.rpr .num{{font-variant-numeric:tabular-nums;white-space:nowrap}}
.rpr .muted, .rpr .const{{color:{p['muted']}}}
.rpr .changed{{background:{p['changed']};color:{p['changed_fg']};border-radius:3px}}
.rpr .ok{{color:{p['ok']};font-weight:600}}
.rpr .bad{{color:{p['bad']};font-weight:600}}
.rpr .msg{{color:{p['bad']};font-weight:600;margin:.2em 0}}
.rpr .note{{color:{p['muted']};font-size:.85em}}
.rpr table{{border-collapse:collapse;width:100%}}
.rpr td, .rpr th{{padding:.12em .35em;text-align:right;border-bottom:1px solid {p['rule']}}}
.rpr th{{font-weight:600;text-align:left}}
.rpr td.l{{text-align:left}}
.rpr .entry{{border-bottom:1px solid {p['rule']};padding:.25em 0}}
.rpr .val{{font-variant-numeric:tabular-nums;white-space:nowrap;font-weight:600}}
.rpr .tag{{color:{p['muted']};float:right}}
.rpr .box{{background:{p['panel']};border-radius:4px;padding:.3em .4em;margin:.2em 0}}
{links}{vectors}
</style>"""


def _lighter(rgb: tuple[int, int, int]) -> str:
    """A lighter shade of a link colour for text on a dark background."""
    return hex_color(tuple(int(c + (255 - c) * 0.35) for c in rgb))  # type: ignore[arg-type]


def apply(session: Session, view: dict[str, Any]) -> None:
    """Configure viser's theme and the panels' stylesheet for ``view`` (theme, presentation)."""
    theme = view.get("theme", "light")
    presentation = bool(view.get("presentation", False))
    gui = session.client.gui
    gui.configure_theme(control_width="large", show_share_button=False,
                        dark_mode=theme == "dark", brand_color=BRAND, show_logo=False)
    content = css(theme, presentation)
    handle = getattr(session, "_style_handle", None)
    if handle is None:
        session._style_handle = gui.add_html(content, order=-1e9)  # type: ignore[attr-defined]
        session._key_guard = gui.add_html(KEY_GUARD, order=-1e9)  # type: ignore[attr-defined]
    elif handle.content != content:
        handle.content = content
    if session.scene is not None:
        session.scene.set_theme(theme, presentation)
