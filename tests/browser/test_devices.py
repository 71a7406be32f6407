"""Every student's device: phones and a tablet (Playwright's device emulation: viewport,
device pixel ratio, touch), a laptop, and a projector in presentation mode.

For each: the arm, projected to the screen through the camera the browser uses, lies in the part
of the 3D view that viser's control panel leaves free (measured from the page), spanning at
least a third of its width; that free part is at least what ``app.scene.free_view`` (which the
camera is framed for) assumes; the legend lies there too, below the arm; a screenshot goes to
``test-artifacts/``. The phone also folds and unfolds the panel with one tap and moves a slider
with a finger tap; the projector has no text under 18 px, in the panel, the legend or the 3D
view.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from app.geometry import arm_geometry

pytestmark = pytest.mark.browser

# name: (Playwright device, or a plain viewport; presentation mode)
DEVICES: dict[str, tuple[str | None, dict[str, int] | None, bool]] = {
    "iphone13": ("iPhone 13", None, False),
    "iphone13-landscape": ("iPhone 13 landscape", None, False),
    "ipad7": ("iPad (gen 7)", None, False),
    "laptop": (None, {"width": 1366, "height": 768}, False),
    "projector": (None, {"width": 1920, "height": 1080}, True),
}
MIN_TEXT_PX = 18.0  # on a projector

# Where a point of frame 0 appears on the page [CSS px]: through the browser's own camera
# (three.js matrices) and the scene's root node (viser's up-direction turn).
_PROJECT = """(pts) => { const m = window.__viserMutable, root = m.nodeRefFromName[''];
  root.updateMatrixWorld(true); m.camera.updateMatrixWorld(true);
  const R = root.matrixWorld.elements, V = m.camera.matrixWorldInverse.elements,
        P = m.camera.projectionMatrix.elements;
  const mul = (M, v) => [0, 1, 2, 3].map((i) => M[i] * v[0] + M[4 + i] * v[1] + M[8 + i] * v[2]
                                                 + M[12 + i] * v[3]);
  const c = m.canvas.getBoundingClientRect();
  return pts.map((p) => { const v = mul(P, mul(V, mul(R, [p[0], p[1], p[2], 1])));
    return [c.left + (v[0] / v[3] + 1) / 2 * c.width, c.top + (1 - v[1] / v[3]) / 2 * c.height];
  }); }"""

# Where the page draws each named 3D label, as viser 1.1.1's label renderer places it (its pose
# in its parent node's world matrix), through the page's own camera, in CSS px (null for a label
# the page does not have).
_LABEL_POINTS = """(names) => { const m = window.__viserMutable;
  const c = m.canvas.getBoundingClientRect();
  m.camera.updateMatrixWorld(true);
  return names.map((n) => { const parent = m.nodeRefFromName[n.slice(0, n.lastIndexOf('/'))];
    const pose = m.nodePoseData[n];
    if (!parent || !pose) return null;
    parent.updateWorldMatrix(true, false);
    const v = m.camera.position.clone().set(...(pose.position || [0, 0, 0]));
    v.applyMatrix4(parent.matrixWorld).project(m.camera);
    return [c.left + (v.x + 1) / 2 * c.width, c.top + (1 - v.y) / 2 * c.height]; }); }"""

# The control panel's box: the outermost positioned ancestor of a slider that is not the view.
_PANEL = """() => { const t = document.querySelector('[role="slider"]');
  let e = t, best = null;
  while (e && e !== document.body) { const cs = getComputedStyle(e), r = e.getBoundingClientRect();
    if ((cs.position === 'fixed' || cs.position === 'absolute') && r.width >= 200
        && (r.width < window.innerWidth - 1 || r.height < window.innerHeight - 1)) best = r;
    e = e.parentElement; }
  return best && [best.left, best.top, best.right, best.bottom]; }"""

# Font sizes [px] of the text a student reads: every text node with a visible box in the view.
_TEXT_SIZES = """() => { const out = [], W = innerWidth, H = innerHeight;
  const w = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  while (w.nextNode()) { const n = w.currentNode, s = n.textContent.trim(), el = n.parentElement;
    if (!s || !el || el.closest('style,script,[aria-hidden="true"]')) continue;
    if (el.checkVisibility && !el.checkVisibility({opacityProperty: true,
                                                  visibilityProperty: true})) continue;
    const range = document.createRange(); range.selectNodeContents(n);
    const r = range.getBoundingClientRect();
    if (r.width < 2 || r.height < 2 || r.bottom < 0 || r.top > H || r.right < 0 || r.left > W)
      continue;
    out.push([parseFloat(getComputedStyle(el).fontSize), s.slice(0, 40)]); }
  return out; }"""

# The legend's box [CSS px] (left, top, right, bottom), or null when it is not shown.
_LEGEND_BOX = """() => { const o = document.getElementById('rpr-legend');
  if (!o || o.hidden) return null; const r = o.getBoundingClientRect();
  return [r.left, r.top, r.right, r.bottom]; }"""

# MathML wider than the panel must sit in a box that scrolls it (or be scaled to fit).
_MATH_OVERFLOW = """([right]) => { const bad = [];
  for (const m of document.querySelectorAll('math')) { const r = m.getBoundingClientRect();
    if (r.width === 0 || r.right <= right + 1) continue;
    let e = m.parentElement, ok = false;
    while (e && e !== document.body) { const o = getComputedStyle(e).overflowX;
      if ((o === 'auto' || o === 'scroll') && e.getBoundingClientRect().right <= right + 1) {
        ok = true; break; }
      e = e.parentElement; }
    if (!ok) bad.push(m.textContent.slice(0, 40)); }
  return bad; }"""


@pytest.fixture(scope="module")
def browser(browser_pool: Any, chromium: Any) -> Iterator[Any]:
    """A plain Chromium (no persistent profile) from the session's Playwright: device
    emulation needs ``new_context(**device)``, and a second ``sync_playwright`` cannot start
    while the session's runs."""
    pw = browser_pool.playwright
    b = pw.chromium.launch(executable_path=chromium.executable, headless=True,
                           args=list(chromium.args))
    b.devices = pw.devices  # type: ignore[attr-defined]
    try:
        yield b
    finally:
        b.close()


def _wait(predicate: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if predicate():
                return
        except Exception:
            pass
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _context(browser: Any, name: str) -> Any:
    """A browser context for device ``name`` of DEVICES: Playwright's emulation or a
    viewport."""
    device, viewport, _ = DEVICES[name]
    if device is not None:
        opts = {k: v for k, v in browser.devices[device].items() if k != "default_browser_type"}
    else:
        opts = {"viewport": viewport}
    return browser.new_context(**opts)


def _open(browser: Any, lab_server: Any, name: str) -> tuple[Any, Any, Any]:
    presentation = DEVICES[name][2]
    ctx = _context(browser, name)
    before = {s.client_id for s in lab_server.sessions}
    page = ctx.new_page()
    page.set_default_timeout(90_000)
    page.goto(f"{lab_server.url}?fixedDpr=0.5")
    _wait(lambda: any(s.client_id not in before and s.ready for s in lab_server.sessions), 60,
          "a session for the new tab")
    session = next(s for s in lab_server.sessions if s.client_id not in before)
    page.locator('[data-k="tau1"]').first.wait_for(state="attached")
    if presentation:
        session.set_view(presentation=True)
    _framed(page, session, presentation)
    page.wait_for_timeout(1200)  # the camera's move and a few frames
    return ctx, page, session


def _framed(page: Any, session: Any, presentation: bool = False, timeout: float = 30) -> None:
    """Wait until the tab's camera is framed for the page's size and the browser shows it;
    then close the software-rendering toast of this test machine (a student's GPU shows
    none)."""
    w, h = page.viewport_size["width"], page.viewport_size["height"]
    scene = session.scene
    _wait(lambda: scene.framed_for == ((w, h), presentation), timeout,
          "the camera framed for the page's size")
    _wait(lambda: scene._framed is not None and np.allclose(
        session.client.camera.position, scene._framed.position, atol=1e-4), 30,
        "the camera framed for the free view")
    close = page.locator(".mantine-Notification-root button")
    if close.count():
        close.first.click()


def _arm_points(session: Any) -> np.ndarray:
    st = session.state
    g = arm_geometry(st.q, st.params)
    pts = [g.base, g.sleeve_end, g.rod_start, g.joint3, g.ee, *g.com]
    # the links' thickness: 4 cm round every point, in the plane
    pad = [np.array([dx, dy, 0.0]) for dx, dy in ((0.04, 0), (-0.04, 0), (0, 0.04), (0, -0.04))]
    return np.array([p + d for p in pts for d in pad])


def _free_rect(page: Any) -> tuple[list[float], list[float]]:
    """(panel box, the view's free part) [CSS px]: left, top, right, bottom."""
    w, h = page.viewport_size["width"], page.viewport_size["height"]
    panel = page.evaluate(_PANEL)
    assert panel is not None, "control panel not found"
    if panel[1] > 0.2 * h and panel[0] < 0.2 * w:  # a bottom sheet across the view
        return panel, [0.0, 0.0, float(w), panel[1]]
    return panel, [0.0, 0.0, panel[0], float(h)]


def _check_labels_apart(name: str, page: Any, session: Any) -> None:
    """No value of an arrow covers another label where the page draws them (app.label_layout):
    every label's box from its node's place in the page's own scene and camera."""
    from app.label_layout import Label, label_box
    from app.scene import LABEL_EM_PX

    scene = session.scene
    _wait(lambda: scene._laid_for is not None and scene._laid_for == scene._camera_key(), 15,
          "the labels laid out for the page's camera")
    session.wait_idle(15)
    page.wait_for_timeout(500)  # the positions drawn
    movable = scene._movable_labels()
    handles = [h for h in [*scene._seed_labels(), *scene.frame0_labels] if h.visible and h.text]
    points = page.evaluate(_LABEL_POINTS, [h.name for h in handles])
    assert None not in points, [h.name for h, p in zip(handles, points) if p is None]
    boxes = [(h.text, h in movable,
              label_box(Label(tuple(p), h.anchor, h.text, h.font_screen_scale * LABEL_EM_PX,
                              movable=h in movable)))
             for h, p in zip(handles, points)]
    over = [(a, b) for i, (a, ma, ba) in enumerate(boxes) for b, mb, bb in boxes[i + 1:]
            if (ma or mb) and ba[0] < bb[2] and bb[0] < ba[2] and ba[1] < bb[3] and bb[1] < ba[3]]
    assert over == [], (name, over)


def _check_framing(name: str, page: Any, session: Any, artifacts_dir: Any) -> float:
    from app.scene import free_view

    w, h = page.viewport_size["width"], page.viewport_size["height"]
    page.screenshot(path=str(artifacts_dir / f"device-{name}.png"))
    panel, free = _free_rect(page)
    # The model the camera is framed for leaves the panel alone.
    model = free_view(w, h, presentation=DEVICES.get(name, (None, None, False))[2])
    assert model[2] <= free[2] + 1 and model[3] <= free[3] + 1, (name, model, free, panel)
    xy = np.array(page.evaluate(_PROJECT, _arm_points(session).tolist()))
    x0, y0 = xy.min(axis=0)
    x1, y1 = xy.max(axis=0)
    assert free[0] <= x0 and x1 <= free[2] and free[1] <= y0 and y1 <= free[3], (
        name, (x0, y0, x1, y1), free)
    # The legend (page text, app.legend) lies in the view's free part, below the arm.
    legend = page.evaluate(_LEGEND_BOX)
    assert legend is not None, "no legend"
    assert (free[0] <= legend[0] and legend[2] <= free[2] + 1 and y1 <= legend[1]
            and legend[3] <= free[3] + 1), (name, legend, free, (x0, y0, x1, y1))
    share = (x1 - x0) / (free[2] - free[0])
    print(f"{name}: view {w}x{h}, free {free[2] - free[0]:.0f}x{free[3] - free[1]:.0f} px, "
          f"arm {x1 - x0:.0f}x{y1 - y0:.0f} px = {share:.2f} of the free width, legend "
          f"{legend[2] - legend[0]:.0f}x{legend[3] - legend[1]:.0f} px below it")
    assert share >= 1 / 3, (name, share)
    _check_labels_apart(name, page, session)
    # Wide equations scroll inside their box instead of running out of the panel.
    assert page.evaluate(_MATH_OVERFLOW, [panel[2]]) == []
    assert page.evaluate("() => document.documentElement.scrollWidth") <= w + 1
    return share


@pytest.mark.parametrize("name", ["iphone13-landscape", "ipad7", "laptop"])
def test_arm_fills_the_free_view(name, browser, lab_server, artifacts_dir):
    ctx, page, session = _open(browser, lab_server, name)
    try:
        _check_framing(name, page, session, artifacts_dir)
        if name == "laptop":
            # The student turns the view with the mouse: the labels are laid out again for it.
            cam, scene = session.client.camera, session.scene
            before = np.array(cam.position, dtype=float)
            box = page.locator("canvas").first.bounding_box()
            assert box is not None
            x, y = box["x"] + 0.3 * box["width"], box["y"] + 0.5 * box["height"]
            page.mouse.move(x, y)
            page.mouse.down()
            page.mouse.move(x + 80, y + 30, steps=8)
            page.mouse.up()
            _wait(lambda: not np.allclose(cam.position, before, atol=1e-3), 15, "the view turned")
            _wait(lambda: scene._laid_for is not None and scene._laid_for == scene._camera_key(),
                  15, "the labels laid out for the turned view")
            # A camera the student moved stays where it is when the window changes size.
            moved = np.array(cam.position, dtype=float) + [0.3, 0.2, 0.5]
            cam.position = moved
            page.wait_for_timeout(300)
            page.set_viewport_size({"width": 1280, "height": 720})
            _wait(lambda: session.scene.viewport == (1280, 720), 15, "the new size reported")
            page.wait_for_timeout(500)
            np.testing.assert_allclose(np.array(cam.position, dtype=float), moved, atol=1e-3)
    finally:
        ctx.close()


def test_phone_portrait_panel_folds_with_a_tap_and_sliders_take_a_finger(
        browser, lab_server, artifacts_dir):
    ctx, page, session = _open(browser, lab_server, "iphone13")
    try:
        _check_framing("iphone13", page, session, artifacts_dir)
        panel, _ = _free_rect(page)
        h = page.viewport_size["height"]
        # One tap on the sheet's handle (its title bar) folds it, another unfolds it.
        handle = page.get_by_text("RPR Dynamics Lab", exact=True).first
        box = handle.bounding_box()
        assert box is not None
        page.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        _wait(lambda: page.evaluate(_PANEL) is None or page.evaluate(_PANEL)[1] > 0.8 * h, 10,
              "the sheet folded")
        page.screenshot(path=str(artifacts_dir / "device-iphone13-folded.png"))
        box = handle.bounding_box()
        assert box is not None
        page.touchscreen.tap(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        _wait(lambda: (page.evaluate(_PANEL) or [0, h])[1] <= panel[1] + 1, 10,
              "the sheet unfolded")
        # Slider thumbs are finger targets (WCAG 2.5.8: at least 24 × 24 CSS px) ...
        uid = page.locator("label").filter(has_text="q₁ [rad]").first.get_attribute("for")
        thumb = page.locator(f'[id="{uid}"] [role="slider"]').first
        tb = thumb.bounding_box()
        assert tb is not None and tb["width"] >= 24 and tb["height"] >= 24, tb
        # ... and a tap on the track moves the slider there: q1 from 0 to about +π/2.
        track = page.locator(f'[id="{uid}"]').first.bounding_box()
        assert track is not None
        page.touchscreen.tap(track["x"] + 0.75 * track["width"],
                             track["y"] + track["height"] / 2)
        _wait(lambda: abs(session.state.q[0] - math.pi / 2) < 0.35, 10, "q1 near π/2")
        page.wait_for_timeout(800)
        page.screenshot(path=str(artifacts_dir / "device-iphone13-q1.png"))
        # Turned to landscape (the panel floats at the right again): framed for that.
        session.set_state(q=(0.0, 0.0, 0.0))
        page.set_viewport_size({"width": 750, "height": 342})
        _wait(lambda: session.scene.framed_for == ((750, 342), False), 15,
              "the camera framed for landscape")
        _wait(lambda: np.allclose(session.client.camera.position,
                                  session.scene._framed.position, atol=1e-4), 15,
              "the browser on the new camera")
        page.wait_for_timeout(1200)
        _check_framing("iphone13-turned", page, session, artifacts_dir)
    finally:
        ctx.close()


def test_projector_in_presentation_mode(browser, lab_server, artifacts_dir):
    from app.scene import LABEL_EM_PX

    ctx, page, session = _open(browser, lab_server, "projector")
    try:
        share = _check_framing("projector", page, session, artifacts_dir)
        assert share >= 0.4  # the arm fills the free view
        sizes = page.evaluate(_TEXT_SIZES)
        assert sizes, "no text found"
        small = sorted((px, text) for px, text in sizes if px < MIN_TEXT_PX)
        print(f"projector: smallest panel text {min(px for px, _ in sizes):.1f} px")
        assert small == [], sorted(set(small))[:20]
        # 3D labels: viser draws a label's em at 12 CSS px × font_screen_scale at any zoom.
        sc = session.scene
        labels = [sc.gravity_label, sc.stroke_label, *sc.force_labels,
                  *sc.moment_labels, *sc.com_labels, *sc.dh_labels, *sc.frame0_labels]
        label_px = min(LABEL_EM_PX * lab.font_screen_scale for lab in labels if lab.visible)
        print(f"projector: smallest 3D label {label_px:.1f} px")
        assert label_px >= MIN_TEXT_PX
    finally:
        session.set_view(presentation=False)
        ctx.close()


def test_the_software_webgl_notice_is_one_line_that_closes_itself_on_a_phone(browser,
                                                                              lab_server):
    """viser's notice of software WebGL (this machine has no GPU) stays until it is closed, and
    on a phone it lay over the top of the arm's view: there it is one line, its message kept for
    a screen reader, and it closes itself after ``app.theme.NOTICE_SECONDS``. On a laptop it is
    as viser shows it, and stays."""
    from app.theme import NOTICE_SECONDS

    def lean_open(name: str) -> tuple[Any, Any]:
        ctx = _context(browser, name)
        page = ctx.new_page()
        page.goto(f"{lab_server.url}?fixedDpr=0.5")
        _wait(lambda: page.evaluate("() => window.__rprNotice === 1"), 60, "the page scripts")
        return ctx, page

    def box(page: Any) -> Any:
        return page.locator("#webgl-software-rendering").bounding_box()

    opened = [lean_open("laptop"), lean_open("iphone13")]
    (_, laptop), (_, phone) = opened
    try:
        _wait(lambda: box(phone)["height"] <= 48, 10, "the phone's notice on one line")
        assert "not on your GPU" in phone.locator("#webgl-software-rendering").text_content()
        _wait(lambda: phone.locator("#webgl-software-rendering").count() == 0,
              NOTICE_SECONDS + 5, "the phone's notice closed")
        notice = laptop.locator("#webgl-software-rendering")
        assert notice.is_visible() and box(laptop)["height"] > 80  # the laptop's, whole
        assert laptop.get_by_text("not on your GPU", exact=False).first.is_visible()
    finally:
        for ctx, _ in opened:
            ctx.close()
