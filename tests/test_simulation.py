"""Tests of rpr_core.simulation: simulate, LiveSimulator, end stops and energy bookkeeping."""

from __future__ import annotations

import doctest
import math
import subprocess
import sys
import types
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rpr_core import (
    ComputedTorque,
    LiveSimulator,
    PDGravityCompensation,
    QuinticReference,
    RPRParams,
    SimulationError,
    energy,
    forward_dynamics,
    inertia_matrix,
    inverse_dynamics,
    simulate,
    simulation,
)

WIDE = {"q2_min": -1e4, "q2_max": 1e4}
Q0 = [0.3, 0.1, -0.2]
QD0 = [1.0, 0.5, -2.0]


def random_arm(rng: np.random.Generator, **kw: float) -> RPRParams:
    u = rng.uniform
    return RPRParams(m1=u(0.5, 3), m2=u(0.5, 3), m3=u(0.2, 2), l1=u(0.2, 1), lc1=u(0.05, 0.5),
                     lc3=u(0.05, 0.5), I1z=u(1e-3, 0.1), I2z=u(1e-3, 0.1), I3z=u(1e-3, 0.1), **kw)


def spin_controller(p: RPRParams):
    """Efforts that keep q̈1 = q̈3 = 0 with f2 = 0, from the public inverse dynamics, eq. (25).

    Row 2 of eq. (25) with q̈1 = q̈3 = 0 and f2 = 0 gives q̈2 = −h2 / d22; τ1, τ3 follow.
    """
    def torque(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        h = inverse_dynamics(q, qd, np.zeros(3), p)
        a2 = -h[1] / inertia_matrix(q, p)[1, 1]
        tau = inverse_dynamics(q, qd, np.array([0.0, a2, 0.0]), p)
        tau[1] = 0.0
        return tau
    return torque


# ------------------------------------------------------------------------------------------
# Package hygiene and argument checks
# ------------------------------------------------------------------------------------------


def test_import_rpr_core_does_not_import_scipy() -> None:
    code = "import sys, rpr_core; print('scipy' in sys.modules, 'sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.parametrize("module", ["rpr_core.simulation", "rpr_core.trajectory"])
def test_doctests(module: str) -> None:
    mod = __import__(module, fromlist=["_"])
    assert doctest.testmod(mod).failed == 0


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"q0": [0.0, 0.1]}, "q0"),
        ({"q0": [0.0, np.nan, 0.0]}, "q0"),
        ({"q0": "abc"}, "q0"),
        ({"q0": [0.0, 0.9, 0.0]}, "q0"),  # outside the stroke [0, 0.4]
        ({"qd0": [[0.0, 0.0, 0.0]]}, "qd0"),
        ({"qd0": [0.0, np.inf, 0.0]}, "qd0"),
        ({"duration": -1.0}, "duration"),
        ({"duration": np.nan}, "duration"),
        ({"duration": "1"}, "duration"),
        ({"torque": [1.0, 2.0]}, "torque"),
        ({"torque": [1.0, np.nan, 0.0]}, "torque"),
        ({"method": "Euler"}, "method"),
        ({"rtol": 0.0}, "rtol"),
        ({"sample_rate": -5.0}, "sample_rate"),
    ],
)
def test_simulate_rejects_malformed_arguments(kw: dict, name: str) -> None:
    args: dict[str, Any] = {"q0": [0.0, 0.1, 0.0], "qd0": [0.0, 0.0, 0.0], "duration": 0.1,
            "params": RPRParams()}
    args.update(kw)
    with pytest.raises(ValueError, match=name):
        simulate(args.pop("q0"), args.pop("qd0"), args.pop("duration"), args.pop("params"),
                 **args)


def test_live_simulator_rejects_malformed_arguments() -> None:
    p = RPRParams()
    with pytest.raises(ValueError, match="q0"):
        LiveSimulator([0.0, 0.1], [0.0, 0.0, 0.0], p)
    with pytest.raises(ValueError, match="qd0"):
        LiveSimulator([0.0, 0.1, 0.0], [np.nan, 0.0, 0.0], p)
    sim = LiveSimulator([0.0, 0.1, 0.0], [0.0, 0.0, 0.0], p)
    with pytest.raises(ValueError, match="dt"):
        sim.advance(-0.1)
    with pytest.raises(ValueError, match="torque"):
        sim.set_torque([1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match="q0"):
        sim.reset(q0=[0.0, -1.0, 0.0])
    assert sim.error is None and sim.t == 0.0


def test_zero_duration_gives_the_initial_state() -> None:
    r = simulate(Q0, QD0, 0.0, RPRParams())
    assert r.t.tolist() == [0.0]
    assert r.q[0].tolist() == Q0 and r.qd[0].tolist() == QD0
    np.testing.assert_allclose(r.qdd[0], forward_dynamics(Q0, QD0, [0, 0, 0], RPRParams()),
                               rtol=1e-13)


def test_sample_times() -> None:
    r = simulate(Q0, QD0, 0.25, RPRParams(**WIDE), sample_rate=10.0)
    np.testing.assert_allclose(r.t, [0.0, 0.1, 0.2, 0.25], rtol=0, atol=1e-15)
    r = simulate(Q0, QD0, 0.3, RPRParams(**WIDE), t_eval=[0.0, 0.05, 0.3])
    assert r.t.tolist() == [0.0, 0.05, 0.3] and r.q.shape == (3, 3)


# ------------------------------------------------------------------------------------------
# Accuracy and energy
# ------------------------------------------------------------------------------------------


def test_free_motion_energy_drift_horizontal_20s() -> None:
    rng = np.random.default_rng(7)
    for _ in range(3):
        p = random_arm(rng, g=0.0, **WIDE)
        q0, qd0 = rng.uniform(-1, 1, 3) * [3, 0.2, 3], rng.uniform(-3, 3, 3)
        r = simulate(q0, qd0, 20.0, p)
        E = r.energy
        assert not r.events
        assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])


def test_free_motion_energy_drift_vertical_20s() -> None:
    # Under gravity the slider falls without bound: T and V both grow to ~1e4 J while E stays.
    # The drift is measured against the energy exchanged between them.
    p = RPRParams(**WIDE)
    r = simulate(Q0, QD0, 20.0, p)
    E = r.energy
    assert not r.events and r.kinetic.max() > 100 * abs(E[0])
    assert np.abs(E - E[0]).max() <= 1e-8 * r.kinetic.max()


def test_accelerations_and_torques_are_those_of_eq_25() -> None:
    p = RPRParams(**WIDE)
    tau_fn = lambda t, q, qd: np.array([np.sin(t), 2.0 * np.cos(3 * t), -0.5])  # noqa: E731
    r = simulate(Q0, QD0, 1.0, p, torque=tau_fn, sample_rate=20)
    expected_tau = np.array([tau_fn(t, None, None) for t in r.t])
    np.testing.assert_allclose(r.tau, expected_tau, rtol=0, atol=1e-15)
    np.testing.assert_allclose(inverse_dynamics(r.q, r.qd, r.qdd, p), r.tau, atol=1e-10)


def test_power_balance_under_torque() -> None:
    """E(t) − E(0) = ∫ q̇ᵀτ dt, with W checked against a quadrature of the sampled power."""
    p = RPRParams(**WIDE)

    def torque(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.array([2.0 * np.sin(2 * t) - 0.5 * qd[0], 5.0 * np.cos(t), 0.3 - 0.1 * q[2]])

    r = simulate(Q0, QD0, 3.0, p, torque=torque, sample_rate=2000)
    E = r.energy
    scale = np.abs(E - E[0]).max()
    assert scale > 1.0  # the torque does real work
    np.testing.assert_allclose(E - E[0], r.work, rtol=0, atol=1e-8 * scale)
    # W from the integrated state against Simpson's rule over the samples' power q̇ᵀτ.
    power = np.einsum("ij,ij->i", r.qd, r.tau)
    h = r.t[1] - r.t[0]
    W_simpson = h / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum()
                         + 2 * power[2:-1:2].sum())
    assert abs(W_simpson - r.work[-1]) <= 1e-8 * scale


@settings(max_examples=8, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), g=st.sampled_from([0.0, 9.81]))
def test_power_balance_property(seed: int, g: float) -> None:
    """Random arm, state and torque law, with the default stroke (so with impacts and locked
    phases): E(t) − E(0) = W(t) − dissipated(t) at every sample, and no sample leaves the
    stroke."""
    rng = np.random.default_rng(seed)
    p = random_arm(rng, g=g, q2_min=0.0, q2_max=0.4)
    q0 = [rng.uniform(-3, 3), rng.uniform(0.0, 0.4), rng.uniform(-3, 3)]
    qd0 = rng.uniform(-3, 3, 3)
    a, w = rng.uniform(-5, 5, 3), rng.uniform(0, 6, 3)
    r = simulate(q0, qd0, 1.0, p, torque=lambda t, q, qd: a * np.cos(w * t), sample_rate=50)
    scale = abs(r.energy[0]) + np.abs(r.work).max() + r.dissipated[-1] + r.kinetic.max()
    assert np.abs(r.energy_residual).max() <= 1e-8 * scale
    assert np.all((r.q[:, 1] >= p.q2_min) & (r.q[:, 1] <= p.q2_max))


def test_constant_torque_power_balance() -> None:
    p = RPRParams(**WIDE)
    r = simulate(Q0, QD0, 2.0, p, torque=[1.5, -20.0, 0.4])
    assert np.all(r.tau == [1.5, -20.0, 0.4])
    assert np.abs(r.energy_residual).max() <= 1e-8 * np.abs(r.work).max()


@pytest.mark.parametrize("tau", [None, [2.0, -5.0, 0.3]])
def test_agrees_with_pinocchio_aba_at_2s(tau: list | None) -> None:
    from scipy.integrate import solve_ivp
    p = RPRParams(m1=1.7, m2=1.1, m3=0.8, l1=0.6, lc1=0.3, lc3=0.25, I1z=0.05, I2z=0.03,
                  I3z=0.02, **WIDE)
    pin = pytest.importorskip("pinocchio")
    from pinocchio_arm import pinocchio_arm

    model = pinocchio_arm(p)  # built independently of rpr_core
    data = model.createData()
    u = np.zeros(3) if tau is None else np.array(tau)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[3:], pin.aba(model, data, y[:3].copy(), y[3:].copy(), u)])

    ref = solve_ivp(rhs, (0.0, 2.0), np.array(Q0 + QD0), method="DOP853", rtol=1e-12,
                    atol=1e-12)
    r = simulate(Q0, QD0, 2.0, p, torque=tau, rtol=1e-12, atol=1e-12)
    assert ref.success and not r.events
    np.testing.assert_allclose(r.q[-1], ref.y[:3, -1], rtol=0, atol=1e-6)
    np.testing.assert_allclose(r.qd[-1], ref.y[3:, -1], rtol=0, atol=1e-6)
    # The motion is not trivial: it moved far from the start.
    assert np.abs(r.q[-1] - Q0).max() > 0.5


def test_methods_agree() -> None:
    p = RPRParams(**WIDE)
    a = simulate(Q0, QD0, 1.0, p, rtol=1e-11, atol=1e-11)
    for method in ("RK45", "Radau"):
        b = simulate(Q0, QD0, 1.0, p, rtol=1e-9, atol=1e-9, method=method)
        assert b.info["method"] == method
        np.testing.assert_allclose(b.q[-1], a.q[-1], atol=1e-6)


# ------------------------------------------------------------------------------------------
# End stops
# ------------------------------------------------------------------------------------------


def _spin_reference(p: RPRParams, w: float, q20: float, v20: float):
    """q2(t) for q̇1 = w, q3 = 0, f2 = 0: row 2 of eq. (25) gives q̈2 = w² (q2 + a)."""
    a = p.l1 + p.lc3 * p.m3 / (p.m2 + p.m3)
    A, B = q20 + a, v20 / w
    return (lambda t: A * math.cosh(w * t) + B * math.sinh(w * t) - a,
            lambda t: w * (A * math.sinh(w * t) + B * math.cosh(w * t)))


def _root(f, lo: float, hi: float) -> float:
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (f(hi) > 0):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def test_spinning_arm_hits_q2_max_at_the_analytic_time() -> None:
    p = RPRParams(g=0.0, q2_min=0.0, q2_max=0.4)
    w, q20 = 2.0, 0.05
    q2, v2 = _spin_reference(p, w, q20, 0.0)
    r = simulate([0.0, q20, 0.0], [w, 0.0, 0.0], 1.5, p, torque=spin_controller(p))
    t_star = math.acosh((p.q2_max + p.l1 + p.lc3 * p.m3 / (p.m2 + p.m3))
                        / (q20 + p.l1 + p.lc3 * p.m3 / (p.m2 + p.m3))) / w
    assert [e.limit for e in r.events] == ["q2_max"]
    ev = r.events[0]
    assert abs(ev.t - t_star) < 1e-9
    assert abs(ev.qd_before[1] - v2(t_star)) < 1e-8
    # d12 = d23 = 0 at q3 = 0: the impulse removes exactly ½ (m2 + m3) q̇2².
    assert ev.energy_lost == pytest.approx(0.5 * (p.m2 + p.m3) * v2(t_star) ** 2, rel=1e-9)
    assert ev.qd_after[1] == 0.0 and ev.qd_after[0] == pytest.approx(w, abs=1e-12)
    # Before the stop q2 follows the analytic curve, after it the joint stays on the stop.
    before = r.t < t_star
    np.testing.assert_allclose(r.q[before, 1], [q2(t) for t in r.t[before]], atol=1e-9)
    assert np.all(r.q[~before, 1] == p.q2_max) and np.all(r.qd[~before, 1] == 0.0)
    assert np.all(r.qdd[~before, 1] == 0.0)
    # The centrifugal push is carried by the stop, not by the actuator (f2 = 0).
    assert np.all(r.tau[:, 1] == 0.0)
    # Energy: what the actuators did, less what the impact took.
    assert np.abs(r.energy_residual).max() < 1e-8 * ev.energy_lost


def test_inward_slide_hits_q2_min_at_the_analytic_time() -> None:
    p = RPRParams(g=0.0, q2_min=0.05, q2_max=0.4)
    w, q20, v20 = 1.5, 0.3, -1.2
    q2, v2 = _spin_reference(p, w, q20, v20)
    r = simulate([0.0, q20, 0.0], [w, v20, 0.0], 1.0, p, torque=spin_controller(p))
    t_star = _root(lambda t: q2(t) - p.q2_min, 0.0, 0.5)
    assert q2(0.5) < p.q2_min  # the reference crosses once in [0, 0.5]
    assert r.events and r.events[0].limit == "q2_min"
    ev = r.events[0]
    assert abs(ev.t - t_star) < 1e-9
    assert ev.energy_lost == pytest.approx(0.5 * (p.m2 + p.m3) * v2(t_star) ** 2, rel=1e-9)
    # Centrifugal force pulls q2 outward again at once: the joint leaves the stop (and later
    # reaches q2_max).
    after = (r.t > ev.t) & (r.t < ev.t + 0.1)
    assert after.any() and np.all(r.q[after, 1] > p.q2_min)
    assert [e.limit for e in r.events] == ["q2_min", "q2_max"]


def test_thrown_up_slider_overshoot_inside_one_step_is_caught() -> None:
    """The arm points up, q1 and q3 held: q2 = q20 + v t − g t²/2 peaks just past q2_max.

    The motion is a parabola, which DOP853 integrates exactly, so its steps grow large and
    straddle the short excursion beyond the stop; it must still be found.
    """
    p = RPRParams(q2_min=0.0, q2_max=0.4)
    q20, v = 0.1, math.sqrt(2 * p.g * (0.4 + 1e-6 - 0.1))  # peak 1 µm past the stop
    r = simulate([math.pi / 2, q20, 0.0], [0.0, v, 0.0], 1.0, p, torque=spin_controller(p),
                 rtol=1e-6, atol=1e-6)
    t_star = (v - math.sqrt(v * v - 2 * p.g * (p.q2_max - q20))) / p.g
    assert r.events and r.events[0].limit == "q2_max"
    assert abs(r.events[0].t - t_star) < 1e-7
    assert r.q[:, 1].max() <= p.q2_max


def test_impact_keeps_momenta_of_joints_1_and_3() -> None:
    """A general impact (sin q3 ≠ 0 couples the joints): the stop acts on joint 2 only."""
    p = RPRParams(g=0.0, q2_min=0.0, q2_max=0.4)
    r = simulate([0.0, 0.35, 0.8], [0.0, 1.0, 2.0], 0.3, p)
    assert r.events
    for ev in r.events:
        D = inertia_matrix(ev.q, p)
        dp = D @ np.subtract(ev.qd_after, ev.qd_before)
        assert abs(dp[0]) < 1e-12 and abs(dp[2]) < 1e-12
        assert ev.qd_after[1] == 0.0
        T_before = energy(ev.q, ev.qd_before, p)[0]
        T_after = energy(ev.q, ev.qd_after, p)[0]
        assert ev.energy_lost == pytest.approx(T_before - T_after, rel=1e-10, abs=1e-14)
        assert ev.energy_lost > 0.0


def test_energy_lost_at_impacts_balances_free_motion() -> None:
    """Free motion in the vertical plane bouncing on both stops: E(t) − E(0) = −Σ losses."""
    p = RPRParams()
    r = simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 5.0, p)
    limits = {e.limit for e in r.events}
    assert limits == {"q2_min", "q2_max"}
    assert np.all((r.q[:, 1] >= p.q2_min) & (r.q[:, 1] <= p.q2_max))
    total = sum(e.energy_lost for e in r.events)
    assert total > 0.1
    assert r.dissipated[-1] == pytest.approx(total, rel=1e-15)
    E = r.energy
    assert abs(E[-1] - E[0] + total) < 1e-8 * (abs(E[0]) + total)
    assert np.abs(r.energy_residual).max() < 1e-8 * (abs(E[0]) + total)
    # On a stop (q2 at a limit, q̇2 = 0) q̈1, q̈3 solve rows 1 and 3 of eq. (25) with q̈2 = 0.
    on_stop = ((r.q[:, 1] == p.q2_min) | (r.q[:, 1] == p.q2_max)) & (r.qd[:, 1] == 0.0)
    assert on_stop.sum() > 10
    for k in np.nonzero(on_stop)[0]:
        D = inertia_matrix(r.q[k], p)
        h = inverse_dynamics(r.q[k], r.qd[k], np.zeros(3), p)
        a13 = np.linalg.solve(D[np.ix_([0, 2], [0, 2])], (r.tau[k] - h)[[0, 2]])
        np.testing.assert_allclose(r.qdd[k], [a13[0], 0.0, a13[1]], rtol=1e-9, atol=1e-9)


def test_stroke_is_never_left() -> None:
    rng = np.random.default_rng(3)
    for _ in range(6):
        p = random_arm(rng, g=float(rng.choice([0.0, 9.81])), q2_min=0.0, q2_max=0.3)
        q0 = [rng.uniform(-3, 3), rng.uniform(0.0, 0.3), rng.uniform(-3, 3)]
        qd0 = rng.uniform(-4, 4, 3)
        r = simulate(q0, qd0, 2.0, p, rtol=1e-7, atol=1e-7, sample_rate=500)
        assert np.all((r.q[:, 1] >= p.q2_min) & (r.q[:, 1] <= p.q2_max))
        assert np.abs(r.energy_residual).max() < 1e-4 * (abs(r.energy[0]) + r.kinetic.max())


def test_start_on_a_stop() -> None:
    p = RPRParams(g=0.0)
    # Moving outward at t = 0: an impact at once.
    r = simulate([0.0, p.q2_max, 0.0], [0.0, 0.5, 0.0], 0.1, p)
    assert r.events[0].t == 0.0 and r.events[0].limit == "q2_max"
    assert r.qd[0, 1] == 0.0
    # Pushed into the stop by the actuator: stays there; pulled away: leaves it.
    r = simulate([0.0, p.q2_min, 0.0], [0.0, 0.0, 0.0], 0.5, p, torque=[0.0, -1.0, 0.0])
    assert np.all(r.q[:, 1] == p.q2_min) and not r.events
    r = simulate([0.0, p.q2_min, 0.0], [0.0, 0.0, 0.0], 0.5, p, torque=[0.0, 1.0, 0.0])
    np.testing.assert_allclose(r.q[-1, 1], 0.5 * 1.0 / (p.m2 + p.m3) * 0.25, rtol=1e-9)


def test_start_on_a_stop_moving_inward_leaves_it() -> None:
    """On the stop but moving away from it: no impact, no lock, the velocity is kept."""
    p = RPRParams(g=0.0)
    r = simulate([0.0, p.q2_max, 0.0], [0.0, -0.5, 0.0], 0.2, p, sample_rate=10)
    assert not r.events and r.qd[0, 1] == -0.5
    np.testing.assert_allclose(r.q[:, 1], p.q2_max - 0.5 * r.t, atol=1e-12)
    np.testing.assert_allclose(r.kinetic, 0.5 * (p.m2 + p.m3) * 0.25, rtol=1e-12)


def test_events_name_the_prismatic_joint() -> None:
    r = simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 1.0, RPRParams())
    assert r.events and {e.joint for e in r.events} == {1}
    assert {e.limit for e in r.events} <= {"q2_min", "q2_max"}
    sim = LiveSimulator([0.0, 0.4, 0.0], [0.0, 0.0, 0.0], RPRParams(g=0.0),
                        torque=[0.0, 1.0, 0.0])
    assert sim.on_stop == "q2_max" and sim.locked == ("q2_max",) and sim.n == 3


def test_released_from_stop_when_force_reverses() -> None:
    """f2 = cos(2πt) pushes the slider into q2_min, then pulls it off at t = 0.25 s."""
    p = RPRParams(g=0.0)
    r = simulate([0.0, p.q2_min, 0.0], [0.0, 0.0, 0.0], 0.5, p,
                 torque=lambda t, q, qd: [0.0, -math.cos(2 * math.pi * t), 0.0], t_eval=[
                     0.0, 0.1, 0.2, 0.25, 0.5])
    assert np.all(r.q[:4, 1] == p.q2_min)
    # After release at 0.25 s: q̈2 = −cos(2πt)/(m2+m3) from rest.
    M, w = p.m2 + p.m3, 2 * math.pi
    s = 0.25
    q2 = lambda t: ((math.cos(w * t) - math.cos(w * s)) / w**2  # noqa: E731
                    + math.sin(w * s) / w * (t - s)) / M
    assert r.q[-1, 1] == pytest.approx(p.q2_min + q2(0.5), rel=1e-8)


# ------------------------------------------------------------------------------------------
# Errors
# ------------------------------------------------------------------------------------------


def test_non_finite_torque_names_the_cause() -> None:
    bad = lambda t, q, qd: [0.0, np.nan if t > 0.2 else 0.0, 0.0]  # noqa: E731
    with pytest.raises(SimulationError, match="non-finite torque"):
        simulate(Q0, QD0, 1.0, RPRParams(**WIDE), torque=bad)
    with pytest.raises(SimulationError, match="shape"):
        simulate(Q0, QD0, 1.0, RPRParams(**WIDE), torque=lambda t, q, qd: [1.0, 2.0])
    assert issubclass(SimulationError, RuntimeError)


class _FailingDOP853:
    """A DOP853 that fails after t = 0.1 s, as a solver does when its step size collapses."""

    def __new__(cls, *args, **kw):
        from scipy.integrate import DOP853

        class Failing(DOP853):
            def _step_impl(self):
                if self.t > 0.1:
                    return False, "Required step size is less than spacing between numbers."
                return super()._step_impl()
        return Failing


def test_solver_failure_is_reported() -> None:
    failing = _FailingDOP853()
    with pytest.raises(SimulationError, match="solver .*failed at t = 0.1.*step size"):
        simulate(Q0, QD0, 1.0, RPRParams(**WIDE), method=failing)
    sim = LiveSimulator(Q0, QD0, RPRParams(**WIDE), method=failing)
    with pytest.raises(SimulationError, match="failed"):
        for _ in range(20):
            sim.advance(1 / 60)
    assert sim.error is not None and 0.0 < sim.t <= 0.2


def test_too_many_steps_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(simulation, "_MAX_STEPS_ADVANCE", 100)
    sim = LiveSimulator(Q0, QD0, RPRParams(**WIDE), max_step=1e-6)
    with pytest.raises(SimulationError, match="more than 100 solver steps"):
        sim.advance(0.1)
    assert sim.t == 0.0 and sim.error is not None


def test_live_failure_keeps_last_valid_state_and_recovers() -> None:
    p = RPRParams(**WIDE)
    bad = lambda t, q, qd: [0.0, np.inf if t > 0.2 else 0.0, 0.0]  # noqa: E731
    sim = LiveSimulator(Q0, QD0, p, torque=bad)
    ok = LiveSimulator(Q0, QD0, p)
    with pytest.raises(SimulationError, match="non-finite torque"):
        for _ in range(60):
            sim.advance(1 / 60)
            ok.advance(1 / 60)
    assert sim.error is not None and "non-finite" in sim.error
    assert sim.t == ok.t and sim.t <= 0.2 + 1e-12
    np.testing.assert_array_equal(sim.q, ok.q)
    t_fail = sim.t
    with pytest.raises(SimulationError, match="failed"):
        sim.advance(1 / 60)
    assert sim.t == t_fail
    sim.set_torque(None)
    assert sim.error is None
    sim.advance(1 / 60)
    assert sim.t > t_fail


# ------------------------------------------------------------------------------------------
# Live simulation
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["free", "stops", "pd"])
def test_live_stepping_equals_one_simulate_call(case: str) -> None:
    if case == "free":
        p, torque, q0, qd0 = RPRParams(**WIDE), None, Q0, QD0
    elif case == "stops":
        p, torque, q0, qd0 = RPRParams(), None, [0.2, 0.2, 0.5], [3.0, 1.0, -4.0]
    else:
        p, q0, qd0 = RPRParams(), Q0, QD0
        torque = PDGravityCompensation([1.0, 0.3, -0.5], Kp=[60, 200, 20], Kd=[12, 40, 4])
    r = simulate(q0, qd0, 2.0, p, torque=torque)
    sim = LiveSimulator(q0, qd0, p, torque=torque)
    events = []
    for _ in range(120):
        events += sim.advance(1 / 60)
    assert sim.t == pytest.approx(2.0, abs=1e-14)
    np.testing.assert_allclose(sim.q, r.q[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.qd, r.qd[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.qdd, r.qdd[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sim.tau, r.tau[-1], rtol=0, atol=1e-9)
    assert sim.work == pytest.approx(r.work[-1], abs=1e-12)
    assert sim.kinetic == pytest.approx(r.kinetic[-1], abs=1e-11)
    assert sim.potential == pytest.approx(r.potential[-1], abs=1e-11)
    assert events == r.events == sim.events
    if case == "stops":
        assert len(events) >= 2
        assert sim.dissipated == pytest.approx(r.dissipated[-1], rel=1e-15)


def test_live_frames_of_any_size_agree() -> None:
    p = RPRParams()
    a = LiveSimulator([0.2, 0.2, 0.5], [3.0, 1.0, -4.0], p)
    b = LiveSimulator([0.2, 0.2, 0.5], [3.0, 1.0, -4.0], p)
    rng = np.random.default_rng(0)
    while a.t < 1.5:
        a.advance(float(rng.uniform(0.001, 0.05)))
    b.advance(a.t)
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    assert a.events == b.events


def test_pause_resume_reset() -> None:
    p = RPRParams()
    sim = LiveSimulator([0.2, 0.2, 0.5], [3.0, 1.0, -4.0], p)
    for _ in range(30):
        sim.advance(1 / 60)
    first = (sim.t, sim.q, sim.qd, sim.events)
    sim.pause()
    assert sim.paused
    assert sim.advance(1 / 60) == [] and sim.t == first[0]
    np.testing.assert_array_equal(sim.q, first[1])
    sim.resume()
    sim.advance(1 / 60)
    assert sim.t > first[0]
    sim.reset()
    assert sim.t == 0.0 and sim.work == 0.0 and sim.dissipated == 0.0 and sim.events == []
    np.testing.assert_array_equal(sim.q, [0.2, 0.2, 0.5])
    np.testing.assert_array_equal(sim.qd, [3.0, 1.0, -4.0])
    for _ in range(30):
        sim.advance(1 / 60)
    # The same run again, exactly.
    assert sim.t == first[0]
    np.testing.assert_array_equal(sim.q, first[1])
    np.testing.assert_array_equal(sim.qd, first[2])
    assert sim.events == first[3]
    sim.reset(q0=[0.0, 0.1, 0.0], qd0=[0.0, 0.0, 0.0])
    np.testing.assert_array_equal(sim.q, [0.0, 0.1, 0.0])
    sim.advance(0.1)
    sim.reset()
    np.testing.assert_array_equal(sim.q, [0.0, 0.1, 0.0])  # the new initial state is kept


def test_parameter_change_continues_from_the_current_state() -> None:
    p = RPRParams(**WIDE)
    sim = LiveSimulator(Q0, QD0, p)
    for _ in range(30):
        sim.advance(1 / 60)
    q, qd = sim.q, sim.qd
    p2 = p.replace(m3=2.5, g=3.0)
    assert sim.set_params(p2) == []
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_array_equal(sim.qd, qd)
    assert sim.params == p2
    assert abs(sim.energy_residual) < 1e-9
    for _ in range(30):
        sim.advance(1 / 60)
    ref = simulate(q, qd, 0.5, p2, t_eval=[0.0, 0.5])
    np.testing.assert_allclose(sim.q, ref.q[-1], atol=1e-9)
    np.testing.assert_allclose(sim.qdd, forward_dynamics(sim.q, sim.qd, [0, 0, 0], p2),
                               rtol=1e-10, atol=1e-10)
    assert abs(sim.energy_residual) < 1e-8 * (abs(sim.kinetic) + abs(sim.potential))


def test_narrowing_the_stroke_clamps_q2() -> None:
    p = RPRParams(g=0.0, q2_min=0.0, q2_max=0.4)
    sim = LiveSimulator([0.0, 0.3, 0.0], [0.0, 0.5, 0.0], p)
    events = sim.set_params(p.replace(q2_max=0.2))
    assert sim.q[1] == 0.2 and sim.qd[1] == 0.0
    assert [e.limit for e in events] == ["q2_max"] and events == sim.events
    assert events[0].energy_lost == pytest.approx(0.5 * (p.m2 + p.m3) * 0.25)
    assert abs(sim.energy_residual) < 1e-12


def test_set_torque_and_set_state() -> None:
    p = RPRParams(**WIDE)
    sim = LiveSimulator(Q0, QD0, p)
    sim.advance(0.2)
    t, q, qd = sim.t, sim.q, sim.qd
    ctrl = PDGravityCompensation([0.5, 0.2, 0.0], Kp=50, Kd=10)
    sim.set_torque(ctrl)
    assert sim.torque is ctrl and sim.t == t
    np.testing.assert_array_equal(sim.q, q)
    np.testing.assert_allclose(sim.tau, ctrl(t, q, qd, p), atol=1e-12)
    sim.advance(0.3)
    w, residual = sim.work, sim.energy_residual
    sim.set_state(q=[0.1, 0.2, 0.3], qd=[0.0, 0.0, 0.0])
    np.testing.assert_array_equal(sim.q, [0.1, 0.2, 0.3])
    assert sim.work == w and sim.t == pytest.approx(0.5)
    assert sim.energy_residual == pytest.approx(residual, abs=1e-12)  # re-based, continuous
    with pytest.raises(ValueError, match="q"):
        sim.set_state(q=[0.0, np.nan, 0.0])


def test_snapshot_is_consistent_with_the_properties() -> None:
    sim = LiveSimulator([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], RPRParams())
    for _ in range(40):
        sim.advance(1 / 60)
    snap = sim.snapshot()
    assert snap["t"] == sim.t and snap["q"] == sim.q.tolist() and snap["qd"] == sim.qd.tolist()
    assert snap["qdd"] == sim.qdd.tolist() and snap["tau"] == sim.tau.tolist()
    assert snap["kinetic"] == sim.kinetic and snap["potential"] == sim.potential
    assert snap["work"] == sim.work and snap["dissipated"] == sim.dissipated
    assert snap["energy_residual"] == pytest.approx(sim.energy_residual, abs=1e-15)
    assert snap["on_stop"] == sim.on_stop and snap["paused"] is False and snap["error"] is None


# ------------------------------------------------------------------------------------------
# A wall-clock budget per advance (no freeze from a gain)
# ------------------------------------------------------------------------------------------

# Far stiffer than the app allows (rpr_core.torque_spec caps Kp at 1e4 and Kd at 200): DOP853 needs
# tens of thousands of steps per simulated second.
STIFF = PDGravityCompensation([0.5, 0.3, -0.5], Kp=1e9, Kd=1e3)


def test_budget_stops_the_solver_and_advances_only_as_far_as_it_got() -> None:
    import time
    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], RPRParams(), torque=STIFF)
    t0 = time.perf_counter()
    sim.advance(1 / 30, budget=0.02)
    took = time.perf_counter() - t0
    assert 0.0 < sim.advanced < 1 / 30 and sim.t == sim.advanced
    assert sim.solve_time <= took
    assert took < 5.0  # unbounded, this frame takes seconds; generous for a busy machine
    snap = sim.snapshot()
    assert snap["advanced"] == sim.advanced and snap["solve_time"] == sim.solve_time
    assert snap["params"] == RPRParams() and snap["error"] is None
    # A frame that fits in its budget covers its dt.
    free = LiveSimulator(Q0, QD0, RPRParams())
    free.advance(1 / 60, budget=10.0)
    assert free.advanced == pytest.approx(1 / 60) and free.t == pytest.approx(1 / 60)


def test_budgeted_frames_end_where_simulate_ends() -> None:
    """Stopping on the budget reads the state at a solver step: the steps taken are the same,
    so budgeted frames that together reach T end where one simulate call over T ends."""
    ctrl = PDGravityCompensation([0.5, 0.3, -0.5], Kp=1e4, Kd=200.0)
    T = 0.05
    r = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], T, RPRParams(), torque=ctrl, t_eval=[0, T])
    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], RPRParams(), torque=ctrl)
    frames = 0
    while sim.t < T:
        sim.advance(T - sim.t, budget=0.0)  # one solver step per frame
        frames += 1
    assert frames > 2 and sim.t == pytest.approx(T)
    np.testing.assert_allclose(sim.q, r.q[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sim.qd, r.qd[-1], rtol=0, atol=1e-7)


def test_a_change_during_a_long_advance_waits_for_one_step_not_the_solve() -> None:
    import threading
    import time
    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], RPRParams(), torque=STIFF)
    started = threading.Event()
    done: list[float] = []

    def solve() -> None:
        started.set()
        sim.advance(1.0, budget=60.0)  # a minute of solver time unless interrupted

    th = threading.Thread(target=solve)
    th.start()
    assert started.wait(10)
    time.sleep(0.2)  # well inside the solve
    t0 = time.perf_counter()
    sim.set_torque(None)
    done.append(time.perf_counter() - t0)
    th.join(timeout=60)
    assert not th.is_alive()
    assert done[0] < 10.0  # one solver step (~0.1 ms), generous for a busy machine
    assert 0.0 < sim.t < 1.0 and sim.torque is None


LIGHT_LINK_3 = RPRParams(I3z=1e-6, lc3=0.0)  # d33 = 1e-6 kg·m²: reachable from the GUI
LESSON_PD = PDGravityCompensation([0.5, 0.3, -0.5], Kp=60.0, Kd=15.0)  # eigenvalue ≈ −1.5e7 /s


def test_an_implicit_method_takes_over_when_the_explicit_one_stalls() -> None:
    """The lessons' PD on a light link 3 is stiff: DOP853 crawls (steps of ~0.2 µs), LSODA
    takes over, and the motion agrees with Radau run from the start."""
    r = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 0.5, LIGHT_LINK_3, torque=LESSON_PD,
                 sample_rate=20)
    assert r.info["method"] == simulation.STIFF_METHOD == "LSODA"
    assert r.info["switched"] == 0.0  # the Jacobian at the start already says it is stiff
    ref = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 0.5, LIGHT_LINK_3, torque=LESSON_PD,
                   sample_rate=20, method="Radau", rtol=1e-8, atol=1e-10)
    assert ref.info["switched"] is None  # an implicit method never switches
    np.testing.assert_allclose(r.q, ref.q, atol=1e-5)
    assert abs(r.energy_residual).max() < 1e-5
    # Live: the same switch, and frames keep real time.
    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], LIGHT_LINK_3, torque=LESSON_PD)
    for _ in range(15):
        sim.advance(1 / 30, budget=5.0)
    assert sim.method == "LSODA" and sim.snapshot()["switched"] == r.info["switched"]
    assert sim.t == pytest.approx(0.5)
    np.testing.assert_allclose(sim.q, r.q[-1], atol=1e-7)
    # A change restarts the explicit method (and it stalls again only if still stiff).
    sim.set_torque(None)
    assert sim.method == "DOP853"


def test_a_stall_found_on_the_way_hands_over_too(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the look at the Jacobian (stiffness that sets in mid-run), the stall test
    (STALL_STEPS explicit steps covering < STALL_SPAN) hands over to LSODA within 10 ms."""
    monkeypatch.setattr(simulation, "_jacobian_rates", lambda fun, t, y: (0.0, 0.0))
    r = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 0.5, LIGHT_LINK_3, torque=LESSON_PD,
                 sample_rate=20)
    assert r.info["method"] == "LSODA" and 0.0 < r.info["switched"] < 0.01
    monkeypatch.undo()
    ref = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 0.5, LIGHT_LINK_3, torque=LESSON_PD,
                   sample_rate=20)
    np.testing.assert_allclose(r.q, ref.q, atol=1e-6)


def test_a_stiff_start_is_not_blown_up_by_the_first_step() -> None:
    """The lessons' own PD gains (lessons/12-control.md) on a light link 3: an unchecked first
    DOP853 step of 2.8 ms took the trial state to 1e105 and stopped the simulation."""
    pd = PDGravityCompensation([1.0, 0.2, 0.0], Kp=[60, 60, 20], Kd=[15, 20, 3])
    r = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 1.0, LIGHT_LINK_3, torque=pd, sample_rate=10)
    assert np.abs(r.q).max() < 10.0 and abs(r.energy_residual).max() < 1e-5
    # Stiff enough to cap the first step, not to switch: it stays explicit and stable.
    ctrl = PDGravityCompensation([0.5, 0.3, -0.5], Kp=1e4, Kd=200.0)
    r = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 0.2, RPRParams(), torque=ctrl,
                 sample_rate=10)
    assert r.info["method"] == "DOP853" and np.isfinite(r.q).all()


def test_no_switch_when_asked_not_to_or_when_not_stiff() -> None:
    ctrl = PDGravityCompensation([0.5, 0.3, -0.5], Kp=1e4, Kd=200.0)  # the GUI's maxima
    r = simulate([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], 1.0, RPRParams(), torque=ctrl,
                 sample_rate=10)
    assert r.info["method"] == "DOP853" and r.info["switched"] is None
    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], LIGHT_LINK_3, torque=LESSON_PD,
                        stiff_method=None)
    sim.advance(1 / 30, budget=0.05)
    assert sim.method == "DOP853" and sim.advanced < 1 / 30  # crawls: the budget stops it


def test_budget_is_validated() -> None:
    sim = LiveSimulator(Q0, QD0, RPRParams())
    for bad in (-1.0, math.nan, "x"):
        with pytest.raises(ValueError, match="budget"):
            sim.advance(0.01, budget=bad)  # type: ignore[arg-type]


def test_singular_to_round_off_is_a_simulation_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """RPRParams refuses every singular D; should round-off still leave a pivot of the LDLᵀ solve
    that is not positive (free motion) or divide by zero in the locked 2×2 solve (on a stop),
    simulate and advance say so with a SimulationError, never a ZeroDivisionError."""
    d33_zero = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    monkeypatch.setattr(simulation, "_k", types.SimpleNamespace(
        forward_dynamics=lambda *a: None, mass_bias=lambda *a, **kw: d33_zero))
    p = RPRParams()
    on_stop = [Q0[0], p.q2_max, Q0[2]]
    for q0 in (Q0, on_stop):
        with pytest.raises(SimulationError, match="singular"):
            simulate(q0, [0.0, 0.0, 0.0], 0.1, p)
        with pytest.raises(SimulationError, match="singular"):
            LiveSimulator(q0, [0.0, 0.0, 0.0], p)


# ------------------------------------------------------------------------------------------
# Controllers in closed loop
# ------------------------------------------------------------------------------------------


def test_pd_with_gravity_compensation_settles() -> None:
    p = RPRParams()
    q_ref = [1.0, 0.25, -0.5]
    ctrl = PDGravityCompensation(q_ref, Kp=[60.0, 200.0, 20.0], Kd=[12.0, 40.0, 4.0])
    r = simulate([0.0, 0.1, 0.0], [0.0, 0.0, 0.0], 12.0, p, torque=ctrl, sample_rate=10)
    assert not r.events
    np.testing.assert_allclose(r.q[-1], q_ref, atol=1e-6)
    np.testing.assert_allclose(r.qd[-1], 0.0, atol=1e-5)
    # At rest on the set point the efforts are pure gravity, eq. (24).
    np.testing.assert_allclose(r.tau[-1], inverse_dynamics(q_ref, [0, 0, 0], [0, 0, 0], p),
                               atol=1e-3)


@pytest.mark.parametrize("kind", ["quintic", "sinusoid"])
def test_computed_torque_tracks_its_reference(kind: str) -> None:
    from rpr_core import SinusoidReference
    from rpr_core.controllers import Reference
    p = RPRParams()
    ref: Reference
    if kind == "quintic":
        ref = QuinticReference([0.0, 0.05, 0.0], [1.2, 0.35, -1.0], duration=2.0)
    else:
        ref = SinusoidReference(center=[0.5, 0.2, 0.0], amplitude=[0.8, 0.15, 1.5],
                                frequency=[0.5, 1.0, 0.7])
    ctrl = ComputedTorque(ref, Kp=100.0, Kd=20.0)
    q0, qd0, _ = ref.evaluate(0.0)
    r = simulate(q0, qd0, 3.0, p, torque=ctrl, sample_rate=200)
    assert not r.events
    q_r = np.array([ref.evaluate(t)[0] for t in r.t])
    assert np.abs(r.q - q_r).max() <= 1e-6
    assert np.abs(r.q - q_r[0]).max() > 0.3  # it really moved


def test_computed_torque_error_dynamics() -> None:
    """From an initial error, e = q_r − q follows ë + K_d ė + K_p e = 0 on each joint."""
    p = RPRParams()
    ref = QuinticReference([0.0, 0.1, 0.0], [1.0, 0.3, -1.0], duration=2.0)
    w = 6.0  # critically damped: K_p = w², K_d = 2 w
    ctrl = ComputedTorque(ref, Kp=w * w, Kd=2 * w)
    e0 = np.array([0.1, -0.05, 0.2])
    q0 = ref.evaluate(0.0)[0] - e0
    r = simulate(q0, [0.0, 0.0, 0.0], 1.5, p, torque=ctrl, sample_rate=20)
    e = np.array([ref.evaluate(t)[0] for t in r.t]) - r.q
    expected = (e0[None, :] * (1 + w * r.t[:, None])) * np.exp(-w * r.t)[:, None]
    np.testing.assert_allclose(e, expected, atol=1e-7)


def test_default_constants() -> None:
    assert simulation.DEFAULT_METHOD == "DOP853"
    assert simulation.DEFAULT_RTOL <= 1e-9 and simulation.DEFAULT_ATOL <= 1e-9
