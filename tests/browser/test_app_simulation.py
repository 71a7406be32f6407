"""Simulation in the browser: play, pause, step, reset; sliders and panels follow; bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rpr_core

pytestmark = pytest.mark.browser
pytest.importorskip("rpr_core.simulation")


def _sim_time(lp) -> float:
    return lp.read("sim_time")


def test_simulation_runs_pauses_and_resets(shared_lab_page, artifacts_dir):
    lp = shared_lab_page
    lp.open_folder("Simulation", probe='button:has-text("Play")')
    lp.button("Play").click()
    # Released from rest with the arm horizontal, gravity pulls q1 down.
    lp.wait_for(lambda: lp.read_text("sim_state") == "playing", what="playing")
    lp.wait_for(lambda: _sim_time(lp) > 0.3, timeout=20, what="t > 0.3 s")
    lp.wait_for(lambda: lp.session.state.q[0] < -0.01, what="the arm to fall")
    # The sliders follow the simulated state.
    lp.wait_for(lambda: float(lp.slider_thumb("q₁ [rad]").get_attribute("aria-valuenow")) < 0,
                what="q1 slider to follow")
    lp.button("Pause").click()
    lp.wait_for(lambda: lp.read_text("sim_state") == "paused", what="paused")
    t_paused = _sim_time(lp)
    q_paused = lp.session.state.q
    lp.page.wait_for_timeout(600)
    assert _sim_time(lp) == t_paused
    assert lp.session.state.q == q_paused
    # The panels show the simulated state: g(q) at the paused q, as rpr_core computes it.
    g = rpr_core.gravity_vector(np.array(q_paused), lp.session.state.params)
    lp.wait_shown("g1", g[0])
    assert lp.page.locator(".uplot").count() >= 2
    lp.page.screenshot(path=str(artifacts_dir / "app-simulation-paused.png"))
    # One step advances one frame.
    lp.button("Step").click()
    lp.wait_for(lambda: _sim_time(lp) > t_paused, what="a step")
    assert lp.read_text("sim_state") == "paused"
    lp.button("Reset").click()
    lp.wait_for(lambda: lp.read_text("sim_state") == "stopped", what="stopped")
    assert lp.session.state.q == (0.0, 0.0, 0.0)
    assert lp.session.state.qd == (0.0, 0.0, 0.0)
    lp.wait_shown("g1", rpr_core.gravity_vector(np.zeros(3), lp.session.state.params)[0])
    assert lp.errors == []
    assert lp.session.errors == []


def test_end_stop_notification_and_energy_balance(shared_lab_page):
    lp = shared_lab_page
    s = lp.session
    # Horizontal plane, spinning: q2 is flung outward onto its outer stop.
    s.set_params(s.state.params.replace(g=0.0))
    s.set_state(q=(0.0, 0.2, 0.0), qd=(4.0, 0.0, 0.0))
    # Settle first, so that no snapshot or notification of an earlier simulation is read below.
    assert s.wait_idle().sim.events == 0
    # Seen by an observer of the page, not by counting toasts: a toast closes by itself after a
    # few seconds, and one of an earlier test may close as this one opens.
    lp.page.evaluate("""() => { window.__stopToast = false;
        new MutationObserver((changes) => { for (const c of changes) for (const n of c.addedNodes)
            if ((n.textContent || "").includes("q2 hit its outer stop")) window.__stopToast = true;
        }).observe(document.body, { childList: true, subtree: true }); }""")
    s.start_simulation({"source": "free"})
    lp.wait_for(lambda: s.last_snapshot.sim.events >= 1, timeout=60, what="an end-stop event")
    lp.wait_for(lambda: lp.page.evaluate("() => window.__stopToast"), timeout=60,
                what="the end-stop notification")
    s.pause_simulation()
    snap = s.wait_idle()
    assert snap.sim.events >= 1 and snap.sim.energy_lost > 0
    # E(t) − E(0) = W − lost, with W = 0 for free motion.
    assert math.isclose(snap.E - snap.sim.energy0, -snap.sim.energy_lost, abs_tol=1e-6)
    assert s.state.q[1] == pytest.approx(s.state.params.q2_max)
    s.reset_simulation()


def test_bad_torque_input_is_shown_and_nothing_breaks(shared_lab_page):
    lp = shared_lab_page
    with pytest.raises(ValueError, match="Kp must be >= 0"):
        lp.session.start_simulation({"source": "pd", "q_ref": [0, 0, 0], "Kp": [-1, 0, 0],
                                     "Kd": [0, 0, 0]})
    assert not lp.session.simulating
    with pytest.raises(ValueError, match="source must be one of"):
        lp.session.start_simulation({"source": "telekinesis"})
    # The tab still works.
    lp.session.set_state(q=(0.2, 0.0, 0.0))
    lp.wait_shown("g1", rpr_core.gravity_vector(np.array([0.2, 0, 0]),
                                                lp.session.state.params)[0])
    assert lp.session.errors == []
