"""Start-up benchmark (one run; prints the ratio against a reference measured in the same run).

Time from launching a process to the page being served (first HTTP 200 on ``/``):
``python -m app --port X`` against a bare script that only starts ``viser.ViserServer()``.
Runs alternate (app, bare, app, bare, ...) so that a busy machine affects both alike; medians
are compared. Goal: ratio <= 1.5.

Run: ``python3 bench/bench_startup.py [repeats]`` (from the repository root).
"""

from __future__ import annotations

import os
import socket
import statistics
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BARE = ("import time, viser\n"
        "s = viser.ViserServer(host='127.0.0.1', port={port}, verbose=False)\n"
        "while True: time.sleep(3600)\n")
GOAL = 1.5


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def time_to_served(cmd: list[str], port: int, timeout: float = 60.0) -> float:
    """Seconds from Popen to the first HTTP 200 on http://127.0.0.1:port/."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        while time.perf_counter() - t0 < timeout:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=1) as r:
                    if r.status == 200:
                        return time.perf_counter() - t0
            except (urllib.error.URLError, ConnectionError, TimeoutError, OSError):
                pass
            if proc.poll() is not None:
                raise RuntimeError(f"{cmd} exited with {proc.returncode}")
            time.sleep(0.005)
        raise TimeoutError(f"{cmd} not serving after {timeout} s")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def main(repeats: int = 5) -> None:
    app_times, bare_times = [], []
    for _ in range(repeats):
        port = free_port()
        app_times.append(time_to_served([sys.executable, "-m", "app", "--port", str(port)],
                                        port))
        port = free_port()
        bare_times.append(time_to_served([sys.executable, "-c", BARE.format(port=port)], port))
    app_s, bare_s = statistics.median(app_times), statistics.median(bare_times)
    ratio = app_s / bare_s
    print(f"start-up to HTTP 200, median of {repeats} alternating runs")
    print(f"  rpr-lab (python -m app): {app_s * 1e3:7.1f} ms   "
          f"(runs: {', '.join(f'{t * 1e3:.0f}' for t in app_times)})")
    print(f"  bare viser.ViserServer(): {bare_s * 1e3:7.1f} ms   "
          f"(runs: {', '.join(f'{t * 1e3:.0f}' for t in bare_times)})")
    print(f"  ratio app / bare: {ratio:.2f}  "
          f"(goal <= {GOAL}: {'met' if ratio <= GOAL else 'NOT met'})")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
