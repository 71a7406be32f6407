"""Any ``rpr_core.Arm`` as a Pinocchio model, built from its DH table here, independently of
``rpr_core._arm_rnea``: the reference of tests/test_arm_pinocchio.py and bench/bench_dynamics.py.

A DH row A_i = Rot_z(θ₀ + q) Trans_z(d₀) Trans_x(a) Rot_x(α) (revolute) or
Rot_z(θ₀) Trans_z(d₀ + q) Trans_x(a) Rot_x(α) (prismatic). The joint motion about or along z
commutes with Rot_z(θ₀) and Trans_z(d₀), so A_i = M(q) F_i with the fixed F_i = Rot_z(θ₀)
Trans_z(d₀) Trans_x(a) Rot_x(α). Pinocchio's joint i frame is therefore DH frame i−1 moved by
q_i: its placement in joint i−1's frame is F_{i−1} (the identity for i = 1), and DH frame i, in
which link i's COM and inertia are given, sits at F_i in joint i's frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _rot_z(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def fixed_transform(joint: Any) -> Any:
    """F_i = Rot_z(θ₀) Trans_z(d₀) Trans_x(a) Rot_x(α) as a ``pinocchio.SE3``."""
    import pinocchio as pin

    Rz = _rot_z(joint.theta)
    p = np.array([0.0, 0.0, joint.d]) + Rz @ np.array([joint.a, 0.0, 0.0])
    return pin.SE3(Rz @ _rot_x(joint.alpha), p)


def pinocchio_dh(arm: Any) -> Any:
    """The arm as a ``pinocchio.Model`` (joint i frame = DH frame i−1 moved by q_i)."""
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    placement = pin.SE3.Identity()
    for i, (joint, link) in enumerate(zip(arm.joints, arm.links)):
        kind = pin.JointModelPZ() if joint.type == "P" else pin.JointModelRZ()
        jid = model.addJoint(parent, kind, placement, f"q{i + 1}")
        F = fixed_transform(joint)
        inertia = pin.Inertia(link.mass, np.array(link.com), np.array(link.inertia))
        model.appendBodyToJoint(jid, inertia, F)
        parent, placement = jid, F
    model.gravity.linear = np.array(arm.gravity)
    return model


def link_wrenches_world(model: Any, data: Any, arm: Any) -> tuple[np.ndarray, np.ndarray]:
    """After ``pin.rnea``: the force on link i by link i−1 and its moment about the origin of DH
    frame i−1, both in frame 0, from Pinocchio's ``data.f`` (in each joint's frame).

    Returns
    -------
    f, tau : ndarray, shape (n, 3)
    """
    n = len(arm.joints)
    f = np.empty((n, 3))
    tau = np.empty((n, 3))
    origin_prev = np.zeros(3)
    for i in range(n):
        M = data.oMi[i + 1]
        world = M.act(data.f[i + 1])  # spatial force at the world origin, world axes
        f[i] = world.linear
        tau[i] = world.angular - np.cross(origin_prev, world.linear)
        # DH frame i = joint frame i moved by F_i: its origin is the next moment point
        origin_prev = (M * fixed_transform(arm.joints[i])).translation
    return f, tau
