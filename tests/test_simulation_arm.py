"""Tests of rpr_core.simulation, controllers and torque specs for arms of n joints (rpr_core.Arm):
energy and power balance for every preset, end stops on the prismatic joints of other arms
(locking, release, two joints locked at once, a Zeno sequence of coupled impacts), computed-torque
tracking, and the seed's RPR given as an Arm giving the very numbers of its RPRParams."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rpr_core import (
    Arm,
    ComputedTorque,
    GravityCompensation,
    LiveSimulator,
    PDControl,
    PDGravityCompensation,
    QuinticReference,
    RPRParams,
    SimulationResult,
    SinusoidReference,
    simulate,
)
from rpr_core.torque_spec import torque_from_spec, validate_spec
from rpr_core.trajectory import StrokeEvent, csv_columns, read_csv

PRESETS = Arm.presets()


def unlimited(arm: Arm) -> Arm:
    """The arm without end stops (so that free motion conserves energy exactly)."""
    return arm.replace(limits=[None] * arm.n)


def inside(arm: Arm, rng: np.random.Generator) -> np.ndarray:
    """A random configuration within the arm's limits (revolute joints anywhere in ±2 rad)."""
    q = rng.uniform(-2.0, 2.0, arm.n)
    for i, lim in enumerate(arm.limits):
        if lim is not None:
            lo, hi = lim
            q[i] = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo))
    return q


def coupled_pp(**kw: Any) -> Arm:
    """Two prismatic joints in the vertical x0-y0 plane (gravity −y0): joint 1 slides along z0
    (horizontal), joint 2 along z1, tilted 60° up from it, so D = [[m1 + m2, m2/2], [m2/2, m2]]
    couples them and b = (0, m2 g sin 60°)."""
    return Arm.from_dh(
        joints=[{"type": "P", "alpha": -math.pi / 3}, {"type": "P"}],
        links=[{"mass": 2.0, "com": [0, 0, 0], "inertia": np.zeros((3, 3)).tolist()},
               {"mass": 1.0, "com": [0, 0, 0], "inertia": np.zeros((3, 3)).tolist()}],
        limits=kw.get("limits", [[-0.5, 0.5], [0.0, 0.4]]), name="coupled-pp")


# ------------------------------------------------------------------------------------------
# Energy and power
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PRESETS)
def test_free_motion_conserves_energy(name: str) -> None:
    arm = unlimited(Arm.preset(name))
    rng = np.random.default_rng(5)
    q0, qd0 = inside(arm, rng), rng.uniform(-2.0, 2.0, arm.n)
    r = simulate(q0, qd0, 5.0, arm, sample_rate=50)
    assert r.q.shape == (251, arm.n) and not r.events and r.params is None and r.arm == arm
    E = r.energy
    # Relative to the energy that moves between T and V (or T itself without gravity).
    scale = r.kinetic.max() + np.ptp(r.potential)
    assert np.abs(E - E[0]).max() <= 1e-9 * scale
    assert np.abs(r.q - q0).max() > 0.1  # it moved


def test_free_motion_of_a_two_joint_arm_agrees_with_its_closed_form() -> None:
    """The two-link planar elbow (Spong sec. 7.4.2): integrate the closed-form D, C, g with
    scipy and compare with simulate on the DH preset."""
    from scipy.integrate import solve_ivp
    arm = Arm.preset("planar-rr")
    (m1, m2), (l1, l2) = [lk.mass for lk in arm.links], [j.a for j in arm.joints]
    lc1, lc2 = l1 + arm.links[0].com[0], l2 + arm.links[1].com[0]
    I1, I2 = arm.links[0].inertia[2][2], arm.links[1].inertia[2][2]
    g = -arm.gravity[1]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q1, q2, v1, v2 = y
        c2, h = math.cos(q2), -m2 * l1 * lc2 * math.sin(q2)
        d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
        d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
        d22 = m2 * lc2**2 + I2
        g1 = (m1 * lc1 + m2 * l1) * g * math.cos(q1) + m2 * lc2 * g * math.cos(q1 + q2)
        g2 = m2 * lc2 * g * math.cos(q1 + q2)
        rhs_ = [-(h * v2 * v2 + 2 * h * v1 * v2) - g1, h * v1 * v1 - g2]
        a = np.linalg.solve([[d11, d12], [d12, d22]], rhs_)
        return np.array([v1, v2, *a])

    ref = solve_ivp(rhs, (0, 2.0), [0.3, -0.5, 1.0, 2.0], method="DOP853", rtol=1e-12,
                    atol=1e-12)
    r = simulate([0.3, -0.5], [1.0, 2.0], 2.0, arm, rtol=1e-12, atol=1e-12, t_eval=[0, 2.0])
    np.testing.assert_allclose(r.q[-1], ref.y[:2, -1], atol=1e-8)
    np.testing.assert_allclose(r.qd[-1], ref.y[2:, -1], atol=1e-8)


@pytest.mark.parametrize("name", PRESETS)
def test_power_balance_with_a_controller(name: str) -> None:
    """E(t) − E(0) = W(t) − dissipated(t) with PD + gravity compensation, end stops on."""
    arm = Arm.preset(name)
    rng = np.random.default_rng(9)
    q0, q_ref = inside(arm, rng), inside(arm, rng)
    ctrl = PDGravityCompensation(q_ref, Kp=5.0, Kd=1.0)
    r = simulate(q0, rng.uniform(-1, 1, arm.n), 2.0, arm, torque=ctrl, sample_rate=100)
    scale = np.abs(r.work).max() + r.dissipated[-1] + r.kinetic.max()
    assert np.abs(r.work).max() > 0.01  # the controller does real work
    assert np.abs(r.energy_residual).max() <= 1e-10 * scale
    for lo_hi, q in zip(arm.limits, r.q.T):
        if lo_hi is not None:
            assert lo_hi[0] <= q.min() and q.max() <= lo_hi[1]


def test_work_is_the_integral_of_the_sampled_power() -> None:
    """W from the integrated state against Simpson's rule over the samples' power q̇ᵀτ."""
    arm = Arm.preset("planar-rr")
    ctrl = PDGravityCompensation([0.5, -0.5], Kp=5.0, Kd=1.0)
    r = simulate([-1.0, 1.0], [0.5, -0.5], 2.0, arm, torque=ctrl, sample_rate=2000)
    power = np.einsum("ij,ij->i", r.qd, r.tau)
    h = r.t[1] - r.t[0]
    W = h / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())
    assert abs(r.work[-1]) > 0.5 and abs(W - r.work[-1]) <= 1e-7 * abs(r.work[-1])


def test_accelerations_and_torques_are_those_of_the_arm() -> None:
    arm = unlimited(Arm.preset("scara"))
    tau_fn = lambda t, q, qd: np.sin(t + np.arange(arm.n)) - 0.1 * qd  # noqa: E731
    r = simulate(np.zeros(arm.n) + 0.1, np.ones(arm.n), 1.0, arm, torque=tau_fn,
                 sample_rate=20)
    np.testing.assert_allclose(arm.inverse_dynamics(r.q, r.qd, r.qdd), r.tau, atol=1e-9)


# ------------------------------------------------------------------------------------------
# End stops of other arms
# ------------------------------------------------------------------------------------------


def test_cartesian_lift_falls_onto_its_stop_stays_and_is_lifted_off() -> None:
    """The Cartesian PPP's lift (joint 1, vertical) falls from 0.2 m onto q1 = 0, stays locked
    while its weight presses it down, and leaves the stop when the lift force passes the
    weight at t = 1 s: then q1 = (k/M) (t − 1)³ / 6."""
    arm = Arm.preset("cartesian-ppp")
    q0 = np.array([0.2, 0.3, 0.2])
    M = arm.inertia_matrix(q0)[0, 0]
    W = arm.gravity_vector(q0)[0]  # the weight the lift carries [N]
    k = 12.0  # [N/s]
    force = lambda t, q, qd: np.array([W + k * (t - 1.0), 0.0, 0.0])  # noqa: E731
    r = simulate(q0, [0, 0, 0], 1.5, arm, torque=force, sample_rate=100)
    assert [(e.limit, e.joint) for e in r.events] == [("q1_min", 0)]
    ev = r.events[0]
    # Falling under (F − W)/M = k (t − 1)/M: q1 = 0.2 + k (t³/6 − t²/2)/M.
    t_star = float(_root(lambda t: 0.2 + k * (t**3 / 6 - t**2 / 2) / M, 0.0, 1.0))
    assert abs(ev.t - t_star) < 1e-9
    v_star = k * (t_star**2 / 2 - t_star) / M
    assert ev.qd_before[0] == pytest.approx(v_star, rel=1e-9)
    assert ev.energy_lost == pytest.approx(0.5 * M * v_star**2, rel=1e-9)
    on = (r.t > ev.t) & (r.t <= 1.0)
    assert on.sum() > 10 and np.all(r.q[on, 0] == 0.0) and np.all(r.qdd[on, 0] == 0.0)
    after = r.t > 1.0
    np.testing.assert_allclose(r.q[after, 0], k / M * (r.t[after] - 1.0) ** 3 / 6, atol=1e-10)
    assert np.abs(r.energy_residual).max() < 1e-9 * ev.energy_lost


def _root(f: Any, lo: float, hi: float) -> float:
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (f(hi) > 0):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def test_two_joints_locked_at_once_and_one_released() -> None:
    """Cartesian PPP: the lift rests on its lower stop, the carriage (joint 2) is pushed onto its
    upper stop; both stay locked until the push reverses at t = 0.5 s, then the carriage comes
    back with q̈2 = −F / m23 while the lift stays locked."""
    arm = Arm.preset("cartesian-ppp")
    F = 4.0
    push = lambda t, q, qd: np.array([0.0, F if t < 0.5 else -F, 0.0])  # noqa: E731
    lo2, hi2 = arm.limits[1]
    sim = LiveSimulator([0.0, hi2 - 0.02, 0.2], [0.0, 0.0, 0.0], arm, torque=push)
    m23 = arm.inertia_matrix([0.0, hi2, 0.2])[1, 1]
    t_hit = math.sqrt(2 * 0.02 * m23 / F)
    for _ in range(27):  # to t = 0.45 s
        sim.advance(1 / 60)
    assert sim.locked == ("q1_min", "q2_max") and sim.on_stop == "q1_min"
    assert sim.snapshot()["locked"] == ("q1_min", "q2_max")
    assert [e.limit for e in sim.events] == ["q2_max"]
    assert sim.events[0].t == pytest.approx(t_hit, abs=1e-9)
    np.testing.assert_array_equal(sim.qdd[:2], [0.0, 0.0])
    sim.advance(0.35)
    assert sim.locked == ("q1_min",) and sim.t == pytest.approx(0.8)
    assert sim.q[1] == pytest.approx(hi2 - 0.5 * F / m23 * 0.3**2, abs=1e-10)
    assert abs(sim.energy_residual) < 1e-10


def test_coupled_impacts_end_locked_on_both_stops() -> None:
    """Coupled prismatic joints (D12 ≠ 0): joint 1 pushed onto its upper stop flings joint 2 off
    its lower one, whose fall kicks joint 1 off again, ever weaker (a Zeno sequence): it ends
    with both locked, then joint 1 is pulled back with q̈1 = −F / (m1 + m2) from t = 1 s."""
    arm = coupled_pp()
    F = 3.0
    tau = lambda t, q, qd: np.array([F if t < 1.0 else -F, 0.0])  # noqa: E731
    r = simulate([0.0, 0.3], [0.5, 0.0], 2.0, arm, torque=tau, sample_rate=50)
    joints = [e.joint for e in r.events]
    assert 4 <= len(joints) < 40 and set(joints) == {0, 1}
    losses = [e.energy_lost for e in r.events[1:]]
    assert all(b < a for a, b in zip(losses, losses[1:]))  # ever weaker
    both = (r.t > r.events[-1].t) & (r.t <= 1.0)
    assert both.sum() >= 3
    assert np.all(r.q[both] == [0.5, 0.0]) and np.all(r.qd[both] == 0.0)
    after = r.t > 1.0
    D = arm.inertia_matrix([0.5, 0.0])
    np.testing.assert_allclose(r.q[after, 0], 0.5 - 0.5 * F / D[0, 0] * (r.t[after] - 1) ** 2,
                               atol=1e-9)
    assert np.all(r.q[after, 1] == 0.0)
    total = sum(e.energy_lost for e in r.events)
    assert np.abs(r.energy_residual).max() < 1e-9 * total


def test_impacts_keep_the_momenta_of_the_free_joints() -> None:
    arm = Arm.preset("cylindrical-rpp").replace(gravity=[0.0, 0.0, 0.0])
    r = simulate([0.0, 0.25, 0.3], [2.0, 0.8, 1.5], 1.0, arm)
    assert r.events
    for ev in r.events:
        D = arm.inertia_matrix(ev.q)
        dp = D @ np.subtract(ev.qd_after, ev.qd_before)
        free = [i for i in range(arm.n) if ev.qd_after[i] != 0.0]
        assert ev.joint not in free and ev.qd_after[ev.joint] == 0.0
        np.testing.assert_allclose(dp[free], 0.0, atol=1e-12)
        T_before, T_after = arm.energy(ev.q, ev.qd_before)[0], arm.energy(ev.q, ev.qd_after)[0]
        assert ev.energy_lost == pytest.approx(T_before - T_after, rel=1e-10, abs=1e-14)
        assert ev.energy_lost > 0.0
    assert np.abs(r.energy_residual).max() < 1e-9 * (r.kinetic[0] + 1.0)


def test_start_outside_the_limits_names_the_joint() -> None:
    arm = Arm.preset("cylindrical-rpp")
    with pytest.raises(ValueError, match=r"q0\[2\] \(q3 = 0.9\).*joint 3"):
        simulate([0.0, 0.2, 0.9], [0, 0, 0], 0.1, arm)
    with pytest.raises(ValueError, match="q0"):
        simulate([0.0, 0.2], [0, 0, 0], 0.1, arm)
    sim = LiveSimulator([0.0, 0.2, 0.2], [0, 0, 0], arm)
    with pytest.raises(ValueError, match=r"q\[1\]"):
        sim.set_state(q=[0.0, -0.1, 0.2])
    with pytest.raises(ValueError, match="2 joints"):
        sim.set_params(Arm.preset("planar-rr"))


# ------------------------------------------------------------------------------------------
# Controllers for n joints
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PRESETS)
def test_computed_torque_tracks_a_quintic(name: str) -> None:
    arm = Arm.preset(name)
    rng = np.random.default_rng(21)
    q0, goal = inside(arm, rng), inside(arm, rng)
    ref = QuinticReference(q0, goal, duration=1.5)
    w = 8.0
    e0 = 0.01 * np.ones(arm.n)
    r = simulate(q0 - e0, np.zeros(arm.n), 2.0, arm, torque=ComputedTorque(ref, w * w, 2 * w),
                 sample_rate=20)
    assert not r.events
    e = np.array([ref.evaluate(t)[0] for t in r.t]) - r.q
    # ë + K_d ė + K_p e = 0, critically damped: e(t) = e0 (1 + w t) exp(−w t).
    np.testing.assert_allclose(e, e0 * ((1 + w * r.t) * np.exp(-w * r.t))[:, None], atol=1e-8)
    assert np.abs(r.q[-1] - goal).max() < 1e-6


def test_controller_laws_for_two_joints() -> None:
    arm = Arm.preset("planar-rr")
    rng = np.random.default_rng(2)
    ref = SinusoidReference(center=[0.1, -0.2], amplitude=[0.5, 0.3], frequency=[0.4, 0.9])
    ct = ComputedTorque(ref, Kp=[25.0, 36.0], Kd=[10.0, 12.0])
    pd = PDGravityCompensation([0.5, -1.0], Kp=[10.0, 20.0], Kd=2.0)
    assert ref.n == ct.n == pd.n == 2 and pd.Kd == (2.0, 2.0)
    for _ in range(4):
        q, qd, t = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), float(rng.uniform(0, 3))
        q_r, qd_r, qdd_r = ref.evaluate(t)
        v = qdd_r + np.array([10.0, 12.0]) * (qd_r - qd) + np.array([25.0, 36.0]) * (q_r - q)
        np.testing.assert_allclose(ct(t, q, qd, arm), arm.inverse_dynamics(q, qd, v),
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(GravityCompensation()(t, q, qd, arm), arm.gravity_vector(q),
                                   rtol=1e-12, atol=1e-12)
        expected = [10.0, 20.0] * (np.array([0.5, -1.0]) - q) - 2.0 * qd + arm.gravity_vector(q)
        np.testing.assert_allclose(pd(t, q, qd, arm), expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(PDControl([0.5, -1.0], 3.0, 1.0)(t, q, qd, arm),
                                   3.0 * (np.array([0.5, -1.0]) - q) - qd, rtol=1e-15)
    # A controller's own model of the arm (here twice as heavy) is the one it uses.
    heavy = arm.replace(links=[{"mass": 2 * lk.mass, "com": lk.com, "inertia": lk.inertia}
                               for lk in arm.links])
    q = np.array([0.3, 0.4])
    np.testing.assert_allclose(GravityCompensation(model=heavy)(0.0, q, [0, 0], arm),
                               2 * arm.gravity_vector(q), rtol=1e-12)


@pytest.mark.parametrize(("make", "name"), [
    (lambda: PDControl([0.0, 0.0], Kp=[1.0, 2.0, 3.0], Kd=1.0), "Kp"),
    (lambda: PDGravityCompensation([0.0, 0.0], Kp=1.0, Kd=[1.0, -1.0]), "Kd"),
    (lambda: PDControl([0.0] * 5, Kp=1.0, Kd=1.0), "q_ref must have 1 to 4 entries"),
    (lambda: QuinticReference([0.0, 0.0], [1.0, 1.0, 1.0], 1.0), "q_start"),
    (lambda: SinusoidReference([0.0, 0.0], [1.0, 1.0, 1.0], 1.0), "amplitude"),
    (lambda: ComputedTorque(QuinticReference([0.0, 0.0], [1.0, 1.0], 1.0), [1.0] * 3, 1.0),
     "Kp"),
    (lambda: PDGravityCompensation([0.0, 0.0], 1.0, 1.0, model=RPRParams()), "model"),
])
def test_controller_validation_names_the_field(make: Any, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        make()


def test_a_controller_for_another_number_of_joints_is_refused() -> None:
    arm = Arm.preset("planar-rr")
    for torque in (PDControl([0.0, 0.0, 0.0], 1.0, 1.0), [1.0, 2.0, 3.0],
                   GravityCompensation(model=RPRParams())):
        with pytest.raises(ValueError, match="torque"):
            simulate([0.0, 0.0], [0.0, 0.0], 0.1, arm, torque=torque)
        with pytest.raises(ValueError, match="torque"):
            LiveSimulator([0.0, 0.0], [0.0, 0.0], arm, torque=torque)


def test_torque_specs_for_n_joints() -> None:
    arm = Arm.preset("planar-rr")
    spec = {"source": "pd", "q_ref": [0.5, -0.5], "Kp": [10, 20], "Kd": [1, 2]}
    assert validate_spec(spec, arm=arm)["Kp"] == [10.0, 20.0]
    with pytest.raises(ValueError, match="q_ref"):
        validate_spec({**spec, "q_ref": [0.0, 0.0, 0.0]}, arm=arm)
    with pytest.raises(ValueError, match="Kd"):
        validate_spec({**spec, "Kd": [1, 2, 3]}, arm=arm)
    with pytest.raises(ValueError, match="q_ref must be a list of 3 numbers"):
        validate_spec(spec)  # the RPR's three, as before
    with pytest.raises(ValueError, match="model"):
        validate_spec({**spec, "model": {"m3": 0.9}}, arm=arm)
    ct = torque_from_spec({"source": "computed_torque", "Kp": [100, 100], "Kd": [20, 20],
                           "reference": {"kind": "quintic", "q_goal": [1.0, -1.0],
                                         "duration": 1.0}},
                          q_start=[0.0, 0.5], t_start=0.5, params=arm)
    assert isinstance(ct, ComputedTorque) and ct.n == 2
    assert ct.reference.evaluate(0.0)[0].tolist() == [0.0, 0.5]
    r = simulate([0.0, 0.5], [0.0, 0.0], 2.0, arm, torque=ct, t_eval=[0.0, 2.0])
    np.testing.assert_allclose(r.q[-1], [1.0, -1.0], atol=1e-7)
    tau = torque_from_spec({"source": "constant", "tau": [1.0, 2.0]}, params=arm)
    assert tau.tolist() == [1.0, 2.0]
    rpr = Arm.from_rpr(RPRParams())  # the RPR as an Arm: its model factors still apply
    pd = torque_from_spec({"source": "pd", "q_ref": [0, 0.2, 0], "Kp": [1, 1, 1],
                           "Kd": [1, 1, 1], "model": {"m3": 0.5}}, params=rpr)
    assert pd.model == RPRParams().replace(m3=0.5)


# ------------------------------------------------------------------------------------------
# The seed's RPR as an Arm
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("torque", [None, PDGravityCompensation([1.0, 0.3, -0.5], 60.0, 12.0)])
def test_the_rpr_as_an_arm_gives_the_rpr_numbers(torque: Any) -> None:
    p = RPRParams(m3=1.3)
    arm = Arm.from_rpr(p)
    a = simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 2.0, p, torque=torque)
    b = simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 2.0, arm, torque=torque)
    assert a.events and a.events == b.events and b.params == p and b.arm == arm
    assert a.arm is None
    for name in ("q", "qd", "qdd", "tau", "kinetic", "potential", "work", "dissipated"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    sim = LiveSimulator([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], arm, torque=torque)
    for _ in range(120):
        sim.advance(1 / 60)
    assert sim.params == p and sim.arm is arm and sim.events == a.events
    np.testing.assert_allclose(sim.q, a.q[-1], rtol=0, atol=1e-12)


def test_the_general_path_agrees_with_the_rpr_kernels() -> None:
    """The RPR's description as a plain Arm (no ``rpr``) runs on Arm.mass_and_bias and the
    general reduced solve of the locked joints; it agrees with the generated kernels."""
    p = RPRParams()
    arm = Arm.from_dict(Arm.from_rpr(p).to_dict())
    assert arm.rpr is None
    a = simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 1.0, p)
    b = simulate([1.2, 0.2, 0.5], [-3.0, 2.0, 4.0], 1.0, arm)
    assert len(a.events) >= 2 and [e.limit for e in a.events] == [e.limit for e in b.events]
    for x, y in zip(a.events, b.events):
        assert x.t == pytest.approx(y.t, abs=1e-9) and x.joint == y.joint == 1
        assert x.energy_lost == pytest.approx(y.energy_lost, rel=1e-7)
    np.testing.assert_allclose(b.q, a.q, atol=1e-8)
    np.testing.assert_allclose(b.qdd, a.qdd, atol=1e-6)
    assert np.abs(b.energy_residual).max() < 1e-9 * (abs(b.energy[0]) + b.dissipated[-1])


# ------------------------------------------------------------------------------------------
# Results of arms of n joints
# ------------------------------------------------------------------------------------------


def test_events_name_their_joint() -> None:
    ev = StrokeEvent(0.1, "q2_max", 0.5)
    assert ev.joint == 1
    old = {"t": 0.1, "limit": "q2_min", "energy_lost": 0.5, "q": [0, 0, 0],
           "qd_before": [0, 1, 0], "qd_after": [0, 0, 0]}  # a file written before the field
    assert StrokeEvent.from_dict(old).joint == 1
    back = StrokeEvent.from_dict(ev.to_dict())
    assert back == ev


def test_trajectory_files_of_a_two_joint_arm_round_trip(tmp_path: Any) -> None:
    arm = coupled_pp()
    r = simulate([0.0, 0.3], [0.5, 0.0], 1.0, arm, torque=[3.0, 0.0], sample_rate=20)
    assert r.events and r.n == 2
    text = r.to_csv()
    assert text.splitlines()[0] == ",".join(csv_columns(2)) == \
        "t,q1,q2,qd1,qd2,tau1,tau2,T,V"
    back = read_csv(text)
    for name in ("t", "q", "qd", "tau", "kinetic", "potential"):
        np.testing.assert_array_equal(back[name], getattr(r, name))
    doc = r.to_json(tmp_path / "run.json")
    again = SimulationResult.from_json(doc)
    assert again.arm == arm and again.params is None and again.events == r.events
    np.testing.assert_array_equal(again.qdd, r.qdd)
    assert json.loads(doc)["arm"]["name"] == "coupled-pp"


# ------------------------------------------------------------------------------------------
# Properties over random arms of two joints
# ------------------------------------------------------------------------------------------


def random_two_joint_arm(rng: np.random.Generator, types: str) -> Arm:
    u = rng.uniform
    joints = [{"type": t, "a": u(0.0, 0.5), "alpha": u(-math.pi, math.pi), "d": u(0.0, 0.3),
               "theta": u(-1.0, 1.0)} for t in types]
    links = [{"mass": u(0.3, 3.0), "com": u(-0.2, 0.2, 3).tolist(),
              "inertia": np.diag(u(1e-3, 0.05, 3)).tolist()} for _ in types]
    limits = [[0.0, u(0.2, 0.5)] if t == "P" else None for t in types]
    return Arm.from_dh(joints=joints, links=links, limits=limits,
                       gravity=[0.0, -9.81, 0.0] if u() < 0.7 else [0.0, 0.0, 0.0])


@settings(max_examples=8, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), types=st.sampled_from(["RR", "RP", "PR", "PP"]))
def test_power_balance_property(seed: int, types: str) -> None:
    """Random arm of two joints, state and torque law, end stops on the prismatic joints (so
    with impacts and locked phases): E(t) − E(0) = W(t) − dissipated(t) at every sample, and
    no sample leaves the limits."""
    rng = np.random.default_rng(seed)
    arm = random_two_joint_arm(rng, types)
    q0 = [rng.uniform(0.0, lim[1]) if lim else rng.uniform(-3, 3) for lim in arm.limits]
    a, w = rng.uniform(-3, 3, 2), rng.uniform(0, 6, 2)
    r = simulate(q0, rng.uniform(-2, 2, 2), 1.0, arm,
                 torque=lambda t, q, qd: a * np.cos(w * t), sample_rate=50)
    scale = abs(r.energy[0]) + np.abs(r.work).max() + r.dissipated[-1] + r.kinetic.max()
    assert np.abs(r.energy_residual).max() <= 1e-9 * scale
    for lim, q in zip(arm.limits, r.q.T):
        if lim is not None:
            assert lim[0] <= q.min() and q.max() <= lim[1]
