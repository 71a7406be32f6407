"""Fuzz at protocol level: one client sends random and malformed GUI updates (wrong types, NaN,
huge numbers, long strings, unknown ids, other properties than ``value``, bursts, frames that are
no viser message) while a second client watches.

Checked: every session's state stays valid (re-validates, RPRParams, q2 in the stroke, finite);
no session reports an error; the server logs no traceback; the watcher's slider-to-number
latency (median of many presses) while the fuzz runs stays within 2x of the same watcher's
latency in the idle windows in between. The counts (messages sent, refused and how, server
errors) and the latencies are printed.

The fuzzer runs in a child process (its own encoding and decoding must not compete with the
server for the test process's GIL); it is reproducible (fixed ``SEED``, plain ``random``; a
probe sends every weird value once to every input first) and bounded by time (``WINDOWS`` x
``ON_SECONDS``) and by count (``MAX_MESSAGES``).
"""

from __future__ import annotations

import json
import logging
import math
import os
import random
import re
import statistics
import subprocess
import sys
import threading
import time
import uuid as uuidlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest
from viser_client import ProtocolClient

from rpr_core import RPRParams, inverse_dynamics
from rpr_core.lab_state import LabState

pytestmark = pytest.mark.slow

SEED = 20261216
# The fuzz runs in WINDOWS windows of ON_SECONDS (20 s in all), each followed by OFF_SECONDS
# idle: the watcher's latency in the ON windows is compared with the OFF windows in between,
# which share the machine's load of the moment (other processes on a shared machine drift).
WINDOWS = 8
ON_SECONDS = 2.5
OFF_SECONDS = 2.5
SETTLE = 0.8  # [s] the start of an OFF window not counted as quiet
MAX_MESSAGES = 200_000  # a bound; the time bound ends a run first (~80 000 here)
WARMUP_PRESSES = 10
QUIET_PRESSES = 30
Q1 = "q₁ [rad]"
HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]

# Values no browser sends for a number, a slider, a vector, a checkbox, a dropdown or a button.
WEIRD: list[Any] = [
    math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0, 2**63 - 1, -(2**63),
    2**64 - 1, True, False, None, "", "x" * 100_000, "\U0001d518\u0301" * 50,
    '<svg><script>alert(1)</script></svg>', "1e999", "nan", "0.1, 0.2, 0.3", [], [1], [1, 2, 3],
    [math.nan] * 3, [1e308] * 3, [1, 2, 3, 4], ["a", "b", "c"], [[1], [2], [3]], {"a": 1},
    b"\x00\xff" * 10, -1, 10**18,
]
# Properties other than ``value`` (the browser only ever sends ``value``).
OTHER_PROPS = ["label", "visible", "disabled", "min", "max", "step", "options", "hint",
               "precision", "order", "no_such_property"]


@dataclass
class FuzzStats:
    sent: Counter[str] = field(default_factory=Counter)  # messages sent, by kind
    closed: int = 0  # connections the server closed on a malformed frame
    reconnects: int = 0


def _unknown_id(rng: random.Random) -> str:
    return rng.choice([uuidlib.UUID(int=rng.getrandbits(128)).hex, "", "x" * 10_000,
                       "../../etc/passwd", "\x00"])


class Fuzzer:
    """Sends random and malformed GUI messages from one protocol client.

    Runs in a child process of its own (``python tests/protocol/test_fuzz.py URL``): the
    fuzzer's own encoding, sending and decoding must not compete with the server for the test
    process's GIL, or the watcher would measure the fuzzer rather than the server.
    """

    def __init__(self, url: str, rng: random.Random, stats: FuzzStats) -> None:
        self.url = url
        self.rng = rng
        self.stats = stats
        self.told: Counter[str] = Counter()  # what the fuzzed tab was told
        self.client = self._connect()

    def _connect(self) -> ProtocolClient:
        client = ProtocolClient(self.url)
        client.on_message(self._count_refusals)
        client.find(Q1, timeout=60)
        # Every panel built: the component count stops changing (the probe covers them all).
        last, stable_since = -1, time.monotonic()
        deadline = time.monotonic() + 60
        while time.monotonic() - stable_since < 1.0 and time.monotonic() < deadline:
            with client._lock:
                n = len(client.components)
            if n != last:
                last, stable_since = n, time.monotonic()
            time.sleep(0.05)
        return client

    def _count_refusals(self, m: dict[str, Any]) -> None:
        if m.get("type") == "NotificationShowMessage":
            self.told["notification"] += 1
        elif m.get("type") == "GuiUpdateMessage":
            updates = m.get("updates") or {}
            content = updates.get("content")
            if isinstance(content, str) and 'class="msg"' in content:
                self.told["inline message"] += 1
            elif "value" in updates:
                self.told["value set by the server"] += 1

    def _targets(self) -> list[tuple[str, str, Any]]:
        with self.client._lock:
            return [(c.uuid, c.type, c.value) for c in self.client.components.values()
                    if c.type not in ("GuiFolderMessage", "GuiHtmlMessage",
                                      "GuiMarkdownMessage", "GuiUplotMessage")]

    def _value(self, kind: str, current: Any) -> Any:
        if self.rng.random() < 0.5:
            return self.rng.choice(WEIRD)
        # Plausible values of the right shape, often out of range: the app must refuse those.
        scale = self.rng.choice([1.0, 10.0, 1e3, 1e9])
        if isinstance(current, (list, tuple)):
            return [self.rng.uniform(-scale, scale) for _ in current]
        if isinstance(current, bool):
            return self.rng.random() < 0.5
        if isinstance(current, (int, float)):
            return self.rng.uniform(-scale, scale)
        if kind == "GuiButtonMessage":
            return True
        return self.rng.choice(["0.1, 0.2, 0.3", "abc", "1e400, 0, 0", str(current)])

    def one(self) -> None:
        rng = self.rng
        targets = self._targets()
        r = rng.random()
        if r < 0.03 or not targets:
            self._send("unknown id", {"type": "GuiUpdateMessage", "uuid": _unknown_id(rng),
                                      "updates": {"value": rng.choice(WEIRD)}})
            return
        uid, kind, current = rng.choice(targets)
        if r < 0.10:
            prop = rng.choice(OTHER_PROPS)
            self._send("other property", {"type": "GuiUpdateMessage", "uuid": uid,
                                          "updates": {prop: rng.choice(WEIRD)}})
        elif r < 0.13:
            self._send("malformed updates", {"type": "GuiUpdateMessage", "uuid": uid,
                                             "updates": rng.choice([[1], None, "value", 5])})
        elif r < 0.16:  # a burst on one input: 200 values back to back
            for _ in range(200):
                self._send("burst", {"type": "GuiUpdateMessage", "uuid": uid,
                                     "updates": {"value": self._value(kind, current)}})
        else:
            self._send("value", {"type": "GuiUpdateMessage", "uuid": uid,
                                 "updates": {"value": self._value(kind, current)}})

    def frame(self) -> None:
        """A frame that is no viser message at all (the server may close the connection)."""
        data = self.rng.choice([b"\xc1\xff garbage", msgspec.msgpack.encode([1, 2, 3]),
                                msgspec.msgpack.encode({"type": "NoSuchMessage"}),
                                msgspec.msgpack.encode({"uuid": "x"}), b""])
        self.stats.sent["malformed frame"] += 1
        try:
            self.client.ws.send(data)
        except Exception:
            pass

    def _send(self, what: str, message: dict[str, Any]) -> None:
        try:
            self.client.send(message)
        except Exception:  # the server closed this connection: come back as a new tab
            self.stats.closed += 1
            self.client.close()
            self.client = self._connect()
            self.stats.reconnects += 1
            return
        self.stats.sent[what] += 1

    def probe(self) -> None:
        """Every weird value once into every input and button (deterministic coverage)."""
        for uid, _kind, _current in sorted(self._targets()):
            for value in WEIRD:
                self._send("probe", {"type": "GuiUpdateMessage", "uuid": uid,
                                     "updates": {"value": value}})
                time.sleep(0.0005)

    def storm(self, seconds: float) -> None:
        """Random messages for ``seconds`` (or until ``MAX_MESSAGES`` in all)."""
        deadline = time.monotonic() + seconds
        n = 0
        while time.monotonic() < deadline and sum(self.stats.sent.values()) < MAX_MESSAGES:
            if n % 2000 == 1999:
                self.frame()
            else:
                self.one()
            n += 1
            if n % 20 == 0:
                time.sleep(0.002)  # bursts aside, ~5000 messages/s at most


def _child(url: str, seed: int) -> None:
    """The fuzzer's process. Says READY once connected, then fuzzes in ``WINDOWS`` ON windows
    of ``ON_SECONDS`` (the first starts with the probe), each followed by an idle OFF window
    of ``OFF_SECONDS``, announcing each ("ON"/"OFF" lines); then prints the counts as one JSON
    line and stays connected until told (a line on stdin): the test checks its session too."""
    if hasattr(os, "nice"):
        # On a lecture hall's network the fuzzing tab's own work is done on another device: here
        # it shares the server's machine, and at normal priority it would take the server's
        # CPU (2 cores shared by several jobs), which is not what the watcher's latency is about.
        os.nice(19)
    stats = FuzzStats()
    fuzzer = Fuzzer(url, random.Random(seed), stats)
    print("READY", flush=True)
    for k in range(WINDOWS):
        print("ON", flush=True)
        t0 = time.monotonic()
        if k == 0:
            fuzzer.probe()
        fuzzer.storm(ON_SECONDS - (time.monotonic() - t0))
        print("OFF", flush=True)
        time.sleep(OFF_SECONDS)
    print(json.dumps({"sent": stats.sent, "closed": stats.closed,
                      "reconnects": stats.reconnects, "told": fuzzer.told}), flush=True)
    sys.stdin.readline()
    fuzzer.client.close()


# --- helpers ------------------------------------------------------------------------------
def _connect(lab: Any) -> tuple[ProtocolClient, Any]:
    """A protocol client and its server-side session, once its panels are built."""
    before = {s.client_id for s in lab.sessions}
    client = ProtocolClient(lab.url)
    deadline = time.monotonic() + 30
    session = None
    while session is None and time.monotonic() < deadline:
        new = [s for s in lab.sessions if s.client_id not in before and s.ready]
        session = new[0] if new else None
        time.sleep(0.02)
    assert session is not None, "no session for the protocol client"
    client.find(Q1)
    session.wait_idle(20)
    return client, session


class Watcher:
    """A second tab that moves q1 and times until it is sent the new tau1."""

    def __init__(self, lab: Any) -> None:
        self.client, self.session = _connect(lab)
        self.q1 = self.client.find(Q1)
        self.k = 0

    def press(self) -> tuple[float, float, float]:
        """(start, end) [perf_counter s] and latency [s] of one press."""
        self.k += 1
        value = round(-1.0 + 0.013 * (self.k % 150), 3)
        st = self.session.state.replace(q=(value, *self.session.state.q[1:]))
        want = float(inverse_dynamics(np.array(st.q), np.array(st.qd), np.array(st.qdd),
                                      st.params)[0])
        t0 = time.perf_counter()
        self.client.set_value(self.q1, value)
        self.client.wait_for(lambda: (v := self.client.live_value("tau1")) is not None
                             and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 30, "tau1")
        t1 = time.perf_counter()
        return t0, t1, t1 - t0


class ServerOutput:
    """What the server process writes to ``sys.stderr`` (kept here instead) and logs at ERROR
    or with a traceback (asyncio's "Task exception was never retrieved", websockets'
    "connection handler failed": under pytest those reach its log capture, not stderr)."""

    def __init__(self) -> None:
        self.text: list[str] = []
        self._stderr: Any = None
        outer = self

        class Handler(logging.Handler):
            def emit(self, record: logging.LogRecord) -> None:
                if record.levelno >= logging.ERROR or record.exc_info:
                    tb = (logging.Formatter().formatException(record.exc_info)
                          if record.exc_info else "")
                    outer.text.append(f"[logged by {record.name}: "
                                      f"{record.getMessage()[:300]!r}]\n{tb}\n")

        self.handler = Handler()

    def write(self, data: str) -> int:  # kept, not echoed: thousands of tracebacks
        self.text.append(data)
        return len(data)

    def flush(self) -> None:
        pass

    def __enter__(self) -> ServerOutput:
        self._stderr = sys.stderr
        sys.stderr = self  # type: ignore[assignment]
        logging.getLogger().addHandler(self.handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        logging.getLogger().removeHandler(self.handler)
        sys.stderr = self._stderr


@dataclass
class FuzzRun:
    counts: dict[str, Any]
    seconds: float
    before: list[float]  # latencies [s] before the fuzz
    quiet: list[float]  # in the OFF windows
    busy: list[float]  # in the ON windows
    per_window: list[str]  # "ON 15" (median [ms] of each window)
    output: str
    sessions: list[tuple[int, Any, list[str]]]  # (client id, state, errors) of every session

    @property
    def tracebacks(self) -> list[str]:
        return _tracebacks(self.output)


_TRACEBACK = re.compile(r"^Traceback \(most recent call last\):$", re.M)


def _tracebacks(err: str) -> list[str]:
    """The tracebacks in ``err``, each up to the next one (at most 4000 characters each)."""
    starts = [m.start() for m in _TRACEBACK.finditer(err)]
    ends = [*starts[1:], len(err)]
    return [err[a:min(b, a + 4000)] for a, b in zip(starts, ends)]


def _last_line(tb: str) -> str:
    lines = [ln for ln in tb.strip().splitlines() if ln and not ln.startswith((" ", "["))]
    return lines[-1][:140] if lines else "?"


@pytest.fixture(scope="module")
def fuzz(lab: Any, request: pytest.FixtureRequest, tmp_path_factory: Any) -> FuzzRun:
    """One fuzz run against ``lab`` while a watcher tab presses q1, results for the tests."""
    watcher = Watcher(lab)
    for _ in range(WARMUP_PRESSES):
        watcher.press()
        time.sleep(0.05)
    before = []
    for _ in range(QUIET_PRESSES):
        before.append(watcher.press()[2])
        time.sleep(0.05)

    child_err = tmp_path_factory.mktemp("fuzz") / "fuzzer-stderr.txt"
    marks: list[tuple[float, str]] = []  # (perf_counter, "ON" | "OFF" | "END")
    presses: list[tuple[float, float, float]] = []
    with ServerOutput() as out, open(child_err, "w", encoding="utf-8") as err_file:
        child = subprocess.Popen(
            [sys.executable, __file__, lab.url, str(SEED)], cwd=REPO, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=err_file, text=True,
            env={**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(HERE)])})
        assert child.stdout is not None and child.stdin is not None
        result: dict[str, Any] = {}

        def read() -> None:
            assert child.stdout is not None
            for line in child.stdout:
                if line.strip() in ("READY", "ON", "OFF"):
                    marks.append((time.perf_counter(), line.strip()))
                elif line.startswith("{"):
                    result.update(json.loads(line))
                    marks.append((time.perf_counter(), "END"))

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        try:
            deadline = time.monotonic() + 60 + WINDOWS * (ON_SECONDS + OFF_SECONDS)
            while not (marks and marks[-1][1] == "END") and time.monotonic() < deadline:
                if child.poll() is not None:
                    break
                if any(m == "ON" for _, m in marks):
                    presses.append(watcher.press())
                time.sleep(0.05)
            assert result, f"the fuzzer failed: {child_err.read_text()[-3000:]}"
            t_on = next(t for t, m in marks if m == "ON")
            seconds = marks[-1][0] - t_on
            time.sleep(1.0)  # late callbacks
            for s in lab.sessions:
                s.wait_idle(30)
            sessions = [(s.client_id, s.state, list(s.errors)) for s in lab.sessions]
        finally:
            if child.poll() is None:
                child.stdin.write("done\n")
                child.stdin.flush()
            try:
                child.wait(timeout=30)
            except subprocess.TimeoutExpired:
                child.kill()
            watcher.client.close()
    quiet, busy, per_window = _split(presses, marks)
    run = FuzzRun(result, seconds, before, quiet, busy, per_window, "".join(out.text), sessions)
    _report(request, run)
    return run


def _split(presses: list[tuple[float, float, float]],
           marks: list[tuple[float, str]]) -> tuple[list[float], list[float], list[str]]:
    """Latencies of the presses that lie wholly inside an OFF window (from ``SETTLE``
    seconds after its start: the server digests what the fuzz left) or an ON window, and each
    window's median (for the report)."""
    quiet: list[float] = []
    busy: list[float] = []
    per_window: list[str] = []
    windows = [(t, m, marks[i + 1][0] if i + 1 < len(marks) else math.inf)
               for i, (t, m) in enumerate(marks) if m in ("ON", "OFF")]
    for start, mode, end in windows:
        lat = [dt for t0, t1, dt in presses
               if start + (0.2 if mode == "ON" else SETTLE) <= t0 and t1 <= end]
        (busy if mode == "ON" else quiet).extend(lat)
        if lat:
            per_window.append(f"{mode} {statistics.median(lat) * 1e3:.0f}")
    return quiet, busy, per_window


def _report(request: pytest.FixtureRequest, run: FuzzRun) -> None:
    tbs = run.tracebacks
    kinds = Counter(_last_line(tb) for tb in tbs)
    c = run.counts
    med = statistics.median
    lines = [
        f"[fuzz] seed {SEED}, {run.seconds:.1f} s ({WINDOWS} x {ON_SECONDS:g} s on, "
        f"{OFF_SECONDS:g} s off): sent {sum(c['sent'].values())} ({c['sent']})",
        f"[fuzz] refused: connections closed {c['closed']} (reconnects {c['reconnects']}); "
        f"the fuzzed tab was told: {c['told']}; server tracebacks {len(tbs)}",
        *(f"[fuzz]   {n:6d} x {line}" for line, n in kinds.most_common(10)),
        f"[fuzz] session errors: "
        f"{ {cid: Counter(x[:120] for x in e) for cid, _, e in run.sessions if e} }",
        f"[fuzz] watcher slider-to-number latency, median: before the fuzz "
        f"{med(run.before) * 1e3:.1f} ms (n={len(run.before)}), OFF windows "
        f"{med(run.quiet) * 1e3:.1f} ms (n={len(run.quiet)}), ON windows "
        f"{med(run.busy) * 1e3:.1f} ms (n={len(run.busy)}, max {max(run.busy) * 1e3:.0f} ms); "
        f"ON/OFF {med(run.busy) / med(run.quiet):.2f}, ON/before "
        f"{med(run.busy) / med(run.before):.2f}",
        f"[fuzz] medians [ms] per window: {', '.join(run.per_window)}",
    ]
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    for line in lines:
        if reporter is not None:
            reporter.write_line(line)
        else:
            print(line)


# --- the tests ----------------------------------------------------------------------------
def test_every_session_state_stays_valid(fuzz: FuzzRun) -> None:
    assert len(fuzz.sessions) >= 2  # the watcher and the fuzzed tab
    for _cid, state, _errors in fuzz.sessions:
        assert isinstance(state.params, RPRParams)
        assert LabState.from_dict(state.to_dict()) == state
        limits = state.arm.limits or ()  # the seed's RPR: q2's stroke from its parameters
        assert all(lim is None or lim[0] <= v <= lim[1] for v, lim in zip(state.q, limits))
        assert all(math.isfinite(v) for v in (*state.q, *state.qd, *state.qdd))


def test_no_session_reports_an_error(fuzz: FuzzRun) -> None:
    errors = {cid: Counter(x[:200] for x in e) for cid, _, e in fuzz.sessions if e}
    assert not errors, f"errors in the sessions' update threads: {errors}"


def test_the_server_logs_no_traceback(fuzz: FuzzRun) -> None:
    tbs = fuzz.tracebacks
    kinds = Counter(_last_line(tb) for tb in tbs)
    assert not tbs, (f"{len(tbs)} server tracebacks: {kinds.most_common(6)}\nfirst of each "
                     "kind:\n" + "\n".join(next(tb for tb in tbs if _last_line(tb) == k)[:1500]
                                            for k, _ in kinds.most_common(4)))


def test_the_watcher_stays_within_twice_its_quiet_latency(fuzz: FuzzRun) -> None:
    assert len(fuzz.busy) >= 40 and len(fuzz.quiet) >= 20, (len(fuzz.busy), len(fuzz.quiet))
    # The server reads one connection at most MESSAGE_RATE messages a second (the rest wait in
    # the fuzzer's socket): the fuzz loads the server when it keeps up with that rate.
    from app.viser_compat import MESSAGE_RATE

    sent = sum(fuzz.counts["sent"].values())
    assert sent >= MESSAGE_RATE * WINDOWS * ON_SECONDS, (
        f"only {sent} fuzz messages: the fuzz did not load the server")
    quiet, busy = statistics.median(fuzz.quiet), statistics.median(fuzz.busy)
    assert busy <= 2.0 * quiet, (f"the watcher's median slider-to-number latency is "
                                 f"{busy * 1e3:.1f} ms while one tab fuzzes, "
                                 f"{quiet * 1e3:.1f} ms in between")


if __name__ == "__main__":
    _child(sys.argv[1], int(sys.argv[2]))
