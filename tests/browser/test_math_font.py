"""The math looks the same on every machine: the lab serves its own math font.

Chromium here takes its fonts from a fontconfig whose only directory holds the Liberation text
fonts: no OpenType MATH table and no bracket pieces, like a student's machine without a math
font. D(q)'s bracket must still be as tall as the matrix, because the app serves Latin Modern
Math (app/assets) from its own HTTP server and sets every ``<math>`` in it. The same page with
the font's request refused shows the bracket one text line tall: the test can tell.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from app.style import ASSET_FILES, MATH_FONT_URL

pytestmark = pytest.mark.browser

TEXT_FONTS = Path("/usr/share/fonts/truetype/liberation")
# D(q)'s bracket against its table: the fence <mo> beside the <mtable> holding d11.
RATIO_JS = """() => {
  const cell = document.querySelector('mtd[data-k="d11"]');
  if (!cell) { return null; }
  const table = cell.closest('mtable');
  const fence = table.previousElementSibling;
  const t = table.getBoundingClientRect().height, f = fence.getBoundingClientRect().height;
  return t > 0 ? f / t : null;
}"""


@pytest.fixture(scope="module")
def no_math_fonts() -> Any:
    """A fonts.conf whose only <dir> holds plain text fonts (Liberation)."""
    if not any(TEXT_FONTS.glob("Liberation*.ttf")):
        pytest.skip(f"no Liberation fonts in {TEXT_FONTS} (apt-get install fonts-liberation)")
    d = Path(tempfile.mkdtemp(prefix="rpr-lab-fonts-"))
    conf = d / "fonts.conf"
    conf.write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE fontconfig SYSTEM "fonts.dtd">\n<fontconfig>\n'
        f"  <dir>{TEXT_FONTS}</dir>\n  <cachedir>{d / 'cache'}</cachedir>\n</fontconfig>\n",
        encoding="utf-8")
    yield conf
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="module")
def plain_chromium(browser_pool: Any, no_math_fonts: Path, chromium: Any) -> Any:
    profile = tempfile.mkdtemp(prefix="rpr-lab-chromium-")
    ctx = browser_pool.playwright.chromium.launch_persistent_context(
        profile, executable_path=chromium.executable, headless=True, args=list(chromium.args),
        viewport=chromium.viewport, env={**os.environ, "FONTCONFIG_FILE": str(no_math_fonts)})
    yield ctx
    ctx.close()
    shutil.rmtree(profile, ignore_errors=True)


def _bracket_ratio(ctx: Any, lab_server: Any, *, block_font: bool) -> tuple[float, list[str]]:
    page = ctx.new_page()
    page.set_default_timeout(90_000)
    fonts: list[str] = []
    page.on("request", lambda r: fonts.append(r.url) if "rpr-assets" in r.url else None)
    if block_font:
        page.route("**/rpr-assets/**", lambda route: route.abort())
    try:
        page.goto(f"{lab_server.url}?fixedDpr=0.5")
        page.locator('mtd[data-k="d11"]').first.wait_for(state="attached", timeout=90_000)
        page.evaluate("() => document.fonts.ready")
        # The font arrives after the first layout: wait for the bracket to be re-laid out.
        deadline = time.monotonic() + 30
        ratio = page.evaluate(RATIO_JS)
        while time.monotonic() < deadline and not block_font and (ratio or 0) < 0.95:
            page.wait_for_timeout(200)
            ratio = page.evaluate(RATIO_JS)
        if block_font:
            page.wait_for_timeout(1500)
            ratio = page.evaluate(RATIO_JS)
        family = page.evaluate("() => getComputedStyle(document.querySelector('math')).fontFamily")
        assert "Latin Modern Math" in family, family
        assert ratio is not None, "D(q) is not on the page"
        return float(ratio), fonts
    finally:
        page.close()


def test_the_font_is_served_from_the_app_with_its_licence_beside_it(lab_server: Any) -> None:
    path = ASSET_FILES["/" + MATH_FONT_URL]
    assert (path.parent / "GUST-FONT-LICENSE.txt").is_file()
    with urllib.request.urlopen(lab_server.url + MATH_FONT_URL, timeout=10) as r:
        body = r.read()
        assert r.headers["Content-Type"] == "font/otf"
    assert body == path.read_bytes()
    assert body[:4] == b"OTTO"  # OpenType with CFF outlines
    # The font has an OpenType MATH table (what makes brackets stretch).
    import struct

    n = struct.unpack(">H", body[4:6])[0]
    tags = {body[12 + 16 * i: 16 + 16 * i] for i in range(n)}
    assert b"MATH" in tags
    with urllib.request.urlopen(lab_server.url, timeout=10) as r:  # viser's page, as before
        assert b"<html" in r.read(2000).lower()


def test_bracket_is_as_tall_as_the_matrix_without_a_system_math_font(
        plain_chromium: Any, lab_server: Any, artifacts_dir: Path) -> None:
    without, _ = _bracket_ratio(plain_chromium, lab_server, block_font=True)
    with_font, requested = _bracket_ratio(plain_chromium, lab_server, block_font=False)
    (artifacts_dir / "math-font-ratio.txt").write_text(
        f"bracket / matrix height, no system math font: without the shipped font {without:.3f}, "
        f"with it {with_font:.3f}\n", encoding="utf-8")
    print(f"bracket/matrix: {without:.3f} without the shipped font, {with_font:.3f} with it")
    assert any(MATH_FONT_URL in u for u in requested), requested
    # Without the font the bracket stays about one text line tall: this fontconfig really has
    # no math font, so the second measurement shows the shipped one at work.
    assert without < 0.7, f"a system math font was found (ratio {without:.3f})"
    assert with_font >= 0.95, f"the bracket is {with_font:.3f} of the matrix's height"
