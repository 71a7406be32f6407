"""Classroom mode over viser's websocket protocol (no browser): roles, follow / detach /
re-attach, counts, robustness against a storm and against malformed input, and clean-up after a
disconnect in the middle of a simulation. The client is ``viser_client.ProtocolClient``."""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from viser_client import ProtocolClient

from app.classroom import LECTURER, STUDENT, CoalescingExecutor, hub_for
from app.panels.classroom import (
    ATTACH_LABEL,
    DETACH_LABEL,
    SIGN_IN_LABEL,
    START_LABEL,
    STOP_LABEL,
    TOKEN_LABEL,
)
from rpr_core import inverse_dynamics

TOKEN = "protocol-test-token-0123"
Q1 = "q₁ [rad]"
Q3 = "q₃ [rad]"


@pytest.fixture(scope="module")
def lab() -> Iterator[Any]:
    from app.server import LabServer, ServerConfig

    server = LabServer(ServerConfig(port=0, instructor_token=TOKEN)).start()
    try:
        yield server
    finally:
        server.stop()


class Tab:
    """A protocol client and its server-side session."""

    def __init__(self, lab: Any) -> None:
        before = {s.client_id for s in lab.sessions}
        self.client = ProtocolClient(lab.url)
        deadline = time.monotonic() + 30
        self.session: Any = None
        while self.session is None and time.monotonic() < deadline:
            new = [s for s in lab.sessions if s.client_id not in before and s.ready
                   and hasattr(s, "classroom_panel")]
            self.session = new[0] if new else None
            time.sleep(0.02)
        assert self.session is not None, "no session for the protocol client"
        self.client.find(TOKEN_LABEL)
        self.session.wait_idle()

    def sign_in(self, token: str) -> None:
        c = self.client
        c.set_value(c.find(TOKEN_LABEL), token)
        time.sleep(0.05)
        c.click(c.find(SIGN_IN_LABEL))

    def slider(self, label: str, value: float) -> None:
        self.client.set_value(self.client.find(label), float(value))

    def close(self) -> None:
        self.client.close()


@pytest.fixture
def tabs(lab: Any) -> Iterator[Any]:
    opened: list[Tab] = []

    def open_tab() -> Tab:
        t = Tab(lab)
        opened.append(t)
        return t

    yield open_tab
    for t in opened:
        t.close()
    deadline = time.monotonic() + 10
    while lab.sessions and time.monotonic() < deadline:
        time.sleep(0.02)


def wait_until(pred: Any, timeout: float = 10.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


def lecturer(tabs: Any) -> Tab:
    t = tabs()
    t.sign_in(TOKEN)
    t.client.find(START_LABEL)
    return t


# --- roles --------------------------------------------------------------------------------
def test_a_wrong_token_is_refused_inline(lab: Any, tabs: Any) -> None:
    t = tabs()
    t.sign_in("not-the-token")
    t.client.wait_for(lambda: t.client.html_containing("not the lecturer"), 10,
                      "the refusal message")
    assert hub_for(lab).role(t.session) == STUDENT
    assert START_LABEL not in t.client.by_label or not t.client.by_label[START_LABEL]
    tok = t.client.find(TOKEN_LABEL)
    t.client.wait_for(lambda: t.client.component(tok).value == "", 10, "the field to be cleared")


def test_the_right_token_makes_the_lecturer(lab: Any, tabs: Any) -> None:
    t = lecturer(tabs)
    assert hub_for(lab).role(t.session) == LECTURER
    tok = t.client.find(TOKEN_LABEL)  # the token is never left on screen
    t.client.wait_for(lambda: t.client.component(tok).value == "", 10, "the field to be cleared")


def test_students_cannot_reach_lecturer_actions(lab: Any, tabs: Any) -> None:
    hub = hub_for(lab)
    lec, stu = lecturer(tabs), tabs()
    start_uuid = lec.client.find(START_LABEL)
    # The student's tab has no such control ...
    assert all(START_LABEL not in c.label for c in stu.client.components.values())
    # ... and sending the lecturer's button id from the student's socket does nothing.
    stu.client.click(start_uuid)
    time.sleep(0.3)
    assert not hub.broadcasting
    # The server checks the role on every lecturer action.
    with pytest.raises(PermissionError):
        hub.start_broadcast(stu.session)
    with pytest.raises(PermissionError):
        hub.push_now(stu.session)
    lec.client.click(start_uuid)
    wait_until(lambda: hub.broadcasting, what="the lecturer's broadcast")
    with pytest.raises(PermissionError):
        hub.stop_broadcast(stu.session)
    assert hub.broadcaster() is lec.session


# --- follow, detach, re-attach ------------------------------------------------------------
def test_follow_detach_reattach(lab: Any, tabs: Any) -> None:
    hub = hub_for(lab)
    lec, stu = lecturer(tabs), tabs()
    lec.client.click(lec.client.find(START_LABEL))
    wait_until(lambda: hub.broadcasting)
    lec.client.find(STOP_LABEL)  # the button says what it does now
    lec.slider(Q1, 0.5)
    wait_until(lambda: stu.session.state.q[0] == 0.5, what="the student to follow q1")
    # What the student's page is sent: its own slider moves, and its numbers are the
    # lecturer's (tau1 = inverse dynamics at the lecturer's state, computed here).
    q1_uuid = stu.client.find(Q1)
    stu.client.wait_for(lambda: stu.client.component(q1_uuid).value == 0.5, 10, "q1 slider")
    st = lec.session.state
    tau = inverse_dynamics(np.array(st.q), np.array(st.qd), np.array(st.qdd), st.params)
    stu.client.wait_for(lambda: stu.client.live_value("tau1") is not None and
                        abs(stu.client.live_value("tau1") - tau[0]) <= 1e-9 * max(1, abs(tau[0])),
                        10, "the student's tau1 to be the lecturer's")
    stu.client.wait_for(lambda: stu.client.html_containing('data-classroom-mode="following"'))
    # Detach: the lecturer moves on, the student stays.
    stu.client.click(stu.client.find(DETACH_LABEL))
    wait_until(lambda: not hub.attached(stu.session))
    lec.slider(Q1, -0.25)
    wait_until(lambda: lec.session.state.q[0] == -0.25)
    time.sleep(0.3)
    assert stu.session.state.q[0] == 0.5
    stu.client.wait_for(lambda: stu.client.html_containing('data-classroom-mode="detached"'))
    # Re-attach with one click: the lecturer's current state at once.
    stu.client.click(stu.client.find(ATTACH_LABEL))
    wait_until(lambda: stu.session.state.q[0] == -0.25, 5, "the lecturer's state on re-attach")


def test_a_following_student_who_moves_a_slider_explores_alone(lab: Any, tabs: Any) -> None:
    hub = hub_for(lab)
    lec, stu = lecturer(tabs), tabs()
    lec.client.click(lec.client.find(START_LABEL))
    # (the status says "following" once the first push is done)
    stu.client.wait_for(lambda: stu.client.html_containing('data-classroom-mode="following"'))
    assert hub.following(stu.session)
    stu.session.wait_idle()
    stu.slider(Q3, 1.0)
    wait_until(lambda: not hub.attached(stu.session), what="the student to detach")
    lec.slider(Q3, -1.0)
    wait_until(lambda: lec.session.state.q[2] == -1.0)
    time.sleep(0.3)
    assert stu.session.state.q[2] == 1.0


def test_the_lecturer_sees_how_many_students_follow(lab: Any, tabs: Any) -> None:
    lec = lecturer(tabs)
    a, b, c = tabs(), tabs(), tabs()

    def shown() -> tuple[int, int] | None:
        import re

        html = lec.client.html_containing("data-classroom-students")
        if not html:
            return None
        m = re.search(r'data-classroom-students="(\d+)" data-classroom-following="(\d+)"', html[0])
        return (int(m.group(1)), int(m.group(2))) if m else None

    lec.client.wait_for(lambda: shown() == (3, 3), 10, "3 connected, 3 following")
    b.client.click(b.client.find(DETACH_LABEL))
    lec.client.wait_for(lambda: shown() == (3, 2), 10, "3 connected, 2 following")
    c.close()
    lec.client.wait_for(lambda: shown() == (2, 2 - 1), 10, "2 connected, 1 following")
    assert a.session is not None


# --- robustness ---------------------------------------------------------------------------
def _display_latency(tab: Tab, value: float) -> float:
    """Seconds from moving q1 to the tab being sent the new tau1 (computed independently)."""
    st = tab.session.state.replace(q=(value, *tab.session.state.q[1:]))
    want = float(inverse_dynamics(np.array(st.q), np.array(st.qd), np.array(st.qdd),
                                  st.params)[0])
    t0 = time.perf_counter()
    tab.slider(Q1, value)
    tab.client.wait_for(lambda: (v := tab.client.live_value("tau1")) is not None
                        and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 20, "tau1")
    return time.perf_counter() - t0


def test_a_storm_from_one_client_does_not_starve_another(lab: Any, tabs: Any) -> None:
    from viser.infra import _infra

    from app.classroom import fair_message_consumer

    assert isinstance(lab.viser._thread_executor, CoalescingExecutor)  # LabServer installs both
    assert _infra._message_consumer is fair_message_consumer
    calm, storm = tabs(), tabs()
    quiet = [_display_latency(calm, v) for v in (0.1, 0.2, 0.3)]
    stop = threading.Event()
    sent = [0]

    def hammer() -> None:
        uid = storm.client.find(Q1)
        k = 0
        while not stop.is_set() and k < 20_000:  # ~2000 updates/s: 100x a browser's rate
            storm.client.set_value(uid, round(-3.0 + (k % 600) * 0.01, 2))
            k += 1
            time.sleep(0.0005)
        sent[0] = k

    th = threading.Thread(target=hammer)
    th.start()
    try:
        time.sleep(0.2)
        busy = [_display_latency(calm, v) for v in (0.4, 0.5, 0.6)]
    finally:
        stop.set()
        th.join()
    # The storm coalesced: the stormy tab ends showing the last value it sent.
    last = round(-3.0 + ((sent[0] - 1) % 600) * 0.01, 2)
    wait_until(lambda: storm.session.state.q[0] == last, 20, "the storm's last value")
    storm.session.wait_idle(20)
    assert storm.session.last_snapshot.state.q[0] == last
    assert sent[0] > 100
    assert max(busy) < max(1.5, 10 * max(quiet)), (quiet, busy)


def test_malformed_input_is_refused_and_the_server_goes_on(lab: Any, tabs: Any) -> None:
    bad, good = tabs(), tabs()
    c = bad.client
    tok = c.find(TOKEN_LABEL)
    c.set_value(tok, "../../../../etc/passwd")
    c.click(c.find(SIGN_IN_LABEL))
    c.set_value(tok, "__import__('os').system('touch /tmp/pwned-rpr')")
    c.click(c.find(SIGN_IN_LABEL))
    c.set_value(c.find(Q1), 1e300)  # beyond the slider, finite
    c.set_value(c.find("q₂ [m]"), 99.0)  # outside the stroke
    c.send({"type": "GuiUpdateMessage", "uuid": "no-such-uuid", "updates": {"value": 1}})
    time.sleep(0.3)
    assert hub_for(lab).role(bad.session) == STUDENT
    assert bad.session.state.params.q2_min <= bad.session.state.q[1] <= \
        bad.session.state.params.q2_max
    import os

    assert not os.path.exists("/tmp/pwned-rpr")
    assert _display_latency(good, 0.7) < 5.0  # the others are still served


def _own_threads() -> list[str]:
    """Threads other than viser's callback pool (its idle workers stay, at most 32, reused)."""
    return sorted(t.name for t in threading.enumerate()
                  if not t.name.startswith("ThreadPoolExecutor"))


def test_disconnect_mid_simulation_leaves_nothing_behind(lab: Any, tabs: Any) -> None:
    import weakref

    hub = hub_for(lab)
    time.sleep(0.5)
    gc.collect()
    base_threads = _own_threads()
    base_sessions = len(lab.sessions)
    base_members = hub.session_count
    lec = lecturer(tabs)
    students = [tabs() for _ in range(3)]
    lec.client.click(lec.client.find(START_LABEL))
    wait_until(lambda: hub.broadcasting)
    for t in students[:2]:  # two explore alone; the third follows the lecturer's simulation
        t.client.click(t.client.find(DETACH_LABEL))
    wait_until(lambda: hub.counts() == (3, 1), what="two detached students")
    for t in (lec, *students[:2]):
        t.session.start_simulation({"source": "free"})
    wait_until(lambda: all(t.session.simulating for t in (lec, *students[:2])),
               what="three simulations")
    assert {t.name for t in threading.enumerate()} >= {"classroom-hub"}
    assert len([n for n in _own_threads() if n.startswith("session-")]) >= 4
    time.sleep(0.5)
    refs = [weakref.ref(t.session) for t in (lec, *students)]
    for t in (lec, *students):
        t.close()
        t.session = None
    wait_until(lambda: len(lab.sessions) == base_sessions, 10, "the sessions to go")
    wait_until(lambda: hub.session_count == base_members, 10, "the hub to forget them")
    wait_until(lambda: not hub.thread_alive, 10, "the hub thread to stop")
    wait_until(lambda: _own_threads() == base_threads, 15,
               f"threads back to {base_threads} (now {_own_threads()})")
    assert not hub.broadcasting
    # Nothing keeps the closed sessions (and their simulators, scenes, panels) alive.
    del t
    for _ in range(3):
        gc.collect()
        time.sleep(0.1)
    alive = [r() for r in refs if r() is not None]
    assert not alive, [type(r).__name__ for a in alive for r in gc.get_referrers(a)]
