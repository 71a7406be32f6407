"""The 3D view of any serial arm other than the seed's RPR: ``ChainLayer``, the viser back end of
``app.drawing``'s DH chain (``ArmDrawing.chain``, ``forces``, ``moment_arcs``).

What is drawn, in frame 0: each link from frame origin to frame origin along its DH offsets (d
along z_{i−1}, then a along x_i, so a link with both shows its elbow), revolute joints' axes,
prismatic joints as a sleeve (in the colour of the link that carries it) with a rod sliding out
of it and their stroke as a dimension line beside the axis, each link's centre of mass, frame 0
and the DH frames 1..n, gravity, the Newton-Euler forces f_i at the joints and the moments τ_i
as arcs about their own axes, optional COM velocities and accelerations; labels name each link's
values, and links are coloured ``app.style.ARM_LINK_COLORS``. ``app.scene.ArmScene`` owns one
while such an arm is shown (the seed's RPR keeps the scene's own drawing) and gives it what it
shares: the property cache, the material and the arrows' sizes.

Like the seed's scene: one batched mesh of cylinders and one of cones, sized for the arm, whose
instances move by property assignments; a hidden instance has no area and sits far away.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from app.drawing import ArmDrawing, Arrows
from app.geometry import chain_geometry, is_planar, quat_z_to, unit_cone, unit_cylinder
from app.style import ARM_LINK_COLORS, VECTOR_COLORS
from rpr_core import Arm

__all__ = ["ChainLayer", "arrow_counts"]

SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
HIDDEN = 1e-6
HIDDEN_AT = (0.0, 0.0, -1e5)
ARC_SEGMENTS = 10
ARC_RADIUS = 0.0055  # [m]
STROKE_RADIUS = 0.003  # [m]
STROKE_SIDE = 0.075  # the stroke's dimension line sits this far beside the axis [m]
DH_LENGTH = 0.1  # [m]
LABEL_OUT = 0.09  # [m]
BASE_GREY = (90, 90, 90)
AXIS_GREY = (60, 60, 60)
# Radius [m] of each kind of part (app.geometry.Part).
RADII = {"link": 0.02, "axis": 0.03, "sleeve": 0.034, "rod": 0.017}
COM_RADIUS, TOOL_RADIUS = 0.026, 0.018


class _Cache(Protocol):
    def set(self, handle: Any, attr: str, value: Any) -> None: ...

    def forget(self, handle: Any) -> None: ...


def arrow_counts(n: int) -> dict[str, int]:
    """How many arrows of each kind an arm of ``n`` joints draws (frame 0, the DH frames 1..n,
    gravity, and one force, moment head, velocity and acceleration per link)."""
    return {"frame0": 3, "dh": 3 * n, "gravity": 1, "force": n, "moment": n, "velocity": n,
            "acceleration": n}


def _color(link: int) -> tuple[int, int, int]:
    """Link ``link`` (1..n)'s colour, the base's grey for 0."""
    return ARM_LINK_COLORS[link - 1] if link > 0 else BASE_GREY


def _darker(rgb: tuple[int, int, int], f: float = 0.6) -> tuple[int, int, int]:
    return (int(rgb[0] * f), int(rgb[1] * f), int(rgb[2] * f))


class _Instances:
    """Positions, orientations and scales of one batched mesh's instances."""

    def __init__(self, n: int) -> None:
        self.positions = np.tile(np.array(HIDDEN_AT, dtype=np.float32), (n, 1))
        self.wxyzs = np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (n, 1))
        self.scales = np.full((n, 3), HIDDEN, dtype=np.float32)

    def hide(self, i: int) -> None:
        self.positions[i] = HIDDEN_AT
        self.scales[i] = HIDDEN

    def segment(self, i: int, a: Any, b: Any, radius: float, radius2: float | None = None
                ) -> None:
        """A unit shape (along +z from its origin) from a to b, of ``radius`` [m]."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            self.hide(i)
            return
        r2 = radius if radius2 is None else radius2
        self.positions[i] = a
        self.wxyzs[i] = quat_z_to(b - a)
        self.scales[i] = (radius, r2, length)

    def commit(self, cache: _Cache, handle: Any) -> None:
        cache.set(handle, "batched_positions", self.positions)
        cache.set(handle, "batched_wxyzs", self.wxyzs)
        cache.set(handle, "batched_scales", self.scales)


class ChainLayer:
    """The nodes that draw one arm (``arm``, not the seed's) in a tab's scene.

    Parameters
    ----------
    scene : viser scene (``client.scene``)
    arm : Arm
    cache : object with ``set(handle, attr, value)``
        Assigns a property only when it changes (``app.scene``'s).
    material : mapping
        Keyword arguments of the batched meshes (material, shadows).
    arrows : mapping
        Kind -> ((shaft radius, head radius, head length) [m], ...), as ``app.scene.ARROWS``.
    """

    def __init__(self, scene: Any, arm: Arm, *, cache: _Cache, material: Mapping[str, Any],
                 arrows: Mapping[str, Any]) -> None:
        self.scene, self.arm, self._c = scene, arm, cache
        self.planar = is_planar(arm)
        self._sizes = {k: v[0] for k, v in arrows.items()}
        n = arm.n
        self.counts = arrow_counts(n)
        self.slots: dict[str, slice] = {}
        k = 0
        for kind, m in self.counts.items():
            self.slots[kind] = slice(k, k + m)
            k += m
        self.n_arrows = k
        n_prismatic = sum(j.type == "P" for j in arm.joints)
        # Cylinders: base, 3 parts per joint, n COMs, the tool, the arrows' shafts, 5 segments
        # per stroke, the arcs' segments.
        self.part0 = 1
        self.com0 = self.part0 + 3 * n
        self.tool = self.com0 + n
        self.shaft0 = self.tool + 1
        self.stroke0 = self.shaft0 + self.n_arrows
        self.arc0 = self.stroke0 + 5 * n_prismatic
        self.n_cylinders = self.arc0 + ARC_SEGMENTS * n
        self._cyl, self._cone = _Instances(self.n_cylinders), _Instances(self.n_arrows)
        self.scale = 1.0  # arrows and lines × this (presentation mode)
        # The force and moment values shown at the last update: (label, where it is drawn from);
        # ArmScene places them (app.label_layout).
        self.spots: list[tuple[Any, np.ndarray]] = []
        self._build(material)

    def _cylinder_colors(self) -> np.ndarray:
        parts = chain_geometry(self.arm, np.zeros(self.arm.n)).parts
        colors: list[tuple[int, int, int]] = [BASE_GREY]
        colors += [AXIS_GREY if p.kind == "axis" else _color(p.link) for p in parts]
        colors += [_darker(_color(i + 1)) for i in range(self.arm.n)]
        colors += [_darker(_color(self.arm.n))]
        colors += self._arrow_colors()
        colors += [_darker(_color(i + 1), 0.8) for i, j in enumerate(self.arm.joints)
                   if j.type == "P" for _ in range(5)]
        colors += [VECTOR_COLORS["moment"]] * (ARC_SEGMENTS * self.arm.n)
        return np.array(colors, dtype=np.uint8)

    def _arrow_colors(self) -> list[tuple[int, int, int]]:
        axes = [(220, 40, 40), (30, 160, 60), (40, 80, 220)]
        out: list[tuple[int, int, int]] = []
        for kind, m in self.counts.items():
            out += axes * (m // 3) if kind in ("frame0", "dh") else [VECTOR_COLORS[kind]] * m
        return out

    def _build(self, material: Mapping[str, Any]) -> None:
        s, n = self.scene, self.arm.n
        self.cylinders = s.add_batched_meshes_simple(
            "/chain/cylinders", *unit_cylinder(8), **material,
            batched_wxyzs=self._cyl.wxyzs, batched_positions=self._cyl.positions,
            batched_scales=self._cyl.scales, batched_colors=self._cylinder_colors(), lod="off")
        self.cones = s.add_batched_meshes_simple(
            "/chain/arrow_heads", *unit_cone(8), **material,
            batched_wxyzs=self._cone.wxyzs, batched_positions=self._cone.positions,
            batched_scales=self._cone.scales,
            batched_colors=np.array(self._arrow_colors(), dtype=np.uint8), lod="off")

        def labels(kind: str, text: str, anchor: str, count: int) -> list[Any]:
            return [s.add_label(f"/chain/{kind}{i + 1}", text.format(str(i + 1).translate(SUB)),
                                anchor=anchor, font_screen_scale=1.0) for i in range(count)]

        self.force_labels = labels("f", "f{}", "center-left", n)
        self.moment_labels = labels("tau", "τ{}", "center-left", n)
        self.com_labels = labels("c", "c{}", "bottom-left", n)
        self.dh_labels = [s.add_label(f"/chain/dh{i + 1}", f"{i + 1}", anchor="top-right",
                                      font_screen_scale=0.8) for i in range(n)]
        self.stroke_labels = [s.add_label(f"/chain/stroke{i + 1}",
                                          f"stroke of q{i + 1}".translate(SUB),
                                          anchor="top-center", font_screen_scale=0.8)
                              for i, j in enumerate(self.arm.joints) if j.type == "P"]
        self.gravity_label = s.add_label("/chain/gravity", "g", anchor="center-left")

    def fixed_labels(self) -> list[Any]:
        """The labels that stay where they are drawn (COMs, frames, strokes, gravity); the
        values of the forces and moments shown are ``spots`` (label, where it is drawn from),
        which ``app.scene.ArmScene`` moves clear of the others (``app.label_layout``)."""
        return [*self.com_labels, *self.dh_labels, *self.stroke_labels, self.gravity_label]

    def label_sizes(self) -> list[tuple[Any, float]]:
        """(label, base font scale) of every label, for ``ArmScene.set_theme``."""
        return ([(lab, 1.15) for lab in self.force_labels + self.moment_labels]
                + [(lab, 0.9) for lab in self.com_labels + self.dh_labels + self.stroke_labels]
                + [(self.gravity_label, 1.05)])

    def remove(self) -> None:
        """Take every node of this layer out of the scene."""
        for node in [self.cylinders, self.cones, self.gravity_label, *self.force_labels,
                     *self.moment_labels, *self.com_labels, *self.dh_labels,
                     *self.stroke_labels]:
            node.remove()
            self._c.forget(node)

    # --- update ---------------------------------------------------------------------------
    @staticmethod
    def front(toward: np.ndarray) -> np.ndarray:
        """Where arrows and labels sit relative to the links: 5 cm toward the viewer of the
        default view (in front of a planar arm's plane, as the seed's), so that a force along
        a link is not hidden inside it."""
        return 0.05 * toward

    def update(self, d: ArmDrawing, view: Mapping[str, Any], basis: tuple[np.ndarray, ...],
               gravity_at: np.ndarray) -> None:
        """Show the drawing ``d`` of this arm with the layers ``view`` asks for; ``basis``
        is the view's (right, up, toward the viewer), ``gravity_at`` the gravity arrow's tail."""
        front = self.front(basis[2])
        self.spots = []
        self._draw_arm(d, basis)
        self._draw_frames(d, bool(view["show_frames"]))
        self._draw_gravity(gravity_at, basis, bool(view["show_gravity"]))
        self._draw_forces(d, front, bool(view["show_forces"]), basis[0])
        self._draw_moments(d, front, bool(view["show_moments"]))
        self._draw_strokes(d, basis)
        for kind, arrows, key in (("velocity", d.velocities, "show_velocities"),
                                  ("acceleration", d.accelerations, "show_accelerations")):
            self._arrows(kind, _pairs(arrows, front) if view[key] else None)
        self._cyl.commit(self._c, self.cylinders)
        self._cone.commit(self._c, self.cones)

    def _arrows(self, kind: str, points: np.ndarray | None) -> None:
        """The arrows of ``kind`` (shape (m, 2, 3) [m], or None: hidden): shafts and heads."""
        shaft, head, head_len = (v * self.scale for v in self._sizes[kind])
        for j, i in enumerate(range(self.slots[kind].start, self.slots[kind].stop)):
            a = None if points is None else np.asarray(points[j][0], dtype=float)
            b = None if points is None else np.asarray(points[j][1], dtype=float)
            if a is None or b is None or float(np.linalg.norm(b - a)) < 1e-6:
                self._cyl.hide(self.shaft0 + i)
                self._cone.hide(i)
                continue
            length = float(np.linalg.norm(b - a))
            h = min(head_len, length)
            u = (b - a) / length
            if shaft > 0 and length - h > 1e-6:
                self._cyl.segment(self.shaft0 + i, a, b - h * u, shaft)
            else:
                self._cyl.hide(self.shaft0 + i)
            self._cone.segment(i, b - h * u, b, head)

    def _draw_arm(self, d: ArmDrawing, basis: tuple[np.ndarray, ...]) -> None:
        """The base, the links, axes, sleeves and rods, the COMs and the tool; the COM labels."""
        c = d.chain
        down = -basis[2] if self.planar else -basis[1]
        self._cyl.segment(0, c.origins[0] + 0.04 * down, c.origins[0] + 0.14 * down, 0.06)
        for j, part in enumerate(c.parts):
            self._cyl.segment(self.part0 + j, part.a, part.b, RADII[part.kind])
        toward = basis[2]
        for i, com in enumerate(c.com):
            # A short cylinder toward the viewer: a disc face-on, a blob in 3D.
            self._cyl.segment(self.com0 + i, com - 0.012 * toward, com + 0.012 * toward,
                              COM_RADIUS)
            self._c.set(self.com_labels[i], "position",
                        com + 0.02 * basis[0] + 0.02 * basis[1] + 0.03 * toward)
        tip = c.origins[-1]
        self._cyl.segment(self.tool, tip - 0.012 * toward, tip + 0.012 * toward,
                          TOOL_RADIUS)

    def _draw_frames(self, d: ArmDrawing, show: bool) -> None:
        """Frame 0 at the base (always), the DH frames 1..n (x red, y green, z blue)."""
        frames = d.chain.frames
        self._arrows("frame0", _axes(frames[:1], 0.22))
        self._arrows("dh", _axes(frames[1:], DH_LENGTH) if show else None)
        for i, lab in enumerate(self.dh_labels):
            self._c.set(lab, "visible", show)
            self._c.set(lab, "position", frames[i + 1, :3, 3] - 0.01 * frames[i + 1, :3, 0]
                        - 0.01 * frames[i + 1, :3, 1])

    def _draw_gravity(self, at: np.ndarray, basis: tuple[np.ndarray, ...], show: bool) -> None:
        """The gravity arrow, 0.25 m along g, or a note that there is none."""
        g = np.asarray(self.arm.gravity, dtype=float)
        mag = float(np.linalg.norm(g))
        on = show and mag > 0
        self._arrows("gravity", np.array([[at, at + 0.25 * g / mag]]) if on else None)
        self._c.set(self.gravity_label, "visible", show)
        self._c.set(self.gravity_label, "position",
                    at + 0.03 * basis[0] + (0.12 * g / mag if mag > 0 else 0.0))
        self._c.set(self.gravity_label, "text", f"g = {mag:.3g} m/s²" if mag > 0
                    else "gravity off")

    def _draw_forces(self, d: ArmDrawing, front: np.ndarray, show: bool,
                     right: np.ndarray) -> None:
        """The Newton-Euler forces f_i, each on link i at its joint, with its magnitude."""
        pts = _pairs(d.forces, front)
        self._arrows("force", pts if show else None)
        for i, mag in enumerate(d.forces.magnitude):
            lab = self.force_labels[i]
            self._c.set(lab, "visible", show)
            if show:
                self.spots.append((lab, pts[i, 1] + 0.035 * right))
            self._c.set(lab, "text", f"f{i + 1}".translate(SUB) + f" {float(mag):.3g} N")

    def _draw_moments(self, d: ArmDrawing, front: np.ndarray, show: bool) -> None:
        """The moments τ_i as arcs about their axes, with a head, and their labels."""
        m = d.moment_arcs
        heads = np.zeros((len(m.value), 2, 3))
        for i in range(len(m.value)):
            pts = m.points(i, ARC_SEGMENTS + 1) + front
            for j in range(ARC_SEGMENTS):
                if show:
                    self._cyl.segment(self.arc0 + i * ARC_SEGMENTS + j, pts[j], pts[j + 1],
                                      ARC_RADIUS * self.scale)
                else:
                    self._cyl.hide(self.arc0 + i * ARC_SEGMENTS + j)
            tangent = m.end_tangent(i)
            heads[i] = (pts[-1] - 0.04 * tangent, pts[-1] + 0.005 * tangent)
            out = pts[-1] - m.center[i] - front
            out = out / max(float(np.linalg.norm(out)), 1e-12)
            lab = self.moment_labels[i]
            self._c.set(lab, "visible", show)
            if show:
                self.spots.append((lab, pts[-1] + LABEL_OUT * out))
            self._c.set(lab, "text", f"τ{i + 1}".translate(SUB) + f" {m.value[i]:+.3g} N·m")
        self._arrows("moment", heads if show else None)

    def _draw_strokes(self, d: ArmDrawing, basis: tuple[np.ndarray, ...]) -> None:
        """Each prismatic joint's stroke as a dimension line beside its axis, and its label."""
        for k, (i, lo, hi) in enumerate(d.chain.strokes):
            axis = d.chain.axes[i - 1]
            side = np.cross(basis[2], axis)
            if np.linalg.norm(side) < 1e-9:
                side = basis[0]
            side = side / np.linalg.norm(side)
            off, tick = -STROKE_SIDE * side, 0.025 * side
            a, b = lo + off, hi + off
            segments = ((a, b), (a - tick, a + tick), (b - tick, b + tick), (lo, a), (hi, b))
            for j, (s0, s1) in enumerate(segments):
                self._cyl.segment(self.stroke0 + 5 * k + j, s0, s1, STROKE_RADIUS * self.scale)
            self._c.set(self.stroke_labels[k], "position", (a + b) / 2 + 1.6 * off)


def _pairs(arrows: Arrows, front: np.ndarray) -> np.ndarray:
    """``arrows`` as (tail, tip) pairs, moved by ``front``, shape (n, 2, 3) [m]."""
    tail = arrows.tail + front
    return np.stack([tail, tail + arrows.vector], axis=1)


def _axes(T: np.ndarray, length: float) -> np.ndarray:
    """Arrows along the x, y, z axes of frames T (N, 4, 4): shape (3·N, 2, 3) [m]."""
    origin = T[:, :3, 3]
    tips = origin[:, None, :] + length * np.swapaxes(T[:, :3, :3], 1, 2)
    return np.stack([np.repeat(origin, 3, axis=0), tips.reshape(-1, 3)], axis=1)
