"""app/panels/dh_table.py without a browser: the table of every preset reads back to the same arm,
a refused table is shown inline (escaped) and keeps the previous arm, Add / Remove stay in 1..4,
an arm loads from JSON text and downloads as JSON."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace
from typing import Any

import pytest
from fake_gui import FakeGui
from hostile_text import PAYLOADS, assert_inert

from app.panels import dh_table
from app.panels.dh_table import DEFAULT_ROW, EDITED, arm_from_rows, rows_of
from rpr_core import Arm
from rpr_core.lab_state import LabState


@pytest.mark.parametrize("name", Arm.presets())
def test_every_presets_table_reads_back_to_the_same_arm(name):
    arm = Arm.preset(name)
    rows = rows_of(arm)
    assert len(rows) == arm.n
    again = arm_from_rows(rows, arm)
    assert again.name == name + EDITED
    assert again.replace(name=name).to_dict() == arm.to_dict()


def test_angles_are_shown_in_degrees_and_stored_in_radians():
    arm = Arm.preset("scara")
    assert rows_of(arm)[1].alpha_deg == pytest.approx(180.0)
    rows = rows_of(arm)
    rows[0] = dh_table.Row(**{**rows[0].__dict__, "theta_deg": 30.0})
    assert arm_from_rows(rows, arm).joints[0].theta == pytest.approx(math.pi / 6)


@pytest.mark.parametrize("change, says", [
    ({"mass": -1.0}, "links[0].mass"),
    ({"type": "X"}, "joints[0].type"),
    ({"com": "1, 2"}, "links[0].com"),
    ({"inertia": "1, 1, 1"}, "links[0].inertia"),
    ({"inertia": "-1, 1, 1, 0, 0, 0"}, "links[0].inertia"),
    ({"stroke": "0, 0.4"}, "limits[0]"),  # a revolute joint has no stroke
    ({"a": math.inf}, "joints[0].a"),
])
def test_a_bad_row_is_a_value_error_naming_its_field(change, says):
    arm = Arm.preset("planar-rr")
    rows = rows_of(arm)
    rows[0] = dh_table.Row(**{**rows[0].__dict__, **change})
    with pytest.raises(ValueError) as e:
        arm_from_rows(rows, arm)
    assert says in str(e.value)


class _Session:
    def __init__(self, arm: Arm) -> None:
        self.client = SimpleNamespace(gui=FakeGui(unique=True), downloads=[])
        self.client.send_file_download = (
            lambda name, data, **kw: self.client.downloads.append((name, data)))
        self.state = LabState(arm=arm)
        self.renderers: list[Any] = []

    def register_panel(self, name: str, folder: Any) -> None:
        assert name == "dh_table"

    def on_render(self, cb: Any) -> None:
        self.renderers.append(cb)

    def set_arm(self, arm: Arm, *, keep_state: bool = False) -> None:
        self.state = self.state.replace(arm=arm)
        for r in self.renderers:  # what the update thread does next
            r(SimpleNamespace(arm=arm), frozenset({"arm"}))


@pytest.fixture
def panel() -> _Session:
    session = _Session(Arm.preset("planar-rr"))
    dh_table.build(session)  # type: ignore[arg-type]
    return session


def _msg(session: _Session) -> str:
    return "".join(h.content for h in session.client.gui.html if "data-dh-error" in h.content)


def _rows_shown(session: _Session) -> int:
    gui = session.client.gui
    return sum(gui.folders[f"Joint {k}"].visible for k in range(1, 5))


def test_a_bad_cell_is_shown_inline_and_keeps_the_arm_then_a_good_one_applies(panel):
    gui = panel.client.gui
    before = panel.state.arm
    gui.by_label["Mass 1 [kg]"].value = -2.0
    gui.by_label["Apply"].fire()
    assert "links[0].mass must be &gt; 0" in _msg(panel) and "previous arm is kept" in _msg(panel)
    assert panel.state.arm == before
    gui.by_label["Mass 1 [kg]"].value = 3.5
    gui.by_label["a2 [m]"].value = 0.25
    gui.by_label["Apply"].fire()
    assert _msg(panel) == ""
    arm = panel.state.arm
    assert arm.links[0].mass == 3.5 and arm.joints[1].a == 0.25 and arm.name == "planar-rr" + EDITED


@pytest.mark.parametrize("name", list(PAYLOADS))
def test_hostile_text_in_a_cell_is_escaped(panel, name):
    gui = panel.client.gui
    before = panel.state.arm
    gui.by_label["COM 2 [m]"].value = PAYLOADS[name]
    gui.by_label["Apply"].fire()
    assert panel.state.arm == before and "links[1].com" in _msg(panel)
    assert_inert(_msg(panel))


def test_add_and_remove_joints_stay_within_one_to_four(panel):
    gui = panel.client.gui
    group = gui.by_label["Joints"]
    assert _rows_shown(panel) == 2
    for expected in (3, 4, 4):
        group.fire("Add joint")
        assert _rows_shown(panel) == expected
    assert "at most 4 joints" in _msg(panel)
    assert gui.by_label["a4 [m]"].value == DEFAULT_ROW.a  # a new row starts from the default
    gui.by_label["Apply"].fire()
    assert panel.state.arm.n == 4 and panel.state.arm.types == "RRRR"
    for expected in (3, 2, 1, 1):
        group.fire("Remove last joint")
        assert _rows_shown(panel) == expected
    assert "at least 1 joint" in _msg(panel)
    gui.by_label["Apply"].fire()
    assert panel.state.arm.n == 1


def test_another_arm_refills_the_table(panel):
    panel.set_arm(Arm.preset("scara"))
    gui = panel.client.gui
    assert _rows_shown(panel) == 4
    assert gui.by_label["Type 3"].value == "P" and gui.by_label["Stroke 3 [m]"].value == "0, 0.2"
    assert gui.by_label["α2 [deg]"].value == pytest.approx(180.0)


def test_arm_json_loads_and_downloads(panel):
    gui = panel.client.gui
    for bad, says in (("{not json", "not valid JSON"), ("[" * 100_000, "arm JSON"),
                      ('{"joints": []}', "links"), ('{"bogus": 1}', "bogus")):
        gui.by_label["Arm JSON text"].value = bad
        gui.by_label["Load arm JSON"].fire()
        assert says in _msg(panel) and panel.state.arm == Arm.preset("planar-rr")
    arm = Arm.preset("cartesian-ppp").replace(name="boxy")
    gui.by_label["Arm JSON text"].value = arm.to_json()
    gui.by_label["Load arm JSON"].fire()
    assert panel.state.arm == arm and _msg(panel) == ""
    gui.by_label["Download arm JSON"].fire()
    (name, data), = panel.client.downloads
    assert name == "boxy.json" and Arm.from_dict(json.loads(data)) == arm
