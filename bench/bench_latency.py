"""Slider-to-screen latency in headless Chromium (one run; prints the ratio to a reference).

One key press (ArrowRight) on a slider, timed (on the page's clock) until the page shows the new
number, and until the 3D view has been redrawn with the moved arm (or box):

* the lab: the q1 slider of the State panel → the g2 entry of g(q) (∝ sin q1, so it changes
  at every step) in the Euler-Lagrange panel (the whole chain: session update thread, every
  panel, the 3D arm, MathML in the browser);
* a bare viser app in the same browser, same viewport: one slider, one markdown showing its
  value and one box that moves with it.

Presses alternate between the two pages (both open the whole time, each in its own Chromium
process so that neither waits on the other's WebGL); medians are compared. Goal: ratio <= 1.2
for the numbers. The lab sends its numbers one display frame before its scene
(``app.render_loop.SCENE_LAG``), so the second figure, the arm, is printed too.

The lab stops arrow keys on a focused slider from also orbiting viser's camera (``app.theme``);
a bare viser app does not, so each of its presses also moves its camera. ``--bare-key-guard``
gives the bare app the same guard, for a like-for-like comparison of the rest.

Frame probe (``--frames``): the WebGL frame time of the lab's 3D view against the bare app's,
same browser, same viewport, a fixed resolution (``?fixedDpr=0.5`` as above, or ``--dpr X``; no
adaptive resolution). The higher the resolution, the more the full-view background that both
draw weighs, and the smaller the ratio. One frame is timed from
three.js's ``scene.onBeforeRender`` to ``scene.onAfterRender`` followed by a one-pixel
``readPixels``, which waits until the GPU process (SwiftShader here: software rendering, the
stand-in for a weak GPU) has drawn everything; frames are requested one at a time
(``requestRender``), in short rounds alternating between the two pages (30 rounds of 4
frames each); medians are compared, and so is each round's own ratio (the median of those).
Each page is timed once the other's frames have stopped (``SETTLE_S``). Goal: ratio <= 1.5.
``--frames --parts`` also prints what each layer of the lab's scene costs: frames timed in pairs,
with the layer and without it (``_PAIRED``), the median difference. The lab is timed as a fresh
tab shows it; ``--grid`` opens it with its graph paper on (a "Show in 3D" option, off by
default), which ``--parts`` then prices too.

Run: ``python3 bench/bench_latency.py [presses] [--bare-key-guard]`` or
``python3 bench/bench_latency.py --frames [frames per round] [--dpr X] [--parts] [--grid]``
(from the repository root). Needs Playwright and /usr/bin/chromium.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT: Any = {"width": 1200, "height": 820}
GOAL = 1.2
FRAME_GOAL = 1.5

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


# Where the scene's meshes are: changes when the arm (or the bare app's box) moves. Three.js
# updates world matrices inside ``render()``, so a changed signature means the frame showing the
# new pose has been drawn. The lab's links are instances of viser's batched meshes (one
# InstancedMesh2 each, whose own matrix does not move): their instance matrices live in the
# mesh's ``matricesTexture``, which viser fills when the new pose arrives and draws on the next
# frame.
_SIGNATURE = """() => { let s = 0; window.__viserMutable.scene.traverse((o) => {
  if (o.isMesh) { const e = o.matrixWorld.elements; s += e[12] * 1.3 + e[13] * 1.7 + e[14] + e[0]; }
  const d = o.matricesTexture && o.matricesTexture._data;
  if (d) { for (let i = 0; i < d.length; i += 16) s += d[i + 12] * 1.1 + d[i + 13] * 0.9 + d[i]; }
}); return s; }"""


def one_press(page: Any, th: Any, sel: str, *, key: str = "ArrowRight",
              attr: str | None = None) -> tuple[float, float]:
    """Milliseconds from the key press to (the new number on screen, the 3D view redrawn).

    The number is the text of ``sel``, or its attribute ``attr`` if given."""
    read = (f"(el) => el.getAttribute({attr!r})" if attr else "(el) => el.textContent.trim()")
    page.evaluate(f"""(sel) => {{ window.__read = {read};
        window.__p = {{ old: window.__read(({_FIND})(sel)), sig: ({_SIGNATURE})(),
                        text: null, scene: null }}; }}""", sel)
    th.focus()
    page.evaluate("() => { window.__p.t0 = performance.now(); }")
    th.press(key)
    page.wait_for_function(
        f"""(sel) => {{ const p = window.__p, now = performance.now(), el = ({_FIND})(sel);
        if (p.text === null && el && window.__read(el) !== p.old) p.text = now - p.t0;
        if (p.scene === null && ({_SIGNATURE})() !== p.sig) p.scene = now - p.t0;
        return p.text !== null && p.scene !== null; }}""",
        arg=sel, polling="raf", timeout=120_000)
    text, scene = page.evaluate("() => [window.__p.text, window.__p.scene]")
    return float(text), float(scene)


# Times ``n`` frames of a page's 3D view [ms] (see the module docstring).
_FRAMES = """async (n) => {
  const m = window.__viserMutable, scene = m.scene;
  const gl = m.canvas.getContext('webgl2') || m.canvas.getContext('webgl');
  const px = new Uint8Array(4), out = [];
  let t0 = null;
  const before = scene.onBeforeRender, after = scene.onAfterRender;
  scene.onBeforeRender = function () { t0 = performance.now(); };
  scene.onAfterRender = function () {
    if (t0 === null) return;
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    out.push(performance.now() - t0); t0 = null; };
  const frame = () => new Promise((r) => requestAnimationFrame(() => r()));
  for (let i = 0; i < 3; i++) await frame();  // let any settle window close
  while (out.length < n) {
    const k = out.length;
    m.requestRender();
    for (let j = 0; j < 30 && out.length === k; j++) await frame();
    if (out.length === k) break;  // no frame drawn: give up rather than hang
  }
  scene.onBeforeRender = before; scene.onAfterRender = after;
  return out;
}"""

# What one layer of the scene costs: frames drawn in pairs, one with the layer and one without,
# ``k`` pairs; the median of the differences [ms] (pairs of consecutive frames: the slow drifts
# of a shared machine cancel). A layer is the scene nodes whose names start with one of
# ``prefixes``, taken out of the scene and put back (viser sets every node's ``visible`` from
# its scene tree again, so hiding a node that way would not last to the timed frame), or with
# no prefixes viser's label meshes (every 3D label is drawn by two of them).
_PAIRED = """async ([prefixes, k]) => {
  const m = window.__viserMutable, scene = m.scene;
  const gl = m.canvas.getContext('webgl2') || m.canvas.getContext('webgl');
  const px = new Uint8Array(4), objs = [];
  if (prefixes.length) {
    for (const [name, o] of Object.entries(m.nodeRefFromName))
      if (o && o.parent && prefixes.some((p) => name === p || name.startsWith(p + '/')))
        objs.push(o);
  } else {
    scene.traverse((o) => { if (o.isMesh && o.material && o.material.uniforms
      && o.material.uniforms.uLabelData) objs.push(o); });
  }
  const parents = objs.map((o) => o.parent);
  let t0 = null, last = null;
  const before = scene.onBeforeRender, after = scene.onAfterRender;
  scene.onBeforeRender = function () { t0 = performance.now(); };
  scene.onAfterRender = function () { if (t0 === null) return;
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px); last = performance.now() - t0;
    t0 = null; };
  const frame = () => new Promise((r) => requestAnimationFrame(() => r()));
  const once = async () => { last = null; m.requestRender();
    for (let j = 0; j < 30 && last === null; j++) await frame(); return last; };
  const d = [];
  for (let i = 0; i < k; i++) {
    const x = await once();
    objs.forEach((o) => o.parent && o.parent.remove(o));
    const y = await once();
    objs.forEach((o, j) => parents[j].add(o));
    if (x !== null && y !== null) d.push(x - y);
  }
  scene.onBeforeRender = before; scene.onAfterRender = after; m.requestRender();
  d.sort((a, b) => a - b);
  return [objs.length, d.length ? d[d.length >> 1] : NaN];
}"""
# viser renders on demand, and each request keeps frames coming for 250 ms
# (RENDER_SETTLE_MS of its client): a page's frames are timed only once the other page's
# settle window has closed, so that the two do not share the CPU.
SETTLE_S = 0.3

# Scene layers of the lab that ``--parts`` hides one at a time (scene node prefixes; none: the
# 3D labels); the graph paper with ``--grid``.
PARTS: dict[str, list[str]] = {
    "cylinders": ["/arm/cylinders"],
    "tubes": ["/arm/tubes"],
    "arrow heads": ["/arm/arrow_heads"],
    "labels": [],
}


def frames_main(n: int = 4, rounds: int = 30, parts: bool = False, dpr: float = 0.5,
                grid: bool = False) -> None:
    """Print the median WebGL frame time of the lab against the bare app (``--frames``)."""
    from playwright.sync_api import sync_playwright

    from app.config import ServerConfig
    from app.server import LabServer
    from rpr_core.lab_state import LabState

    link = "&" + LabState(view={"show_grid": True}).to_query() if grid else ""
    layers = {**PARTS, "graph paper": ["/grid"]} if grid else PARTS

    lab = LabServer(ServerConfig(port=0)).start()
    bare = bare_server()
    try:
        with sync_playwright() as pw:
            ctxs = [pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(prefix="bench-frames-"), executable_path=CHROMIUM,
                headless=True, args=ARGS, viewport=VIEWPORT) for _ in range(2)]
            lab_page, bare_page = ctxs[0].new_page(), ctxs[1].new_page()
            lab_page.goto(f"{lab.url}?fixedDpr={dpr:g}{link}")
            bare_page.goto(f"http://127.0.0.1:{bare.get_port()}/?fixedDpr={dpr:g}")
            lab_page.locator('[data-k="g2"]').first.wait_for(state="attached", timeout=90_000)
            bare_page.get_by_text("x = 0.000").first.wait_for(state="attached", timeout=90_000)
            for p in (lab_page, bare_page):  # start-up work (glyph atlases, shaders) first
                p.wait_for_timeout(4000)
                p.evaluate(_FRAMES, 5)
            lab_t: list[float] = []
            bare_t: list[float] = []
            round_ratios: list[float] = []  # each round's lab median / bare median
            for _ in range(rounds):
                got = []
                for page, out in ((lab_page, lab_t), (bare_page, bare_t)):
                    page.bring_to_front()
                    page.wait_for_timeout(SETTLE_S * 1000)
                    got.append(page.evaluate(_FRAMES, n))
                    out.extend(got[-1])
                if got[0] and got[1]:
                    round_ratios.append(statistics.median(got[0]) / statistics.median(got[1]))
            lab_med, bare_med = statistics.median(lab_t), statistics.median(bare_t)
            saved: list[tuple[str, float]] = []
            if parts:
                lab_page.bring_to_front()
                lab_page.wait_for_timeout(SETTLE_S * 1000)
                for name, prefixes in layers.items():
                    saved.append((name, lab_page.evaluate(_PAIRED, [prefixes, 40])[1]))
            for c in ctxs:
                c.close()
    finally:
        lab.stop()
        bare.stop()
    ratio = lab_med / bare_med
    print(f"WebGL frame time, median of {len(lab_t)} frames per page ({rounds} alternating "
          f"rounds), viewport {VIEWPORT['width']}x{VIEWPORT['height']}, fixedDpr={dpr:g}, "
          f"graph paper {'on' if grid else 'off (the default)'}")
    def p10(xs: list[float]) -> float:
        return sorted(xs)[len(xs) // 10]

    print(f"  rpr-lab:     {lab_med:6.1f} ms   (10th percentile {p10(lab_t):.1f}, "
          f"min {min(lab_t):.1f}, max {max(lab_t):.1f})")
    print(f"  bare viser:  {bare_med:6.1f} ms   (10th percentile {p10(bare_t):.1f}, "
          f"min {min(bare_t):.1f}, max {max(bare_t):.1f})")
    paired = statistics.median(round_ratios)
    print(f"  ratio lab / bare: {ratio:.2f} (median), {p10(lab_t) / p10(bare_t):.2f} (10th "
          f"percentile: less of the noise of a busy machine)   goal <= {FRAME_GOAL}: "
          f"{'met' if ratio <= FRAME_GOAL else 'NOT met'}")
    print(f"  median of the {len(round_ratios)} rounds' own ratios: {paired:.2f} (each round "
          f"times both pages within about a second: the drifts of a shared machine cancel)")
    for name, dt in saved:
        print(f"    hiding {name:<12} saves {dt:5.1f} ms")


def main(presses: int = 15, key_guard: bool = False) -> None:
    from playwright.sync_api import sync_playwright

    from app.config import ServerConfig
    from app.server import LabServer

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
            lab_t, bare_t = [], []
            for _ in range(presses):
                lab_t.append(one_press(lab_page, lab_th, lab_sel))
                lab_page.wait_for_timeout(150)
                bare_t.append(one_press(bare_page, bare_th, bare_sel))
                bare_page.wait_for_timeout(150)
            for c in ctxs:
                c.close()
    finally:
        lab.stop()
        bare.stop()
    print(f"slider key press → screen, median of {presses} alternating presses"
          f" (bare app {'with' if key_guard else 'without'} the lab's arrow-key guard)")
    ratios = []
    for k, what in ((0, "new number on screen"), (1, "3D view redrawn")):
        lab_ms, bare_ms = [x[k] for x in lab_t], [x[k] for x in bare_t]
        lab_med, bare_med = statistics.median(lab_ms), statistics.median(bare_ms)
        ratios.append(lab_med / bare_med)
        print(f"  {what}:")
        print(f"    rpr-lab (q1 → g2, the arm):  {lab_med:7.1f} ms   "
              f"(min {min(lab_ms):.0f}, max {max(lab_ms):.0f})")
        print(f"    bare viser (text, box):      {bare_med:7.1f} ms   "
              f"(min {min(bare_ms):.0f}, max {max(bare_ms):.0f})")
        print(f"    ratio lab / bare: {ratios[-1]:.2f}")
    print(f"  goal (numbers) <= {GOAL}: {'met' if ratios[0] <= GOAL else 'NOT met'}")


if __name__ == "__main__":
    flags = {"--bare-key-guard", "--frames", "--parts", "--grid"}
    argv = sys.argv[1:]
    dpr = 0.5
    if "--dpr" in argv:
        k = argv.index("--dpr")
        dpr = float(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    args = [a for a in argv if a not in flags]
    if "--frames" in argv:
        frames_main(int(args[0]) if args else 4, parts="--parts" in argv, dpr=dpr,
                    grid="--grid" in argv)
    else:
        main(int(args[0]) if args else 15, key_guard="--bare-key-guard" in sys.argv[1:])
