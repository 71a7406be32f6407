"""The one check of each kind of input: a number, a 3-vector, a state array, the parameters.

``finite_float`` and ``vec3`` serve everything that reads a 3-vector or a number from a caller, a
file, a link or a torque spec; ``single_state``, ``as_state`` and ``as_batch`` are the state
checks of the numeric modules (a fast path, then the explained general path).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rpr_core._excerpt import excerpt
from rpr_core.params import RPRParams

__all__ = ["all_finite", "as_batch", "as_state", "as_vector", "as_vectors", "check_params",
           "finite_float", "single_state", "strict_floats", "vec3", "vector"]

Vec3 = tuple[float, float, float]


def finite_float(v: Any) -> float | None:
    """``v`` as a float if it is a finite real number (not a bool), else ``None``.

    The one check of a number in a state, a link or a torque spec. An int too large for a float
    (JSON ``1`` followed by 400 zeros) is not one: ``float`` and ``math.isfinite`` raise
    ``OverflowError`` on it.

    >>> finite_float(2), finite_float(True), finite_float(10 ** 400), finite_float(float("nan"))
    (2.0, None, None, None)
    """
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:
        return None
    return f if math.isfinite(f) else None


def vec3(name: str, value: Any, *, strict: bool = False, scalar: bool = False,
         non_negative: bool = False, maximum: float | None = None) -> Vec3:
    """``value`` as three finite floats; a ``ValueError`` naming ``name`` otherwise.

    Parameters
    ----------
    name : str
        How the message names the value (``"q0"``, ``"camera.up"``, ``"Kp"``).
    value
        With ``strict``, a JSON list: a list or tuple of exactly 3 numbers, none a bool (what a
        state file, a link or a torque spec holds). Otherwise anything numpy reads as 3 numbers
        (a sequence, an array) and, with ``scalar``, one number that stands for all three.
    non_negative, maximum
        Bounds of each entry: >= 0; |v| <= ``maximum`` (``<= maximum`` with ``non_negative``).

    Examples
    --------
    >>> vec3("Kp", 2, scalar=True)
    (2.0, 2.0, 2.0)
    >>> vec3("q", [0, True, 0], strict=True)
    Traceback (most recent call last):
    ...
    ValueError: q must hold 3 finite numbers (got [0, True, 0])
    """
    f = vector(name, value, 3, strict=strict, scalar=scalar, non_negative=non_negative,
               maximum=maximum)
    return (f[0], f[1], f[2])


def vector(name: str, value: Any, n: int, *, strict: bool = False, scalar: bool = False,
           non_negative: bool = False, maximum: float | None = None) -> tuple[float, ...]:
    """``value`` as n finite floats (an arm of n joints); a ``ValueError`` naming ``name``
    otherwise. The options and messages are ``vec3``'s, which is this for n = 3."""
    floats = strict_floats(name, value, n) if strict else _array_floats(name, value, n, scalar)
    for v in floats:
        if non_negative and v < 0.0:
            raise ValueError(f"{name} must be >= 0 (got {excerpt(value)})")
        if maximum is not None and abs(v) > maximum:
            bound = f"<= {maximum:g}" if non_negative else f"within ±{maximum:g}"
            raise ValueError(f"{name} must be {bound} (got {excerpt(value)})")
    return tuple(floats)


def strict_floats(name: str, value: Any, n: int) -> list[float]:
    """``value`` as n finite floats, if it is a JSON list of exactly n numbers, none a bool (what
    a state file or a link holds for an arm of n joints); a ``ValueError`` naming ``name``
    otherwise.

    Examples
    --------
    >>> strict_floats("q", [0, 1], 2)
    [0.0, 1.0]
    >>> strict_floats("q", [0, 1], 3)
    Traceback (most recent call last):
    ...
    ValueError: q must be a list of 3 numbers (got [0, 1])
    """
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ValueError(f"{name} must be a list of {n} numbers (got {excerpt(value)})")
    floats = [finite_float(v) for v in value]
    if None in floats:
        raise ValueError(f"{name} must hold {n} finite numbers (got {excerpt(value)})")
    return floats  # type: ignore[return-value]


def _array_floats(name: str, value: Any, n: int, scalar: bool) -> list[float]:
    what = f"a number or {n} numbers" if scalar else f"{n} numbers"
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond a float
        raise ValueError(f"{name} must be {what} (got {excerpt(value)})") from None
    if a.ndim == 0 and scalar:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must be {what} (got {excerpt(value)}, of shape {a.shape})")
    floats: list[float] = a.tolist()
    if not all_finite(floats):
        raise ValueError(f"{name} must be finite (got {excerpt(value)})")
    return floats


def single_state(x: Any) -> list[float] | None:
    """The three numbers of a single state given as a list, tuple or shape-(3,) array, or ``None``.

    ``None`` means "not a plain single state": the caller takes the general (batched) path, which
    also produces the error messages. This is the fast path, so it does as little as it can.
    """
    t = type(x)
    if t is np.ndarray:
        if x.shape == (3,) and x.dtype.kind in "fiu":
            return x.tolist()
        return None
    if (t is list or t is tuple) and len(x) == 3:
        a, b, c = x
        if type(a) is float and type(b) is float and type(c) is float:
            return [a, b, c]
    return None


def as_state(name: str, x: Any, *, batch: bool = True) -> Any:
    """``x`` as a float array of shape (..., 3), or as a tuple of 3 floats when ``batch=False``.

    Raises ``ValueError`` naming ``name`` when ``x`` is not numeric, has the wrong shape, or holds a
    non-finite value.
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:  # OverflowError: an int beyond a float
        raise ValueError(f"{name} must be an array of numbers of shape (..., 3) "
                         f"({excerpt(str(e), 80)})") from None
    if a.ndim == 0 or a.shape[-1] != 3 or (not batch and a.shape != (3,)):
        want = "(3,)" if not batch else "(..., 3)"
        raise ValueError(f"{name} must have shape {want}, got shape {a.shape}")
    # one sum, without a temporary, is finite only if every entry is (overflow: the exact test)
    if not math.isfinite(a.sum()) and not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {excerpt(x)}")
    if not batch:
        return (float(a[0]), float(a[1]), float(a[2]))
    return a


def as_batch(**arrays: Any) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Validate several state arrays and broadcast them to one leading batch shape."""
    checked = [as_state(name, x) for name, x in arrays.items()]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in checked))
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(arrays, checked))
        raise ValueError(f"state arrays have incompatible batch shapes: {shapes}") from None
    return shape[:-1], [np.broadcast_to(a, shape) for a in checked]


def check_params(params: Any) -> RPRParams:
    """``params`` itself if it is an ``RPRParams``; a clear ``ValueError`` for anything else."""
    if not isinstance(params, RPRParams):
        raise ValueError(f"params must be an RPRParams, got {type(params).__name__}")
    return params


def all_finite(values: list[float]) -> bool:
    """True when every value is finite: one sum on the fast path, exact checks if that fails."""
    s = sum(values)  # inf or nan if any value is; overflow falls through to the exact check
    if s - s == 0.0:
        return True
    return all(math.isfinite(v) for v in values)


def as_vector(name: str, x: Any, n: int) -> np.ndarray:
    """``x`` as a float array of shape (..., n): the state check of an arm with n joints.

    Raises ``ValueError`` naming ``name`` when ``x`` is not numeric, has the wrong shape, or holds
    a non-finite value (``as_state`` is its n = 3 twin for the seed's arm).
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:  # OverflowError: an int beyond a float
        raise ValueError(f"{name} must be an array of numbers of shape (..., {n}) "
                         f"({excerpt(str(e), 80)})") from None
    if a.ndim == 0 or a.shape[-1] != n:
        raise ValueError(f"{name} must have shape ({n},) or (..., {n}), got shape {a.shape}")
    if not math.isfinite(a.sum()) and not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {excerpt(x)}")
    return a


def as_vectors(n: int, **arrays: Any) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Validate several (..., n) arrays (``as_vector``) and broadcast them to one batch shape."""
    checked = [as_vector(name, x, n) for name, x in arrays.items()]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in checked))
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in zip(arrays, checked))
        raise ValueError(f"state arrays have incompatible batch shapes: {shapes}") from None
    return shape[:-1], [np.broadcast_to(a, shape) for a in checked]
