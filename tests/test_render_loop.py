"""app/render_loop.py: the update thread with a stand-in client (no viser): the first update, the
two windows, errors that do not stop it, the listeners. (The shared frame budget is tested
through the session, tests/test_app_session.py.)"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any

import pytest

from app.render_loop import RenderLoop
from app.sim_control import SimControl
from app.tab_state import PUSH_ALL, TabState
from rpr_core.lab_state import LabState


class Client:
    """``atomic()`` and ``flush()``, recording what happened in which order."""

    def __init__(self) -> None:
        self.log: list[str] = []

    @contextlib.contextmanager
    def atomic(self) -> Iterator[None]:
        self.log.append("begin")
        yield
        self.log.append("end")

    def flush(self) -> None:
        self.log.append("flush")


@pytest.fixture
def loop() -> Iterator[RenderLoop]:
    tab = TabState(LabState())
    client = Client()
    after = threading.Event()
    lp = RenderLoop(tab, SimControl(tab, lambda *a, **k: None), client,
                    wait_sent=lambda: client.log.append("sent"), playing=lambda: 1,
                    after_render=after.set, name="test-loop")
    lp.after = after  # type: ignore[attr-defined]
    yield lp
    lp.close()


def test_the_first_update_pushes_everything_and_each_window_is_flushed(loop: RenderLoop) -> None:
    seen: list[tuple[str, frozenset[str]]] = []
    loop.renderers.append(lambda snap, pushed: seen.append(("panel", pushed)))
    loop.scene_renderers.append(lambda snap, pushed: seen.append(("scene", pushed)))
    loop.start()
    snap = loop.wait_idle(60)
    assert snap.state == LabState() and loop.after.is_set()  # type: ignore[attr-defined]
    assert seen[:2] == [("panel", PUSH_ALL), ("scene", PUSH_ALL)]
    # The numbers' window is sent, the sender has taken it, then the scene's window.
    assert loop.client.log[:6] == ["begin", "end", "flush", "sent", "begin", "end"]


def test_a_failing_renderer_is_reported_and_the_others_still_run(loop: RenderLoop) -> None:
    def bad(snap: Any, pushed: frozenset[str]) -> None:
        raise RuntimeError("boom")

    drawn: list[Any] = []
    loop.renderers.extend([bad, lambda snap, pushed: drawn.append(snap.state.q)])
    loop.start()
    loop.wait_idle(60)
    loop.tab.replace({"q"}, q=(0.2, 0.0, 0.0))
    loop.tab.kick()
    assert loop.wait_idle(60).state.q == (0.2, 0.0, 0.0)
    assert drawn[-1] == (0.2, 0.0, 0.0) and any("boom" in e for e in loop.errors)


def test_close_stops_the_thread(loop: RenderLoop) -> None:
    loop.start()
    loop.wait_idle(60)
    thread = loop.thread
    assert thread is not None and thread.is_alive()
    loop.close()
    assert not thread.is_alive()
