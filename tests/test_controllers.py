"""Tests of rpr_core.controllers: the control laws against the public dynamics, references
against finite differences and their boundary conditions, validation of gains."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

from rpr_core import (
    ComputedTorque,
    Controller,
    GravityCompensation,
    LiveSimulator,
    PDControl,
    PDGravityCompensation,
    QuinticReference,
    RPRParams,
    SinusoidReference,
    _generated,
    gravity_vector,
    inertia_matrix,
    inverse_dynamics,
    simulate,
)
from rpr_core import controllers as ctl
from rpr_core.controllers import Reference

RNG = np.random.default_rng(11)
STATES = [(RNG.uniform(-2, 2, 3), RNG.uniform(-2, 2, 3)) for _ in range(5)]


def test_doctests() -> None:
    assert doctest.testmod(ctl).failed == 0


def test_the_mass_and_bias_kernel_matches_public_dynamics() -> None:
    """The kernel the controllers' model terms come from, for a non-default arm."""
    p = RPRParams(m3=1.7, lc3=0.3)
    for q, qd in STATES:
        d11, d12, d13, d22, d23, d33, *h_ = _generated.mass_bias(*q.tolist(), *qd.tolist(),
                                                                 p.kernel_constants)
        D = inertia_matrix(q, p)
        np.testing.assert_allclose([[d11, d12, d13], [d12, d22, d23], [d13, d23, d33]], D,
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(h_, inverse_dynamics(q, qd, np.zeros(3), p), rtol=1e-12,
                                   atol=1e-12)


def test_gravity_compensation_is_g_of_eq_24() -> None:
    p = RPRParams()
    c = GravityCompensation()
    for q, qd in STATES:
        tau = c(0.0, q, qd, p)
        assert isinstance(tau, np.ndarray) and tau.shape == (3,)
        np.testing.assert_allclose(tau, gravity_vector(q, p), rtol=1e-12, atol=1e-12)
    # Seed eq. (24) typed in: g2 = (m2 + m3) g sin q1.
    q1 = [0.7, 0.2, -0.3]
    assert c(0.0, q1, [0, 0, 0], p)[1] == pytest.approx((p.m2 + p.m3) * p.g * np.sin(0.7))
    # Its own model when given one.
    other = p.replace(m2=3.0)
    np.testing.assert_allclose(GravityCompensation(model=other)(0.0, q1, [0, 0, 0], p),
                               gravity_vector(q1, other), rtol=1e-12)


def test_gravity_compensation_holds_the_arm_still() -> None:
    p = RPRParams()
    q0 = [0.8, 0.2, -0.6]
    r = simulate(q0, [0.0, 0.0, 0.0], 3.0, p, torque=GravityCompensation(), sample_rate=10)
    np.testing.assert_allclose(r.q, np.broadcast_to(q0, r.q.shape), atol=1e-9)


def test_pd_law() -> None:
    p = RPRParams()
    c = PDGravityCompensation(q_ref=[0.5, 0.2, -1.0], Kp=[10.0, 20.0, 30.0], Kd=2.0)
    assert c.Kd == (2.0, 2.0, 2.0)
    for q, qd in STATES:
        expected = (np.array([10.0, 20.0, 30.0]) * (np.array([0.5, 0.2, -1.0]) - q)
                    - 2.0 * qd + gravity_vector(q, p))
        np.testing.assert_allclose(c(1.0, q, qd, p), expected, rtol=1e-12, atol=1e-12)


def test_plain_pd_law_has_no_model_term() -> None:
    c = PDControl(q_ref=[0.5, 0.2, -1.0], Kp=[10.0, 20.0, 30.0], Kd=2.0)
    for p in (RPRParams(), RPRParams(m3=3.0, g=0.0)):  # the arm does not enter the law
        for q, qd in STATES:
            expected = np.array([10.0, 20.0, 30.0]) * (np.array([0.5, 0.2, -1.0]) - q) - 2.0 * qd
            np.testing.assert_allclose(c(1.0, q, qd, p), expected, rtol=1e-12, atol=1e-12)


def test_plain_pd_settles_at_the_sag_of_eq_24() -> None:
    """At rest K_p e = g(q_ref − e) exactly, e = K_p⁻¹ g(q_ref) to first order in 1/K_p, and
    PD + gravity compensation removes the sag."""
    p = RPRParams(q2_min=0.0, q2_max=0.4)
    q_ref = np.array([1.0, 0.2, 0.0])
    for gain in (1.0, 10.0):
        Kp, Kd = gain * np.array([400.0, 400.0, 100.0]), np.sqrt(gain) * np.array([40.0, 60, 10])
        r = simulate(q_ref, [0, 0, 0], 8.0, p, torque=PDControl(q_ref, Kp, Kd))
        assert r.events == [] and abs(r.qd[-1]).max() < 1e-7
        e = q_ref - r.q[-1]
        np.testing.assert_allclose(Kp * e, gravity_vector(r.q[-1], p), atol=1e-5)
        first = gravity_vector(q_ref, p) / Kp
        # the first-order error shrinks like 1/K_p², i.e. 100× for 10× the gains
        assert abs(e - first).max() < 0.0015 / gain ** 2
        assert abs(e[1]) > 0.004  # it never vanishes
    r = simulate(q_ref, [0, 0, 0], 8.0, p,
                 torque=PDGravityCompensation(q_ref, [400, 400, 100], [40, 60, 10]))
    np.testing.assert_allclose(r.q[-1], q_ref, atol=1e-7)


def test_computed_torque_with_a_wrong_m3_settles_at_the_model_error_offset() -> None:
    """Exact model: exact tracking; m̂3 = 0.9 m3: the rest error e = K_p⁻¹ D̂⁻¹ (g − ĝ) of
    lesson 13, (0.00035, 0.0023, 0.0289)."""
    p = RPRParams()
    goal = np.array([1.0, 0.3, -0.5])
    ref = QuinticReference([0.0, 0.1, 0.0], goal, 2.0)
    ct = ComputedTorque(ref, Kp=100.0, Kd=20.0)
    r = simulate([0, 0.1, 0], [0, 0, 0], 3.0, p, torque=ct, sample_rate=50)
    q_r = np.array([ref.evaluate(t)[0] for t in r.t])
    assert abs(r.q - q_r).max() < 1e-8  # along the whole move, not only at the goal
    model = p.replace(m3=0.9 * p.m3)
    r = simulate([0, 0.1, 0], [0, 0, 0], 6.0, p, torque=ct.replace(model=model))
    assert r.events == [] and abs(r.qd[-1]).max() < 1e-6
    e = goal - r.q[-1]
    np.testing.assert_allclose(e, [0.00035, 0.0023, 0.0289], atol=5e-5)
    q = r.q[-1]
    g_err = gravity_vector(q, p) - gravity_vector(q, model)
    np.testing.assert_allclose(e, np.linalg.solve(inertia_matrix(q, model), g_err) / 100.0,
                               atol=1e-8)


def test_a_model_and_the_true_arm_alternate_without_mixing() -> None:
    """A controller with its own model and one on the simulated arm, called in turn (as when two
    tabs simulate different arms), each use their own arm's constants."""
    p, model = RPRParams(), RPRParams(m3=0.9)
    own, exact = GravityCompensation(model=model), GravityCompensation()
    q = [1.0, 0.3, -0.5]
    for _ in range(3):
        np.testing.assert_allclose(own(0.0, q, [0, 0, 0], p), gravity_vector(q, model),
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(exact(0.0, q, [0, 0, 0], p), gravity_vector(q, p),
                                   rtol=1e-12, atol=1e-12)
    assert abs(gravity_vector(q, model) - gravity_vector(q, p)).max() > 0.1


def test_computed_torque_law() -> None:
    p = RPRParams()
    ref = SinusoidReference(center=[0.1, 0.2, 0.3], amplitude=[0.5, 0.1, 1.0], frequency=0.4)
    c = ComputedTorque(ref, Kp=[25.0, 36.0, 49.0], Kd=[10.0, 12.0, 14.0])
    for k, (q, qd) in enumerate(STATES):
        t = 0.37 * k
        q_r, qd_r, qdd_r = ref.evaluate(t)
        v = qdd_r + np.array([10.0, 12.0, 14.0]) * (qd_r - qd) \
            + np.array([25.0, 36.0, 49.0]) * (q_r - q)
        np.testing.assert_allclose(c(t, q, qd, p), inverse_dynamics(q, qd, v, p), rtol=1e-11,
                                   atol=1e-11)
    # With a wrong model the law uses that model.
    wrong = p.replace(m3=0.5)
    q, qd = STATES[0]
    q_r, qd_r, qdd_r = ref.evaluate(0.0)
    v = qdd_r + 10.0 * (qd_r - qd) * [1, 1.2, 1.4] + (q_r - q) * [25.0, 36.0, 49.0]
    np.testing.assert_allclose(ComputedTorque(ref, [25, 36, 49], [10, 12, 14], model=wrong)(
        0.0, q, qd, p), inverse_dynamics(q, qd, v, wrong), rtol=1e-11, atol=1e-11)


def test_quintic_boundary_conditions_and_hold() -> None:
    a, b = np.array([0.0, 0.05, 1.0]), np.array([1.0, 0.3, -1.0])
    r = QuinticReference(a, b, duration=2.0, t_start=0.5)
    for t in (-1.0, 0.0, 0.5):
        q, qd, qdd = r.evaluate(t)
        np.testing.assert_array_equal(q, a)
        np.testing.assert_array_equal(qd, 0.0)
        np.testing.assert_array_equal(qdd, 0.0)
    for t in (2.5, 3.0, 10.0):
        q, qd, qdd = r.evaluate(t)
        np.testing.assert_allclose(q, b, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(qd, 0.0)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-15)
    # Half-way: half the move at the peak speed 15/8 · (b − a) / T.
    q, qd, qdd = r.evaluate(1.5)
    np.testing.assert_allclose(q, (a + b) / 2, atol=1e-15)
    np.testing.assert_allclose(qd, 15 / 8 * (b - a) / 2.0, atol=1e-15)


@pytest.mark.parametrize("ref", [
    QuinticReference([0.0, 0.05, 1.0], [1.0, 0.3, -1.0], duration=2.0),
    SinusoidReference(center=[0.1, 0.2, 0.3], amplitude=[0.5, 0.1, 1.0],
                      frequency=[0.4, 1.3, 0.0], phase=[0.0, 1.0, 2.0]),
])
def test_reference_derivatives_by_finite_differences(ref: Reference) -> None:
    h = 1e-6
    for t in (0.3, 0.9, 1.7):
        q_m, qd_m, _ = ref.evaluate(t - h)
        q_p, qd_p, _ = ref.evaluate(t + h)
        _, qd, qdd = ref.evaluate(t)
        np.testing.assert_allclose(qd, (q_p - q_m) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(qdd, (qd_p - qd_m) / (2 * h), atol=1e-6)


def test_sinusoid_values() -> None:
    r = SinusoidReference(center=[0.0, 0.2, 1.0], amplitude=[1.0, 0.1, 0.0], frequency=0.25)
    q, qd, _ = r.evaluate(1.0)  # a quarter period: sin = 1, cos = 0
    np.testing.assert_allclose(q, [1.0, 0.3, 1.0], atol=1e-15)
    np.testing.assert_allclose(qd, [0.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(r.evaluate(0.0)[1], [2 * np.pi * 0.25, 2 * np.pi * 0.025, 0.0])


@pytest.mark.parametrize(("make", "name"), [
    (lambda: PDGravityCompensation([0, 0, 0], Kp=-1.0, Kd=1.0), "Kp"),
    (lambda: PDGravityCompensation([0, 0, 0], Kp=1.0, Kd=[1.0, -2.0, 1.0]), "Kd"),
    (lambda: PDGravityCompensation([0, 0, 0], Kp=[1.0, 2.0], Kd=1.0), "Kp"),
    (lambda: PDGravityCompensation([0, 0, 0], Kp=np.nan, Kd=1.0), "Kp"),
    (lambda: PDGravityCompensation([0, np.inf, 0], Kp=1.0, Kd=1.0), "q_ref"),
    (lambda: PDGravityCompensation(0.0, Kp=1.0, Kd=1.0), "q_ref"),
    (lambda: PDGravityCompensation([0, 0, 0], Kp="x", Kd=1.0), "Kp"),
    (lambda: PDControl([0, 0, 0], Kp=1.0, Kd=-1.0), "Kd"),
    (lambda: PDControl(0.0, Kp=1.0, Kd=1.0), "q_ref"),
    (lambda: ComputedTorque("not a reference", Kp=1.0, Kd=1.0), "reference"),  # type: ignore[arg-type]
    (lambda: ComputedTorque(QuinticReference([0] * 3, [1] * 3, 1.0), Kp=1.0, Kd=-1), "Kd"),
    (lambda: GravityCompensation(model="arm"), "model"),  # type: ignore[arg-type]
    (lambda: QuinticReference([0, 0, 0], [1, 1, 1], duration=0.0), "duration"),
    (lambda: QuinticReference([0, 0], [1, 1, 1], duration=1.0), "q_start"),
    (lambda: QuinticReference([0, 0, 0], [1, 1, 1], duration=1.0, t_start=np.nan), "t_start"),
    (lambda: SinusoidReference(0.0, 1.0, frequency=-1.0), "frequency"),
    (lambda: SinusoidReference(0.0, [1.0, np.nan, 0.0], frequency=1.0), "amplitude"),
])
def test_validation(make, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        make()


def test_replace_validates_and_controllers_are_frozen() -> None:
    c = PDGravityCompensation([0, 0.2, 0], Kp=1.0, Kd=1.0)
    c2 = c.replace(Kp=[5.0, 6.0, 7.0])
    assert c2.Kp == (5.0, 6.0, 7.0) and c.Kp == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="Kp"):
        c.replace(Kp=-3.0)
    with pytest.raises(AttributeError):
        c.Kp = (2.0, 2.0, 2.0)  # type: ignore[misc]


def test_user_subclasses() -> None:
    class Damper(Controller):
        def __call__(self, t, q, qd, params):
            return -3.0 * np.asarray(qd)

    class Ramp(Reference):
        def evaluate(self, t):
            return np.array([t, 0.2, 0.0]), np.array([1.0, 0.0, 0.0]), np.zeros(3)

    p = RPRParams(g=0.0, q2_min=-1e3, q2_max=1e3)
    r = simulate([0.0, 0.2, 0.0], [1.0, 0.0, 0.0], 1.0, p, torque=Damper())
    np.testing.assert_allclose(r.tau, -3.0 * r.qd, atol=1e-15)
    assert np.all(r.work <= 1e-15)  # a damper only takes energy out
    ct = ComputedTorque(Ramp(), Kp=100.0, Kd=20.0)
    r = simulate([0.0, 0.2, 0.0], [1.0, 0.0, 0.0], 1.0, p, torque=ct)
    np.testing.assert_allclose(r.q[-1], [1.0, 0.2, 0.0], atol=1e-7)
    with pytest.raises(NotImplementedError):
        Controller()(0.0, [0, 0, 0], [0, 0, 0], p)
    with pytest.raises(NotImplementedError):
        Reference().evaluate(0.0)


def test_live_gain_change_follows_the_new_controller() -> None:
    p = RPRParams()
    c = PDGravityCompensation([0.5, 0.2, 0.0], Kp=[40.0, 100.0, 20.0], Kd=[8.0, 20.0, 4.0])
    sim = LiveSimulator([0.0, 0.1, 0.0], [0.0, 0.0, 0.0], p, torque=c)
    sim.advance(1.0)
    sim.set_torque(c.replace(q_ref=(1.0, 0.3, -0.5)))
    for _ in range(10):
        sim.advance(1.0)
    np.testing.assert_allclose(sim.q, [1.0, 0.3, -0.5], atol=1e-6)
