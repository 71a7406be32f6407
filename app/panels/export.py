"""Export panel: screenshots, figures, LaTeX, live plots and states, as browser downloads.

Every file is built in memory by ``app.export`` (matplotlib, Agg, which ``app.export.figures``
imports when it first draws, so start-up stays fast) and reaches the user through
``client.send_file_download``; nothing is written on the server. Callbacks only read the
session's state, call ``app.export`` and send bytes; one export at a time per tab.

State links: a link ``http://host:port/?state=...`` (``LabState.to_query``) reopens the app in
that state. viser's client keeps the page's query to itself, so this panel carries a tiny
bridge: an ``<img onerror>`` handler (``gui.add_html`` content runs inline handlers, not
``<script>``) copies ``location.href`` into the panel's "Open state link" field once per load
when it holds ``state=``; that field's callback parses it and applies the state. The same field
accepts a pasted link or state JSON.

Untrusted text: the status line is HTML (``gui.add_html``; markdown would render raw HTML and has
syntax of its own), built here from fixed text and ``html.escape``d values: an error message, a
file name. Notifications get plain text: viser 1.1.1 shows their title and body as text.
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from viser import GuiApi, Icon

from app.export import figures, pack
from app.export.latex import dynamics_latex
from app.panels._live import check_labels, fill_input_js, page_script_html, wrap
from app.tab import PanelKey
from app.viser_compat import request_render
from rpr_core._excerpt import excerpt
from rpr_core.lab_state import LabState

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["OPEN_LINK_LABEL", "RESOLUTIONS", "ExportPanel", "build", "link_bridge_html",
           "panel_of"]

RESOLUTIONS: dict[str, tuple[int, int]] = {  # label -> (width, height) [px]
    "1280 × 720": (1280, 720),
    "1920 × 1080 (Full HD)": (1920, 1080),
    "2560 × 1440": (2560, 1440),
    "3840 × 2160 (4K)": (3840, 2160),
}
DEFAULT_RESOLUTION = "1920 × 1080 (Full HD)"
FIGURE_FORMATS = ("svg", "pdf", "png")
RENDER_TIMEOUT = 60.0  # [s] a 4K software render on a slow machine takes a while
# Exports that take a core and up to ~100 MB for a while (screenshots, figures, the pack): at
# most this many at once on the whole server, so a room of students exporting 4K screenshots
# cannot exhaust the lecturer's laptop. A click beyond it is refused with a message.
MAX_HEAVY_EXPORTS = 2
_HEAVY = threading.BoundedSemaphore(MAX_HEAVY_EXPORTS)
MAX_STATE_FILE_BYTES = 64 * 1024  # a state file is about 1 KB


OPEN_LINK_LABEL = "Open state link"


def link_bridge_html(label: str = OPEN_LINK_LABEL) -> str:
    """HTML whose inline handler copies a ``?state=`` page URL into the text input ``label``.

    React only notices a programmatic value through the native setter plus an ``input`` event;
    the handler retries until the field is in the page, and runs once per page load.
    """
    check_labels(label)
    js = (
        "(function(){if(window.__rprLabLink){return;}window.__rprLabLink=1;"
        "var h=window.location.href;if(window.location.search.indexOf('state=')<0){return;}"
        + fill_input_js(label, "h") + "})()"
    )
    return page_script_html(js, "state-link bridge")


class ExportPanel:
    """The Export folder of one tab."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self._busy = threading.Lock()
        gui = session.client.gui
        with gui.add_folder("Export", expand_by_default=False) as folder:
            gui.add_markdown("Files for lecture notes and slides, sent to this browser as "
                             "downloads. Figures use the app's colours and the seed's symbols.")
            # One flat folder: nested folders here collapsed when scrolled into view (viser 1.1.1).
            self._add_screenshot_controls(gui)
            self._add_figure_controls(gui)
            self._add_state_controls(gui)
            gui.add_markdown("**Everything at once**")
            self.pack_button = gui.add_button("Download figure pack (zip)", icon=Icon.FILE_ZIP,
                                              color="blue")
            self.status = gui.add_html("")
            gui.add_html(link_bridge_html())
        session.register_panel("export", folder)
        self._wire()

    def _add_screenshot_controls(self, gui: GuiApi) -> None:
        gui.add_markdown("**Screenshot of the 3D view**")
        self.resolution = gui.add_dropdown("Resolution", tuple(RESOLUTIONS),
                                           initial_value=DEFAULT_RESOLUTION)
        self.background = gui.add_dropdown("Background", ("white", "transparent"),
                                           initial_value="white")
        self.screenshot_button = gui.add_button("Download screenshot (PNG)", icon=Icon.CAMERA)

    def _add_figure_controls(self, gui: GuiApi) -> None:
        gui.add_markdown("**Figures and equations**")
        self.figure_format = gui.add_dropdown("Figure format", FIGURE_FORMATS,
                                              initial_value="svg")
        self.arm_button = gui.add_button("Arm figure (frames, forces)",
                                         icon=Icon.VECTOR_TRIANGLE)
        self.plots_button = gui.add_button("Live plots (simulation)", icon=Icon.CHART_LINE)
        self.latex_button = gui.add_button("D, C, g, τ as LaTeX (.tex)", icon=Icon.MATH)

    def _add_state_controls(self, gui: GuiApi) -> None:
        gui.add_markdown("**State file and link**")
        self.state_button = gui.add_button("Download state file (JSON)",
                                           icon=Icon.FILE_DOWNLOAD)
        self.link_button = gui.add_button("Make a state link", icon=Icon.LINK)
        self.link = gui.add_text("Link", "", hint="Copy this link: it reopens the lab in "
                                 "the state it was made in.")
        self.upload = gui.add_upload_button("Load a state file", icon=Icon.UPLOAD,
                                            mime_type="application/json")
        self.open_link = gui.add_text(OPEN_LINK_LABEL, "", hint="Paste a state link (or "
                                      "the JSON of a state file) to load it.")

    def _wire(self) -> None:
        self.screenshot_button.on_click(
            lambda _: self._run("screenshot", self.screenshot, heavy=True))
        self.arm_button.on_click(lambda _: self._run("arm figure", self.arm_figure, heavy=True))
        self.plots_button.on_click(lambda _: self._run("live plots", self.plots, heavy=True))
        self.latex_button.on_click(lambda _: self._run("LaTeX", self.latex))
        self.state_button.on_click(lambda _: self._run("state file", self.state_file))
        self.link_button.on_click(lambda _: self._run("state link", self.make_link))
        self.pack_button.on_click(
            lambda _: self._run("figure pack", self.figure_pack, heavy=True))
        self.upload.on_upload(lambda _: self._run("state file", self.load_upload))
        self.open_link.on_update(lambda _: self._open_link())

    # --- plumbing -----------------------------------------------------------------------
    def _say(self, html_text: str) -> None:
        """Show the status line ``html_text``: markup from this module, values escaped."""
        self.status.content = wrap(html_text) if html_text else ""

    def _run(self, what: str, action: Callable[[], str], *, heavy: bool = False) -> None:
        """Run one export; a second click while one runs is refused, errors are shown.

        A ``heavy`` one also needs one of the server's ``MAX_HEAVY_EXPORTS`` places.
        """
        if not self._busy.acquire(blocking=False):
            self._say(f"<em>Busy with another export; {html.escape(what)} not started.</em>")
            return
        if heavy and not _HEAVY.acquire(blocking=False):
            self._busy.release()
            self._say(f"<em>The server is busy with other students' exports; "
                      f"{html.escape(what)} not started. Try again in a moment.</em>")
            return
        try:
            self._say(f"<em>Preparing the {html.escape(what)}…</em>")
            self._say(action())
        except ValueError as e:  # the message quotes an excerpt of the bad value: escape it
            text = _cap(str(e))
            self._say(f'<div class="msg">Could not load the {html.escape(what)}: '
                      f"{html.escape(text)}</div>")
            self.session.notify(f"Export: {what}", text, color="red")
        except Exception as e:  # never let an export take the tab down
            text = _cap(f"{type(e).__name__}: {e}")
            self._say(f'<div class="msg">The {html.escape(what)} failed: '
                      f"{html.escape(text)}</div>")
            self.session.notify(f"Export: {what} failed", text, color="red")
        finally:
            if heavy:
                _HEAVY.release()
            self._busy.release()

    def _send(self, name: str, data: bytes) -> None:
        self.session.client.send_file_download(name, data, save_immediately=True)

    def current_state(self) -> LabState:
        """The tab's state with its current camera (when the browser has reported one)."""
        state = self.session.state
        cam = self.session.camera()
        return state if cam is None else state.replace(camera=cam)

    def _render(self) -> tuple[bytes, str]:
        width, height = RESOLUTIONS[self.resolution.value]
        png = request_render(self.session.client, width=width, height=height,
                             timeout=RENDER_TIMEOUT)
        rgba = pack.decode_render(png, width=width, height=height)
        del png
        background = self.background.value
        scene = self.session.scene
        legend = scene.legend_lines if scene is not None else ()  # the page's, as shown
        return (pack.screenshot_png(rgba, background=background, legend=legend),
                f"{width}x{height}")

    def _history_figure(self) -> Any:
        h = self.session.history.arrays()
        if len(h["t"]) < 2:
            return None
        return pack.history_plot(h["t"], h["q"], h["T"], h["V"], self.session.state)

    # --- actions (each returns the status line) -----------------------------------------
    def screenshot(self) -> str:
        png, size = self._render()
        name = f"rpr-lab-screenshot-{size}-{self.background.value}.png"
        self._send(name, png)
        return f"Sent <strong>{html.escape(name)}</strong> ({len(png) // 1024} KiB)."

    def arm_figure(self) -> str:
        fmt = self.figure_format.value
        data = figures.figure_bytes(figures.arm_figure(self.current_state()), fmt)
        self._send(f"rpr-lab-arm.{fmt}", data)
        return f"Sent <strong>rpr-lab-arm.{html.escape(fmt)}</strong>."

    def plots(self) -> str:
        fig = self._history_figure()
        if fig is None:
            raise ValueError("there are no live plots yet: run a simulation first "
                             "(Simulation panel)")
        fmt = self.figure_format.value
        self._send(f"rpr-lab-plots.{fmt}", figures.figure_bytes(fig, fmt))
        return f"Sent <strong>rpr-lab-plots.{html.escape(fmt)}</strong>."

    def latex(self) -> str:
        self._send("rpr-lab-dynamics.tex", dynamics_latex(self.session.state).encode("utf-8"))
        return ("Sent <strong>rpr-lab-dynamics.tex</strong> "
                "(needs <code>\\usepackage{amsmath}</code>).")

    def state_file(self) -> str:
        self._send("rpr-lab-state.json", self.current_state().to_json().encode("utf-8"))
        return ("Sent <strong>rpr-lab-state.json</strong>; load it back with "
                "<em>Load a state file</em>.")

    def make_link(self) -> str:
        link = pack.state_link(self.session.server.url, self.current_state())
        self.link.value = link  # type: ignore[misc]
        return f'<a href="{html.escape(link)}">Open this state</a> — or copy the link above.'

    def figure_pack(self) -> str:
        state = self.current_state()
        extra: dict[str, bytes] = {}
        png, size = self._render()
        extra[f"screenshot-{size}.png"] = png
        fig = self._history_figure()
        if fig is not None:
            for fmt in FIGURE_FORMATS:
                extra[f"live-plots.{fmt}"] = figures.figure_bytes(fig, fmt)
        link = pack.state_link(self.session.server.url, state)
        extra["state-link.txt"] = (link + "\n").encode("utf-8")
        files = pack.export_files(state, simulation=False, extra=extra)
        data = pack.zip_bytes(files)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        self._send(f"rpr-lab-figure-pack-{stamp}.zip", data)
        return (f"Sent the figure pack ({len(files)} files, {len(data) // 1024} KiB): "
                + html.escape(", ".join(files)) + ".")

    def load_upload(self) -> str:
        f = self.upload.value
        if len(f.content) > MAX_STATE_FILE_BYTES:
            raise ValueError(f"the file is {len(f.content)} bytes; a state file is at most "
                             f"{MAX_STATE_FILE_BYTES} bytes")
        state = LabState.from_json(f.content)
        self.session.apply(state)
        return f"Loaded <strong>{html.escape(excerpt(f.name))}</strong>."

    def _open_link(self) -> None:
        text = self.open_link.value.strip()
        if not text:
            return

        def load() -> str:
            state = pack.state_from_text(text)
            self.session.apply(state)
            self.open_link.value = ""  # type: ignore[misc]
            return "Opened the state of the link."

        self._run("state link", load)


def _cap(text: str, limit: int = 400) -> str:
    """A message as shown: at most ``limit`` characters (an unexpected error can quote anything)."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


EXPORT: PanelKey[ExportPanel] = PanelKey("export")


def build(session: Session) -> None:
    """Add the Export folder to the tab of ``session``."""
    # Kept on the session (a cycle the GC frees with the tab): a WeakKeyDictionary whose value
    # holds its session never lets a closed tab go.
    session.registry.add(EXPORT, ExportPanel(session))


def panel_of(session: Session) -> ExportPanel | None:
    """The Export panel of ``session`` (tests drive it directly)."""
    return session.registry.get(EXPORT)
