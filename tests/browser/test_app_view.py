"""View options in the browser: dark theme and presentation mode, a tablet-sized viewport."""

from __future__ import annotations

import numpy as np
import pytest

import rpr_core

pytestmark = pytest.mark.browser


def test_dark_presentation_mode_then_back(shared_lab_page, artifacts_dir):
    lp = shared_lab_page
    page = lp.page
    base = page.evaluate("() => parseFloat(getComputedStyle(document.documentElement).fontSize)")
    lp.session.set_view(theme="dark", presentation=True)
    lp.wait_for(lambda: page.evaluate(
        "() => document.documentElement.getAttribute('data-mantine-color-scheme')") == "dark",
        what="dark colour scheme")
    lp.wait_for(lambda: page.evaluate(
        "() => parseFloat(getComputedStyle(document.documentElement).fontSize)") >= 1.2 * base,
        what="larger text")
    # The matrices stay readable: dark text colour flipped to light.
    color = page.evaluate("() => getComputedStyle(document.querySelector('.rpr')).color")
    assert color in ("rgb(242, 242, 242)",), color
    page.wait_for_timeout(800)
    page.screenshot(path=str(artifacts_dir / "app-dark-presentation.png"))
    lp.session.set_view(theme="light", presentation=False)
    lp.wait_for(lambda: page.evaluate(
        "() => document.documentElement.getAttribute('data-mantine-color-scheme')") == "light",
        what="light colour scheme")
    assert lp.errors == []


def test_tablet_viewport_stays_usable(shared_lab_page, artifacts_dir):
    lp = shared_lab_page
    page = lp.page
    old = page.viewport_size
    page.set_viewport_size({"width": 820, "height": 1180})  # a tablet, portrait
    try:
        page.wait_for_timeout(800)
        lp.press_slider("q₁ [rad]", "ArrowRight", 5)
        q = np.array([0.05, 0.0, 0.0])
        lp.wait_shown("g1", rpr_core.gravity_vector(q, lp.session.state.params)[0])
        thumb = lp.slider_thumb("q₁ [rad]").bounding_box()
        assert thumb is not None and 0 <= thumb["x"] <= 820 and thumb["width"] > 5
        # Nothing forces sideways scrolling of the page itself.
        width = page.evaluate("() => document.documentElement.scrollWidth")
        assert width <= 820 + 1
        page.screenshot(path=str(artifacts_dir / "app-tablet.png"))
    finally:
        page.set_viewport_size(old)


def test_arrow_keys_on_a_slider_do_not_orbit_the_camera(shared_lab_page):
    lp = shared_lab_page
    cam = lp.session.client.camera
    lp.page.wait_for_timeout(500)
    before = np.array(cam.position, dtype=float)
    thumb = lp.slider_thumb("q₃ [rad]")
    thumb.focus()
    for _ in range(3):
        thumb.press("ArrowRight")  # held keys would orbit viser's camera every frame
        lp.page.wait_for_timeout(60)
    lp.wait_for(lambda: abs(lp.session.state.q[2] - 0.03) < 1e-9, what="q3 moved 3 steps")
    lp.page.wait_for_timeout(600)  # a camera change would have reached the server by now
    np.testing.assert_allclose(np.array(cam.position, dtype=float), before, atol=1e-9)
    # Away from the sliders the keyboard still moves the camera (viser's own controls).
    lp.page.evaluate("() => document.activeElement && document.activeElement.blur()")
    lp.page.keyboard.down("ArrowRight")
    lp.page.wait_for_timeout(400)
    lp.page.keyboard.up("ArrowRight")
    lp.wait_for(lambda: np.linalg.norm(np.array(cam.position, dtype=float) - before) > 1e-6,
                what="camera orbits on ArrowRight over the 3D view")
    lp.session.scene.reset_camera()
    assert lp.errors == []


# The legend over the 3D view (app.legend): its rows, its box, what is under its centre.
_LEGEND = """() => { const o = document.getElementById('rpr-legend');
  if (!o || o.hidden) return null;
  const r = o.getBoundingClientRect(), cs = getComputedStyle(o);
  const under = document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2);
  return {rows: Array.from(o.children, (d) => d.textContent),
          swatches: Array.from(o.querySelectorAll('.rpr-swatch'), (s) => s.style.background),
          box: [r.left, r.top, r.right, r.bottom], size: parseFloat(cs.fontSize),
          background: cs.backgroundColor, color: cs.color, role: o.getAttribute('role'),
          under: under ? under.tagName : null}; }"""


def test_the_legend_is_page_text_that_follows_the_view_toggles(shared_lab_page):
    """The legend names the links by colour and gives each arrow layer's scale; a toggle in
    "Show in 3D" adds or removes its row; it lets pointer events through to the 3D view; dark
    theme and presentation mode restyle it."""
    from app.style import LINK_COLORS, VECTOR_COLORS

    lp = shared_lab_page
    page = lp.page
    lp.wait_for(lambda: page.evaluate(_LEGEND) is not None, what="the legend")
    leg = page.evaluate(_LEGEND)
    assert leg["rows"][0] == "links: 1 blue, 2 orange, 3 green"
    assert [r.split(" (")[0] for r in leg["rows"][1:]] == ["forces f", "moments τ"]
    rgb = [f"rgb({r}, {g}, {b})" for r, g, b in
           (*LINK_COLORS, VECTOR_COLORS["force"], VECTOR_COLORS["moment"])]
    assert leg["swatches"] == rgb
    assert leg["role"] == "note" and leg["under"] == "CANVAS"  # a drag there orbits the camera
    view = page.viewport_size
    assert leg["size"] >= 12 and leg["box"][0] >= 0 and leg["box"][3] <= view["height"]
    # "COM velocities" on: a row with its scale; "Forces f_i" off: the forces' row goes.
    lp.open_folder("Show in 3D")
    page.get_by_label("COM velocities", exact=True).check()
    page.get_by_label("Forces f_i", exact=True).uncheck()
    lp.wait_for(lambda: [r.split(" (")[0] for r in page.evaluate(_LEGEND)["rows"][1:]]
                == ["moments τ", "COM velocity"], what="the legend's rows follow the toggles")
    scale = lp.session.scene.legend_lines[-1][0]
    assert page.evaluate(_LEGEND)["rows"][-1] == scale and "1 m = " in scale
    # Dark theme: light text on a dark box; presentation mode: at least 18 px.
    lp.session.set_view(theme="dark", presentation=True)
    lp.wait_for(lambda: page.evaluate(_LEGEND)["size"] >= 18, what="presentation size")
    dark = page.evaluate(_LEGEND)
    assert dark["color"] == "rgb(242, 242, 242)" or sum(
        int(x) for x in dark["color"][4:-1].split(",")) > 600, dark
    assert sum(int(x) for x in dark["background"][4:-1].split(",")[:3]) < 200, dark
    lp.session.set_view(theme="light", presentation=False)
    assert lp.errors == []


# Whether the browser draws the graph paper's node (it and every ancestor visible).
_GRID_SEEN = """() => { const m = window.__viserMutable;
  let o = m.nodeRefFromName['/grid'], shown = !!o;
  for (; o; o = o.parent) shown = shown && o.visible;
  return shown; }"""


def _grid_pixels(page) -> int:
    import io

    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)
    # Light neutral grey: the hairlines' (200, 200, 200), lighter where they are smoothed.
    grey = (img.max(axis=2) - img.min(axis=2) <= 2) & (img.min(axis=2) >= 195) & (
        img.max(axis=2) <= 250)
    return int(grey.sum())


def test_graph_paper_is_off_until_its_checkbox_is_ticked(shared_lab_page):
    """"Graph paper (50 cm)" in "Show in 3D" draws the grid behind the arm and takes it away
    again; it is off on a fresh page (it costs a weak GPU more than any other layer)."""
    lp = shared_lab_page
    page = lp.page
    assert page.evaluate(_GRID_SEEN) is False and lp.session.state.view["show_grid"] is False
    before = _grid_pixels(page)
    lp.open_folder("Show in 3D", probe="text=Graph paper (50 cm)")  # open, or left open
    box = page.get_by_label("Graph paper (50 cm)", exact=True)
    box.check()
    lp.wait_for(lambda: page.evaluate(_GRID_SEEN), what="the graph paper drawn")
    assert lp.session.state.view["show_grid"] is True
    lp.wait_for(lambda: page.evaluate(_LEGEND)["rows"][-1] == "graph paper: 50 cm squares",
                what="the legend names the squares")
    page.wait_for_timeout(500)
    view = page.viewport_size
    assert _grid_pixels(page) - before > view["height"]  # at least a line across the view
    box.uncheck()
    lp.wait_for(lambda: not page.evaluate(_GRID_SEEN), what="the graph paper gone")
    assert "graph paper" not in page.evaluate(_LEGEND)["rows"][-1]
    assert lp.session.state.view["show_grid"] is False
    assert lp.errors == []
