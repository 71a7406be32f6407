"""rpr_core.Arm against Pinocchio, and the textbook properties, for every preset and random arms.

Pinocchio's model is built from the DH table in tests/pinocchio_dh.py, independently of the
recursion in rpr_core/_arm_rnea.py. Compared: τ (rnea), D (crba), C q̇ (rnea with q̈ = 0 minus
g), g (computeGeneralizedGravity), q̈ (aba) and each link's force and moment (data.f). Then the
Euler-Lagrange form against the Newton-Euler one, the Christoffel symbols against central
differences of D, D ≻ 0 and symmetric, Ḋ − 2C skew, Ḋ against a difference of D along q̇.

Run as a script to print the largest relative differences to Pinocchio::

    python3 tests/test_arm_pinocchio.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run as a script: the repository
pin = pytest.importorskip("pinocchio")
from pinocchio_dh import link_wrenches_world, pinocchio_dh  # noqa: E402

from rpr_core import Arm  # noqa: E402

TOL = 1e-11  # relative to the largest magnitude of the reference (and at least 1)


def rel(got: np.ndarray, want: np.ndarray) -> float:
    """Largest difference, relative to the largest magnitude of ``want`` (at least 1)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    return float(np.abs(got - want).max() / max(1.0, float(np.abs(want).max())))


def pinocchio_differences(arm: Arm, states: list[tuple[np.ndarray, ...]]) -> dict[str, float]:
    """Largest relative difference of each quantity to Pinocchio over ``states``."""
    model = pinocchio_dh(arm)
    data = model.createData()
    worst: dict[str, float] = {}
    n = arm.n
    for q, qd, qdd in states:
        tau = pin.rnea(model, data, q, qd, qdd)
        pin.forwardKinematics(model, data, q)
        f_w, tau_w = link_wrenches_world(model, data, arm)
        g = pin.computeGeneralizedGravity(model, data, q)
        Cqd = pin.rnea(model, data, q, qd, np.zeros(n)) - g
        D = pin.crba(model, data, q)
        D = np.triu(D) + np.triu(D, 1).T
        qdd_aba = pin.aba(model, data, q, qd, tau)
        ne = arm.newton_euler(q, qd, qdd)
        found = {
            "tau (rnea)": rel(arm.inverse_dynamics(q, qd, qdd), tau),
            "D (crba)": rel(arm.inertia_matrix(q), D),
            "C qd": rel(arm.coriolis_matrix(q, qd) @ qd, Cqd),
            "g": rel(arm.gravity_vector(q), g),
            # q̈ in the metric of D (the backward error of the solve): an arm whose D is
            # nearly singular (parallel axes through one point) amplifies round-off in q̈ itself
            "qdd (aba)": rel(D @ arm.forward_dynamics(q, qd, tau), D @ qdd_aba),
            "f_i (data.f)": rel(ne.f_world, f_w),
            "tau_i (data.f)": rel(ne.tau_world, tau_w),
            "mass_and_bias": max(rel(arm.mass_and_bias(q, qd)[0], D),
                                 rel(arm.mass_and_bias(q, qd)[1], Cqd + g)),
        }
        for k, v in found.items():
            worst[k] = max(worst.get(k, 0.0), v)
    # the batched path on all the states at once
    Q, QD, QDD = (np.array(x) for x in zip(*states))
    want = np.array([pin.rnea(model, data, *s) for s in states])
    worst["tau batch"] = rel(arm.inverse_dynamics(Q, QD, QDD), want)
    return worst


def random_states(arm: Arm, rng: np.random.Generator, count: int) -> list[tuple[np.ndarray, ...]]:
    """States within the prismatic joints' strokes (angles and velocities of order 1)."""
    out = []
    for _ in range(count):
        q = rng.uniform(-math.pi, math.pi, arm.n)
        for i, lim in enumerate(arm.limits):
            if lim is not None:
                q[i] = rng.uniform(*lim)
            elif arm.joints[i].type == "P":
                q[i] = rng.uniform(-0.3, 0.3)
        out.append((q, rng.uniform(-2, 2, arm.n), rng.uniform(-3, 3, arm.n)))
    return out


# ---- random arms ---------------------------------------------------------------------------

_angle = st.one_of(st.sampled_from([0.0, math.pi / 2, -math.pi / 2, math.pi]),
                   st.floats(-math.pi, math.pi))
_length = st.floats(-0.5, 0.5)


@st.composite
def arms(draw: st.DrawFn) -> Arm:
    """Arms of 1-4 joints of random type, random DH rows (α too), COMs and PSD inertias."""
    n = draw(st.integers(1, 4))
    joints = [{"type": draw(st.sampled_from("RP")), "a": draw(_length), "alpha": draw(_angle),
               "d": draw(_length), "theta": draw(_angle)} for _ in range(n)]
    links = []
    for _ in range(n):
        A = np.array(draw(st.lists(st.floats(-0.3, 0.3), min_size=9, max_size=9))).reshape(3, 3)
        M = A @ A.T + np.eye(3) * draw(st.floats(1e-3, 0.05))
        links.append({"mass": draw(st.floats(0.1, 5.0)),
                      "com": [draw(st.floats(-0.3, 0.3)) for _ in range(3)],
                      "inertia": (0.5 * (M + M.T)).tolist()})
    g = [draw(st.floats(-10, 10)) for _ in range(3)]
    return Arm.from_dh(joints=joints, links=links, gravity=g, name="random")


SETTINGS = settings(max_examples=40, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("name", Arm.presets())
def test_presets_agree_with_pinocchio(name):
    arm = Arm.preset(name)
    states = random_states(arm, np.random.default_rng(11), 12)
    worst = pinocchio_differences(arm, states)
    assert max(worst.values()) < TOL, worst
    generic = Arm.from_dict(arm.to_dict())  # for "rpr": the traced kernels, not the seed's
    assert max(pinocchio_differences(generic, states).values()) < TOL


@SETTINGS
@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_random_arms_agree_with_pinocchio(arm, seed):
    worst = pinocchio_differences(arm, random_states(arm, np.random.default_rng(seed), 3))
    assert max(worst.values()) < TOL, worst


# ---- properties ------------------------------------------------------------------------------

def _properties(arm: Arm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
    D = arm.inertia_matrix(q)
    scale = max(1.0, float(np.abs(D).max()))
    assert np.array_equal(D, D.T)
    assert np.linalg.eigvalsh(D)[0] > 0.0
    ne = arm.newton_euler(q, qd, qdd)  # Euler-Lagrange against Newton-Euler
    assert rel(ne.u, arm.inverse_dynamics(q, qd, qdd)) < 1e-12
    c = arm.christoffel_symbols(q)
    assert np.allclose(c, np.swapaxes(c, 0, 1), rtol=0, atol=1e-12 * scale)
    h = 1e-5
    dD = np.empty((arm.n,) + D.shape)  # dD[i] = ∂D/∂q_i by central differences
    for i in range(arm.n):
        e = np.zeros(arm.n)
        e[i] = h
        dD[i] = (arm.inertia_matrix(q + e) - arm.inertia_matrix(q - e)) / (2 * h)
    c_fd = 0.5 * (np.einsum("ikj->ijk", dD) + np.einsum("jki->ijk", dD)
                  - np.einsum("kij->ijk", dD))
    assert np.abs(c - c_fd).max() < 1e-7 * scale
    Dd = arm.inertia_matrix_dot(q, qd)
    assert np.abs(Dd - np.einsum("ikj,i->kj", dD, qd)).max() < 1e-7 * scale
    N = Dd - 2 * arm.coriolis_matrix(q, qd)
    assert np.abs(N + N.T).max() < 1e-12 * scale * max(1.0, float(np.abs(qd).max()))
    T, _V = arm.energy(q, qd)
    assert math.isclose(T, 0.5 * qd @ D @ qd, rel_tol=1e-12, abs_tol=1e-14)


@pytest.mark.parametrize("name", Arm.presets())
def test_presets_properties(name):
    arm = Arm.preset(name)
    for q, qd, qdd in random_states(arm, np.random.default_rng(5), 5):
        _properties(arm, q, qd, qdd)


@SETTINGS
@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_random_arms_properties(arm, seed):
    for q, qd, qdd in random_states(arm, np.random.default_rng(seed), 2):
        _properties(arm, q, qd, qdd)


@pytest.mark.parametrize("name", Arm.presets())
def test_presets_inertia_is_positive_definite_over_the_joint_ranges(name):
    arm = Arm.preset(name)
    Q = np.array([s[0] for s in random_states(arm, np.random.default_rng(2), 2000)])
    for i, lim in enumerate(arm.limits):  # the strokes' ends too
        if lim is not None:
            Q[:2, i] = lim
    eig = np.linalg.eigvalsh(arm.inertia_matrix(Q))
    assert (eig[:, 0] > 1e-6 * eig[:, -1]).all()


def test_potential_energy_gives_the_gravity_vector():
    """g(q) = ∂P/∂q, by central differences of P, on every preset."""
    for name in Arm.presets():
        arm = Arm.preset(name)
        q = random_states(arm, np.random.default_rng(9), 1)[0][0]
        h = 1e-6
        dP = [(arm.energy(q + h * e, q)[1] - arm.energy(q - h * e, q)[1]) / (2 * h)
              for e in np.eye(arm.n)]
        assert np.allclose(dP, arm.gravity_vector(q), rtol=1e-7, atol=1e-7)


def main() -> None:
    """Print the largest relative differences to Pinocchio, over the presets and 200 arms."""
    rng = np.random.default_rng(2024)
    overall: dict[str, float] = {}
    for name in Arm.presets():
        arm = Arm.preset(name)
        for a in (arm, Arm.from_dict(arm.to_dict())):
            worst = pinocchio_differences(a, random_states(a, rng, 50))
            overall = {k: max(v, overall.get(k, 0.0)) for k, v in worst.items()}
        print(f"{name:16s} worst {max(worst.values()):.2e}")
    rand: dict[str, float] = {}
    for _ in range(200):
        arm = arms().example()
        worst = pinocchio_differences(arm, random_states(arm, rng, 5))
        rand = {k: max(v, rand.get(k, 0.0)) for k, v in worst.items()}
    print("presets:", {k: f"{v:.1e}" for k, v in overall.items()})
    print("200 random arms:", {k: f"{v:.1e}" for k, v in rand.items()})


if __name__ == "__main__":
    main()
