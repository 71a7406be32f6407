"""app/panels/__init__.py: every panel is built, in order; one that fails is reported in its place
(escaped) and the others still work."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest

from app import panels
from app.session import PANEL_NAMES


def test_the_order_holds_every_panel_of_the_session_once():
    names = [name for _, name in panels.ORDER]
    assert len(set(names)) == len(names)
    assert set(PANEL_NAMES) <= set(names)
    assert all(module.__name__ == f"app.panels.{name}" for module, name in panels.ORDER)


def test_a_panel_that_fails_is_reported_in_its_place_and_the_others_are_built(monkeypatch):
    built: list[str] = []
    shown: list[str] = []
    session: Any = SimpleNamespace(client=SimpleNamespace(gui=SimpleNamespace(
        add_html=lambda content: shown.append(content) or built.append("<message>"))))

    def build_of(name: str) -> Any:
        def build(s: Any) -> None:
            assert s is session
            if name == "params":
                raise RuntimeError("<b>broken</b>")
            built.append(name)
        return build

    for module, name in panels.ORDER:
        monkeypatch.setattr(module, "build", build_of(name))
    panels.build_all(session)
    names = [name for _, name in panels.ORDER]
    assert built == ["state", "<message>", *names[2:]]
    assert len(shown) == 1 and "params panel unavailable" in shown[0]
    assert "&lt;b&gt;broken&lt;/b&gt;" in shown[0] and "<b>" not in shown[0]


@pytest.mark.parametrize("module, name", panels.ORDER)
def test_every_panel_module_has_a_build(module, name):
    assert callable(module.build), name
