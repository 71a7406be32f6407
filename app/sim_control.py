"""One tab's live simulation: play, pause, step, reset, the solver's budget per frame, the end-stop
tally and the samples for the live plots.

Pure Python over ``rpr_core.simulation.LiveSimulator`` (no viser). It shares the tab's lock
(``app.tab_state.TabState``) and writes the simulated state into it; the solve itself runs
outside that lock, under the simulator's own (a change asked for meanwhile interrupts it after one
solver step). Toasts go through the ``notify`` callable it is given.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from app.sim_history import SimHistory
from app.snapshot import SimInfo
from app.tab_state import TabState
from rpr_core import RPRParams, end_effector_position
from rpr_core._excerpt import excerpt
from rpr_core.arm import Arm
from rpr_core.lab_state import LabState
from rpr_core.simulation import LiveSimulator, SimulationError
from rpr_core.torque_spec import LIMITS, torque_from_spec, validate_spec

__all__ = ["FRAME_DT", "RATE_HOLD", "STEP_BACKLOG", "SimControl"]

FRAME_DT = 1.0 / 30.0  # display period while a simulation plays [s]
STEP_BACKLOG = 10  # Step requests that may wait; each frame's solve is within its budget
RATE_HOLD = 15  # frames the "running at ...× real time" note stays after the solver caught up

Notify = Callable[..., None]  # notify(title, body, *, color=..., auto_close_seconds=...)


class SimControl:
    """The simulation of one tab (module docstring). Fields are guarded by ``tab.lock``."""

    def __init__(self, tab: TabState, notify: Notify) -> None:
        self.tab = tab
        self._notify = notify
        self.simulator: LiveSimulator | None = None
        self.running = False
        self.spec: dict[str, Any] = {"source": "free"}
        self.start_state: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self.stale = False  # the state was edited while paused: restart from it on resume
        self.speed = 1.0
        self.step_request = 0
        self.energy0 = 0.0
        self.energy_lost = 0.0
        self.events = 0
        self.error: str | None = None
        self.rate: float | None = None  # simulated s per wall-clock s, smoothed
        self.behind = 0  # frames left to show "running at ...× real time"
        self.history = SimHistory()

    # --- the state changed under the simulation -----------------------------------------
    def take_over(self, *, tell: bool = False) -> None:
        """The student set the state: pause, and restart from their state on resume. The
        Simulation panel is told when it was playing (always with ``tell``)."""
        with self.tab.lock:
            if self.simulator is None:
                return
            if self.running or tell:
                self.tab.note("sim")
            self.running = False
            self.stale = True

    def drop(self) -> None:
        """Forget the simulation (another arm is shown): stopped, no history, no start state.
        The caller holds the lock or needs none."""
        with self.tab.lock:
            if self.simulator is None and not self.history:
                return
            self.simulator = None
            self.running = self.stale = False
            self.start_state = None
            self.error = None
            self.step_request = 0
            self.energy_lost = 0.0
            self.events = 0
            self.history.clear()
            self.tab.note("sim")

    def retune(self, params: RPRParams | Arm, moved: bool) -> list[Any]:
        """New parameters, or an edited arm of as many joints, for the simulator (``moved``: a
        joint was clamped into its new stroke);
        the end-stop events they cause. ``ValueError`` (nothing changed) when the simulator
        refuses them. The caller holds the lock and announces the events after it."""
        with self.tab.lock:
            sim = self.simulator
            if sim is None:
                return []
            # Its lock is free within one solver step (a change interrupts a solve).
            try:
                events = sim.set_params(params)
            except SimulationError as e:
                raise ValueError(f"the simulation cannot go on with these parameters: "
                                 f"{e}") from None
            self._count(events)
            if moved:
                self.take_over(tell=True)
            return list(events)

    # --- the controls -------------------------------------------------------------------
    def start(self, spec: dict[str, Any] | None = None) -> None:
        """Start from the tab's state with the torque source ``spec`` (``ValueError`` for a
        malformed one, rpr_core.torque_spec)."""
        state = self.tab.state
        spec = validate_spec(spec if spec is not None else {"source": "free"},
                             arm=_plant_of(state))
        sim = _new_simulator(spec, state)
        with self.tab.lock:
            self.simulator = sim
            self.spec = spec
            self.start_state = (state.q, state.qd)
            self.stale = False
            self.running = True
            self.rate = None
            self.behind = 0
            self.energy0 = float(sim.kinetic + sim.potential)
            self.energy_lost = 0.0
            self.events = 0
            self.error = None
            self.history.clear()
            self.tab.note("sim")
        self.tab.kick()

    def set_torque(self, spec: dict[str, Any]) -> None:
        """Change the torque source of the running (or paused) simulation."""
        with self.tab.lock:
            state = self.tab.state
            spec = validate_spec(spec, arm=_plant_of(state))
            if self.simulator is None:
                self.spec = spec
                return
            torque = torque_from_spec(spec, q_start=state.q, t_start=float(self.simulator.t),
                                      params=_plant_of(state))
            self.simulator.set_torque(torque)
            self.spec = spec
            self.tab.note("sim")
        self.tab.kick()

    def pause(self) -> None:
        with self.tab.lock:
            self.running = False
            self.tab.note("sim")
        self.tab.kick()

    def resume(self) -> None:
        """Play again; if the state was edited meanwhile, continue from the edited state."""
        with self.tab.lock:
            restart = self.simulator is None or self.stale
            spec, start = self.spec, self.start_state
            if not restart:
                self.running = True
                self.error = None
                self.tab.note("sim")
        if restart:
            self.start(spec)
            if start is not None:
                with self.tab.lock:
                    self.start_state = start  # reset still goes back to the first start
        self.tab.kick()

    def step(self, frames: int = 1) -> None:
        """Advance a paused simulation by ``frames`` display frames (at most ``STEP_BACKLOG``
        frames wait at a time: a burst of Step clicks costs a bounded solve)."""
        with self.tab.lock:
            need_start = self.simulator is None or self.stale
        if need_start:
            self.start(self.spec)
            self.pause()
        with self.tab.lock:
            self.step_request = min(self.step_request + int(frames), STEP_BACKLOG)
        self.tab.kick()

    def reset(self) -> None:
        """Stop and put the arm back where the simulation started; clear plots and trace."""
        with self.tab.lock:
            start = self.start_state
            self.simulator = None
            self.running = False
            self.stale = False
            self.error = None
            self.step_request = 0
            self.energy_lost = 0.0
            self.events = 0
            self.history.clear()
            if start is not None:
                self.tab.replace({"q", "qd", "qdd"}, q=start[0], qd=start[1],
                                 qdd=(0.0,) * len(start[0]))
            self.tab.note("sim")
        self.tab.kick()

    def set_speed(self, speed: float) -> None:
        """Simulated seconds per wall-clock second, within the Simulation panel slider's range
        (``rpr_core.torque_spec.LIMITS``)."""
        lo, hi = LIMITS["speed_min"], LIMITS["speed"]
        if not (isinstance(speed, (int, float)) and not isinstance(speed, bool)
                and math.isfinite(speed) and lo <= speed <= hi):
            raise ValueError(f"speed must be within [{lo:g}, {hi:g}] (got {excerpt(speed)})")
        with self.tab.lock:
            self.speed = float(speed)

    # --- what the display shows ---------------------------------------------------------
    def info(self) -> SimInfo:
        with self.tab.lock:
            sim = self.simulator
            return SimInfo(
                running=self.running, active=sim is not None,
                t=float(sim.t) if sim is not None else 0.0,
                work=float(sim.work) if sim is not None else 0.0,
                energy0=self.energy0, energy_lost=self.energy_lost, events=self.events,
                error=self.error, source=str(self.spec.get("source", "free")),
                rate=self.rate if self.behind > 0 and self.running else None,
                solver=str(sim.method) if sim is not None else "",
            )

    def time(self) -> float:
        with self.tab.lock:
            return float(self.simulator.t) if self.simulator is not None else 0.0

    def take_frame(self) -> tuple[bool, int, float]:
        """(playing, Step frames asked for, speed) for one frame; the Step requests are taken."""
        with self.tab.lock:
            steps, self.step_request = self.step_request, 0
            return self.running, steps, self.speed

    def waiting(self) -> tuple[bool, bool]:
        """(playing, Step frames asked for): whether the update thread has work without a
        change."""
        with self.tab.lock:
            return self.running, self.step_request > 0

    # --- the update thread --------------------------------------------------------------
    def advance(self, dt: float, budget: float | None = None) -> float:
        """Advance by up to ``dt`` simulated seconds within ``budget`` seconds of wall-clock
        time (update thread only; module docstring); returns the simulated time covered [s].
        A motion the solver cannot integrate in time advances less."""
        with self.tab.lock:
            sim = self.simulator
        if sim is None:
            return 0.0
        error: str | None = None
        try:
            events = sim.advance(dt, budget=budget)
        except SimulationError as e:
            events, error = [], str(e)
        snap = sim.snapshot()
        with self.tab.lock:
            if self.simulator is not sim:  # reset or restarted during the solve: not ours
                return 0.0
            if error is not None:
                self._stop(error)
            self._count(events)
            if not self.stale:  # the student did not take the arm over meanwhile
                error = self._publish(snap) or error
        self.announce(events)
        if error is not None:
            self._notify("Simulation stopped", error, color="red", auto_close_seconds=None)
        return float(snap["advanced"])

    def _publish(self, snap: dict[str, Any]) -> str | None:
        """Put the simulator's state into the tab and the history (under the lock); the error
        when it is beyond what the lab can show (the simulation stops, the last is kept)."""
        arm = self.tab.state.arm
        lims = arm.limits or (None,) * arm.n
        q = tuple(float(v) if lim is None else min(max(float(v), lim[0]), lim[1])
                  for v, lim in zip(snap["q"], lims))  # round-off at a stop
        try:
            self.tab.replace({"q", "qd", "qdd"}, q=q, qd=tuple(map(float, snap["qd"])),
                             qdd=tuple(map(float, snap["qdd"])))
        except ValueError as e:  # beyond JOINT_LIMIT
            error = f"the motion left the range the lab can show: {e}"
            self._stop(error)
            return error
        self.tab.advanced()
        ee = (end_effector_position(np.array(snap["q"]), snap["params"]) if arm.rpr is not None
              else arm.joint_positions(np.array(snap["q"]))[-1])
        self.history.append(float(snap["t"]), q, float(snap["kinetic"]),
                            float(snap["potential"]), (float(ee[0]), float(ee[1]), float(ee[2])))
        return None

    def _stop(self, error: str) -> None:
        self.running = False
        self.error = error
        self.tab.note("sim")

    def track_rate(self, wanted: float, got: float, wall: float) -> None:
        """Note how far a playing frame got: the real-time factor, and whether the solver
        fell behind (shown for the next ``RATE_HOLD`` frames)."""
        with self.tab.lock:
            if wall > 0.0:
                r = got / wall
                self.rate = r if self.rate is None else self.rate + 0.3 * (r - self.rate)
            if got < 0.95 * wanted:
                if self.behind == 0:
                    self.tab.note("sim")
                self.behind = RATE_HOLD
            elif self.behind > 0:
                self.behind -= 1

    def _count(self, events: list[Any]) -> None:
        """Add end-stop impacts to the simulation's tally (under the lock)."""
        for ev in events:
            self.events += 1
            self.energy_lost += float(getattr(ev, "energy_lost", 0.0))

    def announce(self, events: list[Any]) -> None:
        """A toast per end-stop impact (outside the lock)."""
        for ev in events:
            limit = str(getattr(ev, "limit", "?"))
            where = "inner" if limit.endswith("_min") else "outer"
            self._notify("End stop",
                         f"{limit.partition('_')[0]} hit its {where} stop ({limit}) at "
                         f"t = {ev.t:.3f} s; "
                         f"{ev.energy_lost:.3g} J of kinetic energy lost in the impact.",
                         color="orange")


def _plant_of(state: LabState) -> RPRParams | Arm:
    """What the simulator simulates: the seed's RPR as its RPRParams (its own path, unchanged),
    any other arm as the Arm."""
    return state.params if state.arm.rpr is not None else state.arm


def _new_simulator(spec: dict[str, Any], state: LabState) -> LiveSimulator:
    plant = _plant_of(state)
    torque = torque_from_spec(spec, q_start=state.q, params=plant)
    return LiveSimulator(np.array(state.q), np.array(state.qd), plant, torque=torque)
