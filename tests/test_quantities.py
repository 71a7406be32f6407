"""rpr_core/quantities.py: each quantity equals the rpr_core function it stands for, is computed
once, only when read, and cannot be changed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

import rpr_core
from rpr_core import RPRParams
from rpr_core.quantities import Quantities, quantities_at
from tests.strategies import arms, states

P = RPRParams(m1=2.3, m2=1.7, m3=0.9, l1=0.55, lc1=0.3, lc3=0.25, l3=0.45, I1z=0.05, I2z=0.03,
              I3z=0.02, g=9.81)
Q, QD, QDD = (0.4, 0.15, -0.7), (0.8, -0.3, 1.2), (1.5, 0.4, -2.0)


@pytest.fixture
def x() -> Quantities:
    return quantities_at(Q, QD, QDD, P)


def test_each_quantity_is_the_rpr_core_function_it_wraps(x: Quantities) -> None:
    q, qd, qdd = np.array(Q), np.array(QD), np.array(QDD)
    same = np.testing.assert_array_equal
    same(x.D, rpr_core.inertia_matrix(q, P))
    same(x.C, rpr_core.coriolis_matrix(q, qd, P))
    same(x.g, rpr_core.gravity_vector(q, P))
    same(x.christoffel, rpr_core.christoffel_symbols(q, P))
    same(x.Ddot, rpr_core.inertia_matrix_dot(q, qd, P))
    same(x.eig, rpr_core.inertia_eigenvalues(q, P))
    same(x.frames, rpr_core.frame_transforms(q, P))
    same(x.com, rpr_core.com_positions(q, P))
    same(x.origins, rpr_core.joint_positions(q, P))
    same(x.Jv, rpr_core.linear_jacobians(q, P))
    same(x.Jw, rpr_core.angular_jacobians(q, P))
    assert x.skew == rpr_core.skew_residual(q, qd, P)
    assert (x.T, x.V) == tuple(float(e) for e in rpr_core.energy(q, qd, P))
    ne = rpr_core.newton_euler(q, qd, qdd, P)
    for name in ("f_world", "tau_world", "u", "a_c", "R_0"):
        same(getattr(x.ne, name), getattr(ne, name))


def test_derived_quantities_by_other_routes(x: Quantities) -> None:
    q, qd, qdd = np.array(Q), np.array(QD), np.array(QDD)
    # τ of eq. (25) against the inverse dynamics and the Newton-Euler u of eqs. (44)-(46)
    np.testing.assert_allclose(x.tau, rpr_core.inverse_dynamics(q, qd, qdd, P), rtol=1e-12)
    np.testing.assert_allclose(x.tau, x.Dqdd + x.Cqd + x.g, rtol=0, atol=0)
    assert x.el_ne == pytest.approx(rpr_core.el_ne_residual(q, qd, qdd, P), abs=1e-12)
    assert x.E == x.T + x.V
    assert x.detD == pytest.approx(float(np.prod(x.eig)), rel=1e-10)
    # COM velocity by a finite difference of the COM positions along q̇
    h = 1e-6
    v = (rpr_core.com_positions(q + h * qd, P) - rpr_core.com_positions(q - h * qd, P)) / (2 * h)
    np.testing.assert_allclose(x.v_com, v, atol=1e-8)
    # COM acceleration by a finite difference of the COM velocities along the motion
    Jv = rpr_core.linear_jacobians
    t = 1e-5
    a = ((Jv(q + t * qd + t * t / 2 * qdd, P) @ (qd + t * qdd))
         - (Jv(q - t * qd + t * t / 2 * qdd, P) @ (qd - t * qdd))) / (2 * t)
    np.testing.assert_allclose(x.a_com, a, atol=1e-5)
    assert x.a1t == pytest.approx(QDD[0] * (P.l1 + Q[1]) + 2 * QD[0] * QD[1], rel=1e-15)


def test_groups_are_computed_once_and_only_when_read(x: Quantities) -> None:
    assert "D" not in vars(x) and "ne" not in vars(x)
    assert x.D is x.D
    assert "D" in vars(x) and "ne" not in vars(x) and "C" not in vars(x)
    assert x.ne is x.ne


def test_arrays_are_read_only(x: Quantities) -> None:
    for a in (x.q, x.D, x.tau, x.v_com, x.a_com, x.frames):
        with pytest.raises(ValueError):
            a[0] = 1.0
    with pytest.raises(AttributeError):
        x.q = np.zeros(3)  # type: ignore[misc]


@pytest.mark.parametrize("label, bad", [("q", (0.0, 0.1)), ("qd", (0.0, math.nan, 0.0)),
                                        ("qdd", (0.0, math.inf, 0.0))])
def test_a_bad_state_is_refused(label: str, bad: tuple[float, ...]) -> None:
    args = {"q": Q, "qd": QD, "qdd": QDD, label: bad}
    with pytest.raises(ValueError, match=f"{label} must be 3 finite numbers"):
        quantities_at(args["q"], args["qd"], args["qdd"], P)


@settings(max_examples=30, deadline=None)
@given(arms(), states())
def test_properties_over_random_arms(p: RPRParams,
                                     state: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    x = quantities_at(*state, p)
    assert (x.eig > 0).all()
    np.testing.assert_allclose(x.N, -x.N.T, atol=1e-9 * max(1.0, float(np.abs(x.N).max())))
    assert x.el_ne <= 1e-9 * max(1.0, float(np.abs(x.tau).max()))


def test_doctests() -> None:
    import doctest

    import rpr_core.quantities

    assert doctest.testmod(rpr_core.quantities).failed == 0


@pytest.mark.parametrize("name", ["planar-rr", "planar-rrr", "cartesian-ppp",
                                  "cylindrical-rpp", "scara"])
def test_quantities_of_any_arm_are_its_methods(name: str) -> None:
    arm = rpr_core.Arm.preset(name)
    rng = np.random.default_rng(3)
    q = [0.0 if lim is None else 0.5 * (lim[0] + lim[1]) for lim in arm.limits or ()]
    q = np.array(q) + 0.1 * rng.normal(size=arm.n)
    qd, qdd = rng.normal(size=arm.n), rng.normal(size=arm.n)
    x = quantities_at(q, qd, qdd, arm)
    np.testing.assert_array_equal(x.D, arm.inertia_matrix(q))
    np.testing.assert_array_equal(x.C, arm.coriolis_matrix(q, qd))
    np.testing.assert_array_equal(x.g, arm.gravity_vector(q))
    np.testing.assert_array_equal(x.frames, arm.frame_transforms(q)[1:])
    assert x.D.shape == (arm.n, arm.n) and x.christoffel.shape == (arm.n,) * 3
    assert x.com.shape == x.origins.shape == x.a_com.shape == (arm.n, 3)
    np.testing.assert_allclose(x.tau, arm.inverse_dynamics(q, qd, qdd), rtol=1e-12, atol=1e-12)
    assert x.el_ne < 1e-10 * max(1.0, float(np.abs(x.tau).max()))
    assert x.skew < 1e-12 and x.eig.min() > 0
    np.testing.assert_allclose(x.v_com, np.einsum("iaj,j->ia", x.Jv, qd))
    with pytest.raises(ValueError, match="not the seed's RPR"):
        x.params  # noqa: B018


def test_a_state_of_the_wrong_length_for_the_arm_is_refused() -> None:
    arm = rpr_core.Arm.preset("planar-rr")
    with pytest.raises(ValueError, match="qd must be 2 finite numbers"):
        quantities_at((0, 0), (0, 0, 0), (0, 0), arm)
