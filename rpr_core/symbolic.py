"""The symbolic derivation of Problem 7.9: Euler-Lagrange (seed eqs. 1-25) and Newton-Euler (26-46).

This is the project's only symbolic module. It derives D(q), the Christoffel symbols, C(q, q̇),
P(q), g(q) and τ from the geometry of the arm, and runs the Newton-Euler recursion on symbols.
``rpr_core.codegen`` turns the results into the numeric kernels of ``rpr_core._generated``;
nothing else at run time needs sympy, and ``import rpr_core`` does not import this module.

Examples
--------
>>> from rpr_core import symbolic
>>> d = symbolic.derive()
>>> d.D[1, 1]
m_2 + m_3
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from rpr_core.newton_euler import Recursion, dh_rotations, recursion

__all__ = ["Derivation", "Symbols", "derive", "symbols"]


@dataclass(frozen=True)
class Symbols:
    """The seed's symbols: joint variables, their rates and the parameters."""

    q: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    qd: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    qdd: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    m1: sp.Symbol
    m2: sp.Symbol
    m3: sp.Symbol
    l1: sp.Symbol
    lc1: sp.Symbol
    lc3: sp.Symbol
    l3: sp.Symbol
    I1z: sp.Symbol
    I2z: sp.Symbol
    I3z: sp.Symbol
    g: sp.Symbol

    @property
    def params(self) -> tuple[sp.Symbol, ...]:
        """The dynamic parameters in kernel order (``RPRParams.kernel_args``)."""
        return (self.m1, self.m2, self.m3, self.l1, self.lc1, self.lc3,
                self.I1z, self.I2z, self.I3z, self.g)


@functools.lru_cache(maxsize=1)
def symbols() -> Symbols:
    """The seed's symbols, named so that sympy prints them as the seed writes them."""
    pos = {"real": True, "positive": True}
    real = {"real": True}
    return Symbols(
        q=sp.symbols("q_1 q_2 q_3", **real),
        qd=sp.symbols("qdot_1 qdot_2 qdot_3", **real),
        qdd=sp.symbols("qddot_1 qddot_2 qddot_3", **real),
        m1=sp.Symbol("m_1", **pos),
        m2=sp.Symbol("m_2", **pos),
        m3=sp.Symbol("m_3", **pos),
        l1=sp.Symbol("l_1", **pos),
        lc1=sp.Symbol("l_{c1}", **pos),
        lc3=sp.Symbol("l_{c3}", **pos),
        l3=sp.Symbol("l_3", **pos),
        I1z=sp.Symbol("I_{1,z}", **pos),
        I2z=sp.Symbol("I_{2,z}", **pos),
        I3z=sp.Symbol("I_{3,z}", **pos),
        g=sp.Symbol("g", **pos),
    )


@dataclass(frozen=True)
class Derivation:
    """Every symbolic quantity of the seed, derived from the arm's geometry.

    Attributes
    ----------
    p_c : list of Matrix (3, 1)
        COM positions of links 1-3 in frame 0 (seed README, geometry).
    J_v, J_w : list of Matrix (3, 3)
        Linear and angular velocity Jacobians of each COM, eqs. (1)-(2).
    D : Matrix (3, 3)
        Inertia matrix, eqs. (3)-(10).
    christoffel : list (3, 3, 3)
        ``christoffel[i][j][k]`` = c_ijk of eq. (11), 0-based.
    C : Matrix (3, 3)
        ``C[k, j] = Σ_i c_ijk q̇_i``, eqs. (12)-(22).
    P : Expr
        Potential energy, eq. (23).
    g : Matrix (3, 1)
        Gravity vector ∂P/∂q, eq. (24).
    tau : Matrix (3, 1)
        D q̈ + C q̇ + g, eq. (25).
    T : Expr
        Kinetic energy ½ q̇ᵀ D q̇.
    D_dot : Matrix (3, 3)
        dD/dt = Σ_i ∂D/∂q_i q̇_i.
    ne : newton_euler.Recursion
        The Newton-Euler recursion run on symbols, eqs. (26)-(46).
    """

    sym: Symbols
    p_c: list[sp.Matrix]
    J_v: list[sp.Matrix]
    J_w: list[sp.Matrix]
    D: sp.Matrix
    christoffel: list[list[list[sp.Expr]]]
    C: sp.Matrix
    P: sp.Expr
    g: sp.Matrix
    tau: sp.Matrix
    T: sp.Expr
    D_dot: sp.Matrix
    ne: Recursion


def _com_positions(s: Symbols) -> list[sp.Matrix]:
    """COM positions in frame 0 (seed README): lc1·(c1, s1); (l1+q2)(c1, s1); + lc3·(c13, s13)."""
    q1, q2, q3 = s.q
    u1 = sp.Matrix([sp.cos(q1), sp.sin(q1), 0])
    u13 = sp.Matrix([sp.cos(q1 + q3), sp.sin(q1 + q3), 0])
    return [s.lc1 * u1, (s.l1 + q2) * u1, (s.l1 + q2) * u1 + s.lc3 * u13]


@functools.lru_cache(maxsize=1)
def derive() -> Derivation:
    """Run the whole derivation once (a few seconds) and cache it."""
    s = symbols()
    q = sp.Matrix(s.q)
    qd = sp.Matrix(s.qd)
    qdd = sp.Matrix(s.qdd)

    p_c = _com_positions(s)
    J_v = [p.jacobian(q) for p in p_c]  # eq. (2)
    J_w = [sp.Matrix([[0, 0, 0], [0, 0, 0], [1, 0, 0]]),  # eq. (1)
           sp.Matrix([[0, 0, 0], [0, 0, 0], [1, 0, 0]]),
           sp.Matrix([[0, 0, 0], [0, 0, 0], [1, 0, 1]])]

    # eq. (3): only the z-z inertia matters, since every ω is along z0.
    masses = (s.m1, s.m2, s.m3)
    inertias = (s.I1z, s.I2z, s.I3z)
    D = sp.zeros(3, 3)
    for m, I, Jv, Jw in zip(masses, inertias, J_v, J_w):
        D += m * Jv.T * Jv + Jw.T * sp.diag(0, 0, I) * Jw
    D = D.applyfunc(lambda e: sp.expand(sp.trigsimp(sp.expand(e))))

    # eq. (11): c_ijk = ½ (∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k)
    christoffel = [[[sp.simplify(sp.Rational(1, 2) * (sp.diff(D[k, j], s.q[i])
                                                      + sp.diff(D[k, i], s.q[j])
                                                      - sp.diff(D[i, j], s.q[k])))
                     for k in range(3)] for j in range(3)] for i in range(3)]
    # eq. (12): C_kj = Σ_i c_ijk q̇_i
    C = sp.Matrix(3, 3, lambda k, j: sp.expand(sum(christoffel[i][j][k] * s.qd[i]
                                                   for i in range(3))))

    # eq. (23): P = Σ m_i g y_ci, gravity along −y0.
    P = sp.expand(sum(m * s.g * p[1] for m, p in zip(masses, p_c)))
    g = sp.Matrix([sp.diff(P, qi) for qi in s.q])  # eq. (24)
    tau = (D * qdd + C * qd + g).applyfunc(sp.expand)  # eq. (25)

    T = sp.expand((qd.T * D * qd)[0, 0] / 2)
    D_dot = D.applyfunc(lambda e: sp.expand(sum(sp.diff(e, qi) * qdi
                                                for qi, qdi in zip(s.q, s.qd))))

    ne = recursion(
        rotations=dh_rotations(sp.cos(s.q[0]), sp.sin(s.q[0]),
                                   sp.cos(s.q[2]), sp.sin(s.q[2])),
        q2=s.q[1], qd=s.qd, qdd=s.qdd,
        m=masses, I_z=inertias, l1=s.l1, lc1=s.lc1, lc3=s.lc3, l3=s.l3, g=s.g,
    )
    return Derivation(sym=s, p_c=p_c, J_v=J_v, J_w=J_w, D=D, christoffel=christoffel, C=C,
                      P=P, g=g, tau=tau, T=T, D_dot=D_dot, ne=ne)
