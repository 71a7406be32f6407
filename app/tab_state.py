"""One tab's state under its lock: the current ``LabState``, which groups of it the next display
update must push into the input widgets, and the change counter the display catches up with.

Pure Python (no viser): ``app.session.Session`` owns one and changes it from viser's callback
threads; its update thread takes the latest state from it (``take``). The lock is re-entrant, and
``app.sim_control.SimControl`` shares it: a change and the simulation's reaction to it are one
atomic step.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterable, Iterator
from typing import Any

from rpr_core.lab_state import LabState

__all__ = ["PUSH_ALL", "TabState"]

# Groups of state a display update may have to push into the input widgets (changes that did not
# come from those widgets): the arm (its number and kinds of joints), joint values, parameters,
# view options, simulation status.
PUSH_ALL = frozenset({"arm", "q", "qd", "qdd", "params", "view", "sim", "camera"})


class TabState:
    """The state, the groups to push and the change counter, under ``lock``.

    ``wake`` is set by every ``kick``: the update thread waits on it.
    """

    def __init__(self, initial: LabState) -> None:
        self.lock = threading.RLock()
        self.wake = threading.Event()
        self._state = initial
        self._push: set[str] = set(PUSH_ALL)
        self._gen = 0  # bumped by every change; the display has caught up when rendered == gen
        self._rendered_gen = -1

    @property
    def state(self) -> LabState:
        with self.lock:
            return self._state

    def set(self, new: LabState, push: Iterable[str] = ()) -> LabState:
        """Make ``new`` the state (already validated) and note the groups to push."""
        with self.lock:
            self._state = new
            self._push.update(push)
        return new

    def replace(self, push: Iterable[str] = (), **changes: Any) -> LabState:
        """``set(state.replace(**changes))``: validated (``ValueError``, state unchanged)."""
        with self.lock:
            return self.set(self._state.replace(**changes), push)

    def note(self, *groups: str) -> None:
        """The next display update pushes ``groups`` into the widgets."""
        with self.lock:
            self._push.update(groups)

    def advanced(self) -> None:
        """Count a change made by the update thread itself (no wake-up needed)."""
        with self.lock:
            self._gen += 1

    def kick(self) -> None:
        """Count a change and wake the update thread."""
        self.advanced()
        self.wake.set()

    def take(self) -> tuple[LabState, frozenset[str], int]:
        """(state, groups to push, change count) for one display update; clears the groups."""
        with self.lock:
            pushed = frozenset(self._push)
            self._push.clear()
            return self._state, pushed, self._gen

    def rendered(self, gen: int) -> None:
        """The display now shows every change up to ``gen``."""
        with self.lock:
            self._rendered_gen = gen

    def settled(self) -> bool:
        """True when the display shows every change made so far."""
        with self.lock:
            return self._rendered_gen == self._gen and not self._push

    @contextlib.contextmanager
    def hold(self, *, wait: bool = True) -> Iterator[bool]:
        """Hold the lock for a block (``Session.hold``): yields True, or False at once, holding
        nothing, with ``wait=False`` while another thread holds it."""
        got = self.lock.acquire(blocking=wait)
        try:
            yield got
        finally:
            if got:
                self.lock.release()
