"""rpr_core.params.RPRParams: validation rules, each naming its field; round trips; caches."""

from __future__ import annotations

import dataclasses
import doctest
import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rpr_core import RPRParams, params

POSITIVE = ("m1", "m2", "m3", "l1", "l3")
NON_NEGATIVE = ("lc1", "lc3", "I1z", "I2z", "I3z", "g")


def test_defaults_are_a_valid_vertical_arm():
    p = RPRParams()
    assert p.g > 0 and not p.horizontal
    assert p.q2_min < p.q2_max
    assert RPRParams(g=0.0).horizontal


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_positive_fields(name, value):
    with pytest.raises(ValueError, match=f"^{name} must be > 0"):
        RPRParams(**{name: value})


@pytest.mark.parametrize("name", NON_NEGATIVE)
def test_non_negative_fields(name):
    with pytest.raises(ValueError, match=f"^{name} must be >= 0"):
        RPRParams(**{name: -0.1})
    assert getattr(RPRParams(**{name: 0.0}), name) == 0.0


@pytest.mark.parametrize("name", RPRParams.field_names())
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values(name, value):
    with pytest.raises(ValueError, match=f"^{name} must be finite"):
        RPRParams(**{name: value})


@pytest.mark.parametrize("name", RPRParams.field_names())
@pytest.mark.parametrize("value", [True, "1.0", None, [1.0], 1j])
def test_non_numbers(name, value):
    with pytest.raises(ValueError, match=f"^{name} must be a real number"):
        RPRParams(**{name: value})


@pytest.mark.parametrize("lo, hi", [(0.4, 0.4), (0.5, 0.1)])
def test_stroke_order(lo, hi):
    with pytest.raises(ValueError, match="q2_min must be < q2_max"):
        RPRParams(q2_min=lo, q2_max=hi)


def test_integers_become_floats():
    p = RPRParams(m1=3, l1=1)
    assert type(p.m1) is float and type(p.l1) is float


def test_frozen_hashable_and_equal_by_value():
    p = RPRParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m1 = 3.0  # type: ignore[misc]
    assert p == RPRParams() and hash(p) == hash(RPRParams())
    assert p != RPRParams(m1=3.0)


def test_replace_validates_and_rejects_unknown_names():
    p = RPRParams()
    assert p.replace(m1=4.0).m1 == 4.0 and p.m1 != 4.0
    with pytest.raises(ValueError, match="m1 must be > 0"):
        p.replace(m1=-1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        p.replace(mass=1.0)


def test_dict_round_trip():
    p = RPRParams(m1=1.25, g=0.0, q2_min=-0.1)
    d = p.to_dict()
    assert list(d) == list(RPRParams.field_names())
    assert RPRParams.from_dict(d) == p
    with pytest.raises(ValueError, match="unknown parameter"):
        RPRParams.from_dict({**d, "extra": 1.0})
    with pytest.raises(ValueError, match="mapping"):
        RPRParams.from_dict([("m1", 1.0)])


def test_kernel_caches_follow_the_fields():
    p = RPRParams(m1=1.0, m2=2.0, m3=3.0, l1=0.5, lc1=0.2, lc3=0.3, I1z=0.01, I2z=0.02,
                  I3z=0.03, g=9.0)
    assert p.kernel_args == (1.0, 2.0, 3.0, 0.5, 0.2, 0.3, 0.01, 0.02, 0.03, 9.0)
    l1, g, M23, K3, B3, A12, G1 = p.kernel_constants
    assert (l1, g, M23) == (0.5, 9.0, 5.0)
    assert K3 == pytest.approx(0.3 * 3.0)
    assert B3 == pytest.approx(0.03 + 0.09 * 3.0)
    assert A12 == pytest.approx(0.01 + 0.02 + 0.04 * 1.0)
    assert G1 == pytest.approx(9.0 * 0.2 * 1.0)
    assert p.replace(m3=1.0).kernel_constants[2] == 3.0
    assert "kernel" not in repr(p)


# --- D(q) positive definite over the stroke (no ZeroDivisionError) -------------------------


def test_singular_inertia_is_refused_naming_the_fields():
    with pytest.raises(ValueError, match=r"^I3z and lc3 cannot both be 0") as e:
        RPRParams(I3z=0.0, lc3=0.0)
    assert "d33" in str(e.value)
    RPRParams(I3z=0.0, lc3=0.1)  # either one suffices
    RPRParams(I3z=0.01, lc3=0.0)
    with pytest.raises(ValueError, match=r"^I3z and lc3"):  # m3·lc3² underflows to 0
        RPRParams(I3z=0.0, lc3=1e-170)
    # Joint 3 on the base axis (l1 + q2 = 0) with nothing else turning about it.
    bare = {"lc1": 0.0, "I1z": 0.0, "I2z": 0.0, "l1": 0.5}
    for lo in (-0.5, -0.7):
        with pytest.raises(ValueError, match=r"^lc1, I1z and I2z cannot all be 0") as e:
            RPRParams(**bare, q2_min=lo, q2_max=0.4)
        assert "q2 = -l1" in str(e.value)
    RPRParams(**bare, q2_min=-0.49, q2_max=0.4)  # the stroke stops short of the axis
    RPRParams(**bare, q2_min=-0.9, q2_max=-0.51)
    RPRParams(**{**bare, "I2z": 1e-6}, q2_min=-0.7, q2_max=0.4)


def _zero_or(lo: float, hi: float):
    real = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    return st.one_of(st.just(0.0), real)


@st.composite
def _candidate_arms(draw):
    """Parameter dicts that often sit on the corners: zero inertias, a stroke reaching −l1."""
    real = functools.partial(st.floats, allow_nan=False, allow_infinity=False)
    l1 = draw(real(0.05, 2.0))
    kind = draw(st.sampled_from(("positive", "reaches_axis", "ends_on_axis", "short")))
    if kind == "positive":
        lo = draw(real(0.0, 0.5))
    elif kind == "reaches_axis":
        lo = -l1 - draw(real(0.01, 0.5))
    elif kind == "ends_on_axis":
        lo = -l1
    else:
        lo = -l1 + draw(real(0.01, 0.5))
    hi = lo + draw(real(0.05, 1.0))
    return {"m1": draw(real(0.1, 10.0)), "m2": draw(real(0.1, 10.0)),
            "m3": draw(real(0.1, 10.0)), "l1": l1, "lc1": draw(_zero_or(1e-3, 1.0)),
            "lc3": draw(_zero_or(1e-3, 1.5)), "I1z": draw(_zero_or(1e-4, 1.0)),
            "I2z": draw(_zero_or(1e-4, 1.0)), "I3z": draw(_zero_or(1e-4, 1.0)),
            "q2_min": lo, "q2_max": hi}


def _D(kw, q1, q2, q3):
    # D(q) of seed eqs. (5)-(10), typed from the text: refused parameters cannot build RPRParams.
    m1, m2, m3, l1 = kw["m1"], kw["m2"], kw["m3"], kw["l1"]
    lc1, lc3, I1, I2, I3 = kw["lc1"], kw["lc3"], kw["I1z"], kw["I2z"], kw["I3z"]
    c3, s3 = math.cos(q3), math.sin(q3)
    d11 = (I1 + I2 + I3 + l1**2 * m2 + l1**2 * m3 + lc1**2 * m1 + lc3**2 * m3 + m2 * q2**2
           + m3 * q2**2 + 2 * l1 * m2 * q2 + 2 * l1 * m3 * q2 + 2 * l1 * lc3 * m3 * c3
           + 2 * lc3 * m3 * q2 * c3)
    d12 = -lc3 * m3 * s3
    d13 = I3 + lc3**2 * m3 + l1 * lc3 * m3 * c3 + lc3 * m3 * q2 * c3
    d22 = m2 + m3
    d23 = -lc3 * m3 * s3
    d33 = I3 + lc3**2 * m3
    return np.array([[d11, d12, d13], [d12, d22, d23], [d13, d23, d33]])


@settings(max_examples=300, deadline=None)
@given(kw=_candidate_arms(), u=st.floats(0.0, 1.0),
       q1=st.floats(-math.pi, math.pi), q3=st.floats(-math.pi, math.pi))
def test_accepted_arms_have_D_positive_definite_and_refused_ones_a_singular_D(kw, u, q1, q3):
    from rpr_core import inertia_matrix

    lo, hi = kw["q2_min"], kw["q2_max"]
    try:
        p = RPRParams(**kw)
    except ValueError as e:
        # Refused: the message names the fields, and D is singular somewhere in the stroke.
        msg = str(e)
        if msg.startswith("I3z and lc3"):
            q2 = lo + u * (hi - lo)  # d33 = 0: singular everywhere
        else:
            assert msg.startswith("lc1, I1z and I2z")
            q2 = -kw["l1"]  # joint 3 on the base axis
            assert lo <= q2 <= hi
        eig = np.linalg.eigvalsh(_D(kw, q1, q2, q3))
        assert eig[0] <= 1e-12 * eig[-1]
        return
    # Accepted: D ≻ 0 at a random q in the stroke and at the q2 nearest the base axis.
    for q2 in (lo + u * (hi - lo), min(max(-p.l1, lo), hi)):
        D = inertia_matrix(np.array([q1, q2, q3]), p)
        np.testing.assert_allclose(D, _D(kw, q1, q2, q3), rtol=1e-12, atol=1e-12)
        np.linalg.cholesky(D)  # raises LinAlgError unless positive definite
        assert np.linalg.det(D) > 0.0


def test_doctests():
    result = doctest.testmod(params)
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize("name", [n for n in RPRParams.field_names() if not n.startswith("q2")])
def test_every_field_has_a_maximum(name):
    limit = params.MAXIMA[name]
    assert getattr(RPRParams(**{name: limit}), name) == limit  # the maximum itself is allowed
    for bad in (limit * 1.001, 1e200):
        with pytest.raises(ValueError, match=f"^{name} must be <= {limit:g} "):
            RPRParams(**{name: bad})
    assert set(params.MAXIMA) == set(RPRParams.field_names())


def test_the_stroke_lies_within_its_maxima():
    limit = params.MAXIMA["q2_max"]
    RPRParams(q2_min=-limit, q2_max=limit)
    with pytest.raises(ValueError, match=f"^q2_min must be within ±{limit:g} "):
        RPRParams(q2_min=-1.001 * limit)
    with pytest.raises(ValueError, match=f"^q2_max must be within ±{limit:g} "):
        RPRParams(q2_max=1.001 * limit)


def test_at_the_maxima_the_dynamics_stay_finite():
    import numpy as np

    from rpr_core import gravity_vector, inertia_matrix, inverse_dynamics

    m = params.MAXIMA
    big = RPRParams(**{k: m[k] for k in RPRParams.field_names() if not k.startswith("q2_")},
                    q2_min=-m["q2_min"], q2_max=m["q2_max"])
    q, qd, qdd = np.array([0.3, 10.0, -1.0]), np.full(3, 50.0), np.full(3, 100.0)
    for value in (inertia_matrix(q, big), gravity_vector(q, big),
                  inverse_dynamics(q, qd, qdd, big)):
        assert np.all(np.isfinite(value))
