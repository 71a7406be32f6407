"""app/tab_state.py: the tab's state under its lock, the groups to push, the change counter."""

from __future__ import annotations

import subprocess
import sys

import pytest
from lock_holder import held_elsewhere

from app.tab_state import PUSH_ALL, TabState
from rpr_core.lab_state import LabState


def test_the_first_update_pushes_everything_and_then_only_what_changed() -> None:
    tab = TabState(LabState())
    state, pushed, gen = tab.take()
    assert state == LabState() and pushed == PUSH_ALL
    tab.replace({"q"}, q=(0.1, 0.0, 0.0))
    state, pushed, _ = tab.take()
    assert state.q == (0.1, 0.0, 0.0) and pushed == {"q"}
    assert tab.take()[1] == frozenset()  # taken: cleared


def test_an_invalid_change_raises_and_keeps_the_state() -> None:
    tab = TabState(LabState())
    tab.take()
    with pytest.raises(ValueError):
        tab.replace({"q"}, q=(0.0, 9.0, 0.0))  # q2 outside the stroke
    assert tab.state == LabState() and tab.take()[1] == frozenset()


def test_settled_once_the_display_caught_up_with_every_change() -> None:
    tab = TabState(LabState())
    assert not tab.settled()
    _, _, gen = tab.take()
    tab.rendered(gen)
    assert tab.settled()
    tab.kick()
    assert not tab.settled() and tab.wake.is_set()
    _, _, gen = tab.take()
    tab.rendered(gen)
    tab.note("sim")  # a group still to push is not settled either
    assert not tab.settled()


def test_hold_without_waiting_yields_false_while_another_thread_holds_the_lock() -> None:
    tab = TabState(LabState())
    with held_elsewhere(lambda: tab.lock), tab.hold(wait=False) as got:
        assert not got
    with tab.hold(wait=False) as got:
        assert got


def test_the_parts_of_a_session_import_no_viser() -> None:
    code = ("import sys, app.tab_state, app.sim_control, app.render_loop, app.tab;"
            "print([m for m in ('viser', 'sympy') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    assert out == "[]"
