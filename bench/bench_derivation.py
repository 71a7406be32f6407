"""How long ``rpr_core.derivation.derive`` takes, cold and from the disk cache, per arm.

Run from the repository root::

    python3 bench/bench_derivation.py [--only NAME ...]

Each measurement runs in a fresh Python process, with a fresh cache directory
(``RPR_LAB_CACHE``): *cold* is ``import sympy`` plus the derivation (both printed), *cached* is
``import rpr_core.derivation`` plus reading the file that the cold run wrote, and *(read)* the
reading alone (it checks that sympy was not imported). Goals: a 3-joint arm cold in <= 10 s, any arm cached in <= 0.5 s.
Wall-clock times on a machine possibly shared with other work: the minimum of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
HALF_PI = math.pi / 2


def _j(kind: str, a: float = 0.0, alpha: float = 0.0, d: float = 0.0,
       theta: float = 0.0) -> dict[str, Any]:
    return {"type": kind, "a": a, "alpha": alpha, "d": d, "theta": theta}


def _l(mass: float, com: list[float], diag: list[float]) -> dict[str, Any]:
    inertia = [[diag[r] if r == c else 0.0 for c in range(3)] for r in range(3)]
    return {"mass": mass, "com": com, "inertia": inertia}


def rpr() -> dict[str, Any]:
    """The seed's RPR (rpr_core.kinematics.dh_table), RPRParams' defaults."""
    return {"joints": [_j("R", alpha=HALF_PI, theta=HALF_PI), _j("P", alpha=-HALF_PI, d=0.5),
                       _j("R", a=0.4, theta=-HALF_PI)],
            "links": [_l(2.0, [0, 0, 0.25], [0, 0.04, 0]), _l(1.5, [0, 0, 0], [0, 0, 0.02]),
                      _l(1.0, [-0.2, 0, 0], [0, 0, 0.015])],
            "gravity": [0, -9.81, 0]}


def planar(n: int) -> dict[str, Any]:
    """Planar RR... elbow arms: links of 1, 0.8, 0.6 m, COMs mid-link, rod inertias."""
    lengths = [1.0, 0.8, 0.6][:n]
    return {"joints": [_j("R", a=a) for a in lengths],
            "links": [_l(2.0 - 0.5 * i, [-a / 2, 0, 0], [0.001, 0.1 * a, 0.1 * a])
                      for i, a in enumerate(lengths)],
            "gravity": [0, -9.81, 0]}


def cylindrical() -> dict[str, Any]:
    """Spong's cylindrical arm (Example 3.?: R, then P along z0 rotated by α = −π/2, then P)."""
    return {"joints": [_j("R", d=0.5), _j("P", alpha=-HALF_PI, d=0.3), _j("P", d=0.2)],
            "links": [_l(5.0, [0, 0, -0.25], [0.1, 0.1, 0.05]), _l(2.0, [0, 0, -0.15],
                                                                  [0.02, 0.02, 0.01]),
                      _l(1.0, [0, 0, -0.1], [0.01, 0.01, 0.005])],
            "gravity": [0, 0, -9.81]}


def scara() -> dict[str, Any]:
    """Spong's SCARA (Table 3.3): a1, a2, α2 = π, d3 prismatic, d4 offset, θ4."""
    return {"joints": [_j("R", a=0.4, d=0.3), _j("R", a=0.3, alpha=math.pi), _j("P"),
                       _j("R", d=0.1)],
            "links": [_l(4.0, [-0.2, 0, 0], [0.01, 0.05, 0.05]),
                      _l(3.0, [-0.15, 0, 0], [0.01, 0.03, 0.03]),
                      _l(1.0, [0, 0, 0.1], [0.005, 0.005, 0.001]),
                      _l(0.5, [0, 0, 0.02], [0.001, 0.001, 0.001])],
            "gravity": [0, 0, -9.81]}


def random_arm(seed: int, n: int = 4, right_angles: bool = False) -> dict[str, Any]:
    """A random arm: random joint types, DH numbers, COMs, full inertias, gravity direction;
    with ``right_angles``, α and θ are multiples of π/2 (as most arms' are)."""
    import numpy as np

    rng = np.random.default_rng(seed)

    def angle() -> float:
        return float(rng.integers(-1, 3) * HALF_PI) if right_angles else float(rng.uniform(-3, 3))

    joints = [_j(str(rng.choice(["R", "P"])), float(rng.uniform(0.1, 0.5)), angle(),
                 float(rng.uniform(0.1, 0.5)), angle()) for _ in range(n)]
    links = []
    for _ in range(n):
        A = rng.normal(size=(3, 3)) * 0.1
        links.append({"mass": float(rng.uniform(0.5, 3.0)),
                      "com": [float(x) for x in rng.uniform(-0.2, 0.2, size=3)],
                      "inertia": (A @ A.T).tolist()})
    gravity = [0.0, 0.0, -9.81] if right_angles else [float(x) for x in rng.normal(size=3)]
    return {"joints": joints, "links": links, "gravity": gravity}


ARMS = {
    "planar-rr": lambda: planar(2),
    "planar-rrr": lambda: planar(3),
    "cylindrical-rpp": cylindrical,
    "scara-rrpr": scara,
    "seed-rpr": rpr,
    "random-4-right-angles": lambda: random_arm(1, right_angles=True),
    "random-4": lambda: random_arm(2),
}

_COLD = """
import json, sys, time
t0 = time.perf_counter()
import sympy
t1 = time.perf_counter()
from rpr_core import derivation
d = derivation.derive(json.loads(sys.argv[1]))
t2 = time.perf_counter()
assert not d.from_cache
print(json.dumps({"import": t1 - t0, "derive": t2 - t1, "keys": len(d.keys()),
                  "chars": sum(map(len, d.mathml.values()))}))
"""

_CACHED = """
import json, sys, time
t0 = time.perf_counter()
from rpr_core import derivation
t1 = time.perf_counter()
d = derivation.derive(json.loads(sys.argv[1]))
t2 = time.perf_counter()
assert d.from_cache and "sympy" not in sys.modules
print(json.dumps({"open": t2 - t0, "read": t2 - t1}))
"""


def _run(code: str, desc: dict[str, Any], cache: str) -> dict[str, float]:
    env = dict(os.environ, RPR_LAB_CACHE=cache, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", code, json.dumps(desc)], env=env, cwd=REPO,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", choices=sorted(ARMS), help="arms to measure")
    parser.add_argument("--repeat", type=int, default=1, help="runs per arm (minimum kept)")
    args = parser.parse_args()
    print(f"{'arm':24} {'n':>2} {'import sympy':>13} {'derive':>8} {'cold':>8} {'cached':>8}"
          f" {'MathML':>10}")
    for name in args.only or ARMS:
        desc = ARMS[name]()
        cold, cached = [], []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                cold.append(_run(_COLD, desc, tmp))
                cached.append(_run(_CACHED, desc, tmp))
        c = min(cold, key=lambda r: r["import"] + r["derive"])
        o = min(r["open"] for r in cached)
        read = min(r["read"] for r in cached)
        print(f"{name:24} {len(desc['joints']):>2} {c['import']:>12.2f}s {c['derive']:>7.2f}s"
              f" {c['import'] + c['derive']:>7.2f}s {o:>7.3f}s {c['chars'] / 1e3:>8.0f} k",
              flush=True)


if __name__ == "__main__":
    main()
