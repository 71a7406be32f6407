"""Newton-Euler panel: the forward recursion (ω_i, α_i, a_c,i) and the backward recursion
(f_i, τ_i) of each link in its own DH frame, as the seed writes them; the actuated efforts u and
their agreement with the Euler-Lagrange τ, seed eqs. (26)-(46).

For an arm other than the seed's RPR: the same per-link table for its n links (from
``rpr_core.arm.ArmNewtonEuler``), u against τ, and the recursion's formulas from its symbolic
derivation (``app.panels._derived``), "deriving…" until they are ready."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from app.format import fmt, math_el, mathml_block, mathml_vector
from app.panels._derived import DerivedFormulas, formulas_html
from app.panels._live import Changes, Live, num, wrap
from app.snapshot import Snapshot
from app.style import (
    ARM_LINK_COLOR_NAMES,
    ARM_LINK_COLORS,
    hex_color,
)

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["SCALARS", "STRUCTURAL_ZERO", "build"]

AXES = "xyz"
# Components that are zero by the arm's structure, per quantity and link (seed (26)-(43)).
_ROT_1, _ROT_23 = (True, False, True), (True, True, False)  # about y1; about z2, z3
_LIN_1, _LIN_23 = (False, True, False), (False, False, True)  # in x1-z1; in x-y of 2, 3
STRUCTURAL_ZERO = {
    "omega": (_ROT_1, _ROT_23, _ROT_23),
    "alpha": (_ROT_1, _ROT_23, _ROT_23),
    "a_c": (_LIN_1, _LIN_23, _LIN_23),
    "f": (_LIN_1, _LIN_23, _LIN_23),
    "tau": (_ROT_1, _ROT_23, _ROT_23),
}
_SYMBOL = {
    "omega": "<mi>ω</mi>", "alpha": "<mi>α</mi>", "a_c": "<mi>a</mi>", "f": "<mi>f</mi>",
    "tau": "<mi>τ</mi>",
}
_UNITS = {"omega": "rad/s", "alpha": "rad/s²", "a_c": "m/s²", "f": "N", "tau": "N·m"}
# The seed's scalar results: key -> (quantity, link index, component index, unit)
SCALARS = {
    "f3x": ("f", 2, 0, "N"), "f3y": ("f", 2, 1, "N"), "tau3z": ("tau", 2, 2, "N·m"),
    "f2x": ("f", 1, 0, "N"), "f2y": ("f", 1, 1, "N"), "tau2z": ("tau", 1, 2, "N·m"),
    "f1x": ("f", 0, 0, "N"), "f1z": ("f", 0, 2, "N"), "tau1y": ("tau", 0, 1, "N·m"),
}


def _sub(name: str, i: int) -> str:
    sym = _SYMBOL[name]
    if name == "a_c":
        return f"<msub>{sym}<mrow><mi>c</mi><mo>,</mo><mn>{i}</mn></mrow></msub>"
    return f"<msub>{sym}<mn>{i}</mn></msub>"


def _add_backward_recursion(gui: Any) -> dict[str, Live]:
    """Eqs. (29)-(43) link by link from the tip, with the live value of each scalar result."""
    scalar_live = {}
    blocks: tuple[tuple[str, ...], ...] = (
        ("f3", "tau3"), ("f3x", "f3y", "tau3z"), ("f2", "tau2"), ("f2x", "f2y", "tau2z"),
        ("f1", "tau1"), ("f1x", "f1z", "tau1y"))
    for block in blocks:
        for key in block:
            gui.add_html(wrap(mathml_block(key)))
            if key in SCALARS:
                scalar_live[key] = Live(gui)
    return scalar_live


def _add_actuated_efforts(gui: Any) -> dict[str, Live]:
    """Eqs. (44)-(46), each with its live value."""
    u_formula_live = {}
    for key in ("u1", "u2", "u3"):
        gui.add_html(wrap(mathml_block(key)))
        u_formula_live[key] = Live(gui)
    return u_formula_live


MAX_LINKS = 4


def _link_color(i: int) -> tuple[tuple[int, int, int], str]:
    return ARM_LINK_COLORS[i], ARM_LINK_COLOR_NAMES[i]


def _add_arm_blocks(gui: Any, visible: bool) -> tuple[list[Live], Live, Live, tuple[Any, ...]]:
    """An arm other than the seed's: a block per link (up to 4), u vs τ, derived formulas."""
    links = [Live(gui, visible=visible) for _ in range(MAX_LINKS)]
    u = Live(gui, visible=visible)
    with gui.add_folder("Formulas: ω_i, α_i, a_c,i, f_i, τ_i, u (derived)",
                        expand_by_default=False, visible=visible) as f:
        formulas = Live(gui)
    return links, u, formulas, (*(h.handle for h in links), u.handle, f)


def _ne_keys(n: int) -> list[str]:
    return [f"ne_{name}{i}" for i in range(1, n + 1)
            for name in ("omega", "alpha", "a_c", "f", "tau")] + ["ne_u"]


def _arm_render(blocks: tuple[list[Live], Live, Live, tuple[Any, ...]], snap: Snapshot,
                ch: Changes, derived: DerivedFormulas) -> None:
    links, u, formulas, handles = blocks
    n = snap.arm.n
    for i, live in enumerate(links):
        if i < n:
            live.set(wrap(_link_block(snap.ne, i, ch, structural=False)))
        links[i].handle.visible = i < n
    u.set(wrap(_u_block(snap, ch, seed=False)))
    formulas.set(formulas_html(derived.get(snap.arm), _ne_keys(n)))


def build(session: Session) -> None:
    gui = session.client.gui
    ch = Changes()
    other = session.state.arm.rpr is None
    with gui.add_folder("Newton-Euler  f_i, τ_i, u", expand_by_default=False) as folder:
        gui.add_html(wrap('<div class="note">Each link in its own DH frame (26); f_i is the '
                          "force on link i from link i−1, τ_i the moment on link i about the "
                          "origin of frame i−1.</div>"))
        link_live = [Live(gui) for _ in range(3)]
        u_live = Live(gui)
        with gui.add_folder("Forward recursion, eqs. (26)-(28)", expand_by_default=False) as f1:
            gui.add_html(wrap(mathml_block("R") + mathml_block("a_c1") + mathml_block("a_c2")
                              + mathml_block("a_c3")))
        with gui.add_folder("Backward recursion, eqs. (29)-(43)", expand_by_default=False) as f2:
            scalar_live = _add_backward_recursion(gui)
        with gui.add_folder("Actuated efforts u, eqs. (44)-(46)", expand_by_default=False) as f3:
            u_formula_live = _add_actuated_efforts(gui)
        arm_blocks = _add_arm_blocks(gui, other)
    session.register_panel("newton_euler", folder)
    seed_handles = (*(h.handle for h in link_live), u_live.handle, f1, f2, f3)
    if other:
        for h in seed_handles:
            h.visible = False
    derived = DerivedFormulas(session.refresh)
    shown = [not other]

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        rpr = snap.arm.rpr is not None
        if rpr != shown[0]:
            shown[0] = rpr
            for h in seed_handles:
                h.visible = rpr
            for h in arm_blocks[3]:
                h.visible = not rpr
        if not rpr:
            _arm_render(arm_blocks, snap, ch, derived)
            return
        ne = snap.ne
        for i in range(3):
            link_live[i].set(wrap(_link_block(ne, i, ch)))
        u_live.set(wrap(_u_block(snap, ch)))
        for key, live in scalar_live.items():
            name, i, j, unit = SCALARS[key]
            v = float(np.asarray(getattr(ne, name))[i, j])
            live.set(wrap(f'<div class="entry">= {num(key, v, unit=unit)}</div>'))
        units = ("N·m", "N", "N·m")
        for n, (key, live) in enumerate(u_formula_live.items()):
            value = num(key + "_", float(ne.u[n]), unit=units[n])
            live.set(wrap(f'<div class="entry">= {value}</div>'))

    session.on_render(render)


def _link_block(ne: object, i: int, ch: Changes, *, structural: bool = True) -> str:
    """Link i's ω, α, a_c, f, τ in its frame; ``structural``: the seed's RPR's zeros by
    structure are shown as exact 0s."""
    rgb, color_name = _link_color(i)
    color = hex_color(rgb)
    cols = []
    for name in ("omega", "alpha", "a_c", "f", "tau"):
        vals = np.asarray(getattr(ne, name))[i]
        zeros = STRUCTURAL_ZERO[name][i] if structural else (False, False, False)
        cells, attrs = [], []
        for j in range(3):
            key = f"ne_{name}{i + 1}{AXES[j]}"
            v = float(vals[j])
            cells.append(fmt(v, structural_zero=zeros[j]))
            cls = "const" if zeros[j] else ("changed" if ch.changed(key, v) else "")
            attrs.append(f' class="{cls}" data-k="{key}" data-v="{v!r}"')
        vec = mathml_vector(cells, attrs=attrs)
        cols.append(f"<munder>{vec}<mrow>{_sub(name, i + 1)}</mrow></munder>")
    head = (f'<div><span class="rpr-l{i + 1}" style="color:{color}">Link {i + 1} '
            f"({color_name})</span>"
            f'<span class="note"> in frame {i + 1} · ω [rad/s], α [rad/s²], a [m/s²], '
            "f [N], τ [N·m]</span></div>")
    body = math_el("<mrow>" + "<mspace width=\"0.6em\"/>".join(cols) + "</mrow>", display=True)
    return f'<div class="entry">{head}<div style="overflow-x:auto">{body}</div></div>'


def _u_block(snap: Snapshot, ch: Changes, *, seed: bool = True) -> str:
    u, tau = snap.ne.u, snap.tau
    cells_u = [fmt(float(v)) for v in u]
    attrs_u = [f' class="{"changed" if ch.changed(f"u{n + 1}", float(v)) else ""}" '
               f'data-k="u{n + 1}" data-v="{float(v)!r}"' for n, v in enumerate(u)]
    cells_t = [fmt(float(v)) for v in tau]
    u_name = ("<mrow><mi>u</mi><mo>=</mo><mrow><mo>(</mo><msub><mi>τ</mi><mrow><mn>1</mn>"
              "<mo>,</mo><mi>y</mi></mrow></msub><mo>,</mo><mo>−</mo><msub><mi>f</mi><mrow>"
              "<mn>2</mn><mo>,</mo><mi>y</mi></mrow></msub><mo>,</mo><msub><mi>τ</mi><mrow>"
              "<mn>3</mn><mo>,</mo><mi>z</mi></mrow></msub><mo>)</mo></mrow></mrow>" if seed else
              "<mrow><msub><mi>u</mi><mi>i</mi></msub><mo>:</mo><mtext>the component of f_i or "
              "τ_i along joint i's axis</mtext></mrow>")
    inner = (f"<mrow><munder>{mathml_vector(cells_u, attrs=attrs_u)}<mi>u</mi></munder>"
             f"<mo>vs</mo><munder>{mathml_vector(cells_t)}"
             "<mrow><mi>τ</mi><mtext>(EL)</mtext></mrow></munder></mrow>")
    resid = snap.el_ne
    scale = max(1.0, float(np.abs(tau).max()))
    ok = resid <= 1e-9 * scale
    verdict = ('<span class="ok">agree to round-off</span>' if ok
               else '<span class="bad">disagree</span>')
    tag = "(25) vs (44)-(46)" if seed else "Euler-Lagrange vs Newton-Euler"
    return (f'<div class="entry"><div style="overflow-x:auto">{math_el(u_name, display=True)}'
            f'{math_el(inner, display=True)}</div>'
            f'<div>max |τ − u| = {num("el_ne", resid)} · {verdict}'
            f'<span class="tag">{tag}</span></div></div>')
