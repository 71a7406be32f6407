"""How an error message quotes a value it refuses: short, and the same everywhere.

A message that quotes what a student typed, a URL or a file carries only a short excerpt of it
(``excerpt``), so a megabyte of pasted text never becomes a megabyte of message. Escaping is the
display's job (``html.escape`` before any HTML or Markdown): this module only shortens.
"""

from __future__ import annotations

from typing import Any

__all__ = ["EXCERPT_CHARS", "excerpt"]

EXCERPT_CHARS = 40  # characters of a quoted value kept in a message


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
