"""How long ``rpr_core.derivation.derive`` takes, cold and from the disk cache, per arm.

Run from the repository root::

    python3 bench/bench_derivation.py [--only NAME ...]

Each measurement runs in a fresh Python process, with a fresh cache directory
(``RPR_LAB_CACHE``): *cold* is ``import sympy`` plus the derivation (both printed), *cached* is
``import rpr_core.derivation`` plus reading the file that the cold run wrote, and *(read)* the
reading alone (it checks that sympy was not imported). Goals: a 3-joint arm cold in <= 10 s,
any arm cached in <= 0.5 s. Wall-clock times (and the derivation's CPU time, which a machine
shared with other work disturbs less): the minimum of ``--repeat`` runs. MathML: characters of
all entries.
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
sys.path.insert(0, str(REPO))  # this checkout's rpr_core, also when another is installed
HALF_PI = math.pi / 2


def _j(kind: str, a: float = 0.0, alpha: float = 0.0, d: float = 0.0,
       theta: float = 0.0) -> dict[str, Any]:
    return {"type": kind, "a": a, "alpha": alpha, "d": d, "theta": theta}


def _l(mass: float, com: list[float], diag: list[float]) -> dict[str, Any]:
    inertia = [[diag[r] if r == c else 0.0 for c in range(3)] for r in range(3)]
    return {"mass": mass, "com": com, "inertia": inertia}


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


def _preset(name: str) -> Any:
    def description() -> dict[str, Any]:
        from rpr_core import Arm

        return Arm.preset(name).to_dict()

    return description


# The shipped presets (the seed's RPR among them), then two random 4-joint arms.
ARMS = {
    "rpr": _preset("rpr"),
    "planar-rr": _preset("planar-rr"),
    "planar-rrr": _preset("planar-rrr"),
    "cartesian-ppp": _preset("cartesian-ppp"),
    "cylindrical-rpp": _preset("cylindrical-rpp"),
    "scara": _preset("scara"),
    "random-4-right-angles": lambda: random_arm(1, right_angles=True),
    "random-4": lambda: random_arm(2),
}

_COLD = """
import json, sys, time
t0 = time.perf_counter()
import sympy
t1 = time.perf_counter()
from rpr_core import derivation
c1 = time.process_time()
d = derivation.derive(json.loads(sys.argv[1]))
t2 = time.perf_counter()
assert not d.from_cache
print(json.dumps({"import": t1 - t0, "derive": t2 - t1, "cpu": time.process_time() - c1,
                  "keys": len(d.keys()), "chars": sum(map(len, d.mathml.values()))}))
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
    print(f"{'arm':24} {'n':>2} {'import sympy':>12} {'derive':>8} {'(cpu)':>7} {'cold':>7}"
          f" {'cached':>7} {'(read)':>8} {'MathML':>8}")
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
        print(f"{name:24} {len(desc['joints']):>2} {c['import']:>11.2f}s {c['derive']:>7.2f}s"
              f" {c['cpu']:>6.2f}s {c['import'] + c['derive']:>6.2f}s {o:>6.3f}s"
              f" {read * 1e3:>6.1f}ms {c['chars'] / 1e3:>6.0f} k", flush=True)


if __name__ == "__main__":
    main()
