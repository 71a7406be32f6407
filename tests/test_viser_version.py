"""The viser the app was written against, and each viser internal the app reaches.

The app goes past viser's public API in a few places (``git grep -n "_infra\\|_thread_executor\\|
_websock_connection\\|generator_cursors\\|_connected_clients" app``):

- ``app/viser_compat.py`` ``wait_taken``: the per-connection message-buffer cursor
  (``client._websock_connection.get_message_buffer()``, ``AsyncMessageBuffer.message_counter``
  and ``.generator_cursors[client_id]``). It swallows ``AttributeError``, so a renamed
  attribute would silently bring back the slow numbers the wait exists to prevent.
- ``app/viser_compat.py`` ``client_address``: ``ClientHandle._viser_server._websock_server
  ._live_connections[client_id].remote_address``.
- ``app/viser_compat.py`` ``install_input_coalescing``: ``viser.infra._infra._message_consumer``
  (replaced by ``fair_message_consumer``, same signature, looked up by name when a client
  connects), ``Message.deserialize``, and ``ViserServer._thread_executor`` (wrapped by
  ``CoalescingExecutor``, read by each ``ClientHandle`` when it is created);
  ``CoalescingExecutor._key`` reads ``GuiEvent.client_id`` / ``.target``.
- ``app/viser_compat.py``: the screenshot request (``request_render``:
  ``ClientHandle._websock_connection`` ``register_handler`` / ``unregister_handler`` /
  ``queue_message``, ``ClientHandle._viser_server._connected_clients``,
  ``viser._messages.GetRenderRequestMessage`` / ``GetRenderResponseMessage``); ``WireGuard``
  (the wire names and fields of ``FileTransferStartUpload`` / ``FileTransferPart`` /
  ``GetRenderResponseMessage``); ``start_viser`` (``WebsockServer._background_worker`` calls
  ``websockets.asyncio.server.serve(..., process_request=viser_http_server)`` by its module
  path while the ``ViserServer`` is constructed).
- ``app/viser_compat.py`` ``start_viser`` (the math font on viser's HTTP server): viser's
  ``WebsockServer._background_worker`` passes its local ``viser_http_server`` to
  ``websockets.asyncio.server.serve(..., process_request=...)`` while ``ViserServer()`` is
  constructed; ``start_viser`` wraps that call.

pyproject.toml pins viser to exactly the version these were tested against. When a test here
fails after an upgrade: re-read each internal named in the failure in the new viser, adapt the
app code that uses it, run tests/protocol and tests/browser, then move ``TESTED_VISER`` and the
pin together.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import time
from pathlib import Path

import pytest

viser = pytest.importorskip("viser")

TESTED_VISER = "1.1.1"
REPO = Path(__file__).resolve().parents[1]
RECHECK = ("re-check the viser internals listed in tests/test_viser_version.py "
           "(app/viser_compat.py wait_taken, install_input_coalescing / CoalescingExecutor, "
           "client_address, the screenshot request, start_viser) against this viser before "
           "moving the pin")


def _pinned() -> str:
    text = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    m = re.search(r'^\s*"viser==([^"]+)"', text, re.M)
    assert m, "pyproject.toml must pin viser exactly (\"viser==X.Y.Z\"): the app uses its internals"
    return m.group(1)


def test_pyproject_pins_the_tested_viser() -> None:
    assert _pinned() == TESTED_VISER, (
        f"pyproject.toml pins viser {_pinned()} but the internals were checked against "
        f"{TESTED_VISER}: {RECHECK}, then update TESTED_VISER")


def test_installed_viser_is_the_pinned_one() -> None:
    assert viser.__version__ == TESTED_VISER, (
        f"viser {viser.__version__} is installed; the app was written and tested against viser "
        f"{TESTED_VISER} (pip install 'viser=={TESTED_VISER}'), or {RECHECK}")


def _params(fn: object) -> list[str]:
    return list(inspect.signature(fn).parameters)  # type: ignore[arg-type]


def _fields(cls: type) -> set[str]:
    assert dataclasses.is_dataclass(cls), f"{cls.__qualname__} is no longer a dataclass: {RECHECK}"
    return {f.name for f in dataclasses.fields(cls)}


# --- app/viser_compat.py: the message consumer and the thread executor ------------------------
def test_message_consumer_is_there_with_its_signature() -> None:
    import ast

    from viser.infra import _infra

    from app.viser_compat import fair_message_consumer

    assert getattr(_infra, "_message_consumer", None) is not None, (
        f"viser.infra._infra._message_consumer is gone (app/viser_compat.py "
        f"install_input_coalescing replaces it): {RECHECK}")
    # Read viser's own definition from its source: a LabServer started earlier in this process
    # may have replaced the module attribute already.
    tree = ast.parse(inspect.getsource(_infra))
    defs = [n for n in tree.body
            if isinstance(n, ast.AsyncFunctionDef) and n.name == "_message_consumer"]
    assert defs, f"viser.infra._infra defines no async _message_consumer any more: {RECHECK}"
    args = [a.arg for a in defs[0].args.args]
    assert args == ["websocket", "handle_message", "message_class"], (
        f"viser.infra._infra._message_consumer{tuple(args)} changed its signature "
        f"(fair_message_consumer is a drop-in for it): {RECHECK}")
    assert _params(fair_message_consumer) == args


def test_message_consumer_is_looked_up_by_name_for_each_connection() -> None:
    """Replacing the module attribute only works if viser's server calls it by its global name
    (not through a reference taken at import time)."""
    from viser.infra import _infra

    src = inspect.getsource(_infra.WebsockServer)
    assert re.search(r"\b_message_consumer\(\s*connection\s*,", src), (
        "viser's WebsockServer no longer calls _message_consumer(connection, ...) by name: "
        f"app/viser_compat.py install_input_coalescing would have no effect. {RECHECK}")


def test_message_deserialize_is_a_classmethod_taking_bytes() -> None:
    from viser.infra._messages import Message

    assert _params(Message.deserialize) == ["message"], (
        f"viser Message.deserialize{inspect.signature(Message.deserialize)} changed "
        f"(fair_message_consumer calls message_class.deserialize(raw)): {RECHECK}")


def test_gui_event_fields_read_by_the_coalescing_executor() -> None:
    missing = {"client", "client_id", "target"} - _fields(viser.GuiEvent)
    assert not missing, f"viser.GuiEvent lost {missing} (CoalescingExecutor._key): {RECHECK}"
    assert isinstance(viser.CameraHandle, type)


def test_thread_executor_is_taken_by_each_client_when_it_is_created() -> None:
    """ViserServer._thread_executor exists, and a client created after
    install_input_coalescing runs its callbacks through the CoalescingExecutor."""
    import sys

    sys.path.insert(0, str(REPO / "tests" / "protocol"))
    from viser_client import ProtocolClient

    from app.viser_compat import CoalescingExecutor, install_input_coalescing

    server = viser.ViserServer(port=0, verbose=False)
    try:
        ex = getattr(server, "_thread_executor", None)
        assert ex is not None and callable(getattr(ex, "submit", None)), (
            f"ViserServer._thread_executor is gone or no executor: {RECHECK}")
        wrapped = install_input_coalescing(server)
        assert isinstance(wrapped, CoalescingExecutor)
        assert server._thread_executor is wrapped
        src = inspect.getsource(viser.ClientHandle.__init__)
        assert "server._thread_executor" in src, (
            f"ClientHandle no longer takes server._thread_executor: {RECHECK}")
        with ProtocolClient(f"http://127.0.0.1:{server.get_port()}/"):
            deadline = time.monotonic() + 20
            while not server.get_clients() and time.monotonic() < deadline:
                time.sleep(0.02)
            clients = list(server.get_clients().values())
            assert clients, "no client connected"
            client = clients[0]
            gui_ex = getattr(client.gui, "_thread_executor", None)
            assert gui_ex is wrapped, (
                f"a client's GUI does not run its callbacks in server._thread_executor "
                f"(got {gui_ex!r}): {RECHECK}")
            _check_message_buffer(client)
            _check_client_address(client)
            _check_render_internals(client, server)
            _check_gui_update_internals(client)
    finally:
        server.stop()


# --- app/viser_compat.py wait_taken: the message-buffer cursor --------------------------------
def _check_message_buffer(client: viser.ClientHandle) -> None:
    conn = getattr(client, "_websock_connection", None)
    assert conn is not None, f"ClientHandle._websock_connection is gone: {RECHECK}"
    get = getattr(conn, "get_message_buffer", None)
    assert callable(get), (
        f"WebsockClientConnection.get_message_buffer is gone (wait_taken): {RECHECK}")
    buffer = get()
    assert {"message_counter", "generator_cursors"} <= _fields(type(buffer)), (
        f"{type(buffer).__qualname__} lost message_counter or generator_cursors "
        f"(wait_taken): {RECHECK}")
    assert isinstance(buffer.message_counter, int)
    cursors = buffer.generator_cursors
    assert isinstance(cursors, dict)
    # The cursor is keyed by client id and catches up with the counter once the sender has
    # taken the queued messages (what wait_taken waits for).
    client.gui.add_markdown("probe")
    client.flush()
    last = buffer.message_counter - 1
    deadline = time.monotonic() + 10
    while cursors.get(client.client_id, -1) < last and time.monotonic() < deadline:
        time.sleep(0.005)
    assert cursors.get(client.client_id, -1) >= last, (
        f"generator_cursors[client_id] no longer follows message_counter "
        f"({dict(cursors)} vs {last}; wait_taken): {RECHECK}")


# --- app/viser_compat.py client_address: the peer of a client's websocket -------------------
def _check_client_address(client: viser.ClientHandle) -> None:
    from app.viser_compat import client_address

    assert client_address(client) == "127.0.0.1", (
        f"WebsockServer._live_connections[client_id].remote_address no longer gives the "
        f"peer's address (client_address): {RECHECK}")


# --- the screenshot request -------------------------------------------------------------------
def _check_render_internals(client: viser.ClientHandle, server: viser.ViserServer) -> None:
    from viser import _messages

    conn = client._websock_connection
    assert _params(conn.register_handler) == ["message_cls", "callback"], RECHECK
    assert _params(conn.unregister_handler) == ["message_cls", "callback"], RECHECK
    assert _params(conn.queue_message) == ["message"], RECHECK
    assert getattr(client, "_viser_server", None) is server, (
        f"ClientHandle._viser_server is gone: {RECHECK}")
    assert client.client_id in server._connected_clients, (
        f"ViserServer._connected_clients is no longer keyed by client id: {RECHECK}")
    req = _fields(_messages.GetRenderRequestMessage)
    assert {"format", "height", "width", "quality", "wxyz", "position", "fov",
            "render_uuid"} <= req, f"GetRenderRequestMessage fields changed ({req}): {RECHECK}"
    resp = _fields(_messages.GetRenderResponseMessage)
    assert {"payload", "render_uuid"} <= resp, (
        f"GetRenderResponseMessage fields changed ({resp}): {RECHECK}")


# --- app/viser_compat.py start_viser: the app's own files on viser's HTTP server -------------
def test_http_handler_goes_to_websockets_serve_when_the_server_starts() -> None:
    from viser.infra import _infra

    src = inspect.getsource(_infra.WebsockServer._background_worker)
    assert "def viser_http_server(" in src, (
        f"viser's HTTP handler is no longer the local viser_http_server (start_viser): {RECHECK}")
    assert re.search(r"websockets\.asyncio\.server\.serve\(", src) and re.search(
        r"process_request=\(?\s*viser_http_server", src), (
        "viser no longer calls websockets.asyncio.server.serve(..., process_request="
        f"viser_http_server) in WebsockServer._background_worker (start_viser): {RECHECK}")


def test_start_viser_serves_the_app_files_and_still_viser_s_own(tmp_path: Path) -> None:
    import gzip
    import urllib.error
    import urllib.request

    import websockets.asyncio.server as ws_server

    from app.viser_compat import start_viser

    original = ws_server.serve
    f = tmp_path / "probe.txt"
    f.write_bytes(b"the app's file")
    server = start_viser(files={"/rpr-assets/probe.txt": f}, port=0, verbose=False)
    try:
        assert ws_server.serve is original, "start_viser left websockets' serve wrapped"
        url = f"http://127.0.0.1:{server.get_port()}"
        with urllib.request.urlopen(url + "/rpr-assets/probe.txt?v=1", timeout=10) as r:
            assert r.read() == b"the app's file"
            assert r.headers["Content-Type"].startswith("text/plain")
        gz = urllib.request.Request(url + "/rpr-assets/probe.txt",
                                    headers={"Accept-Encoding": "gzip"})
        with urllib.request.urlopen(gz, timeout=10) as r:  # gzipped, as viser serves its own
            assert r.headers["Content-Encoding"] == "gzip"
            assert gzip.decompress(r.read()) == b"the app's file"
        with urllib.request.urlopen(url + "/", timeout=10) as r:
            assert b"<html" in r.read(4000).lower(), f"viser's page is gone: {RECHECK}"
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(url + "/rpr-assets/other.txt", timeout=10)
        assert e.value.code == 404
    finally:
        server.stop()


# --- app/viser_compat.py: WireGuard and start_viser -----------------------------------------
def test_upload_and_render_messages_keep_their_wire_names_and_fields() -> None:
    from viser import _messages

    for name, fields in (("FileTransferStartUpload", {"transfer_uuid", "size_bytes"}),
                         ("FileTransferPart", {"transfer_uuid", "content"}),
                         ("GetRenderResponseMessage", {"payload", "render_uuid"})):
        cls = getattr(_messages, name, None)
        assert cls is not None, (f"viser._messages.{name} is gone (app.viser_compat.WireGuard "
                                 f"matches its wire name): {RECHECK}")
        missing = fields - _fields(cls)
        assert not missing, f"{name} lost {missing} (WireGuard reads them): {RECHECK}"


def test_http_server_is_started_through_websockets_serve_with_viser_http_server() -> None:
    """``start_viser`` wraps ``websockets.asyncio.server.serve`` while viser constructs its
    server and recognises viser's handler by the name ``viser_http_server``."""
    from viser.infra import _infra

    worker = getattr(_infra.WebsockServer, "_background_worker", None)
    assert worker is not None, f"WebsockServer._background_worker is gone: {RECHECK}"
    src = inspect.getsource(worker)
    assert "def viser_http_server(" in src and "websockets.asyncio.server.serve(" in src, (
        "viser no longer starts its HTTP server with websockets.asyncio.server.serve(..., "
        f"process_request=viser_http_server) (app.viser_compat.start_viser): {RECHECK}")
    assert re.search(r"process_request=\(?\s*viser_http_server", src), RECHECK


# --- the GUI-update guard (app/viser_compat.py guard_gui_updates) ---------------------------------
def _check_gui_update_internals(client: viser.ClientHandle) -> None:
    from viser import _messages

    gui = client.gui
    handler = getattr(gui, "_handle_gui_updates", None)
    assert handler is not None and inspect.iscoroutinefunction(handler), (
        f"GuiApi._handle_gui_updates is gone or no longer async (guard_gui_updates): {RECHECK}")
    assert _params(handler) == ["client_id", "message"], RECHECK
    handlers = client._websock_connection._incoming_handlers.get(_messages.GuiUpdateMessage, [])
    assert handler in handlers, (
        f"a client's GUI no longer handles GuiUpdateMessage on its connection "
        f"(guard_gui_updates replaces it there): {RECHECK}")
    assert isinstance(getattr(gui, "_gui_input_handle_from_uuid", None), dict), RECHECK
    slider = gui.add_slider("probe", min=0.0, max=1.0, step=0.1, initial_value=0.5)
    assert gui._gui_input_handle_from_uuid[slider._impl.uuid] is slider
    assert slider._impl.value == 0.5, f"handle._impl.value is gone: {RECHECK}"
    assert {"uuid", "updates"} <= _fields(_messages.GuiUpdateMessage), RECHECK


# --- the fact the app works around ------------------------------------------------------------
def test_gui_handles_are_unhashable_as_the_app_assumes() -> None:
    """viser 1.1.1's handles are dataclasses with ``eq``: unhashable, and ``==`` compares fields,
    so two handles with the same label and options are "equal". The app keeps handles in lists
    or dicts keyed by name and compares them by ``id``; if this changes, that is still safe."""
    from viser._gui_handles import GuiDropdownHandle, GuiVector3Handle

    for cls in (GuiDropdownHandle, GuiVector3Handle):
        assert cls.__hash__ is None


def test_a_slider_keeps_its_marks_in_the_private_prop_that_set_slider_marks_assigns() -> None:
    from viser import _messages

    from app.viser_compat import set_slider_marks

    server = viser.ViserServer(port=0, verbose=False)
    try:
        h = server.gui.add_slider("x", min=0.0, max=1.0, step=0.1, initial_value=0.5,
                                  marks=((0.0, "a"), (1.0, "b")))
        assert "_marks" in h._prop_hints, RECHECK
        set_slider_marks(h, ((0.0, "lo"), (0.5, "mid")))
        assert h._impl.props._marks == (_messages.GuiSliderMark(value=0.0, label="lo"),
                                        _messages.GuiSliderMark(value=0.5, label="mid"))
    finally:
        server.stop()
