"""Hypothesis strategies shared by the rpr_core tests: random arms and states."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from rpr_core import RPRParams


def _real(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def arms(draw: st.DrawFn, *, gravity: bool | None = None) -> RPRParams:
    """A random, physically sensible arm: every inertia > 0 so that D is positive definite.

    ``gravity=None`` draws the vertical or the horizontal plane; True/False forces one.
    """
    if gravity is None:
        gravity = draw(st.booleans())
    l1 = draw(_real(0.1, 2.0))
    return RPRParams(
        m1=draw(_real(0.1, 10.0)), m2=draw(_real(0.1, 10.0)), m3=draw(_real(0.1, 10.0)),
        l1=l1, lc1=draw(_real(0.0, l1)), lc3=draw(_real(0.0, 1.5)), l3=draw(_real(0.1, 2.0)),
        I1z=draw(_real(0.001, 1.0)), I2z=draw(_real(0.001, 1.0)), I3z=draw(_real(0.001, 1.0)),
        g=draw(_real(1.0, 20.0)) if gravity else 0.0,
        q2_min=0.0, q2_max=1.0,
    )


def vectors(bound: float = 5.0) -> st.SearchStrategy[np.ndarray]:
    """A shape-(3,) float vector with entries in [-bound, bound]."""
    return st.tuples(_real(-bound, bound), _real(-bound, bound), _real(-bound, bound)).map(
        lambda t: np.array(t, dtype=float))


def positions() -> st.SearchStrategy[np.ndarray]:
    """Joint positions: both angles over a full turn, the slider in [-0.05, 1] m (so d > 0)."""
    return st.tuples(_real(-math.pi, math.pi), _real(-0.05, 1.0), _real(-math.pi, math.pi)).map(
        lambda t: np.array(t, dtype=float))


def states() -> st.SearchStrategy[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q, q̇, q̈), each shape (3,)."""
    return st.tuples(positions(), vectors(4.0), vectors(10.0))


def random_batch(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """A batch (q, q̇, q̈) of the given leading shape, drawn like ``states``."""
    q = np.stack([rng.uniform(-math.pi, math.pi, shape), rng.uniform(-0.05, 1.0, shape),
                  rng.uniform(-math.pi, math.pi, shape)], axis=-1)
    return q, rng.uniform(-4.0, 4.0, shape + (3,)), rng.uniform(-10.0, 10.0, shape + (3,))
