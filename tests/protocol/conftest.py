"""Fixtures of the protocol tests: a running lab for each test module."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from app.config import ServerConfig
from app.server import LabServer


@pytest.fixture(scope="module")
def lab() -> Iterator[Any]:
    """A ``LabServer`` on a free port (a module that needs a lecturer token defines its own)."""
    server = LabServer(ServerConfig(port=0)).start()
    try:
        yield server
    finally:
        server.stop()
