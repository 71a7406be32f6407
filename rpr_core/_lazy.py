"""``lazy``: an attribute computed on first read and kept, without a lock.

``functools.cached_property`` before Python 3.12 takes one lock per attribute that every instance
shares: two browser tabs reading D of their own states at the same moment would wait for each
other. The values here are pure functions of a frozen object, so two threads that race compute
the same value twice, which is harmless, and neither waits.

>>> class Square:
...     def __init__(self, x): self.x = x
...     @lazy
...     def area(self):
...         print("computed")
...         return self.x ** 2
>>> s = Square(3)
>>> s.area
computed
9
>>> s.area
9
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar, overload

__all__ = ["lazy"]

T = TypeVar("T")


class lazy(Generic[T]):
    """Non-data descriptor: the first read stores the value in the instance's ``__dict__``, which
    then shadows the descriptor (also on frozen dataclasses, as ``cached_property`` does)."""

    def __init__(self, fn: Callable[[Any], T]) -> None:
        self.fn = fn
        self.name = fn.__name__
        self.__doc__ = fn.__doc__

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> lazy[T]: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> T: ...

    def __get__(self, obj: object | None, owner: type | None = None) -> T | lazy[T]:
        if obj is None:
            return self
        value = self.fn(obj)
        obj.__dict__[self.name] = value
        return value
