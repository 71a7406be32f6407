"""app/drawing.py: the drawing model of the arm that the 3D view and the figures both draw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.drawing import (
    ACCEL_SCALE,
    MAX_SWEEP,
    PRINT_ARCS,
    SCREEN_ARCS,
    VELOCITY_SCALE,
    arm_drawing,
    arrow_scale,
    moment_scale,
    print_scales,
    screen_scales,
)
from app.geometry import (
    arm_reach,
    chain_reach,
    is_planar,
    joint_range,
    nice_ceil,
    workspace_points,
)
from rpr_core import Arm, RPRParams
from rpr_core.quantities import quantities_at

P = RPRParams(m1=2.3, m2=1.7, m3=0.9, l1=0.55, lc1=0.3, lc3=0.25, l3=0.45)
Q, QD, QDD = (0.4, 0.15, -0.7), (0.8, -0.3, 1.2), (1.5, 0.4, -2.0)


@settings(max_examples=25, deadline=None)
@given(st.tuples(st.floats(-math.pi, math.pi), st.floats(0.0, 0.4), st.floats(-math.pi, math.pi)),
       st.tuples(st.floats(-2.0, 2.0), st.floats(-1.0, 1.0), st.floats(-2.0, 2.0)))
def test_force_arrows_are_the_newton_euler_forces_at_the_joints(q, qd) -> None:
    x = quantities_at(q, qd, (0.3, -0.2, 0.5), P)
    d = arm_drawing(x, screen_scales(P))
    q1, q2 = q[0], q[1]
    u1 = np.array([math.cos(q1), math.sin(q1), 0.0])
    # f_i acts on link i at joint i: the base, the sleeve's mouth, joint 3 (seed eqs. 29-42).
    np.testing.assert_allclose(d.forces.tail, [np.zeros(3), P.l1 * u1, (P.l1 + q2) * u1],
                               atol=1e-12)
    np.testing.assert_allclose(d.forces.vector * arrow_scale(P), x.ne.f_world, rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(d.forces.tip, d.forces.tail + x.ne.f_world / arrow_scale(P),
                               atol=1e-12)
    np.testing.assert_allclose(d.forces.magnitude, np.linalg.norm(x.ne.f_world, axis=1))


def test_moment_arcs_carry_tau_about_z0() -> None:
    x = quantities_at(Q, QD, QDD, P)
    d = arm_drawing(x, screen_scales(P), SCREEN_ARCS)
    m = d.moments
    np.testing.assert_array_equal(m.value, x.ne.tau_world[:, 2])
    np.testing.assert_allclose(m.center, [d.geo.base, d.geo.base, d.geo.joint3])
    np.testing.assert_allclose(m.sweep, np.clip(m.value / moment_scale(P) * math.pi / 2,
                                                -MAX_SWEEP, MAX_SWEEP))
    # τ1 above link 1, τ2 below it, τ3 beside link 3; radii in metres.
    q1, q13 = Q[0], Q[0] + Q[2]
    np.testing.assert_allclose(m.start, [q1 + math.pi / 2, q1 - math.pi / 2, q13 + math.pi / 2])
    np.testing.assert_allclose(m.radius, SCREEN_ARCS.radii)
    np.testing.assert_allclose(m.end_angle, m.start + m.sweep)
    # A figure's arcs: both about the base above link 1, radii per metre of reach.
    f = arm_drawing(x, print_scales(x), PRINT_ARCS).moments
    np.testing.assert_allclose(f.radius, np.array(PRINT_ARCS.radii) * arm_reach(P))
    assert f.start[0] == f.start[1]


def test_huge_moments_never_close_their_arc() -> None:
    x = quantities_at(Q, QD, (500.0, 0.0, -500.0), P)
    sweep = arm_drawing(x, screen_scales(P)).moments.sweep
    assert np.abs(sweep).max() == pytest.approx(1.9 * math.pi)


def test_com_vectors_start_at_the_coms() -> None:
    x = quantities_at(Q, QD, QDD, P)
    d = arm_drawing(x, screen_scales(P))
    np.testing.assert_allclose(d.velocities.tail, d.geo.com)
    np.testing.assert_allclose(d.velocities.vector * VELOCITY_SCALE, x.v_com)
    np.testing.assert_allclose(d.accelerations.tail, d.geo.com)
    np.testing.assert_allclose(d.accelerations.vector * ACCEL_SCALE, x.a_com)
    # The COM velocities by a finite difference of the drawn COMs along q̇.
    h = 1e-6
    ahead = arm_drawing(quantities_at(np.add(Q, h * np.array(QD)), QD, QDD, P), d.scales)
    behind = arm_drawing(quantities_at(np.subtract(Q, h * np.array(QD)), QD, QDD, P), d.scales)
    np.testing.assert_allclose((ahead.geo.com - behind.geo.com) / (2 * h),
                               d.velocities.value, atol=1e-8)


def test_layers_are_computed_only_when_drawn() -> None:
    x = quantities_at(Q, QD, QDD, P)
    d = arm_drawing(x, screen_scales(P))
    d.forces
    assert "forces" in vars(d) and "velocities" not in vars(d)
    assert "v_com" not in vars(x) and "Jv" not in vars(x)


def test_screen_scales_are_the_arms_and_print_scales_fit_the_figure() -> None:
    x = quantities_at(Q, QD, QDD, P)
    s = screen_scales(P)
    assert s == screen_scales(P) and s.force == arrow_scale(P) and s.moment == moment_scale(P)
    assert screen_scales(P, presentation=True).force == pytest.approx(0.7 * s.force)
    # The 3D view's scales do not follow the state; a figure's fit its own longest arrow.
    assert s == screen_scales(quantities_at((1.0, 0.2, 0.3), QD, QDD, P).params)
    p = print_scales(x)
    longest = float(np.max(np.linalg.norm(x.ne.f_world[:, :2], axis=1))) / p.force
    assert 0.4 * arm_reach(P) / 2.5 <= longest <= 0.4 * arm_reach(P) * (1 + 1e-12)
    assert float(np.abs(x.ne.tau_world[:, 2]).max()) / p.moment <= 3.0 + 1e-12


def test_doctests() -> None:
    import doctest

    import app.drawing
    import app.geometry

    assert doctest.testmod(app.drawing).failed == 0
    assert doctest.testmod(app.geometry).failed == 0


# --- any arm: the DH chain ----------------------------------------------------------------
PRESETS = Arm.presets()


def _random_pose(arm: Arm, rng: np.random.Generator) -> np.ndarray:
    """A pose in the arm's ranges: any angle for a revolute joint, in the stroke otherwise."""
    q = []
    for i, joint in enumerate(arm.joints):
        lo, hi = joint_range(arm, i) or (-math.pi, math.pi)
        q.append(rng.uniform(lo, hi))
    return np.array(q)


def _chain_quantities(name: str, seed: int = 0):
    arm = Arm.preset(name)
    rng = np.random.default_rng(seed)
    q = _random_pose(arm, rng)
    return arm, quantities_at(q, rng.uniform(-1, 1, arm.n), rng.uniform(-2, 2, arm.n), arm)


@pytest.mark.parametrize("name", PRESETS)
def test_chain_points_are_the_arms_frames_and_coms(name: str) -> None:
    arm, x = _chain_quantities(name)
    d = arm_drawing(x, screen_scales(arm))
    c = d.chain
    np.testing.assert_allclose(c.origins, arm.joint_positions(x.q), atol=1e-12)
    np.testing.assert_allclose(c.com, arm.com_positions(x.q), atol=1e-12)
    np.testing.assert_allclose(c.frames, arm.frame_transforms(x.q), atol=1e-12)
    for i, joint in enumerate(arm.joints):
        # Link i runs along z_{i-1} by d (+ q for a prismatic joint), then along x_i by a.
        d_i = joint.d + (x.q[i] if joint.type == "P" else 0.0)
        T0, T1 = c.frames[i], c.frames[i + 1]
        np.testing.assert_allclose(c.elbows[i], T0[:3, 3] + d_i * T0[:3, 2], atol=1e-12)
        np.testing.assert_allclose(c.origins[i + 1], c.elbows[i] + joint.a * T1[:3, 0],
                                   atol=1e-12)
        np.testing.assert_allclose(c.axes[i], T0[:3, 2], atol=1e-12)
    links = [p for p in c.parts if p.kind == "link"]
    assert len(c.parts) == 3 * arm.n and {p.link for p in links} == set(range(1, arm.n + 1))
    assert len(c.strokes) == arm.types.count("P")
    assert np.isfinite(c.points()).all()


@pytest.mark.parametrize("name", PRESETS)
def test_prismatic_joints_are_sleeves_with_their_stroke(name: str) -> None:
    arm, x = _chain_quantities(name, seed=3)
    c = arm_drawing(x, screen_scales(arm)).chain
    for i, lo, hi in c.strokes:
        joint, (q_lo, q_hi) = arm.joints[i - 1], joint_range(arm, i - 1)
        o, z = c.origins[i - 1], c.axes[i - 1]
        np.testing.assert_allclose(lo, o + (joint.d + q_lo) * z, atol=1e-12)
        np.testing.assert_allclose(hi, o + (joint.d + q_hi) * z, atol=1e-12)
        # The elbow is on the stroke; the sleeve ends at its near end, where f_i acts.
        s = float((c.elbows[i - 1] - lo) @ z)
        assert -1e-12 <= s <= q_hi - q_lo + 1e-12
        sleeve = next(p for p in c.parts if p.kind == "sleeve" and p.link == i - 1
                      and np.allclose(p.b, lo))
        np.testing.assert_allclose(np.cross(sleeve.b - sleeve.a, z), 0.0, atol=1e-12)
        np.testing.assert_allclose(c.joints[i - 1], lo, atol=1e-12)
        rod = next(p for p in c.parts if p.kind == "rod" and p.link == i)
        np.testing.assert_allclose(rod.b, c.elbows[i - 1], atol=1e-12)


@pytest.mark.parametrize("name", PRESETS)
def test_chain_arrows_are_the_newton_euler_forces_and_moments(name: str) -> None:
    arm, x = _chain_quantities(name, seed=5)
    d = arm_drawing(x, screen_scales(arm))
    ne = arm.newton_euler(x.q, x.qd, x.qdd)
    np.testing.assert_allclose(d.forces.vector * d.scales.force, ne.f_world, rtol=1e-9,
                               atol=1e-9)
    m = d.moment_arcs
    # Each arc carries its moment: value along a unit axis is τ_i, about o_{i-1}.
    np.testing.assert_allclose(m.value[:, None] * m.axis, ne.tau_world, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(m.axis, axis=1), 1.0)
    np.testing.assert_allclose(m.center, d.chain.origins[:-1])
    np.testing.assert_allclose(np.einsum("ij,ij->i", m.start, m.axis), 0.0, atol=1e-12)
    for i in range(arm.n):
        pts = m.points(i, 16)
        np.testing.assert_allclose(np.linalg.norm(pts - m.center[i], axis=1), m.radius[i])
        np.testing.assert_allclose((pts - m.center[i]) @ m.axis[i], 0.0, atol=1e-12)
        # Turning right-handed about the axis for a positive moment.
        if abs(m.sweep[i]) > 1e-3:
            turn = np.cross(pts[0] - m.center[i], pts[1] - m.center[i]) @ m.axis[i]
            assert np.sign(turn) == np.sign(m.sweep[i])
            np.testing.assert_allclose(m.end_tangent(i) @ m.axis[i], 0.0, atol=1e-12)
    for layer in (d.velocities, d.accelerations):
        np.testing.assert_allclose(layer.tail, x.com)
        assert np.isfinite(layer.tip).all()


def test_a_planar_arms_moments_are_about_z0_counter_clockwise() -> None:
    arm, x = _chain_quantities("planar-rrr", seed=2)
    m = arm_drawing(x, screen_scales(arm)).moment_arcs
    np.testing.assert_allclose(m.axis, np.tile([0.0, 0.0, 1.0], (3, 1)), atol=1e-12)
    np.testing.assert_allclose(m.value, x.ne.tau_world[:, 2], atol=1e-12)
    assert is_planar(arm) and not is_planar(Arm.preset("scara"))


@pytest.mark.parametrize("name", PRESETS)
def test_reach_covers_every_pose(name: str) -> None:
    arm = Arm.preset(name)
    rng = np.random.default_rng(11)
    q = np.array([_random_pose(arm, rng) for _ in range(400)])
    # ... and the corners of the ranges, where prismatic joints are out furthest.
    q = np.concatenate([q, workspace_grid(arm)])
    far = max(float(np.linalg.norm(arm.joint_positions(q), axis=-1).max()),
              float(np.linalg.norm(arm.com_positions(q), axis=-1).max()))
    reach = arm_reach(arm)
    assert far <= reach * (1 + 1e-12)
    assert np.linalg.norm(workspace_points(arm), axis=1).max() <= reach + 1e-9  # rounded
    if arm.rpr is not None:
        assert reach == arm_reach(arm.rpr) == pytest.approx(chain_reach(arm))


def workspace_grid(arm: Arm) -> np.ndarray:
    axes = [np.array(joint_range(arm, i) or (0.0, math.pi)) for i in range(arm.n)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, arm.n)


@pytest.mark.parametrize("name", PRESETS)
def test_scales_of_any_arm(name: str) -> None:
    arm, x = _chain_quantities(name, seed=7)
    s = screen_scales(arm)
    weight = sum(link.mass for link in arm.links) * max(np.linalg.norm(arm.gravity), 9.81)
    assert s.force == nice_ceil(weight / 0.3) or arm.rpr is not None
    p = print_scales(x)
    longest = float(np.max(np.linalg.norm(x.ne.f_world, axis=1))) / p.force
    assert longest <= 0.4 * arm_reach(arm) * (1 + 1e-12)
    if arm.rpr is not None:  # the seed's arm gives the seed's scales
        assert s == screen_scales(arm.rpr)


def test_the_seeds_drawing_has_its_chain_too_and_other_arms_no_seed_picture() -> None:
    x = quantities_at(Q, QD, QDD, P)
    d = arm_drawing(x, screen_scales(P))
    np.testing.assert_allclose(d.chain.origins[-1], d.geo.ee, atol=1e-12)
    arm, y = _chain_quantities("scara")
    other = arm_drawing(y, screen_scales(arm))
    assert not other.seed and d.seed
    with pytest.raises(ValueError, match="not the seed's RPR"):
        other.geo  # noqa: B018
    with pytest.raises(ValueError, match="not the seed's RPR"):
        other.moments  # noqa: B018


def test_a_huge_moment_sweeps_the_largest_arc_without_an_overflow_warning():
    import warnings

    from app.drawing import MAX_SWEEP, arc_sweep

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's overflow warning would fail the test
        sweep = arc_sweep(np.array([1e308, -1e308, 0.5, 0.0]), 1e-3)
        np.testing.assert_allclose(sweep, [MAX_SWEEP, -MAX_SWEEP, MAX_SWEEP, 0.0])
        # a quarter turn per scale, as the legend says
        assert arc_sweep(np.array([2.0]), 4.0)[0] == math.pi / 4
