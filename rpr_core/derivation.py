"""The symbolic derivation, for display, of any serial arm of 1-4 joints given by its DH table.

``derive(description)`` returns a ``Derivation``: D(q), the Christoffel symbols c_ijk, C(q, q̇),
P(q), g(q) = ∂P/∂q, τ = D q̈ + C q̇ + g (Spong, Hutchinson & Vidyasagar, *Robot Modeling and
Control*, sections 7.1-7.3), and the Newton-Euler recursion of each link (section 7.5, with the
seed's conventions: f_i is the force on link i by link i−1, τ_i the moment on link i about the
origin of frame i−1, both in frame i), as LaTeX, as MathML and as sympy ``srepr`` text, keyed by
entry (``"D"``, ``"d11"``, ``"c112"``, ``"C"``, ``"C12"``, ``"P"``, ``"g"``, ``"g1"``, ``"tau"``,
``"tau1"``, ``"ne_omega1"``, ``"ne_alpha1"``, ``"ne_a_c1"``, ``"ne_f1"``, ``"ne_tau1"``, ``"ne_u"``).

The description is the dict of the ``rpr_core.Arm`` contract (or anything with ``.to_dict()``):
joints with ``type``/``a``/``alpha``/``d``/``theta`` (A_i = Rot_z(θ) Trans_z(d) Trans_x(a)
Rot_x(α), the joint variable added to θ or d), links with ``mass``, ``com`` and ``inertia`` about
the COM, both in DH frame i, and ``gravity`` in frame 0. Every non-zero number becomes a named
symbol (a_i, d_i, m_i, r_{ci,x}, I_{i,zz}, g, ...), so that the formulas read like the book's;
``Derivation.values`` maps each name to its number. Zeros stay exact zeros; α and θ offsets that
are multiples of π/2 are exact, others are the symbols α_i, θ_i.

How it is fast and exact: every quantity is a polynomial in the parameters, the prismatic q, q̇,
q̈, and z_j = e^{iφ_j}, z_j⁻¹ of each revolute joint's angle φ_j (a Laurent polynomial, in
sympy's sparse polynomial ring over the Gaussian rationals). That form is canonical: products,
sums and ∂/∂q_j (z^k ↦ i k z^k) never need ``trigsimp``, a zero is a zero, and the result reads
as a sum of cos(k·φ) and sin(k·φ), printed with the book's short names (s_1, c_{12}). Velocities
and accelerations run in the link frames, where they stay short.

The derivation takes seconds, so it is cached on disk (``RPR_LAB_CACHE`` or
``~/.cache/rpr-lab/derivations/``), keyed by the sha256 of the description's canonical JSON, and
``derive_in_background`` runs it on a small shared pool. A cached arm opens without sympy. sympy
is imported only inside this module's functions: ``import rpr_core`` does not import it, and
nothing imports this module at import time.

Examples
--------
>>> rr = {"joints": [{"type": "R", "a": 1.0, "alpha": 0.0, "d": 0.0, "theta": 0.0}] * 2,
...       "links": [{"mass": 1.0, "com": [-0.5, 0, 0],
...                  "inertia": [[0, 0, 0], [0, 0, 0], [0, 0, 0.1]]}] * 2,
...       "gravity": [0, -9.81, 0]}
>>> d = derive(rr, cache=False)
>>> d.latex["d22"]
'd_{22} = I_{2,zz} + m_{2} \\\\left(a_{2} + r_{c2,x}\\\\right)^{2}'
"""

from __future__ import annotations

import ast
import concurrent.futures
import functools
import hashlib
import json
import math
import os
import tempfile
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rpr_core._excerpt import excerpt

__all__ = ["FORMAT", "Derivation", "cache_dir", "derive", "derive_in_background",
           "description_key", "normalize"]

FORMAT = 1  # the cache file's layout and the derivation's conventions; bump on any change
MAX_JOINTS = 4
_AXES = ("x", "y", "z")
_HALF_PI = math.pi / 2


# ----------------------------------------------------------------------------------------------
# The description, lightly checked (rpr_core.Arm validates fully)

def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a number (got {excerpt(value)})")
    f = float(value)
    if not math.isfinite(f):
        raise ValueError(f"{where} must be finite (got {excerpt(value)})")
    return f


def _vector(where: str, value: Any) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{where} must be a list of 3 numbers (got {excerpt(value)})")
    return [_number(f"{where}[{k}]", v) for k, v in enumerate(value)]


def _field(where: str, row: Mapping[str, Any], name: str) -> Any:
    if name not in row:
        raise ValueError(f"{where}.{name} is missing")
    return row[name]


def _joint(i: int, row: Any) -> dict[str, Any]:
    where = f"joints[{i}]"
    if not isinstance(row, Mapping):
        raise ValueError(f"{where} must be an object (got {excerpt(row)})")
    kind = _field(where, row, "type")
    if kind not in ("R", "P"):
        raise ValueError(f"{where}.type must be 'R' or 'P' (got {excerpt(kind)})")
    out: dict[str, Any] = {"type": kind}
    for name in ("a", "alpha", "d", "theta"):
        out[name] = _number(f"{where}.{name}", _field(where, row, name))
    return out


def _link(i: int, row: Any) -> dict[str, Any]:
    where = f"links[{i}]"
    if not isinstance(row, Mapping):
        raise ValueError(f"{where} must be an object (got {excerpt(row)})")
    mass = _number(f"{where}.mass", _field(where, row, "mass"))
    if mass <= 0.0:
        raise ValueError(f"{where}.mass must be > 0 (got {excerpt(mass)})")
    com = _vector(f"{where}.com", _field(where, row, "com"))
    rows = _field(where, row, "inertia")
    if not isinstance(rows, (list, tuple)) or len(rows) != 3:
        raise ValueError(f"{where}.inertia must be a 3x3 list of numbers (got {excerpt(rows)})")
    inertia = [_vector(f"{where}.inertia[{r}]", v) for r, v in enumerate(rows)]
    for r in range(3):
        for c in range(r):
            if inertia[r][c] != inertia[c][r]:
                raise ValueError(f"{where}.inertia must be symmetric (got {excerpt(rows)})")
    return {"mass": mass, "com": com, "inertia": inertia}


def normalize(description: Any) -> dict[str, Any]:
    """The dynamics part of a description as plain floats: ``joints``, ``links``, ``gravity``.

    Parameters
    ----------
    description : dict or object with ``to_dict()``
        The ``rpr_core.Arm`` format; ``name``, ``limits`` and ``source`` play no part here.

    Raises
    ------
    ValueError
        Naming the field, for the checks this module needs (types, counts, finite numbers,
        positive masses, symmetric inertias); ``rpr_core.Arm`` does the full validation.
    """
    data = description.to_dict() if hasattr(description, "to_dict") else description
    if not isinstance(data, Mapping):
        raise ValueError(f"description must be an object (got {excerpt(data)})")
    joints, links = data.get("joints"), data.get("links")
    if not isinstance(joints, (list, tuple)) or not 1 <= len(joints) <= MAX_JOINTS:
        raise ValueError(f"joints must be a list of 1 to {MAX_JOINTS} joints "
                         f"(got {excerpt(joints)})")
    if not isinstance(links, (list, tuple)) or len(links) != len(joints):
        raise ValueError(f"links must be a list of {len(joints)} links, one per joint "
                         f"(got {excerpt(links)})")
    gravity = _vector("gravity", data.get("gravity", (0.0, -9.81, 0.0)))
    return {"joints": [_joint(i, j) for i, j in enumerate(joints)],
            "links": [_link(i, k) for i, k in enumerate(links)],
            "gravity": gravity}


def description_key(description: Any) -> str:
    """sha256 hex of the canonical JSON of ``normalize(description)``: the cache key."""
    text = json.dumps(normalize(description), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


# ----------------------------------------------------------------------------------------------
# Symbols: one name per non-zero number of the description

def _right_angle(x: float) -> int | None:
    """``k`` when ``x`` = k·π/2 (to round-off), else ``None``."""
    k = round(x / _HALF_PI)
    return k % 4 if abs(x - k * _HALF_PI) <= 1e-12 * max(1.0, abs(x)) else None


@dataclass
class _Table:
    """The arm in symbols: sympy expressions (a symbol or an exact 0) and their values."""

    types: str
    q: list[Any]
    qd: list[Any]
    qdd: list[Any]
    a: list[Any]
    d: list[Any]
    alpha: list[Any]  # an int k (α = kπ/2) or the symbol α_i
    theta: list[Any]  # an int k (θ = kπ/2) or the symbol θ_i
    m: list[Any]
    com: list[list[Any]]
    inertia: list[list[list[Any]]]
    gravity: list[Any]
    values: dict[str, float] = field(default_factory=dict)

    def named(self, name: str, value: float, **assumptions: bool) -> Any:
        """The symbol ``name`` standing for ``value``, or exact 0 for 0."""
        import sympy as sp

        if value == 0.0:
            return sp.Integer(0)
        self.values[name] = value
        return sp.Symbol(name, real=True, **assumptions)


def _table(spec: dict[str, Any]) -> _Table:
    import sympy as sp

    n = len(spec["joints"])
    t = _Table(types="".join(j["type"] for j in spec["joints"]),
               q=[sp.Symbol(f"q_{i}", real=True) for i in range(1, n + 1)],
               qd=[sp.Symbol(f"qdot_{i}", real=True) for i in range(1, n + 1)],
               qdd=[sp.Symbol(f"qddot_{i}", real=True) for i in range(1, n + 1)],
               a=[], d=[], alpha=[], theta=[], m=[], com=[], inertia=[], gravity=[])
    for i, (j, link) in enumerate(zip(spec["joints"], spec["links"]), 1):
        t.a.append(t.named(f"a_{i}", j["a"]))
        t.d.append(t.named(f"d_{i}", j["d"]))
        for name, angles in (("alpha", t.alpha), ("theta", t.theta)):
            k = _right_angle(j[name])
            angles.append(k if k is not None else t.named(f"{name}_{i}", j[name]))
        t.m.append(t.named(f"m_{i}", link["mass"], positive=True))
        t.com.append([t.named(f"r_{{c{i},{x}}}", v) for x, v in zip(_AXES, link["com"])])
        rows = [[t.named(f"I_{{{i},{_AXES[min(r, c)]}{_AXES[max(r, c)]}}}", link["inertia"][r][c])
                 for c in range(3)] for r in range(3)]
        t.inertia.append(rows)
    t.gravity = _gravity(t, spec["gravity"])
    return t


def _gravity(t: _Table, g: list[float]) -> list[Any]:
    """g·(unit axis) when gravity is along an axis (g > 0 its magnitude), else g_x, g_y, g_z."""
    import sympy as sp

    nonzero = [k for k in range(3) if g[k] != 0.0]
    if len(nonzero) == 1:
        k = nonzero[0]
        s = t.named("g", abs(g[k]), positive=True)
        return [sp.sign(g[k]) * s if c == k else sp.Integer(0) for c in range(3)]
    return [t.named(f"g_{x}", v) for x, v in zip(_AXES, g)]


# ----------------------------------------------------------------------------------------------
# The algebra: Laurent polynomials in z_j = exp(i φ_j) over the Gaussian rationals

class _Algebra:
    """Sparse polynomials (``sympy.polys.rings``) whose revolute angles are z_j, w_j = 1/z_j.

    A constant angle given as a number that is not a multiple of π/2 (a symbolic α_i, or θ_i of a
    prismatic joint) is a pair of generators (cos, sin) reduced with sin² = 1 − cos².
    """

    def __init__(self, t: _Table) -> None:
        import sympy as sp
        from sympy.polys.domains import QQ_I
        from sympy.polys.rings import ring

        self.t = t
        gens: list[Any] = []
        self.angle: dict[int, tuple[int, int, Any]] = {}  # joint -> (z, w, φ as sympy)
        self.const: dict[Any, tuple[int, int]] = {}  # symbol -> (cos, sin) generators
        for i, kind in enumerate(t.types):
            if kind == "R":
                phi = t.q[i] + (t.theta[i] if not isinstance(t.theta[i], int) else 0)
                self.angle[i] = (len(gens), len(gens) + 1, phi)
                gens += [sp.Dummy(f"z{i}"), sp.Dummy(f"w{i}")]
        consts = [x for x in t.alpha if not isinstance(x, int)]
        consts += [x for x, k in zip(t.theta, t.types) if k == "P" and not isinstance(x, int)]
        for x in consts:
            self.const[x] = (len(gens), len(gens) + 1)
            gens += [sp.cos(x), sp.sin(x)]
        plain = [t.q[i] for i, k in enumerate(t.types) if k == "P"] + t.qd + t.qdd
        params = sorted(set().union(*(sp.sympify(e).free_symbols for e in self._all_params()))
                        - set(t.q), key=str)
        gens += plain + params
        self.R, *self.gens = ring(gens, QQ_I)
        self.symbols = gens
        self.index = {g: k for k, g in enumerate(gens)}
        self.I = QQ_I(0, 1)
        self.half = QQ_I.from_sympy(sp.Rational(1, 2))
        self.domain = QQ_I

    def _all_params(self) -> list[Any]:
        t = self.t
        flat = t.a + t.d + t.m + t.gravity + [x for row in t.com for x in row]
        return flat + [x for m in t.inertia for row in m for x in row]

    def of(self, expr: Any) -> Any:
        """A sympy polynomial in the generators (a symbol, 0, ±g) as a ring element."""
        return self.R.from_expr(expr) if expr != 0 else self.R.zero

    def unit(self, k: int) -> Any:
        """e^{ikπ/2} as a Gaussian integer."""
        return (self.domain.one, self.I, -self.domain.one, -self.I)[k % 4]

    def cos_sin_const(self, x: Any) -> tuple[Any, Any]:
        """cos x, sin x of a constant angle (an int k for kπ/2, or a symbol)."""
        if isinstance(x, int):
            return (self.R(((1, 0, -1, 0)[x % 4])), self.R(((0, 1, 0, -1)[x % 4])))
        c, s = self.const[x]
        return self.gens[c], self.gens[s]

    def cos_sin_joint(self, i: int) -> tuple[Any, Any]:
        """cos φ_i, sin φ_i of revolute joint i: (e z + ē w)/2 and (e z − ē w)/(2i)."""
        zi, wi, _ = self.angle[i]
        theta = self.t.theta[i]
        e = self.unit(theta) if isinstance(theta, int) else self.domain.one
        ez, ew = self.gens[zi] * e, self.gens[wi] * e.new(e.x, -e.y)
        return (ez + ew) * self.half, (ez - ew) * (-self.I * self.half)

    def reduce(self, p: Any) -> Any:
        """The canonical form: z w = 1, and sin² = 1 − cos² of each constant angle."""
        pairs = [(z, w) for z, w, _ in self.angle.values()]
        out: dict[tuple[int, ...], Any] = {}
        stack = list(p.items())
        while stack:
            monom, coeff = stack.pop()
            m = list(monom)
            for z, w in pairs:
                low = min(m[z], m[w])
                m[z] -= low
                m[w] -= low
            for c, s in self.const.values():
                if m[s] >= 2:
                    m[s] -= 2
                    stack.append((tuple(m), coeff))
                    m[c] += 2
                    stack.append((tuple(m), -coeff))
                    break
            else:
                key = tuple(m)
                out[key] = out.get(key, self.domain.zero) + coeff
        return self.R({k: v for k, v in out.items() if v})

    def dq(self, p: Any, i: int) -> Any:
        """∂p/∂q_i: i(a − b) on z^a w^b for a revolute joint, the ordinary derivative else."""
        if i not in self.angle:
            return p.diff(self.gens[self.index[self.t.q[i]]])
        z, w, _ = self.angle[i]
        out = {m: c * self.I * (m[z] - m[w]) for m, c in p.items() if m[z] != m[w]}
        return self.R(out)

    def to_sympy(self, p: Any) -> Any:
        """The canonical sympy form: a sum of (rest monomial) · cos(k·φ) or sin(k·φ)."""
        import sympy as sp

        zs = [(z, w) for z, w, _ in self.angle.values()]
        phis = [phi for _, _, phi in self.angle.values()]
        skip = {k for pair in zs for k in pair}
        acc: dict[tuple[Any, ...], list[Any]] = {}
        for monom, coeff in p.items():
            k = [monom[z] - monom[w] for z, w in zs]
            flip = next((x < 0 for x in k if x != 0), False)
            kk = tuple(-x for x in k) if flip else tuple(k)
            rest = tuple(e for j, e in enumerate(monom) if j not in skip)
            pair = acc.setdefault((kk, rest), [self.domain.zero, self.domain.zero])
            pair[1 if flip else 0] += coeff
        rest_syms = [g for j, g in enumerate(self.symbols) if j not in skip]
        terms = []
        for (kk, rest), (a, b) in acc.items():
            mono = sp.Mul(*[s**e for s, e in zip(rest_syms, rest) if e])
            if not any(kk):
                terms.append(_rational(a) * mono)
                continue
            arg = sp.Add(*[x * phi for x, phi in zip(kk, phis)])
            cos_c, sin_c = a + b, (a - b) * self.I
            terms.append(mono * (_rational(cos_c) * sp.cos(arg) + _rational(sin_c) * sp.sin(arg)))
        return sp.Add(*terms)


def _rational(c: Any) -> Any:
    """A Gaussian rational that must be real, as a sympy Rational."""
    import sympy as sp

    if c.y != 0:
        raise AssertionError(f"an imaginary part survived the derivation: {c}")
    return sp.Rational(int(c.x.numerator), int(c.x.denominator))


# ----------------------------------------------------------------------------------------------
# Vectors of ring elements (3-tuples), every product reduced

Vec = tuple[Any, Any, Any]


def _add(*vs: Vec) -> Vec:
    return (sum((v[0] for v in vs[1:]), vs[0][0]), sum((v[1] for v in vs[1:]), vs[0][1]),
            sum((v[2] for v in vs[1:]), vs[0][2]))


def _scale(alg: _Algebra, a: Any, v: Vec) -> Vec:
    return (alg.reduce(a * v[0]), alg.reduce(a * v[1]), alg.reduce(a * v[2]))


def _cross(alg: _Algebra, a: Vec, b: Vec) -> Vec:
    r = alg.reduce
    return (r(a[1] * b[2] - a[2] * b[1]), r(a[2] * b[0] - a[0] * b[2]),
            r(a[0] * b[1] - a[1] * b[0]))


def _dot(alg: _Algebra, a: Vec, b: Vec) -> Any:
    return alg.reduce(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _mat_vec(alg: _Algebra, M: list[list[Any]], v: Vec) -> Vec:
    return (_dot(alg, tuple(M[0]), v), _dot(alg, tuple(M[1]), v),  # type: ignore[arg-type]
            _dot(alg, tuple(M[2]), v))  # type: ignore[arg-type]


def _mat_t_vec(alg: _Algebra, M: list[list[Any]], v: Vec) -> Vec:
    cols = [(M[0][c], M[1][c], M[2][c]) for c in range(3)]
    return (_dot(alg, cols[0], v), _dot(alg, cols[1], v), _dot(alg, cols[2], v))


@dataclass
class _Links:
    """Per joint, in ring elements: R_i^{i−1}, b_i = z_{i−1} in frame i, r_{i,e}, r_{i,c}, I_i."""

    R: list[list[list[Any]]]
    b: list[Vec]
    r_e: list[Vec]
    r_c: list[Vec]
    m: list[Any]
    inertia: list[list[list[Any]]]
    qd: list[Any]
    qdd: list[Any]
    gravity: Vec


def _links(alg: _Algebra) -> _Links:
    """R_i^{i−1} = Rot_z(φ) Rot_x(α); origin i from origin i−1 in frame i is (a, d sα, d cα)."""
    t, o = alg.t, alg.of
    out = _Links(R=[], b=[], r_e=[], r_c=[], m=[o(x) for x in t.m],
                 inertia=[[[o(x) for x in row] for row in m] for m in t.inertia],
                 qd=[o(x) for x in t.qd], qdd=[o(x) for x in t.qdd],
                 gravity=(o(t.gravity[0]), o(t.gravity[1]), o(t.gravity[2])))
    for i, kind in enumerate(t.types):
        ca, sa = alg.cos_sin_const(t.alpha[i])
        ct, st = alg.cos_sin_joint(i) if kind == "R" else alg.cos_sin_const(t.theta[i])
        d = o(t.d[i]) + (o(t.q[i]) if kind == "P" else 0)
        r = alg.reduce
        out.R.append([[ct, r(-st * ca), r(st * sa)], [st, r(ct * ca), r(-ct * sa)],
                      [alg.R.zero, sa, ca]])
        out.b.append((alg.R.zero, sa, ca))
        r_e = (o(t.a[i]), r(d * sa), r(d * ca))
        out.r_e.append(r_e)
        out.r_c.append(_add(r_e, tuple(o(x) for x in t.com[i])))  # type: ignore[arg-type]
    return out


# ----------------------------------------------------------------------------------------------
# Euler-Lagrange: D from the link-frame Jacobians, c_ijk, C, P, g, τ

def _jacobians(alg: _Algebra, L: _Links) -> list[tuple[Vec, Vec]]:
    """Per link, ω_i and v_ci in frame i, linear in q̇ (their q̇_j coefficients are J_ω, J_v)."""
    zero = (alg.R.zero,) * 3
    w, v = zero, zero  # ω_{i−1} and the velocity of origin i−1, in frame i−1
    out = []
    for i, kind in enumerate(alg.t.types):
        R = L.R[i]
        w, v = _mat_t_vec(alg, R, w), _mat_t_vec(alg, R, v)  # type: ignore[assignment]
        if kind == "R":
            w = _add(w, _scale(alg, L.qd[i], L.b[i]))
            slide = zero
        else:
            slide = _scale(alg, L.qd[i], L.b[i])
        v_c = _add(v, slide, _cross(alg, w, L.r_c[i]))
        v = _add(v, slide, _cross(alg, w, L.r_e[i]))
        out.append((w, v_c))
    return out


def _inertia_matrix(alg: _Algebra, L: _Links) -> list[list[Any]]:
    """D = Σ m_i J_viᵀ J_vi + J_ωiᵀ I_i J_ωi, Spong eq. (7.81), with the Jacobians in frame i."""
    n = len(alg.t.types)
    qd = [alg.gens[alg.index[x]] for x in alg.t.qd]
    D = [[alg.R.zero] * n for _ in range(n)]
    for i, (w, v_c) in enumerate(_jacobians(alg, L)):
        Jw = [tuple(c.diff(qd[j]) for c in w) for j in range(n)]
        Jv = [tuple(c.diff(qd[j]) for c in v_c) for j in range(n)]
        IJw = [_mat_vec(alg, L.inertia[i], Jw[j]) for j in range(n)]  # type: ignore[arg-type]
        for j in range(n):
            for k in range(j, n):
                e = L.m[i] * _dot(alg, Jv[j], Jv[k]) + _dot(alg, Jw[j], IJw[k])  # type: ignore[arg-type]
                D[j][k] = alg.reduce(D[j][k] + e)
                D[k][j] = D[j][k]
    return D


def _potential(alg: _Algebra, L: _Links) -> Any:
    """P = −Σ m_i gᵀ p_ci with p_ci in frame 0 (Spong eq. 7.83 for any gravity direction)."""
    eye = [[alg.R.one if r == c else alg.R.zero for c in range(3)] for r in range(3)]
    R0, o = eye, (alg.R.zero,) * 3
    P = alg.R.zero
    for i in range(len(alg.t.types)):
        p = _mat_vec(alg, L.R[i], L.r_e[i])  # origin i from origin i−1, in frame i−1
        o = _add(o, _mat_vec(alg, R0, p))
        R0 = [[alg.reduce(sum((R0[r][k] * L.R[i][k][c] for k in range(3)), alg.R.zero))
               for c in range(3)] for r in range(3)]
        com = tuple(a - b for a, b in zip(L.r_c[i], L.r_e[i]))
        p_c = _add(o, _mat_vec(alg, R0, com))  # type: ignore[arg-type]
        P = P - L.m[i] * _dot(alg, L.gravity, p_c)
    return alg.reduce(P)


def _lagrange(alg: _Algebra, L: _Links) -> dict[str, Any]:
    """D, c_ijk (Spong eq. 7.94), C_kj = Σ_i c_ijk q̇_i, P, g = ∂P/∂q, τ = D q̈ + C q̇ + g."""
    n = len(alg.t.types)
    D = _inertia_matrix(alg, L)
    dD = [[[alg.dq(D[a][b], i) for i in range(n)] for b in range(n)] for a in range(n)]
    c = [[[alg.reduce((dD[k][j][i] + dD[k][i][j] - dD[i][j][k]) * alg.half)
           for k in range(n)] for j in range(n)] for i in range(n)]
    C = [[alg.reduce(sum((c[i][j][k] * L.qd[i] for i in range(n)), alg.R.zero))
          for j in range(n)] for k in range(n)]
    P = _potential(alg, L)
    g = [alg.dq(P, i) for i in range(n)]
    tau = [alg.reduce(sum((D[k][j] * L.qdd[j] + C[k][j] * L.qd[j] for j in range(n)), g[k]))
           for k in range(n)]
    return {"D": D, "c": c, "C": C, "P": P, "g": g, "tau": tau}


# ----------------------------------------------------------------------------------------------
# Newton-Euler, in each link's frame (Spong section 7.5; the seed's eqs. 27-46)

def _forward(alg: _Algebra, L: _Links) -> list[dict[str, Vec]]:
    """ω_i, α_i, a_c,i, a_e,i and g_i in frame i, from the base out."""
    zero = (alg.R.zero,) * 3
    w, dw, ae, gv = zero, zero, zero, L.gravity
    out = []
    for i, kind in enumerate(alg.t.types):
        R, b = L.R[i], L.b[i]
        w, dw = _mat_t_vec(alg, R, w), _mat_t_vec(alg, R, dw)
        ae, gv = _mat_t_vec(alg, R, ae), _mat_t_vec(alg, R, gv)
        if kind == "R":
            w = _add(w, _scale(alg, L.qd[i], b))
            dw = _add(dw, _scale(alg, L.qdd[i], b), _scale(alg, L.qd[i], _cross(alg, w, b)))
            slide = zero
        else:  # the joint slides along b: d̈ b and the Coriolis term 2 ω × ḋ b
            slide = _add(_scale(alg, L.qdd[i], b), _scale(alg, 2 * L.qd[i], _cross(alg, w, b)))

        def at(r: Vec) -> Vec:
            return _add(ae, slide, _cross(alg, dw, r), _cross(alg, w, _cross(alg, w, r)))

        ac, ae = at(L.r_c[i]), at(L.r_e[i])
        out.append({"omega": w, "alpha": dw, "a_c": ac, "g": gv})
    return out


def _newton_euler(alg: _Algebra, L: _Links) -> dict[str, Any]:
    """Backward: f_i = R f_{i+1} + m_i (a_c,i − g_i); τ_i = R τ_{i+1} − f_i × r_{i,ci}
    + (R f_{i+1}) × r_{i+1,ci} + I_i α_i + ω_i × (I_i ω_i); u_i = τ_iᵀ b_i or f_iᵀ b_i."""
    n = len(alg.t.types)
    fwd = _forward(alg, L)
    zero = (alg.R.zero,) * 3
    f: list[Vec] = [zero] * n
    tau: list[Vec] = [zero] * n
    f_next, tau_next = zero, zero
    for i in reversed(range(n)):
        R_next = L.R[i + 1] if i + 1 < n else None
        f_in = _mat_vec(alg, R_next, f_next) if R_next else zero
        t_in = _mat_vec(alg, R_next, tau_next) if R_next else zero
        k = fwd[i]
        f[i] = _add(f_in, _scale(alg, L.m[i], _add(k["a_c"], _scale(alg, -alg.R.one, k["g"]))))
        r_next_c = tuple(alg.reduce(a - b) for a, b in zip(L.r_c[i], L.r_e[i]))
        Iw = _mat_vec(alg, L.inertia[i], k["omega"])
        Idw = _mat_vec(alg, L.inertia[i], k["alpha"])
        tau[i] = _add(t_in, _cross(alg, L.r_c[i], f[i]),
                      _cross(alg, f_in, r_next_c), Idw,  # type: ignore[arg-type]
                      _cross(alg, k["omega"], Iw))
        f_next, tau_next = f[i], tau[i]
    u = [_dot(alg, tau[i] if kind == "R" else f[i], L.b[i])
         for i, kind in enumerate(alg.t.types)]
    return {"omega": [k["omega"] for k in fwd], "alpha": [k["alpha"] for k in fwd],
            "a_c": [k["a_c"] for k in fwd], "f": f, "tau": tau, "u": u}


# ----------------------------------------------------------------------------------------------
# From the ring to sympy, and to text

def _entries(alg: _Algebra, lg: dict[str, Any], ne: dict[str, Any]) -> dict[str, Any]:
    """Every entry as canonical sympy (a scalar or a column/square ``ImmutableMatrix``), in the
    order a page shows them."""
    import sympy as sp

    n = len(alg.t.types)
    s = alg.to_sympy
    out: dict[str, Any] = {}
    D = [[s(lg["D"][j][k]) for k in range(n)] for j in range(n)]
    out["D"] = sp.ImmutableMatrix(D)
    out.update({f"d{j + 1}{k + 1}": D[j][k] for j in range(n) for k in range(j, n)})
    out.update({f"c{i + 1}{j + 1}{k + 1}": s(lg["c"][i][j][k])
                for i in range(n) for j in range(n) for k in range(n)})
    C = [[s(lg["C"][k][j]) for j in range(n)] for k in range(n)]
    out["C"] = sp.ImmutableMatrix(C)
    out.update({f"C{k + 1}{j + 1}": C[k][j] for k in range(n) for j in range(n)})
    out["P"] = s(lg["P"])
    for name in ("g", "tau"):
        col = [s(x) for x in lg[name]]
        out[name] = sp.ImmutableMatrix(col)
        out.update({f"{name}{i + 1}": col[i] for i in range(n)})
    for i in range(n):
        for name in ("omega", "alpha", "a_c", "f", "tau"):
            out[f"ne_{name}{i + 1}"] = sp.ImmutableMatrix([s(x) for x in ne[name][i]])
    out["ne_u"] = sp.ImmutableMatrix([s(x) for x in ne["u"]])
    return out


def _label(key: str, n: int) -> str:
    """The left-hand side of entry ``key``, as the book writes it."""
    fixed = {"D": "D(q)", "C": r"C(q, \dot{q})", "P": "P(q)", "g": "g(q)", "tau": r"\tau",
             "ne_u": "u"}
    if key in fixed:
        return fixed[key]
    ne = {"ne_omega": r"\omega_{%s}", "ne_alpha": r"\alpha_{%s}", "ne_a_c": "a_{c,%s}",
          "ne_f": "f_{%s}", "ne_tau": r"\tau_{%s}"}
    for prefix, form in ne.items():
        if key.startswith(prefix) and key[len(prefix):].isdigit():
            return form % key[len(prefix):]
    head, idx = key.rstrip("0123456789"), key[len(key.rstrip("0123456789")):]
    if head == "d" and idx[0] != idx[1]:
        return f"d_{{{idx}}} = d_{{{idx[::-1]}}}"
    return {"d": "d", "c": "c", "C": "C", "g": "g", "tau": r"\tau"}[head] + f"_{{{idx}}}"


def _short_trig_printer() -> Any:
    """sympy's LaTeX printer with the book's short names: sin q_1 → s_{1}, cos(q_1+q_2) → c_{12}."""
    from sympy.printing.latex import LatexPrinter

    class Printer(LatexPrinter):  # type: ignore[misc]
        def _short(self, expr: Any, letter: str, exp: str | None) -> str:
            parts = expr.args[0].as_coefficients_dict()
            names = {str(s): c for s, c in parts.items()}
            if all(n.startswith("q_") and n[2:].isdigit() and c in (1, -1)
                   for n, c in names.items()):
                plus = "".join(sorted(n[2:] for n, c in names.items() if c == 1))
                minus = "".join(sorted(n[2:] for n, c in names.items() if c == -1))
                text = f"{letter}_{{{plus}{'-' + minus if minus else ''}}}"
            else:
                text = rf"\{type(expr).__name__}{{\left({self._print(expr.args[0])} \right)}}"
                if exp is not None:  # \sin^{2}{\left(x \right)}, as sympy writes it
                    return text.replace("{", f"^{{{exp}}}{{", 1)
            return text if exp is None else f"{text}^{{{exp}}}"

        def _print_sin(self, expr: Any, exp: str | None = None) -> str:
            return self._short(expr, "s", exp)

        def _print_cos(self, expr: Any, exp: str | None = None) -> str:
            return self._short(expr, "c", exp)

    return Printer()


_FACTOR_TERMS = 8


def _pretty(expr: Any, masses: set[Any]) -> Any:
    """A display form of a canonical sum: grouped by mass, then by trig term, each coefficient
    factored (m_2 (a_2 + r_{c2,x})² rather than its six expanded terms)."""
    import sympy as sp

    groups: dict[tuple[Any, Any], list[Any]] = {}
    for term in sp.Add.make_args(expr):
        factors = sp.Mul.make_args(term)
        mass = next((f for f in factors if f in masses), sp.Integer(1))
        trig = sp.Mul(*[f for f in factors if _moves(f)])
        rest = term / (mass * trig)
        groups.setdefault((mass, trig), []).append(rest)
    by_mass: dict[Any, list[Any]] = {}
    for (mass, trig), rests in groups.items():
        coeff = sp.Add(*rests)
        # factoring is what costs here; past 8 terms a factor is rare and slow to find
        coeff = sp.factor(coeff) if len(rests) <= _FACTOR_TERMS else coeff
        by_mass.setdefault(mass, []).append(coeff * trig)
    return sp.Add(*[m * sp.Add(*parts) for m, parts in by_mass.items()])


def _moves(factor: Any) -> bool:
    """True for a sin or cos of a joint angle (not of a constant α_i)."""
    import sympy as sp

    return isinstance(factor, (sp.sin, sp.cos)) and any(
        str(x).startswith("q_") for x in factor.free_symbols)


def _latex(key: str, expr: Any, n: int, text: Callable[[Any], str]) -> str:
    """``label = expression``; a matrix as ``bmatrix`` (what ``latex2mathml`` reads)."""
    if getattr(expr, "is_Matrix", False):
        rows = [" & ".join(text(expr[r, c]) for c in range(expr.cols)) for r in range(expr.rows)]
        body = r"\begin{bmatrix} " + r" \\ ".join(rows) + r" \end{bmatrix}"
    else:
        body = text(expr)
    return f"{_label(key, n)} = {body}"


def _mathml(tex: str) -> str:
    import latex2mathml.converter

    return str(latex2mathml.converter.convert(tex, display="block"))


def _derive(spec: dict[str, Any], key: str) -> Derivation:
    """The whole derivation of ``spec`` (no cache)."""
    import sympy as sp

    t = _table(spec)
    alg = _Algebra(t)
    L = _links(alg)
    entries = _entries(alg, _lagrange(alg, L), _newton_euler(alg, L))
    printer = _short_trig_printer()
    masses = {m for m in t.m if m != 0}

    @functools.lru_cache(maxsize=None)
    def text(e: Any) -> str:  # D's entries are also d_ij, τ's are τ_i, ...
        return str(printer.doprint(_pretty(e, masses)))

    latex = {k: _latex(k, e, len(t.types), text) for k, e in entries.items()}
    return Derivation(key=key, description=spec, types=t.types, values=dict(t.values),
                      latex=latex, mathml={k: _mathml(v) for k, v in latex.items()},
                      srepr={k: sp.srepr(e) for k, e in entries.items()}, exprs=entries)


# ----------------------------------------------------------------------------------------------
# Reading srepr text back without executing it

_SREPR_NAMES = ("Symbol", "Integer", "Rational", "Add", "Mul", "Pow", "sin", "cos",
                "ImmutableDenseMatrix")
_SYMBOL_FLAGS = {"real", "positive"}


def _parse_srepr(text: str) -> Any:
    """The sympy object of ``sp.srepr`` text, built from its syntax tree (never ``eval``).

    Only the constructors this module writes are accepted, with literal arguments; anything
    else raises ``ValueError``.
    """
    import sympy as sp

    makers = {name: getattr(sp, name) for name in _SREPR_NAMES}

    def build(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, str)):
            return node.value
        if (isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub)
                and isinstance(node.operand, ast.Constant) and type(node.operand.value) is int):
            return -node.operand.value
        if isinstance(node, ast.List):
            return [build(e) for e in node.elts]
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in makers:
            args = [build(a) for a in node.args]
            flags = {}
            for kw in node.keywords:
                if kw.arg not in _SYMBOL_FLAGS or not isinstance(kw.value, ast.Constant) \
                        or kw.value.value is not True or node.func.id != "Symbol":
                    raise ValueError("unexpected keyword in srepr text")
                flags[kw.arg] = True
            if node.func.id == "Symbol" and not (len(args) == 1 and isinstance(args[0], str)):
                raise ValueError("a Symbol takes one name")
            return makers[node.func.id](*args, **flags)
        raise ValueError(f"unexpected {type(node).__name__} in srepr text")

    try:
        return build(ast.parse(text, mode="eval").body)
    except (SyntaxError, TypeError, AttributeError, ArithmeticError, RecursionError,
            MemoryError) as e:
        raise ValueError(f"unreadable srepr text: {e}") from None


# ----------------------------------------------------------------------------------------------
# The result

@dataclass(frozen=True, eq=False)
class Derivation:
    """One arm's derivation, ready to show: LaTeX, MathML and sympy ``srepr`` per entry key.

    Attributes
    ----------
    key : str
        ``description_key`` of the description (the cache key).
    description : dict
        ``normalize(description)``.
    types : str
        Joint types, e.g. ``"RPR"``.
    values : Mapping[str, float]
        Symbol name -> number, for every named parameter (``"a_1"``, ``"m_2"``, ``"g"``...).
    latex, mathml, srepr : Mapping[str, str]
        Per entry key, in display order: ``"D"``, ``"d11"``, ``"d12"``... (i <= j), ``"c111"``...
        (every c_ijk, eq. 7.94), ``"C"``, ``"C11"``... (C_kj), ``"P"``, ``"g"``, ``"g1"``...,
        ``"tau"``, ``"tau1"``..., then per link i the Newton-Euler vectors in frame i
        ``"ne_omega{i}"``, ``"ne_alpha{i}"``, ``"ne_a_c{i}"``, ``"ne_f{i}"``, ``"ne_tau{i}"``,
        and ``"ne_u"`` (the joint efforts, equal to τ). Matrices and vectors are
        ``ImmutableMatrix`` (vectors n×1 or 3×1).
    from_cache : bool
        True when read from the disk cache.
    """

    key: str
    description: Mapping[str, Any]
    types: str
    values: Mapping[str, float]
    latex: Mapping[str, str]
    mathml: Mapping[str, str]
    srepr: Mapping[str, str]
    from_cache: bool = False
    exprs: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for name in ("values", "latex", "mathml", "srepr"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.types)

    def keys(self) -> tuple[str, ...]:
        """Every entry key, in display order."""
        return tuple(self.latex)

    def expr(self, key: str) -> Any:
        """Entry ``key`` as a sympy object (imports sympy; parsed once from ``srepr``)."""
        if key not in self.srepr:
            raise ValueError(f"unknown entry {excerpt(key)}; known: {', '.join(self.srepr)}")
        if key not in self.exprs:
            try:
                self.exprs[key] = _parse_srepr(self.srepr[key])
            except ValueError:  # a damaged cache file: derive again
                self.exprs.update(_derive(dict(self.description), self.key).exprs)
        return self.exprs[key]

    def function(self, key: str) -> Callable[..., Any]:
        """Entry ``key`` as a numpy function ``f(q, qd, qdd)`` of three shape-(n,) arrays,
        with the parameters' ``values`` substituted."""
        import sympy as sp

        expr = self.expr(key)
        values = {s: self.values[s.name] for s in expr.free_symbols if s.name in self.values}
        expr = expr.xreplace(values)
        n = self.n
        syms = [[sp.Symbol(f"{p}_{i}", real=True) for i in range(1, n + 1)]
                for p in ("q", "qdot", "qddot")]
        return sp.lambdify(syms, expr, modules="numpy")  # type: ignore[no-any-return]


# ----------------------------------------------------------------------------------------------
# The disk cache: one JSON file per description, written atomically, never executed

def cache_dir() -> Path:
    """``$RPR_LAB_CACHE`` if set, else ``~/.cache/rpr-lab/derivations``."""
    env = os.environ.get("RPR_LAB_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "rpr-lab" / "derivations"


def _cache_path(key: str) -> Path:
    return cache_dir() / f"{key}.v{FORMAT}.json"


def _strings(value: Any) -> bool:
    return isinstance(value, dict) and all(
        isinstance(k, str) and isinstance(v, str) for k, v in value.items())


def _load(key: str, spec: dict[str, Any]) -> Derivation | None:
    """The cached derivation of ``key``, or ``None`` if absent, unreadable or not this one's."""
    try:
        data = json.loads(_cache_path(key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and data.get("format") == FORMAT and data.get("key") == key
            and data.get("description") == spec and isinstance(data.get("types"), str)):
        return None
    latex, mathml, srepr, values = (data.get(k) for k in ("latex", "mathml", "srepr", "values"))
    if not (_strings(latex) and _strings(mathml) and _strings(srepr)
            and isinstance(values, dict) and latex.keys() == mathml.keys() == srepr.keys()
            and all(isinstance(v, float) for v in values.values())):
        return None
    return Derivation(key=key, description=spec, types=data["types"], values=values,
                      latex=latex, mathml=mathml, srepr=srepr, from_cache=True)


def _store(d: Derivation) -> None:
    """Write ``d`` atomically (a temporary file, then ``os.replace``); a failure only costs the
    next start a new derivation."""
    data = {"format": FORMAT, "key": d.key, "description": dict(d.description),
            "types": d.types, "values": dict(d.values), "latex": dict(d.latex),
            "mathml": dict(d.mathml), "srepr": dict(d.srepr)}
    path = _cache_path(d.key)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", encoding="utf-8", dir=path.parent,
                                         prefix=f".{d.key[:16]}-", suffix=".tmp",
                                         delete=False) as f:
            tmp = f.name
            json.dump(data, f, separators=(",", ":"))
        os.replace(tmp, path)
    except OSError:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


def derive(description: Any, *, cache: bool = True) -> Derivation:
    """The derivation of an arm, from the disk cache when it is there.

    Parameters
    ----------
    description : dict or object with ``to_dict()``
        The arm, in the ``rpr_core.Arm`` format (see ``normalize``).
    cache : bool
        Read and write the disk cache (``cache_dir()``); ``False`` always derives.

    Returns
    -------
    Derivation

    Raises
    ------
    ValueError
        For a description that ``normalize`` refuses, naming the field.
    """
    spec = normalize(description)
    key = hashlib.sha256(json.dumps(spec, sort_keys=True, separators=(",", ":"))
                         .encode()).hexdigest()
    if cache:
        hit = _load(key, spec)
        if hit is not None:
            return hit
    d = _derive(spec, key)
    if cache:
        _store(d)
    return d


# ----------------------------------------------------------------------------------------------
# In the background: one small shared pool

MAX_CONCURRENT = 2  # derivations at once (the machine's other work keeps running)
_KEEP = 32  # finished futures kept, so that a repeated request gets the same one
_pool: concurrent.futures.ThreadPoolExecutor | None = None
_futures: OrderedDict[str, concurrent.futures.Future[Derivation]] = OrderedDict()
_futures_lock = threading.RLock()


def _forget_failed(key: str, future: concurrent.futures.Future[Derivation]) -> None:
    if not future.cancelled() and future.exception() is None:
        return
    with _futures_lock:
        if _futures.get(key) is future:
            del _futures[key]


def derive_in_background(description: Any) -> concurrent.futures.Future[Derivation]:
    """``derive(description)`` on the shared pool (at most ``MAX_CONCURRENT`` at once).

    A request for a description already pending or recently done returns the same future. A
    description ``normalize`` refuses raises ``ValueError`` here, at once.
    """
    global _pool
    spec = normalize(description)
    key = description_key(spec)
    with _futures_lock:
        future = _futures.get(key)
        if future is not None:
            _futures.move_to_end(key)
            return future
        if _pool is None:
            _pool = concurrent.futures.ThreadPoolExecutor(
                max_workers=MAX_CONCURRENT, thread_name_prefix="derivation")
        future = _pool.submit(derive, spec)
        _futures[key] = future
        while len(_futures) > _KEEP:
            oldest = next(iter(_futures))
            if not _futures[oldest].done():
                break
            del _futures[oldest]
    future.add_done_callback(lambda f: _forget_failed(key, f))
    return future
