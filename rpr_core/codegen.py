"""The one symbolic-to-numeric boundary: writes ``_generated.py`` from ``rpr_core.symbolic``.

Run ``python -m rpr_core.codegen`` after changing the derivation; ``tests/test_codegen.py`` fails
when the committed file is stale. Each kernel is plain Python over floats with common
subexpressions eliminated; ``sin`` and ``cos`` are keyword defaults (``math``'s), so that the
batched wrappers can pass numpy's and run the very same code over arrays.

The hot kernels (τ; D with h = C q̇ + g; and q̈, which solves D q̈ = τ − h by the one LDLᵀ of
``_SOLVE``, over floats and over arrays) are printed from the straight-line plans of
``symbolic.kernel_plans()``, which are checked identical to ``derive()`` before printing; their
parameter groups come from ``constants(p)``, cached in ``RPRParams.kernel_constants``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import latex2mathml.converter
import sympy as sp
from sympy.printing.precedence import precedence
from sympy.printing.str import StrPrinter

from rpr_core import formulas, symbolic

__all__ = ["generate", "main"]

TARGET = Path(__file__).with_name("_generated.py")

_HEADER = '''\
"""Numeric kernels and display strings generated from ``rpr_core.symbolic``. Do not edit.

Regenerate with ``python -m rpr_core.codegen``. ``p`` is ``RPRParams.kernel_args``.
"""
# ruff: noqa
from math import cos as _cos, sin as _sin

from numpy import empty as _empty
'''


def _plain_names(s: symbolic.Symbols) -> dict[sp.Symbol, sp.Symbol]:
    """Map the seed's display symbols to Python identifiers (q_1 → q1, l_{c1} → lc1, ...)."""
    names: dict[sp.Symbol, sp.Symbol] = {}
    for i in range(3):
        names[s.q[i]] = sp.Symbol(f"q{i + 1}", real=True)
        names[s.qd[i]] = sp.Symbol(f"qd{i + 1}", real=True)
        names[s.qdd[i]] = sp.Symbol(f"qdd{i + 1}", real=True)
    for name in ("m1", "m2", "m3", "l1", "lc1", "lc3", "I1z", "I2z", "I3z", "g"):
        names[getattr(s, name)] = sp.Symbol(name, real=True)
    return names


class _Printer(StrPrinter):
    """sympy's ``str`` printer with float literals, and ``x*x`` for squares (faster than ``**``)."""

    def _as_ordered_terms(self, expr: sp.Expr, order: str | None = None) -> list[sp.Expr]:
        # a positive term first: ``b - a`` is one operation fewer than ``-a + b``
        terms = list(super()._as_ordered_terms(expr, order=order))
        return sorted(terms, key=lambda t: bool(t.could_extract_minus_sign()))

    def _print_Integer(self, expr: sp.Integer) -> str:
        return f"{int(expr)}.0"

    def _print_Rational(self, expr: sp.Rational) -> str:
        return repr(float(expr))

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        if expr.exp == 2:
            base = self.parenthesize(expr.base, precedence(expr), strict=False)
            return f"{base}*{base}"
        return str(super()._print_Pow(expr, rational=rational))


def _code(expr: sp.Expr) -> str:
    return "0.0" if expr == 0 else _Printer().doprint(expr)


def _kernel(name: str, doc: str, args: list[str], exprs: list[sp.Expr],
            names: dict[sp.Symbol, sp.Symbol]) -> str:
    exprs = [sp.sympify(e).xreplace(names) for e in exprs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    lines = [f"def {name}({', '.join(args)}, p, sin=_sin, cos=_cos):",
             f'    """{doc}"""',
             "    m1, m2, m3, l1, lc1, lc3, I1z, I2z, I3z, g = p"]
    lines += [f"    {sym} = {_code(val)}" for sym, val in temps]
    lines.append(f"    return ({', '.join(_code(e) for e in reduced)},)")
    return "\n".join(lines) + "\n"


def _constants(plan: symbolic.KernelPlan, names: dict[sp.Symbol, sp.Symbol]) -> str:
    lines = ["def constants(p):",
             '    """Parameter groups of the planar kernels, from ``RPRParams.kernel_args``."""',
             "    m1, m2, m3, l1, lc1, lc3, I1z, I2z, I3z, g = p"]
    lines.append("    return (" + ", ".join(_code(e.xreplace(names)) for _, e in plan.constants)
                 + ",)")
    return "\n".join(lines) + "\n"


def _plan_body(plan: symbolic.KernelPlan, names: dict[sp.Symbol, sp.Symbol],
               paired: bool = False) -> list[str]:
    """The plan's assignments; ``paired`` turns ``c = cos(x); s = sin(x)`` into one
    ``c, s = sincos(x)`` (the batched callers pass a cheaper pair than two calls)."""
    lines = [f"    {', '.join(str(c) for c, _ in plan.constants)} = k"]
    steps = list(plan.steps)
    while steps:
        (sym, e), *steps = steps
        if (paired and isinstance(e, sp.cos) and steps and isinstance(steps[0][1], sp.sin)
                and steps[0][1].args == e.args):
            (sym2, _), *steps = steps
            lines.append(f"    {sym}, {sym2} = sincos({_code(e.args[0].xreplace(names))})")
        else:
            lines.append(f"    {sym} = {_code(e.xreplace(names))}")
    return lines


def _plan_kernel(plan: symbolic.KernelPlan, names: dict[sp.Symbol, sp.Symbol], *,
                 batch: bool = False) -> str:
    """The plan over columns: floats (or arrays) with ``sin``/``cos`` keyword defaults, or, for
    ``batch``, arrays with a ``sincos`` pair function the caller passes."""
    args = ", ".join(str(a.xreplace(names)) for a in plan.args)
    name, extra = (f"{plan.name}_batch", "sincos") if batch else (plan.name, "sin=_sin, cos=_cos")
    lines = [f"def {name}({args}, k, {extra}):", f'    """{plan.doc}"""']
    lines += _plan_body(plan, names, paired=batch)
    lines.append(f"    return ({', '.join(_code(e.xreplace(names)) for e in plan.outputs)},)")
    return "\n".join(lines) + "\n"


# The single-state fast paths: three shape-(3,) float arrays in, a new shape-(3,) array out, or
# None for anything else (the caller's general path then validates and explains). ``len`` (so that
# a batch is never converted), ``tolist`` and one finiteness test on the sum are the cheapest
# checks there are: a list, a wrong shape or a non-float raise or fail ``type(s) is float``; inf
# and nan make ``s - s`` nan.
_STATE_HEAD = """\
def {name}({a}, {b}, {c}, k, {extra}empty=_empty):
    \"\"\"{doc}\"\"\"
    try:
        if len({a}) != 3 or len({b}) != 3 or len({c}) != 3:
            return None
        {a}1, {a}2, {a}3 = {a}.tolist()
        {b}1, {b}2, {b}3 = {b}.tolist()
        {c}1, {c}2, {c}3 = {c}.tolist()
        s = {a}1 + {a}2 + {a}3 + {b}1 + {b}2 + {b}3 + {c}1 + {c}2 + {c}3
    except (AttributeError, TypeError, ValueError):
        return None
    if type(s) is not float or s - s != 0.0:
        return None"""

_STATE_TAIL = """\
    out = empty(3)
    out[0] = {0}
    out[1] = {1}
    out[2] = {2}
    return out
"""

# D q̈ = τ − h by LDLᵀ: the one forward-dynamics solve, printed into the float kernel and its
# batched twin. A pivot that is not positive (zero, negative or nan) means D is not positive
# definite at this state: the kernel returns None and the caller reports it.
_SOLVE = """\
    b1 = tau1 - h1
    b2 = tau2 - h2
    b3 = tau3 - h3
    if not {d11}:
        return None
    l21 = d12 / d11
    l31 = d13 / d11
    p2 = d22 - l21 * d12
    if not {p2}:
        return None
    l32 = (d23 - l31 * d12) / p2
    p3 = d33 - l31 * d13 - l32 * l32 * p2
    if not {p3}:
        return None
    y2 = b2 - l21 * b1
    x3 = (b3 - l31 * b1 - l32 * y2) / p3
    x2 = y2 / p2 - l32 * x3
    x1 = b1 / d11 - l21 * x2 - l31 * x3
    return (x1, x2, x3,)
"""
_MASS_BIAS_NAMES = ("d11", "d12", "d13", "d22", "d23", "d33", "h1", "h2", "h3")


def _forward_kernel(mass_bias: symbolic.KernelPlan, names: dict[sp.Symbol, sp.Symbol], *,
                    batch: bool = False) -> str:
    """q̈ solving D q̈ = τ − h, eq. (25): the ``mass_bias`` plan, then ``_SOLVE``; over floats,
    or, for ``batch``, over arrays (every pivot of the batch must be positive)."""
    args = ", ".join(str(a.xreplace(names)) for a in mass_bias.args) + ", tau1, tau2, tau3"
    name, extra = ("forward_dynamics_batch", "sincos") if batch else (
        "forward_dynamics", "sin=_sin, cos=_cos")
    doc = ("q̈ solving D q̈ = τ − C q̇ − g, eq. (25), by LDLᵀ of D; None where D is not "
           "positive definite.")
    lines = [f"def {name}({args}, k, {extra}):", f'    """{doc}"""']
    lines += _plan_body(mass_bias, names, paired=batch)
    lines += [f"    {n} = {_code(e.xreplace(names))}"
              for n, e in zip(_MASS_BIAS_NAMES, mass_bias.outputs) if str(e) != n]
    positive = "({} > 0.0).all()" if batch else "{} > 0.0"
    lines.append(_SOLVE.format(**{n: positive.format(n) for n in ("d11", "p2", "p3")}))
    return "\n".join(lines)


def _state_kernels(tau: symbolic.KernelPlan, names: dict[sp.Symbol, sp.Symbol]) -> str:
    lines = [_STATE_HEAD.format(name="inverse_dynamics_state", a="q", b="qd", c="qdd",
                                extra="sin=_sin, cos=_cos, ",
                                doc="τ of eq. (25) at one state, or None (see above).")]
    lines += _plan_body(tau, names)
    lines.append(_STATE_TAIL.format(*(_code(e.xreplace(names)) for e in tau.outputs)))
    text = "\n".join(lines)
    lines = [_STATE_HEAD.format(name="forward_dynamics_state", a="q", b="qd", c="tau", extra="",
                                doc="q̈ of ``forward_dynamics`` at one state, or None."),
             "    x = forward_dynamics(q1, q2, q3, qd1, qd2, qd3, tau1, tau2, tau3, k)",
             "    if x is None:",
             "        return None",
             "    x1, x2, x3 = x",
             _STATE_TAIL.format("x1", "x2", "x3")]
    return text + "\n\n" + "\n".join(lines)


def _mathml(tex: str) -> str:
    return latex2mathml.converter.convert(tex, display="block")


def _check_plan(plan: symbolic.KernelPlan, reference: list[sp.Expr]) -> None:
    """Refuse to generate a planar kernel that is not identically the derivation's result."""
    for n, (e, ref) in enumerate(zip(plan.expanded(), reference, strict=True)):
        if sp.simplify(sp.expand(sp.expand_trig(e - ref))) != 0:
            raise AssertionError(f"kernel plan {plan.name!r}, output {n}, differs from derive()")


def generate() -> str:
    """The full text of ``_generated.py``."""
    d = symbolic.derive()
    s = d.sym
    names = _plain_names(s)
    q, qd = ["q1", "q2", "q3"], ["qd1", "qd2", "qd3"]
    upper = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
    h = d.C * sp.Matrix(s.qd) + d.g
    c_flat = [d.christoffel[i][j][k] for i in range(3) for j in range(3) for k in range(3)]
    kernels = [
        ("inertia", "d11, d12, d13, d22, d23, d33 of D(q), eqs. (5)-(10).", q,
         [d.D[i, j] for i, j in upper]),
        ("christoffel", "c_ijk of eq. (11), flattened in i, j, k order (0-based).", q, c_flat),
        ("coriolis", "C(q, q̇) row-major, C[k, j] = Σ_i c_ijk q̇_i, eqs. (12)-(22).", q + qd,
         list(d.C)),
        ("gravity", "g(q) = ∂P/∂q, eq. (24).", q, list(d.g)),
        ("potential", "P(q), eq. (23).", q, [d.P]),
        ("kinetic", "T = ½ q̇ᵀ D(q) q̇.", q + qd, [d.T]),
        ("inertia_dot", "Upper triangle of dD/dt = Σ_i ∂D/∂q_i q̇_i.", q + qd,
         [d.D_dot[i, j] for i, j in upper]),
    ]
    parts = [_HEADER]
    for name, doc, args, exprs in kernels:
        parts.append("\n\n" + _kernel(name, doc, args, exprs, names))

    tau, mass_bias = symbolic.kernel_plans()
    _check_plan(tau, list(d.tau))
    _check_plan(mass_bias, [d.D[i, j] for i, j in upper] + list(h))
    parts.append("\n\n" + _constants(tau, names))
    parts.append("\n\n" + _plan_kernel(tau, names, batch=True))
    parts.append("\n\n" + _plan_kernel(mass_bias, names))
    parts.append("\n\n" + _forward_kernel(mass_bias, names))
    parts.append("\n\n" + _forward_kernel(mass_bias, names, batch=True))
    parts.append("\n\n" + _state_kernels(tau, names))

    seed_mathml = {key: _mathml(formulas.latex(key)) for key in formulas.keys()}
    c_latex = {}
    for i in range(3):
        for j in range(3):
            for k in range(3):
                e = d.christoffel[i][j][k]
                if e != 0:
                    c_latex[f"c{i + 1}{j + 1}{k + 1}"] = (
                        f"c_{{{i + 1}{j + 1}{k + 1}}} = {sp.latex(e)}")
    c_mathml = {key: _mathml(tex) for key, tex in c_latex.items()}
    parts.append(f"\n\nSEED_MATHML = {seed_mathml!r}\n")
    parts.append(f"\n# The non-zero Christoffel symbols, eq. (11), 1-based keys as the book writes "
                 f"them.\nCHRISTOFFEL_LATEX = {c_latex!r}\n")
    parts.append(f"\nCHRISTOFFEL_MATHML = {c_mathml!r}\n")
    return "".join(parts)


def main() -> None:
    """Write ``_generated.py``; ``--check`` exits 1 if the committed file is stale instead."""
    text = generate()
    if "--check" in sys.argv[1:]:
        if TARGET.read_text() != text:
            print(f"{TARGET} is stale: run python -m rpr_core.codegen", file=sys.stderr)
            raise SystemExit(1)
        print(f"{TARGET} is up to date")
        return
    TARGET.write_text(text)
    print(f"wrote {TARGET}")


if __name__ == "__main__":
    main()
