"""Where the lab reaches past viser's public API, and why (written against viser 1.1.1).

- ``request_render``: a screenshot's reply as the raw bytes the browser sent. viser's own
  ``ClientHandle.get_render`` decodes the reply whatever its size, and the reply comes from the
  client: a PNG that declares a huge image would be decoded into a huge array before the app
  could look at it. Here the app gets the bytes, checks their length, and decodes them itself
  after checking the declared size (``app.export.pack.decode_render``). Uses
  ``ClientHandle._websock_connection`` (``register_handler``, ``unregister_handler``,
  ``queue_message``), ``viser._messages.GetRenderRequestMessage`` /
  ``GetRenderResponseMessage`` and ``ViserServer._connected_clients``, as viser's
  ``get_render`` does.
- ``WireGuard``: limits on what one connection may send, applied to the raw websocket messages
  before viser handles them (in ``app.classroom.fair_message_consumer``, which replaces
  ``viser.infra._infra._message_consumer``). viser 1.1.1 accepts any message up to 50 MiB and
  buffers an upload's parts in memory until the last one arrives, with no limit on the declared
  size or on the number of parts; a client could fill the server's memory. Uses the wire names
  of ``FileTransferStartUpload``, ``FileTransferPart`` and ``GetRenderResponseMessage``.
"""

from __future__ import annotations

import threading
import time
import uuid
from typing import Any

__all__ = ["MAX_MESSAGE_BYTES", "MAX_RENDER_BYTES", "MAX_UPLOAD_BYTES", "WireGuard",
           "request_render"]

# Largest screenshot reply accepted [bytes]: an uncompressed 3840×2160 RGBA frame is 33 MB and a
# PNG of the 3D view is far smaller; viser's websocket refuses messages over 50 MiB anyway.
MAX_RENDER_BYTES = 40 * 1024 * 1024
# Largest other message [bytes]: GUI updates and camera moves are a few hundred bytes; a text
# field holding 100 000 pasted characters is at most 400 kB.
MAX_MESSAGE_BYTES = 1024 * 1024
# Most bytes of uploads one connection may have in flight (the app's one upload is a state file
# of about 1 KB; the Export panel refuses anything over 64 KiB with a message).
MAX_UPLOAD_BYTES = 4 * 1024 * 1024
_UPLOAD_PART_BYTES = 512 * 1024 + 4096  # the client sends 512 KiB parts, plus the envelope


def request_render(client: Any, *, width: int, height: int, timeout: float) -> bytes:
    """Ask the browser of ``client`` for a PNG of its 3D view; return the reply's bytes.

    The camera is the tab's current one. Raises ``TimeoutError`` when no reply comes within
    ``timeout`` seconds, ``RuntimeError`` when the tab leaves, sends nothing or sends more than
    ``MAX_RENDER_BYTES``. The bytes are not decoded here.
    """
    from viser import _messages

    connection = client._websock_connection
    render_uuid = uuid.uuid4().hex
    done = threading.Event()
    reply: list[bytes] = []

    def on_reply(client_id: int, message: Any) -> None:
        del client_id
        if message.render_uuid == render_uuid and not done.is_set():
            payload = message.payload
            reply.append(payload if isinstance(payload, bytes) else b"")
            done.set()

    cam = client.camera
    px, py, pz = (float(v) for v in cam.position)
    qw, qx, qy, qz = (float(v) for v in cam.wxyz)
    connection.register_handler(_messages.GetRenderResponseMessage, on_reply)
    try:
        client.flush()
        connection.queue_message(_messages.GetRenderRequestMessage(
            "image/png", height=int(height), width=int(width), quality=80,
            position=(px, py, pz), wxyz=(qw, qx, qy, qz), fov=float(cam.fov),
            render_uuid=render_uuid))
        client.flush()
        deadline = time.monotonic() + timeout
        while not done.wait(timeout=0.1):
            if client.client_id not in client._viser_server._connected_clients:
                raise RuntimeError("the tab closed before it sent its screenshot")
            if time.monotonic() > deadline:
                raise TimeoutError(f"the browser sent no screenshot within {timeout:g} s")
    finally:
        connection.unregister_handler(_messages.GetRenderResponseMessage, on_reply)
    payload = reply[0]
    if not payload:
        raise RuntimeError("the browser could not capture its 3D view")
    if len(payload) > MAX_RENDER_BYTES:
        raise RuntimeError(f"the browser's screenshot is {len(payload)} bytes, more than the "
                           f"{MAX_RENDER_BYTES} accepted")
    return payload


class WireGuard:
    """What one connection may send (module docstring): ``admit(raw)`` is False for a message
    to drop unhandled.

    - a render reply of at most ``MAX_RENDER_BYTES``, any other message of at most
      ``MAX_MESSAGE_BYTES``;
    - uploads whose declared sizes add up to at most ``MAX_UPLOAD_BYTES`` while in flight, and
      whose parts never bring more bytes than declared. A refused upload's parts are dropped
      too (viser ignores parts of a transfer it never saw start).
    """

    def __init__(self) -> None:
        self._uploads: dict[str, int] = {}  # transfer uuid -> bytes it may still bring
        self.dropped = 0  # messages refused so far

    def admit(self, raw: bytes | str) -> bool:
        if not isinstance(raw, bytes):
            self.dropped += 1
            return False  # viser speaks binary msgpack only
        size = len(raw)
        if size <= MAX_MESSAGE_BYTES and b"FileTransfer" not in raw:
            return True  # the fast path: every GUI update, camera move and small reply
        ok = self._admit(raw, size)
        self.dropped += not ok
        return ok

    def _admit(self, raw: bytes, size: int) -> bool:
        import msgspec

        try:
            m = msgspec.msgpack.decode(raw)
        except Exception:
            return size <= MAX_MESSAGE_BYTES  # viser reports what it cannot read
        kind = m.get("type") if isinstance(m, dict) else None
        if kind == "GetRenderResponseMessage":
            return size <= MAX_RENDER_BYTES
        if kind == "FileTransferStartUpload":
            return self._start(m)
        if kind == "FileTransferPart":
            return size <= _UPLOAD_PART_BYTES and self._part(m)
        return size <= MAX_MESSAGE_BYTES

    def _start(self, m: dict[str, object]) -> bool:
        tid, declared = m.get("transfer_uuid"), m.get("size_bytes")
        if not isinstance(tid, str) or not isinstance(declared, int) or declared < 0:
            return False
        if tid in self._uploads or sum(self._uploads.values()) + declared > MAX_UPLOAD_BYTES:
            return False
        if declared:  # a zero-byte file has no parts to wait for
            self._uploads[tid] = declared
        return True

    def _part(self, m: dict[str, object]) -> bool:
        tid, content = m.get("transfer_uuid"), m.get("content")
        if not isinstance(tid, str) or tid not in self._uploads or not isinstance(content, bytes):
            return False
        left = self._uploads[tid] - len(content)
        if left < 0:
            del self._uploads[tid]  # it lied about its size: nothing more of it
            return False
        if left == 0:
            del self._uploads[tid]  # complete
        else:
            self._uploads[tid] = left
        return True
