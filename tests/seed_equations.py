"""The seed's printed equations (problem-7.9-rpr.txt), typed in by hand from the text.

Nothing here comes from ``rpr_core``'s own expressions: only the sympy *symbols* are shared, so
that the symbolic comparisons in the tests are between the same names. Each entry cites the
equation it was typed from. ``numeric(...)`` evaluates them (lambdified) for the numeric checks.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import sympy as sp

from rpr_core.symbolic import symbols


@functools.lru_cache(maxsize=1)
def seed() -> dict[str, Any]:  # noqa: PLR0915 - one statement per equation
    """Every printed formula as sympy: scalars, and matrices (``sp.Matrix``) where printed so."""
    s = symbols()
    q1, q2, q3 = s.q
    qd1, qd2, qd3 = s.qd
    qdd1, qdd2, qdd3 = s.qdd
    m1, m2, m3, l1, lc1, lc3 = s.m1, s.m2, s.m3, s.l1, s.lc1, s.lc3
    I1, I2, I3, g = s.I1z, s.I2z, s.I3z, s.g
    s1, c1, s3, c3 = sp.sin(q1), sp.cos(q1), sp.sin(q3), sp.cos(q3)
    s13, c13 = sp.sin(q1 + q3), sp.cos(q1 + q3)
    e: dict[str, Any] = {}

    # (1)
    e["J_w1"] = sp.Matrix([[0, 0, 0], [0, 0, 0], [1, 0, 0]])
    e["J_w2"] = sp.Matrix([[0, 0, 0], [0, 0, 0], [1, 0, 0]])
    e["J_w3"] = sp.Matrix([[0, 0, 0], [0, 0, 0], [1, 0, 1]])
    # (2)
    e["J_v1"] = sp.Matrix([[-lc1 * s1, 0, 0], [lc1 * c1, 0, 0], [0, 0, 0]])
    e["J_v2"] = sp.Matrix([[-(l1 + q2) * s1, c1, 0], [(l1 + q2) * c1, s1, 0], [0, 0, 0]])
    e["J_v3"] = sp.Matrix([[-(l1 + q2) * s1 - lc3 * s13, c1, -lc3 * s13],
                           [(l1 + q2) * c1 + lc3 * c13, s1, lc3 * c13],
                           [0, 0, 0]])
    # (5)-(10)
    e["d11"] = (I1 + I2 + I3 + l1**2 * m2 + l1**2 * m3 + lc1**2 * m1 + lc3**2 * m3
                + m2 * q2**2 + m3 * q2**2 + 2 * l1 * m2 * q2 + 2 * l1 * m3 * q2
                + 2 * l1 * lc3 * m3 * sp.cos(q3) + 2 * lc3 * m3 * q2 * sp.cos(q3))
    e["d12"] = -lc3 * m3 * sp.sin(q3)
    e["d13"] = I3 + lc3**2 * m3 + l1 * lc3 * m3 * sp.cos(q3) + lc3 * m3 * q2 * sp.cos(q3)
    e["d22"] = m2 + m3
    e["d23"] = -lc3 * m3 * sp.sin(q3)
    e["d33"] = I3 + lc3**2 * m3
    e["D"] = sp.Matrix([[e["d11"], e["d12"], e["d13"]],
                        [e["d12"], e["d22"], e["d23"]],
                        [e["d13"], e["d23"], e["d33"]]])
    # (14)-(22)
    brace = l1 * m2 + l1 * m3 + m2 * q2 + m3 * q2 + lc3 * m3 * sp.cos(q3)
    e["C11"] = qd2 * brace - lc3 * m3 * qd3 * sp.sin(q3) * (l1 + q2)
    e["C12"] = qd1 * brace
    e["C13"] = -lc3 * m3 * sp.sin(q3) * (l1 + q2) * (qd1 + qd3)
    e["C21"] = -qd1 * brace - lc3 * m3 * qd3 * sp.cos(q3)
    e["C22"] = sp.Integer(0)
    e["C23"] = -lc3 * m3 * sp.cos(q3) * (qd1 + qd3)
    e["C31"] = lc3 * m3 * qd2 * sp.cos(q3) + lc3 * m3 * qd1 * sp.sin(q3) * (l1 + q2)
    e["C32"] = lc3 * m3 * qd1 * sp.cos(q3)
    e["C33"] = sp.Integer(0)
    e["C"] = sp.Matrix(3, 3, lambda i, j: e[f"C{i + 1}{j + 1}"])
    # (23)
    e["P"] = (m1 * g * lc1 * sp.sin(q1) + m2 * g * (l1 + q2) * sp.sin(q1)
              + m3 * g * (sp.sin(q1) * (l1 + q2) + lc3 * sp.sin(q1 + q3)))
    # (24)
    e["g"] = sp.Matrix([
        m1 * g * lc1 * sp.cos(q1) + m2 * g * (l1 + q2) * sp.cos(q1)
        + m3 * g * (sp.cos(q1) * (l1 + q2) + lc3 * sp.cos(q1 + q3)),
        m2 * g * sp.sin(q1) + m3 * g * sp.sin(q1),
        m3 * g * lc3 * sp.cos(q1 + q3)])
    # (25), from the printed D, C and g
    e["tau"] = e["D"] * sp.Matrix(s.qdd) + e["C"] * sp.Matrix(s.qd) + e["g"]
    # (26)
    e["R_0_1"] = sp.Matrix([[-s1, 0, c1], [c1, 0, s1], [0, 1, 0]])
    e["R_1_2"] = sp.Matrix([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    e["R_2_3"] = sp.Matrix([[s3, c3, 0], [-c3, s3, 0], [0, 0, 1]])
    # text after (26): angular velocities and gravity in the link frames
    e["omega"] = [sp.Matrix([0, qd1, 0]), sp.Matrix([0, 0, qd1]), sp.Matrix([0, 0, qd1 + qd3])]
    e["g_i"] = [g * sp.Matrix([-c1, 0, -s1]), g * sp.Matrix([-c1, s1, 0]),
                g * sp.Matrix([-s13, -c13, 0])]
    # (27), the unnumbered a_c,2 and (28)
    e["a_c1"] = sp.Matrix([lc1 * qdd1, 0, -lc1 * qd1**2])
    e["a_c2"] = sp.Matrix([qdd1 * (l1 + q2) + 2 * qd1 * qd2, (l1 + q2) * qd1**2 - qdd2, 0])
    e["a_c3"] = sp.Matrix([
        c3 * ((-l1 - q2) * qd1**2 + qdd2) - lc3 * (qd1 + qd3)**2
        + s3 * (qdd1 * (l1 + q2) + 2 * qd1 * qd2),
        lc3 * (qdd1 + qdd3) - s3 * ((-l1 - q2) * qd1**2 + qdd2)
        + c3 * (qdd1 * (l1 + q2) + 2 * qd1 * qd2),
        0])
    # (31)-(33)
    e["f3x"] = m3 * (c3 * ((-l1 - q2) * qd1**2 + qdd2) - lc3 * (qd1 + qd3)**2 + g * s13
                     + s3 * (qdd1 * (l1 + q2) + 2 * qd1 * qd2))
    e["f3y"] = m3 * (lc3 * (qdd1 + qdd3) + g * c13 - s3 * ((-l1 - q2) * qd1**2 + qdd2)
                     + c3 * (qdd1 * (l1 + q2) + 2 * qd1 * qd2))
    e["tau3z"] = I3 * (qdd1 + qdd3) + lc3 * m3 * (
        lc3 * (qdd1 + qdd3) + g * c13 - s3 * ((-l1 - q2) * qd1**2 + qdd2)
        + c3 * (qdd1 * (l1 + q2) + 2 * qd1 * qd2))
    # (36)-(38), with ã_1 = q̈1(l1 + q2) + 2 q̇1 q̇2 as defined after (38)
    e["f2x"] = (g * (m2 + m3) * c1 + l1 * (m2 + m3) * qdd1 + (m2 + m3) * q2 * qdd1
                + 2 * (m2 + m3) * qd1 * qd2 + lc3 * m3 * (qdd1 + qdd3) * c3
                - lc3 * m3 * (qd1**2 + qd3**2) * s3 - 2 * lc3 * m3 * qd1 * qd3 * s3)
    e["f2y"] = (l1 * m2 * qd1**2 - (m2 + m3) * qdd2 + l1 * m3 * qd1**2 + (m2 + m3) * q2 * qd1**2
                - g * (m2 + m3) * s1 + lc3 * m3 * (qdd1 + qdd3) * s3
                + lc3 * m3 * (qd1**2 + qd3**2) * c3 + 2 * lc3 * m3 * qd1 * qd3 * c3)
    a1 = qdd1 * (l1 + q2) + 2 * qd1 * qd2
    e["tau2z"] = (I2 * qdd1
                  + (l1 + q2) * (m2 * (a1 + g * c1)
                                 + m3 * s3 * (c3 * ((-l1 - q2) * qd1**2 + qdd2)
                                              - lc3 * (qd1 + qd3)**2 + g * s13 + s3 * a1)
                                 + m3 * c3 * (lc3 * (qdd1 + qdd3) + g * c13
                                              - s3 * ((-l1 - q2) * qd1**2 + qdd2) + c3 * a1))
                  + I3 * (qdd1 + qdd3)
                  + lc3 * m3 * (lc3 * (qdd1 + qdd3) + g * c13
                                - s3 * ((-l1 - q2) * qd1**2 + qdd2) + c3 * a1))
    # (41)-(43)
    e["f1x"] = (g * (m1 + m2 + m3) * c1 + l1 * (m2 + m3) * qdd1 + lc1 * m1 * qdd1
                + (m2 + m3) * q2 * qdd1 + 2 * m2 * qd1 * qd2 + 2 * m3 * qd1 * qd2
                + lc3 * m3 * (qdd1 + qdd3) * c3 - lc3 * m3 * (qd1**2 + qd3**2) * s3
                - 2 * lc3 * m3 * qd1 * qd3 * s3)
    e["f1z"] = ((m2 + m3) * qdd2 - l1 * (m2 + m3) * qd1**2 - lc1 * m1 * qd1**2
                - (m2 + m3) * q2 * qd1**2 + g * (m1 + m2 + m3) * s1
                - lc3 * m3 * (qdd1 + qdd3) * s3 - lc3 * m3 * (qd1**2 + qd3**2) * c3
                - 2 * lc3 * m3 * qd1 * qd3 * c3)
    e["tau1y"] = ((I1 + I2 + I3) * qdd1 + I3 * qdd3
                  + (m2 + m3) * (l1**2 * qdd1 + q2**2 * qdd1 + 2 * l1 * q2 * qdd1
                                 + 2 * l1 * qd1 * qd2 + 2 * q2 * qd1 * qd2
                                 + g * l1 * c1 + g * q2 * c1)
                  + lc1**2 * m1 * qdd1 + lc3**2 * m3 * (qdd1 + qdd3) + g * lc3 * m3 * c13
                  + g * lc1 * m1 * c1 - lc3 * m3 * qdd2 * s3 - (l1 + q2) * lc3 * m3 * qd3**2 * s3
                  + l1 * lc3 * m3 * (2 * qdd1 + qdd3) * c3 + lc3 * m3 * q2 * (2 * qdd1 + qdd3) * c3
                  + 2 * lc3 * m3 * qd1 * qd2 * c3 - 2 * (l1 + q2) * lc3 * m3 * qd1 * qd3 * s3)
    # (44)-(46), typed again from their own lines
    e["u1"] = ((I1 + I2 + I3) * qdd1 + I3 * qdd3
               + (m2 + m3) * (l1**2 * qdd1 + q2**2 * qdd1 + 2 * l1 * q2 * qdd1
                              + 2 * l1 * qd1 * qd2 + 2 * q2 * qd1 * qd2 + g * l1 * c1 + g * q2 * c1)
               + lc1**2 * m1 * qdd1 + lc3**2 * m3 * (qdd1 + qdd3) + g * lc3 * m3 * c13
               + g * lc1 * m1 * c1 - lc3 * m3 * qdd2 * s3 - (l1 + q2) * lc3 * m3 * qd3**2 * s3
               + l1 * lc3 * m3 * (2 * qdd1 + qdd3) * c3 + lc3 * m3 * q2 * (2 * qdd1 + qdd3) * c3
               + 2 * lc3 * m3 * qd1 * qd2 * c3 - 2 * (l1 + q2) * lc3 * m3 * qd1 * qd3 * s3)
    e["u2"] = -(l1 * m2 * qd1**2 - (m2 + m3) * qdd2 + l1 * m3 * qd1**2
                + (m2 + m3) * q2 * qd1**2 - g * (m2 + m3) * s1 + lc3 * m3 * (qdd1 + qdd3) * s3
                + lc3 * m3 * (qd1**2 + qd3**2) * c3 + 2 * lc3 * m3 * qd1 * qd3 * c3)
    e["u3"] = I3 * (qdd1 + qdd3) + lc3 * m3 * (
        lc3 * (qdd1 + qdd3) + g * c13 - s3 * ((-l1 - q2) * qd1**2 + qdd2)
        + c3 * (qdd1 * (l1 + q2) + 2 * qd1 * qd2))
    # the vectors of (29)-(30), (34)-(35), (39)-(40) as the seed writes them
    e["f"] = [sp.Matrix([e["f1x"], 0, e["f1z"]]), sp.Matrix([e["f2x"], e["f2y"], 0]),
              sp.Matrix([e["f3x"], e["f3y"], 0])]
    e["tau_i"] = [sp.Matrix([0, e["tau1y"], 0]), sp.Matrix([0, 0, e["tau2z"]]),
                  sp.Matrix([0, 0, e["tau3z"]])]
    return e


def _arguments() -> list[sp.Symbol]:
    s = symbols()
    return [*s.q, *s.qd, *s.qdd, s.m1, s.m2, s.m3, s.l1, s.lc1, s.lc3, s.I1z, s.I2z, s.I3z, s.g]


@functools.lru_cache(maxsize=None)
def _compiled(name: str) -> Any:
    expr = seed()[name]
    if isinstance(expr, list):
        expr = sp.Matrix.hstack(*expr).T  # row i for link i+1
    return sp.lambdify(_arguments(), expr, modules="numpy")


def numeric(name: str, params: Any, q: Any, qd: Any = (0.0, 0.0, 0.0),
            qdd: Any = (0.0, 0.0, 0.0)) -> Any:
    """The seed formula ``name`` evaluated at one state and an ``RPRParams`` (float or ndarray)."""
    p = params
    values = [*map(float, q), *map(float, qd), *map(float, qdd),
              p.m1, p.m2, p.m3, p.l1, p.lc1, p.lc3, p.I1z, p.I2z, p.I3z, p.g]
    out = _compiled(name)(*values)
    return np.asarray(out, dtype=float)

