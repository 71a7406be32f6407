"""rpr_core.symbolic against the seed's printed formulas, symbolically: simplify(a - b) == 0."""

from __future__ import annotations

import doctest
import random

import sympy as sp

from rpr_core import symbolic
from rpr_core.newton_euler import dh_rotations


def zero(expr: sp.Expr) -> bool:
    """True when ``expr`` is identically 0: angle sums expanded first, then ``sp.simplify``.

    A difference that is not zero shows at a random point, and ``simplify`` on a large non-zero
    expression can take minutes, so a numeric look decides those first.
    """
    e = sp.expand(sp.expand_trig(sp.sympify(expr)))
    if e == 0:
        return True
    q = symbolic.symbols().q
    e = sp.expand(e.subs({sp.sin(qi) ** 2: 1 - sp.cos(qi) ** 2 for qi in q}))  # s² + c² = 1
    if e == 0:
        return True
    rng = random.Random(0)
    symbols = sorted(e.free_symbols, key=str)
    for _ in range(3):
        value = e.evalf(subs={x: rng.uniform(0.3, 1.7) for x in symbols})
        if abs(value) > 1e-9:
            return False
    return bool(sp.simplify(e) == 0)


def same(a: sp.Matrix, b: sp.Matrix) -> bool:
    a, b = sp.Matrix(a), sp.Matrix(b)
    return a.shape == b.shape and all(zero(x - y) for x, y in zip(a, b))


def test_jacobians_eqs_1_2(derivation, seed):
    for i in range(3):
        assert same(derivation.J_w[i], seed[f"J_w{i + 1}"])
        assert same(derivation.J_v[i], seed[f"J_v{i + 1}"])


def test_inertia_matrix_eqs_5_10(derivation, seed):
    D = derivation.D
    for i, j in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]:
        assert zero(D[i, j] - seed[f"d{i + 1}{j + 1}"]), (i, j)
        assert zero(D[j, i] - seed[f"d{i + 1}{j + 1}"]), (j, i)


def test_coriolis_matrix_eqs_14_22(derivation, seed):
    for k in range(3):
        for j in range(3):
            assert zero(derivation.C[k, j] - seed[f"C{k + 1}{j + 1}"]), (k, j)


def test_christoffel_symbols_eq_11(derivation):
    """c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k), recomputed here from the seed's D."""
    s = derivation.sym
    from seed_equations import seed as typed

    D = typed()["D"]
    for i in range(3):
        for j in range(3):
            for k in range(3):
                c = (sp.diff(D[k, j], s.q[i]) + sp.diff(D[k, i], s.q[j])
                     - sp.diff(D[i, j], s.q[k])) / 2
                assert zero(derivation.christoffel[i][j][k] - c), (i, j, k)
                assert zero(derivation.christoffel[i][j][k] - derivation.christoffel[j][i][k])


def test_potential_and_gravity_eqs_23_24(derivation, seed):
    assert zero(derivation.P - seed["P"])
    assert same(derivation.g, seed["g"])
    # g = ∂P/∂q, eq. (24), from the seed's own P
    s = derivation.sym
    assert same(sp.Matrix([sp.diff(seed["P"], qi) for qi in s.q]), seed["g"])


def test_equations_of_motion_eq_25(derivation, seed):
    assert same(derivation.tau, seed["tau"])


def test_kinetic_energy_and_D_dot(derivation, seed):
    s = derivation.sym
    qd = sp.Matrix(s.qd)
    assert zero(derivation.T - (qd.T * seed["D"] * qd)[0, 0] / 2)
    t = sp.Symbol("t")
    path = {qi: sp.Function(f"x{n}")(t) for n, qi in enumerate(s.q)}
    for a, b in zip(derivation.D_dot, seed["D"]):
        db = sp.diff(b.xreplace(path), t)
        db = db.subs({sp.diff(path[qi], t): qdi for qi, qdi in zip(s.q, s.qd)})
        db = db.xreplace({v: k for k, v in path.items()})
        assert zero(a - db)


def test_rotations_eq_26(seed):
    s = symbolic.symbols()
    q1, q3 = s.q[0], s.q[2]
    R = dh_rotations(sp.cos(q1), sp.sin(q1), sp.cos(q3), sp.sin(q3))
    for mine, key in zip(R, ("R_0_1", "R_1_2", "R_2_3")):
        assert same(sp.Matrix(mine), seed[key])


def test_newton_euler_forward_recursion_eqs_27_28(derivation, seed):
    ne = derivation.ne
    for i in range(3):
        assert same(sp.Matrix(ne.omega[i]), seed["omega"][i])
        assert same(sp.Matrix(ne.g[i]), seed["g_i"][i])
    assert same(sp.Matrix(ne.a_c[0]), seed["a_c1"])  # (27)
    assert same(sp.Matrix(ne.a_c[1]), seed["a_c2"])  # between (27) and (28)
    assert same(sp.Matrix(ne.a_c[2]), seed["a_c3"])  # (28)
    assert same(sp.Matrix(ne.a_e[1]), seed["a_c2"])  # a_e,2 = a_c,2 (seed, after a_c,2)
    assert same(sp.Matrix(ne.a_e[0]), sp.zeros(3, 1))  # a_e,1 = 0


def test_newton_euler_backward_recursion_eqs_29_43(derivation, seed):
    ne = derivation.ne
    for i in range(3):
        assert same(sp.Matrix(ne.f[i]), seed["f"][i]), f"f_{i + 1}"
        assert same(sp.Matrix(ne.tau[i]), seed["tau_i"][i]), f"tau_{i + 1}"


def test_actuated_efforts_eqs_44_46(derivation, seed):
    ne = derivation.ne
    assert same(sp.Matrix(ne.u), sp.Matrix([seed["u1"], seed["u2"], seed["u3"]]))
    # the seed's reading of u: (τ_1y, −f_2y, τ_3z)
    assert zero(seed["u1"] - seed["tau1y"])
    assert zero(seed["u2"] + seed["f2y"])
    assert zero(seed["u3"] - seed["tau3z"])
    # and Euler-Lagrange = Newton-Euler, eq. (25) against (44)-(46)
    assert same(seed["tau"], sp.Matrix([seed["u1"], seed["u2"], seed["u3"]]))


def test_kernel_plans_equal_the_derivation(derivation):
    """The straight-line programs behind the fast kernels are identically τ, D and C q̇ + g."""
    tau, mass_bias = symbolic.kernel_plans()
    assert same(sp.Matrix(tau.expanded()), derivation.tau)
    h = derivation.C * sp.Matrix(derivation.sym.qd) + derivation.g
    upper = [derivation.D[i, j] for i, j in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]]
    assert same(sp.Matrix(mass_bias.expanded()), sp.Matrix(upper + list(h)))


def test_a_wrong_formula_is_detected(derivation, seed):
    """The comparison can fail: a slip of the kind the seed's text could hold is caught."""
    s = derivation.sym
    slip = seed["d13"] + s.lc3 * s.m3 * s.q[1] * sp.cos(s.q[2])  # 2× the q2 term, as in d11
    assert not zero(derivation.D[0, 2] - slip)
    assert not same(derivation.ne.u, seed["f"][1])


def test_doctests():
    result = doctest.testmod(symbolic)
    assert result.attempted > 0 and result.failed == 0
