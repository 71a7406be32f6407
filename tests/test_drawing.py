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
from app.geometry import arm_reach
from rpr_core import RPRParams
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
