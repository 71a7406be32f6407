"""rpr_core.properties over random arms and states: D SPD, Ḋ − 2C skew, EL = NE."""

from __future__ import annotations

import doctest

import numpy as np
from hypothesis import given
from strategies import arms, positions, random_batch, states, vectors

from rpr_core import (
    RPRParams,
    coriolis_matrix,
    el_ne_residual,
    inertia_eigenvalues,
    inertia_matrix,
    inertia_matrix_dot,
    properties,
    skew_residual,
)


@given(arms(), positions())
def test_D_is_symmetric_positive_definite(p, q):
    D = inertia_matrix(q, p)
    assert np.array_equal(D, D.T)
    lam = inertia_eigenvalues(q, p)
    assert lam.shape == (3,) and np.all(np.diff(lam) >= 0)
    assert lam[0] > 0
    np.testing.assert_allclose(lam, np.linalg.eigvalsh(D), rtol=1e-12, atol=1e-15)
    np.linalg.cholesky(D)  # raises if not positive definite


@given(arms(), positions(), vectors(4.0))
def test_D_dot_minus_2C_is_skew_symmetric(p, q, qd):
    N = inertia_matrix_dot(q, qd, p) - 2 * coriolis_matrix(q, qd, p)
    scale = 1.0 + np.abs(N).max()
    assert skew_residual(q, qd, p) <= 1e-12 * scale
    assert np.abs(N + N.T).max() <= 1e-12 * scale
    # and so the quadratic form vanishes: xᵀ N x = 0 for any x
    x = np.array([0.3, -1.2, 0.7])
    assert abs(x @ N @ x) <= 1e-12 * scale * (x @ x)


def test_skew_symmetry_needs_the_christoffel_choice_of_C():
    """Another valid factorisation, C'_kj = Ḋ_kj − ½ Σ_i ∂d_ij/∂q_k q̇_i, has C' q̇ = C q̇ but
    Ḋ − 2C' is not skew-symmetric: the check can fail."""
    p, q, qd = RPRParams(), np.array([0.3, 0.2, 0.9]), np.array([1.0, -0.5, 2.0])
    h = 1e-6
    E = np.eye(3)
    dD = np.array([(inertia_matrix(q + h * E[k], p) - inertia_matrix(q - h * E[k], p)) / (2 * h)
                   for k in range(3)])  # dD[k, i, j] = ∂d_ij/∂q_k
    D_dot = inertia_matrix_dot(q, qd, p)
    C_alt = D_dot - 0.5 * np.einsum("kij,i->kj", dD, qd)
    np.testing.assert_allclose(C_alt @ qd, coriolis_matrix(q, qd, p) @ qd, rtol=1e-6, atol=1e-8)
    N = D_dot - 2 * C_alt
    assert np.abs(N + N.T).max() > 1e-2


@given(arms(), positions(), vectors(4.0))
def test_D_dot_by_differences_along_qd(p, q, qd):
    h = 1e-6
    fd = (inertia_matrix(q + h * qd, p) - inertia_matrix(q - h * qd, p)) / (2 * h)
    assert np.abs(inertia_matrix_dot(q, qd, p) - fd).max() <= 1e-7 * (1 + np.abs(fd).max())


@given(arms(), states())
def test_euler_lagrange_equals_newton_euler(p, state):
    q, qd, qdd = state
    tau_scale = 1.0 + p.g * (p.m1 + p.m2 + p.m3) * 3 + 100 * (p.m2 + p.m3) * 9
    assert el_ne_residual(q, qd, qdd, p) <= 1e-12 * tau_scale


def test_batched_properties():
    q, qd, _ = random_batch(np.random.default_rng(5), (2, 4))
    p = RPRParams()
    assert inertia_eigenvalues(q, p).shape == (2, 4, 3)
    r = skew_residual(q, qd, p)
    assert r.shape == (2, 4) and np.all(r < 1e-12)
    assert float(skew_residual(q[1, 2], qd[1, 2], p)) == r[1, 2]


def test_doctests():
    result = doctest.testmod(properties)
    assert result.attempted > 0 and result.failed == 0
