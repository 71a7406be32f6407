"""Text that must stay text: what a student could paste into a field, a link or a file name.

Shared by the unit tests of the panels' messages and the browser tests
(tests/browser/test_untrusted_text.py). Each script payload sets ``window.__pwned`` when it runs.
"""

from __future__ import annotations

__all__ = ["LONG", "MARKUP", "PAYLOADS", "assert_inert"]

MARKUP: dict[str, str] = {
    "svg script": "<svg><script>window.__pwned=1</script></svg>",
    "iframe srcdoc": '<iframe srcdoc="<script>parent.__pwned=1</script>">',
    "img onerror": '<img src=x onerror="window.__pwned=1">',
    "style": "<style>body{display:none}</style>",
    "braces": "{{x}} ${x}",
    "markdown": "[x](javascript:window.__pwned=1) **b**",
}
LONG = "<b>" + "x" * 100_000  # a very long string (that starts like markup)
PAYLOADS: dict[str, str] = {**MARKUP, "long": LONG}


def assert_inert(content: str) -> None:
    """``content`` (HTML a panel built) holds none of the payloads' markup unescaped."""
    for tag in ("<svg", "<script", "<iframe", "<img src=x", "<style", "<b>"):
        assert tag not in content, (tag, content[:300])
    assert "href=\"javascript" not in content.replace("'", '"'), content[:300]
    assert "x" * 1000 not in content, "a message quoted a long value whole"
