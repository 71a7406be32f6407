# ruff: noqa: E501
# (each formula stays on one line, as the seed prints it)
"""The seed's equations as it prints them, for display: LaTeX and MathML, keyed by name.

The LaTeX strings are transcribed from the seed (eqs. 1-46, and the unnumbered a_c,2 between
(27) and (28)); two OCR slips of the text are mended (τ_{3c} → τ_{3,z} in (30), τ_{1,u} → τ_{1,y}
in (40)). MathML is produced once by ``rpr_core.codegen`` and stored in ``rpr_core._generated``, so
that showing an equation never waits on a converter. The physics lives elsewhere; the tests check
that every formula here agrees with the library.

Examples
--------
>>> equation_number("d22")
8
>>> latex("d22")
'd_{22} = m_2 + m_3'
>>> mathml("d22").startswith("<math")
True
"""

from __future__ import annotations

from rpr_core import _generated

__all__ = ["SEED", "equation_number", "keys", "latex", "mathml", "tag"]

# key -> (equation number in the seed or None, LaTeX as the seed prints it)
SEED: dict[str, tuple[int | None, str]] = {
    "J_w": (1, r"J_{\omega_1} = \begin{bmatrix} 0 & 0 & 0 \\ 0 & 0 & 0 \\ 1 & 0 & 0 \end{bmatrix} \quad ; \quad J_{\omega_2} = \begin{bmatrix} 0 & 0 & 0 \\ 0 & 0 & 0 \\ 1 & 0 & 0 \end{bmatrix} \quad ; \quad J_{\omega_3} = \begin{bmatrix} 0 & 0 & 0 \\ 0 & 0 & 0 \\ 1 & 0 & 1 \end{bmatrix}"),
    "J_v": (2, r"J_{v_1} = \begin{bmatrix} -l_{c1}s_1 & 0 & 0 \\ l_{c1}c_1 & 0 & 0 \\ 0 & 0 & 0 \end{bmatrix} \quad ; \quad J_{v_2} = \begin{bmatrix} -(l_1+q_2)s_1 & c_1 & 0 \\ (l_1+q_2)c_1 & s_1 & 0 \\ 0 & 0 & 0 \end{bmatrix} \quad ; \quad J_{v_3} = \begin{bmatrix} -(l_1+q_2)s_1 - l_{c3}s_{13} & c_1 & -l_{c3}s_{13} \\ (l_1+q_2)c_1 + l_{c3}c_{13} & s_1 & l_{c3}c_{13} \\ 0 & 0 & 0 \end{bmatrix}"),
    "D_def": (3, r"D(q) = m_1 J_{v_1}^T J_{v_1} + m_2 J_{v_2}^T J_{v_2} + m_3 J_{v_3}^T J_{v_3} + J_{\omega_1}^T R_1^0 I_1(R_1^0)^T J_{\omega_1} + J_{\omega_2}^T R_2^0 I_2(R_2^0)^T J_{\omega_2} + J_{\omega_3}^T R_3^0 I_3(R_3^0)^T J_{\omega_3}"),
    "D": (4, r"= \begin{bmatrix} d_{11} & d_{12} & d_{13} \\ d_{21} & d_{22} & d_{23} \\ d_{31} & d_{32} & d_{33} \end{bmatrix}"),
    "d11": (5, r"d_{11} = I_{1,z} + I_{2,z} + I_{3,z} + l_1^2 m_2 + l_1^2 m_3 + l_{c1}^2 m_1 + l_{c3}^2 m_3 + m_2 q_2^2 + m_3 q_2^2 + 2l_1 m_2 q_2 + 2l_1 m_3 q_2 + 2l_1 l_{c3} m_3 \cos(q_3) + 2l_{c3} m_3 q_2 \cos(q_3)"),
    "d12": (6, r"d_{12} = d_{21} = -l_{c3}m_3\sin(q_3)"),
    "d13": (7, r"d_{13} = d_{31} = I_{3,z} + l_{c3}^2 m_3 + l_1 l_{c3} m_3 \cos(q_3) + l_{c3} m_3 q_2 \cos(q_3)"),
    "d22": (8, r"d_{22} = m_2 + m_3"),
    "d23": (9, r"d_{23} = d_{32} = -l_{c3}m_3\sin(q_3)"),
    "d33": (10, r"d_{33} = I_{3,z} + l_{c3}^2 m_3"),
    "christoffel": (11, r"c_{ijk} = \frac{1}{2} \left\{ \frac{\partial d_{kj}}{\partial q_i} + \frac{\partial d_{ki}}{\partial q_j} - \frac{\partial d_{ij}}{\partial q_k} \right\}"),
    "C_def": (12, r"c_{kj} = \sum_{i=1}^{n} c_{ijk}(q)\dot{q}_{i}"),
    "C": (13, r"C(q,\dot{q}) = \begin{bmatrix} C_{11}(q,\dot{q}) & C_{12}(q,\dot{q}) & C_{13}(q,\dot{q}) \\ C_{21}(q,\dot{q}) & C_{22}(q,\dot{q}) & C_{23}(q,\dot{q}) \\ C_{31}(q,\dot{q}) & C_{32}(q,\dot{q}) & C_{33}(q,\dot{q}) \end{bmatrix}"),
    "C11": (14, r"C_{11}(q,\dot{q}) = \dot{q}_2(l_1m_2 + l_1m_3 + m_2q_2 + m_3q_2 + l_{c3}m_3\cos(q_3)) - l_{c3}m_3\dot{q}_3\sin(q_3)(l_1 + q_2)"),
    "C12": (15, r"C_{12}(q,\dot{q}) = \dot{q}_1(l_1m_2 + l_1m_3 + m_2q_2 + m_3q_2 + l_{c3}m_3\cos(q_3))"),
    "C13": (16, r"C_{13}(q,\dot{q}) = -l_{c3}m_3\sin(q_3)(l_1 + q_2)(\dot{q}_1 + \dot{q}_3)"),
    "C21": (17, r"C_{21}(q,\dot{q}) = -\dot{q}_1(l_1m_2 + l_1m_3 + m_2q_2 + m_3q_2 + l_{c3}m_3\cos(q_3)) - l_{c3}m_3\dot{q}_3\cos(q_3)"),
    "C22": (18, r"C_{22}(q,\dot{q}) = 0"),
    "C23": (19, r"C_{23}(q,\dot{q}) = -l_{c3}m_3\cos(q_3)(\dot{q}_1 + \dot{q}_3)"),
    "C31": (20, r"C_{31}(q,\dot{q}) = l_{c3}m_3\dot{q}_2\cos(q_3) + l_{c3}m_3\dot{q}_1\sin(q_3)(l_1 + q_2)"),
    "C32": (21, r"C_{32}(q,\dot{q}) = l_{c3}m_3\dot{q}_1\cos(q_3)"),
    "C33": (22, r"C_{33}(q,\dot{q}) = 0"),
    "P": (23, r"P = m_1 g l_{c1} \sin(q_1) + m_2 g (l_1 + q_2) \sin(q_1) + m_3 g (\sin(q_1)(l_1 + q_2) + l_{c3} \sin(q_1 + q_3))"),
    "g": (24, r"g(q) = \begin{bmatrix} \frac{\partial P}{\partial q_1} \\ \frac{\partial P}{\partial q_2} \\ \frac{\partial P}{\partial q_3} \end{bmatrix} = \begin{bmatrix} m_1 g l_{c1} \cos(q_1) + m_2 g (l_1 + q_2) \cos(q_1) + m_3 g (\cos(q_1) (l_1 + q_2) + l_{c3} \cos(q_1 + q_3)) \\ m_2 g \sin(q_1) + m_3 g \sin(q_1) \\ m_3 g l_{c3} \cos(q_1 + q_3) \end{bmatrix}"),
    "euler_lagrange": (25, r"D(q) \begin{bmatrix} \ddot{q}_1 \\ \ddot{q}_2 \\ \ddot{q}_3 \end{bmatrix} + C(q, \dot{q})\dot{q} + g(q) = \begin{bmatrix} \tau_1 \\ f_2 \\ \tau_3 \end{bmatrix}"),
    "R": (26, r"R_1^0 = \begin{bmatrix} -s_1 & 0 & c_1 \\ c_1 & 0 & s_1 \\ 0 & 1 & 0 \end{bmatrix} ; R_2^1 = \begin{bmatrix} 1 & 0 & 0 \\ 0 & 0 & 1 \\ 0 & -1 & 0 \end{bmatrix} ; R_3^2 = \begin{bmatrix} s_3 & c_3 & 0 \\ -c_3 & s_3 & 0 \\ 0 & 0 & 1 \end{bmatrix}"),
    "a_c1": (27, r"a_{c,1} = R_0^1 a_{e,0} + \dot{\omega}_1 \times r_{1,c1} + \omega_1 \times (\omega_1 \times r_{1,c1}) = l_{c1} \ddot{q}_1 \vec{i} - l_{c1} \dot{q}_1^2 \vec{k}"),
    "a_c2": (None, r"a_{c,2} = (\ddot{q}_1(l_1+q_2) + 2\dot{q}_1\dot{q}_2)\vec{i} + ((l_1+q_2)\dot{q}_1^2 - \ddot{q}_2)\vec{j}"),
    "a_c3": (28, r"a_{c,3} = (c_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) - l_{c3}(\dot{q}_1 + \dot{q}_3)^2 + s_3(\ddot{q}_1(l_1 + q_2) + 2\dot{q}_1\dot{q}_2))\vec{i} + (l_{c3}(\ddot{q}_1 + \ddot{q}_3) - s_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) + c_3(\ddot{q}_1(l_1 + q_2) + 2\dot{q}_1\dot{q}_2))\vec{j}"),
    "f3": (29, r"f_3 = m_3(a_{c,3} - g_3) = f_{3,x}\vec{i} + f_{3,y}\vec{j}"),
    "tau3": (30, r"\tau_3 = -f_3 \times r_{3,c3} + I_3 \dot{\omega}_3 + \omega_3 \times (I_3 \omega_3) = \tau_{3,z} \vec{k}"),
    "f3x": (31, r"f_{3,x} = m_3(c_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) - l_{c3}(\dot{q}_1 + \dot{q}_3)^2 + gs_{13} + s_3(\ddot{q}_1(l_1 + q_2) + 2\dot{q}_1\dot{q}_2))"),
    "f3y": (32, r"f_{3,y} = m_3(l_{c3}(\ddot{q}_1 + \ddot{q}_3) + gc_{13} - s_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) + c_3(\ddot{q}_1(l_1 + q_2) + 2\dot{q}_1\dot{q}_2))"),
    "tau3z": (33, r"\tau_{3,z} = I_{3,z}(\ddot{q}_1 + \ddot{q}_3) + l_{c3}m_3(l_{c3}(\ddot{q}_1 + \ddot{q}_3) + gc_{13} - s_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) + c_3(\ddot{q}_1(l_1 + q_2) + 2\dot{q}_1\dot{q}_2))"),
    "f2": (34, r"f_2 = R_3^2 f_3 + m_2 (a_{c,2} - g_2) = f_{2,x} \vec{i} + f_{2,y} \vec{j}"),
    "tau2": (35, r"\tau_2 = R_3^2 \tau_3 - f_2 \times r_{2,c2} + (R_3^2 f_3) \times r_{3,c2} + I_2 \dot{\omega}_2 + \omega_2 \times (I_2 \omega_2) = \tau_{2,z} \vec{k}"),
    "f2x": (36, r"f_{2,x} = g(m_2 + m_3)c_1 + l_1(m_2 + m_3)\ddot{q}_1 + (m_2 + m_3)q_2\ddot{q}_1 + 2(m_2 + m_3)\dot{q}_1\dot{q}_2 + l_{c3}m_3(\ddot{q}_1 + \ddot{q}_3)c_3 - l_{c3}m_3(\dot{q}_1^2 + \dot{q}_3^2)s_3 - 2l_{c3}m_3\dot{q}_1\dot{q}_3s_3"),
    "f2y": (37, r"f_{2,y} = l_1 m_2 \dot{q}_1^2 - (m_2 + m_3) \ddot{q}_2 + l_1 m_3 \dot{q}_1^2 + (m_2 + m_3) q_2 \dot{q}_1^2 - g(m_2 + m_3) s_1 + l_{c3} m_3 (\ddot{q}_1 + \ddot{q}_3) s_3 + l_{c3} m_3 (\dot{q}_1^2 + \dot{q}_3^2) c_3 + 2l_{c3} m_3 \dot{q}_1 \dot{q}_3 c_3"),
    "tau2z": (38, r"\tau_{2,z} = I_{2,z}\ddot{q}_1 + (l_1 + q_2)(m_2(\tilde{a}_1 + gc_1) + m_3s_3(c_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) - l_{c3}(\dot{q}_1 + \dot{q}_3)^2 + gs_{13} + s_3\tilde{a}_1) + m_3c_3(l_{c3}(\ddot{q}_1 + \ddot{q}_3) + gc_{13} - s_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) + c_3\tilde{a}_1)) + I_{3,z}(\ddot{q}_1 + \ddot{q}_3) + l_{c3}m_3(l_{c3}(\ddot{q}_1 + \ddot{q}_3) + gc_{13} - s_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) + c_3\tilde{a}_1)"),
    "f1": (39, r"f_1 = R_2^1 f_2 + m_1 (a_{c,1} - g_1) = f_{1,x} \vec{i} + f_{1,z} \vec{k}"),
    "tau1": (40, r"\tau_1 = R_2^1 \tau_2 - f_1 \times r_{1,c1} + (R_2^1 f_2) \times r_{2,c1} + I_1 \dot{\omega}_1 + \omega_1 \times (I_1 \omega_1) = \tau_{1,y} \vec{j}"),
    "f1x": (41, r"f_{1,x} = g(m_1 + m_2 + m_3)c_1 + l_1(m_2 + m_3)\ddot{q}_1 + l_{c1}m_1\ddot{q}_1 + (m_2 + m_3)q_2\ddot{q}_1 + 2m_2\dot{q}_1\dot{q}_2 + 2m_3\dot{q}_1\dot{q}_2 + l_{c3}m_3(\ddot{q}_1 + \ddot{q}_3)c_3 - l_{c3}m_3(\dot{q}_1^2 + \dot{q}_3^2)s_3 - 2l_{c3}m_3\dot{q}_1\dot{q}_3s_3"),
    "f1z": (42, r"f_{1,z} = (m_2 + m_3)\ddot{q}_2 - l_1(m_2 + m_3)\dot{q}_1^2 - l_{c1}m_1\dot{q}_1^2 - (m_2 + m_3)q_2\dot{q}_1^2 + g(m_1 + m_2 + m_3)s_1 - l_{c3}m_3(\ddot{q}_1 + \ddot{q}_3)s_3 - l_{c3}m_3(\dot{q}_1^2 + \dot{q}_3^2)c_3 - 2l_{c3}m_3\dot{q}_1\dot{q}_3c_3"),
    "tau1y": (43, r"\tau_{1,y} = (I_{1,z} + I_{2,z} + I_{3,z})\ddot{q}_1 + I_{3,z}\ddot{q}_3 + (m_2 + m_3)\{l_1^2\ddot{q}_1 + q_2^2\ddot{q}_1 + 2l_1q_2\ddot{q}_1 + 2l_1\dot{q}_1\dot{q}_2 + 2q_2\dot{q}_1\dot{q}_2 + gl_1c_1 + gq_2c_1\} + l_{c1}^2 m_1\ddot{q}_1 + l_{c3}^2 m_3(\ddot{q}_1 + \ddot{q}_3) + gl_{c3}m_3c_{13} + gl_{c1}m_1c_1 - l_{c3}m_3\ddot{q}_2s_3 - (l_1 + q_2)l_{c3}m_3\dot{q}_3^2s_3 + l_1l_{c3}m_3(2\ddot{q}_1 + \ddot{q}_3)c_3 + l_{c3}m_3q_2(2\ddot{q}_1 + \ddot{q}_3)c_3 + 2l_{c3}m_3\dot{q}_1\dot{q}_2c_3 - 2(l_1 + q_2)l_{c3}m_3\dot{q}_1\dot{q}_3s_3"),
    "u1": (44, r"u_{1} = (I_{1,z} + I_{2,z} + I_{3,z})\ddot{q}_{1} + I_{3,z}\ddot{q}_{3} + (m_{2} + m_{3})\{l_{1}^{2}\ddot{q}_{1} + q_{2}^{2}\ddot{q}_{1} + 2l_{1}q_{2}\ddot{q}_{1} + 2l_{1}\dot{q}_{1}\dot{q}_{2} + 2q_{2}\dot{q}_{1}\dot{q}_{2} + gl_{1}c_{1} + gq_{2}c_{1}\} + l_{c1}^{2}m_{1}\ddot{q}_{1} + l_{c3}^{2}m_{3}(\ddot{q}_{1} + \ddot{q}_{3}) + gl_{c3}m_{3}c_{13} + gl_{c1}m_{1}c_{1} - l_{c3}m_{3}\ddot{q}_{2}s_{3} - (l_{1} + q_{2})l_{c3}m_{3}\dot{q}_{3}^{2}s_{3} + l_{1}l_{c3}m_{3}(2\ddot{q}_{1} + \ddot{q}_{3})c_{3} + l_{c3}m_{3}q_{2}(2\ddot{q}_{1} + \ddot{q}_{3})c_{3} + 2l_{c3}m_{3}\dot{q}_{1}\dot{q}_{2}c_{3} - 2(l_{1} + q_{2})l_{c3}m_{3}\dot{q}_{1}\dot{q}_{3}s_{3}"),
    "u2": (45, r"u_{2} = -\left\{l_{1}m_{2}\dot{q}_{1}^{2} - (m_{2} + m_{3})\ddot{q}_{2} + l_{1}m_{3}\dot{q}_{1}^{2} + (m_{2} + m_{3})q_{2}\dot{q}_{1}^{2} - g(m_{2} + m_{3})s_{1} + l_{c3}m_{3}(\ddot{q}_{1} + \ddot{q}_{3})s_{3} + l_{c3}m_{3}(\dot{q}_{1}^{2} + \dot{q}_{3}^{2})c_{3} + 2l_{c3}m_{3}\dot{q}_{1}\dot{q}_{3}c_{3}\right\}"),
    "u3": (46, r"u_3 = I_{3,z}(\ddot{q}_1 + \ddot{q}_3) + l_{c3}m_3(l_{c3}(\ddot{q}_1 + \ddot{q}_3) + gc_{13} - s_3((-l_1 - q_2)\dot{q}_1^2 + \ddot{q}_2) + c_3(\ddot{q}_1(l_1 + q_2) + 2\dot{q}_1\dot{q}_2))"),
}


def keys() -> tuple[str, ...]:
    """Every formula key, in the seed's order."""
    return tuple(SEED)


def _entry(key: str) -> tuple[int | None, str]:
    try:
        return SEED[key]
    except KeyError:
        raise ValueError(f"unknown formula {key!r}; known: {', '.join(SEED)}") from None


def equation_number(key: str) -> int | None:
    """The seed's equation number of ``key`` (``None`` for the unnumbered a_c,2)."""
    return _entry(key)[0]


def tag(key: str) -> str:
    """The equation tag as shown beside a formula: ``"(5)"``, or ``""`` when unnumbered."""
    n = equation_number(key)
    return "" if n is None else f"({n})"


def latex(key: str) -> str:
    """The formula's LaTeX, as the seed prints it."""
    return _entry(key)[1]


def mathml(key: str) -> str:
    """The formula as a MathML ``<math>`` element (display block)."""
    _entry(key)
    return _generated.SEED_MATHML[key]
