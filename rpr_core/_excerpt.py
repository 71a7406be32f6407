"""How an error message quotes a value it refuses: short, and the same everywhere.

A message that quotes what a student typed, a URL or a file carries only a short excerpt of it
(``excerpt``), so a megabyte of pasted text never becomes a megabyte of message. Escaping is the
display's job (``html.escape`` before any HTML or Markdown): this module only shortens.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = ["EXCERPT_CHARS", "EXCERPT_NAMES", "excerpt", "excerpt_names"]

EXCERPT_CHARS = 40  # characters of a quoted value kept in a message
EXCERPT_NAMES = 5  # names (e.g. unknown fields) quoted in one message


def excerpt(value: Any, limit: int = EXCERPT_CHARS) -> str:
    """``repr(value)``, cut to ``limit`` characters with "…" and the full length when longer.

    >>> excerpt(1.5)
    '1.5'
    >>> excerpt("x" * 100, limit=10)
    "'xxxxxxxx… (102 characters)"
    """
    try:
        text = repr(value)
    except Exception:  # a hostile __repr__ must not turn a refusal into a crash
        text = f"<{type(value).__name__}>"
    if len(text) <= limit:
        return text
    return f"{text[: limit - 1]}… ({len(text)} characters)"


def excerpt_names(names: Iterable[Any], most: int = EXCERPT_NAMES) -> str:
    """Names a message refuses (unknown fields...), sorted, each an ``excerpt``, at most ``most``.

    >>> excerpt_names(["b", "a"])
    "'a', 'b'"
    >>> excerpt_names([f"f{i}" for i in range(7)], most=2)
    "'f0', 'f1' and 5 more"
    """
    shown = sorted(map(str, names))
    text = ", ".join(excerpt(n) for n in shown[:most])
    return text + (f" and {len(shown) - most} more" if len(shown) > most else "")
