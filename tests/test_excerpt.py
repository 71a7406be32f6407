"""rpr_core._excerpt: a refused value is quoted short, whatever it is."""

from __future__ import annotations

import doctest

import pytest

from rpr_core import RPRParams, _excerpt
from rpr_core._excerpt import EXCERPT_CHARS, excerpt


def test_doctests() -> None:
    assert doctest.testmod(_excerpt).failed == 0


@pytest.mark.parametrize("value", ["<svg><script>alert(1)</script></svg>" * 50, 10**400,
                                   list(range(10_000)), b"\x00" * 5000])
def test_long_values_are_cut_to_the_limit(value: object) -> None:
    text = excerpt(value)
    head, _, tail = text.partition("…")
    assert len(head) == EXCERPT_CHARS - 1
    assert tail == f" ({len(repr(value))} characters)"


def test_a_hostile_repr_is_not_raised() -> None:
    class Evil:
        def __repr__(self) -> str:
            raise RuntimeError("no")

    assert excerpt(Evil()) == "<Evil>"


def test_params_quote_an_excerpt_and_refuse_huge_integers() -> None:
    with pytest.raises(ValueError, match=r"^m1 is too large \(got 1000") as e:
        RPRParams(m1=10**400)
    assert len(str(e.value)) < 100
    with pytest.raises(ValueError, match="^m2 must be a real number") as e:
        RPRParams(m2="x" * 10_000)  # type: ignore[arg-type]
    assert len(str(e.value)) < 100
