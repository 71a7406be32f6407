"""Kinematics of the RPR arm: the seed's DH table, frame transforms, COM positions, Jacobians.

Frame 0 has x0 to the right, y0 up and z0 out of the page (seed); all positions are in frame 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpr_core._validate import as_state, check_params
from rpr_core.params import RPRParams

__all__ = [
    "angular_jacobians",
    "com_positions",
    "dh_table",
    "dh_transform",
    "end_effector_position",
    "frame_transforms",
    "joint_positions",
    "linear_jacobians",
]

_HALF_PI = np.pi / 2


def dh_table(q: Any, params: RPRParams) -> np.ndarray:
    """The seed's Denavit-Hartenberg table at ``q``: rows (a_i, α_i, d_i, θ_i) for links 1-3.

    ===== ===== ====== ========= ============
    link  a_i   α_i    d_i       θ_i
    ===== ===== ====== ========= ============
    1     0     90°    0         90° + q1
    2     0     −90°   l1 + q2   0
    3     l3    0      0         −90° + q3
    ===== ===== ====== ========= ============

    Returns
    -------
    ndarray, shape (..., 3, 4)
        Lengths in [m], angles in [rad].
    """
    check_params(params)
    qa = as_state("q", q)
    out = np.zeros(qa.shape[:-1] + (3, 4))
    out[..., 0, 1] = _HALF_PI
    out[..., 0, 3] = _HALF_PI + qa[..., 0]
    out[..., 1, 1] = -_HALF_PI
    out[..., 1, 2] = params.l1 + qa[..., 1]
    out[..., 2, 0] = params.l3
    out[..., 2, 3] = -_HALF_PI + qa[..., 2]
    return out


def dh_transform(a: Any, alpha: Any, d: Any, theta: Any) -> np.ndarray:
    """Homogeneous transform of one DH row, Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α).

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    a, alpha, d, theta = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                               for v in (a, alpha, d, theta)))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    # Exact zeros for the seed's right angles, so R_1^0 reads as eq. (26) does.
    ca = np.where(np.isclose(np.abs(alpha), _HALF_PI, rtol=0, atol=1e-15), 0.0, ca)
    T = np.zeros(a.shape + (4, 4))
    T[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], axis=-1)
    T[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], axis=-1)
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def frame_transforms(q: Any, params: RPRParams) -> np.ndarray:
    """T_0^1, T_0^2, T_0^3: frames 1-3 in frame 0, chained from the DH table (rotations: eq. 26).

    Returns
    -------
    ndarray, shape (..., 3, 4, 4)
        ``out[..., i]`` is frame i+1 in frame 0.
    """
    table = dh_table(q, params)
    A = dh_transform(table[..., 0], table[..., 1], table[..., 2], table[..., 3])
    out = np.empty(A.shape)
    out[..., 0, :, :] = A[..., 0, :, :]
    out[..., 1, :, :] = out[..., 0, :, :] @ A[..., 1, :, :]
    out[..., 2, :, :] = out[..., 1, :, :] @ A[..., 2, :, :]
    return out


def com_positions(q: Any, params: RPRParams) -> np.ndarray:
    """Centres of mass of links 1-3 in frame 0 [m] (seed README, geometry).

    p_c1 = lc1·(c1, s1), p_c2 = (l1+q2)·(c1, s1), p_c3 = p_c2 + lc3·(c13, s13).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``out[..., i, :]`` is the COM of link i+1 (z = 0).

    Examples
    --------
    >>> p = RPRParams(l1=0.5, lc1=0.25, lc3=0.2)
    >>> com_positions([0.0, 0.1, 0.0], p).round(12)  # the arm stretched along x0
    array([[0.25, 0.  , 0.  ],
           [0.6 , 0.  , 0.  ],
           [0.8 , 0.  , 0.  ]])
    """
    check_params(params)
    qa = as_state("q", q)
    q1, q2, q3 = qa[..., 0], qa[..., 1], qa[..., 2]
    u1 = np.stack([np.cos(q1), np.sin(q1), np.zeros_like(q1)], axis=-1)
    u13 = np.stack([np.cos(q1 + q3), np.sin(q1 + q3), np.zeros_like(q1)], axis=-1)
    d2 = (params.l1 + q2)[..., None]
    return np.stack([params.lc1 * u1, d2 * u1, d2 * u1 + params.lc3 * u13], axis=-2)


def joint_positions(q: Any, params: RPRParams) -> np.ndarray:
    """Base (joints 1, 2), joint 3 and the end effector (origin of frame 3) in frame 0 [m].

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    T = frame_transforms(q, params)
    return T[..., :, :3, 3]


def end_effector_position(q: Any, params: RPRParams) -> np.ndarray:
    """Origin of frame 3 (the end effector) in frame 0 [m], shape (..., 3)."""
    return frame_transforms(q, params)[..., 2, :3, 3]


def linear_jacobians(q: Any, params: RPRParams) -> np.ndarray:
    """Linear velocity Jacobians J_v1, J_v2, J_v3 of the COMs, seed eq. (2).

    Returns
    -------
    ndarray, shape (..., 3, 3, 3)
        ``out[..., i, :, :]`` is J_v(i+1); v_ci = J_vi q̇.
    """
    check_params(params)
    qa = as_state("q", q)
    q1, q2, q3 = qa[..., 0], qa[..., 1], qa[..., 2]
    s1, c1, s13, c13 = np.sin(q1), np.cos(q1), np.sin(q1 + q3), np.cos(q1 + q3)
    d2 = params.l1 + q2
    lc1, lc3 = params.lc1, params.lc3
    J = np.zeros(qa.shape[:-1] + (3, 3, 3))
    J[..., 0, 0, 0], J[..., 0, 1, 0] = -lc1 * s1, lc1 * c1
    J[..., 1, 0, 0], J[..., 1, 1, 0] = -d2 * s1, d2 * c1
    J[..., 1, 0, 1], J[..., 1, 1, 1] = c1, s1
    J[..., 2, 0, 0], J[..., 2, 1, 0] = -d2 * s1 - lc3 * s13, d2 * c1 + lc3 * c13
    J[..., 2, 0, 1], J[..., 2, 1, 1] = c1, s1
    J[..., 2, 0, 2], J[..., 2, 1, 2] = -lc3 * s13, lc3 * c13
    return J


def angular_jacobians(q: Any, params: RPRParams) -> np.ndarray:
    """Angular velocity Jacobians J_ω1, J_ω2, J_ω3, seed eq. (1): constant for this arm.

    Returns
    -------
    ndarray, shape (..., 3, 3, 3)
    """
    check_params(params)
    qa = as_state("q", q)
    J = np.zeros(qa.shape[:-1] + (3, 3, 3))
    J[..., :, 2, 0] = 1.0
    J[..., 2, 2, 2] = 1.0
    return J
