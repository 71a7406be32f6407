"""Everything the panels show at one state, computed once per display update from rpr_core.

No physics here: each field is one rpr_core call. A ``Snapshot`` is immutable, so panels can read
it from the session's update thread without locks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

import rpr_core
from rpr_core.lab_state import LabState

__all__ = ["SimInfo", "Snapshot", "compute_snapshot"]


@dataclass(frozen=True)
class SimInfo:
    """What the simulation reports at this display update."""

    running: bool = False  # playing (not paused)
    active: bool = False  # a simulator exists (running or paused)
    t: float = 0.0  # [s]
    work: float = 0.0  # actuator work since start [J]
    energy0: float = 0.0  # E at start [J]
    energy_lost: float = 0.0  # at end-stop impacts [J]
    events: int = 0
    error: str | None = None
    source: str = "free"
    # Simulated seconds per wall-clock second while the solver cannot keep up with the display
    # (it ran out of its per-frame budget recently), else None.
    rate: float | None = None
    solver: str = ""  # the ODE solver in use (LSODA once it took over a stiff motion)


@dataclass(frozen=True)
class Snapshot:
    """The live quantities at ``state`` (seed notation; arrays are read-only copies).

    Attributes
    ----------
    D : ndarray, shape (3, 3)
        Inertia matrix, eqs. (4)-(10).
    C : ndarray, shape (3, 3)
        Coriolis matrix, eqs. (13)-(22).
    g : ndarray, shape (3,)
        Gravity vector, eq. (24) [N·m, N, N·m].
    Dqdd, Cqd : ndarray, shape (3,)
        The terms D q̈ and C q̇ of eq. (25).
    tau : ndarray, shape (3,)
        τ = D q̈ + C q̇ + g, eq. (25).
    christoffel : ndarray, shape (3, 3, 3)
        c_ijk (0-based indices), eq. (11).
    ne : rpr_core.NewtonEulerResult
        The recursion, eqs. (26)-(46).
    el_ne : float
        max |τ − u| [N·m or N].
    eig : ndarray, shape (3,)
        Eigenvalues of D.
    skew : float
        max |N + Nᵀ| with N = Ḋ − 2C.
    T, V : float
        Kinetic and potential energy [J].
    """

    state: LabState
    D: np.ndarray
    C: np.ndarray
    g: np.ndarray
    Dqdd: np.ndarray
    Cqd: np.ndarray
    tau: np.ndarray
    christoffel: np.ndarray
    ne: Any
    el_ne: float
    eig: np.ndarray
    skew: float
    T: float
    V: float
    sim: SimInfo = field(default_factory=SimInfo)

    @property
    def E(self) -> float:
        """Total energy T + V [J]."""
        return self.T + self.V


def _ro(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def compute_snapshot(state: LabState, sim: SimInfo | None = None) -> Snapshot:
    """All live quantities at ``state``."""
    p = state.params
    q, qd, qdd = np.array(state.q), np.array(state.qd), np.array(state.qdd)
    D = rpr_core.inertia_matrix(q, p)
    C = rpr_core.coriolis_matrix(q, qd, p)
    g = rpr_core.gravity_vector(q, p)
    Dqdd, Cqd = D @ qdd, C @ qd
    ne = rpr_core.newton_euler(q, qd, qdd, p)
    tau = Dqdd + Cqd + g
    T, V = rpr_core.energy(q, qd, p)
    return Snapshot(
        state=state, D=_ro(D), C=_ro(C), g=_ro(g), Dqdd=_ro(Dqdd), Cqd=_ro(Cqd), tau=_ro(tau),
        christoffel=_ro(rpr_core.christoffel_symbols(q, p)), ne=ne,
        el_ne=float(np.abs(tau - ne.u).max()),
        eig=_ro(rpr_core.inertia_eigenvalues(q, p)),
        skew=float(rpr_core.skew_residual(q, qd, p)), T=float(T), V=float(V),
        sim=sim or SimInfo(),
    )
