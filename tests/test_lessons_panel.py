"""The pure parts of the app's Lessons panel (app/panels/lessons.py): stored progress, typed
answers, and agreement of the lesson format's names with the app's."""

from __future__ import annotations

from typing import Any

import pytest
from fake_gui import FakeGui
from hostile_text import PAYLOADS, assert_inert

from app.panels.lessons import Progress, render
from app.tab import CLASSROOM, LESSONS, PanelRegistry
from lessons.lesson import PANELS
from rpr_core.lab_state import VIEW_DEFAULTS


def test_progress_round_trip() -> None:
    p = Progress(current="03-inertia-matrix", steps={"03-inertia-matrix": 4, "01-arm": 0},
                 done={"03-inertia-matrix": {0, 1, 3}})
    back = Progress.from_json(p.to_json())
    assert back == p


@pytest.mark.parametrize("stored", [None, "", "not json", "[1, 2]", '{"current": 5}',
                                    '{"steps": {"a": "x"}}', '{"done": {"a": 3}}'])
def test_malformed_progress_is_empty(stored: str | None) -> None:
    assert Progress.from_json(stored) == Progress()


def test_panel_names_match_the_app() -> None:
    session = pytest.importorskip("app.session")
    assert tuple(session.PANEL_NAMES) == PANELS
    assert "show_forces" in VIEW_DEFAULTS


def test_render_shows_math_errors_inline() -> None:
    assert "<math" in render("t", "$x^2$")
    assert 'class="msg"' in render("t", "$\\begin{bmatrix} a$")


def test_render_inline_drops_the_paragraph() -> None:
    from app.panels.lessons import render_inline

    out = render_inline("t", "Make $d_{12}$ vanish")
    assert out.startswith("Make <math") and "<p>" not in out
    assert render_inline("t", "two\n\nparagraphs").count("<p>") == 2


# --- the panel's logic against a stand-in session (no browser) ------------------------------
class _Storage:
    def __init__(self) -> None:
        self.items: dict[str, str] = {}

    def set_item(self, key: str, value: str) -> None:
        self.items[key] = value

    def get_item(self, key: str, timeout: float | None = None) -> str | None:
        return self.items.get(key)


class _Session:
    """Calls the listeners after every change, like the app's update thread does."""

    def __init__(self, storage: _Storage) -> None:
        from rpr_core.lab_state import LabState

        self.client = type("Client", (), {"gui": FakeGui(), "local_storage": storage})()
        self.server = type("Server", (), {"config": type("Config", (), {"lesson": None})()})()
        self.state = LabState()
        self.last_snapshot = None
        self.registry = PanelRegistry()
        self.listeners: list[object] = []
        self.shown: object = None
        self.notes: list[str] = []

    def changed(self) -> None:
        for cb in self.listeners:
            cb(self)  # type: ignore[operator]

    def add_listener(self, cb: object) -> None:
        self.listeners.append(cb)

    def register_panel(self, name: str, folder: object) -> None:
        pass

    def reset_simulation(self) -> None:
        pass

    def start_simulation(self, spec: object) -> None:
        pass

    def set_params(self, params: object) -> None:
        self.state = self.state.replace(params=params)
        self.changed()

    def set_state(self, **kw: object) -> None:
        self.state = self.state.replace(**{k: v for k, v in kw.items() if v is not None})
        self.changed()

    def set_view(self, **kw: object) -> None:
        self.state = self.state.replace(view={**self.state.view, **kw})
        self.changed()

    def show_panels(self, names: object) -> None:
        self.shown = names

    def notify(self, title: str, body: str, **kw: object) -> None:
        self.notes.append(f"{title}: {body}")


def _panel(storage: _Storage | None = None) -> tuple[Any, _Session]:
    from app.panels.lessons import LessonsPanel, shipped_lessons

    session = _Session(storage or _Storage())
    return LessonsPanel(session, shipped_lessons()), session  # type: ignore[arg-type]


def _status(panel: Any) -> str:
    return str(panel.status.content).split('data-lesson-status="')[1].split('"')[0]


def test_panel_walks_a_lesson_and_restores_progress() -> None:
    from lessons import find_lesson

    storage = _Storage()
    panel, session = _panel(storage)
    gui: Any = session.client.gui
    lesson = find_lesson("03-inertia-matrix", panel.lessons)
    panel.open(lesson)
    assert session.state.params.g == 0.0 and session.state.q == (0.0, 0.1, 0.0)
    assert session.shown == {"state", "euler_lagrange", "lessons"}
    assert _status(panel) == "open"
    first = lesson.steps[0].task
    assert first is not None
    if not first.hide:  # a hidden answer is judged once (see LESSON13's tests)
        gui.by_label["Your answer"].fire("3")
        assert _status(panel) == "wrong"
    gui.by_label["Your answer"].fire("2,5")
    assert _status(panel) == "pass"
    # Step 2's set-up arrives in pieces (parameters, then q); the listener runs in between, when
    # the old q still makes d12 = 0: that must not count as solving step 2.
    gui.by_label["Next step ▶"].fire()
    assert panel.index == 1 and session.state.q == (0.3, 0.1, 1.0)
    assert _status(panel) == "open"
    assert 1 not in panel.progress.done[lesson.name]
    session.set_state(q=(0.3, 0.1, 0.0))
    assert _status(panel) == "pass" and panel.progress.done[lesson.name] == {0, 1}
    # hints one at a time; the solution for a condition task offers "Apply solution"
    gui.by_label["Next step ▶"].fire()
    gui.by_label["Hint"].fire()
    assert 'data-lesson-hint="1"' in panel.hints.content and "hint=\"2\"" not in panel.hints.content
    gui.by_label["Hint"].fire()
    assert gui.by_label["Hint"].disabled
    # a reload: a new panel on the same browser storage comes back to step 3 with 2 tasks done
    panel2, session2 = _panel(storage)
    panel2.restore(None)
    assert panel2.lesson.name == lesson.name and panel2.index == 2
    assert panel2.progress.done[lesson.name] == {0, 1}
    assert session2.state.q == (0.0, 0.1, 0.0)  # step 3's set-up


def test_panel_choice_and_apply_solution_and_bad_lesson_name() -> None:
    from lessons import find_lesson

    panel, session = _panel()
    panel.progress.seed = 4
    gui: Any = session.client.gui
    panel.open(find_lesson("01", panel.lessons), 2)
    assert gui.by_label["Your choice"].visible and gui.by_label["Your choice"].options == (
        "1", "2", "3")
    task = panel.lessons[0].steps[2].task
    right = panel.order.index(task.solution - 1) + 1
    assert not gui.by_label["Show solution"].visible  # no solution before an attempt
    wrong = next(i for i in (1, 2, 3) if i != right)
    gui.by_label["Your choice"].fire(str(wrong))
    assert _status(panel) == "wrong" and panel.choice_closed  # 3 options: one try
    assert not gui.by_label["Your choice"].visible
    assert f"The right one is option {right}" in panel.status.content
    assert gui.by_label["Show solution"].visible
    gui.by_label["Your choice"].fire(str(right))  # too late: the answer was committed
    assert _status(panel) == "wrong"
    assert panel.progress.attempts["01-arm-and-frames"] == {2: 1}
    panel.go(+1)
    assert _status(panel) == "open" and not gui.by_label["Show solution"].visible
    gui.by_label["Apply solution"].fire()  # not offered yet: nothing happens
    assert _status(panel) == "open"
    for _ in panel.lessons[0].steps[3].task.hints:
        gui.by_label["Hint"].fire()
    assert gui.by_label["Show solution"].visible  # every hint is out
    gui.by_label["Show solution"].fire()
    assert gui.by_label["Apply solution"].visible
    gui.by_label["Apply solution"].fire()
    assert _status(panel) == "pass" and session.state.q == (0.0, 0.1, 0.0)
    assert 3 in panel.progress.solutions["01-arm-and-frames"]
    panel.restore("no-such-lesson")
    assert session.notes and "matches no lesson" in session.notes[-1]


def test_unreadable_storage_is_never_overwritten() -> None:
    from lessons import find_lesson

    class Broken(_Storage):
        def get_item(self, key: str, timeout: float | None = None) -> str | None:
            raise TimeoutError("the browser did not answer")

    storage = Broken()
    panel, _ = _panel(storage)
    panel.restore(None)
    panel.open(find_lesson("02", panel.lessons))
    assert storage.items == {}  # progress that may still be in the browser stays untouched


def test_build_reads_progress_and_opens_the_saved_lesson() -> None:
    import time

    from app.panels.lessons import STORAGE_KEY, Progress, build

    storage = _Storage()
    storage.set_item(STORAGE_KEY, Progress(current="06-gravity", steps={"06-gravity": 2}).to_json())
    session = _Session(storage)
    build(session)  # type: ignore[arg-type]
    panel: Any = session.registry.get(LESSONS)
    deadline = time.monotonic() + 10
    # The restore runs in the background: done once the lesson is open and its set-up applied.
    while (panel.lesson is None or panel.applying) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert panel.lesson.name == "06-gravity" and panel.index == 2
    assert session.state.q == (0.7, 0.1, 0.4)  # the state that lesson's step 3 builds


@pytest.mark.parametrize("name", list(PAYLOADS))
def test_typed_answers_stay_text(name: str) -> None:
    """An answer is quoted back escaped, and only an excerpt of a long one."""
    panel, session, lesson, _ = _panel13(hide=False)
    gui: Any = session.client.gui
    panel.open(lesson)
    for text in (PAYLOADS[name], "1" + "0" * 400, "0." + "0" * 100_000 + "1"):
        gui.by_label["Your answer"].fire(text)
        assert _status(panel) == "wrong"
        assert_inert(panel.status.content)
        assert len(panel.status.content) < 600


@pytest.mark.parametrize("stored", ['{"steps": {"a": 1e400}}', '{"done": {"a": [1e400]}}',
                                    "[" * 100_000, '{"steps": {"a": 1' + "0" * 5000 + "}}"])
def test_hostile_progress_is_empty(stored: str) -> None:
    assert Progress.from_json(stored) == Progress()


# --- predict then see, frozen states, formulas, instances, progress -----------------
LESSON13 = """\
---
title: Predict, then see
goals:
  - predict first
equations: [6, 7]
---
## Step: d13 at rest and moving

```setup
q: [0.3, 0.1, 1.0]
panels: [state, params, euler_lagrange, newton_euler]
view: {show_forces: true}
```

```task
prompt: What is $d_{13}$?
answer: d13
hide: [d13, f3x]
tolerance: 1e-6
hint: Eq. (7).
solution: {d13}
explain: It is eq. (7).
```

## Step: type d12

```task
prompt: Type $d_{12}$.
formula: d12
hide: [d12]
hint: Eq. (6).
solution: -lc3*m3*sin(q3)
```

## Step: a varied instance

```task
prompt: What is $d_{13}$ for your arm?
answer: d13
vary: [q, params]
hide: [d13]
tolerance: 1e-6
hint: Eq. (7).
solution: {d13}
```
"""


def _lesson13(hide: bool = True) -> Any:
    from lessons import parse_lesson, scene_at
    from lessons.check import evaluate_scene

    text = LESSON13 if hide else LESSON13.replace("hide: [d13, f3x]\n", "")
    draft = parse_lesson(text.replace("{d13}", "1"), "<lesson>")
    value = evaluate_scene(scene_at(draft, 0))["d13"]
    return parse_lesson(text.replace("{d13}", repr(value)), "<lesson>"), value


def _panel13(seed: int | None = None, *, hide: bool = True) -> tuple[Any, _Session, Any, float]:
    from app.panels.lessons import LessonsPanel

    lesson, value = _lesson13(hide)
    session = _Session(_Storage())
    session.server.config.lesson_seed = seed
    sent: list[tuple[str, bytes]] = []
    session.client.send_file_download = lambda name, data: sent.append((name, data))
    session.sent = sent  # type: ignore[attr-defined]
    panel = LessonsPanel(session, [lesson])  # type: ignore[arg-type]
    return panel, session, lesson, value


def test_a_hidden_answer_is_judged_at_the_frozen_state_then_revealed() -> None:
    panel, session, lesson, value = _panel13()
    gui: Any = session.client.gui
    panel.open(lesson)
    style = panel.hide_html.content
    assert '[data-k="d13"]' in style and '[data-k="ne_f3x"]' in style and "hidden" in style
    assert session.state.view["show_forces"] is False  # f3x's 3D label is off too
    session.set_view(show_forces=True)  # turned on again (view options, "follow me"): off
    assert session.state.view["show_forces"] is False
    assert "d13" not in panel.status.content
    # moving the arm to rest makes d13 something else; the answer is judged at the step's state
    session.set_state(q=(0.0, 0.0, 0.0))
    from lessons import live_quantities

    at_rest = live_quantities((0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), session.state.params)["d13"]
    gui.by_label["Your answer"].fire(repr(at_rest))
    assert _status(panel) == "wrong" and panel.hide_html.content == ""
    assert session.state.view["show_forces"] is True  # revealed: the view is back
    assert "data-lesson-revealed" in panel.status.content and "eq. (7)" in panel.status.content
    assert gui.by_label["Your answer"].disabled  # no second try once the values show
    assert 0 in panel.progress.committed[lesson.name]


def test_a_right_hidden_answer_passes_and_reveals() -> None:
    panel, session, lesson, value = _panel13()
    gui: Any = session.client.gui
    panel.open(lesson)
    gui.by_label["Your answer"].fire("two")  # not a number: no attempt, still hidden
    assert panel.hide_html.content and not panel.progress.attempts
    gui.by_label["Your answer"].fire(f"{value:.9f}")
    assert _status(panel) == "pass" and panel.hide_html.content == ""


@pytest.mark.parametrize(("typed", "status", "says"), [
    ("-lc3*m3*sin(q3)", "pass", "equal at all"),
    ("-m3*lc3*sin(q3", "wrong", "unbalanced parenthesis"),
    ("-m3*lc3*sin(theta3)", "wrong", "unknown symbol"),
    ("lc3*m3*sin(q3)", "wrong", "differs"),
    ("<script>alert(1)</script>", "wrong", "syntax error"),
])
def test_formula_answers(typed: str, status: str, says: str) -> None:
    panel, session, lesson, _ = _panel13()
    gui: Any = session.client.gui
    panel.open(lesson, 1)
    gui.by_label["Your answer"].fire(typed)
    assert _status(panel) == status and says in panel.status.content
    assert_inert(panel.status.content)
    assert "Traceback" not in panel.status.content
    if says in ("equal at all", "differs"):
        assert "You typed <math" in panel.status.content
        assert panel.hide_html.content == ""  # committed: revealed
    else:
        assert panel.hide_html.content != ""  # malformed: nothing committed


def test_varied_instances_differ_between_students_and_follow_the_class_seed() -> None:
    qs = set()
    for seed in (1, 2):
        panel, session, lesson, _ = _panel13(seed)
        panel.open(lesson, 2)
        qs.add(session.state.q)
        assert f'data-lesson-seed="{panel.instance_seed()}"' in panel.task_html.content
        # the answer is the instance's value, not the set-up's
        from lessons import live_quantities

        st = session.state
        want = live_quantities(st.q, st.qd, st.qdd, st.params)["d13"]
        gui: Any = session.client.gui
        gui.by_label["Your answer"].fire(repr(want))
        assert _status(panel) == "pass"
        assert gui.by_label["Try a new instance"].visible
        gui.by_label["Try a new instance"].fire()
        assert session.state.q != st.q and panel.hide_html.content  # hidden again
    assert len(qs) == 2
    a, sa, la, _ = _panel13(5)
    b, sb, lb, _ = _panel13(5)
    a.open(la, 2)
    b.open(lb, 2)
    assert sa.state.q == sb.state.q  # the lecturer's seed: the same instance for everyone


def test_progress_records_attempts_hints_solutions_and_downloads() -> None:
    import csv
    import io
    import json

    panel, session, lesson, value = _panel13()
    gui: Any = session.client.gui
    panel.open(lesson, 1)
    gui.by_label["Hint"].fire()
    gui.by_label["Show solution"].fire()
    gui.by_label["Your answer"].fire("q3")
    p = panel.progress
    assert p.hints[lesson.name] == {1: 1} and p.solutions[lesson.name] == {1}
    back = Progress.from_json(p.to_json())
    assert back == p
    gui.by_label["Download progress (JSON)"].fire()
    gui.by_label["Download progress (CSV)"].fire()
    sent = session.sent  # type: ignore[attr-defined]
    assert [n for n, _ in sent] == ["rpr-lab-progress.json", "rpr-lab-progress.csv"]
    assert json.loads(sent[0][1])["hints"] == {lesson.name: {"1": 1}}
    rows = list(csv.DictReader(io.StringIO(sent[1][1].decode())))
    assert [r["step"] for r in rows] == ["1", "2", "3"]
    assert rows[1]["hints"] == "1" and rows[1]["solution_used"] == "1"


def test_version_1_progress_still_loads() -> None:
    old = '{"current": "03-inertia-matrix", "done": {"03-inertia-matrix": [0]}, ' \
          '"steps": {"03-inertia-matrix": 2}, "v": 1}'
    p = Progress.from_json(old)
    assert p.current == "03-inertia-matrix" and p.done == {"03-inertia-matrix": {0}}
    assert p.attempts == {} and p.seed is None


def test_an_unmet_check_shows_no_values() -> None:
    from lessons import find_lesson

    panel, session = _panel()
    panel.open(find_lesson("03-inertia-matrix", panel.lessons), 1)
    assert _status(panel) == "open"
    assert "d12" not in panel.status.content and "now:" not in panel.status.content


def test_data_keys() -> None:
    from app.panels.lessons import data_keys, hide_style

    assert data_keys("C21") == ("C21", "C21_") and data_keys("ac3x") == ("ac3x", "ne_a_c3x")
    assert data_keys("u2") == ("u2", "u2_") and data_keys("P") == ("P", "V")
    assert hide_style(frozenset()) == ""
    assert_inert(hide_style(frozenset({"d12"})).replace("<style", "<x").replace("</style>", ""))


def test_the_lecturer_can_fix_the_class_seed() -> None:
    from app.server import parse_args

    assert parse_args(["--lesson-seed", "42"]).lesson_seed == 42
    assert parse_args([]).lesson_seed is None
    with pytest.raises(SystemExit):
        parse_args(["--lesson-seed", "-1"])
    panel, _, _, _ = _panel13(42)
    assert panel.seed() == 42 and panel.progress.seed is None


class _ClassroomLink:
    """The Classroom panel as the Lessons panel sees it (app.tab.ClassroomLink)."""

    def __init__(self, hub: Any, session: Any) -> None:
        self.hub, self.session = hub, session

    def following(self) -> bool:
        return bool(self.hub.following(self.session))

    def lessons_changed(self) -> None:
        self.hub.lessons_changed()


def test_the_lecturer_sees_live_counts_per_step_and_only_chosen_nicknames() -> None:
    from app.classroom.hub import LECTURER, ClassroomHub
    from app.panels.classroom import lesson_counts_html
    from lessons import find_lesson

    hub = ClassroomHub(token="a-long-enough-token-1234")
    panels = []
    for i in range(3):
        panel, session = _panel()
        session.client_id = i  # type: ignore[attr-defined]
        session.registry.add(LESSONS, panel)
        session.add_listener = lambda cb: (lambda: None)  # type: ignore[assignment]
        session.registry.add(CLASSROOM, _ClassroomLink(hub, session))
        hub.register(session)
        panels.append((panel, session))
    lecturer_calls: list[int] = []
    hub._members[2].role = LECTURER
    hub.watch(panels[2][1], lambda: lecturer_calls.append(1))
    (a, sa), (b, _) = panels[0], panels[1]
    a.nickname.fire("<b>Ann</b>")
    name = "03-inertia-matrix"
    a.open(find_lesson(name, a.lessons))
    b.open(find_lesson(name, b.lessons))
    sa.client.gui.by_label["Your answer"].fire("2.5")
    b.go(+1)
    assert lecturer_calls  # live: every change redraws the lecturer's table
    counts = hub.lesson_counts()
    assert counts == {name: {0: (1, 1, ("<b>Ann</b>",)), 1: (1, 0, ())}}
    out = lesson_counts_html(counts)
    assert "&lt;b&gt;Ann&lt;/b&gt;" in out and "<b>Ann" not in out
    assert 'data-classroom-step="03-inertia-matrix:2"' in out
    assert Progress.from_json(a.progress.to_json()).nickname == "<b>Ann</b>"
