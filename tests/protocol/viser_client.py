"""A small protocol-level viser client: enough of viser 1.1's websocket protocol to be a tab.

It connects with viser's subprotocol (``viser-v<version>``), announces a camera (viser counts a
client as connected after its first ``ViewerCameraMessage``), keeps a table of the GUI components
the server creates and updates, keeps a localStorage (``storage``: "nothing stored" unless given
one; pass the same dict to a new client to play a reload of the same browser), and moves
sliders / clicks buttons / types text the way the browser does (``GuiUpdateMessage``).

Wire format (viser/infra/_infra.py): client -> server frames are plain msgpack dicts with a
``type`` key; server -> client frames are ``[u64 raw size][u64 zstd size][zstd msgpack]
[8-aligned binary buffers]`` where the msgpack holds ``{"messages": [...], "timestampSec": ...}``.
Binary placeholders (numpy arrays) are kept as the placeholder dicts; this client never needs
their contents.

Used by tests/protocol/ and bench/bench_load.py, bench/bench_soak.py. Only talks to localhost.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import msgspec
import zstandard

__all__ = ["Component", "ProtocolClient", "decode_frame"]


def decode_frame(raw: bytes) -> list[dict[str, Any]]:
    """The messages of one server -> client frame."""
    raw_size = int.from_bytes(raw[0:8], "little")
    zsize = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + zsize], max_output_size=raw_size)
    payload = msgspec.msgpack.decode(inner)
    return list(payload.get("messages", ()))


@dataclass
class Component:
    """One GUI component as the server described it."""

    uuid: str
    type: str
    label: str
    value: Any
    props: dict[str, Any] = field(default_factory=dict)
    container: str = "root"


class ProtocolClient:
    """One protocol-level tab on a viser server (``with ProtocolClient(url) as c: ...``).

    Parameters
    ----------
    url : str
        ``http://127.0.0.1:PORT/`` (only loopback hosts are accepted: load tests never leave
        this machine).
    storage : dict, optional
        The browser's localStorage as the server writes and reads it (shared, not copied).
    """

    def __init__(self, url: str, *, connect_timeout: float = 10.0,
                 storage: dict[str, str] | None = None) -> None:
        import viser
        from websockets.sync.client import connect

        parts = urlsplit(url)
        host = parts.hostname or ""
        if host not in ("127.0.0.1", "localhost", "::1") and not host.startswith("127."):
            raise ValueError(f"the protocol client only connects to this machine (got {host!r})")
        ws_url = f"ws://{parts.netloc}{parts.path.rstrip('/')}"
        self.ws = connect(ws_url, subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore
                          max_size=64 * 1024 * 1024, compression=None,
                          open_timeout=connect_timeout, ping_interval=None)
        self.components: dict[str, Component] = {}
        self.by_label: dict[str, list[str]] = {}
        self.frames = 0
        self.messages = 0
        self.errors: list[str] = []
        self.notifications: list[dict[str, Any]] = []
        self.storage: dict[str, str] = {} if storage is None else storage
        self.last_frame_at = 0.0
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._closed = False
        self._send_lock = threading.Lock()
        self._watchers: list[Callable[[dict[str, Any]], None]] = []
        self._thread = threading.Thread(target=self._recv_loop, name="protocol-client",
                                        daemon=True)
        self._thread.start()
        self.send_camera()

    # --- sending --------------------------------------------------------------------------
    def send(self, message: dict[str, Any]) -> None:
        data = msgspec.msgpack.encode(message)
        with self._send_lock:
            self.ws.send(data)

    def send_camera(self, position: tuple[float, float, float] = (0.0, 0.5, 3.0)) -> None:
        self.send({"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
                   "position": list(position), "fov": 0.9, "near": 0.01, "far": 100.0,
                   "image_height": 600, "image_width": 800, "look_at": [0.0, 0.5, 0.0],
                   "up_direction": [0.0, 1.0, 0.0]})

    def set_value(self, uuid: str, value: Any) -> None:
        """What the browser sends when an input changes."""
        with self._lock:
            comp = self.components.get(uuid)
            if comp is not None:
                comp.value = value
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    def click(self, uuid: str) -> None:
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}})

    # --- receiving ------------------------------------------------------------------------
    def _recv_loop(self) -> None:
        while not self._closed:
            try:
                raw = self.ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception as e:  # closed
                if not self._closed:
                    self.errors.append(f"recv: {e!r}")
                break
            if isinstance(raw, str):
                continue
            try:
                msgs = decode_frame(raw)
            except Exception as e:
                self.errors.append(f"decode: {e!r}")
                continue
            replies: list[dict[str, Any]] = []
            with self._changed:
                self.frames += 1
                self.messages += len(msgs)
                self.last_frame_at = time.perf_counter()
                for m in msgs:
                    self._handle(m, replies)
                watchers = list(self._watchers)
                self._changed.notify_all()
            for w in watchers:
                for m in msgs:
                    w(m)
            for r in replies:
                try:
                    self.send(r)
                except Exception:
                    break

    def _handle(self, m: dict[str, Any], replies: list[dict[str, Any]]) -> None:  # noqa: PLR0912 - a case per message
        t = m.get("type", "")
        if t.startswith("Gui") and "uuid" in m and "props" in m and t.endswith("Message"):
            props = dict(m.get("props") or {})
            label = str(props.get("label", "")) if "label" in props else ""
            comp = Component(m["uuid"], t, label, m.get("value"), props,
                             m.get("container_uuid", "root"))
            self.components[comp.uuid] = comp
            if label:
                self.by_label.setdefault(label, []).append(comp.uuid)
        elif t == "GuiUpdateMessage":
            found = self.components.get(m["uuid"])
            if found is not None:
                for k, v in (m.get("updates") or {}).items():
                    if k == "value":
                        found.value = v
                        continue
                    if k == "label":
                        old = self.by_label.get(found.label, [])
                        if found.uuid in old:
                            old.remove(found.uuid)
                        self.by_label.setdefault(str(v), []).append(found.uuid)
                        found.label = str(v)
                    found.props[k] = v
        elif t == "GuiRemoveMessage":
            gone = self.components.pop(m["uuid"], None)
            if gone is not None and gone.uuid in self.by_label.get(gone.label, []):
                self.by_label[gone.label].remove(gone.uuid)
        elif t == "LocalStorageGetItemRequestMessage":
            replies.append({"type": "LocalStorageGetItemResponseMessage",
                            "value": self.storage.get(str(m.get("key"))),
                            "error": None, "request_uuid": m["request_uuid"]})
        elif t == "LocalStorageSetItemMessage":
            self.storage[str(m.get("key"))] = str(m.get("value"))
        elif t == "LocalStorageRemoveItemMessage":
            self.storage.pop(str(m.get("key")), None)
        elif t == "NotificationShowMessage":
            self.notifications.append(m)

    def on_message(self, watcher: Callable[[dict[str, Any]], None]) -> None:
        """Call ``watcher(message)`` for every message received (receiver thread)."""
        with self._lock:
            self._watchers.append(watcher)

    # --- finding and waiting --------------------------------------------------------------
    def find(self, label: str, type_: str | None = None, timeout: float = 20.0) -> str:
        """UUID of the (first live) component labelled ``label`` (waits for it)."""
        def look() -> str | None:
            for uid in self.by_label.get(label, []):
                comp = self.components.get(uid)
                if comp is not None and (type_ is None or comp.type == type_):
                    return uid
            return None

        found = self.wait_for(look, timeout, f"a component labelled {label!r}")
        return str(found)

    def component(self, uuid: str) -> Component:
        with self._lock:
            return self.components[uuid]

    def html_containing(self, marker: str) -> list[str]:
        """Contents of the HTML components whose content contains ``marker``."""
        with self._lock:
            out = []
            for c in self.components.values():
                content = c.props.get("content")
                if isinstance(content, str) and marker in content:
                    out.append(content)
            return out

    def live_value(self, key: str) -> float | None:
        """The full-precision value of the live number ``key`` (``data-k``/``data-v`` spans the
        app's panels carry), or None if no panel shows it."""
        pat = re.compile(rf'data-k="{re.escape(key)}"[^>]*?data-v="([^"]+)"')
        with self._lock:
            for c in self.components.values():
                content = c.props.get("content")
                if isinstance(content, str) and f'data-k="{key}"' in content:
                    m = pat.search(content)
                    if m:
                        return float(m.group(1))
        return None

    def wait_for(self, predicate: Callable[[], Any], timeout: float = 30.0,
                 what: str = "condition") -> Any:
        """Wait until ``predicate()`` (run under the client's lock) is truthy; return it."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                result = predicate()
                if result:
                    return result
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"timed out waiting for {what}")
                self._changed.wait(min(left, 0.2))

    # --- closing --------------------------------------------------------------------------
    def close(self) -> None:
        self._closed = True
        try:
            self.ws.close()
        except Exception:
            pass
        self._thread.join(timeout=5.0)

    def __enter__(self) -> ProtocolClient:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
