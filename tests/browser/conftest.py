"""Browser-test infrastructure: a LabServer in-process, headless Chromium, and page helpers.

Fixtures
--------
lab_server (module)
    A running ``app.server.LabServer`` on a free port (one per test module).
browser_pool (session)
    Headless Chromium processes (Debian's /usr/bin/chromium, no network), one per tab that a
    test keeps open at the same time.
browser_context (session)
    The first of them (a persistent context).
lab_page (function)
    A ``LabPage``: a new tab on ``lab_server`` with its ``Session``, page errors collected.
module_lab_page (module), shared_lab_page (function)
    One tab shared by a module's tests; ``shared_lab_page`` resets it to defaults first.
new_lab_page (function)
    Factory: ``new_lab_page(query="")`` opens more tabs (e.g. for two-tab tests).
artifacts_dir (session)
    ``test-artifacts/`` at the repository root (gitignored), for screenshots.

Skip rules: with ``CI=true`` browser tests must run: a missing Chromium or Playwright fails them
loudly. Elsewhere they are skipped with the reason.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = os.environ.get("RPR_LAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
VIEWPORT: Any = {"width": 1200, "height": 820}
REPO = Path(__file__).resolve().parents[2]
IN_CI = os.environ.get("CI", "").lower() == "true"


def browser_unavailable_reason() -> str | None:
    """Why the browser tests cannot run here, or None."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright is not installed (pip install '.[test]')"
    if not (Path(CHROMIUM).exists() or shutil.which(CHROMIUM)):
        return f"no Chromium at {CHROMIUM} (apt-get install chromium, or set RPR_LAB_CHROMIUM)"
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    here = Path(__file__).parent
    reason = browser_unavailable_reason()
    for item in items:
        if here not in Path(str(item.fspath)).parents:
            continue
        item.add_marker(pytest.mark.browser)
        if reason is not None and not IN_CI:
            item.add_marker(pytest.mark.skip(reason=f"browser tests skipped: {reason}"))


# --- fixtures -----------------------------------------------------------------------------
@pytest.fixture(scope="session")
def artifacts_dir() -> Path:
    d = REPO / "test-artifacts"
    d.mkdir(exist_ok=True)
    return d


class BrowserPool:
    """Headless Chromium processes, started on demand.

    Two tabs open at once in ONE Chromium process are slow here: the second tab waits ~20 s for
    its WebGL context (SwiftShader). Each tab a test keeps open at the same time therefore gets
    its own browser process: ``get(0)`` for the first tab, ``get(1)`` for the second, ...
    """

    def __init__(self, pw: Any) -> None:
        self._pw = pw
        self._contexts: list[Any] = []
        self._profiles: list[str] = []
        self._busy: list[int] = []  # lab tabs open in each process

    @property
    def playwright(self) -> Any:
        """The Playwright instance, for a test that launches a Chromium of its own (e.g. with
        another fontconfig)."""
        return self._pw

    def get(self, i: int) -> Any:
        while len(self._contexts) <= i:
            profile = tempfile.mkdtemp(prefix="rpr-lab-chromium-")
            self._profiles.append(profile)
            self._contexts.append(self._pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS,
                viewport=VIEWPORT, accept_downloads=True))
            self._busy.append(0)
        return self._contexts[i]

    def acquire(self) -> tuple[int, Any]:
        """A browser process with no lab tab open in it (launched if needed)."""
        for i, n in enumerate(self._busy):
            if n == 0:
                break
        else:
            i = len(self._contexts)
        ctx = self.get(i)
        self._busy[i] += 1
        return i, ctx

    def release(self, i: int) -> None:
        self._busy[i] = max(0, self._busy[i] - 1)

    def close(self) -> None:
        for ctx in self._contexts:
            try:
                ctx.close()
            except Exception:
                pass
        for profile in self._profiles:
            shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="session")
def browser_pool() -> Iterator[BrowserPool]:
    reason = browser_unavailable_reason()
    if reason is not None:
        if IN_CI:
            pytest.fail(f"CI=true but the browser tests cannot run: {reason}", pytrace=False)
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        pool = BrowserPool(pw)
        try:
            yield pool
        finally:
            pool.close()


@pytest.fixture(scope="session")
def browser_context(browser_pool: BrowserPool) -> Any:
    """The first Chromium process's persistent context (one open tab at a time is fast)."""
    return browser_pool.get(0)


@pytest.fixture(scope="module")
def lab_server() -> Iterator[Any]:
    from app.config import ServerConfig
    from app.server import LabServer

    lab = LabServer(ServerConfig(port=0)).start()
    try:
        yield lab
    finally:
        lab.stop()


class LabPage:
    """One browser tab on the lab, with its server-side ``Session``."""

    def __init__(self, page: Any, session: Any, errors: list[str]) -> None:
        self.page = page
        self.session = session
        self.errors = errors

    # --- finding widgets ----------------------------------------------------------------
    def label_for(self, label: str) -> str:
        """The UUID of the input whose label text is exactly ``label``."""
        loc = self.page.locator("label").filter(has_text=re.compile(rf"^\s*{re.escape(label)}\s*$"))
        loc.first.wait_for(state="attached", timeout=15_000)
        uid = loc.first.get_attribute("for")
        assert uid, f"no input labelled {label!r}"
        return uid

    def slider_thumb(self, label: str) -> Any:
        return self.page.locator(f'[id="{self.label_for(label)}"] [role="slider"]').first

    def input_for(self, label: str) -> Any:
        """The text/number ``<input>`` labelled ``label``."""
        uid = self.label_for(label)
        direct = self.page.locator(f'input[id="{uid}"], [id="{uid}"] input')
        if direct.count():
            return direct.first
        # Text inputs carry no id: take the input of the label's row.
        return self.page.locator(
            f'xpath=//label[@for="{uid}"]/ancestor::*[.//input][1]//input').first

    def type_into(self, label: str, text: str) -> None:
        """Replace the text of the input ``label`` and press Enter."""
        self.page.bring_to_front()
        box = self.input_for(label)
        box.scroll_into_view_if_needed()
        box.fill(text)
        box.press("Enter")

    def press_slider(self, label: str, key: str = "ArrowRight", times: int = 1,
                     delay_ms: float = 0.0) -> None:
        """Focus the slider ``label`` and press ``key`` ``times`` times (one step each)."""
        self.page.bring_to_front()  # background tabs get no animation frames
        thumb = self.slider_thumb(label)
        thumb.scroll_into_view_if_needed()
        thumb.focus()
        for _ in range(times):
            thumb.press(key)
            if delay_ms:
                self.page.wait_for_timeout(delay_ms)

    def open_folder(self, title: str, probe: str | None = None) -> None:
        """Expand the panel folder whose header reads ``title``.

        ``probe`` is a selector of something inside the folder: if it is visible already the
        folder is open and is left alone (a click would collapse it).
        """
        self.page.bring_to_front()
        if probe is not None and self.page.locator(probe).first.is_visible():
            return
        header = self.page.get_by_text(title, exact=True).first
        header.click()
        if probe is not None:
            self.page.locator(probe).first.wait_for(state="visible", timeout=15_000)
        else:
            self.page.wait_for_timeout(200)

    def button(self, name: str) -> Any:
        return self.page.get_by_role("button", name=name, exact=True).first

    def pick(self, select: Any, option: str) -> None:
        """Choose ``option`` in the Mantine Select ``select`` (a locator of its input) as a
        student does: open it and click the option (a click can land before it opens: up to
        five tries)."""
        select.scroll_into_view_if_needed()
        for _ in range(5):
            if select.get_attribute("aria-expanded") != "true":
                select.click()
            try:
                self.wait_for(lambda: select.get_attribute("aria-expanded") == "true"
                              and select.get_attribute("aria-controls"), 5, "the listbox")
            except AssertionError:
                continue
            listbox = self.page.locator(f'[id="{select.get_attribute("aria-controls")}"]')
            choice = listbox.get_by_role("option", name=option, exact=True).first
            try:
                choice.wait_for(state="visible", timeout=5_000)
            except Exception:
                continue
            choice.click()
            self.page.wait_for_timeout(200)
            return
        raise AssertionError(f"could not choose {option!r}")

    # --- reading what the page shows ----------------------------------------------------
    def read_text(self, key: str) -> str:
        """The text shown for the live value ``key`` (elements with ``data-k=key``)."""
        return str(self.page.locator(f'[data-k="{key}"]').first.text_content()).strip()

    def read(self, key: str) -> float:
        """The number shown for ``key``, parsed (real minus signs, ``e`` notation)."""
        return parse_number(self.read_text(key))

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 10.0,
                 what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        last: Exception | None = None
        while time.monotonic() < deadline:
            try:
                if predicate():
                    return
            except Exception as e:  # element not there yet
                last = e
            self.page.wait_for_timeout(50)
        raise AssertionError(f"timed out waiting for {what}" + (f" ({last!r})" if last else ""))

    def wait_shown(self, key: str, value: float, rel: float = 6e-4, abs_: float = 1e-9,
                   timeout: float = 10.0) -> None:
        """Wait until the page shows ``value`` for ``key`` to display precision."""
        self.wait_for(lambda: math.isclose(self.read(key), value, rel_tol=rel, abs_tol=abs_),
                      timeout, f"{key} to show {value}")

    def canvas_png(self) -> bytes:
        return bytes(self.page.locator("canvas").first.screenshot())


def parse_number(text: str) -> float:
    """Parse a number as the app prints it: ``"−1.234e-03"``, ``"+0.5000"``, ``"0"``."""
    t = text.replace("\u2212", "-").replace("\u2009", " ").strip()
    m = re.match(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?", t)
    if not m:
        raise ValueError(f"not a number: {text!r}")
    return float(m.group(0))


def _open(browser_context: Any, lab_server: Any, query: str = "") -> LabPage:
    before = {s.client_id for s in lab_server.sessions}
    page = browser_context.new_page()
    page.set_default_timeout(90_000)  # software WebGL on a shared 2-core machine is slow
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    q = "fixedDpr=0.5" + (f"&{query.lstrip('?&')}" if query else "")
    page.goto(f"{lab_server.url}?{q}")
    deadline = time.monotonic() + 60
    session = None
    while time.monotonic() < deadline and session is None:
        new = [s for s in lab_server.sessions if s.client_id not in before and s.ready]
        session = new[0] if new else None
        if session is None:
            page.wait_for_timeout(50)
    assert session is not None, "no session appeared for the new tab"
    page.locator('[data-k="tau1"]').first.wait_for(state="attached", timeout=90_000)
    session.wait_idle()
    return LabPage(page, session, errors)


@dataclass(frozen=True)
class Chromium:
    """How this suite launches Chromium and opens the lab, for a test that needs a browser of
    its own (an emulated device, another fontconfig). A fixture, not a module-level lookup: every
    conftest.py is a module named ``conftest``, so ``sys.modules`` cannot tell them apart."""

    executable: str = CHROMIUM
    args: tuple[str, ...] = tuple(CHROMIUM_ARGS)
    viewport: Any = field(default_factory=lambda: dict(VIEWPORT))

    def open_lab(self, context: Any, lab_server: Any, query: str = "") -> LabPage:
        """A new page of ``context`` on the lab, once its session is ready."""
        return _open(context, lab_server, query)


@pytest.fixture(scope="session")
def chromium() -> Chromium:
    return Chromium()


@pytest.fixture
def new_lab_page(browser_pool: BrowserPool, lab_server: Any) -> Iterator[Callable[..., LabPage]]:
    """Factory: each call opens one more tab (in a Chromium process of its own, see BrowserPool)."""
    opened: list[tuple[int, LabPage]] = []

    def factory(query: str = "") -> LabPage:
        i, ctx = browser_pool.acquire()
        try:
            lp = _open(ctx, lab_server, query)
        except BaseException:
            browser_pool.release(i)
            raise
        opened.append((i, lp))
        return lp

    yield factory
    for i, lp in opened:
        lp.page.close()
        browser_pool.release(i)


@pytest.fixture
def lab_page(new_lab_page: Callable[..., LabPage]) -> LabPage:
    """A fresh tab for one test."""
    return new_lab_page()


@pytest.fixture(scope="module")
def module_lab_page(browser_pool: BrowserPool, lab_server: Any) -> Iterator[LabPage]:
    """One tab shared by the tests of a module (opening a tab costs seconds of WebGL set-up).

    Use ``reset_lab_page`` at the start of each test to put its session back to defaults.
    """
    i, ctx = browser_pool.acquire()
    try:
        lp = _open(ctx, lab_server)
        yield lp
        lp.page.close()
    finally:
        browser_pool.release(i)


def reset_lab_page(lp: LabPage) -> LabPage:
    """Put a shared tab back to the default state (no simulation, default view and camera)."""
    from rpr_core.lab_state import LabState

    s = lp.session
    s.reset_simulation()
    s.apply(LabState())
    s.show_panels(None)
    s.wait_idle()
    lp.errors.clear()
    return lp


@pytest.fixture
def shared_lab_page(module_lab_page: LabPage) -> LabPage:
    """The module's shared tab, reset to the default state for this test."""
    return reset_lab_page(module_lab_page)
