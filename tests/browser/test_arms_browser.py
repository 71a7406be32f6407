"""Any arm in the browser: every preset chosen in the Parameters panel's Arm dropdown, a slider of
each of its joints moved, the live numbers those of rpr_core.Arm; a DH cell edited with a bad value
(inline message, previous arm kept) and a good one (the edited arm shown), on a laptop viewport and
an emulated iPhone 13."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from app.panels.state import joint_label, joint_range
from rpr_core import Arm

pytestmark = pytest.mark.browser

DEVICES = ("laptop", "iPhone 13")


def _phone_page(browser_pool: Any, lab_server: Any, chromium: Any) -> Any:
    """A tab in an emulated iPhone 13 (its own Chromium process and context)."""
    pw = browser_pool.playwright
    browser = pw.chromium.launch(executable_path=chromium.executable, headless=True,
                                 args=list(chromium.args))
    dev = {k: v for k, v in pw.devices["iPhone 13"].items() if k != "default_browser_type"}
    context = browser.new_context(**dev)
    lp = chromium.open_lab(context, lab_server)
    lp.close_browser = browser.close
    return lp


@pytest.fixture(params=DEVICES)
def device_page(request: Any, new_lab_page: Callable[..., Any], browser_pool: Any,
                lab_server: Any, chromium: Any) -> Any:
    if request.param == "laptop":
        yield new_lab_page()
        return
    lp = _phone_page(browser_pool, lab_server, chromium)
    try:
        yield lp
    finally:
        lp.page.context.close()
        lp.close_browser()


def _choose(lp: Any, label: str, option: str) -> None:
    """Choose ``option`` in the dropdown ``label`` (a Mantine Select) as a student does."""
    lp.pick(lp.page.locator(f'input[id="{lp.label_for(label)}"]'), option)


def _slider_label(arm: Arm, i: int) -> str:
    label, unit = joint_label("q", i, arm.types[i])
    return f"{label} [{unit}]"


def _move_each_joint(lp: Any, arm: Arm) -> None:
    """One keyboard step on each joint's q slider: the state and the live τ follow."""
    s = lp.session
    for i in range(arm.n):
        before = s.state.q
        lo, hi, step = joint_range("q", i, arm)
        key = "ArrowRight" if before[i] + step <= hi else "ArrowLeft"
        lp.press_slider(_slider_label(arm, i), key)
        lp.wait_for(lambda i=i, before=before: s.state.q[i] != before[i], 20,
                    f"q{i + 1} of {arm.name} to move")
        assert math.isclose(abs(s.state.q[i] - before[i]), step, rel_tol=1e-6)
        lp.page.wait_for_timeout(60)  # the client drops changes of two inputs within 50 ms
    q, qd, qdd = (np.array(v) for v in (s.state.q, s.state.qd, s.state.qdd))
    tau = arm.inverse_dynamics(q, qd, qdd)
    for i in range(arm.n):
        lp.wait_shown(f"tau{i + 1}", float(tau[i]), abs_=1e-6, timeout=30)


def test_every_preset_in_the_dropdown_and_a_slider_of_each_joint(device_page):
    lp = device_page
    lp.open_folder("Parameters", probe='label:has-text("Arm")')
    for name in (*Arm.presets()[1:], "rpr"):
        arm = Arm.preset(name)
        _choose(lp, "Arm", name)
        lp.wait_for(lambda arm=arm: lp.session.state.arm == arm, 20, f"the arm {name}")
        lp.session.wait_idle(30)
        hidden = lp.page.locator("label").filter(has_text=_slider_label(arm, 0))
        assert hidden.count() >= 1
        _move_each_joint(lp, arm)
        if name != "rpr":  # its masses are fields of the Parameters panel
            lp.input_for("m1 (link 1 mass) [kg]").wait_for(state="visible", timeout=15_000)
    assert lp.session.state.params == Arm.preset("rpr").rpr
    assert lp.errors == [], lp.errors
    assert lp.session.errors == [], lp.session.errors


def _apply(lp: Any, done: Callable[[], bool]) -> None:
    """Press Apply once the typed cells have reached the server (the browser sends a typed
    value and a click as two messages; a busy server may run the click's callback first, and
    a student would press again)."""
    for _ in range(3):
        lp.page.wait_for_timeout(400)
        lp.button("Apply").click()
        try:
            lp.wait_for(done, 8, "Apply to take effect")
            return
        except AssertionError:
            continue
    raise AssertionError("Apply did not take the typed table")


def test_a_bad_dh_cell_keeps_the_arm_and_a_good_one_applies(device_page):
    lp = device_page
    s = lp.session
    lp.open_folder("Parameters", probe='label:has-text("Arm")')
    _choose(lp, "Arm", "planar-rr")
    lp.wait_for(lambda: s.state.arm == Arm.preset("planar-rr"), 20, "planar-rr")
    lp.open_folder("Edit the DH table", probe='label:has-text("Type 1")')
    lp.open_folder("Joint 2", probe='label:has-text("Mass 2")')
    before = s.state.arm
    lp.type_into("Mass 2 [kg]", "-3")
    msg = lp.page.locator("[data-dh-error]").first
    _apply(lp, msg.is_visible)
    assert "links[1].mass" in msg.inner_text() and "previous arm is kept" in msg.inner_text()
    assert s.state.arm == before
    lp.type_into("Mass 2 [kg]", "0.9")
    lp.page.wait_for_timeout(100)
    lp.type_into("a1 [m]", "0.45")
    _apply(lp, lambda: s.state.arm.links[1].mass == 0.9 and s.state.arm.joints[0].a == 0.45)
    arm = s.state.arm
    assert arm.name == "planar-rr (edited)"
    lp.page.locator("[data-dh-error]").first.wait_for(state="detached", timeout=15_000)
    lp.wait_shown("d22", float(arm.inertia_matrix(np.array(s.state.q))[1, 1]), timeout=30)
    select = lp.page.locator(f'input[id="{lp.label_for("Arm")}"]')
    lp.wait_for(lambda: select.input_value() == "custom: planar-rr (edited)", 20,
                "the chooser to show the custom arm")
    assert lp.errors == [] and s.errors == []
