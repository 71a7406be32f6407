"""Benchmark of the simulation engine (one run; prints ratios against references measured here).

1. 10 s of free motion at rtol = atol = 1e-10 with DOP853: ``rpr_core.simulate`` against the same
   scipy solver (``solve_ivp(method="DOP853")``) driven by Pinocchio's ``aba`` as right-hand side,
   doing the same job: the same augmented state (q, q̇, W) and, at the same 100 Hz samples, q̈ and
   T, V. Also the bare integration (no samples) on both sides. Goal: ratio <= 1.0.
2. ``LiveSimulator.advance(1/60)``: CPU time per frame. Goal <= 1 ms.
3. Arms of n joints (``rpr_core.Arm`` presets, the general path on ``Arm.mass_and_bias``): 10 s
   of free motion with ``simulate`` (the real-time factor) and ``LiveSimulator.advance(1/60)``
   with PD + gravity compensation and the end stops on (CPU per frame, goal <= 1 ms).

Run: ``python3 bench/bench_simulation.py`` (from the repository root).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from rpr_core import (  # noqa: E402
    Arm,
    ComputedTorque,
    LiveSimulator,
    PDGravityCompensation,
    RPRParams,
    SinusoidReference,
    simulate,
)

DURATION = 10.0
TOL = 1e-10
RATE = 100.0
REPEATS = 15
Q0 = np.array([0.3, 0.15, -0.2])
QD0 = np.array([1.0, 0.3, -2.0])


def pin_simulate(p: RPRParams, t_eval: np.ndarray | None):
    """Same job as ``simulate`` with Pinocchio's ABA as the right-hand side."""
    import pinocchio as pin
    from pinocchio_arm import pinocchio_arm
    from scipy.integrate import solve_ivp
    model = pinocchio_arm(p)
    data = model.createData()
    tau = np.zeros(3)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        v = y[3:6]
        out = np.empty(7)
        out[:3] = v
        out[3:6] = pin.aba(model, data, y[:3], v, tau)
        out[6] = v @ tau
        return out

    y0 = np.concatenate([Q0, QD0, [0.0]])
    sol = solve_ivp(rhs, (0.0, DURATION), y0, method="DOP853", rtol=TOL, atol=TOL,
                    t_eval=t_eval)
    if t_eval is not None:  # the sampled outputs simulate() gives: q̈, T, V
        Y = sol.y.T
        for y in Y:
            q, v = np.ascontiguousarray(y[:3]), np.ascontiguousarray(y[3:6])
            pin.aba(model, data, q, v, tau)
            pin.computeKineticEnergy(model, data, q, v)
            pin.computePotentialEnergy(model, data, q)
    return sol


def best_of_interleaved(fa, fb, repeats: int = REPEATS):
    """Minimum wall and CPU times of fa and fb, run alternately so that load on the (shared)
    machine hits both alike: ((wall_a, cpu_a), (wall_b, cpu_b))."""
    out: list[list[tuple[float, float]]] = [[], []]
    for _ in range(repeats):
        for k, fn in enumerate((fa, fb)):
            w0, c0 = time.perf_counter(), time.process_time()
            fn()
            out[k].append((time.perf_counter() - w0, time.process_time() - c0))
    return [(min(w for w, _ in o), min(c for _, c in o)) for o in out]


def bench_batch(p: RPRParams, label: str) -> None:
    t_eval = np.arange(int(DURATION * RATE) + 1) / RATE
    ours = simulate(Q0, QD0, DURATION, p, rtol=TOL, atol=TOL, sample_rate=RATE)
    ref = pin_simulate(p, t_eval)
    diff = np.abs(ours.q - ref.y[:3].T).max()
    print(f"{label}: free motion {DURATION:g} s, DOP853, rtol = atol = {TOL:g}; "
          f"steps ours {ours.info['nsteps']}, nfev ours {ours.info['nfev']}, "
          f"nfev pinocchio {ref.nfev}; max |q_ours - q_pin| = {diff:.2e}")
    for what, kw, te in (("with 100 Hz samples", {"sample_rate": RATE}, t_eval),
                         ("bare integration   ", {"t_eval": [0.0, DURATION]}, None)):
        (w_ours, c_ours), (w_pin, c_pin) = best_of_interleaved(
            lambda kw=kw: simulate(Q0, QD0, DURATION, p, rtol=TOL, atol=TOL, **kw),
            lambda te=te: pin_simulate(p, te))
        print(f"  {what}: wall simulate {w_ours * 1e3:6.1f} ms vs pinocchio-aba "
              f"{w_pin * 1e3:6.1f} ms, ratio {w_ours / w_pin:.2f}; CPU ratio "
              f"{c_ours / c_pin:.2f} (goal <= 1.0); real-time factor {DURATION / w_ours:.0f}x")


def bench_live() -> None:
    frames = 600  # 10 s at 60 frames per second
    cases = {
        "free motion, wide stroke": (RPRParams(q2_min=-1e4, q2_max=1e4), None),
        "PD + gravity compensation": (RPRParams(), PDGravityCompensation(
            q_ref=[1.0, 0.3, -0.5], Kp=[60.0, 200.0, 20.0], Kd=[12.0, 40.0, 4.0])),
        "free motion with end stops": (RPRParams(), None),
        "computed torque, sinusoid": (RPRParams(), ComputedTorque(
            SinusoidReference([0.5, 0.2, 0.0], [0.8, 0.15, 1.5], [0.5, 1.0, 0.7]),
            Kp=100.0, Kd=20.0)),
    }
    print(f"LiveSimulator.advance(1/60), {frames} frames, default tolerances:")
    for label, (p, torque) in cases.items():
        sim = LiveSimulator(Q0, QD0, p, torque=torque)
        cpu = []
        events = 0
        for _ in range(frames):
            c0 = time.thread_time()
            events += len(sim.advance(1 / 60))
            cpu.append(time.thread_time() - c0)
        cpu_ms = np.array(cpu) * 1e3
        print(f"  {label:27s}: CPU per frame mean {cpu_ms.mean():.3f} ms, median "
              f"{statistics.median(cpu_ms):.3f} ms, 99th pct {np.percentile(cpu_ms, 99):.3f} ms, "
              f"max {cpu_ms.max():.3f} ms (goal <= 1 ms); {events} stroke events")


def _frames(sim: LiveSimulator, frames: int) -> tuple[np.ndarray, int]:
    """CPU time [ms] of each of ``frames`` advances by 1/60 s, and the end-stop events."""
    cpu, events = [], 0
    for _ in range(frames):
        c0 = time.thread_time()
        events += len(sim.advance(1 / 60))
        cpu.append(time.thread_time() - c0)
    return np.array(cpu) * 1e3, events


def bench_arms() -> None:
    print(f"Arms of n joints (general path), {DURATION:g} s free motion without stops, and "
          f"LiveSimulator with PD + gravity compensation and stops (600 frames):")
    rng = np.random.default_rng(3)
    for name in Arm.presets():
        arm = Arm.preset(name)
        if arm.rpr is not None:
            arm = Arm.from_dict(arm.to_dict())  # the RPR's description on the general path
        q0 = np.array([0.3 if lim is None else 0.5 * (lim[0] + lim[1]) for lim in arm.limits])
        qd0 = rng.uniform(-1.0, 1.0, arm.n)
        free = arm.replace(limits=[None] * arm.n)
        wall = []
        for _ in range(3):
            w0 = time.perf_counter()
            r = simulate(q0, qd0, DURATION, free, rtol=TOL, atol=TOL, sample_rate=RATE)
            wall.append(time.perf_counter() - w0)
        ctrl = PDGravityCompensation(q0 + 0.1, Kp=40.0, Kd=8.0)
        cpu_ms, events = _frames(LiveSimulator(q0, qd0, arm, torque=ctrl), 600)
        print(f"  {name:15s} ({arm.types:4s}): simulate {min(wall) * 1e3:6.1f} ms "
              f"(real-time factor {DURATION / min(wall):5.0f}x, {r.info['nsteps']} steps); "
              f"frame CPU mean {cpu_ms.mean():.3f} ms, 99th pct "
              f"{np.percentile(cpu_ms, 99):.3f} ms, max {cpu_ms.max():.3f} ms; {events} events")


if __name__ == "__main__":
    # Wide stroke: free motion, no end stops. Under gravity the slider falls; in the horizontal
    # plane it is flung outward while link 3 spins.
    bench_batch(RPRParams(q2_min=-1e4, q2_max=1e4), "vertical plane (g = 9.81)")
    bench_batch(RPRParams(g=0.0, q2_min=-1e4, q2_max=1e4), "horizontal plane (g = 0)")
    bench_live()
    bench_arms()
