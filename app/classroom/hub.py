"""The classroom hub: the lecturer's role and "follow me" broadcasting.

One ``ClassroomHub`` per ``LabServer`` (``hub_for(server)``) knows every tab's role:

- The **lecturer** proves who they are with the token the server prints at start-up
  (``secrets.token_urlsafe``, or ``rpr-lab --instructor-token``); tokens are compared with
  ``hmac.compare_digest``. Everyone else is a **student**. Each client address (the device, not
  the tab: a reload or a reconnect does not reset it) has ``MAX_SIGN_IN_ATTEMPTS`` wrong tokens,
  then waits ``SIGN_IN_LOCKOUT``. A signed-in tab is given a per-run resume credential for the
  browser's storage, with which a reconnecting lecturer's tab signs in again by itself.
- Only a lecturer can broadcast ("follow me"). While a lecturer broadcasts, the hub pushes their
  joint state, parameters, view options (not the student's own theme or presentation size) and
  lesson step to every attached student. A running simulation is pushed as the stream of its
  states: following students see the lecturer's arm move live. Pushes are coalesced: the hub's
  one thread sends the lecturer's *latest* state at most ``PUSH_RATE`` times a second, whatever
  the lecturer's update rate, so the cost per student is bounded.
- A student detaches (explicitly, or by changing anything themselves while following) and
  re-attaches with one call, which gives them the lecturer's current state at once.

Locks: the hub's lock guards only the hub's own data (members, roles, attempts, the broadcast);
it is never held while a session is read or changed, nor while anything is sent. A push into a
follower is a compare-and-set under that follower's own lock (``Session.hold``), taken without
waiting: a busy follower is retried on the next push, and never holds up the others. The rule
between a push and the student's own edit is exact: an edit made since the last push into that
tab always wins (the student keeps it and detaches), otherwise the push wins; the only push that
overrides the student is the one they ask for by re-attaching.

Every lecturer action checks the caller's role on the server (``PermissionError`` otherwise); the
student's panel never even creates the lecturer's controls. Nothing a client sends becomes a path
or code here: the token is only compared, the state is applied through ``Session``'s validated API.

How students join is ``app.classroom.lan``, the token ``app.classroom.tokens``, the lesson steps
``app.classroom.lesson_sync``.
"""

from __future__ import annotations

import sys
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.classroom.lesson_sync import lesson_counts, lessons_of, sync_lesson
from app.classroom.tokens import make_token, token_matches
from app.viser_compat import client_address

if TYPE_CHECKING:
    from app.sim_history import SimHistory
    from app.tab import Tab
    from rpr_core.lab_state import LabState

__all__ = ["LECTURER", "MAX_SIGN_IN_ATTEMPTS", "PUSH_RATE", "SIGN_IN_LOCKOUT", "STUDENT",
           "ClassroomHub", "Member", "close_hub", "hub_for"]

LECTURER = "lecturer"
STUDENT = "student"
PUSH_RATE = 30.0  # most pushes per second to the followers [1/s]
MAX_SIGN_IN_ATTEMPTS = 10  # wrong tokens one client address may try ...
SIGN_IN_LOCKOUT = 600.0  # ... before it waits this long after the last one [s]
MAX_TRACKED_ADDRESSES = 4096  # addresses with wrong tokens remembered before old ones go
LOCAL_VIEW_KEYS = ("theme", "presentation")  # the student's own display, never pushed


def _key(state: LabState) -> tuple[Any, ...]:
    """What following compares: everything pushed, without the student's own display options."""
    view = tuple(sorted((k, v) for k, v in state.view.items() if k not in LOCAL_VIEW_KEYS))
    return (state.q, state.qd, state.qdd, state.params, view, state.arm)


@dataclass(eq=False)
class Member:
    """One tab as the hub sees it (fields guarded by the hub's lock)."""

    session: Tab
    address: str  # where sign-in attempts are counted: the client's IP, else the tab
    role: str = STUDENT
    attached: bool = True
    expected: tuple[Any, ...] | None = None  # _key of what the hub last put into this tab
    pushing: int = 0  # pushes into this tab under way (between their two locked sections)
    version: int = 0  # pushes into this tab ever started
    recheck: bool = False  # a take-over check was skipped during a push: redo it after
    pending_full: bool = False  # a full push found the tab busy: the next push is full
    watchers: list[Callable[[], None]] = field(default_factory=list)
    remove_listener: Callable[[], None] | None = None


def _address_of(session: Tab) -> str:
    addr = client_address(getattr(session, "client", None))
    return addr if addr is not None else f"tab {session.client_id}"


class ClassroomHub:
    """Roles, attachment and the "follow me" stream for one server (module docstring).

    Parameters
    ----------
    server : LabServer or None
        Its ``config.instructor_token`` is used when ``token`` is None; when the server has
        ``on_session_closed``, the hub unregisters closed sessions itself.
    token : str, optional
        The lecturer's token; a random one (``make_token``) if neither this nor the server's
        configuration gives one.
    push_rate : float
        Most pushes per second to the followers [1/s].
    """

    def __init__(self, server: Any = None, token: str | None = None, *,
                 push_rate: float = PUSH_RATE) -> None:
        configured = getattr(getattr(server, "config", None), "instructor_token", None)
        chosen = token if token is not None else configured
        if chosen is not None and not chosen.strip():
            raise ValueError("the instructor token must not be empty")
        self.token: str = chosen.strip() if chosen is not None else make_token()
        self.token_generated = chosen is None
        # Stored in a signed-in lecturer's browser (this run only): signs a reconnecting tab in.
        self.resume_secret = make_token()
        self.link_file: Path | None = None  # where write_lecturer_link put the lecturer's link
        self.period = 1.0 / float(push_rate)
        self._lock = threading.RLock()
        self._members: dict[int, Member] = {}
        self._attempts: dict[str, tuple[int, float]] = {}  # address -> (wrong tokens, last)
        self._broadcaster: Member | None = None
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_push = 0.0
        self.push_count = 0  # pushes of the lecturer's state (all followers at once)
        if server is not None and hasattr(server, "on_session_closed"):
            server.on_session_closed(self.unregister)

    # --- membership -----------------------------------------------------------------------
    def register(self, session: Tab, *, address: str | None = None) -> Member:
        """Add a tab (as a student) and follow its updates; idempotent.

        ``address`` is where its sign-in attempts count (default: the client's IP address,
        ``client_address``, else the tab alone)."""
        addr = address if address is not None else _address_of(session)
        with self._lock:
            m = self._members.get(session.client_id)
            if m is not None and m.session is session:
                return m
            m = Member(session, addr)
            self._members[session.client_id] = m
        m.remove_listener = session.add_listener(self._on_update)
        session.history_provider = lambda: self._followed_history(m)
        self._notify_all()
        return m

    def unregister(self, session: Tab) -> None:
        """Forget a tab (it disconnected); a leaving broadcaster ends the broadcast."""
        with self._lock:
            m = self._members.get(session.client_id)
            if m is None or m.session is not session:
                return
            del self._members[session.client_id]
            was_broadcaster = self._broadcaster is m
            left_behind = self._followers() if was_broadcaster else []
            if was_broadcaster:
                self._broadcaster = None
                self._wake.set()
            m.watchers.clear()
        if m.remove_listener is not None:
            m.remove_listener()
            m.remove_listener = None
        session.history_provider = None
        if was_broadcaster:
            for f in left_behind:
                f.session.notify("Lecturer left", "The lecturer's tab closed; you can explore "
                                 "on your own.", color="yellow")
        self._notify_all()

    def _followed_history(self, m: Member) -> SimHistory | None:
        """The broadcaster's simulation history while ``m`` follows a broadcaster who has one
        (the student's plots and trace show it), else None."""
        with self._lock:
            src = self._broadcaster
            if (src is None or src is m or m.role != STUDENT or not m.attached
                    or self._members.get(m.session.client_id) is not m):
                return None
        history = getattr(src.session, "history", None)
        return history if history is not None and len(history) > 0 else None

    def watch(self, session: Tab, callback: Callable[[], None]) -> None:
        """Call ``callback()`` whenever roles, attachment, counts or the broadcast change."""
        with self._lock:
            m = self._members.get(session.client_id)
            if m is None:
                raise KeyError(f"session {session.client_id} is not registered")
            m.watchers.append(callback)

    def _member(self, session: Tab) -> Member:
        m = self._members.get(session.client_id)
        if m is None or m.session is not session:
            raise KeyError(f"session {session.client_id} is not registered")
        return m

    def role(self, session: Tab) -> str:
        with self._lock:
            return self._member(session).role

    def is_lecturer(self, session: Tab) -> bool:
        with self._lock:
            m = self._members.get(session.client_id)
            return m is not None and m.session is session and m.role == LECTURER

    def attached(self, session: Tab) -> bool:
        with self._lock:
            return self._member(session).attached

    @property
    def session_count(self) -> int:
        with self._lock:
            return len(self._members)

    def counts(self) -> tuple[int, int]:
        """(students connected, students attached: following the lecturer's broadcast)."""
        with self._lock:
            students = [m for m in self._members.values() if m.role == STUDENT]
            return len(students), sum(1 for m in students if m.attached)

    def lesson_counts(self) -> dict[str, dict[int, tuple[int, int, tuple[str, ...]]]]:
        """Per lesson and step (0-based): (students on it now, students who solved it, the
        nicknames of those on it). Counts only: a student without a nickname is not named."""
        with self._lock:
            sessions = [m.session for m in self._members.values() if m.role == STUDENT]
        return lesson_counts(p for p in map(lessons_of, sessions) if p is not None)

    def lessons_changed(self) -> None:
        """A student moved to another step or solved one: redraw the lecturers' counts."""
        with self._lock:
            callbacks = [cb for m in self._members.values() if m.role == LECTURER
                         for cb in m.watchers]
        for cb in callbacks:
            try:
                cb()
            except Exception as e:  # a closing tab
                print(f"[rpr-lab] classroom panel update failed: {e!r}", file=sys.stderr)

    @property
    def broadcasting(self) -> bool:
        with self._lock:
            return self._broadcaster is not None

    def broadcaster(self) -> Tab | None:
        """The session whose state students follow, or None."""
        with self._lock:
            return None if self._broadcaster is None else self._broadcaster.session

    def following(self, session: Tab) -> bool:
        """True if ``session`` is a student whose view the lecturer drives now."""
        with self._lock:
            m = self._members.get(session.client_id)
            return (m is not None and m.role == STUDENT and m.attached
                    and self._broadcaster is not None)

    # --- roles ----------------------------------------------------------------------------
    def sign_in(self, session: Tab, token: object, *, resume: bool = False) -> bool:
        """Make ``session`` the lecturer if ``token`` is right; False if it is wrong.

        ``resume=True`` checks the browser's stored ``resume_secret`` instead of the token.
        Wrong values count per client address, across tabs and reconnects: after
        ``MAX_SIGN_IN_ATTEMPTS`` of them, ``PermissionError`` until ``SIGN_IN_LOCKOUT`` seconds
        have passed since the last one.
        """
        now = time.monotonic()
        with self._lock:
            m = self._member(session)
            if m.role == LECTURER:
                return True
            wrong, last = self._attempts.get(m.address, (0, 0.0))
            if wrong >= MAX_SIGN_IN_ATTEMPTS:
                wait = SIGN_IN_LOCKOUT - (now - last)
                if wait > 0:
                    raise PermissionError(
                        f"too many wrong tokens from this device; try again in "
                        f"{max(1, round(wait / 60))} min")
                wrong = 0
            if not token_matches(self.resume_secret if resume else self.token, token):
                self._attempts[m.address] = (wrong + 1, now)
                if len(self._attempts) > MAX_TRACKED_ADDRESSES:  # forget long-past attempts
                    self._attempts = {a: v for a, v in self._attempts.items()
                                      if now - v[1] < SIGN_IN_LOCKOUT}
                return False
            self._attempts.pop(m.address, None)
            m.role = LECTURER
            m.attached = False
            m.expected = None
        self._notify_all()
        return True

    def _require_lecturer(self, session: Tab, action: str) -> Member:
        m = self._members.get(session.client_id)
        if m is None or m.session is not session or m.role != LECTURER:
            raise PermissionError(f"only the lecturer can {action}")
        return m

    def start_broadcast(self, session: Tab) -> None:
        """"Follow me": attached students follow ``session`` from now on (lecturer only)."""
        with self._lock:
            m = self._require_lecturer(session, "broadcast")
            self._broadcaster = m
            self._ensure_thread()
        self.push(full=True)
        self._notify_all()

    def stop_broadcast(self, session: Tab) -> None:
        """End "follow me" (lecturer only); students keep what they see."""
        with self._lock:
            self._require_lecturer(session, "stop broadcasting")
            self._broadcaster = None
            self._wake.set()
            for m in self._members.values():
                m.expected = None
        self._notify_all()

    def push_now(self, session: Tab) -> None:
        """Send the lecturer's whole view (with the camera) to the followers now."""
        with self._lock:
            m = self._require_lecturer(session, "push the view")
            if self._broadcaster is not m:
                raise PermissionError("start “follow me” first")
        self.push(full=True)

    # --- students -------------------------------------------------------------------------
    def detach(self, session: Tab) -> None:
        """The student explores alone: the broadcast no longer moves their view."""
        with self._lock:
            m = self._member(session)
            if m.role != STUDENT or not m.attached:
                return
            m.attached = False
            m.expected = None
        self._notify_all()

    def attach(self, session: Tab) -> None:
        """The student follows the lecturer again, getting the lecturer's state at once (the
        one push that overrides what the student has: they asked for it)."""
        with self._lock:
            m = self._member(session)
            if m.role != STUDENT:
                return
            m.attached = True
            m.expected = None
            live = self._broadcaster is not None
        if live:
            self.push(full=True, only=session, force=True)
        self._notify_all()

    # --- the stream -----------------------------------------------------------------------
    def _followers(self) -> list[Member]:
        with self._lock:
            if self._broadcaster is None:
                return []
            return [m for m in self._members.values() if m.role == STUDENT and m.attached]

    def _on_update(self, session: Tab) -> None:
        """Session listener (its update thread, after each display update): a following
        student who changed something themselves takes over.

        The state is read without the hub's lock. A push into this tab that starts or is under
        way meanwhile makes the check moot (that push's compare-and-set decides, and the check
        is redone after it), so only a change that no push made can detach the student.
        """
        with self._lock:
            m = self._members.get(session.client_id)
            if m is None or m.session is not session:
                return
            if m is self._broadcaster:
                self._wake.set()
                return
            following = m.role == STUDENT and m.attached and self._broadcaster is not None
            if following and m.pushing:  # even the first push, with no expected state yet
                m.recheck = True
            if not following or m.pushing or m.expected is None:
                return
            expected, version = m.expected, m.version
        if _key(session.state) == expected:
            return
        with self._lock:
            if (m.pushing or m.version != version or not m.attached or m.expected is not expected
                    or self._members.get(session.client_id) is not m):
                return  # a push came in between; it (or the check after it) decides
            m.attached = False
            m.expected = None
        self._took_over(session)
        self._notify_all()

    @staticmethod
    def _took_over(session: Tab) -> None:
        session.notify("Exploring on your own",
                       "You changed the arm, so you no longer follow the lecturer. "
                       "Press “Re-attach to the lecturer” to follow again.", color="blue")

    def _ensure_thread(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="classroom-hub", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        me = threading.current_thread()
        while True:
            self._wake.wait()
            with self._lock:
                if self._stop.is_set() or self._broadcaster is None:
                    if self._thread is me:
                        self._thread = None
                    return
                self._wake.clear()
            delay = self._last_push + self.period - time.monotonic()
            if delay > 0 and self._stop.wait(delay):
                continue
            try:
                self.push()
            except Exception as e:  # never let one push kill the stream
                print(f"[rpr-lab] classroom push failed: {e!r}", file=sys.stderr)

    def push(self, *, full: bool = False, only: Tab | None = None, force: bool = False) -> int:
        """Put the broadcaster's latest state into the followers (or into ``only``).

        ``full`` also sends the camera and re-syncs every follower, even an unchanged one.
        ``force`` overrides a student's own change (re-attach only); without it a student who
        changed something since the last push keeps it and detaches. A follower that is busy
        (another thread holds its lock) is skipped and retried by the hub's thread. Returns how
        many tabs were changed.
        """
        with self._lock:
            src = self._broadcaster
            if src is None:
                return 0
            targets = [m for m in self._followers() if only is None or m.session is only]
            self._last_push = time.monotonic()
            self.push_count += 1
        source = _Source(src.session)
        results = []
        for m in targets:
            with self._lock:
                as_full = full or m.pending_full
            result = self._push_to(m, source.state(as_full), as_full, force)
            if result in ("pushed", "same"):
                source.sync_lesson(m.session)
            results.append((m, result))
        self._after_push([m for m, r in results if r == "took over"],
                         any(r == "busy" for _, r in results))
        return sum(r == "pushed" for _, r in results)

    def _after_push(self, took_over: list[Member], busy: bool) -> None:
        """Tell the students who took over; have the hub's thread retry the busy followers."""
        for m in took_over:
            self._took_over(m.session)
        if took_over:
            self._notify_all()
        if busy:
            with self._lock:
                if self._broadcaster is not None:
                    self._wake.set()
                    self._ensure_thread()

    def _push_to(self, m: Member, state: LabState, full: bool, force: bool) -> str:
        """"pushed", "same", "gone", "busy" (the follower's lock is taken: try again later) or
        "took over" (the student changed something since the last push, and keeps it: their
        change is never overwritten).

        Two short sections under the hub's lock frame a compare-and-set under the follower's
        lock, taken without waiting (module docstring).
        """
        f = m.session
        with self._lock:
            if not m.attached or self._members.get(f.client_id) is not m:
                return "gone"
            expected = None if force else m.expected
            m.pushing += 1
            m.version += 1
        result, key = "error", None
        try:
            result, key = _compare_and_set(f, state, expected, full)
        finally:
            recheck, result = self._settle(m, result, key, full)
        if recheck and result in ("pushed", "same"):
            self._on_update(f)  # a change the student made during the push
        return result

    def _settle(self, m: Member, result: str, key: tuple[Any, ...] | None,
                full: bool) -> tuple[bool, str]:
        """Record a push's outcome in ``m`` (hub's lock); (redo the take-over check, result)."""
        with self._lock:
            m.pushing -= 1
            recheck = m.recheck and not m.pushing
            if recheck:
                m.recheck = False
            if self._members.get(m.session.client_id) is not m:
                return recheck, "gone"
            if result == "took over":
                if not m.attached:
                    return recheck, "gone"  # detached meanwhile: nothing to tell
                m.attached = False
                m.expected = None
            elif result in ("pushed", "same"):
                if m.attached:
                    m.expected = key
                m.pending_full = False
            elif result == "busy":
                m.pending_full = m.pending_full or full
        return recheck, result

    # --- notifications, shutdown ----------------------------------------------------------
    def _notify_all(self) -> None:
        with self._lock:
            callbacks = [cb for m in self._members.values() for cb in m.watchers]
        for cb in callbacks:
            try:
                cb()
            except Exception as e:  # a closing tab
                print(f"[rpr-lab] classroom panel update failed: {e!r}", file=sys.stderr)

    def close(self) -> None:
        """Stop the stream thread and forget every tab (server shutdown)."""
        with self._lock:
            members = list(self._members.values())
            self._members.clear()
            self._broadcaster = None
            self._stop.set()
            self._wake.set()
            t = self._thread
        for m in members:
            if m.remove_listener is not None:
                m.remove_listener()
        if t is not None and t is not threading.current_thread():
            t.join(timeout=2.0)

    @property
    def thread_alive(self) -> bool:
        t = self._thread
        return t is not None and t.is_alive()


class _Source:
    """What one push sends: the broadcaster's state (read once; with its camera for a full
    push) and its lesson step."""

    def __init__(self, session: Tab) -> None:
        self.session = session
        self.base: LabState = session.state
        self._full: LabState | None = None
        panel = lessons_of(session)
        self.lesson = panel.position() if panel is not None else None

    def state(self, full: bool) -> LabState:
        if not full:
            return self.base.replace(camera=None)
        if self._full is None:
            cam = self.session.camera() if hasattr(self.session, "camera") else None
            self._full = self.base.replace(camera=cam) if cam is not None else self.base
        return self._full

    def sync_lesson(self, follower: Tab) -> None:
        panel = lessons_of(follower)
        if self.lesson is not None and panel is not None:
            sync_lesson(panel, *self.lesson)


def _compare_and_set(f: Tab, state: LabState, expected: tuple[Any, ...] | None,
                     full: bool) -> tuple[str, tuple[Any, ...] | None]:
    """Put ``state`` (with the follower's own display options) into the follower ``f`` under
    its lock, taken without waiting, if it still shows ``expected`` (any state for None).
    Returns ("busy" | "took over" | "same" | "pushed", the key of what it shows now)."""
    with f.hold(wait=False) as got:
        if not got:
            return "busy", None
        cur = f.state
        if expected is not None and _key(cur) != expected:
            return "took over", None
        view = dict(state.view)
        for k in LOCAL_VIEW_KEYS:
            view[k] = cur.view[k]
        target = state.replace(view=view)
        key = _key(target)
        if not full and key == _key(cur) and expected == key:
            return "same", key
        if getattr(f, "simulating", False):
            f.reset_simulation()  # the lecturer drives now
        if (full or cur.params != target.params or cur.arm != target.arm
                or _key(cur)[4] != key[4]):
            f.apply(target)
        else:
            f.set_state(q=target.q, qd=target.qd, qdd=target.qdd)
        return "pushed", key


_HUBS: weakref.WeakKeyDictionary[Any, ClassroomHub] = weakref.WeakKeyDictionary()
_HUBS_LOCK = threading.Lock()


def hub_for(server: Any) -> ClassroomHub:
    """The one ``ClassroomHub`` of ``server`` (created, with its token, on first use)."""
    with _HUBS_LOCK:
        hub = _HUBS.get(server)
        if hub is None:
            hub = ClassroomHub(server)
            _HUBS[server] = hub
        return hub


def close_hub(server: Any) -> None:
    """Stop and forget ``server``'s hub, if it has one (server shutdown)."""
    with _HUBS_LOCK:
        hub = _HUBS.pop(server, None)
    if hub is not None:
        hub.close()
