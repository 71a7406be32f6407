"""Euler-Lagrange dynamics of the RPR arm, numerically: seed eqs. (3)-(25).

Every function takes a single state (shape (3,)) or any batch of states (shape (..., 3)) and a
``RPRParams``; all the arithmetic is in the generated kernels of ``rpr_core._generated``.

``inverse_dynamics`` and ``forward_dynamics`` are the hot paths. For one state given as float
arrays they run a generated straight-line function over Python floats (``*_state``), with the
cheapest input checks there are; anything else (lists, batches, bad input) takes the general
path, which validates, explains errors and evaluates the batch kernels chunk by chunk.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rpr_core import _generated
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

# The generated kernels, untyped: they run over floats and over arrays alike.
_k: Any = _generated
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


# States per kernel call on the batched path: the temporaries stay in cache and are recycled by
# the allocator instead of being faulted in afresh (about twice as fast as one call at 100 000).
_CHUNK = 12288


def _sincos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos x, sin x) of an array from one tangent of the half angle, t = tan(x/2):
    with r = 2/(1 + t²), cos x = r − 1 and sin x = t r. Within 2 ulp of 1 of ``np.cos`` and
    ``np.sin`` (|t| stays below 2e16, so nothing overflows), and cheaper than both: with
    ``np.cos`` and ``np.sin`` the batched inverse dynamics of ``bench/bench_dynamics.py`` takes
    about 20 % longer."""
    t = np.tan(0.5 * x)
    r = t * t
    r += 1.0
    np.divide(2.0, r, out=r)
    return r - 1.0, np.multiply(t, r, out=t)


def _chunked(kernel: Any, k: tuple[float, ...], n_out: int, shape: tuple[int, ...],
             arrays: list[np.ndarray]) -> np.ndarray:
    """A generated kernel over validated batches of states (``as_batch``), chunk by chunk.

    Returns shape (..., n_out): output j of the kernel in column j.
    """
    n = math.prod(shape)
    flat = [a.reshape(n, 3) for a in arrays]
    out = np.empty((n, n_out))
    for start in range(0, n, _CHUNK):
        rows = slice(start, start + _CHUNK)
        cols = (a[rows, i] for a in flat for i in range(3))
        values = kernel(*cols, k, sincos=_sincos)
        if values is None:  # a pivot of D's LDLᵀ that is not positive
            raise ValueError("D(q) is not positive definite at this state: q̈ is not determined "
                             "(check that link 3 has mass or inertia about joint 3)")
        for j, v in enumerate(values):
            out[rows, j] = v
    return out.reshape(shape + (n_out,))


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
    p = check_params(params).kernel_args
    shape, cols = _batch(q=q)
    return _symmetric(_k.inertia(*cols, p, **_NP), shape)


def christoffel_symbols(q: Any, params: RPRParams) -> np.ndarray:
    """Christoffel symbols of the first kind, seed eq. (11).

    Returns
    -------
    c : ndarray, shape (..., 3, 3, 3)
        ``c[..., i, j, k]`` = c_ijk (0-based) = ½ (∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k).
    """
    p = check_params(params).kernel_args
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
    p = check_params(params).kernel_args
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
    p = check_params(params).kernel_args
    shape, cols = _batch(q=q)
    return _stack(_k.gravity(*cols, p, **_NP), shape)


def energy(q: Any, qd: Any, params: RPRParams) -> tuple[Any, Any]:
    """Kinetic energy T = ½ q̇ᵀ D q̇ and potential energy P of seed eq. (23).

    Returns
    -------
    T, V : float or ndarray, shape (...)
        [J]. Floats for a single state.
    """
    p = check_params(params).kernel_args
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

    Evaluated by the Newton-Euler recursion written in the plane (``symbolic.kernel_plans``),
    which is proved identical to eq. (25) when the kernels are generated.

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
    try:
        k = params.kernel_constants
    except AttributeError:
        k = check_params(params).kernel_constants  # raises the explanatory ValueError
    tau = _k.inverse_dynamics_state(q, qd, qdd, k)  # one plain float state, else None
    if tau is not None:
        return tau
    return _chunked(_k.tau_batch, k, 3, *as_batch(q=q, qd=qd, qdd=qdd))


def forward_dynamics(q: Any, qd: Any, tau: Any, params: RPRParams) -> np.ndarray:
    """Joint accelerations q̈ solving D(q) q̈ = τ − C(q, q̇) q̇ − g(q), seed eq. (25).

    D is factored numerically (LDLᵀ, the generated ``forward_dynamics`` kernel over floats and its
    batched twin over arrays), never inverted symbolically.

    Parameters
    ----------
    q, qd : array_like, shape (..., 3)
    tau : array_like, shape (..., 3)
        (τ1 [N·m], f2 [N], τ3 [N·m]).
    params : RPRParams

    Returns
    -------
    qdd : ndarray, shape (..., 3)

    Raises
    ------
    ValueError
        Also when D(q) is not positive definite (an arm with a massless, inertia-free link 3, or
        everything at the base), where q̈ is not determined.

    Examples
    --------
    >>> p = RPRParams()
    >>> q, qd = [0.3, 0.1, -0.2], [0.5, -0.1, 1.0]
    >>> tau = inverse_dynamics(q, qd, [1.0, 2.0, 3.0], p)
    >>> forward_dynamics(q, qd, tau, p).round(12)
    array([1., 2., 3.])
    """
    try:
        k = params.kernel_constants
    except AttributeError:
        k = check_params(params).kernel_constants  # raises the explanatory ValueError
    qdd = _k.forward_dynamics_state(q, qd, tau, k)  # one plain float state, else None
    if qdd is not None:
        return qdd
    return _chunked(_k.forward_dynamics_batch, k, 3, *as_batch(q=q, qd=qd, tau=tau))


def inertia_matrix_dot(q: Any, qd: Any, params: RPRParams) -> np.ndarray:
    """Time derivative Ḋ = Σ_i ∂D/∂q_i q̇_i, computed analytically from eqs. (5)-(10).

    Returns
    -------
    D_dot : ndarray, shape (..., 3, 3)
    """
    p = check_params(params).kernel_args
    shape, cols = _batch(q=q, qd=qd)
    return _symmetric(_k.inertia_dot(*cols, p, **_NP), shape)
