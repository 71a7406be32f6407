"""Light and dark themes with strong contrast, and the presentation mode (larger everything).

viser's theme covers the widgets; the panels' own HTML (matrices, tables) is styled by one
``<style>`` element per tab, added through ``gui.add_html`` (innerHTML: styles apply, scripts
would not run). Presentation mode scales the root font size, which Mantine's rem units follow.

All MathML is set in Latin Modern Math (``app/assets``, GUST Font License), which the lab's own
HTTP server serves at ``MATH_FONT_URL`` (``app.viser_compat.start_viser``): with a font that has
no OpenType MATH table, a matrix's bracket stays one text line tall.

WCAG 2.1 AA from the app's side (``A11Y_SCRIPT``, a page script like ``KEY_GUARD``): every slider
thumb and input is named by its viser label, icon buttons and folder headers get names and keyboard
access, scrollable equations become keyboard-reachable regions; the palette and viser's dimmed
label colour reach 4.5:1 contrast.
"""

from __future__ import annotations

import html
from typing import Any

import viser

from app.scene import PANEL_WIDTH, PRESENTATION_PANEL_WIDTH
from app.style import LINK_COLORS, MATH_FONT_URL, VECTOR_COLORS, hex_color

__all__ = ["A11Y_SCRIPT", "BRAND", "KEY_GUARD", "TabTheme",
           "contrast", "css", "readable"]

BRAND = (31, 119, 180)

MATH_FONT_FACE = (
    '@font-face{font-family:"RPR Latin Modern Math";'
    f'src:url("{MATH_FONT_URL}") format("opentype");font-display:block}}'
    'math{font-family:"RPR Latin Modern Math","Latin Modern Math",math}'
)

# The page's background behind the panels (viser's Mantine theme), for contrast.
_BACKGROUND = {"light": "#ffffff", "dark": "#242424"}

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
    "if(t&&t.getAttribute&&(t.getAttribute('role')==='slider'||t.hasAttribute('data-rpr-scroll'))"
    "&&/^(Arrow|Page|Home|End)/"
    ".test(e.key)){e.stopPropagation();}});})()"
)
KEY_GUARD = f'<img alt="" src="data:," style="display:none" onerror="{html.escape(_GUARD_JS)}">'

# viser's notice of software WebGL (``#webgl-software-rendering``, shown until closed) on a small
# view, a phone in portrait or landscape: one line (``DEVICE_CSS``) that closes itself after
# NOTICE_SECONDS, as it lies over the top of the arm's view. Elsewhere it stays as viser shows it.
NOTICE_SECONDS = 10
SMALL_VIEW = "(max-width:36em),(max-height:36em)"
_NOTICE_JS = (
    "(function(){if(window.__rprNotice){return;}window.__rprNotice=1;"
    "var o=new MutationObserver(brief);"
    "function brief(){var n=document.getElementById('webgl-software-rendering');if(!n){return;}"
    f"o.disconnect();if(!window.matchMedia('{SMALL_VIEW}').matches){{return;}}"
    "setTimeout(function(){var b=n.isConnected&&"
    "n.querySelector('.mantine-Notification-closeButton');if(b){b.click();}},"
    f"{NOTICE_SECONDS * 1000});}}"
    "o.observe(document.body,{childList:true,subtree:true});brief();"
    "setTimeout(function(){o.disconnect();},60000);})()"  # viser shows it at start-up or never
)
BRIEF_NOTICE = (f'<img alt="" src="data:," style="display:none" '
                f'onerror="{html.escape(_NOTICE_JS)}">')

# WCAG 2.1 AA fixes that viser's components need from the page (viser 1.1.1 renders them):
# - a slider thumb ([role=slider]) and the inputs of number, text and vector fields carry no
#   name: viser's <label for=UUID> points at the slider's root or at nothing. Each gets
#   aria-labelledby its row's label (each of a vector's three inputs, the first included, which
#   the label names as if it were the whole vector: aria-label "label, entry i of 3");
# - icon-only buttons (a toast's close button, viser's panel buttons) get a name from their icon;
# - folder headers are clickable <div>s: they become buttons (tabindex, role, aria-expanded,
#   Enter and Space), so the keyboard reaches every folder's controls in panel order;
# - an app equation box that scrolls sideways becomes a focusable, named region (and stops being
#   one when it fits again), so the keyboard can scroll it;
# - the arm's description (.rpr-describe) is announced from a container that React keeps, not
#   from the element that each update replaces; the 3D view's canvas is an image "The arm in
#   3D" described by it.
# A MutationObserver applies them to what viser adds later; a scan runs at most every 150 ms.
_A11Y_JS = (
    "(function(){if(window.__rprA11y){return;}window.__rprA11y=1;var seq=0,timer=0,all=1;"
    "var liveId='',pend=[],HEAD='.mantine-Paper-root[style*=\"cursor: pointer\"]';"
    "function idOf(e){if(!e.id){e.id='rpr-a11y-'+(++seq);}return e.id;}"
    "function txt(e){return (e.textContent||'').replace(/\\s+/g,' ').trim();}"
    "function named(e){if((e.getAttribute('aria-label')||'').trim()||"
    "e.getAttribute('aria-labelledby')||(e.getAttribute('title')||'').trim()){return true;}"
    "if(e.id&&document.querySelector('label[for=\"'+CSS.escape(e.id)+'\"]')){return true;}"
    "return !!e.closest('label');}"
    "function rowOf(e){for(var a=e.parentElement,k=0;a&&k<9;a=a.parentElement,k++){"
    "var ls=a.getElementsByTagName('label');if(ls.length===1){return a;}"
    "if(ls.length>1){return null;}}return null;}"
    "function nameControl(e){var row=rowOf(e);"
    "if(row&&e.tagName==='INPUT'&&!e.getAttribute('aria-label')){"
    "var ins=Array.prototype.filter.call(row.querySelectorAll('input'),"
    "function(i){return i.type!=='hidden';});if(ins.length>1){"
    "e.setAttribute('aria-label',txt(row.getElementsByTagName('label')[0])+', entry '+"
    "(ins.indexOf(e)+1)+' of '+ins.length);return;}}"
    "if(named(e)){return;}var l=null,r=e.closest('.mantine-Slider-root');"
    "if(r&&r.id){l=document.querySelector('label[for=\"'+CSS.escape(r.id)+'\"]');}"
    "if(!l&&row){l=row.getElementsByTagName('label')[0];}"
    "if(l){e.setAttribute('aria-labelledby',idOf(l));}}"
    "var ICON={'x':'Close','chevron-down':'Expand','chevron-up':'Collapse',"
    "'adjustments':'Settings','adjustments-horizontal':'Settings',"
    "'chevron-left':'Collapse the panel','chevron-right':'Expand the panel'};"
    "function nameButton(b){if(named(b)||txt(b)){return;}"
    "if(/CloseButton/.test(b.className)){b.setAttribute('aria-label','Close');return;}"
    "var s=b.querySelector('svg[class*=\"tabler-icon-\"]');if(!s){return;}"
    "var m=/tabler-icon-([a-z0-9-]+)/.exec(s.getAttribute('class')||'');if(!m){return;}"
    "b.setAttribute('aria-label',ICON[m[1]]||m[1].replace(/-/g,' '));}"
    "function folder(h){var body=h.nextElementSibling;if(!body||!body.hasAttribute('aria-hidden'))"
    "{return;}if(!h.hasAttribute('data-rpr-folder')){h.setAttribute('data-rpr-folder','1');"
    "h.setAttribute('role','button');h.tabIndex=0;h.setAttribute('aria-controls',idOf(body));"
    "h.addEventListener('keydown',function(ev){if(ev.key==='Enter'||ev.key===' '){"
    "ev.preventDefault();h.click();}});}"
    "h.setAttribute('aria-expanded',body.getAttribute('aria-hidden')==='true'?'false':'true');}"
    "function region(d){var cs=getComputedStyle(d),sx=/(auto|scroll)/.test(cs.overflowX)&&"
    "d.scrollWidth>d.clientWidth,sy=/(auto|scroll)/.test(cs.overflowY)&&"
    "d.scrollHeight>d.clientHeight;if(sx||sy){if(!d.hasAttribute('data-rpr-scroll')){"
    "d.setAttribute('data-rpr-scroll','1');d.tabIndex=0;d.setAttribute('role','region');"
    "var lab=d.getAttribute('data-label')||'equation';"
    "d.setAttribute('aria-label',lab+', scrolls sideways');}}"
    "else if(d.hasAttribute('data-rpr-scroll')){d.removeAttribute('data-rpr-scroll');"
    "d.removeAttribute('tabindex');d.removeAttribute('role');d.removeAttribute('aria-label');}}"
    "function live(e){var p=e.parentElement;if(p&&p.getAttribute('aria-live')!=='polite'){"
    "p.setAttribute('aria-live','polite');p.setAttribute('aria-atomic','true');}"
    "e.removeAttribute('aria-live');if(p){liveId=idOf(p);each(document.body,'canvas',view);}}"
    "function view(c){if(!liveId||!(c.width||c.height)||c.closest('.uplot,.js-plotly-plot,.rpr')||"
    "c.getAttribute('aria-describedby')===liveId){return;}c.setAttribute('role','img');"
    "c.setAttribute('aria-label','The arm in 3D');c.setAttribute('aria-describedby',liveId);}"
    "function each(root,sel,fn){if(root.matches&&root.matches(sel)){fn(root);}"
    "Array.prototype.forEach.call(root.querySelectorAll(sel),fn);}"
    "function scan(root){"
    "each(root,'[role=slider],input:not([type=hidden]),textarea',nameControl);"
    "each(root,'button,[role=button]',nameButton);"
    "each(root,HEAD,folder);"
    "each(root,'.rpr [style*=\"overflow\"]',region);each(root,'.rpr-describe',live);"
    "each(root,'canvas',view);}"
    "function run(){timer=0;var roots=all?[document.body]:pend;all=0;pend=[];"
    "roots.forEach(function(r){if(r.isConnected){scan(r);}});}"
    "function later(r){if(r){if(pend.indexOf(r)<0){pend.push(r);}}else{all=1;}"
    "if(!timer){timer=setTimeout(run,150);}}"
    "new MutationObserver(function(ms){ms.forEach(function(m){"
    "if(m.type==='attributes'){var h=m.target.previousElementSibling;if(h&&h.matches(HEAD))"
    "{folder(h);}"
    "later(m.target);setTimeout(function(){later(m.target);},400);}"
    "else{m.addedNodes.forEach(function(n){if(n.nodeType===1){later(n);}"
    "else if(n.parentElement){later(n.parentElement);}});}});})"
    ".observe(document.body,{childList:true,subtree:true,attributes:true,"
    "attributeFilter:['aria-hidden']});"
    "window.addEventListener('resize',function(){later(null);});"
    "if(document.fonts){document.fonts.addEventListener('loadingdone',function(){later(null);});}"
    "later(null);})()"
)
A11Y_SCRIPT = f'<img alt="" src="data:," style="display:none" onerror="{html.escape(_A11Y_JS)}">'


# Phones, tablets and projectors, against viser 1.1.1's layout (see app.scene's
# ``free_view``, which frames the camera for it; tests/browser/test_devices.py checks both):
# - on a narrow screen (``max-width: 36em``) viser's control panel is a bottom sheet 20 em wide
#   at the right; it spans the whole width instead, so the view above it is free and the panel's
#   equations get the width of the phone;
# - on a small view (a phone, portrait or landscape) viser's notice of software WebGL is its
#   title line and close button only, not a box over the arm, and it closes itself
#   (``BRIEF_NOTICE``); its message is still there for a screen reader (visually hidden);
# - with a finger (``pointer: coarse``) a slider's thumb is a 24 px target (WCAG 2.5.8);
# - presentation mode: the root font size, which Mantine's rem units and the panels' HTML
#   follow, is 1.5 × (a slider's marks, 0.6 rem in viser, get 0.75 rem: 18 px), and the panel
#   is 1.5 × as wide (``app.scene.PRESENTATION_PANEL_WIDTH``).
_SHEET = '.mantine-Paper-root[style*="position: fixed"][style*="width: 20em"]'
DEVICE_CSS = (
    f"@media (max-width:36em){{{_SHEET},{_SHEET} [style*=\"width: 20em\"]"
    "{width:100% !important;max-width:100vw}}"
    f"@media {SMALL_VIEW}{{#webgl-software-rendering "
    ".mantine-Notification-description{position:absolute;width:1px;height:1px;margin:-1px;"
    "overflow:hidden;clip:rect(0,0,0,0);white-space:nowrap}}"
    "@media (pointer:coarse){.mantine-Slider-thumb{width:24px !important;"
    "height:24px !important}}"
)
PRESENTATION_CSS = (":root{font-size:150%}"
                    ".mantine-Slider-markLabel{font-size:0.75rem !important}")  # viser: 0.6rem


def device_css(presentation: bool) -> str:
    """The rules for phones, tablets and (``presentation``) projectors."""
    return DEVICE_CSS + (PRESENTATION_CSS if presentation else "")


def css(theme: str, presentation: bool) -> str:
    """The tab's stylesheet for the panels' HTML."""
    p = _PALETTE[theme]
    backs = (_BACKGROUND[theme], p["panel"])
    focus = readable(BRAND, backs, ratio=3.0)  # a visible focus ring (WCAG 2.4.7, 1.4.11)
    links = "".join(
        f".rpr-l{i + 1}{{color:{readable(c, backs)} !important;font-weight:600}}"
        for i, c in enumerate(LINK_COLORS))
    vectors = "".join(f".rpr-v-{k}{{color:{readable(c, backs)};font-weight:600}}"
                      for k, c in VECTOR_COLORS.items())
    root = device_css(presentation)
    return f"""<style>
{root}
{MATH_FONT_FACE}
{_viser_contrast(theme)}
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
[data-rpr-folder]:focus-visible,[data-rpr-scroll]:focus-visible{{outline:2px solid {focus};
outline-offset:2px}}
.rpr-sr-only{{position:absolute;width:1px;height:1px;margin:-1px;padding:0;overflow:hidden;
clip:rect(0,0,0,0);white-space:nowrap;border:0}}
{links}{vectors}
</style>"""


def _luminance(color: str) -> float:
    """Relative luminance of ``"#rrggbb"`` (WCAG 2.1)."""
    def channel(v: int) -> float:
        c = v / 255
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (int(color[i:i + 2], 16) for i in (1, 3, 5))
    return 0.2126 * channel(r) + 0.7152 * channel(g) + 0.0722 * channel(b)


def contrast(fg: str, bg: str) -> float:
    """WCAG contrast ratio of two ``"#rrggbb"`` colours, 1 to 21.

    >>> round(contrast("#868e96", "#ffffff"), 2)
    3.32
    """
    a, b = sorted((_luminance(fg), _luminance(bg)), reverse=True)
    return (a + 0.05) / (b + 0.05)


def readable(rgb: tuple[int, int, int], backgrounds: tuple[str, ...],
             ratio: float = 4.6) -> str:
    """The shade of ``rgb`` nearest to it (mixed toward black on light backgrounds, toward
    white on dark ones) that reaches ``ratio`` against every background: text in a link's or a
    vector's colour stays that colour and readable (WCAG 1.4.3 asks 4.5:1).

    >>> readable((230, 126, 34), ("#ffffff",))  # link 2's orange on white
    '#af601a'
    """
    dark_bg = _luminance(backgrounds[0]) < 0.18
    target = 255 if dark_bg else 0
    for step in range(101):
        t = step / 100
        color = hex_color(tuple(round(c + (target - c) * t) for c in rgb))  # type: ignore[arg-type]
        if all(contrast(color, bg) >= ratio for bg in backgrounds):
            return color
    return "#ffffff" if dark_bg else "#000000"


def _viser_contrast(theme: str) -> str:
    """viser's own colours reach 4.5:1: Mantine's dimmed text (the GUI labels, #868e96 on white
    is 3.3:1), placeholders and the filled buttons."""
    if theme == "light":
        # Filled buttons: white on the brand's shade 6 (#3598dc) is 3.1:1, on BRAND 4.8:1; the
        # outline and light buttons (a button group's Play, Pause, ...) and links write shade 6
        # on white: BRAND, and shade 9 on the light variant's tinted background (6.1:1).
        return (f":root{{--mantine-color-custom-filled:{hex_color(BRAND)} !important;"
                "--mantine-color-custom-filled-hover:#196091 !important;"
                f"--mantine-color-custom-outline:{hex_color(BRAND)} !important;"
                "--mantine-color-custom-light-color:#196091 !important;"
                f"--mantine-color-anchor:{hex_color(BRAND)} !important}}"
                ":root{--mantine-color-dimmed:#5c5f66;--mantine-color-placeholder:#5c5f66}"
                "label,.mantine-InputWrapper-label{color:#3d3f44}")
    return (":root{--mantine-color-dimmed:#b5b7bd;--mantine-color-placeholder:#b5b7bd}"
            "label,.mantine-InputWrapper-label{color:#c9cbd0}")


class TabTheme:
    """One tab's theme: viser's, and the panels' stylesheet (one ``<style>`` element, added once
    with the page scripts ``KEY_GUARD``, ``A11Y_SCRIPT`` and ``BRIEF_NOTICE``)."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self._gui = gui
        self._presentation = False  # the panel width last set
        self._style: viser.GuiHtmlHandle | None = None
        self._key_guard: viser.GuiHtmlHandle | None = None

    def apply(self, view: dict[str, Any]) -> None:
        """Configure viser's theme and the panels' stylesheet for ``view`` (theme,
        presentation)."""
        theme = view.get("theme", "light")
        presentation = bool(view.get("presentation", False))
        gui = self._gui
        gui.configure_theme(control_width="large", show_share_button=False,
                            dark_mode=theme == "dark", brand_color=BRAND, show_logo=False)
        if presentation != self._presentation:
            # Only on a change: a width command overrides the student's own resizing of the panel.
            gui.main_panel.set_width(PRESENTATION_PANEL_WIDTH if presentation else PANEL_WIDTH)
            self._presentation = presentation
        content = css(theme, presentation)
        if self._style is None:
            self._style = gui.add_html(content, order=-1e9)
            self._key_guard = gui.add_html(KEY_GUARD + A11Y_SCRIPT + BRIEF_NOTICE, order=-1e9)
        elif self._style.content != content:
            self._style.content = content
