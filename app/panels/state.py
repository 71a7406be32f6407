"""State panel: sliders for q, q̇, q̈ (q2 within its stroke), typed values, reset, view toggles.

A refused value's message goes into HTML escaped: it quotes (an excerpt of) what was typed.
"""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any

from app.format import parse_number
from app.snapshot import Snapshot
from app.style import GRID_CELL
from app.viser_compat import set_slider_marks
from rpr_core.lab_state import LabState

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["JOINT_LABELS", "MAX_JOINTS", "build", "joint_label", "joint_range", "parse_numbers",
           "parse_triple"]

DOT, DDOT = "\u0307", "\u0308"
SUB = "₁₂₃₄"
MAX_JOINTS = 4  # an rpr_core.Arm has 1-4 joints: a row of sliders each, the unused ones hidden
GROUPS = ("q", "qd", "qdd")
_ACCENT = {"q": "", "qd": DOT, "qdd": DDOT}
_UNITS = {"R": ("rad", "rad/s", "rad/s²"), "P": ("m", "m/s", "m/s²")}
# (group, joint type) -> (min, max, step) of the velocity and acceleration sliders
_RATE_RANGES = {("qd", "R"): (-5.0, 5.0, 0.05), ("qd", "P"): (-2.0, 2.0, 0.02),
                ("qdd", "R"): (-20.0, 20.0, 0.1), ("qdd", "P"): (-5.0, 5.0, 0.05)}
Q2_STEP = 0.005  # the step of a prismatic joint's slider [m]


def joint_label(group: str, i: int, kind: str) -> tuple[str, str]:
    """(label, unit) of joint i's (from 0) q, q̇ or q̈ for a joint of type ``kind`` ("R"/"P").

    >>> joint_label("qd", 1, "P")
    ('q̇₂', 'm/s')
    """
    return f"q{_ACCENT[group]}{SUB[i]}", _UNITS[kind][GROUPS.index(group)]


def arm_scale(arm: Any) -> float:
    """A length of the arm's size [m]: the sum of its DH lengths |a_i| + |d_i|, at least 0.5;
    an unlimited prismatic joint's slider spans ± this."""
    return max(0.5, float(sum(abs(j.a) + abs(j.d) for j in arm.joints)))


def joint_range(group: str, i: int, arm: Any) -> tuple[float, float, float]:
    """(min, max, step) of joint i's slider of ``group``: a revolute q within ±π, a prismatic q
    within its stroke (or ± ``arm_scale`` when it has none); rates by the joint's type."""
    kind = arm.types[i]
    if group != "q":
        return _RATE_RANGES[(group, kind)]
    if kind == "R":
        return (-math.pi, math.pi, 0.01)
    lim = arm.limits[i] if arm.limits else None
    if lim is None:
        r = round(arm_scale(arm), 2)
        return (-r, r, Q2_STEP)
    return (float(lim[0]), float(lim[1]), Q2_STEP)


# The seed's RPR's sliders, (group, index) -> (label, unit) and (min, max, step); q2's range is
# its stroke.
JOINT_LABELS = {(g, i): joint_label(g, i, "RPR"[i]) for g in GROUPS for i in range(3)}
RANGES = {(g, i): _RATE_RANGES[(g, "RPR"[i])] if g != "q" else (-math.pi, math.pi, 0.01)
          for g in GROUPS for i in range(3) if (g, i) != ("q", 1)}
VIEW_TOGGLES = (
    ("show_frames", "DH frames 1-3"),
    ("show_forces", "Forces f_i"),
    ("show_moments", "Moments τ_i"),
    ("show_gravity", "Gravity arrow"),
    ("show_velocities", "COM velocities"),
    ("show_accelerations", "COM accelerations"),
    ("show_trace", "End-effector trace"),
    ("show_grid", f"Graph paper ({GRID_CELL * 100:g} cm)"),
)


def parse_numbers(text: str, n: int) -> tuple[float, ...]:
    """n numbers typed by a student (commas and/or spaces); ``parse_triple`` for n = 3.

    >>> parse_numbers("0.5 -1", 2)
    (0.5, -1.0)
    """
    parts = [p for p in re.split(r"[,\s;]+", text.strip().strip("()[]")) if p]
    if len(parts) != n:
        raise ValueError(f"type {n} number{'s' if n != 1 else ''} separated by commas "
                         f"(got {len(parts)})")
    return tuple(parse_number(p) for p in parts)


def parse_triple(text: str) -> tuple[float, float, float]:
    """Three numbers typed by a student: ``"0.5, 0.1, -0.3"`` (commas and/or spaces).

    >>> parse_triple("0.5, 0.1 -3e-1")
    (0.5, 0.1, -0.3)
    >>> parse_triple("1, 2")
    Traceback (most recent call last):
    ...
    ValueError: type 3 numbers separated by commas (got 2)
    >>> parse_triple("1, 2, 1" + "0" * 400)  # no int is too large: float() gives inf
    Traceback (most recent call last):
    ...
    ValueError: '10000000000000000000000000000000000000… (403 characters) is not a finite number
    """
    a, b, c = parse_numbers(text, 3)
    return (a, b, c)


def _fmt_triple(v: tuple[float, ...]) -> str:
    return ", ".join(f"{x:.6g}" for x in v)


def _msg_html(text: str) -> str:
    return f'<div class="rpr"><div class="msg">{html.escape(text)}</div></div>'


def _stroke_marks(lo: float, hi: float) -> tuple[tuple[float, str], ...]:
    return ((lo, f"{lo:g}"), (hi, f"{hi:g}"))


def _slider_props(st: Any, group: str, i: int) -> dict[str, Any]:
    """Label, range, marks, hint and visibility of joint i's slider of ``group`` for the arm of
    ``st``: the seed's RPR's q₂ spans its stroke, q₁ and q₃ ±π."""
    arm = st.arm
    if i >= arm.n:
        return {"visible": False}
    label, unit = joint_label(group, i, arm.types[i])
    lo, hi, step = joint_range(group, i, arm)
    if group == "q" and arm.types[i] == "R":
        marks: Any = ((lo, "−π"), (0.0, "0"), (hi, "π"))
    else:
        marks = _stroke_marks(lo, hi)
    return {"label": f"{label} [{unit}]", "min": lo, "max": hi, "step": step, "marks": marks,
            "hint": f"{label} in {unit}; arrow keys step by {step:g}", "visible": True}


def _add_slider(gui: Any, st: Any, group: str, i: int) -> Any:
    """The slider of one joint's q, q̇ or q̈ (hidden beyond the arm's joints)."""
    props = _slider_props(st, group, i)
    if not props["visible"]:  # a row for a 4-joint arm, shown when one is chosen
        label, unit = joint_label(group, i, "R")
        return gui.add_slider(f"{label} [{unit}]", min=-1.0, max=1.0, step=0.01,
                              initial_value=0.0, visible=False)
    lo, hi = props["min"], props["max"]
    value = min(max(getattr(st, group)[i], lo), hi)
    return gui.add_slider(props["label"], min=lo, max=hi, step=props["step"],
                          initial_value=value, marks=props["marks"], hint=props["hint"])


def _add_sliders(gui: Any, st: Any) -> dict[tuple[str, int], Any]:
    """A slider per joint: q₁ q₂ q₃ (q₄), then q̇, then q̈."""
    return {(group, i): _add_slider(gui, st, group, i)
            for group in GROUPS for i in range(MAX_JOINTS)}


def _typed_hints(arm: Any) -> dict[str, str]:
    """The hint of each typed input: the seed's RPR's as before, else the joints and units."""
    if arm.rpr is not None:
        return {"q": "q1 [rad], q2 [m], q3 [rad], separated by commas; Enter",
                "qd": "q̇1, q̇2, q̇3; Enter", "qdd": "q̈1, q̈2, q̈3; Enter"}
    return {group: ", ".join(f"{label} [{unit}]" for label, unit in
                             (joint_label(group, i, k) for i, k in enumerate(arm.types)))
            + (", separated by commas; Enter" if group == "q" else "; Enter")
            for group in GROUPS}


def _reset_hint(arm: Any) -> str:
    if arm.rpr is not None:
        return "q = q̇ = q̈ = 0 (q2 into the stroke)"
    return "q = q̇ = q̈ = 0 (each prismatic joint into its stroke)"


def _add_typed_inputs(gui: Any, st: Any) -> dict[str, Any]:
    """A text input per group for the arm's n typed numbers."""
    hints = _typed_hints(st.arm)
    return {
        "q": gui.add_text("Type q", _fmt_triple(st.q), hint=hints["q"]),
        "qd": gui.add_text("Type q̇", _fmt_triple(st.qd), hint=hints["qd"]),
        "qdd": gui.add_text("Type q̈", _fmt_triple(st.qdd), hint=hints["qdd"]),
    }


@dataclass(frozen=True)
class _ViewControls:
    """The "Show in 3D" folder: what the scene draws, presentation size, theme."""

    toggles: dict[str, Any]
    presentation: Any
    theme: Any


def _add_view_controls(gui: Any, view: dict[str, Any]) -> _ViewControls:
    toggles = {key: gui.add_checkbox(label, bool(view[key])) for key, label in VIEW_TOGGLES}
    presentation = gui.add_checkbox("Presentation (large)", bool(view["presentation"]))
    theme = gui.add_dropdown("Theme", ("light", "dark"), initial_value=view["theme"])
    return _ViewControls(toggles, presentation, theme)


class _StatePanel:
    """The callbacks and the display update of the State folder."""

    def __init__(self, session: Session, sliders: dict[tuple[str, int], Any],
                 typed: dict[str, Any], msg: Any, view: _ViewControls) -> None:
        self.session = session
        self.sliders = sliders
        self.typed = typed
        self.msg = msg
        self.view = view
        st = session.state
        # What each typed input last showed or sent: it is rewritten only when the state
        # changed elsewhere, never while being typed.
        self.typed_last = {"q": st.q, "qd": st.qd, "qdd": st.qdd}
        self.shown_arm = st.arm  # the arm whose joints the sliders show

    def wire(self, reset: Any, view_btn: Any) -> None:
        self.reset_button = reset
        for (group, i), h in self.sliders.items():
            h.on_update(partial(self.on_slider, group, i, h))
        for group, th in self.typed.items():
            th.on_update(partial(self.on_typed, group, th))
        reset.on_click(lambda _: self.reset_state())
        view_btn.on_click(lambda _: self.reset_view())
        for key, cb in self.view.toggles.items():
            cb.on_update(partial(self.on_toggle, key, cb))
        self.view.presentation.on_update(self.on_presentation)
        self.view.theme.on_update(self.on_theme)

    def on_slider(self, group: str, i: int, h: Any, event: Any) -> None:
        if event.client is None:  # our own assignment from the update thread
            return
        try:
            self.session.set_component(group, i, float(h.value), _from_widget=True)
            self.msg.content = ""
        except ValueError as e:
            self.msg.content = _msg_html(str(e))

    def on_typed(self, group: str, h: Any, event: Any) -> None:
        if event.client is None:
            return
        try:
            vals = parse_numbers(h.value, self.session.state.arm.n)
            prev = self.typed_last[group]
            self.typed_last[group] = vals  # do not rewrite the text being typed
            try:
                kw: dict[str, Any] = {group: vals}
                self.session.set_state(**kw)  # the sliders follow
            except ValueError:
                self.typed_last[group] = prev
                raise
            self.msg.content = ""
        except ValueError as e:
            name = {"q": "q", "qd": "q̇", "qdd": "q̈"}[group]
            self.msg.content = _msg_html(f"{name}: {e}; the previous value is kept")

    def reset_state(self) -> None:
        """q = 0 with each stroke's value nearest 0 (the arm's home pose), q̇ = q̈ = 0."""
        arm = self.session.state.arm
        zeros = (0.0,) * arm.n
        self.session.set_state(q=LabState(arm=arm).q, qd=zeros, qdd=zeros)
        self.msg.content = ""

    def reset_view(self) -> None:
        if self.session.scene is not None:
            self.session.scene.reset_camera()

    def on_toggle(self, key: str, cb: Any, event: Any) -> None:
        if event.client is not None:
            self.session.set_view(_from_widget=True, **{key: bool(cb.value)})

    def on_presentation(self, event: Any) -> None:
        if event.client is not None:
            self.session.set_view(_from_widget=True,
                                  presentation=bool(self.view.presentation.value))

    def on_theme(self, event: Any) -> None:
        theme = self.view.theme
        if event.client is not None and theme.value in ("light", "dark"):
            self.session.set_view(_from_widget=True, theme=str(theme.value))

    def follow_arm(self, st: Any) -> bool:
        """Give the sliders the arm's joints (labels, units, ranges, strokes; rows beyond its
        joints hidden) and the typed inputs its hints; True when anything changed."""
        old, arm = self.shown_arm, st.arm
        if arm == old:
            return False
        self.shown_arm = arm
        for (group, i), h in self.sliders.items():
            before = _slider_props(LabState(arm=old), group, i)
            for key, value in _slider_props(st, group, i).items():
                if before.get(key) == value:
                    continue
                if key == "marks":  # not a public prop of viser's slider handle
                    set_slider_marks(h, value)
                else:
                    setattr(h, key, value)
        if arm.types != old.types or (arm.rpr is None) != (old.rpr is None):
            for group, hint in _typed_hints(arm).items():
                self.typed[group].hint = hint
            if getattr(self, "reset_button", None) is not None:
                self.reset_button.hint = _reset_hint(arm)
        return True

    def show_sliders(self, s: Any, pushed: frozenset[str]) -> None:
        for group in GROUPS:
            if group in pushed:
                vals = getattr(s, group)
                for i in range(len(vals)):
                    h = self.sliders[(group, i)]
                    v = min(max(vals[i], h.min), h.max)
                    if h.value != v:
                        h.value = v

    def show_typed(self, s: Any) -> None:
        for group, th in self.typed.items():
            vals = getattr(s, group)
            if vals != self.typed_last[group]:  # changed elsewhere: show it (never while typing)
                self.typed_last[group] = vals
                th.value = _fmt_triple(vals)

    def show_view(self, view: dict[str, Any]) -> None:
        for key, cb in self.view.toggles.items():
            if cb.value != bool(view[key]):
                cb.value = bool(view[key])
        if self.view.presentation.value != bool(view["presentation"]):
            self.view.presentation.value = bool(view["presentation"])
        if self.view.theme.value != view["theme"]:
            self.view.theme.value = view["theme"]

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        s = snap.state
        if self.follow_arm(s):
            pushed = pushed | {"q", "qd", "qdd"}
        self.show_sliders(s, pushed)
        self.show_typed(s)
        if "view" in pushed:
            self.show_view(s.view)


def build(session: Session) -> None:
    gui = session.client.gui
    st = session.state
    with gui.add_folder("State  q, q̇, q̈") as folder:
        sliders = _add_sliders(gui, st)
        typed = _add_typed_inputs(gui, st)
        msg = gui.add_html("")
        reset = gui.add_button("Reset state to rest", hint=_reset_hint(st.arm))
        view_btn = gui.add_button("Reset view", hint="Face-on camera, as in the book")
        with gui.add_folder("Show in 3D", expand_by_default=False):
            view = _add_view_controls(gui, st.view)
    session.register_panel("state", folder)
    panel = _StatePanel(session, sliders, typed, msg, view)
    panel.wire(reset, view_btn)
    session.on_render(panel.render)
