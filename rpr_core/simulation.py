"""Time integration of the RPR arm: seed eq. (25) solved for q̈ and integrated with scipy.

The equations of motion D(q) q̈ + C(q, q̇) q̇ + g(q) = τ (seed eq. (25)) are solved for q̈ by the
LDLᵀ factorisation of D of the generated ``forward_dynamics`` kernel at every evaluation and
integrated with one of scipy's ``OdeSolver`` classes (DOP853 by default). The state carries,
besides q and q̇, the actuator work W(t) = ∫ q̇ᵀτ dt, so that the power balance
E(t) − E(0) = W(t) − (energy lost at the end stops) can be checked.

One stepping core (``_Stepper``) serves both :func:`simulate` and :class:`LiveSimulator`. The
solver runs with ``t_bound = inf`` and states between its steps are read from its dense output,
so the steps taken never depend on the times at which the state is read: stepping 2 s in 1/60 s
frames ends where one ``simulate`` call over 2 s ends, to round-off.

The prismatic joint has an inelastic end stop at ``params.q2_min`` and ``params.q2_max``. When q2
reaches a limit, the crossing is located on the dense output, q2 is clamped and the stop applies an
impulse along joint 2 only: q̇2 becomes 0 while the generalized momenta p1 = (D q̇)_1 and
p3 = (D q̇)_3 are kept (the stop exerts no effort on joints 1 and 3; when d12 = d23 = 0, i.e.
sin q3 = 0, q̇1 and q̇3 are unchanged). The kinetic energy removed, ½ q̇2² / (D⁻¹)_22, is recorded in
a :class:`StrokeEvent`. While the net effort pushes the joint into the stop, the joint stays
locked and the reduced 2-DOF dynamics (rows 1 and 3 of eq. (25) with q̇2 = q̈2 = 0) are
integrated; it is released when the free q̈2 would point away from the stop.

A stiff motion (e.g. PD damping on a light link 3, eigenvalue ≈ −K_d / d33) holds an explicit
method's steps down by stability, not accuracy: the implicit ``STIFF_METHOD`` (LSODA) then takes
over, at the start when the Jacobian of the right-hand side says so, or on the way when the
explicit method stalls (``STALL_STEPS``). ``LiveSimulator.advance`` also takes a wall-clock
budget, so that a motion too fast to integrate in time slows the display down instead of
freezing it.

scipy is imported only when a solver is built, so ``import rpr_core`` stays free of scipy.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

from rpr_core import _generated
from rpr_core._validate import check_params, vec3
from rpr_core.controllers import Controller
from rpr_core.dynamics import energy, forward_dynamics
from rpr_core.params import RPRParams
from rpr_core.trajectory import SimulationResult, StrokeEvent

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_METHOD",
    "DEFAULT_RTOL",
    "DEFAULT_SAMPLE_RATE",
    "STIFF_METHOD",
    "LiveSimulator",
    "SimulationError",
    "simulate",
]

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-10
DEFAULT_METHOD = "DOP853"
DEFAULT_SAMPLE_RATE = 100.0  # [Hz]

# An impact is detected when q2 passes a limit by more than this [m]. The slack keeps a joint that
# has just left a stop (q2 == limit, q̇2 == 0) from re-triggering the same stop on round-off.
_STOP_SLACK = 1e-12
_MAX_STEPS_SIMULATE = 2_000_000
_RELEASE_PROBES = 4  # points per locked step at which the stop's force is checked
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

TorqueSource = Union[None, Controller, Callable[..., Any], Any]
Vec3 = tuple[float, float, float]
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
           ) -> tuple[Vec3, Vec3, RPRParams, float, float]:
    """The checked initial state, parameters and tolerances of a simulation."""
    q0_, qd0_ = vec3("q0", q0), vec3("qd0", qd0)
    params = check_params(params)
    _check_stroke(q0_, params)
    return q0_, qd0_, params, _positive("rtol", rtol), _positive("atol", atol)


def _check_stroke(q0: Vec3, params: RPRParams) -> None:
    if not params.q2_min <= q0[1] <= params.q2_max:
        raise ValueError(f"q0[1] (q2 = {q0[1]!r}) must lie within the stroke "
                         f"[q2_min, q2_max] = [{params.q2_min!r}, {params.q2_max!r}]")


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
# The model: right-hand sides in plain floats
# --------------------------------------------------------------------------------------------


def _solve2(a: float, b: float, c: float, r1: float, r2: float) -> tuple[float, float]:
    """Solve [[a, b], [b, c]] x = r (symmetric positive definite): the locked 2×2 of eq. (25),
    rows and columns 1 and 3 of D while joint 2 rests on a stop."""
    det = a * c - b * b
    return (c * r1 - b * r2) / det, (a * r2 - b * r1) / det


class _Model:
    """Equations of motion for one parameter set and one torque source, in plain floats."""

    def __init__(self, params: RPRParams, torque: TorqueSource) -> None:
        self.params = params
        self.k = params.kernel_constants
        self.q2_min = params.q2_min
        self.q2_max = params.q2_max
        # The slack beyond each stop, at least a few ulps of the limit itself.
        self.slack_min = max(_STOP_SLACK, 8 * np.spacing(abs(self.q2_min)))
        self.slack_max = max(_STOP_SLACK, 8 * np.spacing(abs(self.q2_max)))
        self.torque = torque
        self.tau_fn = self._torque_function(torque)
        self.rhs_free = self._build_rhs_free()

    # -- torque source ------------------------------------------------------------------------
    def _torque_function(self, torque: TorqueSource) -> Optional[Callable[..., Vec3]]:
        if torque is None:
            return None
        if isinstance(torque, Controller):
            params = self.params
            if type(torque).__call__ is Controller.__call__:
                law = torque._law  # the float fast path

                def call(t: float, q: Vec3, qd: Vec3) -> Any:
                    return law(t, q, qd, params)
            else:
                def call(t: float, q: Vec3, qd: Vec3) -> Any:
                    return torque(t, np.array(q), np.array(qd), params)
        elif callable(torque):
            def call(t: float, q: Vec3, qd: Vec3) -> Any:
                return torque(t, np.array(q), np.array(qd))
        else:
            const = vec3("torque", torque)
            if const == (0.0, 0.0, 0.0):
                return None
            return lambda t, q, qd: const
        name = _describe(torque)

        def checked(t: float, q: Vec3, qd: Vec3) -> Vec3:
            out = call(t, q, qd)
            if type(out) is tuple and len(out) == 3:
                v = out
            elif type(out) is np.ndarray and out.shape == (3,):
                v = out.tolist()
            else:
                try:
                    a = np.asarray(out, dtype=float)
                except (TypeError, ValueError):
                    raise SimulationError(
                        f"torque source {name} returned {out!r} at t = {t:.9g} s, "
                        f"not 3 numbers") from None
                if a.shape != (3,):
                    raise SimulationError(
                        f"torque source {name} returned shape {a.shape} at t = {t:.9g} s, "
                        f"expected (3,)")
                v = a.tolist()
            t1, t2, t3 = v
            s = t1 + t2 + t3
            if s - s != 0.0 and not all(map(math.isfinite, v)):
                raise SimulationError(
                    f"torque source {name} returned a non-finite torque {v!r} at t = {t:.9g} s "
                    f"(q = {list(q)!r}, qd = {list(qd)!r})")
            return t1, t2, t3

        return checked

    def tau(self, t: float, q: Vec3, qd: Vec3) -> Vec3:
        f = self.tau_fn
        return (0.0, 0.0, 0.0) if f is None else f(t, q, qd)

    # -- free motion: y = (q1, q2, q3, qd1, qd2, qd3, W) -------------------------------------
    def free_accel(self, t: float, q1: float, q2: float, q3: float,  # noqa: PLR0917
                   v1: float, v2: float, v3: float) -> tuple[Vec3, Vec3]:
        """q̈ from seed eq. (25), D q̈ = τ − C q̇ − g, and the τ used (a readout)."""
        tau = self.tau(t, (q1, q2, q3), (v1, v2, v3))
        _, _, _, a1, a2, a3, _ = self.rhs_free(t, np.array((q1, q2, q3, v1, v2, v3, 0.0))).tolist()
        return (a1, a2, a3), tau

    def _build_rhs_free(self) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (q, q̇, W) = (q̇, q̈, q̇ᵀτ), q̈ solving eq. (25) D q̈ = τ − C q̇ − g by the generated
        LDLᵀ kernel (``forward_dynamics``). The solver's hot path: one closure over plain floats."""
        accel = _k.forward_dynamics
        k = self.k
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
                raise SimulationError(
                    f"non-finite joint acceleration {[a1, a2, a3]!r} at t = {t:.9g} s "
                    f"(q = {[q1, q2, q3]!r}): the state diverged or D(q) is singular")
            return array((v1, v2, v3, a1, a2, a3, v1 * t1 + v2 * t2 + v3 * t3))

        return rhs

    # -- joint 2 on a stop: y = (q1, q3, qd1, qd3, W), q2 = L, q̇2 = 0 -------------------------
    def locked_accel(  # noqa: PLR0917
            self, t: float, q1: float, L: float, q3: float, v1: float, v3: float
                     ) -> tuple[float, float, float, Vec3]:
        """Rows 1 and 3 of eq. (25) with q̇2 = q̈2 = 0: (q̈1, q̈3, λ, τ), λ the stop's force [N]."""
        f = self.tau_fn
        if f is None:
            t1 = t2 = t3 = 0.0
        else:
            t1, t2, t3 = f(t, (q1, L, q3), (v1, 0.0, v3))
        d11, d12, d13, _, d23, d33, h1, h2, h3 = _k.mass_bias(q1, L, q3, v1, 0.0, v3, self.k)
        a1, a3 = _solve2(d11, d13, d33, t1 - h1, t3 - h3)
        if (a1 + a3) - (a1 + a3) != 0.0:
            raise SimulationError(
                f"non-finite joint acceleration at t = {t:.9g} s (q = {[q1, L, q3]!r})")
        # Row 2 of eq. (25): d12 q̈1 + d23 q̈3 + h2 = τ2 + λ.
        lam = d12 * a1 + d23 * a3 + h2 - t2
        return a1, a3, lam, (t1, t2, t3)

    def rhs_locked(self, L: float) -> Callable[[float, np.ndarray], np.ndarray]:
        """d/dt (q1, q3, q̇1, q̇3, W, J) on the stop at q2 = L, by :meth:`locked_accel`. J = ∫λ dt,
        the stop's impulse, is integrated so that the step size also resolves how fast the
        stop's force λ changes."""
        accel = self.locked_accel
        array = np.array

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            q1, q3, v1, v3, _, _ = y.tolist()
            a1, a3, lam, (t1, _, t3) = accel(t, q1, L, q3, v1, v3)
            return array((v1, v3, a1, a3, v1 * t1 + v3 * t3, lam))

        return rhs

    def holds(self, t: float, full: tuple[float, ...], limit: str) -> float:
        """>= 0 while the stop ``limit`` has to push to keep q̈2 = 0 (the joint stays locked)."""
        q1, L, q3, v1, _, v3 = full[:6]
        lam = self.locked_accel(t, q1, L, q3, v1, v3)[2]
        return -lam if limit == "q2_max" else lam

    def impact(self, t: float, full: tuple[float, ...], limit: str
               ) -> tuple[tuple[float, ...], StrokeEvent]:
        """Inelastic impact on the stop: the impulse acts on joint 2 only, so p1 and p3 of
        p = D q̇ (eqs. (5)-(10)) are kept and q̇2 becomes 0."""
        L = self.q2_max if limit == "q2_max" else self.q2_min
        q1, _, q3, v1, v2, v3, W = full
        d11, d12, d13, d22, d23, d33 = _k.mass_bias(q1, L, q3, 0.0, 0.0, 0.0, self.k)[:6]
        p1 = d11 * v1 + d12 * v2 + d13 * v3
        p3 = d13 * v1 + d23 * v2 + d33 * v3
        w1, w3 = _solve2(d11, d13, d33, p1, p3)
        b1, b3 = _solve2(d11, d13, d33, d12, d23)
        schur = d22 - d12 * b1 - d23 * b3  # = 1 / (D⁻¹)_22 > 0
        lost = 0.5 * schur * v2 * v2
        after = (q1, L, q3, w1, 0.0, w3, W)
        return after, StrokeEvent(t, limit, lost, (q1, L, q3), (v1, v2, v3), (w1, 0.0, w3))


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
    mode: Optional[str]      # None: free; "q2_min" / "q2_max": joint 2 locked on that stop
    y_a: np.ndarray
    y_b: np.ndarray
    interp: Any              # dense output over [t_a, t_b], or None
    lost: float              # energy dissipated at stops before t_a [J]


class _Stepper:
    """Integrates the arm from one state onward; reads states at any time up to its frontier."""

    def __init__(self, model: _Model, t0: float, full: tuple[float, ...], lost: float, *,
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
        self._begin(t0, full, lost, None)

    # -- mode changes ---------------------------------------------------------------------
    def _begin(self, t: float, full: tuple[float, ...], lost: float,
               leaving: Optional[str]) -> None:
        """Start a new solver at (t, full), choosing free or locked motion.

        ``leaving`` is the stop just released at t, if any (the joint then moves freely).
        """
        m = self.model
        q2, v2 = full[1], full[4]
        mode: Optional[str] = None
        for limit, L, out in (("q2_max", m.q2_max, 1.0), ("q2_min", m.q2_min, -1.0)):
            if limit == leaving or q2 != L:
                continue
            if v2 * out > 0.0:
                full, ev = m.impact(t, full, limit)
                self.events.append(ev)
                lost += ev.energy_lost
            if m.holds(t, full, limit) >= 0.0:
                mode = limit
        fun: Callable[[float, np.ndarray], np.ndarray]
        if mode is None:
            y0 = np.array(full, dtype=float)
            fun = m.rhs_free
        else:
            q1, _, q3, v1, _, v3, W = full
            y0 = np.array((q1, q3, v1, v3, W, 0.0))
            fun = m.rhs_locked(m.q2_max if mode == "q2_max" else m.q2_min)
        self._count_fev()
        self.fun = fun
        options = self.options
        if self.stiff_cls is not None:
            rho = _spectral_radius(fun, t, y0)
            if rho * STALL_SPAN / STALL_STEPS > _STABLE:
                self.cls, self.stiff_cls = self.stiff_cls, None
                self.switched = t
            elif rho > _RHO_FIRST_STEP and "first_step" not in options:
                options = {**options, "first_step": _STABLE / rho}
        self.solver = self.cls(fun, t, y0, np.inf, rtol=self.rtol, atol=self.atol, **options)
        self._window = (t, 0)  # (start, explicit steps since) for the stall test
        self.mode = mode
        self.lost = lost
        self.segments.append(_Segment(t, t, mode, y0, y0, None, lost))

    def _count_fev(self) -> None:
        s = getattr(self, "solver", None)
        if s is not None:
            self.nfev += s.nfev
            s.nfev = 0

    def _full(self, mode: Optional[str], y: Any) -> tuple[float, ...]:
        if mode is None:
            return tuple(y.tolist())
        q1, q3, v1, v3, W = y.tolist()[:5]
        L = self.model.q2_max if mode == "q2_max" else self.model.q2_min
        return (q1, L, q3, v1, 0.0, v3, W)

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
        hit: Optional[tuple[float, str]] = None
        if mode is None:
            hit, interp = self._find_impact(t_old, y_old, t_new, y_new, interp)
        else:
            hit, interp = self._find_release(mode, t_old, y_old, t_new, y_new, interp)
        if hit is None:
            self.segments.append(_Segment(t_old, t_new, mode, y_old, y_new.copy(), interp,
                                          self.lost))
            return
        t_e, what = hit
        y_e = interp(t_e)
        self.segments.append(_Segment(t_old, t_e, mode, y_old, y_e, interp, self.lost))
        full = self._full(mode, y_e)
        self._count_fev()
        if mode is None:  # impact: q2 clamped on the stop, q̇2 zeroed by the stop's impulse
            full, ev = self.model.impact(t_e, full, what)
            self.events.append(ev)
            self._begin(t_e, full, self.lost + ev.energy_lost, None)
        else:            # release: move on freely from the stop
            self._begin(t_e, full, self.lost, what)

    def _find_impact(self, t_old: float, y_old: np.ndarray, t_new: float, y_new: np.ndarray,
                     interp: Any) -> tuple[Optional[tuple[float, str]], Any]:
        m = self.model
        hi, lo = m.q2_max + m.slack_max, m.q2_min - m.slack_min
        end = t_new
        limit: Optional[str] = None
        v2o, v2n = y_old[4], y_new[4]
        if (v2o > 0.0 > v2n) or (v2o < 0.0 < v2n):
            # q2 turns round inside the step: look at its extremum first, so that an excursion
            # past a stop and back within one step is not missed.
            if interp is None:
                interp = self.solver.dense_output()
            sgn = 1.0 if v2o > 0.0 else -1.0
            t_x = _crossing(lambda t: -sgn * interp(t)[4], t_old, -sgn * v2o,
                            t_new, -sgn * v2n)
            q2x = interp(t_x)[1]
            if sgn > 0.0 and q2x > hi:
                limit, end = "q2_max", t_x
            elif sgn < 0.0 and q2x < lo:
                limit, end = "q2_min", t_x
        if limit is None:
            q2n = y_new[1]
            if q2n > hi:
                limit = "q2_max"
            elif q2n < lo:
                limit = "q2_min"
        if limit is None:
            return None, interp
        if interp is None:
            interp = self.solver.dense_output()
        if limit == "q2_max":
            def g(t: float) -> float:
                return float(interp(t)[1]) - hi
        else:
            def g(t: float) -> float:
                return lo - float(interp(t)[1])
        ga, gb = g(t_old), g(end)
        if ga > 0.0:  # cannot happen from a valid state; be safe rather than silent
            return (t_old, limit), interp
        return (_crossing(g, t_old, ga, end, gb), limit), interp

    def _find_release(self, mode: str, t_old: float, y_old: np.ndarray, t_new: float,  # noqa: PLR0917
                      y_new: np.ndarray, interp: Any
                      ) -> tuple[Optional[tuple[float, str]], Any]:
        m = self.model
        if interp is None:
            interp = self.solver.dense_output()

        def g(t: float) -> float:  # > 0 once the stop would have to pull
            y = y_new if t == t_new else interp(t)
            return -m.holds(t, self._full(mode, y), mode)

        # The stop's force is looked at inside the step too, so that a short reversal is seen.
        t_a, g_a = t_old, g(t_old)
        if g_a > 0.0:
            return (t_old, mode), interp
        for k in range(1, _RELEASE_PROBES + 1):
            t_b = t_new if k == _RELEASE_PROBES else t_old + (t_new - t_old) * k / _RELEASE_PROBES
            g_b = g(t_b)
            if g_b > 0.0:
                return (_crossing(g, t_a, g_a, t_b, g_b), mode), interp
            t_a, g_a = t_b, g_b
        return None, interp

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

    def state_at(self, t: float) -> tuple[tuple[float, ...], Optional[str], float]:
        """(full state (q, q̇, W), mode, energy dissipated) at time t <= frontier."""
        for seg in reversed(self.segments):
            if seg.t_a <= t <= seg.t_b:
                if t == seg.t_b:
                    y = seg.y_b
                elif t == seg.t_a:
                    y = seg.y_a
                else:
                    y = seg.interp(t)
                return self._full(seg.mode, y), seg.mode, seg.lost
        raise SimulationError(f"no state stored for t = {t!r}")  # internal error

    def states_at(self, ts: np.ndarray) -> tuple[np.ndarray, list[Optional[str]], np.ndarray]:
        """Vectorised :meth:`state_at` for sorted times <= frontier: (Y (n, 7), modes, lost)."""
        n = ts.size
        Y = np.empty((n, 7))
        lost = np.empty(n)
        modes: list[Optional[str]] = [None] * n
        todo = np.ones(n, dtype=bool)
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
            if seg.mode is None:
                Y[idx] = y
            else:
                L = self.model.q2_max if seg.mode == "q2_max" else self.model.q2_min
                Y[idx] = np.column_stack([y[:, 0], np.full(idx.size, L), y[:, 1], y[:, 2],
                                          np.zeros(idx.size), y[:, 3], y[:, 4]])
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

    def readout(self, t: float, full: tuple[float, ...], mode: Optional[str]
                ) -> tuple[Vec3, Vec3]:
        """(q̈, τ) at a stored state."""
        q1, q2, q3, v1, v2, v3 = full[:6]
        if mode is None:
            return self.model.free_accel(t, q1, q2, q3, v1, v2, v3)
        a1, a3, _, tau = self.model.locked_accel(t, q1, q2, q3, v1, v3)
        return (a1, 0.0, a3), tau

    def total_nfev(self) -> int:
        return self.nfev + int(self.solver.nfev)


@contextlib.contextmanager
def _singular_as_error() -> Iterator[None]:
    """A float division by zero in a solve of eq. (25) (the locked 2×2, ``_solve2``) becomes a
    SimulationError; the free motion's LDLᵀ reports a pivot that is not positive itself.

    ``RPRParams`` refuses every arm whose D(q) is singular in the stroke, so this is only a net
    for D(q) singular to round-off (e.g. joint 3 within 1e-17 m of a massless base axis)."""
    try:
        yield
    except ZeroDivisionError as e:
        raise SimulationError(f"D(q) is singular to round-off ({e}): the arm's parameters "
                              f"leave a motion with (almost) no inertia") from None


def _spectral_radius(fun: Callable[[float, np.ndarray], np.ndarray], t: float,
                     y: np.ndarray) -> float:
    """max |λ| of the Jacobian ∂f/∂y at (t, y) by forward differences; 0 if it cannot be had."""
    try:
        f0 = fun(t, y)
        n = y.size
        J = np.empty((n, n))
        for j in range(n):
            d = 1e-7 * max(1.0, abs(float(y[j])))
            yj = y.copy()
            yj[j] += d
            J[:, j] = (fun(t, yj) - f0) / d
        rho = float(np.abs(np.linalg.eigvals(J)).max())
    except (SimulationError, ZeroDivisionError, np.linalg.LinAlgError, ValueError):
        return 0.0
    return rho if math.isfinite(rho) else 0.0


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


def _readouts(model: _Model, times: np.ndarray, Y: np.ndarray, modes: list[Optional[str]]
              ) -> tuple[np.ndarray, np.ndarray]:
    """q̈ and τ at the samples: τ from the torque source, q̈ from eq. (25) (batched)."""
    n = times.size
    tau = np.zeros((n, 3))
    if model.tau_fn is not None:
        for k, (t, y) in enumerate(zip(times.tolist(), Y.tolist())):
            tau[k] = model.tau_fn(t, tuple(y[:3]), tuple(y[3:6]))
    qdd = np.empty((n, 3))
    locked = np.array([m is not None for m in modes], dtype=bool)
    free = ~locked
    if free.any():
        qdd[free] = forward_dynamics(Y[free, :3], Y[free, 3:6], tau[free], model.params)
    for k in np.nonzero(locked)[0].tolist():
        q1, q2, q3, v1, _, v3 = Y[k, :6].tolist()
        a1, a3, _, _ = model.locked_accel(float(times[k]), q1, q2, q3, v1, v3)
        qdd[k] = (a1, 0.0, a3)
    return qdd, tau


def simulate(q0: Any, qd0: Any, duration: float, params: RPRParams, *,
             torque: TorqueSource = None, rtol: float = DEFAULT_RTOL,
             atol: float = DEFAULT_ATOL, method: Any = DEFAULT_METHOD,
             sample_rate: float = DEFAULT_SAMPLE_RATE, t_eval: Any = None,
             max_step: float = np.inf, first_step: Optional[float] = None,
             stiff_method: Any = STIFF_METHOD) -> SimulationResult:
    """Integrate the arm's motion, seed eq. (25), from (q0, q̇0) for ``duration`` seconds.

    Parameters
    ----------
    q0, qd0 : array_like, shape (3,)
        Initial joint positions (θ1 [rad], d2 [m], θ3 [rad]) and velocities; q0[1] must lie in
        [params.q2_min, params.q2_max].
    duration : float
        [s], >= 0.
    params : RPRParams
    torque : None, array_like (3,), callable or Controller
        ``None``: free motion (τ = 0); a constant (τ1 [N·m], f2 [N], τ3 [N·m]); a callable
        ``f(t, q, qd) -> tau``; or a :class:`~rpr_core.controllers.Controller`, called as
        ``controller(t, q, qd, params)``.
    rtol, atol : float
        Solver tolerances (scalars). The defaults keep the relative energy drift of free motion
        below 1e-8 over 20 s.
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
        Malformed ``q0``, ``qd0``, ``duration``, ``torque``, tolerances or ``method``.
    SimulationError
        A non-finite or mis-shaped torque from the torque source, or a solver failure.

    Examples
    --------
    >>> from rpr_core import RPRParams
    >>> r = simulate([0.0, 0.2, 0.0], [1.0, 0.0, 0.0], 1.0, RPRParams(g=0.0))
    >>> r.q.shape, bool(abs(r.energy_residual).max() < 1e-9)
    ((101, 3), True)
    """
    q0_, qd0_, params, rtol, atol = _start(q0, qd0, params, rtol, atol)
    duration = _positive("duration", duration, allow_zero=True)
    times = _sample_times(duration, sample_rate, t_eval)
    with _singular_as_error():
        return _simulate(q0_, qd0_, duration, params, torque, rtol, atol, method, times,
                         _options(max_step, first_step), stiff_method)


def _simulate(q0_: Vec3, qd0_: Vec3, duration: float, params: RPRParams,  # noqa: PLR0917
              torque: TorqueSource, rtol: float, atol: float, method: Any, times: np.ndarray,
              options: dict[str, Any], stiff_method: Any) -> SimulationResult:
    model = _Model(params, torque)
    stepper = _Stepper(model, 0.0, q0_ + qd0_ + (0.0,), 0.0, rtol=rtol, atol=atol,
                       method=method, options=options, stiff_method=stiff_method)
    n = times.size
    Y = np.empty((n, 7))
    lost = np.empty(n)
    modes: list[Optional[str]] = [None] * n
    i = 0
    for _ in range(_MAX_STEPS_SIMULATE):
        # Emit every sample the solver has passed, in one vectorised read of the dense output.
        j = int(np.searchsorted(times, stepper.frontier, side="right"))
        if j > i:
            Y[i:j], modes[i:j], lost[i:j] = stepper.states_at(times[i:j])
            stepper.prune(float(times[j - 1]))
            i = j
        if i == n:
            break
        stepper.step(float(times[i]))
    else:
        raise SimulationError(f"more than {_MAX_STEPS_SIMULATE} solver steps before "
                              f"t = {duration:.9g} s: the motion is too stiff for "
                              f"{stepper.cls.__name__} at these tolerances")
    qdd, tau = _readouts(model, times, Y, modes)
    T, V = energy(Y[:, :3], Y[:, 3:6], params)
    return SimulationResult(
        t=times, q=Y[:, :3].copy(), qd=Y[:, 3:6].copy(), qdd=qdd, tau=tau,
        kinetic=np.asarray(T), potential=np.asarray(V), work=Y[:, 6].copy(), dissipated=lost,
        events=[e for e in stepper.events if e.t <= duration], params=params,
        info={"method": stepper.cls.__name__, "rtol": rtol, "atol": atol,
              "nfev": stepper.total_nfev(), "nsteps": stepper.nsteps,
              "switched": stepper.switched})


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
    q0, qd0 : array_like, shape (3,)
        Initial state; see :func:`simulate`.
    params : RPRParams
    torque : None, array_like (3,), callable or Controller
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

    def __init__(self, q0: Any, qd0: Any, params: RPRParams, *, torque: TorqueSource = None,
                 rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                 method: Any = DEFAULT_METHOD, max_step: float = np.inf,
                 stiff_method: Any = STIFF_METHOD) -> None:
        self._lock = threading.RLock()
        self._preempt = threading.Event()  # a change waits for the lock: stop the solve
        self._advanced = 0.0
        self._solve_time = 0.0
        q0_, qd0_, params, self._rtol, self._atol = _start(q0, qd0, params, rtol, atol)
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
        self._restart(params, torque, 0.0, q0_ + qd0_ + (0.0,), 0.0, [])
        self._E_ref = self._energy()

    # -- internals ------------------------------------------------------------------------
    def _restart(self, params: RPRParams, torque: TorqueSource, t: float,  # noqa: PLR0917
                 full: tuple[float, ...], lost: float, history: list[StrokeEvent]) -> None:
        """Build a new solver at (t, full); commit only if that (and the readout) succeeds."""
        with _singular_as_error():
            model = _Model(params, torque)
            stepper = _Stepper(model, t, full, lost, rtol=self._rtol, atol=self._atol,
                               method=self._method, options=self._options,
                               stiff_method=self._stiff_method)
            cur, mode, lost_now = stepper.state_at(t)
            readout = stepper.readout(t, cur, mode)
        self._params, self._torque, self._stepper = params, torque, stepper
        self._history = list(history)
        self._reported = 0
        self._t, self._full, self._mode, self._lost = t, cur, mode, lost_now
        self._cache = readout
        self._error = None

    def _energy(self) -> float:
        T, V = energy(self._full[:3], self._full[3:6], self._params)
        return float(T + V)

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
            q0_ = self._q0 if q0 is None else vec3("q0", q0)
            qd0_ = self._qd0 if qd0 is None else vec3("qd0", qd0)
            _check_stroke(q0_, self._params)
            self._restart(self._params, self._torque, 0.0, q0_ + qd0_ + (0.0,), 0.0, [])
            self._q0, self._qd0 = q0_, qd0_
            self._E_ref = self._energy()

    def set_torque(self, torque: TorqueSource) -> None:
        """Change the torque source (None, constant, callable or Controller) from now on.

        Raises ``ValueError`` for a malformed constant and :class:`SimulationError` if the new
        source fails at the current state; the simulator is then unchanged.
        """
        with self._changing():
            self._restart(self._params, torque, self._t, self._full, self._lost, self._history)
            self._new_events(self._t)

    def set_params(self, params: RPRParams) -> list[StrokeEvent]:
        """Change the arm's parameters from now on, keeping the state (q, q̇).

        If q2 lies outside the new stroke it is clamped onto the nearer stop (an impact if it is
        moving outward). The energy reference is re-based so that :attr:`energy_residual` stays
        continuous. Returns the events this caused.
        """
        with self._changing():
            params = check_params(params)
            full = list(self._full)
            full[1] = min(max(full[1], params.q2_min), params.q2_max)
            self._rebase(lambda: self._restart(params, self._torque, self._t, tuple(full),
                                               self._lost, self._history))
            return self._new_events(self._t)

    def set_state(self, q: Any = None, qd: Any = None) -> list[StrokeEvent]:
        """Put the arm in a new state now (e.g. dragged in the GUI); t and W are kept.

        ``None`` keeps that part of the state. Returns the events this caused (an impact if q2
        is put on a stop while moving outward).
        """
        with self._changing():
            q_ = tuple(self._full[:3]) if q is None else vec3("q", q)
            qd_ = tuple(self._full[3:6]) if qd is None else vec3("qd", qd)
            if not self._params.q2_min <= q_[1] <= self._params.q2_max:
                raise ValueError(f"q[1] (q2 = {q_[1]!r}) must lie within the stroke "
                                 f"[{self._params.q2_min!r}, {self._params.q2_max!r}]")
            full = q_ + qd_ + (self._full[6],)
            self._rebase(lambda: self._restart(self._params, self._torque, self._t, full,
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

        Keys: ``t``, ``q``, ``qd``, ``qdd``, ``tau`` (lists of 3 floats but ``t``), ``kinetic``,
        ``potential``, ``work``, ``dissipated``, ``energy_residual``, ``on_stop``, ``paused``,
        ``error``, ``params`` (the RPRParams in use), ``advanced`` and ``solve_time`` (of the last
        ``advance``), ``method`` (the solver in use) and ``switched`` (when the implicit method
        took over, or None).
        """
        with self._lock:
            T, V = energy(self._full[:3], self._full[3:6], self._params)
            return {"t": self._t, "q": list(self._full[:3]), "qd": list(self._full[3:6]),
                    "qdd": list(self._cache[0]), "tau": list(self._cache[1]),
                    "kinetic": float(T), "potential": float(V), "work": float(self._full[6]),
                    "dissipated": float(self._lost),
                    "energy_residual": float(T + V) - self._E_ref - self._full[6] + self._lost,
                    "on_stop": self._mode, "paused": self._paused, "error": self._error,
                    "params": self._params, "advanced": self._advanced,
                    "solve_time": self._solve_time, "method": self._stepper.cls.__name__,
                    "switched": self._stepper.switched}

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
    def q(self) -> np.ndarray:
        """Joint positions (θ1 [rad], d2 [m], θ3 [rad]), shape (3,) (a copy)."""
        return np.array(self._full[:3])

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities, shape (3,) (a copy)."""
        return np.array(self._full[3:6])

    @property
    def qdd(self) -> np.ndarray:
        """Joint accelerations at the current state, shape (3,)."""
        return np.array(self._cache[0])

    @property
    def tau(self) -> np.ndarray:
        """Actuator efforts at the current state (τ1 [N·m], f2 [N], τ3 [N·m]), shape (3,)."""
        return np.array(self._cache[1])

    @property
    def kinetic(self) -> float:
        """Kinetic energy T [J]."""
        return float(energy(self._full[:3], self._full[3:6], self._params)[0])

    @property
    def potential(self) -> float:
        """Potential energy V, seed eq. (23) [J]."""
        return float(energy(self._full[:3], self._full[3:6], self._params)[1])

    @property
    def work(self) -> float:
        """Actuator work W = ∫ q̇ᵀτ dt since the last reset [J]."""
        return float(self._full[6])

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
        """``"q2_min"`` / ``"q2_max"`` while joint 2 rests on that stop, else ``None``."""
        return self._mode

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
    def params(self) -> RPRParams:
        """The parameters in use."""
        return self._params

    @property
    def torque(self) -> TorqueSource:
        """The current torque source."""
        return self._torque
