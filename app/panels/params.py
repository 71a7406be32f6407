"""Parameters panel: the arm (a preset, or the custom arm loaded or edited), then, for the seed's
RPR, every RPRParams field and the plane of motion (gravity on or off); for any other arm, each
link's mass and the gravity vector (its DH table, COMs and inertias are in "Edit the DH table").

An invalid value (e.g. a negative mass) shows its message inline, and the previous value is put
back in the input: the arm never takes a non-physical parameter. Choosing an arm replaces the
tab's state (the new arm at rest at its home pose): every panel follows.
"""

from __future__ import annotations

import html
from functools import partial
from typing import TYPE_CHECKING, Any

from app.panels.state import MAX_JOINTS
from app.snapshot import Snapshot
from rpr_core import Arm, RPRParams
from rpr_core.params import MAXIMA, STANDARD_GRAVITY

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["CUSTOM", "FIELDS", "PLANES", "arm_options", "build"]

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
CUSTOM = "custom: "  # the chooser's option of an arm that is no preset: "custom: <its name>"


def arm_options(arm: Arm) -> tuple[tuple[str, ...], str]:
    """(the chooser's options, the one of ``arm``): every preset, plus ``arm`` as
    "custom: <name>" when it is none of them.

    >>> arm_options(Arm.preset("scara"))[1]
    'scara'
    >>> arm_options(Arm.preset("scara").replace(name="mine"))[1]
    'custom: mine'
    """
    presets = Arm.presets()
    if arm.rpr is not None and arm == Arm.preset("rpr"):
        return presets, "rpr"
    if arm.name in presets and Arm.preset(arm.name) == arm:
        return presets, arm.name
    if arm.rpr is not None:  # the seed's RPR with other parameters: still the seed's arm
        return presets, "rpr"
    custom = CUSTOM + arm.name
    return (*presets, custom), custom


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


def _error_html(text: str, field: str) -> str:
    return (f'<div class="rpr"><div class="msg" data-param-error="{html.escape(field)}">'
            f"{html.escape(text)}</div></div>")


_OTHER_NOTE = ('<div class="rpr"><div class="note">This arm\'s lengths, offsets, centres of mass, '
               "inertias and strokes are its DH table: open the panel “Edit the DH table” below."
               "</div></div>")


class _ArmFields:
    """The arm chooser, and, for an arm other than the seed's RPR, its links' masses and its
    gravity vector (the seed's RPR has its RPRParams fields instead)."""

    def __init__(self, session: Session, gui: Any) -> None:
        self.session = session
        arm = session.state.arm
        options, value = arm_options(arm)
        self.custom: Arm | None = arm if value.startswith(CUSTOM) else None
        self.chooser = gui.add_dropdown("Arm", options, initial_value=value,
                                        hint="a preset arm, or the custom arm loaded or edited; "
                                             "choosing one starts it at rest")
        self.msg = gui.add_html("")
        other = arm.rpr is None
        self.note = gui.add_html(_OTHER_NOTE, visible=other)
        self.masses = [gui.add_number(f"m{i + 1} (link {i + 1} mass) [kg]",
                                      float(arm.links[i].mass) if i < arm.n else 1.0,
                                      step=0.1, visible=other and i < arm.n,
                                      hint=f"links[{i}].mass [kg], > 0")
                       for i in range(MAX_JOINTS)]
        self.gravity = gui.add_vector3("Gravity g in frame 0 [m/s²]",
                                       tuple(float(v) for v in arm.gravity), step=0.01,
                                       visible=other, hint="the gravity vector in frame 0 [m/s²]")
        self.shown: Arm = arm

    def wire(self) -> None:
        self.chooser.on_update(self.on_choose)
        for i, h in enumerate(self.masses):
            h.on_update(partial(self.on_mass, i, h))
        self.gravity.on_update(self.on_gravity)

    def on_choose(self, event: Any) -> None:
        if event.client is None:
            return
        value = str(self.chooser.value)
        arm = (self.custom if value.startswith(CUSTOM) else
               Arm.preset(value) if value in Arm.presets() else None)
        if arm is None or arm == self.session.state.arm:
            return
        self.msg.content = ""
        self.session.set_arm(arm)

    def _edit(self, field: str, h: Any, kept: Any, change: Any) -> None:
        """``change(description)`` edits the arm's description; the arm is rebuilt (validated)
        and set keeping the state, or the message shown and ``kept`` put back in ``h``."""
        try:
            data = self.session.state.arm.to_dict()
            change(data)
            self.session.set_arm(Arm.from_dict(data), keep_state=True)
        except (ValueError, TypeError) as e:
            self.msg.content = _error_html(f"{e}; the previous value is kept", field)
            h.value = kept
            return
        self.msg.content = ""

    def on_mass(self, i: int, h: Any, event: Any) -> None:
        arm = self.session.state.arm
        if event.client is None or i >= arm.n or arm.rpr is not None:
            return
        value = h.value

        def change(data: dict[str, Any]) -> None:
            data["links"][i]["mass"] = float(value)

        self._edit(f"links[{i}].mass", h, float(arm.links[i].mass), change)

    def on_gravity(self, event: Any) -> None:
        arm = self.session.state.arm
        if event.client is None or arm.rpr is not None:
            return
        value = self.gravity.value

        def change(data: dict[str, Any]) -> None:
            data["gravity"] = [float(v) for v in value]

        self._edit("gravity", self.gravity, tuple(float(v) for v in arm.gravity), change)

    def render(self, arm: Arm, pushed: frozenset[str]) -> bool:
        """Show ``arm``: the chooser's value (and custom option), which fields show, their
        values; True when the arm is another one than the last shown."""
        changed = arm != self.shown
        if not (changed or "arm" in pushed):
            return False
        self.shown = arm
        options, value = arm_options(arm)
        if value.startswith(CUSTOM):
            self.custom = arm
        elif self.custom is not None:  # keep the custom arm on offer
            options = (*options, CUSTOM + self.custom.name)
        if tuple(self.chooser.options) != options:
            self.chooser.options = options
        if self.chooser.value != value:
            self.chooser.value = value
        other = arm.rpr is None
        self.note.visible = other
        for i, h in enumerate(self.masses):
            h.visible = other and i < arm.n
            if i < arm.n and h.value != float(arm.links[i].mass):
                h.value = float(arm.links[i].mass)
        self.gravity.visible = other
        g = tuple(float(v) for v in arm.gravity)
        if tuple(self.gravity.value) != g:
            self.gravity.value = g
        return changed


class _ParamsPanel:
    """The callbacks and the display update of the Parameters folder."""

    def __init__(self, session: Session, plane: Any, status: Any, msg: Any,
                 inputs: dict[str, Any]) -> None:
        self.session = session
        self.plane = plane
        self.status = status
        self.msg = msg
        self.inputs = inputs
        self.arm_fields: _ArmFields | None = None
        self.reset_button: Any = None
        p = session.state.params
        self.last_g = p.g if p.g > 0 else STANDARD_GRAVITY  # g to restore in the vertical plane
        self.shown_status: str | None = None

    def wire(self, reset: Any) -> None:
        for name, h in self.inputs.items():
            h.on_update(partial(self.on_field, name, h))
        self.plane.on_update(self.on_plane)
        reset.on_click(lambda _: self.reset())

    def on_field(self, name: str, h: Any, event: Any) -> None:
        if event.client is None or self.session.state.arm.rpr is None:
            return
        try:
            # Read, change and set in one step: another field's callback may run now.
            new = self.session.update_params(_from_widget=True, **{name: h.value}).params
        except (ValueError, TypeError) as e:
            kept = getattr(self.session.state.params, name)
            self.msg.content = _error_html(f"{e}; kept {name} = {kept:g}", name)
            h.value = kept  # put the previous value back
            return
        self.msg.content = ""
        if name == "g" and new.g > 0:
            self.last_g = new.g

    def on_plane(self, event: Any) -> None:
        if event.client is None or self.session.state.arm.rpr is None:
            return
        old = self.session.state.params
        horizontal = self.plane.value == PLANES[1]
        if horizontal == old.horizontal:
            return
        try:
            if horizontal:
                self.session.update_params(g=0.0)
                self.last_g = old.g
            else:
                self.session.update_params(
                    g=self.last_g if self.last_g > 0 else STANDARD_GRAVITY)
        except ValueError as e:  # the arm stopped being the seed's meanwhile
            self.msg.content = _error_html(str(e), "plane")

    def reset(self) -> None:
        """Back to the seed's parameters; a click that reaches a hidden button (the arm is
        not the seed's) changes nothing and says why."""
        try:
            self.session.set_params(RPRParams())
        except ValueError as e:
            self.msg.content = _error_html(str(e), "reset")
            return
        self.msg.content = ""

    def show_kind(self, rpr: bool) -> None:
        """The seed's RPR's fields for the seed's arm only."""
        for h in (self.plane, self.status, *self.inputs.values(), self.reset_button):
            if h is not None:
                h.visible = rpr

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        arm = snap.state.arm
        if self.arm_fields is not None and self.arm_fields.render(arm, pushed):
            self.show_kind(arm.rpr is not None)
            pushed = pushed | {"params"}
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
        arm_fields = _ArmFields(session, gui)
        plane = gui.add_dropdown("Plane of motion", PLANES,
                                 initial_value=PLANES[1 if p.horizontal else 0])
        status = gui.add_html("")
        msg = gui.add_html("")
        inputs = _add_field_inputs(gui, p)
        reset = gui.add_button("Default parameters")
    session.register_panel("params", folder)
    panel = _ParamsPanel(session, plane, status, msg, inputs)
    panel.arm_fields = arm_fields
    panel.reset_button = reset
    if session.state.arm.rpr is None:
        panel.show_kind(False)
    arm_fields.wire()
    panel.wire(reset)
    session.on_render(panel.render)
