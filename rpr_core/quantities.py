"""Every quantity of the arm at one state, each computed once, when first read.

``quantities_at(q, qd, qdd, arm)`` gives a frozen ``Quantities`` (``arm``: an ``Arm``, or the
seed's ``RPRParams``): the display (one per display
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
from rpr_core._validate import strict_floats, vec3
from rpr_core.arm import Arm, ArmNewtonEuler, seed_arm
from rpr_core.newton_euler import NewtonEulerResult, newton_euler
from rpr_core.params import RPRParams

__all__ = ["Quantities", "joint_state", "quantities_at"]


def _ro(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def joint_state(label: str, v: Any, n: int = 3) -> np.ndarray:
    """``v`` as a read-only float array of shape (n,); ``ValueError`` naming ``label`` unless it
    is n finite numbers (for the seed's 3 joints, the one 3-vector check,
    ``rpr_core._validate.vec3``, in the words a lesson's author has always read)."""
    try:
        if n == 3:
            return _ro(vec3(label, v))
        return _ro(strict_floats(label, v.tolist() if isinstance(v, np.ndarray) else v, n))
    except (ValueError, TypeError):
        raise ValueError(f"{label} must be {n} finite numbers (got {excerpt(v)})") from None


@dataclass(frozen=True, eq=False)
class Quantities:
    """The quantities at the state (q, q̇, q̈) of an arm (seed notation, 0-based indices).

    Build with :func:`quantities_at`. Each attribute is computed on first access and kept.
    Shapes are those of the seed's arm, n = 3; for an arm of n joints, each 3 that counts joints
    or links is n.

    Attributes
    ----------
    q, qd, qdd : ndarray, shape (n,)
        Joint positions [rad or m], velocities and accelerations.
    arm : Arm
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    arm: Arm

    @property
    def params(self) -> RPRParams:
        """The seed's parameters (``ValueError`` for any other arm)."""
        if self.arm.rpr is None:
            raise ValueError(f"the arm {excerpt(self.arm.name)} is not the seed's RPR: it has "
                             f"no RPRParams")
        return self.arm.rpr

    # --- Euler-Lagrange ---------------------------------------------------------------------
    @lazy
    def D(self) -> np.ndarray:
        """Inertia matrix D(q), shape (3, 3), eqs. (3)-(10)."""
        return _ro(self.arm.inertia_matrix(self.q))

    @lazy
    def christoffel(self) -> np.ndarray:
        """Christoffel symbols c_ijk, shape (3, 3, 3), eq. (11)."""
        return _ro(self.arm.christoffel_symbols(self.q))

    @lazy
    def C(self) -> np.ndarray:
        """Coriolis matrix C(q, q̇), shape (3, 3), eqs. (12)-(22)."""
        return _ro(self.arm.coriolis_matrix(self.q, self.qd))

    @lazy
    def g(self) -> np.ndarray:
        """Gravity vector g(q) = ∂P/∂q, shape (3,), eq. (24) [N·m, N, N·m]."""
        return _ro(self.arm.gravity_vector(self.q))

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
        T, V = self.arm.energy(self.q, self.qd)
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
        return _ro(self.arm.inertia_matrix_dot(self.q, self.qd))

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
        """T_0^1, ..., T_0^n, shape (n, 4, 4), from the DH table."""
        return _ro(self.arm.frame_transforms(self.q)[1:])

    @lazy
    def com(self) -> np.ndarray:
        """Centres of mass of links 1-3 in frame 0, shape (3, 3) [m]."""
        return _ro(self.arm.com_positions(self.q))

    @lazy
    def origins(self) -> np.ndarray:
        """Origins of the DH frames 1..n in frame 0, shape (n, 3) [m] (o_n: the end effector)."""
        return _ro(self.arm.joint_positions(self.q)[1:])

    @lazy
    def Jv(self) -> np.ndarray:
        """Linear velocity Jacobians J_v1..3, shape (3, 3, 3), eq. (2)."""
        return _ro(self.arm.linear_jacobians(self.q))

    @lazy
    def Jw(self) -> np.ndarray:
        """Angular velocity Jacobians J_ω1..3, shape (3, 3, 3), eq. (1)."""
        return _ro(self.arm.angular_jacobians(self.q))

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
    def ne(self) -> NewtonEulerResult | ArmNewtonEuler:
        """The Newton-Euler recursion, eqs. (26)-(46): the seed's own form (with its
        intermediates) for the seed's arm, ``ArmNewtonEuler`` for any other."""
        if self.arm.rpr is not None:
            return newton_euler(self.q, self.qd, self.qdd, self.arm.rpr)
        return self.arm.newton_euler(self.q, self.qd, self.qdd)

    @lazy
    def a_com(self) -> np.ndarray:
        """COM accelerations a_ci in frame 0, shape (3, 3) [m/s²] (eqs. 27-28 turned by R_0^i)."""
        ne = self.ne
        if isinstance(ne, ArmNewtonEuler):
            return _ro(ne.a_c_world)
        return _ro(np.einsum("nij,nj->ni", ne.R_0, ne.a_c))

    @lazy
    def a1t(self) -> float:
        """ã_1 = q̈_1 (l1 + q2) + 2 q̇_1 q̇_2, after eq. (38)."""
        p = self.params
        return float(self.qdd[0] * (p.l1 + self.q[1]) + 2.0 * self.qd[0] * self.qd[1])


def quantities_at(q: Any, qd: Any, qdd: Any, arm: Arm | RPRParams) -> Quantities:
    """The quantities at (q, q̇, q̈) of ``arm``; ``ValueError`` unless each of q, qd, qdd is
    n finite numbers.

    Parameters
    ----------
    q, qd, qdd : array_like, shape (n,)
        Joint positions [rad or m], velocities and accelerations.
    arm : Arm or RPRParams
        The arm, or the seed's parameters (its ``Arm.from_rpr``).
    """
    if isinstance(arm, RPRParams):
        arm = seed_arm(arm)
    elif not isinstance(arm, Arm):
        raise ValueError(f"arm must be an Arm or RPRParams (got {excerpt(arm)})")
    n = arm.n
    return Quantities(joint_state("q", q, n), joint_state("qd", qd, n),
                      joint_state("qdd", qdd, n), arm)

