"""The Lessons panel in a real browser: ``--lesson`` opens a lesson, a student walks it end to end
completing every task (typed answers, the state panel's inputs and sliders, a multiple choice),
the progress survives a page reload (browser localStorage through viser), and another lesson
picked from the list applies its set-up and can be solved with "Apply solution".

Timeouts are generous: on a loaded 2-core machine software-rendered Chromium is slow."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest

from app.tab import LESSONS

LESSON = "03-inertia-matrix"


@pytest.fixture(scope="module")
def lab_server() -> Iterator[Any]:
    """A lab started as ``rpr-lab --lesson 03-inertia-matrix``."""
    from app.config import ServerConfig
    from app.server import LabServer, parse_args

    config = parse_args(["--port", "0", "--lesson", LESSON])
    assert isinstance(config, ServerConfig) and config.lesson == LESSON
    lab = LabServer(config).start()
    try:
        yield lab
    finally:
        lab.stop()


def status(page: Any) -> str:
    return str(page.locator("[data-lesson-status]").first.get_attribute("data-lesson-status"))


def progress(page: Any) -> str:
    return str(page.locator("[data-lesson-progress]").first.get_attribute("data-lesson-progress"))


def wait_status(lp: Any, want: str) -> None:
    lp.wait_for(lambda: status(lp.page) == want, 60, f"task status {want!r}")


def step_shown(lp: Any, n: int) -> None:
    lp.page.locator(f'[data-lesson-step="{n}"]').first.wait_for(state="attached", timeout=60_000)


def label_uid(lp: Any, label: str) -> str:
    """The ``for`` of the <label> whose text is exactly ``label`` (waits: tabs load slowly)."""
    found: list[str] = []

    def find() -> bool:
        uid = lp.page.evaluate(
            "(t) => { const l = [...document.querySelectorAll('label')]"
            ".find(x => x.textContent.trim() === t); return l ? l.htmlFor : null; }", label)
        if uid:
            found.append(uid)
        return bool(uid)

    lp.wait_for(find, 60, f"the input labelled {label!r}")
    return found[-1]


def text_input(lp: Any, label: str) -> Any:
    """The <input> of viser's text field labelled ``label`` (its id is Mantine's, not the UUID)."""
    row = lp.page.locator(f'label[for="{label_uid(lp, label)}"]').locator(
        "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]")
    return row.locator("input").first


def type_into(lp: Any, label: str, text: str) -> None:
    box = text_input(lp, label)
    box.scroll_into_view_if_needed()
    box.fill(text)
    box.press("Enter")
    lp.page.wait_for_timeout(80)


def click(lp: Any, name: str) -> None:
    b = lp.button(name)
    b.scroll_into_view_if_needed()
    b.click()
    lp.page.wait_for_timeout(80)


def test_walk_lesson_end_to_end_and_reload(lab_page: Any, lab_server: Any,  # noqa: PLR0915
                                           artifacts_dir: Any) -> None:
    lp = lab_page
    page = lp.page
    # --lesson opened it at step 1 and applied its set-up (horizontal plane, arm at q = (0, 0.1, 0))
    page.locator(f'[data-lesson="{LESSON}"]').first.wait_for(state="attached", timeout=60_000)
    step_shown(lp, 1)
    lp.wait_for(lambda: lp.session.state.params.g == 0.0, 60, "the horizontal plane")
    assert lp.session.state.q == (0.0, 0.1, 0.0)
    assert progress(page) == "0/6"

    # Step 1 (number): a wrong answer is refused, a hint appears on request, the right one passes.
    wait_status(lp, "open")
    if not lp.session.registry.get(LESSONS).lesson.steps[0].task.hide:  # hidden: judged once
        type_into(lp, "Your answer", "3")
        wait_status(lp, "wrong")
    click(lp, "Hint")
    page.locator('[data-lesson-hint="1"]').first.wait_for(state="visible", timeout=60_000)
    type_into(lp, "Your answer", "2.5")
    wait_status(lp, "pass")
    lp.wait_for(lambda: progress(page) == "1/6", 60, "progress 1/6")

    # Step 2 (condition, live): d12 = 0 by typing q in the State panel.
    click(lp, "Next step ▶")
    step_shown(lp, 2)
    lp.wait_for(lambda: lp.session.state.q == (0.3, 0.1, 1.0), 60, "step 2's set-up")
    wait_status(lp, "open")
    type_into(lp, "Type q", "0.3, 0.1, 0")
    wait_status(lp, "pass")

    # Step 3 (number): d11 by hand.
    click(lp, "Next step ▶")
    step_shown(lp, 3)
    type_into(lp, "Your answer", "1.38")
    wait_status(lp, "pass")

    # Step 4 (condition): slide link 2 out with the q2 slider until d11 > 2 (0.1 m -> 0.3 m).
    click(lp, "Next step ▶")
    step_shown(lp, 4)
    wait_status(lp, "open")
    label_uid(lp, "q₂ [m]")  # wait until the State panel's slider is there
    lp.press_slider("q₂ [m]", "ArrowRight", 42)
    wait_status(lp, "pass")
    assert lp.session.state.q[1] > 0.28

    # Step 5 (number), step 6 (multiple choice, shown in the order the student's seed draws).
    click(lp, "Next step ▶")
    step_shown(lp, 5)
    type_into(lp, "Your answer", "0.175")
    wait_status(lp, "pass")
    click(lp, "Next step ▶")
    step_shown(lp, 6)
    panel = lp.session.registry.get(LESSONS)
    task = panel.lesson.steps[5].task
    click(lp, str(panel.order.index(task.solution - 1) + 1))
    wait_status(lp, "pass")
    click(lp, "Show solution")  # offered after an attempt; its use is recorded
    page.locator("[data-lesson-solution]").first.wait_for(state="visible", timeout=60_000)
    lp.wait_for(lambda: progress(page) == "6/6", 60, "progress 6/6")
    assert "lesson complete" in str(page.locator("[data-lesson-progress]").first.text_content())
    page.locator("[data-lesson-step]").first.scroll_into_view_if_needed()
    page.screenshot(path=str(artifacts_dir / "lessons-complete.png"))
    assert lp.errors == []

    # Reload: a new session; the progress comes back from the browser's localStorage.
    before = {s.client_id for s in lab_server.sessions}
    page.reload()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if any(s.client_id not in before and s.ready for s in lab_server.sessions):
            break
        page.wait_for_timeout(50)
    step_shown(lp, 6)
    lp.wait_for(lambda: progress(page) == "6/6", 60, "restored progress 6/6")
    wait_status(lp, "pass")
    session = next(s for s in lab_server.sessions if s.client_id not in before)

    # Pick another lesson from the list; its set-up applies; "Apply solution" solves a task.
    picker = page.locator(f'[id="{label_uid(lp, "Lesson")}"]').first  # the combobox input
    picker.scroll_into_view_if_needed()
    picker.click()
    page.get_by_role("option", name="01 · The RPR arm and its DH frames").click()
    page.locator('[data-lesson="01-arm-and-frames"]').first.wait_for(state="attached",
                                                                     timeout=60_000)
    lp.wait_for(lambda: session.state.q == (0.3, 0.1, 0.4), 60, "lesson 1's set-up")
    wait_status(lp, "open")
    lessons = session.registry.get(LESSONS)
    for _ in lessons.lesson.steps[0].task.hints:  # solutions come after the hints
        click(lp, "Hint")
    click(lp, "Show solution")
    click(lp, "Apply solution")
    wait_status(lp, "pass")
    assert session.state.q[0] == pytest.approx(1.5707963267948966)
    n1 = sum(s.task is not None for s in session.registry.get(LESSONS).lesson.steps)
    lp.wait_for(lambda: progress(page) == f"1/{n1}", 60, f"lesson 1 progress 1/{n1}")
    assert lp.errors == []
    # the browser context is shared: the next test starts without this progress
    page.evaluate("window.localStorage.clear()")


def test_a_simulation_task_is_checked_live(lab_page: Any) -> None:
    """Lesson 11, step 2: the check reads simulation values (end-stop events, energy lost)."""
    from lessons import find_lesson

    lp = lab_page
    panel = lp.session.registry.get(LESSONS)
    lp.wait_for(lambda: panel.lesson is not None, 60, "--lesson (and saved progress) restored")
    panel.open(find_lesson("11-free-simulation", panel.lessons), 1)
    step_shown(lp, 2)
    lp.wait_for(lambda: lp.session.state.qd == (3.0, 0.0, 0.0), 60, "the spinning set-up")
    wait_status(lp, "open")
    for _ in panel.lesson.steps[1].task.hints:
        click(lp, "Hint")
    click(lp, "Show solution")
    click(lp, "Apply solution")  # starts the free simulation: the slide is flung outward
    wait_status(lp, "pass")
    assert lp.session.state.q[1] == pytest.approx(lp.session.state.params.q2_max)
    assert lp.errors == []


HIDDEN = """\
---
title: Predict, then see
goals:
  - predict first
equations: [7]
---
## Step: d13 before you see it

```setup
q: [0.3, 0.1, 1.0]
panels: [state, params, euler_lagrange, lessons]
```

```task
prompt: What is $d_{13}$?
answer: d13
hide: [d13]
tolerance: 1e-6
hint: Eq. (7).
solution: SOLUTION
```
"""


def test_hidden_numbers_are_hidden_in_the_browser_until_the_answer(lab_page: Any) -> None:
    """Predict-then-see: the style the panel sends through innerHTML really hides the panels'
    numbers (every element with that data-k), and the answer reveals them."""
    from lessons import live_quantities, parse_lesson
    from rpr_core import RPRParams

    lp = lab_page
    panel = lp.session.registry.get(LESSONS)
    lp.wait_for(lambda: panel.lesson is not None, 60, "--lesson restored")
    value = live_quantities((0.3, 0.1, 1.0), (0, 0, 0), (0, 0, 0), RPRParams())["d13"]
    panel.open(parse_lesson(HIDDEN.replace("SOLUTION", repr(value)), "<lesson>"))
    step_shown(lp, 1)
    lp.page.locator('style[data-lesson-hide="d13"]').first.wait_for(state="attached",
                                                                     timeout=60_000)
    shown = ("() => [...document.querySelectorAll('[data-k=\"d13\"], [data-k=\"d13_\"]')]"
             ".map(e => getComputedStyle(e).visibility)")
    lp.wait_for(lambda: lp.page.evaluate(shown), 60, "the d13 entries")
    assert set(lp.page.evaluate(shown)) == {"hidden"}
    other = "() => getComputedStyle(document.querySelector('[data-k=\"d11\"]')).visibility"
    assert lp.page.evaluate(other) == "visible"
    type_into(lp, "Your answer", f"{value:.9f}")
    wait_status(lp, "pass")
    lp.wait_for(lambda: set(lp.page.evaluate(shown)) == {"visible"}, 60, "d13 revealed")
    assert lp.errors == []


def test_a_lesson_on_the_planar_elbow_switches_the_arm(lab_page: Any) -> None:
    """Lesson 15 (``arm: planar-rr``) picked from the list: the tab goes to the elbow (two joint
    sliders in the State panel, the live D the elbow's), the worked d22 formula typed is
    accepted; lesson 03 picked next puts the seed's RPR back."""
    from app.panels.state import joint_label
    from rpr_core import Arm

    lp = lab_page
    page = lp.page
    session = lp.session
    panel = session.registry.get(LESSONS)
    lp.wait_for(lambda: panel.lesson is not None, 60, "--lesson restored")
    picker = page.locator(f'[id="{label_uid(lp, "Lesson")}"]').first
    picker.scroll_into_view_if_needed()
    picker.click()
    elbow = Arm.preset("planar-rr")
    title = next(x for x in panel.lessons if x.arm == "planar-rr").title
    page.get_by_role("option", name=f"15 · {title}").click()
    page.locator('[data-lesson="15-planar-elbow"]').first.wait_for(state="attached",
                                                                   timeout=60_000)
    lp.wait_for(lambda: session.state.arm == elbow, 60, "the planar elbow")
    assert tuple(session.state.q) == (0.4, 0.9)

    def sliders() -> list[str]:
        return [f"{a} [{u}]" for a, u in (joint_label("q", i, t) for i, t in
                                          enumerate(session.state.arm.types))]

    label = "() => [...document.querySelectorAll('label')].map(x => x.textContent.trim())"
    lp.wait_for(lambda: sum(x in sliders() for x in page.evaluate(label)) == 2, 60,
                "two joint sliders")
    step_shown(lp, 1)
    wait_status(lp, "open")
    type_into(lp, "Your answer", "m2*lc2**2 + I2")
    wait_status(lp, "pass")
    picker.scroll_into_view_if_needed()
    picker.click()
    page.get_by_role("option", name="03 · The inertia matrix D(q)").click()
    lp.wait_for(lambda: session.state.arm.rpr is not None, 60, "the seed's RPR back")
    assert len(session.state.q) == 3
    assert lp.errors == []
    page.evaluate("window.localStorage.clear()")


def test_the_elbow_lesson_hides_the_derived_formula_until_the_answer(lab_page: Any) -> None:
    """On another arm the Euler-Lagrange panel shows derived formulas: a hidden entry's formula
    is hidden too (else it would give the formula answer away), and shown once answered."""
    from lessons import find_lesson

    lp = lab_page
    panel = lp.session.registry.get(LESSONS)
    lp.wait_for(lambda: panel.lesson is not None, 60, "--lesson restored")
    # A student who has not answered it yet: the previous test's answer can reach this
    # browser's localStorage after that test's clear() (the save is sent on to the page).
    with panel.lock:
        panel.progress.committed.pop("15-planar-elbow", None)
    panel.open(find_lesson("15-planar-elbow", panel.lessons), 0)
    step_shown(lp, 1)
    shown = ("() => [...document.querySelectorAll('[data-derived=\"d22\"]')]"
             ".map(e => getComputedStyle(e).visibility)")
    lp.wait_for(lambda: lp.page.evaluate(shown), 120, "the derived d22 formula")
    # The formula may arrive (derived, or cached by an earlier test) a moment before the
    # step's hiding style: what is checked is that it is hidden while the task is open.
    lp.wait_for(lambda: set(lp.page.evaluate(shown)) == {"hidden"}, 30, "d22 hidden")
    type_into(lp, "Your answer", "m2*lc2**2 + I2")
    wait_status(lp, "pass")
    lp.wait_for(lambda: set(lp.page.evaluate(shown)) == {"visible"}, 60, "d22 revealed")
    assert lp.errors == []
    lp.page.evaluate("window.localStorage.clear()")
