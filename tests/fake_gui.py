"""A stand-in for viser's ``client.gui`` for panel tests that run without a browser.

``FakeGui`` records each control by its label (``by_label``) and every HTML element in order
(``html``); ``FakeHandle.fire(value)`` does what a browser edit does: it sets the value and runs
the control's callbacks with an event that carries a client.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any


class FakeHandle:
    """One control or element: the properties the panels read and write, and its callbacks."""

    def __init__(self, value: Any = None, **props: Any) -> None:
        self.value = value
        self.content = props.get("content", "")
        self.visible = props.get("visible", True)
        self.disabled = props.get("disabled", False)
        self.min, self.max = props.get("min"), props.get("max")
        self.options: tuple[str, ...] = tuple(props.get("options", ()))
        self.callbacks: list[Any] = []

    def on_update(self, cb: Any) -> Any:
        self.callbacks.append(cb)
        return cb

    on_click = on_update

    def fire(self, value: Any = None) -> None:
        """What a browser edit does: set the value, run the callbacks with a client."""
        if value is not None:
            self.value = value
        event = SimpleNamespace(client=object())
        for cb in self.callbacks:
            cb(event)

    def __enter__(self) -> FakeHandle:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class FakeGui:
    """``client.gui``: ``add_*`` make ``FakeHandle`` s; ``unique`` refuses a label used twice."""

    def __init__(self, *, unique: bool = False) -> None:
        self.unique = unique
        self.by_label: dict[str, FakeHandle] = {}
        self.html: list[FakeHandle] = []
        self.folders: dict[str, FakeHandle] = {}

    def add_folder(self, label: str, **kw: Any) -> FakeHandle:
        self.folders[label] = h = FakeHandle(**kw)
        return h

    def add_html(self, content: str, **kw: Any) -> FakeHandle:
        h = FakeHandle(content=content, **kw)
        self.html.append(h)
        return h

    def _add(self, label: str, value: Any = None, **kw: Any) -> FakeHandle:
        assert not (self.unique and label in self.by_label), label
        self.by_label[label] = h = FakeHandle(value, **kw)
        return h

    def add_number(self, label: str, initial: float, **kw: Any) -> FakeHandle:
        return self._add(label, initial, **kw)

    def add_slider(self, label: str, *, initial_value: float, **kw: Any) -> FakeHandle:
        return self._add(label, initial_value, **kw)

    def add_text(self, label: str, initial: str, **kw: Any) -> FakeHandle:
        return self._add(label, initial, **kw)

    def add_checkbox(self, label: str, initial: bool, **kw: Any) -> FakeHandle:
        return self._add(label, initial, **kw)

    def add_dropdown(self, label: str, options: Any, initial_value: str | None = None,
                     **kw: Any) -> FakeHandle:
        return self._add(label, initial_value, options=options, **kw)

    def add_button(self, label: str, **kw: Any) -> FakeHandle:
        return self._add(label, **kw)

    def add_button_group(self, label: str, options: Any, **kw: Any) -> FakeHandle:
        return self._add(label, options[0], options=options, **kw)
