"""Euler-Lagrange panel: D(q), C(q, q̇), g(q) entry by entry (seed formula, live value), the
non-zero Christoffel symbols, and τ = D q̈ + C q̇ + g term by term, seed eqs. (3)-(25).

For an arm other than the seed's RPR: D, C, g and the τ breakdown of its n joints with live
numbers, its non-zero Christoffel symbols, and the formulas of its symbolic derivation
(``app.panels._derived``), "deriving…" until they are ready."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.format import fmt, math_el, mathml_block, mathml_vector
from app.panels._derived import DerivedFormulas, entry_keys, formulas_html
from app.panels._live import Changes, Live, matrix_html, num, wrap
from app.snapshot import Snapshot
from rpr_core import _generated

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["C_ZERO", "D_CONST", "D_UNITS", "build"]

D_KEYS = [["d11", "d12", "d13"], ["d21", "d22", "d23"], ["d31", "d32", "d33"]]
C_KEYS = [[f"C{i}{j}" for j in (1, 2, 3)] for i in (1, 2, 3)]
D_CONST = {"d22", "d33"}  # depend on the parameters only, eqs. (8), (10)
C_ZERO = {"C22", "C33"}  # zero by structure, eqs. (18), (22)
D_UNITS = {"d11": "kg·m²", "d12": "kg·m", "d13": "kg·m²", "d22": "kg", "d23": "kg·m",
           "d33": "kg·m²"}
C_UNITS = {  # C q̇ has the units of τ: rows 1, 3 [N·m], row 2 [N]
    "C11": "kg·m²/s", "C12": "kg·m/s", "C13": "kg·m²/s", "C21": "kg·m/s", "C22": "kg/s",
    "C23": "kg·m/s", "C31": "kg·m²/s", "C32": "kg·m/s", "C33": "kg·m²/s",
}
TAU_UNITS = ("N·m", "N", "N·m")
_D_NAME = ('<mrow><mi>D</mi><mo stretchy="false">(</mo><mi>q</mi><mo stretchy="false">)</mo>'
           "</mrow>")
_C_NAME = ('<mrow><mi>C</mi><mo stretchy="false">(</mo><mi>q</mi><mo>,</mo><mover><mi>q</mi>'
           '<mo>˙</mo></mover><mo stretchy="false">)</mo></mrow>')


def _c_unit(key: str) -> str:
    return C_UNITS.get(key, "")


def _add_entries(gui: Any, definition: str, keys: list[str]) -> dict[str, Live]:
    """The definition, then each entry's seed formula with its live value below it."""
    gui.add_html(wrap(mathml_block(definition)))
    entries = {}
    for key in keys:
        gui.add_html(wrap(mathml_block(key)))
        entries[key] = Live(gui)
    return entries


def _add_christoffel_entries(gui: Any) -> dict[str, Live]:
    """Eq. (11), then each non-zero c_ijk of this arm with its live value."""
    gui.add_html(wrap(mathml_block("christoffel")
                      + '<div class="note">The non-zero ones for this arm '
                        "(c_ijk = c_jik); all others are 0.</div>"))
    entries = {}
    for key, ml in _generated.CHRISTOFFEL_MATHML.items():
        gui.add_html(wrap(f'<div style="overflow-x:auto">{ml}</div>'))
        entries[key] = Live(gui)
    return entries


@dataclass(frozen=True)
class _Blocks:
    """The live blocks of the panel: D, C, g and τ, and the entries of D, C and c_ijk."""

    d: Live
    d_entries: dict[str, Live]
    c: Live
    c_entries: dict[str, Live]
    christoffel: dict[str, Live]
    g: Live
    tau: Live
    handles: tuple[Any, ...]  # every top-level handle: shown for the seed's RPR only


def _add_blocks(gui: Any) -> _Blocks:
    d = Live(gui)
    with gui.add_folder("Entries of D(q), eqs. (3)-(10)", expand_by_default=False) as f1:
        d_entries = _add_entries(gui, "D_def", ["d11", "d12", "d13", "d22", "d23", "d33"])
    c = Live(gui)
    with gui.add_folder("Entries of C(q, q̇), eqs. (12)-(22)", expand_by_default=False) as f2:
        c_entries = _add_entries(gui, "C_def", [key for row in C_KEYS for key in row])
    with gui.add_folder("Christoffel symbols c_ijk, eq. (11)", expand_by_default=False) as f3:
        christoffel = _add_christoffel_entries(gui)
    g = Live(gui)
    with gui.add_folder("Potential energy and g(q), eqs. (23)-(24)",
                        expand_by_default=False) as f4:
        gui.add_html(wrap(mathml_block("P") + mathml_block("g")))
    tau = Live(gui)
    with gui.add_folder("The equations of motion, eq. (25)", expand_by_default=False) as f5:
        gui.add_html(wrap(mathml_block("euler_lagrange")))
    handles = (d.handle, f1, c.handle, f2, f3, g.handle, f4, tau.handle, f5)
    return _Blocks(d, d_entries, c, c_entries, christoffel, g, tau, handles)


@dataclass(frozen=True)
class _ArmBlocks:
    """The blocks of an arm other than the seed's: live D, C, g, τ; its Christoffel symbols;
    its derived formulas."""

    live: Live
    christoffel: Live
    formulas: Live
    handles: tuple[Any, ...]


def _add_arm_blocks(gui: Any, visible: bool) -> _ArmBlocks:
    live = Live(gui, visible=visible)
    with gui.add_folder("Christoffel symbols c_ijk (non-zero)", expand_by_default=False,
                        visible=visible) as f1:
        christoffel = Live(gui)
    with gui.add_folder("Formulas: D, c_ijk, P, g, τ (derived)", expand_by_default=False,
                        visible=visible) as f2:
        formulas = Live(gui)
    return _ArmBlocks(live, christoffel, formulas, (live.handle, f1, f2))


def _keys(name: str, n: int) -> list[list[str]]:
    return [[f"{name}{i}{j}" for j in range(1, n + 1)] for i in range(1, n + 1)]


def _vector_html(name: str, key: str, values: np.ndarray, ch: Changes, note: str = "") -> str:
    cells = [fmt(float(v)) for v in values]
    attrs = [f' class="{"changed" if ch.changed(f"{key}{i + 1}", float(v)) else ""}" '
             f'data-k="{key}{i + 1}" data-v="{float(v)!r}"' for i, v in enumerate(values)]
    return ('<div style="overflow-x:auto">' + math_el(
        f'<mrow>{name}<mo>=</mo>{mathml_vector(cells, attrs=attrs)}</mrow>', display=True)
        + f"</div>{note}")


def _arm_live_html(snap: Snapshot, ch: Changes) -> str:
    """D, C, g and the τ breakdown of any arm, n × n and n-vectors."""
    n = snap.arm.n
    no_g = not any(snap.arm.gravity)
    note = '<div class="note">Gravity off: g(q) = 0.</div>' if no_g else ""
    g_name = ('<mrow><mi>g</mi><mo stretchy="false">(</mo><mi>q</mi><mo stretchy="false">)'
              "</mo></mrow>")
    return wrap(matrix_html(_D_NAME, _keys("d", n), snap.D, ch)
                + matrix_html(_C_NAME, _keys("C", n), snap.C, ch)
                + _vector_html(g_name, "g", snap.g, ch, note)
                + _tau_breakdown(snap, ch, tags=False))


def _christoffel_html(snap: Snapshot) -> str:
    """Every non-zero c_ijk of the arm at this state, as a table (c_ijk = c_jik: i <= j)."""
    cs = np.asarray(snap.christoffel)
    n = cs.shape[0]
    rows = [f'<tr><th>c<sub>{i + 1}{j + 1}{k + 1}</sub></th><td class="num" '
            f'data-k="c{i + 1}{j + 1}{k + 1}" data-v="{float(cs[i, j, k])!r}">'
            f"{fmt(float(cs[i, j, k]))}</td></tr>"
            for k in range(n) for i in range(n) for j in range(i, n)
            if abs(float(cs[i, j, k])) > 1e-12]
    if not rows:
        return wrap('<div class="note">Every c_ijk is 0 at this state.</div>')
    return wrap('<div class="note">The non-zero ones at this state (c_ijk = c_jik; k is the row '
                "of C).</div><table>" + "".join(rows) + "</table>")


def _formula_keys(n: int) -> list[str]:
    return (entry_keys("d", n, dims=2, upper=True) + entry_keys("c", n, dims=3)
            + ["P"] + entry_keys("g", n, dims=1) + entry_keys("tau", n, dims=1))


def _entry(value: str) -> str:
    return wrap(f'<div class="entry">= {value}</div>')


def _show_d_and_c(blocks: _Blocks, snap: Snapshot, ch: Changes) -> None:
    """D(q), eq. (4), and C(q, q̇), eq. (13), as matrices and entry by entry."""
    D, C = snap.D, snap.C
    blocks.d.set(wrap(matrix_html(_D_NAME, D_KEYS, D, ch, const=D_CONST, tag="(4)")))
    for key, live in blocks.d_entries.items():
        i, j = int(key[1]) - 1, int(key[2]) - 1
        live.set(_entry(num(key + "_", D[i, j], unit=D_UNITS[key])))
    blocks.c.set(wrap(matrix_html(_C_NAME, C_KEYS, C, ch, zero=C_ZERO, tag="(13)")))
    for key, live in blocks.c_entries.items():
        i, j = int(key[1]) - 1, int(key[2]) - 1
        live.set(_entry(num(key + "_", C[i, j], unit=_c_unit(key),
                            structural_zero=key in C_ZERO)))


def _g_html(snap: Snapshot, ch: Changes) -> str:
    """g(q), eq. (24), as a vector; zero by structure in the horizontal plane."""
    g = snap.g
    g_keys = ["g1", "g2", "g3"]
    zero_g = snap.state.params.horizontal
    g_cells = [fmt(float(v), structural_zero=zero_g) for v in g]
    g_cls = ["const" if zero_g else ("changed" if ch.changed(k, float(v)) else "")
             for k, v in zip(g_keys, g)]
    g_attrs = [f' class="{c}" data-k="{k}" data-v="{float(v)!r}"'
               for c, k, v in zip(g_cls, g_keys, g)]
    note = ('<div class="note">Horizontal plane: gravity off, g(q) = 0.</div>'
            if zero_g else "")
    return wrap('<span class="tag">(24)</span><div style="overflow-x:auto">' + math_el(
        '<mrow><mi>g</mi><mo stretchy="false">(</mo><mi>q</mi><mo stretchy="false">)</mo>'
        "<mo>=</mo>"
        + mathml_vector(g_cells, attrs=g_attrs) + "</mrow>", display=True) + "</div>" + note)


def build(session: Session) -> None:
    gui = session.client.gui
    ch = Changes()
    other = session.state.arm.rpr is None
    with gui.add_folder("Euler-Lagrange  D, C, g, τ") as folder:
        blocks = _add_blocks(gui)
        arm_blocks = _add_arm_blocks(gui, other)
    session.register_panel("euler_lagrange", folder)
    if other:  # a tab that opens on another arm: the seed's blocks stay hidden from the start
        for h in blocks.handles:
            h.visible = False
    derived = DerivedFormulas(session.refresh)
    shown = [not other]  # the seed's RPR's blocks are shown

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        rpr = snap.arm.rpr is not None
        if rpr != shown[0]:
            shown[0] = rpr
            for h in blocks.handles:
                h.visible = rpr
            for h in arm_blocks.handles:
                h.visible = not rpr
        if not rpr:
            arm_blocks.live.set(_arm_live_html(snap, ch))
            arm_blocks.christoffel.set(_christoffel_html(snap))
            arm_blocks.formulas.set(formulas_html(derived.get(snap.arm),
                                                  _formula_keys(snap.arm.n), skip_zero=True))
            return
        _show_d_and_c(blocks, snap, ch)
        cs = snap.christoffel
        for key, live in blocks.christoffel.items():
            i, j, k = (int(c) - 1 for c in key[1:])
            live.set(_entry(num(key, cs[i, j, k])))
        blocks.g.set(_g_html(snap, ch))
        blocks.tau.set(wrap(_tau_breakdown(snap, ch)))

    session.on_render(render)


def _tau_breakdown(snap: Snapshot, ch: Changes, *, tags: bool = True) -> str:
    """τ = D q̈ + C q̇ + g as a table: the three vectors and their sum side by side, one row per
    joint, the dominant term of each row in bold (narrow enough for the control panel)."""
    terms = np.stack([snap.Dqdd, snap.Cqd, snap.g])  # (3 terms, 3 joints)
    dominant = np.argmax(np.abs(terms), axis=0)
    q_dd = "<mover><mi>q</mi><mo>¨</mo></mover>"
    q_d = "<mover><mi>q</mi><mo>˙</mo></mover>"
    heads = (math_el(f"<mrow><mi>D</mi>{q_dd}</mrow>"),
             math_el(f"<mrow><mo>+</mo><mi>C</mi>{q_d}</mrow>"),
             math_el("<mrow><mo>+</mo><mi>g</mi></mrow>"),
             math_el("<mrow><mo>=</mo><mi>τ</mi></mrow>"))
    n = len(snap.tau)
    rows_label = (("τ₁ [N·m]", "f₂ [N]", "τ₃ [N·m]") if tags else
                  tuple(f"τ{'₁₂₃₄'[i]} [N·m]" if k == "R" else f"f{'₁₂₃₄'[i]} [N]"
                        for i, k in enumerate(snap.arm.types)))
    out = [('<span class="tag">(25)</span>' if tags else "") + '<table><tr><th></th>'
           + "".join(f'<th style="text-align:right">{h}</th>' for h in heads) + "</tr>"]
    for i in range(n):
        cells = [f'<th class="rpr-l{i + 1}">{rows_label[i]}</th>']
        for t, key in enumerate(("Dqdd", "Cqd", "gq", "tau")):
            v = float(terms[t, i]) if t < 3 else float(snap.tau[i])
            k = f"{key}{i + 1}"
            cls = "num" + (" changed" if ch.changed(k, v) else "")
            bold = t < 3 and dominant[i] == t and abs(v) > 0
            style = ' style="font-weight:700"' if bold or t == 3 else ""
            cells.append(f'<td class="{cls}"{style} data-k="{k}" data-v="{v!r}">{fmt(v)}</td>')
        out.append("<tr>" + "".join(cells) + "</tr>")
    what = ("joint torques and the force of joint 2" if tags else
            "a torque for each revolute joint, a force for each prismatic one")
    out.append('</table><div class="note">Bold: the term that dominates each row, and the '
               f"sum τ ({what}).</div>")
    return "".join(out)
