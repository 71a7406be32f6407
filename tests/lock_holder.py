"""``held_elsewhere``: another thread holds a lock while a test checks that nothing waits."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from typing import Any


@contextlib.contextmanager
def held_elsewhere(hold: Callable[[], Any], timeout: float = 60.0) -> Iterator[None]:
    """Run the block while another thread is inside ``with hold():`` (a lock, or a context
    manager that takes one); the thread lets go when the block ends."""
    held, release = threading.Event(), threading.Event()

    def hog() -> None:
        with hold():
            held.set()
            release.wait(timeout)

    th = threading.Thread(target=hog, daemon=True)
    th.start()
    try:
        assert held.wait(timeout), "the other thread never got the lock"
        yield
    finally:
        release.set()
        th.join(timeout)
