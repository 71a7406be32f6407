"""Live quantities of lessons (lessons/quantities.py), against the seed's printed formulas and
independent routes (finite differences, sums of terms), not against the library's own output."""

from __future__ import annotations

import math
from math import cos, sin
from pathlib import Path

import numpy as np
import pytest

import rpr_core
from lessons.quantities import DESCRIPTIONS, GROUPS, NAMES, SIM_NAMES, SimValues, live_quantities
from rpr_core import RPRParams

P = RPRParams(m1=2.3, m2=1.7, m3=0.9, l1=0.55, lc1=0.3, lc3=0.25, l3=0.45, I1z=0.05, I2z=0.03,
              I3z=0.02, g=9.81)
Q, QD, QDD = (0.4, 0.15, -0.7), (0.8, -0.3, 1.2), (1.5, 0.4, -2.0)


@pytest.fixture
def live() -> dict[str, float]:
    L = live_quantities(Q, QD, QDD, P)
    return {n: L[n] for n in L}


def test_every_name_is_present_without_simulation_values(live: dict[str, float]) -> None:
    assert set(live) == set(NAMES) - SIM_NAMES
    assert all(math.isfinite(v) for v in live.values())


def test_state_and_params(live: dict[str, float]) -> None:
    assert (live["q1"], live["q2"], live["q3"]) == Q
    assert (live["qd1"], live["qdd3"]) == (QD[0], QDD[2])
    for name in RPRParams.field_names():
        assert live[name] == getattr(P, name)


def test_inertia_entries_typed_from_the_seed(live: dict[str, float]) -> None:
    q1, q2, q3 = Q
    m1, m2, m3, l1, lc1, lc3 = P.m1, P.m2, P.m3, P.l1, P.lc1, P.lc3
    d11 = (P.I1z + P.I2z + P.I3z + l1**2 * m2 + l1**2 * m3 + lc1**2 * m1 + lc3**2 * m3
           + m2 * q2**2 + m3 * q2**2 + 2 * l1 * m2 * q2 + 2 * l1 * m3 * q2
           + 2 * l1 * lc3 * m3 * cos(q3) + 2 * lc3 * m3 * q2 * cos(q3))  # (5)
    assert live["d11"] == pytest.approx(d11, rel=1e-13)
    assert live["d12"] == live["d21"] == pytest.approx(-lc3 * m3 * sin(q3), rel=1e-13)  # (6)
    assert live["d22"] == pytest.approx(m2 + m3, rel=1e-15)  # (8)
    assert live["d33"] == pytest.approx(P.I3z + lc3**2 * m3, rel=1e-15)  # (10)


def test_coriolis_gravity_and_energy_typed_from_the_seed(live: dict[str, float]) -> None:
    q1, q2, q3 = Q
    qd1, qd2, qd3 = QD
    m1, m2, m3, l1, lc1, lc3, g = P.m1, P.m2, P.m3, P.l1, P.lc1, P.lc3, P.g
    assert live["C12"] == pytest.approx(
        qd1 * (l1 * m2 + l1 * m3 + m2 * q2 + m3 * q2 + lc3 * m3 * cos(q3)), rel=1e-13)  # (15)
    assert live["C23"] == pytest.approx(-lc3 * m3 * cos(q3) * (qd1 + qd3), rel=1e-13)  # (19)
    assert live["C22"] == 0.0 and live["C33"] == 0.0  # (18), (22)
    assert live["g2"] == pytest.approx((m2 + m3) * g * sin(q1), rel=1e-13)  # (24)
    assert live["g3"] == pytest.approx(m3 * g * lc3 * cos(q1 + q3), rel=1e-13)
    P_seed = (m1 * g * lc1 * sin(q1) + m2 * g * (l1 + q2) * sin(q1)
              + m3 * g * (sin(q1) * (l1 + q2) + lc3 * sin(q1 + q3)))  # (23)
    assert live["V"] == live["P"] == pytest.approx(P_seed, rel=1e-13)
    assert live["E"] == pytest.approx(live["T"] + live["V"], rel=1e-15)
    D = np.array([[live[f"d{i}{j}"] for j in "123"] for i in "123"])
    assert live["T"] == pytest.approx(0.5 * np.array(QD) @ D @ np.array(QD), rel=1e-13)


def test_christoffel_symbols_by_finite_differences_of_D(live: dict[str, float]) -> None:
    h = 1e-6

    def dD(k: int) -> np.ndarray:
        e = np.zeros(3)
        e[k] = h
        return (rpr_core.inertia_matrix(np.array(Q) + e, P)
                - rpr_core.inertia_matrix(np.array(Q) - e, P)) / (2 * h)

    grads = [dD(k) for k in range(3)]
    for i in range(3):
        for j in range(3):
            for k in range(3):
                c = 0.5 * (grads[i][k, j] + grads[j][k, i] - grads[k][i, j])  # eq. (11)
                assert live[f"c{i + 1}{j + 1}{k + 1}"] == pytest.approx(c, abs=1e-7)


def test_tau_is_the_sum_of_its_terms_and_equals_newton_euler_u(live: dict[str, float]) -> None:
    for i in "123":
        assert live[f"tau{i}"] == pytest.approx(
            live[f"Dqdd{i}"] + live[f"Cqd{i}"] + live[f"g{i}"], rel=1e-12)
        assert live[f"u{i}"] == pytest.approx(live[f"tau{i}"], rel=1e-12)
    assert live["u2"] == -live["f2y"]  # eq. (45)
    assert live["u1"] == live["tau1y"] and live["u3"] == live["tau3z"]
    assert live["el_ne"] < 1e-12


def test_properties(live: dict[str, float]) -> None:
    assert 0 < live["eig1"] <= live["eig2"] <= live["eig3"]
    assert live["detD"] == pytest.approx(live["eig1"] * live["eig2"] * live["eig3"], rel=1e-10)
    for i in "123":
        for j in "123":
            assert live[f"N{i}{j}"] == pytest.approx(-live[f"N{j}{i}"], abs=1e-12)
    assert live["skew"] < 1e-12
    # Ḋ by a finite difference along q̇
    h = 1e-6
    Dp = rpr_core.inertia_matrix(np.array(Q) + h * np.array(QD), P)
    Dm = rpr_core.inertia_matrix(np.array(Q) - h * np.array(QD), P)
    assert live["Ddot12"] == pytest.approx(((Dp - Dm) / (2 * h))[0, 1], abs=1e-7)


def test_kinematics_from_the_geometry(live: dict[str, float]) -> None:
    q1, q2, q3 = Q
    d = P.l1 + q2
    assert (live["xo1"], live["yo1"]) == pytest.approx((0.0, 0.0), abs=1e-15)
    assert (live["xo2"], live["yo2"]) == pytest.approx((d * cos(q1), d * sin(q1)), rel=1e-13)
    ee = (d * cos(q1) + P.l3 * cos(q1 + q3), d * sin(q1) + P.l3 * sin(q1 + q3))
    assert (live["xe"], live["ye"]) == pytest.approx(ee, rel=1e-13)
    assert (live["xo3"], live["yo3"]) == pytest.approx(ee, rel=1e-13)
    assert (live["xc3"], live["yc3"]) == pytest.approx(
        (d * cos(q1) + P.lc3 * cos(q1 + q3), d * sin(q1) + P.lc3 * sin(q1 + q3)), rel=1e-13)
    assert live["Jv2_12"] == pytest.approx(cos(q1), rel=1e-15)  # eq. (2)
    assert live["Jw3_33"] == 1.0 and live["Jw2_33"] == 0.0  # eq. (1)
    assert live["w3"] == pytest.approx(QD[0] + QD[2], rel=1e-15)
    # COM velocity by a finite difference of the COM position along q̇
    h = 1e-6
    cp = rpr_core.com_positions(np.array(Q) + h * np.array(QD), P)[2]
    cm = rpr_core.com_positions(np.array(Q) - h * np.array(QD), P)[2]
    v = (cp - cm) / (2 * h)
    assert (live["vxc3"], live["vyc3"]) == pytest.approx((v[0], v[1]), abs=1e-8)


def test_newton_euler_closed_forms(live: dict[str, float]) -> None:
    q1, q2, q3 = Q
    qd1, qd2, qd3 = QD
    qdd1, qdd2, qdd3 = QDD
    assert live["omega1y"] == qd1 and live["omega3z"] == pytest.approx(qd1 + qd3)
    assert (live["ac1x"], live["ac1z"]) == pytest.approx(
        (P.lc1 * qdd1, -P.lc1 * qd1**2), rel=1e-13)  # eq. (27)
    a1t = qdd1 * (P.l1 + q2) + 2 * qd1 * qd2
    assert live["a1t"] == pytest.approx(a1t, rel=1e-15)
    assert live["ac2y"] == pytest.approx((P.l1 + q2) * qd1**2 - qdd2, rel=1e-13)
    f3x = P.m3 * (cos(q3) * ((-P.l1 - q2) * qd1**2 + qdd2) - P.lc3 * (qd1 + qd3) ** 2
                  + P.g * sin(q1 + q3) + sin(q3) * a1t)  # eq. (31)
    assert live["f3x"] == pytest.approx(f3x, rel=1e-12)


def test_simulation_values_and_drift() -> None:
    sim = SimValues(t=1.5, work=0.7, E0=3.0, lost=0.2, events=2)
    L = live_quantities(Q, QD, QDD, P, sim)
    T, V = rpr_core.energy(Q, QD, P)
    assert L["t"] == 1.5 and L["events"] == 2 and L["lost"] == 0.2
    assert L["dE"] == pytest.approx(T + V - 3.0)
    assert L["drift"] == pytest.approx(T + V - 3.0 - (0.7 - 0.2))
    assert "t" in L and set(L) == set(NAMES)
    without = live_quantities(Q, QD, QDD, P)
    assert "t" not in without
    with pytest.raises(KeyError):
        without["t"]


def test_values_are_computed_lazily_by_group() -> None:
    L = live_quantities(Q, QD, QDD, P)
    L["d12"]
    assert L.done == {"D"}  # type: ignore[attr-defined]
    with pytest.raises(KeyError):
        L["no_such_name"]


@pytest.mark.parametrize("bad", [(0.0, 0.1), (0.0, math.nan, 0.0), (0.0, math.inf, 0.0)])
def test_bad_state(bad: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match="q must be 3 finite numbers"):
        live_quantities(bad, QD, QDD, P)


def test_every_quantity_is_documented_for_authors() -> None:
    readme = (Path(__file__).resolve().parents[1] / "lessons" / "README.md").read_text()
    for group, (names, _) in GROUPS.items():
        assert f"`{names[0]}`" in readme, f"README does not document the {group} quantities"
    assert set(DESCRIPTIONS) == set(NAMES)


def test_the_names_are_a_view_of_one_quantities_object() -> None:
    """The Lessons panel reads the display's quantities: a name reads the group it belongs to
    off the same object, computed once for both."""
    from lessons.quantities import live_view
    from rpr_core.quantities import quantities_at

    x = quantities_at(Q, QD, QDD, P)
    L = live_view(x)
    assert L["d12"] == x.D[0, 1] and L["C23"] == x.C[1, 2] and L["f2y"] == x.ne.f[1, 1]
    assert L["vxc3"] == x.v_com[2, 0] and L["tau1"] == x.tau[0] and L["E"] == x.E
    assert vars(x)["D"] is x.D  # the view's D is the object's, not a second evaluation
    assert set(L) == set(live_quantities(Q, QD, QDD, P))
