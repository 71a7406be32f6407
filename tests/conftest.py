"""Shared fixtures of the test suite: hypothesis profile and the (slow) symbolic derivation."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

# Fixed, reproducible examples; no deadline (the machine is shared and timings vary).
settings.register_profile(
    "rpr", derandomize=True, deadline=None, max_examples=40,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("rpr")


@pytest.fixture(scope="session")
def derivation():  # type: ignore[no-untyped-def]
    """``rpr_core.symbolic.derive()``, run once per test session (a few seconds)."""
    from rpr_core import symbolic

    return symbolic.derive()


@pytest.fixture(scope="session")
def seed():  # type: ignore[no-untyped-def]
    """The seed's printed formulas typed into ``tests/seed_equations.py``."""
    from seed_equations import seed as typed

    return typed()
