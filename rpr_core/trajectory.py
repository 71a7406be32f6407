"""Simulated trajectories: the result of ``rpr_core.simulate`` (``SimulationResult``, with its
end-stop impacts, ``StrokeEvent``) and its export and import as CSV (one row per sample) and JSON
(everything).

Numbers are written with Python's shortest round-trip ``repr``, so reading a file back gives the
very same floats.

Examples
--------
>>> from rpr_core import RPRParams, simulate
>>> r = simulate([0.0, 0.2, 0.0], [1.0, 0.0, 0.0], 0.02, RPRParams(g=0.0))
>>> to_csv(r).splitlines()[0]
't,q1,q2,q3,qd1,qd2,qd3,tau1,tau2,tau3,T,V'
>>> bool((from_json(to_json(r)).q == r.q).all())
True
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from rpr_core._validate import finite_float
from rpr_core.arm import Arm
from rpr_core.params import RPRParams

__all__ = ["CSV_COLUMNS", "JSON_FORMAT", "SimulationResult", "StrokeEvent", "csv_columns",
           "from_json", "read_csv", "to_csv", "to_json"]

CSV_COLUMNS = ("t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "tau1", "tau2", "tau3", "T", "V")
JSON_FORMAT = "rpr-lab-trajectory"
_JSON_VERSION = 1
_ARRAYS = ("t", "q", "qd", "qdd", "tau", "kinetic", "potential", "work", "dissipated")
Vec3 = tuple[float, float, float]
Vec = tuple[float, ...]
_MAX_JOINTS = 4


def csv_columns(n: int = 3) -> tuple[str, ...]:
    """The CSV header of a trajectory of an arm of n joints (``CSV_COLUMNS`` for n = 3)."""
    def names(prefix: str) -> list[str]:
        return [f"{prefix}{i + 1}" for i in range(n)]
    return ("t", *names("q"), *names("qd"), *names("tau"), "T", "V")


def _floats(name: str, value: Any) -> Vec:
    """A list of 1..4 finite numbers (a joint vector of a file) as floats."""
    if not isinstance(value, (list, tuple)) or not 1 <= len(value) <= _MAX_JOINTS:
        raise ValueError(f"{name} must be a list of 1 to {_MAX_JOINTS} numbers (got {value!r})")
    got = [finite_float(v) for v in value]
    if None in got:
        raise ValueError(f"{name} must hold finite numbers (got {value!r})")
    return tuple(got)  # type: ignore[arg-type]


def _joint_of(limit: str) -> Optional[int]:
    """The joint index a stop's name gives: ``"q2_max"`` -> 1; None if it gives none."""
    head, _, side = limit.partition("_")
    if side in ("min", "max") and head[:1] == "q" and head[1:].isdigit():
        return int(head[1:]) - 1
    return None


@dataclass(frozen=True)
class StrokeEvent:
    """An impact of a prismatic joint on one of its end stops.

    Attributes
    ----------
    t : float
        Time of the impact [s].
    limit : str
        The stop: ``"q{i}_min"`` or ``"q{i}_max"`` for joint i (counted from 1); the RPR's
        ``"q2_min"`` or ``"q2_max"``.
    energy_lost : float
        Kinetic energy removed by the inelastic impact [J], >= 0.
    q : tuple of n floats
        Joint positions at the impact, the joint clamped to the limit.
    qd_before, qd_after : tuple of n floats
        Joint velocities just before and just after the impact (``qd_after[joint] == 0``).
    joint : int
        Index (from 0) of the joint that hit its stop: the RPR's prismatic joint is 1. Defaults
        to the one ``limit`` names.
    """

    t: float
    limit: str
    energy_lost: float
    q: Vec = (0.0, 0.0, 0.0)
    qd_before: Vec = (0.0, 0.0, 0.0)
    qd_after: Vec = (0.0, 0.0, 0.0)
    joint: Optional[int] = None

    def __post_init__(self) -> None:
        if self.joint is None:
            object.__setattr__(self, "joint", _joint_of(self.limit))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"t": self.t, "limit": self.limit, "energy_lost": self.energy_lost,
                "q": list(self.q), "qd_before": list(self.qd_before),
                "qd_after": list(self.qd_after), "joint": self.joint}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StrokeEvent:
        """Inverse of :meth:`to_dict`."""
        joint = d.get("joint")
        return cls(float(d["t"]), str(d["limit"]), float(d["energy_lost"]),
                   _floats("q", d["q"]), _floats("qd_before", d["qd_before"]),
                   _floats("qd_after", d["qd_after"]), None if joint is None else int(joint))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Sampled trajectory returned by :func:`rpr_core.simulate`.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    q, qd, qdd : ndarray, shape (N, n)
        Joint positions (the RPR: [rad, m, rad]), velocities and accelerations (q̈_i = 0 while
        joint i rests on a stop).
    tau : ndarray, shape (N, n)
        Actuator efforts (the RPR: τ1 [N·m], f2 [N], τ3 [N·m]); the end-stop reactions are not
        included.
    kinetic, potential : ndarray, shape (N,)
        T and V (seed eq. (23)) [J].
    work : ndarray, shape (N,)
        Actuator work W(t) = ∫₀ᵗ q̇ᵀτ dt [J].
    dissipated : ndarray, shape (N,)
        Kinetic energy removed at end-stop impacts up to t [J].
    events : list of StrokeEvent
        End-stop impacts, in time order.
    params : RPRParams or None
        The seed's RPR simulated, or None for another arm (see ``arm``).
    info : dict
        Solver settings and statistics (``method``, ``rtol``, ``atol``, ``nfev``, ``nsteps``).
    arm : Arm or None
        The Arm simulated when the simulation was given one (None when given an RPRParams).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    work: np.ndarray
    dissipated: np.ndarray
    events: list[StrokeEvent]
    params: Optional[RPRParams]
    info: dict[str, Any] = field(default_factory=dict)
    arm: Optional[Arm] = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[-1])

    @property
    def energy(self) -> np.ndarray:
        """Total energy E = T + V [J], shape (N,)."""
        return self.kinetic + self.potential

    @property
    def energy_residual(self) -> np.ndarray:
        """E(t) − E(0) − W(t) + dissipated(t) [J], shape (N,): zero up to solver error."""
        E = self.energy
        return E - E[0] - self.work + self.dissipated

    def to_csv(self, path: Any = None) -> str:
        """CSV text (header ``t,q1,q2,q3,qd1,qd2,qd3,tau1,tau2,tau3,T,V``); also written to
        ``path`` if given. See :func:`to_csv`."""
        return to_csv(self, path)

    def to_json(self, path: Any = None) -> str:
        """JSON text of every array, the events and the parameters; also written to ``path`` if
        given. See :func:`to_json`."""
        return to_json(self, path)

    @classmethod
    def from_json(cls, text: str) -> SimulationResult:
        """Inverse of :meth:`to_json` (exact)."""
        return from_json(text)


def _table(result: SimulationResult) -> np.ndarray:
    return np.column_stack([result.t, result.q, result.qd, result.tau,
                            result.kinetic, result.potential])


def to_csv(result: SimulationResult, path: Any = None) -> str:
    """The trajectory as CSV text: header ``t,q1,q2,q3,qd1,qd2,qd3,tau1,tau2,tau3,T,V`` (for n
    joints ``t,q1..qn,qd1..qdn,tau1..taun,T,V``, :func:`csv_columns`).

    Units: t [s], q1, q3 [rad], q2 [m] (another arm: rad or m per joint), velocities per
    second, tau1, tau3 [N·m], tau2 [N], T, V [J]. If ``path`` is given the text is also written
    there.
    """
    lines = [",".join(csv_columns(result.n))]
    lines += [",".join(map(repr, row)) for row in _table(result).tolist()]
    text = "\n".join(lines) + "\n"
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


def read_csv(source: Any) -> dict[str, np.ndarray]:
    """Read CSV text (or a path to a file) written by :func:`to_csv`.

    Returns
    -------
    dict
        ``t`` (N,), ``q``, ``qd``, ``tau`` (N, n), ``kinetic``, ``potential`` (N,).
    """
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source):
        source = Path(source).read_text(encoding="utf-8")
    lines = [ln for ln in str(source).splitlines() if ln.strip()]
    header = tuple(lines[0].split(",")) if lines else ()
    n = (len(header) - 3) // 3
    columns = csv_columns(n) if 1 <= n <= _MAX_JOINTS else CSV_COLUMNS
    if header != columns:
        raise ValueError(f"not a trajectory CSV: the header must be {','.join(columns)}")
    try:
        rows = [[float(x) for x in ln.split(",")] for ln in lines[1:]]
    except ValueError as e:
        raise ValueError(f"malformed trajectory CSV: {e}") from None
    if any(len(r) != len(columns) for r in rows):
        raise ValueError(f"malformed trajectory CSV: every row needs {len(columns)} values")
    a = np.array(rows, dtype=float).reshape(-1, len(columns))
    return {"t": a[:, 0], "q": a[:, 1:1 + n], "qd": a[:, 1 + n:1 + 2 * n],
            "tau": a[:, 1 + 2 * n:1 + 3 * n], "kinetic": a[:, 1 + 3 * n],
            "potential": a[:, 2 + 3 * n]}


def to_json(result: SimulationResult, path: Any = None) -> str:
    """Every array, the events, the parameters (``params`` for the RPR, else ``arm``: the
    Arm's description) and the solver info, as JSON text."""
    doc = {
        "format": JSON_FORMAT,
        "version": _JSON_VERSION,
        "params": None if result.params is None else result.params.to_dict(),
        **({} if result.arm is None or result.params is not None
           else {"arm": result.arm.to_dict()}),
        "info": result.info,
        "events": [e.to_dict() for e in result.events],
        **{name: np.asarray(getattr(result, name)).tolist() for name in _ARRAYS},
    }
    text = json.dumps(doc, allow_nan=False)
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


def from_json(text: str) -> SimulationResult:
    """Inverse of :func:`to_json` (exact). ``ValueError`` on anything malformed."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"not JSON: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != JSON_FORMAT:
        raise ValueError(f"not a {JSON_FORMAT} document")
    if doc.get("version") != _JSON_VERSION:
        raise ValueError(f"unsupported {JSON_FORMAT} version {doc.get('version')!r}")
    try:
        arrays = {name: np.asarray(doc[name], dtype=float) for name in _ARRAYS}
        events = [StrokeEvent.from_dict(e) for e in doc["events"]]
        params = None if doc["params"] is None else RPRParams.from_dict(doc["params"])
        arm = Arm.from_dict(doc["arm"]) if "arm" in doc else None
    except (KeyError, TypeError) as e:
        raise ValueError(f"malformed {JSON_FORMAT} document: {e!r}") from None
    if params is None and arm is None:
        raise ValueError(f"malformed {JSON_FORMAT} document: it has neither params nor arm")
    n = arrays["t"].shape
    joints = 3 if params is not None else arm.n  # type: ignore[union-attr]
    for name, a in arrays.items():
        want = n + (joints,) if name in ("q", "qd", "qdd", "tau") else n
        if a.shape != want:
            raise ValueError(f"malformed {JSON_FORMAT} document: {name} has shape {a.shape}, "
                             f"expected {want}")
    return SimulationResult(**arrays, events=events, params=params,
                            info=dict(doc.get("info", {})), arm=arm)
