"""Physical parameters of the RPR arm of Problem 7.9, as one frozen, validated dataclass."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from rpr_core import _generated
from rpr_core._excerpt import excerpt

__all__ = ["RPRParams"]

# Validation rules: field -> (test, rule as said in the error message).
_POSITIVE = ("m1", "m2", "m3", "l1", "l3")
_NON_NEGATIVE = ("lc1", "lc3", "I1z", "I2z", "I3z", "g")

STANDARD_GRAVITY = 9.81  # [m/s²]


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
            names = ", ".join(excerpt(n) for n in sorted(map(str, unknown)))  # client text
            raise ValueError(f"unknown parameter(s): {names}")
        return cls(**data)

    @property
    def horizontal(self) -> bool:
        """True when the arm moves in the horizontal plane (no gravity)."""
        return self.g == 0.0
