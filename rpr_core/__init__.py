"""rpr_core: the dynamics of the planar RPR arm of Spong, Hutchinson & Vidyasagar, Problem 7.9.

Numeric functions take a state of shape (3,) or a batch (..., 3) and an ``RPRParams``; ``Arm``
(``rpr_core.arm``) gives the same quantities for any serial arm of 1-4 joints from its DH table. The
symbolic derivation lives in ``rpr_core.symbolic`` (sympy), which this package does not import.
"""

from rpr_core.arm import Arm
from rpr_core.controllers import (
    ComputedTorque,
    Controller,
    GravityCompensation,
    PDControl,
    PDGravityCompensation,
    QuinticReference,
    SinusoidReference,
)
from rpr_core.dynamics import (
    christoffel_symbols,
    coriolis_matrix,
    energy,
    forward_dynamics,
    gravity_vector,
    inertia_matrix,
    inertia_matrix_dot,
    inverse_dynamics,
)
from rpr_core.kinematics import (
    angular_jacobians,
    com_positions,
    dh_table,
    dh_transform,
    end_effector_position,
    frame_transforms,
    joint_positions,
    linear_jacobians,
)
from rpr_core.newton_euler import NewtonEulerResult, newton_euler
from rpr_core.params import RPRParams
from rpr_core.properties import el_ne_residual, inertia_eigenvalues, skew_residual
from rpr_core.simulation import LiveSimulator, SimulationError, simulate
from rpr_core.trajectory import SimulationResult, StrokeEvent

__all__ = [
    "Arm",
    "ComputedTorque",
    "Controller",
    "GravityCompensation",
    "LiveSimulator",
    "NewtonEulerResult",
    "PDControl",
    "PDGravityCompensation",
    "QuinticReference",
    "RPRParams",
    "SimulationError",
    "SimulationResult",
    "SinusoidReference",
    "StrokeEvent",
    "angular_jacobians",
    "christoffel_symbols",
    "com_positions",
    "coriolis_matrix",
    "dh_table",
    "dh_transform",
    "el_ne_residual",
    "end_effector_position",
    "energy",
    "forward_dynamics",
    "frame_transforms",
    "gravity_vector",
    "inertia_eigenvalues",
    "inertia_matrix",
    "inertia_matrix_dot",
    "inverse_dynamics",
    "joint_positions",
    "linear_jacobians",
    "newton_euler",
    "simulate",
    "skew_residual",
]
