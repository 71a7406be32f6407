"""The lessons' expression language: a small, safe calculator over named live quantities.

A lesson's checks (``abs(d12) < 1e-3``), numeric answers (``m2 + m3``) and constant values in
set-ups (``pi/2``) are written in this language. It is parsed with Python's :mod:`ast` and only an
allow-list of node types is accepted; nothing is ever passed to ``eval``. What is allowed:

- numbers (``0.5``, ``1e-3``; always floats), names of live quantities, and the constant ``pi``;
- arithmetic ``+ - * / **`` and ``%``, unary ``-`` / ``+``, parentheses;
- comparisons ``< <= > >= == !=`` (chains like ``0 < q2 < 0.1`` too);
- ``and``, ``or``, ``not`` over comparisons;
- the functions in :data:`FUNCTIONS` (``abs, min, max, sqrt, sin, cos, ...``), positional arguments.

Every expression has a static type: *number* or *condition* (true/false). Arithmetic takes
numbers; ``and``/``or``/``not`` take conditions; a comparison of numbers is a condition. Mixing
them is an error found when the lesson is loaded, not when a student is half way through.

Examples
--------
>>> e = compile_expression("abs(d12) < 1e-3", names={"d12"})
>>> e.kind, sorted(e.names)
('condition', ['d12'])
>>> e.evaluate({"d12": 2e-4})
True
>>> compile_expression("pi / 2").evaluate({})
1.5707963267948966
>>> compile_expression("__import__('os')")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
lessons.expr.ExpressionError: column 1: unknown function '__import__'; known: abs, min, ...
"""

from __future__ import annotations

import ast
import difflib
import math
import operator
import re
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["CONSTANTS", "FUNCTIONS", "Expression", "ExpressionError", "compile_expression"]

MAX_LENGTH = 500  # characters: a check is a line, not a program
MAX_DEPTH = 40  # nesting of the syntax tree


def _finite(x: float) -> float:
    if not math.isfinite(x):
        raise ArithmeticError("result is not a finite number")
    return x


def _pow(a: float, b: float) -> float:
    # math.pow raises on overflow and domain errors instead of returning complex numbers.
    return math.pow(a, b)


# name -> (function, minimum number of arguments, maximum (None: any))
FUNCTIONS: dict[str, tuple[Callable[..., float], int, int | None]] = {
    "abs": (abs, 1, 1),
    "min": (min, 2, None),
    "max": (max, 2, None),
    "sqrt": (math.sqrt, 1, 1),
    "sin": (math.sin, 1, 1),
    "cos": (math.cos, 1, 1),
    "tan": (math.tan, 1, 1),
    "atan2": (math.atan2, 2, 2),
    "exp": (math.exp, 1, 1),
    "log": (math.log, 1, 1),
    "hypot": (math.hypot, 2, None),
    "degrees": (math.degrees, 1, 1),
    "radians": (math.radians, 1, 1),
}
CONSTANTS: dict[str, float] = {"pi": math.pi}

_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
    ast.Div: operator.truediv, ast.Pow: _pow, ast.Mod: math.fmod,
}
_COMPARE: dict[type, Callable[[float, float], bool]] = {
    ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
    ast.Eq: operator.eq, ast.NotEq: operator.ne,
}
_SYMBOL = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**", ast.Mod: "%",
           ast.And: "and", ast.Or: "or", ast.Not: "not", ast.USub: "-", ast.UAdd: "+"}

NUMBER = "number"
CONDITION = "condition"


class ExpressionError(ValueError):
    """A malformed or unsafe expression, or one that cannot be evaluated.

    ``column`` is 1-based within the expression text (``None`` when it does not apply).
    """

    def __init__(self, message: str, column: int | None = None) -> None:
        self.message = message
        self.column = column
        super().__init__(message if column is None else f"column {column}: {message}")


# A compiled node is a closure ``namespace -> value`` plus its static type.
_Eval = Callable[[Mapping[str, Any]], Any]


@dataclass(frozen=True)
class Expression:
    """A checked expression, ready to evaluate against a namespace of live quantities.

    Attributes
    ----------
    text : str
        The source as written in the lesson.
    kind : str
        ``"number"`` or ``"condition"``.
    names : frozenset of str
        The live quantities it reads (constants and functions excluded).
    """

    text: str
    kind: str
    names: frozenset[str]
    _run: _Eval

    def evaluate(self, namespace: Mapping[str, Any]) -> Any:
        """The value (a float, or a bool for a condition) given the live quantities.

        Raises
        ------
        ExpressionError
            A name missing from ``namespace`` (e.g. a simulation value while none runs), or an
            arithmetic failure (division by zero, ``sqrt`` of a negative number, overflow).
        """
        try:
            return self._run(namespace)
        except ExpressionError:
            raise
        except (ArithmeticError, ValueError, TypeError) as e:
            raise ExpressionError(f"cannot evaluate {self.text!r}: {e}") from None


def compile_expression(text: str, names: Collection[str] = ()) -> Expression:
    """Parse and check ``text``; ``names`` are the live quantities it may read.

    Raises
    ------
    ExpressionError
        Syntax errors, disallowed constructs (attributes, subscripts, keyword arguments, strings,
        lambdas, ...), unknown names or functions, wrong argument counts and type mismatches.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"an expression must be text (got {text!r})")
    source = text.strip()
    if not source:
        raise ExpressionError("empty expression")
    if len(source) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as e:
        col = max(1, e.offset) if e.offset is not None else None
        raise ExpressionError(f"syntax error: {e.msg}", col) from None
    used: set[str] = set()
    run, kind = _Compiler(frozenset(names), used).compile(tree.body, 0)
    return Expression(text=source, kind=kind, names=frozenset(used), _run=run)


class _Compiler:
    def __init__(self, names: frozenset[str], used: set[str]) -> None:
        self.names = names
        self.used = used

    def fail(self, node: ast.AST, message: str) -> ExpressionError:
        return ExpressionError(message, getattr(node, "col_offset", -1) + 1)

    def want(self, node: ast.expr, depth: int, kind: str, what: str) -> _Eval:
        run, got = self.compile(node, depth)
        if got != kind:
            raise self.fail(node, f"{what} needs a {kind}, but "
                                  f"{ast.unparse(node)!r} is a {got}")
        return run

    def compile(self, node: ast.expr, depth: int) -> tuple[_Eval, str]:
        if depth > MAX_DEPTH:
            raise self.fail(node, "expression nested too deeply")
        handler = {
            ast.Constant: self.constant, ast.Name: self.name_node, ast.UnaryOp: self.unary,
            ast.BinOp: self.binary, ast.BoolOp: self.boolean, ast.Compare: self.compare,
            ast.Call: self.call_node,
        }.get(type(node))
        if handler is None:
            raise self.fail(node, f"{type(node).__name__} is not allowed in an expression "
                                  f"({ast.unparse(node)!r})")
        return handler(node, depth + 1)

    def constant(self, node: Any, depth: int) -> tuple[_Eval, str]:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(node, f"only numbers are allowed as literals (got {value!r})")
        number = float(value)
        return (lambda ns: number), NUMBER

    def name_node(self, node: Any, depth: int) -> tuple[_Eval, str]:
        return self.name(node), NUMBER

    def call_node(self, node: Any, depth: int) -> tuple[_Eval, str]:
        return self.call(node, depth), NUMBER

    def unary(self, node: Any, depth: int) -> tuple[_Eval, str]:
        if isinstance(node.op, ast.Not):
            inner = self.want(node.operand, depth, CONDITION, "'not'")
            return (lambda ns: not inner(ns)), CONDITION
        if isinstance(node.op, (ast.USub, ast.UAdd)):
            inner = self.want(node.operand, depth, NUMBER, f"unary '{_SYMBOL[type(node.op)]}'")
            if isinstance(node.op, ast.USub):
                return (lambda ns: -inner(ns)), NUMBER
            return inner, NUMBER
        raise self.fail(node, f"operator {type(node.op).__name__} is not allowed")

    def binary(self, node: Any, depth: int) -> tuple[_Eval, str]:
        fn = _BINARY.get(type(node.op))
        if fn is None:
            raise self.fail(node, f"operator {type(node.op).__name__} is not allowed "
                                  "(use + - * / ** %)")
        sym = _SYMBOL[type(node.op)]
        left = self.want(node.left, depth, NUMBER, f"'{sym}'")
        right = self.want(node.right, depth, NUMBER, f"'{sym}'")
        return (lambda ns: _finite(fn(left(ns), right(ns)))), NUMBER

    def boolean(self, node: Any, depth: int) -> tuple[_Eval, str]:
        parts = [self.want(v, depth, CONDITION, f"'{_SYMBOL[type(node.op)]}'")
                 for v in node.values]
        if isinstance(node.op, ast.And):
            return (lambda ns: all(p(ns) for p in parts)), CONDITION
        return (lambda ns: any(p(ns) for p in parts)), CONDITION

    def compare(self, node: Any, depth: int) -> tuple[_Eval, str]:
        operands = [self.want(v, depth, NUMBER, "a comparison")
                    for v in [node.left, *node.comparators]]
        ops = []
        for op in node.ops:
            fn = _COMPARE.get(type(op))
            if fn is None:
                raise self.fail(node, f"comparison {type(op).__name__} is not allowed "
                                      "(use < <= > >= == !=)")
            ops.append(fn)

        def compare(ns: Mapping[str, Any]) -> bool:
            values = [o(ns) for o in operands]
            return all(op(a, b) for op, a, b in zip(ops, values, values[1:]))

        return compare, CONDITION

    def name(self, node: ast.Name) -> _Eval:
        ident = node.id
        if ident in CONSTANTS:
            value = CONSTANTS[ident]
            return lambda ns: value
        if ident in FUNCTIONS:
            raise self.fail(node, f"{ident} is a function: write {ident}(...)")
        if ident not in self.names:
            close = difflib.get_close_matches(ident, sorted(self.names), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise self.fail(node, f"unknown name {ident!r}{hint}")
        self.used.add(ident)

        def read(ns: Mapping[str, Any]) -> float:
            try:
                value = ns[ident]
            except KeyError:
                raise ExpressionError(f"{ident} is not available now") from None
            return float(value)

        return read

    def call(self, node: ast.Call, depth: int) -> _Eval:
        if not isinstance(node.func, ast.Name):
            raise self.fail(node, f"only the functions {', '.join(FUNCTIONS)} can be called")
        fname = node.func.id
        if fname not in FUNCTIONS:
            raise self.fail(node, f"unknown function {fname!r}; "
                                  f"known: {', '.join(FUNCTIONS)}")
        if node.keywords:
            raise self.fail(node, f"{fname}() takes no keyword arguments")
        fn, lo, hi = FUNCTIONS[fname]
        n = len(node.args)
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(node, f"{fname}() does not take *arguments")
        if n < lo or (hi is not None and n > hi):
            count = str(lo) if hi == lo else f"at least {lo}" if hi is None else f"{lo}-{hi}"
            raise self.fail(node, f"{fname}() takes {count} argument(s), got {n}")
        args = [self.want(a, depth, NUMBER, f"{fname}()") for a in node.args]
        return lambda ns: _finite(float(fn(*(a(ns) for a in args))))


# --- showing an expression as the book writes it --------------------------------------------
_GREEK = {"pi": r"\pi", "alpha": r"\alpha", "omega": r"\omega", "tau": r"\tau"}
_LATEX_FUNCS = {"sin": r"\sin", "cos": r"\cos", "tan": r"\tan", "exp": r"\exp", "log": r"\log"}
_PREC = {ast.Add: 1, ast.Sub: 1, ast.Mult: 2, ast.Div: 2, ast.Mod: 2, ast.Pow: 4}


def latex_name(ident: str) -> str:
    """A quantity's name in the book's notation: ``qd1`` → ``\\dot{q}_{1}``, ``lc3`` → ``l_{c3}``.

    >>> latex_name("qdd2"), latex_name("I3z"), latex_name("d12")
    ('\\\\ddot{q}_{2}', 'I_{3z}', 'd_{12}')
    """
    if ident in _GREEK:
        return _GREEK[ident]
    if len(ident) == 1:
        return ident
    m = re.fullmatch(r"q(d{0,2})(\d)", ident)
    if m:
        accent = {"": "", "d": r"\dot", "dd": r"\ddot"}[m.group(1)]
        return f"{accent}{{q}}_{{{m.group(2)}}}" if accent else f"q_{{{m.group(2)}}}"
    m = re.fullmatch(r"(tau|omega|alpha|[A-Za-z])([0-9].*)", ident)
    if m:
        head = _GREEK.get(m.group(1), m.group(1))
        return f"{head}_{{{m.group(2)}}}"
    m = re.fullmatch(r"(lc)(\d)", ident)
    if m:
        return f"l_{{c{m.group(2)}}}"
    return r"\mathrm{" + ident.replace("_", r"\_") + "}"


def to_latex(text: str) -> str:
    """LaTeX for an expression the student typed (to show it back as MathML).

    Only what :func:`compile_expression` accepts is converted; other text raises
    ``ExpressionError``.

    >>> to_latex("-lc3*m3*sin(q3)")
    '-l_{c3} \\\\cdot m_{3} \\\\cdot \\\\sin\\\\left(q_{3}\\\\right)'
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ExpressionError(f"syntax error: {e.msg}") from None
    return _latex(tree.body)


def _latex(node: ast.expr, parent: int = 0) -> str:
    """LaTeX of ``node``, in parentheses when it binds less tightly than ``parent``."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return f"{node.value:g}" if isinstance(node.value, float) else str(node.value)
    if isinstance(node, ast.Name):
        return latex_name(node.id)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _latex(node.operand, 3)
        return ("-" if isinstance(node.op, ast.USub) else "+") + inner
    if isinstance(node, ast.BinOp) and type(node.op) in _PREC:
        return _latex_binary(node, parent)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        return _latex_call(node.func.id, node.args)
    raise ExpressionError(f"{type(node).__name__} is not allowed in an expression")


def _latex_binary(node: ast.BinOp, parent: int) -> str:
    p = _PREC[type(node.op)]
    if isinstance(node.op, ast.Div):
        return rf"\frac{{{_latex(node.left)}}}{{{_latex(node.right)}}}"
    if isinstance(node.op, ast.Pow):
        out = f"{{{_latex(node.left, 5)}}}^{{{_latex(node.right)}}}"
    else:
        sym = {ast.Add: " + ", ast.Sub: " - ", ast.Mult: r" \cdot ",
               ast.Mod: r" \bmod "}[type(node.op)]
        right_p = p + 1 if isinstance(node.op, (ast.Sub, ast.Mod)) else p
        out = _latex(node.left, p) + sym + _latex(node.right, right_p)
    return rf"\left({out}\right)" if p < parent else out


def _latex_call(f: str, arguments: list[ast.expr]) -> str:
    args = ", ".join(_latex(a) for a in arguments)
    if f == "sqrt" and len(arguments) == 1:
        return rf"\sqrt{{{args}}}"
    if f == "abs" and len(arguments) == 1:
        return rf"\left|{args}\right|"
    head = _LATEX_FUNCS.get(f, r"\operatorname{" + f + "}")
    return rf"{head}\left({args}\right)"


def explain_error(err: ExpressionError) -> str:
    """A student-facing message for a malformed expression (never a traceback).

    >>> explain_error(ExpressionError("syntax error: '(' was never closed", 4))
    "unbalanced parenthesis: '(' was never closed (column 4)"
    """
    msg = err.message
    if msg.startswith("syntax error") and any(w in msg for w in ("never closed", "unmatched",
                                                                  "does not match")):
        msg = "unbalanced parenthesis: " + msg.split(": ", 1)[1]
    elif msg.startswith("unknown name"):
        msg = msg.replace("unknown name", "unknown symbol", 1)
    return msg + (f" (column {err.column})" if err.column is not None else "")
