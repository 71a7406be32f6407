"""The arm as a drawing: its points, arrows, arcs and their scales at one state.

One model, two thin back ends: ``app.scene`` draws it with viser, ``app.export.figures`` with
matplotlib. Everything is in frame 0 (x0 right, y0 up, z0 toward the viewer) [m]; no drawing
library here. The numbers come from one ``rpr_core.quantities.Quantities`` (the display's
snapshot, or the state a figure is made of), so the scene, the panels and the figures show the
same forces.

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

from app.geometry import ArmGeometry, arm_geometry, arm_reach, nice_ceil
from rpr_core import RPRParams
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
    "Arrows",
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
        return np.clip(self.value / self.scale * (math.pi / 2), -MAX_SWEEP, MAX_SWEEP)

    @property
    def end_angle(self) -> np.ndarray:
        return self.start + self.sweep


@dataclass(frozen=True, eq=False)
class ArmDrawing:
    """The arm at the state of ``x``: its points, and its layers of arrows and arcs.

    The layers are computed when a back end first reads them (a hidden layer costs nothing).

    Attributes
    ----------
    x : Quantities
    geo : ArmGeometry
        Joints, links, stroke, COMs and the DH frames T_0^i.
    reach : float
        ``app.geometry.arm_reach`` [m].
    scales : Scales
    arcs : ArcLayout
    """

    x: Quantities
    geo: ArmGeometry
    reach: float
    scales: Scales
    arcs: ArcLayout

    @lazy
    def forces(self) -> Arrows:
        """f_i on link i by link i−1 in frame 0 (seed eqs. 29-42), at joint i: the base, the
        sleeve's mouth (joint 2), joint 3 [N]."""
        g = self.geo
        return Arrows(np.array([g.base, g.sleeve_end, g.joint3]),
                      np.asarray(self.x.ne.f_world, dtype=float), self.scales.force)

    @lazy
    def moments(self) -> Arcs:
        """τ_i along z0 (seed eqs. 30-43): τ_1 and τ_2 about the base, τ_3 about joint 3."""
        g, lay = self.geo, self.arcs
        link = np.array([self.x.q[0], self.x.q[0], self.x.q[0] + self.x.q[2]])
        k = self.reach if lay.per_reach else 1.0
        return Arcs(center=np.array([g.base, g.base, g.joint3]),
                    radius=np.array(lay.radii) * k,
                    start=link + np.array(lay.sides) * (math.pi / 2),
                    value=np.asarray(self.x.ne.tau_world, dtype=float)[:, 2],
                    scale=self.scales.moment)

    @lazy
    def velocities(self) -> Arrows:
        """COM velocities v_ci = J_vi q̇ (eq. 2) at the COMs [m/s]."""
        return Arrows(self.geo.com, np.asarray(self.x.v_com), self.scales.velocity)

    @lazy
    def accelerations(self) -> Arrows:
        """COM accelerations a_ci (Newton-Euler, eqs. 27-28, in frame 0) at the COMs [m/s²]."""
        return Arrows(self.geo.com, np.asarray(self.x.a_com), self.scales.acceleration)


def arrow_scale(params: RPRParams, *, target: float = 0.3) -> float:
    """Newtons per metre of arrow: the arm's weight (at 9.81 m/s² even in the horizontal plane)
    drawn about ``target`` metres long, rounded up to 1, 2, 5 × 10^k."""
    return nice_ceil(_weight(params) / target)


def moment_scale(params: RPRParams) -> float:
    """N·m per quarter turn of a moment arc: about the arm's weight times its reach / 2.5."""
    return nice_ceil(_weight(params) * arm_reach(params) / 2.5)


def _weight(params: RPRParams) -> float:
    return (params.m1 + params.m2 + params.m3) * max(params.g, 9.81)


def screen_scales(params: RPRParams, *, presentation: bool = False) -> Scales:
    """The 3D view's scales: fixed for an arm (forces shorter on a projector, whose arrows are
    thicker)."""
    return Scales(force=arrow_scale(params) * (0.7 if presentation else 1.0),
                  moment=moment_scale(params), velocity=VELOCITY_SCALE,
                  acceleration=ACCEL_SCALE)


def _largest(vectors: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(vectors[:, :2], axis=1)))


def print_scales(x: Quantities) -> Scales:
    """A figure's scales: round 1-2-5 values that make its longest arrow ``FORCE_LENGTH`` or
    ``KINEMATIC_LENGTH`` of the reach at most, its largest arc ``MOMENT_QUARTERS`` at most."""
    reach = arm_reach(x.params)
    return Scales(
        force=nice_ceil(_largest(x.ne.f_world) / (FORCE_LENGTH * reach)),
        moment=nice_ceil(float(np.max(np.abs(x.ne.tau_world[:, 2]))) / MOMENT_QUARTERS),
        velocity=nice_ceil(_largest(x.v_com) / (KINEMATIC_LENGTH * reach)),
        acceleration=nice_ceil(_largest(x.a_com) / (KINEMATIC_LENGTH * reach)))


def arm_drawing(x: Quantities, scales: Scales, arcs: ArcLayout = SCREEN_ARCS) -> ArmDrawing:
    """The drawing of the arm at the state of ``x`` with ``scales`` and the arcs laid out by
    ``arcs``."""
    geo = arm_geometry(x.q, x.params, frames=x.frames, com=x.com)
    return ArmDrawing(x=x, geo=geo, reach=arm_reach(x.params), scales=scales, arcs=arcs)
