"""Physical parameters of the RPR arm of Problem 7.9, as one frozen, validated dataclass."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from rpr_core import _generated
from rpr_core._excerpt import excerpt, excerpt_names

__all__ = ["MAXIMA", "RPRParams"]

# Validation rules: field -> (test, rule as said in the error message).
_POSITIVE = ("m1", "m2", "m3", "l1", "l3")
_NON_NEGATIVE = ("lc1", "lc3", "I1z", "I2z", "I3z", "g")

STANDARD_GRAVITY = 9.81  # [m/s²]

# Largest magnitude of each field: generous for any arm a course meets, small enough that D(q),
# g(q) and the forces stay far from overflow (a field typed as 1e200 would make D infinite).
MAXIMA: dict[str, float] = {
    "m1": 1000.0, "m2": 1000.0, "m3": 1000.0,  # [kg]
    "l1": 10.0, "lc1": 10.0, "lc3": 10.0, "l3": 10.0,  # [m]
    "I1z": 1000.0, "I2z": 1000.0, "I3z": 1000.0,  # [kg·m²]
    "g": 100.0,  # [m/s²]
    "q2_min": 1e4, "q2_max": 1e4,  # [m], either sign: wide enough for "no end stops"
}


def _check_inertia(p: RPRParams) -> None:
    """Refuse parameters for which D(q) (seed eqs. (5)-(10)) is singular somewhere in the stroke.

    q̇ᵀ D q̇ = 2T is a sum of squares, eq. (3) term by term, with a = l1 + q2:

        (m1 lc1² + I1z + I2z) q̇1² + m2 (q̇2² + a² q̇1²) + m3 |v_c3|² + I3z (q̇1 + q̇3)²,

    where v_c3 = q̇2 e_r + a q̇1 e_t + lc3 (q̇1 + q̇3) e_t13. As m2 > 0, 2T = 0 needs q̇2 = 0 and
    a q̇1 = 0. With q̇1 = 0 and q̇3 ≠ 0, 2T = d33 q̇3², d33 = I3z + m3 lc3² (eq. (10)). With
    q̇1 ≠ 0, a = 0 and q̇3 = −q̇1 leave 2T = (m1 lc1² + I1z + I2z) q̇1². So D(q) is singular exactly
    when d33 = 0 (at every q), or when m1 lc1² + I1z + I2z = 0 and q2 = −l1 lies in the stroke
    (joint 3 on the base axis). Both sums are evaluated in floats as the kernels do, so that
    an underflow (lc3 = 1e-170) is refused too.
    """
    if not p.I3z + p.m3 * p.lc3 * p.lc3 > 0.0:
        raise ValueError(
            f"I3z and lc3 cannot both be 0 (got I3z={p.I3z!r}, lc3={p.lc3!r}): link 3 would "
            f"have no inertia about joint 3, d33 = I3z + m3·lc3² = 0 (seed eq. (10)), and D(q) "
            f"would be singular")
    if (not p.I1z + p.I2z + p.m1 * p.lc1 * p.lc1 > 0.0
            and p.q2_min <= -p.l1 <= p.q2_max):
        raise ValueError(
            f"lc1, I1z and I2z cannot all be 0 while the stroke [q2_min, q2_max] = "
            f"[{p.q2_min!r}, {p.q2_max!r}] reaches q2 = -l1 = {-p.l1!r}: with joint 3 on the "
            f"base axis nothing would resist q̇1 = -q̇3, and D(q) would be singular there "
            f"(seed eqs. (5)-(10)); make one of lc1, I1z, I2z > 0 or keep q2_min > -l1")


@dataclass(frozen=True)
class RPRParams:
    """Parameters of the planar RPR arm (seed, problem statement and DH table).

    All fields are keyword arguments with defaults that describe a classroom-sized arm.
    Construction validates every field and raises ``ValueError`` naming the field and the rule.

    Parameters
    ----------
    m1, m2, m3 : float
        Link masses [kg], > 0.
    l1 : float
        Length of link 1 [m], > 0. Joint 3 sits at distance ``l1 + q2`` from the base.
    lc1 : float
        Distance from the base to the centre of mass of link 1 [m], >= 0.
    lc3 : float
        Distance from joint 3 to the centre of mass of link 3 [m], >= 0.
    l3 : float
        Length of link 3 [m], > 0 (appears only in the DH table, ``a_3``).
    I1z, I2z, I3z : float
        Moments of inertia about each link's centre of mass, axis out of the page [kg·m²], >= 0.
    g : float
        Gravitational acceleration along ``-y0`` [m/s²], >= 0; 0 is the horizontal plane.
    q2_min, q2_max : float
        Stroke of the prismatic joint [m], ``q2_min < q2_max``.

    Every field has a largest magnitude, ``MAXIMA`` (1000 kg, 10 m, 1000 kg·m², 100 m/s²,
    a stroke within ±10 km, wide enough to model a joint without end stops).

    Examples
    --------
    >>> RPRParams(m1=1.0).m1
    1.0
    >>> RPRParams(m2=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: m2 must be > 0 (got -1.0)
    """

    m1: float = 2.0
    m2: float = 1.5
    m3: float = 1.0
    l1: float = 0.5
    lc1: float = 0.25
    lc3: float = 0.2
    l3: float = 0.4
    I1z: float = 0.04
    I2z: float = 0.02
    I3z: float = 0.015
    g: float = STANDARD_GRAVITY
    q2_min: float = 0.0
    q2_max: float = 0.4
    # The ten dynamic parameters as a plain tuple of floats, in the order the numeric kernels take
    # them: (m1, m2, m3, l1, lc1, lc3, I1z, I2z, I3z, g). Derived, never set by the caller.
    kernel_args: tuple[float, ...] = field(init=False, repr=False, compare=False)
    # The parameter groups the planar kernels take (``rpr_core.symbolic.kernel_plans``), computed
    # once here so that no kernel call recomputes sums and products of parameters.
    kernel_constants: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if not f.init:
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{f.name} must be a real number (got {excerpt(value)})")
            try:
                value = float(value)  # an int too large for a float raises OverflowError
            except OverflowError:
                raise ValueError(f"{f.name} is too large (got {excerpt(value)})") from None
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite (got {value!r})")
            limit = MAXIMA[f.name]
            if abs(value) > limit:
                within = f"<= {limit:g}" if f.name not in ("q2_min", "q2_max") else \
                    f"within ±{limit:g}"
                raise ValueError(f"{f.name} must be {within} (got {value!r})")
            object.__setattr__(self, f.name, value)
        for name in _POSITIVE:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0 (got {getattr(self, name)!r})")
        for name in _NON_NEGATIVE:
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0 (got {getattr(self, name)!r})")
        if not self.q2_min < self.q2_max:
            raise ValueError(
                f"q2_min must be < q2_max (got q2_min={self.q2_min!r}, q2_max={self.q2_max!r})"
            )
        _check_inertia(self)
        object.__setattr__(
            self,
            "kernel_args",
            (self.m1, self.m2, self.m3, self.l1, self.lc1, self.lc3,
             self.I1z, self.I2z, self.I3z, self.g),
        )
        object.__setattr__(self, "kernel_constants", _generated.constants(self.kernel_args))

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the settable fields, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.init)

    def replace(self, **changes: float) -> RPRParams:
        """A copy with some fields changed, validated like a new object."""
        unknown = set(changes) - set(self.field_names())
        if unknown:
            raise ValueError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, float]:
        """The settable fields as a plain dict (JSON-ready)."""
        return {name: getattr(self, name) for name in self.field_names()}

    @classmethod
    def from_dict(cls, data: Any) -> RPRParams:
        """Build from a mapping of field names; unknown names raise ``ValueError``."""
        if not isinstance(data, dict):
            raise ValueError(
                f"parameters must be a mapping of field names (got {type(data).__name__})")
        unknown = set(data) - set(cls.field_names())
        if unknown:
            raise ValueError(f"unknown parameter(s): {excerpt_names(unknown)}")
        return cls(**data)

    @property
    def horizontal(self) -> bool:
        """True when the arm moves in the horizontal plane (no gravity)."""
        return self.g == 0.0
