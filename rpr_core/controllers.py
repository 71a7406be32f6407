"""Joint-space controllers and reference trajectories for the RPR arm.

A controller is a small frozen object with named gains. It is called as
``controller(t, q, qd, params) -> tau`` so that it always uses the parameters the simulation is
running with (the app may change them live); pass ``model=`` to give it its own, possibly wrong,
model of the arm instead. Every model-based term is computed from seed eq. (25),
``D(q) q̈ + C(q, q̇) q̇ + g(q) = τ``, by the generated kernel of D(q) and h = C q̇ + g over floats
(``mass_bias`` of ``rpr_core._generated``), with the constants of the parameters it is given.

Gains and vectors accept a scalar (the same value on every joint) or a sequence of three numbers;
they are validated on construction (finite, shape (3,), gains >= 0) and stored as tuples of floats.
Change a gain with ``controller.replace(Kp=...)``, which validates again.

Examples
--------
>>> from rpr_core import RPRParams
>>> p = RPRParams()
>>> pd = PDGravityCompensation(q_ref=[0.5, 0.2, 0.0], Kp=[40.0, 100.0, 20.0], Kd=[8.0, 20.0, 4.0])
>>> tau = pd(0.0, [0.5, 0.2, 0.0], [0.0, 0.0, 0.0], p)  # at the set point: pure gravity
>>> bool(abs(tau - GravityCompensation()(0.0, [0.5, 0.2, 0.0], [0.0, 0.0, 0.0], p)).max() < 1e-12)
True
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rpr_core import _generated
from rpr_core._excerpt import excerpt
from rpr_core._validate import finite_float, vec3
from rpr_core.params import RPRParams

__all__ = [
    "ComputedTorque",
    "Controller",
    "GravityCompensation",
    "PDControl",
    "PDGravityCompensation",
    "QuinticReference",
    "Reference",
    "SinusoidReference",
]

Vec3 = tuple[float, float, float]
# What the constructors accept for a vector or gains: a number or 3 numbers (any sequence or
# array). After validation the field holds a ``Vec3`` (a tuple of 3 floats).
Vec3Like = Any
# The generated kernels, untyped: they run over floats.
_k: Any = _generated


def _check_model(model: Any) -> None:
    if model is not None and not isinstance(model, RPRParams):
        raise ValueError(f"model must be an RPRParams or None, got {type(model).__name__}")


def _floats3(x: Any) -> Vec3:
    if type(x) is tuple and len(x) == 3:
        return x
    a = np.asarray(x, dtype=float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


class _Replaceable:
    def replace(self, **changes: Any) -> Any:
        """A copy with some fields changed, validated like a new object."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


# --------------------------------------------------------------------------------------------
# References
# --------------------------------------------------------------------------------------------


class Reference(_Replaceable):
    """A joint-space reference: ``evaluate(t) -> (q_r, qd_r, qdd_r)``, each of shape (3,)."""

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, qd, qdd = self._eval(float(t))
        return np.array(q), np.array(qd), np.array(qdd)

    def _eval(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Float fast path of :meth:`evaluate`; a subclass may override either."""
        if type(self).evaluate is Reference.evaluate:
            raise NotImplementedError("a Reference must implement evaluate(t)")
        q, qd, qdd = self.evaluate(t)
        return _floats3(q), _floats3(qd), _floats3(qdd)


@dataclass(frozen=True)
class QuinticReference(Reference):
    """Point-to-point quintic q_r(t) = q_start + (q_goal − q_start) s(τ), s = 10τ³ − 15τ⁴ + 6τ⁵.

    τ = (t − t_start)/duration; velocity and acceleration are zero at both ends. Before
    ``t_start`` the reference holds ``q_start``, after ``t_start + duration`` it holds ``q_goal``.

    Parameters
    ----------
    q_start, q_goal : array_like, shape (3,)
        Joint positions (θ1 [rad], d2 [m], θ3 [rad]).
    duration : float
        Time of the move [s], > 0.
    t_start : float
        Start time of the move [s].

    Examples
    --------
    >>> r = QuinticReference([0, 0, 0], [1, 0.2, -1], 2.0)
    >>> q_r, qd_r, qdd_r = r.evaluate(1.0)  # half-way: half the move, top speed
    >>> q_r.round(6).tolist(), qd_r.round(6).tolist()
    ([0.5, 0.1, -0.5], [0.9375, 0.1875, -0.9375])
    """

    q_start: Vec3Like
    q_goal: Vec3Like
    duration: float
    t_start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_start", vec3("q_start", self.q_start))
        object.__setattr__(self, "q_goal", vec3("q_goal", self.q_goal))
        for name in ("duration", "t_start"):
            v = getattr(self, name)
            f = finite_float(v)
            if f is None:
                raise ValueError(f"{name} must be a finite number (got {excerpt(v)})")
            object.__setattr__(self, name, f)
        if self.duration <= 0.0:
            raise ValueError(f"duration must be > 0 (got {self.duration!r})")

    def _eval(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Reference position [rad, m, rad], velocity and acceleration at time ``t`` [s]."""
        T = self.duration
        tau = min(max((t - self.t_start) / T, 0.0), 1.0)
        t2 = tau * tau
        s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
        ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / T
        dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (T * T)
        a1, a2, a3 = self.q_start
        b1, b2, b3 = self.q_goal
        d1, d2, d3 = b1 - a1, b2 - a2, b3 - a3
        return ((a1 + s * d1, a2 + s * d2, a3 + s * d3), (ds * d1, ds * d2, ds * d3),
                (dds * d1, dds * d2, dds * d3))


@dataclass(frozen=True)
class SinusoidReference(Reference):
    """Sinusoid q_r(t) = center + amplitude · sin(2π · frequency · t + phase), per joint.

    Parameters
    ----------
    center, amplitude : array_like, shape (3,) or scalar
        [rad, m, rad].
    frequency : array_like, shape (3,) or scalar
        [Hz], >= 0.
    phase : array_like, shape (3,) or scalar
        [rad].

    Examples
    --------
    >>> r = SinusoidReference(center=[0, 0.2, 0], amplitude=[1, 0.1, 0], frequency=0.25)
    >>> r.evaluate(1.0)[0].round(12).tolist()
    [1.0, 0.3, 0.0]
    """

    center: Vec3Like
    amplitude: Vec3Like
    frequency: Vec3Like
    phase: Vec3Like = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", vec3("center", self.center, scalar=True))
        object.__setattr__(self, "amplitude", vec3("amplitude", self.amplitude, scalar=True))
        object.__setattr__(self, "frequency",
                           vec3("frequency", self.frequency, scalar=True, non_negative=True))
        object.__setattr__(self, "phase", vec3("phase", self.phase, scalar=True))

    def _eval(self, t: float) -> tuple[Vec3, Vec3, Vec3]:
        """Reference position [rad, m, rad], velocity and acceleration at time ``t`` [s]."""
        (c1, c2, c3), (A1, A2, A3) = self.center, self.amplitude
        f1, f2, f3 = self.frequency
        p1, p2, p3 = self.phase
        w1, w2, w3 = 2.0 * math.pi * f1, 2.0 * math.pi * f2, 2.0 * math.pi * f3
        s1, s2, s3 = math.sin(w1 * t + p1), math.sin(w2 * t + p2), math.sin(w3 * t + p3)
        k1, k2, k3 = math.cos(w1 * t + p1), math.cos(w2 * t + p2), math.cos(w3 * t + p3)
        return ((c1 + A1 * s1, c2 + A2 * s2, c3 + A3 * s3),
                (A1 * w1 * k1, A2 * w2 * k2, A3 * w3 * k3),
                (-A1 * w1 * w1 * s1, -A2 * w2 * w2 * s2, -A3 * w3 * w3 * s3))


# --------------------------------------------------------------------------------------------
# Controllers
# --------------------------------------------------------------------------------------------


class Controller(_Replaceable):
    """A torque law ``tau = controller(t, q, qd, params)``, tau of shape (3,) [N·m, N, N·m].

    Subclasses implement ``_law(t, q, qd, params)`` over tuples of floats (the fast path the
    simulation calls) or override ``__call__``.
    """

    def __call__(self, t: float, q: Any, qd: Any, params: RPRParams) -> np.ndarray:
        return np.array(self._law(float(t), _floats3(q), _floats3(qd), params))

    def _law(self, t: float, q: Vec3, qd: Vec3, params: RPRParams) -> Vec3:
        raise NotImplementedError("a Controller must implement _law or __call__")


def _gravity(q: Vec3, p: RPRParams) -> tuple[float, ...]:
    """g(q) of seed eq. (24): the bias h = C q̇ + g of eq. (25) at q̇ = 0."""
    return _k.mass_bias(q[0], q[1], q[2], 0.0, 0.0, 0.0, p.kernel_constants)[6:]


@dataclass(frozen=True)
class GravityCompensation(Controller):
    """τ = ĝ(q): cancels gravity, seed eq. (24), so the arm floats as if in the horizontal plane.

    Parameters
    ----------
    model : RPRParams, optional
        The controller's model of the arm; ``None`` uses the simulated arm's own parameters.
    """

    model: RPRParams | None = None

    def __post_init__(self) -> None:
        _check_model(self.model)

    def _law(self, t: float, q: Vec3, qd: Vec3, params: RPRParams) -> Vec3:
        g1, g2, g3 = _gravity(q, self.model or params)
        return g1, g2, g3


@dataclass(frozen=True)
class PDControl(Controller):
    """Plain joint-space PD control, no model term: τ = K_p (q_ref − q) − K_d q̇.

    The textbook independent-joint PD law. Without gravity compensation the arm does not reach
    ``q_ref``: at rest seed eq. (25) leaves K_p (q_ref − q) = g(q), eq. (24), so it settles
    where the springs K_p carry its weight, with the sag e = q_ref − q ≈ K_p⁻¹ g(q_ref) to first
    order in 1/K_p (compare :class:`PDGravityCompensation`).

    Parameters
    ----------
    q_ref : array_like, shape (3,)
        Set point (θ1 [rad], d2 [m], θ3 [rad]).
    Kp : array_like, shape (3,) or scalar
        Stiffness [N·m/rad, N/m, N·m/rad], >= 0.
    Kd : array_like, shape (3,) or scalar
        Damping [N·m·s/rad, N·s/m, N·m·s/rad], >= 0.

    Examples
    --------
    >>> pd = PDControl(q_ref=[1.0, 0.2, 0.0], Kp=[400.0, 400.0, 100.0], Kd=[40.0, 60.0, 10.0])
    >>> pd(0.0, [1.0, 0.15, 0.0], [0.0, 0.1, 0.0], RPRParams()).round(6).tolist()
    [0.0, 14.0, 0.0]
    """

    q_ref: Vec3Like
    Kp: Vec3Like
    Kd: Vec3Like

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_ref", vec3("q_ref", self.q_ref))
        object.__setattr__(self, "Kp", vec3("Kp", self.Kp, scalar=True, non_negative=True))
        object.__setattr__(self, "Kd", vec3("Kd", self.Kd, scalar=True, non_negative=True))

    def _law(self, t: float, q: Vec3, qd: Vec3, params: RPRParams) -> Vec3:
        (r1, r2, r3), (p1, p2, p3), (k1, k2, k3) = self.q_ref, self.Kp, self.Kd
        return (p1 * (r1 - q[0]) - k1 * qd[0],
                p2 * (r2 - q[1]) - k2 * qd[1],
                p3 * (r3 - q[2]) - k3 * qd[2])


@dataclass(frozen=True)
class PDGravityCompensation(PDControl):
    """Joint-space PD with gravity compensation: τ = K_p (q_ref − q) − K_d q̇ + ĝ(q).

    With an exact model and K_p, K_d > 0 the set point ``q_ref`` is globally asymptotically
    stable (the energy-like function ½ q̇ᵀ D q̇ + ½ eᵀ K_p e decreases as −q̇ᵀ K_d q̇).

    Parameters
    ----------
    q_ref : array_like, shape (3,)
        Set point (θ1 [rad], d2 [m], θ3 [rad]).
    Kp : array_like, shape (3,) or scalar
        Stiffness [N·m/rad, N/m, N·m/rad], >= 0.
    Kd : array_like, shape (3,) or scalar
        Damping [N·m·s/rad, N·s/m, N·m·s/rad], >= 0.
    model : RPRParams, optional
        The controller's model for ĝ; ``None`` uses the simulated arm's parameters.
    """

    model: RPRParams | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_model(self.model)

    def _law(self, t: float, q: Vec3, qd: Vec3, params: RPRParams) -> Vec3:
        u1, u2, u3 = super()._law(t, q, qd, params)  # the plain PD part
        g1, g2, g3 = _gravity(q, self.model or params)
        return (u1 + g1, u2 + g2, u3 + g3)


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed-torque (inverse-dynamics) tracking of a reference, seed eq. (25):

    τ = D̂(q) v + Ĉ(q, q̇) q̇ + ĝ(q),  v = q̈_r + K_d (q̇_r − q̇) + K_p (q_r − q).

    With an exact model the tracking error e = q_r − q obeys ë + K_d ė + K_p e = 0 on each joint.

    Parameters
    ----------
    reference : Reference
        E.g. :class:`QuinticReference` or :class:`SinusoidReference`.
    Kp : array_like, shape (3,) or scalar
        [1/s²], >= 0.
    Kd : array_like, shape (3,) or scalar
        [1/s], >= 0.
    model : RPRParams, optional
        The controller's model D̂, Ĉ, ĝ; ``None`` uses the simulated arm's parameters.
    """

    reference: Reference
    Kp: Vec3Like
    Kd: Vec3Like
    model: RPRParams | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.reference, Reference):
            raise ValueError(
                f"reference must be a Reference (e.g. QuinticReference), "
                f"got {type(self.reference).__name__}")
        object.__setattr__(self, "Kp", vec3("Kp", self.Kp, scalar=True, non_negative=True))
        object.__setattr__(self, "Kd", vec3("Kd", self.Kd, scalar=True, non_negative=True))
        _check_model(self.model)

    def _law(self, t: float, q: Vec3, qd: Vec3, params: RPRParams) -> Vec3:
        (r1, r2, r3), (u1, u2, u3), (a1, a2, a3) = self.reference._eval(t)
        (p1, p2, p3), (k1, k2, k3) = self.Kp, self.Kd
        v1 = a1 + k1 * (u1 - qd[0]) + p1 * (r1 - q[0])
        v2 = a2 + k2 * (u2 - qd[1]) + p2 * (r2 - q[1])
        v3 = a3 + k3 * (u3 - qd[2]) + p3 * (r3 - q[2])
        # D(q) of eqs. (5)-(10) and h = C q̇ + g of eqs. (12)-(24), of the controller's model
        d11, d12, d13, d22, d23, d33, h1, h2, h3 = _k.mass_bias(
            q[0], q[1], q[2], qd[0], qd[1], qd[2], (self.model or params).kernel_constants)
        return (d11 * v1 + d12 * v2 + d13 * v3 + h1,
                d12 * v1 + d22 * v2 + d23 * v3 + h2,
                d13 * v1 + d23 * v2 + d33 * v3 + h3)

