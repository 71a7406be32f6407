"""One arm's numeric kernels: the Newton-Euler recursion traced once, compiled to Python.

For an arm (``rpr_core._arm_rnea.DHModel``) each kernel is traced by ``rpr_core._tracer`` into
straight-line code and compiled with ``compile``/``exec`` the first time it is used; the kernels
are cached by the arm's key (``kernels``). Each kernel exists in three forms over the same body:

- ``<name>_state(q, ...)``: one state given as float arrays of shape (n,), with the cheapest
  input checks there are (``None`` for anything else, which takes the general path); out comes an
  array. This is the hot path of ``Arm.inverse_dynamics`` and of the simulator's
  ``Arm.mass_and_bias``: its cost is its operation count (about 16 ns per float operation).
- ``<name>_floats(q1, ..., qd1, ...)``: one state as floats, a tuple of floats out.
- ``<name>_batch(q1, ..., sincos=...)``: columns of numpy arrays (the general path evaluates a
  batch chunk by chunk, like ``rpr_core.dynamics``); cos and sin from one half-angle tangent.

What is traced (all from the one recursion, numbers available at once, no sympy):
τ = RNEA(q, q̇, q̈); g = RNEA(q, 0, 0); column j of D = RNEA(q, 0, e_j) without gravity; the
Christoffel symbols by polarization of h(q̇) = RNEA(q, q̇, 0) without gravity, a quadratic form in
q̇ with the symmetric coefficients c_ijk = c_jik (Christoffel symbols of the first kind, Spong
Ch. 7; seed eq. (11)): c_iik = h(e_i)_k and
c_ijk = (h(e_i + e_j) − h(e_i) − h(e_j))_k / 2; T = ½ q̇ᵀ RNEA(q, 0, q̇) without gravity;
P = −Σ m_i gᵀ p_ci; q̈ by an unrolled LDLᵀ solve of D q̈ = τ − h.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from rpr_core._arm_rnea import DHModel, frames, rnea
from rpr_core._tracer import Tape

__all__ = ["KINDS", "PIVOT_TOLERANCE", "Kernels", "kernels", "n_outputs", "source"]

# A pivot of D's LDLᵀ smaller than this times its diagonal entry is taken as zero: D is singular
# there to working precision, and q̈ is not determined.
PIVOT_TOLERANCE = 1e-12

# kind -> the argument groups it takes (beyond q), in order
KINDS: dict[str, tuple[str, ...]] = {
    "tau": ("qd", "qdd"), "gravity": (), "inertia": (), "mass_bias": ("qd",),
    "christoffel": (), "energy": ("qd",), "kinematics": (), "forward": ("qd", "tau"),
}


def _inputs(tape: Tape, model: DHModel, groups: tuple[str, ...]) -> tuple[list[Any], ...]:
    """The traced inputs: per joint (c_i, s_i) or q_i, then each group's n leaves."""
    qv: list[Any] = []
    for i, j in enumerate(model.joints, 1):
        qv.append(tape.leaf(f"q{i}") if j.prismatic else (tape.leaf(f"c{i}"), tape.leaf(f"s{i}")))
    n = len(model.joints)
    return (qv,) + tuple([tape.leaf(f"{g}{i}") for i in range(1, n + 1)] for g in groups)


def _unit(n: int, *ks: int) -> list[float]:
    e = [0.0] * n
    for k in ks:
        e[k] += 1.0
    return e


def _inertia_upper(model: DHModel, qv: list[Any]) -> list[Any]:
    """d_kj for k <= j, row by row, from the columns RNEA(q, 0, e_j) without gravity."""
    n = len(model.joints)
    zero = [0.0] * n
    cols = [rnea(model, qv, zero, _unit(n, j), gravity=False).u for j in range(n)]
    return [cols[j][k] for k in range(n) for j in range(k, n)]


def _christoffel(model: DHModel, qv: list[Any]) -> list[Any]:
    """c_ijk flattened in (i, j, k) order, by polarization of h(q̇) (module docstring)."""
    n = len(model.joints)
    zero = [0.0] * n

    def h(*ks: int) -> list[Any]:
        return rnea(model, qv, _unit(n, *ks), zero, gravity=False).u

    diag = [h(i) for i in range(n)]
    c: dict[tuple[int, int], list[Any]] = {(i, i): diag[i] for i in range(n)}
    for i in range(n):
        for j in range(i + 1, n):
            both = h(i, j)
            c[i, j] = c[j, i] = [0.5 * (both[k] - diag[i][k] - diag[j][k]) for k in range(n)]
    return [c[i, j][k] for i in range(n) for j in range(n) for k in range(n)]


def _energy(model: DHModel, qv: list[Any], qd: list[Any]) -> list[Any]:
    """(T, P): T = ½ q̇ᵀ D q̇ with D q̇ = RNEA(q, 0, q̇) without gravity; P = −Σ m_i gᵀ p_ci."""
    n = len(model.joints)
    Dqd = rnea(model, qv, [0.0] * n, qd, gravity=False).u
    T = 0.5 * sum(a * b for a, b in zip(qd, Dqd))
    _R, _o, coms = frames(model, qv)
    g = model.gravity
    P = -sum(link.mass * (g[0] * p[0] + g[1] * p[1] + g[2] * p[2])
             for link, p in zip(model.links, coms))
    return [T, P]


def _kinematics(model: DHModel, qv: list[Any]) -> list[Any]:
    """R_0^i row-major and o_i for i = 1..n (12 numbers each), then the n COMs (3 each)."""
    Rs, os, coms = frames(model, qv)
    out: list[Any] = []
    for R, o in zip(Rs, os):
        out += [R[r][c] for r in range(3) for c in range(3)] + list(o)
    for p in coms:
        out += list(p)
    return out


def _trace(model: DHModel, kind: str) -> tuple[Tape, list[Any]]:
    """The tape of one kernel and its outputs."""
    tape = Tape()
    n = len(model.joints)
    groups = ("qd",) if kind == "forward" else KINDS[kind]
    qv, *rest = _inputs(tape, model, groups)
    zero = [0.0] * n
    traced: dict[str, Callable[[], list[Any]]] = {
        "tau": lambda: rnea(model, qv, rest[0], rest[1]).u,
        "gravity": lambda: rnea(model, qv, zero, zero).u,
        "inertia": lambda: _inertia_upper(model, qv),
        "mass_bias": lambda: _inertia_upper(model, qv) + rnea(model, qv, rest[0], zero).u,
        "christoffel": lambda: _christoffel(model, qv),
        "energy": lambda: _energy(model, qv, rest[0]),
        "kinematics": lambda: _kinematics(model, qv),
    }
    return tape, traced["mass_bias" if kind == "forward" else kind]()


def _upper_names(n: int) -> list[tuple[int, int]]:
    return [(k, j) for k in range(n) for j in range(k, n)]


def _ldlt_lines(n: int, batch: bool) -> list[str]:
    """An unrolled LDLᵀ solve of D x = b over names D{k}_{j} (k <= j) and b{k}; sol{k} out.

    ``return None`` when a pivot is not positive relative to its diagonal entry (D singular to
    working precision: q̈ undetermined there).
    """
    lines: list[str] = []

    def check(p: str, d: str) -> None:
        # _all, not .all(): an arm whose D is constant (a Cartesian arm) has float pivots
        test = f"_all({p} > {PIVOT_TOLERANCE!r}*{d})" if batch else \
            f"{p} > {PIVOT_TOLERANCE!r}*{d}"
        lines.append(f"if not {test}: return None")

    for j in range(n):
        terms = "".join(f" - L{j}_{k}*L{j}_{k}*p{k}" for k in range(j))
        lines.append(f"p{j} = D{j}_{j}{terms}")
        check(f"p{j}", f"D{j}_{j}")
        for i in range(j + 1, n):
            terms = "".join(f" - L{i}_{k}*L{j}_{k}*p{k}" for k in range(j))
            lines.append(f"L{i}_{j} = (D{j}_{i}{terms}) / p{j}")
    for i in range(n):
        terms = "".join(f" - L{i}_{k}*y{k}" for k in range(i))
        lines.append(f"y{i} = b{i}{terms}")
    for i in range(n - 1, -1, -1):
        terms = "".join(f" - L{k}_{i}*sol{k}" for k in range(i + 1, n))
        lines.append(f"sol{i} = y{i} / p{i}{terms}")
    return lines


def _body(model: DHModel, kind: str, batch: bool) -> tuple[list[str], list[str]]:
    """(the lines of a kernel's body after its inputs, its output expressions)."""
    tape, outputs = _trace(model, kind)
    lines, exprs = tape.source(outputs)
    if kind != "forward":
        return lines, exprs
    n = len(model.joints)
    upper = _upper_names(n)
    lines += [f"D{k}_{j} = {e}" for (k, j), e in zip(upper, exprs)]
    lines += [f"b{k} = tau{k + 1} - {e}" for k, e in enumerate(exprs[len(upper):])]
    return lines + _ldlt_lines(n, batch), [f"sol{k}" for k in range(n)]


def _trig_lines(model: DHModel, lines: list[str], exprs: list[str], batch: bool) -> list[str]:
    """cos and sin of the revolute joints' variables that the body uses (only those)."""
    words = set(_WORD.findall("\n".join(lines + exprs)))
    out = []
    for i, j in enumerate(model.joints, 1):
        if j.prismatic or not {f"c{i}", f"s{i}"} & words:
            continue
        out.append(f"c{i}, s{i} = sincos(q{i})" if batch else f"c{i} = cos(q{i}); s{i} = sin(q{i})")
    return out


_WORD = re.compile(r"[A-Za-z_]\w*")


def n_outputs(kind: str, n: int) -> int:
    """How many numbers one state of kernel ``kind`` gives."""
    return {"tau": n, "gravity": n, "forward": n, "inertia": n * (n + 1) // 2,
            "mass_bias": n * (n + 1) // 2 + n, "christoffel": n ** 3, "energy": 2,
            "kinematics": 15 * n}[kind]


def _arg_names(n: int, kind: str) -> list[str]:
    return [f"{g}{i}" for g in ("q",) + KINDS[kind] for i in range(1, n + 1)]


def _state_prologue(n: int, kind: str) -> list[str]:
    """Checks of a plain single state: float arrays of length n, every entry finite (one sum:
    inf or nan if any entry is); anything else returns None and takes the general path."""
    groups = ("q",) + KINDS[kind]
    names = [[f"{g}{i}" for i in range(1, n + 1)] for g in groups]
    # the lengths first: a batch is not unpacked (tolist of 100 000 rows); the sum refuses
    # anything but numbers (TypeError)
    lengths = " or ".join(f"len({g}) != {n}" for g in groups)
    unpack = [f"    {', '.join(ns)}, = {g}.tolist()" for g, ns in zip(groups, names)]
    total = " + ".join(x for ns in names for x in ns)
    return (["try:", f"    if {lengths}:", "        return None"] + unpack
            + [f"    s = {total}", "except (AttributeError, TypeError, ValueError):",
               "    return None", "if type(s) is not float or s - s != 0.0:", "    return None"])


def _state_outputs(n: int, kind: str, exprs: list[str]) -> list[str]:
    """Write the outputs of a state kernel into fresh arrays."""
    if kind != "mass_bias":
        return ([f"out = empty({n})"] + [f"out[{k}] = {e}" for k, e in enumerate(exprs)]
                + ["return out"])
    upper = _upper_names(n)
    lines = [f"D = empty(({n}, {n}))"]
    for (k, j), e in zip(upper, exprs):
        lines.append(f"D[{k}, {j}] = {e}" if k == j else f"D[{k}, {j}] = D[{j}, {k}] = {e}")
    lines.append(f"b = empty({n})")
    lines += [f"b[{k}] = {e}" for k, e in enumerate(exprs[len(upper):])]
    return lines + ["return D, b"]


def source(model: DHModel, kind: str, form: str) -> str:
    """The Python source of one kernel: ``form`` is "state", "floats" or "batch"."""
    n = len(model.joints)
    lines, exprs = _body(model, kind, batch=form == "batch")
    trig = _trig_lines(model, lines, exprs, batch=form == "batch")
    if form == "batch":
        head = f"def kernel({', '.join(_arg_names(n, kind))}, sincos):"
        body = trig + lines + [f"return ({', '.join(exprs)},)"]
    elif form == "floats":
        head = f"def kernel({', '.join(_arg_names(n, kind))}, cos=_cos, sin=_sin):"
        body = trig + lines + [f"return ({', '.join(exprs)},)"]
    else:
        groups = ("q",) + KINDS[kind]
        head = f"def kernel({', '.join(groups)}, cos=_cos, sin=_sin, empty=_empty):"
        body = _state_prologue(n, kind) + trig + lines + _state_outputs(n, kind, exprs)
    return "\n".join([head] + ["    " + line for line in body]) + "\n"


def _compile(text: str, name: str) -> Callable[..., Any]:
    namespace: dict[str, Any] = {"_cos": math.cos, "_sin": math.sin, "_empty": np.empty,
                                 "_all": np.all}
    exec(compile(text, f"<arm kernel {name}>", "exec"), namespace)  # noqa: S102
    return namespace["kernel"]


class Kernels:
    """The compiled kernels of one arm, each made the first time it is asked for."""

    def __init__(self, model: DHModel) -> None:
        self.model = model
        self.n = len(model.joints)
        self._made: dict[tuple[str, str], Callable[..., Any]] = {}

    def get(self, kind: str, form: str) -> Callable[..., Any]:
        """The kernel ``kind`` (a key of ``KINDS``) in ``form`` ("state", "floats", "batch")."""
        f = self._made.get((kind, form))
        if f is None:
            f = _compile(source(self.model, kind, form), f"{kind}/{form}")
            self._made[kind, form] = f
        return f


_CACHE: dict[str, Kernels] = {}
_CACHE_SIZE = 128  # arms kept; the oldest is dropped beyond (a class meets a handful)


def kernels(key: str, model: DHModel) -> Kernels:
    """The kernels of the arm with ``key`` (``Arm.key``), made once per arm and kept."""
    k = _CACHE.get(key)
    if k is None:
        k = Kernels(model)
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = k
    return k
