"""Parameters and typed values in the browser: bad input shows a message, the old value stays."""

from __future__ import annotations

import numpy as np
import pytest

import rpr_core
from rpr_core import RPRParams

pytestmark = pytest.mark.browser


def test_invalid_parameter_shows_message_and_keeps_old_value(shared_lab_page):
    lp = shared_lab_page
    lp.open_folder("Parameters", probe='label:has-text("m₁ (link 1 mass)")')
    lp.type_into("m₁ (link 1 mass) [kg]", "-1")
    msg = lp.page.locator('[data-param-error="m1"]')
    msg.wait_for(timeout=15_000)
    assert "m1 must be > 0" in msg.inner_text()
    assert lp.session.state.params.m1 == RPRParams().m1
    lp.wait_for(lambda: lp.input_for("m₁ (link 1 mass) [kg]").input_value() in ("2", "2.0"),
                what="the old value back in the input")
    # A valid value is taken, and the numbers follow it.
    lp.type_into("m₃ (link 3 mass) [kg]", "2.5")
    lp.wait_for(lambda: lp.session.state.params.m3 == 2.5, what="m3 = 2.5")
    p = RPRParams(m3=2.5)
    lp.wait_shown("d22", rpr_core.inertia_matrix(np.zeros(3), p)[1, 1])  # d22 = m2 + m3, eq. (8)
    assert msg.count() == 0 or not msg.is_visible()
    assert lp.errors == []


def test_horizontal_plane_says_gravity_off(shared_lab_page):
    lp = shared_lab_page
    lp.open_folder("Parameters", probe='label:has-text("m₁ (link 1 mass)")')
    lp.session.set_params(lp.session.state.params.replace(g=0.0))
    lp.page.get_by_text("Gravity off", exact=False).first.wait_for(timeout=15_000)
    lp.wait_shown("g1", 0.0)
    assert lp.read_text("g1") == "0"  # exactly zero, by structure
    # The 3D view says so too (scene labels are drawn on the canvas, so ask the scene).
    assert lp.session.scene.gravity_label.text == "gravity off (horizontal plane)"


def test_typed_state_is_validated(shared_lab_page):
    lp = shared_lab_page
    lp.type_into("Type q", "0.5, 0.1, -0.3")
    lp.wait_for(lambda: lp.session.state.q == (0.5, 0.1, -0.3), what="typed q")
    lp.wait_shown("g1", rpr_core.gravity_vector(np.array([0.5, 0.1, -0.3]), RPRParams())[0])
    lp.type_into("Type q", "0.5, 9, 0")  # q2 = 9 m is outside the stroke
    lp.page.get_by_text("outside the stroke", exact=False).first.wait_for(timeout=15_000)
    assert lp.session.state.q == (0.5, 0.1, -0.3)
    lp.type_into("Type q", "zero")
    lp.page.get_by_text("type 3 numbers", exact=False).first.wait_for(timeout=15_000)
    assert lp.session.state.q == (0.5, 0.1, -0.3)
