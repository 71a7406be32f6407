"""Properties panel: eigenvalues of D (positive definite), the Ḋ − 2C skew-symmetry residual,
and the energies T, V, E (and, during a simulation, the energy balance)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.panels._live import Live, num, wrap
from app.snapshot import Snapshot

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["build"]


def _property_rows(snap: Snapshot) -> list[tuple[str, str, str]]:
    """D positive definite, Ḋ − 2C skew-symmetric, and the energies: (label, value, verdict)."""
    eig = snap.eig
    pd = bool(eig.min() > 0)
    scale = max(1.0, float(abs(snap.C).max()), float(abs(snap.D).max()))
    skew_ok = snap.skew <= 1e-10 * scale
    return [
        ("Eigenvalues of D(q)",
         " ".join(num(f"eig{i + 1}", float(v)) for i, v in enumerate(eig)),
         '<span class="ok">all > 0: D is positive definite</span>' if pd
         else '<span class="bad">not positive definite</span>'),
        ("max |N + Nᵀ|, N = Ḋ − 2C", num("skew", snap.skew),
         '<span class="ok">skew-symmetric to round-off</span>' if skew_ok
         else '<span class="bad">not skew-symmetric</span>'),
        ("Kinetic energy T = ½ q̇ᵀ D q̇", num("T", snap.T, unit="J"), ""),
        ("Potential energy V = P" + (", eq. (23)" if snap.arm.rpr is not None else ""),
         num("V", snap.V, unit="J"),
         '<span class="note">0 in the horizontal plane</span>'
         if not any(snap.arm.gravity) else ""),
        ("Total energy E = T + V", num("E", snap.E, unit="J"), ""),
    ]


def _energy_balance_rows(snap: Snapshot) -> list[tuple[str, str, str]]:
    """During a simulation: E(t) − E(0) = W − (lost at the end stops)."""
    sim = snap.sim
    return [
        ("Simulated time t", num("sim_t", sim.t, unit="s"), ""),
        ("E(t) − E(0)", num("dE", snap.E - sim.energy0, unit="J"), ""),
        ("Actuator work W = ∫ q̇ᵀτ dt", num("work", sim.work, unit="J"), ""),
        ("Lost at end stops", num("lost", sim.energy_lost, unit="J"),
         f'<span class="note">{sim.events} impact(s)</span>'),
        ("Balance E − E(0) − W + lost",
         num("balance", snap.E - sim.energy0 - sim.work + sim.energy_lost, unit="J"),
         '<span class="note">≈ 0: energy is accounted for</span>'),
    ]


def _table_html(rows: list[tuple[str, str, str]]) -> str:
    """A row per property, its verdict (if any) on a row of its own below."""
    body = "".join(f'<tr><th>{a}</th><td>{b}</td></tr>'
                   + (f'<tr><td colspan="2" class="l">{c}</td></tr>' if c else "")
                   for a, b, c in rows)
    return wrap(f"<table>{body}</table>")


def build(session: Session) -> None:
    gui = session.client.gui
    with gui.add_folder("Properties  eig D, Ḋ − 2C, energy", expand_by_default=False) as folder:
        live = Live(gui)
    session.register_panel("properties", folder)

    def render(snap: Snapshot, pushed: frozenset[str]) -> None:
        rows = _property_rows(snap)
        if snap.sim.active:
            rows += _energy_balance_rows(snap)
        live.set(_table_html(rows))

    session.on_render(render)
