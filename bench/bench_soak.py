"""Soak: live simulations and connect/disconnect churn for a long time; the server's memory growth.

The server runs as its own process (``python -m app``, loopback only); this script connects
protocol-level clients (tests/protocol/viser_client.py):

- ``--steady`` clients stay for the whole run, each playing its own live simulation and moving a
  slider now and then; one of them is the lecturer, broadcasting "follow me";
- every ``--churn-period`` seconds a new client connects, presses Play, moves a slider, and
  disconnects in the middle of its simulation.

The server's resident memory (VmRSS, /proc) is sampled every ``--sample`` seconds. Growth is
measured from the end of the warm-up (the first 10% of the run, at least one minute when the run
is long enough) to the end; the goal is <= 10%. Every loop is bounded in time and count and stops
by itself; only 127.0.0.1 is contacted.

    python bench/bench_soak.py                 # 30 minutes
    python bench/bench_soak.py --minutes 10
"""

from __future__ import annotations

import argparse
import os
import random
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "protocol"))

from viser_client import ProtocolClient  # noqa: E402

TOKEN = "soak-bench-token-0123456789"
Q_LABELS = ("q₁ [rad]", "q₃ [rad]")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start_server(port: int, log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--port", str(port), "--instructor-token", TOKEN],
        cwd=REPO, env=env, stdout=log.open("wb"), stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as r:
                if r.status == 200:
                    return proc
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("the server did not start")


def play(c: ProtocolClient) -> None:
    c.set_value(c.find("Run"), "Play")


def open_client(url: str) -> ProtocolClient:
    c = ProtocolClient(url)
    c.find("Run", timeout=60)  # the panels are built
    return c


def server_errors(log: Path) -> list[str]:
    text = log.read_text(errors="replace")
    return [ln for ln in text.splitlines()
            if "Traceback" in ln or "Error" in ln or "failed" in ln]


def main(argv: list[str] | None = None) -> int:  # noqa: PLR0915 - one soak run, read top to bottom
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--steady", type=int, default=6, help="clients that stay (default 6)")
    ap.add_argument("--churn-period", type=float, default=3.0,
                    help="seconds between churning clients (default 3)")
    ap.add_argument("--sample", type=float, default=30.0, help="seconds between samples")
    ap.add_argument("--log", type=Path, default=REPO / "test-artifacts" / "soak-server.log")
    args = ap.parse_args(argv)
    args.log.parent.mkdir(parents=True, exist_ok=True)
    rng = random.Random(7)
    port = free_port()
    url = f"http://127.0.0.1:{port}/"
    server = start_server(port, args.log)
    steady: list[ProtocolClient] = []
    churned = 0
    samples: list[tuple[float, int]] = []
    try:
        lecturer = open_client(url)
        lecturer.set_value(lecturer.find("Lecturer token"), TOKEN)
        time.sleep(0.1)
        lecturer.click(lecturer.find("Sign in as lecturer"))
        lecturer.click(lecturer.find("Start “follow me”"))
        play(lecturer)
        steady.append(lecturer)
        for k in range(args.steady - 1):
            c = open_client(url)
            if k % 2 == 0:  # half explore alone with their own simulation
                c.click(c.find("Detach: explore on my own"))
                play(c)
            steady.append(c)
        t0 = time.monotonic()
        end = t0 + 60.0 * args.minutes
        warm = t0 + max(min(60.0, 0.5 * 60.0 * args.minutes), 0.1 * 60.0 * args.minutes)
        cpu0 = cpu_seconds(server.pid)
        next_sample = t0
        next_churn = t0
        max_churn = int(60.0 * args.minutes / args.churn_period) + 1
        while time.monotonic() < end and churned < max_churn:
            now = time.monotonic()
            if now >= next_sample:
                samples.append((now - t0, rss_kib(server.pid)))
                print(f"  t = {now - t0:7.1f} s  RSS = {samples[-1][1] / 1024:7.1f} MiB  "
                      f"churned = {churned}", flush=True)
                next_sample += args.sample
            if now >= next_churn:
                c = open_client(url)
                play(c)
                c.set_value(c.find(rng.choice(Q_LABELS)), round(rng.uniform(-1, 1), 2))
                time.sleep(rng.uniform(0.2, 1.0))  # mid-simulation ...
                c.close()  # ... gone
                churned += 1
                next_churn += args.churn_period
            for c in steady[1:]:
                if rng.random() < 0.05:
                    c.set_value(c.find(rng.choice(Q_LABELS)), round(rng.uniform(-1, 1), 2))
                    if rng.random() < 0.5:
                        play(c)
            time.sleep(0.2)
        elapsed = time.monotonic() - t0
        samples.append((elapsed, rss_kib(server.pid)))
        cpu = cpu_seconds(server.pid) - cpu0
    finally:
        for c in steady:
            c.close()
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
    base = next((r for t, r in samples if t >= warm - t0), samples[0][1])
    final = samples[-1][1]
    peak = max(r for _, r in samples)
    growth = (final - base) / base
    errors = server_errors(args.log)
    print(f"\nsoak: {elapsed / 60:.1f} min, {args.steady} steady clients (1 lecturer "
          f"broadcasting, {args.steady // 2} simulating alone), {churned} clients churned "
          f"(connect, Play, slider, disconnect mid-simulation)")
    print(f"server CPU: {cpu:.0f} s in {elapsed:.0f} s ({100 * cpu / elapsed:.0f}% of one core)")
    print(f"server RSS: {samples[0][1] / 1024:.1f} MiB at start, {base / 1024:.1f} MiB after "
          f"warm-up, {final / 1024:.1f} MiB at the end (peak {peak / 1024:.1f} MiB)")
    print(f"memory growth after warm-up: {100 * growth:+.1f}%  (goal <= +10%)  "
          f"{'OK' if growth <= 0.10 else 'OVER'}")
    print(f"server log: {len(errors)} error lines ({args.log})")
    for ln in errors[:10]:
        print("   ", ln)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
