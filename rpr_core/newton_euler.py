"""The Newton-Euler recursion of Problem 7.9, seed eqs. (26)-(46).

The recursion is written once, over plain 3-tuples, so that it runs on floats (``newton_euler``,
the numbers the app shows) and on sympy symbols (``rpr_core.symbolic``, which checks it against the
seed's closed forms). Vectors are expressed in the link's own DH frame, as the seed writes them.

Conventions (seed README): ``f[i]`` is the force on link i+1 by link i, ``tau[i]`` the moment on
link i+1 about the origin of frame i (so τ_2 is about the base, since frames 0 and 1 share an
origin); ``u = (τ_1y, −f_2y, τ_3z)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rpr_core._validate import as_state
from rpr_core.params import RPRParams

__all__ = ["NewtonEulerResult", "Recursion", "dh_rotations", "newton_euler", "recursion"]

Vec = tuple[Any, Any, Any]
Mat = tuple[Vec, Vec, Vec]  # row-major


def _add(*vs: Vec) -> Vec:
    return (sum(v[0] for v in vs), sum(v[1] for v in vs), sum(v[2] for v in vs))


def _scale(a: Any, v: Vec) -> Vec:
    return (a * v[0], a * v[1], a * v[2])


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: Vec, b: Vec) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mat_vec(R: Mat, v: Vec) -> Vec:
    """R v: a vector of frame i re-expressed in frame i−1, for R = R_i^{i−1}."""
    return (_dot(R[0], v), _dot(R[1], v), _dot(R[2], v))


def _mat_t_vec(R: Mat, v: Vec) -> Vec:
    """Rᵀ v: a vector of frame i−1 re-expressed in frame i, for R = R_i^{i−1}."""
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])


def dh_rotations(c1: Any, s1: Any, c3: Any, s3: Any) -> tuple[Mat, Mat, Mat]:
    """R_1^0, R_2^1, R_3^2 of the seed's DH table, eq. (26)."""
    R_0_1 = ((-s1, 0, c1), (c1, 0, s1), (0, 1, 0))
    R_1_2 = ((1, 0, 0), (0, 0, 1), (0, -1, 0))
    R_2_3 = ((s3, c3, 0), (-c3, s3, 0), (0, 0, 1))
    return R_0_1, R_1_2, R_2_3


@dataclass(frozen=True)
class Recursion:
    """Every intermediate of the recursion, as 3-tuples in each link's frame (index 0 = link 1)."""

    omega: tuple[Vec, Vec, Vec]
    alpha: tuple[Vec, Vec, Vec]
    a_c: tuple[Vec, Vec, Vec]
    a_e: tuple[Vec, Vec, Vec]
    g: tuple[Vec, Vec, Vec]
    f: tuple[Vec, Vec, Vec]
    tau: tuple[Vec, Vec, Vec]
    u: Vec


def recursion(*, rotations: tuple[Mat, Mat, Mat], q2: Any, qd: Vec, qdd: Vec,
              m: Vec, I_z: Vec, l1: Any, lc1: Any, lc3: Any, l3: Any, g: Any) -> Recursion:
    """Forward recursion (eqs. 27-28), then backward recursion (eqs. 29-43) and u (eqs. 44-46).

    Works on any scalars that support ``+ - *`` (floats or sympy expressions).
    """
    zero: Vec = (0, 0, 0)
    prismatic = (False, True, False)
    # Seed's r_{i,ci}: origin of frame i−1 to COM i; r_e: origin of frame i−1 to origin of frame i
    # (the "end" of each link: the base for link 1, joint 3 for link 2, frame 3 for link 3).
    d2 = l1 + q2
    r_c: tuple[Vec, Vec, Vec] = ((0, 0, lc1), (0, -d2, 0), (lc3, 0, 0))
    r_e: tuple[Vec, Vec, Vec] = (zero, (0, -d2, 0), (l3, 0, 0))

    omega, alpha, a_c, a_e, g_i, axes, n_out = [], [], [], [], [], [], []
    w, dw, ae = zero, zero, zero
    gv: Vec = (0, -g, 0)  # gravity in frame 0, along −y0
    out: Vec = (0, 0, 1)  # the axis out of the page, z0
    for i, R in enumerate(rotations):
        b = R[2]  # z_{i−1} in frame i: the third row of R_i^{i−1}
        w, dw, ae = _mat_t_vec(R, w), _mat_t_vec(R, dw), _mat_t_vec(R, ae)
        gv, out = _mat_t_vec(R, gv), _mat_t_vec(R, out)
        if prismatic[i]:
            # the joint slides along b: Coriolis 2ω × ḋ b and the joint acceleration d̈ b
            slide = _add(_scale(qdd[i], b), _scale(2 * qd[i], _cross(w, b)))
        else:
            w = _add(w, _scale(qd[i], b))
            dw = _add(dw, _scale(qdd[i], b), _scale(qd[i], _cross(w, b)))
            slide = zero
        ac = _add(ae, slide, _cross(dw, r_c[i]), _cross(w, _cross(w, r_c[i])))
        ae = _add(ae, slide, _cross(dw, r_e[i]), _cross(w, _cross(w, r_e[i])))
        omega.append(w)
        alpha.append(dw)
        a_c.append(ac)
        a_e.append(ae)
        g_i.append(gv)
        axes.append(b)
        n_out.append(out)

    f: list[Vec] = [zero] * 3
    tau: list[Vec] = [zero] * 3
    f_next, tau_next = zero, zero  # f_4 = τ_4 = 0
    for i in (2, 1, 0):
        R_next = rotations[i + 1] if i < 2 else ((1, 0, 0), (0, 1, 0), (0, 0, 1))
        f_in = _mat_vec(R_next, f_next)  # R_{i+1}^i f_{i+1}
        f[i] = _add(f_in, _scale(m[i], _add(a_c[i], _scale(-1, g_i[i]))))  # eqs. (29), (34), (39)
        r_next_c = _add(r_c[i], _scale(-1, r_e[i]))  # r_{i+1,ci}: origin of frame i to COM i
        I_w = _scale(I_z[i] * _dot(n_out[i], omega[i]), n_out[i])
        I_dw = _scale(I_z[i] * _dot(n_out[i], alpha[i]), n_out[i])
        tau[i] = _add(_mat_vec(R_next, tau_next),  # eqs. (30), (35), (40)
                      _scale(-1, _cross(f[i], r_c[i])),
                      _cross(f_in, r_next_c),
                      I_dw, _cross(omega[i], I_w))
        f_next, tau_next = f[i], tau[i]

    # eqs. (44)-(46): the actuated efforts τ_1ᵀ z_0, f_2ᵀ z_1, τ_3ᵀ z_2, each axis in its frame.
    u = (_dot(tau[0], axes[0]), _dot(f[1], axes[1]), _dot(tau[2], axes[2]))
    return Recursion(omega=_three(omega), alpha=_three(alpha), a_c=_three(a_c), a_e=_three(a_e),
                     g=_three(g_i), f=_three(f), tau=_three(tau), u=u)


def _three(vs: list[Vec]) -> tuple[Vec, Vec, Vec]:
    return (vs[0], vs[1], vs[2])


@dataclass(frozen=True)
class NewtonEulerResult:
    """The Newton-Euler recursion at one state; arrays of shape (3, 3), row i for link i+1.

    Attributes
    ----------
    omega, alpha : ndarray, shape (3, 3)
        Angular velocity [rad/s] and acceleration [rad/s²] of each link, in its DH frame.
    a_c, a_e : ndarray, shape (3, 3)
        Linear acceleration [m/s²] of each COM and of each link's end, in its DH frame (27-28).
    g : ndarray, shape (3, 3)
        Gravity [m/s²] in each link's frame (g_1, g_2, g_3 of the seed).
    f : ndarray, shape (3, 3)
        Force [N] on link i by link i−1, in frame i (eqs. 29/31-32, 34/36-37, 39/41-42).
    tau : ndarray, shape (3, 3)
        Moment [N·m] on link i about the origin of frame i−1, in frame i (30/33, 35/38, 40/43).
    f_world, tau_world : ndarray, shape (3, 3)
        ``f`` and ``tau`` in base-frame coordinates.
    u : ndarray, shape (3,)
        Actuated efforts (τ_1y, −f_2y, τ_3z) [N·m, N, N·m], eqs. (44)-(46).
    R_0 : ndarray, shape (3, 3, 3)
        ``R_0[i]`` = rotation of frame i+1 in frame 0.
    """

    omega: np.ndarray
    alpha: np.ndarray
    a_c: np.ndarray
    a_e: np.ndarray
    g: np.ndarray
    f: np.ndarray
    tau: np.ndarray
    f_world: np.ndarray
    tau_world: np.ndarray
    u: np.ndarray
    R_0: np.ndarray


def newton_euler(q: Any, qd: Any, qdd: Any, params: RPRParams) -> NewtonEulerResult:
    """Run the Newton-Euler recursion at one state, seed eqs. (26)-(46).

    Parameters
    ----------
    q, qd, qdd : array_like, shape (3,)
        Joint positions [rad, m, rad], velocities and accelerations.
    params : RPRParams

    Returns
    -------
    NewtonEulerResult

    Examples
    --------
    >>> p = RPRParams()
    >>> r = newton_euler([0.0, 0.1, 0.0], [0, 0, 0], [0, 0, 0], p)
    >>> bool(abs(r.u[1]) < 1e-12)  # horizontal arm at rest: the slider carries no axial load
    True
    """
    q1, q2, q3 = as_state("q", q, batch=False)
    qd_ = as_state("qd", qd, batch=False)
    qdd_ = as_state("qdd", qdd, batch=False)
    c1, s1, c3, s3 = math.cos(q1), math.sin(q1), math.cos(q3), math.sin(q3)
    rotations = dh_rotations(c1, s1, c3, s3)
    p = params
    rec = recursion(rotations=rotations, q2=q2, qd=qd_, qdd=qdd_,
                    m=(p.m1, p.m2, p.m3), I_z=(p.I1z, p.I2z, p.I3z),
                    l1=p.l1, lc1=p.lc1, lc3=p.lc3, l3=p.l3, g=p.g)
    R = np.array(rotations, dtype=float)
    R_0 = np.empty((3, 3, 3))
    R_0[0] = R[0]
    R_0[1] = R_0[0] @ R[1]
    R_0[2] = R_0[1] @ R[2]
    f = np.array(rec.f, dtype=float)
    tau = np.array(rec.tau, dtype=float)
    return NewtonEulerResult(
        omega=np.array(rec.omega, dtype=float), alpha=np.array(rec.alpha, dtype=float),
        a_c=np.array(rec.a_c, dtype=float), a_e=np.array(rec.a_e, dtype=float),
        g=np.array(rec.g, dtype=float), f=f, tau=tau,
        f_world=np.einsum("iab,ib->ia", R_0, f), tau_world=np.einsum("iab,ib->ia", R_0, tau),
        u=np.array(rec.u, dtype=float), R_0=R_0,
    )
