"""The lessons' statements about numbers and physics are true (lessons/NN-*.md).

Each test takes a step's own set-up (``lessons.scene_at``) and checks what the step's text or
explanation says with ``rpr_core``: a value it quotes, a sign, "the energy stays flat", "the
slide does not hit its stop", what an end stop keeps. A lesson that changes its numbers without
changing its words (or the other way round) fails here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import rpr_core
from lessons import find_lesson, scene_at
from lessons.check import Scene, evaluate_scene  # noqa: F401
from rpr_core import RPRParams


def step_scene(lesson: str, title: str) -> Scene:
    """The scene of the step of ``lesson`` whose title contains ``title``."""
    les = find_lesson(lesson)
    hits = [i for i, s in enumerate(les.steps) if title in s.title]
    assert len(hits) == 1, f"{lesson}: {len(hits)} steps titled like {title!r}"
    return scene_at(les, hits[0])


def step_text(lesson: str, title: str) -> str:
    les = find_lesson(lesson)
    (step,) = [s for s in les.steps if title in s.title]
    out = step.text
    if step.task is not None:
        t = step.task
        out += "\n".join(["", t.prompt, t.explain, *t.hints, *t.options])
    return out


def arm(scene: Scene) -> RPRParams:
    return scene.arm()


# -- 01: DH frames -------------------------------------------------------------------------------

def test_01_dh_offsets_are_the_angles_the_text_explains() -> None:
    """θ1 = 90° + q1 because x1 is link 1's direction turned by 90°; d2 = l1 + q2 is |o2 − o1|;
    θ3 = q3 − 90° because x2 is perpendicular to the slide and x3 along link 3."""
    sc = step_scene("01", "The DH table")
    p, q = arm(sc), np.array(sc.q)
    T = rpr_core.frame_transforms(q, p)  # T_0_1, T_0_2, T_0_3
    x1, z1 = T[0][:3, 0], T[0][:3, 2]
    link1 = np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
    assert np.allclose(z1, link1)
    assert math.isclose(math.atan2(x1[1], x1[0]), q[0] + math.pi / 2)
    assert math.isclose(np.linalg.norm(T[1][:3, 3] - T[0][:3, 3]), p.l1 + q[1])
    x2, x3 = T[1][:3, 0], T[2][:3, 0]
    assert np.allclose(x2, x1)
    link3 = np.array([math.cos(q[0] + q[2]), math.sin(q[0] + q[2]), 0.0])
    assert np.allclose(x3, link3)
    angle_x2_x3 = math.atan2(np.cross(x2, x3)[2], x2 @ x3)
    assert math.isclose(angle_x2_x3, q[2] - math.pi / 2)


def test_01_end_effector_is_along_x3_from_joint_3() -> None:
    sc = step_scene("01", "The end effector from")
    p, q = arm(sc), sc.q
    xe = rpr_core.end_effector_position(q, p)
    assert math.isclose(xe[0], 0.7 * math.cos(0.3) + 0.4 * math.cos(0.7), abs_tol=1e-12)
    assert math.isclose(xe[0], 0.9747, abs_tol=1e-4)


# -- 03: D(q) ------------------------------------------------------------------------------------

def test_03_d12_is_the_overlap_of_link_3s_jacobian_columns() -> None:
    """d12 = m3 j1·j2 for link 3; link 2's columns are perpendicular (slide vs turn)."""
    sc = step_scene("03", "depend on $q_3$ only")
    p, q = arm(sc), sc.q
    Jv = rpr_core.linear_jacobians(q, p)  # (3 links, 3, 3)
    D = rpr_core.inertia_matrix(q, p)
    assert abs(Jv[1][:, 0] @ Jv[1][:, 1]) < 1e-12
    assert math.isclose(D[0, 1], p.m3 * (Jv[2][:, 0] @ Jv[2][:, 1]), abs_tol=1e-12)
    assert math.isclose(D[0, 1], -p.lc3 * p.m3 * math.sin(q[2]), abs_tol=1e-12)
    # sliding moves COM 3 exactly along the slide (not sideways)
    slide = np.array([math.cos(q[0]), math.sin(q[0]), 0.0])
    assert np.allclose(Jv[2][:, 1], slide)


def test_03_numbers_and_positive_definiteness() -> None:
    p = RPRParams()
    D = rpr_core.inertia_matrix((0.0, 0.1, 0.0), p)
    assert math.isclose(D[0, 0], 1.38, abs_tol=1e-12) and math.isclose(D[2, 0], 0.175)
    assert math.isclose(np.linalg.eigvalsh(D)[0], 0.032, abs_tol=5e-4)
    assert "0.032" in step_text("03", "D is positive definite")
    # the two arms the text says are refused
    with pytest.raises(ValueError, match="I3z and lc3"):
        RPRParams(I3z=0.0, lc3=0.0)
    with pytest.raises(ValueError, match="lc1, I1z and I2z"):
        RPRParams(lc1=0.0, I1z=0.0, I2z=0.0, q2_min=-0.6)
    # the steps that ask for D entries do not show the Euler-Lagrange panel
    for title in ("grows with the slide", "What D means"):
        assert "euler_lagrange" not in step_scene("03", title).panels


# -- 04: Christoffel symbols ---------------------------------------------------------------------

def test_04_c121_plus_c112_is_the_q1_derivative_of_d12() -> None:
    """c121 + c112 = ∂d12/∂q1 (eq. 11), zero because D does not depend on q1 — for any arm whose
    first joint turns it all; it is not zero for c_ijk with another derivative, e.g. c131 + c113."""
    sc = step_scene("04", "Symmetry in the first two indices")
    p, q = arm(sc), np.array(sc.q)
    c = rpr_core.christoffel_symbols(q, p)  # c[i, j, k] = c_ijk (0-based)
    h = 1e-6
    dD = [(rpr_core.inertia_matrix(q + h * e, p) - rpr_core.inertia_matrix(q - h * e, p)) / (2 * h)
          for e in np.eye(3)]
    for i in range(3):
        for j in range(3):
            for k in range(3):
                assert math.isclose(c[i, j, k] + c[i, k, j], dD[i][j, k], abs_tol=1e-7)
    assert abs(dD[0]).max() == 0.0 and abs(c[0, 1, 0] + c[0, 0, 1]) < 1e-12
    assert math.isclose(c[0, 1, 0], c[1, 0, 0]) and math.isclose(c[0, 1, 0], 1.8893, abs_tol=1e-4)


def test_04_quoted_entries_of_C() -> None:
    p = RPRParams()
    C = rpr_core.coriolis_matrix((0.3, 0.2, 0.8), (1, 0.5, -1), p)
    assert math.isclose(C[0, 1], 1.88934, abs_tol=1e-5)
    assert math.isclose(C[0, 0], 1.0451, abs_tol=1e-4)
    sc = step_scene("04", "A whole row")
    C = rpr_core.coriolis_matrix(sc.q, sc.qd, arm(sc))
    assert np.allclose(C[0], [0.89446, 1.88934, -0.15064], atol=1e-5)
    assert math.isclose(C[0] @ sc.qd, 1.7638, abs_tol=1e-4)
    c = rpr_core.christoffel_symbols(sc.q, arm(sc))
    assert np.allclose([c[0, 2, 0], c[2, 2, 0]], -0.10043, atol=1e-5)
    assert abs(c[1, 2, 0]) < 1e-12
    assert all("euler_lagrange" not in step_scene("04", t).panels
               for t in ("The definition", "A whole row"))


# -- 05: C q̇, the energy identity and skew-symmetry ---------------------------------------------

def test_05_the_slide_force_formula_and_its_zero() -> None:
    """(C q̇)₂ = −(m2+m3)(l1+q2)q̇1² − lc3 m3 cos q3 (q̇1+q̇3)²; zero at q̇3 = 0.75 from the step."""
    sc = step_scene("05", "The velocity force on the slide")
    p = arm(sc)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        q[1] = rng.uniform(p.q2_min, p.q2_max)
        Cqd = rpr_core.coriolis_matrix(q, qd, p) @ qd
        want = (-(p.m2 + p.m3) * (p.l1 + q[1]) * qd[0] ** 2
                - p.lc3 * p.m3 * math.cos(q[2]) * (qd[0] + qd[2]) ** 2)
        assert math.isclose(Cqd[1], want, abs_tol=1e-12)
    for qd3 in (0.75, -1.75):
        qd = (0.5, 0.0, qd3)
        assert abs((rpr_core.coriolis_matrix(sc.q, qd, p) @ qd)[1]) < 1e-12
    assert abs((rpr_core.coriolis_matrix(sc.q, sc.qd, p) @ sc.qd)[1]) > 0.02  # not solved yet


def test_05_quoted_values_and_the_other_C() -> None:
    """N12 = −3.6393; C' = Ḋ − ½(∂(Dq̇)/∂q)ᵀ gives the same C q̇ and q̇ᵀN'q̇ = 0, but
    max|N' + N'ᵀ| ≈ 4.18 (the energy identity is not skew-symmetry)."""
    sc = step_scene("05", "C is not unique")
    p, q, qd = arm(sc), np.array(sc.q), np.array(sc.qd)
    C = rpr_core.coriolis_matrix(q, qd, p)
    Dd = rpr_core.inertia_matrix_dot(q, qd, p)
    N = Dd - 2 * C
    assert math.isclose(N[0, 1], -3.6393, abs_tol=1e-4) and abs(N + N.T).max() < 1e-12
    assert math.isclose(C[2] @ qd, 0.23977, abs_tol=1e-5)
    h = 1e-6
    dDqd = np.column_stack([(rpr_core.inertia_matrix(q + h * e, p)
                             - rpr_core.inertia_matrix(q - h * e, p)) @ qd / (2 * h)
                            for e in np.eye(3)])  # ∂(D q̇)/∂q
    C2 = Dd - 0.5 * dDqd.T
    assert np.allclose(C2 @ qd, C @ qd, atol=1e-8)
    N2 = Dd - 2 * C2
    assert abs(qd @ N2 @ qd) < 1e-8
    assert math.isclose(abs(N2 + N2.T).max(), 4.18, abs_tol=0.01)
    assert "4.18" in step_text("05", "C is not unique")


# -- 06: gravity ---------------------------------------------------------------------------------

def test_06_potential_and_no_vertical_pose_without_gravity_load() -> None:
    sc = step_scene("06", "Potential energy")
    p = arm(sc)
    assert math.isclose(rpr_core.energy(sc.q, sc.qd, p)[1], 14.388, abs_tol=1e-3)
    assert "euler_lagrange" not in sc.panels
    # g2 = 0 needs sin q1 = 0; then |g1| >= g (m1 lc1 + (m2+m3) l1 - m3 lc3) > 0 on the stroke
    assert p.m1 * p.lc1 + (p.m2 + p.m3) * (p.l1 + p.q2_min) > p.m3 * p.lc3
    qs = np.array([[q1, q2, q3] for q1 in (0.0, math.pi) for q2 in np.linspace(0, 0.4, 5)
                   for q3 in np.linspace(-math.pi, math.pi, 73)])
    g = rpr_core.gravity_vector(qs, p)
    assert abs(g[:, 1]).max() < 1e-12 and abs(g[:, 0]).min() > 1.0
    horizontal = step_scene("06", "The horizontal plane")
    assert "params" in horizontal.panels  # the plane is switched in the Parameters panel


# -- 07: Euler-Lagrange --------------------------------------------------------------------------

def test_07_the_slide_force_term_is_the_inward_effort() -> None:
    """C21 q̇1 = −1.691 N is negative (inward, centripetal): the actuator pulls; with no actuator
    force the slide accelerates outward."""
    sc = step_scene("07", "Three terms")
    p = arm(sc)
    C = rpr_core.coriolis_matrix(sc.q, sc.qd, p)
    assert math.isclose(C[1, 0] * sc.qd[0], -1.691, abs_tol=1e-3)
    g = rpr_core.gravity_vector(sc.q, p)
    assert math.isclose(g[1], 11.758, abs_tol=1e-3)
    # in the horizontal plane, τ = 0: the slide starts outward (q̈2 > 0)
    qdd = rpr_core.forward_dynamics(sc.q, sc.qd, (0, 0, 0), p.replace(g=0.0))
    assert qdd[1] > 0
    assert "inward" in step_text("07", "Three terms") and "pull outward" not in step_text(
        "07", "Three terms")


# -- 08: forward recursion -----------------------------------------------------------------------

def test_08_a_c3_is_a_c2_turned_by_R23_plus_link_3s_rotation() -> None:
    """a_c,3 = (R_3^2)ᵀ a_c,2 + α3 × r_3,c3 + ω3 × (ω3 × r_3,c3): the transpose, R_2^3."""
    sc = step_scene("08", "The centre of mass of link 3")
    p, q = arm(sc), sc.q
    r = rpr_core.newton_euler(q, sc.qd, sc.qdd, p)
    s3, c3 = math.sin(q[2]), math.cos(q[2])
    R32 = np.array([[s3, c3, 0], [-c3, s3, 0], [0, 0, 1]])
    r3c3 = np.array([p.lc3, 0, 0])
    w, al = r.omega[2], r.alpha[2]
    want = R32.T @ r.a_c[1] + np.cross(al, r3c3) + np.cross(w, np.cross(w, r3c3))
    assert np.allclose(r.a_c[2], want, atol=1e-12)
    assert not np.allclose(r.a_c[2], R32 @ r.a_c[1] + np.cross(al, r3c3)
                           + np.cross(w, np.cross(w, r3c3)), atol=1e-3)
    assert math.isclose(r.a_c[2][0], -0.0407, abs_tol=1e-4)
    assert "R_2^3" in step_text("08", "The centre of mass of link 3")
    assert not sc.view.get("show_accelerations", True) and "newton_euler" not in sc.panels


# -- 09: backward recursion ----------------------------------------------------------------------

MOVING = ((0.4, 0.2, 0.5), (1.5, 0.3, -0.5), (2.0, 0.5, 1.0))


def _com_accelerations_world(q: tuple, qd: tuple, qdd: tuple, p: RPRParams) -> np.ndarray:
    """COM accelerations in frame 0 by central differences along q + q̇t + ½q̈t²."""
    h = 1e-4
    q, qd, qdd = map(np.array, (q, qd, qdd))
    x = [rpr_core.com_positions(q + qd * t + 0.5 * qdd * t * t, p) for t in (-h, 0.0, h)]
    return (x[0] - 2 * x[1] + x[2]) / (h * h)


def test_09_moving_state_values_and_the_reference_point_of_tau2() -> None:
    sc = step_scene("09", "About which point?")
    assert (sc.q, sc.qd, sc.qdd) == MOVING
    p = arm(sc)
    r = rpr_core.newton_euler(*MOVING, p)
    quoted = {"f3x": (r.f[2][0], 7.6437), "f3y": (r.f[2][1], 9.2318),
              "tau3z": (r.tau[2][2], 1.89136), "f2y": (r.f[1][1], -6.3998),
              "f2x": (r.f[1][0], 28.7697), "tau2z": (r.tau[1][2], 22.07),
              "tau1y": (r.tau[0][1], 26.918), "f1x": (r.f[0][0], 47.8409),
              "f1z": (r.f[0][2], 12.9152)}
    for name, (got, want) in quoted.items():
        assert math.isclose(got, want, abs_tol=6e-4), name
    assert np.allclose(r.a_c[2], (-0.0407, 3.1338, 0.0), atol=1e-4)  # quoted from lesson 08
    tau = rpr_core.inverse_dynamics(*MOVING, p)
    assert math.isclose(tau[1], 6.40, abs_tol=0.005) and math.isclose(tau[1], -r.f[1][1])
    # τ_2,z is the moment on links 2 and 3 about the base (o_1 = o_0), from their COM motion
    a = _com_accelerations_world(*MOVING, p)
    x = rpr_core.com_positions(MOVING[0], p)
    grav = np.array([0.0, -p.g, 0.0])
    w_dot = [MOVING[2][0], MOVING[2][0], MOVING[2][0] + MOVING[2][2]]
    inertia = (p.I1z, p.I2z, p.I3z)
    about_base = [np.cross(x[i], m * (a[i] - grav))[2] + inertia[i] * w_dot[i]
                  for i, m in enumerate((p.m1, p.m2, p.m3))]
    assert math.isclose(r.tau[1][2], about_base[1] + about_base[2], abs_tol=1e-5)
    assert math.isclose(r.tau[0][1], sum(about_base), abs_tol=1e-5)
    # link 1's own share, the next step's answer
    q1, qdd1 = MOVING[0][0], MOVING[2][0]
    share = (p.I1z + p.m1 * p.lc1 ** 2) * qdd1 + p.m1 * p.g * p.lc1 * math.cos(q1)
    assert math.isclose(r.tau[0][1] - r.tau[1][2], share, abs_tol=1e-12)
    assert math.isclose(share, 4.8478, abs_tol=1e-4)


def test_09_the_prismatic_actuator_supplies_minus_f2y() -> None:
    text = step_text("09", "Link 2, eqs. (34)-(38)")
    assert "supplies $-f_{2,y}$" in text and "actuator pushes" not in text
    sc = step_scene("09", "Link 3, eqs. (29)-(33)")
    assert not sc.view["show_forces"] and "newton_euler" not in sc.panels


# -- 10: u = τ -----------------------------------------------------------------------------------

def test_10_quoted_efforts_and_the_panels_that_tasks_need() -> None:
    p = RPRParams()
    sc = step_scene("10", "u equals")
    assert sc.qdd == (0.0, 0.0, 0.0)
    r = rpr_core.newton_euler(sc.q, sc.qd, sc.qdd, p)
    tau = rpr_core.inverse_dynamics(sc.q, sc.qd, sc.qdd, p)
    assert math.isclose(r.u[1], 5.4375, abs_tol=1e-4) and math.isclose(tau[1], r.u[1])
    Cqd = rpr_core.coriolis_matrix(sc.q, sc.qd, p) @ sc.qd
    assert math.isclose(Cqd[1], -4.1130, abs_tol=1e-4)
    sc = step_scene("10", "Coriolis torque")
    r = rpr_core.newton_euler(sc.q, sc.qd, sc.qdd, p)
    assert math.isclose(r.u[0], 23.282, abs_tol=1e-9)
    c = rpr_core.christoffel_symbols(sc.q, p)
    assert math.isclose(2 * c[0, 1, 0] * sc.qd[0] * sc.qd[1], 1.7, abs_tol=1e-12)
    # the step that asks for a q̈3 shows the State panel; the last one the Properties panel
    assert "state" in step_scene("10", "A joint that exerts nothing").panels
    assert "properties" in step_scene("10", "Why they agree").panels


# -- 11: free motion and end stops ---------------------------------------------------------------

def _simulate_scene(sc: Scene, duration: float) -> rpr_core.SimulationResult:
    assert sc.simulate is None or sc.simulate == {"source": "free"}
    return rpr_core.simulate(sc.q, sc.qd, duration, arm(sc))


def test_11_energy_stays_flat_for_the_whole_task() -> None:
    """'The energy plot stays flat': from the step's set-up, free, for the 3.2 s of its solution,
    no stroke event and E − E0 at round-off (an earlier set-up hit q2_max twice)."""
    les = find_lesson("11")
    sc = step_scene("11", "Energy is conserved")
    run = les.steps[0].task.solution.run
    r = _simulate_scene(sc, run + 1.0)
    assert r.events == [] and abs(r.energy - r.energy[0]).max() < 1e-7
    assert np.allclose(r.q[:, 1], arm(sc).q2_max)  # the slide rests on its outer stop
    assert np.ptp(r.q[:, 0]) > 0.5 and np.ptp(r.potential) > 1.0  # it swings: T and V trade
    assert "skew" not in step_text("11", "Energy is conserved")


def test_11_the_predicted_loss_and_what_the_stop_keeps() -> None:
    sc = step_scene("11", "Predict the loss")
    p = arm(sc)
    r = _simulate_scene(sc, 0.5)
    assert len(r.events) == 1 and math.isclose(r.events[0].energy_lost, 1.25, abs_tol=1e-9)
    assert np.allclose(r.events[0].qd_after, (1.0, 0.0, 0.0))
    sc = step_scene("11", "What the stop keeps")
    r = _simulate_scene(sc, 0.05)
    ev = r.events[0]
    D = rpr_core.inertia_matrix(ev.q, p)
    before, after = np.array(ev.qd_before), np.array(ev.qd_after)
    assert after[1] == 0.0 and not math.isclose(after[0], before[0], abs_tol=1e-3)
    assert np.allclose((D @ before)[[0, 2]], (D @ after)[[0, 2]], atol=1e-12)
    T = [0.5 * v @ D @ v for v in (before, after)]
    assert math.isclose(ev.energy_lost, T[0] - T[1], abs_tol=1e-12)
    assert 0 < ev.energy_lost < 0.5 * D[1, 1] * before[1] ** 2
    A = D[np.ix_([0, 2], [0, 2])]
    b = D[[0, 2], 1]
    schur = D[1, 1] - b @ np.linalg.solve(A, b)
    assert math.isclose(ev.energy_lost, 0.5 * schur * before[1] ** 2)


# -- 13: model errors ----------------------------------------------------------------------------

def test_13_plain_pd_sags_as_predicted_and_gravity_compensation_removes_it() -> None:
    sc = step_scene("13", "Plain PD sags")
    p, qr = arm(sc), np.array(sc.q)
    Kp, Kd = np.array([400.0, 400, 100]), np.array([40.0, 60, 10])
    r = rpr_core.simulate(qr, (0, 0, 0), 6.0, p, torque=lambda t, q, qd: Kp * (qr - q) - Kd * qd)
    e = qr - r.q[-1]
    assert r.events == [] and abs(r.qd[-1]).max() < 1e-6
    assert np.allclose(e, (0.0324, 0.0505, 0.0113), atol=1e-4)
    assert np.allclose(Kp * e, rpr_core.gravity_vector(r.q[-1], p), atol=1e-6)
    first = rpr_core.gravity_vector(qr, p) / Kp
    assert np.allclose(first, (0.0325, 0.0516, 0.0106), atol=1e-4)
    assert abs(e[1] - first[1]) < 0.05 * first[1]  # within the task's 5 % tolerance
    nxt = step_scene("13", "Gravity compensation removes")
    assert np.allclose(nxt.q, r.q[-1], atol=1e-4)  # it starts where plain PD left the arm


def test_13_computed_torque_with_a_10_percent_mass_error() -> None:
    p = RPRParams()
    model = p.replace(m3=0.9 * p.m3)
    sc = step_scene("13", "A computed torque with a wrong mass")
    goal = np.array(sc.q)
    g, g_hat = rpr_core.gravity_vector(goal, p), rpr_core.gravity_vector(goal, model)
    assert math.isclose(g[2] - g_hat[2], 0.1722, abs_tol=1e-4)
    Kp, Kd = np.full(3, 100.0), np.full(3, 20.0)

    def run(gain: float, m: RPRParams | None) -> np.ndarray:
        ref = rpr_core.QuinticReference((0, 0.1, 0), goal, 2.0)
        ct = rpr_core.ComputedTorque(ref, gain * Kp, gain * Kd, model=m)
        r = rpr_core.simulate((0, 0.1, 0), (0, 0, 0), 6.0, p, torque=ct)
        assert r.events == [] and abs(r.qd[-1]).max() < 1e-6
        return goal - r.q[-1]

    e = run(1.0, model)
    assert np.allclose(e, (0.00035, 0.0023, 0.0289), atol=1e-4) and np.argmax(abs(e)) == 2
    D_hat = rpr_core.inertia_matrix(goal - e, model)
    g_err = rpr_core.gravity_vector(goal - e, p) - rpr_core.gravity_vector(goal - e, model)
    assert np.allclose(e, np.linalg.solve(D_hat, g_err) / Kp, atol=1e-8)
    assert abs(run(1.0, None)).max() < 1e-8
    e4 = run(4.0, model)
    assert np.allclose(e4, (0.00009, 0.0006, 0.0072), atol=1e-4)
    assert np.allclose(e4 * 4, e, rtol=0.05)  # "about four times smaller"


def _run_setup(sc: Scene, duration: float,
               **changes: object) -> tuple[np.ndarray, rpr_core.SimulationResult]:
    """The step's own ``simulate`` set-up (with ``changes`` to its spec), run as the app runs
    it: through rpr_core.torque_spec on the step's arm. Returns the spec's goal minus the rest
    state."""
    from rpr_core.torque_spec import torque_from_spec

    assert sc.simulate is not None
    spec = {**sc.simulate, **changes}
    p = arm(sc)
    torque = torque_from_spec(spec, q_start=sc.q, params=p)
    r = rpr_core.simulate(sc.q, sc.qd, duration, p, torque=torque)
    assert r.events == [] and abs(r.qd[-1]).max() < 1e-6
    goal = spec["q_ref"] if "q_ref" in spec else spec["reference"]["q_goal"]
    return np.asarray(goal) - r.q[-1], r


def test_13_the_lesson_runs_plain_pd_and_shows_the_quoted_sag() -> None:
    sc = step_scene("13", "Watch plain PD sag")
    assert sc.simulate is not None and sc.simulate["source"] == "pd_plain"
    assert np.allclose(sc.q, step_scene("13", "Plain PD sags").q) and not any(sc.qd)
    assert sc.simulate["Kp"] == [400, 400, 100] and sc.simulate["Kd"] == [40, 60, 10]
    e, _ = _run_setup(sc, 6.0)
    assert np.allclose(e, (0.0324, 0.0505, 0.0113), atol=1e-4)
    assert np.allclose(step_scene("13", "Gravity compensation removes").q, sc.q - e, atol=1e-4)
    # the same arm, but with the lab's PD + gravity compensation: no sag
    e_pd, _ = _run_setup(sc, 6.0, source="pd")
    assert abs(e_pd).max() < 1e-6


def test_13_the_lesson_runs_the_wrong_model_and_shows_the_quoted_offset() -> None:
    sc = step_scene("13", "Watch the offset")
    assert sc.simulate is not None and sc.simulate["model"] == {"m3": 0.9}
    assert np.allclose(sc.q, (0, 0.1, 0)) and not any(sc.qd)  # lesson 12's quintic
    assert sc.simulate["reference"] == {"kind": "quintic", "q_goal": [1, 0.3, -0.5],
                                        "duration": 2}
    e, _ = _run_setup(sc, 6.0)
    assert np.allclose(e, (0.00035, 0.0023, 0.0289), atol=1e-4) and np.argmax(abs(e)) == 2
    exact = {k: v for k, v in sc.simulate.items() if k != "model"}
    e_exact, _ = _run_setup(dataclasses.replace(sc, simulate=exact), 6.0)
    assert abs(e_exact).max() < 1e-9  # "the same move arrives within 1e-9"
    e_one, _ = _run_setup(sc, 6.0, model={"m3": 1.0})  # the panel's "× 1"
    assert abs(e_one).max() < 1e-9
    e4, _ = _run_setup(sc, 6.0, Kp=[400] * 3, Kd=[80] * 3)
    assert np.allclose(e4, (0.00009, 0.0006, 0.0072), atol=1e-4)


# -- 14: formulas by hand ------------------------------------------------------------------------

def test_14_d13_minus_d33_is_the_joint_3_velocity_overlap() -> None:
    p = RPRParams()
    rng = np.random.default_rng(14)
    for _ in range(10):
        q = rng.uniform(-3, 3, 3)
        q[1] = rng.uniform(p.q2_min, p.q2_max)
        D = rpr_core.inertia_matrix(q, p)
        Jv3 = rpr_core.linear_jacobians(q, p)[2]
        v_o2 = (p.l1 + q[1]) * np.array([-math.sin(q[0]), math.cos(q[0]), 0.0])
        assert math.isclose(D[0, 2] - D[2, 2], p.m3 * v_o2 @ Jv3[:, 2], abs_tol=1e-12)
    q = (0.3, 0.1, math.pi / 2)
    Jv3 = rpr_core.linear_jacobians(q, p)[2]
    slide = np.array([math.cos(0.3), math.sin(0.3), 0.0])
    assert np.allclose(np.cross(Jv3[:, 2], slide), 0, atol=1e-12)  # along the slide at q3 = π/2


# -- the statements once found wrong stay gone --------------------------------------------------

WRONG = {
    "pushes link 3's centre of mass sideways": "03: sliding moves COM 3 along the slide",
    "always symmetric positive": "03: D is positive definite for the arms RPRParams accepts",
    "particular to this arm": "04: c121 + c112 = ∂d12/∂q1",
    "centrifugal pull outward": "07: −1.691 N is the inward effort",
    "is what the\nprismatic actuator pushes": "09: the actuator supplies −f2,y",
    "read it from either panel": "10: a number on screen is no question",
    "consequence of the skew-symmetry": "11: energy follows from the energy identity",
}


def test_the_wrong_statements_are_gone() -> None:
    from lessons import lesson_files

    text = "\n".join(p.read_text(encoding="utf-8") for p in lesson_files()).lower()
    for phrase, why in WRONG.items():
        assert phrase.lower() not in text, why
