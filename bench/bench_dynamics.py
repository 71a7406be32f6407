"""Benchmark rpr_core's dynamics against Pinocchio, measured in the same run.

Run from the repository root::

    python3 bench/bench_dynamics.py [--quick]

Prints per-call times (min over repeats of ``timeit``) and the ratios of its goals:
single-state ``inverse_dynamics`` / ``pin.rnea`` and ``forward_dynamics`` / ``pin.aba`` (goal
<= 1.5), and batched ``inverse_dynamics`` over 100 000 states against a Python loop of
``pin.rnea`` (goal >= 20x faster per state). Same arm, numpy float64 (3,) inputs.

Then, per preset arm (``rpr_core.Arm.presets()``, against its Pinocchio model built from the DH
table by tests/pinocchio_dh.py): ``Arm.inverse_dynamics`` for one state / ``pin.rnea`` (goal
<= 3), and batched over 100 000 states against a Python loop of ``pin.rnea`` over 10 000 states,
per state (goal >= 10x faster). For "rpr" the arm delegates to the seed's kernels.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import pinocchio as pin  # noqa: E402
from pinocchio_arm import pinocchio_arm  # noqa: E402
from pinocchio_dh import pinocchio_dh  # noqa: E402

from rpr_core import Arm, RPRParams, forward_dynamics, inverse_dynamics  # noqa: E402

# CPU time of this process, not wall time: on a machine shared with other jobs it counts only
# the time the measured code ran, for rpr_core and Pinocchio alike (both run in this thread).
CLOCK = time.process_time


def per_call(f, number: int, repeat: int) -> float:  # type: ignore[no-untyped-def]
    """Seconds per call: the minimum over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(f, number=number, repeat=repeat, timer=CLOCK)) / number


def per_call_interleaved(fs, number: int, repeat: int) -> list[float]:  # type: ignore[no-untyped-def]
    """Like ``per_call`` for several functions, timed in turn within each repeat, so that on a
    shared machine each one meets the same load; the minimum over repeats of each."""
    timers = [timeit.Timer(f, timer=CLOCK) for f in fs]
    best = [float("inf")] * len(fs)
    for _ in range(repeat):
        for i, t in enumerate(timers):
            best[i] = min(best[i], t.timeit(number) / number)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    args = parser.parse_args()
    number, repeat = (2_000, 3) if args.quick else (5_000, 60)
    n_batch = 10_000 if args.quick else 100_000

    p = RPRParams()
    model = pinocchio_arm(p)
    data = model.createData()
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-1.0, 1.0, 3) for _ in range(3))
    tau = inverse_dynamics(q, qd, qdd, p)
    # the two engines agree on this state (else the timing compares different things)
    assert np.allclose(tau, pin.rnea(model, data, q, qd, qdd), rtol=1e-12, atol=1e-12)
    assert np.allclose(forward_dynamics(q, qd, tau, p), pin.aba(model, data, q, qd, tau),
                       rtol=1e-10, atol=1e-10)

    t_id, t_rnea, t_fd, t_aba = per_call_interleaved(
        [lambda: inverse_dynamics(q, qd, qdd, p), lambda: pin.rnea(model, data, q, qd, qdd),
         lambda: forward_dynamics(q, qd, tau, p), lambda: pin.aba(model, data, q, qd, tau)],
        number, repeat)

    Q, QD, QDD = (rng.uniform(-1.0, 1.0, (n_batch, 3)) for _ in range(3))
    rows_in = list(zip(Q, QD, QDD))  # the states as (3,) arrays, split before timing the loop

    def rnea_loop() -> None:
        for a, b, c in rows_in:
            pin.rnea(model, data, a, b, c)

    batch, t_loop = (t / n_batch for t in per_call_interleaved(
        [lambda: inverse_dynamics(Q, QD, QDD, p), rnea_loop], 1, 3 if args.quick else 7))
    assert np.allclose(inverse_dynamics(Q[:5], QD[:5], QDD[:5], p),
                       [pin.rnea(model, data, Q[i], QD[i], QDD[i]) for i in range(5)])

    us = 1e6
    rows = [
        ("inverse_dynamics, one state", t_id * us, "pin.rnea", t_rnea * us,
         t_id / t_rnea, "<= 1.5"),
        ("forward_dynamics, one state", t_fd * us, "pin.aba", t_aba * us,
         t_fd / t_aba, "<= 1.5"),
        (f"inverse_dynamics, batch {n_batch}", batch * us, "loop of pin.rnea", t_loop * us,
         batch / t_loop, ">= 20x faster"),
    ]
    print(f"numpy {np.__version__}, pinocchio {pin.__version__}, python {sys.version.split()[0]}")
    print(f"timeit (process CPU time): min of {repeat} interleaved repeats x {number} calls "
          f"(batch: per state);"
          f" load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'rpr_core':34s} {'us/call':>9s}   {'reference':18s} {'us/call':>9s}   "
          f"{'ratio':>8s}  goal")
    for name, t, ref, t_ref, ratio, goal in rows:
        shown = f"{ratio:8.3f}" if "faster" not in goal else f"{1 / ratio:7.1f}x"
        print(f"{name:34s} {t:9.3f}   {ref:18s} {t_ref:9.3f}   {shown}  {goal}")
    presets(args.quick, number, repeat)


def preset_figures(arm: Arm, quick: bool, number: int, repeat: int) -> tuple[float, ...]:
    """(single-state us, pin.rnea us, batch us/state, loop us/state) for one preset arm."""
    model = pinocchio_dh(arm)
    data = model.createData()
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.uniform(-1.0, 1.0, arm.n) for _ in range(3))
    assert np.allclose(arm.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd),
                       rtol=1e-12, atol=1e-12)
    t_id, t_rnea = per_call_interleaved(
        [lambda: arm.inverse_dynamics(q, qd, qdd), lambda: pin.rnea(model, data, q, qd, qdd)],
        number, repeat)
    n_batch, n_loop = (10_000, 2_000) if quick else (100_000, 10_000)
    Q, QD, QDD = (rng.uniform(-1.0, 1.0, (n_batch, arm.n)) for _ in range(3))
    rows_in = list(zip(Q[:n_loop], QD[:n_loop], QDD[:n_loop]))

    def rnea_loop() -> None:
        for a, b, c in rows_in:
            pin.rnea(model, data, a, b, c)

    t_batch, t_loop = per_call_interleaved(
        [lambda: arm.inverse_dynamics(Q, QD, QDD), rnea_loop], 1, 3 if quick else 7)
    return t_id, t_rnea, t_batch / n_batch, t_loop / n_loop


def presets(quick: bool, number: int, repeat: int) -> None:
    """The per-preset figures: single state / pin.rnea, and batch against a loop of pin.rnea."""
    repeat = min(repeat, 3 if quick else 25)
    print()
    print(f"{'preset':16s} {'n':>2s} {'one state us':>13s} {'pin.rnea us':>12s} {'ratio':>6s}"
          f"  (<= 3)   {'batch us/state':>14s} {'loop us/state':>14s} {'faster':>7s}  (>= 10x)")
    for name in Arm.presets():
        arm = Arm.preset(name)
        t_id, t_rnea, t_b, t_l = preset_figures(arm, quick, number, repeat)
        us = 1e6
        print(f"{name:16s} {arm.n:2d} {t_id * us:13.3f} {t_rnea * us:12.3f} {t_id / t_rnea:6.2f}"
              f"           {t_b * us:14.4f} {t_l * us:14.3f} {t_l / t_b:6.1f}x")


if __name__ == "__main__":
    main()
