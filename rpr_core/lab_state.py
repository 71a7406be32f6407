"""The lab's state as data: what a state file, a state link and a lecturer's broadcast carry.

A ``LabState`` is the arm (the seed's RPR with its parameters, or any ``Arm``), the joint state
(q, q̇, q̈) of its n joints, the view options and, optionally, the camera. A state without an arm
(every file written before arms other than the seed's existed) is the seed's RPR. It
round-trips exactly through JSON and through a URL query. Anything malformed raises
``ValueError`` with a message that names the field; nothing here touches disk.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qsl, urlencode

from rpr_core import RPRParams
from rpr_core._excerpt import excerpt, excerpt_names
from rpr_core._validate import strict_floats, vec3
from rpr_core.arm import Arm, seed_arm

__all__ = ["JOINT_LIMIT", "VIEW_DEFAULTS", "Camera", "LabState"]

FORMAT = "rpr-lab-state"
VERSION = 1

# View options and their defaults; the type of each default is the type a value must have.
VIEW_DEFAULTS: dict[str, Any] = {
    "show_frames": True,  # DH frames 1-3
    "show_forces": True,  # Newton-Euler forces f_i
    "show_moments": True,  # Newton-Euler moments τ_i
    "show_velocities": False,  # COM velocities
    "show_accelerations": False,  # COM accelerations
    "show_gravity": True,
    "show_trace": True,  # end-effector trace during simulation
    # Graph paper behind the plane of motion (50 cm squares). Off unless asked for: its lines,
    # each as tall as the view, are the dearest thing in the scene for a software rasterizer.
    "show_grid": False,
    "presentation": False,  # larger text and arrows for a projector
    "theme": "light",  # "light" or "dark"
}
_THEMES = ("light", "dark")
# Largest magnitude of a joint value, velocity or acceleration in a state [rad, m, /s, /s²]: far
# beyond any motion the lab shows, and far from where the dynamics would overflow.
JOINT_LIMIT = 1e12


@dataclass(frozen=True)
class Camera:
    """Camera pose in frame 0 [m]."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)

    @classmethod
    def from_dict(cls, data: Any) -> Camera:
        if not isinstance(data, dict):
            raise ValueError("camera must be an object with position, look_at and up")
        unknown = set(data) - {"position", "look_at", "up"}
        if unknown:
            raise ValueError(f"unknown camera field(s): {excerpt_names(unknown)}")
        for key in ("position", "look_at"):
            if key not in data:
                raise ValueError(f"camera.{key} is missing")
        return cls(position=vec3("camera.position", data["position"], strict=True),
                   look_at=vec3("camera.look_at", data["look_at"], strict=True),
                   up=vec3("camera.up", data.get("up", (0.0, 1.0, 0.0)), strict=True))


@dataclass(frozen=True)
class LabState:
    """Everything needed to put the lab back exactly where it was.

    ``arm`` is the arm shown: without one, the seed's RPR with ``params``; an arm made by
    ``Arm.from_rpr`` sets ``params`` to its own. Either way, after construction ``arm`` is an
    ``Arm`` and, for the seed's arm, ``arm.rpr == params``; any other arm's parameters are its
    DH table, and ``params`` is then ``RPRParams()`` (a state file of such an arm has none, so
    that it reads back equal). q, q̇ and q̈ have one entry per joint (zeros when left out).

    Examples
    --------
    >>> s = LabState(q=(0.5, 0.1, -0.3))
    >>> LabState.from_json(s.to_json()) == s
    True
    >>> LabState.from_query(s.to_query()) == s
    True
    >>> LabState(arm=Arm.preset("planar-rr")).q
    (0.0, 0.0)
    """

    q: tuple[float, ...] = ()
    qd: tuple[float, ...] = ()
    qdd: tuple[float, ...] = ()
    params: RPRParams = field(default_factory=RPRParams)
    view: dict[str, Any] = field(default_factory=lambda: dict(VIEW_DEFAULTS))
    camera: Camera | None = None
    arm: Arm = None  # type: ignore[assignment]  # None: the seed's RPR with ``params``

    def __post_init__(self) -> None:
        self._settle_arm()
        self._check_joints()
        self._check_view()

    def _settle_arm(self) -> None:
        if not isinstance(self.params, RPRParams):
            raise ValueError("params must be an RPRParams")
        if self.arm is None:
            object.__setattr__(self, "arm", seed_arm(self.params))
        elif not isinstance(self.arm, Arm):
            raise ValueError(f"arm must be an Arm (got {excerpt(self.arm)})")
        elif self.arm.rpr is not None:
            object.__setattr__(self, "params", self.arm.rpr)
        elif self.params != RPRParams():
            object.__setattr__(self, "params", RPRParams())

    def _check_joints(self) -> None:
        n = self.arm.n
        for name in ("q", "qd", "qdd"):
            value = getattr(self, name)
            if isinstance(value, tuple) and value == ():
                value = _home(self.arm) if name == "q" else [0.0] * n
            vec = tuple(strict_floats(name, value, n))
            for i, v in enumerate(vec):
                if abs(v) > JOINT_LIMIT:
                    raise ValueError(f"{name}[{i}] must lie within ±{JOINT_LIMIT:g} "
                                     f"(got {v!r})")
            object.__setattr__(self, name, vec)
        for i, lim in enumerate(self.arm.limits or ()):
            if lim is not None and not lim[0] <= self.q[i] <= lim[1]:
                raise ValueError(f"q[{i}] = {self.q[i]} is outside the stroke "
                                 f"[{lim[0]}, {lim[1]}]")

    def _check_view(self) -> None:
        view = dict(VIEW_DEFAULTS)
        for key, value in dict(self.view).items():
            if key not in VIEW_DEFAULTS:
                raise ValueError(f"unknown view option {excerpt(key)}; "
                                 f"known: {', '.join(VIEW_DEFAULTS)}")
            if type(value) is not type(VIEW_DEFAULTS[key]):
                raise ValueError(f"view option {key} must be a "
                                 f"{type(VIEW_DEFAULTS[key]).__name__} (got {excerpt(value)})")
            view[key] = value
        if view["theme"] not in _THEMES:
            raise ValueError(f"view option theme must be one of {_THEMES} "
                             f"(got {excerpt(view['theme'])})")
        object.__setattr__(self, "view", view)

    def replace(self, **changes: Any) -> LabState:
        """A validated copy with some fields changed. New ``params`` keep the seed's arm (with
        them); another ``arm`` starts at rest at its home pose (q = 0, each stroke's value
        nearest 0) unless q, q̇, q̈ are given too."""
        if "params" in changes and "arm" not in changes and self.arm.rpr is not None:
            changes["arm"] = None
        new_arm = changes.get("arm")
        same_kind = isinstance(new_arm, Arm) and new_arm.rpr is not None \
            and self.arm.rpr is not None  # the seed's arm with other parameters
        if isinstance(new_arm, Arm) and not same_kind and new_arm != self.arm:
            for name in ("q", "qd", "qdd"):
                changes.setdefault(name, ())
        return dataclasses.replace(self, **changes)

    # --- JSON ---------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "format": FORMAT, "version": VERSION,
            "q": list(self.q), "qd": list(self.qd), "qdd": list(self.qdd),
            "params": self.params.to_dict(), "view": dict(self.view),
        }
        if self.arm.rpr is None:
            del out["params"]
            preset = self.arm.name in Arm.presets() and Arm.preset(self.arm.name) == self.arm
            out["arm"] = self.arm.name if preset else self.arm.to_dict()
        if self.camera is not None:
            out["camera"] = {"position": list(self.camera.position),
                             "look_at": list(self.camera.look_at), "up": list(self.camera.up)}
        return out

    @classmethod
    def from_dict(cls, data: Any) -> LabState:
        if not isinstance(data, dict):
            raise ValueError("a state must be a JSON object")
        known = {"format", "version", "q", "qd", "qdd", "params", "view", "camera", "arm"}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown state field(s): {excerpt_names(unknown)}")
        if data.get("format", FORMAT) != FORMAT:
            raise ValueError(f"format must be {FORMAT!r} (got {excerpt(data.get('format'))})")
        if data.get("version", VERSION) != VERSION:
            raise ValueError(f"unsupported state version {excerpt(data.get('version'))}")
        kwargs: dict[str, Any] = {}
        for name in ("q", "qd", "qdd"):
            if name in data:
                kwargs[name] = data[name]
        if data.get("arm") is not None:
            kwargs["arm"] = _arm_from(data["arm"])
        if "params" in data:
            kwargs["params"] = _params_from(data["params"])
        if "view" in data:
            if not isinstance(data["view"], dict):
                raise ValueError("view must be an object of view options")
            kwargs["view"] = data["view"]
        if data.get("camera") is not None:
            kwargs["camera"] = Camera.from_dict(data["camera"])
        return cls(**kwargs)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=False) + "\n"

    @classmethod
    def from_json(cls, text: str | bytes) -> LabState:
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"not valid JSON: {e}") from None
        except ValueError:  # an integer of more than 4300 digits (sys.get_int_max_str_digits)
            raise ValueError("not valid JSON: a number has too many digits") from None
        except RecursionError:  # [[[[...]]]] nested deeper than the interpreter's stack
            raise ValueError("not valid JSON: nested too deeply") from None
        return cls.from_dict(data)

    # --- URL query ----------------------------------------------------------------------------
    def to_query(self) -> str:
        """A URL query string (without ``?``) that reopens this state; floats kept exactly."""
        return urlencode({"state": json.dumps(self.to_dict(), separators=(",", ":"))})

    @classmethod
    def from_query(cls, query: str) -> LabState:
        pairs = dict(parse_qsl(query.lstrip("?"), keep_blank_values=True))
        if "state" not in pairs:
            raise ValueError("the link has no state= parameter")
        return cls.from_json(pairs["state"])


def _arm_from(data: Any) -> Arm:
    """The ``arm`` of a state file or link: a preset's name or a whole description."""
    try:
        if isinstance(data, str):
            return Arm.preset(data)
        return Arm.from_dict(data)
    except ValueError as e:
        raise ValueError(f"arm: {e}") from None


def _home(arm: Arm) -> list[float]:
    """q = 0, each limited joint's value moved into its stroke: where a new arm starts."""
    return [0.0 if lim is None else min(max(0.0, lim[0]), lim[1])
            for lim in (arm.limits or (None,) * arm.n)]


def _params_from(data: Any) -> RPRParams:
    """The ``params`` of a state file or link: the seed's arm's parameters."""
    try:
        return RPRParams.from_dict(data)
    except (TypeError, ValueError) as e:
        raise ValueError(f"params: {e}") from None
