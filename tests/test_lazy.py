"""rpr_core/_lazy.py: computed once per object, on first read, on a frozen dataclass too."""

from __future__ import annotations

import doctest
import threading
from dataclasses import FrozenInstanceError, dataclass

import pytest

from rpr_core import _lazy
from rpr_core._lazy import lazy


@dataclass(frozen=True)
class _Arm:
    x: float
    calls: list[int]

    @lazy
    def twice(self) -> float:
        """Two x."""
        self.calls.append(1)
        return 2 * self.x


def test_computed_once_per_object_and_kept():
    a, b = _Arm(1.5, []), _Arm(4.0, [])
    assert (a.twice, a.twice, b.twice) == (3.0, 3.0, 8.0)
    assert len(a.calls) == 1 and len(b.calls) == 1
    with pytest.raises(FrozenInstanceError):
        a.x = 2.0  # type: ignore[misc]
    assert _Arm.twice.__doc__ == "Two x."


def test_no_lock_is_shared_between_objects():
    """A read that is computing does not hold up a read of another object's value."""
    started, release = threading.Event(), threading.Event()

    @dataclass(frozen=True)
    class Slow:
        wait: bool

        @lazy
        def value(self) -> int:
            if self.wait:
                started.set()
                assert release.wait(30)
            return 1

    t = threading.Thread(target=lambda: Slow(True).value)
    t.start()
    assert started.wait(30)
    other = threading.Thread(target=lambda: Slow(False).value)
    other.start()
    other.join(10)
    blocked = other.is_alive()  # it would wait here if the two shared a lock
    release.set()
    t.join(30)
    other.join(30)
    assert not blocked


def test_doctests():
    assert doctest.testmod(_lazy).failed == 0
