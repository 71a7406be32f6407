"""rpr_core.dynamics: the seed's formulas, independent routes, batching and argument errors."""

from __future__ import annotations

import doctest
import itertools
import types

import numpy as np
import pytest
from hypothesis import given
from seed_equations import numeric
from strategies import arms, positions, random_batch, states, vectors

import rpr_core
from rpr_core import (
    RPRParams,
    christoffel_symbols,
    coriolis_matrix,
    dynamics,
    energy,
    forward_dynamics,
    gravity_vector,
    inertia_matrix,
    inertia_matrix_dot,
    inverse_dynamics,
)

P0 = RPRParams()
E = np.eye(3)


def close(a, b, scale=1.0, rtol=1e-11):
    """|a − b| small relative to the size of the quantities involved."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    tol = rtol * (1.0 + scale + np.abs(b).max(initial=0.0))
    return a.shape == b.shape and np.abs(a - b).max(initial=0.0) <= tol


# --- 1. the seed's printed formulas, numerically ------------------------------------------------


@given(arms(), positions())
def test_inertia_matrix_is_eqs_5_10(p, q):
    assert close(inertia_matrix(q, p), numeric("D", p, q))


@given(arms(), positions(), vectors(4.0))
def test_coriolis_matrix_is_eqs_14_22(p, q, qd):
    assert close(coriolis_matrix(q, qd, p), numeric("C", p, q, qd))


@given(arms(), positions())
def test_gravity_vector_is_eq_24(p, q):
    assert close(gravity_vector(q, p), numeric("g", p, q).ravel())


@given(arms(), positions(), vectors(4.0))
def test_potential_energy_is_eq_23(p, q, qd):
    T, V = energy(q, qd, p)
    assert close(V, numeric("P", p, q))
    assert close(T, 0.5 * qd @ numeric("D", p, q) @ qd)


@given(arms(), states())
def test_inverse_dynamics_is_eq_25(p, state):
    q, qd, qdd = state
    tau = inverse_dynamics(q, qd, qdd, p)
    assert close(tau, numeric("tau", p, q, qd, qdd).ravel())
    u = [numeric(k, p, q, qd, qdd) for k in ("u1", "u2", "u3")]  # eqs. (44)-(46)
    assert close(tau, np.array(u))


def test_a_known_state_by_hand():
    """At q = 0, q̇ = 0: τ is gravity only and D is (5)-(10) evaluated by hand."""
    p = RPRParams(m1=2.0, m2=1.5, m3=1.0, l1=0.5, lc1=0.25, lc3=0.2, I1z=0.04, I2z=0.02,
                  I3z=0.015, g=10.0)
    q = np.array([0.0, 0.1, 0.0])
    D = inertia_matrix(q, p)
    d11 = 0.04 + 0.02 + 0.015 + 2.0 * 0.25**2 + 2.5 * 0.6**2 + 1.0 * 0.2**2 + 2 * 0.6 * 0.2
    assert D[0, 0] == pytest.approx(d11, rel=1e-14)
    assert D[1, 1] == pytest.approx(2.5, rel=1e-14)
    assert D[0, 2] == pytest.approx(0.015 + 0.04 + 0.6 * 0.2, rel=1e-14)
    tau = inverse_dynamics(q, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], p)
    # arm horizontal to the right: τ1 = g Σ m x_c; the slider and joint 3 carry no moment along it
    assert tau == pytest.approx([10.0 * (2.0 * 0.25 + 1.5 * 0.6 + 1.0 * 0.8), 0.0, 10.0 * 0.2],
                                rel=1e-14, abs=1e-14)


# --- 2. independent routes ------------------------------------------------------------------------


@given(arms(), positions())
def test_D_column_by_column_from_inverse_dynamics(p, q):
    zero = np.zeros(3)
    g = gravity_vector(q, p)
    D = np.column_stack([inverse_dynamics(q, zero, E[j], p) - g for j in range(3)])
    assert close(D, inertia_matrix(q, p), scale=np.abs(g).max())


@given(arms(), positions())
def test_gravity_is_the_gradient_of_P(p, q):
    h = 1e-6
    dP = [(energy(q + h * E[i], np.zeros(3), p)[1] - energy(q - h * E[i], np.zeros(3), p)[1])
          / (2 * h) for i in range(3)]
    assert close(gravity_vector(q, p), dP, scale=np.abs(dP).max(), rtol=1e-7)


@given(arms(), positions(), vectors(4.0))
def test_C_qd_from_the_lagrangian(p, q, qd):
    """C q̇ = Ḋ q̇ − ½ ∂(q̇ᵀ D q̇)/∂q, with Ḋ and ∂/∂q by central differences of D."""
    h = 1e-6
    D_dot = (inertia_matrix(q + h * qd, p) - inertia_matrix(q - h * qd, p)) / (2 * h)
    grad = [qd @ (inertia_matrix(q + h * E[i], p) - inertia_matrix(q - h * E[i], p)) @ qd
            / (2 * h) for i in range(3)]
    expected = D_dot @ qd - 0.5 * np.array(grad)
    got = coriolis_matrix(q, qd, p) @ qd
    assert close(got, expected, scale=np.abs(expected).max(), rtol=1e-6)
    assert close(inverse_dynamics(q, qd, np.zeros(3), p) - gravity_vector(q, p), got,
                 scale=np.abs(gravity_vector(q, p)).max())


@given(arms(), positions())
def test_christoffel_symbols_from_differences_of_D(p, q):
    h = 1e-6
    dD = np.array([(inertia_matrix(q + h * E[i], p) - inertia_matrix(q - h * E[i], p)) / (2 * h)
                   for i in range(3)])  # dD[i, k, j] = ∂d_kj/∂q_i
    c = np.empty((3, 3, 3))
    for i, j, k in itertools.product(range(3), repeat=3):
        c[i, j, k] = 0.5 * (dD[i, k, j] + dD[j, k, i] - dD[k, i, j])  # eq. (11)
    got = christoffel_symbols(q, p)
    assert close(got, c, scale=np.abs(c).max(), rtol=1e-7)
    assert np.array_equal(got, np.swapaxes(got, -3, -2))  # c_ijk = c_jik


@given(arms(), positions(), vectors(4.0))
def test_coriolis_matrix_is_eq_12_from_christoffel(p, q, qd):
    c = christoffel_symbols(q, p)
    assert close(coriolis_matrix(q, qd, p), np.einsum("ijk,i->kj", c, qd))


@given(arms(), positions(), vectors(4.0))
def test_inertia_matrix_dot_by_differences(p, q, qd):
    h = 1e-6
    fd = (inertia_matrix(q + h * qd, p) - inertia_matrix(q - h * qd, p)) / (2 * h)
    assert close(inertia_matrix_dot(q, qd, p), fd, scale=np.abs(fd).max(), rtol=1e-7)


@given(arms(), states())
def test_forward_dynamics_inverts_inverse_dynamics(p, state):
    q, qd, qdd = state
    tau = inverse_dynamics(q, qd, qdd, p)
    got = forward_dynamics(q, qd, tau, p)
    cond = np.linalg.cond(inertia_matrix(q, p))
    assert np.abs(got - qdd).max() <= 1e-12 * cond * (1.0 + np.abs(qdd).max())
    # and it solves eq. (25) with numpy's solver as the reference
    D, h = inertia_matrix(q, p), inverse_dynamics(q, qd, np.zeros(3), p)
    assert close(got, np.linalg.solve(D, tau - h), rtol=1e-12 * cond)


@given(arms(), states())
def test_power_balance(p, state):
    """d(T + V)/dt = q̇ᵀ τ along the motion q̈ (central differences in time)."""
    q, qd, qdd = state
    tau = inverse_dynamics(q, qd, qdd, p)
    h = 1e-6

    def E_at(t):
        T, V = energy(q + qd * t + 0.5 * qdd * t * t, qd + qdd * t, p)
        return T + V

    dE = (E_at(h) - E_at(-h)) / (2 * h)
    assert dE == pytest.approx(qd @ tau, rel=1e-6, abs=1e-6 * (1 + np.abs(tau).max()))


def test_an_arm_without_inertia_at_joint_3_is_refused():
    # d33 = I3z + m3·lc3² = 0 makes D singular at every q: RPRParams refuses it (tests/test_params
    # checks the exact condition), so forward_dynamics never sees it.
    with pytest.raises(ValueError, match="I3z and lc3 cannot both be 0"):
        RPRParams(I3z=0.0, lc3=0.0)


# --- 5. shapes and errors -------------------------------------------------------------------------

ONE = [
    ("inertia_matrix", lambda q, qd, qdd: inertia_matrix(q, P0)),
    ("christoffel_symbols", lambda q, qd, qdd: christoffel_symbols(q, P0)),
    ("coriolis_matrix", lambda q, qd, qdd: coriolis_matrix(q, qd, P0)),
    ("gravity_vector", lambda q, qd, qdd: gravity_vector(q, P0)),
    ("energy_T", lambda q, qd, qdd: energy(q, qd, P0)[0]),
    ("energy_V", lambda q, qd, qdd: energy(q, qd, P0)[1]),
    ("inverse_dynamics", lambda q, qd, qdd: inverse_dynamics(q, qd, qdd, P0)),
    ("forward_dynamics", lambda q, qd, qdd: forward_dynamics(q, qd, qdd, P0)),
    ("inertia_matrix_dot", lambda q, qd, qdd: inertia_matrix_dot(q, qd, P0)),
]


@pytest.mark.parametrize("name, f", ONE, ids=[n for n, _ in ONE])
@pytest.mark.parametrize("shape", [(4,), (2, 5)])
def test_batches_equal_a_loop(name, f, shape):
    q, qd, qdd = random_batch(np.random.default_rng(7), shape)
    out = np.asarray(f(q, qd, qdd))
    for idx in np.ndindex(*shape):
        single = np.asarray(f(q[idx], qd[idx], qdd[idx]))
        assert out[idx].shape == single.shape
        np.testing.assert_allclose(out[idx], single, rtol=1e-13, atol=1e-13)
        listed = np.asarray(f(q[idx].tolist(), qd[idx].tolist(), qdd[idx].tolist()))
        np.testing.assert_allclose(listed, single, rtol=1e-13, atol=1e-13)


def test_single_state_returns_fresh_arrays():
    q, qd, qdd = np.array([0.3, 0.1, -0.2]), np.array([0.5, -0.1, 1.0]), np.ones(3)
    a, b = inverse_dynamics(q, qd, qdd, P0), inverse_dynamics(q, qd, qdd, P0)
    assert a is not b and a.shape == (3,) and a.dtype == float
    a[0] = 99.0
    assert b[0] != 99.0


def test_batch_broadcasts_one_state_against_many():
    q, qd, qdd = random_batch(np.random.default_rng(3), (6,))
    out = inverse_dynamics(q, qd[0], qdd[0], P0)
    assert out.shape == (6, 3)
    np.testing.assert_allclose(out[4], inverse_dynamics(q[4], qd[0], qdd[0], P0), rtol=1e-13)


def test_integer_and_float32_states_work():
    ref = inverse_dynamics(np.array([1.0, 0.0, 2.0]), np.zeros(3), np.zeros(3), P0)
    np.testing.assert_allclose(inverse_dynamics(np.array([1, 0, 2]), [0, 0, 0], (0, 0, 0), P0),
                               ref, rtol=1e-14)
    f32 = inverse_dynamics(np.array([1, 0, 2], dtype=np.float32), np.zeros(3), np.zeros(3), P0)
    np.testing.assert_allclose(f32, ref, rtol=1e-6)


BAD = [
    (np.zeros(2), "must have shape"),
    (np.zeros((3, 4)), "must have shape"),
    ("abc", "must be an array of numbers"),
    (["a", "b", "c"], "must be an array of numbers"),
    (None, "must have shape"),
    (np.array([0.0, np.nan, 0.0]), "must be finite"),
    (np.array([np.inf, 0.0, 0.0]), "must be finite"),
    ([0.0, 0.0, -np.inf], "must be finite"),
    (np.float64(1.0), "must have shape"),
    ([10**400, 0, 0], "must be an array of numbers"),  # an int too large for a float
]


@pytest.mark.parametrize("bad, message", BAD)
@pytest.mark.parametrize("slot", [0, 1, 2])
def test_bad_states_name_the_argument(bad, message, slot):
    names = {inverse_dynamics: ("q", "qd", "qdd"), forward_dynamics: ("q", "qd", "tau"),
             coriolis_matrix: ("q", "qd"), energy: ("q", "qd"), inertia_matrix_dot: ("q", "qd"),
             inertia_matrix: ("q",), gravity_vector: ("q",), christoffel_symbols: ("q",)}
    for f, argnames in names.items():
        if slot >= len(argnames):
            continue
        args = [np.zeros(3)] * len(argnames)
        args[slot] = bad
        with pytest.raises(ValueError, match=f"^{argnames[slot]} {message}"):
            f(*args, P0)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("slot, index", list(itertools.product(range(3), range(3))))
def test_non_finite_entries_are_caught_on_the_fast_path(value, slot, index):
    """Every entry of every argument, for arms with zeros where the rules allow them."""
    for p in (P0, RPRParams(g=0.0, lc1=0.0, lc3=0.0, I1z=0.0, I2z=0.0)):
        args = [np.array([0.3, 0.1, -0.2]), np.array([0.5, -0.1, 1.0]), np.ones(3)]
        args[slot][index] = value
        for f, name in ((inverse_dynamics, ("q", "qd", "qdd")),
                        (forward_dynamics, ("q", "qd", "tau"))):
            with pytest.raises(ValueError, match=f"^{name[slot]} must be finite"):
                f(*args, p)


def test_mismatched_batches_are_an_error():
    with pytest.raises(ValueError, match="incompatible batch shapes: q .*qd"):
        inverse_dynamics(np.zeros((4, 3)), np.zeros((5, 3)), np.zeros(3), P0)


@pytest.mark.parametrize("params", [None, {"m1": 1.0}, "RPRParams()"])
def test_params_must_be_rpr_params(params):
    for call in (lambda: inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), params),
                 lambda: forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), params),
                 lambda: inertia_matrix(np.zeros(3), params)):
        with pytest.raises(ValueError, match="params must be an RPRParams"):
            call()


def test_import_does_not_import_sympy_or_scipy():
    import subprocess
    import sys

    code = ("import sys, rpr_core, rpr_core.dynamics, rpr_core.kinematics, "
            "rpr_core.newton_euler, rpr_core.properties, rpr_core.formulas; "
            "print(sorted(m for m in ('sympy', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert rpr_core.__name__ == "rpr_core"


def test_doctests():
    result = doctest.testmod(dynamics)
    assert result.attempted > 0 and result.failed == 0


def test_batches_split_into_chunks_equal_a_loop(monkeypatch):
    """The batched path evaluates in chunks: several, with a short last one, change nothing."""
    monkeypatch.setattr(dynamics, "_CHUNK", 7)
    q, qd, qdd = random_batch(np.random.default_rng(9), (3, 10))
    tau = inverse_dynamics(q, qd, qdd, P0)
    qdd_back = forward_dynamics(q, qd, tau, P0)
    for idx in np.ndindex(3, 10):
        np.testing.assert_allclose(tau[idx], inverse_dynamics(q[idx], qd[idx], qdd[idx], P0),
                                   rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(qdd_back[idx], qdd[idx], rtol=1e-9, atol=1e-9)
    assert inverse_dynamics(np.zeros((0, 3)), np.zeros(3), np.zeros(3), P0).shape == (0, 3)


def test_batched_sin_cos_by_the_half_angle_tangent():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-10.0, 10.0, 20000), rng.uniform(-1e3, 1e3, 2000),
                        np.pi * np.arange(-8, 9) / 4, [0.0, -0.0, 1e-300, np.nextafter(np.pi, 0)]])
    c, s = dynamics._sincos(x)
    assert np.abs(c - np.cos(x)).max() <= 5e-16
    assert np.abs(s - np.sin(x)).max() <= 5e-16
    assert np.all(c[x == 0.0] == 1.0) and np.all(s[x == 0.0] == 0.0)
    assert np.all(np.isfinite(c)) and np.all(np.isfinite(s))


def test_forward_dynamics_refuses_a_D_that_is_not_positive_definite():
    """Where a pivot of D's LDLᵀ is not positive, the single-state path and the batch path raise
    the same ValueError. ``RPRParams`` refuses such an arm, so kernel constants with d33 = 0
    (link 3 without mass or inertia) stand in for one."""
    singular = types.SimpleNamespace(kernel_constants=(0.5, 9.81, 2.0, 0.0, 0.0, 0.1, 1.0))
    q, qd, tau = np.array([0.3, 0.1, -0.2]), np.zeros(3), np.ones(3)
    for args in ((q, qd, tau), (np.tile(q, (4, 1)), qd, tau)):
        with pytest.raises(ValueError, match="^D\\(q\\) is not positive definite at this state"):
            forward_dynamics(*args, singular)
