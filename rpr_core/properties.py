"""Structural properties of the dynamics that a lesson or the app can show live.

D(q) is symmetric positive definite; with the Christoffel choice of C (eq. 12), Ḋ − 2C is
skew-symmetric; the Euler-Lagrange τ (eq. 25) equals the Newton-Euler u (eqs. 44-46).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpr_core.dynamics import coriolis_matrix, inertia_matrix, inertia_matrix_dot, inverse_dynamics
from rpr_core.newton_euler import newton_euler
from rpr_core.params import RPRParams

__all__ = ["el_ne_residual", "inertia_eigenvalues", "skew_residual"]


def inertia_eigenvalues(q: Any, params: RPRParams) -> np.ndarray:
    """Eigenvalues of D(q) in ascending order, shape (..., 3); all > 0 (D is positive definite).

    Examples
    --------
    >>> bool((inertia_eigenvalues([0.3, 0.1, -0.2], RPRParams()) > 0).all())
    True
    """
    return np.linalg.eigvalsh(inertia_matrix(q, params))


def skew_residual(q: Any, qd: Any, params: RPRParams) -> Any:
    """max |N + Nᵀ| with N = Ḋ − 2C (Ḋ analytic): zero to round-off, shape (...)."""
    N = inertia_matrix_dot(q, qd, params) - 2.0 * coriolis_matrix(q, qd, params)
    return np.abs(N + np.swapaxes(N, -1, -2)).max(axis=(-2, -1))


def el_ne_residual(q: Any, qd: Any, qdd: Any, params: RPRParams) -> float:
    """max |τ_EL − u_NE| at one state: eq. (25) against eqs. (44)-(46) [N·m or N]."""
    tau = inverse_dynamics(q, qd, qdd, params)
    u = newton_euler(q, qd, qdd, params).u
    return float(np.abs(tau - u).max())
