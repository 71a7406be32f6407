"""Euler-Lagrange panel: D(q), C(q, q̇), g(q) entry by entry (seed formula, live value), the
non-zero Christoffel symbols, and τ = D q̈ + C q̇ + g term by term, seed eqs. (3)-(25)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.format import fmt, math_el, mathml_block, mathml_vector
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


def build(session: Session) -> None:
    gui = session.client.gui
    ch = Changes()
    with gui.add_folder("Euler-Lagrange  D, C, g, τ") as folder:
        d_live = Live(gui)
        with gui.add_folder("Entries of D(q), eqs. (3)-(10)", expand_by_default=False):
            gui.add_html(wrap(mathml_block("D_def")))
            d_entries = {}
            for key in ("d11", "d12", "d13", "d22", "d23", "d33"):
                gui.add_html(wrap(mathml_block(key)))
                d_entries[key] = Live(gui)
        c_live = Live(gui)
        with gui.add_folder("Entries of C(q, q̇), eqs. (12)-(22)", expand_by_default=False):
            gui.add_html(wrap(mathml_block("C_def")))
            c_entries = {}
            for row in C_KEYS:
                for key in row:
                    gui.add_html(wrap(mathml_block(key)))
                    c_entries[key] = Live(gui)
        with gui.add_folder("Christoffel symbols c_ijk, eq. (11)", expand_by_default=False):
            gui.add_html(wrap(mathml_block("christoffel")
                              + '<div class="note">The non-zero ones for this arm '
                                "(c_ijk = c_jik); all others are 0.</div>"))
            chr_entries = {}
            for key, ml in _generated.CHRISTOFFEL_MATHML.items():
                gui.add_html(wrap(f'<div style="overflow-x:auto">{ml}</div>'))
                chr_entries[key] = Live(gui)
        g_live = Live(gui)
        with gui.add_folder("Potential energy and g(q), eqs. (23)-(24)",
                            expand_by_default=False):
            gui.add_html(wrap(mathml_block("P") + mathml_block("g")))
        tau_live = Live(gui)
        with gui.add_folder("The equations of motion, eq. (25)", expand_by_default=False):
            gui.add_html(wrap(mathml_block("euler_lagrange")))
    session.register_panel("euler_lagrange", folder)

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        D, C, g = snap.D, snap.C, snap.g
        d_live.set(wrap(matrix_html(_D_NAME, D_KEYS, D, ch, const=D_CONST, tag="(4)")))
        for key, live in d_entries.items():
            i, j = int(key[1]) - 1, int(key[2]) - 1
            live.set(wrap(f'<div class="entry">= {num(key + "_", D[i, j], unit=D_UNITS[key])}'
                          "</div>"))
        c_live.set(wrap(matrix_html(_C_NAME, C_KEYS, C, ch, zero=C_ZERO, tag="(13)")))
        for key, live in c_entries.items():
            i, j = int(key[1]) - 1, int(key[2]) - 1
            value = num(key + "_", C[i, j], unit=_c_unit(key), structural_zero=key in C_ZERO)
            live.set(wrap(f'<div class="entry">= {value}</div>'))
        cs = snap.christoffel
        for key, live in chr_entries.items():
            i, j, k = (int(c) - 1 for c in key[1:])
            live.set(wrap(f'<div class="entry">= {num(key, cs[i, j, k])}</div>'))
        g_keys = ["g1", "g2", "g3"]
        zero_g = snap.state.params.horizontal
        g_cells = [fmt(float(v), structural_zero=zero_g) for v in g]
        g_cls = ["const" if zero_g else ("changed" if ch.changed(k, float(v)) else "")
                 for k, v in zip(g_keys, g)]
        g_attrs = [f' class="{c}" data-k="{k}" data-v="{float(v)!r}"'
                   for c, k, v in zip(g_cls, g_keys, g)]
        note = ('<div class="note">Horizontal plane: gravity off, g(q) = 0.</div>'
                if zero_g else "")
        g_live.set(wrap('<span class="tag">(24)</span><div style="overflow-x:auto">' + math_el(
            '<mrow><mi>g</mi><mo stretchy="false">(</mo><mi>q</mi><mo stretchy="false">)</mo>'
            "<mo>=</mo>"
            + mathml_vector(g_cells, attrs=g_attrs) + "</mrow>", display=True) + "</div>" + note))
        tau_live.set(wrap(_tau_breakdown(snap, ch)))

    session.on_render(render)


def _tau_breakdown(snap: Snapshot, ch: Changes) -> str:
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
    rows_label = ("τ₁ [N·m]", "f₂ [N]", "τ₃ [N·m]")
    out = ['<span class="tag">(25)</span><table><tr><th></th>'
           + "".join(f'<th style="text-align:right">{h}</th>' for h in heads) + "</tr>"]
    for i in range(3):
        cells = [f'<th class="rpr-l{i + 1}">{rows_label[i]}</th>']
        for t, key in enumerate(("Dqdd", "Cqd", "gq", "tau")):
            v = float(terms[t, i]) if t < 3 else float(snap.tau[i])
            k = f"{key}{i + 1}"
            cls = "num" + (" changed" if ch.changed(k, v) else "")
            bold = t < 3 and dominant[i] == t and abs(v) > 0
            style = ' style="font-weight:700"' if bold or t == 3 else ""
            cells.append(f'<td class="{cls}"{style} data-k="{k}" data-v="{v!r}">{fmt(v)}</td>')
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append('</table><div class="note">Bold: the term that dominates each row, and the '
               "sum τ (joint torques and the force of joint 2).</div>")
    return "".join(out)
