"""Where the 3D scene and the figures put things: pure functions of (q, params) over
``rpr_core.kinematics`` for the seed's RPR, of (arm, q) over ``rpr_core.Arm`` for any serial arm
(``chain_geometry``, ``arm_reach`` of an ``Arm``).

Frame 0 has x0 to the right, y0 up, z0 toward the viewer (seed). Link 1 is a sleeve from the base
joint along the direction (c1, s1) to distance l1; link 2 is a rod sliding in it whose outer end
is joint 3 at distance l1 + q2 (the seed's COM of link 2 sits there too); the stroke of joint 2 is
the segment l1 + [q2_min, q2_max] of that axis; link 3 runs from joint 3 to the end effector,
length l3, at angle q1 + q3.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rpr_core import Arm, RPRParams, com_positions, frame_transforms

__all__ = [
    "FREE_STROKE",
    "ArmGeometry",
    "ChainGeometry",
    "Part",
    "chain_geometry",
    "chain_reach",
    "is_planar",
    "view_basis",
    "workspace_points",
    "joint_range",
    "arc_points",
    "arm_geometry",
    "arm_reach",
    "LinkGeometry",
    "link_geometry",
    "link_poses",
    "nice_ceil",
    "quat_about_z",
    "quat_from_matrix",
    "quat_z_to",
    "segment_pose",
    "unit_cone",
    "unit_cylinder",
]

ROD_FRACTION = 0.8  # length of the rod of link 2 as a fraction of l1 (it stays in the sleeve)


FREE_STROKE = (0.0, 0.5)  # the stroke drawn for a prismatic joint without limits [m]


def arm_reach(params: RPRParams | Arm) -> float:
    """The arm at its longest [m]. Sizes the 3D view's framing, its moment scale and a figure's
    lengths.

    For the seed's RPR (its ``RPRParams``, or the ``Arm`` built from them): l1, the longest
    stroke of joint 2 either way, and l3. For any other ``Arm``: ``chain_reach``.

    >>> round(arm_reach(RPRParams(l1=0.5, l3=0.4, q2_min=-0.1, q2_max=0.3)), 12)
    1.2
    """
    if isinstance(params, Arm):
        return chain_reach(params) if params.rpr is None else arm_reach(params.rpr)
    return params.l1 + max(abs(params.q2_max), abs(params.q2_min)) + params.l3


def joint_range(arm: Arm, i: int) -> tuple[float, float] | None:
    """The stroke [lo, hi] [m] of joint ``i`` (0-based) if it is prismatic (its limits, else
    ``FREE_STROKE``); None for a revolute joint (any angle)."""
    if arm.joints[i].type != "P":
        return None
    lim = arm.limits[i] if arm.limits is not None else None
    return (float(lim[0]), float(lim[1])) if lim is not None else FREE_STROKE


def chain_reach(arm: Arm) -> float:
    """An upper bound [m] of the distance from the base of every frame origin, elbow and COM of
    ``arm`` over its joint ranges (``joint_range``), by the triangle inequality along the DH
    chain: o_i − o_{i−1} = d_i z_{i−1} + a_i x_i and c_i − o_{i−1} = d_i z_{i−1} + R_0^i (a_i e_x
    + r_ci) (Spong, Hutchinson & Vidyasagar, Sec. 3.2), with d_i at its largest |d_i + q_i| over
    the stroke of a prismatic joint. For the seed's RPR it equals l1 + max|q2| + l3.

    >>> round(chain_reach(Arm.preset("planar-rr")), 12)
    0.9
    """
    total = best = 0.0
    for i, (joint, link) in enumerate(zip(arm.joints, arm.links)):
        rng = joint_range(arm, i)
        d = abs(joint.d) if rng is None else max(abs(joint.d + rng[0]), abs(joint.d + rng[1]))
        com = float(np.linalg.norm(np.array([joint.a, 0.0, 0.0]) + np.asarray(link.com)))
        best = max(best, total + d + com)
        total += d + abs(joint.a)
        best = max(best, total)
    return best


@dataclass(frozen=True)
class ArmGeometry:
    """Points [m] of the arm at one state, all in frame 0, each shape (3,)."""

    base: np.ndarray  # joint 1 (and frame 1's origin)
    sleeve_end: np.ndarray  # end of link 1's sleeve, at l1 along the slider axis
    rod_start: np.ndarray  # inner end of link 2's rod
    joint3: np.ndarray  # joint 3 = outer end of the rod, at l1 + q2
    ee: np.ndarray  # end effector, origin of frame 3
    stroke: tuple[np.ndarray, np.ndarray]  # where joint 3 can be: l1 + q2_min ... l1 + q2_max
    com: np.ndarray  # shape (3, 3): COM of link i+1 in row i
    frames: np.ndarray  # shape (3, 4, 4): T_0^1, T_0^2, T_0^3
    u1: np.ndarray  # slider axis direction (c1, s1, 0)
    u13: np.ndarray  # link 3 direction (c13, s13, 0)


def arm_geometry(q: Any, params: RPRParams, *, frames: np.ndarray | None = None,
                 com: np.ndarray | None = None) -> ArmGeometry:
    """The arm's points at ``q`` (shape (3,)) for ``params``.

    ``frames`` (T_0^i, shape (3, 4, 4)) and ``com`` (shape (3, 3)) at ``q``, when the caller has
    them already (``rpr_core.quantities.Quantities``), are used instead of computed again.
    """
    q1, q2, q3 = (float(v) for v in q)
    u1 = np.array([math.cos(q1), math.sin(q1), 0.0])
    u13 = np.array([math.cos(q1 + q3), math.sin(q1 + q3), 0.0])
    T = frame_transforms(np.array([q1, q2, q3]), params) if frames is None else frames
    base = np.zeros(3)
    joint3 = (params.l1 + q2) * u1
    rod_len = ROD_FRACTION * params.l1
    return ArmGeometry(
        base=base,
        sleeve_end=params.l1 * u1,
        rod_start=joint3 - rod_len * u1,
        joint3=joint3,
        ee=T[2, :3, 3].copy(),
        stroke=((params.l1 + params.q2_min) * u1, (params.l1 + params.q2_max) * u1),
        com=com_positions(np.array([q1, q2, q3]), params) if com is None else com,
        frames=T,
        u1=u1,
        u13=u13,
    )


@dataclass(frozen=True)
class LinkGeometry:
    """The arm's parts in their own links' frames [m], each point shape (3,).

    The scene draws the arm as a kinematic tree: link 1's frame is frame 0 turned by q1 about z0;
    link 2's is link 1's slid by q2 along its x axis (the slider axis); link 3's sits at x = l1
    in link 2's (joint 3) turned by q3 about z. At q = 0 all three coincide with frame 0 up to
    that shift, so each part is where ``arm_geometry`` puts it at q = 0.
    """

    sleeve: tuple[np.ndarray, np.ndarray]  # link 1
    stroke: tuple[np.ndarray, np.ndarray]  # link 1: where joint 3 can be
    rod: tuple[np.ndarray, np.ndarray]  # link 2
    joint3: np.ndarray  # link 2
    bar3: tuple[np.ndarray, np.ndarray]  # link 3: joint 3 to the end effector
    com: tuple[np.ndarray, np.ndarray, np.ndarray]  # COM i in link i's frame
    dh_origin: tuple[np.ndarray, np.ndarray, np.ndarray]  # origin of DH frame i in link i's


def link_geometry(params: RPRParams) -> LinkGeometry:
    """Where each part sits in its link's frame (``LinkGeometry``)."""
    g = arm_geometry((0.0, 0.0, 0.0), params)
    to3 = -g.joint3  # frame 0 at q = 0 → link 3's frame
    return LinkGeometry(
        sleeve=(g.base, g.sleeve_end),
        stroke=g.stroke,
        rod=(g.rod_start, g.joint3),
        joint3=g.joint3,
        bar3=(g.joint3 + to3, g.ee + to3),
        com=(g.com[0], g.com[1], g.com[2] + to3),
        dh_origin=(g.frames[0][:3, 3], g.frames[1][:3, 3], g.frames[2][:3, 3] + to3),
    )


def link_poses(q: Any, params: RPRParams) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """(position, wxyz) of the three link frames of ``LinkGeometry``, each in its parent's frame
    (frame 0, link 1, link 2) at ``q``."""
    q1, q2, q3 = (float(v) for v in q)
    still = np.array([1.0, 0.0, 0.0, 0.0])
    return ((np.zeros(3), quat_about_z(q1)),
            (np.array([q2, 0.0, 0.0]), still),
            (np.array([params.l1, 0.0, 0.0]), quat_about_z(q3)))


def quat_about_z(angle: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a turn by ``angle`` [rad] about z."""
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix R, shape (3, 3)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    qv = np.array([w, x, y, z])
    return qv / np.linalg.norm(qv)


def quat_z_to(direction: Any) -> np.ndarray:
    """Quaternion (w, x, y, z) of the shortest rotation taking +z onto ``direction``."""
    d = np.asarray(direction, dtype=float)
    n = float(np.linalg.norm(d))
    if n == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    d = d / n
    # q = (1 + z·d, z × d), normalized; z × d = (-d_y, d_x, 0).
    w = 1.0 + d[2]
    if w < 1e-9:  # d = -z: half turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    qv = np.array([w, -d[1], d[0], 0.0])
    return qv / np.linalg.norm(qv)


def segment_pose(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """Pose of a z-aligned, centred cylinder spanning a → b: (position, wxyz, length)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return (a + b) / 2.0, quat_z_to(b - a), float(np.linalg.norm(b - a))


def nice_ceil(x: float) -> float:
    """Smallest of 1, 2, 5 × 10^k that is >= x (x > 0); 1.0 when there is nothing to scale.

    Every arrow scale is one: an arrow of ``v / s`` metres stands for ``v``, and
    ``nice_ceil(largest / length)`` keeps the longest arrow at most ``length`` metres.

    >>> nice_ceil(147.0), nice_ceil(0.3), nice_ceil(20.0)
    (200.0, 0.5, 20.0)
    """
    if not (x > 0 and math.isfinite(x)):
        return 1.0
    k = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        v = m * 10.0**k
        if v >= x * (1 - 1e-12):
            return float(f"{v:.12g}")
    return float(f"{10.0 ** (k + 1):.12g}")  # pragma: no cover


def arc_points(center: Any, radius: float, start_angle: float, sweep: float,
               n: int = 24) -> np.ndarray:
    """Points of a circular arc in the x0-y0 plane (z of ``center``), shape (n, 3)."""
    c = np.asarray(center, dtype=float)
    ang = start_angle + np.linspace(0.0, sweep, n)
    return np.stack([c[0] + radius * np.cos(ang), c[1] + radius * np.sin(ang),
                     np.full(n, c[2])], axis=-1)


# --- unit shapes for batched meshes: each from its origin along +z, radius 1 ----------------
def unit_cylinder(sides: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder of radius 1 from z = 0 to z = 1: (vertices (V, 3), faces (F, 3)).

    Scaled by (r, r, length) and turned onto a segment's direction it draws the segment.

    >>> v, f = unit_cylinder(16)
    >>> v.shape, f.shape, float(v[:, 2].min()), float(v[:, 2].max())
    ((66, 3), (64, 3), 0.0, 1.0)
    """
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    # Side rings and cap rings apart, so that the caps get flat normals from viser's shading.
    bottom = np.column_stack([ring, np.zeros(sides)])
    top = np.column_stack([ring, np.ones(sides)])
    verts = np.concatenate([bottom, top, bottom, top, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])
    i = np.arange(sides)
    j = (i + 1) % sides
    b, t = 2 * sides, 3 * sides  # the caps' own rings
    c0, c1 = 4 * sides, 4 * sides + 1
    faces = np.concatenate([
        np.stack([i, j, sides + j], axis=-1), np.stack([i, sides + j, sides + i], axis=-1),
        np.stack([np.full(sides, c0), b + j, b + i], axis=-1),
        np.stack([np.full(sides, c1), t + i, t + j], axis=-1),
    ])
    return verts.astype(np.float32), faces.astype(np.uint32)


def unit_cone(sides: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed cone, base of radius 1 at z = 0, tip at z = 1 (an arrow head):
    (vertices (V, 3), faces (F, 3))."""
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(sides)])
    verts = np.concatenate([ring, [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]])
    i = np.arange(sides)
    j = (i + 1) % sides
    tip, c0 = sides, sides + 1
    faces = np.concatenate([np.stack([i, j, np.full(sides, tip)], axis=-1),
                            np.stack([np.full(sides, c0), j, i], axis=-1)])
    return verts.astype(np.float32), faces.astype(np.uint32)



# --- any serial arm: the DH chain as parts --------------------------------------------------
AXIS_HALF = 0.055  # a revolute joint's axis is drawn this far either side of its origin [m]
ROD_SHARE = 0.8  # a prismatic joint's rod is this share of its sleeve long


@dataclass(frozen=True)
class Part:
    """One straight piece of the drawn arm, from ``a`` to ``b`` (each shape (3,), frame 0 [m]).

    ``kind`` is "link" (the d or a offset of a DH row), "axis" (a revolute joint's axis),
    "sleeve" (the guide of a prismatic joint, fixed in the link before it) or "rod" (the part of
    a prismatic joint's link that slides in it); ``link`` is the link it belongs to, 1..n, or
    0 for the base.
    """

    kind: str
    link: int
    a: np.ndarray
    b: np.ndarray


@dataclass(frozen=True, eq=False)
class ChainGeometry:
    """Points [m] of any serial arm at one state, in frame 0.

    Joint i (1-based) turns or slides about z_{i−1} at the origin o_{i−1} of frame i−1; link i
    runs from o_{i−1} along z_{i−1} by d_i to its elbow e_i, then along x_i by a_i to o_i
    (standard DH, A_i = Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i)).

    Attributes
    ----------
    frames : ndarray, shape (n+1, 4, 4)
        T_0^i, i = 0..n.
    origins : ndarray, shape (n+1, 3)
        o_0..o_n (o_n: the end effector).
    elbows : ndarray, shape (n, 3)
        e_i = o_{i−1} + d_i z_{i−1}.
    com : ndarray, shape (n, 3)
    axes : ndarray, shape (n, 3)
        Unit axis z_{i−1} of joint i.
    joints : ndarray, shape (n, 3)
        Where link i meets link i−1: o_{i−1} for a revolute joint, the sleeve's mouth (the
        near end of the stroke) for a prismatic one; the force f_i acts there.
    parts : tuple of Part
        Three per joint, in joint order, the same kinds at every q (a part may have length
        0, e.g. a link with no d offset).
    strokes : tuple of (int, ndarray, ndarray)
        For each prismatic joint i (1-based): where its elbow can be, the points at the two
        ends of its stroke.
    """

    frames: np.ndarray
    origins: np.ndarray
    elbows: np.ndarray
    com: np.ndarray
    axes: np.ndarray
    joints: np.ndarray
    parts: tuple[Part, ...]
    strokes: tuple[tuple[int, np.ndarray, np.ndarray], ...]

    @property
    def n(self) -> int:
        return len(self.com)

    def points(self) -> np.ndarray:
        """Every point of the arm drawn (origins, elbows, COMs, the parts' ends), (N, 3)."""
        ends = [p.a for p in self.parts] + [p.b for p in self.parts]
        return np.concatenate([self.origins, self.elbows, self.com, np.array(ends)])


def chain_geometry(arm: Arm, q: Any, *, frames: np.ndarray | None = None,
                   com: np.ndarray | None = None) -> ChainGeometry:
    """The parts of ``arm`` at ``q`` (shape (n,)): ``ChainGeometry``.

    ``frames`` (T_0^i, i = 0..n, shape (n+1, 4, 4)) and ``com`` (shape (n, 3)) at ``q`` are used
    when the caller has them.
    """
    qv = np.asarray(q, dtype=float).reshape(arm.n)
    T = np.asarray(arm.frame_transforms(qv) if frames is None else frames, dtype=float)
    c = np.asarray(arm.com_positions(qv) if com is None else com, dtype=float)
    origins = T[:, :3, 3].copy()
    axes = T[:-1, :3, 2].copy()
    parts: list[Part] = []
    strokes: list[tuple[int, np.ndarray, np.ndarray]] = []
    elbows, joints = np.zeros((arm.n, 3)), np.zeros((arm.n, 3))
    for i, joint in enumerate(arm.joints):
        o, z = origins[i], axes[i]
        d = joint.d + (qv[i] if joint.type == "P" else 0.0)
        elbows[i] = o + d * z
        joints[i] = o
        rng = joint_range(arm, i)
        if rng is None:
            parts.append(Part("axis", i, o - AXIS_HALF * z, o + AXIS_HALF * z))
            parts.append(Part("link", i + 1, o, elbows[i]))
        else:
            joints[i] = _prismatic(parts, strokes, i, o=o, z=z, d=joint.d, rng=rng,
                                   elbow=elbows[i])
        parts.append(Part("link", i + 1, elbows[i], origins[i + 1]))
    return ChainGeometry(frames=T, origins=origins, elbows=elbows, com=c, axes=axes,
                         joints=joints, parts=tuple(parts), strokes=tuple(strokes))


def _prismatic(parts: list[Part], strokes: list[tuple[int, np.ndarray, np.ndarray]], i: int,
               *, o: np.ndarray, z: np.ndarray, d: float, rng: tuple[float, float],
               elbow: np.ndarray) -> np.ndarray:
    """The sleeve, rod and stroke of prismatic joint i+1 (0-based ``i``); returns the mouth.

    The sleeve (link i's) ends at the mouth, the near end of the stroke d + lo; it starts at
    o_{i−1} or, when that is nearer than the stroke is long, a stroke before the mouth. The rod
    (link i+1's) ends at the elbow, ``ROD_SHARE`` of the sleeve long.
    """
    lo, hi = d + rng[0], d + rng[1]
    stroke = max(hi - lo, 1e-3)
    start = 0.0 if abs(lo) >= stroke else lo - math.copysign(stroke, lo if lo else 1.0)
    mouth = o + lo * z
    parts.append(Part("sleeve", i, o + start * z, mouth))
    parts.append(Part("rod", i + 1, elbow - ROD_SHARE * abs(lo - start) * z, elbow))
    strokes.append((i + 1, mouth, o + hi * z))
    return mouth


def is_planar(arm: Arm) -> bool:
    """Whether every frame origin and COM of ``arm`` stays in the x0-y0 plane and gravity lies
    in it, at a few fixed poses (then the book's face-on view shows all of the arm).

    >>> is_planar(Arm.preset("planar-rr")), is_planar(Arm.preset("scara"))
    (True, False)
    """
    return _planar(arm)


@functools.lru_cache(maxsize=64)
def _planar(arm: Arm) -> bool:
    rng = np.random.default_rng(7)
    q = rng.uniform(-2.0, 2.0, size=(5, arm.n))
    pts = np.concatenate([arm.joint_positions(q).reshape(-1, 3),
                          arm.com_positions(q).reshape(-1, 3)])
    tol = 1e-9 * max(chain_reach(arm), 1.0)
    return bool(np.all(np.abs(pts[:, 2]) <= tol) and abs(arm.gravity[2]) <= 1e-12)


def workspace_points(arm: Arm) -> np.ndarray:
    """Frame origins and COMs of ``arm`` over a grid of its joint ranges (revolute joints at
    every 60°, prismatic ones at both ends of their strokes), shape (N, 3) [m]: what a view of
    every pose must show."""
    return _workspace(arm)


@functools.lru_cache(maxsize=64)
def _workspace(arm: Arm) -> np.ndarray:
    axes = []
    for i in range(arm.n):
        rng = joint_range(arm, i)
        axes.append(np.linspace(0.0, 2 * math.pi, 6, endpoint=False) if rng is None
                    else np.array(rng))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, arm.n)
    pts = np.concatenate([arm.joint_positions(grid).reshape(-1, 3),
                          arm.com_positions(grid).reshape(-1, 3)])
    out = np.unique(np.round(pts, 9), axis=0)
    out.setflags(write=False)
    return out


# The 3D view of an arm that leaves the plane: from in front (−e2), a little from the right
# (e1) and above (up), in the arm's basis (``view_basis``).
VIEW_FROM = (0.55, -1.5, 0.85)


def view_basis(arm: Arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, toward the viewer) of the default view of ``arm``, unit vectors in frame 0
    (up is the world's: the view looks down on it, so it is not quite the screen's up).

    A planar arm (and the seed's) is seen face-on: x0, y0, z0. Any other is seen from
    ``VIEW_FROM`` with "up" against gravity (z0 without gravity) and e1 the direction across
    up in which the arm reaches farthest at q = 0 (seen side-on, it points to the right), or
    the axis of frame 0 least along up when it reaches straight up.
    """
    if arm.rpr is not None or is_planar(arm):
        return np.eye(3)[0], np.eye(3)[1], np.eye(3)[2]
    return _spatial_basis(arm)


@functools.lru_cache(maxsize=64)
def _spatial_basis(arm: Arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g = np.asarray(arm.gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.eye(3)[2]
    pts = np.concatenate([arm.joint_positions(np.zeros(arm.n)), arm.com_positions(np.zeros(arm.n))])
    across = pts - np.outer(pts @ up, up)
    far = across[int(np.argmax(np.linalg.norm(across, axis=1)))]
    e1 = far if np.linalg.norm(far) > 1e-6 else np.eye(3)[int(np.argmin(np.abs(up)))]
    e1 = e1 - (e1 @ up) * up
    e1 /= np.linalg.norm(e1)
    toward = VIEW_FROM[0] * e1 + VIEW_FROM[1] * np.cross(up, e1) + VIEW_FROM[2] * up
    toward /= np.linalg.norm(toward)
    right = np.cross(-toward, up)
    right /= np.linalg.norm(right)
    return right, up, toward
