"""The wire guard (app/viser_compat.py WireGuard) on a running lab: uploads over the cap and
oversized messages are dropped before viser buffers them, an honest state file still loads,
and the tab goes on working."""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterator
from typing import Any

import pytest
from viser_client import ProtocolClient

from app.viser_compat import MAX_MESSAGE_BYTES, MAX_UPLOAD_BYTES
from rpr_core.lab_state import LabState

UPLOAD_LABEL = "Load a state file"
Q1 = "q₁ [rad]"
PART = 512 * 1024


@pytest.fixture
def tab(lab: Any) -> Iterator[tuple[ProtocolClient, Any]]:
    before = {s.client_id for s in lab.sessions}
    client = ProtocolClient(lab.url)
    try:
        client.find(UPLOAD_LABEL)
        session = next(s for s in lab.sessions if s.client_id not in before)
        session.wait_idle()
        yield client, session
    finally:
        client.close()


def upload(client: ProtocolClient, content: bytes, *, declared: int | None = None,
           keep_last: bool = False) -> str:
    """Send ``content`` the way the browser's upload button does (512 KiB parts); with
    ``keep_last`` the last part is never sent, so the server would hold the others forever."""
    tid = uuid.uuid4().hex
    button = client.find(UPLOAD_LABEL)
    parts = [content[i:i + PART] for i in range(0, len(content), PART)]
    client.send({"type": "FileTransferStartUpload", "source_component_uuid": button,
                 "transfer_uuid": tid, "filename": "state.json",
                 "mime_type": "application/json", "part_count": len(parts),
                 "size_bytes": len(content) if declared is None else declared})
    for i, p in enumerate(parts[:-1] if keep_last else parts):
        client.send({"type": "FileTransferPart", "source_component_uuid": button,
                     "transfer_uuid": tid, "part_index": i, "content": p})
    return tid


def buffered_uploads(lab: Any) -> int:
    """Bytes viser holds for uploads not finished yet, over every tab."""
    total = 0
    for client in lab.viser.get_clients().values():
        for st in client.gui._current_file_upload_states.values():
            total += sum(len(p) for p in st["parts"].values())
    return total


def test_uploads_over_the_cap_are_never_buffered(lab: Any, tab: Any) -> None:
    client, session = tab
    before = session.state
    upload(client, b" " * (MAX_UPLOAD_BYTES + 2 * PART), keep_last=True)  # too large
    upload(client, b" " * (4 * PART), declared=100, keep_last=True)  # lies about its size
    time.sleep(1.0)  # viser 1.1.1 alone holds 5.5 MiB here until the tab closes
    assert buffered_uploads(lab) == 0
    assert session.state == before
    # An honest state file still loads, on the same connection.
    want = LabState(q=(0.25, 0.1, -0.5))
    upload(client, want.to_json().encode())
    deadline = time.monotonic() + 10
    while session.state.q != want.q and time.monotonic() < deadline:
        time.sleep(0.02)
    assert session.state.q == want.q


def test_an_oversized_gui_update_is_dropped_and_the_tab_goes_on(lab: Any, tab: Any) -> None:
    client, session = tab
    q1 = client.find(Q1)
    client.send({"type": "GuiUpdateMessage", "uuid": client.find("Type q"),
                 "updates": {"value": "1, 0.1, 0 " + "x" * MAX_MESSAGE_BYTES}})
    client.set_value(q1, 0.5)
    deadline = time.monotonic() + 10
    while session.state.q[0] != 0.5 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert session.state.q[0] == 0.5
    assert session.errors == []


def test_only_value_updates_that_fit_reach_an_input(lab: Any, tab: Any) -> None:
    """viser's browser sends only {"value": v}; anything else is dropped before viser sets it."""
    client, session = tab
    q1 = client.find(Q1)
    handle = session.client.gui._gui_input_handle_from_uuid[q1]
    label, before = handle.label, session.state.q[0]
    for updates in ({"label": "<b>x</b>"}, {"update_cb": "x"}, {"min": 5.0},
                    {"value": "not a number"}, {"value": [1, 2]}, {"value": True},
                    {"value": 0.7, "label": "y"}, {}, "not a dict"):
        client.send({"type": "GuiUpdateMessage", "uuid": q1, "updates": updates})
    client.set_value(q1, 0.3)  # and a real move still arrives
    deadline = time.monotonic() + 10
    while session.state.q[0] != 0.3 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert before != 0.3 and session.state.q[0] == 0.3
    assert handle.label == label and callable(handle._impl.update_cb[0])
    assert handle.min < 0.0
    assert session.errors == []
