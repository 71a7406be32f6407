"""rpr_core.params.RPRParams: validation rules, each naming its field; round trips; caches."""

from __future__ import annotations

import dataclasses
import doctest
import math

import pytest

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


def test_doctests():
    result = doctest.testmod(params)
    assert result.attempted > 0 and result.failed == 0
