"""The 3D arm of one tab (``client.scene``): built once, then updated by property assignments.

What is drawn, in the seed's frame 0 (x0 right, y0 up, z0 toward the viewer): link 1 as a
translucent sleeve from the base joint, link 2 as the rod sliding in it (its stroke marked on the
axis), link 3 on joint 3, the joint axes, each link's centre of mass, base frame 0 and the DH
frames 1-3, gravity, the Newton-Euler forces f_i and moments τ_i with their scales, optional COM
velocities and accelerations, and the end-effector trace of a simulation.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from app.geometry import (
    LinkGeometry,
    arc_points,
    arm_geometry,
    arrow_scale,
    link_geometry,
    link_poses,
    nice_ceil,
)
from app.geometry import segment_pose as _segment_pose
from app.snapshot import Snapshot
from app.state import Camera
from app.style import LINK_COLOR_NAMES, LINK_COLORS, VECTOR_COLORS
from rpr_core import RPRParams, linear_jacobians

if TYPE_CHECKING:
    from app.session import Session

__all__ = ["ArmScene", "default_camera", "moment_scale", "VELOCITY_SCALE", "ACCEL_SCALE"]

VELOCITY_SCALE = 2.0  # [m/s] per metre of arrow
ACCEL_SCALE = 10.0  # [m/s²] per metre of arrow
SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
Z_FRONT = 0.05  # arrows and labels sit this far in front of the links [m]
_NO_SHADOW: dict[str, Any] = {"cast_shadow": False, "receive_shadow": False}
_CYL: dict[str, Any] = {**_NO_SHADOW, "radial_segments": 16}  # thin links: 16 sides look round
_SPHERE: dict[str, Any] = {**_NO_SHADOW, "subdivisions": 2}
GRID_HALF = 3.0  # the graph paper spans ±GRID_HALF in x0 and y0 [m]
FRAME0_LENGTH = 0.22  # axis arrows of frame 0 [m]
LABEL_OUT = 0.09  # moment labels sit this far outside the end of their arc [m]
DH_LENGTH = 0.1  # axis arrows of the DH frames 1-3 [m]
MOMENT_PX = 3.0  # width of the moment arcs [screen px]
AXIS_COLORS = [(220, 40, 40), (30, 160, 60), (40, 80, 220)]  # x, y, z
PORTRAIT_ASPECT = 1.3  # views narrower than this (width / height) get the portrait framing
PORTRAIT_FREE = 0.6  # share of a portrait view's width left of the control panel
PORTRAIT_LEFT, PORTRAIT_RIGHT = -0.8, 1.05  # x0 shown there, gravity arrow and legend to the
# arm's outstretched tip [reach]


def moment_scale(params: RPRParams) -> float:
    """N·m per quarter turn of a moment arc: about the arm's weight times its reach / 2.5."""
    weight = (params.m1 + params.m2 + params.m3) * max(params.g, 9.81)
    reach = params.l1 + max(params.q2_max, 0.0) + params.l3
    return nice_ceil(weight * reach / 2.5)


def default_camera(params: RPRParams, aspect: float = 16 / 9) -> Camera:
    """Face-on view of the plane of motion, as in the book: x0 right, y0 up, z0 to the viewer.

    ``aspect`` is the view's width / height. The control panel floats over the right of the
    view; on a landscape screen it covers about a quarter of it, on a portrait tablet about 40 %,
    so there the camera steps back until the arm, the gravity arrow and the legend fit in the
    left 60 %.
    """
    reach = params.l1 + max(abs(params.q2_max), abs(params.q2_min)) + params.l3
    # Vertical field of view 75°: a distance of 1.1·reach shows ±0.84·reach. The look-at point
    # sits right of the base so that the arm (q = 0 points along +x0) clears the control panel.
    cx, cy, dist = 0.42 * reach, 0.05 * reach, 1.1 * reach
    if 0 < aspect < PORTRAIT_ASPECT:
        half_width = (PORTRAIT_RIGHT - PORTRAIT_LEFT) * reach / (2 * PORTRAIT_FREE)
        dist = half_width / (math.tan(math.radians(75 / 2)) * aspect)
        cx = PORTRAIT_LEFT * reach + half_width
    return Camera(position=(cx, cy, dist), look_at=(cx, cy, 0.0), up=(0.0, 1.0, 0.0))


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


_MISSING = object()


class ArmScene:
    """The arm, frames and arrows in one tab's scene."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self.scene = session.client.scene
        self._c = _Cache()
        self._theme = "light"
        self._presentation = False
        self._params: RPRParams | None = None
        self._build()
        self._framed = False
        try:
            session.client.camera.on_update(self._on_first_camera)
        except AttributeError:  # a client without a camera (tests)
            self._framed = True
        view = session.state.view
        self.set_theme(str(view["theme"]), bool(view["presentation"]))
        session.on_render(self.update, scene=True)

    # --- construction -------------------------------------------------------------------
    def _build(self) -> None:
        s = self.scene
        s.set_up_direction("+y")
        s.configure_default_lights(enabled=True, cast_shadow=False)  # shadows cost a lot in
        # software rendering and add nothing to a planar arm
        # No image-based lighting: viser's default environment map is sampled for every pixel of
        # every mesh (and prefiltered on the main thread); an ambient light fills the shadow side
        # of the links instead, at the cost of one uniform.
        s.configure_environment_map(hdri=None)
        self.ambient = s.add_light_ambient("/lights/ambient", intensity=1.2)
        L1, L2, L3 = LINK_COLORS
        # Graph paper behind the plane of motion: plain line segments (a shader grid covers every
        # pixel and costs much more in software rendering). 25 cm cells, 50 cm sections: 10 cm
        # cells cost 6 of a 33 ms software-rendered frame.
        # Hairlines in screen units (the world-unit line shader draws each line twice), and only
        # as far as a face-on view of the arm can show.
        cells, sections = _grid_segments(half=GRID_HALF, cell=0.25, every=2, z=-0.08)
        self.grid = s.add_line_segments("/grid/cells", points=cells, colors=(228, 228, 228),
                                        thickness=1.0, thickness_units="screen")
        self.grid_sections = s.add_line_segments("/grid/sections", points=sections,
                                                 colors=(185, 185, 185), thickness=1.5,
                                                 thickness_units="screen")
        self.pedestal = s.add_box(
            **_NO_SHADOW,
            name="/arm/pedestal",
            color=(90, 90, 90),
            dimensions=(0.1, 0.1, 0.1),
            position=(0.0, 0.0, -0.09),
        )
        self.axis1 = s.add_cylinder(
            **_CYL, name="/arm/axis1", radius=0.045, height=0.11, color=(60, 60, 60)
        )
        # The arm as a kinematic tree: each link's parts are drawn once in its own frame, and a
        # change of q moves three frames (link 1 turns by q1 about z0, link 2 slides q2 along
        # link 1, link 3 turns by q3 about joint 3) instead of every part.
        self.link1 = s.add_frame("/arm/link1", show_axes=False)
        self.link2 = s.add_frame("/arm/link1/link2", show_axes=False)
        self.link3 = s.add_frame("/arm/link1/link2/link3", show_axes=False)
        frames = ("/arm/link1", "/arm/link1/link2", "/arm/link1/link2/link3")
        self.sleeve = s.add_cylinder(
            **_CYL, name="/arm/link1/sleeve", radius=0.034, height=0.5, color=L1, opacity=0.55
        )
        self.rod = s.add_cylinder(
            **_CYL, name="/arm/link1/link2/rod", radius=0.017, height=0.4, color=L2
        )
        self.axis3 = s.add_cylinder(
            **_CYL, name="/arm/link1/link2/axis3", radius=0.03, height=0.1, color=(60, 60, 60)
        )
        self.bar3 = s.add_cylinder(
            **_CYL, name="/arm/link1/link2/link3/bar", radius=0.02, height=0.4, color=L3
        )
        self.tool = s.add_icosphere(**_SPHERE, name="/arm/link1/link2/link3/ee", radius=0.018,
                                    color=_darker(L3))
        self.stroke = s.add_line_segments(
            "/arm/link1/stroke", points=np.zeros((5, 2, 3)), colors=_darker(L2, 0.8),
            thickness=2.0, thickness_units="screen",
        )
        self.stroke_label = s.add_label(
            "/arm/link1/stroke_label", "stroke of q₂", font_screen_scale=0.8, anchor="top-center"
        )
        self.coms = [
            s.add_icosphere(**_SPHERE, name=f"{frames[i]}/com", radius=0.026, color=_darker(c))
            for i, c in enumerate(LINK_COLORS)
        ]
        self.com_labels = [
            s.add_label(
                f"{frames[i]}/com/label",
                f"c{i + 1}".translate(SUBSCRIPT),
                position=(0.015, 0.015, 0.0),
                font_screen_scale=0.8,
                anchor="bottom-left",
            )
            for i in range(3)
        ]
        # Frames: 0 at the base, 1-3 of the DH table, each drawn as three arrows (x red, y green,
        # z blue); one instanced handle for frame 0 and one for the three DH frames (4 draw
        # calls instead of 16 for viser's frame meshes).
        self.frame0 = s.add_arrows(
            "/frames/0", points=_frame_arrows(np.eye(4)[None], FRAME0_LENGTH),
            colors=np.array(AXIS_COLORS, dtype=np.uint8),
            shaft_radius=0.007, head_radius=0.018, head_length=0.04,
        )
        self.frame0_labels = [
            s.add_label(
                f"/frames/0_{a}", f"{a}₀", position=p, font_screen_scale=1.0, anchor="center-center"
            )
            for a, p in (("x", (0.26, 0.0, 0.0)), ("y", (-0.05, 0.24, 0.0)),
                         ("z", (0.0, 0.0, 0.26)))
        ]
        self.dh_frames = s.add_arrows(
            "/frames/dh", points=_frame_arrows(np.tile(np.eye(4), (3, 1, 1)), DH_LENGTH),
            colors=np.array(AXIS_COLORS * 3, dtype=np.uint8),
            shaft_radius=0.004, head_radius=0.011, head_length=0.025,
        )
        self.dh_labels = [  # each DH frame i is fixed in link i
            s.add_label(
                f"{frames[i]}/dh_label", f"{i + 1}", font_screen_scale=0.8, anchor="top-right"
            )
            for i in range(3)
        ]
        # Gravity.
        self.gravity = s.add_arrows(
            "/vectors/gravity",
            points=np.zeros((1, 2, 3)),
            colors=VECTOR_COLORS["gravity"],
            shaft_radius=0.008,
            head_radius=0.022,
            head_length=0.05,
        )
        self.gravity_label = s.add_label("/vectors/gravity_label", "g", anchor="center-left")
        # Newton-Euler forces and moments.
        self.forces = s.add_arrows(
            "/vectors/forces",
            points=np.zeros((3, 2, 3)),
            colors=VECTOR_COLORS["force"],
            shaft_radius=0.008,
            head_radius=0.022,
            head_length=0.05,
        )
        self.force_labels = [
            s.add_label(
                f"/vectors/f{i + 1}", f"f{i + 1}".translate(SUBSCRIPT), anchor="center-left"
            )
            for i in range(3)
        ]
        self.arcs = s.add_line_segments(
            "/vectors/moments",
            points=np.zeros((3, 2, 3)),
            colors=VECTOR_COLORS["moment"],
            thickness=MOMENT_PX,
            thickness_units="screen",
        )
        self.arc_heads = s.add_arrows(
            "/vectors/moment_heads",
            points=np.zeros((3, 2, 3)),
            colors=VECTOR_COLORS["moment"],
            shaft_radius=0.001,
            head_radius=0.02,
            head_length=0.04,
        )
        self.moment_labels = [
            s.add_label(f"/vectors/tau{i + 1}", f"τ{i + 1}".translate(SUBSCRIPT),
                        anchor="center-center")
            for i in range(3)
        ]
        def com_arrows(kind: str) -> Any:  # one arrow per COM, hidden until asked for
            return s.add_arrows(f"/vectors/{kind}s", points=np.zeros((3, 2, 3)),
                                colors=VECTOR_COLORS[kind], shaft_radius=0.006,
                                head_radius=0.016, head_length=0.035, visible=False)

        self.velocities = com_arrows("velocity")
        self.accelerations = com_arrows("acceleration")
        self.trace = s.add_line_segments(
            "/trace",
            points=np.zeros((1, 2, 3)),
            colors=_darker(LINK_COLORS[2], 0.9),
            thickness=0.004,
            visible=False,
        )
        self.legend = s.add_label("/legend", "", anchor="bottom-left", font_screen_scale=0.85)

    # --- camera and theme ---------------------------------------------------------------
    def set_camera(self, cam: Camera) -> None:
        c = self.session.client.camera
        with self.session.client.atomic():
            c.up_direction = cam.up
            c.position = cam.position
            c.look_at = cam.look_at

    def reset_camera(self) -> None:
        """The book's face-on view for this tab's parameters and screen shape."""
        self.set_camera(default_camera(self.session.state.params, self._aspect()))

    def _aspect(self) -> float:
        try:
            return float(self.session.client.camera.aspect)
        except (AssertionError, ZeroDivisionError, AttributeError):  # not reported yet
            return 16 / 9

    def _on_first_camera(self, camera: Any) -> None:
        """The browser's first camera report gives the view's shape: a portrait tablet gets the
        portrait framing, unless the tab was opened on a given camera (a shared state)."""
        if self._framed:
            return
        self._framed = True
        if self.session.state.camera is None and self._aspect() < PORTRAIT_ASPECT:
            self.reset_camera()

    def set_theme(self, theme: str, presentation: bool) -> None:
        self._theme = theme
        self._presentation = presentation
        dark = theme == "dark"
        self._c.set(self.grid, "colors", np.array((55, 55, 60) if dark else (228, 228, 228),
                                                  dtype=np.uint8))
        self._c.set(self.grid_sections, "colors",
                    np.array((95, 95, 100) if dark else (185, 185, 185), dtype=np.uint8))
        k = 1.6 if presentation else 1.0
        for h, shaft, head, hl in (
            (self.forces, 0.008, 0.022, 0.05),
            (self.gravity, 0.008, 0.022, 0.05),
            (self.velocities, 0.006, 0.016, 0.035),
            (self.accelerations, 0.006, 0.016, 0.035),
            (self.arc_heads, 0.001, 0.02, 0.04),
        ):
            self._c.set(h, "shaft_radius", shaft * k)
            self._c.set(h, "head_radius", head * k)
            self._c.set(h, "head_length", hl * k)
        self._c.set(self.arcs, "thickness", MOMENT_PX * k)
        text = 1.45 if presentation else 1.0
        sizes = [(lab, 1.15) for lab in self.force_labels + self.moment_labels]
        sizes += [(lab, 0.9) for lab in self.com_labels + self.dh_labels + [self.stroke_label]]
        sizes += [(lab, 1.05) for lab in self.frame0_labels + [self.gravity_label, self.legend]]
        for lab, base in sizes:
            self._c.set(lab, "font_screen_scale", base * text)
        self.session.refresh()

    # --- update -------------------------------------------------------------------------
    def _segment(self, handle: Any, a: np.ndarray, b: np.ndarray, z: float = 0.0) -> None:
        pos, wxyz, length = _segment_pose(a, b)
        pos = pos + np.array([0.0, 0.0, z])
        self._c.set(handle, "position", pos)
        self._c.set(handle, "wxyz", wxyz)
        self._c.set(handle, "height", max(length, 1e-4))

    def _draw_links(self, g: LinkGeometry) -> None:
        """The parts of each link in its own frame (they change only with the parameters)."""
        c = self._c
        self._segment(self.sleeve, g.sleeve[0], g.sleeve[1])
        self._segment(self.rod, g.rod[0], g.rod[1])
        self._segment(self.bar3, g.bar3[0], g.bar3[1], z=0.012)
        c.set(self.axis3, "position", g.joint3 + np.array([0.0, 0.0, 0.012]))
        c.set(self.tool, "position", g.bar3[1] + np.array([0.0, 0.0, 0.012]))
        for i in range(3):
            c.set(self.coms[i], "position", g.com[i] + np.array([0.0, 0.0, 0.04]))
            c.set(self.dh_labels[i], "position", g.dh_origin[i] + np.array([-0.01, -0.01, 0.0]))
        # The stroke as a dimension line beside the slider axis: where joint 3 can be.
        side = np.array([0.0, -0.075, 0.0])
        tick = np.array([0.0, 0.025, 0.0])
        front = np.array([0.0, 0.0, 0.045])
        a, b = g.stroke[0] + front + side, g.stroke[1] + front + side
        c.set(
            self.stroke,
            "points",
            np.array(
                [[a, b], [a - tick, a + tick], [b - tick, b + tick],
                 [g.stroke[0] + front, a], [g.stroke[1] + front, b]],
                dtype=np.float32,
            ),
        )
        c.set(self.stroke_label, "position", (a + b) / 2 - 1.2 * tick)

    def update(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        st = snap.state
        p = st.params
        view = st.view
        geo = arm_geometry(st.q, p)
        c = self._c
        # The three link frames, then each part in its link's frame (``link_geometry``).
        for frame, (position, wxyz) in zip((self.link1, self.link2, self.link3),
                                           link_poses(st.q, p)):
            c.set(frame, "position", position)
            c.set(frame, "wxyz", wxyz)
        if p != self._params:
            self._params = p
            self._draw_links(link_geometry(p))
        # DH frames.
        show_frames = bool(view["show_frames"])
        for lab in self.dh_labels:
            c.set(lab, "visible", show_frames)
        c.set(self.dh_frames, "visible", show_frames)
        if show_frames:
            c.set(self.dh_frames, "points", _frame_arrows(np.asarray(geo.frames), DH_LENGTH))
        # Gravity arrow: −y0, to the left of the base, or a note that it is off.
        reach = p.l1 + p.q2_max + p.l3
        g_at = np.array([-0.55 * reach, 0.5 * reach, 0.0])
        show_g = bool(view["show_gravity"])
        c.set(self.gravity, "visible", show_g and not p.horizontal)
        c.set(
            self.gravity,
            "points",
            np.array([[g_at, g_at - np.array([0.0, 0.25, 0.0])]], dtype=np.float32),
        )
        c.set(self.gravity_label, "visible", show_g)
        c.set(self.gravity_label, "position", g_at + np.array([0.03, -0.12, 0.0]))
        c.set(
            self.gravity_label,
            "text",
            "gravity off (horizontal plane)" if p.horizontal else f"g = {p.g:.3g} m/s²",
        )
        # Newton-Euler forces f_i: on link i at its joint (1: base, 2: sleeve mouth, 3: joint 3).
        scale = arrow_scale(p) * (0.7 if self._presentation else 1.0)
        starts = np.array([geo.base, geo.sleeve_end, geo.joint3]) + np.array([0, 0, Z_FRONT])
        fw = np.asarray(snap.ne.f_world, dtype=float)
        ends = starts + fw / scale
        show_f = bool(view["show_forces"])
        c.set(self.forces, "visible", show_f)
        c.set(self.forces, "points", np.stack([starts, ends], axis=1).astype(np.float32))
        for i in range(3):
            mag = float(np.linalg.norm(fw[i]))
            c.set(self.force_labels[i], "visible", show_f)
            c.set(self.force_labels[i], "position", ends[i] + np.array([0.035, 0.0, 0.0]))
            c.set(self.force_labels[i], "text", f"f{i + 1}".translate(SUBSCRIPT) + f" {mag:.3g} N")
        # Moments τ_i about z0: arcs (quarter turn = moment_scale), τ_1, τ_2 about the base.
        mscale = moment_scale(p)
        tz = np.asarray(snap.ne.tau_world, dtype=float)[:, 2]
        centers = [geo.base, geo.base, geo.joint3]
        radii = [0.1, 0.16, 0.08]
        base_angle = math.atan2(geo.u1[1], geo.u1[0])
        starts_ang = [  # τ1 above link 1, τ2 below it, τ3 beside link 3
            base_angle + math.pi / 2,
            base_angle - math.pi / 2,
            math.atan2(geo.u13[1], geo.u13[0]) + math.pi / 2,
        ]
        segs, heads = [], []
        show_m = bool(view["show_moments"])
        for i in range(3):
            sweep = max(-1.9 * math.pi, min(1.9 * math.pi, (tz[i] / mscale) * math.pi / 2))
            center = centers[i] + np.array([0.0, 0.0, Z_FRONT])
            pts = arc_points(center, radii[i], starts_ang[i], sweep, n=28)
            segs.append(np.stack([pts[:-1], pts[1:]], axis=1))
            end = pts[-1]
            ang = starts_ang[i] + sweep
            tangent = np.sign(sweep) * np.array([-math.sin(ang), math.cos(ang), 0.0])
            if abs(sweep) < 1e-9:
                tangent = np.zeros(3)
            heads.append([end - 0.04 * tangent, end + 0.005 * tangent])
            lab = self.moment_labels[i]
            c.set(lab, "visible", show_m)
            # Outside the arc, on the ray through its end: clear of the joint and the base.
            out = np.array([math.cos(ang), math.sin(ang), 0.0])
            c.set(lab, "position", end + LABEL_OUT * out)
            c.set(lab, "anchor", "center-right" if out[0] < -0.3 else
                  "center-left" if out[0] > 0.3 else "center-center")
            c.set(lab, "text", f"τ{i + 1}".translate(SUBSCRIPT) + f" {tz[i]:+.3g} N·m")
        c.set(self.arcs, "visible", show_m)
        c.set(self.arc_heads, "visible", show_m)
        c.set(self.arcs, "points", np.concatenate(segs).astype(np.float32))
        c.set(self.arc_heads, "points", np.array(heads, dtype=np.float32))
        # COM velocities and accelerations.
        show_v, show_a = bool(view["show_velocities"]), bool(view["show_accelerations"])
        com = geo.com + np.array([0.0, 0.0, Z_FRONT])
        c.set(self.velocities, "visible", show_v)
        c.set(self.accelerations, "visible", show_a)
        if show_v:
            v = linear_jacobians(np.array(st.q), p) @ np.array(st.qd)
            c.set(
                self.velocities,
                "points",
                np.stack([com, com + v / VELOCITY_SCALE], axis=1).astype(np.float32),
            )
        if show_a:
            R0 = np.asarray(snap.ne.R_0, dtype=float)
            acc = np.einsum("nij,nj->ni", R0, np.asarray(snap.ne.a_c, dtype=float))
            c.set(
                self.accelerations,
                "points",
                np.stack([com, com + acc / ACCEL_SCALE], axis=1).astype(np.float32),
            )
        # End-effector trace of the simulation.
        hist = self.session.shown_history()  # a followed lecturer's, while following
        n = len(hist)
        show_t = (bool(view["show_trace"]) and n >= 2
                  and (snap.sim.active or hist is not self.session.history))
        c.set(self.trace, "visible", show_t)
        if show_t:
            pts = hist.end_effector(900)
            c.set(self.trace, "points", np.stack([pts[:-1], pts[1:]], axis=1))
        # Legend: the scales of every arrow layer.
        # The links named by colour first: colour is never the only way to tell them apart.
        parts = ["links: " + ", ".join(f"{i + 1} {name}"
                                       for i, name in enumerate(LINK_COLOR_NAMES))]
        if show_f:
            parts.append(f"forces f (red): 1 m of arrow = {scale:g} N")
        if show_m:
            parts.append(f"moments τ (purple arcs): quarter turn = {mscale:g} N·m")
        if show_v:
            parts.append(f"COM velocity (cyan): 1 m = {VELOCITY_SCALE:g} m/s")
        if show_a:
            parts.append(f"COM acceleration (pink): 1 m = {ACCEL_SCALE:g} m/s²")
        c.set(self.legend, "visible", bool(parts))
        c.set(self.legend, "text", "\n".join(parts))
        c.set(self.legend, "position", np.array([-0.55 * reach, -0.75 * reach, 0.0]))
