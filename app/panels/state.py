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

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["JOINT_LABELS", "build", "parse_triple"]

DOT, DDOT = "\u0307", "\u0308"
SUB = "₁₂₃"
# (group, index) -> (label, unit)
JOINT_LABELS = {
    ("q", 0): (f"q{SUB[0]}", "rad"), ("q", 1): (f"q{SUB[1]}", "m"), ("q", 2): (f"q{SUB[2]}", "rad"),
    ("qd", 0): (f"q{DOT}{SUB[0]}", "rad/s"), ("qd", 1): (f"q{DOT}{SUB[1]}", "m/s"),
    ("qd", 2): (f"q{DOT}{SUB[2]}", "rad/s"),
    ("qdd", 0): (f"q{DDOT}{SUB[0]}", "rad/s²"), ("qdd", 1): (f"q{DDOT}{SUB[1]}", "m/s²"),
    ("qdd", 2): (f"q{DDOT}{SUB[2]}", "rad/s²"),
}
# (group, index) -> (min, max, step); q2's range is the stroke.
RANGES = {
    ("q", 0): (-math.pi, math.pi, 0.01), ("q", 2): (-math.pi, math.pi, 0.01),
    ("qd", 0): (-5.0, 5.0, 0.05), ("qd", 1): (-2.0, 2.0, 0.02), ("qd", 2): (-5.0, 5.0, 0.05),
    ("qdd", 0): (-20.0, 20.0, 0.1), ("qdd", 1): (-5.0, 5.0, 0.05), ("qdd", 2): (-20.0, 20.0, 0.1),
}
Q2_STEP = 0.005
GROUPS = ("q", "qd", "qdd")
VIEW_TOGGLES = (
    ("show_frames", "DH frames 1-3"),
    ("show_forces", "Forces f_i"),
    ("show_moments", "Moments τ_i"),
    ("show_gravity", "Gravity arrow"),
    ("show_velocities", "COM velocities"),
    ("show_accelerations", "COM accelerations"),
    ("show_trace", "End-effector trace"),
)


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
    parts = [p for p in re.split(r"[,\s;]+", text.strip().strip("()[]")) if p]
    if len(parts) != 3:
        raise ValueError(f"type 3 numbers separated by commas (got {len(parts)})")
    a, b, c = (parse_number(p) for p in parts)
    return (a, b, c)


def _fmt_triple(v: tuple[float, float, float]) -> str:
    return ", ".join(f"{x:.6g}" for x in v)


def _msg_html(text: str) -> str:
    return f'<div class="rpr"><div class="msg">{html.escape(text)}</div></div>'


def _stroke_marks(lo: float, hi: float) -> tuple[tuple[float, str], ...]:
    return ((lo, f"{lo:g}"), (hi, f"{hi:g}"))


def _add_slider(gui: Any, st: Any, group: str, i: int) -> Any:
    """The slider of one joint's q, q̇ or q̈; q₂'s range is the stroke, q₁'s and q₃'s ±π."""
    label, unit = JOINT_LABELS[(group, i)]
    if (group, i) == ("q", 1):
        lo, hi, step = st.params.q2_min, st.params.q2_max, Q2_STEP
    else:
        lo, hi, step = RANGES[(group, i)]
    value = min(max(getattr(st, group)[i], lo), hi)
    if group == "q" and i != 1:
        marks: Any = ((lo, "−π"), (0.0, "0"), (hi, "π"))
    else:
        marks = _stroke_marks(lo, hi)
    return gui.add_slider(f"{label} [{unit}]", min=lo, max=hi, step=step, initial_value=value,
                          marks=marks, hint=f"{label} in {unit}; arrow keys step by {step:g}")


def _add_sliders(gui: Any, st: Any) -> dict[tuple[str, int], Any]:
    """Nine sliders: q₁ q₂ q₃, then q̇, then q̈."""
    return {(group, i): _add_slider(gui, st, group, i)
            for group in GROUPS for i in range(3)}


def _add_typed_inputs(gui: Any, st: Any) -> dict[str, Any]:
    """A text input per group for three typed numbers."""
    return {
        "q": gui.add_text("Type q", _fmt_triple(st.q),
                          hint="q1 [rad], q2 [m], q3 [rad], separated by commas; Enter"),
        "qd": gui.add_text("Type q̇", _fmt_triple(st.qd), hint="q̇1, q̇2, q̇3; Enter"),
        "qdd": gui.add_text("Type q̈", _fmt_triple(st.qdd), hint="q̈1, q̈2, q̈3; Enter"),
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
        self.stroke = [st.params.q2_min, st.params.q2_max]

    def wire(self, reset: Any, view_btn: Any) -> None:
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
            vals = parse_triple(h.value)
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
        params = self.session.state.params
        q2 = min(max(0.0, params.q2_min), params.q2_max)
        self.session.set_state(q=(0.0, q2, 0.0), qd=(0.0, 0.0, 0.0), qdd=(0.0, 0.0, 0.0))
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

    def follow_stroke(self, prm: Any) -> bool:
        """Give the q₂ slider the arm's stroke; True when it changed."""
        if [prm.q2_min, prm.q2_max] == self.stroke:
            return False
        self.stroke[:] = [prm.q2_min, prm.q2_max]
        q2 = self.sliders[("q", 1)]
        q2.min = prm.q2_min
        q2.max = prm.q2_max
        q2.marks = _stroke_marks(prm.q2_min, prm.q2_max)
        return True

    def show_sliders(self, s: Any, pushed: frozenset[str]) -> None:
        for group in GROUPS:
            if group in pushed:
                vals = getattr(s, group)
                for i in range(3):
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
        if self.follow_stroke(s.params):
            pushed = pushed | {"q"}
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
        reset = gui.add_button("Reset state to rest", hint="q = q̇ = q̈ = 0 (q2 into the stroke)")
        view_btn = gui.add_button("Reset view", hint="Face-on camera, as in the book")
        with gui.add_folder("Show in 3D", expand_by_default=False):
            view = _add_view_controls(gui, st.view)
    session.register_panel("state", folder)
    panel = _StatePanel(session, sliders, typed, msg, view)
    panel.wire(reset, view_btn)
    session.on_render(panel.render)
