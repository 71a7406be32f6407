"""app/session.py without a browser: state ownership, bursts from many threads, simulation
(through the session, with its parts: app/tab_state.py, app/sim_control.py, app/render_loop.py)."""

from __future__ import annotations

import contextlib
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import rpr_core
from app.config import ServerConfig
from app.session import Session
from rpr_core import RPRParams
from rpr_core.lab_state import LabState


class _Client:
    """Just enough of a viser ClientHandle for the state logic (no GUI is built)."""

    client_id = 7

    def __init__(self) -> None:
        self.notes: list[tuple[str, str]] = []
        self.flushes: list[float] = []

    def add_notification(self, title: str, body: str, **kw: Any) -> None:
        self.notes.append((title, body))

    def atomic(self) -> contextlib.nullcontext[None]:
        return contextlib.nullcontext()

    def flush(self) -> None:
        self.flushes.append(time.perf_counter())


@pytest.fixture
def session():
    s = Session(SimpleNamespace(config=ServerConfig(), sessions=[]), _Client())  # type: ignore[arg-type]
    seen: list[Any] = []
    s.on_render(lambda snap, pushed: seen.append((snap, pushed)))
    s.seen = seen  # type: ignore[attr-defined]
    s.start()
    yield s
    s.close()


def test_first_update_pushes_everything(session):
    snap = session.wait_idle()
    assert snap.state == LabState()
    first_pushed = session.seen[0][1]
    assert {"q", "qd", "qdd", "params", "view"} <= first_pushed


def test_numbers_are_sent_before_the_scene_of_the_same_update():
    from app import render_loop

    s = Session(SimpleNamespace(config=ServerConfig(), sessions=[]), _Client())  # type: ignore[arg-type]
    calls: list[tuple[str, float, Any]] = []
    s.on_render(lambda snap, pushed: calls.append(("scene", time.perf_counter(), snap)),
                scene=True)
    s.on_render(lambda snap, pushed: calls.append(("panel", time.perf_counter(), snap)))
    s.start()
    try:
        s.wait_idle()
    finally:
        s.close()
    (panel, t_panel, snap_a), (scene, t_scene, snap_b) = calls[:2]
    assert (panel, scene) == ("panel", "scene")  # registration order does not matter
    assert snap_a is snap_b  # one snapshot, two windows
    first_flush, second_flush = s.client.flushes[:2]
    assert t_panel < first_flush < t_scene < second_flush  # each window sent when drawn
    # Drawn only after the lag: the scene's atomic block must not hold back the numbers.
    assert t_scene - first_flush >= render_loop.SCENE_LAG * 0.99


def test_shown_history_is_our_own_unless_a_provider_gives_another(session):
    from app.sim_history import SimHistory

    assert session.shown_history() is session.history
    other = SimHistory()
    session.history_provider = lambda: other
    assert session.shown_history() is other
    session.history_provider = lambda: None
    assert session.shown_history() is session.history


def test_burst_from_many_threads_ends_on_the_final_state(session):
    # 32 threads (viser's pool size) each set one component many times; the last write of each
    # component is known, so the final state is known.
    def work(k: int) -> None:
        name, i = ("q", "qd", "qdd")[k % 3], (k // 3) % 3
        for n in range(40):
            session.set_component(name, i, 0.001 * n + 0.01 * i, _from_widget=True)

    with ThreadPoolExecutor(max_workers=32) as pool:
        list(pool.map(work, range(32)))
    snap = session.wait_idle()
    expected = tuple(0.039 + 0.01 * i for i in range(3))
    assert snap.state.q == pytest.approx(expected)
    assert snap.state.qd == pytest.approx(expected)
    assert snap.state.qdd == pytest.approx(expected)
    # What is displayed is computed from exactly that state.
    q, qd, qdd = (np.array(v) for v in (snap.state.q, snap.state.qd, snap.state.qdd))
    np.testing.assert_allclose(snap.tau, rpr_core.inverse_dynamics(q, qd, qdd, RPRParams()),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(snap.D, rpr_core.inertia_matrix(q, RPRParams()), rtol=1e-14)
    # Far fewer display updates than writes: updates coalesce to the latest state.
    assert session.render_count < 32 * 40
    # Widget writes are not pushed back into the widgets.
    assert all("q" not in pushed for _, pushed in session.seen[1:])


def test_invalid_input_raises_and_keeps_the_previous_state(session):
    session.set_state(q=(0.3, 0.1, -0.2))
    before = session.state
    for bad in ({"q": (0.0, 9.0, 0.0)}, {"qd": (np.nan, 0, 0)}, {"qdd": (1, 2)},
                {"q": "abc"}):
        with pytest.raises(ValueError):
            session.set_state(**bad)
        assert session.state == before
    with pytest.raises(ValueError):
        session.set_view(theme="sepia")
    with pytest.raises(ValueError):
        session.set_view(warp_drive=True)
    with pytest.raises(ValueError):
        session.set_params({"m1": 1.0})
    with pytest.raises(ValueError):
        session.show_panels(["state", "secrets"])
    assert session.state == before
    assert session.wait_idle().state == before
    assert session.errors == []


def test_huge_and_long_values_are_value_errors_quoting_an_excerpt(session):
    """An int too large for a float is refused like inf; the message stays short."""
    before = session.state
    for bad in ((10 ** 400, 0, 0), (0, 0, float("inf")), ["<b>" + "x" * 100_000, 0, 0],
                "<svg>" * 10_000):
        with pytest.raises(ValueError) as info:
            session.set_state(qd=bad)
        assert len(str(info.value)) < 120, str(info.value)[:200]
        assert session.state == before
    assert session.wait_idle().state == before
    assert session.errors == []


def test_two_parameter_fields_edited_at_once_both_keep_their_change(session, monkeypatch):
    # Each set_params dawdles (as a busy machine might) so that the two edits overlap.
    real = session.set_params
    entered = threading.Event()

    def slow_set_params(params: RPRParams, **kw: Any) -> LabState:
        entered.set()
        time.sleep(0.05)
        return real(params, **kw)

    monkeypatch.setattr(session, "set_params", slow_set_params)
    a = threading.Thread(target=lambda: session.update_params(m1=5.0, _from_widget=True))
    b = threading.Thread(target=lambda: session.update_params(m2=6.0, _from_widget=True))
    a.start()
    assert entered.wait(10)
    b.start()
    a.join(10)
    b.join(10)
    p = session.state.params
    assert (p.m1, p.m2) == (5.0, 6.0)
    assert session.wait_idle().state.params == p


def test_update_params_validates_and_keeps_the_previous_state(session):
    session.update_params(m3=2.5)
    before = session.state
    for bad in ({"m1": -1.0}, {"m1": "x"}, {"m1": 10**400}, {"m1": True}, {"warp": 1.0}):
        with pytest.raises(ValueError):
            session.update_params(**bad)
        assert session.state == before
    assert before.params.m3 == 2.5


def test_changing_the_stroke_clamps_q2(session):
    session.set_state(q=(0.0, 0.35, 0.0))
    session.set_params(RPRParams(q2_max=0.2))
    snap = session.wait_idle()
    assert snap.state.q[1] == 0.2
    assert "q" in set().union(*(p for _, p in session.seen))


def test_a_stroke_narrowed_under_a_moving_slider_counts_and_reports_the_impact(session):
    session.set_params(RPRParams(g=0.0))
    session.set_state(q=(0.0, 0.3, 0.0), qd=(0.0, 1.0, 0.0))
    session.start_simulation({"source": "free"})
    session.pause_simulation()
    session.set_params(RPRParams(g=0.0, q2_max=0.2))  # q2 = 0.3 moving outward: onto the stop
    snap = session.wait_idle()
    assert snap.sim.events == 1 and snap.sim.energy_lost > 0
    assert [title for title, _ in session.client.notes] == ["End stop"]


def test_listeners_run_after_updates(session):
    calls = []
    remove = session.add_listener(lambda s: calls.append(s.last_snapshot.state.q))
    session.set_state(q=(0.1, 0.0, 0.0))
    session.wait_idle()
    assert calls and calls[-1] == (0.1, 0.0, 0.0)
    remove()
    n = len(calls)
    session.set_state(q=(0.2, 0.0, 0.0))
    session.wait_idle()
    assert len(calls) == n


def test_simulation_runs_pauses_resets(session):
    pytest.importorskip("rpr_core.simulation")
    session.set_state(q=(0.0, 0.1, 0.0))
    session.start_simulation({"source": "free"})
    assert session.simulating
    deadline = time.monotonic() + 60
    while session.simulation_time < 0.1 and time.monotonic() < deadline:  # a few frames
        time.sleep(0.01)
    session.pause_simulation()
    snap = session.wait_idle()
    assert not session.simulating and snap.sim.active and snap.sim.t > 0
    assert snap.state.q[0] < 0  # it fell under gravity
    # Energy is accounted for: free motion conserves it except for end-stop impacts.
    assert snap.sim.work == 0.0
    assert snap.E - snap.sim.energy0 == pytest.approx(-snap.sim.energy_lost, abs=1e-6)
    t = snap.sim.t
    session.step_simulation()
    assert session.wait_idle().sim.t > t
    session.reset_simulation()
    snap = session.wait_idle()
    assert snap.state.q == (0.0, 0.1, 0.0) and snap.state.qd == (0.0, 0.0, 0.0)
    assert not snap.sim.active
    with pytest.raises(ValueError):
        session.start_simulation({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, 1]})
    assert session.errors == []


def test_close_stops_the_thread():
    s = Session(SimpleNamespace(config=ServerConfig(), sessions=[]), _Client())  # type: ignore[arg-type]
    s.start()
    s.wait_idle()
    thread = s.render_loop.thread
    assert thread is not None and thread.is_alive()
    s.close()
    assert not thread.is_alive()


def test_frame_period_shares_one_core_budget_among_playing_tabs():
    from app.render_loop import FRAME_BUDGET
    from app.sim_control import FRAME_DT

    server = SimpleNamespace(config=ServerConfig(), sessions=[])
    s = Session(server, _Client())  # type: ignore[arg-type]
    s.render_loop.frame_cost = 0.01  # 10 ms of CPU per frame
    server.sessions = [SimpleNamespace(simulating=True)]
    assert s.render_loop.frame_period() == FRAME_DT  # one tab: full display rate
    server.sessions = [SimpleNamespace(simulating=running) for running in [True] * 40 + [False]]
    # 40 tabs share the budget
    assert s.render_loop.frame_period() == pytest.approx(40 * 0.01 / FRAME_BUDGET)


# --- no freeze from a gain; parameters all or nothing ----------------------------------------


def _stiff(session: Session) -> Any:
    """A paused simulation far stiffer than rpr_core.torque_spec allows (Kp = 1e9):
    seconds per frame."""
    session.set_state(q=(0.0, 0.2, 0.0))
    session.start_simulation({"source": "free"})
    session.pause_simulation()
    session.wait_idle()
    sim = session.sim_control.simulator
    sim.set_torque(rpr_core.PDGravityCompensation([0.5, 0.3, -0.5], Kp=1e9, Kd=1e3))
    return sim


def test_the_solver_runs_outside_the_session_lock(session):
    sim = _stiff(session)
    got: list[float] = []
    th = threading.Thread(target=lambda: got.append(session.sim_control.advance(1.0, budget=30.0)))
    th.start()
    try:
        time.sleep(0.3)  # the solve is under way: tens of seconds unless interrupted
        assert th.is_alive()
        t0 = time.perf_counter()
        with session.hold(wait=True):  # what the hub and the other threads need
            took = time.perf_counter() - t0
            assert th.is_alive()  # still solving while we hold the lock
        assert took < 2.0  # generous: free at once
        session.set_params(RPRParams(m1=2.5))  # waits for one solver step, not the solve
    finally:
        th.join(timeout=60)
    assert not th.is_alive() and 0.0 < got[0] < 1.0
    assert sim.params == session.state.params == RPRParams(m1=2.5)
    assert session.errors == []


def test_a_frame_has_a_solver_budget_and_says_when_it_falls_behind(session):
    from app.render_loop import SOLVER_BUDGET

    sim = _stiff(session)
    t0 = time.perf_counter()
    got = session.sim_control.advance(1 / 30, SOLVER_BUDGET)
    assert time.perf_counter() - t0 < 5.0  # unbudgeted, this frame takes seconds
    assert 0.0 < got < 1 / 30 and session.state.q == tuple(sim.q)  # published how far it got
    assert session.sim_control.info().rate is None  # not playing
    session.sim_control.running = True
    session.sim_control.track_rate(1 / 30, got, 1 / 30)
    info = session.sim_control.info()
    assert info.rate == pytest.approx(got * 30)
    # Caught up: the note stays a few frames, then goes.
    from app.sim_control import RATE_HOLD

    for _ in range(RATE_HOLD):
        session.sim_control.track_rate(1 / 30, 1 / 30, 1 / 30)
    assert session.sim_control.info().rate is None


def test_a_playing_stiff_simulation_slows_down_instead_of_freezing(session):
    _stiff(session)
    session.resume_simulation()
    n0 = session.render_count
    deadline = time.monotonic() + 30
    while session.render_count < n0 + 10 and time.monotonic() < deadline:
        time.sleep(0.05)
    session.pause_simulation()
    snap = session.wait_idle()
    assert session.render_count >= n0 + 10  # frames keep coming
    assert snap.sim.error is None and 0.0 < snap.sim.t
    assert any(s.sim.rate is not None and s.sim.rate < 0.5 for s, _ in session.seen)
    assert session.errors == []


def test_a_result_of_a_replaced_simulation_is_dropped(session):
    sim = _stiff(session)
    release = threading.Event()
    real = sim.advance

    def slow_advance(dt: float, budget: Any = None) -> Any:
        release.wait(10)
        return real(dt, budget=budget)

    sim.advance = slow_advance
    th = threading.Thread(target=lambda: session.sim_control.advance(1 / 30, 0.01))
    th.start()
    session.reset_simulation()  # while the frame solves
    release.set()
    th.join(10)
    snap = session.wait_idle()
    assert not snap.sim.active and snap.state.q == (0.0, 0.2, 0.0) and len(session.history) == 0


def test_parameters_are_set_all_or_nothing(session):
    from rpr_core.simulation import SimulationError

    session.start_simulation({"source": "free"})
    session.pause_simulation()
    session.wait_idle()
    sim = session.sim_control.simulator
    before = session.state

    def refuse(params: Any) -> Any:
        raise SimulationError("the controller failed at the new parameters")

    sim.set_params = refuse
    with pytest.raises(ValueError, match="cannot go on with these parameters"):
        session.set_params(RPRParams(m1=3.0, q2_max=0.1))
    assert session.state == before and sim.params == before.params
    # RPRParams itself refuses a singular D before anything is touched.
    with pytest.raises(ValueError, match="I3z and lc3"):
        session.update_params(I3z=0.0, lc3=0.0)
    assert session.state == before


def test_a_stiff_motion_from_the_gui_is_taken_over_by_an_implicit_method(session):
    """The lessons' PD on a light link 3 (parameters the panel allows) is stiff: the status
    names the implicit solver that took over, and the frames keep real time."""
    from app.render_loop import SOLVER_BUDGET

    session.set_params(RPRParams(I3z=1e-6, lc3=0.0))
    session.set_state(q=(0.0, 0.2, 0.0))
    session.start_simulation({"source": "pd", "q_ref": [0.5, 0.3, -0.5], "Kp": [60, 60, 60],
                              "Kd": [15, 15, 15]})
    session.pause_simulation()
    session.wait_idle()
    got = [session.sim_control.advance(1 / 30, SOLVER_BUDGET * 50)  # busy machine
           for _ in range(3)]
    assert session.sim_control.info().solver == "LSODA"
    assert got[-1] == pytest.approx(1 / 30)
    assert session.errors == []


def test_speed_is_bounded_like_the_panels_slider(session):
    from rpr_core.torque_spec import LIMITS

    session.set_speed(LIMITS["speed"])
    session.set_speed(LIMITS["speed_min"])
    for bad in (LIMITS["speed"] * 1.01, 10.0, 0.0, float("nan"), True, "1"):
        with pytest.raises(ValueError, match="^speed must be within"):
            session.set_speed(bad)
    assert session.sim_control.speed == LIMITS["speed_min"]


def test_a_burst_of_step_clicks_costs_a_bounded_solve(session):
    from app.sim_control import STEP_BACKLOG

    session.start_simulation({"source": "free"})
    session.pause_simulation()
    session.wait_idle()
    with session.hold():  # the update thread waits: every click lands in the backlog
        for _ in range(1000):
            session.step_simulation()
        assert session.sim_control.step_request == STEP_BACKLOG
    snap = session.wait_idle()
    assert 0.0 < snap.sim.t <= STEP_BACKLOG / 30 + 1e-9  # (a busy machine may cut a frame)


def test_a_motion_beyond_the_states_range_stops_the_simulation_cleanly(session, monkeypatch):
    monkeypatch.setattr("rpr_core.lab_state.JOINT_LIMIT", 0.5)  # the fall's q̈ is larger at once
    session.set_state(q=(0.0, 0.1, 0.0))
    before = session.state
    session.start_simulation({"source": "free"})
    deadline = time.monotonic() + 20
    while session.simulating and time.monotonic() < deadline:
        time.sleep(0.02)
    snap = session.wait_idle()
    assert not snap.sim.running
    assert snap.sim.error is not None and "left the range the lab can show" in snap.sim.error
    assert snap.state == before  # the last state the lab could show is kept
    assert session.errors == []


# --- any arm ---------------------------------------------------------------------------------

def test_switching_arms_and_back(session):
    from rpr_core import Arm

    session.set_state(q=(0.3, 0.1, -0.2))
    for name in Arm.presets()[1:]:
        arm = Arm.preset(name)
        new = session.set_arm(arm)
        snap = session.wait_idle()
        assert snap.state is new and snap.state.arm == arm
        assert len(snap.state.q) == arm.n == snap.D.shape[0] == len(snap.tau)
        assert snap.state.qd == (0.0,) * arm.n  # another arm starts at rest at home
        pushed = set().union(*(p for _, p in session.seen[-3:]))
        assert {"arm", "q", "qd", "qdd", "params"} <= pushed
        q = [0.1 * (i + 1) if lim is None else lim[1] / 2 for i, lim in enumerate(arm.limits)]
        session.set_state(q=q)
        session.set_component("qd", arm.n - 1, 0.5)
        snap = session.wait_idle()
        assert snap.state.q == tuple(q) and snap.state.qd[-1] == 0.5
        with pytest.raises(ValueError, match="q"):
            session.set_state(q=[0.0] * (arm.n + 1))
        with pytest.raises(ValueError, match=r"no joint value q\[%d\]" % arm.n):
            session.set_component("q", arm.n, 0.0)
        with pytest.raises(ValueError, match="not the seed's RPR"):
            session.set_params(RPRParams(m1=3.0))
    session.set_arm(Arm.preset("rpr"))
    snap = session.wait_idle()
    assert snap.state == LabState()  # the seed's arm at rest, as a new tab
    session.update_params(m1=3.0)
    assert session.wait_idle().state.params.m1 == 3.0
    assert session.errors == []


def test_an_edit_of_the_same_arm_keeps_the_state_and_a_stroke_clamps_it(session):
    from rpr_core import Arm

    arm = Arm.preset("cylindrical-rpp")
    session.set_arm(arm)
    session.set_state(q=(0.4, 0.45, 0.3), qd=(0.1, 0.0, 0.2))
    narrower = arm.replace(limits=(None, (0.0, 0.3), (0.0, 0.4)))
    session.set_arm(narrower, keep_state=True)
    snap = session.wait_idle()
    assert snap.state.arm == narrower
    assert snap.state.q == (0.4, 0.3, 0.3) and snap.state.qd == (0.1, 0.0, 0.2)
    with pytest.raises(ValueError, match="Arm"):
        session.set_arm("scara")  # type: ignore[arg-type]
    assert session.state.arm == narrower


def test_another_arm_drops_the_simulation_and_simulates_with_n_joints(session):
    pytest.importorskip("rpr_core.simulation")
    from rpr_core import Arm

    session.start_simulation({"source": "free"})
    session.pause_simulation()
    arm = Arm.preset("planar-rr")
    session.set_arm(arm)
    snap = session.wait_idle()
    assert not snap.sim.active and len(session.history) == 0
    session.start_simulation({"source": "free"})
    deadline = time.monotonic() + 60
    while session.simulation_time < 0.1 and time.monotonic() < deadline:
        time.sleep(0.01)
    session.pause_simulation()
    snap = session.wait_idle()
    assert snap.sim.active and snap.sim.t > 0 and len(snap.state.q) == 2
    assert snap.state.q[0] < 0  # it fell under gravity (-y0) from the horizontal home pose
    assert snap.E - snap.sim.energy0 == pytest.approx(0.0, abs=1e-6)
    assert session.history.arrays()["q"].shape[1] == 2
    with pytest.raises(ValueError):
        session.start_simulation({"source": "constant", "tau": [0, 0, 0]})  # 3 for 2 joints
    start = session.state.q
    session.start_simulation({"source": "constant", "tau": [0.0, 0.0]})
    session.reset_simulation()
    assert session.wait_idle().state.q == start


def test_a_tab_opens_with_the_servers_arm_and_a_state_with_an_arm_opens_it():
    from rpr_core import Arm

    arm = Arm.preset("cartesian-ppp")
    s = Session(SimpleNamespace(config=ServerConfig(arm=arm), sessions=[]), _Client())  # type: ignore[arg-type]
    seen: list[Any] = []
    s.on_render(lambda snap, pushed: seen.append((snap, pushed)))
    s.start()
    try:
        snap = s.wait_idle()
        assert snap.state.arm == arm and snap.state.q == (0.0, 0.0, 0.0)
        other = Arm.preset("planar-rr").replace(name="link arm")
        s.apply(LabState.from_query(LabState(arm=other, q=(0.2, -0.1)).to_query()))
        snap = s.wait_idle()
        assert snap.state.arm == other and snap.state.q == (0.2, -0.1)
        assert "arm" in seen[-1][1]
        s.apply(LabState.from_json('{"q": [0.1, 0.2, 0.3]}'))  # an old file: the seed's RPR
        assert s.wait_idle().state == LabState(q=(0.1, 0.2, 0.3))
    finally:
        s.close()
