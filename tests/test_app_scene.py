"""The pure parts of app/scene.py: framing the camera for the free part of the view, the
viewport report, and the batched meshes' unit shapes (app/geometry.py)."""

from __future__ import annotations

import html
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.geometry import arm_geometry, unit_cone, unit_cylinder
from app.scene import (
    ARC0,
    ARROW_SLOTS,
    ARROWS,
    FILL,
    MOBILE_MAX_WIDTH,
    N_ARROWS,
    N_TUBES,
    PANEL_MARGIN,
    PANEL_WIDTH,
    PRESENTATION_PANEL_WIDTH,
    SHAFT0,
    STROKE0,
    content_box,
    default_camera,
    free_view,
    parse_view_report,
    project,
)
from app.style import ARM_LINK_COLOR_NAMES
from rpr_core import Arm, RPRParams

SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")

# (width, height) [CSS px] of the devices of tests/browser/test_devices.py
DEVICES = {"iPhone 13": (390, 664), "iPhone 13 landscape": (750, 342),
           "iPad (gen 7)": (810, 1080), "laptop": (1366, 768), "projector": (1920, 1080)}


def _fractions(w: float, h: float, presentation: bool = False
               ) -> tuple[float, float, float, float]:
    f = free_view(w, h, presentation=presentation)
    return (f[0] / w, f[1] / h, f[2] / w, f[3] / h)


def test_free_view_follows_vipers_layout():
    from app.legend import LEGEND_PX, PRESENTATION_LEGEND_PX, ROWS_KEPT, legend_band

    # The legend's band at the bottom: its rows, and room around them.
    band = legend_band(presentation=False)
    assert ROWS_KEPT * LEGEND_PX * 1.2 < band < ROWS_KEPT * LEGEND_PX * 1.5 + 30
    assert legend_band(presentation=True) > ROWS_KEPT * PRESENTATION_LEGEND_PX
    # Phone: the bottom sheet spans the width and takes at most 60 % of the height; the legend
    # sits on its top edge.
    assert free_view(390, 664) == (0.0, 0.0, 390.0, pytest.approx(
        664 * 0.4 - legend_band(presentation=False, sheet=True)))
    assert free_view(390, 664, presentation=True) == free_view(390, 664)  # no projector
    assert free_view(MOBILE_MAX_WIDTH, 700)[2] == MOBILE_MAX_WIDTH
    # Elsewhere the panel floats at the right, full height; wider in presentation mode.
    left, top, right, bottom = free_view(1366, 768)
    assert (left, top, bottom) == (0.0, 0.0, 768.0 - band)
    assert right == 1366 - PANEL_MARGIN - PANEL_WIDTH - 10
    assert free_view(1920, 1080, presentation=True)[2] == pytest.approx(
        1920 - PANEL_MARGIN - PRESENTATION_PANEL_WIDTH - 10)
    assert free_view(600, 800)[2] >= 0.3 * 600  # never nothing


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("presentation", [False, True])
def test_the_framed_content_fills_the_free_view(device, presentation):
    w, h = DEVICES[device]
    p = RPRParams()
    fr = _fractions(w, h, presentation)
    cam = default_camera(p, w / h, fr)
    assert cam.up == (0.0, 1.0, 0.0) and cam.position[:2] == cam.look_at[:2]  # face-on
    x0, y0, x1, y1 = content_box(p)
    corners = np.array([[x0, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0], [x1, y0, 0.0]])
    uv = project(cam, corners, w / h)
    # Inside the free part, centred in it, filling FILL of it one way or the other.
    assert (uv[:, 0] >= fr[0] - 1e-9).all() and (uv[:, 0] <= fr[2] + 1e-9).all()
    assert (uv[:, 1] >= fr[1] - 1e-9).all() and (uv[:, 1] <= fr[3] + 1e-9).all()
    np.testing.assert_allclose(uv.mean(axis=0), [(fr[0] + fr[2]) / 2, (fr[1] + fr[3]) / 2],
                               atol=1e-9)
    span = uv.max(axis=0) - uv.min(axis=0)
    share = span / [fr[2] - fr[0], fr[3] - fr[1]]
    assert max(share) == pytest.approx(FILL)
    # The arm at rest (q = 0, as in the book) spans more than a third of the free width.
    g = arm_geometry((0.0, 0.0, 0.0), p)
    arm = project(cam, np.array([g.base, g.ee]), w / h)
    assert (arm[1, 0] - arm[0, 0]) / (fr[2] - fr[0]) > 0.4
    assert abs(arm[1, 1] - arm[0, 1]) < 1e-9  # x0 to the right, level


def test_projection_agrees_with_the_field_of_view():
    # Independent route: a point at the edge of the 75° vertical field of view, by hand.
    from rpr_core.lab_state import Camera

    cam = Camera(position=(1.0, 2.0, 3.0), look_at=(1.0, 2.0, 0.0))
    top = 3.0 * math.tan(math.radians(37.5))
    uv = project(cam, np.array([[1.0, 2.0 + top, 0.0], [1.0 + top * 1.5, 2.0, 0.0]]), 1.5)
    np.testing.assert_allclose(uv, [[0.5, 0.0], [1.0, 0.5]], atol=1e-12)


def test_default_camera_without_a_view_assumes_a_laptop():
    assert default_camera(RPRParams()) == default_camera(
        RPRParams(), 1366 / 768, _fractions(1366, 768))


@settings(max_examples=30, deadline=None)
@given(st.floats(0.2, 2.0), st.floats(0.2, 2.0), st.floats(0.05, 1.0))
def test_bigger_arms_are_seen_from_farther_away(l1, l3, stroke):
    small = default_camera(RPRParams(l1=l1, l3=l3, q2_max=stroke))
    big = default_camera(RPRParams(l1=2 * l1, l3=2 * l3, q2_max=2 * stroke))
    assert big.position[2] == pytest.approx(2 * small.position[2])


@pytest.mark.parametrize("text, size", [
    ("390 664", (390, 664)), (" 1920  1080 ", (1920, 1080)),
    ("", None), ("390", None), ("390 664 1", None), ("-390 664", None), ("3.5 664", None),
    ("99 664", None), ("390 200000", None), ("1e3 500", None), ("<b>1</b> 2", None),
    ("٣٩٠ 664", None),  # other digits than 0-9
])
def test_view_report_takes_two_sane_sizes_only(text, size):
    assert parse_view_report(text) == size


def test_instance_slots_do_not_overlap():
    slots = sorted((s.start, s.stop) for s in ARROW_SLOTS.values())
    assert slots[0][0] == 0 and slots[-1][1] == N_ARROWS
    assert all(a[1] == b[0] for a, b in zip(slots, slots[1:]))
    assert SHAFT0 + N_ARROWS == STROKE0 and STROKE0 + 5 == ARC0 < N_TUBES


@pytest.mark.parametrize("shape", [unit_cylinder, unit_cone])
def test_unit_shapes_are_closed_and_face_outward(shape):
    v, f = shape()
    assert v.dtype == np.float32 and f.dtype == np.uint32 and f.max() < len(v)
    a, b, c = (v[f[:, k]].astype(float) for k in range(3))
    normal = np.cross(b - a, c - a)
    centre = np.array([0.0, 0.0, 0.5])
    assert ((normal * ((a + b + c) / 3 - centre)).sum(axis=1) > 0).all()
    # Closed: every edge is used in both directions (vertices taken by position: the
    # cylinder's caps have rings of their own, for flat shading).
    key = [tuple(np.round(p, 5)) for p in v.astype(float)]
    edges = {(key[x], key[y]) for tri in f for x, y in zip(tri, np.roll(tri, -1))}
    assert all((y, x) in edges for x, y in edges)
    # Radius 1 about the z axis, from z = 0 to 1 along it.
    assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(1.0, abs=1e-6)
    assert v[:, 2].min() == 0.0 and v[:, 2].max() == 1.0


def _z_axis(wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


@pytest.mark.parametrize("presentation", [False, True])
def test_arrows_are_a_shaft_and_a_head_from_tail_to_tip(presentation):
    from app.scene import ARROWS, HIDDEN_AT, PRESENTATION_ARROWS, ArmScene, _Batch

    sc = object.__new__(ArmScene)  # only the instance arrays, no browser
    sc._tube, sc._cone, sc._presentation = _Batch(N_TUBES), _Batch(N_ARROWS), presentation
    pts = np.array([[[0.1, 0.2, 0.0], [0.4, 0.6, 0.0]],  # 0.5 m long
                    [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0]],  # nothing to show
                    [[0.0, 0.0, 0.0], [0.0, 0.01, 0.0]]])  # shorter than a head
    sc._arrows("force", pts)
    (shaft_r, head_r, head_len), _ = ARROWS["force"]
    k = PRESENTATION_ARROWS if presentation else 1.0
    i = ARROW_SLOTS["force"].start
    d = np.array([0.6, 0.8, 0.0])
    shaft, head = SHAFT0 + i, i
    np.testing.assert_allclose(sc._tube.positions[shaft], pts[0, 0], atol=1e-6)
    np.testing.assert_allclose(_z_axis(sc._tube.wxyzs[shaft]), d, atol=1e-6)
    np.testing.assert_allclose(sc._tube.scales[shaft], [shaft_r * k, shaft_r * k,
                                                       0.5 - head_len * k], atol=1e-6)
    tip = sc._cone.positions[head] + _z_axis(sc._cone.wxyzs[head]) * sc._cone.scales[head][2]
    np.testing.assert_allclose(tip, pts[0, 1], atol=1e-6)
    np.testing.assert_allclose(sc._cone.scales[head][:2], [head_r * k] * 2, atol=1e-6)
    # A zero arrow is hidden beyond the far plane; a short one is all head.
    for batch, j in ((sc._tube, SHAFT0 + i + 1), (sc._cone, i + 1), (sc._tube, SHAFT0 + i + 2)):
        np.testing.assert_allclose(batch.positions[j], HIDDEN_AT)
        assert batch.scales[j].max() < 1e-5
    np.testing.assert_allclose(sc._cone.scales[i + 2][2], 0.01, atol=1e-6)
    sc._arrows("force", None)  # the layer switched off
    assert (sc._cone.positions[ARROW_SLOTS["force"]] == HIDDEN_AT).all()


class _Handle:
    """A scene node or GUI element of the fake client: keeps what is assigned to it."""

    def __init__(self, **props: object) -> None:
        self.visible = True  # viser's default
        self.__dict__.update(props)

    def on_update(self, callback: object) -> None:
        pass

    def remove(self) -> None:
        self.removed = True


class _Nodes:
    """``client.scene`` / ``client.gui``: every ``add_*`` gives a handle, keyed by its name."""

    def __init__(self) -> None:
        self.added: dict[str, _Handle] = {}

    def __getattr__(self, name: str):
        def add(path: str = name, *args: object, **props: object) -> _Handle:
            if name == "add_label" and args:  # viser: add_label(name, text, ...)
                props.setdefault("text", args[0])
            self.added[path] = _Handle(**props)
            return self.added[path]

        return add


class _Client:
    def __init__(self) -> None:
        import contextlib

        self.scene, self.gui = _Nodes(), _Nodes()
        self.camera = _Handle(aspect=1.6, position=(0.0, 0.0, 3.0))
        self.atomic = contextlib.nullcontext


def test_the_scene_draws_the_drawing_models_forces_and_legend():
    """ArmScene, built from a client and callbacks only (no session), shows the Newton-Euler
    forces of app.drawing: each force arrow runs from its joint to the drawing's tip."""
    from app.drawing import arm_drawing, screen_scales
    from app.scene import Z_FRONT, ArmScene
    from app.snapshot import SimInfo, compute_snapshot
    from rpr_core.lab_state import LabState

    class _History:
        def __len__(self) -> int:
            return 0

        def end_effector(self, last: int) -> np.ndarray:
            return np.zeros((0, 3))

    state = LabState(q=(0.5, 0.2, -0.4), qd=(0.3, 0.1, -0.2), qdd=(0.2, 0.0, 0.1))
    refreshed: list[bool] = []
    client = _Client()
    history = _History()
    sc = ArmScene(client, state=lambda: state, refresh=lambda: refreshed.append(True),
                  shown_history=lambda: history, own_history=lambda: history)
    assert refreshed  # the theme asked for a display update
    snap = compute_snapshot(state, SimInfo())
    sc.update(snap, frozenset())
    d = arm_drawing(snap, screen_scales(state.params))
    front = np.array([0.0, 0.0, Z_FRONT])
    for j, i in enumerate(range(ARROW_SLOTS["force"].start, ARROW_SLOTS["force"].stop)):
        np.testing.assert_allclose(sc.tubes.batched_positions[SHAFT0 + i],
                                   d.forces.tail[j] + front, atol=1e-6)
        tip = (sc.cones.batched_positions[i]
               + _z_axis(sc.cones.batched_wxyzs[i]) * sc.cones.batched_scales[i][2])
        np.testing.assert_allclose(tip, d.forces.tip[j] + front, atol=1e-5)
        mag = float(np.linalg.norm(snap.ne.f_world[j]))
        assert sc.force_labels[j].text.endswith(f" {mag:.3g} N")
    texts = [text for text, _ in sc.legend_lines]
    assert f"forces f (red): 1 m of arrow = {d.scales.force:g} N" in texts
    assert html.escape(texts[1]) in sc.legend.content  # the page's legend shows the lines


def test_the_open_tube_is_a_prism_that_faces_outward():
    from app.scene import unit_tube

    for sides in (3, 6, 9):
        v, f = unit_tube(sides)
        assert v.dtype == np.float32 and f.dtype == np.uint32 and f.max() < len(v)
        assert v.shape == (2 * sides, 3) and f.shape == (2 * sides, 3)
        np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 1.0, atol=1e-6)
        assert sorted(set(v[:, 2].tolist())) == [0.0, 1.0]
        a, b, c = (v[f[:, k]].astype(float) for k in range(3))
        normal = np.cross(b - a, c - a)
        centroid = (a + b + c) / 3
        radial = centroid * np.array([1.0, 1.0, 0.0])
        assert ((normal * radial).sum(axis=1) > 0).all()
        # Its side is covered: the triangles' area is that of the prism's side.
        area = 0.5 * np.linalg.norm(normal, axis=1).sum()
        assert area == pytest.approx(sides * 2 * math.sin(math.pi / sides))


@pytest.mark.parametrize("degrees, n", [(0.0, 1), (5.0, 1), (12.0, 1), (12.1, 2), (35.0, 3),
                                        (-35.0, 3), (119.9, 10), (340.0, 10)])
def test_a_moment_arc_gets_a_segment_per_step_of_its_sweep(degrees, n):
    from app.scene import arc_segments

    assert arc_segments(math.radians(degrees)) == n


def _scene_at(state):
    from app.scene import ArmScene
    from app.snapshot import SimInfo, compute_snapshot

    class _History:
        def __len__(self) -> int:
            return 0

        def end_effector(self, last: int) -> np.ndarray:
            return np.zeros((0, 3))

    history = _History()
    sc = ArmScene(_Client(), state=lambda: state, refresh=lambda: None,
                  shown_history=lambda: history, own_history=lambda: history)
    snap = compute_snapshot(state, SimInfo())
    sc.update(snap, frozenset())
    return sc, snap


@pytest.mark.parametrize("q", [(0.5, 0.2, -0.4), (1.5, 0.0, 2.5), (-2.0, 0.3, 0.1)])
def test_moment_arcs_are_closed_tubes_of_as_many_segments_as_they_need(q):
    """Each arc's segments follow its circle; at every bend the outer edges of the two open
    tubes meet (no notch); the slots it does not need are hidden."""
    from app.drawing import arm_drawing, screen_scales
    from app.scene import ARC_RADIUS, ARC_SEGMENTS, HIDDEN_AT, Z_FRONT, arc_segments
    from rpr_core.lab_state import LabState

    state = LabState(q=q, qd=(0.3, -0.5, 0.8), qdd=(2.0, 0.0, -3.0))
    sc, snap = _scene_at(state)
    m = arm_drawing(snap, screen_scales(state.params)).moments
    t = sc._tube
    for i in range(3):
        n = arc_segments(float(m.sweep[i]))
        slots = range(ARC0 + i * ARC_SEGMENTS, ARC0 + (i + 1) * ARC_SEGMENTS)
        shown = [j for j in slots if not np.allclose(t.positions[j], HIDDEN_AT)]
        assert shown == list(slots)[:n]
        axes = [_z_axis(t.wxyzs[j]) for j in shown]
        centre = m.center[i] + np.array([0.0, 0.0, Z_FRONT])
        for j, d in zip(shown, axes):
            np.testing.assert_allclose(t.scales[j][:2], ARC_RADIUS, rtol=1e-6)
            mid = t.positions[j] + d * t.scales[j][2] / 2  # a chord's midpoint: inside
            assert np.linalg.norm(mid - centre) <= m.radius[i] + 1e-6
        for (j1, d1), (j2, d2) in zip(zip(shown, axes), zip(shown[1:], axes[1:])):
            end = t.positions[j1] + d1 * t.scales[j1][2]
            out = np.cross(d1, [0.0, 0.0, 1.0]) * np.sign(m.sweep[i])  # away from the centre
            joint = (end + t.positions[j2]) / 2
            bisector = (d1 + d2) / np.linalg.norm(d1 + d2)
            edge_end = end + ARC_RADIUS * out
            assert (edge_end - joint) @ bisector >= -1e-7


def test_hidden_layers_leave_their_labels_without_text():
    from rpr_core.lab_state import LabState

    hidden = {"show_forces": False, "show_moments": False, "show_frames": False,
              "show_gravity": False}
    sc, _ = _scene_at(LabState(q=(0.5, 0.2, -0.4), view=hidden))
    for lab in sc.force_labels + sc.moment_labels + sc.dh_labels + [sc.gravity_label]:
        assert lab.visible is False and lab.text == ""
    sc, _ = _scene_at(LabState(q=(0.5, 0.2, -0.4)))
    assert [lab.text for lab in sc.dh_labels] == ["1", "2", "3"]
    assert all(lab.visible and lab.text for lab in sc.force_labels + sc.moment_labels)
def test_the_graph_paper_is_shown_only_when_asked_for_on_any_arm():
    """The graph paper (50 cm hairlines behind the plane) is off by default and follows
    ``show_grid``, for the seed's arm and for any other."""
    from app.scene import GRID_HALF
    from rpr_core.lab_state import LabState

    sc, _ = _scene_at(LabState())
    assert sc.grid.visible is False
    assert not any("graph paper" in text for text, _ in sc.legend_lines)
    for arm in (None, Arm.preset("scara")):
        state = LabState(view={"show_grid": True}) if arm is None else LabState(
            arm=arm, view={"show_grid": True})
        sc, _ = _scene_at(state)
        assert sc.grid.visible is True
        pts = np.asarray(sc.grid.points)
        assert np.abs(pts[..., :2]).max() == pytest.approx(GRID_HALF)
        assert len(pts) == 2 * (2 * round(GRID_HALF / 0.5) + 1)  # 50 cm squares
        assert sc.legend_lines[-1] == ("graph paper: 50 cm squares", ())


class _NoHistory:
    def __len__(self) -> int:
        return 0

    def end_effector(self, last: int) -> np.ndarray:
        return np.zeros((0, 3))


def _moving(arm):
    """A state of ``arm`` off its home pose, moving."""
    from app.geometry import joint_range
    from rpr_core.lab_state import LabState

    q = [0.7 if j.type == "R" else 0.5 * sum(joint_range(arm, i))
         for i, j in enumerate(arm.joints)]
    return LabState(arm=arm).replace(q=tuple(q), qd=tuple([0.5] * arm.n),
                                     qdd=tuple([-0.8] * arm.n),
                                     view={"show_velocities": True, "show_accelerations": True,
                                           "show_trace": True})


def _scene(holder):
    from app.scene import ArmScene

    client, history = _Client(), _NoHistory()
    sc = ArmScene(client, state=lambda: holder[0], refresh=lambda: None,
                  shown_history=lambda: history, own_history=lambda: history)
    return client, sc


@pytest.mark.parametrize("name", Arm.presets())
def test_the_scene_draws_any_arm_from_the_drawing_model(name):
    """Every preset updates the scene: its own layer for an arm other than the seed's, whose
    force arrows run from the drawing's joints to its tips, with one label per link."""
    from app.drawing import arm_drawing, screen_scales
    from app.geometry import view_basis
    from app.snapshot import compute_snapshot

    arm = Arm.preset(name)
    holder = [_moving(arm)]
    client, sc = _scene(holder)
    snap = compute_snapshot(holder[0])
    sc.update(snap, frozenset())
    if arm.rpr is not None:
        assert sc._chain is None and "/chain/cylinders" not in client.scene.added
        return
    layer = sc._chain
    assert layer is not None and layer.arm == arm
    d = arm_drawing(snap, screen_scales(arm))
    positions = layer.cylinders.batched_positions
    assert np.isfinite(positions).all() and np.isfinite(layer.cones.batched_scales).all()
    front = layer.front(view_basis(arm)[2])
    for j, i in enumerate(range(layer.slots["force"].start, layer.slots["force"].stop)):
        head = ARROWS["force"][0][2]
        if np.linalg.norm(d.forces.vector[j]) > head:  # else the head alone, from the tail
            np.testing.assert_allclose(positions[layer.shaft0 + i], d.forces.tail[j] + front,
                                       atol=1e-6)
        tip = (layer.cones.batched_positions[i]
               + _z_axis(layer.cones.batched_wxyzs[i]) * layer.cones.batched_scales[i][2])
        np.testing.assert_allclose(tip, d.forces.tip[j] + front, atol=1e-5)
        mag = float(np.linalg.norm(snap.ne.f_world[j]))
        assert layer.force_labels[j].text == f"f{j + 1}".translate(SUB) + f" {mag:.3g} N"
    # Each link's part runs between the drawing's points.
    for k, part in enumerate(d.chain.parts):
        if np.linalg.norm(part.b - part.a) > 1e-9:
            np.testing.assert_allclose(positions[layer.part0 + k], part.a, atol=1e-6)
    assert len(layer.moment_labels) == len(layer.com_labels) == arm.n
    assert len(layer.stroke_labels) == arm.types.count("P")
    assert sc.legend_lines[0][0] == ("links: " + ", ".join(
        f"{i + 1} {c}" for i, c in enumerate(ARM_LINK_COLOR_NAMES[:arm.n])))
    # The seed's own parts are out of sight meanwhile.
    assert (sc.cylinders.batched_scales <= 1e-5).all()
    assert not any(lab.visible for lab in sc.force_labels)


def test_switching_arms_rebuilds_the_layer_and_the_seed_comes_back_as_it_was():
    from app.snapshot import compute_snapshot
    from rpr_core.lab_state import LabState

    holder = [LabState(q=(0.5, 0.2, -0.4), qd=(0.3, 0.1, -0.2))]
    client, sc = _scene(holder)
    sc.update(compute_snapshot(holder[0]), frozenset())
    seed_positions = np.array(sc.cylinders.batched_positions)
    seed_text = [lab.text for lab in sc.force_labels]
    layers = []
    for name in ("scara", "planar-rr", "cylindrical-rpp"):
        holder[0] = _moving(Arm.preset(name))
        sc.update(compute_snapshot(holder[0]), frozenset())
        layers.append(sc._chain)
    assert all(getattr(layer.cylinders, "removed", False) for layer in layers[:-1])
    holder[0] = LabState(q=(0.5, 0.2, -0.4), qd=(0.3, 0.1, -0.2))
    sc.update(compute_snapshot(holder[0]), frozenset())
    assert sc._chain is None and getattr(layers[-1].cylinders, "removed", False)
    np.testing.assert_array_equal(sc.cylinders.batched_positions, seed_positions)
    assert [lab.text for lab in sc.force_labels] == seed_text
    assert all(lab.visible for lab in sc.force_labels + sc.com_labels)


@pytest.mark.parametrize("name", ["planar-rr", "cylindrical-rpp", "scara", "cartesian-ppp"])
@pytest.mark.parametrize("device", DEVICES)
def test_the_camera_frames_every_pose_of_any_arm(name, device):
    """Another arm's default view holds its whole workspace (every frame origin and COM over
    the joints' ranges) in the free part of the view, filling FILL of it one way."""
    from app.geometry import view_basis, workspace_points

    arm = Arm.preset(name)
    w, h = DEVICES[device]
    fr = _fractions(w, h)
    cam = default_camera(arm, w / h, fr)
    pts = workspace_points(arm)
    uv = project(cam, pts, w / h)
    assert (uv[:, 0] >= fr[0] - 1e-6).all() and (uv[:, 0] <= fr[2] + 1e-6).all()
    assert (uv[:, 1] >= fr[1] - 1e-6).all() and (uv[:, 1] <= fr[3] + 1e-6).all()
    right, up, toward = view_basis(arm)
    np.testing.assert_allclose(cam.up, up, atol=1e-12)
    view = np.subtract(cam.position, cam.look_at)
    np.testing.assert_allclose(view / np.linalg.norm(view), toward, atol=1e-9)
    span = (uv.max(axis=0) - uv.min(axis=0)) / [fr[2] - fr[0], fr[3] - fr[1]]
    assert max(span) > 0.3 * FILL  # the arm's workspace, not a dot in the view
    if name.startswith("planar"):
        assert cam.up == (0.0, 1.0, 0.0) and cam.position[:2] == cam.look_at[:2]  # face-on
    else:
        assert abs(float(up @ [0.0, 0.0, 1.0])) == pytest.approx(1.0)  # up against gravity


def test_the_seeds_arm_keeps_the_seeds_camera():
    p = RPRParams(l1=0.7)
    assert default_camera(Arm.from_rpr(p)) == default_camera(p)


@pytest.mark.parametrize("aspect", [math.inf, 1e300, 0.0, -2.0, math.nan, 1e-300])
def test_a_reset_view_survives_any_aspect_a_client_reports(aspect):
    """A client reports its camera's aspect; any value frames a camera off its look-at point."""
    from app.scene import ArmScene
    from rpr_core.lab_state import LabState

    client, history = _Client(), _NoHistory()
    client.camera.aspect = aspect
    sc = ArmScene(client, state=LabState, refresh=lambda: None,
                  shown_history=lambda: history, own_history=lambda: history)
    sc.reset_camera()
    position, look_at = np.array(client.camera.position), np.array(client.camera.look_at)
    assert np.isfinite(position).all() and np.linalg.norm(position - look_at) > 0.1


@pytest.mark.parametrize("name", ["planar-rr", "scara"])
def test_another_arm_hides_every_part_of_the_seeds_drawing(name):
    """The seed's parts (links, arrow heads, and the tubes: shafts, moment arcs, the stroke's
    dimension line) are out of sight while another arm is drawn, and back when it goes."""
    from app.scene import HIDDEN_AT
    from app.snapshot import compute_snapshot
    from rpr_core.lab_state import LabState

    holder = [LabState(q=(0.5, 0.2, -0.4), qd=(0.3, -0.5, 0.8), qdd=(2.0, 0.0, -3.0))]
    client, sc = _scene(holder)
    sc.update(compute_snapshot(holder[0]), frozenset())
    shown = ~np.all(np.isclose(sc._tube.positions, HIDDEN_AT), axis=1)
    assert shown.any()
    holder[0] = _moving(Arm.preset(name))
    sc.update(compute_snapshot(holder[0]), frozenset())
    for batch in (sc._tube, sc._cyl, sc._cone):
        assert np.isclose(batch.positions, HIDDEN_AT).all()
    holder[0] = LabState(q=(0.5, 0.2, -0.4), qd=(0.3, -0.5, 0.8), qdd=(2.0, 0.0, -3.0))
    sc.update(compute_snapshot(holder[0]), frozenset())
    back = ~np.all(np.isclose(sc._tube.positions, HIDDEN_AT), axis=1)
    np.testing.assert_array_equal(back, shown)


def test_an_arm_a_few_ulps_long_keeps_the_camera_off_its_look_at_point():
    """A client may type lengths of 5e-324 m (the fuzz test does): the framing distance would
    underflow to 0, and viser refuses a camera on the point it looks at."""
    from app.scene import MIN_DISTANCE

    tiny = RPRParams().replace(l1=5e-324, l3=5e-324, lc1=5e-324, lc3=5e-324, q2_max=5e-324)
    for w, h in DEVICES.values():
        cam = default_camera(tiny, w / h, _fractions(w, h))
        gap = np.subtract(cam.position, cam.look_at)
        assert np.isfinite(gap).all() and np.linalg.norm(gap) >= MIN_DISTANCE


class _Camera(_Handle):
    """The tab's camera: what the scene sets, and the callbacks a camera report calls."""

    def __init__(self, **props: object) -> None:
        super().__init__(**props)
        self.callbacks: list = []

    def on_update(self, callback: object) -> None:
        self.callbacks.append(callback)

    def report(self) -> None:
        for cb in self.callbacks:
            cb(self)


def _tab_on(device, state):
    """A scene as a browser of ``device``'s size sees it: its camera reported, its view's size
    reported, then one display update of ``state``."""
    from app.scene import ArmScene
    from app.snapshot import compute_snapshot

    w, h = DEVICES[device]
    client, history, refreshed = _Client(), _NoHistory(), []
    client.camera = _Camera(aspect=w / h, position=(0.0, 0.0, 3.0), look_at=(0.0, 0.0, 0.0),
                            up_direction=(0.0, 1.0, 0.0))
    sc = ArmScene(client, state=lambda: state, refresh=lambda: refreshed.append(True),
                  shown_history=lambda: history, own_history=lambda: history)
    client.camera.report()  # the first report frames the view ...
    sc.view_report.value = f"{w} {h}"
    sc._on_view_report()  # ... and the page's size report frames it for the free view
    sc.update(compute_snapshot(state), frozenset())
    return client, sc, refreshed


def _overlapping(boxes, movable):
    """The pairs of ``boxes`` (text, box) that overlap, of which one is in ``movable``."""
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:]
            if (a in movable or b in movable)
            and ba[0] < bb[2] and bb[0] < ba[2] and ba[1] < bb[3] and bb[1] < ba[3]]


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0), (0.5, 0.2, -0.4), (-0.3, 0.35, 1.2)])
def test_no_label_covers_another_on_any_device(device, q):
    """On every device the values of the arrows end clear of every other label, moved only in
    the plane of the screen (their depth kept) and inside the free view. At rest on an iPhone 13
    they overlapped before the layout ("f₁ 44.1 N" on "τ₃ +1.96 N·m"). (Labels fixed in the
    links stay where they are, "y₀" near "z₀" say.)"""
    from app.scene import free_view, view_axes
    from rpr_core.lab_state import Camera, LabState

    client, sc, _ = _tab_on(device, LabState(q=q))
    boxes = sc.label_boxes()
    assert len(boxes) >= 15  # every label of the default view
    movable_texts = {lab.text for lab in sc._movable_labels()}
    assert _overlapping(boxes, movable_texts) == []
    left, top, right, bottom = free_view(*DEVICES[device])
    moved = [lab for lab in sc._movable_labels()
             if not np.allclose(lab.position, sc._free_at[id(lab)])]
    for text, (x0, y0, x1, y1) in boxes:
        if text in {lab.text for lab in moved}:
            assert left <= x0 and x1 <= right and top <= y0 and y1 <= bottom, text
    cam = client.camera
    _, _, fwd = view_axes(Camera(position=tuple(cam.position), look_at=tuple(cam.look_at),
                                 up=tuple(cam.up_direction)))
    for lab in moved:
        assert abs((np.asarray(lab.position) - sc._free_at[id(lab)]) @ fwd) < 1e-9
    if device == "iPhone 13" and q == (0.0, 0.0, 0.0):
        assert moved  # the layout had work to do
        assert {"f₁ 44.1 N", "τ₃ +1.96 N·m"} <= movable_texts


def test_turning_the_camera_lays_the_labels_out_again():
    """A camera report that the last layout did not see asks for a display update (on the tab's
    update thread); a report of the same camera does not."""
    from rpr_core.lab_state import LabState

    client, sc, refreshed = _tab_on("iPhone 13", LabState())
    n = len(refreshed)
    client.camera.report()  # the camera the layout was made for
    assert len(refreshed) == n
    client.camera.position = (0.4, 0.3, 2.5)  # the student orbits
    client.camera.report()
    assert len(refreshed) == n + 1


def test_without_a_known_camera_the_labels_stay_where_the_drawing_puts_them():
    from rpr_core.lab_state import LabState

    sc, _ = _scene_at(LabState())  # a client whose camera has no pose yet
    assert sc.label_boxes() == []
    for lab in sc._movable_labels():
        np.testing.assert_array_equal(lab.position, sc._free_at[id(lab)])


@pytest.mark.parametrize("name", Arm.presets())
@pytest.mark.parametrize("device", ["laptop", "projector"])
def test_no_label_covers_another_on_any_arm_on_a_laptop_or_a_projector(name, device):
    """Every preset off its home pose: the force and moment values end clear of every other
    label (the chain's layer gives the scene its labels' spots; on a phone a SCARA's values
    still crowd, see app.label_layout)."""
    arm = Arm.preset(name)
    _, sc, _ = _tab_on(device, _moving(arm))
    boxes = sc.label_boxes()
    fixed, movable = sc._label_sets()
    assert len(boxes) >= len(fixed) // 2 + len(movable)
    assert _overlapping(boxes, {lab.text for lab, _ in movable}) == []


@pytest.mark.parametrize("pose", [
    {"position": (0.3, 0.0, 2.0), "look_at": (0.3, 0.0, 2.0)},  # on the point it looks at
    {"position": (0.3, 2.0, 0.0), "look_at": (0.3, 0.0, 0.0)},  # looking along its up
    {"position": (0.3, 0.0, -2.0), "look_at": (0.3, 0.0, -4.0)},  # the arm behind it
    {"position": (1e308, 0.0, 2.0), "look_at": (0.3, 0.0, 0.0)}])
def test_a_camera_a_client_may_report_leaves_the_labels_where_they_are_drawn(pose):
    """Whatever camera a client reports, an update lays the labels out without an error or a
    warning, each at a finite place."""
    import warnings

    from app.snapshot import compute_snapshot
    from rpr_core.lab_state import LabState

    client, sc, _ = _tab_on("iPhone 13", LabState())
    for key, value in pose.items():
        setattr(client.camera, key, value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc.update(compute_snapshot(LabState(q=(0.2, 0.1, 0.3))), frozenset())
        sc.label_boxes()
    for lab in sc._movable_labels():
        assert np.isfinite(lab.position).all()


@pytest.mark.parametrize("name", ["rpr", "scara"])
def test_an_update_of_the_same_state_moves_no_label_again(name):
    """Each label's position is assigned once per layout: a second update of the same state on
    the same camera sends no position (it once set a chain's values to their spots, then to
    where the layout moved them, two messages a label at every update)."""
    from app.snapshot import compute_snapshot

    state = _moving(Arm.preset(name))
    _, sc, _ = _tab_on("iPhone 13", state)
    movable = [lab for lab, _ in sc._label_sets()[1]]
    assert any(not np.allclose(lab.position, at) for lab, at in sc._label_sets()[1])  # moved

    class _Counting(_Handle):
        def __setattr__(self, key: str, value: object) -> None:
            if key == "position":
                self.__dict__["position_sets"] = self.__dict__.get("position_sets", 0) + 1
            super().__setattr__(key, value)

    for lab in movable:
        lab.__class__ = _Counting
    sc.update(compute_snapshot(state), frozenset())
    assert [lab.__dict__.get("position_sets", 0) for lab in movable] == [0] * len(movable)
