"""No freeze from a gain: the cost of the stiffest simulations the GUI allows.

1. Per-frame solver time of ``LiveSimulator.advance(1/30)`` with every gain at its maximum
   (rpr_core.torque_spec.LIMITS), PD and computed torque, without a budget (as the lab did
   before) and with
   the app's per-frame budget (``app.render_loop.SOLVER_BUDGET``), against the lessons' gains in
   the same run; and the real-time factor the budget leaves.
2. A LabServer with protocol tabs: the display rate of a tab playing the worst allowed
   simulation, and a second tab's slider-to-number latency while it plays, as a ratio against
   the same latency measured quiet in this run.

Run: ``python3 bench/bench_stiff.py [--seconds 4]``. Not a test: it prints figures.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "protocol"))

from app.render_loop import SOLVER_BUDGET  # noqa: E402
from rpr_core import RPRParams  # noqa: E402
from rpr_core.simulation import LiveSimulator, SimulationError  # noqa: E402
from rpr_core.torque_spec import LIMITS, torque_from_spec  # noqa: E402

KP, KD, R = [LIMITS["Kp"]] * 3, [LIMITS["Kd"]] * 3, LIMITS["reference"]
CASES: dict[str, dict[str, Any]] = {
    "PD, lessons' gains": {"source": "pd", "q_ref": [1, 0.2, 0], "Kp": [60, 60, 20],
                           "Kd": [15, 20, 3]},
    "PD, gains at max": {"source": "pd", "q_ref": [R, 0.35, -R], "Kp": KP, "Kd": KD},
    "PD, Kp max, Kd 0": {"source": "pd", "q_ref": [R, 0.35, -R], "Kp": KP, "Kd": [0, 0, 0]},
    "CT quintic, gains at max": {
        "source": "computed_torque", "Kp": KP, "Kd": KD,
        "reference": {"kind": "quintic", "q_goal": [R, 0.35, -R],
                      "duration": LIMITS["duration_min"]}},
    "CT sinusoid, gains at max": {
        "source": "computed_torque", "Kp": KP, "Kd": KD,
        "reference": {"kind": "sinusoid", "center": [0, 0.2, 0], "amplitude": [R, 0.2, R],
                      "frequency": LIMITS["frequency"]}},
}


LIGHT = RPRParams(I3z=1e-6, lc3=0.0)  # a light link 3: the lessons' PD becomes stiff
STIFF_CASES = {"PD, lessons' gains, light link 3": CASES["PD, lessons' gains"]}


def frames(spec: dict[str, Any], n: int, budget: float | None,
           params: RPRParams | None = None, **kw: Any) -> tuple[list[float], float]:
    """Wall time of n frames of 1/30 s, and the simulated time they covered."""
    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], params or RPRParams(),
                        torque=torque_from_spec(spec, q_start=[0.0, 0.2, 0.0]), **kw)
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        sim.advance(1 / 30, budget=budget)
        ts.append(time.perf_counter() - t0)
    return ts, sim.t


def solver_table(n: int) -> None:
    print(f"1. one 1/30 s frame of LiveSimulator.advance, {n} frames from rest "
          f"(budget = {SOLVER_BUDGET * 1e3:.0f} ms)")
    print(f"{'case':28s} {'no budget: mean/max ms':>24s} {'budget: mean/max ms':>22s} "
          f"{'real-time factor':>17s}")
    ref = None
    for name, spec in CASES.items():
        a, _ = frames(spec, n, None)
        b, t = frames(spec, n, SOLVER_BUDGET)
        rate = t / (n / 30)
        ref = ref or statistics.mean(a)
        print(f"{name:28s} {statistics.mean(a) * 1e3:10.1f} / {max(a) * 1e3:6.1f} "
              f"({statistics.mean(a) / ref:4.1f}x) {statistics.mean(b) * 1e3:9.1f} / "
              f"{max(b) * 1e3:6.1f} {rate:14.2f}x")
    for name, spec in STIFF_CASES.items():
        try:
            a, t_a = frames(spec, 3, SOLVER_BUDGET, LIGHT, stiff_method=None)
            alone = f"{statistics.mean(a) * 1e3:.1f} ms/frame, {t_a / 0.1:.2g}x real time"
        except SimulationError as e:
            alone = f"fails: {str(e)[:40]}..."
        b, t = frames(spec, n, SOLVER_BUDGET, LIGHT)
        print(f"{name}: DOP853 alone (budget): {alone}\n{'':28s} LSODA takes over: "
              f"{statistics.mean(b) * 1e3:.1f} / {max(b) * 1e3:.1f} ms, {t / (n / 30):.2f}x")
    # What a gain far over today's maximum did before (3 frames, as measured then).
    from rpr_core import PDGravityCompensation

    sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], RPRParams(),
                        torque=PDGravityCompensation([0.5, 0.3, -0.5], Kp=1e9, Kd=1e3))
    t0 = time.perf_counter()
    for _ in range(3):
        sim.advance(1 / 30, budget=SOLVER_BUDGET)
    print(f"{'PD, Kp 1e9 (now refused)':28s} {'(before: 7 s per frame)':>24s} "
          f"{(time.perf_counter() - t0) / 3 * 1e3:9.1f} ms/frame; real-time factor "
          f"{sim.t / 0.1:.2g}x")


def latency(tab: Any, value: float) -> float:
    from rpr_core import inverse_dynamics

    st = tab.session.state.replace(q=(value, *tab.session.state.q[1:]))
    want = float(inverse_dynamics(np.array(st.q), np.array(st.qd), np.array(st.qdd),
                                  st.params)[0])
    t0 = time.perf_counter()
    tab.client.set_value(tab.client.find("q₁ [rad]"), float(value))
    tab.client.wait_for(lambda: (v := tab.client.live_value("tau1")) is not None
                        and abs(v - want) <= 1e-9 * max(1.0, abs(want)), 30, "tau1")
    return time.perf_counter() - t0


def server_figures(seconds: float, budget: float | None) -> None:
    from test_stiff_protocol import Tab, play_worst_allowed

    import app.render_loop
    from app.config import ServerConfig
    from app.server import LabServer

    app.render_loop.SOLVER_BUDGET = budget  # type: ignore[assignment]
    lab = LabServer(ServerConfig(port=0)).start()
    try:
        watcher, stiff = Tab(lab), Tab(lab)
        values = [round(0.05 * k, 2) for k in range(1, 11)]
        quiet = [latency(watcher, v) for v in values]
        play_worst_allowed(stiff)
        time.sleep(0.5)
        s = stiff.session
        n0, t0, w0 = s.render_count, s.simulation_time, time.perf_counter()
        busy = []
        end = w0 + seconds
        k = 0
        while time.perf_counter() < end:
            busy.append(latency(watcher, -values[k % len(values)] - 0.01 * (k // 10)))
            k += 1
            time.sleep(0.1)
        wall = time.perf_counter() - w0
        fps = (s.render_count - n0) / wall
        rate = (s.simulation_time - t0) / wall
        note = s.last_snapshot.sim.rate if s.last_snapshot is not None else None
        how = "no solver budget (as before)" if budget is None else \
            f"solver budget {budget * 1e3:.0f} ms"
        print(f"\n2. a LabServer, one tab playing 'PD, gains at max' for {wall:.1f} s, {how}")
        print(f"   display rate of the stiff tab: {fps:.1f} frames/s (30 at most); simulated "
              f"{rate:.2f} s per wall-clock s; panel note: "
              f"{'running at %.2g× real time' % note if note is not None else 'none'}")
        qm, bm = statistics.median(quiet), statistics.median(busy)
        print(f"   watcher slider→number latency: quiet median {qm * 1e3:.1f} ms, "
              f"while the stiff tab plays median {bm * 1e3:.1f} ms (max {max(busy) * 1e3:.1f} "
              f"ms, {len(busy)} moves): ratio {bm / qm:.2f}")
        stiff.close()
        watcher.close()
    finally:
        lab.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    solver_table(args.frames)
    server_figures(args.seconds, None)
    server_figures(args.seconds, SOLVER_BUDGET)


if __name__ == "__main__":
    main()
