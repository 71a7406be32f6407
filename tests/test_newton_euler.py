"""rpr_core.newton_euler: the recursion's every intermediate against the seed, eqs. (26)-(46)."""

from __future__ import annotations

import doctest
import importlib

import numpy as np
import pytest
from hypothesis import given
from seed_equations import numeric
from strategies import arms, states

from rpr_core import (
    RPRParams,
    com_positions,
    frame_transforms,
    inverse_dynamics,
    newton_euler,
)

# ``rpr_core.newton_euler`` is the function; the module by its full name:
ne_module = importlib.import_module("rpr_core.newton_euler")


def close(a, b, rtol=1e-11):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.abs(a - b).max() <= rtol * (1.0 + np.abs(b).max())


@given(arms(), states())
def test_forces_and_moments_eqs_29_43(p, state):
    q, qd, qdd = state
    r = newton_euler(q, qd, qdd, p)
    assert close(r.f, numeric("f", p, q, qd, qdd))  # rows f_1, f_2, f_3 in frames 1, 2, 3
    assert close(r.tau, numeric("tau_i", p, q, qd, qdd))


@given(arms(), states())
def test_accelerations_and_gravity_eqs_27_28(p, state):
    q, qd, qdd = state
    r = newton_euler(q, qd, qdd, p)
    assert close(r.a_c[0], numeric("a_c1", p, q, qd, qdd).ravel())
    assert close(r.a_c[1], numeric("a_c2", p, q, qd, qdd).ravel())
    assert close(r.a_c[2], numeric("a_c3", p, q, qd, qdd).ravel())
    assert close(r.a_e[1], r.a_c[1]) and close(r.a_e[0], np.zeros(3))
    assert close(r.omega, numeric("omega", p, q, qd, qdd))
    assert close(r.alpha, [[0, qdd[0], 0], [0, 0, qdd[0]], [0, 0, qdd[0] + qdd[2]]])
    assert close(r.g, numeric("g_i", p, q, qd, qdd))


@given(arms(), states())
def test_actuated_efforts_eqs_44_46_equal_euler_lagrange(p, state):
    q, qd, qdd = state
    r = newton_euler(q, qd, qdd, p)
    u = [numeric(k, p, q, qd, qdd) for k in ("u1", "u2", "u3")]
    assert close(r.u, np.array(u))
    assert close(r.u, [r.tau[0, 1], -r.f[1, 1], r.tau[2, 2]])  # (τ_1y, −f_2y, τ_3z)
    assert close(r.u, inverse_dynamics(q, qd, qdd, p))


@given(arms(), states())
def test_world_frame_forces(p, state):
    """f_world and τ_world are f and τ rotated by R_0^i (frames from the DH chain, eq. 26)."""
    q, qd, qdd = state
    r = newton_euler(q, qd, qdd, p)
    R = frame_transforms(q, p)[:, :3, :3]
    assert close(r.R_0, R)
    for i in range(3):
        assert close(r.f_world[i], R[i] @ r.f[i])
        assert close(r.tau_world[i], R[i] @ r.tau[i])
    # planar: forces in the page, moments out of it
    assert np.abs(r.f_world[:, 2]).max() <= 1e-12 * (1 + np.abs(r.f_world).max())
    assert np.abs(r.tau_world[:, :2]).max() <= 1e-12 * (1 + np.abs(r.tau_world).max())


@given(arms(), states())
def test_newtons_second_law_per_link_in_the_base_frame(p, state):
    """m_i a_ci = f_i − f_{i+1} + m_i g, with a_ci from second differences of the COM positions."""
    q, qd, qdd = state
    r = newton_euler(q, qd, qdd, p)
    h = 1e-4

    def com(t):
        return com_positions(q + qd * t + 0.5 * qdd * t * t, p)

    a = (com(h) - 2 * com(0.0) + com(-h)) / (h * h)  # exact for the quadratic path to O(h²)
    gravity = np.array([0.0, -p.g, 0.0])
    masses = (p.m1, p.m2, p.m3)
    f_next = np.zeros(3)
    for i in (2, 1, 0):
        lhs = masses[i] * a[i]
        rhs = r.f_world[i] - f_next + masses[i] * gravity
        assert np.abs(lhs - rhs).max() <= 1e-5 * (1 + np.abs(rhs).max()), i
        f_next = r.f_world[i]


def test_moments_about_the_seed_points_at_rest():
    """At rest: τ_1 is the gravity moment of all three links about the base, and so on."""
    p = RPRParams(g=10.0)
    q = np.array([0.0, 0.1, 0.0])
    r = newton_euler(q, np.zeros(3), np.zeros(3), p)
    x = com_positions(q, p)[:, 0]
    assert r.tau_world[0, 2] == pytest.approx(10.0 * (p.m1 * x[0] + p.m2 * x[1] + p.m3 * x[2]))
    assert r.tau_world[1, 2] == pytest.approx(10.0 * (p.m2 * x[1] + p.m3 * x[2]))  # about base
    assert r.tau_world[2, 2] == pytest.approx(10.0 * p.m3 * p.lc3)  # about joint 3
    assert r.f_world[0] == pytest.approx([0.0, 10.0 * (p.m1 + p.m2 + p.m3), 0.0])


@pytest.mark.parametrize("bad, message", [(np.zeros((2, 3)), "must have shape \\(3,\\)"),
                                          (np.zeros(2), "must have shape"),
                                          ([0.0, np.nan, 0.0], "must be finite"),
                                          ("xyz", "must be an array of numbers")])
def test_bad_states_name_the_argument(bad, message):
    for slot, name in enumerate(("q", "qd", "qdd")):
        args = [np.zeros(3), np.zeros(3), np.zeros(3)]
        args[slot] = bad
        with pytest.raises(ValueError, match=f"^{name} {message}"):
            newton_euler(*args, RPRParams())


def test_result_shapes():
    r = newton_euler([0.1, 0.2, 0.3], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], RPRParams())
    for name in ("omega", "alpha", "a_c", "a_e", "g", "f", "tau", "f_world", "tau_world"):
        assert getattr(r, name).shape == (3, 3), name
    assert r.u.shape == (3,) and r.R_0.shape == (3, 3, 3)


def test_doctests():
    result = doctest.testmod(ne_module)
    assert result.attempted > 0 and result.failed == 0
