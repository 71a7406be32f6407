"""The names a lesson on another arm than the seed's RPR may read (front matter ``arm: name``).

The seed's RPR keeps its own names (``lessons.quantities``: its parameters ``m1 ... I3z``, its
Newton-Euler intermediates, ``a1t``). For any other arm (``rpr_core.Arm``, e.g. the preset
``planar-rr``, the two-link planar elbow of Spong et al. Sec. 7.4.2) this module names, in one
place, what a lesson reads and what a student's formula may use:

- state: ``q1 .. qn``, ``qd1 ..``, ``qdd1 ..``; and ``s1 = sin q1``, ``c1 = cos q1``, ``s12 =
  sin(q1 + q2)``, ``c12 = cos(q1 + q2)`` (every pair i < j), the book's shorthand;
- parameters from the arm's description, per link i: ``m<i>`` its mass [kg], ``a<i>`` the DH link
  length a_i [m], ``lc<i> = a_i + com_x`` the distance from joint i to COM i along the link's x
  axis [m] (the COM lies at ``com`` in frame i, at the far end of link i), ``I<i>`` the inertia
  about the COM, zz entry [kg·m²]; and ``g`` the magnitude of gravity [m/s²];
- live quantities: ``dij`` (D(q)), ``Cij`` (C(q, q̇)), ``cijk`` (Christoffel symbols), ``gi`` (the
  gravity vector g(q) = ∂P/∂q), ``taui``, ``Dqddi``, ``Cqdi`` (τ = D q̈ + C q̇ + g and its terms),
  ``T V P E`` (energies [J]), ``eig1 ..`` (eigenvalues of D, ascending) and ``detD``; indices 1..n.

Examples
--------
>>> from rpr_core import Arm
>>> elbow = Arm.preset("planar-rr")
>>> sorted(n for n in arm_input_names(elbow) if n.startswith(("a", "lc")))
['a1', 'a2', 'lc1', 'lc2']
>>> live = arm_live(elbow, (0.3, 0.5), (0, 0), (0, 0))
>>> round(live["d22"] - (live["m2"] * live["lc2"] ** 2 + live["I2"]), 12)
0.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import lru_cache

import numpy as np

from rpr_core import Arm

__all__ = ["DEFAULT_ARM", "arm_formula_names", "arm_input_names", "arm_live", "arm_names",
           "arm_parameters", "lesson_arm"]

DEFAULT_ARM = "rpr"  # the seed's arm: a lesson without ``arm:`` is on it


def lesson_arm(name: str) -> Arm:
    """The preset arm a lesson names (``ValueError`` naming the known presets otherwise)."""
    return Arm.preset(name)


def arm_parameters(arm: Arm) -> dict[str, float]:
    """The arm's parameters by their simple names (see the module docstring): m<i>, a<i>,
    lc<i> = a_i + com_x (joint i to COM i), I<i> (zz about the COM), g = |gravity|."""
    out: dict[str, float] = {}
    for i, (joint, link) in enumerate(zip(arm.joints, arm.links, strict=True), start=1):
        out[f"m{i}"] = float(link.mass)
        out[f"a{i}"] = float(joint.a)
        out[f"lc{i}"] = float(joint.a + link.com[0])
        out[f"I{i}"] = float(link.inertia[2][2])
    out["g"] = float(math.sqrt(sum(x * x for x in arm.gravity)))
    return out


def _trig_names(n: int) -> list[str]:
    pairs = [f"{i}{j}" for i in range(1, n + 1) for j in range(i + 1, n + 1)]
    return ([f"{p}{i}" for p in "sc" for i in range(1, n + 1)]
            + [f"{p}{ij}" for p in "sc" for ij in pairs])


def _state_names(n: int) -> list[str]:
    return [f"{p}{i}" for p in ("q", "qd", "qdd") for i in range(1, n + 1)]


@lru_cache(maxsize=64)
def arm_input_names(arm: Arm) -> frozenset[str]:
    """What a student's formula may read on ``arm``: the state, its sines and cosines, the
    parameters (the module docstring lists them)."""
    return frozenset(_state_names(arm.n) + _trig_names(arm.n) + list(arm_parameters(arm)))


def arm_formula_names(arm: Arm) -> tuple[str, ...]:
    """:func:`arm_input_names`, sorted (the names a formula answer is typed in)."""
    return tuple(sorted(arm_input_names(arm)))


def _quantity_names(n: int) -> list[str]:
    idx = range(1, n + 1)
    mat = [f"{i}{j}" for i in idx for j in idx]
    return ([f"d{ij}" for ij in mat] + [f"C{ij}" for ij in mat]
            + [f"c{i}{j}{k}" for i in idx for j in idx for k in idx]
            + [f"{p}{i}" for p in ("g", "tau", "Dqdd", "Cqd") for i in idx]
            + ["T", "V", "P", "E"] + [f"eig{i}" for i in idx] + ["detD"])


@lru_cache(maxsize=64)
def arm_names(arm: Arm) -> frozenset[str]:
    """Every name a lesson on ``arm`` may read: inputs and live quantities (module docstring)."""
    return arm_input_names(arm) | frozenset(_quantity_names(arm.n))


def arm_live(arm: Arm, q: Sequence[float], qd: Sequence[float],
             qdd: Sequence[float]) -> Mapping[str, float]:
    """The named values of ``arm`` at one state (every name of :func:`arm_names`).

    Parameters
    ----------
    arm : rpr_core.Arm
    q, qd, qdd : sequence of float, shape (n,)
        Joint positions, velocities and accelerations.

    Returns
    -------
    Mapping[str, float]
        From ``arm.inertia_matrix``, ``coriolis_matrix``, ``christoffel_symbols``,
        ``gravity_vector``, ``energy`` (Spong et al. Ch. 7: τ = D(q) q̈ + C(q, q̇) q̇ + g(q)).
    """
    n = arm.n
    qv, qdv, qddv = (np.asarray(v, dtype=float).reshape(n) for v in (q, qd, qdd))
    D = arm.inertia_matrix(qv)
    C = arm.coriolis_matrix(qv, qdv)
    g = arm.gravity_vector(qv)
    T, V = arm.energy(qv, qdv)
    Dqdd, Cqd = D @ qddv, C @ qdv
    values = np.concatenate([D.ravel(), C.ravel(), arm.christoffel_symbols(qv).ravel(), g,
                             Dqdd + Cqd + g, Dqdd, Cqd, [T, V, V, T + V],
                             np.linalg.eigvalsh(D), [np.linalg.det(D)]])
    out = dict(zip(_quantity_names(n), (float(x) for x in values), strict=True))
    out.update(zip(_state_names(n), (float(x) for x in np.concatenate([qv, qdv, qddv])),
                   strict=True))
    trig = [math.sin(x) for x in qv] + [math.cos(x) for x in qv]
    pairs = [qv[i] + qv[j] for i in range(n) for j in range(i + 1, n)]
    trig += [math.sin(x) for x in pairs] + [math.cos(x) for x in pairs]
    out.update(zip(_trig_names(n), trig, strict=True))
    out.update(arm_parameters(arm))
    return out
