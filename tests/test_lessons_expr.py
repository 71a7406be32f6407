"""The lessons' safe expression language (lessons/expr.py)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lessons.expr import CONDITION, NUMBER, ExpressionError, compile_expression

NAMES = {"d12", "d13", "q1", "q2", "qd1", "t"}


def ev(text: str, **ns: float) -> object:
    return compile_expression(text, NAMES).evaluate(ns)


@pytest.mark.parametrize(("text", "expected"), [
    ("1 + 2 * 3", 7.0),
    ("(1 + 2) * 3", 9.0),
    ("2 ** 3 ** 2", 512.0),  # right-associative, as in Python and mathematics
    ("-2 ** 2", -4.0),
    ("7 % 3", 1.0),
    ("1 / 4", 0.25),
    ("abs(-3) + min(4, 2, 3) + max(1, 5)", 10.0),
    ("sqrt(16) + hypot(3, 4)", 9.0),
    ("sin(pi / 2) + cos(0)", 2.0),
    ("atan2(1, 1) * 4", math.pi),
    ("degrees(pi) + radians(180)", 180.0 + math.pi),
    ("exp(log(2.5))", 2.5),
    ("1e-3 * 1000", 1.0),
])
def test_arithmetic(text: str, expected: float) -> None:
    assert ev(text) == pytest.approx(expected, rel=1e-15)


def test_names_are_read_from_the_namespace_and_reported() -> None:
    e = compile_expression("abs(d12) < 1e-3 and q1 > pi / 4", NAMES)
    assert e.kind == CONDITION
    assert e.names == {"d12", "q1"}  # pi is a constant, abs a function
    assert e.evaluate({"d12": 1e-4, "q1": 1.0}) is True
    assert e.evaluate({"d12": 1e-2, "q1": 1.0}) is False
    assert e.evaluate({"d12": 1e-4, "q1": 0.5}) is False


@pytest.mark.parametrize(("text", "expected"), [
    ("0 < q2 < 0.3", True), ("0 < q2 < 0.1", False), ("q2 == 0.2", True), ("q2 != 0.2", False),
    ("not q2 > 1", True), ("q2 > 1 or q2 < 0.5", True), ("q2 >= 0.2 and q2 <= 0.2", True),
])
def test_conditions(text: str, expected: bool) -> None:
    assert ev(text, q2=0.2) is expected


def test_and_short_circuits_so_missing_simulation_values_are_not_needed() -> None:
    e = compile_expression("q1 > 1 and t > 2", NAMES)
    assert e.evaluate({"q1": 0.0}) is False  # t absent: never read


def test_kinds() -> None:
    assert compile_expression("d12 * 2", NAMES).kind == NUMBER
    assert compile_expression("d12 < 2", NAMES).kind == CONDITION


@pytest.mark.parametrize(("text", "message"), [
    ("__import__('os')", "unknown function '__import__'"),
    ("__import__('os').system('ls')", "only the functions abs, min"),
    ("q1.real", "Attribute is not allowed"),
    ("().__class__", "Attribute is not allowed"),
    ("[1, 2][0]", "is not allowed"),
    ("{'a': 1}", "Dict is not allowed"),
    ("'text'", "only numbers are allowed"),
    ("True", "only numbers are allowed"),
    ("lambda: 1", "Lambda is not allowed"),
    ("[x for x in (1, 2)]", "ListComp is not allowed"),
    ("q1 if q2 else d12", "IfExp is not allowed"),
    ("(q1 := 3)", "NamedExpr is not allowed"),
    ("open('f')", "unknown function 'open'"),
    ("eval('1')", "unknown function 'eval'"),
    ("abs(x=1)", "takes no keyword arguments"),
    ("max(*q1)", "does not take *arguments"),
    ("sqrt(1, 2)", "takes 1 argument(s), got 2"),
    ("min(1)", "takes at least 2 argument(s)"),
    ("q1 // 2", "FloorDiv is not allowed"),
    ("q1 << 2", "LShift is not allowed"),
    ("~q1", "Invert is not allowed"),
    ("q1 in q2", "In is not allowed"),
    ("q1 is q2", "Is is not allowed"),
    ("abs", "abs is a function"),
    ("d21", "unknown name 'd21' (did you mean "),
    ("zzz", "unknown name 'zzz'"),
    ("abs(d12) < 1e-3 and d13", "'and' needs a condition, but 'd13' is a number"),
    ("(q1 < 1) + 2", "'+' needs a number"),
    ("not q1", "'not' needs a condition"),
    ("abs(q1 < 2)", "abs() needs a number"),
    ("q1 <", "syntax error"),
    ("", "empty expression"),
    ("1 +" + " 1 +" * 300 + " 1", "longer than"),
])
def test_rejected(text: str, message: str) -> None:
    with pytest.raises(ExpressionError) as info:
        compile_expression(text, NAMES)
    assert message in str(info.value)


def test_errors_carry_the_column() -> None:
    with pytest.raises(ExpressionError) as info:
        compile_expression("abs(d12) < 1e-3 and zz > 1", NAMES)
    assert info.value.column == 21
    assert str(info.value).startswith("column 21: unknown name 'zz'")


def test_deep_nesting_is_refused() -> None:
    with pytest.raises(ExpressionError, match="nested too deeply"):
        compile_expression("-" * 60 + "1")


@pytest.mark.parametrize(("text", "ns", "message"), [
    ("1 / q1", {"q1": 0.0}, "division by zero"),
    ("sqrt(q1)", {"q1": -1.0}, "math domain error"),
    ("log(q1)", {"q1": 0.0}, "math domain error"),
    ("10 ** q1", {"q1": 400.0}, "range error"),  # overflow is an error, never inf
    ("exp(q1)", {"q1": 1e4}, "range"),
    ("q1 * q1", {"q1": 1e200}, "not a finite number"),
    ("q1 + 1", {}, "q1 is not available now"),
])
def test_evaluation_errors(text: str, ns: dict[str, float], message: str) -> None:
    e = compile_expression(text, NAMES)
    with pytest.raises(ExpressionError) as info:
        e.evaluate(ns)
    assert message in str(info.value)


def test_huge_integer_powers_cannot_hang() -> None:
    # Python's int ** would compute a 10-billion-digit number; literals are floats here.
    with pytest.raises(ExpressionError, match="range"):
        compile_expression("2 ** 10 ** 10").evaluate({})


# Independent oracle: Python's own arithmetic on the same text (generated, trusted input).
_numbers = st.floats(min_value=-100, max_value=100, allow_nan=False).map(lambda x: f"{x!r}")


@st.composite
def _arith(draw: st.DrawFn, depth: int = 0) -> str:
    if depth > 3 or draw(st.booleans()):
        return draw(_numbers)
    op = draw(st.sampled_from(["+", "-", "*"]))
    return f"({draw(_arith(depth + 1))} {op} {draw(_arith(depth + 1))})"


@settings(max_examples=60, deadline=None, derandomize=True)
@given(_arith())
def test_arithmetic_agrees_with_python(text: str) -> None:
    expected = eval(text, {"__builtins__": {}})  # noqa: S307 - the test's oracle, not the library
    assert compile_expression(text).evaluate({}) == pytest.approx(expected, rel=1e-12,
                                                                   abs=1e-12)
