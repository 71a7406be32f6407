"""The symbolic derivation of an arm other than the seed's, for the panels' formula areas.

The seed's RPR shows the seed's own equations (``rpr_core.formulas``). Any other arm's formulas
come from ``rpr_core.derivation.derive_in_background``: seconds of sympy work on a small shared
pool (or a disk-cache hit). A panel asks ``DerivedFormulas.get(arm)`` from its update: the
first time it starts the derivation and returns None, the panel shows "deriving…" beside the live
numbers, and when the future completes it asks its tab for a display update
(``session.refresh``), whose render finds the result. Nothing here waits for the future, and no
lock is held while it runs.
"""

from __future__ import annotations

import html
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future

from app.format import scroll
from rpr_core.arm import Arm
from rpr_core.derivation import Derivation, derive_in_background

__all__ = ["DERIVING", "DerivedFormulas", "entry_keys", "formulas_html"]

DERIVING = ('<div class="rpr"><div class="note" data-derived="pending">deriving… (the numbers '
            "above are live already; the formulas appear here when sympy is done)</div></div>")


class DerivedFormulas:
    """One panel's view of the derivations: the arm last asked for, its future, and the
    display update asked for when it completes (module docstring)."""

    def __init__(self, refresh: Callable[[], None]) -> None:
        self._refresh = refresh
        self._lock = threading.Lock()  # the two fields below, changed together
        self._arm: Arm | None = None
        self._future: Future[Derivation] | None = None

    def get(self, arm: Arm) -> Derivation | BaseException | None:
        """``arm``'s derivation, the exception that ended it, or None while it runs."""
        with self._lock:
            new = arm != self._arm or self._future is None
            if new:
                self._arm = arm
                try:
                    self._future = derive_in_background(arm)
                except ValueError as e:
                    self._future = None
                    return e
            future = self._future
        if future is None:  # (set above; for the type checker)
            return None
        if new:  # outside the lock: a future done already calls back at once, in this thread
            future.add_done_callback(self._done)
        if not future.done():
            return None
        error = future.exception()
        return error if error is not None else future.result()

    def _done(self, future: Future[Derivation]) -> None:
        if future is self._future:  # (one read of a field: no lock needed)
            self._refresh()  # the next update finds the result


def _block(mathml: str, key: str) -> str:
    """One derived entry, scrolling sideways, tagged "derived" where the seed's shows its
    equation number."""
    tag = ('<span style="flex:none;opacity:.7;padding-left:.6em" class="tag">derived</span>')
    return ('<div style="display:flex;align-items:center;gap:.2em" '
            f'data-derived="{html.escape(key, quote=True)}">'
            f'<div style="flex:1;min-width:0;overflow-x:auto;overflow-y:hidden" '
            f'data-label="equation {html.escape(key, quote=True)}, derived">{mathml}</div>'
            f"{tag}</div>")


def formulas_html(result: Derivation | BaseException | None, keys: Iterable[str], *,
                  skip_zero: bool = False) -> str:
    """The entries ``keys`` of ``result`` as MathML blocks; "deriving…" while it runs; the
    error (escaped) if it failed. ``skip_zero`` leaves out entries that are exactly 0."""
    if result is None:
        return DERIVING
    if isinstance(result, BaseException):
        return ('<div class="rpr"><div class="msg">The symbolic derivation failed: '
                f"{html.escape(str(result))}</div></div>")
    blocks = []
    for key in keys:
        tex = result.latex.get(key)
        if tex is None or (skip_zero and tex.replace(" ", "").endswith("=0")):
            continue
        blocks.append(_block(result.mathml[key], key))
    if not blocks:
        return '<div class="rpr"><div class="note">All of them are 0 for this arm.</div></div>'
    return '<div class="rpr">' + scroll("".join(blocks)) + "</div>"


def entry_keys(prefix: str, n: int, *, dims: int, upper: bool = False) -> list[str]:
    """Entry keys of the derivation: ``entry_keys("d", 2, dims=2, upper=True)`` gives
    d11 d12 d22; ``dims=3`` gives c111 ... (Christoffel symbols)."""
    r = range(1, n + 1)
    if dims == 1:
        return [f"{prefix}{i}" for i in r]
    if dims == 2:
        return [f"{prefix}{i}{j}" for i in r for j in r if not upper or i <= j]
    return [f"{prefix}{i}{j}{k}" for i in r for j in r for k in r]
