"""The 3D view in words: the text alternative a screen reader announces (WCAG 1.1.1).

``describe_arm`` is a pure function of a display ``Snapshot``: the joint values, where each link
points on screen (frame 0 face-on: x0 to the right, y0 up, as in the seed's figure) and the
largest Newton-Euler force and moment. ``ArmDescription`` puts it in a polite live region at the
top of the control panel (outside every folder, so a collapsed folder never hides it) and updates
it at most ``MAX_RATE`` times a second, not on every frame.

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
from app.style import LINK_COLOR_NAMES

if TYPE_CHECKING:
    from app.snapshot import Snapshot
    from app.tab import Tab

__all__ = ["MAX_RATE", "ArmDescription", "compass", "describe_arm", "link_directions"]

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
