"""Export and import of simulated trajectories: CSV (one row per sample) and JSON (everything).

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
from pathlib import Path
from typing import Any

import numpy as np

from rpr_core.params import RPRParams
from rpr_core.simulation import SimulationResult, StrokeEvent

__all__ = ["CSV_COLUMNS", "JSON_FORMAT", "from_json", "read_csv", "to_csv", "to_json"]

CSV_COLUMNS = ("t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "tau1", "tau2", "tau3", "T", "V")
JSON_FORMAT = "rpr-lab-trajectory"
_JSON_VERSION = 1
_ARRAYS = ("t", "q", "qd", "qdd", "tau", "kinetic", "potential", "work", "dissipated")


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
