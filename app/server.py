"""The ``rpr-lab`` server: one viser server, one ``Session`` per browser tab.

Start-up stays quick: no sympy, and the simulation code (scipy) is imported only when a
simulation first starts. Fully offline: viser's share button is hidden and nothing is requested
from outside the machine.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import viser

from app.classroom.hub import close_hub, hub_for
from app.classroom.startup import startup_lines
from app.config import DEFAULT_MAX_SESSIONS, ServerConfig
from app.style import ASSET_FILES
from app.viser_compat import guard_gui_updates, install_input_coalescing, start_viser

if TYPE_CHECKING:
    from app.session import Session

__all__ = ["LabServer", "build_parser", "main", "parse_args"]

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rpr-lab",
        description="Serve the RPR Dynamics Lab (Spong, Problem 7.9) to browsers. "
                    "`rpr-lab export --help` writes figures for lecture notes instead.")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1; 0.0.0.0 for a classroom)")
    p.add_argument("--port", type=int, default=8080,
                   help="port (default 8080; if taken, the next free one)")
    p.add_argument("--lesson", metavar="NAME", default=None, help="open this lesson in every tab")
    p.add_argument("--lesson-seed", metavar="N", type=int, default=None,
                   help="draw every student's lesson instances (varied arms and states, option "
                        "orders) from seed N, so the class works the same ones (default: one "
                        "seed per browser)")
    p.add_argument("--instructor-token", metavar="TOKEN", default=None,
                   help="secret that unlocks the lecturer's controls (at least 12 characters; "
                        "default: a random one)")
    p.add_argument("--presentation", action="store_true",
                   help="larger text and arrows, for a projector")
    p.add_argument("--theme", choices=("light", "dark"), default="light",
                   help="colour theme (default light)")
    arm = p.add_mutually_exclusive_group()
    arm.add_argument("--arm", metavar="NAME", default=None,
                     help="open every tab with this preset arm (rpr, planar-rr, planar-rrr, "
                          "cartesian-ppp, cylindrical-rpp, scara; default rpr, the seed's)")
    arm.add_argument("--arm-file", metavar="ARM.json", default=None,
                     help="open every tab with the arm described in this JSON file (its DH "
                          "table, links, gravity, limits)")
    p.add_argument("--max-sessions", metavar="N", type=int, default=DEFAULT_MAX_SESSIONS,
                   help=f"most browser tabs served at once (default {DEFAULT_MAX_SESSIONS}); "
                        "one more is told the lab is full")
    return p


def _fail(message: str) -> None:
    """One line on stderr (whatever the message holds) and exit status 2, as ``rpr-lab export``
    reports a bad state file."""
    print("rpr-lab: error: " + " ".join(str(message).splitlines()), file=sys.stderr)
    raise SystemExit(2)


def _arm_option(ns: argparse.Namespace) -> Any:
    """The arm of ``--arm NAME`` or ``--arm-file ARM.json`` (validated), or None."""
    if ns.arm is None and ns.arm_file is None:
        return None
    from rpr_core import Arm  # start-up time: the model loads only for --arm / --arm-file

    try:
        if ns.arm is not None:
            return Arm.preset(ns.arm)
        return Arm.from_json(Path(ns.arm_file))
    except (ValueError, RecursionError) as e:  # RecursionError: JSON nested too deeply
        what = "--arm" if ns.arm is not None else f"--arm-file {ns.arm_file!r}"
        _fail(f"{what}: {e if isinstance(e, ValueError) else 'nested too deeply'}")
        raise  # pragma: no cover (_fail exits)


def parse_args(argv: list[str]) -> ServerConfig:
    """Parse command-line arguments into a ``ServerConfig`` (``SystemExit`` on bad input; a bad
    ``--arm`` / ``--arm-file`` exits 2 with one line on stderr)."""
    parser = build_parser()
    ns = parser.parse_args(argv)
    arm = _arm_option(ns)
    if ns.lesson is not None:  # fail at start-up, not in every tab
        from lessons import find_lesson  # start-up time: the lessons load only for --lesson

        try:
            find_lesson(ns.lesson, None)
        except ValueError as e:
            parser.error(f"--lesson: {e}")
    try:
        if ns.lesson_seed is not None and not 0 <= ns.lesson_seed < 2**31:
            raise ValueError("--lesson-seed must be in 0..2147483647")
        return ServerConfig(host=ns.host, port=ns.port, lesson=ns.lesson,
                            lesson_seed=ns.lesson_seed,
                            instructor_token=ns.instructor_token,
                            presentation=ns.presentation, theme=ns.theme,
                            max_sessions=ns.max_sessions, arm=arm)
    except ValueError as e:
        parser.error(str(e))
        raise  # pragma: no cover (parser.error exits)


class LabServer:
    """Owns the ``viser.ViserServer`` and one ``Session`` per connected client.

    Examples
    --------
    ::

        lab = LabServer(ServerConfig(port=0)).start()
        print(lab.url)
        lab.stop()
    """

    _new_session: Callable[[LabServer, viser.ClientHandle], Session]  # set by start()

    def __init__(self, config: ServerConfig | None = None) -> None:
        self.config = config or ServerConfig()
        self.viser: viser.ViserServer | None = None
        self._sessions: dict[int, Session] = {}
        self._building: set[int] = set()  # client ids whose session's panels are being built
        self._departed: set[int] = set()  # client ids that left before their session was made
        self._refused: set[int] = set()  # client ids told that the lab is full
        self._lock = threading.Lock()
        self._session_hooks: list[Callable[[Session], None]] = []
        self._closing_hooks: list[Callable[[Session], None]] = []

    # --- lifecycle ------------------------------------------------------------------------
    def start(self) -> LabServer:
        # viser's server, also serving the math font (app/assets) from the page's origin.
        self.viser = start_viser(files=ASSET_FILES, host=self.config.host,
                                 port=self.config.port, label="RPR Dynamics Lab", verbose=False)
        install_input_coalescing(self.viser)  # bounded work per tab under input storms
        # Start-up time is the time to the first page: the tabs' code (the model, the panels,
        # the lessons) is imported now, while viser already serves the page, not before.
        from app.scene import default_camera
        from app.session import Session
        from rpr_core import RPRParams

        self._new_session = Session
        self.viser.gui.configure_theme(control_width="large", show_share_button=False,
                                       dark_mode=self.config.theme == "dark")
        self.viser.scene.set_up_direction("+y")
        # The book's face-on view for new tabs and for viser's own "reset view".
        cam = default_camera(RPRParams())
        ic = self.viser.initial_camera
        ic.up = cam.up
        ic.position = cam.position
        ic.look_at = cam.look_at
        self.viser.on_client_connect(self._on_connect)
        self.viser.on_client_disconnect(self._on_disconnect)
        return self

    def stop(self) -> None:
        with self._lock:
            sessions = list(self._sessions.values())
            self._sessions.clear()
        for s in sessions:
            s.close()
        close_hub(self)
        if self.viser is not None:
            self.viser.stop()
            self.viser = None

    def __enter__(self) -> LabServer:
        return self.start() if self.viser is None else self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    @property
    def port(self) -> int:
        assert self.viser is not None, "server not started"
        return self.viser.get_port()

    @property
    def url(self) -> str:
        host = self.config.host
        if host in ("0.0.0.0", "::", ""):
            host = "localhost"
        return f"http://{host}:{self.port}/"

    # --- sessions -------------------------------------------------------------------------
    @property
    def sessions(self) -> list[Session]:
        """The sessions of the tabs connected now."""
        with self._lock:
            return list(self._sessions.values())

    def session(self, client_id: int) -> Session | None:
        with self._lock:
            return self._sessions.get(client_id)

    def on_session(self, hook: Callable[[Session], None]) -> None:
        """Call ``hook(session)`` for every new session (after its panels are built)."""
        self._session_hooks.append(hook)

    def on_session_closed(self, hook: Callable[[Session], None]) -> None:
        """Call ``hook(session)`` when a tab disconnects."""
        self._closing_hooks.append(hook)

    def wait_for_sessions(self, n: int, timeout: float = 20.0) -> list[Session]:
        """Block until at least ``n`` sessions are built (tests); return them."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            ready = [s for s in self.sessions if s.ready]
            if len(ready) >= n:
                return ready
            time.sleep(0.02)
        raise TimeoutError(f"{n} session(s) not ready after {timeout} s")

    @property
    def refused_count(self) -> int:
        """Tabs connected now that were told the lab is full."""
        with self._lock:
            return len(self._refused)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        """Build the tab's session (viser's thread pool; ``_on_disconnect`` may run meanwhile).

        A tab over ``config.max_sessions`` gets a message instead. A tab that leaves while its
        panels are built is closed once they are (the hooks that registered it, e.g. with the
        classroom hub, have run by then), so nothing of it stays behind.
        """
        cid = client.client_id
        with self._lock:
            if cid in self._departed:  # it left before we got here
                self._departed.discard(cid)
                return
            full = len(self._sessions) >= self.config.max_sessions
            if full:
                self._refused.add(cid)
            else:
                session = self._new_session(self, client)
                self._sessions[cid] = session
                self._building.add(cid)
        if full:
            self._refuse(client)
            return
        try:
            guard_gui_updates(client)  # only what viser's browser sends reaches the inputs
            session.build()
            for hook in self._session_hooks:
                hook(session)
        except Exception as e:  # one tab's failure must not take the server down
            print(f"[rpr-lab] session {cid} failed to build: {e!r}", file=sys.stderr)
            traceback.print_exc()
        with self._lock:
            self._building.discard(cid)
            left = self._sessions.get(cid) is not session
        if left:
            self._close_session(session)
        else:
            session.start()

    def _refuse(self, client: viser.ClientHandle) -> None:
        """Tell a tab over the cap that the lab is full: one message, no session."""
        n = self.config.max_sessions
        try:
            client.gui.add_html(
                '<div style="padding:1em;font-size:1.1em" data-lab-full="1">'
                "<strong>The lab is full.</strong><br>"
                f"This server already serves {n} tab{'s' if n != 1 else ''}, the most it "
                "takes. Close a tab you do not need, or reload this page in a minute.</div>")
            client.flush()
        except Exception as e:  # it left already
            print(f"[rpr-lab] could not tell tab {client.client_id} the lab is full: {e!r}",
                  file=sys.stderr)

    def _close_session(self, session: Session) -> None:
        for hook in self._closing_hooks:
            try:
                hook(session)
            except Exception as e:
                print(f"[rpr-lab] close hook failed: {e!r}", file=sys.stderr)
        session.close()

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        with self._lock:
            if cid in self._refused:
                self._refused.discard(cid)
                return
            session = self._sessions.pop(cid, None)
            if session is None:
                self._departed.add(cid)  # _on_connect has not run yet: it makes nothing
                return
            if cid in self._building:
                return  # _on_connect closes it once its panels are built
        self._close_session(session)


def main(argv: list[str] | None = None) -> None:
    """Run the lab until Ctrl-C."""
    config = parse_args(sys.argv[1:] if argv is None else list(argv))
    lab = LabServer(config).start()
    try:
        print("\n".join(startup_lines(lab)), flush=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        link = hub_for(lab).link_file
        lab.stop()
        if link is not None:  # the lecturer's link is only good while this server runs
            link.unlink(missing_ok=True)
            if link.parent.name.startswith("rpr-lab-"):  # our own temporary directory
                try:
                    link.parent.rmdir()
                except OSError:
                    pass
