"""Euler-Lagrange dynamics of the RPR arm, numerically: seed eqs. (3)-(25).

Every function takes a single state (shape (3,)) or any batch of states (shape (..., 3)) and a
``RPRParams``. A single state of plain floats takes a fast path through the generated kernels
over Python floats; batches run the same kernels over numpy arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpr_core import _generated as _k
from rpr_core._validate import all_finite, as_batch, check_params, single_state
from rpr_core.params import RPRParams

__all__ = [
    "christoffel_symbols",
    "coriolis_matrix",
    "energy",
    "forward_dynamics",
    "gravity_vector",
    "inertia_matrix",
    "inertia_matrix_dot",
    "inverse_dynamics",
]

_NP = {"sin": np.sin, "cos": np.cos}
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def _fast(*xs: Any) -> list[float] | None:
    """All arguments as one flat list of floats, if each is a plain finite single state."""
    flat: list[float] = []
    for x in xs:
        v = single_state(x)
        if v is None:
            return None
        flat += v
    return flat if all_finite(flat) else None


def _batch(**states: Any) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Validated, broadcast states, split into their columns q1, q2, q3, qd1, ..."""
    shape, arrays = as_batch(**states)
    return shape, [a[..., i] for a in arrays for i in range(3)]


def _symmetric(upper: tuple[Any, ...], shape: tuple[int, ...]) -> np.ndarray:
    M = np.empty(shape + (3, 3))
    for (i, j), v in zip(_UPPER, upper):
        M[..., i, j] = v
        M[..., j, i] = v
    return M


def inertia_matrix(q: Any, params: RPRParams) -> np.ndarray:
    """Inertia matrix D(q), seed eqs. (3)-(10).

    Parameters
    ----------
    q : array_like, shape (..., 3)
        Joint positions (θ1 [rad], d2 [m], θ3 [rad]).
    params : RPRParams

    Returns
    -------
    D : ndarray, shape (..., 3, 3)
        Symmetric positive definite [kg·m², kg·m, kg].

    Examples
    --------
    >>> p = RPRParams()
    >>> float(inertia_matrix([0.0, 0.1, 0.0], p)[1, 1]) == p.m2 + p.m3  # eq. (8)
    True
    """
    p = check_params(params)
    shape, cols = _batch(q=q)
    return _symmetric(_k.inertia(*cols, p, **_NP), shape)


def christoffel_symbols(q: Any, params: RPRParams) -> np.ndarray:
    """Christoffel symbols of the first kind, seed eq. (11).

    Returns
    -------
    c : ndarray, shape (..., 3, 3, 3)
        ``c[..., i, j, k]`` = c_ijk (0-based) = ½ (∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k).
    """
    p = check_params(params)
    shape, cols = _batch(q=q)
    flat = _k.christoffel(*cols, p, **_NP)
    c = np.empty(shape + (27,))
    for n, v in enumerate(flat):
        c[..., n] = v
    return c.reshape(shape + (3, 3, 3))


def coriolis_matrix(q: Any, qd: Any, params: RPRParams) -> np.ndarray:
    """Coriolis and centrifugal matrix C(q, q̇), seed eqs. (12)-(22): ``C[k, j] = Σ_i c_ijk q̇_i``.

    Returns
    -------
    C : ndarray, shape (..., 3, 3)
    """
    p = check_params(params)
    shape, cols = _batch(q=q, qd=qd)
    C = np.empty(shape + (9,))
    for n, v in enumerate(_k.coriolis(*cols, p, **_NP)):
        C[..., n] = v
    return C.reshape(shape + (3, 3))


def gravity_vector(q: Any, params: RPRParams) -> np.ndarray:
    """Gravity vector g(q) = ∂P/∂q, seed eq. (24).

    Returns
    -------
    g : ndarray, shape (..., 3)
        [N·m, N, N·m]; zero in the horizontal plane (``params.g == 0``).
    """
    p = check_params(params)
    shape, cols = _batch(q=q)
    return _stack(_k.gravity(*cols, p, **_NP), shape)


def energy(q: Any, qd: Any, params: RPRParams) -> tuple[Any, Any]:
    """Kinetic energy T = ½ q̇ᵀ D q̇ and potential energy P of seed eq. (23).

    Returns
    -------
    T, V : float or ndarray, shape (...)
        [J]. Floats for a single state.
    """
    p = check_params(params)
    flat = _fast(q, qd)
    if flat is not None:
        return _k.kinetic(*flat, p)[0], _k.potential(*flat[:3], p)[0]
    shape, cols = _batch(q=q, qd=qd)
    T = np.broadcast_to(_k.kinetic(*cols, p, **_NP)[0], shape).astype(float)
    V = np.broadcast_to(_k.potential(*cols[:3], p, **_NP)[0], shape).astype(float)
    return T, V


def _stack(values: tuple[Any, ...], shape: tuple[int, ...]) -> np.ndarray:
    out = np.empty(shape + (len(values),))
    for n, v in enumerate(values):
        out[..., n] = v
    return out


def inverse_dynamics(q: Any, qd: Any, qdd: Any, params: RPRParams) -> np.ndarray:
    """Joint efforts τ = D(q) q̈ + C(q, q̇) q̇ + g(q), seed eq. (25).

    Parameters
    ----------
    q, qd, qdd : array_like, shape (..., 3)
        Joint positions, velocities and accelerations (broadcast together).
    params : RPRParams

    Returns
    -------
    tau : ndarray, shape (..., 3)
        (τ1 [N·m], f2 [N], τ3 [N·m]).

    Examples
    --------
    >>> p = RPRParams(g=0.0)
    >>> inverse_dynamics([0.3, 0.1, -0.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], p)
    array([0., 0., 0.])
    """
    p = check_params(params)
    flat = _fast(q, qd, qdd)
    if flat is not None:
        return np.array(_k.inverse_dynamics(*flat, p))
    shape, cols = _batch(q=q, qd=qd, qdd=qdd)
    return _stack(_k.inverse_dynamics(*cols, p, **_NP), shape)


def _solve_spd3(d11: float, d12: float, d13: float, d22: float, d23: float, d33: float,
                b1: float, b2: float, b3: float) -> tuple[float, float, float]:
    """Solve D x = b for a symmetric positive definite 3×3 D by Cholesky, in plain floats."""
    l11 = d11**0.5
    l21 = d12 / l11
    l31 = d13 / l11
    l22 = (d22 - l21 * l21) ** 0.5
    l32 = (d23 - l31 * l21) / l22
    l33 = (d33 - l31 * l31 - l32 * l32) ** 0.5
    y1 = b1 / l11
    y2 = (b2 - l21 * y1) / l22
    y3 = (b3 - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    x1 = (y1 - l21 * x2 - l31 * x3) / l11
    return x1, x2, x3


def forward_dynamics(q: Any, qd: Any, tau: Any, params: RPRParams) -> np.ndarray:
    """Joint accelerations q̈ solving D(q) q̈ = τ − C(q, q̇) q̇ − g(q), seed eq. (25).

    D is factored numerically (Cholesky), never inverted symbolically.

    Parameters
    ----------
    q, qd : array_like, shape (..., 3)
    tau : array_like, shape (..., 3)
        (τ1 [N·m], f2 [N], τ3 [N·m]).
    params : RPRParams

    Returns
    -------
    qdd : ndarray, shape (..., 3)

    Examples
    --------
    >>> p = RPRParams()
    >>> q, qd = [0.3, 0.1, -0.2], [0.5, -0.1, 1.0]
    >>> tau = inverse_dynamics(q, qd, [1.0, 2.0, 3.0], p)
    >>> forward_dynamics(q, qd, tau, p).round(12)
    array([1., 2., 3.])
    """
    p = check_params(params)
    flat = _fast(q, qd, tau)
    if flat is not None:
        d11, d12, d13, d22, d23, d33, h1, h2, h3 = _k.mass_and_bias(*flat[:6], p)
        return np.array(_solve_spd3(d11, d12, d13, d22, d23, d33,
                                    flat[6] - h1, flat[7] - h2, flat[8] - h3))
    shape, cols = _batch(q=q, qd=qd, tau=tau)
    out = _k.mass_and_bias(*cols[:6], p, **_NP)
    D = _symmetric(out[:6], shape)
    rhs = _stack(tuple(t - h for t, h in zip(cols[6:], out[6:])), shape)
    return np.linalg.solve(D, rhs[..., None])[..., 0]


def inertia_matrix_dot(q: Any, qd: Any, params: RPRParams) -> np.ndarray:
    """Time derivative Ḋ = Σ_i ∂D/∂q_i q̇_i, computed analytically from eqs. (5)-(10).

    Returns
    -------
    D_dot : ndarray, shape (..., 3, 3)
    """
    p = check_params(params)
    shape, cols = _batch(q=q, qd=qd)
    return _symmetric(_k.inertia_dot(*cols, p, **_NP), shape)
