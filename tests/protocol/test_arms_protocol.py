"""Any arm over viser's websocket protocol (no browser): the Arm dropdown switches the tab's arm
and every panel follows (the derived formulas arrive after "deriving…"); a state link carrying
an arm opens it, a custom one is offered in the dropdown; the Simulation panel plays a PD
controller on an arm of two joints with its n-number inputs."""

from __future__ import annotations

import re
import time
from typing import Any

import numpy as np
import pytest
from viser_client import ProtocolClient

from app.panels.params import PLANES
from app.panels.simulation import SOURCE_LABELS
from rpr_core import Arm
from rpr_core.lab_state import LabState


@pytest.fixture
def tab(lab: Any) -> Any:
    before = {s.client_id for s in lab.sessions}
    client = ProtocolClient(lab.url)
    deadline = time.monotonic() + 60
    session = None
    while session is None and time.monotonic() < deadline:
        new = [s for s in lab.sessions if s.client_id not in before and s.ready]
        session = new[0] if new else None
        time.sleep(0.02)
    assert session is not None
    client.find("Arm", timeout=60)
    session.wait_idle(30)
    yield client, session
    client.close()


def _shown_value(client: Any, key: str) -> float | None:
    """The live number ``key`` of a shown HTML component (the seed's RPR's blocks keep their
    content while hidden)."""
    pat = re.compile(rf'data-k="{re.escape(key)}"[^>]*?data-v="([^"]+)"')
    with client._lock:
        for c in client.components.values():
            content = c.props.get("content")
            if isinstance(content, str) and c.props.get("visible", True) is not False:
                m = pat.search(content)
                if m:
                    return float(m.group(1))
    return None


def _set(client: Any, label: str, value: Any) -> None:
    client.set_value(client.find(label), value)
    time.sleep(0.07)  # a browser sends changes to different inputs >= 50 ms apart


def test_the_dropdown_switches_the_arm_and_the_formulas_arrive(tab: Any) -> None:
    client, session = tab
    for name in ("planar-rr", "cylindrical-rpp"):
        arm = Arm.preset(name)
        _set(client, "Arm", name)
        client.wait_for(lambda arm=arm: session.state.arm == arm, 20, name)
        q = np.array(session.state.q)
        tau = arm.inverse_dynamics(q, np.zeros(arm.n), np.zeros(arm.n))
        n = arm.n
        client.wait_for(lambda n=n, tau=tau: (v := _shown_value(client, f"tau{n}")) is not None
                        and abs(v - tau[-1]) <= 1e-9 * max(1.0, abs(tau[-1])), 30,
                        f"τ{n} of {name}")
        client.wait_for(lambda n=n: client.html_containing(f'data-derived="d{n}{n}"'), 120,
                        f"the derived d{n}{n} of {name}")
        client.wait_for(lambda n=n: client.html_containing(f'data-derived="ne_tau{n}"'), 120,
                        f"the derived Newton-Euler of {name}")
    assert session.errors == []


def test_a_state_link_with_an_arm_opens_it_and_a_custom_one_is_offered(tab: Any) -> None:
    client, session = tab
    custom = Arm.preset("planar-rrr").replace(name="my three links")
    link = LabState(arm=custom, q=(0.1, 0.2, 0.3)).to_query()
    session.apply(LabState.from_query(link))
    arm_input = client.find("Arm")
    client.wait_for(lambda: client.component(arm_input).value == "custom: my three links", 20,
                    "the dropdown to show the custom arm")
    assert "custom: my three links" in client.component(arm_input).props.get("options", ())
    assert session.wait_idle(30).state.q == (0.1, 0.2, 0.3)
    _set(client, "Arm", "rpr")
    client.wait_for(lambda: session.state == LabState(view=session.state.view), 20, "the RPR")
    _set(client, "Arm", "custom: my three links")  # still on offer
    client.wait_for(lambda: session.state.arm == custom, 20, "the custom arm back")


def test_a_pd_controller_plays_on_an_arm_of_two_joints(tab: Any) -> None:
    client, session = tab
    _set(client, "Arm", "planar-rr")
    client.wait_for(lambda: session.state.arm.name == "planar-rr", 20, "planar-rr")
    session.wait_idle(30)
    _set(client, "Torque source", SOURCE_LABELS["pd"])
    q_ref = next(uid for uid, c in client.components.items()
                 if str(c.props.get("label", c.label)).startswith("q_ref [rad, rad]"))
    client.set_value(q_ref, "0.5, -0.25")
    client.wait_for(lambda: session.simulation_spec.get("q_ref") == [0.5, -0.25], 20,
                    "the spec with the typed q_ref")
    client.set_value(q_ref, "1, 2, 3")  # three numbers for two joints: refused inline
    client.wait_for(lambda: client.html_containing("type 2 numbers"), 20, "the message")
    assert session.simulation_spec.get("q_ref") == [0.5, -0.25]
    client.set_value(q_ref, "0.5, -0.25")
    time.sleep(0.1)
    _set(client, "Run", "Play")
    client.wait_for(lambda: session.simulation_time > 1.0, 120, "a second of simulated time")
    _set(client, "Run", "Pause")
    snap = session.wait_idle(30)
    assert snap.sim.active and not snap.sim.running and snap.sim.error is None
    assert len(snap.state.q) == 2 and abs(snap.state.q[0]) > 0.05  # it moved toward q_ref
    assert session.history.arrays()["q"].shape[1] == 2
    assert session.errors == []


def _marks(client: Any, label: str) -> list[tuple[float, Any]]:
    props = client.component(client.find(label)).props
    return [(m["value"], m["label"]) for m in props.get("_marks") or ()]


def test_the_sliders_take_the_marks_of_each_arms_joints(tab: Any) -> None:
    """An angle's slider is marked −π, 0, π; a length's its stroke; after a switch, the client
    has each slider's new marks (the SCARA's q₃ is its quill's stroke, not the RPR's q₃ angle)."""
    client, session = tab
    assert _marks(client, "q₂ [m]") == [(0.0, "0"), (0.4, "0.4")]  # the RPR's stroke
    session.set_arm(Arm.preset("scara"))
    lo, hi = Arm.preset("scara").limits[2]
    client.wait_for(lambda: _marks(client, "q₃ [m]") == [(lo, f"{lo:g}"), (hi, f"{hi:g}")])
    client.wait_for(lambda: [label for _, label in _marks(client, "q₂ [rad]")]
                    == ["−π", "0", "π"])
    session.set_arm(Arm.preset("rpr"))
    client.wait_for(lambda: _marks(client, "q₂ [m]") == [(0.0, "0"), (0.4, "0.4")])


def _shown(client: Any, uuid: str) -> bool:
    """Whether a component is visible with every folder it sits in."""
    with client._lock:
        while uuid in client.components:
            c = client.components[uuid]
            if c.props.get("visible", True) is False:
                return False
            uuid = c.container
    return True


@pytest.mark.parametrize("name", ["planar-rr", "scara"])
def test_a_server_started_on_another_arm_shows_no_seed_equation_numbers(name: str) -> None:
    """``rpr-lab --arm NAME``: the panels show the arm's own (derived) blocks from the first
    frame; nothing visible cites the seed's equation numbers, which are the RPR's."""
    from app.config import ServerConfig
    from app.server import LabServer

    server = LabServer(ServerConfig(port=0, arm=Arm.preset(name))).start()
    try:
        with ProtocolClient(server.url) as client:
            client.find("Arm", timeout=60)
            client.wait_for(lambda: any(s.ready for s in server.sessions), timeout=60)
            next(s for s in server.sessions if s.ready).wait_idle(30)
            with client._lock:
                seed = [c.label for c in client.components.values()
                        if re.search(r"eqs?\. \(\d", c.label or "") and _shown(client, c.uuid)]
            assert seed == []
    finally:
        server.stop()


def test_the_seeds_parameter_buttons_clicked_on_another_arm_change_nothing(tab: Any,
                                                                          capfd: Any) -> None:
    """A client may click "Default parameters" (hidden while the arm is not the seed's) or
    turn the plane of motion anyway: the arm and its state stay, the panel says why, and the
    server logs no traceback (the fuzz test found the click on the button)."""
    client, session = tab
    reset, plane = client.find("Default parameters"), client.find("Plane of motion")
    session.set_arm(Arm.preset("planar-rr"))
    session.wait_idle(30)
    before = session.state
    client.click(reset)
    client.set_value(plane, PLANES[1])
    time.sleep(0.5)
    session.wait_idle(30)
    assert session.state == before
    said = client.html_containing("is not the seed")
    assert len(said) == 1 and "the arm &#x27;planar-rr&#x27; is not the seed" in said[0], said
    err = capfd.readouterr().err
    assert "Traceback" not in err, err[-2000:]
