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
from typing import Any

import numpy as np

from rpr_core._validate import vec3
from rpr_core.params import RPRParams

__all__ = ["CSV_COLUMNS", "JSON_FORMAT", "SimulationResult", "StrokeEvent", "from_json",
           "read_csv", "to_csv", "to_json"]

CSV_COLUMNS = ("t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "tau1", "tau2", "tau3", "T", "V")
JSON_FORMAT = "rpr-lab-trajectory"
_JSON_VERSION = 1
_ARRAYS = ("t", "q", "qd", "qdd", "tau", "kinetic", "potential", "work", "dissipated")
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class StrokeEvent:
    """An impact of the prismatic joint on its end stop.

    Attributes
    ----------
    t : float
        Time of the impact [s].
    limit : str
        ``"q2_min"`` or ``"q2_max"``.
    energy_lost : float
        Kinetic energy removed by the inelastic impact [J], >= 0.
    q : tuple of 3 floats
        Joint positions at the impact, q2 clamped to the limit.
    qd_before, qd_after : tuple of 3 floats
        Joint velocities just before and just after the impact (``qd_after[1] == 0``).
    """

    t: float
    limit: str
    energy_lost: float
    q: Vec3 = (0.0, 0.0, 0.0)
    qd_before: Vec3 = (0.0, 0.0, 0.0)
    qd_after: Vec3 = (0.0, 0.0, 0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"t": self.t, "limit": self.limit, "energy_lost": self.energy_lost,
                "q": list(self.q), "qd_before": list(self.qd_before),
                "qd_after": list(self.qd_after)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StrokeEvent:
        """Inverse of :meth:`to_dict`."""
        return cls(float(d["t"]), str(d["limit"]), float(d["energy_lost"]),
                   vec3("q", d["q"]), vec3("qd_before", d["qd_before"]),
                   vec3("qd_after", d["qd_after"]))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Sampled trajectory returned by :func:`rpr_core.simulate`.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    q, qd, qdd : ndarray, shape (N, 3)
        Joint positions [rad, m, rad], velocities and accelerations (q̈2 = 0 while on a stop).
    tau : ndarray, shape (N, 3)
        Actuator efforts (τ1 [N·m], f2 [N], τ3 [N·m]); the end-stop reaction is not included.
    kinetic, potential : ndarray, shape (N,)
        T and V (seed eq. (23)) [J].
    work : ndarray, shape (N,)
        Actuator work W(t) = ∫₀ᵗ q̇ᵀτ dt [J].
    dissipated : ndarray, shape (N,)
        Kinetic energy removed at end-stop impacts up to t [J].
    events : list of StrokeEvent
        End-stop impacts, in time order.
    params : RPRParams
    info : dict
        Solver settings and statistics (``method``, ``rtol``, ``atol``, ``nfev``, ``nsteps``).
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
    params: RPRParams
    info: dict[str, Any] = field(default_factory=dict)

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
    """The trajectory as CSV text: header ``t,q1,q2,q3,qd1,qd2,qd3,tau1,tau2,tau3,T,V``.

    Units: t [s], q1, q3 [rad], q2 [m], velocities per second, tau1, tau3 [N·m], tau2 [N],
    T, V [J]. If ``path`` is given the text is also written there.
    """
    lines = [",".join(CSV_COLUMNS)]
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
        ``t`` (N,), ``q``, ``qd``, ``tau`` (N, 3), ``kinetic``, ``potential`` (N,).
    """
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source):
        source = Path(source).read_text(encoding="utf-8")
    lines = [ln for ln in str(source).splitlines() if ln.strip()]
    if not lines or tuple(lines[0].split(",")) != CSV_COLUMNS:
        raise ValueError(f"not a trajectory CSV: the header must be {','.join(CSV_COLUMNS)}")
    try:
        rows = [[float(x) for x in ln.split(",")] for ln in lines[1:]]
    except ValueError as e:
        raise ValueError(f"malformed trajectory CSV: {e}") from None
    if any(len(r) != len(CSV_COLUMNS) for r in rows):
        raise ValueError(f"malformed trajectory CSV: every row needs {len(CSV_COLUMNS)} values")
    a = np.array(rows, dtype=float).reshape(-1, len(CSV_COLUMNS))
    return {"t": a[:, 0], "q": a[:, 1:4], "qd": a[:, 4:7], "tau": a[:, 7:10],
            "kinetic": a[:, 10], "potential": a[:, 11]}


def to_json(result: SimulationResult, path: Any = None) -> str:
    """Every array, the events, the parameters and the solver info, as JSON text."""
    doc = {
        "format": JSON_FORMAT,
        "version": _JSON_VERSION,
        "params": result.params.to_dict(),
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
        params = RPRParams.from_dict(doc["params"])
    except (KeyError, TypeError) as e:
        raise ValueError(f"malformed {JSON_FORMAT} document: {e!r}") from None
    n = arrays["t"].shape
    for name, a in arrays.items():
        want = n + (3,) if name in ("q", "qd", "qdd", "tau") else n
        if a.shape != want:
            raise ValueError(f"malformed {JSON_FORMAT} document: {name} has shape {a.shape}, "
                             f"expected {want}")
    return SimulationResult(**arrays, events=events, params=params,
                            info=dict(doc.get("info", {})))
