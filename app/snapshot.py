"""Everything the panels show at one state: the quantities at it and the simulation's report.

No physics here: the quantities are ``rpr_core.quantities``'s, each computed once per display
update when first read. A ``Snapshot`` is immutable, so panels can read it from the session's
update thread without locks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rpr_core.lab_state import LabState
from rpr_core.quantities import Quantities, joint_state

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


@dataclass(frozen=True, eq=False, kw_only=True)
class Snapshot(Quantities):
    """The quantities at ``state`` (``rpr_core.quantities.Quantities``: D, C, g, Dqdd, Cqd, tau,
    christoffel, ne, el_ne, eig, skew, T, V, E, ...) and what the simulation reports.

    Attributes
    ----------
    state : LabState
        The state shown.
    sim : SimInfo
    """

    state: LabState
    sim: SimInfo = field(default_factory=SimInfo)


def compute_snapshot(state: LabState, sim: SimInfo | None = None) -> Snapshot:
    """The quantities at ``state`` (each computed when a panel first reads it)."""
    n = state.arm.n
    return Snapshot(joint_state("q", state.q, n), joint_state("qd", state.qd, n),
                    joint_state("qdd", state.qdd, n), state.arm, state=state,
                    sim=sim or SimInfo())
