"""app/sim_control.py: play, pause, step, reset and the solver budget, driven directly (no update
thread, no viser): each frame is one ``advance`` call."""

from __future__ import annotations

from typing import Any

import pytest

from app.sim_control import FRAME_DT, STEP_BACKLOG, SimControl
from app.tab_state import TabState
from rpr_core import RPRParams
from rpr_core.lab_state import LabState


class Notes:
    def __init__(self) -> None:
        self.titles: list[str] = []

    def __call__(self, title: str, body: str, **_: Any) -> None:
        self.titles.append(title)


@pytest.fixture
def sim() -> SimControl:
    return SimControl(TabState(LabState(q=(0.0, 0.1, 0.0))), Notes())


def test_a_started_simulation_moves_the_tabs_state_frame_by_frame(sim: SimControl) -> None:
    sim.start({"source": "free"})
    assert sim.running and sim.info().active
    sim.tab.take()
    got = sim.advance(FRAME_DT)
    state, pushed, _ = sim.tab.take()
    assert got == pytest.approx(FRAME_DT) and state.q[0] < 0.0  # it falls under gravity
    assert {"q", "qd", "qdd"} <= pushed and len(sim.history) == 1
    info = sim.info()
    assert info.t == pytest.approx(FRAME_DT) and info.work == 0.0 and info.source == "free"


def test_reset_puts_the_arm_back_where_it_started(sim: SimControl) -> None:
    sim.start()
    sim.advance(FRAME_DT)
    sim.reset()
    assert sim.tab.state.q == (0.0, 0.1, 0.0) and sim.tab.state.qd == (0.0, 0.0, 0.0)
    assert not sim.info().active and len(sim.history) == 0


def test_an_edit_while_paused_restarts_from_the_edited_state(sim: SimControl) -> None:
    sim.start()
    sim.pause()
    sim.tab.replace({"q"}, q=(0.5, 0.2, 0.0))
    sim.take_over()
    assert sim.stale and not sim.running
    sim.resume()
    assert sim.running and not sim.stale
    assert tuple(sim.simulator.q) == (0.5, 0.2, 0.0)  # type: ignore[union-attr]
    sim.reset()
    assert sim.tab.state.q == (0.0, 0.1, 0.0)  # reset still goes back to the first start


def test_a_result_of_a_reset_simulation_is_not_shown(sim: SimControl) -> None:
    sim.start()
    sim.pause()
    running = sim.simulator
    assert running is not None
    real = running.advance

    def advance_then_reset(dt: float, budget: Any = None) -> Any:
        out = real(dt, budget=budget)
        sim.reset()  # e.g. the Reset button while the frame solved
        return out

    running.advance = advance_then_reset  # type: ignore[method-assign]
    assert sim.advance(FRAME_DT) == 0.0
    assert sim.tab.state.q == (0.0, 0.1, 0.0) and len(sim.history) == 0


def test_step_requests_wait_in_a_bounded_backlog(sim: SimControl) -> None:
    for _ in range(100):
        sim.step()
    assert not sim.running and sim.info().active  # started, paused
    running, steps, speed = sim.take_frame()
    assert (running, steps, speed) == (False, STEP_BACKLOG, 1.0)
    assert sim.take_frame()[1] == 0  # taken


def test_parameters_the_simulator_refuses_change_nothing(sim: SimControl) -> None:
    from rpr_core.simulation import SimulationError

    sim.start()
    running = sim.simulator
    assert running is not None

    def refuse(params: Any) -> Any:
        raise SimulationError("no")

    running.set_params = refuse  # type: ignore[method-assign]
    with pytest.raises(ValueError, match="cannot go on with these parameters"):
        sim.retune(RPRParams(m1=3.0), moved=False)
    assert sim.running and not sim.stale


def test_the_rate_note_shows_while_the_solver_falls_behind(sim: SimControl) -> None:
    from app.sim_control import RATE_HOLD

    sim.start()
    sim.track_rate(FRAME_DT, FRAME_DT / 4, FRAME_DT)
    assert sim.info().rate == pytest.approx(0.25)
    for _ in range(RATE_HOLD):
        sim.track_rate(FRAME_DT, FRAME_DT, FRAME_DT)
    assert sim.info().rate is None


def test_end_stop_impacts_are_counted_and_announced(sim: SimControl) -> None:
    sim.tab.replace((), params=RPRParams(g=0.0), q=(0.0, 0.3, 0.0), qd=(0.0, 1.0, 0.0))
    sim.start()
    sim.pause()
    events = sim.retune(RPRParams(g=0.0, q2_max=0.2), moved=True)  # onto the outer stop
    sim.announce(events)
    assert sim.info().events == 1 and sim.info().energy_lost > 0
    assert sim.stale and sim._notify.titles == ["End stop"]  # type: ignore[attr-defined]
