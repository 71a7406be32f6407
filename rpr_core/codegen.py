"""The one symbolic-to-numeric boundary: writes ``rpr_core/_generated.py`` from ``symbolic.derive()``.

Run ``python -m rpr_core.codegen`` after changing the derivation; ``tests/test_codegen.py`` fails
when the committed file is stale. Each kernel is plain Python over floats with common
subexpressions eliminated; ``sin`` and ``cos`` are keyword defaults (``math``'s), so that the batched
wrappers can pass numpy's and run the very same code over arrays.
"""

from __future__ import annotations

import sys
from pathlib import Path

import latex2mathml.converter
import sympy as sp

from rpr_core import formulas, symbolic

__all__ = ["generate", "main"]

TARGET = Path(__file__).with_name("_generated.py")

_HEADER = '''\
"""Numeric kernels and display strings generated from ``rpr_core.symbolic``. Do not edit.

Regenerate with ``python -m rpr_core.codegen``. ``p`` is ``RPRParams.kernel_args``.
"""
# ruff: noqa
from math import cos as _cos, sin as _sin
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


def _kernel(name: str, doc: str, args: list[str], exprs: list[sp.Expr],
            names: dict[sp.Symbol, sp.Symbol]) -> str:
    exprs = [sp.sympify(e).xreplace(names) for e in exprs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("x"), optimizations="basic")
    lines = [f"def {name}({', '.join(args)}, p, sin=_sin, cos=_cos):",
             f'    """{doc}"""',
             "    m1, m2, m3, l1, lc1, lc3, I1z, I2z, I3z, g = p"]
    lines += [f"    {sym} = {sp.sstr(val)}" for sym, val in temps]
    outs = [sp.sstr(e) if e != 0 else "0.0" for e in reduced]
    lines.append(f"    return ({', '.join(outs)},)")
    return "\n".join(lines) + "\n"


def _mathml(tex: str) -> str:
    return latex2mathml.converter.convert(tex, display="block")


def generate() -> str:
    """The full text of ``_generated.py``."""
    d = symbolic.derive()
    s = d.sym
    names = _plain_names(s)
    q, qd, qdd = ["q1", "q2", "q3"], ["qd1", "qd2", "qd3"], ["qdd1", "qdd2", "qdd3"]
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
        ("inverse_dynamics", "τ = D q̈ + C q̇ + g, eq. (25).", q + qd + qdd, list(d.tau)),
        ("mass_and_bias", "d11, d12, d13, d22, d23, d33 of D, then h = C q̇ + g.", q + qd,
         [d.D[i, j] for i, j in upper] + list(h)),
        ("inertia_dot", "Upper triangle of dD/dt = Σ_i ∂D/∂q_i q̇_i.", q + qd,
         [d.D_dot[i, j] for i, j in upper]),
    ]
    parts = [_HEADER]
    for name, doc, args, exprs in kernels:
        parts.append("\n\n" + _kernel(name, doc, args, exprs, names))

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
