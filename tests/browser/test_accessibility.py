"""WCAG 2.1 AA in the browser: axe-core, the keyboard, the arm in words.

- axe-core's WCAG 2.0/2.1 A and AA rules find no serious or critical violation with every panel
  expanded, in the light and the dark theme, with a lesson open, in presentation mode, and on
  another arm than the seed's (the SCARA, its formulas derived). Each run's violations go to
  ``test-artifacts/axe-<state>.json``.
- Tab alone reaches every control of the page in panel order (a collapsed folder is opened with
  Enter on its header, as a keyboard user would); arrow keys on a focused scrolling equation
  scroll it and leave the camera alone, as on a slider (tests/browser/test_app_view.py).
- The polite live region that describes the arm follows a slider moved with the keyboard.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.tab import LESSONS

pytestmark = pytest.mark.browser

AXE_OPTIONS = {"runOnly": {"type": "tag", "values": ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"]}}
BLOCKING = ("serious", "critical")

# Folder headers the page script made buttons (app.theme A11Y_SCRIPT), visible and collapsed.
_EXPAND_JS = """() => {
  let n = 0;
  for (const h of document.querySelectorAll('[data-rpr-folder][aria-expanded="false"]')) {
    if (h.getClientRects().length && !h.closest('[inert],[aria-hidden="true"]')) { h.click(); n++; }
  }
  return n;
}"""
# Every control a keyboard user must reach: visible, not inside a collapsed folder.
_CONTROLS_JS = """() => {
  const sel = '[role="slider"],input:not([type="hidden"]),textarea,select,button,' +
              '[role="button"],[tabindex="0"]';
  return Array.from(document.querySelectorAll(sel)).filter(e =>
      e.getClientRects().length && !e.disabled && e.tabIndex >= 0 &&
      !e.closest('[inert],[aria-hidden="true"]') && getComputedStyle(e).visibility !== 'hidden'
  ).map(e => {
    if (!e.dataset.kbId) { e.dataset.kbId = 'c' + (window.__kbN = (window.__kbN || 0) + 1); }
    const by = (e.getAttribute('aria-labelledby') || '').split(/\\s+/).filter(Boolean)
        .map(i => (document.getElementById(i) || {}).textContent || '').join(' ');
    const label = e.getAttribute('aria-label') || by ||
        (e.labels && e.labels.length ? e.labels[0].textContent : '') ||
        e.getAttribute('title') || e.textContent;
    return {id: e.dataset.kbId, tag: e.tagName, role: e.getAttribute('role') || '',
            name: (label || '').trim().slice(0, 60)};
  });
}"""
_FOCUSED_JS = """() => {
  const e = document.activeElement;
  if (!e || e === document.body) { return null; }
  if (!e.dataset.kbId) { e.dataset.kbId = 'c' + (window.__kbN = (window.__kbN || 0) + 1); }
  return {id: e.dataset.kbId, folder: e.hasAttribute('data-rpr-folder'),
          expanded: e.getAttribute('aria-expanded'), tag: e.tagName};
}"""


def _expand_all(lp: Any) -> None:
    page = lp.page
    page.wait_for_timeout(400)  # the page script's first scan
    for _ in range(8):
        if not page.evaluate(_EXPAND_JS):
            break
        page.wait_for_timeout(500)  # folder transition, then the script's rescan
    page.wait_for_timeout(600)


def _axe(lp: Any, name: str, artifacts_dir: Path) -> list[dict[str, Any]]:
    from axe_playwright_python.sync_playwright import Axe

    _expand_all(lp)
    violations = Axe().run(lp.page, options=AXE_OPTIONS).response["violations"]
    (artifacts_dir / f"axe-{name}.json").write_text(json.dumps(
        [{"id": v["id"], "impact": v["impact"],
          "nodes": [{"html": n["html"][:300], "why": n.get("failureSummary", "")[:300]}
                    for n in v["nodes"]]}
         for v in violations], indent=1, ensure_ascii=False), encoding="utf-8")
    return [v for v in violations if v["impact"] in BLOCKING]


def _summary(violations: list[dict[str, Any]]) -> str:
    return "; ".join(f"{v['id']} ({v['impact']}, {len(v['nodes'])}): "
                     f"{v['nodes'][0]['html'][:160]}" for v in violations)


def _set_view(lp: Any, *, theme: str, presentation: bool) -> None:
    page = lp.page
    lp.session.set_view(theme=theme, presentation=presentation)
    lp.wait_for(lambda: page.evaluate(
        "() => document.documentElement.getAttribute('data-mantine-color-scheme')") == theme,
        what=f"{theme} colour scheme")
    lp.session.wait_idle()
    page.wait_for_timeout(500)


def test_tab_reaches_every_control_in_panel_order(shared_lab_page):
    """From the top of the page, Tab (and Enter on a collapsed folder's header) only."""
    lp = shared_lab_page
    page = lp.page
    page.bring_to_front()
    page.wait_for_timeout(500)
    page.evaluate("() => { document.activeElement && document.activeElement.blur(); "
                  "window.scrollTo(0, 0); }")
    order: list[str] = []
    for _ in range(600):
        page.keyboard.press("Tab")
        got = page.evaluate(_FOCUSED_JS)
        if got is None:
            continue
        if order and got["id"] == order[0]:
            break  # round the page once
        if got["id"] in order:
            continue
        order.append(got["id"])
        if got["folder"] and got["expanded"] == "false":
            page.keyboard.press("Enter")
            page.wait_for_timeout(450)  # transition, then the page script names what appeared
    controls = page.evaluate(_CONTROLS_JS)
    assert len(controls) > 60, controls  # every panel open: sliders, inputs, buttons, folders
    missed = [c for c in controls if c["id"] not in order]
    assert not missed, f"Tab never reached {len(missed)} control(s): {missed[:8]}"
    # Panel order: the controls, in the document's order, were reached in that order.
    reached = [order.index(c["id"]) for c in controls]
    assert reached == sorted(reached), "Tab does not follow the panel's order"
    # Every control has a name a screen reader can say.
    unnamed = [c for c in controls if not c["name"] and c["tag"] != "DIV"]
    assert not unnamed, unnamed[:8]
    assert lp.errors == []


def test_arrow_keys_on_a_scrolling_equation_scroll_it_and_leave_the_camera(shared_lab_page):
    lp = shared_lab_page
    page = lp.page
    lp.open_folder("Entries of D(q), eqs. (3)-(10)", probe="[data-rpr-scroll]")
    box = page.locator("[data-rpr-scroll]").first
    box.wait_for(state="visible")
    assert box.get_attribute("tabindex") == "0" and box.get_attribute("role") == "region"
    assert box.get_attribute("aria-label")
    cam = lp.session.client.camera
    before = np.array(cam.position, dtype=float)
    box.focus()
    for _ in range(4):
        box.press("ArrowRight")
        page.wait_for_timeout(60)
    page.wait_for_timeout(600)
    assert box.evaluate("e => e.scrollLeft") > 0
    np.testing.assert_allclose(np.array(cam.position, dtype=float), before, atol=1e-9)


def test_live_region_describes_the_arm_and_follows_a_slider(shared_lab_page):
    lp = shared_lab_page
    page = lp.page
    region = page.locator('[aria-live="polite"]').filter(has_text="The arm now")
    region.first.wait_for(state="attached")
    assert region.count() == 1
    text = str(region.first.text_content())
    assert "q₁ = 0°" in text and "link 1 (blue) points right at 0°" in text.lower()
    assert "Largest force" in text and "largest moment" in text
    # The 3D view's canvas is an image described by that region (the plots' canvases are not).
    described = page.evaluate("""() => Array.from(document.querySelectorAll('canvas'))
        .filter(c => c.getAttribute('role') === 'img').map(c => [c.getAttribute('aria-label'),
            (document.getElementById(c.getAttribute('aria-describedby')) || {}).textContent,
            !!c.closest('.uplot')])""")
    assert described, "the 3D canvas has no text alternative"
    for label, description, in_plot in described:
        assert label == "The arm in 3D" and "The arm now" in description and not in_plot
    lp.press_slider("q₁ [rad]", "ArrowRight", times=5, delay_ms=60)  # 5 steps of 0.01 rad
    lp.wait_for(lambda: "q₁ = 3°" in str(region.first.text_content()), timeout=10,
                what="the description to say q₁ = 3°")
    assert "points right at 3°" in str(region.first.text_content())
    assert lp.errors == []


@pytest.mark.parametrize(("name", "theme", "presentation"), [
    ("light", "light", False), ("dark", "dark", False), ("presentation", "light", True),
    ("presentation-dark", "dark", True),
])
def test_no_serious_axe_violation_with_every_panel_expanded(shared_lab_page, artifacts_dir,
                                                            name, theme, presentation):
    lp = shared_lab_page
    try:
        if (theme, presentation) != ("light", False):
            _set_view(lp, theme=theme, presentation=presentation)
        bad = _axe(lp, name, artifacts_dir)
        assert not bad, _summary(bad)
    finally:
        lp.session.set_view(theme="light", presentation=False)
    assert lp.errors == []


def test_no_serious_axe_violation_with_a_lesson_open(shared_lab_page, artifacts_dir):
    from lessons import find_lesson

    lp = shared_lab_page
    panel = lp.session.registry.get(LESSONS)
    panel.open(find_lesson("03-inertia-matrix", panel.lessons), 1)
    try:
        lp.session.wait_idle()
        lp.page.get_by_text("Lessons", exact=True).first.wait_for(state="visible")
        bad = _axe(lp, "lesson", artifacts_dir)
        assert not bad, _summary(bad)
    finally:
        panel.close_lesson()
    assert lp.errors == []


def test_no_serious_axe_violation_on_another_arm(shared_lab_page, artifacts_dir):
    """The SCARA (4 joints, a prismatic one, its formulas derived): every panel expanded, the
    DH table, the derived MathML and the n-joint sliders included."""
    from rpr_core import Arm

    lp = shared_lab_page
    lp.session.set_arm(Arm.preset("scara"))
    try:
        lp.page.locator('[data-derived]:not([data-derived="pending"])').first.wait_for(
            state="attached", timeout=90_000)
        lp.session.wait_idle()
        bad = _axe(lp, "scara", artifacts_dir)
        assert not bad, _summary(bad)
    finally:
        lp.session.set_arm(Arm.preset("rpr"))
    assert lp.errors == []


def test_vector_inputs_revealed_later_are_named_entry_by_entry(shared_lab_page, artifacts_dir):
    """A torque source's vectors appear only when it is chosen; the page script names their three
    inputs then ("q_ref [rad, m, rad], entry 2 of 3")."""
    from app.panels.simulation import SOURCE_LABELS

    lp = shared_lab_page
    page = lp.page
    lp.open_folder("Simulation", probe='button:has-text("Play")')
    select = lp.input_for("Torque source")
    try:
        lp.pick(select, SOURCE_LABELS["pd"])
        label = "q_ref [rad, m, rad]"
        first = page.locator(f'input[aria-label="{label}, entry 1 of 3"]')
        first.wait_for(state="visible", timeout=15_000)
        for k in (2, 3):
            assert page.locator(f'input[aria-label="{label}, entry {k} of 3"]').count() == 1
        bad = _axe(lp, "pd-source", artifacts_dir)
        assert not bad, _summary(bad)
    finally:
        lp.pick(select, SOURCE_LABELS["free"])
    assert lp.errors == []
