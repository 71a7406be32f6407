"""app/geometry.py and the pure parts of app/scene.py: where the arm is drawn."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.drawing import arrow_scale, moment_scale
from app.geometry import (
    arc_points,
    arm_geometry,
    arm_reach,
    link_geometry,
    link_poses,
    nice_ceil,
    quat_from_matrix,
    quat_z_to,
    segment_pose,
)
from app.scene import default_camera
from rpr_core import RPRParams


def _rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = wxyz
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return R @ v


def test_geometry_matches_the_seed_figure_at_a_hand_computed_state():
    # q1 = 90°: the slider axis points up (+y0); q3 = −90°: link 3 points right again.
    p = RPRParams(l1=0.5, lc1=0.25, lc3=0.2, l3=0.4, q2_min=0.0, q2_max=0.4)
    g = arm_geometry([math.pi / 2, 0.1, -math.pi / 2], p)
    np.testing.assert_allclose(g.sleeve_end, [0.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.joint3, [0.0, 0.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.ee, [0.4, 0.6, 0.0], atol=1e-12)  # a_3 = l3 along x3
    np.testing.assert_allclose(g.com[0], [0.0, 0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.com[1], [0.0, 0.6, 0.0], atol=1e-12)  # COM 2 at joint 3
    np.testing.assert_allclose(g.com[2], [0.2, 0.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.stroke[0], [0.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.stroke[1], [0.0, 0.9, 0.0], atol=1e-12)
    # The arm at its longest: l1 + the longest stroke either way + l3.
    assert arm_reach(p) == pytest.approx(0.5 + 0.4 + 0.4)
    assert arm_reach(p.replace(q2_min=-0.6)) == pytest.approx(0.5 + 0.6 + 0.4)


def test_proportions_follow_the_parameters():
    q = [0.3, 0.05, 0.7]
    a = arm_geometry(q, RPRParams())
    b = arm_geometry(q, RPRParams(l1=0.8, l3=0.6, q2_min=-0.1, q2_max=0.6))
    assert np.linalg.norm(b.sleeve_end) == pytest.approx(0.8)
    assert np.linalg.norm(b.ee - b.joint3) == pytest.approx(0.6)
    assert np.linalg.norm(b.stroke[1] - b.stroke[0]) == pytest.approx(0.7)
    assert np.linalg.norm(a.stroke[1] - a.stroke[0]) == pytest.approx(0.4)
    # The rod stays inside the sleeve over the whole stroke.
    long_arm = RPRParams(l1=0.8, l3=0.6, q2_min=-0.1, q2_max=0.6)
    for q2 in (-0.1, 0.6):
        g = arm_geometry([0.3, q2, 0.7], long_arm)
        assert 0.0 <= float(np.dot(g.rod_start, g.u1)) <= 0.8


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 0.4), st.floats(-math.pi, math.pi))
def test_points_agree_with_the_dh_frames(q1, q2, q3):
    p = RPRParams()
    g = arm_geometry([q1, q2, q3], p)
    np.testing.assert_allclose(g.frames[1, :3, 3], g.joint3, atol=1e-12)  # frame 2 at joint 3
    np.testing.assert_allclose(g.frames[2, :3, 3], g.ee, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(g.u1), 1.0)
    # The slider axis is z1 of the DH table; link 3 runs along x3.
    np.testing.assert_allclose(g.frames[0, :3, 2], g.u1, atol=1e-12)
    np.testing.assert_allclose(g.frames[2, :3, 0], g.u13, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 0.6), st.floats(-math.pi, math.pi),
       st.floats(0.2, 1.5), st.floats(0.1, 1.0))
def test_the_kinematic_tree_puts_every_part_where_the_arm_is(q1, q2, q3, l1, l3):
    # The scene draws each part once in its link's frame and moves only the three frames;
    # composing those frames must give the points computed directly from the DH table.
    p = RPRParams(l1=l1, lc1=l1 / 2, l3=l3, lc3=l3 / 2, q2_max=0.6)
    g, local = arm_geometry([q1, q2, q3], p), link_geometry(p)
    world = []
    R, t = np.eye(3), np.zeros(3)
    for position, wxyz in link_poses([q1, q2, q3], p):  # parent → child
        t = t + R @ position
        R = R @ np.column_stack([_rotate(wxyz, e) for e in np.eye(3)])
        world.append((R, t))

    def at(link: int, point: np.ndarray) -> np.ndarray:
        R_, t_ = world[link]
        return R_ @ point + t_

    close = dict(atol=1e-12)
    np.testing.assert_allclose(at(0, local.sleeve[0]), g.base, **close)
    np.testing.assert_allclose(at(0, local.sleeve[1]), g.sleeve_end, **close)
    for k in range(2):
        np.testing.assert_allclose(at(0, local.stroke[k]), g.stroke[k], **close)
    np.testing.assert_allclose(at(1, local.rod[0]), g.rod_start, **close)
    np.testing.assert_allclose(at(1, local.rod[1]), g.joint3, **close)
    np.testing.assert_allclose(at(1, local.joint3), g.joint3, **close)
    np.testing.assert_allclose(at(2, local.bar3[0]), g.joint3, **close)
    np.testing.assert_allclose(at(2, local.bar3[1]), g.ee, **close)
    for i in range(3):
        np.testing.assert_allclose(at(i, local.com[i]), g.com[i], **close)
        np.testing.assert_allclose(at(i, local.dh_origin[i]), g.frames[i, :3, 3], **close)


@settings(max_examples=80, deadline=None)
@given(st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_quat_z_to_maps_z_onto_the_direction(d):
    d = np.array(d)
    q = quat_z_to(d)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(_rotate(q, np.array([0.0, 0.0, 1.0])), d / np.linalg.norm(d),
                               atol=1e-9)


def test_quat_z_to_antiparallel_and_zero():
    np.testing.assert_allclose(_rotate(quat_z_to([0, 0, -1]), np.array([0, 0, 1.0])),
                               [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(quat_z_to([0, 0, 0]), [1, 0, 0, 0])


@settings(max_examples=40, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 0.4), st.floats(-math.pi, math.pi))
def test_quat_from_matrix_round_trips(q1, q2, q3):
    T = arm_geometry([q1, q2, q3], RPRParams()).frames
    for i in range(3):
        R = T[i, :3, :3]
        q = quat_from_matrix(R)
        for axis in np.eye(3):
            np.testing.assert_allclose(_rotate(q, axis), R @ axis, atol=1e-9)


def test_segment_pose_spans_the_segment():
    a, b = np.array([0.1, 0.2, 0.0]), np.array([0.5, -0.1, 0.0])
    pos, wxyz, length = segment_pose(a, b)
    assert length == pytest.approx(0.5)
    np.testing.assert_allclose(pos, (a + b) / 2)
    half = _rotate(wxyz, np.array([0.0, 0.0, length / 2]))
    np.testing.assert_allclose(pos + half, b, atol=1e-12)
    np.testing.assert_allclose(pos - half, a, atol=1e-12)


def test_scales_are_round_numbers_that_grow_with_the_arm():
    assert nice_ceil(147.0) == 200.0
    assert nice_ceil(200.0) == 200.0
    assert nice_ceil(0.0031) == 0.005
    assert nice_ceil(-1.0) == 1.0
    light, heavy = RPRParams(), RPRParams(m1=20.0, m2=15.0, m3=10.0)
    assert arrow_scale(heavy) > arrow_scale(light)
    # The default arm's weight is drawn between 0.15 m and 0.3 m long.
    w = (light.m1 + light.m2 + light.m3) * light.g
    assert 0.15 <= w / arrow_scale(light) <= 0.3
    assert arrow_scale(RPRParams(g=0.0)) == arrow_scale(light)  # scale kept without gravity
    assert moment_scale(heavy) > moment_scale(light)


def test_arc_points_lie_on_the_circle():
    pts = arc_points([0.2, 0.1, 0.05], 0.3, 0.5, -1.0, n=10)
    assert pts.shape == (10, 3)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 0.2, pts[:, 1] - 0.1), 0.3)
    np.testing.assert_allclose(pts[:, 2], 0.05)
    ang = np.arctan2(pts[[0, -1], 1] - 0.1, pts[[0, -1], 0] - 0.2)
    np.testing.assert_allclose(ang, [0.5, -0.5])


def test_default_camera_is_face_on_like_the_book():
    cam = default_camera(RPRParams())
    assert cam.up == (0.0, 1.0, 0.0)  # y0 up
    assert cam.position[2] > 0 and cam.look_at[2] == 0.0  # looking down −z0: z0 toward viewer
    assert cam.position[:2] == cam.look_at[:2]  # face-on, not oblique
    far = default_camera(RPRParams(l1=1.0, l3=1.0))
    assert far.position[2] > cam.position[2]  # a bigger arm is seen from farther away


def test_grid_lines_cover_the_square_with_sections_every_fifth_line():
    from app.scene import _grid_segments

    cells, sections = _grid_segments(half=1.0, cell=0.1, every=5, z=-0.08)
    # 21 positions per direction: x = -1.0 ... 1.0; every 5th (5 of them) is a section line.
    assert sections.shape == (2 * 5, 2, 3) and cells.shape == (2 * 16, 2, 3)
    allpts = np.concatenate([cells, sections]).reshape(-1, 3)
    np.testing.assert_allclose(allpts[:, 2], -0.08)
    assert allpts[:, :2].min() == pytest.approx(-1.0) and allpts[:, :2].max() == pytest.approx(1.0)
    xs = sorted({round(float(s[0, 0]), 6) for s in sections if s[0, 0] == s[1, 0]})
    assert xs == [-1.0, -0.5, 0.0, 0.5, 1.0]


@settings(max_examples=25, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(0.0, 0.4), st.floats(-3.0, 3.0))
def test_frame_arrows_point_along_the_dh_axes(q1, q2, q3):
    # Independent route: the DH table's transforms multiplied out by rpr_core, not arm_geometry.
    from app.scene import DH_LENGTH, _frame_arrows
    from rpr_core import dh_table, dh_transform

    p = RPRParams()
    T = np.eye(4)
    frames = []
    for row in np.asarray(dh_table(np.array([q1, q2, q3]), p)):
        T = T @ np.asarray(dh_transform(*row))
        frames.append(T.copy())
    arrows = _frame_arrows(np.array(frames), DH_LENGTH)
    assert arrows.shape == (9, 2, 3)
    for i, F in enumerate(frames):
        for k in range(3):
            start, tip = arrows[3 * i + k].astype(float)
            np.testing.assert_allclose(start, F[:3, 3], atol=1e-6)
            np.testing.assert_allclose((tip - start) / DH_LENGTH, F[:3, k], atol=1e-5)


@settings(max_examples=200, deadline=None)
@given(st.floats(1e-6, 1e6), st.floats(0.01, 10.0))
def test_nice_ceil_is_the_smallest_round_fit(largest: float, length: float) -> None:
    s = nice_ceil(largest / length)
    assert largest / s <= length * (1 + 1e-9)
    k = math.floor(math.log10(s) + 1e-12)
    mantissa = round(s / 10.0**k, 9)
    assert mantissa in (1.0, 2.0, 5.0)
    smaller = {1.0: 0.5, 2.0: 1.0, 5.0: 2.0}[mantissa] * 10.0**k
    assert largest / smaller > length * (1 - 1e-9)
