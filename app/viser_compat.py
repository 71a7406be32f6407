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
- ``guard_gui_updates``: only what viser's own browser client sends reaches a tab's inputs.
  viser 1.1.1's ``GuiApi._handle_gui_updates`` sets any property a ``GuiUpdateMessage`` names
  (``min``, ``label``, ``update_cb`` ...) and casts the value with the input's type, raising (one
  logged traceback per message) when it cannot. Its browser only ever sends ``{"value": v}``.
  The guard replaces that handler on the tab's connection (``_websock_connection``
  ``register_handler`` / ``unregister_handler``, ``GuiApi._gui_input_handle_from_uuid``,
  ``handle._impl.value``) by one that drops any other update and any value that does not fit.
- ``start_viser``: a few files of the app's own (the math font, ``app/assets``) served by
  viser's HTTP server, from the page's origin. viser 1.1.1 serves only its client build
  directory and has no hook for more: its ``WebsockServer._background_worker`` hands a local
  ``viser_http_server`` to ``websockets.asyncio.server.serve(..., process_request=...)`` when the
  ``ViserServer`` is constructed. While the app constructs one, ``serve`` is wrapped (under a
  lock, and put back at once) so that that ``process_request`` answers the app's paths first
  and passes every other request to viser's.

Not here because it runs in the browser: ``app.theme.A11Y_SCRIPT`` adds the accessible names,
roles and keyboard access that viser 1.1.1's client leaves out, relying on its markup (folder
headers as ``.mantine-Paper-root`` with ``cursor: pointer`` before a body with ``aria-hidden``,
``.mantine-Slider-root`` ids that ``<label for>`` names, tabler icon classes);
tests/browser/test_accessibility.py fails when a viser client changes that.
"""

from __future__ import annotations

import gzip
import threading
import time
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["MAX_MESSAGE_BYTES", "MAX_RENDER_BYTES", "MAX_UPLOAD_BYTES", "WireGuard",
           "fits_value", "guard_gui_updates",
           "request_render", "start_viser"]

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
# Messages one connection may send per second, sustained, and in one burst: viser's browser sends
# at most one GUI update per 50 ms window and one camera message per frame; past the rate the
# connection is read more slowly (its own messages wait in its socket, nobody else's do).
MESSAGE_RATE = 240.0  # [1/s]
MESSAGE_BURST = 480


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
      too (viser ignores parts of a transfer it never saw start);
    - ``MESSAGE_RATE`` messages a second (``MESSAGE_BURST`` at once): ``delay(now)`` says how
      long to wait before reading the next one (a token bucket).
    """

    def __init__(self) -> None:
        self._uploads: dict[str, int] = {}  # transfer uuid -> bytes it may still bring
        self.dropped = 0  # messages refused so far
        self._tokens = float(MESSAGE_BURST)
        self._last: float | None = None

    def delay(self, now: float) -> float:
        """Seconds to wait before the next message may be read (0 within the rate); counts one
        message read at ``now`` (a monotonic clock [s])."""
        if self._last is not None:
            self._tokens = min(float(MESSAGE_BURST),
                               self._tokens + (now - self._last) * MESSAGE_RATE)
        self._last = now
        self._tokens -= 1.0
        return 0.0 if self._tokens >= 0.0 else -self._tokens / MESSAGE_RATE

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


# --- extra files on viser's HTTP server -----------------------------------------------------
_SERVE_LOCK = threading.Lock()  # one ViserServer constructed at a time while serve is wrapped
_CONTENT_TYPES = {".otf": "font/otf", ".woff2": "font/woff2", ".txt": "text/plain; charset=utf-8"}


def fits_value(current: Any, new: Any) -> bool:
    """True when viser's browser could have sent ``new`` for an input whose value is
    ``current``: the same kind (a bool for a checkbox or button, a string for text and
    dropdowns, a real number for sliders and number inputs, as many reals for vectors). NaN and
    infinities fit (the app refuses them inline, as for a typed value)."""
    def real(x: Any) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and (
            not isinstance(x, int) or abs(x) < 2**1023)

    if isinstance(current, bool):
        return isinstance(new, bool)
    if isinstance(current, str):
        return isinstance(new, str)
    if isinstance(current, (int, float)):
        return real(new)
    if isinstance(current, tuple):
        return (isinstance(new, (list, tuple)) and len(new) == len(current)
                and all(real(x) for x in new))
    return False  # uploads and anything else the browser never sets this way


def guard_gui_updates(client: Any) -> None:
    """Let only ``{"value": v}`` updates that fit their input reach ``client``'s GUI (module
    docstring). Call it once, when the tab connects, before its panels are built."""
    from viser import _messages

    gui = client.gui
    original = gui._handle_gui_updates
    inputs = gui._gui_input_handle_from_uuid

    async def checked(client_id: int, message: Any) -> None:
        updates = message.updates
        handle = inputs.get(message.uuid)
        if (handle is None or not isinstance(updates, dict) or set(updates) != {"value"}
                or not fits_value(handle._impl.value, updates["value"])):
            return
        await original(client_id, message)

    conn = client._websock_connection
    conn.unregister_handler(_messages.GuiUpdateMessage, original)
    conn.register_handler(_messages.GuiUpdateMessage, checked)


class _Files:
    """The app's files by URL path, read once, gzipped once (as viser serves its own)."""

    def __init__(self, files: Mapping[str, Path]) -> None:
        self._paths = {"/" + url.lstrip("/"): Path(p) for url, p in files.items()}
        self._cache: dict[tuple[str, bool], bytes] = {}
        self._lock = threading.Lock()

    def response(self, request: Any) -> Any:
        """A websockets ``Response`` for one of the app's paths, or None for any other."""
        path = request.path.partition("?")[0]
        source = self._paths.get(path)
        if source is None or request.headers.get("Upgrade") == "websocket":
            return None
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        use_gzip = "gzip" in request.headers.get("Accept-Encoding", "")
        with self._lock:
            body = self._cache.get((path, use_gzip))
            if body is None:
                raw = source.read_bytes()
                body = gzip.compress(raw) if use_gzip else raw
                self._cache[(path, use_gzip)] = body
        headers = Headers({
            "Content-Type": _CONTENT_TYPES.get(source.suffix.lower(), "application/octet-stream"),
            "Content-Length": str(len(body)),
            "Content-Encoding": "gzip" if use_gzip else "identity",
            # The file changes only with the app: a tab opened again takes it from its cache.
            "Cache-Control": "public, max-age=86400",
        })
        return Response(200, "OK", headers, body)


def start_viser(*, files: Mapping[str, Path], **kwargs: Any) -> Any:
    """``viser.ViserServer(**kwargs)`` whose HTTP server also serves ``files``.

    Parameters
    ----------
    files : mapping of str to Path
        URL path (``"/rpr-assets/x.otf"``) to the file answered for it (GET, same origin as the
        page). Every other request goes to viser's own handler, as before.
    **kwargs
        Passed to ``viser.ViserServer``.

    Raises ``RuntimeError`` if viser never called ``websockets.asyncio.server.serve`` with its
    HTTP handler (another viser: see the module docstring).
    """
    import viser
    import websockets.asyncio.server as ws_server

    extra = _Files(files)
    hooked: list[bool] = []

    with _SERVE_LOCK:
        original = ws_server.serve

        def serve(*args: Any, process_request: Any = None, **kw: Any) -> Any:
            name = getattr(process_request, "__name__", "")
            if process_request is not None and name == "viser_http_server" and not hooked:
                viser_handler = process_request

                def process_request(connection: Any, request: Any) -> Any:
                    response = extra.response(request)
                    return response if response is not None else viser_handler(connection,
                                                                                request)

                hooked.append(True)
            return original(*args, process_request=process_request, **kw)

        ws_server.serve = serve  # type: ignore[misc, assignment]
        try:
            server = viser.ViserServer(**kwargs)  # binds its port before it returns
        finally:
            ws_server.serve = original  # type: ignore[misc]
    if not hooked:
        server.stop()
        raise RuntimeError("viser's HTTP server did not take the app's files (viser "
                           f"{viser.__version__}; app.viser_compat.start_viser was written for "
                           "1.1.1)")
    return server
