"""Simulation panel: play / pause / step / reset, speed, the torque source and its gains, and
live uPlot plots of q(t) and of the energies. While a simulation plays, every slider and panel
follows the simulated state (the session's update thread drives them)."""

from __future__ import annotations

import html
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from app.panels._live import Live, num, wrap
from app.snapshot import Snapshot
from app.style import LINK_COLORS, hex_color
from rpr_core.torque_spec import LIMITS, validate_spec

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["SOURCE_LABELS", "build", "spec_from_inputs"]

SOURCE_LABELS = {
    "free": "free motion (τ = 0)",
    "constant": "constant τ",
    "gravity": "gravity compensation (τ = g(q))",
    "pd_plain": "PD (no gravity compensation)",
    "pd": "PD + gravity compensation",
    "computed_torque": "computed torque",
}
_LABEL_TO_SOURCE = {v: k for k, v in SOURCE_LABELS.items()}
PLOT_EVERY = 6  # frames between plot refreshes (30 fps → 5 Hz)
_EMPTY = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))  # a plot with no history yet


def spec_from_inputs(source: str, values: dict[str, Any]) -> dict[str, Any]:
    """The torque-source spec (rpr_core.torque_spec) from the panel's input values.

    >>> spec_from_inputs("pd", {"q_ref": (0, 0.1, 0), "Kp": (40, 40, 40), "Kd": (9, 9, 9)})
    {'source': 'pd', 'q_ref': [0.0, 0.1, 0.0], 'Kp': [40.0, 40.0, 40.0], 'Kd': [9.0, 9.0, 9.0]}
    >>> spec_from_inputs("pd", {"q_ref": (0, 0.1, 0), "Kp": (40, 40, 40), "Kd": (9, 9, 9),
    ...                         "model_m3": 0.9})["model"]
    {'m3': 0.9}
    """
    def v3(key: str) -> list[float]:
        return [float(x) for x in values[key]]

    # An exact model is no "model" key, so the spec equals a lesson's that names none.
    m3 = float(values.get("model_m3", 1.0))
    model: dict[str, Any] = {} if m3 == 1.0 else {"model": {"m3": m3}}
    if source == "constant":
        return {"source": "constant", "tau": v3("tau")}
    if source == "pd_plain":
        return {"source": "pd_plain", "q_ref": v3("q_ref"), "Kp": v3("Kp"), "Kd": v3("Kd")}
    if source == "pd":
        return {"source": "pd", "q_ref": v3("q_ref"), "Kp": v3("Kp"), "Kd": v3("Kd"), **model}
    if source == "computed_torque":
        if values.get("reference", "quintic") == "quintic":
            ref: dict[str, Any] = {"kind": "quintic", "q_goal": v3("q_goal"),
                                   "duration": float(values["duration"])}
        else:
            ref = {"kind": "sinusoid", "center": v3("center"), "amplitude": v3("amplitude"),
                   "frequency": float(values["frequency"])}
        return {"source": "computed_torque", "reference": ref, "Kp": v3("Kp"), "Kd": v3("Kd"),
                **model}
    return {"source": source}


def _bounds(key: str, *, signed: bool = True) -> dict[str, Any]:
    """``min``/``max``/``hint`` of a vector input: the server-side bound
    (rpr_core.torque_spec.LIMITS)."""
    m = LIMITS[key]
    lo = -m if signed else 0.0
    return {"min": (lo,) * 3, "max": (m,) * 3,
            "hint": f"each joint {'±' if signed else '0 … '}{m:g} at most"}


@dataclass(frozen=True)
class _TorqueInputs:
    """The torque-source dropdown and the inputs of every source (only the chosen one's show)."""

    source: Any
    tau: Any
    q_ref: Any
    reference: Any
    q_goal: Any
    duration: Any
    center: Any
    amplitude: Any
    frequency: Any
    kp: Any
    kd: Any
    model_m3: Any

    def handles(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in fields(self))

    def per_source(self) -> dict[str, tuple[Any, ...]]:
        return {
            "constant": (self.tau,),
            "pd_plain": (self.q_ref, self.kp, self.kd),
            "pd": (self.q_ref, self.kp, self.kd, self.model_m3),
            "computed_torque": (self.reference, self.q_goal, self.duration, self.center,
                                self.amplitude, self.frequency, self.kp, self.kd,
                                self.model_m3),
        }

    def current_source(self) -> str:
        return _LABEL_TO_SOURCE.get(str(self.source.value), "free")

    def spec(self) -> dict[str, Any]:
        return spec_from_inputs(self.current_source(), {
            "tau": self.tau.value, "q_ref": self.q_ref.value, "Kp": self.kp.value,
            "Kd": self.kd.value, "reference": self.reference.value,
            "q_goal": self.q_goal.value, "duration": self.duration.value,
            "center": self.center.value, "amplitude": self.amplitude.value,
            "frequency": self.frequency.value, "model_m3": self.model_m3.value})

    def show_current(self) -> None:
        """Show the inputs of the chosen source (and of its reference), hide the others."""
        src = self.current_source()
        per_source = self.per_source()
        # By identity: viser 1.1 handles are unhashable dataclasses whose == compares fields.
        wanted = [id(h) for h in per_source.get(src, ())]
        for handles in per_source.values():
            for h in handles:
                h.visible = id(h) in wanted
        if src == "computed_torque":
            quintic = self.reference.value == "quintic"
            self.q_goal.visible = self.duration.visible = quintic
            self.center.visible = self.amplitude.visible = self.frequency.visible = not quintic


def _add_run_controls(gui: Any) -> tuple[Any, Any]:
    """Play / Pause / Step / Reset and the speed slider."""
    controls: Any = gui.add_button_group("Run", ("Play", "Pause", "Step", "Reset"))
    speed: Any = gui.add_slider("Speed [× real time]", min=LIMITS["speed_min"],
                                max=LIMITS["speed"], step=0.05, initial_value=1.0)
    return controls, speed


def _add_reference_inputs(gui: Any) -> dict[str, Any]:
    """The computed-torque reference: a quintic to q_goal, or a sinusoid."""
    return {
        "reference": gui.add_dropdown("Reference", ("quintic", "sinusoid"),
                                      initial_value="quintic", visible=False),
        "q_goal": gui.add_vector3("q_goal [rad, m, rad]", (0.8, 0.3, -0.6), step=0.01,
                                  visible=False, **_bounds("reference")),
        "duration": gui.add_number(
            "Duration [s]", 2.0, min=LIMITS["duration_min"], max=LIMITS["duration"], step=0.1,
            visible=False, hint=f"{LIMITS['duration_min']:g} … {LIMITS['duration']:g} s"),
        "center": gui.add_vector3("Centre [rad, m, rad]", (0.3, 0.2, 0.0), step=0.01,
                                  visible=False, **_bounds("reference")),
        "amplitude": gui.add_vector3("Amplitude [rad, m, rad]", (0.4, 0.1, 0.6), step=0.01,
                                     visible=False, **_bounds("reference")),
        "frequency": gui.add_number("Frequency [Hz]", 0.5, min=0.01, max=LIMITS["frequency"],
                                    step=0.05, visible=False,
                                    hint=f"at most {LIMITS['frequency']:g} Hz"),
    }


def _add_torque_inputs(gui: Any) -> _TorqueInputs:
    """The torque source, then its inputs: τ, q_ref, the reference, the gains, the model error."""
    source = gui.add_dropdown("Torque source", tuple(SOURCE_LABELS.values()),
                              initial_value=SOURCE_LABELS["free"])
    tau = gui.add_vector3("τ constant [N·m, N, N·m]", (0.0, 0.0, 0.0), step=0.1,
                          visible=False, **_bounds("tau"))
    q_ref = gui.add_vector3("q_ref [rad, m, rad]", (0.5, 0.2, -0.5), step=0.01,
                            visible=False, **_bounds("reference"))
    reference = _add_reference_inputs(gui)
    kp = gui.add_vector3("Kp [1/s²]", (60.0, 60.0, 60.0), step=1.0, visible=False,
                         **_bounds("Kp", signed=False))
    kd = gui.add_vector3("Kd [1/s]", (15.0, 15.0, 15.0), step=0.5, visible=False,
                         **_bounds("Kd", signed=False))
    model_m3 = gui.add_number(
        "Model error: m₃ ×", 1.0, min=LIMITS["model_min"], max=LIMITS["model"], step=0.05,
        visible=False,
        hint=f"the controller's m₃ is this times the arm's ({LIMITS['model_min']:g} … "
             f"{LIMITS['model']:g}; 1 = exact model)")
    return _TorqueInputs(source=source, tau=tau, q_ref=q_ref, kp=kp, kd=kd, model_m3=model_m3,
                         **reference)


def _add_plot(gui: Any, title: str, series: tuple[dict[str, Any], ...]) -> Any:
    """A live uPlot of the history against t [s]."""
    return gui.add_uplot(_EMPTY, ({"label": "t [s]"}, *series), title=title,
                         scales={"x": {"time": False}}, height=190)


def _add_plots(gui: Any) -> tuple[Any, Any]:
    """q(t) in the links' colours, and the energies T, V, E = T + V."""
    link_hex = [hex_color(c) for c in LINK_COLORS]
    q_plot = _add_plot(gui, "q(t)", tuple(
        {"label": label, "stroke": link_hex[i], "width": 2}
        for i, label in enumerate(("q₁ [rad]", "q₂ [m]", "q₃ [rad]"))))
    e_plot = _add_plot(gui, "Energy(t)", (
        {"label": "T [J]", "stroke": "#d62728", "width": 2},
        {"label": "V [J]", "stroke": "#1f77b4", "width": 2},
        {"label": "E [J]", "stroke": "#111111", "width": 2.5}))
    return q_plot, e_plot


def _status_html(sim: Any) -> str:
    """Playing / paused / stopped, t, the source, end-stop impacts, the solver when implicit,
    and a warning when the solver cannot keep up, or the simulation's error."""
    state = ("playing" if sim.running else "paused" if sim.active else "stopped")
    err = (f'<div class="msg">{html.escape(sim.error)}</div>' if sim.error else "")
    src = html.escape(SOURCE_LABELS.get(sim.source, sim.source))
    stiff = ("" if sim.solver in ("", "DOP853") else
             f' · solver: <span data-k="sim_solver">{html.escape(sim.solver)}</span> '
             f'(implicit: this motion is stiff)')
    slow = ("" if sim.rate is None else
            f'<div class="msg" data-k="sim_rate">running at {sim.rate:.2g}× real time: the '
            f'solver cannot keep up with this motion (lower the gains or the speed)</div>')
    return wrap(
        f'<div class="box"><b data-k="sim_state">{state}</b> · t = '
        f'{num("sim_time", sim.t, unit="s")} · {src}'
        f' · end-stop impacts: <span data-k="sim_events">{sim.events}</span>{stiff}</div>'
        f'{slow}{err}')


class _SimulationPanel:
    """The callbacks and the display update of the Simulation folder."""

    def __init__(self, session: Session, torque: _TorqueInputs, msg: Live, status: Live,
                 plots: tuple[Any, Any]) -> None:
        self.session = session
        self.torque = torque
        self.msg = msg
        self.status = status
        self.q_plot, self.e_plot = plots
        self.sent: dict[str, Any] | None = None  # the last spec this panel gave the session
        self.frame = 0
        self.plotted: tuple[int, int, int] | None = None

    def error(self, e: Exception) -> None:
        self.msg.set(wrap(f'<div class="msg">{html.escape(str(e))}</div>'))

    def run(self, what: str) -> None:
        """A press of Play, Pause, Step or Reset."""
        session = self.session
        try:
            self.msg.set("")
            if what in ("Play", "Step"):  # both run with the torque source chosen now
                spec = self.torque.spec()
                if session.simulation_spec != spec:
                    self.sent = validate_spec(spec)
                    session.set_torque(spec)
                if what == "Play":
                    session.resume_simulation()
                else:
                    session.step_simulation()
            elif what == "Pause":
                session.pause_simulation()
            elif what == "Reset":
                session.reset_simulation()
        except (ValueError, RuntimeError, ImportError) as e:
            self.error(e)

    def set_speed(self, speed: Any) -> None:
        try:
            self.session.set_speed(float(speed))
        except ValueError as e:
            self.error(e)

    def on_torque_input(self, event: Any) -> None:
        if event.client is None:
            return
        self.torque.show_current()
        try:
            spec = self.torque.spec()
            self.sent = validate_spec(spec)
            self.msg.set("")
            self.session.set_torque(spec)
        except (ValueError, RuntimeError) as e:
            self.error(e)

    def follow_session_spec(self, sim: Any) -> None:
        """Show the source the session simulates, and the model error of a spec from elsewhere
        (a lesson's set-up); not of one this panel sent, whose input may already hold a newer
        value."""
        torque = self.torque
        want = SOURCE_LABELS.get(sim.source, SOURCE_LABELS["free"])
        if torque.source.value != want and sim.active:
            torque.source.value = want
            torque.show_current()
        spec = self.session.simulation_spec
        m3 = spec.get("model", {}).get("m3", 1.0)
        if sim.active and spec != self.sent and torque.model_m3.value != m3:
            torque.model_m3.value = m3

    def plot_history(self, sim: Any) -> None:
        """Refresh the plots every PLOT_EVERY frames while the history grows, at once else."""
        self.frame += 1
        hist = self.session.shown_history()  # a followed lecturer's, while following
        n = len(hist)
        busy = sim.running or hist is not self.session.history
        key = (id(hist), hist.appended, n)  # n alone stops changing once the history is full
        if key == self.plotted or not (self.frame % PLOT_EVERY == 0 or not busy or n < 3):
            return
        self.plotted = key
        h = hist.arrays()
        if n == 0:
            self.q_plot.data = _EMPTY
            self.e_plot.data = _EMPTY
        else:
            t = h["t"]
            self.q_plot.data = (t, h["q"][:, 0], h["q"][:, 1], h["q"][:, 2])
            self.e_plot.data = (t, h["T"], h["V"], h["T"] + h["V"])

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        if "sim" in pushed:
            self.follow_session_spec(snap.sim)
        self.status.set(_status_html(snap.sim))
        self.plot_history(snap.sim)


def build(session: Session) -> None:
    gui = session.client.gui
    with gui.add_folder("Simulation", expand_by_default=False) as folder:
        controls, speed = _add_run_controls(gui)
        torque = _add_torque_inputs(gui)
        msg = Live(gui)
        status = Live(gui)
        q_plot, e_plot = _add_plots(gui)
    session.register_panel("simulation", folder)
    panel = _SimulationPanel(session, torque, msg, status, (q_plot, e_plot))
    controls.on_click(lambda _: panel.run(str(controls.value)))
    speed.on_update(lambda _: panel.set_speed(speed.value))
    for h in torque.handles():
        h.on_update(panel.on_torque_input)
    session.on_render(panel.render)
