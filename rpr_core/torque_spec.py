"""Torque sources of the Simulation panel and of lesson files: a spec dict → an rpr_core torque.

A spec is plain data (JSON-ready), so lessons can carry it::

    {"source": "free"}
    {"source": "constant", "tau": [τ1, f2, τ3]}
    {"source": "gravity"}
    {"source": "pd_plain", "q_ref": [..], "Kp": [..], "Kd": [..]}
    {"source": "pd", "q_ref": [..], "Kp": [..], "Kd": [..], "model": {"m3": 0.9}}
    {"source": "computed_torque",
     "reference": {"kind": "quintic", "q_goal": [..], "duration": s}
                | {"kind": "sinusoid", "center": [..], "amplitude": [..], "frequency": f},
     "Kp": [..], "Kd": [..], "model": {"m3": 0.9}}

``pd_plain`` is PD without gravity compensation; ``pd`` adds ĝ(q). The optional ``model`` of
``pd`` and ``computed_torque`` is the controller's model of the arm as scale factors of the true
parameters (``MODEL_FIELDS``, each in [0.5, 2]); without it the controller's model is exact.

For an arm of n joints (``arm=`` of ``validate_spec``, ``params=`` of ``torque_from_spec``: an
``rpr_core.Arm`` or an ``RPRParams``) every vector (``tau``, ``q_ref``, ``Kp``, ``Kd``,
``q_goal``, ``q_start``, ``center``, ``amplitude``) holds n numbers; without an arm, 3 (the RPR).
A ``model`` needs the seed's RPR (an ``RPRParams``, or the Arm of ``Arm.from_rpr``).

``validate_spec`` checks a spec; ``torque_from_spec`` builds the controller of
``rpr_core.controllers``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpr_core import controllers
from rpr_core._excerpt import excerpt, excerpt_names
from rpr_core._validate import finite_float, vector
from rpr_core.controllers import _joints
from rpr_core.params import RPRParams

__all__ = ["LIMITS", "MODEL_FIELDS", "SOURCES", "torque_from_spec", "validate_spec"]

SOURCES = ("free", "constant", "gravity", "pd_plain", "pd", "computed_torque")
_KEYS: dict[str, set[str]] = {
    "free": set(),
    "constant": {"tau"},
    "gravity": set(),
    "pd_plain": {"q_ref", "Kp", "Kd"},
    "pd": {"q_ref", "Kp", "Kd"},
    "computed_torque": {"reference", "Kp", "Kd"},
}
_OPTIONAL_KEYS: dict[str, set[str]] = {"pd": {"model"}, "computed_torque": {"model"}}
# The RPRParams fields that enter D, C and g (seed eqs. (5)-(24)): what a model can get wrong.
MODEL_FIELDS = ("m1", "m2", "m3", "l1", "lc1", "lc3", "I1z", "I2z", "I3z", "g")
_REF_KEYS: dict[str, set[str]] = {
    "quintic": {"q_goal", "duration"},
    "sinusoid": {"center", "amplitude", "frequency"},
}

# Server-side bounds of every field (the Simulation panel shows the same ones), so that no spec
# a client sends can make one display frame's solve run away. Measured with
# bench/bench_stiff.py: with every gain at its maximum one 1/30 s frame of DOP853 costs about
# 10 ms (PD) and 1-5 ms (computed torque); at Kp = 1e9 it cost 7 s. A very high Kp is a fast
# oscillation, not a stiff decay, so no implicit method would help: the bound teaches that a
# gain buys bandwidth at the price of solver (and, on a real arm, actuator) effort.
LIMITS: dict[str, float] = {
    "Kp": 1e4,         # [N·m/rad, N/m (PD); 1/s² (computed torque)] 100× the lessons' gains
    "Kd": 200.0,       # [N·m·s/rad, N·s/m; 1/s] 2·√(Kp max): critical damping at the top
    "tau": 100.0,      # |τ| [N·m, N]: ~4× the gravity load of the default arm
    "reference": 10.0,  # |q_ref|, |q_goal|, |centre|, |amplitude| [rad, m]
    "frequency": 5.0,  # [Hz]
    "duration_min": 0.1,  # [s] a quintic over less asks for accelerations ~ Δq / T²
    "duration": 60.0,  # [s]
    "model_min": 0.5,  # factor of a true parameter in the controller's model: -50 % ...
    "model": 2.0,      # ... to +100 %
    # Not of a torque source, but of the same panel: simulated s per wall-clock s.
    "speed_min": 0.1,
    "speed": 2.0,
}


def _number(where: str, value: Any, *, positive: bool = False, minimum: float | None = None,
            maximum: float | None = None) -> float:
    if finite_float(value) is None:
        raise ValueError(f"{where} must be a finite number (got {excerpt(value)})")
    if positive and value <= 0:
        raise ValueError(f"{where} must be > 0 (got {excerpt(value)})")
    if minimum is not None and value < minimum:
        raise ValueError(f"{where} must be >= {minimum:g} (got {excerpt(value)})")
    if maximum is not None and value > maximum:
        raise ValueError(f"{where} must be <= {maximum:g} (got {excerpt(value)})")
    return float(value)


def _gain(name: str, value: Any, n: int) -> list[float]:
    return list(vector(name, value, n, strict=True, non_negative=True, maximum=LIMITS[name]))


def _ref(where: str, value: Any, n: int) -> list[float]:
    return list(vector(where, value, n, strict=True, maximum=LIMITS["reference"]))


def _rpr_of(arm: Any) -> RPRParams | None:
    """The RPRParams of the seed's RPR (given as such or as its Arm), else None."""
    return arm if isinstance(arm, RPRParams) else getattr(arm, "rpr", None)


def _model(value: Any) -> dict[str, float]:
    if not isinstance(value, dict):
        raise ValueError("model must be an object of parameter scale factors, like {m3: 0.9} "
                         f"(got {excerpt(value)})")
    unknown = set(value) - set(MODEL_FIELDS)
    if unknown:
        raise ValueError(f"model has unknown field(s): {excerpt_names(unknown)} "
                         f"(it may scale {', '.join(MODEL_FIELDS)})")
    return {name: _number(f"model.{name}", value[name], minimum=LIMITS["model_min"],
                          maximum=LIMITS["model"])
            for name in MODEL_FIELDS if name in value}


def _exact_keys(where: str, data: dict[str, Any], required: set[str], extra: set[str]) -> None:
    missing = required - set(data)
    if missing:
        raise ValueError(f"{where} is missing {', '.join(sorted(missing))}")
    unknown = set(data) - required - extra
    if unknown:
        raise ValueError(f"{where} has unknown field(s): {excerpt_names(unknown)}")


def _reference(ref: Any, n: int) -> dict[str, Any]:
    """The reference of a computed-torque spec: a quintic move or a sinusoid, normalized."""
    if not isinstance(ref, dict) or ref.get("kind") not in _REF_KEYS:
        raise ValueError("reference must be an object with kind 'quintic' or 'sinusoid' "
                         f"(got {excerpt(ref)})")
    kind = ref["kind"]
    _exact_keys(f"reference {kind!r}", ref, _REF_KEYS[kind] | {"kind"}, {"q_start"})
    r: dict[str, Any] = {"kind": kind}
    if kind == "quintic":
        r["q_goal"] = _ref("reference.q_goal", ref["q_goal"], n)
        r["duration"] = _number("reference.duration", ref["duration"], positive=True,
                                minimum=LIMITS["duration_min"],
                                maximum=LIMITS["duration"])
        if "q_start" in ref:
            r["q_start"] = _ref("reference.q_start", ref["q_start"], n)
    else:
        if "q_start" in ref:
            raise ValueError("reference 'sinusoid' has unknown field(s): q_start")
        r["center"] = _ref("reference.center", ref["center"], n)
        r["amplitude"] = _ref("reference.amplitude", ref["amplitude"], n)
        r["frequency"] = _number("reference.frequency", ref["frequency"], positive=True,
                                 maximum=LIMITS["frequency"])
    return r


def validate_spec(spec: Any, *, arm: Any = None) -> dict[str, Any]:
    """Check a torque-source spec; return a normalized copy (floats, lists).

    ``arm`` (an Arm or RPRParams, default the RPR): the arm the spec is for, whose number of
    joints is the length of every vector (a ``model`` needs the seed's RPR).

    Raises
    ------
    ValueError
        Naming the field that is wrong, and the bound it passes (``LIMITS``).

    Examples
    --------
    >>> validate_spec({"source": "constant", "tau": [1, 0, 0]})
    {'source': 'constant', 'tau': [1.0, 0.0, 0.0]}
    >>> validate_spec({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, -1], "Kd": [1, 1, 1]})
    Traceback (most recent call last):
    ...
    ValueError: Kp must be >= 0 (got [1, 1, -1])
    >>> validate_spec({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1e9, 1, 1], "Kd": [1, 1, 1]})
    Traceback (most recent call last):
    ...
    ValueError: Kp must be <= 10000 (got [1000000000.0, 1, 1])
    >>> validate_spec({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, 1], "Kd": [1, 1, 1],
    ...                "model": {"m3": 0.9}})["model"]
    {'m3': 0.9}
    >>> validate_spec({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, 1], "Kd": [1, 1, 1],
    ...                "model": {"m3": 3}})
    Traceback (most recent call last):
    ...
    ValueError: model.m3 must be <= 2 (got 3)
    """
    if not isinstance(spec, dict):
        raise ValueError(f"a torque source must be an object with a 'source' (got {excerpt(spec)})")
    n = 3 if arm is None else _joints(arm)
    source = spec.get("source")
    if source not in SOURCES:
        raise ValueError(f"source must be one of {', '.join(SOURCES)} (got {excerpt(source)})")
    _exact_keys(f"torque source {source!r}", spec, _KEYS[source] | {"source"},
                _OPTIONAL_KEYS.get(source, set()))
    out: dict[str, Any] = {"source": source}
    if source == "constant":
        out["tau"] = list(vector("tau", spec["tau"], n, strict=True, maximum=LIMITS["tau"]))
    elif source in ("pd_plain", "pd"):
        out["q_ref"] = _ref("q_ref", spec["q_ref"], n)
        out["Kp"] = _gain("Kp", spec["Kp"], n)
        out["Kd"] = _gain("Kd", spec["Kd"], n)
    elif source == "computed_torque":
        out["reference"] = _reference(spec["reference"], n)
        out["Kp"] = _gain("Kp", spec["Kp"], n)
        out["Kd"] = _gain("Kd", spec["Kd"], n)
    if "model" in spec:
        if arm is not None and _rpr_of(arm) is None:
            raise ValueError("model (scale factors of the RPR's parameters) needs the seed's RPR "
                             f"arm, not {excerpt(getattr(arm, 'name', type(arm).__name__))}")
        out["model"] = _model(spec["model"])
    return out


def torque_from_spec(spec: Any, *, q_start: Any = None, t_start: float = 0.0,
                     params: Any = None) -> Any:
    """The rpr_core torque for ``spec``: None (free), a constant n-vector, or a controller.

    Parameters
    ----------
    spec : dict
        A torque-source spec (module docstring).
    q_start : array_like, shape (n,), optional
        Start of a quintic reference when the spec does not give one (the current q) [rad, m, rad
        for the RPR].
    t_start : float
        Simulation time at which a quintic reference starts (the current time when a source is
        chosen mid-run) [s].
    params : Arm or RPRParams, optional
        The arm of n joints the spec is for (its vectors hold n numbers), and the true arm
        (default ``RPRParams()``) that a spec's ``model`` scales (the RPR only): the controller
        keeps that model, as a real controller keeps its identified one, while the simulated
        arm may change. Without ``model`` (or with every factor 1) the controller uses the
        simulated arm's own parameters, whatever they become.

    Raises
    ------
    ValueError
        The spec is malformed (see ``validate_spec``) or the controller rejects its gains.
    """
    s = validate_spec(spec, arm=params)
    n = 3 if params is None else _joints(params)
    source = s["source"]
    if source == "free":
        return None
    if source == "constant":
        return np.array(s["tau"])
    if source == "gravity":
        return controllers.GravityCompensation()
    if source == "pd_plain":
        return controllers.PDControl(s["q_ref"], s["Kp"], s["Kd"])
    model = None
    if any(f != 1.0 for f in s.get("model", {}).values()):
        true = _rpr_of(params) if params is not None else RPRParams()
        if true is None:  # validate_spec refuses a model for another arm already
            raise ValueError("model needs the seed's RPR arm")
        model = true.replace(**{k: f * getattr(true, k) for k, f in s["model"].items()})
    if source == "pd":
        return controllers.PDGravityCompensation(s["q_ref"], s["Kp"], s["Kd"], model=model)
    ref = s["reference"]
    if ref["kind"] == "quintic":
        start = ref.get("q_start", q_start)
        if start is None:
            raise ValueError("a quintic reference needs q_start (or the current q)")
        q0 = vector("q_start", [float(v) for v in start], n, strict=True)
        reference: Any = controllers.QuinticReference(q0, ref["q_goal"], ref["duration"],
                                                      t_start=t_start)
    else:
        reference = controllers.SinusoidReference(ref["center"], ref["amplitude"],
                                                  ref["frequency"])
    return controllers.ComputedTorque(reference, s["Kp"], s["Kd"], model=model)
