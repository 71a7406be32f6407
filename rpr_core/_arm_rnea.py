"""The recursive Newton-Euler algorithm and forward kinematics of any serial DH arm, written once.

Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, Ch. 7 (the Newton-Euler
formulation; the seed's eqs. (26)-(46) are its instance for the RPR arm): the forward recursion
carries ω_i, α_i and the acceleration of each frame's origin out from the base, the backward
recursion the force f_i and moment τ_i that link i−1 exerts on link i back in, and the joint
effort is the component of τ_i (revolute) or f_i (prismatic) along the joint axis z_{i−1}.
Every vector is in the link's own DH frame i.

The code uses only ``+ - *`` on its scalars and takes each revolute joint's (cos q, sin q) as
given, so the same functions run over floats (``newton_euler`` of ``rpr_core.arm``) and over the
tracer's values (``rpr_core._tracer``), which turns them into one arm's straight-line kernels.
The DH offsets' cosines and sines are snapped to exact 0 and ±1 at multiples of π/2
(``snapped_cos_sin``), so a planar arm's kernels lose their out-of-plane terms entirely.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

# the seed's 3-vector algebra (rpr_core.newton_euler), over floats and traced values alike
from rpr_core.newton_euler import _add, _cross, _dot, _mat_vec, _scale

__all__ = ["DHModel", "JointModel", "LinkModel", "Recursion", "frames", "rnea", "snapped_cos_sin"]

Vec = tuple[Any, Any, Any]
ZERO: Vec = (0.0, 0.0, 0.0)


def snapped_cos_sin(angle: float) -> tuple[float, float]:
    """(cos, sin) of a fixed DH angle, exactly (±1, 0) or (0, ±1) at a multiple of π/2.

    ``math.cos(math.pi / 2)`` is 6e-17, not 0: left so, a planar arm's kernel would carry
    out-of-plane terms of size 1e-17 and lose the folding that makes it fast.
    """
    quarter = angle / (0.5 * math.pi)
    k = round(quarter)
    if abs(quarter - k) <= 1e-15 * max(1, abs(k)):  # the rounding of k·π/2 in floats, no more
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return math.cos(angle), math.sin(angle)


@dataclass(frozen=True)
class JointModel:
    """One DH row as the recursion reads it: A_i = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α)."""

    prismatic: bool
    a: float
    d: float  # the fixed d (the joint variable adds to it when prismatic)
    ct: float  # cos and sin of the fixed θ (the joint variable adds to θ when revolute)
    st: float
    ca: float
    sa: float


@dataclass(frozen=True)
class LinkModel:
    """Mass [kg], COM from the origin of frame i (in frame i) [m], inertia about the COM."""

    mass: float
    com: Vec
    inertia: tuple[Vec, Vec, Vec]


@dataclass(frozen=True)
class DHModel:
    """The arm as plain floats: joints, links and the gravity vector in frame 0."""

    joints: tuple[JointModel, ...]
    links: tuple[LinkModel, ...]
    gravity: Vec


@dataclass(frozen=True)
class Rot:
    """R_i^{i−1} = Rot_z(θ) Rot_x(α) by its four numbers, applied without forming the matrix."""

    ct: Any
    st: Any
    ca: float
    sa: float

    def t(self, v: Vec) -> Vec:
        """R_i^{i−1}ᵀ v: a vector of frame i−1 in frame i."""
        u0 = self.ct * v[0] + self.st * v[1]
        u1 = self.ct * v[1] - self.st * v[0]
        return (u0, self.ca * u1 + self.sa * v[2], self.ca * v[2] - self.sa * u1)

    def __call__(self, v: Vec) -> Vec:
        """R_i^{i−1} v: a vector of frame i in frame i−1."""
        w1 = self.ca * v[1] - self.sa * v[2]
        w2 = self.sa * v[1] + self.ca * v[2]
        return (self.ct * v[0] - self.st * w1, self.st * v[0] + self.ct * w1, w2)

    def matrix(self) -> tuple[Vec, Vec, Vec]:
        ct, st, ca, sa = self.ct, self.st, self.ca, self.sa
        return ((ct, -st * ca, st * sa), (st, ct * ca, -ct * sa), (0.0, sa, ca))


def joint_geometry(j: JointModel, qv: Any) -> tuple[Rot, Vec, Vec]:
    """(R_i^{i−1}, b_i = z_{i−1} in frame i, r_i = origin i−1 to origin i in frame i).

    ``qv`` is (cos q, sin q) for a revolute joint and q for a prismatic one. With θ = θ₀ + q,
    cos θ = cos θ₀ cos q − sin θ₀ sin q; r_i = (a, d sin α, d cos α) = a x_i + d b_i.
    """
    if j.prismatic:
        rot = Rot(j.ct, j.st, j.ca, j.sa)
        d = j.d + qv
    else:
        c, s = qv
        rot = Rot(j.ct * c - j.st * s, j.st * c + j.ct * s, j.ca, j.sa)
        d = j.d
    b: Vec = (0.0, j.sa, j.ca)
    return rot, b, (j.a, d * j.sa, d * j.ca)


@dataclass(frozen=True)
class Recursion:
    """Every per-link quantity of one pass, each a list over links 1..n in the link's frame."""

    rot: list[Rot]
    omega: list[Vec]
    alpha: list[Vec]
    a_c: list[Vec]  # COM acceleration (less gravity when ``gravity_as_base`` was used)
    f: list[Vec]  # force on link i by link i−1
    tau: list[Vec]  # moment on link i by link i−1, about the origin of frame i−1
    u: list[Any]  # joint efforts


def _forward(model: DHModel, qv: list[Any], qd: list[Any], qdd: list[Any],
             a0: Vec) -> tuple[list[Rot], list[Vec], list[Vec], list[Vec], list[Vec], list[Vec]]:
    """Forward recursion: R_i, ω_i, α_i, COM accelerations, b_i, r_i (Spong Ch. 7, Newton-Euler)."""
    rots, omegas, alphas, a_cs, axes, rs = [], [], [], [], [], []
    w, dw, ae = ZERO, ZERO, a0
    for i, j in enumerate(model.joints):
        rot, b, r = joint_geometry(j, qv[i])
        w, dw, ae = rot.t(w), rot.t(dw), rot.t(ae)
        if j.prismatic:
            # the joint slides along b: d̈ b and the Coriolis term 2 ḋ ω × b
            slide = _add(_scale(qdd[i], b), _scale(2.0 * qd[i], _cross(w, b)))
        else:
            dw = _add(dw, _scale(qdd[i], b), _scale(qd[i], _cross(w, b)))
            w = _add(w, _scale(qd[i], b))
            slide = ZERO
        ae = _add(ae, slide, _cross(dw, r), _cross(w, _cross(w, r)))
        c = model.links[i].com
        a_cs.append(_add(ae, _cross(dw, c), _cross(w, _cross(w, c))))
        rots.append(rot)
        omegas.append(w)
        alphas.append(dw)
        axes.append(b)
        rs.append(r)
    return rots, omegas, alphas, a_cs, axes, rs


def rnea(model: DHModel, qv: list[Any], qd: list[Any], qdd: list[Any], *,
         gravity: bool = True, gravity_as_base: bool = True) -> Recursion:
    """Inverse dynamics by the recursive Newton-Euler algorithm (Spong Ch. 7, Newton-Euler).

    Parameters
    ----------
    qv : list, length n
        (cos q_i, sin q_i) of each revolute joint, q_i of each prismatic one.
    qd, qdd : list, length n
        Joint velocities and accelerations (scalars, or 0.0/1.0 constants when tracing).
    gravity : bool
        Include the arm's gravity; without it the result is D q̈ + C q̇.
    gravity_as_base : bool
        Enter gravity as an upward acceleration of the base (the cheapest form, for kernels);
        ``False`` keeps ``a_c`` the COMs' true acceleration and adds −m_i g_i to each force
        (what ``newton_euler`` shows). Both give the same f, τ and u.

    Returns
    -------
    Recursion
    """
    g = model.gravity if gravity else ZERO
    as_base = gravity_as_base and gravity
    rots, omegas, alphas, a_cs, axes, rs = _forward(
        model, qv, qd, qdd, _scale(-1.0, g) if as_base else ZERO)
    n = len(model.joints)
    g_i: list[Vec] = []
    gv = g
    for rot in rots:
        gv = rot.t(gv)
        g_i.append(gv)
    f: list[Vec] = [ZERO] * n
    tau: list[Vec] = [ZERO] * n
    u: list[Any] = [0.0] * n
    f_next, tau_next = ZERO, ZERO
    for i in range(n - 1, -1, -1):
        link = model.links[i]
        rot_next = rots[i + 1] if i + 1 < n else None
        f_in = rot_next(f_next) if rot_next else ZERO  # R_{i+1}^i f_{i+1}
        tau_in = rot_next(tau_next) if rot_next else ZERO
        acc = a_cs[i] if as_base or not gravity else _add(a_cs[i], _scale(-1.0, g_i[i]))
        F = _scale(link.mass, acc)  # the net force on link i
        Iw = _mat_vec(link.inertia, omegas[i])
        N = _add(_mat_vec(link.inertia, alphas[i]), _cross(omegas[i], Iw))  # Euler's equation
        r_c = _add(rs[i], link.com)  # origin of frame i−1 to COM i
        f[i] = _add(f_in, F)
        tau[i] = _add(tau_in, _cross(rs[i], f_in), _cross(r_c, F), N)
        u[i] = _dot(axes[i], f[i] if model.joints[i].prismatic else tau[i])
        f_next, tau_next = f[i], tau[i]
    return Recursion(rot=rots, omega=omegas, alpha=alphas, a_c=a_cs, f=f, tau=tau, u=u)


def frames(model: DHModel, qv: list[Any]) -> tuple[list[tuple[Vec, Vec, Vec]], list[Vec],
                                                     list[Vec]]:
    """Forward kinematics: R_0^i and o_i for i = 1..n and each COM, all in frame 0.

    T_0^i = A_1 ⋯ A_i (Spong Ch. 3); o_i = o_{i−1} + R_0^{i−1} (a cos θ, a sin θ, d).
    """
    R: tuple[Vec, Vec, Vec] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    o: Vec = ZERO
    Rs, os, coms = [], [], []
    for i, j in enumerate(model.joints):
        rot, _b, _r = joint_geometry(j, qv[i])
        d = j.d + qv[i] if j.prismatic else j.d
        step = (j.a * rot.ct, j.a * rot.st, d)
        o = _add(o, _mat_vec(R, step))
        A = rot.matrix()
        R = tuple(tuple(_dot(R[r], (A[0][c], A[1][c], A[2][c])) for c in range(3))
                  for r in range(3))  # type: ignore[assignment]
        Rs.append(R)
        os.append(o)
        coms.append(_add(o, _mat_vec(R, model.links[i].com)))
    return Rs, os, coms
