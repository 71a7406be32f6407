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
