"""rpr_core/arm.py, the velocity Jacobians: J_v against differences of the COM positions, J_ω
against the Newton-Euler angular velocities, and D rebuilt from both (Spong's sum over links)."""

from __future__ import annotations

import numpy as np
import pytest

from rpr_core import Arm, RPRParams, angular_jacobians, linear_jacobians

PRESETS = Arm.presets()


def _state(arm: Arm, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.5, 1.5, arm.n)
    for i, lim in enumerate(arm.limits or ()):
        if lim is not None:
            q[i] = rng.uniform(*lim)
    return q, rng.normal(size=arm.n)


def _generic(name: str) -> Arm:
    """The preset through its description, so that even the seed's arm takes the generic path."""
    return Arm.from_dict(Arm.preset(name).to_dict())


@pytest.mark.parametrize("name", PRESETS)
def test_linear_jacobians_are_the_com_velocities(name: str) -> None:
    arm = _generic(name)
    for seed in range(5):
        q, qd = _state(arm, seed)
        h = 1e-6
        fd = (arm.com_positions(q + h * qd) - arm.com_positions(q - h * qd)) / (2 * h)
        v = np.einsum("iaj,j->ia", arm.linear_jacobians(q), qd)
        np.testing.assert_allclose(v, fd, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("name", PRESETS)
def test_angular_jacobians_are_the_newton_euler_angular_velocities(name: str) -> None:
    arm = _generic(name)
    for seed in range(5):
        q, qd = _state(arm, seed)
        w = np.einsum("iaj,j->ia", arm.angular_jacobians(q), qd)
        ne = arm.newton_euler(q, qd, np.zeros(arm.n))
        np.testing.assert_allclose(w, ne.omega_world, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", PRESETS)
def test_the_inertia_matrix_is_the_sum_over_links_of_the_jacobians(name: str) -> None:
    """D = Σ_i m_i J_viᵀ J_vi + J_ωiᵀ R_i I_i R_iᵀ J_ωi (Spong Ch. 7)."""
    arm = _generic(name)
    q, _ = _state(arm, 7)
    Jv, Jw = arm.linear_jacobians(q), arm.angular_jacobians(q)
    R = arm.frame_transforms(q)[1:, :3, :3]
    D = sum(link.mass * Jv[i].T @ Jv[i] + Jw[i].T @ R[i] @ np.array(link.inertia) @ R[i].T @ Jw[i]
            for i, link in enumerate(arm.links))
    np.testing.assert_allclose(D, arm.inertia_matrix(q), rtol=1e-12, atol=1e-14)


def test_the_seeds_arm_delegates_and_agrees_with_the_generic_path() -> None:
    p = RPRParams(m1=2.3, lc1=0.3, lc3=0.25, l3=0.45)
    seed, generic = Arm.from_rpr(p), Arm.from_dict(Arm.from_rpr(p).to_dict())
    q = np.array([0.4, 0.15, -0.7])
    np.testing.assert_array_equal(seed.linear_jacobians(q), linear_jacobians(q, p))
    np.testing.assert_array_equal(seed.angular_jacobians(q), angular_jacobians(q, p))
    np.testing.assert_allclose(generic.linear_jacobians(q), linear_jacobians(q, p), atol=1e-15)
    np.testing.assert_allclose(generic.angular_jacobians(q), angular_jacobians(q, p), atol=1e-15)


def test_batches_have_one_jacobian_per_state() -> None:
    arm = Arm.preset("scara")
    qs = np.stack([_state(arm, s)[0] for s in range(4)]).reshape(2, 2, arm.n)
    J = arm.linear_jacobians(qs)
    assert J.shape == (2, 2, arm.n, 3, arm.n)
    np.testing.assert_allclose(J[1, 0], arm.linear_jacobians(qs[1, 0]), atol=1e-15)
