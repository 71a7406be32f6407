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
"""

from __future__ import annotations

import threading
import time
import uuid
from typing import Any

__all__ = ["MAX_RENDER_BYTES", "request_render"]

# Largest screenshot reply accepted [bytes]: an uncompressed 3840×2160 RGBA frame is 33 MB and a
# PNG of the 3D view is far smaller; viser's websocket refuses messages over 50 MiB anyway.
MAX_RENDER_BYTES = 40 * 1024 * 1024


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
