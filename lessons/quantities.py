"""The live quantities a lesson can read: every named value of the arm at one state.

From the quantities at a state (``rpr_core.quantities``) and, while a simulation runs, its
bookkeeping, this module names every value a lesson may check. Names follow the seed,
1-based: ``d12`` is d_12 of eq. (6), ``c112`` the Christoffel symbol c_112 of eq. (11), ``C21`` the
entry C_21 of eq. (17), ``f2y`` the force component f_{2,y} of eq. (37), ``u2`` the actuated force
of eq. (45). Values are read lazily by group, so a check that reads ``d12`` costs one inertia-matrix
evaluation, not a Newton-Euler recursion.

Examples
--------
>>> from rpr_core import RPRParams
from rpr_core.newton_euler import NewtonEulerResult
>>> live = live_quantities((0.0, 0.1, 0.0), (0, 0, 0), (0, 0, 0), RPRParams())
>>> live["d22"] == RPRParams().m2 + RPRParams().m3
True
>>> "t" in live  # simulation values exist only while a simulation runs
False
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rpr_core import RPRParams
from rpr_core.newton_euler import NewtonEulerResult
from rpr_core.quantities import Quantities, quantities_at

__all__ = ["DESCRIPTIONS", "GROUPS", "NAMES", "SIM_NAMES", "SimValues", "live_quantities",
           "live_view"]

_IDX = ("1", "2", "3")
_XYZ = ("x", "y", "z")


def _matrix(prefix: str) -> list[str]:
    return [f"{prefix}{i}{j}" for i in _IDX for j in _IDX]


def _vector(prefix: str) -> list[str]:
    return [f"{prefix}{i}" for i in _IDX]


def _per_link(prefix: str, comps: Sequence[str] = _XYZ) -> list[str]:
    return [f"{prefix}{i}{c}" for i in _IDX for c in comps]


# Groups of names, each with what it is (shown by ``python -m lessons names`` and in README).
# name list, description (with unit and seed equation)
GROUPS: dict[str, tuple[list[str], str]] = {
    "state": (["q1", "q2", "q3", "qd1", "qd2", "qd3", "qdd1", "qdd2", "qdd3"],
              "joint positions q [rad, m, rad], velocities q̇ (qd) and accelerations q̈ (qdd)"),
    "params": (list(RPRParams.field_names()),
               "the arm's parameters (RPRParams): masses [kg], lengths [m], inertias [kg·m²], "
               "g [m/s²] (0 = horizontal plane), stroke q2_min, q2_max [m]"),
    "D": (_matrix("d"), "inertia matrix entries d_ij, eqs. (5)-(10) (d21 = d12, ...)"),
    "C": (_matrix("C"), "Coriolis/centrifugal matrix entries C_kj, eqs. (14)-(22)"),
    "christoffel": ([f"c{i}{j}{k}" for i in _IDX for j in _IDX for k in _IDX],
                    "Christoffel symbols c_ijk, eq. (11)"),
    "g": (_vector("g"), "gravity vector g(q) = ∂P/∂q, eq. (24) [N·m, N, N·m]"),
    "tau": (_vector("tau") + _vector("Dqdd") + _vector("Cqd"),
            "τ = D q̈ + C q̇ + g (eq. 25) [N·m, N, N·m], and its terms D q̈ (Dqdd) and C q̇ (Cqd)"),
    "energy": (["T", "V", "P", "E"],
               "kinetic energy T = ½ q̇ᵀDq̇, potential energy V = P (eq. 23), total E = T + V [J]"),
    "Ddot": (_matrix("Ddot") + _matrix("N"),
             "Ḋ = dD/dt entries (Ddot_ij) and N = Ḋ − 2C entries (N_ij), skew-symmetric"),
    "properties": (["eig1", "eig2", "eig3", "detD", "skew", "el_ne"],
                   "eigenvalues of D ascending (all > 0), det D, skew residual max|N + Nᵀ|, "
                   "Euler-Lagrange vs Newton-Euler residual max|τ − u|"),
    "jacobians": ([f"Jv{n}_{i}{j}" for n in _IDX for i in _IDX for j in _IDX]
                  + [f"Jw{n}_{i}{j}" for n in _IDX for i in _IDX for j in _IDX],
                  "velocity Jacobian entries: Jv2_12 is row 1, column 2 of J_v2, eq. (2); "
                  "Jw3_33 of J_ω3, eq. (1)"),
    "kinematics": (["xc1", "yc1", "xc2", "yc2", "xc3", "yc3",
                    "xo1", "yo1", "xo2", "yo2", "xo3", "yo3", "xe", "ye",
                    "vxc1", "vyc1", "vxc2", "vyc2", "vxc3", "vyc3", "w1", "w2", "w3"],
                   "in frame 0 [m, m/s, rad/s]: COM positions (xc1, yc1, ...), origins of DH "
                   "frames 1-3 (xo1 ... yo3; o2 is joint 3, o3 the end effector), end effector "
                   "(xe, ye), COM velocities J_v q̇ (vxc1, ...), link angular speeds J_ω q̇ "
                   "(w1, ...)"),
    "newton_euler": (_per_link("omega") + _per_link("alpha") + _per_link("ac")
                     + _per_link("ae") + _per_link("grav") + _per_link("f") + _per_link("tau")
                     + _per_link("fw") + _per_link("tauw") + ["a1t", "u1", "u2", "u3"],
                     "Newton-Euler, each in link i's DH frame: ω_i (omega1y), α_i (alpha), "
                     "a_c,i (ac, eqs. 27-28), a_e,i (ae), g_i (grav), f_i (f, eqs. 29-42), τ_i "
                     "(tau, about the origin of frame i−1); fw, tauw: f_i, τ_i in frame 0; "
                     "a1t = ã_1 of eq. (38); u = (τ_1y, −f_2y, τ_3z), eqs. (44)-(46)"),
    "simulation": (["t", "work", "E0", "dE", "lost", "drift", "events"],
                   "only while a simulation runs: time t [s], actuator work W = ∫q̇ᵀτ dt [J], "
                   "energy at start E0, change dE = E − E0, energy lost at end stops, "
                   "drift = dE − (work − lost) (zero up to solver error), number of end-stop "
                   "events"),
}

NAMES: tuple[str, ...] = tuple(n for names, _ in GROUPS.values() for n in names)
SIM_NAMES: frozenset[str] = frozenset(GROUPS["simulation"][0])
DESCRIPTIONS: dict[str, str] = {n: desc for names, desc in GROUPS.values() for n in names}
assert len(set(NAMES)) == len(NAMES), "quantity names must be unique"


@dataclass(frozen=True)
class SimValues:
    """Bookkeeping of a running simulation that lessons may check.

    Attributes
    ----------
    t : float
        Simulated time [s].
    work : float
        Actuator work ∫ q̇ᵀτ dt since the start [J].
    E0 : float
        Total energy T + V at the start [J].
    lost : float
        Kinetic energy removed at end-stop impacts so far [J], >= 0.
    events : int
        Number of end-stop events so far.
    """

    t: float
    work: float
    E0: float
    lost: float = 0.0
    events: int = 0


class _Live(Mapping[str, float]):
    """The named values of one ``Quantities`` (a read-only mapping name -> float), filled in
    group by group as they are read."""

    def __init__(self, x: Quantities, sim: SimValues | None) -> None:
        self.x = x
        self.sim = sim
        self._cache: dict[str, float] = {}
        self.done: set[str] = set()
        self.available = list(NAMES) if sim is not None else [
            n for n in NAMES if n not in SIM_NAMES]

    def __getitem__(self, name: str) -> float:
        if name in self._cache:
            return self._cache[name]
        group = _GROUP_OF.get(name)
        if group is None or (group == "simulation" and self.sim is None):
            raise KeyError(name)
        if group not in self.done:
            self.done.add(group)
            names = GROUPS[group][0]
            values = np.asarray(_VALUES[group](self.x, self.sim), dtype=float).ravel()
            self._cache.update(zip(names, values.tolist(), strict=True))
        return self._cache[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.available)

    def __len__(self) -> int:
        return len(self.available)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in _GROUP_OF and (
            self.sim is not None or name not in SIM_NAMES)


_GROUP_OF: dict[str, str] = {n: g for g, (names, _) in GROUPS.items() for n in names}


def _newton_euler(x: Quantities) -> list[Any]:
    """The seed's Newton-Euler names (a_e, the link-frame gravity g and ã_1 are the seed's)."""
    r = x.ne
    if not isinstance(r, NewtonEulerResult):
        raise ValueError("the Newton-Euler names of a lesson are the seed's arm's")
    return [r.omega, r.alpha, r.a_c, r.a_e, r.g, r.f, r.tau, r.f_world, r.tau_world, [x.a1t],
            r.u]


def _simulation(x: Quantities, s: SimValues | None) -> list[float]:
    assert s is not None
    dE = x.E - s.E0
    return [s.t, s.work, s.E0, dE, s.lost, dE - (s.work - s.lost), s.events]


def _flat(parts: Sequence[Any]) -> np.ndarray:
    return np.concatenate([np.ravel(p) for p in parts])


# Each group's values, in the order of its names in GROUPS, read off the quantities.
_VALUES: dict[str, Callable[[Quantities, SimValues | None], Any]] = {
    "state": lambda x, _: _flat([x.q, x.qd, x.qdd]),
    "params": lambda x, _: [getattr(x.params, n) for n in RPRParams.field_names()],
    "D": lambda x, _: x.D,
    "C": lambda x, _: x.C,
    "christoffel": lambda x, _: x.christoffel,
    "g": lambda x, _: x.g,
    "tau": lambda x, _: _flat([x.tau, x.Dqdd, x.Cqd]),
    "energy": lambda x, _: [x.T, x.V, x.V, x.E],
    "Ddot": lambda x, _: _flat([x.Ddot, x.N]),
    "properties": lambda x, _: _flat([x.eig, [x.detD, x.skew, x.el_ne]]),
    "jacobians": lambda x, _: _flat([x.Jv, x.Jw]),
    "kinematics": lambda x, _: _flat([x.com[:, :2], x.origins[:, :2], x.origins[2, :2],
                                      x.v_com[:, :2], x.w[:, 2]]),
    "newton_euler": lambda x, _: _flat(_newton_euler(x)),
    "simulation": _simulation,
}
assert set(_VALUES) == set(GROUPS)


def live_view(x: Quantities, sim: SimValues | None = None) -> Mapping[str, float]:
    """The named live quantities of ``x`` (``rpr_core.quantities``), as a lazily filled
    read-only mapping; with ``sim``, the names in :data:`SIM_NAMES` too."""
    return _Live(x, sim)


def live_quantities(q: Sequence[float], qd: Sequence[float], qdd: Sequence[float],
                    params: RPRParams, sim: SimValues | None = None) -> Mapping[str, float]:
    """Every named live quantity at one state, as a lazily computed read-only mapping.

    Parameters
    ----------
    q, qd, qdd : sequence of float, shape (3,)
        Joint positions [rad, m, rad], velocities and accelerations.
    params : RPRParams
    sim : SimValues, optional
        The running simulation's bookkeeping; without it the names in :data:`SIM_NAMES` are
        absent.

    Returns
    -------
    Mapping[str, float]
        Keys are the names in :data:`NAMES` (less :data:`SIM_NAMES` when ``sim`` is None).
    """
    return live_view(quantities_at(q, qd, qdd, params), sim)


# --- what the seed's equations and the app's panels have to do with the names ---------------
def _equations_of() -> dict[str, tuple[int, ...]]:
    """Seed equation numbers each live quantity comes from (coverage of tasks)."""
    out: dict[str, tuple[int, ...]] = {}
    for n in GROUPS["jacobians"][0]:
        out[n] = (1,) if n.startswith("Jw") else (2,)
    d_eq = {"11": 5, "12": 6, "21": 6, "13": 7, "31": 7, "22": 8, "23": 9, "32": 9, "33": 10}
    for n in GROUPS["D"][0]:
        out[n] = (3, 4, d_eq[n[1:]])
    for k, n in enumerate(GROUPS["C"][0]):
        out[n] = (12, 13, 14 + k)
    for n in GROUPS["christoffel"][0]:
        out[n] = (11,)
    for n in ("P", "V"):
        out[n] = (23,)
    for n in GROUPS["g"][0]:
        out[n] = (24,)
    for n in GROUPS["tau"][0]:
        out[n] = (25,)
    for link in _IDX:
        for c in _XYZ:
            for p in ("omega", "alpha", "grav", "ae", "fw", "tauw"):
                out[f"{p}{link}{c}"] = (26,)
    for c in _XYZ:
        out[f"ac1{c}"] = (26, 27)
        out[f"ac2{c}"] = (26, 27)  # the unnumbered a_c,2 between (27) and (28)
        out[f"ac3{c}"] = (26, 28)
        out[f"f3{c}"] = (29,)
        out[f"tau3{c}"] = (30,)
        out[f"f2{c}"] = (34,)
        out[f"tau2{c}"] = (35,)
        out[f"f1{c}"] = (39,)
        out[f"tau1{c}"] = (40,)
    out.update({"f3x": (29, 31), "f3y": (29, 32), "tau3z": (30, 33), "f2x": (34, 36),
                "f2y": (34, 37), "tau2z": (35, 38), "a1t": (38,), "f1x": (39, 41),
                "f1z": (39, 42), "tau1y": (40, 43), "u1": (44,), "u2": (45,), "u3": (46,)})
    return out


EQUATIONS_OF: dict[str, tuple[int, ...]] = _equations_of()

# The quantities a student reads off each panel of the app (its live numbers). The State and
# Parameters panels show the inputs; what a task asks for is never one of those.
INPUT_NAMES: frozenset[str] = frozenset(GROUPS["state"][0] + GROUPS["params"][0])
PANEL_SHOWS: dict[str, frozenset[str]] = {
    "state": frozenset(GROUPS["state"][0]),
    "params": frozenset(GROUPS["params"][0]),
    "euler_lagrange": frozenset(GROUPS["D"][0] + GROUPS["C"][0] + GROUPS["christoffel"][0]
                                + GROUPS["g"][0] + GROUPS["tau"][0] + ["P"]),
    "newton_euler": frozenset(_per_link("omega") + _per_link("alpha") + _per_link("ac")
                              + _per_link("f") + _per_link("tau")
                              + ["u1", "u2", "u3", "el_ne", "tau1", "tau2", "tau3"]),
    "properties": frozenset(["eig1", "eig2", "eig3", "skew", "T", "V", "E", "dE", "work",
                             "lost", "drift", "t"]),
    "simulation": frozenset(["t", "events"]),
    "lessons": frozenset(),
    "export": frozenset(),
}
# What a panel shows without a data-k key of its own, so ``hide`` cannot hide it there (the
# Newton-Euler panel prints τ of eq. (25) beside u, eqs. (44)-(46)).
UNHIDEABLE: dict[str, frozenset[str]] = {"newton_euler": frozenset(["tau1", "tau2", "tau3"])}
# The 3D view's layers that show a quantity (force and moment labels carry magnitudes).
VIEW_SHOWS: dict[str, frozenset[str]] = {
    "show_forces": frozenset(_per_link("f") + _per_link("fw") + ["u2"]),
    "show_moments": frozenset(_per_link("tau") + _per_link("tauw") + ["u1", "u3"]),
    "show_velocities": frozenset(GROUPS["kinematics"][0][14:20]),
    "show_accelerations": frozenset(_per_link("ac")),
}
