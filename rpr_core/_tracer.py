"""A tiny tracer: run scalar code once over symbols, get straight-line Python source back.

``rpr_core._arm_rnea`` writes the recursive Newton-Euler algorithm once over scalar arithmetic
(``+ - *``). Run over floats it gives numbers; run over the ``Lin`` values of a ``Tape`` it
records what it computes, and ``Tape.source`` turns the record into the body of a Python function
that ``compile``/``exec`` make into a kernel for one arm. No sympy: tracing an arm takes
milliseconds and the kernel is plain float (or numpy) arithmetic.

Why this shape (measured on the presets of ``rpr_core/arms``): a value is a *linear combination*
``Σ c_k n_k + c`` of recorded nodes ``n_k`` (products and sums) with float coefficients. Adding,
subtracting and scaling by a number record nothing; only a product of two non-constant values
records a node, and a sum is written out (``materialised``) only when a product or an output needs
it. So the arm's numeric parameters fold into the coefficients (``m_i · a_i · ω²`` costs one
product, ``ω·ω``), terms that cancel exactly vanish, a zero coefficient drops its term, and
anything multiplied by an exact 0 disappears: the planar arms lose every 3D term of the
recursion. Products and sums are shared (common subexpressions), and only nodes that an output
reaches are written (dead code). A Python float operation costs about 16 ns, so the single-state
kernels' speed is their operation count; the batched kernels run the same code over numpy arrays.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

__all__ = ["Lin", "Node", "Tape"]


class Node:
    """One recorded value: an input (``leaf``), a product of two nodes, or a written-out sum."""

    __slots__ = ("deps", "expr", "index", "name")

    def __init__(self, index: int, expr: str | None, deps: tuple[Node, ...], name: str) -> None:
        self.index = index
        self.expr = expr  # None for an input: its name is given
        self.deps = deps
        self.name = name


class Lin:
    """``Σ coef · node + const`` over one ``Tape``; ``+ - *`` with floats and each other."""

    __slots__ = ("const", "tape", "terms")

    def __init__(self, tape: Tape, terms: dict[Node, float], const: float = 0.0) -> None:
        self.tape = tape
        self.terms = terms
        self.const = const

    def __add__(self, other: Any) -> Any:
        if isinstance(other, Lin):
            terms = dict(self.terms)
            for n, c in other.terms.items():
                s = terms.get(n, 0.0) + c
                if s == 0.0:
                    terms.pop(n, None)
                else:
                    terms[n] = s
            return self.tape.lin(terms, self.const + other.const)
        return self.tape.lin(dict(self.terms), self.const + float(other))

    __radd__ = __add__

    def __neg__(self) -> Any:
        return self.scale(-1.0)

    def __sub__(self, other: Any) -> Any:
        return self + (-other)

    def __rsub__(self, other: Any) -> Any:
        return (-self) + other

    def scale(self, k: float) -> Any:
        """``k · self``; an exact 0 when ``k`` is 0."""
        if k == 0.0:
            return 0.0
        if k == 1.0:
            return self
        return self.tape.lin({n: k * c for n, c in self.terms.items()}, k * self.const)

    def __mul__(self, other: Any) -> Any:
        if not isinstance(other, Lin):
            return self.scale(float(other))
        if not other.terms:
            return self.scale(other.const)
        if not self.terms:
            return other.scale(self.const)
        ka, na = self.tape.factor(self)
        kb, nb = self.tape.factor(other)
        return self.tape.lin({self.tape.product(na, nb): ka * kb})

    __rmul__ = __mul__


class Tape:
    """The record of one trace: nodes in the order they were made, shared by key."""

    def __init__(self) -> None:
        self.nodes: list[Node] = []
        self._shared: dict[Any, Node] = {}

    def leaf(self, name: str) -> Lin:
        """An input of the kernel, called ``name`` in its source."""
        node = Node(len(self.nodes), None, (), name)
        self.nodes.append(node)
        return Lin(self, {node: 1.0})

    def lin(self, terms: dict[Node, float], const: float = 0.0) -> Any:
        """A linear combination, or a plain float when it has no terms."""
        if not terms:
            return const
        return Lin(self, terms, const)

    def _node(self, key: Any, expr: str, deps: tuple[Node, ...]) -> Node:
        node = self._shared.get(key)
        if node is None:
            node = Node(len(self.nodes), expr, deps, "")
            self.nodes.append(node)
            self._shared[key] = node
        return node

    def product(self, a: Node, b: Node) -> Node:
        """The node a·b (shared: b·a is the same node)."""
        if a.index > b.index:
            a, b = b, a
        return self._node(("*", a.index, b.index), "{0}*{1}", (a, b))

    def factor(self, v: Lin) -> tuple[float, Node]:
        """``v`` as ``k · node``: one term is its node; a sum is written out once, divided by its
        most frequent coefficient ``k`` (so ``2m·x + 2m·y`` costs one add and no multiply)."""
        if len(v.terms) == 1 and v.const == 0.0:
            (n, c), = v.terms.items()
            return c, n
        k = Counter(v.terms.values()).most_common(1)[0][0]
        ratios = [c / k for c in v.terms.values()] + [v.const / k]
        if not all(r == 0.0 or 1e-100 < abs(r) < 1e100 for r in ratios):
            k = 1.0  # a coefficient far from the others (a subnormal length...): divide by none
        items = tuple(sorted((n.index, c / k) for n, c in v.terms.items()))
        const = v.const / k
        deps = tuple(sorted(v.terms, key=lambda n: n.index))
        return k, self._node(("+", items, const), _sum_expr(items, const), deps)

    def source(self, outputs: list[Any]) -> tuple[list[str], list[str]]:
        """(lines that compute the nodes the outputs need, one expression per output)."""
        needed = _reachable([n for v in outputs if isinstance(v, Lin) for n in v.terms])
        lines = []
        counter = 0
        for node in self.nodes:
            if node.index not in needed or node.expr is None:
                continue
            node.name = f"x{counter}"
            counter += 1
            names = [d.name for d in node.deps]
            expr = node.expr.format(*names)
            lines.append(f"{node.name} = {expr}")
        exprs = [_lin_expr(v) for v in outputs]
        return lines, exprs


def _reachable(roots: list[Node]) -> set[int]:
    seen: set[int] = set()
    stack = list(roots)
    while stack:
        n = stack.pop()
        if n.index in seen:
            continue
        seen.add(n.index)
        stack.extend(n.deps)
    return seen


def _term(first: bool, coef: float, name: str) -> str:
    sign = "-" if coef < 0.0 else "+"
    mag = abs(coef)
    body = name if mag == 1.0 else f"{mag!r}*{name}"
    if first:
        return body if sign == "+" else f"-{body}"
    return f" {sign} {body}"


def _sum_expr(items: tuple[tuple[int, float], ...], const: float) -> str:
    """The format string of a written-out sum: ``{i}`` stands for the i-th dependency by index."""
    parts = [_term(i == 0, c, "{%d}" % i) for i, (_, c) in enumerate(items)]
    if const != 0.0:
        parts.append(_term(False, const, "1.0") if abs(const) == 1.0 else
                     f" {'-' if const < 0 else '+'} {abs(const)!r}")
    return "".join(parts)


def _lin_expr(v: Any) -> str:
    """A float or ``Lin`` as one expression over named nodes."""
    if not isinstance(v, Lin):
        return repr(float(v))
    terms = sorted(v.terms.items(), key=lambda t: t[0].index)
    parts = [_term(i == 0, c, n.name) for i, (n, c) in enumerate(terms)]
    if v.const != 0.0:
        parts.append(f" {'-' if v.const < 0 else '+'} {abs(v.const)!r}")
    return "(" + "".join(parts) + ")"
