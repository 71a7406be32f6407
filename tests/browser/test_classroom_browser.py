"""Classroom mode in headless Chromium: the lecturer's link signs in (and leaves the address
bar), a wrong token is refused inline, students have no lecturer controls, follow / detach /
re-attach, and the lecturer's counts and join QR code."""

from __future__ import annotations

import re

import numpy as np
import pytest

import rpr_core
from app.classroom.hub import hub_for
from app.panels.classroom import (
    ATTACH_LABEL,
    DETACH_LABEL,
    SIGN_IN_LABEL,
    START_LABEL,
    STOP_LABEL,
    TOKEN_LABEL,
)

P = rpr_core.RPRParams()
Q3 = "q₃ [rad]"


def mode_of(lp) -> str | None:
    loc = lp.page.locator("[data-classroom-mode]")
    return loc.first.get_attribute("data-classroom-mode") if loc.count() else None


def counts_of(lp) -> tuple[int, int] | None:
    loc = lp.page.locator("[data-classroom-students]")
    if not loc.count():
        return None
    el = loc.first
    return (int(el.get_attribute("data-classroom-students")),
            int(el.get_attribute("data-classroom-following")))


@pytest.mark.browser
def test_classroom_follow_me(new_lab_page, lab_server, artifacts_dir):
    hub = hub_for(lab_server)
    lec = new_lab_page(f"token={hub.token}")
    lec.wait_for(lambda: lec.button(START_LABEL).is_visible(), 30, "the lecturer's controls")
    assert hub.is_lecturer(lec.session)
    assert "token=" not in lec.page.url  # taken out of the address bar (projector!)
    assert hub.token not in lec.page.content()
    # The join URL and its QR code are on the lecturer's panel.
    join = lec.page.locator('[data-classroom="join-url"]').first.text_content()
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+/", str(join).strip())
    assert lec.page.locator('[data-classroom="qr"] svg').count() == 1

    stu = new_lab_page()
    other = new_lab_page()
    assert hub.role(stu.session) == "student"
    assert lec.page.get_by_role("button", name=START_LABEL).count() == 1
    assert stu.page.get_by_role("button", name=START_LABEL).count() == 0  # never created
    lec.wait_for(lambda: counts_of(lec) == (2, 2), 15, "2 students, 2 following")

    # A wrong token is refused, inline.
    other.open_folder("Lecturer sign-in")
    label = other.page.locator(f'label[for="{other.label_for(TOKEN_LABEL)}"]').first
    field = label.locator("xpath=ancestor::*[.//input][1]//input").first
    field.fill("not-the-token")
    other.page.wait_for_timeout(300)
    other.button(SIGN_IN_LABEL).click()
    other.wait_for(lambda: other.page.get_by_text("not the lecturer's token").count() > 0, 15,
                   "the refusal")
    assert hub.role(other.session) == "student"

    # Follow me: the student's arm and numbers move with the lecturer's.
    assert mode_of(stu) == "waiting"
    lec.button(START_LABEL).click()
    lec.wait_for(lambda: lec.button(STOP_LABEL).is_visible(), 15, "the stop button")
    stu.wait_for(lambda: mode_of(stu) == "following", 15, "following")
    lec.press_slider(Q3, "ArrowRight", 8, delay_ms=60)
    q = np.array([0.0, 0.0, 0.08])
    d12 = float(rpr_core.inertia_matrix(q, P)[0, 1])
    lec.wait_shown("d12", d12)
    stu.wait_shown("d12", d12, timeout=20)
    stu.wait_for(lambda: float(stu.slider_thumb(Q3).get_attribute("aria-valuenow")) == 0.08,
                 15, "the student's q3 slider")

    # Detach: the lecturer moves on, the student explores alone.
    other.button(DETACH_LABEL).click()
    lec.wait_for(lambda: counts_of(lec) == (2, 1), 15, "2 students, 1 following")
    stu.button(DETACH_LABEL).click()
    stu.wait_for(lambda: mode_of(stu) == "detached", 15, "detached")
    lec.press_slider(Q3, "ArrowRight", 4, delay_ms=60)
    d12_new = float(rpr_core.inertia_matrix(np.array([0.0, 0.0, 0.12]), P)[0, 1])
    lec.wait_shown("d12", d12_new)
    stu.page.wait_for_timeout(500)
    assert stu.session.state.q[2] == pytest.approx(0.08)
    assert stu.read("d12") == pytest.approx(d12, rel=6e-4)
    # Re-attach with one click: the lecturer's current state at once.
    stu.button(ATTACH_LABEL).click()
    stu.wait_shown("d12", d12_new, timeout=20)
    lec.wait_for(lambda: counts_of(lec) == (2, 1), 15, "counts after re-attach")

    lec.page.screenshot(path=str(artifacts_dir / "classroom-lecturer.png"))
    stu.page.screenshot(path=str(artifacts_dir / "classroom-student.png"))
    assert lec.errors == [] and stu.errors == [] and other.errors == []


def _next_session(lab_server, old_ids: set[int], timeout: float = 90.0):
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        new = [s for s in lab_server.sessions if s.client_id not in old_ids and s.ready]
        if new:
            return new[0]
        time.sleep(0.05)
    raise AssertionError("no new session after the reconnect")


@pytest.mark.browser
def test_a_lecturer_who_reloads_or_reconnects_is_signed_in_again(new_lab_page, lab_server):
    from app.panels.classroom import RESUME_KEY

    hub = hub_for(lab_server)
    lec = new_lab_page(f"token={hub.token}")
    lec.wait_for(lambda: lec.button(START_LABEL).is_visible(), 30, "the lecturer's controls")
    assert "token=" not in lec.page.url
    stored = lec.page.evaluate(
        "k => Object.keys(localStorage).filter(x => x.endsWith(k)).map(x => localStorage[x])",
        RESUME_KEY)
    assert stored == [hub.resume_secret]  # the per-run credential, not the token
    assert hub.token not in str(lec.page.evaluate("JSON.stringify(localStorage)"))

    # Reload: the address has no token any more, yet the new tab is the lecturer's.
    seen = {s.client_id for s in lab_server.sessions}
    lec.page.reload()
    again = _next_session(lab_server, seen)
    lec.wait_for(lambda: hub.is_lecturer(again), 30, "the reloaded tab to sign in again")
    lec.wait_for(lambda: lec.button(START_LABEL).is_visible(), 30, "the controls again")
    assert "token=" not in lec.page.url
    signin = lec.page.get_by_text("Lecturer sign-in", exact=True)  # the form is hidden
    lec.wait_for(lambda: signin.count() == 0 or not signin.first.is_visible(), 15,
                 "the sign-in form to go")

    # A dropped connection (Wi-Fi): viser's client reconnects on its own, as the lecturer.
    seen = {s.client_id for s in lab_server.sessions}
    lab_server.viser._websock_server.disconnect_all_clients()
    back = _next_session(lab_server, seen)
    lec.wait_for(lambda: hub.is_lecturer(back), 30, "the reconnected tab to sign in again")
    lec.wait_for(lambda: lec.button(START_LABEL).is_visible(), 30, "the controls after the drop")
    assert lec.errors == []
