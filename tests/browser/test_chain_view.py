"""Arms other than the seed's in the 3D view: a planar RR, a cylindrical RPP and a SCARA, each
opened from a state link on a laptop, are framed in the part of the view that the control panel
leaves free (projected through the browser's own camera, as tests/browser/test_devices.py
measures it), and their screenshots are saved (test-artifacts/chain-<arm>.png).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_devices import _PROJECT, _framed, _free_rect, _wait, browser  # noqa: F401  (a fixture)

from app.geometry import chain_geometry
from rpr_core import Arm
from rpr_core.lab_state import LabState

pytestmark = pytest.mark.browser

LAPTOP = {"width": 1366, "height": 768}
NOTES = Path("/work/wt/notes")  # copies for the people working on the lab, when it exists
ARMS = ("planar-rr", "cylindrical-rpp", "scara")


def _state(name: str) -> LabState:
    """The arm off its home pose, moving, so that every layer has something to show."""
    arm = Arm.preset(name)
    q = [0.5 if j.type == "R" else 0.6 * (hi - lo) + lo
         for j, (lo, hi) in zip(arm.joints, ((lim or (0.0, 0.0)) for lim in arm.limits))]
    st = LabState(arm=arm)
    return st.replace(q=tuple(q), qd=tuple([0.4] * arm.n), qdd=tuple([0.8] * arm.n))


def _arm_points(state: LabState) -> np.ndarray:
    """Every drawn point of the arm, padded by 4 cm each way (the links' thickness)."""
    pts = chain_geometry(state.arm, state.q).points()
    pad = 0.04 * np.concatenate([np.eye(3), -np.eye(3)])
    return np.array([p + d for p in pts for d in pad])


def _open(chromium: Any, lab_server: Any, state: LabState) -> tuple[Any, Any, Any]:
    ctx = chromium.new_context(viewport=LAPTOP)
    before = {s.client_id for s in lab_server.sessions}
    page = ctx.new_page()
    page.set_default_timeout(90_000)
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(f"{lab_server.url}?fixedDpr=0.5&{state.to_query()}")
    _wait(lambda: any(s.client_id not in before and s.ready for s in lab_server.sessions), 60,
          "a session for the new tab")
    session = next(s for s in lab_server.sessions if s.client_id not in before)
    # The export panel's page script hands the link to the session once the page is up.
    _wait(lambda: session.state.arm == state.arm, 60, "the state link's arm")
    _framed(page, session, timeout=60)
    page.wait_for_timeout(1500)
    assert errors == [], errors
    return ctx, page, session


@pytest.mark.parametrize("name", ARMS)
def test_any_arm_is_framed_in_the_free_view(name, browser, lab_server, artifacts_dir):  # noqa: F811
    state = _state(name)
    ctx, page, session = _open(browser, lab_server, state)
    try:
        assert session.scene._chain is not None and session.scene._chain.arm == state.arm
        shot = artifacts_dir / f"chain-{name}.png"
        page.screenshot(path=str(shot))
        if NOTES.is_dir():
            shutil.copy(shot, NOTES / f"chain-{name}.png")
        _, free = _free_rect(page)
        xy = np.array(page.evaluate(_PROJECT, _arm_points(session.state).tolist()))
        (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
        assert free[0] <= x0 and x1 <= free[2] and free[1] <= y0 and y1 <= free[3], (
            name, (x0, y0, x1, y1), free)
        share = max((x1 - x0) / (free[2] - free[0]), (y1 - y0) / (free[3] - free[1]))
        print(f"{name}: arm {x1 - x0:.0f}x{y1 - y0:.0f} px, {share:.2f} of the free view")
        assert share >= 0.25, (name, share)
    finally:
        ctx.close()
