"""app/panels/state.py without a browser: typed q, q̇, q̈ and slider errors are shown as text."""

from __future__ import annotations

import html
from typing import Any

import pytest
from fake_gui import FakeGui
from hostile_text import PAYLOADS, assert_inert

from app.panels.state import build, parse_triple
from rpr_core._excerpt import excerpt
from rpr_core.lab_state import LabState


class _Session:
    def __init__(self) -> None:
        self.client = type("Client", (), {"gui": FakeGui()})()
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
