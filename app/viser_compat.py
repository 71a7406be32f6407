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
  before viser handles them (in ``fair_message_consumer``, below). viser 1.1.1 accepts any
  message up to 50 MiB and buffers an upload's parts in memory until the last one arrives,
  with no limit on the declared size or on the number of parts; a client could fill the
  server's memory. Uses the wire names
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
- ``wait_taken``: the display's two message windows (``app.session``). viser 1.1.1's client
  applies a window that touches the scene only at its next WebGL frame, and holds back with it
  any window not yet taken by the sender; the session waits until the sender has taken the
  numbers' window before it starts the scene's. viser has no public "sent" signal: this reads
  the per-connection cursor of the message buffer (``ClientHandle._websock_connection``
  ``get_message_buffer()``, ``AsyncMessageBuffer.message_counter`` and
  ``.generator_cursors[client_id]``).
- ``client_address``: the IP address a client connected from (where the classroom hub counts
  wrong tokens), which viser 1.1.1 does not expose: ``ClientHandle._viser_server``
  ``._websock_server._live_connections[client_id].remote_address``.
- ``fair_message_consumer`` and ``CoalescingExecutor``, installed by
  ``install_input_coalescing``: bounded work per tab under input storms. viser 1.1.1's
  ``viser.infra._infra._message_consumer`` handles every buffered message of one connection
  before serving another, and its ``ViserServer._thread_executor`` (read by each
  ``ClientHandle`` when it is created) queues one callback run per GUI message in a pool that
  every tab shares. The consumer is replaced (same signature; viser looks it up by name for
  each connection; uses ``Message.deserialize``), the executor wrapped (reads
  ``GuiEvent.client_id`` and ``.target``).

- ``set_slider_marks``: a slider's marks changed after it is made (the State panel's sliders
  take the marks of each arm's joints: ±π for an angle, the stroke for a length). viser 1.1.1
  takes ``marks`` only in ``add_slider``; its handle keeps them in the private prop ``_marks``
  (a tuple of ``viser._messages.GuiSliderMark``), which an assignment sends like any prop.

Not here because it runs in the browser: ``app.theme.A11Y_SCRIPT`` adds the accessible names,
roles and keyboard access that viser 1.1.1's client leaves out, relying on its markup (folder
headers as ``.mantine-Paper-root`` with ``cursor: pointer`` before a body with ``aria-hidden``,
``.mantine-Slider-root`` ids that ``<label for>`` names, tabler icon classes);
tests/browser/test_accessibility.py fails when a viser client changes that.
"""

from __future__ import annotations

import asyncio
import gzip
import inspect
import ipaddress
import sys
import threading
import time
import uuid
from collections.abc import Callable, Mapping
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import msgspec
import viser
import websockets.asyncio.server as ws_server
from viser import _messages
from viser.infra import _infra
from websockets.datastructures import Headers
from websockets.http11 import Response

__all__ = ["MAX_MESSAGE_BYTES", "MAX_RENDER_BYTES", "MAX_UPLOAD_BYTES", "CoalescingExecutor",
           "WireGuard", "client_address", "fair_message_consumer", "fits_value",
           "guard_gui_updates", "install_input_coalescing", "request_render",
           "set_slider_marks", "start_viser", "wait_taken"]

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


# --- who a client is ------------------------------------------------------------------------
def client_address(client: Any) -> str | None:
    """The IP address a viser client connected from, or None if it cannot be told.

    viser 1.1.1 does not expose it: its websocket server keeps each client's
    ``websockets`` connection in ``WebsockServer._live_connections[client_id]``, whose
    ``remote_address`` is the peer's (host, port, ...). An IPv4-mapped IPv6 address is given as
    IPv4. (tests/protocol checks this against a real connection.)
    """
    try:
        conn = client._viser_server._websock_server._live_connections[client.client_id]
        host = str(conn.remote_address[0])
    except (AttributeError, KeyError, TypeError, IndexError):
        return None
    try:
        ip = ipaddress.ip_address(host.split("%", 1)[0])
    except ValueError:
        return host
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        return str(ip.ipv4_mapped)
    return str(ip)

def wait_taken(client: Any, timeout: float = 0.1) -> None:
    """Wait until viser's sender has taken every message queued so far for ``client``'s tab
    (module docstring); returns at once without a cursor (the tab is gone) or after
    ``timeout`` [s]."""
    try:
        buffer = client._websock_connection.get_message_buffer()
        last = buffer.message_counter - 1
        cursors = buffer.generator_cursors
        client_id = client.client_id
    except AttributeError:
        return
    deadline = time.perf_counter() + timeout
    while cursors.get(client_id, last) < last and time.perf_counter() < deadline:
        time.sleep(0.001)


# --- bounded work per client ------------------------------------------------------------------
class CoalescingExecutor:
    """viser's callback thread pool, with latest-value-wins for GUI inputs.

    viser queues one callback run per incoming GUI message, in one pool shared by every tab: a
    client that sends thousands of slider updates a second fills the queue, and every other tab's
    callbacks wait behind it. Wrapped by this class, runs of one (callback, tab, input) never
    overlap and never pile up: a run asked for while one is waiting is dropped, and one asked for
    while one is running makes that run go again when it ends. The app's callbacks read the
    input's latest value (``handle.value``, never a value carried by the event), so the last run
    always starts after the last message and sees the final value; each tab has at most one
    waiting run per input.

    The value a client sent to a value input (slider, number, checkbox, dropdown, vector) is
    kept until its run: if the server assigned the input in between (a display update, e.g. a
    classroom push into a following student's sliders), the client's value is put back (public
    setter: it is sent back to the tab) before the callback reads it. Otherwise the callback
    would read the server's value and the student's edit would be lost without a trace. Text
    fields are left alone: the server clears some on purpose (a lesson's answer on a new step).
    """

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self._state: dict[tuple[Any, ...], str] = {}  # key -> "queued" | "running" | "again"
        self._sent: dict[tuple[Any, ...], Any] = {}  # key -> the value its client sent last
        self._lock = threading.Lock()
        self.coalesced = 0  # runs not queued because one was waiting or running already
        self.restored = 0  # client values put back after the server assigned the input

    @staticmethod
    def _client_value(args: tuple[Any, ...]) -> tuple[Any, Any] | None:
        """(input, the value its client just sent) for a client's event on a value input."""
        ev = args[0]
        if not isinstance(ev, viser.GuiEvent) or ev.client_id is None:
            return None
        target = ev.target
        if not isinstance(target, (viser.GuiSliderHandle, viser.GuiNumberHandle,
                                   viser.GuiCheckboxHandle, viser.GuiDropdownHandle,
                                   viser.GuiVector2Handle, viser.GuiVector3Handle,
                                   viser.GuiMultiSliderHandle, viser.GuiRgbHandle,
                                   viser.GuiRgbaHandle)):
            return None
        try:
            return target, target.value
        except Exception:
            return None

    def _restore(self, key: tuple[Any, ...]) -> None:
        with self._lock:
            sent = self._sent.get(key)
        if sent is None:
            return
        target, value = sent
        try:
            if target.value != value:
                target.value = value
                self.restored += 1
        except Exception as e:  # a removed input: the callback finds out itself
            print(f"[rpr-lab] could not put back a client's value: {e!r}", file=sys.stderr)

    @staticmethod
    def _key(fn: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> tuple[Any, ...] | None:
        if kwargs or len(args) != 1:
            return None
        ev = args[0]
        if isinstance(ev, viser.GuiEvent):
            return (fn, ev.client_id, id(ev.target))
        if isinstance(ev, viser.CameraHandle):
            return (fn, id(ev))
        return None

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        key = self._key(fn, args, kwargs)
        if key is None:
            return self._inner.submit(fn, *args, **kwargs)
        sent = self._client_value(args)
        with self._lock:
            if sent is not None:
                self._sent[key] = sent
            st = self._state.get(key)
            if st is not None:
                if st == "running":
                    self._state[key] = "again"
                self.coalesced += 1
                done: Future[Any] = Future()
                done.set_result(None)
                return done
            self._state[key] = "queued"

        def run() -> None:
            while True:
                with self._lock:
                    self._state[key] = "running"
                try:
                    self._restore(key)
                    fn(*args)
                except BaseException:
                    with self._lock:
                        self._state.pop(key, None)
                        self._sent.pop(key, None)
                    raise
                with self._lock:
                    if self._state.get(key) != "again":
                        self._state.pop(key, None)
                        self._sent.pop(key, None)
                        return

        return self._inner.submit(run)

    @property
    def pending(self) -> int:
        with self._lock:
            return len(self._state)

    def shutdown(self, wait: bool = True, **kwargs: Any) -> None:
        self._inner.shutdown(wait=wait, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


_COALESCED_TYPES = (b"GuiUpdateMessage", b"ViewerCameraMessage")


def _wire_key(raw: bytes, serial: int) -> Any:
    """Which earlier, not yet handled message ``raw`` supersedes: a GUI input's update (per
    input and set of properties) or the camera; any other message is unique (``serial``)."""
    if not any(t in raw for t in _COALESCED_TYPES):  # cheap pre-check on the bytes
        return serial
    try:
        m = msgspec.msgpack.decode(raw)
    except Exception:
        return serial
    if not isinstance(m, dict):
        return serial
    t = m.get("type")
    if t == "GuiUpdateMessage" and isinstance(m.get("updates"), dict):
        return (t, str(m.get("uuid")), tuple(sorted(map(str, m["updates"]))))
    if t == "ViewerCameraMessage":
        return t
    return serial


async def fair_message_consumer(websocket: Any, handle_message: Callable[[Any], None],
                                message_class: Any) -> None:
    """Drop-in for ``viser.infra._infra._message_consumer`` (viser 1.1): latest-value-wins and
    fair to the other tabs.

    viser's own consumer handles every message of a connection before it lets the event loop
    serve anyone else whenever messages are already buffered: a client sending a storm of slider
    updates then holds up every other tab's input and output. Here a reader task keeps, per GUI
    input (and for the camera), only the newest message not yet handled, in arrival order, and
    the handler yields to the event loop after each message, so each connection gets its turn.
    A slider storm thus costs one handled update per input per turn, and its last value always
    arrives. Other messages (buttons aside, which coalesce like inputs; uploads, forms, replies)
    are handled one by one, in order.
    """
    loop = asyncio.get_running_loop()
    pending: dict[Any, bytes] = {}
    wake = asyncio.Event()
    guard = WireGuard()

    async def reader() -> None:
        serial = 0
        while True:
            raw = await websocket.recv()
            if not guard.admit(raw):  # too large for its kind, or an upload over the cap
                continue
            wait = guard.delay(loop.time())  # over the message rate: read this client slower
            if wait > 0.0:
                await asyncio.sleep(wait)
            serial += 1
            pending[_wire_key(raw, serial)] = raw  # an existing key keeps its place
            wake.set()
            await asyncio.sleep(0)

    task = loop.create_task(reader())
    task.add_done_callback(lambda _: wake.set())
    try:
        while True:
            await wake.wait()
            wake.clear()
            while pending:
                key = next(iter(pending))
                raw = pending.pop(key)
                try:
                    message = message_class.deserialize(raw)
                except Exception:  # not a viser message: dropped (viser would close the tab)
                    guard.dropped += 1
                    continue
                handle_message(message)
                await asyncio.sleep(0)
            if task.done():
                task.result()  # re-raises ConnectionClosed: viser's handler tears down
                return
    finally:
        task.cancel()


def install_input_coalescing(viser_server: Any) -> CoalescingExecutor:
    """Bound each tab's work on ``viser_server`` (idempotent): ``fair_message_consumer`` for
    its connections, a ``CoalescingExecutor`` around its callback pool.

    Call it right after creating the server, before any client connects (each client's GUI takes
    the pool when it is created). The consumer is replaced only for the viser it was written
    against (1.1.x, same signature); otherwise viser's own is kept, with a warning.
    """
    current = _infra._message_consumer
    if current is not fair_message_consumer:
        params = list(inspect.signature(current).parameters)
        if viser.__version__.startswith("1.1.") and params == ["websocket", "handle_message",
                                                               "message_class"]:
            _infra._message_consumer = fair_message_consumer
        else:
            print(f"[rpr-lab] viser {viser.__version__}: keeping its message consumer "
                  "(input storms are not coalesced on the wire)", file=sys.stderr)
    ex = viser_server._thread_executor
    if not isinstance(ex, CoalescingExecutor):
        ex = CoalescingExecutor(ex)
        viser_server._thread_executor = ex
    return ex



def set_slider_marks(handle: Any, marks: tuple[tuple[float, str], ...]) -> None:
    """Give a slider made by ``add_slider`` new ``marks`` ((value, label) pairs), sent to the
    client as viser sends any prop change."""
    handle._marks = tuple(_messages.GuiSliderMark(value=float(v), label=label)
                          for v, label in marks)
