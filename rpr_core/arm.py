"""Any serial arm of 1-4 joints from its Denavit-Hartenberg table: ``Arm``, its dynamics at once.

An ``Arm`` is a validated, frozen description: standard DH rows (Spong, Hutchinson & Vidyasagar,
*Robot Modeling and Control*, Ch. 3, the Denavit-Hartenberg convention:
A_i = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α)), one link
per joint (mass, COM and inertia about the COM, in DH frame i), gravity in frame 0, and strokes of
the prismatic joints. Its methods give the Euler-Lagrange quantities of Spong Ch. 7 (D(q), the
Christoffel symbols, C(q, q̇), g(q), energy, inverse and forward dynamics) and the Newton-Euler
recursion, for one state (shape (n,)) or any batch (shape (..., n)).

The numbers come from one recursion (``rpr_core._arm_rnea``) traced once per arm into
straight-line kernels (``rpr_core._arm_kernels``): no sympy, no waiting. The seed's RPR arm,
built by ``Arm.from_rpr``, delegates every method to ``rpr_core.dynamics``, ``kinematics`` and
``newton_euler``, so its numbers are exactly the lab's.

Presets (``Arm.presets()``) live in ``rpr_core/arms/*.json``, each with its place in the
literature in ``source``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rpr_core import _generated, dynamics, kinematics
from rpr_core._arm_description import (
    MAX_JOINTS,
    MAXIMA,
    Joint,
    Link,
    parse_gravity,
    parse_joints,
    parse_limits,
    parse_links,
    parse_text,
)
from rpr_core._arm_kernels import Kernels, kernels, n_outputs
from rpr_core._arm_rnea import DHModel, JointModel, LinkModel, frames, rnea, snapped_cos_sin
from rpr_core._excerpt import excerpt, excerpt_names
from rpr_core._validate import as_vector, as_vectors
from rpr_core.dynamics import _sincos
from rpr_core.newton_euler import NewtonEulerResult
from rpr_core.newton_euler import newton_euler as _seed_newton_euler
from rpr_core.params import RPRParams

__all__ = ["MAX_JOINTS", "MAXIMA", "Arm", "ArmNewtonEuler", "Joint", "Link", "seed_arm"]

_FIELDS = ("name", "joints", "links", "gravity", "limits", "source")
_RPR_SOURCE = ("Spong, Hutchinson & Vidyasagar, Robot Modeling and Control, Problem 7.9: the "
               "planar RPR arm (the seed's worked solution, docs/seed)")
# The presets in the order a course meets them; any other file in rpr_core/arms follows, sorted.
_ORDER = ("rpr", "planar-rr", "planar-rrr", "cartesian-ppp", "cylindrical-rpp", "scara")
_k: Any = _generated  # the seed's generated kernels, untyped (floats and arrays alike)
# States per kernel call on the batched path (as rpr_core.dynamics: the temporaries stay in cache)
_CHUNK = 8192


@dataclass(frozen=True)
class ArmNewtonEuler:
    """The Newton-Euler recursion at one state (Spong Ch. 7, Newton-Euler); rows are links 1..n.

    Attributes
    ----------
    omega, alpha : ndarray, shape (n, 3)
        Angular velocity [rad/s] and acceleration [rad/s²] of link i, in DH frame i.
    a_c : ndarray, shape (n, 3)
        Acceleration of link i's centre of mass [m/s²], in frame i.
    f : ndarray, shape (n, 3)
        Force on link i by link i−1 [N], in frame i.
    tau : ndarray, shape (n, 3)
        Moment on link i by link i−1 about the origin of frame i−1 [N·m], in frame i.
    omega_world, alpha_world, a_c_world, f_world, tau_world : ndarray, shape (n, 3)
        The same vectors in frame 0.
    u : ndarray, shape (n,)
        Joint efforts: τ_i · z_{i−1} (revolute) or f_i · z_{i−1} (prismatic) [N·m or N].
    """

    omega: np.ndarray
    alpha: np.ndarray
    a_c: np.ndarray
    f: np.ndarray
    tau: np.ndarray
    omega_world: np.ndarray
    alpha_world: np.ndarray
    a_c_world: np.ndarray
    f_world: np.ndarray
    tau_world: np.ndarray
    u: np.ndarray


def _model(joints: tuple[Joint, ...], links: tuple[Link, ...],
           gravity: tuple[float, float, float]) -> DHModel:
    jm = []
    for j in joints:
        ct, st = snapped_cos_sin(j.theta)
        ca, sa = snapped_cos_sin(j.alpha)
        jm.append(JointModel(j.prismatic, j.a, j.d, ct, st, ca, sa))
    lm = tuple(LinkModel(link.mass, link.com, link.inertia) for link in links)
    return DHModel(tuple(jm), lm, gravity)


def _inertia_at(model: DHModel, q: list[float]) -> np.ndarray:
    """D(q) by columns RNEA(q, 0, e_j) without gravity, over floats."""
    n = len(model.joints)
    qv = [x if j.prismatic else (math.cos(x), math.sin(x)) for j, x in zip(model.joints, q)]
    cols = [rnea(model, qv, [0.0] * n, [float(k == j) for k in range(n)], gravity=False).u
            for j in range(n)]
    return np.array(cols, dtype=float).T


def _check_inertia(model: DHModel) -> None:
    """Refuse an arm whose D(q) is singular at q = 0: some joint moves nothing with inertia."""
    D = _inertia_at(model, [0.0] * len(model.joints))
    D = 0.5 * (D + D.T)
    eig, vec = np.linalg.eigh(D)
    if eig[-1] > 0.0 and eig[0] > 1e-12 * eig[-1]:
        return
    v = np.abs(vec[:, 0])
    moving = [i for i in range(len(v)) if v[i] > 0.1 * v.max()]
    names = " and ".join(f"joints[{i}]" for i in moving)
    links = ", ".join(f"links[{i}]" for i in range(min(moving), len(v)))
    raise ValueError(
        f"D(q) is singular at q = 0 (smallest eigenvalue {eig[0]:.3g}, largest {eig[-1]:.3g}): "
        f"a motion of {names} moves no mass and no inertia, so nothing resists it and q̈ is not "
        f"determined; give one of {links} a mass off that joint's axis or an inertia about it")


@dataclass(frozen=True)
class Arm:
    """A serial arm of 1-4 joints described by its DH table, validated on construction.

    Build one with ``Arm.from_dh``, ``Arm.from_dict``, ``Arm.from_json``, ``Arm.from_rpr`` or
    ``Arm.preset``. Arms are frozen and hashable; two arms are equal when their descriptions
    (``to_dict``) are (``rpr``, set by ``from_rpr``, is not compared).

    Attributes
    ----------
    name : str
    joints : tuple of Joint
        DH rows; joint i's variable adds to ``theta`` (type "R") or ``d`` (type "P").
    links : tuple of Link
        Link i's mass, COM from the origin of DH frame i and inertia about the COM, in frame i.
    gravity : tuple of 3 floats
        Gravity in frame 0 [m/s²].
    limits : tuple
        Per joint ``None`` or the stroke ``(lo, hi)`` of a prismatic joint [m].
    source : str
        Where the arm appears in the literature.
    rpr : RPRParams or None
        The seed's parameters, for an arm built by ``from_rpr`` (its methods delegate to them).
    """

    name: str
    joints: tuple[Joint, ...]
    links: tuple[Link, ...]
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    limits: tuple[tuple[float, float] | None, ...] | None = None
    source: str = ""
    rpr: RPRParams | None = field(default=None, compare=False)
    _model: DHModel = field(init=False, repr=False, compare=False)
    _key: str = field(init=False, repr=False, compare=False)
    _kernels: Kernels | None = field(init=False, repr=False, compare=False, default=None)
    _tau_state: Any = field(init=False, repr=False, compare=False, default=None)
    _mb_state: Any = field(init=False, repr=False, compare=False, default=None)
    _fd_state: Any = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        name = parse_text("name", self.name, empty=False)
        source = parse_text("source", self.source, empty=True)
        joints = parse_joints(self.joints)
        links = parse_links(self.links, len(joints))
        gravity = tuple(v + 0.0 for v in parse_gravity(self.gravity))
        limits = parse_limits(self.limits, joints)
        if self.rpr is not None and not isinstance(self.rpr, RPRParams):
            raise ValueError(f"rpr must be an RPRParams or None (got {excerpt(self.rpr)})")
        for k, v in (("name", name), ("source", source), ("joints", joints), ("links", links),
                     ("gravity", gravity), ("limits", limits)):
            object.__setattr__(self, k, v)
        model = _model(joints, links, gravity)  # type: ignore[arg-type]
        if self.rpr is None:  # RPRParams has its own exact rule (params._check_inertia)
            _check_inertia(model)
        object.__setattr__(self, "_model", model)
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        object.__setattr__(self, "_key", hashlib.sha256(text.encode()).hexdigest())

    # ---- construction ------------------------------------------------------------------------

    @classmethod
    def from_dh(cls, *, joints: Any, links: Any, gravity: Any = (0.0, -9.81, 0.0),
                limits: Any = None, name: str = "arm", source: str = "") -> Arm:
        """An arm from its DH rows and links.

        Parameters
        ----------
        joints : sequence of Joint or mapping
            Each ``{"type": "R"|"P", "a", "alpha", "d", "theta"}`` (missing numbers are 0).
        links : sequence of Link or mapping
            Each ``{"mass", "com", "inertia"}``, one per joint.
        gravity : 3 numbers
            In frame 0 [m/s²].
        limits : sequence or None
            Per joint ``None`` or ``[lo, hi]`` (prismatic joints only).
        name, source : str

        Raises
        ------
        ValueError
            Naming the refused field (``joints[1].type``, ``links[0].mass``, ...).

        Examples
        --------
        >>> arm = Arm.from_dh(joints=[{"type": "R", "a": 1.0}],
        ...                   links=[{"mass": 1.0, "com": [-0.5, 0, 0]}])
        >>> arm.types, arm.n
        ('R', 1)
        """
        return cls(name=name, joints=joints, links=links, gravity=gravity, limits=limits,
                   source=source)

    @classmethod
    def from_dict(cls, data: Any) -> Arm:
        """An arm from its description (``to_dict``'s shape); unknown keys are refused."""
        if not isinstance(data, dict):
            raise ValueError(f"an arm description must be a mapping (got {excerpt(data)})")
        unknown = set(data) - set(_FIELDS)
        if unknown:
            raise ValueError(f"unknown key(s) in the arm description: {excerpt_names(unknown)}")
        missing = [k for k in ("joints", "links") if k not in data]
        if missing:
            raise ValueError(f"the arm description lacks {' and '.join(missing)}")
        return cls.from_dh(**{k: data[k] for k in _FIELDS if k in data})

    @classmethod
    def from_json(cls, path: Any) -> Arm:
        """An arm from a JSON file (a path), or from JSON text that starts with ``{``."""
        if isinstance(path, str) and path.lstrip().startswith("{"):
            text, where = path, "the JSON text"
        else:
            where = str(path)
            try:
                text = Path(path).read_text(encoding="utf-8")
            except (OSError, TypeError, ValueError) as e:
                raise ValueError(f"cannot read arm file {excerpt(where)}: {e}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"{excerpt(where)} is not valid JSON: {e}") from None
        return cls.from_dict(data)

    @classmethod
    def from_rpr(cls, params: RPRParams | None = None) -> Arm:
        """The seed's planar RPR arm (Spong Problem 7.9) as a DH arm; its methods delegate.

        DH rows as ``rpr_core.kinematics.dh_table``: (0, 90°, 0, 90° + q1), (0, −90°, l1 + q2,
        0), (l3, 0, 0, −90° + q3). COMs in the DH frames: (0, 0, lc1), the origin of frame 2,
        (lc3 − l3, 0, 0); each inertia about the axis out of the page (z0), the stroke
        [q2_min, q2_max], gravity (0, −g, 0).
        """
        p = RPRParams() if params is None else params
        if not isinstance(p, RPRParams):
            raise ValueError(f"params must be an RPRParams (got {excerpt(p)})")
        h = 0.5 * math.pi
        joints = (Joint("R", 0.0, h, 0.0, h), Joint("P", 0.0, -h, p.l1, 0.0),
                  Joint("R", p.l3, 0.0, 0.0, -h))

        def diag(x: float, y: float, z: float) -> Any:
            return ((x, 0.0, 0.0), (0.0, y, 0.0), (0.0, 0.0, z))

        links = (Link(p.m1, (0.0, 0.0, p.lc1), diag(0.0, p.I1z, 0.0)),
                 Link(p.m2, (0.0, 0.0, 0.0), diag(0.0, 0.0, p.I2z)),
                 Link(p.m3, (p.lc3 - p.l3, 0.0, 0.0), diag(0.0, 0.0, p.I3z)))
        return cls(name="rpr", joints=joints, links=links, gravity=(0.0, -p.g, 0.0),
                   limits=(None, (p.q2_min, p.q2_max), None), source=_RPR_SOURCE, rpr=p)

    @staticmethod
    def presets() -> tuple[str, ...]:
        """The names of the preset arms, "rpr" (the default, the seed's arm) first."""
        return _preset_names()

    @staticmethod
    def preset(name: str) -> Arm:
        """A preset arm by name (``presets()``); "rpr" is ``Arm.from_rpr()``."""
        if name not in _preset_names():
            raise ValueError(f"unknown preset {excerpt(name)} "
                             f"(known: {', '.join(_preset_names())})")
        return _preset(name)

    def replace(self, **changes: Any) -> Arm:
        """A validated copy with some description fields changed (drops ``rpr``)."""
        unknown = set(changes) - set(_FIELDS)
        if unknown:
            raise ValueError(f"unknown field(s): {excerpt_names(unknown)}")
        if not changes:
            return self
        fields = {k: getattr(self, k) for k in _FIELDS}
        fields.update(changes)
        return Arm(**fields)

    # ---- description -------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The description as plain JSON-ready data (``from_dict`` reads it back)."""
        return {
            "name": self.name,
            "joints": [{"type": j.type, "a": j.a, "alpha": j.alpha, "d": j.d, "theta": j.theta}
                       for j in self.joints],
            "links": [{"mass": k.mass, "com": list(k.com),
                       "inertia": [list(r) for r in k.inertia]} for k in self.links],
            "gravity": list(self.gravity),
            "limits": [None if lim is None else list(lim)
                       for lim in self.limits],  # type: ignore[union-attr]
            "source": self.source,
        }

    def to_json(self) -> str:
        """The description as JSON text (two-space indent)."""
        return json.dumps(self.to_dict(), indent=2) + "\n"

    @property
    def key(self) -> str:
        """SHA-256 (hex) of the canonical JSON of ``to_dict()``: the arm's cache key."""
        return self._key

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def types(self) -> str:
        """The joint types in order, e.g. "RPR"."""
        return "".join(j.type for j in self.joints)

    @property
    def kernels(self) -> Kernels:
        """The arm's compiled kernels (``rpr_core._arm_kernels``), made on first use."""
        k = self._kernels
        if k is None:
            k = kernels(self._key, self._model)
            object.__setattr__(self, "_kernels", k)
        return k

    # ---- kinematics --------------------------------------------------------------------------

    def _eval(self, kind: str, **arrays: Any) -> np.ndarray:
        shape, checked = as_vectors(self.n, **arrays)
        return _evaluate(self.kernels, kind, shape, checked)

    def frame_transforms(self, q: Any) -> np.ndarray:
        """T_0^i = A_1 ⋯ A_i, i = 0..n (T_0^0 = I): the DH frames in frame 0 (Spong Ch. 3).

        Parameters
        ----------
        q : array_like, shape (..., n)

        Returns
        -------
        ndarray, shape (..., n+1, 4, 4)
        """
        if self.rpr is not None:
            T = kinematics.frame_transforms(q, self.rpr)
            out = np.empty(T.shape[:-3] + (4, 4, 4))
            out[..., 0, :, :] = np.eye(4)
            out[..., 1:, :, :] = T
            return out
        K = self._eval("kinematics", q=q)
        n = self.n
        out = np.zeros(K.shape[:-1] + (n + 1, 4, 4))
        out[..., 0, :, :] = np.eye(4)
        blocks = K[..., : 12 * n].reshape(K.shape[:-1] + (n, 12))
        out[..., 1:, :3, :3] = blocks[..., :9].reshape(K.shape[:-1] + (n, 3, 3))
        out[..., 1:, :3, 3] = blocks[..., 9:]
        out[..., 1:, 3, 3] = 1.0
        return out

    def joint_positions(self, q: Any) -> np.ndarray:
        """Origins of DH frames 0..n in frame 0 [m] (frame 0's is the base).

        Returns
        -------
        ndarray, shape (..., n+1, 3)
        """
        return self.frame_transforms(q)[..., :, :3, 3]

    def com_positions(self, q: Any) -> np.ndarray:
        """Centres of mass of links 1..n in frame 0 [m]: p_ci = o_i + R_0^i r_ci.

        Returns
        -------
        ndarray, shape (..., n, 3)
        """
        if self.rpr is not None:
            return kinematics.com_positions(q, self.rpr)
        K = self._eval("kinematics", q=q)
        return K[..., 12 * self.n:].reshape(K.shape[:-1] + (self.n, 3))

    def linear_jacobians(self, q: Any) -> np.ndarray:
        """Linear velocity Jacobians of the COMs, v_ci = J_vi q̇ (Spong Ch. 5; seed eq. (2)).

        Column j of J_vi is z_{j} × (p_ci − o_{j}) for a revolute joint and z_{j} for a prismatic
        one (frame j carries joint j+1's axis, 0-based), and zero for joints beyond link i.

        Returns
        -------
        ndarray, shape (..., n, 3, n)
            ``out[..., i, :, :]`` is J_v(i+1).
        """
        if self.rpr is not None:
            return kinematics.linear_jacobians(q, self.rpr)
        T = self.frame_transforms(q)
        p_c = self.com_positions(q)
        z, o = T[..., :-1, :3, 2], T[..., :-1, :3, 3]  # axis and origin of joint j+1's frame j
        J = np.zeros(p_c.shape[:-2] + (self.n, 3, self.n))
        for i in range(self.n):
            for j, joint in enumerate(self.joints[: i + 1]):
                J[..., i, :, j] = (z[..., j, :] if joint.type == "P"
                                   else np.cross(z[..., j, :], p_c[..., i, :] - o[..., j, :]))
        return J

    def angular_jacobians(self, q: Any) -> np.ndarray:
        """Angular velocity Jacobians, ω_i = J_ωi q̇ (Spong Ch. 5; seed eq. (1)).

        Column j of J_ωi is z_{j} for a revolute joint j+1 ≤ i+1, zero otherwise.

        Returns
        -------
        ndarray, shape (..., n, 3, n)
        """
        if self.rpr is not None:
            return kinematics.angular_jacobians(q, self.rpr)
        z = self.frame_transforms(q)[..., :-1, :3, 2]
        J = np.zeros(z.shape[:-2] + (self.n, 3, self.n))
        for i in range(self.n):
            for j, joint in enumerate(self.joints[: i + 1]):
                if joint.type == "R":
                    J[..., i, :, j] = z[..., j, :]
        return J

    # ---- Euler-Lagrange ----------------------------------------------------------------------

    def inertia_matrix(self, q: Any) -> np.ndarray:
        """Inertia matrix D(q) (Spong Ch. 7; seed eqs. (3)-(10)).

        Column j is RNEA(q, 0, e_j) without gravity: the efforts that give q̈ = e_j from rest.

        Parameters
        ----------
        q : array_like, shape (..., n)

        Returns
        -------
        D : ndarray, shape (..., n, n)
            Symmetric positive definite.
        """
        if self.rpr is not None:
            return dynamics.inertia_matrix(q, self.rpr)
        return _symmetric(self._eval("inertia", q=q), self.n)

    def christoffel_symbols(self, q: Any) -> np.ndarray:
        """Christoffel symbols (first kind) c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k).

        Spong Ch. 7; seed eq. (11).

        Obtained exactly (no differencing) by polarization of the quadratic form
        h(q̇)_k = Σ_ij c_ijk q̇_i q̇_j = RNEA(q, q̇, 0) without gravity.

        Returns
        -------
        c : ndarray, shape (..., n, n, n)
            ``c[..., i, j, k]`` = c_ijk (0-based; k is the row of the equation), c_ijk = c_jik.
        """
        if self.rpr is not None:
            return dynamics.christoffel_symbols(q, self.rpr)
        c = self._eval("christoffel", q=q)
        return c.reshape(c.shape[:-1] + (self.n,) * 3)

    def coriolis_matrix(self, q: Any, qd: Any) -> np.ndarray:
        """Coriolis and centrifugal matrix, C_kj = Σ_i c_ijk q̇_i (Spong Ch. 7; seed eqs. (12)-(22)).

        Returns
        -------
        C : ndarray, shape (..., n, n)
        """
        if self.rpr is not None:
            return dynamics.coriolis_matrix(q, qd, self.rpr)
        shape, (qa, qda) = as_vectors(self.n, q=q, qd=qd)
        c = _evaluate(self.kernels, "christoffel", shape, [qa])
        c = c.reshape(shape + (self.n,) * 3)
        return np.einsum("...ijk,...i->...kj", c, qda)

    def inertia_matrix_dot(self, q: Any, qd: Any) -> np.ndarray:
        """Ḋ = Σ_i ∂D/∂q_i q̇_i, with ∂d_kj/∂q_i = c_ijk + c_ikj (Ḋ − 2C is skew; Spong Ch. 7).

        Returns
        -------
        D_dot : ndarray, shape (..., n, n)
        """
        if self.rpr is not None:
            return dynamics.inertia_matrix_dot(q, qd, self.rpr)
        shape, (qa, qda) = as_vectors(self.n, q=q, qd=qd)
        c = _evaluate(self.kernels, "christoffel", shape, [qa])
        c = c.reshape(shape + (self.n,) * 3)
        return np.einsum("...ijk,...i->...kj", c + np.swapaxes(c, -1, -2), qda)

    def gravity_vector(self, q: Any) -> np.ndarray:
        """Gravity vector g(q) = ∂P/∂q (Spong Ch. 7; seed eq. (24)), = RNEA(q, 0, 0).

        Returns
        -------
        g : ndarray, shape (..., n)
        """
        if self.rpr is not None:
            return dynamics.gravity_vector(q, self.rpr)
        return self._eval("gravity", q=q)

    def energy(self, q: Any, qd: Any) -> tuple[Any, Any]:
        """Kinetic energy T = ½ q̇ᵀ D(q) q̇, potential energy P = −Σ m_i gᵀ p_ci (seed eq. (23)).

        Returns
        -------
        T, P : float or ndarray, shape (...)
            [J]; floats for a single state. P is 0 at q with every COM at the base's height.
        """
        if self.rpr is not None:
            return dynamics.energy(q, qd, self.rpr)
        E = self._eval("energy", q=q, qd=qd)
        if E.ndim == 1:
            return float(E[0]), float(E[1])
        return E[..., 0], E[..., 1]

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """Joint efforts τ = D(q) q̈ + C(q, q̇) q̇ + g(q) (Euler-Lagrange, seed eq. (25)), by the RNEA.

        One state of float arrays takes the arm's straight-line kernel (no checks beyond
        finiteness and shape); anything else is validated and evaluated in batches.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (..., n)
            Joint positions [rad or m], velocities, accelerations (broadcast together).

        Returns
        -------
        tau : ndarray, shape (..., n)
            [N·m for revolute, N for prismatic joints].
        """
        if self.rpr is not None:
            return dynamics.inverse_dynamics(q, qd, qdd, self.rpr)
        f = self._tau_state
        if f is None:
            f = self.kernels.get("tau", "state")
            object.__setattr__(self, "_tau_state", f)
        tau = f(q, qd, qdd)
        if tau is not None:
            return tau
        return self._eval("tau", q=q, qd=qd, qdd=qdd)

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> np.ndarray:
        """Joint accelerations q̈ solving D(q) q̈ = τ − C(q, q̇) q̇ − g(q) (seed eq. (25)).

        D is factored numerically (an unrolled LDLᵀ), never inverted symbolically.

        Returns
        -------
        qdd : ndarray, shape (..., n)

        Raises
        ------
        ValueError
            Also where D(q) is singular to working precision (q̈ is not determined there).
        """
        if self.rpr is not None:
            return dynamics.forward_dynamics(q, qd, tau, self.rpr)
        f = self._fd_state
        if f is None:
            f = self.kernels.get("forward", "state")
            object.__setattr__(self, "_fd_state", f)
        qdd = f(q, qd, tau)  # None for anything but one float state, or where D is singular
        if qdd is not None:
            return qdd
        return self._eval("forward", q=q, qd=qd, tau=tau)

    def mass_and_bias(self, q: Any, qd: Any) -> tuple[np.ndarray, np.ndarray]:
        """D(q) and the bias b = C(q, q̇) q̇ + g(q) at one state: the simulator's D q̈ = τ − b.

        Returns
        -------
        D : ndarray, shape (n, n)
        b : ndarray, shape (n,)
        """
        if self.rpr is not None:
            out = _seed_mass_bias_state(q, qd, self.rpr)
            if out is not None:
                return out
        else:
            f = self._mb_state
            if f is None:
                f = self.kernels.get("mass_bias", "state")
                object.__setattr__(self, "_mb_state", f)
            out = f(q, qd)
            if out is not None:
                return out
        qa = as_vector("q", q, self.n)
        qda = as_vector("qd", qd, self.n)
        if qa.shape != (self.n,) or qda.shape != (self.n,):
            raise ValueError(f"mass_and_bias takes one state: q and qd of shape ({self.n},) "
                             f"(got {qa.shape} and {qda.shape})")
        if self.rpr is not None:
            v = _generated_mass_bias(qa, qda, self.rpr)
        else:
            v = self.kernels.get("mass_bias", "floats")(*qa.tolist(), *qda.tolist())
        m = self.n * (self.n + 1) // 2
        return _symmetric(np.array(v[:m], dtype=float), self.n), np.array(v[m:], dtype=float)

    def newton_euler(self, q: Any, qd: Any, qdd: Any) -> ArmNewtonEuler:
        """The Newton-Euler recursion at one state (Spong Ch. 7; seed eqs. (26)-(46)).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)

        Returns
        -------
        ArmNewtonEuler
            Per-link ω, α, a_c, f, τ in the link frames and in frame 0, and the efforts u
            (equal to ``inverse_dynamics``).
        """
        if self.rpr is not None:
            return _from_seed(_seed_newton_euler(q, qd, qdd, self.rpr))
        vals = [as_vector(k, x, self.n) for k, x in (("q", q), ("qd", qd), ("qdd", qdd))]
        for k, a in zip(("q", "qd", "qdd"), vals):
            if a.shape != (self.n,):
                raise ValueError(f"{k} must have shape ({self.n},), got shape {a.shape}")
        qv = [x if j.prismatic else (math.cos(x), math.sin(x))
              for j, x in zip(self._model.joints, vals[0].tolist())]
        rec = rnea(self._model, qv, vals[1].tolist(), vals[2].tolist(), gravity_as_base=False)
        R0 = np.array(frames(self._model, qv)[0], dtype=float)
        return _assemble(R0, (rec.omega, rec.alpha, rec.a_c, rec.f, rec.tau), rec.u)


def _assemble(R0: np.ndarray, link_vectors: tuple[Any, ...], u: Any) -> ArmNewtonEuler:
    """ω, α, a_c, f, τ per link (link frames), rotated to frame 0 by R0[i] = R_0^{i+1}."""
    arrays = [np.array(v, dtype=float) for v in link_vectors]
    world = [np.einsum("iab,ib->ia", R0, v) for v in arrays]
    names = ("omega", "alpha", "a_c", "f", "tau")
    fields = dict(zip(names, arrays)) | {f"{k}_world": w for k, w in zip(names, world)}
    return ArmNewtonEuler(**fields, u=np.array(u, dtype=float))


def _from_seed(r: NewtonEulerResult) -> ArmNewtonEuler:
    """The seed's recursion in the contract's shape (its numbers unchanged)."""
    return _assemble(r.R_0, (r.omega, r.alpha, r.a_c, r.f, r.tau), r.u)


def _seed_mass_bias_state(q: Any, qd: Any,
                          p: RPRParams) -> tuple[np.ndarray, np.ndarray] | None:
    """The simulator's kernel for the seed's arm at one plain float state (else None)."""
    flat = dynamics._fast(q, qd)
    if flat is None:
        return None
    d11, d12, d13, d22, d23, d33, h1, h2, h3 = _k.mass_bias(*flat, p.kernel_constants)
    D = np.empty((3, 3))
    D[0, 0], D[1, 1], D[2, 2] = d11, d22, d33
    D[0, 1] = D[1, 0] = d12
    D[0, 2] = D[2, 0] = d13
    D[1, 2] = D[2, 1] = d23
    b = np.empty(3)
    b[0], b[1], b[2] = h1, h2, h3
    return D, b


def _generated_mass_bias(q: np.ndarray, qd: np.ndarray, p: RPRParams) -> tuple[float, ...]:
    """The simulator's kernel for the seed's arm: d11, d12, d13, d22, d23, d33, h1, h2, h3."""
    return _k.mass_bias(*q.tolist(), *qd.tolist(), p.kernel_constants)


def _symmetric(upper: np.ndarray, n: int) -> np.ndarray:
    """(..., n(n+1)/2) upper triangles, row by row, as symmetric (..., n, n) matrices."""
    M = np.empty(upper.shape[:-1] + (n, n))
    m = 0
    for k in range(n):
        for j in range(k, n):
            M[..., k, j] = upper[..., m]
            M[..., j, k] = upper[..., m]
            m += 1
    return M


def _evaluate(kern: Kernels, kind: str, shape: tuple[int, ...],
              arrays: list[np.ndarray]) -> np.ndarray:
    """A kernel over validated states: floats for one state, chunks of columns for a batch.

    Returns shape (..., n_out).
    """
    n = kern.n
    if shape == ():
        values = kern.get(kind, "floats")(*(x for a in arrays for x in a.tolist()))
        if values is None:
            raise _singular()
        return np.array(values, dtype=float)
    count = math.prod(shape)
    flat = [a.reshape(count, n) for a in arrays]
    out = np.empty((count, n_outputs(kind, n)))
    f = kern.get(kind, "batch")
    for start in range(0, count, _CHUNK):
        rows = slice(start, start + _CHUNK)
        values = f(*(a[rows, i] for a in flat for i in range(n)), sincos=_sincos)
        if values is None:
            raise _singular()
        for j, v in enumerate(values):
            out[rows, j] = v
    return out.reshape(shape + (out.shape[-1],))


def _singular() -> ValueError:
    return ValueError("D(q) is singular at this state to working precision: q̈ is not "
                      "determined (some joint moves nothing with mass or inertia there)")


@lru_cache(maxsize=None)
def _preset_names() -> tuple[str, ...]:
    found = {p.name[: -len(".json")] for p in resources.files("rpr_core").joinpath("arms")
             .iterdir() if p.name.endswith(".json")}
    first = [name for name in _ORDER if name in found or name == "rpr"]
    return tuple(first + sorted(found - set(first)))


@lru_cache(maxsize=None)
def _preset(name: str) -> Arm:
    if name == "rpr":
        return Arm.from_rpr()
    text = resources.files("rpr_core").joinpath("arms", f"{name}.json").read_text("utf-8")
    return Arm.from_json(text)


@lru_cache(maxsize=256)
def seed_arm(params: RPRParams) -> Arm:
    """``Arm.from_rpr(params)``, built once per parameter set: the lab makes a state, and so
    its arm, at every slider move."""
    return Arm.from_rpr(params)
