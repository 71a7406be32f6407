"""In headless Chromium: text from a link, a field or a file stays text.

Each test takes one text path (a state link opened by URL, one pasted into "Open state link",
state JSON pasted there, a state file uploaded, typed q / q̇ / q̈, a parameter field, a lesson's
numeric answer, the lecturer-token field) and tries every payload of ``hostile_text.PAYLOADS`` on
it, plus short ones that would still run after the message cuts the value to an excerpt. After
each payload: no dialog, ``window.__pwned`` unset, no injected element (an iframe, a style, an
``img[src=x]``, a ``javascript:`` link, markdown bold), the quoted excerpt shown literally where
the message quotes it. After each path: the panels are there, a slider still moves the numbers, no
page error and no server error.
"""

from __future__ import annotations

import json
import time
import urllib.parse
from typing import Any

import pytest
from hostile_text import LONG, PAYLOADS

from app.classroom.hub import hub_for
from app.panels.classroom import SIGN_IN_LABEL, TOKEN_LABEL
from app.panels.export import MAX_STATE_FILE_BYTES, OPEN_LINK_LABEL, panel_of
from app.tab import CLASSROOM, LESSONS
from rpr_core._excerpt import excerpt
from rpr_core.lab_state import LabState

pytestmark = pytest.mark.browser

# Short enough to survive the 40-character excerpt whole: they would run if it were not escaped.
SHORT = {
    "svg onload": "<svg onload=window.__pwned=1>",
    "img onerror short": "<img src=x onerror=__pwned=1>",
    "style short": "<style>body{display:none}",
}
ALL = {**PAYLOADS, **SHORT}
# Where two inputs share one code path, the second gets these few only (the module's time).
FEW = {k: ALL[k] for k in ("svg onload", "img onerror short", "long")}

# What an injection leaves in the page (counted once before the payloads, compared after each).
PROBE_JS = """() => {
  const n = (sel) => document.querySelectorAll(sel).length;
  const withText = (sel, t) => [...document.querySelectorAll(sel)]
      .filter((e) => e.textContent.includes(t)).length;
  return {
    pwned: typeof window.__pwned !== "undefined",
    iframes: n("iframe"),
    img_x: n('img[src="x"]'),
    styles: withText("style", "display:none"),
    scripts: withText("script", "__pwned"),
    js_links: n('a[href^="javascript"]'),
    bold_b: [...document.querySelectorAll("strong, b")]
        .filter((e) => e.textContent.trim() === "b").length,
    body_shown: getComputedStyle(document.body).display !== "none",
  };
}"""


class Guard:
    """Dialogs, injected elements and page errors of one tab, against a clean baseline."""

    def __init__(self, lp: Any) -> None:
        self.lp = lp
        self.dialogs: list[str] = []
        lp.page.on("dialog", self._dialog)
        self.baseline = lp.page.evaluate(PROBE_JS)
        assert not self.baseline["pwned"] and self.baseline["body_shown"]

    def _dialog(self, dialog: Any) -> None:
        self.dialogs.append(dialog.message)
        dialog.dismiss()

    def check(self, what: str) -> None:
        self.lp.page.wait_for_timeout(100)  # an onerror / onload runs a task later
        now = self.lp.page.evaluate(PROBE_JS)
        assert now == self.baseline, (what, now)
        assert self.dialogs == [], (what, self.dialogs)
        assert self.lp.errors == [], (what, self.lp.errors)


def _body_text(lp: Any) -> str:
    return str(lp.page.evaluate("() => document.body.innerText"))


def shown_literally(lp: Any, text: str, what: str) -> None:
    """Wait until the page shows ``text`` as text."""
    lp.wait_for(lambda: text in _body_text(lp), 30, f"{what}: {text[:60]!r} shown as text")


def intact(lp: Any, session: Any) -> None:
    """The panels are there and a slider still moves the numbers; no error on either side."""
    page = lp.page
    page.locator('[data-k="tau1"]').first.wait_for(state="attached", timeout=30_000)
    for label in ("Type q", "q₁ [rad]"):
        lp.label_for(label)
    before = session.state.q[0]
    tau1 = page.locator('[data-k="tau1"]').first
    shown = tau1.get_attribute("data-v")  # full precision: cos(q1) is flat at q1 = 0
    lp.press_slider("q₁ [rad]", "ArrowRight" if before < 3.0 else "ArrowLeft")
    lp.wait_for(lambda: session.state.q[0] != before, 30, "the slider to move q1")
    lp.wait_for(lambda: tau1.get_attribute("data-v") != shown, 30, "τ1 to follow the slider")
    assert lp.errors == []
    assert session.errors == []


def _wait_status(lp: Any, panel: Any, what: str) -> str:
    """The Export panel's next status line (cleared before the action)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        content = str(panel.status.content)
        if content and "Preparing" not in content:
            return content
        lp.page.wait_for_timeout(50)  # not time.sleep: Playwright's events keep flowing
    page = lp.page.evaluate("() => [location.href.slice(0, 60), window.__rprLabLink, "
                            "document.querySelectorAll('label').length, document.hidden]")
    raise AssertionError(f"{what}: no answer in the Export panel "
                         f"(link field: {str(panel.open_link.value)[:80]!r}; page: {page})")


def _open_export(lp: Any) -> None:
    lp.open_folder("Export", probe='label:has-text("Open state link")')


def _theme_state(payload: str) -> str:
    data = LabState().to_dict()
    data["view"]["theme"] = payload
    return json.dumps(data, separators=(",", ":"))


# --- state links -----------------------------------------------------------------------------
def _url_cases() -> list[tuple[str, str, list[str]]]:
    """(what, state JSON, excerpts the message quotes): every payload, in 4 page loads.

    The message names up to 5 unknown fields, each as an excerpt: one load tries 5 payloads.
    """
    names = sorted({**ALL, "long": LONG[:2000]}.values())  # a link of ~8 KB is refused
    fields = [names[:5], names[5:]]
    cases = [(f"unknown fields {i}", json.dumps(dict.fromkeys(group, 1)),
              [excerpt(n) for n in group]) for i, group in enumerate(fields)]
    for payload in (ALL["svg script"], LONG[:2000]):
        cases.append((f"theme {payload[:12]}", _theme_state(payload), [excerpt(payload)]))
    return cases


def test_state_link_opened_by_url(new_lab_page: Any, lab_server: Any) -> None:
    """A link whose state quotes payloads back runs nothing, and shows them as text."""
    lp = new_lab_page()
    lp.page.set_viewport_size({"width": 1000, "height": 720})
    guard = Guard(lp)
    for what, state, quoted in _url_cases():
        # (no token= beside it: the token bridge's update would race the link bridge's one)
        query = urllib.parse.urlencode({"state": state})
        old = {s.client_id for s in lab_server.sessions}
        lp.page.goto(f"{lab_server.url}?fixedDpr=0.5&{query}")
        lp.page.bring_to_front()  # a background tab gets no animation frames
        session = None
        deadline = time.monotonic() + 60
        while session is None and time.monotonic() < deadline:
            new = [s for s in lab_server.sessions if s.client_id not in old and s.ready]
            session = new[0] if new else None
            lp.page.wait_for_timeout(50)
        assert session is not None, what
        status = _wait_status(lp, panel_of(session), what)
        assert "Could not load the state link" in status, (what, status)
        assert session.state == LabState(), what  # nothing applied
        for text in quoted:  # in the notification and the status line, as text
            shown_literally(lp, text, what)
        guard.check(f"url {what}")
        assert session.errors == [], what
    intact(lp, session)


def test_state_link_and_json_pasted(shared_lab_page: Any) -> None:
    lp = shared_lab_page
    panel = panel_of(lp.session)
    _open_export(lp)
    guard = Guard(lp)
    for name, payload in ALL.items():
        link = f"http://127.0.0.1:1/?{urllib.parse.urlencode({'state': _theme_state(payload)})}"
        forms = [("json", _theme_state(payload)), ("field name", json.dumps({payload: 1}))]
        if name in FEW:  # the link goes through state_from_text to the same LabState.from_json
            forms += [("link", link), ("raw", payload)]
        for form, text in forms:
            panel.status.content = ""  # so that the same message again is noticed
            lp.type_into(OPEN_LINK_LABEL, text)
            status = _wait_status(lp, panel, f"{name} {form}")
            assert "Could not load the state link" in status, (name, form, status)
            assert lp.session.state == LabState(), (name, form)
            if form != "raw":
                shown_literally(lp, excerpt(payload), f"{name} {form}")
            guard.check(f"pasted {name} {form}")
    intact(lp, lp.session)


# --- state files -----------------------------------------------------------------------------
def test_state_file_uploaded(shared_lab_page: Any) -> None:
    lp = shared_lab_page
    panel = panel_of(lp.session)
    _open_export(lp)
    guard = Guard(lp)
    button = lp.page.get_by_role("button", name="Load a state file", exact=True).first
    button.wait_for(state="attached", timeout=60_000)
    chooser = lp.page.locator(f'[id="file_upload_{button.get_attribute("id")}"]')
    good = LabState(q=(0.3, 0.1, -0.2)).to_json().encode()
    for name, payload in ALL.items():
        file_name = payload.replace("/", "∕")[:200] + ".json"  # a name cannot hold "/"
        kinds = [("name", good)]
        if name in FEW:  # the content takes the pasted JSON's path (LabState.from_json)
            kinds.append(("content", _theme_state(payload).encode()))
        for kind, content in kinds:
            panel.status.content = ""
            chooser.set_input_files(files=[{"name": file_name, "mimeType": "application/json",
                                            "buffer": content}], timeout=60_000)
            status = _wait_status(lp, panel, f"{name} {kind}")
            if kind == "name":
                assert "Loaded" in status, (name, status)
                assert lp.session.state.q == (0.3, 0.1, -0.2)
                shown_literally(lp, excerpt(panel.upload.value.name), f"file name {name}")
            elif len(content) > MAX_STATE_FILE_BYTES:
                assert "a state file is at most" in status, (name, status)
            else:
                assert "Could not load the state file" in status, (name, status)
                shown_literally(lp, excerpt(payload), f"file content {name}")
            guard.check(f"upload {name} {kind}")
    intact(lp, lp.session)


# --- typed values ----------------------------------------------------------------------------
def test_typed_joint_values(shared_lab_page: Any) -> None:
    lp = shared_lab_page
    guard = Guard(lp)
    for label, payloads in (("Type q", ALL), ("Type q̇", FEW), ("Type q̈", FEW)):
        for name, payload in {**payloads, "huge": "1, 0.1, 1" + "0" * 400}.items():
            text = payload if name == "huge" else f"0, 0.1, {payload}"
            lp.type_into(label, text)
            if name == "huge" or " " not in payload.strip() and "," not in payload:
                quoted = excerpt(text.split(", ")[-1].strip())
                shown_literally(lp, f"{quoted} is not", f"{label} {name}")
            else:
                shown_literally(lp, "the previous value is kept", f"{label} {name}")
            assert lp.session.state == LabState(), (label, name)
            guard.check(f"{label} {name}")
    intact(lp, lp.session)


def test_parameter_field(shared_lab_page: Any) -> None:
    lp = shared_lab_page
    label = "m₁ (link 1 mass) [kg]"
    lp.open_folder("Parameters", probe='label:has-text("m₁ (link 1 mass)")')
    guard = Guard(lp)
    for name, payload in {**ALL, "huge": "1" + "0" * 400}.items():
        lp.type_into(label, payload)
        lp.page.wait_for_timeout(300)
        lp.session.wait_idle()
        m1 = lp.session.state.params.m1
        assert m1 == 1.0 or 0 < m1 < 1e6, (name, m1)  # the browser keeps only digits
        guard.check(f"parameter {name}")
        lp.session.set_params(LabState().params)
    intact(lp, lp.session)


def test_lesson_numeric_answer(shared_lab_page: Any) -> None:
    from lessons import find_lesson

    lp = shared_lab_page
    lessons = lp.session.registry.get(LESSONS)
    lessons.open(find_lesson("03-inertia-matrix", lessons.lessons), 0)
    lp.session.wait_idle()
    lp.open_folder("Lessons", probe='label:has-text("Your answer")')
    guard = Guard(lp)
    for name, payload in {**ALL, "huge": "1" + "0" * 400}.items():
        lp.type_into("Your answer", payload)
        lp.wait_for(lambda: 'data-lesson-status="wrong"' in lessons.status.content, 30,
                    f"answer {name} checked")
        text = payload.strip()
        quoted = excerpt(text) if name != "markdown" else "is not a number"
        shown_literally(lp, quoted if len(text) > 40 or name == "huge" else text[:30],
                        f"answer {name}")
        guard.check(f"answer {name}")
        lessons.feedback = ""
        lessons._status = ""
    lessons.close_lesson()
    lp.session.apply(LabState())  # the lesson's set-up has g = 0: τ1 would not follow q1
    lp.session.wait_idle()
    intact(lp, lp.session)


def test_token_field(shared_lab_page: Any, lab_server: Any) -> None:
    lp = shared_lab_page
    lp.open_folder("Lecturer sign-in", probe=f'label:has-text("{TOKEN_LABEL}")')
    panel = lp.session.registry.get(CLASSROOM)
    guard = Guard(lp)
    for name, payload in ALL.items():
        panel.signin_msg.content = ""
        lp.type_into(TOKEN_LABEL, payload)
        lp.page.wait_for_timeout(80)
        lp.button(SIGN_IN_LABEL).click()
        lp.wait_for(lambda: panel.signin_msg.content != "", 30, f"token {name} refused")
        assert not hub_for(lab_server).is_lecturer(lp.session), name
        # refused without quoting it (wrong, or too many wrong ones from this address)
        shown_literally(lp, "you stay a student" if "not the lecturer" in
                        panel.signin_msg.content else "too many wrong tokens", f"token {name}")
        lp.wait_for(lambda: lp.input_for(TOKEN_LABEL).input_value() == "", 30,
                    f"token {name} cleared from the field")
        guard.check(f"token {name}")
    intact(lp, lp.session)
