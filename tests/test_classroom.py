"""app/classroom/: tokens, join URL and QR code, and the hub (roles, follow, detach, coalescing)
with stand-in sessions (no viser). Protocol-level tests against a real server are in
tests/protocol/, the browser test in tests/browser/test_classroom_browser.py."""

from __future__ import annotations

import contextlib
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import Any
from urllib.parse import parse_qs, urlsplit

import pytest
from lock_holder import held_elsewhere

from app import viser_compat
from app.classroom import hub as classroom
from app.classroom import lan, startup, tokens
from app.classroom.hub import LECTURER, MAX_SIGN_IN_ATTEMPTS, STUDENT, ClassroomHub
from app.classroom.lan import choose_lan_address, join_url, lecturer_url, qr_svg
from app.classroom.tokens import make_token, token_matches
from app.sim_history import SimHistory
from app.tab import LESSONS, PanelRegistry
from rpr_core import RPRParams
from rpr_core.lab_state import LabState

TOKEN = "correct-horse-battery-staple"


class FakeSession:
    """What the hub uses of ``app.session.Session``; ``render()`` plays the update thread."""

    _next = 0

    def __init__(self, state: LabState | None = None) -> None:
        FakeSession._next += 1
        self.client_id = FakeSession._next
        self._state = state or LabState()
        self._lock = threading.RLock()
        self.listeners: list[Any] = []
        self.notes: list[str] = []
        self.applied = 0
        self.simulating = False
        self.resets = 0
        self.cam: Any = None
        self.registry = PanelRegistry()

    @property
    def state(self) -> LabState:
        with self._lock:
            return self._state

    def apply(self, s: LabState) -> None:
        with self._lock:
            self._state = s
            self.applied += 1

    def set_state(self, *, q: Any = None, qd: Any = None, qdd: Any = None) -> None:
        with self._lock:
            ch = {k: tuple(v) for k, v in (("q", q), ("qd", qd), ("qdd", qdd)) if v is not None}
            self._state = self._state.replace(**ch)

    @contextlib.contextmanager
    def hold(self, *, wait: bool = True) -> Iterator[bool]:
        got = self._lock.acquire(blocking=wait)
        try:
            yield got
        finally:
            if got:
                self._lock.release()

    def add_listener(self, cb: Any) -> Any:
        self.listeners.append(cb)
        return lambda: self.listeners.remove(cb)

    def render(self) -> None:
        for cb in list(self.listeners):
            cb(self)

    def notify(self, title: str, body: str, **_: Any) -> None:
        self.notes.append(title)

    def camera(self) -> Any:
        return self.cam

    def reset_simulation(self) -> None:
        self.simulating = False
        self.resets += 1


def wait_until(pred: Any, timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.005)
    return bool(pred())


@pytest.fixture
def hub() -> Any:
    h = ClassroomHub(token=TOKEN)
    yield h
    h.close()


def lecturer_of(hub: ClassroomHub) -> FakeSession:
    s = FakeSession()
    hub.register(s)
    assert hub.sign_in(s, TOKEN)
    return s


# --- token --------------------------------------------------------------------------------
def test_made_tokens_are_random_and_url_safe() -> None:
    tokens = {make_token() for _ in range(50)}
    assert len(tokens) == 50
    for t in tokens:
        assert len(t) >= 20
        assert set(t) <= set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_")


def test_token_comparison_uses_compare_digest(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[bytes, bytes]] = []
    real = tokens.hmac.compare_digest

    def spy(a: bytes, b: bytes) -> bool:
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(tokens.hmac, "compare_digest", spy)
    assert token_matches(TOKEN, TOKEN)
    assert not token_matches(TOKEN, TOKEN[:-1] + "x")
    wrong = (TOKEN[:-1] + "x").encode()
    assert calls == [(TOKEN.encode(), TOKEN.encode()), (TOKEN.encode(), wrong)]


@pytest.mark.parametrize("given", [None, "", "   ", 42, TOKEN.upper(), TOKEN + "x", "x" * 10_000,
                                   ["x"]])
def test_wrong_tokens_are_refused(given: Any) -> None:
    assert not token_matches(TOKEN, given)


def test_hub_token_from_config_or_random() -> None:
    class Cfg:
        instructor_token = "from-the-command-line"

    class Srv:
        config = Cfg()

    assert ClassroomHub(Srv()).token == "from-the-command-line"
    a, b = ClassroomHub(), ClassroomHub()
    assert a.token != b.token and a.token_generated
    with pytest.raises(ValueError):
        ClassroomHub(token="  ")


# --- joining ------------------------------------------------------------------------------
def test_choose_lan_address_prefers_a_private_physical_interface() -> None:
    cands = [("lo", "127.0.0.1"), ("docker0", "172.17.0.1"), ("veth1", "10.1.0.1"),
             ("eth0", "192.168.10.7"), ("wlan0", "10.0.0.9")]
    assert choose_lan_address(cands) == "192.168.10.7"  # first physical private one
    # Reachable from other machines beats a container bridge; private beats public.
    assert choose_lan_address([("docker0", "172.17.0.1"), ("eth0", "8.8.4.4")]) == "8.8.4.4"
    assert choose_lan_address([("tun0", "8.8.4.4"), ("docker0", "172.17.0.1")]) == "172.17.0.1"
    assert choose_lan_address([("eth0", "169.254.3.3"), ("lo", "127.0.0.5")]) is None
    assert choose_lan_address([("eth0", "not an ip"), ("eth1", "::1")]) is None


def test_join_url_for_all_interfaces_uses_the_lan_address(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(lan, "interface_addresses",
                        lambda: [("lo", "127.0.0.1"), ("enp3s0", "192.168.1.23")])
    assert join_url("0.0.0.0", 8080) == "http://192.168.1.23:8080/"
    assert join_url("127.0.0.1", 8081) == "http://127.0.0.1:8081/"
    assert join_url("10.2.3.4", 9000) == "http://10.2.3.4:9000/"
    monkeypatch.setattr(lan, "interface_addresses", lambda: [("lo", "127.0.0.1")])
    monkeypatch.setattr(lan, "_hostname_addresses", lambda: [("hostname", "127.0.1.1")])
    assert join_url("0.0.0.0", 8080) == "http://127.0.0.1:8080/"  # nothing better: loopback


def test_interface_addresses_are_real_ipv4_addresses() -> None:
    import ipaddress

    addrs = lan.interface_addresses()
    for name, addr in addrs:
        assert name and ipaddress.ip_address(addr).version == 4
    if addrs:  # Linux: loopback is always there
        assert ("lo", "127.0.0.1") in addrs or any(a.startswith("127.") for _, a in addrs)


def test_lecturer_url_carries_the_token() -> None:
    tok = "a+b/c d&e"
    url = lecturer_url("http://localhost:8080/", tok)
    parts = urlsplit(url)
    assert parts.path == "/" and parse_qs(parts.query) == {"token": [tok]}


def test_qr_svg_is_an_svg_of_the_right_size() -> None:
    url = "http://192.168.1.23:8080/"
    svg = qr_svg(url, scale=4)
    root = ET.fromstring(svg)
    assert root.tag.endswith("svg")
    # A version-2 symbol (25 modules) holds a 25-byte URL at level M; quiet zone 4 modules.
    width = float(root.attrib["width"])
    assert width == 4 * (25 + 2 * 4)
    assert url in svg  # in the title, for screen readers
    assert qr_svg("http://10.0.0.1:8080/" + "x" * 80) != svg


def test_startup_lines() -> None:
    class Cfg:
        host = "127.0.0.1"
        instructor_token = "tok-1234567890"

    class Srv:
        config = Cfg()
        port = 8123
        url = "http://127.0.0.1:8123/"

        def on_session_closed(self, hook: Any) -> None:
            pass

    srv = Srv()
    text = "\n".join(startup.startup_lines(srv))
    assert "http://127.0.0.1:8123/?token=tok-1234567890" in text
    assert "Students:  http://127.0.0.1:8123/" in text and "--host 0.0.0.0" in text
    assert classroom.hub_for(srv) is classroom.hub_for(srv)


# --- roles --------------------------------------------------------------------------------
def test_everyone_starts_as_a_student(hub: ClassroomHub) -> None:
    s = FakeSession()
    hub.register(s)
    assert hub.role(s) == STUDENT and hub.attached(s)
    assert hub.counts() == (1, 1)


def test_wrong_token_is_refused_and_attempts_are_limited(hub: ClassroomHub) -> None:
    s = FakeSession()
    hub.register(s)
    for _ in range(MAX_SIGN_IN_ATTEMPTS):
        assert hub.sign_in(s, "guess") is False
        assert hub.role(s) == STUDENT
    with pytest.raises(PermissionError):
        hub.sign_in(s, TOKEN)  # locked out, even with the right token
    assert hub.role(s) == STUDENT


def test_right_token_makes_a_lecturer(hub: ClassroomHub) -> None:
    s = FakeSession()
    hub.register(s)
    assert hub.sign_in(s, TOKEN) and hub.role(s) == LECTURER
    assert hub.counts() == (0, 0)  # the lecturer is not counted as a student


def test_a_student_cannot_broadcast(hub: ClassroomHub) -> None:
    lec, stu, other = lecturer_of(hub), FakeSession(), FakeSession()
    hub.register(stu)
    hub.register(other)
    for action in (hub.start_broadcast, hub.stop_broadcast, hub.push_now):
        with pytest.raises(PermissionError):
            action(stu)
    assert not hub.broadcasting
    hub.start_broadcast(lec)
    with pytest.raises(PermissionError):
        hub.stop_broadcast(stu)
    assert hub.broadcaster() is lec
    with pytest.raises(PermissionError):
        hub.start_broadcast(FakeSession())  # not even registered


# --- follow, detach, re-attach ------------------------------------------------------------
def test_broadcast_pushes_state_params_and_view_but_not_the_students_display(
        hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    lec.apply(LabState(q=(0.3, 0.1, -0.2), qd=(1.0, 0.0, 0.5),
                       params=RPRParams().replace(m1=7.0),
                       view={"show_forces": False, "theme": "dark", "presentation": True}))
    stu = FakeSession(LabState(view={"theme": "light"}))
    hub.register(stu)
    hub.start_broadcast(lec)
    s = stu.state
    assert (s.q, s.qd, s.params.m1) == ((0.3, 0.1, -0.2), (1.0, 0.0, 0.5), 7.0)
    assert s.view["show_forces"] is False
    assert s.view["theme"] == "light" and s.view["presentation"] is False
    assert hub.following(stu)


def test_followers_see_the_lecturer_move_live_and_detached_ones_do_not(
        hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    a, b = FakeSession(), FakeSession()
    hub.register(a)
    hub.register(b)
    hub.detach(b)
    assert hub.counts() == (2, 1)
    hub.start_broadcast(lec)
    lec.set_state(q=(0.7, 0.0, 0.1))
    lec.render()  # the lecturer's display update tells the hub
    assert wait_until(lambda: a.state.q == (0.7, 0.0, 0.1))
    assert b.state.q == (0.0, 0.0, 0.0)
    hub.attach(b)  # one call, and b has the lecturer's state at once
    assert b.state.q == (0.7, 0.0, 0.1)
    assert hub.counts() == (2, 2)


def test_followers_get_the_lecturers_arm_even_at_the_same_joint_values(
        hub: ClassroomHub) -> None:
    from rpr_core import Arm

    lec = lecturer_of(hub)
    stu = FakeSession()
    hub.register(stu)
    hub.start_broadcast(lec)
    for name in ("planar-rrr", "cartesian-ppp", "rpr"):  # three joints, all at q = 0
        lec.apply(LabState(arm=Arm.preset(name)))
        lec.render()
        assert wait_until(lambda: stu.state.arm == Arm.preset(name)), name
        assert stu.state.q == lec.state.q and hub.following(stu)
    custom = Arm.preset("scara").replace(name="mine")
    lec.apply(LabState(arm=custom, q=(0.1, 0.2, 0.05, 0.3)))
    lec.render()
    assert wait_until(lambda: stu.state.arm == custom and stu.state.q == (0.1, 0.2, 0.05, 0.3))


def test_followers_plot_the_lecturers_simulation_history(hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    lec.history = SimHistory()  # type: ignore[attr-defined]
    a, b = FakeSession(), FakeSession()
    hub.register(a)
    hub.register(b)
    hub.detach(b)
    assert a.history_provider() is None  # type: ignore[attr-defined]  # no broadcast yet
    hub.start_broadcast(lec)
    assert a.history_provider() is None  # type: ignore[attr-defined]  # nothing simulated yet
    lec.history.append(0.0, (0.0, 0.0, 0.0), 0.0, 0.0, (0.9, 0.0, 0.0))  # type: ignore[attr-defined]
    assert a.history_provider() is lec.history  # type: ignore[attr-defined]
    assert b.history_provider() is None  # type: ignore[attr-defined]  # detached: its own
    assert lec.history_provider() is None  # type: ignore[attr-defined]
    hub.attach(b)
    assert b.history_provider() is lec.history  # type: ignore[attr-defined]
    hub.stop_broadcast(lec)
    assert a.history_provider() is None  # type: ignore[attr-defined]
    hub.unregister(a)
    assert a.history_provider is None  # type: ignore[attr-defined]


def test_a_following_student_who_changes_something_detaches(hub: ClassroomHub) -> None:
    lec, stu = lecturer_of(hub), FakeSession()
    hub.register(stu)
    hub.start_broadcast(lec)
    stu.render()  # a display update showing what the hub pushed: still following
    assert hub.following(stu)
    stu.set_state(q=(0.0, 0.0, 1.0))  # the student moves a slider
    stu.render()
    assert not hub.following(stu) and not hub.attached(stu)
    assert "Exploring on your own" in stu.notes
    lec.set_state(q=(0.5, 0.0, 0.0))
    lec.render()
    time.sleep(3 * hub.period)
    assert stu.state.q == (0.0, 0.0, 1.0)  # left alone


def test_pushes_coalesce_to_the_latest_state_at_a_bounded_rate(hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    followers = [FakeSession() for _ in range(5)]
    for f in followers:
        hub.register(f)
    hub.start_broadcast(lec)
    n0 = hub.push_count
    t0 = time.monotonic()
    for k in range(400):  # a storm of slider moves
        lec.set_state(q=(k * 1e-3, 0.0, 0.0))
        lec.render()
    final = (399e-3, 0.0, 0.0)
    assert wait_until(lambda: all(f.state.q == final for f in followers))
    elapsed = time.monotonic() - t0
    pushes = hub.push_count - n0
    assert pushes <= elapsed * classroom.PUSH_RATE + 2, (pushes, elapsed)
    assert pushes < 400


def test_a_simulating_student_is_stopped_before_following(hub: ClassroomHub) -> None:
    lec, stu = lecturer_of(hub), FakeSession()
    hub.register(stu)
    stu.simulating = True
    hub.start_broadcast(lec)
    assert stu.resets == 1 and not stu.simulating


def test_push_now_sends_the_camera(hub: ClassroomHub) -> None:
    from rpr_core.lab_state import Camera

    lec, stu = lecturer_of(hub), FakeSession()
    hub.register(stu)
    hub.start_broadcast(lec)
    lec.cam = Camera(position=(0.0, 0.5, 3.0), look_at=(0.0, 0.5, 0.0))
    hub.push_now(lec)
    assert stu.state.camera == lec.cam


def test_lesson_step_follows(hub: ClassroomHub) -> None:
    class Lesson:
        def __init__(self, name: str) -> None:
            self.name = name

    class LP:
        def __init__(self, lessons: list[Lesson]) -> None:
            self.lock = threading.RLock()
            self.lesson: Lesson | None = None
            self.index = 0
            self.lessons = lessons

        def position(self) -> tuple[Lesson | None, int]:
            return self.lesson, self.index

        def open(self, lesson: Lesson, index: int, *, apply: bool = True) -> None:
            assert apply is False  # the state comes from the lecturer, not the lesson
            self.lesson, self.index = lesson, index

        def close_lesson(self) -> None:
            self.lesson = None

    lessons = [Lesson("01-intro"), Lesson("02-inertia")]
    lec, stu = lecturer_of(hub), FakeSession()
    lec_lp, stu_lp = LP(lessons), LP([Lesson("01-intro"), Lesson("02-inertia")])
    lec.registry.add(LESSONS, lec_lp)  # type: ignore[arg-type]
    stu.registry.add(LESSONS, stu_lp)  # type: ignore[arg-type]
    hub.register(stu)
    lec_lp.lesson, lec_lp.index = lessons[1], 3
    hub.start_broadcast(lec)
    assert stu_lp.lesson is not None and stu_lp.lesson.name == "02-inertia"
    assert stu_lp.index == 3
    lec_lp.lesson = None
    lec.render()
    assert wait_until(lambda: stu_lp.lesson is None)


# --- leaving ------------------------------------------------------------------------------
def test_broadcaster_leaving_ends_the_broadcast_and_its_thread(hub: ClassroomHub) -> None:
    lec, stu = lecturer_of(hub), FakeSession()
    hub.register(stu)
    hub.start_broadcast(lec)
    assert hub.thread_alive
    hub.unregister(lec)
    assert not hub.broadcasting
    assert wait_until(lambda: not hub.thread_alive)
    assert "Lecturer left" in stu.notes
    assert lec.listeners == []


def test_unregister_forgets_the_tab_and_its_listener(hub: ClassroomHub) -> None:
    before = threading.active_count()
    tabs = [FakeSession() for _ in range(20)]
    for t in tabs:
        hub.register(t)
    assert hub.session_count == 20
    for t in tabs:
        hub.unregister(t)
        assert t.listeners == []
    assert hub.session_count == 0 and hub.counts() == (0, 0)
    assert threading.active_count() == before
    hub.unregister(tabs[0])  # twice is harmless


def test_watchers_hear_about_changes(hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    seen: list[tuple[int, int]] = []
    hub.watch(lec, lambda: seen.append(hub.counts()))
    stu = FakeSession()
    hub.register(stu)
    hub.detach(stu)
    hub.unregister(stu)
    assert seen == [(1, 1), (1, 0), (0, 0)]


def test_docstring_examples() -> None:
    import doctest

    results = [doctest.testmod(m) for m in (tokens, lan)]
    assert sum(r.attempted for r in results) >= 6 and not any(r.failed for r in results)


def test_coalescing_executor_runs_the_latest_value_without_overlap() -> None:
    from concurrent.futures import ThreadPoolExecutor

    import viser

    class Handle:
        value = 0

    h = Handle()
    seen: list[int] = []
    running = [0, 0]  # now, most at once

    def callback(event: Any) -> None:
        running[0] += 1
        running[1] = max(running[1], running[0])
        time.sleep(0.005)
        seen.append(event.target.value)
        running[0] -= 1

    other: list[int] = []
    with ThreadPoolExecutor(max_workers=8) as pool:
        ex = viser_compat.CoalescingExecutor(pool)
        for k in range(1, 301):
            h.value = k
            ex.submit(callback, viser.GuiEvent(None, 1, h))
            time.sleep(0.0002)
        ex.submit(other.append, 5)  # anything else goes straight through
        assert wait_until(lambda: ex.pending == 0)
    assert seen[-1] == 300  # the final value always arrives
    assert len(seen) < 300 and ex.coalesced >= 300 - len(seen)
    assert running[1] == 1  # runs for one input never overlap
    assert seen == sorted(seen) and other == [5]


def test_a_push_never_overwrites_a_students_fresh_change(hub: ClassroomHub) -> None:
    lec, stu = lecturer_of(hub), FakeSession()
    hub.register(stu)
    hub.start_broadcast(lec)
    stu.set_state(q=(0.0, 0.0, 1.0))  # the student moves a slider; no display update yet
    lec.set_state(q=(0.4, 0.0, 0.0))
    hub.push()  # the lecturer's next push comes first
    assert stu.state.q == (0.0, 0.0, 1.0) and not hub.attached(stu)
    assert "Exploring on your own" in stu.notes


# --- locks: the hub never waits for a follower --------------------------------------------
def test_a_busy_follower_does_not_hold_up_the_hub(hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    busy, free = FakeSession(), FakeSession()
    hub.register(busy)
    hub.register(free)
    hub.start_broadcast(lec)
    with held_elsewhere(lambda: busy._lock):  # e.g. a long solve under the follower's lock
        lec.set_state(q=(0.6, 0.0, 0.0))
        lec.render()
        assert wait_until(lambda: free.state.q == (0.6, 0.0, 0.0))  # the others are served
        other = FakeSession()
        hub.register(other)  # joining, signing in and counting need only the hub's lock
        assert hub.sign_in(other, TOKEN)
        assert hub.counts() == (2, 2)
        hub.push_now(lec)  # a lecturer's push returns too
        assert busy._state.q == (0.0, 0.0, 0.0)  # (not .state: that waits for the lock)
    # Once free, the busy follower is brought up to date by the hub's thread.
    assert wait_until(lambda: busy.state.q == (0.6, 0.0, 0.0))
    assert hub.following(busy)


class SlowReadFollower(FakeSession):
    """A follower whose state read by the hub's push dawdles (a busy machine): a student's edit
    can come in between the push's check and its write."""

    def __init__(self) -> None:
        super().__init__()
        self.slow = False
        self.in_push = threading.Event()

    @property
    def state(self) -> LabState:
        with self._lock:
            s = self._state
            if self.slow and threading.current_thread() is not threading.main_thread():
                self.slow = False
                self.in_push.set()
                time.sleep(0.2)
            return s


def test_a_students_edit_during_a_push_is_kept_and_detaches(hub: ClassroomHub) -> None:
    lec, stu = lecturer_of(hub), SlowReadFollower()
    hub.register(stu)
    hub.start_broadcast(lec)
    stu.render()
    assert hub.following(stu)
    lec.set_state(q=(0.5, 0.0, 0.0))
    stu.slow = True
    t = threading.Thread(target=hub.push)
    t.start()
    assert stu.in_push.wait(10)
    stu.set_state(q=(0.0, 0.0, 1.0))  # the student's own edit, while the push is under way
    t.join(10)
    stu.render()  # the student's display update
    assert stu.state.q == (0.0, 0.0, 1.0)  # never silently overwritten ...
    assert not hub.attached(stu)  # ... and they explore on their own from now on
    lec.set_state(q=(0.9, 0.0, 0.0))
    hub.push()
    assert stu.state.q == (0.0, 0.0, 1.0)


def test_push_and_edit_race_never_loses_the_edit(hub: ClassroomHub) -> None:
    lec = lecturer_of(hub)
    stop = threading.Event()

    def lecturer_moves() -> None:
        k = 0
        while not stop.is_set():
            k += 1
            lec.set_state(q=(1e-3 * (k % 500), 0.0, 0.0))
            lec.render()
            hub.push()

    th = threading.Thread(target=lecturer_moves)
    hub.start_broadcast(lec)
    th.start()
    try:
        for n in range(20):
            stu = FakeSession()
            hub.register(stu)
            assert wait_until(lambda: hub.push_count > 0 and stu.state.q[0] != 0.0, 10)
            time.sleep(0.001 * (n % 7))
            stu.set_state(q=(0.0, 0.0, 2.0 + n * 0.01))
            stu.render()
            time.sleep(0.01)
            stu.render()
            # The detach can be the job of a push under way (it settles on its own thread).
            assert wait_until(lambda: not hub.attached(stu), 5), n
            assert stu.state.q[2] == 2.0 + n * 0.01, n
            hub.unregister(stu)
    finally:
        stop.set()
        th.join(10)


def test_an_edit_made_while_the_first_push_settles_detaches_the_student(
        hub: ClassroomHub, monkeypatch: pytest.MonkeyPatch) -> None:
    """The student edits after the first push has set their state but before it has recorded
    what it set: the check their update makes must be redone after that push."""
    lec = lecturer_of(hub)
    lec.set_state(q=(0.5, 0.0, 0.0))
    hub.start_broadcast(lec)
    stu = FakeSession()
    hub.register(stu)  # joins during the broadcast: no push has reached it yet
    set_done, go = threading.Event(), threading.Event()
    settle = hub._settle

    def paused_settle(*args: Any) -> Any:
        set_done.set()
        assert go.wait(10)
        return settle(*args)

    monkeypatch.setattr(hub, "_settle", paused_settle)
    th = threading.Thread(target=hub.push, kwargs={"only": stu})
    th.start()
    assert set_done.wait(10) and stu.state.q[0] == 0.5
    stu.set_state(q=(0.0, 0.0, 2.0))
    stu.render()
    go.set()
    th.join(10)
    assert stu.state.q == (0.0, 0.0, 2.0)
    assert not hub.attached(stu)
    assert "Exploring on your own" in stu.notes


# --- sign-in across reconnects, resume, the token ----------------------------------------
def test_the_attempt_cap_is_per_address_across_reconnects(hub: ClassroomHub,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    first = FakeSession()
    hub.register(first, address="10.0.0.7")
    for _ in range(MAX_SIGN_IN_ATTEMPTS - 1):
        assert hub.sign_in(first, "guess") is False
    hub.unregister(first)  # reload: a new tab from the same device
    again = FakeSession()
    hub.register(again, address="10.0.0.7")
    assert hub.sign_in(again, "guess") is False
    with pytest.raises(PermissionError, match="this device"):
        hub.sign_in(again, TOKEN)
    elsewhere = FakeSession()
    hub.register(elsewhere, address="10.0.0.8")  # another device is not locked out
    assert hub.sign_in(elsewhere, TOKEN)
    monkeypatch.setattr(classroom, "SIGN_IN_LOCKOUT", 0.05)
    time.sleep(0.1)
    assert hub.sign_in(again, TOKEN)  # after the lock-out, the right token works again


def test_a_resume_credential_signs_in_and_a_wrong_one_counts(hub: ClassroomHub) -> None:
    s = FakeSession()
    hub.register(s, address="10.0.0.9")
    assert hub.resume_secret != hub.token
    assert hub.sign_in(s, hub.token, resume=True) is False  # the token is not the credential
    assert hub.sign_in(s, hub.resume_secret, resume=True)
    assert hub.role(s) == LECTURER
    assert ClassroomHub(token=TOKEN).resume_secret != hub.resume_secret  # per run


@pytest.mark.parametrize("weak", ["", "short", "12345678901", "   abcdefghijk   "])
def test_weak_tokens_are_refused(weak: str) -> None:
    with pytest.raises(ValueError, match="at least 12"):
        tokens.check_token_strength(weak)
    assert tokens.check_token_strength("abcdefghijkl") == "abcdefghijkl"


def test_on_all_interfaces_the_lecturer_link_goes_to_a_private_file(
        tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    import os
    import stat

    monkeypatch.setattr(lan, "interface_addresses",
                        lambda: [("lo", "127.0.0.1"), ("wlan0", "192.168.1.23")])
    token = "lecturer-only-token-42"

    class Cfg:
        host = "0.0.0.0"
        instructor_token = token

    class Srv:
        config = Cfg()
        port = 8124
        url = "http://localhost:8124/"

        def on_session_closed(self, hook: Any) -> None:
            pass

    runtime = tmp_path / "run"
    runtime.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(runtime))
    srv = Srv()
    text = "\n".join(startup.startup_lines(srv))
    assert token not in text and "token=" not in text  # nothing a projector could show
    assert "Students:  http://192.168.1.23:8124/" in text
    path = runtime / "rpr-lab-lecturer-8124.url"
    assert str(path) in text and classroom.hub_for(srv).link_file == path
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    links = path.read_text().split()
    assert links == ["http://localhost:8124/?token=" + token,
                     "http://192.168.1.23:8124/?token=" + token]
    # A runtime directory others can read is not used: a fresh private one is.
    runtime.chmod(0o755)
    other = startup.write_lecturer_link(srv)
    assert other.parent != runtime
    assert stat.S_IMODE(os.stat(other.parent).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(other).st_mode) == 0o600
    other.unlink()
    other.parent.rmdir()



def test_coalescing_executor_puts_back_a_clients_value_the_server_overwrote() -> None:
    """A push into a following student assigns their sliders; a value the student sent just
    before must still reach the callback (which reads ``handle.value``), not be lost."""
    from concurrent.futures import ThreadPoolExecutor

    import viser

    class Text:  # any other kind of input is left alone
        value = "typed"

    server = viser.ViserServer(port=0, verbose=False)
    try:
        h: Any = server.gui.add_slider("q3", min=-1.0, max=1.0, step=0.01, initial_value=0.0)
        text = Text()
        gate = threading.Event()
        seen: list[float] = []
        with ThreadPoolExecutor(max_workers=1) as pool:
            ex = viser_compat.CoalescingExecutor(pool)
            pool.submit(gate.wait, 10)  # the pool is busy for a moment
            h.value = 0.5  # the client's message: viser sets the value, then submits
            ex.submit(lambda ev: seen.append(ev.target.value), viser.GuiEvent(None, 1, h))
            h.value = 0.0  # the server's display update assigns the input before the run
            ex.submit(lambda ev: None, viser.GuiEvent(None, 1, text))
            text.value = ""  # e.g. a lesson's answer cleared for a new step: stays cleared
            gate.set()
            assert wait_until(lambda: ex.pending == 0)
        assert seen == [0.5] and h.value == 0.5 and ex.restored == 1
        assert text.value == ""
    finally:
        server.stop()
