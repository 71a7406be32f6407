"""The app in headless Chromium: loading, live numbers after slider moves, the 3D view, tabs."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

import rpr_core
from rpr_core import RPRParams

pytestmark = pytest.mark.browser

P = RPRParams()


def _close_enough(shown: float, expected: float, scale: float) -> bool:
    """Equal to 4 significant digits (the display), relative to the entry or the matrix scale."""
    return abs(shown - expected) <= 6e-4 * abs(expected) + 1e-9 * scale


def test_page_loads_without_errors(shared_lab_page):
    lab_page = shared_lab_page
    lab_page.page.wait_for_timeout(500)
    assert lab_page.errors == []
    assert lab_page.session.errors == []
    # The panels are there, in the order the problem is solved.
    text = lab_page.page.locator("body").inner_text()
    order = [text.find(t) for t in ("State", "Parameters", "Euler-Lagrange", "Newton-Euler",
                                    "Properties", "Simulation", "Lessons", "Export")]
    assert all(i >= 0 for i in order), order
    assert order == sorted(order)
    # No share button (offline), and D is shown at rest.
    assert lab_page.page.get_by_role("button", name="Share").count() == 0
    D0 = rpr_core.inertia_matrix(np.zeros(3), P)
    assert _close_enough(lab_page.read("d11"), D0[0, 0], 1.0)


def test_sliders_change_shown_numbers_to_rpr_core_values(shared_lab_page):
    lp = shared_lab_page
    # Key presses move each slider by its step: 0.01 rad, 0.005 m, 0.05 rad/s, 0.1 rad/s², ...
    moves = [("q₁ [rad]", "ArrowRight", 6), ("q₂ [m]", "ArrowRight", 4),
             ("q₃ [rad]", "ArrowLeft", 5), ("q̇₁ [rad/s]", "ArrowRight", 4),
             ("q̇₂ [m/s]", "ArrowLeft", 3), ("q̇₃ [rad/s]", "ArrowRight", 3),
             ("q̈₁ [rad/s²]", "ArrowRight", 4), ("q̈₂ [m/s²]", "ArrowRight", 2),
             ("q̈₃ [rad/s²]", "ArrowLeft", 3)]
    for label, key, n in moves:
        lp.press_slider(label, key, n)
        lp.page.wait_for_timeout(80)  # the client throttles changes to different inputs
    # Expected state from the slider steps alone (not read back from the app).
    q = np.array([0.06, 0.02, -0.05])
    qd = np.array([0.20, -0.06, 0.15])
    qdd = np.array([0.40, 0.10, -0.30])
    lp.wait_for(lambda: np.allclose(lp.session.state.q, q, atol=1e-9)
                and np.allclose(lp.session.state.qdd, qdd, atol=1e-9), what="state to arrive")
    D = rpr_core.inertia_matrix(q, P)
    C = rpr_core.coriolis_matrix(q, qd, P)
    g = rpr_core.gravity_vector(q, P)
    tau = rpr_core.inverse_dynamics(q, qd, qdd, P)
    lp.wait_shown("tau1", tau[0])
    for i in range(3):
        for j in range(3):
            assert _close_enough(lp.read(f"d{i + 1}{j + 1}"), D[i, j], np.abs(D).max())
            assert _close_enough(lp.read(f"C{i + 1}{j + 1}"), C[i, j], np.abs(C).max())
        assert _close_enough(lp.read(f"g{i + 1}"), g[i], np.abs(g).max())
        assert _close_enough(lp.read(f"tau{i + 1}"), tau[i], np.abs(tau).max())
        # The three terms of eq. (25) as shown add up to τ.
        terms = [lp.read(f"{k}{i + 1}") for k in ("Dqdd", "Cqd", "gq")]
        assert math.isclose(sum(terms), tau[i], rel_tol=2e-3, abs_tol=2e-3 * np.abs(tau).max())
    # Full precision behind the display agrees to round-off.
    shown = float(lp.page.locator('[data-k="tau1"]').first.get_attribute("data-v"))
    assert math.isclose(shown, tau[0], rel_tol=1e-12, abs_tol=1e-12)
    assert lp.errors == []


def test_burst_of_slider_moves_ends_on_final_state(shared_lab_page):
    lp = shared_lab_page
    lp.press_slider("q₃ [rad]", "ArrowRight", 25)  # as fast as Playwright types
    q = np.array([0.0, 0.0, 0.25])
    expected = rpr_core.inertia_matrix(q, P)
    g_expected = rpr_core.gravity_vector(q, P)
    lp.wait_for(lambda: math.isclose(lp.session.state.q[2], 0.25, abs_tol=1e-9),
                what="q3 = 0.25")
    lp.wait_shown("g1", g_expected[0])
    lp.page.wait_for_timeout(300)  # nothing stale arrives afterwards
    assert _close_enough(lp.read("g1"), g_expected[0], 1.0)
    for key, (i, j) in (("d11", (0, 0)), ("d12", (0, 1)), ("d13", (0, 2))):
        assert _close_enough(lp.read(key), expected[i, j], 1.0)
    assert float(lp.slider_thumb("q₃ [rad]").get_attribute("aria-valuenow")) == pytest.approx(0.25)


def test_3d_view_changes_when_the_arm_moves(shared_lab_page, artifacts_dir):
    from PIL import Image

    lp = shared_lab_page
    lp.page.wait_for_timeout(800)
    before = np.asarray(Image.open(io.BytesIO(lp.canvas_png())).convert("RGB"), dtype=int)
    lp.press_slider("q₁ [rad]", "ArrowRight", 12)  # 0.12 rad: the arm and its arrows move
    lp.wait_for(lambda: math.isclose(lp.session.state.q[0], 0.12, abs_tol=1e-9), what="q1")
    lp.page.wait_for_timeout(800)
    after_png = lp.canvas_png()
    (artifacts_dir / "app-3d-q1-0.12.png").write_bytes(after_png)
    after = np.asarray(Image.open(io.BytesIO(after_png)).convert("RGB"), dtype=int)
    changed = np.abs(before - after).sum(axis=-1) > 30
    assert changed.mean() > 0.002, f"only {changed.mean():.4%} of the pixels changed"


def test_two_tabs_are_independent(shared_lab_page, new_lab_page):
    a = shared_lab_page
    b = new_lab_page()
    assert a.session is not b.session
    a.press_slider("q₃ [rad]", "ArrowRight", 8)
    q_a = np.array([0.0, 0.0, 0.08])
    d12 = rpr_core.inertia_matrix(q_a, P)[0, 1]
    a.wait_shown("d12", d12)
    b.page.wait_for_timeout(300)
    assert b.session.state.q == (0.0, 0.0, 0.0)
    assert b.read("d12") == 0.0
    assert float(b.slider_thumb("q₃ [rad]").get_attribute("aria-valuenow")) == 0.0
    assert a.errors == [] and b.errors == []


def test_screenshot_for_inspection(shared_lab_page, artifacts_dir):
    lp = shared_lab_page
    lp.session.set_state(q=(0.6, 0.2, -0.9), qd=(0.5, 0.2, -0.4), qdd=(1.0, 0.0, 0.5))
    lp.session.wait_idle()
    lp.page.wait_for_timeout(1200)
    path = artifacts_dir / "app-screenshot.png"
    lp.page.screenshot(path=str(path))
    assert path.stat().st_size > 10_000
