"""The pure parts of the app's Lessons panel (app/panels/lessons.py): stored progress, typed
answers, and agreement of the lesson format's names with the app's."""

from __future__ import annotations

from typing import Any

import pytest
from hostile_text import LONG, PAYLOADS, assert_inert

from app.panels.lessons import Progress, parse_answer, render
from app.state import VIEW_DEFAULTS
from lessons.lesson import PANELS


def test_progress_round_trip() -> None:
    p = Progress(current="03-inertia-matrix", steps={"03-inertia-matrix": 4, "01-arm": 0},
                 done={"03-inertia-matrix": {0, 1, 3}})
    back = Progress.from_json(p.to_json())
    assert back == p


@pytest.mark.parametrize("stored", [None, "", "not json", "[1, 2]", '{"current": 5}',
                                    '{"steps": {"a": "x"}}', '{"done": {"a": 3}}'])
def test_malformed_progress_is_empty(stored: str | None) -> None:
    assert Progress.from_json(stored) == Progress()


@pytest.mark.parametrize(("text", "value"), [("2.5", 2.5), (" −1,25 ", -1.25), ("1e-3", 1e-3),
                                             ("-0", 0.0)])
def test_parse_answer(text: str, value: float) -> None:
    assert parse_answer(text) == value


@pytest.mark.parametrize("text", ["two", "", "nan", "inf", "1.2.3"])
def test_parse_answer_rejects(text: str) -> None:
    with pytest.raises(ValueError):
        parse_answer(text)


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
class _Handle:
    def __init__(self, value: object = None, **props: object) -> None:
        self.value = value
        self.content = props.pop("content", "")
        self.visible = props.pop("visible", True)
        self.disabled = False
        self.options: tuple[str, ...] = tuple(props.pop("options", ()))  # type: ignore[arg-type]
        self.callbacks: list[object] = []

    def on_update(self, cb: object) -> None:
        self.callbacks.append(cb)

    on_click = on_update

    def fire(self, value: object = None) -> None:
        if value is not None:
            self.value = value
        event = type("Event", (), {"client": object()})()
        for cb in self.callbacks:
            cb(event)  # type: ignore[operator]

    def __enter__(self) -> _Handle:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class _Gui:
    def __init__(self) -> None:
        self.by_label: dict[str, _Handle] = {}
        self.html: list[_Handle] = []

    def add_folder(self, label: str, **kw: object) -> _Handle:
        return _Handle()

    def add_dropdown(self, label: str, options: tuple[str, ...], initial_value: str,
                     **kw: object) -> _Handle:
        self.by_label[label] = h = _Handle(initial_value, options=options)
        return h

    def add_html(self, content: str, **kw: object) -> _Handle:
        h = _Handle(content=content, **kw)
        self.html.append(h)
        return h

    def add_text(self, label: str, initial: str, **kw: object) -> _Handle:
        self.by_label[label] = h = _Handle(initial, visible=kw.get("visible", True))
        return h

    def add_button(self, label: str, **kw: object) -> _Handle:
        self.by_label[label] = h = _Handle(visible=kw.get("visible", True))
        return h

    def add_button_group(self, label: str, options: tuple[str, ...], **kw: object) -> _Handle:
        self.by_label[label] = h = _Handle(options=options, visible=kw.get("visible", True))
        return h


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
        from app.state import LabState

        self.client = type("Client", (), {"gui": _Gui(), "local_storage": storage})()
        self.server = type("Server", (), {"config": type("Config", (), {"lesson": None})()})()
        self.state = LabState()
        self.last_snapshot = None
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
    gui: Any = session.client.gui
    panel.open(find_lesson("01", panel.lessons), 2)
    assert gui.by_label["Your choice"].visible and gui.by_label["Your choice"].options == (
        "1", "2", "3")
    gui.by_label["Your choice"].fire("2")
    assert _status(panel) == "wrong"
    gui.by_label["Your choice"].fire("1")
    assert _status(panel) == "pass"
    panel.go(+1)
    assert _status(panel) == "open"
    gui.by_label["Show solution"].fire()
    assert gui.by_label["Apply solution"].visible
    gui.by_label["Apply solution"].fire()
    assert _status(panel) == "pass" and session.state.q == (0.0, 0.1, 0.0)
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
    panel: Any = session.lessons_panel  # type: ignore[attr-defined]
    deadline = time.monotonic() + 10
    while panel.lesson is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert panel.lesson.name == "06-gravity" and panel.index == 2
    assert session.state.q == (0.7, 0.1, 0.4)  # the state that lesson's step 3 builds


@pytest.mark.parametrize("name", list(PAYLOADS))
def test_typed_answers_stay_text(name: str) -> None:
    """Issue 11: an answer is quoted back escaped, and only an excerpt of a long one."""
    from lessons import find_lesson

    panel, session = _panel()
    gui: Any = session.client.gui
    panel.open(find_lesson("03-inertia-matrix", panel.lessons))
    for text in (PAYLOADS[name], "1" + "0" * 400, "0." + "0" * 100_000 + "1"):
        gui.by_label["Your answer"].fire(text)
        assert _status(panel) == "wrong"
        assert_inert(panel.status.content)
        assert len(panel.status.content) < 600


def test_parse_answer_quotes_an_excerpt() -> None:
    with pytest.raises(ValueError, match="is not a finite number") as info:
        parse_answer("1" + "0" * 400)  # a float too large: the same error as "inf"
    assert len(str(info.value)) < 100
    with pytest.raises(ValueError, match="is not a number") as info:
        parse_answer(LONG)
    assert len(str(info.value)) < 100


@pytest.mark.parametrize("stored", ['{"steps": {"a": 1e400}}', '{"done": {"a": [1e400]}}',
                                    "[" * 100_000, '{"steps": {"a": 1' + "0" * 5000 + "}}"])
def test_hostile_progress_is_empty(stored: str) -> None:
    assert Progress.from_json(stored) == Progress()
