"""What ``rpr-lab`` was started with (``ServerConfig``), as every part of the app reads it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from app.classroom.tokens import check_token_strength

if TYPE_CHECKING:
    from rpr_core.arm import Arm

__all__ = ["DEFAULT_MAX_SESSIONS", "ServerConfig"]

# Tabs served at once (each has its own update thread, scene and panels); a tab beyond it is
# told the lab is full and costs one message. A lecture hall of 40 with spare tabs fits easily.
DEFAULT_MAX_SESSIONS = 200


@dataclass(frozen=True)
class ServerConfig:
    """What ``rpr-lab`` was started with.

    Attributes
    ----------
    host : str
        Interface to bind; ``0.0.0.0`` for a classroom.
    port : int
        Port to try first (viser takes the next free one if it is taken); 0 picks any free port.
    lesson : str or None
        Lesson opened for every new tab.
    lesson_seed : int or None
        The class's seed for the lessons' varied instances (``--lesson-seed``); None: one seed
        per browser.
    instructor_token : str or None
        Secret of the lecturer (classroom features).
    presentation : bool
        Larger text and arrows, for a projector.
    theme : str
        ``"light"`` or ``"dark"``.
    max_sessions : int
        Most tabs served at once; one more is shown "the lab is full" instead of the lab.
    arm : rpr_core.Arm or None
        The arm every new tab opens with (``--arm`` / ``--arm-file``); None: the seed's RPR.
    """

    host: str = "127.0.0.1"
    port: int = 8080
    lesson: str | None = None
    lesson_seed: int | None = None  # the class's seed for the lessons' varied instances
    instructor_token: str | None = None
    presentation: bool = False
    theme: str = "light"
    max_sessions: int = DEFAULT_MAX_SESSIONS
    arm: Arm | None = None

    def __post_init__(self) -> None:
        if self.theme not in ("light", "dark"):
            raise ValueError(f"theme must be 'light' or 'dark' (got {self.theme!r})")
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port must be in 0..65535 (got {self.port})")
        if not 1 <= self.max_sessions <= 10_000:
            raise ValueError(f"max-sessions must be in 1..10000 (got {self.max_sessions})")
        if self.instructor_token is not None:
            check_token_strength(self.instructor_token)
