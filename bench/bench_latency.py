"""Slider-to-screen latency in headless Chromium (one run; prints the ratio to a reference).

One key press (ArrowRight) on a slider, timed until the page shows the new number:

* the lab: the q1 slider of the State panel → the g2 entry of g(q) (∝ sin q1, so it changes
  at every step) in the Euler-Lagrange panel (the whole chain: session update thread, every
  panel, the 3D arm, MathML in the browser);
* a bare viser app in the same browser, same viewport: one slider, one markdown showing its
  value and one box that moves with it.

Presses alternate between the two pages (both open the whole time, each in its own Chromium
process so that neither waits on the other's WebGL); medians are compared. Goal: ratio <= 1.2.

The lab stops arrow keys on a focused slider from also orbiting viser's camera (``app.theme``);
a bare viser app does not, so each of its presses also moves its camera. ``--bare-key-guard``
gives the bare app the same guard, for a like-for-like comparison of the rest.

Run: ``python3 bench/bench_latency.py [presses] [--bare-key-guard]`` (from the repository root).
Needs Playwright and /usr/bin/chromium.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT: Any = {"width": 1200, "height": 820}
GOAL = 1.2

def bare_server(key_guard: bool = False) -> Any:
    """The reference app; ``key_guard`` adds the lab's arrow-key guard (``app.theme.KEY_GUARD``)
    so that its slider's key presses, like the lab's, no longer also orbit viser's camera."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    server.gui.configure_theme(control_width="large", show_share_button=False)

    @server.on_client_connect
    def _(client: Any) -> None:
        slider = client.gui.add_slider("value x", min=-3.0, max=3.0, step=0.01,
                                       initial_value=0.0)
        md = client.gui.add_markdown("x = 0.000")
        box = client.scene.add_box("/box", color=(31, 119, 180), dimensions=(0.2, 0.2, 0.2))
        if key_guard:
            from app.theme import KEY_GUARD

            client.gui.add_html(KEY_GUARD)

        @slider.on_update
        def _(_: Any) -> None:
            md.content = f"x = {slider.value:.3f}"
            box.position = (float(slider.value), 0.0, 0.0)

    return server


def thumb(page: Any, label: str) -> Any:
    import re

    loc = page.locator("label").filter(has_text=re.compile(rf"^\s*{re.escape(label)}\s*$"))
    loc.first.wait_for(state="attached", timeout=60_000)
    uid = loc.first.get_attribute("for")
    return page.locator(f'[id="{uid}"] [role="slider"]').first


# The element that shows the number: a CSS selector, or for the bare app the markdown paragraph
# whose text starts with "x = ".
_FIND = """(sel) => sel.startsWith('xpath:')
  ? document.evaluate(sel.slice(6), document, null, XPathResult.FIRST_ORDERED_NODE_TYPE,
                      null).singleNodeValue
  : document.querySelector(sel)"""


def one_press(page: Any, th: Any, sel: str) -> float:
    """Milliseconds from the key press to the new text on screen."""
    old = page.evaluate(f"(sel) => ({_FIND})(sel).textContent.trim()", sel)
    th.focus()
    t0 = time.perf_counter()
    th.press("ArrowRight")
    page.wait_for_function(
        f"([sel, old]) => {{ const el = ({_FIND})(sel);"
        " return el && el.textContent.trim() !== old; }",
        arg=[sel, old], polling="raf", timeout=60_000)
    return (time.perf_counter() - t0) * 1e3


def main(presses: int = 15, key_guard: bool = False) -> None:
    from playwright.sync_api import sync_playwright

    from app.server import LabServer, ServerConfig

    lab = LabServer(ServerConfig(port=0)).start()
    bare = bare_server(key_guard)
    try:
        with sync_playwright() as pw:
            ctxs = [pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(prefix="bench-latency-"), executable_path=CHROMIUM,
                headless=True, args=ARGS, viewport=VIEWPORT) for _ in range(2)]
            lab_page, bare_page = ctxs[0].new_page(), ctxs[1].new_page()
            lab_page.goto(f"{lab.url}?fixedDpr=0.5")
            bare_page.goto(f"http://127.0.0.1:{bare.get_port()}/?fixedDpr=0.5")
            lab_sel = '[data-k="g2"]'
            bare_sel = "xpath://p[starts-with(normalize-space(.), 'x = ')]"
            lab_page.locator(lab_sel).first.wait_for(state="attached", timeout=60_000)
            bare_page.get_by_text("x = 0.000").first.wait_for(state="attached", timeout=60_000)
            lab_th, bare_th = thumb(lab_page, "q₁ [rad]"), thumb(bare_page, "value x")
            for p in (lab_page, bare_page):  # let start-up work finish
                p.wait_for_timeout(3000)
            for _ in range(2):  # warm-up presses, not counted
                one_press(lab_page, lab_th, lab_sel)
                one_press(bare_page, bare_th, bare_sel)
            lab_ms, bare_ms = [], []
            for _ in range(presses):
                lab_ms.append(one_press(lab_page, lab_th, lab_sel))
                lab_page.wait_for_timeout(150)
                bare_ms.append(one_press(bare_page, bare_th, bare_sel))
                bare_page.wait_for_timeout(150)
            for c in ctxs:
                c.close()
    finally:
        lab.stop()
        bare.stop()
    lab_med, bare_med = statistics.median(lab_ms), statistics.median(bare_ms)
    ratio = lab_med / bare_med
    print(f"slider key press → new number on screen, median of {presses} alternating presses"
          f" (bare app {'with' if key_guard else 'without'} the lab's arrow-key guard)")
    print(f"  rpr-lab (q1 → g2):           {lab_med:7.1f} ms   "
          f"(min {min(lab_ms):.0f}, max {max(lab_ms):.0f})")
    print(f"  bare viser (slider → text):  {bare_med:7.1f} ms   "
          f"(min {min(bare_ms):.0f}, max {max(bare_ms):.0f})")
    print(f"  ratio lab / bare: {ratio:.2f}  "
          f"(goal <= {GOAL}: {'met' if ratio <= GOAL else 'NOT met'})")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--bare-key-guard"]
    main(int(args[0]) if args else 15, key_guard="--bare-key-guard" in sys.argv[1:])
