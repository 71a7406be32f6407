"""D, C, g and τ as LaTeX for lecture notes: symbolic as the seed prints them, numeric at a state.

Everything is ``amsmath`` (``equation``, ``align``, ``bmatrix``) with the seed's equation numbers
as ``\\tag{..}``, so a block pasted into a document carries the same number as the problem text.
The symbolic forms are the seed's own formulas (``rpr_core.formulas``, eqs. 4-25 and 44-46), the
numbers come from ``rpr_core`` at the given state. No sympy is needed for the seed's RPR; any other
arm's symbolic forms come from its derivation (``rpr_core.derivation``, from the disk cache when
it is there), tagged "derived" instead of a seed equation number.

Examples
--------
>>> format_number(2.5)
'2.500'
>>> format_number(-1.23456e-7)
'-1.235 \\\\times 10^{-7}'
>>> print(bmatrix([["a", "b"], ["c", "d"]]))
\\begin{bmatrix}
  a & b \\\\
  c & d
\\end{bmatrix}
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np

from app.style import SIG_DIGITS
from rpr_core import coriolis_matrix, formulas, gravity_vector, inertia_matrix, inverse_dynamics
from rpr_core.derivation import derive
from rpr_core.lab_state import LabState
from rpr_core.quantities import quantities_at

__all__ = [
    "ZERO_TOL",
    "bmatrix",
    "dynamics_latex",
    "format_number",
    "numeric_latex",
    "numeric_values",
    "split_terms",
    "symbolic_latex",
]

# Relative size below which a computed entry is shown as an exact 0 (round-off such as
# cos(π/2) = 6e-17, or an entry that is zero by structure).
ZERO_TOL = 1e-12
_LINE = 78  # target length of one line of a long formula in the source [characters]


def format_number(x: float, digits: int = SIG_DIGITS) -> str:
    """``x`` with ``digits`` significant digits, as LaTeX (``1.234 \\times 10^{-5}`` when tiny).

    Zero is ``0``; trailing zeros are kept so that every number shows the same precision.
    """
    if digits < 1:
        raise ValueError(f"digits must be >= 1 (got {digits})")
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot typeset a non-finite number ({x!r})")
    if x == 0.0:
        return "0"
    mantissa, exp_text = f"{x:.{digits - 1}e}".split("e")
    exponent = int(exp_text)  # after rounding, so 9.99996 → 1.000e+01 has exponent 1
    if -3 <= exponent < max(digits, 5):
        return f"{x:.{max(digits - 1 - exponent, 0)}f}"
    return f"{mantissa} \\times 10^{{{exponent}}}"


def _snap(values: np.ndarray) -> np.ndarray:
    """Entries smaller than ``ZERO_TOL`` times the largest one become exact zeros."""
    out = np.array(values, dtype=float)
    scale = float(np.max(np.abs(out))) if out.size else 0.0
    out[np.abs(out) <= ZERO_TOL * scale] = 0.0
    return out


def bmatrix(rows: Sequence[Sequence[str]]) -> str:
    """A ``bmatrix`` from rows of LaTeX cells (a column vector: rows of one cell)."""
    body = " \\\\\n".join("  " + " & ".join(row) for row in rows)
    return "\\begin{bmatrix}\n" + body + "\n\\end{bmatrix}"


def _numeric_bmatrix(values: np.ndarray, digits: int) -> str:
    snapped = _snap(values)
    if snapped.ndim == 1:
        snapped = snapped[:, None]
    return bmatrix([[format_number(v, digits) for v in row] for row in snapped])


def _split_points(expr: str) -> list[tuple[int, int, int, int]]:
    """Binary ``+`` / ``-`` of a LaTeX sum: ``(index, bracket depth, TeX-group depth, group)``.

    ``group`` numbers the outermost bracket pairs from the left (0 before the first one).
    The bracket depth counts ``()``, ``[]``, ``\\{ \\}`` and ``\\left ... \\right``; the
    TeX-group depth counts ``{}`` and ``\\left ... \\right``, which must close on the line that
    opens them (plain brackets may span lines of an ``align``).
    """
    points: list[tuple[int, int, int, int]] = []
    depth, tex, group, i = 0, 0, 0, 0
    while i < len(expr):
        if depth == 0 and (expr.startswith(("\\{", "\\left"), i) or expr[i] in "(["):
            group += 1
        if expr.startswith(("\\{", "\\}"), i):
            depth += 1 if expr[i + 1] == "{" else -1
            i += 2
            continue
        for word, step in (("\\left", 1), ("\\right", -1)):
            if expr.startswith(word, i):
                depth, tex = depth + step, tex + step
                i += len(word)
                i += 2 if expr[i] == "\\" else 1  # the delimiter: \{ or (
                break
        else:
            ch = expr[i]
            if ch == "{":
                tex += 1
            elif ch == "}":
                tex -= 1
            elif ch in "([":
                depth += 1
            elif ch in ")]":
                depth -= 1
            elif ch in "+-" and i > 0 and expr[i - 1] == " ":
                points.append((i, depth, tex, group))
            i += 1
    return points


def _cut(expr: str, points: list[int]) -> list[str]:
    bounds = [0, *points, len(expr)]
    return [expr[a:b].strip() for a, b in zip(bounds, bounds[1:]) if expr[a:b].strip()]


def split_terms(expr: str, width: int = _LINE) -> list[str]:
    """Split a long LaTeX sum at binary ``+`` / ``-`` into lines of about ``width`` characters.

    Splits between the outermost terms first; a term still longer than ``width`` is split between
    the terms inside its outermost bracket with the most terms (a ``\\left\\{ ... \\right\\}``
    pair becomes ``\\Bigl\\{ ... \\Bigr\\}`` so that it may span lines). Each line is valid
    on its own line of an ``align``.
    """
    pieces: list[str] = []
    for piece in _cut(expr, [i for i, depth, _, _ in _split_points(expr) if depth == 0]):
        if len(piece) > width:
            long = (piece.replace("\\left\\{", "\\Bigl\\{")
                    .replace("\\right\\}", "\\Bigr\\}"))
            inner = [(i, grp) for i, depth, tex, grp in _split_points(long)
                     if depth == 1 and tex == 0]
            groups = [grp for _, grp in inner]
            widest = max(set(groups), key=groups.count) if groups else None
            pieces.extend(_cut(long, [i for i, grp in inner if grp == widest]))
        else:
            pieces.append(piece)
    lines: list[str] = []
    for piece in pieces:
        if lines and len(lines[-1]) + 1 + len(piece) <= width:
            lines[-1] = lines[-1] + " " + piece
        else:
            lines.append(piece)
    return lines


def _rhs(key: str) -> str:
    """The right-hand side of a seed formula (``d_{12} = d_{21} = X`` → ``X``)."""
    return formulas.latex(key).split(" = ")[-1]


def _lhs(key: str) -> str:
    return formulas.latex(key).split(" = ")[0]


def _tag(key: str) -> str:
    n = formulas.equation_number(key)
    return "" if n is None else f" \\tag{{{n}}}"


def _align(keys: Sequence[str], lhs: Sequence[str] | None = None) -> str:
    """An ``align`` of seed formulas, long ones broken over lines, each tagged with its number."""
    out: list[str] = []
    for n, key in enumerate(keys):
        left = lhs[n] if lhs is not None else _lhs(key)
        lines = split_terms(_rhs(key))
        rows = [f"  {left} &= {lines[0]}"] + [f"  &\\quad {line}" for line in lines[1:]]
        rows = [row + " \\notag" for row in rows[:-1]] + [rows[-1] + _tag(key)]
        out.append(" \\\\\n".join(rows))
    return "\\begin{align}\n" + " \\\\\n".join(out) + "\n\\end{align}"


def _equation(body: str, tag: int | str | None) -> str:
    t = "" if tag is None else f"\n\\tag{{{tag}}}"
    return f"\\begin{{equation}}\n{body}{t}\n\\end{{equation}}"


_D_KEYS = (("d11", "d12", "d13"), ("d12", "d22", "d23"), ("d13", "d23", "d33"))
_C_KEYS = tuple(tuple(f"C{k}{j}" for j in (1, 2, 3)) for k in (1, 2, 3))


def symbolic_latex() -> str:
    """D, C, g and τ as the seed writes them (eqs. 4-25, 44-46), ready to paste."""
    blocks = [
        "% ---- Symbolic, as in the seed (Spong et al., Problem 7.9) ----",
        "% D(q), eq. (4), and its entries, eqs. (5)-(10); d_21 = d_12, d_31 = d_13, d_32 = d_23.",
        _equation("D(q) " + _rhs("D"), 4),
        _align(["d11", "d12", "d13", "d22", "d23", "d33"],
               ["d_{11}", "d_{12} = d_{21}", "d_{13} = d_{31}", "d_{22}", "d_{23} = d_{32}",
                "d_{33}"]),
        "% D(q) with its entries written out (wide: for a landscape slide or \\small).",
        _equation("D(q) = " + bmatrix([[_rhs(k) for k in row] for row in _D_KEYS]), 4),
        "% C(q, qdot), eq. (13): C_kj = sum_i c_ijk qdot_i, eq. (12); entries eqs. (14)-(22).",
        _equation(formulas.latex("C"), 13),
        _align([k for row in _C_KEYS for k in row]),
        "% C(q, qdot) with its entries written out.",
        _equation("C(q,\\dot{q}) = " + bmatrix([[_rhs(k) for k in row] for row in _C_KEYS]),
                  13),
        "% Potential energy, eq. (23), and the gravity vector g(q) = dP/dq, eq. (24).",
        _align(["P"]),
        _equation(formulas.latex("g"), 24),
        "% The equations of motion, eq. (25); tau = (tau_1, f_2, tau_3) are the joint efforts,",
        "% which Newton-Euler gives in closed form as u_1, u_2, u_3, eqs. (44)-(46).",
        _equation(formulas.latex("euler_lagrange"), 25),
        _align(["u1", "u2", "u3"], ["\\tau_1 = u_1", "f_2 = u_2", "\\tau_3 = u_3"]),
    ]
    return "\n".join(blocks) + "\n"


def numeric_values(state: LabState) -> dict[str, np.ndarray]:
    """The numbers the numeric LaTeX shows, from ``rpr_core`` at ``state``.

    Returns
    -------
    dict
        ``D`` (3, 3) [kg·m², kg·m, kg]; ``C`` (3, 3); ``g``, ``Dqdd``, ``Cqd``, ``tau`` (3,)
        [N·m, N, N·m]; ``q``, ``qd``, ``qdd`` (3,).
    """
    q, qd, qdd, p = np.array(state.q), np.array(state.qd), np.array(state.qdd), state.params
    D = inertia_matrix(q, p)
    C = coriolis_matrix(q, qd, p)
    return {"q": q, "qd": qd, "qdd": qdd, "D": D, "C": C, "g": gravity_vector(q, p),
            "Dqdd": D @ qdd, "Cqd": C @ qd, "tau": inverse_dynamics(q, qd, qdd, p)}


def numeric_latex(state: LabState, *, digits: int = SIG_DIGITS) -> str:
    """D, C, g and τ = D q̈ + C q̇ + g at ``state`` as numeric ``bmatrix`` blocks (SI units).

    Each block starts with a comment line ``% numeric NAME`` so that a reader (or a test) can find
    it; values below ``ZERO_TOL`` of their block's largest entry are an exact 0.
    """
    v = numeric_values(state)

    def vec(name: str) -> str:
        return _numeric_bmatrix(v[name], digits)

    p = state.params
    plane = ("horizontal plane: g = 0, so g(q) = 0" if p.horizontal
             else f"vertical plane: g = {format_number(p.g, digits)} m/s^2 along -y0")
    blocks = [
        f"% ---- Numeric at the state below, {digits} significant digits, SI units ----",
        f"% ({plane})",
        "% numeric state",
        _equation(f"q = {vec('q')}, \\quad \\dot{{q}} = {vec('qd')}, \\quad "
                  f"\\ddot{{q}} = {vec('qdd')}", None),
        "% numeric D  [kg m^2, kg m, kg]",
        _equation(f"D(q) = {vec('D')}", 4),
        "% numeric C  [kg m^2/s, kg m/s, kg/s]",
        _equation(f"C(q,\\dot{{q}}) = {vec('C')}", 13),
        "% numeric g  [N m, N, N m]",
        _equation(f"g(q) = {vec('g')}", 24),
        "% numeric tau = D(q) qddot + C(q, qdot) qdot + g(q)  [N m, N, N m]",
        _equation("\\begin{bmatrix} \\tau_1 \\\\ f_2 \\\\ \\tau_3 \\end{bmatrix} = "
                  f"D(q)\\ddot{{q}} + C(q,\\dot{{q}})\\dot{{q}} + g(q) = {vec('Dqdd')} + "
                  f"{vec('Cqd')} + {vec('g')} = {vec('tau')}", 25),
    ]
    return "\n".join(blocks) + "\n"


def _header(state: LabState, digits: int) -> str:
    p = state.params
    params = ", ".join(f"{name} = {getattr(p, name)!r}" for name in p.field_names())
    return "\n".join([
        "% RPR Dynamics Lab: D, C, g and tau of the planar RPR arm (Spong, Hutchinson &",
        "% Vidyasagar, Robot Modeling and Control, Problem 7.9). Needs \\usepackage{amsmath};",
        "% \\tag{n} is the equation number of the problem text.",
        f"% q = {list(state.q)!r} [rad, m, rad]",
        f"% qd = {list(state.qd)!r} [rad/s, m/s, rad/s]",
        f"% qdd = {list(state.qdd)!r} [rad/s^2, m/s^2, rad/s^2]",
        f"% parameters [kg, m, kg m^2, m/s^2]: {params}",
        f"% numbers rounded to {digits} significant digits",
        "",
    ])


def _arm_header(state: LabState, digits: int) -> str:
    arm = state.arm
    return "\n".join([
        f"% RPR Dynamics Lab: D, C, g and tau of the arm {arm.name!r} ({arm.types}, standard DH).",
        "% Needs \\usepackage{amsmath}. The formulas are derived symbolically",
        "% (rpr_core.derivation), each parameter a named symbol (a_i, d_i, m_i, r_{ci}, I_i, g).",
        "% arm: " + json.dumps(arm.to_dict(), separators=(",", ":")),
        f"% q = {list(state.q)!r}",
        f"% qd = {list(state.qd)!r}",
        f"% qdd = {list(state.qdd)!r}",
        f"% numbers rounded to {digits} significant digits",
        "",
    ])


def arm_symbolic_latex(state: LabState) -> str:
    """D, C, P, g and τ of an arm other than the seed's, from its symbolic derivation."""
    d = derive(state.arm)
    blocks = ["% ---- Symbolic, derived (Spong et al., sections 7.1-7.3) ----",
              "% symbols: " + ", ".join(f"{k} = {v!r}" for k, v in d.values.items())]
    for key, what in (("D", "the inertia matrix"), ("C", "the Coriolis matrix"),
                      ("P", "the potential energy"), ("g", "the gravity vector g = dP/dq"),
                      ("tau", "the joint efforts tau = D qddot + C qdot + g")):
        blocks += [f"% {what}", _equation(d.latex[key], "derived")]
    return "\n".join(blocks) + "\n"


def arm_numeric_latex(state: LabState, *, digits: int = SIG_DIGITS) -> str:
    """D, C, g and τ of any arm at ``state``, numeric ``bmatrix`` blocks (SI units), each after a
    ``% numeric NAME`` comment line as ``numeric_latex`` writes them."""
    x = quantities_at(state.q, state.qd, state.qdd, state.arm)
    v = {"q": np.array(state.q), "qd": np.array(state.qd), "qdd": np.array(state.qdd),
         "D": x.D, "C": x.C, "g": x.g, "Dqdd": x.Dqdd, "Cqd": x.Cqd, "tau": x.tau}

    def vec(name: str) -> str:
        return _numeric_bmatrix(np.asarray(v[name]), digits)

    return "\n".join([
        f"% ---- Numeric at the state below, {digits} significant digits, SI units ----",
        "% numeric state",
        _equation(f"q = {vec('q')}, \\quad \\dot{{q}} = {vec('qd')}, \\quad "
                  f"\\ddot{{q}} = {vec('qdd')}", None),
        "% numeric D", _equation(f"D(q) = {vec('D')}", None),
        "% numeric C", _equation(f"C(q,\\dot{{q}}) = {vec('C')}", None),
        "% numeric g", _equation(f"g(q) = {vec('g')}", None),
        "% numeric tau = D(q) qddot + C(q, qdot) qdot + g(q)",
        _equation(f"\\tau = {vec('Dqdd')} + {vec('Cqd')} + {vec('g')} = {vec('tau')}", None),
    ]) + "\n"


def dynamics_latex(state: LabState, *, digits: int = SIG_DIGITS) -> str:
    """The whole LaTeX export: a header naming the state, the symbolic and the numeric forms
    (for an arm other than the seed's: its derived formulas and its numbers)."""
    if state.arm.rpr is None:
        return (_arm_header(state, digits) + arm_symbolic_latex(state) + "\n"
                + arm_numeric_latex(state, digits=digits))
    return (_header(state, digits) + symbolic_latex() + "\n"
            + numeric_latex(state, digits=digits))
