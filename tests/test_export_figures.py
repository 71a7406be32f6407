"""Tests for app/export/figures.py: the arm figure, the simulation plot, reproducible files."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.colors import to_hex

from app.export.figures import (
    arm_figure,
    figure_bytes,
    figure_drawing,
    simulation_figure,
)
from app.style import LINK_COLORS, VECTOR_COLORS, hex_color
from rpr_core import Arm, RPRParams
from rpr_core.lab_state import LabState

SVG_NS = "{http://www.w3.org/2000/svg}"
STATE = LabState(q=(0.6, 0.25, -0.9), qd=(0.7, -0.2, 1.1), qdd=(0.3, 0.4, -0.6),
                 view={"show_velocities": True, "show_accelerations": True})


def svg_ids(svg: bytes) -> set[str]:
    root = ET.fromstring(svg)
    return {el.get("id", "") for el in root.iter()}


@pytest.fixture(scope="module")
def arm_svg() -> bytes:
    return figure_bytes(arm_figure(STATE), "svg")


def test_svg_parses_and_has_every_layer(arm_svg: bytes) -> None:
    root = ET.fromstring(arm_svg)
    assert root.tag == f"{SVG_NS}svg"
    ids = svg_ids(arm_svg)
    for gid in ("link-1", "link-2", "link-3", "stroke", "force-f1", "force-f2", "force-f3",
                "moment-tau1", "moment-tau2", "moment-tau3", "velocity-v1", "velocity-v3",
                "acceleration-a2"):
        assert gid in ids, gid


def test_view_options_choose_layers() -> None:
    bare = STATE.replace(view={"show_forces": False, "show_moments": False,
                               "show_velocities": False, "show_accelerations": False})
    ids = svg_ids(figure_bytes(arm_figure(bare), "svg"))
    assert "link-1" in ids
    assert not any(i.startswith(("force-", "moment-", "velocity-", "acceleration-"))
                   for i in ids)


def test_links_and_arrows_use_the_app_colours() -> None:
    fig = arm_figure(STATE)
    for i in range(3):
        (line,) = fig.findobj(lambda a, i=i: a.get_gid() == f"link-{i + 1}")
        assert to_hex(line.get_color()) == hex_color(LINK_COLORS[i])
    (arrow,) = fig.findobj(lambda a: a.get_gid() == "force-f2")
    assert to_hex(arrow.get_edgecolor()) == hex_color(VECTOR_COLORS["force"])
    (arc,) = fig.findobj(lambda a: a.get_gid() == "moment-tau1")
    assert to_hex(arc.get_color()) == hex_color(VECTOR_COLORS["moment"])
    # The seed's symbols label the arrows.
    texts = {t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))}
    for sym in ("$f_{1}$", "$f_{2}$", "$f_{3}$", "$\\tau_{1}$", "$\\tau_{2}$", "$\\tau_{3}$",
                "$x_{0}$", "$y_{0}$", "$z_{0}$", "$z_{2}$", "$x_{3}$"):
        assert sym in texts, sym


@settings(max_examples=25, deadline=None)
@given(st.tuples(st.floats(-math.pi, math.pi), st.floats(0.0, 0.4), st.floats(-math.pi, math.pi)),
       st.tuples(st.floats(0.5, 3.0), st.floats(0.5, 3.0), st.floats(0.2, 2.0)))
def test_static_forces_carry_the_weight(q: tuple[float, float, float],
                                        m: tuple[float, float, float]) -> None:
    """At rest, f_i holds up links i..3 and τ_1, τ_3 balance gravity (statics, not rpr_core)."""
    (q1, q2, q3), (m1, m2, m3) = q, m
    p = RPRParams(m1=m1, m2=m2, m3=m3)
    d = figure_drawing(LabState(q=(q1, q2, q3), params=p))
    w = p.g * np.array([m1 + m2 + m3, m2 + m3, m3])
    np.testing.assert_allclose(d.forces.value[:, 0], 0.0, atol=1e-9)
    np.testing.assert_allclose(d.forces.value[:, 1], w, rtol=1e-12)
    # Moments about the base and about joint 3 of the weights beyond them (seed eq. 24).
    c1, c13 = math.cos(q1), math.cos(q1 + q3)
    tau1 = p.g * (m1 * p.lc1 * c1 + m2 * (p.l1 + q2) * c1 + m3 * ((p.l1 + q2) * c1 + p.lc3 * c13))
    np.testing.assert_allclose(d.moments.value[0], tau1, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(d.moments.value[2], m3 * p.g * p.lc3 * c13, rtol=1e-9, atol=1e-9)
    # Where things are: joint 3 at (l1 + q2)(c1, s1), the end effector l3 further along q1 + q3.
    np.testing.assert_allclose(d.geo.joint3[:2], (p.l1 + q2) * np.array([c1, math.sin(q1)]),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d.geo.ee - d.geo.joint3), p.l3, rtol=1e-12)
    np.testing.assert_allclose(d.forces.tail[1, :2], p.l1 * np.array([c1, math.sin(q1)]),
                               atol=1e-12)


def test_scales_are_round_and_fit_the_drawing() -> None:
    d = figure_drawing(STATE)
    for arrows, length in ((d.forces, 0.4), (d.velocities, 0.3), (d.accelerations, 0.3)):
        scale, values = arrows.scale, arrows.value[:, :2]
        mantissa = scale / 10.0 ** math.floor(math.log10(scale))
        assert round(mantissa, 9) in (1.0, 2.0, 5.0)
        longest = float(np.max(np.linalg.norm(values, axis=1))) / scale
        # consecutive 1-2-5 values differ by at most 2.5x
        assert length * d.reach / 2.5 * (1 - 1e-12) <= longest <= length * d.reach * (1 + 1e-12)
    quarters = np.abs(d.moments.sweep) / (math.pi / 2)
    np.testing.assert_allclose(quarters, np.abs(d.moments.value) / d.moments.scale)
    assert quarters.max() <= 3.0 + 1e-12


def test_files_are_reproducible_and_well_formed(arm_svg: bytes) -> None:
    assert figure_bytes(arm_figure(STATE), "svg") == arm_svg
    pdf = figure_bytes(arm_figure(STATE), "pdf")
    assert pdf.startswith(b"%PDF-") and pdf.rstrip().endswith(b"%%EOF")
    assert figure_bytes(arm_figure(STATE), "pdf") == pdf
    png = figure_bytes(arm_figure(STATE), "png", dpi=60)
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    other = figure_bytes(arm_figure(STATE.replace(q=(0.61, 0.25, -0.9))), "svg")
    assert other != arm_svg
    with pytest.raises(ValueError, match="unknown figure format"):
        figure_bytes(arm_figure(STATE), "gif")


def test_horizontal_plane_says_gravity_off() -> None:
    fig = arm_figure(LabState(params=RPRParams(g=0.0)))
    texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
    assert any("gravity off" in t for t in texts)


def test_simulation_figure() -> None:
    t = np.linspace(0.0, 2.0, 50)
    q = np.stack([np.sin(t), 0.1 + 0.05 * t, np.cos(t)], axis=1)
    fig = simulation_figure(t, q, 0.5 + 0 * t, 1.0 - 0.1 * t, params=RPRParams())
    axes = fig.get_axes()
    assert len(axes) == 3
    labels = [line.get_label() for line in axes[2].get_lines()]
    assert labels[:3] == ["$T$", "$V$", "$E = T + V$"]
    np.testing.assert_allclose(axes[2].get_lines()[2].get_ydata(), 1.5 - 0.1 * t)
    ET.fromstring(figure_bytes(fig, "svg"))
    with pytest.raises(ValueError, match="same length"):
        simulation_figure(t, q[:-1], t, t)


# --- any arm ------------------------------------------------------------------------------
def _chain_state(name: str) -> LabState:
    from app.geometry import joint_range

    arm = Arm.preset(name)
    q = [0.6 if j.type == "R" else 0.3 * joint_range(arm, i)[0] + 0.7 * joint_range(arm, i)[1]
         for i, j in enumerate(arm.joints)]
    return LabState(arm=arm).replace(q=tuple(q), qd=tuple([0.5] * arm.n),
                                     qdd=tuple([0.9] * arm.n),
                                     view={"show_velocities": True,
                                           "show_accelerations": True})


@pytest.mark.parametrize("name", [n for n in Arm.presets() if n != "rpr"])
def test_every_arm_has_a_figure_with_its_layers(name: str) -> None:
    from app.style import ARM_LINK_COLOR_NAMES

    state = _chain_state(name)
    arm = state.arm
    fig = arm_figure(state)
    svg = figure_bytes(fig, "svg")
    assert svg == figure_bytes(arm_figure(state), "svg")  # reproducible
    ids = svg_ids(svg)
    d = figure_drawing(state)
    for i in range(1, arm.n + 1):
        assert any(x.startswith((f"link-{i}-", f"rod-{i}-")) for x in ids), (name, i)
        for gid, layer in ((f"force-f{i}", d.forces), (f"velocity-v{i}", d.velocities),
                           (f"acceleration-a{i}", d.accelerations)):
            # Every arrow is drawn, but one of no length (a COM on a fixed axis).
            assert (gid in ids) == (np.linalg.norm(layer.vector[i - 1]) > 1e-9), (name, gid)
    assert sum(x.startswith("moment-tau") for x in ids) >= 1
    assert {f"stroke-{i + 1}" for i, t in enumerate(arm.types) if t == "P"} <= ids
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:arm.n] == [f"link {i + 1} ({ARM_LINK_COLOR_NAMES[i]})" for i in range(arm.n)]
    # The caption gives each joint in its unit.
    import re

    rows = fig.get_suptitle().split("\n")
    for row, per in zip(rows, ("", "/s", "/s^2")):
        units = re.findall(r"\\mathrm\{([^}]*)\}", row)
        assert units == [("m" if t == "P" else "rad") + per for t in arm.types], row
    assert figure_bytes(fig, "png").startswith(b"\x89PNG")


def test_a_planar_arms_figure_is_the_plane_face_on() -> None:
    """The drawn force arrows of a planar arm are f_i's x0-y0 components at the joints."""
    from matplotlib.patches import FancyArrowPatch

    state = _chain_state("planar-rrr")
    d = figure_drawing(state)
    fig = arm_figure(state)
    arrows = {p.get_gid(): p for p in fig.axes[0].patches
              if isinstance(p, FancyArrowPatch) and (p.get_gid() or "").startswith("force")}
    for i in range(3):
        path = arrows[f"force-f{i + 1}"]._posA_posB
        np.testing.assert_allclose(path[0], d.forces.tail[i, :2], atol=1e-12)
        np.testing.assert_allclose(path[1], d.forces.tip[i, :2], atol=1e-12)


@pytest.mark.parametrize("name", ["planar-rr", "cartesian-ppp", "cylindrical-rpp", "scara"])
def test_the_simulation_figure_of_any_arm_sorts_its_joints_into_angles_and_lengths(name):
    from app.export import figures
    from app.export.pack import simulate_state
    from rpr_core import Arm
    from rpr_core.lab_state import LabState

    arm = Arm.preset(name)
    state = LabState(arm=arm)
    run = simulate_state(state, duration=0.5)
    fig = figures.simulation_figure(run.t, run.q, run.kinetic, run.potential, arm=arm,
                                    events=run.events)
    axes = fig.axes
    kinds = [k for k in "RP" if k in arm.types]
    assert len(axes) == len(kinds) + 1
    for ax, kind in zip(axes, kinds):
        joints = [i for i, k in enumerate(arm.types) if k == kind]
        assert [line.get_label() for line in ax.get_lines()][: len(joints)] == \
            [f"$q_{i + 1}$" for i in joints]
        strokes = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        assert len(strokes) == (2 * sum(arm.limits[i] is not None for i in joints)
                                if kind == "P" else 0)
    assert figures.figure_bytes(fig, "png")[:8] == b"\x89PNG\r\n\x1a\n"
