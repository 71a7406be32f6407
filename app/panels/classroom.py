"""Classroom panel: "follow the lecturer" for students; sign-in, "follow me" and joining for the
lecturer.

Every tab starts as a student: a status line ("Following the lecturer" / "Exploring on your
own"), one button to detach or re-attach, and a small sign-in form. A correct token
(``app.classroom``) turns the tab into the lecturer's: only then are the lecturer's controls
created (student tabs never have them): the "follow me" switch, how many students are connected
and follow, "send my view now", and the URL and QR code students should open.

The lecturer's link ``...?token=...`` works through a tiny bridge: an ``<img onerror>`` handler
(``gui.add_html`` content runs inline handlers, not ``<script>``) copies the token from the address
into the sign-in field, removes it from the address bar (it must not show on a projector), and
presses "Sign in as lecturer". Callbacks only call the hub; the panel redraws when the hub says
something changed.

A tab that signs in stores the hub's per-run resume credential (not the token) in the browser's
localStorage (viser's ``client.local_storage``, key ``RESUME_KEY``). Every new tab of that browser
reads it in the background and, if it is right, signs in again by itself: a lecturer whose Wi-Fi
drops or who reloads the page is the lecturer again without typing the token on the projected
screen. A wrong one (an earlier run's) counts as an attempt and is removed.
"""

from __future__ import annotations

import html
import sys
import threading
from typing import TYPE_CHECKING, Any

from app.classroom.hub import ClassroomHub, hub_for
from app.classroom.lan import join_url, qr_svg
from app.panels._live import check_labels, fill_input_js, page_script_html
from app.tab import CLASSROOM

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["RESUME_KEY", "SIGN_IN_LABEL", "TOKEN_LABEL", "ClassroomPanel", "build",
           "token_bridge_html"]

RESUME_KEY = "rpr-lab-lecturer-resume"  # localStorage key of the hub's resume credential
RESUME_READ_TIMEOUT = 10.0  # [s] a browser answers in milliseconds; a tab may leave first

TOKEN_LABEL = "Lecturer token"
SIGN_IN_LABEL = "Sign in as lecturer"
DETACH_LABEL = "Detach: explore on my own"
ATTACH_LABEL = "Re-attach to the lecturer"
START_LABEL = "Start “follow me”"
STOP_LABEL = "Stop “follow me”"
PUSH_LABEL = "Send my view (with camera) now"


def token_bridge_html(field: str = TOKEN_LABEL, button: str = SIGN_IN_LABEL) -> str:
    """HTML whose inline handler signs in with the page's ``?token=`` (once per page load).

    It takes the token out of the address bar first, then types it into the input labelled
    ``field`` (native setter + ``input`` event, which React notices) and, once that update has
    reached the server, clicks the button ``button``.
    """
    check_labels(field, button)
    js = (
        "(function(){if(window.__rprLabToken){return;}window.__rprLabToken=1;"
        "var m=/[?&]token=([^&#]*)/.exec(window.location.search);if(!m){return;}"
        "var tok;try{tok=decodeURIComponent(m[1]);}catch(e){tok=m[1];}"
        "try{var q=window.location.search.replace(/([?&])token=[^&#]*(&|$)/,"
        "function(_,a,b){return b?a:'';});"
        "history.replaceState(history.state,'',window.location.pathname+q+window.location.hash);"
        "}catch(e){}"
        "var find=function(tag,text){return Array.prototype.find.call("
        "document.getElementsByTagName(tag),function(e){return e.textContent.trim()===text;});};"
        + fill_input_js(field, "tok", then=(
            f"setTimeout(function(){{var k=find('button','{button}');if(k){{k.click();}}}},400);"))
        + "})()"
    )
    return page_script_html(js, "token bridge")


class ClassroomPanel:
    """The Classroom folder of one tab."""

    def __init__(self, session: Session, hub: ClassroomHub) -> None:
        self.session = session
        self.hub = hub
        self._lock = threading.RLock()
        self._shown: dict[str, Any] = {}
        self.lecturer_built = False
        gui = session.client.gui
        with gui.add_folder("Classroom", expand_by_default=True) as folder:
            self.folder = folder
            self.status = gui.add_html("")
            self.follow_button = gui.add_button(DETACH_LABEL, hint="Follow the lecturer's view, "
                                                "or explore the arm on your own")
            with gui.add_folder("Lecturer sign-in", expand_by_default=False) as signin:
                self.signin = signin
                self.token = gui.add_text(TOKEN_LABEL, "", hint="The token rpr-lab printed at "
                                          "start-up (or open the lecturer's link)")
                self.signin_button = gui.add_button(SIGN_IN_LABEL)
                self.signin_msg = gui.add_html("")
            gui.add_html(token_bridge_html())
        # Lecturer controls, created on sign-in only.
        self.summary: Any = None
        self.broadcast_button: Any = None
        self.push_button: Any = None
        self.join: Any = None
        self.follow_button.on_click(lambda _: self._toggle_follow())
        self.signin_button.on_click(lambda _: self._sign_in())
        hub.register(session)
        hub.watch(session, self.refresh)
        self.refresh()

    # --- callbacks ------------------------------------------------------------------------
    def _toggle_follow(self) -> None:
        if self.hub.attached(self.session):
            self.hub.detach(self.session)
        else:
            self.hub.attach(self.session)

    def _sign_in(self) -> None:
        value = str(self.token.value)
        try:
            ok = self.hub.sign_in(self.session, value)
        except PermissionError as e:
            self._set_msg(str(e))
            return
        self.token.value = ""  # type: ignore[misc]  # never leave the token on screen
        if not ok:
            self._set_msg("That is not the lecturer's token; you stay a student.")
            return
        self._set_msg("")
        self._remember()
        self._build_lecturer()
        self.refresh()

    def _remember(self) -> None:
        """Keep the resume credential in this browser (signs a reconnecting tab in again)."""
        try:
            self.session.client.local_storage.set_item(RESUME_KEY, self.hub.resume_secret)
        except Exception as e:  # a closing tab; resuming is a convenience
            print(f"[rpr-lab] classroom: could not store the sign-in: {e!r}", file=sys.stderr)

    def resume(self) -> None:
        """Sign in with the browser's stored resume credential, if any (background thread)."""
        storage = self.session.client.local_storage
        try:
            stored = storage.get_item(RESUME_KEY, timeout=RESUME_READ_TIMEOUT)
        except Exception:  # localStorage blocked, or the tab left already
            return
        if not stored:
            return
        try:
            ok = self.hub.sign_in(self.session, stored, resume=True)
        except (PermissionError, KeyError):  # locked out for now, or the tab left
            return
        if not ok:  # an earlier run's: forget it
            try:
                storage.remove_item(RESUME_KEY)
            except Exception:
                pass
            return
        self._build_lecturer()
        self.refresh()

    def _toggle_broadcast(self) -> None:
        try:
            if self.hub.broadcaster() is self.session:
                self.hub.stop_broadcast(self.session)
            else:
                self.hub.start_broadcast(self.session)
        except PermissionError as e:  # not reachable from a student tab: no such button there
            self.session.notify("Not allowed", str(e), color="red")

    def _push_now(self) -> None:
        try:
            self.hub.push_now(self.session)
        except PermissionError as e:
            self.session.notify("Not sent", str(e), color="yellow")

    def _set_msg(self, text: str) -> None:
        self.signin_msg.content = (f'<div class="rpr"><div class="msg">{html.escape(text)}'
                                   "</div></div>" if text else "")

    # --- what the Lessons panel asks (app.tab.ClassroomLink) ------------------------------
    def following(self) -> bool:
        """True while the lecturer drives this tab's view."""
        return self.hub.following(self.session)

    def lessons_changed(self) -> None:
        """A lesson step was opened or solved in this tab: redraw the lecturers' counts."""
        self.hub.lessons_changed()

    # --- the lecturer's controls ----------------------------------------------------------
    def _build_lecturer(self) -> None:
        with self._lock:
            if self.lecturer_built or not self.hub.is_lecturer(self.session):
                return
            self.lecturer_built = True
            gui = self.session.client.gui
            self.follow_button.visible = False
            self.signin.visible = False
            with self.folder:
                self.summary = gui.add_html("")
                self.lesson_counts = gui.add_html("")
                self.broadcast_button = gui.add_button(
                    START_LABEL, color="green", hint="Every attached student's view follows "
                    "yours: state, parameters, view options, lesson step, simulation")
                self.push_button = gui.add_button(PUSH_LABEL, disabled=True,
                                                  hint="Re-sync every follower, camera included")
                self.join = gui.add_html(self._join_html())
            self.broadcast_button.on_click(lambda _: self._toggle_broadcast())
            self.push_button.on_click(lambda _: self._push_now())

    def _join_html(self) -> str:
        server = self.session.server
        url = join_url(server.config.host, server.port)
        local = url.startswith(("http://127.", "http://[::1]"))
        note = ('<div class="note">Bound to this machine only: start with '
                "<code>rpr-lab --host 0.0.0.0</code> so students can join.</div>" if local else "")
        return ('<div class="rpr"><strong>Students open</strong><br>'
                f'<code data-classroom="join-url" style="font-size:1.15em">{html.escape(url)}'
                f"</code>{note}"
                '<div data-classroom="qr" style="background:#fff;display:inline-block;'
                f'padding:4px;margin-top:.3em;line-height:0">{qr_svg(url)}</div></div>')

    # --- drawing --------------------------------------------------------------------------
    def _set(self, key: str, handle: Any, attr: str, value: Any) -> None:
        if self._shown.get(key) != value:
            self._shown[key] = value
            setattr(handle, attr, value)

    def refresh(self) -> None:
        """Redraw from the hub (any thread)."""
        hub, s = self.hub, self.session
        with self._lock:
            try:
                lecturer = hub.is_lecturer(s)
                attached = hub.attached(s)
            except KeyError:  # the tab left
                return
            live = hub.broadcasting
            if lecturer:
                if not self.lecturer_built:
                    self._build_lecturer()
                mine = hub.broadcaster() is s
                students, following = hub.counts()
                state = ("<span class=\"ok\">“follow me” is on</span>" if mine else
                         "“follow me” is off" if not live else
                         "another lecturer tab is broadcasting")
                self._set("status", self.status, "content",
                          '<div class="rpr" data-classroom-role="lecturer"><strong>Lecturer'
                          "</strong> · you can drive every student's view.</div>")
                self._set("summary", self.summary, "content",
                          f'<div class="rpr" data-classroom-students="{students}" '
                          f'data-classroom-following="{following}">'
                          f'<span style="font-size:1.2em"><strong>{students}</strong> '
                          f'student{"s" if students != 1 else ""} connected · '
                          f"<strong>{following}</strong> following</span><br>{state}</div>")
                self._set("lessons", self.lesson_counts, "content",
                          lesson_counts_html(hub.lesson_counts()))
                self._set("bcast_label", self.broadcast_button, "label",
                          STOP_LABEL if mine else START_LABEL)
                self._set("bcast_color", self.broadcast_button, "color",
                          "red" if mine else "green")
                self._set("push_disabled", self.push_button, "disabled", not mine)
                return
            if attached and live:
                text = ('<span class="ok">Following the lecturer</span>: your view moves with '
                        "theirs. Change anything to explore on your own.")
                mode = "following"
            elif attached:
                text = ("Attached: you will follow the lecturer when they share their view. "
                        "Until then, explore freely.")
                mode = "waiting"
            else:
                text = ("Exploring on your own." + (" The lecturer is sharing their view: "
                                                    "re-attach to follow it." if live else ""))
                mode = "detached"
            self._set("status", self.status, "content",
                      f'<div class="rpr" data-classroom-role="student" '
                      f'data-classroom-mode="{mode}">{text}</div>')
            self._set("follow_label", self.follow_button, "label",
                      DETACH_LABEL if attached else ATTACH_LABEL)
            self._set("follow_color", self.follow_button, "color",
                      None if attached else "blue")


def lesson_counts_html(counts: dict[str, dict[int, tuple[int, int, tuple[str, ...]]]]) -> str:
    """The lecturer's live table: per lesson step, students on it and students who solved it
    (counts only; nicknames where students chose one, escaped)."""
    if not counts:
        return ('<div class="rpr" data-classroom-lessons="0"><span class="note">No student has '
                "opened a lesson yet.</span></div>")
    rows = []
    for name, steps in counts.items():
        for k, (on, solved, nicks) in steps.items():
            who = f' <span class="note">{html.escape(", ".join(nicks))}</span>' if nicks else ""
            rows.append(f'<tr data-classroom-step="{html.escape(name)}:{k + 1}">'
                        f"<td>{html.escape(name)}</td><td>{k + 1}</td>"
                        f'<td class="num">{on}</td><td class="num">{solved}</td>'
                        f"<td>{who}</td></tr>")
    return ('<div class="rpr" data-classroom-lessons="1"><strong>Lessons</strong>'
            "<table><tr><th>lesson</th><th>step</th><th>on it</th><th>solved</th><th></th></tr>"
            + "".join(rows) + "</table></div>")


def build(session: Session) -> None:
    """Add the Classroom folder, register the tab with the server's hub, and sign in again in
    the background if the browser keeps a right resume credential."""
    panel = ClassroomPanel(session, hub_for(session.server))
    session.registry.add(CLASSROOM, panel)
    threading.Thread(target=panel.resume, name="classroom-resume", daemon=True).start()
