"""rpr_core against Pinocchio (``pin`` on PyPI), an independent rigid-body engine.

The seed's arm as a Pinocchio model: ``pinocchio_arm.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from pinocchio_arm import pinocchio_arm
from strategies import arms, states

from rpr_core import (
    RPRParams,
    coriolis_matrix,
    forward_dynamics,
    gravity_vector,
    inertia_matrix,
    inverse_dynamics,
    newton_euler,
)

pin = pytest.importorskip("pinocchio")


def pin_model(p: RPRParams):
    model = pinocchio_arm(p)
    return model, model.createData()


def close(a, b, rtol=1e-10):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.abs(a - b).max() <= rtol * (1.0 + np.abs(b).max())


@given(arms(), states())
def test_inverse_dynamics_is_rnea(p, state):
    q, qd, qdd = state
    model, data = pin_model(p)
    assert close(inverse_dynamics(q, qd, qdd, p), pin.rnea(model, data, q, qd, qdd))
    assert close(newton_euler(q, qd, qdd, p).u, pin.rnea(model, data, q, qd, qdd))


@given(arms(), states())
def test_D_C_g_are_crba_nle_gravity(p, state):
    q, qd, _ = state
    model, data = pin_model(p)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    assert close(inertia_matrix(q, p), M)
    g = pin.computeGeneralizedGravity(model, data, q)
    assert close(gravity_vector(q, p), g)
    nle = pin.nonLinearEffects(model, data, q, qd)
    assert close(coriolis_matrix(q, qd, p) @ qd, nle - g)
    assert close(pin.computeCoriolisMatrix(model, data, q, qd) @ qd, nle - g)


@given(arms(), states())
def test_forward_dynamics_is_aba(p, state):
    q, qd, tau = state
    model, data = pin_model(p)
    expected = pin.aba(model, data, q, qd, tau)
    assert close(forward_dynamics(q, qd, tau, p), expected, rtol=1e-9)


@given(arms(), states())
def test_per_link_forces_are_rnea_joint_forces(p, state):
    """data.f[i]: spatial force on body i by its parent, in joint frame i, moment about its origin.

    The seed's τ_i is about the origin of DH frame i−1: the base for links 1 and 2 (frames 0 and
    1 share an origin), joint 3 for link 3. Pinocchio's joint 2 frame sits at joint 3 (l1 + q2
    along link 1), so its moment moves to the base by M_base = M_J3 + p_J3 × F.
    """
    q, qd, qdd = state
    model, data = pin_model(p)
    pin.rnea(model, data, q, qd, qdd)
    pin.forwardKinematics(model, data, q)
    r = newton_euler(q, qd, qdd, p)
    for i in range(3):
        X = data.oMi[i + 1]
        F = X.rotation @ data.f[i + 1].linear
        M = X.rotation @ data.f[i + 1].angular  # about joint i+1's origin
        if i == 1:
            M = M + np.cross(X.translation, F)  # about the base
        assert close(r.f_world[i], F), f"f_{i + 1}"
        assert close(r.tau_world[i], M), f"tau_{i + 1}"


def test_model_geometry_matches_the_seed():
    """Joint 3 of the model is at (l1 + q2)(c1, s1), where the seed puts it."""
    p = RPRParams()
    model, data = pin_model(p)
    q = np.array([0.4, 0.15, -0.7])
    pin.forwardKinematics(model, data, q)
    assert np.allclose(data.oMi[3].translation,
                       (p.l1 + q[1]) * np.array([np.cos(q[0]), np.sin(q[0]), 0.0]), atol=1e-15)
