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
from lock_holder import held_elsewhere
from viser_client import ProtocolClient

from app.classroom.hub import LECTURER, STUDENT, hub_for
from app.panels.classroom import (
    ATTACH_LABEL,
    DETACH_LABEL,
    SIGN_IN_LABEL,
    START_LABEL,
    STOP_LABEL,
    TOKEN_LABEL,
)
from app.tab import CLASSROOM
from app.viser_compat import CoalescingExecutor
from rpr_core import inverse_dynamics

TOKEN = "protocol-test-token-0123"
Q1 = "q₁ [rad]"
Q3 = "q₃ [rad]"


@pytest.fixture(scope="module")
def lab() -> Iterator[Any]:
    from app.config import ServerConfig
    from app.server import LabServer

    server = LabServer(ServerConfig(port=0, instructor_token=TOKEN)).start()
    try:
        yield server
    finally:
        server.stop()


class Tab:
    """A protocol client and its server-side session (``storage``: its browser's localStorage)."""

    def __init__(self, lab: Any, storage: dict[str, str] | None = None) -> None:
        before = {s.client_id for s in lab.sessions}
        self.client = ProtocolClient(lab.url, storage=storage)
        deadline = time.monotonic() + 30
        self.session: Any = None
        while self.session is None and time.monotonic() < deadline:
            new = [s for s in lab.sessions if s.client_id not in before and s.ready
                   and s.registry.get(CLASSROOM) is not None]
            self.session = new[0] if new else None
            time.sleep(0.02)
        assert self.session is not None, "no session for the protocol client"
        self.client.find(TOKEN_LABEL)
        self.session.wait_idle(60)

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

    def open_tab(storage: dict[str, str] | None = None) -> Tab:
        t = Tab(lab, storage)
        opened.append(t)
        return t

    yield open_tab
    for t in opened:
        t.close()
    deadline = time.monotonic() + 10
    while lab.sessions and time.monotonic() < deadline:
        time.sleep(0.02)


def wait_until(pred: Any, timeout: float = 30.0, what: str = "condition") -> None:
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
    t.client.wait_for(lambda: t.client.html_containing("not the lecturer"), 60,
                      "the refusal message")
    assert hub_for(lab).role(t.session) == STUDENT
    assert START_LABEL not in t.client.by_label or not t.client.by_label[START_LABEL]
    tok = t.client.find(TOKEN_LABEL)
    t.client.wait_for(lambda: t.client.component(tok).value == "", 60, "the field to be cleared")


def test_the_right_token_makes_the_lecturer(lab: Any, tabs: Any) -> None:
    t = lecturer(tabs)
    assert hub_for(lab).role(t.session) == LECTURER
    tok = t.client.find(TOKEN_LABEL)  # the token is never left on screen
    t.client.wait_for(lambda: t.client.component(tok).value == "", 60, "the field to be cleared")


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
    stu.client.wait_for(lambda: stu.client.component(q1_uuid).value == 0.5, 60, "q1 slider")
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
    wait_until(lambda: stu.session.state.q[0] == -0.25, 60, "the lecturer's state on re-attach")


def test_a_following_student_who_moves_a_slider_explores_alone(lab: Any, tabs: Any) -> None:
    hub = hub_for(lab)
    lec, stu = lecturer(tabs), tabs()
    lec.client.click(lec.client.find(START_LABEL))
    # (the status says "following" once the first push is done)
    stu.client.wait_for(lambda: stu.client.html_containing('data-classroom-mode="following"'))
    assert hub.following(stu.session)
    stu.session.wait_idle(60)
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

    lec.client.wait_for(lambda: shown() == (3, 3), 60, "3 connected, 3 following")
    b.client.click(b.client.find(DETACH_LABEL))
    lec.client.wait_for(lambda: shown() == (3, 2), 60, "3 connected, 2 following")
    c.close()
    lec.client.wait_for(lambda: shown() == (2, 2 - 1), 60, "2 connected, 1 following")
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
                        and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 60, "tau1")
    return time.perf_counter() - t0


def test_a_storm_from_one_client_does_not_starve_another(lab: Any, tabs: Any) -> None:
    """While one tab sends slider updates as fast as it can, another tab's moves are all served
    (each within a generous limit), and the stormy tab ends on the last value it sent. How fast
    the calm tab is served meanwhile is measured by bench/bench_storm.py, not asserted here."""
    from viser.infra import _infra

    from app.viser_compat import fair_message_consumer

    assert isinstance(lab.viser._thread_executor, CoalescingExecutor)  # LabServer installs both
    assert _infra._message_consumer is fair_message_consumer
    calm, storm = tabs(), tabs()
    stop = threading.Event()
    storming = threading.Event()
    sent = [0]

    def hammer() -> None:
        uid = storm.client.find(Q1)
        k = 0
        deadline = time.monotonic() + 120  # bounded even if the calm tab's waits hang
        while not stop.is_set() and time.monotonic() < deadline:
            storm.client.set_value(uid, round(-3.0 + (k % 600) * 0.01, 2))  # ~100x a browser
            k += 1
            if k == 50:
                storming.set()
            time.sleep(0.0005)
        sent[0] = k

    th = threading.Thread(target=hammer)
    th.start()
    try:
        assert storming.wait(60), "the storm did not start"
        for v in (0.4, 0.5, 0.6):  # each move reaches the calm tab's numbers during the storm
            _display_latency(calm, v)
        assert th.is_alive(), "the storm ended before the calm tab was served"
    finally:
        stop.set()
        th.join()
    # The storm coalesced: the stormy tab ends showing the last value it sent.
    last = round(-3.0 + ((sent[0] - 1) % 600) * 0.01, 2)
    wait_until(lambda: storm.session.state.q[0] == last, 60, "the storm's last value")
    storm.session.wait_idle(60)
    assert storm.session.last_snapshot.state.q[0] == last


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
    _display_latency(good, 0.7)  # the others are still served (within its generous limit)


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
    wait_until(lambda: len(lab.sessions) == base_sessions, 60, "the sessions to go")
    wait_until(lambda: hub.session_count == base_members, 60, "the hub to forget them")
    wait_until(lambda: not hub.thread_alive, 60, "the hub thread to stop")
    wait_until(lambda: _own_threads() == base_threads, 60,
               f"threads back to {base_threads} (now {_own_threads()})")
    assert not hub.broadcasting
    # Nothing keeps the closed sessions (and their simulators, scenes, panels) alive.
    del t
    for _ in range(3):
        gc.collect()
        time.sleep(0.1)
    alive = [r() for r in refs if r() is not None]
    assert not alive, [type(r).__name__ for a in alive for r in gc.get_referrers(a)]


# --- no tab can stall another -------------------------------------------------------------
def test_the_hub_sees_each_tabs_address(lab: Any, tabs: Any) -> None:
    """app.viser_compat.client_address reads viser 1.1.1 internals: a real connection's peer."""
    from app.viser_compat import client_address

    t = tabs()
    assert client_address(t.session.client) == "127.0.0.1"
    assert client_address(object()) is None


def test_a_follower_whose_lock_is_held_stalls_neither_the_hub_nor_sign_in(lab: Any,
                                                                          tabs: Any) -> None:
    hub = hub_for(lab)
    lec, stuck, free = lecturer(tabs), tabs(), tabs()
    lec.client.click(lec.client.find(START_LABEL))
    wait_until(lambda: hub.broadcasting and hub.following(free.session), what="the broadcast")
    # another thread keeps the stuck student's session busy
    with held_elsewhere(lambda: stuck.session.tab_state.lock):
        lec.slider(Q1, 0.4)
        wait_until(lambda: free.session.state.q[0] == 0.4, 60, "the free student to follow")
        q1 = free.client.find(Q1)
        free.client.wait_for(lambda: free.client.component(q1).value == 0.4, 60, "its slider")
        late = tabs()  # a tab joins and signs in meanwhile
        late.sign_in(TOKEN)
        late.client.find(START_LABEL, timeout=20)
        assert hub.role(late.session) == LECTURER
        assert stuck.session.tab_state._state.q[0] == 0.0  # (.state would wait for the lock)
    wait_until(lambda: stuck.session.state.q[0] == 0.4, 60, "the stuck student to catch up")
    assert hub.following(stuck.session)


# --- nothing lost -------------------------------------------------------------------------
M1 = "m₁ (link 1 mass) [kg]"
M2 = "m₂ (link 2 mass) [kg]"


def test_two_parameter_fields_edited_at_once_both_keep_their_change(lab: Any, tabs: Any) -> None:
    t = tabs()
    c = t.client
    m1, m2 = c.find(M1), c.find(M2)
    for k in range(1, 16):
        a, b = 1.0 + 0.1 * k, 2.0 + 0.1 * k
        c.set_value(m1, a)  # two inputs, back to back: their callbacks run at once
        c.set_value(m2, b)
        wait_until(lambda a=a, b=b: (t.session.state.params.m1, t.session.state.params.m2)
                   == (a, b), 60, f"both changes of round {k}")


def test_a_push_and_a_students_edit_never_lose_the_edit(lab: Any, tabs: Any) -> None:
    hub = hub_for(lab)
    lec = lecturer(tabs)
    lec.client.click(lec.client.find(START_LABEL))
    wait_until(lambda: hub.broadcasting)
    stop = threading.Event()

    def lecturer_moves() -> None:
        uid = lec.client.find(Q1)
        k = 0
        while not stop.is_set():
            k += 1
            lec.client.set_value(uid, round(0.01 * (k % 200), 2))
            time.sleep(0.01)

    th = threading.Thread(target=lecturer_moves)
    th.start()
    try:
        for n in range(4):
            stu = tabs()
            wait_until(lambda stu=stu: hub.following(stu.session)
                       and stu.session.state.q[0] != 0.0, 60, "the student to follow")
            mine = round(0.5 + 0.1 * n, 2)
            stu.slider(Q3, mine)  # the student's own edit, while pushes keep coming
            wait_until(lambda stu=stu: not hub.attached(stu.session), 60, "the take-over")
            time.sleep(0.3)
            assert stu.session.state.q[2] == mine  # kept, never overwritten
            stu.close()
    finally:
        stop.set()
        th.join(10)


# --- nothing left behind ------------------------------------------------------------------
def test_a_tab_that_leaves_while_its_panels_are_built_leaves_nothing(lab: Any,
                                                                    tabs: Any) -> None:
    hub = hub_for(lab)
    lec = lecturer(tabs)
    lec.client.click(lec.client.find(START_LABEL))
    wait_until(lambda: hub.broadcasting)
    base_members, base_counts = hub.session_count, hub.counts()
    built: list[Any] = []
    entered, release = threading.Event(), threading.Event()

    def slow_hook(session: Any) -> None:  # the last step of building the tab's session
        built.append(session)
        entered.set()
        release.wait(30)

    lab.on_session(slow_hook)
    try:
        ghost = ProtocolClient(lab.url)
        assert entered.wait(30)
        session = built[0]
        assert hub.session_count == base_members + 1  # registered with the hub already
        ghost.close()
        wait_until(lambda: lab.session(session.client_id) is None, 60, "the disconnect")
    finally:
        release.set()
        lab._session_hooks.remove(slow_hook)
    wait_until(lambda: hub.session_count == base_members, 60, "the hub to forget the tab")
    assert hub.counts() == base_counts
    loop = session.render_loop
    wait_until(lambda: loop.thread is None or not loop.thread.is_alive(), 60, "no update thread")
    assert all(s is not session for s in lab.sessions)
    n = hub.push_count
    lec.slider(Q1, 0.3)  # the next pushes go to nobody gone
    wait_until(lambda: hub.push_count > n, 60, "a push")
    assert session.state.q[0] == 0.0


def test_sessions_have_a_cap_and_the_refused_tab_is_told_why() -> None:
    from app.config import ServerConfig
    from app.server import LabServer

    lab = LabServer(ServerConfig(port=0, max_sessions=2)).start()
    try:
        a, b = Tab(lab), Tab(lab)
        def session_threads() -> set[str]:
            return {t.name for t in threading.enumerate() if t.name.startswith("session-")}

        threads = session_threads()
        extra = ProtocolClient(lab.url)
        extra.wait_for(lambda: extra.html_containing("The lab is full"), 60, "the refusal")
        assert "2 tabs" in extra.html_containing("data-lab-full")[0]
        assert len(lab.sessions) == 2 and lab.refused_count == 1
        assert not extra.by_label.get(TOKEN_LABEL)  # no lab in that tab
        assert session_threads() == threads  # no update thread (nor scene, nor panels)
        extra.close()
        wait_until(lambda: lab.refused_count == 0, 60, "the refused tab to be forgotten")
        a.close()
        wait_until(lambda: len(lab.sessions) == 1, 60, "a seat to free up")
        c = Tab(lab)  # a seat is free again
        assert len(lab.sessions) == 2
        b.close()
        c.close()
    finally:
        lab.stop()


# --- the lecturer's token -----------------------------------------------------------------
def test_the_attempt_cap_holds_across_reconnects() -> None:
    from app.classroom.hub import MAX_SIGN_IN_ATTEMPTS
    from app.config import ServerConfig
    from app.server import LabServer

    lab = LabServer(ServerConfig(port=0, instructor_token=TOKEN)).start()
    try:
        t = Tab(lab)
        tok = t.client.find(TOKEN_LABEL)
        for k in range(MAX_SIGN_IN_ATTEMPTS):
            t.sign_in(f"guess-number-{k}")
            t.client.wait_for(lambda: t.client.component(tok).value == "", 60, "the attempt")
        t.close()  # reload: a new connection from the same device
        again = Tab(lab)
        again.sign_in(TOKEN)  # even the right token waits now
        again.client.wait_for(lambda: again.client.html_containing("too many wrong tokens"),
                              10, "the lock-out message")
        assert hub_for(lab).role(again.session) == STUDENT
        assert not again.client.by_label.get(START_LABEL)
        again.close()
    finally:
        lab.stop()


def test_a_reconnecting_lecturer_is_signed_in_again(lab: Any, tabs: Any) -> None:
    from app.panels.classroom import RESUME_KEY

    hub = hub_for(lab)
    browser: dict[str, str] = {}  # one browser's localStorage, across its connections
    first = tabs(browser)
    first.sign_in(TOKEN)
    first.client.find(START_LABEL)
    first.client.wait_for(lambda: RESUME_KEY in browser, 60, "the stored sign-in")
    assert TOKEN not in browser.values()  # the token itself is not stored
    first.close()  # Wi-Fi drop or reload
    back = tabs(browser)
    back.client.find(START_LABEL, timeout=20)  # the lecturer's controls, no token typed
    assert hub.role(back.session) == LECTURER
    # A stale credential (an earlier run's) signs nobody in and is forgotten.
    stale = {RESUME_KEY: "an-earlier-runs-credential"}
    other = tabs(stale)
    other.client.wait_for(lambda: RESUME_KEY not in stale, 60, "the stale value to go")
    assert hub.role(other.session) == STUDENT
