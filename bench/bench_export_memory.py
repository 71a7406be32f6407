"""Memory high-water mark of the heaviest export a student can ask for (one run).

The heaviest export is the figure pack with a 3840 × 2160 screenshot (the render, the PNG on
white, the figures). A headless Chromium tab asks for it through the Export panel's own code path
(``ExportPanel.figure_pack``), and the server process's peak resident memory above its resident
memory just before is read from ``/proc/self/status`` (VmHWM, reset through
``/proc/self/clear_refs``). The reference, in the same run and the same tab: one 4K screenshot
taken the way the lab did before (viser's ``get_render`` decoding the reply itself, alpha
compositing in float64).

At most ``app.panels.export.MAX_HEAVY_EXPORTS`` heavy exports run at once on the whole server, so
the server's worst case is that many times the figure pack's peak.

Run: ``python3 bench/bench_export_memory.py`` (from the repository root). Needs Playwright and
/usr/bin/chromium. Linux only (/proc).
"""

from __future__ import annotations

import io
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT: Any = {"width": 1200, "height": 820}
RESOLUTION = "3840 × 2160 (4K)"


def _status_kib(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def peak_above_now(action: Any) -> tuple[float, Any]:
    """(peak resident memory during ``action()`` above the resident memory before it [MiB],
    what it returned)."""
    import gc

    gc.collect()
    Path("/proc/self/clear_refs").write_text("5")  # VmHWM := VmRSS
    before = _status_kib("VmRSS")
    out = action()
    return (_status_kib("VmHWM") - before) / 1024.0, out


def old_screenshot(client: Any, width: int, height: int) -> bytes:
    """A 4K screenshot as the lab took it before: viser decodes, compositing in float64."""
    import numpy as np
    from PIL import Image

    img = client.get_render(height=height, width=width, transport_format="png", timeout=120)
    alpha = img[..., 3:4].astype(np.float64) / 255.0
    rgb = img[..., :3].astype(np.float64) * alpha + 255.0 * (1.0 - alpha)
    buf = io.BytesIO()
    Image.fromarray(np.rint(rgb).astype(np.uint8), "RGB").save(buf, format="PNG")
    return buf.getvalue()


def main() -> None:
    from playwright.sync_api import sync_playwright

    from app.config import ServerConfig
    from app.panels.export import MAX_HEAVY_EXPORTS, RESOLUTIONS, panel_of
    from app.server import LabServer

    width, height = RESOLUTIONS[RESOLUTION]
    lab = LabServer(ServerConfig(port=0)).start()
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(prefix="rpr-bench-"), executable_path=CHROMIUM, headless=True,
                args=ARGS, viewport=VIEWPORT, accept_downloads=True)
            page = ctx.new_page()
            page.goto(lab.url)
            session = lab.wait_for_sessions(1, timeout=120)[0]
            session.wait_idle(timeout=60)
            time.sleep(2.0)  # the first WebGL frames
            panel = panel_of(session)
            assert panel is not None
            panel.resolution.value = RESOLUTION  # type: ignore[misc]
            panel.background.value = "white"  # type: ignore[misc]
            old_screenshot(session.client, width, height)  # warm-up: imports, first 4K frame
            panel.screenshot()
            old, _ = peak_above_now(lambda: old_screenshot(session.client, width, height))
            shot, _ = peak_above_now(panel.screenshot)
            pack, status = peak_above_now(panel.figure_pack)
            ctx.close()
    finally:
        lab.stop()
    print(f"4K screenshot, before (viser decodes, float64 blend): {old:7.1f} MiB above resident")
    print(f"4K screenshot, now (checked PNG, uint8 blend):        {shot:7.1f} MiB   "
          f"ratio {shot / old:.2f}")
    print(f"4K figure pack, now:                                  {pack:7.1f} MiB   "
          f"ratio {pack / old:.2f}")
    print(f"server-wide worst case ({MAX_HEAVY_EXPORTS} heavy exports at once): "
          f"{MAX_HEAVY_EXPORTS * pack:.1f} MiB")
    print(f"({status[:80]}…)")


if __name__ == "__main__":
    main()
