"""State panel: sliders for q, q̇, q̈ (q2 within its stroke), typed values, reset, view toggles.

A refused value's message goes into HTML escaped: it quotes (an excerpt of) what was typed.
"""

from __future__ import annotations

import html
import math
import re
from typing import TYPE_CHECKING, Any

from app.snapshot import Snapshot
from rpr_core._excerpt import excerpt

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
    out = []
    for p in parts:
        try:
            v = float(p.replace("−", "-"))
        except ValueError:
            raise ValueError(f"{excerpt(p)} is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"{excerpt(p)} is not a finite number")
        out.append(v)
    return (out[0], out[1], out[2])


def _fmt_triple(v: tuple[float, float, float]) -> str:
    return ", ".join(f"{x:.6g}" for x in v)


def build(session: Session) -> None:
    gui = session.client.gui
    st = session.state
    p = st.params
    sliders: dict[tuple[str, int], Any] = {}
    with gui.add_folder("State  q, q̇, q̈") as folder:
        for group in ("q", "qd", "qdd"):
            for i in range(3):
                label, unit = JOINT_LABELS[(group, i)]
                if (group, i) == ("q", 1):
                    lo, hi, step = p.q2_min, p.q2_max, Q2_STEP
                else:
                    lo, hi, step = RANGES[(group, i)]
                value = min(max(getattr(st, group)[i], lo), hi)
                if group == "q" and i != 1:
                    marks: Any = ((lo, "−π"), (0.0, "0"), (hi, "π"))
                else:
                    marks = ((lo, f"{lo:g}"), (hi, f"{hi:g}"))
                h: Any = gui.add_slider(f"{label} [{unit}]", min=lo, max=hi, step=step,
                                        initial_value=value, marks=marks,
                                        hint=f"{label} in {unit}; arrow keys step by {step:g}")
                sliders[(group, i)] = h

                def _on(event: Any, group: str = group, i: int = i, h: Any = h) -> None:
                    if event.client is None:  # our own assignment from the update thread
                        return
                    try:
                        session.set_component(group, i, float(h.value), _from_widget=True)
                        msg.content = ""
                    except ValueError as e:
                        msg.content = (f'<div class="rpr"><div class="msg">'
                                       f"{html.escape(str(e))}</div></div>")

                h.on_update(_on)
        typed: Any = gui.add_text("Type q", _fmt_triple(st.q),
                             hint="q1 [rad], q2 [m], q3 [rad], separated by commas; Enter")
        typed_qd: Any = gui.add_text("Type q̇", _fmt_triple(st.qd), hint="q̇1, q̇2, q̇3; Enter")
        typed_qdd: Any = gui.add_text("Type q̈", _fmt_triple(st.qdd), hint="q̈1, q̈2, q̈3; Enter")
        msg = gui.add_html("")
        typed_inputs: dict[str, Any] = {"q": typed, "qd": typed_qd, "qdd": typed_qdd}
        typed_last = {"q": st.q, "qd": st.qd, "qdd": st.qdd}
        for group, th in typed_inputs.items():
            def _on_typed(event: Any, group: str = group, h: Any = th) -> None:
                if event.client is None:
                    return
                try:
                    vals = parse_triple(h.value)
                    prev = typed_last[group]
                    typed_last[group] = vals  # do not rewrite the text being typed
                    try:
                        kw: dict[str, Any] = {group: vals}
                        session.set_state(**kw)  # the sliders follow
                    except ValueError:
                        typed_last[group] = prev
                        raise
                    msg.content = ""
                except ValueError as e:
                    name = {"q": "q", "qd": "q̇", "qdd": "q̈"}[group]
                    msg.content = (f'<div class="rpr"><div class="msg">{name}: '
                                   f"{html.escape(str(e))}; the previous value is kept"
                                   "</div></div>")

            th.on_update(_on_typed)
        reset = gui.add_button("Reset state to rest", hint="q = q̇ = q̈ = 0 (q2 into the stroke)")
        view_btn = gui.add_button("Reset view", hint="Face-on camera, as in the book")

        @reset.on_click
        def _(_: Any) -> None:
            params = session.state.params
            q2 = min(max(0.0, params.q2_min), params.q2_max)
            session.set_state(q=(0.0, q2, 0.0), qd=(0.0, 0.0, 0.0), qdd=(0.0, 0.0, 0.0))
            msg.content = ""

        @view_btn.on_click
        def _(_: Any) -> None:
            if session.scene is not None:
                session.scene.reset_camera()

        with gui.add_folder("Show in 3D", expand_by_default=False):
            toggles: dict[str, Any] = {}
            for key, label in VIEW_TOGGLES:
                cb: Any = gui.add_checkbox(label, bool(st.view[key]))
                toggles[key] = cb

                def _on_toggle(event: Any, key: str = key, cb: Any = cb) -> None:
                    if event.client is None:
                        return
                    session.set_view(_from_widget=True, **{key: bool(cb.value)})

                cb.on_update(_on_toggle)
            pres: Any = gui.add_checkbox("Presentation (large)", bool(st.view["presentation"]))
            theme: Any = gui.add_dropdown("Theme", ("light", "dark"),
                                          initial_value=st.view["theme"])

            @pres.on_update
            def _(event: Any) -> None:
                if event.client is not None:
                    session.set_view(_from_widget=True, presentation=bool(pres.value))

            @theme.on_update
            def _(event: Any) -> None:
                if event.client is not None and theme.value in ("light", "dark"):
                    session.set_view(_from_widget=True, theme=str(theme.value))

    session.register_panel("state", folder)
    stroke = [p.q2_min, p.q2_max]

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        s = snap.state
        q2 = sliders[("q", 1)]
        if [s.params.q2_min, s.params.q2_max] != stroke:
            stroke[:] = [s.params.q2_min, s.params.q2_max]
            q2.min = s.params.q2_min
            q2.max = s.params.q2_max
            q2.marks = ((s.params.q2_min, f"{s.params.q2_min:g}"),
                        (s.params.q2_max, f"{s.params.q2_max:g}"))
            pushed = pushed | {"q"}
        for group in ("q", "qd", "qdd"):
            if group in pushed:
                vals = getattr(s, group)
                for i in range(3):
                    h = sliders[(group, i)]
                    v = min(max(vals[i], h.min), h.max)
                    if h.value != v:
                        h.value = v
        for group, th in typed_inputs.items():
            vals = getattr(s, group)
            if vals != typed_last[group]:  # changed elsewhere: show it (never while typing)
                typed_last[group] = vals
                th.value = _fmt_triple(vals)
        if "view" in pushed:
            for key, cb in toggles.items():
                if cb.value != bool(s.view[key]):
                    cb.value = bool(s.view[key])
            if pres.value != bool(s.view["presentation"]):
                pres.value = bool(s.view["presentation"])
            if theme.value != s.view["theme"]:
                theme.value = s.view["theme"]

    session.on_render(render)
