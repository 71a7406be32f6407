"""Parameters panel: every RPRParams field, and the plane of motion (gravity on or off).

An invalid value (e.g. a negative mass) shows its message inline, and the previous value is put
back in the input: the arm never takes a non-physical parameter.
"""

from __future__ import annotations

import html
from functools import partial
from typing import TYPE_CHECKING, Any

from app.snapshot import Snapshot
from rpr_core import RPRParams
from rpr_core.params import MAXIMA, STANDARD_GRAVITY

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["FIELDS", "PLANES", "build"]

# field -> (label, unit, step)
FIELDS: dict[str, tuple[str, str, float]] = {
    "m1": ("m₁ (link 1 mass)", "kg", 0.1),
    "m2": ("m₂ (link 2 mass)", "kg", 0.1),
    "m3": ("m₃ (link 3 mass)", "kg", 0.1),
    "l1": ("l₁ (link 1 length)", "m", 0.01),
    "lc1": ("l_c1 (base → COM 1)", "m", 0.01),
    "lc3": ("l_c3 (joint 3 → COM 3)", "m", 0.01),
    "l3": ("l₃ (link 3 length, a₃)", "m", 0.01),
    "I1z": ("I₁,z", "kg·m²", 0.001),
    "I2z": ("I₂,z", "kg·m²", 0.001),
    "I3z": ("I₃,z", "kg·m²", 0.001),
    "g": ("g (gravity, −y₀)", "m/s²", 0.01),
    "q2_min": ("q₂ min (stroke)", "m", 0.01),
    "q2_max": ("q₂ max (stroke)", "m", 0.01),
}
PLANES = ("vertical plane (gravity on)", "horizontal plane (gravity off)")


def _range(name: str) -> str:
    """The field's allowed values as the hint says them (``RPRParams`` checks them)."""
    limit = MAXIMA[name]
    if name.startswith("q2_"):
        return f"within ±{limit:g}"
    return f"at most {limit:g}"


def _add_field_inputs(gui: Any, p: RPRParams) -> dict[str, Any]:
    """A number input per RPRParams field, with its unit and allowed range."""
    return {name: gui.add_number(f"{label} [{unit}]", float(getattr(p, name)), step=step,
                                 hint=f"RPRParams.{name} [{unit}], {_range(name)}")
            for name, (label, unit, step) in FIELDS.items()}


def _plane_html(prm: RPRParams) -> str:
    if prm.horizontal:
        return ('<div class="rpr"><div class="box"><b>Gravity off</b>: horizontal plane, '
                "g = 0, so g(q) = 0 and P = 0.</div></div>")
    return (f'<div class="rpr"><div class="box"><b>Gravity on</b>: vertical plane, '
            f"g = {prm.g:g} m/s² along −y₀.</div></div>")


class _ParamsPanel:
    """The callbacks and the display update of the Parameters folder."""

    def __init__(self, session: Session, plane: Any, status: Any, msg: Any,
                 inputs: dict[str, Any]) -> None:
        self.session = session
        self.plane = plane
        self.status = status
        self.msg = msg
        self.inputs = inputs
        p = session.state.params
        self.last_g = p.g if p.g > 0 else STANDARD_GRAVITY  # g to restore in the vertical plane
        self.shown_status: str | None = None

    def wire(self, reset: Any) -> None:
        for name, h in self.inputs.items():
            h.on_update(partial(self.on_field, name, h))
        self.plane.on_update(self.on_plane)
        reset.on_click(lambda _: self.reset())

    def on_field(self, name: str, h: Any, event: Any) -> None:
        if event.client is None:
            return
        try:
            # Read, change and set in one step: another field's callback may run now.
            new = self.session.update_params(_from_widget=True, **{name: h.value}).params
        except (ValueError, TypeError) as e:
            kept = getattr(self.session.state.params, name)
            self.msg.content = (f'<div class="rpr"><div class="msg" data-param-error="{name}">'
                                f"{html.escape(str(e))}; kept {name} = {kept:g}</div></div>")
            h.value = kept  # put the previous value back
            return
        self.msg.content = ""
        if name == "g" and new.g > 0:
            self.last_g = new.g

    def on_plane(self, event: Any) -> None:
        if event.client is None:
            return
        old = self.session.state.params
        horizontal = self.plane.value == PLANES[1]
        if horizontal == old.horizontal:
            return
        if horizontal:
            self.last_g = old.g
            self.session.update_params(g=0.0)
        else:
            self.session.update_params(g=self.last_g if self.last_g > 0 else STANDARD_GRAVITY)

    def reset(self) -> None:
        self.msg.content = ""
        self.session.set_params(RPRParams())

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        prm = snap.state.params
        if "params" in pushed:
            for name, h in self.inputs.items():
                v = float(getattr(prm, name))
                if h.value != v:
                    h.value = v
        want = PLANES[1 if prm.horizontal else 0]
        if self.plane.value != want:
            self.plane.value = want
        text = _plane_html(prm)
        if self.shown_status != text:
            self.shown_status = text
            self.status.content = text


def build(session: Session) -> None:
    gui = session.client.gui
    p = session.state.params
    assert set(FIELDS) == set(RPRParams.field_names()), "every RPRParams field has an input"
    with gui.add_folder("Parameters", expand_by_default=False) as folder:
        plane = gui.add_dropdown("Plane of motion", PLANES,
                                 initial_value=PLANES[1 if p.horizontal else 0])
        status = gui.add_html("")
        msg = gui.add_html("")
        inputs = _add_field_inputs(gui, p)
        reset = gui.add_button("Default parameters")
    session.register_panel("params", folder)
    panel = _ParamsPanel(session, plane, status, msg, inputs)
    panel.wire(reset)
    session.on_render(panel.render)
