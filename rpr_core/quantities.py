"""Every quantity of the arm at one state, each computed once, when first read.

``quantities_at(q, qd, qdd, params)`` gives a frozen ``Quantities``: the display (one per display
update), the lessons' named values and the figures all read the same object, so each quantity has
one definition here. Groups are ``rpr_core._lazy.lazy`` attributes: a reader of D pays for one
inertia-matrix evaluation, not for a Newton-Euler recursion. Every array is a read-only copy.

Examples
--------
>>> from rpr_core import RPRParams
>>> x = quantities_at((0.0, 0.1, 0.0), (0, 0, 0), (0, 0, 0), RPRParams())
>>> bool(x.D[1, 1] == RPRParams().m2 + RPRParams().m3)
True
>>> bool(x.el_ne < 1e-12)
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rpr_core._excerpt import excerpt
from rpr_core._lazy import lazy
from rpr_core._validate import vec3
from rpr_core.dynamics import (
    christoffel_symbols,
    coriolis_matrix,
    energy,
    gravity_vector,
    inertia_matrix,
    inertia_matrix_dot,
)
from rpr_core.kinematics import (
    angular_jacobians,
    com_positions,
    frame_transforms,
    joint_positions,
    linear_jacobians,
)
from rpr_core.newton_euler import NewtonEulerResult, newton_euler
from rpr_core.params import RPRParams

__all__ = ["Quantities", "joint_state", "quantities_at"]


def _ro(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def joint_state(label: str, v: Any) -> np.ndarray:
    """``v`` as a read-only float array of shape (3,); ``ValueError`` naming ``label`` unless it
    is 3 finite numbers (checked by the one 3-vector check, ``rpr_core._validate.vec3``, in the
    words a lesson's author has always read)."""
    try:
        return _ro(vec3(label, v))
    except ValueError:
        raise ValueError(f"{label} must be 3 finite numbers (got {excerpt(v)})") from None


@dataclass(frozen=True, eq=False)
class Quantities:
    """The quantities at the state (q, q̇, q̈) of an arm (seed notation, 0-based indices).

    Build with :func:`quantities_at`. Each attribute is computed on first access and kept.

    Attributes
    ----------
    q, qd, qdd : ndarray, shape (3,)
        Joint positions [rad, m, rad], velocities and accelerations.
    params : RPRParams
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    params: RPRParams

    # --- Euler-Lagrange ---------------------------------------------------------------------
    @lazy
    def D(self) -> np.ndarray:
        """Inertia matrix D(q), shape (3, 3), eqs. (3)-(10)."""
        return _ro(inertia_matrix(self.q, self.params))

    @lazy
    def christoffel(self) -> np.ndarray:
        """Christoffel symbols c_ijk, shape (3, 3, 3), eq. (11)."""
        return _ro(christoffel_symbols(self.q, self.params))

    @lazy
    def C(self) -> np.ndarray:
        """Coriolis matrix C(q, q̇), shape (3, 3), eqs. (12)-(22)."""
        return _ro(coriolis_matrix(self.q, self.qd, self.params))

    @lazy
    def g(self) -> np.ndarray:
        """Gravity vector g(q) = ∂P/∂q, shape (3,), eq. (24) [N·m, N, N·m]."""
        return _ro(gravity_vector(self.q, self.params))

    @lazy
    def Dqdd(self) -> np.ndarray:
        """The term D q̈ of eq. (25), shape (3,)."""
        return _ro(self.D @ self.qdd)

    @lazy
    def Cqd(self) -> np.ndarray:
        """The term C q̇ of eq. (25), shape (3,)."""
        return _ro(self.C @ self.qd)

    @lazy
    def tau(self) -> np.ndarray:
        """τ = D q̈ + C q̇ + g, shape (3,), eq. (25) [N·m, N, N·m]."""
        return _ro(self.Dqdd + self.Cqd + self.g)

    @lazy
    def _energy(self) -> tuple[float, float]:
        T, V = energy(self.q, self.qd, self.params)
        return float(T), float(V)

    @property
    def T(self) -> float:
        """Kinetic energy ½ q̇ᵀ D q̇ [J]."""
        return self._energy[0]

    @property
    def V(self) -> float:
        """Potential energy P(q), eq. (23) [J]."""
        return self._energy[1]

    @property
    def E(self) -> float:
        """Total energy T + V [J]."""
        return self.T + self.V

    # --- properties of the model ------------------------------------------------------------
    @lazy
    def eig(self) -> np.ndarray:
        """Eigenvalues of D, ascending (all > 0), shape (3,)."""
        return _ro(np.linalg.eigvalsh(self.D))

    @lazy
    def detD(self) -> float:
        """det D."""
        return float(np.linalg.det(self.D))

    @lazy
    def Ddot(self) -> np.ndarray:
        """Ḋ = dD/dt (analytic), shape (3, 3)."""
        return _ro(inertia_matrix_dot(self.q, self.qd, self.params))

    @lazy
    def N(self) -> np.ndarray:
        """N = Ḋ − 2C, shape (3, 3): skew-symmetric."""
        return _ro(self.Ddot - 2.0 * self.C)

    @lazy
    def skew(self) -> float:
        """Skew residual max |N + Nᵀ| (zero to round-off)."""
        return float(np.abs(self.N + self.N.T).max())

    @lazy
    def el_ne(self) -> float:
        """Euler-Lagrange against Newton-Euler: max |τ − u|, eq. (25) vs (44)-(46)."""
        return float(np.abs(self.tau - self.ne.u).max())

    # --- kinematics ---------------------------------------------------------------------------
    @lazy
    def frames(self) -> np.ndarray:
        """T_0^1, T_0^2, T_0^3, shape (3, 4, 4), from the DH table."""
        return _ro(frame_transforms(self.q, self.params))

    @lazy
    def com(self) -> np.ndarray:
        """Centres of mass of links 1-3 in frame 0, shape (3, 3) [m]."""
        return _ro(com_positions(self.q, self.params))

    @lazy
    def origins(self) -> np.ndarray:
        """Origins of the DH frames 1-3 in frame 0, shape (3, 3) [m] (o3: the end effector)."""
        return _ro(joint_positions(self.q, self.params))

    @lazy
    def Jv(self) -> np.ndarray:
        """Linear velocity Jacobians J_v1..3, shape (3, 3, 3), eq. (2)."""
        return _ro(linear_jacobians(self.q, self.params))

    @lazy
    def Jw(self) -> np.ndarray:
        """Angular velocity Jacobians J_ω1..3, shape (3, 3, 3), eq. (1)."""
        return _ro(angular_jacobians(self.q, self.params))

    @lazy
    def v_com(self) -> np.ndarray:
        """COM velocities v_ci = J_vi q̇ in frame 0, shape (3, 3) [m/s], eq. (2)."""
        return _ro(self.Jv @ self.qd)

    @lazy
    def w(self) -> np.ndarray:
        """Link angular velocities J_ωi q̇ in frame 0, shape (3, 3) [rad/s], eq. (1)."""
        return _ro(self.Jw @ self.qd)

    # --- Newton-Euler -------------------------------------------------------------------------
    @lazy
    def ne(self) -> NewtonEulerResult:
        """The Newton-Euler recursion, eqs. (26)-(46)."""
        return newton_euler(self.q, self.qd, self.qdd, self.params)

    @lazy
    def a_com(self) -> np.ndarray:
        """COM accelerations a_ci in frame 0, shape (3, 3) [m/s²] (eqs. 27-28 turned by R_0^i)."""
        return _ro(np.einsum("nij,nj->ni", self.ne.R_0, self.ne.a_c))

    @lazy
    def a1t(self) -> float:
        """ã_1 = q̈_1 (l1 + q2) + 2 q̇_1 q̇_2, after eq. (38)."""
        return float(self.qdd[0] * (self.params.l1 + self.q[1]) + 2.0 * self.qd[0] * self.qd[1])


def quantities_at(q: Any, qd: Any, qdd: Any, params: RPRParams) -> Quantities:
    """The quantities at (q, q̇, q̈) for ``params``; ``ValueError`` unless each of q, qd, qdd is
    3 finite numbers.

    Parameters
    ----------
    q, qd, qdd : array_like, shape (3,)
        Joint positions [rad, m, rad], velocities and accelerations.
    params : RPRParams
    """
    return Quantities(joint_state("q", q), joint_state("qd", qd), joint_state("qdd", qdd),
                      params)
