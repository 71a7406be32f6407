"""app/panels/state.py without a browser: typed q, q̇, q̈ and slider errors are shown as text."""

from __future__ import annotations

import html
from typing import Any

import pytest
from hostile_text import PAYLOADS, assert_inert

from app.panels.state import build, parse_triple
from rpr_core._excerpt import excerpt
from rpr_core.lab_state import LabState


class _Handle:
    def __init__(self, value: Any = None, **kw: Any) -> None:
        self.value = value
        self.content = kw.get("content", "")
        self.min, self.max = kw.get("min"), kw.get("max")
        self.callbacks: list[Any] = []

    def on_update(self, cb: Any) -> Any:
        self.callbacks.append(cb)
        return cb

    on_click = on_update

    def fire(self, value: Any = None) -> None:
        """What a browser edit does: set the value, run the callbacks with a client."""
        if value is not None:
            self.value = value
        event = type("Event", (), {"client": object()})()
        for cb in self.callbacks:
            cb(event)

    def __enter__(self) -> _Handle:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class _Gui:
    def __init__(self) -> None:
        self.by_label: dict[str, _Handle] = {}
        self.html: list[_Handle] = []

    def add_folder(self, label: str, **kw: Any) -> _Handle:
        return _Handle()

    def add_html(self, content: str, **kw: Any) -> _Handle:
        h = _Handle(content=content)
        self.html.append(h)
        return h

    def _add(self, label: str, value: Any = None, **kw: Any) -> _Handle:
        self.by_label[label] = h = _Handle(value, **kw)
        return h

    def add_slider(self, label: str, *, initial_value: float, **kw: Any) -> _Handle:
        return self._add(label, initial_value, **kw)

    def add_text(self, label: str, initial: str, **kw: Any) -> _Handle:
        return self._add(label, initial)

    def add_button(self, label: str, **kw: Any) -> _Handle:
        return self._add(label)

    def add_checkbox(self, label: str, initial: bool, **kw: Any) -> _Handle:
        return self._add(label, initial)

    def add_dropdown(self, label: str, options: Any, *, initial_value: str, **kw: Any) -> _Handle:
        return self._add(label, initial_value)


class _Session:
    def __init__(self) -> None:
        self.client = type("Client", (), {"gui": _Gui()})()
        self.state = LabState()
        self.scene = None
        self.component_error = ""

    def register_panel(self, name: str, folder: Any) -> None:
        pass

    def on_render(self, cb: Any) -> None:
        pass

    def set_state(self, **kw: Any) -> None:
        self.state = self.state.replace(**kw)

    def set_component(self, group: str, i: int, value: float, **kw: Any) -> None:
        raise ValueError(self.component_error)


@pytest.fixture
def panel() -> _Session:
    session = _Session()
    build(session)  # type: ignore[arg-type]
    return session


def _msg(session: _Session) -> str:
    gui: Any = session.client.gui
    return "".join(h.content for h in gui.html)


@pytest.mark.parametrize("label", ["Type q", "Type q̇", "Type q̈"])
@pytest.mark.parametrize("name", list(PAYLOADS))
def test_typed_values_are_shown_escaped(panel: _Session, label: str, name: str) -> None:
    gui: Any = panel.client.gui
    before = panel.state
    for text in (PAYLOADS[name], f"1, 2, {PAYLOADS[name]}", f"0, 0.1, {PAYLOADS[name]}"):
        gui.by_label[label].fire(text)
        shown = _msg(panel)
        assert panel.state == before
        assert "the previous value is kept" in shown
        assert_inert(shown)
    # the last message quotes the excerpt of the bad number, escaped
    assert html.escape(excerpt(PAYLOADS[name].strip())) in shown or "type 3 numbers" in shown


def test_typed_huge_numbers_are_refused_like_infinity(panel: _Session) -> None:
    gui: Any = panel.client.gui
    gui.by_label["Type q"].fire("1, 0.1, 1" + "0" * 400)
    assert "is not a finite number" in _msg(panel)
    assert panel.state == LabState()
    gui.by_label["Type q"].fire("0.5, 0.1, -0.3")
    assert panel.state.q == (0.5, 0.1, -0.3) and _msg(panel) == ""


def test_slider_messages_are_escaped(panel: _Session) -> None:
    gui: Any = panel.client.gui
    for text in PAYLOADS.values():
        panel.component_error = f"refused {excerpt(text)}"
        gui.by_label["q₁ [rad]"].fire(0.5)
        shown = _msg(panel)
        assert html.escape(panel.component_error) in shown
        assert_inert(shown)


@pytest.mark.parametrize("text", ["<b>1</b>, 2, 3", "1, 2, 3" + "9" * 100_000 + "x"])
def test_parse_triple_quotes_an_excerpt(text: str) -> None:
    with pytest.raises(ValueError) as info:
        parse_triple(text)
    assert len(str(info.value)) < 120
