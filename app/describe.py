"""The 3D view in words: the text alternative a screen reader announces (WCAG 1.1.1).

``describe_arm`` is a pure function of a display ``Snapshot``: the joint values, where each link
points on screen (frame 0 face-on: x0 to the right, y0 up, as in the seed's figure) and the
largest Newton-Euler force and moment. Any arm is described (``describe_chain``): each joint's
value in its unit (degrees and radians for a revolute joint, metres for a prismatic one), where
each link points (on screen for a planar arm; along the axes of frame 0, and up or down against
gravity, for one that leaves the plane) and how long it is. ``ArmDescription`` puts it in a
polite live region at the top of the control panel (outside every folder, so a collapsed folder
never hides it) and updates it at most ``MAX_RATE`` times a second, not on every frame.

Examples
--------
>>> from app.snapshot import compute_snapshot
>>> from rpr_core.lab_state import LabState
>>> text = describe_arm(compute_snapshot(LabState(q=(0.5235987755982988, 0.2, 0.0))))
>>> for part in text.split(". ")[1].split(", "):
...     print(part)
Link 1 (blue) points up-right at 30°
link 2 (orange) slides 0.2000 m out of it
link 3 (green) points up-right at 30°
"""

from __future__ import annotations

import html
import math
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from app.format import MINUS, fmt
from app.geometry import chain_geometry, is_planar
from app.style import ARM_LINK_COLOR_NAMES, LINK_COLOR_NAMES

if TYPE_CHECKING:
    from app.snapshot import Snapshot
    from app.tab import Tab

__all__ = ["MAX_RATE", "ArmDescription", "compass", "describe_arm", "describe_chain",
           "link_directions", "spatial_direction"]

MAX_RATE = 2.0  # live-region updates per second at most (a screen reader reads each one)
_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
# Screen directions, one per 45° sector centred on it, counter-clockwise from x0 (right).
_COMPASS = ("right", "up-right", "up", "up-left", "left", "down-left", "down", "down-right")


def compass(angle_deg: float) -> str:
    """The screen direction of an angle from x0, counter-clockwise [deg].

    >>> compass(30.0), compass(90.0), compass(-100.0), compass(180.0)
    ('up-right', 'up', 'down', 'left')
    """
    return _COMPASS[int(math.floor((angle_deg % 360.0 + 22.5) / 45.0)) % 8]


def _angle(deg: float) -> str:
    """An angle in (−180°, 180°], whole degrees, with a real minus sign."""
    a = (deg + 180.0) % 360.0 - 180.0
    if a <= -180.0 + 1e-9:
        a = 180.0
    r = round(a)
    return (MINUS if r < 0 else "") + f"{abs(r):.0f}°"


def link_directions(q: np.ndarray) -> tuple[float, float, float]:
    """Direction of each link in frame 0 [deg from x0, counter-clockwise], shape (3,).

    Links 1 and 2 lie along the slider axis at angle q1; link 3 at q1 + q3 (app.geometry).
    """
    q1, _q2, q3 = (float(v) for v in q)
    d1 = math.degrees(q1)
    return d1, d1, math.degrees(q1 + q3)


def describe_arm(snap: Snapshot) -> str:
    """The arm at ``snap`` in three sentences: joints, links, largest force and moment.

    Parameters
    ----------
    snap : Snapshot
        The display snapshot (``app.snapshot.compute_snapshot``).

    Returns
    -------
    str
        Plain text (not HTML), e.g. ``"Joints: q₁ = 30° (+0.5236 rad), q₂ = +0.2000 m,
        q₃ = 0° (+0.000 rad). Link 1 (blue) points up-right at 30°, ... Largest force: f₂ on
        link 2 (orange), 12.34 N; largest moment: τ₁ on link 1 (blue), 5.678 N·m."``
    """
    if snap.arm.rpr is None:
        return describe_chain(snap)
    q = np.asarray(snap.state.q, dtype=float)
    q1, q2, q3 = (float(v) for v in q)
    joints = (f"Joints: q₁ = {_angle(math.degrees(q1))} ({fmt(q1)} rad), q₂ = {fmt(q2)} m, "
              f"q₃ = {_angle(math.degrees(q3))} ({fmt(q3)} rad).")
    d1, _d2, d3 = link_directions(q)
    name = [f"link {i + 1} ({LINK_COLOR_NAMES[i]})" for i in range(3)]
    links = (f"{name[0].capitalize()} points {compass(d1)} at {_angle(d1)}, "
             f"{name[1]} slides {fmt(q2, signed=False)} m out of it, "
             f"{name[2]} points {compass(d3)} at {_angle(d3)}.")
    f = np.linalg.norm(np.asarray(snap.ne.f_world, dtype=float), axis=1)  # [N]
    t = np.linalg.norm(np.asarray(snap.ne.tau_world, dtype=float), axis=1)  # [N·m]
    i, j = int(np.argmax(f)), int(np.argmax(t))
    loads = (f"Largest force: f{str(i + 1).translate(_SUB)} on {name[i]}, "
             f"{fmt(float(f[i]), signed=False)} N; largest moment: "
             f"τ{str(j + 1).translate(_SUB)} on {name[j]}, {fmt(float(t[j]), signed=False)} N·m.")
    if snap.state.params.g == 0:
        loads += " Gravity is off (horizontal plane)."
    return f"{joints} {links} {loads}"


def spatial_direction(v: np.ndarray, up: np.ndarray | None = None) -> str:
    """Where a direction of frame 0 points, in words: the axes of frame 0 it mostly runs
    along (each component over sin 22.5° of its length), then "up" or "down" when ``up`` (a
    unit vector against gravity) is given and the direction is within 60° of it.

    >>> spatial_direction(np.array([1.0, 0.0, -1.0]))
    'along +x₀ −z₀'
    >>> spatial_direction(np.array([0.0, 0.1, 1.0]), np.array([0.0, 0.0, 1.0]))
    'along +z₀ (up)'
    """
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        return "nowhere (no length)"
    u = v / n
    axes = [("+" if u[k] > 0 else MINUS) + "xyz"[k] + "₀" for k in range(3)
            if abs(u[k]) > math.sin(math.radians(22.5))]
    text = "along " + " ".join(axes)
    if up is not None and abs(float(u @ up)) > 0.5:
        text += " (up)" if float(u @ up) > 0 else " (down)"
    return text


def _joint_text(i: int, kind: str, value: float) -> str:
    sym = f"q{str(i + 1).translate(_SUB)}"
    if kind == "P":
        return f"{sym} = {fmt(value)} m"
    return f"{sym} = {_angle(math.degrees(value))} ({fmt(value)} rad)"


def describe_chain(snap: Snapshot) -> str:
    """Any arm at ``snap`` (``describe_arm`` of an arm other than the seed's) in three
    sentences: joints, links, largest force and moment.

    A link is described by the direction from the origin of frame i−1 to that of frame i
    (its DH offsets d and a together) and that distance; a link of no length (a joint on top
    of the next) says so.
    """
    arm = snap.arm
    q = np.asarray(snap.state.q, dtype=float)
    joints = "Joints: " + ", ".join(_joint_text(i, j.type, float(q[i]))
                                    for i, j in enumerate(arm.joints)) + "."
    c = chain_geometry(arm, q, com=np.asarray(snap.com))
    planar = is_planar(arm)
    g = np.asarray(arm.gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else None
    name = [f"link {i + 1} ({ARM_LINK_COLOR_NAMES[i]})" for i in range(arm.n)]
    parts = []
    for i in range(arm.n):
        v = c.origins[i + 1] - c.origins[i]
        length = float(np.linalg.norm(v))
        if length < 1e-9:
            where = "has no length here"
        elif planar:
            deg = math.degrees(math.atan2(v[1], v[0]))
            where = f"points {compass(deg)} at {_angle(deg)}, {fmt(length, signed=False)} m"
        else:
            where = f"points {spatial_direction(v, up)}, {fmt(length, signed=False)} m"
        parts.append(f"{name[i]} {where}")
    links = parts[0][0].upper() + ", ".join(parts)[1:] + "."
    loads = _loads(snap, name)
    if up is None:
        loads += " Gravity is off."
    return f"{joints} {links} {loads}"


def _loads(snap: Snapshot, name: list[str]) -> str:
    f = np.linalg.norm(np.asarray(snap.ne.f_world, dtype=float), axis=1)  # [N]
    t = np.linalg.norm(np.asarray(snap.ne.tau_world, dtype=float), axis=1)  # [N·m]
    i, j = int(np.argmax(f)), int(np.argmax(t))
    return (f"Largest force: f{str(i + 1).translate(_SUB)} on {name[i]}, "
            f"{fmt(float(f[i]), signed=False)} N; largest moment: "
            f"τ{str(j + 1).translate(_SUB)} on {name[j]}, {fmt(float(t[j]), signed=False)} N·m.")


class ArmDescription:
    """The live region: ``describe_arm`` of the latest snapshot, at most ``MAX_RATE`` Hz.

    Runs in the session's update thread (``Session.on_render``); when an update comes sooner than
    ``1 / MAX_RATE`` after the last one, a timer asks the session for one more display update
    once that time has passed, so the region always ends on the state shown.
    """

    def __init__(self, session: Tab) -> None:
        self.session = session
        self.text = ""
        self._sent_at = -math.inf
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()
        # aria-live on this element for readers of the HTML; the page script (app.theme
        # A11Y_SCRIPT) moves it to the container viser keeps across content updates.
        self.handle = session.client.gui.add_html(self._html("The arm is loading."),
                                                  order=-1e8)
        session.on_render(self.render)

    @staticmethod
    def _html(text: str) -> str:
        return ('<div class="rpr-describe rpr-sr-only" aria-live="polite" aria-atomic="true">'
                f"<span>The arm now:</span> {html.escape(text)}</div>")

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        del pushed
        text = describe_arm(snap)
        if text == self.text:
            return
        now = time.monotonic()
        wait = self._sent_at + 1.0 / MAX_RATE - now
        if wait > 0:
            with self._lock:
                if self._timer is None:
                    self._timer = threading.Timer(wait, self._again)
                    self._timer.daemon = True
                    self._timer.start()
            return
        self.text = text
        self._sent_at = now
        self.handle.content = self._html(text)

    def _again(self) -> None:
        with self._lock:
            self._timer = None
        self.session.refresh()


def build(session: Tab) -> ArmDescription:
    """Add the arm's live description to ``session``'s control panel."""
    return ArmDescription(session)
