"""A curious student clicks through the whole GUI: every folder, every option of every dropdown,
every button, every checkbox, every slider (one keyboard step), every number and text input. No
server traceback, no page error, no error in the session.

The controls are discovered from the page, not listed here, so a new control is covered
without editing this file; a minimum count of each kind keeps the test from passing on an empty
or half-built page. Controls that only appear after another choice (the gains of a torque
source, a lesson's buttons) are visited while they are shown. Run on a laptop viewport and on
an emulated phone (Playwright's "iPhone 13").

What is clicked: viser's GUI buttons (``button.mantine-Button-root``: plain buttons, upload
buttons and the buttons of button groups), not viser's own chrome (panel collapse, settings,
notification close, the steppers of number inputs). "Play" runs for a moment and is paused;
the download buttons download (the context accepts downloads); "Load a state file" is given a
valid state file.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

from app.panels.export import panel_of
from app.panels.simulation import SOURCE_LABELS
from rpr_core.lab_state import LabState

pytestmark = [pytest.mark.browser, pytest.mark.slow]

# A folder header that is collapsed: its chevron points down (viser 1.1.1 folder markup).
FOLDED = 'div[style*="cursor: pointer"]:has(> svg.tabler-icon-chevron-down)'

# At least this many of each kind must be found and used (today's GUI has more of each): a test
# that finds nothing must fail.
MIN_COUNTS = {"folder": 14, "button": 20, "dropdown": 7, "option": 22, "checkbox": 8,
              "slider": 10, "number": 30, "text": 6}

# What each torque source shows (app/panels/simulation.py); "computed torque" with the quintic
# reference first, then the sinusoid.
SOURCE_INPUTS = {
    "free": (),
    "constant": ("τ constant [N·m, N, N·m]",),
    "gravity": (),
    "pd_plain": ("q_ref [rad, m, rad]", "Kp [1/s²]", "Kd [1/s]"),
    "pd": ("q_ref [rad, m, rad]", "Kp [1/s²]", "Kd [1/s]", "Model error: m₃ ×"),
    "computed_torque": ("Reference", "q_goal [rad, m, rad]", "Duration [s]", "Kp [1/s²]",
                        "Kd [1/s]", "Model error: m₃ ×"),
}
SINUSOID_INPUTS = ("Centre [rad, m, rad]", "Amplitude [rad, m, rad]", "Frequency [Hz]")
ALL_SOURCE_INPUTS = sorted({lab for labs in SOURCE_INPUTS.values() for lab in labs}
                           | set(SINUSOID_INPUTS))

# Every visible control, described by a stable key and a selector (ids, which survive React's
# re-renders). Number inputs are Mantine NumberInputs (a slider's companion
# field, a parameter, each component of a vector); text inputs are Mantine TextInputs.
DISCOVER_JS = r"""
() => {
  const seen = (e) => e.checkVisibility ? e.checkVisibility() : !!e.getClientRects().length;
  const q = (id) => `[id="${CSS.escape(id)}"]`;
  const out = [];
  const add = (kind, e, key, css, extra) => {
    out.push(Object.assign({kind, key, css, disabled: !!e.disabled}, extra || {}));
  };
  const labelOf = (id) => {
    const l = id ? document.querySelector(`label[for="${CSS.escape(id)}"]`) : null;
    return l ? l.textContent.trim() : '';
  };
  for (const e of document.querySelectorAll('button.mantine-Button-root')) {
    if (!seen(e)) continue;
    const text = e.textContent.trim();
    if (e.id && !e.id.startsWith('rpr-a11y')) {
      add('button', e, 'b:' + e.id + ':' + text, q(e.id), {text});
      continue;
    }
    // Buttons of a button group have no id of their own: by the group's label and their text.
    let r = e.parentElement;
    while (r && !r.querySelector('label')) r = r.parentElement;
    const l = r ? r.querySelector('label') : null;
    add('button', e, 'b:' + (l ? l.textContent.trim() : '') + '/' + text, 'button',
        {text, group: true});
  }
  for (const e of document.querySelectorAll('input.mantine-Select-input')) {
    if (seen(e)) add('dropdown', e, 'd:' + e.id, 'input' + q(e.id),
                     {text: labelOf(e.id), value: e.value});
  }
  for (const e of document.querySelectorAll('input[type=checkbox]')) {
    if (seen(e)) add('checkbox', e, 'c:' + e.id, 'input' + q(e.id), {text: labelOf(e.id)});
  }
  for (const e of document.querySelectorAll('[role=slider]')) {
    const root = e.closest('[id]');
    if (seen(e) && root) add('slider', e, 's:' + root.id, q(root.id) + ' [role=slider]',
                             {text: labelOf(root.id)});
  }
  // Number and text inputs: keyed by their row's label (and place in the row: a vector has
  // three), not by Mantine's generated id, which changes when a folder is re-opened.
  const rowOf = (e) => {
    let r = e.parentElement;
    while (r && !r.querySelector('label')) r = r.parentElement;
    return r;
  };
  const rowKey = (e, sel) => {
    const r = rowOf(e);
    const l = r ? r.querySelector('label') : null;
    const i = r ? [...r.querySelectorAll(sel)].indexOf(e) : 0;
    return [l ? l.textContent.trim() : '', i];
  };
  const numbers = 'input.mantine-NumberInput-input';
  for (const e of document.querySelectorAll(numbers)) {
    if (!seen(e) || e.readOnly || !e.id) continue;
    const [label, i] = rowKey(e, numbers);
    add('number', e, 'n:' + label + '#' + i, 'input' + q(e.id), {text: label, value: e.value});
  }
  const texts = 'input.mantine-TextInput-input, textarea';
  for (const e of document.querySelectorAll(texts)) {
    if (!seen(e) || e.readOnly || !e.id) continue;
    const [label, i] = rowKey(e, texts);
    add('text', e, 't:' + label + '#' + i, e.tagName.toLowerCase() + q(e.id), {text: label});
  }
  return out;
}
"""

LOG = os.environ.get("CLICK_THROUGH_LOG")  # a file: one line per control used, timed
T0 = [time.monotonic()]
SETTLE_MS = 80  # the browser drops a change to another input within 50 ms of the previous one
PHONE_SKIP = ("Download figure pack (zip)",)
CLICK_MS = 20_000  # a button that is still not clickable by then is checked for having gone


class ClickThrough:
    """Visits every control of one tab once (``run``) and counts what it did."""

    def __init__(self, lp: Any, tmp_path: Path, *, skip: tuple[str, ...] = ()) -> None:
        self.lp = lp
        self.skip = skip  # buttons not clicked (by text)
        self.page = lp.page
        self.tmp_path = tmp_path
        self.done: set[str] = set()
        self.counts: Counter[str] = Counter()
        self.skipped: list[str] = []
        self.sources_seen: dict[str, list[str]] = {}

    # --- helpers ----------------------------------------------------------------------------
    def controls(self) -> list[dict[str, Any]]:
        return list(self.page.evaluate(DISCOVER_JS))

    def loc(self, c: dict[str, Any]) -> Any:
        found = self.page.locator(c["css"])
        if c.get("group"):  # a button of a button group: by its text
            found = self.page.get_by_role("button", name=c["text"], exact=True)
            found = found.filter(visible=True)
        return found.first

    def settle(self, timeout: float = 60.0) -> None:
        """Wait until the server has drawn every change and no export is running."""
        self.page.wait_for_timeout(SETTLE_MS)
        self.lp.session.wait_idle(timeout=timeout)
        panel = panel_of(self.lp.session)
        busy = getattr(panel, "_busy", None)
        deadline = time.monotonic() + 180
        while busy is not None and busy.locked() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert busy is None or not busy.locked(), "an export did not finish within 180 s"

    def visible_labels(self) -> set[str]:
        return set(self.page.evaluate(
            "() => [...document.querySelectorAll('label')]"
            ".filter(l => l.checkVisibility()).map(l => l.textContent.trim())"))

    def expand_folders(self) -> None:
        for _ in range(100):
            heads = self.page.locator(FOLDED)
            head = next((heads.nth(i) for i in range(heads.count()) if heads.nth(i).is_visible()),
                        None)
            if head is None:
                return
            head.scroll_into_view_if_needed()
            head.click()
            self.counts["folder"] += 1
            self.page.wait_for_timeout(150)
        raise AssertionError("folders keep collapsing: more than 100 expanded")

    # --- one control of each kind -----------------------------------------------------------
    def use(self, c: dict[str, Any]) -> None:
        kind, key = c["kind"], c["key"]
        el = self.loc(c)
        if not el.is_visible():  # an earlier click took it away (e.g. the other answer choices
            return  # once one is picked); a later pass uses it if it comes back
        self.done.add(key)
        if c.get("disabled"):
            self.skipped.append(f"{kind} {c.get('text', key)!r} (disabled)")
            return
        if kind == "button" and c["text"] in self.skip:
            self.skipped.append(f"{kind} {c['text']!r} (skipped on this device)")
            return
        try:
            getattr(self, f"_use_{kind}")(c, el)
        except PlaywrightTimeoutError:
            if el.is_visible():
                raise
            # Taken away between the check above and the click: a lesson's choice closes once
            # picked, and the page may get that message just after the server went idle.
            self.skipped.append(f"{kind} {c.get('text', key)!r} (gone before its click)")
            return
        if LOG:
            with open(LOG, "a", encoding="utf-8") as f:
                f.write(f"{time.monotonic() - T0[0]:6.1f}s {kind} {c.get('text', '')!r}\n")
        self.counts[kind] += 1
        self.settle()

    def _use_checkbox(self, c: dict[str, Any], el: Any) -> None:
        el.scroll_into_view_if_needed()
        el.click()

    def _use_slider(self, c: dict[str, Any], el: Any) -> None:
        el.scroll_into_view_if_needed()
        el.focus()
        before = el.get_attribute("aria-valuenow")
        el.press("ArrowRight")
        self.page.wait_for_timeout(SETTLE_MS)
        if el.get_attribute("aria-valuenow") == before:  # at its maximum
            el.press("ArrowLeft")

    def _use_number(self, c: dict[str, Any], el: Any) -> None:
        try:
            v = float(str(c.get("value", "")).replace("\u2212", "-"))
        except ValueError:
            v = 0.0
        el.scroll_into_view_if_needed()
        el.fill(f"{v * 1.05 + 0.01:.4g}")
        el.press("Enter")

    def _use_text(self, c: dict[str, Any], el: Any) -> None:
        text = c.get("text", "")
        typed = "0.1, 0.05, -0.2" if text.startswith("Type") else "0.3"
        el.scroll_into_view_if_needed()
        el.fill(typed)
        el.press("Enter")

    def _use_button(self, c: dict[str, Any], el: Any) -> None:
        text = c["text"]
        el.scroll_into_view_if_needed()
        if text == "Load a state file":
            path = self.tmp_path / "curious.json"
            path.write_text(json.dumps(LabState(q=(0.2, 0.1, -0.3)).to_dict()))
            with self.page.expect_file_chooser() as fc:
                el.click()
            fc.value.set_files(str(path))
            return
        el.click(timeout=CLICK_MS)
        if text == "Play":
            self.lp.wait_for(lambda: self.lp.session.simulating, 20, "the simulation to play")
            self.page.wait_for_timeout(1000)
            pause = [x for x in self.controls() if x["kind"] == "button" and x["text"] == "Pause"]
            assert pause, "no Pause button while playing"
            self.done.add(pause[0]["key"])
            self.loc(pause[0]).click()
            self.counts["button"] += 1
            self.lp.wait_for(lambda: not self.lp.session.simulating, 20, "the pause")

    def _open_dropdown(self, el: Any) -> Any:
        """Open the Mantine Select ``el``; its options (a locator)."""
        el.scroll_into_view_if_needed()
        for _ in range(5):
            if el.get_attribute("aria-expanded") != "true":
                el.click()
            try:
                self.lp.wait_for(lambda: el.get_attribute("aria-expanded") == "true"
                                 and el.get_attribute("aria-controls"), 5, "the listbox")
            except AssertionError:
                continue
            listbox = self.page.locator(f'[id="{el.get_attribute("aria-controls")}"]')
            options = listbox.get_by_role("option")
            try:
                options.first.wait_for(state="visible", timeout=5_000)
            except Exception:
                continue
            return options
        raise AssertionError("the dropdown did not open")

    def _pick(self, el: Any, name: str) -> None:
        self._open_dropdown(el).filter(has_text=name).and_(
            self.page.get_by_role("option", name=name, exact=True)).first.click()
        self.page.wait_for_timeout(SETTLE_MS)

    def _use_dropdown(self, c: dict[str, Any], el: Any) -> None:
        """Every option in turn; controls that an option reveals are used while shown; then
        back to the first value (a heavy screenshot size or a lesson is not left chosen)."""
        initial = str(c.get("value", ""))
        names = [str(o.text_content()).strip() for o in self._open_dropdown(el).all()]
        self.page.keyboard.press("Escape")
        assert names, f"dropdown {c.get('text')!r} shows no options"
        before = {x["key"] for x in self.controls()}
        for name in names:
            self._pick(el, name)
            self.counts["option"] += 1
            self.settle()
            if c.get("text") == "Torque source":
                self._check_source(name)
            revealed = [x for x in self.controls()
                        if x["key"] not in before and x["key"] not in self.done]
            self.visit(revealed)
        if initial and initial in names:
            self._pick(el, initial)

    def _check_source(self, name: str) -> None:
        """The inputs of the torque source ``name`` are shown, the others' are not."""
        source = next(k for k, v in SOURCE_LABELS.items() if v == name)
        self.lp.wait_for(lambda: self.lp.session.simulation_spec["source"] == source, 20,
                         f"the session to take the torque source {source}")
        want = set(SOURCE_INPUTS[source])

        def shown() -> bool:
            vis = self.visible_labels() & set(ALL_SOURCE_INPUTS)
            return vis == want

        self.lp.wait_for(shown, 20, f"the inputs of {name!r}: {sorted(want)}")
        self.sources_seen[source] = sorted(want)
        if source == "computed_torque":  # and the sinusoid reference's
            ref = next(x for x in self.controls()
                       if x["kind"] == "dropdown" and x["text"] == "Reference")
            self._pick(self.loc(ref), "sinusoid")
            sin = want - {"q_goal [rad, m, rad]", "Duration [s]"} | set(SINUSOID_INPUTS)
            self.lp.wait_for(lambda: self.visible_labels() & set(ALL_SOURCE_INPUTS) == sin, 20,
                             f"the sinusoid's inputs: {sorted(sin)}")
            self._pick(self.loc(ref), "quintic")
            self.settle()

    # --- the walk ---------------------------------------------------------------------------
    ORDER = ("checkbox", "slider", "number", "text", "dropdown", "button")

    def visit(self, found: list[dict[str, Any]]) -> None:
        for kind in self.ORDER:
            for c in found:
                if c["kind"] == kind and c["key"] not in self.done:
                    self.use(c)

    def run(self) -> None:
        for _ in range(6):  # until a pass finds nothing new
            self.expand_folders()
            new = [c for c in self.controls() if c["key"] not in self.done]
            if not new:
                return
            self.visit(new)
        raise AssertionError("new controls kept appearing after 6 passes")


def _phone_page(browser_pool: Any, lab_server: Any, chromium: Any) -> Any:
    """A tab in an emulated iPhone 13 (its own Chromium process and context)."""
    pw = browser_pool.playwright  # a second sync_playwright cannot start
    browser = pw.chromium.launch(executable_path=chromium.executable, headless=True,
                                 args=list(chromium.args))
    dev = {k: v for k, v in pw.devices["iPhone 13"].items() if k != "default_browser_type"}
    context = browser.new_context(**dev, accept_downloads=True)
    lp = chromium.open_lab(context, lab_server)
    lp.close_browser = browser.close
    return lp


@pytest.mark.parametrize("device", ["laptop", "iPhone 13"])
def test_a_curious_student_clicks_everything(device: str, *, new_lab_page: Callable[..., Any],
                                             browser_pool: Any, lab_server: Any,
                                             chromium: Any, tmp_path: Path, capfd: Any,
                                             caplog: Any) -> None:
    t0 = T0[0] = time.monotonic()
    if device == "laptop":
        lp = new_lab_page()
    else:
        lp = _phone_page(browser_pool, lab_server, chromium)
    try:
        # The figure pack is the slowest button (10-20 s here) and its server work is the same
        # whatever the device: the phone run leaves it to the laptop run.
        walk = ClickThrough(lp, tmp_path, skip=() if device == "laptop" else PHONE_SKIP)
        walk.run()
        walk.settle()
        lp.page.wait_for_timeout(500)  # late callbacks and page errors
        with capfd.disabled():
            print(f"\n[click-through {device}] {dict(walk.counts)} in "
                  f"{time.monotonic() - t0:.0f} s; skipped: {walk.skipped}")
        short = {k: (walk.counts[k], n) for k, n in MIN_COUNTS.items() if walk.counts[k] < n}
        assert not short, f"too few controls found and used (found, minimum): {short}"
        assert set(walk.sources_seen) == set(SOURCE_INPUTS), walk.sources_seen
        assert lp.errors == [], f"page errors: {lp.errors}"
        for s in lab_server.sessions:
            assert s.errors == [], f"session {s.client_id} errors: {s.errors}"
            LabState.from_dict(s.state.to_dict())
    finally:
        if device != "laptop":
            lp.page.context.close()
            lp.close_browser()
    err = capfd.readouterr().err
    # asyncio's and websockets' errors go through logging: under pytest to its log capture.
    logged = [f"{r.name}: {r.getMessage()[:300]}" for r in caplog.records
              if r.levelno >= logging.ERROR or r.exc_info]
    assert not logged, f"server errors logged: {logged[:5]}"
    assert "Traceback" not in err, f"server traceback:\n{err[-4000:]}"
