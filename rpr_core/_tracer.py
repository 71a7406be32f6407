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
        """``k · self``; an exact 0 when ``k`` is 0 (terms whose coefficient underflows go)."""
        if k == 0.0:
            return 0.0
        if k == 1.0:
            return self
        terms = {n: k * c for n, c in self.terms.items() if k * c != 0.0}
        return self.tape.lin(terms, k * self.const)

    def __mul__(self, other: Any) -> Any:
        if not isinstance(other, Lin):
            return self.scale(float(other))
        if not other.terms:
            return self.scale(other.const)
        if not self.terms:
            return other.scale(self.const)
        ka, na = self.tape.factor(self)
        kb, nb = self.tape.factor(other)
        if ka * kb == 0.0:  # underflow: the product is below the smallest float
            return 0.0
        return self.tape.lin({self.tape.product(na, nb): ka * kb})

    __rmul__ = __mul__


class Tape:
    """The record of one trace: nodes in the order they were made, shared by key."""

    def __init__(self) -> None:
        self.nodes: list[Node] = []
        self._shared: dict[Any, Node] = {}
        self._sums: list[tuple[Node, dict[Node, float], float]] = []  # written-out sums
        self._containing: dict[Node, list[int]] = {}  # node -> the sums it is a term of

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
        most frequent coefficient ``k`` (so ``2m·x + 2m·y`` costs one add and no multiply), and
        over any sum already written out that it contains (``_reuse``)."""
        if len(v.terms) == 1 and v.const == 0.0:
            (n, c), = v.terms.items()
            return c, n
        k = Counter(v.terms.values()).most_common(1)[0][0]
        ratios = [c / k for c in v.terms.values()] + [v.const / k]
        if not all(r == 0.0 or 1e-100 < abs(r) < 1e100 for r in ratios):
            k = 1.0  # a coefficient far from the others (a subnormal length...): divide by none
        normal = {n: c / k for n, c in v.terms.items() if c / k != 0.0}  # (underflow: below
        terms, const = self._reuse(normal, v.const / k)  # the smallest float, it is 0)
        if len(terms) == 1 and const == 0.0:
            (n, c), = terms.items()
            return k * c, n
        items = tuple(sorted((n.index, c) for n, c in terms.items()))
        deps = tuple(sorted(terms, key=lambda n: n.index))
        key = ("+", items, const)
        node = self._shared.get(key)
        if node is None:
            node = self._node(key, _sum_expr(items, const), deps)
            self._sums.append((node, dict(terms), const))
            for n in terms:
                self._containing.setdefault(n, []).append(len(self._sums) - 1)
        return k, node

    def _reuse(self, terms: dict[Node, float],
               const: float) -> tuple[dict[Node, float], float]:
        """Rewrite ``Σ c n + const`` over written-out sums it holds most of, while that saves
        terms: r·(a + b + c) + d costs less than r·a + r·b + r·c + d once (a + b + c) exists.
        The Newton-Euler recursion adds each link's terms to the next link's, so u_i of a
        revolute joint holds most of u_{i+1}."""
        while len(terms) > 2:
            best: tuple[int, Node, dict[Node, float], float, float] | None = None
            seen: set[int] = set()
            for n in terms:
                for s in self._containing.get(n, ()):
                    if s in seen:
                        continue
                    seen.add(s)
                    node, sterms, sconst = self._sums[s]
                    if node in terms or len(sterms) < 2:
                        continue
                    r, saved = _best_multiple(terms, sterms, const, sconst)
                    if saved > 0 and (best is None or saved > best[0]):
                        best = (saved, node, sterms, r, sconst)
            if best is None:
                break
            _saved, node, sterms, r, sconst = best
            terms = _subtract(terms, sterms, r)
            terms[node] = r
            const = 0.0 if _close(const, r * sconst) else const - r * sconst
        return terms, const

    def source(self, outputs: list[Any]) -> tuple[list[str], list[str]]:
        """(lines that compute the nodes the outputs need, one expression per output).

        Outputs of several terms are written out smallest first, so that each can reuse the
        ones before it (u_i of a revolute joint holds most of u_{i+1}).
        """
        order = sorted((i for i, v in enumerate(outputs) if isinstance(v, Lin)),
                       key=lambda i: len(outputs[i].terms))
        outputs = list(outputs)
        for i in order:
            k, node = self.factor(outputs[i])
            outputs[i] = Lin(self, {node: k})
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


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-14 * max(abs(a), abs(b))


def _best_multiple(terms: dict[Node, float], sub: dict[Node, float], const: float = 0.0,
                   sub_const: float = 0.0) -> tuple[float, int]:
    """(r, terms saved) for the r that makes r·sub match the most of ``terms``.

    Writing ``terms`` as r·sub + rest replaces the matched terms by one and changes the
    coefficient t of the other nodes they share to t − r·c. Only when that cannot cancel digits
    at run time: every node of ``sub`` is in ``terms``, and r·c is at most 2.5|t| and t − r·c at
    least |t|/2 (an arm with a length of 1e-38 next to 0.5 would lose its other terms in a
    difference of two huge ones).
    """
    best_r, best_saved = 0.0, 0
    if any(n not in terms for n in sub):
        return best_r, best_saved
    for r in {terms[n] / c for n, c in sub.items() if c != 0.0}:
        if not 1e-8 < abs(r) < 1e8:
            continue
        matched = 0
        for n, c in sub.items():
            t = terms[n]
            if _close(t, r * c):
                matched += 1
            elif _cancels(t, r * c):
                break
        else:
            if sub_const != 0.0 and not _close(const, r * sub_const) \
                    and _cancels(const, r * sub_const):
                continue  # the constant is a term like the others
            saved = matched - 1
            if saved > best_saved:
                best_r, best_saved = r, saved
    return best_r, best_saved


def _cancels(t: float, rc: float) -> bool:
    """Whether t − rc, added at run time to rc, would cancel digits of t."""
    return abs(t - rc) < 0.5 * abs(t) or abs(rc) > 2.5 * abs(t)


def _subtract(terms: dict[Node, float], sub: dict[Node, float], r: float) -> dict[Node, float]:
    """terms − r·sub, dropping what cancels (to 1e-14: the matched terms)."""
    out = dict(terms)
    for n, c in sub.items():
        t = out.get(n, 0.0)
        if _close(t, r * c):
            out.pop(n, None)
        else:
            out[n] = t - r * c
    return out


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


def _terms_expr(pairs: list[tuple[float, str]], const: float) -> str:
    """``Σ coef · name + const`` as one expression, terms of equal |coef| grouped under one
    multiply: ``2.5*(a - b)`` costs one multiply less than ``2.5*a - 2.5*b``."""
    groups: dict[float, list[tuple[bool, str]]] = {}
    for c, name in pairs:
        groups.setdefault(abs(c), []).append((c < 0.0, name))
    parts: list[tuple[bool, str]] = []
    for m, members in groups.items():
        if m == 1.0 or len(members) == 1:
            parts += [(neg, name if m == 1.0 else f"{m!r}*{name}") for neg, name in members]
            continue
        first = members[0][0]
        inner = members[0][1] + "".join((" - " if neg != first else " + ") + name
                                        for neg, name in members[1:])
        parts.append((first, f"{m!r}*({inner})"))
    if const != 0.0:
        parts.append((const < 0.0, repr(abs(const))))
    head = ("-" if parts[0][0] else "") + parts[0][1]
    return head + "".join((" - " if neg else " + ") + body for neg, body in parts[1:])


def _sum_expr(items: tuple[tuple[int, float], ...], const: float) -> str:
    """The format string of a written-out sum: ``{i}`` stands for the i-th dependency by index."""
    return _terms_expr([(c, "{%d}" % i) for i, (_, c) in enumerate(items)], const)


def _lin_expr(v: Any) -> str:
    """A float or ``Lin`` as one expression over named nodes."""
    if not isinstance(v, Lin):
        return repr(float(v))
    terms = sorted(v.terms.items(), key=lambda t: t[0].index)
    return "(" + _terms_expr([(c, n.name) for n, c in terms], v.const) + ")"
