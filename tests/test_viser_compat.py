"""app/viser_compat.py: the wire guard's limits, message by message, and the wait for viser's
sender (no server needed; tests/test_viser_version.py checks the internals on a real one)."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import msgspec
import pytest

from app.viser_compat import (
    MAX_MESSAGE_BYTES,
    MAX_RENDER_BYTES,
    MAX_UPLOAD_BYTES,
    WireGuard,
    wait_taken,
)

PART = 512 * 1024


def wire(kind: str, **fields: object) -> bytes:
    return msgspec.msgpack.encode({"type": kind, **fields})


def start(tid: str, size: int) -> bytes:
    return wire("FileTransferStartUpload", source_component_uuid="u", transfer_uuid=tid,
                filename="s.json", mime_type="application/json",
                part_count=-(-size // PART), size_bytes=size)


def part(tid: str, index: int, n: int) -> bytes:
    return wire("FileTransferPart", source_component_uuid="u", transfer_uuid=tid,
                part_index=index, content=b"x" * n)


def test_small_messages_pass() -> None:
    g = WireGuard()
    assert g.admit(wire("GuiUpdateMessage", uuid="a", updates={"value": 1.0}))
    assert g.admit(wire("ViewerCameraMessage", position=[0, 0, 1]))
    assert g.dropped == 0


def test_text_frames_and_oversized_messages_are_dropped() -> None:
    g = WireGuard()
    assert not g.admit("a text frame")
    big = wire("GuiUpdateMessage", uuid="a", updates={"value": "x" * MAX_MESSAGE_BYTES})
    assert not g.admit(big)
    assert not g.admit(b"\xc1" * (MAX_MESSAGE_BYTES + 1))  # not msgpack, and too large
    assert g.admit(b"\xc1" * 100)  # not msgpack, small: viser reports it
    assert g.dropped == 3


def test_render_replies_may_be_large_but_not_larger_than_the_cap() -> None:
    g = WireGuard()
    ok = wire("GetRenderResponseMessage", render_uuid="r", payload=b"p" * (8 * 1024 * 1024))
    assert g.admit(ok)
    too_big = wire("GetRenderResponseMessage", render_uuid="r",
                   payload=b"p" * (MAX_RENDER_BYTES + 1))
    assert not g.admit(too_big)


def test_an_honest_upload_passes_part_by_part() -> None:
    g = WireGuard()
    size = PART + 1000
    assert g.admit(start("t", size))
    assert g.admit(part("t", 0, PART))
    assert g.admit(part("t", 1, 1000))
    assert g._uploads == {}  # complete: nothing held
    assert g.admit(start("t2", MAX_UPLOAD_BYTES))  # the whole allowance is free again


def test_uploads_over_the_cap_and_lying_parts_are_dropped() -> None:
    g = WireGuard()
    assert not g.admit(start("huge", MAX_UPLOAD_BYTES + 1))
    assert not g.admit(part("huge", 0, 10))  # parts of a refused upload
    assert g.admit(start("a", MAX_UPLOAD_BYTES - 10))
    assert not g.admit(start("b", 11))  # the in-flight total would pass the cap
    assert not g.admit(start("a", 5))  # the same transfer twice
    liar = WireGuard()
    assert liar.admit(start("t", 100))
    assert not liar.admit(part("t", 0, 101))  # more than declared...
    assert not liar.admit(part("t", 1, 1))  # ...and nothing more of it afterwards
    assert not liar.admit(wire("FileTransferPart", transfer_uuid="t", content="text"))


@pytest.mark.parametrize("fields", [{"transfer_uuid": 5, "size_bytes": 10},
                                    {"transfer_uuid": "t", "size_bytes": -1},
                                    {"transfer_uuid": "t", "size_bytes": "10"}])
def test_malformed_upload_starts_are_dropped(fields: dict[str, object]) -> None:
    assert not WireGuard().admit(wire("FileTransferStartUpload", **fields))


def test_zero_byte_uploads_hold_nothing() -> None:
    g = WireGuard()
    assert g.admit(start("empty", 0))
    assert g._uploads == {}


def test_the_message_rate_is_a_token_bucket() -> None:
    from app.viser_compat import MESSAGE_BURST, MESSAGE_RATE

    g = WireGuard()
    waits = [g.delay(0.0) for _ in range(MESSAGE_BURST)]
    assert waits == [0.0] * MESSAGE_BURST  # a burst is read at once
    assert g.delay(0.0) == pytest.approx(1.0 / MESSAGE_RATE)  # then one per 1/RATE s
    assert g.delay(10.0) == 0.0  # an idle connection gets its burst back
    for _ in range(MESSAGE_BURST - 1):
        assert g.delay(10.0) == 0.0


@pytest.mark.parametrize("current, new, fits", [
    (False, True, True), (False, 1, False), (False, "true", False),
    ("light", "dark", True), ("light", 3, False), ("a", None, False),
    (0.5, 1, True), (0.5, 2.5, True), (0.5, float("nan"), True), (0.5, "1e5", False),
    (0.5, True, False), (0.5, [1.0], False), (0.5, 10**400, False),
    ((0.0, 0.0, 0.0), [1, 2.5, 3], True), ((0.0, 0.0, 0.0), [1, 2], False),
    ((0.0, 0.0, 0.0), ["a", 1, 2], False), ((0.0, 0.0, 0.0), 5, False),
    (None, {"name": "x"}, False),
])
def test_fits_value_takes_what_the_browser_could_send(current: object, new: object,
                                                      fits: bool) -> None:
    from app.viser_compat import fits_value

    assert fits_value(current, new) is fits


def _client_with_buffer(buffer: object) -> object:
    """A stand-in for a ``viser.ClientHandle`` whose connection has ``buffer``."""
    return SimpleNamespace(client_id=7, _websock_connection=SimpleNamespace(
        get_message_buffer=lambda: buffer))


def test_wait_taken_returns_once_the_sender_took_the_queued_messages() -> None:
    # viser's message buffer: the sender's cursor reaches the last queued message id late.
    buffer = SimpleNamespace(message_counter=10, generator_cursors={7: 3})
    taken = threading.Event()

    def take() -> None:
        taken.set()
        buffer.generator_cursors.update({7: 9})

    threading.Timer(0.05, take).start()
    t0 = time.monotonic()
    wait_taken(_client_with_buffer(buffer), timeout=120.0)
    assert taken.is_set()  # it waited for the sender ...
    assert time.monotonic() - t0 < 60.0  # ... and not for its (long) time limit


def test_wait_taken_does_not_wait_for_a_tab_that_is_gone() -> None:
    buffer = SimpleNamespace(message_counter=20, generator_cursors={})  # no cursor: gone
    t0 = time.monotonic()
    wait_taken(_client_with_buffer(buffer), timeout=120.0)
    wait_taken(SimpleNamespace(client_id=7), timeout=120.0)  # no message buffer at all
    assert time.monotonic() - t0 < 60.0
