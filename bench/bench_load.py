"""Load: N protocol-level clients hammer one server; a browser tab's latency and the server's CPU.

The server runs as its own process (``python -m app``, loopback only). For each client count in
``--counts`` (cumulative: clients are added, never dropped between steps) this script:

- connects protocol-level websocket clients (tests/protocol/viser_client.py) that, by
  ``--mode``, each press Play and run their own live simulation (``sim``), move sliders at 10 Hz
  (``slider``), or both (``both``);
- measures a headless-Chromium tab's slider-to-screen latency: ArrowRight on its q3 slider until
  the page shows the new d12 (``data-v`` of the live number changes), and until its 3D view has
  been redrawn with the moved arm (``bench_latency.one_press``);
- measures the server's update latency as a protocol client sees it: q1 moved, until the tau1
  it is sent equals tau1 computed here with rpr_core (the same state);
- reads the server's CPU time (/proc) over the measuring window.

It prints one row per count, the ratios to the count-0 row, the client count at which the
browser latency doubles (first measured count where median >= 2x), and the server log's error
lines. Loops are bounded in count and time; only 127.0.0.1 is contacted.

    python bench/bench_load.py                          # counts 0,10,20,40, mode sim
    python bench/bench_load.py --counts 0,5,10 --mode both --presses 6
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "protocol"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_latency import one_press  # noqa: E402
from bench_soak import cpu_seconds, free_port, server_errors, start_server  # noqa: E402
from viser_client import ProtocolClient  # noqa: E402

from rpr_core import RPRParams, inverse_dynamics  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
SLIDERS = ("q₁ [rad]", "q₃ [rad]", "q̇₁ [rad/s]")
GOAL_N = 40  # clients at which the browser latency must stay within 2x of N = 0


class Movers:
    """One thread moving one slider of every registered client at 10 Hz (bounded run)."""

    def __init__(self, max_seconds: float) -> None:
        self.clients: list[tuple[ProtocolClient, str]] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.sent = 0
        self._deadline = time.monotonic() + max_seconds
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def add(self, c: ProtocolClient, k: int) -> None:
        uid = c.find(SLIDERS[k % 2])
        with self._lock:
            self.clients.append((c, uid))

    def _run(self) -> None:
        k = 0
        while not self._stop.is_set() and time.monotonic() < self._deadline:
            t = time.monotonic()
            with self._lock:
                clients = list(self.clients)
            for c, uid in clients:
                try:
                    c.set_value(uid, round(float(np.sin(0.3 * k + hash(uid) % 7)), 2))
                    self.sent += 1
                except Exception:
                    pass
            k += 1
            self._stop.wait(max(0.0, 0.1 - (time.monotonic() - t)))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


def browser_latency(page: object, presses: int) -> list[tuple[float, float]]:
    """Seconds from an ArrowRight on q3 to (the page showing the new d12, the 3D view redrawn
    with the moved arm), ``presses`` times (``bench_latency.one_press``)."""
    label = page.locator("label").filter(has_text="q₃ [rad]").first  # type: ignore[attr-defined]
    uid = label.get_attribute("for")
    thumb = page.locator(f'[id="{uid}"] [role="slider"]').first  # type: ignore[attr-defined]
    out = []
    for i in range(presses):
        key = "ArrowRight" if (i // 10) % 2 == 0 else "ArrowLeft"
        text, scene = one_press(page, thumb, '[data-k="d12"]', key=key, attr="data-v")
        out.append((text / 1e3, scene / 1e3))
        page.wait_for_timeout(150)  # type: ignore[attr-defined]
    return out


def protocol_latency(probe: ProtocolClient, probes: int) -> list[float]:
    """Seconds from moving q1 to the probe being sent tau1 at the new state (rpr_core)."""
    uid = probe.find("q₁ [rad]")
    params = RPRParams()
    out = []
    for i in range(probes):
        q1 = round(0.05 * (i + 1), 2) * (1 if i % 2 else -1)
        want = float(inverse_dynamics(np.array([q1, 0.0, 0.0]), np.zeros(3), np.zeros(3),
                                      params)[0])
        t0 = time.perf_counter()
        probe.set_value(uid, q1)
        probe.wait_for(lambda: (v := probe.live_value("tau1")) is not None
                       and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 120, "tau1")
        out.append(time.perf_counter() - t0)
        time.sleep(0.15)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="0,10,20,40", help="client counts (cumulative)")
    ap.add_argument("--mode", choices=("sim", "slider", "both"), default="sim")
    ap.add_argument("--presses", type=int, default=8, help="browser key presses per count")
    ap.add_argument("--probes", type=int, default=8, help="protocol probes per count")
    ap.add_argument("--settle", type=float, default=3.0, help="seconds before measuring")
    ap.add_argument("--log", type=Path, default=REPO / "test-artifacts" / "load-server.log")
    args = ap.parse_args(argv)
    counts = sorted({int(x) for x in args.counts.split(",")})
    args.log.parent.mkdir(parents=True, exist_ok=True)
    from playwright.sync_api import sync_playwright

    port = free_port()
    url = f"http://127.0.0.1:{port}/"
    server = start_server(port, args.log)
    clients: list[ProtocolClient] = []
    movers = Movers(max_seconds=3600)
    rows: list[tuple[Any, ...]] = []
    errors: list[str] = []
    stopped = ""
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(prefix="rpr-load-"), executable_path=CHROMIUM, headless=True,
                args=CHROMIUM_ARGS, viewport={"width": 1200, "height": 820})
            page = ctx.new_page()
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(url + "?fixedDpr=0.5")
            page.locator('[data-k="d12"]').first.wait_for(state="attached", timeout=120_000)
            page.wait_for_timeout(1000)
            probe = ProtocolClient(url)
            probe.find("q₁ [rad]", timeout=120)
            probe.click(probe.find("Detach: explore on my own"))
            for n in counts:
                try:
                    rows.append(measure_step(n, args, url, clients, movers, server=server,
                                             page=page, probe=probe))
                except (Exception, KeyboardInterrupt) as e:  # report what was measured
                    stopped = f"stopped while adding clients for N = {n}: {e!r}"
                    print("  " + stopped, flush=True)
                    break
            ctx.close()
    finally:
        movers.stop()
        for c in clients:
            c.close()
        server.terminate()
        try:
            server.wait(timeout=15)
        except Exception:
            server.kill()
    report(rows, args, movers, errors, stopped)
    return 0


def measure_step(n: int, args: argparse.Namespace, url: str, clients: list[ProtocolClient],
                 movers: Movers, *, server: Any, page: Any,
                 probe: ProtocolClient) -> tuple[Any, ...]:
    """Add clients up to ``n``, let them run, measure; one row of the table."""
    t_conn = time.perf_counter()
    while len(clients) < n:
        c = ProtocolClient(url, connect_timeout=120)
        c.find("Run", timeout=300)
        if args.mode in ("sim", "both"):
            c.set_value(c.find("Run"), "Play")
        if args.mode in ("slider", "both"):
            movers.add(c, len(clients))
        clients.append(c)
    t_conn = time.perf_counter() - t_conn
    time.sleep(args.settle)
    cpu0, w0 = cpu_seconds(server.pid), time.perf_counter()
    lat_b = browser_latency(page, args.presses)
    lat_p = protocol_latency(probe, args.probes)
    cpu = (cpu_seconds(server.pid) - cpu0) / (time.perf_counter() - w0)
    lat_n, lat_s = [t for t, _ in lat_b], [s for _, s in lat_b]
    row = (n, statistics.median(lat_n), max(lat_n), statistics.median(lat_p),
           max(lat_p), cpu, t_conn, statistics.median(lat_s))
    print(f"  N = {n:3d}: browser median {1e3 * row[1]:7.1f} ms (max "
          f"{1e3 * row[2]:7.1f}; 3D view {1e3 * row[7]:.1f} ms), protocol median "
          f"{1e3 * row[3]:7.1f} ms (max "
          f"{1e3 * row[4]:7.1f}), server CPU {100 * cpu:4.0f}% of a core"
          f"{f', connected in {t_conn:.0f} s' if t_conn > 1 else ''}", flush=True)
    return row


def report(rows: list[tuple[Any, ...]], args: argparse.Namespace, movers: Movers,
           errors: list[str], stopped: str) -> None:
    if not rows:
        print("no measurement")
        return
    base_b, base_p, base_s = rows[0][1], rows[0][3], rows[0][7]
    print(f"\nload ({args.mode}), one run; latencies are medians of {args.presses} browser key "
          f"presses / {args.probes} protocol probes (timer resolution < 1 µs; the browser "
          "figure includes Playwright's round trip and polling once per animation frame)")
    print("   N   browser [ms]  ×N=0   3D view [ms]  ×N=0   protocol [ms]  ×N=0   server CPU")
    for n, mb, _, mp, _, cpu, _, ms in rows:
        print(f"{n:4d}   {1e3 * mb:11.1f}  {mb / base_b:4.2f}   {1e3 * ms:11.1f}  "
              f"{ms / base_s:4.2f}   {1e3 * mp:12.1f}  {mp / base_p:4.2f}   {100 * cpu:5.0f}%")
    doubled = next((n for n, mb, *_ in rows if mb >= 2 * base_b), None)
    print("browser latency doubles at: " + (f"N = {doubled} clients (first measured count)"
                                            if doubled is not None else
                                            f"not reached up to N = {rows[-1][0]}"))
    # The goal is stated at 40 clients; without that count, the largest measured.
    worst = next((r for r in rows if r[0] == GOAL_N), rows[-1])
    print(f"goal (N = {worst[0]} within 2x of N = 0): {worst[1] / base_b:.2f}x "
          f"{'OK' if worst[1] <= 2 * base_b else 'NOT MET'}; the 3D view: "
          f"{worst[7] / base_s:.2f}x")
    errs = server_errors(args.log)
    print(f"server log: {len(errs)} error lines ({args.log}); page errors: {len(errors)}")
    for ln in errs[:10]:
        print("   ", ln)
    if args.mode in ("slider", "both"):
        print(f"slider updates sent: {movers.sent}")
    if stopped:
        print(stopped)


if __name__ == "__main__":
    raise SystemExit(main())
