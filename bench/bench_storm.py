"""Storm: one protocol client sends slider updates as fast as it can; how well another is served.

Starts a ``LabServer`` in this process (loopback only), opens a calm and a stormy protocol-level
client (tests/protocol/viser_client.py) and prints:

- the calm tab's display latency (q1 moved, until the tau1 it is sent equals tau1 computed here
  with rpr_core) before the storm and during it, and their ratio (the reference is the quiet
  latency measured in the same run);
- how many updates the stormy client sent, and whether its tab ended on the last one.

tests/protocol/test_classroom_protocol.py checks the behaviour (the calm tab is served, the storm
coalesces); this script gives the figures.

    python bench/bench_storm.py --seconds 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "protocol"))

from viser_client import ProtocolClient  # noqa: E402

from app.config import ServerConfig  # noqa: E402
from app.server import LabServer  # noqa: E402
from rpr_core import inverse_dynamics  # noqa: E402

Q1 = "q₁ [rad]"


def _session_of(lab: LabServer, before: set[int]) -> object:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        new = [s for s in lab.sessions if s.client_id not in before and s.ready]
        if new:
            new[0].wait_idle()
            return new[0]
        time.sleep(0.02)
    raise TimeoutError("no session for the protocol client")


def latency(client: ProtocolClient, session: object, value: float) -> float:
    """Seconds from moving q1 to ``client`` being sent tau1 at the new state."""
    state = session.state  # type: ignore[attr-defined]
    st = state.replace(q=(value, *state.q[1:]))
    want = float(inverse_dynamics(np.array(st.q), np.array(st.qd), np.array(st.qdd),
                                  st.params)[0])
    t0 = time.perf_counter()
    client.set_value(client.find(Q1), float(value))
    client.wait_for(lambda: (v := client.live_value("tau1")) is not None
                    and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 60, "tau1")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="length of the storm [s]")
    args = ap.parse_args(argv)
    with LabServer(ServerConfig(port=0)) as lab:
        calm = ProtocolClient(lab.url)
        calm_session = _session_of(lab, set())
        storm = ProtocolClient(lab.url)
        storm_session = _session_of(lab, {calm_session.client_id})  # type: ignore[attr-defined]
        quiet = [latency(calm, calm_session, v) for v in (0.1, 0.2, 0.3, 0.1, 0.2)]
        stop, sent = threading.Event(), [0]

        def hammer() -> None:
            uid = storm.find(Q1)
            end = time.monotonic() + args.seconds
            while not stop.is_set() and time.monotonic() < end:
                storm.set_value(uid, round(-3.0 + (sent[0] % 600) * 0.01, 2))
                sent[0] += 1
                time.sleep(0.0005)

        th = threading.Thread(target=hammer)
        th.start()
        time.sleep(0.2)
        busy = [latency(calm, calm_session, v) for v in (0.4, 0.5, 0.6, 0.4, 0.5)]
        stop.set()
        th.join()
        last = round(-3.0 + ((sent[0] - 1) % 600) * 0.01, 2)
        deadline = time.monotonic() + 60
        while storm_session.state.q[0] != last and time.monotonic() < deadline:  # type: ignore[attr-defined]
            time.sleep(0.02)
        ended = storm_session.state.q[0] == last  # type: ignore[attr-defined]
        calm.close()
        storm.close()
    q, b = statistics.median(quiet), statistics.median(busy)
    print(f"calm tab latency: quiet {1e3 * q:.1f} ms, during the storm {1e3 * b:.1f} ms "
          f"(ratio {b / q:.2f})")
    print(f"storm: {sent[0]} updates sent ({sent[0] / args.seconds:.0f}/s); "
          f"ended on the last: {ended}")
    return 0 if ended else 1


if __name__ == "__main__":
    raise SystemExit(main())
