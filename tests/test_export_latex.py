"""Tests for app/export/latex.py: the LaTeX of D, C, g and τ, symbolic and numeric."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.export.latex import (
    dynamics_latex,
    format_number,
    numeric_latex,
    split_terms,
    symbolic_latex,
)
from rpr_core import RPRParams, coriolis_matrix, formulas, newton_euler
from rpr_core.lab_state import LabState

NUMBER = re.compile(r"(-?\d+(?:\.\d+)?)(?:\s*\\times\s*10\^\{(-?\d+)\})?")


def parse_bmatrices(text: str) -> list[np.ndarray]:
    """Every bmatrix of numbers in ``text``, in order, parsed back to floats (the symbolic
    left-hand side (τ_1, f_2, τ_3) of eq. (25) is skipped)."""
    out = []
    for body in re.findall(r"\\begin\{bmatrix\}(.*?)\\end\{bmatrix\}", text, flags=re.S):
        if "\\tau_1" in body:
            continue
        rows = [r for r in body.split("\\\\") if r.strip()]
        vals = []
        for row in rows:
            cells = []
            for cell in row.split("&"):
                m = NUMBER.fullmatch(cell.strip())
                assert m is not None, f"not a number: {cell!r}"
                mant, exp = m.groups()
                cells.append(float(mant) * 10.0 ** int(exp or 0))
            vals.append(cells)
        out.append(np.array(vals).squeeze(axis=1) if len(vals[0]) == 1 else np.array(vals))
    return out


def numeric_block(text: str, name: str) -> list[np.ndarray]:
    m = re.search(rf"% numeric {name}\b[^\n]*\n\\begin\{{equation\}}(.*?)\\end\{{equation\}}",
                  text, flags=re.S)
    assert m is not None, f"no numeric block {name}"
    return parse_bmatrices(m.group(1))


def seed_D(q: np.ndarray, p: RPRParams) -> np.ndarray:
    """D(q) typed from the seed, eqs. (5)-(10)."""
    q2, q3 = q[1], q[2]
    c3, s3 = math.cos(q3), math.sin(q3)
    d11 = (p.I1z + p.I2z + p.I3z + p.l1**2 * p.m2 + p.l1**2 * p.m3 + p.lc1**2 * p.m1
           + p.lc3**2 * p.m3 + p.m2 * q2**2 + p.m3 * q2**2 + 2 * p.l1 * p.m2 * q2
           + 2 * p.l1 * p.m3 * q2 + 2 * p.l1 * p.lc3 * p.m3 * c3 + 2 * p.lc3 * p.m3 * q2 * c3)
    d12 = -p.lc3 * p.m3 * s3
    d13 = p.I3z + p.lc3**2 * p.m3 + p.l1 * p.lc3 * p.m3 * c3 + p.lc3 * p.m3 * q2 * c3
    d22 = p.m2 + p.m3
    d23 = -p.lc3 * p.m3 * s3
    d33 = p.I3z + p.lc3**2 * p.m3
    return np.array([[d11, d12, d13], [d12, d22, d23], [d13, d23, d33]])


def seed_g(q: np.ndarray, p: RPRParams) -> np.ndarray:
    """g(q) typed from the seed, eq. (24)."""
    q1, q2, q3 = q
    c1, s1, c13 = math.cos(q1), math.sin(q1), math.cos(q1 + q3)
    return np.array([
        p.m1 * p.g * p.lc1 * c1 + p.m2 * p.g * (p.l1 + q2) * c1
        + p.m3 * p.g * (c1 * (p.l1 + q2) + p.lc3 * c13),
        p.m2 * p.g * s1 + p.m3 * p.g * s1,
        p.m3 * p.g * p.lc3 * c13,
    ])


STATE = LabState(q=(0.7, 0.15, -1.1), qd=(0.8, -0.3, 1.4), qdd=(-0.5, 0.9, 0.25),
                 params=RPRParams(m1=2.5, m2=1.2, m3=0.8, l1=0.6, lc1=0.3, lc3=0.25, l3=0.45,
                                  I1z=0.05, I2z=0.03, I3z=0.01, g=9.81))


def close_at_digits(shown: np.ndarray, exact: np.ndarray, digits: int) -> bool:
    """``shown`` is ``exact`` rounded to ``digits`` significant digits (half a unit, +slack)."""
    tol = 0.51 * 10.0 ** (1 - digits) * np.abs(exact) + 1e-300
    return bool(np.all(np.abs(shown - exact) <= tol))


@pytest.mark.parametrize("digits", [4, 12])
def test_numbers_parse_back_to_rpr_core_and_seed(digits: int) -> None:
    text = numeric_latex(STATE, digits=digits)
    q, qd, qdd, p = np.array(STATE.q), np.array(STATE.qd), np.array(STATE.qdd), STATE.params
    (D,) = numeric_block(text, "D")
    (C,) = numeric_block(text, "C")
    (g,) = numeric_block(text, "g")
    Dqdd, Cqd, g2, tau = numeric_block(text, "tau")
    # The seed's printed formulas, typed here (independent of rpr_core's kernels).
    assert close_at_digits(D, seed_D(q, p), digits)
    assert close_at_digits(g, seed_g(q, p), digits)
    assert close_at_digits(g2, seed_g(q, p), digits)
    assert close_at_digits(C, coriolis_matrix(q, qd, p), digits)
    assert close_at_digits(Dqdd, seed_D(q, p) @ qdd, digits)
    assert close_at_digits(Cqd, coriolis_matrix(q, qd, p) @ qd, digits)
    # τ against the other formulation: Newton-Euler's actuated efforts u, eqs. (44)-(46).
    assert close_at_digits(tau, newton_euler(q, qd, qdd, p).u, digits)
    # The state block shows the state.
    q_s, qd_s, qdd_s = numeric_block(text, "state")
    assert close_at_digits(q_s, q, digits) and close_at_digits(qdd_s, qdd, digits)
    assert close_at_digits(qd_s, qd, digits)


def test_structural_zeros_are_exact() -> None:
    # At q3 = 0: d12 = d23 = 0 (sin 0); C22 = C33 = 0 always; at q1 = π/2, cos q1 is 6e-17.
    s = LabState(q=(math.pi / 2, 0.1, 0.0), qd=(1.0, 0.5, -0.7))
    text = numeric_latex(s)
    (D,) = numeric_block(text, "D")
    (C,) = numeric_block(text, "C")
    assert D[0, 1] == 0.0 and D[1, 2] == 0.0
    assert C[1, 1] == 0.0 and C[2, 2] == 0.0
    m = re.search(r"% numeric D.*?\\begin\{bmatrix\}\n(.*?)\n", text, flags=re.S)
    assert m is not None and m.group(1).split("&")[1].strip() == "0"


def test_horizontal_plane_gravity_is_zero() -> None:
    s = LabState(q=(0.3, 0.1, 0.2), params=RPRParams(g=0.0))
    text = numeric_latex(s)
    (g,) = numeric_block(text, "g")
    assert np.all(g == 0.0)
    assert "horizontal plane" in text


def test_symbolic_is_the_seed() -> None:
    text = symbolic_latex()
    # Undo the line breaks of the align blocks: each entry is then "lhs &= <seed's rhs> \tag{n}".
    joined = text.replace(" \\notag \\\\\n  &\\quad ", " ")
    for key in ("d11", "d12", "d13", "d22", "d23", "d33", "C11", "C12", "C13", "C21", "C22",
                "C23", "C31", "C32", "C33", "P", "u1", "u2", "u3"):
        rhs = formulas.latex(key).split(" = ")[-1]
        rhs = rhs.replace("\\left\\{", "\\Bigl\\{").replace("\\right\\}", "\\Bigr\\}")
        assert f"&= {rhs} \\tag{{{formulas.equation_number(key)}}}" in joined, key
    assert formulas.latex("g") in text and formulas.latex("euler_lagrange") in text
    # Every equation number of D, C, P, g, τ appears as a tag.
    for n in [4, *range(5, 11), 13, *range(14, 23), 23, 24, 25, 44, 45, 46]:
        assert f"\\tag{{{n}}}" in text, n
    # The full D matrix (one bmatrix with the entries written out) is symmetric as printed.
    m = re.search(r"written out.*?\\begin\{bmatrix\}(.*?)\\end\{bmatrix\}", text, flags=re.S)
    assert m is not None
    cells = [[c.strip() for c in row.split("&")] for row in m.group(1).split("\\\\")]
    assert cells[0][1] == cells[1][0] and cells[0][2] == cells[2][0] and cells[1][2] == cells[2][1]


def _balanced(line: str) -> bool:
    depth = 0
    for ch in line.replace("\\{", "").replace("\\}", ""):
        depth += (ch == "{") - (ch == "}")
        if depth < 0:
            return False
    return depth == 0 and line.count("\\left") == line.count("\\right")


def test_latex_is_well_formed() -> None:
    text = dynamics_latex(STATE)
    body = "\n".join(line for line in text.splitlines() if not line.startswith("%"))
    assert _balanced(body.replace("\n", " "))
    envs = re.findall(r"\\(begin|end)\{(\w+)\}", body)
    stack: list[str] = []
    for kind, name in envs:
        if kind == "begin":
            stack.append(name)
        else:
            assert stack and stack.pop() == name
    assert not stack
    # Each line of an align must be balanced on its own (TeX groups, \left ... \right).
    for block in re.findall(r"\\begin\{align\}(.*?)\\end\{align\}", body, flags=re.S):
        for line in block.split("\\\\\n"):
            assert _balanced(line), line
            assert line.count("\\tag") + line.count("\\notag") == 1, line


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12),
       st.integers(min_value=1, max_value=12))
def test_format_number_round_trips(x: float, digits: int) -> None:
    text = format_number(x, digits)
    m = NUMBER.fullmatch(text)
    assert m is not None, text
    mant, exp = m.groups()
    value = float(mant) * 10.0 ** int(exp or 0)
    assert abs(value - x) <= 0.51 * 10.0 ** (1 - digits) * abs(x) + 1e-300
    if x != 0.0:
        significant = mant.lstrip("-").replace(".", "").lstrip("0")
        assert len(significant) >= digits or exp is None and "." not in mant


def test_format_number_examples() -> None:
    assert format_number(0.0) == "0"
    assert format_number(-0.0) == "0"
    assert format_number(2.5) == "2.500"
    assert format_number(9.99996) == "10.00"
    assert format_number(-0.00123456) == "-0.001235"
    assert format_number(-0.000123456) == "-1.235 \\times 10^{-4}"
    assert format_number(1.5e-7) == "1.500 \\times 10^{-7}"
    assert format_number(123456.0, 3) == "1.23 \\times 10^{5}"
    with pytest.raises(ValueError, match="non-finite"):
        format_number(float("nan"))


def test_split_terms_keeps_every_term() -> None:
    for key in ("d11", "u1", "u2", "u3", "C11", "P"):
        rhs = formulas.latex(key).split(" = ")[-1]
        lines = split_terms(rhs, width=60)
        joined = "".join("".join(lines).split())
        expected = "".join(rhs.replace("\\left\\{", "\\Bigl\\{")
                           .replace("\\right\\}", "\\Bigr\\}").split())
        assert joined in (expected, "".join(rhs.split())), key
        assert all(_balanced(line) for line in lines), key
