"""The 3D arm of one tab (``client.scene``): built once, then updated by property assignments.

What is drawn, in the seed's frame 0 (x0 right, y0 up, z0 toward the viewer): link 1 as a
sleeve from the base joint, link 2 as the rod sliding out of it (its stroke marked beside the
axis), link 3 on joint 3, the joint axes, each link's centre of mass, base frame 0 and the DH
frames 1-3, gravity, the Newton-Euler forces f_i and moments τ_i with their scales, optional COM
velocities and accelerations, and the end-effector trace of a simulation. What the arrows and
arcs show comes from the drawing model of ``app.drawing`` (which the print figures draw too);
this module is its viser back end. It knows the tab only through the viser client and the
callbacks it is given.

Cheap to draw without a GPU (bench/bench_latency.py --frames): few objects, few instances, few
small triangles. The arm's parts (joint axes, the three links, the discs of the COMs and of the
tool) are instances of one batched cylinder; the thin tubes (arrow shafts, the segments of the
moment arcs and of the stroke's dimension line) of one batched open prism; the arrow heads of a
batched cone; the graph paper, shown on request (``show_grid``), is one object of 50 cm
hairlines. With software rendering (SwiftShader, measured) every instance drawn costs about 25 µs
a frame whatever its size, a glyph of a 3D label as much as a tube (viser draws each glyph as an
instance), and a triangle about 1 µs: hence open tubes of 12 triangles, arcs of as few segments
as their sweep needs, and hidden labels without text. A line as tall as the view costs far more
(every row it crosses): the graph paper's dozen such lines cost about 1.5 ms a frame, a sixth of
a bare viser app's frame, so it is off by default.

The camera frames the arm for the part of the view that viser's control panel leaves free
(``free_view``): the browser reports its viewport size once it is shown and on every resize
(``VIEW_REPORT_HTML``), so a phone, a tablet, a laptop and a projector each get the arm large
and clear of the panel. The labels keep their size in pixels, so on a small view they would
cover each other: the values of the forces and moments move on the screen, by the smallest step
that clears them (``app.label_layout``), for the tab's camera at each update and again after the
student turns the view.
"""

from __future__ import annotations

import html
import math
import threading
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from app.drawing import ArmDrawing, Arrows, arm_drawing, screen_scales
from app.geometry import (
    arc_points,
    arm_reach,
    is_planar,
    link_geometry,
    link_poses,
    quat_z_to,
    unit_cone,
    unit_cylinder,
    view_basis,
    workspace_points,
)
from app.label_layout import Label, label_box, lay_out
from app.legend import Line, legend_band, legend_html, legend_lines
from app.scene_chain import ChainLayer
from app.snapshot import Snapshot
from app.style import (
    ARM_LINK_COLOR_NAMES,
    GRID_CELL,
    LINK_COLOR_NAMES,
    LINK_COLORS,
    VECTOR_COLORS,
)
from rpr_core import Arm, RPRParams
from rpr_core.lab_state import Camera, LabState

__all__ = ["ArmScene", "VIEW_REPORT_HTML", "VIEW_REPORT_LABEL", "content_box", "default_camera",
           "free_view", "parse_view_report", "project", "chain_camera"]

SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
Z_FRONT = 0.05  # arrows and labels sit this far in front of the links [m]
_NO_SHADOW: dict[str, Any] = {"cast_shadow": False, "receive_shadow": False}
# Toon shading (three light bands, no specular): flat colours like the book's figures, and with
# software rendering about 2 ms a frame cheaper than the physically based "standard" material.
_MATERIAL: dict[str, Any] = {**_NO_SHADOW, "material": "toon3"}
GRID_HALF = 3.0  # the graph paper spans ±GRID_HALF in x0 and y0 [m]
FRAME0_LENGTH = 0.22  # axis arrows of frame 0 [m]
LABEL_OUT = 0.09  # moment labels sit this far outside the end of their arc [m]
DH_LENGTH = 0.1  # axis arrows of the DH frames 1-3 [m]
FRAMES_FRONT = np.array([0.0, 0.0, 0.045])  # frames drawn this far toward the viewer, clear
# of the links (whose cylinders would hide their in-plane axes) [m]
ARC_RADIUS = 0.0055  # tube radius of the moment arcs [m]
STROKE_RADIUS = 0.003  # tube radius of the stroke's dimension line [m]
ARC_SEGMENTS = 10  # tube segments of the longest moment arc
# A shorter arc gets fewer: one per ARC_STEP of its sweep, at least one. Each instance costs a
# software rasterizer about as much as a glyph of a label, and a chord of 12° on the largest arc
# (16 cm) strays 0.9 mm from the circle, a pixel at the default zoom.
ARC_STEP = math.radians(12.0)
# Sides of the round shapes: few, as a software rasterizer pays for every small triangle.
CYLINDER_SIDES, HEAD_SIDES = 8, 8  # 10 sides cost 2-3 ms a frame more (software)
# The thin tubes (arrow shafts, moment arcs, the stroke's dimension line) are open prisms of
# TUBE_SIDES sides, 12 triangles where a closed 8-sided cylinder has 32: a few pixels wide, they
# look round all the same, and their ends are hidden in a head, a joint or the next segment.
TUBE_SIDES = 6
AXIS_COLORS = [(220, 40, 40), (30, 160, 60), (40, 80, 220)]  # x, y, z
HIDDEN = 1e-6  # scale of an instance that is not shown (a zero-area mesh draws no pixel), ...
HIDDEN_AT = (0.0, 0.0, -1e5)  # ... put far behind the plane, where viser culls it [m]
PRESENTATION_ARROWS = 1.6  # arrows and lines in presentation mode, × normal
# 3D label sizes: viser draws a label's em at 12 CSS px × font_screen_scale, whatever the zoom.
LABEL_EM_PX = 12.0
PRESENTATION_LABEL_PX = 18.6  # no 3D text under 18 px on a projector
# A hidden label's text is emptied too: viser draws every glyph of every label, a hidden one's as
# zero-area quads, and with software rendering each glyph costs about 25 µs a frame.

# --- where viser 1.1.1 puts its control panel (client/src/App.tsx, ControlPanel/*.tsx) ------
MOBILE_MAX_WIDTH = 576  # [CSS px] ``max-width: 36em``: the panel becomes a bottom sheet
SHEET_MAX_HEIGHT = 0.6  # the sheet's ``maxHeight: 60%`` of the view; full width (app.theme)
PANEL_WIDTH = 384  # [CSS px] the floating panel, ``control_width="large"`` (24 em of 16 px)
PRESENTATION_PANEL_WIDTH = 576  # [CSS px] set by app.theme in presentation mode (1.5 ×)
PANEL_MARGIN = 15  # [CSS px] between the floating panel and the view's right edge
PANEL_GAP = 10  # [CSS px] kept clear left of the panel
ASSUMED_VIEW = (1366, 768)  # [CSS px] until the browser says otherwise: a laptop
FOV_DEG = 75.0  # viser's vertical field of view
FILL = 0.9  # share of the free view's width or height that the framed content fills
CENTRE_STEP = 0.6  # chain_camera's damping of each step toward the free view's centre
# The camera stays at least this far from what it looks at [m]: an arm a few ulps long (a
# client may type 5e-324 m) would otherwise put it on its look-at point, which viser refuses.
MIN_DISTANCE = 1e-6


def gravity_anchor(params: RPRParams | Arm) -> np.ndarray:
    """Tail of the gravity arrow, up and left of the base [m] (left of the whole workspace,
    as the view shows it, for an arm other than the seed's)."""
    r = arm_reach(params)
    if _is_chain(params):
        right, up, _ = view_basis(params)  # type: ignore[arg-type]
        return -(0.8 if _is_spatial(params) else 1.05) * r * right + 0.55 * r * up
    return np.array([-0.42 * r, 0.4 * r, 0.0])


def content_box(params: RPRParams | Arm) -> tuple[float, float, float, float]:
    """What the default camera shows, in frame 0 [m]: (x_min, y_min, x_max, y_max).

    The arm stretched out along x0 (q = 0, as in the book's figure) with its force arrows,
    moment arcs and their labels, and the gravity arrow left of the base (the legend has its own
    band below, ``free_view``).
    """
    r = arm_reach(params)
    return (-0.5 * r, -0.36 * r, 1.02 * r, 0.45 * r)


def _is_chain(params: RPRParams | Arm) -> bool:
    """Whether ``params`` is an arm other than the seed's (framed by ``chain_camera``)."""
    return isinstance(params, Arm) and params.rpr is None


def _is_spatial(params: RPRParams | Arm) -> bool:
    """Whether ``params`` is an arm that leaves the x0-y0 plane (seen in 3D, not face-on)."""
    return isinstance(params, Arm) and params.rpr is None and not is_planar(params)


def free_view(width: float, height: float, *, presentation: bool = False
              ) -> tuple[float, float, float, float]:
    """The part of a ``width`` × ``height`` view [CSS px] that viser's control panel and the
    legend leave free: (left, top, right, bottom) [CSS px], y down.

    On a narrow screen the panel is a bottom sheet across the view, at most
    ``SHEET_MAX_HEIGHT`` of it: the top is free. Elsewhere it floats at the right, full height.
    The legend (``app.legend``) takes a band at the bottom of what is left.
    """
    sheet = width <= MOBILE_MAX_WIDTH
    band = legend_band(presentation=presentation, sheet=sheet)
    if sheet:
        bottom = float(height) * (1.0 - SHEET_MAX_HEIGHT)
        return (0.0, 0.0, float(width), max(bottom - band, 0.5 * bottom))
    panel = PRESENTATION_PANEL_WIDTH if presentation else PANEL_WIDTH
    right = max(width - PANEL_MARGIN - panel - PANEL_GAP, 0.3 * width)
    return (0.0, 0.0, float(right), max(float(height) - band, 0.5 * float(height)))


def default_camera(params: RPRParams | Arm, aspect: float | None = None,
                   free: tuple[float, float, float, float] | None = None) -> Camera:
    """Face-on view of the plane of motion, as in the book: x0 right, y0 up, z0 to the viewer
    (``params``: the seed's parameters, or its arm; any other arm gets ``chain_camera``).

    The camera looks straight at the plane from the distance at which ``content_box`` fills
    ``FILL`` of the free part of the view (its width or its height, whichever is tighter), its
    centre on the free part's centre. ``free`` is that part as fractions of the view (left,
    top, right, bottom; y down), ``aspect`` the view's width / height; both default to a
    laptop's (``ASSUMED_VIEW``).
    """
    if aspect is None or free is None:
        w, h = ASSUMED_VIEW
        f = free_view(w, h)
        aspect = w / h if aspect is None else aspect
        free = (f[0] / w, f[1] / h, f[2] / w, f[3] / h) if free is None else free
    if _is_chain(params):
        return chain_camera(params, aspect, free)  # type: ignore[arg-type]
    fl, ft, fr, fb = free
    x0, y0, x1, y1 = content_box(params)
    t = math.tan(math.radians(FOV_DEG) / 2)
    # World height seen across the whole view: the content must fit the free part both ways.
    seen = max((x1 - x0) / (FILL * (fr - fl) * aspect), (y1 - y0) / (FILL * (fb - ft)))
    dist = max(seen / (2 * t), MIN_DISTANCE)
    cx = (x0 + x1) / 2 - ((fl + fr) / 2 - 0.5) * aspect * seen
    cy = (y0 + y1) / 2 + ((ft + fb) / 2 - 0.5) * seen
    return Camera(position=(cx, cy, dist), look_at=(cx, cy, 0.0), up=(0.0, 1.0, 0.0))


def view_axes(cam: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, forward): the unit vectors of the screen of ``cam`` in frame 0."""
    pos, at = np.asarray(cam.position, dtype=float), np.asarray(cam.look_at, dtype=float)
    fwd = (at - pos) / np.linalg.norm(at - pos)
    right = np.cross(fwd, np.asarray(cam.up, dtype=float))
    right /= np.linalg.norm(right)
    return right, np.cross(right, fwd), fwd


def project(cam: Camera, points: Any, aspect: float) -> np.ndarray:
    """Where ``points`` (shape (N, 3), frame 0 [m]) appear in a view seen by ``cam`` (viser's
    75° vertical field of view): fractions of the view's width and height, (N, 2), y down."""
    right, up, fwd = view_axes(cam)
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - np.asarray(cam.position, dtype=float)
    depth = rel @ fwd
    t = math.tan(math.radians(FOV_DEG) / 2)
    x = (rel @ right) / (depth * t * aspect)
    y = (rel @ up) / (depth * t)
    return np.stack([(1 + x) / 2, (1 - y) / 2], axis=-1)


def chain_camera(arm: Arm, aspect: float, free: tuple[float, float, float, float]
                 ) -> Camera:
    """The view of an arm other than the seed's (``view_basis``: face-on for a planar arm, in
    3D for one that leaves the plane), framing every pose.

    What is framed: ``app.geometry.workspace_points`` (every frame origin and COM over the
    joints' ranges) and the gravity arrow (the legend has its own band, ``free_view``). The
    camera's distance and centre are refined a few times through ``project`` (perspective makes
    near points larger) until the content fills ``FILL`` of the free part of the view (fractions
    ``free``), centred in it.
    """
    right, up, toward = view_basis(arm)
    r = arm_reach(arm)
    g_at = gravity_anchor(arm)
    pts = np.concatenate([workspace_points(arm), [g_at, g_at - 0.25 * up]])
    fl, ft, fr, fb = free
    t = math.tan(math.radians(FOV_DEG) / 2)
    screen_up = np.cross(right, -toward)
    look = pts.mean(axis=0)
    dist = 3.0 * r
    for _ in range(60):  # converges to round-off in about 30 steps
        cam = _camera(look + dist * toward, look, up)
        uv = project(cam, pts, aspect)
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        share = max((hi[0] - lo[0]) / (fr - fl), (hi[1] - lo[1]) / (fb - ft))
        du = (lo + hi) / 2 - [(fl + fr) / 2, (ft + fb) / 2]
        # A damped step: points nearer than the look-at point move more than the step (a
        # spatial arm seen from close up in a wide, low view overshot and swung for ever).
        look = look + (CENTRE_STEP * 2 * t * dist) * (du[0] * aspect * right
                                                      - du[1] * screen_up)
        dist = max(dist * share / FILL, MIN_DISTANCE)
    return _camera(look + dist * toward, look, up)


def _camera(position: np.ndarray, look_at: np.ndarray, up: np.ndarray) -> Camera:
    def v3(v: np.ndarray) -> tuple[float, float, float]:
        return (float(v[0]) + 0.0, float(v[1]) + 0.0, float(v[2]) + 0.0)  # no −0.0

    return Camera(position=v3(position), look_at=v3(look_at), up=v3(up))


# The browser's viewport size [CSS px] as "width height", typed into a hidden text input. The
# camera cannot tell: it reports the canvas in device pixels at an adaptive resolution.
VIEW_REPORT_LABEL = "View size"
# Sent again whenever the input does not show the size (a new input after a reconnection too).
_VIEW_JS = (
    "(function(){var w=window;if(!w.__rprViewSend){var n=0,t=0;"
    "var find=function(){var l=Array.prototype.find.call(document.getElementsByTagName('label'),"
    f"function(e){{return e.textContent.trim()==='{VIEW_REPORT_LABEL}';}});"
    "var b=l;while(b&&!b.querySelector('input')){b=b.parentElement;}"
    "return b?[b,b.querySelector('input')]:null;};"
    "w.__rprViewSend=function(){var f=find();"
    "if(!f){if(n++<300){setTimeout(w.__rprViewSend,100);}return;}n=0;"
    "f[0].style.display='none';"
    "var v=Math.round(w.innerWidth)+' '+Math.round(w.innerHeight);if(f[1].value===v){return;}"
    "var s=Object.getOwnPropertyDescriptor(HTMLInputElement.prototype,'value').set;"
    "s.call(f[1],v);f[1].dispatchEvent(new Event('input',{bubbles:true}));};"
    "w.addEventListener('resize',function(){clearTimeout(t);t=setTimeout(w.__rprViewSend,300);});}"
    "w.__rprViewSend();})()"
)
VIEW_REPORT_HTML = (f'<img alt="" src="data:," style="display:none" '
                    f'onerror="{html.escape(_VIEW_JS)}">')


def parse_view_report(text: str) -> tuple[int, int] | None:
    """``"390 664"`` → (390, 664) [CSS px]; None for anything else (it comes from the page)."""
    parts = str(text).split()
    if len(parts) != 2 or not all(p.isascii() and p.isdigit() and len(p) <= 5 for p in parts):
        return None
    w, h = int(parts[0]), int(parts[1])
    return (w, h) if 100 <= w <= 20000 and 100 <= h <= 20000 else None


def _frame_arrows(T: np.ndarray, length: float) -> np.ndarray:
    """Arrows along the x, y, z axes of frames T (N, 4, 4): shape (3·N, 2, 3) [m]."""
    origin = T[:, :3, 3]
    tips = origin[:, None, :] + length * np.swapaxes(T[:, :3, :3], 1, 2)  # row k: axis k
    pts = np.stack([np.repeat(origin, 3, axis=0), tips.reshape(-1, 3)], axis=1)
    return np.asarray(pts, dtype=np.float32)


def _darker(rgb: tuple[int, int, int], f: float = 0.6) -> tuple[int, int, int]:
    return (int(rgb[0] * f), int(rgb[1] * f), int(rgb[2] * f))


def _grid_segments(*, half: float, cell: float, every: int, z: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Line segments of a square grid in the x0-y0 plane: (cell lines, section lines), each of
    shape (N, 2, 3) [m]."""
    n = int(round(half / cell))
    cells: list[Any] = []
    sections: list[Any] = []
    for k in range(-n, n + 1):
        v = k * cell
        pair = ([[v, -half, z], [v, half, z]], [[-half, v, z], [half, v, z]])
        (sections if k % every == 0 else cells).extend(pair)
    return np.array(cells, dtype=np.float32), np.array(sections, dtype=np.float32)


def unit_tube(sides: int = TUBE_SIDES) -> tuple[np.ndarray, np.ndarray]:
    """An open tube (a prism without caps) of radius 1 from z = 0 to z = 1: (vertices (V, 3),
    faces (F, 3)), its faces turned outward.

    >>> v, f = unit_tube(6)
    >>> v.shape, f.shape
    ((12, 3), (12, 3))
    """
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    verts = np.concatenate([np.column_stack([ring, np.zeros(sides)]),
                            np.column_stack([ring, np.ones(sides)])])
    i = np.arange(sides)
    j = (i + 1) % sides
    faces = np.concatenate([np.stack([i, j, sides + j], axis=-1),
                            np.stack([i, sides + j, sides + i], axis=-1)])
    return verts.astype(np.float32), faces.astype(np.uint32)


def arc_segments(sweep: float) -> int:
    """How many tube segments draw a moment arc of ``sweep`` [rad]: one per ``ARC_STEP``, at
    least 1, at most ``ARC_SEGMENTS``."""
    return int(min(max(math.ceil(abs(sweep) / ARC_STEP - 1e-9), 1), ARC_SEGMENTS))


def _pose_along(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """(wxyz taking +z onto b − a, |b − a|)."""
    d = b - a
    n = float(np.linalg.norm(d))
    return (quat_z_to(d) if n > 0 else np.array([1.0, 0.0, 0.0, 0.0])), n


class _Batch:
    """The instances of one batched mesh (unit shape along +z from its origin: ``unit_*``):
    position, orientation and (x, y, z) scale of each, assigned to the handle in one message
    per array that changed."""

    def __init__(self, n: int) -> None:
        self.positions = np.zeros((n, 3), dtype=np.float32)
        self.wxyzs = np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (n, 1))
        self.scales = np.full((n, 3), HIDDEN, dtype=np.float32)
        self.positions[:] = HIDDEN_AT

    def hide(self, i: int) -> None:
        self.positions[i] = HIDDEN_AT
        self.scales[i] = HIDDEN

    def put(self, i: int, position: Any, wxyz: Any, scale: Any) -> None:
        self.positions[i] = position
        self.wxyzs[i] = wxyz
        self.scales[i] = scale

    def segment(self, i: int, a: np.ndarray, b: np.ndarray, radius: float,
                extend: float = 0.0) -> None:
        """A cylinder of ``radius`` [m] from a to b, made ``extend`` [m] longer at both ends."""
        wxyz, n = _pose_along(a, b)
        if n < 1e-9:
            self.hide(i)
        else:
            d = (b - a) / n
            self.put(i, a - extend * d, wxyz, (radius, radius, n + 2 * extend))

    def commit(self, cache: _Cache, handle: Any) -> None:
        cache.set(handle, "batched_positions", self.positions)
        cache.set(handle, "batched_wxyzs", self.wxyzs)
        cache.set(handle, "batched_scales", self.scales)


class _Cache:
    """Assign a handle property only when its value changes (each assignment is a message)."""

    def __init__(self) -> None:
        self._last: dict[tuple[int, str], Any] = {}

    def set(self, handle: Any, attr: str, value: Any) -> None:
        key = (id(handle), attr)
        old = self._last.get(key, _MISSING)
        if old is not _MISSING:
            if isinstance(value, np.ndarray) or isinstance(old, np.ndarray):
                if np.shape(old) == np.shape(value) and np.array_equal(old, value):
                    return
            elif old == value:
                return
        setattr(handle, attr, value)
        self._last[key] = value.copy() if isinstance(value, np.ndarray) else value

    def forget(self, handle: Any) -> None:
        """Drop what was assigned to ``handle`` (removed: its id may be a new handle's)."""
        for key in [k for k in self._last if k[0] == id(handle)]:
            del self._last[key]


_MISSING = object()

# Arrow kinds: (shaft radius, head radius, head length) [m] at normal size, and how many.
ARROWS: dict[str, tuple[tuple[float, float, float], int]] = {
    "frame0": ((0.007, 0.018, 0.04), 3),
    "dh": ((0.004, 0.011, 0.025), 9),
    "gravity": ((0.008, 0.022, 0.05), 1),
    "force": ((0.008, 0.022, 0.05), 3),
    "moment": ((0.0, 0.02, 0.04), 3),  # heads of the moment arcs, no shaft
    "velocity": ((0.006, 0.016, 0.035), 3),
    "acceleration": ((0.006, 0.016, 0.035), 3),
}
# The arm's own cylinders, closed and round: (name, radius [m], colour).
# The balls of the centres of mass and of the tool are discs facing the viewer (short cylinders
# along z0: the same outline face-on, and one object fewer to draw).
ARM_CYLINDERS: tuple[tuple[str, float, tuple[int, int, int]], ...] = (
    ("pedestal", 0.06, (90, 90, 90)),
    ("axis1", 0.045, (60, 60, 60)),
    ("sleeve", 0.034, LINK_COLORS[0]),  # link 1
    ("rod", 0.017, LINK_COLORS[1]),  # link 2, out of the sleeve by q2
    ("axis3", 0.03, (60, 60, 60)),
    ("bar3", 0.02, LINK_COLORS[2]),  # link 3
    ("tool", 0.018, _darker(LINK_COLORS[2])),
    ("c1", 0.026, _darker(LINK_COLORS[0])),
    ("c2", 0.026, _darker(LINK_COLORS[1])),
    ("c3", 0.026, _darker(LINK_COLORS[2])),
)
_CYL_INDEX = {name: i for i, (name, _, _) in enumerate(ARM_CYLINDERS)}


def _arrow_slots() -> dict[str, slice]:
    out, k = {}, 0
    for name, (_, n) in ARROWS.items():
        out[name] = slice(k, k + n)
        k += n
    return out


ARROW_SLOTS = _arrow_slots()
N_ARROWS = sum(n for _, n in ARROWS.values())
N_CYLINDERS = len(ARM_CYLINDERS)
# Tube instances: the arrow shafts, the stroke (5 segments), the moment arcs.
SHAFT0 = 0
STROKE0 = SHAFT0 + N_ARROWS
ARC0 = STROKE0 + 5
N_TUBES = ARC0 + 3 * ARC_SEGMENTS

class _History(Protocol):
    """What the trace reads of a simulation history (``app.session.SimHistory``)."""

    def __len__(self) -> int: ...

    def end_effector(self, last: int) -> np.ndarray: ...


_FRONT = np.array([0.0, 0.0, Z_FRONT])
_FRAME0_ARROWS = _frame_arrows(np.eye(4)[None], FRAME0_LENGTH) + FRAMES_FRONT


class ArmScene:
    """The arm, frames and arrows in one tab's scene.

    It knows the tab only through what it is given: the viser ``client`` (its scene, camera and
    GUI) and plain callbacks, so that nothing of the session, the panels or the theme is
    imported here.

    Parameters
    ----------
    client : viser.ClientHandle
        The tab.
    state : callable
        The tab's current ``LabState`` (parameters, view options, camera).
    refresh : callable
        Asks the tab for a display update (after a change of theme).
    shown_history, own_history : callable
        The simulation history the trace shows (the tab's own or, while it follows, a
        lecturer's) and the tab's own.
    initial_camera : viser camera handle, optional
        The server's camera for new tabs: the browser reports its position back, and that is
        not the student's doing.

    The session calls ``update(snapshot, pushed)`` on every display update.
    """

    def __init__(self, client: Any, *, state: Callable[[], LabState],
                 refresh: Callable[[], None], shown_history: Callable[[], _History],
                 own_history: Callable[[], _History], initial_camera: Any = None) -> None:
        self.client = client
        self.scene = client.scene
        self._state = state
        self._refresh = refresh
        self._shown_history = shown_history
        self._own_history = own_history
        self._initial_camera = initial_camera
        self._c = _Cache()
        self._theme = "light"
        self._presentation = False
        self._params: RPRParams | None = None
        self._chain: ChainLayer | None = None  # the drawing of an arm other than the seed's
        self.viewport: tuple[int, int] | None = None  # [CSS px], as the browser reports it
        self._framed: Camera | None = None  # the camera this scene last chose, if any
        self.framed_for: tuple[Any, bool] | None = None  # (viewport, presentation) of it
        # Positions of the cameras this scene set, and the server's initial one: the browser
        # reports them back a little later, and until then they are not the student's doing.
        self._ours: list[np.ndarray] = []
        # The camera reports, the page's size reports and a theme change arrive on viser's
        # callback threads: one framing at a time.
        self._framing = threading.RLock()
        self._build()
        self._seen_camera = False
        # The labels' layout (app.label_layout): where each movable label is drawn from [m], the
        # camera it was last laid out for, the links' placements at the last update.
        self._free_at: dict[int, np.ndarray] = {}
        self._laid_for: tuple[Camera, float, float] | None = None
        self._placements: list[tuple[np.ndarray, float]] = []
        try:
            client.camera.on_update(self._on_first_camera)
            client.camera.on_update(self._on_camera)
        except AttributeError:  # a client without a camera (tests)
            self._seen_camera = True
        view = state().view
        self.set_theme(str(view["theme"]), bool(view["presentation"]))

    # --- construction -------------------------------------------------------------------
    def _build(self) -> None:
        self._build_stage()
        # The kinematic tree carries the labels fixed in a link (link 1 turns by q1 about z0,
        # link 2 slides q2 along link 1, link 3 turns by q3 about joint 3): a frame costs no
        # draw call, and a change of q moves three frames instead of seven labels.
        s = self.scene
        self.link1 = s.add_frame("/arm/link1", show_axes=False)
        self.link2 = s.add_frame("/arm/link1/link2", show_axes=False)
        self.link3 = s.add_frame("/arm/link1/link2/link3", show_axes=False)
        self._build_meshes()
        self._build_labels()
        self.trace = s.add_line_segments(
            "/trace",
            points=np.zeros((1, 2, 3)),
            colors=_darker(LINK_COLORS[2], 0.9),
            thickness=0.004,
            visible=False,
        )
        # The browser's viewport size, for the camera (a hidden input and the page script that
        # fills it; see VIEW_REPORT_HTML).
        gui = self.client.gui
        self.legend = gui.add_html("", order=-1e9)  # the page's legend (app.legend)
        self.legend_lines: list[Line] = []
        self.view_report = gui.add_text(VIEW_REPORT_LABEL, "", order=-1e9)
        gui.add_html(VIEW_REPORT_HTML, order=-1e9)
        self.view_report.on_update(lambda _: self._on_view_report())

    def _build_stage(self) -> None:
        """Lights and the graph paper behind the plane of motion (hidden until asked for)."""
        s = self.scene
        s.set_up_direction("+y")
        s.configure_default_lights(enabled=True, cast_shadow=False)  # shadows cost a lot in
        # software rendering and add nothing to a planar arm
        # No image-based lighting: viser's default environment map is sampled for every pixel of
        # every mesh (and prefiltered on the main thread); an ambient light fills the shadow side
        # of the links instead, at the cost of one uniform.
        s.configure_environment_map(hdri=None)
        self.ambient = s.add_light_ambient("/lights/ambient", intensity=1.2)
        # Graph paper: one object of 50 cm hairlines in screen units (a shader grid covers every
        # pixel, and 25 cm cells doubled the grid's cost in software rendering), only as far as
        # a face-on view of the arm can show.
        _, sections = _grid_segments(half=GRID_HALF, cell=GRID_CELL, every=1, z=-0.08)
        self._grid_points = sections
        self.grid = s.add_line_segments("/grid", points=self._grid_points,
                                        colors=self._grid_colors("light"), thickness=1.0,
                                        thickness_units="screen", visible=False)

    def _build_meshes(self) -> None:
        """The arm's cylinders (ARM_CYLINDERS), the thin tubes (see N_TUBES) and every arrow
        head, as three batched meshes."""
        self._cyl = _Batch(N_CYLINDERS)
        self.cylinders = self.scene.add_batched_meshes_simple(
            "/arm/cylinders", *unit_cylinder(CYLINDER_SIDES), **_MATERIAL,
            batched_wxyzs=self._cyl.wxyzs, batched_positions=self._cyl.positions,
            batched_scales=self._cyl.scales,
            batched_colors=np.array([c for _, _, c in ARM_CYLINDERS], dtype=np.uint8), lod="off")
        tube_colors = (self._arrow_colors() + [_darker(LINK_COLORS[1], 0.8)] * 5
                       + [VECTOR_COLORS["moment"]] * (3 * ARC_SEGMENTS))
        self._tube = _Batch(N_TUBES)
        self.tubes = self.scene.add_batched_meshes_simple(
            "/arm/tubes", *unit_tube(TUBE_SIDES), **_MATERIAL,
            batched_wxyzs=self._tube.wxyzs, batched_positions=self._tube.positions,
            batched_scales=self._tube.scales,
            batched_colors=np.array(tube_colors, dtype=np.uint8), lod="off")
        self._cone = _Batch(N_ARROWS)
        self.cones = self.scene.add_batched_meshes_simple(
            "/arm/arrow_heads", *unit_cone(HEAD_SIDES), **_MATERIAL,
            batched_wxyzs=self._cone.wxyzs, batched_positions=self._cone.positions,
            batched_scales=self._cone.scales,
            batched_colors=np.array(self._arrow_colors(), dtype=np.uint8), lod="off")

    def _build_labels(self) -> None:
        s = self.scene
        frames = ("/arm/link1", "/arm/link1/link2", "/arm/link1/link2/link3")
        self.stroke_label = s.add_label(
            "/arm/link1/stroke_label", "stroke of q₂", font_screen_scale=0.8, anchor="top-center"
        )
        self.com_labels = [
            s.add_label(f"{frames[i]}/com_label", f"c{i + 1}".translate(SUBSCRIPT),
                        font_screen_scale=0.8, anchor="bottom-left")
            for i in range(3)
        ]
        self.frame0_labels = [
            s.add_label(
                f"/frames/0_{a}", f"{a}₀", position=np.array(p) + FRAMES_FRONT,
                font_screen_scale=1.0, anchor="center-center")
            for a, p in (("x", (0.26, 0.0, 0.0)), ("y", (-0.05, 0.24, 0.0)),
                         ("z", (0.0, 0.0, 0.26)))
        ]
        self.dh_labels = [  # each DH frame i is fixed in link i
            s.add_label(
                f"{frames[i]}/dh_label", f"{i + 1}", font_screen_scale=0.8, anchor="top-right"
            )
            for i in range(3)
        ]
        self.gravity_label = s.add_label("/vectors/gravity_label", "g", anchor="center-left")
        self.force_labels = [
            s.add_label(
                f"/vectors/f{i + 1}", f"f{i + 1}".translate(SUBSCRIPT), anchor="center-left"
            )
            for i in range(3)
        ]
        self.moment_labels = [
            s.add_label(f"/vectors/tau{i + 1}", f"τ{i + 1}".translate(SUBSCRIPT),
                        anchor="center-center")
            for i in range(3)
        ]

    def _arrow_colors(self) -> list[tuple[int, int, int]]:
        kinds = {"frame0": "", "dh": "", "gravity": "gravity", "force": "force",
                 "moment": "moment", "velocity": "velocity", "acceleration": "acceleration"}
        out: list[tuple[int, int, int]] = []
        for name, (_, n) in ARROWS.items():
            out += (AXIS_COLORS * (n // 3) if not kinds[name]
                    else [VECTOR_COLORS[kinds[name]]] * n)
        return out

    def _grid_colors(self, theme: str) -> np.ndarray:
        return np.array((85, 85, 90) if theme == "dark" else (200, 200, 200), dtype=np.uint8)

    # --- camera and theme ---------------------------------------------------------------
    def set_camera(self, cam: Camera) -> None:
        c = self.client.camera
        with self.client.atomic():
            c.up_direction = cam.up
            c.position = cam.position
            c.look_at = cam.look_at

    def framing(self) -> tuple[float, tuple[float, float, float, float]]:
        """(aspect, free part of the view as fractions) for this tab's view."""
        if self.viewport is not None:
            w, h = float(self.viewport[0]), float(self.viewport[1])
        else:  # until the page reports its size: the camera's shape at a laptop's height
            h = float(ASSUMED_VIEW[1])
            w = self._aspect() * h
        f = free_view(w, h, presentation=self._presentation)
        return w / h, (f[0] / w, f[1] / h, f[2] / w, f[3] / h)

    def reset_camera(self) -> None:
        """The book's face-on view for this tab's parameters and screen."""
        with self._framing:
            self._reset_camera()

    def _reset_camera(self) -> None:
        aspect, free = self.framing()
        cam = default_camera(self._state().arm, aspect, free)
        self._framed = cam
        self.framed_for = (self.viewport, self._presentation)
        self._ours = [*self._ours[-7:], np.asarray(cam.position, dtype=float)]
        self.set_camera(cam)

    def _aspect(self) -> float:
        """The view's width / height as the client reports it, within [0.1, 10] (a client may
        report anything: an infinite aspect would put the camera on the point it looks at)."""
        try:
            aspect = float(self.client.camera.aspect)
        except (AssertionError, ZeroDivisionError, AttributeError, TypeError, ValueError):
            aspect = math.nan  # not reported yet
        if not math.isfinite(aspect) or aspect <= 0.0:
            return ASSUMED_VIEW[0] / ASSUMED_VIEW[1]
        return min(max(aspect, 0.1), 10.0)

    def _camera_untouched(self) -> bool:
        """Whether the view is still the one this scene framed (or never framed)."""
        state = self._state()
        if state.camera is not None and self._framed is None:
            return False  # the tab was opened on a given camera (a shared state)
        if self._framed is None:
            return True
        try:
            pos = np.asarray(self.client.camera.position, dtype=float)
        except (AssertionError, AttributeError):
            return True
        tol = 1e-3 * arm_reach(state.arm)
        ours = list(self._ours)
        if self._initial_camera is not None:
            ours.append(np.asarray(self._initial_camera.position, dtype=float))
        return any(bool(np.allclose(pos, p, atol=tol)) for p in ours)

    def _reframe(self) -> None:
        with self._framing:
            if self._camera_untouched():
                self._reset_camera()

    def _on_camera(self, camera: Any) -> None:
        """The student turned or zoomed the view: a display update lays the labels out again
        (on the tab's update thread, the one owner of the scene)."""
        if self._camera_key() != self._laid_for:
            self._refresh()

    def _on_first_camera(self, camera: Any) -> None:
        """The browser's first camera report: frame the view (for its shape, until the page
        reports its size)."""
        if self._seen_camera:
            return
        self._seen_camera = True
        self._reframe()

    def _on_view_report(self) -> None:
        size = parse_view_report(self.view_report.value)
        if size is None or size == self.viewport:
            return
        self.viewport = size
        self._reframe()  # a phone turned from portrait to landscape gets its framing again
        self._refresh()  # and its labels laid out for the new size

    def set_theme(self, theme: str, presentation: bool) -> None:
        changed = presentation != self._presentation
        self._theme = theme
        self._presentation = presentation
        self._c.set(self.grid, "colors", self._grid_colors(theme))
        sizes = [(lab, 1.15) for lab in self.force_labels + self.moment_labels]
        sizes += [(lab, 0.9) for lab in self.com_labels + self.dh_labels + [self.stroke_label]]
        sizes += [(lab, 1.05) for lab in self.frame0_labels + [self.gravity_label]]
        sizes += self._chain.label_sizes() if self._chain is not None else []
        for lab, base in sizes:
            scale = max(base * 1.45, PRESENTATION_LABEL_PX / LABEL_EM_PX) if presentation else base
            self._c.set(lab, "font_screen_scale", round(scale, 3))
        self._refresh()
        if changed and self._seen_camera:
            self._reframe()  # the panel is wider in presentation mode

    # --- update: the drawing model (app.drawing) as instances and labels ----------------
    def update(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        """Show ``snap``: the arm, its frames, forces, moments, COM vectors, trace, legend and
        the graph paper if asked for."""
        view = snap.state.view
        self._c.set(self.grid, "visible", bool(view["show_grid"]))
        if snap.arm.rpr is None:  # any other arm: its DH chain (app.scene_chain)
            self._update_chain(snap)
            return
        if self._chain is not None:
            self._leave_chain()
        d = arm_drawing(snap, screen_scales(snap.params, presentation=self._presentation))
        self._draw_arm(d)
        self._draw_frames(d, bool(view["show_frames"]))
        self._draw_gravity(snap.params, bool(view["show_gravity"]))
        self._draw_forces(d, bool(view["show_forces"]))
        self._draw_moments(d, bool(view["show_moments"]))
        self._draw_stroke(d)
        show_v, show_a = bool(view["show_velocities"]), bool(view["show_accelerations"])
        self._arrows("velocity", _at_front(d.velocities) if show_v else None)
        self._arrows("acceleration", _at_front(d.accelerations) if show_a else None)
        self._cyl.commit(self._c, self.cylinders)
        self._tube.commit(self._c, self.tubes)
        self._cone.commit(self._c, self.cones)
        self._placements = _link_placements(d.x.q, d.x.params)
        self._lay_out_labels()
        self._draw_trace(snap, bool(view["show_trace"]))
        self._draw_legend(d, view)

    # --- labels clear of each other (app.label_layout) ----------------------------------
    def _camera_key(self) -> tuple[Camera, float, float] | None:
        """The tab's camera and view size [CSS px]; None until both are known and sane."""
        if self.viewport is None or not self._seen_camera:
            return None
        try:
            c = self.client.camera
            pos, at, up = (np.asarray(x, float).reshape(3)
                           for x in (c.position, c.look_at, c.up_direction))
            w, h = (float(v) for v in self.viewport)
        except (AssertionError, AttributeError, TypeError, ValueError):
            return None
        if not np.isfinite([pos, at, up]).all() or min(w, h) <= 0:
            return None
        return Camera(position=_vec3(pos), look_at=_vec3(at), up=_vec3(up)), w, h

    def _lay_out_labels(self) -> None:
        """Put the arrows' labels where they clear the other labels and each other, for this
        tab's camera (where they are drawn from while the camera is not known)."""
        fixed, movable = self._label_sets()
        at = np.array([p for _, p in movable])
        key = self._laid_for = self._camera_key()
        if key is not None and movable:
            handles = [lab for lab, _ in fixed + movable]
            points = np.concatenate([np.array([p for _, p in fixed]).reshape(-1, 3), at])
            labels, shift = self._on_screen(handles, points, key, len(fixed))
            moves = lay_out(labels, free_view(key[1], key[2], presentation=self._presentation))
            moved = points + shift(np.array(moves))
            ok = np.isfinite(moved).all(axis=1)
            at = np.where(ok[:, None], moved, points)[len(fixed):]
        for (lab, _), p in zip(movable, at):
            self._c.set(lab, "position", p)

    def label_boxes(self) -> list[tuple[str, np.ndarray]]:
        """(text, (left, top, right, bottom) [CSS px, y down]) of every label shown, where this
        tab's camera shows it (empty until the camera and the view's size are known)."""
        key = self._camera_key()
        fixed, movable = self._label_sets()
        if key is None or not movable:
            return []
        now = [(lab, np.asarray(lab.position, float)) for lab, _ in movable]
        points = np.array([p for _, p in fixed + now])
        labels, _ = self._on_screen([lab for lab, _ in fixed + now], points, key, len(fixed))
        return [(lab.text, label_box(lab)) for lab in labels if lab.text]

    def _movable_labels(self) -> list[Any]:
        """The seed's labels of the arrows' values (``lay_out`` moves them)."""
        return [*self.force_labels, self.gravity_label, *self.moment_labels]

    def _label_sets(self) -> tuple[list[tuple[Any, np.ndarray]], list[tuple[Any, np.ndarray]]]:
        """(the labels that stay and where they are, the labels ``lay_out`` may move and where
        they are drawn from), each in frame 0 [m], for the arm shown at the last update."""
        frame0 = [(lab, np.asarray(lab.position, float)) for lab in self.frame0_labels]
        if self._chain is not None:  # frame 0's labels are the seed's, on any arm
            return ([(lab, np.asarray(lab.position, float))
                     for lab in self._chain.fixed_labels()] + frame0, list(self._chain.spots))
        if not self._free_at:
            return [], []
        fixed = [(lab, o + _turn_z(a, np.asarray(lab.position, float)))
                 for (o, a), link in zip(self._placements, (1, 2, 3))
                 for lab in self._fixed_in(link)]  # a label fixed in a link, via its placement
        return fixed + frame0, [(lab, self._free_at[id(lab)]) for lab in self._movable_labels()]

    def _on_screen(self, handles: list[Any], points: np.ndarray,
                   key: tuple[Camera, float, float], n_fixed: int
                   ) -> tuple[list[Label], Callable[[np.ndarray], np.ndarray]]:
        """The labels ``handles`` at ``points`` (the first ``n_fixed`` of them fixed) as
        ``lay_out`` sees them on this tab's screen, and what turns moves on the screen (n, 2)
        [CSS px, y down] into moves in frame 0 [m]."""
        cam, w, h = key
        with np.errstate(all="ignore"):  # a client may report any camera
            right, up, fwd = view_axes(cam)
            depth = (points - np.asarray(cam.position)) @ fwd
            xy = project(cam, points, w / h) * (w, h)
        labels = [Label((float(x), float(y)), str(lab.anchor),
                        str(lab.text) if lab.visible and dep > 0 else "",
                        float(lab.font_screen_scale) * LABEL_EM_PX, movable=k >= n_fixed)
                  for k, (lab, (x, y), dep) in enumerate(zip(handles, xy, depth))]
        m_per_px = 2.0 * depth * math.tan(math.radians(FOV_DEG) / 2) / h

        def shift(moves: np.ndarray) -> np.ndarray:
            with np.errstate(all="ignore"):
                step = np.outer(moves[:, 0], right) - np.outer(moves[:, 1], up)  # y down
                return step * m_per_px[:, None]

        return labels, shift

    def _fixed_in(self, link: int) -> list[Any]:
        """The labels that are children of link ``link``'s frame."""
        return [self.com_labels[link - 1], self.dh_labels[link - 1],
                *([self.stroke_label] if link == 1 else [])]

    def _update_chain(self, snap: Snapshot) -> None:
        """Show an arm other than the seed's through its ``ChainLayer`` (built for the arm when
        it is first shown; the seed's parts hidden meanwhile)."""
        arm, view = snap.arm, snap.state.view
        if self._chain is None or self._chain.arm != arm:
            self._enter_chain(arm)
        chain = self._chain
        assert chain is not None
        chain.scale = PRESENTATION_ARROWS if self._presentation else 1.0
        d = arm_drawing(snap, screen_scales(arm, presentation=self._presentation))
        chain.update(d, view, view_basis(arm), gravity_anchor(arm))
        self._lay_out_labels()
        self._draw_trace(snap, bool(view["show_trace"]))
        self._draw_legend(d, view)

    def _enter_chain(self, arm: Arm) -> None:
        if self._chain is not None:
            self._chain.remove()
        else:  # the seed's parts and labels out of sight
            for i in range(N_CYLINDERS):
                self._cyl.hide(i)
            for i in range(N_ARROWS):
                self._cone.hide(i)
            for i in range(N_TUBES):  # arrow shafts, moment arcs, the stroke's dimension line
                self._tube.hide(i)
            self._cyl.commit(self._c, self.cylinders)
            self._cone.commit(self._c, self.cones)
            self._tube.commit(self._c, self.tubes)
            for lab in self._seed_labels():
                self._c.set(lab, "visible", False)
        self._chain = ChainLayer(self.scene, arm, cache=self._c, material=_MATERIAL,
                                 arrows=ARROWS)
        self.set_theme(self._theme, self._presentation)  # sizes the new labels
        if self._seen_camera:
            self._reframe()

    def _leave_chain(self) -> None:
        """Back to the seed's drawing: the chain's nodes removed, the seed's labels shown."""
        assert self._chain is not None
        self._chain.remove()
        self._chain = None
        for lab in [*self.com_labels, self.stroke_label]:
            self._c.set(lab, "visible", True)
        if self._seen_camera:
            self._reframe()

    def _seed_labels(self) -> list[Any]:
        return [*self.force_labels, *self.moment_labels, *self.com_labels, *self.dh_labels,
                self.stroke_label, self.gravity_label]

    def _arrows(self, kind: str, points: np.ndarray | None) -> None:
        """Put the arrows of ``kind`` (shape (n, 2, 3) [m], or None: hidden) into the shaft and
        head batches."""
        (shaft, head, head_len), n = ARROWS[kind]
        k = PRESENTATION_ARROWS if self._presentation else 1.0
        shaft, head, head_len = shaft * k, head * k, head_len * k
        sl = ARROW_SLOTS[kind]
        off = SHAFT0
        for j, i in enumerate(range(sl.start, sl.stop)):
            if points is None:
                self._tube.hide(off + i)
                self._cone.hide(i)
                continue
            a, b = np.asarray(points[j][0], dtype=float), np.asarray(points[j][1], dtype=float)
            wxyz, length = _pose_along(a, b)
            if length < 1e-6:
                self._tube.hide(off + i)
                self._cone.hide(i)
                continue
            h = min(head_len, length)
            d = (b - a) / length
            if shaft > 0 and length - h > 1e-6:
                self._tube.put(off + i, a, wxyz, (shaft, shaft, length - h))
            else:
                self._tube.hide(off + i)
            self._cone.put(i, b - h * d, wxyz, (head, head, h))

    def _draw_arm(self, d: ArmDrawing) -> None:
        """The arm's cylinders and discs, and the labels' link frames."""
        c, geo, p = self._c, d.geo, d.x.params
        for frame, (position, wxyz) in zip((self.link1, self.link2, self.link3),
                                           link_poses(d.x.q, p)):
            c.set(frame, "position", position)
            c.set(frame, "wxyz", wxyz)
        if p != self._params:
            self._params = p
            self._place_link_labels(p)
        z = np.array([0.0, 0.0, 1.0])
        j3 = geo.joint3 + 0.012 * z
        front = 0.012 * z  # half the thickness of a disc
        parts = {
            "pedestal": (geo.base - 0.14 * z, geo.base - 0.04 * z),
            "axis1": (geo.base - 0.055 * z, geo.base + 0.055 * z),
            "sleeve": (geo.base, geo.sleeve_end),
            "rod": (geo.rod_start, geo.joint3),
            "axis3": (j3 - 0.05 * z, j3 + 0.05 * z),
            "bar3": (j3, geo.ee + 0.012 * z),
            "tool": (geo.ee + 0.012 * z - front, geo.ee + 0.012 * z + front),
            **{f"c{i + 1}": (geo.com[i] + 0.04 * z - front, geo.com[i] + 0.04 * z + front)
               for i in range(3)},
        }
        for name, radius, _ in ARM_CYLINDERS:
            a, b = parts[name]
            self._cyl.segment(_CYL_INDEX[name], a, b, radius)

    def _place_link_labels(self, p: RPRParams) -> None:
        """The labels fixed in a link (COMs, DH frames, the stroke), for new parameters."""
        c = self._c
        local = link_geometry(p)
        for i in range(3):
            c.set(self.com_labels[i], "position",
                  local.com[i] + np.array([0.015, 0.015, 0.04]))
            c.set(self.dh_labels[i], "position",
                  local.dh_origin[i] + np.array([-0.01, -0.01, 0.0]) + FRAMES_FRONT)
        side = np.array([0.0, -0.075, 0.0])
        front = np.array([0.0, 0.0, 0.045])
        c.set(self.stroke_label, "position",
              (local.stroke[0] + local.stroke[1]) / 2 + front + side - [0.0, 0.03, 0.0])

    def _draw_frames(self, d: ArmDrawing, show: bool) -> None:
        """Frame 0 at the base, the DH frames 1-3 on their links (x red, y green, z blue)."""
        self._arrows("frame0", _FRAME0_ARROWS)
        for i, lab in enumerate(self.dh_labels):
            self._c.set(lab, "visible", show)
            self._c.set(lab, "text", f"{i + 1}" if show else "")  # no glyphs when hidden
        self._arrows("dh", _frame_arrows(np.asarray(d.geo.frames), DH_LENGTH) + FRAMES_FRONT
                     if show else None)

    def _draw_gravity(self, p: RPRParams, show: bool) -> None:
        """The gravity arrow (−y0, left of the base), or a note that it is off."""
        c = self._c
        g_at = gravity_anchor(p)
        self._arrows("gravity", np.array([[g_at, g_at - np.array([0.0, 0.25, 0.0])]])
                     if show and not p.horizontal else None)
        c.set(self.gravity_label, "visible", show)
        self._free_at[id(self.gravity_label)] = g_at + np.array([0.03, -0.12, 0.0])
        c.set(self.gravity_label, "text", "" if not show else
              "gravity off (horizontal plane)" if p.horizontal else f"g = {p.g:.3g} m/s²")

    def _draw_forces(self, d: ArmDrawing, show: bool) -> None:
        """The Newton-Euler forces f_i, each on link i at its joint, with its magnitude."""
        c, f = self._c, d.forces
        starts = f.tail + _FRONT
        ends = starts + f.vector
        self._arrows("force", np.stack([starts, ends], axis=1) if show else None)
        for i, mag in enumerate(f.magnitude):
            c.set(self.force_labels[i], "visible", show)
            self._free_at[id(self.force_labels[i])] = ends[i] + np.array([0.035, 0.0, 0.0])
            c.set(self.force_labels[i], "text",
                  f"f{i + 1}".translate(SUBSCRIPT) + f" {float(mag):.3g} N" if show else "")

    def _draw_moments(self, d: ArmDrawing, show: bool) -> None:
        """The moments τ_i about z0 as arcs with a head, and their labels."""
        c, m = self._c, d.moments
        k = PRESENTATION_ARROWS if self._presentation else 1.0
        heads = np.zeros((3, 2, 3))
        for i in range(3):
            sweep, ang = float(m.sweep[i]), float(m.end_angle[i])
            n = arc_segments(sweep)
            pts = arc_points(m.center[i] + _FRONT, float(m.radius[i]), float(m.start[i]), sweep,
                             n=n + 1)
            # Open tubes meet at a bend with a notch on its outer side: each is made longer by
            # what closes it, r tan(bend / 2) at both ends.
            overlap = ARC_RADIUS * k * math.tan(abs(sweep) / n / 2)
            for j in range(ARC_SEGMENTS):
                if show and j < n:
                    self._tube.segment(ARC0 + i * ARC_SEGMENTS + j, pts[j], pts[j + 1],
                                       ARC_RADIUS * k, extend=overlap)
                else:
                    self._tube.hide(ARC0 + i * ARC_SEGMENTS + j)
            end = pts[-1]
            tangent = np.sign(sweep) * np.array([-math.sin(ang), math.cos(ang), 0.0])
            if abs(sweep) < 1e-9:
                tangent = np.zeros(3)
            heads[i] = (end - 0.04 * tangent, end + 0.005 * tangent)
            lab = self.moment_labels[i]
            c.set(lab, "visible", show)
            # Outside the arc, on the ray through its end: clear of the joint and the base; on
            # a ray near the vertical the text goes left, as the force labels go right.
            out = np.array([math.cos(ang), math.sin(ang), 0.0])
            self._free_at[id(lab)] = end + LABEL_OUT * out
            c.set(lab, "anchor", "center-left" if out[0] > 0.3 else "center-right")
            c.set(lab, "text",
                  f"τ{i + 1}".translate(SUBSCRIPT) + f" {m.value[i]:+.3g} N·m" if show else "")
        self._arrows("moment", heads if show else None)

    def _draw_stroke(self, d: ArmDrawing) -> None:
        """The stroke of joint 2 as a dimension line beside the slider axis."""
        geo = d.geo
        k = PRESENTATION_ARROWS if self._presentation else 1.0
        n1 = np.array([-geo.u1[1], geo.u1[0], 0.0])
        side, tick, front = -0.075 * n1, 0.025 * n1, np.array([0.0, 0.0, 0.045])
        a, b = geo.stroke[0] + front + side, geo.stroke[1] + front + side
        segments = ((a, b), (a - tick, a + tick), (b - tick, b + tick),
                    (geo.stroke[0] + front, a), (geo.stroke[1] + front, b))
        for j, (s0, s1) in enumerate(segments):
            self._tube.segment(STROKE0 + j, s0, s1, STROKE_RADIUS * k)

    def _draw_trace(self, snap: Snapshot, show: bool) -> None:
        """The end-effector trace of the simulation (a followed lecturer's, while following)."""
        hist = self._shown_history()
        show_t = (show and len(hist) >= 2
                  and (snap.sim.active or hist is not self._own_history()))
        self._c.set(self.trace, "visible", show_t)
        if show_t:
            pts = hist.end_effector(900)
            self._c.set(self.trace, "points", np.stack([pts[:-1], pts[1:]], axis=1))

    def _draw_legend(self, d: ArmDrawing, view: Mapping[str, Any]) -> None:
        """The legend over the view (``app.legend``): the links by colour, the arrows' scales."""
        names = LINK_COLOR_NAMES if d.seed else ARM_LINK_COLOR_NAMES[:d.x.arm.n]
        self.legend_lines = legend_lines(d.scales, view, names)
        self._c.set(self.legend, "content",
                    legend_html(self.legend_lines, presentation=self._presentation))


def _vec3(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _turn_z(angle: float, v: np.ndarray) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def _link_placements(q: Any, params: RPRParams) -> list[tuple[np.ndarray, float]]:
    """(origin in frame 0 [m], turn about z0 [rad]) of each link frame of ``link_poses``."""
    out, origin, angle = [], np.zeros(3), 0.0
    for position, wxyz in link_poses(q, params):
        origin = origin + _turn_z(angle, position)
        angle += 2.0 * math.atan2(float(wxyz[3]), float(wxyz[0]))
        out.append((origin, angle))
    return out


def _at_front(arrows: Arrows) -> np.ndarray:
    """``arrows`` as (tail, tip) pairs in front of the links, shape (n, 2, 3) [m]."""
    tail = arrows.tail + _FRONT
    return np.stack([tail, tail + arrows.vector], axis=1)
