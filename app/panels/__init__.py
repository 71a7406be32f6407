"""The control panel's folders, built in the order the problem is solved.

Each module has ``build(session) -> None``: it adds one folder to ``session.client.gui``,
registers it with ``session.register_panel(name, folder)`` and draws through
``session.on_render`` (never from its input callbacks). A panel that other parts of the app talk
to is added to ``session.registry`` under its typed key (``app.tab.LESSONS``, ``CLASSROOM``,
``app.panels.export.EXPORT``). ``session`` is an ``app.tab.Tab``.
"""

from __future__ import annotations

import html
import sys
import traceback
from typing import TYPE_CHECKING

from app.panels import (
    classroom,
    dh_table,
    euler_lagrange,
    export,
    lessons,
    newton_euler,
    params,
    properties,
    simulation,
    state,
)

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["ORDER", "build_all"]

# (module, panel name) in display order.
ORDER = (
    (state, "state"),
    (params, "params"),
    (dh_table, "dh_table"),  # the arm's DH table: after its parameters, before its dynamics
    (euler_lagrange, "euler_lagrange"),
    (newton_euler, "newton_euler"),
    (properties, "properties"),
    (simulation, "simulation"),
    (lessons, "lessons"),
    (export, "export"),
    (classroom, "classroom"),  # follow the lecturer / lecturer's controls; after
    # the design's order so that students see the arm's State panel first
)


def build_all(session: Session) -> None:
    """Build every panel; one that fails is reported in its place, the others still work."""
    for module, name in ORDER:
        try:
            module.build(session)
        except Exception as e:
            print(f"[rpr-lab] panel {name} failed to build: {e!r}", file=sys.stderr)
            traceback.print_exc()
            # HTML, escaped: the error may quote text from the tab (markdown would render it)
            session.client.gui.add_html(f'<div class="rpr"><div class="msg">{html.escape(name)} '
                                        f"panel unavailable: {html.escape(str(e))}</div></div>")
