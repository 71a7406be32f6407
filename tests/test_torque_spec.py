"""rpr_core/torque_spec.py: torque-source specs are validated and map to rpr_core controllers."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rpr_core import RPRParams, gravity_vector
from rpr_core.torque_spec import SOURCES, torque_from_spec, validate_spec

controllers = pytest.importorskip("rpr_core.controllers")

GAINS = {"Kp": [50, 40, 30], "Kd": [10, 9, 8]}


def test_free_and_constant():
    assert torque_from_spec({"source": "free"}) is None
    tau = torque_from_spec({"source": "constant", "tau": [1, -2, 0.5]})
    np.testing.assert_array_equal(tau, [1.0, -2.0, 0.5])


def test_controllers_are_built_with_their_gains():
    p = RPRParams()
    q = np.array([0.3, 0.1, -0.2])
    g = torque_from_spec({"source": "gravity"})
    assert isinstance(g, controllers.GravityCompensation)
    np.testing.assert_allclose(g(0.0, q, np.zeros(3), p), gravity_vector(q, p))
    pd = torque_from_spec({"source": "pd", "q_ref": [0.3, 0.1, -0.2], **GAINS})
    assert isinstance(pd, controllers.PDGravityCompensation)
    # At its set point and at rest, PD + gravity compensation gives exactly g(q).
    np.testing.assert_allclose(pd(0.0, q, np.zeros(3), p), gravity_vector(q, p), atol=1e-12)
    ct = torque_from_spec({"source": "computed_torque",
                           "reference": {"kind": "quintic", "q_goal": [1, 0.2, 0],
                                         "duration": 2.0}, **GAINS}, q_start=[0, 0, 0])
    assert isinstance(ct, controllers.ComputedTorque)
    plain = torque_from_spec({"source": "pd_plain", "q_ref": [0.3, 0.1, -0.2], **GAINS})
    assert isinstance(plain, controllers.PDControl)
    assert plain.Kp == (50.0, 40.0, 30.0) and plain.Kd == (10.0, 9.0, 8.0)
    # at its set point and at rest plain PD gives nothing: gravity is left uncompensated
    np.testing.assert_array_equal(plain(0.0, q, np.zeros(3), p), np.zeros(3))
    sin = torque_from_spec({"source": "computed_torque",
                            "reference": {"kind": "sinusoid", "center": [0, 0.2, 0],
                                          "amplitude": [0.3, 0.1, 0.2], "frequency": 0.5},
                            **GAINS})
    assert isinstance(sin, controllers.ComputedTorque)


@pytest.mark.parametrize(("spec", "message"), [
    ("pd", "must be an object"),
    ({"source": "magic"}, "source must be one of"),
    ({"source": "constant"}, "missing tau"),
    ({"source": "constant", "tau": [1, 2]}, "tau must be a list of 3"),
    ({"source": "constant", "tau": [1, 2, float("nan")]}, "finite"),
    ({"source": "constant", "tau": [1, 2, 3], "extra": 1}, "unknown field"),
    ({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, -1], "Kd": [1, 1, 1]}, "Kp must be >= 0"),
    ({"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, 1], "Kd": [1, True, 1]}, "Kd"),
    ({"source": "pd_plain", "q_ref": [0, 0, 0], "Kp": [1, 1, -1], "Kd": [1, 1, 1]},
     "Kp must be >= 0"),
    ({"source": "pd_plain", "q_ref": [0, 0, 0], **GAINS, "model": {"m3": 0.9}},
     "unknown field.*model"),  # plain PD has no model to get wrong
    ({"source": "gravity", "model": {"m3": 0.9}}, "unknown field.*model"),
    ({"source": "pd", "q_ref": [0, 0, 0], **GAINS, "model": 0.9}, "model must be an object"),
    ({"source": "pd", "q_ref": [0, 0, 0], **GAINS, "model": {"m4": 0.9, "l3": 2}},
     r"model has unknown field\(s\): 'l3', 'm4' \(it may scale m1, "),
    ({"source": "pd", "q_ref": [0, 0, 0], **GAINS, "model": {"m3": 0.4}},
     r"^model.m3 must be >= 0.5 \(got 0.4\)"),
    ({"source": "pd", "q_ref": [0, 0, 0], **GAINS, "model": {"I3z": "x"}},
     "model.I3z must be a finite number"),
    ({"source": "computed_torque", "reference": {"kind": "spline"}, **GAINS}, "quintic"),
    ({"source": "computed_torque", "reference": {"kind": "quintic", "q_goal": [0, 0, 0],
                                                 "duration": 0}, **GAINS}, "duration must be > 0"),
    ({"source": "computed_torque", "reference": {"kind": "sinusoid", "center": [0, 0, 0],
                                                 "amplitude": [0, 0, 0]}, **GAINS}, "frequency"),
])
def test_bad_specs_name_the_problem(spec, message):
    with pytest.raises(ValueError, match=message):
        validate_spec(spec)
    with pytest.raises(ValueError, match=message):
        torque_from_spec(spec)


def test_every_source_has_a_valid_example():
    examples: dict[str, dict[str, Any]] = {
        "free": {"source": "free"},
        "constant": {"source": "constant", "tau": [0, 0, 0]},
        "gravity": {"source": "gravity"},
        "pd_plain": {"source": "pd_plain", "q_ref": [0, 0, 0], **GAINS},
        "pd": {"source": "pd", "q_ref": [0, 0, 0], **GAINS, "model": {"m3": 0.9}},
        "computed_torque": {"source": "computed_torque",
                            "reference": {"kind": "quintic", "q_goal": [0, 0, 0],
                                          "duration": 1, "q_start": [0, 0, 0]}, **GAINS},
    }
    assert set(examples) == set(SOURCES)
    for spec in examples.values():
        assert validate_spec(spec)["source"] == spec["source"]


def test_a_quintic_chosen_mid_run_starts_then():
    spec = {"source": "computed_torque",
            "reference": {"kind": "quintic", "q_goal": [1.0, 0.2, 0.0], "duration": 2.0}, **GAINS}
    ct = torque_from_spec(spec, q_start=[0.0, 0.0, 0.0], t_start=5.0)
    q_r, qd_r, _ = ct.reference.evaluate(5.0)
    np.testing.assert_array_equal(q_r, [0.0, 0.0, 0.0])  # the move begins at t_start ...
    q_mid, qd_mid, _ = ct.reference.evaluate(6.0)
    assert 0.0 < q_mid[0] < 1.0 and qd_mid[0] > 0.0  # ... is under way one second later ...
    np.testing.assert_allclose(ct.reference.evaluate(7.0)[0], [1.0, 0.2, 0.0])  # ... and ends


# --- server-side bounds (no freeze from a gain) -----------------------------------------------


def _quintic(**ref: Any) -> dict[str, Any]:
    r = {"kind": "quintic", "q_goal": [0.5, 0.2, 0.0], "duration": 2.0, **ref}
    return {"source": "computed_torque", "reference": r, **GAINS}


def _sinusoid(**ref: Any) -> dict[str, Any]:
    r = {"kind": "sinusoid", "center": [0, 0.2, 0], "amplitude": [0.1, 0.1, 0.1],
         "frequency": 1.0, **ref}
    return {"source": "computed_torque", "reference": r, **GAINS}


def test_a_model_scales_the_true_arm_it_is_given():
    p = RPRParams(m3=2.0, lc3=0.3)
    q = np.array([1.0, 0.3, -0.5])
    spec = {"source": "pd", "q_ref": q.tolist(), **GAINS, "model": {"m3": 0.9, "lc3": 1.5}}
    assert validate_spec(spec)["model"] == {"m3": 0.9, "lc3": 1.5}
    pd = torque_from_spec(spec, params=p)
    assert pd.model == p.replace(m3=0.9 * 2.0, lc3=1.5 * 0.3)
    np.testing.assert_allclose(pd(0.0, q, np.zeros(3), p), gravity_vector(q, pd.model),
                               atol=1e-12)
    d = RPRParams()  # the default arm when none is given
    assert torque_from_spec(spec).model == d.replace(m3=0.9 * d.m3, lc3=1.5 * d.lc3)
    ct_spec = {**_quintic(), "model": {"m3": 0.9}}
    ct = torque_from_spec(ct_spec, q_start=[0, 0.2, 0], params=p)
    assert isinstance(ct, controllers.ComputedTorque) and ct.model == p.replace(m3=0.9 * 2.0)
    # without a model, or with every factor 1, the controller follows the simulated arm
    for exact in (_quintic(), {**_quintic(), "model": {"m3": 1, "g": 1.0}}, {**ct_spec,
                                                                            "model": {}}):
        assert torque_from_spec(exact, q_start=[0, 0.2, 0], params=p).model is None
    validate_spec({**_quintic(), "model": {"m3": 0.5, "g": 2}})  # the bounds themselves


def test_the_lesson_13_model_error_offset_through_the_spec():
    """m3 10 % low in computed torque: the rest error lesson 13 quotes."""
    from rpr_core import simulate

    spec = {"source": "computed_torque",
            "reference": {"kind": "quintic", "q_goal": [1, 0.3, -0.5], "duration": 2},
            "Kp": [100] * 3, "Kd": [20] * 3, "model": {"m3": 0.9}}
    r = simulate([0, 0.1, 0], [0, 0, 0], 6.0, RPRParams(),
                 torque=torque_from_spec(spec, q_start=[0, 0.1, 0], params=RPRParams()))
    np.testing.assert_allclose(np.array([1, 0.3, -0.5]) - r.q[-1], [0.00035, 0.0023, 0.0289],
                               atol=5e-5)


def _pd(**kw: Any) -> dict[str, Any]:
    return {"source": "pd", "q_ref": [0, 0.2, 0], **GAINS, **kw}


def _bounded_fields() -> list[tuple[str, Any, str]]:
    """(field, spec maker taking the value, LIMITS key) for every bounded field."""
    return [
        ("Kp", lambda v: _pd(Kp=[1, v, 1]), "Kp"),
        ("Kd", lambda v: _pd(Kd=[1, 1, v]), "Kd"),
        ("Kp", lambda v: {**_pd(Kp=[v, 1, 1]), "source": "pd_plain"}, "Kp"),
        ("q_ref", lambda v: {**_pd(q_ref=[0, v, 0]), "source": "pd_plain"}, "reference"),
        ("model.m3", lambda v: _pd(model={"m3": v}), "model"),
        ("model.I2z", lambda v: {**_quintic(), "model": {"I2z": v}}, "model"),
        ("Kp", lambda v: {**_quintic(), "Kp": [v, 1, 1]}, "Kp"),
        ("Kd", lambda v: {**_sinusoid(), "Kd": [v, 1, 1]}, "Kd"),
        ("tau", lambda v: {"source": "constant", "tau": [0, -v, 0]}, "tau"),
        ("q_ref", lambda v: _pd(q_ref=[v, 0, 0]), "reference"),
        ("reference.q_goal", lambda v: _quintic(q_goal=[0, 0, -v]), "reference"),
        ("reference.q_start", lambda v: _quintic(q_start=[0, v, 0]), "reference"),
        ("reference.center", lambda v: _sinusoid(center=[v, 0, 0]), "reference"),
        ("reference.amplitude", lambda v: _sinusoid(amplitude=[0, 0, v]), "reference"),
        ("reference.frequency", lambda v: _sinusoid(frequency=v), "frequency"),
        ("reference.duration", lambda v: _quintic(duration=v), "duration"),
    ]


@pytest.mark.parametrize("field, make, key", _bounded_fields(),
                         ids=[f"{f}-{i}" for i, (f, _, _) in enumerate(_bounded_fields())])
def test_every_field_has_a_server_side_maximum_named_in_the_message(field, make, key):
    from rpr_core.torque_spec import LIMITS

    m = LIMITS[key]
    validate_spec(make(m))  # the maximum itself is allowed
    for bad in (m * 1.001, 1e9, 10**12):
        with pytest.raises(ValueError, match=f"^{field} must be (<= |within ±){m:g}"):
            validate_spec(make(bad))


def test_a_quintic_has_a_minimum_duration():
    from rpr_core.torque_spec import LIMITS

    lo = LIMITS["duration_min"]
    validate_spec(_quintic(duration=lo))
    with pytest.raises(ValueError, match=f"^reference.duration must be >= {lo:g}"):
        validate_spec(_quintic(duration=lo / 2))
    with pytest.raises(ValueError, match="^reference.duration must be > 0"):
        validate_spec(_quintic(duration=0))


def test_the_simulation_panel_shows_the_same_maxima():
    """The panel's inputs carry LIMITS as their max (and say so in their hint)."""
    import app.panels.simulation as panel
    from rpr_core.torque_spec import LIMITS

    for key, signed in (("Kp", False), ("Kd", False), ("tau", True), ("reference", True)):
        b = panel._bounds(key, signed=signed)
        assert b["max"] == (LIMITS[key],) * 3 and f"{LIMITS[key]:g}" in b["hint"]
        assert b["min"] == ((-LIMITS[key],) * 3 if signed else (0.0,) * 3)


@pytest.mark.parametrize("spec", [
    {"source": "constant", "tau": [10 ** 400, 0, 0]},
    {"source": "pd", "q_ref": [0, 0, 0], "Kp": [1, 1, -(10 ** 400)], "Kd": [1, 1, 1]},
    {"source": "computed_torque", "reference": {"kind": "quintic", "q_goal": [0, 0, 0],
                                                "duration": 10 ** 400}, **GAINS},
    {"source": "<svg>" + "x" * 100_000},
    {"source": "constant", "tau": [0, 0, 0], "<svg>" + "x" * 100_000: 1},
    "<b>" + "x" * 100_000,
])
def test_huge_numbers_and_long_text_give_short_value_errors(spec):
    """An int too large for a float is refused like inf, and a message quotes an
    excerpt of what it refuses (rpr_core._excerpt), never all of it."""
    with pytest.raises(ValueError) as info:
        validate_spec(spec)
    assert len(str(info.value)) < 160, str(info.value)[:200]


def test_the_simulation_panel_builds_plain_pd_and_a_model_error():
    from app.panels.simulation import SOURCE_LABELS, spec_from_inputs

    assert set(SOURCE_LABELS) == set(SOURCES)
    values = {"q_ref": (1, 0.2, 0), "Kp": (400, 400, 100), "Kd": (40, 60, 10), "model_m3": 0.9}
    plain = validate_spec(spec_from_inputs("pd_plain", values))
    assert plain["source"] == "pd_plain" and "model" not in plain  # no model to get wrong
    assert validate_spec(spec_from_inputs("pd", values))["model"] == {"m3": 0.9}
    ct = spec_from_inputs("computed_torque", {**values, "q_goal": (1, 0.3, -0.5),
                                              "duration": 2.0})
    assert validate_spec(ct)["model"] == {"m3": 0.9}
    assert "model" not in spec_from_inputs("pd", {**values, "model_m3": 1.0})  # exact
