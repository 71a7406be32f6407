"""Simulation panel: play / pause / step / reset, speed, the torque source and its gains, and
live uPlot plots of q(t) and of the energies. While a simulation plays, every slider and panel
follows the simulated state (the session's update thread drives them)."""

from __future__ import annotations

import html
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


def build(session: Session) -> None:
    gui = session.client.gui
    link_hex = [hex_color(c) for c in LINK_COLORS]
    with gui.add_folder("Simulation", expand_by_default=False) as folder:
        controls: Any = gui.add_button_group("Run", ("Play", "Pause", "Step", "Reset"))
        speed: Any = gui.add_slider("Speed [× real time]", min=LIMITS["speed_min"],
                                    max=LIMITS["speed"], step=0.05, initial_value=1.0)
        source: Any = gui.add_dropdown("Torque source", tuple(SOURCE_LABELS.values()),
                                       initial_value=SOURCE_LABELS["free"])
        tau_c: Any = gui.add_vector3("τ constant [N·m, N, N·m]", (0.0, 0.0, 0.0), step=0.1,
                                     visible=False, **_bounds("tau"))
        q_ref: Any = gui.add_vector3("q_ref [rad, m, rad]", (0.5, 0.2, -0.5), step=0.01,
                                     visible=False, **_bounds("reference"))
        reference: Any = gui.add_dropdown("Reference", ("quintic", "sinusoid"),
                                          initial_value="quintic", visible=False)
        q_goal: Any = gui.add_vector3("q_goal [rad, m, rad]", (0.8, 0.3, -0.6), step=0.01,
                                      visible=False, **_bounds("reference"))
        duration: Any = gui.add_number(
            "Duration [s]", 2.0, min=LIMITS["duration_min"], max=LIMITS["duration"], step=0.1,
            visible=False, hint=f"{LIMITS['duration_min']:g} … {LIMITS['duration']:g} s")
        center: Any = gui.add_vector3("Centre [rad, m, rad]", (0.3, 0.2, 0.0), step=0.01,
                                      visible=False, **_bounds("reference"))
        amplitude: Any = gui.add_vector3("Amplitude [rad, m, rad]", (0.4, 0.1, 0.6), step=0.01,
                                         visible=False, **_bounds("reference"))
        frequency: Any = gui.add_number("Frequency [Hz]", 0.5, min=0.01,
                                        max=LIMITS["frequency"], step=0.05, visible=False,
                                        hint=f"at most {LIMITS['frequency']:g} Hz")
        kp: Any = gui.add_vector3("Kp [1/s²]", (60.0, 60.0, 60.0), step=1.0, visible=False,
                                  **_bounds("Kp", signed=False))
        kd: Any = gui.add_vector3("Kd [1/s]", (15.0, 15.0, 15.0), step=0.5, visible=False,
                                  **_bounds("Kd", signed=False))
        model_m3: Any = gui.add_number(
            "Model error: m₃ ×", 1.0, min=LIMITS["model_min"], max=LIMITS["model"], step=0.05,
            visible=False,
            hint=f"the controller's m₃ is this times the arm's ({LIMITS['model_min']:g} … "
                 f"{LIMITS['model']:g}; 1 = exact model)")
        msg = Live(gui)
        status = Live(gui)
        empty = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))
        q_plot: Any = gui.add_uplot(
            empty,
            ({"label": "t [s]"},
             {"label": "q₁ [rad]", "stroke": link_hex[0], "width": 2},
             {"label": "q₂ [m]", "stroke": link_hex[1], "width": 2},
             {"label": "q₃ [rad]", "stroke": link_hex[2], "width": 2}),
            title="q(t)", scales={"x": {"time": False}}, height=190)
        e_plot: Any = gui.add_uplot(
            empty,
            ({"label": "t [s]"},
             {"label": "T [J]", "stroke": "#d62728", "width": 2},
             {"label": "V [J]", "stroke": "#1f77b4", "width": 2},
             {"label": "E [J]", "stroke": "#111111", "width": 2.5}),
            title="Energy(t)", scales={"x": {"time": False}}, height=190)
    session.register_panel("simulation", folder)

    per_source = {
        "constant": (tau_c,),
        "pd_plain": (q_ref, kp, kd),
        "pd": (q_ref, kp, kd, model_m3),
        "computed_torque": (reference, q_goal, duration, center, amplitude, frequency, kp, kd,
                            model_m3),
    }

    def current_source() -> str:
        return _LABEL_TO_SOURCE.get(str(source.value), "free")

    def current_spec() -> dict[str, Any]:
        return spec_from_inputs(current_source(), {
            "tau": tau_c.value, "q_ref": q_ref.value, "Kp": kp.value, "Kd": kd.value,
            "reference": reference.value, "q_goal": q_goal.value, "duration": duration.value,
            "center": center.value, "amplitude": amplitude.value,
            "frequency": frequency.value, "model_m3": model_m3.value})

    def show_inputs() -> None:
        src = current_source()
        # By identity: viser 1.1 handles are unhashable dataclasses whose == compares fields.
        wanted = [id(h) for h in per_source.get(src, ())]
        for handles in per_source.values():
            for h in handles:
                h.visible = id(h) in wanted
        if src == "computed_torque":
            quintic = reference.value == "quintic"
            q_goal.visible = duration.visible = quintic
            center.visible = amplitude.visible = frequency.visible = not quintic

    sent: list[dict[str, Any] | None] = [None]  # the last spec this panel gave the session

    def error(e: Exception) -> None:
        msg.set(wrap(f'<div class="msg">{html.escape(str(e))}</div>'))

    @controls.on_click
    def _(event: Any) -> None:
        what = controls.value
        try:
            msg.set("")
            if what in ("Play", "Step"):  # both run with the torque source chosen now
                spec = current_spec()
                if session.simulation_spec != spec:
                    sent[0] = validate_spec(spec)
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
            error(e)

    @speed.on_update
    def _(event: Any) -> None:
        try:
            session.set_speed(float(speed.value))
        except ValueError as e:
            error(e)

    def on_torque_input(event: Any) -> None:
        if event.client is None:
            return
        show_inputs()
        try:
            spec = current_spec()
            sent[0] = validate_spec(spec)
            msg.set("")
            session.set_torque(spec)
        except (ValueError, RuntimeError) as e:
            error(e)

    for h in (source, tau_c, q_ref, reference, q_goal, duration, center, amplitude, frequency,
              kp, kd, model_m3):
        h.on_update(on_torque_input)

    frame = [0]
    plotted: list[tuple[int, int, int] | None] = [None]

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        sim = snap.sim
        if "sim" in pushed:
            want = SOURCE_LABELS.get(sim.source, SOURCE_LABELS["free"])
            if source.value != want and sim.active:
                source.value = want
                show_inputs()
            # A spec from elsewhere (a lesson's set-up): show its model error. Not one this panel
            # sent, whose input may already hold a newer value.
            spec = session.simulation_spec
            m3 = spec.get("model", {}).get("m3", 1.0)
            if sim.active and spec != sent[0] and model_m3.value != m3:
                model_m3.value = m3
        state = ("playing" if sim.running else "paused" if sim.active else "stopped")
        err = (f'<div class="msg">{html.escape(sim.error)}</div>' if sim.error else "")
        src = html.escape(SOURCE_LABELS.get(sim.source, sim.source))
        stiff = ("" if sim.solver in ("", "DOP853") else
                 f' · solver: <span data-k="sim_solver">{html.escape(sim.solver)}</span> '
                 f'(implicit: this motion is stiff)')
        slow = ("" if sim.rate is None else
                f'<div class="msg" data-k="sim_rate">running at {sim.rate:.2g}× real time: the '
                f'solver cannot keep up with this motion (lower the gains or the speed)</div>')
        status.set(wrap(
            f'<div class="box"><b data-k="sim_state">{state}</b> · t = '
            f'{num("sim_time", sim.t, unit="s")} · {src}'
            f' · end-stop impacts: <span data-k="sim_events">{sim.events}</span>{stiff}</div>'
            f'{slow}{err}'))
        frame[0] += 1
        hist = session.shown_history()  # a followed lecturer's, while following
        n = len(hist)
        busy = sim.running or hist is not session.history
        key = (id(hist), hist.appended, n)  # n alone stops changing once the history is full
        if key != plotted[0] and (frame[0] % PLOT_EVERY == 0 or not busy or n < 3):
            plotted[0] = key
            h = hist.arrays()
            if n == 0:
                q_plot.data = empty
                e_plot.data = empty
            else:
                t = h["t"]
                q_plot.data = (t, h["q"][:, 0], h["q"][:, 1], h["q"][:, 2])
                e_plot.data = (t, h["T"], h["V"], h["T"] + h["V"])

    session.on_render(render)
