"""app/describe.py: the 3D view in words (joints, where each link points, largest loads)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rpr_core
from app.describe import ArmDescription, compass, describe_arm, link_directions
from app.format import MINUS, fmt
from app.geometry import arm_geometry
from app.snapshot import compute_snapshot
from app.style import LINK_COLOR_NAMES
from rpr_core import RPRParams
from rpr_core.lab_state import LabState

ANGLES = st.floats(-math.pi, math.pi, allow_nan=False)


def _state(q, qd=(0.0, 0.0, 0.0), qdd=(0.0, 0.0, 0.0), params=None) -> LabState:
    return LabState(q=tuple(q), qd=tuple(qd), qdd=tuple(qdd), params=params or RPRParams())


def _degrees_said(text: str) -> list[float]:
    """The angles "points <dir> at <n>°" in the text, in order."""
    return [float(m.replace(MINUS, "-"))
            for m in re.findall(r"points [a-z-]+ at ([−\d]+)°", text)]


# 1. The seed's geometry typed in: link 1 (and link 2, which slides in it) along q1, link 3 at
#    q1 + q3 (frame 0, x0 right, y0 up).
@pytest.mark.parametrize(("q", "said"), [
    ((0.0, 0.1, 0.0), ["right at 0°", "right at 0°"]),
    ((math.pi / 6, 0.2, 0.0), ["up-right at 30°", "up-right at 30°"]),
    ((math.pi / 2, 0.0, math.pi / 2), ["up at 90°", "left at 180°"]),
    ((-math.pi / 4, 0.3, -math.pi / 2), ["down-right at −45°", "down-left at −135°"]),
])
def test_links_point_as_the_seed_s_figure_says(q, said):
    text = describe_arm(compute_snapshot(_state(q)))
    assert f"Link 1 (blue) points {said[0]}" in text
    assert f"link 3 (green) points {said[1]}" in text
    assert f"link 2 (orange) slides {fmt(q[1], signed=False)} m out of it" in text


def test_joint_values_in_degrees_and_si_units():
    text = describe_arm(compute_snapshot(_state((math.pi / 3, 0.25, -math.pi / 4))))
    assert text.startswith(
        "Joints: q₁ = 60° (+1.047 rad), q₂ = +0.2500 m, q₃ = −45° (−0.7854 rad).")


@pytest.mark.parametrize(("deg", "word"), [
    (0, "right"), (22.4, "right"), (22.6, "up-right"), (90, "up"), (135, "up-left"),
    (180, "left"), (-180, "left"), (-135, "down-left"), (-90, "down"), (-30, "down-right"),
    (360 + 45, "up-right"),
])
def test_compass(deg, word):
    assert compass(deg) == word


# 2. Another route to the same quantities: the drawing model (app.geometry) for the directions,
#    rpr_core.newton_euler for the loads.
@settings(max_examples=60, deadline=None, derandomize=True)
@given(q1=ANGLES, q2=st.floats(0.0, 0.4), q3=ANGLES)
def test_directions_agree_with_the_drawing_model(q1, q2, q3):
    p = RPRParams()
    geo = arm_geometry((q1, q2, q3), p)
    d1, d2, d3 = link_directions(np.array([q1, q2, q3]))
    for d, u in ((d1, geo.joint3 - geo.base), (d2, geo.joint3 - geo.rod_start),
                 (d3, geo.ee - geo.joint3)):
        assert np.allclose([math.cos(math.radians(d)), math.sin(math.radians(d))],
                           u[:2] / np.linalg.norm(u[:2]), atol=1e-9)
    said = _degrees_said(describe_arm(compute_snapshot(_state((q1, q2, q3), params=p))))
    for got, d in zip(said, (d1, d3), strict=True):
        diff = (got - d + 180.0) % 360.0 - 180.0
        assert abs(diff) <= 0.5 + 1e-9


def test_largest_force_and_moment_come_from_newton_euler():
    p = RPRParams()
    q, qd, qdd = (0.7, 0.15, -1.2), (1.0, -0.3, 2.0), (0.5, 1.0, -3.0)
    text = describe_arm(compute_snapshot(_state(q, qd, qdd, params=p)))
    ne = rpr_core.newton_euler(np.array(q), np.array(qd), np.array(qdd), p)
    f = np.linalg.norm(ne.f_world, axis=1)
    t = np.linalg.norm(ne.tau_world, axis=1)
    i, j = int(np.argmax(f)), int(np.argmax(t))
    m = re.search(r"Largest force: f(.) on link (\d) \((\w+)\), ([\d.e+-]+) N;", text)
    assert m, text
    assert int(m.group(2)) == i + 1 and m.group(3) == LINK_COLOR_NAMES[i]
    assert math.isclose(float(m.group(4)), f[i], rel_tol=1e-3)
    m = re.search(r"largest moment: τ(.) on link (\d) \((\w+)\), ([\d.e+-]+) N·m\.", text)
    assert m, text
    assert int(m.group(2)) == j + 1
    assert math.isclose(float(m.group(4)), t[j], rel_tol=1e-3)


# 3. Properties.
@settings(max_examples=40, deadline=None, derandomize=True)
@given(q1=ANGLES, q2=st.floats(0.0, 0.4), q3=ANGLES)
def test_every_link_is_named_with_its_colour_and_the_text_is_plain(q1, q2, q3):
    text = describe_arm(compute_snapshot(_state((q1, q2, q3))))
    for i, name in enumerate(LINK_COLOR_NAMES):
        assert f"ink {i + 1} ({name})" in text
    assert "<" not in text and "nan" not in text


def test_a_moved_joint_changes_the_text_and_the_horizontal_plane_is_said():
    a = describe_arm(compute_snapshot(_state((0.0, 0.1, 0.0))))
    b = describe_arm(compute_snapshot(_state((0.01, 0.1, 0.0))))
    assert a != b
    assert "Gravity is off" not in a
    flat = describe_arm(compute_snapshot(_state((0.0, 0.1, 0.0), params=RPRParams(g=0.0))))
    assert "Gravity is off (horizontal plane)." in flat


class _Handle:
    def __init__(self) -> None:
        self.content = ""
        self.sent: list[str] = []

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        if name == "content" and hasattr(self, "sent"):
            self.sent.append(value)


class _Session:
    def __init__(self) -> None:
        self.handle = _Handle()
        self.refreshed = 0
        self.renderers = []
        outer = self

        class Gui:
            def add_html(self, content, **kw):
                outer.handle.content = content
                return outer.handle

        class Client:
            gui = Gui()

        self.client = Client()

    def on_render(self, renderer, *, scene=False):
        self.renderers.append(renderer)

    def refresh(self):
        self.refreshed += 1


def test_live_region_is_polite_and_updates_at_most_max_rate(monkeypatch):
    import app.describe as d

    clock = [100.0]
    monkeypatch.setattr(d.time, "monotonic", lambda: clock[0])
    s = _Session()
    region = ArmDescription(s)  # type: ignore[arg-type]
    assert 'aria-live="polite"' in s.handle.content
    snaps = [compute_snapshot(_state((0.1 * k, 0.1, 0.0))) for k in range(3)]
    region.render(snaps[0], frozenset())
    assert describe_arm(snaps[0]) in s.handle.sent[-1]
    n = len(s.handle.sent)
    clock[0] += 0.1  # sooner than 1 / MAX_RATE: not sent now, a timer asks for a redraw
    region.render(snaps[1], frozenset())
    assert len(s.handle.sent) == n and region._timer is not None
    region._timer.join(timeout=60.0)
    assert s.refreshed == 1
    clock[0] += 1.0 / d.MAX_RATE
    region.render(snaps[1], frozenset())  # the redraw the timer asked for
    assert describe_arm(snaps[1]) in s.handle.sent[-1]
    region.render(snaps[1], frozenset())  # the same text is not sent again
    assert len(s.handle.sent) == n + 1


# Any arm: each joint in its unit, each link's direction and length, the largest loads.
@pytest.mark.parametrize("name", [n for n in rpr_core.Arm.presets() if n != "rpr"])
def test_any_arm_is_described(name):
    from app.describe import describe_chain, spatial_direction
    from app.geometry import is_planar, joint_range
    from app.style import ARM_LINK_COLOR_NAMES

    arm = rpr_core.Arm.preset(name)
    rng = np.random.default_rng(4)
    q = [rng.uniform(*(joint_range(arm, i) or (-3.0, 3.0))) for i in range(arm.n)]
    state = LabState(arm=arm).replace(q=tuple(q), qd=tuple(rng.uniform(-1, 1, arm.n)),
                                      qdd=tuple(rng.uniform(-2, 2, arm.n)))
    snap = compute_snapshot(state)
    text = describe_arm(snap)
    assert text == describe_chain(snap)
    joints, links, loads = text.split(". ", 2)
    for i, t in enumerate(arm.types):
        sym = "q" + str(i + 1).translate(str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉"))
        said = f"{sym} = {fmt(q[i])} m" if t == "P" else f"({fmt(q[i])} rad)"
        assert said in joints, (name, said, joints)
    o = arm.joint_positions(np.array(q))
    g = np.asarray(arm.gravity, dtype=float)
    for i in range(arm.n):
        v = o[i + 1] - o[i]
        assert f"link {i + 1} ({ARM_LINK_COLOR_NAMES[i]})" in links.lower()
        if np.linalg.norm(v) < 1e-9:
            continue
        assert f"{fmt(float(np.linalg.norm(v)), signed=False)} m" in links
        if is_planar(arm):
            deg = math.degrees(math.atan2(v[1], v[0]))
            assert f"points {compass(deg)}" in links
        else:
            assert spatial_direction(v, -g / np.linalg.norm(g)) in links
    f = np.linalg.norm(snap.ne.f_world, axis=1)
    t = np.linalg.norm(snap.ne.tau_world, axis=1)
    i, j = int(np.argmax(f)), int(np.argmax(t))
    assert f"{fmt(float(f[i]), signed=False)} N" in loads and f"link {i + 1} (" in loads
    assert f"{fmt(float(t[j]), signed=False)} N·m." in loads


def test_spatial_directions_name_the_axes_and_up():
    from app.describe import spatial_direction

    up = np.array([0.0, 0.0, 1.0])
    assert spatial_direction(np.array([0.0, 0.0, -2.0]), up) == "along −z₀ (down)"
    assert spatial_direction(np.array([0.0, -1.0, 0.0]), up) == "along −y₀"
    assert spatial_direction(np.array([1.0, 1.0, 0.0])) == "along +x₀ +y₀"
    assert spatial_direction(np.zeros(3)) == "nowhere (no length)"
