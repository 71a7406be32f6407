"""Simulation panel: play / pause / step / reset, speed, the torque source and its gains, and
live uPlot plots of q(t) and of the energies. While a simulation plays, every slider and panel
follows the simulated state (the session's update thread drives them).

The seed's RPR's vectors (τ, q_ref, the reference, the gains) are three-number inputs; for any
other arm they are text inputs of its n numbers (``arm_spec``), and the model error (a factor of
the RPR's m₃) is not offered."""

from __future__ import annotations

import html
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from app.format import MINUS
from app.panels._live import Live, num, wrap
from app.panels.state import parse_numbers
from app.snapshot import Snapshot
from app.style import ARM_LINK_COLORS, LINK_COLORS, hex_color
from rpr_core.torque_spec import LIMITS, validate_spec

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["ARM_VECTORS", "SOURCE_LABELS", "arm_spec", "build", "spec_from_inputs"]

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


# The n-number text inputs of an arm other than the seed's: key -> (label, default of a
# revolute joint, of a prismatic one).
ARM_VECTORS: dict[str, tuple[str, float, float]] = {
    "tau": ("τ constant", 0.0, 0.0), "q_ref": ("q_ref", 0.5, 0.2),
    "q_goal": ("q_goal", 0.8, 0.3), "center": ("Centre", 0.3, 0.2),
    "amplitude": ("Amplitude", 0.4, 0.1), "Kp": ("Kp [1/s²]", 60.0, 60.0),
    "Kd": ("Kd [1/s]", 15.0, 15.0),
}
_ARM_UNITS = {"tau": ("N·m", "N"), "q_ref": ("rad", "m"), "q_goal": ("rad", "m"),
              "center": ("rad", "m"), "amplitude": ("rad", "m")}


def _arm_label(key: str, arm: Any) -> str:
    """``"q_ref [rad, m] (2 numbers)"``: the input's name, units per joint, how many."""
    label = ARM_VECTORS[key][0]
    units = _ARM_UNITS.get(key)
    if units is not None:
        label += " [" + ", ".join(units[k == "P"] for k in arm.types) + "]"
    return f"{label} ({arm.n} number{'s' if arm.n != 1 else ''})"


def _arm_default(key: str, arm: Any) -> str:
    """The default text of an n-number input: a value per joint, inside each stroke."""
    _, r, p = ARM_VECTORS[key]
    vals = []
    for i, kind in enumerate(arm.types):
        v = r if kind == "R" else p
        lim = arm.limits[i] if arm.limits else None
        if lim is not None and key in ("q_ref", "q_goal", "center"):
            v = min(max(v, lim[0]), lim[1])
        vals.append(f"{v:g}".replace("-", MINUS))
    return ", ".join(vals)


def arm_spec(source: str, texts: dict[str, str], values: dict[str, Any], n: int
             ) -> dict[str, Any]:
    """The spec of ``source`` for an arm of n joints: its vectors from ``texts`` (n numbers
    each, ``ValueError`` naming the input), the rest from ``values`` (``spec_from_inputs``).

    >>> arm_spec("pd", {"q_ref": "0.5, 0.1", "Kp": "40 40", "Kd": "9, 9"}, {}, 2)
    {'source': 'pd', 'q_ref': [0.5, 0.1], 'Kp': [40.0, 40.0], 'Kd': [9.0, 9.0]}
    """
    needed = {"constant": ("tau",), "pd_plain": ("q_ref", "Kp", "Kd"),
              "pd": ("q_ref", "Kp", "Kd"),
              "computed_torque": ("q_goal", "center", "amplitude", "Kp", "Kd")}.get(source, ())
    vectors: dict[str, Any] = {}
    for key in needed:
        try:
            vectors[key] = parse_numbers(texts[key], n)
        except ValueError as e:
            raise ValueError(f"{ARM_VECTORS[key][0]}: {e}") from None
    return spec_from_inputs(source, {**values, **vectors, "model_m3": 1.0})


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
    arm_vectors: dict[str, Any]  # key of ARM_VECTORS -> its text input (another arm than the RPR)
    # [0] for the seed's RPR, [n] for another arm of n joints (set by follow_arm)
    arm_n: list[int] = field(default_factory=lambda: [0])

    def handles(self) -> tuple[Any, ...]:
        return (*(getattr(self, f.name) for f in fields(self)
                  if f.name not in ("arm_vectors", "arm_n")), *self.arm_vectors.values())

    def per_source(self) -> dict[str, tuple[Any, ...]]:
        if not self.seed_arm:
            v = self.arm_vectors
            return {
                "constant": (v["tau"],),
                "pd_plain": (v["q_ref"], v["Kp"], v["Kd"]),
                "pd": (v["q_ref"], v["Kp"], v["Kd"]),
                "computed_torque": (self.reference, v["q_goal"], self.duration, v["center"],
                                    v["amplitude"], self.frequency, v["Kp"], v["Kd"]),
            }
        return {
            "constant": (self.tau,),
            "pd_plain": (self.q_ref, self.kp, self.kd),
            "pd": (self.q_ref, self.kp, self.kd, self.model_m3),
            "computed_torque": (self.reference, self.q_goal, self.duration, self.center,
                                self.amplitude, self.frequency, self.kp, self.kd,
                                self.model_m3),
        }

    @property
    def seed_arm(self) -> bool:
        return self.arm_n[0] == 0

    def follow_arm(self, arm: Any) -> None:
        """Offer the inputs of ``arm``: the RPR's three-number ones, or n-number texts."""
        for handles in self.per_source().values():  # the previous arm's kind of inputs
            for h in handles:
                h.visible = False
        self.arm_n[0] = 0 if arm.rpr is not None else arm.n
        if arm.rpr is None:
            for key, h in self.arm_vectors.items():
                h.label = _arm_label(key, arm)
                h.value = _arm_default(key, arm)
        self.show_current()

    def _references(self) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """(the quintic's inputs, the sinusoid's) of this kind of arm."""
        v = self.arm_vectors
        if self.seed_arm:
            return (self.q_goal, self.duration), (self.center, self.amplitude, self.frequency)
        return (v["q_goal"], self.duration), (v["center"], v["amplitude"], self.frequency)

    def current_source(self) -> str:
        return _LABEL_TO_SOURCE.get(str(self.source.value), "free")

    def spec(self) -> dict[str, Any]:
        if not self.seed_arm:
            return arm_spec(self.current_source(),
                            {k: str(h.value) for k, h in self.arm_vectors.items()},
                            {"reference": self.reference.value,
                             "duration": self.duration.value,
                             "frequency": self.frequency.value}, self.arm_n[0])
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
            quintic_inputs, sinusoid_inputs = self._references()
            for h in quintic_inputs:
                h.visible = quintic
            for h in sinusoid_inputs:
                h.visible = not quintic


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
    arm_vectors = {key: gui.add_text(f"{label} (n numbers)", "", visible=False,
                                     hint="one number per joint, separated by commas")
                   for key, (label, _, _) in ARM_VECTORS.items()}
    return _TorqueInputs(source=source, tau=tau, q_ref=q_ref, kp=kp, kd=kd, model_m3=model_m3,
                         arm_vectors=arm_vectors, **reference)


def _add_plot(gui: Any, title: str, series: tuple[dict[str, Any], ...]) -> Any:
    """A live uPlot of the history against t [s]."""
    return gui.add_uplot(_EMPTY, ({"label": "t [s]"}, *series), title=title,
                         scales={"x": {"time": False}}, height=190)


def _empty(n: int) -> tuple[np.ndarray, ...]:
    """A q(t) plot of n joints with no history yet."""
    return (np.zeros(1),) * (n + 1)


def _q_series(arm: Any) -> tuple[dict[str, Any], ...]:
    """t, then q_i in link i's colour with its unit."""
    colors = [hex_color(c) for c in ARM_LINK_COLORS]
    return ({"label": "t [s]"}, *(
        {"label": f"q{'₁₂₃₄'[i]} [{'rad' if k == 'R' else 'm'}]", "stroke": colors[i], "width": 2}
        for i, k in enumerate(arm.types)))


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
        self.shown_arm = session.state.arm  # whose inputs and q(t) series are shown
        if self.shown_arm.rpr is None:
            torque.follow_arm(self.shown_arm)
            self.q_plot.series = _q_series(self.shown_arm)
            self.q_plot.data = _empty(self.shown_arm.n)

    def validated(self, spec: dict[str, Any]) -> dict[str, Any]:
        """``validate_spec`` for the tab's arm (three numbers per vector for the seed's RPR)."""
        arm = self.session.state.arm
        return validate_spec(spec, arm=None if arm.rpr is not None else arm)

    def follow_arm(self, arm: Any) -> None:
        """Another arm: its inputs, and q(t) with a series per joint."""
        self.shown_arm = arm
        self.torque.follow_arm(arm)
        self.sent = None
        self.q_plot.series = _q_series(arm)
        self.q_plot.data = _empty(arm.n)
        self.e_plot.data = _EMPTY
        self.plotted = None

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
                    self.sent = self.validated(spec)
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
            self.sent = self.validated(spec)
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
            self.q_plot.data = _empty(self.shown_arm.n)
            self.e_plot.data = _EMPTY
        elif h["q"].shape[1] == self.shown_arm.n:  # (not a followed lecturer's other arm)
            t = h["t"]
            self.q_plot.data = (t, *(h["q"][:, i] for i in range(h["q"].shape[1])))
            self.e_plot.data = (t, h["T"], h["V"], h["T"] + h["V"])

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        if snap.arm != self.shown_arm and (snap.arm.rpr is None or self.shown_arm.rpr is None
                                           or snap.arm.n != self.shown_arm.n):
            self.follow_arm(snap.arm)
        elif snap.arm != self.shown_arm:
            self.shown_arm = snap.arm  # the seed's RPR with other parameters: same inputs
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
