"""The Export panel in headless Chromium: screenshot, LaTeX, state file and state link downloads."""

from __future__ import annotations

import io
import re
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

import rpr_core
from app.panels.export import panel_of
from rpr_core import RPRParams
from rpr_core.lab_state import LabState

pytestmark = pytest.mark.browser

NUMBER = re.compile(r"(-?\d+(?:\.\d+)?)(?:\s*\\times\s*10\^\{(-?\d+)\})?")


SLOW = 90_000  # [ms] software WebGL on a shared 2-core machine can stall a page for seconds


def _patient(lp: Any) -> Any:
    """The page with long default timeouts, rendering less (smaller viewport)."""
    lp.page.set_default_timeout(SLOW)
    lp.page.set_viewport_size({"width": 1000, "height": 720})
    return lp


def _leave(lp: Any) -> None:
    """Close the tab's session (the page stops rendering) once a test is done with it."""
    lp.page.goto("about:blank")


def _panel(lp: Any) -> Any:
    panel = panel_of(lp.session)
    assert panel is not None, "no Export panel in this tab"
    return panel


def _click(locator: Any) -> None:
    """Click without Playwright's wait for a still frame: software WebGL on a loaded 2-core
    machine can take seconds per frame, and the click target does not move."""
    locator.wait_for(state="attached", timeout=SLOW)
    locator.dispatch_event("click", timeout=SLOW)


def _open_export(lp: Any) -> None:
    """Expand the Export folder unless it is open (its first button is visible)."""
    first = lp.page.get_by_role("button", name="Download screenshot (PNG)", exact=True).first
    header = lp.page.get_by_text("Export", exact=True).first
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if first.count() and first.is_visible():
            return
        _click(header)  # a click lost on a slow page is repeated
        try:
            first.wait_for(state="visible", timeout=30_000)
            return
        except Exception:
            continue
    raise AssertionError("the Export folder did not open")


def _download(lp: Any, button: str, tmp_path: Path, timeout: float = 120_000) -> Path:
    """Open the Export folder, click ``button`` and return the downloaded file."""
    _open_export(lp)
    btn = lp.page.get_by_role("button", name=button, exact=True).first
    with lp.page.expect_download(timeout=timeout) as info:
        _click(btn)
    dl = info.value
    path = tmp_path / dl.suggested_filename
    dl.save_as(str(path))
    return path


def _blank(img: Image.Image) -> bool:
    a = np.asarray(img.convert("RGB"), dtype=float)
    return bool(a.std() < 3.0)


@pytest.mark.parametrize("case", [("1920 × 1080 (Full HD)", (1920, 1080), "transparent")])
def test_screenshot_is_a_png_of_the_requested_size(
        lab_page: Any, tmp_path: Path, artifacts_dir: Path,
        case: tuple[str, tuple[int, int], str]) -> None:
    label, size, background = case
    lp = _patient(lab_page)
    panel = _panel(lp)
    panel.resolution.value = label
    panel.background.value = background
    path = _download(lp, "Download screenshot (PNG)", tmp_path)
    assert path.name == f"rpr-lab-screenshot-{size[0]}x{size[1]}-{background}.png"
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    img = Image.open(io.BytesIO(data))
    assert img.size == size
    if background == "white":
        assert img.mode == "RGB"
        rgb = np.asarray(img)
        assert (rgb == 255).all(axis=2).mean() > 0.2  # mostly white page...
    else:
        assert img.mode == "RGBA"
        alpha = np.asarray(img)[..., 3]
        # ...with a see-through background
        assert (alpha == 0).mean() > 0.05 and (alpha == 255).mean() > 0.001
    assert not _blank(img)  # ...and the arm drawn on it
    # The link colours are in the picture (link 1 blue, link 2 orange, link 3 green).
    rgb = np.asarray(img.convert("RGB"), dtype=int)
    from app.style import LINK_COLORS, VECTOR_COLORS

    for colour in LINK_COLORS:
        near = (np.abs(rgb - np.array(colour)).sum(axis=2) < 90).sum()
        assert near > 20, colour
    # The legend the page shows over the view is in the picture too: its swatches, exactly, in
    # the bottom-left corner.
    corner = rgb[-size[1] // 4:, :size[0] // 2].reshape(-1, 3)
    for colour in (*LINK_COLORS, VECTOR_COLORS["force"], VECTOR_COLORS["moment"]):
        assert (corner == colour).all(axis=1).sum() > 20, colour
    img.save(artifacts_dir / f"export-screenshot-{size[0]}x{size[1]}-{background}.png")
    assert lp.errors == []


def _parse_numeric(tex: str, name: str) -> list[np.ndarray]:
    m = re.search(rf"% numeric {name}\b[^\n]*\n\\begin\{{equation\}}(.*?)\\end\{{equation\}}",
                  tex, re.S)
    assert m is not None, name
    out = []
    for body in re.findall(r"\\begin\{bmatrix\}(.*?)\\end\{bmatrix\}", m.group(1), re.S):
        if "\\tau_1" in body:
            continue
        rows = []
        for row in body.split("\\\\"):
            cells = []
            for cell in row.split("&"):
                mm = NUMBER.fullmatch(cell.strip())
                assert mm is not None, cell
                cells.append(float(mm.group(1)) * 10.0 ** int(mm.group(2) or 0))
            rows.append(cells)
        out.append(np.array(rows))
    return out


def test_latex_download_matches_the_shown_numbers(lab_page: Any, tmp_path: Path) -> None:
    lp = _patient(lab_page)
    q, qd, qdd = (0.42, 0.13, -0.77), (0.6, -0.25, 1.3), (-0.4, 0.8, 0.9)
    lp.session.set_state(q=q, qd=qd, qdd=qdd)
    lp.session.wait_idle()
    lp.wait_shown("tau1", float(rpr_core.inverse_dynamics(q, qd, qdd, RPRParams())[0]),
                  timeout=60)
    tex = _download(lp, "D, C, g, τ as LaTeX (.tex)", tmp_path).read_text()
    assert "\\begin{bmatrix}" in tex and "\\tag{25}" in tex
    (D,) = _parse_numeric(tex, "D")
    (C,) = _parse_numeric(tex, "C")
    (g,) = _parse_numeric(tex, "g")
    *_, tau = _parse_numeric(tex, "tau")
    shown = {f"d{i}{j}": D[i - 1, j - 1] for i in (1, 2, 3) for j in (1, 2, 3) if i <= j}
    shown.update({f"C{i}{j}": C[i - 1, j - 1] for i in (1, 2, 3) for j in (1, 2, 3)})
    shown.update({f"g{i}": g[i - 1, 0] for i in (1, 2, 3)})
    shown.update({f"tau{i}": tau[i - 1, 0] for i in (1, 2, 3)})
    for key, in_latex in shown.items():
        on_page = lp.read(key)
        # Both show 4 significant digits of the same number.
        assert abs(on_page - in_latex) <= 1e-3 * max(abs(in_latex), 1e-3), (key, on_page,
                                                                          in_latex)
    assert lp.errors == []


def test_state_link_reopens_the_same_state(new_lab_page: Any, tmp_path: Path) -> None:
    first = _patient(new_lab_page())
    params = RPRParams(m1=2.7, m3=0.65, l1=0.58, g=0.0)
    first.session.set_params(params)
    first.session.set_state(q=(1.1, 0.27, -0.45), qd=(0.3, 0.05, -0.9), qdd=(0.2, 0.0, 0.1))
    first.session.set_view(show_frames=False, show_velocities=True)
    first.session.wait_idle()
    _open_export(first)
    _click(first.button("Make a state link"))
    panel = _panel(first)
    first.wait_for(lambda: panel.link.value.startswith("http"), timeout=60, what="the link")
    link = panel.link.value
    # The link is shown in the page too.
    first.wait_for(lambda: any(link == v for v in first.page.locator("input").evaluate_all(
        "els => els.map(e => e.value)")), timeout=60, what="the link in the page")
    expected = first.session.state
    query = link.split("?", 1)[1]
    _leave(first)
    second = _patient(new_lab_page(query))
    second.wait_for(lambda: second.session.state.params == params, timeout=60,
                    what="the linked state to be applied")
    got = second.session.state
    assert (got.q, got.qd, got.qdd, got.params, got.view) == (
        expected.q, expected.qd, expected.qdd, expected.params, expected.view)
    tau = rpr_core.inverse_dynamics(expected.q, expected.qd, expected.qdd, params)
    second.wait_shown("tau1", float(tau[0]), timeout=60)
    assert first.errors == [] and second.errors == []


def test_state_file_loads_back(new_lab_page: Any, tmp_path: Path) -> None:
    first = _patient(new_lab_page())
    first.session.set_state(q=(-0.8, 0.05, 2.0), qd=(0.0, 0.1, 0.0))
    first.session.wait_idle()
    path = _download(first, "Download state file (JSON)", tmp_path)
    saved = LabState.from_json(path.read_text())
    assert saved.q == first.session.state.q and saved.camera is not None
    _leave(first)
    second = _patient(new_lab_page())
    _open_export(second)
    # The upload button's hidden file input (what the file chooser fills in): id file_upload_<uuid>.
    button = second.page.get_by_role("button", name="Load a state file", exact=True).first
    button.wait_for(state="attached", timeout=60_000)
    uid = button.get_attribute("id")
    second.page.locator(f'[id="file_upload_{uid}"]').set_input_files(str(path),
                                                                     timeout=60_000)
    second.wait_for(lambda: second.session.state.q == saved.q, timeout=60,
                    what="the uploaded state")
    assert second.session.state.qd == saved.qd


def test_figure_pack_holds_everything(lab_page: Any, tmp_path: Path) -> None:
    lp = _patient(lab_page)
    panel = _panel(lp)
    panel.resolution.value = "1280 × 720"
    panel.background.value = "white"
    path = _download(lp, "Download figure pack (zip)", tmp_path, timeout=180_000)
    with zipfile.ZipFile(path) as zf:
        names = {n.split("/", 1)[1] for n in zf.namelist()}
        assert {"arm.svg", "arm.pdf", "arm.png", "dynamics.tex", "state.json",
                "screenshot-1280x720.png", "state-link.txt"} <= names
        state = LabState.from_json(zf.read("rpr-lab-export/state.json"))
        assert state.q == lp.session.state.q
        link = zf.read("rpr-lab-export/state-link.txt").decode().strip()
        assert LabState.from_query(link.split("?", 1)[1]) == state
        img = Image.open(io.BytesIO(zf.read("rpr-lab-export/screenshot-1280x720.png")))
        # The screenshot of the requested size, composited onto white, with the arm on it.
        assert img.size == (1280, 720) and img.mode == "RGB"
        assert (np.asarray(img) == 255).all(axis=2).mean() > 0.2
        assert not _blank(img)
