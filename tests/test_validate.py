"""rpr_core._validate: the one number check and the one 3-vector check, in both their forms."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

from rpr_core import _validate
from rpr_core._validate import finite_float, vec3


def test_doctests() -> None:
    assert doctest.testmod(_validate).failed == 0


@pytest.mark.parametrize(("value", "expected"), [
    (2, 2.0), (-0.5, -0.5), (np.float64(1.5), 1.5),
    (True, None), ("1", None), (None, None), (10 ** 400, None), (float("inf"), None),
    (float("nan"), None),
])
def test_finite_float(value: object, expected: float | None) -> None:
    assert finite_float(value) == expected


def test_array_like_vectors_and_a_scalar_for_all_three() -> None:
    assert vec3("q", np.array([1, 2, 3])) == (1.0, 2.0, 3.0)
    assert vec3("q", (0.5, 0, -1)) == (0.5, 0.0, -1.0)
    assert vec3("Kp", 4, scalar=True) == (4.0, 4.0, 4.0)
    assert all(type(v) is float for v in vec3("q", np.array([1, 2, 3])))
    with pytest.raises(ValueError, match=r"^Kp must be 3 numbers \(got 4, of shape \(\)\)"):
        vec3("Kp", 4)
    with pytest.raises(ValueError, match=r"^q0 must be 3 numbers \(got \[1, 2\], of shape"):
        vec3("q0", [1, 2])
    with pytest.raises(ValueError, match="^Kd must be a number or 3 numbers"):
        vec3("Kd", "fast", scalar=True)
    with pytest.raises(ValueError, match="^qd must be finite"):
        vec3("qd", [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="^q must be 3 numbers"):
        vec3("q", [0, 10 ** 400, 0])  # an int beyond a float


def test_strict_vectors_are_json_lists_of_numbers() -> None:
    assert vec3("tau", [1, 2, 3], strict=True) == (1.0, 2.0, 3.0)
    for bad in (np.array([1.0, 2.0, 3.0]), "1,2,3", [1, 2], 5):
        with pytest.raises(ValueError, match="^tau must be a list of 3 numbers"):
            vec3("tau", bad, strict=True)
    for bad in ([1, True, 3], [1, "2", 3], [1, float("inf"), 3], [1, 10 ** 400, 3]):
        with pytest.raises(ValueError, match="^tau must hold 3 finite numbers"):
            vec3("tau", bad, strict=True)


@pytest.mark.parametrize("strict", [False, True])
def test_bounds(strict: bool) -> None:
    assert vec3("Kp", [0, 1, 2], strict=strict, non_negative=True, maximum=2.0) == (0.0, 1.0, 2.0)
    with pytest.raises(ValueError, match=r"^Kp must be >= 0 \(got \[1, -1, 1\]\)"):
        vec3("Kp", [1, -1, 1], strict=strict, non_negative=True)
    with pytest.raises(ValueError, match=r"^Kp must be <= 10 \(got \[1, 11, 1\]\)"):
        vec3("Kp", [1, 11, 1], strict=strict, non_negative=True, maximum=10.0)
    with pytest.raises(ValueError, match=r"^q_ref must be within ±10 \(got \[-11, 0, 0\]\)"):
        vec3("q_ref", [-11, 0, 0], strict=strict, maximum=10.0)
