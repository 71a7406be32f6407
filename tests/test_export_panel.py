"""Tests for app/panels/export.py without a browser: a real viser GUI, a stand-in session."""

from __future__ import annotations

import html
import io
import json
import urllib.parse
import zipfile
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hostile_text import LONG, PAYLOADS, assert_inert
from PIL import Image

from app.export.pack import decode_render, screenshot_png, state_from_text, state_link
from app.panels.export import ExportPanel, link_bridge_html
from app.sim_history import SimHistory
from rpr_core import RPRParams
from rpr_core.lab_state import LabState


class FakeClient:
    """What the panel uses of a viser client: the GUI, downloads and renders."""

    def __init__(self, gui: Any) -> None:
        self.gui = gui
        self.downloads: list[tuple[str, bytes]] = []
        self.renders: list[tuple[int, int]] = []

    def send_file_download(self, name: str, data: bytes, save_immediately: bool = False) -> None:
        assert save_immediately  # a real download, not a link in a toast
        self.downloads.append((name, data))

    def render_png(self, width: int, height: int) -> bytes:
        """What the browser sends for a screenshot (``app.viser_compat.request_render``)."""
        self.renders.append((width, height))
        img = np.zeros((height, width, 4), np.uint8)
        img[height // 4: height // 2, width // 4: width // 2] = (31, 119, 180, 255)
        buf = io.BytesIO()
        Image.fromarray(img, "RGBA").save(buf, format="PNG")
        return buf.getvalue()


class FakeServer:
    url = "http://127.0.0.1:8123/"


class FakeSession:
    def __init__(self, gui: Any) -> None:
        self.client = FakeClient(gui)
        self.server = FakeServer()
        self.state = LabState(q=(0.4, 0.1, -0.2), qd=(0.5, 0.0, -0.5))
        self.history = SimHistory()
        self.panels: dict[str, Any] = {}
        self.notes: list[tuple[str, str]] = []
        # The 3D view's legend as the tab's scene shows it (app.legend.legend_lines).
        self.scene = SimpleNamespace(legend_lines=[("forces f (red): 1 m of arrow = 200 N",
                                                    ((214, 39, 40),))])

    def register_panel(self, name: str, folder: Any) -> None:
        self.panels[name] = folder

    def camera(self) -> None:
        return None

    def apply(self, state: LabState) -> None:
        self.state = state

    def notify(self, title: str, body: str, *, color: Any = None) -> None:
        self.notes.append((title, body))


@pytest.fixture(scope="module")
def gui() -> Iterator[Any]:
    import viser

    server = viser.ViserServer(port=0, verbose=False)
    try:
        yield server.gui
    finally:
        server.stop()


@pytest.fixture(autouse=True)
def fake_browser_render(monkeypatch: pytest.MonkeyPatch) -> None:
    """Screenshots come from ``FakeClient.render_png`` instead of a browser."""
    def render(client: FakeClient, *, width: int, height: int, timeout: float) -> bytes:
        assert timeout > 0
        return client.render_png(width, height)

    monkeypatch.setattr("app.panels.export.request_render", render)


@pytest.fixture
def panel(gui: Any) -> ExportPanel:
    return ExportPanel(FakeSession(gui))  # type: ignore[arg-type]


def test_registers_the_export_folder(panel: ExportPanel) -> None:
    assert "export" in panel.session.panels


def test_screenshot_at_the_chosen_size_on_white(panel: ExportPanel) -> None:
    panel.resolution.value = "3840 × 2160 (4K)"  # type: ignore[misc]
    panel.background.value = "white"  # type: ignore[misc]
    panel.screenshot()
    client = panel.session.client
    assert client.renders == [(3840, 2160)]
    name, data = client.downloads[-1]
    assert name == "rpr-lab-screenshot-3840x2160-white.png"
    img = Image.open(io.BytesIO(data))
    assert img.size == (3840, 2160) and img.mode == "RGB"
    assert img.getpixel((0, 0)) == (255, 255, 255)  # transparent → white
    assert img.getpixel((1200, 700)) == (31, 119, 180)
    corner = np.asarray(img.crop((0, 2160 - 200, 1200, 2160))).reshape(-1, 3)
    assert (corner == (214, 39, 40)).all(axis=1).any()  # the legend's swatch: it is drawn in


def test_latex_state_and_link(panel: ExportPanel) -> None:
    client = panel.session.client
    panel.latex()
    name, tex = client.downloads[-1]
    assert name == "rpr-lab-dynamics.tex" and b"\\begin{bmatrix}" in tex
    assert b"% q = [0.4, 0.1, -0.2]" in tex
    panel.state_file()
    name, data = client.downloads[-1]
    assert name == "rpr-lab-state.json"
    assert LabState.from_json(data) == panel.session.state
    status = panel.make_link()
    assert panel.link.value.startswith("http://127.0.0.1:8123/?state=")
    assert state_from_text(panel.link.value) == panel.session.state
    assert panel.link.value in status


def test_plots_need_a_history(panel: ExportPanel) -> None:
    client = panel.session.client
    n = len(client.downloads)
    panel._run("live plots", panel.plots)
    assert len(client.downloads) == n  # nothing sent...
    assert "run a simulation first" in panel.status.content  # ...and the reason is shown
    h = panel.session.history
    for k in range(30):
        t = 0.05 * k
        h.append(t, (np.sin(t), 0.1, np.cos(t)), 0.5 + t, -0.5, (0.0, 0.0, 0.0))
    h.t.append(1.5)  # a sample half-appended by the update thread
    panel.figure_format.value = "svg"  # type: ignore[misc]
    panel._run("live plots", panel.plots)
    name, data = client.downloads[-1]
    assert name == "rpr-lab-plots.svg" and data.startswith(b"<?xml")


def test_figure_pack(panel: ExportPanel) -> None:
    panel.resolution.value = "1280 × 720"  # type: ignore[misc]
    panel.figure_pack()
    name, data = panel.session.client.downloads[-1]
    assert name.startswith("rpr-lab-figure-pack-") and name.endswith(".zip")
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        names = {n.split("/", 1)[1] for n in zf.namelist()}
        assert {"arm.svg", "arm.pdf", "arm.png", "dynamics.tex", "state.json",
                "screenshot-1280x720.png", "state-link.txt"} <= names
        assert "simulation.csv" not in names  # no new simulation in the app
        assert json.loads(zf.read("rpr-lab-export/state.json"))["q"] == [0.4, 0.1, -0.2]


def test_open_link_applies_or_explains(panel: ExportPanel) -> None:
    target = LabState(q=(1.0, 0.3, 0.2), params=RPRParams(m1=3.0))
    panel.open_link.value = state_link("http://elsewhere:9/", target)  # type: ignore[misc]
    assert panel.session.state == target
    assert panel.open_link.value == ""  # cleared once applied
    before = panel.session.state
    panel.open_link.value = '{"q": [0, 5, 0]}'  # type: ignore[misc]
    assert panel.session.state == before
    assert "outside the stroke" in panel.status.content
    assert panel.session.notes and "outside the stroke" in panel.session.notes[-1][1]  # type: ignore[attr-defined]


def test_one_export_at_a_time(panel: ExportPanel) -> None:
    panel._busy.acquire()
    try:
        panel._run("LaTeX", panel.latex)
        assert "Busy" in panel.status.content
    finally:
        panel._busy.release()


def test_bridge_html() -> None:
    html = link_bridge_html()
    assert "onerror=" in html and "<script" not in html
    assert "Open state link" in html and "state=" in html
    assert '"' not in html.split('onerror="', 1)[1].split('">', 1)[0]  # one attribute value
    with pytest.raises(ValueError):
        link_bridge_html("x'); alert(1); ('")


def test_screenshot_png_transparent_and_errors() -> None:
    img = np.zeros((2, 3, 4), np.uint8)
    img[0, 0] = (10, 20, 30, 128)
    out = Image.open(io.BytesIO(screenshot_png(img, background="transparent")))
    assert out.mode == "RGBA" and out.getpixel((0, 0)) == (10, 20, 30, 128)
    white = Image.open(io.BytesIO(screenshot_png(img, background="white")))
    # alpha 128/255: 10·a + 255·(1 − a) = 132.0 → 132
    assert white.getpixel((0, 0)) == (132, 137, 142)
    with pytest.raises(ValueError, match="background"):
        screenshot_png(img, background="pink")
    with pytest.raises(ValueError, match="uint8"):
        screenshot_png(img.astype(float))


@pytest.mark.parametrize("background", ["white", "transparent"])
def test_a_screenshot_carries_the_legend_the_page_shows(background: str) -> None:
    """The render holds the 3D view alone (the legend is page text, app.legend): the screenshot
    draws the legend's lines into its bottom-left corner, each colour as a swatch."""
    from app.drawing import Scales
    from app.legend import legend_lines
    from app.style import LINK_COLORS, VECTOR_COLORS

    lines = legend_lines(Scales(force=200.0, moment=50.0, velocity=2.0, acceleration=5.0),
                         {"show_forces": True, "show_moments": True, "show_velocities": False,
                          "show_accelerations": False, "show_grid": False},
                         ("blue", "orange", "green"))
    img = np.zeros((720, 1280, 4), np.uint8)
    plain = np.asarray(Image.open(io.BytesIO(screenshot_png(img, background=background))))
    out = np.asarray(Image.open(io.BytesIO(screenshot_png(img, background=background,
                                                          legend=lines))))
    changed = np.argwhere((out != plain).any(axis=2))
    (top, left), (bottom, right) = changed.min(axis=0), changed.max(axis=0)
    assert left < 30 and bottom > 720 - 30 and top > 720 / 2 and right < 1280 / 2  # the corner
    rgb = {tuple(int(v) for v in px[:3]) for px in out[top:bottom + 1, left:right + 1]
           .reshape(-1, out.shape[2])}
    for color in (*LINK_COLORS, VECTOR_COLORS["force"], VECTOR_COLORS["moment"]):
        assert color in rgb, color
    assert (0, 0, 0) in rgb  # the text
    if background == "transparent":  # opaque, readable on any page
        assert (out[top + 5:bottom - 5, left + 5:right - 5, 3] == 255).all()


def _png_header(width: int, height: int) -> bytes:
    """A PNG that declares ``width`` × ``height`` RGBA pixels and holds almost nothing."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b""))
            + chunk(b"IEND", b""))


@pytest.mark.parametrize("size", [(1281, 720), (5000, 5000), (100_000, 100_000)])
def test_a_render_of_another_size_is_refused_before_decoding(size: tuple[int, int]) -> None:
    import tracemalloc

    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="1280 × 720 px asked for"):
            decode_render(_png_header(*size), width=1280, height=720)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000  # nothing of the declared size was allocated [bytes]


@pytest.mark.parametrize("payload", [b"", b"GIF89a" + b"\0" * 20, b"\x89PNG\r\n\x1a\n"])
def test_a_render_that_is_no_png_is_refused(payload: bytes) -> None:
    with pytest.raises(ValueError, match="not a PNG"):
        decode_render(payload, width=4, height=3)


def test_decode_render_gives_rgba() -> None:
    img = np.arange(4 * 3 * 4, dtype=np.uint8).reshape(3, 4, 4)
    buf = io.BytesIO()
    Image.fromarray(img, "RGBA").save(buf, format="PNG")
    out = decode_render(buf.getvalue(), width=4, height=3)
    assert out.dtype == np.uint8 and np.array_equal(out, img)


def test_white_compositing_matches_the_float_formula() -> None:
    rng = np.random.default_rng(7)
    img = rng.integers(0, 256, (64, 48, 4), dtype=np.uint8)
    a = img[..., 3:4] / 255.0
    expected = np.rint(img[..., :3] * a + 255.0 * (1.0 - a)).astype(np.uint8)
    out = np.asarray(Image.open(io.BytesIO(screenshot_png(img, background="white"))))
    assert np.array_equal(out, expected)


def test_heavy_exports_share_a_server_wide_limit(gui: Any) -> None:
    from app.panels import export

    a, b = (ExportPanel(FakeSession(gui)) for _ in range(2))  # type: ignore[arg-type]
    held = [export._HEAVY.acquire(blocking=False) for _ in range(export.MAX_HEAVY_EXPORTS)]
    assert all(held)
    try:
        a._run("screenshot", a.screenshot, heavy=True)
        assert "busy with other students' exports" in a.status.content
        assert a.session.client.downloads == []
        b._run("LaTeX", b.latex)  # a light export is not held back
        assert b.session.client.downloads[-1][0] == "rpr-lab-dynamics.tex"
    finally:
        for _ in held:
            export._HEAVY.release()
    a._run("screenshot", a.screenshot, heavy=True)
    assert a.session.client.downloads[-1][0].startswith("rpr-lab-screenshot-")


def test_an_oversized_state_file_is_refused(panel: ExportPanel) -> None:
    from viser import UploadedFile

    from app.panels.export import MAX_STATE_FILE_BYTES

    before = panel.session.state
    big = UploadedFile(name="big.json", content=b" " * (MAX_STATE_FILE_BYTES + 1))
    panel.upload._impl.value = big  # as viser sets it before the callback
    panel._run("state file", panel.load_upload)
    assert panel.session.state == before
    assert "at most" in panel.status.content


# --- untrusted text: links, pasted JSON, files and their names stay text ----------
def _hostile_inputs(payload: str) -> list[str]:
    """What a student could paste into "Open state link" that quotes ``payload`` back."""
    bad_theme = LabState().to_dict()
    bad_theme["view"]["theme"] = payload
    return [
        state_link("http://127.0.0.1:8123/", LabState()).split("state=")[0]
        + "state=" + urllib.parse.quote(json.dumps(bad_theme)),
        json.dumps(bad_theme),
        json.dumps({payload: 1}),  # an unknown field named like markup
        json.dumps({"params": {payload: 1}}),
        json.dumps({"q": [payload, 0, 0]}),
        payload,  # not a link at all
        "{" + payload,  # not JSON
    ]


def test_the_status_line_is_html_not_markdown(panel: ExportPanel) -> None:
    from viser import GuiHtmlHandle

    assert isinstance(panel.status, GuiHtmlHandle)  # markdown renders raw HTML


@pytest.mark.parametrize("name", list(PAYLOADS))
def test_open_link_shows_quoted_values_as_text(panel: ExportPanel, name: str) -> None:
    before = panel.session.state
    for text in _hostile_inputs(PAYLOADS[name]):
        panel.session.notes.clear()  # type: ignore[attr-defined]
        panel.open_link.value = text  # type: ignore[misc]
        assert panel.session.state == before
        assert 'class="msg"' in panel.status.content and "Could not load" in panel.status.content
        assert_inert(panel.status.content)
        # notifications are plain text in viser 1.1.1: the message as is, but short
        (title, body), = panel.session.notes  # type: ignore[attr-defined]
        assert html.unescape(panel.status.content).count(body) == 1
        assert len(body) < 400


@pytest.mark.parametrize("name", list(PAYLOADS))
def test_uploaded_file_name_and_content_stay_text(panel: ExportPanel, name: str) -> None:
    from viser import UploadedFile

    payload = PAYLOADS[name]
    good = LabState(q=(0.2, 0.1, 0.3)).to_json().encode()
    panel.upload._impl.value = UploadedFile(name=payload + ".json", content=good)
    panel._run("state file", panel.load_upload)
    assert panel.session.state.q == (0.2, 0.1, 0.3)
    assert "Loaded" in panel.status.content and html.escape(payload[:20]) in panel.status.content
    assert_inert(panel.status.content)
    bad = json.dumps({"view": {"theme": payload}}).encode()
    panel.upload._impl.value = UploadedFile(name=payload, content=bad)
    panel._run("state file", panel.load_upload)
    assert panel.session.state.q == (0.2, 0.1, 0.3)
    assert "Could not load" in panel.status.content
    assert_inert(panel.status.content)


def test_an_unexpected_error_is_escaped_and_short(panel: ExportPanel) -> None:
    def boom() -> str:
        raise KeyError(PAYLOADS["svg script"] + LONG)

    panel._run("LaTeX", boom)
    assert "The LaTeX failed: KeyError" in panel.status.content
    assert_inert(panel.status.content)
    assert len(panel.session.notes[-1][1]) <= 400  # type: ignore[attr-defined]


def test_the_link_is_an_escaped_anchor(panel: ExportPanel) -> None:
    status = panel.make_link()
    assert status.startswith(f'<a href="{html.escape(panel.link.value)}">')
