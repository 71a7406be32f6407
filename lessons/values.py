"""The small ``key: value`` language of lesson front matter and fenced blocks.

A block is a sequence of lines ``key: value``. A value is plain text, or, when it starts with
``[`` or ``{``, a list or mapping written like JSON but friendlier: keys need no quotes, words need
no quotes, and numbers may be constant expressions (``pi/2``). An indented line continues the value
above it; indented lines that start with ``- `` make a list of text items. ``#`` starts a comment
line. A key may repeat only where the format says so (``hint``).

Examples
--------
>>> [(e.key, e.value) for e in parse_block(["q: [pi/2, 0.1, 0]", "plane: vertical"], 1)]
[('q', ['pi/2', 0.1, 0.0]), ('plane', 'vertical')]
>>> parse_value("{source: pd, Kp: [50, 50, 20]}")
{'source': 'pd', 'Kp': [50.0, 50.0, 20.0]}
>>> as_number("-pi/4")
-0.7853981633974483
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from lessons.expr import ExpressionError, compile_expression

__all__ = ["Entry", "ValueSyntaxError", "as_number", "parse_block", "parse_value"]

_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*:(.*)$")
_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


class ValueSyntaxError(ValueError):
    """A malformed value or block line; ``line`` is the 1-based line in the lesson file."""

    def __init__(self, message: str, line: int) -> None:
        self.message = message
        self.line = line
        super().__init__(message)


@dataclass(frozen=True)
class Entry:
    """One ``key: value`` of a block, with the line of its key."""

    key: str
    value: Any
    line: int


def parse_block(lines: Sequence[str], first_line: int) -> list[Entry]:
    """Parse the lines of a block (front matter or a fenced block) into entries, in order.

    ``first_line`` is the file line number of ``lines[0]``. Raises ``ValueSyntaxError``.
    """
    raw: list[tuple[str, int, list[str]]] = []  # key, line, value lines
    for n, line in enumerate(lines, start=first_line):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            if raw and not stripped:
                raw[-1][2].append("")  # keep paragraph breaks in multi-line text
            continue
        if line[:1] in (" ", "\t"):
            if not raw:
                raise ValueSyntaxError(f"indented line before any key: {stripped!r}", n)
            raw[-1][2].append(stripped)
            continue
        m = _KEY.match(line)
        if m is None:
            raise ValueSyntaxError(f"expected 'key: value', got {stripped!r}", n)
        raw.append((m.group(1), n, [m.group(2).strip()]))
    out = []
    for key, n, parts in raw:
        while parts and not parts[-1]:
            parts.pop()
        out.append(Entry(key, _value_of(parts, n), n))
    return out


def _value_of(parts: list[str], line: int) -> Any:
    if not parts:  # "key:" with nothing after it, on its line or below
        return ""
    head, rest = parts[0], [p for p in parts[1:]]
    if not head and rest and all(p.startswith("- ") or p == "-" or not p for p in rest):
        return [p[1:].strip() for p in rest if p]
    text = "\n".join([head, *rest]).strip() if head else "\n".join(rest).strip()
    if text.startswith(("[", "{")) or (len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'"):
        return parse_value(text, line)
    return text


def parse_value(text: str, line: int = 0) -> Any:
    """Parse a list/mapping/scalar value written in the relaxed JSON of lesson blocks."""
    p = _Reader(text, line)
    value = p.value()
    p.space()
    if p.i != len(p.s):
        raise ValueSyntaxError(f"unexpected {p.s[p.i:]!r} after the value", line)
    return value


class _Reader:
    def __init__(self, s: str, line: int) -> None:
        self.s, self.i, self.line = s, 0, line

    def fail(self, message: str) -> ValueSyntaxError:
        return ValueSyntaxError(f"{message} in {self.s!r}", self.line)

    def space(self) -> None:
        while self.i < len(self.s) and self.s[self.i].isspace():
            self.i += 1

    def value(self) -> Any:
        self.space()
        if self.i >= len(self.s):
            raise self.fail("missing value")
        c = self.s[self.i]
        if c == "[":
            return self.sequence()
        if c == "{":
            return self.mapping()
        if c in "\"'":
            return self.quoted()
        return self.scalar()

    def sequence(self) -> list[Any]:
        self.i += 1
        items: list[Any] = []
        while True:
            self.space()
            if self.i < len(self.s) and self.s[self.i] == "]":
                self.i += 1
                return items
            items.append(self.value())
            self.space()
            if self.i < len(self.s) and self.s[self.i] == ",":
                self.i += 1
            elif not (self.i < len(self.s) and self.s[self.i] == "]"):
                raise self.fail("expected ',' or ']'")

    def mapping(self) -> dict[str, Any]:
        self.i += 1
        out: dict[str, Any] = {}
        while True:
            self.space()
            if self.i < len(self.s) and self.s[self.i] == "}":
                self.i += 1
                return out
            if self.i < len(self.s) and self.s[self.i] in "\"'":
                key = self.quoted()
            else:
                m = re.compile(r"[A-Za-z_][A-Za-z0-9_]*").match(self.s, self.i)
                if m is None:
                    raise self.fail("expected a key")
                key, self.i = m.group(0), m.end()
            self.space()
            if not (self.i < len(self.s) and self.s[self.i] == ":"):
                raise self.fail(f"expected ':' after key {key!r}")
            self.i += 1
            if key in out:
                raise self.fail(f"key {key!r} given twice")
            out[key] = self.value()
            self.space()
            if self.i < len(self.s) and self.s[self.i] == ",":
                self.i += 1
            elif not (self.i < len(self.s) and self.s[self.i] == "}"):
                raise self.fail("expected ',' or '}'")

    def quoted(self) -> str:
        quote = self.s[self.i]
        j = self.i + 1
        while j < len(self.s) and self.s[j] != quote:
            j += 2 if self.s[j] == "\\" else 1
        if j >= len(self.s):
            raise self.fail("unterminated string")
        token = self.s[self.i:j + 1]
        self.i = j + 1
        if quote == '"':
            try:
                return str(json.loads(token))
            except json.JSONDecodeError:
                raise self.fail(f"bad string {token}") from None
        return token[1:-1]

    def scalar(self) -> Any:
        depth, j = 0, self.i
        while j < len(self.s):
            c = self.s[j]
            if c == "(":
                depth += 1
            elif c == ")":
                depth -= 1
            elif depth == 0 and c in ",]}":
                break
            j += 1
        token = self.s[self.i:j].strip()
        self.i = j
        if not token:
            raise self.fail("missing value")
        if token in ("true", "false"):
            return token == "true"
        if token == "null":
            return None
        try:
            return float(token)
        except ValueError:
            return token  # a word or a constant expression: the consumer decides


def as_number(value: Any) -> float:
    """A number from a parsed value: a float, or a constant expression like ``pi/2``.

    Raises ``ValueError`` (``ExpressionError``) for anything else.
    """
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(compile_expression(value).evaluate({}))
        except ExpressionError as e:
            raise ValueError(f"expected a number, got {value!r} ({e.message})") from None
    raise ValueError(f"expected a number, got {value!r}")
