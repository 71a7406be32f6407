"""One ``Session`` per browser tab: the single owner of that tab's state, scene and panels.

viser runs GUI callbacks concurrently in a thread pool. Callbacks therefore never draw: they
change the state under the session's lock and wake the session's one update thread, which takes
the latest state, computes a ``Snapshot`` and assigns handle properties. A burst of slider moves
thus always ends with the display showing the final state, and two callbacks can never
interleave their drawing. While a simulation plays, the same thread advances it frame by frame.

Each display update goes out as two message windows: the panels' numbers first, the 3D scene
``SCENE_LAG`` later. viser's client applies a window of GUI-only messages at once but holds a
window that touches the scene until its next WebGL frame; with software rendering (no GPU) that
frame takes tens of milliseconds, and the numbers would wait for it.

Public API (used by the lessons, exports and classroom code)::

    session.client, session.server, session.state
    session.set_state(q=..., qd=..., qdd=...)   session.set_params(params)
    session.set_view(**options)                 session.apply(lab_state)
    session.show_panels(names | None)
    session.start_simulation(spec)  .pause_simulation()  .resume_simulation()
    session.step_simulation()       .reset_simulation()  .simulating
    session.add_listener(callback)  session.notify(title, body, color=...)
    session.history, session.shown_history()
    session.close()

Invalid input raises ``ValueError`` (the caller shows it inline); the previous state is kept.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from app.scene import ArmScene
from app.snapshot import SimInfo, Snapshot, compute_snapshot
from rpr_core import RPRParams
from rpr_core._validate import vec3
from rpr_core.lab_state import VIEW_DEFAULTS, Camera, LabState

if TYPE_CHECKING:
    import viser

    from app.server import LabServer

__all__ = ["PANEL_NAMES", "Session", "SimHistory"]

PANEL_NAMES = ("state", "params", "euler_lagrange", "newton_euler", "properties", "simulation",
               "lessons", "export")

# Groups of state a display update may have to push into the input widgets (changes that did not
# come from those widgets): joint values, parameters, view options, simulation status.
PUSH_ALL = frozenset({"q", "qd", "qdd", "params", "view", "sim", "camera"})

FRAME_DT = 1.0 / 30.0  # display period while a simulation plays [s]
MAX_FRAME_ADVANCE = 0.1  # never advance more than this per frame (slow machine) [s]
# Share of one core that the displays of all playing simulations may use together: with many tabs
# simulating at once each display slows down instead of the whole server.
FRAME_BUDGET = 0.3
# Wall-clock time the solver may take in one display frame [s]: one frame's share of
# FRAME_BUDGET. A motion it cannot integrate in time advances less, and the simulation runs
# slower than real time (the Simulation panel says by how much) instead of freezing the tab.
SOLVER_BUDGET = FRAME_BUDGET * FRAME_DT
HISTORY_LEN = 1800  # samples kept for the live plots
# Delay between the panels' window and the scene's window of one display update [s]: long enough
# for the browser to take the numbers' window on its own before a scene window makes it wait for
# a WebGL frame, short enough that the arm follows within a frame. Measured in headless Chromium
# (bench/bench_latency.py): 5, 10, 15 and 20 ms all keep the numbers first, no delay does not.
SCENE_LAG = 0.01
STEP_BACKLOG = 10  # Step requests that may wait; each frame's solve is within SOLVER_BUDGET
RATE_HOLD = 15  # frames the "running at ...× real time" note stays after the solver caught up


@dataclass
class SimHistory:
    """Samples of the running simulation for the live plots (one row per display frame).

    Written by its session's update thread; read by it and, for students who follow a
    lecturer's simulation, by theirs: each method takes the lock.
    """

    t: list[float] = field(default_factory=list)
    q: list[tuple[float, float, float]] = field(default_factory=list)
    T: list[float] = field(default_factory=list)
    V: list[float] = field(default_factory=list)
    ee: list[tuple[float, float, float]] = field(default_factory=list)
    appended: int = 0  # samples ever appended: changes even when the lists are full
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.t)

    def clear(self) -> None:
        with self._lock:
            for lst in (self.t, self.q, self.T, self.V, self.ee):
                lst.clear()

    def append(self, t: float, q: tuple[float, float, float], T: float, V: float,
               ee: tuple[float, float, float]) -> None:
        with self._lock:
            self.appended += 1
            self.t.append(t)
            self.q.append(q)
            self.T.append(T)
            self.V.append(V)
            self.ee.append(ee)
            if len(self.t) > HISTORY_LEN:
                for lst in (self.t, self.q, self.T, self.V, self.ee):
                    del lst[: len(lst) - HISTORY_LEN]

    def end_effector(self, last: int) -> np.ndarray:
        """The last ``last`` end-effector positions, shape (n, 3) [m]."""
        with self._lock:
            return np.array(self.ee[-last:], dtype=np.float32).reshape(-1, 3)

    def arrays(self) -> dict[str, np.ndarray]:
        with self._lock:
            return {"t": np.array(self.t), "q": np.array(self.q).reshape(-1, 3),
                    "T": np.array(self.T), "V": np.array(self.V),
                    "ee": np.array(self.ee).reshape(-1, 3)}


Renderer = Callable[[Snapshot, frozenset[str]], None]


class Session:
    """The lab as one browser tab sees it (module docstring)."""

    def __init__(self, server: LabServer, client: viser.ClientHandle,
                 initial: LabState | None = None) -> None:
        self.server = server
        self.client = client
        cfg = server.config
        if initial is None:
            view = dict(VIEW_DEFAULTS, presentation=cfg.presentation, theme=cfg.theme)
            initial = LabState(view=view)
        self._lock = threading.RLock()
        self._state = initial
        self._push: set[str] = set(PUSH_ALL)
        self._wake = threading.Event()
        self._gen = 0  # bumped by every change; the display has caught up when rendered == gen
        self._rendered_gen = -1
        self._closed = False
        self._ready = False
        self._thread: threading.Thread | None = None
        self._renderers: list[Renderer] = []  # the panels
        self._scene_renderers: list[Renderer] = []  # the 3D view
        self._listeners: list[Callable[[Session], None]] = []
        self.panels: dict[str, Any] = {}  # name -> viser folder handle
        self.scene: ArmScene | None = None
        self.last_snapshot: Snapshot | None = None
        self.render_count = 0  # display updates done (tests wait on it)
        self.errors: list[str] = []  # exceptions caught in the update thread
        # Simulation.
        self._sim: Any = None
        self._sim_running = False
        self._frame_cost = 0.0  # [s] CPU per playing frame, see _frame_period
        self._sim_spec: dict[str, Any] = {"source": "free"}
        self._sim_start: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._sim_stale = False  # the state was edited while paused: restart from it on resume
        self._sim_speed = 1.0
        self._sim_energy0 = 0.0
        self._sim_lost = 0.0
        self._sim_events = 0
        self._sim_error: str | None = None
        self._sim_step_request = 0
        self._sim_rate: float | None = None  # simulated s per wall-clock s, smoothed
        self._sim_behind = 0  # frames left to show "running at ...× real time"
        self.history = SimHistory()
        # Set by the classroom hub: the history to show instead of ours (a followed lecturer's
        # simulation), or None.
        self.history_provider: Callable[[], SimHistory | None] | None = None

    # --- construction -------------------------------------------------------------------
    def build(self) -> None:
        """Theme, camera, 3D scene and the panels, in the order the problem is solved."""
        from app import describe, panels, theme

        theme.apply(self, self._state.view)
        self.scene = ArmScene(
            self.client, state=lambda: self.state, refresh=self.refresh,
            shown_history=self.shown_history, own_history=lambda: self.history,
            initial_camera=getattr(getattr(self.server, "viser", None), "initial_camera", None))
        self.on_render(self.scene.update, scene=True)
        if self._state.camera is not None:
            self.scene.set_camera(self._state.camera)
        describe.build(self)  # the 3D view in words, for screen readers
        panels.build_all(self)
        self._ready = True

    def start(self) -> None:
        """Start the update thread (draws the first frame at once)."""
        if self._thread is None and not self._closed:
            self._thread = threading.Thread(target=self._loop, name=f"session-{self.client_id}",
                                            daemon=True)
            self._thread.start()
            self._kick()

    def close(self) -> None:
        """Stop the update thread; the tab is gone."""
        self._closed = True
        self._wake.set()  # close
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout=2.0)

    @property
    def ready(self) -> bool:
        return self._ready

    @property
    def client_id(self) -> int:
        return int(self.client.client_id)

    # --- registration (panels, scene, lessons) ------------------------------------------
    def on_render(self, renderer: Renderer, *, scene: bool = False) -> None:
        """Register ``renderer(snapshot, pushed)``, called on every display update.

        ``pushed`` names the groups ("q", "qd", "qdd", "params", "view", "sim", "camera") changed
        by something other than their own input widgets since the last update: widgets of those
        groups must be set from the snapshot. ``scene=True`` for renderers of the 3D view: they
        run after the panels' messages have been sent (module docstring).
        """
        (self._scene_renderers if scene else self._renderers).append(renderer)

    def register_panel(self, name: str, folder: Any) -> None:
        self.panels[name] = folder

    def add_listener(self, callback: Callable[[Session], None]) -> Callable[[], None]:
        """Call ``callback(session)`` after every state or display update; returns a remover."""
        self._listeners.append(callback)

        def remove() -> None:
            if callback in self._listeners:
                self._listeners.remove(callback)

        return remove

    # --- state --------------------------------------------------------------------------
    @property
    def state(self) -> LabState:
        """The current state (an immutable snapshot)."""
        with self._lock:
            return self._state

    def set_state(self, *, q: Any = None, qd: Any = None, qdd: Any = None,
                  _from_widget: bool = False) -> LabState:
        """Set joint positions [rad, m, rad], velocities and accelerations (any subset).

        Raises ``ValueError`` (state unchanged) for non-finite values or q2 outside the stroke.
        While a simulation plays, it is paused first: the student takes over.
        """
        changes: dict[str, tuple[float, float, float]] = {}
        for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
            if value is not None:
                changes[name] = vec3(name, value)
        if not changes:
            return self.state
        with self._lock:
            new = self._state.replace(**changes)  # validates the stroke
            if self._sim is not None:
                if self._sim_running:
                    self._sim_running = False
                    self._push.add("sim")
                self._sim_stale = True
            self._state = new
            if not _from_widget:
                self._push.update(changes)
        self._kick()
        return new

    def set_component(self, name: str, index: int, value: float, *,
                      _from_widget: bool = False) -> LabState:
        """Set one joint value, e.g. ``set_component("q", 1, 0.2)`` for q2 (atomic)."""
        if name not in ("q", "qd", "qdd") or index not in (0, 1, 2):
            raise ValueError(f"no joint value {name}[{index}]")
        with self._lock:
            vec = list(getattr(self._state, name))
            vec[index] = value
            return self.set_state(_from_widget=_from_widget, **{name: vec})

    def set_params(self, params: RPRParams, *, _from_widget: bool = False) -> LabState:
        """Change the arm's parameters. q2 is clamped into a changed stroke."""
        if not isinstance(params, RPRParams):
            raise ValueError("params must be an RPRParams")
        from rpr_core.simulation import SimulationError

        with self._lock:
            q = list(self._state.q)
            clamped = min(max(q[1], params.q2_min), params.q2_max)
            push = {"params"} if not _from_widget else set()
            moved = clamped != q[1]
            if moved:
                q[1] = clamped
                push.add("q")
            new = self._state.replace(params=params, q=tuple(q))
            events = []
            if self._sim is not None:
                # All or nothing: the simulator first (it may refuse), then the panels' state.
                # Its lock is free within one solver step (a change interrupts a solve).
                try:
                    events = self._sim.set_params(params)
                except SimulationError as e:
                    raise ValueError(f"the simulation cannot go on with these parameters: "
                                     f"{e}") from None
            self._state = new
            if self._sim is not None:
                self._count_events(events)
                if moved:
                    self._sim_stale = True
                    self._sim_running = False
                    push.add("sim")
            self._push.update(push)
        self._notify_events(events)
        self._kick()
        return new

    @contextlib.contextmanager
    def hold(self, *, wait: bool = True) -> Iterator[bool]:
        """Hold this tab's state lock for a block: what the block reads and changes through the
        session's methods (re-entrant) is one atomic step with respect to every other change,
        e.g. a compare-and-set (the classroom hub's push). Yields True; with ``wait=False`` it
        yields False at once, holding nothing, while another thread holds the lock."""
        got = self._lock.acquire(blocking=wait)
        try:
            yield got
        finally:
            if got:
                self._lock.release()

    def update_params(self, *, _from_widget: bool = False, **changes: Any) -> LabState:
        """Change some parameters, e.g. ``update_params(m1=2.0)``, atomically.

        The current parameters are read, changed and set under the session's lock: two fields
        edited at once (viser runs their callbacks concurrently) both keep their change. Raises
        ``ValueError`` (state unchanged) for an unknown field or an invalid value.
        """
        with self._lock:  # re-entrant: set_params takes it again
            return self.set_params(self._state.params.replace(**changes),
                                   _from_widget=_from_widget)

    def set_view(self, _from_widget: bool = False, **options: Any) -> LabState:
        """Change view options (keys of ``rpr_core.lab_state.VIEW_DEFAULTS``)."""
        with self._lock:
            view = dict(self._state.view)
            view.update(options)
            new = self._state.replace(view=view)  # validates keys and types
            theme_changed = (new.view["theme"] != self._state.view["theme"]
                             or new.view["presentation"] != self._state.view["presentation"])
            self._state = new
            if not _from_widget:
                self._push.add("view")
        if theme_changed and self._ready:
            from app import theme

            theme.apply(self, new.view)
        self._kick()
        return new

    def apply(self, lab_state: LabState) -> None:
        """Put everything (joints, parameters, view, camera) as in ``lab_state``."""
        if not isinstance(lab_state, LabState):
            raise ValueError("apply() needs a LabState")
        old_view = self.state.view
        with self._lock:
            if self._sim is not None:
                self._sim_running = False
                self._sim_stale = True
                self._push.add("sim")
            self._state = lab_state
            self._push.update({"q", "qd", "qdd", "params", "view"})
        if self._ready and (old_view["theme"] != lab_state.view["theme"]
                            or old_view["presentation"] != lab_state.view["presentation"]):
            from app import theme

            theme.apply(self, lab_state.view)
        if lab_state.camera is not None and self.scene is not None:
            self.scene.set_camera(lab_state.camera)
        self._kick()

    def camera(self) -> Camera | None:
        """The tab's current camera pose, if the browser has reported one."""
        try:
            cam = self.client.camera
            return Camera(position=vec3("camera.position", cam.position),
                          look_at=vec3("camera.look_at", cam.look_at),
                          up=vec3("camera.up", cam.up_direction))
        except Exception:
            return None

    def show_panels(self, names: Iterable[str] | None) -> None:
        """Show only the panels named (all of them for ``None``)."""
        wanted = set(PANEL_NAMES if names is None else names)
        unknown = wanted - set(PANEL_NAMES)
        if unknown:
            raise ValueError(f"unknown panel(s) {', '.join(sorted(unknown))}; "
                             f"known: {', '.join(PANEL_NAMES)}")
        for name, folder in self.panels.items():
            folder.visible = name in wanted

    def notify(self, title: str, body: str, *, color: Any = None,
               auto_close_seconds: float | None = 6.0) -> None:
        """A toast in this tab."""
        try:
            self.client.add_notification(title, body, color=color,
                                         auto_close_seconds=auto_close_seconds)
        except Exception as e:  # a closed tab
            print(f"[rpr-lab] notification failed: {e!r}", file=sys.stderr)

    def _kick(self) -> None:
        """Note a change and wake the update thread."""
        with self._lock:
            self._gen += 1
        self._wake.set()

    def refresh(self) -> None:
        """Ask for a display update (e.g. after a panel changed what it shows)."""
        self._kick()

    # --- simulation ---------------------------------------------------------------------
    @property
    def simulating(self) -> bool:
        """True while a simulation plays."""
        with self._lock:
            return self._sim_running

    @property
    def simulation_spec(self) -> dict[str, Any]:
        with self._lock:
            return dict(self._sim_spec)

    @property
    def simulation_time(self) -> float:
        with self._lock:
            return float(self._sim.t) if self._sim is not None else 0.0

    def _new_simulator(self, spec: dict[str, Any], state: LabState) -> Any:
        from rpr_core.simulation import LiveSimulator
        from rpr_core.torque_spec import torque_from_spec

        torque = torque_from_spec(spec, q_start=state.q, params=state.params)
        return LiveSimulator(np.array(state.q), np.array(state.qd), state.params, torque=torque)

    def start_simulation(self, spec: dict[str, Any] | None = None) -> None:
        """Start a simulation from the current state with the torque source ``spec``.

        Raises ``ValueError`` for a malformed spec (rpr_core.torque_spec).
        """
        from rpr_core.torque_spec import validate_spec

        spec = validate_spec(spec if spec is not None else {"source": "free"})
        state = self.state
        sim = self._new_simulator(spec, state)
        with self._lock:
            self._sim = sim
            self._sim_spec = spec
            self._sim_start = (state.q, state.qd)
            self._sim_stale = False
            self._sim_running = True
            self._sim_rate = None
            self._sim_behind = 0
            self._sim_energy0 = float(sim.kinetic + sim.potential)
            self._sim_lost = 0.0
            self._sim_events = 0
            self._sim_error = None
            self.history.clear()
            self._push.add("sim")
        self._kick()

    def set_torque(self, spec: dict[str, Any]) -> None:
        """Change the torque source of the running (or paused) simulation."""
        from rpr_core.torque_spec import torque_from_spec, validate_spec

        spec = validate_spec(spec)
        with self._lock:
            if self._sim is None:
                self._sim_spec = spec
                return
            torque = torque_from_spec(spec, q_start=self._state.q, t_start=float(self._sim.t),
                                      params=self._state.params)
            self._sim.set_torque(torque)
            self._sim_spec = spec
            self._push.add("sim")
        self._kick()

    def pause_simulation(self) -> None:
        with self._lock:
            self._sim_running = False
            self._push.add("sim")
        self._kick()

    def resume_simulation(self) -> None:
        """Play again; if the state was edited meanwhile, continue from the edited state."""
        with self._lock:
            if self._sim is None or self._sim_stale:
                spec = self._sim_spec
                start = self._sim_start
                restart = True
            else:
                restart = False
        if restart:
            self.start_simulation(spec)
            if start is not None:
                with self._lock:
                    self._sim_start = start  # reset still goes back to the first start
            return
        with self._lock:
            self._sim_running = True
            self._sim_error = None
            self._push.add("sim")
        self._kick()

    def step_simulation(self, frames: int = 1) -> None:
        """Advance a paused simulation by ``frames`` display frames (at most ``STEP_BACKLOG``
        frames wait at a time: a burst of Step clicks costs a bounded solve)."""
        with self._lock:
            if self._sim is None or self._sim_stale:
                need_start = True
            else:
                need_start = False
        if need_start:
            self.start_simulation(self._sim_spec)
            self.pause_simulation()
        with self._lock:
            self._sim_step_request = min(self._sim_step_request + int(frames), STEP_BACKLOG)
        self._kick()

    def reset_simulation(self) -> None:
        """Stop and put the arm back where the simulation started; clear plots and trace."""
        with self._lock:
            start = self._sim_start
            self._sim = None
            self._sim_running = False
            self._sim_stale = False
            self._sim_error = None
            self._sim_step_request = 0
            self._sim_lost = 0.0
            self._sim_events = 0
            self.history.clear()
            if start is not None:
                self._state = self._state.replace(q=start[0], qd=start[1], qdd=(0.0, 0.0, 0.0))
                self._push.update({"q", "qd", "qdd"})
            self._push.add("sim")
        self._kick()

    def set_speed(self, speed: float) -> None:
        """Simulated seconds per wall-clock second, within the Simulation panel slider's range
        (``rpr_core.torque_spec.LIMITS``)."""
        from rpr_core._excerpt import excerpt
        from rpr_core.torque_spec import LIMITS

        lo, hi = LIMITS["speed_min"], LIMITS["speed"]
        if not (isinstance(speed, (int, float)) and not isinstance(speed, bool)
                and math.isfinite(speed) and lo <= speed <= hi):
            raise ValueError(f"speed must be within [{lo:g}, {hi:g}] (got {excerpt(speed)})")
        with self._lock:
            self._sim_speed = float(speed)

    def shown_history(self) -> SimHistory:
        """What the live plots and the trace show: this tab's simulation or, while it follows a
        lecturer's simulation, the lecturer's."""
        provider = self.history_provider
        other = provider() if provider is not None else None
        return other if other is not None else self.history

    # --- the update thread --------------------------------------------------------------
    def _sim_info(self) -> SimInfo:
        sim = self._sim
        return SimInfo(
            running=self._sim_running, active=sim is not None,
            t=float(sim.t) if sim is not None else 0.0,
            work=float(sim.work) if sim is not None else 0.0,
            energy0=self._sim_energy0, energy_lost=self._sim_lost, events=self._sim_events,
            error=self._sim_error, source=str(self._sim_spec.get("source", "free")),
            rate=self._sim_rate if self._sim_behind > 0 and self._sim_running else None,
            solver=str(sim.method) if sim is not None else "",
        )

    def _advance(self, dt: float, budget: float | None = None) -> float:
        """Advance the simulation by up to ``dt`` simulated seconds (update thread only).

        The solve runs outside the session's lock, under the simulator's own (a change asked
        for meanwhile interrupts it after one solver step), and stops after ``budget`` seconds
        of wall-clock time: a motion the solver cannot integrate in time advances less. The
        session's lock is taken only to read the simulator and to publish the result. Returns
        the simulated time covered [s].
        """
        from rpr_core import end_effector_position
        from rpr_core.simulation import SimulationError

        with self._lock:
            sim = self._sim
        if sim is None:
            return 0.0
        error: str | None = None
        try:
            events = sim.advance(dt, budget=budget)
        except SimulationError as e:
            events, error = [], str(e)
        snap = sim.snapshot()
        q1, q2, q3 = snap["q"]
        ee = end_effector_position(np.array(snap["q"]), snap["params"])
        with self._lock:
            if self._sim is not sim:  # reset or restarted during the solve: not ours to show
                return 0.0
            if error is not None:
                self._sim_running = False
                self._sim_error = error
                self._push.add("sim")
            self._count_events(events)
            if not self._sim_stale:  # the student did not take the arm over meanwhile
                params = self._state.params
                q = (q1, min(max(q2, params.q2_min), params.q2_max), q3)  # round-off at a stop
                qd1, qd2, qd3 = snap["qd"]
                a1, a2, a3 = snap["qdd"]
                try:
                    new = self._state.replace(q=q, qd=(qd1, qd2, qd3), qdd=(a1, a2, a3))
                except ValueError as e:  # beyond JOINT_LIMIT: stop, keep the last
                    error = f"the motion left the range the lab can show: {e}"
                    self._sim_running = False
                    self._sim_error = error
                    self._push.add("sim")
                else:
                    self._state = new
                    self._push.update({"q", "qd", "qdd"})
                    self._gen += 1
                    self.history.append(float(snap["t"]), q, float(snap["kinetic"]),
                                        float(snap["potential"]),
                                        (float(ee[0]), float(ee[1]), float(ee[2])))
        self._notify_events(events)
        if error is not None:
            self.notify("Simulation stopped", error, color="red", auto_close_seconds=None)
        return float(snap["advanced"])

    def _track_rate(self, wanted: float, got: float, wall: float) -> None:
        """Note how far a playing frame got: the real-time factor, and whether the solver
        fell behind (shown for the next ``RATE_HOLD`` frames)."""
        with self._lock:
            if wall > 0.0:
                r = got / wall
                self._sim_rate = r if self._sim_rate is None else \
                    self._sim_rate + 0.3 * (r - self._sim_rate)
            if got < 0.95 * wanted:
                if self._sim_behind == 0:
                    self._push.add("sim")
                self._sim_behind = RATE_HOLD
            elif self._sim_behind > 0:
                self._sim_behind -= 1

    def _count_events(self, events: list[Any]) -> None:
        """Add end-stop impacts to the simulation's tally (under the lock)."""
        for ev in events:
            self._sim_events += 1
            self._sim_lost += float(getattr(ev, "energy_lost", 0.0))

    def _notify_events(self, events: list[Any]) -> None:
        for ev in events:
            limit = getattr(ev, "limit", "?")
            where = "inner" if limit == "q2_min" else "outer"
            self.notify("End stop",
                        f"q2 hit its {where} stop ({limit}) at t = {ev.t:.3f} s; "
                        f"{ev.energy_lost:.3g} J of kinetic energy lost in the impact.",
                        color="orange")

    def _frame_period(self) -> float:
        """Display period while playing: ``FRAME_DT``, stretched when many tabs play at once so
        that their frames together use at most ``FRAME_BUDGET`` of one core."""
        playing = sum(1 for s in self.server.sessions if s._sim_running)
        return max(FRAME_DT, playing * self._frame_cost / FRAME_BUDGET)

    def _loop(self) -> None:
        last = time.perf_counter()
        period = FRAME_DT
        while not self._closed:
            with self._lock:
                running = self._sim_running
                stepping = self._sim_step_request > 0
            if running:
                period = self._frame_period()
                self._wake.wait(timeout=max(0.0, period - (time.perf_counter() - last)))
            elif not stepping:
                self._wake.wait()
            if self._closed:
                break
            self._wake.clear()
            now = time.perf_counter()
            try:
                with self._lock:
                    running = self._sim_running
                    steps = self._sim_step_request
                    self._sim_step_request = 0
                    speed = self._sim_speed
                cpu = time.thread_time()
                if running:
                    wanted = min(now - last, max(MAX_FRAME_ADVANCE, 1.5 * period)) * speed
                    got = self._advance(wanted, SOLVER_BUDGET)
                    self._track_rate(wanted, got, now - last)
                elif steps:
                    for _ in range(steps):
                        self._advance(FRAME_DT * speed, SOLVER_BUDGET)
                last = now
                self._render_once()
                if running:  # CPU cost of a playing frame, smoothed
                    self._frame_cost += 0.2 * (time.thread_time() - cpu - self._frame_cost)
            except Exception as e:  # never let one bad update kill the tab's thread
                self.errors.append(f"{e!r}")
                print(f"[rpr-lab] session {self.client_id}: update failed: {e!r}",
                      file=sys.stderr)
                traceback.print_exc()
                time.sleep(0.05)

    def _render_once(self) -> None:
        with self._lock:
            state = self._state
            pushed = frozenset(self._push)
            self._push.clear()
            info = self._sim_info()
            gen = self._gen
        snap = compute_snapshot(state, info)
        self._send(self._renderers, snap, pushed)
        if self._scene_renderers:
            # The scene's atomic block must not start before viser's sender has taken the
            # numbers' window: it would hold that back too (a busy server is slow to take it).
            self._wait_taken()
            time.sleep(SCENE_LAG)
            self._send(self._scene_renderers, snap, pushed)
        self.last_snapshot = snap
        self._rendered_gen = gen
        self.render_count += 1
        for listener in list(self._listeners):
            try:
                listener(self)
            except Exception as e:
                self.errors.append(f"listener: {e!r}")
                print(f"[rpr-lab] listener failed: {e!r}", file=sys.stderr)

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

    def _wait_taken(self, timeout: float = 0.1) -> None:
        """Wait until viser's sender has taken every message queued so far for this tab.

        Reads the message buffer's per-connection cursor (viser 1.x internals); without it,
        or once the tab is gone, returns at once."""
        try:
            buffer = self.client._websock_connection.get_message_buffer()
            last = buffer.message_counter - 1
            cursors = buffer.generator_cursors
            client_id = self.client.client_id
        except AttributeError:
            return
        deadline = time.perf_counter() + timeout
        while cursors.get(client_id, last) < last and time.perf_counter() < deadline:
            time.sleep(0.001)

    def wait_idle(self, timeout: float = 10.0) -> Snapshot:
        """Block until the display shows every change made so far (tests)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                done = self._rendered_gen == self._gen and not self._push
                snap = self.last_snapshot
            if done and snap is not None:
                return snap
            time.sleep(0.01)
        raise TimeoutError("the session did not settle")
