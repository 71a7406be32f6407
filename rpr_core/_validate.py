"""Checks of the shape and finiteness of state arguments, shared by the numeric modules."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rpr_core._excerpt import excerpt
from rpr_core.params import RPRParams

__all__ = ["all_finite", "as_batch", "as_state", "check_params", "single_state"]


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
