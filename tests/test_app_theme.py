"""app/theme.py: contrast of every text colour, the math font, the accessibility page script."""

from __future__ import annotations

import html
import re

import pytest

from app.style import ASSET_FILES, LINK_COLORS, MATH_FONT_URL, VECTOR_COLORS, hex_color
from app.theme import (
    _BACKGROUND,
    _PALETTE,
    A11Y_SCRIPT,
    KEY_GUARD,
    contrast,
    css,
    readable,
)

THEMES = ("light", "dark")


@pytest.mark.parametrize(("fg", "bg", "ratio"), [
    ("#000000", "#ffffff", 21.0),  # WCAG's extremes
    ("#ffffff", "#ffffff", 1.0),
    ("#767676", "#ffffff", 4.54),  # the lightest grey that passes on white, a known value
    ("#868e96", "#ffffff", 3.32),  # viser's dimmed label colour, as axe-core reported it
])
def test_contrast_known_values(fg, bg, ratio):
    assert contrast(fg, bg) == pytest.approx(ratio, abs=0.01)
    assert contrast(bg, fg) == pytest.approx(ratio, abs=0.01)


@pytest.mark.parametrize("theme", THEMES)
def test_every_text_colour_of_the_stylesheet_reaches_4_5(theme):
    """Every colour the stylesheet gives text, against the page and the boxes it sits on."""
    sheet = css(theme, False)
    p = _PALETTE[theme]
    backs = (_BACKGROUND[theme], p["panel"])
    colours = set(re.findall(r"\.rpr-[lv][-\w]*\{color:(#[0-9a-f]{6})", sheet))
    assert len(colours) >= len(LINK_COLORS) + len(VECTOR_COLORS) - 1
    colours |= {p[k] for k in ("fg", "muted", "ok", "bad")}
    for c in colours:
        for bg in backs:
            assert contrast(c, bg) >= 4.5, (theme, c, bg)
    assert contrast(p["changed_fg"], p["changed"]) >= 4.5


@pytest.mark.parametrize("rgb", [*LINK_COLORS, *VECTOR_COLORS.values()])
def test_readable_keeps_a_passing_colour_and_only_darkens_or_lightens(rgb):
    for theme in THEMES:
        backs = (_BACKGROUND[theme], _PALETTE[theme]["panel"])
        out = readable(rgb, backs)
        assert all(contrast(out, bg) >= 4.5 for bg in backs)
        if all(contrast(hex_color(rgb), bg) >= 4.6 for bg in backs):
            assert out == hex_color(rgb)
        r, g, b = (int(out[i:i + 2], 16) for i in (1, 3, 5))
        lighter = theme == "dark"
        for new, old in zip((r, g, b), rgb, strict=True):
            assert (new >= old) if lighter else (new <= old)


def test_math_font_is_in_the_package_and_used_for_all_mathml():
    path = ASSET_FILES["/" + MATH_FONT_URL]
    assert path.is_file() and path.read_bytes()[:4] == b"OTTO"
    assert (path.parent / "GUST-FONT-LICENSE.txt").is_file()
    assert not MATH_FONT_URL.startswith("/")  # relative: works behind a path prefix
    for theme in THEMES:
        for presentation in (False, True):
            sheet = css(theme, presentation)
            assert f'url("{MATH_FONT_URL}")' in sheet
            assert re.search(r'(^|\})math\{font-family:"RPR Latin Modern Math"', sheet, re.M)


def test_page_scripts_are_inline_handlers_with_escaped_javascript():
    for snippet in (KEY_GUARD, A11Y_SCRIPT):
        m = re.fullmatch(r'<img alt="" src="data:," style="display:none" onerror="([^"]*)">',
                         snippet)
        assert m, snippet[:80]
        js = html.unescape(m.group(1))
        assert js.count("(") == js.count(")") and js.count("{") == js.count("}")
    js = html.unescape(A11Y_SCRIPT)
    for what in ("aria-labelledby", "aria-expanded", "role','region", "aria-live",
                 "MutationObserver"):
        assert what in js
    assert "data-rpr-scroll" in html.unescape(KEY_GUARD)  # arrow keys scroll, not orbit
