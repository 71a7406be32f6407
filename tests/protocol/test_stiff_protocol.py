"""No freeze from a gain, over viser's websocket protocol (no browser): one tab runs
the worst simulation the Simulation panel allows (every gain at its maximum) while a second tab
moves a slider. The second tab's numbers keep coming, the stiff tab keeps drawing frames (slower
than real time, and says so), and a gain over its maximum is refused inline.

Figures (latency ratios against quiet, per-frame solver time) are printed by bench/bench_stiff.py;
these tests only bound behaviour generously (a busy machine)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from viser_client import ProtocolClient

from app.panels.simulation import SOURCE_LABELS
from rpr_core import inverse_dynamics
from rpr_core.torque_spec import LIMITS

Q1 = "q₁ [rad]"


class Tab:
    def __init__(self, lab: Any) -> None:
        before = {s.client_id for s in lab.sessions}
        self.client = ProtocolClient(lab.url)
        deadline = time.monotonic() + 60
        self.session: Any = None
        while self.session is None and time.monotonic() < deadline:
            new = [s for s in lab.sessions if s.client_id not in before and s.ready]
            self.session = new[0] if new else None
            time.sleep(0.02)
        assert self.session is not None, "no session for the protocol client"
        self.client.find("Run", timeout=60)
        self.session.wait_idle(30)

    def set(self, label: str, value: Any) -> None:
        self.client.set_value(self.client.find(label), value)
        time.sleep(0.07)  # a browser sends changes to different inputs >= 50 ms apart

    def close(self) -> None:
        self.client.close()


@pytest.fixture
def tabs(lab: Any) -> Iterator[Any]:
    opened: list[Tab] = []

    def open_tab() -> Tab:
        t = Tab(lab)
        opened.append(t)
        return t

    yield open_tab
    for t in opened:
        t.close()
    deadline = time.monotonic() + 10
    while lab.sessions and time.monotonic() < deadline:
        time.sleep(0.02)


def display_latency(tab: Tab, value: float) -> float:
    """Seconds from moving q1 to the tab being sent the new tau1 (computed independently)."""
    st = tab.session.state.replace(q=(value, *tab.session.state.q[1:]))
    want = float(inverse_dynamics(np.array(st.q), np.array(st.qd), np.array(st.qdd),
                                  st.params)[0])
    t0 = time.perf_counter()
    tab.client.set_value(tab.client.find(Q1), float(value))
    tab.client.wait_for(lambda: (v := tab.client.live_value("tau1")) is not None
                        and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 30, "tau1")
    return time.perf_counter() - t0


def play_worst_allowed(tab: Tab) -> None:
    """PD with every gain at its maximum, its set point far away, chosen through the GUI."""
    kp, kd = (LIMITS["Kp"],) * 3, (LIMITS["Kd"],) * 3
    tab.set("Torque source", SOURCE_LABELS["pd"])
    tab.set("q_ref [rad, m, rad]", (LIMITS["reference"], 0.35, -LIMITS["reference"]))
    tab.set("Kp [1/s²]", kp)
    tab.set("Kd [1/s]", kd)
    tab.set("Run", "Play")
    s = tab.session
    deadline = time.monotonic() + 30
    while not (s.simulating and s.simulation_spec.get("Kp") == list(kp)
               and s.simulation_spec.get("Kd") == list(kd)):
        assert time.monotonic() < deadline, (s.simulating, s.simulation_spec)
        time.sleep(0.02)


def test_a_gain_over_its_maximum_is_refused_inline(lab: Any, tabs: Any) -> None:
    tab = tabs()
    tab.set("Torque source", SOURCE_LABELS["pd"])
    tab.set("Kp [1/s²]", (1e9, 60.0, 60.0))
    tab.client.wait_for(lambda: tab.client.html_containing("Kp must be &lt;= 10000"), 20,
                        "the inline refusal")
    assert tab.session.simulation_spec.get("Kp") != [1e9, 60.0, 60.0]
    assert tab.session.errors == []
    # The browser is told the same maxima (input max and hint).
    for label, key in (("Kp [1/s²]", "Kp"), ("Kd [1/s]", "Kd"),
                       ("τ constant [N·m, N, N·m]", "tau")):
        props = tab.client.component(tab.client.find(label)).props
        assert list(props["max"]) == [LIMITS[key]] * 3, (label, props)
        assert f"{LIMITS[key]:g}" in props["hint"]
    props = tab.client.component(tab.client.find("Frequency [Hz]")).props
    assert props["max"] == LIMITS["frequency"]


def test_the_worst_allowed_simulation_stalls_no_other_tab(lab: Any, tabs: Any) -> None:
    watcher, stiff = tabs(), tabs()
    quiet = [display_latency(watcher, v) for v in (0.1, 0.2, 0.3)]
    play_worst_allowed(stiff)
    frames0 = stiff.session.render_count
    t_sim0 = stiff.session.simulation_time
    # The hub and every other thread can take the stiff tab's lock at any time.
    holds: list[float] = []
    stop = threading.Event()

    def probe() -> None:
        while not stop.is_set():
            t0 = time.perf_counter()
            with stiff.session.hold(wait=True):
                holds.append(time.perf_counter() - t0)
            time.sleep(0.02)

    th = threading.Thread(target=probe)
    th.start()
    try:
        busy = [display_latency(watcher, v) for v in (0.4, 0.5, 0.6, 0.7, 0.8)]
        time.sleep(1.0)
    finally:
        stop.set()
        th.join()
    s = stiff.session
    assert s.simulating and s.errors == [] and watcher.session.errors == []
    assert s.render_count - frames0 >= 5  # the stiff tab keeps drawing
    assert s.simulation_time > t_sim0  # and its simulation moves on
    assert max(holds) < 2.0, max(holds)  # nobody waits for a solve
    # Generous: the machine is shared; bench/bench_stiff.py prints the real ratio.
    assert max(busy) < max(3.0, 10 * max(quiet)), (quiet, busy)
    stiff.set("Run", "Pause")


def test_a_stiff_arm_is_taken_over_by_an_implicit_method_and_says_so(lab: Any, tabs: Any) -> None:
    """Parameters the panel allows (a light link 3) make the lessons' PD stiff: LSODA takes over
    and the status says so; the simulation keeps moving."""
    tab = tabs()
    tab.session.update_params(I3z=1e-6, lc3=0.0)
    tab.set("Torque source", SOURCE_LABELS["pd"])
    tab.set("Run", "Play")
    tab.client.wait_for(lambda: tab.client.html_containing('data-k="sim_solver">LSODA'), 30,
                        "the implicit solver in the status")
    t0 = tab.session.simulation_time
    time.sleep(0.5)
    assert tab.session.simulation_time > t0 and tab.session.errors == []
    tab.set("Run", "Pause")


def test_a_simulation_the_solver_cannot_keep_up_with_says_so(lab: Any, tabs: Any,
                                                             monkeypatch: Any) -> None:
    """With a solver budget far below what the motion needs (as on a slow laptop), frames
    advance less than real time and the status says "running at ...× real time"."""
    import re

    import app.render_loop

    monkeypatch.setattr(app.render_loop, "SOLVER_BUDGET", 1e-5)
    tab = tabs()
    play_worst_allowed(tab)
    found = tab.client.wait_for(lambda: tab.client.html_containing('data-k="sim_rate"'), 30,
                                "the slow-down note")
    m = re.search(r"running at ([0-9.e+-]+)× real time", found[0])
    assert m is not None and 0.0 < float(m.group(1)) < 0.95, found[0]
    assert tab.session.simulating and tab.session.errors == []
    tab.set("Run", "Pause")
