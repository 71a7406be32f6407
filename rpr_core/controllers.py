"""Joint-space controllers and reference trajectories for an arm of n joints (the RPR's three).

A controller is a small frozen object with named gains. It is called as
``controller(t, q, qd, arm) -> tau`` so that it always uses the arm the simulation is running
with (the app may change it live): ``arm`` is the ``rpr_core.Arm`` or the ``RPRParams`` the
simulation was given. Pass ``model=`` to give a controller its own, possibly wrong, model of the
arm instead. Every model-based term is computed from seed eq. (25),
``D(q) q̈ + C(q, q̇) q̇ + g(q) = τ``: for the seed's RPR (an ``RPRParams``, or an ``Arm`` built by
``Arm.from_rpr``) by the generated kernel of D(q) and h = C q̇ + g over floats (``mass_bias`` of
``rpr_core._generated``), for any other arm by ``Arm.mass_and_bias``.

Gains and vectors accept a scalar (the same value on every joint) or a sequence of n numbers,
n = 1..4 the number of joints; the vectors of a controller or reference (``q_ref``, ``q_start``,
``center``, ...) fix n, and a controller or reference given only scalars has n = 3 (the RPR).
They are validated on construction (finite, shape (n,), gains >= 0) and stored as tuples of
floats. Change a gain with ``controller.replace(Kp=...)``, which validates again.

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
from typing import Any, Optional

import numpy as np

from rpr_core import _generated
from rpr_core._excerpt import excerpt
from rpr_core._validate import finite_float, vector
from rpr_core.arm import Arm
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

Vec = tuple[float, ...]
Vec3 = tuple[float, float, float]
# What the constructors accept for a vector or gains: a number or n numbers (any sequence or
# array). After validation the field holds a ``Vec`` (a tuple of n floats).
VecLike = Any
Vec3Like = VecLike
MAX_JOINTS = 4
# The generated kernels, untyped: they run over floats.
_k: Any = _generated


# --------------------------------------------------------------------------------------------
# Vectors of n numbers (the one check, shared with rpr_core.simulation and rpr_core.torque_spec)
# --------------------------------------------------------------------------------------------


def _length(**values: Any) -> int:
    """The number of joints the first vector among ``values`` gives (3 if all are scalars); a
    ``ValueError`` naming a vector of no joints or more than ``MAX_JOINTS``."""
    for name, v in values.items():
        if isinstance(v, (str, bytes)) or np.ndim(v) != 1:
            continue
        k = len(v)
        if not 1 <= k <= MAX_JOINTS:
            raise ValueError(f"{name} must have 1 to {MAX_JOINTS} entries, one per joint "
                             f"(got {excerpt(v)})")
        return k
    return 3


def _floats(x: Any) -> Vec:
    if type(x) is tuple:
        return x
    return tuple(np.asarray(x, dtype=float).reshape(-1).tolist())


def _floats3(x: Any) -> Vec3:
    if type(x) is tuple and len(x) == 3:
        return x
    a = np.asarray(x, dtype=float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def _joints(model: Any) -> int:
    """Number of joints of an arm or RPRParams."""
    return 3 if isinstance(model, RPRParams) else int(model.n)


def _is_arm(x: Any) -> bool:
    return isinstance(x, Arm)


def _check_model(model: Any) -> None:
    if model is not None and not (isinstance(model, RPRParams) or _is_arm(model)):
        raise ValueError(f"model must be an Arm, an RPRParams or None, "
                         f"got {type(model).__name__}")


def _kernel_constants(p: Any) -> Optional[tuple[float, ...]]:
    """The RPR kernels' constants of ``p`` (an RPRParams, or the seed's RPR as an Arm), or None."""
    if type(p) is RPRParams:
        return p.kernel_constants
    rpr = p if isinstance(p, RPRParams) else getattr(p, "rpr", None)
    return None if rpr is None else rpr.kernel_constants


def _mass_bias(p: Any, q: Vec, qd: Vec) -> tuple[Any, Vec]:
    """(D(q) as rows, b = C q̇ + g) of seed eq. (25) for an arm or RPRParams, in floats."""
    k = _kernel_constants(p)
    if k is not None:
        d11, d12, d13, d22, d23, d33, h1, h2, h3 = _k.mass_bias(*q, *qd, k)
        return ((d11, d12, d13), (d12, d22, d23), (d13, d23, d33)), (h1, h2, h3)
    D, b = p.mass_and_bias(np.array(q, dtype=float), np.array(qd, dtype=float))
    return D.tolist(), tuple(b.tolist())


class _Replaceable:
    def replace(self, **changes: Any) -> Any:
        """A copy with some fields changed, validated like a new object."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


# --------------------------------------------------------------------------------------------
# References
# --------------------------------------------------------------------------------------------


class Reference(_Replaceable):
    """A joint-space reference: ``evaluate(t) -> (q_r, qd_r, qdd_r)``, each of shape (n,)."""

    @property
    def n(self) -> Optional[int]:
        """Number of joints of the reference, or None if it does not say (a user subclass)."""
        return None

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, qd, qdd = self._eval(float(t))
        return np.array(q), np.array(qd), np.array(qdd)

    def _eval(self, t: float) -> tuple[Vec, Vec, Vec]:
        """Float fast path of :meth:`evaluate`; a subclass may override either."""
        if type(self).evaluate is Reference.evaluate:
            raise NotImplementedError("a Reference must implement evaluate(t)")
        q, qd, qdd = self.evaluate(t)
        return _floats(q), _floats(qd), _floats(qdd)


@dataclass(frozen=True)
class QuinticReference(Reference):
    """Point-to-point quintic q_r(t) = q_start + (q_goal − q_start) s(τ), s = 10τ³ − 15τ⁴ + 6τ⁵.

    τ = (t − t_start)/duration; velocity and acceleration are zero at both ends. Before
    ``t_start`` the reference holds ``q_start``, after ``t_start + duration`` it holds ``q_goal``
    (Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, sec. 5.5 (quintic
    polynomial trajectories)).

    Parameters
    ----------
    q_start, q_goal : array_like, shape (n,)
        Joint positions [rad for a revolute joint, m for a prismatic one], n = 1..4 (the RPR:
        θ1 [rad], d2 [m], θ3 [rad]).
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

    q_start: VecLike
    q_goal: VecLike
    duration: float
    t_start: float = 0.0

    def __post_init__(self) -> None:
        n = _length(q_start=self.q_start)
        if np.ndim(self.q_goal) == 1 and _length(q_goal=self.q_goal) != n:
            raise ValueError(f"q_start and q_goal must have the same length, one entry per "
                             f"joint (got {excerpt(self.q_start)} and {excerpt(self.q_goal)})")
        object.__setattr__(self, "q_start", vector("q_start", self.q_start, n))
        object.__setattr__(self, "q_goal", vector("q_goal", self.q_goal, n))
        for name in ("duration", "t_start"):
            v = getattr(self, name)
            f = finite_float(v)
            if f is None:
                raise ValueError(f"{name} must be a finite number (got {excerpt(v)})")
            object.__setattr__(self, name, f)
        if self.duration <= 0.0:
            raise ValueError(f"duration must be > 0 (got {self.duration!r})")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.q_start)

    def _eval(self, t: float) -> tuple[Vec, Vec, Vec]:
        """Reference position, velocity and acceleration at time ``t`` [s]."""
        T = self.duration
        tau = min(max((t - self.t_start) / T, 0.0), 1.0)
        t2 = tau * tau
        s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
        ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / T
        dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (T * T)
        if len(self.q_start) == 3:
            a1, a2, a3 = self.q_start
            b1, b2, b3 = self.q_goal
            d1, d2, d3 = b1 - a1, b2 - a2, b3 - a3
            return ((a1 + s * d1, a2 + s * d2, a3 + s * d3), (ds * d1, ds * d2, ds * d3),
                    (dds * d1, dds * d2, dds * d3))
        d = [b - a for a, b in zip(self.q_start, self.q_goal)]
        return (tuple(a + s * di for a, di in zip(self.q_start, d)), tuple(ds * di for di in d),
                tuple(dds * di for di in d))


@dataclass(frozen=True)
class SinusoidReference(Reference):
    """Sinusoid q_r(t) = center + amplitude · sin(2π · frequency · t + phase), per joint.

    Parameters
    ----------
    center, amplitude : array_like, shape (n,) or scalar
        [rad for a revolute joint, m for a prismatic one].
    frequency : array_like, shape (n,) or scalar
        [Hz], >= 0.
    phase : array_like, shape (n,) or scalar
        [rad].

    The vectors given fix n (1..4); scalars stand for every joint (n = 3 if all are scalars).

    Examples
    --------
    >>> r = SinusoidReference(center=[0, 0.2, 0], amplitude=[1, 0.1, 0], frequency=0.25)
    >>> r.evaluate(1.0)[0].round(12).tolist()
    [1.0, 0.3, 0.0]
    """

    center: VecLike
    amplitude: VecLike
    frequency: VecLike
    phase: VecLike = 0.0

    def __post_init__(self) -> None:
        n = _length(center=self.center, amplitude=self.amplitude, frequency=self.frequency,
                    phase=self.phase)
        for name in ("center", "amplitude", "frequency", "phase"):
            object.__setattr__(self, name, vector(name, getattr(self, name), n, scalar=True,
                                                  non_negative=name == "frequency"))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.center)

    def _eval(self, t: float) -> tuple[Vec, Vec, Vec]:
        """Reference position, velocity and acceleration at time ``t`` [s]."""
        if len(self.center) != 3:
            return self._eval_n(t)
        (c1, c2, c3), (A1, A2, A3) = self.center, self.amplitude
        f1, f2, f3 = self.frequency
        p1, p2, p3 = self.phase
        w1, w2, w3 = 2.0 * math.pi * f1, 2.0 * math.pi * f2, 2.0 * math.pi * f3
        s1, s2, s3 = math.sin(w1 * t + p1), math.sin(w2 * t + p2), math.sin(w3 * t + p3)
        k1, k2, k3 = math.cos(w1 * t + p1), math.cos(w2 * t + p2), math.cos(w3 * t + p3)
        return ((c1 + A1 * s1, c2 + A2 * s2, c3 + A3 * s3),
                (A1 * w1 * k1, A2 * w2 * k2, A3 * w3 * k3),
                (-A1 * w1 * w1 * s1, -A2 * w2 * w2 * s2, -A3 * w3 * w3 * s3))

    def _eval_n(self, t: float) -> tuple[Vec, Vec, Vec]:
        q, qd, qdd = [], [], []
        for c, A, f, p in zip(self.center, self.amplitude, self.frequency, self.phase):
            w = 2.0 * math.pi * f
            s, k = math.sin(w * t + p), math.cos(w * t + p)
            q.append(c + A * s)
            qd.append(A * w * k)
            qdd.append(-A * w * w * s)
        return tuple(q), tuple(qd), tuple(qdd)


# --------------------------------------------------------------------------------------------
# Controllers
# --------------------------------------------------------------------------------------------


class Controller(_Replaceable):
    """A torque law ``tau = controller(t, q, qd, arm)``, tau of shape (n,) [N·m or N per joint].

    ``arm`` is the ``Arm`` or ``RPRParams`` being simulated. Subclasses implement
    ``_law(t, q, qd, arm)`` over tuples of floats (the fast path the simulation calls) or
    override ``__call__``.
    """

    @property
    def n(self) -> Optional[int]:
        """Number of joints the controller is for, or None if it fits any arm."""
        return None

    def __call__(self, t: float, q: Any, qd: Any, params: Any) -> np.ndarray:
        q_, qd_ = _floats(q), _floats(qd)
        n = self.n
        if n is not None and (len(q_) != n or len(qd_) != n):
            raise ValueError(f"q and qd must have {n} entries, one per joint of the "
                             f"controller (got {len(q_)} and {len(qd_)})")
        return np.array(self._law(float(t), q_, qd_, params))

    def _law(self, t: float, q: Vec, qd: Vec, params: Any) -> Vec:
        raise NotImplementedError("a Controller must implement _law or __call__")

    def models(self) -> tuple[Any, ...]:
        """The controller's own models of the arm (``model=``), for the simulation's checks."""
        model = getattr(self, "model", None)
        return () if model is None else (model,)


def _gravity(q: Vec, p: Any) -> Vec:
    """g(q) of seed eq. (24): the bias h = C q̇ + g of eq. (25) at q̇ = 0."""
    k = _kernel_constants(p)
    if k is not None:
        return _k.mass_bias(q[0], q[1], q[2], 0.0, 0.0, 0.0, k)[6:]
    return _mass_bias(p, q, (0.0,) * len(q))[1]


@dataclass(frozen=True)
class GravityCompensation(Controller):
    """τ = ĝ(q): cancels gravity, seed eq. (24), so the arm floats as if in the horizontal plane.

    Parameters
    ----------
    model : Arm or RPRParams, optional
        The controller's model of the arm; ``None`` uses the simulated arm itself.
    """

    model: Any = None

    def __post_init__(self) -> None:
        _check_model(self.model)

    @property
    def n(self) -> Optional[int]:
        """The model's number of joints, or None (any arm) without a model."""
        return None if self.model is None else _joints(self.model)

    def _law(self, t: float, q: Vec, qd: Vec, params: Any) -> Vec:
        return _gravity(q, params if self.model is None else self.model)


def _pd(r: Vec, kp: Vec, kd: Vec, q: Vec, qd: Vec) -> Vec:
    """K_p (q_ref − q) − K_d q̇, per joint."""
    if len(q) == 3:
        (r1, r2, r3), (p1, p2, p3), (k1, k2, k3) = r, kp, kd
        return (p1 * (r1 - q[0]) - k1 * qd[0],
                p2 * (r2 - q[1]) - k2 * qd[1],
                p3 * (r3 - q[2]) - k3 * qd[2])
    return tuple(p * (ri - qi) - k * vi for ri, p, k, qi, vi in zip(r, kp, kd, q, qd))


@dataclass(frozen=True)
class PDControl(Controller):
    """Plain joint-space PD control, no model term: τ = K_p (q_ref − q) − K_d q̇.

    The textbook independent-joint PD law. Without gravity compensation the arm does not reach
    ``q_ref``: at rest seed eq. (25) leaves K_p (q_ref − q) = g(q), eq. (24), so it settles
    where the springs K_p carry its weight, with the sag e = q_ref − q ≈ K_p⁻¹ g(q_ref) to first
    order in 1/K_p (compare :class:`PDGravityCompensation`).

    Parameters
    ----------
    q_ref : array_like, shape (n,)
        Set point (the RPR: θ1 [rad], d2 [m], θ3 [rad]); its length n (1..4) is the number of
        joints.
    Kp : array_like, shape (n,) or scalar
        Stiffness [N·m/rad (revolute joint), N/m (prismatic)], >= 0.
    Kd : array_like, shape (n,) or scalar
        Damping [N·m·s/rad, N·s/m], >= 0.

    Examples
    --------
    >>> pd = PDControl(q_ref=[1.0, 0.2, 0.0], Kp=[400.0, 400.0, 100.0], Kd=[40.0, 60.0, 10.0])
    >>> pd(0.0, [1.0, 0.15, 0.0], [0.0, 0.1, 0.0], RPRParams()).round(6).tolist()
    [0.0, 14.0, 0.0]
    """

    q_ref: VecLike
    Kp: VecLike
    Kd: VecLike

    def __post_init__(self) -> None:
        n = _length(q_ref=self.q_ref)
        object.__setattr__(self, "q_ref", vector("q_ref", self.q_ref, n))
        object.__setattr__(self, "Kp", vector("Kp", self.Kp, n, scalar=True,
                                              non_negative=True))
        object.__setattr__(self, "Kd", vector("Kd", self.Kd, n, scalar=True,
                                              non_negative=True))

    @property
    def n(self) -> int:
        """Number of joints (the length of ``q_ref``)."""
        return len(self.q_ref)

    def _law(self, t: float, q: Vec, qd: Vec, params: Any) -> Vec:
        return _pd(self.q_ref, self.Kp, self.Kd, q, qd)


@dataclass(frozen=True)
class PDGravityCompensation(PDControl):
    """Joint-space PD with gravity compensation: τ = K_p (q_ref − q) − K_d q̇ + ĝ(q).

    With an exact model and K_p, K_d > 0 the set point ``q_ref`` is globally asymptotically
    stable (the energy-like function ½ q̇ᵀ D q̇ + ½ eᵀ K_p e decreases as −q̇ᵀ K_d q̇; Spong,
    Hutchinson & Vidyasagar, sec. 8.4).

    Parameters
    ----------
    q_ref : array_like, shape (n,)
        Set point; its length n (1..4) is the number of joints.
    Kp : array_like, shape (n,) or scalar
        Stiffness [N·m/rad, N/m], >= 0.
    Kd : array_like, shape (n,) or scalar
        Damping [N·m·s/rad, N·s/m], >= 0.
    model : Arm or RPRParams, optional
        The controller's model for ĝ; ``None`` uses the simulated arm.
    """

    model: Any = None

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_model(self.model)
        _check_joints("model", self.model, self.n)

    def _law(self, t: float, q: Vec, qd: Vec, params: Any) -> Vec:
        u = _pd(self.q_ref, self.Kp, self.Kd, q, qd)  # the plain PD part
        g = _gravity(q, params if self.model is None else self.model)
        if len(u) == 3:
            return (u[0] + g[0], u[1] + g[1], u[2] + g[2])
        return tuple(a + b for a, b in zip(u, g))


def _check_joints(name: str, model: Any, n: Optional[int]) -> None:
    if model is not None and n is not None and _joints(model) != n:
        raise ValueError(f"{name} has {_joints(model)} joints, the controller {n}")


@dataclass(frozen=True)
class ComputedTorque(Controller):
    """Computed-torque (inverse-dynamics) tracking of a reference, seed eq. (25):

    τ = D̂(q) v + Ĉ(q, q̇) q̇ + ĝ(q),  v = q̈_r + K_d (q̇_r − q̇) + K_p (q_r − q).

    With an exact model the tracking error e = q_r − q obeys ë + K_d ė + K_p e = 0 on each joint
    (Spong, Hutchinson & Vidyasagar, sec. 8.3).

    Parameters
    ----------
    reference : Reference
        E.g. :class:`QuinticReference` or :class:`SinusoidReference`; its n is the controller's.
    Kp : array_like, shape (n,) or scalar
        [1/s²], >= 0.
    Kd : array_like, shape (n,) or scalar
        [1/s], >= 0.
    model : Arm or RPRParams, optional
        The controller's model D̂, Ĉ, ĝ; ``None`` uses the simulated arm.
    """

    reference: Reference
    Kp: VecLike
    Kd: VecLike
    model: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.reference, Reference):
            raise ValueError(
                f"reference must be a Reference (e.g. QuinticReference), "
                f"got {type(self.reference).__name__}")
        n = self.reference.n or _length(Kp=self.Kp, Kd=self.Kd)
        object.__setattr__(self, "Kp", vector("Kp", self.Kp, n, scalar=True,
                                              non_negative=True))
        object.__setattr__(self, "Kd", vector("Kd", self.Kd, n, scalar=True,
                                              non_negative=True))
        _check_model(self.model)
        _check_joints("model", self.model, n)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.Kp)

    def _law(self, t: float, q: Vec, qd: Vec, params: Any) -> Vec:
        r, u, a = self.reference._eval(t)
        model = params if self.model is None else self.model
        if type(model) is RPRParams:  # the seed's arm: the generated kernel, written out below
            k: Optional[tuple[float, ...]] = model.kernel_constants
        else:
            k = _kernel_constants(model) if len(q) == 3 else None
        if k is None:
            v = [ai + kd * (ui - vi) + kp * (ri - qi)
                 for ri, ui, ai, kp, kd, qi, vi in zip(r, u, a, self.Kp, self.Kd, q, qd)]
            D, b = _mass_bias(model, q, qd)
            return tuple(sum(Dij * vj for Dij, vj in zip(row, v)) + bi
                         for row, bi in zip(D, b))
        (r1, r2, r3), (u1, u2, u3), (a1, a2, a3) = r, u, a
        (p1, p2, p3), (k1, k2, k3) = self.Kp, self.Kd
        v1 = a1 + k1 * (u1 - qd[0]) + p1 * (r1 - q[0])
        v2 = a2 + k2 * (u2 - qd[1]) + p2 * (r2 - q[1])
        v3 = a3 + k3 * (u3 - qd[2]) + p3 * (r3 - q[2])
        # D(q) of eqs. (5)-(10) and h = C q̇ + g of eqs. (12)-(24), of the controller's model
        d11, d12, d13, d22, d23, d33, h1, h2, h3 = _k.mass_bias(
            q[0], q[1], q[2], qd[0], qd[1], qd[2], k)
        return (d11 * v1 + d12 * v2 + d13 * v3 + h1,
                d12 * v1 + d22 * v2 + d23 * v3 + h2,
                d13 * v1 + d23 * v2 + d33 * v3 + h3)
