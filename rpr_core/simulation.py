"""Time integration of an arm of n joints: seed eq. (25) solved for q̈ and integrated with scipy.

The arm is an ``rpr_core.Arm`` (n = 1..4 joints, standard DH) or an ``RPRParams`` (the seed's
RPR, i.e. ``Arm.from_rpr(params)``). The equations of motion D(q) q̈ + C(q, q̇) q̇ + g(q) = τ
(seed eq. (25); Spong, Hutchinson & Vidyasagar, eq. (7.61)) are solved for q̈ at every
evaluation and integrated with one of scipy's ``OdeSolver`` classes (DOP853 by default). For the
seed's RPR, D and b = C q̇ + g come from the generated kernels (the LDLᵀ ``forward_dynamics``
kernel in free motion); for any other arm from ``Arm.mass_and_bias``. The state carries, besides
q and q̇, the actuator work W(t) = ∫ q̇ᵀτ dt, so that the power balance
E(t) − E(0) = W(t) − (energy lost at the end stops) can be checked.

One stepping core (``_Stepper``) serves both :func:`simulate` and :class:`LiveSimulator`. The
solver runs with ``t_bound = inf`` and states between its steps are read from its dense output,
so the steps taken never depend on the times at which the state is read: stepping 2 s in 1/60 s
frames ends where one ``simulate`` call over 2 s ends, to round-off.

Every prismatic joint i with limits [lo, hi] (``arm.limits[i]``; the RPR's q2 in
[``q2_min``, ``q2_max``]) has inelastic end stops there. When q_i reaches a limit, the crossing is
located on the dense output, q_i is clamped and the stop applies an impulse along joint i only:
q̇_i becomes 0 while the generalized momenta p_r = (D q̇)_r of the joints r that stay free are
kept (a stop exerts no effort on the other joints). The kinetic energy removed,
½ q̇_i² / (D⁻¹)_ii (with the other locked joints held), is recorded in a :class:`StrokeEvent`.
While the stop's force pushes the joint into the stop, the joint stays locked (q̇_i = q̈_i = 0)
and the reduced dynamics of the free joints r, D_rr q̈_r = τ_r − b_r, are integrated; it is
released when the stop would have to pull. Several joints may be locked at once (each pushing
into its stop: the locked set is the largest one whose every stop pushes, found by dropping the
joint that pulls hardest).

A stiff motion (e.g. PD damping on a light link 3, eigenvalue ≈ −K_d / d33) holds an explicit
method's steps down by stability, not accuracy: the implicit ``STIFF_METHOD`` (LSODA) then takes
over, at the start when the Jacobian of the right-hand side says so (a decay faster than
``STIFF_DECAY``), or on the way when the explicit method stalls (``STALL_STEPS``).
``LiveSimulator.advance`` also takes a wall-clock budget, so that a motion too fast to integrate
in time slows the display down instead of freezing it.

scipy is imported only when a solver is built, so ``import rpr_core`` stays free of scipy.
"""

from __future__ import annotations

import contextlib
import functools
import math
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

from rpr_core import _generated
from rpr_core._validate import vector
from rpr_core.arm import Arm
from rpr_core.controllers import Controller, _joints
from rpr_core.dynamics import energy, forward_dynamics
from rpr_core.params import RPRParams
from rpr_core.trajectory import SimulationResult, StrokeEvent

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_METHOD",
    "DEFAULT_RTOL",
    "DEFAULT_SAMPLE_RATE",
    "STIFF_DECAY",
    "STIFF_METHOD",
    "LiveSimulator",
    "SimulationError",
    "simulate",
]

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-10
DEFAULT_METHOD = "DOP853"
DEFAULT_SAMPLE_RATE = 100.0  # [Hz]

# An impact is detected when q_i passes a limit by more than this [m]. The slack keeps a joint
# that has just left a stop (q_i == limit, q̇_i == 0) from re-triggering the same stop on
# round-off.
_STOP_SLACK = 1e-12
_MAX_STEPS_SIMULATE = 2_000_000
_RELEASE_PROBES = 4  # points per locked step at which the stops' forces are checked
# A joint resting on a stop is let go by another joint's impact only if it leaves faster than
# this [m/s or rad/s] (its rebound would rise v²/2a ~ 5e-11 m at a = 1 m/s²): slower, it stays
# locked, which ends the Zeno sequence of impacts of two coupled joints on their stops.
_ZENO_SPEED = 1e-5
_MAX_STEPS_ADVANCE = 50_000
# The implicit method that takes over when the explicit one stalls on a stiff motion: LSODA
# (Adams while the motion is not stiff, BDF while it is). A stall is STALL_STEPS explicit steps
# covering less than STALL_SPAN of simulated time (mean step < 20 µs, i.e. >= 600 000 right-hand
# sides per simulated second): the step is then held down by stability, not accuracy, e.g. PD
# damping K_d on a light link 3 (eigenvalue ≈ −K_d / d33). A fast oscillation (a high K_p) is
# resolved by the explicit method at a mean step well above that.
STIFF_METHOD = "LSODA"
STALL_STEPS = 500
STALL_SPAN = 0.01  # [s]
# Each explicit solver also starts with a look at the Jacobian of the right-hand side (finite
# differences, 8 evaluations): with spectral radius ρ its steps are stable up to about
# _STABLE / ρ. Stiffer than a stall from the start: the implicit method starts at once. Stiff
# enough that scipy's first guess could be unstable (ρ > _RHO_FIRST_STEP): the first step is
# capped at _STABLE / ρ. Otherwise an unstable first step can blow the trial state up to
# 1e100 and stop the simulation with a non-finite acceleration.
_STABLE = 3.0
_RHO_FIRST_STEP = 1e3  # [1/s]
# A mode that decays faster than STIFF_DECAY (−Re λ of the Jacobian) holds an explicit method's
# steps below ~_STABLE / STIFF_DECAY = 0.3 ms (> 40 000 right-hand sides per simulated second,
# more than a display frame can spend): the implicit method starts at once. A fast oscillation
# (λ ≈ ±iω, a high K_p) decays slowly and stays with the explicit method, which resolves it. E.g.
# PD damping K_d on a light wrist (the SCARA preset's d44 ≈ 1.3e-4 kg·m²: −K_d / d44 ≈ −6e4 /s
# at K_d = 8).
STIFF_DECAY = 1e4  # [1/s]

TorqueSource = Union[None, Controller, Callable[..., Any], Any]
Vec = tuple[float, ...]
Full = tuple[float, ...]  # the full state (q, q̇, W), 2n + 1 floats
Stop = tuple[int, bool, float]  # (joint index, True for the upper limit, the limit's position)
_MassBias = tuple[Sequence[Sequence[float]], Sequence[float]]  # D(q) as rows, b = C q̇ + g
# The generated kernels, untyped: they run over floats.
_k: Any = _generated


class SimulationError(RuntimeError):
    """The integration could not continue; the message names the cause."""


# --------------------------------------------------------------------------------------------
# Argument checks
# --------------------------------------------------------------------------------------------


def _positive(name: str, x: Any, *, allow_zero: bool = False) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number (got {x!r})")
    v = float(x)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        rule = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {rule} (got {x!r})")
    return v


def _start(q0: Any, qd0: Any, params: Any, rtol: Any, atol: Any
           ) -> tuple[Vec, Vec, _Plant, float, float]:
    """The checked initial state, arm and tolerances of a simulation."""
    plant = _Plant(params)
    q0_, qd0_ = vector("q0", q0, plant.n), vector("qd0", qd0, plant.n)
    _check_stroke("q0", q0_, plant)
    return q0_, qd0_, plant, _positive("rtol", rtol), _positive("atol", atol)


def _check_stroke(name: str, q: Vec, plant: _Plant) -> None:
    """Every joint with end stops within them: a ValueError naming ``name[i]`` otherwise."""
    for i in plant.stops:
        lo, hi = plant.limits[i]  # type: ignore[misc]
        if lo <= q[i] <= hi:
            continue
        if plant.params is not None:
            raise ValueError(f"{name}[1] (q2 = {q[1]!r}) must lie within the stroke "
                             f"[q2_min, q2_max] = [{lo!r}, {hi!r}]")
        raise ValueError(f"{name}[{i}] (q{i + 1} = {q[i]!r}) must lie within the limits "
                         f"[{lo!r}, {hi!r}] of joint {i + 1}")


def _solver_class(method: Any) -> Any:
    import scipy.integrate as si
    if isinstance(method, str):
        cls = getattr(si, method, None)
    else:
        cls = method
    if not (isinstance(cls, type) and issubclass(cls, si.OdeSolver) and cls is not si.OdeSolver):
        raise ValueError(f"method must name a scipy.integrate OdeSolver such as 'DOP853', "
                         f"'RK45' or 'Radau' (got {method!r})")
    return cls


def _describe(torque: Any) -> str:
    return type(torque).__name__ if isinstance(torque, Controller) else repr(torque)


# --------------------------------------------------------------------------------------------
# The arm: D, b = C q̇ + g and energies, on the RPR's kernels or an Arm's methods
# --------------------------------------------------------------------------------------------


def _stop_name(i: int, upper: bool) -> str:
    """The name of joint i's stop, as in :class:`StrokeEvent`: ``"q2_max"`` for the RPR's."""
    return f"q{i + 1}_{'max' if upper else 'min'}"


class _Plant:
    """The arm a simulation runs: its joints, end stops, D(q), b = C q̇ + g and energies.

    The seed's RPR (an RPRParams, or an Arm built by ``Arm.from_rpr``) runs on the generated
    kernels; any other Arm on ``Arm.mass_and_bias``, ``energy`` and ``forward_dynamics``.
    """

    def __init__(self, given: Any) -> None:
        params: Optional[RPRParams]
        arm: Optional[Arm]
        if isinstance(given, RPRParams):
            params, arm = given, None
        elif isinstance(given, Arm):
            params, arm = given.rpr, given
        else:
            raise ValueError(f"params must be an Arm or an RPRParams, got {type(given).__name__}")
        self.given = given
        self.params: Optional[RPRParams] = params
        self._arm = arm
        if params is not None:
            self.n = 3
            self.limits: tuple[Optional[tuple[float, float]], ...] = (
                None, (params.q2_min, params.q2_max), None)
        else:
            self.n = int(given.n)
            self.limits = tuple(None if lim is None or kind != "P" else
                                (float(lim[0]), float(lim[1]))
                                for kind, lim in zip(given.types, given.limits or ()))
        self.stops = tuple(i for i, lim in enumerate(self.limits) if lim is not None)
        self.mass_bias = self._mass_bias_rpr() if params is not None else self._mass_bias_arm
        self.flat = self._flat_rpr() if params is not None else self._flat_arm
        n = self.n
        # Where D_ab and b_a lie in what ``flat`` returns: the RPR kernel's (d11, d12, d13, d22,
        # d23, d33, h1, h2, h3), or an Arm's D (row by row) then b.
        self.d_at = (((0, 1, 2), (1, 3, 4), (2, 4, 5)) if params is not None else
                     tuple(tuple(a * n + c for c in range(n)) for a in range(n)))
        self.b_at = tuple(range(6, 9)) if params is not None else tuple(range(n * n, n * n + n))

    @property
    def arm(self) -> Arm:
        """The Arm (built from the RPRParams when given those)."""
        if self._arm is None:
            self._arm = Arm.from_rpr(self.params)
        return self._arm

    def stop(self, i: int, upper: bool) -> float:
        """Position of joint i's lower or upper stop."""
        return self.limits[i][1 if upper else 0]  # type: ignore[index]

    def _mass_bias_rpr(self) -> Callable[[Sequence[float], Sequence[float]], _MassBias]:
        """``mass_bias`` of the RPR: the generated kernel ``mass_bias`` (D of eqs. (5)-(10),
        h = C q̇ + g of eqs. (12)-(24))."""
        kernel = _k.mass_bias
        k = self.params.kernel_constants  # type: ignore[union-attr]

        def mass_bias(q: Sequence[float], v: Sequence[float]) -> _MassBias:
            d11, d12, d13, d22, d23, d33, h1, h2, h3 = kernel(q[0], q[1], q[2], v[0], v[1],
                                                              v[2], k)
            return ((d11, d12, d13), (d12, d22, d23), (d13, d23, d33)), (h1, h2, h3)

        return mass_bias

    def _flat_rpr(self) -> Callable[..., Sequence[float]]:
        """``flat(*q, *q̇)``: the kernel's (d11, d12, d13, d22, d23, d33, h1, h2, h3)."""
        return functools.partial(_k.mass_bias, k=self.params.kernel_constants)  # type: ignore[union-attr]

    def _flat_arm(self, *x: float) -> Sequence[float]:
        """``flat(*q, *q̇)``: an Arm's D (row by row), then b."""
        n = self.n
        D, b = self.arm.mass_and_bias(np.array(x[:n]), np.array(x[n:]))
        return D.ravel().tolist() + b.tolist()

    def _mass_bias_arm(self, q: Sequence[float], v: Sequence[float]) -> _MassBias:
        """D(q) (rows) and b = C(q, q̇) q̇ + g(q) of seed eq. (25) by ``Arm.mass_and_bias``."""
        D, b = self.arm.mass_and_bias(np.array(q, dtype=float), np.array(v, dtype=float))
        return D.tolist(), b.tolist()

    def energy(self, q: Any, qd: Any) -> tuple[Any, Any]:
        """(T, V) at one state or a batch."""
        if self.params is not None:
            return energy(q, qd, self.params)
        return self.arm.energy(q, qd)

    def forward(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ of eq. (25) over a batch of states (N, n): the RPR's batched kernel; for another
        arm state by state, by the solve the integrator uses (``_solve`` of D q̈ = τ − b)."""
        if self.params is not None:
            return np.asarray(forward_dynamics(q, qd, tau, self.params))
        idx = tuple(range(self.n))
        out = np.empty(q.shape)
        for k, (qk, vk, tk) in enumerate(zip(q.tolist(), qd.tolist(), tau.tolist())):
            D, b = self.mass_bias(qk, vk)
            out[k] = _solve(D, [ti - bi for ti, bi in zip(tk, b)], idx)
        return out


def _solve(D: Sequence[Sequence[float]], r: Sequence[float], idx: Sequence[int]) -> list[float]:
    """x solving D_ss x = r, s = ``idx`` (D symmetric positive definite): the reduced system
    D_rr q̈_r = τ_r − b_r of the free joints r (or all of them in free motion).

    Cramer's rule up to 2×2 (for the RPR on its stop, today's 2×2 of rows 1 and 3), LDLᵀ
    (Golub & Van Loan, *Matrix Computations*, sec. 4.1) above. A zero pivot raises
    ``ZeroDivisionError`` (a SimulationError by ``_singular_as_error``), a negative one a
    SimulationError.
    """
    m = len(idx)
    if m == 2:
        i, j = idx
        a, b, c = D[i][i], D[i][j], D[j][j]
        det = a * c - b * b
        return [(c * r[0] - b * r[1]) / det, (a * r[1] - b * r[0]) / det]
    if m == 3:
        return _ldlt3(D, r, idx)
    if m == 1:
        return [r[0] / D[idx[0]][idx[0]]]
    if m == 0:
        return []
    A = [[D[i][j] for j in idx] for i in idx]
    d = [0.0] * m
    for j in range(m):  # A becomes L (unit lower, below the diagonal) and d
        Aj = A[j]
        s = Aj[j]
        for k in range(j):
            s -= Aj[k] * Aj[k] * d[k]
        d[j] = _pivot(s)
        for i in range(j + 1, m):
            Ai, u = A[i], A[i][j]
            for k in range(j):
                u -= Ai[k] * Aj[k] * d[k]
            Ai[j] = u / s
    x = list(r)
    for i in range(m):
        for k in range(i):
            x[i] -= A[i][k] * x[k]
    for i in range(m - 1, -1, -1):
        x[i] /= d[i]
        for k in range(i + 1, m):
            x[i] -= A[k][i] * x[k]
    return x


def _ldlt3(D: Sequence[Sequence[float]], r: Sequence[float], idx: Sequence[int]
           ) -> list[float]:
    """:func:`_solve` of a 3×3, the LDLᵀ written out."""
    i, j, k = idx
    Di, Dj = D[i], D[j]
    a, b, c, d, e, f = Di[i], Di[j], Di[k], Dj[j], Dj[k], D[k][k]
    d1 = _pivot(a)
    l21, l31 = b / d1, c / d1
    d2 = _pivot(d - l21 * b)
    l32 = (e - l31 * b) / d2
    d3 = _pivot(f - l31 * c - l32 * l32 * d2)
    z2 = r[1] - l21 * r[0]
    x3 = (r[2] - l31 * r[0] - l32 * z2) / d3
    x2 = z2 / d2 - l32 * x3
    return [r[0] / d1 - l21 * x2 - l31 * x3, x2, x3]


def _pivot(s: float) -> float:
    """A pivot of an LDLᵀ of D, checked: > 0 (D positive definite)."""
    if not s > 0.0:
        if s == 0.0:
            raise ZeroDivisionError("zero pivot in the LDLᵀ of D")
        raise SimulationError(f"D(q) is not positive definite (a pivot of {s!r}): it is "
                              f"singular to round-off, or the state diverged")
    return s


class _Layout:
    """Which joints rest on a stop, and how the solver's state y maps to the full state.

    Free motion: y = (q, q̇, W), 2n + 1 values. With the joints l locked at their stops L_l
    (q̇_l = q̈_l = 0) and the others r free: y = (q_r, q̇_r, W, J_l), J_l = ∫λ_l dt the stops'
    impulses (integrated so that the step size also resolves how fast the stops' forces change).
    """

    def __init__(self, n: int, locked: tuple[Stop, ...]) -> None:
        self.n = n
        self.locked = locked
        self.lock_idx = tuple(i for i, _, _ in locked)
        self.free = tuple(i for i in range(n) if i not in self.lock_idx)
        self.m = len(self.free)
        self.names = tuple(_stop_name(i, upper) for i, upper, _ in locked)
        self.watch: tuple[tuple[int, int, int, tuple[float, float]], ...] = ()

    def qv(self, s: list[float]) -> tuple[Vec, Vec]:
        """(q, q̇), n floats each, from the solver's state values ``s``."""
        m = self.m
        q, v = s[:m], s[m:2 * m]
        for i, _, L in self.locked:  # by joint: each goes in at its own index
            q.insert(i, L)
            v.insert(i, 0.0)
        return tuple(q), tuple(v)

    def clamp(self, full: Full) -> tuple[Vec, Vec]:
        """(q, q̇) of a full state with the locked joints on their stops, at rest."""
        n = self.n
        q, v = list(full[:n]), list(full[n:2 * n])
        for i, _, L in self.locked:
            q[i], v[i] = L, 0.0
        return tuple(q), tuple(v)

    def full(self, y: Any) -> Full:
        """The full state (q, q̇, W) of a solver state y."""
        s = y.tolist()
        if not self.locked:
            return tuple(s)
        q, v = self.qv(s)
        return (*q, *v, s[2 * self.m])

    def y0(self, full: Full) -> np.ndarray:
        """The solver's initial state for a full state (the locked joints' q, q̇ dropped)."""
        if not self.locked:
            return np.array(full, dtype=float)
        n = self.n
        return np.array([full[i] for i in self.free] + [full[n + i] for i in self.free]
                        + [full[2 * n]] + [0.0] * len(self.locked))

    def scatter(self, y: np.ndarray) -> np.ndarray:
        """Full states (N, 2n + 1) of solver states y (N, size)."""
        if not self.locked:
            return y
        N, m = y.shape[0], self.m
        q, v = [y[:, k] for k in range(m)], [y[:, m + k] for k in range(m)]
        for i, _, L in self.locked:  # by joint: each goes in at its own index
            q.insert(i, np.full(N, L))
            v.insert(i, np.zeros(N))
        return np.column_stack(q + v + [y[:, 2 * m]])


def _torque_call(torque: TorqueSource, plant: _Plant) -> Optional[Callable[..., Any]]:
    """The raw call ``f(t, q, qd)`` of a torque source (None for none, or a zero constant)."""
    if torque is None:
        return None
    given = plant.given
    if isinstance(torque, Controller):
        _check_controller(torque, plant.n)
        if type(torque).__call__ is Controller.__call__:
            law = torque._law  # the float fast path

            def call(t: float, q: Vec, qd: Vec) -> Any:
                return law(t, q, qd, given)
        else:
            def call(t: float, q: Vec, qd: Vec) -> Any:
                return torque(t, np.array(q), np.array(qd), given)
        return call
    if callable(torque):
        def plain(t: float, q: Vec, qd: Vec) -> Any:
            return torque(t, np.array(q), np.array(qd))
        return plain
    const = vector("torque", torque, plant.n)
    if not any(const):
        return None
    return lambda t, q, qd: const


def _check_controller(torque: Controller, n: int) -> None:
    if torque.n is not None and torque.n != n:
        raise ValueError(f"torque: {type(torque).__name__} is for {torque.n} joints, the arm "
                         f"has {n}")
    for model in torque.models():
        if _joints(model) != n:
            raise ValueError(f"torque: the model of {type(torque).__name__} has "
                             f"{_joints(model)} joints, the arm {n}")


def _checked(call: Callable[..., Any], name: str, n: int) -> Callable[..., Vec]:
    """``call`` with its output checked: n finite numbers, a SimulationError naming the source
    otherwise."""
    def checked(t: float, q: Vec, qd: Vec) -> Vec:
        out = call(t, q, qd)
        if type(out) is tuple and len(out) == n:
            v = out
        elif type(out) is np.ndarray and out.shape == (n,):
            v = tuple(out.tolist())
        else:
            try:
                a = np.asarray(out, dtype=float)
            except (TypeError, ValueError):
                raise SimulationError(
                    f"torque source {name} returned {out!r} at t = {t:.9g} s, "
                    f"not {n} numbers") from None
            if a.shape != (n,):
                raise SimulationError(
                    f"torque source {name} returned shape {a.shape} at t = {t:.9g} s, "
                    f"expected ({n},)")
            v = tuple(a.tolist())
        s = sum(v)
        if s - s != 0.0 and not all(map(math.isfinite, v)):
            raise SimulationError(
                f"torque source {name} returned a non-finite torque {list(v)!r} at "
                f"t = {t:.9g} s (q = {list(q)!r}, qd = {list(qd)!r})")
        return v

    return checked


def _non_finite(t: float, q: Sequence[float]) -> None:
    raise SimulationError(f"non-finite joint acceleration at t = {t:.9g} s (q = {list(q)!r})")


def _check_accel(a: Sequence[float], t: float, q: Sequence[float]) -> None:
    s = sum(a)
    if s - s != 0.0:
        raise SimulationError(
            f"non-finite joint acceleration {list(a)!r} at t = {t:.9g} s "
            f"(q = {list(q)!r}): the state diverged or D(q) is singular")


class _Model:
    """Equations of motion for one arm and one torque source, in plain floats."""

    def __init__(self, plant: _Plant, torque: TorqueSource) -> None:
        self.plant = plant
        self.n = n = plant.n
        # The slack beyond each stop, at least a few ulps of the limit itself.
        self.slack = {i: (max(_STOP_SLACK, 8 * np.spacing(abs(plant.stop(i, False)))),
                          max(_STOP_SLACK, 8 * np.spacing(abs(plant.stop(i, True)))))
                      for i in plant.stops}
        self.torque = torque
        call = _torque_call(torque, plant)
        self.tau_fn = None if call is None else _checked(call, _describe(torque), n)
        self.zero: Vec = (0.0,) * n
        self.free = self._watching(_Layout(n, ()))
        self._layouts: dict[tuple[Stop, ...], _Layout] = {(): self.free}
        self._accel: dict[_Layout, Callable[[float, Vec, Vec],
                                            tuple[list[float], list[float], Vec]]] = {}
        self.rhs_free = (self._build_rhs_rpr() if plant.params is not None
                         else self._build_rhs_arm())

    def layout(self, locked: Sequence[Stop]) -> _Layout:
        key = tuple(sorted(locked))
        lay = self._layouts.get(key)
        if lay is None:
            lay = self._layouts[key] = self._watching(_Layout(self.n, key))
        return lay

    def _watching(self, lay: _Layout) -> _Layout:
        """``lay`` with its ``watch``: per free joint with stops, (joint, column of its q and of
        its q̇ in the solver's state, the positions past its stops that make an impact)."""
        plant = self.plant
        lay.watch = tuple((i, k, lay.m + k, (plant.stop(i, False) - self.slack[i][0],
                                             plant.stop(i, True) + self.slack[i][1]))
                          for k, i in enumerate(lay.free) if i in self.slack)
        return lay

    def tau(self, t: float, q: Vec, qd: Vec) -> Vec:
        f = self.tau_fn
        return self.zero if f is None else f(t, q, qd)

    # -- free motion: y = (q, q̇, W) ----------------------------------------------------------
    def free_accel(self, t: float, full: Full) -> tuple[Vec, Vec]:
        """q̈ from seed eq. (25), D q̈ = τ − C q̇ − g, and the τ used (a readout)."""
        n = self.n
        tau = self.tau(t, tuple(full[:n]), tuple(full[n:2 * n]))
        out = self.rhs_free(t, np.array(full[:2 * n] + (0.0,))).tolist()
        return tuple(out[n:2 * n]), tau

    def _build_rhs_rpr(self) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (q, q̇, W) = (q̇, q̈, q̇ᵀτ) of the RPR, q̈ solving eq. (25) D q̈ = τ − C q̇ − g by
        the generated LDLᵀ kernel (``forward_dynamics``). The solver's hot path: one closure
        over plain floats."""
        accel = _k.forward_dynamics
        k = self.plant.params.kernel_constants  # type: ignore[union-attr]
        f = self.tau_fn
        array = np.array

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            q1, q2, q3, v1, v2, v3, _ = y.tolist()
            if f is None:
                t1 = t2 = t3 = 0.0
            else:
                t1, t2, t3 = f(t, (q1, q2, q3), (v1, v2, v3))
            qdd = accel(q1, q2, q3, v1, v2, v3, t1, t2, t3, k)
            if qdd is None:  # a pivot of D that is not positive (or not a number)
                raise SimulationError(
                    f"D(q) is not positive definite at t = {t:.9g} s (q = {[q1, q2, q3]!r}): "
                    f"it is singular to round-off, or the state diverged")
            a1, a2, a3 = qdd
            s = a1 + a2 + a3
            if s - s != 0.0:
                _check_accel(qdd, t, (q1, q2, q3))
            return array((v1, v2, v3, a1, a2, a3, v1 * t1 + v2 * t2 + v3 * t3))

        return rhs

    def _build_rhs_arm(self) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (q, q̇, W) = (q̇, q̈, q̇ᵀτ) of an Arm, q̈ solving D q̈ = τ − b with D and b from
        ``Arm.mass_and_bias``."""
        n = self.n
        idx = tuple(range(n))
        mass_bias = self.plant.mass_bias
        tau_of = self.tau
        array = np.array

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            s = y.tolist()
            q, v = s[:n], s[n:2 * n]
            tau = tau_of(t, tuple(q), tuple(v))
            D, b = mass_bias(q, v)
            a = _solve(D, [ti - bi for ti, bi in zip(tau, b)], idx)
            _check_accel(a, t, q)
            return array(v + a + [sum(vi * ti for vi, ti in zip(v, tau))])

        return rhs

    # -- joints locked on stops: y = (q_r, q̇_r, W, J_l) ----------------------------------------
    def locked_accel(self, t: float, q: Vec, v: Vec, lay: _Layout
                     ) -> tuple[list[float], list[float], Vec]:
        """(q̈_r, λ_l, τ): the free joints' rows of eq. (25) with q̇_l = q̈_l = 0 solved,
        D_rr q̈_r = τ_r − b_r, and the stops' forces λ_l = (D q̈ + b − τ)_l [N or N·m]."""
        fn = self._accel.get(lay)
        if fn is None:
            fn = self._accel[lay] = self._build_locked_accel(lay)
        return fn(t, q, v)

    def _build_locked_accel(self, lay: _Layout
                            ) -> Callable[[float, Vec, Vec], tuple[list[float], list[float], Vec]]:
        """:meth:`locked_accel` for one set of locked joints, as a closure over floats (two free
        joints and one locked, the RPR's case, written out: the same numbers, less overhead)."""
        free, lock = lay.free, lay.lock_idx
        mass_bias, tau_of = self.plant.mass_bias, self.tau
        if lay.m == 2 and len(lock) == 1:
            (i, j), (l,) = free, lock
            flat, d, bb = self.plant.flat, self.plant.d_at, self.plant.b_at
            ii, ij, jj, li, lj = d[i][i], d[i][j], d[j][j], d[l][i], d[l][j]
            bi, bj, bl = bb[i], bb[j], bb[l]

            f, zero = self.tau_fn, self.zero

            def accel2(t: float, q: Vec, v: Vec) -> tuple[list[float], list[float], Vec]:
                tau = zero if f is None else f(t, q, v)
                x = flat(*q, *v)
                A, B, C = x[ii], x[ij], x[jj]
                r1, r2 = tau[i] - x[bi], tau[j] - x[bj]
                det = A * C - B * B
                a1, a2 = (C * r1 - B * r2) / det, (A * r2 - B * r1) / det
                if (a1 + a2) - (a1 + a2) != 0.0:
                    _non_finite(t, q)
                return [a1, a2], [x[li] * a1 + x[lj] * a2 + x[bl] - tau[l]], tau

            return accel2

        def accel(t: float, q: Vec, v: Vec) -> tuple[list[float], list[float], Vec]:
            tau = tau_of(t, q, v)
            D, b = mass_bias(q, v)
            a = _solve(D, [tau[i] - b[i] for i in free], free)
            if (sum(a) - sum(a)) != 0.0:
                _non_finite(t, q)
            lam = []
            for i in lock:
                row, s = D[i], 0.0
                for k, j in enumerate(free):
                    s += row[j] * a[k]
                lam.append(s + b[i] - tau[i])
            return a, lam, tau

        return accel

    def rhs_locked(self, lay: _Layout) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (q_r, q̇_r, W, J_l) on the stops of ``lay``, by :meth:`locked_accel`."""
        if lay.m == 2 and len(lay.locked) == 1:
            return self._rhs_locked2(lay)
        accel = self._accel.get(lay)
        if accel is None:
            accel = self._accel[lay] = self._build_locked_accel(lay)
        free, m = lay.free, lay.m
        qv = lay.qv
        array = np.array

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            s = y.tolist()
            q, v = qv(s)
            a, lam, tau = accel(t, q, v)
            vr = s[m:2 * m]
            return array(vr + a + [sum(vr[k] * tau[i] for k, i in enumerate(free))] + lam)

        return rhs

    def _rhs_locked2(self, lay: _Layout) -> Callable[[float, np.ndarray], np.ndarray]:
        """:meth:`rhs_locked` for two free joints i, j and one locked l (the RPR on its stop:
        rows 1 and 3 of eq. (25) with q̇2 = q̈2 = 0) written out, D and b read straight from the
        flat output of the mass-and-bias kernel: the general path's numbers, less overhead on
        the solver's hot path."""
        (i, j), ((l, _, L),) = lay.free, lay.locked
        f, zero, flat = self.tau_fn, self.zero, self.plant.flat
        d, bb = self.plant.d_at, self.plant.b_at
        ii, ij, jj, li, lj = d[i][i], d[i][j], d[j][j], d[l][i], d[l][j]
        bi, bj, bl = bb[i], bb[j], bb[l]
        array = np.array

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            s = y.tolist()
            q, v = s[:2], s[2:4]
            q.insert(l, L)
            v.insert(l, 0.0)
            vi, vj = v[i], v[j]
            tau = zero if f is None else f(t, tuple(q), tuple(v))
            x = flat(*q, *v)
            A, B, C = x[ii], x[ij], x[jj]
            r1, r2 = tau[i] - x[bi], tau[j] - x[bj]
            det = A * C - B * B
            a1, a2 = (C * r1 - B * r2) / det, (A * r2 - B * r1) / det
            if (a1 + a2) - (a1 + a2) != 0.0:
                _non_finite(t, q)
            lam = x[li] * a1 + x[lj] * a2 + x[bl] - tau[l]
            return array((vi, vj, a1, a2, vi * tau[i] + vj * tau[j], lam))

        return rhs

    def holds(self, t: float, full: Full, lay: _Layout) -> list[float]:
        """Per locked joint: >= 0 while its stop has to push to keep q̈_l = 0 (it stays locked)."""
        q, v = lay.clamp(full)
        lam = self.locked_accel(t, q, v, lay)[1]
        return [-x if upper else x for x, (_, upper, _) in zip(lam, lay.locked)]

    def pull(self, t: float, y: np.ndarray, lay: _Layout) -> float:
        """−min(:meth:`holds`) at the solver state y of the locked motion ``lay``: > 0 once a
        stop would have to pull."""
        q, v = lay.qv(y.tolist())
        lam = self.locked_accel(t, q, v, lay)[1]
        if len(lam) == 1:
            return lam[0] if lay.locked[0][1] else -lam[0]
        return max(x if upper else -x for x, (_, upper, _) in zip(lam, lay.locked))

    def at_stop(self, full: Full, leaving: Sequence[tuple[int, bool]] = ()) -> list[Stop]:
        """The joints resting on a stop (q_i at the limit, q̇_i = 0), but those ``leaving``."""
        n, out = self.n, []
        for i in self.plant.stops:
            for upper in (True, False):
                L = self.plant.stop(i, upper)
                if full[i] == L and full[n + i] == 0.0 and (i, upper) not in leaving:
                    out.append((i, upper, L))
        return out

    def settle(self, t: float, full: Full, cands: Sequence[Stop]) -> _Layout:
        """The locked set among ``cands``: all of them while every stop pushes; else the joint
        whose stop pulls hardest is dropped, and so on."""
        cands = list(cands)
        while cands:
            lay = self.layout(cands)
            margins = self.holds(t, full, lay)
            worst = min(range(len(margins)), key=margins.__getitem__)
            if margins[worst] >= 0.0:
                return lay
            cands.remove(lay.locked[worst])
        return self.free

    def impact(self, t: float, full: Full, j: int, upper: bool, held: Sequence[Stop]
               ) -> tuple[Full, StrokeEvent]:
        """Inelastic impact of joint j on a stop while the joints ``held`` rest on theirs.

        The stops' impulses act on the locked joints only, so the momenta p_r = (D q̇)_r of the
        free joints r are kept (eqs. (5)-(10)): q̇_r⁺ = D_rr⁻¹ p_r, q̇_j⁺ = 0. A held joint whose
        stop would have to pull to keep it at rest is let go (it keeps its momentum too), unless
        it would leave slower than ``_ZENO_SPEED``: that ends the Zeno sequence of ever smaller
        impacts two coupled joints on their stops run into (Brogliato, *Nonsmooth Mechanics*,
        3rd ed., 2016, sec. 7.1). The energy lost is ½ S_jj q̇_j², S_jj = D_jj − D_jr D_rr⁻¹ D_rj
        the Schur complement over the free joints r.
        """
        n = self.n
        q = list(full[:n])
        q[j] = self.plant.stop(j, upper)
        v = list(full[n:2 * n])
        D = self.plant.mass_bias(q, self.zero)[0]
        held = list(held)
        after, free = _project(D, v, held, j)
        while True:
            pulls = [h for h in held if _pulls(D, h, after, v)]
            if not pulls:
                break
            rest = [h for h in held if h not in pulls]
            trial, trial_free = _project(D, v, rest, j)
            if max(abs(trial[i]) for i, _, _ in pulls) < _ZENO_SPEED:
                break
            held, after, free = rest, trial, trial_free
        b = _solve(D, [D[i][j] for i in free], free)
        schur = D[j][j]
        for k, i in enumerate(free):
            schur -= D[j][i] * b[k]  # = 1 / (D⁻¹)_jj with the held joints held, > 0
        lost = 0.5 * schur * v[j] * v[j]
        ev = StrokeEvent(t, _stop_name(j, upper), lost, tuple(q), tuple(v), tuple(after),
                         joint=j)
        return (*q, *after, full[2 * n]), ev


def _project(D: Sequence[Sequence[float]], v: list[float], held: Sequence[Stop], j: int
             ) -> tuple[list[float], tuple[int, ...]]:
    """Velocities after an inelastic impact locking joint j and the ``held`` ones: the free
    joints r keep their momenta, q̇_r⁺ = D_rr⁻¹ (D q̇⁻)_r. Returns (q̇⁺, r)."""
    n = len(v)
    lock = {i for i, _, _ in held} | {j}
    free = tuple(i for i in range(n) if i not in lock)
    p = [sum(D[i][k] * v[k] for k in range(n)) for i in free]
    after = [0.0] * n
    for k, w in zip(free, _solve(D, p, free)):
        after[k] = w
    return after, free


def _pulls(D: Sequence[Sequence[float]], h: Stop, after: list[float], before: list[float]
           ) -> bool:
    """True if the impulse that holds joint h at rest, (D (q̇⁺ − q̇⁻))_h, pulls it off its stop."""
    i, upper, _ = h
    P = sum(D[i][k] * (after[k] - before[k]) for k in range(len(after)))
    return P > 0.0 if upper else P < 0.0


# --------------------------------------------------------------------------------------------
# The stepping core
# --------------------------------------------------------------------------------------------


def _crossing(f: Callable[[float], float], a: float, fa: float, b: float, fb: float) -> float:
    """Time just after the first sign change of f in [a, b], given fa <= 0 < fb.

    Illinois false position, each probe kept a little inside the bracket so that both ends
    close in; returns the right end b (f(b) > 0) once b − a is at round-off level.
    """
    xtol = 4e-15 * max(1.0, abs(a), abs(b))
    side = 0
    for it in range(200):
        w = b - a
        if w <= xtol:
            break
        if it >= 60:
            c = a + 0.5 * w
        else:
            c = (a * fb - b * fa) / (fb - fa) if fb != fa else a + 0.5 * w
            c = min(max(c, a + 0.25 * xtol), b - 0.25 * xtol)
        fc = f(c)
        if fc > 0.0:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
    return float(b)



@dataclass
class _Segment:
    t_a: float
    t_b: float
    mode: _Layout            # the joints locked on stops (none: free motion)
    y_a: np.ndarray
    y_b: np.ndarray
    interp: Any              # dense output over [t_a, t_b], or None
    lost: float              # energy dissipated at stops before t_a [J]


# What a step ran into: (t, "impact", ((joint, upper),)) or (t, "release", the stops let go).
_Hit = tuple[float, str, tuple[tuple[int, bool], ...]]


class _Stepper:
    """Integrates the arm from one state onward; reads states at any time up to its frontier."""

    def __init__(self, model: _Model, t0: float, full: Full, lost: float, *,
                 rtol: float, atol: float, method: Any, options: dict[str, Any],
                 stiff_method: Any = None) -> None:
        import scipy.integrate as si

        self.model = model
        self.rtol = rtol
        self.atol = atol
        self.cls = _solver_class(method)
        self.options = options
        # Only an explicit method whose steps are its own (no max_step) can stall into a switch.
        explicit = issubclass(self.cls, (si.RK23, si.RK45, si.DOP853))
        self.stiff_cls = (_solver_class(stiff_method)
                          if stiff_method is not None and explicit and "max_step" not in options
                          else None)
        self.switched: Optional[float] = None  # when the implicit method took over [s]
        self.events: list[StrokeEvent] = []
        self.segments: list[_Segment] = []
        self.nfev = 0
        self.nsteps = 0
        self._begin(t0, full, lost, ())

    # -- mode changes ---------------------------------------------------------------------
    def _begin(self, t: float, full: Full, lost: float,
               leaving: Sequence[tuple[int, bool]]) -> None:
        """Start a new solver at (t, full), choosing free or locked motion.

        ``leaving`` are the stops just released at t, if any (those joints then move freely).
        """
        m = self.model
        full, lost = self._impacts(t, full, lost, leaving)
        mode = m.settle(t, full, m.at_stop(full, leaving))
        y0 = mode.y0(full)
        fun = m.rhs_locked(mode) if mode.locked else m.rhs_free
        self._count_fev()
        self.fun = fun
        options = self.options
        if self.stiff_cls is not None:
            rho, decay = _jacobian_rates(fun, t, y0)
            if decay > STIFF_DECAY or rho * STALL_SPAN / STALL_STEPS > _STABLE:
                self.cls, self.stiff_cls = self.stiff_cls, None
                self.switched = t
            elif rho > _RHO_FIRST_STEP and "first_step" not in options:
                options = {**options, "first_step": _STABLE / rho}
        self.solver = self.cls(fun, t, y0, np.inf, rtol=self.rtol, atol=self.atol, **options)
        self._window = (t, 0)  # (start, explicit steps since) for the stall test
        self.mode = mode
        self.lost = lost
        self.segments.append(_Segment(t, t, mode, y0, y0, None, lost))

    def _impacts(self, t: float, full: Full, lost: float,
                 leaving: Sequence[tuple[int, bool]]) -> tuple[Full, float]:
        """Impacts of the joints that start on a stop moving outward (q̇_i into the stop)."""
        m = self.model
        n = m.n
        for i in m.plant.stops:
            for upper, out in ((True, 1.0), (False, -1.0)):
                if (i, upper) in leaving or full[i] != m.plant.stop(i, upper):
                    continue
                if full[n + i] * out > 0.0:
                    full, ev = m.impact(t, full, i, upper, m.at_stop(full, leaving))
                    self.events.append(ev)
                    lost += ev.energy_lost
        return full, lost

    def _count_fev(self) -> None:
        s = getattr(self, "solver", None)
        if s is not None:
            self.nfev += s.nfev
            s.nfev = 0

    @property
    def frontier(self) -> float:
        return float(self.solver.t)

    # -- one solver step with event handling ----------------------------------------------
    def _stalled(self) -> bool:
        t0, n = self._window
        if n < STALL_STEPS:
            self._window = (t0, n + 1)
            return False
        self._window = (float(self.solver.t), 1)
        return float(self.solver.t) - t0 < STALL_SPAN

    def _switch(self) -> None:
        """The implicit method takes over from the current state (same mode, same segment)."""
        s = self.solver
        self._count_fev()
        self.cls, self.stiff_cls = self.stiff_cls, None
        self.switched = float(s.t)
        self.solver = self.cls(self.fun, s.t, s.y.copy(), np.inf, rtol=self.rtol,
                               atol=self.atol, **self.options)

    def step(self, target: float) -> None:
        if self.stiff_cls is not None and self._stalled():
            self._switch()
        s = self.solver
        t_old = s.t
        y_old = s.y.copy()
        message = s.step()
        if s.status == "failed":
            raise SimulationError(f"the ODE solver ({self.cls.__name__}) failed at "
                                  f"t = {t_old:.9g} s: {message}")
        self.nsteps += 1
        t_new, y_new = float(s.t), s.y
        mode = self.mode
        interp = s.dense_output() if target < t_new else None
        hit, interp = self._find_impact(mode, t_old, y_old, t_new, y_new, interp)
        if mode.locked:
            end = t_new if hit is None else hit[0]
            release, interp = self._find_release(mode, t_old, end, t_new, y_new, interp)
            hit = release or hit
        if hit is None:
            self.segments.append(_Segment(t_old, t_new, mode, y_old, y_new.copy(), interp,
                                          self.lost))
            return
        t_e, what, stops = hit
        y_e = interp(t_e)
        self.segments.append(_Segment(t_old, t_e, mode, y_old, y_e, interp, self.lost))
        full = mode.full(y_e)
        self._count_fev()
        m = self.model
        if what == "impact":  # q_j clamped on the stop, q̇_j zeroed by the stop's impulse
            (j, upper), = stops
            full, ev = m.impact(t_e, full, j, upper, m.at_stop(full))
            self.events.append(ev)
            self._begin(t_e, full, self.lost + ev.energy_lost, ())
        else:                 # release: move on freely from the stops let go
            self._begin(t_e, full, self.lost, stops)

    def _find_impact(self, mode: _Layout, t_old: float, y_old: np.ndarray, t_new: float,  # noqa: PLR0917
                     y_new: np.ndarray, interp: Any) -> tuple[Optional[_Hit], Any]:
        """The first free joint to pass one of its stops within the step, if any."""
        best: Optional[_Hit] = None
        for i, cq, cv, bounds in mode.watch:
            found, interp = self._crossing_of(cq, cv, bounds, t_old, y_old, t_new, y_new,
                                              interp)
            if found is not None and (best is None or found[0] < best[0]):
                best = (found[0], "impact", ((i, found[1]),))
        return best, interp

    def _crossing_of(self, cq: int, cv: int, bounds: tuple[float, float],  # noqa: PLR0917
                     t_old: float, y_old: np.ndarray, t_new: float, y_new: np.ndarray,
                     interp: Any) -> tuple[Optional[tuple[float, bool]], Any]:
        """When y[cq] (a joint's q, velocity y[cv]) first passes ``bounds`` in the step, and
        whether the upper one."""
        lo, hi = bounds
        end = t_new
        upper: Optional[bool] = None
        vo, vn = y_old[cv], y_new[cv]
        if (vo > 0.0 > vn) or (vo < 0.0 < vn):
            # q turns round inside the step: look at its extremum first, so that an excursion
            # past a stop and back within one step is not missed.
            if interp is None:
                interp = self.solver.dense_output()
            sgn = 1.0 if vo > 0.0 else -1.0
            t_x = _crossing(lambda t: -sgn * interp(t)[cv], t_old, -sgn * vo,
                            t_new, -sgn * vn)
            qx = interp(t_x)[cq]
            if sgn > 0.0 and qx > hi:
                upper, end = True, t_x
            elif sgn < 0.0 and qx < lo:
                upper, end = False, t_x
        if upper is None:
            qn = y_new[cq]
            if qn > hi:
                upper = True
            elif qn < lo:
                upper = False
        if upper is None:
            return None, interp
        if interp is None:
            interp = self.solver.dense_output()
        if upper:
            def g(t: float) -> float:
                return float(interp(t)[cq]) - hi
        else:
            def g(t: float) -> float:
                return lo - float(interp(t)[cq])
        ga, gb = g(t_old), g(end)
        if ga > 0.0:  # cannot happen from a valid state; be safe rather than silent
            return (t_old, upper), interp
        return (_crossing(g, t_old, ga, end, gb), upper), interp

    def _find_release(self, mode: _Layout, t_old: float, t_end: float, t_new: float,  # noqa: PLR0917
                      y_new: np.ndarray, interp: Any) -> tuple[Optional[_Hit], Any]:
        """The first time in [t_old, t_end] at which a locked joint's stop would have to pull."""
        m = self.model
        if interp is None:
            interp = self.solver.dense_output()

        pull = m.pull

        def g(t: float) -> float:  # > 0 once a stop would have to pull
            return pull(t, y_new if t == t_new else interp(t), mode)

        # The stops' forces are looked at inside the step too, so that a short reversal is seen.
        t_a, g_a = t_old, g(t_old)
        t_e: Optional[float] = t_old if g_a > 0.0 else None
        for k in range(1, _RELEASE_PROBES + 1):
            if t_e is not None:
                break
            t_b = t_end if k == _RELEASE_PROBES else t_old + (t_end - t_old) * k / _RELEASE_PROBES
            g_b = g(t_b)
            if g_b > 0.0:
                t_e = _crossing(g, t_a, g_a, t_b, g_b)
            t_a, g_a = t_b, g_b
        if t_e is None:
            return None, interp
        p = [-h for h in m.holds(t_e, mode.full(interp(t_e)), mode)]
        gone = tuple((i, upper) for (i, upper, _), x in zip(mode.locked, p) if x > 0.0)
        return (t_e, "release", gone or ((mode.locked[p.index(max(p))][:2]),)), interp

    # -- reading states -------------------------------------------------------------------
    def advance_to(self, target: float, max_steps: int,
                   stop: Optional[Callable[[], bool]] = None) -> None:
        """Step until the frontier passes ``target``, or until ``stop()`` (asked after each
        step, so at least one step is taken) says to stop early."""
        n = 0
        while self.solver.t < target:
            self.step(target)
            n += 1
            if stop is not None and self.solver.t < target and stop():
                return
            if n > max_steps:
                raise SimulationError(
                    f"more than {max_steps} solver steps before t = {target:.9g} s "
                    f"(stuck at t = {self.solver.t:.9g} s): the motion is too stiff for "
                    f"{self.cls.__name__} at these tolerances; lower the gains, loosen rtol/atol "
                    f"or use method='Radau'")

    def state_at(self, t: float) -> tuple[Full, _Layout, float]:
        """(full state (q, q̇, W), mode, energy dissipated) at time t <= frontier."""
        for seg in reversed(self.segments):
            if seg.t_a <= t <= seg.t_b:
                if t == seg.t_b:
                    y = seg.y_b
                elif t == seg.t_a:
                    y = seg.y_a
                else:
                    y = seg.interp(t)
                return seg.mode.full(y), seg.mode, seg.lost
        raise SimulationError(f"no state stored for t = {t!r}")  # internal error

    def states_at(self, ts: np.ndarray) -> tuple[np.ndarray, list[_Layout], np.ndarray]:
        """Vectorised :meth:`state_at` for sorted times <= frontier: (Y (N, 2n+1), modes, lost)."""
        N = ts.size
        Y = np.empty((N, 2 * self.model.n + 1))
        lost = np.empty(N)
        modes: list[_Layout] = [self.model.free] * N
        todo = np.ones(N, dtype=bool)
        for seg in reversed(self.segments):
            sel = todo & (ts >= seg.t_a) & (ts <= seg.t_b)
            if not sel.any():
                continue
            idx = np.nonzero(sel)[0]
            tt = ts[idx]
            y = np.empty((idx.size, seg.y_a.size))
            at_b = tt == seg.t_b
            at_a = (tt == seg.t_a) & ~at_b
            mid = ~(at_a | at_b)
            y[at_b] = seg.y_b
            y[at_a] = seg.y_a
            if mid.any():
                y[mid] = seg.interp(tt[mid]).T
            Y[idx] = seg.mode.scatter(y)
            if seg.mode.locked:
                for i in idx.tolist():
                    modes[i] = seg.mode
            lost[idx] = seg.lost
            todo &= ~sel
            if not todo.any():
                break
        if todo.any():
            raise SimulationError("internal error: no state stored for some sample times")
        return Y, modes, lost

    def prune(self, t: float) -> None:
        """Forget what lies before t (times are read in increasing order)."""
        segs = self.segments
        k = 0
        while k < len(segs) - 1 and segs[k].t_b < t:
            k += 1
        if k:
            del segs[:k]

    def readout(self, t: float, full: Full, mode: _Layout) -> tuple[Vec, Vec]:
        """(q̈, τ) at a stored state."""
        if not mode.locked:
            return self.model.free_accel(t, full)
        q, v = mode.clamp(full)
        a, _, tau = self.model.locked_accel(t, q, v, mode)
        qdd = [0.0] * self.model.n
        for k, i in enumerate(mode.free):
            qdd[i] = a[k]
        return tuple(qdd), tau

    def total_nfev(self) -> int:
        return self.nfev + int(self.solver.nfev)


@contextlib.contextmanager
def _singular_as_error() -> Iterator[None]:
    """A float division by zero in a solve of eq. (25) (the reduced solve of the free joints,
    ``_solve``) becomes a SimulationError; the RPR's LDLᵀ kernel reports a pivot that is not
    positive itself.

    ``RPRParams`` refuses every arm whose D(q) is singular in the stroke, so this is only a net
    for D(q) singular to round-off (e.g. joint 3 within 1e-17 m of a massless base axis)."""
    try:
        yield
    except ZeroDivisionError as e:
        raise SimulationError(f"D(q) is singular to round-off ({e}): the arm's parameters "
                              f"leave a motion with (almost) no inertia") from None



def _jacobian_rates(fun: Callable[[float, np.ndarray], np.ndarray], t: float,
                    y: np.ndarray) -> tuple[float, float]:
    """(ρ, σ) of the Jacobian ∂f/∂y at (t, y) by forward differences: the spectral radius
    ρ = max |λ| and the fastest decay σ = max(−Re λ, 0); (0, 0) if they cannot be had."""
    try:
        f0 = fun(t, y)
        n = y.size
        J = np.empty((n, n))
        for j in range(n):
            d = 1e-7 * max(1.0, abs(float(y[j])))
            yj = y.copy()
            yj[j] += d
            J[:, j] = (fun(t, yj) - f0) / d
        lam = np.linalg.eigvals(J)
        rho, decay = float(np.abs(lam).max()), float(max(-lam.real.min(), 0.0))
    except (SimulationError, ZeroDivisionError, np.linalg.LinAlgError, ValueError):
        return 0.0, 0.0
    return (rho, decay) if math.isfinite(rho) and math.isfinite(decay) else (0.0, 0.0)


def _options(max_step: float, first_step: Optional[float]) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    if max_step != np.inf:
        opts["max_step"] = _positive("max_step", max_step)
    if first_step is not None:
        opts["first_step"] = _positive("first_step", first_step)
    return opts


def _sample_times(duration: float, sample_rate: float, t_eval: Any) -> np.ndarray:
    if t_eval is not None:
        ts = np.asarray(t_eval, dtype=float)
        if ts.ndim != 1 or ts.size == 0 or not np.isfinite(ts).all():
            raise ValueError("t_eval must be a non-empty 1-D array of finite times")
        if (np.diff(ts) < 0).any() or ts[0] < 0.0 or ts[-1] > duration:
            raise ValueError("t_eval must be sorted and lie within [0, duration]")
        return ts
    rate = _positive("sample_rate", sample_rate)
    n = int(math.floor(duration * rate + 1e-9))
    ts = np.arange(n + 1) / rate
    if duration - ts[-1] > 1e-12 * max(1.0, duration):
        ts = np.append(ts, duration)
    else:
        ts[-1] = duration if n else ts[-1]
    return ts



def _readouts(model: _Model, times: np.ndarray, Y: np.ndarray, modes: list[_Layout]
              ) -> tuple[np.ndarray, np.ndarray]:
    """q̈ and τ at the samples: τ from the torque source, q̈ from eq. (25) (batched)."""
    N, n = times.size, model.n
    tau = np.zeros((N, n))
    if model.tau_fn is not None:
        for k, (t, y) in enumerate(zip(times.tolist(), Y.tolist())):
            tau[k] = model.tau_fn(t, tuple(y[:n]), tuple(y[n:2 * n]))
    qdd = np.empty((N, n))
    locked = np.array([bool(m.locked) for m in modes], dtype=bool)
    free = ~locked
    if free.any():
        qdd[free] = model.plant.forward(Y[free, :n], Y[free, n:2 * n], tau[free])
    rows = Y.tolist()
    for k in np.nonzero(locked)[0].tolist():
        mode = modes[k]
        q, v = mode.clamp(rows[k])
        a, _, _ = model.locked_accel(float(times[k]), q, v, mode)
        row = [0.0] * n
        for i, x in zip(mode.free, a):
            row[i] = x
        qdd[k] = row
    return qdd, tau


def simulate(q0: Any, qd0: Any, duration: float, params: Any, *,
             torque: TorqueSource = None, rtol: float = DEFAULT_RTOL,
             atol: float = DEFAULT_ATOL, method: Any = DEFAULT_METHOD,
             sample_rate: float = DEFAULT_SAMPLE_RATE, t_eval: Any = None,
             max_step: float = np.inf, first_step: Optional[float] = None,
             stiff_method: Any = STIFF_METHOD) -> SimulationResult:
    """Integrate the arm's motion, seed eq. (25), from (q0, q̇0) for ``duration`` seconds.

    Parameters
    ----------
    q0, qd0 : array_like, shape (n,)
        Initial joint positions (the RPR: θ1 [rad], d2 [m], θ3 [rad]) and velocities, within
        every joint's end stops (the RPR: q0[1] in [params.q2_min, params.q2_max]).
    duration : float
        [s], >= 0.
    params : Arm or RPRParams
        The arm (n joints); an RPRParams is the seed's RPR.
    torque : None, array_like (n,), callable or Controller
        ``None``: free motion (τ = 0); a constant (the RPR: τ1 [N·m], f2 [N], τ3 [N·m]); a
        callable ``f(t, q, qd) -> tau``; or a Controller, called ``controller(t, q, qd, params)``.
    rtol, atol : float
        Solver tolerances; the defaults keep free motion's relative energy drift < 1e-8 in 20 s.
    method : str or OdeSolver subclass
        A ``scipy.integrate`` solver: ``"DOP853"`` (default), ``"RK45"``, ``"Radau"``, ...
    sample_rate : float
        Output samples per second [Hz]; samples at k / sample_rate and at ``duration``.
    t_eval : array_like, shape (N,), optional
        Explicit sorted sample times in [0, duration]; overrides ``sample_rate``.
    max_step, first_step : float, optional
        Passed to the solver.
    stiff_method : str or OdeSolver subclass or None
        The implicit method that takes over when an explicit ``method`` stalls on a stiff motion
        (``STIFF_METHOD``, LSODA; see ``STALL_STEPS``; never with ``max_step``); ``None``: never.
        ``info["method"]`` then names it and ``info["switched"]`` says when it took over.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Malformed ``q0``, ``qd0``, ``duration``, ``params``, ``torque``, tolerances, ``method``.
    SimulationError
        A non-finite or mis-shaped torque from the torque source, or a solver failure.

    Examples
    --------
    >>> from rpr_core import RPRParams
    >>> r = simulate([0.0, 0.2, 0.0], [1.0, 0.0, 0.0], 1.0, RPRParams(g=0.0))
    >>> r.q.shape, bool(abs(r.energy_residual).max() < 1e-9)
    ((101, 3), True)
    """
    q0_, qd0_, plant, rtol, atol = _start(q0, qd0, params, rtol, atol)
    duration = _positive("duration", duration, allow_zero=True)
    solver = {"rtol": rtol, "atol": atol, "method": method, "stiff_method": stiff_method,
              "options": _options(max_step, first_step)}
    with _singular_as_error():
        return _simulate(q0_ + qd0_ + (0.0,), duration, plant, torque=torque, solver=solver,
                         times=_sample_times(duration, sample_rate, t_eval))


def _simulate(full0: Full, duration: float, plant: _Plant, *, torque: TorqueSource,
              times: np.ndarray, solver: dict[str, Any]) -> SimulationResult:
    model = _Model(plant, torque)
    stepper = _Stepper(model, 0.0, full0, 0.0, **solver)
    N, n = times.size, plant.n
    Y = np.empty((N, 2 * n + 1))
    lost = np.empty(N)
    modes: list[_Layout] = [model.free] * N
    i = 0
    for _ in range(_MAX_STEPS_SIMULATE):
        # Emit every sample the solver has passed, in one vectorised read of the dense output.
        j = int(np.searchsorted(times, stepper.frontier, side="right"))
        if j > i:
            Y[i:j], modes[i:j], lost[i:j] = stepper.states_at(times[i:j])
            stepper.prune(float(times[j - 1]))
            i = j
        if i == N:
            break
        stepper.step(float(times[i]))
    else:
        raise SimulationError(f"more than {_MAX_STEPS_SIMULATE} solver steps before "
                              f"t = {duration:.9g} s: the motion is too stiff for "
                              f"{stepper.cls.__name__} at these tolerances")
    qdd, tau = _readouts(model, times, Y, modes)
    T, V = plant.energy(Y[:, :n], Y[:, n:2 * n])
    return SimulationResult(
        t=times, q=Y[:, :n].copy(), qd=Y[:, n:2 * n].copy(), qdd=qdd, tau=tau,
        kinetic=np.asarray(T), potential=np.asarray(V), work=Y[:, 2 * n].copy(),
        dissipated=lost, events=[e for e in stepper.events if e.t <= duration],
        params=plant.params, info={"method": stepper.cls.__name__, "rtol": solver["rtol"],
                                   "atol": solver["atol"], "nfev": stepper.total_nfev(),
                                   "nsteps": stepper.nsteps, "switched": stepper.switched},
        arm=None if isinstance(plant.given, RPRParams) else plant.given)


# --------------------------------------------------------------------------------------------
# Live simulation
# --------------------------------------------------------------------------------------------


class LiveSimulator:
    """A steppable simulation for the app: ``advance(dt)`` once per frame.

    It integrates exactly as :func:`simulate` does (same solver, same steps), so advancing 2 s in
    1/60 s frames ends where ``simulate(..., duration=2)`` ends. The torque source, the
    parameters and the state can be changed between frames; each change restarts the solver from
    the current state. Methods are thread-safe (one internal lock); a change asked for during an
    ``advance`` makes that advance stop after its current solver step, so it waits for one step,
    not for the whole solve.

    ``advance(dt, budget=...)`` bounds the wall-clock time of the solve: a stiff or fast motion
    that the solver cannot integrate in time advances less than ``dt`` (:attr:`advanced` says how
    far), so the caller's display slows down instead of freezing.

    On a failure (a non-finite torque from a controller, a solver failure) ``advance`` raises
    :class:`SimulationError`, keeps the last valid state and sets :attr:`error`; the simulator
    stays failed until :meth:`reset`, :meth:`set_torque`, :meth:`set_params` or
    :meth:`set_state` succeeds.

    Parameters
    ----------
    q0, qd0 : array_like, shape (n,)
        Initial state; see :func:`simulate`.
    params : Arm or RPRParams
        The arm (n joints); see :func:`simulate`.
    torque : None, array_like (n,), callable or Controller
        See :func:`simulate`.
    rtol, atol, method, max_step, stiff_method
        See :func:`simulate`. After a switch to ``stiff_method`` the simulator stays with it
        until the next change (torque, parameters, state, reset) restarts the explicit method.

    Examples
    --------
    >>> from rpr_core import RPRParams
    >>> sim = LiveSimulator([0.0, 0.2, 0.0], [0.0, 0.0, 0.0], RPRParams())
    >>> events = sim.advance(1 / 60)
    >>> round(sim.t, 6), sim.q.shape
    (0.016667, (3,))
    >>> _ = sim.advance(10.0, budget=0.0)  # no time to spend: one solver step, then stop
    >>> 0.0 < sim.advanced < 10.0
    True
    """

    def __init__(self, q0: Any, qd0: Any, params: Any, *, torque: TorqueSource = None,
                 rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                 method: Any = DEFAULT_METHOD, max_step: float = np.inf,
                 stiff_method: Any = STIFF_METHOD) -> None:
        self._lock = threading.RLock()
        self._preempt = threading.Event()  # a change waits for the lock: stop the solve
        self._advanced = 0.0
        self._solve_time = 0.0
        q0_, qd0_, plant, self._rtol, self._atol = _start(q0, qd0, params, rtol, atol)
        _solver_class(method)
        if stiff_method is not None:
            _solver_class(stiff_method)
        self._method = method
        self._stiff_method = stiff_method
        self._options = _options(max_step, None)
        self._paused = False
        self._error: Optional[str] = None
        self._q0, self._qd0 = q0_, qd0_
        self._history: list[StrokeEvent] = []
        self._restart(plant, torque, 0.0, q0_ + qd0_ + (0.0,), 0.0, [])
        self._E_ref = self._energy()

    # -- internals ------------------------------------------------------------------------
    def _restart(self, plant: _Plant, torque: TorqueSource, t: float,  # noqa: PLR0917
                 full: Full, lost: float, history: list[StrokeEvent]) -> None:
        """Build a new solver at (t, full); commit only if that (and the readout) succeeds."""
        with _singular_as_error():
            model = _Model(plant, torque)
            stepper = _Stepper(model, t, full, lost, rtol=self._rtol, atol=self._atol,
                               method=self._method, options=self._options,
                               stiff_method=self._stiff_method)
            cur, mode, lost_now = stepper.state_at(t)
            readout = stepper.readout(t, cur, mode)
        self._plant, self._torque, self._stepper = plant, torque, stepper
        self._history = list(history)
        self._reported = 0
        self._t, self._full, self._mode, self._lost = t, cur, mode, lost_now
        self._cache = readout
        self._error = None

    def _energies(self) -> tuple[float, float]:
        n = self._plant.n
        T, V = self._plant.energy(np.array(self._full[:n]), np.array(self._full[n:2 * n]))
        return float(T), float(V)

    def _energy(self) -> float:
        T, V = self._energies()
        return T + V

    def _new_events(self, t: float) -> list[StrokeEvent]:
        evs = self._stepper.events
        k = j = self._reported
        while j < len(evs) and evs[j].t <= t:
            j += 1
        self._reported = j
        new = evs[k:j]
        self._history.extend(new)
        return new

    # -- stepping -------------------------------------------------------------------------
    def advance(self, dt: float, *, budget: Optional[float] = None) -> list[StrokeEvent]:
        """Advance the simulation by ``dt`` seconds (does nothing while paused).

        Parameters
        ----------
        dt : float
            Simulated time to advance [s], >= 0.
        budget : float, optional
            Wall-clock time the solver may take [s]. Once it is spent (or another thread asks
            for the lock to change the simulation) the solver stops after its current step and
            the simulation advances only as far as the solver got: :attr:`advanced` < ``dt``.
            At least one solver step is taken. ``None``: no limit.

        Returns the end-stop events that happened during this advance.
        """
        dt = _positive("dt", dt, allow_zero=True)
        if budget is not None:
            budget = _positive("budget", budget, allow_zero=True)
        start = time.perf_counter()
        with self._lock:
            self._advanced = 0.0
            if self._paused or dt == 0.0:
                self._solve_time = 0.0
                return []
            if self._error is not None:
                raise SimulationError(f"the simulator has failed: {self._error} "
                                      f"(reset it, or change the torque, parameters or state)")
            target = self._t + dt
            st = self._stepper
            preempt = self._preempt
            deadline = math.inf if budget is None else start + budget

            def stop() -> bool:
                return preempt.is_set() or time.perf_counter() >= deadline

            try:
                with _singular_as_error():
                    st.advance_to(target, _MAX_STEPS_ADVANCE, stop)
                    reached = min(target, st.frontier)
                    cur, mode, lost = st.state_at(reached)
                    readout = st.readout(reached, cur, mode)
            except Exception as e:
                # The last valid state (self._t, self._full, ...) is untouched.
                msg = str(e) if isinstance(e, SimulationError) else \
                    f"the torque source or solver raised {type(e).__name__}: {e}"
                self._error = msg
                self._solve_time = time.perf_counter() - start
                if isinstance(e, SimulationError):
                    raise
                raise SimulationError(msg) from e
            self._advanced = reached - self._t
            self._t, self._full, self._mode, self._lost = reached, cur, mode, lost
            self._cache = readout
            events = self._new_events(reached)
            st.prune(reached)
            self._solve_time = time.perf_counter() - start
            return events

    @contextlib.contextmanager
    def _changing(self) -> Iterator[None]:
        """The lock, for a change: a running ``advance`` stops after its current step."""
        self._preempt.set()
        with self._lock:
            self._preempt.clear()
            yield

    def pause(self) -> None:
        """Stop advancing; ``advance`` returns at once until :meth:`resume`."""
        self._paused = True

    def resume(self) -> None:
        """Advance again."""
        self._paused = False

    def reset(self, q0: Any = None, qd0: Any = None) -> None:
        """Back to t = 0 at the initial state (or at a new one, which becomes the initial state).

        Work, dissipated energy, events and any error are cleared; a pause is kept.
        """
        with self._changing():
            n = self._plant.n
            q0_ = self._q0 if q0 is None else vector("q0", q0, n)
            qd0_ = self._qd0 if qd0 is None else vector("qd0", qd0, n)
            _check_stroke("q0", q0_, self._plant)
            self._restart(self._plant, self._torque, 0.0, q0_ + qd0_ + (0.0,), 0.0, [])
            self._q0, self._qd0 = q0_, qd0_
            self._E_ref = self._energy()

    def set_torque(self, torque: TorqueSource) -> None:
        """Change the torque source (None, constant, callable or Controller) from now on.

        Raises ``ValueError`` for a malformed constant and :class:`SimulationError` if the new
        source fails at the current state; the simulator is then unchanged.
        """
        with self._changing():
            self._restart(self._plant, torque, self._t, self._full, self._lost, self._history)
            self._new_events(self._t)

    def set_params(self, params: Any) -> list[StrokeEvent]:
        """Change the arm (an Arm or RPRParams of the same number of joints) from now on,
        keeping the state (q, q̇).

        A joint outside its new limits is clamped onto the nearer stop (an impact if it is
        moving outward). The energy reference is re-based so that :attr:`energy_residual` stays
        continuous. Returns the events this caused.
        """
        with self._changing():
            plant = _Plant(params)
            n = self._plant.n
            if plant.n != n:
                raise ValueError(f"params has {plant.n} joints, the simulated arm {n}: start a "
                                 f"new simulator for another arm")
            full = list(self._full)
            for i in plant.stops:
                full[i] = min(max(full[i], plant.stop(i, False)), plant.stop(i, True))
            self._rebase(lambda: self._restart(plant, self._torque, self._t, tuple(full),
                                               self._lost, self._history))
            return self._new_events(self._t)

    def set_state(self, q: Any = None, qd: Any = None) -> list[StrokeEvent]:
        """Put the arm in a new state now (e.g. dragged in the GUI); t and W are kept.

        ``None`` keeps that part of the state. Returns the events this caused (an impact if a
        joint is put on a stop while moving outward).
        """
        with self._changing():
            n = self._plant.n
            q_ = tuple(self._full[:n]) if q is None else vector("q", q, n)
            qd_ = tuple(self._full[n:2 * n]) if qd is None else vector("qd", qd, n)
            _check_stroke("q", q_, self._plant)
            full = q_ + qd_ + (self._full[2 * n],)
            self._rebase(lambda: self._restart(self._plant, self._torque, self._t, full,
                                               self._lost, self._history))
            return self._new_events(self._t)

    def _rebase(self, change: Callable[[], None]) -> None:
        """Apply ``change`` and shift the energy reference so the residual stays continuous."""
        E_old, lost_old = self._energy(), self._lost
        change()
        self._E_ref += self._energy() + (self._lost - lost_old) - E_old

    # -- state ----------------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """Everything about the current state, read consistently under the lock.

        Keys: ``t``, ``q``, ``qd``, ``qdd``, ``tau`` (lists of n floats but ``t``), ``kinetic``,
        ``potential``, ``work``, ``dissipated``, ``energy_residual``, ``on_stop``, ``locked``,
        ``paused``, ``error``, ``params`` (the RPRParams in use, None for an arm that is not the
        seed's RPR), ``arm`` (the Arm or RPRParams in use), ``advanced`` and ``solve_time`` (of
        the last ``advance``), ``method`` (the solver in use) and ``switched`` (when the
        implicit method took over, or None).
        """
        with self._lock:
            n = self._plant.n
            T, V = self._energies()
            return {"t": self._t, "q": list(self._full[:n]), "qd": list(self._full[n:2 * n]),
                    "qdd": list(self._cache[0]), "tau": list(self._cache[1]),
                    "kinetic": T, "potential": V, "work": float(self._full[2 * n]),
                    "dissipated": float(self._lost),
                    "energy_residual": T + V - self._E_ref - self._full[2 * n] + self._lost,
                    "on_stop": self.on_stop, "locked": self._mode.names,
                    "paused": self._paused, "error": self._error,
                    "params": self._plant.params, "arm": self._plant.given,
                    "advanced": self._advanced, "solve_time": self._solve_time,
                    "method": self._stepper.cls.__name__, "switched": self._stepper.switched}

    @property
    def t(self) -> float:
        """Simulation time [s]."""
        return self._t

    @property
    def advanced(self) -> float:
        """Simulated time the last ``advance`` covered [s]: its ``dt``, or less when the solver
        ran out of its wall-clock budget."""
        return self._advanced

    @property
    def method(self) -> str:
        """Name of the solver in use: the explicit ``method`` or, after a stall, the implicit
        ``stiff_method``."""
        return str(self._stepper.cls.__name__)

    @property
    def solve_time(self) -> float:
        """Wall-clock time the last ``advance`` took [s]."""
        return self._solve_time

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._plant.n

    @property
    def q(self) -> np.ndarray:
        """Joint positions (the RPR: θ1 [rad], d2 [m], θ3 [rad]), shape (n,) (a copy)."""
        return np.array(self._full[:self._plant.n])

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities, shape (n,) (a copy)."""
        n = self._plant.n
        return np.array(self._full[n:2 * n])

    @property
    def qdd(self) -> np.ndarray:
        """Joint accelerations at the current state, shape (n,)."""
        return np.array(self._cache[0])

    @property
    def tau(self) -> np.ndarray:
        """Actuator efforts at the current state (the RPR: τ1 [N·m], f2 [N], τ3 [N·m]),
        shape (n,)."""
        return np.array(self._cache[1])

    @property
    def kinetic(self) -> float:
        """Kinetic energy T [J]."""
        return self._energies()[0]

    @property
    def potential(self) -> float:
        """Potential energy V, seed eq. (23) [J]."""
        return self._energies()[1]

    @property
    def work(self) -> float:
        """Actuator work W = ∫ q̇ᵀτ dt since the last reset [J]."""
        return float(self._full[2 * self._plant.n])

    @property
    def dissipated(self) -> float:
        """Kinetic energy removed at end-stop impacts since the last reset [J]."""
        return float(self._lost)

    @property
    def energy_residual(self) -> float:
        """E − E_ref − W + dissipated [J]: zero up to solver error (re-based on changes)."""
        return self._energy() - self._E_ref - self.work + self.dissipated

    @property
    def on_stop(self) -> Optional[str]:
        """The stop a joint rests on (``"q2_min"`` / ``"q2_max"`` for the RPR), the first by
        joint when several are locked (see :attr:`locked`), else ``None``."""
        names = self._mode.names
        return names[0] if names else None

    @property
    def locked(self) -> tuple[str, ...]:
        """The stops joints rest on now (``"q{i}_min"`` / ``"q{i}_max"``), by joint."""
        return self._mode.names

    @property
    def events(self) -> list[StrokeEvent]:
        """All end-stop events since the last reset (a copy)."""
        return list(self._history)

    @property
    def paused(self) -> bool:
        """True while paused."""
        return self._paused

    @property
    def error(self) -> Optional[str]:
        """Why the last ``advance`` failed, or ``None``."""
        return self._error

    @property
    def params(self) -> Optional[RPRParams]:
        """The RPRParams in use (None for an arm that is not the seed's RPR; see :attr:`arm`)."""
        return self._plant.params

    @property
    def arm(self) -> Any:
        """The arm in use, as given: an Arm or an RPRParams."""
        return self._plant.given

    @property
    def torque(self) -> TorqueSource:
        """The current torque source."""
        return self._torque
