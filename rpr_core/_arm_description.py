"""An arm's description, checked: DH joints, links, gravity, limits (the data of ``rpr_core.arm``).

Every refused field raises a ``ValueError`` that names it as the description writes it
(``joints[1].type``, ``links[0].inertia``, ``limits[2]``) and quotes the refused value.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rpr_core._excerpt import excerpt, excerpt_names
from rpr_core._validate import finite_float, vec3

__all__ = ["MAX_JOINTS", "MAXIMA", "Joint", "Link", "parse_gravity", "parse_joints",
           "parse_limits", "parse_links", "parse_text"]

MAX_JOINTS = 4

# Largest magnitude of each kind of field: generous for a classroom arm (and for every RPRParams,
# whose MAXIMA they cover), small enough that D(q), g(q) and the forces stay far from overflow.
MAXIMA: dict[str, float] = {
    "length": 10.0,  # a, d, COM coordinates [m]
    "angle": 100.0,  # alpha, theta [rad]
    "mass": 1000.0,  # [kg]
    "inertia": 1000.0,  # each entry [kg·m²]
    "gravity": 100.0,  # each component [m/s²]
    "limit": 1e4,  # a prismatic joint's stroke [m], either sign
    "name": 64.0,  # characters
    "source": 500.0,  # characters
}

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def _number(where: str, value: Any, maximum: float) -> float:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a real number (got {excerpt(value)})")
    f = finite_float(value)
    if f is None:
        raise ValueError(f"{where} must be finite (got {excerpt(value)})")
    if abs(f) > maximum:
        raise ValueError(f"{where} must be within ±{maximum:g} (got {f!r})")
    return f


def _vector(where: str, value: Any, maximum: float) -> Vec3:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return vec3(where, value, strict=True, maximum=maximum)


@dataclass(frozen=True)
class Joint:
    """One row of a standard DH table: A_i = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α).

    The joint variable q_i adds to ``theta`` (type "R") or to ``d`` (type "P"); the given values
    are the offsets. Lengths in [m], angles in [rad].
    """

    type: str
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        _check_joint(self, "joint")

    @property
    def prismatic(self) -> bool:
        return self.type == "P"


def _check_joint(j: Joint, where: str) -> None:
    if j.type not in ("R", "P"):
        raise ValueError(f"{where}.type must be 'R' or 'P' (got {excerpt(j.type)})")
    for name in ("a", "d"):
        object.__setattr__(j, name, _number(f"{where}.{name}", getattr(j, name),
                                            MAXIMA["length"]))
    for name in ("alpha", "theta"):
        object.__setattr__(j, name, _number(f"{where}.{name}", getattr(j, name),
                                            MAXIMA["angle"]))


@dataclass(frozen=True)
class Link:
    """A link's mass [kg] > 0, centre of mass from the origin of DH frame i, in frame i [m], and
    inertia about the COM in frame i [kg·m²] (3×3, symmetric positive semi-definite)."""

    mass: float
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia: Mat3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        _check_link(self, "link")


def _matrix(where: str, value: Any) -> Mat3:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{where} must be a 3×3 matrix (got {excerpt(value)})")
    rows = tuple(_vector(f"{where}[{r}]", row, MAXIMA["inertia"]) for r, row in enumerate(value))
    return rows  # type: ignore[return-value]


def _check_link(link: Link, where: str) -> None:
    mass = _number(f"{where}.mass", link.mass, MAXIMA["mass"])
    if not mass > 0.0:
        raise ValueError(f"{where}.mass must be > 0 (got {mass!r})")
    com = _vector(f"{where}.com", link.com, MAXIMA["length"])
    inertia = _matrix(f"{where}.inertia", link.inertia)
    M = np.array(inertia)
    scale = float(np.abs(M).max())
    eig = np.linalg.eigvalsh(M) if scale > 0.0 else np.zeros(3)
    if not np.array_equal(M, M.T) or eig[0] < -1e-12 * scale:
        raise ValueError(f"{where}.inertia must be symmetric positive semi-definite "
                         f"(got {excerpt(inertia, 80)})")
    object.__setattr__(link, "mass", mass)
    object.__setattr__(link, "com", com)
    object.__setattr__(link, "inertia", inertia)


def _rows(where: str, value: Any) -> list[Any]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
        raise ValueError(f"{where} must be a list (got {excerpt(value)})")
    if not 1 <= len(value) <= MAX_JOINTS:
        raise ValueError(f"an arm has at least 1 and at most {MAX_JOINTS} joints "
                         f"(got {len(value)})")
    return list(value)


def _mapping(where: str, row: Any, keys: tuple[str, ...], required: tuple[str, ...]) -> dict:
    if not isinstance(row, Mapping):
        raise ValueError(f"{where} must be a mapping of {', '.join(keys)} (got {excerpt(row)})")
    unknown = set(row) - set(keys)
    if unknown:
        raise ValueError(f"{where} has unknown key(s): {excerpt_names(unknown)}")
    missing = [k for k in required if k not in row]
    if missing:
        raise ValueError(f"{where} lacks {', '.join(missing)}")
    return dict(row)


def parse_joints(value: Any) -> tuple[Joint, ...]:
    """Joints from ``Joint`` objects or mappings with type, a, alpha, d, theta."""
    out = []
    for i, row in enumerate(_rows("joints", value)):
        where = f"joints[{i}]"
        joint = row
        if not isinstance(row, Joint):
            joint = Joint.__new__(Joint)
            fields = _mapping(where, row, ("type", "a", "alpha", "d", "theta"), ("type",))
            for name in ("a", "alpha", "d", "theta"):
                object.__setattr__(joint, name, fields.get(name, 0.0))
            object.__setattr__(joint, "type", fields["type"])
        _check_joint(joint, where)
        out.append(joint)
    return tuple(out)


def parse_links(value: Any, n: int) -> tuple[Link, ...]:
    """Links from ``Link`` objects or mappings with mass, com, inertia; one per joint."""
    rows = _rows("links", value)
    if len(rows) != n:
        raise ValueError(f"links must have one entry per joint (got {len(rows)} for {n} joints)")
    out = []
    for i, row in enumerate(rows):
        where = f"links[{i}]"
        link = row
        if not isinstance(row, Link):
            link = Link.__new__(Link)
            fields = _mapping(where, row, ("mass", "com", "inertia"), ("mass",))
            object.__setattr__(link, "mass", fields["mass"])
            object.__setattr__(link, "com", fields.get("com", (0.0, 0.0, 0.0)))
            object.__setattr__(link, "inertia", fields.get("inertia", ((0.0,) * 3,) * 3))
        _check_link(link, where)
        out.append(link)
    return tuple(out)


def parse_gravity(value: Any) -> Vec3:
    """The gravity vector in frame 0 [m/s²], each component within ±100."""
    return _vector("gravity", value, MAXIMA["gravity"])


def parse_limits(value: Any, joints: tuple[Joint, ...]) -> tuple[tuple[float, float] | None, ...]:
    """Per joint ``None`` or, for a prismatic joint only, its stroke ``(lo, hi)`` with lo < hi."""
    n = len(joints)
    if value is None:
        return (None,) * n
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
        raise ValueError(f"limits must be a list with one entry per joint (got {excerpt(value)})")
    if len(value) != n:
        raise ValueError(f"limits must have one entry per joint (got {len(value)} for {n} joints)")
    out: list[tuple[float, float] | None] = []
    for i, (given, joint) in enumerate(zip(value, joints)):
        where = f"limits[{i}]"
        if given is None:
            out.append(None)
            continue
        if not joint.prismatic:
            raise ValueError(f"{where}: only a prismatic joint may have limits "
                             f"(joints[{i}].type is 'R'; got {excerpt(given)})")
        lim = given.tolist() if isinstance(given, np.ndarray) else given
        if not isinstance(lim, (list, tuple)) or len(lim) != 2:
            raise ValueError(f"{where} must be null or [lo, hi] (got {excerpt(lim)})")
        lo = _number(f"{where}[0]", lim[0], MAXIMA["limit"])
        hi = _number(f"{where}[1]", lim[1], MAXIMA["limit"])
        if not lo < hi:
            raise ValueError(f"{where} must have lo < hi (got [{lo!r}, {hi!r}])")
        out.append((lo, hi))
    return tuple(out)


def parse_text(where: str, value: Any, *, empty: bool) -> str:
    """A name or source line: a printable string, not too long (non-empty unless ``empty``)."""
    if not isinstance(value, str):
        raise ValueError(f"{where} must be a string (got {excerpt(value)})")
    limit = int(MAXIMA[where])
    if len(value) > limit:
        raise ValueError(f"{where} must be at most {limit} characters (got {excerpt(value)})")
    if not value and not empty:
        raise ValueError(f"{where} must not be empty")
    if not value.isprintable():
        raise ValueError(f"{where} must be printable text (got {excerpt(value)})")
    return value
