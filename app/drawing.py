"""The arm as a drawing: its points, arrows, arcs and their scales at one state.

One model, two thin back ends: ``app.scene`` draws it with viser, ``app.export.figures`` with
matplotlib. Everything is in frame 0 (x0 right, y0 up, z0 toward the viewer) [m]; no drawing
library here. Any serial arm (``rpr_core.Arm``) has its DH chain (``ArmDrawing.chain``), forces
at its joints and moment arcs about each moment's own axis (``ArmDrawing.moment_arcs``); the
seed's RPR keeps, besides, the seed's own picture of a sleeve and a rod (``ArmDrawing.geo``) and
its moments about z0 (``ArmDrawing.moments``), drawn as they always were. The numbers come from one
``rpr_core.quantities.Quantities`` (the display's snapshot, or the state a figure is made of),
so the scene, the panels and the figures show the same forces.

What differs between the back ends is a choice, not a computation: the 3D view keeps one scale per
arm (``screen_scales``), so that arrows grow and shrink as the arm moves; a printed figure is read
on its own and picks round scales that make its longest arrow a set share of the arm's reach
(``print_scales``).

Examples
--------
>>> from rpr_core import RPRParams
>>> from rpr_core.quantities import quantities_at
>>> x = quantities_at((0.0, 0.1, 0.0), (0, 0, 0), (0, 0, 0), RPRParams())
>>> d = arm_drawing(x, screen_scales(x.params))
>>> bool(np.allclose(d.forces.tail[2], d.geo.joint3))  # f_3 acts on link 3 at joint 3
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.geometry import (
    ArmGeometry,
    ChainGeometry,
    arm_geometry,
    arm_reach,
    chain_geometry,
    nice_ceil,
)
from rpr_core import Arm, RPRParams
from rpr_core._lazy import lazy
from rpr_core.quantities import Quantities

__all__ = [
    "ACCEL_SCALE",
    "MAX_SWEEP",
    "PRINT_ARCS",
    "SCREEN_ARCS",
    "VELOCITY_SCALE",
    "ArcLayout",
    "Arcs",
    "ArmDrawing",
    "arc_sweep",
    "Arrows",
    "SpatialArcs",
    "Scales",
    "arm_drawing",
    "arrow_scale",
    "moment_scale",
    "print_scales",
    "screen_scales",
]

VELOCITY_SCALE = 2.0  # [m/s] per metre of arrow in the 3D view
ACCEL_SCALE = 10.0  # [m/s²] per metre of arrow in the 3D view
MAX_SWEEP = 1.9 * math.pi  # an arc never closes on itself [rad]
# A figure's scales: its longest arrow about this share of the reach, and its largest moment's
# arc at most this many quarter turns.
FORCE_LENGTH = 0.4
KINEMATIC_LENGTH = 0.3
MOMENT_QUARTERS = 3.0


@dataclass(frozen=True)
class Scales:
    """How long an arrow or an arc is drawn for a value.

    Attributes
    ----------
    force : float
        [N] per metre of force arrow.
    moment : float
        [N·m] per quarter turn of moment arc.
    velocity, acceleration : float
        [m/s] and [m/s²] per metre of arrow.
    """

    force: float
    moment: float
    velocity: float
    acceleration: float


@dataclass(frozen=True)
class ArcLayout:
    """Where the moment arcs of τ_1, τ_2 (about the base) and τ_3 (about joint 3) sit.

    ``radii`` [m], or per metre of reach when ``per_reach``; each arc starts a quarter turn
    ahead of its link (``side`` +1) or behind it (−1).
    """

    radii: tuple[float, float, float]
    sides: tuple[int, int, int]
    per_reach: bool = False


SCREEN_ARCS = ArcLayout(radii=(0.1, 0.16, 0.08), sides=(1, -1, 1))  # τ2 below link 1
PRINT_ARCS = ArcLayout(radii=(0.10, 0.16, 0.09), sides=(1, 1, 1), per_reach=True)


@dataclass(frozen=True, eq=False)
class Arrows:
    """Arrows from ``tail`` (shape (n, 3) [m]) for ``value`` (shape (n, 3), in the layer's unit),
    ``scale`` units per metre of arrow."""

    tail: np.ndarray
    value: np.ndarray
    scale: float

    @property
    def vector(self) -> np.ndarray:
        """The arrows as drawn, tail to tip, shape (n, 3) [m]."""
        return self.value / self.scale

    @property
    def tip(self) -> np.ndarray:
        return self.tail + self.vector

    @property
    def magnitude(self) -> np.ndarray:
        """|value| of each arrow, shape (n,)."""
        return np.linalg.norm(self.value, axis=1)


def arc_sweep(value: np.ndarray, scale: float) -> np.ndarray:
    """The signed sweep [rad] of a moment arc for ``value`` [N·m] at ``scale`` [N·m] per
    quarter turn, at most ``MAX_SWEEP`` either way (a huge moment overflows to ±inf on its way
    there, which the clip takes back)."""
    with np.errstate(over="ignore"):
        return np.clip(np.asarray(value) / scale * (math.pi / 2), -MAX_SWEEP, MAX_SWEEP)


@dataclass(frozen=True, eq=False)
class Arcs:
    """Moment arcs about z0: centre (3, 3) [m], radius (3,) [m], start angle (3,) [rad], the
    moment along z0 ``value`` (3,) [N·m] (counter-clockwise positive) and ``scale`` [N·m] per
    quarter turn."""

    center: np.ndarray
    radius: np.ndarray
    start: np.ndarray
    value: np.ndarray
    scale: float

    @lazy
    def sweep(self) -> np.ndarray:
        """Signed sweep of each arc [rad], at most ``MAX_SWEEP`` either way."""
        return arc_sweep(self.value, self.scale)

    @property
    def end_angle(self) -> np.ndarray:
        return self.start + self.sweep


@dataclass(frozen=True, eq=False)
class SpatialArcs:
    """Moment arcs of any arm, each in the plane normal to its moment's axis.

    Arc i is centred at ``center[i]`` (shape (n, 3) [m]) with ``radius[i]`` [m], turns about the
    unit ``axis[i]`` (right-handed) from the unit direction ``start[i]`` (normal to the axis)
    by ``sweep[i]``; ``value[i]`` [N·m] is the moment along that axis. The axis is τ_i / |τ_i|
    turned to point toward the viewer (+z0 first, then +x0, +y0), so that for a planar arm it is
    z0 and ``value`` is τ_z, counter-clockwise positive, as the seed draws it.
    """

    center: np.ndarray
    axis: np.ndarray
    start: np.ndarray
    radius: np.ndarray
    value: np.ndarray
    scale: float

    @lazy
    def sweep(self) -> np.ndarray:
        """Signed sweep of each arc [rad], at most ``MAX_SWEEP`` either way."""
        return arc_sweep(self.value, self.scale)

    def points(self, i: int, n: int = 24) -> np.ndarray:
        """The ``n`` points of arc ``i`` from its start to its end, shape (n, 3) [m]."""
        t = np.linspace(0.0, float(self.sweep[i]), n)[:, None]
        s, w = self.start[i], np.cross(self.axis[i], self.start[i])
        return self.center[i] + float(self.radius[i]) * (np.cos(t) * s + np.sin(t) * w)

    def end_tangent(self, i: int) -> np.ndarray:
        """The unit direction in which arc ``i`` ends (its head points there), shape (3,);
        zero for an arc of no sweep."""
        sweep = float(self.sweep[i])
        if abs(sweep) < 1e-12:
            return np.zeros(3)
        s, w = self.start[i], np.cross(self.axis[i], self.start[i])
        return math.copysign(1.0, sweep) * (-math.sin(sweep) * s + math.cos(sweep) * w)


@dataclass(frozen=True, eq=False)
class ArmDrawing:
    """The arm at the state of ``x``: its points, and its layers of arrows and arcs.

    The layers are computed when a back end first reads them (a hidden layer costs nothing).

    Attributes
    ----------
    x : Quantities
        Of any arm (``x.arm``).
    geo : ArmGeometry
        The seed's RPR only: joints, links, stroke, COMs and the DH frames T_0^i.
    chain : ChainGeometry
        Any arm's DH chain.
    reach : float
        ``app.geometry.arm_reach`` [m].
    scales : Scales
    arcs : ArcLayout
    """

    x: Quantities
    reach: float
    scales: Scales
    arcs: ArcLayout

    @lazy
    def geo(self) -> ArmGeometry:
        """The seed's picture of its RPR (sleeve, rod, stroke); ``ValueError`` for any other
        arm, whose parts are ``chain``'s."""
        return arm_geometry(self.x.q, self.x.params, frames=self.x.frames, com=self.x.com)

    @lazy
    def chain(self) -> ChainGeometry:
        """The arm's DH chain: links, joint axes, sleeves, rods, strokes, frames, COMs."""
        T = np.concatenate([np.eye(4)[None], np.asarray(self.x.frames)])
        return chain_geometry(self.x.arm, self.x.q, frames=T, com=np.asarray(self.x.com))

    @property
    def seed(self) -> bool:
        """Whether the arm is the seed's RPR (drawn as the seed draws it)."""
        return self.x.arm.rpr is not None

    @lazy
    def forces(self) -> Arrows:
        """f_i on link i by link i−1 in frame 0 (seed eqs. 29-42), at joint i [N]: for the seed
        the base, the sleeve's mouth (joint 2), joint 3; for any arm ``chain.joints``."""
        if self.seed:
            g = self.geo
            tail = np.array([g.base, g.sleeve_end, g.joint3])
        else:
            tail = self.chain.joints
        return Arrows(tail, np.asarray(self.x.ne.f_world, dtype=float), self.scales.force)

    @lazy
    def moments(self) -> Arcs:
        """τ_i along z0 (seed eqs. 30-43): τ_1 and τ_2 about the base, τ_3 about joint 3 (the
        seed's arm only: any arm's are ``moment_arcs``)."""
        g, lay = self.geo, self.arcs
        link = np.array([self.x.q[0], self.x.q[0], self.x.q[0] + self.x.q[2]])
        k = self.reach if lay.per_reach else 1.0
        return Arcs(center=np.array([g.base, g.base, g.joint3]),
                    radius=np.array(lay.radii) * k,
                    start=link + np.array(lay.sides) * (math.pi / 2),
                    value=np.asarray(self.x.ne.tau_world, dtype=float)[:, 2],
                    scale=self.scales.moment)

    @lazy
    def moment_arcs(self) -> SpatialArcs:
        """τ_i of any arm about o_{i−1} (the point the recursion takes moments about), each
        about its own axis (``SpatialArcs``), a quarter turn ahead of link i. Arcs about one
        point get larger radii, one after the other."""
        c, tau = self.chain, np.asarray(self.x.ne.tau_world, dtype=float)
        r0 = self.arcs.radii[0] * (self.reach if self.arcs.per_reach else 1.0)
        centers = c.origins[:-1]
        axes, values, starts, radii = [], [], [], []
        for i in range(c.n):
            axis, value = _moment_axis(tau[i])
            along = c.origins[i + 1] - c.origins[i]
            if np.linalg.norm(along) < 1e-9:
                along = c.com[i] - c.origins[i]
            axes.append(axis)
            values.append(value)
            starts.append(_quarter_ahead(axis, along))
            shared = sum(bool(np.allclose(centers[j], centers[i], atol=1e-9)) for j in range(i))
            radii.append(r0 * (1.0 + 0.6 * shared))
        return SpatialArcs(center=centers.copy(), axis=np.array(axes), start=np.array(starts),
                           radius=np.array(radii), value=np.array(values),
                           scale=self.scales.moment)

    @lazy
    def velocities(self) -> Arrows:
        """COM velocities v_ci = J_vi q̇ (eq. 2) at the COMs [m/s]."""
        return Arrows(np.asarray(self.x.com), np.asarray(self.x.v_com), self.scales.velocity)

    @lazy
    def accelerations(self) -> Arrows:
        """COM accelerations a_ci (Newton-Euler, eqs. 27-28, in frame 0) at the COMs [m/s²]."""
        return Arrows(np.asarray(self.x.com), np.asarray(self.x.a_com), self.scales.acceleration)


_VIEWER = (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))


def _moment_axis(tau: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit axis, signed value) of a moment: the axis along ±τ that points toward the viewer
    (+z0 first, then +x0, then +y0), the value τ along it; z0 and 0 for no moment."""
    mag = float(np.linalg.norm(tau))
    if mag < 1e-12:
        return _VIEWER[0].copy(), 0.0
    axis = tau / mag
    for e in _VIEWER:
        dot = float(axis @ e)
        if abs(dot) > 1e-9:
            sign = 1.0 if dot > 0 else -1.0
            return axis * sign, mag * sign
    return axis, mag  # pragma: no cover (a unit vector has a non-zero component)


def _quarter_ahead(axis: np.ndarray, along: np.ndarray) -> np.ndarray:
    """The unit direction a quarter turn about ``axis`` ahead of ``along``'s part normal to it
    (of the frame-0 axis least along ``axis`` when ``along`` has none)."""
    flat = along - (along @ axis) * axis
    if np.linalg.norm(flat) < 1e-9:
        e = _VIEWER[int(np.argmin([abs(float(axis @ v)) for v in _VIEWER]))]
        flat = e - (e @ axis) * axis
    flat = flat / np.linalg.norm(flat)
    return np.cross(axis, flat)


def arrow_scale(params: RPRParams | Arm, *, target: float = 0.3) -> float:
    """Newtons per metre of arrow: the arm's weight (at 9.81 m/s² even in the horizontal plane)
    drawn about ``target`` metres long, rounded up to 1, 2, 5 × 10^k (``params``: the seed's
    parameters, or any arm)."""
    return nice_ceil(_weight(params) / target)


def moment_scale(params: RPRParams | Arm) -> float:
    """N·m per quarter turn of a moment arc: about the arm's weight times its reach / 2.5."""
    return nice_ceil(_weight(params) * arm_reach(params) / 2.5)


def _weight(params: RPRParams | Arm) -> float:
    if isinstance(params, Arm):
        if params.rpr is not None:
            return _weight(params.rpr)
        g = float(np.linalg.norm(params.gravity))
        return sum(link.mass for link in params.links) * max(g, 9.81)
    return (params.m1 + params.m2 + params.m3) * max(params.g, 9.81)


def screen_scales(params: RPRParams | Arm, *, presentation: bool = False) -> Scales:
    """The 3D view's scales: fixed for an arm (forces shorter on a projector, whose arrows are
    thicker)."""
    return Scales(force=arrow_scale(params) * (0.7 if presentation else 1.0),
                  moment=moment_scale(params), velocity=VELOCITY_SCALE,
                  acceleration=ACCEL_SCALE)


def _largest(vectors: np.ndarray, dims: int = 2) -> float:
    return float(np.max(np.linalg.norm(np.asarray(vectors)[:, :dims], axis=1)))


def print_scales(x: Quantities) -> Scales:
    """A figure's scales: round 1-2-5 values that make its longest arrow ``FORCE_LENGTH`` or
    ``KINEMATIC_LENGTH`` of the reach at most, its largest arc ``MOMENT_QUARTERS`` at most.

    The seed's figure is its plane: its arrows measured in x0-y0, its moments along z0; any
    other arm's in full."""
    reach = arm_reach(x.arm)
    dims = 2 if x.arm.rpr is not None else 3
    tau = np.asarray(x.ne.tau_world, dtype=float)
    largest_tau = np.abs(tau[:, 2]) if dims == 2 else np.linalg.norm(tau, axis=1)
    return Scales(
        force=nice_ceil(_largest(x.ne.f_world, dims) / (FORCE_LENGTH * reach)),
        moment=nice_ceil(float(np.max(largest_tau)) / MOMENT_QUARTERS),
        velocity=nice_ceil(_largest(x.v_com, dims) / (KINEMATIC_LENGTH * reach)),
        acceleration=nice_ceil(_largest(x.a_com, dims) / (KINEMATIC_LENGTH * reach)))


def arm_drawing(x: Quantities, scales: Scales, arcs: ArcLayout = SCREEN_ARCS) -> ArmDrawing:
    """The drawing of the arm at the state of ``x`` (any arm) with ``scales`` and the arcs laid
    out by ``arcs``."""
    return ArmDrawing(x=x, reach=arm_reach(x.arm), scales=scales, arcs=arcs)
