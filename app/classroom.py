"""Classroom mode: the lecturer's role, "follow me" broadcasting, and how students join.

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

Joining: ``join_url`` gives the address students should open: the machine's LAN address when the
server is bound to all interfaces, found by reading the interfaces (no packet is sent), else the
bound address; ``qr_svg`` draws it as a QR code (segno).
"""

from __future__ import annotations

import hmac
import ipaddress
import os
import secrets
import socket
import stat
import struct
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import quote

if TYPE_CHECKING:
    from rpr_core.lab_state import LabState

__all__ = [
    "LECTURER", "MAX_SIGN_IN_ATTEMPTS", "MIN_TOKEN_LENGTH", "PUSH_RATE", "SIGN_IN_LOCKOUT",
    "STUDENT", "ClassroomHub", "CoalescingExecutor", "check_token_strength",
    "choose_lan_address", "client_address", "close_hub", "fair_message_consumer", "hub_for",
    "install_input_coalescing", "interface_addresses", "join_host", "join_url", "lan_address",
    "lecturer_url", "make_token", "qr_svg", "qr_terminal", "startup_lines", "token_matches",
    "write_lecturer_link",
]

LECTURER = "lecturer"
STUDENT = "student"
PUSH_RATE = 30.0  # most pushes per second to the followers [1/s]
MAX_SIGN_IN_ATTEMPTS = 10  # wrong tokens one client address may try ...
SIGN_IN_LOCKOUT = 600.0  # ... before it waits this long after the last one [s]
MAX_TRACKED_ADDRESSES = 4096  # addresses with wrong tokens remembered before old ones go
MAX_TOKEN_LENGTH = 256
MIN_TOKEN_LENGTH = 12  # shortest token --instructor-token accepts
TOKEN_BYTES = 16  # 128 random bits
LOCAL_VIEW_KEYS = ("theme", "presentation")  # the student's own display, never pushed


# --- the token --------------------------------------------------------------------------------
def make_token() -> str:
    """A fresh random lecturer token (URL-safe, 128 bits)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def check_token_strength(token: str) -> str:
    """``token`` without surrounding blanks, or ``ValueError`` if it is too weak to guard the
    lecturer's controls (fewer than ``MIN_TOKEN_LENGTH`` characters, or longer than can be
    typed in).

    >>> check_token_strength(" correct-horse-battery ")
    'correct-horse-battery'
    """
    t = token.strip()
    if len(t) < MIN_TOKEN_LENGTH:
        raise ValueError(f"the instructor token must have at least {MIN_TOKEN_LENGTH} characters "
                         f"(got {len(t)}): anyone in the room could guess a short one. Leave "
                         "--instructor-token out for a random one")
    if len(t) > MAX_TOKEN_LENGTH:
        raise ValueError(f"the instructor token must have at most {MAX_TOKEN_LENGTH} characters")
    return t


def client_address(client: Any) -> str | None:
    """The IP address a viser client connected from, or None if it cannot be told.

    viser 1.1.1 does not expose it: its websocket server keeps each client's
    ``websockets`` connection in ``WebsockServer._live_connections[client_id]``, whose
    ``remote_address`` is the peer's (host, port, ...). An IPv4-mapped IPv6 address is given as
    IPv4. (tests/protocol checks this against a real connection.)
    """
    try:
        conn = client._viser_server._websock_server._live_connections[client.client_id]
        host = str(conn.remote_address[0])
    except (AttributeError, KeyError, TypeError, IndexError):
        return None
    try:
        ip = ipaddress.ip_address(host.split("%", 1)[0])
    except ValueError:
        return host
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        return str(ip.ipv4_mapped)
    return str(ip)


def token_matches(expected: str, given: object) -> bool:
    """True if ``given`` is the lecturer's token (constant-time comparison).

    Surrounding blanks are ignored (a pasted token); anything that is not a non-empty string of
    at most ``MAX_TOKEN_LENGTH`` characters is refused without comparing.

    >>> token_matches("s3cret-T0ken", " s3cret-T0ken ")
    True
    >>> token_matches("s3cret-T0ken", "s3cret-t0ken"), token_matches("s3cret-T0ken", None)
    (False, False)
    """
    if not isinstance(given, str) or not expected:
        return False
    given = given.strip()
    if not given or len(given) > MAX_TOKEN_LENGTH:
        return False
    return hmac.compare_digest(expected.encode("utf-8"), given.encode("utf-8"))


# --- where students connect -------------------------------------------------------------------
_VIRTUAL_IFACES = ("lo", "docker", "veth", "br-", "virbr", "vmnet", "vboxnet", "cni", "flannel",
                   "cali", "weave", "kube", "podman", "lxc", "lxd", "tun", "tap", "wg", "zt",
                   "tailscale", "dummy")
_SIOCGIFADDR = 0x8915  # Linux ioctl: an interface's IPv4 address


def interface_addresses() -> list[tuple[str, str]]:
    """(interface name, IPv4 address) of this machine's interfaces, read locally.

    Linux only (``SIOCGIFADDR`` on a socket that is never connected: no packet is sent); an empty
    list elsewhere or on any error.
    """
    out: list[tuple[str, str]] = []
    try:
        import fcntl

        names = [name for _, name in socket.if_nameindex()]
    except (ImportError, OSError, AttributeError):
        return out
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for name in names:
            try:
                req = struct.pack("256s", name.encode()[:15])
                res = fcntl.ioctl(s.fileno(), _SIOCGIFADDR, req)
            except OSError:  # no IPv4 address on this interface
                continue
            out.append((name, socket.inet_ntoa(res[20:24])))
    return out


def choose_lan_address(candidates: Iterable[tuple[str, str]]) -> str | None:
    """The address students on the local network should use, or None.

    Loopback, link-local and unparsable addresses are skipped. Ranked best first: a private
    (RFC 1918) address on a physical interface, a public one on a physical interface, a private
    one on a virtual interface (docker, veth, VPN ...), a public one on a virtual interface;
    ties go to the first listed.

    >>> choose_lan_address([("lo", "127.0.0.1"), ("docker0", "172.17.0.1"),
    ...                     ("wlp2s0", "192.168.1.23")])
    '192.168.1.23'
    >>> choose_lan_address([("lo", "127.0.0.1")]) is None
    True
    """
    best: tuple[int, int, str] | None = None
    for order, (name, addr) in enumerate(candidates):
        try:
            ip = ipaddress.ip_address(addr)
        except ValueError:
            continue
        if ip.version != 4 or ip.is_loopback or ip.is_link_local or ip.is_unspecified \
                or ip.is_multicast:
            continue
        virtual = name.startswith(_VIRTUAL_IFACES)
        score = (0 if ip.is_private else 1) + (2 if virtual else 0)
        key = (score, order, addr)
        if best is None or key < best:
            best = key
    return None if best is None else best[2]


def _hostname_addresses() -> list[tuple[str, str]]:
    try:
        _, _, addrs = socket.gethostbyname_ex(socket.gethostname())
    except OSError:
        return []
    return [("hostname", a) for a in addrs]


def lan_address() -> str:
    """This machine's LAN IPv4 address (interfaces first, then the host name), else 127.0.0.1."""
    for source in (interface_addresses, _hostname_addresses):
        addr = choose_lan_address(source())
        if addr is not None:
            return addr
    return "127.0.0.1"


def join_host(bind_host: str) -> str:
    """The host name students put in their URL for a server bound to ``bind_host``."""
    if bind_host in ("0.0.0.0", "", "::", "[::]"):
        return lan_address()
    if bind_host == "localhost":
        return "127.0.0.1"
    return bind_host


def join_url(bind_host: str, port: int) -> str:
    """The URL students open, e.g. ``http://192.168.1.23:8080/``.

    >>> join_url("127.0.0.1", 8080)
    'http://127.0.0.1:8080/'
    >>> join_url("::1", 8080)
    'http://[::1]:8080/'
    """
    host = join_host(bind_host)
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"
    return f"http://{host}:{int(port)}/"


def lecturer_url(base_url: str, token: str) -> str:
    """The lecturer's link: ``base_url`` with ``?token=...`` (the token percent-encoded).

    >>> lecturer_url("http://localhost:8080/", "a b")
    'http://localhost:8080/?token=a%20b'
    """
    return f"{base_url}?token={quote(token, safe='')}"


def qr_svg(url: str, *, scale: int = 4) -> str:
    """An inline ``<svg>`` QR code of ``url`` (black on white, with its quiet zone)."""
    import segno

    qr = segno.make(url, error="m")
    return str(qr.svg_inline(scale=scale, dark="#000000", light="#ffffff", border=4,
                             title=f"QR code: {url}"))


def qr_terminal(url: str) -> str:
    """The QR code of ``url`` as text for a terminal (two modules per character)."""
    import io

    import segno

    buf = io.StringIO()
    segno.make(url, error="m").terminal(out=buf, compact=True, border=2)
    return buf.getvalue()


def _private_dir() -> Path:
    """A directory only this user can read: ``$XDG_RUNTIME_DIR`` (0700 by specification) when it
    is set and ours, else a fresh ``tempfile.mkdtemp`` directory (0700)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        d = Path(runtime)
        try:
            st = d.lstat()
            getuid = getattr(os, "getuid", None)
            if (stat.S_ISDIR(st.st_mode) and (getuid is None or st.st_uid == getuid())
                    and not st.st_mode & 0o077):
                return d
        except OSError:
            pass
    return Path(tempfile.mkdtemp(prefix="rpr-lab-"))


def write_lecturer_link(server: Any, directory: Path | None = None) -> Path:
    """Write the lecturer's link(s) to a file only this user can read (mode 0600); its path.

    First line: the link for this machine's browser; second line, when students join over the
    network: the same link on the LAN address (for the lecturer's tablet). The file is
    ``rpr-lab-lecturer-PORT.url`` in ``directory`` (default: ``_private_dir()``).
    """
    hub = hub_for(server)
    d = _private_dir() if directory is None else Path(directory)
    path = d / f"rpr-lab-lecturer-{int(server.port)}.url"
    lines = [lecturer_url(server.url, hub.token)]
    lan = join_url(server.config.host, server.port)
    if lan != server.url:
        lines.append(lecturer_url(lan, hub.token))
    flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0)
    fd = os.open(path, flags, 0o600)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, 0o600)  # an older file of ours may have had another mode
        os.write(fd, ("\n".join(lines) + "\n").encode("utf-8"))
    finally:
        os.close(fd)
    hub.link_file = path
    return path


def startup_lines(server: Any, *, link_dir: Path | None = None) -> list[str]:
    """What ``rpr-lab`` prints when it starts: the student URL, and how the lecturer signs in.

    On this machine only, the lecturer link is printed. When students can reach the server
    from other machines, a QR code of the students' URL is printed and the lecturer link is NOT
    (a projector may show this terminal): it goes to a file only this user can read
    (``write_lecturer_link``, in ``link_dir``), whose path is printed instead.
    """
    hub = hub_for(server)
    host = server.config.host
    students = join_url(host, server.port)
    local_only = join_host(host).startswith("127.") or host in ("localhost", "::1")
    lines = [f"RPR Dynamics Lab: open {server.url} in a browser (Ctrl-C to stop)"]
    if local_only:
        lines.append(f"  Students:  {students}   (this machine only; "
                     "use --host 0.0.0.0 to let a classroom join)")
        lines.append(f"  Lecturer:  {lecturer_url(server.url, hub.token)}   "
                     "(keep this link to yourself)")
        return lines
    lines.append(f"  Students:  {students}")
    path = write_lecturer_link(server, link_dir)
    lines.append(f"  Lecturer:  your link is in {path} (readable only by you)")
    lines.append(f'             open it on this machine: xdg-open "$(head -n1 {path})"')
    lines.append(qr_terminal(students).rstrip("\n"))
    return lines


# --- the hub ----------------------------------------------------------------------------------
def _key(state: LabState) -> tuple[Any, ...]:
    """What following compares: everything pushed, without the student's own display options."""
    view = tuple(sorted((k, v) for k, v in state.view.items() if k not in LOCAL_VIEW_KEYS))
    return (state.q, state.qd, state.qdd, state.params, view)


@dataclass(eq=False)
class Member:
    """One tab as the hub sees it (fields guarded by the hub's lock)."""

    session: Any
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


def _address_of(session: Any) -> str:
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
    def register(self, session: Any, *, address: str | None = None) -> Member:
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

    def unregister(self, session: Any) -> None:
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

    def _followed_history(self, m: Member) -> Any:
        """The broadcaster's simulation history while ``m`` follows a broadcaster who has one
        (the student's plots and trace show it), else None."""
        with self._lock:
            src = self._broadcaster
            if (src is None or src is m or m.role != STUDENT or not m.attached
                    or self._members.get(m.session.client_id) is not m):
                return None
        history = getattr(src.session, "history", None)
        return history if history is not None and len(history) > 0 else None

    def watch(self, session: Any, callback: Callable[[], None]) -> None:
        """Call ``callback()`` whenever roles, attachment, counts or the broadcast change."""
        with self._lock:
            m = self._members.get(session.client_id)
            if m is None:
                raise KeyError(f"session {session.client_id} is not registered")
            m.watchers.append(callback)

    def _member(self, session: Any) -> Member:
        m = self._members.get(session.client_id)
        if m is None or m.session is not session:
            raise KeyError(f"session {session.client_id} is not registered")
        return m

    def role(self, session: Any) -> str:
        with self._lock:
            return self._member(session).role

    def is_lecturer(self, session: Any) -> bool:
        with self._lock:
            m = self._members.get(session.client_id)
            return m is not None and m.session is session and m.role == LECTURER

    def attached(self, session: Any) -> bool:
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
        out: dict[str, dict[int, list[Any]]] = {}
        for session in sessions:
            lp = getattr(session, "lessons_panel", None)
            if lp is None:
                continue
            with lp.lock:
                lesson, index = lp.lesson, int(lp.index)
                done = {k: set(v) for k, v in lp.progress.done.items()}
                nick = str(getattr(lp.progress, "nickname", "") or "")
            for name, steps in done.items():
                for k in steps:
                    out.setdefault(name, {}).setdefault(k, [0, 0, []])[1] += 1
            if lesson is not None:
                row = out.setdefault(lesson.name, {}).setdefault(index, [0, 0, []])
                row[0] += 1
                if nick:
                    row[2].append(nick)
        return {name: {k: (v[0], v[1], tuple(sorted(v[2]))) for k, v in sorted(steps.items())}
                for name, steps in sorted(out.items())}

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

    def broadcaster(self) -> Any:
        """The session whose state students follow, or None."""
        with self._lock:
            return None if self._broadcaster is None else self._broadcaster.session

    def following(self, session: Any) -> bool:
        """True if ``session`` is a student whose view the lecturer drives now."""
        with self._lock:
            m = self._members.get(session.client_id)
            return (m is not None and m.role == STUDENT and m.attached
                    and self._broadcaster is not None)

    # --- roles ----------------------------------------------------------------------------
    def sign_in(self, session: Any, token: object, *, resume: bool = False) -> bool:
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

    def _require_lecturer(self, session: Any, action: str) -> Member:
        m = self._members.get(session.client_id)
        if m is None or m.session is not session or m.role != LECTURER:
            raise PermissionError(f"only the lecturer can {action}")
        return m

    def start_broadcast(self, session: Any) -> None:
        """"Follow me": attached students follow ``session`` from now on (lecturer only)."""
        with self._lock:
            m = self._require_lecturer(session, "broadcast")
            self._broadcaster = m
            self._ensure_thread()
        self.push(full=True)
        self._notify_all()

    def stop_broadcast(self, session: Any) -> None:
        """End "follow me" (lecturer only); students keep what they see."""
        with self._lock:
            self._require_lecturer(session, "stop broadcasting")
            self._broadcaster = None
            self._wake.set()
            for m in self._members.values():
                m.expected = None
        self._notify_all()

    def push_now(self, session: Any) -> None:
        """Send the lecturer's whole view (with the camera) to the followers now."""
        with self._lock:
            m = self._require_lecturer(session, "push the view")
            if self._broadcaster is not m:
                raise PermissionError("start “follow me” first")
        self.push(full=True)

    # --- students -------------------------------------------------------------------------
    def detach(self, session: Any) -> None:
        """The student explores alone: the broadcast no longer moves their view."""
        with self._lock:
            m = self._member(session)
            if m.role != STUDENT or not m.attached:
                return
            m.attached = False
            m.expected = None
        self._notify_all()

    def attach(self, session: Any) -> None:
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

    def _on_update(self, session: Any) -> None:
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
            if not (m.role == STUDENT and m.attached and self._broadcaster is not None
                    and m.expected is not None):
                return
            if m.pushing:
                m.recheck = True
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
    def _took_over(session: Any) -> None:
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

    def push(self, *, full: bool = False, only: Any = None, force: bool = False) -> int:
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
            targets = self._followers()
            if only is not None:
                targets = [m for m in targets if m.session is only]
            self._last_push = time.monotonic()
            self.push_count += 1
        base = src.session.state
        full_state: LabState | None = None
        lesson = _lesson_of(src.session)
        changed = 0
        took_over: list[Member] = []
        busy = False
        for m in targets:
            with self._lock:
                as_full = full or m.pending_full
            if as_full and full_state is None:
                cam = src.session.camera() if hasattr(src.session, "camera") else None
                full_state = base.replace(camera=cam) if cam is not None else base
            state = full_state if as_full and full_state is not None else base.replace(
                camera=None)
            result = self._push_to(m, state, as_full, force)
            if result == "took over":
                took_over.append(m)
            elif result == "busy":
                busy = True
            elif result in ("pushed", "same"):
                changed += result == "pushed"
                if lesson is not None:
                    _sync_lesson(m.session, lesson)
        for m in took_over:
            self._took_over(m.session)
        if took_over:
            self._notify_all()
        if busy:
            with self._lock:
                if self._broadcaster is not None:
                    self._wake.set()  # the hub's thread tries the busy ones again
                    self._ensure_thread()
        return changed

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
            with f.hold(wait=False) as got:
                if not got:
                    result = "busy"
                else:
                    cur = f.state
                    if expected is not None and _key(cur) != expected:
                        result = "took over"
                    else:
                        view = dict(state.view)
                        for k in LOCAL_VIEW_KEYS:
                            view[k] = cur.view[k]
                        target = state.replace(view=view)
                        key = _key(target)
                        if not full and key == _key(cur) and expected == key:
                            result = "same"
                        else:
                            if getattr(f, "simulating", False):
                                f.reset_simulation()  # the lecturer drives now
                            if full or cur.params != target.params or _key(cur)[4] != key[4]:
                                f.apply(target)
                            else:
                                f.set_state(q=target.q, qd=target.qd, qdd=target.qdd)
                            result = "pushed"
        finally:
            with self._lock:
                m.pushing -= 1
                recheck = m.recheck and not m.pushing
                if recheck:
                    m.recheck = False
                current = self._members.get(f.client_id) is m
                if not current:
                    result = "gone"
                elif result == "took over":
                    if m.attached:
                        m.attached = False
                        m.expected = None
                    else:
                        result = "gone"  # detached meanwhile: nothing to tell
                elif result in ("pushed", "same"):
                    if m.attached:
                        m.expected = key
                    m.pending_full = False
                elif result == "busy":
                    m.pending_full = m.pending_full or full
        if recheck and result in ("pushed", "same"):
            self._on_update(f)  # a change the student made during the push
        return result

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


def _lesson_of(session: Any) -> tuple[Any, int] | None:
    """(open lesson or None, step index) of a tab's lessons panel, or None without one."""
    lp = getattr(session, "lessons_panel", None)
    if lp is None:
        return None
    with lp.lock:
        return (lp.lesson, int(lp.index))


def _sync_lesson(session: Any, lesson: tuple[Any, int]) -> None:
    lp = getattr(session, "lessons_panel", None)
    if lp is None:
        return
    want, index = lesson
    with lp.lock:
        cur = lp.lesson
        same = (cur is None and want is None) or (
            cur is not None and want is not None and cur.name == want.name
            and lp.index == index)
    if same:
        return
    try:
        if want is None:
            lp.close_lesson()
        else:
            mine = next((x for x in getattr(lp, "lessons", ()) if x.name == want.name), want)
            lp.open(mine, index, apply=False)
    except Exception as e:  # a lesson this tab cannot show must not stop the stream
        print(f"[rpr-lab] classroom: lesson sync failed: {e!r}", file=sys.stderr)


# --- bounded work per client ------------------------------------------------------------------
class CoalescingExecutor:
    """viser's callback thread pool, with latest-value-wins for GUI inputs.

    viser queues one callback run per incoming GUI message, in one pool shared by every tab: a
    client that sends thousands of slider updates a second fills the queue, and every other tab's
    callbacks wait behind it. Wrapped by this class, runs of one (callback, tab, input) never
    overlap and never pile up: a run asked for while one is waiting is dropped, and one asked for
    while one is running makes that run go again when it ends. The app's callbacks read the
    input's latest value (``handle.value``, never a value carried by the event), so the last run
    always starts after the last message and sees the final value; each tab has at most one
    waiting run per input.

    The value a client sent to a value input (slider, number, checkbox, dropdown, vector) is
    kept until its run: if the server assigned the input in between (a display update, e.g. a
    classroom push into a following student's sliders), the client's value is put back (public
    setter: it is sent back to the tab) before the callback reads it. Otherwise the callback
    would read the server's value and the student's edit would be lost without a trace. Text
    fields are left alone: the server clears some on purpose (a lesson's answer on a new step).
    """

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self._state: dict[tuple[Any, ...], str] = {}  # key -> "queued" | "running" | "again"
        self._sent: dict[tuple[Any, ...], Any] = {}  # key -> the value its client sent last
        self._lock = threading.Lock()
        self.coalesced = 0  # runs not queued because one was waiting or running already
        self.restored = 0  # client values put back after the server assigned the input

    @staticmethod
    def _client_value(args: tuple[Any, ...]) -> tuple[Any, Any] | None:
        """(input, the value its client just sent) for a client's event on a value input."""
        import viser

        ev = args[0]
        if not isinstance(ev, viser.GuiEvent) or ev.client_id is None:
            return None
        target = ev.target
        if not isinstance(target, (viser.GuiSliderHandle, viser.GuiNumberHandle,
                                   viser.GuiCheckboxHandle, viser.GuiDropdownHandle,
                                   viser.GuiVector2Handle, viser.GuiVector3Handle,
                                   viser.GuiMultiSliderHandle, viser.GuiRgbHandle,
                                   viser.GuiRgbaHandle)):
            return None
        try:
            return target, target.value
        except Exception:
            return None

    def _restore(self, key: tuple[Any, ...]) -> None:
        with self._lock:
            sent = self._sent.get(key)
        if sent is None:
            return
        target, value = sent
        try:
            if target.value != value:
                target.value = value
                self.restored += 1
        except Exception as e:  # a removed input: the callback finds out itself
            print(f"[rpr-lab] could not put back a client's value: {e!r}", file=sys.stderr)

    @staticmethod
    def _key(fn: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> tuple[Any, ...] | None:
        if kwargs or len(args) != 1:
            return None
        import viser

        ev = args[0]
        if isinstance(ev, viser.GuiEvent):
            return (fn, ev.client_id, id(ev.target))
        if isinstance(ev, viser.CameraHandle):
            return (fn, id(ev))
        return None

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        key = self._key(fn, args, kwargs)
        if key is None:
            return self._inner.submit(fn, *args, **kwargs)
        sent = self._client_value(args)
        with self._lock:
            if sent is not None:
                self._sent[key] = sent
            st = self._state.get(key)
            if st is not None:
                if st == "running":
                    self._state[key] = "again"
                self.coalesced += 1
                from concurrent.futures import Future

                done: Future[Any] = Future()
                done.set_result(None)
                return done
            self._state[key] = "queued"

        def run() -> None:
            while True:
                with self._lock:
                    self._state[key] = "running"
                try:
                    self._restore(key)
                    fn(*args)
                except BaseException:
                    with self._lock:
                        self._state.pop(key, None)
                        self._sent.pop(key, None)
                    raise
                with self._lock:
                    if self._state.get(key) != "again":
                        self._state.pop(key, None)
                        self._sent.pop(key, None)
                        return

        return self._inner.submit(run)

    @property
    def pending(self) -> int:
        with self._lock:
            return len(self._state)

    def shutdown(self, wait: bool = True, **kwargs: Any) -> None:
        self._inner.shutdown(wait=wait, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


_COALESCED_TYPES = (b"GuiUpdateMessage", b"ViewerCameraMessage")


def _wire_key(raw: bytes, serial: int) -> Any:
    """Which earlier, not yet handled message ``raw`` supersedes: a GUI input's update (per
    input and set of properties) or the camera; any other message is unique (``serial``)."""
    import msgspec

    if not any(t in raw for t in _COALESCED_TYPES):  # cheap pre-check on the bytes
        return serial
    try:
        m = msgspec.msgpack.decode(raw)
    except Exception:
        return serial
    if not isinstance(m, dict):
        return serial
    t = m.get("type")
    if t == "GuiUpdateMessage" and isinstance(m.get("updates"), dict):
        return (t, str(m.get("uuid")), tuple(sorted(map(str, m["updates"]))))
    if t == "ViewerCameraMessage":
        return t
    return serial


async def fair_message_consumer(websocket: Any, handle_message: Callable[[Any], None],
                                message_class: Any) -> None:
    """Drop-in for ``viser.infra._infra._message_consumer`` (viser 1.1): latest-value-wins and
    fair to the other tabs.

    viser's own consumer handles every message of a connection before it lets the event loop
    serve anyone else whenever messages are already buffered: a client sending a storm of slider
    updates then holds up every other tab's input and output. Here a reader task keeps, per GUI
    input (and for the camera), only the newest message not yet handled, in arrival order, and
    the handler yields to the event loop after each message, so each connection gets its turn.
    A slider storm thus costs one handled update per input per turn, and its last value always
    arrives. Other messages (buttons aside, which coalesce like inputs; uploads, forms, replies)
    are handled one by one, in order.
    """
    import asyncio

    from app.viser_compat import WireGuard

    loop = asyncio.get_running_loop()
    pending: dict[Any, bytes] = {}
    wake = asyncio.Event()
    guard = WireGuard()

    async def reader() -> None:
        serial = 0
        while True:
            raw = await websocket.recv()
            if not guard.admit(raw):  # too large for its kind, or an upload over the cap
                continue
            wait = guard.delay(loop.time())  # over the message rate: read this client slower
            if wait > 0.0:
                await asyncio.sleep(wait)
            serial += 1
            pending[_wire_key(raw, serial)] = raw  # an existing key keeps its place
            wake.set()
            await asyncio.sleep(0)

    task = loop.create_task(reader())
    task.add_done_callback(lambda _: wake.set())
    try:
        while True:
            await wake.wait()
            wake.clear()
            while pending:
                key = next(iter(pending))
                raw = pending.pop(key)
                try:
                    message = message_class.deserialize(raw)
                except Exception:  # not a viser message: dropped (viser would close the tab)
                    guard.dropped += 1
                    continue
                handle_message(message)
                await asyncio.sleep(0)
            if task.done():
                task.result()  # re-raises ConnectionClosed: viser's handler tears down
                return
    finally:
        task.cancel()


def install_input_coalescing(viser_server: Any) -> CoalescingExecutor:
    """Bound each tab's work on ``viser_server`` (idempotent): ``fair_message_consumer`` for
    its connections, a ``CoalescingExecutor`` around its callback pool.

    Call it right after creating the server, before any client connects (each client's GUI takes
    the pool when it is created). The consumer is replaced only for the viser it was written
    against (1.1.x, same signature); otherwise viser's own is kept, with a warning.
    """
    import inspect

    import viser
    from viser.infra import _infra

    current = _infra._message_consumer
    if current is not fair_message_consumer:
        params = list(inspect.signature(current).parameters)
        if viser.__version__.startswith("1.1.") and params == ["websocket", "handle_message",
                                                               "message_class"]:
            _infra._message_consumer = fair_message_consumer
        else:
            print(f"[rpr-lab] viser {viser.__version__}: keeping its message consumer "
                  "(input storms are not coalesced on the wire)", file=sys.stderr)
    ex = viser_server._thread_executor
    if not isinstance(ex, CoalescingExecutor):
        ex = CoalescingExecutor(ex)
        viser_server._thread_executor = ex
    return ex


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
