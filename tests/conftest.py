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


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Two queues for pytest-xdist's two workers (``-n 2 --dist loadgroup``, pyproject.toml).

    The browser and protocol tests start servers and Chromium processes, share their module
    fixtures and measure latencies: they run one after another in one group. The click-through
    (tests/browser/test_click_through.py, a third of the suite's time) is a group of its own, so
    that the worker that runs the fast tests goes on with it."""
    for item in items:
        parts = item.path.parts
        if item.path.name == "test_click_through.py":
            item.add_marker(pytest.mark.xdist_group("click-through"))
        elif "browser" in parts or "protocol" in parts:
            item.add_marker(pytest.mark.xdist_group("servers"))
