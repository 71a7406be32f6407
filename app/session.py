"""One ``Session`` per browser tab: the single owner of that tab's state, scene and panels.

viser runs GUI callbacks concurrently in a thread pool. Callbacks therefore never draw: they
change the state under the session's lock and wake the session's one update thread, which takes
the latest state, computes a ``Snapshot`` and assigns handle properties. A burst of slider moves
thus always ends with the display showing the final state, and two callbacks can never
interleave their drawing. While a simulation plays, the same thread advances it frame by frame.

A session composes three parts that need no viser: ``app.tab_state.TabState`` (the state under
the tab's lock), ``app.sim_control.SimControl`` (the simulation, sharing that lock) and
``app.render_loop.RenderLoop`` (the update thread and its two message windows per update). The
panels, scene and classroom code see it through ``app.tab.Tab``.

Public API (used by the lessons, exports and classroom code)::

    session.client, session.server, session.state
    session.set_state(q=..., qd=..., qdd=...)   session.set_params(params)
    session.set_arm(arm, keep_state=False)      (any rpr_core.Arm of 1-4 joints)
    session.set_view(**options)                 session.apply(lab_state)
    session.show_panels(names | None)
    session.start_simulation(spec)  .pause_simulation()  .resume_simulation()
    session.step_simulation()       .reset_simulation()  .simulating
    session.add_listener(callback)  session.notify(title, body, color=...)
    session.history, session.shown_history()
    session.registry (the tab's panels, app.tab.PanelRegistry)
    session.close()

Invalid input raises ``ValueError`` (the caller shows it inline); the previous state is kept.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any

import viser

from app import describe, panels
from app.render_loop import RenderLoop
from app.scene import ArmScene
from app.sim_control import SimControl
from app.sim_history import SimHistory
from app.snapshot import Snapshot
from app.tab import LabHost, PanelRegistry, Renderer
from app.tab_state import TabState
from app.theme import TabTheme
from app.viser_compat import wait_taken
from rpr_core import RPRParams
from rpr_core._validate import as_vector, vec3
from rpr_core.arm import Arm
from rpr_core.lab_state import VIEW_DEFAULTS, Camera, LabState

__all__ = ["PANEL_NAMES", "Session"]

PANEL_NAMES = ("state", "params", "dh_table", "euler_lagrange", "newton_euler", "properties",
               "simulation", "lessons", "export")
JOINTS = ("q", "qd", "qdd")


def joint_vector(name: str, value: Any, n: int) -> tuple[float, ...]:
    """``value`` as the n finite floats of one joint vector (``vec3``'s checks and messages for
    three joints, the seed's arm's); ``ValueError`` naming ``name`` otherwise."""
    if n == 3:
        return vec3(name, value)
    a = as_vector(name, value, n)
    if a.ndim != 1:
        raise ValueError(f"{name} must have shape ({n},), got shape {a.shape}")
    return tuple(float(v) for v in a)


def _home_into(arm: Arm, q: tuple[float, ...]) -> tuple[float, ...]:
    """``q`` with each limited joint clamped into its stroke."""
    lims = arm.limits or (None,) * arm.n
    return tuple(v if lim is None else min(max(v, lim[0]), lim[1]) for v, lim in zip(q, lims))


def _look_changed(old: dict[str, Any], new: dict[str, Any]) -> bool:
    """True when the theme or the presentation size differs (the stylesheet changes)."""
    return old["theme"] != new["theme"] or old["presentation"] != new["presentation"]


class Session:
    """The lab as one browser tab sees it (module docstring)."""

    def __init__(self, server: LabHost, client: viser.ClientHandle,
                 initial: LabState | None = None) -> None:
        self.server = server
        self.client = client
        if initial is None:
            view = dict(VIEW_DEFAULTS, presentation=server.config.presentation,
                        theme=server.config.theme)
            arm: Any = getattr(server.config, "arm", None)  # None: the seed's RPR
            initial = LabState(view=view, arm=arm)
        self.tab_state = TabState(initial)
        self.sim_control = SimControl(self.tab_state, self.notify)
        self.render_loop = RenderLoop(
            self.tab_state, self.sim_control, client, name=f"session-{self.client_id}",
            wait_sent=lambda: wait_taken(client),
            playing=lambda: sum(1 for s in self.server.sessions if s.simulating),
            after_render=self._tell_listeners)
        self.registry = PanelRegistry()
        self.scene: ArmScene | None = None
        self.history_provider: Callable[[], SimHistory | None] | None = None  # the classroom
        # hub's: the history to show instead of ours (a followed lecturer's simulation), or None
        self._listeners: list[Callable[[Session], None]] = []
        self._theme: TabTheme | None = None  # made in build(): the GUI is needed
        self._ready = False
        self._closed = False

    # --- construction -------------------------------------------------------------------
    def build(self) -> None:
        """Theme, camera, 3D scene and the panels, in the order the problem is solved."""
        self._theme = TabTheme(self.client.gui)
        self._apply_theme(self.state.view)
        self.scene = ArmScene(
            self.client, state=lambda: self.state, refresh=self.refresh,
            shown_history=self.shown_history, own_history=lambda: self.history,
            initial_camera=getattr(getattr(self.server, "viser", None), "initial_camera", None))
        self.on_render(self.scene.update, scene=True)
        if self.state.camera is not None:
            self.scene.set_camera(self.state.camera)
        describe.build(self)  # the 3D view in words, for screen readers
        panels.build_all(self)
        self._ready = True

    def start(self) -> None:
        """Start the update thread (draws the first frame at once)."""
        if not self._closed:
            self.render_loop.start()

    def close(self) -> None:
        """Stop the update thread; the tab is gone."""
        self._closed = True
        self.render_loop.close()

    @property
    def ready(self) -> bool:
        return self._ready

    @property
    def client_id(self) -> int:
        return int(self.client.client_id)

    # --- what the update thread shows ---------------------------------------------------
    @property
    def last_snapshot(self) -> Snapshot | None:
        return self.render_loop.last_snapshot

    @property
    def render_count(self) -> int:
        """Display updates done (tests wait on it)."""
        return self.render_loop.render_count

    @property
    def errors(self) -> list[str]:
        """Exceptions caught in the update thread."""
        return self.render_loop.errors

    def on_render(self, renderer: Renderer, *, scene: bool = False) -> None:
        """Register ``renderer(snapshot, pushed)``, called on every display update.

        ``pushed`` names the groups ("arm", "q", "qd", "qdd", "params", "view", "sim", "camera")
        changed by something other than their own input widgets since the last update: widgets
        of those groups must be set from the snapshot. ``scene=True`` for renderers of the 3D
        view: they run after the panels' messages have been sent (app.render_loop).
        """
        loop = self.render_loop
        (loop.scene_renderers if scene else loop.renderers).append(renderer)

    def register_panel(self, name: str, folder: Any) -> None:
        self.registry.add_folder(name, folder)

    def add_listener(self, callback: Callable[[Session], None]) -> Callable[[], None]:
        """Call ``callback(session)`` after every state or display update; returns a remover."""
        self._listeners.append(callback)

        def remove() -> None:
            if callback in self._listeners:
                self._listeners.remove(callback)

        return remove

    def _tell_listeners(self) -> None:
        for listener in list(self._listeners):
            try:
                listener(self)
            except Exception as e:
                self.errors.append(f"listener: {e!r}")
                print(f"[rpr-lab] listener failed: {e!r}", file=sys.stderr)

    def refresh(self) -> None:
        """Ask for a display update (e.g. after a panel changed what it shows)."""
        self.tab_state.kick()

    def wait_idle(self, timeout: float = 10.0) -> Snapshot:
        """Block until the display shows every change made so far (tests)."""
        return self.render_loop.wait_idle(timeout)

    # --- state --------------------------------------------------------------------------
    @property
    def state(self) -> LabState:
        """The current state (an immutable snapshot)."""
        return self.tab_state.state

    @contextmanager
    def hold(self, *, wait: bool = True) -> Iterator[bool]:
        """Hold this tab's state lock for a block: what the block reads and changes through the
        session's methods (re-entrant) is one atomic step with respect to every other change,
        e.g. a compare-and-set (the classroom hub's push). Yields True; with ``wait=False`` it
        yields False at once, holding nothing, while another thread holds the lock."""
        with self.tab_state.hold(wait=wait) as got:
            yield got

    def set_state(self, *, q: Any = None, qd: Any = None, qdd: Any = None,
                  _from_widget: bool = False) -> LabState:
        """Set joint positions [rad, m, rad], velocities and accelerations (any subset).

        Raises ``ValueError`` (state unchanged) for non-finite values, a vector of another length
        than the arm's joints, or a prismatic joint outside its stroke. While a simulation
        plays, it is paused first: the student takes over.
        """
        if q is None and qd is None and qdd is None:
            return self.state
        with self.tab_state.lock:
            n = self.state.arm.n
            changes = {name: joint_vector(name, value, n)
                       for name, value in zip(JOINTS, (q, qd, qdd)) if value is not None}
            new = self.state.replace(**changes)  # validates the stroke
            self.sim_control.take_over()
            self.tab_state.set(new, () if _from_widget else changes)
        self.tab_state.kick()
        return new

    def set_component(self, name: str, index: int, value: float, *,
                      _from_widget: bool = False) -> LabState:
        """Set one joint value, e.g. ``set_component("q", 1, 0.2)`` for q2 (atomic)."""
        with self.tab_state.lock:
            if name not in JOINTS or not (isinstance(index, int)
                                          and 0 <= index < self.state.arm.n):
                raise ValueError(f"no joint value {name}[{index}]")
            vec = list(getattr(self.state, name))
            vec[index] = value
            return self.set_state(_from_widget=_from_widget, **{name: vec})

    def set_params(self, params: RPRParams, *, _from_widget: bool = False) -> LabState:
        """Change the arm's parameters. q2 is clamped into a changed stroke.

        All or nothing: the simulator first (it may refuse: ``ValueError``), then the state.
        ``ValueError`` while the arm is not the seed's RPR (``set_arm`` changes any arm).
        """
        if not isinstance(params, RPRParams):
            raise ValueError("params must be an RPRParams")
        with self.tab_state.lock:
            if self.state.arm.rpr is None:
                raise ValueError(f"the arm {self.state.arm.name!r} is not the seed's RPR: its "
                                 "parameters are its DH table (set_arm)")
            q = list(self.state.q)
            clamped = min(max(q[1], params.q2_min), params.q2_max)
            moved = clamped != q[1]
            q[1] = clamped
            new = self.state.replace(params=params, q=tuple(q))
            events = self.sim_control.retune(params, moved)
            push = set() if _from_widget else {"params"}
            self.tab_state.set(new, push | ({"q"} if moved else set()))
        self.sim_control.announce(events)
        self.tab_state.kick()
        return new

    def update_params(self, *, _from_widget: bool = False, **changes: Any) -> LabState:
        """Change some parameters, e.g. ``update_params(m1=2.0)``, atomically.

        The current parameters are read, changed and set under the session's lock: two fields
        edited at once (viser runs their callbacks concurrently) both keep their change. Raises
        ``ValueError`` (state unchanged) for an unknown field or an invalid value.
        """
        with self.tab_state.lock:  # re-entrant: set_params takes it again
            return self.set_params(self.state.params.replace(**changes),
                                   _from_widget=_from_widget)

    def set_arm(self, arm: Arm, *, keep_state: bool = False) -> LabState:
        """Show ``arm`` (any ``rpr_core.Arm``): every panel follows.

        Another arm starts at rest at its home pose, and a simulation of the previous arm is
        dropped. With ``keep_state`` (an edit of the same arm's masses, gravity or DH table),
        an arm of as many joints keeps q (clamped into its strokes), q̇ and q̈, and a simulation
        goes on with the new arm. ``ValueError`` (nothing changed) when ``arm`` is no Arm or
        the simulator refuses it.
        """
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be an rpr_core.Arm (got {type(arm).__name__})")
        with self.tab_state.lock:
            old = self.state
            keep = keep_state and arm.n == old.arm.n
            if keep:
                q = _home_into(arm, old.q)
                new = old.replace(arm=arm, q=q, qd=old.qd, qdd=old.qdd)
                plant = arm if arm.rpr is None else arm.rpr
                events = self.sim_control.retune(plant, q != old.q)
            else:
                new = old.replace(arm=arm, q=(), qd=(), qdd=())
                self.sim_control.drop()
                events = []
            self.tab_state.set(new, {"arm", "params", "q", "qd", "qdd", "sim"})
        self.sim_control.announce(events)
        self.tab_state.kick()
        return new

    def set_view(self, _from_widget: bool = False, **options: Any) -> LabState:
        """Change view options (keys of ``rpr_core.lab_state.VIEW_DEFAULTS``)."""
        with self.tab_state.lock:
            old = self.state.view
            new = self.tab_state.replace((), view=dict(old, **options))  # validates
            if not _from_widget:
                self.tab_state.note("view")
        if _look_changed(old, new.view) and self._ready:
            self._apply_theme(new.view)
        self.tab_state.kick()
        return new

    def apply(self, lab_state: LabState) -> None:
        """Put everything (joints, parameters, view, camera) as in ``lab_state``."""
        if not isinstance(lab_state, LabState):
            raise ValueError("apply() needs a LabState")
        old_view = self.state.view
        with self.tab_state.lock:
            if lab_state.arm != self.state.arm:
                self.sim_control.drop()  # a simulation of another arm cannot go on
            self.sim_control.take_over(tell=True)
            self.tab_state.set(lab_state, {"arm", "q", "qd", "qdd", "params", "view"})
        if self._ready and _look_changed(old_view, lab_state.view):
            self._apply_theme(lab_state.view)
        if lab_state.camera is not None and self.scene is not None:
            self.scene.set_camera(lab_state.camera)
        self.tab_state.kick()

    def _apply_theme(self, view: dict[str, Any]) -> None:
        if self._theme is not None:
            self._theme.apply(view)
        if self.scene is not None:
            self.scene.set_theme(view.get("theme", "light"), bool(view.get("presentation")))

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
        for name, folder in self.registry.folders.items():
            folder.visible = name in wanted

    def notify(self, title: str, body: str, *, color: Any = None,
               auto_close_seconds: float | None = 6.0) -> None:
        """A toast in this tab."""
        try:
            self.client.add_notification(title, body, color=color,
                                         auto_close_seconds=auto_close_seconds)
        except Exception as e:  # a closed tab
            print(f"[rpr-lab] notification failed: {e!r}", file=sys.stderr)

    # --- simulation (app.sim_control) ---------------------------------------------------
    @property
    def simulating(self) -> bool:
        """True while a simulation plays."""
        with self.tab_state.lock:
            return self.sim_control.running

    @property
    def simulation_spec(self) -> dict[str, Any]:
        with self.tab_state.lock:
            return dict(self.sim_control.spec)

    @property
    def simulation_time(self) -> float:
        return self.sim_control.time()

    @property
    def history(self) -> SimHistory:
        return self.sim_control.history

    def start_simulation(self, spec: dict[str, Any] | None = None) -> None:
        """Start a simulation from the current state with the torque source ``spec``.

        Raises ``ValueError`` for a malformed spec (rpr_core.torque_spec).
        """
        self.sim_control.start(spec)

    def set_torque(self, spec: dict[str, Any]) -> None:
        """Change the torque source of the running (or paused) simulation."""
        self.sim_control.set_torque(spec)

    def pause_simulation(self) -> None:
        self.sim_control.pause()

    def resume_simulation(self) -> None:
        """Play again; if the state was edited meanwhile, continue from the edited state."""
        self.sim_control.resume()

    def step_simulation(self, frames: int = 1) -> None:
        """Advance a paused simulation by ``frames`` display frames (bounded backlog)."""
        self.sim_control.step(frames)

    def reset_simulation(self) -> None:
        """Stop and put the arm back where the simulation started; clear plots and trace."""
        self.sim_control.reset()

    def set_speed(self, speed: float) -> None:
        """Simulated seconds per wall-clock second (``ValueError`` outside the slider's range)."""
        self.sim_control.set_speed(speed)

    def shown_history(self) -> SimHistory:
        """What the live plots and the trace show: this tab's simulation or, while it follows a
        lecturer's simulation, the lecturer's."""
        provider = self.history_provider
        other = provider() if provider is not None else None
        return other if other is not None else self.history
