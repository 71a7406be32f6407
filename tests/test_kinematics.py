"""rpr_core.kinematics: DH table and transforms (eq. 26), COM positions, Jacobians (eqs. 1-2)."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest
from hypothesis import given
from seed_equations import numeric
from strategies import arms, positions, random_batch, vectors

from rpr_core import (
    RPRParams,
    angular_jacobians,
    com_positions,
    dh_table,
    dh_transform,
    end_effector_position,
    frame_transforms,
    joint_positions,
    kinematics,
    linear_jacobians,
)

P0 = RPRParams()


def close(a, b, rtol=1e-12):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.abs(a - b).max() <= rtol * (1.0 + np.abs(b).max())


def test_dh_table_is_the_seeds():
    q = np.array([0.3, 0.1, -0.2])
    half = math.pi / 2
    expected = [[0.0, half, 0.0, half + 0.3],
                [0.0, -half, P0.l1 + 0.1, 0.0],
                [P0.l3, 0.0, 0.0, -half - 0.2]]
    assert close(dh_table(q, P0), expected)


def test_dh_transform_is_rotz_transz_transx_rotx():
    a, alpha, d, theta = 0.7, 0.4, -0.3, 1.1

    def rot_z(t):
        return np.array([[math.cos(t), -math.sin(t), 0, 0], [math.sin(t), math.cos(t), 0, 0],
                         [0, 0, 1, 0], [0, 0, 0, 1]])

    def rot_x(t):
        return np.array([[1, 0, 0, 0], [0, math.cos(t), -math.sin(t), 0],
                         [0, math.sin(t), math.cos(t), 0], [0, 0, 0, 1]])

    def trans(x, y, z):
        T = np.eye(4)
        T[:3, 3] = (x, y, z)
        return T

    expected = rot_z(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)
    assert close(dh_transform(a, alpha, d, theta), expected)


@given(arms(), positions())
def test_rotations_are_eq_26(p, q):
    T = frame_transforms(q, p)
    R01, R12, R23 = (numeric(k, p, q) for k in ("R_0_1", "R_1_2", "R_2_3"))
    assert close(T[0, :3, :3], R01)
    assert close(T[1, :3, :3], R01 @ R12)
    assert close(T[2, :3, :3], R01 @ R12 @ R23)
    for i in range(3):  # proper rotations
        assert close(T[i, :3, :3] @ T[i, :3, :3].T, np.eye(3))
        assert np.linalg.det(T[i, :3, :3]) == pytest.approx(1.0)


@given(arms(), positions())
def test_positions_follow_the_seed_geometry(p, q):
    """README geometry: COM1 at lc1 (c1, s1); COM2 and joint 3 at (l1+q2)(c1, s1); COM3 further
    by lc3 (c13, s13); the end effector (frame 3) at l3 along link 3 from joint 3."""
    u1 = np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
    u13 = np.array([math.cos(q[0] + q[2]), math.sin(q[0] + q[2]), 0.0])
    d = p.l1 + q[1]
    assert close(com_positions(q, p), [p.lc1 * u1, d * u1, d * u1 + p.lc3 * u13])
    assert close(joint_positions(q, p), [np.zeros(3), d * u1, d * u1 + p.l3 * u13])
    assert close(end_effector_position(q, p), d * u1 + p.l3 * u13)


@given(arms(), positions())
def test_jacobians_are_eqs_1_2(p, q):
    Jv, Jw = linear_jacobians(q, p), angular_jacobians(q, p)
    for i in range(3):
        assert close(Jv[i], numeric(f"J_v{i + 1}", p, q))
        assert close(Jw[i], numeric(f"J_w{i + 1}", p, q))


@given(arms(), positions(), vectors(2.0))
def test_linear_jacobians_by_differences_of_com_positions(p, q, qd):
    h = 1e-6
    v = (com_positions(q + h * qd, p) - com_positions(q - h * qd, p)) / (2 * h)
    assert np.abs(np.einsum("iab,b->ia", linear_jacobians(q, p), qd) - v).max() <= 1e-7 * (
        1 + np.abs(v).max())


@given(arms(), positions(), vectors(2.0))
def test_angular_jacobians_by_differences_of_rotations(p, q, qd):
    """ω_i = J_ωi q̇ from Ṙ Rᵀ of each link's frame (frames 1, 2 rotate with link 1 and 2)."""
    h = 1e-6
    R = lambda x: frame_transforms(x, p)[:, :3, :3]  # noqa: E731
    W = np.einsum("iab,icb->iac", (R(q + h * qd) - R(q - h * qd)) / (2 * h), R(q))
    omega = np.stack([W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]],
                     axis=-1) / 2
    assert close(np.einsum("iab,b->ia", angular_jacobians(q, p), qd), omega, rtol=1e-7)


FUNCS = [dh_table, frame_transforms, com_positions, joint_positions, end_effector_position,
         linear_jacobians, angular_jacobians]


@pytest.mark.parametrize("f", FUNCS, ids=[f.__name__ for f in FUNCS])
@pytest.mark.parametrize("shape", [(5,), (2, 5)])
def test_batches_equal_a_loop(f, shape):
    q, _, _ = random_batch(np.random.default_rng(11), shape)
    out = f(q, P0)
    for idx in np.ndindex(*shape):
        single = f(q[idx], P0)
        assert out[idx].shape == single.shape
        np.testing.assert_allclose(out[idx], single, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("f", FUNCS, ids=[f.__name__ for f in FUNCS])
@pytest.mark.parametrize("bad, message", [(np.zeros(2), "must have shape"),
                                          (np.zeros((2, 4)), "must have shape"),
                                          ("abc", "must be an array of numbers"),
                                          ([0.0, np.nan, 0.0], "must be finite"),
                                          ([np.inf, 0.0, 0.0], "must be finite")])
def test_bad_positions_name_the_argument(f, bad, message):
    with pytest.raises(ValueError, match=f"^q {message}"):
        f(bad, P0)


def test_doctests():
    result = doctest.testmod(kinematics)
    assert result.attempted > 0 and result.failed == 0
