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

__all__ = ["Derivation", "KernelPlan", "Symbols", "derive", "kernel_plans", "symbols"]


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


@dataclass(frozen=True)
class KernelPlan:
    """A straight-line program for a fast numeric kernel, proved equal to the derivation.

    ``constants`` are parameter-only quantities (computed once per ``RPRParams``), ``steps`` are
    assignments over the state, the constants and earlier steps, in order; ``outputs`` are
    expressions over all of these. ``expanded()`` substitutes everything back into the seed's
    symbols, so that a test (and ``rpr_core.codegen``) can check the plan against ``derive()``.
    """

    name: str
    doc: str
    args: tuple[sp.Symbol, ...]
    constants: tuple[tuple[sp.Symbol, sp.Expr], ...]
    steps: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[sp.Expr, ...]

    def expanded(self) -> list[sp.Expr]:
        """The outputs as expressions in the seed's symbols only."""
        subs = dict(self.constants)
        values: dict[sp.Symbol, sp.Expr] = {}
        for sym, expr in self.steps:
            values[sym] = expr.xreplace(values).xreplace(subs)
        return [sp.sympify(e).xreplace(values).xreplace(subs) for e in self.outputs]


def _plan_constants(s: Symbols) -> dict[str, tuple[sp.Symbol, sp.Expr]]:
    """Parameter groups of the planar recursion, each named after what it is."""
    groups = {
        "l1": s.l1,
        "g": s.g,
        "M23": s.m2 + s.m3,  # mass carried by the slider [kg]
        "K3": s.lc3 * s.m3,  # first moment of link 3 about joint 3 [kg·m]
        "B3": s.I3z + s.lc3**2 * s.m3,  # inertia of link 3 about joint 3 [kg·m²]
        "A12": s.I1z + s.I2z + s.lc1**2 * s.m1,  # links 1, 2 about the base, without m2 d² [kg·m²]
        "G1": s.g * s.lc1 * s.m1,  # gravity moment of link 1 per cos q1 [N·m]
    }
    return {name: (sp.Symbol(name, real=True), expr) for name, expr in groups.items()}


@functools.lru_cache(maxsize=1)
def kernel_plans() -> tuple[KernelPlan, KernelPlan]:
    """The Newton-Euler recursion of eqs. (27)-(46), written in the plane: the fast kernels.

    Every link moves in the plane, so each acceleration and force has two components. At joint 3
    (distance d = l1 + q2 along link 1) the point's acceleration minus gravity, along link 1
    (radial, z1) and across it (tangential, x2), is (X, Y) = (q̈2 − d q̇1² + g s1,
    d q̈1 + 2 q̇1 q̇2 + g c1): the seed's a_c,2 − g_2 = (Y, −X, 0) in frame 2. Link 3's COM adds
    l_c3 (−ω3², α3) along and across link 3, which is turned by q3 from link 1; f_3, f_2 and the
    moments follow as in (29)-(43), and with c3² + s3² = 1 used once

    - u3 = B3 α3 + K3 (c3 Y − s3 X)                                 (33, 46)
    - u2 = M23 X − K3 (c3 ω3² + s3 α3)                              (37, 45)
    - u1 = u3 + d (M23 Y + K3 (c3 α3 − s3 ω3²)) + A12 q̈1 + G1 c1    (38, 43, 44)

    with ω3 = q̇1 + q̇3, α3 = q̈1 + q̈3 and the constants of ``_plan_constants``. The second plan is
    the same recursion with q̈ = 0, which gives h = C q̇ + g, and the entries of D (5)-(10) in the
    same variables, for forward dynamics.
    """
    s = symbols()
    k = _plan_constants(s)
    l1, g, M23, K3, B3, A12, G1 = (k[n][0] for n in ("l1", "g", "M23", "K3", "B3", "A12", "G1"))
    q1, q2, q3 = s.q
    qd1, qd2, qd3 = s.qd
    names = "c1 s1 c3 s3 d X Y w3 w3s a3 u3 d12 d13 h3 kc ks"
    c1, s1, c3, s3, d, X, Y, w3, w3s, a3, u3, d12, d13, h3, kc, ks = sp.symbols(names, real=True)

    def steps(qdd: tuple[sp.Expr, sp.Expr, sp.Expr]) -> list[tuple[sp.Symbol, sp.Expr]]:
        return [(c1, sp.cos(q1)), (s1, sp.sin(q1)), (c3, sp.cos(q3)), (s3, sp.sin(q3)),
                (d, l1 + q2),
                (X, qdd[1] - d * qd1**2 + g * s1),  # radial: a_c,2 − g_2 along link 1
                (Y, d * qdd[0] + 2 * qd1 * qd2 + g * c1),  # tangential
                (w3, qd1 + qd3), (w3s, w3**2)]

    consts = tuple(k.values())
    tau = KernelPlan(
        name="tau", doc="τ = (τ1, f2, τ3) of eq. (25), by the planar Newton-Euler recursion.",
        args=s.q + s.qd + s.qdd, constants=consts,
        steps=tuple(steps(s.qdd) + [
            (a3, s.qdd[0] + s.qdd[2]),
            (kc, K3 * c3), (ks, K3 * s3),  # link 3's first moment along and across link 1
            (u3, B3 * a3 + kc * Y - ks * X)]),
        outputs=(u3 + d * (M23 * Y + kc * a3 - ks * w3s) + A12 * s.qdd[0] + G1 * c1,
                 M23 * X - kc * w3s - ks * a3,
                 u3))
    mass_bias = KernelPlan(
        name="mass_bias",
        doc="d11, d12, d13, d22, d23, d33 of D (5)-(10), then h = C q̇ + g, planar recursion.",
        args=s.q + s.qd, constants=consts,
        steps=tuple(steps((sp.Integer(0),) * 3) + [
            (kc, K3 * c3), (ks, K3 * s3),
            (d12, -ks), (d13, B3 + kc * d),
            (h3, kc * Y - ks * X)]),
        outputs=(A12 + d13 + d * (M23 * d + kc), d12, d13, M23, d12, B3,
                 h3 + d * (M23 * Y - ks * w3s) + G1 * c1,
                 M23 * X - kc * w3s,
                 h3))
    return tau, mass_bias
