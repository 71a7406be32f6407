"""The seed's arm as a Pinocchio model (``pin`` on PyPI): the independent engine of the tests and
the reference of the benchmarks (bench/bench_dynamics.py, bench/bench_simulation.py).

Joint 1 revolute about z at the base; joint 2 prismatic along link 1's x axis, placed at l1 so
that its frame (joint 3's position) is at l1 + q2; body 2's COM at that point; joint 3 revolute
about z there; body 3's COM at lc3 along its x axis. Inertias are about each COM, about z (the
motion is planar, about z, so inertia about x and y plays no part). Gravity is −y.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpr_core import RPRParams


def pinocchio_arm(p: RPRParams) -> Any:
    """The arm as a ``pinocchio.Model``; its data is ``model.createData()``."""
    import pinocchio as pin

    model = pin.Model()

    def inertia(m: float, x: float, Iz: float) -> Any:
        return pin.Inertia(m, np.array([x, 0.0, 0.0]), np.diag([0.0, 0.0, Iz]))

    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "theta1")
    model.appendBodyToJoint(j1, inertia(p.m1, p.lc1, p.I1z), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelPX(), pin.SE3(np.eye(3), np.array([p.l1, 0.0, 0.0])),
                        "d2")
    model.appendBodyToJoint(j2, inertia(p.m2, 0.0, p.I2z), pin.SE3.Identity())
    j3 = model.addJoint(j2, pin.JointModelRZ(), pin.SE3.Identity(), "theta3")
    model.appendBodyToJoint(j3, inertia(p.m3, p.lc3, p.I3z), pin.SE3.Identity())
    model.gravity.linear = np.array([0.0, -p.g, 0.0])
    return model
