"""Parameters panel: every RPRParams field, and the plane of motion (gravity on or off).

An invalid value (e.g. a negative mass) shows its message inline, and the previous value is put
back in the input: the arm never takes a non-physical parameter.
"""

from __future__ import annotations

import html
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


def build(session: Session) -> None:
    gui = session.client.gui
    p = session.state.params
    assert set(FIELDS) == set(RPRParams.field_names()), "every RPRParams field has an input"
    inputs: dict[str, Any] = {}
    last_g = [p.g if p.g > 0 else STANDARD_GRAVITY]
    with gui.add_folder("Parameters", expand_by_default=False) as folder:
        plane: Any = gui.add_dropdown("Plane of motion", PLANES,
                                 initial_value=PLANES[1 if p.horizontal else 0])
        status = gui.add_html("")
        msg = gui.add_html("")
        for name, (label, unit, step) in FIELDS.items():
            h: Any = gui.add_number(f"{label} [{unit}]", float(getattr(p, name)), step=step,
                               hint=f"RPRParams.{name} [{unit}], {_range(name)}")
            inputs[name] = h

            def _on(event: Any, name: str = name, h: Any = h) -> None:
                if event.client is None:
                    return
                try:
                    # Read, change and set in one step: another field's callback may run now.
                    new = session.update_params(_from_widget=True, **{name: h.value}).params
                except (ValueError, TypeError) as e:
                    kept = getattr(session.state.params, name)
                    msg.content = (f'<div class="rpr"><div class="msg" data-param-error="{name}">'
                                   f"{html.escape(str(e))}; kept {name} = "
                                   f"{kept:g}</div></div>")
                    h.value = kept  # put the previous value back
                    return
                msg.content = ""
                if name == "g" and new.g > 0:
                    last_g[0] = new.g

            h.on_update(_on)
        reset = gui.add_button("Default parameters")

        @plane.on_update
        def _(event: Any) -> None:
            if event.client is None:
                return
            old = session.state.params
            horizontal = plane.value == PLANES[1]
            if horizontal == old.horizontal:
                return
            if horizontal:
                last_g[0] = old.g
                session.update_params(g=0.0)
            else:
                session.update_params(g=last_g[0] if last_g[0] > 0 else STANDARD_GRAVITY)

        @reset.on_click
        def _(_: Any) -> None:
            msg.content = ""
            session.set_params(RPRParams())

    session.register_panel("params", folder)
    shown: dict[str, str] = {}

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        prm = snap.state.params
        if "params" in pushed:
            for name, h in inputs.items():
                v = float(getattr(prm, name))
                if h.value != v:
                    h.value = v
        want = PLANES[1 if prm.horizontal else 0]
        if plane.value != want:
            plane.value = want
        if prm.horizontal:
            text = ('<div class="rpr"><div class="box"><b>Gravity off</b>: horizontal plane, '
                    "g = 0, so g(q) = 0 and P = 0.</div></div>")
        else:
            text = (f'<div class="rpr"><div class="box"><b>Gravity on</b>: vertical plane, '
                    f"g = {prm.g:g} m/s² along −y₀.</div></div>")
        if shown.get("status") != text:
            shown["status"] = text
            status.content = text

    session.on_render(render)
