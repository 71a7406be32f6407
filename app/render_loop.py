"""One tab's update thread: it takes the latest state, advances a playing simulation by a frame,
computes one ``Snapshot`` and has the renderers assign handle properties.

Each display update goes out as two message windows: the panels' numbers first, the 3D scene
``SCENE_LAG`` later. viser's client applies a window of GUI-only messages at once but holds a
window that touches the scene until its next WebGL frame; with software rendering (no GPU) that
frame takes tens of milliseconds, and the numbers would wait for it.

Needs of the client only ``atomic()`` and ``flush()``, and is given the wait for viser's sender
(``app.viser_compat.wait_taken``): it imports no viser, and tests drive it with stand-ins.
"""

from __future__ import annotations

import sys
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

from app.sim_control import FRAME_DT, SimControl
from app.snapshot import Snapshot, compute_snapshot
from app.tab import Renderer
from app.tab_state import TabState

__all__ = ["FRAME_BUDGET", "MAX_FRAME_ADVANCE", "SCENE_LAG", "SOLVER_BUDGET", "RenderLoop"]

MAX_FRAME_ADVANCE = 0.1  # never advance more than this per frame (slow machine) [s]
# Share of one core that the displays of all playing simulations may use together: with many tabs
# simulating at once each display slows down instead of the whole server.
FRAME_BUDGET = 0.3
# Wall-clock time the solver may take in one display frame [s]: one frame's share of
# FRAME_BUDGET. A motion it cannot integrate in time advances less, and the simulation runs
# slower than real time (the Simulation panel says by how much) instead of freezing the tab.
SOLVER_BUDGET = FRAME_BUDGET * FRAME_DT
# Delay between the panels' window and the scene's window of one display update [s]: long enough
# for the browser to take the numbers' window on its own before a scene window makes it wait for
# a WebGL frame, short enough that the arm follows within a frame. Measured in headless Chromium
# (bench/bench_latency.py): 5, 10, 15 and 20 ms all keep the numbers first, no delay does not.
SCENE_LAG = 0.01


class RenderLoop:
    """The update thread of one tab (module docstring).

    Parameters
    ----------
    tab, sim
        The tab's state and simulation.
    client
        Has ``atomic()`` and ``flush()`` (a ``viser.ClientHandle``).
    wait_sent
        Returns once the client's sender has taken every message queued so far.
    playing
        How many tabs of the server play a simulation now (they share ``FRAME_BUDGET``).
    after_render
        Called after every display update (the session's listeners).
    name
        For the thread and the error messages.
    """

    def __init__(self, tab: TabState, sim: SimControl, client: Any, *,
                 wait_sent: Callable[[], None], playing: Callable[[], int],
                 after_render: Callable[[], None], name: str) -> None:
        self.tab, self.sim, self.client = tab, sim, client
        self._wait_sent = wait_sent
        self._playing = playing
        self._after_render = after_render
        self.name = name
        self.renderers: list[Renderer] = []  # the panels
        self.scene_renderers: list[Renderer] = []  # the 3D view
        self.last_snapshot: Snapshot | None = None
        self.render_count = 0  # display updates done (tests wait on it)
        self.errors: list[str] = []  # exceptions caught in the update thread
        self.frame_cost = 0.0  # [s] CPU per playing frame, see frame_period
        self.thread: threading.Thread | None = None
        self._closed = False

    def start(self) -> None:
        """Start the update thread (draws the first frame at once)."""
        if self.thread is None and not self._closed:
            self.thread = threading.Thread(target=self._loop, name=self.name, daemon=True)
            self.thread.start()
            self.tab.kick()

    def close(self) -> None:
        """Stop the update thread."""
        self._closed = True
        self.tab.wake.set()
        t = self.thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout=2.0)

    def frame_period(self) -> float:
        """Display period while playing: ``FRAME_DT``, stretched when many tabs play at once so
        that their frames together use at most ``FRAME_BUDGET`` of one core."""
        return max(FRAME_DT, self._playing() * self.frame_cost / FRAME_BUDGET)

    def _wait(self, last: float, period: float) -> float:
        """Sleep until there is work: the next frame while playing, a Step, or a change."""
        running, stepping = self.sim.waiting()
        if running:
            period = self.frame_period()
            self.tab.wake.wait(timeout=max(0.0, period - (time.perf_counter() - last)))
        elif not stepping:
            self.tab.wake.wait()
        return period

    def _loop(self) -> None:
        last = time.perf_counter()
        period = FRAME_DT
        while not self._closed:
            period = self._wait(last, period)
            if self._closed:
                break
            self.tab.wake.clear()
            now = time.perf_counter()
            try:
                running, cpu = self._advance(now - last, period)
                last = now
                self.render_once()
                if running:  # CPU cost of a playing frame, smoothed
                    self.frame_cost += 0.2 * (time.thread_time() - cpu - self.frame_cost)
            except Exception as e:  # never let one bad update kill the tab's thread
                self.errors.append(f"{e!r}")
                print(f"[rpr-lab] {self.name}: update failed: {e!r}", file=sys.stderr)
                traceback.print_exc()
                time.sleep(0.05)

    def _advance(self, elapsed: float, period: float) -> tuple[bool, float]:
        """Advance the simulation for one frame (playing, or the Steps asked for); returns
        (playing, the thread's CPU time when the frame began)."""
        running, steps, speed = self.sim.take_frame()
        cpu = time.thread_time()
        if running:
            wanted = min(elapsed, max(MAX_FRAME_ADVANCE, 1.5 * period)) * speed
            got = self.sim.advance(wanted, SOLVER_BUDGET)
            self.sim.track_rate(wanted, got, elapsed)
        elif steps:
            for _ in range(steps):
                self.sim.advance(FRAME_DT * speed, SOLVER_BUDGET)
        return running, cpu

    def render_once(self) -> None:
        """One display update: the numbers' window, then the scene's (module docstring)."""
        with self.tab.lock:  # the state and the simulation's status of the same moment
            state, pushed, gen = self.tab.take()
            info = self.sim.info()
        snap = compute_snapshot(state, info)
        self._send(self.renderers, snap, pushed)
        if self.scene_renderers:
            # The scene's atomic block must not start before viser's sender has taken the
            # numbers' window: it would hold that back too (a busy server is slow to take it).
            self._wait_sent()
            time.sleep(SCENE_LAG)
            self._send(self.scene_renderers, snap, pushed)
        self.last_snapshot = snap
        self.tab.rendered(gen)
        self.render_count += 1
        self._after_render()

    def _send(self, renderers: list[Renderer], snap: Snapshot, pushed: frozenset[str]) -> None:
        """Run ``renderers`` and send what they changed as one message window, now."""
        with self.client.atomic():  # nothing of this client's leaves until the block ends
            for renderer in list(renderers):
                try:
                    renderer(snap, pushed)
                except Exception as e:
                    self.errors.append(f"{renderer!r}: {e!r}")
                    print(f"[rpr-lab] renderer failed: {e!r}", file=sys.stderr)
                    traceback.print_exc()
        self.client.flush()

    def wait_idle(self, timeout: float = 10.0) -> Snapshot:
        """Block until the display shows every change made so far (tests)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            done = self.tab.settled()  # before the snapshot: it is set before the count
            snap = self.last_snapshot
            if done and snap is not None:
                return snap
            time.sleep(0.01)
        raise TimeoutError("the session did not settle")
